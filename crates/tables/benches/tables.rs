//! Criterion benches: {1-D, 2-D, 3-D, 4-D} x {value, value+gradient} x
//! {uniform, non-uniform} x {hsv, interpn}, plus a batch of 1e5 points, plus
//! `multi/*`: 3 variables on one 2-D / 3-D grid, value+gradient, one
//! `MultiTable` call versus 3 `Table` calls per point (every scheme), plus
//! `engine/*`: two 3-D tables with a degenerate last axis on the winged-cone
//! engine grids (CT and Isp), through `TablePair`, two flat `MultiTable`s, and
//! two `Table`s (the 3-D kernel, the anchor).
//! Each benchmark evaluates `POINTS` points per iteration (throughput in
//! elements, so criterion reports time per point). Grid, values and points
//! are the ones `compare_scipy.py` rebuilds (same formulas):
//! axis k has `n` points on [0, 1] (uniform: i/(n-1); non-uniform:
//! (i/(n-1))^1.5), f(x) = sum_k sin(3 (k+1) x_k) + prod_k (1 + x_k) / 2,
//! point j, coordinate k = 0.02 + 0.96 frac(0.5 + j * sqrt(p_k)), p = 2, 3, 5, 7.
//!
//! interpn's value+gradient is `interp_one` + `interp_one_grad` (its
//! gradient call does not return the value).
#![allow(clippy::needless_range_loop)]

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use hsv_tables::{Axis, BatchOut, MultiTable, Scheme, Table, TableOptions, TablePair};
use interpn::{MulticubicRectilinear, MulticubicRegular};
use std::hint::black_box;
use std::time::Duration;

const POINTS: usize = 1000;
const PRIMES: [f64; 4] = [2.0, 3.0, 5.0, 7.0];

fn grid_points(n: usize, uniform: bool) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let u = i as f64 / (n - 1) as f64;
            if uniform { u } else { u.powf(1.5) }
        })
        .collect()
}

fn f(x: &[f64]) -> f64 {
    let s: f64 = x
        .iter()
        .enumerate()
        .map(|(k, &v)| (3.0 * (k + 1) as f64 * v).sin())
        .sum();
    s + x.iter().map(|&v| 1.0 + v).product::<f64>() / 2.0
}

fn points(nd: usize, count: usize) -> Vec<Vec<f64>> {
    (0..nd)
        .map(|k| {
            let a = PRIMES[k].sqrt();
            (0..count)
                .map(|j| {
                    let v = 0.5 + j as f64 * a;
                    0.02 + 0.96 * (v - v.floor())
                })
                .collect()
        })
        .collect()
}

fn values(grids: &[Vec<f64>]) -> Vec<f64> {
    let mut pts: Vec<Vec<f64>> = vec![vec![]];
    for g in grids {
        pts = pts
            .into_iter()
            .flat_map(|p| {
                g.iter().map(move |&x| {
                    let mut q = p.clone();
                    q.push(x);
                    q
                })
            })
            .collect();
    }
    pts.iter().map(|p| f(p)).collect()
}

/// Points per axis for each dimension count.
fn size(nd: usize) -> usize {
    match nd {
        1 => 100,
        2 => 40,
        3 => 20,
        _ => 12,
    }
}

fn bench_dim<const N: usize>(c: &mut Criterion) {
    for uniform in [true, false] {
        let n = size(N);
        let grids: Vec<Vec<f64>> = (0..N).map(|_| grid_points(n, uniform)).collect();
        let vals = values(&grids);
        let axes: Vec<Axis> = grids
            .iter()
            .enumerate()
            .map(|(k, g)| Axis::new(&format!("x{k}"), g.clone()).unwrap())
            .collect();
        let tensor = Table::new(
            "f",
            axes.clone(),
            vals.clone(),
            TableOptions::scheme(Scheme::TensorHermite),
        )
        .unwrap();
        let draper = Table::new(
            "f",
            axes.clone(),
            vals.clone(),
            TableOptions::scheme(Scheme::Draper),
        )
        .unwrap();
        let linear = Table::new(
            "f",
            axes,
            vals.clone(),
            TableOptions::scheme(Scheme::Linear),
        )
        .unwrap();
        let pts = points(N, POINTS);
        let rows: Vec<[f64; N]> = (0..POINTS)
            .map(|j| std::array::from_fn(|k| pts[k][j]))
            .collect();
        let grid_refs: [&[f64]; N] = std::array::from_fn(|k| grids[k].as_slice());
        let dims = [n; N];
        let starts = [0.0; N];
        let steps = [1.0 / (n - 1) as f64; N];
        let reg = MulticubicRegular::<f64, N>::new(dims, starts, steps, &vals, false).unwrap();
        let rect = MulticubicRectilinear::<f64, N>::new(&grid_refs, &vals, false).unwrap();
        let spacing = if uniform { "uniform" } else { "non-uniform" };
        for grad in [false, true] {
            let what = if grad { "value+gradient" } else { "value" };
            let mut group = c.benchmark_group(format!("{N}-D/{what}/{spacing}"));
            group.throughput(Throughput::Elements(POINTS as u64));
            for (name, t) in [
                ("hsv-tensor", &tensor),
                ("hsv-draper", &draper),
                ("hsv-linear", &linear),
            ] {
                group.bench_function(BenchmarkId::from_parameter(name), |b| {
                    let mut g = [0.0; N];
                    b.iter(|| {
                        let mut acc = 0.0;
                        for x in &rows {
                            if grad {
                                acc += t.eval_grad(black_box(x), &mut g).unwrap().value + g[0];
                            } else {
                                acc += t.eval(black_box(x)).unwrap().value;
                            }
                        }
                        acc
                    })
                });
            }
            group.bench_function(BenchmarkId::from_parameter("interpn-cubic"), |b| {
                b.iter(|| {
                    let mut acc = 0.0;
                    for x in &rows {
                        let x = *black_box(x);
                        if uniform {
                            acc += reg.interp_one(x).unwrap();
                            if grad {
                                acc += reg.interp_one_grad(x).unwrap()[0];
                            }
                        } else {
                            acc += rect.interp_one(x).unwrap();
                            if grad {
                                acc += rect.interp_one_grad(x).unwrap()[0];
                            }
                        }
                    }
                    acc
                })
            });
            group.finish();
        }
    }
}

fn bench_batch(c: &mut Criterion) {
    const NB: usize = 100_000;
    let n = size(3);
    let grids: Vec<Vec<f64>> = (0..3).map(|_| grid_points(n, true)).collect();
    let vals = values(&grids);
    let axes: Vec<Axis> = grids
        .iter()
        .enumerate()
        .map(|(k, g)| Axis::new(&format!("x{k}"), g.clone()).unwrap())
        .collect();
    let t = Table::new(
        "f",
        axes,
        vals.clone(),
        TableOptions::scheme(Scheme::TensorHermite),
    )
    .unwrap();
    let pts = points(3, NB);
    let coords: Vec<&[f64]> = pts.iter().map(Vec::as_slice).collect();
    let mut group = c.benchmark_group("batch-1e5/3-D/value+gradient/uniform");
    group.throughput(Throughput::Elements(NB as u64));
    let mut values_out = vec![0.0; NB];
    let mut grad = vec![0.0; 3 * NB];
    group.bench_function("hsv-tensor-eval_batch-rayon", |b| {
        b.iter(|| {
            t.eval_batch(
                black_box(&coords),
                BatchOut {
                    values: &mut values_out,
                    grad: Some(&mut grad),
                    masks: None,
                },
            )
            .unwrap()
        })
    });
    group.bench_function("hsv-tensor-serial-loop", |b| {
        let mut g = [0.0; 3];
        b.iter(|| {
            let mut acc = 0.0;
            for j in 0..NB {
                let x = [pts[0][j], pts[1][j], pts[2][j]];
                acc += t.eval_grad(black_box(&x), &mut g).unwrap().value;
            }
            acc
        })
    });
    let reg =
        MulticubicRegular::<f64, 3>::new([n; 3], [0.0; 3], [1.0 / (n - 1) as f64; 3], &vals, false)
            .unwrap();
    let mut out = vec![0.0; NB];
    let (mut g0, mut g1, mut g2) = (vec![0.0; NB], vec![0.0; NB], vec![0.0; NB]);
    let xs: [&[f64]; 3] = [&pts[0], &pts[1], &pts[2]];
    group.bench_function("interpn-cubic-interp+interp_grad", |b| {
        b.iter(|| {
            reg.interp(black_box(&xs), &mut out).unwrap();
            let mut go: [&mut [f64]; 3] = [&mut g0, &mut g1, &mut g2];
            reg.interp_grad(black_box(&xs), &mut go).unwrap();
        })
    });
    group.finish();
}

/// 3 variables (f, f^2 / 4, f - x_0) on one uniform N-D grid: a
/// `MultiTable::eval_grad` per point versus one `Table::eval_grad` per
/// variable per point.
fn bench_multi<const N: usize>(c: &mut Criterion) {
    let n = size(N);
    let grids: Vec<Vec<f64>> = (0..N).map(|_| grid_points(n, true)).collect();
    let f0 = values(&grids);
    let f1: Vec<f64> = f0.iter().map(|v| v * v / 4.0).collect();
    let f2: Vec<f64> = f0
        .iter()
        .enumerate()
        .map(|(i, v)| v - (i % n) as f64 / n as f64)
        .collect();
    let axes: Vec<Axis> = grids
        .iter()
        .enumerate()
        .map(|(k, g)| Axis::new(&format!("x{k}"), g.clone()).unwrap())
        .collect();
    let pts = points(N, POINTS);
    let rows: Vec<[f64; N]> = (0..POINTS)
        .map(|j| std::array::from_fn(|k| pts[k][j]))
        .collect();
    let mut group = c.benchmark_group(format!("multi/{N}d_3vars_value_grad"));
    group.throughput(Throughput::Elements(POINTS as u64));
    for (sname, scheme) in [
        ("tensor", Scheme::TensorHermite),
        ("draper", Scheme::Draper),
        ("linear", Scheme::Linear),
    ] {
        let opts = TableOptions::scheme(scheme);
        let vars: Vec<(String, Vec<f64>)> = [&f0, &f1, &f2]
            .iter()
            .enumerate()
            .map(|(v, vals)| (format!("v{v}"), (*vals).clone()))
            .collect();
        let singles: Vec<Table> = vars
            .iter()
            .map(|(nm, vals)| Table::new(nm, axes.clone(), vals.clone(), opts).unwrap())
            .collect();
        let multi = MultiTable::new("m", axes.clone(), vars, opts).unwrap();
        group.bench_function(BenchmarkId::new("multi", sname), |b| {
            let mut v = [0.0; 3];
            let mut g = [0.0; 18];
            b.iter(|| {
                let mut acc = 0.0;
                for x in &rows {
                    multi.eval_grad(black_box(x), &mut v, &mut g).unwrap();
                    acc += v[0] + v[1] + v[2] + g[0] + g[N] + g[2 * N];
                }
                acc
            })
        });
        group.bench_function(BenchmarkId::new("separate", sname), |b| {
            let mut g = [[0.0; N]; 3];
            b.iter(|| {
                let mut acc = 0.0;
                for x in &rows {
                    for (t, gv) in singles.iter().zip(g.iter_mut()) {
                        acc += t.eval_grad(black_box(x), gv).unwrap().value + gv[0];
                    }
                }
                acc
            })
        });
    }
    group.finish();
}

/// CT- and Isp-like tables on the winged-cone engine grids (phi, Mach with and without
/// the 0.95 node, q_psf in {0, 5000} with the data constant along it), evaluated at the
/// same points: one `TablePair` call, two flat `MultiTable` calls, two `Table` calls (the
/// 3-D kernel on the same data: the anchor), values and values + gradients.
fn bench_engine(c: &mut Criterion) {
    let phi = vec![
        0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 5.0, 7.5, 10.0,
    ];
    let mach_ct = vec![
        0.0, 0.3, 0.5, 0.7, 0.9, 0.95, 1.0, 1.5, 2.0, 3.0, 3.5, 4.0, 6.0, 8.0, 10.0, 15.0, 20.0,
        25.0,
    ];
    let mut mach_isp = mach_ct.clone();
    mach_isp.remove(5);
    let table = |name: &str, mach: &[f64]| {
        let axes = vec![
            Axis::new("phi", phi.clone()).unwrap(),
            Axis::new("mach", mach.to_vec()).unwrap(),
            Axis::new("q_psf", vec![0.0, 5000.0]).unwrap(),
        ];
        let mut vals = Vec::new();
        for &p in &phi {
            for &m in mach {
                let v = f(&[p / 10.0, m / 25.0]);
                vals.extend([v, v]);
            }
        }
        let opts = TableOptions::scheme(Scheme::TensorHermite);
        let single = Table::new(name, axes.clone(), vals.clone(), opts).unwrap();
        let multi = MultiTable::new(name, axes, vec![(name.to_string(), vals)], opts).unwrap();
        assert!(multi.degenerate_last_axis());
        (single, multi)
    };
    let (ct1, ct) = table("ct", &mach_ct);
    let (isp1, isp) = table("isp", &mach_isp);
    let pair = TablePair::new(&ct, &isp);
    assert!(pair.is_shared());
    let pts = points(3, POINTS);
    let rows: Vec<[f64; 3]> = (0..POINTS)
        .map(|j| [10.0 * pts[0][j], 25.0 * pts[1][j], 5000.0 * pts[2][j]])
        .collect();
    let mut group = c.benchmark_group("engine/ct_isp");
    group.throughput(Throughput::Elements(POINTS as u64));
    group.bench_function("pair-value", |b| {
        let (mut a, mut v) = ([0.0], [0.0]);
        b.iter(|| {
            let mut acc = 0.0;
            for x in &rows {
                let [ra, rb] = pair.eval(black_box(x), &mut a, &mut v);
                debug_assert!(ra.is_ok() && rb.is_ok());
                acc += a[0] + v[0];
            }
            acc
        })
    });
    group.bench_function("flat-separate-value", |b| {
        let (mut a, mut v) = ([0.0], [0.0]);
        b.iter(|| {
            let mut acc = 0.0;
            for x in &rows {
                ct.eval(black_box(x), &mut a).unwrap();
                isp.eval(black_box(x), &mut v).unwrap();
                acc += a[0] + v[0];
            }
            acc
        })
    });
    group.bench_function("3d-separate-value", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for x in &rows {
                acc +=
                    ct1.eval(black_box(x)).unwrap().value + isp1.eval(black_box(x)).unwrap().value;
            }
            acc
        })
    });
    group.bench_function("pair-value_grad", |b| {
        let (mut a, mut v, mut ga, mut gb) = ([0.0], [0.0], [0.0; 3], [0.0; 3]);
        b.iter(|| {
            let mut acc = 0.0;
            for x in &rows {
                let [ra, rb] = pair.eval_grad(black_box(x), (&mut a, &mut ga), (&mut v, &mut gb));
                debug_assert!(ra.is_ok() && rb.is_ok());
                acc += a[0] + v[0] + ga[0] + gb[1];
            }
            acc
        })
    });
    group.bench_function("3d-separate-value_grad", |b| {
        let (mut ga, mut gb) = ([0.0; 3], [0.0; 3]);
        b.iter(|| {
            let mut acc = 0.0;
            for x in &rows {
                acc += ct1.eval_grad(black_box(x), &mut ga).unwrap().value
                    + isp1.eval_grad(black_box(x), &mut gb).unwrap().value
                    + ga[0]
                    + gb[1];
            }
            acc
        })
    });
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(1))
        .sample_size(20)
}

fn benches(c: &mut Criterion) {
    bench_dim::<1>(c);
    bench_dim::<2>(c);
    bench_dim::<3>(c);
    bench_dim::<4>(c);
    bench_batch(c);
    bench_multi::<2>(c);
    bench_multi::<3>(c);
    bench_engine(c);
}

criterion_group! {
    name = tables;
    config = config();
    targets = benches
}
criterion_main!(tables);
