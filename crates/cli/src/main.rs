//! `hsv`: the thin command-line front over the [`hsv_cli`] application library.
//!
//! Every subcommand parses its arguments with clap, calls the library, and
//! turns any error into one line on stderr and a non-zero exit status.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// hsv: constrained near-fuel-optimal trajectories for air-breathing hypersonic vehicles.
#[derive(Parser, Debug)]
#[command(name = "hsv", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Inspect and evaluate N-D cubic Hermite tables.
    #[command(subcommand)]
    Table(hsv_cli::commands::table::TableCommand),
    /// Atmosphere properties as CSV (US76, the seed's 1-km table, or the C2 smooth model).
    Atmosphere(hsv_cli::commands::atmosphere::AtmosphereArgs),
    /// Check and evaluate the 7- and 9-state vehicle models.
    #[command(subcommand)]
    Model(hsv_cli::commands::model::ModelCommand),
    /// Solve an optimal control problem with the steepest-descent TPBVP solver.
    Solve(hsv_cli::commands::solve::SolveArgs),
    /// Draw a history file (hsv solve -o OUT.mcap) as PNG figures against time and Mach.
    Plot(hsv_cli::commands::plot::PlotArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let mut out = std::io::stdout().lock();
    let result = match cli.command {
        Command::Table(cmd) => hsv_cli::commands::table::run(cmd, &mut out),
        Command::Solve(args) => hsv_cli::commands::solve::run(args, &mut out),
        Command::Plot(args) => hsv_cli::commands::plot::run(args, &mut out),
        Command::Atmosphere(args) => hsv_cli::commands::atmosphere::run(args, &mut out),
        Command::Model(cmd) => hsv_cli::commands::model::run(cmd, &mut out),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hsv: error: {e}");
            ExitCode::FAILURE
        }
    }
}
