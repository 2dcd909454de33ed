//! Rust errors to Python exceptions, and the module's warning categories.
//!
//! Mapping: a file that cannot be read is an `OSError`; every other library error (bad file
//! content, bad axes or values, a point outside a table whose policy is `error`, NaN input) is
//! a `ValueError`; a leg or problem configuration error is `hsv.ConfigError` (a `ValueError`),
//! a bad history file `hsv.HistoryError` (a `ValueError`), a solver failure `hsv.SolveError`
//! (a `RuntimeError`). The exception message is the Rust error's one-line `Display`, which
//! names the file, line, table, axis or field and the allowed range.

use std::ffi::CString;

use hsv_cli::commands::solve::RunError;
use hsv_cli::config::ConfigError as LegConfigError;
use hsv_cli::histories::HistoryError as McapHistoryError;
use hsv_cli::legs::LegError;
use hsv_cli::legs::full::FullError;
use hsv_dynamics::vehicle::VehicleError;
use hsv_tables::TableError;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyUserWarning, PyValueError};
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

pyo3::create_exception!(
    hsv,
    ConfigError,
    PyValueError,
    "A leg configuration (file, TOML text or dict) or a problem name is invalid: TOML syntax, \
     an unknown or missing field, a value outside its allowed range, a vehicle file or guess \
     schedule that cannot be used. The one-line message names the file (`<string>` for TOML \
     text, `<dict>` for a dict), the line or dotted field, and the allowed range."
);

pyo3::create_exception!(
    hsv,
    SolveError,
    PyRuntimeError,
    "The solver failed. When it still has an iterate to report (a step-control failure), the \
     exception's `result` attribute holds it (an `hsv.Result` with `summary[\"failure\"]` set)."
);

pyo3::create_exception!(
    hsv,
    HistoryError,
    PyValueError,
    "A history could not be built, or a history file (MCAP) is not one `hsv` wrote: the \
     message names the file, the topic and the message index."
);

pyo3::create_exception!(
    hsv,
    InterruptedWarning,
    PyUserWarning,
    "A solve was stopped by Ctrl-C (KeyboardInterrupt): the best iterate so far was returned, \
     marked `result.interrupted`. Turn it into an error with \
     `warnings.simplefilter(\"error\", hsv.InterruptedWarning)`."
);

/// A leg-config error: unreadable file -> `OSError`, everything else -> `hsv.ConfigError`.
pub fn config_error(e: LegConfigError) -> PyErr {
    match e {
        LegConfigError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => ConfigError::new_err(e.to_string()),
    }
}

/// A history error: unreadable or unwritable file -> `OSError`, else -> `hsv.HistoryError`.
pub fn history_error(e: McapHistoryError) -> PyErr {
    match e {
        McapHistoryError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => HistoryError::new_err(e.to_string()),
    }
}

/// A solve error of `hsv.solve` / `hsv.solve_problem`.
pub fn run_error(e: RunError) -> PyErr {
    let text = e.to_string();
    match e {
        RunError::UnknownProblem { .. } | RunError::WrongLeg { .. } => ConfigError::new_err(text),
        RunError::Leg(LegError::Config(c)) => config_error(c),
        RunError::Leg(LegError::Solve { .. }) | RunError::Problem { .. } => {
            SolveError::new_err(text)
        }
        // vehicle file, guess schedule: the config's inputs
        RunError::Leg(_) => ConfigError::new_err(text),
        RunError::Full(FullError::Config(c)) => config_error(c),
        RunError::Full(
            FullError::Solve { .. }
            | FullError::LegNotConverged { .. }
            | FullError::Legs(LegError::Solve { .. }),
        ) => SolveError::new_err(text),
        // the legs' vehicle or guess, the full trajectory's guess
        RunError::Full(_) => ConfigError::new_err(text),
        RunError::Output { source, .. } => match source {
            McapHistoryError::Io { .. } => PyOSError::new_err(text),
            _ => HistoryError::new_err(text),
        },
    }
}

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
