//! Adjoint gradient checks: the first-order changes predicted by the
//! backward sweep (G_J from H_u = L_u + lambda^T f_u, G_Psi from
//! Lambda^T f_u, and the switch-time / parameter terms g and M of Eq V.47)
//! against central finite differences of J and Psi computed by forward
//! sweeps alone, including the cutoff (the final time moves with the
//! perturbation). Both integrators.

#![allow(clippy::needless_range_loop)]

use hsv_problems::{Benchmark, Brachistochrone, DoubleIntegratorSwitch, OrbitRaising, Zermelo};
use hsv_tpbvp::{Guess, Method, Sweep, sweep_once};

/// Deterministic pseudo-random numbers in [-1, 1] (no RNG dependency needed).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn forward_jpsi(b: &dyn Benchmark, g: &Guess, method: Method) -> (f64, Vec<f64>, f64) {
    let mut g = g.clone();
    let mut s = Sweep::new(b);
    s.forward(
        b,
        &mut g.controls,
        &g.switches,
        &g.params,
        &[],
        method,
        1_000_000,
    )
    .unwrap();
    (s.cost, s.psi.clone(), s.tau)
}

/// Worst relative error (J and Psi) over `trials` random directions.
fn check(
    b: &dyn Benchmark,
    guess: Guess,
    method: Method,
    eps: f64,
    trials: usize,
    seed0: u64,
) -> f64 {
    let (ej, ep) = check_parts(b, guess, method, eps, trials, seed0);
    ej.max(ep)
}

/// Worst relative errors of dJ and of dPsi over `trials` random directions.
fn check_parts(
    b: &dyn Benchmark,
    mut guess: Guess,
    method: Method,
    eps: f64,
    trials: usize,
    seed0: u64,
) -> (f64, f64) {
    let sweep = sweep_once(b, &mut guess, &[], method).unwrap();
    let m = b.n_controls();
    let q = b.n_constraints();
    let npi = b.n_switches() + b.n_params();
    let nn = guess.controls.n_nodes();
    let mut seed = seed0;
    let mut worst = 0.0f64;
    let mut worst_psi = 0.0f64;
    for _ in 0..trials {
        // random smooth perturbation: four cosine modes with random amplitudes
        // and phases per control component
        let modes: Vec<(f64, f64)> = (0..4 * m.max(1))
            .map(|_| (lcg(&mut seed), 3.0 * lcg(&mut seed)))
            .collect();
        let t_end = guess.controls.node_time(nn - 1);
        let mut du = vec![0.0; nn * m];
        for k in 0..nn {
            let t = guess.controls.node_time(k) / t_end;
            for i in 0..m {
                du[k * m + i] = (0..4)
                    .map(|j| {
                        let (a, ph) = modes[i * 4 + j];
                        a * (j as f64 * std::f64::consts::PI * t + ph).cos()
                    })
                    .sum();
            }
        }
        let dpi: Vec<f64> = (0..npi).map(|_| 0.3 * lcg(&mut seed)).collect();
        // predicted first-order changes
        let mut dj = 0.0;
        let mut dpsi = vec![0.0; q];
        for k in 0..nn {
            for i in 0..m {
                dj += sweep.g_j[k * m + i] * du[k * m + i];
                for c in 0..q {
                    dpsi[c] += sweep.g_psi[(k * q + c) * m + i] * du[k * m + i];
                }
            }
        }
        for i in 0..npi {
            dj += sweep.g[i] * dpi[i];
            for c in 0..q {
                dpsi[c] += sweep.m_mat[c * npi + i] * dpi[i];
            }
        }
        // central differences
        let pert = |sgn: f64| {
            let mut g = guess.clone();
            for (v, d) in g.controls.values_mut().iter_mut().zip(&du) {
                *v += sgn * eps * d;
            }
            let ns = b.n_switches();
            for i in 0..ns {
                g.switches[i] += sgn * eps * dpi[i];
            }
            for i in 0..b.n_params() {
                g.params[i] += sgn * eps * dpi[ns + i];
            }
            forward_jpsi(b, &g, method)
        };
        // fourth-order central differences (the climb is strongly nonlinear)
        let (jp, pp, _) = pert(1.0);
        let (jm, pm, _) = pert(-1.0);
        let (jp2, pp2, _) = pert(2.0);
        let (jm2, pm2, _) = pert(-2.0);
        let d4 =
            |fp: f64, fm: f64, fp2: f64, fm2: f64| (8.0 * (fp - fm) - (fp2 - fm2)) / (12.0 * eps);
        let fd_j = d4(jp, jm, jp2, jm2);
        let scale = dj.abs().max(fd_j.abs()).max(1e-300);
        let e_j = (fd_j - dj).abs() / scale;
        if std::env::var_os("GRAD_DEBUG").is_some() {
            eprintln!(
                "dJ pred {dj:.12e} fd {fd_j:.12e}; dPsi pred {dpsi:?} fd {:?}",
                (0..q)
                    .map(|c| (pp[c] - pm[c]) / (2.0 * eps))
                    .collect::<Vec<_>>()
            );
        }
        worst = worst.max(e_j);
        let psi_scale = dpsi.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for c in 0..q {
            let fd = d4(pp[c], pm[c], pp2[c], pm2[c]);
            let e = (fd - dpsi[c]).abs() / psi_scale.max(fd.abs()).max(1e-300);
            worst_psi = worst_psi.max(e);
        }
    }
    (worst, worst_psi)
}

fn rk4() -> Method {
    Method::Rk4 {
        max_step: f64::INFINITY,
    }
}

fn rk4_discrete() -> Method {
    Method::Rk4Discrete {
        max_step: f64::INFINITY,
    }
}

fn dopri() -> Method {
    Method::DormandPrince {
        rtol: 1e-12,
        atol: 1e-12,
    }
}

fn refined(b: &dyn Benchmark, times: usize) -> Guess {
    let mut g = b.default_guess();
    for _ in 0..times {
        g.controls.refine();
    }
    g
}

#[test]
fn brachistochrone_gradients_with_state_cutoff() {
    let b = Brachistochrone::default();
    // perturbed guess (not an extremal) so that H_u is far from zero
    let mut g = refined(&b, 2);
    for (k, v) in g.controls.values_mut().iter_mut().enumerate() {
        *v += 0.2 * (k as f64 * 0.1).sin();
    }
    let e = check(&b, g.clone(), rk4(), 1e-5, 4, 1);
    eprintln!("RK4 relative error {e:e}");
    assert!(e < 1e-6, "RK4 relative error {e:e}");
    let e = check(&b, g.clone(), rk4_discrete(), 1e-5, 3, 12);
    eprintln!("discrete RK4 adjoint relative error {e:e}");
    assert!(e < 1e-7, "discrete relative error {e:e}");
    let e = check(&b, g, dopri(), 1e-5, 3, 2);
    eprintln!("DP45 relative error {e:e}");
    assert!(e < 1e-6, "DP45 relative error {e:e}");
}

#[test]
fn orbit_raising_gradients_with_time_cutoff() {
    let b = OrbitRaising::default();
    // 320 RK4 intervals (the continuous adjoint matches the discrete
    // forward map to O(h^4))
    let mut g = refined(&b, 3);
    for (k, v) in g.controls.values_mut().iter_mut().enumerate() {
        *v += 0.5 * (k as f64 * 0.05).cos();
    }
    let e = check(&b, g.clone(), rk4(), 1e-5, 4, 3);
    eprintln!("RK4 relative error {e:e}");
    assert!(e < 1e-6, "RK4 relative error {e:e}");
    let e = check(&b, g.clone(), rk4_discrete(), 1e-5, 3, 14);
    eprintln!("discrete RK4 adjoint relative error {e:e}");
    assert!(e < 1e-7, "discrete relative error {e:e}");
    let e = check(&b, g, dopri(), 1e-5, 3, 4);
    eprintln!("DP45 relative error {e:e}");
    assert!(e < 1e-6, "DP45 relative error {e:e}");
}

#[test]
fn zermelo_gradients_with_parameter() {
    let b = Zermelo::default();
    let g = refined(&b, 2);
    let e = check(&b, g.clone(), rk4(), 1e-5, 4, 5);
    eprintln!("RK4 relative error {e:e}");
    assert!(e < 1e-6, "RK4 relative error {e:e}");
    let e = check(&b, g.clone(), rk4_discrete(), 1e-5, 3, 16);
    eprintln!("discrete RK4 adjoint relative error {e:e}");
    assert!(e < 1e-7, "discrete relative error {e:e}");
    let e = check(&b, g, dopri(), 1e-5, 3, 6);
    eprintln!("DP45 relative error {e:e}");
    assert!(e < 1e-6, "DP45 relative error {e:e}");
}

#[test]
fn switch_time_gradients_g_and_m() {
    let b = DoubleIntegratorSwitch;
    for sw in [[1.0, 2.0], [0.3, 2.7], [0.7, 1.1]] {
        let mut g = b.default_guess();
        g.switches = sw.to_vec();
        let e = check(&b, g.clone(), rk4(), 1e-5, 4, 7);
        assert!(e < 1e-6, "RK4 relative error {e:e} at {sw:?}");
        let e = check(&b, g, dopri(), 1e-5, 2, 8);
        assert!(e < 1e-6, "DP45 relative error {e:e} at {sw:?}");
    }
}

#[test]
fn min_time_climb_discrete_adjoint_is_exact() {
    // the continuous adjoint is only O(h^3..4)-consistent on this problem
    // (7e-4 relative at 200 steps); the discrete RK4 adjoint is exact
    let b = hsv_problems::MinTimeClimb::dymos().unwrap();
    let g = b.default_guess();
    // J = T exactly here, so dJ's finite difference only measures the rounding
    // of T +- eps dT; Psi carries the test. The tables are C1 only (second
    // derivatives jump at every cell of the 1 kft x 0.02 Mach thrust grid), so
    // the finite differences converge slowly: 3.3e-6 at eps = 1e-6, 6e-7 at
    // eps = 3e-7 (the adjoint value is the limit)
    let (ej, ep) = check_parts(&b, g, rk4_discrete(), 3e-7, 3, 9);
    eprintln!("min-time-climb discrete RK4 adjoint relative error: J {ej:e}, Psi {ep:e}");
    assert!(ep < 1e-6, "discrete relative error on Psi {ep:e}");
    assert!(ej < 1e-5, "discrete relative error on J {ej:e}");
}
