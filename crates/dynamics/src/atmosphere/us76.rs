//! The exact U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562), 0 (from -5) to 1000 km.
//!
//! Below 86 km the Standard's closed form: molecular-scale temperature linear in
//! geopotential altitude `H = r0 z / (r0 + z)` within seven layers, pressure from the
//! hydrostatic equation, `rho = p M0 / (R* T_M)`, `a = sqrt(gamma R* T_M / M0)`; the kinetic
//! temperature differs from T_M only in 80-86 km (the Standard's M/M0 ratio, linearly
//! interpolated every 0.5 km). Above 86 km: the Standard's number-density equations for
//! N2, O, O2, Ar, He and H, integrated once per process ([`super::us76_upper`]).
//!
//! Derivatives are analytic with respect to geometric altitude, using
//! `dH/dz = (r0/(r0+z))^2`, `d2H/dz2 = -2 r0^2/(r0+z)^3`.

use super::{AtmosphereState, H_MAX_FT, H_MIN_FT, us76_upper};
use crate::units::{KG_M3_PER_SLUG_FT3, M_PER_FT, PA_PER_PSF, R_PER_K};

/// Standard gravity [m/s^2].
pub(crate) const G0: f64 = 9.806_65;
/// Effective Earth radius of the geopotential \[m\].
pub(crate) const R0: f64 = 6_356_766.0;
/// Universal gas constant of the Standard [J/(kmol K)].
pub(crate) const RSTAR: f64 = 8_314.32;
/// Sea-level mean molecular weight [kg/kmol].
pub(crate) const M0: f64 = 28.9644;
/// Ratio of specific heats.
pub(crate) const GAMMA: f64 = 1.4;
/// g0 M0 / R* [K/m].
const A_HYD: f64 = G0 * M0 / RSTAR;

/// Geopotential altitudes of the bases of the seven layers below 86 km, and the top [m'].
pub const LAYER_BOUNDARIES_GEOPOTENTIAL_M: [f64; 8] = [
    0.0, 11_000.0, 20_000.0, 32_000.0, 47_000.0, 51_000.0, 71_000.0, 84_852.0,
];
/// Molecular-scale temperature gradients of the seven layers [K/m'].
const LAPSE: [f64; 7] = [-0.0065, 0.0, 0.0010, 0.0028, 0.0, -0.0028, -0.0020];
/// M/M0 at 80.0, 80.5, ..., 86.0 km geometric (the Standard's Table 8).
const M_RATIO: [f64; 13] = [
    1.000000, 0.999996, 0.999989, 0.999971, 0.999941, 0.999909, 0.999870, 0.999829, 0.999786,
    0.999741, 0.999694, 0.999641, 0.999579,
];

/// Geometric altitude \[m\] of a geopotential altitude [m'].
pub fn geometric_from_geopotential_m(h: f64) -> f64 {
    R0 * h / (R0 - h)
}

/// One exact evaluation in SI (geometric altitude z \[m\]).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct SiPoint {
    /// Kinetic temperature [K].
    pub t: f64,
    /// Pressure [Pa].
    pub p: f64,
    /// dp/dz [Pa/m].
    pub dp: f64,
    /// Density [kg/m^3].
    pub rho: f64,
    /// d rho/dz [kg/m^4].
    pub drho: f64,
    /// d2 rho/dz2 [kg/m^5].
    pub d2rho: f64,
    /// Speed of sound [m/s].
    pub a: f64,
    /// da/dz [1/s].
    pub da: f64,
}

impl SiPoint {
    pub(crate) fn to_us(self, out_of_range: bool) -> AtmosphereState {
        AtmosphereState {
            temperature_r: self.t * R_PER_K,
            pressure_psf: self.p / PA_PER_PSF,
            density_slug_ft3: self.rho / KG_M3_PER_SLUG_FT3,
            speed_of_sound_ft_s: self.a / M_PER_FT,
            drho_dh: self.drho * M_PER_FT / KG_M3_PER_SLUG_FT3,
            d2rho_dh2: self.d2rho * M_PER_FT * M_PER_FT / KG_M3_PER_SLUG_FT3,
            da_dh: self.da,
            out_of_range,
        }
    }
}

/// Base temperature [K] and pressure [Pa] of the seven layers.
struct Bases {
    t: [f64; 8],
    p: [f64; 8],
}

fn bases() -> &'static Bases {
    static B: std::sync::OnceLock<Bases> = std::sync::OnceLock::new();
    B.get_or_init(|| {
        let mut t = [0.0; 8];
        let mut p = [0.0; 8];
        t[0] = 288.15;
        p[0] = 101_325.0;
        for b in 0..7 {
            let dh = LAYER_BOUNDARIES_GEOPOTENTIAL_M[b + 1] - LAYER_BOUNDARIES_GEOPOTENTIAL_M[b];
            t[b + 1] = t[b] + LAPSE[b] * dh;
            p[b + 1] = if LAPSE[b] == 0.0 {
                p[b] * (-A_HYD * dh / t[b]).exp()
            } else {
                p[b] * (t[b] / t[b + 1]).powf(A_HYD / LAPSE[b])
            };
        }
        Bases { t, p }
    })
}

/// Exact closed form below 86 km geometric (also used, as an extrapolation, below -5 km).
pub(crate) fn lower_si(z: f64) -> SiPoint {
    let bs = bases();
    let s = R0 / (R0 + z);
    let h = z * s;
    let hp = s * s;
    let hpp = -2.0 * hp * s / R0;
    let mut b = 0;
    while b < 6 && h >= LAYER_BOUNDARIES_GEOPOTENTIAL_M[b + 1] {
        b += 1;
    }
    let lb = LAPSE[b];
    let tb = bs.t[b];
    let dh = h - LAYER_BOUNDARIES_GEOPOTENTIAL_M[b];
    let tm = tb + lb * dh;
    let p = if lb == 0.0 {
        bs.p[b] * (-A_HYD * dh / tb).exp()
    } else {
        bs.p[b] * (tb / tm).powf(A_HYD / lb)
    };
    let rho = p * M0 / (RSTAR * tm);
    let dlr_dh = -(A_HYD + lb) / tm;
    let d2lr_dh2 = (A_HYD + lb) * lb / (tm * tm);
    let dlr = dlr_dh * hp;
    let d2lr = d2lr_dh2 * hp * hp + dlr_dh * hpp;
    let a = (GAMMA * RSTAR * tm / M0).sqrt();
    let t = if z >= 80_000.0 {
        let x = ((z - 80_000.0) / 500.0).min(12.0);
        let i = (x as usize).min(11);
        let f = x - i as f64;
        tm * (M_RATIO[i] + f * (M_RATIO[i + 1] - M_RATIO[i]))
    } else {
        tm
    };
    SiPoint {
        t,
        p,
        dp: -p * A_HYD / tm * hp,
        rho,
        drho: rho * dlr,
        d2rho: rho * (d2lr + dlr * dlr),
        a,
        da: a * lb * hp / (2.0 * tm),
    }
}

/// Exact evaluation in SI at geometric altitude z \[m\], -5 to 1000 km (extrapolated outside).
pub(crate) fn eval_si(z: f64) -> SiPoint {
    // The closed form and the number densities of the Standard differ by 1e-5 at 86 km; the
    // closed form is kept up to 86 km + 1 mm so that 86 km itself evaluates like the tables.
    if z <= 86_000.001 {
        lower_si(z)
    } else {
        us76_upper::eval_si(z)
    }
}

/// The exact U.S. Standard Atmosphere 1976.
#[derive(Debug, Clone, Copy, Default)]
pub struct Us76 {
    _private: (),
}

impl Us76 {
    /// The model (the upper-atmosphere number densities are integrated on first use above 86 km).
    pub fn new() -> Self {
        Self { _private: () }
    }
    /// Properties at geometric altitude `h_ft` \[ft\].
    #[inline]
    pub fn eval(&self, h_ft: f64) -> AtmosphereState {
        let out = !(H_MIN_FT..=H_MAX_FT).contains(&h_ft);
        eval_si(h_ft * M_PER_FT).to_us(out)
    }
}
