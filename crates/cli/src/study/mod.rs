//! Robustness studies on a solved nominal trajectory (seed Sections IV.B.3 and V.C.2.e):
//! dispersions declared in a `[study]` file ([`config`]), drawn per sample from (study seed,
//! sample index) alone ([`dispersion`]), flown open loop in parallel ([`replay`], rayon; the
//! results are bit-identical whatever the thread count), and summarised ([`output`]: per-sample
//! CSV, aggregate statistics and worst cases as JSON).
//!
//! Implemented: the open-loop mode on legs 1 and 2 (the shipped example is leg 2). Not
//! implemented: neighboring-optimal closed loop, re-optimization, parameter sweeps,
//! distributed executors (docs/ROBUSTNESS.md).
//!
//! ```no_run
//! use hsv_cli::study::{self, config::StudyConfig};
//! let cfg = StudyConfig::load("data/cases/leg2-study.toml".as_ref()).unwrap();
//! let nominal = study::Nominal::solve_for(&cfg).unwrap();
//! let records = study::run_samples(&nominal, &cfg.study, 0..cfg.study.samples as u64, 0).unwrap();
//! let stats = study::output::summarize(&nominal, &records, cfg.study.worst_cases);
//! println!("{}", stats.statistics["propellant_lb"].mean);
//! ```

pub mod config;
pub mod dispersion;
pub mod output;
pub mod replay;

use std::ops::Range;

use hsv_tpbvp::{ControlHistory, Method, Sweep};
use rayon::prelude::*;
use thiserror::Error;

use crate::config::{ConfigError, LegConfig};
use crate::legs::{self, LegError};
use dispersion::Sample;
use replay::{LegTemplate, Outcome};

/// Errors of a study.
#[derive(Debug, Error)]
pub enum StudyError {
    /// The study file or the leg file is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The nominal leg could not be set up or solved.
    #[error(transparent)]
    Leg(#[from] LegError),
    /// The nominal leg is not one the study supports, or its replay failed.
    #[error("{file}: nominal: {message}")]
    Nominal {
        /// Leg file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The thread pool could not be built.
    #[error("study thread pool: {0}")]
    ThreadPool(String),
}

/// The solved nominal leg: its problem's parameters, the control history to replay, the
/// integrator, and the nominal's own replayed figures.
#[derive(Debug, Clone)]
pub struct Nominal {
    /// The leg problem's parameters.
    pub template: LegTemplate,
    /// The solver's control history.
    pub controls: ControlHistory,
    /// The leg's integrator and step.
    pub method: Method,
    /// The nominal trajectory flown by the same forward integration.
    pub outcome: Outcome,
    /// The nominal solve converged.
    pub converged: bool,
    /// Wall time of the nominal solve \[s\] (0 when given a solution).
    pub solve_wall_s: f64,
    /// Leg file.
    pub file: String,
}

impl Nominal {
    /// Solve the study's nominal leg (its `leg_config`, relative to the study file).
    pub fn solve_for(cfg: &config::StudyConfig) -> Result<Nominal, StudyError> {
        let leg = LegConfig::load(&cfg.leg_config_path())?;
        Self::solve(leg)
    }

    /// Solve the leg `cfg` (legs 1 and 2; the previous leg first when named) and fly its
    /// solution once.
    pub fn solve(cfg: LegConfig) -> Result<Nominal, StudyError> {
        let file = cfg.file.clone();
        if !(cfg.leg == 1 || cfg.leg == 2) {
            return Err(StudyError::Nominal {
                file,
                message: format!("leg {} is not supported by studies (legs 1 and 2)", cfg.leg),
            });
        }
        let (setup, summary) = legs::solve_config_with_setup(cfg, &mut ())?;
        Self::from_solution(
            &setup.problem,
            summary.solution.controls.clone(),
            setup.options.method,
            summary.converged,
            summary.wall_s,
            file,
        )
    }

    /// A nominal from a leg problem and a control history.
    pub fn from_solution(
        p: &legs::LegProblem,
        controls: ControlHistory,
        method: Method,
        converged: bool,
        solve_wall_s: f64,
        file: String,
    ) -> Result<Nominal, StudyError> {
        let template = LegTemplate::of(p);
        let leg = template.build();
        let mut sweep = Sweep::new(&leg);
        let outcome = replay::fly_nominal(&leg, &controls, method, &mut sweep).map_err(|m| {
            StudyError::Nominal {
                file: file.clone(),
                message: m,
            }
        })?;
        Ok(Nominal {
            template,
            controls,
            method,
            outcome,
            converged,
            solve_wall_s,
            file,
        })
    }
}

/// One sample's dispersions (their constant parts) and its result.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleRecord {
    /// Sample index.
    pub index: u64,
    /// Constant parts of the dispersions (see [`output::DISPERSION_COLUMNS`]).
    pub dispersion: [f64; 13],
    /// The flown figures, or the integration error.
    pub outcome: Result<Outcome, String>,
}

fn constants(s: &Sample) -> [f64; 13] {
    let v = &s.vehicle;
    [
        v.cl.relative.constant,
        v.cl.additive.constant,
        v.cd.relative.constant,
        v.cd.additive.constant,
        v.cm.relative.constant,
        v.cm.additive.constant,
        v.ct_relative.constant,
        v.isp_relative.constant,
        s.density.constant,
        s.altitude_ft,
        s.speed_ft_s,
        s.flight_path_rad.to_degrees(),
        s.mass_lb,
    ]
}

/// Fly the samples `indices` of the study `s` on `threads` worker threads (0: rayon's
/// default). Each sample depends on (seed, index) only; the records come back in index order,
/// bit-identical whatever the thread count.
pub fn run_samples(
    nominal: &Nominal,
    s: &config::StudySection,
    indices: Range<u64>,
    threads: usize,
) -> Result<Vec<SampleRecord>, StudyError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| StudyError::ThreadPool(e.to_string()))?;
    let tpl = &nominal.template;
    let indices: Vec<u64> = indices.collect();
    Ok(pool.install(|| {
        indices
            .par_iter()
            .with_min_len(4)
            .map_init(
                || {
                    let leg = tpl.build();
                    let sweep = Sweep::new(&leg);
                    (leg, sweep)
                },
                |(leg, sweep), &i| {
                    let sample = dispersion::draw(s, i);
                    let dispersion = constants(&sample);
                    let outcome =
                        replay::fly_sample(leg, &nominal.controls, nominal.method, sample, sweep);
                    SampleRecord {
                        index: i,
                        dispersion,
                        outcome,
                    }
                },
            )
            .collect()
    }))
}
