//! Helpers over one history's sampled channels: the strictly increasing
//! time grid, numerical time derivatives, extremes and contiguous runs
//! ("segments") of samples that satisfy a condition.

use serde::Serialize;

/// A value with where it occurs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Extreme {
    /// The value, in the unit the field's name gives.
    pub value: f64,
    /// Time of the sample, s.
    pub time_s: f64,
    /// Mach at the sample.
    pub mach: f64,
}

/// A contiguous run of samples (a range of the flight) that satisfy a
/// condition, with its time, Mach and altitude ranges and the worst value
/// inside it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Segment {
    /// First and last sample times, s.
    pub time_s: [f64; 2],
    /// Lowest and highest Mach inside the run.
    pub mach: [f64; 2],
    /// Lowest and highest altitude inside the run, ft (NaN when the
    /// history has no `altitude_ft`).
    pub altitude_ft: [f64; 2],
    /// The most extreme value of the tested quantity inside the run (its
    /// unit is the unit of the quantity the segment belongs to).
    pub worst: Extreme,
    /// Samples in the run.
    pub samples: usize,
}

/// The channels every section reads, sampled on the history's grid.
pub(crate) struct Grid<'a> {
    pub time_s: &'a [f64],
    pub mach: Vec<f64>,
    pub altitude_ft: Option<Vec<f64>>,
}

impl Grid<'_> {
    /// `Extreme` of sample `i` with value `v`.
    pub fn at(&self, i: usize, v: f64) -> Extreme {
        Extreme {
            value: v,
            time_s: self.time_s[i],
            mach: self.mach[i],
        }
    }

    /// Largest (`largest = true`) or smallest finite value of `v`, where it
    /// occurs; `None` when no value is finite.
    pub fn extreme(&self, v: &[f64], largest: bool) -> Option<Extreme> {
        arg_extreme(v, 0, v.len(), largest).map(|i| self.at(i, v[i]))
    }

    /// Largest |v| (signed value kept), where it occurs.
    pub fn peak_abs(&self, v: &[f64]) -> Option<Extreme> {
        let a: Vec<f64> = v.iter().map(|x| x.abs()).collect();
        arg_extreme(&a, 0, a.len(), true).map(|i| self.at(i, v[i]))
    }

    /// Contiguous runs of samples where `inside[i]` holds; the worst value
    /// of `v` in each run is its minimum (`worst_low`) or maximum.
    pub fn segments(&self, inside: &[bool], v: &[f64], worst_low: bool) -> Vec<Segment> {
        let key: Vec<f64> = if worst_low {
            v.to_vec()
        } else {
            v.iter().map(|x| -x).collect()
        };
        self.segments_by(inside, &key, v)
    }

    /// As [`Grid::segments`], the worst sample of a run being the one with
    /// the smallest `key`, reported with its value of `v`.
    pub fn segments_by(&self, inside: &[bool], key: &[f64], v: &[f64]) -> Vec<Segment> {
        let mut out = Vec::new();
        let n = inside.len();
        let mut i = 0;
        while i < n {
            if !inside[i] {
                i += 1;
                continue;
            }
            let start = i;
            while i < n && inside[i] {
                i += 1;
            }
            out.push(self.segment(start, i, key, v));
        }
        out
    }

    fn segment(&self, a: usize, b: usize, key: &[f64], v: &[f64]) -> Segment {
        let range = |x: &[f64]| {
            x[a..b]
                .iter()
                .filter(|v| v.is_finite())
                .fold([f64::INFINITY, f64::NEG_INFINITY], |r, &v| {
                    [r[0].min(v), r[1].max(v)]
                })
        };
        let k = arg_extreme(key, a, b, false).unwrap_or(a);
        Segment {
            time_s: [self.time_s[a], self.time_s[b - 1]],
            mach: range(&self.mach),
            altitude_ft: self.altitude_ft.as_deref().map_or([f64::NAN; 2], range),
            worst: self.at(k, v[k]),
            samples: b - a,
        }
    }

    /// Time derivative of `v` at every sample, by the second-order
    /// three-point formula on the non-uniform grid (one-sided at the ends);
    /// samples that repeat a time (the two sides of a switch) take the
    /// one-sided difference on their own side. NaN where fewer than two
    /// distinct times are available.
    pub fn derivative(&self, v: &[f64]) -> Vec<f64> {
        let t = self.time_s;
        let n = t.len();
        let mut d = vec![f64::NAN; n];
        for i in 0..n {
            let prev = (i > 0 && t[i - 1] < t[i]).then(|| i - 1);
            let next = (i + 1 < n && t[i + 1] > t[i]).then_some(i + 1);
            d[i] = match (prev, next) {
                (Some(p), Some(q)) => {
                    let h0 = t[i] - t[p];
                    let h1 = t[q] - t[i];
                    // second-order non-uniform central difference
                    (h0 * h0 * (v[q] - v[i]) + h1 * h1 * (v[i] - v[p])) / (h0 * h1 * (h0 + h1))
                }
                (Some(p), None) => (v[i] - v[p]) / (t[i] - t[p]),
                (None, Some(q)) => (v[q] - v[i]) / (t[q] - t[i]),
                (None, None) => f64::NAN,
            };
        }
        d
    }
}

/// Index in `a..b` of the largest (`largest`) or smallest finite value of `v`.
fn arg_extreme(v: &[f64], a: usize, b: usize, largest: bool) -> Option<usize> {
    let mut best: Option<usize> = None;
    for i in a..b {
        if !v[i].is_finite() {
            continue;
        }
        if best.is_none_or(|k| (largest && v[i] > v[k]) || (!largest && v[i] < v[k])) {
            best = Some(i);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(t: &[f64]) -> Grid<'_> {
        Grid {
            time_s: t,
            mach: t.iter().map(|x| 1.0 + x).collect(),
            altitude_ft: None,
        }
    }

    #[test]
    fn derivative_is_exact_for_quadratics_on_uneven_grids() {
        let t = [0.0, 0.3, 1.0, 1.1, 2.5, 4.0];
        let g = grid(&t);
        let v: Vec<f64> = t.iter().map(|x| 3.0 * x * x - x + 2.0).collect();
        let d = g.derivative(&v);
        for i in 1..t.len() - 1 {
            assert!((d[i] - (6.0 * t[i] - 1.0)).abs() < 1e-12, "{i}: {}", d[i]);
        }
    }

    #[test]
    fn segments_are_maximal_runs() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let g = grid(&t);
        let v = [0.0, -1.0, -3.0, 0.0, -2.0, 0.0];
        let inside: Vec<bool> = v.iter().map(|&x| x < 0.0).collect();
        let s = g.segments(&inside, &v, true);
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].time_s, [1.0, 2.0]);
        assert_eq!(s[0].mach, [2.0, 3.0]);
        assert_eq!(s[0].worst.value, -3.0);
        assert_eq!(s[0].samples, 2);
        assert_eq!(s[1].time_s, [4.0, 4.0]);
    }
}
