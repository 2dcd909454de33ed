//! Open-loop replay: one sample flies the nominal leg's control history (the solver's control
//! nodes, through the leg's own control law: the command lag and, when the leg has one, the
//! dynamic-pressure hold loop, which then senses the sample's true Q) under its dispersions, in
//! one forward integration ([`hsv_tpbvp::Sweep::forward`], the nominal's integrator and steps).
//!
//! The dispersions enter the dynamics, not a post-processing: the 7-state model is evaluated
//! over [`hsv_dynamics::dispersion::Dispersed`] (aerodynamic and propulsion errors as functions
//! of Mach, and the density ratio `k(h)` set from the state's altitude before every
//! evaluation), and the initial state and mass are perturbed. The reported Q is the true
//! dynamic pressure `k(h) rho V^2 / 2` and dQ/dt its time derivative
//! `k dQ_model/dt + (dk/dh) h' Q_model` (Eq V.116 with the ratio).
//!
//! With a zero dispersion the replay is the nominal forward integration bit for bit (tested).

use std::cell::RefCell;

use hsv_dynamics::EvalContext;
use hsv_dynamics::derived::{qdot7, qdot7_of_air, qdot7_of_eval};
use hsv_dynamics::dispersion::{Dispersed, Perturbation, density_ratio_partial};
use hsv_dynamics::model7::{AirData, Control7, Model7, State7};
use hsv_dynamics::units::G0_FT_S2;
use hsv_dynamics::vehicle::Vehicle;
use hsv_tpbvp::{ControlHistory, Method, Problem, Scales, Sweep};
use serde::Serialize;

use super::dispersion::Sample;
use crate::legs::LegProblem;
use crate::legs::problem::{AlphaFloor, N};

/// Step limit of one forward integration.
pub const MAX_STEPS: usize = 10_000_000;

/// Half-width of the Q band whose exits are timed \[psf\].
pub const Q_BAND_PSF: f64 = 5.0;

/// The figures of one flown trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Outcome {
    /// Cutoff time (leg duration) \[s\].
    pub final_time_s: f64,
    /// Terminal constraint Q - Q_D at the cutoff \[psf\].
    pub q_miss_psf: f64,
    /// Terminal constraint dQ/dt at the cutoff [psf/s].
    pub qdot_miss_psf_s: f64,
    /// Terminal miss in units of the leg's tolerances:
    /// `sqrt((q_miss / tol_q)^2 + (qdot_miss / tol_qdot)^2)` [-].
    pub miss_tol: f64,
    /// Largest Q on the step boundaries \[psf\].
    pub q_max_psf: f64,
    /// Smallest Q on the step boundaries \[psf\].
    pub q_min_psf: f64,
    /// Time with |Q - Q_D| > 5 psf (trapezoidal over the steps) \[s\].
    pub time_outside_5psf_s: f64,
    /// Propellant used (initial minus final mass, times g0) \[lb\].
    pub propellant_lb: f64,
    /// Lowest altitude on the step boundaries \[ft\] (below zero: the flight went through
    /// the ground, which the model does not stop; such a sample's other figures are not
    /// physical).
    pub altitude_min_ft: f64,
    /// Altitude at the cutoff \[ft\].
    pub altitude_final_ft: f64,
}

/// A copy of a leg problem's parameters (all but its evaluation context), shareable between
/// threads, from which each worker builds its own [`LegProblem`].
#[derive(Debug, Clone)]
pub struct LegTemplate {
    model: Model7<Vehicle>,
    leg: u32,
    x0: [f64; 9],
    v_target_ft_s: f64,
    q_d_psf: f64,
    k_q: f64,
    k_s: f64,
    lag_s: f64,
    phi_max: f64,
    max_time_s: f64,
    tol: [f64; 2],
    cost_ref_lb: f64,
    time_ref_s: f64,
    q_hold: [f64; 2],
    control_scales: [f64; 2],
    alpha_min_rad: Option<f64>,
    alpha_floor: AlphaFloor,
}

impl LegTemplate {
    /// The parameters of `p`.
    pub fn of(p: &LegProblem) -> Self {
        LegTemplate {
            model: p.model.clone(),
            leg: p.leg,
            x0: p.x0,
            v_target_ft_s: p.v_target_ft_s,
            q_d_psf: p.q_d_psf,
            k_q: p.k_q,
            k_s: p.k_s,
            lag_s: p.lag_s,
            phi_max: p.phi_max,
            max_time_s: p.max_time_s,
            tol: p.tol,
            cost_ref_lb: p.cost_ref_lb,
            time_ref_s: p.time_ref_s,
            q_hold: p.q_hold,
            control_scales: p.control_scales,
            alpha_min_rad: p.alpha_min_rad,
            alpha_floor: p.alpha_floor,
        }
    }

    /// A leg problem with these parameters and a fresh evaluation context.
    pub fn build(&self) -> LegProblem {
        let mut p = LegProblem::new(
            self.model.clone(),
            self.leg,
            self.x0,
            self.v_target_ft_s,
            self.q_d_psf,
            self.k_q,
            self.k_s,
            self.lag_s,
            self.phi_max,
            self.max_time_s,
            self.tol,
        );
        p.cost_ref_lb = self.cost_ref_lb;
        p.time_ref_s = self.time_ref_s;
        p.q_hold = self.q_hold;
        p.control_scales = self.control_scales;
        p.alpha_min_rad = self.alpha_min_rad;
        p.alpha_floor = self.alpha_floor;
        p
    }
}

/// A leg problem as flown by a study: the same dynamics, initial state, cutoff and time limit,
/// without the running cost and the inequality penalties (a flight reports states and times
/// only; the quadrature of the solver's cost would be the forward integration's unread last
/// component). [`fly_nominal`] and [`fly_sample`] fly through it, so both skip the same work
/// and the zero-dispersion replay stays the nominal bit for bit.
struct Flight<'a, P>(&'a P);

impl<P: Problem> Problem for Flight<'_, P> {
    fn n_states(&self) -> usize {
        self.0.n_states()
    }
    fn n_controls(&self) -> usize {
        self.0.n_controls()
    }
    fn n_constraints(&self) -> usize {
        self.0.n_constraints()
    }
    fn n_switches(&self) -> usize {
        self.0.n_switches()
    }
    fn n_params(&self) -> usize {
        self.0.n_params()
    }
    fn n_inequalities(&self) -> usize {
        self.0.n_inequalities()
    }
    fn initial_state(&self, p: &[f64], x0: &mut [f64]) {
        self.0.initial_state(p, x0)
    }
    #[inline]
    fn dynamics(&self, t: f64, x: &[f64], u: &[f64], phase: usize, f: &mut [f64]) {
        self.0.dynamics(t, x, u, phase, f)
    }
    fn dynamics_jacobians(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        phase: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        self.0.dynamics_jacobians(t, x, u, phase, fx, fu)
    }
    /// No running cost (not reported).
    #[inline]
    fn running_cost(&self, _t: f64, _x: &[f64], _u: &[f64], _phase: usize) -> f64 {
        0.0
    }
    /// No inequality penalties (not reported): all zero.
    #[inline]
    fn inequalities(&self, _t: f64, _x: &[f64], _u: &[f64], _phase: usize, _c: &mut [f64]) {}
    fn cutoff(&self, t: f64, x: &[f64]) -> f64 {
        self.0.cutoff(t, x)
    }
    fn cutoff_gradient(&self, t: f64, x: &[f64], omega_x: &mut [f64]) -> f64 {
        self.0.cutoff_gradient(t, x, omega_x)
    }
    fn switch_condition(&self, t: f64, x: &[f64], phase: usize) -> Option<f64> {
        self.0.switch_condition(t, x, phase)
    }
    fn control_period(&self, i: usize) -> Option<f64> {
        self.0.control_period(i)
    }
    fn max_time(&self) -> f64 {
        self.0.max_time()
    }
}

/// Fly `controls` on the undispersed leg `p` (the nominal), from a fresh evaluation context.
pub fn fly_nominal(
    p: &LegProblem,
    controls: &ControlHistory,
    method: Method,
    sweep: &mut Sweep,
) -> Result<Outcome, String> {
    p.with_ctx(|c| *c = EvalContext::new());
    let mut ctrl = controls.clone();
    let gains = vec![1.0; p.n_inequalities()];
    sweep
        .forward(&Flight(p), &mut ctrl, &[], &[], &gains, method, MAX_STEPS)
        .map_err(|e| e.to_string())?;
    let nb = sweep.n_boundaries();
    let xf = sweep.state(nb - 1).to_vec();
    let qdot_end = p.qdot_and_grad(&xf).0;
    Ok(outcome(p, sweep, p.x0[6], |x| p.q_and_grad(x).0, qdot_end))
}

/// The initial state of `sample`: altitude, speed (along the velocity), flight-path angle and
/// mass errors applied to the nominal `x0` (unchanged bits when they are zero).
pub fn perturbed_x0(x0: &[f64; 9], s: &Sample) -> [f64; 9] {
    let mut x = *x0;
    x[0] += s.altitude_ft;
    if s.speed_ft_s != 0.0 || s.flight_path_rad != 0.0 {
        let vh = x[3].hypot(x[4]);
        let v = vh.hypot(x[5]);
        let gamma = (-x[5]).atan2(vh) + s.flight_path_rad;
        let v2 = v + s.speed_ft_s;
        let vh2 = v2 * gamma.cos();
        x[3] *= vh2 / vh;
        x[4] *= vh2 / vh;
        x[5] = -v2 * gamma.sin();
    }
    x[6] += s.mass_lb / G0_FT_S2;
    x
}

/// Fly the nominal `controls` on leg `p` under the dispersions of `sample`.
pub fn fly_sample(
    p: &LegProblem,
    controls: &ControlHistory,
    method: Method,
    sample: Sample,
    sweep: &mut Sweep,
) -> Result<Outcome, String> {
    let r = Replay::new(p, &sample);
    let mut ctrl = controls.clone();
    let gains = vec![1.0; r.n_inequalities()];
    sweep
        .forward(&Flight(&r), &mut ctrl, &[], &[], &gains, method, MAX_STEPS)
        .map_err(|e| e.to_string())?;
    let nb = sweep.n_boundaries();
    let xf = sweep.state(nb - 1).to_vec();
    let qdot_end = r.qdot_true(&xf);
    Ok(outcome(p, sweep, r.x0[6], |x| r.q_true_value(x), qdot_end))
}

/// A flown trajectory: states and times at the step boundaries, and the cutoff time.
pub(crate) trait Track {
    /// Number of step boundaries.
    fn n_boundaries(&self) -> usize;
    /// State at boundary `b`.
    fn state(&self, b: usize) -> &[f64];
    /// Time of boundary `b` \[s\].
    fn time(&self, b: usize) -> f64;
    /// Cutoff time \[s\].
    fn tau(&self) -> f64;
}

impl Track for Sweep {
    fn n_boundaries(&self) -> usize {
        Sweep::n_boundaries(self)
    }
    fn state(&self, b: usize) -> &[f64] {
        Sweep::state(self, b)
    }
    fn time(&self, b: usize) -> f64 {
        Sweep::time(self, b)
    }
    fn tau(&self) -> f64 {
        self.tau
    }
}

pub(crate) fn outcome(
    p: &LegProblem,
    sweep: &impl Track,
    m0_slug: f64,
    mut q_of: impl FnMut(&[f64]) -> f64,
    qdot_end: f64,
) -> Outcome {
    let nb = sweep.n_boundaries();
    let (mut qmax, mut qmin, mut outside) = (f64::NEG_INFINITY, f64::INFINITY, 0.0);
    let r_ref = p.model.options.planet.r_ref_ft;
    let mut h_min = f64::INFINITY;
    let mut prev: Option<(f64, f64)> = None;
    let mut q_end = f64::NAN;
    for b in 0..nb {
        let q = q_of(sweep.state(b));
        h_min = h_min.min(sweep.state(b)[0] - r_ref);
        qmax = qmax.max(q);
        qmin = qmin.min(q);
        let out = if (q - p.q_d_psf).abs() > Q_BAND_PSF {
            1.0
        } else {
            0.0
        };
        let t = sweep.time(b);
        if let Some((t0, o0)) = prev {
            outside += 0.5 * (o0 + out) * (t - t0);
        }
        prev = Some((t, out));
        q_end = q;
    }
    let xf = sweep.state(nb - 1);
    let q_miss = q_end - p.q_d_psf;
    Outcome {
        final_time_s: sweep.tau(),
        q_miss_psf: q_miss,
        qdot_miss_psf_s: qdot_end,
        miss_tol: (q_miss / p.tol[0]).hypot(qdot_end / p.tol[1]),
        q_max_psf: qmax,
        q_min_psf: qmin,
        time_outside_5psf_s: outside,
        propellant_lb: (m0_slug - xf[6]) * G0_FT_S2,
        altitude_min_ft: h_min,
        altitude_final_ft: xf[0] - r_ref,
    }
}

/// The leg problem of one dispersed sample: the nominal leg's control law, costs and cutoff
/// over the dispersed model (see the module docs).
pub(crate) struct Replay<'a> {
    pub(crate) leg: &'a LegProblem,
    pub(crate) model: Model7<Dispersed<&'a Vehicle>>,
    pub(crate) density: Perturbation,
    ctx: RefCell<EvalContext>,
    pub(crate) x0: [f64; 9],
}

impl<'a> Replay<'a> {
    /// The replay problem of `sample` on leg `p` (fresh evaluation context).
    pub(crate) fn new(p: &'a LegProblem, sample: &Sample) -> Self {
        Replay {
            leg: p,
            model: Model7::new(
                Dispersed::new(&p.model.vehicle, sample.vehicle.clone()),
                p.model.options,
            ),
            density: sample.density.clone(),
            ctx: RefCell::new(EvalContext::new()),
            x0: perturbed_x0(&p.x0, sample),
        }
    }

    /// Run `f` with the replay's evaluation context (trim warm start).
    pub(crate) fn with_ctx<R>(&self, f: impl FnOnce(&mut EvalContext) -> R) -> R {
        f(&mut self.ctx.borrow_mut())
    }

    /// Set the density ratio at the altitude of `x`; returns `(k, dk/dh [1/ft])`.
    #[inline]
    fn set_density(&self, x: &[f64]) -> (f64, f64) {
        let (p, dp) = self.density.eval(x[0] - self.model.options.planet.r_ref_ft);
        let k = 1.0 + p;
        self.model.vehicle.set_density_ratio(k);
        (k, dp)
    }

    fn split(x: &[f64]) -> (State7, Control7) {
        (
            State7::from_column_slice(&x[..7]),
            Control7::new(x[8], 0.0, x[7]),
        )
    }

    /// Gradients over the augmented state of the true Q `k(h) Q` and of the true dQ/dt
    /// `k qd + k' h' Q` (`qd` the model's dQ/dt over the dispersed vehicle, itself a function
    /// of `k` through the rates), from the evaluation `e` at `x` and `fk = df/dk`:
    /// `grad(kQ) = k grad Q + Q k' e_r`;
    /// `grad(qdt) = k grad qd + (qd + k dqd/dk) k' e_r + k'' h' Q e_r + k' Q grad h' + k' h' grad Q`
    /// with `dqd/dk = rho v . (dv'/dk)` and `k''` by a central difference of `k'` (1 ft).
    fn true_q_grads(
        &self,
        x: &[f64],
        k: f64,
        dk: f64,
        e: &hsv_dynamics::model7::Eval7,
        fk: &State7,
    ) -> ([f64; N], [f64; N]) {
        let (q, qx) = self.leg.q_and_grad(x);
        let x7 = State7::from_column_slice(&x[..7]);
        let (qd, g10) = qdot7_of_eval(&self.model, &x7, e);
        let mut gqd = [0.0; N];
        gqd[..7].copy_from_slice(&g10[..7]);
        gqd[7] = g10[9];
        gqd[8] = g10[7];
        let mut gq = [0.0; N];
        let mut gt = [0.0; N];
        for j in 0..N {
            gq[j] = k * qx[j];
            gt[j] = k * gqd[j];
        }
        if dk != 0.0 {
            let o = &self.model.options;
            let h = x[0] - o.planet.r_ref_ft;
            let rho = o.atmosphere.eval(h).density_slug_ft3;
            let dqd_dk = rho * (x[3] * fk[3] + x[4] * fk[4] + x[5] * fk[5]);
            let d2k = (self.density.eval(h + 1.0).1 - self.density.eval(h - 1.0).1) / 2.0;
            let hdot = e.f[0];
            gq[0] += q * dk;
            gt[0] += (qd + k * dqd_dk) * dk + d2k * hdot * q;
            for j in 0..N {
                let dh_dot = if j < 7 { e.fx[(0, j)] } else { 0.0 };
                gt[j] += dk * q * dh_dot + dk * hdot * qx[j];
            }
        }
        (gq, gt)
    }

    /// The leg's derived channels ([`crate::legs::channels::DERIVED`]) as flown: the figure
    /// quantities over the dispersed model at the sample's density ratio, the alpha command of
    /// the Q hold sensing the true Q and dQ/dt, and the heat flux at the true density
    /// (`sqrt(k)` times the model's: Sutton-Graves); the propellant from the sample's initial
    /// mass.
    pub(crate) fn derived_channels(&self, t: f64, x: &[f64], u: &[f64]) -> [f64; 23] {
        let (k, _) = self.set_density(x);
        let (x7, u7) = Self::split(x);
        let d = hsv_dynamics::derived::derived7(&self.model, &x7, &u7, &mut self.ctx.borrow_mut());
        let mut f = [0.0; N];
        self.dynamics(t, x, u, 0, &mut f);
        let alpha_command = f[7] * self.leg.lag_s + x[7];
        let heat = k.sqrt() * self.leg.heat_flux_and_grad(x).0;
        let mut v = crate::legs::channels::derived_values(self.leg, &d, x, alpha_command, heat);
        // the propellant from the sample's own initial mass (the leg's is the nominal's)
        v[crate::legs::channels::PROPELLANT_LB] = (self.x0[6] - x[6]) * G0_FT_S2;
        v
    }

    /// [`Replay::q_true`] without side effects or memory: the density ratio's value alone (not
    /// set in the model) and the atmosphere without its per-thread memory (the figures of the
    /// flown boundaries, each at a new altitude); the same bits.
    pub(crate) fn q_true_value(&self, x: &[f64]) -> f64 {
        let o = &self.model.options;
        let h = x[0] - o.planet.r_ref_ft;
        let k = 1.0 + self.density.value(h);
        let rho = o.atmosphere.eval_uncached(h).density_slug_ft3;
        let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
        k * (0.5 * rho * vv)
    }

    /// The true (dispersed) density and its altitude slope at `x`, `(k rho, k' rho + k rho')`
    /// from the model atmosphere's `(rho, rho')` and the density ratio `k(h)`: the air of the
    /// replay's running cost and path constraints (a re-optimized sample must hold the TRUE Q
    /// near Q_D, and on leg 1 keep it below Q_D). Zero dispersion: `k = 1`, `k' = 0`, the
    /// model's values bit for bit.
    fn true_density(&self, x: &[f64]) -> (f64, f64) {
        let (p, dp) = self.density.eval(x[0] - self.model.options.planet.r_ref_ft);
        let k = 1.0 + p;
        let (rho, drho) = self.leg.density(x);
        (k * rho, k * drho + dp * rho)
    }

    /// True Q \[psf\].
    pub(crate) fn q_true(&self, x: &[f64]) -> f64 {
        let (k, _) = self.set_density(x);
        k * self.leg.q_and_grad(x).0
    }

    /// The Q-hold loop's alpha command term `k_p (Q_true - Q_D) + k_d dQ_true/dt` [rad] at `x7`
    /// with the model rates `f7` and air data `air` there (0 without the loop): the leg's loop sensing the true
    /// dynamic pressure.
    #[inline]
    fn q_hold_true(&self, k: f64, dk: f64, x7: &State7, f7: &State7, air: &AirData) -> f64 {
        let l = self.leg;
        if !l.q_hold_on() {
            return 0.0;
        }
        let q = air.q_psf;
        let qt = k * q;
        let qdt = k * qdot7_of_air(x7, f7, air.density_slug_ft3, air.drho_dh) + dk * f7[0] * q;
        l.q_hold[0] * (qt - l.q_d_psf) + l.q_hold[1] * qdt
    }

    /// True dQ/dt [psf/s] (a function of the augmented state).
    pub(crate) fn qdot_true(&self, x: &[f64]) -> f64 {
        let (k, dk) = self.set_density(x);
        let (x7, u7) = Self::split(x);
        let (qd, _) = qdot7(&self.model, &x7, &u7, &mut self.ctx.borrow_mut());
        // h' = r' = -v_down
        k * qd + dk * (-x[5]) * self.leg.q_and_grad(x).0
    }
}

impl Problem for Replay<'_> {
    fn n_states(&self) -> usize {
        self.leg.n_states()
    }
    fn n_controls(&self) -> usize {
        self.leg.n_controls()
    }
    fn n_constraints(&self) -> usize {
        self.leg.n_constraints()
    }
    fn n_inequalities(&self) -> usize {
        self.leg.n_inequalities()
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(&self.x0);
    }
    /// As [`LegProblem`]'s dynamics (same operations, so bit-identical with a zero
    /// dispersion), over the dispersed model, the Q-hold loop sensing the true Q and dQ/dt.
    fn dynamics(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize, f: &mut [f64]) {
        let (k, dk) = self.set_density(x);
        let (x7, u7) = Self::split(x);
        let (f7, air) = self.model.f_and_air(&x7, &u7, &mut self.ctx.borrow_mut());
        f[..7].copy_from_slice(f7.as_slice());
        let l = self.leg;
        let hold = self.q_hold_true(k, dk, &x7, &f7, &air);
        // the leg's own alpha control law (lag, and the command floor when configured)
        f[7] = l.alpha_lag_rate(u[1] + hold, x[7]).0;
        f[8] = (u[0] - x[8]) / l.lag_s;
    }
    /// The leg's analytic Jacobians over the dispersed model at the ratio in force, plus the
    /// density ratio's altitude slope (`(df/dk) dk/dh` in the radius column,
    /// [`hsv_dynamics::dispersion::density_ratio_partial`]) and the Q-hold loop's gradient on
    /// the true Q and dQ/dt (see [`Replay::true_q_grads`]).
    fn dynamics_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        let (n, m) = (N, 2);
        let (k, dk) = self.set_density(x);
        let (x7, u7) = Self::split(x);
        let mut ctx = self.ctx.borrow_mut();
        let e = self.model.eval(&x7, &u7, &mut ctx);
        let fk = if dk != 0.0 {
            density_ratio_partial(&self.model, &x7, &u7, &mut ctx)
        } else {
            State7::zeros()
        };
        drop(ctx);
        for r in 0..7 {
            for c in 0..7 {
                fx[r * n + c] = e.fx[(r, c)];
            }
            fx[r * n] += fk[r] * dk;
            fx[r * n + 7] = e.fu[(r, 2)];
            fx[r * n + 8] = e.fu[(r, 0)];
        }
        let l = self.leg;
        // the command floor's slope (exactly 1 in the penalty form and where the floor is
        // inactive, so the products are the unfloored ones; 0 where it clamps)
        let d = if l.alpha_floor == AlphaFloor::Penalty {
            1.0
        } else {
            l.floored_command(u[1] + self.q_hold_true(k, dk, &x7, &e.f, &l.air_at(x)))
                .1
        };
        fx[7 * n + 7] = -1.0 / l.lag_s;
        if l.q_hold_on() {
            let g = self.true_q_grads(x, k, dk, &e, &fk);
            for j in 0..n {
                fx[7 * n + j] += d * (l.q_hold[0] * g.0[j] + l.q_hold[1] * g.1[j]) / l.lag_s;
            }
        }
        fx[8 * n + 8] = -1.0 / l.lag_s;
        fu[7 * m + 1] = d / l.lag_s;
        fu[8 * m] = 1.0 / l.lag_s;
    }
    fn running_cost_gradients(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        lx: &mut [f64],
        lu: &mut [f64],
    ) {
        self.leg
            .running_cost_gradients_in(x, u, self.true_density(x), lx, lu)
    }
    fn hamiltonian_uu(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        phase: usize,
        lambda: &[f64],
        huu: &mut [f64],
    ) -> bool {
        self.leg.hamiltonian_uu(t, x, u, phase, lambda, huu)
    }
    fn inequality_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        _u: &[f64],
        _phase: usize,
        cx: &mut [f64],
        _cu: &mut [f64],
    ) {
        self.leg
            .inequality_jacobians_in(x, self.true_density(x), cx)
    }
    fn terminal_cost_gradient(&self, t: f64, x: &[f64], phi_x: &mut [f64]) -> f64 {
        self.leg.terminal_cost_gradient(t, x, phi_x)
    }
    fn constraints_jacobian(&self, _t: f64, x: &[f64], psi_x: &mut [f64], _psi_t: &mut [f64]) {
        let (k, dk) = self.set_density(x);
        let (x7, u7) = Self::split(x);
        let mut ctx = self.ctx.borrow_mut();
        let e = self.model.eval(&x7, &u7, &mut ctx);
        let fk = if dk != 0.0 {
            density_ratio_partial(&self.model, &x7, &u7, &mut ctx)
        } else {
            State7::zeros()
        };
        drop(ctx);
        let (gq, gqd) = self.true_q_grads(x, k, dk, &e, &fk);
        psi_x[..N].copy_from_slice(&gq);
        psi_x[N..2 * N].copy_from_slice(&gqd);
    }
    /// The leg's running cost in the true air (its Q-tracking term on the true Q).
    fn running_cost(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize) -> f64 {
        self.leg.running_cost_in(x, u, self.true_density(x))
    }
    /// The leg's path inequalities in the true air (leg 1's Q <= Q_D and the heat-flux
    /// limit on the true Q and density).
    fn inequalities(&self, _t: f64, x: &[f64], _u: &[f64], _phase: usize, c: &mut [f64]) {
        self.leg.inequalities_in(x, self.true_density(x), c)
    }
    fn terminal_cost(&self, t: f64, x: &[f64]) -> f64 {
        self.leg.terminal_cost(t, x)
    }
    fn cutoff(&self, t: f64, x: &[f64]) -> f64 {
        self.leg.cutoff(t, x)
    }
    fn cutoff_gradient(&self, t: f64, x: &[f64], omega_x: &mut [f64]) -> f64 {
        self.leg.cutoff_gradient(t, x, omega_x)
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        psi[0] = self.q_true(x) - self.leg.q_d_psf;
        psi[1] = self.qdot_true(x);
    }
    fn max_time(&self) -> f64 {
        self.leg.max_time()
    }
    fn scales(&self) -> Scales {
        self.leg.scales()
    }
    fn constraint_names(&self) -> Vec<String> {
        self.leg.constraint_names()
    }
}

/// The figures that the study's fast paths compute instead of the general ones, both ways, at
/// the augmented state `x` of leg `p` under `sample` (tests; each pair must
/// hold the same bits):
/// `[Replay::q_true, Replay::q_true_value]` (the flown boundaries' Q),
/// `[LegProblem::q_hold, LegProblem::q_hold_of_air]` with the model's own air data, and the
/// air data of [`Model7::f_and_air`] against [`LegProblem::air_at`] (density, its slope, Q,
/// Mach).
pub fn fast_path_pairs(p: &LegProblem, sample: &Sample, x: &[f64]) -> [[f64; 2]; 6] {
    let r = Replay::new(p, sample);
    let q = [r.q_true(x), r.q_true_value(x)];
    let (x7, u7) = Replay::split(x);
    let (f7, air) = p.with_ctx(|c| p.model.f_and_air(&x7, &u7, c));
    let hold = [p.q_hold(x, &f7), p.q_hold_of_air(x, &f7, &air)];
    let a = p.air_at(x);
    [
        q,
        hold,
        [air.density_slug_ft3, a.density_slug_ft3],
        [air.drho_dh, a.drho_dh],
        [air.q_psf, a.q_psf],
        [air.mach, a.mach],
    ]
}

/// Central-difference steps of the replay checks over `(x, u)`: r \[ft\], longitude and
/// latitude \[rad\], velocity \[ft/s\], mass \[slug\], alpha \[rad\], throttle control, then
/// the two commands.
const FD_STEPS: [f64; N + 2] = [
    1.0, 1e-7, 1e-7, 1e-2, 1e-2, 1e-2, 1e-2, 1e-6, 1e-5, 1e-5, 1e-6,
];

/// Largest relative errors of the replay problem's analytic `(L_x, L_u)` (running cost) and
/// `c_x` (path inequalities), both in the true air, against central differences
/// ([`hsv_dynamics::fd`]) at `(x, u)`, for the sample `sample` of leg `p` (tests): `[e_L, e_c]`,
/// each entry's error relative to its row's largest entry.
pub fn replay_cost_gradient_error(
    p: &LegProblem,
    sample: &Sample,
    x: &[f64],
    u: &[f64],
) -> [f64; 2] {
    let r = Replay::new(p, sample);
    let (n, m) = (N, 2);
    let mut xu = x.to_vec();
    xu.extend_from_slice(u);
    let steps = FD_STEPS;
    let (mut lx, mut lu) = (vec![0.0; n], vec![0.0; m]);
    r.running_cost_gradients(0.0, x, u, 0, &mut lx, &mut lu);
    let mut an = lx.clone();
    an.extend_from_slice(&lu);
    let mut jl = vec![0.0; n + m];
    hsv_dynamics::fd::jacobian(
        &mut |z: &[f64], y: &mut [f64]| y[0] = r.running_cost(0.0, &z[..n], &z[n..], 0),
        &xu,
        &steps,
        1,
        &mut jl,
    );
    // relative to the row's largest entry (as the legs' own checks, tests/heat.rs)
    let row_max = |r: &[f64]| r.iter().fold(1e-12f64, |a, v| a.max(v.abs()));
    let e_l = hsv_dynamics::fd::max_rel_error(&jl, &an, row_max(&an));
    let ni = r.n_inequalities();
    let (mut cx, mut cu) = (vec![0.0; ni * n], vec![0.0; ni * m]);
    r.inequality_jacobians(0.0, x, u, 0, &mut cx, &mut cu);
    let mut jc = vec![0.0; ni * n];
    hsv_dynamics::fd::jacobian(
        &mut |z: &[f64], y: &mut [f64]| r.inequalities(0.0, z, u, 0, y),
        x,
        &steps[..n],
        ni,
        &mut jc,
    );
    let e_c = (0..ni)
        .map(|i| {
            let (a, f) = (&cx[i * n..(i + 1) * n], &jc[i * n..(i + 1) * n]);
            hsv_dynamics::fd::max_rel_error(f, a, row_max(a))
        })
        .fold(0.0, f64::max);
    [e_l, e_c]
}

/// Largest relative error of the replay problem's analytic `f_x`, `f_u` and `Psi_x` (the
/// dispersed model with the density ratio's altitude slope) against central differences
/// ([`hsv_dynamics::fd`]) at `(x, u)`, for the sample `sample` of leg `p` (tests).
pub fn replay_jacobian_error(p: &LegProblem, sample: &Sample, x: &[f64], u: &[f64]) -> [f64; 2] {
    let r = Replay::new(p, sample);
    let (n, m) = (N, 2);
    let mut fx = vec![0.0; n * n];
    let mut fu = vec![0.0; n * m];
    r.dynamics_jacobians(0.0, x, u, 0, &mut fx, &mut fu);
    let mut xu = x.to_vec();
    xu.extend_from_slice(u);
    let steps = FD_STEPS;
    let mut jac = vec![0.0; n * (n + m)];
    hsv_dynamics::fd::jacobian(
        &mut |z: &[f64], y: &mut [f64]| r.dynamics(0.0, &z[..n], &z[n..], 0, y),
        &xu,
        &steps,
        n,
        &mut jac,
    );
    let mut an = vec![0.0; n * (n + m)];
    for i in 0..n {
        an[i * (n + m)..i * (n + m) + n].copy_from_slice(&fx[i * n..(i + 1) * n]);
        an[i * (n + m) + n..(i + 1) * (n + m)].copy_from_slice(&fu[i * m..(i + 1) * m]);
    }
    let e_f = hsv_dynamics::fd::max_rel_error(&jac, &an, 1e-6);
    let mut px = vec![0.0; 2 * n];
    let mut pt = vec![0.0; 2];
    r.constraints_jacobian(0.0, x, &mut px, &mut pt);
    let mut jp = vec![0.0; 2 * n];
    hsv_dynamics::fd::jacobian(
        &mut |z: &[f64], y: &mut [f64]| r.constraints(0.0, z, y),
        x,
        &steps[..n],
        2,
        &mut jp,
    );
    let e_p = hsv_dynamics::fd::max_rel_error(&jp, &px, 1e-6);
    [e_f, e_p]
}
