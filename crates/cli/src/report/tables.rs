//! The vehicle's table axes as the report needs them: for every table of
//! `vehicle.toml` and every axis, its breakpoints and range in the file's
//! units, its extrapolation policy, and the history channel that flies it.

use hsv_dynamics::units::DEG_PER_RAD;
use hsv_dynamics::vehicle::Vehicle;
use serde::Serialize;

/// History channels that measure a table axis, with the factor from the
/// channel's unit to the axis's unit.
const AXIS_CHANNELS: &[(&str, &str, f64)] = &[
    ("mach", "mach", 1.0),
    ("alpha_deg", "alpha_deg", 1.0),
    ("alpha_rad", "alpha_deg", 1.0 / DEG_PER_RAD),
    ("delta_e_deg", "elevon_deg", 1.0),
    ("delta_e_rad", "elevon_deg", 1.0 / DEG_PER_RAD),
    ("phi", "equivalence_ratio", 1.0),
    ("q_psf", "q_psf", 1.0),
];

/// One axis of one vehicle table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableAxis {
    /// The table's `vehicle.toml` key (`aero.basic`, `propulsion.isp`, ...).
    pub table: String,
    /// Axis name as in the table file (`mach`, `alpha_deg`, `phi`, ...).
    pub axis: String,
    /// Breakpoints, in the file's unit.
    pub points: Vec<f64>,
    /// Extrapolation policy beyond the range (`clamp` or `linear`).
    pub policy: String,
    /// The history channel flying this axis (`mach`, `alpha_deg`, ...), or
    /// `None` when the history cannot measure it.
    #[serde(skip)]
    pub channel: Option<(&'static str, f64)>,
}

impl TableAxis {
    /// Lowest breakpoint.
    pub fn lo(&self) -> f64 {
        self.points[0]
    }
    /// Highest breakpoint.
    pub fn hi(&self) -> f64 {
        self.points[self.points.len() - 1]
    }
    /// True when the axis has at least two distinct breakpoints (a single
    /// point or a degenerate axis, such as the winged-cone's q_psf, whose
    /// values repeat, is still reported for range but never as a cause).
    pub fn resolves(&self) -> bool {
        self.points.len() >= 2 && self.lo() < self.hi()
    }
}

/// Every axis of every table of `vehicle`, in `TABLE_KEYS` order.
pub fn axes(vehicle: &Vehicle) -> Vec<TableAxis> {
    let mut out = Vec::new();
    for t in vehicle.tables() {
        let table = t.var(0);
        for (i, name) in t.axis_names().iter().enumerate() {
            let channel = AXIS_CHANNELS
                .iter()
                .find(|(axis, _, _)| axis == name)
                .map(|&(_, ch, f)| (ch, f));
            out.push(TableAxis {
                table: t.key().to_string(),
                axis: name.to_string(),
                points: table.axis(i).points().to_vec(),
                policy: t.policy(i).as_str().to_string(),
                channel,
            });
        }
    }
    out
}

/// The distinct Mach breakpoints of all tables with the tables that hold
/// each, ascending.
pub fn mach_breakpoints(axes: &[TableAxis]) -> Vec<(f64, Vec<String>)> {
    let mut out: Vec<(f64, Vec<String>)> = Vec::new();
    for a in axes.iter().filter(|a| a.axis == "mach") {
        for &p in &a.points {
            match out.iter_mut().find(|(m, _)| *m == p) {
                Some((_, keys)) => keys.push(a.table.clone()),
                None => out.push((p, vec![a.table.clone()])),
            }
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn winged_cone_axes_have_channels_and_breakpoints() {
        let v = Vehicle::winged_cone();
        let ax = axes(&v);
        let isp_mach = ax
            .iter()
            .find(|a| a.table == "propulsion.isp" && a.axis == "mach")
            .unwrap();
        assert!(isp_mach.points.contains(&3.5));
        assert_eq!(isp_mach.channel, Some(("mach", 1.0)));
        let alpha = ax
            .iter()
            .find(|a| a.table == "aero.basic" && a.axis == "alpha_deg")
            .unwrap();
        assert_eq!(alpha.lo(), -1.0);
        assert_eq!(alpha.policy, "linear");
        let bp = mach_breakpoints(&ax);
        let at_35 = bp.iter().find(|(m, _)| *m == 3.5).unwrap();
        assert!(at_35.1.contains(&"propulsion.ct".to_string()));
        assert!(bp.windows(2).all(|w| w[0].0 < w[1].0));
    }
}
