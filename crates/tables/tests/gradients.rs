//! Gradients of every scheme against central finite differences and against
//! num-dual forward-mode derivatives of the same evaluation code, at random
//! points of random tables (proptest). Also: the f64 fast path, the generic
//! kernel at f64 and the dual kernel's real part agree bit for bit.
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use hsv_tables::{Extrapolate, Scheme, Slopes, Table, TableOptions};
use num_dual::Dual64;
use proptest::prelude::*;
use rand::Rng;

/// Derivatives along each axis of `t` at `x` by Dual64, one seed per axis,
/// through `eval_generic` (value-only kernel) and `eval_grad_generic`.
fn dual_gradient(t: &Table, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let nd = x.len();
    let mut from_value = vec![0.0; nd];
    let mut from_fused = vec![0.0; nd];
    for i in 0..nd {
        let xd: Vec<Dual64> = (0..nd)
            .map(|k| {
                if k == i {
                    Dual64::from_re(x[k]).derivative()
                } else {
                    Dual64::from_re(x[k])
                }
            })
            .collect();
        let (v, _) = t.eval_generic(&xd).unwrap();
        from_value[i] = v.eps;
        let mut g = [Dual64::from_re(0.0); 6];
        let (v2, _) = t.eval_grad_generic(&xd, &mut g).unwrap();
        from_fused[i] = v2.eps;
        assert_eq!(v.re, v2.re);
    }
    (from_value, from_fused)
}

fn check(seed: u64, nd: usize, scheme: Scheme, slopes: Slopes, extrap: Extrapolate, outside: bool) {
    let mut r = rng(seed);
    let axes = random_axes(&mut r, nd, 2, 5);
    let vals = random_values(&mut r, &axes);
    let t = Table::new(
        "t",
        axes.clone(),
        vals,
        TableOptions::scheme(scheme)
            .with_slopes(slopes)
            .with_extrapolate_all(extrap),
    )
    .unwrap();
    let mut x = random_point(&mut r, &axes, 0.02, false);
    if outside {
        // push one axis beyond the table
        let k = r.random_range(0..nd);
        let a = &axes[k];
        x[k] = if r.random_bool(0.5) {
            a.lo() - r.random_range(0.1..1.0)
        } else {
            a.hi() + r.random_range(0.1..1.0)
        };
    }
    let mut g = [0.0; 6];
    let e = t.eval_grad(&x, &mut g).unwrap();
    assert_eq!(e.out_of_range.any(), outside);
    // fast path == generic value-only kernel == dual real part
    assert_eq!(t.eval(&x).unwrap().value, e.value);
    assert_eq!(t.eval_generic::<f64>(&x).unwrap().0, e.value);
    let (dv, df) = dual_gradient(&t, &x);
    // gradient scale: |f| <= 1, spacing >= 0.3, so |grad| is O(10)
    let scale = 1.0;
    // central finite differences (the workspace's one checker), step ~1e-6 well inside the
    // cell (margin 0.02 >> h)
    let fd = hsv_fdcheck::central_jacobian(
        |xs: &[f64], y: &mut [f64]| y[0] = t.eval(xs).unwrap().value,
        &x,
        1,
        1e-6,
    );
    for k in 0..nd {
        assert!(
            rel_err(g[k], dv[k], scale) < 1e-12,
            "{scheme:?} {slopes:?} {extrap:?} d{k}: fused {} dual {}",
            g[k],
            dv[k]
        );
        assert!(rel_err(g[k], df[k], scale) < 1e-12);
        assert!(
            rel_err(g[k], fd[k], scale) < 1e-7,
            "{scheme:?} {slopes:?} d{k}: fused {} fd {}",
            g[k],
            fd[k]
        );
    }
}

fn scheme_strategy() -> impl Strategy<Value = Scheme> {
    prop_oneof![
        Just(Scheme::Draper),
        Just(Scheme::TensorHermite),
        Just(Scheme::Linear)
    ]
}

fn slopes_strategy() -> impl Strategy<Value = Slopes> {
    prop_oneof![Just(Slopes::Draper), Just(Slopes::MonotoneFritschCarlson)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn gradient_matches_fd_and_dual_inside(seed in any::<u64>(), nd in 1usize..=4,
                                            scheme in scheme_strategy(), slopes in slopes_strategy()) {
        check(seed, nd, scheme, slopes, Extrapolate::Clamp, false);
    }

    #[test]
    fn gradient_matches_fd_and_dual_outside(seed in any::<u64>(), nd in 1usize..=4,
                                             scheme in scheme_strategy(), slopes in slopes_strategy(),
                                             linear in any::<bool>()) {
        let e = if linear { Extrapolate::LinearExtrapolate } else { Extrapolate::Clamp };
        check(seed, nd, scheme, slopes, e, true);
    }

    #[test]
    fn gradient_matches_dual_in_5d_and_6d(seed in any::<u64>(), nd in 5usize..=6, scheme in scheme_strategy()) {
        check(seed, nd, scheme, Slopes::Draper, Extrapolate::Clamp, false);
    }
}
