//! Closed-loop replay with neighboring-optimal terminal-miss feedback (issue 8, capability 2;
//! seed IV.B.3 "G&C performance robustness"): the dispersed sample flies the nominal control
//! history plus a correction computed from the solver's own influence functions at the nominal.
//!
//! # The law implemented: minimum-control-effort terminal-miss nulling, re-planned
//! At the nominal, the backward sweep gives the constraint influence functions `Lambda(t)`
//! (n x q, Eq V.45) with the free-final-time cutoff correction of the transversality condition
//! already applied (Eq V.46: `Lambda(tau) = Psi_x^T - Omega_x^T Psidot^T / Omegadot`), so that
//! to first order a state deviation `dx(t)` changes the terminal constraints at the (moved)
//! cutoff by
//!
//! ```text
//! dpsi(t) = Lambda(t)^T dx(t)                    (predicted terminal miss)
//! ```
//!
//! and a control correction `du` on `[t, tau]` changes them by `int Lambda^T f_u du`. The
//! correction of least effort `int du^T W du` that nulls `dpsi(t)` is (Bryson & Ho 1975,
//! ch. 6-7, the `I_psipsi` part of the neighboring extremal; the influence-function quantity
//! of the solver's own correction step)
//!
//! ```text
//! du(s) = -W^-1 f_u(s)^T Lambda(s) I_psipsi(t)^-1 dpsi(t),
//! I_psipsi(t) = int_t^tau Lambda^T f_u W^-1 f_u^T Lambda ds.
//! ```
//!
//! # What is applied (re-planning at every integration step)
//! At every guidance instant `t_k` (the sample's RK4 step boundaries, <= `max_step_s`) the
//! predicted miss is re-evaluated and the plan's multiplier `nu_k = I_psipsi^-1 dpsi`
//! recomputed; between instants the planned correction `du(s) = -N W^-1 B nu_k`
//! (`B = f_u^T Lambda diag(1/tol)`, linear in time between the nominal's boundaries) is
//! applied. `N` is the guidance gain ([`ClosedLoopSettings::gain`], default 1: the least-effort
//! plan itself). Psi is scaled by the leg's constraint tolerances and
//! `W^-1 = diag(control_scales^2)` (the solver's control scales), so `I_psipsi` is
//! dimensionless.
//!
//! # Scheduled on the cutoff variable, not on the clock
//! The leg ends on a speed (`Omega`, Eq V.94), and its Q-hold loop forgets early deviations:
//! `Lambda` is small except in the last ~10-30 s, so the miss is decided by the gains of the
//! last few seconds before the sample's OWN cutoff. A 2 % drag error moves that cutoff by
//! ~5 s, a large part of the window. So the guidance quantities are taken at the nominal's
//! *phase* with the sample's `Omega` (speed) ([`Gains::phase`]: `Omega` of the nominal as a
//! cubic Hermite in time, solved by Newton), the deviation is taken from the nominal state at
//! that phase (the step's cubic Hermite dense output, [`Gains::nominal_state`]), and the
//! nominal control is flown at the matched nominal time `t + (t_n - t_k)`. This is the same
//! first-order law (the cutoff-corrected `Lambda` gives `Lambda^T f = 0` for a shift along
//! the nominal when its control is shifted with it), re-indexed so that its last updates act
//! on the right part of the gain history. With the clock indexing of the first version the
//! short-leg RMS miss ratio was 3.6 for a drag error alone; with the phase, 59.
//!
//! # What the guidance senses: air data, density altitude, model error
//! The state the on-board model is compared in is the *density-altitude* state `x~`: the
//! radius moved to the altitude `h~` where the model's density equals the true one
//! (`rho(h~) = k rho(h)`, `k = 1 + dk` from air data, 4 Newton steps on the atmosphere). At
//! `x~` the model's Q, the Q hold's command and the aerodynamic forces ARE the true ones, so a
//! density error is no model error there. (The first version compared at `x` and predicted the
//! density's direct effect `Q dk` on the true-Q constraint, ~100 tolerances per 1 %, against
//! its effect through the loop: a cancellation whose second-order rest made the closed loop
//! 4x worse than the open loop for a density error alone.) With the ratio varying with
//! altitude, `h~` moves faster than `h`: `d h~/d h = (k' rho + k rho') / rho'(h~)`, added to the
//! radius rate error. The model error of the rates `d = f_true(x, u) - f_model(x~, u)`
//! (accelerometers against the on-board model; it carries the CL/CD/CT/Isp errors), held
//! from `t_k` to the cutoff, changes the scaled constraints by
//!
//! ```text
//! dpsi(t_k) = L(t_n)^T (x~ - x_nom(t_n)) + (Sd(t_n) + psi_d)^T d,
//! L = Lambda diag(1/tol),  Sd(t) = int_t^tau L ds,
//! ```
//!
//! `t_n` the matched nominal time and `psi_d` the direct dependence of dQ/dt on the rates at
//! the cutoff. `d` is evaluated at `t_k` with the commands in force, from the replay's trim
//! warm start (restored after, so the integration is unchanged). The nominal's own terminal
//! residual (within the solver's tolerance) is not corrected: the law steers back to the
//! nominal's terminal values, so a zero dispersion flies the nominal exactly.
//!
//! Why this law and not the full neighboring extremal (Bryson & Ho ch. 6, with the Riccati
//! gain from `H_xx`, `H_ux`, `H_uu`): the solver is a first-order (gradient / influence
//! function) method and computes neither the second derivatives of the Hamiltonian nor the
//! Riccati sweep; the leg's `H_uu` is only the small command-smoothing term. The
//! terminal-miss part of the neighboring extremal needs only `Lambda`, `f_u`, `W` and
//! `I_psipsi`, all of which the sweep already has; it steers the perturbed trajectory back to
//! the terminal constraints (Q = Q_D, dQ/dt = 0 at the cutoff) and leaves the propellant to the
//! nominal's first-order optimality. The `I_psiJ` term is not applied, by design: in the
//! solver's step (Eqs V.47-V.53) it forms, with `H_u^J`, the cost gradient projected on the
//! constraints' tangent, `-K W^-1 (H_u^J^T - f_u^T Lambda I_psipsi^-1 I_psiJ)`; from the
//! nominal's histories that is the same for every sample (the nominal's own projected
//! gradient, below the solver's optimality tolerance), so it would move even a zero-dispersion
//! flight and save nothing that depends on the dispersion (that needs the Riccati terms).
//!
//! # Near the cutoff
//! `I_psipsi -> 0` as the matched time-to-go `tau - t_n -> 0`, so `nu` grows like
//! `1/(tau - t_n)`. The plan is no longer updated below the matched time-to-go
//! [`ClosedLoopSettings::freeze_time_to_go_s`] (default 3 s) or where `I_psipsi` is
//! numerically singular; the last plan is then flown to the cutoff.
//!
//! # Measured (docs/ROBUSTNESS.md "Closed loop and re-optimization")
//! Short leg 2 of the tests (6000 ft/s), 16 samples with every small dispersion on at once: RMS
//! terminal miss open/closed 78.8, worst sample 13.2 (the issue's 10x, asserted). Shipped leg 2
//! (1970 s): 22 on the small dispersions (200 samples), 4.6 on the shipped study's large ones
//! (CL 3 %, CD 5 %, CT 3 %, ...: the first-order law's limit), no sample failing.
//!
//! # Discretisation and limits
//! The sample's steps are the nominal's until its own cutoff; the guidance quantities live on
//! the nominal's step boundaries (interpolated to the matched phase), computed
//! once ([`Gains::compute`]); a sample allocates nothing per step. The leg's own inner loops
//! (command lag, Q hold sensing the sample's true Q) are unchanged: the correction is added to
//! the solver's controls `(u_a,c, u_alpha)`, then limited: `u_a,c` to `[0, sqrt(Phi_max)]` and
//! `u_alpha` to the aero data's alpha range, each range widened to contain the nominal's own
//! value (so the nominal is never changed). With a zero dispersion every `nu_k` is exactly
//! zero and the integration is the nominal's, bit for bit (the same steps, evaluations and
//! `k1` reuse as [`hsv_tpbvp::Sweep::forward`]; tested).

#![allow(clippy::needless_range_loop)] // small fixed-size index arithmetic (N, M, Q)

use hsv_tpbvp::integrate::{Rk4Work, illinois, rk4_step};
use hsv_tpbvp::{ControlHistory, Method, Problem, Sweep};
use serde::Deserialize;

use super::dispersion::Sample;
use super::replay::{self, MAX_STEPS, Outcome, Replay, Track};
use crate::legs::LegProblem;

/// Number of controls of a leg problem.
const M: usize = crate::legs::problem::M;
/// Number of states of a leg problem.
const N: usize = crate::legs::problem::N;
/// Number of terminal constraints of a leg problem.
const Q: usize = 2;

fn d_gain() -> f64 {
    1.0
}
fn d_freeze() -> f64 {
    3.0
}

/// `[study.closed_loop]`: the guidance law's settings.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClosedLoopSettings {
    /// Guidance gain `N` [-], [0.1, 20] (1: the least-effort plan re-evaluated; default 1).
    #[serde(default = "d_gain")]
    pub gain: f64,
    /// Time-to-go below which the plan is no longer updated (held to the cutoff) \[s\],
    /// [0, 1000] (default 3).
    #[serde(default = "d_freeze")]
    pub freeze_time_to_go_s: f64,
}

impl Default for ClosedLoopSettings {
    fn default() -> Self {
        ClosedLoopSettings {
            gain: d_gain(),
            freeze_time_to_go_s: d_freeze(),
        }
    }
}

/// The guidance quantities on the nominal's step boundaries (computed once).
#[derive(Debug, Clone)]
pub struct Gains {
    /// Boundary times \[s\].
    pub times: Vec<f64>,
    /// Nominal states at the boundaries (`boundaries x 9`).
    pub x_nom: Vec<f64>,
    /// Nominal state rates at the boundaries (`boundaries x 9`; the cubic Hermite dense
    /// output between boundaries).
    pub f_nom: Vec<f64>,
    /// The cutoff function `Omega` (Eq V.94, increasing to 0 at the cutoff) at the boundaries.
    pub omega: Vec<f64>,
    /// `dOmega/dt` along the nominal at the boundaries.
    pub omega_dot: Vec<f64>,
    /// Scaled influence functions `L = Lambda diag(1/tol)` (`boundaries x (9 x 2)`).
    pub l: Vec<f64>,
    /// Disturbance influence `Sd(t) = int_t^tau L ds` (`boundaries x (9 x 2)`).
    pub sd: Vec<f64>,
    /// `B = f_u^T L` (`boundaries x (2 x 2)`, control row, constraint column).
    pub b: Vec<f64>,
    /// `I_psipsi(t)` (`boundaries x (2 x 2)`, scaled constraints).
    pub i_psipsi: Vec<f64>,
    /// Direct sensitivity of the scaled constraints at the cutoff to a model error of the
    /// rates (`9 x 2`: dQ/dt contains the rates).
    pub psi_d: [f64; N * Q],
    /// `N W^-1` per control.
    pub n_winv: [f64; M],
    /// Matched time-to-go below which the plan is no longer updated \[s\].
    pub freeze_time_to_go_s: f64,
    /// Lower limits of `(u_a,c, u_alpha)`.
    pub u_lo: [f64; M],
    /// Upper limits of `(u_a,c, u_alpha)`.
    pub u_hi: [f64; M],
    /// Cutoff time of the nominal \[s\].
    pub tau: f64,
}

impl Gains {
    /// Gains from the nominal: one forward and one backward sweep of the undispersed leg `p`
    /// with `controls`, then the backward quadrature of `I_psipsi` (trapezoidal on the step
    /// boundaries) and `K` at every boundary (see the module docs).
    pub fn compute(
        p: &LegProblem,
        controls: &ControlHistory,
        method: Method,
        s: &ClosedLoopSettings,
    ) -> Result<Gains, String> {
        if !matches!(method, Method::Rk4 { .. } | Method::Rk4Discrete { .. }) {
            return Err(
                "the closed loop needs an RK4 nominal (solver.method rk4 or rk4_discrete)".into(),
            );
        }
        let mut sweep = Sweep::new(p);
        let mut ctrl = controls.clone();
        let pen = vec![1.0; p.n_inequalities()];
        p.with_ctx(|c| *c = hsv_dynamics::EvalContext::new());
        sweep
            .forward(p, &mut ctrl, &[], &[], &pen, method, MAX_STEPS)
            .map_err(|e| e.to_string())?;
        sweep
            .backward(p, &ctrl, &[], &[], &pen, method)
            .map_err(|e| e.to_string())?;
        let nb = sweep.n_boundaries();
        let scales = p.scales();
        let winv: [f64; M] = [
            scales.controls[0] * scales.controls[0],
            scales.controls[1] * scales.controls[1],
        ];
        let tol = [scales.constraints[0], scales.constraints[1]];
        // B_b = f_u^T L (m x q), L = Lambda diag(1/tol)
        let mut lmat = vec![0.0; nb * N * Q];
        let mut bmat = vec![0.0; nb * M * Q];
        let mut fx = vec![0.0; N * N];
        let mut fu = vec![0.0; N * M];
        let mut u = [0.0; M];
        for b in 0..nb {
            let t = sweep.time(b);
            let x = sweep.state(b);
            let lam = sweep.big_lambda(b);
            for i in 0..N {
                for c in 0..Q {
                    lmat[(b * N + i) * Q + c] = lam[i * Q + c] / tol[c];
                }
            }
            ctrl.eval(t, &mut u);
            fx.fill(0.0);
            fu.fill(0.0);
            p.dynamics_jacobians(t, x, &u, 0, &mut fx, &mut fu);
            for j in 0..M {
                for c in 0..Q {
                    bmat[(b * M + j) * Q + c] = (0..N)
                        .map(|i| fu[i * M + j] * lmat[(b * N + i) * Q + c])
                        .sum();
                }
            }
        }
        // the direct sensitivity of the (true-Q) terminal constraints to the density ratio at
        // the cutoff, psi_k(tau) (central differences in k at k = 1), and the disturbance
        // influence Sd(t_b) = int_{t_b}^tau L ds (n x q): a model error d = f_true - f_model
        // held from t_b on changes the scaled constraints by Sd^T d
        // direct dependence of the terminal constraints on a model error at the cutoff:
        // dQ/dt = rho'(h) r' V^2 / 2 + rho v . v' contains the rates themselves
        let mut psi_d = [0.0; N * Q];
        {
            let xf = sweep.state(nb - 1);
            let o = &p.model.options;
            let at = o.atmosphere.eval(xf[0] - o.planet.r_ref_ft);
            let vv = xf[3] * xf[3] + xf[4] * xf[4] + xf[5] * xf[5];
            psi_d[1] = 0.5 * at.drho_dh * vv / tol[1];
            for i in 3..6 {
                psi_d[i * Q + 1] = at.density_slug_ft3 * xf[i] / tol[1];
            }
        }
        let mut sd = vec![0.0; nb * N * Q];
        for b in (0..nb - 1).rev() {
            let h = sweep.time(b + 1) - sweep.time(b);
            for e in 0..N * Q {
                sd[b * N * Q + e] = sd[(b + 1) * N * Q + e]
                    + 0.5 * h * (lmat[b * N * Q + e] + lmat[(b + 1) * N * Q + e]);
            }
        }
        // I(t_b) = int_{t_b}^tau B^T W^-1 B, trapezoidal, backward from I(tau) = 0
        let integrand = |b: usize| -> [f64; 4] {
            let mut r = [0.0; 4];
            for c in 0..Q {
                for d in 0..Q {
                    r[c * Q + d] = (0..M)
                        .map(|j| bmat[(b * M + j) * Q + c] * winv[j] * bmat[(b * M + j) * Q + d])
                        .sum();
                }
            }
            r
        };
        let mut ipp = vec![0.0; nb * 4];
        for b in (0..nb - 1).rev() {
            let h = sweep.time(b + 1) - sweep.time(b);
            let (f0, f1) = (integrand(b), integrand(b + 1));
            for e in 0..4 {
                ipp[b * 4 + e] = ipp[(b + 1) * 4 + e] + 0.5 * h * (f0[e] + f1[e]);
            }
        }
        let tau = sweep.tau;
        // nominal rates and cutoff function at the boundaries (the phase match)
        let mut f_nom = vec![0.0; nb * N];
        let mut omega = vec![0.0; nb];
        let mut omega_dot = vec![0.0; nb];
        for b in 0..nb {
            let t = sweep.time(b);
            let x = sweep.state(b);
            ctrl.eval(t, &mut u);
            p.dynamics(t, x, &u, 0, &mut f_nom[b * N..(b + 1) * N]);
            omega[b] = p.cutoff(t, x);
            let mut om_x = [0.0; N];
            let om_t = p.cutoff_gradient(t, x, &mut om_x);
            omega_dot[b] = om_t + (0..N).map(|i| om_x[i] * f_nom[b * N + i]).sum::<f64>();
        }
        // control limits (widened to the nominal's values)
        let lim = hsv_dynamics::vehicle_model::VehicleModel::limits(&p.model.vehicle);
        let mut u_lo = [0.0, lim.alpha_min_rad];
        let mut u_hi = [p.phi_max.max(0.0).sqrt(), lim.alpha_max_rad];
        for node in 0..ctrl.n_nodes() {
            let v = ctrl.node(node);
            for j in 0..M {
                u_lo[j] = u_lo[j].min(v[j]);
                u_hi[j] = u_hi[j].max(v[j]);
            }
        }
        let mut x_nom = Vec::with_capacity(nb * N);
        let mut times = Vec::with_capacity(nb);
        for b in 0..nb {
            x_nom.extend_from_slice(sweep.state(b));
            times.push(sweep.time(b));
        }
        Ok(Gains {
            times,
            x_nom,
            f_nom,
            omega,
            omega_dot,
            l: lmat,
            sd,
            b: bmat,
            i_psipsi: ipp,
            psi_d,
            n_winv: [s.gain * winv[0], s.gain * winv[1]],
            freeze_time_to_go_s: s.freeze_time_to_go_s,
            u_lo,
            u_hi,
            tau,
        })
    }

    /// Number of boundaries.
    pub fn n_boundaries(&self) -> usize {
        self.times.len()
    }

    /// The nominal phase matched to a sample whose cutoff function is `omega_s`: the interval
    /// `b` and fraction `th` in `[0, 1]` where the nominal's `Omega` (cubic Hermite in time from
    /// the boundary values and rates) equals `omega_s`, searched forward from `hint`; clamped to
    /// the nominal's start and cutoff. A sample exactly on a nominal boundary gets `th = 0`
    /// exactly.
    pub fn phase(&self, omega_s: f64, hint: usize) -> (usize, f64) {
        let nb = self.times.len();
        if nb < 2 || omega_s <= self.omega[0] {
            return (0, 0.0);
        }
        let mut b = hint.min(nb - 2);
        while b > 0 && self.omega[b] > omega_s {
            b -= 1;
        }
        while b + 2 < nb && self.omega[b + 1] <= omega_s {
            b += 1;
        }
        if self.omega[b + 1] <= omega_s {
            return (b, 1.0);
        }
        let (o0, o1) = (self.omega[b], self.omega[b + 1]);
        if omega_s == o0 {
            return (b, 0.0);
        }
        let h = self.times[b + 1] - self.times[b];
        let (m0, m1) = (h * self.omega_dot[b], h * self.omega_dot[b + 1]);
        let mut th = ((omega_s - o0) / (o1 - o0)).clamp(0.0, 1.0);
        for _ in 0..4 {
            let (t2, t3) = (th * th, th * th * th);
            let g = (2.0 * t3 - 3.0 * t2 + 1.0) * o0
                + (t3 - 2.0 * t2 + th) * m0
                + (-2.0 * t3 + 3.0 * t2) * o1
                + (t3 - t2) * m1
                - omega_s;
            let dg = (6.0 * t2 - 6.0 * th) * (o0 - o1)
                + (3.0 * t2 - 4.0 * th + 1.0) * m0
                + (3.0 * t2 - 2.0 * th) * m1;
            if dg.is_nan() || dg <= 0.0 {
                break;
            }
            th = (th - g / dg).clamp(0.0, 1.0);
        }
        (b, th)
    }

    /// The nominal time at phase `(b, th)` \[s\].
    pub fn phase_time(&self, b: usize, th: f64) -> f64 {
        let nb = self.times.len();
        if b + 1 >= nb {
            return self.times[nb - 1];
        }
        self.times[b] + th * (self.times[b + 1] - self.times[b])
    }

    /// The nominal state at phase `(b, th)` (cubic Hermite dense output of the step).
    pub fn nominal_state(&self, b: usize, th: f64, out: &mut [f64]) {
        let nb = self.times.len();
        if b + 1 >= nb || th == 0.0 {
            let b = b.min(nb - 1);
            out.copy_from_slice(&self.x_nom[b * N..(b + 1) * N]);
            return;
        }
        let h = self.times[b + 1] - self.times[b];
        let (t2, t3) = (th * th, th * th * th);
        let (h00, h10, h01, h11) = (
            2.0 * t3 - 3.0 * t2 + 1.0,
            (t3 - 2.0 * t2 + th) * h,
            -2.0 * t3 + 3.0 * t2,
            (t3 - t2) * h,
        );
        for i in 0..N {
            out[i] = h00 * self.x_nom[b * N + i]
                + h10 * self.f_nom[b * N + i]
                + h01 * self.x_nom[(b + 1) * N + i]
                + h11 * self.f_nom[(b + 1) * N + i];
        }
    }

    /// The plan's multiplier `nu = I_psipsi^-1 dpsi` at phase `(b, th)` for the predicted scaled
    /// miss `dpsi = L^T dx + (Sd + psi_d)^T d + psi_k dk` (`dx` the state deviation from the
    /// matched nominal state, `d` the sensed model error, `dk` the sensed density ratio error;
    /// `L`, `Sd` and `I_psipsi` interpolated linearly in the step); `None` where `I_psipsi` is
    /// numerically singular. Zeros stay exact zeros.
    pub fn multiplier(&self, b: usize, th: f64, dx: &[f64], d: &[f64]) -> Option<[f64; Q]> {
        let nb = self.times.len();
        let (b0, b1) = if b + 1 < nb {
            (b, b + 1)
        } else {
            (nb - 1, nb - 1)
        };
        let lerp = |v: &[f64], stride: usize, e: usize| {
            let a = v[b0 * stride + e];
            if th == 0.0 {
                a
            } else {
                (1.0 - th) * a + th * v[b1 * stride + e]
            }
        };
        let mut dpsi = [0.0; Q];
        for (c, dp) in dpsi.iter_mut().enumerate() {
            let mut acc = 0.0;
            for i in 0..N {
                if dx[i] != 0.0 {
                    acc += lerp(&self.l, N * Q, i * Q + c) * dx[i];
                }
                if d[i] != 0.0 {
                    acc += (lerp(&self.sd, N * Q, i * Q + c) + self.psi_d[i * Q + c]) * d[i];
                }
            }
            *dp = acc;
        }
        let i: [f64; 4] = std::array::from_fn(|e| lerp(&self.i_psipsi, 4, e));
        let det = i[0] * i[3] - i[1] * i[2];
        let tr = i[0] + i[3];
        if !(det.is_finite() && tr > 0.0 && det > 1e-12 * tr * tr) {
            return None;
        }
        let inv = [i[3] / det, -i[1] / det, -i[2] / det, i[0] / det];
        let mut nu = [0.0; Q];
        for (c, n) in nu.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (e, dp) in dpsi.iter().enumerate() {
                if *dp != 0.0 {
                    acc += inv[c * Q + e] * dp;
                }
            }
            *n = acc;
        }
        Some(nu)
    }

    /// The planned correction `du = -N W^-1 B(tn) nu` at nominal time `tn` (`B` linear in time
    /// between boundaries, held beyond the last); `hint` is updated to the interval of `tn`.
    #[inline]
    pub fn correction(&self, tn: f64, hint: &mut usize, nu: &[f64; Q], du: &mut [f64; M]) {
        let nb = self.times.len();
        let mut b = (*hint).min(nb.saturating_sub(2));
        while b > 0 && self.times[b] > tn {
            b -= 1;
        }
        while b + 2 < nb && self.times[b + 1] <= tn {
            b += 1;
        }
        *hint = b;
        let (b0, b1, th) = if b + 1 < nb && tn < self.times[nb - 1] {
            let th = ((tn - self.times[b]) / (self.times[b + 1] - self.times[b])).clamp(0.0, 1.0);
            (b, b + 1, th)
        } else {
            (nb - 1, nb - 1, 0.0)
        };
        for j in 0..M {
            let mut acc = 0.0;
            for c in 0..Q {
                let bj =
                    (1.0 - th) * self.b[(b0 * M + j) * Q + c] + th * self.b[(b1 * M + j) * Q + c];
                acc += bj * nu[c];
            }
            du[j] = -self.n_winv[j] * acc;
        }
    }
}

/// Move the sample state `x` (radius, longitude, latitude, Earth-relative north-east-down
/// velocity, ...) to the position of the matched nominal state `xn`: the velocity vector is
/// turned with the position by the rotation that takes the sample's radial direction into the
/// nominal's (about their common normal), then resolved in the nominal's local frame; radius,
/// mass and the other states are kept. The deviation is then free of the along-track and
/// cross-track position differences, which do not enter the terminal constraints (Q and dQ/dt)
/// but whose north-east-down components are far from linear: phase-matched samples of the
/// 1970 s leg 2 are up to ~80 s apart in time, ~200 nmi of a path that passes near the
/// pole, where the north and east components of the same flight differ by thousands of ft/s.
/// Same longitude and latitude: `x` is unchanged, bit for bit.
fn transplant(x: &mut [f64; N], xn: &[f64; N]) {
    if x[1] == xn[1] && x[2] == xn[2] {
        return;
    }
    let frame = |lon: f64, lat: f64| {
        let (sn, cn) = lon.sin_cos();
        let (sm, cm) = lat.sin_cos();
        let p = [cm * cn, cm * sn, sm];
        let n = [-sm * cn, -sm * sn, cm];
        let e = [-sn, cn, 0.0];
        (p, n, e)
    };
    let (ps, ns, es) = frame(x[1], x[2]);
    let (pn, nn, en) = frame(xn[1], xn[2]);
    let v: [f64; 3] = std::array::from_fn(|i| x[3] * ns[i] + x[4] * es[i] - x[5] * ps[i]);
    let k = [
        ps[1] * pn[2] - ps[2] * pn[1],
        ps[2] * pn[0] - ps[0] * pn[2],
        ps[0] * pn[1] - ps[1] * pn[0],
    ];
    let sin_t = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
    let cos_t = ps[0] * pn[0] + ps[1] * pn[1] + ps[2] * pn[2];
    let vr = if sin_t > 0.0 {
        let k = [k[0] / sin_t, k[1] / sin_t, k[2] / sin_t];
        let kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
        let kxv = [
            k[1] * v[2] - k[2] * v[1],
            k[2] * v[0] - k[0] * v[2],
            k[0] * v[1] - k[1] * v[0],
        ];
        // Rodrigues: v cos + (k x v) sin + k (k . v)(1 - cos)
        std::array::from_fn(|i| v[i] * cos_t + kxv[i] * sin_t + k[i] * kv * (1.0 - cos_t))
    } else {
        v
    };
    let dot = |a: &[f64; 3], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    x[1] = xn[1];
    x[2] = xn[2];
    x[3] = dot(&vr, &nn);
    x[4] = dot(&vr, &en);
    x[5] = -dot(&vr, &pn);
}

/// Per-worker buffers of the closed-loop integration (reused from sample to sample).
#[derive(Debug)]
pub struct ClosedLoopWork {
    ys: Vec<f64>,
    us: Vec<f64>,
    ts: Vec<f64>,
    y: Vec<f64>,
    y1: Vec<f64>,
    k1: Vec<f64>,
    fbuf: Vec<f64>,
    tmp: Vec<f64>,
    rk: Rk4Work,
    rk2: Rk4Work,
    tau: f64,
    fevals: usize,
}

impl Default for ClosedLoopWork {
    fn default() -> Self {
        ClosedLoopWork {
            ys: Vec::new(),
            us: Vec::new(),
            ts: Vec::new(),
            y: vec![0.0; N],
            y1: vec![0.0; N],
            k1: vec![0.0; N],
            fbuf: vec![0.0; N],
            tmp: vec![0.0; N],
            rk: Rk4Work::new(N),
            rk2: Rk4Work::new(N),
            tau: f64::NAN,
            fevals: 0,
        }
    }
}

impl ClosedLoopWork {
    /// The trajectory flown last: states at the step boundaries (`boundaries x 9`).
    pub fn states(&self) -> &[f64] {
        &self.ys
    }

    /// The solver controls `(u_a,c, u_alpha)` flown at the step boundaries (nominal plus
    /// correction, limited; `boundaries x 2`).
    pub fn controls(&self) -> &[f64] {
        &self.us
    }

    /// Right-hand-side evaluations of the flight flown last: the integration's (RK4 stages,
    /// cutoff search) and the guidance's (the sensed model error: one true and one model
    /// evaluation per guidance update).
    pub fn fevals(&self) -> usize {
        self.fevals
    }
}

impl Track for ClosedLoopWork {
    fn n_boundaries(&self) -> usize {
        self.ts.len()
    }
    fn state(&self, b: usize) -> &[f64] {
        &self.ys[b * N..(b + 1) * N]
    }
    fn time(&self, b: usize) -> f64 {
        self.ts[b]
    }
    fn tau(&self) -> f64 {
        self.tau
    }
}

/// The closed-loop right-hand side: the replay dynamics with the commands
/// `u_nom(t) + du(t)` (limited), `du` the plan of the last guidance update.
struct Rhs<'r, 'a> {
    r: &'r Replay<'a>,
    g: &'r Gains,
    seg: usize,
    /// Nominal time minus sample time at the last guidance update \[s\].
    shift: f64,
    hint: usize,
    nu: [f64; Q],
    u: [f64; M],
    /// Evaluations so far.
    fevals: usize,
}

impl Rhs<'_, '_> {
    #[inline]
    fn eval(&mut self, ctrl: &ControlHistory, t: f64, y: &[f64], out: &mut [f64]) {
        self.fevals += 1;
        if self.shift == 0.0 {
            ctrl.eval_in_segment(self.seg, t, &mut self.u);
        } else {
            // the nominal's control at the matched nominal time
            ctrl.eval(t + self.shift, &mut self.u);
        }
        if self.nu != [0.0; Q] {
            let mut du = [0.0; M];
            self.g
                .correction(t + self.shift, &mut self.hint, &self.nu, &mut du);
            for j in 0..M {
                let lo = self.g.u_lo[j].min(self.u[j]);
                let hi = self.g.u_hi[j].max(self.u[j]);
                self.u[j] = (self.u[j] + du[j]).clamp(lo, hi);
            }
        }
        self.r.dynamics(t, y, &self.u, 0, out);
    }
}

/// Fly the nominal `controls` with the feedback `gains` on leg `p` under the dispersions of
/// `sample` (RK4 with the nominal's steps; see the module docs).
pub fn fly_closed_loop(
    p: &LegProblem,
    controls: &ControlHistory,
    method: Method,
    gains: &Gains,
    sample: &Sample,
    w: &mut ClosedLoopWork,
) -> Result<Outcome, String> {
    let max_step = match method {
        Method::Rk4 { max_step } | Method::Rk4Discrete { max_step } => max_step,
        _ => return Err("the closed loop needs an RK4 nominal".into()),
    };
    let r = Replay::new(p, sample);
    p.with_ctx(|c| *c = hsv_dynamics::EvalContext::new());
    let mut ctrl = controls.clone();
    w.ys.clear();
    w.us.clear();
    w.ts.clear();
    r.initial_state(&[], &mut w.y);
    if w.y.iter().any(|v| !v.is_finite()) {
        return Err("non-finite initial state".into());
    }
    let mut om_prev = r.cutoff(0.0, &w.y);
    if om_prev.is_nan() || om_prev >= 0.0 {
        return Err(format!("cutoff condition {om_prev} >= 0 at the start"));
    }
    w.ys.extend_from_slice(&w.y);
    w.ts.push(0.0);
    let mut rhs = Rhs {
        r: &r,
        g: gains,
        seg: 0,
        shift: 0.0,
        hint: 0,
        nu: [0.0; Q],
        u: [0.0; M],
        fevals: 0,
    };
    let r_ref = p.model.options.planet.r_ref_ft;
    let mut t = 0.0;
    let mut seg = 0usize;
    let mut have_k1 = false;
    let t_max = r.max_time();
    let mut steps = 0usize;
    let mut finished = false;
    let mut tau = f64::NAN;
    let mut frozen = false;
    let mut phase_hint = 0usize;
    loop {
        if seg + 2 > ctrl.n_nodes() {
            ctrl.resize_nodes(seg + 2);
        }
        rhs.seg = seg;
        let ctrl = &ctrl;
        let b = ctrl.node_time(seg + 1);
        let nsub = if max_step.is_finite() && max_step > 0.0 {
            ((b - t) / max_step).ceil().max(1.0) as usize
        } else {
            1
        };
        let t_start = t;
        for s in 0..nsub {
            let a = t;
            let bb = if s + 1 == nsub {
                b
            } else {
                t_start + (s + 1) as f64 * (b - t_start) / nsub as f64
            };
            let mut h = bb - a;
            if h <= 0.0 {
                continue;
            }
            // guidance update (until the freeze; then the plan is held)
            let mut changed = false;
            if !frozen {
                // air data: the sensed density ratio k = 1 + dk and its altitude slope give
                // the density altitude h~ (model density at h~ = true density at h), the
                // state the on-board model sees: at x~ (radius shifted to h~) the model's Q,
                // the Q hold's command and the aerodynamic forces are the true ones, so a
                // density error is no model error there (no first-order terms to cancel)
                let (dk, dk_dh) = r.density.eval(w.y[0] - r_ref);
                let mut xt = [0.0; N];
                xt.copy_from_slice(&w.y);
                let mut dh_rate = 0.0;
                if dk != 0.0 || dk_dh != 0.0 {
                    let atm = &p.model.options.atmosphere;
                    let h = w.y[0] - r_ref;
                    let a0 = atm.eval(h);
                    let target = (1.0 + dk) * a0.density_slug_ft3;
                    let mut ht = h;
                    for _ in 0..4 {
                        let a = atm.eval(ht);
                        ht -= (a.density_slug_ft3 - target) / a.drho_dh;
                    }
                    xt[0] = w.y[0] + (ht - h);
                    // d h~ / d h: the density altitude's own rate beyond h' (the field's slope)
                    let at = atm.eval(ht);
                    let dht_dh =
                        (dk_dh * a0.density_slug_ft3 + (1.0 + dk) * a0.drho_dh) / at.drho_dh;
                    dh_rate = dht_dh - 1.0;
                }
                // sensed model error at (t_k, x_k, u_prev): the true rates at x minus the
                // model's at x~, both evaluations from the replay's trim warm start, which
                // is then restored
                let mut dist = [0.0; N];
                let ctrl_r: &ControlHistory = ctrl;
                let d0 = r.with_ctx(|c| c.delta_e_prev_rad);
                let mut ft = [0.0; N];
                rhs.eval(ctrl_r, a, &w.y, &mut ft);
                let uc = rhs.u;
                r.with_ctx(|c| c.delta_e_prev_rad = d0);
                p.with_ctx(|c| c.delta_e_prev_rad = d0);
                let mut fm = [0.0; N];
                p.dynamics(a, &xt, &uc, 0, &mut fm);
                rhs.fevals += 1;
                for i in 0..N {
                    dist[i] = ft[i] - fm[i];
                }
                if dh_rate != 0.0 {
                    dist[0] += ft[0] * dh_rate;
                }
                // the nominal phase with the sample's cutoff function (speed): gains by
                // time-to-go, not by clock time
                let (pb, th) = gains.phase(r.cutoff(a, &w.y), phase_hint);
                phase_hint = pb;
                let tn = gains.phase_time(pb, th);
                if gains.tau - tn < gains.freeze_time_to_go_s {
                    frozen = true;
                } else {
                    let mut xn = [0.0; N];
                    gains.nominal_state(pb, th, &mut xn);
                    transplant(&mut xt, &xn);
                    let mut dx = [0.0; N];
                    for i in 0..N {
                        dx[i] = xt[i] - xn[i];
                    }
                    match gains.multiplier(pb, th, &dx, &dist) {
                        Some(nu) => {
                            changed = nu != rhs.nu;
                            rhs.nu = nu;
                            rhs.shift = if nu == [0.0; Q] { 0.0 } else { tn - a };
                        }
                        None => frozen = true,
                    }
                }
            }
            if !have_k1 || changed {
                rhs.eval(ctrl, a, &w.y, &mut w.k1);
                have_k1 = true;
            }
            if steps == 0 {
                w.us.extend_from_slice(&rhs.u);
            }
            let mut f = |tt: f64, yy: &[f64], out: &mut [f64]| rhs.eval(ctrl, tt, yy, out);
            rk4_step(&mut f, a, h, &w.y, &w.k1, &mut w.y1, &mut w.rk);
            if w.y1.iter().any(|v| !v.is_finite()) {
                return Err(format!("non-finite state at t = {bb} s"));
            }
            let mut tend = bb;
            let om = r.cutoff(bb, &w.y1);
            if om >= 0.0 {
                let (y, k1, rk2, tmp) = (&w.y, &w.k1, &mut w.rk2, &mut w.tmp);
                let hs = illinois(
                    |hh| {
                        rk4_step(&mut f, a, hh, y, k1, tmp, rk2);
                        r.cutoff(a + hh, tmp)
                    },
                    0.0,
                    om_prev,
                    h,
                    om,
                    1e-15 * (1.0 + a.abs()),
                );
                h = hs;
                tend = a + h;
                rk4_step(&mut f, a, h, &w.y, &w.k1, &mut w.y1, &mut w.rk);
                finished = true;
            }
            f(tend, &w.y1, &mut w.fbuf);
            w.us.extend_from_slice(&rhs.u);
            steps += 1;
            w.ys.extend_from_slice(&w.y1);
            w.ts.push(tend);
            if finished {
                tau = tend;
                break;
            }
            std::mem::swap(&mut w.y, &mut w.y1);
            std::mem::swap(&mut w.k1, &mut w.fbuf);
            t = bb;
            om_prev = om;
        }
        if finished {
            break;
        }
        t = b;
        seg += 1;
        if t > t_max {
            return Err(format!("no cutoff before the time limit {t_max} s"));
        }
        if steps > MAX_STEPS {
            return Err(format!("more than {MAX_STEPS} steps"));
        }
    }
    // the last step's start time, as the sweep sets tau = t0 + h
    w.tau = tau;
    w.fevals = rhs.fevals;
    let nb = w.ts.len();
    let xf = w.ys[(nb - 1) * N..nb * N].to_vec();
    let qdot_end = r.qdot_true(&xf);
    Ok(replay::outcome(
        p,
        &*w,
        r.x0[6],
        |x| r.q_true_value(x),
        qdot_end,
    ))
}

#[cfg(test)]
mod tests {
    use super::{N, transplant};

    fn speed_gamma_heading(x: &[f64; N]) -> [f64; 3] {
        let v = (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt();
        [v, (-x[5] / v).asin(), x[4].atan2(x[3])]
    }

    /// Same position: unchanged bit for bit. Moved along the meridian: the speed and the
    /// flight-path angle are kept, and a due-north flight stays due north (a great circle
    /// through the pole turns it due south beyond it, as the north-east-down frame does).
    #[test]
    fn transplant_keeps_the_local_flight_state() {
        let x = [2.1e7, 1.0, 0.5, 9000.0, -800.0, -150.0, 6000.0, 0.05, 0.8];
        let mut y = x;
        transplant(&mut y, &x);
        assert_eq!(y.map(f64::to_bits), x.map(f64::to_bits));
        // along the meridian of a northward flight: still northward, same speed and gamma
        let mut north = x;
        north[4] = 0.0;
        let mut xn = north;
        xn[2] = 0.9;
        let mut y = north;
        transplant(&mut y, &xn);
        let (a, b) = (speed_gamma_heading(&north), speed_gamma_heading(&y));
        for i in 0..3 {
            assert!(
                (a[i] - b[i]).abs() < 1e-12 * (1.0 + a[i].abs()),
                "{a:?} {b:?}"
            );
        }
        assert_eq!((y[1], y[2], y[0], y[6]), (xn[1], xn[2], x[0], x[6]));
        // beyond the pole on the same great circle the heading flips to south
        let mut xp = north;
        xp[1] = 1.0 + std::f64::consts::PI;
        xp[2] = 1.4;
        let mut y = north;
        transplant(&mut y, &xp);
        let c = speed_gamma_heading(&y);
        assert!(
            (c[0] - a[0]).abs() < 1e-9 && (c[1] - a[1]).abs() < 1e-12,
            "{c:?}"
        );
        assert!((c[2].abs() - std::f64::consts::PI).abs() < 1e-9, "{c:?}");
        // any rotation keeps the speed and the flight-path angle
        let mut xq = x;
        xq[1] = 1.3;
        xq[2] = 0.2;
        let mut y = x;
        transplant(&mut y, &xq);
        let (a, c) = (speed_gamma_heading(&x), speed_gamma_heading(&y));
        assert!(
            (c[0] - a[0]).abs() < 1e-9 && (c[1] - a[1]).abs() < 1e-12,
            "{a:?} {c:?}"
        );
    }
}
