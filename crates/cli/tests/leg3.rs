//! Ascent leg 3 (issue 5): the shipped case parses and validates (bad
//! fields named), the problem's Jacobians against finite differences
//! (hsv-fdcheck) in all three engine phases, the adjoint gradients (controls
//! and both switch times) against finite differences of forward sweeps, the
//! terminal targets reached from the guidance-law guess, and the full
//! two-stage solve against the proof targets.
//! Run with `cargo test -p hsv-cli --release --test leg3` (add `-- --ignored`
//! for the full solve).

use std::path::{Path, PathBuf};

use hsv_cli::config::InitialState;
use hsv_cli::legs::leg3::{self, Leg3Section, Leg3Setup, N};
use hsv_dynamics::atmosphere::Atmosphere;
use hsv_dynamics::check::steps7;
use hsv_dynamics::model7::State7;
use hsv_dynamics::vehicle::Vehicle;
use hsv_tpbvp::{Guess, Method, Problem, Sweep, sweep_once};
use nalgebra::{Const, U1};
use num_dual::{Derivative, DualVec};

fn case() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cases/leg3-explicit.toml")
}

/// `[initial_state]` and `[leg3]` of a case text.
fn parse_case(text: &str) -> Result<(InitialState, Leg3Section), String> {
    let doc: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
    let s: InitialState = doc["initial_state"]
        .clone()
        .try_into()
        .map_err(|e: toml::de::Error| e.to_string())?;
    let sec: Leg3Section = doc["leg3"]
        .clone()
        .try_into()
        .map_err(|e: toml::de::Error| e.to_string())?;
    sec.validate("leg3.toml").map_err(|e| e.to_string())?;
    Ok((s, sec))
}

fn load_case() -> (InitialState, Leg3Section) {
    parse_case(&std::fs::read_to_string(case()).unwrap()).unwrap()
}

fn setup_with(sec: &Leg3Section) -> Leg3Setup {
    let (s, _) = load_case();
    let x0 = leg3::initial_state_from(&s, sec);
    leg3::setup(Vehicle::winged_cone(), Atmosphere::default(), x0, sec).unwrap()
}

fn forward(p: &dyn Problem, g: &Guess, gains: &[f64], method: Method) -> (f64, Vec<f64>) {
    let mut g = g.clone();
    let mut s = Sweep::new(p);
    s.forward(
        p,
        &mut g.controls,
        &g.switches,
        &g.params,
        gains,
        method,
        1_000_000,
    )
    .unwrap();
    (s.cost, s.psi.clone())
}

#[test]
fn shipped_case_validates_and_bad_fields_are_named() {
    let text = std::fs::read_to_string(case()).unwrap();
    let (s, sec) = parse_case(&text).unwrap();
    assert_eq!(sec.orbit_altitude_nmi, 110.0);
    // the alpha ceiling defaults to the aero tables' top, the guess's cap to it
    assert_eq!(sec.alpha_max_deg, 12.0);
    assert_eq!(sec.guess_alpha_max_deg, sec.alpha_max_deg);
    assert!((sec.r_target_ft() - (20_925_646.3 + 110.0 * 1852.0 / 0.3048)).abs() < 1e-6);
    assert!(s.mass_lb > 1.0e5);
    // the defaults are the shipped values except where the file says otherwise
    sec.clone().validate("x.toml").unwrap();
    Leg3Section::default().validate("x.toml").unwrap();
    let cases = [
        (
            text.replace("orbit_altitude_nmi = 110.0", "orbit_altitude_nmi = 5.0"),
            vec!["leg3.orbit_altitude_nmi", "[50, 2000]"],
        ),
        (
            text.replace("tol_radius_ft = 10.0", "tol_radius_ft = nan"),
            vec!["leg3.tol_radius_ft", "NaN"],
        ),
        (
            text.replace(
                "guess_airbreathing_shutdown_s = 40.0",
                "guess_airbreathing_shutdown_s = 1.0",
            ),
            vec!["leg3.guess_airbreathing_shutdown_s", "[5, 10000]"],
        ),
        (
            text.replace("\nalpha_max_deg = 12.0", "\nalpha_max_deg = -5.0"),
            vec!["leg3.alpha_max_deg", "[0, 90]"],
        ),
        (
            text.replace("[leg3]\n", "[leg3]\nbogus_field = 1\n"),
            vec!["bogus_field"],
        ),
    ];
    for (t, needles) in cases {
        let e = parse_case(&t).unwrap_err();
        for n in needles {
            assert!(e.contains(n), "`{n}` not in {e}");
        }
    }
}

/// Sample points along the guess (t = 1, 100, 250 s: dense air, the edge of
/// the atmosphere, vacuum), each with its command.
fn samples(st: &Leg3Setup) -> Vec<([f64; N], [f64; 3])> {
    let p = &st.problem;
    let mut g = st.guess.clone();
    let gains = vec![1.0; p.n_inequalities()];
    let sw = sweep_once(p, &mut g, &gains, st.options.method).unwrap();
    let mut out = Vec::new();
    for t in [1.0, 100.0, 250.0] {
        let b = (0..sw.n_boundaries()).find(|b| sw.time(*b) >= t).unwrap();
        let mut x = [0.0; N];
        x.copy_from_slice(sw.state(b));
        let mut u = [0.0; 3];
        g.controls.eval(sw.time(b), &mut u);
        // off the trim warm start and the lag equilibrium
        u[1] += 0.01;
        u[0] += 0.02;
        out.push((x, u));
    }
    out
}

/// f_x, f_u of every phase against Richardson finite differences of f over
/// (x, u); the cutoff, constraint and inequality gradients against central
/// differences.
#[test]
fn jacobians_match_finite_differences() {
    let (_, sec) = load_case();
    let mut seed = sec.clone();
    seed.rocket_throttle_map = "seed".into();
    let mut worst: f64 = 0.0;
    for (sec, st) in [(&sec, setup_with(&sec)), (&seed, setup_with(&seed))] {
        worst = worst.max(jacobian_errors(sec, &st));
    }
    // measured: f_x|f_u <= 1.4e-6 (the edge of the atmosphere, 300 kft: mass
    // flow vs throttle), cutoff 2.8e-9, Psi 7.6e-10, Q gradient 3.6e-6 (dQ/dv3
    // at v3 = -17 ft/s, central-difference noise)
    assert!(worst < 1e-5, "worst error {worst:e}");
}

/// Worst column-scaled error of the problem's Jacobians against finite
/// differences at the guess samples (the `[leg3]` settings `sec`: map and cutoff).
fn jacobian_errors(sec: &Leg3Section, st: &Leg3Setup) -> f64 {
    let p = &st.problem;
    let mut worst: f64 = 0.0;
    eprintln!(
        "rocket_throttle_map {}, cutoff {}",
        sec.rocket_throttle_map, sec.cutoff
    );
    for (x, u) in samples(st) {
        let s7 = steps7(&State7::from_column_slice(&x[..7]));
        let mut z = [0.0; N + 3];
        z[..N].copy_from_slice(&x);
        z[N..].copy_from_slice(&u);
        // steps: x from the dynamics crate's checker steps, the lagged alpha
        // and u_a states and the commands like alpha / u_a, u_R like u_R
        let mut h = [0.0; N + 3];
        h[..7].copy_from_slice(&s7[..7]);
        h[7] = s7[9];
        h[8] = s7[7];
        h[9] = s7[7];
        h[10] = s7[9];
        h[11] = s7[8];
        for phase in 0..3 {
            let mut fx = vec![0.0; N * N];
            let mut fu = vec![0.0; N * 3];
            p.dynamics_jacobians(0.0, &x, &u, phase, &mut fx, &mut fu);
            let mut ana = vec![0.0; N * (N + 3)];
            for r in 0..N {
                for c in 0..N {
                    ana[r * (N + 3) + c] = fx[r * N + c];
                }
                for c in 0..3 {
                    ana[r * (N + 3) + N + c] = fu[r * 3 + c];
                }
            }
            let mut fd = vec![0.0; N * (N + 3)];
            hsv_fdcheck::jacobian(
                &mut |z: &[f64], f: &mut [f64]| p.dynamics(0.0, &z[..N], &z[N..], phase, f),
                &z,
                &h,
                N,
                &mut fd,
            );
            let (e, r, c) = hsv_fdcheck::column_scaled_error(&ana, &fd, N, N + 3, 1e-12);
            eprintln!(
                "h {:.0} ft, phase {phase}: f_x|f_u column-scaled error {e:.2e} at ({r}, {c})",
                x[0] - 20_909_723.0
            );
            worst = worst.max(e);
        }
        // cutoff (Eq V.111) and Psi (Eq V.114), central differences. The cutoff
        // at the path's position with 5000 ft/s more eastward velocity: on this
        // polar path the inertial east speed b is near zero, and with it Omega_r
        // and Omega_mu (~b), whose central differences then carry a truncation
        // error ~ omega r cos(mu) h^2 / b that says nothing about the formula.
        let mut xe = x;
        xe[4] += 5000.0;
        let mut ox = vec![0.0; N];
        p.cutoff_gradient(0.0, &xe, &mut ox);
        let fd = hsv_fdcheck::central_jacobian(|x, o| o[0] = p.cutoff(0.0, x), &xe, 1, 1e-4);
        let (e, _, c) = hsv_fdcheck::column_scaled_error(&ox, &fd, 1, N, 1e-12);
        eprintln!("cutoff gradient error {e:.2e} (column {c})");
        worst = worst.max(e);
        // and the energy cutoff's (the same point, the other cutoff)
        let mut esec = sec.clone();
        esec.cutoff = "energy".into();
        let pe = leg3::Leg3Problem::new(Vehicle::winged_cone(), Atmosphere::default(), p.x0, &esec);
        let mut ox = vec![0.0; N];
        pe.cutoff_gradient(0.0, &xe, &mut ox);
        let fd = hsv_fdcheck::central_jacobian(|x, o| o[0] = pe.cutoff(0.0, x), &xe, 1, 1e-4);
        let (e, _, c) = hsv_fdcheck::column_scaled_error(&ox, &fd, 1, N, 1e-12);
        eprintln!("energy cutoff gradient error {e:.2e} (column {c})");
        worst = worst.max(e);
        let mut px = vec![0.0; 2 * N];
        let mut pt = vec![0.0; 2];
        p.constraints_jacobian(0.0, &x, &mut px, &mut pt);
        let fd = hsv_fdcheck::central_jacobian(|x, o| p.constraints(0.0, x, o), &x, 2, 1e-7);
        let e = hsv_fdcheck::max_rel_error(&px, &fd, 1e-6);
        eprintln!("constraint Jacobian error {e:.2e}");
        worst = worst.max(e);
        // inequalities: the Q row is Q's gradient (checked against central
        // differences of Q itself: Q - Q_D would cancel against 1000 psf far up),
        // the Phi_a row (phases 0-1) by central differences
        let (_, qx) = p.q_and_grad(&x);
        let fd = hsv_fdcheck::central_jacobian(|x, o| o[0] = p.q_and_grad(x).0, &x, 1, 1e-6);
        let (e, _, c) = hsv_fdcheck::column_scaled_error(&qx, &fd, 1, N, 1e-300);
        eprintln!("Q gradient error {e:.2e} (column {c})");
        worst = worst.max(e);
        // and the alpha-ceiling row at the sample and with the flown alpha
        // 3 deg above the ceiling (the penalty's active side)
        let mut xa = x;
        xa[7] = p.alpha_max_rad + 3f64.to_radians();
        for xs in [x, xa] {
            for phase in 0..3 {
                let mut cx = vec![0.0; 3 * N];
                let mut cu = vec![0.0; 3 * 3];
                p.inequality_jacobians(0.0, &xs, &u, phase, &mut cx, &mut cu);
                assert_eq!(&cx[N..2 * N], &p.q_and_grad(&xs).1[..]);
                let fd = hsv_fdcheck::central_jacobian(
                    |x, o| {
                        let mut c = [0.0; 3];
                        p.inequalities(0.0, x, &u, phase, &mut c);
                        o[0] = c[0];
                        o[1] = c[2];
                    },
                    &xs,
                    2,
                    1e-6,
                );
                let mut ana = cx[..N].to_vec();
                ana.extend_from_slice(&cx[2 * N..]);
                let (e, r, c) = hsv_fdcheck::column_scaled_error(&ana, &fd, 2, N, 1e-12);
                eprintln!("phase {phase}: Phi_a | alpha-ceiling rows error {e:.2e} at ({r}, {c})");
                worst = worst.max(e);
            }
            let mut c = [0.0; 3];
            p.inequalities(0.0, &xs, &u, 0, &mut c);
            let above = xs[7] > p.alpha_max_rad;
            assert_eq!(c[2] > 0.0, above, "alpha-ceiling sign at alpha {}", xs[7]);
        }
    }
    worst
}

type D = DualVec<f64, Const<{ N + 3 }>>;

/// `[f_x | f_u]` of `p` at `(x, u)` by dual numbers through
/// `Leg3Problem::dynamics_generic` (the model's `f_generic`, the rocket map
/// generic as well).
fn dual_jacobian(p: &leg3::Leg3Problem, x: &[f64; N], u: &[f64; 3], phase: usize) -> Vec<f64> {
    let d = |v: f64, i: usize| D::new(v, Derivative::derivative_generic(Const::<{ N + 3 }>, U1, i));
    let xd: [D; N] = std::array::from_fn(|i| d(x[i], i));
    let ud: [D; 3] = std::array::from_fn(|i| d(u[i], N + i));
    let f = p.dynamics_generic(&xd, &ud, phase);
    let mut out = vec![0.0; N * (N + 3)];
    for i in 0..N {
        let e = f[i].eps.unwrap_generic(Const::<{ N + 3 }>, U1);
        for c in 0..N + 3 {
            out[i * (N + 3) + c] = e[c];
        }
    }
    out
}

/// The analytic `[f_x | f_u]` (the solver's, with the rocket map's chain
/// rule) against dual numbers of the same `f`, both maps, all three phases,
/// at the guess samples and at a rocket throttle near the coast (`Phi_R =
/// 1e-6`) and at full thrust (`Phi_R = 1`, where the seed map's `u_R = 0`).
#[test]
fn jacobians_match_dual_numbers() {
    let (_, sec) = load_case();
    let mut worst: f64 = 0.0;
    for map in ["sine_squared", "seed"] {
        let mut sec = sec.clone();
        sec.rocket_throttle_map = map.into();
        let st = setup_with(&sec);
        let p = &st.problem;
        for (x, u) in samples(&st) {
            let mut us = vec![u];
            for phi in [1e-6, 1.0] {
                let mut v = u;
                v[2] = p.rocket_map.control(phi);
                us.push(v);
            }
            for u in us {
                for phase in 0..3 {
                    let mut fx = vec![0.0; N * N];
                    let mut fu = vec![0.0; N * 3];
                    p.dynamics_jacobians(0.0, &x, &u, phase, &mut fx, &mut fu);
                    let mut ana = vec![0.0; N * (N + 3)];
                    for r in 0..N {
                        ana[r * (N + 3)..r * (N + 3) + N].copy_from_slice(&fx[r * N..(r + 1) * N]);
                        ana[r * (N + 3) + N..(r + 1) * (N + 3)]
                            .copy_from_slice(&fu[r * 3..(r + 1) * 3]);
                    }
                    let dual = dual_jacobian(p, &x, &u, phase);
                    let (e, r, c) = hsv_fdcheck::column_scaled_error(&ana, &dual, N, N + 3, 1e-12);
                    worst = worst.max(e);
                    if e > 1e-10 {
                        eprintln!(
                            "{map}, phase {phase}, Phi_R {:.2e}: dual error {e:.2e} at ({r}, {c})",
                            p.rocket_throttle(&u)
                        );
                    }
                }
            }
        }
    }
    eprintln!("f_x|f_u against dual numbers: worst column-scaled error {worst:.2e}");
    assert!(worst < 1e-10, "worst error {worst:e}");
}

/// The rocket throttle maps: the sine-squared map reaches a coast and full
/// thrust at finite control with a smooth extremum at both (the seed map
/// only full thrust), both round-trip `control -> throttle`, and the model's
/// `u_R = cot w_R` gives `1/(1 + u_R^2) = sin^2 w_R`; `du_R/dw_R` against a
/// central difference.
#[test]
fn rocket_throttle_maps() {
    use leg3::RocketThrottleMap as Map;
    for phi in [0.0, 1e-6, 0.3, 0.99, 1.0] {
        for map in [Map::SineSquared, Map::Seed] {
            if map == Map::Seed && phi == 0.0 {
                continue;
            }
            let c = map.control(phi);
            assert!(c.is_finite());
            assert!((map.throttle(c) - phi).abs() < 1e-12, "{map:?} {phi}");
            let (u, du) = map.model_u_r(c);
            assert!((1.0 / (1.0 + u * u) - phi).abs() < 1e-12, "{map:?} {phi}");
            if c > 1e-3 {
                let h = 1e-6;
                let fd = (map.model_u_r(c + h).0 - map.model_u_r(c - h).0) / (2.0 * h);
                assert!(
                    (fd - du).abs() < 1e-5 * du.abs().max(1.0),
                    "{map:?} {phi}: {fd} vs {du}"
                );
            }
        }
    }
    // a coast and full thrust at finite control, both stationary points of
    // sin^2 (dPhi/dw = sin 2w)
    let m = Map::SineSquared;
    assert_eq!(m.control(0.0), 0.0);
    assert_eq!(m.throttle(0.0), 0.0);
    assert!((m.control(1.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    let (u0, _) = m.model_u_r(0.0);
    assert!(1.0 / (1.0 + u0 * u0) < 1e-100, "coast fed as u_R = {u0:e}");
    // the seed map needs u_R = 1000 for Phi_R = 1e-6
    assert!((Map::Seed.control(1e-6) - 999.9995).abs() < 1e-3);
}

/// The cutoffs at the perigee of a Hohmann-type transfer from the leg start
/// radius to r_targ: Eq V.95 fires there (the perigee speed exceeds V_c),
/// the energy cutoff does not; on the target circular orbit both are zero.
#[test]
fn cutoffs_on_a_transfer_orbit() {
    let (_, sec) = load_case();
    let mut esec = sec.clone();
    esec.cutoff = "energy".into();
    let st = setup_with(&sec);
    let pv = &st.problem;
    let pe = leg3::Leg3Problem::new(Vehicle::winged_cone(), Atmosphere::default(), pv.x0, &esec);
    let mu = pe.mu_ft3_s2;
    let (r1, r2) = (pv.x0[0], pv.r_target_ft);
    // inertial perigee speed of the transfer ellipse, pointing north (so
    // that the rotation term omega r cos mu sits in v2)
    let vp = (mu * 2.0 * r2 / (r1 * (r1 + r2))).sqrt();
    let mut x = pv.x0;
    let w = pv.models[0].options.planet.omega_rad_s;
    x[3] = vp;
    x[4] = -w * x[0] * x[2].cos();
    x[5] = 0.0;
    eprintln!(
        "perigee {vp:.1} ft/s vs V_c {:.1}: Omega V.95 {:.3e}, energy {:.3e}",
        pv.v_circ_ft_s,
        pv.cutoff(0.0, &x),
        pe.cutoff(0.0, &x)
    );
    assert!(vp > pv.v_circ_ft_s);
    assert!(pv.cutoff(0.0, &x) > 0.0);
    assert!(pe.cutoff(0.0, &x) < 0.0);
    // on the target orbit
    let mut xc = x;
    xc[0] = r2;
    xc[3] = pv.v_circ_ft_s;
    xc[4] = -w * r2 * x[2].cos();
    assert!(pv.cutoff(0.0, &xc).abs() < 1e-12);
    assert!(pe.cutoff(0.0, &xc).abs() < 1e-12);
}

/// The backward sweep's node gradients of J and of both rows of Psi along a
/// smooth direction in all three controls, and the switch-time gradients
/// (Eq V.47: g and M), against central differences of forward sweeps (the
/// cutoff moves with the perturbation).
///
/// The control gradients are the exact discrete (RK4) adjoint's. The
/// switch-time terms are the continuous ones, `-(H+ - H-)`, which the
/// discrete problem's derivative approaches as the step shrinks: measured
/// relative errors of the ignition gradient 1.7e-3 / 6.4e-5 / 1.9e-5 at
/// RK4 steps 1 / 0.5 / 0.25 s before the alpha ceiling; with it (active in
/// dense air on this guess, up to ~28 units, ~800 lb/s of penalty) 4.0e-3 /
/// 9.1e-6 at 1 / 0.25 s, the shutdown's below 2e-6: the 1 s bound is the
/// discretisation's, the 0.25 s one the formula's check.
#[test]
fn adjoint_gradients_match_finite_differences() {
    let ctrl = gradient_errors(1.0);
    let fine = gradient_errors(0.25);
    assert!(ctrl[0] < 1e-5, "control gradients at 1 s steps: {ctrl:?}");
    assert!(ctrl[1] < 6e-3, "switch gradients at 1 s steps: {ctrl:?}");
    assert!(
        fine[0] < 1e-5,
        "control gradients at 0.25 s steps: {fine:?}"
    );
    assert!(fine[1] < 1e-4, "switch gradients at 0.25 s steps: {fine:?}");
}

/// Worst relative errors (controls, switch times) at RK4 step `h` \[s\].
fn gradient_errors(h: f64) -> [f64; 2] {
    let (_, mut sec) = load_case();
    sec.max_step_s = h;
    // the guess commanding up to 40 deg (the shipped case caps it at the
    // 12 deg ceiling): alpha crosses the ceiling in dense air, so the
    // penalty's gradients are in the check (and the switch-time errors
    // quoted above are this guess's)
    sec.guess_alpha_max_deg = 40.0;
    let st = setup_with(&sec);
    let p = &st.problem;
    let method = st.options.method;
    let gains = vec![1.0; p.n_inequalities()];
    let mut g = st.guess.clone();
    let sw = sweep_once(p, &mut g, &gains, method).unwrap();
    let nn = g.controls.n_nodes();
    let m = 3;
    let t_end = g.controls.node_time(nn - 1);
    let du: Vec<f64> = (0..nn * m)
        .map(|k| {
            let t = g.controls.node_time(k / m) / t_end;
            match k % m {
                0 => 0.02 * (3.0 * t).cos(),
                1 => 0.003 * (1.0 + (5.0 * t).sin()),
                _ => 0.05 * (2.0 * t).cos(),
            }
        })
        .collect();
    let pred_j: f64 = sw.g_j.iter().zip(&du).map(|(a, b)| a * b).sum();
    let pred_psi: Vec<f64> = (0..2)
        .map(|c| {
            (0..nn)
                .map(|k| {
                    (0..m)
                        .map(|i| sw.g_psi[(k * 2 + c) * m + i] * du[k * m + i])
                        .sum::<f64>()
                })
                .sum()
        })
        .collect();
    let fd = hsv_fdcheck::central_jacobian(
        |e, out| {
            let mut gg = g.clone();
            for (v, d) in gg.controls.values_mut().iter_mut().zip(&du) {
                *v += e[0] * d;
            }
            let (j, psi) = forward(p, &gg, &gains, method);
            out[0] = j;
            out[1] = psi[0];
            out[2] = psi[1];
        },
        &[0.0],
        3,
        1e-4,
    );
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-9);
    let errs = [
        rel(pred_j, fd[0]),
        rel(pred_psi[0], fd[1]),
        rel(pred_psi[1], fd[2]),
    ];
    eprintln!(
        "step {h} s, controls: dJ {pred_j:.6e} vs {:.6e}, dr {:.6e} vs {:.6e}, dv3 {:.6e} vs {:.6e}: rel {errs:?}",
        fd[0], pred_psi[0], fd[1], pred_psi[1], fd[2]
    );
    let worst_u = errs.iter().copied().fold(0.0, f64::max);
    let mut worst = 0.0f64;
    // switch times: g_i = dJ/dt_si, M(c, i) = dPsi_c/dt_si
    let npi = p.n_switches();
    for i in 0..npi {
        let fd = hsv_fdcheck::central_jacobian(
            |e, out| {
                let mut gg = g.clone();
                gg.switches[i] += e[0];
                let (j, psi) = forward(p, &gg, &gains, method);
                out[0] = j;
                out[1] = psi[0];
                out[2] = psi[1];
            },
            &[0.0],
            3,
            1e-3,
        );
        let ana = [sw.g[i], sw.m_mat[i], sw.m_mat[npi + i]];
        let e: Vec<f64> = (0..3).map(|k| rel(ana[k], fd[k])).collect();
        eprintln!(
            "step {h} s, switch {i}: dJ {:.6e} vs {:.6e}, dr {:.6e} vs {:.6e}, dv3 {:.6e} vs {:.6e}: rel {e:?}",
            ana[0], fd[0], ana[1], fd[1], ana[2], fd[2]
        );
        worst = e.iter().copied().fold(worst, f64::max);
    }
    [worst_u, worst]
}

/// From the guidance-law guess the solver reaches the orbit's terminal
/// conditions (the proof targets) within a few iterations: |r - r_targ| <
/// 100 ft, |v3| < 1 ft/s, inertial speed at the circular speed.
#[test]
fn guess_then_solver_reach_the_orbit_conditions() {
    let (_, mut sec) = load_case();
    sec.continuation_factor = 1.0;
    sec.max_iterations = 25;
    let st = setup_with(&sec);
    let p = &st.problem;
    let (q0, _) = p.q_and_grad(&p.x0);
    assert!((q0 - 1000.0).abs() < 1.0, "Q0 {q0}");
    let (j0, psi0) = forward(p, &st.guess, &[1.0; 3], st.options.method);
    eprintln!("guess: cost {j0:.1} lb, Psi {psi0:?}");
    let sum = leg3::solve_setup(&st, &mut ()).unwrap();
    report(&sum);
    check_orbit(&sum);
}

fn report(sum: &leg3::Leg3Summary) {
    eprintln!(
        "leg 3: converged {} after {} iterations, {:.2} s, propellant {:.1} lb, tau {:.2} s, switches (ignition, shutdown) {:?} s, terminal {:?}, inertial {:.6} vs circular {:.6} ft/s, q max {:.2}, optimality {:.2e}, failure {:?}",
        sum.converged,
        sum.iterations,
        sum.wall_s,
        sum.propellant_lb,
        sum.final_time_s,
        sum.switch_times_s,
        sum.terminal,
        sum.inertial_speed_ft_s,
        sum.circular_speed_ft_s,
        sum.q_max_psf,
        sum.optimality,
        sum.failure
    );
    eprintln!("final state {:?}", sum.final_state);
}

fn check_orbit(sum: &leg3::Leg3Summary) {
    let t = |n: &str| sum.terminal.iter().find(|(k, _)| k == n).unwrap().1;
    assert!(sum.failure.is_none(), "{:?}", sum.failure);
    assert!(
        t("radius_minus_target_ft").abs() < 100.0,
        "{:?}",
        sum.terminal
    );
    assert!(t("v_down_ft_s").abs() < 1.0, "{:?}", sum.terminal);
    let dv = (sum.inertial_speed_ft_s - sum.circular_speed_ft_s).abs();
    assert!(
        dv < 1e-3,
        "inertial speed off the circular speed by {dv} ft/s"
    );
    let [ign, off] = sum.switch_times_s;
    // a shutdown past the cutoff (the air-breathing engine runs to the
    // cutoff) is reported as the solver left it
    assert!(0.0 <= ign && ign <= off && ign <= sum.final_time_s);
    assert!(sum.propellant_lb > 30_000.0 && sum.propellant_lb < 80_000.0);
    assert!(sum.q_max_psf < 1005.0);
}

/// The shipped case end to end: leg 1 and leg 2 solved on the way
/// (`data/cases/leg3.toml`, `[start] previous_leg_config = "leg2.toml"`),
/// then the leg-3 stages. Slow (~10 s): see docs/LEGS.md ("Leg 3") for the
/// measured iterations, time and the optimality measure. NOT converged: the
/// iteration limit stops a descent that still pays (the cost falls ~1
/// lb/iteration toward a burn-coast-burn ascent, see "Gaps"), so this asserts
/// the terminal targets and the propellant of the staged solve (58,707 lb
/// measured; 65,810 lb before the rocket map and the staging changes), not
/// `converged`.
#[test]
#[ignore]
fn leg3_reaches_orbit() {
    let cfg = hsv_cli::config::LegConfig::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cases/leg3.toml"),
    )
    .unwrap();
    let mut costs = Vec::new();
    let mut obs = |r: &hsv_tpbvp::IterationRecord| {
        if r.iteration.is_multiple_of(100) {
            eprintln!(
                "it {} cost {:.2} tau {:.2} viol {:.3e} opt {:.3e} trust {:.2e}",
                r.iteration, r.cost, r.final_time, r.violation, r.optimality, r.trust
            )
        }
        // leg 3's records only (legs 1-2 report through the same observer)
        if r.cost < 100_000.0 {
            costs.push(r.cost);
        }
    };
    let (st, sum) = leg3::solve_config_with_setup(&cfg, &mut obs).unwrap();
    let n = costs.len();
    if n > 100 {
        eprintln!(
            "cost {:.2} -> {:.2} lb over the last 100 records: {:.3} lb/iteration",
            costs[n - 101],
            costs[n - 1],
            (costs[n - 101] - costs[n - 1]) / 100.0
        );
    }
    if n > 700 {
        eprintln!(
            "first stage, its last 100 records: {:.2} -> {:.2} lb, {:.3} lb/iteration",
            costs[n - 402],
            costs[n - 302],
            (costs[n - 402] - costs[n - 302]) / 100.0
        );
    }
    let leg2 = sum.previous.as_ref().expect("leg 2 solved on the way");
    assert!(leg2.converged && leg2.previous.is_some());
    // leg 3 starts from leg 2's end state verbatim
    assert_eq!(st.problem.x0, leg2.x_final);
    let (j0, _) = forward(&st.problem, &st.guess, &[1.0; 3], st.options.method);
    report(&sum);
    check_orbit(&sum);
    assert!(sum.cost_lb < j0, "no improvement on the guess ({j0} lb)");
    assert!(
        sum.propellant_lb < 62_000.0,
        "propellant {} lb",
        sum.propellant_lb
    );
}

/// The pole check: the leg-2 end of the shipped legs (hsv solve --leg 2
/// data/cases/leg2.toml --json, final_state) is past the apex of its great
/// circle (inclination 88.5 deg) heading south; the explicit case (45 deg N,
/// inertial heading due north) heads for the pole itself (90 deg) but its
/// leg ends near 64 deg N, so its guess path stays clear.
/// The leg-2 end of the shipped legs (hsv solve --leg 2 data/cases/leg2.toml
/// --json, final_state).
const LEG2_END: [f64; N] = [
    21_050_996.97,
    439.227 * std::f64::consts::PI / 180.0,
    83.660_558 * std::f64::consts::PI / 180.0,
    -19_482.162,
    4_521.622,
    -17.234,
    164_964.3 / 32.174,
    1.17 * std::f64::consts::PI / 180.0,
    1.025_183, // sqrt(1.051)
];

#[test]
fn pole_clearance_of_the_starts() {
    let (_, sec) = load_case();
    let x2 = LEG2_END;
    let p = leg3::Leg3Problem::new(Vehicle::winged_cone(), Atmosphere::default(), x2, &sec);
    let (apex, poleward) = leg3::pole_clearance(&p, &x2);
    eprintln!("leg-2 end: apex {apex:.3} deg, poleward {poleward}");
    assert!(
        (apex - 88.52).abs() < 0.02 && !poleward,
        "{apex} {poleward}"
    );
    let st = setup_with(&sec);
    let (apex, poleward) = leg3::pole_clearance(&st.problem, &st.problem.x0);
    assert!(apex > 89.9 && poleward, "{apex} {poleward}");
    // heading 1 deg further north from 88.5 deg: refused with one line
    let mut x = x2;
    x[2] = 88.5_f64.to_radians();
    x[3] = 19_482.162;
    let e = leg3::setup(Vehicle::winged_cone(), Atmosphere::default(), x, &sec).unwrap_err();
    assert!(e.to_string().contains("pole"), "{e}");
}

/// Diagnostic (ignored): where the optimality measure sits after a solve of
/// the explicit case (or, with `LEG3_FROM_LEG2=1`, of the shipped leg-2 end),
/// the cost fall, the largest inertial horizontal speed before the cutoff and
/// a trajectory table. Settings from the environment: `LEG3_IT` (final
/// stage), `LEG3_CONT_IT`, `LEG3_CONT` (first stage), `LEG3_MAP`,
/// `LEG3_CUTOFF`, `LEG3_LAW`, `LEG3_QN`, `LEG3_INTERVALS`, `LEG3_EVERY`
/// (print every n-th iteration record). docs/LEGS.md ("Leg 3") quotes its
/// runs.
#[test]
#[ignore]
fn leg3_optimality_breakdown() {
    let (_, mut sec) = load_case();
    sec.max_iterations = std::env::var("LEG3_IT").map_or(300, |v| v.parse().unwrap());
    if let Ok(m) = std::env::var("LEG3_MAP") {
        sec.rocket_throttle_map = m;
    }
    if let Ok(v) = std::env::var("LEG3_CONT_IT") {
        sec.continuation_iterations = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("LEG3_CONT") {
        sec.continuation_factor = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("LEG3_INTERVALS") {
        sec.intervals = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("LEG3_QN") {
        sec.quasi_newton = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("LEG3_LAW") {
        sec.guess_law = v;
    }
    if let Ok(v) = std::env::var("LEG3_CUTOFF") {
        sec.cutoff = v;
    }
    let every: usize = std::env::var("LEG3_EVERY").map_or(usize::MAX, |v| v.parse().unwrap());
    let st = if std::env::var_os("LEG3_FROM_LEG2").is_some() {
        leg3::setup(
            Vehicle::winged_cone(),
            Atmosphere::default(),
            LEG2_END,
            &sec,
        )
        .unwrap()
    } else {
        setup_with(&sec)
    };
    {
        let (j0, psi0) = forward(&st.problem, &st.guess, &[1.0; 3], st.options.method);
        let nn = st.guess.controls.n_nodes();
        eprintln!(
            "guess: cost {j0:.1} lb, Psi {psi0:?}, duration {:.1} s",
            st.guess.controls.node_time(nn - 1)
        );
    }
    let mut costs = vec![];
    let mut obs = |r: &hsv_tpbvp::IterationRecord| {
        if r.iteration.is_multiple_of(every) {
            eprintln!(
                "it {} cost {:.3} tau {:.2} viol {:.2e} opt {:.3e} alpha {:.2e} trust {:.2e} rej {}",
                r.iteration,
                r.cost,
                r.final_time,
                r.violation,
                r.optimality / 1e4,
                r.alpha,
                r.trust,
                r.rejections
            );
        }
        costs.push(r.cost)
    };
    let sum = leg3::solve_setup(&st, &mut obs).unwrap();
    report(&sum);
    // the cost's fall per iteration over the last 100 iterations (all stages)
    let n = costs.len();
    if n > 100 {
        eprintln!(
            "cost {:.2} -> {:.2} lb over the last 100 of {n} iterations: {:.4} lb/iteration",
            costs[n - 101],
            costs[n - 1],
            (costs[n - 101] - costs[n - 1]) / 100.0
        );
    }
    let p = &st.problem;
    let sol = &sum.solution;
    let mut g = Guess {
        controls: sol.controls.clone(),
        switches: sol.switches.clone(),
        params: sol.params.clone(),
    };
    let gains = vec![1.0; p.n_inequalities()];
    let sw = sweep_once(p, &mut g, &gains, st.options.method).unwrap();
    let w = hsv_tpbvp::Weights::identity(&p.scales(), g.controls.n_nodes());
    let inf = hsv_tpbvp::correction::influence(&sw, &w, 3, 2);
    let nn = g.controls.n_nodes();
    let mut per = [0.0; 3];
    let mut by_time = vec![[0.0; 3]; 10];
    for k in 0..nn {
        let wk = sw.mass[k];
        if wk <= 0.0 {
            continue;
        }
        for i in 0..3 {
            let pg = sw.g_j[k * 3 + i]
                - (0..2)
                    .map(|c| sw.g_psi[(k * 2 + c) * 3 + i] * (-inf.nu[c]))
                    .sum::<f64>();
            let v = pg * w.u[k * 9 + i * 3 + i] * pg / wk;
            per[i] += v;
            by_time[(k * 10 / nn).min(9)][i] += v;
        }
    }
    let mut sws = vec![];
    for i in 0..p.n_switches() {
        let r = sw.g[i]
            - (0..2)
                .map(|c| sw.m_mat[c * p.n_switches() + i] * (-inf.nu[c]))
                .sum::<f64>();
        sws.push((r, r * w.v[i] * r));
    }
    eprintln!(
        "Q {:.4e}: controls (u_a, alpha, u_R) {per:?}, switches (grad, part) {sws:?}",
        inf.optimality
    );
    for (i, b) in by_time.iter().enumerate() {
        eprintln!("decile {i}: {b:?}");
    }
    // the largest inertial horizontal speed before the cutoff (the cutoff
    // is its first crossing of V_c)
    let mut vh_max = (0.0f64, 0.0f64);
    for b in 0..sw.n_boundaries().saturating_sub(5) {
        let (a, c) = p.inertial_horizontal(sw.state(b));
        if a.hypot(c) > vh_max.0 {
            vh_max = (a.hypot(c), sw.time(b));
        }
    }
    eprintln!(
        "largest inertial horizontal speed before the last 5 steps: {:.1} ft/s at t = {:.1} s (V_c {:.1})",
        vh_max.0, vh_max.1, p.v_circ_ft_s
    );
    // the flown alpha against its ceiling and the rocket throttle, every 5 s
    let mut next = 0.0;
    for b in 0..sw.n_boundaries() {
        let t = sw.time(b);
        if t < next {
            continue;
        }
        next += if t < 60.0 { 5.0 } else { 25.0 };
        let x = sw.state(b);
        let mut u = [0.0; 3];
        g.controls.eval(t, &mut u);
        let mut c = [0.0; 3];
        p.inequalities(t, x, &u, 0, &mut c);
        eprintln!(
            "t {t:6.1} s: h {:7.0} ft, v_h,i {:8.1} ft/s, Q {:7.1} psf, alpha {:6.2} deg, ceiling c {:8.3}, Phi_R {:.3}",
            x[0] - 20_909_723.0,
            {
                let (a, c) = p.inertial_horizontal(x);
                a.hypot(c)
            },
            p.q_and_grad(x).0,
            x[7].to_degrees(),
            c[2],
            p.rocket_throttle(&u)
        );
    }
}
