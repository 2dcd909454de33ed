//! Out-of-range policies per axis and the out-of-range report.
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use hsv_tables::{Extrapolate, Scheme, Slopes, Table, TableError, TableOptions};

fn setup(scheme: Scheme, e0: Extrapolate, e1: Extrapolate) -> Table {
    let mut r = rng(21);
    let axes = random_axes(&mut r, 2, 4, 5);
    let vals = random_values(&mut r, &axes);
    Table::new(
        "cl",
        axes,
        vals,
        TableOptions::scheme(scheme)
            .with_slopes(Slopes::Draper)
            .with_extrapolate(0, e0)
            .with_extrapolate(1, e1),
    )
    .unwrap()
}

#[test]
fn clamp_uses_the_boundary_and_reports_the_axis() {
    for s in SCHEMES {
        let t = setup(s, Extrapolate::Clamp, Extrapolate::Clamp);
        let (a0, a1) = (t.axis(0).clone(), t.axis(1).clone());
        let y = 0.5 * (a1.points()[1] + a1.points()[2]);
        let mut g = [0.0; 2];
        let mut gb = [0.0; 2];
        let out = t.eval_grad(&[a0.hi() + 3.0, y], &mut g).unwrap();
        let edge = t.eval_grad(&[a0.hi(), y], &mut gb).unwrap();
        assert_eq!(out.value, edge.value);
        assert_eq!(g[0], 0.0, "clamped axis has zero derivative");
        assert_eq!(g[1], gb[1]);
        assert!(out.out_of_range.contains(0) && !out.out_of_range.contains(1));
        assert_eq!(out.out_of_range.iter().collect::<Vec<_>>(), vec![0]);
        assert!(!edge.out_of_range.any(), "the boundary itself is in range");
        let both = t.eval(&[a0.lo() - 1.0, a1.hi() + 1.0]).unwrap();
        assert_eq!(both.out_of_range.0, 0b11);
        assert_eq!(both.value, t.eval(&[a0.lo(), a1.hi()]).unwrap().value);
    }
}

#[test]
fn linear_extrapolation_follows_the_boundary_tangent() {
    for s in [Scheme::Draper, Scheme::TensorHermite, Scheme::Linear] {
        let t = setup(s, Extrapolate::LinearExtrapolate, Extrapolate::Clamp);
        let (a0, a1) = (t.axis(0).clone(), t.axis(1).clone());
        let y = 0.3 * a1.points()[1] + 0.7 * a1.points()[2];
        let mut gb = [0.0; 2];
        let edge_hi = t.eval_grad(&[a0.hi(), y], &mut gb).unwrap();
        let d = 0.75;
        let mut g = [0.0; 2];
        let out = t.eval_grad(&[a0.hi() + d, y], &mut g).unwrap();
        if s == Scheme::Linear {
            // the end cell's linear function continued: the slope is the end-cell slope
            let p = a0.points();
            let inner = t.eval(&[p[p.len() - 2], y]).unwrap().value;
            let slope = (edge_hi.value - inner) / (p[p.len() - 1] - p[p.len() - 2]);
            assert!((out.value - (edge_hi.value + slope * d)).abs() < 1e-12);
            assert!((g[0] - slope).abs() < 1e-12);
        } else {
            // the right-limit slope at the boundary node equals the node slope (Eq. V.2)
            let mut gl = [0.0; 2];
            t.eval_grad(&[a0.hi() - 1e-9, y], &mut gl).unwrap();
            assert!(
                (out.value - (edge_hi.value + gl[0] * d)).abs() < 1e-7,
                "{s:?}"
            );
            assert!((g[0] - gl[0]).abs() < 1e-7, "{s:?}: {} vs {}", g[0], gl[0]);
        }
        assert!(out.out_of_range.contains(0));
        // below the table too
        let lo = t.eval(&[a0.lo() - d, y]).unwrap();
        assert!(lo.value.is_finite() && lo.out_of_range.contains(0));
    }
}

#[test]
fn error_policy_names_the_axis_and_the_range() {
    let t = setup(
        Scheme::TensorHermite,
        Extrapolate::Clamp,
        Extrapolate::Error,
    );
    let a1 = t.axis(1).clone();
    let x0 = t.axis(0).points()[1];
    let err = t.eval(&[x0, a1.hi() + 0.5]).unwrap_err();
    match &err {
        TableError::OutOfRange {
            table,
            axis,
            value,
            lo,
            hi,
        } => {
            assert_eq!(table, "cl");
            assert_eq!(axis, "x1");
            assert_eq!(*value, a1.hi() + 0.5);
            assert_eq!((*lo, *hi), (a1.lo(), a1.hi()));
        }
        other => panic!("wrong error {other:?}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("x1") && msg.contains("outside"), "{msg}");
    // axis 0 clamps: fine
    assert!(t.eval(&[t.axis(0).hi() + 1.0, a1.lo()]).is_ok());
}

#[test]
fn bad_points_are_errors_not_panics() {
    let t = setup(Scheme::Draper, Extrapolate::Clamp, Extrapolate::Clamp);
    assert!(matches!(t.eval(&[0.0]), Err(TableError::Length { .. })));
    assert!(matches!(
        t.eval(&[0.0, 0.0, 0.0]),
        Err(TableError::Length { .. })
    ));
    let mut g = [0.0; 1];
    assert!(matches!(
        t.eval_grad(&[0.0, 0.0], &mut g),
        Err(TableError::Length { .. })
    ));
    assert!(matches!(
        t.eval(&[f64::NAN, 0.0]),
        Err(TableError::NanCoordinate { .. })
    ));
    let v = t.eval(&[f64::INFINITY, f64::NEG_INFINITY]).unwrap();
    assert!(v.value.is_finite() && v.out_of_range.0 == 0b11);
}
