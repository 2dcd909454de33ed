//! Forces, thrust and mass flow shared by the 7- and 9-state models (Eqs V.21-V.30 and
//! V.73-V.81), in two forms: generic over the scalar (for dual-number checks) and with analytic
//! partials (the appendices' chain rule, Eqs A.10-A.37 and B.8-B.30) over `N` model variables.

use crate::atmosphere::Atmosphere;
use crate::eom::{Scalar, dpart};
use crate::units::G0_FT_S2;
use crate::vehicle::{Aero, OutOfRangeLog};
use crate::vehicle_model::VehicleModel;

/// Which engines are on (the seed's propulsive phasing).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Engines {
    /// Air-breathing engine (legs 1-3 until its switch-off time).
    pub airbreathing: bool,
    /// Rocket (leg 3 from its switch-on time).
    pub rocket: bool,
}

impl Default for Engines {
    fn default() -> Self {
        Self {
            airbreathing: true,
            rocket: false,
        }
    }
}

/// Air-relative quantities at a state.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Air<D> {
    pub rho: D,
    pub drho: D,
    pub vel: D,
    pub q: D,
    pub mach: D,
}

/// Atmosphere lifted to the scalar `D` (first order in r), speed, Q and Mach.
#[inline]
pub(crate) fn air<D: Scalar>(atm: &Atmosphere, r_ref: f64, r: D, v1: D, v2: D, v3: D) -> Air<D> {
    let at = atm.eval(r.re() - r_ref);
    let dr = dpart(r);
    let rho = D::from(at.density_slug_ft3) + dr * at.drho_dh;
    let drho = D::from(at.drho_dh) + dr * at.d2rho_dh2;
    let a = D::from(at.speed_of_sound_ft_s) + dr * at.da_dh;
    let vv = v1 * v1 + v2 * v2 + v3 * v3;
    let vel = vv.sqrt();
    let q = rho * vv * 0.5;
    Air {
        rho,
        drho,
        vel,
        q,
        mach: vel / a,
    }
}

/// Lift a table value with partials with respect to (x0, x1, x2) to the scalar `D`.
#[inline]
pub(crate) fn lift3<D: Scalar>(v: f64, d: &[f64; 3], x: [D; 3]) -> D {
    D::from(v) + dpart(x[0]) * d[0] + dpart(x[1]) * d[1] + dpart(x[2]) * d[2]
}

/// Generic forces: returns `(F1, F2, F3 without gravity, mdot, L, D, T)`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn forces_generic<V: VehicleModel + ?Sized, D: Scalar>(
    veh: &V,
    engines: Engines,
    aero: Option<(&Aero, [D; 3])>,
    air: &Air<D>,
    v: [D; 3],
    alpha: D,
    ua: D,
    ur: D,
    log: &mut OutOfRangeLog,
) -> ([D; 3], D, D, D, D) {
    let re = veh.reference();
    let zero = D::from(0.0);
    let (lift, drag) = match aero {
        Some((a, args)) => (
            lift3(a.cl, &a.dcl, args) * air.q * re.s_ref_ft2,
            lift3(a.cd, &a.dcd, args) * air.q * re.s_ref_ft2,
        ),
        None => (zero, zero),
    };
    let mut thrust = zero;
    let mut mdot = zero;
    if engines.airbreathing {
        let phi = ua * ua;
        let p = veh.propulsion(phi.re(), air.mach.re(), air.q.re(), log);
        let args = [phi, air.mach, air.q];
        let ct = lift3(p.ct_ft2, &p.dct, args);
        let isp = lift3(p.isp_s, &p.disp, args);
        let ta = air.q * ct;
        thrust += ta;
        mdot -= ta / isp / G0_FT_S2;
    }
    if engines.rocket {
        let rk = veh.rocket();
        let phir = (ur * ur + 1.0).recip();
        let tr = phir * rk.thrust_max_lbf;
        thrust += tr;
        mdot -= tr / (rk.isp_s * G0_FT_S2);
    }
    let (sa, ca) = (alpha.sin(), alpha.cos());
    let ft = thrust * ca - drag;
    let fn_ = -(thrust * sa + lift);
    let [v1, v2, v3] = v;
    let vh = (v1 * v1 + v2 * v2).sqrt();
    let (cpsi, spsi) = (v1 / vh, v2 / vh);
    let (cg, sg) = (vh / air.vel, -v3 / air.vel);
    let hor = ft * cg + fn_ * sg;
    (
        [cpsi * hor, spsi * hor, -ft * sg + fn_ * cg],
        mdot,
        lift,
        drag,
        thrust,
    )
}

/// Gradient over the model's `N` variables.
pub(crate) type G<const N: usize> = [f64; N];

#[inline]
pub(crate) fn comb<const N: usize>(terms: &[(f64, &G<N>)]) -> G<N> {
    let mut out = [0.0; N];
    for (s, g) in terms {
        for i in 0..N {
            out[i] += s * g[i];
        }
    }
    out
}

/// Positions of the force variables in a model's variable vector.
#[derive(Clone, Copy)]
pub(crate) struct Idx {
    pub r: usize,
    pub v: [usize; 3],
    pub ua: usize,
    pub ur: usize,
}

/// Analytic air-relative quantities with gradients.
pub(crate) struct AirG<const N: usize> {
    pub v: Air<f64>,
    pub q_g: G<N>,
    pub mach_g: G<N>,
    pub vel_g: G<N>,
}

#[inline]
pub(crate) fn air_grad<const N: usize>(
    atm: &Atmosphere,
    r_ref: f64,
    idx: &Idx,
    r: f64,
    v: [f64; 3],
) -> AirG<N> {
    let at = atm.eval(r - r_ref);
    let vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let vel = vv.sqrt();
    let rho = at.density_slug_ft3;
    let a = at.speed_of_sound_ft_s;
    let q = 0.5 * rho * vv;
    let mach = vel / a;
    let mut q_g = [0.0; N];
    let mut mach_g = [0.0; N];
    let mut vel_g = [0.0; N];
    q_g[idx.r] = 0.5 * at.drho_dh * vv;
    mach_g[idx.r] = -vel * at.da_dh / (a * a);
    for i in 0..3 {
        q_g[idx.v[i]] = rho * v[i];
        mach_g[idx.v[i]] = v[i] / (a * vel);
        vel_g[idx.v[i]] = v[i] / vel;
    }
    AirG {
        v: Air {
            rho,
            drho: at.drho_dh,
            vel,
            q,
            mach,
        },
        q_g,
        mach_g,
        vel_g,
    }
}

/// Analytic forces with gradients.
pub(crate) struct ForcesG<const N: usize> {
    pub f: [f64; 3],
    pub f_g: [G<N>; 3],
    pub mdot: f64,
    pub mdot_g: G<N>,
    pub lift: f64,
    pub lift_g: G<N>,
    pub drag: f64,
    pub drag_g: G<N>,
}

/// Aerodynamic coefficient gradients: `cl_g, cd_g` given the gradients of Mach, alpha, delta_e.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn forces_grad<V: VehicleModel + ?Sized, const N: usize>(
    veh: &V,
    engines: Engines,
    aero: Option<(&Aero, &G<N>, &G<N>)>,
    air: &AirG<N>,
    idx: &Idx,
    v: [f64; 3],
    alpha: f64,
    alpha_g: &G<N>,
    ua: f64,
    ur: f64,
    log: &mut OutOfRangeLog,
) -> ForcesG<N> {
    let s_ref = veh.reference().s_ref_ft2;
    let q = air.v.q;
    let (mut lift, mut drag) = (0.0, 0.0);
    let (mut lift_g, mut drag_g) = ([0.0; N], [0.0; N]);
    if let Some((a, alpha_g_aero, delta_g)) = aero {
        let cl_g = comb(&[
            (a.dcl[0], &air.mach_g),
            (a.dcl[1], alpha_g_aero),
            (a.dcl[2], delta_g),
        ]);
        let cd_g = comb(&[
            (a.dcd[0], &air.mach_g),
            (a.dcd[1], alpha_g_aero),
            (a.dcd[2], delta_g),
        ]);
        lift = a.cl * q * s_ref;
        drag = a.cd * q * s_ref;
        lift_g = comb(&[(q * s_ref, &cl_g), (a.cl * s_ref, &air.q_g)]);
        drag_g = comb(&[(q * s_ref, &cd_g), (a.cd * s_ref, &air.q_g)]);
    }
    let mut thrust = 0.0;
    let mut thrust_g = [0.0; N];
    let mut mdot = 0.0;
    let mut mdot_g = [0.0; N];
    if engines.airbreathing {
        let phi = ua * ua;
        let p = veh.propulsion(phi, air.v.mach, q, log);
        let mut phi_g = [0.0; N];
        phi_g[idx.ua] = 2.0 * ua;
        let ct_g = comb(&[
            (p.dct[0], &phi_g),
            (p.dct[1], &air.mach_g),
            (p.dct[2], &air.q_g),
        ]);
        let isp_g = comb(&[
            (p.disp[0], &phi_g),
            (p.disp[1], &air.mach_g),
            (p.disp[2], &air.q_g),
        ]);
        let ta = q * p.ct_ft2;
        let ta_g = comb(&[(p.ct_ft2, &air.q_g), (q, &ct_g)]);
        thrust += ta;
        thrust_g = ta_g;
        let isp = p.isp_s;
        mdot -= ta / isp / G0_FT_S2;
        mdot_g = comb(&[
            (-1.0 / (isp * G0_FT_S2), &ta_g),
            (ta / (isp * isp * G0_FT_S2), &isp_g),
        ]);
    }
    if engines.rocket {
        let rk = veh.rocket();
        let den = 1.0 + ur * ur;
        let phir = 1.0 / den;
        let dphir = -2.0 * ur / (den * den);
        thrust += phir * rk.thrust_max_lbf;
        thrust_g[idx.ur] += dphir * rk.thrust_max_lbf;
        mdot -= phir * rk.thrust_max_lbf / (rk.isp_s * G0_FT_S2);
        mdot_g[idx.ur] -= dphir * rk.thrust_max_lbf / (rk.isp_s * G0_FT_S2);
    }
    let (sa, ca) = alpha.sin_cos();
    let ft = thrust * ca - drag;
    let ft_g = comb(&[(ca, &thrust_g), (-1.0, &drag_g), (-thrust * sa, alpha_g)]);
    let fn_ = -(thrust * sa + lift);
    let fn_g = comb(&[(-sa, &thrust_g), (-thrust * ca, alpha_g), (-1.0, &lift_g)]);
    let [v1, v2, v3] = v;
    let vel = air.v.vel;
    let vh2 = v1 * v1 + v2 * v2;
    let vh = vh2.sqrt();
    let vh3 = vh2 * vh;
    let vel3 = vel * vel * vel;
    let (cpsi, spsi) = (v1 / vh, v2 / vh);
    let (cg, sg) = (vh / vel, -v3 / vel);
    let mut cpsi_g = [0.0; N];
    let mut spsi_g = [0.0; N];
    let mut cg_g = [0.0; N];
    let mut sg_g = [0.0; N];
    cpsi_g[idx.v[0]] = v2 * v2 / vh3;
    cpsi_g[idx.v[1]] = -v1 * v2 / vh3;
    spsi_g[idx.v[0]] = -v1 * v2 / vh3;
    spsi_g[idx.v[1]] = v1 * v1 / vh3;
    cg_g[idx.v[0]] = v1 * v3 * v3 / (vh * vel3);
    cg_g[idx.v[1]] = v2 * v3 * v3 / (vh * vel3);
    cg_g[idx.v[2]] = -vh * v3 / vel3;
    sg_g[idx.v[0]] = v3 * v1 / vel3;
    sg_g[idx.v[1]] = v3 * v2 / vel3;
    sg_g[idx.v[2]] = -vh2 / vel3;
    let hor = ft * cg + fn_ * sg;
    let hor_g = comb(&[(cg, &ft_g), (ft, &cg_g), (sg, &fn_g), (fn_, &sg_g)]);
    let f = [cpsi * hor, spsi * hor, -ft * sg + fn_ * cg];
    let f_g = [
        comb(&[(hor, &cpsi_g), (cpsi, &hor_g)]),
        comb(&[(hor, &spsi_g), (spsi, &hor_g)]),
        comb(&[(-sg, &ft_g), (-ft, &sg_g), (cg, &fn_g), (fn_, &cg_g)]),
    ];
    ForcesG {
        f,
        f_g,
        mdot,
        mdot_g,
        lift,
        lift_g,
        drag,
        drag_g,
    }
}
