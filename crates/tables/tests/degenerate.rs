//! 3-D tensor tables whose last axis is degenerate (data constant along it):
//! detection, and the flat kernel (2-D cell blocks) and the shared-weight
//! [`TablePair`] against the generic 3-D path (`eval_generic`, the baseline
//! code) and the single-variable `Table` (the 3-D AVX2 kernel): values,
//! gradients and masks, at random points inside, on nodes (first and last
//! included), on cell edges, and outside (clamped and extrapolated), and NaN.
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use hsv_tables::{Axis, Extrapolate, MultiTable, Scheme, Slopes, Table, TableOptions, TablePair};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Same bits, or both zeros (the flat kernel may differ from the 3-D one in
/// the sign of an exact zero only).
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a == 0.0 && b == 0.0)
}

/// Axes `(phi, mach, q)`: random non-uniform or uniform first two, the last
/// with `nq` points.
fn axes(r: &mut ChaCha8Rng, nq: usize) -> Vec<Axis> {
    let n0 = r.random_range(2..7);
    let n1 = r.random_range(2..8);
    let a0 = if r.random_bool(0.5) {
        random_axis(r, "phi", n0)
    } else {
        uniform_axis("phi", 0.0, 0.25, n0)
    };
    let a1 = random_axis(r, "mach", n1);
    let q = (0..nq)
        .map(|i| i as f64 * 5000.0 / (nq - 1) as f64)
        .collect();
    vec![a0, a1, Axis::new("q_psf", q).unwrap()]
}

/// Values constant along the last axis; some exact zeros (as CT at phi = 0).
fn flat_values(r: &mut ChaCha8Rng, axes: &[Axis]) -> Vec<f64> {
    let (n0, n1, n2) = (axes[0].len(), axes[1].len(), axes[2].len());
    let mut v = vec![0.0; n0 * n1 * n2];
    for i0 in 0..n0 {
        for i1 in 0..n1 {
            let f = if i0 == 0 && r.random_bool(0.5) {
                0.0
            } else {
                r.random_range(-2.0..3.0)
            };
            for i2 in 0..n2 {
                v[(i0 * n1 + i1) * n2 + i2] = f;
            }
        }
    }
    v
}

/// A coordinate inside, on a node, on a cell edge's neighbour (one ulp off a
/// node), or up to half the axis' width beyond either end.
fn coord(r: &mut ChaCha8Rng, a: &Axis) -> f64 {
    let p = a.points();
    let w = a.hi() - a.lo();
    match r.random_range(0..8) {
        0 => a.lo() - r.random_range(0.0..0.5) * w,
        1 => a.hi() + r.random_range(0.0..0.5) * w,
        2 | 3 => p[r.random_range(0..p.len())],
        4 => {
            let x = p[r.random_range(0..p.len())];
            if r.random_bool(0.5) {
                x.next_up()
            } else {
                x.next_down()
            }
        }
        _ => r.random_range(a.lo()..a.hi()),
    }
}

fn options(r: &mut ChaCha8Rng) -> TableOptions {
    let slopes = if r.random_bool(0.5) {
        Slopes::Draper
    } else {
        Slopes::MonotoneFritschCarlson
    };
    let mut o = TableOptions::scheme(Scheme::TensorHermite).with_slopes(slopes);
    for k in 0..3 {
        let e = if r.random_bool(0.5) {
            Extrapolate::Clamp
        } else {
            Extrapolate::LinearExtrapolate
        };
        o = o.with_extrapolate(k, e);
    }
    o
}

/// `nv` flat variables on `axes`.
fn flat_table(r: &mut ChaCha8Rng, name: &str, axes: &[Axis], nv: usize) -> MultiTable {
    let vars = (0..nv)
        .map(|v| (format!("{name}{v}"), flat_values(r, axes)))
        .collect();
    MultiTable::new(name, axes.to_vec(), vars, options(r)).unwrap()
}

/// Every variable of `m` at `x` against the generic 3-D path and the
/// single-variable tables: values, gradients (the last axis' exactly 0
/// inside), masks. Returns whether the point was inside.
fn check_point(m: &MultiTable, x: &[f64]) -> bool {
    let nv = m.nvars();
    let (mut v, mut g, mut vo) = (vec![0.0; nv], vec![0.0; 3 * nv], vec![0.0; nv]);
    let (mut vr, mut gr) = (vec![0.0; nv], vec![0.0; 3 * nv]);
    let mask = m.eval_grad(x, &mut v, &mut g).unwrap();
    assert_eq!(m.eval(x, &mut vo).unwrap(), mask);
    let mr = m.eval_grad_generic::<f64>(x, &mut vr, &mut gr).unwrap();
    assert_eq!(mask, mr);
    for k in 0..nv {
        assert!(same(v[k], vr[k]), "var {k} at {x:?}: {} vs {}", v[k], vr[k]);
        assert_eq!(v[k].to_bits(), vo[k].to_bits());
        for j in 0..3 {
            assert!(
                same(g[3 * k + j], gr[3 * k + j]),
                "var {k} axis {j} at {x:?}"
            );
        }
        if !mask.any() {
            assert_eq!(g[3 * k + 2].to_bits(), 0.0f64.to_bits());
        }
        // the single-variable table: the 3-D AVX2 kernel
        let t = Table::new(
            m.vars()[k],
            m.axes().to_vec(),
            (0..m.axes().iter().map(Axis::len).product::<usize>())
                .map(|i| m.node_record(k, i).unwrap()[0])
                .collect(),
            *m.options(),
        )
        .unwrap();
        let mut gt = [0.0; 3];
        let e = t.eval_grad(x, &mut gt).unwrap();
        assert!(same(e.value, v[k]));
        assert_eq!(e.out_of_range, mask);
        for j in 0..3 {
            assert!(same(gt[j], g[3 * k + j]));
        }
    }
    !mask.any()
}

#[test]
fn flat_kernel_equals_the_3d_kernel() {
    let mut r = rng(81);
    let (mut inside, mut total) = (0, 0);
    for case in 0..60 {
        let nq = if case % 3 == 0 { 3 } else { 2 };
        let ax = axes(&mut r, nq);
        let nv = r.random_range(1..4);
        let m = flat_table(&mut r, "m", &ax, nv);
        assert!(m.degenerate_last_axis(), "case {case}");
        for _ in 0..200 {
            let x: Vec<f64> = ax.iter().map(|a| coord(&mut r, a)).collect();
            inside += usize::from(check_point(&m, &x));
            total += 1;
        }
        // NaN: the same error as the generic path
        let mut v = vec![0.0; nv];
        for k in 0..3 {
            let mut x = vec![ax[0].lo(), ax[1].lo(), ax[2].lo()];
            x[k] = f64::NAN;
            let e = m.eval(&x, &mut v).unwrap_err();
            let eg = m.eval_generic::<f64>(&x, &mut v).unwrap_err();
            assert_eq!(e.to_string(), eg.to_string());
        }
    }
    // both paths were exercised
    assert!(
        inside > total / 10 && inside < total * 9 / 10,
        "{inside} / {total}"
    );
}

#[test]
fn detection_refuses_tables_that_vary_along_the_last_axis() {
    let mut r = rng(82);
    let ax = axes(&mut r, 2);
    let mut vals = flat_values(&mut r, &ax);
    let opts = TableOptions::scheme(Scheme::TensorHermite);
    let flat = MultiTable::new("f", ax.clone(), vec![("f".into(), vals.clone())], opts).unwrap();
    assert!(flat.degenerate_last_axis());
    // one node differs by one ulp along the last axis
    vals[1] = vals[1].next_up();
    let m = MultiTable::new("f", ax.clone(), vec![("f".into(), vals.clone())], opts).unwrap();
    assert!(!m.degenerate_last_axis());
    // constant along the FIRST axis only
    let (n0, n1, n2) = (ax[0].len(), ax[1].len(), ax[2].len());
    let first: Vec<f64> = (0..n0 * n1 * n2)
        .map(|i| ((i % (n1 * n2)) as f64).sin())
        .collect();
    let m = MultiTable::new("g", ax.clone(), vec![("g".into(), first)], opts).unwrap();
    assert!(!m.degenerate_last_axis());
    // other schemes and dimension counts
    for scheme in [Scheme::Draper, Scheme::Linear] {
        let o = TableOptions::scheme(scheme);
        let m = MultiTable::new("d", ax.clone(), vec![("d".into(), vals.clone())], o).unwrap();
        assert!(!m.degenerate_last_axis());
    }
    let ax2 = vec![ax[0].clone(), ax[2].clone()];
    let v2 = vec![1.0; ax[0].len() * 2];
    let m = MultiTable::new("e", ax2, vec![("e".into(), v2)], opts).unwrap();
    assert!(!m.degenerate_last_axis());
}

#[test]
fn pair_equals_each_table_on_its_own() {
    let mut r = rng(83);
    let mut shared_inside = 0;
    for case in 0..40 {
        let ax = axes(&mut r, 2);
        // the second table: the same first and last axes, another middle one
        let mut bx = ax.clone();
        let (n1, nva, nvb) = (
            r.random_range(2..8),
            r.random_range(1..3),
            r.random_range(1..3),
        );
        bx[1] = random_axis(&mut r, "mach", n1);
        let a = flat_table(&mut r, "a", &ax, nva);
        let b = flat_table(&mut r, "b", &bx, nvb);
        let pair = TablePair::new(&a, &b);
        assert!(pair.is_shared(), "case {case}");
        let (na, nb) = (a.nvars(), b.nvars());
        for _ in 0..200 {
            let x: Vec<f64> = (0..3)
                .map(|k| {
                    let axis = if k == 1 && r.random_bool(0.5) {
                        &bx[1]
                    } else {
                        &ax[k]
                    };
                    coord(&mut r, axis)
                })
                .collect();
            let (mut va, mut vb) = (vec![0.0; na], vec![0.0; nb]);
            let (mut ga, mut gb) = (vec![0.0; 3 * na], vec![0.0; 3 * nb]);
            let [ma, mb] = pair.eval_grad(&x, (&mut va, &mut ga), (&mut vb, &mut gb));
            let (ma, mb) = (ma.unwrap(), mb.unwrap());
            let (mut pa, mut pb) = (vec![0.0; na], vec![0.0; nb]);
            let [pma, pmb] = pair.eval(&x, &mut pa, &mut pb);
            assert_eq!((pma.unwrap(), pmb.unwrap()), (ma, mb));
            // each table on its own: the same bits (zeros' signs included)
            let (mut sa, mut sb) = (vec![0.0; na], vec![0.0; nb]);
            let (mut sga, mut sgb) = (vec![0.0; 3 * na], vec![0.0; 3 * nb]);
            assert_eq!(a.eval_grad(&x, &mut sa, &mut sga).unwrap(), ma);
            assert_eq!(b.eval_grad(&x, &mut sb, &mut sgb).unwrap(), mb);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&va), bits(&sa), "at {x:?}");
            assert_eq!(bits(&vb), bits(&sb), "at {x:?}");
            assert_eq!(bits(&pa), bits(&sa));
            assert_eq!(bits(&pb), bits(&sb));
            assert_eq!(bits(&ga), bits(&sga));
            assert_eq!(bits(&gb), bits(&sgb));
            // and the generic 3-D path
            check_point(&a, &x);
            check_point(&b, &x);
            shared_inside += usize::from(!ma.any() && !mb.any());
        }
        // NaN: each table's own error
        let x = [f64::NAN, ax[1].lo(), 0.0];
        let (mut va, mut vb) = (vec![0.0; na], vec![0.0; nb]);
        let [ea, eb] = pair.eval(&x, &mut va, &mut vb);
        assert_eq!(
            ea.unwrap_err().to_string(),
            a.eval(&x, &mut va).unwrap_err().to_string()
        );
        assert_eq!(
            eb.unwrap_err().to_string(),
            b.eval(&x, &mut vb).unwrap_err().to_string()
        );
    }
    assert!(shared_inside > 1000, "{shared_inside}");
}

#[test]
fn pair_of_tables_that_do_not_share_falls_back() {
    let mut r = rng(84);
    let ax = axes(&mut r, 2);
    let mut other = ax.clone();
    other[0] = random_axis(&mut r, "phi", 4);
    let a = flat_table(&mut r, "a", &ax, 1);
    let b = flat_table(&mut r, "b", &other, 1);
    let pair = TablePair::new(&a, &b);
    assert!(!pair.is_shared());
    for _ in 0..200 {
        let x: Vec<f64> = ax.iter().map(|a| coord(&mut r, a)).collect();
        let (mut va, mut vb, mut sa, mut sb) = ([0.0], [0.0], [0.0], [0.0]);
        let [ma, mb] = pair.eval(&x, &mut va, &mut vb);
        assert_eq!(ma.unwrap(), a.eval(&x, &mut sa).unwrap());
        assert_eq!(mb.unwrap(), b.eval(&x, &mut sb).unwrap());
        assert_eq!(
            (va[0].to_bits(), vb[0].to_bits()),
            (sa[0].to_bits(), sb[0].to_bits())
        );
    }
    // wrong buffer lengths: the tables' own errors
    let (mut va, mut vb) = ([0.0], [0.0]);
    let [ea, _] = pair.eval(&[0.5, 1.0], &mut va, &mut vb);
    assert!(ea.is_err());
}
