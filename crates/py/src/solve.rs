//! `hsv.solve` (ascent legs) and `hsv.solve_problem` (the benchmark problems): the same
//! library pipeline as `hsv solve --leg N` / `hsv solve --problem NAME`
//! ([`hsv_cli::commands::solve::solve_leg`], [`hsv_cli::commands::solve::solve_problem`]), run
//! with the GIL released.
//!
//! The solver's observer ([`PyObserver`]) reacquires the GIL at most every
//! [`PROGRESS_EVERY`] to run Python's signal handlers (`Python::check_signals`) and the user's
//! progress callback. A `KeyboardInterrupt` (Ctrl-C, a notebook's "interrupt kernel"), raised
//! by the signal check or inside the callback, makes [`Observer::stop_requested`] return true:
//! the solver stops cleanly and returns its current (best accepted) iterate, marked
//! `interrupted`. Any other exception from the callback also stops the solve and is re-raised.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use hsv_cli::commands::solve as run;
use hsv_cli::config::LegConfig;
use hsv_cli::legs::LegError;
use hsv_cli::legs::full::FullConfig;
use hsv_tpbvp::{IterationRecord, Observer};
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors;
use crate::history::history_dict;

/// Shortest interval between two GIL reacquisitions (signal check and progress callback).
pub const PROGRESS_EVERY: Duration = Duration::from_millis(200);

/// The solver observer of the Python fronts: signal checks and the progress callback, rate
/// limited; the last record not yet delivered is kept for a final callback after the solve.
struct PyObserver {
    progress: Option<Py<PyAny>>,
    last: Option<Instant>,
    pending: Option<IterationRecord>,
    interrupted: bool,
    error: Option<PyErr>,
}

impl PyObserver {
    fn new(progress: Option<Py<PyAny>>) -> Self {
        Self {
            progress,
            last: None,
            pending: None,
            interrupted: false,
            error: None,
        }
    }

    fn stopping(&self) -> bool {
        self.interrupted || self.error.is_some()
    }

    fn fail(&mut self, py: Python<'_>, e: PyErr) {
        if e.is_instance_of::<PyKeyboardInterrupt>(py) {
            self.interrupted = true;
        } else if self.error.is_none() {
            self.error = Some(e);
        }
    }

    fn deliver(&mut self, py: Python<'_>, r: &IterationRecord) {
        if let Some(cb) = &self.progress {
            let args = (r.iteration, r.cost, r.violation, r.optimality, r.wall_s);
            if let Err(e) = cb.call1(py, args) {
                self.fail(py, e);
            }
        }
    }

    /// After the solve (GIL held): the last record, if the rate limit held it back.
    fn flush(&mut self, py: Python<'_>) {
        if let Some(r) = self.pending.take()
            && !self.stopping()
        {
            self.deliver(py, &r);
        }
    }
}

impl Observer for PyObserver {
    fn on_iteration(&mut self, r: &IterationRecord) {
        if self.stopping() {
            return;
        }
        let now = Instant::now();
        if self
            .last
            .is_some_and(|t| now.duration_since(t) < PROGRESS_EVERY)
        {
            self.pending = Some(r.clone());
            return;
        }
        self.last = Some(now);
        self.pending = None;
        Python::attach(|py| match py.check_signals() {
            Err(e) => self.fail(py, e),
            Ok(()) => self.deliver(py, r),
        });
    }

    fn stop_requested(&mut self) -> bool {
        self.stopping()
    }
}

/// A leg configuration from its source: `kind` is `path` (a file), `toml` (TOML text) or
/// `json` (a dict, serialized by the Python wrapper). Returns the config and its TOML text
/// (echoed into the history summary).
fn load_config(kind: &str, source: &str) -> PyResult<(LegConfig, String)> {
    match kind {
        "path" => {
            let path = Path::new(source);
            let cfg = LegConfig::load(path).map_err(errors::config_error)?;
            let text = std::fs::read_to_string(path).unwrap_or_default();
            Ok((cfg, text))
        }
        "toml" => {
            let cfg = LegConfig::parse(source, "<string>").map_err(errors::config_error)?;
            Ok((cfg, source.to_string()))
        }
        "json" => {
            let value: serde_json::Value = serde_json::from_str(source).map_err(|e| {
                errors::ConfigError::new_err(format!("<dict>: not a configuration: {e}"))
            })?;
            let text = toml::to_string(&value).map_err(|e| {
                errors::ConfigError::new_err(format!(
                    "<dict>: not representable as TOML ({e}); use strings, numbers, booleans, lists and dicts"
                ))
            })?;
            let cfg = LegConfig::parse(&text, "<dict>").map_err(errors::config_error)?;
            Ok((cfg, text))
        }
        other => Err(PyValueError::new_err(format!(
            "config kind `{other}`: expected \"path\", \"toml\" or \"json\""
        ))),
    }
}

/// What a solve hands to the Python wrapper: the `--json` object as text, the history dict
/// (see [`history_dict`]), `interrupted`.
type Solved<'py> = (String, Bound<'py, PyDict>, bool);

/// Raise what the observer caught, or, for an interrupt that left no iterate to return
/// (Ctrl-C while the previous leg was solved on the way), `KeyboardInterrupt`.
fn observer_outcome(py: Python<'_>, obs: &mut PyObserver, no_iterate: bool) -> PyResult<()> {
    if let Some(e) = obs.error.take() {
        return Err(e);
    }
    if obs.interrupted && no_iterate {
        return Err(PyKeyboardInterrupt::new_err(
            "interrupted while solving the previous leg on the way: no iterate of this leg to return",
        ));
    }
    obs.flush(py);
    match obs.error.take() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Solve an ascent leg (see `hsv.solve`).
#[pyfunction]
#[pyo3(name = "_solve_leg", signature = (kind, source, leg=None, progress=None, output=None))]
pub fn solve_leg<'py>(
    py: Python<'py>,
    kind: &str,
    source: &str,
    leg: Option<u32>,
    progress: Option<Py<PyAny>>,
    output: Option<PathBuf>,
) -> PyResult<Solved<'py>> {
    let (cfg, text) = load_config(kind, source)?;
    let mut obs = PyObserver::new(progress);
    let asked = leg.map(|l| format!("leg={l}"));
    let result = py.detach(|| {
        run::solve_leg(
            cfg,
            leg.zip(asked.as_deref()),
            &text,
            output.as_deref(),
            &mut obs,
        )
    });
    let no_iterate = matches!(result, Err(run::RunError::Leg(LegError::Solve { .. })));
    observer_outcome(py, &mut obs, no_iterate)?;
    let r = result.map_err(errors::run_error)?;
    Ok((
        r.json.to_string(),
        history_dict(py, &r.history)?,
        r.interrupted,
    ))
}

/// Solve a full trajectory on the 9-state model (see `hsv.solve_full`).
#[pyfunction]
#[pyo3(name = "_solve_full", signature = (kind, source, progress=None, output=None))]
pub fn solve_full<'py>(
    py: Python<'py>,
    kind: &str,
    source: &str,
    progress: Option<Py<PyAny>>,
    output: Option<PathBuf>,
) -> PyResult<Solved<'py>> {
    let (cfg, text) = load_full_config(kind, source)?;
    let mut obs = PyObserver::new(progress);
    let result = py.detach(|| run::solve_full(cfg, &text, output.as_deref(), &mut obs));
    // a Ctrl-C while the legs were solved on the way leaves no full iterate
    let no_iterate = matches!(result, Err(run::RunError::Full(_)));
    observer_outcome(py, &mut obs, no_iterate)?;
    let r = result.map_err(errors::run_error)?;
    Ok((
        r.json.to_string(),
        history_dict(py, &r.history)?,
        r.interrupted,
    ))
}

/// A `[full]` configuration from its source (as [`load_config`]).
fn load_full_config(kind: &str, source: &str) -> PyResult<(FullConfig, String)> {
    let text = match kind {
        "path" => {
            let path = Path::new(source);
            let cfg = FullConfig::load(path).map_err(errors::config_error)?;
            return Ok((cfg, std::fs::read_to_string(path).unwrap_or_default()));
        }
        "toml" => source.to_string(),
        "json" => {
            let value: serde_json::Value = serde_json::from_str(source).map_err(|e| {
                errors::ConfigError::new_err(format!("<dict>: not a configuration: {e}"))
            })?;
            toml::to_string(&value).map_err(|e| {
                errors::ConfigError::new_err(format!("<dict>: not representable as TOML ({e})"))
            })?
        }
        other => {
            return Err(PyValueError::new_err(format!(
                "config kind `{other}`: expected \"path\", \"toml\" or \"json\""
            )));
        }
    };
    let name = if kind == "toml" { "<string>" } else { "<dict>" };
    let cfg = FullConfig::parse(&text, name).map_err(errors::config_error)?;
    Ok((cfg, text))
}

/// Solve a benchmark problem (see `hsv.solve_problem`).
#[pyfunction]
#[pyo3(name = "_solve_problem", signature = (name, progress=None, output=None))]
pub fn solve_problem<'py>(
    py: Python<'py>,
    name: &str,
    progress: Option<Py<PyAny>>,
    output: Option<PathBuf>,
) -> PyResult<Solved<'py>> {
    let mut obs = PyObserver::new(progress);
    let result = py.detach(|| run::solve_problem(name, output.as_deref(), &mut obs));
    observer_outcome(py, &mut obs, false)?;
    let r = result.map_err(errors::run_error)?;
    Ok((
        r.json.to_string(),
        history_dict(py, &r.history)?,
        r.interrupted,
    ))
}

/// The benchmark problem names `hsv.solve_problem` accepts (`hsv_problems::NAMES`).
#[pyfunction]
#[pyo3(name = "_problem_names")]
pub fn problem_names() -> Vec<&'static str> {
    hsv_problems::NAMES.to_vec()
}
