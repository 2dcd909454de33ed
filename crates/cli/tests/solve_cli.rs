//! `hsv solve --problem NAME [--json]` end to end.

use std::process::Command;

fn hsv() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hsv"))
}

fn solve_json(name: &str) -> serde_json::Value {
    let out = hsv()
        .args(["solve", "--problem", name, "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        text.trim().lines().count(),
        1,
        "one JSON object on one line"
    );
    serde_json::from_str(text.trim()).unwrap()
}

#[test]
fn json_has_the_documented_keys() {
    let v = solve_json("brachistochrone");
    for key in [
        "converged",
        "iterations",
        "wall_s",
        "cost",
        "final_time_s",
        "terminal",
        "switch_times_s",
        "optimality",
        "objective",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["converged"], true);
    let tf = v["objective"]["t_f_s"].as_f64().unwrap();
    assert!((tf - 1.8016031).abs() / 1.8016031 < 1e-5, "t_f {tf}");
    assert!((v["final_time_s"].as_f64().unwrap() - tf).abs() < 1e-12);
    assert!(v["terminal"]["y_minus_5_m"].as_f64().unwrap().abs() < 1e-8);
    assert!(v["switch_times_s"].as_array().unwrap().is_empty());
}

#[test]
fn switch_times_and_objectives_reported() {
    let v = solve_json("double-integrator-switch");
    let sw: Vec<f64> = v["switch_times_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        (sw[0] - 0.3819660).abs() < 1e-6 && (sw[1] - 2.6180340).abs() < 1e-6,
        "{sw:?}"
    );
    let v = solve_json("orbit-raising");
    assert!((v["objective"]["r_f"].as_f64().unwrap() - 1.5252777).abs() < 2e-5);
    let v = solve_json("min-time-climb");
    assert_eq!(v["converged"], true);
    assert!(
        (v["final_time_s"].as_f64().unwrap() - 324.0).abs() / 324.0 < 2e-3,
        "{v}"
    );
    let v = solve_json("zermelo");
    assert!((v["final_time_s"].as_f64().unwrap() - 5.26493205).abs() < 6e-5);
}

#[test]
fn text_summary_and_errors() {
    let out = hsv()
        .args(["solve", "--problem", "zermelo"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("converged     true"), "{text}");
    let out = hsv().args(["solve", "--problem", "nope"]).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("unknown problem") && err.contains("brachistochrone"),
        "{err}"
    );
    let out = hsv()
        .args(["solve", "--leg", "2", "cfg.toml"])
        .output()
        .unwrap();
    assert!(!out.status.success());
}

/// `hsv solve CFG` with a problem config (`problem = NAME`): the shipped
/// shuttle configs name registered problems; the unconstrained one solves
/// to Betts' 34.1412 deg within 0.05 deg; bad problem configs fail with one
/// line naming the file and the field.
#[test]
fn problem_config_files() {
    let cases = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cases");
    for f in ["shuttle-reentry.toml", "shuttle-reentry-heating.toml"] {
        let text = std::fs::read_to_string(cases.join(f)).unwrap();
        let name = text
            .lines()
            .find_map(|l| l.strip_prefix("problem = "))
            .unwrap()
            .trim_matches('"');
        assert!(hsv_problems::by_name(name).is_some(), "{f}: {name}");
    }
    let o = hsv()
        .args([
            "solve",
            cases.join("shuttle-reentry.toml").to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let theta = v["objective"]["theta_f_deg"].as_f64().unwrap();
    assert!((theta - 34.1412).abs() < 0.05, "theta_f {theta}");
    let dir = tempfile::tempdir().unwrap();
    for (body, want) in [
        ("problem = \"nope\"\n", "field `problem`"),
        ("problem = \"zermelo\"\nbogus = 1\n", "bogus"),
        ("problem = \n", ":1"),
    ] {
        let p = dir.path().join("bad.toml");
        std::fs::write(&p, body).unwrap();
        let o = hsv().args(["solve", p.to_str().unwrap()]).output().unwrap();
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("bad.toml") && err.contains(want), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
}
