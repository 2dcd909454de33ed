//! Shared drivers of the hsv fuzz targets: each takes the fuzzer's bytes as
//! a loader's input text and, when the loader accepts it, exercises what it
//! built. A loader may reject anything with a typed error; it must never
//! panic, hang or abort, and what it accepts must evaluate without panicking.

use hsv_tables::{Extrapolate, Scheme, Slopes, TableOptions, TableSet};

/// Largest number of evaluation points per axis (keeps each input fast).
const MAX_POINTS_PER_AXIS: usize = 6;
/// Largest number of evaluations per built table.
const MAX_EVALS: usize = 256;

/// The input as text (the loaders take `&str`); `None` for invalid UTF-8.
pub fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// Build every variable of `set` under every scheme, slope rule and
/// extrapolation policy, and evaluate values and gradients at nodes, cell
/// midpoints, beyond both ends and at NaN.
pub fn exercise_tables(set: &TableSet) {
    let axes = set.axes();
    let ndim = axes.len();
    let coords: Vec<Vec<f64>> = axes
        .iter()
        .map(|a| {
            let p = a.points();
            let (lo, hi) = (p[0], p[p.len() - 1]);
            let span = (hi - lo).abs().max(1.0);
            let mut c: Vec<f64> = p.iter().copied().take(MAX_POINTS_PER_AXIS / 2).collect();
            c.extend(p.windows(2).take(2).map(|w| 0.5 * (w[0] + w[1])));
            c.extend([lo - span, hi + span]);
            c
        })
        .collect();
    let vars: Vec<&str> = set.vars();
    let schemes = [Scheme::TensorHermite, Scheme::Draper, Scheme::Linear];
    let slopes = [Slopes::Draper, Slopes::MonotoneFritschCarlson];
    let policies = [
        Extrapolate::Clamp,
        Extrapolate::LinearExtrapolate,
        Extrapolate::Error,
    ];
    for scheme in schemes {
        for slope in slopes {
            for policy in policies {
                let mut opts = TableOptions::scheme(scheme);
                opts.slopes = slope;
                opts.extrapolate = [policy; hsv_tables::MAX_DIMS];
                if let Ok(m) = set.multi(&vars, opts) {
                    let mut vals = vec![0.0; vars.len()];
                    let mut grad = vec![0.0; vars.len() * ndim];
                    let x: Vec<f64> = coords.iter().map(|c| c[0]).collect();
                    let _ = m.eval(&x, &mut vals);
                    let _ = m.eval_grad(&x, &mut vals, &mut grad);
                }
                for var in &vars {
                    let Ok(t) = set.table(var, opts) else {
                        continue;
                    };
                    let mut grad = vec![0.0; ndim];
                    let mut idx = vec![0usize; ndim];
                    for _ in 0..MAX_EVALS {
                        let x: Vec<f64> = idx.iter().zip(&coords).map(|(&i, c)| c[i]).collect();
                        let _ = t.eval(&x);
                        let _ = t.eval_grad(&x, &mut grad);
                        // odometer over the evaluation points of every axis
                        let mut k = 0;
                        while k < ndim {
                            idx[k] += 1;
                            if idx[k] < coords[k].len() {
                                break;
                            }
                            idx[k] = 0;
                            k += 1;
                        }
                        if k == ndim {
                            break;
                        }
                    }
                    let nan = vec![f64::NAN; ndim];
                    let _ = t.eval(&nan);
                    let _ = t.eval(&nan[..ndim.saturating_sub(1)]);
                }
            }
        }
    }
}
