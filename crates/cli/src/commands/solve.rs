//! `hsv solve`: run the steepest-descent TPBVP solver.
//!
//! * `hsv solve --problem NAME [--json]` solves one of the benchmark
//!   problems of `hsv-problems` from its documented default guess;
//! * `hsv solve --leg N CONFIG [--json]` solves ascent leg 1 or 2 from a
//!   leg configuration ([`crate::config`], [`crate::legs`]); with `--json`
//!   the object holds `converged`, `iterations`, `wall_s`, `leg`,
//!   `propellant_lb`, `final_time_s`, `final_state` (named, units in the
//!   names), `terminal`, `q_max_psf`, `q_within_5psf_fraction`,
//!   `switch_times_s`, `output` and more (see docs/LEGS.md).
//!
//! With `--json` one JSON object is printed: `converged`, `iterations`,
//! `wall_s`, `cost`, `final_time_s`, `terminal` (constraint name -> value),
//! `switch_times_s`, `optimality`, `objective` (name -> value).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use serde_json::{Map, Value, json};

use crate::CliError;

/// Arguments of `hsv solve`.
#[derive(Args, Debug, Clone)]
pub struct SolveArgs {
    /// Benchmark problem: brachistochrone, zermelo, orbit-raising,
    /// double-integrator-switch, min-time-climb.
    #[arg(
        long,
        value_name = "NAME",
        conflicts_with = "leg",
        required_unless_present = "leg"
    )]
    pub problem: Option<String>,
    /// Ascent leg number (1: takeoff to Q = Q_D; 2: constant Q), with CONFIG.
    #[arg(long, value_name = "N", requires = "config")]
    pub leg: Option<u32>,
    /// Leg configuration file (with --leg).
    #[arg(value_name = "CONFIG")]
    pub config: Option<PathBuf>,
    /// Print one JSON object instead of a text summary.
    #[arg(long)]
    pub json: bool,
    /// Write the history (trajectory, controls, costates, iterations, summary) to this MCAP file.
    #[arg(short = 'o', long = "output", value_name = "OUT.mcap")]
    pub output: Option<PathBuf>,
}

fn solve_error(name: &str, e: impl std::fmt::Display) -> CliError {
    CliError::Invalid(format!("solve --problem {name}: {e}"))
}

/// Run `hsv solve`.
pub fn run(args: SolveArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if let Some(leg) = args.leg {
        return run_leg(leg, &args, out);
    }
    let name = args.problem.as_deref().unwrap_or_default();
    let bench = hsv_problems::by_name(name).ok_or_else(|| {
        CliError::Invalid(format!(
            "solve --problem {name}: unknown problem; expected one of {}",
            hsv_problems::NAMES.join(", ")
        ))
    })?;
    // a step-control failure still carries the best iterate: report it
    // (converged = false) and then fail with the one-line error
    let (sol, failure) = match hsv_tpbvp::solve(
        bench.as_ref(),
        bench.default_guess(),
        &bench.default_options(),
        &mut (),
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
                "step control failed at iteration {iteration} after {rejections} rejected steps ({cause}); best iterate reported"
            )),
        ),
        Err(e) => return Err(solve_error(name, e)),
    };
    if let Some(path) = &args.output {
        crate::histories::benchmarks::write_benchmark_mcap(bench.as_ref(), &sol, path)?;
    }
    let final_time = bench.final_time(&sol);
    let names = bench.constraint_names();
    let objective = bench.objective(&sol);
    let io = |e: std::io::Error| CliError::Io {
        path: "<stdout>".into(),
        source: e,
    };
    if args.json {
        let mut terminal = Map::new();
        for (n, v) in names.iter().zip(&sol.constraints) {
            terminal.insert(n.clone(), json!(v));
        }
        let mut obj = Map::new();
        for (n, v) in &objective {
            obj.insert((*n).to_string(), json!(v));
        }
        let v = json!({
            "problem": name,
            "converged": sol.converged,
            "iterations": sol.iterations,
            "wall_s": sol.wall_s,
            "cost": sol.cost,
            "final_time_s": final_time,
            "terminal": Value::Object(terminal),
            "switch_times_s": sol.switches,
            "optimality": sol.optimality,
            "objective": Value::Object(obj),
        });
        writeln!(out, "{v}").map_err(io)?;
    } else {
        writeln!(out, "problem       {name}").map_err(io)?;
        writeln!(out, "initial guess {}", bench.guess_description()).map_err(io)?;
        writeln!(out, "converged     {}", sol.converged).map_err(io)?;
        writeln!(out, "iterations    {}", sol.iterations).map_err(io)?;
        writeln!(
            out,
            "evaluations   {} f, {} Jacobians",
            sol.fevals, sol.jevals
        )
        .map_err(io)?;
        writeln!(out, "wall time     {:.4} s", sol.wall_s).map_err(io)?;
        writeln!(out, "cost          {}", sol.cost).map_err(io)?;
        writeln!(out, "final time    {final_time}").map_err(io)?;
        for (n, v) in &objective {
            writeln!(out, "objective     {n} = {v}").map_err(io)?;
        }
        for (n, v) in names.iter().zip(&sol.constraints) {
            writeln!(out, "terminal      {n} = {v:e}").map_err(io)?;
        }
        if !sol.switches.is_empty() {
            writeln!(out, "switch times  {:?}", sol.switches).map_err(io)?;
        }
        writeln!(out, "optimality    {:e}", sol.optimality).map_err(io)?;
    }
    match failure {
        Some(msg) => Err(solve_error(name, msg)),
        None => Ok(()),
    }
}

fn leg_json(s: &crate::legs::LegSummary, output: Option<&str>) -> Value {
    let mut fs = Map::new();
    for (n, v) in &s.final_state {
        fs.insert((*n).to_string(), json!(v));
    }
    let mut terminal = Map::new();
    for (n, v) in &s.terminal {
        terminal.insert(n.clone(), json!(v));
    }
    json!({
        "leg": s.leg,
        "converged": s.converged,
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
        "output": output,
    })
}

/// `hsv solve --leg N CONFIG`: validate the config, solve (the previous leg
/// first when the config names it), print the summary.
fn run_leg(leg: u32, args: &SolveArgs, out: &mut dyn Write) -> Result<(), CliError> {
    use std::io::IsTerminal;
    let path = args
        .config
        .as_ref()
        .ok_or_else(|| CliError::Invalid(format!("solve --leg {leg}: CONFIG is required")))?;
    let cfg = crate::config::LegConfig::load(path).map_err(|e| CliError::Invalid(e.to_string()))?;
    if cfg.leg != leg {
        return Err(CliError::Invalid(format!(
            "{}: field `leg` = {} but --leg {leg} was asked for",
            cfg.file, cfg.leg
        )));
    }
    let tty = std::io::stderr().is_terminal();
    let mut progress = crate::legs::Progress(|r: &hsv_tpbvp::IterationRecord| {
        if tty && r.iteration.is_multiple_of(10) {
            eprint!(
                "\r iter {:5}  cost {:12.3} lb  violation {:9.3e}  optimality {:9.3e}  t_f {:8.2} s  {:7.2} s   ",
                r.iteration, r.cost, r.violation, r.optimality, r.final_time, r.wall_s
            );
        }
    });
    let (setup, sum) = crate::legs::solve_config_with_setup(cfg, &mut progress)
        .map_err(|e| CliError::Invalid(e.to_string()))?;
    if tty {
        eprintln!();
    }
    let mut written = None;
    if let Some(out_path) = &args.output {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        let h = crate::legs::history(&setup.problem, &sum, &text)
            .map_err(|e| CliError::Invalid(format!("{}: {e}", out_path.display())))?;
        crate::histories::write_mcap(out_path, &h)
            .map_err(|e| CliError::Invalid(format!("{}: {e}", out_path.display())))?;
        written = Some(out_path.display().to_string());
    }
    let io = |e: std::io::Error| CliError::Io {
        path: "<stdout>".into(),
        source: e,
    };
    if args.json {
        let mut v = leg_json(&sum, written.as_deref());
        if let Some(prev) = &sum.previous {
            v["previous_leg"] = leg_json(prev, None);
        }
        writeln!(out, "{v}").map_err(io)?;
    } else {
        let mut legs = vec![];
        if let Some(p) = &sum.previous {
            legs.push(p.as_ref());
        }
        legs.push(&sum);
        for s in legs {
            writeln!(out, "leg           {}", s.leg).map_err(io)?;
            writeln!(out, "converged     {}", s.converged).map_err(io)?;
            writeln!(out, "iterations    {}", s.iterations).map_err(io)?;
            writeln!(out, "wall time     {:.3} s", s.wall_s).map_err(io)?;
            writeln!(out, "propellant    {:.1} lb", s.propellant_lb).map_err(io)?;
            writeln!(out, "cost          {:.3} lb", s.cost_lb).map_err(io)?;
            writeln!(out, "final time    {:.3} s", s.final_time_s).map_err(io)?;
            for (n, v) in &s.terminal {
                writeln!(out, "terminal      {n} = {v:.4e}").map_err(io)?;
            }
            writeln!(out, "q max         {:.3} psf", s.q_max_psf).map_err(io)?;
            writeln!(out, "altitude min  {:.1} ft", s.altitude_min_ft).map_err(io)?;
            writeln!(
                out,
                "q within 5psf {:.4} of the leg time",
                s.q_within_5psf_fraction
            )
            .map_err(io)?;
            for (n, v) in &s.final_state {
                writeln!(out, "final         {n} = {v}").map_err(io)?;
            }
            writeln!(out, "optimality    {:e}", s.optimality).map_err(io)?;
        }
        if let Some(w) = &written {
            writeln!(out, "output        {w}").map_err(io)?;
        }
    }
    match &sum.failure {
        Some(msg) => Err(CliError::Invalid(format!(
            "solve --leg {leg}: {msg}; best iterate reported"
        ))),
        None => Ok(()),
    }
}
