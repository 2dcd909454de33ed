//! Batch evaluation over structure-of-arrays slices: equal to single
//! evaluations point by point, serial and rayon paths, error reporting.
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use hsv_tables::{
    AxisMask, BatchOut, Extrapolate, PARALLEL_THRESHOLD, Scheme, Slopes, Table, TableError,
    TableOptions,
};
use rand::Rng;

fn check_batch(t: &Table, n: usize, seed: u64) {
    let mut r = rng(seed);
    let nd = t.ndim();
    let cols: Vec<Vec<f64>> = (0..nd)
        .map(|k| {
            let a = t.axis(k);
            (0..n)
                .map(|_| r.random_range(a.lo() - 0.5..a.hi() + 0.5))
                .collect()
        })
        .collect();
    let coords: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    let mut values = vec![0.0; n];
    let mut grad = vec![0.0; nd * n];
    let mut masks = vec![AxisMask::default(); n];
    let all = t
        .eval_batch(
            &coords,
            BatchOut {
                values: &mut values,
                grad: Some(&mut grad),
                masks: Some(&mut masks),
            },
        )
        .unwrap();
    let mut union = AxisMask::default();
    let mut g = [0.0; 6];
    for i in 0..n {
        let x: Vec<f64> = (0..nd).map(|k| cols[k][i]).collect();
        let e = t.eval_grad(&x, &mut g).unwrap();
        assert_eq!(values[i], e.value);
        assert_eq!(masks[i], e.out_of_range);
        for k in 0..nd {
            assert_eq!(grad[k * n + i], g[k]);
        }
        union = union.union(e.out_of_range);
    }
    assert_eq!(all, union);
    // values only
    let mut v2 = vec![0.0; n];
    t.eval_batch(
        &coords,
        BatchOut {
            values: &mut v2,
            grad: None,
            masks: None,
        },
    )
    .unwrap();
    assert_eq!(v2, values);
}

#[test]
fn batch_equals_single_evaluations_serial_and_parallel() {
    let mut r = rng(41);
    for (nd, s) in [
        (1, Scheme::Linear),
        (2, Scheme::Draper),
        (3, Scheme::TensorHermite),
        (4, Scheme::Draper),
    ] {
        let axes = random_axes(&mut r, nd, 2, 6);
        let vals = random_values(&mut r, &axes);
        let t = table(&axes, vals, s, Slopes::Draper);
        check_batch(&t, 100, 1);
        check_batch(&t, 3 * PARALLEL_THRESHOLD + 17, 2);
        check_batch(&t, 0, 3);
    }
}

#[test]
fn batch_reports_the_first_failing_point_and_bad_lengths() {
    let mut r = rng(42);
    let axes = random_axes(&mut r, 2, 3, 4);
    let vals = random_values(&mut r, &axes);
    let t = Table::new(
        "t",
        axes.clone(),
        vals,
        TableOptions::default().with_extrapolate_all(Extrapolate::Error),
    )
    .unwrap();
    let n = 2 * PARALLEL_THRESHOLD;
    let mut x0 = vec![axes[0].lo(); n];
    let x1 = vec![axes[1].lo(); n];
    x0[5000] = axes[0].hi() + 1.0;
    x0[7000] = axes[0].hi() + 1.0;
    let mut values = vec![0.0; n];
    let err = t
        .eval_batch(
            &[&x0, &x1],
            BatchOut {
                values: &mut values,
                grad: None,
                masks: None,
            },
        )
        .unwrap_err();
    assert!(
        matches!(err, TableError::AtPoint { index: 5000, .. }),
        "{err:?}"
    );
    let mut short = vec![0.0; 3];
    assert!(matches!(
        t.eval_batch(
            &[&x0, &x1],
            BatchOut {
                values: &mut short,
                grad: None,
                masks: None
            }
        ),
        Err(TableError::Length { .. })
    ));
    let mut g = vec![0.0; n];
    assert!(matches!(
        t.eval_batch(
            &[&x0, &x1],
            BatchOut {
                values: &mut values,
                grad: Some(&mut g),
                masks: None
            }
        ),
        Err(TableError::Length { .. })
    ));
    assert!(matches!(
        t.eval_batch(
            &[&x0],
            BatchOut {
                values: &mut values,
                grad: None,
                masks: None
            }
        ),
        Err(TableError::Length { .. })
    ));
}

#[test]
fn tables_are_shared_across_threads() {
    let mut r = rng(43);
    let axes = random_axes(&mut r, 3, 3, 4);
    let vals = random_values(&mut r, &axes);
    let t = table(&axes, vals, Scheme::TensorHermite, Slopes::Draper);
    let x: Vec<f64> = axes.iter().map(|a| 0.5 * (a.lo() + a.hi())).collect();
    let want = t.eval(&x).unwrap().value;
    std::thread::scope(|s| {
        for _ in 0..2 {
            let t2 = t.clone();
            let x = x.clone();
            s.spawn(move || assert_eq!(t2.eval(&x).unwrap().value, want));
        }
    });
}
