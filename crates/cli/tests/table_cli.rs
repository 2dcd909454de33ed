//! `hsv table info` and `hsv table eval` end to end, through the binary.

use std::path::{Path, PathBuf};
use std::process::Command;

fn hsv() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hsv"))
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn example(name: &str) -> PathBuf {
    repo().join("data/examples").join(name)
}

fn run_ok(args: &[&str]) -> String {
    let o = hsv().args(args).output().unwrap();
    assert!(
        o.status.success(),
        "hsv {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn run_err(args: &[&str]) -> String {
    let o = hsv().args(args).output().unwrap();
    assert!(!o.status.success(), "hsv {args:?} should fail");
    assert!(o.stdout.is_empty(), "nothing on stdout on error");
    let e = String::from_utf8(o.stderr).unwrap();
    assert_eq!(e.trim_end().lines().count(), 1, "one line on stderr: {e}");
    e
}

#[test]
fn eval_prints_header_and_one_row_per_point_in_input_order() {
    let table = example("winged_cone_aero_basic.csv");
    let points = example("winged_cone_aero_points.csv");
    let out = run_ok(&[
        "table",
        "eval",
        table.to_str().unwrap(),
        points.to_str().unwrap(),
    ]);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "mach,alpha_deg,value,d_mach,d_alpha_deg");
    let pts = std::fs::read_to_string(&points).unwrap();
    let inputs: Vec<&str> = pts
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .collect();
    assert_eq!(lines.len(), 1 + inputs.len());
    // the points file is (alpha_deg, mach); output rows are (mach, alpha_deg, ...) in input order
    for (row, inp) in lines[1..].iter().zip(&inputs) {
        let f: Vec<f64> = row.split(',').map(|s| s.parse().unwrap()).collect();
        let p: Vec<f64> = inp.split(',').map(|s| s.trim().parse().unwrap()).collect();
        assert_eq!(f.len(), 5);
        assert_eq!((f[0], f[1]), (p[1], p[0]));
    }
    // a grid node reproduces the file value exactly: (mach 0.3, alpha -1) cl = -0.0212
    let node = lines
        .iter()
        .find(|l| l.starts_with("0.3,-1,"))
        .expect("node row");
    assert_eq!(node.split(',').nth(2).unwrap(), "-0.0212");
}

#[test]
fn eval_matches_the_library_with_every_option() {
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path().join("t.csv");
    std::fs::write(
        &t,
        "# axes: x, y\nx,y,f,g\n0,0,0,1\n0,1,1,1\n1,0,2,1\n1,1,4,1\n2,0,3,1\n2,1,7,1\n",
    )
    .unwrap();
    let p = dir.path().join("p.csv");
    std::fs::write(&p, "y,x\n0.25,0.5\n0.5,1.75\n2,3\n").unwrap();
    let set = hsv_tables::TableSet::load(&t).unwrap();
    for (sa, s) in [
        ("draper", hsv_tables::Scheme::Draper),
        ("tensor", hsv_tables::Scheme::TensorHermite),
        ("linear", hsv_tables::Scheme::Linear),
    ] {
        for (la, l) in [
            ("draper", hsv_tables::Slopes::Draper),
            ("monotone", hsv_tables::Slopes::MonotoneFritschCarlson),
        ] {
            for (ea, e) in [
                ("clamp", hsv_tables::Extrapolate::Clamp),
                ("linear", hsv_tables::Extrapolate::LinearExtrapolate),
            ] {
                let out = run_ok(&[
                    "table",
                    "eval",
                    t.to_str().unwrap(),
                    p.to_str().unwrap(),
                    "--var",
                    "f",
                    "--scheme",
                    sa,
                    "--slopes",
                    la,
                    "--extrapolate",
                    ea,
                ]);
                let table = set
                    .table(
                        "f",
                        hsv_tables::TableOptions::scheme(s)
                            .with_slopes(l)
                            .with_extrapolate_all(e),
                    )
                    .unwrap();
                let rows: Vec<&str> = out.lines().skip(1).collect();
                assert_eq!(rows.len(), 3);
                for (row, x) in rows.iter().zip([[0.5, 0.25], [1.75, 0.5], [3.0, 2.0]]) {
                    let mut g = [0.0; 2];
                    let ev = table.eval_grad(&x, &mut g).unwrap();
                    let f: Vec<f64> = row.split(',').map(|s| s.parse().unwrap()).collect();
                    // shortest round-trip printing: exact equality after parsing
                    assert_eq!(f, vec![x[0], x[1], ev.value, g[0], g[1]], "{sa} {la} {ea}");
                }
            }
        }
    }
    let e = run_err(&[
        "table",
        "eval",
        t.to_str().unwrap(),
        p.to_str().unwrap(),
        "--extrapolate",
        "error",
    ]);
    assert!(e.contains("p.csv:4") && e.contains("outside"), "{e}");
}

#[test]
fn eval_errors_are_one_line_on_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let table = example("winged_cone_aero_basic.csv");
    let ts = table.to_str().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "mach,beta\n1,2\n").unwrap();
    let e = run_err(&["table", "eval", ts, bad.to_str().unwrap()]);
    assert!(e.contains("bad.csv:1") && e.contains("beta"), "{e}");
    std::fs::write(&bad, "mach\n1\n").unwrap();
    let e = run_err(&["table", "eval", ts, bad.to_str().unwrap()]);
    assert!(e.contains("alpha_deg"), "{e}");
    std::fs::write(&bad, "mach,alpha_deg\n1,x\n").unwrap();
    let e = run_err(&["table", "eval", ts, bad.to_str().unwrap()]);
    assert!(e.contains("bad.csv:2") && e.contains("not a number"), "{e}");
    std::fs::write(&bad, "mach,alpha_deg\n1,2,3\n").unwrap();
    run_err(&["table", "eval", ts, bad.to_str().unwrap()]);
    let e = run_err(&["table", "eval", ts, bad.to_str().unwrap(), "--var", "nope"]);
    assert!(e.contains("nope") && e.contains("cl, cd, cm"), "{e}");
    let missing = dir.path().join("missing.csv");
    run_err(&["table", "eval", ts, missing.to_str().unwrap()]);
    let badtable = dir.path().join("t.csv");
    std::fs::write(&badtable, "# axes: a\na,v\n1,2\n2,abc\n").unwrap();
    let e = run_err(&["table", "info", badtable.to_str().unwrap()]);
    assert!(e.contains("t.csv:4:2") && e.contains("not a number"), "{e}");
}

#[test]
fn info_prints_axes_ranges_spacing_values_and_jumps() {
    let table = example("winged_cone_aero_basic.csv");
    let out = run_ok(&["table", "info", table.to_str().unwrap()]);
    assert!(out.contains("grid: 11 x 9 = 99 points"), "{out}");
    assert!(
        out.contains("axis 0 `mach`: 11 points in [0.3, 24.2], non-uniform"),
        "{out}"
    );
    assert!(
        out.contains("axis 1 `alpha_deg`: 9 points in [-1, 12], non-uniform"),
        "{out}"
    );
    assert!(out.contains("variable `cl`: values in ["), "{out}");
    assert!(out.contains("largest second-difference jumps"), "{out}");
    assert!(out.contains("draper scheme: d/dmach jumps"), "{out}");
    let dir = tempfile::tempdir().unwrap();
    let u = dir.path().join("u.toml");
    std::fs::write(
        &u,
        "[[axis]]\nname = \"x\"\nvalues = [0, 1, 2, 3, 4]\n[vars]\nf = [0, 1, 4, 9, 30]\n",
    )
    .unwrap();
    let out = run_ok(&["table", "info", u.to_str().unwrap()]);
    assert!(out.contains("uniform, step 1"), "{out}");
    // secants 1, 3, 5, 21 -> D2 = 2, 2, 16 at x = 1, 2, 3 -> jump 14 in [2, 3]
    assert!(out.contains("along `x` in [2, 3]: 14 (0.875)"), "{out}");
}
