//! State-triggered switching (`Problem::switch_condition`): a brachistochrone
//! whose gravity halves and whose running cost rises to 1.5 once y drops
//! below 7.5 m. The event is located within the step and the costates jump
//! there (lambda- = lambda+ + S_x^T (H+ - H-) / Sdot-); the predicted
//! first-order changes of J and Psi must match finite differences of forward
//! sweeps that move the event, with both integrators.

use hsv_tpbvp::{ControlHistory, Guess, Method, Problem, Sweep, sweep_once};

struct Switched;

const G: f64 = 9.80665;

fn grav(phase: usize) -> f64 {
    if phase == 0 { G } else { 0.5 * G }
}

impl Problem for Switched {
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
        x0.copy_from_slice(&[0.0, 10.0, 0.0]);
    }
    fn dynamics(&self, _t: f64, x: &[f64], u: &[f64], ph: usize, f: &mut [f64]) {
        let (s, c) = u[0].sin_cos();
        f[0] = x[2] * s;
        f[1] = -x[2] * c;
        f[2] = grav(ph) * c;
    }
    fn dynamics_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        ph: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        let (s, c) = u[0].sin_cos();
        fx[2] = s;
        fx[5] = -c;
        fu[0] = x[2] * c;
        fu[1] = x[2] * s;
        fu[2] = -grav(ph) * s;
    }
    fn running_cost(&self, _t: f64, _x: &[f64], _u: &[f64], ph: usize) -> f64 {
        if ph == 0 { 1.0 } else { 1.5 }
    }
    fn switch_condition(&self, _t: f64, x: &[f64], phase: usize) -> Option<f64> {
        (phase == 0).then(|| 7.5 - x[1])
    }
    fn switch_condition_gradient(&self, _t: f64, _x: &[f64], _phase: usize, sx: &mut [f64]) -> f64 {
        sx[1] = -1.0;
        0.0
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
        20.0
    }
}

fn forward(g: &Guess, method: Method) -> (f64, f64, usize) {
    let mut g = g.clone();
    let mut s = Sweep::new(&Switched);
    s.forward(
        &Switched,
        &mut g.controls,
        &g.switches,
        &g.params,
        &[],
        method,
        1_000_000,
    )
    .unwrap();
    (s.cost, s.psi[0], s.events.len())
}

fn check(method: Method) -> f64 {
    let theta0 = (2.0f64).atan();
    let mut guess = Guess {
        controls: ControlHistory::uniform(1, 2.6, 160, |t, u| {
            u[0] = theta0 + 0.2 * (t * 2.0).sin()
        }),
        switches: vec![],
        params: vec![],
    };
    let sweep = sweep_once(&Switched, &mut guess, &[], method).unwrap();
    assert_eq!(sweep.events.len(), 1, "exactly one switch");
    let nn = guess.controls.n_nodes();
    let t_end = guess.controls.node_time(nn - 1);
    let du: Vec<f64> = (0..nn)
        .map(|k| {
            let t = guess.controls.node_time(k) / t_end;
            0.7 * (3.0 * t + 0.4).cos() - 0.3 * (7.0 * t).sin()
        })
        .collect();
    let dj: f64 = (0..nn).map(|k| sweep.g_j[k] * du[k]).sum();
    let dpsi: f64 = (0..nn).map(|k| sweep.g_psi[k] * du[k]).sum();
    let eps = 1e-5;
    let pert = |sg: f64| {
        let mut g = guess.clone();
        for (v, d) in g.controls.values_mut().iter_mut().zip(&du) {
            *v += sg * eps * d;
        }
        forward(&g, method)
    };
    let (jp, pp, ep) = pert(1.0);
    let (jm, pm, em) = pert(-1.0);
    let (jp2, pp2, _) = pert(2.0);
    let (jm2, pm2, _) = pert(-2.0);
    assert_eq!((ep, em), (1, 1));
    let d4 = |a: f64, b: f64, c: f64, d: f64| (8.0 * (a - b) - (c - d)) / (12.0 * eps);
    let fd_j = d4(jp, jm, jp2, jm2);
    let fd_p = d4(pp, pm, pp2, pm2);
    let e_j = (fd_j - dj).abs() / dj.abs().max(fd_j.abs());
    let e_p = (fd_p - dpsi).abs() / dpsi.abs().max(fd_p.abs());
    eprintln!("{method:?}: dJ {dj:.10e} fd {fd_j:.10e}; dPsi {dpsi:.10e} fd {fd_p:.10e}");
    e_j.max(e_p)
}

#[test]
fn state_switch_gradients_match_finite_differences() {
    let e = check(Method::Rk4 {
        max_step: f64::INFINITY,
    });
    assert!(e < 1e-6, "RK4 relative error {e:e}");
    let e = check(Method::DormandPrince {
        rtol: 1e-12,
        atol: 1e-12,
    });
    assert!(e < 1e-6, "DP45 relative error {e:e}");
}

#[test]
fn without_the_jump_the_gradient_is_wrong() {
    // guard against a test that cannot fail: the jump term matters here
    // (H+ - H- = 0.5 + lambda^T (f+ - f-) is far from zero)
    let theta0 = (2.0f64).atan();
    let mut guess = Guess {
        controls: ControlHistory::uniform(1, 2.6, 160, |_, u| u[0] = theta0),
        switches: vec![],
        params: vec![],
    };
    let s = sweep_once(
        &Switched,
        &mut guess,
        &[],
        Method::Rk4 {
            max_step: f64::INFINITY,
        },
    )
    .unwrap();
    let b = s.events[0];
    // lambda_y jumps across the event by S_y (H+ - H-) / Sdot
    let lam_minus = s.lambda(b)[1];
    let lam_plus_next = s.lambda(b + 1)[1];
    assert!(
        (lam_minus - lam_plus_next).abs() > 1e-2,
        "{lam_minus} vs {lam_plus_next}"
    );
}
