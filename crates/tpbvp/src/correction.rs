//! Influence integrals, weighting matrices and the corrections of
//! Eqs V.47 and V.54-V.56.
//!
//! In node form (see [`crate::sweep`]), with lumped node masses w_k:
//!
//! ```text
//! I_psipsi = sum_k G_Psi[k] U_k G_Psi[k]^T / w_k      (Eq V.47)
//! I_psiJ   = sum_k G_Psi[k] U_k G_J[k]   / w_k
//! I_JJ     = sum_k G_J[k]^T U_k G_J[k]   / w_k
//! B = (I_psipsi + M V M^T)^-1,   C = I_psiJ + M V g
//! du_k = -U_k / w_k (G_Psi[k]^T B C_psi Psi + C_J (G_J[k] - G_Psi[k]^T B C))   (Eq V.54)
//! dt_s = -V (M^T B C_psi Psi + C_J (g - M^T B C))                              (Eq V.55)
//! C_J  = -(dJ_s + C^T B C_psi Psi) / (I_JJ + g^T V g - C^T B C)                 (Eq V.56)
//! ```
//!
//! G/w_k is the node value of H_u (resp. Lambda^T f_u), so these are the
//! seed's integrals evaluated with the quadrature of the sweep; the first-order
//! changes are exactly dJ = dJ_s and dPsi = -C_psi Psi. The optimality measure
//! is Q = I_JJ + g^T V g - C^T B C >= 0, the squared U/V-norm of the gradient
//! projected on the constraint tangent space; nu = -B C are the multiplier
//! estimates (J + nu^T Psi is stationary at the optimum).

use nalgebra::DMatrix;

use crate::control::ControlHistory;
use crate::penalty::Penalties;
use crate::problem::{Problem, Scales};
use crate::sweep::Sweep;

/// How the control weighting matrix U is formed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Weighting {
    /// U = diag(u_ref^2) * t_ref / J_ref at every node (plain steepest descent).
    Identity,
    /// U = (H_uu)^-1 formed with the multiplier-combined costate
    /// lambda + Lambda nu (min-H, Dickmanns Eqs 72-75 after Gottlieb);
    /// eigenvalues are made positive and floored at `floor` times the
    /// identity weighting's inverse. Falls back to identity where the problem
    /// provides no H_uu.
    MinH {
        /// Eigenvalue floor relative to the identity weighting.
        floor: f64,
    },
}

/// Weighting matrices U (per node, m x m) and V (diagonal, per switch time
/// and parameter).
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    /// U per node, node-major m x m blocks.
    pub u: Vec<f64>,
    /// Diagonal of V.
    pub v: Vec<f64>,
}

impl Weights {
    /// Identity-type weights from the reference scales.
    pub fn identity(scales: &Scales, n_nodes: usize) -> Weights {
        let m = scales.controls.len();
        let mut blk = vec![0.0; m * m];
        for i in 0..m {
            blk[i * m + i] =
                scales.controls[i] * scales.controls[i] * scales.time / scales.cost.abs();
        }
        let mut u = Vec::with_capacity(n_nodes * m * m);
        for _ in 0..n_nodes {
            u.extend_from_slice(&blk);
        }
        let v = scales
            .params
            .iter()
            .map(|p| p * p / scales.cost.abs())
            .collect();
        Weights { u, v }
    }

    /// Recompute U for the current sweep with the given weighting; `nu` are
    /// the multiplier estimates used to combine lambda and Lambda for min-H.
    ///
    /// Active inequality penalties K max(0, c)^2 (Eq V.9) add their
    /// Gauss-Newton curvature 2 K c_u^T c_u to H_uu.
    #[allow(clippy::too_many_arguments)]
    pub fn update_u<P: Problem + ?Sized>(
        &mut self,
        p: &P,
        scales: &Scales,
        sweep: &Sweep,
        ctrl: &ControlHistory,
        nu: &[f64],
        gains: Penalties<'_>,
        weighting: Weighting,
    ) {
        let m = ctrl.m();
        let nn = ctrl.n_nodes();
        let n = p.n_states();
        let q = p.n_constraints();
        let ni = p.n_inequalities();
        let mut cval = vec![0.0; ni];
        let mut cx = vec![0.0; ni * n];
        let mut cu = vec![0.0; ni * m];
        self.u.resize(nn * m * m, 0.0);
        let ident: Vec<f64> = (0..m)
            .map(|i| scales.controls[i] * scales.controls[i] * scales.time / scales.cost.abs())
            .collect();
        let mut lam = vec![0.0; n];
        let mut huu = vec![0.0; m * m];
        for k in 0..nn {
            let blk = &mut self.u[k * m * m..(k + 1) * m * m];
            blk.fill(0.0);
            let mut done = false;
            if let Weighting::MinH { floor } = weighting {
                let b = sweep.node_boundary.get(k).copied().unwrap_or(0);
                let lb = sweep.lambda(b);
                let big = sweep.big_lambda(b);
                for i in 0..n {
                    let mut s = lb[i];
                    for c in 0..q {
                        s += big[i * q + c] * nu[c];
                    }
                    lam[i] = s;
                }
                huu.fill(0.0);
                let t = ctrl.node_time(k).min(sweep.tau);
                if p.hamiltonian_uu(
                    t,
                    sweep.state(b),
                    ctrl.node(k),
                    sweep.phase_at(b),
                    &lam,
                    &mut huu,
                ) && huu.iter().all(|v| v.is_finite())
                {
                    if ni > 0 {
                        let (x, u, ph) = (sweep.state(b), ctrl.node(k), sweep.phase_at(b));
                        cval.fill(0.0);
                        cx.fill(0.0);
                        cu.fill(0.0);
                        p.inequalities(t, x, u, ph, &mut cval);
                        p.inequality_jacobians(t, x, u, ph, &mut cx, &mut cu);
                        for j in 0..ni {
                            let sj = gains.shift_at_node(j, k);
                            if cval[j] + sj > 0.0 {
                                let kj = 2.0 * gains.gains().get(j).copied().unwrap_or(0.0);
                                for a in 0..m {
                                    for bb in 0..m {
                                        huu[a * m + bb] += kj * cu[j * m + a] * cu[j * m + bb];
                                    }
                                }
                            }
                        }
                    }
                    if m == 1 {
                        let hmin = floor / ident[0];
                        blk[0] = 1.0 / huu[0].abs().max(hmin);
                    } else {
                        let mut h = DMatrix::from_row_slice(m, m, &huu);
                        h = (&h + h.transpose()) * 0.5;
                        let eig = h.symmetric_eigen();
                        let mut inv = DMatrix::zeros(m, m);
                        for e in 0..m {
                            let hmin = floor / ident[e];
                            let lam_e = eig.eigenvalues[e].abs().max(hmin);
                            let v = eig.eigenvectors.column(e);
                            inv += v * v.transpose() / lam_e;
                        }
                        for i in 0..m {
                            for j in 0..m {
                                blk[i * m + j] = inv[(i, j)];
                            }
                        }
                    }
                    done = true;
                }
            }
            if !done {
                for i in 0..m {
                    blk[i * m + i] = ident[i];
                }
            }
        }
    }
}

/// Influence integrals and derived quantities of Eq V.47.
#[derive(Debug, Clone, PartialEq)]
pub struct Influence {
    /// I_psipsi (q x q).
    pub i_psipsi: Vec<f64>,
    /// I_psiJ (q).
    pub i_psij: Vec<f64>,
    /// I_JJ.
    pub i_jj: f64,
    /// B = (I_psipsi + M V M^T)^-1 (q x q).
    pub b: Vec<f64>,
    /// C = I_psiJ + M V g (q).
    pub c: Vec<f64>,
    /// g^T V g.
    pub gvg: f64,
    /// Optimality measure Q = I_JJ + g^T V g - C^T B C.
    pub optimality: f64,
    /// Multiplier estimates nu = -B C.
    pub nu: Vec<f64>,
}

/// A computed correction (Eqs V.54, V.55).
#[derive(Debug, Clone, PartialEq)]
pub struct Correction {
    /// delta u per node (nodes x m); zero at nodes outside [0, tau].
    pub du: Vec<f64>,
    /// delta of switch times then parameters.
    pub dpi: Vec<f64>,
    /// C_J used (Eq V.56).
    pub c_j: f64,
    /// Predicted first-order cost change (= dJ_s).
    pub dj_pred: f64,
    /// Predicted first-order constraint change (= -C_psi Psi).
    pub dpsi_pred: Vec<f64>,
}

const MASS_EPS: f64 = 1e-12;

/// Compute the influence integrals for the current sweep and weights.
pub fn influence(sweep: &Sweep, w: &Weights, m: usize, q: usize) -> Influence {
    let nn = sweep.mass.len();
    let npi = sweep.g.len();
    let mut ipp = vec![0.0; q * q];
    let mut ipj = vec![0.0; q];
    let mut ijj = 0.0;
    let mut ug = vec![0.0; m];
    let mut ugp = vec![0.0; q * m];
    let spacing_mass = sweep.mass.iter().fold(0.0f64, |a, b| a.max(*b));
    for k in 0..nn {
        let wk = sweep.mass[k];
        if wk <= MASS_EPS * spacing_mass {
            continue;
        }
        let uk = &w.u[k * m * m..(k + 1) * m * m];
        let gj = &sweep.g_j[k * m..(k + 1) * m];
        let gp = &sweep.g_psi[k * q * m..(k + 1) * q * m];
        for i in 0..m {
            ug[i] = (0..m).map(|j| uk[i * m + j] * gj[j]).sum::<f64>() / wk;
            for c in 0..q {
                ugp[c * m + i] = (0..m).map(|j| uk[i * m + j] * gp[c * m + j]).sum::<f64>() / wk;
            }
        }
        ijj += (0..m).map(|i| gj[i] * ug[i]).sum::<f64>();
        for c in 0..q {
            ipj[c] += (0..m).map(|i| gp[c * m + i] * ug[i]).sum::<f64>();
            for d in 0..q {
                ipp[c * q + d] += (0..m).map(|i| gp[c * m + i] * ugp[d * m + i]).sum::<f64>();
            }
        }
    }
    let mut a = DMatrix::from_row_slice(q, q, &ipp);
    let mut cvec = ipj.clone();
    let mut gvg = 0.0;
    for i in 0..npi {
        let vi = w.v[i];
        gvg += sweep.g[i] * vi * sweep.g[i];
        for c in 0..q {
            let mci = sweep.m_mat[c * npi + i];
            cvec[c] += mci * vi * sweep.g[i];
            for d in 0..q {
                a[(c, d)] += mci * vi * sweep.m_mat[d * npi + i];
            }
        }
    }
    let b = invert_spd(&a);
    let mut bc = vec![0.0; q];
    for c in 0..q {
        bc[c] = (0..q).map(|d| b[(c, d)] * cvec[d]).sum();
    }
    // Q = I_JJ + g^T V g - C^T B C, evaluated without cancellation as the
    // squared U/V-norm of the projected gradient G_J + G_Psi^T nu, g + M^T nu
    // (identical in exact arithmetic since nu = -B C).
    let mut optimality = 0.0;
    let mut pg = vec![0.0; m];
    for k in 0..nn {
        let wk = sweep.mass[k];
        if wk <= MASS_EPS * spacing_mass {
            continue;
        }
        let uk = &w.u[k * m * m..(k + 1) * m * m];
        let gj = &sweep.g_j[k * m..(k + 1) * m];
        let gp = &sweep.g_psi[k * q * m..(k + 1) * q * m];
        for i in 0..m {
            pg[i] = gj[i] - (0..q).map(|c| gp[c * m + i] * bc[c]).sum::<f64>();
        }
        for i in 0..m {
            for j in 0..m {
                optimality += pg[i] * uk[i * m + j] * pg[j] / wk;
            }
        }
    }
    for i in 0..npi {
        let r = sweep.g[i]
            - (0..q)
                .map(|c| sweep.m_mat[c * npi + i] * bc[c])
                .sum::<f64>();
        optimality += r * w.v[i] * r;
    }
    Influence {
        i_psipsi: ipp,
        i_psij: ipj,
        i_jj: ijj,
        b: (0..q * q)
            .map(|i| b[(i / q.max(1), i % q.max(1))])
            .collect(),
        c: cvec,
        gvg,
        optimality,
        nu: bc.iter().map(|v| -v).collect(),
    }
}

/// Inverse of a symmetric positive semi-definite matrix with a small
/// Tikhonov shift when it is (nearly) singular.
fn invert_spd(a: &DMatrix<f64>) -> DMatrix<f64> {
    let q = a.nrows();
    if q == 0 {
        return DMatrix::zeros(0, 0);
    }
    let sym = (a + a.transpose()) * 0.5;
    let scale = (0..q)
        .map(|i| sym[(i, i)].abs())
        .fold(0.0f64, f64::max)
        .max(1e-300);
    for shift in [0.0, 1e-14, 1e-12, 1e-10, 1e-8, 1e-6] {
        let mut s = sym.clone();
        for i in 0..q {
            s[(i, i)] += shift * scale;
        }
        if let Some(ch) = s.cholesky() {
            let d = ch.l().diagonal();
            let dmin = d.iter().fold(f64::INFINITY, |acc, v| acc.min(*v));
            let dmax = d.iter().fold(0.0f64, |acc, v| acc.max(*v));
            if dmin > 1e-8 * dmax {
                return ch.inverse();
            }
        }
    }
    let mut s = sym;
    for i in 0..q {
        s[(i, i)] += 1e-6 * scale;
    }
    s.pseudo_inverse(1e-300)
        .unwrap_or_else(|_| DMatrix::zeros(q, q))
}

/// Corrections of Eqs V.54-V.55 for a given C_J and constraint-correction
/// weights C_psi (diagonal).
pub fn correction_with_gain(
    sweep: &Sweep,
    w: &Weights,
    inf: &Influence,
    m: usize,
    c_j: f64,
    c_psi: &[f64],
) -> Correction {
    let q = inf.c.len();
    let nn = sweep.mass.len();
    let npi = sweep.g.len();
    let mut cpsi_psi = vec![0.0; q];
    for c in 0..q {
        cpsi_psi[c] = c_psi[c] * sweep.psi[c];
    }
    let bpsi: Vec<f64> = (0..q)
        .map(|c| (0..q).map(|d| inf.b[c * q + d] * cpsi_psi[d]).sum())
        .collect();
    let bc: Vec<f64> = inf.nu.iter().map(|v| -v).collect();
    let mut du = vec![0.0; nn * m];
    let spacing_mass = sweep.mass.iter().fold(0.0f64, |a, b| a.max(*b));
    let mut r = vec![0.0; m];
    for k in 0..nn {
        let wk = sweep.mass[k];
        if wk <= MASS_EPS * spacing_mass {
            continue;
        }
        let uk = &w.u[k * m * m..(k + 1) * m * m];
        let gj = &sweep.g_j[k * m..(k + 1) * m];
        let gp = &sweep.g_psi[k * q * m..(k + 1) * q * m];
        for i in 0..m {
            let mut s = c_j * gj[i];
            for c in 0..q {
                s += gp[c * m + i] * (bpsi[c] - c_j * bc[c]);
            }
            r[i] = s / wk;
        }
        for i in 0..m {
            du[k * m + i] = -(0..m).map(|j| uk[i * m + j] * r[j]).sum::<f64>();
        }
    }
    let mut dpi = vec![0.0; npi];
    for i in 0..npi {
        let mut s = c_j * sweep.g[i];
        for c in 0..q {
            s += sweep.m_mat[c * npi + i] * (bpsi[c] - c_j * bc[c]);
        }
        dpi[i] = -w.v[i] * s;
    }
    let cbpsi: f64 = (0..q).map(|c| inf.c[c] * bpsi[c]).sum();
    Correction {
        du,
        dpi,
        c_j,
        dj_pred: -(cbpsi + c_j * inf.optimality),
        dpsi_pred: cpsi_psi.iter().map(|v| -v).collect(),
    }
}

/// Corrections for a requested cost change `dj_s` (Eq V.56 gives C_J).
pub fn correction_for_request(
    sweep: &Sweep,
    w: &Weights,
    inf: &Influence,
    m: usize,
    dj_s: f64,
    c_psi: &[f64],
) -> Correction {
    let q = inf.c.len();
    let mut cbpsi = 0.0;
    for c in 0..q {
        for d in 0..q {
            cbpsi += inf.c[c] * inf.b[c * q + d] * c_psi[d] * sweep.psi[d];
        }
    }
    let c_j = if inf.optimality > 0.0 {
        -(dj_s + cbpsi) / inf.optimality
    } else {
        0.0
    };
    correction_with_gain(sweep, w, inf, m, c_j, c_psi)
}
