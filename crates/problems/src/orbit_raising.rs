//! Maximum-radius orbit transfer in fixed time (Bryson & Ho, section 2.5),
//! canonical units, mu = 1. States r, theta, u (radial velocity), v
//! (tangential velocity); control phi (thrust angle from the local
//! horizontal, rad); T = 0.1405; m(t) = 1 - 0.0749 t; t_f = 3.32.
//!
//! ```text
//! rdot = u,  thetadot = v / r,
//! udot = v^2 / r - mu / r^2 + T sin(phi) / m(t),
//! vdot = -u v / r + T cos(phi) / m(t)
//! ```
//!
//! From (1, 0, 0, 1) to u(t_f) = 0, v(t_f) = sqrt(mu / r(t_f)); maximise
//! r(t_f) (phi = -r). Cutoff Omega = t - t_f. Optimum r_f = 1.5252777.

use hsv_tpbvp::{ControlHistory, Guess, Method, Problem, Scales, Solution, SolverOptions};
use num_dual::DualNum;

use crate::Benchmark;

/// The orbit-raising problem.
#[derive(Debug, Clone, PartialEq)]
pub struct OrbitRaising {
    /// Thrust.
    pub thrust: f64,
    /// Mass flow rate.
    pub mdot: f64,
    /// Final time.
    pub t_f: f64,
    /// Gravitational parameter.
    pub mu: f64,
}

impl Default for OrbitRaising {
    fn default() -> Self {
        OrbitRaising {
            thrust: 0.1405,
            mdot: 0.0749,
            t_f: 3.32,
            mu: 1.0,
        }
    }
}

impl OrbitRaising {
    /// Generic right-hand side.
    pub fn rhs<D: DualNum<Primitive = f64> + Copy>(&self, t: D, x: &[D], u: &[D]) -> [D; 4] {
        let (r, uu, v) = (x[0], x[2], x[3]);
        let (s, c) = u[0].sin_cos();
        let a = (-t * self.mdot + 1.0).recip() * self.thrust;
        [
            uu,
            v / r,
            v * v / r - (r * r).recip() * self.mu + a * s,
            -uu * v / r + a * c,
        ]
    }
}

impl Problem for OrbitRaising {
    fn n_states(&self) -> usize {
        4
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
    }
    fn dynamics(&self, t: f64, x: &[f64], u: &[f64], _phase: usize, f: &mut [f64]) {
        f.copy_from_slice(&self.rhs(t, x, u));
    }
    fn dynamics_jacobians(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        let (r, uu, v) = (x[0], x[2], x[3]);
        let (s, c) = u[0].sin_cos();
        let a = self.thrust / (1.0 - self.mdot * t);
        // row 0: rdot = u
        fx[2] = 1.0;
        // row 1: thetadot = v / r
        fx[4] = -v / (r * r);
        fx[7] = 1.0 / r;
        // row 2: udot
        fx[8] = -v * v / (r * r) + 2.0 * self.mu / (r * r * r);
        fx[11] = 2.0 * v / r;
        // row 3: vdot
        fx[12] = uu * v / (r * r);
        fx[14] = -v / r;
        fx[15] = -uu / r;
        fu[2] = a * c;
        fu[3] = -a * s;
    }
    fn terminal_cost(&self, _t: f64, x: &[f64]) -> f64 {
        -x[0]
    }
    fn terminal_cost_gradient(&self, _t: f64, _x: &[f64], px: &mut [f64]) -> f64 {
        px[0] = -1.0;
        0.0
    }
    fn cutoff(&self, t: f64, _x: &[f64]) -> f64 {
        t - self.t_f
    }
    fn cutoff_gradient(&self, _t: f64, _x: &[f64], _ox: &mut [f64]) -> f64 {
        1.0
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        psi[0] = x[2];
        psi[1] = x[3] - (self.mu / x[0]).sqrt();
    }
    fn constraints_jacobian(&self, _t: f64, x: &[f64], px: &mut [f64], _pt: &mut [f64]) {
        px[2] = 1.0;
        px[4] = 0.5 * self.mu.sqrt() * x[0].powf(-1.5);
        px[7] = 1.0;
    }
    fn hamiltonian_uu(
        &self,
        t: f64,
        _x: &[f64],
        u: &[f64],
        _phase: usize,
        l: &[f64],
        h: &mut [f64],
    ) -> bool {
        let (s, c) = u[0].sin_cos();
        let a = self.thrust / (1.0 - self.mdot * t);
        h[0] = -l[2] * a * s - l[3] * a * c;
        true
    }
    fn control_period(&self, _i: usize) -> Option<f64> {
        Some(std::f64::consts::TAU)
    }
    fn max_time(&self) -> f64 {
        2.0 * self.t_f
    }
    fn scales(&self) -> Scales {
        Scales {
            states: vec![1.0, 1.0, 0.1, 1.0],
            controls: vec![1.0],
            constraints: vec![0.1, 0.1],
            params: vec![],
            cost: 1.5,
            time: self.t_f,
        }
    }
    fn constraint_names(&self) -> Vec<String> {
        vec!["u_f".into(), "v_f_minus_circular".into()]
    }
}

impl Benchmark for OrbitRaising {
    fn name(&self) -> &'static str {
        "orbit-raising"
    }
    fn default_guess(&self) -> Guess {
        Guess {
            controls: ControlHistory::uniform(1, self.t_f, 40, |_, u| u[0] = 0.0),
            switches: vec![],
            params: vec![],
        }
    }
    fn guess_description(&self) -> &'static str {
        "tangential thrust phi = 0 throughout (terminal conditions violated); 40 intervals, refined twice"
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
        vec![("r_f", -sol.cost)]
    }
}
