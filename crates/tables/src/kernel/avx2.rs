//! AVX2 kernel of the 3-D tensor-product cubic Hermite for `f64`, the
//! common case (aero and propulsion tables on Mach, alpha, altitude or
//! throttle). Written with `std::arch` intrinsics so that the stage-0 records
//! stay in 256-bit registers (one 4-lane vector per half record) and the
//! last two axes are folded without horizontal shuffles until the very end.
//!
//! It performs exactly the operations of the generic kernel
//! ([`super::tensor`] with `N = 3`), in the same order, with separate
//! multiplies and adds (no FMA): the results are the same bits, which the
//! tests check (`eval` against `eval_generic::<f64>`, `MultiTable` against
//! `Table`, and against a naive reference in `tests/kernel_equivalence.rs`).
//!
//! Only called after `is_x86_feature_detected!("avx2")` (see
//! [`super::simd_enabled`]).

use super::{AllWeights, TENSOR, Weights, axis_weights, cell_weights};
use crate::table::{AxisMask, Inner};
use crate::{MAX_DIMS, TableError};
use std::arch::x86_64::{
    __m256d, _mm_add_pd, _mm_cvtsd_f64, _mm_storeu_pd, _mm256_add_pd, _mm256_broadcast_sd,
    _mm256_castpd256_pd128, _mm256_extractf128_pd, _mm256_hadd_pd, _mm256_loadu_pd, _mm256_mul_pd,
    _mm256_permute4x64_pd,
};

/// The 4 x 4 block after stage 0 (rows = corners over axes 1, 2, axis 1
/// in bit 0; lanes = derivative masks over axes 1, 2, axis 1 in bit 1),
/// one vector per row.
type Block = [__m256d; 4];

/// `x * a + y * b`, lane by lane (the generic `mul_add4`).
#[target_feature(enable = "avx2")]
#[inline]
fn mul_add(x: __m256d, a: __m256d, y: __m256d, b: __m256d) -> __m256d {
    _mm256_add_pd(_mm256_mul_pd(x, a), _mm256_mul_pd(y, b))
}

/// The generic `fold_a`: contract the rows along axis 1.
#[target_feature(enable = "avx2")]
#[inline]
fn fold_a(x: &Block, wa0: __m256d, wa1: __m256d) -> [__m256d; 2] {
    [mul_add(x[0], wa0, x[1], wa1), mul_add(x[2], wa0, x[3], wa1)]
}

/// The generic `fold_b` before its lane sum.
#[target_feature(enable = "avx2")]
#[inline]
fn fold_b(u: &[__m256d; 2], wb0: __m256d, wb1: __m256d) -> __m256d {
    mul_add(u[0], wb0, u[1], wb1)
}

/// Lane weights of axis 1 (`lanes_a`) and axis 2 (`lanes_b`) for corner 0
/// and corner 1, from the 4 weights `[c0 value, c1 value, c0 slope, c1 slope]`.
#[target_feature(enable = "avx2")]
#[inline]
fn lanes(w: &[f64; 4]) -> ([__m256d; 2], [__m256d; 2]) {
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

/// The contraction of one 3-D tensor record block starting at `base`:
/// the value, and the gradient in `grad[..3]` when `GRAD`.
#[target_feature(enable = "avx2")]
#[inline]
fn contract<const GRAD: bool>(
    inner: &Inner,
    base: usize,
    w: &AllWeights<'_, f64, 3>,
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
        let bc = |w: &[f64; 4]| {
            [
                _mm256_broadcast_sd(&w[0]),
                _mm256_broadcast_sd(&w[1]),
                _mm256_broadcast_sd(&w[2]),
                _mm256_broadcast_sd(&w[3]),
            ]
        };
        let h0 = bc(&w.h[0]);
        let d0 = bc(&w.dh[0]);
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
        let ([a0, a1], _) = lanes(&w.h[1]);
        let (_, [b0, b1]) = lanes(&w.h[2]);
        let u = fold_a(&v, a0, a1);
        let pv = fold_b(&u, b0, b1);
        if GRAD {
            let pg0 = fold_b(&fold_a(&g, a0, a1), b0, b1);
            let ([da0, da1], _) = lanes(&w.dh[1]);
            let (_, [db0, db1]) = lanes(&w.dh[2]);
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
/// `eval_n::<f64, 3, ..>` for the tensor scheme).
#[target_feature(enable = "avx2")]
#[inline(never)]
pub(super) fn eval3<const GRAD: bool, const HINT: bool>(
    inner: &Inner,
    x: &[f64],
    grad: &mut [f64],
    hints: &mut [usize; MAX_DIMS],
) -> Result<(f64, AxisMask), TableError> {
    // The generic `cell_weights` for N = 3, unrolled so that the weights
    // stay in registers (same per-axis code, same order, same errors).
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
    Ok((contract::<GRAD>(inner, base, &w, grad), mask))
}

/// Several variables of a 3-D tensor `MultiTable` (the AVX2 counterpart of
/// the generic `multi_n::<f64, 3, ..>` for the tensor scheme).
#[target_feature(enable = "avx2")]
#[inline(never)]
pub(super) fn multi3<const GRAD: bool>(
    inner: &Inner,
    vrec: usize,
    x: &[f64],
    values: &mut [f64],
    grads: &mut [f64],
) -> Result<AxisMask, TableError> {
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
    for (v, out) in values.iter_mut().enumerate() {
        let g: &mut [f64] = if GRAD {
            &mut grads[v * 3..(v + 1) * 3]
        } else {
            &mut []
        };
        *out = contract::<GRAD>(inner, base + v * vrec, &w, g);
    }
    Ok(mask)
}
