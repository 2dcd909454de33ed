//! `hsv solve --leg 3 CONFIG [--json] [-o OUT.mcap]` end to end (issue 5):
//! the JSON keys (switch times and the orbit figures included), the MCAP
//! history, and one-line errors for bad `[leg3]` fields, misplaced
//! sections and an unusable start. Fast: the explicit-state case
//! (`data/cases/leg3-explicit.toml`) with few iterations; the full solve
//! from leg 2 is `tests/leg3.rs` (ignored) and docs/LEGS.md.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn hsv() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hsv"))
}

fn cases() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cases")
}

fn explicit_text() -> String {
    std::fs::read_to_string(cases().join("leg3-explicit.toml")).unwrap()
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hsv-leg3-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The explicit case with short iteration limits, written to `dir`.
fn quick_config(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let text = explicit_text();
    let re = |t: String, key: &str, val: &str| -> String {
        let mut out = String::new();
        let mut hit = false;
        for line in t.lines() {
            if line.starts_with(&format!("{key} =")) {
                out.push_str(&format!("{key} = {val}\n"));
                hit = true;
            } else {
                out.push_str(line);
                out.push('\n');
            }
        }
        assert!(hit, "no `{key}` in leg3-explicit.toml");
        out
    };
    let t = re(text, "max_iterations", "8");
    let t = re(t, "continuation_iterations", "8");
    let path = dir.join("leg3.toml");
    std::fs::write(&path, edit(t)).unwrap();
    path
}

fn stderr_line(out: &Output) -> String {
    let e = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(e.trim().lines().count(), 1, "one error line: {e}");
    e
}

#[test]
fn json_has_the_leg3_keys_and_the_mcap_is_written() {
    let dir = tmp_dir("json");
    let cfg = quick_config(&dir, |t| t);
    let mcap = dir.join("leg3.mcap");
    let out = hsv()
        .args(["solve", "--leg", "3"])
        .arg(&cfg)
        .arg("-o")
        .arg(&mcap)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        text.trim().lines().count(),
        1,
        "one JSON object on one line"
    );
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    for key in [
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
        "inertial_speed_ft_s",
        "circular_speed_ft_s",
        "optimality",
        "output",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}: {v}");
    }
    assert_eq!(v["leg"], 3);
    assert_eq!(v["iterations"].as_u64().unwrap(), 16, "8 + 8 iterations");
    let sw = &v["switch_times_s"];
    let ign = sw["rocket_ignition"].as_f64().unwrap();
    let off = sw["airbreathing_shutdown"].as_f64().unwrap();
    assert!(0.0 <= ign && ign <= off, "{sw}");
    let t = &v["terminal"];
    for k in [
        "radius_minus_target_ft",
        "v_down_ft_s",
        "inertial_speed_minus_circular_ft_s",
    ] {
        assert!(t[k].as_f64().unwrap().is_finite(), "terminal {k}: {t}");
    }
    // the cutoff puts the inertial speed at the circular speed (v3 small)
    assert!(
        t["inertial_speed_minus_circular_ft_s"]
            .as_f64()
            .unwrap()
            .abs()
            < 1.0
    );
    let vc = v["circular_speed_ft_s"].as_f64().unwrap();
    assert!((vc - 25_531.70).abs() < 0.05, "circular speed {vc}");
    assert!(v["final_state"]["altitude_ft"].as_f64().unwrap() > 6.0e5);
    assert!(v["final_state"]["mass_lb"].as_f64().unwrap() < 164_419.0);
    let p = v["propellant_lb"].as_f64().unwrap();
    assert!(p > 30_000.0 && p < 90_000.0, "propellant {p}");
    assert_eq!(v["output"], mcap.display().to_string());
    let h = hsv_cli::histories::read_mcap(&mcap).unwrap();
    assert!(!h.is_empty());
    let s = h.final_state();
    assert!(s.iter().any(|c| c.name == "mass_slug"), "{s:?}");
}

#[test]
fn bad_leg3_fields_are_one_line_errors_without_output() {
    let dir = tmp_dir("bad");
    let mcap = dir.join("never.mcap");
    type Edit = Box<dyn Fn(String) -> String>;
    let cases: Vec<(Edit, Vec<&str>)> = vec![
        (
            Box::new(|t: String| {
                t.replace("orbit_altitude_nmi = 110.0", "orbit_altitude_nmi = 5.0")
            }),
            vec!["leg3.orbit_altitude_nmi", "[50, 2000]", "leg3.toml"],
        ),
        (
            Box::new(|t: String| t.replace("[leg3]\n", "[leg3]\nbogus_knob_s = 1.0\n")),
            vec!["bogus_knob_s"],
        ),
        (
            Box::new(|t: String| t.replace("guess_law = \"tangent\"", "guess_law = \"magic\"")),
            vec!["leg3.guess_law", "tangent, vertical"],
        ),
        (
            Box::new(|t: String| {
                t.replace(
                    "rocket_throttle_map = \"sine_squared\"",
                    "rocket_throttle_map = \"cubic\"",
                )
            }),
            vec!["leg3.rocket_throttle_map", "sine_squared, seed"],
        ),
        (
            Box::new(|t: String| t.replace("cutoff = \"horizontal_speed\"", "cutoff = \"apogee\"")),
            vec!["leg3.cutoff", "horizontal_speed, energy"],
        ),
        (
            Box::new(|t: String| t + "\n[solver]\nmax_iterations = 3\n"),
            vec!["solver", "[leg3]"],
        ),
        (
            Box::new(|t: String| {
                let i = t.find("[leg3]").unwrap();
                t[..i].to_string()
            }),
            vec!["leg3", "needs a [leg3] section"],
        ),
        (
            Box::new(|t: String| {
                t.replace("leg = 3", "leg = 2")
                    + "\n[target]\nv_target_ft_s = 20000.0\n[guess]\nagainst = \"time\"\nbreakpoints = [0.0]\nalpha_deg = [2.0]\nphi = [1.0]\n"
            }),
            vec!["leg3", "not leg 2"],
        ),
    ];
    for (edit, needles) in cases {
        let cfg = quick_config(&dir, edit);
        let out = hsv()
            .args(["solve", "--leg", "3"])
            .arg(&cfg)
            .arg("-o")
            .arg(&mcap)
            .output()
            .unwrap();
        assert!(!out.status.success());
        let e = stderr_line(&out);
        for n in needles {
            assert!(e.contains(n), "`{n}` not in {e}");
        }
        assert!(!mcap.exists(), "partial output left behind");
    }
}

/// `[start] previous_leg_mcap` reads the last trajectory sample; a history
/// that already ends in orbit (a leg-3 history) is refused with one line.
#[test]
fn start_from_an_mcap_that_ends_in_orbit_is_refused() {
    let dir = tmp_dir("mcap");
    let cfg = quick_config(&dir, |t| t);
    let first = dir.join("orbit.mcap");
    let out = hsv()
        .args(["solve", "--leg", "3"])
        .arg(&cfg)
        .arg("-o")
        .arg(&first)
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = explicit_text();
    let i = text.find("[initial_state]").unwrap();
    let j = text.find("[leg3]").unwrap();
    let t = format!(
        "{}[start]\nprevious_leg_mcap = \"orbit.mcap\"\n\n{}",
        &text[..i],
        &text[j..]
    );
    let cfg2 = dir.join("from_mcap.toml");
    std::fs::write(&cfg2, t).unwrap();
    let out = hsv()
        .args(["solve", "--leg", "3"])
        .arg(&cfg2)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let e = stderr_line(&out);
    assert!(
        e.contains("from_mcap.toml") && e.contains("circular speed"),
        "{e}"
    );
}
