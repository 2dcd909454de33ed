//! The inequality penalty of Eq V.9 and its gain schedule on a problem with
//! a known constrained optimum: minimise the integral of u^2/2 - u over
//! [0, 1] for x' = u with u <= 0.5. Unconstrained optimum u = 1; with the
//! bound u = 0.5 and J = -0.375. With gain K the penalised optimum is
//! u = (1 + K)/(1 + 2K), so reaching the violation tolerance needs the
//! schedule to raise K by several decades. The method of multipliers
//! (`PenaltySchedule::multipliers`) on the same bound follows; on a state
//! inequality (Bryson-Denham) it is in `crates/problems/tests/optima.rs`.

use hsv_tpbvp::{ControlHistory, Guess, IterationRecord, Problem, SolverOptions, solve};

struct Bounded;

impl Problem for Bounded {
    fn n_states(&self) -> usize {
        1
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn n_constraints(&self) -> usize {
        0
    }
    fn n_inequalities(&self) -> usize {
        1
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        x0[0] = 0.0;
    }
    fn dynamics(&self, _t: f64, _x: &[f64], u: &[f64], _ph: usize, f: &mut [f64]) {
        f[0] = u[0];
    }
    fn dynamics_jacobians(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _ph: usize,
        _fx: &mut [f64],
        fu: &mut [f64],
    ) {
        fu[0] = 1.0;
    }
    fn running_cost(&self, _t: f64, _x: &[f64], u: &[f64], _ph: usize) -> f64 {
        0.5 * u[0] * u[0] - u[0]
    }
    fn running_cost_gradients(
        &self,
        _t: f64,
        _x: &[f64],
        u: &[f64],
        _ph: usize,
        _lx: &mut [f64],
        lu: &mut [f64],
    ) {
        lu[0] = u[0] - 1.0;
    }
    fn hamiltonian_uu(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _ph: usize,
        _l: &[f64],
        h: &mut [f64],
    ) -> bool {
        h[0] = 1.0;
        true
    }
    fn inequalities(&self, _t: f64, _x: &[f64], u: &[f64], _ph: usize, c: &mut [f64]) {
        c[0] = u[0] - 0.5;
    }
    fn inequality_jacobians(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _ph: usize,
        _cx: &mut [f64],
        cu: &mut [f64],
    ) {
        cu[0] = 1.0;
    }
    fn cutoff(&self, t: f64, _x: &[f64]) -> f64 {
        t - 1.0
    }
    fn cutoff_gradient(&self, _t: f64, _x: &[f64], _ox: &mut [f64]) -> f64 {
        1.0
    }
    fn max_time(&self) -> f64 {
        2.0
    }
}

#[test]
fn penalty_schedule_reaches_the_bound() {
    let guess = Guess {
        controls: ControlHistory::uniform(1, 1.0, 20, |_, u| u[0] = 0.0),
        switches: vec![],
        params: vec![],
    };
    let mut costs = Vec::new();
    let mut obs = |r: &IterationRecord| {
        if std::env::var_os("PEN_DEBUG").is_some() {
            eprintln!(
                "{} J {:.12} opt {:.3e} alpha {:.3e} trust {:.3e} rej {}",
                r.iteration, r.cost, r.optimality, r.alpha, r.trust, r.rejections
            );
        }
        costs.push(r.cost)
    };
    let opts = SolverOptions {
        tol_optimality: 1e-10,
        ..SolverOptions::default()
    };
    let sol = match solve(&Bounded, guess, &opts, &mut obs) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    // each gain raise makes the cost jump up (the penalised optimum moves
    // towards the bound); the violation reached below requires K >= 2.5e5
    let jumps = costs.windows(2).filter(|w| w[1] > w[0] + 1e-9).count();
    eprintln!("{jumps} cost increases (gain raises)");
    assert!(jumps >= 4, "{jumps} gain raises");
    let (u_min, u_max) = control_range(&sol);
    eprintln!(
        "u in [{u_min}, {u_max}], J = {}, iterations {}",
        sol.cost, sol.iterations
    );
    assert!(
        sol.converged,
        "not converged: optimality {:e}",
        sol.optimality
    );
    // violation tolerance 1e-6 in c = u - 0.5
    assert!(
        u_max - 0.5 <= 1.0e-6 && u_max - 0.5 > 0.0,
        "u_max = {u_max}"
    );
    assert!((u_min - 0.5).abs() < 1e-5, "u_min = {u_min}");
    assert!((sol.cost + 0.375).abs() < 1e-5, "J = {}", sol.cost);
}

/// Smallest and largest control node value.
fn control_range(sol: &hsv_tpbvp::Solution) -> (f64, f64) {
    sol.control_values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        })
}

fn bounded_guess() -> Guess {
    Guess {
        controls: ControlHistory::uniform(1, 1.0, 20, |_, u| u[0] = 0.0),
        switches: vec![],
        params: vec![],
    }
}

/// The method of multipliers (`PenaltySchedule::multipliers`) on the same
/// control bound: at gain 1 the shifts converge geometrically (the residual
/// falls 3x per update) to the bound's multiplier (mu = 0.5 = 2 K s,
/// s = 0.25); measured, 10 updates at gain 1 and one raise to 10 at the end
/// (an update the iterate had no step to follow), 15 iterations, J within
/// 2e-12 of -0.375 (the growing penalty: 6 raises to K = 1e6, J 6e-8 off).
#[test]
fn multipliers_reach_the_bound() {
    let opts = SolverOptions {
        tol_optimality: 1e-10,
        penalty: hsv_tpbvp::PenaltySchedule {
            multipliers: true,
            ..Default::default()
        },
        ..SolverOptions::default()
    };
    let sol = match solve(&Bounded, bounded_guess(), &opts, &mut ()) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let (u_min, u_max) = control_range(&sol);
    eprintln!(
        "multipliers: u in [{u_min}, {u_max}], J = {}, iterations {}",
        sol.cost, sol.iterations
    );
    assert!(sol.converged, "optimality {:e}", sol.optimality);
    assert!(u_max - 0.5 <= 1.0e-6, "u_max = {u_max}");
    assert!((u_min - 0.5).abs() < 1e-6, "u_min = {u_min}");
    // J reported with the augmented term K [max(0, c + s)^2 - s^2]: at the
    // solution c = 0 on the whole interval, so the term is 0 and J is the cost
    assert!((sol.cost + 0.375).abs() < 1e-6, "J = {}", sol.cost);
}
