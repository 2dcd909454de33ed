//! Monotone (Fritsch-Carlson) slopes: no overshoot on step-like data such as
//! the Isp drop near Mach 3.5, where the seed's secant slopes do overshoot.
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use hsv_tables::{Axis, Scheme, Slopes, Table, TableOptions};

fn step_table(slopes: Slopes, scheme: Scheme) -> Table {
    // Isp-like: a plateau, a sharp drop, a plateau (1-D) ...
    let x = Axis::new("mach", vec![0.0, 1.0, 2.0, 3.0, 3.5, 4.0, 5.0, 6.0]).unwrap();
    let y = vec![
        3000.0, 3000.0, 2950.0, 2900.0, 1500.0, 1450.0, 1440.0, 1440.0,
    ];
    Table::new(
        "isp_s",
        vec![x],
        y,
        TableOptions::scheme(scheme).with_slopes(slopes),
    )
    .unwrap()
}

fn sweep(t: &Table) -> Vec<f64> {
    (0..=6000)
        .map(|i| t.eval(&[i as f64 * 1e-3]).unwrap().value)
        .collect()
}

#[test]
fn monotone_slopes_do_not_overshoot_a_step() {
    for scheme in [Scheme::Draper, Scheme::TensorHermite] {
        let v = sweep(&step_table(Slopes::MonotoneFritschCarlson, scheme));
        for w in v.windows(2) {
            assert!(
                w[1] <= w[0] + 1e-9,
                "{scheme:?}: not monotone: {} then {}",
                w[0],
                w[1]
            );
        }
        assert!(v.iter().all(|&y| (1440.0..=3000.0).contains(&y)));
        // the seed's secant slopes overshoot on the same data
        let s = sweep(&step_table(Slopes::Draper, scheme));
        assert!(
            s.windows(2).any(|w| w[1] > w[0] + 1e-6),
            "{scheme:?}: expected overshoot with Eq. V.1 slopes"
        );
    }
}

#[test]
fn monotone_2d_lines_stay_monotone() {
    // 2-D: each line along axis 0 is a monotone step; the interpolant along
    // axis 0 stays monotone at every fixed coordinate of axis 1.
    let mut r = rng(31);
    let x = Axis::new("mach", vec![0.0, 1.0, 2.0, 3.0, 3.5, 4.0, 5.0]).unwrap();
    let y = random_axis(&mut r, "phi", 4);
    let base = [10.0, 10.0, 9.8, 9.7, 3.0, 2.9, 2.9];
    let vals: Vec<f64> = base
        .iter()
        .flat_map(|b| (0..4).map(move |j| b * (1.0 + 0.1 * j as f64)))
        .collect();
    let t = Table::new(
        "isp",
        vec![x, y.clone()],
        vals,
        TableOptions::scheme(Scheme::TensorHermite).with_slopes(Slopes::MonotoneFritschCarlson),
    )
    .unwrap();
    for &yy in y.points() {
        let v: Vec<f64> = (0..=500)
            .map(|i| t.eval(&[i as f64 * 0.01, yy]).unwrap().value)
            .collect();
        assert!(v.windows(2).all(|w| w[1] <= w[0] + 1e-9));
    }
}
