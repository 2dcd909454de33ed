//! Elevon trim (seed Section V.B.3.f, Eqs V.86-V.89 and V.124-V.129).
//!
//! The moment balance about the c.g. (x_cg positive AFT of the moment reference centre, see
//! [`crate::vehicle::MassProperties::x_cg_ft`]) is
//! `g(delta_e) = Cm(M, alpha, delta_e) + k (CD sin(alpha) + CL cos(alpha)) = 0`, `k = x_cg / c`,
//! which is Eq V.86 `Cm_e - K1 CD_e - K2 CL_e = K3` with the seed's forward-positive
//! `x_CG = -x_cg`. It is solved from the previous solution (warm start) by Newton steps with
//! the tables' analytic `dg/d delta_e` (C1 tables: quadratic convergence, typically one or two
//! steps, iterated to 1e-3 of the tolerance so the result does not depend on the warm start);
//! when Newton stalls or leaves the limits, the warm-started secant iteration of Eqs
//! V.127-V.129 takes over (second point one degree towards zero). On leg 2 this cut the
//! aerodynamic evaluations per trim from 4.74 (secant only) to about 3.1 (`LegProblem::trim_stats`).
//! Failure modes: a secant iterate leaving the deflection limits is clamped to the limit; if the
//! secant does not converge, or the limits are reached, `g` is evaluated at both limits and
//! either a bracketed Illinois (regula falsi) search finishes the solve, or, when `g` has the
//! same sign at both limits, there is no trim inside the limits and the limit with the smaller
//! |g| is returned with [`TrimStatus::NoTrim`] (and a zero trim derivative).
//!
//! The iterates run on cubics: where the vehicle gives its coefficients on a delta_e cell of
//! its elevon table as cubic polynomials ([`VehicleModel::aero_cell`]: for the data-driven
//! vehicle, its total-coefficient table, basic plus elevons, sectioned at (Mach, alpha)), `g`
//! is folded into one cubic per cell, so a Newton iterate costs a Horner evaluation (about 20
//! flops) instead of table evaluations, and the basic coefficients are not evaluated at all
//! (values path); elsewhere (no cubics, delta_e beyond the table, Mach or alpha out of range)
//! the iterates evaluate [`VehicleModel::aero_delta`]. The cubics equal the tables to rounding
//! (the solutions agree to ~1e-15 rad, `tests/trim_cubic.rs`). An iterate on the current cell
//! is evaluated inline in the Newton loop (no call, no `Option` layers); fetching a cell (once
//! per solve, typically: the warm start's) and the table fallback are out of line. The cell
//! set-up contracts the three coefficients (not the folded `g` alone: CL and CD are needed at
//! the solution, and the contraction is linear, so folding first would save only the two
//! extra cubic builds); its cost is the Mach and alpha cell searches and Hermite weights and
//! one AVX2 contraction of the three coefficients, which also builds their cubics
//! ([`hsv_tables::MultiTable::last_axis_cubic`]).
//!
//! The trim derivative of Eq V.141 is, equivalently, the implicit-function derivative
//! `d delta_e / d z = -(dg/dz) / (dg/d delta_e)` for `z` in (M, alpha, k): the seed's
//! `C0_i + C1 A1_i + C2 A2_i` over `1 - (C1 B1 + C2 B2)` is this quotient multiplied through by
//! `(dCm_e/d delta_e)^-1` (the dynamic pressure cancels because the balance is homogeneous in Q).
//!
//! # Engine moment (seed IV.B.1)
//! With a thrust line off the c.g. ([`crate::vehicle::PropulsionAlpha`]), the balance gains the
//! engine's moment coefficient, independent of delta_e:
//! `g(delta_e) = Cm + k (CD sin(alpha) + CL cos(alpha)) + Cm_T`,
//! `Cm_T = M_T / (Q S c) = eta C_T (z_T cos(epsilon) + x_cg sin(epsilon)) / (S c)` (Q cancels
//! again: `T_a = eta Q C_T`). [`trim_elevon_with`] takes `Cm_T`; its own partials enter the trim
//! derivative through `d delta_e / d Cm_T = -1 / (dg/d delta_e)` (the caller, [`crate::model7`],
//! chains it with `Cm_T`'s gradient over (phi, M, Q, alpha, mass)). [`trim_elevon`] is
//! `Cm_T = 0` and computes exactly what it computed before the engine term existed.

use crate::vehicle::{Aero, AeroCell, AeroDelta, ElevonSection, OutOfRangeLog};
use crate::vehicle_model::VehicleModel;

/// Convergence tolerance on the moment-coefficient residual |g|.
pub const TRIM_TOL: f64 = 1e-13;
const MAX_SECANT: usize = 25;
const MAX_NEWTON: usize = 6;
const NEWTON_TARGET: f64 = TRIM_TOL * 1e-3;
const MAX_BRACKET: usize = 200;

/// Outcome of a trim solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrimStatus {
    /// Moment balance satisfied to [`TRIM_TOL`].
    Converged,
    /// No deflection inside the limits balances the moment; `delta_e` is at the limit with the
    /// smaller residual.
    NoTrim {
        /// Moment-coefficient residual at the lower limit.
        g_at_min: f64,
        /// Moment-coefficient residual at the upper limit.
        g_at_max: f64,
    },
}

/// Result of [`trim_elevon`].
#[derive(Debug, Clone, Copy)]
pub struct TrimResult {
    /// Trim deflection \[rad\] (TE up positive).
    pub delta_e_rad: f64,
    /// Moment-coefficient residual g at `delta_e_rad`.
    pub residual: f64,
    /// dg/d delta_e at the solution [1/rad].
    pub g_delta: f64,
    /// d delta_e/dM, d delta_e/d alpha, d delta_e/dk (zero when not converged, and with
    /// [`TrimOutput::Values`]).
    pub ddelta: [f64; 3],
    /// Aerodynamics at the solution: the coefficients and their delta_e partials as the
    /// iterates evaluated them (the cell's cubics where available), and with
    /// [`TrimOutput::Full`] the tables' Mach and alpha partials and Cmq (with
    /// [`TrimOutput::Values`] those zero).
    pub aero: Aero,
    /// Residual evaluations used (iterates).
    pub evaluations: u32,
    /// Outcome.
    pub status: TrimStatus,
}

/// What a trim solve returns besides the deflection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrimOutput {
    /// The complete aerodynamics at the solution (all partials) and the trim derivative
    /// (Jacobians, dual-number paths).
    Full,
    /// Only what the 7-state model's f needs: the coefficients and their delta_e partials at
    /// the solution, `g_delta`; `ddelta` zero. Deflection, residual, evaluation count and
    /// status are those of [`TrimOutput::Full`], bit for bit.
    Values,
}

#[inline]
fn moment(a: &AeroDelta, k: f64, s: f64, c: f64) -> f64 {
    a.cm + k * (a.cd * s + a.cl * c)
}

/// The evaluations of one trim solve at fixed (Mach, alpha): the moment residual
/// `g(delta_e)` and its slope `dg/d delta_e`. Where the vehicle gives the coefficients of the
/// delta_e cell as cubics ([`VehicleModel::aero_cell`]), `g` is folded into ONE cubic per
/// cell (`G_j = Cm_j + k (CD_j sin(alpha) + CL_j cos(alpha))`, plus `Cm_T` in `G_0`), so an
/// iterate on the current cell is an inlined Horner evaluation of it and of its derivative
/// (no call, no table); the cell is fetched again (out of line) when an iterate leaves it.
/// Elsewhere (no cubics, delta_e beyond the table, Mach or alpha out of range) each iterate
/// evaluates [`VehicleModel::aero_delta`].
struct Iterates<'a, V: ?Sized> {
    vehicle: &'a V,
    /// [`VehicleModel::aero_basic`] (`full`) or [`VehicleModel::aero_basic_values`] at
    /// (Mach, alpha), once asked (the outer `None`: not yet).
    basic: Option<Option<Aero>>,
    full: bool,
    mach: f64,
    alpha: f64,
    k: f64,
    s: f64,
    c: f64,
    cm_engine: f64,
    section: ElevonSection,
    /// The current cell ([`NO_CELL`] before the first fetch: no coordinate lies on it).
    cell: AeroCell,
    /// Its folded cubic `G`.
    g: [f64; 4],
    /// `cell.inv_h * cell.scale`: d t / d delta_e.
    dt: f64,
    /// Residual evaluations so far.
    evals: u32,
}

/// The empty cell the iterates start from: `lo > hi`, so [`AeroCell::coordinate`] holds no
/// point (a NaN neither).
const NO_CELL: AeroCell = AeroCell {
    lo: f64::INFINITY,
    hi: f64::NEG_INFINITY,
    inv_h: 0.0,
    scale: 1.0,
    coef: [[0.0; 4]; 3],
};

impl<V: VehicleModel + ?Sized> Iterates<'_, V> {
    /// The basic part (evaluated on the first call; its out-of-range records in `log`).
    #[inline]
    fn basic(&mut self, log: &mut OutOfRangeLog) -> Option<Aero> {
        if self.basic.is_none() {
            let (v, m, a) = (self.vehicle, self.mach, self.alpha);
            self.basic = Some(if self.full {
                v.aero_basic(m, a, log)
            } else {
                v.aero_basic_values(m, a, log)
            });
        }
        self.basic.flatten()
    }

    /// The table coordinate of `d` if it lies on the current cell.
    #[inline(always)]
    fn on_cell(&self, d: f64) -> Option<f64> {
        self.cell.coordinate(d)
    }

    /// Fetch and fold the cell holding `d`; its table coordinate, or `None` (current cell
    /// kept) where the vehicle has no cubic at `d`.
    #[inline(always)]
    fn fetch(&mut self, d: f64) -> Option<f64> {
        let q = self
            .vehicle
            .aero_cell(self.mach, self.alpha, d, &mut self.section)?;
        let x = q.coordinate(d)?;
        let [l, dr, m] = &q.coef;
        let (k, s, c) = (self.k, self.s, self.c);
        let mut g: [f64; 4] = std::array::from_fn(|j| m[j] + k * (dr[j] * s + l[j] * c));
        if self.cm_engine != 0.0 {
            g[0] += self.cm_engine;
        }
        self.dt = q.inv_h * q.scale;
        self.cell = q;
        self.g = g;
        Some(x)
    }

    /// `(G, dG/d delta_e)` of the current cell at its table coordinate `x`.
    #[inline(always)]
    fn horner(&self, x: f64) -> (f64, f64) {
        let g = &self.g;
        let t = (x - self.cell.lo) * self.cell.inv_h;
        let v = g[0] + t * (g[1] + t * (g[2] + t * g[3]));
        let dv = (g[1] + t * (2.0 * g[2] + t * (3.0 * g[3]))) * self.dt;
        (v, dv)
    }

    /// `(g, dg/d delta_e)` at `d` (one evaluation; out-of-range records in `log`): on the
    /// current cell inline, otherwise [`Iterates::residual_off_cell`].
    #[inline(always)]
    fn residual(&mut self, d: f64, log: &mut OutOfRangeLog) -> (f64, f64) {
        self.evals += 1;
        match self.on_cell(d) {
            Some(x) => self.horner(x),
            None => self.residual_off_cell(d, log),
        }
    }

    /// [`Iterates::residual`] off the current cell: on the cell holding `d`, or the tables.
    #[inline(never)]
    fn residual_off_cell(&mut self, d: f64, log: &mut OutOfRangeLog) -> (f64, f64) {
        if let Some(x) = self.fetch(d) {
            return self.horner(x);
        }
        let b = self.basic(log);
        let a =
            self.vehicle
                .aero_delta(b.as_ref(), self.mach, self.alpha, d, &mut self.section, log);
        let (k, s, c) = (self.k, self.s, self.c);
        let g = moment(&a, k, s, c);
        (
            if self.cm_engine != 0.0 {
                g + self.cm_engine
            } else {
                g
            },
            a.dcm_de + k * (a.dcd_de * s + a.dcl_de * c),
        )
    }

    /// The coefficients and delta_e partials at `d` as the iterates see them (the cell's
    /// cubics, or the tables; not counted, the evaluation itself records nothing).
    #[inline]
    fn aero(&mut self, d: f64, log: &mut OutOfRangeLog) -> AeroDelta {
        if let Some(x) = self.on_cell(d) {
            return self.cell.eval(x);
        }
        self.aero_off_cell(d, log)
    }

    /// [`Iterates::aero`] off the current cell.
    #[inline(never)]
    fn aero_off_cell(&mut self, d: f64, log: &mut OutOfRangeLog) -> AeroDelta {
        if let Some(x) = self.fetch(d) {
            return self.cell.eval(x);
        }
        let b = self.basic(log);
        let mut scratch = OutOfRangeLog::new();
        self.vehicle.aero_delta(
            b.as_ref(),
            self.mach,
            self.alpha,
            d,
            &mut self.section,
            &mut scratch,
        )
    }

    /// The aerodynamics returned at the solution `d` with coefficients `a`: with `full` the
    /// tables' complete partials (their Mach and alpha partials, Cmq), carrying the values and
    /// delta_e partials of `a`, so that [`TrimOutput::Full`] and [`TrimOutput::Values`] return
    /// the same values bit for bit; otherwise `a` alone.
    #[inline]
    fn finish(&self, d: f64, a: &AeroDelta, full: bool) -> Aero {
        if !full {
            return a.to_aero();
        }
        self.finish_full(d, a)
    }

    /// [`Iterates::finish`] with `full`.
    #[inline(never)]
    fn finish_full(&self, d: f64, a: &AeroDelta) -> Aero {
        let mut scratch = OutOfRangeLog::new();
        let mut f = self.vehicle.aero_with_basic(
            self.basic.flatten().as_ref(),
            self.mach,
            self.alpha,
            d,
            &mut scratch,
        );
        (f.cl, f.cd, f.cm) = (a.cl, a.cd, a.cm);
        (f.dcl[2], f.dcd[2], f.dcm[2]) = (a.dcl_de, a.dcd_de, a.dcm_de);
        f
    }
}

/// Solve the elevon trim at Mach `mach`, angle of attack `alpha` \[rad\] and `k = x_cg / c`,
/// starting from `warm` \[rad\] (the previous solution).
pub fn trim_elevon<V: VehicleModel + ?Sized>(
    vehicle: &V,
    mach: f64,
    alpha: f64,
    k: f64,
    warm: f64,
    log: &mut OutOfRangeLog,
) -> TrimResult {
    trim_elevon_with(vehicle, mach, alpha, k, 0.0, warm, log)
}

/// [`trim_elevon`] with the engine's moment coefficient `cm_engine` = Cm_T (module docs) in the
/// balance. `TrimResult::ddelta` holds the partials at fixed Cm_T; `d delta_e / d Cm_T` is
/// `-1 / TrimResult::g_delta`. `cm_engine = 0` is [`trim_elevon`] bit for bit.
pub fn trim_elevon_with<V: VehicleModel + ?Sized>(
    vehicle: &V,
    mach: f64,
    alpha: f64,
    k: f64,
    cm_engine: f64,
    warm: f64,
    log: &mut OutOfRangeLog,
) -> TrimResult {
    trim_elevon_output(
        vehicle,
        mach,
        alpha,
        k,
        cm_engine,
        warm,
        TrimOutput::Full,
        log,
    )
}

/// [`trim_elevon_with`] returning what `output` asks for. The iterates evaluate only the
/// coefficients and their delta_e partials ([`VehicleModel::aero_delta`], which keeps the
/// elevon table's contraction over Mach and alpha between them); with [`TrimOutput::Full`]
/// the complete aerodynamics are evaluated once more at the solution (same values, bit for
/// bit; that evaluation's out-of-range records are not kept, so the log holds one record per
/// iterate as before).
#[allow(clippy::too_many_arguments)]
pub fn trim_elevon_output<V: VehicleModel + ?Sized>(
    vehicle: &V,
    mach: f64,
    alpha: f64,
    k: f64,
    cm_engine: f64,
    warm: f64,
    output: TrimOutput,
    log: &mut OutOfRangeLog,
) -> TrimResult {
    trim_elevon_sc(
        vehicle,
        mach,
        alpha,
        alpha.sin_cos(),
        k,
        cm_engine,
        warm,
        output,
        log,
    )
}

/// [`trim_elevon_output`] with `(sin(alpha), cos(alpha))` given as `sc` (the 7-state model
/// reuses them in its forces).
#[allow(clippy::too_many_arguments)]
pub(crate) fn trim_elevon_sc<V: VehicleModel + ?Sized>(
    vehicle: &V,
    mach: f64,
    alpha: f64,
    (s, c): (f64, f64),
    k: f64,
    cm_engine: f64,
    warm: f64,
    output: TrimOutput,
    log: &mut OutOfRangeLog,
) -> TrimResult {
    let lim = vehicle.limits();
    let (lo, hi) = (lim.delta_e_min_rad, lim.delta_e_max_rad);
    // the basic coefficients do not depend on delta_e: evaluated once per
    // solve, only the elevon increments per iterate (same values)
    let full = output == TrimOutput::Full;
    // Full needs the basic part's partials at the solution: evaluated first, as before;
    // Values evaluates it only if an iterate falls back on the tables
    let mut it = Iterates {
        vehicle,
        basic: None,
        full,
        mach,
        alpha,
        k,
        s,
        c,
        cm_engine,
        section: ElevonSection::default(),
        cell: NO_CELL,
        g: [0.0; 4],
        dt: 0.0,
        evals: 0,
    };
    if full {
        it.basic = Some(vehicle.aero_basic(mach, alpha, log));
    }
    let mut eval = |d: f64, log: &mut OutOfRangeLog| it.residual(d, log);
    let one_deg = 1.0f64.to_radians();
    let mut d0 = warm.clamp(lo, hi);
    let (mut g0, mut a0) = eval(d0, log);
    let mut best = (d0, g0, a0);
    // Newton from the warm start with the tables' analytic dg/d delta (the
    // tables are C1, so near the solution this converges quadratically: from
    // a warm start one or two steps); the secant and bracketing below are
    // the fallback when it stalls, leaves the limits or diverges.
    if g0.abs() > TRIM_TOL {
        let (mut d, mut g, mut gd) = (d0, g0, a0);
        for _ in 0..MAX_NEWTON {
            if !(gd.is_finite() && gd != 0.0) {
                break;
            }
            let dn = d - g / gd;
            if !(lo..=hi).contains(&dn) {
                break;
            }
            let (gn, an) = eval(dn, log);
            if gn.abs() < best.1.abs() {
                best = (dn, gn, an);
            }
            // iterate to well below the tolerance (quadratic convergence
            // makes this at most one more evaluation), so that the solution
            // does not depend on the warm start at the 1e-13 level (finite
            // differences of f through the trim see that noise)
            if gn.abs() <= NEWTON_TARGET || gn.abs() >= g.abs() {
                break;
            }
            (d, g, gd) = (dn, gn, an);
        }
    }
    if best.1.abs() > TRIM_TOL {
        (d0, g0, a0) = best;
        let mut d1 = if d0.abs() < one_deg {
            d0 + one_deg
        } else {
            d0 - one_deg * d0.signum()
        }
        .clamp(lo, hi);
        let (mut g1, mut a1) = eval(d1, log);
        if g1.abs() < best.1.abs() {
            best = (d1, g1, a1);
        }
        let mut clamped_hits = 0;
        for _ in 0..MAX_SECANT {
            if g1.abs() <= TRIM_TOL {
                break;
            }
            let den = g1 - g0;
            if den == 0.0 || d1 == d0 {
                break;
            }
            let mut d2 = d1 - g1 * (d1 - d0) / den;
            if !(lo..=hi).contains(&d2) {
                d2 = d2.clamp(lo, hi);
                clamped_hits += 1;
                if clamped_hits > 2 {
                    break;
                }
            }
            (d0, g0, a0) = (d1, g1, a1);
            d1 = d2;
            (g1, a1) = eval(d1, log);
            if g1.abs() < best.1.abs() {
                best = (d1, g1, a1);
            }
        }
        let _ = a0;
    }
    if best.1.abs() > TRIM_TOL {
        // Secant failed or left the limits: bracket on the limits.
        let (gl, al) = eval(lo, log);
        let (gh, ah) = eval(hi, log);
        if gl.signum() == gh.signum() {
            let (d, g) = if gl.abs() < gh.abs() {
                (lo, gl)
            } else {
                (hi, gh)
            };
            let a = it.aero(d, log);
            let g_delta = a.dcm_de + k * (a.dcd_de * s + a.dcl_de * c);
            return TrimResult {
                delta_e_rad: d,
                residual: g,
                g_delta,
                ddelta: [0.0; 3],
                aero: it.finish(d, &a, full),
                evaluations: it.evals,
                status: TrimStatus::NoTrim {
                    g_at_min: gl,
                    g_at_max: gh,
                },
            };
        }
        // Illinois regula falsi on [lo, hi].
        let (mut xa, mut fa, mut xb, mut fb) = (lo, gl, hi, gh);
        let mut side = 0i32;
        best = if gl.abs() < gh.abs() {
            (lo, gl, al)
        } else {
            (hi, gh, ah)
        };
        for _ in 0..MAX_BRACKET {
            let xc = (xa * fb - xb * fa) / (fb - fa);
            let (fc, ac) = eval(xc, log);
            if fc.abs() < best.1.abs() {
                best = (xc, fc, ac);
            }
            if fc.abs() <= TRIM_TOL || (xb - xa).abs() < 1e-15 {
                break;
            }
            if fc.signum() == fb.signum() {
                xb = xc;
                fb = fc;
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            } else {
                xa = xc;
                fa = fc;
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            }
        }
    }
    let (d, g, _) = best;
    let p = it.aero(d, log);
    let g_delta = p.dcm_de + k * (p.dcd_de * s + p.dcl_de * c);
    let a = it.finish(d, &p, full);
    let ddelta = if full {
        let g_m = a.dcm[0] + k * (a.dcd[0] * s + a.dcl[0] * c);
        let g_a = a.dcm[1] + k * (a.dcd[1] * s + a.cd * c + a.dcl[1] * c - a.cl * s);
        let g_k = a.cd * s + a.cl * c;
        [-g_m / g_delta, -g_a / g_delta, -g_k / g_delta]
    } else {
        [0.0; 3]
    };
    TrimResult {
        delta_e_rad: d,
        residual: g,
        g_delta,
        ddelta,
        aero: a,
        evaluations: it.evals,
        status: TrimStatus::Converged,
    }
}
