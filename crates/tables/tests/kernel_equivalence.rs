//! The tensor-product kernels (the generic successive contraction with its
//! last-two-axes fold, and the AVX2 3-D kernel where the CPU has AVX2)
//! against a deliberately naive reference written here: the full sum over
//! the `2^N` corners and the `2^N` stored mixed partials of each corner,
//! every term weighted by the product of independently computed 1-D cubic
//! Hermite weights (or the documented clamp / tangent weights outside).
//! Random tables (uniform and non-uniform axes, 1-5 D) at random points,
//! inside and outside. The results must agree to 1e-14 of the sum of the
//! absolute values of the terms (the scale of the rounding error of any
//! order of summation; a relative bound on the result itself cannot hold
//! where the terms cancel, for any two summation orders).
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use hsv_tables::{Axis, Extrapolate, MultiTable, Scheme, Table, TableOptions};
use rand::Rng;

/// 1-D weights `[c0 value, c1 value, c0 slope, c1 slope]` and their
/// x-derivatives for coordinate `x` on `axis`, with the out-of-range rules
/// of the crate docs (clamp: boundary value, zero derivative; tangent:
/// boundary value plus boundary slope times the distance).
fn weights_1d(axis: &Axis, x: f64, extrap: Extrapolate) -> (usize, [f64; 4], [f64; 4]) {
    let p = axis.points();
    let n = p.len();
    // Cell: the last node belongs to the last cell; a node p[i] to cell i.
    let mut i = 0;
    while i + 2 < n && x >= p[i + 1] {
        i += 1;
    }
    let (x0, x1) = (p[i], p[i + 1]);
    let h = x1 - x0;
    if x < x0 || x > x1 {
        let c = usize::from(x > x1);
        let mut w = [0.0; 4];
        let mut dw = [0.0; 4];
        w[c] = 1.0;
        if extrap == Extrapolate::LinearExtrapolate {
            w[2 + c] = x - if c == 1 { x1 } else { x0 };
            dw[2 + c] = 1.0;
        }
        return (i, w, dw);
    }
    let t = (x - x0) / h;
    let (t2, t3) = (t * t, t * t * t);
    let w = [
        2.0 * t3 - 3.0 * t2 + 1.0,
        3.0 * t2 - 2.0 * t3,
        h * (t3 - 2.0 * t2 + t),
        h * (t3 - t2),
    ];
    let dw = [
        (6.0 * t2 - 6.0 * t) / h,
        (6.0 * t - 6.0 * t2) / h,
        3.0 * t2 - 4.0 * t + 1.0,
        3.0 * t2 - 2.0 * t,
    ];
    (i, w, dw)
}

/// Neumaier's compensated sum (so that the reference's own rounding is
/// far below the tolerance).
#[derive(Default, Clone, Copy)]
struct Sum {
    s: f64,
    c: f64,
    abs: f64,
}

impl Sum {
    fn add(&mut self, x: f64) {
        let t = self.s + x;
        self.c += if self.s.abs() >= x.abs() {
            (self.s - t) + x
        } else {
            (x - t) + self.s
        };
        self.s = t;
        self.abs += x.abs();
    }
    fn get(&self) -> f64 {
        self.s + self.c
    }
}

/// Naive tensor-product Hermite: value, gradient, and the scale
/// `sum |term|` of each, from the public node records.
fn naive(t: &Table, x: &[f64], extrap: Extrapolate) -> (f64, Vec<f64>, f64, Vec<f64>) {
    let nd = t.ndim();
    let dims: Vec<usize> = t.axes().iter().map(Axis::len).collect();
    let ws: Vec<(usize, [f64; 4], [f64; 4])> = (0..nd)
        .map(|k| weights_1d(t.axis(k), x[k], extrap))
        .collect();
    let mut v = Sum::default();
    let mut g = vec![Sum::default(); nd];
    for c in 0..1usize << nd {
        // row-major node index of corner c (bit k = upper node along axis k)
        let mut node = 0;
        for k in 0..nd {
            node = node * dims[k] + ws[k].0 + (c >> k & 1);
        }
        let rec = t.node_record(node).unwrap();
        for m in 0..1usize << nd {
            // record slot of derivative mask m: axis k at bit nd-1-k
            let slot: usize = (0..nd)
                .filter(|k| m >> k & 1 == 1)
                .map(|k| 1 << (nd - 1 - k))
                .sum();
            let f = rec[slot];
            let idx = |k: usize| (c >> k & 1) + 2 * (m >> k & 1);
            let term: f64 = f * (0..nd).map(|k| ws[k].1[idx(k)]).product::<f64>();
            v.add(term);
            for j in 0..nd {
                let tj: f64 = f
                    * (0..nd)
                        .map(|k| {
                            if k == j {
                                ws[k].2[idx(k)]
                            } else {
                                ws[k].1[idx(k)]
                            }
                        })
                        .product::<f64>();
                g[j].add(tj);
            }
        }
    }
    (
        v.get(),
        g.iter().map(Sum::get).collect(),
        v.abs,
        g.iter().map(|s| s.abs).collect(),
    )
}

/// `|a - b| <= 1e-14 * scale`; returns `|a - b| / scale` for reporting.
fn close(a: f64, b: f64, scale: f64, what: &str) -> f64 {
    let d = (a - b).abs();
    let scale = scale.max(f64::MIN_POSITIVE);
    assert!(
        d <= 1e-14 * scale,
        "{what}: {a} vs naive {b}, scale {scale}"
    );
    d / scale
}

#[test]
fn tensor_kernels_match_the_naive_tensor_sum() {
    let mut r = rng(20261213);
    let mut worst = [0.0f64; 6];
    let mut checked = 0usize;
    for nd in 1..=5usize {
        for uniform in [true, false] {
            for extrap in [Extrapolate::Clamp, Extrapolate::LinearExtrapolate] {
                for _table in 0..4 {
                    let n_per = if nd <= 3 { 6 } else { 4 };
                    let axes: Vec<Axis> = (0..nd)
                        .map(|k| {
                            let n = r.random_range(2..=n_per);
                            let name = format!("x{k}");
                            if uniform {
                                let h = r.random_range(0.05..2.0);
                                uniform_axis(&name, r.random_range(-2.0..2.0), h, n)
                            } else {
                                random_axis(&mut r, &name, n)
                            }
                        })
                        .collect();
                    let total: usize = axes.iter().map(Axis::len).product();
                    let vals: Vec<f64> = (0..total).map(|_| r.random_range(-1.0..1.0)).collect();
                    let opts =
                        TableOptions::scheme(Scheme::TensorHermite).with_extrapolate_all(extrap);
                    let t = Table::new("f", axes.clone(), vals.clone(), opts).unwrap();
                    // the same data as one variable of a 2-variable MultiTable
                    let other: Vec<f64> = vals.iter().map(|v| 0.5 - v).collect();
                    let m = MultiTable::new(
                        "m",
                        axes.clone(),
                        vec![("o".into(), other), ("f".into(), vals)],
                        opts,
                    )
                    .unwrap();
                    for _ in 0..60 {
                        let x: Vec<f64> = axes
                            .iter()
                            .map(|a| {
                                if r.random_bool(0.05) {
                                    a.points()[r.random_range(0..a.len())]
                                } else {
                                    let u: f64 = r.random_range(-0.15..1.15);
                                    a.lo() + u * (a.hi() - a.lo())
                                }
                            })
                            .collect();
                        let (v, g, sv, sg) = naive(&t, &x, extrap);
                        let mut gk = [0.0; 6];
                        let e = t.eval_grad(&x, &mut gk).unwrap();
                        worst[nd] = worst[nd].max(close(e.value, v, sv, "value"));
                        for j in 0..nd {
                            worst[nd] = worst[nd].max(close(gk[j], g[j], sg[j], "gradient"));
                        }
                        assert_eq!(t.eval(&x).unwrap().value.to_bits(), e.value.to_bits());
                        let (mut mv, mut mg) = ([0.0; 2], [0.0; 12]);
                        m.eval_grad(&x, &mut mv, &mut mg).unwrap();
                        assert_eq!(mv[1].to_bits(), e.value.to_bits());
                        for j in 0..nd {
                            assert_eq!(mg[nd + j].to_bits(), gk[j].to_bits());
                        }
                        checked += 1;
                    }
                }
            }
        }
    }
    println!(
        "{checked} points; worst difference to the naive sum, in units of sum |terms|, 1-5 D: {:.1?}",
        worst[1..]
            .iter()
            .map(|w| format!("{w:.1e}"))
            .collect::<Vec<_>>()
    );
}
