//! The evaluation kernels, generic over the scalar type `T` ([`Real`]): `f64`
//! for the fast path and any num-dual number for forward-mode derivatives of
//! the very same code (the tests check the fused analytic gradient against
//! them). Each kernel is monomorphised per dimension count (const `N`, with
//! `C = 2^N` corners), so its loops unroll and its scratch lives on the stack:
//! no evaluation allocates.
//!
//! Weights of the 1-D cubic Hermite on a cell `[x_i, x_{i+1}]`, `h = x_{i+1} - x_i`,
//! `t = (x - x_i)/h`, stored in the order `[corner 0 value, corner 1 value,
//! corner 0 slope, corner 1 slope]`:
//! `h00 = 2t^3 - 3t^2 + 1`, `h01 = 3t^2 - 2t^3`, `h*h10 = h (t^3 - 2t^2 + t)`,
//! `h*h11 = h (t^3 - t^2)`, and their x-derivatives.

use crate::options::{Extrapolate, Scheme};
use crate::table::{AxisMask, Inner};
use crate::{MAX_DIMS, TableError};
use num_dual::{DualNum, DualStruct};

/// Scalar types the kernels run on: `f64` and the num-dual numbers over
/// `f64` (`Dual64`, `DualVec64<N>`, `HyperDual64`, ...).
pub trait Real: DualNum<Primitive = f64> + DualStruct<Real = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + DualStruct<Real = f64> + Copy> Real for T {}

/// How one coordinate relates to its axis.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    Inside,
    /// Out of range, clamped: evaluate at the boundary, derivative 0.
    Clamped,
    /// Out of range, tangent continuation from the boundary node.
    Tangent,
}

/// Weights of one axis: Hermite value weights `h`, their derivatives `dh`,
/// linear weights `l` and their derivatives `dl`.
#[derive(Clone, Copy)]
pub(crate) struct Weights<T> {
    h: [T; 4],
    dh: [T; 4],
    l: [T; 2],
    dl: [T; 2],
}

/// The weights of all `N` axes, structure of arrays (entries a scheme does
/// not use are never read, so the optimiser drops them).
pub(crate) struct AllWeights<'a, T, const N: usize> {
    h: &'a [[T; 4]; N],
    dh: &'a [[T; 4]; N],
    l: &'a [[T; 2]; N],
    dl: &'a [[T; 2]; N],
}

impl<T: Real> Weights<T> {
    #[inline(always)]
    fn zero() -> Self {
        let z = T::zero();
        Weights {
            h: [z; 4],
            dh: [z; 4],
            l: [z; 2],
            dl: [z; 2],
        }
    }
}

/// Locate coordinate `k`, apply its out-of-range policy and compute its
/// 1-D weights. Returns the cell index, the weights and whether the
/// coordinate was out of range. `S` is the scheme (compile-time).
#[inline(always)]
fn axis_weights<T: Real, const S: u8>(
    inner: &Inner,
    k: usize,
    xk: T,
    hint: Option<usize>,
) -> Result<(usize, Weights<T>, bool), TableError> {
    let ax = &inner.axes[k];
    let p = ax.points();
    let xr = xk.re();
    if xr.is_nan() {
        return Err(TableError::NanCoordinate {
            table: inner.name.clone(),
            axis: ax.name().to_string(),
        });
    }
    let i = match hint {
        Some(h) => ax.cell_hinted(xr, h),
        None => ax.cell(xr),
    };
    let (x0, x1) = (p[i], p[i + 1]);
    let below = xr < x0;
    let above = xr > x1;
    let mode = if below || above {
        match inner.opts.extrapolate[k] {
            Extrapolate::Clamp => Mode::Clamped,
            Extrapolate::LinearExtrapolate => Mode::Tangent,
            Extrapolate::Error => {
                return Err(TableError::OutOfRange {
                    table: inner.name.clone(),
                    axis: ax.name().to_string(),
                    value: xr,
                    lo: ax.lo(),
                    hi: ax.hi(),
                });
            }
        }
    } else {
        Mode::Inside
    };
    let hermite = S != LINEAR;
    let uses_linear = S != TENSOR;
    let h = x1 - x0;
    let inv_h = ax.inv_steps()[i];
    let one = T::one();
    let z = T::zero();
    let w = match mode {
        Mode::Inside => {
            // t is exactly 0 and 1 at the nodes (the second form has the
            // same derivative, 1/h, for dual numbers).
            let t = if xr == x1 {
                one + (xk - x1) * inv_h
            } else {
                (xk - x0) * inv_h
            };
            let (hw, dhw) = if hermite {
                let t2 = t * t;
                let t3 = t2 * t;
                let h00 = t3 * 2.0 - t2 * 3.0 + 1.0;
                let d00 = (t2 - t) * (6.0 * inv_h);
                (
                    [h00, one - h00, (t3 - t2 * 2.0 + t) * h, (t3 - t2) * h],
                    [d00, -d00, t2 * 3.0 - t * 4.0 + 1.0, t2 * 3.0 - t * 2.0],
                )
            } else {
                ([z; 4], [z; 4])
            };
            let (l, dl) = if uses_linear {
                let g = T::from(inv_h);
                ([one - t, t], [-g, g])
            } else {
                ([z; 2], [z; 2])
            };
            Weights {
                h: hw,
                dh: dhw,
                l,
                dl,
            }
        }
        Mode::Clamped => {
            let c = usize::from(above);
            let mut w = Weights::zero();
            w.h[c] = one;
            w.l[c] = one;
            w
        }
        Mode::Tangent => {
            let c = usize::from(above);
            let xb = if above { x1 } else { x0 };
            let mut w = Weights::zero();
            w.h[c] = one;
            w.h[2 + c] = xk - xb;
            w.dh[2 + c] = one;
            // The linear weights continue the end cell's linear function:
            // for Linear that is the tangent itself; for Draper it extends
            // the other axes' slopes so that the result is exactly the
            // boundary value plus the boundary slope times the distance.
            let t = (xk - x0) * inv_h;
            w.l = [one - t, t];
            let g = T::from(inv_h);
            w.dl = [-g, g];
            w
        }
    };
    Ok((i, w, mode != Mode::Inside))
}

#[inline(always)]
fn dot4<T: Real>(a: T, b: T, c: T, d: T, w: &[T; 4]) -> T {
    a * w[0] + b * w[1] + c * w[2] + d * w[3]
}

/// One contraction stage of the tensor scheme. `src` holds `LEN` rows (cell
/// corners over the remaining axes, the current axis in bit 0) of `LEN`
/// entries (derivative masks over the remaining axes, the current axis in
/// the most significant bit); row pairs and row halves combine with the
/// four weights `[corner 0 value, corner 1 value, corner 0 slope, corner 1
/// slope]` into `LEN/2` rows of `LEN/2` in `dst`. Const sizes let the loops
/// unroll and vectorise.
#[inline(always)]
fn contract_n<T: Real, const LEN: usize>(src: &[T], dst: &mut [T], w: &[T; 4]) {
    let half = LEN / 2;
    let src = &src[..LEN * LEN];
    let dst = &mut dst[..half * half];
    for (pair, out) in src.chunks_exact(2 * LEN).zip(dst.chunks_exact_mut(half)) {
        let (lo, hi) = pair.split_at(LEN);
        let (lo0, lo1) = lo.split_at(half);
        let (hi0, hi1) = hi.split_at(half);
        for c in 0..half {
            out[c] = lo0[c] * w[0] + hi0[c] * w[1] + lo1[c] * w[2] + hi1[c] * w[3];
        }
    }
}

#[inline(always)]
fn contract<T: Real>(src: &[T], dst: &mut [T], len: usize, w: &[T; 4]) {
    match len {
        2 => contract_n::<T, 2>(src, dst, w),
        4 => contract_n::<T, 4>(src, dst, w),
        8 => contract_n::<T, 8>(src, dst, w),
        16 => contract_n::<T, 16>(src, dst, w),
        _ => contract_n::<T, 32>(src, dst, w),
    }
}

/// Tensor-product cubic Hermite. Node records hold the `2^N` mixed partial
/// derivatives, ordered by derivative mask with axis 0 in the most
/// significant bit. The `4^N` (corner, derivative) tensor is contracted axis
/// by axis (axis 0 first, read straight from the table), the gradient
/// carried forward alongside; `Q = 4^(N-1)`, `Q4 = Q/4`.
#[inline(always)]
fn tensor<
    T: Real,
    const N: usize,
    const C: usize,
    const Q: usize,
    const Q4: usize,
    const GRAD: bool,
>(
    inner: &Inner,
    base: usize,
    w: &AllWeights<'_, T, N>,
    grad: &mut [T],
) -> T {
    let data = &inner.data[..];
    let off = &inner.corner_off;
    let half = C / 2;
    let z = T::zero();
    // Stage 0 output: rows = corners over axes 1.., row length = masks over axes 1...
    let mut va = [z; Q];
    let mut ga = [[z; Q]; N];
    let (h0, dh0) = (&w.h[0], &w.dh[0]);
    for cp in 0..half {
        let a = &data[base + off[2 * cp]..][..C];
        let b = &data[base + off[2 * cp + 1]..][..C];
        let out = &mut va[cp * half..(cp + 1) * half];
        for m in 0..half {
            let (a0, b0, a1, b1) = (
                T::from(a[m]),
                T::from(b[m]),
                T::from(a[half + m]),
                T::from(b[half + m]),
            );
            out[m] = a0 * h0[0] + b0 * h0[1] + a1 * h0[2] + b1 * h0[3];
        }
        if GRAD {
            let gout = &mut ga[0][cp * half..(cp + 1) * half];
            for m in 0..half {
                let (a0, b0, a1, b1) = (
                    T::from(a[m]),
                    T::from(b[m]),
                    T::from(a[half + m]),
                    T::from(b[half + m]),
                );
                gout[m] = a0 * dh0[0] + b0 * dh0[1] + a1 * dh0[2] + b1 * dh0[3];
            }
        }
    }
    let mut vb = [z; Q4];
    let mut gb = [[z; Q4]; N];
    // Ping-pong between the a (size Q) and b (size Q4) buffers.
    let mut size = Q;
    let mut len = half;
    for k in 1..N {
        let (hk, dhk) = (&w.h[k], &w.dh[k]);
        let next = size / 4;
        if k % 2 == 1 {
            if GRAD {
                for j in 0..k {
                    contract(&ga[j][..size], &mut gb[j][..next], len, hk);
                }
                contract(&va[..size], &mut gb[k][..next], len, dhk);
            }
            contract(&va[..size], &mut vb[..next], len, hk);
        } else {
            if GRAD {
                for j in 0..k {
                    contract(&gb[j][..size], &mut ga[j][..next], len, hk);
                }
                contract(&vb[..size], &mut ga[k][..next], len, dhk);
            }
            contract(&vb[..size], &mut va[..next], len, hk);
        }
        size = next;
        len /= 2;
    }
    let odd = N.is_multiple_of(2); // after N-1 stages the result is in b when N-1 is odd
    if GRAD {
        for k in 0..N {
            grad[k] = if odd { gb[k][0] } else { ga[k][0] };
        }
    }
    if odd { vb[0] } else { va[0] }
}

/// The seed's dimension reduction (section V.A.2, Fig. V-1). Node records
/// hold `[f, df/dx_0, ..., df/dx_{N-1}]`. Along axis 0, a 1-D cubic Hermite
/// spline on each of the `2^(N-1)` cell edges gives the value at `x_0`
/// while the slopes along the other axes are interpolated linearly; the
/// resulting `(N-1)`-D cell is reduced along axis 1 the same way, and so
/// on, until one spline gives the value. The gradient is carried forward
/// through every step (forward mode, exact).
#[inline(always)]
fn draper<T: Real, const N: usize, const C: usize, const H: usize, const GRAD: bool>(
    inner: &Inner,
    base: usize,
    w: &AllWeights<'_, T, N>,
    grad: &mut [T],
) -> T {
    const R: usize = MAX_DIMS + 1;
    let data = &inner.data[..];
    let off = &inner.corner_off;
    let z = T::zero();
    // r[e][0] = value, r[e][1 + j] = slope along axis j, on reduced corner e.
    let mut r = [[z; R]; H];
    // gr[i][e][..] = derivative of r[e][..] with respect to x_i.
    let mut gr = [[[z; R]; H]; N];
    let (h0, dh0, l0, dl0) = (&w.h[0], &w.dh[0], &w.l[0], &w.dl[0]);
    for e in 0..H {
        let a = &data[base + off[2 * e]..][..N + 1];
        let b = &data[base + off[2 * e + 1]..][..N + 1];
        let (a0, a1, b0, b1) = (T::from(a[0]), T::from(a[1]), T::from(b[0]), T::from(b[1]));
        r[e][0] = dot4(a0, b0, a1, b1, h0);
        if GRAD {
            gr[0][e][0] = dot4(a0, b0, a1, b1, dh0);
        }
        for j in 1..N {
            let (aj, bj) = (T::from(a[1 + j]), T::from(b[1 + j]));
            r[e][1 + j] = aj * l0[0] + bj * l0[1];
            if GRAD {
                gr[0][e][1 + j] = aj * dl0[0] + bj * dl0[1];
            }
        }
    }
    let mut len = H;
    for k in 1..N {
        let (wh, wdh, wl, wdl) = (&w.h[k], &w.dh[k], &w.l[k], &w.dl[k]);
        len /= 2;
        for e in 0..len {
            let (p, q) = (2 * e, 2 * e + 1);
            if GRAD {
                for gi in gr.iter_mut().take(k) {
                    gi[e][0] = dot4(gi[p][0], gi[q][0], gi[p][1 + k], gi[q][1 + k], wh);
                    for j in k + 1..N {
                        gi[e][1 + j] = gi[p][1 + j] * wl[0] + gi[q][1 + j] * wl[1];
                    }
                }
                gr[k][e][0] = dot4(r[p][0], r[q][0], r[p][1 + k], r[q][1 + k], wdh);
                for j in k + 1..N {
                    gr[k][e][1 + j] = r[p][1 + j] * wdl[0] + r[q][1 + j] * wdl[1];
                }
            }
            let nv = dot4(r[p][0], r[q][0], r[p][1 + k], r[q][1 + k], wh);
            for j in k + 1..N {
                r[e][1 + j] = r[p][1 + j] * wl[0] + r[q][1 + j] * wl[1];
            }
            r[e][0] = nv;
        }
    }
    if GRAD {
        for i in 0..N {
            grad[i] = gr[i][0][0];
        }
    }
    r[0][0]
}

/// Multilinear interpolation, reduced axis by axis like the others.
#[inline(always)]
fn linear<T: Real, const N: usize, const C: usize, const H: usize, const GRAD: bool>(
    inner: &Inner,
    base: usize,
    w: &AllWeights<'_, T, N>,
    grad: &mut [T],
) -> T {
    let data = &inner.data[..];
    let off = &inner.corner_off;
    let z = T::zero();
    let mut v = [z; H];
    let mut g = [[z; H]; N];
    let (l0, dl0) = (&w.l[0], &w.dl[0]);
    for e in 0..H {
        let a = T::from(data[base + off[2 * e]]);
        let b = T::from(data[base + off[2 * e + 1]]);
        v[e] = a * l0[0] + b * l0[1];
        if GRAD {
            g[0][e] = a * dl0[0] + b * dl0[1];
        }
    }
    let mut len = H;
    for k in 1..N {
        let (wl, wdl) = (&w.l[k], &w.dl[k]);
        len /= 2;
        for e in 0..len {
            let (p, q) = (2 * e, 2 * e + 1);
            if GRAD {
                for gi in g.iter_mut().take(k) {
                    gi[e] = gi[p] * wl[0] + gi[q] * wl[1];
                }
                g[k][e] = v[p] * wdl[0] + v[q] * wdl[1];
            }
            v[e] = v[p] * wl[0] + v[q] * wl[1];
        }
    }
    if GRAD {
        for i in 0..N {
            grad[i] = g[i][0];
        }
    }
    v[0]
}

const TENSOR: u8 = 0;
const DRAPER: u8 = 1;
const LINEAR: u8 = 2;

/// Cell search and 1-D weights of every axis, for const dimension count
/// and scheme: the part of an evaluation that depends on the grid and the
/// options only, shared by every variable of a [`crate::MultiTable`].
/// Fills the weight arrays (separate small arrays, not one struct: the ones
/// a scheme never reads are dropped by the optimiser, the others stay in
/// registers); returns the index into `inner.data` of the cell's
/// lower-corner record and the out-of-range mask.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn cell_weights<T: Real, const N: usize, const GRAD: bool, const S: u8, const HINT: bool>(
    inner: &Inner,
    x: &[T],
    hints: &mut [usize; MAX_DIMS],
    (wh, wdh, wl, wdl): (
        &mut [[T; 4]; N],
        &mut [[T; 4]; N],
        &mut [[T; 2]; N],
        &mut [[T; 2]; N],
    ),
) -> Result<(usize, AxisMask), TableError> {
    let mut base = 0usize;
    let mut mask = 0u8;
    for k in 0..N {
        let hint = if HINT { Some(hints[k]) } else { None };
        let (i, wk, out) = axis_weights::<T, S>(inner, k, x[k], hint)?;
        if HINT {
            hints[k] = i;
        }
        base += i * inner.node_stride[k];
        mask |= u8::from(out) << k;
        wh[k] = wk.h;
        if GRAD {
            wdh[k] = wk.dh;
        }
        if S != TENSOR {
            wl[k] = wk.l;
            if GRAD {
                wdl[k] = wk.dl;
            }
        }
    }
    Ok((base * inner.rec + inner.start, AxisMask(mask)))
}

/// One scheme kernel on the record block starting at `base`.
#[inline(always)]
fn apply<
    T: Real,
    const N: usize,
    const C: usize,
    const H: usize,
    const Q: usize,
    const Q4: usize,
    const GRAD: bool,
    const S: u8,
>(
    inner: &Inner,
    base: usize,
    w: &AllWeights<'_, T, N>,
    grad: &mut [T],
) -> T {
    match S {
        TENSOR => tensor::<T, N, C, Q, Q4, GRAD>(inner, base, w, grad),
        DRAPER => draper::<T, N, C, H, GRAD>(inner, base, w, grad),
        _ => linear::<T, N, C, H, GRAD>(inner, base, w, grad),
    }
}

/// One evaluation with const dimension count and scheme. Not inlined into
/// the dispatcher, so each (dimension, scheme) pair gets a stack frame sized
/// for itself only (the 6-D tensor scratch is ~56 kB).
#[inline(never)]
fn eval_n<
    T: Real,
    const N: usize,
    const C: usize,
    const H: usize,
    const Q: usize,
    const Q4: usize,
    const GRAD: bool,
    const S: u8,
    const HINT: bool,
>(
    inner: &Inner,
    x: &[T],
    grad: &mut [T],
    hints: &mut [usize; MAX_DIMS],
) -> Result<(T, AxisMask), TableError> {
    let z = T::zero();
    let (mut wh, mut wdh, mut wl, mut wdl) = ([[z; 4]; N], [[z; 4]; N], [[z; 2]; N], [[z; 2]; N]);
    let ws = (&mut wh, &mut wdh, &mut wl, &mut wdl);
    let (base, mask) = cell_weights::<T, N, GRAD, S, HINT>(inner, x, hints, ws)?;
    let w = AllWeights {
        h: &wh,
        dh: &wdh,
        l: &wl,
        dl: &wdl,
    };
    let v = apply::<T, N, C, H, Q, Q4, GRAD, S>(inner, base, &w, grad);
    Ok((v, mask))
}

/// Several variables interleaved node by node (`inner.rec` = `nvars` x the
/// per-variable record `vrec`; variable `v` of a node at offset `v * vrec`):
/// one cell search and one set of weights, then the scheme kernel on each
/// variable's records. Each variable goes through exactly the operations of
/// [`eval_n`] on its own table, so the results are bit-identical.
/// `values[v]`, `grads[v * N + k]`.
#[inline(never)]
fn multi_n<
    T: Real,
    const N: usize,
    const C: usize,
    const H: usize,
    const Q: usize,
    const Q4: usize,
    const GRAD: bool,
    const S: u8,
>(
    inner: &Inner,
    vrec: usize,
    x: &[T],
    values: &mut [T],
    grads: &mut [T],
) -> Result<AxisMask, TableError> {
    let z = T::zero();
    let (mut wh, mut wdh, mut wl, mut wdl) = ([[z; 4]; N], [[z; 4]; N], [[z; 2]; N], [[z; 2]; N]);
    let ws = (&mut wh, &mut wdh, &mut wl, &mut wdl);
    let (base, mask) = cell_weights::<T, N, GRAD, S, false>(inner, x, &mut [0; MAX_DIMS], ws)?;
    let w = AllWeights {
        h: &wh,
        dh: &wdh,
        l: &wl,
        dl: &wdl,
    };
    for (v, out) in values.iter_mut().enumerate() {
        let g: &mut [T] = if GRAD {
            &mut grads[v * N..(v + 1) * N]
        } else {
            &mut []
        };
        *out = apply::<T, N, C, H, Q, Q4, GRAD, S>(inner, base + v * vrec, &w, g);
    }
    Ok(mask)
}

#[inline(always)]
fn multi_s<T: Real, const GRAD: bool, const S: u8>(
    inner: &Inner,
    vrec: usize,
    x: &[T],
    values: &mut [T],
    grads: &mut [T],
) -> Result<AxisMask, TableError> {
    match inner.axes.len() {
        1 => multi_n::<T, 1, 2, 1, 1, 1, GRAD, S>(inner, vrec, x, values, grads),
        2 => multi_n::<T, 2, 4, 2, 4, 1, GRAD, S>(inner, vrec, x, values, grads),
        3 => multi_n::<T, 3, 8, 4, 16, 4, GRAD, S>(inner, vrec, x, values, grads),
        4 => multi_n::<T, 4, 16, 8, 64, 16, GRAD, S>(inner, vrec, x, values, grads),
        5 => multi_n::<T, 5, 32, 16, 256, 64, GRAD, S>(inner, vrec, x, values, grads),
        _ => multi_n::<T, 6, 64, 32, 1024, 256, GRAD, S>(inner, vrec, x, values, grads),
    }
}

/// Dispatch a multi-variable evaluation on scheme and dimension count.
/// `values.len()` is the variable count; `x.len() == ndim` and, when
/// `GRAD`, `grads.len() >= values.len() * ndim` are checked by the caller.
#[inline]
pub(crate) fn eval_multi<T: Real, const GRAD: bool>(
    inner: &Inner,
    vrec: usize,
    x: &[T],
    values: &mut [T],
    grads: &mut [T],
) -> Result<AxisMask, TableError> {
    match inner.opts.scheme {
        Scheme::TensorHermite => multi_s::<T, GRAD, TENSOR>(inner, vrec, x, values, grads),
        Scheme::Draper => multi_s::<T, GRAD, DRAPER>(inner, vrec, x, values, grads),
        Scheme::Linear => multi_s::<T, GRAD, LINEAR>(inner, vrec, x, values, grads),
    }
}

#[inline(always)]
fn eval_s<T: Real, const GRAD: bool, const S: u8, const HINT: bool>(
    inner: &Inner,
    x: &[T],
    grad: &mut [T],
    hints: &mut [usize; MAX_DIMS],
) -> Result<(T, AxisMask), TableError> {
    match inner.axes.len() {
        1 => eval_n::<T, 1, 2, 1, 1, 1, GRAD, S, HINT>(inner, x, grad, hints),
        2 => eval_n::<T, 2, 4, 2, 4, 1, GRAD, S, HINT>(inner, x, grad, hints),
        3 => eval_n::<T, 3, 8, 4, 16, 4, GRAD, S, HINT>(inner, x, grad, hints),
        4 => eval_n::<T, 4, 16, 8, 64, 16, GRAD, S, HINT>(inner, x, grad, hints),
        5 => eval_n::<T, 5, 32, 16, 256, 64, GRAD, S, HINT>(inner, x, grad, hints),
        _ => eval_n::<T, 6, 64, 32, 1024, 256, GRAD, S, HINT>(inner, x, grad, hints),
    }
}

/// Dispatch on the table's scheme and dimension count. `x.len() == ndim`
/// and, when `GRAD`, `grad.len() >= ndim` are checked by the caller.
#[inline]
pub(crate) fn eval<T: Real, const GRAD: bool>(
    inner: &Inner,
    x: &[T],
    grad: &mut [T],
    hints: Option<&mut [usize; MAX_DIMS]>,
) -> Result<(T, AxisMask), TableError> {
    match (inner.opts.scheme, hints) {
        (Scheme::TensorHermite, None) => {
            eval_s::<T, GRAD, TENSOR, false>(inner, x, grad, &mut [0; MAX_DIMS])
        }
        (Scheme::Draper, None) => {
            eval_s::<T, GRAD, DRAPER, false>(inner, x, grad, &mut [0; MAX_DIMS])
        }
        (Scheme::Linear, None) => {
            eval_s::<T, GRAD, LINEAR, false>(inner, x, grad, &mut [0; MAX_DIMS])
        }
        (Scheme::TensorHermite, Some(h)) => eval_s::<T, GRAD, TENSOR, true>(inner, x, grad, h),
        (Scheme::Draper, Some(h)) => eval_s::<T, GRAD, DRAPER, true>(inner, x, grad, h),
        (Scheme::Linear, Some(h)) => eval_s::<T, GRAD, LINEAR, true>(inner, x, grad, h),
    }
}
