//! Robustness studies on a solved nominal trajectory (seed Sections IV.B.3 and V.C.2.e):
//! dispersions declared in a `[study]` file ([`config`]), drawn per sample from (study seed,
//! sample index) alone ([`dispersion`]), flown open loop in parallel ([`replay`], rayon; the
//! results are bit-identical whatever the thread count), and summarised ([`output`]: per-sample
//! CSV, aggregate statistics and worst cases as JSON).
//!
//! Modes (`[study] mode`, one or a list run on the same samples, [`config::Mode`]): open loop
//! ([`replay`]: the nominal control history flown under the dispersions), closed loop
//! ([`closed_loop`]: with the neighboring-optimal terminal-miss feedback built from the
//! nominal's own influence functions) and re-optimization ([`reoptimize`]: each sample re-solved
//! warm-started from the nominal). Legs 1 and 2 (the shipped example is leg 2);
//! docs/ROBUSTNESS.md.
//!
//! ```no_run
//! use hsv_cli::study::{self, config::StudyConfig};
//! let cfg = StudyConfig::load("data/cases/leg2-study.toml".as_ref()).unwrap();
//! let nominal = study::Nominal::solve_for(&cfg).unwrap();
//! let records = study::run_samples(&nominal, &cfg.study, 0..cfg.study.samples as u64, 0).unwrap();
//! let stats = study::output::summarize(&nominal, &records, cfg.study.worst_cases);
//! println!("{}", stats.statistics["propellant_lb"].mean);
//! ```

pub mod closed_loop;
pub mod config;
pub mod dispersion;
pub mod output;
pub mod plots;
pub mod remote;
pub mod reoptimize;
pub mod replay;
pub mod sweep;
pub mod sweep_remote;
pub mod worst;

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
    /// The nominal solve's options (re-optimization starts from them; `None`: the solver's
    /// defaults with the nominal's integrator).
    pub options: Option<hsv_tpbvp::SolverOptions>,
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
        let mut n = Self::from_solution(
            &setup.problem,
            summary.solution.controls.clone(),
            setup.options.method,
            summary.converged,
            summary.wall_s,
            file,
        )?;
        n.options = Some(setup.options.clone());
        Ok(n)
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
        if p.gamma_final.is_some() {
            return Err(StudyError::Nominal {
                file,
                message: "the leg ends on a flight-path angle (target.gamma_final_deg, or an \
                          active target.gamma_final_max_deg); studies fly and steer the two Q \
                          conditions of Eqs V.96-V.97 only: remove it from the study's leg"
                    .into(),
            });
        }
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
            options: None,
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

/// One sample flown in one mode.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeRecord {
    /// The mode.
    pub mode: config::Mode,
    /// The sample's dispersions and figures.
    pub record: SampleRecord,
    /// The re-solve's figures (mode reoptimize).
    pub solve: Option<reoptimize::SolveFigures>,
}

/// Per-worker state of [`run_study`].
struct Worker {
    leg: legs::LegProblem,
    sweep: Sweep,
    cl: closed_loop::ClosedLoopWork,
}

/// Fly the samples `indices` of the study `s` in each of its modes on `threads` worker threads
/// (0: rayon's default): index-major (sample `i` in every mode, in the order of `[study]
/// mode`, then sample `i + 1`), so that consecutive index ranges concatenate. Each sample
/// depends on (seed, index) only; bit-identical whatever the thread count. The closed-loop
/// gains are computed once here from the nominal ([`closed_loop::Gains::compute`]).
pub fn run_study(
    nominal: &Nominal,
    s: &config::StudySection,
    indices: Range<u64>,
    threads: usize,
) -> Result<Vec<ModeRecord>, StudyError> {
    let modes = s.mode.modes();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| StudyError::ThreadPool(e.to_string()))?;
    let tpl = &nominal.template;
    let gains = if modes.contains(&config::Mode::ClosedLoop) {
        let leg = tpl.build();
        Some(
            closed_loop::Gains::compute(&leg, &nominal.controls, nominal.method, &s.closed_loop)
                .map_err(|m| StudyError::Nominal {
                    file: nominal.file.clone(),
                    message: format!("closed-loop gains: {m}"),
                })?,
        )
    } else {
        None
    };
    let jobs: Vec<(u64, config::Mode)> = indices
        .flat_map(|i| modes.iter().map(move |&m| (i, m)))
        .collect();
    Ok(pool.install(|| {
        jobs.par_iter()
            .with_min_len(if modes.contains(&config::Mode::Reoptimize) {
                1
            } else {
                4
            })
            .map_init(
                || {
                    let leg = tpl.build();
                    let sweep = Sweep::new(&leg);
                    Worker {
                        leg,
                        sweep,
                        cl: closed_loop::ClosedLoopWork::default(),
                    }
                },
                |w, &(i, mode)| {
                    let sample = dispersion::draw(s, i);
                    let dispersion = constants(&sample);
                    let mut solve = None;
                    let outcome = match mode {
                        config::Mode::OpenLoop => replay::fly_sample(
                            &w.leg,
                            &nominal.controls,
                            nominal.method,
                            sample,
                            &mut w.sweep,
                        ),
                        config::Mode::ClosedLoop => closed_loop::fly_closed_loop(
                            &w.leg,
                            &nominal.controls,
                            nominal.method,
                            gains.as_ref().expect("gains computed for closed_loop"),
                            &sample,
                            &mut w.cl,
                        ),
                        config::Mode::Reoptimize => {
                            match reoptimize::resolve(&w.leg, nominal, &s.reoptimize, &sample) {
                                Ok((o, f)) => {
                                    solve = Some(f);
                                    Ok(o)
                                }
                                Err(e) => Err(e),
                            }
                        }
                    };
                    ModeRecord {
                        mode,
                        record: SampleRecord {
                            index: i,
                            dispersion,
                            outcome,
                        },
                        solve,
                    }
                },
            )
            .collect()
    }))
}

/// Fly the samples `indices` of the study `s` on `threads` worker threads (0: rayon's
/// default), in every mode of `[study] mode` ([`run_study`] without the mode tags: with one
/// mode, one record per index in index order; with several, index-major, sample `i` in each
/// mode in the order listed, so consecutive index ranges concatenate). Each sample depends on
/// (seed, index) only; bit-identical whatever the thread count.
pub fn run_samples(
    nominal: &Nominal,
    s: &config::StudySection,
    indices: Range<u64>,
    threads: usize,
) -> Result<Vec<SampleRecord>, StudyError> {
    Ok(run_study(nominal, s, indices, threads)?
        .into_iter()
        .map(|r| r.record)
        .collect())
}
