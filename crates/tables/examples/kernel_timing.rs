//! Per-point timing of the 3-D kernels that is robust to other load on the
//! machine: the criterion bench's tables, points and loop body (1000 points
//! per batch, `eval` / `eval_grad` one point at a time, one thread), timed
//! batch by batch with the wall clock; the minimum and the median over many
//! batches are printed in ns per point. On a shared machine a 1000-point
//! batch (~50 us) mostly runs without being descheduled, so the minimum
//! approximates the quiet-machine figure that criterion's mean reports
//! only on a quiet machine. `HSV_TABLES_SIMD=0` times the baseline path.
//!
//! `cargo run --release -p hsv-tables --example kernel_timing [batches]`;
//! `... --example kernel_timing batch [points]`: the batch path on random points.
#![allow(clippy::needless_range_loop)]
use hsv_tables::{Axis, BatchOut, Scheme, Table, TableOptions};
use std::hint::black_box;
use std::time::Instant;

const POINTS: usize = 1000;
const PRIMES: [f64; 4] = [2.0, 3.0, 5.0, 7.0];

fn f(x: &[f64]) -> f64 {
    let s: f64 = x
        .iter()
        .enumerate()
        .map(|(k, &v)| (3.0 * (k + 1) as f64 * v).sin())
        .sum();
    s + x.iter().map(|&v| 1.0 + v).product::<f64>() / 2.0
}

/// `eval_batch` (value + gradient) on `n` uniformly random points of the
/// 20^3 tables (run with `RAYON_NUM_THREADS=1` for one thread), against a
/// loop of `eval_grad` over the same points: best of max(5, 4e6 / n) runs,
/// ns per point.
fn batch(n: usize) {
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let cols: Vec<Vec<f64>> = (0..3).map(|_| (0..n).map(|_| rnd()).collect()).collect();
    let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    let (mut v, mut g) = (vec![0.0; n], vec![0.0; 3 * n]);
    let reps = (4_000_000 / n).max(5);
    println!(
        "eval_batch value+gradient, {n} random points, best of {reps}: batch / loop of eval_grad, ns per point"
    );
    for uniform in [true, false] {
        let gp: Vec<f64> = (0..20)
            .map(|i| {
                let u = i as f64 / 19.0;
                if uniform { u } else { u.powf(1.5) }
            })
            .collect();
        let axes: Vec<Axis> = (0..3)
            .map(|k| Axis::new(&format!("x{k}"), gp.clone()).unwrap())
            .collect();
        let mut vals = Vec::new();
        for &a in &gp {
            for &b in &gp {
                for &c in &gp {
                    vals.push(f(&[a, b, c]));
                }
            }
        }
        for (name, scheme) in [
            ("tensor", Scheme::TensorHermite),
            ("draper", Scheme::Draper),
            ("linear", Scheme::Linear),
        ] {
            let t = Table::new(
                "f",
                axes.clone(),
                vals.clone(),
                TableOptions::scheme(scheme),
            )
            .unwrap();
            let (mut tb, mut tl) = (f64::INFINITY, f64::INFINITY);
            for _ in 0..reps {
                let t0 = Instant::now();
                let out = BatchOut {
                    values: &mut v,
                    grad: Some(&mut g),
                    masks: None,
                };
                t.eval_batch(black_box(&refs), out).unwrap();
                tb = tb.min(t0.elapsed().as_secs_f64());
                let t0 = Instant::now();
                let mut gr = [0.0; 3];
                let mut acc = 0.0;
                for i in 0..n {
                    let x = [cols[0][i], cols[1][i], cols[2][i]];
                    acc += t.eval_grad(black_box(&x), &mut gr).unwrap().value + gr[0];
                }
                black_box(acc);
                tl = tl.min(t0.elapsed().as_secs_f64());
            }
            let spacing = if uniform { "uniform" } else { "non-uniform" };
            println!(
                "  {spacing} {name}: {:.1} / {:.1}",
                tb * 1e9 / n as f64,
                tl * 1e9 / n as f64
            );
        }
    }
}

fn main() {
    if std::env::args().nth(1).as_deref() == Some("batch") {
        let n = std::env::args()
            .nth(2)
            .and_then(|s| s.parse().ok())
            .unwrap_or(1_000_000);
        return batch(n);
    }
    let batches: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3000);
    let n = 20;
    let rows: Vec<[f64; 3]> = (0..POINTS)
        .map(|j| {
            std::array::from_fn(|k| {
                let v = 0.5 + j as f64 * PRIMES[k].sqrt();
                0.02 + 0.96 * (v - v.floor())
            })
        })
        .collect();
    println!("group, scheme, min ns/point, median ns/point ({batches} batches of {POINTS} points)");
    for grad in [false, true] {
        for uniform in [true, false] {
            let g: Vec<f64> = (0..n)
                .map(|i| {
                    let u = i as f64 / (n - 1) as f64;
                    if uniform { u } else { u.powf(1.5) }
                })
                .collect();
            let mut vals = Vec::with_capacity(n * n * n);
            for &a in &g {
                for &b in &g {
                    for &c in &g {
                        vals.push(f(&[a, b, c]));
                    }
                }
            }
            let axes: Vec<Axis> = (0..3)
                .map(|k| Axis::new(&format!("x{k}"), g.clone()).unwrap())
                .collect();
            for (name, scheme) in [
                ("tensor", Scheme::TensorHermite),
                ("draper", Scheme::Draper),
                ("linear", Scheme::Linear),
            ] {
                let t = Table::new(
                    "f",
                    axes.clone(),
                    vals.clone(),
                    TableOptions::scheme(scheme),
                )
                .unwrap();
                let mut times = Vec::with_capacity(batches);
                let mut gr = [0.0; 3];
                let mut acc = 0.0;
                for _ in 0..batches {
                    let t0 = Instant::now();
                    for x in &rows {
                        if grad {
                            acc += t.eval_grad(black_box(x), &mut gr).unwrap().value + gr[0];
                        } else {
                            acc += t.eval(black_box(x)).unwrap().value;
                        }
                    }
                    times.push(t0.elapsed().as_secs_f64() * 1e9 / POINTS as f64);
                }
                black_box(acc);
                times.sort_by(f64::total_cmp);
                let what = if grad { "value+gradient" } else { "value" };
                let spacing = if uniform { "uniform" } else { "non-uniform" };
                println!(
                    "3-D/{what}/{spacing}, {name}, {:.1}, {:.1}",
                    times[0],
                    times[times.len() / 2]
                );
            }
        }
    }
}
