//! Helpers shared by the integration tests: random grids and tables.
#![allow(dead_code)]

use hsv_tables::{Axis, Scheme, Slopes, Table, TableOptions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub const SCHEMES: [Scheme; 3] = [Scheme::Draper, Scheme::TensorHermite, Scheme::Linear];
pub const SLOPES: [Slopes; 2] = [Slopes::Draper, Slopes::MonotoneFritschCarlson];

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Strictly increasing random axis with `n` points, spacing in [0.3, 1.7].
pub fn random_axis(r: &mut ChaCha8Rng, name: &str, n: usize) -> Axis {
    let mut x = r.random_range(-3.0..3.0);
    let mut pts = Vec::with_capacity(n);
    for _ in 0..n {
        pts.push(x);
        x += r.random_range(0.3..1.7);
    }
    Axis::new(name, pts).unwrap()
}

/// Uniform axis `lo + i*h`.
pub fn uniform_axis(name: &str, lo: f64, h: f64, n: usize) -> Axis {
    Axis::new(name, (0..n).map(|i| lo + i as f64 * h).collect()).unwrap()
}

pub fn names(nd: usize) -> Vec<String> {
    (0..nd).map(|k| format!("x{k}")).collect()
}

/// Random axes of `nd` dims with 2..=max_n points each.
pub fn random_axes(r: &mut ChaCha8Rng, nd: usize, min_n: usize, max_n: usize) -> Vec<Axis> {
    names(nd)
        .iter()
        .map(|n| {
            let len = r.random_range(min_n..=max_n);
            random_axis(r, n, len)
        })
        .collect()
}

/// All grid nodes of `axes`, row-major.
pub fn nodes(axes: &[Axis]) -> Vec<Vec<f64>> {
    let mut out = vec![vec![]];
    for a in axes {
        let mut next = Vec::new();
        for p in &out {
            for &x in a.points() {
                let mut q = p.clone();
                q.push(x);
                next.push(q);
            }
        }
        out = next;
    }
    out
}

/// Sample `f` on the grid of `axes`.
pub fn sample(axes: &[Axis], f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    nodes(axes).iter().map(|p| f(p)).collect()
}

/// Random values in [-1, 1].
pub fn random_values(r: &mut ChaCha8Rng, axes: &[Axis]) -> Vec<f64> {
    let n: usize = axes.iter().map(Axis::len).product();
    (0..n).map(|_| r.random_range(-1.0..1.0)).collect()
}

pub fn table(axes: &[Axis], values: Vec<f64>, scheme: Scheme, slopes: Slopes) -> Table {
    Table::new(
        "t",
        axes.to_vec(),
        values,
        TableOptions::scheme(scheme).with_slopes(slopes),
    )
    .unwrap()
}

/// Random point inside the table, each coordinate at a cell fraction in
/// [margin, 1 - margin] of a random cell (cells restricted to `cells`).
pub fn random_point(
    r: &mut ChaCha8Rng,
    axes: &[Axis],
    margin: f64,
    skip_boundary_cells: bool,
) -> Vec<f64> {
    axes.iter()
        .map(|a| {
            let p = a.points();
            let (lo, hi) = if skip_boundary_cells {
                (1, p.len() - 2)
            } else {
                (0, p.len() - 1)
            };
            let i = r.random_range(lo..hi);
            let t = r.random_range(margin..1.0 - margin);
            p[i] + t * (p[i + 1] - p[i])
        })
        .collect()
}

pub fn rel_err(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / b.abs().max(scale)
}
