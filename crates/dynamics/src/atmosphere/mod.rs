//! Standard atmospheres: the exact U.S. Standard Atmosphere 1976 ([`Us76`]), the seed's
//! 1-km table with an exponential fit between nodes ([`Table1km`], Section V.B.1.a) and a
//! C2 smooth representation ([`Smooth`]) that is the default for optimization.
//!
//! Input is GEOMETRIC altitude above the reference sphere in ft; outputs are US customary
//! (degrees Rankine, psf, slug/ft^3, ft/s) with derivatives with respect to geometric altitude
//! (per ft). Because the models depend on altitude only, d/dr = d/dh (the seed's Eqs V.63,
//! V.116-V.117 use d rho/dr and d2 rho/dr2).
//!
//! Why three models: the exact Standard is piecewise in geopotential altitude and its density
//! gradient jumps by 2.6-23.5 % at the layer boundaries (11 km lies where leg 1 meets
//! Q = 1000 psf), which a gradient optimizer feels as a kink in its Jacobians; the seed itself
//! used a 1-km table with exponential interpolation, whose d rho/dh jumps at every node.
//! [`Smooth`] is a cubic spline of ln p, a and T (knots every 0.25 km to 130 km, every
//! 5 km to 1000 km) through the exact model, with `rho = gamma p / a^2`, within 1e-3 of it over 0-120 km, with continuous
//! first and second derivatives everywhere.
//!
//! ```
//! use hsv_dynamics::atmosphere::{Atmosphere, AtmosphereKind};
//! let atm = Atmosphere::new(AtmosphereKind::Us76);
//! let s = atm.eval(0.0);
//! assert!((s.pressure_psf - 2116.2166).abs() < 1e-3);
//! ```

mod smooth;
mod table1km;
mod us76;
mod us76_upper;

pub use smooth::Smooth;
pub use table1km::Table1km;
pub use us76::{LAYER_BOUNDARIES_GEOPOTENTIAL_M, Us76, geometric_from_geopotential_m};

/// Lowest geometric altitude covered by the models \[ft\] (the Standard starts at -5 km).
pub const H_MIN_FT: f64 = -5000.0 / crate::units::M_PER_FT;
/// Highest geometric altitude covered by the models \[ft\] (1000 km).
pub const H_MAX_FT: f64 = 1.0e6 / crate::units::M_PER_FT;

/// Atmospheric properties at one geometric altitude, US customary units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AtmosphereState {
    /// Kinetic temperature [deg R].
    pub temperature_r: f64,
    /// Pressure \[psf\].
    pub pressure_psf: f64,
    /// Density [slug/ft^3].
    pub density_slug_ft3: f64,
    /// Speed of sound [ft/s] (`sqrt(gamma p / rho)`, gamma = 1.4; above 86 km an extension,
    /// as the Standard defines it only below 86 km).
    pub speed_of_sound_ft_s: f64,
    /// d rho / dh [slug/ft^4].
    pub drho_dh: f64,
    /// d2 rho / dh2 [slug/ft^5].
    pub d2rho_dh2: f64,
    /// d a / dh [1/s].
    pub da_dh: f64,
    /// True when the altitude lies outside [`H_MIN_FT`, `H_MAX_FT`] (the values are then
    /// extrapolated: density exponentially, temperature and speed of sound held).
    pub out_of_range: bool,
}

impl AtmosphereState {
    /// The seven quantities (temperature, pressure, density, speed of sound, d rho/dh,
    /// d2 rho/dh2, da/dh) in the requested unit system: US customary as stored (deg R, psf,
    /// slug/ft^3, ft/s, slug/ft^4, slug/ft^5, 1/s) or SI (K, Pa, kg/m^3, m/s, kg/m^4, kg/m^5,
    /// 1/s). The one place where atmosphere outputs are converted (CLI and Python use it).
    pub fn in_units(&self, units: crate::units::UnitSystem) -> [f64; 7] {
        use crate::units::{KG_M3_PER_SLUG_FT3, M_PER_FT, PA_PER_PSF, R_PER_K, UnitSystem};
        match units {
            UnitSystem::Us => [
                self.temperature_r,
                self.pressure_psf,
                self.density_slug_ft3,
                self.speed_of_sound_ft_s,
                self.drho_dh,
                self.d2rho_dh2,
                self.da_dh,
            ],
            UnitSystem::Si => [
                self.temperature_r / R_PER_K,
                self.pressure_psf * PA_PER_PSF,
                self.density_slug_ft3 * KG_M3_PER_SLUG_FT3,
                self.speed_of_sound_ft_s * M_PER_FT,
                self.drho_dh * KG_M3_PER_SLUG_FT3 / M_PER_FT,
                self.d2rho_dh2 * KG_M3_PER_SLUG_FT3 / (M_PER_FT * M_PER_FT),
                self.da_dh,
            ],
        }
    }
}

/// Which atmosphere model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AtmosphereKind {
    /// Exact U.S. Standard Atmosphere 1976.
    Us76,
    /// The seed's 1-km table with exponential density and pressure fits between nodes.
    Table1km,
    /// C2 cubic spline of the exact model (default for optimization).
    #[default]
    Smooth,
}

impl AtmosphereKind {
    /// Parse `us76`, `table1km` or `smooth`.
    pub fn parse(s: &str) -> Option<Self> {
        match s.to_ascii_lowercase().as_str() {
            "us76" => Some(Self::Us76),
            "table1km" => Some(Self::Table1km),
            "smooth" => Some(Self::Smooth),
            _ => None,
        }
    }
    /// The name accepted by [`AtmosphereKind::parse`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Us76 => "us76",
            Self::Table1km => "table1km",
            Self::Smooth => "smooth",
        }
    }
}

/// An atmosphere model (enum dispatch: no allocation, no virtual call in the hot path).
#[derive(Debug, Clone, Copy)]
pub enum Atmosphere {
    /// Exact Standard.
    Us76(Us76),
    /// Seed's 1-km table.
    Table1km(Table1km),
    /// C2 spline.
    Smooth(Smooth),
}

impl Default for Atmosphere {
    fn default() -> Self {
        Self::new(AtmosphereKind::Smooth)
    }
}

impl Atmosphere {
    /// Build a model (the tables behind [`Table1km`] and [`Smooth`] and the upper-atmosphere
    /// number densities are computed once per process and shared).
    pub fn new(kind: AtmosphereKind) -> Self {
        match kind {
            AtmosphereKind::Us76 => Self::Us76(Us76::new()),
            AtmosphereKind::Table1km => Self::Table1km(Table1km::new()),
            AtmosphereKind::Smooth => Self::Smooth(Smooth::new()),
        }
    }
    /// Which model this is.
    pub fn kind(&self) -> AtmosphereKind {
        match self {
            Self::Us76(_) => AtmosphereKind::Us76,
            Self::Table1km(_) => AtmosphereKind::Table1km,
            Self::Smooth(_) => AtmosphereKind::Smooth,
        }
    }
    /// Properties and derivatives at geometric altitude `h_ft` \[ft\].
    ///
    /// The last evaluation of each thread is remembered (model and altitude bits): a model
    /// evaluation and the quantities derived from it at the same state (dynamic pressure,
    /// dQ/dt, the Q-hold loop, costs) ask for the same altitude several times, and the
    /// repeated calls return the stored state (the same bits: the models are pure functions
    /// of the altitude).
    #[inline]
    pub fn eval(&self, h_ft: f64) -> AtmosphereState {
        let key = (self.kind() as u8, h_ft.to_bits());
        LAST.with(|c| {
            let (kind, bits, state) = c.get();
            if (kind, bits) == key {
                return state;
            }
            let state = self.eval_uncached(h_ft);
            c.set((key.0, key.1, state));
            state
        })
    }

    /// [`Atmosphere::eval`] without the per-thread memory.
    #[inline]
    pub fn eval_uncached(&self, h_ft: f64) -> AtmosphereState {
        match self {
            Self::Us76(m) => m.eval(h_ft),
            Self::Table1km(m) => m.eval(h_ft),
            Self::Smooth(m) => m.eval(h_ft),
        }
    }
}

thread_local! {
    /// The last `(model kind, altitude bits, state)` of [`Atmosphere::eval`] on this thread
    /// (kind `u8::MAX`: none yet).
    static LAST: std::cell::Cell<(u8, u64, AtmosphereState)> = const {
        std::cell::Cell::new((
            u8::MAX,
            0,
            AtmosphereState {
                temperature_r: 0.0,
                pressure_psf: 0.0,
                density_slug_ft3: 0.0,
                speed_of_sound_ft_s: 0.0,
                drho_dh: 0.0,
                d2rho_dh2: 0.0,
                da_dh: 0.0,
                out_of_range: false,
            },
        ))
    };
}

#[cfg(test)]
mod tests;
