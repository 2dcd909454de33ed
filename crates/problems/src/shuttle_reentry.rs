//! Betts' Space Shuttle maximum-crossrange reentry on the Dickmanns model
//! (`hsv_dynamics::dickmanns`, aligned path: spherical, non-rotating, calm, unpowered,
//! exponential atmosphere): maximize the final latitude, from h = 260,000 ft, v = 25,600 ft/s,
//! gamma = -1 deg, psi = 90 deg to the cutoff v = 2,500 ft/s with h = 80,000 ft and gamma = -5 deg.
//! Published optima (Betts): t_f = 2008.59 s, latitude 34.1412 deg; with the heating-rate limit
//! `Qdot <= 70 BTU/ft^2/s`, t_f = 2198.67 s, latitude 30.6255 deg.
//!
//! # The heating limit (Dickmanns Eqs 76-85)
//! `Qdot = 17700 sqrt(rho) (v/1e4)^3.07 q_a(alpha)` depends on the control: it is a
//! control-dependent state constraint `C(x, C_L) = Qdot - 70 <= 0` of the seed's kind, first
//! order. `q_a` (a cubic in alpha) is strictly decreasing for every alpha (its derivative
//! `c1 + 2 c2 a + 3 c3 a^2` has a negative discriminant and `c1 < 0`) and `C_L` increases with
//! alpha, so at every state the limit is exactly a lower bound `C_L >= C_L,b(x)` with
//! `C(x, C_L,b(x)) = 0` (the seed's "C_L on the boundary from C = 0"). Two treatments
//! ([`HeatingTreatment`]):
//!
//! * [`HeatingTreatment::Penalty`]: the solver's integral penalty `K max(0, C/70)^2` (Eq V.9)
//!   with its gain schedule; controls `(C_L, mu)`. Slow: the gain must grow to ~1e6 and the
//!   steepest descent crawls (about 75 s, 20,000 iterations, not converged).
//! * [`HeatingTreatment::BoundaryArc`]: the bound is eliminated. The control is `(s, mu)` with
//!   `C_L = C_L,f(x) + s^2` and `C_L,f = C_L,lo + w ln(1 + exp((C_L,b(x) - C_L,lo)/w))`, a
//!   smooth maximum of the boundary value and `C_L,lo = C_L(alpha = 0)` with width `w = 0.02`
//!   ([`ShuttleReentry::smoothing`], [`ShuttleReentry::alpha_floor_deg`]). Every control
//!   history satisfies the limit; where the optimum rides the limit `s = 0` and `C_L =
//!   C_L,b(x)`, the boundary arc, whose entry and exit are found by the iteration with no
//!   switch times. The chain rule through `C_L,b(x)` puts `f_CL dC_L,b/dx` (with `dC_L,b/dx =
//!   -C_x/C_CL`) into f_x, so the costates are the seed's boundary-arc adjoints `lambda_dot =
//!   -(H_x + H_CL dC_L/dx)` (Eq 77) there; off the limit `H_CL = 0` at the optimum and the term
//!   vanishes. The added bound alpha >= 0 deg is inactive (the smallest alpha on the solution is
//!   16.4 deg); on the arcs `C_L,b - C_L,lo = a1 alpha >= 0.47`, so the smoothing moves the
//!   boundary by less than `w e^(-0.47/w)` = 1e-12. (With `C_L,lo` at Betts' alpha bound of
//!   -90 deg instead, s is larger off the limit, `dC_L/ds = 2 s` distorts the steepest-descent
//!   metric and the same budget ends 0.08 deg short: measured 30.5434 against 30.6191 deg.)
//!   The default guess ([`ShuttleReentry::heating_pipeline`]): continuation on the limit from
//!   the unconstrained optimum ([`HEAT_CONTINUATION`], L-BFGS), a short gradient run at the
//!   limit, then the indirect multiple-shooting refinement (`crate::shuttle_shooting`), which
//!   converges quadratically from there; the guess is the extremal's controls on a 10 s mesh,
//!   from which the final gradient solve (L-BFGS, [`QUASI_NEWTON`]) meets the solver's
//!   default tolerances in about 100 iterations.
//!
//! Units: the model's (ft, s, slug, rad); heating rate BTU/ft^2/s.

use hsv_dynamics::dickmanns::{BettsShuttle, Control, NX, State, iu};
use hsv_tpbvp::{ControlHistory, Guess, Method, Problem, Scales, Solution, SolverOptions};

use crate::Benchmark;

/// The heating inequality is `(Qdot - 70) / HEAT_SCALE <= 0` (dimensionless for the penalty).
const HEAT_SCALE: f64 = 70.0;

/// How the heating-rate limit enters the problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeatingTreatment {
    /// No limit (Betts' unconstrained case); controls `(C_L, mu)`.
    Off,
    /// The solver's inequality penalty of Draper Eq V.9; controls `(C_L, mu)`.
    Penalty,
    /// The bound `C_L >= C_L,b(x)` eliminated (boundary arcs of Dickmanns Eqs 76-85);
    /// controls `(s, mu)` with `C_L = C_L,f(x) + s^2` (module docs).
    BoundaryArc,
}

/// The problem.
#[derive(Debug, Clone)]
pub struct ShuttleReentry {
    /// Constants and model.
    pub shuttle: BettsShuttle,
    /// Treatment of the heating-rate limit (70 BTU/ft^2/s).
    pub heating: HeatingTreatment,
    /// Width `w` of the smooth maximum in `C_L,f` ([`HeatingTreatment::BoundaryArc`]).
    pub smoothing: f64,
    /// `alpha_lo` \[deg\] of `C_L,lo = C_L(alpha_lo)` in `C_L,f` ([`HeatingTreatment::BoundaryArc`]):
    /// an added bound `alpha >= alpha_lo`, inactive at the optimum (module docs).
    pub alpha_floor_deg: f64,
    indirect_cache: std::cell::RefCell<Option<(u64, crate::shuttle_shooting::ShootingResult)>>,
}

impl ShuttleReentry {
    /// From the embedded data set, no heating limit.
    pub fn betts() -> Result<Self, hsv_dynamics::dickmanns::DickmannsError> {
        Ok(Self {
            shuttle: BettsShuttle::load()?,
            heating: HeatingTreatment::Off,
            smoothing: 0.02,
            alpha_floor_deg: 0.0,
            indirect_cache: Default::default(),
        })
    }
    /// With the heating-rate limit as boundary arcs (published optimum 30.6255 deg,
    /// t_f 2198.67 s).
    pub fn betts_heating_limited() -> Result<Self, hsv_dynamics::dickmanns::DickmannsError> {
        Ok(Self {
            heating: HeatingTreatment::BoundaryArc,
            ..Self::betts()?
        })
    }
    /// With the heating-rate limit as the solver's penalty (Eq V.9).
    pub fn betts_heating_penalty() -> Result<Self, hsv_dynamics::dickmanns::DickmannsError> {
        Ok(Self {
            heating: HeatingTreatment::Penalty,
            ..Self::betts()?
        })
    }

    /// The same problem with another heating-rate limit [BTU/ft^2/s] (for continuation).
    pub fn with_heat_limit(mut self, limit: f64) -> Self {
        if let hsv_dynamics::dickmanns::Constraint::Heating(h) = &mut self.shuttle.heating {
            h.limit = limit;
        }
        self
    }

    /// The same problem with another treatment of the limit (the cache of the indirect
    /// refinement emptied).
    pub fn with_treatment(&self, heating: HeatingTreatment) -> Self {
        Self {
            heating,
            indirect_cache: Default::default(),
            ..self.clone()
        }
    }

    /// `C_L,lo`: the lower end of the smooth maximum `C_L,f` (the lift coefficient at
    /// [`ShuttleReentry::alpha_floor_deg`]).
    pub fn floor_lo(&self) -> f64 {
        self.cl_lo()
    }

    /// `C_L,lo`: the lift coefficient at Betts' lowest angle of attack.
    fn cl_lo(&self) -> f64 {
        self.shuttle.cl_of_alpha_deg(self.alpha_floor_deg)
    }

    /// The heating boundary `C_L,b(x)` (`Qdot(x, C_L,b) = limit`) and `dC_L,b/dx`, searched
    /// over `[C_L,lo - 40 w, ...)`; below that range the returned value is the range's lower
    /// end with a zero gradient (the smooth maximum ignores it to 4e-18 relative).
    pub fn boundary_cl(&self, x: &State) -> (f64, State) {
        let w = self.smoothing;
        let lo = self.cl_lo() - 40.0 * w;
        let model = &self.shuttle.model;
        let c = &self.shuttle.heating;
        if c.value(model, x, lo) <= 0.0 {
            return (lo, State::zeros());
        }
        // q_a decreases without bound: widen until the limit is met.
        let mut hi = self
            .shuttle
            .cl_of_alpha_deg(self.shuttle.alpha_bounds_deg[1]);
        for _ in 0..60 {
            if c.value(model, x, hi) <= 0.0 {
                break;
            }
            hi += hi - lo;
        }
        c.boundary_cl_between(model, x, lo, hi)
            .unwrap_or((lo, State::zeros()))
    }

    /// `C_L,f(x)`, the smooth maximum of `C_L,b(x)` and `C_L,lo`, and its state gradient.
    pub fn floor_cl(&self, x: &State) -> (f64, State) {
        let w = self.smoothing;
        let lo = self.cl_lo();
        let (cb, gb) = self.boundary_cl(x);
        let z = (cb - lo) / w;
        let sp = if z > 35.0 { z } else { z.exp().ln_1p() };
        let sig = 1.0 / (1.0 + (-z).exp());
        (lo + w * sp, gb * sig)
    }

    /// The lift coefficient of solver control `u` at state `x`, with `dC_L/dx` and
    /// `dC_L/du_0`.
    pub fn lift(&self, x: &State, u0: f64) -> (f64, State, f64) {
        match self.heating {
            HeatingTreatment::BoundaryArc => {
                let (cf, gf) = self.floor_cl(x);
                (cf + u0 * u0, gf, 2.0 * u0)
            }
            _ => (u0, State::zeros(), 1.0),
        }
    }

    /// The lift coefficient of solver control `u` at state `x` (slices as the solver's).
    pub fn lift_coefficient(&self, x: &[f64], u: &[f64]) -> f64 {
        self.lift(&State::from_column_slice(x), u[0]).0
    }

    /// Angle of attack \[deg\] of solver control `u` at state `x`.
    pub fn alpha_deg(&self, x: &[f64], u: &[f64]) -> f64 {
        let [a0, a1] = self.shuttle.cl_alpha;
        (self.lift_coefficient(x, u) - a0) / a1
    }

    /// Heating rate [BTU/ft^2/s] of solver control `u` at state `x`.
    pub fn heat_rate(&self, x: &[f64], u: &[f64]) -> f64 {
        let xs = State::from_column_slice(x);
        let cl = self.lift(&xs, u[0]).0;
        self.shuttle.heating.value(&self.shuttle.model, &xs, cl) + self.heat_limit()
    }

    /// The heating-rate limit [BTU/ft^2/s].
    pub fn heat_limit(&self) -> f64 {
        match self.shuttle.heating {
            hsv_dynamics::dickmanns::Constraint::Heating(h) => h.limit,
            hsv_dynamics::dickmanns::Constraint::NormalAcceleration { .. } => f64::INFINITY,
        }
    }

    /// Largest heating rate [BTU/ft^2/s] over a solution's grid.
    pub fn max_heat_rate(&self, sol: &Solution) -> f64 {
        (0..sol.times.len())
            .map(|b| {
                self.heat_rate(
                    &sol.states[b * NX..(b + 1) * NX],
                    &sol.control_values[b * 2..(b + 1) * 2],
                )
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The solver control `(u_0, mu)` giving lift coefficient `cl` at state `x` (for guesses
    /// and warm starts): `u_0 = C_L`, or for boundary arcs `s = sqrt(max(C_L - C_L,f, s_min^2))`.
    pub fn control_of_lift(&self, x: &State, cl: f64, s_min: f64) -> f64 {
        match self.heating {
            HeatingTreatment::BoundaryArc => {
                let (cf, _) = self.floor_cl(x);
                (cl - cf).max(s_min * s_min).sqrt()
            }
            _ => cl,
        }
    }

    /// Map a solution of another treatment (same `(C_L, mu)` meaning after
    /// [`ShuttleReentry::lift_coefficient`]) onto this one's controls, node by node, from
    /// the solution's states at the node times (linear interpolation of the grid).
    pub fn warm_start(&self, from: &ShuttleReentry, sol: &Solution, s_min: f64) -> Guess {
        let mut c = sol.controls.clone();
        let mut x = [0.0; NX];
        for k in 0..c.n_nodes() {
            let t = c.node_time(k).min(*sol.times.last().unwrap_or(&0.0));
            interpolate_state(sol, t, &mut x);
            let xs = State::from_column_slice(&x);
            let u = c.node_mut(k);
            let cl = from.lift(&xs, u[0]).0;
            u[0] = self.control_of_lift(&xs, cl, s_min);
        }
        Guess {
            controls: c,
            switches: vec![],
            params: vec![],
        }
    }

    /// Continuation on the heating limit for [`HeatingTreatment::BoundaryArc`]: the
    /// unconstrained problem from its default guess on the coarse mesh, then each of `limits`
    /// (descending; those at or below this problem's own are skipped) from the previous
    /// solution ([`ShuttleReentry::warm_start`]), `iterations` each, with L-BFGS memory
    /// `quasi_newton` ([`SolverOptions::quasi_newton`]; the unconstrained solve from the default
    /// guess is plain steepest descent, which L-BFGS slows there); returns the warm start for
    /// this problem's limit. A step-control failure keeps that step's best iterate.
    pub fn heating_continuation(
        &self,
        limits: &[f64],
        iterations: usize,
        quasi_newton: usize,
    ) -> Result<Continuation, hsv_tpbvp::SolveError> {
        let start = std::time::Instant::now();
        let run = |p: &ShuttleReentry, g: Guess, opts: &SolverOptions| match hsv_tpbvp::solve(
            p,
            g,
            opts,
            &mut (),
        ) {
            Ok(s) => Ok(s),
            Err(hsv_tpbvp::SolveError::StepFailure { best, .. }) => Ok(*best),
            Err(e) => Err(e),
        };
        let p0 = Self {
            heating: HeatingTreatment::Off,
            ..self.clone()
        };
        let mut o0 = p0.default_options();
        o0.refinements = 0;
        let s0 = run(&p0, p0.default_guess(), &o0)?;
        let mut steps = vec![(f64::INFINITY, (-s0.cost).to_degrees(), s0.iterations)];
        let mut total = s0.iterations;
        let mut prev = (p0, s0);
        let own = self.heat_limit();
        for &lim in limits.iter().filter(|l| **l > own) {
            let p = Self {
                heating: HeatingTreatment::BoundaryArc,
                ..self.clone()
            }
            .with_heat_limit(lim);
            let g = p.warm_start(&prev.0, &prev.1, 0.05);
            let mut o = p.default_options();
            o.refinements = 0;
            o.max_iterations = iterations;
            o.quasi_newton = quasi_newton;
            let s = run(&p, g, &o)?;
            steps.push((lim, (-s.cost).to_degrees(), s.iterations));
            total += s.iterations;
            prev = (p, s);
        }
        Ok(Continuation {
            guess: self.warm_start(&prev.0, &prev.1, 0.05),
            steps,
            iterations: total,
            wall_s: start.elapsed().as_secs_f64(),
        })
    }

    /// The default guess of [`HeatingTreatment::BoundaryArc`]: the continuation on the limit
    /// ([`HEAT_CONTINUATION`], [`CONTINUATION_ITERATIONS`] each, L-BFGS), then rounds of
    /// [`ROUND_ITERATIONS`] gradient iterations at this problem's limit, each followed by the
    /// indirect multiple-shooting refinement (`crate::shuttle_shooting::refine`), until one
    /// converges ([`ROUNDS`] at most); the guess is the converged extremal's controls on a
    /// [`GUESS_SPACING_S`] mesh. Shooting converges quadratically once close, so it replaces
    /// the slow end of the gradient iteration; the final gradient solve from its controls
    /// converges to the solver's own tolerances.
    pub fn heating_pipeline(&self) -> Result<Pipeline, hsv_tpbvp::SolveError> {
        let start = std::time::Instant::now();
        let p = self.with_treatment(HeatingTreatment::BoundaryArc);
        let continuation =
            p.heating_continuation(&HEAT_CONTINUATION, CONTINUATION_ITERATIONS, QUASI_NEWTON)?;
        let mut guess = continuation.guess.clone();
        let mut rounds = Vec::new();
        let mut extremal = None;
        let mut o = p.default_options();
        o.max_iterations = ROUND_ITERATIONS;
        for _ in 0..ROUNDS {
            let sol = match hsv_tpbvp::solve(&p, guess.clone(), &o, &mut ()) {
                Ok(s) => s,
                Err(hsv_tpbvp::SolveError::StepFailure { best, .. }) => *best,
                Err(e) => return Err(e),
            };
            let r = crate::shuttle_shooting::refine(&p, &sol, &Default::default());
            rounds.push((
                sol.iterations,
                (-sol.cost).to_degrees(),
                r.converged,
                r.iterations,
            ));
            guess = Guess {
                controls: sol.controls.clone(),
                switches: vec![],
                params: vec![],
            };
            let done = r.converged;
            extremal = Some(r);
            if done {
                break;
            }
        }
        if let Some(r) = extremal.as_ref().filter(|r| r.converged) {
            guess = crate::shuttle_shooting::guess_from(&p, r, GUESS_SPACING_S, 0.0);
        }
        Ok(Pipeline {
            continuation,
            rounds,
            extremal,
            guess,
            wall_s: start.elapsed().as_secs_f64(),
        })
    }

    /// The documented fallback guess of the boundary-arc treatment: alpha = max(20 deg, the
    /// heating boundary + 0.01 in C_L), bank -1.2 rad, integrated once (RK4, 1 s) and expressed
    /// in s at the node times.
    fn simple_boundary_guess(&self) -> Guess {
        let cl = self.shuttle.cl_of_alpha_deg(20.0);
        let mut controls = ControlHistory::uniform(2, 2000.0, 40, |_, u| {
            u[0] = cl;
            u[1] = -1.2;
        });
        let law = |x: &State| [self.control_of_lift(x, cl, 0.1), -1.2];
        let mut x = [0.0; NX];
        self.initial_state(&[], &mut x);
        let mut xs = State::from(x);
        let (h, mut t) = (1.0, 0.0);
        let mut k = 0;
        let f = |x: &State| {
            let u = law(x);
            let mut d = [0.0; NX];
            self.dynamics(0.0, x.as_slice(), &u, 0, &mut d);
            State::from(d)
        };
        while k < controls.n_nodes() {
            if t >= controls.node_time(k) - 1e-9 || self.cutoff(t, xs.as_slice()) >= 0.0 {
                let u = law(&xs);
                controls.node_mut(k).copy_from_slice(&u);
                k += 1;
                continue;
            }
            let k1 = f(&xs);
            let k2 = f(&(xs + k1 * (0.5 * h)));
            let k3 = f(&(xs + k2 * (0.5 * h)));
            let k4 = f(&(xs + k3 * h));
            xs += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
            t += h;
        }
        Guess {
            controls,
            switches: vec![],
            params: vec![],
        }
    }

    /// The shooting refinement of a solution (cached by the solution's cost bits, since the
    /// report asks for it more than once).
    pub fn indirect(&self, sol: &Solution) -> crate::shuttle_shooting::ShootingResult {
        let key = sol.cost.to_bits();
        if let Some((k, r)) = self.indirect_cache.borrow().as_ref()
            && *k == key
        {
            return r.clone();
        }
        let r = crate::shuttle_shooting::refine(self, sol, &Default::default());
        *self.indirect_cache.borrow_mut() = Some((key, r.clone()));
        r
    }

    fn ctl(&self, x: &State, u: &[f64]) -> Control {
        Control::from([self.lift(x, u[0]).0, u[1], 0.0, 0.0, 0.0])
    }
}

/// Heating limits [BTU/ft^2/s] of the continuation from the unconstrained optimum (whose
/// largest heating rate is 167.3) towards the 70 BTU/ft^2/s limit.
pub const HEAT_CONTINUATION: [f64; 3] = [130.0, 100.0, 80.0];

/// Iterations per continuation step (the steps stop at this limit, not at the tolerances:
/// each only has to bring the next one's warm start close).
pub const CONTINUATION_ITERATIONS: usize = 150;

/// L-BFGS memory of the solves on the heating limit ([`SolverOptions::quasi_newton`]).
/// L-BFGS is what makes the boundary-arc solves converge (measured: from the extremal guess,
/// 106 iterations to the tolerances with memory 5; with steepest descent alone, not converged
/// after 3,000, the violation held near 1e-9 by the step control).
pub const QUASI_NEWTON: usize = 5;

/// Gradient iterations at the problem's own limit per round before the shooting refinement
/// is tried ([`ShuttleReentry::heating_pipeline`]).
pub const ROUND_ITERATIONS: usize = 100;

/// Rounds of (gradient iterations, shooting) before the pipeline gives up on shooting.
pub const ROUNDS: usize = 4;

/// Control-node spacing (s) of the guess sampled from the converged extremal: fine enough
/// that the gradient method's discrete optimum is close to the extremal (its latitude is
/// 30.625436 deg against the extremal's 30.625474; on the 50 s mesh of the continuation,
/// 30.619084).
pub const GUESS_SPACING_S: f64 = 10.0;

/// Iterations of the final solve at the problem's own limit ([`Benchmark::default_options`]);
/// it converges long before (about 110 iterations from the extremal guess).
pub const FINAL_ITERATIONS: usize = 3000;

/// The default-guess pipeline of the boundary-arc treatment
/// ([`ShuttleReentry::heating_pipeline`]).
#[derive(Debug, Clone)]
pub struct Pipeline {
    /// The continuation on the limit.
    pub continuation: Continuation,
    /// `(gradient iterations, theta_f [deg], shooting converged, Newton iterations)` of each
    /// round at the problem's own limit.
    pub rounds: Vec<(usize, f64, bool, usize)>,
    /// The last shooting (converged unless every round failed).
    pub extremal: Option<crate::shuttle_shooting::ShootingResult>,
    /// The guess for the final gradient solve: the extremal's controls every
    /// [`GUESS_SPACING_S`], or the last gradient iterate if no shooting converged.
    pub guess: Guess,
    /// Wall time, s.
    pub wall_s: f64,
}

/// A continuation on the heating limit (boundary-arc treatment).
#[derive(Debug, Clone)]
pub struct Continuation {
    /// The warm start for the problem's own limit.
    pub guess: Guess,
    /// `(limit [BTU/ft^2/s], theta_f [deg], iterations)` of each solve (the first is the
    /// unconstrained one, limit infinite).
    pub steps: Vec<(f64, f64, usize)>,
    /// Iterations over all steps.
    pub iterations: usize,
    /// Wall time over all steps \[s\].
    pub wall_s: f64,
}

/// The state at time `t` by linear interpolation of a solution's grid.
fn interpolate_state(sol: &Solution, t: f64, x: &mut [f64]) {
    let n = x.len();
    let ts = &sol.times;
    let b = ts
        .partition_point(|v| *v <= t)
        .clamp(1, ts.len().max(2) - 1);
    let (t0, t1) = (ts[b - 1], ts[b]);
    let a = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    for i in 0..n {
        x[i] = sol.states[(b - 1) * n + i] * (1.0 - a) + sol.states[b * n + i] * a;
    }
}

impl Problem for ShuttleReentry {
    fn n_states(&self) -> usize {
        NX
    }
    fn n_controls(&self) -> usize {
        2
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        let i = &self.shuttle.initial;
        let x = self.shuttle.state(
            i.h_ft,
            0.0,
            i.theta_deg.to_radians(),
            i.v_ft_s,
            i.gamma_deg.to_radians(),
            i.psi_deg.to_radians(),
        );
        x0.copy_from_slice(x.as_slice());
    }
    fn dynamics(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize, f: &mut [f64]) {
        let xs = State::from_column_slice(x);
        f.copy_from_slice(self.shuttle.model.rhs(&xs, &self.ctl(&xs, u)).as_slice());
    }
    fn dynamics_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        let xs = State::from_column_slice(x);
        let (cl, dcl_dx, dcl_du) = self.lift(&xs, u[0]);
        let c = Control::from([cl, u[1], 0.0, 0.0, 0.0]);
        let e = self.shuttle.model.eval(&xs, &c);
        for i in 0..NX {
            let f_cl = e.fu[(i, iu::CL)];
            for j in 0..NX {
                fx[i * NX + j] = e.fx[(i, j)] + f_cl * dcl_dx[j];
            }
            fu[i * 2] = f_cl * dcl_du;
            fu[i * 2 + 1] = e.fu[(i, iu::MU)];
        }
    }
    fn terminal_cost(&self, _t: f64, x: &[f64]) -> f64 {
        -x[4]
    }
    fn terminal_cost_gradient(&self, _t: f64, _x: &[f64], px: &mut [f64]) -> f64 {
        px[4] = -1.0;
        0.0
    }
    fn cutoff(&self, _t: f64, x: &[f64]) -> f64 {
        self.shuttle.final_.v_ft_s - x[0].hypot(x[3])
    }
    fn cutoff_gradient(&self, _t: f64, x: &[f64], ox: &mut [f64]) -> f64 {
        let v = x[0].hypot(x[3]);
        ox[0] = -x[0] / v;
        ox[3] = -x[3] / v;
        0.0
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        let f = &self.shuttle.final_;
        psi[0] = x[2] - self.shuttle.model.shape.r0_ft - f.h_ft;
        psi[1] = x[3].atan2(x[0]) - f.gamma_deg.to_radians();
    }
    fn constraints_jacobian(&self, _t: f64, x: &[f64], px: &mut [f64], _pt: &mut [f64]) {
        px[2] = 1.0;
        let v2 = x[0] * x[0] + x[3] * x[3];
        px[NX] = -x[3] / v2;
        px[NX + 3] = x[0] / v2;
    }
    fn hamiltonian_uu(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        l: &[f64],
        h: &mut [f64],
    ) -> bool {
        let xs = State::from_column_slice(x);
        let ls = State::from_column_slice(l);
        let g = self
            .shuttle
            .model
            .gradient_terms(&xs, &self.ctl(&xs, u), &ls);
        // d/du0 of C_L: 1, or 2 s with d2 C_L/ds2 = 2 (boundary arcs)
        let (_, _, d1) = self.lift(&xs, u[0]);
        let d2 = if self.heating == HeatingTreatment::BoundaryArc {
            2.0
        } else {
            0.0
        };
        h[0] = g.huu[(iu::CL, iu::CL)] * d1 * d1 + g.hu[iu::CL] * d2;
        h[1] = g.huu[(iu::CL, iu::MU)] * d1;
        h[2] = g.huu[(iu::MU, iu::CL)] * d1;
        h[3] = g.huu[(iu::MU, iu::MU)];
        true
    }
    fn n_inequalities(&self) -> usize {
        usize::from(self.heating == HeatingTreatment::Penalty)
    }
    fn inequalities(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize, c: &mut [f64]) {
        if self.heating == HeatingTreatment::Penalty {
            let xs = State::from_column_slice(x);
            c[0] = self.shuttle.heating.value(&self.shuttle.model, &xs, u[0]) / HEAT_SCALE;
        }
    }
    fn inequality_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        cx: &mut [f64],
        cu: &mut [f64],
    ) {
        if self.heating == HeatingTreatment::Penalty {
            let xs = State::from_column_slice(x);
            let (_, gx, gcl) = self
                .shuttle
                .heating
                .gradient(&self.shuttle.model, &xs, u[0]);
            for j in 0..NX {
                cx[j] = gx[j] / HEAT_SCALE;
            }
            cu[0] = gcl / HEAT_SCALE;
            cu[1] = 0.0;
        }
    }
    fn max_time(&self) -> f64 {
        4000.0
    }
    fn scales(&self) -> Scales {
        Scales {
            states: vec![1e4, 1.0, 1e5, 1e3, 1.0, 1.0, 1.0],
            controls: vec![0.3, 1.0],
            constraints: vec![1e3, 0.01],
            params: vec![],
            cost: 0.1,
            time: 2000.0,
        }
    }
    fn constraint_names(&self) -> Vec<String> {
        vec!["h_f_minus_80000_ft".into(), "gamma_f_plus_5_deg".into()]
    }
}

impl Benchmark for ShuttleReentry {
    fn name(&self) -> &'static str {
        match self.heating {
            HeatingTreatment::Off => "shuttle-reentry",
            HeatingTreatment::BoundaryArc => "shuttle-reentry-heating",
            HeatingTreatment::Penalty => "shuttle-reentry-heating-penalty",
        }
    }
    fn default_guess(&self) -> Guess {
        match self.heating {
            HeatingTreatment::BoundaryArc => self
                .heating_pipeline()
                .map(|c| c.guess)
                .unwrap_or_else(|_| self.simple_boundary_guess()),
            _ => {
                let cl = self.shuttle.cl_of_alpha_deg(20.0);
                Guess {
                    controls: ControlHistory::uniform(2, 2000.0, 40, |_, u| {
                        u[0] = cl;
                        u[1] = -1.2;
                    }),
                    switches: vec![],
                    params: vec![],
                }
            }
        }
    }
    fn guess_description(&self) -> &'static str {
        match self.heating {
            HeatingTreatment::BoundaryArc => {
                "continuation on the heating limit: the unconstrained problem from alpha = 20 deg, bank = -1.2 rad (40 intervals over 2000 s), then limits 130, 100, 80 BTU/ft^2/s, 150 L-BFGS iterations each, each warm-started from the previous solution (50 s mesh); then rounds of 100 iterations at the limit, each followed by indirect multiple shooting, until it converges; the guess is the converged extremal's controls every 10 s"
            }
            _ => {
                "alpha = 20 deg, bank = -1.2 rad throughout; 40 intervals over 2000 s, refined twice"
            }
        }
    }
    fn default_options(&self) -> SolverOptions {
        match self.heating {
            HeatingTreatment::BoundaryArc => SolverOptions {
                method: Method::Rk4 { max_step: 5.0 },
                max_iterations: FINAL_ITERATIONS,
                quasi_newton: QUASI_NEWTON,
                ..SolverOptions::default()
            },
            _ => SolverOptions {
                method: Method::Rk4 { max_step: 5.0 },
                refinements: 2,
                ..SolverOptions::default()
            },
        }
    }
    fn objective(&self, sol: &Solution) -> Vec<(&'static str, f64)> {
        let mut o = vec![("theta_f_deg", (-sol.cost).to_degrees())];
        if self.heating != HeatingTreatment::Off {
            o.push(("heat_rate_max_btu_ft2_s", self.max_heat_rate(sol)));
            o.push(("heat_rate_limit_btu_ft2_s", self.heat_limit()));
        }
        if self.heating == HeatingTreatment::BoundaryArc {
            let r = self.indirect(sol);
            o.push(("indirect_converged", f64::from(u8::from(r.converged))));
            o.push(("indirect_theta_f_deg", r.theta_f_deg));
            o.push(("indirect_t_f_s", r.t_f_s));
            o.push(("indirect_heat_rate_max_btu_ft2_s", r.heat_rate_max));
            o.push(("indirect_newton_iterations", r.iterations as f64));
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shuttle_max_crossrange_matches_betts() {
        let p = ShuttleReentry::betts().unwrap();
        let opts = p.default_options();
        let sol = hsv_tpbvp::solve(&p, p.default_guess(), &opts, &mut ());
        match sol {
            Ok(s) => {
                let th = (-s.cost).to_degrees();
                println!(
                    "shuttle: converged {} iterations {} theta_f {th:.6} deg t_f {:.3} s psi {:?} wall {:.2} s",
                    s.converged, s.iterations, s.final_time, s.constraints, s.wall_s
                );
                assert!(s.converged);
                assert!((th - 34.1412).abs() < 0.05, "{th}");
                assert!((s.final_time - 2008.59).abs() < 1.0, "{}", s.final_time);
            }
            Err(e) => panic!("{e}"),
        }
    }

    /// The heating-limited case, boundary-arc treatment, as `hsv solve --problem
    /// shuttle-reentry-heating` runs it: the default guess (continuation on the limit, rounds
    /// of gradient iterations and indirect multiple shooting until the shooting converges, the
    /// extremal's controls on a 10 s mesh), the final gradient solve to the solver's own
    /// tolerances, then the indirect refinement of that solution. About 8 s of wall time on
    /// the shared 2-core machine (measured at load average 10).
    #[test]
    fn shuttle_heating_limited_boundary_arc_matches_betts() {
        let p = ShuttleReentry::betts_heating_limited().unwrap();
        let t0 = std::time::Instant::now();
        let pl = p.heating_pipeline().unwrap();
        let t_guess = t0.elapsed().as_secs_f64();
        println!(
            "continuation {:?}; rounds {:?}; pipeline {t_guess:.1} s",
            pl.continuation.steps, pl.rounds
        );
        let ex = pl.extremal.as_ref().unwrap();
        assert!(ex.converged, "{ex:?}");
        let s = hsv_tpbvp::solve(&p, pl.guess, &p.default_options(), &mut ()).unwrap();
        let th = (-s.cost).to_degrees();
        let qmax = p.max_heat_rate(&s);
        let r = p.indirect(&s);
        println!(
            "gradient: converged {} iterations {} theta_f {th:.6} deg t_f {:.3} s qmax {qmax:.4} psi {:?} optimality {:.2e} wall {:.1} s",
            s.converged, s.iterations, s.final_time, s.constraints, s.optimality, s.wall_s
        );
        println!("indirect: {r:?}");
        let amin = (0..s.times.len())
            .map(|b| {
                p.alpha_deg(
                    &s.states[b * NX..(b + 1) * NX],
                    &s.control_values[b * 2..b * 2 + 2],
                )
            })
            .fold(f64::INFINITY, f64::min);
        println!(
            "total {:.1} s; smallest alpha {amin:.3} deg",
            t0.elapsed().as_secs_f64()
        );
        // the gradient solution: converged to the solver's default tolerances, within
        // 0.05 deg, the limit held exactly by construction
        assert!(s.converged);
        assert!((th - 30.6255).abs() < 0.05, "{th}");
        assert!((s.final_time - 2198.67).abs() < 1.0, "{}", s.final_time);
        assert!(qmax <= 70.0 * (1.0 + 1e-9) && qmax > 69.9, "{qmax}");
        assert!(amin > 0.0, "{amin}");
        // the refinement converges, agrees, and meets Betts' latitude and final time
        assert!(r.converged, "{r:?}");
        assert!((r.theta_f_deg - th).abs() < 1e-3);
        assert!((r.theta_f_deg - 30.6255).abs() < 0.005, "{}", r.theta_f_deg);
        assert!((r.t_f_s - 2198.67).abs() < 0.5, "{}", r.t_f_s);
        assert!(r.heat_rate_max <= 70.0 * (1.0 + 1e-9) && r.heat_rate_max > 69.99);
        assert!(
            r.psi[0].abs() < 1e-3 && r.psi[1].abs() < 1e-9,
            "{:?}",
            r.psi
        );
    }

    /// The penalty treatment (Eq V.9) for comparison. Slow (about 75 s on the 2-core machine:
    /// 20,000 steepest-descent iterations) and it ends at the iteration limit, not at the
    /// tolerances: run with `--ignored`. Last measured: theta_f = 30.6324 deg (Betts 30.6255),
    /// t_f = 2200.05 s (Betts 2198.67).
    #[test]
    #[ignore = "about 75 s and stops at the iteration limit; run with --ignored"]
    fn shuttle_heating_limited_penalty_near_betts() {
        let multipliers = std::env::var_os("SHUTTLE_MULTIPLIERS").is_some();
        // warm start from the unconstrained optimum
        let p0 = ShuttleReentry::betts().unwrap();
        let s0 = hsv_tpbvp::solve(&p0, p0.default_guess(), &p0.default_options(), &mut ()).unwrap();
        let p = ShuttleReentry::betts_heating_penalty().unwrap();
        let mut opts = p.default_options();
        opts.refinements = 0;
        opts.max_iterations = 20000;
        opts.penalty = hsv_tpbvp::PenaltySchedule {
            initial_gain: 1e-3,
            factor: 10.0,
            max_gain: 1e6,
            tol: 1e-3,
            multipliers,
            ..Default::default()
        };
        let guess = Guess {
            controls: s0.controls.clone(),
            switches: vec![],
            params: vec![],
        };
        let sol = hsv_tpbvp::solve(&p, guess, &opts, &mut ());
        match sol {
            Ok(s) => {
                let th = (-s.cost).to_degrees();
                println!(
                    "shuttle heating (penalty): converged {} iterations {} theta_f {th:.4} deg t_f {:.2} s qmax {:.3} psi {:?} wall {:.1} s",
                    s.converged,
                    s.iterations,
                    s.final_time,
                    p.max_heat_rate(&s),
                    s.constraints,
                    s.wall_s
                );
                assert!((th - 30.6255).abs() < 0.05, "{th}");
            }
            Err(e) => panic!("{e}"),
        }
    }
}
