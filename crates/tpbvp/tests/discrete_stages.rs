//! The exact discrete RK4 adjoint rebuilds the stage states from the stage
//! derivatives the forward sweep recorded (`Sweep::stages`) instead of
//! evaluating f again. Both paths must give the same node gradients and
//! costates bit for bit, the recorded one with fewer f evaluations.

use hsv_tpbvp::{ControlHistory, Method, Problem, Sweep};

/// Brachistochrone with drag-like damping: x = (x, y, v), u = path angle.
struct Brach;

impl Problem for Brach {
    fn n_states(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn n_constraints(&self) -> usize {
        1
    }
    fn n_inequalities(&self) -> usize {
        1
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(&[0.0, 10.0, 0.1]);
    }
    fn dynamics(&self, _t: f64, x: &[f64], u: &[f64], _ph: usize, f: &mut [f64]) {
        let (s, c) = u[0].sin_cos();
        f[0] = x[2] * s;
        f[1] = -x[2] * c;
        f[2] = 9.8 * c - 0.01 * x[2] * x[2];
    }
    fn dynamics_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _ph: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        let (s, c) = u[0].sin_cos();
        fx[2] = s;
        fx[5] = -c;
        fx[8] = -0.02 * x[2];
        fu[0] = x[2] * c;
        fu[1] = x[2] * s;
        fu[2] = -9.8 * s;
    }
    fn running_cost(&self, _t: f64, x: &[f64], u: &[f64], _ph: usize) -> f64 {
        1.0 + 0.1 * u[0] * u[0] + 0.01 * x[1]
    }
    fn running_cost_gradients(
        &self,
        _t: f64,
        _x: &[f64],
        u: &[f64],
        _ph: usize,
        lx: &mut [f64],
        lu: &mut [f64],
    ) {
        lx[1] = 0.01;
        lu[0] = 0.2 * u[0];
    }
    fn inequalities(&self, _t: f64, x: &[f64], _u: &[f64], _ph: usize, c: &mut [f64]) {
        c[0] = x[2] - 9.0;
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
        cx[2] = 1.0;
    }
    fn cutoff(&self, _t: f64, x: &[f64]) -> f64 {
        x[0] - 10.0
    }
    fn cutoff_gradient(&self, _t: f64, _x: &[f64], ox: &mut [f64]) -> f64 {
        ox[0] = 1.0;
        0.0
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        psi[0] = x[1] - 5.0;
    }
    fn constraints_jacobian(&self, _t: f64, _x: &[f64], px: &mut [f64], _pt: &mut [f64]) {
        px[1] = 1.0;
    }
    fn max_time(&self) -> f64 {
        100.0
    }
}

#[test]
fn recorded_stages_give_the_same_discrete_adjoint() {
    let p = Brach;
    let method = Method::Rk4Discrete { max_step: 0.13 };
    let gains = [3.0];
    let mut ctrl = ControlHistory::uniform(1, 3.0, 12, |t, u| u[0] = 1.2 - 0.2 * t);
    let mut s = Sweep::new(&p);
    s.forward(&p, &mut ctrl, &[], &[], &gains, method, 100_000)
        .unwrap();
    let steps = s.steps.len();
    assert!(steps > 10);
    assert_eq!(s.stages.len(), steps * 2 * 4);
    let mut replay = s.clone();
    let f0 = s.total_fevals();
    s.backward(&p, &ctrl, &[], &[], &gains, method).unwrap();
    let recorded_fevals = s.total_fevals() - f0;
    // without the recorded stages the backward sweep re-evaluates f
    replay.stages.clear();
    replay
        .backward(&p, &ctrl, &[], &[], &gains, method)
        .unwrap();
    let replay_fevals = replay.total_fevals() - f0;
    assert_eq!(recorded_fevals, 0);
    assert_eq!(replay_fevals, 2 * steps);
    assert_eq!(s.g_j, replay.g_j);
    assert_eq!(s.g_psi, replay.g_psi);
    assert_eq!(s.z, replay.z);
    // the speed-up path is exercised by the forward sweep only for the discrete method
    let mut c2 = ctrl.clone();
    let mut r = Sweep::new(&p);
    r.forward(
        &p,
        &mut c2,
        &[],
        &[],
        &gains,
        Method::Rk4 { max_step: 0.13 },
        100_000,
    )
    .unwrap();
    assert!(r.stages.is_empty());
}
