//! `hsv.atmosphere`: the `hsv_dynamics` standard atmospheres over numpy arrays, in SI or US
//! customary units (conversion factors from [`hsv_dynamics::units`]).

use hsv_dynamics::atmosphere::{Atmosphere, AtmosphereKind, AtmosphereState, H_MAX_FT, H_MIN_FT};
use hsv_dynamics::units::UnitSystem;
use numpy::IntoPyArray;
use numpy::ndarray::{ArrayD, IxDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

use crate::arrays::flat;
use crate::errors::{OutOfRangeWarning, warn};

/// Parse `si` or `us`.
pub fn parse_units(s: &str) -> PyResult<UnitSystem> {
    match s.to_ascii_lowercase().as_str() {
        "si" => Ok(UnitSystem::Si),
        "us" => Ok(UnitSystem::Us),
        _ => Err(PyValueError::new_err(format!(
            "units `{s}`: expected \"si\" or \"us\""
        ))),
    }
}

/// Parse an atmosphere model name.
pub fn parse_model(s: &str) -> PyResult<AtmosphereKind> {
    AtmosphereKind::parse(s).ok_or_else(|| {
        PyValueError::new_err(format!(
            "model `{s}`: expected \"us76\", \"table1km\" or \"smooth\""
        ))
    })
}

const KEYS: [&str; 7] = [
    "temperature",
    "pressure",
    "density",
    "speed_of_sound",
    "drho_dh",
    "d2rho_dh2",
    "da_dh",
];

/// Standard-atmosphere properties and altitude derivatives at geometric altitudes.
///
/// Parameters
/// ----------
/// altitude : float or array of any shape
///     GEOMETRIC altitude above the reference sphere, in m (``units="si"``) or ft (``"us"``).
/// model : {"us76", "table1km", "smooth"}
///     ``"us76"``: the exact U.S. Standard Atmosphere 1976 (to 1000 km);
///     ``"table1km"``: the seed's 1-km table with exponential fits between nodes;
///     ``"smooth"``: a C2 cubic spline of the exact model (the optimizer default).
/// units : {"si", "us"}
///     ``"si"``: m, K, Pa, kg/m^3, m/s; ``"us"``: ft, deg R, psf, slug/ft^3, ft/s.
///
/// Returns
/// -------
/// dict of ndarrays, each of the shape of ``altitude`` (0-d for a scalar):
///     ``temperature`` [K | R], ``pressure`` [Pa | psf], ``density`` [kg/m^3 | slug/ft^3],
///     ``speed_of_sound`` [m/s | ft/s], ``drho_dh`` [kg/m^4 | slug/ft^4],
///     ``d2rho_dh2`` [kg/m^5 | slug/ft^5], ``da_dh`` [1/s], and ``out_of_range`` (bool: the
///     altitude lies outside -5 km .. 1000 km and the values are extrapolated; an
///     ``hsv.OutOfRangeWarning`` is issued then).
///
/// Raises
/// ------
/// ValueError
///     Unknown model or units, or a non-finite altitude.
///
/// Examples
/// --------
/// >>> import hsv
/// >>> round(float(hsv.atmosphere(0.0)["pressure"]), 3)
/// 101325.0
#[pyfunction]
#[pyo3(signature = (altitude, model = "us76", units = "si"))]
pub fn atmosphere<'py>(
    py: Python<'py>,
    altitude: &Bound<'py, PyAny>,
    model: &str,
    units: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let kind = parse_model(model)?;
    let units = parse_units(units)?;
    let (h, shape) = flat(altitude, "altitude")?;
    let n = h.len();
    let (cols, oor) = py.detach(|| {
        let atm = Atmosphere::new(kind);
        let states: Vec<AtmosphereState> = h
            .par_iter()
            .with_min_len(4096)
            .map(|&x| atm.eval(units.length_to_ft(x)))
            .collect();
        let mut cols: [Vec<f64>; 7] = Default::default();
        for c in cols.iter_mut() {
            c.reserve_exact(n);
        }
        let mut oor = Vec::with_capacity(n);
        for s in &states {
            for (c, v) in cols.iter_mut().zip(s.in_units(units)) {
                c.push(v);
            }
            oor.push(s.out_of_range);
        }
        (cols, oor)
    });
    let bad = oor.iter().filter(|&&b| b).count();
    if bad > 0 {
        let (lo, hi) = h
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        warn::<OutOfRangeWarning>(
            py,
            &format!(
                "atmosphere `{}`: {bad} of {n} altitudes outside [{}, {}] {} (altitudes span [{lo}, {hi}]); values extrapolated",
                kind.name(),
                units.length_from_ft(H_MIN_FT),
                units.length_from_ft(H_MAX_FT),
                units.length_unit(),
            ),
        )?;
    }
    let d = PyDict::new(py);
    let dims = IxDyn(&shape);
    for (key, col) in KEYS.iter().zip(cols) {
        let a = ArrayD::from_shape_vec(dims.clone(), col)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        d.set_item(*key, a.into_pyarray(py))?;
    }
    let a = ArrayD::from_shape_vec(dims, oor).map_err(|e| PyValueError::new_err(e.to_string()))?;
    d.set_item("out_of_range", a.into_pyarray(py))?;
    Ok(d)
}
