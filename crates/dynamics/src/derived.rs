//! Derived quantities for histories of the 7-state model, and dQ/dt with its gradient
//! (the leg-1/2 terminal constraint, Eqs V.96-V.97, V.116-V.117).
//!
//! `dQ/dt = (1/2) (d rho/dr) r' V^2 + rho (v . v')` with `r' = f_1`, `v' = (f_4, f_5, f_6)`;
//! its gradient (Eq V.117 written out) needs `d2 rho/dr2` and the model's f_x, f_u:
//! `d(dQ/dt)/dz = (1/2)(rho'' r_z r' V^2 + rho' (r'_z V^2 + 2 r' v . v_z)) + rho' r_z (v . v')
//!  + rho (v_z . v' + v . v'_z)`.

use crate::EvalContext;
use crate::eom::{Scalar, dpart};
use crate::forces::air;
use crate::model7::{Control7, ElevonMode, Eval7, Model7, State7};
use crate::planet::Planet;
use crate::units::G0_FT_S2;
use crate::vehicle_model::VehicleModel;

/// Quantities along a 7-state history (units in the names).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Derived7 {
    /// Geometric altitude above the reference sphere \[ft\].
    pub altitude_ft: f64,
    /// Mach number.
    pub mach: f64,
    /// Dynamic pressure \[psf\].
    pub q_psf: f64,
    /// dQ/dt [psf/s].
    pub qdot_psf_s: f64,
    /// Angle of attack \[rad\].
    pub alpha_rad: f64,
    /// Flight-path angle (Earth-relative) \[rad\], Eq V.76.
    pub gamma_rad: f64,
    /// Heading from north (Earth-relative) \[rad\], Eq V.77 (atan2 form).
    pub psi_rad: f64,
    /// d gamma / dt [rad/s].
    pub gamma_dot_rad_s: f64,
    /// Rate of change of Earth-relative speed dV/dt [ft/s^2].
    pub accel_relative_ft_s2: f64,
    /// Rate of change of inertial speed [ft/s^2].
    pub accel_inertial_ft_s2: f64,
    /// Lift \[lbf\].
    pub lift_lbf: f64,
    /// Drag \[lbf\].
    pub drag_lbf: f64,
    /// Total thrust \[lbf\].
    pub thrust_lbf: f64,
    /// Air-breathing specific impulse \[s\] (0 when off).
    pub isp_s: f64,
    /// Propellant mass flow, positive [slug/s].
    pub mass_flow_slug_s: f64,
    /// Air-breathing equivalence ratio Phi_a = u_a^2.
    pub phi_a: f64,
    /// Rocket throttle Phi_R = 1/(1+u_R^2) (reported even when the rocket is off).
    pub phi_r: f64,
    /// Elevon deflection \[rad\].
    pub delta_e_rad: f64,
    /// Inertial speed |v + w x R| [ft/s].
    pub inertial_speed_ft_s: f64,
    /// Specific orbital energy V_I^2/2 + U [ft^2/s^2].
    pub orbital_energy_ft2_s2: f64,
}

/// dQ/dt for any scalar (for the dual-number check of [`qdot7`]).
pub fn qdot7_generic<V: VehicleModel, D: Scalar>(
    model: &Model7<V>,
    x: &[D; 7],
    u: &[D; 3],
    ctx: &mut EvalContext,
) -> D {
    let o = &model.options;
    let f = model.f_generic(x, u, ctx);
    let a = air(&o.atmosphere, o.planet.r_ref_ft, x[0], x[3], x[4], x[5]);
    let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
    let _ = dpart(x[0]);
    a.drho * f[0] * vv * 0.5 + a.rho * (x[3] * f[3] + x[4] * f[4] + x[5] * f[5])
}

/// dQ/dt [psf/s] and its gradient with respect to `(x, u)` (10 entries), analytic.
pub fn qdot7<V: VehicleModel>(
    model: &Model7<V>,
    x: &State7,
    u: &Control7,
    ctx: &mut EvalContext,
) -> (f64, [f64; 10]) {
    let e = model.eval(x, u, ctx);
    qdot7_of_eval(model, x, &e)
}

/// dQ/dt [psf/s] and its gradient with respect to `(x, u)` from an existing
/// evaluation `e = model.eval(x, u)` (no further model evaluation):
/// `dQ/dt = (1/2) rho'(h) r' V^2 + rho v . v'` (Eq V.116), differentiated
/// through `f_x`, `f_u` of `e`.
pub fn qdot7_of_eval<V: VehicleModel>(
    model: &Model7<V>,
    x: &State7,
    e: &Eval7,
) -> (f64, [f64; 10]) {
    let o = &model.options;
    let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
    let (rho, d1, d2) = (at.density_slug_ft3, at.drho_dh, at.d2rho_dh2);
    let v = [x[3], x[4], x[5]];
    let vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let vdot = [e.f[3], e.f[4], e.f[5]];
    let vvd = v[0] * vdot[0] + v[1] * vdot[1] + v[2] * vdot[2];
    let rdot = e.f[0];
    let qd = qdot7_of_rates(model, x, &e.f);
    let mut g = [0.0; 10];
    for (j, gj) in g.iter_mut().enumerate() {
        let col = |row: usize| {
            if j < 7 {
                e.fx[(row, j)]
            } else {
                e.fu[(row, j - 7)]
            }
        };
        let r_z = if j == 0 { 1.0 } else { 0.0 };
        let vz = [
            (j == 3) as u8 as f64,
            (j == 4) as u8 as f64,
            (j == 5) as u8 as f64,
        ];
        let v_vz = v[0] * vz[0] + v[1] * vz[1] + v[2] * vz[2];
        let vz_vd = vz[0] * vdot[0] + vz[1] * vdot[1] + vz[2] * vdot[2];
        let v_vdz = v[0] * col(3) + v[1] * col(4) + v[2] * col(5);
        *gj = 0.5 * (d2 * r_z * rdot * vv + d1 * (col(0) * vv + 2.0 * rdot * v_vz))
            + d1 * r_z * vvd
            + rho * (vz_vd + v_vdz);
    }
    (qd, g)
}

/// dQ/dt [psf/s] from the state and its rates `f = dx/dt` (Eq V.116):
/// `(1/2) rho'(h) r' V^2 + rho v . v'` (no gradient, no model evaluation).
pub fn qdot7_of_rates<V: VehicleModel>(model: &Model7<V>, x: &State7, f: &State7) -> f64 {
    let o = &model.options;
    let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
    qdot7_of_air(x, f, at.density_slug_ft3, at.drho_dh)
}

/// [`qdot7_of_rates`] with the density `rho` \[slug/ft^3\] and its altitude slope `drho_dh`
/// \[slug/ft^4\] at `x` given (from [`crate::model7::Model7::f_and_air`]): the same bits.
#[inline]
pub fn qdot7_of_air(x: &State7, f: &State7, rho: f64, drho_dh: f64) -> f64 {
    let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
    let vvd = x[3] * f[3] + x[4] * f[4] + x[5] * f[5];
    0.5 * drho_dh * f[0] * vv + rho * vvd
}

/// Derived quantities at one point of a 7-state history.
pub fn derived7<V: VehicleModel>(
    model: &Model7<V>,
    x: &State7,
    u: &Control7,
    ctx: &mut EvalContext,
) -> Derived7 {
    let o = &model.options;
    let (qd, _) = qdot7(model, x, u, ctx);
    let e = model.eval(x, u, ctx);
    let (r, lat, v1, v2, v3) = (x[0], x[2], x[3], x[4], x[5]);
    let alpha = u[2];
    let b = crate::forces::breakdown(
        &model.vehicle,
        o,
        r,
        [v1, v2, v3],
        alpha,
        e.delta_e_rad,
        u[0],
        u[1],
        &mut ctx.log,
    );
    let vh = (v1 * v1 + v2 * v2).sqrt();
    let vel = (v1 * v1 + v2 * v2 + v3 * v3).sqrt();
    let vhd = (v1 * e.f[3] + v2 * e.f[4]) / vh;
    let gamma_dot = (-e.f[5] * vh + v3 * vhd) / (vel * vel);
    let vin = inertial_speed_ft_s(&o.planet, r, lat, [v1, v2, v3]);
    let _ = ElevonMode::Trim;
    Derived7 {
        altitude_ft: r - o.planet.r_ref_ft,
        mach: b.mach,
        q_psf: b.q_psf,
        qdot_psf_s: qd,
        alpha_rad: alpha,
        gamma_rad: flight_path_angle_and_grad([v1, v2, v3]).0,
        psi_rad: v2.atan2(v1),
        gamma_dot_rad_s: gamma_dot,
        accel_relative_ft_s2: (v1 * e.f[3] + v2 * e.f[4] + v3 * e.f[5]) / vel,
        accel_inertial_ft_s2: accel_inertial_ft_s2(
            &o.planet,
            r,
            lat,
            [v1, v2, v3],
            &b.force_ned_lbf,
            x[6],
        ),
        lift_lbf: b.lift_lbf,
        drag_lbf: b.drag_lbf,
        thrust_lbf: b.thrust_lbf,
        isp_s: b.isp_airbreathing_s,
        mass_flow_slug_s: b.mass_flow_slug_s,
        phi_a: u[0] * u[0],
        phi_r: 1.0 / (1.0 + u[1] * u[1]),
        delta_e_rad: e.delta_e_rad,
        inertial_speed_ft_s: vin,
        orbital_energy_ft2_s2: 0.5 * vin * vin + o.planet.gravity.potential(r, lat),
    }
}

/// Earth-relative flight-path angle `gamma = atan(-v_D / sqrt(v_N^2 + v_E^2))` \[rad\]
/// (Eq V.76) of the NED velocity `v` [ft/s], and its gradient `d gamma / dv` [rad s/ft]:
/// with `v_h = sqrt(v_N^2 + v_E^2)` and `V^2 = v_h^2 + v_D^2`,
/// `d gamma/d v_N = v_D v_N / (v_h V^2)`, `d gamma/d v_E = v_D v_E / (v_h V^2)`,
/// `d gamma/d v_D = -v_h / V^2` (from `d atan(y/x) = (x dy - y dx)/(x^2 + y^2)` with
/// `y = -v_D`, `x = v_h`). Undefined for vertical flight (`v_h = 0`).
///
/// ```
/// let (g, dg) = hsv_dynamics::derived::flight_path_angle_and_grad([3.0, 0.0, -4.0]);
/// assert!((g - (4.0f64 / 3.0).atan()).abs() < 1e-15);
/// assert!((dg[2] + 3.0 / 25.0).abs() < 1e-15);
/// ```
pub fn flight_path_angle_and_grad(v: [f64; 3]) -> (f64, [f64; 3]) {
    let [v1, v2, v3] = v;
    let vh = (v1 * v1 + v2 * v2).sqrt();
    let vv = vh * vh + v3 * v3;
    (
        (-v3 / vh).atan(),
        [v3 * v1 / (vh * vv), v3 * v2 / (vh * vv), -vh / vv],
    )
}

/// Inertial speed `|v + omega x R|` [ft/s] at radius `r` \[ft\], latitude `lat`
/// \[rad\] and Earth-relative NED velocity `v` [ft/s].
pub fn inertial_speed_ft_s(planet: &Planet, r: f64, lat: f64, v: [f64; 3]) -> f64 {
    let vi = [v[0], v[1] + planet.omega_rad_s * r * lat.cos(), v[2]];
    (vi[0] * vi[0] + vi[1] * vi[1] + vi[2] * vi[2]).sqrt()
}

/// Rate of change of the inertial speed [ft/s^2] (the seed's figure V-17):
/// the projection on the inertial velocity `v + omega x R` of the specific
/// force plus gravity, `force_ned_lbf / m + g` (NED; `force_ned_lbf` from a
/// [`crate::ForceBreakdown`], mass `m` \[slug\]). Shared by the 7- and
/// 9-state histories.
pub fn accel_inertial_ft_s2(
    planet: &Planet,
    r: f64,
    lat: f64,
    v: [f64; 3],
    force_ned_lbf: &[f64; 3],
    mass_slug: f64,
) -> f64 {
    let vi = [v[0], v[1] + planet.omega_rad_s * r * lat.cos(), v[2]];
    let vin = (vi[0] * vi[0] + vi[1] * vi[1] + vi[2] * vi[2]).sqrt();
    let g = planet.gravity.accel(r, lat);
    let f = force_ned_lbf;
    let ai = [
        f[0] / mass_slug + g.g_n,
        f[1] / mass_slug,
        f[2] / mass_slug + g.g_d,
    ];
    (vi[0] * ai[0] + vi[1] * ai[1] + vi[2] * ai[2]) / vin
}

/// Mass flow in lbm/s from slug/s.
pub fn mass_flow_lbm_s(slug_s: f64) -> f64 {
    slug_s * G0_FT_S2
}

#[cfg(test)]
mod tests {
    use super::flight_path_angle_and_grad;
    use nalgebra::{ComplexField, U1, U3};
    use num_dual::{Derivative, DualVec64};

    /// The flight-path angle's gradient against central differences and forward-mode dual
    /// numbers of the same formula, climbing, descending and level, in every quadrant of the
    /// heading.
    #[test]
    fn flight_path_angle_gradient_matches_differences_and_duals() {
        let cases = [
            [1500.0, 300.0, -900.0],
            [-800.0, 1900.0, 250.0],
            [-20_000.0, -3000.0, 0.0],
            [5.0, -7.0, -12.0],
        ];
        for v in cases {
            let (g, dg) = flight_path_angle_and_grad(v);
            let fd = hsv_fdcheck::central_jacobian(
                |x, y| y[0] = flight_path_angle_and_grad([x[0], x[1], x[2]]).0,
                &v,
                1,
                1e-6,
            );
            assert!(
                hsv_fdcheck::max_rel_error(&dg, &fd, 1e-12) < 1e-7,
                "{v:?}: {dg:?} vs {fd:?}"
            );
            let d =
                |i: usize| DualVec64::<U3>::new(v[i], Derivative::derivative_generic(U3, U1, i));
            let (n, e, dn) = (d(0), d(1), d(2));
            let gd = (-dn / (n * n + e * e).sqrt()).atan();
            let eps = gd.eps.unwrap_generic(U3, U1);
            assert!((gd.re - g).abs() <= 1e-15 * g.abs().max(1.0));
            for i in 0..3 {
                assert!(
                    (eps[i] - dg[i]).abs() <= 1e-15 * dg[i].abs().max(1e-6),
                    "{v:?} {i}"
                );
            }
        }
    }
}
