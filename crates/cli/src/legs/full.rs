//! The full trajectory on the nine-state model (seed V.B.2, issue 5): the
//! elevon and the rocket gimbal as controls, pitch dynamics, started from the
//! legs joined together. Problem: [`problem::FullProblem`] (state, loops,
//! costs). This module holds the `[full]` configuration, the initial guess
//! from the joined legs, the solve, the summary (the `--json` keys) and the
//! MCAP history. Formulation, gain derivation and measured results:
//! docs/LEGS.md, section "Full trajectory".
//!
//! Implemented target: legs 1 and 2 joined (takeoff to 20,000 ft/s with
//! `Psi = (Q - Q_D, dQ/dt)`, air-breathing only). The problem also carries
//! the orbit target with the two switch times ([`problem::Target::Orbit`]),
//! but no guess through leg 3 is built here yet.

pub mod problem;

use std::path::{Path, PathBuf};

use hsv_dynamics::units::{G0_FT_S2, deg_to_rad, rad_to_deg};
use hsv_tpbvp::{
    ControlHistory, Guess, Method, Observer, PenaltySchedule, Problem, Solution, SolveError,
    SolverOptions, Weighting,
};
use serde::Deserialize;

use crate::config::{ConfigError, LegConfig};
use crate::histories::ChannelSource;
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
    /// Leg-2 configuration (relative to this file), solved with its leg 1 on
    /// the way: vehicle, atmosphere, initial state and the guess come from it.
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
    /// Reference size of the throttle controls (trust region, weighting) [-].
    #[serde(default = "d_sth")]
    pub scale_throttle_control: f64,
    /// Reference size of the alpha feed-forward \[deg\].
    #[serde(default = "d_sal")]
    pub scale_alpha_deg: f64,
    /// Forward integration gives up beyond this time \[s\].
    #[serde(default = "d_tmax")]
    pub max_time_s: f64,
}

fn d_vt() -> f64 {
    20_000.0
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
        range(
            "scale_throttle_control",
            self.scale_throttle_control,
            1e-6,
            10.0,
        )?;
        range("scale_alpha_deg", self.scale_alpha_deg, 1e-6, 90.0)?;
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
    /// Trim elevon \[rad\].
    pub elevon_rad: Vec<f64>,
    /// Pitch attitude theta = alpha + gamma \[rad\].
    pub theta_rad: Vec<f64>,
    /// Pitch rate d theta/dt [rad/s] (central differences).
    pub q_rad_s: Vec<f64>,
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
            elevon_rad: vec![],
            theta_rad: vec![],
            q_rad_s: vec![],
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
                j.elevon_rad.push(deg_to_rad(d[ide]));
                j.theta_rad.push(x[7] + FullProblem::gamma(x));
            }
            t0 += s.final_time;
            j.joints_s.push(t0);
            j.leg_propellant_lb.push(leg.propellant_lb);
        }
        let n = j.t.len();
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
        j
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
    /// The reference (as [`JoinedLegs::reference`]) where the legs' air-relative
    /// speed is `v` (on the running maximum of the speed history, clamped).
    pub fn reference_at_speed(&self, v: f64) -> ([f64; N], f64) {
        let mut vmax = f64::NEG_INFINITY;
        let speeds: Vec<f64> = self
            .x
            .iter()
            .map(|x| {
                vmax = vmax.max((x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt());
                vmax
            })
            .collect();
        let n = speeds.len();
        let i = speeds.partition_point(|&s| s <= v).clamp(1, n - 1) - 1;
        let w = ((v - speeds[i]) / (speeds[i + 1] - speeds[i]).max(1e-9)).clamp(0.0, 1.0);
        self.reference(self.t[i] + w * (self.t[i + 1] - self.t[i]))
    }
}

/// Altitude-tracking bandwidth of the guess's flight [rad/s].
const GUESS_TRACK_W: f64 = 0.3;
/// Altitude-tracking damping of the guess's flight [-].
const GUESS_TRACK_ZETA: f64 = 0.8;
/// Largest alpha correction of the guess's altitude tracking \[rad\] (5 deg).
const GUESS_TRACK_MAX_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// The guess's commands at state `x`, from the legs at the same air-relative
/// speed: the legs' throttle command, rocket off (`u_R` large: Phi_R = 1e-4;
/// zero gimbal), and the alpha command that makes the pitch loop command the
/// legs' trim elevon at the legs' alpha (`alpha + (delta_trim + k_q q)/k_alpha`),
/// corrected toward the legs' altitude at that speed (a second-order tracking
/// law through the model's own `dh''/dtheta`: at a given speed this tracks the
/// legs' Q), returned as the loop's feed-forward `u_alpha = alpha_c - a_h`
/// (so the hold changes nothing on this flight).
pub fn guess_controls(p: &FullProblem, j: &JoinedLegs, x: &[f64]) -> [f64; M] {
    let v = (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt();
    let (xr, uac) = j.reference_at_speed(v);
    let g = &p.gains;
    let mut u = [uac, 100.0, 0.0, 0.0];
    let base = FullProblem::alpha(&xr) + (xr[10] + g.k_q_s * xr[7]) / g.k_alpha;
    let (x9, u9) = FullProblem::split(x, &u);
    let e = p.with_ctx(|ctx| p.model(0).eval(&x9, &u9, ctx));
    // h'' = -v3', so dh''/dtheta = -d(v3')/dtheta (lift and thrust normal force)
    let c = (-e.fx[(5, 6)]).max(1.0);
    let w = GUESS_TRACK_W;
    let dh = xr[0] - x[0];
    let dhdot = -xr[5] + x[5];
    let da = ((w * w * dh + 2.0 * GUESS_TRACK_ZETA * w * dhdot) / c)
        .clamp(-GUESS_TRACK_MAX_RAD, GUESS_TRACK_MAX_RAD);
    u[2] = base + da - x[11];
    u
}

/// The guess: [`guess_controls`] flown through the problem's dynamics (RK4 at
/// `dt`, commands held over each step) to the cutoff; the command history
/// becomes `intervals` uniform control nodes.
pub fn build_guess(
    p: &FullProblem,
    j: &JoinedLegs,
    intervals: usize,
    dt: f64,
) -> Result<Guess, String> {
    let mut x = p.x0;
    let mut t = 0.0;
    let mut hist: Vec<[f64; M]> = Vec::new();
    loop {
        let u = guess_controls(p, j, &x);
        hist.push(u);
        if p.cutoff(t, &x) >= 0.0 {
            break;
        }
        if t > p.max_time_s || x.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "the joined legs replayed through the 9-state model do not reach the cutoff (t = {t:.1} s, altitude {:.0} ft, speed {:.1} ft/s)",
                x[0] - p.models[0].options.planet.r_ref_ft,
                (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt()
            ));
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
            p.dynamics(t + stages[st] * dt, &y, &u, 0, &mut k[st]);
        }
        for i in 0..N {
            x[i] += dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        }
        t += dt;
    }
    let t_f = t.max(dt);
    let interp = |tt: f64, u: &mut [f64]| {
        let sidx = (tt / dt).clamp(0.0, (hist.len() - 1) as f64);
        let i0 = (sidx.floor() as usize).min(hist.len() - 1);
        let i1 = (i0 + 1).min(hist.len() - 1);
        let w = sidx - i0 as f64;
        for c in 0..M {
            u[c] = hist[i0][c] + w * (hist[i1][c] - hist[i0][c]);
        }
    };
    Ok(Guess {
        controls: ControlHistory::uniform(M, t_f, intervals, interp),
        switches: vec![0.0; p.n_switches()],
        params: vec![],
    })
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
        Target::Leg2End {
            v_target_ft_s: s.v_target_ft_s,
        },
        s.gains(),
        s.q_limit_psf,
        s.smoothing_lb_s,
        s.phi_max.unwrap_or(legs_problem.phi_max),
        deg_to_rad(s.alpha_min_deg),
        s.max_time_s,
        [s.tol_q_psf, s.tol_qdot_psf_s],
    );
    p.control_scales = [
        s.scale_throttle_control,
        s.scale_throttle_control,
        deg_to_rad(s.scale_alpha_deg),
        deg_to_rad(s.scale_alpha_deg),
    ];
    p.x0 = initial_state(j);
    p
}

/// Solve the legs (the leg-2 config with its leg 1), join them, build the
/// problem and the guess, and check that the guess reaches the cutoff.
pub fn setup(config: FullConfig, observer: &mut dyn Observer) -> Result<FullSetup, FullError> {
    let t0 = std::time::Instant::now();
    let legs_path = config.dir.join(&config.full.legs_config);
    let lcfg = LegConfig::load(&legs_path)?;
    if lcfg.leg != 2 {
        return Err(ConfigError::Invalid {
            file: config.file.clone(),
            field: "full.legs_config".into(),
            message: format!(
                "{} is a leg-{} config; the full trajectory starts from a leg-2 config (solving its leg 1 on the way)",
                legs_path.display(),
                lcfg.leg
            ),
        }
        .into());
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
    let legs = JoinedLegs::new(&[l1, &l2], &lsetup.problem);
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
    let guess = build_guess(&problem, &legs, s.intervals, s.max_step_s).map_err(|message| {
        FullError::Guess {
            file: config.file.clone(),
            message,
        }
    })?;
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
        if !x.iter().all(|v| v.is_finite()) || !(-1.0e4..=1.0e6).contains(&h) || alpha.abs() > 1.0 {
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
    let (sol, failure) = match hsv_tpbvp::solve(p, st.guess.clone(), &st.options, observer) {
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
                "step control failed at iteration {iteration} after {rejections} rejected steps ({cause})"
            )),
        ),
        Err(e) => {
            return Err(FullError::Solve {
                file: st.config.file.clone(),
                message: e.to_string().replace('\n', " "),
            });
        }
    };
    Ok(summarize(st, sol, failure, guess_propellant_lb))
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
            "target": "leg2_end",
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
pub const DERIVED: [&str; 22] = [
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
    "mass_lb",
    "mass_flow_lbm_s",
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
        let o = &self.model(phase).options;
        let (q, _) = self.q_and_grad(x);
        let v = (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt();
        let vh = x[3].hypot(x[4]);
        let vhd = (x[3] * f[3] + x[4] * f[4]) / vh;
        let gdot = (-f[5] * vh + x[5] * vhd) / (vh * vh + x[5] * x[5]);
        let g = &self.gains;
        let delta_c = g.elevon_lag_s * f[10] + x[10];
        let phir = 1.0 / (1.0 + u[1] * u[1]);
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
            x[8] * G0_FT_S2,
            -f[8] * G0_FT_S2,
            if o.engines.rocket { phir } else { 0.0 },
            v,
            self.inertial_speed_ft_s(x),
            self.propellant_lb(x),
            rad_to_deg(x[6]),
            rad_to_deg(x[7]),
            rad_to_deg(delta_c),
            rad_to_deg(u[3]),
            rad_to_deg(self.alpha_command(x, u)),
            rad_to_deg(f[7]),
        ];
        out.copy_from_slice(&vals);
        Ok(())
    }
}

/// The full trajectory's history (trajectory with the derived channels,
/// controls, costates, iterations, summary with the config echoed), for MCAP output.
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
    Ok(h)
}
