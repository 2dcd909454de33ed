//! Zermelo's problem (Betts, 3rd ed., example 10.148): states x, y; control
//! theta (heading, rad); boat speed V = 1; current c y along x with c = -1.
//!
//! ```text
//! xdot = V cos(theta) + c y,  ydot = V sin(theta)
//! ```
//!
//! From (3.5, -1.8) to (0, 0); minimise t_f. Neither coordinate is monotone
//! along the optimal path, so the free final time is handled by time scaling:
//! with s = t / T in [0, 1] and T the third state, set by the one static
//! parameter p = T through x(0) = (3.5, -1.8, p), the dynamics are
//! dx/ds = T f, dT/ds = 0, the cutoff is Omega = s - 1, the cost is
//! phi = T, and Psi = (x, y). The parameter gradient is lambda_T(0)
//! (`Problem::initial_state_jacobian`). Optimum t_f = 5.26493205.

use hsv_tpbvp::{ControlHistory, Guess, Method, Problem, Scales, Solution, SolverOptions};
use num_dual::DualNum;

use crate::Benchmark;

/// Zermelo's problem in time-scaled form.
#[derive(Debug, Clone, PartialEq)]
pub struct Zermelo {
    /// Boat speed V.
    pub speed: f64,
    /// Current gradient c.
    pub c: f64,
    /// Start point.
    pub start: [f64; 2],
}

impl Default for Zermelo {
    fn default() -> Self {
        Zermelo {
            speed: 1.0,
            c: -1.0,
            start: [3.5, -1.8],
        }
    }
}

impl Zermelo {
    /// Generic right-hand side in scaled time (x, y, T).
    pub fn rhs<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D]) -> [D; 3] {
        let (s, c) = u[0].sin_cos();
        let t = x[2];
        [
            t * (c * self.speed + x[1] * self.c),
            t * s * self.speed,
            D::from(0.0),
        ]
    }
}

impl Problem for Zermelo {
    fn n_states(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn n_params(&self) -> usize {
        1
    }
    fn initial_state(&self, p: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(&[self.start[0], self.start[1], p[0]]);
    }
    fn initial_state_jacobian(&self, _p: &[f64], x0p: &mut [f64]) {
        x0p[2] = 1.0;
    }
    fn dynamics(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize, f: &mut [f64]) {
        f.copy_from_slice(&self.rhs(x, u));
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
        let (s, c) = u[0].sin_cos();
        let t = x[2];
        fx[1] = t * self.c;
        fx[2] = c * self.speed + x[1] * self.c;
        fx[5] = s * self.speed;
        fu[0] = -t * s * self.speed;
        fu[1] = t * c * self.speed;
    }
    fn terminal_cost(&self, _t: f64, x: &[f64]) -> f64 {
        x[2]
    }
    fn terminal_cost_gradient(&self, _t: f64, _x: &[f64], px: &mut [f64]) -> f64 {
        px[2] = 1.0;
        0.0
    }
    fn cutoff(&self, t: f64, _x: &[f64]) -> f64 {
        t - 1.0
    }
    fn cutoff_gradient(&self, _t: f64, _x: &[f64], _ox: &mut [f64]) -> f64 {
        1.0
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        psi[0] = x[0];
        psi[1] = x[1];
    }
    fn constraints_jacobian(&self, _t: f64, _x: &[f64], px: &mut [f64], _pt: &mut [f64]) {
        px[0] = 1.0;
        px[4] = 1.0;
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
        let (s, c) = u[0].sin_cos();
        let t = x[2];
        h[0] = -l[0] * t * c * self.speed - l[1] * t * s * self.speed;
        true
    }
    fn control_period(&self, _i: usize) -> Option<f64> {
        Some(std::f64::consts::TAU)
    }
    fn max_time(&self) -> f64 {
        2.0
    }
    fn scales(&self) -> Scales {
        Scales {
            states: vec![1.0, 1.0, 5.0],
            controls: vec![1.0],
            constraints: vec![1.0, 1.0],
            params: vec![5.0],
            cost: 5.0,
            time: 1.0,
        }
    }
    fn constraint_names(&self) -> Vec<String> {
        vec!["x".into(), "y".into()]
    }
}

impl Benchmark for Zermelo {
    fn name(&self) -> &'static str {
        "zermelo"
    }
    fn default_guess(&self) -> Guess {
        Guess {
            controls: ControlHistory::uniform(1, 1.0, 40, |s, u| u[0] = 1.75 + 1.5 * s),
            switches: vec![],
            params: vec![6.0],
        }
    }
    fn guess_description(&self) -> &'static str {
        "heading sweeping linearly from 100 to 186 deg, t_f = 6 (20% long; misses the origin); 40 intervals in scaled time, refined twice"
    }
    fn default_options(&self) -> SolverOptions {
        SolverOptions {
            method: Method::Rk4 {
                max_step: f64::INFINITY,
            },
            refinements: 2,
            ..SolverOptions::default()
        }
    }
    fn objective(&self, sol: &Solution) -> Vec<(&'static str, f64)> {
        vec![("t_f", sol.params[0])]
    }
    fn final_time(&self, sol: &Solution) -> f64 {
        sol.params[0]
    }
}
