//! Full solves of every benchmark problem from its default guess, and the
//! cost of one forward-backward sweep (forward integration, backward
//! lambda/Lambda integration, gradient assembly) at the default guess.
//!
//! Run: `cargo bench -p hsv-problems --bench solve` (short measurement
//! times: the machine is shared).

#![allow(clippy::needless_range_loop)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use hsv_problems::{Benchmark, by_name};
use hsv_tpbvp::{Sweep, solve};

fn bench_solves(c: &mut Criterion) {
    let mut group = c.benchmark_group("solve");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    for name in hsv_problems::NAMES {
        if name.starts_with("shuttle-reentry-heating") {
            // tens of seconds per solve: measured once by the shuttle_heating example instead
            println!(
                "{name}: skipped (run `cargo run --release -p hsv-problems --example shuttle_heating`)"
            );
            continue;
        }
        let b: Box<dyn Benchmark> = by_name(name).unwrap();
        let opts = b.default_options();
        // one reference solve for the record (iterations, result)
        let sol = solve(b.as_ref(), b.default_guess(), &opts, &mut ());
        match &sol {
            Ok(s) => println!(
                "{name}: converged {} iterations {} fevals {} wall {:.4} s objective {:?}",
                s.converged,
                s.iterations,
                s.fevals,
                s.wall_s,
                b.objective(s)
            ),
            Err(e) => println!("{name}: {e}"),
        }
        group.bench_function(*name, |bch| {
            bch.iter(|| {
                black_box(
                    solve(b.as_ref(), b.default_guess(), &opts, &mut ())
                        .map(|s| s.cost)
                        .ok(),
                )
            })
        });
    }
    group.finish();
}

fn bench_sweeps(c: &mut Criterion) {
    let mut group = c.benchmark_group("sweep");
    group
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    for name in hsv_problems::NAMES {
        if *name == "shuttle-reentry-heating" {
            // its default guess runs a continuation of solves
            continue;
        }
        let b = by_name(name).unwrap();
        let method = b.default_options().method;
        let mut g = b.default_guess();
        let mut sweep = Sweep::new(b.as_ref());
        sweep
            .forward(
                b.as_ref(),
                &mut g.controls,
                &g.switches,
                &g.params,
                &[],
                method,
                1_000_000,
            )
            .unwrap();
        println!("{name}: {} integration steps per sweep", sweep.steps.len());
        group.bench_function(*name, |bch| {
            bch.iter(|| {
                sweep
                    .forward(
                        b.as_ref(),
                        &mut g.controls,
                        &g.switches,
                        &g.params,
                        &[],
                        method,
                        1_000_000,
                    )
                    .unwrap();
                sweep
                    .backward(b.as_ref(), &g.controls, &g.switches, &g.params, &[], method)
                    .unwrap();
                black_box(sweep.g_j.first().copied())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_sweeps, bench_solves);
criterion_main!(benches);
