//! `MultiTable`: every variable bit-identical to its own single-variable
//! `Table` (values, gradients, masks, dual numbers), inside and outside the
//! grid, for every scheme, slope rule, extrapolation policy and dimension;
//! node layout; build and evaluation errors.
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use hsv_tables::{
    Axis, AxisMask, BuildFault, Extrapolate, MultiTable, Scheme, Table, TableError, TableOptions,
    TableSet,
};
use num_dual::Dual64;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

const EXTRAPOLATE: [Extrapolate; 2] = [Extrapolate::Clamp, Extrapolate::LinearExtrapolate];

/// A point with each coordinate inside, at a node, or up to 1.5 cell widths
/// beyond either end of its axis (about a third each).
fn any_point(r: &mut ChaCha8Rng, axes: &[Axis]) -> Vec<f64> {
    axes.iter()
        .map(|a| {
            let p = a.points();
            let w = a.hi() - a.lo();
            match r.random_range(0..6) {
                0 => a.lo() - r.random_range(0.0..0.5) * w,
                1 => a.hi() + r.random_range(0.0..0.5) * w,
                2 => p[r.random_range(0..p.len())],
                _ => r.random_range(a.lo()..a.hi()),
            }
        })
        .collect()
}

/// Builds `nv` random variables on random axes of `nd` dims, the multi
/// table and the single tables, and compares them at `npts` points.
fn check_equal(seed: u64, nd: usize, nv: usize, opts: TableOptions, npts: usize) -> usize {
    let mut r = rng(seed);
    let axes = random_axes(&mut r, nd, 2, 5);
    let vars: Vec<(String, Vec<f64>)> = (0..nv)
        .map(|v| (format!("v{v}"), random_values(&mut r, &axes)))
        .collect();
    let singles: Vec<Table> = vars
        .iter()
        .map(|(n, vals)| Table::new(n, axes.clone(), vals.clone(), opts).unwrap())
        .collect();
    let m = MultiTable::new("m", axes.clone(), vars, opts).unwrap();
    assert_eq!(m.nvars(), nv);
    assert_eq!(m.ndim(), nd);
    let mut outside = 0;
    let mut vals = vec![0.0; nv];
    let mut grads = vec![0.0; nv * nd];
    let mut vals_only = vec![0.0; nv];
    for _ in 0..npts {
        let x = any_point(&mut r, &axes);
        let mask = m.eval_grad(&x, &mut vals, &mut grads).unwrap();
        let mask_v = m.eval(&x, &mut vals_only).unwrap();
        assert_eq!(mask, mask_v);
        if mask.any() {
            outside += 1;
        }
        for (v, t) in singles.iter().enumerate() {
            let mut g = vec![0.0; nd];
            let e = t.eval_grad(&x, &mut g).unwrap();
            // Bit-identical, not merely close.
            assert_eq!(
                e.value.to_bits(),
                vals[v].to_bits(),
                "{opts:?} var {v} at {x:?}: {} vs {}",
                e.value,
                vals[v]
            );
            assert_eq!(t.eval(&x).unwrap().value.to_bits(), vals_only[v].to_bits());
            for k in 0..nd {
                assert_eq!(
                    g[k].to_bits(),
                    grads[v * nd + k].to_bits(),
                    "{opts:?} var {v} axis {k} at {x:?}"
                );
            }
            assert_eq!(e.out_of_range, mask);
            // The expected mask: axes outside [lo, hi].
            let want = AxisMask(
                (0..nd)
                    .filter(|&k| x[k] < axes[k].lo() || x[k] > axes[k].hi())
                    .map(|k| 1u8 << k)
                    .sum(),
            );
            assert_eq!(mask, want);
        }
    }
    outside
}

#[test]
fn every_variable_is_bit_identical_to_its_table() {
    let mut seed = 0;
    for nd in 1..=4 {
        for scheme in SCHEMES {
            for slopes in SLOPES {
                for e in EXTRAPOLATE {
                    seed += 1;
                    let opts = TableOptions::scheme(scheme)
                        .with_slopes(slopes)
                        .with_extrapolate_all(e);
                    let nv = 1 + (seed as usize % 4);
                    let outside = check_equal(seed, nd, nv, opts, 150);
                    assert!(outside > 30, "too few out-of-range points: {outside}");
                }
            }
        }
    }
}

#[test]
fn mixed_per_axis_policies_are_bit_identical() {
    let mut seed = 1000;
    for scheme in SCHEMES {
        for nd in [2, 3] {
            seed += 1;
            let opts = TableOptions::scheme(scheme)
                .with_extrapolate(0, Extrapolate::Clamp)
                .with_extrapolate(1, Extrapolate::LinearExtrapolate);
            check_equal(seed, nd, 3, opts, 300);
        }
    }
}

#[test]
fn five_and_six_dimensions_are_bit_identical() {
    for (i, scheme) in SCHEMES.into_iter().enumerate() {
        let opts =
            TableOptions::scheme(scheme).with_extrapolate_all(Extrapolate::LinearExtrapolate);
        check_equal(2000 + i as u64, 5, 2, opts, 40);
        check_equal(2100 + i as u64, 6, 2, opts, 20);
    }
}

#[test]
fn dual_numbers_match_the_single_tables() {
    let mut r = rng(77);
    let axes = random_axes(&mut r, 3, 3, 5);
    for scheme in SCHEMES {
        let opts =
            TableOptions::scheme(scheme).with_extrapolate_all(Extrapolate::LinearExtrapolate);
        let vars: Vec<(String, Vec<f64>)> = (0..3)
            .map(|v| (format!("v{v}"), random_values(&mut r, &axes)))
            .collect();
        let m = MultiTable::new("m", axes.clone(), vars.clone(), opts).unwrap();
        for _ in 0..50 {
            let x = any_point(&mut r, &axes);
            for dir in 0..3 {
                let xd: Vec<Dual64> = (0..3)
                    .map(|k| {
                        let d = Dual64::from_re(x[k]);
                        if k == dir { d.derivative() } else { d }
                    })
                    .collect();
                let mut vd = [Dual64::from_re(0.0); 3];
                let mut gd = [Dual64::from_re(0.0); 9];
                let mask = m.eval_grad_generic(&xd, &mut vd, &mut gd).unwrap();
                let mut vo = [Dual64::from_re(0.0); 3];
                assert_eq!(m.eval_generic(&xd, &mut vo).unwrap(), mask);
                for (v, (name, vals)) in vars.iter().enumerate() {
                    let t = Table::new(name, axes.clone(), vals.clone(), opts).unwrap();
                    let (sv, smask) = t.eval_generic(&xd).unwrap();
                    assert_eq!(smask, mask);
                    assert_eq!(sv.re.to_bits(), vd[v].re.to_bits());
                    assert_eq!(sv.eps.to_bits(), vd[v].eps.to_bits());
                    assert_eq!(vo[v].eps.to_bits(), vd[v].eps.to_bits());
                    let mut sg = [Dual64::from_re(0.0); 3];
                    t.eval_grad_generic(&xd, &mut sg).unwrap();
                    for k in 0..3 {
                        assert_eq!(sg[k].re.to_bits(), gd[v * 3 + k].re.to_bits());
                        assert_eq!(sg[k].eps.to_bits(), gd[v * 3 + k].eps.to_bits());
                    }
                }
            }
        }
    }
}

#[test]
fn node_records_of_one_node_are_contiguous_and_equal_the_tables() {
    let mut r = rng(5);
    let axes = random_axes(&mut r, 3, 2, 4);
    for scheme in SCHEMES {
        let opts = TableOptions::scheme(scheme);
        let vars: Vec<(String, Vec<f64>)> = (0..3)
            .map(|v| (format!("v{v}"), random_values(&mut r, &axes)))
            .collect();
        let m = MultiTable::new("m", axes.clone(), vars.clone(), opts).unwrap();
        let nodes: usize = axes.iter().map(Axis::len).product();
        for (v, (name, vals)) in vars.iter().enumerate() {
            let t = Table::new(name, axes.clone(), vals.clone(), opts).unwrap();
            for node in 0..nodes {
                assert_eq!(m.node_record(v, node), t.node_record(node));
            }
            assert_eq!(m.node_record(v, nodes), None);
        }
        assert_eq!(m.node_record(3, 0), None);
        // Variables of one node are adjacent in memory.
        let a = m.node_record(0, 1).unwrap();
        let b = m.node_record(1, 1).unwrap();
        assert_eq!(unsafe { a.as_ptr().add(a.len()) }, b.as_ptr());
    }
}

#[test]
fn from_a_table_set_and_metadata() {
    let csv = "# axes: mach, alpha_deg\n\
               mach,alpha_deg,cl,cd,cm\n\
               1,0,0.0,0.02,0.01\n1,4,0.2,0.05,-0.01\n\
               2,0,0.0,0.03,0.0\n2,4,0.1,0.04,-0.02\n\
               3,0,0.0,0.03,0.0\n3,4,0.08,0.035,-0.03\n";
    let set = TableSet::from_csv_str(csv, "aero.csv").unwrap();
    let opts = TableOptions::scheme(Scheme::Draper).with_extrapolate_all(Extrapolate::Clamp);
    let m = set.multi(&["cm", "cl"], opts).unwrap();
    assert_eq!(m.name(), "cm+cl");
    assert_eq!(m.vars(), vec!["cm", "cl"]);
    assert_eq!(m.axes(), set.axes());
    assert_eq!(m.options(), &opts);
    let (mut v, mut g) = ([0.0; 2], [0.0; 4]);
    let x = [3.5, 2.0];
    let mask = m.eval_grad(&x, &mut v, &mut g).unwrap();
    assert_eq!(mask, AxisMask(1));
    let cl = set.table("cl", opts).unwrap();
    assert_eq!(cl.eval(&x).unwrap().value, v[1]);
    assert_eq!(g[2], 0.0); // clamped Mach: zero derivative
    match set.multi(&["cl", "cx"], opts) {
        Err(TableError::UnknownVariable { var, .. }) => assert_eq!(var, "cx"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn build_errors() {
    let mut r = rng(9);
    let axes = random_axes(&mut r, 2, 3, 4);
    let other = random_axes(&mut r, 2, 3, 4);
    let vals = random_values(&mut r, &axes);
    let opts = TableOptions::default();
    let fault = |e: TableError| match e {
        TableError::Build { fault, .. } => fault,
        e => panic!("{e}"),
    };
    let e = MultiTable::new("m", axes.clone(), vec![], opts).unwrap_err();
    assert_eq!(fault(e.clone()), BuildFault::NoVariables);
    assert!(e.to_string().contains("`m`"), "{e}");
    let e = MultiTable::new(
        "m",
        axes.clone(),
        vec![("a".into(), vals.clone()), ("a".into(), vals.clone())],
        opts,
    )
    .unwrap_err();
    assert_eq!(fault(e), BuildFault::DuplicateVariable { name: "a".into() });
    // A wrong value count names the variable.
    let e = MultiTable::new(
        "m",
        axes.clone(),
        vec![("a".into(), vals.clone()), ("b".into(), vals[1..].to_vec())],
        opts,
    )
    .unwrap_err();
    match e {
        TableError::Build {
            table,
            fault: BuildFault::ValueCount { .. },
        } => assert_eq!(table, "b"),
        e => panic!("{e}"),
    }
    let a = Table::new("a", axes.clone(), vals.clone(), opts).unwrap();
    let b = Table::new("b", other.clone(), random_values(&mut r, &other), opts).unwrap();
    let c = Table::new(
        "c",
        axes.clone(),
        vals.clone(),
        opts.with_scheme(Scheme::Linear),
    )
    .unwrap();
    let e = MultiTable::from_tables("m", &[a.clone(), b]).unwrap_err();
    assert_eq!(
        fault(e.clone()),
        BuildFault::NotShared {
            first: "a".into(),
            var: "b".into(),
            what: "axes"
        }
    );
    assert!(
        e.to_string()
            .contains("table `b` differs from `a` in its axes"),
        "{e}"
    );
    let e = MultiTable::from_tables("m", &[a.clone(), c]).unwrap_err();
    assert_eq!(
        fault(e),
        BuildFault::NotShared {
            first: "a".into(),
            var: "c".into(),
            what: "options"
        }
    );
    assert!(MultiTable::from_tables("m", &[a]).is_ok());
}

#[test]
fn evaluation_errors() {
    let mut r = rng(11);
    let axes = random_axes(&mut r, 2, 3, 4);
    let vars: Vec<(String, Vec<f64>)> = (0..3)
        .map(|v| (format!("v{v}"), random_values(&mut r, &axes)))
        .collect();
    let opts = TableOptions::default().with_extrapolate(1, Extrapolate::Error);
    let m = MultiTable::new("aero", axes.clone(), vars, opts).unwrap();
    let (mut v, mut g) = ([0.0; 3], [0.0; 6]);
    let inside = [axes[0].lo(), axes[1].lo()];
    let len = |e: TableError| match e {
        TableError::Length {
            table,
            what,
            expected,
            got,
        } => (table, what, expected, got),
        e => panic!("{e}"),
    };
    assert_eq!(
        len(m.eval_grad(&inside[..1], &mut v, &mut g).unwrap_err()),
        ("aero".into(), "point", 2, 1)
    );
    assert_eq!(
        len(m.eval_grad(&inside, &mut v[..2], &mut g).unwrap_err()),
        ("aero".into(), "value buffer", 3, 2)
    );
    assert_eq!(
        len(m.eval_grad(&inside, &mut v, &mut g[..5]).unwrap_err()),
        ("aero".into(), "gradient buffer", 6, 5)
    );
    assert_eq!(
        len(m.eval(&inside, &mut v[..1]).unwrap_err()).1,
        "value buffer"
    );
    // Longer buffers are fine; only the first nvars (nvars * ndim) are written.
    let (mut v4, mut g8) = ([7.0; 4], [7.0; 8]);
    m.eval_grad(&inside, &mut v4, &mut g8).unwrap();
    assert_eq!((v4[3], g8[6], g8[7]), (7.0, 7.0, 7.0));
    match m
        .eval_grad(&[f64::NAN, inside[1]], &mut v, &mut g)
        .unwrap_err()
    {
        TableError::NanCoordinate { table, axis } => {
            assert_eq!((table.as_str(), axis.as_str()), ("aero", "x0"))
        }
        e => panic!("{e}"),
    }
    // Axis 0 clamps (reported in the mask), axis 1 rejects.
    let mask = m
        .eval_grad(&[axes[0].hi() + 1.0, inside[1]], &mut v, &mut g)
        .unwrap();
    assert_eq!(mask, AxisMask(1));
    match m
        .eval(&[inside[0], axes[1].hi() + 0.5], &mut v)
        .unwrap_err()
    {
        TableError::OutOfRange {
            table,
            axis,
            value,
            lo,
            hi,
        } => {
            assert_eq!((table.as_str(), axis.as_str()), ("aero", "x1"));
            assert_eq!(
                (value, lo, hi),
                (axes[1].hi() + 0.5, axes[1].lo(), axes[1].hi())
            );
        }
        e => panic!("{e}"),
    }
}
