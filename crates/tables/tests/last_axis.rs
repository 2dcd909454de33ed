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

/// `MultiTable::last_axis_cubic`: inside the last axis, the cell's cubic
/// equals `eval_grad`'s value and last-axis derivative to rounding (1e-14 of
/// the values' scale), on the cell `eval_grad` uses, with the fixed axes'
/// out-of-range mask; `None` outside the last axis and for other schemes and
/// dimension counts; errors as `eval_last`.
#[test]
fn last_axis_cubic_matches_eval_grad() {
    for (seed, ex) in [
        (5u64, Extrapolate::Clamp),
        (6, Extrapolate::LinearExtrapolate),
    ] {
        let mut r = rng(seed);
        let axes = random_axes(&mut r, 3, 2, 6);
        let vars: Vec<(String, Vec<f64>)> = (0..3)
            .map(|v| (format!("v{v}"), random_values(&mut r, &axes)))
            .collect();
        let opts = TableOptions::scheme(Scheme::TensorHermite).with_extrapolate_all(ex);
        let m = MultiTable::new("m", axes.clone(), vars, opts).unwrap();
        let mut sec = LastAxisSection::<3>::default();
        let (mut full, mut g) = ([0.0; 3], [0.0; 9]);
        let mut x: Vec<f64> = axes.iter().map(|a| coord(&mut r, a)).collect();
        let (mut inside, mut outside) = (0, 0);
        for _ in 0..3000 {
            if r.random_bool(0.2) {
                x[0] = coord(&mut r, &axes[0]);
                x[1] = coord(&mut r, &axes[1]);
            }
            x[2] = coord(&mut r, &axes[2]);
            let mask = m.eval_grad(&x, &mut full, &mut g).unwrap();
            let Some(c) = m.last_axis_cubic(&x, &mut sec).unwrap() else {
                assert!(mask.contains(2), "{x:?}");
                outside += 1;
                continue;
            };
            inside += 1;
            assert!(!mask.contains(2));
            assert_eq!(c.mask.0, mask.0, "{x:?}");
            assert!(c.lo <= x[2] && x[2] <= c.hi && c.lo < c.hi);
            assert_eq!(c.inv_h, 1.0 / (c.hi - c.lo));
            let t = (x[2] - c.lo) * c.inv_h;
            for v in 0..3 {
                let p = c.coef[v];
                let val = p[0] + t * (p[1] + t * (p[2] + t * p[3]));
                let d = (p[1] + t * (2.0 * p[2] + t * 3.0 * p[3])) * c.inv_h;
                let scale = p.iter().map(|a| a.abs()).sum::<f64>().max(1.0);
                assert!((val - full[v]).abs() < 1e-14 * scale, "{v} at {x:?}");
                let dscale = scale * c.inv_h;
                assert!((d - g[3 * v + 2]).abs() < 1e-13 * dscale, "d{v} at {x:?}");
            }
            // eval_last on the same section afterwards: still the full kernel's bits
            let (mut val, mut d) = ([0.0; 3], [0.0; 3]);
            m.eval_last(&x, &mut sec, &mut val, &mut d).unwrap();
            assert_eq!(val.map(f64::to_bits), full.map(f64::to_bits));
        }
        assert!(inside > 1000 && outside > 100, "{inside} {outside}");
    }
    // other schemes and dimension counts: None
    let mut r = rng(9);
    for (nd, scheme) in [
        (3, Scheme::Draper),
        (3, Scheme::Linear),
        (2, Scheme::TensorHermite),
        (4, Scheme::TensorHermite),
    ] {
        let axes = random_axes(&mut r, nd, 2, 4);
        let vals = random_values(&mut r, &axes);
        let m = MultiTable::new(
            "m",
            axes.clone(),
            vec![("v".into(), vals)],
            TableOptions::scheme(scheme),
        )
        .unwrap();
        let mid: Vec<f64> = axes.iter().map(|a| 0.5 * (a.lo() + a.hi())).collect();
        let mut sec = LastAxisSection::<1>::default();
        assert!(m.last_axis_cubic(&mid, &mut sec).unwrap().is_none());
    }
    // errors: NaN fixed coordinate, wrong lengths
    let axes = random_axes(&mut r, 3, 3, 4);
    let vals = random_values(&mut r, &axes);
    let m = MultiTable::new(
        "m",
        axes.clone(),
        vec![("v".into(), vals)],
        TableOptions::scheme(Scheme::TensorHermite),
    )
    .unwrap();
    let mid: Vec<f64> = axes.iter().map(|a| 0.5 * (a.lo() + a.hi())).collect();
    let mut sec = LastAxisSection::<1>::default();
    assert!(
        m.last_axis_cubic(&[f64::NAN, mid[1], mid[2]], &mut sec)
            .is_err()
    );
    assert!(
        m.last_axis_cubic(&[mid[0], mid[1], f64::NAN], &mut sec)
            .unwrap()
            .is_none()
    );
    assert!(m.last_axis_cubic(&mid[..2], &mut sec).is_err());
    let mut sec2 = LastAxisSection::<2>::default();
    assert!(m.last_axis_cubic(&mid, &mut sec2).is_err());
}

/// `MultiTable::scaled_plus_leading`: `k A + B` with `B` on the leading axes of `A` equals
/// the sum of the two tables' evaluations (values and every gradient component) to
/// rounding, inside and outside the grid; incompatible tables are typed errors.
#[test]
fn scaled_plus_leading_is_the_sum_of_the_tables() {
    for (seed, ex) in [
        (11u64, Extrapolate::Clamp),
        (12, Extrapolate::LinearExtrapolate),
    ] {
        let mut r = rng(seed);
        let axes = random_axes(&mut r, 3, 2, 6);
        let opts = TableOptions::scheme(Scheme::TensorHermite).with_extrapolate_all(ex);
        let vars_a: Vec<(String, Vec<f64>)> = (0..3)
            .map(|v| (format!("a{v}"), random_values(&mut r, &axes)))
            .collect();
        let a = MultiTable::new("a", axes.clone(), vars_a, opts).unwrap();
        let vars_b: Vec<(String, Vec<f64>)> = (0..3)
            .map(|v| (format!("b{v}"), random_values(&mut r, &axes[..2])))
            .collect();
        let b = MultiTable::new("b", axes[..2].to_vec(), vars_b, opts).unwrap();
        let k = 2.0;
        let c = a.scaled_plus_leading("c", k, &b).unwrap();
        assert_eq!(c.name(), "c");
        assert_eq!(c.vars(), a.vars());
        let (mut va, mut ga, mut vb, mut gb, mut vc, mut gc) =
            ([0.0; 3], [0.0; 9], [0.0; 3], [0.0; 6], [0.0; 3], [0.0; 9]);
        for _ in 0..2000 {
            let x: Vec<f64> = axes.iter().map(|ax| coord(&mut r, ax)).collect();
            let ma = a.eval_grad(&x, &mut va, &mut ga).unwrap();
            b.eval_grad(&x[..2], &mut vb, &mut gb).unwrap();
            assert_eq!(c.eval_grad(&x, &mut vc, &mut gc).unwrap(), ma);
            for v in 0..3 {
                let want = k * va[v] + vb[v];
                let scale = 1.0 + va[v].abs() + vb[v].abs();
                assert!((vc[v] - want).abs() < 1e-14 * scale, "{v} at {x:?}");
                for j in 0..3 {
                    let want = k * ga[3 * v + j] + if j < 2 { gb[2 * v + j] } else { 0.0 };
                    let scale =
                        1.0 + ga[3 * v + j].abs() + if j < 2 { gb[2 * v + j].abs() } else { 0.0 };
                    assert!(
                        (gc[3 * v + j] - want).abs() < 1e-13 * scale,
                        "d{j} {v} at {x:?}"
                    );
                }
            }
        }
    }
    // incompatible: other axes, options, scheme, variable count
    let mut r = rng(13);
    let axes = random_axes(&mut r, 3, 3, 4);
    let opts = TableOptions::scheme(Scheme::TensorHermite);
    let one = |axes: &[Axis], opts, n: usize, r: &mut ChaCha8Rng| {
        let vars = (0..n)
            .map(|v| (format!("v{v}"), random_values(r, axes)))
            .collect();
        MultiTable::new("t", axes.to_vec(), vars, opts).unwrap()
    };
    let a = one(&axes, opts, 2, &mut r);
    let other = random_axes(&mut r, 2, 3, 4);
    for base in [
        one(&other, opts, 2, &mut r),
        one(
            &axes[..2],
            opts.with_extrapolate(0, Extrapolate::LinearExtrapolate),
            2,
            &mut r,
        ),
        one(&axes[..2], TableOptions::scheme(Scheme::Draper), 2, &mut r),
        one(&axes[..2], opts, 1, &mut r),
        one(&axes[1..], opts, 2, &mut r),
    ] {
        let e = a.scaled_plus_leading("c", 2.0, &base).unwrap_err();
        assert!(e.to_string().contains("differs"), "{e}");
    }
    assert!(
        a.scaled_plus_leading("c", 2.0, &one(&axes[..2], opts, 2, &mut r))
            .is_ok()
    );
}
