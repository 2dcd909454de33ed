//! `hsv.study` and the task entry point of `hsv.executors`: the robustness study of `hsv study`
//! ([`hsv_cli::study`]) with the nominal solve, the sample flights and the summary in Rust, run
//! with the GIL released, and the nominal and records as bytes
//! ([`hsv_cli::study::remote`]) so that the samples can be flown as tasks on other processes
//! (Ray, Dask) without solving the nominal again.
//!
//! The Python side (`python/hsv/_study.py`, `python/hsv/executors.py`) only splits the indices
//! into chunks and moves the bytes around:
//! 1. `_study_prepare`: load the study (path, TOML text or dict), apply the overrides, solve
//!    (or take) the nominal -> study text, nominal bytes, sample count, threads, worst cases;
//! 2. `_study_fly` (one task): study text + nominal bytes + index range -> record bytes (each
//!    record whole: its mode, the flown figures, the re-solve's figures in mode `reoptimize`;
//!    [`hsv_cli::study::remote`]);
//! 3. `_study_assemble`: nominal bytes + record chunks -> the `--json` summary and the
//!    per-sample columns; `_study_csv` / `_study_write_csv`: the CLI's CSV.
//!
//! Every executor, the local one included, goes through the same bytes, so the results are
//! the CLI's whichever flew the samples.
//!
//! Decoded nominals are kept in a small per-process cache keyed by their bytes, so that a
//! worker rebuilds a nominal once however many tasks of the study it runs.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use hsv_cli::config::ConfigError as LegConfigError;
use hsv_cli::output::write_atomic;
use hsv_cli::study::config::StudyConfig;
use hsv_cli::study::output::{self, DISPERSION_COLUMNS, OUTCOME_COLUMNS, outcome_values};
use hsv_cli::study::remote::{self, RemoteError};
use hsv_cli::study::{ModeRecord, Nominal, StudyError};
use numpy::{IntoPyArray, PyArray1};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};

use crate::errors;

/// Decoded nominals kept per process.
const CACHE_SIZE: usize = 4;

type Cache = Mutex<Vec<(Arc<Vec<u8>>, Arc<Nominal>)>>;

static CACHE: Cache = Mutex::new(Vec::new());

/// The nominal of `bytes`, decoded once per process.
fn nominal_of(bytes: &[u8]) -> Result<Arc<Nominal>, RemoteError> {
    if let Some((_, n)) = CACHE
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .iter()
        .find(|(b, _)| b.as_slice() == bytes)
    {
        return Ok(n.clone());
    }
    let n = Arc::new(remote::decode_nominal(bytes)?);
    remember(bytes.to_vec(), n.clone());
    Ok(n)
}

fn remember(bytes: Vec<u8>, n: Arc<Nominal>) {
    let mut c = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    c.retain(|(b, _)| b.as_slice() != bytes.as_slice());
    if c.len() >= CACHE_SIZE {
        c.remove(0);
    }
    c.push((Arc::new(bytes), n));
}

/// A study error as a Python exception: config and vehicle problems are `hsv.ConfigError`
/// (unreadable files `OSError`), solver failures `hsv.SolveError`, bad bytes `ValueError`.
pub(crate) fn study_error(e: RemoteError) -> PyErr {
    let text = e.to_string();
    match e {
        RemoteError::Io { .. } => PyOSError::new_err(text),
        RemoteError::Format { .. } | RemoteError::Version { .. } | RemoteError::Mismatch { .. } => {
            PyValueError::new_err(text)
        }
        RemoteError::Study(s) => match s {
            StudyError::Config(c) => errors::config_error(c),
            StudyError::Leg(hsv_cli::legs::LegError::Config(c)) => errors::config_error(c),
            StudyError::Leg(hsv_cli::legs::LegError::Solve { .. }) => {
                errors::SolveError::new_err(text)
            }
            StudyError::Leg(_) | StudyError::Nominal { .. } => errors::ConfigError::new_err(text),
            StudyError::ThreadPool(_) => PyValueError::new_err(text),
        },
    }
}

/// A study configuration from its source (`path`, `toml` text, `json` dict as for
/// `hsv.solve`): the config and the text a worker parses.
fn load_study(kind: &str, source: &str) -> PyResult<(StudyConfig, String)> {
    let cfg_err = |e: LegConfigError| errors::config_error(e);
    match kind {
        "path" => {
            let path = Path::new(source);
            let cfg = StudyConfig::load(path).map_err(cfg_err)?;
            let text = std::fs::read_to_string(path)
                .map_err(|e| PyOSError::new_err(format!("{source}: cannot read: {e}")))?;
            Ok((cfg, text))
        }
        "toml" => {
            let cfg = StudyConfig::parse(source, "<string>").map_err(cfg_err)?;
            Ok((cfg, source.to_string()))
        }
        "json" => {
            let value: serde_json::Value = serde_json::from_str(source).map_err(|e| {
                errors::ConfigError::new_err(format!("<dict>: not a study configuration: {e}"))
            })?;
            let text = toml::to_string(&value).map_err(|e| {
                errors::ConfigError::new_err(format!("<dict>: not representable as TOML ({e})"))
            })?;
            let cfg = StudyConfig::parse(&text, "<dict>").map_err(cfg_err)?;
            Ok((cfg, text))
        }
        other => Err(PyValueError::new_err(format!(
            "config kind `{other}`: expected \"path\", \"toml\" or \"json\""
        ))),
    }
}

/// What `_study_prepare` returns: `(study_text, study_file, nominal_bytes, samples, threads,
/// worst_cases, nominal_solve_s)`.
type Prepared<'py> = (
    String,
    String,
    Bound<'py, PyBytes>,
    usize,
    usize,
    usize,
    f64,
);

/// Load a study, apply the overrides, and solve its nominal (or check and take the given
/// nominal bytes). See `hsv.study`.
#[pyfunction]
#[pyo3(name = "_study_prepare", signature = (kind, source, samples=None, threads=None, nominal=None))]
pub fn study_prepare<'py>(
    py: Python<'py>,
    kind: &str,
    source: &str,
    samples: Option<usize>,
    threads: Option<usize>,
    nominal: Option<Vec<u8>>,
) -> PyResult<Prepared<'py>> {
    let (mut cfg, text) = load_study(kind, source)?;
    if let Some(n) = samples {
        cfg.study.samples = n;
    }
    if let Some(t) = threads {
        cfg.study.threads = t;
    }
    cfg.validate().map_err(errors::config_error)?;
    let (bytes, solve_s) = match nominal {
        None => {
            let (n, bytes) = py
                .detach(|| remote::solve_nominal(&cfg))
                .map_err(study_error)?;
            let s = n.solve_wall_s;
            remember(bytes.clone(), Arc::new(n));
            (bytes, s)
        }
        Some(bytes) => {
            // the bytes must be the nominal of this study's leg config
            let (file, sent) = remote::nominal_leg_config(&bytes).map_err(study_error)?;
            let path = cfg.leg_config_path();
            let here = std::fs::read_to_string(&path)
                .map_err(|e| PyOSError::new_err(format!("{}: cannot read: {e}", path.display())))?;
            if here != sent {
                return Err(PyValueError::new_err(format!(
                    "nominal: solved from {file}, whose text differs from this study's leg config {}",
                    path.display()
                )));
            }
            py.detach(|| nominal_of(&bytes)).map_err(study_error)?;
            (bytes, 0.0)
        }
    };
    Ok((
        text,
        cfg.file.clone(),
        PyBytes::new(py, &bytes),
        cfg.study.samples,
        cfg.study.threads,
        cfg.study.worst_cases,
        solve_s,
    ))
}

/// One task: fly the samples `start..stop` of the study (its TOML text) on the nominal (its
/// bytes) on `threads` threads (0: all cores); returns the records' bytes.
#[pyfunction]
#[pyo3(name = "_study_fly", signature = (study_text, nominal, start, stop, threads=1))]
pub fn study_fly<'py>(
    py: Python<'py>,
    study_text: &str,
    nominal: &[u8],
    start: u64,
    stop: u64,
    threads: usize,
) -> PyResult<Bound<'py, PyBytes>> {
    if stop < start {
        return Err(PyValueError::new_err(format!(
            "sample range {start}..{stop}: stop must not be below start"
        )));
    }
    let cfg = StudyConfig::parse(study_text, "<study>").map_err(errors::config_error)?;
    let out = py
        .detach(|| {
            let n = nominal_of(nominal)?;
            remote::fly_chunk(&n, &cfg.study, start..stop, threads)
        })
        .map_err(study_error)?;
    Ok(PyBytes::new(py, &out))
}

/// The records of the chunks, each with its mode and (mode `reoptimize`) the re-solve's
/// figures, checked against the study's `[study] mode` list: index-major, sample `i` in each
/// mode in the order listed (as [`hsv_cli::study::run_study`] returns them).
fn mode_records(py: Python<'_>, study_text: &str, chunks: &[Vec<u8>]) -> PyResult<Vec<ModeRecord>> {
    let cfg = StudyConfig::parse(study_text, "<study>").map_err(errors::config_error)?;
    let modes = cfg.study.mode.modes();
    let records = py
        .detach(|| remote::decode_chunks(chunks))
        .map_err(study_error)?;
    if modes.is_empty() || records.len() % modes.len() != 0 {
        return Err(PyValueError::new_err(format!(
            "study records: {} records for {} modes",
            records.len(),
            modes.len()
        )));
    }
    for (j, r) in records.iter().enumerate() {
        let want = modes[j % modes.len()];
        if r.mode != want {
            return Err(PyValueError::new_err(format!(
                "study records: record {j} (sample {}) is of mode {}, the study's mode list \
                 gives {want} there (chunks of another study?)",
                r.record.index, r.mode
            )));
        }
    }
    Ok(records)
}

/// The summary (`hsv study --json`'s aggregate object, as JSON text) and the per-sample
/// columns (dict name -> numpy array: `index` int64, `mode` and `status` str lists, the
/// outcome columns (NaN for a failed sample), the re-solve columns `solve_iterations`,
/// `solve_converged` (1.0 / 0.0), `solve_cost_lb` and `solve_optimality` (NaN where the CSV's cells are empty: modes
/// other than `reoptimize`, failed re-solves) and the dispersion columns, float64) of the record
/// chunks.
#[pyfunction]
#[pyo3(name = "_study_assemble")]
pub fn study_assemble<'py>(
    py: Python<'py>,
    study_text: &str,
    nominal: &[u8],
    chunks: Vec<Vec<u8>>,
    worst_cases: usize,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let tagged = mode_records(py, study_text, &chunks)?;
    let n = py.detach(|| nominal_of(nominal)).map_err(study_error)?;
    let summary = output::summarize_modes(&n, &tagged, worst_cases);
    let records: Vec<&hsv_cli::study::SampleRecord> = tagged.iter().map(|r| &r.record).collect();
    let json = serde_json::to_string(&summary)
        .map_err(|e| PyValueError::new_err(format!("study summary: {e}")))?;
    let d = PyDict::new(py);
    let index: Vec<i64> = records.iter().map(|r| r.index as i64).collect();
    d.set_item("index", index.into_pyarray(py))?;
    let mode: Vec<&str> = tagged.iter().map(|r| r.mode.name()).collect();
    d.set_item("mode", PyList::new(py, mode)?)?;
    let status: Vec<&str> = records
        .iter()
        .map(|r| r.outcome.as_ref().map_or_else(|e| e.as_str(), |_| "ok"))
        .collect();
    d.set_item("status", PyList::new(py, status)?)?;
    let mut cols = vec![Vec::with_capacity(records.len()); OUTCOME_COLUMNS.len()];
    for r in &records {
        let v = r
            .outcome
            .as_ref()
            .map_or([f64::NAN; OUTCOME_COLUMNS.len()], outcome_values);
        for (col, x) in cols.iter_mut().zip(v) {
            col.push(x);
        }
    }
    for (name, v) in OUTCOME_COLUMNS.iter().zip(cols) {
        d.set_item(*name, v.into_pyarray(py))?;
    }
    // the re-solve columns of the CSV (`to_csv_modes`: empty there without a re-solve, NaN
    // here)
    let solve = |f: fn(&hsv_cli::study::reoptimize::SolveFigures) -> f64| -> Vec<f64> {
        tagged
            .iter()
            .map(|r| r.solve.as_ref().map_or(f64::NAN, f))
            .collect()
    };
    d.set_item(
        "solve_iterations",
        solve(|f| f.iterations as f64).into_pyarray(py),
    )?;
    d.set_item(
        "solve_converged",
        solve(|f| f64::from(u8::from(f.converged))).into_pyarray(py),
    )?;
    d.set_item("solve_cost_lb", solve(|f| f.cost_lb).into_pyarray(py))?;
    d.set_item("solve_optimality", solve(|f| f.optimality).into_pyarray(py))?;
    for (c, name) in DISPERSION_COLUMNS.iter().enumerate() {
        let v: Vec<f64> = records.iter().map(|r| r.dispersion[c]).collect();
        let a: Bound<'py, PyArray1<f64>> = v.into_pyarray(py);
        d.set_item(*name, a)?;
    }
    Ok((json, d))
}

/// The per-sample table of the record chunks as the CSV text of `hsv study`
/// (`study-samples.csv`).
#[pyfunction]
#[pyo3(name = "_study_csv")]
pub fn study_csv(py: Python<'_>, study_text: &str, chunks: Vec<Vec<u8>>) -> PyResult<String> {
    let records = mode_records(py, study_text, &chunks)?;
    Ok(py.detach(|| output::to_csv_modes(&records)))
}

/// Write that CSV to `path`, atomically.
#[pyfunction]
#[pyo3(name = "_study_write_csv")]
pub fn study_write_csv(
    py: Python<'_>,
    study_text: &str,
    chunks: Vec<Vec<u8>>,
    path: PathBuf,
) -> PyResult<()> {
    let records = mode_records(py, study_text, &chunks)?;
    py.detach(|| write_atomic(&path, output::to_csv_modes(&records).as_bytes()))
        .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))
}
