//! The seven-state trimmed model (seed Section V.B.3.b, Eqs V.70-V.92): states
//! `x = (r, nu, mu, v1, v2, v3, m)` [ft, rad, rad, ft/s x3, slug], controls
//! `u = (u_a, u_R, alpha)` with `Phi_a = u_a^2` (Eq V.91), `Phi_R = 1/(1 + u_R^2)` (Eq V.92) and
//! alpha \[rad\]; the elevon is trimmed at every evaluation (Section V.B.3.f, [`crate::trim`]).
//! f is Eq V.70 as derived in [`crate::eom`], f_x appendix B.1, f_u appendix B.2.
//! With the vehicle's angle-of-attack effects on the engine ([`crate::vehicle::PropulsionAlpha`],
//! seed IV.B.1) the forces carry the thrust factor and direction (module `forces`) and the trim
//! balances the engine's moment too (`Cm_T`, [`crate::trim`]), so the trim derivative gains
//! `-(dCm_T/dz) / (dg/d delta_e)` for z in (r, v, m, u_a, alpha).
//!
//! ```
//! use hsv_dynamics::model7::{Model7, ModelOptions};
//! use hsv_dynamics::{EvalContext, vehicle_model::TestVehicle};
//! let model = Model7::new(TestVehicle::new(), ModelOptions::default());
//! let x = nalgebra::SVector::<f64, 7>::from([20_909_723.0 + 40_000.0, 4.9, 0.5, 2000.0, 300.0, -50.0, 9000.0]);
//! let u = nalgebra::SVector::<f64, 3>::from([1.0, 0.0, 0.05]);
//! let mut ctx = EvalContext::default();
//! let e = model.eval(&x, &u, &mut ctx);
//! assert!((e.f - model.f(&x, &u, &mut ctx)).norm() < 1e-9 * e.f.norm());
//! ```

use nalgebra::{SMatrix, SVector};

use crate::EvalContext;
use crate::atmosphere::Atmosphere;
use crate::eom::{Scalar, dpart, translational, translational_partials};
use crate::forces::{
    Air, EngineD, Engines, G, Idx, air, air_grad, air_of, comb, engine_generic, engine_grad,
    forces_generic_with, forces_grad,
};
use crate::planet::Planet;
use crate::trim::{TrimOutput, TrimResult, TrimStatus, trim_elevon_sc};
use crate::units::G0_FT_S2;
use crate::vehicle::Aero;
use crate::vehicle_model::VehicleModel;

/// 7-state vector.
pub type State7 = SVector<f64, 7>;
/// 7-state control vector `(u_a, u_R, alpha)`.
pub type Control7 = SVector<f64, 3>;

/// How the elevon deflection is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ElevonMode {
    /// Trimmed at every evaluation (the seed's 7-state model, legs 1-2 and leg 3 until rocket on).
    Trim,
    /// Held at a fixed deflection \[rad\] (e.g. 0 after rocket ignition, when the seed zeroes the
    /// elevon increments and the gimbal trims).
    Fixed(f64),
}

/// Options shared by the 7- and 9-state models.
#[derive(Debug, Clone, Copy)]
pub struct ModelOptions {
    /// Planet (gravity, rotation, altitude reference).
    pub planet: Planet,
    /// Atmosphere (default: the C2 smooth model).
    pub atmosphere: Atmosphere,
    /// Engines on.
    pub engines: Engines,
    /// Elevon (7-state model only).
    pub elevon: ElevonMode,
    /// Aerodynamic forces on (off for the vacuum physics checks).
    pub aerodynamics: bool,
}

impl Default for ModelOptions {
    fn default() -> Self {
        Self {
            planet: Planet::default(),
            atmosphere: Atmosphere::default(),
            engines: Engines::default(),
            elevon: ElevonMode::Trim,
            aerodynamics: true,
        }
    }
}

impl ModelOptions {
    /// No aerodynamics, no thrust: a point mass in the planet's field (physics checks).
    pub fn vacuum() -> Self {
        Self {
            engines: Engines {
                airbreathing: false,
                rocket: false,
            },
            aerodynamics: false,
            ..Self::default()
        }
    }
}

/// f, f_x, f_u and the trim at one point.
#[derive(Debug, Clone, Copy)]
pub struct Eval7 {
    /// dx/dt.
    pub f: State7,
    /// df/dx (appendix B.1).
    pub fx: SMatrix<f64, 7, 7>,
    /// df/du (appendix B.2).
    pub fu: SMatrix<f64, 7, 3>,
    /// Elevon deflection used \[rad\].
    pub delta_e_rad: f64,
    /// d delta_e / d(x, u) (Eq V.141), zero unless trimmed and converged.
    pub ddelta_e: [f64; 10],
    /// Trim outcome (None when the elevon is fixed or aerodynamics are off).
    pub trim: Option<TrimResult>,
}

/// The air data of one evaluation of [`Model7::f`] ([`Model7::f_and_air`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirData {
    /// Model-atmosphere density at the state's altitude \[slug/ft^3\].
    pub density_slug_ft3: f64,
    /// Its altitude slope d rho / dh \[slug/ft^4\].
    pub drho_dh: f64,
    /// Dynamic pressure `rho V^2 / 2` \[psf\].
    pub q_psf: f64,
    /// Mach number \[-\].
    pub mach: f64,
}

/// The seven-state trimmed model over a vehicle `V`.
#[derive(Debug, Clone)]
pub struct Model7<V> {
    /// Vehicle data source.
    pub vehicle: V,
    /// Options.
    pub options: ModelOptions,
}

const IDX: Idx = Idx {
    r: 0,
    v: [3, 4, 5],
    ua: 7,
    ur: 8,
};
const N: usize = 10;

impl<V: VehicleModel> Model7<V> {
    /// A model.
    pub fn new(vehicle: V, options: ModelOptions) -> Self {
        Self { vehicle, options }
    }

    #[allow(clippy::too_many_arguments)]
    fn trim(
        &self,
        mach: f64,
        alpha: f64,
        sc: (f64, f64),
        k: f64,
        cm_e: f64,
        output: TrimOutput,
        ctx: &mut EvalContext,
    ) -> TrimResult {
        let t = trim_elevon_sc(
            &self.vehicle,
            mach,
            alpha,
            sc,
            k,
            cm_e,
            ctx.delta_e_prev_rad,
            output,
            &mut ctx.log,
        );
        ctx.record_trim(&t, mach, alpha);
        t
    }

    /// f(x, u) generic over the scalar: `f64` in production, num-dual numbers in the checks
    /// (the same code path as [`Model7::f`]). Tables are evaluated at the real parts and
    /// lifted with their partials; the trim is solved at the real parts and its derivative
    /// enters through one implicit-function (Newton) correction, Eq V.141.
    pub fn f_generic<D: Scalar>(&self, x: &[D; 7], u: &[D; 3], ctx: &mut EvalContext) -> [D; 7] {
        self.f_with(x, u, TrimOutput::Full, ctx).0
    }

    /// [`Model7::f_generic`]; `TrimOutput::Values` (for `D = f64` only, whose dual parts are
    /// zero) skips the partials that only the dual parts would carry (trim derivative, the
    /// aerodynamic and propulsion partials): the same f, bit for bit.
    #[inline]
    fn f_with<D: Scalar>(
        &self,
        x: &[D; 7],
        u: &[D; 3],
        output: TrimOutput,
        ctx: &mut EvalContext,
    ) -> ([D; 7], Air<D>) {
        let o = &self.options;
        let [r, _lon, lat, v1, v2, v3, m] = *x;
        let [ua, ur, alpha] = *u;
        // the values path (f alone) evaluates the atmosphere without its per-thread memory:
        // its next question is at another altitude (the memory serves the several lookups of
        // one Jacobian evaluation); the same values either way
        let h = r.re() - o.planet.r_ref_ft;
        let at = if output == TrimOutput::Values {
            o.atmosphere.eval_uncached(h)
        } else {
            o.atmosphere.eval(h)
        };
        let air = air_of(&at, r, v1, v2, v3);
        let sc = alpha.re().sin_cos();
        let (aero, delta, engine) = self.aero_trim_generic(&air, alpha, sc, m, ua, output, ctx);
        // with zero dual parts (Values) the forces reuse the trim's sin and cos of alpha
        let values = output == TrimOutput::Values;
        let (fv, mdot, _, _, _) = forces_generic_with(
            &self.vehicle,
            o.engines,
            aero.as_ref().map(|a| (a, [air.mach, alpha, delta])),
            &air,
            [v1, v2, v3],
            alpha,
            ua,
            ur,
            engine.as_ref(),
            values.then_some(sc),
            &mut ctx.log,
        );
        let (gn, gd) = o.planet.gravity.accel_generic(r, lat);
        let t = translational(
            r,
            lat,
            v1,
            v2,
            v3,
            fv[0] / m + gn,
            fv[1] / m,
            fv[2] / m + gd,
            o.planet.omega_rad_s,
        );
        ([t[0], t[1], t[2], t[3], t[4], t[5], mdot], air)
    }

    /// The elevon deflection of [`Model7::f_generic`] \[rad\] as a scalar `D`: solved at the real
    /// parts, its derivative by the implicit-function (Newton) correction of Eq V.141 (used by
    /// the trim-derivative check against num-dual, [`crate::check`]).
    pub fn delta_e_generic<D: Scalar>(&self, x: &[D; 7], u: &[D; 3], ctx: &mut EvalContext) -> D {
        let o = &self.options;
        let air = air(&o.atmosphere, o.planet.r_ref_ft, x[0], x[3], x[4], x[5]);
        let sc = u[2].re().sin_cos();
        self.aero_trim_generic(&air, u[2], sc, x[6], u[0], TrimOutput::Full, ctx)
            .1
    }

    /// Aerodynamics, elevon and engine (with its angle-of-attack effects) at one point, generic.
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    fn aero_trim_generic<D: Scalar>(
        &self,
        air: &Air<D>,
        alpha: D,
        sc: (f64, f64),
        m: D,
        ua: D,
        output: TrimOutput,
        ctx: &mut EvalContext,
    ) -> (Option<Aero>, D, Option<EngineD<D>>) {
        let o = &self.options;
        let engine = engine_generic(&self.vehicle, o.engines, air, ua, alpha, &mut ctx.log);
        let (x_cg_ft, dx_cg_dm) = self.vehicle.x_cg(m.re() * G0_FT_S2);
        let re = self.vehicle.reference();
        let c_ref = re.c_ref_ft;
        let xcg = D::from(x_cg_ft) + dpart(m) * (dx_cg_dm * G0_FT_S2);
        let k = xcg / c_ref;
        let aero;
        let delta: D;
        if o.aerodynamics {
            match o.elevon {
                ElevonMode::Trim => {
                    // engine moment coefficient Cm_T = eta C_T arm / (S c) (crate::trim)
                    let cm_e = engine
                        .as_ref()
                        .map(|e| e.eta_ct * e.arm(xcg) / (re.s_ref_ft2 * c_ref));
                    let t = self.trim(
                        air.mach.re(),
                        alpha.re(),
                        sc,
                        k.re(),
                        cm_e.map_or(0.0, |c| c.re()),
                        output,
                        ctx,
                    );
                    let a = t.aero;
                    let args0 = [air.mach, alpha, D::from(t.delta_e_rad)];
                    delta = if t.status == TrimStatus::Converged && output == TrimOutput::Values {
                        // the Newton correction below with a zero dual part: the
                        // moment residual g is finite (|g| <= TRIM_TOL), so
                        // dpart(g) = g - g = +0 exactly
                        D::from(t.delta_e_rad - 0.0 / t.g_delta)
                    } else if t.status == TrimStatus::Converged {
                        let cl = crate::forces::lift3(a.cl, &a.dcl, args0);
                        let cd = crate::forces::lift3(a.cd, &a.dcd, args0);
                        let cm = crate::forces::lift3(a.cm, &a.dcm, args0);
                        let mut g = cm + k * (cd * alpha.sin() + cl * alpha.cos());
                        if let Some(c) = cm_e {
                            g += c;
                        }
                        D::from(t.delta_e_rad) - dpart(g) / t.g_delta
                    } else {
                        D::from(t.delta_e_rad)
                    };
                    aero = Some(a);
                }
                ElevonMode::Fixed(d) => {
                    delta = D::from(d);
                    aero = Some(
                        self.vehicle
                            .aero(air.mach.re(), alpha.re(), d, &mut ctx.log),
                    );
                }
            }
        } else {
            delta = D::from(0.0);
            aero = None;
        }
        (aero, delta, engine)
    }

    /// f(x, u) [Eq V.70].
    pub fn f(&self, x: &State7, u: &Control7, ctx: &mut EvalContext) -> State7 {
        self.f_and_air(x, u, ctx).0
    }

    /// [`Model7::f`] and the air data it was computed with (density, its altitude slope,
    /// dynamic pressure, Mach number at the state): a caller that needs them too (the legs'
    /// dynamic-pressure hold) takes them from here instead of asking the atmosphere again.
    /// The same bits as [`Model7::f`] and as the atmosphere's values at `x`.
    #[inline]
    pub fn f_and_air(&self, x: &State7, u: &Control7, ctx: &mut EvalContext) -> (State7, AirData) {
        let xa: [f64; 7] = (*x).into();
        let ua: [f64; 3] = (*u).into();
        let (f, air) = self.f_with(&xa, &ua, TrimOutput::Values, ctx);
        (
            State7::from(f),
            AirData {
                density_slug_ft3: air.rho,
                drho_dh: air.drho,
                q_psf: air.q,
                mach: air.mach,
            },
        )
    }

    /// f, f_x and f_u with analytic partials (appendix B) in one pass.
    pub fn eval(&self, x: &State7, u: &Control7, ctx: &mut EvalContext) -> Eval7 {
        let o = &self.options;
        let (r, lat, v1, v2, v3, m) = (x[0], x[2], x[3], x[4], x[5], x[6]);
        let (ua, ur, alpha) = (u[0], u[1], u[2]);
        let air = air_grad::<N>(&o.atmosphere, o.planet.r_ref_ft, &IDX, r, [v1, v2, v3]);
        let mut alpha_g = [0.0; N];
        alpha_g[9] = 1.0;
        let mut delta_g: G<N> = [0.0; N];
        let mut delta = 0.0;
        let mut trim = None;
        let engine = engine_grad(
            &self.vehicle,
            o.engines,
            &air,
            &IDX,
            ua,
            alpha,
            &alpha_g,
            &mut ctx.log,
        );
        let aero = if o.aerodynamics {
            Some(match o.elevon {
                ElevonMode::Trim => {
                    let mp = self.vehicle.mass_properties(m * G0_FT_S2);
                    let re = self.vehicle.reference();
                    let c_ref = re.c_ref_ft;
                    let k = mp.x_cg_ft / c_ref;
                    let mut k_g = [0.0; N];
                    k_g[6] = mp.dx_cg_dm * G0_FT_S2 / c_ref;
                    // engine moment coefficient Cm_T and its gradient (crate::trim)
                    let cm_e = engine.as_ref().map(|e| {
                        let mut xcg_g = [0.0; N];
                        xcg_g[6] = mp.dx_cg_dm * G0_FT_S2;
                        let (arm, arm_g) = e.arm(mp.x_cg_ft, &xcg_g);
                        let sc = re.s_ref_ft2 * c_ref;
                        (
                            e.eta_ct * arm / sc,
                            comb(&[(arm / sc, &e.eta_ct_g), (e.eta_ct / sc, &arm_g)]),
                        )
                    });
                    let t = self.trim(
                        air.v.mach,
                        alpha,
                        alpha.sin_cos(),
                        k,
                        cm_e.map_or(0.0, |c| c.0),
                        TrimOutput::Full,
                        ctx,
                    );
                    delta = t.delta_e_rad;
                    delta_g = comb(&[
                        (t.ddelta[0], &air.mach_g),
                        (t.ddelta[1], &alpha_g),
                        (t.ddelta[2], &k_g),
                    ]);
                    if let Some((_, cm_e_g)) = &cm_e
                        && t.status == TrimStatus::Converged
                    {
                        delta_g = comb(&[(1.0, &delta_g), (-1.0 / t.g_delta, cm_e_g)]);
                    }
                    trim = Some(t);
                    t.aero
                }
                ElevonMode::Fixed(d) => {
                    delta = d;
                    self.vehicle.aero(air.v.mach, alpha, d, &mut ctx.log)
                }
            })
        } else {
            None
        };
        let fg = forces_grad(
            &self.vehicle,
            o.engines,
            aero.as_ref().map(|a| (a, &alpha_g, &delta_g)),
            &air,
            &IDX,
            [v1, v2, v3],
            alpha,
            &alpha_g,
            ua,
            ur,
            engine.as_ref(),
            &mut ctx.log,
        );
        let grav = o.planet.gravity.accel(r, lat);
        let w = o.planet.omega_rad_s;
        let an = fg.f[0] / m + grav.g_n;
        let ae = fg.f[1] / m;
        let ad = fg.f[2] / m + grav.g_d;
        let t = translational(r, lat, v1, v2, v3, an, ae, ad, w);
        let f = State7::from([t[0], t[1], t[2], t[3], t[4], t[5], fg.mdot]);
        let kp = translational_partials(r, lat, v1, v2, v3, w);
        let mut fx = SMatrix::<f64, 7, 7>::zeros();
        let mut fu = SMatrix::<f64, 7, 3>::zeros();
        // Kinematic / transport / Coriolis / centripetal block: columns r, lat, v1, v2, v3.
        let kcols = [0usize, 2, 3, 4, 5];
        for row in 0..6 {
            for (j, &col) in kcols.iter().enumerate() {
                fx[(row, col)] = kp[row][j];
            }
        }
        // Force terms F/m: rows v1', v2', v3'.
        for i in 0..3 {
            let fgi = &fg.f_g[i];
            for col in 0..7 {
                fx[(3 + i, col)] += fgi[col] / m;
            }
            fx[(3 + i, 6)] -= fg.f[i] / (m * m);
            for j in 0..3 {
                fu[(3 + i, j)] = fgi[7 + j] / m;
            }
        }
        fx[(3, 0)] += grav.dgn_dr;
        fx[(3, 2)] += grav.dgn_dlat;
        fx[(5, 0)] += grav.dgd_dr;
        fx[(5, 2)] += grav.dgd_dlat;
        for col in 0..7 {
            fx[(6, col)] = fg.mdot_g[col];
        }
        for j in 0..3 {
            fu[(6, j)] = fg.mdot_g[7 + j];
        }
        Eval7 {
            f,
            fx,
            fu,
            delta_e_rad: delta,
            ddelta_e: delta_g,
            trim,
        }
    }
}
