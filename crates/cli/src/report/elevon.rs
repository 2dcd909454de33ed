//! Elevon trim and remaining control authority (seed V.C.2.c: "between
//! Mach 10 and 15 the elevon trim angle exceeds 16 deg ... leaving less
//! than 4 deg authority for active control").
//!
//! On the 7-state legs `elevon_deg` is the trim deflection; on the 9-state
//! full trajectory it is the flown deflection (a state, behind the actuator
//! lag), and the pitch loop's command `elevon_command_deg` is reported
//! against the same limits ([`ElevonCommand`]).

use serde::Serialize;

use super::ranges::time_fraction;
use super::series::{Extreme, Grid, Segment};

/// One row of the trim history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrimSample {
    /// Time, s.
    pub time_s: f64,
    /// Mach.
    pub mach: f64,
    /// Trim elevon deflection, deg (trailing edge up positive).
    pub elevon_deg: f64,
    /// Remaining authority, deg: `min(delta_e_max - delta_e, delta_e - delta_e_min)`.
    pub authority_deg: f64,
}

/// Where the trim deflection changes sign (the trim moment reverses).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Reversal {
    /// Time, s (linear interpolation between the two samples).
    pub time_s: f64,
    /// Mach (linear interpolation).
    pub mach: f64,
    /// `up` (negative to positive) or `down`.
    pub direction: &'static str,
}

/// The commanded deflection against the limits (9-state histories with an
/// `elevon_command_deg` channel: the pitch loop's `delta_c`, Eq V.38's
/// command before the actuator lag).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ElevonCommand {
    /// Largest commanded deflection, deg.
    pub max_deg: Extreme,
    /// Smallest (most negative) commanded deflection, deg.
    pub min_deg: Extreme,
    /// Least authority left by the command, deg (negative: beyond a limit).
    pub min_authority_deg: Extreme,
    /// Share of the time with the command beyond a limit.
    pub beyond_limit_time_fraction: f64,
    /// Ranges with the command beyond a limit (`worst` = the command farthest out, deg).
    pub saturated: Vec<Segment>,
    /// Largest |command - flown deflection|, deg (signed): the actuator lag's error.
    pub lag_error_peak_deg: Extreme,
}

/// The elevon section of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ElevonReport {
    /// `trim` (the 7-state models' trim deflection) or `flown` (the
    /// 9-state model's elevon state).
    pub kind: &'static str,
    /// Lowest deflection of the vehicle's limits, deg.
    pub delta_e_min_deg: f64,
    /// Highest deflection of the vehicle's limits, deg.
    pub delta_e_max_deg: f64,
    /// Authority threshold of the low-authority ranges, deg.
    pub threshold_deg: f64,
    /// Largest deflection.
    pub max_deg: Extreme,
    /// Smallest (most negative) deflection.
    pub min_deg: Extreme,
    /// Least remaining authority, deg (negative: beyond a limit).
    pub min_authority_deg: Extreme,
    /// Share of the leg's time with authority below the threshold.
    pub low_authority_time_fraction: f64,
    /// Ranges with authority below the threshold (`worst` = least authority, deg).
    pub low_authority: Vec<Segment>,
    /// Ranges beyond a deflection limit (`worst` = the deflection farthest out, deg).
    pub saturated: Vec<Segment>,
    /// Sign changes of the trim deflection.
    pub reversals: Vec<Reversal>,
    /// Largest |d delta_e / dt| of the deflection, deg/s (signed; second-order
    /// differences on the sample grid): the actuator rate the history needs.
    pub rate_peak_deg_s: Option<Extreme>,
    /// The commanded deflection (when the history has `elevon_command_deg`).
    pub command: Option<ElevonCommand>,
    /// The trim history at evenly spaced times (first and last sample included).
    pub history: Vec<TrimSample>,
}

/// Authority left at deflection `de` within `[lo, hi]`, deg.
pub fn authority(de: f64, lo: f64, hi: f64) -> f64 {
    (hi - de).min(de - lo)
}

/// The elevon section from the deflection `de` (deg; `flown`: a state of
/// the 9-state model, else the trim) and the command `cmd` (deg) on the grid.
#[allow(clippy::too_many_arguments)]
pub(crate) fn elevon(
    g: &Grid<'_>,
    de: &[f64],
    flown: bool,
    cmd: Option<&[f64]>,
    limits_deg: (f64, f64),
    threshold_deg: f64,
    rows: usize,
) -> Option<ElevonReport> {
    let (lo, hi) = limits_deg;
    let command = match cmd {
        None => None,
        Some(c) => {
            let out: Vec<bool> = c.iter().map(|&d| d < lo || d > hi).collect();
            let auth: Vec<f64> = c.iter().map(|&d| authority(d, lo, hi)).collect();
            let lag: Vec<f64> = c.iter().zip(de).map(|(a, b)| a - b).collect();
            Some(ElevonCommand {
                max_deg: g.extreme(c, true)?,
                min_deg: g.extreme(c, false)?,
                min_authority_deg: g.extreme(&auth, false)?,
                beyond_limit_time_fraction: time_fraction(g.time_s, &out),
                saturated: {
                    let inside: Vec<f64> = c.iter().map(|&d| (d - lo).min(hi - d)).collect();
                    g.segments_by(&out, &inside, c)
                },
                lag_error_peak_deg: g.peak_abs(&lag)?,
            })
        }
    };
    let auth: Vec<f64> = de.iter().map(|&d| authority(d, lo, hi)).collect();
    let low: Vec<bool> = auth.iter().map(|&a| a < threshold_deg).collect();
    let out: Vec<bool> = de.iter().map(|&d| d < lo || d > hi).collect();
    let t = g.time_s;
    let n = t.len();
    let duration = t[n - 1] - t[0];
    let mut reversals = Vec::new();
    for k in 1..n {
        let (a, b) = (de[k - 1], de[k]);
        if a.is_finite() && b.is_finite() && (a < 0.0) != (b < 0.0) && a != b {
            let f = -a / (b - a);
            reversals.push(Reversal {
                time_s: t[k - 1] + f * (t[k] - t[k - 1]),
                mach: g.mach[k - 1] + f * (g.mach[k] - g.mach[k - 1]),
                direction: if b > a { "up" } else { "down" },
            });
        }
    }
    let rows = rows.max(2);
    let mut history: Vec<TrimSample> = Vec::with_capacity(rows);
    for r in 0..rows {
        let target = t[0] + duration * r as f64 / (rows - 1) as f64;
        let k = (0..n)
            .min_by(|&a, &b| (t[a] - target).abs().total_cmp(&(t[b] - target).abs()))
            .unwrap_or(0);
        if history.last().is_some_and(|h| h.time_s == t[k]) {
            continue;
        }
        history.push(TrimSample {
            time_s: t[k],
            mach: g.mach[k],
            elevon_deg: de[k],
            authority_deg: auth[k],
        });
    }
    Some(ElevonReport {
        kind: if flown { "flown" } else { "trim" },
        delta_e_min_deg: lo,
        delta_e_max_deg: hi,
        threshold_deg,
        max_deg: g.extreme(de, true)?,
        min_deg: g.extreme(de, false)?,
        min_authority_deg: g.extreme(&auth, false)?,
        low_authority_time_fraction: time_fraction(t, &low),
        low_authority: g.segments(&low, &auth, true),
        saturated: {
            // worst = farthest beyond a limit, reported as the deflection
            let inside: Vec<f64> = de.iter().map(|&d| (d - lo).min(hi - d)).collect();
            g.segments_by(&out, &inside, de)
        },
        reversals,
        rate_peak_deg_s: g.peak_abs(&g.derivative(de)),
        command,
        history,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn authority_is_the_distance_to_the_nearer_limit() {
        assert_eq!(authority(17.0, -20.0, 20.0), 3.0);
        assert_eq!(authority(-12.0, -20.0, 20.0), 8.0);
        assert_eq!(authority(22.0, -20.0, 20.0), -2.0);
    }
}
