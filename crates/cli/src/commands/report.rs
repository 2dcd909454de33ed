//! `hsv report OUT.mcap [--json]`: the G&C report of a history file
//! ([`crate::report::GncReport`]; what each figure means: `docs/REPORT.md`).
//!
//! The vehicle's limits and tables come from `--vehicle FILE` or, by
//! default, the embedded winged-cone (`data/winged-cone/vehicle.toml`), the
//! vehicle the shipped leg configs fly. `hsv solve -o` also stores the
//! report, made with the vehicle the solve used, in the file's summary
//! (`extra.gnc_report`), for the legs and for the 9-state full trajectory
//! (`hsv solve --full CFG -o full.mcap`; `hsv report full.mcap` reads it the
//! same way: flown elevon and its command against the limits, pitch rate and
//! pitch acceleration from their channels).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use hsv_dynamics::vehicle::Vehicle;

use crate::CliError;
use crate::histories::read_mcap;
use crate::report::{GncReport, ReportOptions};

/// Arguments of `hsv report`.
#[derive(Args, Debug, Clone)]
pub struct ReportArgs {
    /// History file written by `hsv solve ... -o OUT.mcap`.
    #[arg(value_name = "OUT.mcap")]
    pub input: PathBuf,
    /// Print the report as one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Vehicle file whose limits and tables to use (default: the embedded winged-cone).
    #[arg(long, value_name = "vehicle.toml")]
    pub vehicle: Option<PathBuf>,
    /// Elevon authority below which a Mach range is reported, deg (0 to 90).
    #[arg(long, default_value_t = ReportOptions::default().authority_threshold_deg)]
    pub authority_threshold_deg: f64,
    /// Kink score threshold: slope change over its local background (2 to 1e6).
    #[arg(long, default_value_t = ReportOptions::default().kink_factor)]
    pub kink_factor: f64,
    /// Largest Mach distance from a kink to a table breakpoint that traces it (0 to 5).
    #[arg(long, default_value_t = ReportOptions::default().mach_tolerance)]
    pub mach_tolerance: f64,
    /// Rows of the elevon trim history (2 to 1000).
    #[arg(long, default_value_t = ReportOptions::default().trim_rows)]
    pub trim_rows: usize,
}

/// Run `hsv report`.
pub fn run(args: ReportArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let opts = ReportOptions {
        authority_threshold_deg: args.authority_threshold_deg,
        kink_factor: args.kink_factor,
        mach_tolerance: args.mach_tolerance,
        trim_rows: args.trim_rows,
        ..ReportOptions::default()
    };
    let fail = |e: &dyn std::fmt::Display| CliError::Invalid(e.to_string().replace('\n', " "));
    opts.validate().map_err(|e| fail(&e))?;
    let vehicle = match &args.vehicle {
        None => Vehicle::winged_cone(),
        Some(p) => Vehicle::load(p).map_err(|e| fail(&e))?,
    };
    let h = read_mcap(&args.input)?;
    let report = GncReport::from_history_with(&h, &vehicle, &opts)
        .map_err(|e| fail(&format!("{}: {e}", args.input.display())))?;
    let io = |e: std::io::Error| CliError::Io {
        path: "<stdout>".into(),
        source: e,
    };
    if args.json {
        let text = serde_json::to_string(&report).map_err(|e| fail(&e))?;
        writeln!(out, "{text}").map_err(io)?;
    } else {
        write!(out, "{report}").map_err(io)?;
    }
    Ok(())
}
