//! # hsv-py: the `hsv` Python module
//!
//! Thin pyo3 + numpy bindings over the Rust crates, vectorized over whole numpy arrays (never
//! a Python loop per point), releasing the GIL while the Rust code runs:
//!
//! * `table::PyTable` (`hsv.Table`): `hsv_tables` N-D tables, batch evaluation of values
//!   and gradients ([`hsv_tables::Table::eval_batch`]).
//! * `atmosphere::atmosphere` (`hsv.atmosphere`): the `hsv_dynamics` standard atmospheres
//!   in SI or US units.
//! * `vehicle::PyVehicle` (`hsv.Vehicle`): vehicle data, the 7- and 9-state models with
//!   their analytic Jacobians and the elevon trim, over batches of states and controls.
//! * `solve` (`hsv.solve`, `hsv.solve_problem`): ascent legs and the benchmark problems
//!   through the `hsv_cli` pipeline of `hsv solve`, with progress callbacks and Ctrl-C.
//! * `history` (`hsv.read_mcap`, `hsv.Result`): histories as numpy arrays, read with the
//!   `hsv_cli` MCAP reader.
//! * `study` (`hsv.study`, `hsv.executors`): robustness studies as `hsv study`, the samples
//!   flown in chunks from (study text, nominal bytes, index range), locally with rayon or as
//!   Ray / Dask tasks ([`hsv_cli::study::remote`]).
//! * `sweep` (`hsv.sweep`, and `hsv.study` of a `[sweep]` file): parameter sweeps as `hsv
//!   study SWEEP.toml`, the points of each wave solved locally with rayon or as Ray / Dask
//!   tasks from (sweep text, point, parent's point bytes) ([`hsv_cli::study::sweep_remote`]).
//!
//! The `hsv.Result` class and the argument handling of `hsv.solve` live in Python
//! (`python/hsv/_result.py`) over the private functions registered here.
//!
//! Errors: Rust errors become `ValueError` (bad input; `OSError` for unreadable files;
//! `hsv.ConfigError` and `hsv.HistoryError` are `ValueError`s, `hsv.SolveError` a
//! `RuntimeError`) carrying the Rust message (`errors`). Units are those of the wrapped crates (US customary
//! in `hsv_dynamics`; `hsv.atmosphere` converts to SI on request).
//!
//! Build and install with `pip install ./crates/py` (maturin backend); the extension module
//! is `hsv._hsv`, re-exported by the Python package `hsv` (crates/py/python/hsv).

mod arrays;
mod atmosphere;
mod errors;
mod history;
mod solve;
mod study;
mod sweep;
mod table;
mod vehicle;

use pyo3::prelude::*;

/// The compiled core of the `hsv` package (import `hsv`, not this module).
#[pymodule]
fn _hsv(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<table::PyTable>()?;
    m.add_class::<vehicle::PyVehicle>()?;
    m.add_function(wrap_pyfunction!(atmosphere::atmosphere, m)?)?;
    m.add_function(wrap_pyfunction!(solve::solve_leg, m)?)?;
    m.add_function(wrap_pyfunction!(solve::solve_problem, m)?)?;
    m.add_function(wrap_pyfunction!(solve::solve_full, m)?)?;
    m.add_function(wrap_pyfunction!(solve::problem_names, m)?)?;
    m.add_function(wrap_pyfunction!(history::read_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_prepare, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_fly, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_assemble, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_csv, m)?)?;
    m.add_function(wrap_pyfunction!(study::study_write_csv, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::is_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_prepare, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_point, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_local, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_assemble, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_write_csv, m)?)?;
    m.add("ConfigError", py.get_type::<errors::ConfigError>())?;
    m.add("SolveError", py.get_type::<errors::SolveError>())?;
    m.add("HistoryError", py.get_type::<errors::HistoryError>())?;
    m.add(
        "InterruptedWarning",
        py.get_type::<errors::InterruptedWarning>(),
    )?;
    m.add(
        "OutOfRangeWarning",
        py.get_type::<errors::OutOfRangeWarning>(),
    )?;
    m.add("TrimWarning", py.get_type::<errors::TrimWarning>())?;
    Ok(())
}
