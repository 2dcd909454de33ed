//! One grid axis: a name and strictly increasing breakpoints, with an O(1)
//! cell lookup when the spacing is uniform and, otherwise, an O(1) start
//! from 4(n-1) equal-width buckets followed by a short forward scan
//! (optionally hinted).

use crate::error::{BuildFault, TableError};

/// Relative tolerance (of the mean spacing) under which an axis counts as uniform.
const UNIFORM_RTOL: f64 = 1e-9;

/// A named, strictly increasing axis of at least two breakpoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    name: String,
    points: Vec<f64>,
    /// `Some(1/h)` when the spacing is uniform to [`UNIFORM_RTOL`].
    inv_h: Option<f64>,
    /// `1 / (points[i+1] - points[i])` for every cell.
    inv_steps: Vec<f64>,
    /// Non-uniform axes: the cell holding the left end of each of
    /// `buckets.len()` equal-width buckets over `[lo, hi]`, for an O(1)
    /// start of the search (then a short forward scan).
    buckets: Vec<u32>,
    /// `buckets.len() / (hi - lo)`.
    bucket_scale: f64,
    /// Index of the last cell, `len - 2`, as `f64` (for the uniform lookup).
    last_f: f64,
}

impl Axis {
    /// Build an axis. Fails unless there are at least 2 points, all finite
    /// and strictly increasing.
    ///
    /// ```
    /// let mach = hsv_tables::Axis::new("mach", vec![0.3, 0.7, 0.9, 1.5]).unwrap();
    /// assert!(!mach.is_uniform());
    /// assert!(hsv_tables::Axis::new("m", vec![1.0, 1.0]).is_err());
    /// ```
    pub fn new(name: &str, points: Vec<f64>) -> Result<Axis, TableError> {
        let err = |fault| TableError::Build {
            table: name.to_string(),
            fault,
        };
        if points.len() < 2 {
            return Err(err(BuildFault::TooFewPoints {
                axis: name.to_string(),
                count: points.len(),
            }));
        }
        for (i, &p) in points.iter().enumerate() {
            if !p.is_finite() {
                return Err(err(BuildFault::NonFinite {
                    what: format!("axis `{name}`"),
                    index: i,
                    value: p,
                }));
            }
            if i > 0 && p <= points[i - 1] {
                return Err(err(BuildFault::NonIncreasing {
                    axis: name.to_string(),
                    index: i,
                    prev: points[i - 1],
                    value: p,
                }));
            }
        }
        let n = points.len();
        let lo = points[0];
        let hi = points[n - 1];
        let h = (hi - lo) / (n - 1) as f64;
        // (the O(1) lookups convert through i32: longer axes use bisection)
        let short = 4 * (n - 1) < i32::MAX as usize;
        let uniform = short
            && h > 0.0
            && points
                .iter()
                .enumerate()
                .all(|(i, &p)| (p - (lo + i as f64 * h)).abs() <= UNIFORM_RTOL * h);
        let inv_h = if uniform && h.is_finite() && (1.0 / h).is_finite() {
            Some(1.0 / h)
        } else {
            None
        };
        let inv_steps = points.windows(2).map(|w| 1.0 / (w[1] - w[0])).collect();
        let (buckets, bucket_scale) = if inv_h.is_none() && short {
            let nb = 4 * (n - 1);
            let scale = nb as f64 / (hi - lo);
            let mut b = Vec::with_capacity(nb);
            let mut cell = 0usize;
            for j in 0..nb {
                let left = lo + j as f64 / scale;
                while cell < n - 2 && left >= points[cell + 1] {
                    cell += 1;
                }
                b.push(cell as u32);
            }
            if scale.is_finite() {
                (b, scale)
            } else {
                (Vec::new(), 0.0)
            }
        } else {
            (Vec::new(), 0.0)
        };
        Ok(Axis {
            name: name.to_string(),
            points,
            inv_h,
            inv_steps,
            buckets,
            bucket_scale,
            last_f: (n - 2) as f64,
        })
    }

    /// The axis name (with its unit, e.g. `alpha_deg`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The breakpoints, strictly increasing.
    pub fn points(&self) -> &[f64] {
        &self.points
    }

    /// Number of breakpoints (at least 2).
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Always false: an axis has at least two points.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Lowest breakpoint.
    pub fn lo(&self) -> f64 {
        self.points[0]
    }

    /// Highest breakpoint.
    pub fn hi(&self) -> f64 {
        self.points[self.points.len() - 1]
    }

    /// True when the spacing is uniform (to 1e-9 of the spacing); such axes
    /// get an O(1) cell lookup.
    pub fn is_uniform(&self) -> bool {
        self.inv_h.is_some()
    }

    /// The cell of `x` (hinted or not) with its end nodes and `1 / width`:
    /// `(i, p[i], p[i+1], 1 / (p[i+1] - p[i]))`, the kernels' hot path.
    #[inline(always)]
    pub(crate) fn locate(&self, x: f64, hint: Option<usize>) -> (usize, f64, f64, f64) {
        let i = match hint {
            Some(h) => self.cell_hinted(x, h),
            None => self.cell(x),
        };
        debug_assert!(i + 1 < self.points.len());
        // SAFETY: `cell` and `cell_hinted` return a cell index in
        // `0..=len-2` on every path (clamped, scanned below `last`, or a
        // partition point of `p[1..=len-2]`), and `points` has `len`
        // entries, `inv_steps` `len - 1`.
        unsafe {
            (
                i,
                *self.points.get_unchecked(i),
                *self.points.get_unchecked(i + 1),
                *self.inv_steps.get_unchecked(i),
            )
        }
    }

    /// Index `i` of the cell `[p[i], p[i+1]]` holding `x`, in `0..len-1`.
    /// `x` below the axis gives 0, above gives the last cell; a node `p[i]`
    /// (except the last) belongs to cell `i`. O(1) on uniform axes; on
    /// non-uniform ones a bucket lookup and a scan over the nodes inside the
    /// bucket (tested equal to bisection).
    #[inline(always)]
    pub fn cell(&self, x: f64) -> usize {
        let p = &self.points[..];
        let last = p.len() - 2;
        match self.inv_h {
            Some(inv_h) => {
                // Clamped in floating point first (NaN gives 0), so the
                // conversion needs no saturation fix-ups.
                // `max` and `min` return the non-NaN operand, so `f` is a
                // finite number in [0, last] for every x (NaN gives 0).
                let f = ((x - p[0]) * inv_h).max(0.0).min(self.last_f);
                // SAFETY: `f` is finite and in [0, last], last < 2^31 (an
                // axis that long would not fit in memory as a table).
                let mut i = unsafe { f.to_int_unchecked::<i32>() } as usize;
                debug_assert!(i <= last);
                // One-step fix-up makes the result exact despite rounding.
                // SAFETY: i <= last = len - 2, so i and i + 1 index `p`.
                unsafe {
                    if i > 0 && x < *p.get_unchecked(i) {
                        i -= 1;
                    } else if i < last && x >= *p.get_unchecked(i + 1) {
                        i += 1;
                    }
                }
                i
            }
            None if !self.buckets.is_empty() => {
                let nb = self.buckets.len();
                // finite and in [0, nb - 1] for every x (NaN gives 0)
                let f = ((x - p[0]) * self.bucket_scale)
                    .max(0.0)
                    .min((nb - 1) as f64);
                // A bucket's start cell may be one too high only through
                // rounding of its left end: step back, then scan forward.
                // SAFETY: `f` is finite and in [0, nb - 1] (nb < 2^31 for
                // any table that fits in memory), so the bucket index is in
                // range; bucket entries are cells (<= last) and the scan
                // stays at or below `last`, so `p[i]` and `p[i + 1]` exist.
                unsafe {
                    let b = f.to_int_unchecked::<i32>() as usize;
                    let mut i = *self.buckets.get_unchecked(b) as usize;
                    debug_assert!(i <= last);
                    if i > 0 && x < *p.get_unchecked(i) {
                        i -= 1;
                    }
                    while i < last && x >= *p.get_unchecked(i + 1) {
                        i += 1;
                    }
                    i
                }
            }
            None => p[1..=last].partition_point(|&v| v <= x),
        }
    }

    /// As [`Axis::cell`], but on an axis searched by bisection (one too
    /// long for the O(1) lookups) first tries the cell `hint` and its right
    /// neighbour (cheap for ordered sweeps such as a trajectory). Uniform
    /// and bucketed axes ignore the hint: their O(1) search is cheaper than
    /// testing it, and does not mispredict on points in random order.
    #[inline(always)]
    pub fn cell_hinted(&self, x: f64, hint: usize) -> usize {
        let p = &self.points[..];
        let last = p.len() - 2;
        if self.inv_h.is_none() && self.buckets.is_empty() && hint <= last {
            let in_cell = |i: usize| (i == 0 || x >= p[i]) && (i == last || x < p[i + 1]);
            if in_cell(hint) {
                return hint;
            }
            if hint < last && in_cell(hint + 1) {
                return hint + 1;
            }
        }
        self.cell(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_and_bisection_agree() {
        let u = Axis::new("u", (0..11).map(|i| i as f64 * 0.1).collect()).unwrap();
        let mut pts: Vec<f64> = (0..11).map(|i| i as f64 * 0.1).collect();
        pts[5] += 1e-3;
        let v = Axis::new("v", pts).unwrap();
        assert!(u.is_uniform());
        assert!(!v.is_uniform());
        for k in -20..140 {
            let x = k as f64 * 0.00777;
            let iu = u.cell(x);
            let p = u.points();
            assert!(iu <= 9);
            assert!(x < p[0] || x >= p[iu], "x={x} iu={iu}");
            assert!(x > p[10] || iu == 9 || x < p[iu + 1]);
            let iv = v.cell(x);
            assert_eq!(v.cell_hinted(x, 3), iv);
            let q = v.points();
            assert!(x < q[0] || x >= q[iv]);
            assert!(iv == 9 || x < q[iv + 1]);
        }
        for (i, &p) in u.points().iter().enumerate().take(10) {
            assert_eq!(u.cell(p), i);
        }
        assert_eq!(u.cell(f64::NAN), 0);
    }

    #[test]
    fn bucket_search_equals_bisection() {
        // strongly non-uniform, like the winged-cone Mach grid, plus a cluster
        let pts = vec![
            0.3, 0.7, 0.9, 1.5, 2.5, 4.0, 6.0, 10.0, 15.0, 20.0, 20.0001, 20.0002, 24.2,
        ];
        let a = Axis::new("mach", pts.clone()).unwrap();
        assert!(!a.buckets.is_empty());
        let last = pts.len() - 2;
        let mut xs: Vec<f64> = (0..20000).map(|k| -1.0 + k as f64 * 0.00131).collect();
        xs.extend(pts.iter().copied());
        xs.extend(pts.iter().map(|&p| f64::from_bits(p.to_bits() - 1)));
        for x in xs {
            let want = pts[1..=last].partition_point(|&v| v <= x);
            assert_eq!(a.cell(x), want, "x = {x}");
            assert_eq!(a.cell_hinted(x, 4), want);
        }
    }
}
