//! The ONE unit-conversion module of hsv: SI <-> US customary.
//!
//! `hsv-dynamics` works internally in US customary units (ft, s, slug, lbf, rad,
//! degrees Rankine); every other unit that enters or leaves the crate goes through
//! the constants and functions here. All factors are exact by definition (the
//! international foot 0.3048 m, the avoirdupois pound 0.45359237 kg, standard
//! gravity 9.80665 m/s^2) or derived from them in double precision.
//!
//! ```
//! use hsv_dynamics::units;
//! assert_eq!(units::m_to_ft(0.3048), 1.0);
//! assert!((units::lbm_to_slug(32.174_048_556_430_45) - 1.0).abs() < 1e-15);
//! ```

/// Metres per international foot (exact).
pub const M_PER_FT: f64 = 0.3048;
/// Feet per metre.
pub const FT_PER_M: f64 = 1.0 / M_PER_FT;
/// Kilograms per avoirdupois pound mass (exact).
pub const KG_PER_LBM: f64 = 0.453_592_37;
/// Standard gravity g0 [m/s^2] (exact, the 1976 Standard's and the pound-force's).
pub const G0_M_S2: f64 = 9.806_65;
/// Standard gravity g0 [ft/s^2] = 9.80665 / 0.3048: also the number of pounds mass
/// per slug (the seed's `G_0`, "approx. 32.2").
pub const G0_FT_S2: f64 = G0_M_S2 / M_PER_FT;
/// Newtons per pound force: 1 lbf = 1 lbm x g0.
pub const N_PER_LBF: f64 = KG_PER_LBM * G0_M_S2;
/// Kilograms per slug: 1 slug = 1 lbf s^2 / ft.
pub const KG_PER_SLUG: f64 = N_PER_LBF / M_PER_FT;
/// Pascals per pound force per square foot.
pub const PA_PER_PSF: f64 = N_PER_LBF / (M_PER_FT * M_PER_FT);
/// kg/m^3 per slug/ft^3.
pub const KG_M3_PER_SLUG_FT3: f64 = KG_PER_SLUG / (M_PER_FT * M_PER_FT * M_PER_FT);
/// Degrees Rankine per kelvin (exact).
pub const R_PER_K: f64 = 1.8;
/// Radians per degree.
pub const RAD_PER_DEG: f64 = std::f64::consts::PI / 180.0;
/// Degrees per radian.
pub const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;
/// Feet per nautical mile (1852 m exact).
pub const FT_PER_NMI: f64 = 1852.0 / M_PER_FT;

/// Metres to feet.
#[inline]
pub fn m_to_ft(m: f64) -> f64 {
    m / M_PER_FT
}
/// Feet to metres.
#[inline]
pub fn ft_to_m(ft: f64) -> f64 {
    ft * M_PER_FT
}
/// Kilometres to feet.
#[inline]
pub fn km_to_ft(km: f64) -> f64 {
    km * 1000.0 / M_PER_FT
}
/// Feet to kilometres.
#[inline]
pub fn ft_to_km(ft: f64) -> f64 {
    ft * M_PER_FT / 1000.0
}
/// Pounds mass to slugs (divide by g0 in ft/s^2).
#[inline]
pub fn lbm_to_slug(lbm: f64) -> f64 {
    lbm / G0_FT_S2
}
/// Slugs to pounds mass.
#[inline]
pub fn slug_to_lbm(slug: f64) -> f64 {
    slug * G0_FT_S2
}
/// Kilograms to slugs.
#[inline]
pub fn kg_to_slug(kg: f64) -> f64 {
    kg / KG_PER_SLUG
}
/// Slugs to kilograms.
#[inline]
pub fn slug_to_kg(slug: f64) -> f64 {
    slug * KG_PER_SLUG
}
/// Kelvin to degrees Rankine.
#[inline]
pub fn k_to_r(k: f64) -> f64 {
    k * R_PER_K
}
/// Degrees Rankine to kelvin.
#[inline]
pub fn r_to_k(r: f64) -> f64 {
    r / R_PER_K
}
/// Pascals to psf (lbf/ft^2).
#[inline]
pub fn pa_to_psf(pa: f64) -> f64 {
    pa / PA_PER_PSF
}
/// psf to pascals.
#[inline]
pub fn psf_to_pa(psf: f64) -> f64 {
    psf * PA_PER_PSF
}
/// kg/m^3 to slug/ft^3.
#[inline]
pub fn kg_m3_to_slug_ft3(rho: f64) -> f64 {
    rho / KG_M3_PER_SLUG_FT3
}
/// slug/ft^3 to kg/m^3.
#[inline]
pub fn slug_ft3_to_kg_m3(rho: f64) -> f64 {
    rho * KG_M3_PER_SLUG_FT3
}
/// Newtons to pounds force.
#[inline]
pub fn n_to_lbf(n: f64) -> f64 {
    n / N_PER_LBF
}
/// Pounds force to newtons.
#[inline]
pub fn lbf_to_n(lbf: f64) -> f64 {
    lbf * N_PER_LBF
}
/// Degrees to radians.
#[inline]
pub fn deg_to_rad(deg: f64) -> f64 {
    deg * RAD_PER_DEG
}
/// Radians to degrees.
#[inline]
pub fn rad_to_deg(rad: f64) -> f64 {
    rad * DEG_PER_RAD
}
/// A longitude \[rad\] (any winding, as the state integrates it) as degrees east in `[0, 360)`, the
/// range `[initial_state] longitude_deg` accepts, so a reported final state can start the next leg.
///
/// ```
/// use hsv_dynamics::units::{deg_to_rad, longitude_deg_east};
/// assert!((longitude_deg_east(deg_to_rad(439.5)) - 79.5).abs() < 1e-9);
/// assert!((longitude_deg_east(deg_to_rad(-80.0)) - 280.0).abs() < 1e-9);
/// assert_eq!(longitude_deg_east(0.0), 0.0);
/// ```
#[inline]
pub fn longitude_deg_east(rad: f64) -> f64 {
    let d = rad_to_deg(rad).rem_euclid(360.0);
    // rem_euclid can round up to exactly 360 for tiny negative inputs
    if d >= 360.0 { 0.0 } else { d }
}

/// A system of units for input and output (the CLI's `--units si|us`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UnitSystem {
    /// SI: m, K, Pa, kg/m^3, m/s.
    Si,
    /// US customary: ft, degrees Rankine, psf, slug/ft^3, ft/s (the crate's internal system).
    #[default]
    Us,
}

impl UnitSystem {
    /// Convert a length from this system to feet.
    pub fn length_to_ft(self, x: f64) -> f64 {
        match self {
            UnitSystem::Si => m_to_ft(x),
            UnitSystem::Us => x,
        }
    }
    /// Convert a length in feet to this system.
    pub fn length_from_ft(self, ft: f64) -> f64 {
        match self {
            UnitSystem::Si => ft_to_m(ft),
            UnitSystem::Us => ft,
        }
    }
    /// Name of the length unit (`m` or `ft`).
    pub fn length_unit(self) -> &'static str {
        match self {
            UnitSystem::Si => "m",
            UnitSystem::Us => "ft",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_factors_match_published_values() {
        assert!((G0_FT_S2 - 32.174_048_556_430_45).abs() < 1e-12);
        assert!((PA_PER_PSF - 47.880_258_980_335_8).abs() < 1e-10);
        assert!((KG_M3_PER_SLUG_FT3 - 515.378_818_393_196).abs() < 1e-9);
        assert!((KG_PER_SLUG - 14.593_902_937_206_36).abs() < 1e-11);
        assert!((N_PER_LBF - 4.448_221_615_260_5).abs() < 1e-12);
    }

    #[test]
    fn round_trips() {
        for x in [0.0, 1.0, -3.5, 1.234e5] {
            assert!((m_to_ft(ft_to_m(x)) - x).abs() <= 1e-12 * x.abs().max(1.0));
            assert!((lbm_to_slug(slug_to_lbm(x)) - x).abs() <= 1e-12 * x.abs().max(1.0));
            assert!((pa_to_psf(psf_to_pa(x)) - x).abs() <= 1e-12 * x.abs().max(1.0));
            assert!((r_to_k(k_to_r(x)) - x).abs() <= 1e-12 * x.abs().max(1.0));
        }
    }
}
