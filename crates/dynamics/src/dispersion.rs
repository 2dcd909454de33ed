//! Model dispersions for robustness studies (seed Section IV.B.3: aerodynamic variations,
//! propulsion modelling uncertainty, atmospheric disturbances): a [`VehicleModel`] wrapper,
//! [`Dispersed`], that perturbs the outputs of any vehicle, with its partials perturbed
//! consistently, so that the models (and so the leg problems' dynamics and Jacobians) see the
//! dispersed vehicle without any change to their code.
//!
//! # What is perturbed
//! For an aerodynamic coefficient `C` in {CL, CD, Cm} with partials over (Mach, alpha, delta_e):
//! `C' = k_rho ((1 + e(M)) C + a(M))`, with `e` a multiplicative and `a` an additive
//! [`Perturbation`] of Mach; `dC'/dM = k_rho (e'(M) C + (1 + e) dC/dM + a'(M))`, the alpha and
//! delta_e partials scale by `k_rho (1 + e)`. Cmq is scaled by `k_rho` only.
//! For the air-breathing engine, `CT' = k_rho (1 + e_T(M)) CT(phi, M, k_rho Q)` and
//! `Isp' = (1 + e_I(M)) Isp(phi, M, k_rho Q)` (multiplicative only).
//!
//! `k_rho` is the atmospheric density ratio at the current altitude (true density over the
//! model atmosphere's). Since Q = rho V^2 / 2 enters the forces only as `Q S C_L`, `Q S C_D`,
//! `Q C_T(phi, M, Q)`, `Isp(phi, M, Q)` and the trim condition is homogeneous in the aerodynamic
//! coefficients, scaling CL, CD, Cm, Cmq and CT by `k_rho` and evaluating the engine at
//! `k_rho Q` is exactly flying in an atmosphere of density `k_rho rho` (speed of sound, hence
//! Mach, unperturbed). The wrapper does not see the altitude: the caller sets `k_rho` before
//! each evaluation with [`Dispersed::set_density_ratio`] (the study's replay problem does, from
//! the state's altitude). The model's partials are exact at a frozen `k_rho`; the altitude
//! slope of the ratio enters a caller's `f_x` as the column `(df/dk_rho) (dk_rho/dh)` added to
//! the radius column, with `df/dk_rho` from [`density_ratio_partial`] (a central difference in
//! `k_rho`: f depends on `k_rho` only through the true dynamic pressure `k_rho Q`, smoothly, and
//! the model has no dual-number path through the ratio; checked against finite differences of
//! f in altitude in the tests, and the frozen-ratio partials against num-dual).
//!
//! With every perturbation zero and `k_rho = 1` the outputs equal the inner vehicle's bit for
//! bit (multiplications by 1.0 and additions of 0.0).
//!
//! ```
//! use hsv_dynamics::dispersion::{Dispersed, Perturbation, VehicleDispersion};
//! use hsv_dynamics::vehicle::OutOfRangeLog;
//! use hsv_dynamics::vehicle_model::{TestVehicle, VehicleModel};
//! let mut d = VehicleDispersion::default();
//! d.cd.relative = Perturbation::constant(0.05); // +5 % drag at every Mach
//! let v = Dispersed::new(TestVehicle::new(), d);
//! v.set_density_ratio(1.02); // 2 % denser air than the model atmosphere
//! let mut log = OutOfRangeLog::default();
//! let a = v.aero(6.0, 0.05, 0.0, &mut log);
//! let b = TestVehicle::new().aero(6.0, 0.05, 0.0, &mut log);
//! assert!((a.cd / b.cd - 1.05 * 1.02).abs() < 1e-12);
//! ```

use std::cell::{Cell, RefCell};

use crate::vehicle::{
    Aero, AeroCell, AeroDelta, ElevonSection, Limits, MassProperties, OutOfRangeLog, Propulsion,
    PropulsionAlpha, Reference, Rocket,
};
use crate::vehicle_model::VehicleModel;

/// One Fourier mode `amplitude cos(wavenumber x + phase)` of a [`Perturbation`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FourierMode {
    /// Amplitude (units of the perturbed quantity).
    pub amplitude: f64,
    /// Angular wavenumber [rad per unit of the argument].
    pub wavenumber: f64,
    /// Phase \[rad\].
    pub phase: f64,
}

/// A perturbation as a function of one variable (Mach, or altitude in ft):
/// `p(x) = constant + sum_k a_k cos(w_k x + phi_k)`. With `K` modes of amplitude
/// `sigma sqrt(2/K)`, `w_k ~ N(0, 1/l^2)` and `phi_k ~ U(0, 2 pi)`, `p - constant` is a
/// random-Fourier-feature sample of a zero-mean stationary field of variance `sigma^2` and
/// Gaussian correlation `exp(-d^2 / (2 l^2))` (correlation length `l`), C-infinity with an
/// analytic derivative (Rahimi and Recht 2007). Evaluation allocates nothing.
///
/// [`Perturbation::tabulate`] samples the modes' sum and its exact derivative on a uniform grid
/// and evaluates a cubic Hermite interpolant there (O(1) instead of one `sin_cos` per mode; the
/// returned derivative is the interpolant's own, so partials stay consistent; outside the grid
/// the modes are summed).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Perturbation {
    /// Constant part (bias plus a per-sample constant draw).
    pub constant: f64,
    /// Fourier modes (empty: constant).
    pub modes: Vec<FourierMode>,
    grid: Option<Grid>,
}

/// A uniform grid of the modes' sum: on each cell `[x0 + i h, x0 + (i + 1) h]` the cubic
/// Hermite interpolant through the knots' exact values and slopes, stored as its power-basis
/// coefficients in `t = (x - x0)/h - i`:
/// `c0 = y0`, `c1 = h m0`, `c2 = 3 (y1 - y0) - h (2 m0 + m1)`, `c3 = 2 (y0 - y1) + h (m0 + m1)`
/// (the Hermite basis expanded), so a value is three fused steps of Horner's rule and the
/// derivative `(c1 + t (2 c2 + 3 t c3)) / h` two.
#[derive(Debug, Clone, PartialEq)]
struct Grid {
    x0: f64,
    inv_h: f64,
    /// Number of cells, as a float (the range test of `cell`).
    cells: f64,
    coef: Vec<[f64; 4]>,
}

impl Grid {
    /// The cubic Hermite through `(y0, m0)`, `(y1, m1)` at the ends of a cell of width `h`.
    fn cell_cubic((y0, m0): (f64, f64), (y1, m1): (f64, f64), h: f64) -> [f64; 4] {
        let (hm0, hm1) = (h * m0, h * m1);
        [
            y0,
            hm0,
            3.0 * (y1 - y0) - 2.0 * hm0 - hm1,
            2.0 * (y0 - y1) + hm0 + hm1,
        ]
    }

    /// The cell `(i, t)` of `x`, `t` in `[0, 1)`; `None` off the grid.
    #[inline(always)]
    fn cell(&self, x: f64) -> Option<(usize, f64)> {
        let u = (x - self.x0) * self.inv_h;
        if u >= 0.0 && u < self.cells {
            // SAFETY: `0 <= u < cells <= u32::MAX` (`tabulate` refuses more cells), so its
            // truncation is in range of u32 (no saturating conversion, no libm `trunc`)
            let i: u32 = unsafe { u.to_int_unchecked() };
            Some((i as usize, u - f64::from(i)))
        } else {
            None
        }
    }

    /// The value on cell `i` at `t`.
    #[inline(always)]
    fn value(&self, i: usize, t: f64) -> f64 {
        let c = &self.coef[i];
        c[0] + t * (c[1] + t * (c[2] + t * c[3]))
    }

    /// The derivative (per unit of the argument) on cell `i` at `t`.
    #[inline(always)]
    fn slope(&self, i: usize, t: f64) -> f64 {
        let c = &self.coef[i];
        (c[1] + t * (2.0 * c[2] + t * (3.0 * c[3]))) * self.inv_h
    }
}

impl Perturbation {
    /// A constant perturbation.
    pub fn constant(c: f64) -> Self {
        Self {
            constant: c,
            modes: Vec::new(),
            grid: None,
        }
    }

    /// A sum of modes plus a constant.
    pub fn from_modes(constant: f64, modes: Vec<FourierMode>) -> Self {
        Self {
            constant,
            modes,
            grid: None,
        }
    }

    /// The modes' sum `(value, derivative)` at `x`, summed.
    #[inline]
    fn modes_sum(&self, x: f64) -> (f64, f64) {
        let (mut v, mut d) = (0.0, 0.0);
        for m in &self.modes {
            let (s, c) = (m.wavenumber * x + m.phase).sin_cos();
            v += m.amplitude * c;
            d -= m.amplitude * m.wavenumber * s;
        }
        (v, d)
    }

    /// Tabulate the modes on `[lo, hi]` with at most `step` between knots (no-op without modes
    /// or when more than `max_knots` knots would be needed). The cubic Hermite interpolant
    /// through exact values and slopes has an error below `~ (step w)^4 / 384` of the amplitude.
    pub fn tabulate(mut self, lo: f64, hi: f64, step: f64, max_knots: usize) -> Self {
        if self.modes.is_empty() || !(hi > lo && step > 0.0) {
            return self;
        }
        let n = ((hi - lo) / step).ceil() as usize;
        if n + 1 > max_knots || n >= u32::MAX as usize {
            return self;
        }
        let h = (hi - lo) / n as f64;
        // each mode by rotation from knot to knot (one sin_cos per mode, not per knot; the
        // rounding drift over 1e5 knots is ~1e-11 of the amplitude)
        let mut knots = vec![(0.0, 0.0); n + 1];
        // Modes in groups of `LANES`, each group's rotations advanced together knot by knot:
        // the rotations are independent recurrences, so interleaving them hides their latency
        // (one mode alone is a chain of dependent multiply-adds), while each knot still sums
        // the modes in their order (mode 0, 1, 2, ...): the same operations in the same order
        // as one mode at a time, so the same bits.
        const LANES: usize = 4;
        let mut groups = self.modes.chunks_exact(LANES);
        for g in &mut groups {
            let mut s = [0.0; LANES];
            let mut c = [0.0; LANES];
            let mut sr = [0.0; LANES];
            let mut cr = [0.0; LANES];
            let mut a = [0.0; LANES];
            let mut aw = [0.0; LANES];
            for (l, m) in g.iter().enumerate() {
                (s[l], c[l]) = (m.wavenumber * lo + m.phase).sin_cos();
                (sr[l], cr[l]) = (m.wavenumber * h).sin_cos();
                // `amplitude * wavenumber * s` associates left: the same bits, product hoisted
                (a[l], aw[l]) = (m.amplitude, m.amplitude * m.wavenumber);
            }
            for k in knots.iter_mut() {
                for l in 0..LANES {
                    k.0 += a[l] * c[l];
                    k.1 -= aw[l] * s[l];
                }
                for l in 0..LANES {
                    (s[l], c[l]) = (s[l] * cr[l] + c[l] * sr[l], c[l] * cr[l] - s[l] * sr[l]);
                }
            }
        }
        for m in groups.remainder() {
            let (mut s, mut c) = (m.wavenumber * lo + m.phase).sin_cos();
            let (sr, cr) = (m.wavenumber * h).sin_cos();
            let (a, aw) = (m.amplitude, m.amplitude * m.wavenumber);
            for k in knots.iter_mut() {
                k.0 += a * c;
                k.1 -= aw * s;
                (s, c) = (s * cr + c * sr, c * cr - s * sr);
            }
        }
        let coef = knots
            .windows(2)
            .map(|w| Grid::cell_cubic(w[0], w[1], h))
            .collect();
        self.grid = Some(Grid {
            x0: lo,
            inv_h: 1.0 / h,
            cells: n as f64,
            coef,
        });
        self
    }

    /// True when the perturbation is identically zero.
    pub fn is_zero(&self) -> bool {
        self.constant == 0.0 && self.modes.iter().all(|m| m.amplitude == 0.0)
    }

    /// The value of [`Perturbation::eval`] at `x` (the same bits), without the derivative.
    #[inline(always)]
    pub fn value(&self, x: f64) -> f64 {
        if self.modes.is_empty() {
            return self.constant;
        }
        if let Some((g, i, t)) = self.grid_cell(x) {
            return self.constant + g.value(i, t);
        }
        self.constant + self.modes_sum(x).0
    }

    /// The tabulated grid's cell `(grid, i, t)` of `x`, `t` in `[0, 1)`; `None` off the grid
    /// (or without one): the modes are summed there.
    #[inline(always)]
    fn grid_cell(&self, x: f64) -> Option<(&Grid, usize, f64)> {
        let g = self.grid.as_ref()?;
        let (i, t) = g.cell(x)?;
        Some((g, i, t))
    }

    /// Value and derivative at `x`.
    #[inline]
    pub fn eval(&self, x: f64) -> (f64, f64) {
        if self.modes.is_empty() {
            return (self.constant, 0.0);
        }
        if let Some((g, i, t)) = self.grid_cell(x) {
            return (self.constant + g.value(i, t), g.slope(i, t));
        }
        let (v, d) = self.modes_sum(x);
        (self.constant + v, d)
    }
}

/// Multiplicative and additive perturbation of one aerodynamic coefficient, functions of Mach.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CoefficientDispersion {
    /// Relative error `e(M)`: the coefficient is multiplied by `1 + e`.
    pub relative: Perturbation,
    /// Additive error `a(M)` (units of the coefficient).
    pub additive: Perturbation,
}

/// Perturb `(value, [d/dM, d/dalpha, d/ddelta_e])` by the Mach terms `(e, de/dM, a, da/dM)`
/// of one coefficient, then scale by `k`.
#[inline]
fn apply_terms([e, de, a, da]: [f64; 4], k: f64, v: &mut f64, d: &mut [f64; 3]) {
    let f = 1.0 + e;
    d[0] = k * (de * *v + f * d[0] + da);
    d[1] *= k * f;
    d[2] *= k * f;
    *v = k * (f * *v + a);
}

/// The Mach terms of the CL, CD and Cm dispersions (`(e, de/dM, a, da/dM)` each) and of the
/// CT and Isp dispersions (`(e, de/dM)`) at one Mach number (its bits); without `partials`
/// the Mach derivatives are not computed (zero).
#[derive(Debug, Clone, Copy)]
struct MachTerms {
    mach_bits: u64,
    partials: bool,
    terms: [[f64; 4]; 3],
    propulsion: [(f64, f64); 2],
}

/// The dispersions of one sample (see the module docs for how each enters).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VehicleDispersion {
    /// Lift coefficient.
    pub cl: CoefficientDispersion,
    /// Drag coefficient.
    pub cd: CoefficientDispersion,
    /// Pitching-moment coefficient (about the moment reference centre).
    pub cm: CoefficientDispersion,
    /// Relative error of the air-breathing thrust coefficient CT against Mach.
    pub ct_relative: Perturbation,
    /// Relative error of the air-breathing specific impulse against Mach.
    pub isp_relative: Perturbation,
}

/// A [`VehicleModel`] with dispersed aerodynamics and propulsion and a density ratio.
#[derive(Debug, Clone)]
pub struct Dispersed<V> {
    /// The nominal vehicle.
    pub inner: V,
    /// The dispersions.
    pub dispersion: VehicleDispersion,
    density_ratio: Cell<f64>,
    /// The CL, CD and Cm Mach terms at the last Mach number asked: the iterates of one elevon
    /// trim share their Mach number, so the six perturbation evaluations are made once per
    /// model evaluation instead of once per iterate (same values, same bits).
    mach_terms: RefCell<MachTerms>,
}

impl<V: VehicleModel> Dispersed<V> {
    /// Wrap `inner` with `dispersion`, density ratio 1.
    pub fn new(inner: V, dispersion: VehicleDispersion) -> Self {
        Self {
            inner,
            dispersion,
            density_ratio: Cell::new(1.0),
            mach_terms: RefCell::new(MachTerms {
                // a NaN's bits: no Mach number asked matches them
                mach_bits: f64::NAN.to_bits(),
                partials: false,
                terms: [[0.0; 4]; 3],
                propulsion: [(0.0, 0.0); 2],
            }),
        }
    }

    /// Set the density ratio `k_rho` (true over model density) used by the next evaluations.
    #[inline]
    pub fn set_density_ratio(&self, k: f64) {
        self.density_ratio.set(k);
    }

    /// The density ratio in force.
    #[inline]
    pub fn density_ratio(&self) -> f64 {
        self.density_ratio.get()
    }

    /// The Mach terms at `mach` (cached, see `mach_terms`), with their Mach derivatives when
    /// `partials` (the values are the same bits either way).
    #[inline]
    fn terms_at(&self, mach: f64, partials: bool) -> std::cell::Ref<'_, MachTerms> {
        let stale = {
            let c = self.mach_terms.borrow();
            c.mach_bits != mach.to_bits() || (partials && !c.partials)
        };
        if stale {
            let d = &self.dispersion;
            let mut c = self.mach_terms.borrow_mut();
            c.mach_bits = mach.to_bits();
            c.partials = partials;
            if partials {
                let t = |e: (f64, f64), a: (f64, f64)| [e.0, e.1, a.0, a.1];
                let v = |p: &Perturbation| p.eval(mach);
                c.terms = [
                    t(v(&d.cl.relative), v(&d.cl.additive)),
                    t(v(&d.cd.relative), v(&d.cd.additive)),
                    t(v(&d.cm.relative), v(&d.cm.additive)),
                ];
                c.propulsion = [v(&d.ct_relative), v(&d.isp_relative)];
            } else {
                let v = |p: &Perturbation| p.value(mach);
                c.terms = [
                    [v(&d.cl.relative), 0.0, v(&d.cl.additive), 0.0],
                    [v(&d.cd.relative), 0.0, v(&d.cd.additive), 0.0],
                    [v(&d.cm.relative), 0.0, v(&d.cm.additive), 0.0],
                ];
                c.propulsion = [(v(&d.ct_relative), 0.0), (v(&d.isp_relative), 0.0)];
            }
        }
        self.mach_terms.borrow()
    }

    /// [`Dispersed::disperse_aero`] on the values and delta_e partials only (the same
    /// operations on them, so the same bits).
    #[inline]
    fn disperse_delta(&self, mach: f64, mut a: AeroDelta) -> AeroDelta {
        let k = self.density_ratio.get();
        let c = self.terms_at(mach, false);
        let one = |[e, _, add, _]: [f64; 4], v: &mut f64, d2: &mut f64| {
            let f = 1.0 + e;
            *d2 *= k * f;
            *v = k * (f * *v + add);
        };
        one(c.terms[0], &mut a.cl, &mut a.dcl_de);
        one(c.terms[1], &mut a.cd, &mut a.dcd_de);
        one(c.terms[2], &mut a.cm, &mut a.dcm_de);
        a
    }

    /// [`Dispersed::disperse_delta`] on the cubics of an [`AeroCell`]: `C' = k ((1 + e) C + a)`
    /// on each polynomial (the constant term takes `a`), so the cubics' values are the
    /// dispersed coefficients (to rounding); with a zero dispersion and `k = 1` the same bits.
    #[inline]
    fn disperse_cell(&self, mach: f64, mut cell: AeroCell) -> AeroCell {
        let k = self.density_ratio.get();
        let c = self.terms_at(mach, false);
        for (p, &[e, _, add, _]) in cell.coef.iter_mut().zip(c.terms.iter()) {
            let f = 1.0 + e;
            let kf = k * f;
            p[0] = k * (f * p[0] + add);
            p[1] *= kf;
            p[2] *= kf;
            p[3] *= kf;
        }
        cell
    }

    #[inline]
    fn disperse_aero(&self, mach: f64, mut a: Aero) -> Aero {
        let k = self.density_ratio.get();
        let c = self.terms_at(mach, true);
        apply_terms(c.terms[0], k, &mut a.cl, &mut a.dcl);
        apply_terms(c.terms[1], k, &mut a.cd, &mut a.dcd);
        apply_terms(c.terms[2], k, &mut a.cm, &mut a.dcm);
        a.cmq *= k;
        for v in &mut a.dcmq {
            *v *= k;
        }
        a
    }
}

impl<V: VehicleModel> VehicleModel for Dispersed<V> {
    fn reference(&self) -> Reference {
        self.inner.reference()
    }
    fn rocket(&self) -> Rocket {
        self.inner.rocket()
    }
    fn limits(&self) -> Limits {
        self.inner.limits()
    }
    #[inline]
    fn aero(&self, mach: f64, alpha: f64, delta_e: f64, log: &mut OutOfRangeLog) -> Aero {
        self.disperse_aero(mach, self.inner.aero(mach, alpha, delta_e, log))
    }
    #[inline]
    fn aero_basic(&self, mach: f64, alpha: f64, log: &mut OutOfRangeLog) -> Option<Aero> {
        // the undispersed basic part: the dispersion is applied to the combined result
        self.inner.aero_basic(mach, alpha, log)
    }
    #[inline]
    fn aero_with_basic(
        &self,
        basic: Option<&Aero>,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        log: &mut OutOfRangeLog,
    ) -> Aero {
        self.disperse_aero(
            mach,
            self.inner.aero_with_basic(basic, mach, alpha, delta_e, log),
        )
    }
    #[inline]
    fn aero_basic_values(&self, mach: f64, alpha: f64, log: &mut OutOfRangeLog) -> Option<Aero> {
        // undispersed, as `aero_basic`
        self.inner.aero_basic_values(mach, alpha, log)
    }
    #[inline]
    fn aero_delta(
        &self,
        basic: Option<&Aero>,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        section: &mut ElevonSection,
        log: &mut OutOfRangeLog,
    ) -> AeroDelta {
        self.disperse_delta(
            mach,
            self.inner
                .aero_delta(basic, mach, alpha, delta_e, section, log),
        )
    }
    #[inline]
    fn aero_cell(
        &self,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        section: &mut ElevonSection,
    ) -> Option<AeroCell> {
        let c = self.inner.aero_cell(mach, alpha, delta_e, section)?;
        Some(self.disperse_cell(mach, c))
    }
    #[inline]
    /// The inner vehicle's angle-of-attack engine effects, undispersed (the CT dispersion
    /// scales the thrust they act on).
    fn propulsion_alpha(
        &self,
        mach: f64,
        alpha: f64,
        log: &mut OutOfRangeLog,
    ) -> Option<PropulsionAlpha> {
        self.inner.propulsion_alpha(mach, alpha, log)
    }
    fn propulsion(&self, phi: f64, mach: f64, q_psf: f64, log: &mut OutOfRangeLog) -> Propulsion {
        let k = self.density_ratio.get();
        let mut p = self.inner.propulsion(phi, mach, k * q_psf, log);
        let [(et, det), (ei, dei)] = self.terms_at(mach, true).propulsion;
        let (ft, fi) = (k * (1.0 + et), 1.0 + ei);
        // d/dQ of CT(phi, M, k Q): chain rule k dCT/dQ
        p.dct = [
            ft * p.dct[0],
            k * det * p.ct_ft2 + ft * p.dct[1],
            ft * (k * p.dct[2]),
        ];
        p.ct_ft2 *= ft;
        p.disp = [
            fi * p.disp[0],
            dei * p.isp_s + fi * p.disp[1],
            fi * (k * p.disp[2]),
        ];
        p.isp_s *= fi;
        p
    }
    /// [`VehicleModel::propulsion`]'s CT and Isp (the same operations on them, so the same
    /// bits), partials zero.
    #[inline]
    fn propulsion_values(
        &self,
        phi: f64,
        mach: f64,
        q_psf: f64,
        log: &mut OutOfRangeLog,
    ) -> Propulsion {
        let k = self.density_ratio.get();
        let mut p = self.inner.propulsion_values(phi, mach, k * q_psf, log);
        let [(et, _), (ei, _)] = self.terms_at(mach, false).propulsion;
        p.ct_ft2 *= k * (1.0 + et);
        p.isp_s *= 1.0 + ei;
        p.dct = [0.0; 3];
        p.disp = [0.0; 3];
        p
    }
    fn mass_properties(&self, mass_lbm: f64) -> MassProperties {
        self.inner.mass_properties(mass_lbm)
    }
    #[inline]
    fn x_cg(&self, mass_lbm: f64) -> (f64, f64) {
        self.inner.x_cg(mass_lbm)
    }
    fn is_smooth(&self) -> bool {
        self.inner.is_smooth()
    }
}

/// `df/dk_rho` of the 7-state model over a dispersed vehicle at `(x, u)` and the ratio in force:
/// central difference with relative step `1e-6` (the trim warm start of `ctx` is restored, so
/// the caller's next evaluations are unchanged). Two extra model evaluations.
pub fn density_ratio_partial<V: VehicleModel>(
    model: &crate::model7::Model7<Dispersed<V>>,
    x: &crate::model7::State7,
    u: &crate::model7::Control7,
    ctx: &mut crate::EvalContext,
) -> crate::model7::State7 {
    let k = model.vehicle.density_ratio();
    let h = 1e-6 * k.abs().max(1e-3);
    let d0 = ctx.delta_e_prev_rad;
    model.vehicle.set_density_ratio(k + h);
    let fp = model.f(x, u, ctx);
    ctx.delta_e_prev_rad = d0;
    model.vehicle.set_density_ratio(k - h);
    let fm = model.f(x, u, ctx);
    ctx.delta_e_prev_rad = d0;
    model.vehicle.set_density_ratio(k);
    (fp - fm) / (2.0 * h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle_model::TestVehicle;

    fn field(c: f64, seed: u64) -> Perturbation {
        let modes = (0..6)
            .map(|i| {
                let s = (seed * 7 + i) as f64;
                FourierMode {
                    amplitude: 0.01 + 0.003 * s.sin(),
                    wavenumber: 0.3 + 0.2 * (1.3 * s).cos(),
                    phase: s,
                }
            })
            .collect();
        Perturbation::from_modes(c, modes)
    }

    fn dispersed() -> Dispersed<TestVehicle> {
        let d = VehicleDispersion {
            cl: CoefficientDispersion {
                relative: field(0.03, 1),
                additive: field(0.002, 2),
            },
            cd: CoefficientDispersion {
                // tabulated (cubic Hermite) and summed fields are both checked
                relative: field(0.05, 3).tabulate(0.0, 30.0, 0.05, 10_000),
                additive: field(-0.001, 4),
            },
            cm: CoefficientDispersion {
                relative: field(-0.02, 5),
                additive: field(0.0005, 6),
            },
            ct_relative: field(-0.04, 7).tabulate(0.0, 30.0, 0.05, 10_000),
            isp_relative: field(0.02, 8),
        };
        let v = Dispersed::new(TestVehicle::new(), d);
        v.set_density_ratio(1.07);
        v
    }

    /// The wrapper's partials against the workspace's finite-difference checker.
    #[test]
    fn jacobians_match_finite_differences() {
        let v = dispersed();
        let mut log = OutOfRangeLog::default();
        for &(mach, alpha, de) in &[(3.0, 0.05, 0.02), (7.5, 0.1, -0.1), (14.0, 0.02, 0.2)] {
            let x = [mach, alpha, de];
            let a = v.aero(mach, alpha, de, &mut log);
            let mut jac = vec![0.0; 9];
            let mut l2 = OutOfRangeLog::default();
            crate::fd::jacobian(
                &mut |x: &[f64], y: &mut [f64]| {
                    let a = v.aero(x[0], x[1], x[2], &mut l2);
                    y.copy_from_slice(&[a.cl, a.cd, a.cm]);
                },
                &x,
                &[1e-3, 1e-4, 1e-4],
                3,
                &mut jac,
            );
            let an: Vec<f64> = [a.dcl, a.dcd, a.dcm].concat();
            let err = crate::fd::max_rel_error(&jac, &an, 1e-6);
            assert!(err < 1e-7, "aero at {x:?}: {err:e}");
        }
        for &(phi, mach, q) in &[(0.5, 3.0, 900.0), (1.0, 9.0, 1100.0)] {
            let x = [phi, mach, q];
            let p = v.propulsion(phi, mach, q, &mut log);
            let mut jac = vec![0.0; 6];
            let mut l2 = OutOfRangeLog::default();
            crate::fd::jacobian(
                &mut |x: &[f64], y: &mut [f64]| {
                    let p = v.propulsion(x[0], x[1], x[2], &mut l2);
                    y.copy_from_slice(&[p.ct_ft2, p.isp_s]);
                },
                &x,
                &[1e-4, 1e-3, 1e-1],
                2,
                &mut jac,
            );
            let an: Vec<f64> = [p.dct, p.disp].concat();
            let err = crate::fd::max_rel_error(&jac, &an, 1e-6);
            assert!(err < 1e-7, "propulsion at {x:?}: {err:e}");
        }
    }

    /// The 7-state model over the dispersed vehicle (f_x, f_u, trim and dQ/dt gradients)
    /// against num-dual and finite differences with the crate's checker ([`crate::check`]).
    #[test]
    fn model7_over_dispersed_vehicle_jacobians() {
        use crate::model7::{Model7, ModelOptions};
        let m = Model7::new(dispersed(), ModelOptions::default());
        let r = crate::check::check_model7(&m, 300, 17);
        assert!(r.samples == 300, "{r:?}");
        for (name, w) in [
            ("jac_vs_dual", r.jac_vs_dual),
            ("jac_vs_fd", r.jac_vs_fd),
            ("trim_vs_dual", r.trim_vs_dual),
            ("qdot_vs_dual", r.qdot_vs_dual),
        ] {
            assert!(w.error < 1e-6, "{name}: {w:?}");
        }
        assert!(r.f_consistency < 1e-12, "{r:?}");
    }

    /// `df/dk_rho` ([`density_ratio_partial`]): (1) two step sizes agree; (2) the total
    /// altitude derivative of f under a ratio `k(h) = k0 + c (h - h0)` (finite differences in
    /// altitude) equals the frozen-ratio `f_x` radius column (num-dual-checked above) plus
    /// `c df/dk`. There is no num-dual path through the ratio (the wrapper holds it as a
    /// number), so the ratio partial itself is checked by finite differences only.
    #[test]
    fn density_ratio_partial_matches_finite_differences() {
        use crate::model7::{Control7, Model7, ModelOptions, State7};
        let m = Model7::new(dispersed(), ModelOptions::default());
        let mut ctx = crate::EvalContext::new();
        let r0 = m.options.planet.r_ref_ft;
        let slope = 2e-6; // dk/dh [1/ft]
        for &(h, v, ua, alpha) in &[(60_000.0, 4000.0, 0.8, 0.04), (90_000.0, 7000.0, 1.0, 0.02)] {
            let x = State7::from([r0 + h, 4.9, 0.5, v, 300.0, -50.0, 9000.0]);
            let u = Control7::new(ua, 0.0, alpha);
            m.vehicle.set_density_ratio(1.03);
            let fk = density_ratio_partial(&m, &x, &u, &mut ctx);
            // wider step
            let hk = 1e-4;
            m.vehicle.set_density_ratio(1.03 + hk);
            let fp = m.f(&x, &u, &mut ctx);
            m.vehicle.set_density_ratio(1.03 - hk);
            let fm = m.f(&x, &u, &mut ctx);
            let wide = (fp - fm) / (2.0 * hk);
            assert!((fk - wide).norm() < 1e-6 * wide.norm(), "{fk} vs {wide}");
            assert!(fk.norm() > 0.0);
            // total altitude derivative with k(h) = 1.03 + slope (h' - h)
            m.vehicle.set_density_ratio(1.03);
            let e = m.eval(&x, &u, &mut ctx);
            let dr = 1.0;
            let mut xp = x;
            xp[0] += dr;
            m.vehicle.set_density_ratio(1.03 + slope * dr);
            let a = m.f(&xp, &u, &mut ctx);
            let mut xm = x;
            xm[0] -= dr;
            m.vehicle.set_density_ratio(1.03 - slope * dr);
            let b = m.f(&xm, &u, &mut ctx);
            let fd = (a - b) / (2.0 * dr);
            let an = e.fx.column(0) + fk * slope;
            for i in 0..7 {
                let scale = fd[i].abs().max(1e-9 * fd.norm()).max(1e-300);
                assert!(
                    (an[i] - fd[i]).abs() < 1e-5 * scale.max(an[i].abs()) + 1e-12,
                    "row {i}: {} vs {}",
                    an[i],
                    fd[i]
                );
            }
        }
    }

    /// The tabulated field against the summed modes: values and derivatives.
    #[test]
    fn tabulated_field_matches_modes() {
        let p = field(0.01, 3);
        let t = p.clone().tabulate(0.0, 30.0, 0.1, 10_000);
        let mut worst = [0.0f64; 2];
        for i in 0..3000 {
            let x = -1.0 + i as f64 * 0.0107;
            let (a, b) = (p.eval(x), t.eval(x));
            worst[0] = worst[0].max((a.0 - b.0).abs());
            worst[1] = worst[1].max((a.1 - b.1).abs());
        }
        // amplitudes ~0.01, wavenumbers < 0.5: (0.1 * 0.5)^4 / 384 * 0.06 ~ 1e-9
        assert!(worst[0] < 1e-8 && worst[1] < 1e-6, "{worst:?}");
        // the interpolant's derivative is its own (finite differences of the values)
        for &x in &[3.33, 12.71, 29.95] {
            let h = 1e-6;
            let fd = (t.eval(x + h).0 - t.eval(x - h).0) / (2.0 * h);
            assert!(
                (fd - t.eval(x).1).abs() < 1e-8,
                "{x}: {fd} vs {:?}",
                t.eval(x)
            );
        }
    }

    /// The tabulation advances its modes four at a time; each knot must still sum the modes in
    /// their order, one mode at a time: the same bits as that plain loop, for every count of
    /// modes (whole groups, a remainder, both).
    #[test]
    fn tabulation_in_groups_gives_the_plain_loops_bits() {
        for k in 1..=9 {
            let modes: Vec<FourierMode> = (0..k)
                .map(|i| {
                    let s = (31 * k + i) as f64;
                    FourierMode {
                        amplitude: 0.01 + 0.003 * s.sin(),
                        wavenumber: (0.3 + 0.2 * (1.3 * s).cos())
                            * if i % 2 == 0 { 1.0 } else { -1.0 },
                        phase: s,
                    }
                })
                .collect();
            let (lo, hi, step) = (0.0, 30.0, 0.125);
            let t = Perturbation::from_modes(0.0, modes.clone()).tabulate(lo, hi, step, 10_000);
            let n = ((hi - lo) / step).ceil() as usize;
            let h = (hi - lo) / n as f64;
            let mut knots = vec![(0.0f64, 0.0f64); n + 1];
            for m in &modes {
                let (mut s, mut c) = (m.wavenumber * lo + m.phase).sin_cos();
                let (sr, cr) = (m.wavenumber * h).sin_cos();
                for kn in knots.iter_mut() {
                    kn.0 += m.amplitude * c;
                    kn.1 -= m.amplitude * m.wavenumber * s;
                    (s, c) = (s * cr + c * sr, c * cr - s * sr);
                }
            }
            let g = t.grid.as_ref().unwrap();
            assert_eq!(g.coef.len(), n, "{k} modes");
            for (i, w) in knots.windows(2).enumerate() {
                let want = Grid::cell_cubic(w[0], w[1], h);
                let bits = |c: &[f64; 4]| c.map(f64::to_bits);
                assert_eq!(bits(&g.coef[i]), bits(&want), "{k} modes, cell {i}");
            }
        }
    }

    /// `Perturbation::value` is `Perturbation::eval`'s value bit for bit (constant, summed,
    /// tabulated inside and outside the grid).
    #[test]
    fn value_is_eval_value_bits() {
        let summed = field(0.01, 3);
        let tab = summed.clone().tabulate(0.0, 30.0, 0.1, 10_000);
        let cst = Perturbation::constant(0.02);
        for i in 0..4000 {
            let x = -2.0 + i as f64 * 0.0087;
            for p in [&summed, &tab, &cst] {
                assert_eq!(p.value(x).to_bits(), p.eval(x).0.to_bits(), "{x}");
            }
        }
    }

    /// The Mach-term cache: values-only terms (the values path) and terms with partials
    /// (the Jacobian path) at the same Mach number give the same dispersed values, and the
    /// partials after a values-only call are complete (checked by finite differences above;
    /// here: the same Aero whatever the call order).
    #[test]
    fn mach_terms_cache_order_is_irrelevant() {
        let v = dispersed();
        let w = dispersed();
        let mut log = OutOfRangeLog::default();
        for &(mach, alpha, de) in &[(3.0, 0.05, 0.02), (7.5, 0.1, -0.1)] {
            let b = v.aero_basic_values(mach, alpha, &mut log);
            let mut sec = ElevonSection::default();
            let d1 = v.aero_delta(b.as_ref(), mach, alpha, de, &mut sec, &mut log);
            let a1 = v.aero(mach, alpha, de, &mut log);
            let p1 = v.propulsion_values(0.7, mach, 900.0, &mut log);
            let q1 = v.propulsion(0.7, mach, 900.0, &mut log);
            // the other order on a fresh wrapper
            let q2 = w.propulsion(0.7, mach, 900.0, &mut log);
            let p2 = w.propulsion_values(0.7, mach, 900.0, &mut log);
            let a2 = w.aero(mach, alpha, de, &mut log);
            let mut sec = ElevonSection::default();
            let d2 = w.aero_delta(b.as_ref(), mach, alpha, de, &mut sec, &mut log);
            assert_eq!(
                format!("{a1:?} {d1:?} {p1:?} {q1:?}"),
                format!("{a2:?} {d2:?} {p2:?} {q2:?}")
            );
        }
    }

    /// Zero dispersion and unit density ratio: the inner vehicle's outputs, bit for bit.
    #[test]
    fn zero_dispersion_is_identity() {
        let inner = TestVehicle::new();
        let v = Dispersed::new(inner, VehicleDispersion::default());
        let mut log = OutOfRangeLog::default();
        let (a, b) = (
            v.aero(5.0, 0.07, 0.03, &mut log),
            inner.aero(5.0, 0.07, 0.03, &mut log),
        );
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        let (a, b) = (
            v.propulsion(0.8, 5.0, 1000.0, &mut log),
            inner.propulsion(0.8, 5.0, 1000.0, &mut log),
        );
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }

    /// A density ratio is flying in a denser atmosphere: lift, drag and thrust scale with it.
    #[test]
    fn density_ratio_scales_forces() {
        let inner = TestVehicle::new();
        let v = Dispersed::new(inner, VehicleDispersion::default());
        v.set_density_ratio(1.1);
        let mut log = OutOfRangeLog::default();
        let a = v.aero(5.0, 0.07, 0.03, &mut log);
        let b = inner.aero(5.0, 0.07, 0.03, &mut log);
        assert!((a.cl / b.cl - 1.1).abs() < 1e-14 && (a.cd / b.cd - 1.1).abs() < 1e-14);
        let p = v.propulsion(0.8, 5.0, 1000.0, &mut log);
        let pq = inner.propulsion(0.8, 5.0, 1100.0, &mut log);
        // thrust Q CT' = (1.1 Q) CT(1.1 Q)
        assert!((1000.0 * p.ct_ft2 - 1100.0 * pq.ct_ft2).abs() < 1e-9 * pq.ct_ft2 * 1100.0);
        assert_eq!(p.isp_s, pq.isp_s);
    }
}
