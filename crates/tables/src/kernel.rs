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

#[cfg(target_arch = "x86_64")]
mod avx2;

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
    let xr = xk.re();
    if xr.is_nan() {
        return Err(TableError::NanCoordinate {
            table: inner.name.clone(),
            axis: ax.name().to_string(),
        });
    }
    let (i, x0, x1, inv_h) = ax.locate(xr, hint);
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

/// The weights of axis `a` laid out over the lanes of a 4 x 4 block row
/// with corner `c` along `a` (lanes = derivative masks, `a` in bit 1).
#[inline(always)]
fn lanes_a<T: Real>(w: &[T; 4], c: usize) -> [T; 4] {
    [w[c], w[c], w[c + 2], w[c + 2]]
}

/// The weights of axis `b` over the lanes of a block row with corner `c`
/// along `b` (`b` in lane bit 0).
#[inline(always)]
fn lanes_b<T: Real>(w: &[T; 4], c: usize) -> [T; 4] {
    [w[c], w[c + 2], w[c], w[c + 2]]
}

#[inline(always)]
fn mul_add4<T: Real>(x: &[T], a: &[T; 4], y: &[T], b: &[T; 4]) -> [T; 4] {
    std::array::from_fn(|l| x[l] * a[l] + y[l] * b[l])
}

/// Contract the two corner rows along axis `a` of a 4 x 4 block (rows =
/// corners over the last two axes `a`, `b`, `a` in bit 0; lanes =
/// derivative masks, `a` in bit 1) with `a`'s lane weights `wa0`, `wa1`
/// (corner 0, corner 1): one 4-lane partial sum per corner along `b`.
#[inline(always)]
fn fold_a<T: Real>(x: &[T], wa0: &[T; 4], wa1: &[T; 4]) -> [[T; 4]; 2] {
    let x = &x[..16];
    [
        mul_add4(&x[0..4], wa0, &x[4..8], wa1),
        mul_add4(&x[8..12], wa0, &x[12..16], wa1),
    ]
}

/// Finish a block: weight the two partial sums with `b`'s lane weights and
/// add the lanes, `(l0 + l1) + (l2 + l3)` (a fixed order, so the value-only
/// and the value+gradient kernels give the same bits).
#[inline(always)]
fn fold_b<T: Real>(u: &[[T; 4]; 2], wb0: &[T; 4], wb1: &[T; 4]) -> T {
    let p = mul_add4(&u[0], wb0, &u[1], wb1);
    (p[0] + p[1]) + (p[2] + p[3])
}

/// Tensor-product cubic Hermite. Node records hold the `2^N` mixed partial
/// derivatives, ordered by derivative mask with axis 0 in the most
/// significant bit. The `4^N` (corner, derivative) tensor is contracted axis
/// by axis (axis 0 first, read straight from the table), the gradient
/// carried forward alongside, until two axes remain (N >= 3); the last
/// `4 x 4` block is then summed against the outer product of the last two
/// axes' weights (one weight block for the value and every gradient
/// component carried so far, one per last axis for their derivatives).
/// `Q = 4^(N-1)`, `Q4 = Q/4`.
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
    debug_assert!(base + off[C - 1] + C <= data.len());
    macro_rules! pair {
        ($cp:expr) => {{
            let cp: usize = $cp;
            // SAFETY: `base` is the lower-corner record of a cell (every cell
            // index is at most len - 2 on its axis) and `off[c]` the offset of
            // corner `c` from it, so the furthest record read,
            // `base + off[C - 1] .. + C`, ends at or before the end of the last
            // node's record (also for a MultiTable, whose records interleave
            // the variables).
            let (a, b) = unsafe {
                (
                    data.get_unchecked(base + off[2 * cp]..base + off[2 * cp] + C),
                    data.get_unchecked(base + off[2 * cp + 1]..base + off[2 * cp + 1] + C),
                )
            };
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
        }};
    }
    for cp in 0..half {
        pair!(cp);
    }
    let mut vb = [z; Q4];
    let mut gb = [[z; Q4]; N];
    // Ping-pong between the a (size Q) and b (size Q4) buffers, down to
    // two remaining axes (N >= 3) or to one value (N <= 2).
    let stop = if N >= 3 { N - 2 } else { N };
    let mut size = Q;
    let mut len = half;
    for k in 1..stop {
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
    // After `stop - 1` stages the data are in b when that count is odd.
    let in_b = stop % 2 == 0;
    if N >= 3 {
        let (a, b) = (N - 2, N - 1);
        let (wa, wb) = (&w.h[a], &w.h[b]);
        let (a0, a1) = (lanes_a(wa, 0), lanes_a(wa, 1));
        let (b0, b1) = (lanes_b(wb, 0), lanes_b(wb, 1));
        let v: &[T] = if in_b { &vb[..] } else { &va[..] };
        let u = fold_a(v, &a0, &a1);
        if GRAD {
            for j in 0..a {
                let gj: &[T] = if in_b { &gb[j][..] } else { &ga[j][..] };
                grad[j] = fold_b(&fold_a(gj, &a0, &a1), &b0, &b1);
            }
            let (da, db) = (&w.dh[a], &w.dh[b]);
            let ua = fold_a(v, &lanes_a(da, 0), &lanes_a(da, 1));
            grad[a] = fold_b(&ua, &b0, &b1);
            grad[b] = fold_b(&u, &lanes_b(db, 0), &lanes_b(db, 1));
        }
        return fold_b(&u, &b0, &b1);
    }
    if GRAD {
        for k in 0..N {
            grad[k] = if in_b { gb[k][0] } else { ga[k][0] };
        }
    }
    if in_b { vb[0] } else { va[0] }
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

/// One evaluation with const dimension count and scheme (the body of
/// [`eval_n`] and [`eval_n_avx2`]).
#[inline(always)]
fn eval_body<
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
#[inline(always)]
fn multi_body<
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

/// [`eval_body`] for the baseline target. Not inlined into the dispatcher,
/// so each (dimension, scheme) pair gets a stack frame sized for itself only
/// (the 6-D tensor scratch is ~56 kB).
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
    eval_body::<T, N, C, H, Q, Q4, GRAD, S, HINT>(inner, x, grad, hints)
}

/// [`eval_body`] compiled with AVX2 enabled (wider vectors and three-operand
/// instructions; no FMA, so the same operations and the same bits as
/// [`eval_n`]). Only called when the CPU reports AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
fn eval_n_avx2<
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
    eval_body::<T, N, C, H, Q, Q4, GRAD, S, HINT>(inner, x, grad, hints)
}

/// Pick the AVX2 or the baseline instantiation of [`eval_body`].
#[inline(always)]
fn eval_nd<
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
    #[cfg(target_arch = "x86_64")]
    if inner.simd {
        // SAFETY: `inner.simd` is set only when the CPU reports AVX2
        // (`simd_enabled`).
        return unsafe { eval_n_avx2::<T, N, C, H, Q, Q4, GRAD, S, HINT>(inner, x, grad, hints) };
    }
    eval_n::<T, N, C, H, Q, Q4, GRAD, S, HINT>(inner, x, grad, hints)
}

/// [`multi_body`] for the baseline target.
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
    multi_body::<T, N, C, H, Q, Q4, GRAD, S>(inner, vrec, x, values, grads)
}

/// [`multi_body`] compiled with AVX2 enabled (same bits as [`multi_n`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
fn multi_n_avx2<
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
    multi_body::<T, N, C, H, Q, Q4, GRAD, S>(inner, vrec, x, values, grads)
}

/// Pick the AVX2 or the baseline instantiation of [`multi_body`].
#[inline(always)]
fn multi_nd<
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
    #[cfg(target_arch = "x86_64")]
    if inner.simd {
        // SAFETY: `inner.simd` is set only when the CPU reports AVX2.
        return unsafe {
            multi_n_avx2::<T, N, C, H, Q, Q4, GRAD, S>(inner, vrec, x, values, grads)
        };
    }
    multi_n::<T, N, C, H, Q, Q4, GRAD, S>(inner, vrec, x, values, grads)
}

/// Whether tables built in this process use the AVX2 instantiation of the
/// kernels: the CPU reports AVX2 (x86_64) and the environment variable
/// `HSV_TABLES_SIMD` is not `0` (to time or test the baseline path).
/// Detected once per process. Either path gives the same bits.
pub(crate) fn simd_enabled() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| {
        let allowed = std::env::var("HSV_TABLES_SIMD").map_or(true, |v| v.trim() != "0");
        #[cfg(target_arch = "x86_64")]
        let cpu = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let cpu = false;
        allowed && cpu
    })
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
        1 => multi_nd::<T, 1, 2, 1, 1, 1, GRAD, S>(inner, vrec, x, values, grads),
        2 => multi_nd::<T, 2, 4, 2, 4, 1, GRAD, S>(inner, vrec, x, values, grads),
        3 => multi_nd::<T, 3, 8, 4, 16, 4, GRAD, S>(inner, vrec, x, values, grads),
        4 => multi_nd::<T, 4, 16, 8, 64, 16, GRAD, S>(inner, vrec, x, values, grads),
        5 => multi_nd::<T, 5, 32, 16, 256, 64, GRAD, S>(inner, vrec, x, values, grads),
        _ => multi_nd::<T, 6, 64, 32, 1024, 256, GRAD, S>(inner, vrec, x, values, grads),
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
        1 => eval_nd::<T, 1, 2, 1, 1, 1, GRAD, S, HINT>(inner, x, grad, hints),
        2 => eval_nd::<T, 2, 4, 2, 4, 1, GRAD, S, HINT>(inner, x, grad, hints),
        3 => eval_nd::<T, 3, 8, 4, 16, 4, GRAD, S, HINT>(inner, x, grad, hints),
        4 => eval_nd::<T, 4, 16, 8, 64, 16, GRAD, S, HINT>(inner, x, grad, hints),
        5 => eval_nd::<T, 5, 32, 16, 256, 64, GRAD, S, HINT>(inner, x, grad, hints),
        _ => eval_nd::<T, 6, 64, 32, 1024, 256, GRAD, S, HINT>(inner, x, grad, hints),
    }
}

/// The `f64` entry of [`Table`](crate::Table): the AVX2 kernel of the 3-D
/// tensor scheme when the CPU has AVX2, otherwise [`eval`] (the same bits
/// either way).
#[inline]
pub(crate) fn eval_f64<const GRAD: bool>(
    inner: &Inner,
    x: &[f64],
    grad: &mut [f64],
    hints: Option<&mut [usize; MAX_DIMS]>,
) -> Result<(f64, AxisMask), TableError> {
    #[cfg(target_arch = "x86_64")]
    if inner.simd && inner.axes.len() == 3 {
        // SAFETY: `inner.simd` is set only when the CPU reports AVX2.
        match (inner.opts.scheme, hints) {
            (Scheme::TensorHermite, None) => {
                return unsafe { avx2::eval3::<GRAD, false>(inner, x, grad, &mut [0; MAX_DIMS]) };
            }
            (Scheme::TensorHermite, Some(h)) => {
                return unsafe { avx2::eval3::<GRAD, true>(inner, x, grad, h) };
            }
            (Scheme::Draper, None) => {
                return unsafe {
                    avx2::eval3_draper::<GRAD, false>(inner, x, grad, &mut [0; MAX_DIMS])
                };
            }
            (Scheme::Draper, Some(h)) => {
                return unsafe { avx2::eval3_draper::<GRAD, true>(inner, x, grad, h) };
            }
            (Scheme::Linear, h) => return eval::<f64, GRAD>(inner, x, grad, h),
        }
    }
    eval::<f64, GRAD>(inner, x, grad, hints)
}

/// The `f64` entry of [`crate::MultiTable`] (see [`eval_f64`]).
#[inline]
pub(crate) fn eval_multi_f64<const GRAD: bool>(
    inner: &Inner,
    vrec: usize,
    x: &[f64],
    values: &mut [f64],
    grads: &mut [f64],
) -> Result<AxisMask, TableError> {
    #[cfg(target_arch = "x86_64")]
    if inner.simd && inner.axes.len() == 3 && inner.opts.scheme != Scheme::Linear {
        // SAFETY: `inner.simd` is set only when the CPU reports AVX2.
        return unsafe { avx2::multi3::<GRAD>(inner, vrec, x, values, grads) };
    }
    eval_multi::<f64, GRAD>(inner, vrec, x, values, grads)
}

/// The `f64` entry of a [`crate::MultiTable`] with a degenerate last axis
/// (`flat`, see [`crate::degenerate`]): the AVX2 kernel on its 2-D cell
/// blocks when the CPU has AVX2 (the bits of [`eval_multi_f64`], up to the
/// sign of an exact zero), otherwise [`eval_multi_f64`].
#[inline]
pub(crate) fn eval_flat_f64<const GRAD: bool>(
    inner: &Inner,
    flat: &crate::degenerate::DegenerateLast,
    vrec: usize,
    x: &[f64],
    values: &mut [f64],
    grads: &mut [f64],
) -> Result<AxisMask, TableError> {
    #[cfg(target_arch = "x86_64")]
    if inner.simd {
        // SAFETY: `inner.simd` is set only when the CPU reports AVX2.
        return unsafe { avx2::flat3::<GRAD>(inner, flat, vrec, x, values, grads) };
    }
    let _ = flat;
    eval_multi_f64::<GRAD>(inner, vrec, x, values, grads)
}

/// Two flat tables (3-D, degenerate last axis, the same axes 0 and 2) at
/// one point with one set of weights (AVX2, see [`crate::TablePair`]):
/// `false` (nothing written) when the CPU lacks AVX2 or a coordinate is out
/// of range or NaN, and the caller evaluates each table on its own.
/// `x.len() == 3`, `va`, `vb` hold each table's variable count and, when
/// `GRAD`, `ga`, `gb` three times that (checked by the caller).
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn pair_f64<const GRAD: bool>(
    a: (&Inner, &crate::degenerate::DegenerateLast),
    b: (&Inner, &crate::degenerate::DegenerateLast),
    x: &[f64],
    va: &mut [f64],
    ga: &mut [f64],
    vb: &mut [f64],
    gb: &mut [f64],
) -> bool {
    #[cfg(target_arch = "x86_64")]
    if a.0.simd && b.0.simd {
        // SAFETY: `simd` is set only when the CPU reports AVX2.
        return unsafe { avx2::pair3::<GRAD>(a, b, x, va, ga, vb, gb) };
    }
    let _ = (a, b, x, va, ga, vb, gb);
    false
}

/// The 3-D tensor-product record block at `base` contracted over axes 0
/// and 1 with their value weights `h0`, `h1`: the two 4-lane partial sums
/// (axis-2 corner 0 and 1; lanes = derivative masks over axes 1 and 2) of
/// [`tensor`] for `N = 3` after its stage 0 and `fold_a`, by the same
/// operations in the same order (the AVX2 kernel computes the same lanes).
/// [`section3_eval`] finishes the contraction for any point of the block's
/// axis-2 cell.
#[inline(always)]
fn section3_sums(inner: &Inner, base: usize, h0: &[f64; 4], h1: &[f64; 4]) -> [[f64; 4]; 2] {
    let data = &inner.data[..];
    let off = &inner.corner_off;
    let mut va = [0.0; 16];
    for cp in 0..4 {
        let a = &data[base + off[2 * cp]..][..8];
        let b = &data[base + off[2 * cp + 1]..][..8];
        for m in 0..4 {
            va[cp * 4 + m] = a[m] * h0[0] + b[m] * h0[1] + a[4 + m] * h0[2] + b[4 + m] * h0[3];
        }
    }
    fold_a(&va, &lanes_a(h1, 0), &lanes_a(h1, 1))
}

/// [`section3_sums`] for `nv` variables, baseline target.
#[inline(never)]
fn section3_sums_base(
    inner: &Inner,
    base: usize,
    vrec: usize,
    h0: &[f64; 4],
    h1: &[f64; 4],
    out: &mut [[[f64; 4]; 2]],
) {
    for (v, o) in out.iter_mut().enumerate() {
        *o = section3_sums(inner, base + v * vrec, h0, h1);
    }
}

/// Value and axis-2 derivative from the partial sums `u` of
/// [`section3_sums`] and the axis-2 weights `w`: the last fold of
/// [`tensor`] (`fold_b`, lanes added `(l0 + l1) + (l2 + l3)`), so the same
/// bits as the full kernel's value and `grad[2]`.
#[inline(always)]
fn section3_eval(u: &[[f64; 4]; 2], h2: &[f64; 4], dh2: &[f64; 4]) -> (f64, f64) {
    (
        fold_b(u, &lanes_b(h2, 0), &lanes_b(h2, 1)),
        fold_b(u, &lanes_b(dh2, 0), &lanes_b(dh2, 1)),
    )
}

/// [`section3_eval`] for every variable of `sums` (`values[v]`, `dlast[v]`),
/// through the AVX2 kernel when the table uses it (the same bits).
#[inline(always)]
pub(crate) fn section3_eval_all(
    inner: &Inner,
    sums: &[[[f64; 4]; 2]],
    h2: &[f64; 4],
    dh2: &[f64; 4],
    values: &mut [f64],
    dlast: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    if inner.simd {
        // SAFETY: `inner.simd` is set only when the CPU reports AVX2.
        unsafe { avx2::section3_eval(sums, h2, dh2, values, dlast) };
        return;
    }
    for ((u, v), d) in sums.iter().zip(values.iter_mut()).zip(dlast.iter_mut()) {
        (*v, *d) = section3_eval(u, h2, dh2);
    }
}

/// Weights of axis `k` of a 3-D tensor table at `xk`: `(cell, value
/// weights, derivative weights, out of range)` (the generic per-axis code,
/// which gives the same bits as the AVX2 kernel's lane-packed weights).
#[inline(always)]
#[allow(clippy::type_complexity)]
pub(crate) fn tensor_axis(
    inner: &Inner,
    k: usize,
    xk: f64,
) -> Result<(usize, [f64; 4], [f64; 4], bool), TableError> {
    let (i, w, out) = axis_weights::<f64, TENSOR>(inner, k, xk, None)?;
    Ok((i, w.h, w.dh, out))
}

/// [`tensor_axis`] without the derivative weights (what the sections' fixed
/// axes need): `(cell, value weights, out of range)`, the same bits.
#[inline(always)]
pub(crate) fn tensor_axis_values(
    inner: &Inner,
    k: usize,
    xk: f64,
) -> Result<(usize, [f64; 4], bool), TableError> {
    let (i, w, out) = axis_weights::<f64, TENSOR>(inner, k, xk, None)?;
    Ok((i, w.h, out))
}

/// The cubic in the axis-2 coordinate `t` on a cell of width `h` from the
/// partial sums `u` of [`section3_sums`]: the coefficients of `1, t, t^2,
/// t^3` of the cubic Hermite with end values `v_c = u_c[0] + u_c[2]` and end
/// slopes (per unit `t`) `s_c = (u_c[1] + u_c[3]) h` (the lanes of `u`:
/// axis-2 value and slope terms, lanes 0, 2 and 1, 3 the middle axis' value
/// and slope terms, both already weighted). With `h00 = 1 - 3t^2 + 2t^3`,
/// `h01 = 3t^2 - 2t^3`, `h10 = t - 2t^2 + t^3`, `h11 = t^3 - t^2`:
/// `[v0, s0, 3 (v1 - v0) - 2 s0 - s1, 2 (v0 - v1) + s0 + s1]`.
#[inline(always)]
fn section3_cubic(u: &[[f64; 4]; 2], h: f64) -> [f64; 4] {
    let v0 = u[0][0] + u[0][2];
    let v1 = u[1][0] + u[1][2];
    let s0 = (u[0][1] + u[0][3]) * h;
    let s1 = (u[1][1] + u[1][3]) * h;
    [
        v0,
        s0,
        3.0 * (v1 - v0) - 2.0 * s0 - s1,
        2.0 * (v0 - v1) + s0 + s1,
    ]
}

/// [`section3_cubic`] for every variable of `sums` into `coef`.
#[inline(always)]
pub(crate) fn section3_cubics(sums: &[[[f64; 4]; 2]], h: f64, coef: &mut [[f64; 4]]) {
    for (c, u) in coef.iter_mut().zip(sums.iter()) {
        *c = section3_cubic(u, h);
    }
}

/// The base offset of the record block of the 3-D cell `(i0, i1, i2)`.
#[inline(always)]
fn section3_base(inner: &Inner, i0: usize, i1: usize, i2: usize) -> usize {
    let st = &inner.node_stride;
    (i0 * st[0] + i1 * st[1] + i2 * st[2]) * inner.rec + inner.start
}

/// The partial sums of [`section3_sums`] for the first `out.len()`
/// variables of a 3-D tensor table (records `vrec` apart) on the cell
/// `(i0, i1, i2)`, with the value weights `h0`, `h1` of axes 0 and 1.
pub(crate) fn section3_build(
    inner: &Inner,
    vrec: usize,
    (i0, h0): (usize, &[f64; 4]),
    (i1, h1): (usize, &[f64; 4]),
    i2: usize,
    out: &mut [[[f64; 4]; 2]],
) {
    let base = section3_base(inner, i0, i1, i2);
    #[cfg(target_arch = "x86_64")]
    if inner.simd {
        // SAFETY: `inner.simd` is set only when the CPU reports AVX2.
        unsafe { avx2::section3_sums::<false>(inner, base, vrec, h0, h1, 0.0, out, &mut []) };
        return;
    }
    section3_sums_base(inner, base, vrec, h0, h1, out);
}

/// [`section3_build`] and, from the same partial sums, each variable's cubic
/// on the axis-2 cell of width `h` ([`section3_cubics`], the same bits) into
/// `coef` (as long as `out`).
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn section3_build_cubics(
    inner: &Inner,
    vrec: usize,
    (i0, h0): (usize, &[f64; 4]),
    (i1, h1): (usize, &[f64; 4]),
    i2: usize,
    h: f64,
    out: &mut [[[f64; 4]; 2]],
    coef: &mut [[f64; 4]],
) {
    assert!(coef.len() >= out.len());
    let base = section3_base(inner, i0, i1, i2);
    #[cfg(target_arch = "x86_64")]
    if inner.simd {
        // SAFETY: `inner.simd` is set only when the CPU reports AVX2, and
        // `coef` is at least as long as `out` (asserted above).
        unsafe { avx2::section3_sums::<true>(inner, base, vrec, h0, h1, h, out, coef) };
        return;
    }
    section3_sums_base(inner, base, vrec, h0, h1, out);
    section3_cubics(out, h, coef);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Axis, Extrapolate, MultiTable, Table, TableOptions};
    use rand::{Rng, SeedableRng};

    /// A copy of `inner` with the SIMD flag set to `simd`.
    fn with_simd(inner: &Inner, simd: bool) -> Inner {
        Inner {
            name: inner.name.clone(),
            axes: inner.axes.clone(),
            opts: inner.opts,
            rec: inner.rec,
            data: inner.data.clone(),
            start: inner.start,
            node_stride: inner.node_stride,
            corner_off: inner.corner_off,
            simd,
        }
    }

    /// The sections' AVX2 contraction and cubics ([`section3_build_cubics`])
    /// give the same bits as the baseline ones, and the cubics those of
    /// [`section3_cubics`] on the partial sums.
    #[test]
    fn section_cubics_avx2_and_baseline_give_the_same_bits() {
        if !simd_enabled() {
            eprintln!("no AVX2 on this CPU (or HSV_TABLES_SIMD=0): nothing to compare");
            return;
        }
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..20 {
            let axes: Vec<Axis> = (0..3)
                .map(|k| {
                    let n = r.random_range(2..6usize);
                    let mut p = vec![r.random_range(-1.0..1.0)];
                    for _ in 1..n {
                        let last = p[p.len() - 1];
                        p.push(last + r.random_range(0.1..1.5));
                    }
                    Axis::new(&format!("x{k}"), p).unwrap()
                })
                .collect();
            let total: usize = axes.iter().map(Axis::len).product();
            let vars: Vec<(String, Vec<f64>)> = (0..3)
                .map(|v| {
                    let vals = (0..total).map(|_| r.random_range(-1.0..1.0)).collect();
                    (format!("v{v}"), vals)
                })
                .collect();
            let opts = TableOptions::scheme(Scheme::TensorHermite);
            let m = MultiTable::new("m", axes.clone(), vars, opts).unwrap();
            // one variable's record: 2^3 f64 (the node record holds the three)
            let vrec = m.inner().rec / 3;
            let (fast, base) = (with_simd(m.inner(), true), with_simd(m.inner(), false));
            for _ in 0..100 {
                let x: Vec<f64> = axes
                    .iter()
                    .map(|a| a.lo() + r.random_range(0.0..1.0) * (a.hi() - a.lo()))
                    .collect();
                let a0 = tensor_axis_values(&base, 0, x[0]).unwrap();
                let a1 = tensor_axis_values(&base, 1, x[1]).unwrap();
                let (i2, lo, hi, _) = axes[2].locate(x[2], None);
                let h = hi - lo;
                let (mut sf, mut sb) = ([[[0.0; 4]; 2]; 3], [[[0.0; 4]; 2]; 3]);
                let (mut cf, mut cb, mut cs) = ([[0.0; 4]; 3], [[0.0; 4]; 3], [[0.0; 4]; 3]);
                let (w0, w1) = ((a0.0, &a0.1), (a1.0, &a1.1));
                section3_build_cubics(&fast, vrec, w0, w1, i2, h, &mut sf, &mut cf);
                section3_build_cubics(&base, vrec, w0, w1, i2, h, &mut sb, &mut cb);
                section3_cubics(&sf, h, &mut cs);
                let bits = |c: &[[f64; 4]; 3]| c.map(|v| v.map(f64::to_bits));
                assert_eq!(
                    sf.map(|u| u.map(|l| l.map(f64::to_bits))),
                    sb.map(|u| u.map(|l| l.map(f64::to_bits)))
                );
                assert_eq!(bits(&cf), bits(&cb));
                assert_eq!(bits(&cf), bits(&cs));
            }
        }
    }

    /// The AVX2 instantiations (the generic kernels compiled with AVX2 and
    /// the 3-D tensor intrinsics kernel) give the same bits as the baseline
    /// ones, for every scheme, 1-4 D, hinted or not, single and multi.
    #[test]
    fn avx2_and_baseline_paths_give_the_same_bits() {
        if !simd_enabled() {
            eprintln!("no AVX2 on this CPU (or HSV_TABLES_SIMD=0): nothing to compare");
            return;
        }
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for nd in 1..=4usize {
            for scheme in [Scheme::TensorHermite, Scheme::Draper, Scheme::Linear] {
                for ex in [Extrapolate::Clamp, Extrapolate::LinearExtrapolate] {
                    // Non-uniform and uniform axes (the O(1) and the bucket search).
                    let axes: Vec<Axis> = (0..nd)
                        .map(|k| {
                            let n = r.random_range(2..7usize);
                            let mut p = vec![r.random_range(-1.0..1.0)];
                            let step = r.random_range(0.1..1.5);
                            let uniform = r.random_bool(0.5);
                            for _ in 1..n {
                                let last = p[p.len() - 1];
                                p.push(if uniform {
                                    p[0] + p.len() as f64 * step
                                } else {
                                    last + r.random_range(0.1..1.5)
                                });
                            }
                            Axis::new(&format!("x{k}"), p).unwrap()
                        })
                        .collect();
                    let total: usize = axes.iter().map(Axis::len).product();
                    let vals: Vec<f64> = (0..total).map(|_| r.random_range(-1.0..1.0)).collect();
                    let opts = TableOptions::scheme(scheme).with_extrapolate_all(ex);
                    let t = Table::new("f", axes.clone(), vals.clone(), opts).unwrap();
                    let m = MultiTable::new(
                        "m",
                        axes.clone(),
                        vec![("a".into(), vals.clone()), ("b".into(), vals)],
                        opts,
                    )
                    .unwrap();
                    let (fast, base) = (with_simd(t.inner(), true), with_simd(t.inner(), false));
                    let (mfast, mbase) = (with_simd(m.inner(), true), with_simd(m.inner(), false));
                    let (mut hf, mut hb) = ([0usize; MAX_DIMS], [0usize; MAX_DIMS]);
                    for _ in 0..400 {
                        // Random points inside and outside, some exactly on nodes
                        // (the first and the last included).
                        let x: Vec<f64> = axes
                            .iter()
                            .map(|a| {
                                if r.random_bool(0.25) {
                                    a.points()[r.random_range(0..a.len())]
                                } else {
                                    a.lo() + r.random_range(-0.1..1.1) * (a.hi() - a.lo())
                                }
                            })
                            .collect();
                        let (mut gf, mut gb) = ([0.0; 6], [0.0; 6]);
                        let vf = eval_f64::<true>(&fast, &x, &mut gf, None).unwrap();
                        let vb = eval_f64::<true>(&base, &x, &mut gb, None).unwrap();
                        assert_eq!(vf.0.to_bits(), vb.0.to_bits());
                        assert_eq!(vf.1, vb.1);
                        assert_eq!(gf.map(f64::to_bits), gb.map(f64::to_bits));
                        let hv = eval_f64::<false>(&fast, &x, &mut [], Some(&mut hf)).unwrap();
                        let hbv = eval_f64::<false>(&base, &x, &mut [], Some(&mut hb)).unwrap();
                        assert_eq!(hv.0.to_bits(), vb.0.to_bits());
                        assert_eq!(hbv.0.to_bits(), vb.0.to_bits());
                        let (mut mvf, mut mgf) = ([0.0; 2], [0.0; 12]);
                        let (mut mvb, mut mgb) = ([0.0; 2], [0.0; 12]);
                        eval_multi_f64::<true>(&mfast, t.inner().rec, &x, &mut mvf, &mut mgf)
                            .unwrap();
                        eval_multi_f64::<true>(&mbase, t.inner().rec, &x, &mut mvb, &mut mgb)
                            .unwrap();
                        assert_eq!(mvf.map(f64::to_bits), mvb.map(f64::to_bits));
                        assert_eq!(mgf.map(f64::to_bits), mgb.map(f64::to_bits));
                        assert_eq!(mvf[0].to_bits(), vb.0.to_bits());
                    }
                }
            }
        }
    }
}
