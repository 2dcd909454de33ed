//! Bryson's supersonic minimum time to climb, dymos form (SI), on the dymos
//! data set in `data/min-time-climb/` (embedded): thrust table (h, Mach;
//! resampled on a 1 kft x 0.02 Mach grid with the tensor cubic spline dymos
//! interpolates it with, so that the tables' Hermite reproduces dymos'
//! thrust: on the raw 10 x 10 grid the secant-slope Hermite differs from
//! dymos' spline by up to 0.9 % near 45 kft, M 1.7, and moves the optimum
//! to 324.91 s),
//! aerodynamic fits CLa, CD0, kappa (Mach) and the US 1976 atmosphere table,
//! all evaluated with `hsv-tables` (tensor-product cubic Hermite, values
//! and gradients in one pass; the thrust table extrapolates linearly as
//! dymos' does, the others clamp).
//!
//! States h (m), v (m/s), gamma (rad), m (kg); control alpha (rad).
//!
//! ```text
//! hdot = v sin(gamma)
//! vdot = (T cos(alpha) - D)/m - g sin(gamma)
//! gammadot = (T sin(alpha) + L)/(m v) - (g/v) cos(gamma)
//! mdot = -T/(g Isp)
//! L = q S CLa alpha,  D = q S (CD0 + kappa CLa alpha^2),  q = rho v^2 / 2,  M = v / a(h)
//! ```
//!
//! S = 49.2386 m^2, Isp = 1600 s, g = 9.80665 m/s^2; from h = 100 m,
//! v = 135.964 m/s, gamma = 0, m = 19 030.468 kg to h = 20 000 m, M = 1,
//! gamma = 0; minimise t_f. Neither altitude nor energy is monotone on the
//! optimal path (transonic dive, final zoom with drag above thrust), so the
//! free final time is handled by time scaling as for Zermelo: s = t / T in
//! [0, 1], T the fifth state set by the parameter p = T, cutoff s = 1,
//! phi = T, Psi = (h - 20 000 m, M - 1, gamma).
//!
//! Atmosphere: geodetic h is converted to geopotential h R0/(R0 + h)
//! (R0 = 6 356 766 m) as dymos does; the thrust table takes geodetic ft.

use hsv_tables::{Extrapolate, Real, Table, TableError, TableOptions, TableSet};
use hsv_tpbvp::{ControlHistory, Guess, Method, Problem, Scales, Solution, SolverOptions};

use crate::Benchmark;

const THRUST_CSV: &str = include_str!("../../../data/min-time-climb/thrust_dymos_cubic_dense.csv");
const AERO_CSV: &str =
    include_str!("../../../data/min-time-climb/aero_dymos_analytic_fit_0p01.csv");
const ATMOS_CSV: &str =
    include_str!("../../../data/min-time-climb/atmosphere_us1976_dymos_1kft.csv");

const FT: f64 = 0.3048;
const SLUG_FT3: f64 = 515.378_818;
const LBF: f64 = 4.448_221_615_260_5;
const R0: f64 = 6_356_766.0;

/// The minimum-time-to-climb problem (time-scaled).
#[derive(Debug, Clone)]
pub struct MinTimeClimb {
    thrust: Table,
    cla: Table,
    cd0: Table,
    kappa: Table,
    rho: Table,
    sos: Table,
    /// Wing area, m^2.
    pub s_ref: f64,
    /// Specific impulse, s.
    pub isp: f64,
    /// Gravity, m/s^2.
    pub g: f64,
    /// Initial state (h m, v m/s, gamma rad, m kg).
    pub x0: [f64; 4],
    /// Final altitude, m.
    pub h_f: f64,
    /// Final Mach number.
    pub mach_f: f64,
    /// Path bound: largest Mach number.
    pub mach_max: f64,
    /// Path bound: lowest altitude, m.
    pub h_min: f64,
    /// One-entry cache of the f64 environment: the sweep asks for the
    /// dynamics, the inequality penalties and their Jacobians at the same
    /// state in a row, so this saves two of every three table passes.
    cache: std::cell::Cell<Option<(f64, f64, Env<f64>)>>,
}

/// Atmosphere, thrust and aerodynamic values with their partials.
#[derive(Debug, Clone, Copy, Default)]
struct Env<D> {
    rho: D,
    rho_h: D,
    a: D,
    a_h: D,
    thrust: D,
    thrust_h: D,
    thrust_m: D,
    cla: D,
    cla_m: D,
    cd0: D,
    cd0_m: D,
    kappa: D,
    kappa_m: D,
}

impl MinTimeClimb {
    /// Load the embedded dymos data set.
    pub fn dymos() -> Result<MinTimeClimb, TableError> {
        let opts = TableOptions::default().with_extrapolate_all(Extrapolate::Clamp);
        let th = TableSet::from_csv_str(
            THRUST_CSV,
            "data/min-time-climb/thrust_dymos_cubic_dense.csv",
        )?;
        let aero = TableSet::from_csv_str(
            AERO_CSV,
            "data/min-time-climb/aero_dymos_analytic_fit_0p01.csv",
        )?;
        let atm = TableSet::from_csv_str(
            ATMOS_CSV,
            "data/min-time-climb/atmosphere_us1976_dymos_1kft.csv",
        )?;
        Ok(MinTimeClimb {
            // dymos extrapolates the thrust table (MetaModelStructuredComp, extrapolate=True);
            // a clamp would put a kink at Mach 1.8 that stalls a gradient method
            thrust: th.table(
                "thrust_lbf",
                TableOptions::default().with_extrapolate_all(Extrapolate::LinearExtrapolate),
            )?,
            cla: aero.table("CLa_per_rad", opts)?,
            cd0: aero.table("CD0", opts)?,
            kappa: aero.table("kappa", opts)?,
            rho: atm.table("rho_slug_ft3", opts)?,
            sos: atm.table("sos_ft_s", opts)?,
            s_ref: 49.2386,
            isp: 1600.0,
            g: 9.80665,
            x0: [100.0, 135.964, 0.0, 19030.468],
            h_f: 20000.0,
            mach_f: 1.0,
            mach_max: 1.8,
            h_min: 100.0,
            cache: std::cell::Cell::new(None),
        })
    }

    fn env<D: Real>(&self, h: D, v: D) -> Env<D> {
        let nan = D::from(f64::NAN);
        let mut g1 = [nan];
        let mut g2 = [nan, nan];
        // atmosphere on geopotential altitude (ft)
        let hg = h * R0 / (h + R0);
        let dhg = D::from(R0 * R0) / ((h + R0) * (h + R0));
        let hg_ft = hg / FT;
        let rho_t = self
            .rho
            .eval_grad_generic(&[hg_ft], &mut g1)
            .map_or(nan, |r| r.0);
        let rho = rho_t * SLUG_FT3;
        let rho_h = g1[0] * SLUG_FT3 * dhg / FT;
        let sos_t = self
            .sos
            .eval_grad_generic(&[hg_ft], &mut g1)
            .map_or(nan, |r| r.0);
        let a = sos_t * FT;
        let a_h = g1[0] * dhg;
        let mach = v / a;
        let thr = self
            .thrust
            .eval_grad_generic(&[h / FT, mach], &mut g2)
            .map_or(nan, |r| r.0);
        let thrust = thr * LBF;
        let thrust_h = g2[0] * LBF / FT;
        let thrust_m = g2[1] * LBF;
        let cla = self
            .cla
            .eval_grad_generic(&[mach], &mut g1)
            .map_or(nan, |r| r.0);
        let cla_m = g1[0];
        let cd0 = self
            .cd0
            .eval_grad_generic(&[mach], &mut g1)
            .map_or(nan, |r| r.0);
        let cd0_m = g1[0];
        let kappa = self
            .kappa
            .eval_grad_generic(&[mach], &mut g1)
            .map_or(nan, |r| r.0);
        let kappa_m = g1[0];
        Env {
            rho,
            rho_h,
            a,
            a_h,
            thrust,
            thrust_h,
            thrust_m,
            cla,
            cla_m,
            cd0,
            cd0_m,
            kappa,
            kappa_m,
        }
    }

    /// f64 fast path of the environment (the tables' non-generic kernels);
    /// identical values to `env::<f64>` (tested).
    fn env_f64(&self, h: f64, v: f64) -> Env<f64> {
        if let Some((ch, cv, e)) = self.cache.get()
            && ch == h
            && cv == v
        {
            return e;
        }
        let e = self.env_f64_uncached(h, v);
        self.cache.set(Some((h, v, e)));
        e
    }

    fn env_f64_uncached(&self, h: f64, v: f64) -> Env<f64> {
        let mut g1 = [0.0];
        let mut g2 = [0.0, 0.0];
        let hg = h * R0 / (h + R0);
        let dhg = R0 * R0 / ((h + R0) * (h + R0));
        let hg_ft = hg / FT;
        let val = |r: Result<hsv_tables::Eval, TableError>| r.map_or(f64::NAN, |e| e.value);
        let rho = val(self.rho.eval_grad(&[hg_ft], &mut g1)) * SLUG_FT3;
        let rho_h = g1[0] * SLUG_FT3 * dhg / FT;
        let a = val(self.sos.eval_grad(&[hg_ft], &mut g1)) * FT;
        let a_h = g1[0] * dhg;
        let mach = v / a;
        let thrust = val(self.thrust.eval_grad(&[h / FT, mach], &mut g2)) * LBF;
        let thrust_h = g2[0] * LBF / FT;
        let thrust_m = g2[1] * LBF;
        let cla = val(self.cla.eval_grad(&[mach], &mut g1));
        let cla_m = g1[0];
        let cd0 = val(self.cd0.eval_grad(&[mach], &mut g1));
        let cd0_m = g1[0];
        let kappa = val(self.kappa.eval_grad(&[mach], &mut g1));
        let kappa_m = g1[0];
        Env {
            rho,
            rho_h,
            a,
            a_h,
            thrust,
            thrust_h,
            thrust_m,
            cla,
            cla_m,
            cd0,
            cd0_m,
            kappa,
            kappa_m,
        }
    }

    /// Physical-time right-hand side (h, v, gamma, m) for any scalar type
    /// (f64 or dual numbers, through the tables' generic kernels).
    pub fn rhs_physical<D: Real>(&self, x: &[D], alpha: D) -> [D; 4] {
        let (h, v, gam, m) = (x[0], x[1], x[2], x[3]);
        let e = self.env(h, v);
        let q = e.rho * v * v * 0.5;
        let cl = e.cla * alpha;
        let cd = e.cd0 + e.kappa * e.cla * alpha * alpha;
        let lift = q * self.s_ref * cl;
        let drag = q * self.s_ref * cd;
        let (sa, ca) = alpha.sin_cos();
        let (sg, cg) = gam.sin_cos();
        [
            v * sg,
            (e.thrust * ca - drag) / m - sg * self.g,
            (e.thrust * sa + lift) / (m * v) - cg * self.g / v,
            -e.thrust / (self.g * self.isp),
        ]
    }

    /// Generic time-scaled right-hand side (h, v, gamma, m, T).
    pub fn rhs<D: Real>(&self, x: &[D], u: &[D]) -> [D; 5] {
        let f = self.rhs_physical(&x[..4], u[0]);
        let t = x[4];
        [f[0] * t, f[1] * t, f[2] * t, f[3] * t, D::from(0.0)]
    }

    /// Physical-time Jacobians: fx (4 x 4) and f_alpha (4), plus f.
    fn jac_physical(
        &self,
        x: &[f64],
        alpha: f64,
        f: &mut [f64; 4],
        fx: &mut [f64; 16],
        fa: &mut [f64; 4],
    ) {
        let (h, v, gam, m) = (x[0], x[1], x[2], x[3]);
        let e = self.env_f64(h, v);
        let s = self.s_ref;
        let g = self.g;
        let mach = v / e.a;
        let m_h = -v * e.a_h / (e.a * e.a);
        let m_v = 1.0 / e.a;
        let t = e.thrust;
        let t_h = e.thrust_h + e.thrust_m * m_h;
        let t_v = e.thrust_m * m_v;
        let q = 0.5 * e.rho * v * v;
        let q_h = 0.5 * e.rho_h * v * v;
        let q_v = e.rho * v;
        let a2 = alpha * alpha;
        let cl = e.cla * alpha;
        let cd = e.cd0 + e.kappa * e.cla * a2;
        let cl_m = e.cla_m * alpha;
        let cd_m = e.cd0_m + (e.kappa_m * e.cla + e.kappa * e.cla_m) * a2;
        let lift = q * s * cl;
        let drag = q * s * cd;
        let l_h = s * (q_h * cl + q * cl_m * m_h);
        let l_v = s * (q_v * cl + q * cl_m * m_v);
        let d_h = s * (q_h * cd + q * cd_m * m_h);
        let d_v = s * (q_v * cd + q * cd_m * m_v);
        let l_a = q * s * e.cla;
        let d_a = q * s * 2.0 * e.kappa * e.cla * alpha;
        let (sa, ca) = alpha.sin_cos();
        let (sg, cg) = gam.sin_cos();
        let _ = mach;
        f[0] = v * sg;
        f[1] = (t * ca - drag) / m - g * sg;
        f[2] = (t * sa + lift) / (m * v) - g * cg / v;
        f[3] = -t / (g * self.isp);
        fx.fill(0.0);
        fx[1] = sg;
        fx[2] = v * cg;
        fx[4] = (t_h * ca - d_h) / m;
        fx[5] = (t_v * ca - d_v) / m;
        fx[6] = -g * cg;
        fx[7] = -(t * ca - drag) / (m * m);
        fx[8] = (t_h * sa + l_h) / (m * v);
        fx[9] = (t_v * sa + l_v) / (m * v) - (t * sa + lift) / (m * v * v) + g * cg / (v * v);
        fx[10] = g * sg / v;
        fx[11] = -(t * sa + lift) / (m * m * v);
        fx[12] = -t_h / (g * self.isp);
        fx[13] = -t_v / (g * self.isp);
        fa[0] = 0.0;
        fa[1] = (-t * sa - d_a) / m;
        fa[2] = (t * ca + l_a) / (m * v);
        fa[3] = 0.0;
    }

    /// Construct the initial guess by simulating a simple altitude-tracking
    /// guidance law (the seed's V.A.3.b idea of building a realizable
    /// trajectory first): a straight-line altitude-versus-energy schedule
    /// to 11 km near Mach 0.9, level supersonic acceleration, then a zoom
    /// steering gamma to zero at 20 km. The recorded alpha history and the
    /// time the zoom reaches Mach 1 are the guess; the guess misses the
    /// terminal conditions by a few hundred metres / tenths of Mach.
    pub fn guidance_guess(&self, n_intervals: usize) -> Guess {
        let g = self.g;
        let dt = 0.25;
        let mut x = self.x0;
        let mut t = 0.0;
        let mut hist: Vec<(f64, f64)> = Vec::new();
        let mut zoom = false;
        let energy = |x: &[f64; 4]| x[0] + x[1] * x[1] / (2.0 * g);
        let law = |x: &[f64; 4], zoom: bool| -> f64 {
            let e = self.env_f64(x[0], x[1]);
            let (h, v, gam, m) = (x[0], x[1], x[2], x[3]);
            let en = h + v * v / (2.0 * g);
            let h_c = if zoom {
                self.h_f
            } else {
                (100.0 + (en - 1043.0).max(0.0) * (11000.0 - 100.0) / (16000.0 - 1043.0))
                    .min(11000.0)
            };
            let tau = if zoom { 15.0 } else { 30.0 };
            let gam_c = ((h_c - h) / (v * tau))
                .atan()
                .clamp(if zoom { 0.0 } else { -0.15 }, 0.35);
            let gdot_c = (0.2 * (gam_c - gam)).clamp(-2.0 * g / v, 2.0 * g / v);
            let q = 0.5 * e.rho * v * v;
            let alpha = m * (v * gdot_c + g * gam.cos()) / (e.thrust + q * self.s_ref * e.cla);
            alpha.clamp(-0.14, 0.14)
        };
        for _ in 0..20_000 {
            let e_now = energy(&x);
            if !zoom && e_now > 25_500.0 {
                zoom = true;
            }
            let alpha = law(&x, zoom);
            hist.push((t, alpha));
            let a_now = self.env_f64(x[0], x[1]).a;
            if zoom
                && (x[1] / a_now <= self.mach_f
                    || x[0] >= self.h_f
                    || (x[2] <= 0.0 && x[0] > 15_000.0))
            {
                break;
            }
            // RK4 with alpha held over the step
            let f = |xx: &[f64; 4]| self.rhs_physical(xx, alpha);
            let k1 = f(&x);
            let add = |a: &[f64; 4], k: &[f64; 4], c: f64| {
                std::array::from_fn::<f64, 4, _>(|i| a[i] + c * k[i])
            };
            let k2 = f(&add(&x, &k1, 0.5 * dt));
            let k3 = f(&add(&x, &k2, 0.5 * dt));
            let k4 = f(&add(&x, &k3, dt));
            for i in 0..4 {
                x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            t += dt;
        }
        let t_f = t;
        let interp = |tt: f64| -> f64 {
            let k = ((tt / dt) as usize).min(hist.len() - 1);
            hist[k].1
        };
        Guess {
            controls: ControlHistory::uniform(1, 1.0, n_intervals, |s, u| u[0] = interp(s * t_f)),
            switches: vec![],
            params: vec![t_f],
        }
    }
}

impl Problem for MinTimeClimb {
    fn n_states(&self) -> usize {
        5
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn n_constraints(&self) -> usize {
        3
    }
    fn n_params(&self) -> usize {
        1
    }
    fn n_inequalities(&self) -> usize {
        2
    }
    /// dymos' path bounds as penalties (Eq V.9): c0 = (M - 1.8) / 0.01 and
    /// c1 = (100 m - h) / 10 m, both <= 0.
    fn inequalities(&self, _t: f64, x: &[f64], _u: &[f64], _phase: usize, c: &mut [f64]) {
        let e = self.env_f64(x[0], x[1]);
        c[0] = (x[1] / e.a - self.mach_max) / 0.01;
        c[1] = (self.h_min - x[0]) / 10.0;
    }
    fn inequality_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        _u: &[f64],
        _phase: usize,
        cx: &mut [f64],
        _cu: &mut [f64],
    ) {
        let e = self.env_f64(x[0], x[1]);
        cx[0] = -x[1] * e.a_h / (e.a * e.a) / 0.01;
        cx[1] = 1.0 / e.a / 0.01;
        cx[5] = -0.1;
    }
    fn initial_state(&self, p: &[f64], x0: &mut [f64]) {
        x0[..4].copy_from_slice(&self.x0);
        x0[4] = p[0];
    }
    fn initial_state_jacobian(&self, _p: &[f64], x0p: &mut [f64]) {
        x0p[4] = 1.0;
    }
    fn dynamics(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize, f: &mut [f64]) {
        f.copy_from_slice(&self.rhs(x, u));
    }
    fn dynamics_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        let mut f = [0.0; 4];
        let mut jx = [0.0; 16];
        let mut ja = [0.0; 4];
        self.jac_physical(&x[..4], u[0], &mut f, &mut jx, &mut ja);
        let t = x[4];
        for r in 0..4 {
            for c in 0..4 {
                fx[r * 5 + c] = t * jx[r * 4 + c];
            }
            fx[r * 5 + 4] = f[r];
            fu[r] = t * ja[r];
        }
    }
    fn terminal_cost(&self, _t: f64, x: &[f64]) -> f64 {
        x[4]
    }
    fn terminal_cost_gradient(&self, _t: f64, _x: &[f64], px: &mut [f64]) -> f64 {
        px[4] = 1.0;
        0.0
    }
    fn cutoff(&self, t: f64, _x: &[f64]) -> f64 {
        t - 1.0
    }
    fn cutoff_gradient(&self, _t: f64, _x: &[f64], _ox: &mut [f64]) -> f64 {
        1.0
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        let e = self.env_f64(x[0], x[1]);
        psi[0] = x[0] - self.h_f;
        psi[1] = x[1] / e.a - self.mach_f;
        psi[2] = x[2];
    }
    fn constraints_jacobian(&self, _t: f64, x: &[f64], px: &mut [f64], _pt: &mut [f64]) {
        let e = self.env_f64(x[0], x[1]);
        px[0] = 1.0;
        px[5] = -x[1] * e.a_h / (e.a * e.a);
        px[6] = 1.0 / e.a;
        px[12] = 1.0;
    }
    fn hamiltonian_uu(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        l: &[f64],
        h: &mut [f64],
    ) -> bool {
        let (hh, v, _gam, m, t) = (x[0], x[1], x[2], x[3], x[4]);
        let e = self.env_f64(hh, v);
        let q = 0.5 * e.rho * v * v;
        let alpha = u[0];
        let (sa, ca) = alpha.sin_cos();
        let d_aa = q * self.s_ref * 2.0 * e.kappa * e.cla;
        let f1 = (-e.thrust * ca - d_aa) / m;
        let f2 = -e.thrust * sa / (m * v);
        h[0] = t * (l[1] * f1 + l[2] * f2);
        true
    }
    fn max_time(&self) -> f64 {
        2.0
    }
    fn scales(&self) -> Scales {
        Scales {
            states: vec![1.0e4, 300.0, 0.3, 2.0e4, 300.0],
            controls: vec![0.05],
            constraints: vec![100.0, 0.05, 0.05],
            params: vec![300.0],
            cost: 300.0,
            time: 1.0,
        }
    }
    fn constraint_names(&self) -> Vec<String> {
        vec![
            "h_minus_20000_m".into(),
            "mach_minus_1".into(),
            "gamma_rad".into(),
        ]
    }
}

impl Benchmark for MinTimeClimb {
    fn name(&self) -> &'static str {
        "min-time-climb"
    }
    fn default_guess(&self) -> Guess {
        self.guidance_guess(50)
    }
    fn guess_description(&self) -> &'static str {
        "alpha history of a simulated altitude-tracking guidance law (straight altitude-energy schedule to 11 km, level supersonic acceleration, zoom to the apex): t_f = 451.8 s, misses the terminal conditions by a few hundred metres and about 0.2 in Mach: 50 intervals in scaled time, no refinement"
    }
    fn default_options(&self) -> SolverOptions {
        SolverOptions {
            // exact discrete RK4 adjoint: the continuous adjoint's mismatch
            // with the discrete forward map is 7e-4 relative here at one step
            // per interval (it falls roughly as h^3.3), far above the
            // projected gradient near the optimum
            method: Method::Rk4Discrete {
                max_step: f64::INFINITY,
            },
            weighting: hsv_tpbvp::Weighting::MinH { floor: 1e-3 },
            // min-H alone crawls on this ill-conditioned problem (optimality
            // 0.1 after 3000 iterations); L-BFGS on the projected gradient
            // converges in under 1000
            quasi_newton: 20,
            merit_rho: 0.1,
            adapt_v: false,
            // 50 intervals give 324.058 s (better than the 60-interval
            // collocation anchor's 324.13 s); one refinement gives 324.012 s
            refinements: 0,
            tol_constraints: 1e-6,
            tol_optimality: 1e-8,
            max_iterations: 3000,
            ..SolverOptions::default()
        }
    }
    fn objective(&self, sol: &Solution) -> Vec<(&'static str, f64)> {
        vec![("t_f_s", sol.params[0])]
    }
    fn final_time(&self, sol: &Solution) -> f64 {
        sol.params[0]
    }
}
