//! Mass properties against mass: the seed's polynomial fits Eqs. V.14 (x_cg) and
//! V.15 (I_yy), mass in pounds (lbm).
//!
//! # Sign of x_cg (decision and proof)
//!
//! TM-102610 (p. 10-11) measures x_cg positive AFT of the moment reference centre
//! (MRC, 124.01 ft from the nose) and transfers the pitching moment as
//! `M = M_mrc - x_cg Z` with `Z = -(D sin(alpha) + L cos(alpha))`, i.e.
//! `M_cg = M_mrc + x_cg (D sin(alpha) + L cos(alpha))`: a normal force acting at an
//! MRC ahead of the c.g. pitches the nose up. Its Fig. 33 plots x_cg from +9.4 ft
//! (295,000 lb) to +14.9 ft (140,000 lb): the c.g. lies aft of the MRC.
//!
//! The seed's fit Eq. V.14 gives the same magnitudes with the opposite sign
//! (-9.42 ft at 295,000 lb), and the seed's transfer Eq. V.29/V.80 is
//! `M_cg = M_mrc - x_CG (D sin(alpha) + L cos(alpha))`: read together, V.14 and V.29
//! measure x_CG positive FORWARD, and they put the c.g. aft of the MRC as the TM
//! does. (The seed reports that the final data set "amended the sign"; with the
//! opposite sign, i.e. the c.g. ahead of the MRC, the winged-cone cannot be trimmed
//! within +-20 deg of elevon from about Mach 2.5 to 8, and the trim history loses the
//! reversal of deflection near Mach 4 that the seed describes.)
//!
//! [`MassProperties::x_cg_ft`] is therefore returned positive AFT of the MRC (the TM
//! convention): `x_cg_ft = -(Eq. V.14)`, and the moment about the c.g. is
//! `Cm_cg = Cm_mrc + (x_cg_ft / c) (CD sin(alpha) + CL cos(alpha))`.
//! The test `trim_deflection_reverses_near_mach_4` in `tests/vehicle.rs` proves it.

/// A polynomial `sum_k c_k m^k` in mass \[lbm\].
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    /// Coefficients c0, c1, ... (units: output unit per lbm^k).
    pub coeffs: Vec<f64>,
}

impl Polynomial {
    /// Value and derivative d/dm at `m` (Horner). Up to 4 coefficients (the seed's fits)
    /// run unrolled from a fixed-size copy: the same operations in the same order, so the
    /// same bits as the loop over any length.
    #[inline]
    pub fn eval(&self, m: f64) -> (f64, f64) {
        match *self.coeffs.as_slice() {
            [a, b, c] => horner(&[a, b, c], m),
            [a, b, c, d] => horner(&[a, b, c, d], m),
            ref cs => horner(cs, m),
        }
    }
}

/// Value and derivative of `sum_k cs[k] m^k` (Horner, highest coefficient first).
#[inline(always)]
fn horner(cs: &[f64], m: f64) -> (f64, f64) {
    let mut v = 0.0;
    let mut d = 0.0;
    for &c in cs.iter().rev() {
        d = d * m + v;
        v = v * m + c;
    }
    (v, d)
}

/// Mass-property model: x_cg(m) and I_yy(m) polynomials in mass \[lbm\].
#[derive(Debug, Clone, PartialEq)]
pub struct MassModel {
    /// x_cg \[ft\], positive AFT of the moment reference centre (already converted from
    /// the file's convention), in mass \[lbm\]. Default: -(Eq. V.14).
    pub x_cg_ft: Polynomial,
    /// I_yy \[slug ft^2\] in mass \[lbm\]. Default: Eq. V.15.
    pub iyy_slugft2: Polynomial,
    /// Lowest mass of the data the fits were made to \[lbm\] (TM-102610 mass table: 140,000).
    pub mass_min_lbm: f64,
    /// Highest mass of the data the fits were made to \[lbm\] (takeoff 295,000; file allows margin).
    pub mass_max_lbm: f64,
}

/// Mass properties at one mass, with derivatives per lbm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Pitch moment of inertia I_yy \[slug ft^2\] (Eq. V.15).
    pub iyy_slugft2: f64,
    /// d I_yy / d m \[slug ft^2 per lbm\].
    pub diyy_dm: f64,
    /// c.g. distance AFT of the moment reference centre \[ft\] (TM convention, `= -(Eq. V.14)`);
    /// moment about the c.g.: `Cm_cg = Cm_mrc + (x_cg_ft / c)(CD sin(alpha) + CL cos(alpha))`.
    pub x_cg_ft: f64,
    /// d x_cg / d m \[ft per lbm\].
    pub dx_cg_dm: f64,
}

impl MassModel {
    /// `(x_cg_ft, dx_cg/dm)` at mass `mass_lbm` (the c.g. part of [`MassModel::eval`]).
    #[inline]
    pub fn x_cg(&self, mass_lbm: f64) -> (f64, f64) {
        self.x_cg_ft.eval(mass_lbm)
    }

    /// Evaluate at mass `mass_lbm`. The polynomials are evaluated as they are outside
    /// `[mass_min_lbm, mass_max_lbm]` too (they are smooth; callers may check the range).
    pub fn eval(&self, mass_lbm: f64) -> MassProperties {
        let (x, dx) = self.x_cg(mass_lbm);
        let (i, di) = self.iyy_slugft2.eval(mass_lbm);
        MassProperties {
            iyy_slugft2: i,
            diyy_dm: di,
            x_cg_ft: x,
            dx_cg_dm: dx,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horner_value_and_derivative() {
        let p = Polynomial {
            coeffs: vec![1.0, -2.0, 3.0, 0.5],
        };
        let m = 1.7;
        let (v, d) = p.eval(m);
        assert!((v - (1.0 - 2.0 * m + 3.0 * m * m + 0.5 * m * m * m)).abs() < 1e-12);
        assert!((d - (-2.0 + 6.0 * m + 1.5 * m * m)).abs() < 1e-12);
    }

    /// The unrolled short forms give the bits of the general loop (the seed's 3- and
    /// 4-coefficient fits, and other lengths).
    #[test]
    fn unrolled_horner_equals_the_loop() {
        for n in 0..7 {
            let coeffs: Vec<f64> = (0..n)
                .map(|k| (k as f64 * 1.3 + 0.2).sin() * 10f64.powi(-3 * k))
                .collect();
            let p = Polynomial {
                coeffs: coeffs.clone(),
            };
            for m in [0.0, 1.7, 140_000.0, 212_345.678, 295_000.0, -3.5] {
                let (v, d) = p.eval(m);
                // the former implementation: the loop over the Vec
                let (mut lv, mut ld) = (0.0, 0.0);
                for &c in coeffs.iter().rev() {
                    ld = ld * m + lv;
                    lv = lv * m + c;
                }
                assert_eq!(
                    (v.to_bits(), d.to_bits()),
                    (lv.to_bits(), ld.to_bits()),
                    "n = {n}, m = {m}"
                );
            }
        }
    }
}
