//! Evaluate a 3-D table many times (for `perf stat`: cycles and
//! instructions per point, immune to other load on the machine).
//! `cargo run --release --example eval_cost -- tensor|draper|linear grad|value [points]`
#![allow(clippy::needless_range_loop)]
use hsv_tables::{Axis, Scheme, Table, TableOptions};
use std::hint::black_box;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scheme = match args.get(1).map(String::as_str) {
        Some("draper") => Scheme::Draper,
        Some("linear") => Scheme::Linear,
        _ => Scheme::TensorHermite,
    };
    let grad = args.get(2).map(String::as_str) != Some("value");
    let nd: usize = std::env::var("NDIM")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let n: usize = args
        .get(3)
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000_000);
    let m: usize = 20;
    let axes: Vec<Axis> = (0..nd)
        .map(|k| {
            Axis::new(
                &format!("x{k}"),
                (0..m).map(|i| i as f64 / (m - 1) as f64).collect(),
            )
            .unwrap()
        })
        .collect();
    let vals: Vec<f64> = (0..m.pow(nd as u32))
        .map(|i| ((i * 7919) % 1000) as f64 * 1e-3)
        .collect();
    let t = Table::new("f", axes, vals, TableOptions::scheme(scheme)).unwrap();
    let mut g = [0.0; 6];
    let mut acc = 0.0;
    let mut x = vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    x.truncate(nd);
    for j in 0..n {
        let v = 0.5 + j as f64 * std::f64::consts::SQRT_2;
        x[j % nd] = 0.02 + 0.96 * (v - v.floor());
        if grad {
            acc += t.eval_grad(black_box(&x), &mut g).unwrap().value + g[0];
        } else {
            acc += t.eval(black_box(&x)).unwrap().value;
        }
    }
    println!("{acc}");
}
