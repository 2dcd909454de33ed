//! Optional limited-memory quasi-Newton acceleration of the cost part of
//! the correction (an extension beyond the seed's steepest descent, for
//! ill-conditioned problems where min-H alone crawls).
//!
//! The unknowns are z = (control node values, switch times, parameters); the
//! gradient used is that of the Lagrangian J + nu^T Psi,
//! `(G_J[k] + G_Psi[k]^T nu, g + M^T nu)`. The two-loop L-BFGS recursion
//! uses the seed's weighting as its initial inverse Hessian
//! (H0 = diag(U_k / w_k, V), scaled by s^T y / y^T H0 y), and the resulting
//! direction is projected back onto the constraint tangent space with
//! B = (I_psipsi + M V M^T)^-1 exactly as Eq V.54 does, so its predicted
//! constraint change is zero and its predicted Lagrangian change is
//! `slope = grad . d < 0`. The constraint correction (C_psi) is added
//! unchanged.

use crate::correction::{Influence, Weights};
use crate::sweep::Sweep;

/// L-BFGS memory of (s, y) pairs.
#[derive(Debug, Clone, Default)]
pub struct Lbfgs {
    mem: usize,
    s: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
    last_grad: Option<Vec<f64>>,
    last_step: Option<Vec<f64>>,
}

const MASS_EPS: f64 = 1e-12;

impl Lbfgs {
    /// Memory of `mem` pairs (0 disables).
    pub fn new(mem: usize) -> Lbfgs {
        Lbfgs {
            mem,
            ..Lbfgs::default()
        }
    }

    /// Whether acceleration is on.
    pub fn enabled(&self) -> bool {
        self.mem > 0
    }

    /// Number of stored correction pairs.
    pub fn pairs(&self) -> usize {
        self.s.len()
    }

    /// Forget all pairs (mesh refinement, changed dimensions, bad direction).
    pub fn reset(&mut self) {
        self.s.clear();
        self.y.clear();
        self.last_grad = None;
        self.last_step = None;
    }

    /// Lagrangian gradient for the current sweep and multipliers.
    fn gradient(sweep: &Sweep, nu: &[f64], m: usize, q: usize) -> Vec<f64> {
        let nn = sweep.mass.len();
        let npi = sweep.g.len();
        let mut gr = vec![0.0; nn * m + npi];
        for k in 0..nn {
            for i in 0..m {
                let mut v = sweep.g_j[k * m + i];
                for c in 0..q {
                    v += sweep.g_psi[(k * q + c) * m + i] * nu[c];
                }
                gr[k * m + i] = v;
            }
        }
        for i in 0..npi {
            let mut v = sweep.g[i];
            for c in 0..q {
                v += sweep.m_mat[c * npi + i] * nu[c];
            }
            gr[nn * m + i] = v;
        }
        gr
    }

    fn apply_h0(sweep: &Sweep, w: &Weights, m: usize, v: &[f64], out: &mut [f64]) {
        let nn = sweep.mass.len();
        let mmax = sweep.mass.iter().fold(0.0f64, |a, b| a.max(*b));
        for k in 0..nn {
            let wk = sweep.mass[k];
            for i in 0..m {
                out[k * m + i] = if wk <= MASS_EPS * mmax {
                    0.0
                } else {
                    (0..m)
                        .map(|j| w.u[(k * m + i) * m + j] * v[k * m + j])
                        .sum::<f64>()
                        / wk
                };
            }
        }
        for i in 0..sweep.g.len() {
            out[nn * m + i] = w.v[i] * v[nn * m + i];
        }
    }

    /// Record the gradient at the new iterate (call once per iteration
    /// before [`Lbfgs::direction`]); forms the (s, y) pair of the last step.
    pub fn observe(&mut self, sweep: &Sweep, nu: &[f64], m: usize, q: usize) {
        if !self.enabled() {
            return;
        }
        let g = Self::gradient(sweep, nu, m, q);
        if let (Some(g0), Some(s)) = (self.last_grad.take(), self.last_step.take())
            && g0.len() == g.len()
            && s.len() == g.len()
        {
            let y: Vec<f64> = g.iter().zip(&g0).map(|(a, b)| a - b).collect();
            let sy: f64 = s.iter().zip(&y).map(|(a, b)| a * b).sum();
            let ss: f64 = s.iter().map(|a| a * a).sum::<f64>().sqrt();
            let yy: f64 = y.iter().map(|a| a * a).sum::<f64>().sqrt();
            if sy > 1e-10 * ss * yy && sy.is_finite() {
                self.s.push(s);
                self.y.push(y);
                if self.s.len() > self.mem {
                    self.s.remove(0);
                    self.y.remove(0);
                }
            }
        } else if self.s.first().is_some_and(|s| s.len() != g.len()) {
            self.s.clear();
            self.y.clear();
        }
        self.last_grad = Some(g);
    }

    /// Remember the accepted step (node-major du, then dpi).
    pub fn accepted(&mut self, du: &[f64], dpi: &[f64], scale: f64) {
        if !self.enabled() {
            return;
        }
        let mut s: Vec<f64> = du.iter().map(|v| v * scale).collect();
        s.extend(dpi.iter().map(|v| v * scale));
        self.last_step = Some(s);
    }

    /// Quasi-Newton cost direction (du, dpi) projected on the constraint
    /// tangent space, and its predicted Lagrangian change (negative), or
    /// `None` when no descent direction results (caller falls back to the
    /// steepest-descent correction).
    pub fn direction(
        &mut self,
        sweep: &Sweep,
        w: &Weights,
        inf: &Influence,
        m: usize,
        q: usize,
    ) -> Option<(Vec<f64>, Vec<f64>, f64)> {
        if !self.enabled() || self.s.is_empty() {
            return None;
        }
        let g = self.last_grad.clone()?;
        let nz = g.len();
        let k = self.s.len();
        let mut qv = g.clone();
        let mut alphas = vec![0.0; k];
        let rho: Vec<f64> = (0..k)
            .map(|i| {
                1.0 / self.s[i]
                    .iter()
                    .zip(&self.y[i])
                    .map(|(a, b)| a * b)
                    .sum::<f64>()
            })
            .collect();
        for i in (0..k).rev() {
            let a: f64 = rho[i] * self.s[i].iter().zip(&qv).map(|(x, y)| x * y).sum::<f64>();
            alphas[i] = a;
            for (qq, yy) in qv.iter_mut().zip(&self.y[i]) {
                *qq -= a * yy;
            }
        }
        let mut r = vec![0.0; nz];
        Self::apply_h0(sweep, w, m, &qv, &mut r);
        // scale H0 by s^T y / y^T H0 y of the newest pair
        let mut hy = vec![0.0; nz];
        Self::apply_h0(sweep, w, m, &self.y[k - 1], &mut hy);
        let yhy: f64 = self.y[k - 1].iter().zip(&hy).map(|(a, b)| a * b).sum();
        if yhy > 0.0 {
            let gamma = 1.0 / (rho[k - 1] * yhy);
            for v in r.iter_mut() {
                *v *= gamma;
            }
        }
        for i in 0..k {
            let b: f64 = rho[i] * self.y[i].iter().zip(&r).map(|(x, y)| x * y).sum::<f64>();
            for (rr, ss) in r.iter_mut().zip(&self.s[i]) {
                *rr += ss * (alphas[i] - b);
            }
        }
        let mut d: Vec<f64> = r.iter().map(|v| -v).collect();
        // project on the constraint tangent space (as Eq V.54): d -= H0 G_Psi^T B dPsi(d)
        let nn = sweep.mass.len();
        let npi = sweep.g.len();
        if q > 0 {
            let mut dpsi = vec![0.0; q];
            for c in 0..q {
                let mut acc = 0.0;
                for kk in 0..nn {
                    for i in 0..m {
                        acc += sweep.g_psi[(kk * q + c) * m + i] * d[kk * m + i];
                    }
                }
                for i in 0..npi {
                    acc += sweep.m_mat[c * npi + i] * d[nn * m + i];
                }
                dpsi[c] = acc;
            }
            let bd: Vec<f64> = (0..q)
                .map(|c| (0..q).map(|e| inf.b[c * q + e] * dpsi[e]).sum())
                .collect();
            let mut corr = vec![0.0; nz];
            for kk in 0..nn {
                for i in 0..m {
                    corr[kk * m + i] = (0..q)
                        .map(|c| sweep.g_psi[(kk * q + c) * m + i] * bd[c])
                        .sum();
                }
            }
            for i in 0..npi {
                corr[nn * m + i] = (0..q).map(|c| sweep.m_mat[c * npi + i] * bd[c]).sum();
            }
            let mut hc = vec![0.0; nz];
            Self::apply_h0(sweep, w, m, &corr, &mut hc);
            for (dd, h) in d.iter_mut().zip(&hc) {
                *dd -= h;
            }
        }
        let slope: f64 = g.iter().zip(&d).map(|(a, b)| a * b).sum();
        if slope.is_nan() || slope >= 0.0 || !slope.is_finite() {
            self.s.clear();
            self.y.clear();
            return None;
        }
        let dpi = d.split_off(nn * m);
        Some((d, dpi, slope))
    }
}
