//! `hsv solve`: run the steepest-descent TPBVP solver.
//!
//! * `hsv solve --problem NAME [-o OUT.mcap] [--json]` solves one of the
//!   benchmark problems of `hsv-problems` from its documented default guess;
//!   with `--json` one JSON object is printed: `problem`, `converged`,
//!   `interrupted`, `iterations`, `wall_s`, `cost`, `final_time_s`,
//!   `terminal` (constraint name -> value), `switch_times_s`, `optimality`,
//!   `objective` (name -> value), `failure`, `output` (the MCAP path or null).
//! * `hsv solve --leg N CONFIG [-o OUT.mcap] [--json]` solves ascent leg 1 or
//!   2 from a leg configuration ([`crate::config`], [`crate::legs`]); with
//!   `--json` the object holds `leg`, `converged`, `interrupted`,
//!   `iterations`, `wall_s`, `cost_lb`, `propellant_lb`, `final_time_s`,
//!   `final_state` (named, units in the names), `terminal`, `q_max_psf`,
//!   `q_within_5psf_fraction`, `altitude_min_ft`, `optimality`,
//!   `switch_times_s`, `failure`, `output` and `previous_leg` when the
//!   previous leg was solved on the way (see docs/LEGS.md).
//! * `hsv solve --leg 3 CONFIG [-o OUT.mcap] [--json]` solves leg 3 (to orbit,
//!   [`crate::legs::leg3`]) from a `leg = 3` config, leg 2 (and leg 1) first
//!   when `[start] previous_leg_config` names it; `--json` holds the keys
//!   above with `terminal` = `radius_minus_target_ft`, `v_down_ft_s`,
//!   `inertial_speed_minus_circular_ft_s`, `switch_times_s` =
//!   `{rocket_ignition, airbreathing_shutdown}` [s from the leg start], and
//!   `inertial_speed_ft_s`, `circular_speed_ft_s`; `previous_leg` is leg 2's
//!   object (with leg 1's inside it).
//!
//! The solves themselves ([`solve_leg`], [`solve_problem`]) are library
//! functions shared with the Python wheel (`hsv.solve`, `hsv.solve_problem`
//! in `crates/py`): they take any [`Observer`], build the history, write the
//! MCAP file atomically and return the `--json` object, so both fronts report
//! the same figures. The `--json` object is also stored in the MCAP summary as
//! `extra.solve_summary`.
//!
//! Ctrl-C: the `hsv` binary's handler sets [`stop_flag`]; the observer polls
//! it after every iteration ([`Observer::stop_requested`]), the solver returns
//! the current (best accepted) iterate marked `interrupted`, its history is
//! written, the summary is printed with `interrupted: true`, and the command
//! fails with a one-line `interrupted: ...` message; the binary then exits
//! with status [`EXIT_INTERRUPTED`] (130 = 128 + SIGINT). A Ctrl-C while a
//! config is still solving its previous leg on the way (leg 1 of a leg-2 or
//! leg-3 config) reports that leg instead: its best iterate's history goes to
//! the `-o` path (summary `source` = `leg 1`), its summary is printed with
//! `interrupted: true` and `not_started_leg`, and the message says so.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use clap::Args;
use hsv_tpbvp::{IterationRecord, Observer, Solution};
use serde_json::{Map, Value, json};

use crate::CliError;
use crate::config::LegConfig;
use crate::histories::{History, HistoryError};
use crate::legs::leg3::Leg3Summary;
use crate::legs::{LegError, LegSummary};

/// Arguments of `hsv solve`.
#[derive(Args, Debug, Clone)]
pub struct SolveArgs {
    /// Benchmark problem: brachistochrone, zermelo, orbit-raising,
    /// double-integrator-switch, bryson-denham, min-time-climb, shuttle-reentry, ...
    /// (`hsv_problems::NAMES`).
    #[arg(
        long,
        value_name = "NAME",
        conflicts_with = "leg",
        required_unless_present_any = ["leg", "config"]
    )]
    pub problem: Option<String>,
    /// Ascent leg number (1: takeoff to Q = Q_D; 2: constant Q; 3: to orbit), with CONFIG.
    #[arg(long, value_name = "N", requires = "config")]
    pub leg: Option<u32>,
    /// Leg configuration file (with --leg), or a problem configuration
    /// (`problem = NAME`, e.g. data/cases/shuttle-reentry.toml) on its own.
    #[arg(value_name = "CONFIG")]
    pub config: Option<PathBuf>,
    /// Full trajectory on the 9-state model from a `[full]` config
    /// (data/cases/full.toml): the legs joined, then solved together.
    #[arg(long, requires = "config", conflicts_with_all = ["leg", "problem"])]
    pub full: bool,
    /// Print one JSON object instead of a text summary.
    #[arg(long)]
    pub json: bool,
    /// Write the history (trajectory, controls, costates, iterations, summary) to this MCAP file.
    #[arg(short = 'o', long = "output", value_name = "OUT.mcap")]
    pub output: Option<PathBuf>,
}

/// Exit status of `hsv` after a solve stopped by Ctrl-C (128 + SIGINT, the
/// shell convention).
pub const EXIT_INTERRUPTED: u8 = 130;

static STOP: AtomicBool = AtomicBool::new(false);

/// The process-wide stop request of `hsv solve`: the `hsv` binary's Ctrl-C
/// handler sets it, the solve's observer polls it after every iteration.
/// Library users embedding [`run`] may set it from their own handler.
pub fn stop_flag() -> &'static AtomicBool {
    &STOP
}

/// An [`Observer`] that forwards every iteration record to a closure and
/// asks the solver to stop as soon as `stop` is set.
///
/// ```
/// use std::sync::atomic::AtomicBool;
/// let stop = AtomicBool::new(true); // already set: stop after the first iteration
/// let mut seen = 0;
/// let mut obs = hsv_cli::commands::solve::StopOnFlag::new(&stop, |_r: &hsv_tpbvp::IterationRecord| seen += 1);
/// let run = hsv_cli::commands::solve::solve_problem("brachistochrone", None, &mut obs).unwrap();
/// drop(obs);
/// assert!(run.interrupted && !run.solution.converged && seen >= 1);
/// assert_eq!(run.json["interrupted"], true);
/// ```
pub struct StopOnFlag<'a, F: FnMut(&IterationRecord)> {
    stop: &'a AtomicBool,
    progress: F,
}

impl<'a, F: FnMut(&IterationRecord)> StopOnFlag<'a, F> {
    /// Forward records to `progress`; stop when `stop` is set.
    pub fn new(stop: &'a AtomicBool, progress: F) -> Self {
        Self { stop, progress }
    }
}

impl<F: FnMut(&IterationRecord)> Observer for StopOnFlag<'_, F> {
    fn on_iteration(&mut self, record: &IterationRecord) {
        (self.progress)(record)
    }

    fn stop_requested(&mut self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// Errors of [`solve_leg`] and [`solve_problem`] (each one line).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// `--problem NAME` names no benchmark problem.
    #[error("solve --problem {name}: unknown problem; expected one of {expected}")]
    UnknownProblem {
        /// The name given.
        name: String,
        /// The known names, comma separated.
        expected: String,
    },
    /// The config asks for another leg than the caller did.
    #[error("{file}: field `leg` = {found} but {asked} was asked for")]
    WrongLeg {
        /// Config file.
        file: String,
        /// The config's leg.
        found: u32,
        /// What was asked (`--leg 2`, `leg=2`).
        asked: String,
    },
    /// Set-up or solve of a leg (config, vehicle, guess, solver without an iterate).
    #[error(transparent)]
    Leg(#[from] LegError),
    /// A benchmark solve that failed without a usable iterate.
    #[error("solve --problem {name}: {message}")]
    Problem {
        /// Problem name.
        name: String,
        /// Solver message (one line).
        message: String,
    },
    /// Set-up or solve of a full trajectory (config, the legs on the way,
    /// guess, solver without an iterate).
    #[error(transparent)]
    Full(#[from] crate::legs::full::FullError),
    /// The history could not be built or written to the output file.
    #[error("{path}: {source}")]
    Output {
        /// The output file (`<history>` when none was asked for).
        path: String,
        /// Cause.
        source: HistoryError,
    },
}

impl From<RunError> for CliError {
    fn from(e: RunError) -> Self {
        CliError::Invalid(e.to_string())
    }
}

/// The summary of a finished leg: legs 1-2 or leg 3.
#[derive(Debug)]
pub enum LegOutcome {
    /// Leg 1 or 2 (with the previous leg when it was solved on the way).
    Leg(Box<LegSummary>),
    /// Leg 3 (with leg 2, and leg 1 inside it, when solved on the way).
    Leg3(Box<Leg3Summary>),
}

impl LegOutcome {
    /// Accepted iterations of the leg itself.
    pub fn iterations(&self) -> usize {
        match self {
            Self::Leg(s) => s.iterations,
            Self::Leg3(s) => s.iterations,
        }
    }
    /// Step-control failure message (the best iterate was reported).
    pub fn failure(&self) -> Option<&str> {
        match self {
            Self::Leg(s) => s.failure.as_deref(),
            Self::Leg3(s) => s.failure.as_deref(),
        }
    }
}

/// A finished leg solve (converged, stopped at the iteration limit,
/// interrupted, or stopped by a step-control failure with the best iterate).
#[derive(Debug)]
pub struct LegRun {
    /// The leg summary (with the solver's solution and the previous legs).
    pub summary: LegOutcome,
    /// The `--json` object (with `previous_leg` when one was solved).
    pub json: Value,
    /// The history (as written to the MCAP file, if one was asked for).
    pub history: History,
    /// The solve was stopped by [`Observer::stop_requested`].
    pub interrupted: bool,
}

/// A finished full-trajectory solve (converged, stopped at the iteration
/// limit, interrupted, or stopped by a step-control failure with the best
/// iterate).
#[derive(Debug)]
pub struct FullRun {
    /// The summary (with the solver's solution).
    pub summary: crate::legs::full::FullSummary,
    /// The `--json` object.
    pub json: Value,
    /// The history (as written to the MCAP file, if one was asked for).
    pub history: History,
    /// The solve was stopped by [`Observer::stop_requested`].
    pub interrupted: bool,
}

/// `hsv solve --full CONFIG` as a library call (the CLI and the Python
/// wheel's `hsv.solve_full`): the legs solved on the way and joined, the
/// 9-state solve, the `--json` object and the history, written atomically to
/// `output` when given (also for an interrupted or step-failed solve: the
/// best iterate).
pub fn solve_full(
    cfg: crate::legs::full::FullConfig,
    config_text: &str,
    output: Option<&Path>,
    observer: &mut dyn Observer,
) -> Result<FullRun, RunError> {
    let (setup, sum) = crate::legs::full::solve_config(cfg, observer)?;
    let written = output.map(|p| p.display().to_string());
    let mut json = sum.to_json(written.as_deref());
    let interrupted = sum.solution.interrupted;
    json["interrupted"] = Value::Bool(interrupted);
    let mut history = crate::legs::full::history(&setup, &sum, config_text)
        .map_err(|e| output_error(output, e))?;
    finish_history(&mut history, &json, output)?;
    Ok(FullRun {
        summary: sum,
        json,
        history,
        interrupted,
    })
}

/// A finished benchmark solve.
#[derive(Debug)]
pub struct ProblemRun {
    /// The solver's solution (the best iterate on a step-control failure).
    pub solution: Solution,
    /// The `--json` object.
    pub json: Value,
    /// The history (as written to the MCAP file, if one was asked for).
    pub history: History,
    /// The solve was stopped by [`Observer::stop_requested`].
    pub interrupted: bool,
    /// Step-control failure message (the best iterate is reported).
    pub failure: Option<String>,
}

fn output_error(path: Option<&Path>, source: HistoryError) -> RunError {
    RunError::Output {
        path: path.map_or("<history>".into(), |p| p.display().to_string()),
        source,
    }
}

/// Store the `--json` object in the history summary, then write the MCAP
/// file (atomically) when asked.
fn finish_history(h: &mut History, json: &Value, output: Option<&Path>) -> Result<(), RunError> {
    let e = &mut h.summary.extra;
    e.insert("interrupted".into(), json["interrupted"].clone());
    e.insert("solve_summary".into(), json.clone());
    if let Some(p) = output {
        crate::histories::write_mcap(p, h).map_err(|e| output_error(output, e))?;
    }
    Ok(())
}

/// Solve a leg from a validated config through the library pipeline
/// ([`crate::legs::solve_config_with_setup`], [`crate::legs::history`]) and
/// write its history to `output` (atomically) when given.
///
/// `leg`: the leg the caller expects (`asked` names it in the error, e.g.
/// `--leg 2`); `config_text`: the TOML echoed into the history summary.
/// A step-control failure is not an error here: the best iterate is
/// returned with `summary.failure` set.
pub fn solve_leg(
    cfg: LegConfig,
    leg: Option<(u32, &str)>,
    config_text: &str,
    output: Option<&Path>,
    observer: &mut dyn Observer,
) -> Result<LegRun, RunError> {
    if let Some((want, asked)) = leg
        && cfg.leg != want
    {
        return Err(RunError::WrongLeg {
            file: cfg.file.clone(),
            found: cfg.leg,
            asked: asked.to_string(),
        });
    }
    if cfg.leg == 3 {
        return solve_leg3(&cfg, config_text, output, observer);
    }
    let (setup, sum) = match crate::legs::solve_config_with_setup(cfg, observer) {
        Ok(v) => v,
        Err(LegError::PreviousInterrupted {
            next,
            setup,
            summary,
            ..
        }) => return previous_interrupted(*setup, *summary, next, output),
        Err(e) => return Err(e.into()),
    };
    let interrupted = sum.solution.interrupted;
    let written = output.map(|p| p.display().to_string());
    let mut json = leg_json(&sum, written.as_deref());
    if let Some(prev) = &sum.previous {
        json["previous_leg"] = leg_json(prev, None);
    }
    let mut history = crate::legs::history(&setup.problem, &sum, config_text)
        .map_err(|e| output_error(output, e))?;
    finish_history(&mut history, &json, output)?;
    Ok(LegRun {
        summary: LegOutcome::Leg(Box::new(sum)),
        json,
        history,
        interrupted,
    })
}

/// A previous leg stopped by the observer (Ctrl-C) while a config solved it
/// on the way ([`LegError::PreviousInterrupted`]): reported as a run of its
/// own, its best iterate's history written to `output` (the path asked for
/// the later leg; the summary's `source` names the leg it holds), its
/// `--json` object with `interrupted: true` and `not_started_leg` (the leg
/// that was asked for and never started).
fn previous_interrupted(
    setup: crate::legs::LegSetup,
    sum: LegSummary,
    next: u32,
    output: Option<&Path>,
) -> Result<LegRun, RunError> {
    let written = output.map(|p| p.display().to_string());
    let mut json = leg_json(&sum, written.as_deref());
    json["not_started_leg"] = json!(next);
    // echo the config that leg was solved from
    let text = std::fs::read_to_string(&setup.config.file).unwrap_or_default();
    let mut history =
        crate::legs::history(&setup.problem, &sum, &text).map_err(|e| output_error(output, e))?;
    finish_history(&mut history, &json, output)?;
    Ok(LegRun {
        interrupted: sum.solution.interrupted,
        summary: LegOutcome::Leg(Box::new(sum)),
        json,
        history,
    })
}

/// Leg 3 of [`solve_leg`] ([`crate::legs::leg3::solve_config_with_setup`],
/// [`crate::legs::leg3::history`]).
fn solve_leg3(
    cfg: &LegConfig,
    config_text: &str,
    output: Option<&Path>,
    observer: &mut dyn Observer,
) -> Result<LegRun, RunError> {
    let (setup, sum) = match crate::legs::leg3::solve_config_with_setup(cfg, observer) {
        Ok(v) => v,
        Err(LegError::PreviousInterrupted {
            next,
            setup,
            summary,
            ..
        }) => return previous_interrupted(*setup, *summary, next, output),
        Err(e) => return Err(e.into()),
    };
    let interrupted = sum.solution.interrupted;
    let written = output.map(|p| p.display().to_string());
    let mut json = leg3_json(&setup.problem, &sum, written.as_deref());
    if let Some(prev) = &sum.previous {
        let mut j = leg_json(prev, None);
        if let Some(p1) = &prev.previous {
            j["previous_leg"] = leg_json(p1, None);
        }
        json["previous_leg"] = j;
    }
    let mut history = crate::legs::leg3::history(&setup.problem, &sum, config_text)
        .map_err(|e| output_error(output, e))?;
    finish_history(&mut history, &json, output)?;
    Ok(LegRun {
        summary: LegOutcome::Leg3(Box::new(sum)),
        json,
        history,
        interrupted,
    })
}

/// The `--json` object of leg 3 (without `previous_leg`): the legs' keys,
/// `terminal` with the inertial speed's miss, `switch_times_s` as
/// `{rocket_ignition, airbreathing_shutdown}` \[s\], the inertial and
/// circular speeds.
pub fn leg3_json(
    p: &crate::legs::leg3::Leg3Problem,
    s: &Leg3Summary,
    output: Option<&str>,
) -> Value {
    let mut fs = Map::new();
    for (n, v) in &s.final_state {
        fs.insert((*n).to_string(), json!(v));
    }
    let mut terminal = Map::new();
    for (n, v) in &s.terminal {
        terminal.insert(n.clone(), json!(v));
    }
    terminal.insert(
        "inertial_speed_minus_circular_ft_s".into(),
        json!(s.inertial_speed_ft_s - s.circular_speed_ft_s),
    );
    let sol = &s.solution;
    let nb = sol.times.len();
    let r_ref = p.models[0].options.planet.r_ref_ft;
    let altitude_min_ft = (0..nb)
        .map(|b| sol.states[b * crate::legs::leg3::N] - r_ref)
        .fold(f64::INFINITY, f64::min);
    json!({
        "leg": s.leg,
        "converged": s.converged,
        "interrupted": sol.interrupted,
        "iterations": s.iterations,
        "wall_s": s.wall_s,
        "cost_lb": s.cost_lb,
        "propellant_lb": s.propellant_lb,
        "final_time_s": s.final_time_s,
        "final_state": Value::Object(fs),
        "terminal": Value::Object(terminal),
        "q_max_psf": s.q_max_psf,
        "q_within_5psf_fraction": s.q_within_5psf_fraction,
        "altitude_min_ft": altitude_min_ft,
        "optimality": s.optimality,
        "switch_times_s": {
            "rocket_ignition": s.switch_times_s[0],
            "airbreathing_shutdown": s.switch_times_s[1],
        },
        "inertial_speed_ft_s": s.inertial_speed_ft_s,
        "circular_speed_ft_s": s.circular_speed_ft_s,
        "failure": s.failure,
        "output": output,
    })
}

/// Solve a benchmark problem of `hsv-problems` ([`hsv_problems::NAMES`])
/// from its default guess and options, and write its history to `output`
/// (atomically) when given. A step-control failure is not an error here:
/// the best iterate is returned with `failure` set.
pub fn solve_problem(
    name: &str,
    output: Option<&Path>,
    observer: &mut dyn Observer,
) -> Result<ProblemRun, RunError> {
    let bench = hsv_problems::by_name(name).ok_or_else(|| RunError::UnknownProblem {
        name: name.to_string(),
        expected: hsv_problems::NAMES.join(", "),
    })?;
    let (sol, failure) = match hsv_tpbvp::solve(
        bench.as_ref(),
        bench.default_guess(),
        &bench.default_options(),
        observer,
    ) {
        Ok(sol) => (sol, None),
        Err(hsv_tpbvp::SolveError::StepFailure {
            best,
            iteration,
            rejections,
            cause,
            ..
        }) => (
            *best,
            Some(format!(
                "step control failed at iteration {iteration} after {rejections} rejected steps ({cause})"
            )),
        ),
        Err(e) => {
            return Err(RunError::Problem {
                name: name.to_string(),
                message: e.to_string().replace('\n', " "),
            });
        }
    };
    let mut terminal = Map::new();
    for (n, v) in bench.constraint_names().iter().zip(&sol.constraints) {
        terminal.insert(n.clone(), json!(v));
    }
    let mut obj = Map::new();
    for (n, v) in &bench.objective(&sol) {
        obj.insert((*n).to_string(), json!(v));
    }
    let json = json!({
        "problem": name,
        "converged": sol.converged,
        "interrupted": sol.interrupted,
        "iterations": sol.iterations,
        "wall_s": sol.wall_s,
        "cost": sol.cost,
        "final_time_s": bench.final_time(&sol),
        "terminal": Value::Object(terminal),
        "switch_times_s": sol.switches,
        "optimality": sol.optimality,
        "objective": Value::Object(obj),
        "failure": failure,
        "output": output.map(|p| p.display().to_string()),
    });
    let mut history = crate::histories::benchmarks::benchmark_history(bench.as_ref(), &sol)
        .map_err(|e| output_error(output, e))?;
    finish_history(&mut history, &json, output)?;
    Ok(ProblemRun {
        interrupted: sol.interrupted,
        solution: sol,
        json,
        history,
        failure,
    })
}

/// The `--json` object of a leg (without `previous_leg`).
pub fn leg_json(s: &LegSummary, output: Option<&str>) -> Value {
    let mut fs = Map::new();
    for (n, v) in &s.final_state {
        fs.insert((*n).to_string(), json!(v));
    }
    let mut terminal = Map::new();
    for (n, v) in &s.terminal {
        terminal.insert(n.clone(), json!(v));
    }
    let mut v = json!({
        "leg": s.leg,
        "converged": s.converged,
        "interrupted": s.solution.interrupted,
        "iterations": s.iterations,
        "wall_s": s.wall_s,
        "cost_lb": s.cost_lb,
        "propellant_lb": s.propellant_lb,
        "final_time_s": s.final_time_s,
        "final_state": Value::Object(fs),
        "terminal": Value::Object(terminal),
        "q_max_psf": s.q_max_psf,
        "q_within_5psf_fraction": s.q_within_5psf_fraction,
        "altitude_min_ft": s.altitude_min_ft,
        "optimality": s.optimality,
        "switch_times_s": Vec::<f64>::new(),
        "failure": s.failure,
        "fallback": s.fallback,
        "gamma_free_end_deg": s.gamma_free_end_deg,
        "output": output,
    });
    // heat flux (seed IV.B.2), both in BTU/(ft^2 s); the limit null when off
    v["heat_flux_max"] = json!(s.heat.max_btu_ft2_s);
    v["heat_flux_limit"] = json!(s.heat.limit_btu_ft2_s);
    v["heat_flux_units"] = json!("BTU/ft^2/s");
    v["heat_model"] = json!(s.heat.model.name());
    v["heat_flux_time_over_limit_s"] = json!(s.heat.time_over_limit_s);
    v
}

fn io_error(e: std::io::Error) -> CliError {
    CliError::Io {
        path: "<stdout>".into(),
        source: e,
    }
}

/// The one-line message of an interrupted solve.
fn interrupted_message(what: &str, iterations: usize, output: Option<&Path>) -> CliError {
    CliError::Invalid(format!(
        "interrupted: {what} stopped by Ctrl-C after {iterations} iterations; best iterate reported{}",
        output.map_or(String::new(), |p| format!(
            ", history written to {}",
            p.display()
        ))
    ))
}

/// A problem config file (`hsv solve CFG`): names a benchmark problem of
/// `hsv-problems` (e.g. `data/cases/shuttle-reentry.toml`).
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ProblemConfig {
    /// The problem name (one of `hsv_problems::NAMES`).
    problem: String,
    /// Free text.
    #[serde(default)]
    #[allow(dead_code)]
    description: Option<String>,
}

/// The problem named by a problem config file, with one-line errors naming
/// the file (and line) and the allowed names.
fn problem_of_config(path: &Path) -> Result<String, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Invalid(format!("{}: cannot read: {e}", path.display())))?;
    let cfg: ProblemConfig = toml::from_str(&text).map_err(|e| {
        let line = e
            .span()
            .map(|r| text[..r.start.min(text.len())].matches('\n').count() + 1);
        CliError::Invalid(format!(
            "{}{}: {} (a problem config holds `problem = NAME`; leg configs need --leg N)",
            path.display(),
            line.map_or(String::new(), |l| format!(":{l}")),
            e.message().replace('\n', " ")
        ))
    })?;
    if hsv_problems::by_name(&cfg.problem).is_none() {
        return Err(CliError::Invalid(format!(
            "{}: field `problem` = {:?} is not a known problem; expected one of {}",
            path.display(),
            cfg.problem,
            hsv_problems::NAMES.join(", ")
        )));
    }
    Ok(cfg.problem)
}

/// Run `hsv solve`.
pub fn run(args: SolveArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if args.full {
        return run_full(&args, out);
    }
    if let Some(leg) = args.leg {
        return run_leg(leg, &args, out);
    }
    let from_config = match (&args.problem, &args.config) {
        (None, Some(path)) => Some(problem_of_config(path)?),
        _ => None,
    };
    let name = from_config
        .as_deref()
        .or(args.problem.as_deref())
        .unwrap_or_default();
    let mut observer = StopOnFlag::new(stop_flag(), |_: &IterationRecord| {});
    let run = solve_problem(name, args.output.as_deref(), &mut observer)?;
    let sol = &run.solution;
    if args.json {
        writeln!(out, "{}", run.json).map_err(io_error)?;
    } else {
        let bench = hsv_problems::by_name(name).expect("solved above");
        writeln!(out, "problem       {name}").map_err(io_error)?;
        writeln!(out, "initial guess {}", bench.guess_description()).map_err(io_error)?;
        writeln!(out, "converged     {}", sol.converged).map_err(io_error)?;
        if sol.interrupted {
            writeln!(out, "interrupted   true").map_err(io_error)?;
        }
        writeln!(out, "iterations    {}", sol.iterations).map_err(io_error)?;
        writeln!(
            out,
            "evaluations   {} f, {} Jacobians",
            sol.fevals, sol.jevals
        )
        .map_err(io_error)?;
        writeln!(out, "wall time     {:.4} s", sol.wall_s).map_err(io_error)?;
        writeln!(out, "cost          {}", sol.cost).map_err(io_error)?;
        writeln!(out, "final time    {}", bench.final_time(sol)).map_err(io_error)?;
        for (n, v) in &bench.objective(sol) {
            writeln!(out, "objective     {n} = {v}").map_err(io_error)?;
        }
        for (n, v) in bench.constraint_names().iter().zip(&sol.constraints) {
            writeln!(out, "terminal      {n} = {v:e}").map_err(io_error)?;
        }
        if !sol.switches.is_empty() {
            writeln!(out, "switch times  {:?}", sol.switches).map_err(io_error)?;
        }
        writeln!(out, "optimality    {:e}", sol.optimality).map_err(io_error)?;
        if let Some(p) = &args.output {
            writeln!(out, "output        {}", p.display()).map_err(io_error)?;
        }
    }
    if run.interrupted {
        return Err(interrupted_message(
            &format!("solve --problem {name}"),
            sol.iterations,
            args.output.as_deref(),
        ));
    }
    match run.failure {
        Some(msg) => Err(CliError::Invalid(format!(
            "solve --problem {name}: {msg}; best iterate reported"
        ))),
        None => Ok(()),
    }
}

/// `hsv solve --leg N CONFIG`: validate the config, solve (the previous leg
/// first when the config names it), print the summary.
fn run_leg(leg: u32, args: &SolveArgs, out: &mut dyn Write) -> Result<(), CliError> {
    use std::io::IsTerminal;
    let path = args
        .config
        .as_ref()
        .ok_or_else(|| CliError::Invalid(format!("solve --leg {leg}: CONFIG is required")))?;
    let cfg = LegConfig::load(path).map_err(|e| CliError::Invalid(e.to_string()))?;
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let tty = std::io::stderr().is_terminal();
    let mut observer = StopOnFlag::new(stop_flag(), |r: &IterationRecord| {
        if tty && r.iteration.is_multiple_of(10) {
            eprint!(
                "\r iter {:5}  cost {:12.3} lb  violation {:9.3e}  optimality {:9.3e}  t_f {:8.2} s  {:7.2} s   ",
                r.iteration, r.cost, r.violation, r.optimality, r.final_time, r.wall_s
            );
        }
    });
    let asked = format!("--leg {leg}");
    let result = solve_leg(
        cfg,
        Some((leg, &asked)),
        &text,
        args.output.as_deref(),
        &mut observer,
    );
    if tty {
        eprintln!();
    }
    let run = match result {
        Ok(run) => run,
        // Ctrl-C while the previous leg was being solved on the way: the leg
        // library reports it as a previous leg that did not converge
        Err(RunError::Leg(LegError::Solve { .. })) if stop_flag().load(Ordering::Relaxed) => {
            return Err(CliError::Invalid(format!(
                "interrupted: solve --leg {leg} stopped by Ctrl-C while solving the previous leg; nothing written"
            )));
        }
        Err(e) => return Err(e.into()),
    };
    if args.json {
        writeln!(out, "{}", run.json).map_err(io_error)?;
    } else {
        let mut legs: Vec<&LegSummary> = vec![];
        let mut prev = match &run.summary {
            LegOutcome::Leg(s) => s.previous.as_deref(),
            LegOutcome::Leg3(s) => s.previous.as_deref(),
        };
        while let Some(p) = prev {
            legs.insert(0, p);
            prev = p.previous.as_deref();
        }
        if let LegOutcome::Leg(s) = &run.summary {
            legs.push(s);
        }
        for s in legs {
            writeln!(out, "leg           {}", s.leg).map_err(io_error)?;
            writeln!(out, "converged     {}", s.converged).map_err(io_error)?;
            if s.solution.interrupted {
                writeln!(out, "interrupted   true").map_err(io_error)?;
            }
            writeln!(out, "iterations    {}", s.iterations).map_err(io_error)?;
            writeln!(out, "wall time     {:.3} s", s.wall_s).map_err(io_error)?;
            writeln!(out, "propellant    {:.1} lb", s.propellant_lb).map_err(io_error)?;
            writeln!(out, "cost          {:.3} lb", s.cost_lb).map_err(io_error)?;
            writeln!(out, "final time    {:.3} s", s.final_time_s).map_err(io_error)?;
            for (n, v) in &s.terminal {
                writeln!(out, "terminal      {n} = {v:.4e}").map_err(io_error)?;
            }
            if let Some(g) = s.gamma_free_end_deg {
                writeln!(
                    out,
                    "gamma bound   active: the free solve ended at {g:.3} deg, solved again on the bound"
                )
                .map_err(io_error)?;
            }
            writeln!(out, "q max         {:.3} psf", s.q_max_psf).map_err(io_error)?;
            writeln!(out, "altitude min  {:.1} ft", s.altitude_min_ft).map_err(io_error)?;
            writeln!(
                out,
                "q within 5psf {:.4} of the leg time",
                s.q_within_5psf_fraction
            )
            .map_err(io_error)?;
            for (n, v) in &s.final_state {
                writeln!(out, "final         {n} = {v}").map_err(io_error)?;
            }
            writeln!(out, "optimality    {:e}", s.optimality).map_err(io_error)?;
        }
        if let LegOutcome::Leg3(s) = &run.summary {
            print_leg3(out, s).map_err(io_error)?;
        }
        if let Some(w) = &args.output {
            writeln!(out, "output        {}", w.display()).map_err(io_error)?;
        }
    }
    if run.interrupted {
        if let LegOutcome::Leg(s) = &run.summary
            && s.leg != leg
        {
            // stopped while the previous leg was solved on the way
            return Err(CliError::Invalid(format!(
                "interrupted: solve --leg {leg} stopped by Ctrl-C while solving leg {} on the way, after {} iterations of leg {}; leg {leg} not started; leg {}'s best iterate reported{}",
                s.leg,
                s.iterations,
                s.leg,
                s.leg,
                args.output.as_ref().map_or(String::new(), |p| format!(
                    ", its history written to {}",
                    p.display()
                ))
            )));
        }
        return Err(interrupted_message(
            &format!("solve --leg {leg}"),
            run.summary.iterations(),
            args.output.as_deref(),
        ));
    }
    match run.summary.failure() {
        Some(msg) => Err(CliError::Invalid(format!(
            "solve --leg {leg}: {msg}; best iterate reported"
        ))),
        None => Ok(()),
    }
}

/// `hsv solve --full CONFIG`: the legs (legs 1-2 or 1-3, as the config's
/// `legs_config`) solved and joined, then the 9-state full trajectory
/// ([`crate::legs::full`]).
fn run_full(args: &SolveArgs, out: &mut dyn Write) -> Result<(), CliError> {
    use std::io::IsTerminal;
    let path = args
        .config
        .as_ref()
        .ok_or_else(|| CliError::Invalid("solve --full: CONFIG is required".into()))?;
    let cfg =
        crate::legs::full::FullConfig::load(path).map_err(|e| CliError::Invalid(e.to_string()))?;
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let tty = std::io::stderr().is_terminal();
    let mut observer = StopOnFlag::new(stop_flag(), |r: &IterationRecord| {
        if tty && r.iteration.is_multiple_of(10) {
            eprint!(
                "\r iter {:5}  cost {:12.3} lb  violation {:9.3e}  optimality {:9.3e}  t_f {:8.2} s  {:7.2} s   ",
                r.iteration, r.cost, r.violation, r.optimality, r.final_time, r.wall_s
            );
        }
    });
    let output = args.output.as_deref();
    let result = solve_full(cfg, &text, output, &mut observer);
    if tty {
        eprintln!();
    }
    let run = result?;
    let (sum, json) = (&run.summary, &run.json);
    if args.json {
        writeln!(out, "{json}").map_err(io_error)?;
    } else {
        let w = |out: &mut dyn Write, s: String| writeln!(out, "{s}").map_err(io_error);
        let what = if sum.target == "orbit" {
            "legs 1-3 joined, 9-state model, to orbit"
        } else {
            "legs 1-2 joined, 9-state model"
        };
        w(out, format!("full          {what}"))?;
        w(out, format!("converged     {}", sum.converged))?;
        w(out, format!("iterations    {}", sum.iterations))?;
        w(
            out,
            format!(
                "wall time     {:.3} s (legs {:.3} s)",
                sum.wall_s, sum.legs_wall_s
            ),
        )?;
        w(
            out,
            format!(
                "propellant    {:.1} lb (legs sum {:.1} lb)",
                sum.propellant_lb, sum.legs_sum_propellant_lb
            ),
        )?;
        w(out, format!("final time    {:.3} s", sum.final_time_s))?;
        if !sum.switch_times_s.is_empty() {
            w(
                out,
                format!(
                    "switch times  {:?} s (rocket ignition, air-breathing shutdown)",
                    sum.switch_times_s
                ),
            )?;
        }
        for (n, v) in &sum.terminal {
            w(out, format!("terminal      {n} = {v:.4e}"))?;
        }
        w(out, format!("q max         {:.3} psf", sum.q_max_psf))?;
        w(
            out,
            format!(
                "elevon        {:.2} to {:.2} deg",
                sum.elevon_range_deg[0], sum.elevon_range_deg[1]
            ),
        )?;
        for (n, v) in &sum.final_state {
            w(out, format!("final         {n} = {v}"))?;
        }
        w(out, format!("optimality    {:e}", sum.optimality))?;
        if let Some(p) = output {
            w(out, format!("output        {}", p.display()))?;
        }
    }
    if sum.solution.interrupted {
        return Err(interrupted_message("solve --full", sum.iterations, output));
    }
    match &sum.failure {
        Some(msg) => Err(CliError::Invalid(format!(
            "solve --full: {msg}; best iterate reported"
        ))),
        None => Ok(()),
    }
}

/// The text summary of leg 3.
fn print_leg3(out: &mut dyn Write, s: &Leg3Summary) -> std::io::Result<()> {
    writeln!(out, "leg           3")?;
    writeln!(out, "converged     {}", s.converged)?;
    if s.solution.interrupted {
        writeln!(out, "interrupted   true")?;
    }
    writeln!(out, "iterations    {}", s.iterations)?;
    writeln!(out, "wall time     {:.3} s", s.wall_s)?;
    writeln!(out, "propellant    {:.1} lb", s.propellant_lb)?;
    writeln!(out, "cost          {:.3} lb", s.cost_lb)?;
    writeln!(out, "final time    {:.3} s", s.final_time_s)?;
    writeln!(
        out,
        "switch times  rocket ignition {:.3} s, air-breathing shutdown {:.3} s",
        s.switch_times_s[0], s.switch_times_s[1]
    )?;
    for (n, v) in &s.terminal {
        writeln!(out, "terminal      {n} = {v:.4e}")?;
    }
    writeln!(
        out,
        "inertial      {:.4} ft/s (circular {:.4} ft/s)",
        s.inertial_speed_ft_s, s.circular_speed_ft_s
    )?;
    writeln!(out, "q max         {:.3} psf", s.q_max_psf)?;
    for (n, v) in &s.final_state {
        writeln!(out, "final         {n} = {v}")?;
    }
    writeln!(out, "optimality    {:e}", s.optimality)?;
    Ok(())
}
