//! `hsv study CFG [-o DIR] [--json] [--threads N] [--samples N]`: a robustness study on a solved
//! nominal leg ([`crate::study`]).
//!
//! Solves the study's nominal leg (`[study] leg_config`), flies `samples` dispersed samples open
//! loop in parallel, and writes into DIR (default `study-out`, created if missing), atomically:
//! * `study-samples.csv`: one row per sample (index, status, outcome and dispersion columns,
//!   [`crate::study::output::to_csv`]);
//! * `study-summary.json`: the aggregate object: `nominal_file`, `nominal_converged`,
//!   `nominal` (figures of the nominal), `samples`, `failed`, `statistics` (per outcome
//!   column: mean, sigma, min, p1, p5, p50, p95, p99, max), `worst_cases` (by `miss_tol`),
//!   plus `samples_csv` (path), `threads`, `nominal_solve_s`, `replay_wall_s` and
//!   `samples_per_s`.
//!
//! With `--json` that object is printed; otherwise a short text summary.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use serde_json::{Value, json};

use crate::CliError;
use crate::output::write_atomic;
use crate::study::{self, config::StudyConfig, output};

/// Arguments of `hsv study`.
#[derive(Args, Debug, Clone)]
pub struct StudyArgs {
    /// Study file (a `[study]` section naming the nominal leg config).
    pub config: PathBuf,
    /// Output directory for study-samples.csv and study-summary.json.
    #[arg(short = 'o', long = "output", default_value = "study-out")]
    pub output: PathBuf,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Worker threads (overrides `[study] threads`; 0: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Number of samples (overrides `[study] samples`).
    #[arg(long)]
    pub samples: Option<usize>,
}

/// Run a study and return the summary object (the `--json` output).
pub fn run_study(args: &StudyArgs) -> Result<Value, CliError> {
    let mut cfg = StudyConfig::load(&args.config).map_err(|e| CliError::Invalid(e.to_string()))?;
    if let Some(n) = args.samples {
        cfg.study.samples = n;
    }
    if let Some(t) = args.threads {
        cfg.study.threads = t;
    }
    cfg.validate()
        .map_err(|e| CliError::Invalid(e.to_string()))?;
    let nominal = study::Nominal::solve_for(&cfg).map_err(|e| CliError::Invalid(e.to_string()))?;
    let t0 = std::time::Instant::now();
    let records = study::run_samples(
        &nominal,
        &cfg.study,
        0..cfg.study.samples as u64,
        cfg.study.threads,
    )
    .map_err(|e| CliError::Invalid(e.to_string()))?;
    let wall = t0.elapsed().as_secs_f64();
    let summary = output::summarize(&nominal, &records, cfg.study.worst_cases);
    std::fs::create_dir_all(&args.output).map_err(|source| CliError::Io {
        path: args.output.display().to_string(),
        source,
    })?;
    let csv = args.output.join("study-samples.csv");
    write_atomic(&csv, output::to_csv(&records).as_bytes()).map_err(|source| CliError::Io {
        path: csv.display().to_string(),
        source,
    })?;
    let mut v = serde_json::to_value(&summary).map_err(|e| CliError::Invalid(e.to_string()))?;
    let threads = if cfg.study.threads == 0 {
        rayon::current_num_threads()
    } else {
        cfg.study.threads
    };
    if let Value::Object(m) = &mut v {
        m.insert("samples_csv".into(), json!(csv.display().to_string()));
        m.insert("threads".into(), json!(threads));
        m.insert("nominal_solve_s".into(), json!(nominal.solve_wall_s));
        m.insert("replay_wall_s".into(), json!(wall));
        m.insert(
            "samples_per_s".into(),
            json!(cfg.study.samples as f64 / wall),
        );
    }
    let path = args.output.join("study-summary.json");
    let text = serde_json::to_string_pretty(&v).map_err(|e| CliError::Invalid(e.to_string()))?;
    write_atomic(&path, text.as_bytes()).map_err(|source| CliError::Io {
        path: path.display().to_string(),
        source,
    })?;
    Ok(v)
}

/// `hsv study`.
pub fn run(args: StudyArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let v = run_study(&args)?;
    let io = |source| CliError::Io {
        path: "stdout".into(),
        source,
    };
    if args.json {
        writeln!(out, "{v}").map_err(io)?;
        return Ok(());
    }
    let stats = &v["statistics"];
    writeln!(
        out,
        "{} samples ({} failed) in {:.3} s on {} threads ({:.0} samples/s)",
        v["samples"],
        v["failed"],
        v["replay_wall_s"].as_f64().unwrap_or(f64::NAN),
        v["threads"],
        v["samples_per_s"].as_f64().unwrap_or(f64::NAN)
    )
    .map_err(io)?;
    writeln!(
        out,
        "{:<22} {:>12} {:>12} {:>12} {:>12} {:>12}",
        "column", "nominal", "mean", "sigma", "p5", "p95"
    )
    .map_err(io)?;
    for c in output::OUTCOME_COLUMNS {
        let s = &stats[c];
        let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
        writeln!(
            out,
            "{:<22} {:>12.4} {:>12.4} {:>12.4} {:>12.4} {:>12.4}",
            c,
            v["nominal"][c].as_f64().unwrap_or(f64::NAN),
            f("mean"),
            f("sigma"),
            f("p5"),
            f("p95")
        )
        .map_err(io)?;
    }
    writeln!(
        out,
        "per-sample results: {}",
        v["samples_csv"].as_str().unwrap_or("")
    )
    .map_err(io)?;
    Ok(())
}
