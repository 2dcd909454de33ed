//! Data diagnostics: where the second divided difference of a table jumps
//! most between neighbouring grid intervals. The seed (section V.C.2.b)
//! found unmodelled propulsion-mode changes (Mach 3.5, Mach 6-8) as such
//! jumps, which a spline can smooth but not model.

use crate::axis::Axis;

/// One large change of curvature along an axis.
#[derive(Debug, Clone, PartialEq)]
pub struct CurvatureJump {
    /// Axis along which the second difference is taken.
    pub axis: usize,
    /// Grid interval `[points[interval], points[interval + 1]]` of that axis
    /// whose two end-node second differences differ by `jump`.
    pub interval: usize,
    /// Node indices of the other axes (entry `axis` is unused, 0).
    pub at: Vec<usize>,
    /// `|D2[i+1] - D2[i]|`, with `D2[i] = 2 (s[i] - s[i-1]) / (x[i+1] - x[i-1])`
    /// the second divided difference at interior node `i` (`s` = interval secants).
    pub jump: f64,
    /// `jump` divided by the largest `|D2|` along the same axis over the whole
    /// table (0 when the table is linear along that axis).
    pub relative: f64,
}

/// The `top` largest second-difference jumps of the row-major `values` on
/// `axes`, over every axis and grid line, largest first. Axes with fewer
/// than 4 points (no two interior nodes) contribute nothing.
pub fn curvature_jumps(axes: &[Axis], values: &[f64], top: usize) -> Vec<CurvatureJump> {
    let nd = axes.len();
    let dims: Vec<usize> = axes.iter().map(Axis::len).collect();
    let mut found: Vec<CurvatureJump> = Vec::new();
    for k in 0..nd {
        let n = dims[k];
        if n < 4 {
            continue;
        }
        let x = axes[k].points();
        let stride: usize = dims[k + 1..].iter().product();
        let outer: usize = dims[..k].iter().product();
        let mut d2 = vec![0.0; n];
        let mut local: Vec<CurvatureJump> = Vec::new();
        let mut max_d2: f64 = 0.0;
        for o in 0..outer {
            for inner in 0..stride {
                let start = o * n * stride + inner;
                let f = |i: usize| values[start + i * stride];
                for i in 1..n - 1 {
                    let s0 = (f(i) - f(i - 1)) / (x[i] - x[i - 1]);
                    let s1 = (f(i + 1) - f(i)) / (x[i + 1] - x[i]);
                    d2[i] = 2.0 * (s1 - s0) / (x[i + 1] - x[i - 1]);
                    max_d2 = max_d2.max(d2[i].abs());
                }
                // Node indices of this line.
                let mut at = vec![0usize; nd];
                let mut rem = start;
                for j in (0..nd).rev() {
                    at[j] = rem % dims[j];
                    rem /= dims[j];
                }
                at[k] = 0;
                for i in 1..n - 2 {
                    local.push(CurvatureJump {
                        axis: k,
                        interval: i,
                        at: at.clone(),
                        jump: (d2[i + 1] - d2[i]).abs(),
                        relative: 0.0,
                    });
                }
            }
        }
        for j in &mut local {
            j.relative = if max_d2 > 0.0 { j.jump / max_d2 } else { 0.0 };
        }
        found.extend(local);
    }
    found.sort_by(|a, b| b.jump.total_cmp(&a.jump));
    found.truncate(top);
    found
}

/// Largest jump of a derivative across interior cell faces, found by
/// [`face_derivative_jumps`].
#[derive(Debug, Clone, PartialEq)]
pub struct FaceJump {
    /// The axis normal to the face, which is also the derivative's axis.
    pub axis: usize,
    /// `|df/dx_axis (right of face) - df/dx_axis (left of face)|`, the largest found.
    pub max_abs: f64,
    /// `max_abs` over the largest `|df/dx_axis|` seen on that axis' faces.
    pub max_rel: f64,
    /// The point (table order) where `max_abs` occurs.
    pub at: Vec<f64>,
    /// `df/dx_axis` just below the face at `at`.
    pub left: f64,
    /// `df/dx_axis` at (just above) the face at `at`.
    pub right: f64,
    /// Median over the sampled face points of the jump over the same scale.
    pub median_rel: f64,
}

/// Sample the derivative along each axis `k` on both sides of every
/// interior face normal to `k` (at `samples` evenly spaced interior points
/// per cell edge of each other axis, `samples >= 1`), and return the
/// largest jump per axis. The left side is evaluated one ulp below the
/// node, the right side at the node. For [`crate::Scheme::TensorHermite`]
/// the jumps are rounding-level; for [`crate::Scheme::Draper`] the
/// derivative along every axis but the last jumps (its node slopes of the
/// later axes are interpolated linearly, so their slope changes from cell
/// to cell).
pub fn face_derivative_jumps(table: &crate::Table, samples: usize) -> Vec<FaceJump> {
    let nd = table.ndim();
    let samples = samples.max(1);
    let mut out = Vec::with_capacity(nd);
    let mut g = [0.0; crate::MAX_DIMS];
    for k in 0..nd {
        let ak = table.axis(k).points();
        // Coordinates of the other axes: `samples` points inside each cell.
        let others: Vec<Vec<f64>> = (0..nd)
            .map(|j| {
                let p = table.axis(j).points();
                let mut v = Vec::new();
                for c in 0..p.len() - 1 {
                    for s in 0..samples {
                        let t = (s as f64 + 0.5) / samples as f64;
                        v.push(p[c] + t * (p[c + 1] - p[c]));
                    }
                }
                v
            })
            .collect();
        let mut jumps: Vec<(f64, Vec<f64>, f64, f64)> = Vec::new();
        let mut scale: f64 = 0.0;
        let count: usize = (0..nd)
            .filter(|&j| j != k)
            .map(|j| others[j].len())
            .product();
        for node in 1..ak.len() - 1 {
            for mut idx in 0..count {
                let mut x = vec![0.0; nd];
                for j in (0..nd).rev() {
                    if j == k {
                        continue;
                    }
                    let n = others[j].len();
                    x[j] = others[j][idx % n];
                    idx /= n;
                }
                x[k] = ak[node];
                let right = match table.eval_grad(&x, &mut g) {
                    Ok(_) => g[k],
                    Err(_) => continue,
                };
                x[k] = f64::from_bits(if ak[node] > 0.0 {
                    ak[node].to_bits() - 1
                } else if ak[node] < 0.0 {
                    ak[node].to_bits() + 1
                } else {
                    (-f64::MIN_POSITIVE).to_bits()
                });
                let left = match table.eval_grad(&x, &mut g) {
                    Ok(_) => g[k],
                    Err(_) => continue,
                };
                x[k] = ak[node];
                scale = scale.max(left.abs()).max(right.abs());
                jumps.push(((right - left).abs(), x, left, right));
            }
        }
        if jumps.is_empty() {
            continue;
        }
        let (max_abs, at, left, right) = jumps
            .iter()
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .cloned()
            .unwrap_or((0.0, vec![], 0.0, 0.0));
        let mut rels: Vec<f64> = jumps
            .iter()
            .map(|(j, ..)| if scale > 0.0 { j / scale } else { 0.0 })
            .collect();
        rels.sort_by(f64::total_cmp);
        out.push(FaceJump {
            axis: k,
            max_abs,
            max_rel: if scale > 0.0 { max_abs / scale } else { 0.0 },
            at,
            left,
            right,
            median_rel: rels[rels.len() / 2],
        });
    }
    out
}
