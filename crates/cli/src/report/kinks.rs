//! Kinks and discontinuities of a channel (seed V.C.2.b): where the
//! second difference spikes above its local background, located by Mach
//! and traced to the vehicle-table breakpoints, the table coefficients and
//! the controls that change there.
//!
//! # Detector
//! On the samples with strictly increasing time (a repeated time, the two
//! sides of a switch, keeps its later sample), the slope change across
//! sample `i` at scale `k` (samples) is `d_i = s(i, i+k) - s(i-k, i)` with
//! `s(a, b) = (y_b - y_a) / (t_b - t_a)`. For a smooth channel `d_i ~ y''
//! (h_(i-k) + h_i) / 2` varies slowly along the samples; a kink (slope jump
//! `S`) gives `|d_i| = |S|` whatever the step, a step in the value two
//! spikes of opposite sign `k` samples apart. The score of sample `i` is
//! `|d_i|` over the median of `|d_(i+mk)|`, `3 <= |m| <= window` (the same
//! scale and phase, excluding the spike's own footprint). A kink is a local
//! maximum of the score (within `2k` samples) with score >= `factor` and
//! `|d_i|` >= 1 % of the channel's mean slope magnitude `(max y - min y) /
//! duration` (so that rounding noise in a flat channel is never reported).
//! The scales are [`SCALES`]: a change spread over a few samples (a
//! breakpoint region that a fine grid resolves) spikes at the coarser
//! scales. Detections of one feature at several scales (within `2k`
//! samples of the larger scale) are merged into the highest-scoring one.
//! Samples within `2k` of either end are not tested at scale `k` (the
//! one-sided background there is the initial transient itself).

use serde::Serialize;

use super::series::Grid;
use super::tables::TableAxis;

/// Sample distance (in units of the scale) within which spikes are merged
/// into one event.
const MERGE: usize = 2;
/// Detection scales: stencil half-widths in samples.
pub const SCALES: [usize; 4] = [1, 2, 4, 8];
/// Smallest slope change reported, as a share of the mean slope magnitude.
const MIN_REL: f64 = 0.01;

/// Slope changes `d` at scale `k` (one per kept sample, 0 where the
/// stencil does not fit) and scores of `y` on the kept samples `keep`
/// (indices into the history).
pub(crate) fn scores(
    t: &[f64],
    y: &[f64],
    keep: &[usize],
    window: usize,
    k: usize,
) -> (Vec<f64>, Vec<f64>) {
    let n = keep.len();
    let mut d = vec![0.0; n];
    if n <= 2 * k {
        return (d, vec![0.0; n]);
    }
    for j in k..n - k {
        let (a, b, c) = (keep[j - k], keep[j], keep[j + k]);
        let s0 = (y[b] - y[a]) / (t[b] - t[a]);
        let s1 = (y[c] - y[b]) / (t[c] - t[b]);
        d[j] = s1 - s0;
    }
    let mut score = vec![0.0; n];
    let mut buf = Vec::with_capacity(2 * window);
    for j in k..n - k {
        buf.clear();
        for m in MERGE + 1..=window {
            for p in [j.checked_sub(m * k), Some(j + m * k)]
                .into_iter()
                .flatten()
            {
                if p >= k && p < n - k && d[p].is_finite() {
                    buf.push(d[p].abs());
                }
            }
        }
        if buf.is_empty() || !d[j].is_finite() {
            continue;
        }
        buf.sort_by(f64::total_cmp);
        let m = buf.len() / 2;
        let med = if buf.len() % 2 == 0 {
            0.5 * (buf[m - 1] + buf[m])
        } else {
            buf[m]
        };
        score[j] = if med > 0.0 {
            d[j].abs() / med
        } else if d[j] != 0.0 {
            f64::INFINITY
        } else {
            0.0
        };
    }
    (d, score)
}

/// A Mach breakpoint near a kink.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MachBreakpoint {
    /// The breakpoint's Mach.
    pub mach: f64,
    /// Kink Mach minus breakpoint Mach.
    pub offset: f64,
    /// The tables whose Mach axis holds the breakpoint.
    pub tables: Vec<String>,
}

/// A breakpoint of a non-Mach axis (alpha, phi, delta_e) that the
/// trajectory crosses within 2 samples of the kink.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisCrossing {
    /// Axis name as in the table files.
    pub axis: String,
    /// The breakpoint crossed, in the axis's unit.
    pub breakpoint: f64,
    /// The tables (`vehicle.toml` keys) whose axis holds it.
    pub tables: Vec<String>,
}

/// One kink or step of a channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Kink {
    /// Time of the sample, s.
    pub time_s: f64,
    /// Mach at the sample.
    pub mach: f64,
    /// `kink` (one spike of the second difference: the slope jumps) or
    /// `step` (two neighbouring spikes of opposite sign and similar size:
    /// the value jumps).
    pub kind: String,
    /// Detection scale `k`: the stencil half-width in samples (see the module docs).
    pub scale_samples: usize,
    /// Slope change across the sample at that scale, `d_i = s(i, i+k) -
    /// s(i-k, i)`, in the channel's unit per s.
    pub slope_change_per_s: f64,
    /// `|d_i|` over its local background (see the module docs).
    pub score: f64,
    /// Mach breakpoints of any table within the tolerance
    /// (`max(mach_tolerance, half the Mach span of the samples within 2k of it)`).
    pub mach_breakpoints: Vec<MachBreakpoint>,
    /// The nearest Mach breakpoint of any table, whatever its distance.
    pub nearest_mach_breakpoint: Option<MachBreakpoint>,
    /// Breakpoints of the alpha, delta_e and phi axes crossed within `2k` samples.
    pub axis_crossings: Vec<AxisCrossing>,
    /// Table coefficients evaluated along the trajectory (`cl`, `cd`,
    /// `cm`, `cmq`, `ct_ft2`, `isp_s`) whose own score at the same scale
    /// reaches half the factor within `2k` samples: the table output that
    /// kinks with the channel.
    pub coefficients: Vec<String>,
    /// Flown controls (`alpha_deg`, `equivalence_ratio`) whose score is >=
    /// the factor at the same scale within `2k` samples (a control-driven kink).
    pub controls: Vec<String>,
    /// `table breakpoint` (a Mach breakpoint or axis crossing, controls
    /// smooth), `control` (controls kink, no breakpoint), `table breakpoint
    /// and control`, or `unexplained`.
    pub cause: String,
}

/// The kinks of one channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelKinks {
    /// Channel name (units in it).
    pub channel: String,
    /// Kinks in time order.
    pub kinks: Vec<Kink>,
}

/// Inputs of the detector shared by every channel.
pub(crate) struct Context<'a> {
    pub grid: &'a Grid<'a>,
    pub keep: Vec<usize>,
    pub axes: &'a [TableAxis],
    pub mach_breakpoints: Vec<(f64, Vec<String>)>,
    /// (name, values on the history grid) of the table coefficients along the trajectory.
    pub coefficients: Vec<(String, Vec<f64>)>,
    /// (name, values on the history grid) of the flown controls.
    pub controls: Vec<(String, Vec<f64>)>,
    /// (axis, values on the history grid in the axis's unit).
    pub axis_values: Vec<(usize, Vec<f64>)>,
    pub factor: f64,
    pub window: usize,
    pub mach_tolerance: f64,
}

/// A detection before tracing: kept-sample index, scale, score, slope change.
#[derive(Debug, Clone, Copy)]
struct Hit {
    j: usize,
    k: usize,
    score: f64,
}

impl Context<'_> {
    /// Whether `y` scores >= `level` within `MERGE k` samples of `j` at scale `k`.
    fn kinks_near(&self, y: &[f64], j: usize, k: usize, level: f64) -> bool {
        let (_, s) = scores(self.grid.time_s, y, &self.keep, self.window, k);
        let lo = j.saturating_sub(MERGE * k);
        let hi = (j + MERGE * k).min(s.len() - 1);
        s[lo..=hi].iter().any(|&v| v >= level)
    }

    /// Detect and trace the kinks of channel `y`.
    pub fn kinks(&self, name: &str, y: &[f64]) -> ChannelKinks {
        let t = self.grid.time_s;
        let keep = &self.keep;
        let n = keep.len();
        let finite = || keep.iter().map(|&i| y[i]).filter(|v| v.is_finite());
        let span =
            finite().fold(f64::NEG_INFINITY, f64::max) - finite().fold(f64::INFINITY, f64::min);
        let duration = t[keep[n - 1]] - t[keep[0]];
        let floor = MIN_REL * span / duration;
        let mut hits: Vec<Hit> = Vec::new();
        for k in SCALES {
            let margin = MERGE * k;
            if n < 2 * margin + 1 {
                break;
            }
            let (d, score) = scores(t, y, keep, self.window, k);
            for j in margin..n - margin {
                let s = score[j];
                if !(s >= self.factor && d[j].abs() >= floor) {
                    continue;
                }
                // a local maximum of the score within 2k samples (ties: the first)
                let (lo, hi) = (j - margin, j + margin);
                if (lo..=hi).any(|p| score[p] > s || (score[p] == s && p < j)) {
                    continue;
                }
                hits.push(Hit { j, k, score: s });
            }
        }
        // one feature seen at several scales: keep the highest score
        hits.sort_by(|a, b| b.score.total_cmp(&a.score).then(a.k.cmp(&b.k)));
        let mut kept: Vec<Hit> = Vec::new();
        for h in hits {
            if kept
                .iter()
                .all(|g| g.j.abs_diff(h.j) > MERGE * g.k.max(h.k))
            {
                kept.push(h);
            }
        }
        kept.sort_by_key(|h| h.j);
        let kinks = kept.into_iter().map(|h| self.trace(y, h)).collect();
        ChannelKinks {
            channel: name.to_string(),
            kinks,
        }
    }

    fn trace(&self, y: &[f64], hit: Hit) -> Kink {
        let Hit { j, k, score: s } = hit;
        let keep = &self.keep;
        let n = keep.len();
        let i = keep[j];
        let g = self.grid;
        let (d, score) = scores(g.time_s, y, keep, self.window, k);
        // step: the spike k samples away has the opposite sign and a similar size
        let step = [j.checked_sub(k), Some(j + k)]
            .into_iter()
            .flatten()
            .any(|p| {
                p < n
                    && score[p] >= 0.5 * self.factor
                    && d[p].signum() == -d[j].signum()
                    && d[p].abs() >= 0.5 * d[j].abs()
            });
        let lo = keep[j.saturating_sub(MERGE * k)];
        let hi = keep[(j + MERGE * k).min(n - 1)];
        let window_range = |v: &[f64]| {
            v[lo..=hi]
                .iter()
                .filter(|x| x.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                })
        };
        let (m_lo, m_hi) = window_range(&g.mach);
        let mach = g.mach[i];
        let tol = self.mach_tolerance.max(0.5 * (m_hi - m_lo));
        let bp = |&(m, ref tables): &(f64, Vec<String>)| MachBreakpoint {
            mach: m,
            offset: mach - m,
            tables: tables.clone(),
        };
        let mach_breakpoints: Vec<MachBreakpoint> = self
            .mach_breakpoints
            .iter()
            .filter(|(m, _)| (mach - m).abs() <= tol)
            .map(bp)
            .collect();
        let nearest_mach_breakpoint = self
            .mach_breakpoints
            .iter()
            .min_by(|a, b| (mach - a.0).abs().total_cmp(&(mach - b.0).abs()))
            .map(bp);
        let mut axis_crossings: Vec<AxisCrossing> = Vec::new();
        for (a, v) in &self.axis_values {
            let ax = &self.axes[*a];
            let (v_lo, v_hi) = window_range(v);
            for &p in &ax.points {
                // a breakpoint strictly inside the window's range is crossed
                if !(v_lo < p && p < v_hi) {
                    continue;
                }
                match axis_crossings
                    .iter_mut()
                    .find(|c| c.axis == ax.axis && c.breakpoint == p)
                {
                    Some(c) => c.tables.push(ax.table.clone()),
                    None => axis_crossings.push(AxisCrossing {
                        axis: ax.axis.clone(),
                        breakpoint: p,
                        tables: vec![ax.table.clone()],
                    }),
                }
            }
        }
        let coefficients: Vec<String> = self
            .coefficients
            .iter()
            .filter(|(_, v)| self.kinks_near(v, j, k, 0.5 * self.factor))
            .map(|(n, _)| n.clone())
            .collect();
        let controls: Vec<String> = self
            .controls
            .iter()
            .filter(|(_, v)| self.kinks_near(v, j, k, self.factor))
            .map(|(n, _)| n.clone())
            .collect();
        let table = !mach_breakpoints.is_empty() || !axis_crossings.is_empty();
        let cause = match (table, !controls.is_empty()) {
            (true, false) => "table breakpoint",
            (false, true) => "control",
            (true, true) => "table breakpoint and control",
            (false, false) => "unexplained",
        };
        Kink {
            time_s: g.time_s[i],
            mach,
            kind: if step { "step" } else { "kink" }.into(),
            scale_samples: k,
            slope_change_per_s: d[j],
            score: s,
            mach_breakpoints,
            nearest_mach_breakpoint,
            axis_crossings,
            coefficients,
            controls,
            cause: cause.into(),
        }
    }
}

/// Indices of the samples with strictly increasing time (of a repeated
/// time, the later sample).
pub(crate) fn increasing(t: &[f64]) -> Vec<usize> {
    let mut keep: Vec<usize> = Vec::with_capacity(t.len());
    for (i, &ti) in t.iter().enumerate() {
        match keep.last() {
            Some(&k) if t[k] == ti => *keep.last_mut().unwrap_or(&mut 0) = i,
            Some(&k) if t[k] > ti => {}
            _ => keep.push(i),
        }
    }
    keep
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_kink_scores_high_and_a_smooth_curve_does_not() {
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.5).collect();
        let keep: Vec<usize> = (0..100).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&x| 0.01 * x * x + 3.0 * (x - 20.0).max(0.0))
            .collect();
        let (d, s) = scores(&t, &y, &keep, 10, 1);
        let best = (0..100).max_by(|&a, &b| s[a].total_cmp(&s[b])).unwrap();
        assert_eq!(best, 40);
        // the slope jump plus the quadratic's slope change over one step (0.02 x 0.5)
        assert!((d[40] - 3.01).abs() < 1e-9);
        let smooth: Vec<f64> = t.iter().map(|&x| (0.1 * x).sin()).collect();
        let (_, s) = scores(&t, &smooth, &keep, 10, 1);
        assert!(s.iter().all(|&v| v < 3.0), "{s:?}");
    }

    #[test]
    fn repeated_times_keep_the_later_sample() {
        assert_eq!(
            increasing(&[0.0, 1.0, 1.0, 2.0, 1.5, 3.0]),
            vec![0, 2, 3, 5]
        );
    }
}
