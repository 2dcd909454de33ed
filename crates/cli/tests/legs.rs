//! Ascent legs 1 and 2 (issue 5): config validation and bad input through the
//! `hsv` binary, the adjoint gradient check of the leg problem against finite
//! differences (hsv-fdcheck), and the leg solves against the proof targets.
//! Run with `cargo test -p hsv-cli --release --test legs` (add `-- --ignored`
//! for the full leg-2 solve).

use std::path::{Path, PathBuf};
use std::process::Command;

use hsv_cli::config::LegConfig;
use hsv_cli::legs;
use hsv_tpbvp::{Method, Problem, Sweep, sweep_once};

fn cases() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cases")
}

fn hsv(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hsv"))
        .args(args)
        .output()
        .expect("run hsv")
}

const GOOD: &str = r#"
leg = 1
[target]
v_target_ft_s = 2000.0
[guess]
against = "mach"
breakpoints = [0.3, 0.9, 1.2, 2.0]
alpha_deg = [12.0, 12.0, 12.0, 12.0]
phi = [1.0, 1.0, 1.0, 0.6]
q_track_psf = [300.0, 600.0, 800.0, 1000.0]
track_time_constant_s = 5.0
"#;

/// Each bad input: one error line naming the file and the field, non-zero
/// exit, nothing on stdout, no output file left behind.
#[test]
fn bad_inputs_fail_with_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, String, &[&str]); 7] = [
        (
            "malformed",
            "leg = 1\n[target\nv_target_ft_s = 2000.0\n".into(),
            &[":2:"],
        ),
        (
            "unknown",
            format!("{GOOD}\n[solver]\nbogus_field = 3\n"),
            &["bogus_field"],
        ),
        (
            "range",
            GOOD.replace("v_target_ft_s = 2000.0", "v_target_ft_s = 90000.0"),
            &["target.v_target_ft_s", "90000", "[500, 26000]"],
        ),
        (
            "nan_state",
            format!(
                "{GOOD}\n[initial_state]\nradius_ft = 20909723.0\nlongitude_deg = 280.0\nlatitude_deg = 28.5\nv_north_ft_s = nan\nv_east_ft_s = 0.0\nv_down_ft_s = 0.0\nmass_lb = 299000.0\n"
            ),
            &["initial_state.v_north_ft_s", "NaN"],
        ),
        (
            "mass_range",
            format!(
                "{GOOD}\n[initial_state]\nradius_ft = 20909723.0\nlongitude_deg = 280.0\nlatitude_deg = 28.5\nv_north_ft_s = 445.0\nv_east_ft_s = 0.0\nv_down_ft_s = 0.0\nmass_lb = 1.0e7\n"
            ),
            &["initial_state.mass_lb"],
        ),
        (
            "looseness",
            format!("{GOOD}\n[cost]\npenalty_multipliers = true\nmultiplier_looseness = 0.5\n"),
            &["cost.multiplier_looseness", "0.5", "[1, 1000000]"],
        ),
        (
            "unreachable",
            GOOD.replace("phi = [1.0, 1.0, 1.0, 0.6]", "phi = [0.0, 0.0, 0.0, 0.0]"),
            &["unreachable"],
        ),
    ];
    for (name, text, needles) in cases {
        let cfg = dir.path().join(format!("{name}.toml"));
        std::fs::write(&cfg, text).unwrap();
        let out_mcap = dir.path().join(format!("{name}.mcap"));
        let o = hsv(&[
            "solve",
            "--leg",
            "1",
            cfg.to_str().unwrap(),
            "-o",
            out_mcap.to_str().unwrap(),
            "--json",
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name}: exit status 0");
        assert!(o.stdout.is_empty(), "{name}: partial output on stdout");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(err.contains(&format!("{name}.toml")), "{name}: {err}");
        for n in needles {
            assert!(err.contains(n), "{name}: `{n}` not in {err}");
        }
        assert!(!out_mcap.exists(), "{name}: output file left behind");
    }
}

#[test]
fn shipped_configs_validate() {
    for f in ["leg1.toml", "leg2.toml"] {
        LegConfig::load(&cases().join(f)).unwrap();
    }
    let o = hsv(&[
        "solve",
        "--leg",
        "2",
        cases().join("leg1.toml").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("field `leg`"));
}

fn forward(
    p: &dyn Problem,
    g: &hsv_tpbvp::Guess,
    gains: &[f64],
    method: Method,
) -> (f64, Vec<f64>) {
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

/// The node gradients of J and of both rows of Psi = (Q - Q_D, dQ/dt) from
/// the backward sweep against central differences of forward sweeps (the
/// cutoff moves with the perturbation). With the exact discrete adjoint the
/// agreement is at the finite-difference noise level: the control dependence
/// of dQ/dt is carried exactly by the lagged alpha / throttle states.
#[test]
fn adjoint_gradients_match_finite_differences() {
    for leg in [1u32, 2] {
        let mut cfg = LegConfig::load(&cases().join("leg1.toml")).unwrap();
        if leg == 2 {
            // leg 2 from a nearby explicit state (no leg-1 solve here)
            cfg = LegConfig::parse(
                &std::fs::read_to_string(cases().join("leg2.toml"))
                    .unwrap()
                    .replace(
                        "[start]\nprevious_leg_config = \"leg1.toml\"",
                        "[initial_state]\nradius_ft = 20953000.0\nlongitude_deg = 279.97\nlatitude_deg = 28.87\nv_north_ft_s = 1982.0\nv_east_ft_s = -165.0\nv_down_ft_s = -200.0\nmass_lb = 285500.0\nalpha_deg = 3.8\nphi = 0.5",
                    )
                    .replace("v_target_ft_s = 20000.0", "v_target_ft_s = 4000.0")
                    .replace("intervals = 400", "intervals = 40"),
                "leg2-short.toml",
            )
            .unwrap();
        }
        let s = legs::setup(cfg, &mut ()).unwrap();
        let p = &s.problem;
        let method = Method::Rk4Discrete { max_step: 1.0 };
        let gains = vec![1.0; p.n_inequalities()];
        let mut g = s.guess.clone();
        let sw = sweep_once(p, &mut g, &gains, method).unwrap();
        let nn = g.controls.n_nodes();
        let m = 2;
        // a smooth direction in both controls
        let t_end = g.controls.node_time(nn - 1);
        let du: Vec<f64> = (0..nn * m)
            .map(|k| {
                let t = g.controls.node_time(k / m) / t_end;
                if k % m == 0 {
                    0.02 * (3.0 * t).cos()
                } else {
                    0.003 * (1.0 + (5.0 * t).sin())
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
        // Richardson differences (h = 1e-3 and 5e-4, error O(h^4)): with the
        // Q-hold loop the Q response along `du` is small (-0.236 psf), and a
        // plain central difference at h = 1e-4 sits at the noise floor of the
        // forward sweep (trim residuals ~1e-13, so ~5e-10 psf in Q)
        let mut fd = vec![0.0; 3];
        hsv_fdcheck::jacobian(
            &mut |e: &[f64], out: &mut [f64]| {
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
            &[1e-3],
            3,
            &mut fd,
        );
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-9);
        let (ej, eq, eqd) = (
            rel(pred_j, fd[0]),
            rel(pred_psi[0], fd[1]),
            rel(pred_psi[1], fd[2]),
        );
        eprintln!(
            "leg {leg}: dJ adjoint {pred_j:.6e} fd {:.6e} (rel {ej:.2e}); dQ {:.6e} vs {:.6e} ({eq:.2e}); d(dQ/dt) {:.6e} vs {:.6e} ({eqd:.2e})",
            fd[0], pred_psi[0], fd[1], pred_psi[1], fd[2]
        );
        // measured (Richardson, h = 1e-3): leg 1 (shipped guess) 1.4e-8 / 1.3e-7 /
        // 6.1e-8, leg 2 (Q-hold loop on) 1.8e-9 / 2.2e-6 / 9.7e-7; earlier,
        // central differences at 1e-4 without the loop: leg 1 2.0e-7 / 2.8e-7
        // / 8.9e-8, leg 2 2.6e-9 / 1.1e-10 / 1.1e-7. On an earlier leg-1 guess whose path
        // crossed more table kinks the dQ/dt row had a floor near 1e-4 (errors
        // falling as h^2 from step 1e-2 to 1e-3, then flat): the trim iteration
        // and the C1 tables enter dQ/dt through f. (The seed's state-only
        // Psi_x corresponds to dropping the alpha and u_a columns of the
        // dQ/dt row; that variant is not measured here.)
        assert!(
            ej < 1e-5 && eq < 1e-5 && eqd < 1e-5,
            "leg {leg}: {ej:e} {eq:e} {eqd:e}"
        );
    }
}

fn check_leg1(sum: &legs::LegSummary) {
    let t = |n: &str| sum.terminal.iter().find(|(k, _)| k == n).unwrap().1;
    assert!(sum.converged, "leg 1 did not converge: {:?}", sum.failure);
    assert!(t("q_minus_q_target_psf").abs() < 1.0, "{:?}", sum.terminal);
    assert!(t("qdot_psf_s").abs() < 0.5, "{:?}", sum.terminal);
    assert!(sum.q_max_psf <= 1005.0, "q max {}", sum.q_max_psf);
    assert!(sum.propellant_lb > 5_000.0 && sum.propellant_lb < 30_000.0);
}

/// Leg 1 from the shipped config: converges (steepest descent, 1241
/// iterations, about 1.3 s of CPU on the 2-core development machine) to the
/// proof targets.
#[test]
fn leg1_converges_to_the_targets() {
    let cfg = LegConfig::load(&cases().join("leg1.toml")).unwrap();
    let sum = legs::solve_config(cfg, &mut ()).unwrap();
    eprintln!(
        "leg 1: {} iterations, {:.1} lb, Q-Q_D {:?}, q max {:.3}",
        sum.iterations, sum.propellant_lb, sum.terminal, sum.q_max_psf
    );
    check_leg1(&sum);
}

/// Leg 1 with its path inequality Q <= Q_D (Eq V.106) enforced by the
/// solver's method of multipliers (`cost.penalty_multipliers = true`) instead
/// of the growing penalty: converges to the same targets with the true
/// Q <= Q_D + q_excess_tol_psf. Measured: 1251 iterations, 12,982.6 lb of
/// propellant, Q max 1000.008 psf (the growing penalty: 1241, 13,076.1 lb,
/// 999.990 psf).
#[test]
fn leg1_by_the_method_of_multipliers() {
    let mut cfg = LegConfig::load(&cases().join("leg1.toml")).unwrap();
    cfg.cost.penalty_multipliers = true;
    let sum = legs::solve_config(cfg, &mut ()).unwrap();
    eprintln!(
        "leg 1 (multipliers): {} iterations, {:.1} lb, Q-Q_D {:?}, q max {:.3}",
        sum.iterations, sum.propellant_lb, sum.terminal, sum.q_max_psf
    );
    check_leg1(&sum);
    assert!(sum.q_max_psf <= 1002.0, "q max {}", sum.q_max_psf);
}

/// Leg 2 from the shipped config (leg 1 solved on the way, both with their
/// shipped settings): converges (tol_optimality 1e-4; 130 iterations with
/// the Q-hold loop and 2.55 s RK4 steps) to the proof targets; see
/// docs/LEGS.md for the measured times and the step's discretisation error.
#[test]
fn leg2_holds_q_to_20000_ft_s() {
    let cfg = LegConfig::load(&cases().join("leg2.toml")).unwrap();
    let (setup, sum) = legs::solve_config_with_setup(cfg, &mut ()).unwrap();
    check_leg1(sum.previous.as_ref().unwrap());
    let t = |n: &str| sum.terminal.iter().find(|(k, _)| k == n).unwrap().1;
    eprintln!(
        "leg 2: {} iterations, {:.1} s, {:.1} lb, {:?}, within 5 psf {:.4}",
        sum.iterations, sum.wall_s, sum.propellant_lb, sum.terminal, sum.q_within_5psf_fraction
    );
    assert!(sum.failure.is_none(), "{:?}", sum.failure);
    assert!(sum.converged, "leg 2 did not converge");
    assert!(sum.optimality <= 1e-4);
    assert!(t("q_minus_q_target_psf").abs() < 1.0);
    assert!(t("qdot_psf_s").abs() < 0.5);
    assert!(sum.q_within_5psf_fraction >= 0.95);
    // discretisation error of the shipped step (2.55 s): the converged
    // controls replayed with 0.25 s steps (docs/LEGS.md, "Speed": measured
    // 0.06 lb, 1.8e-4 psf, 5.7e-5 psf/s; bound 0.1 lb, 1e-3 psf, 1e-4 psf/s)
    let p = &setup.problem;
    let mut fine = Sweep::new(p);
    let mut ctrl = sum.solution.controls.clone();
    let gains = vec![1.0; p.n_inequalities()];
    let reference = Method::Rk4Discrete { max_step: 0.25 };
    fine.forward(p, &mut ctrl, &[], &[], &gains, reference, 10_000_000)
        .unwrap();
    let xf = fine.state(fine.n_boundaries() - 1);
    let d_prop = sum.propellant_lb - p.propellant_lb(xf);
    let d_q = t("q_minus_q_target_psf") - fine.psi[0];
    let d_qdot = t("qdot_psf_s") - fine.psi[1];
    eprintln!("leg 2 step error vs 0.25 s: {d_prop:.3e} lb, {d_q:.3e} psf, {d_qdot:.3e} psf/s");
    assert!(d_prop.abs() < 0.1, "{d_prop}");
    assert!(d_q.abs() < 1e-3, "{d_q}");
    assert!(d_qdot.abs() < 1e-4, "{d_qdot}");
}

/// `hsv solve --leg 1 -o OUT.mcap --json`: one JSON object with the
/// documented keys, and the leg history (trajectory with derived channels,
/// controls, costates, iterations, summary) in the MCAP file it names.
#[test]
fn leg1_json_and_mcap() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("leg1.mcap");
    let o = hsv(&[
        "solve",
        "--leg",
        "1",
        cases().join("leg1.toml").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in [
        "converged",
        "iterations",
        "wall_s",
        "leg",
        "propellant_lb",
        "final_time_s",
        "final_state",
        "terminal",
        "q_max_psf",
        "q_within_5psf_fraction",
        "switch_times_s",
        "output",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    assert!(v["final_state"]["altitude_ft"].as_f64().unwrap() > 30_000.0);
    assert_eq!(v["leg"], 1);
    assert_eq!(v["output"].as_str().unwrap(), out.to_str().unwrap());
    let h = hsv_cli::histories::read_mcap(&out).unwrap();
    let q = h.channel("q_psf").unwrap();
    assert_eq!(q.len(), h.time_s.len());
    let qmax = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!((qmax - v["q_max_psf"].as_f64().unwrap()).abs() < 1e-6);
    for c in [
        "mach",
        "elevon_deg",
        "thrust_lbf",
        "alpha_command_rad",
        "equivalence_ratio",
    ] {
        assert!(h.channel(c).is_some(), "missing channel {c}");
    }
    // leg 2 started from that file (`[start] previous_leg_mcap`): its initial
    // state is the history's last trajectory sample, bit for bit
    let leg2 = std::fs::read_to_string(cases().join("leg2.toml"))
        .unwrap()
        .replace(
            "previous_leg_config = \"leg1.toml\"",
            "previous_leg_mcap = \"leg1.mcap\"",
        );
    let cfg_path = dir.path().join("leg2.toml");
    std::fs::write(&cfg_path, &leg2).unwrap();
    let s = legs::setup(LegConfig::load(&cfg_path).unwrap(), &mut ()).unwrap();
    assert!(s.previous.is_none());
    let last = h.final_state();
    for (i, name) in hsv_cli::legs::channels::STATES.iter().enumerate() {
        let v = last.iter().find(|n| n.name == *name).unwrap().value;
        assert_eq!(s.problem.x0[i].to_bits(), v.to_bits(), "{name}");
    }
    let alt = s.problem.x0[0] - s.problem.model.options.planet.r_ref_ft;
    assert!((alt - v["final_state"]["altitude_ft"].as_f64().unwrap()).abs() < 1e-6);
    // a missing or foreign file: one clear error naming the field
    std::fs::write(&cfg_path, leg2.replace("leg1.mcap", "nope.mcap")).unwrap();
    let e = legs::setup(LegConfig::load(&cfg_path).unwrap(), &mut ()).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("start.previous_leg_mcap") && msg.contains("nope.mcap"),
        "{msg}"
    );
    assert!(!msg.contains('\n'));
}

/// The leg-2 problem's f_x and f_u with the dynamic-pressure hold loop on
/// (`alpha_c = u_alpha + k_p (Q - Q_D) + k_d dQ/dt`, so row 7 of f_x carries
/// the gradient of the loop term, which includes f_x itself through dQ/dt)
/// and the alpha-floor inequality's c_x, against Richardson differences
/// (hsv-fdcheck), at several states along the shipped leg-2 guess.
#[test]
fn q_hold_and_alpha_floor_jacobians_match_finite_differences() {
    let text = std::fs::read_to_string(cases().join("leg2.toml"))
        .unwrap()
        .replace(
            "[start]\nprevious_leg_config = \"leg1.toml\"",
            "[initial_state]\nradius_ft = 20953000.0\nlongitude_deg = 279.97\nlatitude_deg = 28.87\nv_north_ft_s = 1982.0\nv_east_ft_s = -165.0\nv_down_ft_s = -200.0\nmass_lb = 285500.0\nalpha_deg = 3.8\nphi = 0.5",
        )
        .replace("v_target_ft_s = 20000.0", "v_target_ft_s = 6000.0")
        .replace("intervals = 400", "intervals = 40");
    let cfg = LegConfig::parse(&text, "leg2-short.toml").unwrap();
    assert!(cfg.controls.q_hold_kp_deg_per_psf > 0.0 && cfg.controls.alpha_min_deg.is_some());
    let s = legs::setup(cfg, &mut ()).unwrap();
    let p = &s.problem;
    assert!(p.q_hold_on());
    let mut g = s.guess.clone();
    let mut sweep = Sweep::new(p);
    sweep
        .forward(
            p,
            &mut g.controls,
            &[],
            &[],
            &vec![1.0; p.n_inequalities()],
            Method::Rk4Discrete { max_step: 1.0 },
            1_000_000,
        )
        .unwrap();
    let nb = sweep.n_boundaries();
    let (n, m) = (9, 2);
    let mut worst = 0.0f64;
    let mut worst7 = 0.0f64;
    for b in [1, nb / 3, 2 * nb / 3, nb - 2] {
        let t = sweep.time(b);
        let x = sweep.state(b).to_vec();
        let mut u = vec![0.0; m];
        g.controls.eval(t, &mut u);
        let mut xu = x.clone();
        xu.extend_from_slice(&u);
        let mut fx = vec![0.0; n * n];
        let mut fu = vec![0.0; n * m];
        p.dynamics_jacobians(t, &x, &u, 0, &mut fx, &mut fu);
        let mut analytic = vec![0.0; n * (n + m)];
        for r in 0..n {
            analytic[r * (n + m)..r * (n + m) + n].copy_from_slice(&fx[r * n..(r + 1) * n]);
            analytic[r * (n + m) + n..(r + 1) * (n + m)].copy_from_slice(&fu[r * m..(r + 1) * m]);
        }
        let steps: Vec<f64> = p
            .scales()
            .states
            .iter()
            .chain(p.scales().controls.iter())
            .map(|s| 1e-4 * s)
            .collect();
        let mut numeric = vec![0.0; n * (n + m)];
        hsv_fdcheck::jacobian(
            &mut |z: &[f64], out: &mut [f64]| p.dynamics(t, &z[..n], &z[n..], 0, out),
            &xu,
            &steps,
            n,
            &mut numeric,
        );
        let (e, i, j) = hsv_fdcheck::column_scaled_error(&analytic, &numeric, n, n + m, 1e-12);
        // row 7 (the flown alpha, with the loop term) on its own: largest
        // error over the row's largest entry
        let row = |a: &[f64]| a[7 * (n + m)..8 * (n + m)].to_vec();
        let (ra, rn) = (row(&analytic), row(&numeric));
        let e7 = ra
            .iter()
            .zip(&rn)
            .fold(0.0f64, |w, (a, b)| w.max((a - b).abs()))
            / ra.iter().fold(0.0f64, |w, a| w.max(a.abs()));
        eprintln!(
            "t = {t:.1} s: f_x|f_u column-scaled error {e:.2e} at ({i}, {j}); Q-hold row {e7:.2e}"
        );
        worst = worst.max(e);
        worst7 = worst7.max(e7);
        // the alpha-floor inequality row
        let ni = p.n_inequalities();
        let mut cx = vec![0.0; ni * n];
        let mut cu = vec![0.0; ni * m];
        p.inequality_jacobians(t, &x, &u, 0, &mut cx, &mut cu);
        let mut cn = vec![0.0; ni * n];
        hsv_fdcheck::jacobian(
            &mut |z: &[f64], out: &mut [f64]| p.inequalities(t, z, &u, 0, out),
            &x,
            &steps[..n],
            ni,
            &mut cn,
        );
        let (ec, _, _) = hsv_fdcheck::column_scaled_error(&cx, &cn, ni, n, 1e-12);
        worst = worst.max(ec);
    }
    // measured: Q-hold row <= 1e-7; the 7-state rows (model7's own
    // Jacobian, also checked against dual numbers in hsv-dynamics) up to
    // 1.7e-6 column-scaled, in the small v_east column (table kinks)
    assert!(worst7 < 1e-6, "Q-hold row error {worst7:e}");
    assert!(worst < 1e-5, "worst column-scaled error {worst:e}");
}

/// The command floor of `controls.alpha_min_deg` (`alpha_floor = "command"`): row 7 of
/// `f_x | f_u` against central differences of `f` at the guess's states where the command
/// is clamped and where it is free, away from the kink (hard floor and C1 blend).
#[test]
fn alpha_command_floor_jacobians_match_finite_differences() {
    for blend in ["0.0", "0.3"] {
        let text = std::fs::read_to_string(cases().join("leg2.toml"))
            .unwrap()
            .replace(
                "[start]\nprevious_leg_config = \"leg1.toml\"",
                "[initial_state]\nradius_ft = 20953000.0\nlongitude_deg = 279.97\nlatitude_deg = 28.87\nv_north_ft_s = 1982.0\nv_east_ft_s = -165.0\nv_down_ft_s = -200.0\nmass_lb = 285500.0\nalpha_deg = 3.8\nphi = 0.5",
            )
            .replace("v_target_ft_s = 20000.0", "v_target_ft_s = 6000.0")
            .replace("intervals = 400", "intervals = 40")
            .replace(
                "alpha_min_deg = -1.0",
                &format!(
                    "alpha_min_deg = 3.0\nalpha_floor = \"command\"\nalpha_floor_blend_deg = {blend}\n#"
                ),
            );
        let cfg = LegConfig::parse(&text, "leg2-short.toml").unwrap();
        let mut s = legs::setup(cfg, &mut ()).unwrap();
        let a_min = s.problem.alpha_min_rad.unwrap();
        let w = 3.0f64.to_radians() - a_min + blend.parse::<f64>().unwrap().to_radians();
        let mut g = s.guess.clone();
        let mut sweep = Sweep::new(&s.problem);
        let ni = s.problem.n_inequalities();
        sweep
            .forward(
                &s.problem,
                &mut g.controls,
                &[],
                &[],
                &vec![1.0; ni],
                Method::Rk4Discrete { max_step: 1.0 },
                1_000_000,
            )
            .unwrap();
        let (n, m) = (9, 2);
        let (mut clamped, mut free) = (0, 0);
        for b in 0..sweep.n_boundaries() {
            let t = sweep.time(b);
            let x = sweep.state(b).to_vec();
            let mut u = vec![0.0; m];
            g.controls.eval(t, &mut u);
            // the unfloored command u_alpha + g(x)
            let floor = s.problem.alpha_min_rad.take();
            let raw = s.problem.alpha_command(&x, &u);
            s.problem.alpha_min_rad = floor;
            let p = &s.problem;
            let cmd = p.alpha_command(&x, &u);
            assert!(cmd >= raw.max(a_min), "{cmd} < max({raw}, {a_min})");
            // away from the kink (the blend band and the difference steps)
            if (raw - a_min).abs() < w + 2e-3 {
                continue;
            }
            let mut fx = vec![0.0; n * n];
            let mut fu = vec![0.0; n * m];
            p.dynamics_jacobians(t, &x, &u, 0, &mut fx, &mut fu);
            let steps: Vec<f64> = p
                .scales()
                .states
                .iter()
                .chain(p.scales().controls.iter())
                .map(|s| 1e-4 * s)
                .collect();
            let mut xu = x.clone();
            xu.extend_from_slice(&u);
            let mut numeric = vec![0.0; n * (n + m)];
            hsv_fdcheck::jacobian(
                &mut |z: &[f64], out: &mut [f64]| p.dynamics(t, &z[..n], &z[n..], 0, out),
                &xu,
                &steps,
                n,
                &mut numeric,
            );
            let mut ra = fx[7 * n..8 * n].to_vec();
            ra.extend_from_slice(&fu[7 * m..8 * m]);
            let rn = &numeric[7 * (n + m)..8 * (n + m)];
            let big = rn.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let e = ra
                .iter()
                .zip(rn)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()))
                / big;
            if raw < a_min {
                clamped += 1;
                // clamped: only the lag's -1/T on the flown alpha remains
                assert_eq!(fu[7 * m + 1], 0.0);
                for (j, v) in fx[7 * n..8 * n].iter().enumerate() {
                    assert_eq!(*v, if j == 7 { -1.0 / p.lag_s } else { 0.0 }, "col {j}");
                }
            } else {
                free += 1;
                assert_eq!(fu[7 * m + 1], 1.0 / p.lag_s);
            }
            assert!(e < 1e-6, "blend {blend} t = {t}: row-7 error {e:e}");
        }
        eprintln!("blend {blend}: {clamped} clamped and {free} free states checked");
        assert!(clamped >= 3 && free >= 3, "{clamped} clamped, {free} free");
    }
}
