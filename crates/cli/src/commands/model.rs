//! `hsv model check VEHICLE.toml [--samples N] [--json]`: Jacobian checks of the 7- and
//! 9-state models against num-dual and central differences at seeded random points;
//! `hsv model eval VEHICLE.toml --state ... --control ...`: f and derived quantities of the
//! 7-state model.

use crate::CliError;
use crate::output::fmt_f64;
use clap::{Args, Subcommand};
use hsv_dynamics::check::{CheckReport, check_model7, check_model9};
use hsv_dynamics::derived::derived7;
use hsv_dynamics::model7::{Control7, Model7, ModelOptions, State7};
use hsv_dynamics::model9::Model9;
use hsv_dynamics::vehicle::Vehicle;
use hsv_dynamics::{Engines, EvalContext};
use std::io::Write;
use std::path::{Path, PathBuf};

/// `hsv model` subcommands.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Check f_x, f_u (and the trim and dQ/dt derivatives) against num-dual and finite differences.
    Check(CheckArgs),
    /// Evaluate f and derived quantities of the 7-state model at one state and control.
    Eval(EvalArgs),
}

/// Arguments of `hsv model check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Vehicle file (`vehicle.toml`).
    pub vehicle: PathBuf,
    /// Random samples per model.
    #[arg(long, default_value_t = 1000)]
    pub samples: usize,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `hsv model eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Vehicle file (`vehicle.toml`).
    pub vehicle: PathBuf,
    /// State r_ft,lon_rad,lat_rad,v1_ft_s,v2_ft_s,v3_ft_s,m_slug (comma separated).
    #[arg(long, allow_hyphen_values = true)]
    pub state: String,
    /// Control u_a,u_R,alpha_rad (comma separated).
    #[arg(long, allow_hyphen_values = true)]
    pub control: String,
    /// Rocket on (leg 3).
    #[arg(long)]
    pub rocket: bool,
}

fn load(path: &Path) -> Result<Vehicle, CliError> {
    Vehicle::load(path).map_err(|e| CliError::Invalid(e.to_string()))
}

fn parse_list(s: &str, n: usize, what: &str) -> Result<Vec<f64>, CliError> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|t| t.trim().parse::<f64>()).collect();
    let v = v.map_err(|e| CliError::Invalid(format!("--{what}: {e} in '{s}'")))?;
    if v.len() != n || v.iter().any(|x| !x.is_finite()) {
        return Err(CliError::Invalid(format!(
            "--{what}: expected {n} finite comma-separated numbers, got '{s}'"
        )));
    }
    Ok(v)
}

/// Run `hsv model ...`.
pub fn run(cmd: ModelCommand, out: &mut dyn Write) -> Result<(), CliError> {
    let io = |e| CliError::Io {
        path: "<stdout>".into(),
        source: e,
    };
    match cmd {
        ModelCommand::Check(a) => {
            let v = load(&a.vehicle)?;
            let opts = ModelOptions {
                engines: Engines {
                    airbreathing: true,
                    rocket: true,
                },
                ..ModelOptions::default()
            };
            let r7 = check_model7(&Model7::new(&v, opts), a.samples, a.seed);
            let r9 = check_model9(&Model9::new(&v, opts), a.samples, a.seed + 1);
            if a.json {
                let j = serde_json::json!({ "vehicle": a.vehicle.display().to_string(), "model7": r7, "model9": r9 });
                writeln!(out, "{j}").map_err(io)?;
            } else {
                // The 9-state model has no trim and no dQ/dt check: print only what was checked.
                let p = |out: &mut dyn Write,
                         name: &str,
                         r: &CheckReport,
                         trimmed: bool|
                 -> std::io::Result<()> {
                    writeln!(
                        out,
                        "{name}: {} samples ({} without trim in the limits, {} fd-skipped, {} above 1e-6 vs finite differences)",
                        r.samples, r.no_trim, r.fd_skipped, r.fd_above_1e6
                    )?;
                    let rows = [
                        ("jacobian vs num-dual", r.jac_vs_dual),
                        ("jacobian vs central differences", r.jac_vs_fd),
                        ("trim derivative vs num-dual", r.trim_vs_dual),
                        ("trim derivative vs central differences", r.trim_vs_fd),
                        ("dQ/dt gradient vs num-dual", r.qdot_vs_dual),
                        ("dQ/dt gradient vs central differences", r.qdot_vs_fd),
                    ];
                    for (what, w) in rows.iter().take(if trimmed { 6 } else { 2 }) {
                        writeln!(
                            out,
                            "  {what:40} worst {:.3e} (sample {}, row {}, col {})",
                            w.error, w.sample, w.row, w.col
                        )?;
                    }
                    Ok(())
                };
                p(out, "7-state", &r7, true).map_err(io)?;
                p(out, "9-state", &r9, false).map_err(io)?;
            }
        }
        ModelCommand::Eval(a) => {
            let v = load(&a.vehicle)?;
            let xs = parse_list(&a.state, 7, "state")?;
            let us = parse_list(&a.control, 3, "control")?;
            let opts = ModelOptions {
                engines: Engines {
                    airbreathing: true,
                    rocket: a.rocket,
                },
                ..ModelOptions::default()
            };
            let m = Model7::new(&v, opts);
            let x = State7::from_column_slice(&xs);
            let u = Control7::from_column_slice(&us);
            let mut ctx = EvalContext::new();
            let e = m.eval(&x, &u, &mut ctx);
            let d = derived7(&m, &x, &u, &mut ctx);
            let names = [
                "r_dot_ft_s",
                "lon_dot_rad_s",
                "lat_dot_rad_s",
                "v1_dot_ft_s2",
                "v2_dot_ft_s2",
                "v3_dot_ft_s2",
                "m_dot_slug_s",
            ];
            for (n, val) in names.iter().zip(e.f.iter()) {
                writeln!(out, "{n},{}", fmt_f64(*val)).map_err(io)?;
            }
            let rows = [
                ("altitude_ft", d.altitude_ft),
                ("mach", d.mach),
                ("q_psf", d.q_psf),
                ("qdot_psf_s", d.qdot_psf_s),
                ("alpha_rad", d.alpha_rad),
                ("gamma_rad", d.gamma_rad),
                ("psi_rad", d.psi_rad),
                ("gamma_dot_rad_s", d.gamma_dot_rad_s),
                ("accel_relative_ft_s2", d.accel_relative_ft_s2),
                ("accel_inertial_ft_s2", d.accel_inertial_ft_s2),
                ("lift_lbf", d.lift_lbf),
                ("drag_lbf", d.drag_lbf),
                ("thrust_lbf", d.thrust_lbf),
                ("isp_s", d.isp_s),
                ("mass_flow_slug_s", d.mass_flow_slug_s),
                ("phi_a", d.phi_a),
                ("phi_r", d.phi_r),
                ("delta_e_rad", d.delta_e_rad),
                ("inertial_speed_ft_s", d.inertial_speed_ft_s),
                ("orbital_energy_ft2_s2", d.orbital_energy_ft2_s2),
            ];
            for (n, val) in rows {
                writeln!(out, "{n},{}", fmt_f64(val)).map_err(io)?;
            }
            if let Some(t) = ctx.trim.last_no_trim {
                writeln!(out, "# no elevon trim inside the limits at Mach {:.3}, alpha {:.3} rad: delta_e held at {:.4} rad, moment residual {:.3e}", t.mach, t.alpha_rad, t.delta_e_rad, t.residual).map_err(io)?;
            }
            for entry in ctx.log.entries() {
                writeln!(out, "# out of range: {entry}").map_err(io)?;
            }
        }
    }
    Ok(())
}
