//! The U.S. Standard Atmosphere 1976 above 86 km: the Standard's kinetic-temperature
//! profile (isothermal 86-91 km, elliptical 91-110 km, linear 110-120 km, exponential
//! approach to T_inf = 1000 K above 120 km) and its number-density equations for N2, O, O2,
//! Ar, He (molecular and eddy diffusion with thermal diffusion and the vertical-flux terms,
//! from the 86 km values) and H (the flux-balance solution from the 500 km value, from 150 km).
//!
//! The equations are integrated once per process with classical RK4 in ln n_i on a 50 m grid
//! whose nodes include every point where the Standard switches formula (91, 95, 97, 100, 110,
//! 115, 120, 150, 500 km), each step using the formula of its interior. Every 0.5 km the
//! values of ln p and ln rho and their exact slopes (the right-hand sides of the equations,
//! one-sided at the switch points) are kept; between them a cubic Hermite interpolant is used.
//! `p = k T sum n_i`, `rho = sum n_i M_i / N_A`, `a = sqrt(gamma p / rho)`.

use super::us76::{G0, GAMMA, R0, RSTAR, SiPoint};

const K_BOLTZ: f64 = 1.380_622e-23;
const N_AVOGADRO: f64 = 6.022_169e26;
const Z7: f64 = 86_000.0;
const Z_TOP: f64 = 1_000_000.0;
const T7: f64 = 186.8673;
/// Molecular weights N2, O, O2, Ar, He, H [kg/kmol].
const MW: [f64; 6] = [28.0134, 15.9994, 31.9988, 39.948, 4.0026, 1.00797];
/// Number densities at 86 km (N2..He) [1/m^3].
const N7: [f64; 5] = [1.129_794e20, 8.6e16, 3.030_898e19, 1.3514e18, 7.581_73e14];
/// Number density of H at 500 km [1/m^3].
const N_H_500: f64 = 8.0e10;
/// Thermal-diffusion coefficients.
const ALPHA: [f64; 6] = [0.0, 0.0, 0.0, 0.0, -0.40, -0.25];
/// Molecular-diffusion coefficients a_i [1/(m s)] and exponents b_i, for O, O2, Ar, He, H.
const DIFF_A: [f64; 5] = [6.986e20, 4.863e20, 4.487e20, 1.700e21, 3.305e21];
const DIFF_B: [f64; 5] = [0.750, 0.750, 0.870, 0.691, 0.500];
/// Vertical-flux coefficients Q_i [1/m^3], U_i \[m\], W_i [1/m^3] for O, O2, Ar, He.
const FLUX_Q: [f64; 4] = [-5.809_644e-13, 1.366_212e-13, 9.434_079e-14, -2.457_369e-13];
const FLUX_U: [f64; 4] = [56_903.11, 86_000.0, 86_000.0, 86_000.0];
const FLUX_W: [f64; 4] = [2.706_240e-14, 8.333_333e-14, 8.333_333e-14, 6.666_667e-13];
/// Extra atomic-oxygen flux term below 97 km.
const FLUX_O_Q: f64 = -3.416_248e-12;
const FLUX_O_U: f64 = 97_000.0;
const FLUX_O_W: f64 = 5.008_765e-13;
/// Vertical flux of H [1/(m^2 s)].
const PHI_H: f64 = 7.2e11;

const STEP: f64 = 50.0;
const NODE: f64 = 500.0;
const STEPS_PER_NODE: usize = 10;

/// Kinetic temperature [K] and its gradient [K/m] above 86 km.
pub(crate) fn temperature(z: f64) -> (f64, f64) {
    if z < 91_000.0 {
        (T7, 0.0)
    } else if z < 110_000.0 {
        const TC: f64 = 263.1905;
        const A: f64 = -76.3232;
        const AA: f64 = -19_942.9;
        let b = (z - 91_000.0) / AA;
        let s = (1.0 - b * b).sqrt();
        (TC + A * s, -A * b / (AA * s))
    } else if z < 120_000.0 {
        (240.0 + 0.012 * (z - 110_000.0), 0.012)
    } else {
        const TINF: f64 = 1000.0;
        const T10: f64 = 360.0;
        const LAMBDA: f64 = 0.012 / (TINF - T10);
        let r = (R0 + 120_000.0) / (R0 + z);
        let e = (TINF - T10) * (-LAMBDA * (z - 120_000.0) * r).exp();
        (TINF - e, LAMBDA * r * r * e)
    }
}

/// Which formula applies on a step (taken at the step's midpoint).
#[derive(Clone, Copy)]
struct Region {
    above_100: bool,
    above_115: bool,
    h_flux: bool,
    h_present: bool,
}

impl Region {
    fn at(z: f64) -> Self {
        Region {
            above_100: z > 100_000.0,
            above_115: z > 115_000.0,
            h_flux: z > 150_000.0 && z < 500_000.0,
            h_present: z > 150_000.0,
        }
    }
}

fn eddy(z: f64) -> f64 {
    const K7: f64 = 120.0;
    const ZE: f64 = 95_000.0;
    const A: f64 = 4.0e8;
    if z < ZE {
        K7
    } else {
        let d = A - (z - ZE) * (z - ZE);
        if d <= 0.0 {
            0.0
        } else {
            K7 * (1.0 - A / d).exp()
        }
    }
}

fn flux(z: f64, j: usize) -> f64 {
    let a = z - FLUX_U[j];
    let mut x = FLUX_Q[j] * a * a * (-FLUX_W[j] * a * a * a).exp();
    if j == 0 && z < FLUX_O_U {
        let a = FLUX_O_U - z;
        x += FLUX_O_Q * a * a * (-FLUX_O_W * a * a * a).exp();
    }
    x
}

fn gravity(z: f64) -> f64 {
    let s = R0 / (R0 + z);
    G0 * s * s
}

/// State: ln n for N2, O, O2, Ar, He; tau (H scale integral from 150 km); G (H flux integral).
type Y = [f64; 7];

/// d y/dz; also returns D_H (needed for the H slope).
fn rhs(z: f64, y: &Y, reg: Region, t11: f64) -> (Y, f64) {
    let (t, dt) = temperature(z);
    let g = gravity(z);
    let n = [y[0].exp(), y[1].exp(), y[2].exp(), y[3].exp(), y[4].exp()];
    let mut d = [0.0; 7];
    let m_n2 = if reg.above_100 {
        MW[0]
    } else {
        super::us76::M0
    };
    d[0] = -dt / t - m_n2 * g / (RSTAR * t);
    let k = if reg.above_115 { 0.0 } else { eddy(z) };
    for i in 1..5 {
        let maxgas = if i <= 2 { 0 } else { 2 };
        let mut sumn = 0.0;
        let mut summ = 0.0;
        for j in 0..=maxgas {
            sumn += n[j];
            summ += n[j] * MW[j];
        }
        let f = if reg.above_115 {
            MW[i] + ALPHA[i] * RSTAR * dt / g
        } else {
            let mmix = if reg.above_100 {
                summ / sumn
            } else {
                super::us76::M0
            };
            let dd = DIFF_A[i - 1] * (t / 273.15).powf(DIFF_B[i - 1]) / sumn;
            dd * (MW[i] + mmix * k / dd + ALPHA[i] * RSTAR * dt / g) / (dd + k)
        };
        d[i] = -dt / t - (g * f / (RSTAR * t) + flux(z, i - 1));
    }
    let sum_all: f64 = n.iter().sum();
    let d_h = DIFF_A[4] * (t / 273.15).powf(DIFF_B[4]) / sum_all;
    if reg.h_present {
        d[5] = g * MW[5] / (RSTAR * t);
    }
    if reg.h_flux {
        d[6] = PHI_H / d_h * (t / t11).powf(1.0 + ALPHA[5]) * y[5].exp();
    }
    (d, d_h)
}

/// Per interval: ln p and ln rho at both ends and their slopes at both ends (one-sided).
#[derive(Clone, Copy, Default)]
struct Interval {
    lp: [f64; 2],
    slp: [f64; 2],
    lr: [f64; 2],
    slr: [f64; 2],
}

struct UpperTable {
    iv: Vec<Interval>,
}

/// ln p, ln rho and slopes from the state, with H given.
fn thermo(z: f64, y: &Y, dy: &Y, n_h: f64, dn_h: f64) -> (f64, f64, f64, f64) {
    let (t, dt) = temperature(z);
    let mut sn = n_h;
    let mut sdn = dn_h;
    let mut sm = n_h * MW[5];
    let mut sdm = dn_h * MW[5];
    for i in 0..5 {
        let n = y[i].exp();
        sn += n;
        sdn += n * dy[i];
        sm += n * MW[i];
        sdm += n * dy[i] * MW[i];
    }
    let p = sn * K_BOLTZ * t;
    let rho = sm / N_AVOGADRO;
    (p.ln(), sdn / sn + dt / t, rho.ln(), sdm / sm)
}

fn build() -> UpperTable {
    let n_steps = ((Z_TOP - Z7) / STEP).round() as usize;
    let t11 = temperature(500_000.0).0;
    let mut y: Y = [0.0; 7];
    for i in 0..5 {
        y[i] = N7[i].ln();
    }
    // Pass 1: integrate, keeping the state at every node.
    let n_nodes = n_steps / STEPS_PER_NODE + 1;
    let mut ys = Vec::with_capacity(n_nodes);
    ys.push(y);
    for s in 0..n_steps {
        let z = Z7 + s as f64 * STEP;
        let reg = Region::at(z + 0.5 * STEP);
        let k1 = rhs(z, &y, reg, t11).0;
        let mut yt = y;
        for i in 0..7 {
            yt[i] = y[i] + 0.5 * STEP * k1[i];
        }
        let k2 = rhs(z + 0.5 * STEP, &yt, reg, t11).0;
        for i in 0..7 {
            yt[i] = y[i] + 0.5 * STEP * k2[i];
        }
        let k3 = rhs(z + 0.5 * STEP, &yt, reg, t11).0;
        for i in 0..7 {
            yt[i] = y[i] + STEP * k3[i];
        }
        let k4 = rhs(z + STEP, &yt, reg, t11).0;
        for i in 0..7 {
            y[i] += STEP / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if (s + 1) % STEPS_PER_NODE == 0 {
            ys.push(y);
        }
    }
    // H: tau_i = tau(500 km), H_i = G(500 km) e^{-tau_i}.
    let i500 = ((500_000.0 - Z7) / NODE).round() as usize;
    let tau_i = ys[i500][5];
    let h_i = ys[i500][6] * (-tau_i).exp();
    let n_h = |z: f64, y: &Y, reg: Region| -> (f64, f64) {
        if !reg.h_present {
            return (0.0, 0.0);
        }
        let (t, dt) = temperature(z);
        let g = gravity(z);
        let f = if z >= 500_000.0 {
            h_i
        } else {
            y[6] * (-tau_i).exp()
        };
        let w = (t11 / t).powf(1.0 + ALPHA[5]) * (tau_i - y[5]).exp();
        let nh = (N_H_500 + h_i - f) * w;
        let (_, d_h) = rhs(z, y, reg, t11);
        let mut dn = nh * (-(1.0 + ALPHA[5]) * dt / t - g * MW[5] / (RSTAR * t));
        if reg.h_flux {
            dn -= PHI_H / d_h;
        }
        (nh, dn)
    };
    let mut iv = Vec::with_capacity(n_nodes - 1);
    for k in 0..n_nodes - 1 {
        let za = Z7 + k as f64 * NODE;
        let zb = za + NODE;
        let reg = Region::at(za + 0.5 * NODE);
        let mut cell = Interval::default();
        for (e, (z, yy)) in [(za, &ys[k]), (zb, &ys[k + 1])].into_iter().enumerate() {
            let dy = rhs(z, yy, reg, t11).0;
            let (nh, dnh) = n_h(z, yy, reg);
            let (lp, slp, lr, slr) = thermo(z, yy, &dy, nh, dnh);
            cell.lp[e] = lp;
            cell.slp[e] = slp;
            cell.lr[e] = lr;
            cell.slr[e] = slr;
        }
        iv.push(cell);
    }
    UpperTable { iv }
}

fn table() -> &'static UpperTable {
    static T: std::sync::OnceLock<UpperTable> = std::sync::OnceLock::new();
    T.get_or_init(build)
}

/// Cubic Hermite value, first and second derivative on an interval of width `h`.
#[inline]
fn hermite(v: [f64; 2], s: [f64; 2], h: f64, t: f64) -> (f64, f64, f64) {
    let t2 = t * t;
    let t3 = t2 * t;
    let y = (2.0 * t3 - 3.0 * t2 + 1.0) * v[0]
        + (t3 - 2.0 * t2 + t) * h * s[0]
        + (-2.0 * t3 + 3.0 * t2) * v[1]
        + (t3 - t2) * h * s[1];
    let dv = v[0] - v[1];
    let d1 = (6.0 * t2 - 6.0 * t) * dv / h
        + (3.0 * t2 - 4.0 * t + 1.0) * s[0]
        + (3.0 * t2 - 2.0 * t) * s[1];
    let d2 = ((12.0 * t - 6.0) * dv / h + (6.0 * t - 4.0) * s[0] + (6.0 * t - 2.0) * s[1]) / h;
    (y, d1, d2)
}

/// Evaluate above 86 km geometric (z \[m\]); beyond 1000 km ln p and ln rho are extended
/// linearly and T is held.
pub(crate) fn eval_si(z: f64) -> SiPoint {
    let tab = table();
    let n = tab.iv.len();
    let (zc, extra) = if z > Z_TOP {
        (Z_TOP, z - Z_TOP)
    } else {
        (z.max(Z7), 0.0)
    };
    let x = (zc - Z7) / NODE;
    let k = (x as usize).min(n - 1);
    let t = x - k as f64;
    let c = &tab.iv[k];
    let (mut lp, dlp, _) = hermite(c.lp, c.slp, NODE, t);
    let (mut lr, dlr, mut d2lr) = hermite(c.lr, c.slr, NODE, t);
    if extra > 0.0 {
        lp += dlp * extra;
        lr += dlr * extra;
        d2lr = 0.0;
    }
    let (temp, _) = temperature(zc);
    let p = lp.exp();
    let rho = lr.exp();
    let a = (GAMMA * p / rho).sqrt();
    SiPoint {
        t: temp,
        p,
        dp: p * dlp,
        rho,
        drho: rho * dlr,
        d2rho: rho * (d2lr + dlr * dlr),
        a,
        da: 0.5 * a * (dlp - dlr),
    }
}
