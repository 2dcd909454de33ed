//! The finite-difference checker of hsv (one implementation for the whole workspace, reused by
//! `hsv-tables`' tests, `hsv-dynamics`' Jacobian checks and `hsv model check`, and `hsv-tpbvp` /
//! `hsv-problems`' adjoint and Jacobian tests).
//!
//! * [`central_jacobian`]: plain central differences with a relative step, for smooth functions.
//! * [`jacobian`] / [`jacobian_in_domain`]: Richardson-extrapolated central differences (error
//!   O(h^4)) with a kink-robust one-sided fallback, for functions built on C1 tables.
//! * [`column_scaled_error`] and [`max_rel_error`]: the comparisons the tests report.
//!
//! ```
//! let j = hsv_fdcheck::central_jacobian(|x, y| y[0] = x[0] * x[0] + 3.0 * x[1], &[2.0, 1.0], 1, 1e-6);
//! assert!(hsv_fdcheck::max_rel_error(&j, &[4.0, 3.0], 1e-12) < 1e-8);
//! ```

/// Jacobian of `f: R^n -> R^m` at `x` with per-variable steps `h` (row-major `m x n` in `jac`),
/// robust to kinks in the second derivative (C1 tables: cubic Hermite interpolation has a
/// second-derivative jump at every knot, and a stencil that straddles one has an O(h) error).
///
/// For every column four Richardson-extrapolated estimates are formed: central
/// `(4 C(h/2) - C(h)) / 3` (error O(h^4)), the same at h/16, and one-sided forward and backward
/// `(4 S(h/2) - S(h)) / 3` with `S(h) = (-3 f0 + 4 f(x+h) - f(x+2h)) / 2h` (error O(h^3)). The
/// large-step central estimate is kept unless another one is clearly more self-consistent (its
/// h and h/2 versions agree better): a stencil that contains a kink changes with the step, a
/// clean one does not; a kink closer than the step lies on one side only, or outside the
/// small stencil.
pub fn jacobian(
    f: &mut dyn FnMut(&[f64], &mut [f64]),
    x: &[f64],
    h: &[f64],
    m: usize,
    jac: &mut [f64],
) {
    jacobian_in_domain(
        &mut |x: &[f64], y: &mut [f64]| {
            f(x, y);
            0
        },
        x,
        h,
        m,
        jac,
    )
}

/// As [`jacobian`], for a function that also returns a domain signature (e.g. the number of
/// out-of-range table axes hit): a side of the stencil whose signature differs from the base
/// point's has crossed a table boundary (where a clamped table's first derivative jumps), and
/// the estimate from the other side is used.
pub fn jacobian_in_domain(
    f: &mut dyn FnMut(&[f64], &mut [f64]) -> usize,
    x: &[f64],
    h: &[f64],
    m: usize,
    jac: &mut [f64],
) {
    let n = x.len();
    assert_eq!(h.len(), n);
    assert_eq!(jac.len(), m * n);
    let mut xp = x.to_vec();
    let mut f0 = vec![0.0; m];
    let sig0 = f(&xp, &mut f0);
    const OFF: [f64; 10] = [
        -2.0,
        -1.0,
        -0.5,
        0.5,
        1.0,
        2.0,
        -1.0 / 16.0,
        1.0 / 16.0,
        -1.0 / 32.0,
        1.0 / 32.0,
    ];
    let mut fv = vec![vec![0.0; m]; 10];
    for j in 0..n {
        let (mut minus_ok, mut plus_ok) = (true, true);
        for (k, o) in OFF.iter().enumerate() {
            xp[j] = x[j] + o * h[j];
            let sig = f(&xp, &mut fv[k]);
            if sig != sig0 {
                if *o < 0.0 {
                    minus_ok = false;
                } else {
                    plus_ok = false;
                }
            }
        }
        xp[j] = x[j];
        let hj = h[j];
        for i in 0..m {
            let [m2, m1, mh, ph, p1, p2] =
                [fv[0][i], fv[1][i], fv[2][i], fv[3][i], fv[4][i], fv[5][i]];
            let c1 = (p1 - m1) / (2.0 * hj);
            let c2 = (ph - mh) / hj;
            let y0 = f0[i];
            let fw1 = (4.0 * (p1 - y0) - (p2 - y0)) / (2.0 * hj);
            let fw2 = (4.0 * (ph - y0) - (p1 - y0)) / hj;
            let bw1 = ((m2 - y0) - 4.0 * (m1 - y0)) / (2.0 * hj);
            let bw2 = ((m1 - y0) - 4.0 * (mh - y0)) / hj;
            let s1 = (fv[7][i] - fv[6][i]) / (hj / 8.0);
            let s2 = (fv[9][i] - fv[8][i]) / (hj / 16.0);
            let cands = [
                ((4.0 * c2 - c1) / 3.0, (c2 - c1).abs()),
                ((4.0 * s2 - s1) / 3.0, (s2 - s1).abs()),
                ((4.0 * fw2 - fw1) / 3.0, (fw2 - fw1).abs()),
                ((4.0 * bw2 - bw1) / 3.0, (bw2 - bw1).abs()),
            ];
            // central unless a one-sided estimate is clearly more self-consistent, or one side
            // left the domain of the base point
            let best = match (minus_ok, plus_ok) {
                (true, false) => cands[3],
                (false, true) => cands[2],
                _ => {
                    let mut best = cands[0];
                    for c in &cands[1..] {
                        if c.1 < 0.25 * best.1 {
                            best = *c;
                        }
                    }
                    best
                }
            };
            jac[i * n + j] = best.0;
        }
    }
}

/// Worst column-norm-scaled error between a Jacobian and a reference (row-major `m x n`):
/// `max_j max_i |a_ij - b_ij| / max(||b_.j||_inf, floor)`. Returns `(error, row, col)`.
pub fn column_scaled_error(
    a: &[f64],
    b: &[f64],
    m: usize,
    n: usize,
    floor: f64,
) -> (f64, usize, usize) {
    let mut worst = (0.0, 0, 0);
    for j in 0..n {
        let mut norm = floor;
        for i in 0..m {
            norm = norm.max(b[i * n + j].abs()).max(a[i * n + j].abs());
        }
        for i in 0..m {
            let e = (a[i * n + j] - b[i * n + j]).abs() / norm;
            if e > worst.0 || e.is_nan() {
                worst = (e, i, j);
            }
        }
    }
    worst
}

/// Central-difference Jacobian of `f: R^n -> R^k` at `x` with relative step `rel` (absolute step
/// `rel * max(|x_j|, 1)`); returns the `k x n` matrix row-major. For smooth functions; use
/// [`jacobian`] where `f` is built on C1 tables.
pub fn central_jacobian<F: FnMut(&[f64], &mut [f64])>(
    mut f: F,
    x: &[f64],
    k: usize,
    rel: f64,
) -> Vec<f64> {
    let n = x.len();
    let mut jac = vec![0.0; k * n];
    let mut xp = x.to_vec();
    let mut fp = vec![0.0; k];
    let mut fm = vec![0.0; k];
    for j in 0..n {
        let h = rel * x[j].abs().max(1.0);
        xp[j] = x[j] + h;
        f(&xp, &mut fp);
        xp[j] = x[j] - h;
        f(&xp, &mut fm);
        xp[j] = x[j];
        for i in 0..k {
            jac[i * n + j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    jac
}

/// Largest entrywise relative mismatch `|a - b| / max(|a|, |b|, floor)`.
pub fn max_rel_error(a: &[f64], b: &[f64], floor: f64) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / x.abs().max(y.abs()).max(floor))
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    #[test]
    fn central_differences_of_a_quadratic() {
        let j =
            super::central_jacobian(|x, o| o[0] = x[0] * x[0] + 3.0 * x[1], &[2.0, 1.0], 1, 1e-6);
        assert!(super::max_rel_error(&j, &[4.0, 3.0], 1e-12) < 1e-8);
        assert!(super::max_rel_error(&j, &[4.0, 3.0 * (1.0 + 1e-5)], 1e-12) > 5e-6);
    }

    #[test]
    fn checker_is_exact_on_a_cubic_and_detects_errors() {
        let mut f = |x: &[f64], y: &mut [f64]| {
            y[0] = x[0] * x[0] * x[1] + x[1].powi(3);
            y[1] = x[0].sin() * x[1];
        };
        let x = [0.7, -1.3];
        let mut j = vec![0.0; 4];
        super::jacobian(&mut f, &x, &[1e-2, 1e-2], 2, &mut j);
        let exact = [
            2.0 * 0.7 * -1.3,
            0.49 + 3.0 * 1.69,
            0.7f64.cos() * -1.3,
            0.7f64.sin(),
        ];
        let (e, _, _) = super::column_scaled_error(&j, &exact, 2, 2, 1e-300);
        assert!(e < 1e-9, "{e}");
        let mut wrong = exact;
        wrong[1] *= 1.0 + 1e-4;
        assert!(super::column_scaled_error(&wrong, &exact, 2, 2, 1e-300).0 > 5e-5);
    }

    #[test]
    fn kinked_second_derivative_is_handled_by_the_clean_side() {
        // f = x^2 for x < 0.3, else 0.09 + 0.6 (x - 0.3) + 2 (x - 0.3)^2: C1, f'' jumps at 0.3.
        let g = |x: f64| {
            if x < 0.3 {
                x * x
            } else {
                0.09 + 0.6 * (x - 0.3) + 2.0 * (x - 0.3) * (x - 0.3)
            }
        };
        for x0 in [0.2999, 0.3003, 0.29995, 0.29999] {
            let mut f = |x: &[f64], y: &mut [f64]| y[0] = g(x[0]);
            let mut j = [0.0];
            super::jacobian(&mut f, &[x0], &[1e-3], 1, &mut j);
            let exact = if x0 < 0.3 {
                2.0 * x0
            } else {
                0.6 + 4.0 * (x0 - 0.3)
            };
            assert!(
                (j[0] - exact).abs() < 1e-9 * exact.abs(),
                "{x0}: {} vs {exact}",
                j[0]
            );
        }
    }
}
