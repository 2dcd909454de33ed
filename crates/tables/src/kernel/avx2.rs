//! AVX2 kernels of the 3-D tensor-product cubic Hermite and of the 3-D
//! Draper dimension reduction for `f64`, the common case (aero and
//! propulsion tables on Mach, alpha, altitude or throttle). Written with
//! `std::arch` intrinsics:
//!
//! * for a point inside the table on every axis (the common case), the
//!   three axes' 1-D weights are computed together, one axis per vector
//!   lane (`fast_weights3`), and stay in registers; any other point (out of
//!   range on some axis, or NaN) goes through the per-axis code of the
//!   generic kernel, which applies the out-of-range policies and reports
//!   the errors;
//! * tensor: the stage-0 records stay in 256-bit registers (one 4-lane
//!   vector per half record) and the last two axes are folded without
//!   horizontal shuffles until the very end;
//! * Draper: the four axis-0 splines run in the four lanes (the corner
//!   records transposed), the two axis-1 splines with their gradient
//!   entries in lane pairs, and the last spline gives the value and the
//!   three gradient components in one vector.
//!
//! They perform exactly the operations of the generic kernels
//! ([`super::tensor`], [`super::draper`] and the inside branch of
//! [`super::axis_weights`] with `N = 3`), each lane in the generic order,
//! with separate multiplies and adds (no FMA): the results are the same
//! bits, which the tests check (AVX2 against the baseline path on random
//! tables with uniform and non-uniform axes, points inside, outside and on
//! nodes; `MultiTable` against `Table`; and against naive references in
//! `tests/kernel_equivalence.rs` and `tests/draper_reference.rs`).
//!
//! Only called after `is_x86_feature_detected!("avx2")` (see
//! [`super::simd_enabled`]).

#![allow(unsafe_op_in_unsafe_fn)]

use super::{AllWeights, DRAPER, TENSOR, Weights, axis_weights, cell_weights};
use crate::degenerate::{BLOCK, DegenerateLast};
use crate::options::Scheme;
use crate::table::{AxisMask, Inner};
use crate::{MAX_DIMS, TableError};
use std::arch::x86_64::*;

// The helpers below are `unsafe fn`s without `#[target_feature]`, forced
// inline into the `#[target_feature(enable = "avx2")]` entry points (the
// only callers), so that the weights and partial sums stay in registers
// (a `#[target_feature]` function cannot be `#[inline(always)]`). Safety
// contract of every one of them: the CPU has AVX2 (the callers run only
// after `is_x86_feature_detected!("avx2")`), and pointer arguments point
// at the documented number of `f64`.

/// The 4 x 4 block after stage 0 (rows = corners over axes 1, 2, axis 1
/// in bit 0; lanes = derivative masks over axes 1, 2, axis 1 in bit 1),
/// one vector per row.
type Block = [__m256d; 4];

/// `x * a + y * b`, lane by lane (the generic `mul_add4`).
#[inline(always)]
unsafe fn mul_add(x: __m256d, a: __m256d, y: __m256d, b: __m256d) -> __m256d {
    _mm256_add_pd(_mm256_mul_pd(x, a), _mm256_mul_pd(y, b))
}

/// The generic `fold_a`: contract the rows along axis 1.
#[inline(always)]
unsafe fn fold_a(x: &Block, wa0: __m256d, wa1: __m256d) -> [__m256d; 2] {
    [mul_add(x[0], wa0, x[1], wa1), mul_add(x[2], wa0, x[3], wa1)]
}

/// The generic `fold_b` before its lane sum.
#[inline(always)]
unsafe fn fold_b(u: &[__m256d; 2], wb0: __m256d, wb1: __m256d) -> __m256d {
    mul_add(u[0], wb0, u[1], wb1)
}

/// Lane weights of axis 1 (`lanes_a`) and axis 2 (`lanes_b`) for corner 0
/// and corner 1, from the 4 weights `[c0 value, c1 value, c0 slope, c1 slope]`.
#[inline(always)]
unsafe fn lanes(w: &[f64; 4]) -> ([__m256d; 2], [__m256d; 2]) {
    // SAFETY: reads the 4 f64 of a [f64; 4].
    let v = unsafe { _mm256_loadu_pd(w.as_ptr()) };
    {
        (
            // [w0, w0, w2, w2], [w1, w1, w3, w3]
            [
                _mm256_permute4x64_pd::<0xA0>(v),
                _mm256_permute4x64_pd::<0xF5>(v),
            ],
            // [w0, w2, w0, w2], [w1, w3, w1, w3]
            [
                _mm256_permute4x64_pd::<0x88>(v),
                _mm256_permute4x64_pd::<0xDD>(v),
            ],
        )
    }
}

/// The weight vectors of the 3-D tensor contraction: axis 0's four
/// weights broadcast (`h0`, and `d0` for the derivative), the lane weights
/// of axis 1 (`a`, rows) and axis 2 (`b`) for corner 0 and corner 1, and
/// their derivatives (`da`, `db`).
struct Lanes {
    h0: [__m256d; 4],
    d0: [__m256d; 4],
    a: [__m256d; 2],
    b: [__m256d; 2],
    da: [__m256d; 2],
    db: [__m256d; 2],
}

/// [`Lanes`] from the generic per-axis weight arrays.
#[inline(always)]
unsafe fn lanes_of(w: &AllWeights<'_, f64, 3>) -> Lanes {
    let bc = |w: &[f64; 4]| {
        [
            _mm256_broadcast_sd(&w[0]),
            _mm256_broadcast_sd(&w[1]),
            _mm256_broadcast_sd(&w[2]),
            _mm256_broadcast_sd(&w[3]),
        ]
    };
    let (a, _) = lanes(&w.h[1]);
    let (_, b) = lanes(&w.h[2]);
    let (da, _) = lanes(&w.dh[1]);
    let (_, db) = lanes(&w.dh[2]);
    Lanes {
        h0: bc(&w.h[0]),
        d0: bc(&w.dh[0]),
        a,
        b,
        da,
        db,
    }
}

/// The weights of the three axes of a point inside the table on every
/// axis, computed four lanes at a time (lane `k` = axis `k`, lane 3 a
/// padding cell) and kept in registers: `h[j]`, `dh[j]` hold Hermite
/// weight `j` of every axis and its derivative, `l`, `dl` the linear
/// weights. Same formulas, same operation order as the generic
/// `axis_weights` (inside branch), so the same bits.
#[derive(Clone, Copy)]
struct Weights3 {
    h: [__m256d; 4],
    dh: [__m256d; 4],
    l: [__m256d; 2],
    dl: [__m256d; 2],
}

/// Locate the three coordinates (hinted when `HINT`) and, when every one is
/// inside its axis (`lo <= x <= hi`, not NaN), compute their weights in
/// vector lanes: `Some((index of the lower-corner record, weights))`.
/// `None` when a coordinate is out of range or NaN: the caller then takes
/// the generic path, which applies the out-of-range policies and reports
/// the errors.
#[inline(always)]
unsafe fn fast_weights3<const HINT: bool>(
    inner: &Inner,
    x: &[f64],
    hints: &mut [usize; MAX_DIMS],
) -> Option<(usize, Weights3)> {
    let ax = &inner.axes[..3];
    let x = [x[0], x[1], x[2]];
    let mut c = [(0usize, 0.0, 0.0, 0.0); 3];
    for k in 0..3 {
        let hint = if HINT { Some(hints[k]) } else { None };
        c[k] = ax[k].locate(x[k], hint);
        if HINT {
            hints[k] = c[k].0;
        }
    }
    // Lane 3: a padding coordinate inside the cell [0, 1].
    let xv = _mm256_set_pd(0.0, x[2], x[1], x[0]);
    let x0 = _mm256_set_pd(0.0, c[2].1, c[1].1, c[0].1);
    let x1 = _mm256_set_pd(1.0, c[2].2, c[1].2, c[0].2);
    let ih = _mm256_set_pd(1.0, c[2].3, c[1].3, c[0].3);
    let inside = _mm256_and_pd(
        _mm256_cmp_pd::<_CMP_GE_OQ>(xv, x0),
        _mm256_cmp_pd::<_CMP_LE_OQ>(xv, x1),
    );
    if _mm256_movemask_pd(inside) != 0xF {
        return None;
    }
    let st = &inner.node_stride;
    let base = (c[0].0 * st[0] + c[1].0 * st[1] + c[2].0 * st[2]) * inner.rec + inner.start;
    Some((base, lane_weights(xv, x0, x1, ih)))
}

/// The 1-D cubic Hermite and linear weights of four coordinates `xv`, each
/// inside its cell `[x0, x1]` of reciprocal width `ih`, one per lane (the
/// inside branch of the generic `axis_weights`, same operations in the same
/// order, so every lane has the bits of the scalar code).
#[inline(always)]
unsafe fn lane_weights(xv: __m256d, x0: __m256d, x1: __m256d, ih: __m256d) -> Weights3 {
    let one = _mm256_set1_pd(1.0);
    let set = _mm256_set1_pd;
    // t is exactly 0 and 1 at the nodes (as in `axis_weights`).
    let at_hi = _mm256_cmp_pd::<_CMP_EQ_OQ>(xv, x1);
    let t_hi = _mm256_add_pd(one, _mm256_mul_pd(_mm256_sub_pd(xv, x1), ih));
    let t_lo = _mm256_mul_pd(_mm256_sub_pd(xv, x0), ih);
    let t = _mm256_blendv_pd(t_lo, t_hi, at_hi);
    let h = _mm256_sub_pd(x1, x0);
    let t2 = _mm256_mul_pd(t, t);
    let t3 = _mm256_mul_pd(t2, t);
    let h00 = _mm256_add_pd(
        _mm256_sub_pd(_mm256_mul_pd(t3, set(2.0)), _mm256_mul_pd(t2, set(3.0))),
        one,
    );
    let d00 = _mm256_mul_pd(_mm256_sub_pd(t2, t), _mm256_mul_pd(set(6.0), ih));
    let h10 = _mm256_mul_pd(
        _mm256_add_pd(_mm256_sub_pd(t3, _mm256_mul_pd(t2, set(2.0))), t),
        h,
    );
    let h11 = _mm256_mul_pd(_mm256_sub_pd(t3, t2), h);
    let t2_3 = _mm256_mul_pd(t2, set(3.0));
    let d10 = _mm256_add_pd(_mm256_sub_pd(t2_3, _mm256_mul_pd(t, set(4.0))), one);
    let d11 = _mm256_sub_pd(t2_3, _mm256_mul_pd(t, set(2.0)));
    let neg = set(-0.0);
    Weights3 {
        h: [h00, _mm256_sub_pd(one, h00), h10, h11],
        dh: [d00, _mm256_xor_pd(d00, neg), d10, d11],
        l: [_mm256_sub_pd(one, t), t],
        dl: [_mm256_xor_pd(ih, neg), ih],
    }
}

/// Lane `K` of each vector, broadcast (`IMM = K * 0x55`).
#[inline(always)]
unsafe fn bcast<const IMM: i32, const M: usize>(v: &[__m256d; M]) -> [__m256d; M] {
    std::array::from_fn(|j| _mm256_permute4x64_pd::<IMM>(v[j]))
}

/// Axis 1 lane weights from lane-packed weights `w` (lane 1 = axis 1),
/// corner `c`: `[w_c, w_c, w_{c+2}, w_{c+2}]` (the generic `lanes_a`).
#[inline(always)]
unsafe fn rows_a(w: &[__m256d; 4], c: usize) -> __m256d {
    // [c0, c1, e0, e1] -> [c1, c1, e1, e1]
    _mm256_permute_pd::<0b1111>(_mm256_permute2f128_pd::<0x20>(w[c], w[c + 2]))
}

/// Axis 2 lane weights, corner `c`: `[w_c, w_{c+2}, w_c, w_{c+2}]` (the
/// generic `lanes_b`).
#[inline(always)]
unsafe fn rows_b(w: &[__m256d; 4], c: usize) -> __m256d {
    // [c0, e0, c2, e2] -> [c2, e2, c2, e2]
    _mm256_permute4x64_pd::<0b1110_1110>(_mm256_unpacklo_pd(w[c], w[c + 2]))
}

/// [`Lanes`] from the lane-packed weights (the same vectors as
/// [`lanes_of`] on the same weights).
#[inline(always)]
unsafe fn lanes_of3(w: &Weights3) -> Lanes {
    Lanes {
        h0: bcast::<0x00, 4>(&w.h),
        d0: bcast::<0x00, 4>(&w.dh),
        a: [rows_a(&w.h, 0), rows_a(&w.h, 1)],
        b: [rows_b(&w.h, 0), rows_b(&w.h, 1)],
        da: [rows_a(&w.dh, 0), rows_a(&w.dh, 1)],
        db: [rows_b(&w.dh, 0), rows_b(&w.dh, 1)],
    }
}

/// The contraction of one 3-D tensor record block starting at `base`:
/// the value, and the gradient in `grad[..3]` when `GRAD`.
#[inline(always)]
unsafe fn contract<const GRAD: bool>(
    inner: &Inner,
    base: usize,
    w: &Lanes,
    grad: &mut [f64],
) -> f64 {
    let data = &inner.data[..];
    let off = &inner.corner_off;
    debug_assert!(base + off[7] + 8 <= data.len());
    // SAFETY: the record block of a cell lies inside `data` (see the
    // generic `tensor`: `base + off[7] + 8 <= data.len()`), so every load
    // below is in bounds; `out` has 4 entries.
    unsafe {
        let p = data.as_ptr().add(base);
        let (h0, d0) = (&w.h0, &w.d0);
        let mut v: Block = [_mm256_broadcast_sd(&0.0); 4];
        let mut g: Block = v;
        for cp in 0..4 {
            let a = p.add(off[2 * cp]);
            let b = p.add(off[2 * cp + 1]);
            let (a0, a1) = (_mm256_loadu_pd(a), _mm256_loadu_pd(a.add(4)));
            let (b0, b1) = (_mm256_loadu_pd(b), _mm256_loadu_pd(b.add(4)));
            v[cp] = _mm256_add_pd(
                _mm256_add_pd(
                    _mm256_add_pd(_mm256_mul_pd(a0, h0[0]), _mm256_mul_pd(b0, h0[1])),
                    _mm256_mul_pd(a1, h0[2]),
                ),
                _mm256_mul_pd(b1, h0[3]),
            );
            if GRAD {
                g[cp] = _mm256_add_pd(
                    _mm256_add_pd(
                        _mm256_add_pd(_mm256_mul_pd(a0, d0[0]), _mm256_mul_pd(b0, d0[1])),
                        _mm256_mul_pd(a1, d0[2]),
                    ),
                    _mm256_mul_pd(b1, d0[3]),
                );
            }
        }
        let [a0, a1] = w.a;
        let [b0, b1] = w.b;
        let u = fold_a(&v, a0, a1);
        let pv = fold_b(&u, b0, b1);
        if GRAD {
            let pg0 = fold_b(&fold_a(&g, a0, a1), b0, b1);
            let [da0, da1] = w.da;
            let [db0, db1] = w.db;
            let pg1 = fold_b(&fold_a(&v, da0, da1), b0, b1);
            let pg2 = fold_b(&u, db0, db1);
            // [pv0 + pv1, pg0_0 + pg0_1, pv2 + pv3, pg0_2 + pg0_3], then the
            // halves added: (l0 + l1) + (l2 + l3) for each, as `fold_b`.
            let h01 = _mm256_hadd_pd(pv, pg0);
            let h23 = _mm256_hadd_pd(pg1, pg2);
            let s01 = _mm_add_pd(_mm256_castpd256_pd128(h01), _mm256_extractf128_pd::<1>(h01));
            let s23 = _mm_add_pd(_mm256_castpd256_pd128(h23), _mm256_extractf128_pd::<1>(h23));
            let mut out = [0.0; 4];
            _mm_storeu_pd(out.as_mut_ptr(), s01);
            _mm_storeu_pd(out.as_mut_ptr().add(2), s23);
            grad[0] = out[1];
            grad[1] = out[2];
            grad[2] = out[3];
            out[0]
        } else {
            let h = _mm256_hadd_pd(pv, pv);
            _mm_cvtsd_f64(_mm_add_pd(
                _mm256_castpd256_pd128(h),
                _mm256_extractf128_pd::<1>(h),
            ))
        }
    }
}

/// One 3-D tensor evaluation (the AVX2 counterpart of the generic
/// `eval_n::<f64, 3, ..>` for the tensor scheme): lane-packed weights for a
/// point inside the table, the per-axis weights otherwise.
#[target_feature(enable = "avx2")]
#[inline(never)]
pub(super) unsafe fn eval3<const GRAD: bool, const HINT: bool>(
    inner: &Inner,
    x: &[f64],
    grad: &mut [f64],
    hints: &mut [usize; MAX_DIMS],
) -> Result<(f64, AxisMask), TableError> {
    if let Some((base, w)) = fast_weights3::<HINT>(inner, x, hints) {
        let v = contract::<GRAD>(inner, base, &lanes_of3(&w), grad);
        return Ok((v, AxisMask(0)));
    }
    // Some coordinate out of range or NaN: the generic `cell_weights` for
    // N = 3, unrolled so that the weights stay in registers (same per-axis
    // code, same order, same errors).
    let x = [x[0], x[1], x[2]];
    macro_rules! one {
        ($k:expr) => {{
            let hint = if HINT { Some(hints[$k]) } else { None };
            let r: (usize, Weights<f64>, bool) =
                axis_weights::<f64, TENSOR>(inner, $k, x[$k], hint)?;
            if HINT {
                hints[$k] = r.0;
            }
            r
        }};
    }
    let (i0, w0, o0) = one!(0);
    let (i1, w1, o1) = one!(1);
    let (i2, w2, o2) = one!(2);
    let st = &inner.node_stride;
    let base = (i0 * st[0] + i1 * st[1] + i2 * st[2]) * inner.rec + inner.start;
    let mask = AxisMask(u8::from(o0) | u8::from(o1) << 1 | u8::from(o2) << 2);
    let (wh, wdh) = ([w0.h, w1.h, w2.h], [w0.dh, w1.dh, w2.dh]);
    let (wl, wdl) = ([[0.0; 2]; 3], [[0.0; 2]; 3]);
    let w = AllWeights {
        h: &wh,
        dh: &wdh,
        l: &wl,
        dl: &wdl,
    };
    Ok((contract::<GRAD>(inner, base, &lanes_of(&w), grad), mask))
}

/// Several variables of a 3-D tensor or Draper `MultiTable` (the AVX2
/// counterpart of the generic `multi_n::<f64, 3, ..>`): one cell search and
/// one set of lane-packed weights for a point inside the table, the
/// per-axis path otherwise.
#[target_feature(enable = "avx2")]
#[inline(never)]
pub(super) unsafe fn multi3<const GRAD: bool>(
    inner: &Inner,
    vrec: usize,
    x: &[f64],
    values: &mut [f64],
    grads: &mut [f64],
) -> Result<AxisMask, TableError> {
    if let Some((base, w)) = fast_weights3::<false>(inner, x, &mut [0; MAX_DIMS]) {
        let grad_of =
            |v: usize| -> (usize, usize) { if GRAD { (v * 3, v * 3 + 3) } else { (0, 0) } };
        if inner.opts.scheme == Scheme::Draper {
            for (v, out) in values.iter_mut().enumerate() {
                let (a, b) = grad_of(v);
                *out = draper3::<GRAD>(inner, base + v * vrec, &w, &mut grads[a..b]);
            }
        } else {
            let lw = lanes_of3(&w);
            for (v, out) in values.iter_mut().enumerate() {
                let (a, b) = grad_of(v);
                *out = contract::<GRAD>(inner, base + v * vrec, &lw, &mut grads[a..b]);
            }
        }
        return Ok(AxisMask(0));
    }
    if inner.opts.scheme == Scheme::Draper {
        return super::multi_n_avx2::<f64, 3, 8, 4, 16, 4, GRAD, DRAPER>(
            inner, vrec, x, values, grads,
        );
    }
    let (mut wh, mut wdh, mut wl, mut wdl) =
        ([[0.0; 4]; 3], [[0.0; 4]; 3], [[0.0; 2]; 3], [[0.0; 2]; 3]);
    let ws = (&mut wh, &mut wdh, &mut wl, &mut wdl);
    let (base, mask) =
        cell_weights::<f64, 3, GRAD, TENSOR, false>(inner, x, &mut [0; MAX_DIMS], ws)?;
    let w = AllWeights {
        h: &wh,
        dh: &wdh,
        l: &wl,
        dl: &wdl,
    };
    let lw = lanes_of(&w);
    for (v, out) in values.iter_mut().enumerate() {
        let g: &mut [f64] = if GRAD {
            &mut grads[v * 3..(v + 1) * 3]
        } else {
            &mut []
        };
        *out = contract::<GRAD>(inner, base + v * vrec, &lw, g);
    }
    Ok(mask)
}

/// `((a0 w0 + b0 w1) + a1 w2) + b1 w3`, lane by lane (the generic `dot4`).
#[inline(always)]
unsafe fn dot4(a0: __m256d, b0: __m256d, a1: __m256d, b1: __m256d, w: &[__m256d; 4]) -> __m256d {
    let (mul, add) = (_mm256_mul_pd, _mm256_add_pd);
    add(
        add(add(mul(a0, w[0]), mul(b0, w[1])), mul(a1, w[2])),
        mul(b1, w[3]),
    )
}

/// `a w0 + b w1`, lane by lane.
#[inline(always)]
unsafe fn lin(a: __m256d, b: __m256d, w: &[__m256d; 2]) -> __m256d {
    _mm256_add_pd(_mm256_mul_pd(a, w[0]), _mm256_mul_pd(b, w[1]))
}

/// `[v0, v1, d0, v0]`.
#[inline(always)]
unsafe fn pick_lo(v: __m256d, d: __m256d) -> __m256d {
    _mm256_blend_pd::<0b0100>(
        _mm256_permute4x64_pd::<0b0000_0100>(v),
        _mm256_permute4x64_pd::<0b0000_0000>(d),
    )
}

/// `[v2, v3, d2, v2]`.
#[inline(always)]
unsafe fn pick_hi(v: __m256d, d: __m256d) -> __m256d {
    _mm256_blend_pd::<0b0100>(
        _mm256_permute4x64_pd::<0b1011_1110>(v),
        _mm256_permute4x64_pd::<0b1010_1010>(d),
    )
}

/// 4 x 4 transpose of the Draper records at `r0..r3` (`[f, df/dx_0,
/// df/dx_1, df/dx_2]` each): `[f], [df/dx_0], [df/dx_1], [df/dx_2]` with
/// one lane per record.
#[inline(always)]
unsafe fn transpose4(
    r0: *const f64,
    r1: *const f64,
    r2: *const f64,
    r3: *const f64,
) -> [__m256d; 4] {
    let (r0, r1) = (_mm256_loadu_pd(r0), _mm256_loadu_pd(r1));
    let (r2, r3) = (_mm256_loadu_pd(r2), _mm256_loadu_pd(r3));
    let t0 = _mm256_unpacklo_pd(r0, r1);
    let t1 = _mm256_unpackhi_pd(r0, r1);
    let t2 = _mm256_unpacklo_pd(r2, r3);
    let t3 = _mm256_unpackhi_pd(r2, r3);
    [
        _mm256_permute2f128_pd::<0x20>(t0, t2),
        _mm256_permute2f128_pd::<0x20>(t1, t3),
        _mm256_permute2f128_pd::<0x31>(t0, t2),
        _mm256_permute2f128_pd::<0x31>(t1, t3),
    ]
}

/// The seed's dimension reduction (the generic `draper` with `N = 3`) on
/// the record block at `base` (records `[f, df/dx_0, df/dx_1, df/dx_2]`),
/// with the lane-packed weights of a point inside the table. The four
/// axis-0 splines run in the four lanes (corner records transposed into
/// value / slope vectors), the two axis-1 splines and their gradient
/// entries in pairs of lanes, and the last spline gives the value and the
/// three gradient components in one vector. Every lane performs the
/// operations of the generic kernel in its order (no FMA): the same bits.
#[inline(always)]
unsafe fn draper3<const GRAD: bool>(
    inner: &Inner,
    base: usize,
    w: &Weights3,
    grad: &mut [f64],
) -> f64 {
    let data = &inner.data[..];
    let off = &inner.corner_off;
    debug_assert!(base + off[7] + 4 <= data.len());
    // The record block of a cell lies inside `data` (every cell index is
    // at most len - 2 on its axis and `off[c]` is the offset of corner
    // `c`), so the 8 record loads are in bounds.
    let p = data.as_ptr().add(base);
    let rec = |c: usize| p.add(off[c]);
    // Edge e joins corner 2e (a, lower along axis 0) and 2e + 1 (b).
    let [fa, xa, ya, za] = transpose4(rec(0), rec(2), rec(4), rec(6));
    let [fb, xb, yb, zb] = transpose4(rec(1), rec(3), rec(5), rec(7));
    let (h0, l0) = (bcast::<0x00, 4>(&w.h), bcast::<0x00, 2>(&w.l));
    let (h1, l1) = (bcast::<0x55, 4>(&w.h), bcast::<0x55, 2>(&w.l));
    // Axis 0: value and the slopes along axes 1, 2 on the 4 edges.
    let r0 = dot4(fa, fb, xa, xb, &h0);
    let ry = lin(ya, yb, &l0);
    let rz = lin(za, zb, &l0);
    if GRAD {
        let (d0, dl0) = (bcast::<0x00, 4>(&w.dh), bcast::<0x00, 2>(&w.dl));
        let (d1, dl1) = (bcast::<0x55, 4>(&w.dh), bcast::<0x55, 2>(&w.dl));
        let g0 = dot4(fa, fb, xa, xb, &d0);
        let g0y = lin(ya, yb, &dl0);
        let g0z = lin(za, zb, &dl0);
        // Axis 1: edges (0, 1) -> 0 and (2, 3) -> 1; lanes
        // [value e0, d/dx_0 e0, value e1, d/dx_0 e1].
        let (p0, q0) = (_mm256_unpacklo_pd(r0, g0), _mm256_unpackhi_pd(r0, g0));
        let (p1, q1) = (_mm256_unpacklo_pd(ry, g0y), _mm256_unpackhi_pd(ry, g0y));
        let (pz, qz) = (_mm256_unpacklo_pd(rz, g0z), _mm256_unpackhi_pd(rz, g0z));
        let sv = dot4(p0, q0, p1, q1, &h1);
        // lanes 0 and 2: d/dx_1 of the value on e0, e1 (lanes 1, 3 unused)
        let sd = dot4(p0, q0, p1, q1, &d1);
        // slope along axis 2 and its d/dx_0, then its d/dx_1 (lanes 0, 2)
        let lz = lin(pz, qz, &l1);
        let ld = lin(pz, qz, &dl1);
        // Axis 2: lanes [value, d/dx_0, d/dx_1, d/dx_2] of the last spline.
        // [v0, v1, d0, v0] (edge 0) and [v2, v3, d2, v2] (edge 1)
        let (pe, qe) = (pick_lo(sv, sd), pick_hi(sv, sd));
        let (pz2, qz2) = (pick_lo(lz, ld), pick_hi(lz, ld));
        let (h2, d2) = (bcast::<0xAA, 4>(&w.h), bcast::<0xAA, 4>(&w.dh));
        let w2: [__m256d; 4] = std::array::from_fn(|j| _mm256_blend_pd::<0b1000>(h2[j], d2[j]));
        let out = dot4(pe, qe, pz2, qz2, &w2);
        let mut o = [0.0; 4];
        _mm256_storeu_pd(o.as_mut_ptr(), out);
        grad[0] = o[1];
        grad[1] = o[2];
        grad[2] = o[3];
        o[0]
    } else {
        // Axis 1 with each edge pair's lanes duplicated: [v e0, v e0, v e1, v e1].
        let sv = dot4(
            _mm256_unpacklo_pd(r0, r0),
            _mm256_unpackhi_pd(r0, r0),
            _mm256_unpacklo_pd(ry, ry),
            _mm256_unpackhi_pd(ry, ry),
            &h1,
        );
        let lz = lin(_mm256_unpacklo_pd(rz, rz), _mm256_unpackhi_pd(rz, rz), &l1);
        // Axis 2: e0 in lane 0, e1 moved to lane 0.
        let hi = |v| _mm256_permute4x64_pd::<0b1010_1010>(v);
        let out = dot4(sv, hi(sv), lz, hi(lz), &bcast::<0xAA, 4>(&w.h));
        _mm256_cvtsd_f64(out)
    }
}

/// One 3-D Draper evaluation: the AVX2 kernel above for points inside the
/// table, otherwise the generic kernel (AVX2 instantiation), which applies
/// the out-of-range policies.
#[target_feature(enable = "avx2")]
#[inline(never)]
pub(super) unsafe fn eval3_draper<const GRAD: bool, const HINT: bool>(
    inner: &Inner,
    x: &[f64],
    grad: &mut [f64],
    hints: &mut [usize; MAX_DIMS],
) -> Result<(f64, AxisMask), TableError> {
    if let Some((base, w)) = fast_weights3::<HINT>(inner, x, hints) {
        return Ok((draper3::<GRAD>(inner, base, &w, grad), AxisMask(0)));
    }
    super::eval_n_avx2::<f64, 3, 8, 4, 16, 4, GRAD, DRAPER, HINT>(inner, x, grad, hints)
}

/// The partial sums of the 3-D tensor contraction over axes 0 and 1 (the
/// stage-0 block folded along axis 1, before the axis-2 fold) of the first
/// `out.len()` variables (records `vrec` apart) of the cell block at
/// `base`, with the value weights `h0`, `h1` of axes 0 and 1: the vectors
/// `u` of [`contract`] (same operations, same order, so the same bits as
/// the generic `section3_sums`). `out[v] = [u0 lanes, u1 lanes]`. With
/// `CUBIC`, also each variable's cubic in the axis-2 coordinate on the cell
/// of width `h` into `coef[v]` (`coef.len() >= out.len()`): the generic
/// `section3_cubic`'s operations on the lanes, so the same bits.
#[target_feature(enable = "avx2")]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn section3_sums<const CUBIC: bool>(
    inner: &Inner,
    base: usize,
    vrec: usize,
    h0: &[f64; 4],
    h1: &[f64; 4],
    h: f64,
    out: &mut [[[f64; 4]; 2]],
    coef: &mut [[f64; 4]],
) {
    let data = &inner.data[..];
    let off = &inner.corner_off;
    debug_assert!(base + (out.len().max(1) - 1) * vrec + off[7] + 8 <= data.len());
    debug_assert!(!CUBIC || coef.len() >= out.len());
    let hw = [
        _mm256_broadcast_sd(&h0[0]),
        _mm256_broadcast_sd(&h0[1]),
        _mm256_broadcast_sd(&h0[2]),
        _mm256_broadcast_sd(&h0[3]),
    ];
    let (a, _) = lanes(h1);
    // [1, h, 1, h]: the slope lanes times the cell width
    let one = 1.0;
    let scale = _mm256_setr_pd(one, h, one, h);
    for (v, o) in out.iter_mut().enumerate() {
        // SAFETY: the record block of a cell lies inside `data` for every
        // variable of the node records (see `contract`), so every load is in
        // bounds; `o` holds 8 f64.
        unsafe {
            let p = data.as_ptr().add(base + v * vrec);
            let mut blk: Block = [_mm256_broadcast_sd(&0.0); 4];
            for cp in 0..4 {
                let ra = p.add(off[2 * cp]);
                let rb = p.add(off[2 * cp + 1]);
                let (a0, a1) = (_mm256_loadu_pd(ra), _mm256_loadu_pd(ra.add(4)));
                let (b0, b1) = (_mm256_loadu_pd(rb), _mm256_loadu_pd(rb.add(4)));
                blk[cp] = _mm256_add_pd(
                    _mm256_add_pd(
                        _mm256_add_pd(_mm256_mul_pd(a0, hw[0]), _mm256_mul_pd(b0, hw[1])),
                        _mm256_mul_pd(a1, hw[2]),
                    ),
                    _mm256_mul_pd(b1, hw[3]),
                );
            }
            let u = fold_a(&blk, a[0], a[1]);
            _mm256_storeu_pd(o[0].as_mut_ptr(), u[0]);
            _mm256_storeu_pd(o[1].as_mut_ptr(), u[1]);
            if CUBIC {
                // [v0, s0, v1, s1]: v_c = u_c[0] + u_c[2], s_c = (u_c[1] + u_c[3]) h
                let q = _mm256_mul_pd(
                    _mm256_add_pd(
                        _mm256_permute2f128_pd::<0x20>(u[0], u[1]),
                        _mm256_permute2f128_pd::<0x31>(u[0], u[1]),
                    ),
                    scale,
                );
                let lo = _mm256_castpd256_pd128(q);
                let hi = _mm256_extractf128_pd::<1>(q);
                // [3 (v1 - v0) - 2 s0 - s1, 2 (v0 - v1) + s0 + s1], as
                // [3, 2] (v1 - v0, v0 - v1) + (-2 s0, s0) + (-s1, s1) (a
                // subtraction is the addition of the negated operand)
                let d = _mm_sub_pd(_mm_unpacklo_pd(hi, lo), _mm_unpacklo_pd(lo, hi));
                let m = _mm_mul_pd(d, _mm_setr_pd(3.0, 2.0));
                let s0 = _mm_mul_pd(_mm_unpackhi_pd(lo, lo), _mm_setr_pd(-2.0, 1.0));
                let s1 = _mm_mul_pd(_mm_unpackhi_pd(hi, hi), _mm_setr_pd(-1.0, 1.0));
                let c23 = _mm_add_pd(_mm_add_pd(m, s0), s1);
                // SAFETY: `coef[v]` exists (`coef.len() >= out.len()`) and
                // holds 4 f64.
                let c = coef.get_unchecked_mut(v).as_mut_ptr();
                _mm_storeu_pd(c, lo);
                _mm_storeu_pd(c.add(2), c23);
            }
        }
    }
}

/// The values and axis-2 derivatives of [`section3_sums`]' partial sums `sums`
/// at the axis-2 weights `h2` (values) and `dh2` (derivatives): the last fold
/// of [`contract`] for each variable, `(l0 + l1) + (l2 + l3)` over the lanes
/// (the generic `section3_eval`, same bits).
#[target_feature(enable = "avx2")]
#[inline(never)]
pub(super) unsafe fn section3_eval(
    sums: &[[[f64; 4]; 2]],
    h2: &[f64; 4],
    dh2: &[f64; 4],
    values: &mut [f64],
    dlast: &mut [f64],
) {
    let (_, b) = lanes(h2);
    let (_, db) = lanes(dh2);
    for ((u, v), d) in sums.iter().zip(values.iter_mut()).zip(dlast.iter_mut()) {
        // SAFETY: `u` holds two arrays of 4 f64.
        let (u0, u1) = unsafe {
            (
                _mm256_loadu_pd(u[0].as_ptr()),
                _mm256_loadu_pd(u[1].as_ptr()),
            )
        };
        let pv = mul_add(u0, b[0], u1, b[1]);
        let pd = mul_add(u0, db[0], u1, db[1]);
        // [pv0 + pv1, pd0 + pd1, pv2 + pv3, pd2 + pd3], halves added
        let hh = _mm256_hadd_pd(pv, pd);
        let sum = _mm_add_pd(_mm256_castpd256_pd128(hh), _mm256_extractf128_pd::<1>(hh));
        let mut out = [0.0; 2];
        // SAFETY: `out` holds 2 f64.
        unsafe { _mm_storeu_pd(out.as_mut_ptr(), sum) };
        (*v, *d) = (out[0], out[1]);
    }
}

/// The lane-packed weights of a point on the cells `c[k] = (cell, lo,
/// hi, 1 / width)` of lanes `k = 0..4`: `None` unless every coordinate
/// lies inside its axis (`lo <= x <= hi`, not NaN).
#[inline(always)]
unsafe fn inside_weights(x: [f64; 4], c: &[(usize, f64, f64, f64); 4]) -> Option<Weights3> {
    let xv = _mm256_set_pd(x[3], x[2], x[1], x[0]);
    let x0 = _mm256_set_pd(c[3].1, c[2].1, c[1].1, c[0].1);
    let x1 = _mm256_set_pd(c[3].2, c[2].2, c[1].2, c[0].2);
    let ih = _mm256_set_pd(c[3].3, c[2].3, c[1].3, c[0].3);
    let inside = _mm256_and_pd(
        _mm256_cmp_pd::<_CMP_GE_OQ>(xv, x0),
        _mm256_cmp_pd::<_CMP_LE_OQ>(xv, x1),
    );
    if _mm256_movemask_pd(inside) != 0xF {
        return None;
    }
    Some(lane_weights(xv, x0, x1, ih))
}

/// The weights shared by every table of a [`flat_contract`] at one point:
/// axis 0's four value weights broadcast (`h0`, and `d0` for the
/// derivative) and the last axis' two value weights (lane 2), broadcast
/// over a 128-bit pair (`q`).
struct FlatShared {
    h0: [__m256d; 4],
    d0: [__m256d; 4],
    q: [__m128d; 2],
}

#[inline(always)]
unsafe fn flat_shared<const GRAD: bool>(w: &Weights3) -> FlatShared {
    let lo = |v: __m256d| _mm256_castpd256_pd128(_mm256_permute4x64_pd::<0xAA>(v));
    FlatShared {
        h0: bcast::<0x00, 4>(&w.h),
        d0: if GRAD { bcast::<0x00, 4>(&w.dh) } else { w.dh },
        q: [lo(w.h[0]), lo(w.h[1])],
    }
}

/// Axis 1's weights for the flat blocks, `[w0, w2, w1, w3]` of lane 1
/// (`SEL = 0x20`) or lane 3 (`SEL = 0x31`) of the lane-packed weights `w`.
#[inline(always)]
unsafe fn flat_rows<const SEL: i32>(w: &[__m256d; 4]) -> __m256d {
    // [w0_1, w2_1, w0_3, w2_3] and [w1_1, w3_1, w1_3, w3_3]
    let e = _mm256_unpackhi_pd(w[0], w[2]);
    let o = _mm256_unpackhi_pd(w[1], w[3]);
    _mm256_permute2f128_pd::<SEL>(e, o)
}

/// Contract the two lanes pairs of `v` with axis 1's weights `w1` (lanes
/// `[c1 = 0, d1 = 0], [0, 1], [1, 0], [1, 1]`) and fold the result with the
/// last axis' value weights: `[s0 q0 + s0 q1, s2 q0 + s2 q1]` with `s0 =
/// v0 w0 + v2 w1`, `s2 = v1 w2 + v3 w3`.
#[inline(always)]
unsafe fn flat_fold(v: __m256d, w1: __m256d, q: &[__m128d; 2]) -> __m128d {
    let m = _mm256_mul_pd(v, w1);
    let s = _mm_add_pd(_mm256_castpd256_pd128(m), _mm256_extractf128_pd::<1>(m));
    _mm_add_pd(_mm_mul_pd(s, q[0]), _mm_mul_pd(s, q[1]))
}

/// One variable of a 3-D tensor table with a degenerate last axis, from its
/// 2-D cell block `blk` (layout in `crate::degenerate`): the value, and the
/// gradient in `grad[..3]` when `GRAD`. Axis 1's weights are `w1` (`dw1`:
/// their derivatives), packed by [`flat_rows`].
///
/// Same bits as [`contract`] on the 3-D records, up to the sign of an exact
/// zero. With the records equal along the last axis, the 3-D kernel's two
/// partial sums `u[0]`, `u[1]` (corner 0 and 1 along the last axis) are the
/// same bits, and their lanes 1 and 3 (derivative along the last axis) are
/// sums of products of zero records, i.e. `+-0`. Its lanes 0 and 2 are
/// computed here by the same operations in the same order: stage 0 along
/// axis 0 (`((a0 h0 + b0 h1) + a1 h2) + b1 h3`, one lane per corner and
/// derivative along axis 1), `fold_a` (`v0 w0 + v1 w1` per lane), `fold_b`
/// (`u0 q0 + u1 q1`, here `s q0 + s q1`). The 3-D value `(p0 + p1) + (p2 +
/// p3)` with `p1`, `p3` zeros is `p0 + p2` exactly unless both are zeros
/// (then a zero of either sign). The derivative along the last axis is
/// `(p0 + p1) + (p2 + p3)` with `p0 = u0 d + u0 (-d)`, `p2` alike, i.e.
/// `+0`, and `p1`, `p3` zeros: `+0` (a point inside the last axis).
#[inline(always)]
unsafe fn flat_contract<const GRAD: bool>(
    blk: *const f64,
    sh: &FlatShared,
    w1: __m256d,
    dw1: __m256d,
    grad: &mut [f64],
) -> f64 {
    let (a0, b0) = (_mm256_loadu_pd(blk), _mm256_loadu_pd(blk.add(4)));
    let (a1, b1) = (_mm256_loadu_pd(blk.add(8)), _mm256_loadu_pd(blk.add(12)));
    let v = dot4(a0, b0, a1, b1, &sh.h0);
    let p = flat_fold(v, w1, &sh.q);
    if GRAD {
        let g = dot4(a0, b0, a1, b1, &sh.d0);
        let pg = flat_fold(g, w1, &sh.q);
        let pd = flat_fold(v, dw1, &sh.q);
        let mut out = [0.0; 4];
        _mm_storeu_pd(out.as_mut_ptr(), _mm_hadd_pd(p, pg));
        _mm_storeu_pd(out.as_mut_ptr().add(2), _mm_hadd_pd(pd, pd));
        grad[0] = out[1];
        grad[1] = out[2];
        grad[2] = 0.0;
        out[0]
    } else {
        _mm_cvtsd_f64(_mm_hadd_pd(p, p))
    }
}

/// Every variable of one flat table (blocks `blocks`, `values.len()`
/// variables) at the lane-packed weights `w`, axis 1 in lane 1 (`SEL =
/// 0x20`) or lane 3 (`SEL = 0x31`).
#[inline(always)]
unsafe fn flat_all<const GRAD: bool, const SEL: i32>(
    blocks: &[f64],
    sh: &FlatShared,
    w: &Weights3,
    values: &mut [f64],
    grads: &mut [f64],
) {
    debug_assert!(blocks.len() >= values.len() * BLOCK);
    let w1 = flat_rows::<SEL>(&w.h);
    let dw1 = if GRAD { flat_rows::<SEL>(&w.dh) } else { w1 };
    for (v, out) in values.iter_mut().enumerate() {
        let g: &mut [f64] = if GRAD {
            &mut grads[v * 3..v * 3 + 3]
        } else {
            &mut []
        };
        // SAFETY: `blocks` holds `BLOCK` f64 per variable.
        *out = flat_contract::<GRAD>(blocks.as_ptr().add(v * BLOCK), sh, w1, dw1, g);
    }
}

/// Several variables of a 3-D tensor `MultiTable` whose last axis is
/// degenerate ([`DegenerateLast`]), from its 2-D cell blocks (see
/// [`flat_contract`]: the bits of [`multi3`], up to the sign of an exact
/// zero) for a point inside the table; [`multi3`] otherwise.
#[target_feature(enable = "avx2")]
#[inline(never)]
pub(super) unsafe fn flat3<const GRAD: bool>(
    inner: &Inner,
    flat: &DegenerateLast,
    vrec: usize,
    x: &[f64],
    values: &mut [f64],
    grads: &mut [f64],
) -> Result<AxisMask, TableError> {
    let ax = &inner.axes[..3];
    let c2 = ax[2].locate(x[2], None);
    // lane 3 (unused) repeats lane 2: no constant lane to build (a zero lane
    // compiles to a `vmovq` register form that valgrind 3.19 cannot decode)
    let c = [ax[0].locate(x[0], None), ax[1].locate(x[1], None), c2, c2];
    if let Some(w) = inside_weights([x[0], x[1], x[2], x[2]], &c) {
        let sh = flat_shared::<GRAD>(&w);
        flat_all::<GRAD, 0x20>(flat.blocks(c[0].0, c[1].0), &sh, &w, values, grads);
        return Ok(AxisMask(0));
    }
    multi3::<GRAD>(inner, vrec, x, values, grads)
}

/// Two flat tables `a`, `b` (3-D, degenerate last axis) with the same axes
/// 0 and 2 at one point `x`: one set of lane-packed weights (lane 0 = axis 0,
/// 1 = `a`'s axis 1, 2 = axis 2, 3 = `b`'s axis 1) for both, the same bits
/// as [`flat3`] on each (the lanes are independent). `false` (nothing
/// written) when some coordinate is out of range or NaN.
#[target_feature(enable = "avx2")]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn pair3<const GRAD: bool>(
    a: (&Inner, &DegenerateLast),
    b: (&Inner, &DegenerateLast),
    x: &[f64],
    va: &mut [f64],
    ga: &mut [f64],
    vb: &mut [f64],
    gb: &mut [f64],
) -> bool {
    let ax = &a.0.axes[..3];
    let c = [
        ax[0].locate(x[0], None),
        ax[1].locate(x[1], None),
        ax[2].locate(x[2], None),
        b.0.axes[1].locate(x[1], None),
    ];
    let Some(w) = inside_weights([x[0], x[1], x[2], x[1]], &c) else {
        return false;
    };
    let sh = flat_shared::<GRAD>(&w);
    flat_all::<GRAD, 0x20>(a.1.blocks(c[0].0, c[1].0), &sh, &w, va, ga);
    flat_all::<GRAD, 0x31>(b.1.blocks(c[0].0, c[3].0), &sh, &w, vb, gb);
    true
}
