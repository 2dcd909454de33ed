//! Parameter sweeps and study outputs (issue 8, capabilities 3 and 6): a 4-point Q_D sweep of a
//! short leg 2 (from a fixed initial state to 6000 ft/s, 40 intervals) whose point at the base
//! config's Q_D is the plain leg solve, warm starts that save iterations against cold starts,
//! a thread-count-independent table, valid PNG figures, typed config errors; and a study's
//! figures and worst-sample MCAP histories, whose terminal values are the per-sample CSV's.

use std::path::{Path, PathBuf};

use hsv_cli::commands::study::{StudyArgs, run_study};
use hsv_cli::config::{ConfigError, LegConfig};
use hsv_cli::histories::read_mcap;
use hsv_cli::study::sweep::{self, SweepConfig};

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

/// A temporary directory holding `leg2-short.toml` (fixed initial state, to 6000 ft/s) and the
/// sweep file `body`.
fn sweep_dir(body: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("leg2-short.toml"), short_leg2_text()).unwrap();
    let p = dir.path().join("sweep.toml");
    std::fs::write(&p, body).unwrap();
    (dir, p)
}

fn no_progress(_: usize, _: usize) {}

/// A sweep file in `dir` over `values` of Q_D on the leg config `leg`.
fn qd_sweep(dir: &Path, leg: &str, values: &str, extra: &str) -> PathBuf {
    let p = dir.join("sweep.toml");
    std::fs::write(
        &p,
        format!(
            "[sweep]\nleg_config = \"{leg}\"\n{extra}\n[[sweep.parameter]]\nfield = \"target.q_target_psf\"\nvalues = {values}\n"
        ),
    )
    .unwrap();
    p
}

/// Leg 1 over Q_D = 950, 1000, 1050 psf: the start point is the base config's own Q_D, solved
/// exactly as the plain leg solve; the others are warm-started from it and take fewer
/// iterations than cold solves of the same points; the table does not depend on the thread
/// count.
#[test]
fn sweep_reproduces_the_base_solve_and_warm_starts_save_iterations() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(cases().join("leg1.toml"), dir.path().join("leg1.toml")).unwrap();
    let path = qd_sweep(dir.path(), "leg1.toml", "[950.0, 1000.0, 1050.0]", "");
    let cfg = SweepConfig::load(&path).unwrap();
    assert_eq!(cfg.chain, vec![1]);
    assert_eq!(cfg.points.len(), 3);
    assert_eq!(cfg.start, 1, "the point at the base Q_D = 1000 psf");
    let (waves, parent) = cfg.waves();
    assert_eq!(waves, vec![vec![1], vec![0, 2]]);
    assert_eq!(parent, vec![Some(1), None, Some(1)]);

    let warm = sweep::run(&cfg, 2, &no_progress).unwrap();
    // the plain leg solve of the base config
    let plain = hsv_cli::legs::solve_config(
        LegConfig::load(&dir.path().join("leg1.toml")).unwrap(),
        &mut (),
    )
    .unwrap();
    assert!(plain.converged);
    let p1 = &warm.points[1];
    assert_eq!(p1.warm_from, None);
    assert_eq!(p1.iterations, plain.iterations);
    assert_eq!(p1.propellant_lb.to_bits(), plain.propellant_lb.to_bits());
    assert_eq!(p1.q_max_psf.to_bits(), plain.q_max_psf.to_bits());
    assert_eq!(
        warm.solutions[1].as_ref().unwrap().last.solution.controls,
        plain.solution.controls
    );

    let mut cold_cfg = cfg.clone();
    cold_cfg.sweep.cold = true;
    let cold = sweep::run(&cold_cfg, 2, &no_progress).unwrap();
    for i in [0, 2] {
        let (w, c) = (&warm.points[i], &cold.points[i]);
        eprintln!(
            "point {i} Q_D {}: warm {} iterations (from {:?}), cold {} (converged {}); propellant {} / {} lb",
            w.values[0].1,
            w.iterations,
            w.warm_from,
            c.iterations,
            c.converged,
            w.propellant_lb,
            c.propellant_lb
        );
        // the warm start converges; the cold start of the same point takes more iterations
        // (at 950 psf its step control fails after 1000, 141 psf off Q_D: measured)
        assert!(w.converged, "{w:?}");
        assert_eq!(w.warm_from, Some(1));
        assert_eq!(c.warm_from, None);
        assert_eq!(w.legs[0].warm_failed_iterations, None);
        assert!(
            w.iterations < c.iterations,
            "point {i}: warm {} cold {}",
            w.iterations,
            c.iterations
        );
        // the Q limit is met
        assert!(
            w.q_max_psf < cfg.points[i].legs[0].target.q_target_psf + 5.0,
            "{w:?}"
        );
    }

    // one thread: the same table, bit for bit
    let one = sweep::run(&cfg, 1, &no_progress).unwrap();
    for (a, b) in one.points.iter().zip(&warm.points) {
        assert_eq!(a.iterations, b.iterations);
        assert_eq!(a.propellant_lb.to_bits(), b.propellant_lb.to_bits());
        assert_eq!(a.warm_from, b.warm_from);
    }
}

/// Leg 2 after leg 1 (`[start] previous_leg_config`): Q_D set on both legs, leg 2 started from
/// each point's own leg-1 end; at the base Q_D the chain is the plain leg-2 solve (which
/// solves leg 1 on the way): leg 1 bit for bit, leg 2 from the same end state.
#[test]
fn chained_sweep_starts_leg2_from_each_points_leg1_end() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(cases().join("leg1.toml"), dir.path().join("leg1.toml")).unwrap();
    let leg2 = std::fs::read_to_string(cases().join("leg2.toml"))
        .unwrap()
        .replace("v_target_ft_s = 20000.0", "v_target_ft_s = 6000.0")
        .replace("intervals = 400", "intervals = 40");
    std::fs::write(dir.path().join("leg2-short.toml"), leg2).unwrap();
    let path = qd_sweep(dir.path(), "leg2-short.toml", "[1000.0, 1050.0]", "");
    let cfg = SweepConfig::load(&path).unwrap();
    assert_eq!(cfg.chain, vec![1, 2]);
    let r = sweep::run(&cfg, 2, &no_progress).unwrap();
    let plain = hsv_cli::legs::solve_config(
        LegConfig::load(&dir.path().join("leg2-short.toml")).unwrap(),
        &mut (),
    )
    .unwrap();
    let prev = plain.previous.as_ref().unwrap();
    let p0 = &r.points[0];
    assert_eq!(
        p0.legs[0].propellant_lb.to_bits(),
        prev.propellant_lb.to_bits()
    );
    assert_eq!(p0.legs[0].iterations, prev.iterations);
    let s0 = r.solutions[0].as_ref().unwrap();
    assert_eq!(
        s0.last.solution.states[..9],
        plain.solution.states[..9],
        "leg 2 starts at leg 1's end"
    );
    // leg 2's guess is built from the [initial_state] form of that end state (rounded through
    // degrees and lb): the same solve to a few ulps of the guess
    assert!(
        (p0.legs[1].propellant_lb - plain.propellant_lb).abs() < 1e-6 * plain.propellant_lb,
        "{} vs {}",
        p0.legs[1].propellant_lb,
        plain.propellant_lb
    );
    // the second point: Q_D on both legs, leg 2 from its own leg 1
    let p1 = &r.points[1];
    assert!(p1.converged, "{p1:?}");
    assert_eq!(p1.warm_from, Some(0));
    let s1 = r.solutions[1].as_ref().unwrap();
    assert!((p1.legs[0].q_max_psf - 1050.0).abs() < 5.0, "{p1:?}");
    assert!((s1.last.solution.constraints[0]).abs() < 0.1);
    let x0 = &s1.last.solution.states[..9];
    assert_ne!(x0, &s0.last.solution.states[..9]);
    // the lowest flown alpha: leg 2's is the minimum of state 7 over its grid, the
    // point's the minimum over both legs (leg 1's from the plain solve at the start point)
    for (p, s) in [(p0, s0), (p1, s1)] {
        let a2 = s
            .last
            .solution
            .states
            .chunks_exact(9)
            .map(|x| x[7].to_degrees())
            .fold(f64::INFINITY, f64::min);
        assert_eq!(p.legs[1].alpha_min_deg, a2);
        assert_eq!(p.alpha_min_deg, p.legs[0].alpha_min_deg.min(a2));
    }
    let a1 = prev
        .solution
        .states
        .chunks_exact(9)
        .map(|x| x[7].to_degrees())
        .fold(f64::INFINITY, f64::min);
    assert_eq!(p0.legs[0].alpha_min_deg, a1);
}

fn assert_png(p: &Path) {
    let bytes = std::fs::read(p).unwrap();
    assert!(bytes.len() > 1000, "{}: {} bytes", p.display(), bytes.len());
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", p.display());
    let dec = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    assert!(info.width >= 200 && info.height >= 200);
    // not a blank image
    assert!(buf.iter().any(|&b| b < 128), "{} is blank", p.display());
}

/// `hsv study SWEEP.toml` writes the trade table (CSV + JSON), the summary and the plot.
#[test]
fn sweep_command_writes_table_and_plot() {
    let (dir, path) = sweep_dir(
        "[sweep]\nleg_config = \"leg2-short.toml\"\n[[sweep.parameter]]\nfield = \"target.q_target_psf\"\nfrom = 950.0\nto = 1050.0\npoints = 3\n",
    );
    let out = dir.path().join("out");
    let args = StudyArgs {
        config: path.clone(),
        output: out.clone(),
        json: true,
        threads: Some(2),
        samples: None,
    };
    let v = run_study(&args).unwrap();
    assert_eq!(v["points"], 3);
    assert_eq!(v["start_index"], 1);
    let csv = std::fs::read_to_string(v["table_csv"].as_str().unwrap()).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4);
    assert!(lines[0].starts_with(
        "index,target.q_target_psf,converged,propellant_lb,iterations,q_max_psf,alpha_min_deg,"
    ));
    assert!(lines[2].starts_with("1,1000,true,"), "{}", lines[2]);
    let table: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(v["table_json"].as_str().unwrap()).unwrap())
            .unwrap();
    assert_eq!(table.as_array().unwrap().len(), 3);
    assert_png(Path::new(v["plot_png"].as_str().unwrap()));
    assert!(out.join("sweep-summary.json").exists());
}

fn sweep_error(body: &str) -> ConfigError {
    let (_dir, path) = sweep_dir(body);
    SweepConfig::load(&path).unwrap_err()
}

/// Config errors name the sweep file, the field and the allowed range.
#[test]
fn sweep_config_errors_name_file_field_and_range() {
    let head = "[sweep]\nleg_config = \"leg2-short.toml\"\n[[sweep.parameter]]\nfield = \"target.q_target_psf\"\n";
    let e = sweep_error(&format!("{head}from = 500.0\nto = 900.0\npoints = 1\n"));
    let s = e.to_string();
    assert!(matches!(e, ConfigError::Range { .. }), "{s}");
    assert!(
        s.contains("sweep.toml")
            && s.contains("sweep.parameter[0].points")
            && s.contains("[2, 1000]"),
        "{s}"
    );
    // a value outside the leg config's own range: named with the leg field's range
    let e = sweep_error(&format!("{head}values = [1000.0, 5000.0]\n"));
    let s = e.to_string();
    assert!(
        s.contains("sweep.toml")
            && s.contains("sweep.parameter")
            && s.contains("target.q_target_psf = 5000")
            && s.contains("[100, 3000]"),
        "{s}"
    );
    // an unknown field of the leg config
    let e = sweep_error(
        "[sweep]\nleg_config = \"leg2-short.toml\"\n[[sweep.parameter]]\nfield = \"target.q_limit\"\nvalues = [1.0]\n",
    );
    assert!(e.to_string().contains("q_limit"), "{e}");
    // neither values nor a range
    let e = sweep_error(&format!("{head}from = 500.0\n"));
    assert!(e.to_string().contains("sweep.parameter[0].values"), "{e}");
    // a leg not solved
    let e = sweep_error(&format!("{head}legs = [1]\nvalues = [900.0]\n"));
    assert!(e.to_string().contains("sweep.parameter[0].legs"), "{e}");
    // bad combine
    let e = sweep_error(
        "[sweep]\nleg_config = \"leg2-short.toml\"\ncombine = \"spiral\"\n[[sweep.parameter]]\nfield = \"target.q_target_psf\"\nvalues = [900.0]\n",
    );
    assert!(e.to_string().contains("sweep.combine"), "{e}");
    // a missing leg config
    let e = sweep_error(
        "[sweep]\nleg_config = \"nope.toml\"\n[[sweep.parameter]]\nfield = \"target.q_target_psf\"\nvalues = [900.0]\n",
    );
    assert!(e.to_string().contains("sweep.leg_config"), "{e}");
}

/// The shipped Q_D sweep validates: legs 1 and 2, 20 points from 500 to 2000 psf, started
/// next to the base 1000 psf.
#[test]
fn shipped_qlimit_sweep_validates() {
    let cfg = SweepConfig::load(&cases().join("qlimit-sweep.toml")).unwrap();
    assert_eq!(cfg.chain, vec![1, 2]);
    assert_eq!(cfg.points.len(), 20);
    let q = |i: usize| {
        cfg.points[i]
            .legs
            .iter()
            .map(|l| l.target.q_target_psf)
            .collect::<Vec<_>>()
    };
    assert_eq!(q(0), vec![500.0, 500.0]);
    assert_eq!(q(19), vec![2000.0, 2000.0]);
    assert!((cfg.points[cfg.start].legs[1].target.q_target_psf - 1000.0).abs() < 40.0);
    // leg 2 still names leg 1 as its start (the sweep starts it from each point's leg-1 end)
    assert!(cfg.points[0].legs[1].start.is_some());
    // leg 1's flight-path end bound, on leg 1 only
    for p in &cfg.points {
        assert_eq!(p.legs[0].target.gamma_final_max_deg, Some(20.0));
        assert_eq!(p.legs[1].target.gamma_final_max_deg, None);
    }
}

/// The shipped Q_D sweep, full size (legs 1 + 2 to 20,000 ft/s, 500-2000 psf, about 12 s on 2
/// threads): with leg 1's end bounded at 20 deg, the trade converges within the aero data.
/// Measured (2026-12-14, Intel Xeon): all 20 points converge, the bound active at 973.7 and
/// 1210.5 psf, the lowest flown alpha -1.19 deg (the floor's penalty tolerance is 0.2 deg below
/// -1), max Q at most 7.4 psf above Q_D, propellant falling from 181,833 lb at 500 psf to
/// 119,113 lb at 2000 psf. Asserted: at least 18 of 20 (a leg-1 iteration path changes with
/// the CPU's last libm bits, docs/ROBUSTNESS.md), and every converged point inside the data,
/// at Q_D, and no more than 0.5 % above its lower-Q_D converged neighbour's propellant (the
/// trade falls monotonically; 0.5 % is below the spread of leg 1's local minima, 8 %).
#[test]
fn shipped_qlimit_sweep_converges_within_the_aero_data() {
    let cfg = SweepConfig::load(&cases().join("qlimit-sweep.toml")).unwrap();
    let r = sweep::run(&cfg, 2, &no_progress).unwrap();
    print!("{}", sweep::to_csv(&cfg, &r.points));
    let converged: Vec<_> = r.points.iter().filter(|p| p.converged).collect();
    assert!(converged.len() >= 18, "{} of 20 converged", converged.len());
    for p in &converged {
        let q_d = cfg.points[p.index].legs[1].target.q_target_psf;
        assert!(p.alpha_min_deg > -1.2, "{p:?}");
        assert!(p.q_max_psf < q_d + 10.0, "{p:?}");
        let l1 = &p.legs[0];
        assert!(l1.gamma_end_deg <= 20.0 + 0.05, "{l1:?}");
        if l1.gamma_free_end_deg.is_some() {
            assert!((l1.gamma_end_deg - 20.0).abs() <= 0.05, "{l1:?}");
        }
    }
    for w in converged.windows(2) {
        assert!(
            w[1].propellant_lb < w[0].propellant_lb * 1.005,
            "{:?} then {:?}",
            w[0],
            w[1]
        );
    }
}

#[test]
fn shipped_heat_limit_sweep_validates() {
    let cfg = SweepConfig::load(&cases().join("heat-limit-sweep.toml")).unwrap();
    assert_eq!(cfg.chain, vec![1, 2]);
    assert_eq!(cfg.points.len(), 6);
    let limit = |i: usize| {
        cfg.points[i].legs[1]
            .heat
            .as_ref()
            .and_then(|h| h.heat_flux_limit_btu_ft2_s)
    };
    assert_eq!(limit(0), Some(300.0));
    assert_eq!(limit(5), Some(175.0));
    // the start point is the base config's limit; leg 1 has no limit
    assert_eq!(limit(cfg.start), Some(250.0));
    assert!(cfg.points.iter().all(|p| {
        p.legs[0]
            .heat
            .as_ref()
            .is_none_or(|h| h.heat_flux_limit_btu_ft2_s.is_none())
    }));
}

/// A study writes histograms and scatter plots, and the MCAP histories of its worst samples,
/// readable by the MCAP reader, whose terminal values equal the per-sample CSV's.
#[test]
fn study_writes_plots_and_worst_sample_histories() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("leg2-short.toml"), short_leg2_text()).unwrap();
    let study = dir.path().join("study.toml");
    std::fs::write(
        &study,
        "[study]\nleg_config = \"leg2-short.toml\"\nseed = 7\nsamples = 16\nworst_cases = 3\n[study.cd]\nsigma_frac = 0.05\n[study.density]\nsigma_frac = 0.02\n[study.initial]\naltitude_sigma_ft = 200.0\nmass_sigma_lb = 500.0\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let args = StudyArgs {
        config: study,
        output: out.clone(),
        json: true,
        threads: Some(2),
        samples: None,
    };
    let v = run_study(&args).unwrap();
    let plots: Vec<&str> = v["plots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    for name in [
        "hist_propellant_lb.png",
        "hist_miss_tol.png",
        "hist_q_max_psf.png",
        "scatter_propellant_lb_vs_q_max_psf.png",
        "scatter_miss_tol_vs_q_max_psf.png",
    ] {
        let p = out.join(name);
        assert!(
            plots.contains(&p.display().to_string().as_str()),
            "{name} not listed"
        );
        assert_png(&p);
    }
    // the per-sample CSV
    let csv = std::fs::read_to_string(v["samples_csv"].as_str().unwrap()).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    let mcaps = v["worst_mcaps"].as_array().unwrap();
    assert_eq!(mcaps.len(), 3);
    let worst: Vec<u64> = v["worst_cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["index"].as_u64().unwrap())
        .collect();
    for (rank, m) in mcaps.iter().enumerate() {
        let path = Path::new(m.as_str().unwrap());
        let h = read_mcap(path).unwrap();
        let idx = h.summary.extra["sample_index"].as_u64().unwrap();
        assert_eq!(idx, worst[rank], "worst order");
        assert!(path.ends_with(format!("worst-{}-sample-{idx}.mcap", rank + 1)));
        let row = rows.iter().find(|r| r[0] == idx.to_string()).unwrap();
        let cell = |n: &str| row[col(n)].parse::<f64>().unwrap();
        assert_eq!(h.summary.terminal[0].value, cell("q_miss_psf"));
        assert_eq!(h.summary.terminal[1].value, cell("qdot_miss_psf_s"));
        assert_eq!(h.summary.final_time_s, cell("final_time_s"));
        assert_eq!(*h.time_s.last().unwrap(), cell("final_time_s"));
        let last = |c: &str| *h.channel(c).unwrap().last().unwrap();
        assert_eq!(last("propellant_lb"), cell("propellant_lb"));
        assert_eq!(last("altitude_ft"), cell("altitude_final_ft"));
        let q_d = 1000.0;
        assert_eq!(last("q_true_psf") - q_d, cell("q_miss_psf"));
        let qmax = h
            .channel("q_true_psf")
            .unwrap()
            .into_iter()
            .fold(f64::MIN, f64::max);
        assert_eq!(qmax, cell("q_max_psf"));
        assert_eq!(
            h.summary.extra["dispersion"]["cd_relative"]
                .as_f64()
                .unwrap(),
            cell("cd_relative")
        );
    }
}

/// The Q-hold gain schedule (`controls.q_hold_gain_reference_psf`): at Q_D = the reference the
/// factor is exactly 1 and the solve is bit for bit the unscheduled one; elsewhere both gains
/// are multiplied by `(Q_ref / Q_D)^q_hold_gain_exponent`; out-of-range values are typed errors.
#[test]
fn q_hold_gain_schedule_is_the_identity_at_its_reference() {
    let text = short_leg2_text();
    let with = |extra: &str, q_d: f64| {
        let t = text
            .replace(
                "q_hold_kd_deg_per_psf_s = 0.46",
                &format!("q_hold_kd_deg_per_psf_s = 0.46\n{extra}"),
            )
            .replace("q_target_psf = 1000.0", &format!("q_target_psf = {q_d:?}"));
        LegConfig::parse(&t, "leg2-short.toml").unwrap()
    };
    let plain = hsv_cli::legs::solve_config(with("", 1000.0), &mut ()).unwrap();
    let sched =
        hsv_cli::legs::solve_config(with("q_hold_gain_reference_psf = 1000.0", 1000.0), &mut ())
            .unwrap();
    assert_eq!(plain.iterations, sched.iterations);
    assert_eq!(plain.solution.states, sched.solution.states);
    assert_eq!(plain.propellant_lb.to_bits(), sched.propellant_lb.to_bits());
    // at 1250 psf: the gains scaled by (1000/1250)^2 (default exponent) and ^1
    let g = |extra: &str| {
        hsv_cli::legs::setup(with(extra, 1250.0), &mut ())
            .unwrap()
            .problem
            .q_hold
    };
    let base = g("");
    let s2 = g("q_hold_gain_reference_psf = 1000.0");
    let s1 = g("q_hold_gain_reference_psf = 1000.0\nq_hold_gain_exponent = 1.0");
    for i in 0..2 {
        assert!((s2[i] / base[i] - 0.64).abs() < 1e-15, "{s2:?} {base:?}");
        assert!((s1[i] / base[i] - 0.8).abs() < 1e-15, "{s1:?} {base:?}");
    }
    for (extra, field) in [
        (
            "q_hold_gain_reference_psf = 50.0",
            "controls.q_hold_gain_reference_psf",
        ),
        (
            "q_hold_gain_exponent = 5.0",
            "controls.q_hold_gain_exponent",
        ),
    ] {
        let t = text.replace(
            "q_hold_kd_deg_per_psf_s = 0.46",
            &format!("q_hold_kd_deg_per_psf_s = 0.46\n{extra}"),
        );
        let e = LegConfig::parse(&t, "leg2-short.toml").unwrap_err();
        assert!(matches!(e, ConfigError::Range { .. }), "{e}");
        assert!(e.to_string().contains(field), "{e}");
    }
}

/// A warm start that reaches its iteration limit is solved again from the config's guess with
/// its Q-tracking profile capped at the point's Q_D (leg 1's shipped profile rises to 1000 psf):
/// leg 1 at 500 psf warm-started from 1000 psf stops at its limit (set to 2000 here), the
/// re-solve converges (463 iterations measured) below Q_D + 5 psf; the base point is untouched
/// (the plain solve).
#[test]
fn iteration_limit_is_retried_from_the_profile_capped_at_q_d() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(cases().join("leg1.toml")).unwrap();
    let (head, tail) = text.split_once("\nmax_iterations = ").unwrap();
    let rest = tail.split_once('\n').unwrap().1;
    std::fs::write(
        dir.path().join("leg1.toml"),
        format!("{head}\nmax_iterations = 2000\n{rest}"),
    )
    .unwrap();
    let path = qd_sweep(dir.path(), "leg1.toml", "[500.0, 1000.0]", "");
    let cfg = SweepConfig::load(&path).unwrap();
    assert_eq!(cfg.start, 1);
    let r = sweep::run(&cfg, 2, &no_progress).unwrap();
    let (low, base) = (&r.points[0], &r.points[1]);
    eprintln!("{low:?}");
    assert!(low.converged, "{low:?}");
    assert_eq!(low.warm_from, Some(1));
    assert_eq!(low.legs[0].warm_failed_iterations, Some(2000));
    assert!(low.legs[0].iterations < 2000);
    assert_eq!(low.iterations, 2000 + low.legs[0].iterations);
    assert!(low.q_max_psf < 505.0, "{low:?}");
    // less Q, more propellant to 2000 ft/s
    assert!(low.propellant_lb > base.propellant_lb);
    assert_eq!(base.legs[0].warm_failed_iterations, None);
    assert!(base.converged);
}

/// A leg solved cold (here the only point, the start) that fails is solved again from its
/// Q-tracking profile capped at the point's Q_D: leg 1 at 500 psf from the shipped profile
/// (rising to 1000 psf) ends in a step-control failure (1190 iterations measured), from the
/// profile capped at 500 psf it converges (422) below Q_D + 5 psf.
#[test]
fn failed_cold_leg_is_retried_from_the_capped_profile() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(cases().join("leg1.toml"), dir.path().join("leg1.toml")).unwrap();
    let path = qd_sweep(dir.path(), "leg1.toml", "[500.0]", "");
    let cfg = SweepConfig::load(&path).unwrap();
    let r = sweep::run(&cfg, 1, &no_progress).unwrap();
    let p = &r.points[0];
    eprintln!("{p:?}");
    assert_eq!(p.warm_from, None);
    assert!(p.converged, "{p:?}");
    let first = p.legs[0]
        .warm_failed_iterations
        .expect("a failed first solve");
    assert_eq!(p.iterations, first + p.legs[0].iterations);
    assert!(p.q_max_psf < 505.0, "{p:?}");
}

/// The shipped interpolation sweep (a string-valued parameter, legs 1 + 2 full size, about 1.5 s):
/// every scheme converges; `vehicle_file` (the vehicle file's own per-table choice) is
/// `tensor_hermite` on every winged-cone table, so that point is the start's solution bit for
/// bit (0 iterations); the seed's `draper` Hermite and `linear` tables move the ascent's
/// propellant by less than 0.5 % (measured: -0.08 % and -0.26 %).
#[test]
fn shipped_interpolation_sweep_converges_for_every_scheme() {
    let cfg = SweepConfig::load(&cases().join("interpolation-sweep.toml")).unwrap();
    let r = sweep::run(&cfg, 2, &no_progress).unwrap();
    print!("{}", sweep::to_csv(&cfg, &r.points));
    let p = &r.points;
    assert_eq!(p.len(), 4);
    assert!(p.iter().all(|x| x.converged), "{p:?}");
    assert_eq!(p[1].values[0].1, "tensor_hermite");
    assert_eq!(p[1].iterations, 0);
    assert_eq!(p[1].propellant_lb.to_bits(), p[0].propellant_lb.to_bits());
    for x in &p[2..] {
        let rel = (x.propellant_lb / p[0].propellant_lb - 1.0).abs();
        assert!(x.iterations > 0 && rel < 5e-3, "{x:?}");
    }
}
