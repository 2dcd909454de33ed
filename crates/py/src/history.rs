//! Solution histories to Python: `hsv.read_mcap` and the payload of the `hsv.Result` that
//! `hsv.solve` / `hsv.solve_problem` return.
//!
//! A [`hsv_cli::histories::History`] (read by [`hsv_cli::histories::read_mcap`], or built by
//! the solve) becomes a dict of numpy arrays: `time_s`, `phase` and one float64 array per
//! channel (states, derived, controls, costates: the MCAP `/trajectory`, `/controls` and
//! `/costates` fields), the iteration table (one array per `/solver/iterations` field) and
//! the `/summary` message as JSON text. No MCAP parsing happens here.

use std::path::PathBuf;

use hsv_cli::histories::{History, Series};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors;

/// One column of a row-major series.
fn column(s: &Series, j: usize) -> Vec<f64> {
    let w = s.width();
    s.values().iter().skip(j).step_by(w).copied().collect()
}

/// The history as the dict `hsv.Result` is built from: `time_s`, `phase`, `columns`
/// (channel -> array), `channels` (group -> names), `iterations` (field -> array),
/// `mcap_summary` (JSON text of the `/summary` message).
pub fn history_dict<'py>(py: Python<'py>, h: &History) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("time_s", PyArray1::from_slice(py, &h.time_s))?;
    let phase: Vec<i64> = h.phase.iter().map(|&p| p as i64).collect();
    d.set_item("phase", PyArray1::from_vec(py, phase))?;
    let columns = PyDict::new(py);
    let groups = PyDict::new(py);
    for (group, s) in [
        ("states", &h.states),
        ("derived", &h.derived),
        ("controls", &h.controls),
        ("costates", &h.costates),
    ] {
        for (j, name) in s.names().iter().enumerate() {
            columns.set_item(name, PyArray1::from_vec(py, column(s, j)))?;
        }
        groups.set_item(group, PyList::new(py, s.names())?)?;
    }
    d.set_item("columns", columns)?;
    d.set_item("channels", groups)?;

    let it = &h.iterations;
    let ints = |f: fn(&hsv_tpbvp::IterationRecord) -> usize| -> Vec<i64> {
        it.iter().map(|r| f(r) as i64).collect()
    };
    let floats =
        |f: fn(&hsv_tpbvp::IterationRecord) -> f64| -> Vec<f64> { it.iter().map(f).collect() };
    let table = PyDict::new(py);
    table.set_item("iteration", PyArray1::from_vec(py, ints(|r| r.iteration)))?;
    table.set_item("level", PyArray1::from_vec(py, ints(|r| r.level)))?;
    table.set_item("nodes", PyArray1::from_vec(py, ints(|r| r.nodes)))?;
    table.set_item("cost", PyArray1::from_vec(py, floats(|r| r.cost)))?;
    table.set_item(
        "final_time",
        PyArray1::from_vec(py, floats(|r| r.final_time)),
    )?;
    table.set_item("violation", PyArray1::from_vec(py, floats(|r| r.violation)))?;
    table.set_item(
        "optimality",
        PyArray1::from_vec(py, floats(|r| r.optimality)),
    )?;
    table.set_item("alpha", PyArray1::from_vec(py, floats(|r| r.alpha)))?;
    table.set_item("trust", PyArray1::from_vec(py, floats(|r| r.trust)))?;
    table.set_item("rejections", PyArray1::from_vec(py, ints(|r| r.rejections)))?;
    table.set_item("fevals", PyArray1::from_vec(py, ints(|r| r.fevals)))?;
    table.set_item("jevals", PyArray1::from_vec(py, ints(|r| r.jevals)))?;
    table.set_item("wall_s", PyArray1::from_vec(py, floats(|r| r.wall_s)))?;
    d.set_item("iterations", table)?;
    d.set_item(
        "mcap_summary",
        hsv_cli::histories::mcap_file::summary_json(h).to_string(),
    )?;
    Ok(d)
}

/// Read a history file written by `hsv solve -o OUT.mcap` (or `hsv.solve(output=...)`) with
/// the Rust reader; returns the dict `hsv.read_mcap` wraps in an `hsv.Result`.
#[pyfunction]
#[pyo3(name = "_read_mcap")]
pub fn read_mcap(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let h = py
        .detach(|| hsv_cli::histories::read_mcap(&path))
        .map_err(errors::history_error)?;
    history_dict(py, &h)
}
