//! `hsv study CFG [-o DIR] [--json] [--threads N] [--samples N]`: a robustness study on a solved
//! nominal leg ([`crate::study`]).
//!
//! Solves the study's nominal leg (`[study] leg_config`), flies `samples` dispersed samples in
//! every `[study] mode` (open loop, closed loop, re-optimization) in parallel, and writes into
//! DIR (default `study-out`, created if missing), atomically:
//! * `study-samples.csv`: one row per sample (index, status, outcome and dispersion columns,
//!   [`crate::study::output::to_csv`]);
//! * `study-summary.json`: the aggregate object: `nominal_file`, `nominal_converged`,
//!   `nominal` (figures of the nominal), `samples`, `failed`, `statistics` (per outcome
//!   column: mean, sigma, min, p1, p5, p50, p95, p99, max), `worst_cases` (by `miss_tol`),
//!   plus `samples_csv` (path), `threads`, `nominal_solve_s`, `replay_wall_s`, `samples_per_s`
//!   and `flights_per_s` (samples x modes per second), `plots` and `worst_mcaps` (paths);
//! * histograms and scatter plots as PNG per mode ([`crate::study::plots::write_study_plots`])
//!   and the MCAP histories of the `worst_cases` worst samples of the open and the closed loop
//!   ([`crate::study::worst`]).
//!
//! A file with a `[sweep]` table instead runs a parameter sweep ([`crate::study::sweep`]:
//! `sweep-table.csv`/`.json`, `sweep-summary.json`, `sweep-propellant.png`; `--json` prints the
//! summary with the table's paths). With stderr a terminal, a progress bar (samples or points)
//! is drawn on stderr.
//!
//! With `--json` that object is printed; otherwise a short text summary.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use serde_json::{Value, json};

use crate::CliError;
use crate::output::write_atomic;
use crate::study::{self, config::Mode, config::StudyConfig, output};

/// Arguments of `hsv study`.
#[derive(Args, Debug, Clone)]
pub struct StudyArgs {
    /// Study file (a `[study]` section naming the nominal leg config, or a `[sweep]` section).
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
    if study::sweep::is_sweep_file(&args.config) {
        let bar = Bar::new("points");
        return study::sweep::run_to_dir(&args.config, &args.output, args.threads, &|d, n| {
            bar.update(d, n)
        });
    }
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
    let bar = Bar::new("samples");
    let records = run_samples_observed(
        &nominal,
        &cfg.study,
        0..cfg.study.samples as u64,
        cfg.study.threads,
        &mut |d, n| bar.update(d, n),
    )
    .map_err(|e| CliError::Invalid(e.to_string()))?;
    let wall = t0.elapsed().as_secs_f64();
    let summary = output::summarize_modes(&nominal, &records, cfg.study.worst_cases);
    std::fs::create_dir_all(&args.output).map_err(|source| CliError::Io {
        path: args.output.display().to_string(),
        source,
    })?;
    let csv = args.output.join("study-samples.csv");
    write_atomic(&csv, output::to_csv_modes(&records).as_bytes()).map_err(|source| {
        CliError::Io {
            path: csv.display().to_string(),
            source,
        }
    })?;
    let mut v = serde_json::to_value(&summary).map_err(|e| CliError::Invalid(e.to_string()))?;
    let figures = study_figures(&args.output, &cfg, &nominal, &records)?;
    let threads = if cfg.study.threads == 0 {
        rayon::current_num_threads()
    } else {
        cfg.study.threads
    };
    if let Value::Object(m) = &mut v {
        m.insert("samples_csv".into(), json!(csv.display().to_string()));
        m.insert("plots".into(), json!(figures.0));
        m.insert("worst_mcaps".into(), json!(figures.1));
        m.insert("threads".into(), json!(threads));
        m.insert("nominal_solve_s".into(), json!(nominal.solve_wall_s));
        m.insert("replay_wall_s".into(), json!(wall));
        m.insert(
            "samples_per_s".into(),
            json!(cfg.study.samples as f64 / wall),
        );
        // every (sample, mode) flight or re-solve: samples x modes
        m.insert("flights_per_s".into(), json!(records.len() as f64 / wall));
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
    if v.get("table_csv").is_some() {
        return print_sweep(&v, out);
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

/// As [`study::run_study`] (every mode of `[study] mode`, each record tagged with its mode), in
/// consecutive chunks of the index range (so the records are the same: each sample depends on
/// (seed, index) only), calling `on_progress(done, total)` after each chunk (the progress
/// bar's feed; the library never prints).
pub fn run_samples_observed(
    nominal: &study::Nominal,
    s: &study::config::StudySection,
    indices: std::ops::Range<u64>,
    threads: usize,
    on_progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<study::ModeRecord>, study::StudyError> {
    let total = (indices.end - indices.start) as usize;
    let chunk = total.div_ceil(50).max(64) as u64;
    let mut out = Vec::with_capacity(total);
    let mut a = indices.start;
    while a < indices.end {
        let b = (a + chunk).min(indices.end);
        out.extend(study::run_study(nominal, s, a..b, threads)?);
        on_progress((b - indices.start) as usize, total);
        a = b;
    }
    Ok(out)
}

/// The records of one mode of a study's samples.
fn mode_records(records: &[study::ModeRecord], mode: Mode) -> Vec<study::SampleRecord> {
    records
        .iter()
        .filter(|r| r.mode == mode)
        .map(|r| r.record.clone())
        .collect()
}

/// The histograms and scatter plots ([`study::plots::write_study_plots`]) of every mode run
/// (file suffix "" for the open loop, `_closed_loop`, `_reoptimize`) and the MCAP histories
/// ([`study::worst`], `[study] worst_cases` of them) of the worst open-loop and closed-loop
/// samples (`worst-<rank>-sample-<i>.mcap`, `worst-closed_loop-<rank>-sample-<i>.mcap`; a
/// re-optimized sample would need its solve again: no MCAP). Worst-sample histories of an
/// earlier study in `dir` are removed first. Returns `(plot paths, MCAP paths)`.
fn study_figures(
    dir: &std::path::Path,
    cfg: &StudyConfig,
    nominal: &study::Nominal,
    records: &[study::ModeRecord],
) -> Result<(Vec<String>, Vec<String>), CliError> {
    study::worst::remove_old_worst(dir)?;
    let (mut plots, mut mcaps) = (Vec::new(), Vec::new());
    for (mode, suffix) in [
        (Mode::OpenLoop, ""),
        (Mode::ClosedLoop, "_closed_loop"),
        (Mode::Reoptimize, "_reoptimize"),
    ] {
        let recs = mode_records(records, mode);
        if recs.is_empty() {
            continue;
        }
        let worst = study::worst::worst_of(&recs, cfg.study.worst_cases);
        let idx: Vec<u64> = worst.iter().map(|r| r.index).collect();
        plots.extend(study::plots::write_study_plots(
            dir,
            &recs,
            &nominal.outcome,
            &idx,
            mode.name(),
            suffix,
        )?);
        let gains = match mode {
            Mode::OpenLoop => None,
            Mode::ClosedLoop => Some(
                study::closed_loop::Gains::compute(
                    &nominal.template.build(),
                    &nominal.controls,
                    nominal.method,
                    &cfg.study.closed_loop,
                )
                .map_err(CliError::Invalid)?,
            ),
            Mode::Reoptimize => continue,
        };
        mcaps.extend(study::worst::write_worst(
            dir,
            nominal,
            &cfg.study,
            &worst,
            gains.as_ref(),
        )?);
    }
    let s = |v: Vec<PathBuf>| v.iter().map(|p| p.display().to_string()).collect();
    Ok((s(plots), s(mcaps)))
}

/// A progress bar on stderr, drawn only when stderr is a terminal (at most 10 times a
/// second), fed by the library's progress callbacks.
struct Bar {
    what: &'static str,
    on: bool,
    start: std::time::Instant,
    last: std::sync::Mutex<Option<std::time::Instant>>,
}

impl Bar {
    fn new(what: &'static str) -> Bar {
        use std::io::IsTerminal;
        Bar {
            what,
            on: std::io::stderr().is_terminal(),
            start: std::time::Instant::now(),
            last: std::sync::Mutex::new(None),
        }
    }

    fn update(&self, done: usize, total: usize) {
        if !self.on {
            return;
        }
        let now = std::time::Instant::now();
        let Ok(mut last) = self.last.lock() else {
            return;
        };
        if done < total && last.is_some_and(|t| now.duration_since(t).as_secs_f64() < 0.1) {
            return;
        }
        *last = Some(now);
        let w = 40;
        let filled = (done * w).checked_div(total).unwrap_or(w);
        let mut e = std::io::stderr().lock();
        let _ = write!(
            e,
            "\r[{}{}] {done}/{total} {} {:.1} s",
            "#".repeat(filled),
            "-".repeat(w - filled),
            self.what,
            self.start.elapsed().as_secs_f64()
        );
        if done >= total {
            let _ = writeln!(e);
        }
        let _ = e.flush();
    }
}

/// The text form of a sweep's result: one line per point, then the aggregate.
fn print_sweep(v: &Value, out: &mut dyn Write) -> Result<(), CliError> {
    let io = |source| CliError::Io {
        path: "stdout".into(),
        source,
    };
    let path = v["table_json"].as_str().unwrap_or("");
    let text = std::fs::read_to_string(path).map_err(|source| CliError::Io {
        path: path.into(),
        source,
    })?;
    let table: Value = serde_json::from_str(&text).map_err(|e| CliError::Invalid(e.to_string()))?;
    let f = |p: &Value, k: &str| p[k].as_f64().unwrap_or(f64::NAN);
    for p in table.as_array().into_iter().flatten() {
        let vals: Vec<String> = p["values"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|kv| {
                format!(
                    "{} = {}",
                    kv[0].as_str().unwrap_or(""),
                    kv[1].as_str().unwrap_or("")
                )
            })
            .collect();
        writeln!(
            out,
            "{:>3} {:<40} converged {:<5} propellant {:>12.2} lb  iterations {:>5}  max Q {:>8.2} psf  wall {:>6.2} s  warm from {}",
            p["index"],
            vals.join(", "),
            p["converged"],
            f(p, "propellant_lb"),
            p["iterations"],
            f(p, "q_max_psf"),
            f(p, "wall_s"),
            p["warm_from"]
        )
        .map_err(io)?;
    }
    writeln!(
        out,
        "{} points ({} converged, {} failed) in {:.2} s; iterations: start {} (cold), mean {:.1} for the others",
        v["points"],
        v["converged"],
        v["failed"],
        f(v, "wall_s"),
        v["iterations_start"],
        f(v, "iterations_mean_others")
    )
    .map_err(io)?;
    writeln!(
        out,
        "trade table: {}",
        v["table_csv"].as_str().unwrap_or("")
    )
    .map_err(io)?;
    Ok(())
}
