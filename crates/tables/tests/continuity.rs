//! Continuity across cell faces. TensorHermite: value and every gradient
//! component continuous (to 1e-10 of the gradient scale) across every
//! interior face of random 2-D and 3-D tables. Draper: value continuous, but
//! the derivative along the first axis jumps across faces normal to it;
//! measured here on the winged-cone aerodynamic table (figures printed with
//! `--nocapture`, recorded in crates/tables/README.md).
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use hsv_tables::{Scheme, Slopes, TableOptions, TableSet, face_derivative_jumps};
use rand::Rng;

fn below(x: f64) -> f64 {
    // one ulp towards -inf
    if x > 0.0 {
        f64::from_bits(x.to_bits() - 1)
    } else if x < 0.0 {
        f64::from_bits(x.to_bits() + 1)
    } else {
        -f64::from_bits(1)
    }
}

/// Max over faces of (value jump, per-axis gradient jump / gradient scale).
fn face_jumps(
    t: &hsv_tables::Table,
    r: &mut rand_chacha::ChaCha8Rng,
    per_cell: usize,
) -> (f64, Vec<f64>) {
    let nd = t.ndim();
    let axes = t.axes().to_vec();
    let mut max_val: f64 = 0.0;
    let mut max_grad = vec![0.0f64; nd];
    let mut scale = vec![0.0f64; nd];
    let mut jumps = vec![];
    let (mut gl, mut gr) = ([0.0; 6], [0.0; 6]);
    for k in 0..nd {
        for node in 1..axes[k].len() - 1 {
            // every cell of the other axes
            let mut cells = vec![vec![]];
            for (j, a) in axes.iter().enumerate() {
                if j == k {
                    cells = cells
                        .into_iter()
                        .map(|mut c: Vec<usize>| {
                            c.push(0);
                            c
                        })
                        .collect();
                    continue;
                }
                let mut next = vec![];
                for c in &cells {
                    for i in 0..a.len() - 1 {
                        let mut c2 = c.clone();
                        c2.push(i);
                        next.push(c2);
                    }
                }
                cells = next;
            }
            for cell in cells {
                for _ in 0..per_cell {
                    let mut x: Vec<f64> = (0..nd)
                        .map(|j| {
                            let p = axes[j].points();
                            let i = cell[j];
                            p[i] + r.random_range(0.0..1.0) * (p[i + 1] - p[i])
                        })
                        .collect();
                    x[k] = axes[k].points()[node];
                    let er = t.eval_grad(&x, &mut gr).unwrap();
                    x[k] = below(x[k]);
                    let el = t.eval_grad(&x, &mut gl).unwrap();
                    max_val = max_val.max((er.value - el.value).abs());
                    for j in 0..nd {
                        scale[j] = scale[j].max(gl[j].abs()).max(gr[j].abs());
                        jumps.push((j, (gr[j] - gl[j]).abs()));
                    }
                }
            }
        }
    }
    for (j, d) in jumps {
        max_grad[j] = max_grad[j].max(d / scale[j].max(1e-300));
    }
    (max_val, max_grad)
}

#[test]
fn tensor_hermite_is_c1_across_every_face() {
    let mut r = rng(7);
    for nd in [2, 3] {
        for sl in SLOPES {
            for _ in 0..3 {
                let axes = random_axes(&mut r, nd, 3, 6);
                let vals = random_values(&mut r, &axes);
                let t = table(&axes, vals, Scheme::TensorHermite, sl);
                let (v, g) = face_jumps(&t, &mut r, 3);
                assert!(v < 1e-12, "{nd}-D value jump {v}");
                for (j, gj) in g.iter().enumerate() {
                    assert!(*gj < 1e-10, "{nd}-D {sl:?}: d/dx{j} relative jump {gj}");
                }
            }
        }
    }
}

#[test]
fn draper_is_c0_but_its_first_axis_derivative_jumps() {
    let mut r = rng(8);
    for nd in [2, 3] {
        let axes = random_axes(&mut r, nd, 4, 6);
        let vals = random_values(&mut r, &axes);
        let t = table(&axes, vals, Scheme::Draper, Slopes::Draper);
        let (v, g) = face_jumps(&t, &mut r, 3);
        assert!(v < 1e-12, "Draper value jump {v}");
        assert!(
            g[0] > 1e-3,
            "expected a derivative jump along axis 0, got {}",
            g[0]
        );
        // the last axis' derivative is continuous
        assert!(g[nd - 1] < 1e-10, "last-axis jump {}", g[nd - 1]);
    }
}

const AERO: &str = include_str!("../../../data/examples/winged_cone_aero_basic.csv");

#[test]
fn draper_jump_on_the_winged_cone_aero_table() {
    let set = TableSet::from_csv_str(AERO, "winged_cone_aero_basic.csv").unwrap();
    for var in ["cl", "cd", "cm"] {
        let d = set
            .table(var, TableOptions::scheme(Scheme::Draper))
            .unwrap();
        let t = set
            .table(var, TableOptions::scheme(Scheme::TensorHermite))
            .unwrap();
        let jd = face_derivative_jumps(&d, 4);
        let jt = face_derivative_jumps(&t, 4);
        for (a, b) in jd.iter().zip(&jt) {
            println!(
                "{var}: d/d{} jump across {} faces: Draper max {:.3e} ({:.1}% of max |d/d{}|, median {:.2}%) at {:?} (left {:.4e}, right {:.4e}); tensor max {:.1e} ({:.1e} rel)",
                set.axis_names()[a.axis],
                set.axis_names()[a.axis],
                a.max_abs,
                100.0 * a.max_rel,
                set.axis_names()[a.axis],
                100.0 * a.median_rel,
                a.at,
                a.left,
                a.right,
                b.max_abs,
                b.max_rel
            );
            assert!(b.max_rel < 1e-10, "tensor jump {}", b.max_rel);
        }
        // Draper: d/dmach jumps across Mach faces; d/dalpha (last axis) does not.
        assert!(jd[0].max_rel > 1e-3, "{var}: {:?}", jd[0]);
        assert!(jd[1].max_rel < 1e-10, "{var}: {:?}", jd[1]);
    }
}
