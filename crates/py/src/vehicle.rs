//! `hsv.Vehicle`: the data-driven vehicle of `hsv_dynamics` and its 7- and 9-state models
//! ([`Model7`], [`Model9`]) over numpy batches, with the GIL released and rows evaluated in
//! parallel (rayon).
//!
//! Every row is evaluated with a fresh [`EvalContext`], so the trim of the 7-state model starts
//! from delta_e = 0 at every row and a row's result does not depend on the batch it is in.

use std::path::PathBuf;

use hsv_dynamics::atmosphere::Atmosphere;
use hsv_dynamics::model7::{Control7, ElevonMode, Model7, ModelOptions, State7};
use hsv_dynamics::model9::{Control9, Model9, State9};
use hsv_dynamics::planet::Planet;
use hsv_dynamics::trim::TrimStatus;
use hsv_dynamics::vehicle::{OutOfRangeLog, Vehicle};
use hsv_dynamics::{Engines, EvalContext, NoTrimReport};
use numpy::IntoPyArray;
use numpy::ndarray::{ArrayD, IxDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use rayon::prelude::*;

use crate::arrays::{flat, rows, same_rows, shape_text};
use crate::atmosphere::parse_model;
use crate::errors::{OutOfRangeWarning, TrimWarning, vehicle_error, warn};

/// Rows per parallel job.
const CHUNK: usize = 64;

/// What a batch collected besides its outputs.
#[derive(Default, Clone, Copy)]
struct Acc {
    log: OutOfRangeLog,
    no_trim: usize,
    first_no_trim: Option<(usize, NoTrimReport)>,
}

impl Acc {
    fn absorb(&mut self, i: usize, ctx: &EvalContext) {
        self.log.merge(&ctx.log);
        if ctx.trim.no_trim > 0 {
            self.no_trim += 1;
            if self.first_no_trim.is_none() {
                self.first_no_trim = ctx.trim.last_no_trim.map(|r| (i, r));
            }
        }
    }
    fn merge(mut self, o: Acc) -> Acc {
        self.log.merge(&o.log);
        self.no_trim += o.no_trim;
        self.first_no_trim = match (self.first_no_trim, o.first_no_trim) {
            (Some(a), Some(b)) => Some(if a.0 <= b.0 { a } else { b }),
            (a, b) => a.or(b),
        };
        self
    }
    /// Issue the warnings this batch calls for.
    fn report(&self, py: Python<'_>, n: usize) -> PyResult<()> {
        if !self.log.is_empty() {
            warn::<OutOfRangeWarning>(py, &self.log.to_string())?;
        }
        if let Some((i, r)) = self.first_no_trim {
            warn::<TrimWarning>(
                py,
                &format!(
                    "{} of {n} rows have no elevon trim inside the deflection limits (first: row {i}, Mach {:.4}, \
                     alpha {:.5} rad: delta_e held at {:.5} rad, moment-coefficient residual {:.3e})",
                    self.no_trim, r.mach, r.alpha_rad, r.delta_e_rad, r.residual
                ),
            )?;
        }
        Ok(())
    }
}

/// Evaluate `n` rows in parallel into `K` row-major output buffers of the given widths.
fn par_rows<const K: usize, F>(n: usize, widths: [usize; K], f: F) -> ([Vec<f64>; K], Acc)
where
    F: Fn(usize, [&mut [f64]; K], &mut Acc) + Sync,
{
    let mut bufs: [Vec<f64>; K] = std::array::from_fn(|k| vec![0.0; n * widths[k]]);
    let mut jobs: Vec<(usize, [&mut [f64]; K])> = Vec::with_capacity(n.div_ceil(CHUNK));
    {
        let mut k = 0;
        let mut iters = bufs.each_mut().map(|b| {
            let w = widths[k];
            k += 1;
            b.chunks_mut(CHUNK * w)
        });
        for j in 0..n.div_ceil(CHUNK) {
            let slices = iters.each_mut().map(|it| it.next().unwrap_or_default());
            jobs.push((j * CHUNK, slices));
        }
    }
    let acc = jobs
        .into_par_iter()
        .map(|(start, mut sl)| {
            let mut acc = Acc::default();
            let rows_here = (n - start).min(CHUNK);
            for r in 0..rows_here {
                let mut k = 0;
                let row = sl.each_mut().map(|s| {
                    let w = widths[k];
                    k += 1;
                    &mut s[r * w..(r + 1) * w]
                });
                f(start + r, row, &mut acc);
            }
            acc
        })
        .reduce(Acc::default, Acc::merge);
    (bufs, acc)
}

/// Copy an nalgebra matrix (column-major) into a row-major slice.
fn put<const R: usize, const C: usize>(dst: &mut [f64], m: &nalgebra::SMatrix<f64, R, C>) {
    for r in 0..R {
        for c in 0..C {
            dst[r * C + c] = m[(r, c)];
        }
    }
}

/// A numpy array of `shape` from a row-major buffer (no copy).
fn array<'py, T: numpy::Element>(
    py: Python<'py>,
    v: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let a = ArrayD::from_shape_vec(IxDyn(shape), v)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any())
}

/// Output shape: `(N, dims...)` for a batch, `(dims...)` for one row.
fn shape(n: usize, batched: bool, dims: &[usize]) -> Vec<usize> {
    let mut s = Vec::with_capacity(dims.len() + 1);
    if batched {
        s.push(n);
    }
    s.extend_from_slice(dims);
    s
}

/// Model options from keyword arguments.
fn model_options(
    atmosphere: &str,
    j2: bool,
    airbreathing: bool,
    rocket: bool,
    elevon: Option<f64>,
    aerodynamics: bool,
) -> PyResult<ModelOptions> {
    let kind = parse_model(atmosphere)?;
    if let Some(d) = elevon
        && !d.is_finite()
    {
        return Err(PyValueError::new_err(format!(
            "elevon = {d}; must be finite (rad) or None for trim"
        )));
    }
    Ok(ModelOptions {
        planet: if j2 {
            Planet::with_j2()
        } else {
            Planet::default()
        },
        atmosphere: Atmosphere::new(kind),
        engines: Engines {
            airbreathing,
            rocket,
        },
        elevon: match elevon {
            None => ElevonMode::Trim,
            Some(d) => ElevonMode::Fixed(d),
        },
        aerodynamics,
    })
}

/// Inputs broadcast against each other: each a scalar (size 1) or of one common shape
/// (the output shape; the first argument's shape when all are of size 1).
fn broadcast<const K: usize>(
    args: [(&Bound<'_, PyAny>, &str); K],
) -> PyResult<([Vec<f64>; K], Vec<usize>)> {
    let mut vals: [Vec<f64>; K] = std::array::from_fn(|_| Vec::new());
    let mut shapes: Vec<Vec<usize>> = Vec::with_capacity(K);
    for (k, (obj, what)) in args.iter().enumerate() {
        let (v, s) = flat(obj, what)?;
        vals[k] = v;
        shapes.push(s);
    }
    let big: Vec<usize> = (0..K).filter(|&k| vals[k].len() != 1).collect();
    if let Some(&k0) = big.first() {
        for &k in &big[1..] {
            if shapes[k] != shapes[k0] {
                return Err(PyValueError::new_err(format!(
                    "{} has shape {} but {} has shape {}; they must match (or be scalars)",
                    args[k].1,
                    shape_text(&shapes[k]),
                    args[k0].1,
                    shape_text(&shapes[k0])
                )));
            }
        }
        Ok((vals, shapes.swap_remove(k0)))
    } else {
        Ok((vals, shapes.swap_remove(0)))
    }
}

#[inline]
fn at(v: &[f64], i: usize) -> f64 {
    if v.len() == 1 { v[0] } else { v[i] }
}

/// A vehicle: aerodynamic and propulsion tables, mass properties, rocket and limits, with the
/// seed's 7-state (trimmed) and 9-state models.
///
/// Build with ``Vehicle.load(path)`` or ``Vehicle.winged_cone()``. Units are those of
/// ``hsv_dynamics``: ft, s, slug, lbf, rad (mass STATE in slug; mass-property fits in lbm).
#[pyclass(name = "Vehicle", module = "hsv", frozen)]
pub struct PyVehicle {
    inner: Vehicle,
}

#[pymethods]
impl PyVehicle {
    /// Load a ``vehicle.toml`` (table files relative to it).
    ///
    /// Raises ``OSError`` when a file cannot be read and ``ValueError`` for bad content (the
    /// message names the file, the field and the allowed range).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(Self {
            inner: Vehicle::load(&path).map_err(vehicle_error)?,
        })
    }

    /// The embedded default vehicle: the NASA TM-102610 winged-cone of the seed.
    #[staticmethod]
    fn winged_cone() -> Self {
        Self {
            inner: Vehicle::winged_cone(),
        }
    }

    /// Vehicle name from its file.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Reference geometry: ``s_ref_ft2``, ``c_ref_ft``, ``b_ref_ft``, ``mrc_from_nose_ft``.
    #[getter]
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.inner.reference;
        let d = PyDict::new(py);
        d.set_item("s_ref_ft2", r.s_ref_ft2)?;
        d.set_item("c_ref_ft", r.c_ref_ft)?;
        d.set_item("b_ref_ft", r.b_ref_ft)?;
        d.set_item("mrc_from_nose_ft", r.mrc_from_nose_ft)?;
        Ok(d)
    }

    /// Limits: ``delta_e_min_rad``, ``delta_e_max_rad``, ``alpha_min_rad``, ``alpha_max_rad``,
    /// ``phi_max``.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let l = self.inner.limits;
        let d = PyDict::new(py);
        d.set_item("delta_e_min_rad", l.delta_e_min_rad)?;
        d.set_item("delta_e_max_rad", l.delta_e_max_rad)?;
        d.set_item("alpha_min_rad", l.alpha_min_rad)?;
        d.set_item("alpha_max_rad", l.alpha_max_rad)?;
        d.set_item("phi_max", l.phi_max)?;
        Ok(d)
    }

    /// Leg-3 rocket: ``isp_s``, ``thrust_max_lbf``, ``throttle_min``, ``throttle_max``,
    /// ``x_arm_ft`` (gimbal point aft of the moment reference centre), ``gimbal_max_rad``.
    #[getter]
    fn rocket<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.inner.rocket;
        let d = PyDict::new(py);
        d.set_item("isp_s", r.isp_s)?;
        d.set_item("thrust_max_lbf", r.thrust_max_lbf)?;
        d.set_item("throttle_min", r.throttle_min)?;
        d.set_item("throttle_max", r.throttle_max)?;
        d.set_item("x_arm_ft", r.x_arm_ft)?;
        d.set_item("gimbal_max_rad", r.gimbal_max_rad)?;
        Ok(d)
    }

    /// Seven-state trimmed model (seed V.B.3.b, Eq V.70; Jacobians appendix B).
    ///
    /// seven_state(x, u, *, atmosphere="smooth", j2=False, airbreathing=True, rocket=False,
    ///             elevon=None, aerodynamics=True) -> (f, f_x, f_u)
    ///
    /// Parameters
    /// ----------
    /// x : array, shape (N, 7) or (7,)
    ///     States ``(r [ft], nu [rad], mu [rad], v1, v2, v3 [ft/s, north-east-down, Earth
    ///     relative], m [slug])``.
    /// u : array, shape (N, 3) or (3,)
    ///     Controls ``(u_a, u_R, alpha [rad])``: ``Phi_a = u_a**2`` (Eq V.91),
    ///     ``Phi_R = 1/(1 + u_R**2)`` (Eq V.92).
    /// atmosphere : {"smooth", "us76", "table1km"}
    /// j2 : bool
    ///     Add the J2 gravity term.
    /// airbreathing, rocket : bool
    ///     Which engines are on.
    /// elevon : float or None
    ///     None: trim the elevon at every row (Section V.B.3.f); a number: hold it [rad].
    /// aerodynamics : bool
    ///     Aerodynamic forces on.
    ///
    /// Returns
    /// -------
    /// f : (N, 7), f_x : (N, 7, 7), f_u : (N, 7, 3)
    ///     dx/dt and its analytic Jacobians (unbatched shapes for 1-D input).
    ///
    /// Out-of-range table evaluations raise an ``hsv.OutOfRangeWarning`` naming table, axis,
    /// worst value and range; rows without trim inside the limits an ``hsv.TrimWarning``.
    /// ``ValueError`` for wrong shapes, NaN or unknown options. GIL released; rows in parallel.
    #[pyo3(signature = (x, u, *, atmosphere = "smooth", j2 = false, airbreathing = true, rocket = false, elevon = None, aerodynamics = true))]
    #[allow(clippy::too_many_arguments)]
    fn seven_state<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
        atmosphere: &str,
        j2: bool,
        airbreathing: bool,
        rocket: bool,
        elevon: Option<f64>,
        aerodynamics: bool,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let opts = model_options(atmosphere, j2, airbreathing, rocket, elevon, aerodynamics)?;
        let (xr, ur) = (rows(x, 7, "x")?, rows(u, 3, "u")?);
        same_rows(&xr, &ur, "x", "u")?;
        let model = Model7::new(&self.inner, opts);
        let n = xr.n;
        let ([f, fx, fu], acc) = py.detach(|| {
            par_rows(n, [7, 49, 21], |i, [f, fx, fu], acc| {
                let mut ctx = EvalContext::new();
                let e = model.eval(
                    &State7::from_row_slice(xr.row(i)),
                    &Control7::from_row_slice(ur.row(i)),
                    &mut ctx,
                );
                f.copy_from_slice(e.f.as_slice());
                put(fx, &e.fx);
                put(fu, &e.fu);
                acc.absorb(i, &ctx);
            })
        });
        acc.report(py, n)?;
        let b = xr.batched;
        PyTuple::new(
            py,
            [
                array(py, f, &shape(n, b, &[7]))?,
                array(py, fx, &shape(n, b, &[7, 7]))?,
                array(py, fu, &shape(n, b, &[7, 3]))?,
            ],
        )
    }

    /// Nine-state model (seed V.B.2.b, Eq V.19; Jacobians appendix A).
    ///
    /// nine_state(x, u, *, atmosphere="smooth", j2=False, airbreathing=True, rocket=False,
    ///            aerodynamics=True) -> (f, f_x, f_u)
    ///
    /// Parameters
    /// ----------
    /// x : array, shape (N, 9) or (9,)
    ///     States ``(r [ft], nu, mu [rad], v1, v2, v3 [ft/s], theta [rad], q [rad/s], m [slug])``.
    /// u : array, shape (N, 4) or (4,)
    ///     Controls ``(u_a, u_R, delta_e [rad], delta_R [rad])``.
    ///
    /// Returns
    /// -------
    /// f : (N, 9), f_x : (N, 9, 9), f_u : (N, 9, 4)
    ///
    /// Options, warnings and errors as for ``seven_state`` (there is no trim: delta_e is a
    /// control).
    #[pyo3(signature = (x, u, *, atmosphere = "smooth", j2 = false, airbreathing = true, rocket = false, aerodynamics = true))]
    #[allow(clippy::too_many_arguments)]
    fn nine_state<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
        atmosphere: &str,
        j2: bool,
        airbreathing: bool,
        rocket: bool,
        aerodynamics: bool,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let opts = model_options(atmosphere, j2, airbreathing, rocket, None, aerodynamics)?;
        let (xr, ur) = (rows(x, 9, "x")?, rows(u, 4, "u")?);
        same_rows(&xr, &ur, "x", "u")?;
        let model = Model9::new(&self.inner, opts);
        let n = xr.n;
        let ([f, fx, fu], acc) = py.detach(|| {
            par_rows(n, [9, 81, 36], |i, [f, fx, fu], acc| {
                let mut ctx = EvalContext::new();
                let e = model.eval(
                    &State9::from_row_slice(xr.row(i)),
                    &Control9::from_row_slice(ur.row(i)),
                    &mut ctx,
                );
                f.copy_from_slice(e.f.as_slice());
                put(fx, &e.fx);
                put(fu, &e.fu);
                acc.absorb(i, &ctx);
            })
        });
        acc.report(py, n)?;
        let b = xr.batched;
        PyTuple::new(
            py,
            [
                array(py, f, &shape(n, b, &[9]))?,
                array(py, fx, &shape(n, b, &[9, 9]))?,
                array(py, fu, &shape(n, b, &[9, 4]))?,
            ],
        )
    }

    /// Elevon trim of the 7-state model at a batch of states and controls (Section V.B.3.f).
    ///
    /// trim(x, u, *, atmosphere="smooth", j2=False, airbreathing=True, rocket=False) -> dict
    ///
    /// ``x`` (N, 7) and ``u`` (N, 3) as for ``seven_state``. Returns a dict of arrays:
    /// ``delta_e_rad`` (N,), ``residual`` (N,) moment-coefficient residual, ``converged``
    /// (N,) bool (False: no trim inside the limits, delta_e at the limit), ``ddelta_e`` (N, 10)
    /// the trim derivative d delta_e / d(x, u) of Eq V.141 (zero where not converged) and
    /// ``evaluations`` (N,) aerodynamic evaluations spent. Rows without trim raise no warning
    /// here: read ``converged``.
    #[pyo3(signature = (x, u, *, atmosphere = "smooth", j2 = false, airbreathing = true, rocket = false))]
    #[allow(clippy::too_many_arguments)]
    fn trim<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
        atmosphere: &str,
        j2: bool,
        airbreathing: bool,
        rocket: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let opts = model_options(atmosphere, j2, airbreathing, rocket, None, true)?;
        let (xr, ur) = (rows(x, 7, "x")?, rows(u, 3, "u")?);
        same_rows(&xr, &ur, "x", "u")?;
        let model = Model7::new(&self.inner, opts);
        let n = xr.n;
        let ([de, res, conv, dd, evals], acc) = py.detach(|| {
            par_rows(n, [1, 1, 1, 10, 1], |i, [de, res, conv, dd, evals], acc| {
                let mut ctx = EvalContext::new();
                let e = model.eval(
                    &State7::from_row_slice(xr.row(i)),
                    &Control7::from_row_slice(ur.row(i)),
                    &mut ctx,
                );
                de[0] = e.delta_e_rad;
                dd.copy_from_slice(&e.ddelta_e);
                if let Some(t) = e.trim {
                    res[0] = t.residual;
                    conv[0] = if t.status == TrimStatus::Converged {
                        1.0
                    } else {
                        0.0
                    };
                    evals[0] = t.evaluations as f64;
                }
                ctx.trim = Default::default();
                acc.absorb(i, &ctx);
            })
        });
        acc.report(py, n)?;
        let b = xr.batched;
        let d = PyDict::new(py);
        d.set_item("delta_e_rad", array(py, de, &shape(n, b, &[]))?)?;
        d.set_item("residual", array(py, res, &shape(n, b, &[]))?)?;
        d.set_item(
            "converged",
            array(
                py,
                conv.iter().map(|&c| c == 1.0).collect::<Vec<bool>>(),
                &shape(n, b, &[]),
            )?,
        )?;
        d.set_item("ddelta_e", array(py, dd, &shape(n, b, &[10]))?)?;
        d.set_item(
            "evaluations",
            array(
                py,
                evals.iter().map(|&e| e as i64).collect::<Vec<i64>>(),
                &shape(n, b, &[]),
            )?,
        )?;
        Ok(d)
    }

    /// Aerodynamic coefficients (basic + both elevons, about the moment reference centre; no
    /// Cmq term, no c.g. transfer) and their partials.
    ///
    /// aero(mach, alpha_rad, delta_e_rad) -> dict
    ///
    /// Arguments are arrays of one shape S (or scalars, broadcast). Returns ``cl``, ``cd``,
    /// ``cm``, ``cmq`` (shape S) and ``dcl``, ``dcd``, ``dcm``, ``dcmq`` (shape S + (3,)):
    /// partials with respect to (Mach, alpha [rad], delta_e [rad]). delta_e is positive
    /// trailing edge up.
    fn aero<'py>(
        &self,
        py: Python<'py>,
        mach: &Bound<'py, PyAny>,
        alpha_rad: &Bound<'py, PyAny>,
        delta_e_rad: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let ([m, a, de], s) = broadcast([
            (mach, "mach"),
            (alpha_rad, "alpha_rad"),
            (delta_e_rad, "delta_e_rad"),
        ])?;
        let n = m.len().max(a.len()).max(de.len());
        let v = &self.inner;
        let ([cl, cd, cm, cmq, dcl, dcd, dcm, dcmq], acc) = py.detach(|| {
            par_rows(
                n,
                [1, 1, 1, 1, 3, 3, 3, 3],
                |i, [cl, cd, cm, cmq, dcl, dcd, dcm, dcmq], acc| {
                    let mut log = OutOfRangeLog::new();
                    let r = v.aero(at(&m, i), at(&a, i), at(&de, i), &mut log);
                    (cl[0], cd[0], cm[0], cmq[0]) = (r.cl, r.cd, r.cm, r.cmq);
                    dcl.copy_from_slice(&r.dcl);
                    dcd.copy_from_slice(&r.dcd);
                    dcm.copy_from_slice(&r.dcm);
                    dcmq.copy_from_slice(&r.dcmq);
                    acc.log.merge(&log);
                },
            )
        });
        acc.report(py, n)?;
        let s3: Vec<usize> = s.iter().copied().chain([3]).collect();
        let d = PyDict::new(py);
        for (k, val) in [("cl", cl), ("cd", cd), ("cm", cm), ("cmq", cmq)] {
            d.set_item(k, array(py, val, &s)?)?;
        }
        for (k, val) in [("dcl", dcl), ("dcd", dcd), ("dcm", dcm), ("dcmq", dcmq)] {
            d.set_item(k, array(py, val, &s3)?)?;
        }
        Ok(d)
    }

    /// Air-breathing propulsion: thrust coefficient ``ct_ft2`` (thrust = q * CT) and ``isp_s``,
    /// with partials ``dct``, ``disp`` (shape S + (3,)) with respect to (phi, Mach, q_psf).
    ///
    /// propulsion(phi, mach, q_psf) -> dict
    fn propulsion<'py>(
        &self,
        py: Python<'py>,
        phi: &Bound<'py, PyAny>,
        mach: &Bound<'py, PyAny>,
        q_psf: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let ([p, m, q], s) = broadcast([(phi, "phi"), (mach, "mach"), (q_psf, "q_psf")])?;
        let n = p.len().max(m.len()).max(q.len());
        let v = &self.inner;
        let ([ct, isp, dct, disp], acc) = py.detach(|| {
            par_rows(n, [1, 1, 3, 3], |i, [ct, isp, dct, disp], acc| {
                let mut log = OutOfRangeLog::new();
                let r = v.propulsion(at(&p, i), at(&m, i), at(&q, i), &mut log);
                (ct[0], isp[0]) = (r.ct_ft2, r.isp_s);
                dct.copy_from_slice(&r.dct);
                disp.copy_from_slice(&r.disp);
                acc.log.merge(&log);
            })
        });
        acc.report(py, n)?;
        let s3: Vec<usize> = s.iter().copied().chain([3]).collect();
        let d = PyDict::new(py);
        d.set_item("ct_ft2", array(py, ct, &s)?)?;
        d.set_item("isp_s", array(py, isp, &s)?)?;
        d.set_item("dct", array(py, dct, &s3)?)?;
        d.set_item("disp", array(py, disp, &s3)?)?;
        Ok(d)
    }

    /// Mass properties (seed Eqs V.14-V.15) at masses in lbm: ``iyy_slugft2``, ``diyy_dm``
    /// (per lbm), ``x_cg_ft`` (positive AFT of the moment reference centre), ``dx_cg_dm``.
    fn mass_properties<'py>(
        &self,
        py: Python<'py>,
        mass_lbm: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (m, s) = flat(mass_lbm, "mass_lbm")?;
        let mut out: [Vec<f64>; 4] = Default::default();
        for &x in &m {
            let p = self.inner.mass_properties(x);
            for (o, v) in out
                .iter_mut()
                .zip([p.iyy_slugft2, p.diyy_dm, p.x_cg_ft, p.dx_cg_dm])
            {
                o.push(v);
            }
        }
        let d = PyDict::new(py);
        for (k, v) in ["iyy_slugft2", "diyy_dm", "x_cg_ft", "dx_cg_dm"]
            .into_iter()
            .zip(out)
        {
            d.set_item(k, array(py, v, &s)?)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!("Vehicle(name={:?})", self.inner.name)
    }
}
