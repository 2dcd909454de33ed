//! The optional flight-path-angle end condition of legs 1-2 (`target.gamma_final_deg`, and the
//! bound `target.gamma_final_max_deg` by an active set; docs/ROBUSTNESS.md "Q_D trade"): its
//! Jacobian row against finite differences, the bound making leg 2 hold a high Q_D within the
//! aero data, its config errors, and the studies' refusal of it.
//! `cargo test -p hsv-cli --profile release-test --test flight_path_end` (about 1 s).

use std::path::{Path, PathBuf};

use hsv_cli::config::LegConfig;
use hsv_cli::legs;
use hsv_cli::study::Nominal;
use hsv_tpbvp::{Method, Problem, sweep_once};

fn cases() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/cases")
}

/// The shipped leg 1 at `q_d` psf (its guess's Q-tracking profile capped there) with `target`
/// lines added to `[target]`.
fn leg1_text(q_d: f64, target: &str) -> String {
    std::fs::read_to_string(cases().join("leg1.toml"))
        .unwrap()
        .replace(
            "q_target_psf = 1000.0",
            &format!("q_target_psf = {q_d:.1}\n{target}"),
        )
        .replace(
            "q_track_psf = [400.0, 800.0, 1000.0, 1000.0]",
            &format!("q_track_psf = [400.0, 800.0, {q_d:.1}, {q_d:.1}]"),
        )
}

/// The shipped leg 2 at `q_d` psf, started from `leg1` (a file next to it).
fn leg2_text(q_d: f64, leg1: &str) -> String {
    let q = format!("{q_d:.1}");
    std::fs::read_to_string(cases().join("leg2.toml"))
        .unwrap()
        .replace("q_target_psf = 1000.0", &format!("q_target_psf = {q}"))
        .replace(
            "q_track_psf = [1000.0, 1000.0, 1000.0, 1000.0, 1000.0]",
            &format!("q_track_psf = [{q}, {q}, {q}, {q}, {q}]"),
        )
        .replace(
            "previous_leg_config = \"leg1.toml\"",
            &format!("previous_leg_config = \"{leg1}\""),
        )
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `Psi_x` of the leg problem with the flight-path end condition (three rows: Q - Q_D, dQ/dt,
/// gamma - gamma_f) against Richardson differences of `Psi` at states along leg 1's guess.
#[test]
fn flight_path_end_jacobian_matches_finite_differences() {
    let cfg = LegConfig::parse(&leg1_text(1600.0, "gamma_final_deg = 20.0"), "leg1.toml").unwrap();
    let s = legs::setup(cfg, &mut ()).unwrap();
    let p = &s.problem;
    assert_eq!(p.n_constraints(), 3);
    assert_eq!(p.constraint_names()[2], "gamma_minus_gamma_final_rad");
    let mut g = s.guess.clone();
    let gains = vec![1.0; p.n_inequalities()];
    let sweep = sweep_once(p, &mut g, &gains, Method::Rk4Discrete { max_step: 1.0 }).unwrap();
    let (n, q) = (9, 3);
    let nb = sweep.n_boundaries();
    let steps: Vec<f64> = p.scales().states.iter().map(|s| 1e-4 * s).collect();
    let mut worst = 0.0f64;
    for b in [nb / 4, nb / 2, nb - 1] {
        let t = sweep.time(b);
        let x = sweep.state(b).to_vec();
        let mut analytic = vec![0.0; q * n];
        p.constraints_jacobian(t, &x, &mut analytic, &mut [0.0; 3]);
        let mut numeric = vec![0.0; q * n];
        hsv_fdcheck::jacobian(
            &mut |xx: &[f64], out: &mut [f64]| p.constraints(t, xx, out),
            &x,
            &steps,
            q,
            &mut numeric,
        );
        let (e, i, j) = hsv_fdcheck::column_scaled_error(&analytic, &numeric, q, n, 1e-12);
        eprintln!("t = {t:.1} s: worst column-scaled error {e:.2e} at ({i}, {j})");
        // the gamma row against its own differences, tighter (a closed form; what is left is
        // the rounding of gamma ~ 0.3 rad over velocity steps of 0.01-0.1 ft/s: 3e-8 measured)
        let row = 2 * n;
        let eg = hsv_fdcheck::max_rel_error(&analytic[row..row + n], &numeric[row..row + n], 1e-9);
        assert!(eg < 1e-6, "gamma row: {eg:.2e}");
        eprintln!("  gamma row: {eg:.2e}");
        worst = worst.max(e);
    }
    // the dQ/dt row carries f and so the trim iteration and the C1 tables: 7.7e-6 measured,
    // the floor docs/LEGS.md reports for it (the adjoint check asserts 5e-4)
    assert!(worst < 1e-4, "Psi_x error {worst:.2e}");
}

/// Leg 1 at Q_D = 1600 psf ends at about 39 deg free, too steep for leg 2 to hold 1600 psf
/// within the aero data (the free chain's leg 2 diverges to 2752 psf, docs/ROBUSTNESS.md);
/// with the bound `gamma_final_max_deg = 20` leg 1 is solved again on it (measured: 49 + 230
/// iterations, 11,074 lb, end at 20.008 deg) and leg 2 converges (105 iterations,
/// 109,875 lb) with Q within 5 psf of Q_D throughout and the flown alpha within the floor's
/// penalty tolerance (-1.2 deg).
#[test]
fn flight_path_bound_lets_leg2_hold_1600_psf() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "leg1.toml",
        &leg1_text(1600.0, "gamma_final_max_deg = 20.0"),
    );
    let l2 = write(dir.path(), "leg2.toml", &leg2_text(1600.0, "leg1.toml"));
    let cfg = LegConfig::load(&l2).unwrap();
    let sum = legs::solve_config(cfg, &mut ()).unwrap();
    let l1 = sum.previous.as_ref().unwrap();
    let term = |s: &legs::LegSummary, n: &str| s.terminal.iter().find(|(k, _)| k == n).map(|v| v.1);
    let gamma_end = |s: &legs::LegSummary| {
        s.final_state
            .iter()
            .find(|(k, _)| *k == "flight_path_angle_deg")
            .unwrap()
            .1
    };
    eprintln!(
        "leg 1: converged {} in {} iterations, {:.1} lb, free end {:?} deg, end {:.3} deg, {:?}",
        l1.converged,
        l1.iterations,
        l1.propellant_lb,
        l1.gamma_free_end_deg,
        gamma_end(l1),
        l1.terminal
    );
    assert!(l1.converged, "{:?}", l1.failure);
    assert!(
        l1.gamma_free_end_deg.unwrap() > 25.0,
        "{:?}",
        l1.gamma_free_end_deg
    );
    assert!((gamma_end(l1) - 20.0).abs() <= 0.05, "{}", gamma_end(l1));
    assert!(term(l1, "gamma_minus_gamma_final_rad").unwrap().abs() <= 0.05f64.to_radians());
    assert!(term(l1, "q_minus_q_target_psf").unwrap().abs() <= 0.1);
    let alpha_min = sum
        .solution
        .states
        .chunks_exact(9)
        .map(|x| x[7].to_degrees())
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "leg 2: converged {} in {} iterations, {:.1} lb, Q max {:.2} psf, within 5 psf {:.3}, alpha min {alpha_min:.3} deg",
        sum.converged, sum.iterations, sum.propellant_lb, sum.q_max_psf, sum.q_within_5psf_fraction
    );
    assert!(sum.converged, "{:?}", sum.failure);
    assert_eq!(sum.gamma_free_end_deg, None);
    assert!(term(&sum, "gamma_minus_gamma_final_rad").is_none());
    assert!(sum.q_max_psf < 1605.0, "{}", sum.q_max_psf);
    assert!(sum.q_within_5psf_fraction > 0.99);
    assert!(alpha_min > -1.2, "alpha min {alpha_min}");
}

/// A bound the free solve already meets changes nothing: the shipped leg 1 (free end 24.8 deg)
/// with a 40-deg bound is the plain solve bit for bit.
#[test]
fn inactive_flight_path_bound_is_the_plain_solve() {
    let plain = legs::solve_config(
        LegConfig::load(&cases().join("leg1.toml")).unwrap(),
        &mut (),
    )
    .unwrap();
    let text = leg1_text(1000.0, "gamma_final_max_deg = 40.0");
    let bounded =
        legs::solve_config(LegConfig::parse(&text, "leg1.toml").unwrap(), &mut ()).unwrap();
    assert_eq!(bounded.gamma_free_end_deg, None);
    assert_eq!(bounded.iterations, plain.iterations);
    assert_eq!(bounded.cost_lb.to_bits(), plain.cost_lb.to_bits());
    assert_eq!(bounded.terminal, plain.terminal);
}

/// Bad values name the file, the field and the range; the two forms are exclusive.
#[test]
fn flight_path_end_config_errors() {
    let e = LegConfig::parse(&leg1_text(1000.0, "gamma_final_deg = 75.0"), "g.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("g.toml") && e.contains("target.gamma_final_deg") && e.contains("[-30, 60]"),
        "{e}"
    );
    let e = LegConfig::parse(
        &leg1_text(1000.0, "gamma_final_deg = 20.0\ngamma_final_max_deg = 20.0"),
        "g.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("target.gamma_final_max_deg") && e.contains("not both"),
        "{e}"
    );
    let e = LegConfig::parse(
        &leg1_text(1000.0, "").replace(
            "tol_qdot_psf_s = 0.05",
            "tol_qdot_psf_s = 0.05\ntol_gamma_deg = 0.0",
        ),
        "g.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("solver.tol_gamma_deg"), "{e}");
}

/// Studies fly and steer the two Q conditions only: a nominal whose leg ends on a flight-path
/// angle is refused with a message naming the field.
#[test]
fn studies_refuse_a_flight_path_end() {
    let cfg = LegConfig::parse(&leg1_text(1000.0, "gamma_final_deg = 20.0"), "leg1.toml").unwrap();
    let s = legs::setup(cfg, &mut ()).unwrap();
    let e = Nominal::from_solution(
        &s.problem,
        s.guess.controls.clone(),
        s.options.method,
        false,
        0.0,
        "leg1.toml".into(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("leg1.toml") && e.contains("target.gamma_final_deg"),
        "{e}"
    );
}
