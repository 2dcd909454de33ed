//! `hsv.sweep` (and `hsv.study` of a `[sweep]` file) and the task entry point of
//! `hsv.executors` for sweeps: the parameter sweep of `hsv study SWEEP.toml`
//! ([`hsv_cli::study::sweep`]) with every point's solve in Rust, run with the GIL released, and
//! the points as bytes ([`hsv_cli::study::sweep_remote`]) so that the points of a wave can be
//! solved as tasks on other processes (Ray, Dask).
//!
//! The Python side (`python/hsv/_sweep.py`, `Executor.run_sweep`) only walks the waves and
//! moves the bytes around:
//! 1. `_sweep_prepare`: load the sweep file (path or TOML text) -> its text, name and
//!    directory, the points, the waves and each point's parent, `cold`, threads;
//! 2. `_sweep_point` (one task): the sweep text, a point, its wave and its parent's point bytes
//!    (the warm start) -> the point's bytes (figures and its own warm start);
//! 3. `_sweep_local`: every point in this process (rayon, as `hsv study` runs it) -> the same
//!    bytes;
//! 4. `_sweep_assemble`: the points' bytes -> the `--json` summary, the table (JSON) and its CSV.

use std::path::{Path, PathBuf};

use hsv_cli::output::write_atomic;
use hsv_cli::study::sweep::{self, SweepConfig};
use hsv_cli::study::sweep_remote;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::errors;
use crate::study::study_error;

/// The sweep of a path or TOML text (`kind` "path" / "toml"): its config, text, file name and
/// the directory its leg configs are relative to (the file's, or the current one for text).
fn load_sweep(kind: &str, source: &str) -> PyResult<(SweepConfig, String, String, PathBuf)> {
    let (text, file, dir) = match kind {
        "path" => {
            let path = Path::new(source);
            let text = std::fs::read_to_string(path)
                .map_err(|e| PyOSError::new_err(format!("{source}: cannot read: {e}")))?;
            let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
            (text, path.display().to_string(), dir)
        }
        "toml" => (
            source.to_string(),
            "<string>".to_string(),
            std::env::current_dir().unwrap_or_default(),
        ),
        other => {
            return Err(PyValueError::new_err(format!(
                "sweep config kind `{other}`: expected a path or TOML text"
            )));
        }
    };
    // absolute, so that a worker with another working directory reads the same leg configs
    let dir = std::path::absolute(&dir).unwrap_or(dir);
    let cfg = SweepConfig::parse(&text, &file, &dir).map_err(errors::config_error)?;
    Ok((cfg, text, file, dir))
}

/// True when the source holds a `[sweep]` table (`hsv.study` then runs a sweep, as `hsv study`
/// does).
#[pyfunction]
#[pyo3(name = "_is_sweep")]
pub fn is_sweep(kind: &str, source: &str) -> bool {
    match kind {
        "path" => sweep::is_sweep_file(Path::new(source)),
        "toml" => toml::from_str::<toml::Table>(source).is_ok_and(|t| t.contains_key("sweep")),
        _ => false,
    }
}

/// What `_sweep_prepare` returns: `(text, file, dir, points, waves, parents, cold, threads)`.
type Prepared = (
    String,
    String,
    String,
    usize,
    Vec<Vec<usize>>,
    Vec<Option<usize>>,
    bool,
    usize,
);

/// Load and validate a sweep (every point's leg configs); `threads` overrides `[sweep]
/// threads`. See `hsv.sweep`.
#[pyfunction]
#[pyo3(name = "_sweep_prepare", signature = (kind, source, threads=None))]
pub fn sweep_prepare(kind: &str, source: &str, threads: Option<usize>) -> PyResult<Prepared> {
    let (cfg, text, file, dir) = load_sweep(kind, source)?;
    let (waves, parents) = cfg.waves();
    Ok((
        text,
        file,
        dir.display().to_string(),
        cfg.points.len(),
        waves,
        parents,
        cfg.sweep.cold,
        threads.unwrap_or(cfg.sweep.threads),
    ))
}

/// One task: point `index` of the sweep (its text, file name, directory), wave `wave`, warm
/// from the point bytes `parent` of point `parent_index` (`None`: cold); returns the point's
/// bytes. The parent's bytes without a solution mean cold, as in the local run.
#[pyfunction]
#[pyo3(name = "_sweep_point", signature = (text, file, dir, index, wave, parent_index=None, parent=None))]
#[allow(clippy::too_many_arguments)]
pub fn sweep_point<'py>(
    py: Python<'py>,
    text: &str,
    file: &str,
    dir: &str,
    index: usize,
    wave: usize,
    parent_index: Option<usize>,
    parent: Option<Vec<u8>>,
) -> PyResult<Bound<'py, PyBytes>> {
    let out = py
        .detach(|| {
            sweep_remote::solve_point_task(
                text,
                file,
                Path::new(dir),
                index,
                wave,
                parent_index,
                parent.as_deref(),
            )
        })
        .map_err(study_error)?;
    Ok(PyBytes::new(py, &out))
}

/// Every point in this process, wave after wave on `threads` rayon threads (0: all cores), as
/// `hsv study` runs the sweep; returns the points' bytes in table order.
#[pyfunction]
#[pyo3(name = "_sweep_local")]
pub fn sweep_local<'py>(
    py: Python<'py>,
    text: &str,
    file: &str,
    dir: &str,
    threads: usize,
) -> PyResult<Vec<Bound<'py, PyBytes>>> {
    let cfg = SweepConfig::parse(text, file, Path::new(dir)).map_err(errors::config_error)?;
    let parts = py
        .detach(|| {
            sweep::run(&cfg, threads, &|_, _| {}).map(|r| {
                r.points
                    .iter()
                    .zip(&r.solutions)
                    .map(|(p, s)| sweep_remote::encode_point(p, s.as_ref().map(|s| &s.guesses[..])))
                    .collect::<Vec<_>>()
            })
        })
        .map_err(|e| study_error(e.into()))?;
    Ok(parts.iter().map(|b| PyBytes::new(py, b)).collect())
}

/// The points' bytes (any order, each point once) -> `(summary_json, table_json, csv)`: the
/// `hsv study SWEEP --json` summary (with `wall_s` the caller's), the `sweep-table.json` rows
/// and the `sweep-table.csv` text.
#[pyfunction]
#[pyo3(name = "_sweep_assemble")]
pub fn sweep_assemble(
    text: &str,
    file: &str,
    dir: &str,
    parts: Vec<Vec<u8>>,
    wall_s: f64,
) -> PyResult<(String, String, String)> {
    let cfg = SweepConfig::parse(text, file, Path::new(dir)).map_err(errors::config_error)?;
    let mut points = Vec::with_capacity(parts.len());
    for b in &parts {
        points.push(sweep_remote::decode_point(b).map_err(study_error)?.0);
    }
    points.sort_by_key(|p| p.index);
    let n = cfg.points.len();
    if points.len() != n || points.iter().enumerate().any(|(i, p)| p.index != i) {
        return Err(PyValueError::new_err(format!(
            "sweep points: {} points returned for a sweep of {n}, each must come once",
            points.len()
        )));
    }
    let summary = sweep::summarize_points(&cfg, &points, wall_s);
    let json_err = |e: serde_json::Error| PyValueError::new_err(e.to_string());
    Ok((
        serde_json::to_string(&summary).map_err(json_err)?,
        serde_json::to_string(&points).map_err(json_err)?,
        sweep::to_csv(&cfg, &points),
    ))
}

/// Write a sweep's table text (`SweepResult.to_csv()`) to `path`, atomically (temporary file
/// and rename, as `hsv study` writes its files).
#[pyfunction]
#[pyo3(name = "_sweep_write_csv")]
pub fn sweep_write_csv(py: Python<'_>, csv: &str, path: PathBuf) -> PyResult<()> {
    py.detach(|| write_atomic(&path, csv.as_bytes()))
        .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))
}
