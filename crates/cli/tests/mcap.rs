//! MCAP histories: round trip, container properties (JSON + jsonschema,
//! zstd chunks, log_time = simulation time in ns), atomic writes, reader
//! errors, and the `hsv solve -o` / `hsv plot` commands end to end.

use std::path::Path;
use std::process::Command;

use hsv_cli::histories::mcap_file::{
    TOPIC_CONTROLS, TOPIC_COSTATES, TOPIC_ITERATIONS, TOPIC_SUMMARY, TOPIC_TRAJECTORY,
    from_mcap_bytes, to_mcap_bytes,
};
use hsv_cli::histories::{History, HistoryError, benchmarks, read_mcap, write_mcap};
use hsv_problems::Benchmark;
use hsv_tpbvp::Solution;

fn solve(name: &str) -> (Box<dyn Benchmark>, Solution) {
    let bench = hsv_problems::by_name(name).unwrap();
    let sol = hsv_tpbvp::solve(
        bench.as_ref(),
        bench.default_guess(),
        &bench.default_options(),
        &mut (),
    )
    .unwrap();
    (bench, sol)
}

fn brachistochrone_history() -> (Solution, History) {
    let (bench, sol) = solve("brachistochrone");
    let h = benchmarks::benchmark_history(bench.as_ref(), &sol).unwrap();
    (sol, h)
}

#[test]
fn history_holds_the_solution_by_name() {
    let (sol, h) = brachistochrone_history();
    let n = sol.times.len();
    assert_eq!(h.len(), n);
    assert_eq!(h.time_s, sol.times);
    assert_eq!(h.states.names(), ["x_m", "y_m", "v_m_s"]);
    assert_eq!(h.controls.names(), ["theta_rad"]);
    assert_eq!(
        h.costates.names(),
        [
            "lambda_x_m",
            "lambda_y_m",
            "lambda_v_m_s",
            "Lambda_y_minus_5_m__x_m",
            "Lambda_y_minus_5_m__y_m",
            "Lambda_y_minus_5_m__v_m_s"
        ]
    );
    let k = n / 2;
    assert_eq!(h.states.row(k), &sol.states[3 * k..3 * k + 3]);
    assert_eq!(h.controls.row(k), &sol.control_values[k..k + 1]);
    assert_eq!(&h.costates.row(k)[..3], &sol.costates[3 * k..3 * k + 3]);
    assert_eq!(
        &h.costates.row(k)[3..],
        &sol.constraint_adjoints[3 * k..3 * k + 3]
    );
    assert_eq!(h.iterations, sol.history);
    assert_eq!(h.summary.terminal[0].name, "y_minus_5_m");
    assert_eq!(h.summary.terminal[0].value, sol.constraints[0]);
    assert_eq!(h.summary.final_time_s, sol.final_time);
    // final state: x = 10 m (the cutoff), y = 5 m (the constraint)
    let fs = h.final_state();
    assert!((fs[0].value - 10.0).abs() < 1e-9 && (fs[1].value - 5.0).abs() < 1e-9);
}

#[test]
fn mcap_round_trip_is_exact() {
    let (_, h) = brachistochrone_history();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("b.mcap");
    write_mcap(&p, &h).unwrap();
    let back = read_mcap(&p).unwrap();
    assert_eq!(back, h);
    assert_eq!(back.summary.config["problem"], "brachistochrone");
    assert!(back.summary.extra["objective"]["t_f_s"].as_f64().unwrap() > 1.8);
}

#[test]
fn time_scaled_problem_uses_physical_time_and_derived_channels() {
    let (bench, sol) = solve("min-time-climb");
    let h = benchmarks::benchmark_history(bench.as_ref(), &sol).unwrap();
    // s in [0, 1] scaled by T (state 5) gives the physical time
    let t_f = *h.time_s.last().unwrap();
    assert!((t_f - bench.final_time(&sol)).abs() < 1e-9 * t_f);
    let mach = h.channel("mach").unwrap();
    assert!((mach[0] - 0.4).abs() < 0.01, "initial Mach {}", mach[0]);
    assert!((mach.last().unwrap() - 1.0).abs() < 1e-6);
    let flow = h.channel("mass_flow_kg_s").unwrap();
    assert!(flow.iter().all(|&f| f > 0.0));
    let bytes = to_mcap_bytes(&h).unwrap();
    assert_eq!(from_mcap_bytes(&bytes, "mem").unwrap(), h);
}

#[test]
fn phases_follow_switch_times() {
    let (bench, sol) = solve("double-integrator-switch");
    let h = benchmarks::benchmark_history(bench.as_ref(), &sol).unwrap();
    let s = &h.summary.switch_times_s;
    assert_eq!(s.len(), 2);
    let u = h.channel("u").unwrap();
    for (k, (&t, &uk)) in h.time_s.iter().zip(&u).enumerate() {
        let expected = match h.phase[k] {
            0 => 1.0,
            1 => 0.0,
            _ => -1.0,
        };
        assert_eq!(uk, expected);
        if t < s[0] {
            assert_eq!(h.phase[k], 0, "t = {t}");
        } else if t > s[1] {
            assert_eq!(h.phase[k], 2, "t = {t}");
        } else if t > s[0] && t < s[1] {
            assert_eq!(h.phase[k], 1, "t = {t}");
        }
    }
    assert_eq!(*h.phase.last().unwrap(), 2);
    let bytes = to_mcap_bytes(&h).unwrap();
    assert_eq!(from_mcap_bytes(&bytes, "mem").unwrap(), h);
}

#[test]
fn container_is_json_with_jsonschema_zstd_and_sim_time_stamps() {
    let (_, h) = brachistochrone_history();
    let bytes = to_mcap_bytes(&h).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(!summary.chunk_indexes.is_empty());
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "zstd");
    }
    let mut topics = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "json");
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        let schema: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        // every required field of the schema is in the message
        for f in schema["required"].as_array().unwrap() {
            assert!(
                v.get(f.as_str().unwrap()).is_some(),
                "{} lacks {f}",
                m.channel.topic
            );
        }
        if [TOPIC_TRAJECTORY, TOPIC_CONTROLS, TOPIC_COSTATES].contains(&m.channel.topic.as_str()) {
            let t = v["time_s"].as_f64().unwrap();
            assert_eq!(m.log_time, (t * 1e9).round() as u64);
        }
        *topics.entry(m.channel.topic.clone()).or_insert(0usize) += 1;
    }
    assert_eq!(topics[TOPIC_TRAJECTORY], h.len());
    assert_eq!(topics[TOPIC_CONTROLS], h.len());
    assert_eq!(topics[TOPIC_COSTATES], h.len());
    assert_eq!(topics[TOPIC_ITERATIONS], h.iterations.len());
    assert_eq!(topics[TOPIC_SUMMARY], 1);
}

#[test]
fn non_finite_values_become_null_and_read_back_as_nan() {
    let (_, mut h) = brachistochrone_history();
    h.summary.cost = f64::INFINITY;
    let w = h.states.width();
    let mut v = h.states.values().to_vec();
    v[w + 1] = f64::NAN;
    h.states =
        hsv_cli::histories::Series::new("states", h.states.names().to_vec(), v, h.len()).unwrap();
    let back = from_mcap_bytes(&to_mcap_bytes(&h).unwrap(), "mem").unwrap();
    assert!(back.states.row(1)[1].is_nan());
    assert!(back.summary.cost.is_nan());
    assert_eq!(back.states.row(2), h.states.row(2));
}

#[test]
fn failed_write_keeps_the_old_file_and_leaves_no_temp() {
    let (_, mut h) = brachistochrone_history();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("b.mcap");
    std::fs::write(&p, b"previous").unwrap();
    h.time_s[3] = f64::NAN;
    let e = write_mcap(&p, &h).unwrap_err();
    assert!(matches!(e, HistoryError::Time { index: 3, .. }), "{e}");
    assert_eq!(std::fs::read(&p).unwrap(), b"previous");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    // a directory that does not exist: an error naming the file, nothing written
    let q = dir.path().join("missing").join("b.mcap");
    let (_, h) = brachistochrone_history();
    let e = write_mcap(&q, &h).unwrap_err().to_string();
    assert!(e.contains("missing"), "{e}");
}

#[test]
fn reader_rejects_truncated_and_foreign_files_with_one_line() {
    let (_, h) = brachistochrone_history();
    let bytes = to_mcap_bytes(&h).unwrap();
    let e = from_mcap_bytes(&bytes[..bytes.len() / 2], "half.mcap").unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("half.mcap"), "{msg}");
    assert!(!msg.contains('\n'));
    // a valid MCAP file without the hsv topics
    let mut w = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
    let c = w
        .add_channel(0, "/other", "json", &Default::default())
        .unwrap();
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: c,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        },
        b"{}",
    )
    .unwrap();
    w.finish().unwrap();
    let other = w.into_inner().into_inner();
    let e = from_mcap_bytes(&other, "other.mcap").unwrap_err();
    assert!(
        matches!(&e, HistoryError::MissingTopic { topic, .. } if topic == TOPIC_SUMMARY),
        "{e}"
    );
    let e = read_mcap(Path::new("/nonexistent/x.mcap")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/x.mcap"));
}

#[test]
fn channel_names_are_checked() {
    struct Bad;
    impl hsv_cli::histories::ChannelSource for Bad {
        fn state_names(&self) -> Vec<String> {
            vec!["x_m".into(), "time_s".into(), "v_m_s".into()]
        }
        fn control_names(&self) -> Vec<String> {
            vec!["theta_rad".into()]
        }
    }
    struct Short;
    impl hsv_cli::histories::ChannelSource for Short {
        fn state_names(&self) -> Vec<String> {
            vec!["x_m".into()]
        }
        fn control_names(&self) -> Vec<String> {
            vec!["theta_rad".into()]
        }
    }
    let (bench, sol) = solve("brachistochrone");
    let names = bench.constraint_names();
    let e = History::from_solution(&sol, &Bad, &names, "t").unwrap_err();
    assert!(matches!(e, HistoryError::BadName { .. }), "{e}");
    let e = History::from_solution(&sol, &Short, &names, "t").unwrap_err();
    assert!(
        matches!(
            e,
            HistoryError::Names {
                what: "state",
                got: 1,
                expected: 3
            }
        ),
        "{e}"
    );
}

#[test]
fn cli_solve_writes_mcap_and_plot_draws_it() {
    let dir = tempfile::tempdir().unwrap();
    let mcap_path = dir.path().join("b.mcap");
    let hsv = env!("CARGO_BIN_EXE_hsv");
    let out = Command::new(hsv)
        .args(["solve", "--problem", "brachistochrone", "-o"])
        .arg(&mcap_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let h = read_mcap(&mcap_path).unwrap();
    assert!(h.summary.converged);
    assert_eq!(h.summary.source, "problem brachistochrone");

    let figs = dir.path().join("figs");
    let out = Command::new(hsv)
        .arg("plot")
        .arg(&mcap_path)
        .arg("-o")
        .arg(&figs)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let listed: Vec<String> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    // no mach channel: each of 3 states and 1 control against time, plus convergence
    let mut names: Vec<String> = std::fs::read_dir(&figs)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "convergence.png",
            "theta_rad_vs_time.png",
            "v_m_s_vs_time.png",
            "x_m_vs_time.png",
            "y_m_vs_time.png"
        ]
    );
    assert_eq!(listed.len(), 5);
    for f in &listed {
        let b = std::fs::read(f).unwrap();
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{f}");
        assert!(b.len() > 5_000, "{f} is nearly empty");
    }
}

#[test]
fn cli_plot_draws_against_mach_when_there_is_a_mach_channel() {
    let (bench, sol) = solve("min-time-climb");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("c.mcap");
    benchmarks::write_benchmark_mcap(bench.as_ref(), &sol, &p).unwrap();
    let figs = dir.path().join("figs");
    let out = Command::new(env!("CARGO_BIN_EXE_hsv"))
        .arg("plot")
        .arg(&p)
        .arg("-o")
        .arg(&figs)
        .args(["--width", "400", "--height", "300"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // 5 states + 2 derived + 1 control = 8 channels, each against time;
    // all but mach against Mach; plus convergence
    let n = std::fs::read_dir(&figs).unwrap().count();
    assert_eq!(n, 8 + 7 + 1);
    assert!(figs.join("h_m_vs_mach.png").exists());
    assert!(figs.join("mach_vs_time.png").exists());
    assert!(!figs.join("mach_vs_mach.png").exists());
}

#[test]
fn cli_plot_rejects_bad_input_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("junk.mcap");
    std::fs::write(&p, b"not an mcap file").unwrap();
    let figs = dir.path().join("figs");
    let out = Command::new(env!("CARGO_BIN_EXE_hsv"))
        .arg("plot")
        .arg(&p)
        .arg("-o")
        .arg(&figs)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("junk.mcap"), "{err}");
    assert!(!figs.exists());
    let out = Command::new(env!("CARGO_BIN_EXE_hsv"))
        .arg("plot")
        .arg(&p)
        .args(["-o", "x", "--width", "10"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("200 to 4000"));
}
