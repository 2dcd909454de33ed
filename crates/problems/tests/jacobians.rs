//! Every analytic Jacobian of the benchmark problems against central finite
//! differences (hsv_fdcheck) and against dual numbers (num-dual) through
//! the problems' generic right-hand sides; H_uu against second-order duals.

#![allow(clippy::needless_range_loop)]

use hsv_fdcheck::{central_jacobian as fd_jacobian, max_rel_error};
use hsv_problems::{Brachistochrone, DoubleIntegratorSwitch, OrbitRaising, Zermelo};
use hsv_tpbvp::Problem;
use num_dual::{Dual2_64, Dual64};

type Rhs<D> = Box<dyn Fn(D, &[D], &[D]) -> Vec<D>>;

struct Case {
    name: &'static str,
    prob: Box<dyn Problem>,
    rhs_dual: Rhs<Dual64>,
    rhs_dual2: Rhs<Dual2_64>,
    points: Vec<(f64, Vec<f64>, Vec<f64>)>,
}

fn cases() -> Vec<Case> {
    let b = Brachistochrone::default();
    let (b1, b2) = (b.clone(), b.clone());
    let z = Zermelo::default();
    let (z1, z2) = (z.clone(), z.clone());
    let o = OrbitRaising::default();
    let (o1, o2) = (o.clone(), o.clone());
    vec![
        Case {
            name: "brachistochrone",
            prob: Box::new(b),
            rhs_dual: Box::new(move |_t, x, u| b1.rhs(x, u).to_vec()),
            rhs_dual2: Box::new(move |_t, x, u| b2.rhs(x, u).to_vec()),
            points: vec![
                (0.3, vec![1.0, 9.0, 2.5], vec![0.7]),
                (1.1, vec![6.0, 6.5, 8.0], vec![1.9]),
            ],
        },
        Case {
            name: "zermelo",
            prob: Box::new(z),
            rhs_dual: Box::new(move |_t, x, u| z1.rhs(x, u).to_vec()),
            rhs_dual2: Box::new(move |_t, x, u| z2.rhs(x, u).to_vec()),
            points: vec![
                (0.2, vec![3.0, -1.0, 5.3], vec![2.1]),
                (0.8, vec![0.5, 0.4, 5.0], vec![3.6]),
            ],
        },
        Case {
            name: "orbit-raising",
            prob: Box::new(o),
            rhs_dual: Box::new(move |t, x, u| o1.rhs(t, x, u).to_vec()),
            rhs_dual2: Box::new(move |t, x, u| o2.rhs(t, x, u).to_vec()),
            points: vec![
                (0.5, vec![1.05, 0.4, 0.05, 0.98], vec![0.4]),
                (2.9, vec![1.45, 2.2, 0.1, 0.8], vec![-1.2]),
            ],
        },
    ]
}

#[test]
fn dynamics_jacobians_match_fd_and_duals() {
    for case in cases() {
        let p = &case.prob;
        let (n, m) = (p.n_states(), p.n_controls());
        for (t, x, u) in &case.points {
            let mut fx = vec![0.0; n * n];
            let mut fu = vec![0.0; n * m];
            p.dynamics_jacobians(*t, x, u, 0, &mut fx, &mut fu);
            let fd_x = fd_jacobian(|xx, o| p.dynamics(*t, xx, u, 0, o), x, n, 1e-6);
            let fd_u = fd_jacobian(|uu, o| p.dynamics(*t, x, uu, 0, o), u, n, 1e-6);
            assert!(
                max_rel_error(&fx, &fd_x, 1e-3) < 1e-7,
                "{}: f_x vs FD",
                case.name
            );
            assert!(
                max_rel_error(&fu, &fd_u, 1e-3) < 1e-7,
                "{}: f_u vs FD",
                case.name
            );
            // dual numbers, one direction at a time
            let td = Dual64::from(*t);
            for j in 0..n + m {
                let xd: Vec<Dual64> = (0..n)
                    .map(|i| {
                        if i == j {
                            Dual64::from_re(x[i]).derivative()
                        } else {
                            Dual64::from(x[i])
                        }
                    })
                    .collect();
                let ud: Vec<Dual64> = (0..m)
                    .map(|i| {
                        if n + i == j {
                            Dual64::from_re(u[i]).derivative()
                        } else {
                            Dual64::from(u[i])
                        }
                    })
                    .collect();
                let out = (case.rhs_dual)(td, &xd, &ud);
                for r in 0..n {
                    let analytic = if j < n {
                        fx[r * n + j]
                    } else {
                        fu[r * m + j - n]
                    };
                    assert!(
                        (out[r].eps - analytic).abs() <= 1e-12 * (1.0 + analytic.abs()),
                        "{}: d f_{r} / d z_{j}: dual {} analytic {analytic}",
                        case.name,
                        out[r].eps
                    );
                }
            }
            // H_uu = sum_i lambda_i d2 f_i / du2 (m = 1 for all these problems)
            let lam: Vec<f64> = (0..n)
                .map(|i| 0.3 + 0.7 * i as f64 - 0.2 * (i * i) as f64)
                .collect();
            let mut huu = vec![0.0; m * m];
            assert!(p.hamiltonian_uu(*t, x, u, 0, &lam, &mut huu));
            let xd2: Vec<Dual2_64> = x.iter().map(|v| Dual2_64::from(*v)).collect();
            let ud2 = vec![Dual2_64::from_re(u[0]).derivative()];
            let out = (case.rhs_dual2)(Dual2_64::from(*t), &xd2, &ud2);
            let h_dual: f64 = (0..n).map(|i| lam[i] * out[i].v2).sum();
            assert!(
                (h_dual - huu[0]).abs() < 1e-12 * (1.0 + h_dual.abs()),
                "{}: H_uu",
                case.name
            );
        }
    }
}

#[test]
fn boundary_gradients_match_fd() {
    let probs: Vec<(Box<dyn Problem>, Vec<f64>, f64)> = vec![
        (
            Box::new(Brachistochrone::default()),
            vec![9.9, 5.1, 9.0],
            1.8,
        ),
        (Box::new(Zermelo::default()), vec![0.1, -0.1, 5.2], 1.0),
        (
            Box::new(OrbitRaising::default()),
            vec![1.5, 2.4, 0.01, 0.82],
            3.32,
        ),
        (Box::new(DoubleIntegratorSwitch), vec![0.9, 0.1], 3.0),
    ];
    for (p, x, t) in probs {
        let n = p.n_states();
        let q = p.n_constraints();
        let mut px = vec![0.0; q * n];
        let mut pt = vec![0.0; q];
        p.constraints_jacobian(t, &x, &mut px, &mut pt);
        let fd = fd_jacobian(|xx, o| p.constraints(t, xx, o), &x, q, 1e-6);
        assert!(max_rel_error(&px, &fd, 1e-3) < 1e-7);
        let mut ox = vec![0.0; n];
        let ot = p.cutoff_gradient(t, &x, &mut ox);
        let fd = fd_jacobian(|xx, o| o[0] = p.cutoff(t, xx), &x, 1, 1e-6);
        assert!(max_rel_error(&ox, &fd, 1e-3) < 1e-7);
        let fdt = fd_jacobian(|tt, o| o[0] = p.cutoff(tt[0], &x), &[t], 1, 1e-6);
        assert!((ot - fdt[0]).abs() < 1e-7);
        let mut phx = vec![0.0; n];
        p.terminal_cost_gradient(t, &x, &mut phx);
        let fd = fd_jacobian(|xx, o| o[0] = p.terminal_cost(t, xx), &x, 1, 1e-6);
        assert!(max_rel_error(&phx, &fd, 1e-3) < 1e-7);
    }
}

#[test]
fn min_time_climb_jacobians_match_fd_and_duals() {
    let p = hsv_problems::MinTimeClimb::dymos().unwrap();
    let pts = [
        (vec![100.0, 136.0, 0.0, 19030.0, 320.0], 0.09),
        (vec![3500.0, 290.0, 0.2, 18500.0, 320.0], 0.02),
        (vec![10700.0, 350.0, 0.03, 17600.0, 320.0], 0.04),
        (vec![11050.0, 461.0, 0.01, 17000.0, 320.0], 0.03),
        (vec![19600.0, 300.0, 0.05, 16400.0, 320.0], 0.1),
    ];
    for (x, a) in pts {
        let u = [a];
        // the f64 fast path (non-generic table kernels) equals the generic one
        let mut f = [0.0; 5];
        p.dynamics(0.5, &x, &u, 0, &mut f);
        let fg = p.rhs(&x, &u);
        for r in 0..5 {
            assert!(
                (f[r] - fg[r]).abs() <= 1e-12 * (1.0 + fg[r].abs()),
                "fast path f_{r}: {} vs {}",
                f[r],
                fg[r]
            );
        }
        let mut fx = vec![0.0; 25];
        let mut fu = vec![0.0; 5];
        p.dynamics_jacobians(0.5, &x, &u, 0, &mut fx, &mut fu);
        let fd_x = fd_jacobian(|xx, o| p.dynamics(0.5, xx, &u, 0, o), &x, 5, 1e-7);
        let fd_u = fd_jacobian(|uu, o| p.dynamics(0.5, &x, uu, 0, o), &u, 5, 1e-7);
        let ex = max_rel_error(&fx, &fd_x, 1e-6);
        let eu = max_rel_error(&fu, &fd_u, 1e-6);
        eprintln!("x {x:?}: f_x err {ex:e} f_u err {eu:e}");
        assert!(
            ex < 1e-5 && eu < 1e-5,
            "min-time-climb Jacobian vs FD at {x:?}: {ex:e} {eu:e}\n{fx:?}\n{fd_x:?}"
        );
        for j in 0..6 {
            let xd: Vec<Dual64> = (0..5)
                .map(|i| {
                    if i == j {
                        Dual64::from_re(x[i]).derivative()
                    } else {
                        Dual64::from(x[i])
                    }
                })
                .collect();
            let ud = [if j == 5 {
                Dual64::from_re(a).derivative()
            } else {
                Dual64::from(a)
            }];
            let out = p.rhs(&xd, &ud);
            for r in 0..5 {
                let an = if j < 5 { fx[r * 5 + j] } else { fu[r] };
                assert!(
                    (out[r].eps - an).abs() <= 1e-9 * (1.0 + an.abs()),
                    "dual d f_{r}/d z_{j}: {} vs {an}",
                    out[r].eps
                );
            }
        }
        let lam = [0.1, -0.3, 2.0, 1e-4, 0.5];
        let mut huu = [0.0];
        p.hamiltonian_uu(0.5, &x, &u, 0, &lam, &mut huu);
        let xd2: Vec<Dual2_64> = x.iter().map(|v| Dual2_64::from(*v)).collect();
        let out = p.rhs(&xd2, &[Dual2_64::from_re(a).derivative()]);
        let h: f64 = (0..5).map(|i| lam[i] * out[i].v2).sum();
        assert!(
            (h - huu[0]).abs() <= 1e-9 * (1.0 + h.abs()),
            "H_uu {h} vs {}",
            huu[0]
        );
    }
}

/// The shuttle's boundary-arc controls `(s, mu)`, `C_L = C_L,f(x) + s^2` with the heating
/// boundary `C_L,b(x)` from a root solve: f_x (with the chain term f_CL dC_L,f/dx), f_u and
/// H_uu against central differences of the problem's own right-hand side, on and off the limit.
#[test]
fn shuttle_boundary_arc_jacobians_match_fd() {
    use hsv_problems::shuttle_reentry::ShuttleReentry;
    let p = ShuttleReentry::betts_heating_limited().unwrap();
    let st = |h: f64, v: f64, g: f64, psi: f64, th: f64| {
        p.shuttle
            .state(h, 0.3, th, v, g.to_radians(), psi.to_radians())
            .as_slice()
            .to_vec()
    };
    // (state, s): on the limit at entry speed, near it, and far below it at low speed
    let pts = [
        (st(200_000.0, 22_000.0, -0.5, 80.0, 0.1), 0.05),
        (st(230_000.0, 24_000.0, -1.0, 85.0, 0.05), 0.4),
        (st(150_000.0, 12_000.0, -2.0, 40.0, 0.4), 1.2),
        (st(90_000.0, 3_000.0, -5.0, 10.0, 0.5), 1.7),
    ];
    for (x, s) in pts {
        let u = [s, -0.6];
        let mut fx = vec![0.0; 49];
        let mut fu = vec![0.0; 14];
        p.dynamics_jacobians(0.0, &x, &u, 0, &mut fx, &mut fu);
        // Richardson (O(h^4)): the smooth maximum in C_L,f has curvature 1/(4 w) in C_L
        let hx: Vec<f64> = x.iter().map(|v| 1e-5 * v.abs().max(1.0)).collect();
        let mut fd_x = vec![0.0; 49];
        hsv_fdcheck::jacobian(
            &mut |xx: &[f64], o: &mut [f64]| p.dynamics(0.0, xx, &u, 0, o),
            &x,
            &hx,
            7,
            &mut fd_x,
        );
        let fd_u = fd_jacobian(|uu, o| p.dynamics(0.0, &x, uu, 0, o), &u, 7, 1e-6);
        // column-scaled error beyond the round-off floor of the differences (the h/16 stencil
        // of the extrapolation sees the f64 round-off of f: 16 * 100 eps |f| / h_j absolute)
        let mut f0 = [0.0; 7];
        p.dynamics(0.0, &x, &u, 0, &mut f0);
        let fmax = f0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut ex = 0.0f64;
        for j in 0..7 {
            let col = (0..7).fold(0.0f64, |m, i| m.max(fd_x[i * 7 + j].abs()));
            let noise = 1600.0 * f64::EPSILON * fmax / hx[j];
            for i in 0..7 {
                let e = (fx[i * 7 + j] - fd_x[i * 7 + j]).abs();
                ex = ex.max((e - noise).max(0.0) / col.max(1e-300));
            }
        }
        let eu = max_rel_error(&fu, &fd_u, 1e-6);
        eprintln!("shuttle boundary arc at s = {s}: f_x err {ex:e} f_u err {eu:e}");
        assert!(ex < 1e-7 && eu < 1e-6, "{ex:e} {eu:e}\n{fx:?}\n{fd_x:?}");
        // H_uu = d/du (lambda^T f_u), differentiated numerically
        let lam = [0.3, -2.0, 1e-5, 4e-3, -1.0, 0.0, 0.0];
        let mut huu = [0.0; 4];
        p.hamiltonian_uu(0.0, &x, &u, 0, &lam, &mut huu);
        let hu = |uu: &[f64], o: &mut [f64]| {
            let mut fu = vec![0.0; 14];
            let mut fx = vec![0.0; 49];
            p.dynamics_jacobians(0.0, &x, uu, 0, &mut fx, &mut fu);
            for c in 0..2 {
                o[c] = (0..7).map(|i| lam[i] * fu[i * 2 + c]).sum();
            }
        };
        let fd_h = fd_jacobian(hu, &u, 2, 1e-6);
        let eh = max_rel_error(&huu, &fd_h, 1e-6);
        eprintln!("  H_uu err {eh:e}");
        assert!(eh < 1e-6, "{huu:?} vs {fd_h:?}");
    }
}
