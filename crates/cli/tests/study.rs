//! Robustness studies (issue 8, open loop): zero dispersion reproduces the nominal bit for bit,
//! the results do not depend on the thread count or on how many samples are run, dispersions
//! move the figures in the expected direction, and config errors name the field. On a short
//! leg 2 (from a fixed initial state to 6000 ft/s, 40 intervals): seconds.

use std::path::PathBuf;
use std::sync::OnceLock;

use hsv_cli::config::LegConfig;
use hsv_cli::study::closed_loop::{ClosedLoopSettings, ClosedLoopWork, Gains, fly_closed_loop};
use hsv_cli::study::config::Mode;
use hsv_cli::study::config::StudyConfig;
use hsv_cli::study::dispersion::{self, Sample};
use hsv_cli::study::replay::{fly_nominal, fly_sample};
use hsv_cli::study::{Nominal, output, run_samples, run_study};
use hsv_tpbvp::Sweep;

fn cases() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/cases")
}

fn short_leg2_text() -> String {
    std::fs::read_to_string(cases().join("leg2.toml"))
        .unwrap()
        .replace(
            "[start]\nprevious_leg_config = \"leg1.toml\"",
            "[initial_state]\nradius_ft = 20953000.0\nlongitude_deg = 279.97\nlatitude_deg = 28.87\nv_north_ft_s = 1982.0\nv_east_ft_s = -165.0\nv_down_ft_s = -200.0\nmass_lb = 285500.0\nalpha_deg = 3.8\nphi = 0.5",
        )
        .replace("v_target_ft_s = 20000.0", "v_target_ft_s = 6000.0")
        .replace("intervals = 400", "intervals = 40")
}

fn short_leg2() -> LegConfig {
    let mut cfg = LegConfig::parse(&short_leg2_text(), "leg2-short.toml").unwrap();
    cfg.dir = cases();
    cfg
}

fn nominal() -> &'static Nominal {
    static N: OnceLock<Nominal> = OnceLock::new();
    N.get_or_init(|| Nominal::solve(short_leg2()).unwrap())
}

fn study(body: &str) -> StudyConfig {
    let text =
        format!("[study]\nleg_config = \"leg2-short.toml\"\nseed = 11\nsamples = 12\n{body}");
    StudyConfig::parse(&text, "study.toml").unwrap()
}

const ALL_ON: &str = "
[study.cl]
sigma_frac = 0.03
mach_field_sigma_frac = 0.02
mach_corr_length = 2.0
[study.cd]
sigma_frac = 0.05
additive_sigma = 0.0005
mach_field_sigma_frac = 0.02
mach_corr_length = 1.5
[study.cm]
additive_sigma = 0.0005
[study.ct]
sigma_frac = 0.03
[study.isp]
sigma_frac = 0.03
mach_field_sigma_frac = 0.01
mach_corr_length = 3.0
[study.density]
sigma_frac = 0.02
altitude_field_sigma_frac = 0.03
altitude_corr_length_ft = 20000.0
[study.initial]
altitude_sigma_ft = 200.0
speed_sigma_ft_s = 10.0
flight_path_sigma_deg = 0.1
mass_sigma_lb = 500.0
";

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// A zero dispersion flies the nominal trajectory bit for bit: the dispersed model, the
/// replay problem and the rebuilt leg problem change no operation.
#[test]
fn zero_dispersion_reproduces_the_nominal_bit_for_bit() {
    let (setup, summary) = hsv_cli::legs::solve_config_with_setup(short_leg2(), &mut ()).unwrap();
    assert!(summary.converged, "{:?}", summary.failure);
    let controls = &summary.solution.controls;
    let method = setup.options.method;
    // the leg problem as solved, and as rebuilt from its parameters by the study
    let mut s0 = Sweep::new(&setup.problem);
    let o0 = fly_nominal(&setup.problem, controls, method, &mut s0).unwrap();
    let nom = Nominal::from_solution(
        &setup.problem,
        controls.clone(),
        method,
        true,
        0.0,
        "leg2-short.toml".into(),
    )
    .unwrap();
    let leg = nom.template.build();
    let mut s1 = Sweep::new(&leg);
    let o1 = fly_nominal(&leg, controls, method, &mut s1).unwrap();
    assert_eq!(bits(&s0.ys), bits(&s1.ys));
    assert_eq!(o0, o1);
    assert_eq!(o0, nom.outcome);
    // the dispersed replay with a zero sample
    let mut s2 = Sweep::new(&leg);
    let o2 = fly_sample(&leg, controls, method, Sample::zero(0), &mut s2).unwrap();
    assert_eq!(s0.ys.len(), s2.ys.len());
    assert_eq!(bits(&s0.ys), bits(&s2.ys), "trajectory differs");
    assert_eq!(o0, o2);
    // the nominal's figures are the solver's: terminal constraints and propellant
    assert_eq!(o0.q_miss_psf, summary.solution.constraints[0]);
    assert_eq!(o0.qdot_miss_psf_s, summary.solution.constraints[1]);
    assert_eq!(o0.propellant_lb, summary.propellant_lb);
    assert!(
        o0.q_miss_psf.abs() < 0.1 && o0.qdot_miss_psf_s.abs() < 0.05,
        "{o0:?}"
    );
    // and a zero-dispersion study of several samples: every sample is the nominal
    let cfg = study("");
    let recs = run_samples(&nom, &cfg.study, 0..5, 2).unwrap();
    for r in &recs {
        assert_eq!(
            r.outcome.as_ref().unwrap(),
            &nom.outcome,
            "sample {}",
            r.index
        );
        assert!(r.dispersion.iter().all(|&v| v == 0.0));
    }
}

/// 1 and 2 threads give identical records; a sample depends on (seed, index) only.
#[test]
fn results_do_not_depend_on_threads_or_sample_count() {
    let nom = nominal();
    let cfg = study(ALL_ON);
    let one = run_samples(nom, &cfg.study, 0..12, 1).unwrap();
    let two = run_samples(nom, &cfg.study, 0..12, 2).unwrap();
    assert_eq!(one.len(), 12);
    assert!(one.iter().all(|r| r.outcome.is_ok()), "{one:?}");
    assert_eq!(one, two);
    assert_eq!(output::to_csv(&one), output::to_csv(&two));
    // a sub-range run alone gives the same samples
    let part = run_samples(nom, &cfg.study, 7..9, 2).unwrap();
    assert_eq!(part[..], one[7..9]);
    // the samples do differ from each other and from the nominal
    assert_ne!(one[0].outcome, one[1].outcome);
    assert_ne!(one[0].outcome.as_ref().unwrap(), &nom.outcome);
    // another seed gives other samples
    let mut other = cfg.study.clone();
    other.seed = 12;
    assert_ne!(dispersion::draw(&other, 3), dispersion::draw(&cfg.study, 3));
}

/// Deterministic biases move the figures the expected way: +5 % CD costs propellant and time
/// to reach the cutoff speed; -5 % CT likewise; a +5 % denser atmosphere raises the true Q.
#[test]
fn biases_move_the_figures_in_the_expected_direction() {
    let nom = nominal();
    let n = nom.outcome;
    let one = |body: &str| {
        let cfg = study(body);
        run_samples(nom, &cfg.study, 0..1, 1).unwrap()[0]
            .outcome
            .clone()
            .unwrap()
    };
    let cd = one("[study.cd]\nbias_frac = 0.05");
    assert!(cd.propellant_lb > n.propellant_lb, "{cd:?} vs {n:?}");
    assert!(cd.final_time_s > n.final_time_s);
    assert!(cd.miss_tol > n.miss_tol);
    let ct = one("[study.ct]\nbias_frac = -0.05");
    assert!(ct.final_time_s > n.final_time_s, "{ct:?} vs {n:?}");
    let rho = one("[study.density]\nbias_frac = 0.05");
    assert!(rho.q_max_psf > n.q_max_psf + 5.0, "{rho:?} vs {n:?}");
    assert!(rho.time_outside_5psf_s > 0.0);
    // the relative-CD error and the propellant are strongly correlated over random samples
    let cfg = study("[study.cd]\nsigma_frac = 0.05");
    let recs = run_samples(nom, &cfg.study, 0..24, 2).unwrap();
    let x: Vec<f64> = recs.iter().map(|r| r.dispersion[2]).collect();
    let y: Vec<f64> = recs
        .iter()
        .map(|r| r.outcome.as_ref().unwrap().propellant_lb)
        .collect();
    let (mx, my) = (mean(&x), mean(&y));
    let cov: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let vx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let vy: f64 = y.iter().map(|b| (b - my) * (b - my)).sum();
    let corr = cov / (vx * vy).sqrt();
    assert!(corr > 0.9, "corr(cd, propellant) = {corr}");
    let stats = output::summarize(nom, &recs, 3);
    assert_eq!(stats.samples, 24);
    assert_eq!(stats.failed, 0);
    assert_eq!(stats.worst_cases.len(), 3);
    assert!(stats.worst_cases[0].outcome.miss_tol >= stats.worst_cases[1].outcome.miss_tol);
    let p = stats.statistics["propellant_lb"];
    assert!(p.min <= p.p5 && p.p5 <= p.p50 && p.p50 <= p.p95 && p.p95 <= p.max);
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Study-file errors name the dotted field and its allowed range.
#[test]
fn config_errors_name_the_field() {
    let err = |body: &str| {
        let text = format!("[study]\nleg_config = \"x.toml\"\nseed = 1\nsamples = 3\n{body}");
        StudyConfig::parse(&text, "s.toml").unwrap_err().to_string()
    };
    let e = err("[study.cd]\nsigma_frac = 2.0");
    assert!(
        e.contains("study.cd.sigma_frac") && e.contains("[0, 0.3]"),
        "{e}"
    );
    let e = err("[study.cl]\nmach_field_sigma_frac = 0.02");
    assert!(
        e.contains("study.cl.mach_corr_length") && e.contains("required"),
        "{e}"
    );
    let e = err("[study.density]\naltitude_corr_length_ft = 5.0");
    assert!(e.contains("study.density.altitude_corr_length_ft"), "{e}");
    let e = err("[study.initial]\nmass_sigma_lb = -1.0");
    assert!(e.contains("study.initial.mass_sigma_lb"), "{e}");
    let e = err("[study.cd]\nsigma = 0.1");
    assert!(e.contains("s.toml") && e.contains("sigma"), "{e}");
    let e = err("mode = \"closed\"");
    assert!(
        e.contains("study.mode") && e.contains("open_loop, closed_loop, reoptimize"),
        "{e}"
    );
    let e = err("mode = [\"open_loop\", \"open_loop\"]");
    assert!(e.contains("study.mode") && e.contains("twice"), "{e}");
    let e = err("mode = []");
    assert!(e.contains("study.mode"), "{e}");
    let e = err("[study.closed_loop]\ngain = 0.0");
    assert!(e.contains("study.closed_loop.gain"), "{e}");
    let ok = StudyConfig::parse(
        "[study]\nleg_config = \"x\"\nseed = 1\nsamples = 3\nmode = [\"closed_loop\", \"reoptimize\"]",
        "s.toml",
    )
    .unwrap();
    assert_eq!(
        ok.study.mode.modes(),
        vec![Mode::ClosedLoop, Mode::Reoptimize]
    );
    let e = StudyConfig::parse(
        "[study]\nleg_config = \"x\"\nseed = 1\nsamples = 0",
        "s.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("study.samples"), "{e}");
}

/// `hsv study CFG -o DIR --json`: the summary object, the CSV and the summary file.
#[test]
fn cli_writes_csv_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("leg2-short.toml"), short_leg2_text()).unwrap();
    let cfg = dir.path().join("study.toml");
    std::fs::write(
        &cfg,
        format!("[study]\nleg_config = \"leg2-short.toml\"\nseed = 3\nsamples = 6\n{ALL_ON}"),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_hsv"))
        .args(["study", cfg.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .args(["--json", "--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["samples"], 6);
    assert_eq!(v["failed"], 0);
    assert!(v["statistics"]["propellant_lb"]["p95"].is_number());
    let csv = std::fs::read_to_string(out.join("study-samples.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert!(csv.starts_with("index,mode,status,final_time_s,q_miss_psf"));
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l.split(',').nth(1) == Some("open_loop"))
    );
    assert_eq!(v["modes"], serde_json::json!(["open_loop"]));
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("study-summary.json")).unwrap())
            .unwrap();
    assert_eq!(file["statistics"], v["statistics"]);
    assert_eq!(
        v["samples_csv"],
        out.join("study-samples.csv").display().to_string()
    );
    // a bad field: one line on stderr naming it, non-zero exit
    std::fs::write(
        &cfg,
        "[study]\nleg_config = \"leg2-short.toml\"\nseed = 3\nsamples = 6\n[study.isp]\nsigma_frac = 0.9\n",
    )
    .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_hsv"))
        .args(["study", cfg.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("study.isp.sigma_frac") && e.lines().count() == 1,
        "{e}"
    );
}

/// Small dispersions: initial-state, mass, aerodynamic, propulsion and density errors.
const SMALL: &str = "
[study.cl]
sigma_frac = 0.01
[study.cd]
sigma_frac = 0.02
[study.ct]
sigma_frac = 0.01
[study.isp]
sigma_frac = 0.01
[study.density]
sigma_frac = 0.01
altitude_field_sigma_frac = 0.01
altitude_corr_length_ft = 20000.0
[study.initial]
altitude_sigma_ft = 100.0
speed_sigma_ft_s = 5.0
flight_path_sigma_deg = 0.05
mass_sigma_lb = 200.0
";

/// `hsv study` with both loops: figures per mode, and the worst samples' MCAPs of both loops,
/// each the flight of its CSV row (terminal values, duration, propellant) with the leg's
/// derived channels (so `hsv report` reads it); worst-sample files of an earlier study in the
/// output directory are removed.
#[test]
fn cli_writes_figures_and_worst_histories_of_both_loops() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("leg2-short.toml"), short_leg2_text()).unwrap();
    let cfg = dir.path().join("study.toml");
    std::fs::write(
        &cfg,
        format!(
            "[study]\nleg_config = \"leg2-short.toml\"\nseed = 3\nsamples = 6\nworst_cases = 2\nmode = [\"open_loop\", \"closed_loop\"]\n{SMALL}"
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let stale = out.join("worst-1-sample-999.mcap");
    std::fs::write(&stale, b"old").unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_hsv"))
        .args(["study", cfg.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .args(["--json", "--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        !stale.exists(),
        "an earlier study's worst-sample file is left"
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let plots: Vec<String> = v["plots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect();
    for name in ["hist_miss_tol.png", "hist_miss_tol_closed_loop.png"] {
        assert!(
            plots.contains(&out.join(name).display().to_string()),
            "{name}"
        );
    }
    let csv = std::fs::read_to_string(out.join("study-samples.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    let mcaps: Vec<&str> = v["worst_mcaps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();
    assert_eq!(mcaps.len(), 4);
    for (k, m) in mcaps.iter().enumerate() {
        let mode = if k < 2 { "open_loop" } else { "closed_loop" };
        let h = hsv_cli::histories::read_mcap(std::path::Path::new(m)).unwrap();
        let idx = h.summary.extra["sample_index"].as_u64().unwrap();
        let row = rows
            .iter()
            .find(|r| r[0] == idx.to_string() && r[1] == mode)
            .unwrap();
        let cell = |n: &str| row[col(n)].parse::<f64>().unwrap();
        assert_eq!(h.summary.terminal[0].value, cell("q_miss_psf"), "{m}");
        assert_eq!(h.summary.terminal[1].value, cell("qdot_miss_psf_s"), "{m}");
        assert_eq!(*h.time_s.last().unwrap(), cell("final_time_s"), "{m}");
        let last = |c: &str| *h.channel(c).unwrap().last().unwrap();
        assert_eq!(last("propellant_lb"), cell("propellant_lb"), "{m}");
        assert_eq!(last("q_true_psf") - 1000.0, cell("q_miss_psf"), "{m}");
        for c in ["mach", "q_psf", "elevon_deg", "alpha_command_deg"] {
            assert!(h.channel(c).is_some(), "{m}: no {c}");
        }
        // the flight's own evaluation count (RK4 stages, cutoff search; closed loop: and
        // the guidance's sensed model error): a few per step of the ~40 s short leg
        let fe = h.iterations[0].fevals;
        assert!(fe >= 4 * (h.time_s.len() - 1), "{m}: fevals {fe}");
        assert!(
            m.contains(if k < 2 {
                "/worst-"
            } else {
                "/worst-closed_loop-"
            }),
            "{m}"
        );
        let r = std::process::Command::new(env!("CARGO_BIN_EXE_hsv"))
            .args(["report", m])
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
}

/// The closed loop with a zero dispersion is the nominal, bit for bit (every feedback
/// correction exactly zero; the same steps and evaluations as the open-loop forward sweep).
#[test]
fn closed_loop_zero_dispersion_is_the_nominal_bit_for_bit() {
    let nom = nominal();
    let leg = nom.template.build();
    let gains = Gains::compute(
        &leg,
        &nom.controls,
        nom.method,
        &ClosedLoopSettings::default(),
    )
    .unwrap();
    assert!(gains.i_psipsi.iter().chain(&gains.b).all(|v| v.is_finite()));
    assert!(gains.i_psipsi.iter().any(|v| *v != 0.0));
    let mut s0 = Sweep::new(&leg);
    let o0 = fly_nominal(&leg, &nom.controls, nom.method, &mut s0).unwrap();
    let mut w = ClosedLoopWork::default();
    let o1 = fly_closed_loop(
        &leg,
        &nom.controls,
        nom.method,
        &gains,
        &Sample::zero(0),
        &mut w,
    )
    .unwrap();
    let xs: Vec<f64> = (0..s0.n_boundaries())
        .flat_map(|b| s0.state(b).to_vec())
        .collect();
    assert_eq!(bits(&xs), bits(w.states()), "trajectory differs");
    assert_eq!(o0, o1);
    assert_eq!(o1, nom.outcome);
    // the same integration evaluations plus the guidance's two per update
    assert!(
        w.fevals() > s0.total_fevals(),
        "{} {}",
        w.fevals(),
        s0.total_fevals()
    );
    assert_eq!((w.fevals() - s0.total_fevals()) % 2, 0);
    // through the study: a zero-dispersion study in both modes
    let cfg = study("mode = [\"open_loop\", \"closed_loop\"]");
    let recs = run_study(nom, &cfg.study, 0..3, 2).unwrap();
    assert_eq!(recs.len(), 6);
    for r in &recs {
        assert_eq!(
            r.record.outcome.as_ref().unwrap(),
            &nom.outcome,
            "{:?}",
            r.mode
        );
    }
    assert_eq!(recs[0].mode, Mode::OpenLoop);
    assert_eq!(recs[1].mode, Mode::ClosedLoop);
}

/// Small dispersions: the neighboring-optimal feedback reduces the terminal constraint miss
/// (`miss_tol`, the scaled norm of Psi) by at least 10x against the open loop in RMS
/// (measured ratios printed with `--nocapture`), over 16 samples with every small dispersion
/// on at once (aerodynamics, propulsion, density with its altitude field, initial state), and
/// no sample is made worse: each one's miss falls by at least 3x.
#[test]
fn closed_loop_reduces_the_terminal_miss_tenfold() {
    let nom = nominal();
    let cfg = study(&format!("mode = [\"open_loop\", \"closed_loop\"]\n{SMALL}"));
    let recs = run_study(nom, &cfg.study, 0..16, 2).unwrap();
    let (mut so, mut sc) = (0.0, 0.0);
    let mut worst_ratio = f64::INFINITY;
    for pair in recs.chunks(2) {
        let o = pair[0].record.outcome.as_ref().unwrap();
        let c = pair[1].record.outcome.as_ref().unwrap();
        let ratio = o.miss_tol / c.miss_tol;
        println!(
            "sample {}: open-loop miss {:.4} ({:+.3} psf, {:+.4} psf/s), closed-loop {:.4} ({:+.4} psf, {:+.5} psf/s), ratio {:.1}; propellant {:.1} vs {:.1} lb; q_max {:.1} vs {:.1}",
            pair[0].record.index,
            o.miss_tol,
            o.q_miss_psf,
            o.qdot_miss_psf_s,
            c.miss_tol,
            c.q_miss_psf,
            c.qdot_miss_psf_s,
            ratio,
            o.propellant_lb,
            c.propellant_lb,
            o.q_max_psf,
            c.q_max_psf
        );
        so += o.miss_tol * o.miss_tol;
        sc += c.miss_tol * c.miss_tol;
        worst_ratio = worst_ratio.min(ratio);
    }
    let rms_ratio = (so / sc).sqrt();
    println!("RMS miss ratio open/closed {rms_ratio:.1}, worst per-sample ratio {worst_ratio:.1}");
    assert!(rms_ratio >= 10.0, "RMS ratio {rms_ratio}");
    assert!(worst_ratio >= 3.0, "worst per-sample ratio {worst_ratio}");
}

/// Exploration aid (ignored): `STUDY_BODY` (extra `[study]` TOML, `\n` escaped) and
/// `STUDY_SAMPLES`; prints open- and closed-loop misses per sample.
#[test]
#[ignore]
fn explore_closed_loop() {
    let nom = nominal();
    let body = std::env::var("STUDY_BODY")
        .unwrap_or_default()
        .replace("\\n", "\n");
    let n: u64 = std::env::var("STUDY_SAMPLES").map_or(6, |v| v.parse().unwrap());
    let cfg = study(&format!("mode = [\"open_loop\", \"closed_loop\"]\n{body}"));
    let recs = run_study(nom, &cfg.study, 0..n, 2).unwrap();
    let (mut so, mut sc) = (0.0, 0.0);
    for pair in recs.chunks(2) {
        let o = pair[0].record.outcome.as_ref().unwrap();
        let c = pair[1].record.outcome.as_ref().unwrap();
        println!(
            "{}: open {:.3} ({:+.3}, {:+.4}) closed {:.3} ({:+.4}, {:+.5}) ratio {:.1} tf {:.2}/{:.2}",
            pair[0].record.index,
            o.miss_tol,
            o.q_miss_psf,
            o.qdot_miss_psf_s,
            c.miss_tol,
            c.q_miss_psf,
            c.qdot_miss_psf_s,
            o.miss_tol / c.miss_tol,
            o.final_time_s,
            c.final_time_s
        );
        so += o.miss_tol * o.miss_tol;
        sc += c.miss_tol * c.miss_tol;
    }
    println!("RMS ratio {:.2}", (so / sc).sqrt());
}

/// The replay problem's Jacobians (dispersed model, density ratio slope, Q hold on the true Q,
/// true-Q terminal constraints) and the gradients of its running cost and path inequalities in
/// the true air (leg 2, and leg 1's Q <= Q_D) against central differences, with every
/// dispersion on (dropping the density ratio's slope from the true air fails both legs' checks:
/// 3.5e-4).
#[test]
fn replay_jacobians_match_finite_differences() {
    let nom = nominal();
    let leg = nom.template.build();
    let cfg = study(ALL_ON);
    let mut s = Sweep::new(&leg);
    fly_nominal(&leg, &nom.controls, nom.method, &mut s).unwrap();
    let mut u = [0.0; 2];
    for i in 0..4 {
        let sample = dispersion::draw(&cfg.study, i);
        assert!(sample.density.eval(30_000.0).1 != 0.0);
        let b = (i as usize + 1) * s.n_boundaries() / 5;
        let x = s.state(b).to_vec();
        nom.controls.eval(s.time(b), &mut u);
        let [ef, ep] = hsv_cli::study::replay::replay_jacobian_error(&leg, &sample, &x, &u);
        let [el, ec] = hsv_cli::study::replay::replay_cost_gradient_error(&leg, &sample, &x, &u);
        println!(
            "sample {i}, boundary {b}: f_x/f_u error {ef:.2e}, Psi_x error {ep:.2e}, \
             L_x/L_u error {el:.2e}, c_x error {ec:.2e}"
        );
        assert!(ef < 1e-4 && ep < 1e-4, "{ef:e} {ep:e}");
        assert!(el < 1e-4 && ec < 1e-4, "{el:e} {ec:e}");
    }
    // leg 1: its path inequality Q <= Q_D on the true Q (the density slope term included),
    // along the shipped leg 1's initial guess
    let l1 = LegConfig::load(&cases().join("leg1.toml")).unwrap();
    let setup = hsv_cli::legs::setup(l1, &mut ()).unwrap();
    let p1 = &setup.problem;
    let mut s1 = Sweep::new(p1);
    fly_nominal(p1, &setup.guess.controls, setup.options.method, &mut s1).unwrap();
    for i in 0..4 {
        let sample = dispersion::draw(&cfg.study, i);
        let b = (i as usize + 1) * s1.n_boundaries() / 5;
        let x = s1.state(b).to_vec();
        setup.guess.controls.eval(s1.time(b), &mut u);
        let [el, ec] = hsv_cli::study::replay::replay_cost_gradient_error(p1, &sample, &x, &u);
        println!("leg 1, sample {i}, boundary {b}: L_x/L_u error {el:.2e}, c_x error {ec:.2e}");
        assert!(el < 1e-4 && ec < 1e-4, "{el:e} {ec:e}");
    }
}

/// The study's fast paths give the bits of the general ones (every dispersion on, states along
/// the nominal): the flown boundaries' true Q without side effects, the Q hold on the model's
/// own air data, and that air data against the atmosphere's.
#[test]
fn fast_paths_give_the_general_paths_bits() {
    let nom = nominal();
    let leg = nom.template.build();
    let cfg = study(ALL_ON);
    let mut s = Sweep::new(&leg);
    fly_nominal(&leg, &nom.controls, nom.method, &mut s).unwrap();
    let mut checked = 0;
    for i in 0..4 {
        let sample = dispersion::draw(&cfg.study, i);
        for b in (0..s.n_boundaries()).step_by(7) {
            let x = s.state(b).to_vec();
            for (k, [a, f]) in hsv_cli::study::replay::fast_path_pairs(&leg, &sample, &x)
                .into_iter()
                .enumerate()
            {
                assert!(a.is_finite(), "sample {i} boundary {b} pair {k}: {a}");
                assert_eq!(a.to_bits(), f.to_bits(), "sample {i} boundary {b} pair {k}");
                checked += 1;
            }
        }
    }
    assert!(checked > 100, "{checked}");
}

/// Re-optimization: with a zero dispersion the warm start is the converged nominal and the
/// solve stops at iteration 0 with the nominal's figures exactly; under small dispersions a
/// few samples re-solve (fast settings) and the propellant distribution is reported.
#[test]
fn reoptimize_zero_dispersion_and_small_dispersions() {
    let nom = nominal();
    assert!(nom.converged);
    let cfg = study("mode = \"reoptimize\"");
    let recs = run_study(nom, &cfg.study, 0..1, 1).unwrap();
    let f = recs[0].solve.unwrap();
    println!("zero dispersion: {f:?}");
    assert_eq!(f.iterations, 0, "{f:?}");
    assert!(f.converged);
    assert_eq!(recs[0].record.outcome.as_ref().unwrap(), &nom.outcome);
    let cfg = study(&format!(
        "mode = [\"open_loop\", \"reoptimize\"]\n[study.reoptimize]\nmax_iterations = 15\n{SMALL}"
    ));
    let recs = run_study(nom, &cfg.study, 0..3, 2).unwrap();
    for pair in recs.chunks(2) {
        let o = pair[0].record.outcome.as_ref().unwrap();
        let r = pair[1].record.outcome.as_ref().unwrap();
        let f = pair[1].solve.unwrap();
        println!(
            "sample {}: open loop {:.1} lb, miss {:.2}, |Q - Q_D| > 5 psf for {:.1} s; \
             re-optimized {:.1} lb, miss {:.3}, {:.1} s, Q {:.1}-{:.1} psf, {} iterations, \
             converged {} (leg {:.1} s)",
            pair[0].record.index,
            o.propellant_lb,
            o.miss_tol,
            o.time_outside_5psf_s,
            r.propellant_lb,
            r.miss_tol,
            r.time_outside_5psf_s,
            r.q_min_psf,
            r.q_max_psf,
            f.iterations,
            f.converged,
            r.final_time_s
        );
        assert!(r.miss_tol < o.miss_tol, "{r:?} vs {o:?}");
        // the re-solve holds the TRUE dynamic pressure (the dispersed density) near Q_D: its
        // running cost and path constraints see the sample's air, not the model atmosphere
        assert!(
            r.time_outside_5psf_s < 0.05 * r.final_time_s,
            "{} s of {} s outside 5 psf",
            r.time_outside_5psf_s,
            r.final_time_s
        );
    }
    let summary = output::summarize_modes(nom, &recs, 2);
    assert_eq!(summary.modes, vec!["open_loop", "reoptimize"]);
    let re = &summary.by_mode["reoptimize"];
    println!(
        "reoptimize: propellant mean {:.1} sigma {:.1} lb; iterations mean {:.1}; converged {}/{}",
        re.statistics["propellant_lb"].mean,
        re.statistics["propellant_lb"].sigma,
        re.solve_iterations.unwrap().mean,
        re.solve_converged.unwrap(),
        re.samples
    );
    let csv = output::to_csv_modes(&recs);
    assert!(csv.starts_with("index,mode,status,"));
    assert!(csv.lines().nth(2).unwrap().starts_with("0,reoptimize,ok,"));
}

/// 1 and 2 threads give identical closed-loop records.
#[test]
fn closed_loop_does_not_depend_on_threads() {
    let nom = nominal();
    let cfg = study(&format!(
        "mode = [\"closed_loop\", \"open_loop\"]\n{ALL_ON}"
    ));
    let one = run_study(nom, &cfg.study, 0..6, 1).unwrap();
    let two = run_study(nom, &cfg.study, 0..6, 2).unwrap();
    assert!(one.iter().all(|r| r.record.outcome.is_ok()), "{one:?}");
    assert_eq!(one, two);
    assert_eq!(output::to_csv_modes(&one), output::to_csv_modes(&two));
    let part = run_study(nom, &cfg.study, 4..6, 2).unwrap();
    assert_eq!(part[..], one[8..12]);
    assert_ne!(one[0].record.outcome, one[1].record.outcome);
}

/// The worked study of docs/ROBUSTNESS.md (ignored: solves the shipped legs 1 and 2):
/// `data/cases/leg2-study.toml`, open and closed loop on the same 200 samples.
#[test]
#[ignore]
fn worked_study_open_and_closed_loop() {
    let cfg = StudyConfig::load(&cases().join("leg2-study.toml")).unwrap();
    let nom = Nominal::solve_for(&cfg).unwrap();
    let t0 = std::time::Instant::now();
    let recs = run_study(&nom, &cfg.study, 0..cfg.study.samples as u64, 2).unwrap();
    println!(
        "{} records in {:.2} s",
        recs.len(),
        t0.elapsed().as_secs_f64()
    );
    let s = output::summarize_modes(&nom, &recs, 3);
    println!("nominal {:?}", nom.outcome);
    for (m, ms) in &s.by_mode {
        println!("{m}: failed {}", ms.failed);
        for c in [
            "miss_tol",
            "q_miss_psf",
            "qdot_miss_psf_s",
            "q_max_psf",
            "q_min_psf",
            "time_outside_5psf_s",
            "propellant_lb",
            "final_time_s",
        ] {
            let st = ms.statistics[c];
            println!(
                "  {c:<22} mean {:>12.4} sigma {:>10.4} p5 {:>12.4} p50 {:>12.4} p95 {:>12.4} max {:>12.4}",
                st.mean, st.sigma, st.p5, st.p50, st.p95, st.max
            );
        }
    }
    let (mut so, mut sc) = (0.0, 0.0);
    for pair in recs.chunks(2) {
        if let (Ok(o), Ok(c)) = (&pair[0].record.outcome, &pair[1].record.outcome) {
            so += o.miss_tol * o.miss_tol;
            sc += c.miss_tol * c.miss_tol;
        }
    }
    println!("RMS miss ratio open/closed {:.2}", (so / sc).sqrt());
}

/// A leg with the command form of the alpha floor (`controls.alpha_floor = "command"`, the
/// floor raised to 3 deg so that it clamps along the guess): the replay and the closed loop fly
/// the leg's own control law, floor included, so a zero-dispersion study in both modes is the
/// nominal bit for bit; with the penalty form's law the clamped arcs would differ.
#[test]
fn command_alpha_floor_zero_dispersion_is_the_nominal() {
    let text = short_leg2_text()
        .replace("[controls]\n", "[controls]\nalpha_floor = \"command\"\n")
        .replace("alpha_min_deg = -1.0", "alpha_min_deg = 3.0");
    assert!(text.contains("alpha_min_deg = 3.0"));
    let mut cfg = LegConfig::parse(&text, "leg2-short.toml").unwrap();
    cfg.dir = cases();
    let setup = hsv_cli::legs::setup(cfg, &mut ()).unwrap();
    let nom = Nominal::from_solution(
        &setup.problem,
        setup.guess.controls.clone(),
        setup.options.method,
        false,
        0.0,
        "leg2-short.toml".into(),
    )
    .unwrap();
    // the floor clamps somewhere along the flown nominal: the unfloored command is below it
    let leg = nom.template.build();
    let mut unfloored = nom.template.build();
    unfloored.alpha_floor = hsv_cli::legs::problem::AlphaFloor::Penalty;
    let mut sw = Sweep::new(&leg);
    let o = fly_nominal(&leg, &nom.controls, nom.method, &mut sw).unwrap();
    assert_eq!(o, nom.outcome);
    let a_min = 3.0f64.to_radians();
    let mut u = [0.0; 2];
    let clamped = (0..sw.n_boundaries())
        .filter(|&b| {
            nom.controls.eval(sw.time(b), &mut u);
            unfloored.alpha_command(sw.state(b), &u) < a_min
        })
        .count();
    assert!(clamped > 0, "the floor never acts");
    // the replay's Jacobians carry the floor's slope (zero where it clamps): against finite
    // differences at clamped states away from the kink, dispersed, as the unfloored check
    let disp = study(ALL_ON);
    let sample = dispersion::draw(&disp.study, 0);
    let mut checked = 0;
    for b in 0..sw.n_boundaries() {
        nom.controls.eval(sw.time(b), &mut u);
        if unfloored.alpha_command(sw.state(b), &u) < a_min - 0.5f64.to_radians() {
            let x = sw.state(b).to_vec();
            let [ef, ep] = hsv_cli::study::replay::replay_jacobian_error(&leg, &sample, &x, &u);
            assert!(ef < 1e-4 && ep < 1e-4, "boundary {b}: {ef:e} {ep:e}");
            checked += 1;
        }
    }
    assert!(checked > 0, "no clamped state away from the kink");
    let cfg = study("mode = [\"open_loop\", \"closed_loop\"]");
    let recs = run_study(&nom, &cfg.study, 0..2, 2).unwrap();
    assert_eq!(recs.len(), 4);
    for r in &recs {
        assert_eq!(
            r.record.outcome.as_ref().unwrap(),
            &nom.outcome,
            "{:?}",
            r.mode
        );
    }
}
