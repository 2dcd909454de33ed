//! The ascent-leg configuration file (`hsv solve --leg N CONFIG`): TOML, every
//! field with its unit in its name, unknown fields rejected, every value
//! range-checked before any work starts. Errors are one line naming the file,
//! the field (and for syntax errors the line) and the allowed range.
//!
//! Shipped examples: `data/cases/leg1.toml`, `data/cases/leg2.toml`,
//! `data/cases/leg3.toml` (from a solved leg 2) and
//! `data/cases/leg3-explicit.toml` (an explicit initial state).
//!
//! Leg 3 (`leg = 3`) takes its settings from `[leg3]`
//! ([`crate::legs::leg3::Leg3Section`]) and `[vehicle]`, `[initial_state]` or
//! `[start]`; `[target]` and `[guess]` are optional and unused there, and
//! `[cost]`, `[controls]` and `[solver]` (legs 1-2 only) are rejected.
//!
//! ```
//! let text = r#"
//! leg = 1
//! [target]
//! v_target_ft_s = 2000.0
//! [guess]
//! against = "time"
//! breakpoints = [0.0, 100.0]
//! alpha_deg = [4.0, 3.0]
//! phi = [1.0, 1.0]
//! "#;
//! let cfg = hsv_cli::config::LegConfig::parse(text, "example.toml").unwrap();
//! assert_eq!(cfg.leg, 1);
//! assert!(hsv_cli::config::LegConfig::parse("leg = 1\nbogus = 2\n", "x.toml").is_err());
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;
use thiserror::Error;

/// Configuration errors: one line each, naming the file and the field.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {message}")]
    Io {
        /// File.
        file: String,
        /// OS message.
        message: String,
    },
    /// TOML syntax error, unknown field, missing field or wrong type.
    #[error("{file}:{line}: {message}")]
    Syntax {
        /// File.
        file: String,
        /// 1-based line (0 when unknown).
        line: usize,
        /// Parser message (single line).
        message: String,
    },
    /// A value outside its allowed range (NaN included).
    #[error("{file}: field `{field}` = {value} is outside the allowed range {range}")]
    Range {
        /// File.
        file: String,
        /// Dotted field name.
        field: String,
        /// Value given.
        value: f64,
        /// Allowed range, human readable.
        range: String,
    },
    /// Any other inconsistency, naming the field.
    #[error("{file}: field `{field}`: {message}")]
    Invalid {
        /// File.
        file: String,
        /// Dotted field name.
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// Top level of a leg configuration.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegConfig {
    /// Leg number: 1 (takeoff to Q = Q_D), 2 (constant Q) or 3 (to orbit).
    pub leg: u32,
    /// Free-text description.
    #[serde(default)]
    pub description: Option<String>,
    /// Vehicle, atmosphere and interpolation.
    #[serde(default)]
    pub vehicle: VehicleSection,
    /// Initial state (leg 1: required unless the default V.142 is wanted;
    /// leg 2: give it, or name `start.previous_leg_config`).
    #[serde(default)]
    pub initial_state: Option<InitialState>,
    /// Where legs 2 and 3 start (solve the previous leg on the way, or read its MCAP history).
    #[serde(default)]
    pub start: Option<StartSection>,
    /// Terminal targets (cutoff speed, Q_D); required for legs 1-2, unused by leg 3.
    #[serde(default)]
    pub target: TargetSection,
    /// Costs and penalties.
    #[serde(default)]
    pub cost: CostSection,
    /// Control model.
    #[serde(default)]
    pub controls: ControlsSection,
    /// Initial-guess schedule; required for legs 1-2, unused by leg 3.
    #[serde(default)]
    pub guess: GuessSection,
    /// Solver settings (legs 1-2).
    #[serde(default)]
    pub solver: SolverSection,
    /// Heat flux (seed IV.B.2; legs 1-2): the model reported and, with a
    /// limit, constrained. Absent: stagnation point reported, no limit.
    #[serde(default)]
    pub heat: Option<HeatSection>,
    /// Leg 3: orbit target, penalties, guess and solver settings (required
    /// for `leg = 3`, rejected otherwise).
    #[serde(default)]
    pub leg3: Option<crate::legs::leg3::Leg3Section>,
    /// Directory of the file (for relative paths); not part of the TOML.
    #[serde(skip)]
    pub dir: PathBuf,
    /// Display name of the file; not part of the TOML.
    #[serde(skip)]
    pub file: String,
}

/// `[vehicle]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSection {
    /// Path of a `vehicle.toml`, relative to this config file; default: the
    /// embedded winged cone.
    #[serde(default)]
    pub file: Option<String>,
    /// Atmosphere: `smooth` (default, C2), `us76` or `table1km`.
    #[serde(default = "default_atmosphere")]
    pub atmosphere: String,
    /// Table interpolation: `vehicle_file` (default: as the vehicle file
    /// says), `tensor_hermite`, `draper` or `linear` (all five tables).
    #[serde(default = "default_interp")]
    pub interpolation: String,
    /// Constant factor on the lift coefficient (basic CL and elevon dCL) [-], [0.5, 2]
    /// (default 1: the tables as read; `crate::legs::table_scale`).
    #[serde(default = "default_scale")]
    pub cl_scale: f64,
    /// Constant factor on the drag coefficient (basic CD and elevon dCD) [-], [0.5, 2].
    #[serde(default = "default_scale")]
    pub cd_scale: f64,
    /// Constant factor on the air-breathing thrust coefficient CT [-], [0.5, 2].
    #[serde(default = "default_scale")]
    pub ct_scale: f64,
    /// Constant factor on the air-breathing specific impulse [-], [0.5, 2].
    #[serde(default = "default_scale")]
    pub isp_scale: f64,
}

impl Default for VehicleSection {
    fn default() -> Self {
        Self {
            file: None,
            atmosphere: default_atmosphere(),
            interpolation: default_interp(),
            cl_scale: default_scale(),
            cd_scale: default_scale(),
            ct_scale: default_scale(),
            isp_scale: default_scale(),
        }
    }
}

fn default_scale() -> f64 {
    1.0
}

fn default_atmosphere() -> String {
    "smooth".into()
}
fn default_interp() -> String {
    "vehicle_file".into()
}

/// `[initial_state]` (seed Eq V.142 names; Earth-relative NED velocity).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialState {
    /// Radius from the Earth's centre \[ft\].
    pub radius_ft: f64,
    /// Longitude \[deg\].
    pub longitude_deg: f64,
    /// Geocentric latitude \[deg\].
    pub latitude_deg: f64,
    /// Earth-relative velocity, north [ft/s].
    pub v_north_ft_s: f64,
    /// Earth-relative velocity, east [ft/s].
    pub v_east_ft_s: f64,
    /// Earth-relative velocity, down [ft/s].
    pub v_down_ft_s: f64,
    /// Mass \[lb\].
    pub mass_lb: f64,
    /// Initial angle of attack \[deg\] (default: the guess schedule's first value).
    #[serde(default)]
    pub alpha_deg: Option<f64>,
    /// Initial equivalence ratio (default: the guess schedule's first value).
    #[serde(default)]
    pub phi: Option<f64>,
}

impl InitialState {
    /// The seed's takeoff state, Eq V.142.
    pub const V142: InitialState = InitialState {
        radius_ft: 20_909_723.0,
        longitude_deg: 280.0,
        latitude_deg: 28.5225,
        v_north_ft_s: 444.889,
        v_east_ft_s: -37.5695,
        v_down_ft_s: -6.46676,
        mass_lb: 299_000.0,
        alpha_deg: None,
        phi: None,
    };
}

/// `[start]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartSection {
    /// Configuration of the previous leg, relative to this file: it is
    /// solved first and this leg starts from its end state.
    #[serde(default)]
    pub previous_leg_config: Option<String>,
    /// MCAP history written by the previous leg (`hsv solve --leg N-1 ... -o
    /// FILE`), relative to this file: this leg starts from its last
    /// trajectory sample (states including the flown alpha and throttle).
    #[serde(default)]
    pub previous_leg_mcap: Option<String>,
}

/// `[target]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSection {
    /// Cutoff air-relative speed Omega (Eqs V.93-V.94) [ft/s].
    pub v_target_ft_s: f64,
    /// Dynamic-pressure target/limit Q_D \[psf\].
    #[serde(default = "default_qd")]
    pub q_target_psf: f64,
    /// Terminal dynamic pressure of `Psi` (Eqs V.96-V.97) \[psf\] when it
    /// differs from `q_target_psf` (default: `q_target_psf`). A heat-flux
    /// limit below the heat flux at (`q_target_psf`, `v_target_ft_s`) makes
    /// Q = Q_D at the cutoff infeasible: give the Q the limit allows there.
    #[serde(default)]
    pub q_final_psf: Option<f64>,
    /// Earth-relative flight-path angle at the cutoff \[deg\], a third terminal constraint
    /// added to the seed's two (absent: none). Meant for leg 1 at a high Q_D, whose steep end
    /// leg 2 cannot hold within the aero data (`LegProblem`'s `GammaFinal`); range [-30, 60].
    #[serde(default)]
    pub gamma_final_deg: Option<f64>,
    /// Upper bound on the end flight-path angle \[deg\] (absent: none): the leg is solved with
    /// the seed's conditions and, if it ends steeper than this, solved again from the same guess
    /// with `gamma(tau)` on the bound (an active set; `legs::solve_setup`). Exclusive with
    /// `gamma_final_deg`; range [-30, 60].
    #[serde(default)]
    pub gamma_final_max_deg: Option<f64>,
}

/// `[heat]` (seed IV.B.2): heat-flux model (`hsv_dynamics::heating`) and
/// optional limit, imposed as the inequality penalty of Eq V.9 with the
/// gain schedule of `[cost]` (per 0.1 % of the limit; converged within
/// 0.2 %: `q_excess_tol_psf` = 2 units). With a limit, leg 2 holds the
/// smooth minimum of Q_D and the heat-limited Q (K_Q cost, Q-hold loop and,
/// unless `target.q_final_psf` is given, the terminal Q;
/// `LegProblem::q_ref_and_grad`). Without a limit nothing changes (bit for
/// bit). Results: docs/DEMONSTRATION.md, "Heat-flux limit".
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeatSection {
    /// `stagnation` (Sutton-Graves at the vehicle's nose radius, default) or
    /// `windward` (times the vehicle's windward factor in alpha).
    #[serde(default = "default_heat_model")]
    pub heat_model: String,
    /// Heat-flux limit \[BTU/(ft^2 s)\]; absent: reported only (no constraint).
    #[serde(default)]
    pub heat_flux_limit_btu_ft2_s: Option<f64>,
    /// Windward model: the angle of attack \[deg\] at which the windward
    /// factor is held in leg 2's heat-limited Q reference (default: the
    /// leg's initial alpha); the penalty itself uses the flown alpha.
    #[serde(default)]
    pub reference_alpha_deg: Option<f64>,
}

fn default_heat_model() -> String {
    "stagnation".into()
}

fn default_qd() -> f64 {
    1000.0
}

impl Default for TargetSection {
    /// Placeholder of leg 3 configs (which do not use `[target]`): leg 2's
    /// 20,000 ft/s at 1000 psf. Legs 1-2 must give the section.
    fn default() -> Self {
        Self {
            v_target_ft_s: 20_000.0,
            q_target_psf: default_qd(),
            q_final_psf: None,
            gamma_final_deg: None,
            gamma_final_max_deg: None,
        }
    }
}

/// `[cost]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostSection {
    /// Leg 2: K_Q of L_2 = K_Q (Q - Q_D)^2 (Eq V.107) [lb/(psf^2 s)].
    #[serde(default = "default_kq")]
    pub k_q_lb_per_psf2_s: f64,
    /// Leg 1: initial gain K_Q1 of the one-sided penalty K (Q - Q_D)^2 for
    /// Q > Q_D (Eq V.106) [lb/(psf^2 s)]; raised by `penalty_factor` while
    /// Q exceeds Q_D by more than `q_excess_tol_psf` at convergence.
    #[serde(default = "default_kq1")]
    pub k_q1_initial_lb_per_psf2_s: f64,
    /// Penalty-gain factor [-].
    #[serde(default = "default_pf")]
    pub penalty_factor: f64,
    /// Largest penalty gain [lb/(psf^2 s)].
    #[serde(default = "default_pmax")]
    pub penalty_max_lb_per_psf2_s: f64,
    /// Allowed excess of Q over Q_D on leg 1 at convergence \[psf\].
    #[serde(default = "default_qtol")]
    pub q_excess_tol_psf: f64,
    /// Enforce the path inequalities (leg 1's Q <= Q_D, the alpha floor,
    /// the heat-flux limit) by the method of multipliers instead of raising
    /// the penalty gains: the solver's augmented Lagrangian
    /// (`hsv_tpbvp::penalty`), multipliers updated at the control nodes each
    /// time the iteration meets `multiplier_looseness` times its tolerances;
    /// the gains rise only when an update does not halve the violation.
    /// Default false (the seed's growing penalty of Eq V.9).
    #[serde(default)]
    pub penalty_multipliers: bool,
    /// Factor on the solver tolerances at which the multipliers are updated
    /// [-], [1, 1e6]; used with `penalty_multipliers`.
    #[serde(default = "default_looseness")]
    pub multiplier_looseness: f64,
    /// Control-smoothing weight K_s of K_s ((alpha_c - alpha)/1 deg)^2 +
    /// K_s ((u_c - u_a)/0.1)^2 [lb/s] (regularises the lagged controls).
    #[serde(default = "default_ks")]
    pub smoothing_lb_s: f64,
}

fn default_kq() -> f64 {
    1.0
}
fn default_kq1() -> f64 {
    1.0
}
fn default_pf() -> f64 {
    10.0
}
fn default_pmax() -> f64 {
    1.0e4
}
fn default_qtol() -> f64 {
    2.0
}
fn default_looseness() -> f64 {
    1.0
}
fn default_ks() -> f64 {
    0.01
}

impl Default for CostSection {
    fn default() -> Self {
        Self {
            k_q_lb_per_psf2_s: default_kq(),
            k_q1_initial_lb_per_psf2_s: default_kq1(),
            penalty_factor: default_pf(),
            penalty_max_lb_per_psf2_s: default_pmax(),
            q_excess_tol_psf: default_qtol(),
            penalty_multipliers: false,
            multiplier_looseness: default_looseness(),
            smoothing_lb_s: default_ks(),
        }
    }
}

/// `[controls]`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlsSection {
    /// First-order lag between the commanded and the flown alpha and
    /// throttle control \[s\] (makes dQ/dt a function of the state, so the
    /// terminal constraint Psi = (Q - Q_D, dQ/dt) is exact; see docs/LEGS.md).
    #[serde(default = "default_lag")]
    pub lag_s: f64,
    /// Largest equivalence ratio (penalised above) [-]; default the vehicle's `phi_max`.
    #[serde(default)]
    pub phi_max: Option<f64>,
    /// Dynamic-pressure hold loop, proportional gain [deg of alpha per psf of
    /// Q - Q_D] (0: off). With either gain non-zero the flown alpha command
    /// is `u_alpha + k_p (Q - Q_D) + k_d dQ/dt` and the solver optimises the
    /// feed-forward `u_alpha` (same optimum, better-conditioned iteration;
    /// see docs/LEGS.md).
    #[serde(default)]
    pub q_hold_kp_deg_per_psf: f64,
    /// Dynamic-pressure hold loop, rate gain [deg of alpha per psf/s of dQ/dt] (0: off).
    #[serde(default)]
    pub q_hold_kd_deg_per_psf_s: f64,
    /// Gain schedule of the dynamic-pressure hold loop: the Q_D \[psf\] at which
    /// `q_hold_kp_deg_per_psf` and `q_hold_kd_deg_per_psf_s` apply, [100, 3000].
    /// Given, both gains are multiplied by `(Q_ref / Q_D)^q_hold_gain_exponent`
    /// ([`ControlsSection::q_hold_gain_scale`]), so the loop keeps its
    /// bandwidth and damping when Q_D is swept (the loop gain `dQ''/dalpha`
    /// grows as Q_D^2, docs/LEGS.md). Absent: the gains as given at every Q_D.
    /// At Q_D = Q_ref the factor is exactly 1 (results bit for bit unchanged).
    #[serde(default)]
    pub q_hold_gain_reference_psf: Option<f64>,
    /// Exponent of the gain schedule `(Q_ref / Q_D)^n` [-], [0, 4] (default 2:
    /// the loop gain's Q^2). Unused without `q_hold_gain_reference_psf`.
    #[serde(default = "default_gain_exponent")]
    pub q_hold_gain_exponent: f64,
    /// Lowest flown angle of attack \[deg\], [-20, 20]: the flown alpha is
    /// kept at or above it. Omit for no floor, or give the aero data's lowest
    /// alpha (the winged cone's is -1 deg) to keep the solution inside the
    /// tables. Enforced as `alpha_floor` says (default: the inequality
    /// penalty of Eq V.9, per 0.1 deg, which keeps the flown alpha within the
    /// penalty tolerance `cost.q_excess_tol_psf` x 0.1 deg of the floor).
    #[serde(default)]
    pub alpha_min_deg: Option<f64>,
    /// How `alpha_min_deg` is enforced: `"penalty"` (default): the inequality
    /// penalty of Eq V.9 on the flown alpha (`c = (alpha_min - alpha)/0.1
    /// deg`, the gain schedule of `[cost]`); `"command"`: the alpha command,
    /// after the Q-hold feedback, is bounded below in the leg's control law,
    /// `alpha_c,eff = max(alpha_c, alpha_min)` (C1-blended over
    /// `alpha_floor_blend_deg`), so the flown alpha, which follows it through
    /// the lag, stays at or above the floor from a start at or above it; no
    /// penalty. Measured, the command floor converges worse (the saturated
    /// command opens the Q-hold loop; docs/ROBUSTNESS.md "Why leg 2 stops
    /// above 1250 psf"). Studies (`hsv study`) fly the same law, floor
    /// included.
    #[serde(default)]
    pub alpha_floor: AlphaFloorMode,
    /// Half-width of the C1 blend of the command floor \[deg\], [0, 1]
    /// (default 0: the hard `max`; see `hsv_cli::legs::problem::alpha_floor_command`).
    /// The floored command is `>= max(alpha_c, alpha_min)` for any width, and
    /// exactly `alpha_c` at or above `alpha_min + width`.
    #[serde(default)]
    pub alpha_floor_blend_deg: f64,
}

/// `controls.alpha_floor`: how the angle-of-attack floor is enforced.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AlphaFloorMode {
    /// A lower bound on the commanded alpha inside the control law.
    Command,
    /// The inequality penalty of Eq V.9 on the flown alpha.
    #[default]
    Penalty,
}

fn default_lag() -> f64 {
    2.0
}
fn default_gain_exponent() -> f64 {
    2.0
}

impl ControlsSection {
    /// The factor of the Q-hold gains at dynamic-pressure target `q_d_psf`:
    /// `(q_hold_gain_reference_psf / q_d_psf)^q_hold_gain_exponent`, exactly
    /// 1.0 without a reference or at `q_d_psf` = the reference.
    ///
    /// ```
    /// let mut c = hsv_cli::config::ControlsSection::default();
    /// assert_eq!(c.q_hold_gain_scale(2000.0), 1.0);
    /// c.q_hold_gain_reference_psf = Some(1000.0);
    /// assert_eq!(c.q_hold_gain_scale(1000.0), 1.0);
    /// assert_eq!(c.q_hold_gain_scale(2000.0), 0.25);
    /// ```
    pub fn q_hold_gain_scale(&self, q_d_psf: f64) -> f64 {
        match self.q_hold_gain_reference_psf {
            Some(q_ref) if q_ref != q_d_psf => (q_ref / q_d_psf).powf(self.q_hold_gain_exponent),
            _ => 1.0,
        }
    }
}

impl Default for ControlsSection {
    fn default() -> Self {
        Self {
            lag_s: default_lag(),
            phi_max: None,
            q_hold_kp_deg_per_psf: 0.0,
            q_hold_kd_deg_per_psf_s: 0.0,
            q_hold_gain_reference_psf: None,
            q_hold_gain_exponent: default_gain_exponent(),
            alpha_min_deg: None,
            alpha_floor: AlphaFloorMode::Penalty,
            alpha_floor_blend_deg: 0.0,
        }
    }
}

/// `[guess]`: piecewise-linear alpha and equivalence ratio schedules.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuessSection {
    /// Schedule variable: `time` (breakpoints in s from the leg start) or
    /// `mach` (breakpoints in Mach; flown open loop to build the history).
    pub against: String,
    /// Breakpoints [s or Mach], strictly increasing (held beyond the ends).
    pub breakpoints: Vec<f64>,
    /// Angle of attack at the breakpoints \[deg\].
    pub alpha_deg: Vec<f64>,
    /// Equivalence ratio at the breakpoints [-].
    pub phi: Vec<f64>,
    /// Optional dynamic-pressure profile at the breakpoints \[psf\]: alpha is
    /// then set by a Q-tracking law, limited above by `alpha_deg`.
    #[serde(default)]
    pub q_track_psf: Option<Vec<f64>>,
    /// Time constant of the Q-tracking law \[s\].
    #[serde(default = "default_track_tc")]
    pub track_time_constant_s: f64,
}

fn default_track_tc() -> f64 {
    20.0
}

impl Default for GuessSection {
    /// Placeholder of leg 3 configs (which do not use `[guess]`): alpha
    /// 2 deg and phi 1 held. Legs 1-2 must give the section.
    fn default() -> Self {
        Self {
            against: "time".into(),
            breakpoints: vec![0.0],
            alpha_deg: vec![2.0],
            phi: vec![1.0],
            q_track_psf: None,
            track_time_constant_s: default_track_tc(),
        }
    }
}

/// `[solver]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSection {
    /// Integrator: `rk4_discrete` (default: RK4 with its exact discrete
    /// adjoint), `rk4` or `dormand_prince`.
    #[serde(default = "default_integrator")]
    pub integrator: String,
    /// Largest RK4 step \[s\].
    #[serde(default = "default_step")]
    pub max_step_s: f64,
    /// Dormand-Prince relative tolerance [-].
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// Dormand-Prince absolute tolerance (per state reference scale) [-].
    #[serde(default = "default_rtol")]
    pub atol: f64,
    /// Control intervals over the guess's duration [-].
    #[serde(default = "default_intervals")]
    pub intervals: usize,
    /// Iteration limit [-].
    #[serde(default = "default_iters")]
    pub max_iterations: usize,
    /// Convergence: |Q(tau) - Q_D| \[psf\].
    #[serde(default = "default_tolq")]
    pub tol_q_psf: f64,
    /// Convergence: |dQ/dt(tau)| [psf/s].
    #[serde(default = "default_tolqd")]
    pub tol_qdot_psf_s: f64,
    /// Convergence: |gamma(tau) - gamma_f| \[deg\] (with `target.gamma_final_deg`).
    #[serde(default = "default_tolgamma")]
    pub tol_gamma_deg: f64,
    /// Convergence: optimality measure relative to the cost scale [-].
    #[serde(default = "default_tolopt")]
    pub tol_optimality: f64,
    /// L-BFGS memory for the cost part of the step (0 = steepest descent).
    #[serde(default = "default_qn")]
    pub quasi_newton: usize,
    /// Control weighting: `identity` or `min_h`.
    #[serde(default = "default_weighting")]
    pub weighting: String,
    /// Forward integration gives up beyond this time \[s\].
    #[serde(default = "default_tmax")]
    pub max_time_s: f64,
    /// Reference size of the throttle control `u_a` [-] (scales the
    /// steepest-descent weighting U and the trust radius, Eq V.49).
    #[serde(default = "default_scale_ua")]
    pub scale_throttle_control: f64,
    /// Reference size of the alpha control \[deg\] (as above). Smaller values
    /// make the iteration move alpha less against the throttle.
    #[serde(default = "default_scale_alpha")]
    pub scale_alpha_deg: f64,
}

fn default_scale_ua() -> f64 {
    0.05
}
fn default_scale_alpha() -> f64 {
    0.01f64.to_degrees()
}

fn default_integrator() -> String {
    "rk4_discrete".into()
}
fn default_step() -> f64 {
    1.0
}
fn default_rtol() -> f64 {
    1e-8
}
fn default_intervals() -> usize {
    50
}
fn default_iters() -> usize {
    400
}
fn default_tolq() -> f64 {
    0.1
}
fn default_tolqd() -> f64 {
    0.05
}
fn default_tolgamma() -> f64 {
    0.05
}
fn default_tolopt() -> f64 {
    1e-6
}
fn default_qn() -> usize {
    20
}
fn default_weighting() -> String {
    "identity".into()
}
fn default_tmax() -> f64 {
    3000.0
}

impl Default for SolverSection {
    fn default() -> Self {
        Self {
            integrator: default_integrator(),
            max_step_s: default_step(),
            rtol: default_rtol(),
            atol: default_rtol(),
            intervals: default_intervals(),
            max_iterations: default_iters(),
            tol_q_psf: default_tolq(),
            tol_qdot_psf_s: default_tolqd(),
            tol_gamma_deg: default_tolgamma(),
            tol_optimality: default_tolopt(),
            quasi_newton: default_qn(),
            weighting: default_weighting(),
            max_time_s: default_tmax(),
            scale_throttle_control: default_scale_ua(),
            scale_alpha_deg: default_scale_alpha(),
        }
    }
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// The one set of field checks of the configs (`[leg3]`, `[full]` and the leg
/// sections): each error names the file, the dotted field (`prefix` + field)
/// and the allowed range.
pub(crate) struct Check<'a> {
    file: &'a str,
    prefix: &'a str,
}

impl<'a> Check<'a> {
    /// Checks of the fields of one section: field names get `prefix`
    /// (e.g. `"leg3."`).
    pub(crate) fn section(file: &'a str, prefix: &'a str) -> Self {
        Check { file, prefix }
    }
    fn name(&self, field: &str) -> String {
        format!("{}{field}", self.prefix)
    }
    pub(crate) fn range(&self, field: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ConfigError> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(v)
        } else {
            Err(ConfigError::Range {
                file: self.file.into(),
                field: self.name(field),
                value: v,
                range: format!("[{lo}, {hi}]"),
            })
        }
    }
    fn positive(&self, field: &str, v: f64, hi: f64) -> Result<f64, ConfigError> {
        if v.is_finite() && v > 0.0 && v <= hi {
            Ok(v)
        } else {
            Err(ConfigError::Range {
                file: self.file.into(),
                field: self.name(field),
                value: v,
                range: format!("(0, {hi}]"),
            })
        }
    }
    pub(crate) fn count(
        &self,
        field: &str,
        v: usize,
        lo: usize,
        hi: usize,
    ) -> Result<usize, ConfigError> {
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(ConfigError::Range {
                file: self.file.into(),
                field: self.name(field),
                value: v as f64,
                range: format!("[{lo}, {hi}]"),
            })
        }
    }
    fn choice<'s>(
        &self,
        field: &str,
        v: &'s str,
        allowed: &[&str],
    ) -> Result<&'s str, ConfigError> {
        if allowed.contains(&v) {
            Ok(v)
        } else {
            Err(self.invalid(field, format!("`{v}` is not one of {}", allowed.join(", "))))
        }
    }
    fn invalid(&self, field: &str, message: String) -> ConfigError {
        ConfigError::Invalid {
            file: self.file.into(),
            field: self.name(field),
            message,
        }
    }
}

impl LegConfig {
    /// Read and validate a configuration file.
    pub fn load(path: &Path) -> Result<LegConfig, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let mut cfg = Self::parse(&text, &file)?;
        cfg.dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(cfg)
    }

    /// Parse and validate the text of a configuration (`file` names it in errors).
    pub fn parse(text: &str, file: &str) -> Result<LegConfig, ConfigError> {
        let mut cfg: LegConfig = toml::from_str(text).map_err(|e| ConfigError::Syntax {
            file: file.into(),
            line: e.span().map_or(0, |s| line_of(text, s.start)),
            message: e.message().replace('\n', " ").trim().to_string(),
        })?;
        cfg.file = file.into();
        // sections whose presence matters (serde fills the defaults)
        let doc: toml::Table = toml::from_str(text).unwrap_or_default();
        let ck = Check::section(file, "");
        if cfg.leg == 3 {
            for sec in ["cost", "controls", "solver", "heat"] {
                if doc.contains_key(sec) {
                    return Err(ck.invalid(
                        sec,
                        format!(
                            "leg 3 takes its settings from [leg3]; remove [{sec}] (legs 1-2 only)"
                        ),
                    ));
                }
            }
        } else {
            for sec in ["target", "guess"] {
                if !doc.contains_key(sec) {
                    return Err(ck.invalid(
                        sec,
                        format!("missing section [{sec}] (required for legs 1 and 2)"),
                    ));
                }
            }
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// Range and consistency checks (every field).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let ck = Check::section(&self.file, "");
        ck.count("leg", self.leg as usize, 1, 3)?;
        ck.choice(
            "vehicle.atmosphere",
            &self.vehicle.atmosphere,
            &["smooth", "us76", "table1km"],
        )?;
        ck.choice(
            "vehicle.interpolation",
            &self.vehicle.interpolation,
            &["vehicle_file", "tensor_hermite", "draper", "linear"],
        )?;
        let (lo, hi) = crate::legs::table_scale::SCALE_RANGE;
        for (f, v) in [
            ("vehicle.cl_scale", self.vehicle.cl_scale),
            ("vehicle.cd_scale", self.vehicle.cd_scale),
            ("vehicle.ct_scale", self.vehicle.ct_scale),
            ("vehicle.isp_scale", self.vehicle.isp_scale),
        ] {
            ck.range(f, v, lo, hi)?;
        }
        if let Some(s) = &self.initial_state {
            let r_min = hsv_dynamics::planet::R_REF_FT - 5000.0;
            ck.range("initial_state.radius_ft", s.radius_ft, r_min, r_min + 1.0e6)?;
            ck.range(
                "initial_state.longitude_deg",
                s.longitude_deg,
                -360.0,
                360.0,
            )?;
            ck.range("initial_state.latitude_deg", s.latitude_deg, -89.0, 89.0)?;
            ck.range("initial_state.v_north_ft_s", s.v_north_ft_s, -3.0e4, 3.0e4)?;
            ck.range("initial_state.v_east_ft_s", s.v_east_ft_s, -3.0e4, 3.0e4)?;
            ck.range("initial_state.v_down_ft_s", s.v_down_ft_s, -3.0e4, 3.0e4)?;
            ck.range("initial_state.mass_lb", s.mass_lb, 1.4e5, 3.0e5)?;
            if s.v_north_ft_s.hypot(s.v_east_ft_s) < 1.0 {
                return Err(ck.invalid(
                    "initial_state.v_north_ft_s",
                    "the horizontal speed must be at least 1 ft/s (heading undefined)".into(),
                ));
            }
            if let Some(a) = s.alpha_deg {
                ck.range("initial_state.alpha_deg", a, -5.0, 25.0)?;
            }
            if let Some(p) = s.phi {
                ck.range("initial_state.phi", p, 0.0, 10.0)?;
            }
        }
        match (self.leg, &self.initial_state, &self.start) {
            (_, Some(_), Some(_)) => {
                return Err(ck.invalid(
                    "start.previous_leg_config",
                    "give either [initial_state] or [start], not both".into(),
                ));
            }
            (1, _, Some(_)) => {
                return Err(ck.invalid(
                    "start.previous_leg_config",
                    "leg 1 starts at takeoff: give [initial_state] (or nothing for Eq V.142)"
                        .into(),
                ));
            }
            (_, None, Some(st))
                if st.previous_leg_config.is_some() == st.previous_leg_mcap.is_some() =>
            {
                return Err(ck.invalid(
                    "start",
                    "give exactly one of previous_leg_config and previous_leg_mcap".into(),
                ));
            }
            (2 | 3, None, None) => {
                return Err(ck.invalid(
                    "initial_state",
                    format!(
                        "leg {} needs [initial_state] or [start] (previous_leg_config or previous_leg_mcap)",
                        self.leg
                    ),
                ));
            }
            _ => {}
        }
        if let Some(s) = &self.vehicle.file
            && s.trim().is_empty()
        {
            return Err(ck.invalid("vehicle.file", "empty path".into()));
        }
        match (self.leg, &self.leg3) {
            (3, Some(l3)) => return l3.validate(self.file.as_str()),
            (3, None) => {
                return Err(ck.invalid(
                    "leg3",
                    "leg 3 needs a [leg3] section (orbit target, guess and solver settings; see data/cases/leg3.toml)"
                        .into(),
                ));
            }
            (_, Some(_)) => {
                return Err(ck.invalid(
                    "leg3",
                    format!("[leg3] is for leg = 3, not leg {}", self.leg),
                ));
            }
            _ => {}
        }
        let t = &self.target;
        ck.range("target.v_target_ft_s", t.v_target_ft_s, 500.0, 26_000.0)?;
        ck.range("target.q_target_psf", t.q_target_psf, 100.0, 3000.0)?;
        if let Some(q) = t.q_final_psf {
            ck.range("target.q_final_psf", q, 10.0, 3000.0)?;
        }
        if let Some(g) = t.gamma_final_deg {
            ck.range("target.gamma_final_deg", g, -30.0, 60.0)?;
        }
        if let Some(g) = t.gamma_final_max_deg {
            ck.range("target.gamma_final_max_deg", g, -30.0, 60.0)?;
            if t.gamma_final_deg.is_some() {
                return Err(ck.invalid(
                    "target.gamma_final_max_deg",
                    "give either target.gamma_final_deg (an end condition) or target.gamma_final_max_deg (a bound), not both".into(),
                ));
            }
        }
        if let Some(h) = &self.heat {
            ck.choice(
                "heat.heat_model",
                &h.heat_model,
                &["stagnation", "windward"],
            )?;
            if let Some(l) = h.heat_flux_limit_btu_ft2_s {
                ck.range("heat.heat_flux_limit_btu_ft2_s", l, 1.0, 1.0e4)?;
            }
            if let Some(a) = h.reference_alpha_deg {
                ck.range("heat.reference_alpha_deg", a, -5.0, 25.0)?;
            }
        }
        let c = &self.cost;
        ck.range("cost.k_q_lb_per_psf2_s", c.k_q_lb_per_psf2_s, 0.0, 1e6)?;
        ck.range(
            "cost.k_q1_initial_lb_per_psf2_s",
            c.k_q1_initial_lb_per_psf2_s,
            0.0,
            1e6,
        )?;
        ck.range("cost.penalty_factor", c.penalty_factor, 1.0, 1e3)?;
        ck.range(
            "cost.penalty_max_lb_per_psf2_s",
            c.penalty_max_lb_per_psf2_s,
            0.0,
            1e9,
        )?;
        ck.positive("cost.q_excess_tol_psf", c.q_excess_tol_psf, 100.0)?;
        ck.range("cost.smoothing_lb_s", c.smoothing_lb_s, 0.0, 1e4)?;
        ck.range(
            "cost.multiplier_looseness",
            c.multiplier_looseness,
            1.0,
            1e6,
        )?;
        ck.range("controls.lag_s", self.controls.lag_s, 0.05, 60.0)?;
        ck.range(
            "controls.q_hold_kp_deg_per_psf",
            self.controls.q_hold_kp_deg_per_psf,
            0.0,
            1.0,
        )?;
        if let Some(a) = self.controls.alpha_min_deg {
            ck.range("controls.alpha_min_deg", a, -20.0, 20.0)?;
        }
        ck.range(
            "controls.alpha_floor_blend_deg",
            self.controls.alpha_floor_blend_deg,
            0.0,
            1.0,
        )?;
        ck.range(
            "controls.q_hold_kd_deg_per_psf_s",
            self.controls.q_hold_kd_deg_per_psf_s,
            0.0,
            10.0,
        )?;
        if let Some(q) = self.controls.q_hold_gain_reference_psf {
            ck.range("controls.q_hold_gain_reference_psf", q, 100.0, 3000.0)?;
        }
        ck.range(
            "controls.q_hold_gain_exponent",
            self.controls.q_hold_gain_exponent,
            0.0,
            4.0,
        )?;
        if let Some(p) = self.controls.phi_max {
            ck.positive("controls.phi_max", p, 10.0)?;
        }
        let g = &self.guess;
        ck.choice("guess.against", &g.against, &["time", "mach"])?;
        let nb = ck.count("guess.breakpoints", g.breakpoints.len(), 1, 10_000)?;
        if g.alpha_deg.len() != nb {
            return Err(ck.invalid(
                "guess.alpha_deg",
                format!("{} values for {nb} breakpoints", g.alpha_deg.len()),
            ));
        }
        if g.phi.len() != nb {
            return Err(ck.invalid(
                "guess.phi",
                format!("{} values for {nb} breakpoints", g.phi.len()),
            ));
        }
        if let Some(qt) = &g.q_track_psf {
            if qt.len() != nb {
                return Err(ck.invalid(
                    "guess.q_track_psf",
                    format!("{} values for {nb} breakpoints", qt.len()),
                ));
            }
            for (i, q) in qt.iter().enumerate() {
                ck.range(&format!("guess.q_track_psf[{i}]"), *q, 10.0, 5000.0)?;
            }
        }
        ck.range(
            "guess.track_time_constant_s",
            g.track_time_constant_s,
            0.5,
            1000.0,
        )?;
        let (lo, hi) = if g.against == "time" {
            (0.0, 1e5)
        } else {
            (0.0, 30.0)
        };
        for (i, b) in g.breakpoints.iter().enumerate() {
            ck.range(&format!("guess.breakpoints[{i}]"), *b, lo, hi)?;
            if i > 0 && *b <= g.breakpoints[i - 1] {
                return Err(ck.invalid(
                    &format!("guess.breakpoints[{i}]"),
                    format!("{b} must exceed the previous breakpoint (strictly increasing)"),
                ));
            }
        }
        for (i, a) in g.alpha_deg.iter().enumerate() {
            ck.range(&format!("guess.alpha_deg[{i}]"), *a, -5.0, 25.0)?;
        }
        for (i, p) in g.phi.iter().enumerate() {
            ck.range(&format!("guess.phi[{i}]"), *p, 0.0, 10.0)?;
        }
        let s = &self.solver;
        ck.choice(
            "solver.integrator",
            &s.integrator,
            &["rk4_discrete", "rk4", "dormand_prince"],
        )?;
        ck.positive("solver.max_step_s", s.max_step_s, 100.0)?;
        ck.range("solver.rtol", s.rtol, 1e-14, 1e-2)?;
        ck.range("solver.atol", s.atol, 1e-14, 1e-2)?;
        ck.count("solver.intervals", s.intervals, 4, 5000)?;
        ck.count("solver.max_iterations", s.max_iterations, 0, 1_000_000)?;
        ck.positive("solver.tol_q_psf", s.tol_q_psf, 100.0)?;
        ck.positive("solver.tol_qdot_psf_s", s.tol_qdot_psf_s, 100.0)?;
        ck.positive("solver.tol_gamma_deg", s.tol_gamma_deg, 10.0)?;
        ck.positive("solver.tol_optimality", s.tol_optimality, 1.0)?;
        ck.count("solver.quasi_newton", s.quasi_newton, 0, 200)?;
        ck.choice("solver.weighting", &s.weighting, &["identity", "min_h"])?;
        ck.positive("solver.max_time_s", s.max_time_s, 1e5)?;
        ck.positive(
            "solver.scale_throttle_control",
            s.scale_throttle_control,
            10.0,
        )?;
        ck.positive("solver.scale_alpha_deg", s.scale_alpha_deg, 30.0)?;
        if let Some(f) = &self.vehicle.file
            && f.trim().is_empty()
        {
            return Err(ck.invalid("vehicle.file", "empty path".into()));
        }
        Ok(())
    }

    /// The initial state to use (leg 1 default: Eq V.142).
    pub fn initial_state_or_default(&self) -> Option<InitialState> {
        match (self.leg, self.initial_state) {
            (_, Some(s)) => Some(s),
            (1, None) => Some(InitialState::V142),
            _ => None,
        }
    }
}
