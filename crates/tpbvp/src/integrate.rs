//! Integrators used by both sweeps: the classical fixed-step Runge-Kutta 4
//! and the adaptive Dormand-Prince 5(4) pair with its 4th-order continuous
//! extension (dense output), plus cubic Hermite interpolation of stored steps
//! and Illinois root finding for event location (Omega = 0).
//!
//! All functions work on caller-owned slices; the `*Work` structs hold the
//! stage vectors so that no step allocates.

/// Which integrator the sweeps use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Classical RK4, one step per grid interval (control segment, split at
    /// switch times), optionally subdivided to at most `max_step`.
    Rk4 {
        /// Largest step; `f64::INFINITY` for one step per interval.
        max_step: f64,
    },
    /// The same forward RK4 steps, with the exact *discrete* adjoint of the
    /// RK4 map in the backward sweep (the adjoint Runge-Kutta scheme of
    /// Eqs V.42 and V.45 on the forward stage points): the node gradients are
    /// then the exact gradients of the discretised cost and constraints (up
    /// to the cutoff step's length sensitivity, taken as f(tau)), so the step
    /// control keeps working when the projected gradient is far below the
    /// O(h^4) mismatch of the continuous adjoint.
    Rk4Discrete {
        /// Largest step; `f64::INFINITY` for one step per interval.
        max_step: f64,
    },
    /// Adaptive Dormand-Prince 5(4) with error control and dense output,
    /// restarted at every grid breakpoint (control node, switch time).
    DormandPrince {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance, multiplied per state by its reference scale.
        atol: f64,
    },
}

impl Default for Method {
    fn default() -> Self {
        Method::Rk4 {
            max_step: f64::INFINITY,
        }
    }
}

/// Stage storage for [`rk4_step`].
#[derive(Debug, Clone)]
pub struct Rk4Work {
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4Work {
    /// Buffers for dimension `n`.
    pub fn new(n: usize) -> Self {
        Rk4Work {
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            tmp: vec![0.0; n],
        }
    }

    /// Stage derivatives `k2`, `k3` of the last [`rk4_step`] (the discrete
    /// adjoint rebuilds the stage states from them without new evaluations).
    pub fn k2_k3(&self) -> (&[f64], &[f64]) {
        (&self.k2, &self.k3)
    }
}

/// One classical RK4 step of length `h` from `(t, y0)` with `k1 = f(t, y0)`
/// given; writes `y1`. Calls `rhs` three times.
pub fn rk4_step<F: FnMut(f64, &[f64], &mut [f64])>(
    rhs: &mut F,
    t: f64,
    h: f64,
    y0: &[f64],
    k1: &[f64],
    y1: &mut [f64],
    w: &mut Rk4Work,
) {
    let n = y0.len();
    for i in 0..n {
        w.tmp[i] = y0[i] + 0.5 * h * k1[i];
    }
    rhs(t + 0.5 * h, &w.tmp, &mut w.k2);
    for i in 0..n {
        w.tmp[i] = y0[i] + 0.5 * h * w.k2[i];
    }
    rhs(t + 0.5 * h, &w.tmp, &mut w.k3);
    for i in 0..n {
        w.tmp[i] = y0[i] + h * w.k3[i];
    }
    rhs(t + h, &w.tmp, &mut w.k4);
    for i in 0..n {
        y1[i] = y0[i] + h / 6.0 * (k1[i] + 2.0 * w.k2[i] + 2.0 * w.k3[i] + w.k4[i]);
    }
}

// Dormand-Prince 5(4) coefficients (Hairer, Norsett & Wanner, dopri5).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Stage storage for [`dp45_step`] and its dense output.
#[derive(Debug, Clone)]
pub struct Dp45Work {
    /// Stages k2..k7 (k7 = f(t + h, y1), the FSAL stage).
    pub k: [Vec<f64>; 6],
    tmp: Vec<f64>,
    /// Dense-output coefficients of the last step.
    pub cont: [Vec<f64>; 5],
}

impl Dp45Work {
    /// Buffers for dimension `n`.
    pub fn new(n: usize) -> Self {
        Dp45Work {
            k: std::array::from_fn(|_| vec![0.0; n]),
            tmp: vec![0.0; n],
            cont: std::array::from_fn(|_| vec![0.0; n]),
        }
    }
    /// The FSAL stage f(t + h, y1) of the last step.
    pub fn k7(&self) -> &[f64] {
        &self.k[5]
    }
}

/// One Dormand-Prince 5(4) step from `(t, y0)` with `k1 = f(t, y0)`; writes
/// the 5th-order solution `y1` and returns the RMS error norm scaled by
/// `atol[i] + rtol * max(|y0_i|, |y1_i|)` (accept when <= 1). Calls `rhs`
/// six times; `w.k7()` then holds f(t + h, y1).
#[allow(clippy::too_many_arguments)]
pub fn dp45_step<F: FnMut(f64, &[f64], &mut [f64])>(
    rhs: &mut F,
    t: f64,
    h: f64,
    y0: &[f64],
    k1: &[f64],
    y1: &mut [f64],
    rtol: f64,
    atol: &[f64],
    w: &mut Dp45Work,
) -> f64 {
    let n = y0.len();
    let [k2, k3, k4, k5, k6, k7] = &mut w.k;
    let tmp = &mut w.tmp;
    for i in 0..n {
        tmp[i] = y0[i] + h * A21 * k1[i];
    }
    rhs(t + C2 * h, tmp, k2);
    for i in 0..n {
        tmp[i] = y0[i] + h * (A31 * k1[i] + A32 * k2[i]);
    }
    rhs(t + C3 * h, tmp, k3);
    for i in 0..n {
        tmp[i] = y0[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
    }
    rhs(t + C4 * h, tmp, k4);
    for i in 0..n {
        tmp[i] = y0[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
    }
    rhs(t + C5 * h, tmp, k5);
    for i in 0..n {
        tmp[i] = y0[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
    }
    rhs(t + h, tmp, k6);
    for i in 0..n {
        y1[i] = y0[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
    }
    rhs(t + h, y1, k7);
    let mut acc = 0.0;
    for i in 0..n {
        let e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        let sc = atol[i] + rtol * y0[i].abs().max(y1[i].abs());
        acc += (e / sc) * (e / sc);
    }
    // dense output coefficients (contd5)
    let [r1, r2, r3, r4, r5] = &mut w.cont;
    for i in 0..n {
        r1[i] = y0[i];
        let dy = y1[i] - y0[i];
        r2[i] = dy;
        let bspl = h * k1[i] - dy;
        r3[i] = bspl;
        r4[i] = dy - h * k7[i] - bspl;
        r5[i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
    }
    if n == 0 {
        return 0.0;
    }
    (acc / n as f64).sqrt()
}

/// Dense output of the last [`dp45_step`] at fraction `theta` in [0, 1].
pub fn dp45_dense(w: &Dp45Work, theta: f64, out: &mut [f64]) {
    let s = 1.0 - theta;
    let [r1, r2, r3, r4, r5] = &w.cont;
    for i in 0..out.len() {
        out[i] = r1[i] + theta * (r2[i] + s * (r3[i] + theta * (r4[i] + s * r5[i])));
    }
}

/// Cubic Hermite interpolation on a step of length `h` from `(y0, f0)` to
/// `(y1, f1)` at fraction `theta`: 4th-order accurate for smooth solutions.
pub fn hermite(
    y0: &[f64],
    f0: &[f64],
    y1: &[f64],
    f1: &[f64],
    h: f64,
    theta: f64,
    out: &mut [f64],
) {
    let t2 = theta * theta;
    let t3 = t2 * theta;
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = t3 - 2.0 * t2 + theta;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = t3 - t2;
    for i in 0..out.len() {
        out[i] = h00 * y0[i] + h * h10 * f0[i] + h01 * y1[i] + h * h11 * f1[i];
    }
}

/// Find a root of `f` in `[a, b]` with `f(a) = fa < 0 <= f(b) = fb` by the
/// Illinois (modified regula falsi) method, to `|b - a| <= xtol`.
pub fn illinois<F: FnMut(f64) -> f64>(
    mut f: F,
    mut a: f64,
    mut fa: f64,
    mut b: f64,
    mut fb: f64,
    xtol: f64,
) -> f64 {
    let mut side = 0i32;
    for _ in 0..100 {
        if fb == 0.0 {
            return b;
        }
        if (b - a).abs() <= xtol {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !c.is_finite() || c <= a.min(b) || c >= a.max(b) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        if !fc.is_finite() {
            return 0.5 * (a + b);
        }
        if fc >= 0.0 {
            b = c;
            fb = fc;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        } else {
            a = c;
            fa = fc;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_and_dp45_integrate_exponential() {
        let mut rhs = |_t: f64, y: &[f64], f: &mut [f64]| f[0] = -y[0];
        let mut w = Rk4Work::new(1);
        let mut y = [1.0];
        let h = 0.01;
        for k in 0..100 {
            let k1 = [-y[0]];
            let mut y1 = [0.0];
            rk4_step(&mut rhs, k as f64 * h, h, &y, &k1, &mut y1, &mut w);
            y = y1;
        }
        assert!((y[0] - (-1.0f64).exp()).abs() < 1e-10);

        let mut dw = Dp45Work::new(1);
        let y0 = [1.0];
        let mut y1 = [0.0];
        let err = dp45_step(
            &mut rhs,
            0.0,
            0.1,
            &y0,
            &[-1.0],
            &mut y1,
            1e-8,
            &[1e-8],
            &mut dw,
        );
        assert!((y1[0] - (-0.1f64).exp()).abs() < 1e-9);
        assert!(err.is_finite());
        let mut mid = [0.0];
        dp45_dense(&dw, 0.5, &mut mid);
        assert!((mid[0] - (-0.05f64).exp()).abs() < 1e-8);
        let mut hm = [0.0];
        hermite(&y0, &[-1.0], &y1, dw.k7(), 0.1, 0.5, &mut hm);
        // cubic Hermite midpoint error bound h^4 max|y''''| / 384
        let bound = 0.1f64.powi(4) / 384.0;
        let err_h = (hm[0] - (-0.05f64).exp()).abs();
        assert!(
            err_h <= bound && err_h > 0.1 * bound,
            "{err_h:e} vs bound {bound:e}"
        );
    }

    #[test]
    fn illinois_finds_root() {
        let r = illinois(|x| x * x - 2.0, 0.0, -2.0, 2.0, 2.0, 1e-14);
        assert!((r - 2f64.sqrt()).abs() < 1e-12);
    }
}
