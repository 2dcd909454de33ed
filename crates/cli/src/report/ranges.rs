//! Where the solution flies outside a table's range (or the atmosphere
//! model's altitude range): the vehicle tables then extrapolate by the
//! policy `vehicle.toml` declares for the axis (`clamp` or `linear`), and
//! the solution rests on data nobody measured.

use hsv_dynamics::atmosphere::{H_MAX_FT, H_MIN_FT};
use serde::Serialize;

use super::series::{Grid, Segment};
use super::tables::TableAxis;

/// Values within this share of the axis's scale beyond a bound count as
/// inside (unit-conversion rounding).
pub const RELATIVE_SLACK: f64 = 1e-9;

/// One axis bound left by the solution, with the tables sharing it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OutOfRange {
    /// Axis name as in the table files (`alpha_deg`, `mach`, ...), or
    /// `altitude_ft` for the atmosphere.
    pub axis: String,
    /// The history channel tested.
    pub channel: String,
    /// `below` or `above`.
    pub side: String,
    /// The bound left, in the axis's unit.
    pub bound: f64,
    /// Tables (`vehicle.toml` keys, or `atmosphere`) with this bound, and
    /// their extrapolation policy on the axis.
    pub tables: Vec<(String, String)>,
    /// Time share of the leg outside.
    pub time_fraction: f64,
    /// The ranges outside (`worst` = the value farthest out, in the axis's unit).
    pub segments: Vec<Segment>,
}

/// Time share of the samples flagged `inside` (trapezoidal).
pub(crate) fn time_fraction(t: &[f64], inside: &[bool]) -> f64 {
    let n = t.len();
    let duration = t[n - 1] - t[0];
    if duration <= 0.0 {
        return 0.0;
    }
    (1..n)
        .map(|k| 0.5 * (t[k] - t[k - 1]) * (inside[k] as u8 as f64 + inside[k - 1] as u8 as f64))
        .sum::<f64>()
        / duration
}

/// Out-of-range runs of every axis whose channel the history has
/// (`values(channel)` returns it), grouped by (axis, side, bound).
pub(crate) fn out_of_range(
    g: &Grid<'_>,
    axes: &[TableAxis],
    values: &dyn Fn(&str) -> Option<Vec<f64>>,
) -> Vec<OutOfRange> {
    let mut out: Vec<OutOfRange> = Vec::new();
    let mut tests: Vec<(String, String, f64, f64, String, String, f64)> = Vec::new();
    for a in axes {
        if let Some((ch, factor)) = a.channel {
            tests.push((
                a.axis.clone(),
                ch.to_string(),
                a.lo(),
                a.hi(),
                a.table.clone(),
                a.policy.clone(),
                factor,
            ));
        }
    }
    tests.push((
        "altitude_ft".into(),
        "altitude_ft".into(),
        H_MIN_FT,
        H_MAX_FT,
        "atmosphere".into(),
        "extrapolate".into(),
        1.0,
    ));
    for (axis, ch, lo, hi, table, policy, factor) in tests {
        let Some(v) = values(&ch) else { continue };
        let v: Vec<f64> = v.iter().map(|x| x * factor).collect();
        // a value within rounding of the bound (alpha in rad -> deg) is inside
        let slack = RELATIVE_SLACK * (hi - lo).abs().max(lo.abs()).max(hi.abs()).max(1.0);
        for (side, bound) in [("below", lo), ("above", hi)] {
            let flag: Vec<bool> = v
                .iter()
                .map(|&x| {
                    if side == "below" {
                        x < bound - slack
                    } else {
                        x > bound + slack
                    }
                })
                .collect();
            if !flag.iter().any(|&f| f) {
                continue;
            }
            if let Some(o) = out
                .iter_mut()
                .find(|o| o.axis == axis && o.side == side && o.bound == bound && o.channel == ch)
            {
                o.tables.push((table.clone(), policy.clone()));
                continue;
            }
            out.push(OutOfRange {
                axis: axis.clone(),
                channel: ch.clone(),
                side: side.into(),
                bound,
                tables: vec![(table.clone(), policy.clone())],
                time_fraction: time_fraction(g.time_s, &flag),
                segments: g.segments(&flag, &v, side == "below"),
            });
        }
    }
    out
}
