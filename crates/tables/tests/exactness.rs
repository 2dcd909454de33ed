//! Exactness: grid nodes reproduced bit for bit; multilinear functions
//! reproduced by every scheme and slope rule; quadratics with cross terms
//! reproduced by Draper and Tensor away from the boundary cells of uniform grids.
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use hsv_tables::{Scheme, Slopes};
use rand::Rng;

#[test]
fn grid_nodes_are_exact() {
    let mut r = rng(1);
    for nd in 1..=4 {
        let axes = random_axes(&mut r, nd, 2, 5);
        let vals = random_values(&mut r, &axes);
        for s in SCHEMES {
            for sl in SLOPES {
                let t = table(&axes, vals.clone(), s, sl);
                let mut g = [0.0; 6];
                for (p, &v) in nodes(&axes).iter().zip(&vals) {
                    assert_eq!(t.eval(p).unwrap().value, v, "{s:?} {sl:?} at {p:?}");
                    let e = t.eval_grad(p, &mut g).unwrap();
                    assert_eq!(e.value, v);
                    assert!(!e.out_of_range.any());
                }
            }
        }
    }
}

/// f = c0 + sum_k c_k x_k + sum over pairs c_kl x_k x_l + c_all prod x_k
fn multilinear(c: &[f64], x: &[f64]) -> (f64, Vec<f64>) {
    let n = x.len();
    let mut f = c[0];
    let mut g = vec![0.0; n];
    let mut idx = 1;
    for k in 0..n {
        f += c[idx] * x[k];
        g[k] += c[idx];
        idx += 1;
    }
    for k in 0..n {
        for l in k + 1..n {
            f += c[idx] * x[k] * x[l];
            g[k] += c[idx] * x[l];
            g[l] += c[idx] * x[k];
            idx += 1;
        }
    }
    let prod: f64 = x.iter().product();
    f += c[idx] * prod;
    for k in 0..n {
        let others: f64 = (0..n).filter(|&j| j != k).map(|j| x[j]).product();
        g[k] += c[idx] * others;
    }
    (f, g)
}

#[test]
fn multilinear_is_exact_for_all_schemes() {
    let mut r = rng(2);
    for nd in 1..=6 {
        let max_n = if nd > 4 { 3 } else { 5 };
        let axes = random_axes(&mut r, nd, 2, max_n);
        let c: Vec<f64> = (0..1 + nd + nd * nd + 1)
            .map(|_| r.random_range(-1.0..1.0))
            .collect();
        let vals = sample(&axes, |x| multilinear(&c, x).0);
        for s in SCHEMES {
            for sl in SLOPES {
                let t = table(&axes, vals.clone(), s, sl);
                let mut g = [0.0; 6];
                for _ in 0..50 {
                    let x = random_point(&mut r, &axes, 0.0, false);
                    let (f, gf) = multilinear(&c, &x);
                    let e = t.eval_grad(&x, &mut g).unwrap();
                    assert!(
                        rel_err(e.value, f, 1.0) < 1e-12,
                        "{nd}-D {s:?} {sl:?}: {} vs {f}",
                        e.value
                    );
                    for k in 0..nd {
                        assert!(
                            rel_err(g[k], gf[k], 1.0) < 1e-11,
                            "{nd}-D {s:?} {sl:?} d{k}: {} vs {}",
                            g[k],
                            gf[k]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn quadratics_exact_away_from_boundary_cells_on_uniform_grids() {
    let mut r = rng(3);
    for nd in 1..=4 {
        let axes: Vec<_> = (0..nd)
            .map(|k| {
                uniform_axis(
                    &format!("x{k}"),
                    r.random_range(-2.0..2.0),
                    r.random_range(0.2..1.5),
                    6,
                )
            })
            .collect();
        // f = a + b.x + sum_{k<=l} q_kl x_k x_l (all squares and cross terms)
        let a = r.random_range(-1.0..1.0);
        let b: Vec<f64> = (0..nd).map(|_| r.random_range(-1.0..1.0)).collect();
        let q: Vec<Vec<f64>> = (0..nd)
            .map(|_| (0..nd).map(|_| r.random_range(-1.0..1.0)).collect())
            .collect();
        let f = |x: &[f64]| -> (f64, Vec<f64>) {
            let mut v = a;
            let mut g = b.clone();
            for k in 0..nd {
                v += b[k] * x[k];
                for l in k..nd {
                    v += q[k][l] * x[k] * x[l];
                    g[k] += q[k][l] * x[l];
                    g[l] += q[k][l] * x[k];
                }
            }
            (v, g)
        };
        let vals = sample(&axes, |x| f(x).0);
        for s in [Scheme::Draper, Scheme::TensorHermite] {
            let t = table(&axes, vals.clone(), s, Slopes::Draper);
            let mut g = [0.0; 6];
            for _ in 0..100 {
                let x = random_point(&mut r, &axes, 0.0, true);
                let (fv, gf) = f(&x);
                let e = t.eval_grad(&x, &mut g).unwrap();
                assert!(
                    rel_err(e.value, fv, 1.0) < 1e-12,
                    "{nd}-D {s:?}: {} vs {fv}",
                    e.value
                );
                for k in 0..nd {
                    assert!(
                        rel_err(g[k], gf[k], 1.0) < 1e-11,
                        "{nd}-D {s:?} d{k}: {} vs {}",
                        g[k],
                        gf[k]
                    );
                }
            }
            // ... and NOT exact in a boundary cell (the end slopes of Eq. V.2 are one-sided).
            if nd == 1 && q[0][0].abs() > 0.1 {
                let p = axes[0].points();
                let x = [0.5 * (p[0] + p[1])];
                assert!((t.eval(&x).unwrap().value - f(&x).0).abs() > 1e-6);
            }
        }
    }
}
