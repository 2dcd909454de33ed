//! The full trajectory's MCAP channels and G&C report (issue 5): a short
//! 9-state history (the first 1000 ft/s of leg 2, a few iterations) carries
//! lift, drag, thrust, Isp and the inertial acceleration from the model's
//! force breakdown; its MCAP summary embeds the G&C report; `hsv report` on
//! the file prints it (text and `--json`) with the flown elevon and the
//! command against the limits, the peak alpha and pitch rates and the pitch
//! acceleration, each equal to what the history's channels give.
//! Run with `cargo test -p hsv-cli --release --test full_report`.

use std::path::{Path, PathBuf};
use std::process::Command;

use hsv_cli::config::LegConfig;
use hsv_cli::histories::{History, read_mcap, write_mcap};
use hsv_cli::legs::full::{self, FullConfig, FullSetup, JoinedLegs};
use hsv_cli::report::GncReport;
use hsv_dynamics::units::DEG_PER_RAD;
use hsv_dynamics::vehicle::Vehicle;

fn cases() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cases")
}

/// As tests/full.rs `short_setup`: leg 2 to 3000 ft/s (leg 1 on the way),
/// joined, and the full problem to the same cutoff.
fn short_setup(extra: &str) -> FullSetup {
    let text = std::fs::read_to_string(cases().join("leg2.toml"))
        .unwrap()
        .replace("v_target_ft_s = 20000.0", "v_target_ft_s = 3000.0")
        .replace("intervals = 400", "intervals = 40");
    let mut cfg = LegConfig::parse(&text, "leg2-short.toml").unwrap();
    cfg.dir = cases();
    let (lst, l2) = hsv_cli::legs::solve_config_with_setup(cfg, &mut ()).unwrap();
    let j = JoinedLegs::new(&[&l2], &lst.problem);
    let fc = FullConfig::parse(
        &format!(
            "[full]\nlegs_config = \"leg2.toml\"\nv_target_ft_s = 3000.0\nintervals = 40\n{extra}"
        ),
        "full-short.toml",
    )
    .unwrap();
    full::setup_from_legs(fc, j, &lst.problem, 0.0).unwrap()
}

fn col(h: &History, name: &str) -> Vec<f64> {
    h.channel(name)
        .unwrap_or_else(|| panic!("no channel {name}"))
}

fn max_of(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}
fn min_of(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}
fn peak_abs(v: &[f64]) -> f64 {
    v.iter()
        .copied()
        .fold(0.0, |a: f64, x| if x.abs() > a.abs() { x } else { a })
}

#[test]
fn full_history_has_the_forces_and_its_report_matches_the_channels() {
    let st = short_setup("max_iterations = 3\n");
    let sum = full::solve_setup(&st, &mut ()).unwrap();
    let h0 = full::history(&st, &sum, "# short\n").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("full.mcap");
    write_mcap(&path, &h0).unwrap();
    let h = read_mcap(&path).unwrap();
    assert_eq!(h, h0);
    let n = h.len();
    assert!(n > 20, "{n} samples");

    // the derived channels: the legs' names, from the force breakdown
    for name in [
        "lift_lbf",
        "drag_lbf",
        "thrust_lbf",
        "isp_s",
        "accel_inertial_ft_s2",
        "rocket_throttle",
    ] {
        assert!(full::DERIVED.contains(&name), "{name}");
    }
    let (lift, drag, thrust, isp) = (
        col(&h, "lift_lbf"),
        col(&h, "drag_lbf"),
        col(&h, "thrust_lbf"),
        col(&h, "isp_s"),
    );
    let mdot = col(&h, "mass_flow_lbm_s");
    let (mass, accel) = (col(&h, "mass_lb"), col(&h, "accel_relative_ft_s2"));
    let mut net = Vec::new();
    for i in 0..n {
        if i % 10 == 0 {
            eprintln!(
                "t {:7.2} s: L {:10.1} D {:9.1} T {:9.1} lbf Isp {:7.1} s mdot {:7.3} lbm/s alpha {:6.3} deg W {:9.1} lb",
                h.time_s[i],
                lift[i],
                drag[i],
                thrust[i],
                isp[i],
                mdot[i],
                col(&h, "alpha_deg")[i],
                mass[i]
            );
        }
        assert!(
            lift[i].is_finite() && drag[i] > 0.0 && thrust[i] > 0.0,
            "sample {i}"
        );
        assert!(isp[i] > 500.0 && isp[i] < 10_000.0, "isp {}", isp[i]);
        // air-breathing only: mass flow [lbm/s] = T / Isp
        let want = thrust[i] / isp[i];
        assert!(
            (mdot[i] - want).abs() < 1e-12 * want,
            "sample {i}: {} vs {want}",
            mdot[i]
        );
        net.push(thrust[i] - drag[i]);
        assert!(accel[i].is_finite());
    }
    assert!(max_of(&net) > 0.0, "thrust above drag somewhere");

    // the embedded report = the report of the read-back history
    let vehicle = Vehicle::winged_cone();
    let r = GncReport::from_history(&h, &vehicle).unwrap();
    assert_eq!(h.summary.extra["gnc_report"], r.to_json());
    assert_eq!(r.source, "full");
    assert!(
        r.missing_channels.is_empty(),
        "missing {:?}",
        r.missing_channels
    );
    assert_eq!(r.samples, n);

    // elevon: the flown deflection (state) and the command, against the limits
    let (lo, hi) = (
        vehicle.limits.delta_e_min_rad * DEG_PER_RAD,
        vehicle.limits.delta_e_max_rad * DEG_PER_RAD,
    );
    let de = col(&h, "elevon_deg");
    let de_state: Vec<f64> = col(&h, "elevon_rad")
        .iter()
        .map(|x| x * DEG_PER_RAD)
        .collect();
    assert_eq!(de, de_state, "elevon_deg is the elevon state");
    let e = r.elevon.as_ref().unwrap();
    assert_eq!(e.kind, "flown");
    assert_eq!((e.delta_e_min_deg, e.delta_e_max_deg), (lo, hi));
    assert_eq!(e.max_deg.value, max_of(&de));
    assert_eq!(e.min_deg.value, min_of(&de));
    let auth: Vec<f64> = de.iter().map(|&d| (hi - d).min(d - lo)).collect();
    assert_eq!(e.min_authority_deg.value, min_of(&auth));
    let cmd = col(&h, "elevon_command_deg");
    let c = e.command.as_ref().expect("command section");
    assert_eq!(c.max_deg.value, max_of(&cmd));
    assert_eq!(c.min_deg.value, min_of(&cmd));
    let cauth: Vec<f64> = cmd.iter().map(|&d| (hi - d).min(d - lo)).collect();
    assert_eq!(c.min_authority_deg.value, min_of(&cauth));
    let lag: Vec<f64> = cmd.iter().zip(&de).map(|(a, b)| a - b).collect();
    assert_eq!(c.lag_error_peak_deg.value, peak_abs(&lag));
    let beyond = cmd.iter().any(|&d| d < lo || d > hi);
    assert_eq!(!c.saturated.is_empty(), beyond);
    assert!(e.rate_peak_deg_s.is_some());

    // attitude: alpha, pitch rate and pitch acceleration from their channels
    let a = r.attitude.as_ref().unwrap();
    let alpha = col(&h, "alpha_deg");
    assert_eq!(a.alpha_max_deg.value, max_of(&alpha));
    assert_eq!(a.alpha_min_deg.value, min_of(&alpha));
    assert_eq!(a.pitch_rate_source, "pitch_rate_deg_s");
    let q = a.pitch_rate_peak_deg_s.unwrap();
    assert_eq!(q.value, peak_abs(&col(&h, "pitch_rate_deg_s")));
    assert_eq!(a.pitch_acceleration_source, "pitch_acceleration_deg_s2");
    let qd = a.pitch_acceleration_peak_deg_s2.unwrap();
    assert_eq!(qd.value, peak_abs(&col(&h, "pitch_acceleration_deg_s2")));
    // where: the time and Mach of the peak sample
    let k = h.time_s.iter().position(|&t| t == qd.time_s).unwrap();
    assert_eq!(qd.mach, col(&h, "mach")[k]);
    // the kink channels are all there
    let kc: Vec<&str> = r.kinks.iter().map(|k| k.channel.as_str()).collect();
    assert_eq!(kc, hsv_cli::report::KINK_CHANNELS);

    // `hsv report full.mcap`: text and JSON
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_hsv"))
            .args(args)
            .output()
            .unwrap()
    };
    let p = path.to_str().unwrap();
    let out = run(&["report", p]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    eprintln!("{text}");
    for s in [
        "G&C report: full (",
        "elevon flown (9-state elevon state) (limits -20.0 to 20.0 deg",
        "  command (elevon_command_deg): max ",
        "  peak command - flown ",
        "  peak elevon rate ",
        "angle of attack and rates",
        "  peak pitch rate ",
        "(pitch_rate_deg_s)",
        "  peak pitch acceleration ",
        "(pitch_acceleration_deg_s2)",
        "kinks and steps",
        "  accel_inertial_ft_s2:",
        "  mass_flow_lbm_s:",
        "outside table ranges",
    ] {
        assert!(text.contains(s), "missing {s:?}");
    }
    assert!(!text.contains("missing channels"), "{text}");
    assert!(text.contains(&format!("peak pitch acceleration {:.3} deg/s^2", qd.value)));
    let out = run(&["report", p, "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v, h.summary.extra["gnc_report"]);
}

/// `hsv solve --full CFG -o full.mcap` end to end on a short case (legs 1
/// and 2 to 3000 ft/s, joined, 3 iterations of the 9-state solve; about 2 s):
/// the file's summary carries the G&C report, and `hsv report --json` on
/// the file gives the same object.
#[test]
fn solve_full_embeds_the_report_and_hsv_report_reads_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::copy(cases().join("leg1.toml"), d.join("leg1.toml")).unwrap();
    let leg2 = std::fs::read_to_string(cases().join("leg2.toml")).unwrap();
    assert!(leg2.contains("v_target_ft_s = 20000.0") && leg2.contains("intervals = 400"));
    let leg2 = leg2
        .replace("v_target_ft_s = 20000.0", "v_target_ft_s = 3000.0")
        .replace("intervals = 400", "intervals = 40");
    std::fs::write(d.join("leg2.toml"), leg2).unwrap();
    let cfg = d.join("full.toml");
    std::fs::write(
        &cfg,
        "[full]\nlegs_config = \"leg2.toml\"\nv_target_ft_s = 3000.0\nintervals = 40\nmax_iterations = 3\n",
    )
    .unwrap();
    let mcap = d.join("full.mcap");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_hsv"))
            .args(args)
            .output()
            .unwrap()
    };
    let (c, m) = (cfg.to_str().unwrap(), mcap.to_str().unwrap());
    let out = run(&["solve", "--full", c, "-o", m, "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["output"].as_str(), Some(m));
    let h = read_mcap(&mcap).unwrap();
    assert_eq!(h.summary.source, "full");
    let embedded = &h.summary.extra["gnc_report"];
    assert_eq!(embedded["source"], "full");
    assert_eq!(embedded["elevon"]["kind"], "flown");
    assert!(embedded["elevon"]["command"].is_object());
    assert_eq!(
        embedded["attitude"]["pitch_acceleration_source"],
        "pitch_acceleration_deg_s2"
    );
    assert_eq!(embedded["missing_channels"], serde_json::json!([]));
    // from takeoff: the whole Mach range of legs 1 and 2 to 3000 ft/s
    let mach = col(&h, "mach");
    assert_eq!(embedded["mach"][0].as_f64(), Some(min_of(&mach)));
    assert!(min_of(&mach) < 0.5 && max_of(&mach) > 3.0);
    let out = run(&["report", m, "--json"]);
    assert!(out.status.success());
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(&r, embedded);
}
