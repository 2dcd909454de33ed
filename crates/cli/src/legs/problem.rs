//! The ascent-leg optimal control problem (seed V.B.3, legs 1 and 2) for
//! `hsv_tpbvp`, wrapping the 7-state trimmed model `hsv_dynamics::model7`.
//!
//! # State and controls
//! `x = (r, nu, mu, v1, v2, v3, m, alpha, u_a)` [ft, rad, rad, ft/s x3, slug,
//! rad, -]: the seed's seven states (Eq V.71) plus the flown angle of attack
//! and throttle control `u_a` (`Phi_a = u_a^2`, Eq V.91), which follow the
//! commanded ones `c = (u_a,c, alpha_c)` through a first-order lag `T`:
//! `alpha' = (alpha_c - alpha)/T`, `u_a' = (u_a,c - u_a)/T`.
//!
//! # Why the lag: dQ/dt is control-dependent (Eq V.116)
//! `dQ/dt = (1/2) rho' r' V^2 + rho v . v'` contains `v' = f(x, u)`, so the
//! seed's `Psi = (Q - Q_D, dQ/dt)` (Eqs V.96-V.97) depends on `u(tau)`; the
//! seed's `Psi_x` (Eq V.117) differentiates through the states only and
//! misses `Psi_u du(tau)` (and `Psi_u u'` in the cutoff-time term of Eq
//! V.46). With alpha and `u_a` carried as states, `dQ/dt` is a function of
//! the (augmented) state alone, and Eqs V.43/V.46 hold exactly: the adjoint
//! gradient check (`tests/legs.rs`) confirms both rows of `Psi` to finite
//! differences. The lag is also the alpha regularisation the digitized
//! tables need (alpha chatter at table kinks).
//!
//! # Costs
//! * `phi = (m0 - m(tau)) g0` \[lb\] (Eqs V.103-V.104);
//! * leg 1: the one-sided penalty `K (Q - Q_D)^2 u0[Q - Q_D]` (Eq V.106) is
//!   the solver's inequality penalty on `c = (Q - Q_D)/1 psf` with its gain
//!   schedule; leg 2: `L_2 = K_Q (Q - Q_D)^2` (Eq V.107) as running cost;
//! * both: `K_s (((alpha_c - alpha)/1 deg)^2 + ((u_a,c - u_a)/0.1)^2)` [lb/s]
//!   (small control smoothing), a penalty on `Phi_a > Phi_max` and, with
//!   `controls.alpha_min_deg` in the default penalty form, on the flown alpha
//!   below the aero data's lowest alpha (per 0.1 deg; see "Angle-of-attack
//!   floor" below); leg 1 also penalises altitude below the runway (`h < 0`,
//!   per ft).
//! * with `[heat] heat_flux_limit_btu_ft2_s` (seed IV.B.2): the heat flux
//!   (`hsv_dynamics::heating`, stagnation or windward) above the limit, as the
//!   inequality penalty of Eq V.9 on `c = (q/q_lim - 1)/HEAT_PEN_SCALE`
//!   (per 0.1 % of the limit) with the same gain schedule; the windward model
//!   depends on the flown alpha (a state here), so the constraint is exact in
//!   the augmented state.
//! * cutoff `Omega = (V^2 - V_targ^2)/V_targ^2` on the air-relative speed
//!   (Eqs V.93-V.94; no wind, so air-relative = Earth-relative).
//!
//! # Angle-of-attack floor
//! `controls.alpha_min_deg` (the aero data's lowest alpha) keeps the flown
//! alpha at or above the floor in one of two ways (`controls.alpha_floor`):
//! * [`AlphaFloor::Penalty`] (default, shipped): the inequality penalty of
//!   Eq V.9 on the flown alpha, `c = (alpha_min - alpha)/0.1 deg`, with the
//!   gain schedule of `[cost]` (the flown alpha may sit up to the penalty
//!   tolerance below the floor);
//! * [`AlphaFloor::Command`]: a bound on the *commanded* alpha inside the
//!   control law, `alpha_c,eff = floor(alpha_c)` ([`alpha_floor_command`])
//!   with `alpha_c = u_alpha + g(x)` after the Q-hold feedback and
//!   `floor(a) >= max(a, alpha_min)` (the hard `max` or its C1 blend).
//!   Through the lag `alpha' = (alpha_c,eff - alpha)/T` the flown alpha then
//!   never falls below the floor once at or above it (in the ODE; an RK4
//!   step of `h/T` > 1 can undershoot by a small fraction of the command's
//!   change within the step), and from
//!   a start below it rises toward it, `alpha_min - alpha <= (alpha_min -
//!   alpha(0)) e^(-t/T)`; no penalty. Where the floor acts, `f_x` row 7 and
//!   `f_u` carry its slope (zero where clamped: the Q-hold loop is then
//!   open). Measured on the Q_D sweeps it converges worse than the penalty
//!   (docs/ROBUSTNESS.md "Why leg 2 stops above 1250 psf"), so it is not
//!   shipped.
//!
//! Units: the dynamics crate's (ft, s, slug, rad); costs in lb.

use std::cell::RefCell;

use hsv_dynamics::EvalContext;
use hsv_dynamics::derived::{flight_path_angle_and_grad, qdot7, qdot7_of_air, qdot7_of_eval};
use hsv_dynamics::heating::{HeatModel, Heating};
use hsv_dynamics::model7::{AirData, Control7, Eval7, Model7, State7};
use hsv_dynamics::units::G0_FT_S2;
use hsv_dynamics::vehicle::Vehicle;
use hsv_tpbvp::{Problem, Scales};

/// Number of states of a leg problem.
pub const N: usize = 9;
/// Number of controls (commanded u_a, commanded alpha).
pub const M: usize = 2;
/// Reference alpha for the smoothing cost \[rad\] (1 deg).
pub const ALPHA_REF_RAD: f64 = std::f64::consts::PI / 180.0;
/// Reference throttle control for the smoothing cost [-].
pub const UA_REF: f64 = 0.1;
/// Scale of the leg-1 ground penalty `c = (r_ref - r)/GROUND_PEN_SCALE_FT` \[ft\]
/// (altitude above the runway level).
pub const GROUND_PEN_SCALE_FT: f64 = 1.0;
/// Scale of the equivalence-ratio penalty `c = (Phi_a - Phi_max)/PHI_PEN_SCALE`.
pub const PHI_PEN_SCALE: f64 = 0.01;
/// Scale of the angle-of-attack floor penalty `c = (alpha_min - alpha)/ALPHA_PEN_SCALE_RAD`
/// \[rad\] (0.1 deg: with the penalty tolerance of 1-2 units alpha stays within
/// 0.1-0.2 deg of the aero data's lowest alpha).
pub const ALPHA_PEN_SCALE_RAD: f64 = 0.1 * std::f64::consts::PI / 180.0;
/// How a leg keeps its flown alpha at or above `alpha_min_rad` (see the
/// module docs, "Angle-of-attack floor").
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AlphaFloor {
    /// The commanded alpha (after the Q-hold feedback) is floored in the
    /// control law ([`alpha_floor_command`]): `blend_rad` = 0 is the hard
    /// `max(alpha_c, alpha_min)`, > 0 its C1 blend over
    /// `[alpha_min - blend, alpha_min + blend]`.
    Command {
        /// Half-width of the C1 blend \[rad\] (0: hard clamp).
        blend_rad: f64,
    },
    /// The inequality penalty of Eq V.9 on the flown alpha (per 0.1 deg).
    Penalty,
}

/// The floored alpha command and its slope `d floor / d alpha_c` (Eq V.9's
/// constraint `alpha >= alpha_min` made a property of the control law):
/// with `x = alpha_c - alpha_min` and blend half-width `w`,
/// `floor = alpha_c` for `x >= w`, `alpha_min` for `x <= -w`, and
/// `alpha_min + (x + w)^2 / (4 w)` between (C1, and `>= max(alpha_c,
/// alpha_min)` everywhere, so the flown alpha stays at or above the floor);
/// `w = 0`: the hard `max`, slope 1 at and above the floor, 0 below.
/// Without a floor: the identity.
#[inline]
pub fn alpha_floor_command(alpha_c: f64, alpha_min: Option<f64>, blend_rad: f64) -> (f64, f64) {
    let Some(a_min) = alpha_min else {
        return (alpha_c, 1.0);
    };
    let x = alpha_c - a_min;
    if x >= blend_rad {
        (alpha_c, 1.0)
    } else if x <= -blend_rad {
        (a_min, 0.0)
    } else {
        let s = x + blend_rad;
        (a_min + s * s / (4.0 * blend_rad), s / (2.0 * blend_rad))
    }
}

/// Scale of the heat-flux penalty `c = (q/q_lim - 1)/HEAT_PEN_SCALE` [-]
/// (0.1 % of the limit per unit: with the penalty tolerance of 2 units the
/// converged heat flux stays within 0.2 % of the limit).
pub const HEAT_PEN_SCALE: f64 = 1.0e-3;
/// Smoothing width of the minimum of Q_D and the heat-limited Q in
/// [`LegProblem::q_ref_and_grad`] \[psf\] (the smooth minimum lies at most
/// half of it below the true one, at the crossing).
pub const Q_REF_SMOOTHING_PSF: f64 = 20.0;

/// The heat-flux model of a leg (seed IV.B.2): which flux the history
/// reports and, when `limit_btu_ft2_s` is set, constrains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeatSetting {
    /// Vehicle heating data (nose radius, windward factor).
    pub heating: Heating,
    /// Stagnation or windward.
    pub model: HeatModel,
    /// Limit [BTU/(ft^2 s)] (`None`: reported, not constrained).
    pub limit_btu_ft2_s: Option<f64>,
    /// Angle of attack \[rad\] at which the windward factor is held in the
    /// heat-limited Q reference ([`LegProblem::q_ref_and_grad`]); `None`: the
    /// leg's initial flown alpha.
    pub reference_alpha_rad: Option<f64>,
}

/// Write the gradients of [`command_smoothing`] into a running cost's `L_u` (the commands,
/// `g` itself) and `L_x` (the flown alpha `x[7]` and throttle control `x[8]`: `-g`); the other
/// entries are left as they are.
pub fn command_smoothing_gradients(g: [f64; 2], lx: &mut [f64], lu: &mut [f64]) {
    lu[0] = g[0];
    lu[1] = g[1];
    lx[8] = -g[0];
    lx[7] = -g[1];
}

/// The command smoothing cost of the legs (1-3) and its gradient with
/// respect to the commands `(u_a,c, alpha_c)`:
/// `K_s (((alpha_c - alpha)/1 deg)^2 + ((u_a,c - u_a)/0.1)^2)` [lb/s], with
/// the flown alpha and throttle control at `x[7]`, `x[8]` (the gradient with
/// respect to those states is the negative of this one).
pub fn command_smoothing(k_s: f64, x: &[f64], u: &[f64]) -> (f64, [f64; 2]) {
    let da = (u[1] - x[7]) / ALPHA_REF_RAD;
    let du = (u[0] - x[8]) / UA_REF;
    (
        k_s * (da * da + du * du),
        [2.0 * k_s * du / UA_REF, 2.0 * k_s * da / ALPHA_REF_RAD],
    )
}

/// Ascent leg 1 or 2 as a [`Problem`].
#[derive(Debug)]
pub struct LegProblem {
    /// The 7-state trimmed model (air-breathing only).
    pub model: Model7<Vehicle>,
    ctx: RefCell<EvalContext>,
    /// Leg number (1 or 2).
    pub leg: u32,
    /// Initial state (9).
    pub x0: [f64; N],
    /// Cutoff air-relative speed [ft/s].
    pub v_target_ft_s: f64,
    /// Q_D \[psf\].
    pub q_d_psf: f64,
    /// Leg-2 running-cost gain K_Q [lb/(psf^2 s)].
    pub k_q: f64,
    /// Smoothing weight K_s [lb/s].
    pub k_s: f64,
    /// Control lag T \[s\].
    pub lag_s: f64,
    /// Largest equivalence ratio.
    pub phi_max: f64,
    /// Forward-integration time limit \[s\].
    pub max_time_s: f64,
    /// Constraint tolerances used as reference scales: (psf, psf/s).
    pub tol: [f64; 2],
    /// Reference cost \[lb\].
    pub cost_ref_lb: f64,
    /// Reference duration \[s\].
    pub time_ref_s: f64,
    /// Dynamic-pressure hold feedback gains `(k_p [rad/psf], k_d [rad/(psf/s)])`
    /// (zero: off). See [`LegProblem::q_hold`].
    pub q_hold: [f64; 2],
    /// Reference sizes of the controls `(u_a [-], alpha [rad])` for the
    /// solver's weighting and trust radius.
    pub control_scales: [f64; 2],
    /// Lowest flown angle of attack \[rad\] (`None`: no floor), enforced as
    /// `alpha_floor` says. Defaults to none; the configs set the aero data's
    /// lowest alpha.
    pub alpha_min_rad: Option<f64>,
    /// How `alpha_min_rad` is enforced (default: the penalty of Eq V.9).
    pub alpha_floor: AlphaFloor,
    /// Heat-flux model and optional limit (default: the vehicle's heating
    /// data, stagnation point, no limit).
    pub heat: HeatSetting,
    /// Terminal dynamic-pressure target of `Psi` \[psf\] (`None`: `q_d_psf`).
    /// A heat-flux limit below the flux at (Q_D, V_targ) needs a lower one.
    pub q_final_psf: Option<f64>,
    /// Optional third terminal constraint of `Psi`: the Earth-relative flight-path angle at
    /// the cutoff (`None`: the seed's two, Eqs V.96-V.97). See [`GammaFinal`].
    pub gamma_final: Option<GammaFinal>,
}

/// A terminal flight-path angle `Psi_3 = gamma(tau) - gamma_f` (Eq V.76; an addition to the
/// seed's leg-1 conditions, `target.gamma_final_deg`).
///
/// Why: leg 1 ends with `Q = Q_D` and `dQ/dt = 0` (Eq V.96), which fixes the acceleration at
/// the cutoff to `a = V^2 sin(gamma) / (2 H)` (`dQ/dt = 0` with `rho'/rho = -1/H` gives
/// `h' = 2 H a / V`). Leg 2 must then keep `d2Q/dt2 = 0`, i.e. turn the path at
/// `gamma' = -(a/V)(gamma + sin gamma)/cos gamma` (to first order in `H'` and `a'`), while the
/// lift can at most pull it down at `(L_min/m - g cos gamma)/V`. With the aero data's lowest
/// alpha (-1 deg, CL = -0.0187) the hold is reachable only below a flight-path angle of about
/// 24.5 deg at 1000 psf and 26.6 deg at 2000 psf (V = 2000 ft/s, H = 20,800 ft; 22 deg with zero
/// lift); a leg 1 that ends steeper (24-51 deg over Q_D = 1000-2000 psf along the Q_D sweep)
/// hands leg 2 a pushover the data cannot fly. This constraint lets the
/// user end leg 1 on a holdable path (docs/ROBUSTNESS.md, "Q_D trade").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GammaFinal {
    /// Target flight-path angle `gamma_f` \[rad\].
    pub target_rad: f64,
    /// Tolerance of `|gamma(tau) - gamma_f|` \[rad\] (the constraint's reference scale).
    pub tol_rad: f64,
}

impl LegProblem {
    /// A leg problem.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: Model7<Vehicle>,
        leg: u32,
        x0: [f64; N],
        v_target_ft_s: f64,
        q_d_psf: f64,
        k_q: f64,
        k_s: f64,
        lag_s: f64,
        phi_max: f64,
        max_time_s: f64,
        tol: [f64; 2],
    ) -> Self {
        let heating = model.vehicle.heating;
        Self {
            model,
            ctx: RefCell::new(EvalContext::new()),
            leg,
            x0,
            v_target_ft_s,
            q_d_psf,
            k_q,
            k_s,
            lag_s,
            phi_max,
            max_time_s,
            tol,
            cost_ref_lb: if leg == 1 { 2.0e4 } else { 1.0e5 },
            time_ref_s: if leg == 1 { 100.0 } else { 500.0 },
            q_hold: [0.0; 2],
            control_scales: [0.05, 0.01],
            alpha_min_rad: None,
            alpha_floor: AlphaFloor::Penalty,
            heat: HeatSetting {
                heating,
                model: HeatModel::Stagnation,
                limit_btu_ft2_s: None,
                reference_alpha_rad: None,
            },
            q_final_psf: None,
            gamma_final: None,
        }
    }

    /// Heat flux [BTU/(ft^2 s)] of the leg's heat model and its gradient
    /// over the augmented state (9): density through the altitude
    /// (`d rho/dh`), the air-relative speed (= Earth-relative, no wind) and,
    /// for the windward model, the flown alpha `x[7]`.
    pub fn heat_flux_and_grad(&self, x: &[f64]) -> (f64, [f64; N]) {
        self.heat_flux_and_grad_in(x, self.density(x))
    }

    /// [`LegProblem::heat_flux_and_grad`] in the air `(rho [slug/ft^3], d rho/dh [slug/ft^4])`
    /// at `x` (the model atmosphere's, [`LegProblem::density`]; a study's replay passes the
    /// dispersed one).
    pub fn heat_flux_and_grad_in(&self, x: &[f64], (rho, drho_dh): (f64, f64)) -> (f64, [f64; N]) {
        let v = (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt();
        let h = self.heat.heating.heat_flux(self.heat.model, rho, v, x[7]);
        let mut g = [0.0; N];
        g[0] = h.dq_dh(drho_dh);
        if v > 0.0 {
            for i in 3..6 {
                g[i] = h.dq_dv * x[i] / v;
            }
        }
        g[7] = h.dq_dalpha;
        (h.q_btu_ft2_s, g)
    }

    /// Index of the heat-flux inequality (when a limit is set).
    fn heat_index(&self) -> Option<usize> {
        self.heat
            .limit_btu_ft2_s
            .map(|_| hsv_tpbvp::Problem::n_inequalities(self) - 1)
    }

    /// The terminal Q target of `Psi` \[psf\] and its gradient: `q_final_psf`
    /// when set, else the reference [`LegProblem::q_ref_and_grad`] (Q_D
    /// without a heat-flux limit).
    pub fn q_final_target(&self, x: &[f64]) -> (f64, [f64; N]) {
        match self.q_final_psf {
            Some(q) => (q, [0.0; N]),
            None => self.q_ref_and_grad(x),
        }
    }

    /// The dynamic pressure leg 2 holds \[psf\] and its gradient over the
    /// augmented state: Q_D without a heat-flux limit (gradient zero, so
    /// the earlier formulation is unchanged bit for bit); with one, the
    /// smooth minimum of Q_D and the Q at which the heat flux equals the
    /// limit at the current speed (windward model: with the factor F at the
    /// leg's initial alpha, held, see the code):
    /// `q = k sqrt(rho/R_n) V^3 F = k F sqrt(2 Q/R_n) V^2`, so
    /// `Q_h = R_n (q_lim / (k F V^2))^2 / 2`, and
    /// `Q_ref = (Q_D + Q_h - sqrt((Q_D - Q_h)^2 + d^2))/2`, `d` = [`Q_REF_SMOOTHING_PSF`].
    /// The K_Q running cost (Eq V.107), the Q-hold loop and (unless
    /// `q_final_psf` is given) the terminal `Psi` use it: leg 2 then holds
    /// the largest Q the two limits allow, and the heat-flux penalty (Eq V.9)
    /// enforces the limit.
    pub fn q_ref_and_grad(&self, x: &[f64]) -> (f64, [f64; N]) {
        let Some(lim) = self.heat.limit_btu_ft2_s else {
            return (self.q_d_psf, [0.0; N]);
        };
        let v2 = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
        // windward: the factor at the leg's initial alpha, held (a reference
        // that moved with the flown alpha would feed back through the loop:
        // dQ_h/dalpha ~ -0.3 Q_h per deg makes k_p dQ_h/dalpha ~ 5 deg/deg,
        // an unstable alpha loop); the penalty carries the alpha dependence
        let f = match self.heat.model {
            HeatModel::Stagnation => 1.0,
            HeatModel::Windward => {
                let a = self.heat.reference_alpha_rad.unwrap_or(self.x0[7]);
                self.heat.heating.windward_factor(a).0
            }
        };
        let r = lim / (hsv_dynamics::heating::SUTTON_GRAVES_K_US * f * v2);
        let qh = 0.5 * self.heat.heating.nose_radius_ft * r * r;
        let a = self.q_d_psf;
        let d = a - qh;
        let sq = (d * d + Q_REF_SMOOTHING_PSF * Q_REF_SMOOTHING_PSF).sqrt();
        let m = 0.5 * (a + qh - sq);
        let dm_dqh = 0.5 * (1.0 + d / sq);
        let mut g = [0.0; N];
        // dQ_h/dv_i = -4 Q_h v_i / V^2
        for i in 3..6 {
            g[i] = dm_dqh * (-4.0 * qh * x[i] / v2);
        }
        (m, g)
    }

    /// Enable the dynamic-pressure hold feedback (leg 2) with gains
    /// `k_p` [rad/psf] and `k_d` [rad/(psf/s)].
    pub fn with_q_hold(mut self, k_p: f64, k_d: f64) -> Self {
        self.q_hold = [k_p, k_d];
        self
    }

    /// Whether the Q-hold feedback is on.
    pub fn q_hold_on(&self) -> bool {
        self.q_hold != [0.0, 0.0]
    }

    /// The Q-hold feedback term of the alpha command \[rad\]:
    /// `g(x) = k_p (Q - Q_D) + k_d dQ/dt`, from the rates `f7` of the 7-state
    /// model at `x` (so no extra model evaluation).
    ///
    /// The flown alpha follows `alpha_c = u_alpha + g(x)` through the lag, so
    /// the solver's control `u_alpha` is a feed-forward around a stabilising
    /// dynamic-pressure loop (a feedback-stabilised parameterisation of the
    /// same control space: any alpha history is reached by exactly one
    /// `u_alpha` history along its own trajectory, so the optimum is the
    /// same; only the conditioning of the gradient problem changes: the
    /// long-period height/phugoid response of Q to alpha, which makes the
    /// steepest-descent iteration on leg 2 slow, is damped by the loop).
    pub fn q_hold(&self, x: &[f64], f7: &State7) -> f64 {
        if !self.q_hold_on() {
            return 0.0;
        }
        self.q_hold_of_air(x, f7, &self.air_at(x))
    }

    /// [`LegProblem::q_hold`] with the air data at `x` given (from
    /// [`Model7::f_and_air`](hsv_dynamics::model7::Model7::f_and_air), the evaluation that
    /// gave `f7`): the same bits, without asking the atmosphere again.
    #[inline]
    pub fn q_hold_of_air(&self, x: &[f64], f7: &State7, air: &AirData) -> f64 {
        if !self.q_hold_on() {
            return 0.0;
        }
        let x7 = State7::from_column_slice(&x[..7]);
        let (q_ref, _) = self.q_ref_and_grad(x);
        let qd = qdot7_of_air(&x7, f7, air.density_slug_ft3, air.drho_dh);
        self.q_hold[0] * (air.q_psf - q_ref) + self.q_hold[1] * qd
    }

    /// The model atmosphere's air data at `x` (the values [`Model7::f_and_air`] reports
    /// there, bit for bit).
    ///
    /// [`Model7::f_and_air`]: hsv_dynamics::model7::Model7::f_and_air
    pub fn air_at(&self, x: &[f64]) -> AirData {
        let o = &self.model.options;
        let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
        let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
        AirData {
            density_slug_ft3: at.density_slug_ft3,
            drho_dh: at.drho_dh,
            q_psf: at.density_slug_ft3 * vv * 0.5,
            mach: vv.sqrt() / at.speed_of_sound_ft_s,
        }
    }

    /// `g(x)` of [`LegProblem::q_hold`] and its gradient over the augmented
    /// state (9), from the model evaluation `e` at `x`.
    fn q_hold_and_grad(&self, x: &[f64], e: &Eval7) -> (f64, [f64; N]) {
        let x7 = State7::from_column_slice(&x[..7]);
        let (q, qx) = self.q_and_grad(x);
        let (qd, g10) = qdot7_of_eval(&self.model, &x7, e);
        let [kp, kd] = self.q_hold;
        let (q_ref, rx) = self.q_ref_and_grad(x);
        let mut g = [0.0; N];
        for j in 0..7 {
            g[j] = kp * (qx[j] - rx[j]) + kd * g10[j];
        }
        g[7] = kp * (qx[7] - rx[7]) + kd * g10[9];
        g[8] = kp * (qx[8] - rx[8]) + kd * g10[7];
        (kp * (q - q_ref) + kd * qd, g)
    }

    /// The solver control `u_alpha` that commands `alpha_c` at state `x`
    /// (subtracts the Q-hold term; identity when the hold is off).
    pub fn feedforward_alpha(&self, x: &[f64], alpha_c: f64) -> f64 {
        if !self.q_hold_on() {
            return alpha_c;
        }
        let (x7, u7) = Self::split(x);
        let f7 = self.model.f(&x7, &u7, &mut self.ctx.borrow_mut());
        alpha_c - self.q_hold(x, &f7)
    }

    /// The alpha command the lag follows \[rad\] at a state and solver
    /// control: `u_alpha + g(x)` through the command floor
    /// ([`LegProblem::floored_command`]).
    pub fn alpha_command(&self, x: &[f64], u: &[f64]) -> f64 {
        if !self.q_hold_on() {
            return self.floored_command(u[1]).0;
        }
        let (x7, u7) = Self::split(x);
        let f7 = self.model.f(&x7, &u7, &mut self.ctx.borrow_mut());
        self.floored_command(u[1] + self.q_hold(x, &f7)).0
    }

    /// The leg's command floor on an alpha command `alpha_c = u_alpha + g(x)`
    /// \[rad\]: `(alpha_c,eff, d alpha_c,eff / d alpha_c)` by
    /// [`alpha_floor_command`] with [`AlphaFloor::Command`] and a floor set;
    /// `(alpha_c, 1)` otherwise (the penalty form, or no floor).
    #[inline]
    pub fn floored_command(&self, alpha_c: f64) -> (f64, f64) {
        match self.alpha_floor {
            AlphaFloor::Command { blend_rad } => {
                alpha_floor_command(alpha_c, self.alpha_min_rad, blend_rad)
            }
            AlphaFloor::Penalty => (alpha_c, 1.0),
        }
    }

    /// The flown-alpha rate of the command lag, `(floor(alpha_c) - alpha)/T`
    /// [rad/s], and its slope over `alpha_c` [1/s] (zero where the floor
    /// clamps): row 7 of `f` for the command `alpha_c = u_alpha + g(x)`.
    /// The one implementation of the leg's alpha control law, for the leg
    /// problem and the study's replay of it.
    #[inline]
    pub fn alpha_lag_rate(&self, alpha_c: f64, alpha: f64) -> (f64, f64) {
        let (a, d) = self.floored_command(alpha_c);
        ((a - alpha) / self.lag_s, d / self.lag_s)
    }

    /// Whether the flown alpha is penalised below the floor (Eq V.9:
    /// [`AlphaFloor::Penalty`] with a floor set).
    fn alpha_penalty_on(&self) -> bool {
        self.alpha_min_rad.is_some() && self.alpha_floor == AlphaFloor::Penalty
    }

    fn split(x: &[f64]) -> (State7, Control7) {
        (
            State7::from_column_slice(&x[..7]),
            Control7::new(x[8], 0.0, x[7]),
        )
    }

    /// The model atmosphere's density \[slug/ft^3\] and its altitude slope \[slug/ft^4\] at an
    /// augmented state: the air the leg's Q, heat flux, running cost and path constraints see.
    pub fn density(&self, x: &[f64]) -> (f64, f64) {
        let o = &self.model.options;
        let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
        (at.density_slug_ft3, at.drho_dh)
    }

    /// Q \[psf\] and dQ/dx (9) at an augmented state.
    pub fn q_and_grad(&self, x: &[f64]) -> (f64, [f64; N]) {
        self.q_and_grad_in(x, self.density(x))
    }

    /// [`LegProblem::q_and_grad`] in the air `(rho, d rho/dh)` at `x` (see
    /// [`LegProblem::heat_flux_and_grad_in`]).
    pub fn q_and_grad_in(&self, x: &[f64], (rho, drho_dh): (f64, f64)) -> (f64, [f64; N]) {
        let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
        let mut g = [0.0; N];
        g[0] = 0.5 * drho_dh * vv;
        g[3] = rho * x[3];
        g[4] = rho * x[4];
        g[5] = rho * x[5];
        (0.5 * rho * vv, g)
    }

    /// dQ/dt [psf/s] and its gradient over the augmented state (Eq V.116 with
    /// the control dependence carried by the alpha and u_a states).
    pub fn qdot_and_grad(&self, x: &[f64]) -> (f64, [f64; N]) {
        let (x7, u7) = Self::split(x);
        let (qd, g10) = qdot7(&self.model, &x7, &u7, &mut self.ctx.borrow_mut());
        let mut g = [0.0; N];
        g[..7].copy_from_slice(&g10[..7]);
        g[7] = g10[9];
        g[8] = g10[7];
        (qd, g)
    }

    /// Mach number at a state.
    pub fn mach(&self, x: &[f64]) -> f64 {
        let o = &self.model.options;
        let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
        (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt() / at.speed_of_sound_ft_s
    }

    /// Propellant used since the leg start \[lb\].
    pub fn propellant_lb(&self, x: &[f64]) -> f64 {
        (self.x0[6] - x[6]) * G0_FT_S2
    }

    /// Run `f` with the problem's evaluation context (trim warm start, logs).
    pub fn with_ctx<R>(&self, f: impl FnOnce(&mut EvalContext) -> R) -> R {
        f(&mut self.ctx.borrow_mut())
    }

    /// Trim statistics accumulated by the problem's evaluation context.
    pub fn trim_stats(&self) -> hsv_dynamics::TrimStats {
        self.ctx.borrow().trim
    }

    /// Number of distinct out-of-range table evaluations logged.
    pub fn out_of_range_summary(&self) -> String {
        self.ctx.borrow().log.to_string()
    }

    /// The running cost (Problem::running_cost) in the air `air = (rho, d rho/dh)` at `x`
    /// (see [`LegProblem::heat_flux_and_grad_in`]): the command smoothing, and on leg 2
    /// `K_Q (Q - Q_ref)^2` (Eq V.107).
    pub fn running_cost_in(&self, x: &[f64], u: &[f64], air: (f64, f64)) -> f64 {
        let (ls, _) = self.smoothing(x, u);
        if self.leg == 2 {
            let (q, _) = self.q_and_grad_in(x, air);
            let d = q - self.q_ref_and_grad(x).0;
            ls + self.k_q * d * d
        } else {
            ls
        }
    }

    /// The running cost's gradients in the air `air` at `x` (see [`LegProblem::running_cost_in`]).
    pub fn running_cost_gradients_in(
        &self,
        x: &[f64],
        u: &[f64],
        air: (f64, f64),
        lx: &mut [f64],
        lu: &mut [f64],
    ) {
        command_smoothing_gradients(self.smoothing(x, u).1, lx, lu);
        if self.leg == 2 {
            let (q, qx) = self.q_and_grad_in(x, air);
            let (q_ref, rx) = self.q_ref_and_grad(x);
            let k = 2.0 * self.k_q * (q - q_ref);
            for i in 0..N {
                lx[i] += k * (qx[i] - rx[i]);
            }
        }
    }

    /// The path inequalities (Problem::inequalities) in the air `air = (rho, d rho/dh)` at `x`
    /// (see [`LegProblem::heat_flux_and_grad_in`]).
    pub fn inequalities_in(&self, x: &[f64], air: (f64, f64), c: &mut [f64]) {
        c[0] = (x[8] * x[8] - self.phi_max) / PHI_PEN_SCALE;
        if self.leg == 1 {
            let (q, _) = self.q_and_grad_in(x, air);
            c[1] = q - self.q_d_psf;
            c[2] = (self.model.options.planet.r_ref_ft - x[0]) / GROUND_PEN_SCALE_FT;
        }
        if let (true, Some(a)) = (self.alpha_penalty_on(), self.alpha_min_rad) {
            let k = if self.leg == 1 { 3 } else { 1 };
            c[k] = (a - x[7]) / ALPHA_PEN_SCALE_RAD;
        }
        if let (Some(k), Some(lim)) = (self.heat_index(), self.heat.limit_btu_ft2_s) {
            let (q, _) = self.heat_flux_and_grad_in(x, air);
            c[k] = (q / lim - 1.0) / HEAT_PEN_SCALE;
        }
    }

    /// The path inequalities' state Jacobian in the air `air` at `x` (they do not depend on the
    /// controls).
    pub fn inequality_jacobians_in(&self, x: &[f64], air: (f64, f64), cx: &mut [f64]) {
        cx[8] = 2.0 * x[8] / PHI_PEN_SCALE;
        if self.leg == 1 {
            let (_, qx) = self.q_and_grad_in(x, air);
            cx[N..2 * N].copy_from_slice(&qx);
            cx[2 * N] = -1.0 / GROUND_PEN_SCALE_FT;
        }
        if self.alpha_penalty_on() {
            let k = if self.leg == 1 { 3 } else { 1 };
            cx[k * N + 7] = -1.0 / ALPHA_PEN_SCALE_RAD;
        }
        if let (Some(k), Some(lim)) = (self.heat_index(), self.heat.limit_btu_ft2_s) {
            let (_, qx) = self.heat_flux_and_grad_in(x, air);
            for (j, g) in qx.iter().enumerate() {
                cx[k * N + j] = g / (lim * HEAT_PEN_SCALE);
            }
        }
    }

    fn smoothing(&self, x: &[f64], u: &[f64]) -> (f64, [f64; 2]) {
        command_smoothing(self.k_s, x, u)
    }
}

impl Problem for LegProblem {
    fn n_states(&self) -> usize {
        N
    }
    fn n_controls(&self) -> usize {
        M
    }
    fn n_constraints(&self) -> usize {
        2 + self.gamma_final.is_some() as usize
    }
    fn n_inequalities(&self) -> usize {
        (if self.leg == 1 { 3 } else { 1 })
            + self.alpha_penalty_on() as usize
            + self.heat.limit_btu_ft2_s.is_some() as usize
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(&self.x0);
    }
    fn dynamics(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize, f: &mut [f64]) {
        let (x7, u7) = Self::split(x);
        let (f7, air) = self.model.f_and_air(&x7, &u7, &mut self.ctx.borrow_mut());
        f[..7].copy_from_slice(f7.as_slice());
        f[7] = self
            .alpha_lag_rate(u[1] + self.q_hold_of_air(x, &f7, &air), x[7])
            .0;
        f[8] = (u[0] - x[8]) / self.lag_s;
    }
    fn dynamics_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        let (x7, u7) = Self::split(x);
        let e = self.model.eval(&x7, &u7, &mut self.ctx.borrow_mut());
        // the command floor's slope (1 where inactive: the products below
        // are then exactly the unfloored ones; 0 where it clamps)
        for r in 0..7 {
            for c in 0..7 {
                fx[r * N + c] = e.fx[(r, c)];
            }
            fx[r * N + 7] = e.fu[(r, 2)];
            fx[r * N + 8] = e.fu[(r, 0)];
        }
        fx[7 * N + 7] = -1.0 / self.lag_s;
        let d = if self.q_hold_on() {
            let (g, gx) = self.q_hold_and_grad(x, &e);
            let d = self.floored_command(u[1] + g).1;
            for (j, gj) in gx.iter().enumerate() {
                fx[7 * N + j] += d * gj / self.lag_s;
            }
            d
        } else {
            self.floored_command(u[1]).1
        };
        fx[8 * N + 8] = -1.0 / self.lag_s;
        fu[7 * M + 1] = d / self.lag_s;
        fu[8 * M] = 1.0 / self.lag_s;
    }
    fn running_cost(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize) -> f64 {
        self.running_cost_in(x, u, self.density(x))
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
        self.running_cost_gradients_in(x, u, self.density(x), lx, lu)
    }
    fn hamiltonian_uu(
        &self,
        _t: f64,
        _x: &[f64],
        _u: &[f64],
        _phase: usize,
        _lambda: &[f64],
        huu: &mut [f64],
    ) -> bool {
        // f is linear in the commands (the lag), so H_uu is the smoothing term's
        huu[0] = 2.0 * self.k_s / (UA_REF * UA_REF);
        huu[3] = 2.0 * self.k_s / (ALPHA_REF_RAD * ALPHA_REF_RAD);
        huu[1] = 0.0;
        huu[2] = 0.0;
        self.k_s > 0.0
    }
    fn inequalities(&self, _t: f64, x: &[f64], _u: &[f64], _phase: usize, c: &mut [f64]) {
        self.inequalities_in(x, self.density(x), c)
    }
    fn inequality_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        _u: &[f64],
        _phase: usize,
        cx: &mut [f64],
        _cu: &mut [f64],
    ) {
        self.inequality_jacobians_in(x, self.density(x), cx)
    }
    fn terminal_cost(&self, _t: f64, x: &[f64]) -> f64 {
        self.propellant_lb(x)
    }
    fn terminal_cost_gradient(&self, _t: f64, _x: &[f64], phi_x: &mut [f64]) -> f64 {
        phi_x[6] = -G0_FT_S2;
        0.0
    }
    fn cutoff(&self, _t: f64, x: &[f64]) -> f64 {
        let vt2 = self.v_target_ft_s * self.v_target_ft_s;
        (x[3] * x[3] + x[4] * x[4] + x[5] * x[5] - vt2) / vt2
    }
    fn cutoff_gradient(&self, _t: f64, x: &[f64], omega_x: &mut [f64]) -> f64 {
        let vt2 = self.v_target_ft_s * self.v_target_ft_s;
        omega_x[3] = 2.0 * x[3] / vt2;
        omega_x[4] = 2.0 * x[4] / vt2;
        omega_x[5] = 2.0 * x[5] / vt2;
        0.0
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        psi[0] = self.q_and_grad(x).0 - self.q_final_target(x).0;
        psi[1] = self.qdot_and_grad(x).0;
        if let Some(g) = self.gamma_final {
            psi[2] = flight_path_angle_and_grad([x[3], x[4], x[5]]).0 - g.target_rad;
        }
    }
    fn constraints_jacobian(&self, _t: f64, x: &[f64], psi_x: &mut [f64], _psi_t: &mut [f64]) {
        let (_, qx) = self.q_and_grad(x);
        let (_, rx) = self.q_final_target(x);
        for i in 0..N {
            psi_x[i] = qx[i] - rx[i];
        }
        psi_x[N..2 * N].copy_from_slice(&self.qdot_and_grad(x).1);
        if self.gamma_final.is_some() {
            let row = &mut psi_x[2 * N..3 * N];
            row.fill(0.0);
            row[3..6].copy_from_slice(&flight_path_angle_and_grad([x[3], x[4], x[5]]).1);
        }
    }
    fn max_time(&self) -> f64 {
        self.max_time_s
    }
    fn scales(&self) -> Scales {
        Scales {
            states: vec![1.0e4, 1.0e-3, 1.0e-3, 1.0e3, 1.0e2, 1.0e2, 1.0e2, 0.02, 0.1],
            controls: self.control_scales.to_vec(),
            constraints: self
                .tol
                .iter()
                .copied()
                .chain(self.gamma_final.map(|g| g.tol_rad))
                .collect(),
            params: vec![],
            cost: self.cost_ref_lb,
            time: self.time_ref_s,
        }
    }
    fn constraint_names(&self) -> Vec<String> {
        let mut names = vec!["q_minus_q_target_psf".into(), "qdot_psf_s".into()];
        if self.gamma_final.is_some() {
            names.push("gamma_minus_gamma_final_rad".into());
        }
        names
    }
}
