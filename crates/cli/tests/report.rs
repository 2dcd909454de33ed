//! The G&C report (issue 5, seed V.C.2.b-c): on a synthetic history with a
//! known kink at a known Mach, a known low-authority elevon range and a
//! known out-of-range alpha segment the report finds exactly those; on the
//! real leg-1 solve its figures agree with the channels, `hsv report`
//! prints it (text and `--json`) and the MCAP summary carries it; bad input
//! gives one clear line and a non-zero exit.
//! Run with `cargo test -p hsv-cli --release --test report`.

use std::path::{Path, PathBuf};
use std::process::Command;

use hsv_cli::histories::{History, Series, read_mcap, write_mcap};
use hsv_cli::report::{GncReport, ReportOptions, empty_history};
use hsv_dynamics::vehicle::Vehicle;

fn hsv(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hsv"))
        .args(args)
        .output()
        .expect("run hsv")
}

fn cases() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cases")
}

const DT: f64 = 0.5;
const N: usize = 201;
/// Time of the synthetic kink: Mach 0.5 + 0.05 t = 3.5, a propulsion breakpoint.
const T_KINK: f64 = 60.0;
/// Slope change of the synthetic kink, ft/s^3.
const KINK: f64 = -1.5;

fn mach_of(t: f64) -> f64 {
    0.5 + 0.05 * t
}
fn alpha_of(t: f64) -> f64 {
    // smooth (C1) dip to -2 deg between t = 18 and 32 s
    if (18.0..=32.0).contains(&t) {
        3.0 - 5.0 * (std::f64::consts::PI * (t - 18.0) / 14.0).sin().powi(2)
    } else {
        3.0
    }
}
fn elevon_of(t: f64) -> f64 {
    2.0 - 18.0 * (std::f64::consts::PI * t / 100.0).sin()
}

/// 201 samples, 0-100 s, Mach 0.5-5.5 linear in time; the relative
/// acceleration kinks at Mach 3.5 (slope change -1.5 ft/s^3), every other
/// channel is smooth.
fn synthetic() -> History {
    let t: Vec<f64> = (0..N).map(|i| i as f64 * DT).collect();
    let names = [
        "altitude_ft",
        "mach",
        "q_psf",
        "alpha_deg",
        "equivalence_ratio",
        "elevon_deg",
        "flight_path_angle_rate_deg_s",
        "accel_relative_ft_s2",
        "accel_inertial_ft_s2",
        "mass_flow_lbm_s",
    ]
    .map(String::from)
    .to_vec();
    let mut v = Vec::new();
    for &ti in &t {
        v.extend([
            1000.0 * ti,
            mach_of(ti),
            1000.0,
            alpha_of(ti),
            1.0,
            elevon_of(ti),
            0.2 * (0.05 * ti).cos(),
            20.0 + 0.1 * ti + 0.002 * ti * ti + KINK * (ti - T_KINK).max(0.0),
            15.0 + 5.0 * (0.05 * ti).sin(),
            200.0 - 0.5 * ti,
        ]);
    }
    let mut h = empty_history(t);
    h.derived = Series::new("derived", names, v, N).unwrap();
    h.summary.source = "synthetic".into();
    h
}

fn times_where(f: impl Fn(f64) -> bool) -> (f64, f64, usize) {
    let t: Vec<f64> = (0..N).map(|i| i as f64 * DT).filter(|&t| f(t)).collect();
    (t[0], t[t.len() - 1], t.len())
}

#[test]
fn synthetic_history_gives_exactly_the_known_features() {
    let h = synthetic();
    let v = Vehicle::winged_cone();
    let r = GncReport::from_history(&h, &v).unwrap();
    assert!(r.missing_channels.is_empty(), "{:?}", r.missing_channels);

    // (c) exactly one kink, in accel_relative at Mach 3.5, traced to the
    // propulsion tables' Mach 3.5 breakpoint; nothing in the smooth channels
    let total: usize = r.kinks.iter().map(|c| c.kinks.len()).sum();
    assert_eq!(total, 1, "{:#?}", r.kinks);
    let c = r
        .kinks
        .iter()
        .find(|c| c.channel == "accel_relative_ft_s2")
        .unwrap();
    let k = &c.kinks[0];
    assert_eq!(k.time_s, T_KINK);
    assert!((k.mach - 3.5).abs() < 1e-12);
    assert_eq!(k.kind, "kink");
    assert_eq!(k.scale_samples, 1);
    // the slope jump plus the quadratic's own slope change over one step
    assert!(
        (k.slope_change_per_s - (KINK + 0.004 * DT)).abs() < 1e-9,
        "{k:?}"
    );
    let bp = k.nearest_mach_breakpoint.as_ref().unwrap();
    assert_eq!(bp.mach, 3.5);
    assert!(bp.offset.abs() < 1e-12);
    assert!(bp.tables.contains(&"propulsion.ct".to_string()));
    assert!(bp.tables.contains(&"propulsion.isp".to_string()));
    assert_eq!(k.mach_breakpoints.len(), 1, "{:?}", k.mach_breakpoints);
    assert!(k.controls.is_empty());
    assert_eq!(k.cause, "table breakpoint");

    // (d) exactly one out-of-range entry: alpha below the aero tables' -1 deg
    assert_eq!(r.out_of_range.len(), 1, "{:#?}", r.out_of_range);
    let o = &r.out_of_range[0];
    assert_eq!(
        (o.axis.as_str(), o.side.as_str(), o.bound),
        ("alpha_deg", "below", -1.0)
    );
    let tables: Vec<&str> = o.tables.iter().map(|(t, _)| t.as_str()).collect();
    assert_eq!(tables, ["aero.basic", "aero.elevon", "aero.cmq"]);
    assert_eq!(o.segments.len(), 1);
    let s = &o.segments[0];
    let (t0, t1, count) = times_where(|t| alpha_of(t) < -1.0);
    assert_eq!(s.time_s, [t0, t1]);
    assert_eq!(s.samples, count);
    assert!((s.mach[0] - mach_of(t0)).abs() < 1e-12 && (s.mach[1] - mach_of(t1)).abs() < 1e-12);
    assert!((s.altitude_ft[0] - 1000.0 * t0).abs() < 1e-9);
    assert!((s.worst.value + 2.0).abs() < 1e-12 && s.worst.time_s == 25.0);

    // (a) elevon: the low-authority range and both trim reversals
    let e = r.elevon.as_ref().unwrap();
    assert_eq!((e.delta_e_min_deg, e.delta_e_max_deg), (-20.0, 20.0));
    assert!((e.min_deg.value + 16.0).abs() < 1e-12 && e.min_deg.time_s == 50.0);
    assert!((e.min_authority_deg.value - 4.0).abs() < 1e-12);
    assert_eq!(e.low_authority.len(), 1);
    let (t0, t1, count) = times_where(|t| elevon_of(t) + 20.0 < 5.0);
    assert_eq!(e.low_authority[0].time_s, [t0, t1]);
    assert_eq!(e.low_authority[0].samples, count);
    assert!(e.saturated.is_empty());
    assert_eq!(e.reversals.len(), 2);
    // 2 - 18 sin(pi t / 100) = 0 at t = 100 asin(1/9) / pi
    let t_rev = 100.0 * (1.0f64 / 9.0).asin() / std::f64::consts::PI;
    assert!(
        (e.reversals[0].time_s - t_rev).abs() < 0.01,
        "{:?}",
        e.reversals
    );
    assert!((e.reversals[1].time_s - (100.0 - t_rev)).abs() < 0.01);
    assert_eq!(e.history.len(), 12);
    assert_eq!(e.history[0].time_s, 0.0);
    assert_eq!(e.history[11].time_s, 100.0);

    // (b) attitude: alpha extremes and rates (alpha rate peak of the sin^2
    // dip: 5 pi / 14 deg/s; pitch = alpha rate + gamma rate)
    let a = r.attitude.as_ref().unwrap();
    assert_eq!(a.alpha_max_deg.value, 3.0);
    assert!((a.alpha_min_deg.value + 2.0).abs() < 1e-12);
    let peak = 5.0 * std::f64::consts::PI / 14.0;
    assert!(
        (a.alpha_rate_peak_deg_s.value.abs() - peak).abs() < 0.01 * peak,
        "{:?}",
        a.alpha_rate_peak_deg_s
    );
    let q = a.pitch_rate_peak_deg_s.unwrap();
    let gd = 0.2 * (0.05 * q.time_s).cos();
    assert!(q.value.abs() <= peak + 0.2 + 1e-9 && q.value.abs() >= peak - 0.2 - 1e-9);
    assert!((q.value - (alpha_rate_at(&h, q.time_s) + gd)).abs() < 1e-12);

    // text rendering names every finding
    let text = r.to_string();
    for s in [
        "kink at Mach 3.500",
        "Mach breakpoint 3.5",
        "alpha_deg below -1",
        "authority below 5.0 deg",
        "trim reversal",
    ] {
        assert!(text.contains(s), "missing {s:?} in\n{text}");
    }
}

/// The report's alpha rate at sample time `t` (the same three-point rule).
fn alpha_rate_at(h: &History, t: f64) -> f64 {
    let i = h.time_s.iter().position(|&x| x == t).unwrap();
    let a = h.channel("alpha_deg").unwrap();
    let ts = &h.time_s;
    let (h0, h1) = (ts[i] - ts[i - 1], ts[i + 1] - ts[i]);
    (h0 * h0 * (a[i + 1] - a[i]) + h1 * h1 * (a[i] - a[i - 1])) / (h0 * h1 * (h0 + h1))
}

#[test]
fn a_step_is_reported_as_a_step_and_the_threshold_option_moves_the_ranges() {
    let mut h = synthetic();
    // a value jump of 3 ft/s^2 in the inertial acceleration at t = 80 s (Mach 4.5)
    let j = h.derived.index("accel_inertial_ft_s2").unwrap();
    let w = h.derived.width();
    let mut v = h.derived.values().to_vec();
    for i in 0..N {
        if i as f64 * DT > 80.0 {
            v[i * w + j] += 3.0;
        }
    }
    h.derived = Series::new("derived", h.derived.names().to_vec(), v, N).unwrap();
    let opts = ReportOptions {
        authority_threshold_deg: 8.0,
        ..ReportOptions::default()
    };
    let r = GncReport::from_history_with(&h, &Vehicle::winged_cone(), &opts).unwrap();
    let c = r
        .kinks
        .iter()
        .find(|c| c.channel == "accel_inertial_ft_s2")
        .unwrap();
    assert_eq!(c.kinks.len(), 1, "{:#?}", c.kinks);
    assert_eq!(c.kinks[0].kind, "step");
    assert!((c.kinks[0].mach - 4.5).abs() <= 0.05 * DT + 1e-12);
    let e = r.elevon.unwrap();
    let (t0, t1, _) = times_where(|t| elevon_of(t) + 20.0 < 8.0);
    assert_eq!(e.low_authority[0].time_s, [t0, t1]);
    // options are range-checked
    let bad = ReportOptions {
        kink_factor: 1.0,
        ..ReportOptions::default()
    };
    let err = GncReport::from_history_with(&h, &Vehicle::winged_cone(), &bad).unwrap_err();
    assert!(err.to_string().contains("kink_factor"), "{err}");
}

#[test]
fn missing_channels_are_listed_and_mach_is_required() {
    let mut h = synthetic();
    let keep = ["mach", "alpha_deg"];
    let w = h.derived.width();
    let idx: Vec<usize> = keep.iter().map(|n| h.derived.index(n).unwrap()).collect();
    let mut v = Vec::new();
    for i in 0..N {
        for &j in &idx {
            v.push(h.derived.values()[i * w + j]);
        }
    }
    h.derived = Series::new("derived", keep.map(String::from).to_vec(), v, N).unwrap();
    let r = GncReport::from_history(&h, &Vehicle::winged_cone()).unwrap();
    assert!(r.elevon.is_none());
    assert!(r.kinks.is_empty());
    assert!(r.attitude.as_ref().unwrap().pitch_rate_peak_deg_s.is_none());
    for m in [
        "elevon_deg",
        "flight_path_angle_rate_deg_s",
        "mass_flow_lbm_s",
    ] {
        assert!(r.missing_channels.iter().any(|c| c == m), "{m}");
    }
    let bare = empty_history((0..10).map(|i| i as f64).collect());
    let e = GncReport::from_history(&bare, &Vehicle::winged_cone()).unwrap_err();
    assert!(e.to_string().contains("`mach`"), "{e}");
}

/// Leg 1 solved by the binary: `hsv report` runs on its MCAP, its figures
/// agree with the channels, `--json` equals the library's report, and the
/// summary stores the same report.
#[test]
fn leg1_report_agrees_with_its_channels() {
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
    let h = read_mcap(&out).unwrap();
    let v = Vehicle::winged_cone();
    let r = GncReport::from_history(&h, &v).unwrap();
    assert!(r.missing_channels.is_empty(), "{:?}", r.missing_channels);
    assert_eq!(h.summary.extra["gnc_report"], r.to_json());

    let o = hsv(&["report", out.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(json, r.to_json());
    let o = hsv(&["report", out.to_str().unwrap()]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.starts_with("G&C report: leg 1"), "{text}");

    let t = &h.time_s;
    let mach = h.channel("mach").unwrap();
    let de = h.channel("elevon_deg").unwrap();
    let alpha = h.channel("alpha_deg").unwrap();
    let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    // (a) authority = distance to the nearer of the +-20 deg limits
    let e = r.elevon.as_ref().unwrap();
    let auth: Vec<f64> = de.iter().map(|d| (20.0 - d).min(d + 20.0)).collect();
    assert_eq!(e.min_authority_deg.value, min(&auth));
    assert_eq!((e.max_deg.value, e.min_deg.value), (max(&de), min(&de)));
    for rv in &e.reversals {
        let k = t.iter().position(|&x| x >= rv.time_s).unwrap();
        assert!(de[k - 1].signum() != de[k].signum(), "{rv:?}");
    }
    // a threshold above the least authority gives ranges whose samples are all below it
    let opts = ReportOptions {
        authority_threshold_deg: 17.0,
        ..ReportOptions::default()
    };
    let r17 = GncReport::from_history_with(&h, &v, &opts).unwrap();
    let e17 = r17.elevon.as_ref().unwrap();
    assert!(!e17.low_authority.is_empty());
    for s in &e17.low_authority {
        for i in 0..t.len() {
            let inside = t[i] >= s.time_s[0] && t[i] <= s.time_s[1];
            if inside {
                assert!(auth[i] < 17.0);
            }
        }
    }
    let n_low = auth.iter().filter(|&&a| a < 17.0).count();
    assert_eq!(
        e17.low_authority.iter().map(|s| s.samples).sum::<usize>(),
        n_low
    );
    // (b) alpha extremes are the channel's
    let a = r.attitude.as_ref().unwrap();
    assert_eq!(a.alpha_max_deg.value, max(&alpha));
    assert_eq!(a.alpha_min_deg.value, min(&alpha));
    assert!(a.alpha_min_deg.value < -1.0);
    // (c) each kink's Mach is the channel's at its time, its slope change the channel's
    for c in &r.kinks {
        let y = h.channel(&c.channel).unwrap();
        for kink in &c.kinks {
            let i = t.iter().position(|&x| x == kink.time_s).unwrap();
            assert_eq!(kink.mach, mach[i]);
            // leg 1 has no repeated times: kept samples = history samples
            let k = kink.scale_samples;
            let s0 = (y[i] - y[i - k]) / (t[i] - t[i - k]);
            let s1 = (y[i + k] - y[i]) / (t[i + k] - t[i]);
            assert!((kink.slope_change_per_s - (s1 - s0)).abs() < 1e-9 * (1.0 + s1.abs()));
            assert!(kink.score >= ReportOptions::default().kink_factor);
        }
    }
    // (d) the alpha-below-table range holds exactly the samples below -1 deg
    let o = r
        .out_of_range
        .iter()
        .find(|o| o.axis == "alpha_deg" && o.side == "below")
        .expect("leg 1 flies alpha below the aero tables' -1 deg");
    let below = alpha.iter().filter(|&&x| x < -1.0).count();
    assert_eq!(o.segments.iter().map(|s| s.samples).sum::<usize>(), below);
    for s in &o.segments {
        assert!(s.mach[0] >= min(&mach) && s.mach[1] <= max(&mach));
        assert!(s.worst.value < -1.0);
    }
}

#[test]
fn bad_input_gives_one_line_and_a_non_zero_exit() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.mcap");
    let text = dir.path().join("not.mcap");
    std::fs::write(&text, "this is not an MCAP file\n").unwrap();
    // a valid history without the vehicle channels (the brachistochrone)
    let bench = hsv_problems::by_name("brachistochrone").unwrap();
    let sol = hsv_tpbvp::solve(
        bench.as_ref(),
        bench.default_guess(),
        &bench.default_options(),
        &mut (),
    )
    .unwrap();
    let hb = hsv_cli::histories::benchmarks::benchmark_history(bench.as_ref(), &sol).unwrap();
    let brach = dir.path().join("brach.mcap");
    write_mcap(&brach, &hb).unwrap();
    let cases: [(&Path, &[&str], &str); 4] = [
        (&missing, &[], "nope.mcap"),
        (&text, &[], "not.mcap"),
        (&brach, &[], "`mach`"),
        (
            &brach,
            &["--authority-threshold-deg", "120"],
            "authority_threshold_deg",
        ),
    ];
    for (path, extra, needle) in cases {
        let mut args = vec!["report", path.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = hsv(&args);
        assert!(!o.status.success(), "{path:?} {extra:?}");
        assert!(o.stdout.is_empty());
        let err = String::from_utf8(o.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with("hsv: error: "), "{err}");
        assert!(err.contains(needle), "{needle:?} not in {err}");
    }
}
