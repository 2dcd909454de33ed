//! The data-driven example vehicle: the NASA TM-102610 winged-cone (Draper 1991 seed,
//! section V.B.1), loaded from a `vehicle.toml` that names every table file and parameter.
//!
//! INTERFACE NOTE (vehicle helper -> dynamics helper):
//! * [`MassProperties::x_cg_ft`] is positive AFT of the moment reference centre (TM-102610
//!   convention), i.e. `x_cg_ft = -(seed Eq. V.14)`. The moment about the c.g. is
//!   `M_cg = M_mrc + x_cg_ft (D sin(alpha) + L cos(alpha))`: this is the seed's Eq. V.29/V.80 with
//!   its `x_CG = -x_cg_ft` (and in Eqs. V.87-V.89 use `x_CG / c = -x_cg_ft / c`). Proof of the sign:
//!   `tests/vehicle.rs::trim_deflection_reverses_near_mach_4` (see [`mass`]).
//! * [`Rocket::x_arm_ft`] is the gimbal point AFT of the MRC, same convention: the rocket's arm about
//!   the c.g. is `x_arm_ft - x_cg_ft` (seed Eq. V.29's `x_R - x_CG` with both measured forward).
//! * `delta_e` is positive trailing edge UP (TM p. 6): positive deflection gives negative dCL and
//!   positive (nose-up) dCm. [`Aero::cm`] is about the MRC and excludes the Cmq term (the caller
//!   adds `cmq * q c / (2 V)`, Eq. V.33) and the c.g. transfer.
//! * Extra public items: [`Reference::mrc_from_nose_ft`], [`Limits`] fields (alpha range, phi_max),
//!   [`Rocket`] throttle range and gimbal limit, [`Vehicle::table`].
//!
//! # Model
//! * Aerodynamics (Eqs. V.31-V.33): `CL = CL_a(M, alpha) + k dCL(M, alpha, delta_e)`, likewise CD
//!   and Cm, with `k = aero.elevon_multiplier` (2: left + right elevon in unison, V.B.1.b), and
//!   `Cmq(M, alpha)`. Angles enter in rad; the tables are in deg and the partials carry the chain
//!   rule factor (180/pi) from [`crate::units`].
//! * Propulsion: `CT(phi, M, q)` \[ft^2\] with thrust `T = q CT` (Eq. V.30) and `Isp(phi, M, q)` \[s\]
//!   (fuel flow `T / Isp`).
//! * Optional angle-of-attack effects on the engine (seed IV.B.1, `[propulsion.alpha]`): thrust
//!   factor, thrust direction and thrust-line offset against (Mach, alpha) ([`PropulsionAlpha`]).
//! * Mass properties: Eqs. V.14-V.15 against mass in lbm ([`mass`]).
//! * Every out-of-range table evaluation is recorded in an [`OutOfRangeLog`] naming the table, the
//!   axis, the value, the table range and the extrapolation policy of `vehicle.toml`.
//!
//! ```
//! use hsv_dynamics::vehicle::{OutOfRangeLog, Vehicle};
//! let v = Vehicle::winged_cone();
//! let mut log = OutOfRangeLog::new();
//! let a = v.aero(6.0, 4f64.to_radians(), 0.0, &mut log);
//! assert!(a.cl > 0.0 && a.cd > 0.0 && log.is_empty());
//! let p = v.propulsion(1.0, 25.3, 1000.0, &mut log);
//! assert!(p.ct_ft2 > 0.0);
//! assert!(log.to_string().contains("propulsion.ct evaluated at mach = 25.3"));
//! let m = v.mass_properties(295_000.0);
//! assert!((m.x_cg_ft - 9.42).abs() < 0.01);
//! ```

mod config;
mod error;
mod log;
pub mod mass;
mod table;

use std::path::Path;

use hsv_tables::TableSet;

pub use error::VehicleError;
pub use log::{LOG_CAPACITY, OutOfRangeEntry, OutOfRangeLog, Policy, Side};
pub use mass::{MassModel, MassProperties, Polynomial};
pub use table::VehicleTable;

use config::{Check, TableRef, VehicleFile, XcgPositive};
use table::{ALPHA, AxisSpec, DELTA_E, MACH, MAX_AXES, PHI, Q_PSF};

use crate::units;

/// Reference geometry of the aerodynamic coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Reference (wing) area S_ref \[ft^2\].
    pub s_ref_ft2: f64,
    /// Longitudinal reference length c (mean aerodynamic chord) \[ft\].
    pub c_ref_ft: f64,
    /// Lateral reference length b (span) \[ft\].
    pub b_ref_ft: f64,
    /// Moment reference centre, distance from the nose \[ft\].
    pub mrc_from_nose_ft: f64,
}

/// Control and envelope limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lowest elevon deflection \[rad\] (TE up positive).
    pub delta_e_min_rad: f64,
    /// Highest elevon deflection \[rad\].
    pub delta_e_max_rad: f64,
    /// Lowest angle of attack of the aero data \[rad\]; beyond it tables extrapolate.
    pub alpha_min_rad: f64,
    /// Highest angle of attack of the aero data \[rad\].
    pub alpha_max_rad: f64,
    /// Highest air-breathing equivalence ratio for optimizers \[-\].
    pub phi_max: f64,
}

/// The leg-3 rocket (seed V.B.1.b): constant Isp, throttle, maximum thrust, gimbal arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rocket {
    /// Specific impulse \[s\] (constant).
    pub isp_s: f64,
    /// Thrust at full throttle \[lbf\].
    pub thrust_max_lbf: f64,
    /// Lowest throttle Phi_R \[-\].
    pub throttle_min: f64,
    /// Highest throttle Phi_R \[-\].
    pub throttle_max: f64,
    /// Gimbal point AFT of the moment reference centre \[ft\] (arm about the c.g.: `x_arm_ft - x_cg_ft`).
    pub x_arm_ft: f64,
    /// Largest gimbal deflection delta_R \[rad\].
    pub gimbal_max_rad: f64,
}

/// Aerodynamic coefficients and their partials with respect to (Mach, alpha \[rad\], delta_e \[rad\]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Aero {
    /// Lift coefficient CL (basic + elevons).
    pub cl: f64,
    /// Drag coefficient CD (basic + elevons).
    pub cd: f64,
    /// Pitching-moment coefficient about the MRC (basic + elevons; no Cmq term, no c.g. transfer).
    pub cm: f64,
    /// Pitch-damping derivative Cmq per rad of `q c / (2 V)`.
    pub cmq: f64,
    /// dCL / d(Mach, alpha, delta_e).
    pub dcl: [f64; 3],
    /// dCD / d(Mach, alpha, delta_e).
    pub dcd: [f64; 3],
    /// dCm / d(Mach, alpha, delta_e).
    pub dcm: [f64; 3],
    /// dCmq / d(Mach, alpha, delta_e) (the last is 0).
    pub dcmq: [f64; 3],
}

/// The part of [`Aero`] an elevon trim iteration needs at one deflection: the coefficients
/// CL, CD, Cm and their partials with respect to delta_e \[1/rad\] (the same bits as the
/// corresponding fields of [`Aero`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AeroDelta {
    /// Lift coefficient CL.
    pub cl: f64,
    /// Drag coefficient CD.
    pub cd: f64,
    /// Pitching-moment coefficient about the MRC.
    pub cm: f64,
    /// dCL / d delta_e.
    pub dcl_de: f64,
    /// dCD / d delta_e.
    pub dcd_de: f64,
    /// dCm / d delta_e.
    pub dcm_de: f64,
}

impl AeroDelta {
    /// The coefficients and delta_e partials of `a`.
    #[inline]
    pub fn of(a: &Aero) -> Self {
        AeroDelta {
            cl: a.cl,
            cd: a.cd,
            cm: a.cm,
            dcl_de: a.dcl[2],
            dcd_de: a.dcd[2],
            dcm_de: a.dcm[2],
        }
    }

    /// An [`Aero`] holding these values, the Mach and alpha partials, Cmq and its partials
    /// zero (what a values-only trim returns).
    #[inline]
    pub fn to_aero(&self) -> Aero {
        Aero {
            cl: self.cl,
            cd: self.cd,
            cm: self.cm,
            cmq: 0.0,
            dcl: [0.0, 0.0, self.dcl_de],
            dcd: [0.0, 0.0, self.dcd_de],
            dcm: [0.0, 0.0, self.dcm_de],
            dcmq: [0.0; 3],
        }
    }
}

/// The aerodynamic coefficients CL, CD, Cm (basic plus elevons, as [`AeroDelta`]) at fixed
/// (Mach, alpha) on one cell of the elevon table's delta_e axis, as cubic polynomials in
/// delta_e: for [`Vehicle`], the tensor cubic Hermite of its total-coefficient table on that
/// cell with its terms collected ([`hsv_tables::LastAxisCubic`]). An elevon trim iterates on
/// them (a few flops per iterate instead of table evaluations); the values equal
/// [`crate::vehicle_model::VehicleModel::aero_delta`]'s to rounding (a few ulps of the
/// terms). From [`crate::vehicle_model::VehicleModel::aero_cell`]; a wrapper
/// ([`crate::dispersion::Dispersed`]) may transform the coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AeroCell {
    /// Lower end of the cell, in the table's delta_e units (`scale` x rad).
    pub lo: f64,
    /// Upper end of the cell, in the table's delta_e units.
    pub hi: f64,
    /// `1 / (hi - lo)`.
    pub inv_h: f64,
    /// Table delta_e units per rad (e.g. 180/pi for a table in degrees).
    pub scale: f64,
    /// CL, CD, Cm: the coefficients of `1, t, t^2, t^3`, `t = (scale delta_e - lo) inv_h`.
    pub coef: [[f64; 4]; 3],
}

impl AeroCell {
    /// The table coordinate of `delta_e` \[rad\] if it lies on the cell.
    #[inline]
    pub fn coordinate(&self, delta_e: f64) -> Option<f64> {
        let x = delta_e * self.scale;
        (x >= self.lo && x <= self.hi).then_some(x)
    }

    /// CL, CD, Cm and their delta_e partials \[1/rad\] at the table coordinate `x`
    /// ([`AeroCell::coordinate`]).
    #[inline]
    pub fn eval(&self, x: f64) -> AeroDelta {
        let t = (x - self.lo) * self.inv_h;
        let dt = self.inv_h * self.scale;
        let v = |c: &[f64; 4]| c[0] + t * (c[1] + t * (c[2] + t * c[3]));
        let d = |c: &[f64; 4]| (c[1] + t * (2.0 * c[2] + t * (3.0 * c[3]))) * dt;
        let [l, dd, m] = &self.coef;
        AeroDelta {
            cl: v(l),
            cd: v(dd),
            cm: v(m),
            dcl_de: d(l),
            dcd_de: d(dd),
            dcm_de: d(m),
        }
    }
}

/// Work shared by the aerodynamic evaluations of one elevon trim (fixed Mach and alpha,
/// varying delta_e): the elevon-increment table and the total-coefficient table contracted
/// over Mach and alpha on one delta_e cell ([`hsv_tables::LastAxisSection`], one per table).
/// Start each solve from `ElevonSection::default()` (cheap: each table's section is set up
/// on its first use); a section also checks its coordinates itself.
#[derive(Debug, Clone, Copy, Default)]
pub struct ElevonSection {
    increments: Option<hsv_tables::LastAxisSection<3>>,
    totals: Option<hsv_tables::LastAxisSection<3>>,
}

/// Air-breathing propulsion and partials with respect to (phi, Mach, q_psf).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Propulsion {
    /// Thrust coefficient CT \[ft^2\]: thrust T = q CT \[lbf\].
    pub ct_ft2: f64,
    /// Specific impulse \[s\]: fuel flow = T / Isp \[lbm/s\].
    pub isp_s: f64,
    /// dCT / d(phi, Mach, q_psf).
    pub dct: [f64; 3],
    /// dIsp / d(phi, Mach, q_psf).
    pub disp: [f64; 3],
}

/// Angle-of-attack effects on the air-breathing engine (seed IV.B.1) at (Mach, alpha), with
/// partials with respect to (Mach, alpha \[rad\]): the optional `[propulsion.alpha]` table.
///
/// The air-breathing thrust is `T_a = eta Q C_T(phi, M, Q)` (the factor scales the captured air,
/// so the fuel flow `T_a / (g0 Isp)` scales with it and Isp is unchanged), directed at
/// `epsilon` above the body x-axis (towards the body's lift side), along a line that passes
/// `z_T` below the moment reference centre (measured normal to the body axis at the MRC
/// station). The c.g. lies on the body axis at `x_cg` aft of the MRC, so the engine's pitching
/// moment about the c.g. is `M_T = T_a (z_T cos(epsilon) + x_cg sin(epsilon))`, positive nose-up.
/// Neutral values (`eta = 1`, `epsilon = 0`, `z_T = 0`) are the TM-102610 model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PropulsionAlpha {
    /// Thrust (and fuel-flow) factor eta \[-\].
    pub thrust_factor: f64,
    /// Thrust direction epsilon above the body x-axis \[rad\].
    pub thrust_angle_rad: f64,
    /// Thrust-line offset z_T below the moment reference centre \[ft\].
    pub thrust_offset_ft: f64,
    /// d eta / d(Mach, alpha).
    pub dfactor: [f64; 2],
    /// d epsilon / d(Mach, alpha).
    pub dangle: [f64; 2],
    /// d z_T / d(Mach, alpha) \[ft, ft/rad\].
    pub doffset: [f64; 2],
}

/// The vehicle model: reference geometry, tables, mass properties, rocket and limits.
#[derive(Debug, Clone)]
pub struct Vehicle {
    /// Name from the vehicle file.
    pub name: String,
    /// Reference geometry.
    pub reference: Reference,
    /// Mass-property model (Eqs. V.14-V.15).
    pub mass: MassModel,
    /// Leg-3 rocket.
    pub rocket: Rocket,
    /// Control and envelope limits.
    pub limits: Limits,
    /// Multiplier of the elevon table (2 = both elevons in unison).
    pub elevon_multiplier: f64,
    /// Heating data (optional `[heating]` section; defaults of [`crate::heating::Heating`]).
    pub heating: crate::heating::Heating,
    basic: VehicleTable,
    elevon: VehicleTable,
    cmq: VehicleTable,
    ct: VehicleTable,
    isp: VehicleTable,
    /// CT and Isp evaluated together (one set of weights; [`VehicleTable::pair`]), when
    /// their grids allow it.
    engine: Option<hsv_tables::TablePair>,
    propulsion_alpha: Option<VehicleTable>,
    /// The total coefficients CL, CD, Cm on the elevon table's grid (see
    /// [`Vehicle::aero_cell`]); `None` when the basic and elevon tables do not combine.
    totals: Option<VehicleTable>,
    /// False when the Cmq table's (Mach, alpha) ranges hold the total-coefficient table's in
    /// the same units, so that a point inside the latter is inside the former and
    /// [`Vehicle::aero_cell`] need not test the Cmq table (the same answer).
    cells_check_cmq: bool,
}

/// Table keys of `vehicle.toml`, in the order of [`Vehicle::tables`].
pub const TABLE_KEYS: [&str; 5] = [
    "aero.basic",
    "aero.elevon",
    "aero.cmq",
    "propulsion.ct",
    "propulsion.isp",
];

const EMBEDDED_TOML: &str = include_str!("../../../../data/winged-cone/vehicle.toml");
const EMBEDDED_FILES: [(&str, &str); 5] = [
    (
        "aero_basic.csv",
        include_str!("../../../../data/winged-cone/aero_basic.csv"),
    ),
    (
        "aero_elevon.csv",
        include_str!("../../../../data/winged-cone/aero_elevon.csv"),
    ),
    (
        "aero_cmq.csv",
        include_str!("../../../../data/winged-cone/aero_cmq.csv"),
    ),
    (
        "propulsion_ct.csv",
        include_str!("../../../../data/winged-cone/propulsion_ct.csv"),
    ),
    (
        "propulsion_isp.csv",
        include_str!("../../../../data/winged-cone/propulsion_isp.csv"),
    ),
];

/// The embedded winged cone's table files (`data/winged-cone/`, the default vehicle's data) as
/// `(file name, text)`: the texts [`Vehicle::winged_cone`] is built from.
pub fn embedded_table_files() -> &'static [(&'static str, &'static str)] {
    &EMBEDDED_FILES
}

impl Vehicle {
    /// Load a vehicle file; table files are resolved relative to its directory.
    /// Errors name the file, the field and the allowed range.
    pub fn load(path: &Path) -> Result<Vehicle, VehicleError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| VehicleError::Io {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let dir = path.parent().unwrap_or_else(|| Path::new(""));
        Self::from_toml_str_with(&text, &file, &|rel: &str| {
            let p = dir.join(rel);
            let name = p.display().to_string();
            std::fs::read_to_string(&p)
                .map(|t| (name.clone(), t))
                .map_err(|e| (name, e.to_string()))
        })
    }

    /// The embedded default: `data/winged-cone/vehicle.toml` and its tables, compiled in
    /// (parsed once per process; later calls clone, which shares the tables).
    pub fn winged_cone() -> Vehicle {
        static EMBEDDED: std::sync::OnceLock<Vehicle> = std::sync::OnceLock::new();
        EMBEDDED.get_or_init(Self::parse_embedded).clone()
    }

    fn parse_embedded() -> Vehicle {
        Self::from_embedded_tables(EMBEDDED_TOML, "data/winged-cone/vehicle.toml (embedded)")
            .expect("the embedded winged-cone data are valid (tested)")
    }

    /// The text of the embedded `data/winged-cone/vehicle.toml` (for callers that edit its
    /// options, e.g. the interpolation scheme, before building with
    /// [`Vehicle::from_embedded_tables`]).
    pub fn winged_cone_toml() -> &'static str {
        EMBEDDED_TOML
    }

    /// Build from the text of a vehicle file whose table files are the embedded winged-cone
    /// tables (`aero_basic.csv`, ...); `file` names the text in errors.
    pub fn from_embedded_tables(text: &str, file: &str) -> Result<Vehicle, VehicleError> {
        Self::from_toml_str_with(text, file, &|rel: &str| {
            EMBEDDED_FILES
                .iter()
                .find(|(n, _)| *n == rel)
                .map(|(n, t)| (format!("data/winged-cone/{n} (embedded)"), t.to_string()))
                .ok_or_else(|| (rel.to_string(), "not embedded".to_string()))
        })
    }

    /// Build from the text of a vehicle file; `read(relative_path)` returns
    /// `(display name, text)` of a table file or `(display name, error message)`.
    #[allow(clippy::type_complexity)]
    pub fn from_toml_str_with(
        text: &str,
        file: &str,
        read: &dyn Fn(&str) -> Result<(String, String), (String, String)>,
    ) -> Result<Vehicle, VehicleError> {
        let vf: VehicleFile = config::parse(file, text)?;
        let ck = Check { file };
        let r = &vf.reference;
        let reference = Reference {
            s_ref_ft2: ck.range("reference.s_ref_ft2", r.s_ref_ft2, 0.0, 1e6, true)?,
            c_ref_ft: ck.range("reference.c_ref_ft", r.c_ref_ft, 0.0, 1e4, true)?,
            b_ref_ft: ck.range("reference.b_ref_ft", r.b_ref_ft, 0.0, 1e4, true)?,
            mrc_from_nose_ft: ck.range(
                "reference.mrc_from_nose_ft",
                r.mrc_from_nose_ft,
                0.0,
                1e4,
                false,
            )?,
        };
        let elevon_multiplier = ck.range(
            "aero.elevon_multiplier",
            vf.aero.elevon_multiplier,
            0.0,
            10.0,
            false,
        )?;

        let rk = &vf.rocket;
        let rocket = Rocket {
            isp_s: ck.range("rocket.isp_s", rk.isp_s, 0.0, 1e4, true)?,
            thrust_max_lbf: ck.range(
                "rocket.thrust_max_lbf",
                rk.thrust_max_lbf,
                0.0,
                1e8,
                false,
            )?,
            throttle_min: ck.range("rocket.throttle_min", rk.throttle_min, 0.0, 1.0, false)?,
            throttle_max: ck.range("rocket.throttle_max", rk.throttle_max, 0.0, 1.0, true)?,
            x_arm_ft: ck.range("rocket.x_arm_ft", rk.x_arm_ft, -1e4, 1e4, false)?,
            gimbal_max_rad: units::deg_to_rad(ck.range(
                "rocket.gimbal_max_deg",
                rk.gimbal_max_deg,
                0.0,
                90.0,
                false,
            )?),
        };
        if rocket.throttle_min > rocket.throttle_max {
            return Err(ck.invalid(
                "rocket.throttle_min",
                format!(
                    "{} exceeds rocket.throttle_max = {}",
                    rocket.throttle_min, rocket.throttle_max
                ),
            ));
        }

        let lm = &vf.limits;
        let de_min = ck.range(
            "limits.delta_e_min_deg",
            lm.delta_e_min_deg,
            -90.0,
            0.0,
            false,
        )?;
        let de_max = ck.range(
            "limits.delta_e_max_deg",
            lm.delta_e_max_deg,
            0.0,
            90.0,
            false,
        )?;
        let a_min = ck.range("limits.alpha_min_deg", lm.alpha_min_deg, -90.0, 90.0, false)?;
        let a_max = ck.range("limits.alpha_max_deg", lm.alpha_max_deg, -90.0, 90.0, false)?;
        if a_min >= a_max {
            return Err(ck.invalid(
                "limits.alpha_min_deg",
                format!("{a_min} must be below limits.alpha_max_deg = {a_max}"),
            ));
        }
        if de_min >= de_max {
            return Err(ck.invalid(
                "limits.delta_e_min_deg",
                format!("{de_min} must be below limits.delta_e_max_deg = {de_max}"),
            ));
        }
        let limits = Limits {
            delta_e_min_rad: units::deg_to_rad(de_min),
            delta_e_max_rad: units::deg_to_rad(de_max),
            alpha_min_rad: units::deg_to_rad(a_min),
            alpha_max_rad: units::deg_to_rad(a_max),
            phi_max: ck.range("limits.phi_max", lm.phi_max, 0.0, 100.0, true)?,
        };

        let mass = build_mass(&ck, &vf)?;

        let load = |key: &'static str,
                    tref: &TableRef,
                    axes: &[AxisSpec],
                    vars: &[&str]|
         -> Result<VehicleTable, VehicleError> {
            let field = format!("{key}.file");
            let (name, text) = read(&tref.file).map_err(|(name, message)| VehicleError::Io {
                file: format!("{name} (named by {file} field `{field}`)"),
                message,
            })?;
            let lower = tref.file.to_ascii_lowercase();
            let set = if lower.ends_with(".csv") {
                TableSet::from_csv_str(&text, &name)
            } else if lower.ends_with(".toml") {
                TableSet::from_toml_str(&text, &name)
            } else {
                return Err(ck.invalid(
                    &field,
                    format!("`{}`: a table file must end in .csv or .toml", tref.file),
                ));
            }
            .map_err(|source| VehicleError::Table {
                file: file.to_string(),
                field: field.clone(),
                table_file: name.clone(),
                source: Box::new(source),
            })?;
            VehicleTable::build(&ck, key, tref, &set, axes, vars)
        };
        let basic = load(
            "aero.basic",
            &vf.aero.basic,
            &[MACH, ALPHA],
            &["cl", "cd", "cm"],
        )?;
        let elevon = load(
            "aero.elevon",
            &vf.aero.elevon,
            &[MACH, ALPHA, DELTA_E],
            &["dcl", "dcd", "dcm"],
        )?;
        let cmq = load("aero.cmq", &vf.aero.cmq, &[MACH, ALPHA], &["cmq_per_rad"])?;
        let ct = load(
            "propulsion.ct",
            &vf.propulsion.ct,
            &[PHI, MACH, Q_PSF],
            &["ct_ft2"],
        )?;
        let isp = load(
            "propulsion.isp",
            &vf.propulsion.isp,
            &[PHI, MACH, Q_PSF],
            &["isp_s"],
        )?;
        let propulsion_alpha = match &vf.propulsion.alpha {
            None => None,
            Some(t) => Some(load(
                "propulsion.alpha",
                t,
                &[MACH, ALPHA],
                &["thrust_factor", "thrust_angle_deg", "thrust_offset_ft"],
            )?),
        };
        let heating = build_heating(&ck, &vf)?;
        let totals = elevon.scaled_plus_leading(elevon_multiplier, &basic);
        let engine = ct.pair(&isp);
        let cells_check_cmq = totals.as_ref().is_none_or(|t| {
            !(0..2).all(|i| {
                let ((lo, hi), (clo, chi)) = (t.range(i), cmq.range(i));
                t.scale(i) == cmq.scale(i) && clo <= lo && chi >= hi
            })
        });
        Ok(Vehicle {
            name: vf.name.clone(),
            heating,
            reference,
            mass,
            rocket,
            limits,
            elevon_multiplier,
            basic,
            elevon,
            cmq,
            ct,
            isp,
            engine,
            propulsion_alpha,
            totals,
            cells_check_cmq,
        })
    }

    /// Aerodynamic coefficients at (Mach, alpha \[rad\], delta_e \[rad\], TE up positive) with their
    /// partials (Eqs. V.31-V.33 without the Cmq rate term). Allocation-free; out-of-range axes are
    /// recorded in `log`.
    #[inline]
    pub fn aero(&self, mach: f64, alpha: f64, delta_e: f64, log: &mut OutOfRangeLog) -> Aero {
        let basic = self.aero_basic(mach, alpha, log);
        self.aero_with_basic(&basic, mach, alpha, delta_e, log)
    }

    /// The delta_e-independent part of [`Vehicle::aero`] at (Mach, alpha \[rad\]): the basic
    /// coefficients and Cmq with their partials (the delta_e partials zero). The trim iteration
    /// evaluates it once per solve and only the elevon increments per iterate
    /// ([`Vehicle::aero_with_basic`]); the sum is bit-identical to [`Vehicle::aero`].
    #[inline]
    pub fn aero_basic(&self, mach: f64, alpha: f64, log: &mut OutOfRangeLog) -> Aero {
        let mut vb = [0.0; 3];
        let mut gb = [[0.0; MAX_AXES]; 3];
        self.basic.eval(&[mach, alpha], &mut vb, &mut gb, log);
        let mut vq = [0.0; 1];
        let mut gq = [[0.0; MAX_AXES]; 1];
        self.cmq.eval(&[mach, alpha], &mut vq, &mut gq, log);
        Aero {
            cl: vb[0],
            cd: vb[1],
            cm: vb[2],
            cmq: vq[0],
            dcl: [gb[0][0], gb[0][1], 0.0],
            dcd: [gb[1][0], gb[1][1], 0.0],
            dcm: [gb[2][0], gb[2][1], 0.0],
            dcmq: [gq[0][0], gq[0][1], 0.0],
        }
    }

    /// [`Vehicle::aero`] at `delta_e` from the basic part `basic` = [`Vehicle::aero_basic`] at
    /// the same (Mach, alpha): evaluates the elevon-increment table only.
    #[inline]
    pub fn aero_with_basic(
        &self,
        basic: &Aero,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        log: &mut OutOfRangeLog,
    ) -> Aero {
        let mut ve = [0.0; 3];
        let mut ge = [[0.0; MAX_AXES]; 3];
        self.elevon
            .eval(&[mach, alpha, delta_e], &mut ve, &mut ge, log);
        let k = self.elevon_multiplier;
        let sum = |v: f64, g: &[f64; 3], b: usize| -> (f64, [f64; 3]) {
            (
                v + k * ve[b],
                [g[0] + k * ge[b][0], g[1] + k * ge[b][1], k * ge[b][2]],
            )
        };
        let (cl, dcl) = sum(basic.cl, &basic.dcl, 0);
        let (cd, dcd) = sum(basic.cd, &basic.dcd, 1);
        let (cm, dcm) = sum(basic.cm, &basic.dcm, 2);
        Aero {
            cl,
            cd,
            cm,
            cmq: basic.cmq,
            dcl,
            dcd,
            dcm,
            dcmq: basic.dcmq,
        }
    }

    /// [`Vehicle::aero_basic`] without the partials and without Cmq (both zero; the 7-state
    /// model's f needs neither): the same coefficient values, bit for bit, and the same
    /// out-of-range records (the Cmq table's included).
    #[inline]
    pub fn aero_basic_values(&self, mach: f64, alpha: f64, log: &mut OutOfRangeLog) -> Aero {
        let mut vb = [0.0; 3];
        self.basic.eval_values(&[mach, alpha], &mut vb, log);
        self.cmq.log_only(&[mach, alpha], log);
        Aero {
            cl: vb[0],
            cd: vb[1],
            cm: vb[2],
            ..Aero::default()
        }
    }

    /// The coefficients and their delta_e partials of [`Vehicle::aero_with_basic`] at
    /// `delta_e` (bit for bit, same out-of-range records), reading only the values of
    /// `basic`; `section` keeps the elevon table's contraction over Mach and alpha between
    /// calls at the same (Mach, alpha) (the trim iteration).
    #[inline]
    pub fn aero_delta(
        &self,
        basic: &Aero,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        section: &mut ElevonSection,
        log: &mut OutOfRangeLog,
    ) -> AeroDelta {
        let (mut ve, mut de) = ([0.0; 3], [0.0; 3]);
        self.elevon.eval_last(
            &[mach, alpha, delta_e],
            section.increments.get_or_insert_with(Default::default),
            &mut ve,
            &mut de,
            log,
        );
        let k = self.elevon_multiplier;
        AeroDelta {
            cl: basic.cl + k * ve[0],
            cd: basic.cd + k * ve[1],
            cm: basic.cm + k * ve[2],
            dcl_de: k * de[0],
            dcd_de: k * de[1],
            dcm_de: k * de[2],
        }
    }

    /// The total coefficients (basic plus elevons) on the elevon table's delta_e cell holding
    /// `delta_e` as cubics ([`AeroCell`]), from the total-coefficient table (the basic table
    /// plus `elevon_multiplier` times the elevon table, combined node by node at load time:
    /// [`hsv_tables::MultiTable::scaled_plus_leading`]), so an elevon trim needs no basic
    /// evaluation; `None` when the tables do not combine (not tensor cubic Hermite, other
    /// grids or policies), `delta_e` is outside the delta_e axis, or Mach or alpha are
    /// outside the tables (of the Cmq table too: then [`Vehicle::aero_delta`], which records
    /// them). Records nothing.
    #[inline]
    pub fn aero_cell(
        &self,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        section: &mut ElevonSection,
    ) -> Option<AeroCell> {
        let t = self.totals.as_ref()?;
        let x = [mach, alpha, delta_e];
        let c = t.last_axis_cubic(&x, section.totals.get_or_insert_with(Default::default))?;
        // inside the totals' Mach and alpha axes, hence (usually) inside the Cmq table's
        if self.cells_check_cmq && !self.cmq.in_range(&x[..2]) {
            return None;
        }
        Some(AeroCell {
            lo: c.lo,
            hi: c.hi,
            inv_h: c.inv_h,
            scale: t.scale(2),
            coef: c.coef,
        })
    }

    /// [`Vehicle::propulsion`] without the partials (zero): the same CT and Isp, bit for bit,
    /// and the same out-of-range records.
    #[inline]
    pub fn propulsion_values(
        &self,
        phi: f64,
        mach: f64,
        q_psf: f64,
        log: &mut OutOfRangeLog,
    ) -> Propulsion {
        let x = [phi, mach, q_psf];
        let (mut vc, mut vi) = ([0.0; 1], [0.0; 1]);
        if let Some(pair) = &self.engine {
            let tables = (&self.ct, &self.isp);
            VehicleTable::eval_values_pair(tables, pair, &x, (&mut vc, &mut vi), log);
        } else {
            self.ct.eval_values(&x, &mut vc, log);
            self.isp.eval_values(&x, &mut vi, log);
        }
        Propulsion {
            ct_ft2: vc[0],
            isp_s: vi[0],
            ..Propulsion::default()
        }
    }

    /// Air-breathing thrust coefficient CT \[ft^2\] (T = q CT) and Isp \[s\] at (phi, Mach, q \[psf\]),
    /// with partials. Allocation-free; out-of-range axes are recorded in `log`.
    #[inline]
    pub fn propulsion(
        &self,
        phi: f64,
        mach: f64,
        q_psf: f64,
        log: &mut OutOfRangeLog,
    ) -> Propulsion {
        let x = [phi, mach, q_psf];
        let mut vc = [0.0; 1];
        let mut gc = [[0.0; MAX_AXES]; 1];
        let mut vi = [0.0; 1];
        let mut gi = [[0.0; MAX_AXES]; 1];
        if let Some(pair) = &self.engine {
            let (c, i) = ((&mut vc[..], &mut gc[..]), (&mut vi[..], &mut gi[..]));
            VehicleTable::eval_pair((&self.ct, &self.isp), pair, &x, c, i, log);
        } else {
            self.ct.eval(&x, &mut vc, &mut gc, log);
            self.isp.eval(&x, &mut vi, &mut gi, log);
        }
        Propulsion {
            ct_ft2: vc[0],
            isp_s: vi[0],
            dct: gc[0],
            disp: gi[0],
        }
    }

    /// Angle-of-attack effects on the air-breathing engine at (Mach, alpha \[rad\]) with partials
    /// ([`PropulsionAlpha`]); `None` when the vehicle file has no `[propulsion.alpha]` table.
    /// Allocation-free; out-of-range axes are recorded in `log`.
    #[inline]
    pub fn propulsion_alpha(
        &self,
        mach: f64,
        alpha: f64,
        log: &mut OutOfRangeLog,
    ) -> Option<PropulsionAlpha> {
        let t = self.propulsion_alpha.as_ref()?;
        let mut v = [0.0; 3];
        let mut g = [[0.0; MAX_AXES]; 3];
        t.eval(&[mach, alpha], &mut v, &mut g, log);
        let d = units::RAD_PER_DEG;
        Some(PropulsionAlpha {
            thrust_factor: v[0],
            thrust_angle_rad: v[1] * d,
            thrust_offset_ft: v[2],
            dfactor: [g[0][0], g[0][1]],
            dangle: [g[1][0] * d, g[1][1] * d],
            doffset: [g[2][0], g[2][1]],
        })
    }

    /// Mass properties (Eqs. V.14-V.15) at `mass_lbm`; x_cg positive AFT of the MRC (see [`mass`]).
    #[inline]
    pub fn mass_properties(&self, mass_lbm: f64) -> MassProperties {
        self.mass.eval(mass_lbm)
    }

    /// The c.g. of [`Vehicle::mass_properties`] alone: `(x_cg_ft, dx_cg/dm)` (Eq. V.14; the
    /// same bits, without the inertia's polynomial).
    #[inline]
    pub fn x_cg(&self, mass_lbm: f64) -> (f64, f64) {
        self.mass.x_cg(mass_lbm)
    }

    /// The five tables, in the order of [`TABLE_KEYS`].
    pub fn tables(&self) -> [&VehicleTable; 5] {
        [&self.basic, &self.elevon, &self.cmq, &self.ct, &self.isp]
    }

    /// The table with `vehicle.toml` key `key` (e.g. `"aero.elevon"`).
    pub fn table(&self, key: &str) -> Option<&VehicleTable> {
        self.tables()
            .into_iter()
            .chain(self.propulsion_alpha.as_ref())
            .find(|t| t.key() == key)
    }
}

fn build_mass(ck: &Check<'_>, vf: &VehicleFile) -> Result<MassModel, VehicleError> {
    let m = &vf.mass;
    let mass_min = ck.range("mass.mass_min_lbm", m.mass_min_lbm, 0.0, 1e8, true)?;
    let mass_max = ck.range("mass.mass_max_lbm", m.mass_max_lbm, 0.0, 1e8, true)?;
    if mass_min >= mass_max {
        return Err(ck.invalid(
            "mass.mass_min_lbm",
            format!("{mass_min} must be below mass.mass_max_lbm = {mass_max}"),
        ));
    }
    let poly = |field: &str, c: &[f64]| -> Result<Polynomial, VehicleError> {
        if c.is_empty() || c.len() > 8 {
            return Err(ck.invalid(
                field,
                format!("{} coefficients given; 1 to 8 are allowed", c.len()),
            ));
        }
        if let Some((i, v)) = c.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ck.invalid(field, format!("coefficient {i} = {v} is not finite")));
        }
        Ok(Polynomial { coeffs: c.to_vec() })
    };
    let mut x_cg = poly("mass.x_cg_ft", &m.x_cg_ft)?;
    if m.x_cg_positive == XcgPositive::Forward {
        x_cg.coeffs.iter_mut().for_each(|c| *c = -*c);
    }
    let iyy = poly("mass.iyy_slugft2", &m.iyy_slugft2)?;
    // Physical check: I_yy > 0 over the stated mass range (9 samples).
    for k in 0..=8 {
        let mm = mass_min + (mass_max - mass_min) * k as f64 / 8.0;
        let (i, _) = iyy.eval(mm);
        if !(i > 0.0 && i.is_finite()) {
            return Err(ck.invalid(
                "mass.iyy_slugft2",
                format!("I_yy({mm} lbm) = {i} slug ft^2; it must be positive over [mass_min_lbm, mass_max_lbm]"),
            ));
        }
    }
    Ok(MassModel {
        x_cg_ft: x_cg,
        iyy_slugft2: iyy,
        mass_min_lbm: mass_min,
        mass_max_lbm: mass_max,
    })
}

/// The `[heating]` section (seed IV.B.2) with its defaults, range-checked.
fn build_heating(ck: &Check, vf: &VehicleFile) -> Result<crate::heating::Heating, VehicleError> {
    let Some(h) = &vf.heating else {
        return Ok(crate::heating::Heating::default());
    };
    let nose_radius_ft = ck.range("heating.nose_radius_ft", h.nose_radius_ft, 0.0, 100.0, true)?;
    let c = &h.windward_factor_per_deg;
    if c.is_empty() || c.len() > 4 {
        return Err(ck.invalid(
            "heating.windward_factor_per_deg",
            format!("{} coefficients; give 1 to 4 (c0, c1, c2, c3)", c.len()),
        ));
    }
    let mut w = [0.0; 4];
    for (i, v) in c.iter().enumerate() {
        w[i] = ck.range(
            &format!("heating.windward_factor_per_deg[{i}]"),
            *v,
            -1e3,
            1e3,
            false,
        )?;
    }
    let out = crate::heating::Heating {
        nose_radius_ft,
        windward_factor_per_deg: w,
    };
    // the factor must stay positive over the aero data's alpha range ([limits])
    let (lo, hi) = (vf.limits.alpha_min_deg, vf.limits.alpha_max_deg);
    for k in 0..=20 {
        let a = units::deg_to_rad(lo + (hi - lo) * k as f64 / 20.0);
        let (f, _) = out.windward_factor(a);
        if f.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(ck.invalid(
                "heating.windward_factor_per_deg",
                format!(
                    "the windward factor is {f} at alpha = {:.1} deg; it must be positive over limits.alpha_min_deg..alpha_max_deg = {lo}..{hi} deg",
                    units::rad_to_deg(a)
                ),
            ));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
