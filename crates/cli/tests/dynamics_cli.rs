//! `hsv atmosphere` and `hsv model` end to end.

use std::process::Command;

fn hsv() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hsv"))
}

fn vehicle() -> String {
    format!(
        "{}/../../data/winged-cone/vehicle.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn atmosphere_prints_csv_with_units_in_the_header() {
    let o = hsv()
        .args([
            "atmosphere",
            "--model",
            "us76",
            "--units",
            "si",
            "0",
            "11000",
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    let s = String::from_utf8(o.stdout).unwrap();
    let mut lines = s.lines();
    let h = lines.next().unwrap();
    assert!(
        h.starts_with(
            "altitude_m,temperature_K,pressure_Pa,density_kg_m3,speed_of_sound_m_s,drho_dh_kg_m4"
        ),
        "{h}"
    );
    let row: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .take(8)
        .map(|x| x.parse().unwrap())
        .collect();
    assert_eq!(row[2], 101325.0);
    assert!((row[3] - 1.225).abs() < 1e-3);
    let us = hsv().args(["atmosphere", "0"]).output().unwrap();
    let s = String::from_utf8(us.stdout).unwrap();
    assert!(s.starts_with("altitude_ft,temperature_R,pressure_psf"));
    let bad = hsv()
        .args(["atmosphere", "--model", "nope", "0"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
}

#[test]
fn model_check_and_eval_run_on_the_winged_cone() {
    let o = hsv()
        .args(["model", "check", &vehicle(), "--samples", "20", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(j["model7"]["jac_vs_dual"]["error"].as_f64().unwrap() < 1e-10);
    assert!(j["model9"]["jac_vs_dual"]["error"].as_f64().unwrap() < 1e-10);
    let e = hsv()
        .args([
            "model",
            "eval",
            &vehicle(),
            "--state",
            "20959723,4.88,0.5,3000,300,-50,9000",
            "--control",
            "1,0,0.05",
        ])
        .output()
        .unwrap();
    assert!(e.status.success());
    let s = String::from_utf8(e.stdout).unwrap();
    assert!(s.contains("q_psf,") && s.contains("delta_e_rad,") && s.contains("m_dot_slug_s,"));
    let bad = hsv()
        .args([
            "model",
            "eval",
            &vehicle(),
            "--state",
            "1,2",
            "--control",
            "1,0,0",
        ])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8(bad.stderr).unwrap();
    assert!(err.contains("--state") && err.lines().count() == 1, "{err}");
}
