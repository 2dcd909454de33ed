//! The iteration: sweep, influence integrals, correction, step control.
//!
//! Step control (so users do not hand-tune):
//! * the correction is requested with cost gain C_J = alpha (so that
//!   dJ_s = -(alpha Q + C^T B C_psi Psi), Eq V.56) and constraint-correction
//!   weights C_psi = c_psi I;
//! * the step is limited to a trust radius in scaled units
//!   (max |du_i| / u_ref_i, |dt_s| / t_ref);
//! * it is accepted or rejected on the composite merit
//!   `Phi = J + nu^T Psi + (rho/2) J_ref |Psi / Psi_ref|^2` by the ratio of
//!   measured to predicted first-order change; alpha, c_psi and the trust
//!   radius adapt from that ratio and from the measured versus predicted
//!   constraint reduction;
//! * a step whose integration fails (NaN, no cutoff) is rejected and retried
//!   smaller; after `max_rejections` in a row the solve returns
//!   [`SolveError::StepFailure`] carrying the best iterate;
//! * V (switch-time/parameter weights) optionally adapts by a diagonal secant
//!   estimate of the inverse curvature of the projected gradient (the seed's
//!   "determine current sensitivity and modify the weightings");
//! * inequality penalty gains (Eq V.9) are multiplied by `penalty.factor`
//!   each time the iteration converges with a penalty still violated by more
//!   than `penalty.tol` (the periodic adjustment the seed calls for); or,
//!   with `penalty.multipliers`, the method of multipliers: the penalty
//!   becomes the augmented Lagrangian of [`crate::penalty`], whose node
//!   multipliers are updated at (loose) convergence and whose gains rise
//!   only when an update does not halve the violation;
//! * after convergence on a mesh the control spacing is halved
//!   (`refinements` times) and the iteration continues;
//! * optionally (`quasi_newton > 0`) the cost part of the correction is
//!   replaced by an L-BFGS direction projected on the constraint tangent
//!   space ([`crate::quasi_newton`]); the constraint part stays Eq V.54's.
//!   When the step control collapses with L-BFGS pairs stored, the memory
//!   is dropped and the step gains restart from the same iterate (up to
//!   five times per solve) before a failure is reported.

use std::time::Instant;

use crate::control::ControlHistory;
use crate::correction::{Influence, Weighting, Weights, correction_with_gain, influence};
use crate::error::{InputError, IntegrationError, SolveError};
use crate::integrate::Method;
use crate::penalty::Penalties;
use crate::problem::{Problem, Scales};
use crate::quasi_newton::Lbfgs;
use crate::sweep::Sweep;

/// Penalty-gain schedule for the inequality penalties of Eq V.9.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PenaltySchedule {
    /// Initial gain K for every inequality.
    pub initial_gain: f64,
    /// Factor applied when a converged iterate still violates an inequality.
    pub factor: f64,
    /// Largest gain.
    pub max_gain: f64,
    /// Allowed violation max c_j.
    pub tol: f64,
    /// Method of multipliers (augmented Lagrangian) instead of the growing
    /// exterior penalty: each time the iteration meets `multiplier_looseness`
    /// times its tolerances with an inequality violated (or a multiplier
    /// positive where its inequality is slack) by more than `tol`, the
    /// multiplier shifts are updated at the control nodes,
    /// `s_j <- max(0, s_j + c_j)` ([`crate::penalty`]); the gains are raised
    /// by `factor` only when that update did not reduce the residual
    /// `max_j max(c_j, min(-c_j, s_j))` by half. Off: the seed's schedule
    /// (gains raised at convergence), bit for bit.
    pub multipliers: bool,
    /// Factor on both tolerances at which the multipliers are updated (>= 1).
    pub multiplier_looseness: f64,
    /// Largest number of multiplier updates per solve (then the gain schedule
    /// takes over).
    pub max_multiplier_updates: usize,
}

impl Default for PenaltySchedule {
    fn default() -> Self {
        PenaltySchedule {
            initial_gain: 1.0,
            factor: 10.0,
            max_gain: 1e8,
            tol: 1e-6,
            multipliers: false,
            multiplier_looseness: 1.0,
            max_multiplier_updates: 100,
        }
    }
}

/// Solver options.
#[derive(Debug, Clone, PartialEq)]
pub struct SolverOptions {
    /// Integrator for both sweeps.
    pub method: Method,
    /// Control weighting U.
    pub weighting: Weighting,
    /// Iteration limit (over all mesh levels).
    pub max_iterations: usize,
    /// Convergence: max |Psi_i / psi_ref_i|.
    pub tol_constraints: f64,
    /// Convergence: Q / |J_ref| (Q = I_JJ - I_psiJ^T I_psipsi^-1 I_psiJ
    /// with the switch-time terms).
    pub tol_optimality: f64,
    /// Tolerances on coarse meshes are multiplied by this.
    pub coarse_factor: f64,
    /// Mesh refinements (halving the node spacing) after convergence.
    pub refinements: usize,
    /// Consecutive rejections before giving up.
    pub max_rejections: usize,
    /// Initial trust radius in scaled units.
    pub initial_trust: f64,
    /// Largest cost gain alpha.
    pub max_alpha: f64,
    /// Initial cost gain alpha (C_J).
    pub initial_alpha: f64,
    /// Adapt V by the diagonal secant rule.
    pub adapt_v: bool,
    /// Integration step limit per sweep.
    pub max_steps: usize,
    /// Penalty schedule.
    pub penalty: PenaltySchedule,
    /// Merit penalty weight rho (in units of J_ref per scaled violation^2).
    pub merit_rho: f64,
    /// L-BFGS memory for the cost part of the correction (0 = the seed's
    /// steepest descent / min-H only); see [`crate::quasi_newton`].
    pub quasi_newton: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            method: Method::default(),
            weighting: Weighting::MinH { floor: 1e-3 },
            max_iterations: 2000,
            tol_constraints: 1e-10,
            tol_optimality: 1e-12,
            coarse_factor: 1e3,
            refinements: 0,
            max_rejections: 30,
            initial_trust: 0.1,
            max_alpha: 2.0,
            initial_alpha: 1.0,
            adapt_v: true,
            max_steps: 1_000_000,
            penalty: PenaltySchedule::default(),
            merit_rho: 10.0,
            quasi_newton: 0,
        }
    }
}

/// The unknowns: control history, switch times, parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Guess {
    /// Control history.
    pub controls: ControlHistory,
    /// Switch times (ascending).
    pub switches: Vec<f64>,
    /// Initial-state parameters.
    pub params: Vec<f64>,
}

/// What the observer sees after every iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct IterationRecord {
    /// Iteration number (0 = initial guess).
    pub iteration: usize,
    /// Mesh level (0 = initial spacing).
    pub level: usize,
    /// Control nodes.
    pub nodes: usize,
    /// Cost J.
    pub cost: f64,
    /// Cutoff time tau.
    pub final_time: f64,
    /// Scaled constraint violation max |Psi_i / psi_ref_i|.
    pub violation: f64,
    /// Optimality measure Q = I_JJ + g^T V g - C^T B C (raw).
    pub optimality: f64,
    /// Cost gain alpha (C_J) of the step taken.
    pub alpha: f64,
    /// Trust radius after the step.
    pub trust: f64,
    /// Rejected trials before the accepted step.
    pub rejections: usize,
    /// Cumulative right-hand-side evaluations.
    pub fevals: usize,
    /// Cumulative Jacobian evaluations.
    pub jevals: usize,
    /// Wall time since the start, s.
    pub wall_s: f64,
}

/// What the observer sees of a rejected trial step: the iterate is unchanged, and the step
/// control (which sets the cost gain C_J and C_psi of Eqs V.54-V.56 through its trust radius)
/// shrinks the step and tries again.
#[derive(Debug, Clone, PartialEq)]
pub struct RejectionRecord {
    /// The number of the iteration the trial would have been: the [`IterationRecord`] of that
    /// number counts it in its `rejections` (unless a restart of the step control intervened).
    pub iteration: usize,
    /// Rejections so far in this iteration, this one included.
    pub rejection: usize,
    /// Step fraction s of the trial (the correction scaled to the trust radius).
    pub step: f64,
    /// Trust radius the trial was taken with.
    pub trust: f64,
    /// Measured merit change (NaN when the trial could not be evaluated).
    pub merit_change: f64,
    /// Predicted (linear) merit change (NaN when the trial could not be evaluated).
    pub merit_change_predicted: f64,
    /// Why it was rejected: the merit ratio, or the trial's integration error.
    pub cause: String,
}

/// Receives progress; the solver never prints.
pub trait Observer {
    /// Called after every iteration (and once for the initial guess).
    fn on_iteration(&mut self, record: &IterationRecord);

    /// Called for every rejected trial step. Default: ignored.
    fn on_rejection(&mut self, _record: &RejectionRecord) {}

    /// Polled after every iteration: `true` stops the solve cleanly, returning
    /// the current (best accepted) iterate with [`Solution::interrupted`] set.
    /// Front ends connect this to Ctrl-C; the default never stops.
    fn stop_requested(&mut self) -> bool {
        false
    }
}

impl Observer for () {
    fn on_iteration(&mut self, _record: &IterationRecord) {}
}

impl<F: FnMut(&IterationRecord)> Observer for F {
    fn on_iteration(&mut self, record: &IterationRecord) {
        self(record)
    }
}

/// Result of a solve: histories on the integration grid (step boundaries).
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Converged to the tolerances.
    pub converged: bool,
    /// Stopped early because the observer asked ([`Observer::stop_requested`]).
    pub interrupted: bool,
    /// Iterations taken (accepted steps).
    pub iterations: usize,
    /// Right-hand-side evaluations.
    pub fevals: usize,
    /// Jacobian evaluations.
    pub jevals: usize,
    /// Wall time, s.
    pub wall_s: f64,
    /// Cost J.
    pub cost: f64,
    /// Cutoff time tau.
    pub final_time: f64,
    /// Terminal constraint values Psi.
    pub constraints: Vec<f64>,
    /// Scaled violation.
    pub violation: f64,
    /// Final optimality measure Q.
    pub optimality: f64,
    /// Multiplier estimates nu.
    pub multipliers: Vec<f64>,
    /// Switch times.
    pub switches: Vec<f64>,
    /// Parameters.
    pub params: Vec<f64>,
    /// Final control history.
    pub controls: ControlHistory,
    /// Times of the grid points.
    pub times: Vec<f64>,
    /// States (grid points x n).
    pub states: Vec<f64>,
    /// Controls (grid points x m).
    pub control_values: Vec<f64>,
    /// Costates lambda (grid points x n).
    pub costates: Vec<f64>,
    /// Constraint adjoints Lambda (grid points x n x q).
    pub constraint_adjoints: Vec<f64>,
    /// Convergence record.
    pub history: Vec<IterationRecord>,
}

/// A multiplier update that leaves more than this fraction of the previous
/// residual raises the gains.
const RAISE_RATIO: f64 = 0.5;

/// Step-control restarts (quasi-Newton memory dropped, gains reset) allowed
/// per solve before a collapse is reported as [`SolveError::StepFailure`].
const MAX_RESTARTS: usize = 5;

fn violation(psi: &[f64], scales: &Scales) -> f64 {
    psi.iter()
        .zip(&scales.constraints)
        .map(|(p, r)| (p / r).abs())
        .fold(0.0, f64::max)
}

fn merit(cost: f64, psi: &[f64], nu: &[f64], scales: &Scales, rho: f64) -> f64 {
    let mut m = cost;
    let mut pen = 0.0;
    for i in 0..psi.len() {
        m += nu[i] * psi[i];
        let s = psi[i] / scales.constraints[i];
        pen += s * s;
    }
    m + 0.5 * rho * scales.cost.abs() * pen
}

/// Run the forward and backward sweeps once (the sensitivities of the
/// current guess); used by the solver and by gradient checks.
pub fn sweep_once<P: Problem + ?Sized>(
    p: &P,
    guess: &mut Guess,
    gains: &[f64],
    method: Method,
) -> Result<Sweep, IntegrationError> {
    sweep_with(p, guess, Penalties::from(gains), method, 1_000_000)
}

/// A fresh forward and backward sweep of `guess` with penalties `pen`.
fn sweep_with<P: Problem + ?Sized>(
    p: &P,
    guess: &mut Guess,
    pen: Penalties<'_>,
    method: Method,
    max_steps: usize,
) -> Result<Sweep, IntegrationError> {
    let mut s = Sweep::new(p);
    s.forward(
        p,
        &mut guess.controls,
        &guess.switches,
        &guess.params,
        pen,
        method,
        max_steps,
    )?;
    s.backward(
        p,
        &guess.controls,
        &guess.switches,
        &guess.params,
        pen,
        method,
    )?;
    Ok(s)
}

fn validate<P: Problem + ?Sized>(p: &P, g: &Guess, scales: &Scales) -> Result<(), InputError> {
    let check = |what, got, expected| {
        if got != expected {
            Err(InputError::Length {
                what,
                got,
                expected,
            })
        } else {
            Ok(())
        }
    };
    check("controls.m", g.controls.m(), p.n_controls())?;
    check("switches", g.switches.len(), p.n_switches())?;
    check("params", g.params.len(), p.n_params())?;
    check("scales.states", scales.states.len(), p.n_states())?;
    check("scales.controls", scales.controls.len(), p.n_controls())?;
    check(
        "scales.constraints",
        scales.constraints.len(),
        p.n_constraints(),
    )?;
    check(
        "scales.params",
        scales.params.len(),
        p.n_switches() + p.n_params(),
    )?;
    for w in g.switches.windows(2) {
        if w[1] < w[0] {
            return Err(InputError::Range {
                what: "switch times",
                value: w[1],
                range: "ascending",
            });
        }
    }
    if !(scales.cost.is_finite() && scales.cost != 0.0) {
        return Err(InputError::Range {
            what: "scales.cost",
            value: scales.cost,
            range: "finite, non-zero",
        });
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn build_solution(
    sweep: &Sweep,
    guess: &Guess,
    scales: &Scales,
    inf: &Influence,
    m: usize,
    history: Vec<IterationRecord>,
    converged: bool,
    start: Instant,
) -> Solution {
    let nb = sweep.n_boundaries();
    let mut times = Vec::with_capacity(nb);
    let mut states = Vec::new();
    let mut costates = Vec::new();
    let mut adj = Vec::new();
    let mut cv = vec![0.0; nb * m];
    for b in 0..nb {
        let t = sweep.time(b);
        times.push(t);
        states.extend_from_slice(sweep.state(b));
        costates.extend_from_slice(sweep.lambda(b));
        adj.extend_from_slice(sweep.big_lambda(b));
        guess.controls.eval(t, &mut cv[b * m..(b + 1) * m]);
    }
    let iterations = history.last().map_or(0, |r| r.iteration);
    Solution {
        converged,
        interrupted: false,
        iterations,
        fevals: sweep.total_fevals(),
        jevals: sweep.total_jevals(),
        wall_s: start.elapsed().as_secs_f64(),
        cost: sweep.cost,
        final_time: sweep.tau,
        constraints: sweep.psi.clone(),
        violation: violation(&sweep.psi, scales),
        optimality: inf.optimality,
        multipliers: inf.nu.clone(),
        switches: guess.switches.clone(),
        params: guess.params.clone(),
        controls: guess.controls.clone(),
        times,
        states,
        control_values: cv,
        costates,
        constraint_adjoints: adj,
        history,
    }
}

/// Maximum inequality violation along the grid.
fn max_inequality<P: Problem + ?Sized>(p: &P, sweep: &Sweep, guess: &Guess) -> f64 {
    let ni = p.n_inequalities();
    if ni == 0 {
        return 0.0;
    }
    let mut c = vec![0.0; ni];
    let mut u = vec![0.0; p.n_controls()];
    let mut worst = f64::NEG_INFINITY;
    for b in 0..sweep.n_boundaries() {
        let t = sweep.time(b);
        guess.controls.eval(t, &mut u);
        c.fill(0.0);
        p.inequalities(t, sweep.state(b), &u, sweep.phase_at(b), &mut c);
        worst = c.iter().fold(worst, |a, v| a.max(*v));
    }
    worst
}

/// The inequalities at the control nodes into `node_c` (node-major) and the
/// multiplier residual `max_j,k max(c_jk, min(-c_jk, s_jk))`: a violation,
/// or a positive multiplier on a slack inequality.
fn multiplier_residual<P: Problem + ?Sized>(
    p: &P,
    sweep: &Sweep,
    guess: &Guess,
    pen: Penalties<'_>,
    node_c: &mut Vec<f64>,
) -> f64 {
    let ni = p.n_inequalities();
    let nn = guess.controls.n_nodes();
    node_c.clear();
    node_c.resize(nn * ni, 0.0);
    let mut worst = 0.0f64;
    for k in 0..nn {
        let b = sweep.node_boundary.get(k).copied().unwrap_or(0);
        let t = guess.controls.node_time(k).min(sweep.tau);
        let c = &mut node_c[k * ni..(k + 1) * ni];
        p.inequalities(
            t,
            sweep.state(b),
            guess.controls.node(k),
            sweep.phase_at(b),
            c,
        );
        for j in 0..ni {
            worst = worst.max(c[j].max((-c[j]).min(pen.shift_at_node(j, k))));
        }
    }
    worst
}

/// Solve `p` from `guess` (the steepest-descent iteration of Eqs V.38-V.56).
///
/// ```
/// use hsv_tpbvp::{ControlHistory, Guess, Problem, SolverOptions, solve};
/// /// min integral of u^2/2 for x' = u, x(0) = 0, x(1) = 1 (optimum u = 1, J = 1/2)
/// struct P;
/// impl Problem for P {
///     fn n_states(&self) -> usize { 1 }
///     fn n_controls(&self) -> usize { 1 }
///     fn n_constraints(&self) -> usize { 1 }
///     fn initial_state(&self, _p: &[f64], x0: &mut [f64]) { x0[0] = 0.0 }
///     fn dynamics(&self, _t: f64, _x: &[f64], u: &[f64], _ph: usize, f: &mut [f64]) { f[0] = u[0] }
///     fn dynamics_jacobians(&self, _t: f64, _x: &[f64], _u: &[f64], _ph: usize, _fx: &mut [f64], fu: &mut [f64]) { fu[0] = 1.0 }
///     fn running_cost(&self, _t: f64, _x: &[f64], u: &[f64], _ph: usize) -> f64 { 0.5 * u[0] * u[0] }
///     fn running_cost_gradients(&self, _t: f64, _x: &[f64], u: &[f64], _ph: usize, _lx: &mut [f64], lu: &mut [f64]) { lu[0] = u[0] }
///     fn hamiltonian_uu(&self, _t: f64, _x: &[f64], _u: &[f64], _ph: usize, _l: &[f64], h: &mut [f64]) -> bool { h[0] = 1.0; true }
///     fn cutoff(&self, t: f64, _x: &[f64]) -> f64 { t - 1.0 }
///     fn cutoff_gradient(&self, _t: f64, _x: &[f64], _ox: &mut [f64]) -> f64 { 1.0 }
///     fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) { psi[0] = x[0] - 1.0 }
///     fn constraints_jacobian(&self, _t: f64, _x: &[f64], px: &mut [f64], _pt: &mut [f64]) { px[0] = 1.0 }
///     fn max_time(&self) -> f64 { 2.0 }
/// }
/// let guess = Guess { controls: ControlHistory::uniform(1, 1.0, 20, |t, u| u[0] = 3.0 * t), switches: vec![], params: vec![] };
/// let sol = solve(&P, guess, &SolverOptions::default(), &mut ()).unwrap();
/// assert!(sol.converged);
/// assert!((sol.cost - 0.5).abs() < 1e-9);
/// ```
pub fn solve<P: Problem + ?Sized>(
    p: &P,
    guess: Guess,
    opts: &SolverOptions,
    observer: &mut dyn Observer,
) -> Result<Solution, SolveError> {
    let start = Instant::now();
    let scales = p.scales();
    validate(p, &guess, &scales)?;
    let m = p.n_controls();
    let q = p.n_constraints();
    let ns = p.n_switches();
    let npi = ns + p.n_params();
    let ni = p.n_inequalities();
    let mut gains = vec![opts.penalty.initial_gain; ni];
    // multiplier shifts s = mu / (2 K) on the control nodes (None: none yet)
    let mut shifts: Option<ControlHistory> = None;
    let mut node_c: Vec<f64> = Vec::new();
    let mut multiplier_updates = 0usize;
    let mut last_residual = f64::INFINITY;
    let method = opts.method;
    let mut cur = guess;
    let periods: Vec<(usize, f64)> = (0..m)
        .filter_map(|i| p.control_period(i).map(|per| (i, per)))
        .collect();
    for &(i, per) in &periods {
        cur.controls.unwrap(i, per);
    }
    let mut sweep = Sweep::new(p);
    let mut trial_sweep = Sweep::new(p);
    sweep
        .forward(
            p,
            &mut cur.controls,
            &cur.switches,
            &cur.params,
            Penalties::with_shifts(&gains, shifts.as_ref()),
            method,
            opts.max_steps,
        )
        .map_err(SolveError::InitialGuess)?;
    sweep
        .backward(
            p,
            &cur.controls,
            &cur.switches,
            &cur.params,
            Penalties::with_shifts(&gains, shifts.as_ref()),
            method,
        )
        .map_err(SolveError::InitialGuess)?;
    let mut weights = Weights::identity(&scales, cur.controls.n_nodes());
    let mut nu = vec![0.0; q];
    let mut alpha = opts.initial_alpha;
    let mut trust = opts.initial_trust;
    let mut c_psi = 1.0f64;
    let mut level = 0usize;
    let mut iteration = 0usize;
    let mut history = Vec::new();
    let mut last_rejections = 0usize;
    let mut prev_pg: Option<(Vec<f64>, Vec<f64>)> = None; // (projected param gradient, dpi)
    let mut extra_fevals = 0usize;
    let rho = opts.merit_rho;
    let mut qn = Lbfgs::new(opts.quasi_newton);
    let mut restarts = 0usize;
    loop {
        // ---- weights and influence integrals (min-H uses the multipliers;
        // two passes so that U and nu are consistent)
        let mut inf = {
            weights.update_u(
                p,
                &scales,
                &sweep,
                &cur.controls,
                &nu,
                Penalties::with_shifts(&gains, shifts.as_ref()),
                opts.weighting,
            );
            let inf0 = influence(&sweep, &weights, m, q);
            if matches!(opts.weighting, Weighting::MinH { .. }) && q > 0 {
                weights.update_u(
                    p,
                    &scales,
                    &sweep,
                    &cur.controls,
                    &inf0.nu,
                    Penalties::with_shifts(&gains, shifts.as_ref()),
                    opts.weighting,
                );
                influence(&sweep, &weights, m, q)
            } else {
                inf0
            }
        };
        // ---- secant update of V from the projected parameter gradient
        if opts.adapt_v && npi > 0 {
            let pg: Vec<f64> = (0..npi)
                .map(|i| {
                    sweep.g[i]
                        + (0..q)
                            .map(|c| sweep.m_mat[c * npi + i] * inf.nu[c])
                            .sum::<f64>()
                })
                .collect();
            if let Some((pg_old, dpi)) = &prev_pg {
                let mut changed = false;
                for i in 0..npi {
                    let y = pg[i] - pg_old[i];
                    let s = dpi[i];
                    if s.abs() > 1e-14 * scales.params[i] && s * y > 0.0 {
                        let v0 = scales.params[i] * scales.params[i] / scales.cost.abs();
                        let vi = (s / y)
                            .clamp(weights.v[i] / 10.0, weights.v[i] * 10.0)
                            .clamp(v0 * 1e-6, v0 * 1e6);
                        weights.v[i] = vi;
                        changed = true;
                    }
                }
                if changed {
                    inf = influence(&sweep, &weights, m, q);
                }
            }
            prev_pg = Some((pg, vec![0.0; npi]));
        }
        nu.clone_from(&inf.nu);
        qn.observe(&sweep, &inf.nu, m, q);
        let viol = violation(&sweep.psi, &scales);
        let opt = inf.optimality / scales.cost.abs();
        let rec = IterationRecord {
            iteration,
            level,
            nodes: cur.controls.n_nodes(),
            cost: sweep.cost,
            final_time: sweep.tau,
            violation: viol,
            optimality: inf.optimality,
            alpha,
            trust,
            rejections: last_rejections,
            fevals: sweep.total_fevals() + trial_sweep.total_fevals() + extra_fevals,
            jevals: sweep.total_jevals() + trial_sweep.total_jevals(),
            wall_s: start.elapsed().as_secs_f64(),
        };
        observer.on_iteration(&rec);
        history.push(rec);

        let final_level = level >= opts.refinements;
        let f = if final_level { 1.0 } else { opts.coarse_factor };
        let loose = opts.penalty.multiplier_looseness.max(1.0);
        // method of multipliers: at (loose) convergence with an inequality
        // violated, or a multiplier on a slack one, by more than the tolerance
        let residual = if ni > 0
            && opts.penalty.multipliers
            && multiplier_updates < opts.penalty.max_multiplier_updates
            && viol <= opts.tol_constraints * f * loose
            && opt <= opts.tol_optimality * f * loose
        {
            let pen = Penalties::with_shifts(&gains, shifts.as_ref());
            multiplier_residual(p, &sweep, &cur, pen, &mut node_c)
                .max(max_inequality(p, &sweep, &cur))
        } else {
            0.0
        };
        let update = residual > opts.penalty.tol;
        if update || (viol <= opts.tol_constraints * f && opt <= opts.tol_optimality * f) {
            if update {
                // mu <- max(0, mu + 2 K c) at the nodes, i.e. s <- max(0, s + c)
                let nn = cur.controls.n_nodes();
                let pen = Penalties::with_shifts(&gains, shifts.as_ref());
                let mut values: Vec<f64> = (0..nn * ni)
                    .map(|i| (pen.shift_at_node(i % ni, i / ni) + node_c[i]).max(0.0))
                    .collect();
                if residual > RAISE_RATIO * last_residual
                    && gains.iter().any(|g| *g < opts.penalty.max_gain)
                {
                    for (j, g) in gains.iter_mut().enumerate() {
                        let g_new = (*g * opts.penalty.factor).min(opts.penalty.max_gain);
                        // keep the multipliers mu = 2 K s
                        for k in 0..nn {
                            values[k * ni + j] *= *g / g_new;
                        }
                        *g = g_new;
                    }
                }
                shifts = Some(ControlHistory::from_nodes(
                    ni,
                    cur.controls.spacing(),
                    values,
                ));
                last_residual = residual;
                multiplier_updates += 1;
                alpha = opts.initial_alpha;
                trust = opts.initial_trust;
                c_psi = 1.0;
            } else if ni > 0
                // penalty schedule (Eq V.9 gains adjusted periodically)
                && !(opts.penalty.multipliers
                    && multiplier_updates < opts.penalty.max_multiplier_updates)
                && max_inequality(p, &sweep, &cur) > opts.penalty.tol
                && gains.iter().any(|g| *g < opts.penalty.max_gain)
            {
                for g in gains.iter_mut() {
                    *g = (*g * opts.penalty.factor).min(opts.penalty.max_gain);
                }
                // a new penalised subproblem: restart the step control
                alpha = opts.initial_alpha;
                trust = opts.initial_trust;
                c_psi = 1.0;
            } else if !final_level {
                cur.controls.refine();
                if let Some(h) = &mut shifts {
                    h.refine();
                }
                level += 1;
            } else {
                let mut sol = build_solution(&sweep, &cur, &scales, &inf, m, history, true, start);
                sol.fevals += trial_sweep.total_fevals() + extra_fevals;
                sol.jevals += trial_sweep.total_jevals();
                return Ok(sol);
            }
            extra_fevals += sweep.total_fevals();
            let pen = Penalties::with_shifts(&gains, shifts.as_ref());
            sweep = sweep_with(p, &mut cur, pen, method, opts.max_steps)
                .map_err(SolveError::InitialGuess)?;
            prev_pg = None;
            qn.reset();
            continue;
        }
        let stop = observer.stop_requested();
        if stop || iteration >= opts.max_iterations {
            let mut sol = build_solution(&sweep, &cur, &scales, &inf, m, history, false, start);
            sol.fevals += trial_sweep.total_fevals() + extra_fevals;
            sol.jevals += trial_sweep.total_jevals();
            sol.interrupted = stop;
            return Ok(sol);
        }

        // ---- step with accept/reject
        let phi0 = merit(sweep.cost, &sweep.psi, &nu, &scales, rho);
        let psi_norm0: f64 = sweep
            .psi
            .iter()
            .zip(&scales.constraints)
            .map(|(a, r)| (a / r) * (a / r))
            .sum::<f64>()
            .sqrt();
        let mut rejections = 0usize;
        let mut cause = String::new();
        loop {
            let mut merit_change = (f64::NAN, f64::NAN);
            let cpsi = vec![c_psi; q];
            let (corr, lag_slope) = match qn.direction(&sweep, &weights, &inf, m, q) {
                Some((du_q, dpi_q, slope)) => {
                    let mut c = correction_with_gain(&sweep, &weights, &inf, m, 0.0, &cpsi);
                    for (a, b) in c.du.iter_mut().zip(&du_q) {
                        *a += alpha * b;
                    }
                    for (a, b) in c.dpi.iter_mut().zip(&dpi_q) {
                        *a += alpha * b;
                    }
                    (c, alpha * slope)
                }
                None => (
                    correction_with_gain(&sweep, &weights, &inf, m, alpha, &cpsi),
                    -alpha * inf.optimality,
                ),
            };
            let mut size = 0.0f64;
            for k in 0..cur.controls.n_nodes() {
                for i in 0..m {
                    size = size.max((corr.du[k * m + i] / scales.controls[i]).abs());
                }
            }
            for i in 0..npi {
                size = size.max((corr.dpi[i] / scales.params[i]).abs());
            }
            let s = if size > trust { trust / size } else { 1.0 };
            let mut trial = cur.clone();
            for (v, d) in trial.controls.values_mut().iter_mut().zip(&corr.du) {
                *v += s * d;
            }
            for &(i, per) in &periods {
                trial.controls.unwrap(i, per);
            }
            for i in 0..ns {
                trial.switches[i] += s * corr.dpi[i];
            }
            for i in 0..p.n_params() {
                trial.params[i] += s * corr.dpi[ns + i];
            }
            let ordered = trial.switches.windows(2).all(|w| w[0] <= w[1])
                && trial.switches.first().is_none_or(|t| *t >= 0.0);
            let mut ok = ordered;
            if !ordered {
                cause = "switch times out of order".into();
            }
            if ok
                && let Err(e) = trial_sweep.forward(
                    p,
                    &mut trial.controls,
                    &trial.switches,
                    &trial.params,
                    Penalties::with_shifts(&gains, shifts.as_ref()),
                    method,
                    opts.max_steps,
                )
            {
                cause = e.to_string();
                ok = false;
            }
            if ok {
                let phi1 = merit(trial_sweep.cost, &trial_sweep.psi, &nu, &scales, rho);
                let pen_pred: f64 = sweep
                    .psi
                    .iter()
                    .zip(&scales.constraints)
                    .map(|(a, r)| (a / r) * (a / r))
                    .sum::<f64>()
                    * c_psi;
                let dphi_pred = s * (lag_slope - rho * scales.cost.abs() * pen_pred);
                let dphi = phi1 - phi0;
                merit_change = (dphi, dphi_pred);
                let noise = 1e-13 * (phi0.abs() + scales.cost.abs());
                let ratio = if dphi_pred < -noise {
                    dphi / dphi_pred
                } else if dphi <= noise {
                    1.0
                } else {
                    -1.0
                };
                if ratio.is_finite() && ratio >= 0.1 {
                    match trial_sweep.backward(
                        p,
                        &trial.controls,
                        &trial.switches,
                        &trial.params,
                        Penalties::with_shifts(&gains, shifts.as_ref()),
                        method,
                    ) {
                        Ok(()) => {
                            // adapt gains
                            if ratio > 0.75 {
                                trust = trust.max(2.0 * s * size).min(1e3);
                                if s >= 1.0 {
                                    alpha = (alpha * 1.5).min(opts.max_alpha);
                                }
                            } else if ratio < 0.25 {
                                trust = 0.5 * s * size;
                                alpha *= 0.7;
                            }
                            let psi_norm1: f64 = trial_sweep
                                .psi
                                .iter()
                                .zip(&scales.constraints)
                                .map(|(a, r)| (a / r) * (a / r))
                                .sum::<f64>()
                                .sqrt();
                            if psi_norm0 > 0.0 && q > 0 {
                                let measured = (psi_norm0 - psi_norm1) / (s * c_psi * psi_norm0);
                                if measured < 0.3 {
                                    c_psi = (c_psi * 0.5).max(0.05);
                                } else if measured > 0.7 {
                                    c_psi = (c_psi * 2.0).min(1.0);
                                }
                            }
                            if let Some((_, dpi)) = &mut prev_pg {
                                for i in 0..npi {
                                    dpi[i] = s * corr.dpi[i];
                                }
                            }
                            qn.accepted(&corr.du, &corr.dpi, s);
                            std::mem::swap(&mut sweep, &mut trial_sweep);
                            cur = trial;
                            break;
                        }
                        Err(e) => {
                            cause = e.to_string();
                        }
                    }
                } else {
                    cause = format!(
                        "merit ratio {ratio:.3e} (dphi {dphi:.3e}, predicted {dphi_pred:.3e})"
                    );
                }
            }
            rejections += 1;
            observer.on_rejection(&RejectionRecord {
                iteration: iteration + 1,
                rejection: rejections,
                step: s,
                trust,
                merit_change: merit_change.0,
                merit_change_predicted: merit_change.1,
                cause: cause.clone(),
            });

            trust = 0.25 * s * size.max(1e-300);
            if s >= 1.0 {
                alpha *= 0.5;
            }
            if (rejections >= opts.max_rejections || trust < 1e-14)
                && restarts < MAX_RESTARTS
                && qn.pairs() > 0
            {
                // the step control collapsed with a quasi-Newton memory: it
                // may hold curvature pairs from another region (or from
                // before a penalty-gain change); drop it and restart the
                // step gains from the same iterate before giving up
                restarts += 1;
                qn.reset();
                alpha = opts.initial_alpha;
                trust = opts.initial_trust;
                c_psi = 1.0;
                rejections = 0;
                continue;
            }
            if rejections >= opts.max_rejections || trust < 1e-14 {
                let best = build_solution(&sweep, &cur, &scales, &inf, m, history, false, start);
                return Err(SolveError::StepFailure {
                    iteration,
                    rejections,
                    cause,
                    best_cost: best.cost,
                    best_violation: best.violation,
                    best: Box::new(best),
                });
            }
        }
        last_rejections = rejections;
        iteration += 1;
    }
}
