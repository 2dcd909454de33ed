//! # hsv-problems: benchmark optimal-control problems with known optima
//!
//! Each problem implements [`hsv_tpbvp::Problem`] and [`Benchmark`] (its
//! documented default initial guess, default solver options and objective
//! report). The same definitions serve the tests, the benches and
//! `hsv solve --problem NAME`. Exact statements: `data/benchmarks/README.md`.
//!
//! | name | optimum | free final time via |
//! | --- | --- | --- |
//! | `brachistochrone` | t_f = 1.8016031 s | cutoff x = 10 m |
//! | `zermelo` | t_f = 5.26493205 | time scaling, t_f a parameter of x0 |
//! | `orbit-raising` | r_f = 1.5252777 | fixed t_f = 3.32 (cutoff on t) |
//! | `bryson-denham` | J = 4 (state inequality x <= 1/9, multipliers) | fixed t_f = 1 |
//! | `bryson-denham-penalty` | as above (growing penalty only) | fixed t_f = 1 |
//! | `double-integrator-switch` | t_s = 0.3819660, 2.6180340 | fixed t_f = 3 |
//! | `min-time-climb` | t_f ~= 324.0 s | time scaling, t_f a parameter of x0 |
//! | `shuttle-reentry` | latitude 34.1412 deg, t_f 2008.59 s | cutoff v = 2,500 ft/s |
//! | `shuttle-reentry-heating` | latitude 30.6255 deg, t_f 2198.67 s | cutoff v = 2,500 ft/s |
//! | `shuttle-reentry-heating-penalty` | as above (penalty treatment) | cutoff v = 2,500 ft/s |
//!
//! Units: as each problem's statement (SI for the brachistochrone and the
//! climb, US customary (ft, s, slug) for the shuttle, canonical units for the others).

#![allow(clippy::needless_range_loop)]

use hsv_tpbvp::{Guess, Problem, Solution, SolverOptions};

pub mod brachistochrone;
pub mod bryson_denham;
pub mod double_integrator;
pub mod min_time_climb;
pub mod orbit_raising;
pub mod shuttle_reentry;
pub mod shuttle_shooting;
pub mod zermelo;

pub use brachistochrone::Brachistochrone;
pub use bryson_denham::BrysonDenham;
pub use double_integrator::DoubleIntegratorSwitch;
pub use min_time_climb::MinTimeClimb;
pub use orbit_raising::OrbitRaising;
pub use shuttle_reentry::ShuttleReentry;
pub use zermelo::Zermelo;

/// A benchmark: a problem with a documented default guess and a report.
pub trait Benchmark: Problem {
    /// CLI name.
    fn name(&self) -> &'static str;
    /// The documented default (poor but integrable) initial guess.
    fn default_guess(&self) -> Guess;
    /// One sentence describing the default guess.
    fn guess_description(&self) -> &'static str;
    /// Default solver options for this problem.
    fn default_options(&self) -> SolverOptions;
    /// The objective(s) in physical terms, e.g. `("t_f_s", 1.8016)`.
    fn objective(&self, sol: &Solution) -> Vec<(&'static str, f64)>;
    /// The physical final time of a solution (differs from the cutoff time
    /// for time-scaled problems).
    fn final_time(&self, sol: &Solution) -> f64 {
        sol.final_time
    }
}

/// Names accepted by [`by_name`].
pub const NAMES: &[&str] = &[
    "brachistochrone",
    "zermelo",
    "orbit-raising",
    "double-integrator-switch",
    "bryson-denham",
    "bryson-denham-penalty",
    "min-time-climb",
    "shuttle-reentry",
    "shuttle-reentry-heating",
    "shuttle-reentry-heating-penalty",
];

/// The benchmark called `name`, if any.
pub fn by_name(name: &str) -> Option<Box<dyn Benchmark>> {
    match name {
        "brachistochrone" => Some(Box::new(Brachistochrone::default())),
        "zermelo" => Some(Box::new(Zermelo::default())),
        "orbit-raising" => Some(Box::new(OrbitRaising::default())),
        "double-integrator-switch" => Some(Box::new(DoubleIntegratorSwitch)),
        "bryson-denham" => Some(Box::new(BrysonDenham::default())),
        "bryson-denham-penalty" => Some(Box::new(BrysonDenham {
            multipliers: false,
            ..BrysonDenham::default()
        })),
        // the embedded data set is tested; a load failure is a build defect
        "min-time-climb" => Some(Box::new(
            MinTimeClimb::dymos().expect("embedded min-time-climb data"),
        )),
        "shuttle-reentry" => Some(Box::new(
            ShuttleReentry::betts().expect("embedded shuttle data"),
        )),
        "shuttle-reentry-heating" => Some(Box::new(
            ShuttleReentry::betts_heating_limited().expect("embedded shuttle data"),
        )),
        "shuttle-reentry-heating-penalty" => Some(Box::new(
            ShuttleReentry::betts_heating_penalty().expect("embedded shuttle data"),
        )),
        _ => None,
    }
}
