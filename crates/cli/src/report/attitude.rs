//! Angle of attack and pitch rates demanded (seed V.C.2.c: "episodic
//! tendencies to seek rapid angle of attack variations which are evidence
//! of a requirement for a highly responsive controller").
//!
//! The alpha rate is the time derivative of the flown alpha history
//! (second-order three-point differences on the sample grid). The pitch
//! rate is that of the pitch attitude above the local horizontal,
//! `theta = gamma + alpha` (longitudinal flight, no bank), so
//! `q = d alpha/dt + d gamma/dt` with the history's flight-path-angle rate;
//! a history that carries a pitch-rate channel (`pitch_rate_deg_s` or
//! `pitch_rate_rad_s`, e.g. of the 9-state model) is read directly. The
//! pitch acceleration demanded is the channel `pitch_acceleration_deg_s2`
//! (`_rad_s2`; the 9-state model's `q' = M / I_yy`, Eq V.33) when the
//! history has one, else the time derivative of the pitch rate.

use serde::Serialize;

use super::series::{Extreme, Grid};

/// The attitude section of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AttitudeReport {
    /// Highest angle of attack, deg.
    pub alpha_max_deg: Extreme,
    /// Lowest angle of attack, deg.
    pub alpha_min_deg: Extreme,
    /// Largest |d alpha / dt|, deg/s (signed).
    pub alpha_rate_peak_deg_s: Extreme,
    /// Largest |d gamma / dt|, deg/s (signed), when the history has a
    /// flight-path-angle rate.
    pub flight_path_angle_rate_peak_deg_s: Option<Extreme>,
    /// Largest |pitch rate|, deg/s (signed).
    pub pitch_rate_peak_deg_s: Option<Extreme>,
    /// Where the pitch rate comes from: the channel read, or
    /// `alpha rate + flight_path_angle_rate_deg_s`.
    pub pitch_rate_source: String,
    /// Largest |pitch acceleration|, deg/s^2 (signed).
    pub pitch_acceleration_peak_deg_s2: Option<Extreme>,
    /// Where the pitch acceleration comes from: the channel read, or
    /// `d/dt of the pitch rate`.
    pub pitch_acceleration_source: String,
}

/// The attitude section from alpha (deg), the flight-path-angle rate
/// (deg/s), a pitch-rate channel (deg/s) and a pitch-acceleration channel
/// (deg/s^2), when present.
pub(crate) fn attitude(
    g: &Grid<'_>,
    alpha_deg: &[f64],
    gamma_rate_deg_s: Option<&[f64]>,
    pitch_rate: Option<(&str, Vec<f64>)>,
    pitch_acceleration: Option<(&str, Vec<f64>)>,
) -> Option<AttitudeReport> {
    let alpha_rate = g.derivative(alpha_deg);
    let (pitch, source) = match (pitch_rate, gamma_rate_deg_s) {
        (Some((name, q)), _) => (Some(q), name.to_string()),
        (None, Some(gd)) => (
            Some(alpha_rate.iter().zip(gd).map(|(a, b)| a + b).collect()),
            "alpha rate + flight_path_angle_rate_deg_s".to_string(),
        ),
        (None, None) => (None, "none (no flight-path-angle rate channel)".into()),
    };
    let (qdot, qdot_source) = match (pitch_acceleration, &pitch) {
        (Some((name, a)), _) => (Some(a), name.to_string()),
        (None, Some(q)) => (Some(g.derivative(q)), "d/dt of the pitch rate".to_string()),
        (None, None) => (None, "none (no pitch rate)".to_string()),
    };
    Some(AttitudeReport {
        alpha_max_deg: g.extreme(alpha_deg, true)?,
        alpha_min_deg: g.extreme(alpha_deg, false)?,
        alpha_rate_peak_deg_s: g.peak_abs(&alpha_rate)?,
        flight_path_angle_rate_peak_deg_s: gamma_rate_deg_s.and_then(|v| g.peak_abs(v)),
        pitch_rate_peak_deg_s: pitch.as_deref().and_then(|v| g.peak_abs(v)),
        pitch_rate_source: source,
        pitch_acceleration_peak_deg_s2: qdot.as_deref().and_then(|v| g.peak_abs(v)),
        pitch_acceleration_source: qdot_source,
    })
}
