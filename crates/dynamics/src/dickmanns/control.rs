//! Extremal controls (seed Tables 1-3): the controls that maximize or minimize H at a state
//! and adjoint.
//!
//! H is separable: `H = H_0(x, lambda) + H_T(sigma, eps, b) + H_A(C_L, mu)`. With the primer
//! `p = (lambda_U/m, lambda_chi/(m U), lambda_rdot/m)` (the seed's `w'`, `w_i`, Eqs 30-34):
//!
//! * thrust direction (Table 2): `p . t_hat` is largest for `t_hat = p/|p|` (smallest for
//!   `-p/|p|`): `sigma = atan2(p_z, p_x)`, `eps = asin(p_y/|p|)`;
//! * mass flow (Table 1): H is linear in b with slope `SWT = U_e |p| - lambda_m` (maximization;
//!   `-U_e |p| - lambda_m` for minimization) as long as `T > 0`: `b = b_max` for SWT > 0,
//!   `b_min` for SWT < 0, singular for SWT = 0. With the back-pressure term `T` is negative
//!   for `b < p_a A_e / U_e`, where the best direction flips to `-p`; the H-value `|T| |p| -
//!   lambda_m b` is convex in b, so the two ends of `[b_min, b_max]` are compared;
//! * bank angle (Eqs 35-37): `p . l_hat(mu) = cos mu (p.e_1) + sin mu (p.e_2)` is largest at
//!   `mu = atan2(p.e_2, p.e_1)`, value `w_2 = |(p.e_1, p.e_2)|` (for C_L > 0);
//! * lift coefficient (Eqs 38-41, Table 3): `H_A = k V^2 [-C_D(C_L) P_D + C_L w_2]` with
//!   `P_D = p . v_a / V` is a cubic in C_L; its maximum over `[0, C_L,max]` is at a bound or at
//!   a root of `dH_A/dC_L = 0` (Eq 39, the seed's Eqs 40-41 for the quadratic polar); all
//!   candidates are compared.
//!
//! Minimization is maximization of `-H`, i.e. with `-lambda`.

use super::model::Dickmanns;
use super::{Control, State, iu, ix};

/// Maximize or minimize H.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extremize {
    /// Maximize H (minimize the pay-off).
    Maximize,
    /// Minimize H (maximize the pay-off).
    Minimize,
}

/// Where the mass flow lies (Table 5's thrust switch).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlowBound {
    /// b = b_max.
    Max,
    /// b = b_min.
    Min,
    /// SWT = 0 (singular arc): b_min returned.
    Singular,
    /// Thrust terms switched off.
    Off,
}

/// Where the lift coefficient lies (Table 3 cases).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AeroBound {
    /// Off the bounds (Eqs 40-41).
    Interior,
    /// C_L = 0.
    Zero,
    /// C_L = C_L,max (Table 5's "at C_L,max" switch).
    ClMax,
    /// w_2 = 0 and the drag term flat: any C_L, mu (0 returned).
    Singular,
    /// Atmospheric terms switched off.
    Off,
}

/// The extremal control and its classification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremal {
    /// The control `(C_L, mu, sigma, eps, b)`.
    pub u: Control,
    /// Switching function (coefficient of b in H for the requested extremum, sign-adjusted so
    /// that SWT > 0 means b_max).
    pub swt: f64,
    /// Primer magnitude |p|.
    pub primer: f64,
    /// Mass-flow case.
    pub flow: FlowBound,
    /// Lift case.
    pub aero: AeroBound,
}

/// The control extremizing H at `(x, lambda)`.
pub fn extremal(model: &Dickmanns, x: &State, lambda: &State, mode: Extremize) -> Extremal {
    let s = match mode {
        Extremize::Maximize => 1.0,
        Extremize::Minimize => -1.0,
    };
    let m = x[ix::M];
    let p = [
        s * lambda[ix::U] / m,
        s * lambda[ix::CHI] / (m * x[ix::U]),
        s * lambda[ix::RDOT] / m,
    ];
    let wp = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    let mut u = Control::zeros();
    let (mut swt, mut flow) = (0.0, FlowBound::Off);
    if model.switches.thrust {
        // H_T = T(b) p.t_hat - lambda_m b with T = b U_e - p_a A_e: for a given b the best
        // direction is sign(T) p/|p|, value |T| |p| - lambda_m b, convex in b: an end of
        // [b_min, b_max] wins (the seed's Table 1 with the back-pressure sign kept).
        let r = &model.rocket;
        let pa = model.ambient_pressure(x);
        let thrust = |b: f64| b * r.exit_velocity_ft_s - pa * r.exit_area_ft2;
        let value = |b: f64| thrust(b).abs() * wp - s * lambda[ix::M] * b;
        let (vmin, vmax) = (value(r.b_min_slug_s), value(r.b_max_slug_s));
        swt = r.exit_velocity_ft_s * wp - s * lambda[ix::M];
        let (b, fl) = if vmax > vmin {
            (r.b_max_slug_s, FlowBound::Max)
        } else if vmax < vmin {
            (r.b_min_slug_s, FlowBound::Min)
        } else {
            (r.b_min_slug_s, FlowBound::Singular)
        };
        u[iu::B] = b;
        flow = fl;
        if wp > 0.0 {
            let d = if thrust(b) < 0.0 { -1.0 } else { 1.0 };
            u[iu::SIGMA] = (d * p[2]).atan2(d * p[0]);
            u[iu::EPS] = (d * p[1]).atan2(p[0].hypot(p[2]));
        }
    }
    let mut aero = AeroBound::Off;
    if model.switches.atmosphere {
        let kn = model.kin(x);
        let dot = |v: [f64; 3]| p[0] * v[0] + p[1] * v[1] + p[2] * v[2];
        let v2 = kn.vel * kn.vel;
        let p1 = dot(kn.a) / v2;
        let p2 = dot(kn.b) / v2;
        let pd = dot(kn.v) / kn.vel;
        let w2 = p1.hypot(p2);
        u[iu::MU] = if w2 > 0.0 { p2.atan2(p1) } else { 0.0 };
        let [c0, c1, c2, c3] = kn.c;
        let g = |cl: f64| -(c0 + cl * (c1 + cl * (c2 + cl * c3))) * pd + cl * w2;
        let clm = kn.cl_max.max(0.0);
        let mut best = (0.0, g(0.0), AeroBound::Zero);
        let gm = g(clm);
        if gm > best.1 {
            best = (clm, gm, AeroBound::ClMax);
        }
        // dH/dC_L = 0: 3 c3 pd C^2 + 2 c2 pd C + (c1 pd - w2) = 0.
        let (qa, qb, qc) = (3.0 * c3 * pd, 2.0 * c2 * pd, c1 * pd - w2);
        let mut roots = [f64::NAN; 2];
        if qa.abs() > 1e-14 * (qb.abs() + qc.abs()) {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc >= 0.0 {
                let sq = disc.sqrt();
                let q = -0.5 * (qb + qb.signum() * sq);
                roots = [q / qa, if q != 0.0 { qc / q } else { f64::NAN }];
            }
        } else if qb != 0.0 {
            roots[0] = -qc / qb;
        }
        for c in roots {
            if c > 0.0 && c < clm {
                let gc = g(c);
                if gc > best.1 {
                    best = (c, gc, AeroBound::Interior);
                }
            }
        }
        if w2 == 0.0 && pd == 0.0 {
            best.2 = AeroBound::Singular;
        }
        u[iu::CL] = best.0;
        aero = best.2;
    }
    Extremal {
        u,
        swt,
        primer: wp,
        flow,
        aero,
    }
}
