//! Finite-difference checking (the one checker of the workspace's solver
//! side): central differences of a vector function, used by the tests to
//! prove analytic Jacobians and adjoint gradients.

/// Central-difference Jacobian of `f: R^n -> R^k` at `x` with relative step
/// `rel` (absolute step `rel * max(|x_j|, 1)`); returns k x n row-major.
pub fn fd_jacobian<F: FnMut(&[f64], &mut [f64])>(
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

/// Largest entrywise mismatch `|a - b| / (atol + rtol-scale)` where the scale
/// is `max(|a|, |b|, floor)`; returns the worst relative error.
pub fn max_rel_error(a: &[f64], b: &[f64], floor: f64) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / x.abs().max(y.abs()).max(floor))
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fd_of_quadratic() {
        let j = fd_jacobian(|x, o| o[0] = x[0] * x[0] + 3.0 * x[1], &[2.0, 1.0], 1, 1e-6);
        assert!(max_rel_error(&j, &[4.0, 3.0], 1e-12) < 1e-8);
    }
}
