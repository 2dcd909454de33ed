//! [`MultiTable`]: several dependent variables on one grid with one set of
//! options, evaluated together. The cell search and the per-axis basis
//! weights are computed once per point and applied to every variable; the
//! node records of all variables of one grid node are stored next to each
//! other, so one cell's data is one contiguous block per corner.

use crate::axis::Axis;
use crate::degenerate::DegenerateLast;
use crate::error::{BuildFault, TableError};
use crate::kernel::{self, Real};
use crate::options::TableOptions;
use crate::table::{AxisMask, Inner, Table};
use std::sync::Arc;

/// Largest variable count of a [`LastAxisSection`].
pub const SECTION_MAX_VARS: usize = 8;

/// The work of a [`MultiTable::eval_last`] evaluation that depends only on
/// the coordinates of all axes but the last (and on the last axis' cell),
/// kept for the next call: a root finder along the last axis (e.g. an
/// elevon trim in `delta_e` at fixed Mach and angle of attack) then pays
/// for the contraction over the other axes once, and each iterate only for
/// the last axis' weights and one fold per variable. Start from
/// `LastAxisSection::default()`; the section checks the coordinates itself
/// (by their bits), so a stale one is never used. `NV` (at most
/// [`SECTION_MAX_VARS`]) is the number of leading variables evaluated.
#[derive(Debug, Clone, Copy)]
pub struct LastAxisSection<const NV: usize> {
    /// Bits of the fixed coordinates `x[0]`, `x[1]`.
    key: [u64; 2],
    /// Last-axis cell of `sums` (`usize::MAX`: none yet).
    cell: usize,
    /// Out-of-range mask of the fixed axes.
    mask: u8,
    /// Per variable, the partial sums of the 3-D tensor kernel.
    sums: [[[f64; 4]; 2]; NV],
}

impl<const NV: usize> Default for LastAxisSection<NV> {
    fn default() -> Self {
        LastAxisSection {
            key: [0; 2],
            cell: usize::MAX,
            mask: 0,
            sums: [[[0.0; 4]; 2]; NV],
        }
    }
}

/// The variables of a [`MultiTable`] on one cell of its last axis, at fixed
/// coordinates of the other axes, as cubic polynomials: for `x` in
/// `[lo, hi]` (the cell), `t = (x - lo) * inv_h`, variable `v` is
/// `coef[v][0] + coef[v][1] t + coef[v][2] t^2 + coef[v][3] t^3`, the
/// tensor kernel's cubic Hermite on that cell with its terms collected by
/// powers of `t` (equal to [`MultiTable::eval_last`] up to rounding, a few
/// ulps of the terms; its derivative along the last axis is
/// `(coef[v][1] + 2 coef[v][2] t + 3 coef[v][3] t^2) inv_h`). A root finder
/// along the last axis (an elevon trim) iterates on these ~10 flops per
/// variable instead of a table evaluation. From
/// [`MultiTable::last_axis_cubic`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LastAxisCubic<const NV: usize> {
    /// Lower node of the cell along the last axis.
    pub lo: f64,
    /// Upper node of the cell along the last axis.
    pub hi: f64,
    /// `1 / (hi - lo)` (the axis' stored reciprocal).
    pub inv_h: f64,
    /// Per variable, the coefficients of `1, t, t^2, t^3`.
    pub coef: [[f64; 4]; NV],
    /// The axes out of range among the fixed ones (the last axis is inside).
    pub mask: AxisMask,
}

/// Several dependent variables sharing one N-D grid and one [`TableOptions`]
/// (e.g. CL, CD and Cm on (Mach, alpha)), evaluated in one pass.
///
/// Each variable's value and gradient are **bit-identical** to those of the
/// single-variable [`Table`] built from the same axes, values and options:
/// the weights are shared, and each variable then goes through exactly the
/// operations of [`Table::eval_grad`] on its own node records (a 3-D table
/// whose last axis is degenerate, [`MultiTable::degenerate_last_axis`], is
/// evaluated from 2-D cell blocks with the same bits up to the sign of an
/// exact zero). Evaluation allocates nothing. `Send + Sync`; clones share
/// the data (`Arc`).
///
/// ```
/// use hsv_tables::{Axis, MultiTable, Scheme, Table, TableOptions};
/// let axes = vec![
///     Axis::new("mach", vec![1.0, 2.0, 3.0]).unwrap(),
///     Axis::new("alpha_deg", vec![0.0, 4.0]).unwrap(),
/// ];
/// let cl = vec![0.0, 0.2, 0.0, 0.1, 0.0, 0.08];
/// let cd = vec![0.02, 0.05, 0.03, 0.04, 0.03, 0.035];
/// let opts = TableOptions::scheme(Scheme::TensorHermite);
/// let vars = vec![("cl".to_string(), cl.clone()), ("cd".to_string(), cd)];
/// let m = MultiTable::new("aero", axes.clone(), vars, opts).unwrap();
/// let (mut v, mut g) = ([0.0; 2], [0.0; 4]); // g[var * ndim + axis]
/// let mask = m.eval_grad(&[1.5, 2.0], &mut v, &mut g).unwrap();
/// assert!(!mask.any());
/// let t = Table::new("cl", axes, cl, opts).unwrap();
/// let mut gt = [0.0; 2];
/// assert_eq!(t.eval_grad(&[1.5, 2.0], &mut gt).unwrap().value, v[0]);
/// assert_eq!(gt, [g[0], g[1]]);
/// ```
#[derive(Debug, Clone)]
pub struct MultiTable {
    inner: Arc<Inner>,
    /// `f64`s per variable per node (the single-variable record length).
    vrec: usize,
    vars: Vec<String>,
    /// The 2-D cell blocks of a 3-D tensor table whose last axis is
    /// degenerate (detected at build time), for the flat AVX2 kernel.
    flat: Option<Arc<DegenerateLast>>,
}

impl MultiTable {
    /// Build from axes and `(name, values)` pairs, each row-major with the
    /// last axis fastest (as [`Table::new`]); every variable is validated
    /// and its slopes computed as by [`Table::new`] with `opts`.
    pub fn new(
        name: &str,
        axes: Vec<Axis>,
        vars: Vec<(String, Vec<f64>)>,
        opts: TableOptions,
    ) -> Result<MultiTable, TableError> {
        let mut tables = Vec::with_capacity(vars.len());
        for (var, values) in vars {
            tables.push(Table::new(&var, axes.clone(), values, opts)?);
        }
        MultiTable::from_tables(name, &tables)
    }

    /// Combine single-variable tables built on the same grid (axis names and
    /// points equal) with the same options; variable `v` is `tables[v]`, named
    /// as its table. The data are copied (interleaved node by node).
    pub fn from_tables(name: &str, tables: &[Table]) -> Result<MultiTable, TableError> {
        let err = |fault| TableError::Build {
            table: name.to_string(),
            fault,
        };
        let first = tables.first().ok_or_else(|| err(BuildFault::NoVariables))?;
        for (i, t) in tables.iter().enumerate() {
            if tables[..i].iter().any(|u| u.name() == t.name()) {
                return Err(err(BuildFault::DuplicateVariable {
                    name: t.name().to_string(),
                }));
            }
            let what = if t.axes() != first.axes() {
                Some("axes")
            } else if t.options() != first.options() {
                Some("options")
            } else {
                None
            };
            if let Some(what) = what {
                return Err(err(BuildFault::NotShared {
                    first: first.name().to_string(),
                    var: t.name().to_string(),
                    what,
                }));
            }
        }
        let f = first.inner();
        let n = f.axes.len();
        let nv = tables.len();
        let vrec = f.rec;
        let rec = vrec * nv;
        let nodes: usize = f.axes.iter().map(Axis::len).product();
        // 8 spare f64s to align the first record to 64 bytes (never resized).
        let mut data = vec![0.0; nodes * rec + 8];
        let start = ((64 - data.as_ptr() as usize % 64) % 64) / 8;
        for (node, chunk) in data[start..start + nodes * rec]
            .chunks_exact_mut(rec)
            .enumerate()
        {
            for (t, dst) in tables.iter().zip(chunk.chunks_exact_mut(vrec)) {
                let ti = t.inner();
                dst.copy_from_slice(&ti.data[ti.start + node * vrec..][..vrec]);
            }
        }
        let mut corner_off = [0usize; 64];
        for (c, off) in corner_off.iter_mut().enumerate().take(1 << n) {
            *off = (0..n)
                .filter(|k| c & (1 << k) != 0)
                .map(|k| f.node_stride[k])
                .sum::<usize>()
                * rec;
        }
        let inner = Inner {
            name: name.to_string(),
            axes: f.axes.clone(),
            opts: f.opts,
            rec,
            data,
            start,
            node_stride: f.node_stride,
            corner_off,
            simd: f.simd,
        };
        let vars = tables.iter().map(|t| t.name().to_string()).collect();
        Ok(MultiTable::from_inner(inner, vrec, vars))
    }

    /// A tensor-product table on `self`'s grid whose variable `v` is
    /// `k * self_v + base_v`, with `base` a tensor-product table on `self`'s
    /// leading axes (all but the last: same points, same extrapolation
    /// policies) taken constant along the last axis, e.g. the total
    /// coefficients `basic(M, alpha) + 2 increment(M, alpha, delta_e)` of a
    /// vehicle. The node records (values and mixed partials) are combined
    /// node by node, so the interpolant is that sum (to the rounding of one
    /// multiply-add per record entry); named `name`, variables named as
    /// `self`'s. Errors ([`BuildFault::NotShared`]) when the schemes are not
    /// tensor-product, the variable counts differ, or `base`'s axes or
    /// options are not `self`'s leading ones.
    pub fn scaled_plus_leading(
        &self,
        name: &str,
        k: f64,
        base: &MultiTable,
    ) -> Result<MultiTable, TableError> {
        let (a, b) = (&*self.inner, &*base.inner);
        let n = a.axes.len();
        let fault = |what| TableError::Build {
            table: name.to_string(),
            fault: BuildFault::NotShared {
                first: a.name.clone(),
                var: b.name.clone(),
                what,
            },
        };
        let tensor = crate::Scheme::TensorHermite;
        if a.opts.scheme != tensor || b.opts.scheme != tensor {
            return Err(fault("scheme (tensor_hermite needed)"));
        }
        if n < 2 || b.axes.len() + 1 != n || b.axes[..] != a.axes[..n - 1] {
            return Err(fault("axes"));
        }
        if a.opts.extrapolate[..n - 1] != b.opts.extrapolate[..n - 1] {
            return Err(fault("options"));
        }
        if self.nvars() != base.nvars() {
            return Err(fault("variables"));
        }
        let (nv, vrec, brec) = (self.nvars(), self.vrec, base.vrec);
        let last = a.axes[n - 1].len();
        let nodes: usize = a.axes.iter().map(Axis::len).product();
        let mut data = vec![0.0; nodes * a.rec + 8];
        let start = ((64 - data.as_ptr() as usize % 64) % 64) / 8;
        for node in 0..nodes {
            let bn = node / last;
            for v in 0..nv {
                let src = &a.data[a.start + node * a.rec + v * vrec..][..vrec];
                let bsrc = &b.data[b.start + bn * b.rec + v * brec..][..brec];
                let dst = &mut data[start + node * a.rec + v * vrec..][..vrec];
                // record slots: derivative masks, the last axis in bit 0; the
                // base's slot is the mask over the leading axes (s >> 1), and
                // it has no derivative along the last axis
                for (s, d) in dst.iter_mut().enumerate() {
                    *d = if s & 1 == 0 {
                        k * src[s] + bsrc[s >> 1]
                    } else {
                        k * src[s]
                    };
                }
            }
        }
        let inner = Inner {
            name: name.to_string(),
            axes: a.axes.clone(),
            opts: a.opts,
            rec: a.rec,
            data,
            start,
            node_stride: a.node_stride,
            corner_off: a.corner_off,
            simd: a.simd,
        };
        Ok(MultiTable::from_inner(inner, vrec, self.vars.clone()))
    }

    /// The table of `inner` (`vrec` f64s per variable per node), with its
    /// degenerate last axis detected.
    fn from_inner(inner: Inner, vrec: usize, vars: Vec<String>) -> MultiTable {
        let flat = DegenerateLast::detect(&inner, vrec, vars.len()).map(Arc::new);
        MultiTable {
            inner: Arc::new(inner),
            vrec,
            vars,
            flat,
        }
    }

    /// True when the table is 3-D tensor-product and its last axis is
    /// degenerate: at every node the entries along the last axis are the
    /// same (bits) and the derivatives along it zero, i.e. the data do not
    /// vary along that axis. Such a table is evaluated from 2-D cell blocks
    /// (on AVX2 CPUs), with the results of the 3-D kernel: the same bits up
    /// to the sign of an exact zero, and a zero derivative along the last
    /// axis, for every point inside the table.
    ///
    /// ```
    /// use hsv_tables::{Axis, MultiTable, Scheme, TableOptions};
    /// let axes = vec![
    ///     Axis::new("phi", vec![0.0, 0.5, 1.0]).unwrap(),
    ///     Axis::new("mach", vec![1.0, 2.0, 4.0]).unwrap(),
    ///     Axis::new("q_psf", vec![0.0, 5000.0]).unwrap(),
    /// ];
    /// // the same value at q = 0 and q = 5000 on every (phi, Mach) node
    /// let ct: Vec<f64> = (0..18).map(|i| ((i / 2) as f64 * 0.9).sin()).collect();
    /// let opts = TableOptions::scheme(Scheme::TensorHermite);
    /// let m = MultiTable::new("ct", axes, vec![("ct_ft2".to_string(), ct)], opts).unwrap();
    /// assert!(m.degenerate_last_axis());
    /// ```
    pub fn degenerate_last_axis(&self) -> bool {
        self.flat.is_some()
    }

    /// The flat data and the shared table data (for [`crate::TablePair`]).
    #[inline(always)]
    pub(crate) fn flat_parts(&self) -> Option<(&Inner, &DegenerateLast)> {
        self.flat.as_deref().map(|f| (&*self.inner, f))
    }

    /// The shared table data (for the kernel tests).
    #[cfg(test)]
    pub(crate) fn inner(&self) -> &Inner {
        &self.inner
    }

    /// Name of the multi-variable table (used in error messages).
    pub fn name(&self) -> &str {
        &self.inner.name
    }

    /// Number of axes N.
    pub fn ndim(&self) -> usize {
        self.inner.axes.len()
    }

    /// Number of variables.
    pub fn nvars(&self) -> usize {
        self.vars.len()
    }

    /// Variable names, in evaluation order.
    pub fn vars(&self) -> Vec<&str> {
        self.vars.iter().map(String::as_str).collect()
    }

    /// The shared axes, in table order.
    pub fn axes(&self) -> &[Axis] {
        &self.inner.axes
    }

    /// The options shared by all variables.
    pub fn options(&self) -> &TableOptions {
        &self.inner.opts
    }

    /// The stored record of variable `var` at grid node `index` (same
    /// layout as [`Table::node_record`]).
    pub fn node_record(&self, var: usize, index: usize) -> Option<&[f64]> {
        let nodes: usize = self.inner.axes.iter().map(Axis::len).product();
        if var >= self.nvars() || index >= nodes {
            return None;
        }
        let s = self.inner.start + index * self.inner.rec + var * self.vrec;
        self.inner.data.get(s..s + self.vrec)
    }

    #[inline(always)]
    fn check(&self, x: usize, values: usize, grads: Option<usize>) -> Result<(), TableError> {
        let (nd, nv) = (self.ndim(), self.nvars());
        let len = |what, expected, got| TableError::Length {
            table: self.inner.name.clone(),
            what,
            expected,
            got,
        };
        if x != nd {
            return Err(len("point", nd, x));
        }
        if values < nv {
            return Err(len("value buffer", nv, values));
        }
        match grads {
            Some(g) if g < nv * nd => Err(len("gradient buffer", nv * nd, g)),
            _ => Ok(()),
        }
    }

    /// The values of all variables at `x` in `values[..nvars]`; returns the
    /// axes that were out of range.
    #[inline]
    pub fn eval(&self, x: &[f64], values: &mut [f64]) -> Result<AxisMask, TableError> {
        self.check(x.len(), values.len(), None)?;
        let nv = self.nvars();
        if let Some(flat) = &self.flat {
            return kernel::eval_flat_f64::<false>(
                &self.inner,
                flat,
                self.vrec,
                x,
                &mut values[..nv],
                &mut [],
            );
        }
        kernel::eval_multi_f64::<false>(&self.inner, self.vrec, x, &mut values[..nv], &mut [])
    }

    /// Values in `values[..nvars]` and gradients in `grads[v * ndim + k]`
    /// (derivative of variable `v` along axis `k`), one cell search and one
    /// set of weights for all variables; returns the axes that were out of
    /// range. Same results, bit for bit, as [`Table::eval_grad`] per variable
    /// (up to the sign of an exact zero, see [`MultiTable::degenerate_last_axis`]).
    #[inline]
    pub fn eval_grad(
        &self,
        x: &[f64],
        values: &mut [f64],
        grads: &mut [f64],
    ) -> Result<AxisMask, TableError> {
        self.check(x.len(), values.len(), Some(grads.len()))?;
        let nv = self.nvars();
        if let Some(flat) = &self.flat {
            return kernel::eval_flat_f64::<true>(
                &self.inner,
                flat,
                self.vrec,
                x,
                &mut values[..nv],
                grads,
            );
        }
        kernel::eval_multi_f64::<true>(&self.inner, self.vrec, x, &mut values[..nv], grads)
    }

    /// Argument checks of the last-axis section paths ([`MultiTable::eval_last`],
    /// [`MultiTable::last_axis_cubic`]): `x` has one coordinate per axis and the section has
    /// at most as many variables as the table. Returns the number of axes.
    #[inline]
    fn check_section<const NV: usize>(&self, x: &[f64]) -> Result<usize, TableError> {
        const { assert!(NV <= SECTION_MAX_VARS) };
        self.check(x.len(), self.nvars(), None)?;
        if NV > self.nvars() {
            return Err(TableError::Length {
                table: self.inner.name.clone(),
                what: "section variables",
                expected: self.nvars(),
                got: NV,
            });
        }
        Ok(self.ndim())
    }

    /// Values of the first `NV` variables at `x` in `values` and their
    /// derivatives along the last axis in `dlast`: the same bits as
    /// [`MultiTable::eval_grad`]'s `values[v]` and `grads[v * ndim + ndim - 1]`
    /// (and the same out-of-range mask and errors). For a 3-D
    /// tensor-product table the contraction over the first two axes is kept
    /// in `section` and reused while `x[0]`, `x[1]` and the last axis' cell
    /// stay the same (see [`LastAxisSection`]); other tables are evaluated in
    /// full at every call. Allocates nothing.
    ///
    /// ```
    /// use hsv_tables::{Axis, LastAxisSection, MultiTable, Scheme, TableOptions};
    /// let axes = vec![
    ///     Axis::new("mach", vec![1.0, 2.0, 3.0]).unwrap(),
    ///     Axis::new("alpha_deg", vec![0.0, 4.0]).unwrap(),
    ///     Axis::new("delta_e_deg", vec![-10.0, 0.0, 10.0]).unwrap(),
    /// ];
    /// let v: Vec<f64> = (0..18).map(|i| (i as f64 * 0.7).sin()).collect();
    /// let m = MultiTable::new("aero", axes, vec![("dcm".to_string(), v)],
    ///     TableOptions::scheme(Scheme::TensorHermite)).unwrap();
    /// let mut sec = LastAxisSection::<1>::default();
    /// let (mut val, mut d) = ([0.0; 1], [0.0; 1]);
    /// let (mut full, mut g) = ([0.0; 1], [0.0; 3]);
    /// for de in [-3.0, -2.5, 4.0] {
    ///     m.eval_last(&[1.5, 2.0, de], &mut sec, &mut val, &mut d).unwrap();
    ///     m.eval_grad(&[1.5, 2.0, de], &mut full, &mut g).unwrap();
    ///     assert_eq!((val[0], d[0]), (full[0], g[2]));
    /// }
    /// ```
    #[inline]
    pub fn eval_last<const NV: usize>(
        &self,
        x: &[f64],
        section: &mut LastAxisSection<NV>,
        values: &mut [f64; NV],
        dlast: &mut [f64; NV],
    ) -> Result<AxisMask, TableError> {
        let nd = self.check_section::<NV>(x)?;
        let inner = &*self.inner;
        let sectioned = nd == 3
            && inner.opts.scheme == crate::Scheme::TensorHermite
            && !x.iter().any(|v| v.is_nan());
        if !sectioned {
            let mut g = [0.0; crate::MAX_DIMS * SECTION_MAX_VARS];
            let mask = kernel::eval_multi_f64::<true>(
                inner,
                self.vrec,
                x,
                &mut values[..],
                &mut g[..NV * nd],
            )?;
            for v in 0..NV {
                dlast[v] = g[v * nd + nd - 1];
            }
            return Ok(mask);
        }
        // axes in the order of the full kernel, so that the same axis is named
        // in an out-of-range error
        let key = [x[0].to_bits(), x[1].to_bits()];
        let fresh = section.cell == usize::MAX || section.key != key;
        let fixed = if fresh {
            Some((
                kernel::tensor_axis_values(inner, 0, x[0])?,
                kernel::tensor_axis_values(inner, 1, x[1])?,
            ))
        } else {
            None
        };
        let (i2, h2, dh2, o2) = kernel::tensor_axis(inner, 2, x[2])?;
        if fresh || section.cell != i2 {
            let (a0, a1) = match fixed {
                Some(f) => f,
                None => (
                    kernel::tensor_axis_values(inner, 0, x[0])?,
                    kernel::tensor_axis_values(inner, 1, x[1])?,
                ),
            };
            kernel::section3_build(
                inner,
                self.vrec,
                (a0.0, &a0.1),
                (a1.0, &a1.1),
                i2,
                &mut section.sums[..],
            );
            section.key = key;
            section.cell = i2;
            section.mask = u8::from(a0.2) | u8::from(a1.2) << 1;
        }
        kernel::section3_eval_all(inner, &section.sums, &h2, &dh2, values, dlast);
        Ok(AxisMask(section.mask | u8::from(o2) << 2))
    }

    /// The first `NV` variables at the fixed coordinates `x[0]`, `x[1]` of a
    /// 3-D tensor-product table, on the last axis' cell holding `x[2]`, as
    /// cubics in the last coordinate ([`LastAxisCubic`]), with the
    /// contraction over the fixed axes kept in `section` (shared with
    /// [`MultiTable::eval_last`]). `Ok(None)` when the table is not a 3-D
    /// tensor-product table, or `x[2]` lies outside its axis (the
    /// extrapolation policies then apply: use [`MultiTable::eval_last`]).
    /// Errors as [`MultiTable::eval_last`]. Allocates nothing.
    ///
    /// ```
    /// use hsv_tables::{Axis, LastAxisSection, MultiTable, Scheme, TableOptions};
    /// let axes = vec![
    ///     Axis::new("mach", vec![1.0, 2.0, 3.0]).unwrap(),
    ///     Axis::new("alpha_deg", vec![0.0, 4.0]).unwrap(),
    ///     Axis::new("delta_e_deg", vec![-10.0, 0.0, 10.0]).unwrap(),
    /// ];
    /// let v: Vec<f64> = (0..18).map(|i| (i as f64 * 0.7).sin()).collect();
    /// let m = MultiTable::new("aero", axes, vec![("dcm".to_string(), v)],
    ///     TableOptions::scheme(Scheme::TensorHermite)).unwrap();
    /// let mut sec = LastAxisSection::<1>::default();
    /// let c = m.last_axis_cubic(&[1.5, 2.0, -3.0], &mut sec).unwrap().unwrap();
    /// assert_eq!((c.lo, c.hi), (-10.0, 0.0));
    /// let t = (-3.0 - c.lo) * c.inv_h;
    /// let p = c.coef[0];
    /// let cubic = p[0] + t * (p[1] + t * (p[2] + t * p[3]));
    /// let (mut val, mut d) = ([0.0; 1], [0.0; 1]);
    /// m.eval_last(&[1.5, 2.0, -3.0], &mut sec, &mut val, &mut d).unwrap();
    /// assert!((cubic - val[0]).abs() < 1e-14);
    /// ```
    #[inline]
    pub fn last_axis_cubic<const NV: usize>(
        &self,
        x: &[f64],
        section: &mut LastAxisSection<NV>,
    ) -> Result<Option<LastAxisCubic<NV>>, TableError> {
        let nd = self.check_section::<NV>(x)?;
        let inner = &*self.inner;
        if !(nd == 3 && inner.opts.scheme == crate::Scheme::TensorHermite) {
            return Ok(None);
        }
        let ax = &inner.axes[2];
        // inside the last axis only (NaN fails this too)
        if !(x[2] >= ax.lo() && x[2] <= ax.hi()) {
            return Ok(None);
        }
        let key = [x[0].to_bits(), x[1].to_bits()];
        let (i2, lo, hi, inv_h) = ax.locate(x[2], None);
        let h = hi - lo;
        let mut coef = [[0.0; 4]; NV];
        if section.cell == usize::MAX || section.key != key || section.cell != i2 {
            let a0 = kernel::tensor_axis_values(inner, 0, x[0])?;
            let a1 = kernel::tensor_axis_values(inner, 1, x[1])?;
            // the contraction and, from its partial sums, the cubics
            kernel::section3_build_cubics(
                inner,
                self.vrec,
                (a0.0, &a0.1),
                (a1.0, &a1.1),
                i2,
                h,
                &mut section.sums[..],
                &mut coef[..],
            );
            section.key = key;
            section.cell = i2;
            section.mask = u8::from(a0.2) | u8::from(a1.2) << 1;
        } else {
            kernel::section3_cubics(&section.sums[..], h, &mut coef[..]);
        }
        Ok(Some(LastAxisCubic {
            lo,
            hi,
            inv_h,
            coef,
            mask: AxisMask(section.mask),
        }))
    }

    /// [`MultiTable::eval`] over any [`Real`] scalar (e.g. a num-dual number).
    #[inline]
    pub fn eval_generic<T: Real>(&self, x: &[T], values: &mut [T]) -> Result<AxisMask, TableError> {
        self.check(x.len(), values.len(), None)?;
        let nv = self.nvars();
        kernel::eval_multi::<T, false>(&self.inner, self.vrec, x, &mut values[..nv], &mut [])
    }

    /// [`MultiTable::eval_grad`] over any [`Real`] scalar.
    #[inline]
    pub fn eval_grad_generic<T: Real>(
        &self,
        x: &[T],
        values: &mut [T],
        grads: &mut [T],
    ) -> Result<AxisMask, TableError> {
        self.check(x.len(), values.len(), Some(grads.len()))?;
        let nv = self.nvars();
        kernel::eval_multi::<T, true>(&self.inner, self.vrec, x, &mut values[..nv], grads)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_send_sync<T: Send + Sync>() {}

    #[test]
    fn multi_table_is_send_sync() {
        assert_send_sync::<MultiTable>();
    }

    /// The section built by the AVX2 instantiation and by the baseline one
    /// give the same bits (3-D tensor, points inside and outside).
    #[test]
    fn section_avx2_and_baseline_give_the_same_bits() {
        use crate::{Axis, Extrapolate, Scheme, TableOptions};
        let axes: Vec<Axis> = [4usize, 5, 6]
            .iter()
            .enumerate()
            .map(|(k, &n)| {
                let p = (0..n).map(|i| i as f64 * (0.7 + 0.1 * k as f64) + 0.03 * (i * i) as f64);
                Axis::new(&format!("x{k}"), p.collect()).unwrap()
            })
            .collect();
        let total = 4 * 5 * 6;
        let vars = (0..3)
            .map(|v| {
                let vals = (0..total)
                    .map(|i| ((i * (v + 3)) as f64 * 0.37).sin())
                    .collect();
                (format!("v{v}"), vals)
            })
            .collect();
        let opts = TableOptions::scheme(Scheme::TensorHermite)
            .with_extrapolate_all(Extrapolate::LinearExtrapolate);
        let m = MultiTable::new("m", axes, vars, opts).unwrap();
        let copy = |simd: bool| {
            let i = &m.inner;
            MultiTable {
                inner: Arc::new(Inner {
                    name: i.name.clone(),
                    axes: i.axes.clone(),
                    opts: i.opts,
                    rec: i.rec,
                    data: i.data.clone(),
                    start: i.start,
                    node_stride: i.node_stride,
                    corner_off: i.corner_off,
                    simd,
                }),
                vrec: m.vrec,
                vars: m.vars.clone(),
                flat: None,
            }
        };
        let (fast, base) = (copy(m.inner.simd), copy(false));
        let (mut sf, mut sb) = (
            LastAxisSection::<3>::default(),
            LastAxisSection::<3>::default(),
        );
        let (mut vf, mut df, mut vb, mut db) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
        for i in 0..500 {
            let x = [
                -0.5 + 0.009 * (i / 7) as f64,
                -0.3 + 0.011 * (i / 5) as f64,
                -1.0 + 0.017 * i as f64,
            ];
            let mf = fast.eval_last(&x, &mut sf, &mut vf, &mut df).unwrap();
            let mb = base.eval_last(&x, &mut sb, &mut vb, &mut db).unwrap();
            assert_eq!(mf, mb);
            assert_eq!(vf.map(f64::to_bits), vb.map(f64::to_bits));
            assert_eq!(df.map(f64::to_bits), db.map(f64::to_bits));
        }
    }
}
