//! Control-dependent state constraints (seed Eqs 76-90): reradiative heating and normal
//! acceleration, `C(x, C_L) <= 0`. On a boundary arc the lift coefficient follows from
//! `C(x, C_L) = 0` ([`Constraint::boundary_cl`]) and the adjoints get the additive terms of
//! Eq 77: with `C_L = C_L(x)` substituted, `lambda_dot = -(H_x + H_CL dC_L/dx)` and
//! `dC_L/dx = -C_x / C_CL` (implicit function theorem), which is the seed's
//! `-H_x + (H_u / C_u) C_x` (Eqs 78-85 for heating, 87-89 for normal acceleration).
//!
//! The heating rate is written in the form used by Betts' shuttle problem,
//! `Qdot = K rho^n (V/V_ref)^m q_a(C_L)` with a cubic `q_a` in C_L (for a linear lift curve a
//! cubic in angle of attack is a cubic in C_L), instead of the seed's limit altitude
//! `h_L(V, C_L)` (the vehicle-supplied form of the same quasi-steady equilibrium): `C = Qdot -
//! Qdot_max`. Normal acceleration due to lift: `C = q S C_L / m - n_max g0` (Eq 86); on the
//! boundary `C_L = 2 m n_max g0 / (rho V^2 S)` (Eq 90).

use hsv_tables::Real;

use super::model::Dickmanns;
use super::{Control, NX, State, iu, ix};

/// Quasi-steady heating rate `K rho^n (V/V_ref)^m (q0 + q1 C_L + q2 C_L^2 + q3 C_L^3)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heating {
    /// K [BTU/ft^2/s per (slug/ft^3)^n].
    pub k: f64,
    /// Density exponent n.
    pub n_rho: f64,
    /// Velocity exponent m.
    pub m_vel: f64,
    /// Reference velocity [ft/s].
    pub v_ref_ft_s: f64,
    /// Cubic in C_L.
    pub q: [f64; 4],
    /// Limit [BTU/ft^2/s].
    pub limit: f64,
}

/// A control-dependent state constraint `C(x, C_L) <= 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Constraint {
    /// Reradiative heating (Eqs 76-85).
    Heating(Heating),
    /// Normal acceleration due to lift at most `n_max` g (Eqs 86-90).
    NormalAcceleration {
        /// Largest load factor \[g\].
        n_max: f64,
        /// g0 [ft/s^2].
        g0_ft_s2: f64,
    },
}

impl Constraint {
    /// `C` from density, air speed, mass, lift coefficient (any scalar).
    pub fn value_generic<T: Real>(&self, s_ref: f64, rho: T, vel: T, m: T, cl: T) -> T {
        match self {
            Self::Heating(h) => {
                let qa = ((cl * h.q[3] + h.q[2]) * cl + h.q[1]) * cl + h.q[0];
                rho.powf(h.n_rho) * (vel / h.v_ref_ft_s).powf(h.m_vel) * qa * h.k - h.limit
            }
            Self::NormalAcceleration { n_max, g0_ft_s2 } => {
                rho * vel * vel * cl * (0.5 * s_ref) / m - n_max * g0_ft_s2
            }
        }
    }

    /// `C` at a state and lift coefficient.
    pub fn value(&self, model: &Dickmanns, x: &State, cl: f64) -> f64 {
        let (rho, vel) = model.density_and_air_speed(x);
        self.value_generic(model.s_ref_ft2, rho, vel, x[ix::M], cl)
    }

    /// The lift coefficient on the boundary, `C(x, C_L) = 0` in `[0, C_L,max]`, and its
    /// gradient over the states (`None`: no root in the range, or C_CL = 0 there).
    pub fn boundary_cl(&self, model: &Dickmanns, x: &State) -> Option<(f64, State)> {
        let cl_max = model.kin(x).cl_max;
        let (cl, g) = match self {
            Self::NormalAcceleration { n_max, g0_ft_s2 } => {
                let (rho, vel) = model.density_and_air_speed(x);
                let cl = 2.0 * x[ix::M] * n_max * g0_ft_s2 / (rho * vel * vel * model.s_ref_ft2);
                (cl, self.boundary_gradient(model, x, cl)?)
            }
            Self::Heating(_) => self.boundary_cl_between(model, x, 0.0, cl_max)?,
        };
        if !(0.0..=cl_max).contains(&cl) {
            return None;
        }
        Some((cl, g))
    }

    /// The root of `C(x, C_L) = 0` in `[lo, hi]` (Newton safeguarded by bisection; C is
    /// monotone in C_L for both constraints over the ranges used) and its gradient
    /// `dC_L/dx = -C_x / C_CL` over the states. `None`: C has the same sign at both ends, or
    /// `C_CL = 0` at the root. Unlike [`Constraint::boundary_cl`] the range is the caller's,
    /// e.g. the whole angle-of-attack range of a problem, where the boundary C_L may be negative.
    pub fn boundary_cl_between(
        &self,
        model: &Dickmanns,
        x: &State,
        lo: f64,
        hi: f64,
    ) -> Option<(f64, State)> {
        let (rho, vel) = model.density_and_air_speed(x);
        let m = x[ix::M];
        let s = model.s_ref_ft2;
        // heating: the state factor K rho^n (V/V_ref)^m once, then a cubic in C_L per step
        let pre = match self {
            Self::Heating(h) => Some((
                h.k * rho.powf(h.n_rho) * (vel / h.v_ref_ft_s).powf(h.m_vel),
                h,
            )),
            Self::NormalAcceleration { .. } => None,
        };
        let f = |c: f64| match pre {
            Some((a, h)) => a * (((c * h.q[3] + h.q[2]) * c + h.q[1]) * c + h.q[0]) - h.limit,
            None => self.value_generic(s, rho, vel, m, c),
        };
        let d_dcl = |c: f64| match pre {
            Some((a, h)) => a * ((3.0 * h.q[3] * c + 2.0 * h.q[2]) * c + h.q[1]),
            None => self.d_dcl(s, rho, vel, m, c),
        };
        let (mut lo, mut hi) = (lo, hi);
        let (flo, fhi) = (f(lo), f(hi));
        if flo * fhi > 0.0 || !(flo.is_finite() && fhi.is_finite()) {
            return None;
        }
        let mut c = 0.5 * (lo + hi);
        for _ in 0..200 {
            let fc = f(c);
            if fc == 0.0 {
                break;
            }
            if (fc < 0.0) == (flo < 0.0) {
                lo = c;
            } else {
                hi = c;
            }
            let d = d_dcl(c);
            let cn = c - fc / d;
            let next = if d != 0.0 && cn >= lo && cn <= hi {
                cn
            } else {
                0.5 * (lo + hi)
            };
            let done = (next - c).abs() <= 4.0 * f64::EPSILON * c.abs().max(1e-3);
            c = next;
            if done {
                break;
            }
        }
        Some((c, self.boundary_gradient(model, x, c)?))
    }

    /// `dC_L/dx = -C_x / C_CL` at `(x, C_L)` (`None` if `C_CL = 0`).
    fn boundary_gradient(&self, model: &Dickmanns, x: &State, cl: f64) -> Option<State> {
        let (_, cx, c_cl) = self.gradient(model, x, cl);
        if c_cl == 0.0 {
            return None;
        }
        Some(-cx / c_cl)
    }

    /// `C` and its gradients `(C_x, C_CL)` at a state and lift coefficient (analytic).
    pub fn gradient(&self, model: &Dickmanns, x: &State, cl: f64) -> (f64, State, f64) {
        let (rho, vel) = model.density_and_air_speed(x);
        let (grho, gvel) = model.density_and_air_speed_gradient(x);
        let (s, m) = (model.s_ref_ft2, x[ix::M]);
        let (c_rho, c_vel, c_m) = self.partials(s, rho, vel, m, cl);
        let mut g = State::zeros();
        for j in 0..5 {
            g[j] = c_rho * grho[j] + c_vel * gvel[j];
        }
        g[ix::M] = c_m;
        (
            self.value_generic(s, rho, vel, m, cl),
            g,
            self.d_dcl(s, rho, vel, m, cl),
        )
    }

    fn d_dcl(&self, s: f64, rho: f64, vel: f64, m: f64, cl: f64) -> f64 {
        match self {
            Self::Heating(h) => {
                let dq = (3.0 * h.q[3] * cl + 2.0 * h.q[2]) * cl + h.q[1];
                h.k * rho.powf(h.n_rho) * (vel / h.v_ref_ft_s).powf(h.m_vel) * dq
            }
            Self::NormalAcceleration { .. } => 0.5 * s * rho * vel * vel / m,
        }
    }

    fn partials(&self, s: f64, rho: f64, vel: f64, m: f64, cl: f64) -> (f64, f64, f64) {
        match self {
            Self::Heating(h) => {
                let c = self.value_generic(s, rho, vel, m, cl) + h.limit;
                (h.n_rho * c / rho, h.m_vel * c / vel, 0.0)
            }
            Self::NormalAcceleration { .. } => {
                let a = 0.5 * s * rho * vel * vel * cl / m;
                (a / rho, 2.0 * a / vel, -a / m)
            }
        }
    }
}

impl Dickmanns {
    /// The adjoint right-hand side on a boundary arc of `c` (Eq 77): the control with C_L
    /// from `C = 0` and `lambda_dot = -(H_x + H_CL dC_L/dx)`. `None` when the boundary has no
    /// lift coefficient in `[0, C_L,max]` at this state.
    pub fn boundary_adjoint_rhs(
        &self,
        x: &State,
        u: &Control,
        lambda: &State,
        c: &Constraint,
    ) -> Option<(Control, State, State)> {
        let (cl, dcl) = c.boundary_cl(self, x)?;
        let mut ub = *u;
        ub[iu::CL] = cl;
        let e = self.eval(x, &ub);
        let h_cl: f64 = (0..NX).map(|i| lambda[i] * e.fu[(i, iu::CL)]).sum();
        let ld = -(e.fx.tr_mul(lambda) + dcl * h_cl);
        Some((ub, e.f, ld))
    }
}
