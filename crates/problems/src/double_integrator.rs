//! Switch times alone: double integrator x'' = u with u = +1, 0, -1 on three
//! phases separated by t_s1 <= t_s2; from rest at x = 0 to rest at x = 1 at
//! t = 3 (cutoff Omega = t - 3); minimise the fuel t_s1 + (3 - t_s2), written
//! as the running cost L = |u| of each phase. No continuous control (m = 0):
//! only the switch-time corrections of Eq V.55 act. Optimum
//! t_s1 = (3 - sqrt 5)/2, t_s2 = (3 + sqrt 5)/2.

use hsv_tpbvp::{ControlHistory, Guess, Method, Problem, Scales, Solution, SolverOptions};

use crate::Benchmark;

/// The double-integrator switch-time problem.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DoubleIntegratorSwitch;

const T_F: f64 = 3.0;

fn accel(phase: usize) -> f64 {
    match phase {
        0 => 1.0,
        1 => 0.0,
        _ => -1.0,
    }
}

impl Problem for DoubleIntegratorSwitch {
    fn n_states(&self) -> usize {
        2
    }
    fn n_controls(&self) -> usize {
        0
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn n_switches(&self) -> usize {
        2
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        x0.fill(0.0);
    }
    fn dynamics(&self, _t: f64, x: &[f64], _u: &[f64], phase: usize, f: &mut [f64]) {
        f[0] = x[1];
        f[1] = accel(phase);
    }
    fn dynamics_jacobians(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _phase: usize,
        fx: &mut [f64],
        _fu: &mut [f64],
    ) {
        fx[1] = 1.0;
    }
    fn running_cost(&self, _t: f64, _x: &[f64], _u: &[f64], phase: usize) -> f64 {
        accel(phase).abs()
    }
    fn cutoff(&self, t: f64, _x: &[f64]) -> f64 {
        t - T_F
    }
    fn cutoff_gradient(&self, _t: f64, _x: &[f64], _ox: &mut [f64]) -> f64 {
        1.0
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        psi[0] = x[0] - 1.0;
        psi[1] = x[1];
    }
    fn constraints_jacobian(&self, _t: f64, _x: &[f64], px: &mut [f64], _pt: &mut [f64]) {
        px[0] = 1.0;
        px[3] = 1.0;
    }
    fn max_time(&self) -> f64 {
        2.0 * T_F
    }
    fn scales(&self) -> Scales {
        Scales {
            states: vec![1.0, 1.0],
            controls: vec![],
            constraints: vec![1.0, 1.0],
            params: vec![1.0, 1.0],
            cost: 1.0,
            time: T_F,
        }
    }
    fn constraint_names(&self) -> Vec<String> {
        vec!["x_minus_1".into(), "v".into()]
    }
}

impl Benchmark for DoubleIntegratorSwitch {
    fn name(&self) -> &'static str {
        "double-integrator-switch"
    }
    fn default_guess(&self) -> Guess {
        Guess {
            controls: ControlHistory::uniform(0, T_F, 6, |_, _| {}),
            switches: vec![1.0, 2.0],
            params: vec![],
        }
    }
    fn guess_description(&self) -> &'static str {
        "t_s1 = 1, t_s2 = 2 (fuel 2, x(3) = 2 instead of 1); 6 integration intervals (RK4 is exact for this polynomial motion)"
    }
    fn default_options(&self) -> SolverOptions {
        SolverOptions {
            method: Method::Rk4 {
                max_step: f64::INFINITY,
            },
            initial_trust: 0.5,
            ..SolverOptions::default()
        }
    }
    fn objective(&self, sol: &Solution) -> Vec<(&'static str, f64)> {
        vec![
            ("fuel", sol.cost),
            ("t_s1", sol.switches[0]),
            ("t_s2", sol.switches[1]),
        ]
    }
}
