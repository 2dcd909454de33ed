//! The interface between the models and a vehicle: aerodynamics, propulsion and mass
//! properties with their partials. Implemented by the data-driven [`Vehicle`] and by the small
//! analytic [`TestVehicle`] used to develop and test the models independently of the data
//! (shared by tests, benches and `hsv model check --test-vehicle`). Static dispatch: the
//! models are generic over `V: VehicleModel`, so nothing is paid in the hot path.

use crate::units::RAD_PER_DEG;
use crate::vehicle::{
    Aero, AeroCell, AeroDelta, ElevonSection, Limits, MassProperties, OutOfRangeLog, Propulsion,
    PropulsionAlpha, Reference, Rocket, Vehicle,
};

/// A source of aerodynamic, propulsion and mass-property data (conventions of [`crate::vehicle`]:
/// angles in rad, `delta_e` trailing edge up positive, `x_cg_ft` positive AFT of the moment
/// reference centre, mass in lbm for the mass properties).
pub trait VehicleModel {
    /// Reference geometry.
    fn reference(&self) -> Reference;
    /// Leg-3 rocket.
    fn rocket(&self) -> Rocket;
    /// Control limits.
    fn limits(&self) -> Limits;
    /// Aerodynamic coefficients (basic + combined elevons, about the MRC) and partials with
    /// respect to (Mach, alpha, delta_e).
    fn aero(&self, mach: f64, alpha: f64, delta_e: f64, log: &mut OutOfRangeLog) -> Aero;
    /// The delta_e-independent part of [`VehicleModel::aero`] at (Mach, alpha), for repeated
    /// evaluations at one (Mach, alpha) such as the trim iteration ([`crate::trim`]); `None`
    /// (the default) when the vehicle does not split its aerodynamics, and then
    /// [`VehicleModel::aero_with_basic`] evaluates [`VehicleModel::aero`].
    fn aero_basic(&self, _mach: f64, _alpha: f64, _log: &mut OutOfRangeLog) -> Option<Aero> {
        None
    }
    /// [`VehicleModel::aero`] at `delta_e` from `basic` = [`VehicleModel::aero_basic`] at the
    /// same (Mach, alpha); must equal [`VehicleModel::aero`] (bit for bit for [`Vehicle`]).
    fn aero_with_basic(
        &self,
        basic: Option<&Aero>,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        log: &mut OutOfRangeLog,
    ) -> Aero {
        let _ = basic;
        self.aero(mach, alpha, delta_e, log)
    }
    /// [`VehicleModel::aero_basic`] for callers that read only the coefficient values (the
    /// 7-state model's f): a vehicle may leave the partials and Cmq zero. The values must be
    /// those of [`VehicleModel::aero_basic`] bit for bit. Default: [`VehicleModel::aero_basic`].
    fn aero_basic_values(&self, mach: f64, alpha: f64, log: &mut OutOfRangeLog) -> Option<Aero> {
        self.aero_basic(mach, alpha, log)
    }
    /// The coefficients and delta_e partials of [`VehicleModel::aero_with_basic`] (bit for
    /// bit), reading only the values of `basic`, for the iterates of an elevon trim at fixed
    /// (Mach, alpha); `section` may keep work between such calls. Default: from
    /// [`VehicleModel::aero_with_basic`].
    fn aero_delta(
        &self,
        basic: Option<&Aero>,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        section: &mut ElevonSection,
        log: &mut OutOfRangeLog,
    ) -> AeroDelta {
        let _ = section;
        AeroDelta::of(&self.aero_with_basic(basic, mach, alpha, delta_e, log))
    }
    /// The coefficients of [`VehicleModel::aero_delta`] (basic plus elevons) at fixed
    /// (Mach, alpha) on a delta_e interval holding `delta_e`, as cubics in delta_e
    /// ([`AeroCell`]), for an elevon trim's iterates (which then need neither
    /// [`VehicleModel::aero_basic_values`] nor [`VehicleModel::aero_delta`]); `section` is
    /// shared with [`VehicleModel::aero_delta`]. `None` (the default) when the vehicle has no
    /// such form at this point: the trim then calls [`VehicleModel::aero_delta`]. Must record
    /// nothing in an out-of-range log, and return `None` where
    /// [`VehicleModel::aero_basic_values`] or [`VehicleModel::aero_delta`] would record. A
    /// wrapper must forward it (transforming the coefficients as it transforms
    /// [`VehicleModel::aero_delta`]).
    fn aero_cell(
        &self,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        section: &mut ElevonSection,
    ) -> Option<AeroCell> {
        let _ = (mach, alpha, delta_e, section);
        None
    }
    /// Air-breathing CT [ft^2] and Isp \[s\] with partials with respect to (phi, Mach, q_psf).
    fn propulsion(&self, phi: f64, mach: f64, q_psf: f64, log: &mut OutOfRangeLog) -> Propulsion;
    /// [`VehicleModel::propulsion`] for callers that read only CT and Isp (bit for bit the
    /// same; a vehicle may leave the partials zero). Default: [`VehicleModel::propulsion`].
    fn propulsion_values(
        &self,
        phi: f64,
        mach: f64,
        q_psf: f64,
        log: &mut OutOfRangeLog,
    ) -> Propulsion {
        self.propulsion(phi, mach, q_psf, log)
    }
    /// Angle-of-attack effects on the air-breathing engine (seed IV.B.1): thrust factor, thrust
    /// direction and thrust-line offset at (Mach, alpha \[rad\]) with partials
    /// ([`PropulsionAlpha`]). `None` (the default) when the vehicle has none: the models then
    /// compute exactly (bit for bit) what they computed before these effects existed.
    /// A wrapper around another vehicle must forward it.
    fn propulsion_alpha(
        &self,
        _mach: f64,
        _alpha: f64,
        _log: &mut OutOfRangeLog,
    ) -> Option<PropulsionAlpha> {
        None
    }
    /// Mass properties at mass `mass_lbm` \[lbm\] (derivatives per lbm).
    fn mass_properties(&self, mass_lbm: f64) -> MassProperties;
    /// The c.g. position of [`VehicleModel::mass_properties`] alone: `(x_cg_ft, dx_cg/dm)`
    /// \[ft, ft/lbm\], the same bits (the 7-state model needs no inertia).
    #[inline]
    fn x_cg(&self, mass_lbm: f64) -> (f64, f64) {
        let mp = self.mass_properties(mass_lbm);
        (mp.x_cg_ft, mp.dx_cg_dm)
    }
    /// True when every function is C-infinity (analytic data); false for interpolated tables
    /// (C1 at their knots), which the finite-difference checks treat with smaller steps.
    fn is_smooth(&self) -> bool {
        false
    }
}

impl VehicleModel for Vehicle {
    #[inline]
    fn reference(&self) -> Reference {
        self.reference
    }
    #[inline]
    fn rocket(&self) -> Rocket {
        self.rocket
    }
    #[inline]
    fn limits(&self) -> Limits {
        self.limits
    }
    #[inline]
    fn aero(&self, mach: f64, alpha: f64, delta_e: f64, log: &mut OutOfRangeLog) -> Aero {
        Vehicle::aero(self, mach, alpha, delta_e, log)
    }
    #[inline]
    fn aero_basic(&self, mach: f64, alpha: f64, log: &mut OutOfRangeLog) -> Option<Aero> {
        Some(Vehicle::aero_basic(self, mach, alpha, log))
    }
    #[inline]
    fn aero_with_basic(
        &self,
        basic: Option<&Aero>,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        log: &mut OutOfRangeLog,
    ) -> Aero {
        match basic {
            Some(b) => Vehicle::aero_with_basic(self, b, mach, alpha, delta_e, log),
            None => Vehicle::aero(self, mach, alpha, delta_e, log),
        }
    }
    #[inline]
    fn aero_basic_values(&self, mach: f64, alpha: f64, log: &mut OutOfRangeLog) -> Option<Aero> {
        Some(Vehicle::aero_basic_values(self, mach, alpha, log))
    }
    #[inline]
    fn aero_delta(
        &self,
        basic: Option<&Aero>,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        section: &mut ElevonSection,
        log: &mut OutOfRangeLog,
    ) -> AeroDelta {
        match basic {
            Some(b) => Vehicle::aero_delta(self, b, mach, alpha, delta_e, section, log),
            None => AeroDelta::of(&Vehicle::aero(self, mach, alpha, delta_e, log)),
        }
    }
    #[inline]
    fn aero_cell(
        &self,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        section: &mut ElevonSection,
    ) -> Option<AeroCell> {
        Vehicle::aero_cell(self, mach, alpha, delta_e, section)
    }
    #[inline]
    fn propulsion(&self, phi: f64, mach: f64, q_psf: f64, log: &mut OutOfRangeLog) -> Propulsion {
        Vehicle::propulsion(self, phi, mach, q_psf, log)
    }
    #[inline]
    fn propulsion_values(
        &self,
        phi: f64,
        mach: f64,
        q_psf: f64,
        log: &mut OutOfRangeLog,
    ) -> Propulsion {
        Vehicle::propulsion_values(self, phi, mach, q_psf, log)
    }
    #[inline]
    fn propulsion_alpha(
        &self,
        mach: f64,
        alpha: f64,
        log: &mut OutOfRangeLog,
    ) -> Option<PropulsionAlpha> {
        Vehicle::propulsion_alpha(self, mach, alpha, log)
    }
    #[inline]
    fn mass_properties(&self, mass_lbm: f64) -> MassProperties {
        Vehicle::mass_properties(self, mass_lbm)
    }
    #[inline]
    fn x_cg(&self, mass_lbm: f64) -> (f64, f64) {
        Vehicle::x_cg(self, mass_lbm)
    }
}

impl<T: VehicleModel + ?Sized> VehicleModel for &T {
    fn reference(&self) -> Reference {
        (**self).reference()
    }
    fn rocket(&self) -> Rocket {
        (**self).rocket()
    }
    fn limits(&self) -> Limits {
        (**self).limits()
    }
    fn aero(&self, mach: f64, alpha: f64, delta_e: f64, log: &mut OutOfRangeLog) -> Aero {
        (**self).aero(mach, alpha, delta_e, log)
    }
    fn aero_basic(&self, mach: f64, alpha: f64, log: &mut OutOfRangeLog) -> Option<Aero> {
        (**self).aero_basic(mach, alpha, log)
    }
    fn aero_with_basic(
        &self,
        basic: Option<&Aero>,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        log: &mut OutOfRangeLog,
    ) -> Aero {
        (**self).aero_with_basic(basic, mach, alpha, delta_e, log)
    }
    fn aero_basic_values(&self, mach: f64, alpha: f64, log: &mut OutOfRangeLog) -> Option<Aero> {
        (**self).aero_basic_values(mach, alpha, log)
    }
    fn aero_delta(
        &self,
        basic: Option<&Aero>,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        section: &mut ElevonSection,
        log: &mut OutOfRangeLog,
    ) -> AeroDelta {
        (**self).aero_delta(basic, mach, alpha, delta_e, section, log)
    }
    #[inline]
    fn aero_cell(
        &self,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        section: &mut ElevonSection,
    ) -> Option<AeroCell> {
        (**self).aero_cell(mach, alpha, delta_e, section)
    }
    fn propulsion(&self, phi: f64, mach: f64, q_psf: f64, log: &mut OutOfRangeLog) -> Propulsion {
        (**self).propulsion(phi, mach, q_psf, log)
    }
    fn propulsion_values(
        &self,
        phi: f64,
        mach: f64,
        q_psf: f64,
        log: &mut OutOfRangeLog,
    ) -> Propulsion {
        (**self).propulsion_values(phi, mach, q_psf, log)
    }
    fn propulsion_alpha(
        &self,
        mach: f64,
        alpha: f64,
        log: &mut OutOfRangeLog,
    ) -> Option<PropulsionAlpha> {
        (**self).propulsion_alpha(mach, alpha, log)
    }
    fn mass_properties(&self, mass_lbm: f64) -> MassProperties {
        (**self).mass_properties(mass_lbm)
    }
    #[inline]
    fn x_cg(&self, mass_lbm: f64) -> (f64, f64) {
        (**self).x_cg(mass_lbm)
    }
    fn is_smooth(&self) -> bool {
        (**self).is_smooth()
    }
}

/// A smooth analytic vehicle with winged-cone-like magnitudes (S_ref = 3603 ft^2, c = 80 ft,
/// takeoff mass 299,000 lbm, CT ~ 150 ft^2, Isp 2000-4500 s, trim inside +-30 deg of elevon
/// over the envelope). Every function is a closed form with exact partials, so it isolates
/// the models' algebra from table interpolation in the Jacobian checks.
#[derive(Debug, Clone, Copy)]
pub struct TestVehicle {
    /// Elevon pitch effectiveness dCm/d delta_e at small deflection [1/rad]; make it small to
    /// produce "no trim in the limits".
    pub cm_delta: f64,
    /// Analytic angle-of-attack effects on the engine ([`VehicleModel::propulsion_alpha`]):
    /// off by default; [`TestVehicle::with_engine_alpha`] turns them on.
    pub engine_alpha: bool,
}

impl Default for TestVehicle {
    fn default() -> Self {
        Self {
            cm_delta: 0.12,
            engine_alpha: false,
        }
    }
}

impl TestVehicle {
    /// The default test vehicle.
    pub fn new() -> Self {
        Self::default()
    }

    /// The default test vehicle with smooth analytic engine angle-of-attack effects: thrust
    /// factor `1 - 0.02 alpha (M/10) - 2 alpha^2`, thrust angle `0.2 alpha (1 - exp(-M/3))`,
    /// thrust-line offset `4 + 0.1 M + 20 alpha` ft (alpha in rad).
    pub fn with_engine_alpha() -> Self {
        Self {
            engine_alpha: true,
            ..Self::default()
        }
    }
}

impl VehicleModel for TestVehicle {
    fn is_smooth(&self) -> bool {
        true
    }
    fn reference(&self) -> Reference {
        Reference {
            s_ref_ft2: 3603.0,
            c_ref_ft: 80.0,
            b_ref_ft: 60.0,
            mrc_from_nose_ft: 124.0,
        }
    }
    fn rocket(&self) -> Rocket {
        Rocket {
            isp_s: 450.0,
            thrust_max_lbf: 300_000.0,
            throttle_min: 0.0,
            throttle_max: 1.0,
            x_arm_ft: 60.0,
            gimbal_max_rad: 10.0 * RAD_PER_DEG,
        }
    }
    fn limits(&self) -> Limits {
        Limits {
            delta_e_min_rad: -30.0 * RAD_PER_DEG,
            delta_e_max_rad: 30.0 * RAD_PER_DEG,
            alpha_min_rad: -5.0 * RAD_PER_DEG,
            alpha_max_rad: 20.0 * RAD_PER_DEG,
            phi_max: 2.0,
        }
    }
    fn aero(&self, mach: f64, alpha: f64, delta: f64, _log: &mut OutOfRangeLog) -> Aero {
        // Mach shape functions: smooth drag rise near Mach 1 and hypersonic decay.
        let e = (-mach / 4.0).exp();
        let fm = 0.6 + 0.8 * e;
        let dfm = -0.2 * e;
        let bump = (-(mach - 1.1) * (mach - 1.1) / 0.18).exp();
        let dbump = bump * (-2.0 * (mach - 1.1) / 0.18);
        let cl = (0.01 + 2.2 * alpha) * fm - 0.35 * delta * fm;
        let dcl = [
            (0.01 + 2.2 * alpha) * dfm - 0.35 * delta * dfm,
            2.2 * fm,
            -0.35 * fm,
        ];
        let cd = 0.012
            + 0.02 * bump
            + 0.9 * alpha * alpha * fm
            + 0.4 * delta * delta
            + 0.05 * alpha * delta;
        let dcd = [
            0.02 * dbump + 0.9 * alpha * alpha * dfm,
            1.8 * alpha * fm + 0.05 * delta,
            0.8 * delta + 0.05 * alpha,
        ];
        let sm = (mach / 6.0).sin();
        let cm_b = 0.004 - 0.06 * alpha + 0.003 * sm + 0.05 * alpha * alpha;
        let cm = cm_b + self.cm_delta * delta * fm + 0.05 * delta * delta * delta;
        let dcm = [
            0.003 * (mach / 6.0).cos() / 6.0 + self.cm_delta * delta * dfm,
            -0.06 + 0.1 * alpha,
            self.cm_delta * fm + 0.15 * delta * delta,
        ];
        let cmq = -0.8 - 0.5 * alpha - 0.2 * e;
        let dcmq = [0.05 * e, -0.5, 0.0];
        Aero {
            cl,
            cd,
            cm,
            cmq,
            dcl,
            dcd,
            dcm,
            dcmq,
        }
    }
    fn propulsion(&self, phi: f64, mach: f64, q: f64, _log: &mut OutOfRangeLog) -> Propulsion {
        let e = (-mach / 6.0).exp();
        let base = 110.0 + 60.0 * e;
        let sat = 1.0 - 0.15 * phi;
        let qf = 1.0 + 2.0e-5 * (q - 1000.0);
        let ct = phi * sat * base * qf;
        let dct = [
            (sat - 0.15 * phi) * base * qf,
            phi * sat * (-10.0 * e) * qf,
            phi * sat * base * 2.0e-5,
        ];
        let ei = (-mach / 8.0).exp();
        let isp = 2000.0 + 2500.0 * ei - 300.0 * phi + 0.05 * q;
        let disp = [-300.0, -312.5 * ei, 0.05];
        Propulsion {
            ct_ft2: ct,
            isp_s: isp,
            dct,
            disp,
        }
    }
    fn propulsion_alpha(
        &self,
        mach: f64,
        alpha: f64,
        _log: &mut OutOfRangeLog,
    ) -> Option<PropulsionAlpha> {
        if !self.engine_alpha {
            return None;
        }
        let e = (-mach / 3.0).exp();
        Some(PropulsionAlpha {
            thrust_factor: 1.0 - 0.02 * alpha * mach / 10.0 - 2.0 * alpha * alpha,
            dfactor: [-0.002 * alpha, -0.002 * mach - 4.0 * alpha],
            thrust_angle_rad: 0.2 * alpha * (1.0 - e),
            dangle: [0.2 * alpha * e / 3.0, 0.2 * (1.0 - e)],
            thrust_offset_ft: 4.0 + 0.1 * mach + 20.0 * alpha,
            doffset: [0.1, 20.0],
        })
    }
    fn mass_properties(&self, m: f64) -> MassProperties {
        // x_cg positive aft of the MRC: minus the seed's Eq V.14; I_yy: the seed's Eq V.15.
        let x = 24.227_373_83 - 8.264_665e-5 * m + 1.1e-10 * m * m;
        let dx = -8.264_665e-5 + 2.2e-10 * m;
        let iyy = 2.889_657_808_9 * m + 2.820_747_9e-4 * m * m - 6.1e-10 * m * m * m;
        let diyy = 2.889_657_808_9 + 5.641_495_8e-4 * m - 1.83e-9 * m * m;
        MassProperties {
            iyy_slugft2: iyy,
            diyy_dm: diyy,
            x_cg_ft: x,
            dx_cg_dm: dx,
        }
    }
}
