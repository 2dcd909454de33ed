//! The seed's atmosphere (Section V.B.1.a): "a standard 1976 atmosphere model ... tabulated at
//! one kilometer altitude increments. An exponential fit between altitude break points has been
//! used." Nodes every whole km of geometric altitude from -5 to 1000 km hold the exact
//! [`super::Us76`] values (the published Standard tables give the same numbers to their five
//! significant digits); between nodes density and pressure are exponential (ln linear), the
//! temperature and the speed of sound linear. Its density error is about 2e-3 and d rho/dh jumps
//! at every node: it exists to reproduce the seed, not as a default.

use super::us76::{SiPoint, eval_si};
use super::{AtmosphereState, H_MAX_FT, H_MIN_FT};
use crate::units::M_PER_FT;

const Z0: f64 = -5_000.0;
const DZ: f64 = 1_000.0;
const N: usize = 1006;

struct Nodes {
    t: Vec<f64>,
    lp: Vec<f64>,
    lr: Vec<f64>,
    a: Vec<f64>,
}

fn nodes() -> &'static Nodes {
    static T: std::sync::OnceLock<Nodes> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        let mut n = Nodes {
            t: vec![0.0; N],
            lp: vec![0.0; N],
            lr: vec![0.0; N],
            a: vec![0.0; N],
        };
        for i in 0..N {
            let s = eval_si(Z0 + i as f64 * DZ);
            n.t[i] = s.t;
            n.lp[i] = s.p.ln();
            n.lr[i] = s.rho.ln();
            n.a[i] = s.a;
        }
        n
    })
}

/// The seed's 1-km tabulated atmosphere with exponential interpolation.
#[derive(Debug, Clone, Copy)]
pub struct Table1km {
    _private: (),
}

impl Default for Table1km {
    fn default() -> Self {
        Self::new()
    }
}

impl Table1km {
    /// The model (the node table is built once per process).
    pub fn new() -> Self {
        let _ = nodes();
        Self { _private: () }
    }
    /// Properties at geometric altitude `h_ft` \[ft\].
    #[inline]
    pub fn eval(&self, h_ft: f64) -> AtmosphereState {
        let nd = nodes();
        let z = h_ft * M_PER_FT;
        let x = ((z - Z0) / DZ).max(0.0);
        let i = (x as usize).min(N - 2);
        let dz = z - (Z0 + i as f64 * DZ);
        let st = (nd.t[i + 1] - nd.t[i]) / DZ;
        let sp = (nd.lp[i + 1] - nd.lp[i]) / DZ;
        let sr = (nd.lr[i + 1] - nd.lr[i]) / DZ;
        let sa = (nd.a[i + 1] - nd.a[i]) / DZ;
        let p = (nd.lp[i] + sp * dz).exp();
        let rho = (nd.lr[i] + sr * dz).exp();
        SiPoint {
            t: nd.t[i] + st * dz,
            p,
            dp: p * sp,
            rho,
            drho: rho * sr,
            d2rho: rho * sr * sr,
            a: nd.a[i] + sa * dz,
            da: sa,
        }
        .to_us(!(H_MIN_FT..=H_MAX_FT).contains(&h_ft))
    }
}
