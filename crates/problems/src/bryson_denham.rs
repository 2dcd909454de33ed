//! A state inequality: the Bryson-Denham problem (Bryson, Denham & Dreyfus
//! 1963; Bryson & Ho 1975, section 3.11). x'' = u, x(0) = x(1) = 0,
//! x'(0) = 1, x'(1) = -1; minimise the integral of u^2/2 subject to the
//! second-order state inequality x <= l. Unconstrained optimum u = -2,
//! x = t - t^2 (max 1/4), J = 2. For l <= 1/6 the optimum has a boundary arc
//! x = l on [3l, 1 - 3l] with u = -(2/(3l))(1 - t/(3l)) before it (and its
//! mirror image after), so J = 2 * (1/2)(2/(3l))^2 (3l)/3 = 4/(9 l); at the
//! default l = 1/9, J = 4.
//!
//! The inequality `c = (x - l)/l <= 0` is a path inequality of the solver
//! (Eq V.9); by default it is enforced by the method of multipliers
//! (`PenaltySchedule::multipliers`, `hsv_tpbvp::penalty`), which converges
//! here where the growing exterior penalty alone stalls (measured in
//! `tests/optima.rs`).

use hsv_tpbvp::{ControlHistory, Guess, Method, PenaltySchedule, Problem, Solution, SolverOptions};

use crate::Benchmark;

/// The Bryson-Denham problem with its bound `l` (<= 1/6 for a boundary arc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrysonDenham {
    /// Bound l on x.
    pub l: f64,
    /// Enforce x <= l by the method of multipliers (true) or by the growing
    /// exterior penalty of Eq V.9 alone (false).
    pub multipliers: bool,
}

impl Default for BrysonDenham {
    fn default() -> Self {
        BrysonDenham {
            l: 1.0 / 9.0,
            multipliers: true,
        }
    }
}

impl BrysonDenham {
    /// The optimal cost 4/(9 l) (valid for l <= 1/6).
    pub fn optimal_cost(&self) -> f64 {
        4.0 / (9.0 * self.l)
    }
}

impl Problem for BrysonDenham {
    fn n_states(&self) -> usize {
        2
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn n_inequalities(&self) -> usize {
        1
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        x0[0] = 0.0;
        x0[1] = 1.0;
    }
    fn dynamics(&self, _t: f64, x: &[f64], u: &[f64], _ph: usize, f: &mut [f64]) {
        f[0] = x[1];
        f[1] = u[0];
    }
    fn dynamics_jacobians(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _ph: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        fx[1] = 1.0;
        fu[1] = 1.0;
    }
    fn running_cost(&self, _t: f64, _x: &[f64], u: &[f64], _ph: usize) -> f64 {
        0.5 * u[0] * u[0]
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
        lu[0] = u[0];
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
    fn inequalities(&self, _t: f64, x: &[f64], _u: &[f64], _ph: usize, c: &mut [f64]) {
        c[0] = (x[0] - self.l) / self.l;
    }
    fn inequality_jacobians(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _ph: usize,
        cx: &mut [f64],
        _cu: &mut [f64],
    ) {
        cx[0] = 1.0 / self.l;
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        psi[0] = x[0];
        psi[1] = x[1] + 1.0;
    }
    fn constraints_jacobian(&self, _t: f64, _x: &[f64], px: &mut [f64], _pt: &mut [f64]) {
        px[0] = 1.0;
        px[3] = 1.0;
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
    fn constraint_names(&self) -> Vec<String> {
        vec!["x".into(), "v_plus_1".into()]
    }
}

impl Benchmark for BrysonDenham {
    fn name(&self) -> &'static str {
        if self.multipliers {
            "bryson-denham"
        } else {
            "bryson-denham-penalty"
        }
    }
    fn default_guess(&self) -> Guess {
        Guess {
            controls: ControlHistory::uniform(1, 1.0, 90, |_, u| u[0] = -2.0),
            switches: vec![],
            params: vec![],
        }
    }
    fn guess_description(&self) -> &'static str {
        "the unconstrained optimum u = -2 (x up to 1/4, violating x <= 1/9 by 125 %); 90 intervals"
    }
    fn default_options(&self) -> SolverOptions {
        SolverOptions {
            method: Method::default(),
            tol_optimality: 1e-7,
            tol_constraints: 1e-9,
            max_iterations: 20_000,
            penalty: PenaltySchedule {
                multipliers: self.multipliers,
                tol: 1e-3,
                ..PenaltySchedule::default()
            },
            ..SolverOptions::default()
        }
    }
    fn objective(&self, sol: &Solution) -> Vec<(&'static str, f64)> {
        let x_max = sol
            .states
            .chunks(2)
            .fold(f64::NEG_INFINITY, |a, s| a.max(s[0]));
        vec![("J", sol.cost), ("x_max_over_l", x_max / self.l)]
    }
}
