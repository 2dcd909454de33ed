//! The full-trajectory 9-state problem (issue 5, docs/LEGS.md "Full
//! trajectory"): f_x and f_u with the pitch and dynamic-pressure loops against
//! Richardson finite differences (hsv-fdcheck) and num-dual; the terminal,
//! cutoff and inequality gradients; the backward sweep's node gradients
//! against finite differences of forward sweeps; and a short-horizon solve
//! (the first 1000 ft/s of leg 2 on the 9-state model, started from the legs'
//! guess). Run with `cargo test -p hsv-cli --release --test full`.

use std::path::{Path, PathBuf};

use hsv_cli::config::LegConfig;
use hsv_cli::legs::full::{self, FullConfig, FullProblem, FullSetup, JoinedLegs, M, N};
use hsv_tpbvp::{Guess, Method, Problem, Sweep, sweep_once};
use nalgebra::{Const, U1};
use num_dual::{Derivative, DualVec};

fn cases() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cases")
}

/// Leg 2 from leg 1's end to 3000 ft/s (leg 1 solved on the way), joined,
/// with its leg problem and propellant.
fn short_legs() -> (JoinedLegs, hsv_cli::legs::LegProblem, f64) {
    let text = std::fs::read_to_string(cases().join("leg2.toml"))
        .unwrap()
        .replace("v_target_ft_s = 20000.0", "v_target_ft_s = 3000.0")
        .replace("intervals = 400", "intervals = 40");
    let mut cfg = LegConfig::parse(&text, "leg2-short.toml").unwrap();
    cfg.dir = cases();
    let (lst, l2) = hsv_cli::legs::solve_config_with_setup(cfg, &mut ()).unwrap();
    assert!(l2.converged, "{:?}", l2.failure);
    let j = JoinedLegs::new(&[&l2], &lst.problem);
    (j, lst.problem, l2.propellant_lb)
}

/// An orbit-target problem (switch times, the gimbal loop) on the short
/// legs: the rocket lit at 8 s (Phi_R = 0.92), the
/// air-breathing shutdown at `t_off`, the "orbit" a cutoff at the legs'
/// final inertial horizontal speed with `Psi = (r - r_final - 100 ft, v3)`:
/// the machinery of the takeoff-to-orbit problem over 25 s instead of 2400 s.
fn orbit_legs(t_off: f64) -> (JoinedLegs, hsv_cli::legs::LegProblem) {
    let (mut j, lp, _) = short_legs();
    let xf = *j.x.last().unwrap();
    let w = lp.model.options.planet.omega_rad_s;
    let vc = xf[3].hypot(xf[4] + w * xf[0] * xf[2].cos());
    j.orbit = Some((xf[0] + 100.0, vc));
    j.switch_times_s = Some([8.0, t_off]);
    for v in j.rocket_throttle.iter_mut() {
        *v = 0.92;
    }
    (j, lp)
}

fn orbit_config() -> FullConfig {
    FullConfig::parse(
        "[full]\nlegs_config = \"leg3.toml\"\nintervals = 40\n",
        "full-orbit-short.toml",
    )
    .unwrap()
}

/// Leg 2 from leg 1's end to 3000 ft/s (leg 1 solved on the way), joined,
/// and the full problem to the same cutoff with `Psi = (Q - Q_D, dQ/dt)`.
fn short_setup(extra: &str) -> (FullSetup, f64) {
    let (j, lp, prop) = short_legs();
    let fc = FullConfig::parse(
        &format!(
            "[full]\nlegs_config = \"leg2.toml\"\nv_target_ft_s = 3000.0\nintervals = 40\n{extra}"
        ),
        "full-short.toml",
    )
    .unwrap();
    let st = full::setup_from_legs(fc, j, &lp, 0.0).unwrap();
    (st, prop)
}

type D = DualVec<f64, Const<{ N + M }>>;

fn dual_jacobian(p: &FullProblem, z: &[f64], phase: usize) -> Vec<f64> {
    let zd: Vec<D> = z
        .iter()
        .enumerate()
        .map(|(i, &v)| D::new(v, Derivative::derivative_generic(Const::<{ N + M }>, U1, i)))
        .collect();
    let x: [D; N] = std::array::from_fn(|i| zd[i]);
    let u: [D; M] = std::array::from_fn(|i| zd[N + i]);
    let f = p.f_generic(&x, &u, phase);
    let mut out = vec![0.0; N * (N + M)];
    for i in 0..N {
        let e = f[i].eps.unwrap_generic(Const::<{ N + M }>, U1);
        for c in 0..N + M {
            out[i * (N + M) + c] = e[c];
        }
    }
    out
}

/// Sample points along the guess's forward sweep, each with its control,
/// moved off the lag equilibria and the trim.
fn samples(st: &FullSetup) -> Vec<([f64; N], [f64; M])> {
    let p = &st.problem;
    let mut g = st.guess.clone();
    let sw = sweep_once(p, &mut g, &[1.0; 6], st.options.method).unwrap();
    let nb = sw.n_boundaries();
    [1, nb / 3, nb - 2]
        .iter()
        .map(|&b| {
            let mut x = [0.0; N];
            x.copy_from_slice(sw.state(b));
            let mut u = [0.0; M];
            g.controls.eval(sw.time(b), &mut u);
            u[0] += 0.02;
            u[1] += 0.05;
            u[2] += 0.003;
            u[3] += 0.002;
            x[7] += 0.01;
            x[10] += 0.005;
            x[11] += 0.002;
            (x, u)
        })
        .collect()
}

/// [f_x | f_u] against Richardson differences and num-dual at three points
/// of the guess (one in the Q-hold blend 1800-2200 ft/s), plus the terminal,
/// cutoff and inequality gradients against central differences.
#[test]
fn jacobians_match_finite_differences_and_dual_numbers() {
    let (st, _) = short_setup("");
    check_jacobians(&st.problem, &samples(&st), &[0]);
}

/// As [`jacobians_match_finite_differences_and_dual_numbers`] for the orbit
/// target in all three phases (air-breathing with the hold; both engines with
/// the gimbal loop; rocket only), the Q-weighted alpha floor included.
#[test]
fn orbit_target_jacobians_match_in_every_phase() {
    let (st, _) = short_setup("");
    let (j, lp) = orbit_legs(18.0);
    let p = full::problem_for(&orbit_config().full, &lp, &j);
    assert!(matches!(p.target, full::Target::Orbit { .. }));
    // a rocket throttle control inside the map's range (Phi_R = sin^2 0.35 = 0.12)
    let pts: Vec<_> = samples(&st)
        .into_iter()
        .map(|(x, mut u)| {
            u[1] = 0.35;
            (x, u)
        })
        .collect();
    check_jacobians(&p, &pts, &[0, 1, 2]);
}

fn check_jacobians(p: &FullProblem, samples: &[([f64; N], [f64; M])], phases: &[usize]) {
    let (mut worst_fd, mut worst_dual, mut worst_other) = (0.0f64, 0.0f64, 0.0f64);
    for (phase, (x, u)) in phases
        .iter()
        .flat_map(|&ph| samples.iter().map(move |&s| (ph, s)))
    {
        let mut fx = vec![0.0; N * N];
        let mut fu = vec![0.0; N * M];
        p.dynamics_jacobians(0.0, &x, &u, phase, &mut fx, &mut fu);
        let mut ana = vec![0.0; N * (N + M)];
        for r in 0..N {
            ana[r * (N + M)..r * (N + M) + N].copy_from_slice(&fx[r * N..(r + 1) * N]);
            ana[r * (N + M) + N..(r + 1) * (N + M)].copy_from_slice(&fu[r * M..(r + 1) * M]);
        }
        let mut z = [0.0; N + M];
        z[..N].copy_from_slice(&x);
        z[N..].copy_from_slice(&u);
        // steps: position/velocity/mass as the dynamics crate's checker,
        // angles 1e-4 rad, rates 1e-4 rad/s, throttle controls 1e-4
        let h = [
            1.0, 1e-6, 1e-6, 1e-2, 1e-2, 1e-2, 1e-4, 1e-4, 1e-2, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4,
            1e-4, 1e-4,
        ];
        let mut fd = vec![0.0; N * (N + M)];
        hsv_fdcheck::jacobian(
            &mut |z: &[f64], f: &mut [f64]| p.dynamics(0.0, &z[..N], &z[N..], phase, f),
            &z,
            &h,
            N,
            &mut fd,
        );
        let (e_fd, r, c) = hsv_fdcheck::column_scaled_error(&ana, &fd, N, N + M, 1e-12);
        let dual = dual_jacobian(p, &z, phase);
        let (e_d, rd, cd) = hsv_fdcheck::column_scaled_error(&ana, &dual, N, N + M, 1e-300);
        eprintln!(
            "phase {phase}, V {:.0} ft/s: [f_x|f_u] vs Richardson {e_fd:.2e} at ({r},{c}), vs num-dual {e_d:.2e} at ({rd},{cd})",
            (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt()
        );
        worst_fd = worst_fd.max(e_fd);
        worst_dual = worst_dual.max(e_d);
        // terminal constraints (Q - Q_D, dQ/dt), cutoff, inequalities
        let mut px = vec![0.0; 2 * N];
        let mut pt = vec![0.0; 2];
        p.constraints_jacobian(0.0, &x, &mut px, &mut pt);
        let mut fdp = vec![0.0; 2 * N];
        hsv_fdcheck::jacobian(
            &mut |x: &[f64], o: &mut [f64]| p.constraints(0.0, x, o),
            &x,
            &h[..N],
            2,
            &mut fdp,
        );
        let (e, _, c) = hsv_fdcheck::column_scaled_error(&px, &fdp, 2, N, 1e-12);
        eprintln!("  Psi_x error {e:.2e} (column {c})");
        worst_other = worst_other.max(e);
        let mut ox = vec![0.0; N];
        p.cutoff_gradient(0.0, &x, &mut ox);
        let fdo = hsv_fdcheck::central_jacobian(|x, o| o[0] = p.cutoff(0.0, x), &x, 1, 1e-6);
        let (e, _, _) = hsv_fdcheck::column_scaled_error(&ox, &fdo, 1, N, 1e-12);
        worst_other = worst_other.max(e);
        let mut cx = vec![0.0; 6 * N];
        let mut cu = vec![0.0; 6 * M];
        p.inequality_jacobians(0.0, &x, &u, phase, &mut cx, &mut cu);
        let mut fdc = vec![0.0; 6 * N];
        hsv_fdcheck::jacobian(
            &mut |x: &[f64], o: &mut [f64]| p.inequalities(0.0, x, &u, phase, o),
            &x,
            &h[..N],
            6,
            &mut fdc,
        );
        let (e, r, c) = hsv_fdcheck::column_scaled_error(&cx, &fdc, 6, N, 1e-12);
        eprintln!("  inequality Jacobian error {e:.2e} at ({r},{c})");
        worst_other = worst_other.max(e);
    }
    assert!(worst_dual < 1e-10, "num-dual {worst_dual:e}");
    assert!(worst_fd < 1e-5, "finite differences {worst_fd:e}");
    assert!(
        worst_other < 1e-5,
        "Psi/cutoff/inequalities {worst_other:e}"
    );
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
        10_000_000,
    )
    .unwrap();
    (s.cost, s.psi.clone())
}

/// A smooth direction over the control nodes: `amp[i] * shape_i(t)` for
/// control `i` (`t` scaled to [0, 1] over the history).
fn direction(g: &Guess, amp: [f64; M]) -> Vec<f64> {
    let nn = g.controls.n_nodes();
    let t_end = g.controls.node_time(nn - 1);
    (0..nn * M)
        .map(|k| {
            let t = g.controls.node_time(k / M) / t_end;
            amp[k % M]
                * match k % M {
                    0 => (3.0 * t).cos(),
                    1 => (2.0 * t).sin(),
                    2 => 1.0 + (5.0 * t).sin(),
                    _ => (4.0 * t).cos(),
                }
        })
        .collect()
}

/// The sweep's predicted changes `(dJ, dPsi_0, dPsi_1)` along `du`.
fn predicted(sw: &Sweep, du: &[f64]) -> [f64; 3] {
    let nn = du.len() / M;
    let psi = |c: usize| -> f64 {
        (0..nn)
            .map(|k| {
                (0..M)
                    .map(|i| sw.g_psi[(k * 2 + c) * M + i] * du[k * M + i])
                    .sum::<f64>()
            })
            .sum()
    };
    [
        sw.g_j.iter().zip(du).map(|(a, b)| a * b).sum(),
        psi(0),
        psi(1),
    ]
}

/// `(J, Psi_0, Psi_1)` of a forward sweep with the controls moved by `e du`.
fn moved(
    p: &dyn Problem,
    g: &Guess,
    du: &[f64],
    e: f64,
    gains: &[f64],
    method: Method,
) -> [f64; 3] {
    let mut gg = g.clone();
    for (v, d) in gg.controls.values_mut().iter_mut().zip(du) {
        *v += e * d;
    }
    let (j, psi) = forward(p, &gg, gains, method);
    [j, psi[0], psi[1]]
}

/// The backward sweep's node gradients of J, Q - Q_D and dQ/dt along a smooth
/// direction in the controls against Richardson differences of forward sweeps
/// (the cutoff moving), with every loop on.
#[test]
fn adjoint_gradients_match_finite_differences() {
    let (st, _) = short_setup("");
    let p = &st.problem;
    let method = st.options.method;
    let gains = vec![1.0; p.n_inequalities()];
    let mut g = st.guess.clone();
    let sw = sweep_once(p, &mut g, &gains, method).unwrap();
    let du = direction(&g, [0.02, 0.0, 0.002, 0.0]);
    let [pred_j, pred0, pred1] = predicted(&sw, &du);
    let pred = [pred0, pred1];
    let mut fd = vec![0.0; 3];
    let step: f64 = std::env::var("FULL_FD_STEP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1e-3);
    hsv_fdcheck::jacobian(
        &mut |e: &[f64], out: &mut [f64]| {
            out.copy_from_slice(&moved(p, &g, &du, e[0], &gains, method));
        },
        &[0.0],
        &[step],
        3,
        &mut fd,
    );
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-9);
    let errs = [rel(pred_j, fd[0]), rel(pred[0], fd[1]), rel(pred[1], fd[2])];
    eprintln!(
        "dJ {pred_j:.6e} vs {:.6e}, dQ {:.6e} vs {:.6e}, dQdot {:.6e} vs {:.6e}: relative errors {errs:?}",
        fd[0], pred[0], fd[1], pred[1], fd[2]
    );
    // measured (Richardson steps 1e-1 / 1e-2 / 1e-3): dJ 1.1e-5 / 3.8e-7 / 1.7e-7,
    // dQ 6.8e-8 / 2.1e-7 / 4.0e-8, d(dQ/dt) 5.0e-7 / 8.0e-7 / 9.4e-8 (with the
    // time-based guess; the tracking-law guess left a 7e-6 dQ/dt residue)
    assert!(errs.iter().all(|&e| e < 2e-6), "{errs:?}");
}

/// The orbit target's gradients: node gradients of J, r - r_targ and v3
/// along a smooth direction in all four controls (the gimbal loop acting in
/// the rocket phases), and the switch-time gradients of Eq V.47 (ignition and
/// air-breathing shutdown, `g_i = dJ/dt_si`, `M(c, i) = dPsi_c/dt_si`),
/// against central differences of forward sweeps (the cutoff moving).
#[test]
fn orbit_target_adjoint_gradients_match_finite_differences() {
    // the air-breathing shutdown past the cutoff, as in the shipped case
    // (in dense air the rocket alone does not accelerate the vehicle)
    let (j, lp) = orbit_legs(1000.0);
    let st = full::setup_from_legs(orbit_config(), j, &lp, 0.0).unwrap();
    let p = &st.problem;
    let method = st.options.method;
    let gains = vec![1.0; p.n_inequalities()];
    let mut g = st.guess.clone();
    assert_eq!(g.switches, vec![8.0, 1000.0]);
    let sw = sweep_once(p, &mut g, &gains, method).unwrap();
    eprintln!("cutoff at {:.2} s", sw.tau);
    assert!(sw.tau > 10.0 && sw.tau < 1000.0, "cutoff {} s", sw.tau);
    let du = direction(&g, [0.02, 0.05, 0.002, 0.002]);
    let [pred_j, pred0, pred1] = predicted(&sw, &du);
    let pred = [pred0, pred1];
    let fd = hsv_fdcheck::central_jacobian(
        |e, out| out.copy_from_slice(&moved(p, &g, &du, e[0], &gains, method)),
        &[0.0],
        3,
        1e-3,
    );
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-9);
    let errs = [rel(pred_j, fd[0]), rel(pred[0], fd[1]), rel(pred[1], fd[2])];
    eprintln!(
        "controls: dJ {pred_j:.6e} vs {:.6e}, dr {:.6e} vs {:.6e}, dv3 {:.6e} vs {:.6e}: relative errors {errs:?}",
        fd[0], pred[0], fd[1], pred[1], fd[2]
    );
    let npi = p.n_switches();
    let mut worst_sw = 0.0f64;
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
            "switch {i}: dJ {:.6e} vs {:.6e}, dr {:.6e} vs {:.6e}, dv3 {:.6e} vs {:.6e}: rel {e:?}",
            ana[0], fd[0], ana[1], fd[1], ana[2], fd[2]
        );
        worst_sw = e.iter().copied().fold(worst_sw, f64::max);
    }
    assert!(errs.iter().all(|&e| e < 1e-5), "{errs:?}");
    assert!(worst_sw < 1e-3, "switch-time gradients {worst_sw:e}");
}

/// The short horizon solved on the 9-state model: terminal Q and dQ/dt met,
/// Q never above Q_D + 5 psf, the elevon inside its limits, and the
/// propellant not above the 7-state leg's over the same speed range.
#[test]
fn short_horizon_solve_meets_the_terminal_conditions() {
    let (st, leg_prop) = short_setup("max_iterations = 40\ntol_optimality = 1e-9\n");
    let sum = full::solve_setup(&st, &mut ()).unwrap();
    eprintln!("{}", sum.to_json(None));
    let t = |n: &str| sum.terminal.iter().find(|(k, _)| k == n).unwrap().1;
    assert!(sum.failure.is_none(), "{:?}", sum.failure);
    assert!(t("q_minus_q_target_psf").abs() < 1.0, "{:?}", sum.terminal);
    assert!(t("qdot_psf_s").abs() < 0.5, "{:?}", sum.terminal);
    assert!(sum.q_max_psf < 1005.0, "q max {}", sum.q_max_psf);
    assert!(sum.elevon_range_deg[0] > -20.5 && sum.elevon_range_deg[1] < 20.5);
    eprintln!(
        "propellant {:.1} lb vs the 7-state leg {:.1} lb",
        sum.propellant_lb, leg_prop
    );
    assert!(sum.propellant_lb <= leg_prop * 1.01);
}

#[test]
fn config_fields_are_validated_and_named() {
    let ok = "[full]\nlegs_config = \"leg2.toml\"\n";
    FullConfig::parse(ok, "f.toml").unwrap();
    let e = FullConfig::parse(&format!("{ok}max_step_s = 0.0\n"), "f.toml").unwrap_err();
    assert!(e.to_string().contains("full.max_step_s"), "{e}");
    let e = FullConfig::parse(&format!("{ok}bogus = 1\n"), "f.toml").unwrap_err();
    assert!(e.to_string().contains("bogus"), "{e}");
    let e = FullConfig::parse("[full]\nlegs_config = \"\"\n", "f.toml").unwrap_err();
    assert!(e.to_string().contains("full.legs_config"), "{e}");
    let shipped = std::fs::read_to_string(cases().join("full.toml")).unwrap();
    FullConfig::parse(&shipped, "full.toml").unwrap();
}

/// The short-period derivatives (M_alpha, M_q, M_delta) along the solved legs
/// 1 and 2 (the table of docs/LEGS.md, "Pitch-loop gains"): the 7-state
/// solution with its trim elevon evaluated on the 9-state model's Jacobian.
/// Prints only (about 10 s: legs 1 and 2 are solved).
#[test]
#[ignore]
fn short_period_derivatives_along_the_legs() {
    use hsv_cli::histories::ChannelSource;
    use hsv_dynamics::model9::{Control9, State9};
    let cfg = LegConfig::load(&cases().join("leg2.toml")).unwrap();
    let (st, l2) = hsv_cli::legs::solve_config_with_setup(cfg, &mut ()).unwrap();
    let l1 = l2.previous.as_deref().unwrap();
    let p = &st.problem;
    let m9 = hsv_dynamics::model9::Model9::new(p.model.vehicle.clone(), p.model.options);
    let mut ctx = hsv_dynamics::EvalContext::new();
    let names = p.derived_names();
    let ide = names.iter().position(|n| n == "elevon_deg").unwrap();
    let mut d = vec![0.0; names.len()];
    for (leg, s) in [(1, &l1.solution), (2, &l2.solution)] {
        let nb = s.times.len();
        for b in (0..nb).step_by((nb / 12).max(1)) {
            let x = &s.states[b * 9..b * 9 + 9];
            let u = &s.control_values[b * 2..b * 2 + 2];
            p.derived(s.times[b], x, u, 0, &mut d).unwrap();
            let gamma = (-x[5] / x[3].hypot(x[4])).atan();
            let x9 = State9::from([x[0], x[1], x[2], x[3], x[4], x[5], x[7] + gamma, 0.0, x[6]]);
            let u9 = Control9::from([x[8], 0.0, d[ide].to_radians(), 0.0]);
            let e = m9.eval(&x9, &u9, &mut ctx);
            eprintln!(
                "leg {leg} t {:7.1} s Mach {:5.2} Q {:6.1} psf: M_alpha {:+.3e} M_q {:+.3e} M_delta {:+.3e} 1/s^2, 1/s, 1/s^2",
                s.times[b],
                d[1],
                d[2],
                e.fx[(7, 6)],
                e.fx[(7, 7)],
                e.fu[(7, 2)]
            );
        }
    }
}

/// The shipped full trajectories, legs solved on the way (slow: 1.5 min to
/// orbit, 3-4 min for legs 1-2 joined, on the 2-core machine; `cargo test -p hsv-cli --release --test full
/// -- --ignored shipped`): the 9-state solve's propellant does not exceed
/// the sum over the legs it starts from, and its terminal conditions, Q
/// limit and elevon limits hold.
fn shipped_full(file: &str) -> full::FullSummary {
    let cfg = FullConfig::load(&cases().join(file)).unwrap();
    let (_, sum) = full::solve_config(cfg, &mut ()).unwrap();
    eprintln!(
        "{file}: propellant {:.1} lb (legs {:.1} lb = {:?}), converged {}, {} iterations, optimality {:.2e}, failure {:?}, terminal {:?}, switches {:?}, q max {:.2}, elevon {:?}, wall {:.1} s (+ legs {:.1} s)",
        sum.propellant_lb,
        sum.legs_sum_propellant_lb,
        sum.legs_propellant_lb,
        sum.converged,
        sum.iterations,
        sum.optimality,
        sum.failure,
        sum.terminal,
        sum.switch_times_s,
        sum.q_max_psf,
        sum.elevon_range_deg,
        sum.wall_s,
        sum.legs_wall_s
    );
    assert!(
        sum.propellant_lb <= sum.legs_sum_propellant_lb,
        "{} > {}",
        sum.propellant_lb,
        sum.legs_sum_propellant_lb
    );
    assert!(sum.q_max_psf < 1005.0, "q max {}", sum.q_max_psf);
    assert!(sum.elevon_range_deg[0] > -20.5 && sum.elevon_range_deg[1] < 20.5);
    sum
}

#[test]
#[ignore]
fn shipped_full_trajectory_to_orbit_beats_the_legs() {
    let sum = shipped_full("full.toml");
    let t = |n: &str| sum.terminal.iter().find(|(k, _)| k == n).unwrap().1;
    assert_eq!(sum.target, "orbit");
    assert!(
        t("radius_minus_target_ft").abs() < 100.0,
        "{:?}",
        sum.terminal
    );
    assert!(t("v_down_ft_s").abs() < 1.0, "{:?}", sum.terminal);
    assert_eq!(sum.switch_times_s.len(), 2);
    assert!(sum.switch_times_s[0] <= sum.switch_times_s[1]);
}

#[test]
#[ignore]
fn shipped_full_legs_1_2_beat_the_legs() {
    let sum = shipped_full("full-leg2.toml");
    let t = |n: &str| sum.terminal.iter().find(|(k, _)| k == n).unwrap().1;
    assert_eq!(sum.target, "leg2_end");
    assert!(sum.converged, "{:?}", sum.failure);
    assert!(t("q_minus_q_target_psf").abs() < 1.0, "{:?}", sum.terminal);
    assert!(t("qdot_psf_s").abs() < 0.5, "{:?}", sum.terminal);
}
