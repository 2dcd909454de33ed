//! Rust errors to Python exceptions, and the module's warning categories.
//!
//! Mapping: a file that cannot be read is an `OSError`; every other library error (bad file
//! content, bad axes or values, a point outside a table whose policy is `error`, NaN input) is
//! a `ValueError`. The exception message is the Rust error's one-line `Display`, which names
//! the file, line, table, axis or field and the allowed range.

use std::ffi::CString;

use hsv_dynamics::vehicle::VehicleError;
use hsv_tables::TableError;
use pyo3::exceptions::{PyOSError, PyUserWarning, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    hsv,
    OutOfRangeWarning,
    PyUserWarning,
    "Some points lay outside a table's grid (or the atmosphere's altitude range) and were \
     clamped or extrapolated as the table's policy says. The message names the table, the axis, \
     the grid range and the range of the points."
);

pyo3::create_exception!(
    hsv,
    TrimWarning,
    PyUserWarning,
    "No elevon deflection inside the limits trims the vehicle at some rows of a 7-state \
     evaluation: delta_e was held at the limit with the smaller moment residual, and f_x, f_u \
     carry no trim derivative there (see `Vehicle.trim`)."
);

/// `TableError` -> `OSError` (unreadable file) or `ValueError` (everything else).
pub fn table_error(e: TableError) -> PyErr {
    match e {
        TableError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// `VehicleError` -> `OSError` (unreadable file) or `ValueError` (everything else).
pub fn vehicle_error(e: VehicleError) -> PyErr {
    match e {
        VehicleError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// Issue a warning of category `W` (an error when the warning filter says so).
pub fn warn<W: pyo3::PyTypeInfo>(py: Python<'_>, message: &str) -> PyResult<()> {
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    PyErr::warn(py, &py.get_type::<W>().into_any(), &text, 1)
}
