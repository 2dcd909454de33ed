//! Proofs of the Dickmanns model: analytic f_x, f_u, adjoints, H_u, H_uu against num-dual (of
//! the independent generic transcription) and finite differences, for every switch
//! combination; extremal controls against brute force; conservation over an orbit; aligned vs
//! general path.

use nalgebra::{Const, SVector};
use num_dual::{Dual2Vec, DualVec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::units::km_to_ft;

type Dx = DualVec<f64, Const<NX>>;
type Dxu = DualVec<f64, Const<12>>;
type Du2 = Dual2Vec<f64, Const<NU>>;

/// Every valid combination of the switches (the aligned path needs rotation off and no wind).
fn models() -> Vec<(String, Dickmanns)> {
    let mut out = Vec::new();
    for bits in 0..128u32 {
        let b = |i: u32| bits & (1 << i) != 0;
        let mut m = Dickmanns::example_vehicle();
        m.switches = Switches {
            oblateness: b(0),
            j2: b(1),
            rotation: b(2),
            atmosphere: b(3),
            thrust: b(4),
            aligned: b(6),
        };
        if !b(5) {
            m.wind = None;
        }
        if m.validate().is_err() {
            continue;
        }
        out.push((format!("{:?} wind={}", m.switches, b(5)), m));
    }
    // viscous interaction on the polar: every switch on, and the aligned path
    for aligned in [false, true] {
        let mut m = Dickmanns::example_vehicle();
        m.polar.viscous = Some(example_viscous());
        if aligned {
            m.switches.aligned = true;
            m.switches.rotation = false;
            m.wind = None;
        }
        out.push((format!("{:?} viscous", m.switches), m));
    }
    out
}

/// Viscous-interaction increments for the checks (Shuttle-like magnitudes: `V'_inf` is about
/// 0.001 at 30 km and 0.1 at 90 km for L = 100 ft).
fn example_viscous() -> ViscousInteraction {
    let vp = vec![0.0, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2];
    ViscousInteraction::new(
        100.0,
        1.0,
        [
            Some((vp.clone(), vec![0.0, 0.002, 0.005, 0.012, 0.03, 0.06, 0.1])),
            Some((
                vp.clone(),
                vec![0.0, -0.001, -0.002, -0.004, -0.008, -0.012, -0.015],
            )),
            Some((vp, vec![0.0, 0.01, 0.02, 0.03, 0.05, 0.08, 0.1])),
            None,
        ],
    )
    .unwrap()
}

#[test]
fn viscous_interaction_parameter_matches_sutherland_and_its_definition() {
    // Sutherland at sea level (288.15 K = 518.67 deg R): 1.7894e-5 kg/(m s) (US 1976),
    // 3.7372e-7 slug/(ft s)
    let mu = ViscousInteraction::viscosity(518.67f64);
    assert!((mu / 3.7372e-7 - 1.0).abs() < 2e-4, "{mu}");
    let mu_si = mu * crate::units::KG_PER_SLUG / crate::units::M_PER_FT;
    assert!((mu_si / 1.7894e-5 - 1.0).abs() < 2e-4, "{mu_si}");
    // V'_inf at a state against the definition, in SI: 70 km, 7 km/s, L = 100 ft
    let mut m = Dickmanns::example_vehicle();
    m.polar.viscous = Some(example_viscous());
    m.switches.aligned = true;
    m.switches.rotation = false;
    m.switches.oblateness = false;
    m.wind = None;
    let h = km_to_ft(70.0);
    let v = 7000.0 / 0.3048;
    let x = State::from([v, 0.3, m.shape.r0_ft + h, 0.0, 0.2, 6000.0, 0.0]);
    let vp = m.viscous_parameter(&x).unwrap();
    let [rho, _, _, a, _] = m.air.eval(h);
    let (rho_si, v_si, a_si, l_si) = (
        crate::units::slug_ft3_to_kg_m3(rho),
        7000.0,
        a * crate::units::M_PER_FT,
        100.0 * crate::units::M_PER_FT,
    );
    let t_k = a_si * a_si / (1.4 * 287.053);
    let mu_k = 1.458e-6 * t_k.powf(1.5) / (t_k + 110.4);
    let re = rho_si * v_si * l_si / mu_k;
    let want = v_si / a_si / re.sqrt();
    println!("V'_inf at 70 km, 7 km/s: {vp:.6e} (SI {want:.6e}), Re_L {re:.3e}, T {t_k:.2} K");
    assert!((vp / want - 1.0).abs() < 1e-9, "{vp} {want}");
    assert!(vp > 0.005 && vp < 0.05);
    // the increments reach the polar coefficients: C_D differs from the Mach-only model
    let mut plain = m.clone();
    plain.polar.viscous = None;
    let u = Control::from([0.4, 0.2, 0.0, 0.0, 0.0]);
    let (f1, f0) = (m.rhs(&x, &u), plain.rhs(&x, &u));
    assert!((f1[0] - f0[0]).abs() > 1e-3 * f0[0].abs(), "{f1} {f0}");
    assert!(
        ViscousInteraction::new(0.0, 1.0, Default::default()).is_err()
            && ViscousInteraction::new(100.0, f64::NAN, Default::default()).is_err()
    );
}

fn sample(rng: &mut ChaCha8Rng, model: &Dickmanns) -> (State, Control, State) {
    let h = rng.random_range(km_to_ft(5.0)..km_to_ft(90.0));
    let x = State::from([
        rng.random_range(1500.0..25_000.0),
        rng.random_range(-3.0..3.0),
        model.shape.r0_ft + h,
        rng.random_range(-1500.0..1500.0),
        rng.random_range(-1.3..1.3),
        rng.random_range(3000.0..8000.0),
        rng.random_range(-3.0..3.0),
    ]);
    let u = Control::from([
        rng.random_range(0.0..1.0),
        rng.random_range(-1.5..1.5),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(0.0..40.0),
    ]);
    // adjoints of the order of 1/(state scale), random signs
    let sc = [1e-3, 1.0, 1e-6, 1e-3, 1.0, 1e-3, 1.0];
    let l = State::from_fn(|i, _| sc[i] * rng.random_range(-1.0..1.0));
    (x, u, l)
}

/// Column error of `a` vs `b` scaled by `sum_i |lambda_i fx_ij|`-like magnitudes `scale`.
fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / (scale.abs() + 1e-300)
}

fn dual_jac(model: &Dickmanns, x: &State, u: &Control) -> (State, nalgebra::SMatrix<f64, NX, 12>) {
    let z = SVector::<f64, 12>::from_fn(|i, _| if i < NX { x[i] } else { u[i - NX] });
    let (f, j) = num_dual::jacobian(
        |z: SVector<Dxu, 12>| {
            let xs: [Dxu; NX] = std::array::from_fn(|i| z[i]);
            let us: [Dxu; NU] = std::array::from_fn(|i| z[NX + i]);
            SVector::<Dxu, NX>::from(model.rhs_generic(&xs, &us))
        },
        &z,
    );
    (f, j)
}

#[test]
fn f_x_and_f_u_match_num_dual_and_finite_differences_for_every_switch_combination() {
    let mut worst_dual = 0.0f64;
    let mut worst_fd = 0.0f64;
    let mut worst_f = 0.0f64;
    let mut combos = 0;
    for (name, model) in models() {
        combos += 1;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for s in 0..200 {
            let (x, u, _) = sample(&mut rng, &model);
            let e = model.eval(&x, &u);
            let (fd, jd) = dual_jac(&model, &x, &u);
            for i in 0..NX {
                worst_f = worst_f.max(rel(e.f[i], fd[i], fd[i].abs() + 1e-12));
                let row_scale: f64 =
                    (0..NX).map(|j| (jd[(i, j)] * x[j]).abs()).sum::<f64>() + 1e-300;
                for j in 0..12 {
                    let a = if j < NX {
                        e.fx[(i, j)]
                    } else {
                        e.fu[(i, j - NX)]
                    };
                    // scale: the row's total sensitivity per unit state magnitude
                    let zj = if j < NX { x[j] } else { u[j - NX] };
                    let zs = zj.abs().max(if j < NX {
                        [1.0, 1.0, 1.0, 100.0, 1.0, 1.0, 1.0][j]
                    } else {
                        1.0
                    });
                    let err = (a - jd[(i, j)]).abs() * zs / row_scale.max(1e-12);
                    if err > worst_dual {
                        worst_dual = err;
                        if err > 1e-10 {
                            panic!(
                                "{name} sample {s}: d f{i}/d z{j}: analytic {a} dual {} (err {err})",
                                jd[(i, j)]
                            );
                        }
                    }
                }
            }
            if s < 20 {
                let z: Vec<f64> = x.iter().chain(u.iter()).copied().collect();
                let mut steps: Vec<f64> = z.iter().map(|v| 1e-4 * v.abs().max(1e-2)).collect();
                steps[ix::R] = 10.0;
                steps[ix::RDOT] = 1.0;
                let mut jac = vec![0.0; NX * 12];
                crate::fd::jacobian(
                    &mut |z: &[f64], y: &mut [f64]| {
                        let xs = State::from_fn(|i, _| z[i]);
                        let us = Control::from_fn(|i, _| z[NX + i]);
                        y.copy_from_slice(model.eval(&xs, &us).f.as_slice());
                    },
                    &z,
                    &steps,
                    NX,
                    &mut jac,
                );
                for i in 0..NX {
                    let row_scale: f64 =
                        (0..12).map(|j| (jd[(i, j)] * z[j]).abs()).sum::<f64>() + 1e-12;
                    for j in 0..12 {
                        let a = if j < NX {
                            e.fx[(i, j)]
                        } else {
                            e.fu[(i, j - NX)]
                        };
                        let err = (a - jac[i * 12 + j]).abs() * z[j].abs().max(1.0) / row_scale;
                        worst_fd = worst_fd.max(err);
                        assert!(
                            err < 1e-6,
                            "{name} sample {s}: d f{i}/d z{j}: analytic {a} fd {} (err {err})",
                            jac[i * 12 + j]
                        );
                    }
                }
            }
        }
    }
    println!(
        "dickmanns jacobians over {combos} switch combinations: f vs generic {worst_f:.2e}, [f_x f_u] vs num-dual {worst_dual:.2e}, vs finite differences {worst_fd:.2e}"
    );
    // The generic reference forms sin/cos dchi_a from the wind triangle in the seed's angle
    // form, (V_EW cos chi - V_NS sin chi)/V_ah, where the U sin chi cos chi terms cancel: its
    // rounding error is ~1e-16 U / |wind| relative, hence 1e-9 and not 1e-12 here.
    assert!(worst_f < 1e-9, "{worst_f}");
}

#[test]
fn adjoint_rhs_equals_minus_dh_dx_by_num_dual_for_every_switch_combination() {
    let mut worst = 0.0f64;
    let mut n = 0;
    for (name, model) in models() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        for s in 0..1000 {
            let (x, u, l) = sample(&mut rng, &model);
            let ld = model.adjoint_rhs(&x, &u, &l);
            let lam: [f64; NX] = l.into();
            let us: [f64; NU] = u.into();
            let (_, g) = num_dual::gradient(
                |z: SVector<Dx, NX>| {
                    let xs: [Dx; NX] = z.into();
                    let uu: [Dx; NU] = std::array::from_fn(|i| Dx::from(us[i]));
                    model.hamiltonian_generic(&xs, &uu, &lam)
                },
                &x,
            );
            let e = model.eval(&x, &u);
            for j in 0..NX {
                // scale: sum of the magnitudes of the terms lambda_i f_x,ij
                let sc: f64 = (0..NX).map(|i| (lam[i] * e.fx[(i, j)]).abs()).sum();
                let err = if sc == 0.0 {
                    (ld[j] + g[j]).abs()
                } else {
                    rel(ld[j], -g[j], sc)
                };
                worst = worst.max(err);
                assert!(
                    err < 1e-10,
                    "{name} sample {s}: lambda_dot[{j}] = {} vs -dH/dx {} (err {err})",
                    ld[j],
                    -g[j]
                );
            }
            n += 1;
        }
    }
    println!("dickmanns adjoint vs num-dual -dH/dx: {n} samples, worst relative {worst:.2e}");
}

#[test]
fn gradient_terms_match_num_dual_hessian() {
    let mut worst_hu = 0.0f64;
    let mut worst_huu = 0.0f64;
    for (name, model) in models() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for s in 0..300 {
            let (x, u, l) = sample(&mut rng, &model);
            let gt = model.gradient_terms(&x, &u, &l);
            let lam: [f64; NX] = l.into();
            let xs: [f64; NX] = x.into();
            let (_, g, hm) = num_dual::hessian(
                |z: SVector<Du2, NU>| {
                    let uu: [Du2; NU] = z.into();
                    let xx: [Du2; NX] = std::array::from_fn(|i| Du2::from(xs[i]));
                    model.hamiltonian_generic(&xx, &uu, &lam)
                },
                &u,
            );
            let sc_u = g.amax() + 1e-300;
            let sc_uu = hm.amax() + gt.huu.amax() + 1e-300;
            for i in 0..NU {
                worst_hu = worst_hu.max(rel(gt.hu[i], g[i], sc_u));
                for j in 0..NU {
                    let err = rel(gt.huu[(i, j)], hm[(i, j)], sc_uu);
                    worst_huu = worst_huu.max(err);
                    assert!(
                        err < 1e-10,
                        "{name} sample {s}: H_uu[{i},{j}] {} vs {} ",
                        gt.huu[(i, j)],
                        hm[(i, j)]
                    );
                }
            }
            assert!(
                worst_hu < 1e-10,
                "{name} sample {s}: H_u {:?} vs {:?}",
                gt.hu,
                g
            );
        }
    }
    println!("dickmanns H_u vs num-dual {worst_hu:.2e}, H_uu vs num-dual {worst_huu:.2e}");
}

#[test]
fn hamiltonian_split_sums_to_lambda_dot_f() {
    let model = Dickmanns::example_vehicle();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..100 {
        let (x, u, l) = sample(&mut rng, &model);
        let h = model.hamiltonian(&x, &u, &l);
        let hf = model.rhs(&x, &u).dot(&l);
        assert!(
            (h.total() - hf).abs()
                <= 1e-12 * (h.inertial.abs() + h.thrust.abs() + h.atmospheric.abs())
        );
        // the thrust part is linear in b with slope (U_e p.t_hat - lambda_m)
        let mut u2 = u;
        u2[iu::B] += 1.0;
        let h2 = model.hamiltonian(&x, &u2, &l);
        assert!((h2.inertial - h.inertial).abs() <= 1e-12 * h.inertial.abs().max(1e-12));
        assert!((h2.atmospheric - h.atmospheric).abs() <= 1e-12 * h.atmospheric.abs().max(1e-12));
    }
}

#[test]
fn aligned_path_equals_general_path_without_wind_and_rotation() {
    let mut general = Dickmanns::example_vehicle();
    general.wind = None;
    general.switches.rotation = false;
    let mut aligned = general.clone();
    aligned.switches.aligned = true;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        let (x, u, l) = sample(&mut rng, &general);
        let a = aligned.eval(&x, &u);
        let g = general.eval(&x, &u);
        for i in 0..NX {
            let sc = g.f[i].abs().max(1e-300);
            worst = worst.max((a.f[i] - g.f[i]).abs() / sc);
            let rs: f64 = (0..NX).map(|j| (g.fx[(i, j)] * x[j]).abs()).sum::<f64>() + 1e-300;
            for j in 0..NX {
                worst = worst.max((a.fx[(i, j)] - g.fx[(i, j)]).abs() * x[j].abs().max(1.0) / rs);
            }
            for j in 0..NU {
                worst =
                    worst.max((a.fu[(i, j)] - g.fu[(i, j)]).abs() / (g.fu.row(i).amax() + 1e-300));
            }
        }
        let la = aligned.adjoint_rhs(&x, &u, &l);
        let lg = general.adjoint_rhs(&x, &u, &l);
        for j in 0..NX {
            let sc: f64 = (0..NX).map(|i| (l[i] * g.fx[(i, j)]).abs()).sum::<f64>() + 1e-300;
            worst = worst.max((la[j] - lg[j]).abs() / sc);
        }
    }
    println!("dickmanns aligned vs general (no wind, no rotation): worst relative {worst:.2e}");
    assert!(worst < 1e-12, "{worst}");
}

fn rk4(model: &Dickmanns, x: &State, u: &Control, dt: f64) -> State {
    let k1 = model.eval(x, u).f;
    let k2 = model.eval(&(x + k1 * (0.5 * dt)), u).f;
    let k3 = model.eval(&(x + k2 * (0.5 * dt)), u).f;
    let k4 = model.eval(&(x + k3 * dt), u).f;
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

/// Inertial energy, |h| = r U and h_z = r U cos(Lambda) sin(chi).
fn invariants(model: &Dickmanns, x: &State) -> [f64; 3] {
    let (u, chi, r, rd, lat) = (x[0], x[1], x[2], x[3], x[4]);
    [
        0.5 * (u * u + rd * rd) - model.mu_ft3_s2 / r,
        r * u,
        r * u * lat.cos() * chi.sin(),
    ]
}

#[test]
fn unpowered_vacuum_orbit_conserves_energy_and_angular_momentum() {
    for j2 in [false, true] {
        let mut model = Dickmanns::example_vehicle();
        model.switches.atmosphere = false;
        model.switches.thrust = false;
        model.switches.j2 = j2;
        // slightly elliptic inclined orbit at ~300 km
        let r0 = model.shape.r0_ft + km_to_ft(300.0);
        let vc = (model.mu_ft3_s2 / r0).sqrt();
        let mut x = State::from([1.02 * vc, 0.7, r0, 150.0, 0.2, 5000.0, 0.0]);
        let u = Control::zeros();
        let period = 2.0 * std::f64::consts::PI * (r0.powi(3) / model.mu_ft3_s2).sqrt() * 1.07;
        let n = 6000;
        let dt = period / n as f64;
        let i0 = invariants(&model, &x);
        let mut worst = [0.0f64; 3];
        for _ in 0..n {
            x = rk4(&model, &x, &u, dt);
            let i = invariants(&model, &x);
            for k in 0..3 {
                worst[k] = worst[k].max(((i[k] - i0[k]) / i0[k]).abs());
            }
        }
        println!(
            "dickmanns vacuum orbit (J2 {j2}): relative drift energy {:.2e}, |h| {:.2e}, h_z {:.2e}",
            worst[0], worst[1], worst[2]
        );
        // angular momentum: the field is central with or without the (vertical) J2 term
        assert!(worst[1] < 1e-9 && worst[2] < 1e-9, "{worst:?}");
        if !j2 {
            assert!(worst[0] < 1e-9, "{worst:?}");
        }
    }
}

fn h_of(model: &Dickmanns, x: &State, u: &Control, l: &State) -> f64 {
    model.rhs(x, u).dot(l)
}

#[test]
fn extremal_controls_beat_brute_force_search() {
    let model = Dickmanns::example_vehicle();
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let mut worst_gap = 0.0f64;
    let mut cases = std::collections::BTreeMap::<String, usize>::new();
    for s in 0..40 {
        let (x, _, mut l) = sample(&mut rng, &model);
        // make both mass-flow cases appear
        l[ix::M] *= if s % 2 == 0 { 1e3 } else { -1e3 };
        for mode in [Extremize::Maximize, Extremize::Minimize] {
            let sgn = if mode == Extremize::Maximize {
                1.0
            } else {
                -1.0
            };
            let ex = extremal(&model, &x, &l, mode);
            *cases
                .entry(format!("{:?}/{:?}", ex.flow, ex.aero))
                .or_default() += 1;
            let h_ex = sgn * h_of(&model, &x, &ex.u, &l);
            // grid: thrust and aero parts separately (H is separable)
            let (nb, ns, ne) = (3, 121, 61);
            let mut best_t = f64::NEG_INFINITY;
            let mut ut = ex.u;
            for ib in 0..nb {
                ut[iu::B] = model.rocket.b_min_slug_s
                    + (model.rocket.b_max_slug_s - model.rocket.b_min_slug_s) * ib as f64
                        / (nb - 1) as f64;
                for is in 0..ns {
                    ut[iu::SIGMA] = -std::f64::consts::PI
                        + 2.0 * std::f64::consts::PI * is as f64 / (ns - 1) as f64;
                    for ie in 0..ne {
                        ut[iu::EPS] = -std::f64::consts::FRAC_PI_2
                            + std::f64::consts::PI * ie as f64 / (ne - 1) as f64;
                        best_t = best_t.max(sgn * h_of(&model, &x, &ut, &l));
                    }
                }
            }
            let mut ua = ex.u;
            let mut best_a = f64::NEG_INFINITY;
            let kn = model.kin(&x);
            for ic in 0..=150 {
                ua[iu::CL] = kn.cl_max * ic as f64 / 150.0;
                for im in 0..=240 {
                    ua[iu::MU] =
                        -std::f64::consts::PI + 2.0 * std::f64::consts::PI * im as f64 / 240.0;
                    best_a = best_a.max(sgn * h_of(&model, &x, &ua, &l));
                }
            }
            let scale = h_ex.abs().max(1e-300);
            // the extremal control is at least as good as every grid point ...
            assert!(
                h_ex >= best_t - 1e-12 * scale,
                "sample {s} {mode:?}: thrust grid {best_t} > {h_ex}"
            );
            assert!(
                h_ex >= best_a - 1e-12 * scale,
                "sample {s} {mode:?}: aero grid {best_a} > {h_ex}"
            );
            // ... and the grid comes close to it (it is not trivially large)
            let gap = (h_ex - best_t.min(best_a)).abs() / scale;
            worst_gap = worst_gap.max((h_ex - best_t).abs().max((h_ex - best_a).abs()) / scale);
            assert!(gap < 1e-3, "sample {s} {mode:?}: gap {gap}");
            // interior lift coefficient: stationary
            if ex.aero == AeroBound::Interior {
                let gt = model.gradient_terms(&x, &ex.u, &l);
                let hs = gt.hu[iu::CL].abs() / (gt.hu.amax() + gt.huu.amax() + 1e-300);
                assert!(hs < 1e-9, "H_CL = {} at interior optimum", gt.hu[iu::CL]);
                assert!(sgn * gt.huu[(iu::CL, iu::CL)] <= 0.0);
            }
        }
    }
    println!(
        "dickmanns extremal controls vs brute force: cases {cases:?}, worst grid gap {worst_gap:.2e}"
    );
    assert!(cases.keys().any(|k| k.contains("Interior")));
    assert!(
        cases.keys().any(|k| k.starts_with("Max")) && cases.keys().any(|k| k.starts_with("Min"))
    );
}

#[test]
fn shape_polynomial_has_the_seeds_properties() {
    let s = Shape::earth();
    let l = std::f64::consts::FRAC_PI_2;
    let (d_pole, slope_pole) = s.delta(l);
    let (d_eq, slope_eq) = s.delta(0.0);
    assert!((d_pole - km_to_ft(21.0)).abs() < 1e-6);
    assert!(d_eq == 0.0 && slope_eq == 0.0 && slope_pole.abs() < 1e-9);
    // largest slope at pi/4: 1.5 D / L, i.e. ~0.18 deg against the sphere
    let (_, smax) = s.delta(l / 2.0);
    let deg = (smax / s.r0_ft).atan().to_degrees();
    assert!((deg - 0.18).abs() < 0.01, "{deg}");
    assert_eq!(s.delta(-0.3), s.delta(0.3).0.pipe_pair(-s.delta(0.3).1));
}

trait PipePair {
    fn pipe_pair(self, b: f64) -> (f64, f64);
}
impl PipePair for f64 {
    fn pipe_pair(self, b: f64) -> (f64, f64) {
        (self, b)
    }
}

#[test]
fn invalid_models_are_rejected_with_typed_errors() {
    let mut m = Dickmanns::example_vehicle();
    m.switches.aligned = true;
    assert!(matches!(
        m.validate(),
        Err(DickmannsError::AlignedNeedsNoRotationNoWind { .. })
    ));
    let mut m = Dickmanns::example_vehicle();
    m.s_ref_ft2 = -1.0;
    let e = m.validate().unwrap_err().to_string();
    assert!(e.contains("s_ref_ft2"), "{e}");
    assert!(Coefficient::mach_table("cd0", vec![1.0, 0.5], vec![0.1, 0.2]).is_err());
}

#[test]
fn boundary_arc_adjoints_match_num_dual_of_h_with_the_boundary_lift_coefficient() {
    let mut model = Dickmanns::example_vehicle();
    model.switches.thrust = false;
    let heating = Constraint::Heating(Heating {
        k: 17_700.0,
        n_rho: 0.5,
        m_vel: 3.07,
        v_ref_ft_s: 1e4,
        q: [1.0, 0.6, -0.2, 0.05],
        limit: 70.0,
    });
    let normal = Constraint::NormalAcceleration {
        n_max: 2.5,
        g0_ft_s2: crate::units::G0_FT_S2,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let mut worst = [0.0f64; 2];
    let mut found = [0usize; 2];
    for _ in 0..4000 {
        let (x, u, l) = sample(&mut rng, &model);
        for (k, c) in [heating, normal].iter().enumerate() {
            let Some((ub, _, ld)) = model.boundary_adjoint_rhs(&x, &u, &l, c) else {
                continue;
            };
            found[k] += 1;
            let cv = c.value(&model, &x, ub[iu::CL]);
            // scale: the size of the terms of C (the rate itself), not just the limit
            let terms = (c.value(&model, &x, 0.5 * ub[iu::CL]) - cv).abs() * 2.0 + 70.0;
            assert!(
                cv.abs() < 1e-12 * terms,
                "{k}: C = {cv} at C_L {} terms {terms} C(0) {} C(clmax) {}",
                ub[iu::CL],
                c.value(&model, &x, 0.0),
                c.value(&model, &x, model.kin(&x).cl_max)
            );
            let lam: [f64; NX] = l.into();
            let cl0 = ub[iu::CL];
            let (_, g) = num_dual::gradient(
                |z: SVector<Dx, NX>| {
                    let xs: [Dx; NX] = z.into();
                    // C_L(x) to first order: one Newton step from the converged real root
                    let (rho, vel) = model.density_and_air_speed_generic(&xs);
                    let c0 = Dx::from(cl0);
                    let cv = c.value_generic(model.s_ref_ft2, rho, vel, xs[ix::M], c0);
                    let (r0, v0, m0) = (rho.re, vel.re, xs[ix::M].re);
                    let (_, dcdcl) = num_dual::first_derivative(
                        |cl: num_dual::Dual64| {
                            c.value_generic(
                                model.s_ref_ft2,
                                num_dual::Dual64::from(r0),
                                num_dual::Dual64::from(v0),
                                num_dual::Dual64::from(m0),
                                cl,
                            )
                        },
                        cl0,
                    );
                    let cl = c0 - cv / dcdcl;
                    let uu: [Dx; NU] =
                        std::array::from_fn(|i| if i == iu::CL { cl } else { Dx::from(ub[i]) });
                    model.hamiltonian_generic(&xs, &uu, &lam)
                },
                &x,
            );
            let e = model.eval(&x, &ub);
            for j in 0..NX {
                let sc: f64 =
                    (0..NX).map(|i| (lam[i] * e.fx[(i, j)]).abs()).sum::<f64>() + g[j].abs();
                if sc == 0.0 {
                    continue;
                }
                worst[k] = worst[k].max((ld[j] + g[j]).abs() / sc);
            }
        }
    }
    println!(
        "dickmanns boundary-arc adjoints vs num-dual: heating {} points worst {:.2e}, normal acceleration {} points worst {:.2e}",
        found[0], worst[0], found[1], worst[1]
    );
    assert!(found[0] > 20 && found[1] > 20, "{found:?}");
    assert!(worst[0] < 1e-10 && worst[1] < 1e-10, "{worst:?}");
}

#[test]
fn betts_shuttle_constants_reproduce_betts_equations_polar_and_heating() {
    let s = BettsShuttle::load().unwrap();
    let m = &s.model;
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let (mu_e, re) = (0.14076539e17, 20_902_900.0);
    let mut worst = 0.0f64;
    for _ in 0..500 {
        let h = rng.random_range(80_000.0..260_000.0);
        let (phi, theta) = (rng.random_range(-1.0..1.0), rng.random_range(-1.2..1.2));
        let v = rng.random_range(2500.0..25_600.0);
        let gamma = rng.random_range(-0.2..0.05);
        let psi = rng.random_range(-3.0..3.0);
        let alpha = rng.random_range(-10.0..45.0);
        let beta = rng.random_range(-1.5..0.0);
        let x = s.state(h, phi, theta, v, gamma, psi);
        let cl = s.cl_of_alpha_deg(alpha);
        let f = m.rhs(&x, &Control::from([cl, beta, 0.0, 0.0, 0.0]));
        // Betts' equations, as in the data file
        let r = re + h;
        let g = mu_e / (r * r);
        let rho = 0.002378 * (-h / 23_800.0).exp();
        let q = 0.5 * rho * v * v * 2690.0;
        let lift = q * (-0.20704 + 0.029244 * alpha);
        let drag = q * (0.07854 - 0.61592e-2 * alpha + 0.621408e-3 * alpha * alpha);
        let mass = 203_000.0 / 32.174;
        let hd = v * gamma.sin();
        let phid = v * gamma.cos() * psi.sin() / (r * theta.cos());
        let thd = v * gamma.cos() * psi.cos() / r;
        let vd = -drag / mass - g * gamma.sin();
        let gd = lift * beta.cos() / (mass * v) + gamma.cos() * (v / r - g / v);
        let psid = lift * beta.sin() / (mass * v * gamma.cos())
            + v * gamma.cos() * psi.sin() * theta.sin() / (r * theta.cos());
        // model rates mapped to Betts' variables
        let (u, rdot) = (x[0], x[3]);
        let v_dot = (u * f[0] + rdot * f[3]) / v;
        let g_dot = (u * f[3] - rdot * f[0]) / (v * v);
        let pairs = [
            (f[2], hd, v),
            (f[6], phid, v / r),
            (f[4], thd, v / r),
            (v_dot, vd, g + drag / mass),
            (g_dot, gd, v / r + g / v + lift / (mass * v)),
            (f[1], psid, v / r + lift / (mass * v)),
        ];
        for (a, b, sc) in pairs {
            worst = worst.max((a - b).abs() / sc);
        }
        if let Constraint::Heating(hh) = s.heating {
            let qa = 1.0672181 - 0.19213774e-1 * alpha + 0.21286289e-3 * alpha * alpha
                - 0.10117249e-5 * alpha.powi(3);
            let qdot = qa * 17_700.0 * rho.sqrt() * (1e-4 * v).powf(3.07);
            let c = s.heating.value(m, &x, cl) + hh.limit;
            assert!((c - qdot).abs() < 1e-12 * qdot, "{c} {qdot}");
        }
    }
    println!(
        "betts shuttle on the dickmanns model: worst relative difference of the rates {worst:.2e}"
    );
    // the polar rewritten in C_L (alpha = (C_L - a0)/a1 re-expanded) and the (U, r_dot) ->
    // (v, gamma) map lose a few digits to cancellation: 1e-11, measured 4e-13.
    assert!(worst < 1e-11, "{worst}");
    assert_eq!(s.expected[0], (2008.59, 34.1412));
}
