//! `MultiTable::eval_last` (the section along the last axis, reused while the
//! other coordinates stay fixed): the same bits as `eval_grad`'s values and
//! last-axis derivatives, and the same masks and errors, for every scheme,
//! extrapolation policy and dimension count, along sequences of points that
//! reuse, move and rebuild the section (same cell, new cell, new fixed
//! coordinates, nodes, points beyond either end).
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use hsv_tables::{Axis, Extrapolate, LastAxisSection, MultiTable, Scheme, TableOptions};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

fn coord(r: &mut ChaCha8Rng, a: &Axis) -> f64 {
    let p = a.points();
    let w = a.hi() - a.lo();
    match r.random_range(0..7) {
        0 => a.lo() - r.random_range(0.0..0.5) * w,
        1 => a.hi() + r.random_range(0.0..0.5) * w,
        2 => p[r.random_range(0..p.len())],
        _ => r.random_range(a.lo()..a.hi()),
    }
}

fn check<const NV: usize>(seed: u64, nd: usize, opts: TableOptions, npts: usize) {
    let mut r = rng(seed);
    let axes = random_axes(&mut r, nd, 2, 6);
    let nvars = NV + r.random_range(0..2);
    let vars: Vec<(String, Vec<f64>)> = (0..nvars)
        .map(|v| (format!("v{v}"), random_values(&mut r, &axes)))
        .collect();
    let m = MultiTable::new("m", axes.clone(), vars, opts).unwrap();
    let mut sec = LastAxisSection::<NV>::default();
    let (mut val, mut d) = ([0.0; NV], [0.0; NV]);
    let mut full = vec![0.0; nvars];
    let mut g = vec![0.0; nvars * nd];
    let mut x: Vec<f64> = axes.iter().map(|a| coord(&mut r, a)).collect();
    for _ in 0..npts {
        // mostly move along the last axis only (the trim's use), sometimes
        // change the fixed coordinates
        if r.random_bool(0.2) {
            for k in 0..nd - 1 {
                x[k] = coord(&mut r, &axes[k]);
            }
        }
        x[nd - 1] = if r.random_bool(0.5) {
            coord(&mut r, &axes[nd - 1])
        } else {
            x[nd - 1] + r.random_range(-0.05..0.05)
        };
        let mask = m.eval_last(&x, &mut sec, &mut val, &mut d).unwrap();
        let mask_full = m.eval_grad(&x, &mut full, &mut g).unwrap();
        assert_eq!(mask, mask_full, "{x:?}");
        for v in 0..NV {
            assert_eq!(val[v].to_bits(), full[v].to_bits(), "value {v} at {x:?}");
            assert_eq!(
                d[v].to_bits(),
                g[v * nd + nd - 1].to_bits(),
                "d/dx_last {v} at {x:?}"
            );
        }
    }
}

#[test]
fn eval_last_matches_eval_grad_bits() {
    let mut seed = 0;
    for nd in 1..=4 {
        for scheme in SCHEMES {
            for ex in [Extrapolate::Clamp, Extrapolate::LinearExtrapolate] {
                for slopes in SLOPES {
                    let opts = TableOptions::scheme(scheme)
                        .with_slopes(slopes)
                        .with_extrapolate_all(ex);
                    seed += 1;
                    check::<1>(seed, nd, opts, 300);
                    check::<3>(seed + 1000, nd, opts, 300);
                }
            }
        }
    }
}

/// Uniform axes (the O(1) cell search) with the 3-D tensor table of the
/// vehicle's elevon increments' shape: many points in few cells.
#[test]
fn eval_last_uniform_3d_tensor() {
    let axes = vec![
        uniform_axis("mach", 0.3, 2.0, 9),
        uniform_axis("alpha_deg", -1.0, 1.0, 14),
        uniform_axis("delta_e_deg", -20.0, 5.0, 9),
    ];
    let f = |p: &[f64]| (0.3 * p[0]).sin() + 0.01 * p[1] * p[2] + 1e-4 * p[2] * p[2] * p[2];
    let vars = vec![
        ("a".to_string(), sample(&axes, f)),
        ("b".to_string(), sample(&axes, |p| f(p) * p[1])),
        ("c".to_string(), sample(&axes, |p| f(p) - p[2])),
    ];
    let m = MultiTable::new("m", axes, vars, TableOptions::scheme(Scheme::TensorHermite)).unwrap();
    let mut sec = LastAxisSection::<3>::default();
    let (mut val, mut d) = ([0.0; 3], [0.0; 3]);
    let (mut full, mut g) = ([0.0; 3], [0.0; 9]);
    for i in 0..2000 {
        let x = [
            0.3 + 0.0077 * (i / 10) as f64,
            -1.5 + 0.0071 * (i / 10) as f64,
            -25.0 + 0.027 * i as f64,
        ];
        let mask = m.eval_last(&x, &mut sec, &mut val, &mut d).unwrap();
        assert_eq!(mask, m.eval_grad(&x, &mut full, &mut g).unwrap());
        for v in 0..3 {
            assert_eq!(val[v].to_bits(), full[v].to_bits());
            assert_eq!(d[v].to_bits(), g[3 * v + 2].to_bits());
        }
    }
}

/// Errors: NaN coordinates and `Extrapolate::Error` name the same axis as
/// `eval_grad`; a failed call leaves no stale section behind.
#[test]
fn eval_last_errors_match_eval_grad() {
    let mut r = rng(77);
    let axes = random_axes(&mut r, 3, 3, 5);
    let vals = random_values(&mut r, &axes);
    let opts = TableOptions::scheme(Scheme::TensorHermite).with_extrapolate_all(Extrapolate::Error);
    let m = MultiTable::new("m", axes.clone(), vec![("v".into(), vals)], opts).unwrap();
    let mut sec = LastAxisSection::<1>::default();
    let (mut val, mut d) = ([0.0; 1], [0.0; 1]);
    let (mut full, mut g) = ([0.0; 1], [0.0; 3]);
    let mid: Vec<f64> = axes.iter().map(|a| 0.5 * (a.lo() + a.hi())).collect();
    let bad = [
        [f64::NAN, mid[1], f64::NAN],
        [mid[0], mid[1], f64::NAN],
        [axes[0].hi() + 1.0, mid[1], axes[2].lo() - 1.0],
        [mid[0], mid[1], axes[2].hi() + 1.0],
        [mid[0], axes[1].lo() - 1.0, mid[2]],
    ];
    for x in bad {
        let a = m.eval_last(&x, &mut sec, &mut val, &mut d).unwrap_err();
        let b = m.eval_grad(&x, &mut full, &mut g).unwrap_err();
        assert_eq!(a.to_string(), b.to_string());
        m.eval_last(&mid, &mut sec, &mut val, &mut d).unwrap();
        m.eval_grad(&mid, &mut full, &mut g).unwrap();
        assert_eq!((val[0], d[0]), (full[0], g[2]));
    }
    let mut sec2 = LastAxisSection::<2>::default();
    let (mut v2, mut d2) = ([0.0; 2], [0.0; 2]);
    assert!(m.eval_last(&mid, &mut sec2, &mut v2, &mut d2).is_err());
    assert!(m.eval_last(&mid[..2], &mut sec, &mut val, &mut d).is_err());
}
