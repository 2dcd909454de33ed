//! Gravity: inverse-square (the seed's homogeneous spherical Earth, Eqs V.35/V.90) with an
//! optional J2 zonal term.
//!
//! With the potential `U = -(mu/r) [1 - J2 (R_e/r)^2 P2(sin lat)]`, `P2(s) = (3 s^2 - 1)/2`,
//! the acceleration in the local north-east-down frame is
//! `g_down = mu/r^2 [1 - (3/2) J2 (R_e/r)^2 (3 sin^2 lat - 1)]`,
//! `g_north = -3 mu J2 R_e^2 sin(lat) cos(lat) / r^4`, `g_east = 0`.
//! (Latitude is geocentric: the planet is a sphere for the states, J2 only shapes the field.)

/// WGS-84 gravitational parameter [ft^3/s^2].
pub const MU_EARTH_FT3_S2: f64 = 1.407_644_176e16;
/// J2 zonal coefficient (WGS-84, unnormalized).
pub const J2_EARTH: f64 = 1.082_629_821_31e-3;
/// Equatorial radius for J2 \[ft\] (WGS-84 6,378,137 m).
pub const R_EQUATOR_FT: f64 = 20_925_646.3;

/// The J2 zonal term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct J2 {
    /// J2 coefficient [-].
    pub j2: f64,
    /// Equatorial radius the coefficient refers to \[ft\].
    pub r_e_ft: f64,
}

/// A gravity model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gravity {
    /// Gravitational parameter mu [ft^3/s^2].
    pub mu_ft3_s2: f64,
    /// Optional J2 term (`None`: the seed's inverse-square field).
    pub j2: Option<J2>,
}

impl Default for Gravity {
    fn default() -> Self {
        Self::inverse_square()
    }
}

/// Gravity acceleration (per unit mass, NED components) and partials.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GravityAccel {
    /// North component [ft/s^2].
    pub g_n: f64,
    /// Down component [ft/s^2].
    pub g_d: f64,
    /// d g_n / d r [1/s^2].
    pub dgn_dr: f64,
    /// d g_n / d lat [ft/s^2/rad].
    pub dgn_dlat: f64,
    /// d g_d / d r [1/s^2].
    pub dgd_dr: f64,
    /// d g_d / d lat [ft/s^2/rad].
    pub dgd_dlat: f64,
}

impl Gravity {
    /// The seed's inverse-square field with the WGS-84 mu.
    pub fn inverse_square() -> Self {
        Self {
            mu_ft3_s2: MU_EARTH_FT3_S2,
            j2: None,
        }
    }
    /// Inverse square plus WGS-84 J2.
    pub fn with_j2() -> Self {
        Self {
            mu_ft3_s2: MU_EARTH_FT3_S2,
            j2: Some(J2 {
                j2: J2_EARTH,
                r_e_ft: R_EQUATOR_FT,
            }),
        }
    }

    /// Acceleration and partials at radius `r` \[ft\] and geocentric latitude `lat` \[rad\].
    #[inline]
    pub fn accel(&self, r: f64, lat: f64) -> GravityAccel {
        let mu = self.mu_ft3_s2;
        let r2 = r * r;
        let mut g = GravityAccel {
            g_d: mu / r2,
            dgd_dr: -2.0 * mu / (r2 * r),
            ..Default::default()
        };
        if let Some(J2 { j2, r_e_ft }) = self.j2 {
            let p = j2 * r_e_ft * r_e_ft;
            let (s, c) = lat.sin_cos();
            let r4 = r2 * r2;
            let r5 = r4 * r;
            let p2 = 3.0 * s * s - 1.0;
            g.g_d -= 1.5 * mu * p * p2 / r4;
            g.dgd_dr += 6.0 * mu * p * p2 / r5;
            g.dgd_dlat = -9.0 * mu * p * s * c / r4;
            g.g_n = -3.0 * mu * p * s * c / r4;
            g.dgn_dr = 12.0 * mu * p * s * c / r5;
            g.dgn_dlat = -3.0 * mu * p * (c * c - s * s) / r4;
        }
        g
    }

    /// The same field for any scalar (dual numbers in the Jacobian checks): `(g_n, g_d)`.
    pub fn accel_generic<D: num_dual::DualNum<Primitive = f64> + Copy>(
        &self,
        r: D,
        lat: D,
    ) -> (D, D) {
        let mu = self.mu_ft3_s2;
        let r2 = r * r;
        let mut gd = r2.recip() * mu;
        let mut gn = D::from(0.0);
        if let Some(J2 { j2, r_e_ft }) = self.j2 {
            let p = j2 * r_e_ft * r_e_ft;
            let (s, c) = (lat.sin(), lat.cos());
            let r4 = r2 * r2;
            gd -= (s * s * 3.0 - 1.0) / r4 * (1.5 * mu * p);
            gn = -(s * c) / r4 * (3.0 * mu * p);
        }
        (gn, gd)
    }

    /// Gravitational potential energy per unit mass [ft^2/s^2] (negative; for orbital energy).
    pub fn potential(&self, r: f64, lat: f64) -> f64 {
        let mut u = -self.mu_ft3_s2 / r;
        if let Some(J2 { j2, r_e_ft }) = self.j2 {
            let s = lat.sin();
            u += self.mu_ft3_s2 / r * j2 * (r_e_ft / r).powi(2) * 0.5 * (3.0 * s * s - 1.0);
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partials_match_central_differences_and_potential_gradient() {
        let g = Gravity::with_j2();
        for (r, lat) in [(2.1e7, 0.3), (2.3e7, -1.1), (2.09e7, 0.0)] {
            let a = g.accel(r, lat);
            let (dr, dl) = (1.0, 1e-6);
            let fd = |f: &dyn Fn(f64, f64) -> f64, x: f64, y: f64, hx: f64, hy: f64| {
                (f(x + hx, y + hy) - f(x - hx, y - hy)) / 2.0
            };
            let gd = |r: f64, l: f64| g.accel(r, l).g_d;
            let gn = |r: f64, l: f64| g.accel(r, l).g_n;
            assert!((fd(&gd, r, lat, dr, 0.0) / dr - a.dgd_dr).abs() < 1e-7 * a.dgd_dr.abs());
            assert!(
                (fd(&gn, r, lat, 0.0, dl) / dl - a.dgn_dlat).abs()
                    < 1e-6 * a.dgn_dlat.abs().max(1e-3)
            );
            assert!(
                (fd(&gd, r, lat, 0.0, dl) / dl - a.dgd_dlat).abs()
                    < 1e-6 * a.dgd_dlat.abs().max(1e-3)
            );
            assert!(
                (fd(&gn, r, lat, dr, 0.0) / dr - a.dgn_dr).abs() < 1e-6 * a.dgn_dr.abs().max(1e-12)
            );
            // g = -grad U: down = dU/dr, north = -(1/r) dU/dlat
            let u = |r: f64, l: f64| g.potential(r, l);
            assert!((fd(&u, r, lat, dr, 0.0) / dr - a.g_d).abs() < 1e-8 * a.g_d);
            assert!(
                (-fd(&u, r, lat, 0.0, dl) / dl / r - a.g_n).abs() < 1e-6 * a.g_n.abs().max(1e-6)
            );
        }
    }
}
