//! # hsv-py: the `hsv` Python module
//!
//! Thin pyo3 + numpy bindings over the Rust crates, vectorized over whole numpy arrays (never
//! a Python loop per point), releasing the GIL while the Rust code runs:
//!
//! * [`table::PyTable`] (`hsv.Table`): `hsv_tables` N-D tables, batch evaluation of values
//!   and gradients ([`hsv_tables::Table::eval_batch`]).
//! * [`atmosphere::atmosphere`] (`hsv.atmosphere`): the `hsv_dynamics` standard atmospheres
//!   in SI or US units.
//! * [`vehicle::PyVehicle`] (`hsv.Vehicle`): vehicle data, the 7- and 9-state models with
//!   their analytic Jacobians and the elevon trim, over batches of states and controls.
//!
//! Errors: Rust errors become `ValueError` (bad input; `OSError` for unreadable files)
//! carrying the Rust message ([`errors`]). Units are those of the wrapped crates (US customary
//! in `hsv_dynamics`; `hsv.atmosphere` converts to SI on request).
//!
//! Build and install with `pip install ./crates/py` (maturin backend); the extension module
//! is `hsv._hsv`, re-exported by the Python package `hsv` (crates/py/python/hsv).

mod arrays;
mod atmosphere;
mod errors;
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
    m.add(
        "OutOfRangeWarning",
        py.get_type::<errors::OutOfRangeWarning>(),
    )?;
    m.add("TrimWarning", py.get_type::<errors::TrimWarning>())?;
    Ok(())
}
