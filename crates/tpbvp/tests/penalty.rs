//! The inequality penalty of Eq V.9 and its gain schedule on a problem with
//! a known constrained optimum: minimise the integral of u^2/2 - u over
//! [0, 1] for x' = u with u <= 0.5. Unconstrained optimum u = 1; with the
//! bound u = 0.5 and J = -0.375. With gain K the penalised optimum is
//! u = (1 + K)/(1 + 2K), so reaching the violation tolerance needs the
//! schedule to raise K by several decades.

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
    let u_max = sol
        .control_values
        .iter()
        .fold(f64::NEG_INFINITY, |a, v| a.max(*v));
    let u_min = sol
        .control_values
        .iter()
        .fold(f64::INFINITY, |a, v| a.min(*v));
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
