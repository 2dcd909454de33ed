//! The full trajectory's MCAP channels: state and derived channel names,
//! the [`ChannelSource`] implementation for [`FullProblem`] and the history
//! (trajectory, controls, costates, summary) written by `hsv solve --full`.
//! Channel list and units: docs/MCAP.md.

use hsv_dynamics::derived::{accel_inertial_ft_s2, mass_flow_lbm_s};
use hsv_dynamics::units::{G0_FT_S2, rad_to_deg};
use hsv_tpbvp::Problem;

use super::{FullProblem, FullSetup, FullSummary, N};
use crate::histories::ChannelSource;

/// State channel names, in the order of the problem's state.
pub const STATES: [&str; N] = [
    "radius_ft",
    "longitude_rad",
    "latitude_rad",
    "v_north_ft_s",
    "v_east_ft_s",
    "v_down_ft_s",
    "theta_rad",
    "pitch_rate_rad_s",
    "mass_slug",
    "throttle_control",
    "elevon_rad",
    "alpha_hold_rad",
];

/// Derived channel names, in the order [`ChannelSource::derived`] fills them.
pub const DERIVED: [&str; 27] = [
    "altitude_ft",
    "mach",
    "q_psf",
    "qdot_psf_s",
    "alpha_deg",
    "equivalence_ratio",
    "elevon_deg",
    "flight_path_angle_deg",
    "flight_path_angle_rate_deg_s",
    "accel_relative_ft_s2",
    "accel_inertial_ft_s2",
    "mass_lb",
    "mass_flow_lbm_s",
    "lift_lbf",
    "drag_lbf",
    "thrust_lbf",
    "isp_s",
    "rocket_throttle",
    "speed_ft_s",
    "inertial_speed_ft_s",
    "propellant_lb",
    "theta_deg",
    "pitch_rate_deg_s",
    "elevon_command_deg",
    "gimbal_deg",
    "alpha_command_deg",
    "pitch_acceleration_deg_s2",
];

impl ChannelSource for FullProblem {
    fn state_names(&self) -> Vec<String> {
        STATES.map(String::from).to_vec()
    }
    fn control_names(&self) -> Vec<String> {
        [
            "throttle_control_command",
            "rocket_throttle_control",
            "alpha_feedforward_rad",
            "gimbal_rad",
        ]
        .map(String::from)
        .to_vec()
    }
    fn derived_names(&self) -> Vec<String> {
        DERIVED.map(String::from).to_vec()
    }
    fn derived(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        phase: usize,
        out: &mut [f64],
    ) -> Result<(), String> {
        let mut f = [0.0; N];
        self.dynamics(0.0, x, u, phase, &mut f);
        let model = self.model(phase);
        let o = &model.options;
        // lift, drag, thrust, Isp, mass flow: the model's own force breakdown
        let (x9, u9) = self.inputs(x, u, phase);
        let b = self.with_ctx(|ctx| model.forces(&x9, &u9, ctx));
        let (q, _) = self.q_and_grad(x);
        let v = (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt();
        let vh = x[3].hypot(x[4]);
        let vhd = (x[3] * f[3] + x[4] * f[4]) / vh;
        let gdot = (-f[5] * vh + x[5] * vhd) / (vh * vh + x[5] * x[5]);
        let g = &self.gains;
        let delta_c = g.elevon_lag_s * f[10] + x[10];
        let phir = if self.model(phase).options.engines.rocket {
            self.rocket_map.throttle(u[1])
        } else {
            0.0
        };
        let vals = [
            x[0] - o.planet.r_ref_ft,
            self.mach(x),
            q,
            self.qdot(x, u, phase),
            rad_to_deg(FullProblem::alpha(x)),
            if o.engines.airbreathing {
                x[9] * x[9]
            } else {
                0.0
            },
            rad_to_deg(x[10]),
            rad_to_deg(FullProblem::gamma(x)),
            rad_to_deg(gdot),
            (f[3] * f[3] + f[4] * f[4] + f[5] * f[5]).sqrt(),
            accel_inertial_ft_s2(
                &o.planet,
                x[0],
                x[2],
                [x[3], x[4], x[5]],
                &b.force_ned_lbf,
                x[8],
            ),
            x[8] * G0_FT_S2,
            mass_flow_lbm_s(b.mass_flow_slug_s),
            b.lift_lbf,
            b.drag_lbf,
            b.thrust_lbf,
            b.isp_airbreathing_s,
            if o.engines.rocket { phir } else { 0.0 },
            v,
            self.inertial_speed_ft_s(x),
            self.propellant_lb(x),
            rad_to_deg(x[6]),
            rad_to_deg(x[7]),
            rad_to_deg(delta_c),
            rad_to_deg(u9[3]), // the flown gimbal (control + gimbal loop)
            rad_to_deg(self.alpha_command(x, u)),
            rad_to_deg(f[7]),
        ];
        out.copy_from_slice(&vals);
        Ok(())
    }
}

/// The full trajectory's history (trajectory with the derived channels,
/// controls, costates, iterations, summary with the config echoed and the
/// G&C report as `extra.gnc_report`), for MCAP output.
pub fn history(
    st: &FullSetup,
    sum: &FullSummary,
    config_text: &str,
) -> Result<crate::histories::History, crate::histories::HistoryError> {
    let p = &st.problem;
    let names = p.constraint_names();
    let mut h = crate::histories::History::from_solution(&sum.solution, p, &names, "full")?;
    h.summary.config = serde_json::json!({ "toml": config_text });
    let e = &mut h.summary.extra;
    if let serde_json::Value::Object(m) = sum.to_json(None) {
        for (k, v) in m {
            if k != "output" {
                e.insert(k, v);
            }
        }
    }
    // the G&C report (docs/REPORT.md), made with the vehicle the trajectory flew
    let report = match crate::report::GncReport::from_history(&h, &p.model(0).vehicle) {
        Ok(r) => r.to_json(),
        Err(err) => serde_json::json!({ "error": err.to_string() }),
    };
    h.summary.extra.insert("gnc_report".into(), report);
    Ok(h)
}
