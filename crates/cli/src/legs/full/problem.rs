//! The full-trajectory optimal control problem on the nine-state model
//! (`hsv_dynamics::model9`, seed V.B.2.b-c) with a fixed stabilising pitch
//! loop as a reparameterisation of the elevon history.
//!
//! # State, controls, loop
//! `x = (r, nu, mu, v1, v2, v3, theta, q, m, u_a, delta_e, a_h)` [ft, rad, rad,
//! ft/s x3, rad, rad/s, slug, -, rad, rad]: the seed's nine states (Eq V.20) plus
//! the flown air-breathing throttle control `u_a` (`Phi_a = u_a^2`, Eq V.36),
//! the flown elevon `delta_e` and the dynamic-pressure hold's alpha offset
//! `a_h`, which follow their commands through first order lags (`T_a`, as
//! legs 1-3, the elevon actuator `T_e`, and `T_h`, the legs' 2 s alpha lag,
//! which keeps the hold's bandwidth below the pitch loop's). Controls
//! `c = (u_a,c, u_R, u_alpha, delta_R)`: the throttle command, the rocket
//! throttle control (Eq V.37) and the gimbal (both acting directly), and the
//! alpha feed-forward of the pitch loop
//!
//! ```text
//! a_h'     = (w(V) (k_p (Q - Q_D) + k_d dQ/dt) - a_h) / T_h    (dynamic-pressure hold, blended in by speed)
//! alpha_c  = u_alpha + a_h
//! delta_c  = k_alpha (alpha_c - alpha) - k_q q                 (pitch loop, alpha = theta - gamma, Eq V.24)
//! delta_e' = (delta_c - delta_e) / T_e,   u_a' = (u_a,c - u_a) / T_a
//! delta_R  = u_R,gimbal + k_Ra (alpha_c - alpha) - k_Rq q        (gimbal loop, rocket phases)
//! ```
//!
//! In the phases with the rocket on ([`Target::Orbit`] after `t_ign`) the
//! gimbal control is the feed-forward of a second pitch loop on the same
//! alpha error, so that the attitude stays controlled where the elevon loses
//! its authority (Q -> 0 on the climb to orbit); `delta_R` is affine in the
//! gimbal control with slope 1, so this too is a reparameterisation. The
//! hold acts only in the air-breathing-only phase (`w(V)` times 0 once the
//! rocket is lit): the orbit climb leaves Q = Q_D on purpose.
//!
//! Along any trajectory every elevon history is produced by exactly one
//! `u_alpha` history (the map `u_alpha -> delta_c` is affine with slope
//! `k_alpha != 0` at each instant), so the reachable set and the optimum are
//! those of the open-loop elevon problem; the loop only makes the forward
//! sweep well conditioned (the open-loop short-period mode is statically
//! unstable over most of the ascent: see docs/LEGS.md, "Full trajectory").
//! With the flown throttle and elevon as states, `dQ/dt` (Eq V.116) is a
//! function of the state in the air-breathing phase, so the leg-2 terminal
//! constraint `Psi = (Q - Q_D, dQ/dt)` needs no control term.
//!
//! # Phases and boundary conditions
//! [`Target::Leg2End`]: one phase (air-breathing), cutoff on the air-relative
//! speed (Eq V.94), `Psi = (Q - Q_D, dQ/dt)` (Eq V.97): legs 1 and 2 joined.
//! [`Target::Orbit`]: three phases split by the switch times `t_ign <= t_off`
//! (air-breathing; both; rocket), cutoff on the inertial horizontal speed
//! (Eq V.17), `Psi = (r - r_targ, v3)` (Eq V.18), as leg 3.
//!
//! # Cost
//! `phi = (m0 - m(tau)) g0` \[lb\] (Eq V.57) plus the one-sided
//! `K (Q - Q_D)^2 u0[Q - Q_D]` over the whole trajectory (Eq V.58, the
//! solver's inequality penalty with its gain schedule), penalties on
//! `Phi_a > phi_max`, the flown alpha below the aero data, the elevon beyond
//! its limits and the altitude below the runway, and a small throttle
//! smoothing `K_s ((u_a,c - u_a)/0.1)^2`.
//!
//! Units: the dynamics crate's (ft, s, slug, rad); costs in lb.

use std::cell::RefCell;

use hsv_dynamics::eom::Scalar;
use hsv_dynamics::model7::ModelOptions;
use hsv_dynamics::model9::{Control9, Eval9, Model9, State9};
use hsv_dynamics::units::G0_FT_S2;
use hsv_dynamics::vehicle::Vehicle;
use hsv_dynamics::{Engines, EvalContext};
use hsv_tpbvp::{Problem, Scales};

use crate::legs::leg3::RocketThrottleMap;

/// Number of states.
pub const N: usize = 12;
/// Number of controls `(u_a,c, u_R, u_alpha, delta_R)`.
pub const M: usize = 4;
/// Reference throttle control of the smoothing cost [-].
pub const UA_REF: f64 = 0.1;
/// Scale of the equivalence-ratio penalty `(Phi_a - phi_max)/PHI_PEN_SCALE`.
pub const PHI_PEN_SCALE: f64 = 0.01;
/// Scale of the alpha-floor and elevon-limit penalties \[rad\] (0.1 deg).
pub const ANGLE_PEN_SCALE_RAD: f64 = 0.1 * std::f64::consts::PI / 180.0;
/// Scale of the ground penalty \[ft\].
pub const GROUND_PEN_SCALE_FT: f64 = 1.0;
/// Number of inequalities: Phi_a, Q, alpha floor, elevon max, elevon min, ground.
pub const N_INEQ: usize = 6;

/// Terminal conditions of a full-trajectory problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// Legs 1 and 2 joined: air-breathing only, cutoff at the air-relative
    /// speed `v_target_ft_s`, `Psi = (Q - Q_D, dQ/dt)`.
    Leg2End {
        /// Cutoff air-relative speed [ft/s].
        v_target_ft_s: f64,
    },
    /// To orbit (as leg 3): switch times `(t_ign, t_off)`, cutoff at the
    /// circular speed, `Psi = (r - r_targ, v3)`.
    Orbit {
        /// Target radius \[ft\].
        r_target_ft: f64,
        /// Circular speed at the target radius [ft/s].
        v_circ_ft_s: f64,
    },
}

/// Gains of the pitch and dynamic-pressure loops (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loop {
    /// Elevon per alpha error, k_alpha [rad/rad].
    pub k_alpha: f64,
    /// Elevon per pitch rate, k_q [rad/(rad/s)] = \[s\].
    pub k_q_s: f64,
    /// Elevon actuator lag T_e \[s\].
    pub elevon_lag_s: f64,
    /// Throttle lag T_a \[s\].
    pub throttle_lag_s: f64,
    /// Q-hold lag T_h \[s\].
    pub q_hold_lag_s: f64,
    /// Q-hold proportional gain k_p [rad/psf].
    pub q_hold_kp: f64,
    /// Q-hold derivative gain k_d [rad/(psf/s)].
    pub q_hold_kd: f64,
    /// Air-relative speeds where the Q-hold blend w(V) starts and reaches 1
    /// [ft/s] (cubic smoothstep between them).
    pub q_hold_blend_ft_s: [f64; 2],
    /// Gimbal per alpha error, k_Ra [rad/rad] (rocket phases).
    pub gimbal_k_alpha: f64,
    /// Gimbal per pitch rate, k_Rq [rad/(rad/s)] = \[s\] (rocket phases).
    pub gimbal_k_q_s: f64,
    /// Dynamic pressure of the elevon loop's fade-out Q0 \[psf\]: the elevon
    /// command is scaled by `Q/(Q + Q0)` (0: no fade).
    pub elevon_fade_q_psf: f64,
    /// Reaction-control pitch authority a_RCS [rad/s^2] in the rocket phases,
    /// driven by the gimbal loop's command: `q' += a_RCS delta_R / L`
    /// (0: none).
    pub rcs_pitch_accel_rad_s2: f64,
}

/// The full-trajectory problem (see the module docs).
#[derive(Debug)]
pub struct FullProblem {
    /// Nine-state models of the phases (air / air + rocket / rocket).
    pub models: [Model9<Vehicle>; 3],
    ctx: RefCell<EvalContext>,
    /// Initial state (11).
    pub x0: [f64; N],
    /// Terminal conditions.
    pub target: Target,
    /// Loop gains.
    pub gains: Loop,
    /// Q_D \[psf\].
    pub q_d_psf: f64,
    /// Throttle smoothing weight K_s [lb/s].
    pub k_s: f64,
    /// Largest equivalence ratio.
    pub phi_max: f64,
    /// Lowest flown alpha \[rad\] (penalised below).
    pub alpha_min_rad: f64,
    /// Elevon limits \[rad\].
    pub delta_e_limits_rad: [f64; 2],
    /// Gimbal limit \[rad\] (the vehicle's rocket `gimbal_max`).
    pub gimbal_max_rad: f64,
    /// Forward-integration limit \[s\].
    pub max_time_s: f64,
    /// Constraint tolerances (the solver's constraint scales).
    pub tol: [f64; 2],
    /// Control reference sizes `(u_a, u_R, u_alpha [rad], delta_R [rad])`.
    pub control_scales: [f64; M],
    /// Switch-time reference \[s\] (orbit target).
    pub switch_time_ref_s: f64,
    /// Reference cost \[lb\].
    pub cost_ref_lb: f64,
    /// Reference duration \[s\].
    pub time_ref_s: f64,
    /// Map of the rocket throttle control `c_R` to the model's `u_R`
    /// (leg 3's; default `Phi_R = sin^2 c_R`).
    pub rocket_map: RocketThrottleMap,
}

/// The dual part of `x` (`x - re(x)`).
fn dpart<D: Scalar>(x: D) -> D {
    x - D::from(x.re())
}

/// `(w, dw/dV)` of the cubic smoothstep from `a` to `b`.
fn blend(v: f64, [a, b]: [f64; 2]) -> (f64, f64) {
    if b <= a {
        return if v >= a { (1.0, 0.0) } else { (0.0, 0.0) };
    }
    let s = (v - a) / (b - a);
    if s <= 0.0 {
        (0.0, 0.0)
    } else if s >= 1.0 {
        (1.0, 0.0)
    } else {
        (s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s) / (b - a))
    }
}

impl FullProblem {
    /// The problem over a vehicle with the given model options (engines
    /// set per phase), initial state and settings.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        vehicle: Vehicle,
        options: ModelOptions,
        x0: [f64; N],
        target: Target,
        gains: Loop,
        q_d_psf: f64,
        k_s: f64,
        phi_max: f64,
        alpha_min_rad: f64,
        max_time_s: f64,
        tol: [f64; 2],
    ) -> Self {
        let model = |airbreathing, rocket| {
            Model9::new(
                vehicle.clone(),
                ModelOptions {
                    engines: Engines {
                        airbreathing,
                        rocket,
                    },
                    ..options
                },
            )
        };
        let l = vehicle.limits;
        Self {
            models: [model(true, false), model(true, true), model(false, true)],
            ctx: RefCell::new(EvalContext::new()),
            x0,
            target,
            gains,
            q_d_psf,
            k_s,
            phi_max,
            alpha_min_rad,
            delta_e_limits_rad: [l.delta_e_min_rad, l.delta_e_max_rad],
            gimbal_max_rad: vehicle.rocket.gimbal_max_rad,
            max_time_s,
            tol,
            control_scales: [0.05, 0.05, 0.01, 0.01],
            switch_time_ref_s: 10.0,
            cost_ref_lb: 1.0e5,
            time_ref_s: 500.0,
            rocket_map: RocketThrottleMap::default(),
        }
    }

    /// The model of a phase.
    pub fn model(&self, phase: usize) -> &Model9<Vehicle> {
        match self.target {
            Target::Leg2End { .. } => &self.models[0],
            Target::Orbit { .. } => &self.models[phase.min(2)],
        }
    }

    /// Whether the gimbal loop acts in `phase` (the rocket is on).
    pub fn gimbal_loop_on(&self, phase: usize) -> bool {
        self.model(phase).options.engines.rocket
    }

    /// Whether the dynamic-pressure hold acts in `phase` (air-breathing only).
    pub fn hold_on(&self, phase: usize) -> bool {
        !self.model(phase).options.engines.rocket
    }

    /// The flown gimbal `delta_R` \[rad\]: the gimbal control plus, in the
    /// rocket phases, the gimbal loop `k_Ra (alpha_c - alpha) - k_Rq q`,
    /// through the gimbal's limit `L` (the vehicle's `gimbal_max`) as
    /// `L tanh(command / L)`.
    pub fn gimbal<D: Scalar>(&self, x: &[D; N], u: &[D; M], phase: usize) -> D {
        if !self.gimbal_loop_on(phase) {
            return u[3];
        }
        let l = self.gimbal_max_rad;
        self.gimbal_command(x, u).div(l).tanh() * l
    }

    /// The gimbal loop's command before the limit (rocket phases) \[rad\].
    pub fn gimbal_command<D: Scalar>(&self, x: &[D; N], u: &[D; M]) -> D {
        let g = &self.gains;
        let vh = (x[3] * x[3] + x[4] * x[4]).sqrt();
        let alpha = x[6] - (-x[5] / vh).atan();
        u[3] + (u[2] + x[11] - alpha) * g.gimbal_k_alpha - x[7] * g.gimbal_k_q_s
    }

    /// The elevon loop's fade `w = Q/(Q + Q0)` and `dw/dQ` at `Q` \[psf\].
    pub fn elevon_fade(&self, q: f64) -> (f64, f64) {
        let q0 = self.gains.elevon_fade_q_psf;
        if q0 <= 0.0 {
            return (1.0, 0.0);
        }
        let d = q.max(0.0) + q0;
        (q.max(0.0) / d, q0 / (d * d))
    }

    /// Nine-state state and control of an augmented state and control in
    /// `phase` (the flown throttle and elevon, the gimbal with its loop).
    pub fn inputs(&self, x: &[f64], u: &[f64], phase: usize) -> (State9, Control9) {
        let xa: [f64; N] = std::array::from_fn(|i| x[i]);
        let ua: [f64; M] = std::array::from_fn(|i| u[i]);
        (
            State9::from_column_slice(&x[..9]),
            Control9::new(
                x[9],
                self.rocket_map.model_u_r(u[1]).0,
                x[10],
                self.gimbal(&xa, &ua, phase),
            ),
        )
    }

    /// Flight-path angle gamma \[rad\] (Eq V.25).
    pub fn gamma(x: &[f64]) -> f64 {
        (-x[5] / x[3].hypot(x[4])).atan()
    }

    /// Angle of attack `theta - gamma` \[rad\] (Eq V.24).
    pub fn alpha(x: &[f64]) -> f64 {
        x[6] - Self::gamma(x)
    }

    /// Q \[psf\] and dQ/dx (11).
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

    /// `f` generic over the scalar (dual numbers in the tests): the nine-state
    /// rates from [`Model9::f_generic`] and the two lag rows with the loops.
    pub fn f_generic<D: Scalar>(&self, x: &[D; N], u: &[D; M], phase: usize) -> [D; N] {
        let model = self.model(phase);
        let o = &model.options;
        let x9: [D; 9] = std::array::from_fn(|i| x[i]);
        let u9 = [
            x[9],
            self.rocket_map.model_u_r_generic(u[1]),
            x[10],
            self.gimbal(x, u, phase),
        ];
        let f9 = model.f_generic(&x9, &u9, &mut self.ctx.borrow_mut());
        let g = &self.gains;
        // alpha, Eq V.24-V.25
        let vh = (x[3] * x[3] + x[4] * x[4]).sqrt();
        let alpha = x[6] - (-x[5] / vh).atan();
        // Q and dQ/dt (Eq V.116) with rho lifted to first order
        let h = x[0] - D::from(o.planet.r_ref_ft);
        let at = o.atmosphere.eval(h.re());
        let rho = D::from(at.density_slug_ft3) + dpart(h) * at.drho_dh;
        let drho = D::from(at.drho_dh) + dpart(h) * at.d2rho_dh2;
        let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
        let q = rho * vv * 0.5;
        let qdot = drho * f9[0] * vv * 0.5 + rho * (x[3] * f9[3] + x[4] * f9[4] + x[5] * f9[5]);
        let vel = vv.sqrt();
        let [a, b] = g.q_hold_blend_ft_s;
        let w = if b <= a {
            D::from(if vel.re() >= a { 1.0 } else { 0.0 })
        } else {
            let s = (vel - a) / (b - a);
            if s.re() <= 0.0 {
                D::from(0.0)
            } else if s.re() >= 1.0 {
                D::from(1.0)
            } else {
                s * s * (s * (-2.0) + 3.0)
            }
        };
        let hold = if self.hold_on(phase) {
            w * ((q - self.q_d_psf) * g.q_hold_kp + qdot * g.q_hold_kd)
        } else {
            D::from(0.0)
        };
        let alpha_c = u[2] + x[11];
        let fade = if g.elevon_fade_q_psf > 0.0 {
            q / (q + g.elevon_fade_q_psf)
        } else {
            D::from(1.0)
        };
        let delta_c = ((alpha_c - alpha) * g.k_alpha - x[7] * g.k_q_s) * fade;
        let mut f = [D::from(0.0); N];
        f[..9].copy_from_slice(&f9);
        if self.gimbal_loop_on(phase) && g.rcs_pitch_accel_rad_s2 > 0.0 {
            // reaction control on the gimbal loop's (limited) command
            f[7] += u9[3] * (g.rcs_pitch_accel_rad_s2 / self.gimbal_max_rad);
        }
        f[9] = (u[0] - x[9]) / g.throttle_lag_s;
        f[10] = (delta_c - x[10]) / g.elevon_lag_s;
        f[11] = (hold - x[11]) / g.q_hold_lag_s;
        f
    }

    /// The Q-hold term `w(V) (k_p (Q - Q_D) + k_d dQ/dt)` \[rad\] and its
    /// gradients over `x` (11) and `u` (4), from the model evaluation `e` at
    /// `(x, u)` and the assembled rows 0..9 of `f_x` (`fx`, row-major 11
    /// columns) and `f_u` (`fu`, 4 columns).
    fn hold_and_grad(
        &self,
        x: &[f64],
        e: &Eval9,
        fx: &[f64],
        fu: &[f64],
    ) -> (f64, [f64; N], [f64; M]) {
        let g = &self.gains;
        let o = &self.models[0].options;
        let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
        let vel = vv.sqrt();
        let (w, dw) = blend(vel, g.q_hold_blend_ft_s);
        let mut gx = [0.0; N];
        let mut gu = [0.0; M];
        if w == 0.0 && dw == 0.0 {
            return (0.0, gx, gu);
        }
        let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
        let (rho, d1, d2) = (at.density_slug_ft3, at.drho_dh, at.d2rho_dh2);
        let (q, qx) = self.q_and_grad(x);
        let rdot = e.f[0];
        let vvd = x[3] * e.f[3] + x[4] * e.f[4] + x[5] * e.f[5];
        let qdot = 0.5 * d1 * rdot * vv + rho * vvd;
        // d(qdot)/dx_j
        let mut qdx = [0.0; N];
        for j in 0..N {
            let mut v = 0.5 * d1 * fx[j] * vv
                + rho * (x[3] * fx[3 * N + j] + x[4] * fx[4 * N + j] + x[5] * fx[5 * N + j]);
            if j == 0 {
                v += 0.5 * d2 * rdot * vv + d1 * vvd;
            }
            if (3..6).contains(&j) {
                v += d1 * rdot * x[j] + rho * e.f[j];
            }
            qdx[j] = v;
        }
        let mut qdu = [0.0; M];
        for k in 0..M {
            qdu[k] = 0.5 * d1 * fu[k] * vv
                + rho * (x[3] * fu[3 * M + k] + x[4] * fu[4 * M + k] + x[5] * fu[5 * M + k]);
        }
        let inner = g.q_hold_kp * (q - self.q_d_psf) + g.q_hold_kd * qdot;
        for j in 0..N {
            gx[j] = w * (g.q_hold_kp * qx[j] + g.q_hold_kd * qdx[j]);
        }
        if dw != 0.0 {
            for j in 3..6 {
                gx[j] += dw * x[j] / vel * inner;
            }
        }
        for k in 0..M {
            gu[k] = w * g.q_hold_kd * qdu[k];
        }
        (w * inner, gx, gu)
    }

    /// dQ/dt [psf/s] at `(x, u)` (Eq V.116).
    pub fn qdot(&self, x: &[f64], u: &[f64], phase: usize) -> f64 {
        let mut f = [0.0; N];
        self.dynamics(0.0, x, u, phase, &mut f);
        let o = &self.models[0].options;
        let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
        let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
        0.5 * at.drho_dh * f[0] * vv
            + at.density_slug_ft3 * (x[3] * f[3] + x[4] * f[4] + x[5] * f[5])
    }

    /// dQ/dt and its state gradient (11) at `(x, u)`: the rows 0..9 of the
    /// assembled Jacobian (no loop row needed).
    pub fn qdot_and_grad(&self, x: &[f64], u: &[f64], phase: usize) -> (f64, [f64; N]) {
        let mut fx = [0.0; N * N];
        let mut fu = [0.0; N * M];
        let (x9, u9) = self.inputs(x, u, phase);
        let e = self.model(phase).eval(&x9, &u9, &mut self.ctx.borrow_mut());
        Self::assemble(&e, &mut fx, &mut fu);
        self.chain_rocket_map(u, &mut fu);
        self.chain_gimbal(x, u, &e, phase, &mut fx, &mut fu);
        let o = &self.models[0].options;
        let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
        let (rho, d1, d2) = (at.density_slug_ft3, at.drho_dh, at.d2rho_dh2);
        let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
        let rdot = e.f[0];
        let vvd = x[3] * e.f[3] + x[4] * e.f[4] + x[5] * e.f[5];
        let mut g = [0.0; N];
        for j in 0..N {
            let mut v = 0.5 * d1 * fx[j] * vv
                + rho * (x[3] * fx[3 * N + j] + x[4] * fx[4 * N + j] + x[5] * fx[5 * N + j]);
            if j == 0 {
                v += 0.5 * d2 * rdot * vv + d1 * vvd;
            }
            if (3..6).contains(&j) {
                v += d1 * rdot * x[j] + rho * e.f[j];
            }
            g[j] = v;
        }
        (0.5 * d1 * rdot * vv + rho * vvd, g)
    }

    /// Rows 0..9 of f_x (11 columns) and f_u (4 columns) from a model evaluation.
    fn assemble(e: &Eval9, fx: &mut [f64], fu: &mut [f64]) {
        for r in 0..9 {
            for c in 0..9 {
                fx[r * N + c] = e.fx[(r, c)];
            }
            fx[r * N + 9] = e.fu[(r, 0)];
            fx[r * N + 10] = e.fu[(r, 2)];
            fu[r * M + 1] = e.fu[(r, 1)];
            fu[r * M + 3] = e.fu[(r, 3)];
        }
    }

    /// Scale column 1 of `fu` (rows 0..9, `df/du_R` from the model) by
    /// `du_R/dc_R` of the rocket throttle map.
    fn chain_rocket_map(&self, u: &[f64], fu: &mut [f64]) {
        let (_, d) = self.rocket_map.model_u_r(u[1]);
        for r in 0..9 {
            fu[r * M + 1] *= d;
        }
    }

    /// Add the gimbal loop's chain rule to rows 0..9 of `fx`/`fu` (after
    /// [`FullProblem::assemble`], which put `df/d delta_R` in `fu`'s column 3):
    /// `d delta_R/dx = -k_Ra d alpha/dx - k_Rq e_q + k_Ra e_{a_h}`,
    /// `d delta_R/du_alpha = k_Ra`.
    fn chain_gimbal(
        &self,
        x: &[f64],
        u: &[f64],
        e: &Eval9,
        phase: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        if !self.gimbal_loop_on(phase) {
            return;
        }
        let g = &self.gains;
        let ax = Self::alpha_grad(x);
        let xa: [f64; N] = std::array::from_fn(|i| x[i]);
        let ua: [f64; M] = std::array::from_fn(|i| u[i]);
        let th = (self.gimbal_command(&xa, &ua) / self.gimbal_max_rad).tanh();
        let sech2 = 1.0 - th * th;
        let mut dr = [0.0; N];
        for j in 0..N {
            dr[j] = -g.gimbal_k_alpha * ax[j] * sech2;
        }
        dr[7] -= g.gimbal_k_q_s * sech2;
        dr[11] += g.gimbal_k_alpha * sech2;
        // the reaction control adds a_RCS/L to d(q')/d delta_R
        let rcs = g.rcs_pitch_accel_rad_s2 / self.gimbal_max_rad;
        for r in 0..9 {
            let c = e.fu[(r, 3)] + if r == 7 { rcs } else { 0.0 };
            for j in 0..N {
                fx[r * N + j] += c * dr[j];
            }
            fu[r * M + 2] += c * g.gimbal_k_alpha * sech2;
            fu[r * M + 3] = c * sech2;
        }
    }

    /// Gradient of alpha = theta - gamma over the state (11).
    pub fn alpha_grad(x: &[f64]) -> [f64; N] {
        let (v1, v2, v3) = (x[3], x[4], x[5]);
        let vh = v1.hypot(v2);
        let v2s = v1 * v1 + v2 * v2 + v3 * v3;
        let mut ax = [0.0; N];
        ax[3] = -v1 * v3 / (v2s * vh);
        ax[4] = -v2 * v3 / (v2s * vh);
        ax[5] = vh / v2s;
        ax[6] = 1.0;
        ax
    }

    /// The alpha command `u_alpha + a_h` \[rad\] of the pitch loop.
    pub fn alpha_command(&self, x: &[f64], u: &[f64]) -> f64 {
        u[2] + x[11]
    }

    /// The Q-hold target `w(V) (k_p (Q - Q_D) + k_d dQ/dt)` at `(x, u)` \[rad\]
    /// (what the hold offset `a_h` follows).
    pub fn hold(&self, x: &[f64], u: &[f64], phase: usize) -> f64 {
        let mut f = [0.0; N];
        self.dynamics(0.0, x, u, phase, &mut f);
        self.gains.q_hold_lag_s * f[11] + x[11]
    }

    /// Propellant used since the start \[lb\].
    pub fn propellant_lb(&self, x: &[f64]) -> f64 {
        (self.x0[8] - x[8]) * G0_FT_S2
    }

    /// Mach number.
    pub fn mach(&self, x: &[f64]) -> f64 {
        let o = &self.models[0].options;
        let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
        (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt() / at.speed_of_sound_ft_s
    }

    /// Inertial horizontal velocity `(v1, v2 + omega r cos mu)` [ft/s].
    pub fn inertial_horizontal(&self, x: &[f64]) -> (f64, f64) {
        let w = self.models[0].options.planet.omega_rad_s;
        (x[3], x[4] + w * x[0] * x[2].cos())
    }

    /// Inertial speed [ft/s].
    pub fn inertial_speed_ft_s(&self, x: &[f64]) -> f64 {
        let (a, b) = self.inertial_horizontal(x);
        (a * a + b * b + x[5] * x[5]).sqrt()
    }

    /// Trim statistics and out-of-range log of the evaluation context (one line).
    pub fn out_of_range_summary(&self) -> String {
        self.ctx.borrow().log.to_string()
    }

    /// Run `f` with the problem's evaluation context.
    pub fn with_ctx<R>(&self, f: impl FnOnce(&mut EvalContext) -> R) -> R {
        f(&mut self.ctx.borrow_mut())
    }
}

impl Problem for FullProblem {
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
        match self.target {
            Target::Leg2End { .. } => 0,
            Target::Orbit { .. } => 2,
        }
    }
    fn n_inequalities(&self) -> usize {
        N_INEQ
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        x0.copy_from_slice(&self.x0);
    }
    fn dynamics(&self, _t: f64, x: &[f64], u: &[f64], phase: usize, f: &mut [f64]) {
        let xa: [f64; N] = std::array::from_fn(|i| x[i]);
        let ua: [f64; M] = std::array::from_fn(|i| u[i]);
        f.copy_from_slice(&self.f_generic(&xa, &ua, phase));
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
        let (x9, u9) = self.inputs(x, u, phase);
        let e = self.model(phase).eval(&x9, &u9, &mut self.ctx.borrow_mut());
        Self::assemble(&e, fx, fu);
        self.chain_rocket_map(u, fu);
        self.chain_gimbal(x, u, &e, phase, fx, fu);
        let g = self.gains;
        fx[9 * N + 9] = -1.0 / g.throttle_lag_s;
        fu[9 * M] = 1.0 / g.throttle_lag_s;
        // the loop rows: delta_c = k_alpha (u_alpha + a_h - alpha) - k_q q,
        // a_h' = (hold - a_h)/T_h
        let (hx, hu) = if self.hold_on(phase) {
            let (_, hx, hu) = self.hold_and_grad(x, &e, fx, fu);
            (hx, hu)
        } else {
            ([0.0; N], [0.0; M])
        };
        let th = g.q_hold_lag_s;
        for j in 0..N {
            fx[11 * N + j] = hx[j] / th;
        }
        fx[11 * N + 11] -= 1.0 / th;
        for k in 0..M {
            fu[11 * M + k] = hu[k] / th;
        }
        // delta_c = w(Q) c0, c0 = k_alpha (u_alpha + a_h - alpha) - k_q q
        let ax = Self::alpha_grad(x);
        let te = g.elevon_lag_s;
        let (q, qx) = self.q_and_grad(x);
        let (w, dw) = self.elevon_fade(q);
        let c0 = g.k_alpha * (u[2] + x[11] - Self::alpha(x)) - g.k_q_s * x[7];
        for j in 0..N {
            fx[10 * N + j] = (-g.k_alpha * ax[j] * w + c0 * dw * qx[j]) / te;
        }
        fx[10 * N + 7] -= g.k_q_s * w / te;
        fx[10 * N + 10] -= 1.0 / te;
        fx[10 * N + 11] += g.k_alpha * w / te;
        fu[10 * M + 2] = g.k_alpha * w / te;
    }
    fn running_cost(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize) -> f64 {
        let d = (u[0] - x[9]) / UA_REF;
        self.k_s * d * d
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
        let g = 2.0 * self.k_s * (u[0] - x[9]) / (UA_REF * UA_REF);
        lu[0] = g;
        lx[9] = -g;
    }
    fn inequalities(&self, _t: f64, x: &[f64], _u: &[f64], phase: usize, c: &mut [f64]) {
        let air = self.model(phase).options.engines.airbreathing;
        c[0] = if air {
            (x[9] * x[9] - self.phi_max) / PHI_PEN_SCALE
        } else {
            -1.0
        };
        c[1] = self.q_and_grad(x).0 - self.q_d_psf;
        // the alpha floor (the aero data's lower end) weighted by Q/Q_D: it
        // holds alpha inside the data in dense air and fades out in vacuum,
        // where alpha only points the rocket (as leg 3's ceiling)
        let q = self.q_and_grad(x).0;
        c[2] = (self.alpha_min_rad - Self::alpha(x)) / ANGLE_PEN_SCALE_RAD * (q / self.q_d_psf);
        c[3] = (x[10] - self.delta_e_limits_rad[1]) / ANGLE_PEN_SCALE_RAD;
        c[4] = (self.delta_e_limits_rad[0] - x[10]) / ANGLE_PEN_SCALE_RAD;
        c[5] = (self.models[0].options.planet.r_ref_ft - x[0]) / GROUND_PEN_SCALE_FT;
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
        if self.model(phase).options.engines.airbreathing {
            cx[9] = 2.0 * x[9] / PHI_PEN_SCALE;
        }
        let (q, qx) = self.q_and_grad(x);
        cx[N..2 * N].copy_from_slice(&qx);
        let ax = Self::alpha_grad(x);
        let w = q / self.q_d_psf;
        let floor = (self.alpha_min_rad - Self::alpha(x)) / ANGLE_PEN_SCALE_RAD;
        for j in 0..N {
            cx[2 * N + j] = -ax[j] / ANGLE_PEN_SCALE_RAD * w + floor * qx[j] / self.q_d_psf;
        }
        cx[3 * N + 10] = 1.0 / ANGLE_PEN_SCALE_RAD;
        cx[4 * N + 10] = -1.0 / ANGLE_PEN_SCALE_RAD;
        cx[5 * N] = -1.0 / GROUND_PEN_SCALE_FT;
    }
    fn terminal_cost(&self, _t: f64, x: &[f64]) -> f64 {
        self.propellant_lb(x)
    }
    fn terminal_cost_gradient(&self, _t: f64, _x: &[f64], phi_x: &mut [f64]) -> f64 {
        phi_x[8] = -G0_FT_S2;
        0.0
    }
    fn cutoff(&self, _t: f64, x: &[f64]) -> f64 {
        match self.target {
            Target::Leg2End { v_target_ft_s } => {
                let vt2 = v_target_ft_s * v_target_ft_s;
                (x[3] * x[3] + x[4] * x[4] + x[5] * x[5] - vt2) / vt2
            }
            Target::Orbit { v_circ_ft_s, .. } => {
                let (a, b) = self.inertial_horizontal(x);
                let vc2 = v_circ_ft_s * v_circ_ft_s;
                (a * a + b * b - vc2) / vc2
            }
        }
    }
    fn cutoff_gradient(&self, _t: f64, x: &[f64], omega_x: &mut [f64]) -> f64 {
        match self.target {
            Target::Leg2End { v_target_ft_s } => {
                let vt2 = v_target_ft_s * v_target_ft_s;
                omega_x[3] = 2.0 * x[3] / vt2;
                omega_x[4] = 2.0 * x[4] / vt2;
                omega_x[5] = 2.0 * x[5] / vt2;
            }
            Target::Orbit { v_circ_ft_s, .. } => {
                // Eq V.59 divided by V_c^2
                let w = self.models[0].options.planet.omega_rad_s;
                let (a, b) = self.inertial_horizontal(x);
                let vc2 = v_circ_ft_s * v_circ_ft_s;
                omega_x[0] = 2.0 * b * w * x[2].cos() / vc2;
                omega_x[2] = -2.0 * b * w * x[0] * x[2].sin() / vc2;
                omega_x[3] = 2.0 * a / vc2;
                omega_x[4] = 2.0 * b / vc2;
            }
        }
        0.0
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        match self.target {
            Target::Leg2End { .. } => {
                psi[0] = self.q_and_grad(x).0 - self.q_d_psf;
                // air-breathing phase: the rocket controls do not enter
                psi[1] = self.qdot(x, &[0.0; M], 0);
            }
            Target::Orbit { r_target_ft, .. } => {
                psi[0] = x[0] - r_target_ft;
                psi[1] = x[5];
            }
        }
    }
    fn constraints_jacobian(&self, _t: f64, x: &[f64], psi_x: &mut [f64], _psi_t: &mut [f64]) {
        match self.target {
            Target::Leg2End { .. } => {
                psi_x[..N].copy_from_slice(&self.q_and_grad(x).1);
                psi_x[N..2 * N].copy_from_slice(&self.qdot_and_grad(x, &[0.0; M], 0).1);
            }
            Target::Orbit { .. } => {
                // Eq V.60
                psi_x[0] = 1.0;
                psi_x[N + 5] = 1.0;
            }
        }
    }
    fn max_time(&self) -> f64 {
        self.max_time_s
    }
    fn scales(&self) -> Scales {
        Scales {
            states: vec![
                1.0e4, 1.0e-3, 1.0e-3, 1.0e3, 1.0e2, 1.0e2, 0.02, 0.02, 1.0e2, 0.1, 0.02, 0.02,
            ],
            controls: self.control_scales.to_vec(),
            constraints: self.tol.to_vec(),
            params: vec![self.switch_time_ref_s; self.n_switches()],
            cost: self.cost_ref_lb,
            time: self.time_ref_s,
        }
    }
    fn constraint_names(&self) -> Vec<String> {
        match self.target {
            Target::Leg2End { .. } => vec!["q_minus_q_target_psf".into(), "qdot_psf_s".into()],
            Target::Orbit { .. } => vec!["radius_minus_target_ft".into(), "v_down_ft_s".into()],
        }
    }
}
