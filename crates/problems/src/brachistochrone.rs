//! Brachistochrone, dymos form: states x, y, v (m, m, m/s); control theta
//! (rad, from the vertical); g = 9.80665 m/s^2.
//!
//! ```text
//! xdot = v sin(theta),  ydot = -v cos(theta),  vdot = g cos(theta)
//! ```
//!
//! From (0, 10, 0) to x = 10, y = 5; minimise t_f (J = integral of 1 dt).
//! The free final time is the cutoff Omega = x - 10 (Eq V.40); the remaining
//! condition is Psi = y - 5 (Eq V.44). Optimum t_f = 1.8016031 s.

use hsv_tpbvp::{ControlHistory, Guess, Method, Problem, Scales, Solution, SolverOptions};
use num_dual::DualNum;

use crate::Benchmark;

/// The brachistochrone problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Brachistochrone {
    /// Gravity, m/s^2.
    pub g: f64,
    /// Target x, m.
    pub x_f: f64,
    /// Target y, m.
    pub y_f: f64,
    /// Initial y, m.
    pub y_0: f64,
}

impl Default for Brachistochrone {
    fn default() -> Self {
        Brachistochrone {
            g: 9.80665,
            x_f: 10.0,
            y_f: 5.0,
            y_0: 10.0,
        }
    }
}

impl Brachistochrone {
    /// Generic right-hand side (used with f64 and with dual numbers).
    pub fn rhs<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D]) -> [D; 3] {
        let (s, c) = u[0].sin_cos();
        [x[2] * s, -x[2] * c, c * self.g]
    }
}

impl Problem for Brachistochrone {
    fn n_states(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn n_constraints(&self) -> usize {
        1
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(&[0.0, self.y_0, 0.0]);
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
        let v = x[2];
        fx[2] = s; // dxdot/dv
        fx[5] = -c; // dydot/dv
        fu[0] = v * c;
        fu[1] = v * s;
        fu[2] = -self.g * s;
    }
    fn running_cost(&self, _t: f64, _x: &[f64], _u: &[f64], _phase: usize) -> f64 {
        1.0
    }
    fn cutoff(&self, _t: f64, x: &[f64]) -> f64 {
        x[0] - self.x_f
    }
    fn cutoff_gradient(&self, _t: f64, _x: &[f64], ox: &mut [f64]) -> f64 {
        ox[0] = 1.0;
        0.0
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        psi[0] = x[1] - self.y_f;
    }
    fn constraints_jacobian(&self, _t: f64, _x: &[f64], px: &mut [f64], _pt: &mut [f64]) {
        px[1] = 1.0;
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
        let v = x[2];
        h[0] = -l[0] * v * s + l[1] * v * c - l[2] * self.g * c;
        true
    }
    fn max_time(&self) -> f64 {
        20.0
    }
    fn scales(&self) -> Scales {
        Scales {
            states: vec![10.0, 10.0, 10.0],
            controls: vec![1.0],
            constraints: vec![1.0],
            params: vec![],
            cost: 2.0,
            time: 2.0,
        }
    }
    fn constraint_names(&self) -> Vec<String> {
        vec!["y_minus_5_m".into()]
    }
}

impl Benchmark for Brachistochrone {
    fn name(&self) -> &'static str {
        "brachistochrone"
    }
    fn default_guess(&self) -> Guess {
        // straight chute from (0, 10) to (10, 5): tan(theta) = 10 / 5
        let theta = (self.x_f / (self.y_0 - self.y_f)).atan();
        let len = (self.x_f.powi(2) + (self.y_0 - self.y_f).powi(2)).sqrt();
        let t_line = (2.0 * len / (self.g * theta.cos())).sqrt();
        Guess {
            controls: ControlHistory::uniform(1, t_line, 40, |_, u| u[0] = theta),
            switches: vec![],
            params: vec![],
        }
    }
    fn guess_description(&self) -> &'static str {
        "straight chute: constant theta = atan(2) = 63.4 deg, t_f = 2.258 s (feasible, 25% above the optimum); 40 control intervals, refined twice"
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
        vec![("t_f_s", sol.final_time)]
    }
}
