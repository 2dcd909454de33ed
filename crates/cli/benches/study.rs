//! Open-loop study throughput (issue 8): the draw of one sample's dispersions (`draw`: its
//! random fields tabulated), one dispersed leg-2 sample drawn and flown by one forward
//! integration, on the shipped leg 2 (`data/cases/leg2.toml`, solved once with leg 1 before
//! the measurement) at its default integration settings (RK4, 2.6 s steps, 400 intervals).
//! Anchors in the same run: the nominal forward integration on the undispersed leg problem
//! (`fly_nominal`), and batches of 64 samples on 1 and 2 threads (scaling). Closed loop: one
//! dispersed sample with the neighboring-optimal feedback (`closed_loop_sample`, the gains
//! computed once before) and 64-sample closed-loop batches; `closed_loop_gains` is the one-off
//! gain computation (one forward and one backward sweep of the nominal).
//!
//! `cargo bench -p hsv-cli --bench study`

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use hsv_cli::config::LegConfig;
use hsv_cli::study::closed_loop::{ClosedLoopWork, Gains, fly_closed_loop};
use hsv_cli::study::config::StudyConfig;
use hsv_cli::study::config::{Mode, ModeSpec};
use hsv_cli::study::{Nominal, dispersion, replay, run_samples};
use hsv_tpbvp::Sweep;

fn setup() -> (Nominal, StudyConfig) {
    let cases = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/cases");
    let leg = LegConfig::load(&cases.join("leg2.toml")).unwrap();
    let nominal = Nominal::solve(leg).unwrap();
    let cfg = StudyConfig::load(&cases.join("leg2-study.toml")).unwrap();
    (nominal, cfg)
}

fn bench(c: &mut Criterion) {
    let (nominal, cfg) = setup();
    let leg = nominal.template.build();
    let mut sweep = Sweep::new(&leg);
    let mut g = c.benchmark_group("study_leg2");
    g.sample_size(20);
    g.bench_function("nominal_forward", |b| {
        b.iter(|| replay::fly_nominal(&leg, &nominal.controls, nominal.method, &mut sweep).unwrap())
    });
    let mut i = 0u64;
    g.bench_function("draw", |b| {
        b.iter(|| {
            i += 1;
            dispersion::draw(&cfg.study, i % 200)
        })
    });
    let mut i = 0u64;
    g.bench_function("dispersed_sample", |b| {
        b.iter(|| {
            i += 1;
            let s = dispersion::draw(&cfg.study, i % 200);
            replay::fly_sample(&leg, &nominal.controls, nominal.method, s, &mut sweep)
        })
    });
    let gains = Gains::compute(
        &leg,
        &nominal.controls,
        nominal.method,
        &cfg.study.closed_loop,
    )
    .unwrap();
    let mut work = ClosedLoopWork::default();
    let mut i = 0u64;
    g.bench_function("closed_loop_sample", |b| {
        b.iter(|| {
            i += 1;
            let s = dispersion::draw(&cfg.study, i % 200);
            fly_closed_loop(
                &leg,
                &nominal.controls,
                nominal.method,
                &gains,
                &s,
                &mut work,
            )
        })
    });
    g.sample_size(10);
    g.bench_function("closed_loop_gains", |b| {
        b.iter(|| {
            Gains::compute(
                &leg,
                &nominal.controls,
                nominal.method,
                &cfg.study.closed_loop,
            )
            .unwrap()
        })
    });
    let mut open = cfg.study.clone();
    open.mode = ModeSpec::one(Mode::OpenLoop);
    let mut closed = cfg.study.clone();
    closed.mode = ModeSpec::one(Mode::ClosedLoop);
    for threads in [1, 2] {
        g.bench_function(format!("batch64_threads{threads}"), |b| {
            b.iter(|| run_samples(&nominal, &open, 0..64, threads).unwrap())
        });
        g.bench_function(format!("closed_loop_batch64_threads{threads}"), |b| {
            b.iter(|| run_samples(&nominal, &closed, 0..64, threads).unwrap())
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    // no plots: the machine has no fonts for criterion's plotters backend
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
