//! The hsv application layer.
//!
//! Data flows one way through this crate, and its module layout follows it:
//! config -> vehicle model (tables) -> dynamics -> problem -> solver ->
//! history -> MCAP/plots. The `hsv` binary (`src/main.rs`) and the Python
//! wheel (`crates/py`) are thin fronts over this library; neither
//! re-implements anything that lives here.

pub mod commands;
pub mod config;
pub mod error;
pub mod histories;
pub mod legs;
pub mod output;
pub mod report;
pub mod study;

pub use error::CliError;
