//! The fused Draper kernel against a deliberately naive, independent
//! implementation of the seed's procedure (section V.A.2, Fig. V-1):
//! slopes by Eqs. V.1-V.2 from raw index arithmetic, a linear scan for the
//! cell, explicit cubic polynomial coefficients for each 1-D spline, and
//! Vec-of-Vec vertex lists reduced one axis at a time.
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use hsv_tables::{Scheme, Slopes};

struct Naive {
    axes: Vec<Vec<f64>>,
    values: Vec<f64>,
}

impl Naive {
    fn flat(&self, idx: &[usize]) -> usize {
        let mut f = 0;
        for (k, &i) in idx.iter().enumerate() {
            f = f * self.axes[k].len() + i;
        }
        f
    }

    /// Eq. V.1 at interior nodes, Eq. V.2 at the ends.
    fn slope(&self, idx: &[usize], k: usize) -> f64 {
        let x = &self.axes[k];
        let n = x.len();
        let at = |i: usize| {
            let mut j = idx.to_vec();
            j[k] = i;
            self.values[self.flat(&j)]
        };
        let i = idx[k];
        if i == 0 {
            (at(1) - at(0)) / (x[1] - x[0])
        } else if i == n - 1 {
            (at(n - 1) - at(n - 2)) / (x[n - 1] - x[n - 2])
        } else {
            (at(i + 1) - at(i - 1)) / (x[i + 1] - x[i - 1])
        }
    }

    fn eval(&self, p: &[f64]) -> f64 {
        let nd = self.axes.len();
        // cell by linear scan
        let mut lo = vec![0usize; nd];
        for k in 0..nd {
            let x = &self.axes[k];
            let mut i = 0;
            while i + 2 < x.len() && p[k] >= x[i + 1] {
                i += 1;
            }
            lo[k] = i;
        }
        // vertices: (value, slopes[0..nd]) for each corner, corner bits in axis order (bit k = axis k)
        let mut verts: Vec<(f64, Vec<f64>)> = Vec::new();
        for c in 0..(1usize << nd) {
            let idx: Vec<usize> = (0..nd).map(|k| lo[k] + ((c >> k) & 1)).collect();
            let f = self.values[self.flat(&idx)];
            let s = (0..nd).map(|k| self.slope(&idx, k)).collect();
            verts.push((f, s));
        }
        for k in 0..nd {
            let a = self.axes[k][lo[k]];
            let b = self.axes[k][lo[k] + 1];
            let h = b - a;
            let s = p[k] - a;
            let mut next = Vec::new();
            // pairs differ in the lowest remaining bit (axis k)
            for pair in verts.chunks(2) {
                let (f0, s0) = &pair[0];
                let (f1, s1) = &pair[1];
                let (m0, m1) = (s0[k], s1[k]);
                let delta = (f1 - f0) / h;
                let c2 = (3.0 * delta - 2.0 * m0 - m1) / h;
                let c3 = (m0 + m1 - 2.0 * delta) / (h * h);
                let f = f0 + m0 * s + c2 * s * s + c3 * s * s * s;
                let sl: Vec<f64> = (0..nd).map(|j| s0[j] + (s / h) * (s1[j] - s0[j])).collect();
                next.push((f, sl));
            }
            verts = next;
        }
        verts[0].0
    }
}

#[test]
fn fused_draper_matches_naive_reference() {
    let mut r = rng(11);
    let mut worst: f64 = 0.0;
    for nd in 1..=4 {
        for _ in 0..5 {
            let axes = random_axes(&mut r, nd, 2, 6);
            let vals = random_values(&mut r, &axes);
            let naive = Naive {
                axes: axes.iter().map(|a| a.points().to_vec()).collect(),
                values: vals.clone(),
            };
            let t = table(&axes, vals, Scheme::Draper, Slopes::Draper);
            let mut g = [0.0; 6];
            for _ in 0..200 {
                let x = random_point(&mut r, &axes, 0.0, false);
                let e = t.eval_grad(&x, &mut g).unwrap();
                let v = naive.eval(&x);
                worst = worst.max((e.value - v).abs());
                assert!(
                    (e.value - v).abs() < 1e-12,
                    "{nd}-D at {x:?}: fused {} naive {v}",
                    e.value
                );
                // gradient vs central differences of the naive reference (inside a cell)
                for k in 0..nd {
                    let h = 1e-6;
                    let p = axes[k].points();
                    let i = axes[k].cell(x[k]);
                    if x[k] - h <= p[i] || x[k] + h >= p[i + 1] {
                        continue;
                    }
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[k] += h;
                    xm[k] -= h;
                    let fd = (naive.eval(&xp) - naive.eval(&xm)) / (2.0 * h);
                    assert!(
                        (g[k] - fd).abs() < 1e-7 * fd.abs().max(1.0),
                        "{nd}-D d{k}: {} vs {fd}",
                        g[k]
                    );
                }
            }
        }
    }
    println!("largest |fused - naive| = {worst:e}");
}
