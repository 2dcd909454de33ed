//! Ctrl-C in `hsv solve --leg N`: SIGINT stops the solve after its current
//! iteration, the best iterate's history is written (atomically) and its
//! summary printed with `interrupted: true`, one line on stderr, exit 130;
//! the same for the previous leg when the SIGINT lands while a leg-2 config
//! solves leg 1 on the way.
//!
//! Unix only (SIGINT via `kill -INT`).
#![cfg(unix)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

fn cases() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/cases")
}

/// The shipped leg-2 config started from a fixed leg-1 end state (an
/// `[initial_state]` instead of solving leg 1 on the way), so the SIGINT
/// lands in leg 2 itself. Leg 2 takes minutes (docs/LEGS.md); the tiny
/// optimality tolerance keeps it running until it is interrupted.
fn leg2_config(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(cases().join("leg2.toml")).unwrap();
    let start = "[start]\nprevious_leg_config = \"leg1.toml\"\n";
    assert!(text.contains(start), "leg2.toml has no [start] section");
    // a leg-1 end state (hsv solve --leg 1 data/cases/leg1.toml --json, final_state)
    let state = "[initial_state]\nradius_ft = 20953083.98\nlongitude_deg = 279.9775\n\
                 latitude_deg = 28.7539\nv_north_ft_s = 1992.35\nv_east_ft_s = -170.21\n\
                 v_down_ft_s = -39.45\nmass_lb = 286862.45\nalpha_deg = -2.105\nphi = 0.2769\n";
    let text: String = text
        .replace(start, state)
        .lines()
        .map(|l| match l.split('=').next().map(str::trim) {
            Some("tol_optimality") => "tol_optimality = 1e-12".to_string(),
            Some("max_iterations") => "max_iterations = 1000000".to_string(),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(text.contains("tol_optimality = 1e-12") && text.contains("max_iterations = 1000000"));
    let path = dir.join("leg2_interrupt.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn sigint(child: &Child) {
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success(), "kill -INT failed");
}

/// Wait for the child, killing it (and failing) after `limit`.
fn wait(child: &mut Child, limit: Duration) -> ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("hsv did not stop within {limit:?} of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_hsv"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn read_all(child: &mut Child) -> (String, String) {
    use std::io::Read;
    let mut out = String::new();
    let mut err = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (out, err)
}

#[test]
fn ctrl_c_keeps_the_best_iterate_of_leg_2() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = leg2_config(dir.path());
    let out = dir.path().join("leg2.mcap");
    let mut child = spawn(&[
        "solve",
        "--leg",
        "2",
        cfg.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    std::thread::sleep(Duration::from_secs(2));
    assert!(
        child.try_wait().unwrap().is_none(),
        "leg 2 ended before SIGINT"
    );
    sigint(&child);
    let status = wait(&mut child, Duration::from_secs(120));
    let (stdout, stderr) = read_all(&mut child);
    assert_eq!(status.code(), Some(130), "stderr: {stderr}");

    // one line on stderr naming what happened and where the history went
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    let msg = format!(
        "best iterate reported, history written to {}",
        out.display()
    );
    assert!(
        stderr.starts_with("hsv: interrupted: solve --leg 2 stopped by Ctrl-C after ")
            && stderr.trim_end().ends_with(&msg),
        "{stderr}"
    );

    // the summary on stdout says interrupted
    assert_eq!(stdout.trim().lines().count(), 1, "{stdout}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["interrupted"], true);
    assert_eq!(v["converged"], false);
    assert_eq!(v["leg"], 2);
    assert_eq!(v["output"].as_str().unwrap(), out.to_str().unwrap());
    let iterations = v["iterations"].as_u64().unwrap();

    // the MCAP file is complete: it reads back, with the interrupted iterate
    let h = hsv_cli::histories::read_mcap(&out).unwrap();
    assert_eq!(h.summary.source, "leg 2");
    assert_eq!(h.summary.iterations as u64, iterations);
    assert_eq!(h.summary.extra["interrupted"], true);
    assert_eq!(h.summary.extra["solve_summary"], v);
    assert!(h.len() > 2);
    assert_eq!(
        h.time_s.last().copied(),
        v["final_time_s"].as_f64(),
        "last sample at the final time"
    );
    // nothing else left in the directory (no temporary file)
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["leg2.mcap", "leg2_interrupt.toml"]);
}

/// Copy the shipped leg config `name` into `dir` so that it does not converge
/// before it is interrupted (tiny optimality tolerance, no iteration limit).
fn write_slow_copy(dir: &Path, name: &str) {
    let text: String = std::fs::read_to_string(cases().join(name))
        .unwrap()
        .lines()
        .map(|l| match l.split('=').next().map(str::trim) {
            Some("tol_optimality") => "tol_optimality = 1e-12".to_string(),
            Some("max_iterations") => "max_iterations = 1000000".to_string(),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(text.contains("tol_optimality = 1e-12") && text.contains("max_iterations = 1000000"));
    std::fs::write(dir.join(name), text).unwrap();
}

/// The shipped leg-2 config next to a slow copy of leg1.toml, so the SIGINT
/// lands in leg 1 solved on the way.
fn leg2_with_slow_leg1(dir: &Path) -> PathBuf {
    write_slow_copy(dir, "leg1.toml");
    let leg2 = std::fs::read_to_string(cases().join("leg2.toml")).unwrap();
    assert!(leg2.contains("previous_leg_config = \"leg1.toml\""));
    let path = dir.join("leg2.toml");
    std::fs::write(&path, leg2).unwrap();
    path
}

/// Ctrl-C while a leg-2 config is still solving leg 1 on the way: leg 2 is
/// not started; leg 1's best iterate is reported (summary with
/// `interrupted: true`, `leg: 1`, `not_started_leg: 2`), its history written
/// to the `-o` path (source `leg 1`), one line on stderr saying so, exit 130.
#[test]
fn ctrl_c_during_the_previous_leg_keeps_its_best_iterate() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = leg2_with_slow_leg1(dir.path());
    let out = dir.path().join("leg2.mcap");
    for json in [true, false] {
        let _ = std::fs::remove_file(&out);
        let mut args = vec![
            "solve",
            "--leg",
            "2",
            cfg.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        if json {
            args.push("--json");
        }
        let mut child = spawn(&args);
        std::thread::sleep(Duration::from_secs(2));
        assert!(
            child.try_wait().unwrap().is_none(),
            "leg 1 ended before SIGINT"
        );
        sigint(&child);
        let status = wait(&mut child, Duration::from_secs(120));
        let (stdout, stderr) = read_all(&mut child);
        assert_eq!(status.code(), Some(130), "stderr: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
        let head = "hsv: interrupted: solve --leg 2 stopped by Ctrl-C while solving leg 1 on the way, after ";
        let tail = format!(
            "; leg 2 not started; leg 1's best iterate reported, its history written to {}",
            out.display()
        );
        assert!(
            stderr.starts_with(head) && stderr.trim_end().ends_with(&tail),
            "{stderr}"
        );
        let iterations: u64 = stderr[head.len()..]
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();

        // the MCAP file holds leg 1's interrupted iterate
        let h = hsv_cli::histories::read_mcap(&out).unwrap();
        assert_eq!(h.summary.source, "leg 1");
        assert_eq!(h.summary.iterations as u64, iterations);
        assert!(!h.summary.converged);
        assert_eq!(h.summary.extra["interrupted"], true);
        assert!(h.summary.extra["gnc_report"]["elevon"].is_object());
        assert!(h.len() > 2);
        if json {
            assert_eq!(stdout.trim().lines().count(), 1, "{stdout}");
            let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
            assert_eq!(v["interrupted"], true);
            assert_eq!(v["converged"], false);
            assert_eq!(v["leg"], 1);
            assert_eq!(v["not_started_leg"], 2);
            assert_eq!(v["iterations"].as_u64(), Some(iterations));
            assert_eq!(v["output"].as_str().unwrap(), out.to_str().unwrap());
            assert_eq!(h.summary.extra["solve_summary"], v);
            assert_eq!(h.time_s.last().copied(), v["final_time_s"].as_f64());
        } else {
            assert!(stdout.contains("leg           1\n"), "{stdout}");
            assert!(stdout.contains("interrupted   true\n"), "{stdout}");
            assert!(!stdout.contains("leg           2"), "{stdout}");
            assert!(
                stdout.contains(&format!("output        {}", out.display())),
                "{stdout}"
            );
        }
        // leg 1's config is echoed (not leg 2's)
        let toml = h.summary.config["toml"].as_str().unwrap();
        assert!(toml.contains("tol_optimality = 1e-12"), "{toml}");
        // no temporary file left
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["leg1.toml", "leg2.mcap", "leg2.toml"]);
    }
}

/// Ctrl-C while a leg-3 config is still solving leg 2 on the way (the
/// shipped leg 1, a copy of leg2.toml that does not converge): leg 3 is not
/// started; leg 2's best iterate is reported (`leg: 2`, `not_started_leg: 3`)
/// and its history written to the `-o` path, exit 130.
#[test]
fn ctrl_c_during_leg_2_of_a_leg_3_config_keeps_its_best_iterate() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(cases().join("leg1.toml"), dir.path().join("leg1.toml")).unwrap();
    write_slow_copy(dir.path(), "leg2.toml");
    // and 26x the RK4 steps per iteration: an unreachable tolerance alone ends at a
    // round-off-dependent step-control failure (after 4.5 s on one build, 15 s on another);
    // at ~0.2 s per iteration leg 2 would have to stop within its first ~40 iterations to
    // end before the SIGINT
    let leg2 = dir.path().join("leg2.toml");
    let text: String = std::fs::read_to_string(&leg2)
        .unwrap()
        .lines()
        .map(|l| match l.split('=').next().map(str::trim) {
            Some("max_step_s") => "max_step_s = 0.1".to_string(),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert!(text.contains("max_step_s = 0.1"));
    std::fs::write(&leg2, text).unwrap();
    let leg3 = std::fs::read_to_string(cases().join("leg3.toml")).unwrap();
    assert!(leg3.contains("previous_leg_config = \"leg2.toml\""));
    let cfg = dir.path().join("leg3.toml");
    std::fs::write(&cfg, leg3).unwrap();
    let out = dir.path().join("leg3.mcap");
    let mut child = spawn(&[
        "solve",
        "--leg",
        "3",
        cfg.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    // leg 1 takes about 1 s alone (a few on a loaded CI machine); then leg 2
    // runs until interrupted
    std::thread::sleep(Duration::from_secs(10));
    assert!(child.try_wait().unwrap().is_none(), "ended before SIGINT");
    sigint(&child);
    let status = wait(&mut child, Duration::from_secs(120));
    let (stdout, stderr) = read_all(&mut child);
    assert_eq!(status.code(), Some(130), "stderr: {stderr}");
    assert!(
        stderr.contains("while solving leg 2 on the way") && stderr.contains("leg 3 not started"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["interrupted"], true);
    assert_eq!(v["leg"], 2);
    assert_eq!(v["not_started_leg"], 3);
    let h = hsv_cli::histories::read_mcap(&out).unwrap();
    assert_eq!(h.summary.source, "leg 2");
    assert_eq!(h.summary.extra["interrupted"], true);
    assert!(h.len() > 2);
}
