//! The forward-backward sweep.
//!
//! *Forward*: integrate x (and the running-cost quadrature) from x0(p) on the
//! grid of control nodes split at the switch times, until the cutoff
//! Omega(t, x) = 0 (Eq V.40), located within the step.
//!
//! *Backward*: integrate the costate lambda (Eq V.42) and the constraint
//! adjoints Lambda (n x q, Eq V.45) from the transversality conditions at
//! the cutoff (Eqs V.43, V.46, with the time partials phi_t, Omega_t, Psi_t
//! for time cutoffs):
//!
//! ```text
//! Omegadot = Omega_x f + Omega_t
//! lambda(tau)   = phi_x^T - (phi_x f + phi_t + L) / Omegadot * Omega_x^T
//! Lambda(tau)   = Psi_x^T - Omega_x^T (Psi_x f + Psi_t)^T / Omegadot
//! ```
//!
//! and assemble the first-order sensitivities of the discretised problem:
//! for every control node k (hat function phi_k),
//! `G_J[k] = integral of H_u phi_k dt` with `H_u = L_u + lambda^T f_u`, and
//! `G_Psi[k] = integral of Lambda^T f_u phi_k dt`, by Simpson's rule per
//! step (midpoint values by cubic Hermite interpolation); for every switch
//! time the terms of Eq V.47, `g_i = -(H+ - H-)` and
//! `M_i = -Lambda^T (f+ - f-)` (H including L), and for every initial-state
//! parameter `g = lambda(0)^T dx0/dp`, `M = Lambda(0)^T dx0/dp`. Then, to
//! first order, `dJ = sum_k G_J[k] . du_k + g . dpi` and
//! `dPsi = sum_k G_Psi[k] du_k + M dpi`.

use crate::control::ControlHistory;
use crate::error::IntegrationError;
use crate::integrate::{
    Dp45Work, Method, Rk4Work, dp45_dense, dp45_step, hermite, illinois, rk4_step,
};
use crate::penalty::Penalties;
use crate::problem::Problem;

/// One forward integration step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRec {
    /// Start time.
    pub t0: f64,
    /// Length.
    pub h: f64,
    /// Phase (number of switch times at or before `t0`).
    pub phase: usize,
    /// Control segment (between nodes `seg` and `seg + 1`).
    pub seg: usize,
}

/// Scratch for right-hand-side and Jacobian evaluations.
#[derive(Debug, Clone)]
struct EvalScratch {
    u: Vec<f64>,
    c: Vec<f64>,
    cx: Vec<f64>,
    cu: Vec<f64>,
    fevals: usize,
    jevals: usize,
}

/// Jacobians at one point.
#[derive(Debug, Clone)]
struct JacBuf {
    t: f64,
    phase: usize,
    valid: bool,
    fx: Vec<f64>,
    fu: Vec<f64>,
    lx: Vec<f64>,
    lu: Vec<f64>,
}

impl JacBuf {
    fn new(n: usize, m: usize) -> Self {
        JacBuf {
            t: f64::NAN,
            phase: 0,
            valid: false,
            fx: vec![0.0; n * n],
            fu: vec![0.0; n * m],
            lx: vec![0.0; n],
            lu: vec![0.0; m],
        }
    }
}

/// Running cost including the inequality penalties of Eq V.9,
/// `L + sum_j K_j [max(0, c_j + s_j)^2 - s_j^2]` ([`Penalties::term`]; no
/// shift: `K_j max(0, c_j)^2`), at time t in control segment `seg`.
#[allow(clippy::too_many_arguments)]
fn running<P: Problem + ?Sized>(
    p: &P,
    pen: Penalties<'_>,
    seg: usize,
    u: &[f64],
    c: &mut [f64],
    t: f64,
    x: &[f64],
    phase: usize,
) -> f64 {
    let mut l = p.running_cost(t, x, u, phase);
    if !c.is_empty() {
        c.fill(0.0);
        p.inequalities(t, x, u, phase, c);
        for (j, cj) in c.iter().enumerate() {
            let s = pen.shift_in_segment(j, seg, t);
            l += pen.term(j, *cj, s).0;
        }
    }
    l
}

#[allow(clippy::too_many_arguments)]
fn rhs<P: Problem + ?Sized>(
    p: &P,
    ctrl: &ControlHistory,
    gains: Penalties<'_>,
    sc: &mut EvalScratch,
    seg: usize,
    phase: usize,
    t: f64,
    y: &[f64],
    out: &mut [f64],
) {
    let n = y.len() - 1;
    ctrl.eval_in_segment(seg, t, &mut sc.u);
    p.dynamics(t, &y[..n], &sc.u, phase, &mut out[..n]);
    out[n] = running(p, gains, seg, &sc.u, &mut sc.c, t, &y[..n], phase);
    sc.fevals += 1;
}

#[allow(clippy::too_many_arguments)]
fn jacobians<P: Problem + ?Sized>(
    p: &P,
    ctrl: &ControlHistory,
    gains: Penalties<'_>,
    sc: &mut EvalScratch,
    seg: usize,
    phase: usize,
    t: f64,
    x: &[f64],
    jb: &mut JacBuf,
) {
    let n = x.len();
    let m = sc.u.len();
    ctrl.eval_in_segment(seg, t, &mut sc.u);
    jb.fx.fill(0.0);
    jb.fu.fill(0.0);
    jb.lx.fill(0.0);
    jb.lu.fill(0.0);
    p.dynamics_jacobians(t, x, &sc.u, phase, &mut jb.fx, &mut jb.fu);
    p.running_cost_gradients(t, x, &sc.u, phase, &mut jb.lx, &mut jb.lu);
    let ni = sc.c.len();
    if ni > 0 {
        sc.c.fill(0.0);
        sc.cx.fill(0.0);
        sc.cu.fill(0.0);
        p.inequalities(t, x, &sc.u, phase, &mut sc.c);
        p.inequality_jacobians(t, x, &sc.u, phase, &mut sc.cx, &mut sc.cu);
        for j in 0..ni {
            let s = gains.shift_in_segment(j, seg, t);
            let w = gains.term(j, sc.c[j], s).1;
            if w != 0.0 {
                for i in 0..n {
                    jb.lx[i] += w * sc.cx[j * n + i];
                }
                for i in 0..m {
                    jb.lu[i] += w * sc.cu[j * m + i];
                }
            }
        }
    }
    jb.t = t;
    jb.phase = phase;
    jb.valid = true;
    sc.jevals += 1;
}

/// Adjoint right-hand side: lambda' = -f_x^T lambda - L_x^T (Eq V.42),
/// Lambda' = -f_x^T Lambda (Eq V.45); z = [lambda (n); Lambda (n x q, row-major)].
fn adjoint_rhs(n: usize, q: usize, jb: &JacBuf, z: &[f64], out: &mut [f64]) {
    for i in 0..n {
        let mut s = -jb.lx[i];
        for r in 0..n {
            s -= jb.fx[r * n + i] * z[r];
        }
        out[i] = s;
    }
    let lam = &z[n..];
    let o = &mut out[n..];
    for i in 0..n {
        for c in 0..q {
            let mut s = 0.0;
            for r in 0..n {
                s -= jb.fx[r * n + i] * lam[r * q + c];
            }
            o[i * q + c] = s;
        }
    }
}

/// Scratch of the discrete RK4 adjoint.
#[derive(Debug, Clone)]
struct DiscreteWork {
    y: [Vec<f64>; 4],
    k: [Vec<f64>; 4],
    jac: [JacBuf; 4],
    kbar: [Vec<f64>; 4],
    s: [Vec<f64>; 4],
}

impl DiscreteWork {
    fn new(n1: usize, n: usize, m: usize, nz: usize) -> Self {
        DiscreteWork {
            y: std::array::from_fn(|_| vec![0.0; n1]),
            k: std::array::from_fn(|_| vec![0.0; n1]),
            jac: std::array::from_fn(|_| JacBuf::new(n, m)),
            kbar: std::array::from_fn(|_| vec![0.0; nz]),
            s: std::array::from_fn(|_| vec![0.0; nz]),
        }
    }
}

/// s = J^T kbar for the adjoint layout [lambda; Lambda], plus L_x times the
/// quadrature weight `wl` on the lambda part.
fn stage_transpose(n: usize, q: usize, jb: &JacBuf, kbar: &[f64], wl: f64, s: &mut [f64]) {
    for i in 0..n {
        let mut acc = jb.lx[i] * wl;
        for r in 0..n {
            acc += jb.fx[r * n + i] * kbar[r];
        }
        s[i] = acc;
        for c in 0..q {
            let mut a2 = 0.0;
            for r in 0..n {
                a2 += jb.fx[r * n + i] * kbar[n + r * q + c];
            }
            s[n + i * q + c] = a2;
        }
    }
}

/// Exact adjoint of one RK4 step: from z(b) = `zb` computes z(a) = `za` and
/// adds the step's contributions to the node gradients.
#[allow(clippy::too_many_arguments)]
fn discrete_rk4_step<P: Problem + ?Sized>(
    p: &P,
    ctrl: &ControlHistory,
    gains: Penalties<'_>,
    sc: &mut EvalScratch,
    st: StepRec,
    ya: &[f64],
    k1: &[f64],
    k23: Option<&[f64]>,
    zb: &[f64],
    za: &mut [f64],
    w: &mut DiscreteWork,
    g_j: &mut [f64],
    g_psi: &mut [f64],
    dims: (usize, usize, usize),
) {
    let (n, m, q) = dims;
    let n1 = n + 1;
    let nz = zb.len();
    let (a, h) = (st.t0, st.h);
    let ts = [a, a + 0.5 * h, a + 0.5 * h, a + h];
    let cs = [0.0, 0.5 * h, 0.5 * h, h];
    let bw = [h / 6.0, h / 3.0, h / 3.0, h / 6.0];
    // stage states
    w.y[0].copy_from_slice(ya);
    w.k[0].copy_from_slice(k1);
    if let Some(k23) = k23 {
        // stage derivatives recorded by the forward step: no re-evaluation
        w.k[1].copy_from_slice(&k23[..n1]);
        w.k[2].copy_from_slice(&k23[n1..2 * n1]);
    }
    for i in 1..4 {
        let (prev, rest) = w.k.split_at_mut(i);
        for r in 0..n1 {
            w.y[i][r] = ya[r] + cs[i] * prev[i - 1][r];
        }
        if k23.is_none() && i < 3 {
            rhs(
                p,
                ctrl,
                gains,
                sc,
                st.seg,
                st.phase,
                ts[i],
                &w.y[i],
                &mut rest[0],
            );
        }
    }
    for i in 0..4 {
        jacobians(
            p,
            ctrl,
            gains,
            sc,
            st.seg,
            st.phase,
            ts[i],
            &w.y[i][..n],
            &mut w.jac[i],
        );
    }
    // backward recurrence over the stages
    for i in (0..4).rev() {
        {
            let (lo, hi) = w.s.split_at_mut(i + 1);
            let kb = &mut w.kbar[i];
            for r in 0..nz {
                kb[r] = bw[i] * zb[r];
            }
            if i < 3 {
                let c_next = cs[i + 1];
                let s_next = &hi[0];
                for r in 0..nz {
                    kb[r] += c_next * s_next[r];
                }
            }
            stage_transpose(n, q, &w.jac[i], kb, bw[i], &mut lo[i]);
        }
    }
    for r in 0..nz {
        za[r] = zb[r] + w.s[0][r] + w.s[1][r] + w.s[2][r] + w.s[3][r];
    }
    // node gradients: du(t_i) = phi_k(t_i) du_k + phi_k+1(t_i) du_k+1
    if m > 0 {
        let spacing = ctrl.spacing();
        let t_next = ctrl.node_time(st.seg + 1);
        for i in 0..4 {
            let jb = &w.jac[i];
            let kb = &w.kbar[i];
            let phi0 = ((t_next - ts[i]) / spacing).clamp(0.0, 1.0);
            for (node, phi) in [(st.seg, phi0), (st.seg + 1, 1.0 - phi0)] {
                for iu in 0..m {
                    let mut gj = jb.lu[iu] * bw[i];
                    for r in 0..n {
                        gj += jb.fu[r * m + iu] * kb[r];
                    }
                    g_j[node * m + iu] += phi * gj;
                    for c in 0..q {
                        let mut gp = 0.0;
                        for r in 0..n {
                            gp += jb.fu[r * m + iu] * kb[n + r * q + c];
                        }
                        g_psi[(node * q + c) * m + iu] += phi * gp;
                    }
                }
            }
        }
    }
}

/// Preallocated workspace and results of one forward-backward sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    n: usize,
    m: usize,
    q: usize,
    ns: usize,
    np: usize,
    n1: usize,
    nz: usize,
    /// Forward steps.
    pub steps: Vec<StepRec>,
    /// States (and running-cost quadrature, last component) at step
    /// boundaries: `(steps + 1) x (n + 1)`.
    pub ys: Vec<f64>,
    /// Derivatives at step starts, `steps x (n + 1)`.
    pub fa: Vec<f64>,
    /// Derivatives at step ends, `steps x (n + 1)`.
    pub fb: Vec<f64>,
    /// RK4 stage derivatives `(k2, k3)` of every step, `steps x 2 (n + 1)`
    /// (filled for [`Method::Rk4Discrete`] only: the exact discrete adjoint
    /// rebuilds the stage states from them instead of re-evaluating f).
    pub stages: Vec<f64>,
    /// `[lambda; Lambda]` at step boundaries: `(steps + 1) x n (1 + q)`.
    pub z: Vec<f64>,
    /// Cutoff time tau.
    pub tau: f64,
    /// Cost J (Eq V.39) including penalty terms.
    pub cost: f64,
    /// Terminal constraint values Psi (Eq V.44).
    pub psi: Vec<f64>,
    /// Node gradients G_J (nodes x m).
    pub g_j: Vec<f64>,
    /// Node gradients G_Psi (nodes x q x m).
    pub g_psi: Vec<f64>,
    /// Node masses: integral of the hat function over [0, tau].
    pub mass: Vec<f64>,
    /// Parameter gradient g (switch times, then parameters) (Eq V.47).
    pub g: Vec<f64>,
    /// Parameter constraint sensitivities M (q x n_pi, row-major) (Eq V.47).
    pub m_mat: Vec<f64>,
    /// Boundary index of each node (nodes beyond tau map to the last boundary).
    pub node_boundary: Vec<usize>,
    /// Boundaries at which a state-triggered switching condition fired.
    pub events: Vec<usize>,
    /// Right-hand-side evaluations since creation.
    pub fevals: usize,
    /// Jacobian evaluations since creation.
    pub jevals: usize,
    sc: EvalScratch,
    y: Vec<f64>,
    y1: Vec<f64>,
    k1: Vec<f64>,
    fbuf: Vec<f64>,
    tmp: Vec<f64>,
    atol: Vec<f64>,
    rk: Rk4Work,
    dp: Dp45Work,
    jac: [JacBuf; 3],
    zk: [Vec<f64>; 6],
    zdp: Dp45Work,
    zatol: Vec<f64>,
    xm: Vec<f64>,
    hu: Vec<f64>,
    lf: Vec<f64>,
    fp: Vec<f64>,
    x0p: Vec<f64>,
}

impl Sweep {
    /// Workspace for `p`.
    pub fn new<P: Problem + ?Sized>(p: &P) -> Sweep {
        let n = p.n_states();
        let m = p.n_controls();
        let q = p.n_constraints();
        let ns = p.n_switches();
        let np = p.n_params();
        let ni = p.n_inequalities();
        let n1 = n + 1;
        let nz = n * (1 + q);
        let scales = p.scales();
        let mut atol = scales.states.clone();
        atol.push(scales.cost);
        Sweep {
            n,
            m,
            q,
            ns,
            np,
            n1,
            nz,
            steps: Vec::new(),
            ys: Vec::new(),
            fa: Vec::new(),
            fb: Vec::new(),
            stages: Vec::new(),
            z: Vec::new(),
            tau: f64::NAN,
            cost: f64::NAN,
            psi: vec![0.0; q],
            g_j: Vec::new(),
            g_psi: Vec::new(),
            mass: Vec::new(),
            g: vec![0.0; ns + np],
            m_mat: vec![0.0; q * (ns + np)],
            node_boundary: Vec::new(),
            events: Vec::new(),
            fevals: 0,
            jevals: 0,
            sc: EvalScratch {
                u: vec![0.0; m],
                c: vec![0.0; ni],
                cx: vec![0.0; ni * n],
                cu: vec![0.0; ni * m],
                fevals: 0,
                jevals: 0,
            },
            y: vec![0.0; n1],
            y1: vec![0.0; n1],
            k1: vec![0.0; n1],
            fbuf: vec![0.0; n1],
            tmp: vec![0.0; n1],
            atol,
            rk: Rk4Work::new(n1),
            dp: Dp45Work::new(n1),
            jac: std::array::from_fn(|_| JacBuf::new(n, m)),
            zk: std::array::from_fn(|_| vec![0.0; nz]),
            zdp: Dp45Work::new(nz),
            zatol: vec![0.0; nz],
            xm: vec![0.0; n1],
            hu: vec![0.0; m],
            lf: vec![0.0; q * m],
            fp: vec![0.0; n],
            x0p: vec![0.0; n * np],
        }
    }

    /// Number of step boundaries.
    pub fn n_boundaries(&self) -> usize {
        self.steps.len() + 1
    }
    /// State at boundary b (length n).
    pub fn state(&self, b: usize) -> &[f64] {
        &self.ys[b * self.n1..b * self.n1 + self.n]
    }
    /// Costate lambda at boundary b (length n).
    pub fn lambda(&self, b: usize) -> &[f64] {
        &self.z[b * self.nz..b * self.nz + self.n]
    }
    /// Constraint adjoints Lambda at boundary b (n x q, row-major).
    pub fn big_lambda(&self, b: usize) -> &[f64] {
        &self.z[b * self.nz + self.n..(b + 1) * self.nz]
    }
    /// Time of boundary b.
    pub fn time(&self, b: usize) -> f64 {
        if b < self.steps.len() {
            self.steps[b].t0
        } else {
            self.tau
        }
    }
    /// Phase in force just after boundary b (the last step's phase at tau).
    pub fn phase_at(&self, b: usize) -> usize {
        let s = b.min(self.steps.len().saturating_sub(1));
        self.steps.get(s).map_or(0, |st| st.phase)
    }
    /// Total function evaluations (f and L) so far.
    pub fn total_fevals(&self) -> usize {
        self.fevals + self.sc.fevals
    }
    /// Total Jacobian evaluations so far.
    pub fn total_jevals(&self) -> usize {
        self.jevals + self.sc.jevals
    }

    /// Costate jump across a state-triggered switch at boundary `b`
    /// (see [`Problem::switch_condition`]); overwrites z(b) with z(b-).
    fn event_jump<P: Problem + ?Sized>(
        &mut self,
        p: &P,
        b: usize,
        sx: &mut [f64],
    ) -> Result<(), IntegrationError> {
        let (n, q, n1, nz) = (self.n, self.q, self.n1, self.nz);
        let t = self.time(b);
        let ph = self.steps[b - 1].phase;
        let x = &self.ys[b * n1..b * n1 + n];
        sx.fill(0.0);
        let st = p.switch_condition_gradient(t, x, ph, sx);
        let fm = &self.fb[(b - 1) * n1..b * n1];
        let fp = &self.fa[b * n1..(b + 1) * n1];
        let sdot: f64 = (0..n).map(|i| sx[i] * fm[i]).sum::<f64>() + st;
        if sdot.is_nan() || sdot.abs() <= 1e-300 {
            return Err(IntegrationError::GrazingCutoff { t, omega_dot: sdot });
        }
        let z = &mut self.z[b * nz..(b + 1) * nz];
        let dh: f64 = (fp[n] - fm[n]) + (0..n).map(|i| z[i] * (fp[i] - fm[i])).sum::<f64>();
        let dl: Vec<f64> = (0..q)
            .map(|c| {
                (0..n)
                    .map(|i| z[n + i * q + c] * (fp[i] - fm[i]))
                    .sum::<f64>()
            })
            .collect();
        for i in 0..n {
            z[i] += sx[i] * dh / sdot;
            for c in 0..q {
                z[n + i * q + c] += sx[i] * dl[c] / sdot;
            }
        }
        Ok(())
    }

    /// Forward sweep: integrate until the cutoff. Node values beyond the
    /// cutoff segment are dropped from `ctrl` (nodes are appended, holding the
    /// last value, when the trajectory runs past the last node).
    #[allow(clippy::too_many_arguments)]
    pub fn forward<'g, P: Problem + ?Sized>(
        &mut self,
        p: &P,
        ctrl: &mut ControlHistory,
        switches: &[f64],
        params: &[f64],
        gains: impl Into<Penalties<'g>>,
        method: Method,
        max_steps: usize,
    ) -> Result<(), IntegrationError> {
        let gains: Penalties<'g> = gains.into();
        let n = self.n;
        let n1 = self.n1;
        self.steps.clear();
        self.ys.clear();
        self.fa.clear();
        self.fb.clear();
        self.stages.clear();
        self.events.clear();
        let state_switching = self.ns == 0;
        p.initial_state(params, &mut self.y[..n]);
        self.y[n] = 0.0;
        if self.y.iter().any(|v| !v.is_finite()) {
            return Err(IntegrationError::NonFinite { t: 0.0 });
        }
        let mut om_prev = p.cutoff(0.0, &self.y[..n]);
        if om_prev.is_nan() || om_prev >= 0.0 {
            return Err(IntegrationError::CutoffAtStart { omega: om_prev });
        }
        self.ys.extend_from_slice(&self.y);
        let mut t = 0.0;
        let mut seg = 0usize;
        let mut next_sw = switches.iter().take_while(|&&s| s <= 0.0).count();
        let mut phase = next_sw;
        let mut have_k1 = false;
        let mut h_dp = f64::INFINITY;
        let t_max = p.max_time();
        loop {
            if seg + 2 > ctrl.n_nodes() {
                ctrl.resize_nodes(seg + 2);
            }
            let t_seg_end = ctrl.node_time(seg + 1);
            let mut b = t_seg_end;
            if next_sw < self.ns && switches[next_sw] < b {
                b = switches[next_sw];
            }
            let ctrl_r: &ControlHistory = ctrl;
            let sc = &mut self.sc;
            let mut f = |tt: f64, yy: &[f64], out: &mut [f64]| {
                rhs(p, ctrl_r, gains, sc, seg, phase, tt, yy, out)
            };
            let mut finished = false;
            let mut switched = false;
            match method {
                Method::Rk4 { max_step } | Method::Rk4Discrete { max_step } => {
                    let nsub = if max_step.is_finite() && max_step > 0.0 {
                        ((b - t) / max_step).ceil().max(1.0) as usize
                    } else {
                        1
                    };
                    let t_start = t;
                    for s in 0..nsub {
                        let a = t;
                        let bb = if s + 1 == nsub {
                            b
                        } else {
                            t_start + (s + 1) as f64 * (b - t_start) / nsub as f64
                        };
                        let mut h = bb - a;
                        if h <= 0.0 {
                            continue;
                        }
                        if !have_k1 {
                            f(a, &self.y, &mut self.k1);
                            have_k1 = true;
                        }
                        rk4_step(&mut f, a, h, &self.y, &self.k1, &mut self.y1, &mut self.rk);
                        if self.y1.iter().any(|v| !v.is_finite()) {
                            return Err(IntegrationError::NonFinite { t: bb });
                        }
                        let mut tend = bb;
                        let om = p.cutoff(bb, &self.y1[..n]);
                        if om >= 0.0 {
                            let (y, k1, rk, tmp) = (&self.y, &self.k1, &mut self.rk, &mut self.tmp);
                            let hs = illinois(
                                |hh| {
                                    rk4_step(&mut f, a, hh, y, k1, tmp, rk);
                                    p.cutoff(a + hh, &tmp[..n])
                                },
                                0.0,
                                om_prev,
                                h,
                                om,
                                1e-15 * (1.0 + a.abs()),
                            );
                            h = hs;
                            tend = a + h;
                            rk4_step(&mut f, a, h, &self.y, &self.k1, &mut self.y1, &mut self.rk);
                            finished = true;
                        } else if state_switching
                            && let Some(sb) = p.switch_condition(bb, &self.y1[..n], phase)
                            && sb >= 0.0
                        {
                            let sa = p
                                .switch_condition(a, &self.y[..n], phase)
                                .unwrap_or(-1.0)
                                .min(-0.0);
                            let (y, k1, rk, tmp) = (&self.y, &self.k1, &mut self.rk, &mut self.tmp);
                            let hs = illinois(
                                |hh| {
                                    rk4_step(&mut f, a, hh, y, k1, tmp, rk);
                                    p.switch_condition(a + hh, &tmp[..n], phase).unwrap_or(-1.0)
                                },
                                0.0,
                                sa,
                                h,
                                sb,
                                1e-15 * (1.0 + a.abs()),
                            );
                            h = hs;
                            tend = a + h;
                            rk4_step(&mut f, a, h, &self.y, &self.k1, &mut self.y1, &mut self.rk);
                            switched = true;
                        }
                        f(tend, &self.y1, &mut self.fbuf);
                        self.steps.push(StepRec {
                            t0: a,
                            h,
                            phase,
                            seg,
                        });
                        self.ys.extend_from_slice(&self.y1);
                        self.fa.extend_from_slice(&self.k1);
                        self.fb.extend_from_slice(&self.fbuf);
                        if let Method::Rk4Discrete { .. } = method {
                            let (k2, k3) = self.rk.k2_k3();
                            self.stages.extend_from_slice(k2);
                            self.stages.extend_from_slice(k3);
                        }
                        if finished {
                            break;
                        }
                        std::mem::swap(&mut self.y, &mut self.y1);
                        std::mem::swap(&mut self.k1, &mut self.fbuf);
                        if switched {
                            t = tend;
                            om_prev = p.cutoff(t, &self.y[..n]);
                            break;
                        }
                        t = bb;
                        om_prev = om;
                    }
                }
                Method::DormandPrince { rtol, atol } => {
                    let atolv = &mut self.tmp;
                    for i in 0..n1 {
                        atolv[i] = atol * self.atol[i];
                    }
                    let mut h = if h_dp.is_finite() {
                        h_dp.min(b - t)
                    } else {
                        b - t
                    };
                    while t < b {
                        let last = h >= b - t;
                        if last {
                            h = b - t;
                        }
                        if !have_k1 {
                            f(t, &self.y, &mut self.k1);
                            have_k1 = true;
                        }
                        let err = dp45_step(
                            &mut f,
                            t,
                            h,
                            &self.y,
                            &self.k1,
                            &mut self.y1,
                            rtol,
                            atolv,
                            &mut self.dp,
                        );
                        if !err.is_finite() || self.y1.iter().any(|v| !v.is_finite()) {
                            h *= 0.25;
                            if h < 1e-13 * (1.0 + t.abs()) {
                                return Err(IntegrationError::StepSizeUnderflow { t, h });
                            }
                            continue;
                        }
                        let fac = (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
                        if err > 1.0 {
                            h *= fac.min(0.9);
                            if h < 1e-13 * (1.0 + t.abs()) {
                                return Err(IntegrationError::StepSizeUnderflow { t, h });
                            }
                            continue;
                        }
                        let tend = if last { b } else { t + h };
                        let om = p.cutoff(tend, &self.y1[..n]);
                        let mut hs = tend - t;
                        if om >= 0.0 {
                            let (dp, xm) = (&self.dp, &mut self.xm);
                            let t0 = t;
                            let th = illinois(
                                |th| {
                                    dp45_dense(dp, th, xm);
                                    p.cutoff(t0 + th * hs, &xm[..n])
                                },
                                0.0,
                                om_prev,
                                1.0,
                                om,
                                1e-15,
                            );
                            dp45_dense(&self.dp, th, &mut self.y1);
                            hs *= th;
                            finished = true;
                            f(t + hs, &self.y1, &mut self.fbuf);
                        } else if state_switching
                            && let Some(sb) = p.switch_condition(tend, &self.y1[..n], phase)
                            && sb >= 0.0
                        {
                            let sa = p
                                .switch_condition(t, &self.y[..n], phase)
                                .unwrap_or(-1.0)
                                .min(-0.0);
                            let (dp, xm) = (&self.dp, &mut self.xm);
                            let t0 = t;
                            let th = illinois(
                                |th| {
                                    dp45_dense(dp, th, xm);
                                    p.switch_condition(t0 + th * hs, &xm[..n], phase)
                                        .unwrap_or(-1.0)
                                },
                                0.0,
                                sa,
                                1.0,
                                sb,
                                1e-15,
                            );
                            dp45_dense(&self.dp, th, &mut self.y1);
                            hs *= th;
                            switched = true;
                            f(t + hs, &self.y1, &mut self.fbuf);
                        } else {
                            self.fbuf.copy_from_slice(self.dp.k7());
                        }
                        self.steps.push(StepRec {
                            t0: t,
                            h: hs,
                            phase,
                            seg,
                        });
                        self.ys.extend_from_slice(&self.y1);
                        self.fa.extend_from_slice(&self.k1);
                        self.fb.extend_from_slice(&self.fbuf);
                        if finished {
                            break;
                        }
                        std::mem::swap(&mut self.y, &mut self.y1);
                        std::mem::swap(&mut self.k1, &mut self.fbuf);
                        if switched {
                            t += hs;
                            om_prev = p.cutoff(t, &self.y[..n]);
                            break;
                        }
                        om_prev = om;
                        if !last {
                            h_dp = h * fac;
                        }
                        t = tend;
                        h = h_dp.min(b - t);
                    }
                }
            }
            if finished {
                break;
            }
            if switched {
                // a state-triggered switch ends the phase inside the interval:
                // continue from the event in the next phase
                self.events.push(self.steps.len());
                phase += 1;
                have_k1 = false;
                if t > t_max {
                    return Err(IntegrationError::NoCutoff { t_max });
                }
                if self.steps.len() > max_steps {
                    return Err(IntegrationError::TooManySteps {
                        t,
                        steps: self.steps.len(),
                    });
                }
                continue;
            }
            t = b;
            if b >= t_seg_end {
                seg += 1;
            }
            if next_sw < self.ns && switches[next_sw] <= t {
                while next_sw < self.ns && switches[next_sw] <= t {
                    next_sw += 1;
                }
                phase = next_sw;
                have_k1 = false;
            }
            if t > t_max {
                return Err(IntegrationError::NoCutoff { t_max });
            }
            if self.steps.len() > max_steps {
                return Err(IntegrationError::TooManySteps {
                    t,
                    steps: self.steps.len(),
                });
            }
        }
        let last = *self.steps.last().expect("at least one step");
        ctrl.resize_nodes(last.seg + 2);
        self.tau = last.t0 + last.h;
        let s = self.steps.len();
        let yt = &self.ys[s * n1..(s + 1) * n1];
        self.cost = p.terminal_cost(self.tau, &yt[..n]) + yt[n];
        self.psi.fill(0.0);
        p.constraints(self.tau, &yt[..n], &mut self.psi);
        if !self.cost.is_finite() || self.psi.iter().any(|v| !v.is_finite()) {
            return Err(IntegrationError::NonFinite { t: self.tau });
        }
        self.fevals += self.sc.fevals;
        self.sc.fevals = 0;
        Ok(())
    }

    /// Backward sweep and gradient assembly; requires a successful
    /// [`Sweep::forward`] with the same arguments.
    #[allow(clippy::too_many_arguments)]
    pub fn backward<'g, P: Problem + ?Sized>(
        &mut self,
        p: &P,
        ctrl: &ControlHistory,
        switches: &[f64],
        params: &[f64],
        gains: impl Into<Penalties<'g>>,
        method: Method,
    ) -> Result<(), IntegrationError> {
        let gains: Penalties<'g> = gains.into();
        let (n, m, q, n1, nz) = (self.n, self.m, self.q, self.n1, self.nz);
        let s_count = self.steps.len();
        let nn = ctrl.n_nodes();
        self.z.clear();
        self.z.resize((s_count + 1) * nz, 0.0);
        self.g_j.clear();
        self.g_j.resize(nn * m, 0.0);
        self.g_psi.clear();
        self.g_psi.resize(nn * q * m, 0.0);
        self.mass.clear();
        self.mass.resize(nn, 0.0);
        self.g.fill(0.0);
        self.m_mat.fill(0.0);

        // ---- transversality conditions at the cutoff (Eqs V.43, V.46)
        let tau = self.tau;
        let xt: Vec<f64> = self.ys[s_count * n1..s_count * n1 + n].to_vec();
        let ft = &self.fb[(s_count - 1) * n1..s_count * n1];
        let l_tau = ft[n];
        let mut om_x = vec![0.0; n];
        let om_t = p.cutoff_gradient(tau, &xt, &mut om_x);
        let om_dot: f64 = om_x.iter().zip(ft).map(|(a, b)| a * b).sum::<f64>() + om_t;
        if om_dot.is_nan() || om_dot.abs() <= 1e-300 || !om_dot.is_finite() {
            return Err(IntegrationError::GrazingCutoff {
                t: tau,
                omega_dot: om_dot,
            });
        }
        let mut phi_x = vec![0.0; n];
        let phi_t = p.terminal_cost_gradient(tau, &xt, &mut phi_x);
        let phi_dot: f64 = phi_x.iter().zip(ft).map(|(a, b)| a * b).sum::<f64>() + phi_t;
        let mut psi_x = vec![0.0; q * n];
        let mut psi_t = vec![0.0; q];
        p.constraints_jacobian(tau, &xt, &mut psi_x, &mut psi_t);
        {
            let zt = &mut self.z[s_count * nz..(s_count + 1) * nz];
            let k = (phi_dot + l_tau) / om_dot;
            for i in 0..n {
                zt[i] = phi_x[i] - k * om_x[i];
            }
            for c in 0..q {
                let psidot: f64 = (0..n).map(|i| psi_x[c * n + i] * ft[i]).sum::<f64>() + psi_t[c];
                let kc = psidot / om_dot;
                for i in 0..n {
                    zt[n + i * q + c] = psi_x[c * n + i] - kc * om_x[i];
                }
            }
        }

        // ---- backward integration, step by step
        self.jac[2].valid = false;
        let mut dwork = DiscreteWork::new(n1, n, m, nz);
        // per-sweep scratch of the adaptive backward integration (no per-step allocation)
        let mut jt = JacBuf::new(n, m);
        let mut z1 = vec![0.0; nz];
        let mut zcur = vec![0.0; nz];
        let mut za = vec![0.0; nz];
        let mut dza = vec![0.0; nz];
        let mut dzb = vec![0.0; nz];
        let mut zm = vec![0.0; nz];
        let mut sx = vec![0.0; n];
        for j in (0..s_count).rev() {
            if self.events.contains(&(j + 1)) {
                self.event_jump(p, j + 1, &mut sx)?;
            }
            let st = self.steps[j];
            let (a, h) = (st.t0, st.h);
            let b = a + h;
            let ya = &self.ys[j * n1..(j + 1) * n1];
            let yb = &self.ys[(j + 1) * n1..(j + 2) * n1];
            let fa = &self.fa[j * n1..(j + 1) * n1];
            let fb = &self.fb[j * n1..(j + 1) * n1];
            if let Method::Rk4Discrete { .. } = method {
                zcur.copy_from_slice(&self.z[(j + 1) * nz..(j + 2) * nz]);
                discrete_rk4_step(
                    p,
                    ctrl,
                    gains,
                    &mut self.sc,
                    st,
                    ya,
                    fa,
                    (self.stages.len() == s_count * 2 * n1)
                        .then(|| &self.stages[j * 2 * n1..(j + 1) * 2 * n1]),
                    &zcur,
                    &mut za,
                    &mut dwork,
                    &mut self.g_j,
                    &mut self.g_psi,
                    (n, m, q),
                );
                if za.iter().any(|v| !v.is_finite()) {
                    return Err(IntegrationError::NonFinite { t: a });
                }
                self.z[j * nz..(j + 1) * nz].copy_from_slice(&za);
                // node masses (hat-function integrals, exact by Simpson)
                if m > 0 {
                    let spacing = ctrl.spacing();
                    let t_next = ctrl.node_time(st.seg + 1);
                    for (wgt, tt) in [(1.0, a), (4.0, a + 0.5 * h), (1.0, b)] {
                        let phi0 = ((t_next - tt) / spacing).clamp(0.0, 1.0);
                        self.mass[st.seg] += h / 6.0 * wgt * phi0;
                        self.mass[st.seg + 1] += h / 6.0 * wgt * (1.0 - phi0);
                    }
                }
                continue;
            }
            // Jacobians at b (cached from the previous step when in the same
            // phase), mid and a: jac[2] = b, jac[1] = mid, jac[0] = a.
            let [ja, jm, jbb] = &mut self.jac;
            if !(jbb.valid && jbb.phase == st.phase && jbb.t == b) {
                if ja.valid && ja.phase == st.phase && ja.t == b {
                    std::mem::swap(ja, jbb);
                } else {
                    jacobians(
                        p,
                        ctrl,
                        gains,
                        &mut self.sc,
                        st.seg,
                        st.phase,
                        b,
                        &yb[..n],
                        jbb,
                    );
                }
            }
            hermite(ya, fa, yb, fb, h, 0.5, &mut self.xm);
            jacobians(
                p,
                ctrl,
                gains,
                &mut self.sc,
                st.seg,
                st.phase,
                a + 0.5 * h,
                &self.xm[..n],
                jm,
            );
            jacobians(
                p,
                ctrl,
                gains,
                &mut self.sc,
                st.seg,
                st.phase,
                a,
                &ya[..n],
                ja,
            );
            zcur.copy_from_slice(&self.z[(j + 1) * nz..(j + 2) * nz]);
            match method {
                Method::Rk4 { .. } | Method::Rk4Discrete { .. } => {
                    let [k1, k2, k3, k4, tmp, _] = &mut self.zk;
                    adjoint_rhs(n, q, jbb, &zcur, k1);
                    for i in 0..nz {
                        tmp[i] = zcur[i] - 0.5 * h * k1[i];
                    }
                    adjoint_rhs(n, q, jm, tmp, k2);
                    for i in 0..nz {
                        tmp[i] = zcur[i] - 0.5 * h * k2[i];
                    }
                    adjoint_rhs(n, q, jm, tmp, k3);
                    for i in 0..nz {
                        tmp[i] = zcur[i] - h * k3[i];
                    }
                    adjoint_rhs(n, q, ja, tmp, k4);
                    for i in 0..nz {
                        za[i] = zcur[i] - h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                    }
                }
                Method::DormandPrince { rtol, atol } => {
                    // Adaptive DP45 in reversed time s = b - t over [0, h]; the
                    // state comes from the forward step's Hermite interpolant.
                    let zmax = zcur
                        .iter()
                        .fold(0.0f64, |acc, v| acc.max(v.abs()))
                        .max(1e-300);
                    for v in self.zatol.iter_mut() {
                        *v = (atol.max(rtol) * 1e-2 * zmax).max(1e-300);
                    }
                    let sc = &mut self.sc;
                    let xm = &mut self.xm;
                    let jt = &mut jt;
                    let mut frev = |s: f64, zz: &[f64], out: &mut [f64]| {
                        let t = b - s;
                        let th = ((t - a) / h).clamp(0.0, 1.0);
                        hermite(ya, fa, yb, fb, h, th, xm);
                        jacobians(p, ctrl, gains, sc, st.seg, st.phase, t, &xm[..n], jt);
                        adjoint_rhs(n, q, jt, zz, out);
                        for v in out.iter_mut() {
                            *v = -*v;
                        }
                    };
                    let mut s = 0.0;
                    let mut hh = h;
                    let [k1, _, _, _, _, _] = &mut self.zk;
                    frev(0.0, &zcur, k1);
                    let mut guard = 0;
                    while s < h {
                        guard += 1;
                        if guard > 100_000 {
                            return Err(IntegrationError::TooManySteps {
                                t: b - s,
                                steps: guard,
                            });
                        }
                        let last = hh >= h - s;
                        if last {
                            hh = h - s;
                        }
                        let err = dp45_step(
                            &mut frev,
                            s,
                            hh,
                            &zcur,
                            k1,
                            &mut z1,
                            rtol,
                            &self.zatol,
                            &mut self.zdp,
                        );
                        if !err.is_finite() {
                            hh *= 0.25;
                            if hh < 1e-14 * h {
                                return Err(IntegrationError::StepSizeUnderflow {
                                    t: b - s,
                                    h: hh,
                                });
                            }
                            continue;
                        }
                        let fac = (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, 5.0);
                        if err > 1.0 {
                            hh *= fac.min(0.9);
                            if hh < 1e-14 * h {
                                return Err(IntegrationError::StepSizeUnderflow {
                                    t: b - s,
                                    h: hh,
                                });
                            }
                            continue;
                        }
                        s = if last { h } else { s + hh };
                        zcur.copy_from_slice(&z1);
                        k1.copy_from_slice(self.zdp.k7());
                        hh *= fac;
                    }
                    za.copy_from_slice(&zcur);
                    zcur.copy_from_slice(&self.z[(j + 1) * nz..(j + 2) * nz]);
                }
            }
            if za.iter().any(|v| !v.is_finite()) {
                return Err(IntegrationError::NonFinite { t: a });
            }
            self.z[j * nz..(j + 1) * nz].copy_from_slice(&za);

            // ---- node gradients by Simpson's rule on [a, b]
            if m > 0 {
                let zb = &zcur;
                adjoint_rhs(n, q, ja, &za, &mut dza);
                adjoint_rhs(n, q, jbb, zb, &mut dzb);
                hermite(&za, &dza, zb, &dzb, h, 0.5, &mut zm);
                let spacing = ctrl.spacing();
                let t_next = ctrl.node_time(st.seg + 1);
                let pts: [(f64, f64, &JacBuf, &[f64]); 3] = [
                    (1.0, a, &*ja, &za),
                    (4.0, a + 0.5 * h, &*jm, &zm),
                    (1.0, b, &*jbb, zb),
                ];
                for (w, tt, jb, zt) in pts {
                    let coef = h / 6.0 * w;
                    let lam = &zt[..n];
                    let big = &zt[n..];
                    for i in 0..m {
                        let mut s = jb.lu[i];
                        for r in 0..n {
                            s += lam[r] * jb.fu[r * m + i];
                        }
                        self.hu[i] = s;
                        for c in 0..q {
                            let mut s2 = 0.0;
                            for r in 0..n {
                                s2 += big[r * q + c] * jb.fu[r * m + i];
                            }
                            self.lf[c * m + i] = s2;
                        }
                    }
                    let phi0 = ((t_next - tt) / spacing).clamp(0.0, 1.0);
                    for (node, phi) in [(st.seg, phi0), (st.seg + 1, 1.0 - phi0)] {
                        let wk = coef * phi;
                        self.mass[node] += wk;
                        for i in 0..m {
                            self.g_j[node * m + i] += wk * self.hu[i];
                        }
                        for c in 0..q * m {
                            self.g_psi[node * q * m + c] += wk * self.lf[c];
                        }
                    }
                }
            }
            // jac[0] (at a) becomes the next step's "b" candidate
            let [ja, _, jbb] = &mut self.jac;
            std::mem::swap(ja, jbb);
        }

        // ---- node -> boundary map (for the min-H weighting)
        self.node_boundary.clear();
        {
            let mut bidx = 0usize;
            for k in 0..nn {
                let tk = ctrl.node_time(k);
                while bidx < s_count && self.steps[bidx].t0 < tk - 1e-12 * (1.0 + tk) {
                    bidx += 1;
                }
                self.node_boundary.push(bidx.min(s_count));
            }
        }

        // ---- switch-time terms (Eq V.47): g_i = -(H+ - H-), M_i = -Lambda^T (f+ - f-)
        let mut u = vec![0.0; m];
        let mut hp = [0.0; 2];
        let mut lfp = vec![0.0; 2 * q];
        for bidx in 0..=s_count {
            let before = if bidx == 0 {
                0
            } else {
                self.steps[bidx - 1].phase
            };
            let after = if bidx == s_count {
                before
            } else {
                self.steps[bidx].phase
            };
            if after <= before || self.ns == 0 {
                continue;
            }
            let t = self.time(bidx);
            let x = &self.ys[bidx * n1..bidx * n1 + n];
            ctrl.eval(t, &mut u);
            let zt = &self.z[bidx * nz..(bidx + 1) * nz];
            for i in before..after {
                for (slot, ph) in [(0usize, i), (1usize, i + 1)] {
                    p.dynamics(t, x, &u, ph, &mut self.fp);
                    let l = running(p, gains, ctrl.segment_of(t), &u, &mut self.sc.c, t, x, ph);
                    self.sc.fevals += 1;
                    hp[slot] = l + (0..n).map(|r| zt[r] * self.fp[r]).sum::<f64>();
                    for c in 0..q {
                        lfp[slot * q + c] = (0..n).map(|r| zt[n + r * q + c] * self.fp[r]).sum();
                    }
                }
                let npi = self.ns + self.np;
                self.g[i] = -(hp[1] - hp[0]);
                for c in 0..q {
                    self.m_mat[c * npi + i] = -(lfp[q + c] - lfp[c]);
                }
            }
        }
        let _ = switches;

        // ---- initial-state parameters: g = lambda(0)^T x0_p, M = Lambda(0)^T x0_p
        if self.np > 0 {
            self.x0p.fill(0.0);
            p.initial_state_jacobian(params, &mut self.x0p);
            let npi = self.ns + self.np;
            let z0 = &self.z[..nz];
            for k in 0..self.np {
                let mut s = 0.0;
                for r in 0..n {
                    s += z0[r] * self.x0p[r * self.np + k];
                }
                self.g[self.ns + k] = s;
                for c in 0..q {
                    let mut s2 = 0.0;
                    for r in 0..n {
                        s2 += z0[n + r * q + c] * self.x0p[r * self.np + k];
                    }
                    self.m_mat[c * npi + self.ns + k] = s2;
                }
            }
        }
        self.fevals += self.sc.fevals;
        self.sc.fevals = 0;
        self.jevals += self.sc.jevals;
        self.sc.jevals = 0;
        Ok(())
    }
}
