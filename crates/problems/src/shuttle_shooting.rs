//! Indirect (extremal-field) refinement of the shuttle reentry: shooting on the initial
//! adjoints with the extremal controls of the Dickmanns model (seed Tables 1-3), started from a
//! gradient solution's costates, the use the seed's variational equations were written for.
//!
//! State and adjoint `(x, lambda)` are integrated forward together (RK4, fixed step, the last
//! step shortened to the cutoff `v = 2,500 ft/s` by secant iteration on its length). The
//! control at every evaluation minimizes `H = lambda^T f` (the solver minimizes
//! `J = -Lambda_f`): the bank angle and the lift coefficient from
//! [`hsv_dynamics::dickmanns::extremal`], and on the heating boundary
//! (treatment [`HeatingTreatment::BoundaryArc`]) `C_L = max(C_L,extremal, C_L,f(x))` (H is a
//! convex quadratic in C_L for this polar, so the constrained minimum is the clamp). The adjoint
//! right-hand side is `-f_x^T lambda` of the problem, whose `f_x` holds the chain term
//! `f_CL dC_L,f/dx`: on a boundary arc this is the seed's `lambda_dot = -(H_x + H_CL dC_L/dx)`
//! (Eq 77); off it `H_CL = 0` and the term vanishes.
//!
//! Multiple shooting with nodes every [`ShootingOptions::segment_s`] (single shooting when it
//! exceeds t_f): the unknowns are the initial adjoints `lambda_0[U, chi, r, r_dot, Lambda]`,
//! the state and adjoint on those five components at every later node, and `(nu_h, nu_gamma,
//! eta)`; the residuals are continuity at the nodes and, at the cutoff, `Psi = (h - 80,000 ft,
//! gamma + 5 deg)`, the transversality conditions `lambda(t_f) = phi_x + nu^T Psi_x + eta
//! Omega_x` on the five components (`phi = -Lambda`) and `H(t_f) = 0` (free final time,
//! autonomous): as many as unknowns. `lambda_m` and `lambda_theta` enter neither the controls
//! nor the other adjoints (mass is constant, nothing depends on longitude) and are not shot
//! on. Newton's method with a forward-difference Jacobian (each column re-integrates one
//! segment) and backtracking on the scaled residual norm. Single shooting converges for the
//! unconstrained case; the heating-limited one needs the segments (its boundary arc makes the
//! 2,200 s single shot too sensitive).
//!
//! The converged extremal is kept ([`ShootingResult::trajectory`]); [`guess_from`] samples its
//! controls onto a gradient-method mesh, which is how `ShuttleReentry::heating_pipeline` hands
//! the extremal back to the gradient solve.

use hsv_dynamics::dickmanns::{Control, Extremize, NX, State, extremal, iu};
use hsv_tpbvp::{Problem, Solution};

use crate::shuttle_reentry::{HeatingTreatment, ShuttleReentry};

/// Options of the shooting refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShootingOptions {
    /// RK4 step \[s\].
    pub step_s: f64,
    /// Multiple-shooting segment length \[s\] (longer than t_f: single shooting).
    pub segment_s: f64,
    /// Newton iterations.
    pub max_iterations: usize,
    /// Convergence: scaled residual norm.
    pub tol: f64,
}

impl Default for ShootingOptions {
    fn default() -> Self {
        ShootingOptions {
            step_s: 1.0,
            segment_s: 100.0,
            max_iterations: 30,
            tol: 1e-9,
        }
    }
}

/// The outcome of the shooting refinement.
#[derive(Debug, Clone, PartialEq)]
pub struct ShootingResult {
    /// Converged to `tol`.
    pub converged: bool,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Shooting segments.
    pub segments: usize,
    /// Scaled residual norm of the start (the gradient solution's costates) and of the end.
    pub residual_start: f64,
    /// Scaled residual norm at the end.
    pub residual: f64,
    /// Initial adjoints `lambda_0[U, chi, r, r_dot, Lambda]`.
    pub lambda0: [f64; 5],
    /// `(nu_h, nu_gamma, eta)`.
    pub multipliers: [f64; 3],
    /// Final latitude \[deg\].
    pub theta_f_deg: f64,
    /// Final time \[s\].
    pub t_f_s: f64,
    /// Terminal constraints `(h - 80,000 ft, gamma + 5 deg [rad])`.
    pub psi: [f64; 2],
    /// Largest heating rate along the extremal [BTU/ft^2/s].
    pub heat_rate_max: f64,
    /// Wall time \[s\].
    pub wall_s: f64,
    /// The extremal at the last unknowns.
    pub trajectory: Trajectory,
}

/// The extremal `(C_L, mu)` at `(x, lambda)` (clamped to the heating floor `C_L,f(x)` for
/// [`HeatingTreatment::BoundaryArc`]) and `dC_L,f/dx` (zero without the limit).
fn extremal_lift(p: &ShuttleReentry, x: &State, lam: &State) -> (f64, f64, State) {
    let e = extremal(&p.shuttle.model, x, lam, Extremize::Minimize);
    let (cl, mu) = (e.u[iu::CL], e.u[iu::MU]);
    match p.heating {
        HeatingTreatment::BoundaryArc => {
            // C_L,f <= max(C_L,b, C_L,lo) + w ln 2 and Qdot decreases with C_L: when the
            // extremal clears that bound by Qdot(x, C_L - w ln 2) <= limit the clamp is
            // inactive (one heating evaluation instead of the boundary root); dC_L,f/dx then
            // multiplies H_CL = 0 of the unclamped extremal and is left out.
            let c = cl - p.smoothing * std::f64::consts::LN_2;
            if c >= p.floor_lo() && p.shuttle.heating.value(&p.shuttle.model, x, c) <= 0.0 {
                return (cl, mu, State::zeros());
            }
            let (cf, gf) = p.floor_cl(x);
            (cl.max(cf), mu, gf)
        }
        _ => (cl, mu, State::zeros()),
    }
}

/// The extremal control `(C_L, mu)` at `(x, lambda)` as the solver control `(u_0, mu)`.
fn control(p: &ShuttleReentry, x: &State, lam: &State) -> [f64; 2] {
    let (cl, mu, _) = extremal_lift(p, x, lam);
    [p.control_of_lift(x, cl, 0.0), mu]
}

/// `(x, lambda)` derivative with the extremal control: one extremal, at most one
/// heating-boundary root, one `eval` (f_x, f_u) and one `rhs` per call, no allocation. The adjoint rate is
/// `-f_x^T lambda` of the problem, whose f_x holds the chain term `f_CL dC_L,f/dx`
/// (`ShuttleReentry::dynamics_jacobians`): `-(e.fx^T lambda + dC_L,f/dx H_CL)`.
fn rhs(p: &ShuttleReentry, y: &[f64; 2 * NX]) -> [f64; 2 * NX] {
    let x = State::from_column_slice(&y[..NX]);
    let lam = State::from_column_slice(&y[NX..]);
    let (cl, mu, gf) = extremal_lift(p, &x, &lam);
    let c = Control::from([cl, mu, 0.0, 0.0, 0.0]);
    let e = p.shuttle.model.eval(&x, &c);
    let h_cl = e.fu.column(iu::CL).dot(&lam);
    let ldot = -(e.fx.tr_mul(&lam) + gf * h_cl);
    let mut out = [0.0; 2 * NX];
    // f from the problem's own state equations, as the gradient method integrates them
    out[..NX].copy_from_slice(p.shuttle.model.rhs(&x, &c).as_slice());
    out[NX..].copy_from_slice(ldot.as_slice());
    out
}

fn rk4(p: &ShuttleReentry, y: &[f64; 2 * NX], h: f64) -> [f64; 2 * NX] {
    let add = |a: &[f64; 2 * NX], b: &[f64; 2 * NX], s: f64| {
        let mut o = *a;
        for i in 0..2 * NX {
            o[i] += s * b[i];
        }
        o
    };
    let k1 = rhs(p, y);
    let k2 = rhs(p, &add(y, &k1, 0.5 * h));
    let k3 = rhs(p, &add(y, &k2, 0.5 * h));
    let k4 = rhs(p, &add(y, &k3, h));
    let mut o = *y;
    for i in 0..2 * NX {
        o[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    o
}

/// Integrate `(x, lambda)` from `y0` at `t0` for `n` RK4 steps of `h`, or (`n = None`) to the
/// cutoff (the last step shortened by secant iteration on its length). Returns the end and its
/// time; `None` if not finite or the cutoff is not reached by `t_max`. With `rec`, every
/// step's `(t, y)` is appended (the start included).
fn segment(
    p: &ShuttleReentry,
    y0: &[f64; 2 * NX],
    t0: f64,
    h: f64,
    n: Option<usize>,
    mut rec: Option<&mut Vec<(f64, [f64; 2 * NX])>>,
) -> Option<([f64; 2 * NX], f64)> {
    let mut y = *y0;
    let mut t = t0;
    let mut k = 0usize;
    loop {
        if let Some(r) = rec.as_deref_mut() {
            r.push((t, y));
        }
        if let Some(n) = n
            && k >= n
        {
            return Some((y, t));
        }
        if t > p.max_time() {
            return None;
        }
        let yn = rk4(p, &y, h);
        if !yn.iter().all(|v| v.is_finite()) {
            return None;
        }
        if n.is_none() && p.cutoff(t + h, &yn[..NX]) >= 0.0 {
            let (mut a, mut fa) = (0.0, p.cutoff(t, &y[..NX]));
            let (mut b, mut fb) = (h, p.cutoff(t + h, &yn[..NX]));
            let mut yb = yn;
            for _ in 0..60 {
                let c = b - fb * (b - a) / (fb - fa);
                let c = if c > 0.0 && c < h { c } else { 0.5 * (a + b) };
                let yc = rk4(p, &y, c);
                let fc = p.cutoff(t + c, &yc[..NX]);
                (a, fa, b, fb, yb) = (b, fb, c, fc, yc);
                if fc.abs() < 1e-10 || (b - a).abs() < 1e-13 {
                    break;
                }
            }
            if let Some(r) = rec.as_deref_mut() {
                r.push((t + b, yb));
            }
            return Some((yb, t + b));
        }
        y = yn;
        t += h;
        k += 1;
    }
}

/// An extremal `(x, lambda)` history: `(t, y)` at every RK4 step of the shooting, segment
/// after segment (a node time appears twice, as a segment's end and the next one's start).
#[derive(Clone, PartialEq, Default)]
pub struct Trajectory(pub Vec<(f64, [f64; 2 * NX])>);

impl std::fmt::Debug for Trajectory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Trajectory({} points)", self.0.len())
    }
}

impl Trajectory {
    /// `(x, lambda)` at time `t` by linear interpolation (held beyond the ends).
    pub fn at(&self, t: f64) -> [f64; 2 * NX] {
        let v = &self.0;
        match v.len() {
            0 => [f64::NAN; 2 * NX],
            1 => v[0].1,
            n => {
                let b = v.partition_point(|(s, _)| *s <= t).clamp(1, n - 1);
                let ((t0, y0), (t1, y1)) = (v[b - 1], v[b]);
                let a = if t1 > t0 {
                    ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                std::array::from_fn(|i| y0[i] * (1.0 - a) + y1[i] * a)
            }
        }
    }
    /// The last point `(t_f, y_f)`.
    pub fn last(&self) -> Option<(f64, [f64; 2 * NX])> {
        self.0.last().copied()
    }
}

/// The shot components: `(U, chi, r, r_dot, Lambda)` of the state and of the adjoint.
const COMPS: [usize; 10] = [0, 1, 2, 3, 4, NX, NX + 1, NX + 2, NX + 3, NX + 4];

/// The multiple-shooting layout: node times, steps, fixed components, scales.
struct Layout<'a> {
    p: &'a ShuttleReentry,
    h: f64,
    steps: usize,
    nodes: Vec<f64>,
    x0: [f64; NX],
    /// Full `(x, lambda)` templates at the nodes (components outside [`COMPS`] fixed).
    template: Vec<[f64; 2 * NX]>,
    /// Residual scales of the continuity conditions (per [`COMPS`] entry) and the terminal ones.
    cont_scale: [f64; 10],
    term_scale: [f64; 8],
}

impl Layout<'_> {
    fn n_unknowns(&self) -> usize {
        5 + 10 * (self.nodes.len() - 1) + 3
    }
    /// `(x, lambda)` at node k from the unknowns.
    fn node_state(&self, z: &[f64], k: usize) -> [f64; 2 * NX] {
        let mut y = self.template[k];
        if k == 0 {
            y[..NX].copy_from_slice(&self.x0);
            y[NX..NX + 5].copy_from_slice(&z[..5]);
        } else {
            let o = 5 + 10 * (k - 1);
            for (i, &c) in COMPS.iter().enumerate() {
                y[c] = z[o + i];
            }
        }
        y
    }
    fn end(
        &self,
        z: &[f64],
        k: usize,
        rec: Option<&mut Vec<(f64, [f64; 2 * NX])>>,
    ) -> Option<([f64; 2 * NX], f64)> {
        let last = k + 1 == self.nodes.len();
        segment(
            self.p,
            &self.node_state(z, k),
            self.nodes[k],
            self.h,
            if last { None } else { Some(self.steps) },
            rec,
        )
    }
    /// Scaled residuals from the unknowns and the segment ends.
    fn residual(&self, z: &[f64], ends: &[([f64; 2 * NX], f64)]) -> Vec<f64> {
        let p = self.p;
        let kk = self.nodes.len();
        let mut r = Vec::with_capacity(self.n_unknowns());
        for k in 0..kk - 1 {
            let next = self.node_state(z, k + 1);
            for (i, &c) in COMPS.iter().enumerate() {
                r.push((ends[k].0[c] - next[c]) / self.cont_scale[i]);
            }
        }
        let (y, tf) = &ends[kk - 1];
        let (tf, x, lam) = (*tf, &y[..NX], &y[NX..]);
        let nz = z.len();
        let (nu, eta) = ([z[nz - 3], z[nz - 2]], z[nz - 1]);
        let mut psi = [0.0; 2];
        p.constraints(tf, x, &mut psi);
        let mut px = [0.0; 2 * NX];
        let mut pt = [0.0; 2];
        p.constraints_jacobian(tf, x, &mut px, &mut pt);
        let mut phx = [0.0; NX];
        p.terminal_cost_gradient(tf, x, &mut phx);
        let mut ox = [0.0; NX];
        p.cutoff_gradient(tf, x, &mut ox);
        let mut t = [0.0; 8];
        t[0] = psi[0];
        t[1] = psi[1];
        for j in 0..5 {
            t[2 + j] = lam[j] - (phx[j] + nu[0] * px[j] + nu[1] * px[NX + j] + eta * ox[j]);
        }
        let xs = State::from_column_slice(x);
        let u = control(p, &xs, &State::from_column_slice(lam));
        let mut f = [0.0; NX];
        p.dynamics(tf, x, &u, 0, &mut f);
        t[7] = (0..NX).map(|i| lam[i] * f[i]).sum();
        for i in 0..8 {
            r.push(t[i] / self.term_scale[i]);
        }
        r
    }
}

fn norm(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Solve the dense system `a d = b` (row-major, n x n) by Gaussian elimination with partial
/// pivoting.
fn solve_linear(mut a: Vec<f64>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for c in 0..n {
        let piv = (c..n).max_by(|i, j| a[*i * n + c].abs().total_cmp(&a[*j * n + c].abs()))?;
        if a[piv * n + c] == 0.0 || !a[piv * n + c].is_finite() {
            return None;
        }
        if piv != c {
            for k in 0..n {
                a.swap(c * n + k, piv * n + k);
            }
            b.swap(c, piv);
        }
        for r in c + 1..n {
            let f = a[r * n + c] / a[c * n + c];
            if f != 0.0 {
                for k in c..n {
                    a[r * n + k] -= f * a[c * n + k];
                }
                b[r] -= f * b[c];
            }
        }
    }
    let mut x = vec![0.0; n];
    for c in (0..n).rev() {
        let s: f64 = (c + 1..n).map(|k| a[c * n + k] * x[k]).sum();
        x[c] = (b[c] - s) / a[c * n + c];
    }
    Some(x)
}

/// The total costate `lambda + Lambda nu` of a gradient solution at grid point `b`.
fn total_costate(sol: &Solution, b: usize) -> [f64; NX] {
    let q = sol.multipliers.len();
    std::array::from_fn(|i| {
        sol.costates[b * NX + i]
            + (0..q)
                .map(|c| sol.constraint_adjoints[b * NX * q + i * q + c] * sol.multipliers[c])
                .sum::<f64>()
    })
}

/// `(x, lambda)` of a gradient solution at time `t` (linear interpolation of the grid).
fn interpolate(sol: &Solution, t: f64) -> [f64; 2 * NX] {
    let ts = &sol.times;
    let b = ts.partition_point(|v| *v <= t).clamp(1, ts.len() - 1);
    let (t0, t1) = (ts[b - 1], ts[b]);
    let a = if t1 > t0 {
        ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (l0, l1) = (total_costate(sol, b - 1), total_costate(sol, b));
    std::array::from_fn(|i| {
        if i < NX {
            sol.states[(b - 1) * NX + i] * (1.0 - a) + sol.states[b * NX + i] * a
        } else {
            l0[i - NX] * (1.0 - a) + l1[i - NX] * a
        }
    })
}

/// The multipliers `(nu_h, nu_gamma)` of a gradient solution and `eta` from its
/// transversality condition at the cutoff (least squares over the five shot components).
fn terminal_multipliers(p: &ShuttleReentry, sol: &Solution) -> [f64; 3] {
    let nb = sol.times.len() - 1;
    let lf = total_costate(sol, nb);
    let x = &sol.states[nb * NX..(nb + 1) * NX];
    let tf = sol.times[nb];
    let mut px = [0.0; 2 * NX];
    let mut pt = [0.0; 2];
    p.constraints_jacobian(tf, x, &mut px, &mut pt);
    let mut phx = [0.0; NX];
    p.terminal_cost_gradient(tf, x, &mut phx);
    let mut ox = [0.0; NX];
    p.cutoff_gradient(tf, x, &mut ox);
    let nu = [sol.multipliers[0], sol.multipliers[1]];
    let (mut num, mut den) = (0.0, 0.0);
    for j in 0..5 {
        let rem = lf[j] - phx[j] - nu[0] * px[j] - nu[1] * px[NX + j];
        num += rem * ox[j];
        den += ox[j] * ox[j];
    }
    [nu[0], nu[1], if den > 0.0 { num / den } else { 0.0 }]
}

/// Where a shooting starts: the final time, `(x, lambda)` as a function of time (the node
/// values), the final point, the final control and the multipliers `(nu_h, nu_gamma, eta)`.
struct Start<'a> {
    tf: f64,
    y_at: &'a dyn Fn(f64) -> [f64; 2 * NX],
    y_f: [f64; 2 * NX],
    u_f: [f64; 2],
    multipliers: [f64; 3],
}

/// Refine a gradient solution of `p` by (multiple) shooting on the extremal controls (module
/// docs), started from the solution's states and costates at the nodes.
pub fn refine(p: &ShuttleReentry, sol: &Solution, opts: &ShootingOptions) -> ShootingResult {
    let nb = sol.times.len() - 1;
    let tf = sol.final_time;
    let y_at = |t: f64| interpolate(sol, t);
    let start = Start {
        tf,
        y_at: &y_at,
        y_f: interpolate(sol, sol.times[nb]),
        u_f: [sol.control_values[nb * 2], sol.control_values[nb * 2 + 1]],
        multipliers: terminal_multipliers(p, sol),
    };
    shoot(p, &start, opts)
}

/// A gradient-method guess from an extremal: the extremal controls (clamped to the heating
/// floor) at the node times `0, spacing, ...` up to the extremal's final time (s at least
/// `s_min` on boundary arcs).
pub fn guess_from(
    p: &ShuttleReentry,
    r: &ShootingResult,
    spacing: f64,
    s_min: f64,
) -> hsv_tpbvp::Guess {
    let tf = r.t_f_s;
    let n = ((tf / spacing).ceil() as usize).max(1);
    let controls = hsv_tpbvp::ControlHistory::uniform(2, n as f64 * spacing, n, |t, u| {
        let y = r.trajectory.at(t);
        let x = State::from_column_slice(&y[..NX]);
        let (cl, mu, _) = extremal_lift(p, &x, &State::from_column_slice(&y[NX..]));
        u[0] = p.control_of_lift(&x, cl, s_min);
        u[1] = mu;
    });
    hsv_tpbvp::Guess {
        controls,
        switches: vec![],
        params: vec![],
    }
}

impl ShootingResult {
    fn failed(wall_s: f64) -> Self {
        ShootingResult {
            converged: false,
            iterations: 0,
            segments: 0,
            residual_start: f64::INFINITY,
            residual: f64::INFINITY,
            lambda0: [f64::NAN; 5],
            multipliers: [f64::NAN; 3],
            theta_f_deg: f64::NAN,
            t_f_s: f64::NAN,
            psi: [f64::NAN; 2],
            heat_rate_max: f64::NAN,
            wall_s,
            trajectory: Trajectory::default(),
        }
    }
}

/// Multiple shooting from `start` (module docs).
fn shoot(p: &ShuttleReentry, start: &Start<'_>, opts: &ShootingOptions) -> ShootingResult {
    let clock = std::time::Instant::now();
    let steps = ((opts.segment_s / opts.step_s).round() as usize).max(1);
    let seg = steps as f64 * opts.step_s;
    let tf = start.tf;
    if !tf.is_finite() {
        return ShootingResult::failed(0.0);
    }
    // nodes every `seg`, the last segment at least half a segment long
    let mut nodes = vec![0.0];
    while nodes.last().copied().unwrap_or(0.0) + 1.5 * seg < tf {
        nodes.push(nodes.len() as f64 * seg);
    }
    let mut x0 = [0.0; NX];
    p.initial_state(&[], &mut x0);
    let template: Vec<[f64; 2 * NX]> = nodes.iter().map(|t| (start.y_at)(*t)).collect();
    // scales: states by reference magnitudes; adjoints by their largest node magnitude
    let mut cont_scale = [1e3, 1e-2, 1e3, 1e2, 1e-2, 1.0, 1.0, 1.0, 1.0, 1.0];
    for i in 0..5 {
        let m = template.iter().map(|y| y[NX + i].abs()).fold(0.0, f64::max);
        cont_scale[5 + i] = if m > 0.0 { m } else { 1.0 };
    }
    let lf = &start.y_f[NX..];
    let mut term_scale = [
        1e3,
        1e-2,
        cont_scale[5],
        cont_scale[9],
        cont_scale[7],
        cont_scale[8],
        cont_scale[9],
        1.0,
    ];
    {
        let x = &start.y_f[..NX];
        let mut f = [0.0; NX];
        p.dynamics(tf, x, &start.u_f, 0, &mut f);
        let hs: f64 = (0..NX).map(|i| (lf[i] * f[i]).abs()).sum();
        if hs > 0.0 && hs.is_finite() {
            term_scale[7] = hs;
        }
    }
    let lay = Layout {
        p,
        h: opts.step_s,
        steps,
        nodes,
        x0,
        template,
        cont_scale,
        term_scale,
    };
    let kk = lay.nodes.len();
    let n = lay.n_unknowns();
    let mut z = vec![0.0; n];
    z[..5].copy_from_slice(&lay.template[0][NX..NX + 5]);
    for k in 1..kk {
        let o = 5 + 10 * (k - 1);
        for (i, &c) in COMPS.iter().enumerate() {
            z[o + i] = lay.template[k][c];
        }
    }
    z[n - 3..].copy_from_slice(&start.multipliers);
    let ends_of = |z: &[f64]| -> Option<Vec<([f64; 2 * NX], f64)>> {
        (0..kk).map(|k| lay.end(z, k, None)).collect()
    };
    let mut ends = ends_of(&z);
    let mut r = ends.as_ref().map(|e| lay.residual(&z, e));
    let residual_start = r.as_ref().map_or(f64::INFINITY, |r| norm(r));
    let (mut iterations, mut converged) = (0, false);
    while let (Some(rc), Some(ec)) = (&r, &ends) {
        let rn = norm(rc);
        if rn <= opts.tol {
            converged = true;
            break;
        }
        if iterations >= opts.max_iterations {
            break;
        }
        // forward-difference Jacobian, re-integrating only the segment an unknown starts
        let mut jac = vec![0.0; n * n];
        let mut ok = true;
        for j in 0..n {
            let dz = 1e-7 * z[j].abs().max(1e-12);
            let mut zp = z.clone();
            zp[j] += dz;
            let k = if j < 5 {
                Some(0)
            } else if j < n - 3 {
                Some(1 + (j - 5) / 10)
            } else {
                None
            };
            let mut e = ec.clone();
            if let Some(k) = k {
                match lay.end(&zp, k, None) {
                    Some(v) => e[k] = v,
                    None => {
                        ok = false;
                        break;
                    }
                }
            }
            let rp = lay.residual(&zp, &e);
            for i in 0..n {
                jac[i * n + j] = (rp[i] - rc[i]) / dz;
            }
        }
        if !ok {
            break;
        }
        let Some(d) = solve_linear(jac, rc.iter().map(|v| -v).collect()) else {
            break;
        };
        let mut step = 1.0;
        let mut next = None;
        for _ in 0..20 {
            let zt: Vec<f64> = z.iter().zip(&d).map(|(a, b)| a + step * b).collect();
            if let Some(e) = ends_of(&zt) {
                let rt = lay.residual(&zt, &e);
                if norm(&rt) < rn {
                    next = Some((zt, e, rt));
                    break;
                }
            }
            step *= 0.5;
        }
        iterations += 1;
        match next {
            Some((zt, e, rt)) => {
                z = zt;
                ends = Some(e);
                r = Some(rt);
            }
            None => break,
        }
    }
    let residual = r.as_ref().map_or(f64::INFINITY, |r| norm(r));
    // the extremal at the final unknowns, step by step
    let mut path = Vec::new();
    for k in 0..kk {
        if lay.end(&z, k, Some(&mut path)).is_none() {
            break;
        }
    }
    let heat_rate_max = path
        .iter()
        .map(|(_, y)| {
            let x = State::from_column_slice(&y[..NX]);
            let u = control(p, &x, &State::from_column_slice(&y[NX..]));
            p.heat_rate(&y[..NX], &u)
        })
        .fold(f64::NEG_INFINITY, f64::max);
    let (y, tf) = ends
        .as_ref()
        .map_or(([f64::NAN; 2 * NX], f64::NAN), |e| e[kk - 1]);
    let mut psi = [0.0; 2];
    p.constraints(tf, &y[..NX], &mut psi);
    ShootingResult {
        converged,
        iterations,
        segments: kk,
        residual_start,
        residual,
        lambda0: [z[0], z[1], z[2], z[3], z[4]],
        multipliers: [z[n - 3], z[n - 2], z[n - 1]],
        theta_f_deg: y[4].to_degrees(),
        t_f_s: tf,
        psi,
        heat_rate_max,
        wall_s: clock.elapsed().as_secs_f64(),
        trajectory: Trajectory(path),
    }
}

/// The largest differences `(|dC_L|, |d mu| [rad])` over a gradient solution's grid between
/// its controls and the extremal controls of its own states and costates `lambda + Lambda nu`
/// (how far the gradient solution is from Pontryagin's minimum condition), with the time of
/// the largest `|dC_L|`.
pub fn control_gap(p: &ShuttleReentry, sol: &Solution) -> (f64, f64, f64) {
    let q = 2;
    let (mut dcl, mut dmu, mut tw) = (0.0f64, 0.0f64, 0.0);
    for b in 0..sol.times.len() {
        let x = State::from_column_slice(&sol.states[b * NX..(b + 1) * NX]);
        let mut l = State::zeros();
        for i in 0..NX {
            l[i] = sol.costates[b * NX + i]
                + (0..q)
                    .map(|c| sol.constraint_adjoints[b * NX * q + i * q + c] * sol.multipliers[c])
                    .sum::<f64>();
        }
        let u = &sol.control_values[b * 2..(b + 1) * 2];
        let ue = control(p, &x, &l);
        let cl = p.lift(&x, u[0]).0;
        let cle = p.lift(&x, ue[0]).0;
        if (cl - cle).abs() > dcl {
            dcl = (cl - cle).abs();
            tw = sol.times[b];
        }
        let d = (u[1] - ue[1]).rem_euclid(std::f64::consts::TAU);
        dmu = dmu.max(d.min(std::f64::consts::TAU - d));
    }
    (dcl, dmu, tw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Benchmark;

    /// The unconstrained case: the gradient solution (1249 iterations) refined by single and
    /// by multiple shooting on the extremal controls: both converge, agree with the gradient
    /// solution and tighten the terminal errors.
    #[test]
    fn shooting_refines_the_unconstrained_gradient_solution() {
        let p = ShuttleReentry::betts().unwrap();
        let sol = hsv_tpbvp::solve(&p, p.default_guess(), &p.default_options(), &mut ()).unwrap();
        assert!(sol.converged);
        let th = (-sol.cost).to_degrees();
        let (dcl, dmu, _) = control_gap(&p, &sol);
        println!(
            "gradient: theta_f {th:.9} t_f {:.6} psi {:?}; gap to the extremal controls dC_L {dcl:.2e} dmu {dmu:.2e}",
            sol.final_time, sol.constraints
        );
        assert!(dcl < 5e-3 && dmu < 5e-3, "{dcl} {dmu}");
        for segment_s in [1e4, 100.0] {
            let opts = ShootingOptions {
                segment_s,
                ..ShootingOptions::default()
            };
            let r = refine(&p, &sol, &opts);
            println!("shooting: {r:?}");
            assert!(r.converged, "{r:?}");
            assert!(r.residual < r.residual_start);
            assert!(
                (r.theta_f_deg - th).abs() < 1e-3,
                "{} vs {th}",
                r.theta_f_deg
            );
            assert!((r.theta_f_deg - 34.1412).abs() < 0.05);
            assert!((r.t_f_s - sol.final_time).abs() < 0.1);
            assert!(
                r.psi[0].abs() < 1e-3 && r.psi[1].abs() < 1e-9,
                "{:?}",
                r.psi
            );
            assert!(r.psi[0].abs() <= sol.constraints[0].abs() + 1e-6);
        }
    }
}
