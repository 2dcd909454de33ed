//! A C2 representation of the U.S. Standard Atmosphere 1976: clamped cubic splines of
//! ln p, the speed of sound a and the kinetic temperature through the exact model
//! ([`super::Us76`]) at knots every 0.25 km from -5 to 130 km and every 5 km from 130 to
//! 1000 km (end slopes exact), with `rho = gamma p / a^2` (the Standard's own relation), built
//! in US customary units: one `exp` per evaluation. Density, its first and second derivatives,
//! a and da/dh are continuous everywhere, including the Standard's layer boundaries where the exact
//! d rho/dh jumps by 2.6-23.5 %; the values stay within 1e-3 of the exact model over 0-120 km
//! (measured in the tests). This is the default model for optimization.

use super::us76::{GAMMA, SiPoint, eval_si};
use super::{AtmosphereState, H_MAX_FT, H_MIN_FT};
use crate::units::{M_PER_FT, PA_PER_PSF, R_PER_K};

const Z0: f64 = -5_000.0;
const DZ1: f64 = 250.0;
const ZB: f64 = 130_000.0;
const DZ2: f64 = 5_000.0;
const N1: usize = 540; // intervals below ZB
const N2: usize = 174; // intervals above ZB (to 1000 km)

/// Per interval, for ln p \[psf\], a [ft/s], T [R]: c0 + c1 t + c2 t^2 + c3 t^3 with
/// t = h - h_i \[ft\].
#[derive(Clone, Copy, Default)]
struct Cell {
    z: f64,
    c: [[f64; 4]; 3],
}

struct Spline {
    cells: Vec<Cell>,
}

/// Clamped cubic spline coefficients through (x_i, y_i) with end slopes s0, sn.
fn clamped(x: &[f64], y: &[f64], s0: f64, sn: f64) -> Vec<[f64; 4]> {
    let n = x.len();
    let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
    // Solve for second derivatives m_i (tridiagonal, Thomas algorithm).
    let mut a = vec![0.0; n];
    let mut b = vec![0.0; n];
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    b[0] = 2.0 * h[0];
    c[0] = h[0];
    d[0] = 6.0 * ((y[1] - y[0]) / h[0] - s0);
    for i in 1..n - 1 {
        a[i] = h[i - 1];
        b[i] = 2.0 * (h[i - 1] + h[i]);
        c[i] = h[i];
        d[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
    }
    a[n - 1] = h[n - 2];
    b[n - 1] = 2.0 * h[n - 2];
    d[n - 1] = 6.0 * (sn - (y[n - 1] - y[n - 2]) / h[n - 2]);
    for i in 1..n {
        let w = a[i] / b[i - 1];
        b[i] -= w * c[i - 1];
        d[i] -= w * d[i - 1];
    }
    let mut m = vec![0.0; n];
    m[n - 1] = d[n - 1] / b[n - 1];
    for i in (0..n - 1).rev() {
        m[i] = (d[i] - c[i] * m[i + 1]) / b[i];
    }
    (0..n - 1)
        .map(|i| {
            let hi = h[i];
            [
                y[i],
                (y[i + 1] - y[i]) / hi - hi * (2.0 * m[i] + m[i + 1]) / 6.0,
                m[i] / 2.0,
                (m[i + 1] - m[i]) / (6.0 * hi),
            ]
        })
        .collect()
}

fn spline() -> &'static Spline {
    static S: std::sync::OnceLock<Spline> = std::sync::OnceLock::new();
    S.get_or_init(|| {
        let mut z = Vec::with_capacity(N1 + N2 + 1);
        for i in 0..=N1 {
            z.push(Z0 + i as f64 * DZ1);
        }
        for i in 1..=N2 {
            z.push(ZB + i as f64 * DZ2);
        }
        // Built in US customary units (knots in ft) so that evaluation needs no conversion.
        let pts: Vec<SiPoint> = z.iter().map(|&zz| eval_si(zz)).collect();
        let zf: Vec<f64> = z.iter().map(|&zz| zz / M_PER_FT).collect();
        let lp: Vec<f64> = pts.iter().map(|p| (p.p / PA_PER_PSF).ln()).collect();
        let av: Vec<f64> = pts.iter().map(|p| p.a / M_PER_FT).collect();
        let t: Vec<f64> = pts.iter().map(|p| p.t * R_PER_K).collect();
        let (f, l) = (pts[0], pts[pts.len() - 1]);
        // End slopes per ft; that of T from a central difference of the exact model.
        let zn = z[z.len() - 1];
        let dt0 = (eval_si(Z0 + 1.0).t - eval_si(Z0 - 1.0).t) / 2.0 * R_PER_K * M_PER_FT;
        let dtn = (eval_si(zn + 1.0).t - eval_si(zn - 1.0).t) / 2.0 * R_PER_K * M_PER_FT;
        let cp = clamped(&zf, &lp, f.dp / f.p * M_PER_FT, l.dp / l.p * M_PER_FT);
        let cr = clamped(&zf, &av, f.da, l.da);
        let ct = clamped(&zf, &t, dt0, dtn);
        let cells = (0..zf.len() - 1)
            .map(|i| Cell {
                z: zf[i],
                c: [cp[i], cr[i], ct[i]],
            })
            .collect();
        Spline { cells }
    })
}

/// The C2 smooth atmosphere (default for optimization).
#[derive(Debug, Clone, Copy)]
pub struct Smooth {
    _private: (),
}

impl Default for Smooth {
    fn default() -> Self {
        Self::new()
    }
}

/// Knot altitudes \[m\] of the smooth model (for continuity tests and plots).
pub fn knots_m() -> Vec<f64> {
    let s = spline();
    s.cells
        .iter()
        .map(|c| c.z * M_PER_FT)
        .chain(std::iter::once(1.0e6))
        .collect()
}

impl Smooth {
    /// The model (the spline is built once per process from the exact model).
    pub fn new() -> Self {
        let _ = spline();
        Self { _private: () }
    }

    /// Knot altitudes \[m\].
    pub fn knots_m(&self) -> Vec<f64> {
        knots_m()
    }

    /// Properties at geometric altitude `h_ft` \[ft\].
    #[inline]
    pub fn eval(&self, h_ft: f64) -> AtmosphereState {
        const H0: f64 = Z0 / M_PER_FT;
        const HB: f64 = ZB / M_PER_FT;
        const INV1: f64 = M_PER_FT / DZ1;
        const INV2: f64 = M_PER_FT / DZ2;
        let cells = &spline().cells;
        let i = if h_ft < HB {
            (((h_ft - H0) * INV1).max(0.0) as usize).min(N1 - 1)
        } else {
            (N1 + ((h_ft - HB) * INV2) as usize).min(N1 + N2 - 1)
        };
        let cell = &cells[i];
        let t = h_ft - cell.z;
        let [cp, ca, ct] = &cell.c;
        let lp = cp[0] + t * (cp[1] + t * (cp[2] + t * cp[3]));
        let dlp = cp[1] + t * (2.0 * cp[2] + 3.0 * t * cp[3]);
        let d2lp = 2.0 * cp[2] + 6.0 * t * cp[3];
        let a = ca[0] + t * (ca[1] + t * (ca[2] + t * ca[3]));
        let da = ca[1] + t * (2.0 * ca[2] + 3.0 * t * ca[3]);
        let d2a = 2.0 * ca[2] + 6.0 * t * ca[3];
        let temp = ct[0] + t * (ct[1] + t * (ct[2] + t * ct[3]));
        // rho = gamma p / a^2: ln rho = ln gamma + ln p - 2 ln a
        let p = lp.exp();
        let ia = 1.0 / a;
        let rho = GAMMA * p * ia * ia;
        let g = da * ia;
        let dlr = dlp - 2.0 * g;
        let d2lr = d2lp - 2.0 * (d2a * ia - g * g);
        AtmosphereState {
            temperature_r: temp,
            pressure_psf: p,
            density_slug_ft3: rho,
            speed_of_sound_ft_s: a,
            drho_dh: rho * dlr,
            d2rho_dh2: rho * (d2lr + dlr * dlr),
            da_dh: da,
            out_of_range: !(H_MIN_FT..=H_MAX_FT).contains(&h_ft),
        }
    }
}
