//! [`Table`]: one dependent variable on an N-D grid, with its node slopes
//! precomputed and stored contiguously next to the values, evaluated with
//! value and full gradient in one fused pass.

use crate::MAX_DIMS;
use crate::axis::Axis;
use crate::error::{BuildFault, TableError};
use crate::kernel::{self, Real};
use crate::options::{Scheme, TableOptions};
use crate::slopes;
use rayon::prelude::*;
use std::sync::Arc;

/// One chunk of a batch: first index, values, per-axis gradient slices, masks.
type BatchJob<'a> = (
    usize,
    &'a mut [f64],
    [&'a mut [f64]; MAX_DIMS],
    Option<&'a mut [AxisMask]>,
);

/// Batches at least this long are split across rayon's thread pool.
pub const PARALLEL_THRESHOLD: usize = 4096;

/// Set of axes that were out of range in an evaluation: bit `i` set means
/// axis `i` lay outside `[lo, hi]` (whatever the policy did about it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct AxisMask(pub u8);

impl AxisMask {
    /// True when axis `i` was out of range.
    pub fn contains(self, i: usize) -> bool {
        i < 8 && self.0 & (1 << i) != 0
    }

    /// True when any axis was out of range.
    pub fn any(self) -> bool {
        self.0 != 0
    }

    /// Indices of the out-of-range axes, ascending.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..8).filter(move |&i| self.contains(i))
    }

    /// Union of two masks.
    pub fn union(self, other: AxisMask) -> AxisMask {
        AxisMask(self.0 | other.0)
    }
}

/// Result of one evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eval {
    /// The interpolated value.
    pub value: f64,
    /// Axes whose coordinate was outside the table.
    pub out_of_range: AxisMask,
}

/// Output buffers of [`Table::eval_batch`].
#[derive(Debug)]
pub struct BatchOut<'a> {
    /// One value per point.
    pub values: &'a mut [f64],
    /// Gradients, structure of arrays: `grad[k * n + i]` is the derivative
    /// along axis `k` at point `i` (`n` points). Length `ndim * n`.
    pub grad: Option<&'a mut [f64]>,
    /// Out-of-range mask of every point.
    pub masks: Option<&'a mut [AxisMask]>,
}

#[derive(Debug)]
pub(crate) struct Inner {
    pub(crate) name: String,
    pub(crate) axes: Vec<Axis>,
    pub(crate) opts: TableOptions,
    /// `f64`s per node record: 1 (linear), N+1 (Draper), 2^N (tensor).
    pub(crate) rec: usize,
    /// Node records, row-major (last axis fastest), each `rec` long,
    /// starting at `data[start]`.
    pub(crate) data: Vec<f64>,
    /// First used index of `data`: chosen so that the records start on a
    /// 64-byte boundary (a 3-D tensor record is one cache line).
    pub(crate) start: usize,
    /// Node stride of each axis, in nodes.
    pub(crate) node_stride: [usize; MAX_DIMS],
    /// Offset (in `f64`s) of each cell corner's record from the lower corner;
    /// bit k of the corner index = upper node along axis k.
    pub(crate) corner_off: [usize; 64],
    /// Run the kernels through their AVX2 instantiation (detected once at
    /// run time, see [`kernel::simd_enabled`]); the results are the same
    /// bits either way (no FMA contraction, same operation order).
    pub(crate) simd: bool,
}

/// One dependent variable tabulated on an N-D grid (1 <= N <= [`MAX_DIMS`]).
///
/// Built once (slopes and, for the tensor scheme, cross derivatives are
/// precomputed), then evaluated without allocation. `Send + Sync`; clones
/// share the data through an `Arc`.
#[derive(Debug, Clone)]
pub struct Table {
    inner: Arc<Inner>,
}

impl Table {
    /// Build a table from its axes and its values, row-major with the last
    /// axis fastest (`values[(i0 * n1 + i1) * n2 + i2]` in 3-D).
    ///
    /// ```
    /// use hsv_tables::{Axis, Scheme, Table, TableOptions};
    /// let x = Axis::new("x", vec![0.0, 1.0, 2.0]).unwrap();
    /// let y = Axis::new("y", vec![0.0, 10.0]).unwrap();
    /// // f = x + y / 10 on the 3 x 2 grid
    /// let f = vec![0.0, 1.0, 1.0, 2.0, 2.0, 3.0];
    /// let t = Table::new("f", vec![x, y], f, TableOptions::scheme(Scheme::TensorHermite)).unwrap();
    /// let mut g = [0.0; 2];
    /// let e = t.eval_grad(&[0.5, 5.0], &mut g).unwrap();
    /// assert!((e.value - 1.0).abs() < 1e-15);
    /// assert!((g[0] - 1.0).abs() < 1e-15 && (g[1] - 0.1).abs() < 1e-15);
    /// assert!(!e.out_of_range.any());
    /// ```
    pub fn new(
        name: &str,
        axes: Vec<Axis>,
        values: Vec<f64>,
        opts: TableOptions,
    ) -> Result<Table, TableError> {
        let err = |fault| TableError::Build {
            table: name.to_string(),
            fault,
        };
        let n = axes.len();
        if n == 0 || n > MAX_DIMS {
            return Err(err(BuildFault::AxisCount {
                count: n,
                max: MAX_DIMS,
            }));
        }
        for (i, a) in axes.iter().enumerate() {
            if axes[..i].iter().any(|b| b.name() == a.name()) {
                return Err(err(BuildFault::DuplicateAxisName {
                    name: a.name().to_string(),
                }));
            }
        }
        let dims: Vec<usize> = axes.iter().map(Axis::len).collect();
        let total = dims
            .iter()
            .try_fold(1usize, |acc, &d| acc.checked_mul(d))
            .unwrap_or(usize::MAX);
        if values.len() != total {
            return Err(err(BuildFault::ValueCount {
                expected: total,
                got: values.len(),
            }));
        }
        if let Some((i, &v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(err(BuildFault::NonFinite {
                what: "values".to_string(),
                index: i,
                value: v,
            }));
        }
        let mut node_stride = [0usize; MAX_DIMS];
        for k in 0..n {
            node_stride[k] = dims[k + 1..].iter().product();
        }
        // Derivative fields: field[m] = (prod over k in m of S_k) f, the 1-D
        // slope operator applied successively in increasing axis order.
        let fields: Vec<Vec<f64>> = match opts.scheme {
            Scheme::Linear => vec![values],
            Scheme::Draper => {
                let mut fs = vec![values];
                for k in 0..n {
                    let mut d = vec![0.0; total];
                    slopes::along_axis(opts.slopes, &dims, axes[k].points(), k, &fs[0], &mut d);
                    fs.push(d);
                }
                fs
            }
            Scheme::TensorHermite => {
                let mut fs: Vec<Vec<f64>> = vec![values];
                for m in 1usize..(1 << n) {
                    let k = usize::BITS as usize - 1 - m.leading_zeros() as usize;
                    let mut d = vec![0.0; total];
                    let src = &fs[m & !(1 << k)];
                    slopes::along_axis(opts.slopes, &dims, axes[k].points(), k, src, &mut d);
                    fs.push(d);
                }
                fs
            }
        };
        let rec = fields.len();
        // Slot of field m in a record: as is for Draper (value, then the
        // slopes in axis order); for the tensor scheme the derivative mask
        // bit-reversed (axis 0 in the most significant bit), the layout its
        // contraction reads contiguously.
        let slot_of = |m: usize| -> usize {
            if opts.scheme == Scheme::TensorHermite {
                (0..n)
                    .filter(|k| m & (1 << k) != 0)
                    .map(|k| 1 << (n - 1 - k))
                    .sum()
            } else {
                m
            }
        };
        let slots: Vec<usize> = (0..rec).map(slot_of).collect();
        // 8 spare f64s to align the first record to 64 bytes (the Vec is
        // never resized, so the alignment holds).
        let mut data = vec![0.0; total * rec + 8];
        let start = ((64 - data.as_ptr() as usize % 64) % 64) / 8;
        for (node, chunk) in data[start..start + total * rec]
            .chunks_exact_mut(rec)
            .enumerate()
        {
            for (f, &slot) in fields.iter().zip(&slots) {
                chunk[slot] = f[node];
            }
        }
        let mut corner_off = [0usize; 64];
        for (c, off) in corner_off.iter_mut().enumerate().take(1 << n) {
            *off = (0..n)
                .filter(|k| c & (1 << k) != 0)
                .map(|k| node_stride[k])
                .sum::<usize>()
                * rec;
        }
        let mut opts = opts;
        for e in opts.extrapolate.iter_mut().skip(n) {
            *e = Default::default();
        }
        Ok(Table {
            inner: Arc::new(Inner {
                name: name.to_string(),
                axes,
                opts,
                rec,
                data,
                start,
                node_stride,
                corner_off,
                simd: kernel::simd_enabled(),
            }),
        })
    }

    /// The shared table data (for [`crate::MultiTable`]).
    pub(crate) fn inner(&self) -> &Inner {
        &self.inner
    }

    /// Number of axes N.
    pub fn ndim(&self) -> usize {
        self.inner.axes.len()
    }

    /// The table (dependent variable) name.
    pub fn name(&self) -> &str {
        &self.inner.name
    }

    /// The axes, in table order.
    pub fn axes(&self) -> &[Axis] {
        &self.inner.axes
    }

    /// Axis `i`. Panics if `i >= ndim()`.
    pub fn axis(&self, i: usize) -> &Axis {
        &self.inner.axes[i]
    }

    /// Axis names in table order.
    pub fn axis_names(&self) -> Vec<&str> {
        self.inner.axes.iter().map(Axis::name).collect()
    }

    /// The options the table was built with.
    pub fn options(&self) -> &TableOptions {
        &self.inner.opts
    }

    /// The node record of grid node `index` (row-major node number):
    /// `[f]` (linear), `[f, df/dx_0, ..]` (Draper), or the `2^N` mixed
    /// partials (tensor): position `p` holds the derivative along every axis
    /// `k` with bit `N-1-k` of `p` set (axis 0 is the most significant bit).
    pub fn node_record(&self, index: usize) -> Option<&[f64]> {
        let r = self.inner.rec;
        let s = self.inner.start;
        let n: usize = self.inner.axes.iter().map(Axis::len).product();
        if index >= n {
            return None;
        }
        self.inner.data.get(s + index * r..s + (index + 1) * r)
    }

    #[inline(always)]
    fn check_point(&self, got: usize) -> Result<(), TableError> {
        if got != self.ndim() {
            return Err(TableError::Length {
                table: self.inner.name.clone(),
                what: "point",
                expected: self.ndim(),
                got,
            });
        }
        Ok(())
    }

    #[inline(always)]
    fn check_grad(&self, got: usize) -> Result<(), TableError> {
        if got < self.ndim() {
            return Err(TableError::Length {
                table: self.inner.name.clone(),
                what: "gradient buffer",
                expected: self.ndim(),
                got,
            });
        }
        Ok(())
    }

    /// The value at `x` (`x.len() == ndim`).
    #[inline]
    pub fn eval(&self, x: &[f64]) -> Result<Eval, TableError> {
        self.check_point(x.len())?;
        let (value, out_of_range) = kernel::eval_f64::<false>(&self.inner, x, &mut [], None)?;
        Ok(Eval {
            value,
            out_of_range,
        })
    }

    /// The value at `x` and the full gradient in `grad[..ndim]`, in one fused
    /// pass. Along an axis clamped by [`crate::Extrapolate::Clamp`] the
    /// derivative is 0 (the derivative of what was evaluated).
    #[inline]
    pub fn eval_grad(&self, x: &[f64], grad: &mut [f64]) -> Result<Eval, TableError> {
        self.check_point(x.len())?;
        self.check_grad(grad.len())?;
        let (value, out_of_range) = kernel::eval_f64::<true>(&self.inner, x, grad, None)?;
        Ok(Eval {
            value,
            out_of_range,
        })
    }

    /// [`Table::eval`] over any [`Real`] scalar, e.g. a num-dual number: the
    /// same kernel as the `f64` path, so dual numbers give the exact
    /// derivatives of exactly what `eval` computes.
    #[inline]
    pub fn eval_generic<T: Real>(&self, x: &[T]) -> Result<(T, AxisMask), TableError> {
        self.check_point(x.len())?;
        kernel::eval::<T, false>(&self.inner, x, &mut [], None)
    }

    /// [`Table::eval_grad`] over any [`Real`] scalar (the same code as the `f64` path).
    #[inline]
    pub fn eval_grad_generic<T: Real>(
        &self,
        x: &[T],
        grad: &mut [T],
    ) -> Result<(T, AxisMask), TableError> {
        self.check_point(x.len())?;
        self.check_grad(grad.len())?;
        kernel::eval::<T, true>(&self.inner, x, grad, None)
    }

    /// Evaluate many points given as structure of arrays: `coords[k][i]` is
    /// coordinate `k` of point `i`. Fills `out.values` (and `out.grad`,
    /// `out.masks` when given) and returns the union of the out-of-range
    /// masks. Consecutive points reuse the previous cell as a search hint;
    /// batches of at least [`PARALLEL_THRESHOLD`] points run on rayon's pool.
    /// The first failing point (lowest index) is reported as
    /// [`TableError::AtPoint`].
    pub fn eval_batch(&self, coords: &[&[f64]], out: BatchOut<'_>) -> Result<AxisMask, TableError> {
        let nd = self.ndim();
        let n = out.values.len();
        let name = &self.inner.name;
        let len_err = |what, expected, got| TableError::Length {
            table: name.clone(),
            what,
            expected,
            got,
        };
        if coords.len() != nd {
            return Err(len_err("coordinate slice list", nd, coords.len()));
        }
        for c in coords {
            if c.len() != n {
                return Err(len_err("coordinate slice", n, c.len()));
            }
        }
        // Split the SoA gradient buffer into one slice per axis.
        let mut gsl: [&mut [f64]; MAX_DIMS] = Default::default();
        let want_grad = out.grad.is_some();
        if let Some(g) = out.grad {
            if g.len() != nd * n {
                return Err(len_err("gradient buffer", nd * n, g.len()));
            }
            let mut rest = g;
            for slot in gsl.iter_mut().take(nd) {
                let (a, b) = rest.split_at_mut(n);
                *slot = a;
                rest = b;
            }
        }
        let mut masks = out.masks;
        if let Some(m) = masks.as_deref()
            && m.len() != n
        {
            return Err(len_err("mask buffer", n, m.len()));
        }
        let chunk = if n >= PARALLEL_THRESHOLD {
            n.div_ceil(rayon::current_num_threads() * 4).max(1024)
        } else {
            n.max(1)
        };
        // Build the per-chunk jobs (allocation per batch, not per point).
        let mut jobs = Vec::with_capacity(n.div_ceil(chunk));
        let mut vrest = out.values;
        let mut mrest = masks.take();
        let mut start = 0;
        while start < n {
            let len = chunk.min(n - start);
            let (v, vr) = vrest.split_at_mut(len);
            vrest = vr;
            let m = match mrest.take() {
                Some(m) => {
                    let (a, b) = m.split_at_mut(len);
                    mrest = Some(b);
                    Some(a)
                }
                None => None,
            };
            let mut g: [&mut [f64]; MAX_DIMS] = Default::default();
            if want_grad {
                for (slot, rest) in g.iter_mut().zip(gsl.iter_mut()).take(nd) {
                    let (a, b) = std::mem::take(rest).split_at_mut(len);
                    *slot = a;
                    *rest = b;
                }
            }
            jobs.push((start, v, g, m));
            start += len;
        }
        let run = |(start, v, g, m): BatchJob<'_>| -> Result<AxisMask, TableError> {
            let mut x = [0.0; MAX_DIMS];
            let mut gr = [0.0; MAX_DIMS];
            let mut hints = [0usize; MAX_DIMS];
            let mut all = AxisMask(0);
            let mut m = m;
            for (j, vj) in v.iter_mut().enumerate() {
                let i = start + j;
                for k in 0..nd {
                    x[k] = coords[k][i];
                }
                let res = if want_grad {
                    kernel::eval_f64::<true>(&self.inner, &x[..nd], &mut gr, Some(&mut hints))
                } else {
                    kernel::eval_f64::<false>(&self.inner, &x[..nd], &mut [], Some(&mut hints))
                };
                let (val, mask) = res.map_err(|e| TableError::AtPoint {
                    index: i,
                    source: Box::new(e),
                })?;
                *vj = val;
                if want_grad {
                    for k in 0..nd {
                        g[k][j] = gr[k];
                    }
                }
                if let Some(ms) = m.as_deref_mut() {
                    ms[j] = mask;
                }
                all = all.union(mask);
            }
            Ok(all)
        };
        if jobs.len() > 1 {
            let results: Vec<Result<AxisMask, TableError>> =
                jobs.into_par_iter().map(run).collect();
            let mut all = AxisMask(0);
            for r in results {
                all = all.union(r?);
            }
            Ok(all)
        } else {
            let mut all = AxisMask(0);
            for job in jobs {
                all = all.union(run(job)?);
            }
            Ok(all)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_send_sync<T: Send + Sync>() {}

    #[test]
    fn table_is_send_sync() {
        assert_send_sync::<Table>();
    }
}
