//! `hsv.Table`: N-D tables of `hsv_tables`, evaluated over numpy batches by
//! [`hsv_tables::Table::eval_batch`] with the GIL released.

use std::path::PathBuf;

use hsv_tables::{
    Axis, AxisMask, BatchOut, Extrapolate, MAX_DIMS, Scheme, Slopes, Table, TableOptions, TableSet,
};
use numpy::ndarray::{Array1, Array2, ShapeBuilder};
use numpy::{IntoPyArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};
use rayon::prelude::*;

use crate::arrays::{as_f64, shape_text};
use crate::errors::{OutOfRangeWarning, table_error, warn};

fn parse_scheme(s: &str) -> PyResult<Scheme> {
    match s.to_ascii_lowercase().as_str() {
        "draper" => Ok(Scheme::Draper),
        "tensor" | "tensor_hermite" | "tensor-hermite" => Ok(Scheme::TensorHermite),
        "linear" => Ok(Scheme::Linear),
        _ => Err(PyValueError::new_err(format!(
            "scheme `{s}`: expected \"draper\", \"tensor\" or \"linear\""
        ))),
    }
}

fn scheme_name(s: Scheme) -> &'static str {
    match s {
        Scheme::Draper => "draper",
        Scheme::TensorHermite => "tensor",
        Scheme::Linear => "linear",
    }
}

fn parse_slopes(s: &str) -> PyResult<Slopes> {
    match s.to_ascii_lowercase().as_str() {
        "draper" => Ok(Slopes::Draper),
        "monotone" | "fritsch_carlson" | "fritsch-carlson" => Ok(Slopes::MonotoneFritschCarlson),
        _ => Err(PyValueError::new_err(format!(
            "slopes `{s}`: expected \"draper\" or \"monotone\""
        ))),
    }
}

fn slopes_name(s: Slopes) -> &'static str {
    match s {
        Slopes::Draper => "draper",
        Slopes::MonotoneFritschCarlson => "monotone",
    }
}

fn parse_extrapolate_word(s: &str) -> PyResult<Extrapolate> {
    match s.to_ascii_lowercase().as_str() {
        "clamp" => Ok(Extrapolate::Clamp),
        "linear" => Ok(Extrapolate::LinearExtrapolate),
        "error" => Ok(Extrapolate::Error),
        _ => Err(PyValueError::new_err(format!(
            "extrapolate `{s}`: expected \"clamp\", \"linear\" or \"error\""
        ))),
    }
}

fn extrapolate_name(e: Extrapolate) -> &'static str {
    match e {
        Extrapolate::Clamp => "clamp",
        Extrapolate::LinearExtrapolate => "linear",
        Extrapolate::Error => "error",
    }
}

/// The `extrapolate` argument: one policy for every axis or one per axis.
#[derive(FromPyObject)]
pub enum ExtrapolateArg {
    /// Same policy on every axis.
    #[pyo3(transparent)]
    One(String),
    /// One policy per axis.
    #[pyo3(transparent)]
    PerAxis(Vec<String>),
}

impl Default for ExtrapolateArg {
    fn default() -> Self {
        Self::One("clamp".to_string())
    }
}

/// Options from the keyword arguments.
fn options(
    scheme: &str,
    slopes: &str,
    extrapolate: &ExtrapolateArg,
    ndim: usize,
) -> PyResult<TableOptions> {
    let mut o = TableOptions::scheme(parse_scheme(scheme)?).with_slopes(parse_slopes(slopes)?);
    match extrapolate {
        ExtrapolateArg::One(word) => o = o.with_extrapolate_all(parse_extrapolate_word(word)?),
        ExtrapolateArg::PerAxis(words) => {
            if words.len() != ndim {
                return Err(PyValueError::new_err(format!(
                    "extrapolate has {} entries; the table has {ndim} axes",
                    words.len()
                )));
            }
            for (i, w) in words.iter().enumerate() {
                o = o.with_extrapolate(i, parse_extrapolate_word(w)?);
            }
        }
    }
    Ok(o)
}

/// An N-D table (1 to 6 axes) with value and gradient interpolation.
///
/// Table(axes, values, scheme="draper", slopes="draper", extrapolate="clamp", names=None, name="table")
///
/// Parameters
/// ----------
/// axes : sequence of 1-D arrays
///     Grid points of each axis, strictly increasing, at least 2 each (1 to 6 axes).
/// values : array
///     Table values, shape ``(len(axes[0]), ..., len(axes[-1]))``, or flat in C order
///     (last axis fastest).
/// scheme : {"draper", "tensor", "linear"}
///     ``"draper"``: the seed's dimension-reduction cubic Hermite (Draper 1991, V.A.2);
///     ``"tensor"``: tensor-product cubic Hermite with cross derivatives (C1);
///     ``"linear"``: multilinear.
/// slopes : {"draper", "monotone"}
///     Node-slope rule: the seed's Eqs V.1-V.2, or Fritsch-Carlson monotone slopes.
/// extrapolate : {"clamp", "linear", "error"} or a list of them, one per axis
///     Outside an axis' range: hold the boundary value (gradient 0 along that axis), continue
///     along the boundary tangent, or raise ``ValueError`` naming the axis and its range.
/// names : sequence of str, optional
///     Axis names (with units, e.g. ``"alpha_deg"``); default ``x0, x1, ...``.
/// name : str
///     Table name, used in messages.
///
/// Raises
/// ------
/// ValueError
///     Bad axes (too few points, not increasing, non-finite), wrong number of values, or an
///     unknown option word. The message is the Rust library's and names the table and axis.
#[pyclass(name = "Table", module = "hsv", frozen)]
pub struct PyTable {
    inner: Table,
}

impl PyTable {
    /// Batch evaluation with the GIL released; warns about out-of-range points.
    /// Returns values, SoA gradients (empty unless `grad`), per-point masks (empty unless
    /// `want_masks`) and N.
    #[allow(clippy::type_complexity)]
    fn run(
        &self,
        py: Python<'_>,
        points: &Bound<'_, PyAny>,
        grad: bool,
        want_masks: bool,
    ) -> PyResult<(Vec<f64>, Vec<f64>, Vec<AxisMask>, usize)> {
        let t = &self.inner;
        let d = t.ndim();
        let (cols, n) = columns(points, d)?;
        let res = py.detach(|| {
            let mut values = vec![0.0; n];
            let mut g = if grad { vec![0.0; n * d] } else { Vec::new() };
            let mut masks = vec![AxisMask(0); if want_masks { n } else { 0 }];
            let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
            let r = t.eval_batch(
                &refs,
                BatchOut {
                    values: &mut values,
                    grad: if grad { Some(&mut g) } else { None },
                    masks: if want_masks { Some(&mut masks) } else { None },
                },
            );
            r.map(|union| {
                let report = if union.any() {
                    Some(out_of_range_report(t, &cols, union))
                } else {
                    None
                };
                (values, g, masks, report)
            })
        });
        let (values, g, masks, report) = res.map_err(table_error)?;
        if let Some(msg) = report {
            warn::<OutOfRangeWarning>(py, &msg)?;
        }
        Ok((values, g, masks, n))
    }

    fn build(
        axes: &Bound<'_, PyAny>,
        values: &Bound<'_, PyAny>,
        scheme: &str,
        slopes: &str,
        extrapolate: &ExtrapolateArg,
        names: Option<Vec<String>>,
        name: &str,
    ) -> PyResult<Table> {
        let axis_objs: Vec<Bound<'_, PyAny>> = axes
            .try_iter()
            .map_err(|_| PyValueError::new_err("axes must be a sequence of 1-D arrays"))?
            .collect::<PyResult<_>>()?;
        let nd = axis_objs.len();
        if nd == 0 || nd > MAX_DIMS {
            return Err(PyValueError::new_err(format!(
                "table `{name}`: {nd} axes; a table has 1 to {MAX_DIMS} axes"
            )));
        }
        let names = match names {
            Some(n) if n.len() != nd => {
                return Err(PyValueError::new_err(format!(
                    "names has {} entries; there are {nd} axes",
                    n.len()
                )));
            }
            Some(n) => n,
            None => (0..nd).map(|i| format!("x{i}")).collect(),
        };
        let mut built = Vec::with_capacity(nd);
        let mut lens = Vec::with_capacity(nd);
        for (i, (obj, axis_name)) in axis_objs.iter().zip(&names).enumerate() {
            let a = as_f64(obj, &format!("axes[{i}]"))?;
            if a.ndim() != 1 {
                return Err(PyValueError::new_err(format!(
                    "axes[{i}] (`{axis_name}`) must be 1-D; got {} dimensions",
                    a.ndim()
                )));
            }
            let pts: Vec<f64> = a.as_array().iter().copied().collect();
            lens.push(pts.len());
            built.push(Axis::new(axis_name, pts).map_err(table_error)?);
        }
        let v = as_f64(values, "values")?;
        let shape = v.shape().to_vec();
        let total: usize = lens.iter().product();
        if !(shape == lens || (shape.len() == 1 && shape[0] == total)) {
            return Err(PyValueError::new_err(format!(
                "table `{name}`: values must have shape {} (the axis lengths) or ({total},) flat; got {}",
                shape_text(&lens),
                shape_text(&shape)
            )));
        }
        let vals: Vec<f64> = v.as_array().iter().copied().collect();
        let opts = options(scheme, slopes, extrapolate, nd)?;
        Table::new(name, built, vals, opts).map_err(table_error)
    }
}

/// Points of an (N, d) array as d coordinate columns (SoA); a 1-D array is one point, or N
/// points of a 1-D table.
fn columns(obj: &Bound<'_, PyAny>, d: usize) -> PyResult<(Vec<Vec<f64>>, usize)> {
    let arr = as_f64(obj, "points")?;
    let shape = arr.shape().to_vec();
    let view = arr.as_array();
    let n = match shape.as_slice() {
        [n, w] if *w == d => *n,
        [n] if d == 1 => *n,
        [w] if *w == d => 1,
        [] if d == 1 => 1,
        _ => {
            return Err(PyValueError::new_err(format!(
                "points must have shape (N, {d}) for this {d}-D table{}; got {}",
                if d == 1 { " or (N,)" } else { "" },
                shape_text(&shape)
            )));
        }
    };
    let cols: Vec<Vec<f64>> = match view.as_slice() {
        // C order: one strided pass per coordinate, the coordinates in parallel
        Some(s) => (0..d)
            .into_par_iter()
            .map(|k| s.iter().skip(k).step_by(d).copied().collect())
            .collect(),
        None => {
            let v2 = view
                .to_shape((n, d))
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            (0..d).map(|k| v2.column(k).to_vec()).collect()
        }
    };
    Ok((cols, n))
}

/// One line per out-of-range axis: count, grid range, range of the points.
fn out_of_range_report(t: &Table, cols: &[Vec<f64>], union: AxisMask) -> String {
    let n = cols.first().map_or(0, |c| c.len());
    let mut lines = Vec::new();
    for k in union.iter() {
        let ax = t.axis(k);
        let (lo, hi) = (ax.lo(), ax.hi());
        let count = cols[k].iter().filter(|&&x| x < lo || x > hi).count();
        let (pmin, pmax) = cols[k]
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        lines.push(format!(
            "table `{}`: {count} of {n} points outside axis `{}` range [{lo}, {hi}] (points span [{pmin}, {pmax}]; policy: {})",
            t.name(),
            ax.name(),
            extrapolate_name(t.options().extrapolate[k]),
        ));
    }
    lines.join("; ")
}

#[pymethods]
impl PyTable {
    #[new]
    #[pyo3(signature = (axes, values, scheme = "draper", slopes = "draper", extrapolate = ExtrapolateArg::default(), names = None, name = "table"),
           text_signature = "(axes, values, scheme=\"draper\", slopes=\"draper\", extrapolate=\"clamp\", names=None, name=\"table\")")]
    fn new(
        axes: &Bound<'_, PyAny>,
        values: &Bound<'_, PyAny>,
        scheme: &str,
        slopes: &str,
        extrapolate: ExtrapolateArg,
        names: Option<Vec<String>>,
        name: &str,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: Self::build(axes, values, scheme, slopes, &extrapolate, names, name)?,
        })
    }

    /// Load a table file (``.csv`` long form or ``.toml``; see the ``hsv-tables`` docs).
    ///
    /// Table.load(path, var=None, scheme="draper", slopes="draper", extrapolate="clamp")
    ///
    /// ``var`` names the dependent variable; it may be omitted when the file has only one.
    /// Raises ``OSError`` if the file cannot be read and ``ValueError`` for bad content
    /// (the message names the file, line and column) or an unknown variable (the message
    /// lists the variables of the file).
    #[staticmethod]
    #[pyo3(signature = (path, var = None, scheme = "draper", slopes = "draper", extrapolate = ExtrapolateArg::default()),
           text_signature = "(path, var=None, scheme=\"draper\", slopes=\"draper\", extrapolate=\"clamp\")")]
    fn load(
        path: PathBuf,
        var: Option<&str>,
        scheme: &str,
        slopes: &str,
        extrapolate: ExtrapolateArg,
    ) -> PyResult<Self> {
        let set = TableSet::load(&path).map_err(table_error)?;
        let vars = set.vars();
        let var = match var {
            Some(v) => v.to_string(),
            None if vars.len() == 1 => vars[0].to_string(),
            None => {
                return Err(PyValueError::new_err(format!(
                    "{}: the file has {} variables ({}); pass var=NAME",
                    set.source(),
                    vars.len(),
                    vars.join(", ")
                )));
            }
        };
        let opts = options(scheme, slopes, &extrapolate, set.axes().len())?;
        Ok(Self {
            inner: set.table(&var, opts).map_err(table_error)?,
        })
    }

    /// Evaluate values and gradients at a batch of points.
    ///
    /// eval(points, mask=False) -> (values, gradients) or (values, gradients, out_of_range)
    ///
    /// Parameters
    /// ----------
    /// points : array, shape (N, d)
    ///     One point per row (a 1-D array of length d is one point; for a 1-D table a 1-D
    ///     array of length N is N points).
    /// mask : bool
    ///     Also return ``out_of_range``, a bool array of shape (N, d): True where a
    ///     coordinate lay outside its axis' range.
    ///
    /// Returns
    /// -------
    /// values : ndarray, shape (N,)
    /// gradients : ndarray, shape (N, d)
    ///     Partial derivatives per unit of each axis (Fortran-ordered: no copy is made).
    ///
    /// Out-of-range points are evaluated with the table's policy (clamp or linear
    /// extrapolation) and reported by one ``hsv.OutOfRangeWarning`` per call naming the
    /// axis, the number of points, the grid range and the points' range; with
    /// ``extrapolate="error"`` on that axis a ``ValueError`` names the point, the axis and the
    /// range instead. NaN coordinates raise ``ValueError``. Runs the Rust batch evaluation
    /// (multithreaded from 4096 points) with the GIL released.
    #[pyo3(signature = (points, mask = false))]
    fn eval<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        mask: bool,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let d = self.inner.ndim();
        let (values, grad, masks, n) = self.run(py, points, true, mask)?;
        let v = Array1::from_vec(values).into_pyarray(py).into_any();
        let g = Array2::from_shape_vec((n, d).f(), grad)
            .map_err(|e| PyValueError::new_err(e.to_string()))?
            .into_pyarray(py)
            .into_any();
        if mask {
            let mut m = Vec::with_capacity(n * d);
            for mk in &masks {
                for k in 0..d {
                    m.push(mk.contains(k));
                }
            }
            let m = Array2::from_shape_vec((n, d), m)
                .map_err(|e| PyValueError::new_err(e.to_string()))?
                .into_pyarray(py)
                .into_any();
            PyTuple::new(py, [v, g, m])
        } else {
            PyTuple::new(py, [v, g])
        }
    }

    /// Values only (no gradient: the cheaper kernel), like scipy's interpolators.
    ///
    /// table(points) -> values
    ///
    /// ``points`` as for ``eval``; returns an array of shape (N,). Out-of-range points warn
    /// (``hsv.OutOfRangeWarning``) or raise (``extrapolate="error"``) as in ``eval``.
    fn __call__<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (values, _, _, _) = self.run(py, points, false, false)?;
        Ok(Array1::from_vec(values).into_pyarray(py).into_any())
    }

    /// Benchmark helper (not API): best wall time [s] of `repeat` runs of the bare Rust
    /// `eval_batch` on `points` (converted once, outside the timing), with gradients as
    /// `eval` asks for them or without as `__call__`. `benches/bench_tables.py` compares the
    /// Python calls with it.
    #[pyo3(signature = (points, repeat = 5, gradient = true))]
    fn _rust_batch_seconds(
        &self,
        py: Python<'_>,
        points: &Bound<'_, PyAny>,
        repeat: usize,
        gradient: bool,
    ) -> PyResult<f64> {
        let t = &self.inner;
        let d = t.ndim();
        let (cols, n) = columns(points, d)?;
        py.detach(|| {
            let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
            let mut values = vec![0.0; n];
            let mut grad = vec![0.0; if gradient { n * d } else { 0 }];
            let mut best = f64::INFINITY;
            for _ in 0..repeat.max(1) {
                let t0 = std::time::Instant::now();
                let g = if gradient {
                    Some(grad.as_mut_slice())
                } else {
                    None
                };
                t.eval_batch(
                    &refs,
                    BatchOut {
                        values: &mut values,
                        grad: g,
                        masks: None,
                    },
                )
                .map_err(table_error)?;
                best = best.min(t0.elapsed().as_secs_f64());
            }
            Ok(best)
        })
    }

    /// Number of axes.
    #[getter]
    fn ndim(&self) -> usize {
        self.inner.ndim()
    }

    /// Table name (the variable name for a loaded table).
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// Axis names, in table order.
    #[getter]
    fn axis_names(&self) -> Vec<String> {
        self.inner
            .axis_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// Grid points of each axis (list of 1-D arrays).
    #[getter]
    fn axes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let arrs: Vec<_> = self
            .inner
            .axes()
            .iter()
            .map(|a| a.points().to_vec().into_pyarray(py))
            .collect();
        PyList::new(py, arrs)
    }

    /// Interpolation scheme: ``"draper"``, ``"tensor"`` or ``"linear"``.
    #[getter]
    fn scheme(&self) -> &'static str {
        scheme_name(self.inner.options().scheme)
    }

    /// Node-slope rule: ``"draper"`` or ``"monotone"``.
    #[getter]
    fn slopes(&self) -> &'static str {
        slopes_name(self.inner.options().slopes)
    }

    /// Out-of-range policy per axis (``"clamp"``, ``"linear"`` or ``"error"``).
    #[getter]
    fn extrapolate(&self) -> Vec<&'static str> {
        self.inner.options().extrapolate[..self.inner.ndim()]
            .iter()
            .map(|e| extrapolate_name(*e))
            .collect()
    }

    fn __repr__(&self) -> String {
        let t = &self.inner;
        let axes: Vec<String> = t
            .axes()
            .iter()
            .map(|a| format!("{}[{}: {}..{}]", a.name(), a.len(), a.lo(), a.hi()))
            .collect();
        format!(
            "Table(name={:?}, axes=[{}], scheme={:?}, slopes={:?})",
            t.name(),
            axes.join(", "),
            self.scheme(),
            self.slopes()
        )
    }
}
