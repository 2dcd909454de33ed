//! `hsv solve`: run the steepest-descent TPBVP solver.
//!
//! * `hsv solve --problem NAME [--json]` solves one of the benchmark
//!   problems of `hsv-problems` from its documented default guess;
//! * `hsv solve --leg N CONFIG` (ascent legs) is reserved for the leg
//!   issues and is rejected for now.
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
    /// Ascent leg number (reserved: needs the leg configuration support).
    #[arg(long, value_name = "N", requires = "config")]
    pub leg: Option<u32>,
    /// Leg configuration file (with --leg).
    #[arg(value_name = "CONFIG")]
    pub config: Option<PathBuf>,
    /// Print one JSON object instead of a text summary.
    #[arg(long)]
    pub json: bool,
}

fn solve_error(name: &str, e: impl std::fmt::Display) -> CliError {
    CliError::Invalid(format!("solve --problem {name}: {e}"))
}

/// Run `hsv solve`.
pub fn run(args: SolveArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if let Some(leg) = args.leg {
        return Err(CliError::Invalid(format!(
            "solve --leg {leg}: ascent-leg solves are not available yet; use --problem NAME"
        )));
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
