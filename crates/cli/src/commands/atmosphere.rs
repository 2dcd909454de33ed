//! `hsv atmosphere [--model us76|table1km|smooth] [--units si|us] ALT...`: atmosphere
//! properties as CSV at geometric altitudes given in the chosen units.

use crate::CliError;
use crate::output::fmt_f64;
use clap::{Args, ValueEnum};
use hsv_dynamics::atmosphere::{Atmosphere, AtmosphereKind};
use hsv_dynamics::units::UnitSystem;
use std::io::Write;

/// Atmosphere model (command-line spelling of [`AtmosphereKind`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum ModelArg {
    /// Exact U.S. Standard Atmosphere 1976.
    Us76,
    /// The seed's 1-km table with exponential fits.
    Table1km,
    /// C2 smooth spline (default for optimization).
    #[default]
    Smooth,
}

/// Unit system of input and output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum UnitsArg {
    /// m, K, Pa, kg/m^3, m/s.
    Si,
    /// ft, R, psf, slug/ft^3, ft/s.
    #[default]
    Us,
}

/// Arguments of `hsv atmosphere`.
#[derive(Debug, Args)]
pub struct AtmosphereArgs {
    /// Atmosphere model.
    #[arg(long, value_enum, default_value_t = ModelArg::Smooth)]
    pub model: ModelArg,
    /// Units of the altitudes and of the output.
    #[arg(long, value_enum, default_value_t = UnitsArg::Us)]
    pub units: UnitsArg,
    /// Geometric altitudes (in the chosen length unit).
    #[arg(required = true, allow_negative_numbers = true)]
    pub altitudes: Vec<f64>,
}

/// Run `hsv atmosphere`.
pub fn run(args: AtmosphereArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let kind = match args.model {
        ModelArg::Us76 => AtmosphereKind::Us76,
        ModelArg::Table1km => AtmosphereKind::Table1km,
        ModelArg::Smooth => AtmosphereKind::Smooth,
    };
    let units = match args.units {
        UnitsArg::Si => UnitSystem::Si,
        UnitsArg::Us => UnitSystem::Us,
    };
    let atm = Atmosphere::new(kind);
    let io = |e| CliError::Io {
        path: "<stdout>".into(),
        source: e,
    };
    let header = match units {
        UnitSystem::Si => {
            "altitude_m,temperature_K,pressure_Pa,density_kg_m3,speed_of_sound_m_s,drho_dh_kg_m4,d2rho_dh2_kg_m5,da_dh_1_s,out_of_range"
        }
        UnitSystem::Us => {
            "altitude_ft,temperature_R,pressure_psf,density_slug_ft3,speed_of_sound_ft_s,drho_dh_slug_ft4,d2rho_dh2_slug_ft5,da_dh_1_s,out_of_range"
        }
    };
    writeln!(out, "{header}").map_err(io)?;
    for &h in &args.altitudes {
        if !h.is_finite() {
            return Err(CliError::Invalid(format!(
                "altitude {h} is not a finite number"
            )));
        }
        let s = atm.eval(units.length_to_ft(h));
        let q = s.in_units(units);
        let row = [h, q[0], q[1], q[2], q[3], q[4], q[5], q[6]];
        let cells: Vec<String> = row.iter().map(|&v| fmt_f64(v)).collect();
        writeln!(out, "{},{}", cells.join(","), s.out_of_range).map_err(io)?;
    }
    Ok(())
}
