//! The leg problem's channels for [`crate::histories::History`]: state and
//! control names (units in the names) and the derived quantities of the
//! seed's figures V-6..V-21 (from `hsv_dynamics::derived::derived7`).

use hsv_dynamics::derived::{Derived7, derived7, mass_flow_lbm_s};
use hsv_dynamics::model7::{Control7, State7};
use hsv_dynamics::units::{G0_FT_S2, rad_to_deg};

use super::problem::LegProblem;
use crate::histories::ChannelSource;

/// The [`DERIVED`] channel values of leg `leg` at the augmented state `x` from the figure
/// quantities `d` (`derived7` over the leg's own model, or a study sample's dispersed one), the
/// alpha command \[rad\] and the heat flux.
pub(crate) fn derived_values(
    leg: &LegProblem,
    d: &Derived7,
    x: &[f64],
    alpha_command_rad: f64,
    heat_flux: f64,
) -> [f64; 23] {
    let v = (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt();
    [
        d.altitude_ft,
        d.mach,
        d.q_psf,
        d.qdot_psf_s,
        rad_to_deg(d.alpha_rad),
        d.phi_a,
        rad_to_deg(d.delta_e_rad),
        rad_to_deg(d.gamma_rad),
        rad_to_deg(d.gamma_dot_rad_s),
        d.accel_relative_ft_s2,
        d.accel_inertial_ft_s2,
        x[6] * G0_FT_S2,
        mass_flow_lbm_s(d.mass_flow_slug_s),
        d.lift_lbf,
        d.drag_lbf,
        d.thrust_lbf,
        d.isp_s,
        0.0,
        v,
        d.inertial_speed_ft_s,
        leg.propellant_lb(x),
        rad_to_deg(alpha_command_rad),
        heat_flux,
    ]
}

/// State channel names, in the order of the augmented state `x` of
/// [`LegProblem`] (the next leg starts from these: `[start] previous_leg_mcap`).
pub const STATES: [&str; 9] = [
    "radius_ft",
    "longitude_rad",
    "latitude_rad",
    "v_north_ft_s",
    "v_east_ft_s",
    "v_down_ft_s",
    "mass_slug",
    "alpha_rad",
    "throttle_control",
];

/// Index of `propellant_lb` in [`DERIVED`].
pub(crate) const PROPELLANT_LB: usize = 20;
const _: () = {
    let n = DERIVED[PROPELLANT_LB].as_bytes();
    let w = b"propellant_lb";
    assert!(n.len() == w.len());
    let mut i = 0;
    while i < n.len() {
        assert!(n[i] == w[i]);
        i += 1;
    }
};

/// Derived channel names, in the order [`ChannelSource::derived`] fills them.
pub const DERIVED: [&str; 23] = [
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
    "alpha_command_deg",
    // heat flux of the leg's model (`[heat] heat_model`; seed IV.B.2)
    "heat_flux_btu_ft2_s",
];

impl ChannelSource for LegProblem {
    fn state_names(&self) -> Vec<String> {
        STATES.map(String::from).to_vec()
    }
    fn control_names(&self) -> Vec<String> {
        // with the Q-hold loop the solver's alpha control is the feed-forward
        // around it; the full command is the derived `alpha_command_deg`
        let alpha = if self.q_hold_on() {
            "alpha_feedforward_rad"
        } else {
            "alpha_command_rad"
        };
        ["throttle_control_command", alpha]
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
        _phase: usize,
        out: &mut [f64],
    ) -> Result<(), String> {
        let x7 = State7::from_column_slice(&x[..7]);
        let u7 = Control7::new(x[8], 0.0, x[7]);
        let d = self.with_ctx(|ctx| derived7(&self.model, &x7, &u7, ctx));
        let vals = derived_values(
            self,
            &d,
            x,
            self.alpha_command(x, u),
            self.heat_flux_and_grad(x).0,
        );
        out.copy_from_slice(&vals);
        Ok(())
    }
}
