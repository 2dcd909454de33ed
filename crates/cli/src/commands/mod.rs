//! One module per `hsv` subcommand. Each exposes a clap argument type and a
//! `run(args, out)` function that writes its result to `out` and returns a
//! typed [`crate::CliError`].

pub mod atmosphere;
pub mod model;
pub mod plot;
pub mod report;
pub mod solve;
pub mod study;
pub mod table;
