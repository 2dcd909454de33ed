//! Ascent leg 3 (seed V.B.3.a-d): from the end of leg 2 (20,000 ft/s
//! air-relative at Q = Q_D) to a circular orbit, on the 7-state trimmed model
//! with the air-breathing engine and the throttleable constant-Isp rocket,
//! the rocket ignition and the air-breathing shutdown optimised as switch
//! times. Formulation and measured results: docs/LEGS.md, section "Leg 3".
//!
//! # State, controls, phases
//! `x = (r, nu, mu, v1, v2, v3, m, alpha, u_a)` [ft, rad, rad, ft/s x3, slug,
//! rad, -], the layout of legs 1-2 ([`super::problem::LegProblem`]), so leg
//! 2's final state is leg 3's initial state verbatim: the flown alpha and
//! air-breathing throttle control follow their commands through the same
//! first-order lag `T`. Controls `c = (u_a,c, alpha_c, c_R)`: the commanded
//! throttle control and alpha, and the rocket throttle control, which acts
//! directly (nothing depends on its rate): by default `c_R = w_R` with
//! `Phi_R = sin^2 w_R` (the seed's Eq V.92 model fed `u_R = cot w_R`, so
//! that a coast and full thrust are both reached at finite control), or the
//! seed's `u_R` itself, `Phi_R = 1/(1 + u_R^2)` (`rocket_throttle_map =
//! "seed"`; see [`RocketThrottleMap`]). Switch times `t_s = (t_ign, t_off)`, `t_ign <= t_off` (the solver
//! keeps them ordered), split the leg into three phases:
//!
//! | phase | time | engines |
//! |---|---|---|
//! | 0 | `[0, t_ign)` | air-breathing |
//! | 1 | `[t_ign, t_off)` | air-breathing + rocket |
//! | 2 | `[t_off, tau]` | rocket |
//!
//! A shutdown before ignition (a coast between the engines) is the limit
//! `t_ign = t_off` of this ordering; a coast on the rocket (the seed's
//! remark under Eq V.98) is `w_R = 0` (with the seed map only the limit
//! `u_R -> infinity`). The switch-time gradients are the solver's Eq V.47
//! terms `-(H+ - H-)`.
//!
//! # Boundary conditions and cost
//! * cutoff Omega_3 = `(v1^2 + (v2 + omega r cos mu)^2 - V_c^2) / V_c^2`
//!   (Eq V.95: the inertial horizontal speed, the Earth's rotation
//!   `omega x R = (0, omega r cos mu, 0)` in NED, reaching the circular speed
//!   `V_c = sqrt(mu_e / r_targ)` of the target orbit); its gradient is Eq
//!   V.111's Omega_3x. Optionally (`cutoff = "energy"`, [`Leg3Cutoff`]) the
//!   orbital energy reaching the target orbit's, which does not fire at the
//!   perigee of a transfer orbit;
//! * `Psi_3 = (r - r_targ, v3)` (Eq V.98, Psi_3x Eq V.114): at the cutoff
//!   the radius is the orbit's, the radial velocity is zero (v3 is also the
//!   inertial radial velocity: omega x R is horizontal), so the inertial
//!   velocity is horizontal with the circular speed at r_targ;
//! * cost `phi_3 = (m(tau_2) - m(tau_3)) g0` \[lb\] (Eq V.105) plus the
//!   one-sided dynamic-pressure penalty `K_Q3 (Q - Q_D)^2 u0[Q - Q_D]` (Eq
//!   V.108, the solver's inequality penalty with its gain schedule), the
//!   equivalence-ratio bound `Phi_a <= phi_max` (phases 0-1), the alpha
//!   ceiling `alpha <= alpha_max` (default 12 deg, the aero tables' top: the
//!   mirror of legs 1-2's floor, `c = (alpha - alpha_max)/1 deg * Q/Q_D`,
//!   weighted by the dynamic pressure so that it fades out in vacuum) and the
//!   small command-smoothing term of legs 1-2.
//!
//! # Switch-time bound, guess
//! `t_ign >= 0` is an active bound from the shipped leg-2 end: [`solve_setup`]
//! then pins the ignition at the leg start ([`Leg3Problem::pin_ignition`]:
//! one switch time, phases renumbered; [`Leg3Summary::switch_times_s`] stays
//! `[t_ign, t_off]`). The default guess is the linear-tangent steering law
//! shot to the orbit conditions ([`build_guess`], `guess_law = "tangent"`).
//! A start whose guess path passes within 1 deg of the pole is refused
//! ([`pole_clearance`], [`APEX_LATITUDE_MAX_DEG`]).
//!
//! # Usage
//! From a `leg = 3` config (`[leg3]` = [`Leg3Section`]; the start from
//! `[initial_state]`, a leg-2 MCAP or a leg-2 config solved on the way):
//! ```no_run
//! use hsv_cli::config::LegConfig;
//! use hsv_cli::legs::leg3;
//! let cfg = LegConfig::load("data/cases/leg3.toml".as_ref()).unwrap();
//! let (setup, sum) = leg3::solve_config_with_setup(&cfg, &mut ()).unwrap();
//! let history = leg3::history(&setup.problem, &sum, "").unwrap();
//! println!("{} lb, switches {:?}", sum.propellant_lb, sum.switch_times_s);
//! # let _ = history;
//! ```
//! From a state (e.g. a leg-2 end, [`super::LegSummary::x_final`]):
//! `setup(vehicle, atmosphere, x0, &section)` then `solve_setup(&setup,
//! observer)` and `history(&setup.problem, &summary, config_text)` (unchanged
//! signatures; `Leg3Setup` and `Leg3Summary` gained `previous`, the leg 2
//! solved on the way, `None` from `setup`).
//!
//! Units: the dynamics crate's (ft, s, slug, rad); costs in lb.

use std::cell::RefCell;

use hsv_dynamics::atmosphere::Atmosphere;
use hsv_dynamics::derived::{derived7, mass_flow_lbm_s};
use hsv_dynamics::gravity::R_EQUATOR_FT;
use hsv_dynamics::model7::{Control7, ElevonMode, Model7, ModelOptions, State7};
use hsv_dynamics::units::{FT_PER_NMI, G0_FT_S2, deg_to_rad, lbm_to_slug, rad_to_deg};
use hsv_dynamics::vehicle::Vehicle;
use hsv_dynamics::{Engines, EvalContext};
use hsv_tpbvp::{
    ControlHistory, Guess, Method, Observer, PenaltySchedule, Problem, Scales, Solution,
    SolveError, SolverOptions, Weighting,
};
use serde::Deserialize;

use crate::config::{ConfigError, InitialState, LegConfig};
use crate::histories::ChannelSource;

/// Number of states (the legs' augmented 7-state model).
pub const N: usize = 9;
/// Number of controls `(u_a,c, alpha_c, u_R)`.
pub const M: usize = 3;
/// Number of switch times `(t_ign, t_off)`.
pub const NS: usize = 2;
/// Scale of the equivalence-ratio penalty `c = (Phi_a - phi_max)/PHI_PEN_SCALE` (as legs 1-2).
const PHI_PEN_SCALE: f64 = 0.01;
/// Scale of the alpha-ceiling penalty `c = (alpha - alpha_max)/ALPHA_CEIL_SCALE_RAD * Q/Q_D`
/// \[rad\] (1 deg; measured on data/cases/leg3-explicit.toml, docs/LEGS.md "Leg 3": with the
/// floor's 0.1 deg the descent stops short of the terminal targets, with 0.25-0.5 deg it ends
/// at a larger optimality measure).
pub const ALPHA_CEIL_SCALE_RAD: f64 = std::f64::consts::PI / 180.0;

/// `[leg3]` of a leg configuration: everything leg 3 adds to the leg-1/2
/// fields (vehicle, atmosphere and initial state stay where they are).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Leg3Section {
    /// Target circular-orbit altitude above `orbit_reference_radius_ft` \[nmi\].
    #[serde(default = "d_orbit_nm")]
    pub orbit_altitude_nmi: f64,
    /// Radius the orbit altitude is measured from \[ft\] (default the WGS-84
    /// equatorial radius, 20,925,646.3 ft): `r_targ = this + altitude`.
    #[serde(default = "d_orbit_ref")]
    pub orbit_reference_radius_ft: f64,
    /// Q_D of the one-sided penalty (Eq V.108) \[psf\].
    #[serde(default = "d_q")]
    pub q_limit_psf: f64,
    /// Initial gain K_Q3 of Eq V.108 [lb/(psf^2 s)] (also the gain of the
    /// equivalence-ratio bound), raised by `penalty_factor` while Q exceeds
    /// Q_D by more than `q_excess_tol_psf` at convergence.
    #[serde(default = "d_one")]
    pub k_q3_initial_lb_per_psf2_s: f64,
    /// Penalty-gain factor [-].
    #[serde(default = "d_pf")]
    pub penalty_factor: f64,
    /// Largest penalty gain [lb/(psf^2 s)].
    #[serde(default = "d_pmax")]
    pub penalty_max_lb_per_psf2_s: f64,
    /// Allowed excess of Q over Q_D at convergence \[psf\].
    #[serde(default = "d_qtol")]
    pub q_excess_tol_psf: f64,
    /// Command-smoothing weight K_s [lb/s] (as legs 1-2).
    #[serde(default = "d_ks")]
    pub smoothing_lb_s: f64,
    /// Commanded -> flown alpha and throttle lag \[s\] (as legs 1-2).
    #[serde(default = "d_lag")]
    pub lag_s: f64,
    /// Ceiling on the flown alpha \[deg\] (default 12, the top of the aero
    /// tables): the one-sided penalty `c = (alpha - alpha_max)/1 deg * Q/Q_D`
    /// (the mirror of legs 1-2's alpha floor, weighted by the dynamic
    /// pressure, as the aero forces the tables extrapolate: it holds alpha in
    /// the data in dense air and leaves the thrust pointing free in vacuum),
    /// with the penalty schedule above.
    #[serde(default = "d_alpha_ceiling")]
    pub alpha_max_deg: f64,
    /// Largest equivalence ratio [-]; default the vehicle's `phi_max`.
    #[serde(default)]
    pub phi_max: Option<f64>,
    /// Guess: rocket ignition time t_ign from the leg start \[s\].
    #[serde(default = "d_ign")]
    pub guess_rocket_ignition_s: f64,
    /// Guess: air-breathing shutdown time t_off from the leg start \[s\] (>= ignition).
    #[serde(default = "d_off")]
    pub guess_airbreathing_shutdown_s: f64,
    /// Guess: air-breathing equivalence ratio until shutdown [-].
    #[serde(default = "d_one")]
    pub guess_phi: f64,
    /// Guess: rocket throttle Phi_R after ignition [-] (strictly below 1:
    /// at Phi_R = 1, u_R = 0, the throttle gradient vanishes).
    #[serde(default = "d_thr")]
    pub guess_rocket_throttle: f64,
    /// Guess: guidance law, `tangent` (linear-tangent thrust pitch, its two
    /// numbers shot to the orbit conditions) or `vertical` (linear-acceleration
    /// vertical guidance with a rocket-equation time-to-go).
    #[serde(default = "d_law")]
    pub guess_law: String,
    /// Guess (`tangent`): first initial thrust pitch above the local
    /// horizontal of the shooting \[deg\].
    #[serde(default = "d_pitch")]
    pub guess_pitch_deg: f64,
    /// Guess (`tangent`): Newton iterations of the shooting [-].
    #[serde(default = "d_shoot")]
    pub guess_shooting_iterations: usize,
    /// Guess: largest commanded alpha of the guidance law \[deg\] (default 12,
    /// `alpha_max_deg`'s: a guess above the ceiling in dense air starts the
    /// descent on a stiff penalty and ends it on a worse, less optimal iterate).
    #[serde(default = "d_amax")]
    pub guess_alpha_max_deg: f64,
    /// Guess: smallest commanded alpha of the guidance law \[deg\].
    #[serde(default = "d_amin")]
    pub guess_alpha_min_deg: f64,
    /// Guess: shortest time-to-go the guidance law uses \[s\].
    #[serde(default = "d_tgo")]
    pub guess_min_time_to_go_s: f64,
    /// Guess: factor on the rocket-equation time-to-go of the vertical
    /// guidance (above 1: a flatter climb planned to arrive later) [-].
    #[serde(default = "d_tgo_factor")]
    pub guess_time_to_go_factor: f64,
    /// Control intervals over the guess's duration [-].
    #[serde(default = "d_int")]
    pub intervals: usize,
    /// RK4 step (rk4_discrete, the exact discrete adjoint) \[s\].
    #[serde(default = "d_step")]
    pub max_step_s: f64,
    /// Iteration limit [-].
    #[serde(default = "d_iter")]
    pub max_iterations: usize,
    /// Convergence: |r(tau) - r_targ| \[ft\].
    #[serde(default = "d_tol_r")]
    pub tol_radius_ft: f64,
    /// Convergence: |v3(tau)| [ft/s].
    #[serde(default = "d_tol_v")]
    pub tol_v_down_ft_s: f64,
    /// Convergence: optimality measure relative to the cost scale [-].
    #[serde(default = "d_tol_opt")]
    pub tol_optimality: f64,
    /// L-BFGS memory of the cost part of the step (0: steepest descent).
    #[serde(default = "d_qn")]
    pub quasi_newton: usize,
    /// Continuation: the first stage runs with the constraint tolerances
    /// (the solver's constraint scales) multiplied by this factor [-] (1: no
    /// first stage).
    #[serde(default = "d_cont")]
    pub continuation_factor: f64,
    /// Restarts of the final stage from its best iterate after a
    /// step-control failure (within `max_iterations` in all) [-].
    #[serde(default = "d_restarts")]
    pub restarts: usize,
    /// Continuation: iteration limit of the first stage [-].
    #[serde(default = "d_cont_it")]
    pub continuation_iterations: usize,
    /// Reference size of the air-breathing throttle control `u_a` [-] (the
    /// steepest-descent weighting U and the trust radius, Eq V.49).
    #[serde(default = "d_sc_ua")]
    pub scale_throttle_control: f64,
    /// Reference size of the alpha command \[deg\] (as above).
    #[serde(default = "d_sc_alpha")]
    pub scale_alpha_deg: f64,
    /// Reference size of the rocket throttle control (`u_R` or `w_R`, see
    /// `rocket_throttle_map`) [-] (as above).
    #[serde(default = "d_sc_ur")]
    pub scale_rocket_throttle_control: f64,
    /// Rocket throttle parameterisation ([`RocketThrottleMap`]):
    /// `sine_squared` (default, `Phi_R = sin^2 w_R`: coast and full thrust at
    /// finite control) or `seed` (Eq V.92, `Phi_R = 1/(1 + u_R^2)`: a coast
    /// only as u_R grows without bound).
    #[serde(default = "d_rocket_map")]
    pub rocket_throttle_map: String,
    /// Cutoff Omega_3 ([`Leg3Cutoff`]): `horizontal_speed` (Eq V.95, the
    /// default: the inertial horizontal speed reaches V_c) or `energy` (the
    /// specific orbital energy reaches the target orbit's, `-mu/(2 r_targ)`).
    #[serde(default = "d_cutoff")]
    pub cutoff: String,
    /// Switch-time reference magnitude (trust region and V weighting) \[s\].
    #[serde(default = "d_ts_ref")]
    pub switch_time_ref_s: f64,
    /// Forward integration gives up beyond this leg time \[s\].
    #[serde(default = "d_tmax")]
    pub max_time_s: f64,
}

fn d_orbit_nm() -> f64 {
    110.0
}
fn d_orbit_ref() -> f64 {
    R_EQUATOR_FT
}
fn d_q() -> f64 {
    1000.0
}
fn d_one() -> f64 {
    1.0
}
fn d_pf() -> f64 {
    10.0
}
fn d_pmax() -> f64 {
    1.0e4
}
fn d_qtol() -> f64 {
    2.0
}
fn d_ks() -> f64 {
    0.01
}
fn d_alpha_ceiling() -> f64 {
    12.0
}
fn d_lag() -> f64 {
    2.0
}
fn d_ign() -> f64 {
    5.0
}
fn d_off() -> f64 {
    40.0
}
fn d_thr() -> f64 {
    0.99
}
fn d_amax() -> f64 {
    12.0
}
fn d_amin() -> f64 {
    -40.0
}
fn d_law() -> String {
    "tangent".into()
}
fn d_pitch() -> f64 {
    30.0
}
fn d_shoot() -> usize {
    20
}
fn d_tgo() -> f64 {
    30.0
}
fn d_tgo_factor() -> f64 {
    1.0
}
fn d_int() -> usize {
    100
}
fn d_step() -> f64 {
    1.0
}
fn d_iter() -> usize {
    300
}
fn d_tol_r() -> f64 {
    10.0
}
fn d_tol_v() -> f64 {
    0.1
}
fn d_tol_opt() -> f64 {
    1e-6
}
fn d_qn() -> usize {
    20
}
fn d_cont() -> f64 {
    100.0
}
fn d_restarts() -> usize {
    5
}
fn d_cont_it() -> usize {
    300
}
fn d_sc_ua() -> f64 {
    0.05
}
fn d_sc_alpha() -> f64 {
    0.01f64.to_degrees()
}
fn d_sc_ur() -> f64 {
    0.05
}
fn d_cutoff() -> String {
    "horizontal_speed".into()
}
fn d_rocket_map() -> String {
    "sine_squared".into()
}
fn d_ts_ref() -> f64 {
    10.0
}
fn d_tmax() -> f64 {
    3000.0
}

impl Default for Leg3Section {
    fn default() -> Self {
        toml::from_str("").expect("every field has a default")
    }
}

impl Leg3Section {
    /// Range and consistency checks of every field; errors name `file` and
    /// the dotted field (`leg3.orbit_altitude_nmi`) with the allowed range.
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        let ck = crate::config::Check::section(file, "leg3.");
        let range = |field: &str, v: f64, lo: f64, hi: f64| ck.range(field, v, lo, hi).map(|_| ());
        let count =
            |field: &str, v: usize, lo: usize, hi: usize| ck.count(field, v, lo, hi).map(|_| ());
        range("orbit_altitude_nmi", self.orbit_altitude_nmi, 50.0, 2000.0)?;
        range(
            "orbit_reference_radius_ft",
            self.orbit_reference_radius_ft,
            2.0e7,
            2.2e7,
        )?;
        range("q_limit_psf", self.q_limit_psf, 100.0, 3000.0)?;
        range(
            "k_q3_initial_lb_per_psf2_s",
            self.k_q3_initial_lb_per_psf2_s,
            0.0,
            1e6,
        )?;
        range("penalty_factor", self.penalty_factor, 1.0, 1e3)?;
        range(
            "penalty_max_lb_per_psf2_s",
            self.penalty_max_lb_per_psf2_s,
            0.0,
            1e9,
        )?;
        range("q_excess_tol_psf", self.q_excess_tol_psf, 1e-3, 100.0)?;
        range("smoothing_lb_s", self.smoothing_lb_s, 1e-6, 1e4)?;
        range("lag_s", self.lag_s, 0.05, 60.0)?;
        range("alpha_max_deg", self.alpha_max_deg, 0.0, 90.0)?;
        if let Some(p) = self.phi_max {
            range("phi_max", p, 0.01, 10.0)?;
        }
        range(
            "guess_rocket_ignition_s",
            self.guess_rocket_ignition_s,
            0.0,
            1e4,
        )?;
        range(
            "guess_airbreathing_shutdown_s",
            self.guess_airbreathing_shutdown_s,
            self.guess_rocket_ignition_s,
            1e4,
        )?;
        range("guess_phi", self.guess_phi, 0.0, 10.0)?;
        range(
            "guess_rocket_throttle",
            self.guess_rocket_throttle,
            0.01,
            0.9999,
        )?;
        if Leg3Cutoff::parse(&self.cutoff).is_none() {
            return Err(ConfigError::Invalid {
                file: file.into(),
                field: "leg3.cutoff".into(),
                message: format!("`{}` is not one of horizontal_speed, energy", self.cutoff),
            });
        }
        if RocketThrottleMap::parse(&self.rocket_throttle_map).is_none() {
            return Err(ConfigError::Invalid {
                file: file.into(),
                field: "leg3.rocket_throttle_map".into(),
                message: format!(
                    "`{}` is not one of sine_squared, seed",
                    self.rocket_throttle_map
                ),
            });
        }
        if !["tangent", "vertical"].contains(&self.guess_law.as_str()) {
            return Err(ConfigError::Invalid {
                file: file.into(),
                field: "leg3.guess_law".into(),
                message: format!("`{}` is not one of tangent, vertical", self.guess_law),
            });
        }
        range("guess_pitch_deg", self.guess_pitch_deg, 0.0, 80.0)?;

        count(
            "guess_shooting_iterations",
            self.guess_shooting_iterations,
            0,
            1000,
        )?;
        range("guess_alpha_max_deg", self.guess_alpha_max_deg, 0.0, 60.0)?;
        range(
            "guess_alpha_min_deg",
            self.guess_alpha_min_deg,
            -60.0,
            self.guess_alpha_max_deg,
        )?;
        range(
            "guess_min_time_to_go_s",
            self.guess_min_time_to_go_s,
            1.0,
            1000.0,
        )?;
        range(
            "guess_time_to_go_factor",
            self.guess_time_to_go_factor,
            0.5,
            5.0,
        )?;
        count("intervals", self.intervals, 4, 5000)?;
        range("max_step_s", self.max_step_s, 1e-3, 100.0)?;
        count("max_iterations", self.max_iterations, 0, 1_000_000)?;
        range("tol_radius_ft", self.tol_radius_ft, 1e-6, 1e5)?;
        range("tol_v_down_ft_s", self.tol_v_down_ft_s, 1e-8, 1e3)?;
        range("tol_optimality", self.tol_optimality, 1e-14, 1.0)?;
        count("quasi_newton", self.quasi_newton, 0, 1000)?;
        range("continuation_factor", self.continuation_factor, 1.0, 1e6)?;
        count("restarts", self.restarts, 0, 1000)?;
        count(
            "continuation_iterations",
            self.continuation_iterations,
            0,
            1_000_000,
        )?;
        range(
            "scale_throttle_control",
            self.scale_throttle_control,
            1e-4,
            10.0,
        )?;
        range("scale_alpha_deg", self.scale_alpha_deg, 1e-3, 30.0)?;
        range(
            "scale_rocket_throttle_control",
            self.scale_rocket_throttle_control,
            1e-4,
            10.0,
        )?;
        range("switch_time_ref_s", self.switch_time_ref_s, 1e-3, 1e4)?;
        range("max_time_s", self.max_time_s, 10.0, 1e5)?;
        Ok(())
    }

    /// Target orbit radius r_targ \[ft\].
    pub fn r_target_ft(&self) -> f64 {
        self.orbit_reference_radius_ft + self.orbit_altitude_nmi * FT_PER_NMI
    }

    /// The cutoff of `cutoff` (the default for an unknown name, which
    /// [`Leg3Section::validate`] refuses).
    pub fn cutoff_kind(&self) -> Leg3Cutoff {
        Leg3Cutoff::parse(&self.cutoff).unwrap_or_default()
    }

    /// The rocket throttle map of `rocket_throttle_map` (the default for an
    /// unknown name, which [`Leg3Section::validate`] refuses).
    pub fn rocket_map(&self) -> RocketThrottleMap {
        RocketThrottleMap::parse(&self.rocket_throttle_map).unwrap_or_default()
    }
}

/// The cutoff function Omega_3 of leg 3 (the leg ends where it first
/// reaches zero).
///
/// * `HorizontalSpeed` (Eq V.95): `(v1^2 + (v2 + omega r cos mu)^2 -
///   V_c^2)/V_c^2`, the inertial horizontal speed reaching the circular speed
///   of the target orbit. It also fires at the perigee of any transfer orbit
///   whose perigee speed exceeds V_c (every Hohmann-type transfer from below
///   r_targ), so a two-burn ascent is admissible only while the first burn
///   ends below V_c horizontally.
/// * `Energy`: `2 (E - E_targ)/V_c^2`, `E = v_i^2/2 - mu/r` with the
///   inertial speed `v_i` (v3 included), `E_targ = -mu/(2 r_targ) = -V_c^2/2`.
///   Constant on a coast, below E_targ on any transfer orbit with apogee at
///   r_targ and perigee below it, so it fires only on the final burn. With
///   Psi_3 = 0 (r = r_targ, v3 = 0) both cutoffs end the leg in the same
///   state: `E = E_targ` at r_targ with zero radial speed is `v_i = V_c`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Leg3Cutoff {
    /// Eq V.95: inertial horizontal speed = V_c.
    #[default]
    HorizontalSpeed,
    /// Specific orbital energy = the target orbit's.
    Energy,
}

impl Leg3Cutoff {
    /// The cutoff named `horizontal_speed` or `energy`.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "horizontal_speed" => Some(Self::HorizontalSpeed),
            "energy" => Some(Self::Energy),
            _ => None,
        }
    }
}

/// Parameterisation of the rocket throttle `Phi_R` by the solver's third
/// control.
///
/// * `Seed`: the control is the seed's `u_R`, `Phi_R = 1/(1 + u_R^2)` (Eq
///   V.92). `Phi_R = 1` at `u_R = 0`, but `Phi_R = 0` (a coast) only as
///   `|u_R| -> infinity`, where `dPhi_R/du_R ~ -2/u_R^3`: a descent toward a
///   coast slows down without ever arriving.
/// * `SineSquared`: the control is `w_R`, `Phi_R = sin^2 w_R`, i.e. the seed's
///   map composed with `u_R = cot w_R` (`1/(1 + cot^2 w) = sin^2 w`), so the
///   model is the same Eq V.92 model fed `u_R = cot w_R`. Coast at `w_R = 0`,
///   full thrust at `w_R = pi/2`, both at finite control and both smooth
///   extrema (`dPhi_R/dw_R = sin 2 w_R`): an optimum on either throttle bound
///   is a regular stationary point with curvature (as `Phi_a = u_a^2`, Eq
///   V.91, makes an air-breathing shutdown one). The set of reachable
///   throttles is the same closed `[0, 1]`; the seed map reaches only `(0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RocketThrottleMap {
    /// `Phi_R = sin^2 w_R` (model fed `u_R = cot w_R`).
    #[default]
    SineSquared,
    /// `Phi_R = 1/(1 + u_R^2)` (Eq V.92), the control is `u_R`.
    Seed,
}

/// Smallest `|sin w_R|` fed to `cot w_R` (the `SineSquared` map): `|u_R| <=
/// 1e60`, so `(1 + u_R^2)^2` stays finite in the model; `Phi_R <= 1e-120`
/// there, i.e. zero.
const SIN_FLOOR: f64 = 1e-60;

impl RocketThrottleMap {
    /// The map named `sine_squared` or `seed`.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "sine_squared" => Some(Self::SineSquared),
            "seed" => Some(Self::Seed),
            _ => None,
        }
    }

    /// The seed's `u_R` fed to the model, and `du_R/dc`, for the solver's
    /// control `c`.
    pub fn model_u_r(self, c: f64) -> (f64, f64) {
        match self {
            Self::Seed => (c, 1.0),
            Self::SineSquared => {
                let (s, co) = c.sin_cos();
                let s = if s.abs() < SIN_FLOOR {
                    SIN_FLOOR.copysign(s)
                } else {
                    s
                };
                let u = co / s;
                // d cot w / dw = -1/sin^2 w = -(1 + cot^2 w)
                (u, -(1.0 + u * u))
            }
        }
    }

    /// The same for a dual number (the Jacobian checks).
    pub fn model_u_r_generic<D: hsv_dynamics::eom::Scalar>(self, c: D) -> D {
        match self {
            Self::Seed => c,
            Self::SineSquared => c.cos() / c.sin(),
        }
    }

    /// The rocket throttle `Phi_R` of control `c`.
    pub fn throttle(self, c: f64) -> f64 {
        match self {
            Self::Seed => 1.0 / (1.0 + c * c),
            Self::SineSquared => c.sin().powi(2),
        }
    }

    /// The control giving throttle `phi` in `[0, 1]` (the non-negative
    /// branch: `u_R = sqrt(1/Phi_R - 1)`, `w_R = asin(sqrt(Phi_R))`).
    pub fn control(self, phi: f64) -> f64 {
        let phi = phi.clamp(0.0, 1.0);
        match self {
            Self::Seed => (1.0 / phi - 1.0).max(0.0).sqrt(),
            Self::SineSquared => phi.sqrt().asin(),
        }
    }
}

/// Errors of a leg-3 set-up or solve (one line each).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Leg3Error {
    /// The initial state is not usable.
    #[error("leg 3: initial state: {0}")]
    InitialState(String),
    /// The guidance-law guess does not reach the cutoff.
    #[error(
        "leg 3: guess: the guidance law does not reach the circular speed {v_circ:.1} ft/s by max_time_s = {t_max} (inertial horizontal speed {v:.1} ft/s, altitude {h:.0} ft, mass {m_lb:.0} lb at t = {t:.1} s): the orbit is unreachable from this guess"
    )]
    Unreachable {
        /// Circular speed [ft/s].
        v_circ: f64,
        /// Time limit \[s\].
        t_max: f64,
        /// Inertial horizontal speed reached [ft/s].
        v: f64,
        /// Altitude \[ft\].
        h: f64,
        /// Mass \[lb\].
        m_lb: f64,
        /// Time \[s\].
        t: f64,
    },
    /// Solver failure without a usable iterate.
    #[error("leg 3: solver: {0}")]
    Solve(String),
}

/// The leg-3 optimal control problem (see the module docs).
#[derive(Debug)]
pub struct Leg3Problem {
    /// The trimmed 7-state models of the three phases (engines air /
    /// air + rocket / rocket).
    pub models: [Model7<Vehicle>; 3],
    ctx: RefCell<EvalContext>,
    /// Initial state (9).
    pub x0: [f64; N],
    /// Target radius r_targ \[ft\].
    pub r_target_ft: f64,
    /// Circular speed at r_targ, `sqrt(mu / r_targ)` [ft/s].
    pub v_circ_ft_s: f64,
    /// Q_D \[psf\].
    pub q_limit_psf: f64,
    /// Smoothing weight K_s [lb/s].
    pub k_s: f64,
    /// Command lag T \[s\].
    pub lag_s: f64,
    /// Largest equivalence ratio [-].
    pub phi_max: f64,
    /// Ceiling on the flown alpha \[rad\] (the third inequality, weighted by Q/Q_D).
    pub alpha_max_rad: f64,
    /// Forward-integration limit \[s\].
    pub max_time_s: f64,
    /// Constraint tolerances (ft, ft/s), used as the solver's constraint
    /// scales (a Cell: the continuation stage loosens them).
    tol: std::cell::Cell<[f64; 2]>,
    /// Switch-time reference magnitude \[s\].
    pub switch_time_ref_s: f64,
    /// Reference sizes of the controls `(u_a,c [-], alpha_c [rad], u_R [-])`.
    pub control_scales: [f64; M],
    /// Reference cost \[lb\].
    pub cost_ref_lb: f64,
    /// Rocket throttle parameterisation of the third control.
    pub rocket_map: RocketThrottleMap,
    /// The cutoff function Omega_3.
    pub cutoff_kind: Leg3Cutoff,
    /// Gravitational parameter of the model's planet [ft^3/s^2].
    pub mu_ft3_s2: f64,
    /// Reference duration \[s\].
    pub time_ref_s: f64,
    /// The rocket ignition pinned at the leg start (the active bound
    /// `t_ign >= 0`): the problem then has one switch time, the air-breathing
    /// shutdown, and phases 0, 1 are the engine phases 1, 2 of the module
    /// docs. See [`Leg3Problem::pin_ignition`].
    ignition_pinned: std::cell::Cell<bool>,
}

impl Leg3Problem {
    /// The problem from a vehicle, an atmosphere, the initial state (the
    /// legs' 9-state layout) and the `[leg3]` settings. The planet is
    /// `hsv_dynamics`' default (inverse-square gravity, rotating Earth,
    /// altitude above `R_REF_FT`).
    pub fn new(vehicle: Vehicle, atmosphere: Atmosphere, x0: [f64; N], s: &Leg3Section) -> Self {
        let model = |airbreathing: bool, rocket: bool| {
            Model7::new(
                vehicle.clone(),
                ModelOptions {
                    atmosphere,
                    engines: Engines {
                        airbreathing,
                        rocket,
                    },
                    elevon: ElevonMode::Trim,
                    ..ModelOptions::default()
                },
            )
        };
        let models = [model(true, false), model(true, true), model(false, true)];
        let phi_max = s.phi_max.unwrap_or(vehicle.limits.phi_max);
        let r_t = s.r_target_ft();
        let mu = models[0].options.planet.gravity.mu_ft3_s2;
        Self {
            models,
            ctx: RefCell::new(EvalContext::new()),
            x0,
            r_target_ft: r_t,
            v_circ_ft_s: (mu / r_t).sqrt(),
            q_limit_psf: s.q_limit_psf,
            k_s: s.smoothing_lb_s,
            lag_s: s.lag_s,
            phi_max,
            alpha_max_rad: deg_to_rad(s.alpha_max_deg),
            max_time_s: s.max_time_s,
            tol: std::cell::Cell::new([s.tol_radius_ft, s.tol_v_down_ft_s]),
            switch_time_ref_s: s.switch_time_ref_s,
            control_scales: [
                s.scale_throttle_control,
                deg_to_rad(s.scale_alpha_deg),
                s.scale_rocket_throttle_control,
            ],
            cost_ref_lb: 1.0e4,
            rocket_map: s.rocket_map(),
            cutoff_kind: s.cutoff_kind(),
            mu_ft3_s2: mu,
            time_ref_s: 100.0,
            ignition_pinned: std::cell::Cell::new(false),
        }
    }

    /// Pin (or free) the rocket ignition at the leg start. Pinned, the
    /// problem's switch times are `(t_off)` only and its phase `k` is the
    /// engine phase `k + 1` (both engines, then rocket).
    pub fn pin_ignition(&self, pinned: bool) {
        self.ignition_pinned.set(pinned);
    }

    /// Whether the rocket ignition is pinned at the leg start.
    pub fn ignition_pinned(&self) -> bool {
        self.ignition_pinned.get()
    }

    /// Engine phase (0 air-breathing, 1 both, 2 rocket) of a solver phase.
    pub fn engine_phase(&self, phase: usize) -> usize {
        (phase + self.ignition_pinned() as usize).min(2)
    }

    /// The solver's switch times from the two engine times
    /// `[t_ign, t_off]` (drops `t_ign` when pinned).
    pub fn solver_switches(&self, sw: [f64; 2]) -> Vec<f64> {
        if self.ignition_pinned() {
            vec![sw[1]]
        } else {
            sw.to_vec()
        }
    }

    /// The two engine times `[t_ign, t_off]` from the solver's switch times.
    pub fn engine_switches(&self, sw: &[f64]) -> [f64; 2] {
        if self.ignition_pinned() {
            [0.0, sw[0]]
        } else {
            [sw[0], sw[1]]
        }
    }

    /// The 7-state model's state and control `(u_a, u_R, alpha)` (the
    /// flown throttle and alpha, `u_R` of the rocket control `c` through
    /// [`RocketThrottleMap::model_u_r`]) and `du_R/dc`.
    fn split(&self, x: &[f64], c_r: f64) -> (State7, Control7, f64) {
        let (u_r, du) = self.rocket_map.model_u_r(c_r);
        (
            State7::from_column_slice(&x[..7]),
            Control7::new(x[8], u_r, x[7]),
            du,
        )
    }

    /// The state derivative (9) over any dual-number type (the Jacobian
    /// checks): [`Problem::dynamics`] through [`Model7::f_generic`].
    pub fn dynamics_generic<D: hsv_dynamics::eom::Scalar>(
        &self,
        x: &[D; N],
        u: &[D; M],
        phase: usize,
    ) -> [D; N] {
        let x7: [D; 7] = std::array::from_fn(|i| x[i]);
        let u7 = [x[8], self.rocket_map.model_u_r_generic(u[2]), x[7]];
        let f7 = self
            .model(phase)
            .f_generic(&x7, &u7, &mut self.ctx.borrow_mut());
        let lag = D::from(self.lag_s);
        std::array::from_fn(|i| match i {
            7 => (u[1] - x[7]) / lag,
            8 => (u[0] - x[8]) / lag,
            _ => f7[i],
        })
    }

    /// The rocket throttle `Phi_R` of a control vector `(u_a,c, alpha_c, c_R)`.
    pub fn rocket_throttle(&self, u: &[f64]) -> f64 {
        self.rocket_map.throttle(u[2])
    }

    /// Constraint tolerances in force (ft, ft/s).
    pub fn tolerances(&self) -> [f64; 2] {
        self.tol.get()
    }

    /// Set the constraint tolerances (ft, ft/s), i.e. the solver's constraint scales.
    pub fn set_tolerances(&self, tol: [f64; 2]) {
        self.tol.set(tol);
    }

    /// The model of a solver phase (engine phase 0 air-breathing, 1 both, 2
    /// rocket; shifted by one when the ignition is pinned).
    pub fn model(&self, phase: usize) -> &Model7<Vehicle> {
        &self.models[self.engine_phase(phase)]
    }

    /// Q \[psf\] and dQ/dx (9).
    pub fn q_and_grad(&self, x: &[f64]) -> (f64, [f64; N]) {
        let o = &self.models[0].options;
        let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
        let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
        let rho = at.density_slug_ft3;
        let mut g = [0.0; N];
        g[0] = 0.5 * at.drho_dh * vv;
        g[3] = rho * x[3];
        g[4] = rho * x[4];
        g[5] = rho * x[5];
        (0.5 * rho * vv, g)
    }

    /// Inertial horizontal velocity `(v1, v2 + omega r cos mu)` [ft/s] (Eq V.95).
    pub fn inertial_horizontal(&self, x: &[f64]) -> (f64, f64) {
        let w = self.models[0].options.planet.omega_rad_s;
        (x[3], x[4] + w * x[0] * x[2].cos())
    }

    /// Inertial speed `|v + omega x R|` [ft/s].
    pub fn inertial_speed_ft_s(&self, x: &[f64]) -> f64 {
        let (a, b) = self.inertial_horizontal(x);
        (a * a + b * b + x[5] * x[5]).sqrt()
    }

    /// Mach number.
    pub fn mach(&self, x: &[f64]) -> f64 {
        let o = &self.models[0].options;
        let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
        (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt() / at.speed_of_sound_ft_s
    }

    /// Propellant used since the leg start \[lb\].
    pub fn propellant_lb(&self, x: &[f64]) -> f64 {
        (self.x0[6] - x[6]) * G0_FT_S2
    }

    /// Trim statistics accumulated by the problem's evaluation context.
    pub fn trim_stats(&self) -> hsv_dynamics::TrimStats {
        self.ctx.borrow().trim
    }

    /// The out-of-range table evaluations logged (one line).
    pub fn out_of_range_summary(&self) -> String {
        self.ctx.borrow().log.to_string()
    }

    fn smoothing(&self, x: &[f64], u: &[f64]) -> (f64, [f64; 2]) {
        super::problem::command_smoothing(self.k_s, x, u)
    }
}

impl Problem for Leg3Problem {
    fn n_states(&self) -> usize {
        N
    }
    fn n_controls(&self) -> usize {
        M
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn n_switches(&self) -> usize {
        NS - self.ignition_pinned() as usize
    }
    fn n_inequalities(&self) -> usize {
        3
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(&self.x0);
    }
    fn dynamics(&self, _t: f64, x: &[f64], u: &[f64], phase: usize, f: &mut [f64]) {
        let (x7, u7, _) = self.split(x, u[2]);
        let f7 = self.model(phase).f(&x7, &u7, &mut self.ctx.borrow_mut());
        f[..7].copy_from_slice(f7.as_slice());
        f[7] = (u[1] - x[7]) / self.lag_s;
        f[8] = (u[0] - x[8]) / self.lag_s;
    }
    fn dynamics_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        phase: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        let (x7, u7, du_r) = self.split(x, u[2]);
        let e = self.model(phase).eval(&x7, &u7, &mut self.ctx.borrow_mut());
        for r in 0..7 {
            for c in 0..7 {
                fx[r * N + c] = e.fx[(r, c)];
            }
            fx[r * N + 7] = e.fu[(r, 2)];
            fx[r * N + 8] = e.fu[(r, 0)];
            fu[r * M + 2] = e.fu[(r, 1)] * du_r;
        }
        fx[7 * N + 7] = -1.0 / self.lag_s;
        fx[8 * N + 8] = -1.0 / self.lag_s;
        fu[7 * M + 1] = 1.0 / self.lag_s;
        fu[8 * M] = 1.0 / self.lag_s;
    }
    fn running_cost(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize) -> f64 {
        self.smoothing(x, u).0
    }
    fn running_cost_gradients(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        lx: &mut [f64],
        lu: &mut [f64],
    ) {
        super::problem::command_smoothing_gradients(self.smoothing(x, u).1, lx, lu);
    }
    fn inequalities(&self, _t: f64, x: &[f64], _u: &[f64], phase: usize, c: &mut [f64]) {
        c[0] = if self.engine_phase(phase) < 2 {
            (x[8] * x[8] - self.phi_max) / PHI_PEN_SCALE
        } else {
            -1.0
        };
        let (q, _) = self.q_and_grad(x);
        c[1] = q - self.q_limit_psf;
        c[2] = (x[7] - self.alpha_max_rad) / ALPHA_CEIL_SCALE_RAD * (q / self.q_limit_psf);
    }
    fn inequality_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        _u: &[f64],
        phase: usize,
        cx: &mut [f64],
        _cu: &mut [f64],
    ) {
        if self.engine_phase(phase) < 2 {
            cx[8] = 2.0 * x[8] / PHI_PEN_SCALE;
        }
        let (q, qx) = self.q_and_grad(x);
        cx[N..2 * N].copy_from_slice(&qx);
        // c_2 = a w, a = (alpha - alpha_max)/scale, w = Q/Q_D
        let a = (x[7] - self.alpha_max_rad) / ALPHA_CEIL_SCALE_RAD;
        for (c, g) in cx[2 * N..3 * N].iter_mut().zip(qx) {
            *c = a * g / self.q_limit_psf;
        }
        cx[2 * N + 7] += q / self.q_limit_psf / ALPHA_CEIL_SCALE_RAD;
    }
    fn terminal_cost(&self, _t: f64, x: &[f64]) -> f64 {
        self.propellant_lb(x)
    }
    fn terminal_cost_gradient(&self, _t: f64, _x: &[f64], phi_x: &mut [f64]) -> f64 {
        phi_x[6] = -G0_FT_S2;
        0.0
    }
    fn cutoff(&self, _t: f64, x: &[f64]) -> f64 {
        let (a, b) = self.inertial_horizontal(x);
        let vc2 = self.v_circ_ft_s * self.v_circ_ft_s;
        match self.cutoff_kind {
            Leg3Cutoff::HorizontalSpeed => (a * a + b * b - vc2) / vc2,
            Leg3Cutoff::Energy => {
                // 2 (E - E_targ) / V_c^2, E = v_i^2/2 - mu/r, E_targ = -mu/(2 r_targ) = -V_c^2/2
                (a * a + b * b + x[5] * x[5] - 2.0 * self.mu_ft3_s2 / x[0] + vc2) / vc2
            }
        }
    }
    fn cutoff_gradient(&self, _t: f64, x: &[f64], omega_x: &mut [f64]) -> f64 {
        // Eq V.111 (Omega_3x), divided by V_c^2
        let w = self.models[0].options.planet.omega_rad_s;
        let (a, b) = self.inertial_horizontal(x);
        let vc2 = self.v_circ_ft_s * self.v_circ_ft_s;
        omega_x[0] = 2.0 * b * w * x[2].cos() / vc2;
        omega_x[2] = -2.0 * b * w * x[0] * x[2].sin() / vc2;
        omega_x[3] = 2.0 * a / vc2;
        omega_x[4] = 2.0 * b / vc2;
        if self.cutoff_kind == Leg3Cutoff::Energy {
            omega_x[0] += 2.0 * self.mu_ft3_s2 / (x[0] * x[0]) / vc2;
            omega_x[5] = 2.0 * x[5] / vc2;
        }
        0.0
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        psi[0] = x[0] - self.r_target_ft;
        psi[1] = x[5];
    }
    fn constraints_jacobian(&self, _t: f64, _x: &[f64], psi_x: &mut [f64], _psi_t: &mut [f64]) {
        // Eq V.114
        psi_x[0] = 1.0;
        psi_x[N + 5] = 1.0;
    }
    fn max_time(&self) -> f64 {
        self.max_time_s
    }
    fn scales(&self) -> Scales {
        Scales {
            states: vec![1.0e4, 1.0e-3, 1.0e-3, 1.0e3, 1.0e2, 1.0e2, 1.0e2, 0.02, 0.1],
            controls: self.control_scales.to_vec(),
            constraints: self.tol.get().to_vec(),
            params: vec![self.switch_time_ref_s; self.n_switches()],
            cost: self.cost_ref_lb,
            time: self.time_ref_s,
        }
    }
    fn constraint_names(&self) -> Vec<String> {
        vec!["radius_minus_target_ft".into(), "v_down_ft_s".into()]
    }
}

/// The leg-3 initial state (9) from a config `[initial_state]` (alpha and
/// equivalence ratio default to 1 deg and the guess's `guess_phi`).
pub fn initial_state_from(s: &InitialState, sec: &Leg3Section) -> [f64; N] {
    [
        s.radius_ft,
        deg_to_rad(s.longitude_deg),
        deg_to_rad(s.latitude_deg),
        s.v_north_ft_s,
        s.v_east_ft_s,
        s.v_down_ft_s,
        lbm_to_slug(s.mass_lb),
        deg_to_rad(s.alpha_deg.unwrap_or(1.0)),
        s.phi.unwrap_or(sec.guess_phi).max(0.0).sqrt(),
    ]
}

/// The phase of time `t` for switch times `sw` (the number passed).
fn phase_of(t: f64, sw: &[f64]) -> usize {
    sw.iter().filter(|s| **s <= t).count()
}

/// Commands of the guess's guidance law at `(t, x)`: `(u_a,c, alpha_c, u_R)`.
///
/// Alpha: a linear-acceleration ("linear tangent"-like) vertical guidance
/// toward `r_targ` with zero radial speed at the time-to-go, `a_up = 6 (h_t
/// - h - hdot t_go)/t_go^2 + 2 hdot / t_go`, with `t_go` from the rocket
/// equation for the missing inertial horizontal speed at the current mass and
/// the guess's rocket thrust, of which only the horizontal part counts (at
/// least `guess_min_time_to_go_s`); the alpha that gives
/// that vertical acceleration is found by one Newton step on the model's own
/// `v3' (alpha)` from the flown alpha, clamped.
fn guidance(p: &Leg3Problem, s: &Leg3Section, x: &[f64; N]) -> [f64; M] {
    let t_go_min = s.guess_min_time_to_go_s;
    let throttle = s.guess_rocket_throttle;
    let c_r = p.rocket_map.control(throttle);
    let u_r = p.rocket_map.model_u_r(c_r).0;
    let ua = s.guess_phi.max(0.0).sqrt();
    let rk = p.models[0].vehicle.rocket;
    let o = &p.models[0].options;
    let h = x[0] - o.planet.r_ref_ft;
    let h_t = p.r_target_ft - o.planet.r_ref_ft;
    let hdot = -x[5];
    let (a, b) = p.inertial_horizontal(x);
    let dv = (p.v_circ_ft_s - a.hypot(b)).max(0.0);
    let ve = rk.isp_s * G0_FT_S2;
    let mdot = throttle * rk.thrust_max_lbf / ve;
    // thrust angle above the local horizontal: only its cosine accelerates
    let theta = (-x[5] / x[3].hypot(x[4])).atan() + x[7];
    let ve_h = ve * theta.cos().max(0.5);
    let t_go = (s.guess_time_to_go_factor * x[6] / mdot * (1.0 - (-dv / ve_h).exp())).max(t_go_min);
    let a_up = 6.0 * (h_t - h - hdot * t_go) / (t_go * t_go) + 2.0 * hdot / t_go;
    let alpha_flown = x[7];
    let x7 = State7::from_column_slice(&x[..7]);
    // slope and value of v3'(alpha) with both engines (full guess thrust)
    let u7 = Control7::new(x[8], u_r, alpha_flown);
    let e = p.models[1].eval(&x7, &u7, &mut p.ctx.borrow_mut());
    let slope = e.fu[(5, 2)];
    let step = if slope.abs() > 1e-9 {
        ((-a_up - e.f[5]) / slope).clamp(-deg_to_rad(3.0), deg_to_rad(3.0))
    } else {
        0.0
    };
    let alpha = (alpha_flown + step).clamp(
        deg_to_rad(s.guess_alpha_min_deg),
        deg_to_rad(s.guess_alpha_max_deg),
    );
    [ua, alpha, c_r]
}

/// A guess flight: the commands held over each 0.5 s RK4 step of the
/// leg's own phased dynamics (guess switch times) from `x0` to the cutoff.
struct Flight {
    /// Commands at t = 0, 0.5, 1, ... s.
    hist: Vec<[f64; M]>,
    /// State at the cutoff.
    x: [f64; N],
    /// Time of the cutoff \[s\].
    t: f64,
    /// Largest |latitude| on the way \[rad\].
    max_abs_lat: f64,
}

/// RK4 step of the guess flights \[s\].
const GUESS_DT: f64 = 0.5;

fn fly(
    p: &Leg3Problem,
    s: &Leg3Section,
    law: &mut dyn FnMut(f64, &[f64; N]) -> [f64; M],
) -> Result<Flight, Leg3Error> {
    let sw = p.solver_switches([s.guess_rocket_ignition_s, s.guess_airbreathing_shutdown_s]);
    let dt = GUESS_DT;
    let mut x = p.x0;
    let mut t = 0.0;
    let mut hist: Vec<[f64; M]> = Vec::new();
    let mut max_abs_lat: f64 = 0.0;
    let fail = |x: &[f64; N], t: f64| {
        let (a, b) = p.inertial_horizontal(x);
        Leg3Error::Unreachable {
            v_circ: p.v_circ_ft_s,
            t_max: p.max_time_s,
            v: a.hypot(b),
            h: x[0] - p.models[0].options.planet.r_ref_ft,
            m_lb: x[6] * G0_FT_S2,
            t,
        }
    };
    loop {
        let u = law(t, &x);
        hist.push(u);
        max_abs_lat = max_abs_lat.max(x[2].abs());
        if p.cutoff(t, &x) >= 0.0 {
            break;
        }
        if t > p.max_time_s || x.iter().any(|v| !v.is_finite()) || x[0] < p.x0[0] - 1.0e5 {
            return Err(fail(&x, t));
        }
        let mut k = [[0.0; N]; 4];
        let mut y = [0.0; N];
        let stages = [0.0, 0.5, 0.5, 1.0];
        for st in 0..4 {
            for i in 0..N {
                y[i] = if st == 0 {
                    x[i]
                } else {
                    x[i] + stages[st] * dt * k[st - 1][i]
                };
            }
            let ts = t + stages[st] * dt;
            p.dynamics(ts, &y, &u, phase_of(t + 0.5 * dt, &sw), &mut k[st]);
        }
        for i in 0..N {
            x[i] += dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        }
        t += dt;
    }
    Ok(Flight {
        hist,
        x,
        t,
        max_abs_lat,
    })
}

/// Commands of the linear-tangent guess at `(t, x)`: air-breathing
/// `guess_phi`, rocket throttle `guess_rocket_throttle`, and alpha pointing
/// the thrust (the body axis) at the pitch `theta` above the local
/// horizontal of the linear-tangent law, `tan(theta) = tan(theta0) (1 -
/// t/t1)` (the optimal vacuum steering of a flat-Earth ascent):
/// `alpha_c = theta - gamma` within `[guess_alpha_min_deg,
/// guess_alpha_max_deg]`.
fn tangent_law(s: &Leg3Section, theta0: f64, t1: f64, t: f64, x: &[f64; N]) -> [f64; M] {
    let ua = s.guess_phi.max(0.0).sqrt();
    let c_r = s.rocket_map().control(s.guess_rocket_throttle);
    let gamma = (-x[5] / x[3].hypot(x[4])).atan();
    let theta = (theta0.tan() * (1.0 - t / t1)).atan();
    let alpha = (theta - gamma).clamp(
        deg_to_rad(s.guess_alpha_min_deg),
        deg_to_rad(s.guess_alpha_max_deg),
    );
    [ua, alpha, c_r]
}

/// The linear-tangent guess ([`tangent_law`]) with its two free numbers,
/// the initial thrust pitch theta0 and the time t1 at which the pitch
/// crosses the horizontal, found by a damped Newton iteration
/// (finite-difference Jacobian) on the cutoff residuals `(r - r_targ, v3)`,
/// at most `guess_shooting_iterations` iterations from theta0 =
/// `guess_pitch_deg` and t1 = the rocket-equation burn time of the missing
/// inertial speed; the best flight found is returned (the solver removes
/// what is left).
fn tangent_flight(p: &Leg3Problem, s: &Leg3Section) -> Result<(Flight, [f64; 2]), Leg3Error> {
    let run = |th: f64, t1: f64| fly(p, s, &mut |t, x| tangent_law(s, th, t1, t, x));
    // residuals scaled: 10 kft, 100 ft/s
    let res = |f: &Flight| [(f.x[0] - p.r_target_ft) / 1.0e4, f.x[5] / 100.0];
    let norm = |r: [f64; 2]| r[0].hypot(r[1]);
    let rk = p.models[0].vehicle.rocket;
    let ve = rk.isp_s * G0_FT_S2;
    let mdot = s.guess_rocket_throttle * rk.thrust_max_lbf / ve;
    let (a, b) = p.inertial_horizontal(&p.x0);
    let dv = (p.v_circ_ft_s - a.hypot(b)).max(100.0);
    let t_burn = p.x0[6] / mdot * (1.0 - (-dv / ve).exp());
    let lo = [deg_to_rad(0.0), 10.0];
    let hi = [deg_to_rad(80.0), p.max_time_s];
    let mut z = [deg_to_rad(s.guess_pitch_deg), t_burn];
    let mut best = run(z[0], z[1])?;
    let mut r = res(&best);
    for _ in 0..s.guess_shooting_iterations {
        if norm(r) < 1e-4 {
            break;
        }
        let h = [deg_to_rad(0.05), 0.5];
        let mut jac = [[0.0; 2]; 2];
        for j in 0..2 {
            let mut zz = z;
            zz[j] += h[j];
            let rr = res(&run(zz[0], zz[1])?);
            for i in 0..2 {
                jac[i][j] = (rr[i] - r[i]) / h[j];
            }
        }
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        if det.abs() < 1e-300 || !det.is_finite() {
            break;
        }
        let dz = [
            -(jac[1][1] * r[0] - jac[0][1] * r[1]) / det,
            -(-jac[1][0] * r[0] + jac[0][0] * r[1]) / det,
        ];
        // damped: halve until the residual falls (or give up)
        let mut lam = 1.0;
        let mut improved = false;
        for _ in 0..10 {
            let zn = [
                (z[0] + lam * dz[0]).clamp(lo[0], hi[0]),
                (z[1] + lam * dz[1]).clamp(lo[1], hi[1]),
            ];
            if let Ok(f) = run(zn[0], zn[1]) {
                let rn = res(&f);
                if norm(rn) < norm(r) {
                    z = zn;
                    r = rn;
                    best = f;
                    improved = true;
                    break;
                }
            }
            lam *= 0.5;
        }
        if !improved {
            break;
        }
    }
    Ok((best, z))
}

/// The guess: the guidance law of `guess_law` flown (RK4, 0.5 s) through the
/// leg's own phased dynamics with the guess switch times, to the cutoff; the
/// command history becomes the solver's `intervals` control nodes.
///
/// * `tangent` (default): `tangent_law`, its initial pitch and zero-pitch
///   time shot to the orbit conditions (`tangent_flight`);
/// * `vertical`: the linear-acceleration vertical guidance (`guidance`).
pub fn build_guess(p: &Leg3Problem, s: &Leg3Section) -> Result<Guess, Leg3Error> {
    let f = if s.guess_law == "vertical" {
        fly(p, s, &mut |_t, x| guidance(p, s, x))?
    } else {
        tangent_flight(p, s)?.0
    };
    let lat = rad_to_deg(f.max_abs_lat);
    if lat > APEX_LATITUDE_MAX_DEG {
        let (apex, _) = pole_clearance(p, &p.x0);
        return Err(Leg3Error::InitialState(format!(
            "the guess path reaches latitude {lat:.2} deg (orbit inclination {apex:.2} deg), within {:.0} deg of the pole where the (longitude, latitude) chart is singular; start leg 3 on a heading further from the pole",
            90.0 - APEX_LATITUDE_MAX_DEG
        )));
    }
    let sw = p.solver_switches([s.guess_rocket_ignition_s, s.guess_airbreathing_shutdown_s]);
    let hist = f.hist;
    let dt = GUESS_DT;
    let t_f = f.t.max(dt);
    let interp = |tt: f64, u: &mut [f64]| {
        let sidx = (tt / dt).clamp(0.0, (hist.len() - 1) as f64);
        let i0 = (sidx.floor() as usize).min(hist.len() - 1);
        let i1 = (i0 + 1).min(hist.len() - 1);
        let w = sidx - i0 as f64;
        for j in 0..M {
            u[j] = hist[i0][j] + w * (hist[i1][j] - hist[i0][j]);
        }
    };
    Ok(Guess {
        controls: ControlHistory::uniform(M, t_f, s.intervals, interp),
        switches: sw,
        params: vec![],
    })
}

/// Solver options of leg 3 from the `[leg3]` settings.
pub fn options_of(s: &Leg3Section) -> SolverOptions {
    SolverOptions {
        method: Method::Rk4Discrete {
            max_step: s.max_step_s,
        },
        weighting: Weighting::Identity,
        max_iterations: s.max_iterations,
        tol_constraints: 1.0,
        tol_optimality: s.tol_optimality,
        refinements: 0,
        quasi_newton: s.quasi_newton,
        adapt_v: true,
        merit_rho: 1.0,
        penalty: PenaltySchedule {
            initial_gain: s.k_q3_initial_lb_per_psf2_s,
            factor: s.penalty_factor,
            max_gain: s.penalty_max_lb_per_psf2_s,
            tol: s.q_excess_tol_psf,
            ..PenaltySchedule::default()
        },
        ..SolverOptions::default()
    }
}

/// A set-up leg 3: problem, guess, solver options.
#[derive(Debug)]
pub struct Leg3Setup {
    /// The `[leg3]` settings.
    pub section: Leg3Section,
    /// The problem.
    pub problem: Leg3Problem,
    /// The initial guess (guidance law).
    pub guess: Guess,
    /// Solver options.
    pub options: SolverOptions,
    /// Leg 2 (with leg 1 inside it) when it was solved on the way
    /// ([`setup_config`] with `[start] previous_leg_config`).
    pub previous: Option<Box<super::LegSummary>>,
}

/// Where a path from state `x` (9) stands against the pole of the
/// (longitude, latitude) chart: `(apex latitude [deg], heading poleward)`.
///
/// The position moves on the great circle of the inertial velocity (central
/// gravity, thrust and lift in the trajectory plane: no bank), whose highest
/// latitude is the orbit inclination, `cos i = cos(mu) |sin(A_i)|` with the
/// inertial azimuth `A_i` of `(v1, v2 + omega r cos mu)`; the Earth's
/// rotation about the polar axis does not change latitudes. The chart's
/// `1/cos(mu)` and `tan(mu)` terms stay bounded unless the path heads
/// poleward toward an apex near 90 deg.
pub fn pole_clearance(p: &Leg3Problem, x: &[f64]) -> (f64, bool) {
    let (a, b) = p.inertial_horizontal(x);
    let sin_az = b / a.hypot(b).max(1e-300);
    let cos_i = (x[2].cos() * sin_az).abs().min(1.0);
    (rad_to_deg(cos_i.acos()), a * x[2].signum() > 0.0)
}

/// Highest latitude \[deg\] the guess path may reach: above, [`build_guess`]
/// (and so [`setup`]) refuses the start ([`pole_clearance`] gives the apex
/// of the whole great circle).
pub const APEX_LATITUDE_MAX_DEG: f64 = 89.0;

/// Check the initial state and build problem, guess and options.
pub fn setup(
    vehicle: Vehicle,
    atmosphere: Atmosphere,
    x0: [f64; N],
    section: &Leg3Section,
) -> Result<Leg3Setup, Leg3Error> {
    if x0.iter().any(|v| !v.is_finite()) {
        return Err(Leg3Error::InitialState(format!("not finite: {x0:?}")));
    }
    let problem = Leg3Problem::new(vehicle, atmosphere, x0, section);
    if problem.cutoff(0.0, &x0) >= 0.0 {
        let what = match problem.cutoff_kind {
            Leg3Cutoff::HorizontalSpeed => "the inertial horizontal speed",
            Leg3Cutoff::Energy => "the orbital energy (as a speed at r_targ)",
        };
        return Err(Leg3Error::InitialState(format!(
            "{what} is already at or above the circular speed {:.1} ft/s",
            problem.v_circ_ft_s
        )));
    }
    if x0[0] >= problem.r_target_ft {
        return Err(Leg3Error::InitialState(format!(
            "radius {:.0} ft is at or above the target orbit radius {:.0} ft",
            x0[0], problem.r_target_ft
        )));
    }
    let guess = build_guess(&problem, section)?;
    Ok(Leg3Setup {
        section: section.clone(),
        problem,
        guess,
        options: options_of(section),
        previous: None,
    })
}

/// Set up leg 3 from a validated `leg = 3` config: the vehicle and
/// atmosphere of `[vehicle]`, the initial state from `[initial_state]`, from
/// the last trajectory sample of a leg-2 MCAP history (`[start]
/// previous_leg_mcap`) or from leg 2 solved on the way (`[start]
/// previous_leg_config`, which solves leg 1 first when its own config says
/// so); then [`setup`].
pub fn setup_config(
    cfg: &LegConfig,
    observer: &mut dyn Observer,
) -> Result<Leg3Setup, super::LegError> {
    use super::LegError;
    let bad = |field: &str, message: String| -> LegError {
        ConfigError::Invalid {
            file: cfg.file.clone(),
            field: field.into(),
            message,
        }
        .into()
    };
    if cfg.leg != 3 {
        return Err(bad("leg", format!("{} is not 3", cfg.leg)));
    }
    let section = cfg
        .leg3
        .clone()
        .ok_or_else(|| bad("leg3", "missing [leg3] section".into()))?;
    let vehicle = super::vehicle_for(cfg)?;
    let atm = hsv_dynamics::atmosphere::AtmosphereKind::parse(&cfg.vehicle.atmosphere)
        .unwrap_or_default();
    let start = cfg.start.as_ref();
    let mut previous = None;
    let x0 = if let Some(s) = &cfg.initial_state {
        initial_state_from(s, &section)
    } else if let Some(mcap) = start.and_then(|s| s.previous_leg_mcap.as_ref()) {
        super::start_from_mcap(cfg, &cfg.dir.join(mcap))?
    } else if let Some(prev) = start.and_then(|s| s.previous_leg_config.as_ref()) {
        let path = cfg.dir.join(prev);
        let pcfg = LegConfig::load(&path)?;
        if pcfg.leg != 2 {
            return Err(bad(
                "start.previous_leg_config",
                format!(
                    "{} is a leg-{} config; leg 3 needs leg 2",
                    path.display(),
                    pcfg.leg
                ),
            ));
        }
        let (pst, sum) = super::solve_config_with_setup(pcfg, observer)?;
        if sum.solution.interrupted {
            // Ctrl-C while leg 2 was solving: report its best iterate
            return Err(LegError::PreviousInterrupted {
                file: cfg.file.clone(),
                next: 3,
                setup: Box::new(pst),
                summary: Box::new(sum),
            });
        }
        if sum.failure.is_some() || !sum.converged {
            return Err(LegError::Solve {
                file: cfg.file.clone(),
                leg: sum.leg,
                message: format!(
                    "the previous leg did not converge ({}); leg 3 not started",
                    sum.failure.as_deref().unwrap_or("iteration limit")
                ),
            });
        }
        let x = sum.x_final;
        previous = Some(Box::new(sum));
        x
    } else {
        return Err(bad(
            "initial_state",
            "leg 3 needs [initial_state] or [start]".into(),
        ));
    };
    let mut st =
        setup(vehicle, Atmosphere::new(atm), x0, &section).map_err(|source| LegError::Leg3 {
            file: cfg.file.clone(),
            source,
        })?;
    st.previous = previous;
    Ok(st)
}

/// Set up and solve a validated `leg = 3` config ([`setup_config`],
/// [`solve_setup`]); the summary carries leg 2 when it was solved on the
/// way (`previous`).
pub fn solve_config_with_setup(
    cfg: &LegConfig,
    observer: &mut dyn Observer,
) -> Result<(Leg3Setup, Leg3Summary), super::LegError> {
    let mut st = setup_config(cfg, observer)?;
    let mut sum = solve_setup(&st, observer).map_err(|source| super::LegError::Leg3 {
        file: cfg.file.clone(),
        source,
    })?;
    sum.previous = st.previous.take();
    Ok((st, sum))
}

/// Result of a leg-3 solve, with the figures the CLI reports (the keys of
/// `hsv solve --json`).
#[derive(Debug, Clone)]
pub struct Leg3Summary {
    /// Leg number (3).
    pub leg: u32,
    /// Converged to the tolerances (penalty schedule included).
    pub converged: bool,
    /// Accepted iterations.
    pub iterations: usize,
    /// Wall time of the solve \[s\].
    pub wall_s: f64,
    /// Total cost J \[lb\] (propellant + penalties + smoothing).
    pub cost_lb: f64,
    /// Propellant used on the leg \[lb\].
    pub propellant_lb: f64,
    /// Leg duration \[s\].
    pub final_time_s: f64,
    /// Final state: (name, value), units in the names.
    pub final_state: Vec<(&'static str, f64)>,
    /// Terminal constraints (name, value): `radius_minus_target_ft`, `v_down_ft_s`.
    pub terminal: Vec<(String, f64)>,
    /// Switch times `[rocket ignition, air-breathing shutdown]` [s from the leg start].
    pub switch_times_s: [f64; 2],
    /// Inertial speed at the cutoff [ft/s].
    pub inertial_speed_ft_s: f64,
    /// Circular speed at r_targ [ft/s].
    pub circular_speed_ft_s: f64,
    /// Largest Q on the leg's grid \[psf\].
    pub q_max_psf: f64,
    /// Share of the leg's time with |Q - Q_D| <= 5 psf.
    pub q_within_5psf_fraction: f64,
    /// Optimality measure (relative to the cost scale).
    pub optimality: f64,
    /// Final state (9).
    pub x_final: [f64; N],
    /// Solver failure message when the best iterate is reported.
    pub failure: Option<String>,
    /// The solver's solution (grid histories).
    pub solution: Solution,
    /// Leg 2 when it was solved on the way (its own `previous` is leg 1).
    pub previous: Option<Box<super::LegSummary>>,
}

/// Named state (units in the names).
pub fn named_state(p: &Leg3Problem, x: &[f64]) -> Vec<(&'static str, f64)> {
    let (q, _) = p.q_and_grad(x);
    let vh = x[3].hypot(x[4]);
    let (a, b) = p.inertial_horizontal(x);
    vec![
        ("radius_ft", x[0]),
        ("altitude_ft", x[0] - p.models[0].options.planet.r_ref_ft),
        ("orbit_altitude_nmi", (x[0] - p.r_target_ft) / FT_PER_NMI),
        (
            "longitude_deg",
            hsv_dynamics::units::longitude_deg_east(x[1]),
        ),
        ("latitude_deg", rad_to_deg(x[2])),
        ("v_north_ft_s", x[3]),
        ("v_east_ft_s", x[4]),
        ("v_down_ft_s", x[5]),
        ("mass_lb", x[6] * G0_FT_S2),
        ("speed_ft_s", (vh * vh + x[5] * x[5]).sqrt()),
        ("inertial_speed_ft_s", p.inertial_speed_ft_s(x)),
        ("inertial_horizontal_speed_ft_s", a.hypot(b)),
        ("mach", p.mach(x)),
        ("flight_path_angle_deg", rad_to_deg((-x[5] / vh).atan())),
        ("q_psf", q),
        ("alpha_deg", rad_to_deg(x[7])),
        ("phi", x[8] * x[8]),
    ]
}

/// Q statistics over a solution's grid: (max Q, share of time within 5 psf of Q_D).
pub fn q_stats(p: &Leg3Problem, sol: &Solution) -> (f64, f64) {
    super::q_band_stats(sol, p.q_limit_psf, |x| p.q_and_grad(x).0)
}

fn run(
    p: &Leg3Problem,
    guess: Guess,
    options: &SolverOptions,
    observer: &mut dyn Observer,
) -> Result<(Solution, Option<String>), Leg3Error> {
    match hsv_tpbvp::solve(p, guess, options, observer) {
        Ok(s) => Ok((s, None)),
        Err(SolveError::StepFailure {
            best,
            iteration,
            rejections,
            cause,
            ..
        }) => Ok((
            *best,
            Some(format!(
                "step control failed at iteration {iteration} after {rejections} rejected steps ({cause})"
            )),
        )),
        Err(e) => Err(Leg3Error::Solve(e.to_string().replace('\n', " "))),
    }
}

/// Solve a set-up leg 3: a first (continuation) stage with the constraint
/// tolerances loosened by `continuation_factor` for at most
/// `continuation_iterations`, then the final stage with the configured
/// tolerances from its result. Iterations and wall time are the sums; the
/// iteration record is the stages' in order.
///
/// Active bound `t_ign >= 0`: when a stage ends with the rocket ignition at
/// the leg start (within `1e-3 switch_time_ref_s`, or a step refused for
/// putting it below zero), the ignition is pinned there
/// ([`Leg3Problem::pin_ignition`]) and the solve goes on with the shutdown
/// time as the only switch time (the ignition is then reported as 0: the
/// optimum would light the rocket before leg 3 starts). A first stage that
/// pins the ignition resumes (still loose) within its own iteration budget:
/// the loose stage is where the descent makes its progress (docs/LEGS.md,
/// "Leg 3": ~2.7 lb/iteration there against ~0.02 in the tight stage).
pub fn solve_setup(
    setup: &Leg3Setup,
    observer: &mut dyn Observer,
) -> Result<Leg3Summary, Leg3Error> {
    let p = &setup.problem;
    let s = &setup.section;
    p.pin_ignition(false);
    let tight = [s.tol_radius_ft, s.tol_v_down_ft_s];
    let mut guess = setup.guess.clone();
    let mut done: Vec<Solution> = Vec::new();
    // pin the ignition at the leg start when a stage left it on the bound
    let pin_if_at_start = |sol: &Solution, failure: &Option<String>, guess: &mut Guess| -> bool {
        if p.ignition_pinned() {
            return false;
        }
        let t_ign = sol.switches[0];
        let refused = failure
            .as_deref()
            .is_some_and(|f| f.contains("out of order"));
        let at_bound =
            t_ign <= 1e-3 * s.switch_time_ref_s || (refused && t_ign <= 0.05 * s.switch_time_ref_s);
        if at_bound {
            p.pin_ignition(true);
            guess.switches = vec![sol.switches[1]];
        }
        at_bound
    };
    if s.continuation_factor > 1.0 && s.continuation_iterations > 0 {
        p.set_tolerances(tight.map(|t| t * s.continuation_factor));
        let opts = SolverOptions {
            max_iterations: s.continuation_iterations,
            ..setup.options.clone()
        };
        let r = run(p, guess.clone(), &opts, observer);
        let (mut sol, mut failure) = match r {
            Ok(v) => v,
            Err(e) => {
                p.set_tolerances(tight);
                return Err(e);
            }
        };
        // the ignition on its bound: pinned, and the first stage goes on
        // (within its iteration budget) with the shutdown alone
        let mut used = sol.iterations;
        loop {
            if sol.interrupted {
                // Ctrl-C in the first stage: its best iterate is the result
                p.set_tolerances(tight);
                return Ok(summarize(p, sol, failure));
            }
            guess = Guess {
                controls: sol.controls.clone(),
                switches: sol.switches.clone(),
                params: sol.params.clone(),
            };
            let pinned = pin_if_at_start(&sol, &failure, &mut guess);
            done.push(sol);
            if !pinned || used >= s.continuation_iterations {
                break;
            }
            let opts = SolverOptions {
                max_iterations: s.continuation_iterations - used,
                ..setup.options.clone()
            };
            match run(p, guess.clone(), &opts, observer) {
                Ok(v) => (sol, failure) = v,
                Err(e) => {
                    p.set_tolerances(tight);
                    return Err(e);
                }
            }
            used += sol.iterations;
        }
        p.set_tolerances(tight);
    }
    let (mut sol, mut failure) = run(p, guess, &setup.options, observer)?;
    // restarts of the final stage from its best iterate (fresh step
    // control; the ignition pinned if it sits on its bound), while the
    // iteration budget lasts
    let mut restarts = 0;
    let mut used = sol.iterations;
    while !sol.interrupted && !sol.converged && restarts < s.restarts && used < s.max_iterations {
        let mut retry = Guess {
            controls: sol.controls.clone(),
            switches: sol.switches.clone(),
            params: sol.params.clone(),
        };
        let pinned = pin_if_at_start(&sol, &failure, &mut retry);
        if failure.is_none() && !pinned {
            break;
        }
        restarts += 1;
        let opts = SolverOptions {
            max_iterations: s.max_iterations - used,
            ..setup.options.clone()
        };
        done.push(sol);
        (sol, failure) = run(p, retry, &opts, observer)?;
        used += sol.iterations;
    }
    // iterations, times and records of the stages in order
    let mut n0 = 0;
    let mut h = Vec::new();
    for f in done {
        sol.wall_s += f.wall_s;
        sol.fevals += f.fevals;
        sol.jevals += f.jevals;
        for mut r in f.history {
            r.iteration += n0;
            h.push(r);
        }
        n0 += f.iterations;
    }
    sol.iterations += n0;
    for mut r in std::mem::take(&mut sol.history) {
        r.iteration += n0;
        h.push(r);
    }
    sol.history = h;
    Ok(summarize(p, sol, failure))
}

/// The summary of a solution of `p`.
pub fn summarize(p: &Leg3Problem, sol: Solution, failure: Option<String>) -> Leg3Summary {
    let nb = sol.times.len();
    let mut x_final = [0.0; N];
    x_final.copy_from_slice(&sol.states[(nb - 1) * N..nb * N]);
    let (q_max_psf, frac) = q_stats(p, &sol);
    Leg3Summary {
        leg: 3,
        converged: sol.converged,
        iterations: sol.iterations,
        wall_s: sol.wall_s,
        cost_lb: sol.cost,
        propellant_lb: p.propellant_lb(&x_final),
        final_time_s: sol.final_time,
        final_state: named_state(p, &x_final),
        terminal: p
            .constraint_names()
            .into_iter()
            .zip(sol.constraints.iter().copied())
            .collect(),
        switch_times_s: p.engine_switches(&sol.switches),
        inertial_speed_ft_s: p.inertial_speed_ft_s(&x_final),
        circular_speed_ft_s: p.v_circ_ft_s,
        q_max_psf,
        q_within_5psf_fraction: frac,
        optimality: sol.optimality / p.cost_ref_lb,
        x_final,
        failure,
        solution: sol,
        previous: None,
    }
}

/// Derived channel names of leg 3, in the order [`ChannelSource::derived`]
/// fills them: the first 21 of legs 1-2 ([`super::channels::DERIVED`],
/// without their `alpha_command_deg`).
pub const DERIVED: &[&str] = super::channels::DERIVED.split_at(21).0;

impl ChannelSource for Leg3Problem {
    fn state_names(&self) -> Vec<String> {
        // the same augmented state as legs 1-2
        super::channels::STATES.map(String::from).to_vec()
    }
    fn control_names(&self) -> Vec<String> {
        [
            "throttle_control_command",
            "alpha_command_rad",
            "rocket_throttle_control",
        ]
        .map(String::from)
        .to_vec()
    }
    fn derived_names(&self) -> Vec<String> {
        DERIVED.iter().map(|s| s.to_string()).collect()
    }
    fn derived(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        phase: usize,
        out: &mut [f64],
    ) -> Result<(), String> {
        let (x7, u7, _) = self.split(x, u[2]);
        let model = self.model(phase);
        let d = derived7(model, &x7, &u7, &mut self.ctx.borrow_mut());
        let v = (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt();
        let vals = [
            d.altitude_ft,
            d.mach,
            d.q_psf,
            d.qdot_psf_s,
            rad_to_deg(d.alpha_rad),
            if model.options.engines.airbreathing {
                d.phi_a
            } else {
                0.0
            },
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
            if model.options.engines.rocket {
                d.phi_r
            } else {
                0.0
            },
            v,
            d.inertial_speed_ft_s,
            self.propellant_lb(x),
        ];
        out.copy_from_slice(&vals);
        Ok(())
    }
}

/// The leg-3 history (trajectory with the derived channels, controls,
/// costates, iterations, summary with the config echoed and the switch
/// times), for MCAP output.
pub fn history(
    p: &Leg3Problem,
    sum: &Leg3Summary,
    config_text: &str,
) -> Result<crate::histories::History, crate::histories::HistoryError> {
    let names = p.constraint_names();
    let mut h = crate::histories::History::from_solution(&sum.solution, p, &names, "leg 3")?;
    h.summary.config = serde_json::json!({ "toml": config_text });
    let e = &mut h.summary.extra;
    e.insert("propellant_lb".into(), serde_json::json!(sum.propellant_lb));
    e.insert("q_max_psf".into(), serde_json::json!(sum.q_max_psf));
    e.insert(
        "switch_times_s".into(),
        serde_json::json!({
            "rocket_ignition": sum.switch_times_s[0],
            "airbreathing_shutdown": sum.switch_times_s[1],
        }),
    );
    e.insert(
        "inertial_speed_ft_s".into(),
        serde_json::json!(sum.inertial_speed_ft_s),
    );
    e.insert(
        "circular_speed_ft_s".into(),
        serde_json::json!(sum.circular_speed_ft_s),
    );
    let mut fs = serde_json::Map::new();
    for (n, v) in &sum.final_state {
        fs.insert((*n).to_string(), serde_json::json!(v));
    }
    e.insert("final_state".into(), serde_json::Value::Object(fs));
    // the G&C report (docs/REPORT.md), made with the vehicle the leg flew
    let report = match crate::report::GncReport::from_history(&h, &p.models[0].vehicle) {
        Ok(r) => r.to_json(),
        Err(err) => serde_json::json!({ "error": err.to_string() }),
    };
    h.summary.extra.insert("gnc_report".into(), report);
    Ok(h)
}
