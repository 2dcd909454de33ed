//! Forces, thrust and mass flow shared by the 7- and 9-state models (Eqs V.21-V.30 and
//! V.73-V.81), in two forms: generic over the scalar (for dual-number checks) and with analytic
//! partials (the appendices' chain rule, Eqs A.10-A.37 and B.8-B.30) over `N` model variables.
//!
//! # Angle-of-attack effects on the engine (seed IV.B.1)
//! When the vehicle gives them ([`VehicleModel::propulsion_alpha`], [`PropulsionAlpha`]), the
//! air-breathing thrust is `T_a = eta(M, alpha) Q C_T(phi, M, Q)` (fuel flow `T_a/(g0 Isp)`),
//! at `epsilon(M, alpha)` above the body x-axis, so in body axes (x forward, "up" = -z)
//! `T_x = T_a cos(epsilon) + T_R`, `T_up = T_a sin(epsilon)` and, with the wind-axis rotation by
//! alpha, the force along the air-relative velocity is `T_x cos(alpha) - T_up sin(alpha) - D`
//! and normal to it (up) `T_x sin(alpha) + T_up cos(alpha) + L` (Eqs V.73-V.75 / V.21-V.22 with
//! `alpha + epsilon` for the air-breathing part). The pitching moment about the c.g. of a thrust
//! line passing `z_T` below the moment reference centre, the c.g. `x_cg` aft of it on the body
//! axis, is `M_T = T_a (z_T cos(epsilon) + x_cg sin(epsilon))` (`r x F` with
//! `r = (x_cg, z_T)` from the c.g. to the thrust line's point below the MRC, `F = T_a (cos
//! epsilon, -sin epsilon)` in body x/z): the engine moment term that Eq V.29 gains, and that
//! the 7-state trim must balance (`crate::trim`). Without the effects the old code path runs
//! unchanged (bit for bit); with neutral tables (`eta = 1`, `epsilon = 0`, `z_T = 0`) the new path
//! gives the same bits (the rocket adds to `T_x` as before, `T_up = 0`, and `M_T = 0`; proof in
//! `tests/propulsion_alpha.rs`).

use crate::atmosphere::{Atmosphere, AtmosphereState};
use crate::eom::{Scalar, dpart};
use crate::model7::ModelOptions;
use crate::units::G0_FT_S2;
use crate::vehicle::{Aero, OutOfRangeLog, Propulsion, PropulsionAlpha};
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
    air_of(&atm.eval(r.re() - r_ref), r, v1, v2, v3)
}

/// [`air`] from the atmosphere's state `at` at the altitude of `r`.
#[inline]
pub(crate) fn air_of<D: Scalar>(at: &AtmosphereState, r: D, v1: D, v2: D, v3: D) -> Air<D> {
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

/// The air-breathing engine with its angle-of-attack effects, lifted to the scalar `D`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EngineD<D> {
    /// Thrust `T_a = eta Q C_T` \[lbf\].
    pub ta: D,
    /// Specific impulse \[s\].
    pub isp: D,
    /// Thrust factor eta times C_T \[ft^2\] (`T_a / Q`).
    pub eta_ct: D,
    /// Thrust direction above the body axis \[rad\].
    pub eps: D,
    /// Thrust-line offset below the MRC \[ft\].
    pub zt: D,
}

impl<D: Scalar> EngineD<D> {
    /// Moment arm `z_T cos(epsilon) + x_cg sin(epsilon)` \[ft\] of `T_a` about a c.g. `x_cg` aft
    /// of the MRC: `M_T = T_a arm`.
    #[inline]
    pub fn arm(&self, xcg: D) -> D {
        self.zt * self.eps.cos() + xcg * self.eps.sin()
    }
}

/// Lift a table value with partials with respect to (x0, x1) to the scalar `D`.
#[inline]
pub(crate) fn lift2<D: Scalar>(v: f64, d: &[f64; 2], x: [D; 2]) -> D {
    D::from(v) + dpart(x[0]) * d[0] + dpart(x[1]) * d[1]
}

/// The engine with the vehicle's angle-of-attack effects at `(air, u_a, alpha)`, or `None` when
/// the air-breathing engine is off or the vehicle has no such effects (then the models run
/// their original code path).
#[inline]
pub(crate) fn engine_generic<V: VehicleModel + ?Sized, D: Scalar>(
    veh: &V,
    engines: Engines,
    air: &Air<D>,
    ua: D,
    alpha: D,
    log: &mut OutOfRangeLog,
) -> Option<EngineD<D>> {
    if !engines.airbreathing {
        return None;
    }
    let pa = veh.propulsion_alpha(air.mach.re(), alpha.re(), log)?;
    let phi = ua * ua;
    let p = veh.propulsion(phi.re(), air.mach.re(), air.q.re(), log);
    let args = [phi, air.mach, air.q];
    let ct = lift3(p.ct_ft2, &p.dct, args);
    let isp = lift3(p.isp_s, &p.disp, args);
    let ma = [air.mach, alpha];
    let eta = lift2(pa.thrust_factor, &pa.dfactor, ma);
    Some(EngineD {
        ta: air.q * ct * eta,
        isp,
        eta_ct: ct * eta,
        eps: lift2(pa.thrust_angle_rad, &pa.dangle, ma),
        zt: lift2(pa.thrust_offset_ft, &pa.doffset, ma),
    })
}

/// Generic forces: returns `(F1, F2, F3 without gravity, mdot, L, D, T)`; `engine` is
/// [`engine_generic`] at the same point (`None`: the model without angle-of-attack effects).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn forces_generic<V: VehicleModel + ?Sized, D: Scalar>(
    veh: &V,
    engines: Engines,
    aero: Option<(&Aero, [D; 3])>,
    air: &Air<D>,
    v: [D; 3],
    alpha: D,
    ua: D,
    ur: D,
    engine: Option<&EngineD<D>>,
    log: &mut OutOfRangeLog,
) -> ([D; 3], D, D, D, D) {
    forces_generic_with(veh, engines, aero, air, v, alpha, ua, ur, engine, None, log)
}

/// [`forces_generic`]; `values_only = Some((sin(alpha), cos(alpha)))` (`D = f64` callers,
/// whose partials are multiplied by zero dual parts) evaluates the air-breathing tables
/// without their partials ([`VehicleModel::propulsion_values`]) and uses the given sine and
/// cosine: the same results, bit for bit.
#[allow(clippy::too_many_arguments)]
pub(crate) fn forces_generic_with<V: VehicleModel + ?Sized, D: Scalar>(
    veh: &V,
    engines: Engines,
    aero: Option<(&Aero, [D; 3])>,
    air: &Air<D>,
    v: [D; 3],
    alpha: D,
    ua: D,
    ur: D,
    engine: Option<&EngineD<D>>,
    values_only: Option<(f64, f64)>,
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
    let mut thrust_up = zero;
    let mut mdot = zero;
    // magnitude T_a + T_R (reported); `thrust` is the body-axis component
    let mut thrust_mag = zero;
    if let Some(e) = engine {
        thrust_mag += e.ta;
        thrust += e.ta * e.eps.cos();
        thrust_up += e.ta * e.eps.sin();
        mdot -= e.ta / e.isp / G0_FT_S2;
    } else if engines.airbreathing {
        let phi = ua * ua;
        let p = if values_only.is_some() {
            veh.propulsion_values(phi.re(), air.mach.re(), air.q.re(), log)
        } else {
            veh.propulsion(phi.re(), air.mach.re(), air.q.re(), log)
        };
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
        thrust_mag += tr;
        mdot -= tr / (rk.isp_s * G0_FT_S2);
    }
    if engine.is_none() {
        thrust_mag = thrust;
    }
    let (sa, ca) = match values_only {
        Some((s, c)) => (D::from(s), D::from(c)),
        None => (alpha.sin(), alpha.cos()),
    };
    let (ft, fn_) = if engine.is_some() {
        (
            thrust * ca - thrust_up * sa - drag,
            -(thrust * sa + thrust_up * ca + lift),
        )
    } else {
        (thrust * ca - drag, -(thrust * sa + lift))
    };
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
        thrust_mag,
    )
}

/// The external forces at one point of the 7- or 9-state model, split into
/// their parts (the quantities of the seed's figures V-6..V-21): aerodynamic
/// lift and drag (Eqs V.21-V.22 with V.26-V.28 for the 9-state model, V.73-V.75
/// for the 7-state one), air-breathing thrust `T_a = Q C_T(Phi_a, M, Q)` with its
/// specific impulse (Eq V.23, V.30), rocket thrust `T_R = Phi_R T_R,max`
/// (Eqs V.31-V.32, V.92), the propellant mass flow (Eq V.35, V.81) and the
/// resultant in the north-east-down frame (Eqs V.36-V.37, V.78-V.80: without
/// gravity). One implementation, shared by [`crate::derived::derived7`] and
/// [`crate::model9::Model9::forces`]; the models' translational rates are
/// [`crate::eom::translational`] of `force_ned_lbf / m + g`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ForceBreakdown {
    /// Mach number of the evaluation.
    pub mach: f64,
    /// Dynamic pressure Q \[psf\].
    pub q_psf: f64,
    /// Angle of attack \[rad\].
    pub alpha_rad: f64,
    /// Elevon deflection of the aerodynamic lookup \[rad\].
    pub delta_e_rad: f64,
    /// Lift L = C_L Q S \[lbf\] (0 with aerodynamics off).
    pub lift_lbf: f64,
    /// Drag D = C_D Q S \[lbf\] (0 with aerodynamics off).
    pub drag_lbf: f64,
    /// Air-breathing thrust T_a = eta Q C_T \[lbf\] (0 when the engine is off).
    pub thrust_airbreathing_lbf: f64,
    /// Rocket thrust Phi_R T_R,max \[lbf\] (0 when the rocket is off).
    pub thrust_rocket_lbf: f64,
    /// Total thrust magnitude T_a + T_R \[lbf\] (rocket along the body axis, ungimballed:
    /// the gimbal only enters the pitching moment, Eq V.29; the air-breathing part at
    /// `thrust_angle_rad` above it).
    pub thrust_lbf: f64,
    /// Air-breathing thrust factor eta(M, alpha) (1 without angle-of-attack effects; already
    /// in `thrust_airbreathing_lbf`).
    pub thrust_factor: f64,
    /// Air-breathing thrust direction above the body x-axis \[rad\] (0 without effects).
    pub thrust_angle_rad: f64,
    /// Air-breathing thrust-line offset below the moment reference centre \[ft\] (0 without).
    pub thrust_offset_ft: f64,
    /// Air-breathing specific impulse Isp(Phi_a, M, Q) \[s\] (0 when the engine is off).
    pub isp_airbreathing_s: f64,
    /// Rocket specific impulse \[s\] (0 when the rocket is off).
    pub isp_rocket_s: f64,
    /// Propellant mass flow `T_a/(g0 Isp_a) + T_R/(g0 Isp_R)`, positive \[slug/s\].
    pub mass_flow_slug_s: f64,
    /// Aerodynamic plus thrust force in the NED frame, without gravity \[lbf\]:
    /// `(T cos(alpha) - D)` along the air-relative velocity and `(T sin(alpha) + L)`
    /// normal to it, upwards in the vertical plane holding it.
    pub force_ned_lbf: [f64; 3],
}

/// The force breakdown at radius `r` \[ft\], Earth-relative NED velocity `v`
/// \[ft/s\], angle of attack `alpha`, elevon `delta_e` \[rad\] and the throttle
/// controls `u_a` (Phi_a = u_a^2) and `u_R` (Phi_R = 1/(1 + u_R^2)).
/// No allocation.
#[allow(clippy::too_many_arguments)]
pub(crate) fn breakdown<V: VehicleModel + ?Sized>(
    veh: &V,
    o: &ModelOptions,
    r: f64,
    v: [f64; 3],
    alpha: f64,
    delta_e: f64,
    ua: f64,
    ur: f64,
    log: &mut OutOfRangeLog,
) -> ForceBreakdown {
    let a = air(&o.atmosphere, o.planet.r_ref_ft, r, v[0], v[1], v[2]);
    let aero = o
        .aerodynamics
        .then(|| veh.aero(a.mach, alpha, delta_e, log));
    let engine = engine_generic(veh, o.engines, &a, ua, alpha, log);
    let (fv, mdot, lift, drag, thrust) = forces_generic(
        veh,
        o.engines,
        aero.as_ref().map(|ae| (ae, [a.mach, alpha, delta_e])),
        &a,
        v,
        alpha,
        ua,
        ur,
        engine.as_ref(),
        log,
    );
    let (mut ta, mut isp_a) = (0.0, 0.0);
    let (mut eta, mut eps, mut zt) = (1.0, 0.0, 0.0);
    if let Some(e) = &engine {
        ta = e.ta;
        isp_a = e.isp;
        if let Some(pa) = veh.propulsion_alpha(a.mach, alpha, log) {
            (eta, eps, zt) = (pa.thrust_factor, pa.thrust_angle_rad, pa.thrust_offset_ft);
        }
    } else if o.engines.airbreathing {
        let p = veh.propulsion(ua * ua, a.mach, a.q, log);
        ta = a.q * p.ct_ft2;
        isp_a = p.isp_s;
    }
    let (mut tr, mut isp_r) = (0.0, 0.0);
    if o.engines.rocket {
        let rk = veh.rocket();
        tr = rk.thrust_max_lbf / (1.0 + ur * ur);
        isp_r = rk.isp_s;
    }
    ForceBreakdown {
        mach: a.mach,
        q_psf: a.q,
        alpha_rad: alpha,
        delta_e_rad: delta_e,
        lift_lbf: lift,
        drag_lbf: drag,
        thrust_airbreathing_lbf: ta,
        thrust_rocket_lbf: tr,
        thrust_lbf: thrust,
        thrust_factor: eta,
        thrust_angle_rad: eps,
        thrust_offset_ft: zt,
        isp_airbreathing_s: isp_a,
        isp_rocket_s: isp_r,
        mass_flow_slug_s: -mdot,
        force_ned_lbf: fv,
    }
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

/// The air-breathing engine with its angle-of-attack effects and their gradients.
pub(crate) struct EngineG<const N: usize> {
    pub ta: f64,
    pub ta_g: G<N>,
    pub isp: f64,
    pub isp_g: G<N>,
    pub eta_ct: f64,
    pub eta_ct_g: G<N>,
    pub eps: f64,
    pub eps_g: G<N>,
    pub zt: f64,
    pub zt_g: G<N>,
}

impl<const N: usize> EngineG<N> {
    /// Moment arm `z_T cos(epsilon) + x_cg sin(epsilon)` \[ft\] and its gradient.
    #[inline]
    pub fn arm(&self, xcg: f64, xcg_g: &G<N>) -> (f64, G<N>) {
        let (se, ce) = self.eps.sin_cos();
        (
            self.zt * ce + xcg * se,
            comb(&[
                (ce, &self.zt_g),
                (xcg * ce - self.zt * se, &self.eps_g),
                (se, xcg_g),
            ]),
        )
    }
}

/// [`engine_generic`] with analytic gradients over the model's `N` variables.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn engine_grad<V: VehicleModel + ?Sized, const N: usize>(
    veh: &V,
    engines: Engines,
    air: &AirG<N>,
    idx: &Idx,
    ua: f64,
    alpha: f64,
    alpha_g: &G<N>,
    log: &mut OutOfRangeLog,
) -> Option<EngineG<N>> {
    if !engines.airbreathing {
        return None;
    }
    let pa = veh.propulsion_alpha(air.v.mach, alpha, log)?;
    let q = air.v.q;
    let phi = ua * ua;
    let p = veh.propulsion(phi, air.v.mach, q, log);
    Some(engine_grad_of(&p, &pa, air, idx, ua, alpha_g))
}

#[inline]
fn engine_grad_of<const N: usize>(
    p: &Propulsion,
    pa: &PropulsionAlpha,
    air: &AirG<N>,
    idx: &Idx,
    ua: f64,
    alpha_g: &G<N>,
) -> EngineG<N> {
    let q = air.v.q;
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
    let ma = |d: &[f64; 2]| comb(&[(d[0], &air.mach_g), (d[1], alpha_g)]);
    let eta = pa.thrust_factor;
    let eta_g = ma(&pa.dfactor);
    let eta_ct = p.ct_ft2 * eta;
    let eta_ct_g = comb(&[(eta, &ct_g), (p.ct_ft2, &eta_g)]);
    EngineG {
        ta: q * p.ct_ft2 * eta,
        ta_g: comb(&[(eta_ct, &air.q_g), (q, &eta_ct_g)]),
        isp: p.isp_s,
        isp_g,
        eta_ct,
        eta_ct_g,
        eps: pa.thrust_angle_rad,
        eps_g: ma(&pa.dangle),
        zt: pa.thrust_offset_ft,
        zt_g: ma(&pa.doffset),
    }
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
    engine: Option<&EngineG<N>>,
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
    let (mut thrust_up, mut thrust_up_g) = (0.0, [0.0; N]);
    let mut mdot = 0.0;
    let mut mdot_g = [0.0; N];
    if let Some(e) = engine {
        let (se, ce) = e.eps.sin_cos();
        thrust = e.ta * ce;
        thrust_g = comb(&[(ce, &e.ta_g), (-e.ta * se, &e.eps_g)]);
        thrust_up = e.ta * se;
        thrust_up_g = comb(&[(se, &e.ta_g), (e.ta * ce, &e.eps_g)]);
        mdot -= e.ta / e.isp / G0_FT_S2;
        mdot_g = comb(&[
            (-1.0 / (e.isp * G0_FT_S2), &e.ta_g),
            (e.ta / (e.isp * e.isp * G0_FT_S2), &e.isp_g),
        ]);
    } else if engines.airbreathing {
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
    let (ft, ft_g, fn_, fn_g) = if engine.is_some() {
        (
            thrust * ca - thrust_up * sa - drag,
            comb(&[
                (ca, &thrust_g),
                (-sa, &thrust_up_g),
                (-1.0, &drag_g),
                (-thrust * sa - thrust_up * ca, alpha_g),
            ]),
            -(thrust * sa + thrust_up * ca + lift),
            comb(&[
                (-sa, &thrust_g),
                (-ca, &thrust_up_g),
                (-thrust * ca + thrust_up * sa, alpha_g),
                (-1.0, &lift_g),
            ]),
        )
    } else {
        (
            thrust * ca - drag,
            comb(&[(ca, &thrust_g), (-1.0, &drag_g), (-thrust * sa, alpha_g)]),
            -(thrust * sa + lift),
            comb(&[(-sa, &thrust_g), (-thrust * ca, alpha_g), (-1.0, &lift_g)]),
        )
    };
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
