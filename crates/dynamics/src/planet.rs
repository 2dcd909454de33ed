//! The planet: gravity, rotation rate and the reference sphere for altitude.

use crate::gravity::Gravity;

/// Earth rotation rate [rad/s] (WGS-84).
pub const OMEGA_EARTH_RAD_S: f64 = 7.292_115e-5;
/// The seed's spherical Earth radius \[ft\] (its takeoff radius, Eq V.142): altitude reference.
pub const R_REF_FT: f64 = 20_909_723.0;

/// Rotating spherical planet: altitude is `h = r - r_ref`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Planet {
    /// Gravity model.
    pub gravity: Gravity,
    /// Rotation rate omega_e [rad/s].
    pub omega_rad_s: f64,
    /// Reference radius for geometric altitude \[ft\].
    pub r_ref_ft: f64,
}

impl Default for Planet {
    /// The seed's planet: inverse-square gravity, Earth rate, r_ref = 20,909,723 ft.
    fn default() -> Self {
        Self {
            gravity: Gravity::inverse_square(),
            omega_rad_s: OMEGA_EARTH_RAD_S,
            r_ref_ft: R_REF_FT,
        }
    }
}

impl Planet {
    /// The seed's planet with the J2 term switched on.
    pub fn with_j2() -> Self {
        Self {
            gravity: Gravity::with_j2(),
            ..Self::default()
        }
    }
    /// Geometric altitude \[ft\] of radius `r` \[ft\].
    #[inline]
    pub fn altitude_ft(&self, r: f64) -> f64 {
        r - self.r_ref_ft
    }
}
