//! The model: planet, air, polar, rocket, switches; f, f_x, f_u, the Hamiltonian, adjoints and
//! gradient terms (see the module docs for the equations).

use hsv_tables::{Axis, Extrapolate, Real, Scheme, Table, TableError, TableOptions};
use nalgebra::{SMatrix, SVector};

use super::{Control, NU, NX, State, iu, ix};
use crate::atmosphere::{Atmosphere, AtmosphereKind};
use crate::gravity::{J2_EARTH, MU_EARTH_FT3_S2, R_EQUATOR_FT};
use crate::planet::OMEGA_EARTH_RAD_S;
use crate::units::{KG_PER_SLUG, M_PER_FT, R_PER_K, km_to_ft};

/// Ratio of specific heats used for `p_a = rho a^2 / gamma`.
const GAMMA_AIR: f64 = 1.4;

/// Errors building a [`Dickmanns`] model.
#[derive(Debug, thiserror::Error)]
pub enum DickmannsError {
    /// A table could not be built.
    #[error("dickmanns model: table `{name}`: {source}")]
    Table {
        /// Table name.
        name: String,
        /// Cause.
        #[source]
        source: Box<TableError>,
    },
    /// A table has the wrong number of axes.
    #[error("dickmanns model: table `{name}` must have 1 axis ({what}), has {axes}")]
    TableAxes {
        /// Table name.
        name: String,
        /// The expected axis.
        what: &'static str,
        /// Axes found.
        axes: usize,
    },
    /// A parameter is out of its allowed range.
    #[error("dickmanns model: `{field}` = {value} is out of range (allowed: {allowed})")]
    Range {
        /// Field name.
        field: &'static str,
        /// Value given.
        value: f64,
        /// Allowed range.
        allowed: &'static str,
    },
    /// A data file could not be parsed.
    #[error("dickmanns model: {file}: {message}")]
    Data {
        /// The file.
        file: &'static str,
        /// Parser message (with line and column).
        message: String,
    },
    /// The aligned (reduced) path was asked for with rotation or wind on.
    #[error(
        "dickmanns model: the aligned path (seed Eqs 25-29) needs rotation off and no wind (rotation = {rotation}, wind = {wind})"
    )]
    AlignedNeedsNoRotationNoWind {
        /// Rotation switch.
        rotation: bool,
        /// Whether a wind is present.
        wind: bool,
    },
}

/// A polar coefficient: constant or a 1-D table over Mach.
#[derive(Debug, Clone)]
pub enum Coefficient {
    /// Constant.
    Const(f64),
    /// 1-D table over Mach (axis `mach`).
    Mach(Table),
}

impl Coefficient {
    /// A cubic-Hermite Mach table, clamped outside its range.
    pub fn mach_table(
        name: &str,
        mach: Vec<f64>,
        values: Vec<f64>,
    ) -> Result<Self, DickmannsError> {
        Self::from_table(name, hermite_table_1d(name, "mach", mach, values)?)
    }
    /// Wrap an existing table (must have exactly one axis, Mach).
    pub fn from_table(name: &str, t: Table) -> Result<Self, DickmannsError> {
        if t.ndim() != 1 {
            return Err(DickmannsError::TableAxes {
                name: name.to_string(),
                what: "mach",
                axes: t.ndim(),
            });
        }
        Ok(Self::Mach(t))
    }
    /// Value and d/dMach (NaN when the table cannot be evaluated, e.g. at a NaN Mach).
    #[inline]
    pub fn eval(&self, mach: f64) -> (f64, f64) {
        match self {
            Self::Const(c) => (*c, 0.0),
            Self::Mach(t) => {
                let mut g = [0.0];
                match t.eval_grad(&[mach], &mut g) {
                    Ok(e) => (e.value, g[0]),
                    Err(_) => (f64::NAN, f64::NAN),
                }
            }
        }
    }
    /// Value over any scalar (num-dual checks).
    pub fn eval_generic<T: Real>(&self, mach: T) -> T {
        match self {
            Self::Const(c) => T::from(*c),
            Self::Mach(t) => t
                .eval_generic(&[mach])
                .map(|(v, _)| v)
                .unwrap_or(T::from(f64::NAN)),
        }
    }
}

/// A cubic-Hermite 1-D table over axis `axis`, clamped outside its range.
fn hermite_table_1d(
    name: &str,
    axis: &str,
    x: Vec<f64>,
    values: Vec<f64>,
) -> Result<Table, DickmannsError> {
    let axis = Axis::new(axis, x).map_err(|source| DickmannsError::Table {
        name: name.to_string(),
        source: Box::new(source),
    })?;
    let opts = TableOptions::scheme(Scheme::TensorHermite).with_extrapolate_all(Extrapolate::Clamp);
    Table::new(name, vec![axis], values, opts).map_err(|source| DickmannsError::Table {
        name: name.to_string(),
        source: Box::new(source),
    })
}

/// Drag polar `C_D = C_D0 + C_1 C_L + C_2 C_L^2 + C_3 C_L^3` (Eq 16) and `C_L,max`.
#[derive(Debug, Clone)]
pub struct Polar {
    /// C_D0, C_1, C_2, C_3.
    pub c: [Coefficient; 4],
    /// Largest lift coefficient (Table 3 bound).
    pub cl_max: Coefficient,
    /// Optional viscous-interaction increments of `C_D0 .. C_3` (added to the Mach values).
    pub viscous: Option<ViscousInteraction>,
}

/// Sutherland's law for air in US units: `mu = beta T^1.5 / (T + S)` [slug/(ft s)], `T` [deg R]
/// (`beta` = 1.458e-6 kg/(m s K^0.5) and `S` = 110.4 K converted).
/// (1 kg/(m s) = M_PER_FT / KG_PER_SLUG slug/(ft s); `T_K^1.5/(T_K + S_K) = T_R^1.5/(T_R + S_R) /
/// sqrt(1.8)`).
pub const SUTHERLAND_BETA: f64 = 1.458e-6 * M_PER_FT / KG_PER_SLUG / 1.341_640_786_499_874;
/// Sutherland's constant `S` [deg R] (110.4 K).
pub const SUTHERLAND_S_R: f64 = 110.4 * R_PER_K;
/// Gas constant of air [ft^2/(s^2 deg R)] (287.053 J/(kg K)).
pub const R_AIR_FT2_S2_R: f64 = 287.053 / (M_PER_FT * M_PER_FT * R_PER_K);

/// Viscous interaction on the polar: increments `dC_i(V'_inf)` of `C_D0, C_1, C_2, C_3`
/// tabulated over the hypersonic viscous-interaction parameter
/// `V'_inf = M sqrt(C) / sqrt(Re_L)`, `Re_L = rho V L / mu(T)`, with `mu` from Sutherland's
/// law ([`SUTHERLAND_BETA`], [`SUTHERLAND_S_R`]) and the ambient temperature from the speed of
/// sound, `T = a^2 / (gamma R)` (gamma = 1.4, [`R_AIR_FT2_S2_R`]). `C` is the Chapman-Rubesin
/// constant `rho' mu' / (rho mu)` (taken constant). State dependence (for f_x):
/// `d ln V' = d ln M + (d ln mu - d ln rho - d ln V) / 2` with
/// `d ln mu = (1.5 - T/(T + S)) 2 d ln a`.
#[derive(Debug, Clone)]
pub struct ViscousInteraction {
    /// Reference length L, ft, of the Reynolds number.
    pub length_ft: f64,
    /// Chapman-Rubesin constant C.
    pub chapman_rubesin: f64,
    /// Increments of `C_D0, C_1, C_2, C_3` over `V'_inf` (axis `v_prime`; `None`: no increment).
    pub increments: [Option<Table>; 4],
}

impl ViscousInteraction {
    /// From the reference length, the Chapman-Rubesin constant and increment tables over
    /// `V'_inf` (`(v_prime, values)` per coefficient; cubic Hermite, clamped).
    pub fn new(
        length_ft: f64,
        chapman_rubesin: f64,
        increments: [Option<(Vec<f64>, Vec<f64>)>; 4],
    ) -> Result<Self, DickmannsError> {
        if !(length_ft > 0.0 && length_ft.is_finite()) {
            return Err(DickmannsError::Range {
                field: "viscous.length_ft",
                value: length_ft,
                allowed: "0 < L < inf",
            });
        }
        if !(chapman_rubesin > 0.0 && chapman_rubesin.is_finite()) {
            return Err(DickmannsError::Range {
                field: "viscous.chapman_rubesin",
                value: chapman_rubesin,
                allowed: "0 < C < inf",
            });
        }
        const NAMES: [&str; 4] = ["viscous_dcd0", "viscous_dc1", "viscous_dc2", "viscous_dc3"];
        let mut tables: [Option<Table>; 4] = Default::default();
        for (i, inc) in increments.into_iter().enumerate() {
            if let Some((x, v)) = inc {
                tables[i] = Some(hermite_table_1d(NAMES[i], "v_prime", x, v)?);
            }
        }
        Ok(Self {
            length_ft,
            chapman_rubesin,
            increments: tables,
        })
    }

    /// Dynamic viscosity [slug/(ft s)] at temperature `t_r` [deg R] (Sutherland).
    pub fn viscosity<T: Real>(t_r: T) -> T {
        t_r.powf(1.5) * SUTHERLAND_BETA / (t_r + SUTHERLAND_S_R)
    }

    /// `V'_inf` from density [slug/ft^3], air speed [ft/s] and speed of sound [ft/s].
    pub fn parameter<T: Real>(&self, rho: T, vel: T, a: T) -> T {
        let t = a * a / (GAMMA_AIR * R_AIR_FT2_S2_R);
        let re = rho * vel * self.length_ft / Self::viscosity(t);
        vel / a * (re.recip() * self.chapman_rubesin).sqrt()
    }

    /// The increment of coefficient `i` and its derivative over `V'_inf`.
    fn increment(&self, i: usize, vp: f64) -> (f64, f64) {
        match &self.increments[i] {
            None => (0.0, 0.0),
            Some(t) => {
                let mut g = [0.0];
                match t.eval_grad(&[vp], &mut g) {
                    Ok(e) => (e.value, g[0]),
                    Err(_) => (f64::NAN, f64::NAN),
                }
            }
        }
    }

    /// The increment of coefficient `i` over any scalar.
    fn increment_generic<T: Real>(&self, i: usize, vp: T) -> T {
        match &self.increments[i] {
            None => T::from(0.0),
            Some(t) => t
                .eval_generic(&[vp])
                .map(|(v, _)| v)
                .unwrap_or(T::from(f64::NAN)),
        }
    }
}

/// Altitude-dependent horizontal wind (positive for north wind and east wind, i.e. blowing
/// from north / from east), 1-D tables over geometric altitude `h_ft`, values in ft/s.
#[derive(Debug, Clone)]
pub struct Wind {
    /// North-south component W_NS [ft/s].
    pub ns: Table,
    /// East-west component W_EW [ft/s].
    pub ew: Table,
}

impl Wind {
    /// Cubic-Hermite wind tables over altitude \[ft\], clamped outside.
    pub fn new(
        alt_ft: Vec<f64>,
        ns_ft_s: Vec<f64>,
        ew_ft_s: Vec<f64>,
    ) -> Result<Self, DickmannsError> {
        let opts =
            TableOptions::scheme(Scheme::TensorHermite).with_extrapolate_all(Extrapolate::Clamp);
        let mk = |name: &str, v: Vec<f64>| {
            let a = Axis::new("h_ft", alt_ft.clone()).map_err(|source| DickmannsError::Table {
                name: name.to_string(),
                source: Box::new(source),
            })?;
            Table::new(name, vec![a], v, opts).map_err(|source| DickmannsError::Table {
                name: name.to_string(),
                source: Box::new(source),
            })
        };
        Ok(Self {
            ns: mk("wind_ns_ft_s", ns_ft_s)?,
            ew: mk("wind_ew_ft_s", ew_ft_s)?,
        })
    }
    #[inline]
    fn eval(&self, h: f64) -> [f64; 4] {
        let mut g = [0.0];
        let mut g2 = [0.0];
        match (
            self.ns.eval_grad(&[h], &mut g),
            self.ew.eval_grad(&[h], &mut g2),
        ) {
            (Ok(a), Ok(b)) => [a.value, g[0], b.value, g2[0]],
            _ => [f64::NAN; 4],
        }
    }
    fn eval_generic<T: Real>(&self, h: T) -> (T, T) {
        let nan = T::from(f64::NAN);
        (
            self.ns.eval_generic(&[h]).map(|r| r.0).unwrap_or(nan),
            self.ew.eval_generic(&[h]).map(|r| r.0).unwrap_or(nan),
        )
    }
}

/// The atmosphere seen by the model.
#[derive(Debug, Clone, Copy)]
pub enum AirModel {
    /// One of the crate's atmospheres ([`crate::atmosphere`]).
    Standard(Atmosphere),
    /// `rho = rho0 exp(-h/H)` with a constant speed of sound (Betts' shuttle problem).
    Exponential {
        /// Sea-level density [slug/ft^3].
        rho0_slug_ft3: f64,
        /// Scale height \[ft\].
        scale_height_ft: f64,
        /// Speed of sound [ft/s] (for Mach).
        speed_of_sound_ft_s: f64,
    },
}

impl AirModel {
    /// `(rho, rho_h, rho_hh, a, a_h)` at geometric altitude h \[ft\].
    #[inline]
    pub fn eval(&self, h: f64) -> [f64; 5] {
        match self {
            Self::Standard(atm) => {
                let s = atm.eval(h);
                [
                    s.density_slug_ft3,
                    s.drho_dh,
                    s.d2rho_dh2,
                    s.speed_of_sound_ft_s,
                    s.da_dh,
                ]
            }
            Self::Exponential {
                rho0_slug_ft3,
                scale_height_ft,
                speed_of_sound_ft_s,
            } => {
                let rho = rho0_slug_ft3 * (-h / scale_height_ft).exp();
                let k = 1.0 / scale_height_ft;
                [rho, -k * rho, k * k * rho, *speed_of_sound_ft_s, 0.0]
            }
        }
    }
}

/// The planet's shape: `h = r - R_0 + a_2 Lambda^2 + a_3 |Lambda|^3` (Eq 18).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shape {
    /// Equivalent spherical radius R_0 \[ft\].
    pub r0_ft: f64,
    /// a_2 [ft/rad^2].
    pub a2_ft: f64,
    /// a_3 [ft/rad^3].
    pub a3_ft: f64,
}

impl Shape {
    /// The cubic with zero slope at 0 and pi/2 and `dR(pi/2) = pole_minus_equator_ft`.
    pub fn cubic(r0_ft: f64, pole_minus_equator_ft: f64) -> Self {
        let l = std::f64::consts::FRAC_PI_2;
        Self {
            r0_ft,
            a2_ft: 3.0 * pole_minus_equator_ft / (l * l),
            a3_ft: -2.0 * pole_minus_equator_ft / (l * l * l),
        }
    }
    /// The seed's Earth: R_0 = 6371.2 km, 21 km pole-equator difference.
    pub fn earth() -> Self {
        Self::cubic(km_to_ft(6371.2), km_to_ft(21.0))
    }
    /// `(dR, dR/dLambda)`.
    #[inline]
    pub fn delta(&self, lat: f64) -> (f64, f64) {
        let al = lat.abs();
        (
            self.a2_ft * lat * lat + self.a3_ft * al * al * al,
            2.0 * self.a2_ft * lat + 3.0 * self.a3_ft * lat * al,
        )
    }
}

/// Rocket: `T = b U_e - p_a A_e` (Eq 19), `b_min <= b <= b_max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rocket {
    /// Exit velocity U_e [ft/s].
    pub exit_velocity_ft_s: f64,
    /// Total exit area A_e [ft^2].
    pub exit_area_ft2: f64,
    /// Smallest mass flow [slug/s].
    pub b_min_slug_s: f64,
    /// Largest mass flow [slug/s].
    pub b_max_slug_s: f64,
}

/// The logical switches of the seed's Tables 4-5 that select terms of the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Switches {
    /// Oblate shape in the altitude (Eq 18).
    pub oblateness: bool,
    /// J2 in the vertical gravity.
    pub j2: bool,
    /// Planet rotation in the air-relative velocity (and in theta_dot).
    pub rotation: bool,
    /// Atmospheric terms (aerodynamic forces, back pressure); off e.g. above 100 km.
    pub atmosphere: bool,
    /// Thrust terms.
    pub thrust: bool,
    /// The reduced path for aligned inertial and aerodynamic velocity (Eqs 25-29).
    pub aligned: bool,
}

impl Default for Switches {
    /// Everything on, general path.
    fn default() -> Self {
        Self {
            oblateness: true,
            j2: true,
            rotation: true,
            atmosphere: true,
            thrust: true,
            aligned: false,
        }
    }
}

/// The Dickmanns model.
#[derive(Debug, Clone)]
pub struct Dickmanns {
    /// Gravitational parameter [ft^3/s^2].
    pub mu_ft3_s2: f64,
    /// J2 [-] (used when [`Switches::j2`]); the vertical gravity uses J = 1.5 J2.
    pub j2: f64,
    /// Radius the J2 refers to \[ft\].
    pub r_j2_ft: f64,
    /// Rotation rate [rad/s] (used when [`Switches::rotation`]).
    pub omega_rad_s: f64,
    /// Shape (R_0 always; the polynomial when [`Switches::oblateness`]).
    pub shape: Shape,
    /// Atmosphere.
    pub air: AirModel,
    /// Drag polar.
    pub polar: Polar,
    /// Winds (none: calm air).
    pub wind: Option<Wind>,
    /// Rocket.
    pub rocket: Rocket,
    /// Aerodynamic reference area S [ft^2].
    pub s_ref_ft2: f64,
    /// Term switches.
    pub switches: Switches,
}

/// f, f_x, f_u at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eval {
    /// State rates.
    pub f: State,
    /// df/dx.
    pub fx: SMatrix<f64, NX, NX>,
    /// df/du (the seed's G, Eq 72).
    pub fu: SMatrix<f64, NX, NU>,
}

/// The Hamiltonian split into inertial, thrust and atmospheric parts (Eqs 20-24).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hamiltonian {
    /// Inertial part H_I (Eq 21).
    pub inertial: f64,
    /// Thrust part H_T including `-lambda_m b` (Eq 22).
    pub thrust: f64,
    /// Atmospheric part H_A (Eq 23).
    pub atmospheric: f64,
}

impl Hamiltonian {
    /// H = H_I + H_T + H_A.
    pub fn total(&self) -> f64 {
        self.inertial + self.thrust + self.atmospheric
    }
}

/// Gradient-method terms (Eqs 72-74).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradientTerms {
    /// G = f_u.
    pub g: SMatrix<f64, NX, NU>,
    /// H_u.
    pub hu: SVector<f64, NU>,
    /// H_uu.
    pub huu: SMatrix<f64, NU, NU>,
}

type G5 = [f64; 5];

/// State-only aerodynamic quantities with gradients over `(U, chi, r, r_dot, Lambda)`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kin {
    pub k: f64,
    pub gk: G5,
    pub v: [f64; 3],
    pub gv: [G5; 3],
    pub vel: f64,
    pub gvel: G5,
    /// V^2 e_1 and its gradient.
    pub a: [f64; 3],
    pub ga: [G5; 3],
    /// V^2 e_2 and its gradient.
    pub b: [f64; 3],
    pub gb: [G5; 3],
    pub c: [f64; 4],
    pub gc: [G5; 4],
    pub cl_max: f64,
}

/// Thrust magnitude and its gradient over the 5 active states.
#[inline]
fn scale(a: f64, g: &G5) -> G5 {
    [a * g[0], a * g[1], a * g[2], a * g[3], a * g[4]]
}
#[inline]
fn axpy(out: &mut G5, a: f64, g: &G5) {
    for j in 0..5 {
        out[j] += a * g[j];
    }
}

impl Dickmanns {
    /// Check ranges and switch consistency.
    pub fn validate(&self) -> Result<(), DickmannsError> {
        let pos = |field, value: f64| {
            if value > 0.0 && value.is_finite() {
                Ok(())
            } else {
                Err(DickmannsError::Range {
                    field,
                    value,
                    allowed: "> 0, finite",
                })
            }
        };
        pos("mu_ft3_s2", self.mu_ft3_s2)?;
        pos("r0_ft", self.shape.r0_ft)?;
        pos("s_ref_ft2", self.s_ref_ft2)?;
        if self.rocket.b_min_slug_s > self.rocket.b_max_slug_s || self.rocket.b_min_slug_s < 0.0 {
            return Err(DickmannsError::Range {
                field: "b_min_slug_s",
                value: self.rocket.b_min_slug_s,
                allowed: "0 <= b_min <= b_max",
            });
        }
        if self.switches.aligned && (self.switches.rotation || self.wind.is_some()) {
            return Err(DickmannsError::AlignedNeedsNoRotationNoWind {
                rotation: self.switches.rotation,
                wind: self.wind.is_some(),
            });
        }
        Ok(())
    }

    /// An example lifting vehicle (Shuttle-like area and polar over Mach, a rocket, a wind
    /// profile), on the seed's planet with every switch on. For tests, docs and benches.
    pub fn example_vehicle() -> Self {
        let mach = vec![0.5, 2.0, 5.0, 10.0, 20.0, 30.0];
        let tab = |n: &str, v: Vec<f64>| {
            Coefficient::mach_table(n, mach.clone(), v).expect("static example table")
        };
        let polar = Polar {
            c: [
                tab("cd0", vec![0.04, 0.09, 0.07, 0.06, 0.055, 0.055]),
                tab("c1", vec![0.0, -0.02, -0.03, -0.04, -0.05, -0.05]),
                tab("c2", vec![0.5, 0.8, 1.0, 1.1, 1.2, 1.2]),
                tab("c3", vec![0.0, 0.05, 0.1, 0.12, 0.15, 0.15]),
            ],
            cl_max: tab("cl_max", vec![1.0, 0.9, 0.8, 0.75, 0.7, 0.7]),
            viscous: None,
        };
        let alt: Vec<f64> = (0..=10).map(|i| km_to_ft(10.0 * i as f64)).collect();
        let ns: Vec<f64> = (0..=10).map(|i| 30.0 * (0.6 * i as f64).sin()).collect();
        let ew: Vec<f64> = (0..=10)
            .map(|i| 80.0 * (-(i as f64 - 1.2).powi(2) / 3.0).exp() - 10.0)
            .collect();
        Self {
            mu_ft3_s2: MU_EARTH_FT3_S2,
            j2: J2_EARTH,
            r_j2_ft: R_EQUATOR_FT,
            omega_rad_s: OMEGA_EARTH_RAD_S,
            shape: Shape::earth(),
            air: AirModel::Standard(Atmosphere::new(AtmosphereKind::Smooth)),
            polar,
            wind: Some(Wind::new(alt, ns, ew).expect("static example wind")),
            rocket: Rocket {
                exit_velocity_ft_s: 14_000.0,
                exit_area_ft2: 30.0,
                b_min_slug_s: 0.0,
                b_max_slug_s: 40.0,
            },
            s_ref_ft2: 2690.0,
            switches: Switches::default(),
        }
    }

    /// Altitude above the reference surface and dh/dLambda (Eq 18).
    #[inline]
    pub fn altitude(&self, r: f64, lat: f64) -> (f64, f64) {
        if self.switches.oblateness {
            let (d, dd) = self.shape.delta(lat);
            (r - self.shape.r0_ft + d, dd)
        } else {
            (r - self.shape.r0_ft, 0.0)
        }
    }

    /// Vertical gravity g(r, Lambda) and its partials `(g, g_r, g_Lambda)`.
    #[inline]
    pub fn gravity(&self, r: f64, lat: f64) -> (f64, f64, f64) {
        let mu = self.mu_ft3_s2;
        let r2 = r * r;
        let mut g = mu / r2;
        let mut g_r = -2.0 * mu / (r2 * r);
        let mut g_l = 0.0;
        if self.switches.j2 {
            let jj = 1.5 * self.j2 * self.r_j2_ft * self.r_j2_ft;
            let (s, c) = lat.sin_cos();
            let p2 = 3.0 * s * s - 1.0;
            let r4 = r2 * r2;
            g -= mu * jj * p2 / r4;
            g_r += 4.0 * mu * jj * p2 / (r4 * r);
            g_l = -6.0 * mu * jj * s * c / r4;
        }
        (g, g_r, g_l)
    }

    #[inline]
    fn omega(&self) -> f64 {
        if self.switches.rotation {
            self.omega_rad_s
        } else {
            0.0
        }
    }

    /// Ambient pressure and its gradient (zero with the atmosphere off).
    #[inline]
    fn pressure(&self, x: &State) -> (f64, G5) {
        if !self.switches.atmosphere {
            return (0.0, [0.0; 5]);
        }
        let (h, h_l) = self.altitude(x[ix::R], x[ix::LAT]);
        let [rho, rho_h, _, a, a_h] = self.air.eval(h);
        let p = rho * a * a / GAMMA_AIR;
        let p_h = (rho_h * a * a + 2.0 * rho * a * a_h) / GAMMA_AIR;
        (p, [0.0, 0.0, p_h, 0.0, p_h * h_l])
    }

    /// Density [slug/ft^3] and air speed V [ft/s] (Eq 5).
    pub fn density_and_air_speed(&self, x: &State) -> (f64, f64) {
        let kn = self.kin(x);
        (kn.k / (0.5 * self.s_ref_ft2), kn.vel)
    }

    /// Gradients of density and air speed over `(U, chi, r, r_dot, Lambda)`.
    pub fn density_and_air_speed_gradient(&self, x: &State) -> ([f64; 5], [f64; 5]) {
        let kn = self.kin(x);
        (scale(1.0 / (0.5 * self.s_ref_ft2), &kn.gk), kn.gvel)
    }

    /// Density and air speed over any scalar (the generic transcription; for checks).
    pub fn density_and_air_speed_generic<T: Real>(&self, x: &[T; NX]) -> (T, T) {
        let [uu, chi, r, rd, lat, _, _] = *x;
        let h = if self.switches.oblateness {
            let al = lat.abs();
            r - self.shape.r0_ft + lat * lat * self.shape.a2_ft + al * al * al * self.shape.a3_ft
        } else {
            r - self.shape.r0_ft
        };
        let [rho0, rho_h, _, _, _] = self.air.eval(h.re());
        let rho = (h - T::from(h.re())) * rho_h + rho0;
        if self.switches.aligned {
            return (rho, (uu * uu + rd * rd).sqrt());
        }
        let (wns, wew) = match &self.wind {
            Some(wind) => wind.eval_generic(h),
            None => (T::from(0.0), T::from(0.0)),
        };
        let vns = uu * chi.cos() + wns;
        let vew = uu * chi.sin() + wew - r * lat.cos() * self.omega();
        (rho, (vns * vns + vew * vew + rd * rd).sqrt())
    }

    /// The viscous-interaction parameter `V'_inf` at a state ([`ViscousInteraction`];
    /// `None` without viscous interaction or without air).
    pub fn viscous_parameter(&self, x: &State) -> Option<f64> {
        let vi = self.polar.viscous.as_ref()?;
        let (h, _) = self.altitude(x[ix::R], x[ix::LAT]);
        let [rho, _, _, a, _] = self.air.eval(h);
        let vel = self.kin(x).vel;
        (rho > 0.0).then(|| vi.parameter(rho, vel, a))
    }

    /// Ambient pressure `p_a = rho a^2 / 1.4` \[psf\] (0 with the atmosphere off).
    pub fn ambient_pressure(&self, x: &State) -> f64 {
        self.pressure(x).0
    }

    /// The state-only aerodynamic quantities (general or aligned path).
    pub(crate) fn kin(&self, x: &State) -> Kin {
        let (u, chi, r, rd, lat) = (x[ix::U], x[ix::CHI], x[ix::R], x[ix::RDOT], x[ix::LAT]);
        let (h, h_l) = self.altitude(r, lat);
        let [rho, rho_h, _, a, a_h] = self.air.eval(h);
        let half_s = 0.5 * self.s_ref_ft2;
        let k = half_s * rho;
        let gk = [0.0, 0.0, half_s * rho_h, 0.0, half_s * rho_h * h_l];
        let ga = [0.0, 0.0, a_h, 0.0, a_h * h_l];
        let (v, gv, vel, gvel, av, gav, bv, gbv);
        if self.switches.aligned {
            // Eqs 25-29: v_a = (U, 0, r_dot), V_i = sqrt(U^2 + r_dot^2).
            vel = (u * u + rd * rd).sqrt();
            v = [u, 0.0, rd];
            gv = [
                [1.0, 0.0, 0.0, 0.0, 0.0],
                [0.0; 5],
                [0.0, 0.0, 0.0, 1.0, 0.0],
            ];
            gvel = [u / vel, 0.0, 0.0, rd / vel, 0.0];
            av = [-rd * vel, 0.0, u * vel];
            gav = [
                [-rd * gvel[0], 0.0, 0.0, -vel - rd * gvel[3], 0.0],
                [0.0; 5],
                [vel + u * gvel[0], 0.0, 0.0, u * gvel[3], 0.0],
            ];
            bv = [0.0, vel * vel, 0.0];
            gbv = [[0.0; 5], scale(2.0 * vel, &gvel), [0.0; 5]];
        } else {
            let (sc, cc) = chi.sin_cos();
            let (sl, cl) = lat.sin_cos();
            let w = self.omega();
            let [wn, wn_h, we0, we_h] = match &self.wind {
                Some(wind) => wind.eval(h),
                None => [0.0; 4],
            };
            let we = we0 - r * w * cl;
            let g_wn = [0.0, 0.0, wn_h, 0.0, wn_h * h_l];
            let g_we = [0.0, 0.0, we_h - w * cl, 0.0, we_h * h_l + r * w * sl];
            let v1 = u + wn * cc + we * sc;
            let v2 = we * cc - wn * sc;
            let g1 = [
                1.0,
                v2,
                g_wn[2] * cc + g_we[2] * sc,
                0.0,
                g_wn[4] * cc + g_we[4] * sc,
            ];
            let g2 = [
                0.0,
                -(v1 - u),
                g_we[2] * cc - g_wn[2] * sc,
                0.0,
                g_we[4] * cc - g_wn[4] * sc,
            ];
            let g3 = [0.0, 0.0, 0.0, 1.0, 0.0];
            v = [v1, v2, rd];
            gv = [g1, g2, g3];
            let vah = (v1 * v1 + v2 * v2).sqrt();
            vel = (vah * vah + rd * rd).sqrt();
            let mut gvah = [0.0; 5];
            let mut gvel_ = [0.0; 5];
            for j in 0..5 {
                gvah[j] = (v1 * g1[j] + v2 * g2[j]) / vah;
                gvel_[j] = (v1 * g1[j] + v2 * g2[j] + rd * g3[j]) / vel;
            }
            gvel = gvel_;
            let s = vel / vah;
            let mut gs = [0.0; 5];
            for j in 0..5 {
                gs[j] = gvel[j] / vah - vel * gvah[j] / (vah * vah);
            }
            av = [-rd * v1 * s, -rd * v2 * s, vah * vel];
            bv = [-v2 * vel * s, v1 * vel * s, 0.0];
            let mut ga_ = [[0.0; 5]; 3];
            let mut gb_ = [[0.0; 5]; 3];
            for j in 0..5 {
                ga_[0][j] = -(g3[j] * v1 * s + rd * g1[j] * s + rd * v1 * gs[j]);
                ga_[1][j] = -(g3[j] * v2 * s + rd * g2[j] * s + rd * v2 * gs[j]);
                ga_[2][j] = gvah[j] * vel + vah * gvel[j];
                gb_[0][j] = -(g2[j] * vel * s + v2 * gvel[j] * s + v2 * vel * gs[j]);
                gb_[1][j] = g1[j] * vel * s + v1 * gvel[j] * s + v1 * vel * gs[j];
            }
            gav = ga_;
            gbv = gb_;
        }
        let mach = vel / a;
        let mut gmach = [0.0; 5];
        for j in 0..5 {
            gmach[j] = gvel[j] / a - vel * ga[j] / (a * a);
        }
        let mut c = [0.0; 4];
        let mut gc = [[0.0; 5]; 4];
        for i in 0..4 {
            let (ci, dci) = self.polar.c[i].eval(mach);
            c[i] = ci;
            gc[i] = scale(dci, &gmach);
        }
        if let Some(vi) = &self.polar.viscous
            && rho > 0.0
        {
            // V'_inf and d ln V'/dx (ViscousInteraction docs)
            let vp = vi.parameter(rho, vel, a);
            let t = a * a / (GAMMA_AIR * R_AIR_FT2_S2_R);
            let dlnmu_dlna = 2.0 * (1.5 - t / (t + SUTHERLAND_S_R));
            let mut gvp = [0.0; 5];
            for j in 0..5 {
                gvp[j] = vp
                    * (gmach[j] / mach
                        + 0.5 * (dlnmu_dlna * ga[j] / a - gk[j] / k - gvel[j] / vel));
            }
            for i in 0..4 {
                let (di, ddi) = vi.increment(i, vp);
                c[i] += di;
                axpy(&mut gc[i], ddi, &gvp);
            }
        }
        Kin {
            k,
            gk,
            v,
            gv,
            vel,
            gvel,
            a: av,
            ga: gav,
            b: bv,
            gb: gbv,
            c,
            gc,
            cl_max: self.polar.cl_max.eval(mach).0,
        }
    }

    /// f, f_x and f_u (analytic; Eqs 9-15 and the appendix partials).
    pub fn eval(&self, x: &State, u: &Control) -> Eval {
        let (uu, chi, r, rd, lat, m) = (
            x[ix::U],
            x[ix::CHI],
            x[ix::R],
            x[ix::RDOT],
            x[ix::LAT],
            x[ix::M],
        );
        let mut f = State::zeros();
        let mut fx = SMatrix::<f64, NX, NX>::zeros();
        let mut fu = SMatrix::<f64, NX, NU>::zeros();
        let (sc, cc) = chi.sin_cos();
        let (sl, cl) = lat.sin_cos();
        let tl = sl / cl;
        let ir = 1.0 / r;
        // Inertial terms (single underlining in the seed).
        f[0] = -uu * rd * ir;
        fx[(0, 0)] = -rd * ir;
        fx[(0, 2)] = uu * rd * ir * ir;
        fx[(0, 3)] = -uu * ir;
        f[1] = uu * sc * tl * ir;
        fx[(1, 0)] = sc * tl * ir;
        fx[(1, 1)] = uu * cc * tl * ir;
        fx[(1, 2)] = -f[1] * ir;
        fx[(1, 4)] = uu * sc * ir / (cl * cl);
        f[2] = rd;
        fx[(2, 3)] = 1.0;
        let (g, g_r, g_l) = self.gravity(r, lat);
        f[3] = uu * uu * ir - g;
        fx[(3, 0)] = 2.0 * uu * ir;
        fx[(3, 2)] = -uu * uu * ir * ir - g_r;
        fx[(3, 4)] = -g_l;
        f[4] = uu * cc * ir;
        fx[(4, 0)] = cc * ir;
        fx[(4, 1)] = -uu * sc * ir;
        fx[(4, 2)] = -f[4] * ir;
        if self.switches.thrust {
            f[5] = -u[iu::B];
            fu[(5, iu::B)] = -1.0;
        }
        let icl = 1.0 / cl;
        f[6] = uu * sc * ir * icl - self.omega();
        fx[(6, 0)] = sc * ir * icl;
        fx[(6, 1)] = uu * cc * ir * icl;
        fx[(6, 2)] = -uu * sc * ir * ir * icl;
        fx[(6, 4)] = uu * sc * ir * icl * tl;

        // Forces in (x along U, y right, z up) with gradients.
        let mut force = [0.0; 3];
        let mut gf = [[0.0; 5]; 3];
        let mut fuf = [[0.0; NU]; 3];
        if self.switches.thrust {
            let (p, gp) = self.pressure(x);
            let re = &self.rocket;
            let t = u[iu::B] * re.exit_velocity_ft_s - p * re.exit_area_ft2;
            let gt = scale(-re.exit_area_ft2, &gp);
            let (ss, cs) = u[iu::SIGMA].sin_cos();
            let (se, ce) = u[iu::EPS].sin_cos();
            let dir = [ce * cs, se, ce * ss];
            let d_sig = [-ce * ss, 0.0, ce * cs];
            let d_eps = [-se * cs, ce, -se * ss];
            for i in 0..3 {
                force[i] += t * dir[i];
                axpy(&mut gf[i], dir[i], &gt);
                fuf[i][iu::SIGMA] += t * d_sig[i];
                fuf[i][iu::EPS] += t * d_eps[i];
                fuf[i][iu::B] += re.exit_velocity_ft_s * dir[i];
            }
        }
        if self.switches.atmosphere {
            let kn = self.kin(x);
            let cl_ = u[iu::CL];
            let (sm, cm) = u[iu::MU].sin_cos();
            let [c0, c1, c2, c3] = kn.c;
            let cd = c0 + cl_ * (c1 + cl_ * (c2 + cl_ * c3));
            let cd_cl = c1 + cl_ * (2.0 * c2 + 3.0 * c3 * cl_);
            let mut gcd = kn.gc[0];
            axpy(&mut gcd, cl_, &kn.gc[1]);
            axpy(&mut gcd, cl_ * cl_, &kn.gc[2]);
            axpy(&mut gcd, cl_ * cl_ * cl_, &kn.gc[3]);
            let k = kn.k;
            let vel = kn.vel;
            for i in 0..3 {
                let li = cm * kn.a[i] + sm * kn.b[i];
                let inner = -cd * vel * kn.v[i] + cl_ * li;
                force[i] += k * inner;
                for j in 0..5 {
                    let gl = cm * kn.ga[i][j] + sm * kn.gb[i][j];
                    gf[i][j] += kn.gk[j] * inner
                        + k * (-(gcd[j] * vel * kn.v[i]
                            + cd * kn.gvel[j] * kn.v[i]
                            + cd * vel * kn.gv[i][j])
                            + cl_ * gl);
                }
                fuf[i][iu::CL] += k * (-cd_cl * vel * kn.v[i] + li);
                fuf[i][iu::MU] += k * cl_ * (-sm * kn.a[i] + cm * kn.b[i]);
            }
        }
        // Distribute: U_dot += F_x/m, chi_dot += F_y/(m U), r_ddot += F_z/m.
        let im = 1.0 / m;
        let rows = [(0usize, im), (1, im / uu), (3, im)];
        for (i, &(row, w)) in rows.iter().enumerate() {
            f[row] += w * force[i];
            for j in 0..5 {
                fx[(row, j)] += w * gf[i][j];
            }
            fx[(row, ix::M)] -= w * im * force[i];
            for kk in 0..NU {
                fu[(row, kk)] += w * fuf[i][kk];
            }
        }
        fx[(1, 0)] -= im / (uu * uu) * force[1];
        Eval { f, fx, fu }
    }

    /// The adjoint right-hand side `lambda_dot = -(dH/dx)^T = -f_x^T lambda` (Eqs 42-69), with
    /// the state rates.
    pub fn state_adjoint_rhs(&self, x: &State, u: &Control, lambda: &State) -> (State, State) {
        let e = self.eval(x, u);
        (e.f, -(e.fx.tr_mul(lambda)))
    }

    /// The adjoint right-hand side alone.
    pub fn adjoint_rhs(&self, x: &State, u: &Control, lambda: &State) -> State {
        self.state_adjoint_rhs(x, u, lambda).1
    }

    /// The Hamiltonian split (Eqs 20-24).
    pub fn hamiltonian(&self, x: &State, u: &Control, lambda: &State) -> Hamiltonian {
        let xs: [f64; NX] = (*x).into();
        let us: [f64; NU] = (*u).into();
        let h = |thrust: bool, atm: bool| {
            let f = self.rhs_terms(&xs, &us, thrust, atm);
            (0..NX).map(|i| f[i] * lambda[i]).sum::<f64>()
        };
        let hi = h(false, false);
        let ht = if self.switches.thrust {
            h(true, false) - hi
        } else {
            0.0
        };
        let ha = if self.switches.atmosphere {
            h(false, true) - hi
        } else {
            0.0
        };
        // H_T holds the -lambda_m b term of m_dot (Eq 22): m_dot = -b only with thrust on.
        Hamiltonian {
            inertial: hi,
            thrust: ht,
            atmospheric: ha,
        }
    }

    /// The state rates f (f64 path of the generic equations).
    pub fn rhs(&self, x: &State, u: &Control) -> State {
        let xs: [f64; NX] = (*x).into();
        let us: [f64; NU] = (*u).into();
        State::from(self.rhs_generic(&xs, &us))
    }

    /// The state equations (Eqs 1-19) over any scalar: an independent transcription in the
    /// seed's angle form (gamma_a, dchi_a, the l and n vectors of Eq 8), used as the reference
    /// for num-dual checks. The atmosphere is lifted to the scalar to first order (exact first
    /// derivatives); tables are evaluated with the scalar.
    pub fn rhs_generic<T: Real>(&self, x: &[T; NX], u: &[T; NU]) -> [T; NX] {
        self.rhs_terms(x, u, self.switches.thrust, self.switches.atmosphere)
    }

    fn rhs_terms<T: Real>(&self, x: &[T; NX], u: &[T; NU], thrust: bool, atm: bool) -> [T; NX] {
        let [uu, chi, r, rd, lat, m, _] = *x;
        let [cl_, mu, sig, eps, b] = *u;
        let (sc, cc) = (chi.sin(), chi.cos());
        let (sl, cl) = (lat.sin(), lat.cos());
        let mut g = r.powi(2).recip() * self.mu_ft3_s2;
        if self.switches.j2 {
            let a_r = r.recip() * self.r_j2_ft;
            g *= T::from(1.0) - a_r * a_r * (1.5 * self.j2) * (sl * sl * 3.0 - 1.0);
        }
        let w = self.omega();
        let mut f = [
            -uu * rd / r,
            uu * sc * sl / (cl * r),
            rd,
            uu * uu / r - g,
            uu * cc / r,
            if thrust { -b } else { T::from(0.0) },
            uu * sc / (r * cl) - w,
        ];
        let h = if self.switches.oblateness {
            let al = lat.abs();
            r - self.shape.r0_ft + lat * lat * self.shape.a2_ft + al * al * al * self.shape.a3_ft
        } else {
            r - self.shape.r0_ft
        };
        let dh = h - T::from(h.re());
        let [rho0, rho_h, _, a0, a_h] = self.air.eval(h.re());
        let rho = dh * rho_h + rho0;
        let a = dh * a_h + a0;
        let mut fx = T::from(0.0);
        let mut fy = T::from(0.0);
        let mut fz = T::from(0.0);
        if thrust {
            let pa = if self.switches.atmosphere {
                rho * a * a / GAMMA_AIR
            } else {
                T::from(0.0)
            };
            let t = b * self.rocket.exit_velocity_ft_s - pa * self.rocket.exit_area_ft2;
            fx += t * eps.cos() * sig.cos();
            fy += t * eps.sin();
            fz += t * eps.cos() * sig.sin();
        }
        if atm {
            let (wns, wew) = match &self.wind {
                Some(wind) => wind.eval_generic(h),
                None => (T::from(0.0), T::from(0.0)),
            };
            let vns = uu * cc + wns;
            let vew = uu * sc + wew - r * cl * w;
            let vah = (vns * vns + vew * vew).sqrt();
            let vel = (vah * vah + rd * rd).sqrt();
            let (sg, cg) = (rd / vel, vah / vel);
            let (sdx, cdx) = ((vew * cc - vns * sc) / vah, (vew * sc + vns * cc) / vah);
            let mach = vel / a;
            let mut c: [T; 4] = std::array::from_fn(|i| self.polar.c[i].eval_generic(mach));
            if let Some(vi) = &self.polar.viscous
                && rho.re() > 0.0
            {
                let vp = vi.parameter(rho, vel, a);
                for (i, ci) in c.iter_mut().enumerate() {
                    *ci += vi.increment_generic(i, vp);
                }
            }
            let cd = c[0] + cl_ * c[1] + cl_ * cl_ * c[2] + cl_ * cl_ * cl_ * c[3];
            let qs = rho * vel * vel * (0.5 * self.s_ref_ft2);
            let (smu, cmu) = (mu.sin(), mu.cos());
            // Eq 8: l = (cos g cos dchi, cos g sin dchi, -sin g); n1, n2, n3.
            let l = [cg * cdx, cg * sdx, -sg];
            let n = [
                cmu * sg * cdx + smu * sdx,
                cmu * sg * sdx - smu * cdx,
                cmu * cg,
            ];
            // x, y as the seed's Eq 9; z up: the seed's z is down (l3 = -sin g), hence the sign.
            fx -= qs * (cd * l[0] + cl_ * n[0]);
            fy -= qs * (cd * l[1] + cl_ * n[1]);
            fz += qs * (cd * l[2] + cl_ * n[2]);
        }
        f[0] += fx / m;
        f[1] += fy / (m * uu);
        f[3] += fz / m;
        f
    }

    /// `H = lambda . f` over any scalar (the reference for the adjoint checks).
    pub fn hamiltonian_generic<T: Real>(&self, x: &[T; NX], u: &[T; NU], lambda: &[f64; NX]) -> T {
        let f = self.rhs_generic(x, u);
        let mut h = T::from(0.0);
        for i in 0..NX {
            h += f[i] * lambda[i];
        }
        h
    }

    /// The gradient-method terms G = f_u, H_u = lambda^T f_u and H_uu (Eqs 72-74), analytic.
    pub fn gradient_terms(&self, x: &State, u: &Control, lambda: &State) -> GradientTerms {
        let e = self.eval(x, u);
        let hu = e.fu.tr_mul(lambda);
        let m = x[ix::M];
        let p = [
            lambda[ix::U] / m,
            lambda[ix::CHI] / (m * x[ix::U]),
            lambda[ix::RDOT] / m,
        ];
        let dot = |v: [f64; 3]| p[0] * v[0] + p[1] * v[1] + p[2] * v[2];
        let mut huu = SMatrix::<f64, NU, NU>::zeros();
        if self.switches.thrust {
            let (pa, _) = self.pressure(x);
            let re = &self.rocket;
            let t = u[iu::B] * re.exit_velocity_ft_s - pa * re.exit_area_ft2;
            let (ss, cs) = u[iu::SIGMA].sin_cos();
            let (se, ce) = u[iu::EPS].sin_cos();
            let ue = re.exit_velocity_ft_s;
            let dir = [ce * cs, se, ce * ss];
            huu[(iu::SIGMA, iu::SIGMA)] = t * dot([-ce * cs, 0.0, -ce * ss]);
            let se_ = t * dot([se * ss, 0.0, -se * cs]);
            huu[(iu::SIGMA, iu::EPS)] = se_;
            huu[(iu::EPS, iu::SIGMA)] = se_;
            huu[(iu::EPS, iu::EPS)] = -t * dot(dir);
            let bs = ue * dot([-ce * ss, 0.0, ce * cs]);
            let be = ue * dot([-se * cs, ce, -se * ss]);
            huu[(iu::B, iu::SIGMA)] = bs;
            huu[(iu::SIGMA, iu::B)] = bs;
            huu[(iu::B, iu::EPS)] = be;
            huu[(iu::EPS, iu::B)] = be;
        }
        if self.switches.atmosphere {
            let kn = self.kin(x);
            let cl_ = u[iu::CL];
            let (sm, cm) = u[iu::MU].sin_cos();
            let [_, _, c2, c3] = kn.c;
            let cd_clcl = 2.0 * c2 + 6.0 * c3 * cl_;
            let pa = dot(kn.a);
            let pb = dot(kn.b);
            huu[(iu::CL, iu::CL)] = -kn.k * cd_clcl * kn.vel * dot(kn.v);
            let cm_ = kn.k * (-sm * pa + cm * pb);
            huu[(iu::CL, iu::MU)] = cm_;
            huu[(iu::MU, iu::CL)] = cm_;
            huu[(iu::MU, iu::MU)] = -kn.k * cl_ * (cm * pa + sm * pb);
        }
        GradientTerms { g: e.fu, hu, huu }
    }
}
