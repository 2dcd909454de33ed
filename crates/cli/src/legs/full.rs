//! The full trajectory on the nine-state model (seed V.B.2, issue 5): the
//! elevon and the rocket gimbal as controls, pitch dynamics, started from the
//! legs joined together. Problem: [`problem::FullProblem`] (state, loops,
//! costs). This module holds the `[full]` configuration, the joined legs,
//! the initial guess (the legs' controls against time through the problem's
//! loops), the solve and the summary (the `--json` keys); the channels and
//! the MCAP history are in [`channels`]. Formulation, gain derivation and
//! measured results: docs/LEGS.md, section "Full trajectory".
//!
//! Targets: a leg-2 `legs_config` joins legs 1 and 2 (takeoff to 20,000
//! ft/s with `Psi = (Q - Q_D, dQ/dt)`, air-breathing only); a leg-3 one joins
//! legs 1-3 to its orbit ([`problem::Target::Orbit`], rocket ignition and
//! air-breathing shutdown as switch times).

pub mod channels;
pub mod problem;

use std::path::{Path, PathBuf};

use hsv_dynamics::units::{G0_FT_S2, deg_to_rad, rad_to_deg};
use hsv_tpbvp::{
    ControlHistory, Guess, Method, Observer, PenaltySchedule, Problem, Solution, SolveError,
    SolverOptions, Weighting,
};
use serde::Deserialize;

use super::leg3::RocketThrottleMap;
use crate::config::{ConfigError, LegConfig};
use crate::histories::ChannelSource;
pub use channels::{DERIVED, STATES, history};
pub use problem::{FullProblem, Loop, M, N, Target};

/// A full-trajectory configuration file (`hsv solve --full CFG`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FullConfig {
    /// Free-text description.
    #[serde(default)]
    pub description: Option<String>,
    /// The full-trajectory settings.
    pub full: FullSection,
    /// Directory of the file (for relative paths); not part of the TOML.
    #[serde(skip)]
    pub dir: PathBuf,
    /// Display name of the file; not part of the TOML.
    #[serde(skip)]
    pub file: String,
}

/// `[full]`: where the legs come from, the loop gains, penalties and solver settings.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FullSection {
    /// Leg-2 or leg-3 configuration (relative to this file), solved with its
    /// earlier legs on the way: vehicle, atmosphere, initial state and the
    /// guess come from it. A leg-2 config gives the target "legs 1-2 joined"
    /// (cutoff `v_target_ft_s`, `Psi = (Q - Q_D, dQ/dt)`); a leg-3 config the
    /// orbit of its `[leg3]` (switch times `t_ign <= t_off`, cutoff at the
    /// circular speed, `Psi = (r - r_targ, v3)`).
    pub legs_config: String,
    /// Cutoff air-relative speed of the joined legs 1-2 [ft/s].
    #[serde(default = "d_vt")]
    pub v_target_ft_s: f64,
    /// Q_D of the one-sided penalty and of the terminal constraint \[psf\].
    #[serde(default = "d_q")]
    pub q_limit_psf: f64,
    /// Pitch loop: elevon per alpha error k_alpha [deg/deg].
    #[serde(default = "d_ka")]
    pub pitch_k_alpha_deg_per_deg: f64,
    /// Pitch loop: elevon per pitch rate k_q [deg/(deg/s)].
    #[serde(default = "d_kq")]
    pub pitch_k_q_deg_per_deg_s: f64,
    /// Elevon actuator lag T_e \[s\].
    #[serde(default = "d_te")]
    pub elevon_lag_s: f64,
    /// Throttle lag T_a \[s\] (the legs' `lag_s`).
    #[serde(default = "d_ta")]
    pub throttle_lag_s: f64,
    /// Dynamic-pressure hold lag T_h \[s\] (the legs' alpha lag).
    #[serde(default = "d_ta")]
    pub q_hold_lag_s: f64,
    /// Dynamic-pressure hold k_p [deg/psf] (the legs' `q_hold_kp_deg_per_psf`).
    #[serde(default = "d_kp")]
    pub q_hold_kp_deg_per_psf: f64,
    /// Dynamic-pressure hold k_d [deg/(psf/s)].
    #[serde(default = "d_kd")]
    pub q_hold_kd_deg_per_psf_s: f64,
    /// Air-relative speed where the Q-hold blend starts [ft/s].
    #[serde(default = "d_b0")]
    pub q_hold_blend_start_ft_s: f64,
    /// Air-relative speed where the Q-hold blend reaches 1 [ft/s].
    #[serde(default = "d_b1")]
    pub q_hold_blend_end_ft_s: f64,
    /// Gimbal loop (rocket phases): gimbal per alpha error k_Ra [deg/deg].
    #[serde(default = "d_ka")]
    pub gimbal_k_alpha_deg_per_deg: f64,
    /// Gimbal loop: gimbal per pitch rate k_Rq [deg/(deg/s)].
    #[serde(default = "d_gkq")]
    pub gimbal_k_q_deg_per_deg_s: f64,
    /// Dynamic pressure Q0 of the elevon loop's fade-out \[psf\]: the elevon
    /// command is scaled by `Q/(Q + Q0)`, so that it goes to zero where the
    /// elevon has no authority (0: no fade).
    #[serde(default = "d_fade")]
    pub elevon_fade_q_psf: f64,
    /// Reaction-control pitch authority in the rocket phases [deg/s^2],
    /// commanded by the gimbal loop (attitude control where neither the
    /// elevon (Q ~ 0) nor the gimbal (rocket throttled down) has authority;
    /// its propellant is not modelled). 0: none.
    #[serde(default = "d_rcs")]
    pub rcs_pitch_accel_deg_s2: f64,
    /// Orbit target: constraint scale (tolerance) of r - r_targ \[ft\].
    #[serde(default = "d_tr")]
    pub tol_radius_ft: f64,
    /// Orbit target: constraint scale (tolerance) of v3 [ft/s].
    #[serde(default = "d_tv3")]
    pub tol_v_down_ft_s: f64,
    /// Orbit target: switch-time reference size \[s\] (trust region, weighting).
    #[serde(default = "d_tsref")]
    pub switch_time_ref_s: f64,
    /// Initial penalty gain K of Eq V.58 (and of the other bounds) [lb/(psf^2 s)].
    #[serde(default = "d_one")]
    pub k_q_initial_lb_per_psf2_s: f64,
    /// Penalty-gain factor [-].
    #[serde(default = "d_pf")]
    pub penalty_factor: f64,
    /// Largest penalty gain [lb/(psf^2 s)].
    #[serde(default = "d_pmax")]
    pub penalty_max_lb_per_psf2_s: f64,
    /// Allowed excess of Q over Q_D at convergence \[psf\].
    #[serde(default = "d_qtol")]
    pub q_excess_tol_psf: f64,
    /// Throttle smoothing weight K_s [lb/s].
    #[serde(default = "d_ks")]
    pub smoothing_lb_s: f64,
    /// Lowest flown alpha \[deg\] (penalised below).
    #[serde(default = "d_amin")]
    pub alpha_min_deg: f64,
    /// Largest equivalence ratio [-]; default the vehicle's.
    #[serde(default)]
    pub phi_max: Option<f64>,
    /// Control intervals [-].
    #[serde(default = "d_int")]
    pub intervals: usize,
    /// RK4 step of `rk4_discrete` \[s\] (must resolve the closed pitch loop).
    #[serde(default = "d_step")]
    pub max_step_s: f64,
    /// Iteration limit [-].
    #[serde(default = "d_iter")]
    pub max_iterations: usize,
    /// Convergence: |Q(tau) - Q_D| \[psf\].
    #[serde(default = "d_tq")]
    pub tol_q_psf: f64,
    /// Convergence: |dQ/dt(tau)| [psf/s].
    #[serde(default = "d_tqd")]
    pub tol_qdot_psf_s: f64,
    /// Convergence: optimality measure relative to the cost scale [-].
    #[serde(default = "d_topt")]
    pub tol_optimality: f64,
    /// L-BFGS memory (0: steepest descent).
    #[serde(default)]
    pub quasi_newton: usize,
    /// Restarts from the best iterate (fresh step control) after a
    /// step-control failure, within `max_iterations` [-].
    #[serde(default = "d_restarts")]
    pub restarts: usize,
    /// Reference size of the throttle controls (trust region, weighting) [-].
    #[serde(default = "d_sth")]
    pub scale_throttle_control: f64,
    /// Reference size of the alpha feed-forward \[deg\].
    #[serde(default = "d_sal")]
    pub scale_alpha_deg: f64,
    /// Map of the rocket throttle control: `sine_squared` (default, as leg
    /// 3's: `Phi_R = sin^2 w_R`, coast and full thrust at finite control) or
    /// `seed` (Eq V.92, `Phi_R = 1/(1 + u_R^2)`).
    #[serde(default = "d_map")]
    pub rocket_throttle_map: String,
    /// Reference size of the rocket throttle control `u_R` [-]; default
    /// `scale_throttle_control`.
    #[serde(default)]
    pub scale_rocket_control: Option<f64>,
    /// Reference size of the gimbal feed-forward \[deg\]; default
    /// `scale_alpha_deg`.
    #[serde(default)]
    pub scale_gimbal_deg: Option<f64>,
    /// Forward integration gives up beyond this time \[s\].
    #[serde(default = "d_tmax")]
    pub max_time_s: f64,
}

fn d_vt() -> f64 {
    20_000.0
}
fn d_rcs() -> f64 {
    2.0
}
fn d_fade() -> f64 {
    10.0
}
fn d_map() -> String {
    "sine_squared".into()
}
fn d_restarts() -> usize {
    5
}
fn d_gkq() -> f64 {
    3.0
}
fn d_tr() -> f64 {
    10.0
}
fn d_tv3() -> f64 {
    0.1
}
fn d_tsref() -> f64 {
    10.0
}
fn d_q() -> f64 {
    1000.0
}
fn d_ka() -> f64 {
    8.0
}
fn d_kq() -> f64 {
    1.8
}
fn d_te() -> f64 {
    0.2
}
fn d_ta() -> f64 {
    2.0
}
fn d_kp() -> f64 {
    0.033
}
fn d_kd() -> f64 {
    0.46
}
fn d_b0() -> f64 {
    1800.0
}
fn d_b1() -> f64 {
    2200.0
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
fn d_amin() -> f64 {
    -1.0
}
fn d_int() -> usize {
    1000
}
fn d_step() -> f64 {
    0.2
}
fn d_iter() -> usize {
    300
}
fn d_tq() -> f64 {
    0.1
}
fn d_tqd() -> f64 {
    0.05
}
fn d_topt() -> f64 {
    1e-4
}
fn d_sth() -> f64 {
    0.05
}
fn d_sal() -> f64 {
    0.5
}
fn d_tmax() -> f64 {
    5000.0
}

impl FullSection {
    /// Range checks of every field; errors name `file` and the dotted field
    /// (`full.max_step_s`) with the allowed range.
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        let ck = crate::config::Check::section(file, "full.");
        let range = |field: &str, v: f64, lo: f64, hi: f64| ck.range(field, v, lo, hi).map(|_| ());
        let count =
            |field: &str, v: usize, lo: usize, hi: usize| ck.count(field, v, lo, hi).map(|_| ());
        if self.legs_config.trim().is_empty() {
            return Err(ConfigError::Invalid {
                file: file.into(),
                field: "full.legs_config".into(),
                message: "empty path".into(),
            });
        }
        range("v_target_ft_s", self.v_target_ft_s, 500.0, 26_000.0)?;
        range("q_limit_psf", self.q_limit_psf, 100.0, 3000.0)?;
        range(
            "pitch_k_alpha_deg_per_deg",
            self.pitch_k_alpha_deg_per_deg,
            0.1,
            100.0,
        )?;
        range(
            "pitch_k_q_deg_per_deg_s",
            self.pitch_k_q_deg_per_deg_s,
            0.0,
            100.0,
        )?;
        range(
            "gimbal_k_alpha_deg_per_deg",
            self.gimbal_k_alpha_deg_per_deg,
            0.0,
            100.0,
        )?;
        range(
            "gimbal_k_q_deg_per_deg_s",
            self.gimbal_k_q_deg_per_deg_s,
            0.0,
            100.0,
        )?;
        range("elevon_fade_q_psf", self.elevon_fade_q_psf, 0.0, 1000.0)?;
        range(
            "rcs_pitch_accel_deg_s2",
            self.rcs_pitch_accel_deg_s2,
            0.0,
            100.0,
        )?;
        range("tol_radius_ft", self.tol_radius_ft, 1e-3, 1e5)?;
        range("tol_v_down_ft_s", self.tol_v_down_ft_s, 1e-5, 1e3)?;
        range("switch_time_ref_s", self.switch_time_ref_s, 1e-3, 1e4)?;
        range("elevon_lag_s", self.elevon_lag_s, 0.01, 10.0)?;
        range("throttle_lag_s", self.throttle_lag_s, 0.05, 60.0)?;
        range("q_hold_lag_s", self.q_hold_lag_s, 0.05, 60.0)?;
        range(
            "q_hold_kp_deg_per_psf",
            self.q_hold_kp_deg_per_psf,
            0.0,
            1.0,
        )?;
        range(
            "q_hold_kd_deg_per_psf_s",
            self.q_hold_kd_deg_per_psf_s,
            0.0,
            10.0,
        )?;
        range(
            "q_hold_blend_start_ft_s",
            self.q_hold_blend_start_ft_s,
            0.0,
            26_000.0,
        )?;
        range(
            "q_hold_blend_end_ft_s",
            self.q_hold_blend_end_ft_s,
            self.q_hold_blend_start_ft_s,
            26_000.0,
        )?;
        range(
            "k_q_initial_lb_per_psf2_s",
            self.k_q_initial_lb_per_psf2_s,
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
        range("smoothing_lb_s", self.smoothing_lb_s, 0.0, 1e4)?;
        range("alpha_min_deg", self.alpha_min_deg, -10.0, 10.0)?;
        if let Some(p) = self.phi_max {
            range("phi_max", p, 0.01, 10.0)?;
        }
        count("intervals", self.intervals, 4, 100_000)?;
        range("max_step_s", self.max_step_s, 1e-3, 10.0)?;
        count("max_iterations", self.max_iterations, 0, 1_000_000)?;
        range("tol_q_psf", self.tol_q_psf, 1e-6, 100.0)?;
        range("tol_qdot_psf_s", self.tol_qdot_psf_s, 1e-6, 100.0)?;
        range("tol_optimality", self.tol_optimality, 1e-14, 1.0)?;
        count("quasi_newton", self.quasi_newton, 0, 1000)?;
        count("restarts", self.restarts, 0, 1000)?;
        range(
            "scale_throttle_control",
            self.scale_throttle_control,
            1e-6,
            10.0,
        )?;
        range("scale_alpha_deg", self.scale_alpha_deg, 1e-6, 90.0)?;
        if RocketThrottleMap::parse(&self.rocket_throttle_map).is_none() {
            return Err(ConfigError::Invalid {
                file: file.into(),
                field: "full.rocket_throttle_map".into(),
                message: format!(
                    "`{}`: allowed `sine_squared` or `seed`",
                    self.rocket_throttle_map
                ),
            });
        }
        if let Some(v) = self.scale_rocket_control {
            range("scale_rocket_control", v, 1e-6, 10.0)?;
        }
        if let Some(v) = self.scale_gimbal_deg {
            range("scale_gimbal_deg", v, 1e-6, 90.0)?;
        }
        range("max_time_s", self.max_time_s, 10.0, 1e5)?;
        Ok(())
    }

    /// The loop gains in the problem's units.
    pub fn gains(&self) -> Loop {
        Loop {
            k_alpha: self.pitch_k_alpha_deg_per_deg,
            k_q_s: self.pitch_k_q_deg_per_deg_s,
            elevon_lag_s: self.elevon_lag_s,
            throttle_lag_s: self.throttle_lag_s,
            q_hold_lag_s: self.q_hold_lag_s,
            q_hold_kp: deg_to_rad(self.q_hold_kp_deg_per_psf),
            q_hold_kd: deg_to_rad(self.q_hold_kd_deg_per_psf_s),
            q_hold_blend_ft_s: [self.q_hold_blend_start_ft_s, self.q_hold_blend_end_ft_s],
            gimbal_k_alpha: self.gimbal_k_alpha_deg_per_deg,
            gimbal_k_q_s: self.gimbal_k_q_deg_per_deg_s,
            elevon_fade_q_psf: self.elevon_fade_q_psf,
            rcs_pitch_accel_rad_s2: deg_to_rad(self.rcs_pitch_accel_deg_s2),
        }
    }
}

impl FullConfig {
    /// Parse and validate the text of a configuration (`file` names it in errors).
    pub fn parse(text: &str, file: &str) -> Result<FullConfig, ConfigError> {
        let mut cfg: FullConfig = toml::from_str(text).map_err(|e| ConfigError::Syntax {
            file: file.into(),
            line: e.span().map_or(0, |s| {
                text[..s.start.min(text.len())].lines().count().max(1)
            }),
            message: e.message().replace('\n', " ").trim().to_string(),
        })?;
        cfg.file = file.into();
        cfg.full.validate(file)?;
        Ok(cfg)
    }

    /// Read and validate a configuration file.
    pub fn load(path: &Path) -> Result<FullConfig, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let mut cfg = Self::parse(&text, &file)?;
        cfg.dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(cfg)
    }
}

/// Errors of a full-trajectory set-up or solve (one line each).
#[derive(Debug, thiserror::Error)]
pub enum FullError {
    /// Configuration (the full file or the legs' files).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The legs' solve failed.
    #[error(transparent)]
    Legs(#[from] super::LegError),
    /// A leg used for the guess did not converge.
    #[error(
        "{file}: full: leg {leg} did not converge ({message}); the full trajectory needs converged legs"
    )]
    LegNotConverged {
        /// Config file.
        file: String,
        /// Leg.
        leg: u32,
        /// Cause.
        message: String,
    },
    /// The guess's forward sweep failed.
    #[error("{file}: full: guess: {message}")]
    Guess {
        /// Config file.
        file: String,
        /// Cause.
        message: String,
    },
    /// Solver failure without a usable iterate.
    #[error("{file}: full: solver: {message}")]
    Solve {
        /// Config file.
        file: String,
        /// Cause.
        message: String,
    },
}

/// The legs joined on one time axis: the reference the guess tracks.
#[derive(Debug, Clone)]
pub struct JoinedLegs {
    /// Times [s from takeoff].
    pub t: Vec<f64>,
    /// Legs' augmented states (9 per point: r..v3, m, alpha, u_a).
    pub x: Vec<[f64; 9]>,
    /// Commanded throttle control [-].
    pub throttle_command: Vec<f64>,
    /// The legs' alpha feed-forward control `u_alpha` \[rad\] (the alpha
    /// command without the legs' dynamic-pressure hold term).
    pub alpha_feedforward_rad: Vec<f64>,
    /// [`JoinedLegs::alpha_feedforward_rad`] through the legs' first-order
    /// alpha lag (exact for the piecewise-linear history), started at the
    /// legs' initial alpha \[rad\]: the part of the legs' flown alpha that
    /// does not come from the hold.
    pub alpha_feedforward_lagged_rad: Vec<f64>,
    /// Trim elevon \[rad\].
    pub elevon_rad: Vec<f64>,
    /// Pitch attitude theta = alpha + gamma \[rad\].
    pub theta_rad: Vec<f64>,
    /// Pitch rate d theta/dt [rad/s] (central differences).
    pub q_rad_s: Vec<f64>,
    /// Rocket throttle Phi_R (0 where the legs have no rocket) [-].
    pub rocket_throttle: Vec<f64>,
    /// Rocket ignition and air-breathing shutdown [s from takeoff], when
    /// leg 3 is joined.
    pub switch_times_s: Option<[f64; 2]>,
    /// The orbit of the joined leg 3: target radius \[ft\] and circular speed
    /// [ft/s].
    pub orbit: Option<(f64, f64)>,
    /// Propellant of each leg \[lb\].
    pub leg_propellant_lb: Vec<f64>,
    /// Time of the leg joints \[s\].
    pub joints_s: Vec<f64>,
}

impl JoinedLegs {
    /// Join leg summaries (in order, each starting where the previous ended)
    /// with the leg problem whose model gives the trim elevon.
    pub fn new(legs: &[&super::LegSummary], p: &super::LegProblem) -> Self {
        let names = p.derived_names();
        let ide = names
            .iter()
            .position(|n| n == "elevon_deg")
            .expect("legs have an elevon channel");
        let mut d = vec![0.0; names.len()];
        let mut j = JoinedLegs {
            t: vec![],
            x: vec![],
            throttle_command: vec![],
            alpha_feedforward_rad: vec![],
            alpha_feedforward_lagged_rad: vec![],
            elevon_rad: vec![],
            theta_rad: vec![],
            q_rad_s: vec![],
            rocket_throttle: vec![],
            switch_times_s: None,
            orbit: None,
            leg_propellant_lb: vec![],
            joints_s: vec![],
        };
        let mut t0 = 0.0;
        for (k, leg) in legs.iter().enumerate() {
            let s = &leg.solution;
            let nb = s.times.len();
            let m = s.control_values.len() / nb.max(1);
            for b in 0..nb {
                if k > 0 && b == 0 {
                    continue; // the previous leg's last point
                }
                let x = &s.states[b * 9..b * 9 + 9];
                let u = &s.control_values[b * m..b * m + m];
                let _ = p.derived(s.times[b], x, u, 0, &mut d);
                let mut xa = [0.0; 9];
                xa.copy_from_slice(x);
                j.t.push(t0 + s.times[b]);
                j.x.push(xa);
                j.throttle_command.push(u[0]);
                j.alpha_feedforward_rad.push(u[1]);
                j.rocket_throttle.push(ROCKET_OFF);
                j.elevon_rad.push(deg_to_rad(d[ide]));
                j.theta_rad.push(x[7] + FullProblem::gamma(x));
            }
            t0 += s.final_time;
            j.joints_s.push(t0);
            j.leg_propellant_lb.push(leg.propellant_lb);
        }
        j.finish(p.lag_s);
        j
    }

    /// Append leg 3 (it starts where the joined legs end) with its problem
    /// (the trim elevon channel, the orbit) and alpha lag \[s\].
    pub fn push_leg3(
        &mut self,
        l3: &super::leg3::Leg3Summary,
        p3: &super::leg3::Leg3Problem,
        lag_s: f64,
    ) {
        let names = p3.derived_names();
        let ide = names
            .iter()
            .position(|n| n == "elevon_deg")
            .expect("leg 3 has an elevon channel");
        let mut d = vec![0.0; names.len()];
        let s = &l3.solution;
        let nb = s.times.len();
        let m = s.control_values.len() / nb.max(1);
        let t0 = self.duration_s();
        let [t_ign, t_off] = l3.switch_times_s;
        for b in 1..nb {
            let x = &s.states[b * 9..b * 9 + 9];
            let u = &s.control_values[b * m..b * m + m];
            let t = s.times[b];
            let phase = usize::from(t >= t_ign) + usize::from(t >= t_off);
            let _ = p3.derived(t, x, u, phase, &mut d);
            let mut xa = [0.0; 9];
            xa.copy_from_slice(x);
            self.t.push(t0 + t);
            self.x.push(xa);
            self.throttle_command.push(u[0]);
            self.alpha_feedforward_rad.push(u[1]);
            self.rocket_throttle.push(p3.rocket_throttle(u));
            self.elevon_rad.push(deg_to_rad(d[ide]));
            self.theta_rad.push(x[7] + FullProblem::gamma(x));
        }
        // before the ignition the rocket control does not act; give it leg 3's
        // first value, so that an earlier ignition starts from that throttle
        if nb > 1 {
            let u_r = p3.rocket_throttle(&s.control_values[m..2 * m]);
            for v in self.rocket_throttle.iter_mut() {
                if *v == ROCKET_OFF {
                    *v = u_r;
                }
            }
        }
        self.switch_times_s = Some([t0 + t_ign, t0 + t_off]);
        self.orbit = Some((p3.r_target_ft, p3.v_circ_ft_s));
        self.joints_s.push(t0 + s.final_time);
        self.leg_propellant_lb.push(l3.propellant_lb);
        self.finish(lag_s);
    }

    /// The lagged alpha feed-forward and the pitch rate from the joined points.
    fn finish(&mut self, lag: f64) {
        let j = self;
        j.alpha_feedforward_lagged_rad.clear();
        let n = j.t.len();
        // y' = (u - y)/T with u linear over each interval:
        // y(t_b) = u_b - T s + (y_a - u_a + T s) exp(-h/T), s the slope
        let mut y = j.x.first().map_or(0.0, |x| x[7]);
        j.alpha_feedforward_lagged_rad.push(y);
        for i in 1..n {
            let h = j.t[i] - j.t[i - 1];
            let (ua, ub) = (j.alpha_feedforward_rad[i - 1], j.alpha_feedforward_rad[i]);
            let sl = if h > 0.0 { (ub - ua) / h } else { 0.0 };
            y = ub - lag * sl + (y - ua + lag * sl) * (-h / lag).exp();
            j.alpha_feedforward_lagged_rad.push(y);
        }
        j.q_rad_s = (0..n)
            .map(|i| {
                let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
                if b > a && j.t[b] > j.t[a] {
                    (j.theta_rad[b] - j.theta_rad[a]) / (j.t[b] - j.t[a])
                } else {
                    0.0
                }
            })
            .collect();
    }

    /// Linear interpolation weights `(i, w)` at time `t` (clamped).
    fn locate(&self, t: f64) -> (usize, f64) {
        let n = self.t.len();
        if t <= self.t[0] {
            return (0, 0.0);
        }
        if t >= self.t[n - 1] {
            return (n - 2, 1.0);
        }
        let i = self
            .t
            .partition_point(|&s| s <= t)
            .saturating_sub(1)
            .min(n - 2);
        let w = (t - self.t[i]) / (self.t[i + 1] - self.t[i]).max(1e-12);
        (i, w)
    }

    /// The nine-state reference (11: with the flown throttle and trim elevon)
    /// at time `t`, and the commanded throttle.
    pub fn reference(&self, t: f64) -> ([f64; N], f64) {
        let (i, w) = self.locate(t);
        let lerp = |a: f64, b: f64| a + w * (b - a);
        let (a, b) = (&self.x[i], &self.x[i + 1]);
        let x = [
            lerp(a[0], b[0]),
            lerp(a[1], b[1]),
            lerp(a[2], b[2]),
            lerp(a[3], b[3]),
            lerp(a[4], b[4]),
            lerp(a[5], b[5]),
            lerp(self.theta_rad[i], self.theta_rad[i + 1]),
            lerp(self.q_rad_s[i], self.q_rad_s[i + 1]),
            lerp(a[6], b[6]),
            lerp(a[8], b[8]),
            lerp(self.elevon_rad[i], self.elevon_rad[i + 1]),
            0.0,
        ];
        (
            x,
            lerp(self.throttle_command[i], self.throttle_command[i + 1]),
        )
    }

    /// The rocket throttle Phi_R at time `t` (linear, clamped).
    pub fn rocket_throttle_at(&self, t: f64) -> f64 {
        let (i, w) = self.locate(t);
        let v = &self.rocket_throttle;
        v[i] + w * (v[i + 1] - v[i])
    }

    /// Total propellant of the joined legs \[lb\].
    pub fn propellant_lb(&self) -> f64 {
        self.leg_propellant_lb.iter().sum()
    }

    /// Duration \[s\].
    pub fn duration_s(&self) -> f64 {
        *self.t.last().unwrap_or(&0.0)
    }
}

/// The initial state of the full problem from the legs' initial state:
/// theta = alpha + gamma, q from the joined history, the trim elevon.
pub fn initial_state(j: &JoinedLegs) -> [f64; N] {
    j.reference(0.0).0
}

impl JoinedLegs {
    /// The legs' lagged alpha feed-forward at time `t` \[rad\]
    /// (linear interpolation, clamped).
    pub fn alpha_feedforward_lagged(&self, t: f64) -> f64 {
        let (i, w) = self.locate(t);
        let v = &self.alpha_feedforward_lagged_rad;
        v[i] + w * (v[i + 1] - v[i])
    }
}

/// Rocket throttle where no leg has a rocket.
const ROCKET_OFF: f64 = 0.0;

/// Time added to the legs' duration for the guess's control history \[s\]
/// (the history holds its last value beyond it; the sweep stops at the cutoff).
const GUESS_MARGIN_S: f64 = 60.0;

/// The guess's controls at time `t` [s from takeoff]: the legs' own control
/// history played against time through the full problem's loops.
///
/// * throttle command `u_a,c(t)`: the legs' (same lag);
/// * rocket off (`u_R` = 100: Phi_R = 1e-4), zero gimbal;
/// * alpha feed-forward `u_alpha(t) = L[u_alpha,legs](t) + (delta_trim(t) +
///   k_q q(t))/k_alpha`: the legs' feed-forward through their 2 s alpha lag
///   (the pitch loop has no such lag; the legs' lag on the hold term is the
///   full problem's `a_h` state), plus the loop's steady-state alpha offset
///   that makes it command the legs' trim elevon at the legs' alpha and pitch
///   rate (`delta_c = k_alpha (alpha_c - alpha) - k_q q`).
///
/// Every feedback (pitch loop, Q hold) is inside the problem's dynamics, so
/// the solver's first forward sweep is the guess's flight itself. On the legs'
/// trajectory the full problem's translational rates equal the legs' (the
/// 9-state model at the trim elevon is the 7-state model), so the flight
/// follows the legs up to the pitch loop's transients and the open-loop
/// leg-1 part (no hold below `q_hold_blend_ft_s`).
pub fn guess_controls(p: &FullProblem, j: &JoinedLegs, t: f64) -> [f64; M] {
    let (xr, uac) = j.reference(t);
    let g = &p.gains;
    // the legs' trim within the elevon's limits (in thin air the gimbal
    // loop takes what the elevon cannot give)
    let [lo, hi] = p.delta_e_limits_rad;
    // ... and faded out below GUESS_ELEVON_FADE_PSF: in thin air the 7-state
    // trim (Cm = 0 whatever Q) means nothing, the gimbal holds the attitude
    let q_ref = p.q_and_grad(&xr).0;
    let fade = (q_ref / GUESS_ELEVON_FADE_PSF).min(1.0);
    let de = xr[10].clamp(GUESS_ELEVON_MARGIN * lo, GUESS_ELEVON_MARGIN * hi) * fade;
    // the loop's command before its own fade w(Q) = Q/(Q + Q0)
    let (w, _) = p.elevon_fade(q_ref);
    let offset = (de / w.max(1e-3) + g.k_q_s * xr[7]) / g.k_alpha;
    let phi_r = j.rocket_throttle_at(t);
    let u_r_model = p.rocket_map.model_u_r(p.rocket_map.control(phi_r)).0;
    // the gimbal that trims what the elevon cannot (the legs' 7-state trim
    // clamps at the elevon limits and has no rocket moment): the pitching
    // moment is affine in sin(delta_R) (Eq V.29), solved from two
    // evaluations at the legs' state with the clamped elevon
    let phase = match j.switch_times_s {
        Some([t_ign, t_off]) if p.n_switches() == 2 => {
            usize::from(t >= t_ign) + usize::from(t >= t_off)
        }
        _ => 0,
    };
    let mut trim_gimbal = 0.0;
    if p.gimbal_loop_on(phase) {
        let x9 = hsv_dynamics::model9::State9::from_column_slice(&xr[..9]);
        let moment = |dr: f64| {
            let u9 = hsv_dynamics::model9::Control9::new(xr[9], u_r_model, de, dr);
            p.with_ctx(|ctx| p.model(phase).eval(&x9, &u9, ctx).moment_ftlbf)
        };
        let (m0, m1) = (moment(0.0), moment(GIMBAL_PROBE_RAD));
        let k = (m1 - m0) / GIMBAL_PROBE_RAD.sin();
        let lim = (GUESS_GIMBAL_MARGIN * p.gimbal_max_rad).sin();
        if k.abs() > 0.0 {
            trim_gimbal = (-m0 / k).clamp(-lim, lim).asin();
        }
    }
    // the command that the gimbal's limit L tanh(./L) turns into that trim
    let trim_command = p.gimbal_max_rad * (trim_gimbal / p.gimbal_max_rad).atanh();
    // gimbal feed-forward: that trim, less the gimbal loop's share of the
    // alpha offset (so the loop commands exactly the trim on the legs' flight)
    let gimbal = trim_command - g.gimbal_k_alpha * offset + g.gimbal_k_q_s * xr[7];
    [
        uac,
        p.rocket_map.control(phi_r),
        j.alpha_feedforward_lagged(t) + offset,
        gimbal,
    ]
}

/// Dynamic pressure below which the guess's elevon fades to zero \[psf\].
const GUESS_ELEVON_FADE_PSF: f64 = 100.0;
/// Gimbal probe of the guess's trim \[rad\].
const GIMBAL_PROBE_RAD: f64 = 0.01;
/// Dynamic pressure above which the guess's flight must keep |alpha| < 1 rad \[psf\].
const GUESS_ALPHA_CHECK_Q_PSF: f64 = 10.0;
/// Share of the gimbal limit the guess's trim may use [-].
const GUESS_GIMBAL_MARGIN: f64 = 0.9;
/// Share of the elevon limits the guess's trim may use (the rest of the
/// pitching moment from the gimbal, so the pitch loop's transients stay
/// inside the limits) [-].
const GUESS_ELEVON_MARGIN: f64 = 0.9;

/// The guess: [`guess_controls`] on `intervals` uniform control nodes over
/// the legs' duration plus a margin; the solver's sweep runs it to the cutoff.
pub fn build_guess(p: &FullProblem, j: &JoinedLegs, intervals: usize) -> Guess {
    let t_end = j.duration_s() + GUESS_MARGIN_S;
    let n = ((intervals as f64) * t_end / j.duration_s().max(1.0)).ceil() as usize;
    Guess {
        controls: ControlHistory::uniform(M, t_end, n.max(1), |t, u: &mut [f64]| {
            u.copy_from_slice(&guess_controls(p, j, t))
        }),
        switches: match (p.n_switches(), j.switch_times_s) {
            (2, Some(sw)) => sw.to_vec(),
            (n, _) => vec![0.0; n],
        },
        params: vec![],
    }
}

/// A set-up full trajectory: the legs, the problem, the guess and the solver options.
#[derive(Debug)]
pub struct FullSetup {
    /// The configuration.
    pub config: FullConfig,
    /// The legs joined (the guess's reference).
    pub legs: JoinedLegs,
    /// The problem.
    pub problem: FullProblem,
    /// The guess.
    pub guess: Guess,
    /// Solver options.
    pub options: SolverOptions,
    /// Wall time of the legs' solves \[s\].
    pub legs_wall_s: f64,
}

/// Solver options from the `[full]` settings.
pub fn options_of(s: &FullSection) -> SolverOptions {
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
        adapt_v: false,
        merit_rho: 1.0,
        penalty: PenaltySchedule {
            initial_gain: s.k_q_initial_lb_per_psf2_s,
            factor: s.penalty_factor,
            max_gain: s.penalty_max_lb_per_psf2_s,
            tol: s.q_excess_tol_psf,
            ..PenaltySchedule::default()
        },
        ..SolverOptions::default()
    }
}

/// The problem over the legs' vehicle and atmosphere from the joined legs.
pub fn problem_for(
    s: &FullSection,
    legs_problem: &super::LegProblem,
    j: &JoinedLegs,
) -> FullProblem {
    let m7 = &legs_problem.model;
    let mut p = FullProblem::new(
        m7.vehicle.clone(),
        m7.options,
        [0.0; N],
        match j.orbit {
            Some((r_target_ft, v_circ_ft_s)) => Target::Orbit {
                r_target_ft,
                v_circ_ft_s,
            },
            None => Target::Leg2End {
                v_target_ft_s: s.v_target_ft_s,
            },
        },
        s.gains(),
        s.q_limit_psf,
        s.smoothing_lb_s,
        s.phi_max.unwrap_or(legs_problem.phi_max),
        deg_to_rad(s.alpha_min_deg),
        s.max_time_s,
        if j.orbit.is_some() {
            [s.tol_radius_ft, s.tol_v_down_ft_s]
        } else {
            [s.tol_q_psf, s.tol_qdot_psf_s]
        },
    );
    p.switch_time_ref_s = s.switch_time_ref_s;
    p.rocket_map = RocketThrottleMap::parse(&s.rocket_throttle_map).unwrap_or_default();
    p.control_scales = [
        s.scale_throttle_control,
        s.scale_rocket_control.unwrap_or(s.scale_throttle_control),
        deg_to_rad(s.scale_alpha_deg),
        deg_to_rad(s.scale_gimbal_deg.unwrap_or(s.scale_alpha_deg)),
    ];
    p.x0 = initial_state(j);
    p
}

/// Solve the legs (the leg-2 config with its leg 1), join them, build the
/// problem and the guess, and check that the guess reaches the cutoff.
pub fn setup(config: FullConfig, observer: &mut dyn Observer) -> Result<FullSetup, FullError> {
    let t0 = std::time::Instant::now();
    let legs_path = config.dir.join(&config.full.legs_config);
    let mut lcfg = LegConfig::load(&legs_path)?;
    let bad = |message: String| -> FullError {
        ConfigError::Invalid {
            file: config.file.clone(),
            field: "full.legs_config".into(),
            message,
        }
        .into()
    };
    // a leg-3 config: its leg 2 (with leg 1) first, then leg 3 from its end
    let leg3_cfg = if lcfg.leg == 3 {
        let prev = lcfg
            .start
            .as_ref()
            .and_then(|st| st.previous_leg_config.clone())
            .ok_or_else(|| {
                bad(format!(
                    "{} must start from its leg 2 (`[start] previous_leg_config`)",
                    legs_path.display()
                ))
            })?;
        let l3 = lcfg;
        lcfg = LegConfig::load(&l3.dir.join(prev))?;
        Some(l3)
    } else {
        None
    };
    if lcfg.leg != 2 {
        return Err(bad(format!(
            "{} is a leg-{} config; the full trajectory starts from a leg-2 config (solving its leg 1 on the way) or a leg-3 config (solving legs 1-2 on the way)",
            legs_path.display(),
            lcfg.leg
        )));
    }
    let (lsetup, l2) = super::solve_config_with_setup(lcfg, observer)?;
    let l1 = l2.previous.as_deref().ok_or_else(|| ConfigError::Invalid {
        file: config.file.clone(),
        field: "full.legs_config".into(),
        message: format!(
            "{} must start from its leg 1 (`[start] previous_leg_config`)",
            legs_path.display()
        ),
    })?;
    for l in [l1, &l2] {
        if !l.converged || l.failure.is_some() {
            return Err(FullError::LegNotConverged {
                file: config.file.clone(),
                leg: l.leg,
                message: l
                    .failure
                    .clone()
                    .unwrap_or_else(|| "iteration limit".into()),
            });
        }
    }
    let mut legs = JoinedLegs::new(&[l1, &l2], &lsetup.problem);
    if let Some(c3) = &leg3_cfg {
        let section = c3
            .leg3
            .clone()
            .ok_or_else(|| bad(format!("{}: missing [leg3] section", c3.file)))?;
        let m7 = &lsetup.problem.model;
        let st3 = super::leg3::setup(
            m7.vehicle.clone(),
            m7.options.atmosphere,
            l2.x_final,
            &section,
        )
        .map_err(|source| super::LegError::Leg3 {
            file: c3.file.clone(),
            source,
        })?;
        let s3 =
            super::leg3::solve_setup(&st3, observer).map_err(|source| super::LegError::Leg3 {
                file: c3.file.clone(),
                source,
            })?;
        if s3.failure.is_some() {
            return Err(FullError::LegNotConverged {
                file: config.file.clone(),
                leg: 3,
                message: s3.failure.clone().unwrap_or_default(),
            });
        }
        legs.push_leg3(&s3, &st3.problem, lsetup.problem.lag_s);
    }
    let legs_wall_s = t0.elapsed().as_secs_f64();
    setup_from_legs(config, legs, &lsetup.problem, legs_wall_s)
}

/// As [`setup`] from already joined legs (tests, or legs read elsewhere).
pub fn setup_from_legs(
    config: FullConfig,
    legs: JoinedLegs,
    legs_problem: &super::LegProblem,
    legs_wall_s: f64,
) -> Result<FullSetup, FullError> {
    let s = &config.full;
    let problem = problem_for(s, legs_problem, &legs);
    let options = options_of(s);
    let mut guess = build_guess(&problem, &legs, s.intervals);
    let mut g = guess.clone();
    let sw = hsv_tpbvp::sweep_once(&problem, &mut g, &[1.0; problem::N_INEQ], options.method)
        .map_err(|e| FullError::Guess {
            file: config.file.clone(),
            message: format!(
                "the guess's forward sweep fails: {}",
                e.to_string().replace('\n', " ")
            ),
        })?;
    // a sweep that blew up can still cross the cutoff: require a sane flight
    let r_ref = problem.models[0].options.planet.r_ref_ft;
    for b in 0..sw.n_boundaries() {
        let x = sw.state(b);
        let h = x[0] - r_ref;
        let alpha = FullProblem::alpha(x);
        // alpha matters where there is air (in vacuum it only points the rocket)
        let dense = problem.q_and_grad(x).0 > GUESS_ALPHA_CHECK_Q_PSF;
        if !x.iter().all(|v| v.is_finite())
            || !(-1.0e4..=1.0e6).contains(&h)
            || (dense && alpha.abs() > 1.0)
        {
            return Err(FullError::Guess {
                file: config.file.clone(),
                message: format!(
                    "the guess's forward sweep (the replayed command history at {} intervals) diverges at t = {:.2} s (altitude {h:.0} ft, alpha {:.1} deg); try more `full.intervals` or a smaller `full.max_step_s`",
                    s.intervals,
                    sw.time(b),
                    rad_to_deg(alpha)
                ),
            });
        }
    }
    guess.controls.fit_to(sw.time(sw.n_boundaries() - 1));
    Ok(FullSetup {
        config,
        legs,
        problem,
        guess,
        options,
        legs_wall_s,
    })
}

/// Result of a full-trajectory solve (the `--json` keys).
#[derive(Debug, Clone)]
pub struct FullSummary {
    /// Converged to the tolerances (penalty schedule included).
    pub converged: bool,
    /// Accepted iterations.
    pub iterations: usize,
    /// Wall time of the full solve \[s\] (the legs' solves not included).
    pub wall_s: f64,
    /// Wall time of the legs' solves \[s\].
    pub legs_wall_s: f64,
    /// Total cost J \[lb\].
    pub cost_lb: f64,
    /// Propellant \[lb\].
    pub propellant_lb: f64,
    /// Propellant of the legs' guess replayed through the 9-state model \[lb\].
    pub guess_propellant_lb: f64,
    /// Sum of the legs' propellant \[lb\].
    pub legs_sum_propellant_lb: f64,
    /// Each leg's propellant \[lb\].
    pub legs_propellant_lb: Vec<f64>,
    /// Final time \[s\].
    pub final_time_s: f64,
    /// Final state (name, value), units in the names.
    pub final_state: Vec<(&'static str, f64)>,
    /// Terminal constraints (name, value).
    pub terminal: Vec<(String, f64)>,
    /// Switch times \[s\] (none for the legs-1-2 target).
    pub switch_times_s: Vec<f64>,
    /// Largest Q \[psf\].
    pub q_max_psf: f64,
    /// Share of the time with |Q - Q_D| <= 5 psf.
    pub q_within_5psf_fraction: f64,
    /// Elevon range \[deg\].
    pub elevon_range_deg: [f64; 2],
    /// Alpha range \[deg\].
    pub alpha_range_deg: [f64; 2],
    /// Largest |pitch rate| [deg/s].
    pub pitch_rate_max_deg_s: f64,
    /// Target: `"leg2_end"` (legs 1-2 joined) or `"orbit"` (legs 1-3).
    pub target: &'static str,
    /// Inertial speed at the end [ft/s].
    pub inertial_speed_ft_s: f64,
    /// Optimality measure (relative to the cost scale).
    pub optimality: f64,
    /// Failure message when the best iterate is reported.
    pub failure: Option<String>,
    /// The solution.
    pub solution: Solution,
}

/// Named state (units in the names).
pub fn named_state(p: &FullProblem, x: &[f64]) -> Vec<(&'static str, f64)> {
    let (q, _) = p.q_and_grad(x);
    let vh = x[3].hypot(x[4]);
    vec![
        ("radius_ft", x[0]),
        ("altitude_ft", x[0] - p.models[0].options.planet.r_ref_ft),
        (
            "longitude_deg",
            hsv_dynamics::units::longitude_deg_east(x[1]),
        ),
        ("latitude_deg", rad_to_deg(x[2])),
        ("v_north_ft_s", x[3]),
        ("v_east_ft_s", x[4]),
        ("v_down_ft_s", x[5]),
        ("theta_deg", rad_to_deg(x[6])),
        ("pitch_rate_deg_s", rad_to_deg(x[7])),
        ("mass_lb", x[8] * G0_FT_S2),
        ("phi", x[9] * x[9]),
        ("elevon_deg", rad_to_deg(x[10])),
        ("speed_ft_s", (vh * vh + x[5] * x[5]).sqrt()),
        ("mach", p.mach(x)),
        ("flight_path_angle_deg", rad_to_deg(FullProblem::gamma(x))),
        ("alpha_deg", rad_to_deg(FullProblem::alpha(x))),
        ("q_psf", q),
        ("qdot_psf_s", p.qdot(x, &[0.0; M], 0)),
    ]
}

/// Solve a set-up full trajectory.
pub fn solve_setup(st: &FullSetup, observer: &mut dyn Observer) -> Result<FullSummary, FullError> {
    let p = &st.problem;
    let mut g0 = st.guess.clone();
    let guess_propellant_lb =
        hsv_tpbvp::sweep_once(p, &mut g0, &[1.0; problem::N_INEQ], st.options.method)
            .map(|sw| p.propellant_lb(sw.state(sw.n_boundaries() - 1)))
            .unwrap_or(f64::NAN);
    // a step-control failure restarts from the best iterate with fresh step
    // control, up to `restarts` times within `max_iterations`
    let mut guess = st.guess.clone();
    let mut options = st.options.clone();
    let mut done = 0;
    let mut wall = 0.0;
    let mut restarts = 0;
    loop {
        let (mut sol, failure) = match hsv_tpbvp::solve(p, guess, &options, observer) {
            Ok(s) => (s, None),
            Err(SolveError::StepFailure {
                best,
                iteration,
                rejections,
                cause,
                ..
            }) => (
                *best,
                Some(format!(
                    "step control failed at iteration {} after {rejections} rejected steps ({cause})",
                    done + iteration
                )),
            ),
            Err(e) => {
                return Err(FullError::Solve {
                    file: st.config.file.clone(),
                    message: e.to_string().replace('\n', " "),
                });
            }
        };
        done += sol.iterations;
        wall += sol.wall_s;
        let left = st.options.max_iterations.saturating_sub(done);
        if failure.is_none() || sol.interrupted || restarts >= st.config.full.restarts || left == 0
        {
            sol.iterations = done;
            sol.wall_s = wall;
            let failure = failure.map(|f| {
                if restarts > 0 {
                    format!("{f}; {restarts} restarts")
                } else {
                    f
                }
            });
            return Ok(summarize(st, sol, failure, guess_propellant_lb));
        }
        restarts += 1;
        options.max_iterations = left;
        guess = Guess {
            controls: sol.controls.clone(),
            switches: sol.switches.clone(),
            params: sol.params.clone(),
        };
    }
}

/// The summary of a solution.
pub fn summarize(
    st: &FullSetup,
    sol: Solution,
    failure: Option<String>,
    guess_propellant_lb: f64,
) -> FullSummary {
    let p = &st.problem;
    let nb = sol.times.len();
    let x_final = &sol.states[(nb - 1) * N..nb * N];
    let (q_max_psf, frac) = super::q_band_stats(&sol, p.q_d_psf, |x| p.q_and_grad(x).0);
    let mut el = [f64::INFINITY, f64::NEG_INFINITY];
    let mut al = el;
    let mut qmax: f64 = 0.0;
    for b in 0..nb {
        let x = &sol.states[b * N..(b + 1) * N];
        let e = rad_to_deg(x[10]);
        let a = rad_to_deg(FullProblem::alpha(x));
        el = [el[0].min(e), el[1].max(e)];
        al = [al[0].min(a), al[1].max(a)];
        qmax = qmax.max(rad_to_deg(x[7]).abs());
    }
    FullSummary {
        converged: sol.converged,
        iterations: sol.iterations,
        wall_s: sol.wall_s,
        legs_wall_s: st.legs_wall_s,
        cost_lb: sol.cost,
        propellant_lb: p.propellant_lb(x_final),
        guess_propellant_lb,
        legs_sum_propellant_lb: st.legs.propellant_lb(),
        legs_propellant_lb: st.legs.leg_propellant_lb.clone(),
        final_time_s: sol.final_time,
        final_state: named_state(p, x_final),
        terminal: p
            .constraint_names()
            .into_iter()
            .zip(sol.constraints.iter().copied())
            .collect(),
        switch_times_s: sol.switches.clone(),
        q_max_psf,
        q_within_5psf_fraction: frac,
        elevon_range_deg: el,
        alpha_range_deg: al,
        pitch_rate_max_deg_s: qmax,
        target: match p.target {
            Target::Leg2End { .. } => "leg2_end",
            Target::Orbit { .. } => "orbit",
        },
        inertial_speed_ft_s: p.inertial_speed_ft_s(x_final),
        optimality: sol.optimality / p.cost_ref_lb,
        failure,
        solution: sol,
    }
}

impl FullSummary {
    /// The `--json` object (`output`: the MCAP path written, if any).
    pub fn to_json(&self, output: Option<&str>) -> serde_json::Value {
        let mut fs = serde_json::Map::new();
        for (n, v) in &self.final_state {
            fs.insert((*n).to_string(), serde_json::json!(v));
        }
        let mut term = serde_json::Map::new();
        for (n, v) in &self.terminal {
            term.insert(n.clone(), serde_json::json!(v));
        }
        serde_json::json!({
            "full": true,
            "leg": "full",
            "target": self.target,
            "inertial_speed_ft_s": self.inertial_speed_ft_s,
            "converged": self.converged,
            "iterations": self.iterations,
            "wall_s": self.wall_s,
            "legs_wall_s": self.legs_wall_s,
            "cost_lb": self.cost_lb,
            "propellant_lb": self.propellant_lb,
            "guess_propellant_lb": self.guess_propellant_lb,
            "legs_sum_propellant_lb": self.legs_sum_propellant_lb,
            "legs_propellant_lb": self.legs_propellant_lb,
            "final_time_s": self.final_time_s,
            "final_state": fs,
            "terminal": term,
            "switch_times_s": self.switch_times_s,
            "q_max_psf": self.q_max_psf,
            "q_within_5psf_fraction": self.q_within_5psf_fraction,
            "elevon_range_deg": self.elevon_range_deg,
            "alpha_range_deg": self.alpha_range_deg,
            "pitch_rate_max_deg_s": self.pitch_rate_max_deg_s,
            "optimality": self.optimality,
            "failure": self.failure,
            "output": output,
        })
    }
}

/// Solve a full-trajectory config end to end (the legs first).
pub fn solve_config(
    config: FullConfig,
    observer: &mut dyn Observer,
) -> Result<(FullSetup, FullSummary), FullError> {
    let st = setup(config, observer)?;
    let sum = solve_setup(&st, observer)?;
    Ok((st, sum))
}
