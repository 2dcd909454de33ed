//! Full leg solves (issue 5 speed goal: each leg converged in under 2 s on
//! the 2-core development machine). Run with
//! `cargo bench -p hsv-cli --bench legs`; figures in docs/BENCHMARKS.md.
//!
//! * `leg1_solve`: `data/cases/leg1.toml` from its guess to convergence;
//! * `leg2_solve`: `data/cases/leg2.toml` from its guess (leg 1 solved once,
//!   outside the timing) to convergence;
//! * anchor in the same run: `leg2_solve_step1s`, leg 2 with the step shipped
//!   before the speed work (`max_step_s = 1.0`: five RK4 steps per 5.1 s
//!   control interval instead of two). (Leg 1's earlier setting,
//!   `quasi_newton = 20`, has no stable anchor: on this build its L-BFGS path
//!   runs into the iteration limit instead of stalling; docs/LEGS.md.)
//!
//! All are whole solves (guess flight included for leg 1), so the sample
//! count is small.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use hsv_cli::config::LegConfig;
use hsv_cli::legs;

fn case(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/cases")
        .join(name)
}

/// The shipped config with one `key = value` line replaced (anchor settings).
fn variant(name: &str, key: &str, value: &str) -> LegConfig {
    let path = case(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("{key} =")))
        .unwrap()
        .to_string();
    let mut cfg = LegConfig::parse(
        &text.replace(&line, &format!("{key} = {value}")),
        path.to_str().unwrap(),
    )
    .unwrap();
    cfg.dir = path.parent().unwrap().to_path_buf();
    cfg
}

fn bench_legs(c: &mut Criterion) {
    let mut g = c.benchmark_group("legs");
    g.sample_size(10);
    g.bench_function("leg1_solve", |b| {
        b.iter(|| {
            let cfg = LegConfig::load(&case("leg1.toml")).unwrap();
            let s = legs::solve_config(cfg, &mut ()).unwrap();
            assert!(s.converged);
            s.propellant_lb
        })
    });
    let mut setup = legs::setup(LegConfig::load(&case("leg2.toml")).unwrap(), &mut ()).unwrap();
    g.bench_function("leg2_solve", |b| {
        b.iter(|| {
            let s = legs::solve_setup(&mut setup, &mut ()).unwrap();
            assert!(s.converged);
            s.propellant_lb
        })
    });
    let mut setup1 = legs::setup(variant("leg2.toml", "max_step_s", "1.0"), &mut ()).unwrap();
    g.bench_function("leg2_solve_step1s", |b| {
        b.iter(|| {
            let s = legs::solve_setup(&mut setup1, &mut ()).unwrap();
            assert!(s.converged);
            s.propellant_lb
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    // no plots: criterion's plotters backend needs system fonts, which this machine lacks
    config = Criterion::default().without_plots();
    targets = bench_legs
}
criterion_main!(benches);
