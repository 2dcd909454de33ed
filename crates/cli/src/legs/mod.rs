//! Ascent legs 1 and 2 (seed V.B.3.a-V.B.3.g) end to end: config ->
//! vehicle (tables, interpolation choice) -> 7-state trimmed model ->
//! [`LegProblem`] -> guess from the config's schedules -> `hsv_tpbvp::solve`
//! -> [`LegSummary`]. Leg 2 starts from the end state of leg 1, solved on the
//! way (`[start] previous_leg_config`), read from its MCAP history (`[start]
//! previous_leg_mcap`) or given as `[initial_state]`.
//! Formulation, treatment of dQ/dt and measured results: docs/LEGS.md.

pub mod channels;
pub mod full;
pub mod guess;
pub mod leg3;
pub mod problem;
pub mod table_scale;

use std::path::Path;

use hsv_dynamics::atmosphere::{Atmosphere, AtmosphereKind};
use hsv_dynamics::heating::HeatModel;
use hsv_dynamics::model7::{Model7, ModelOptions};
use hsv_dynamics::units::{G0_FT_S2, deg_to_rad, lbm_to_slug, rad_to_deg};
use hsv_dynamics::vehicle::Vehicle;
use hsv_dynamics::{Engines, model7::ElevonMode};
use hsv_tpbvp::{
    Guess, IterationRecord, Method, Observer, PenaltySchedule, Solution, SolveError, SolverOptions,
    Weighting,
};

use crate::config::{AlphaFloorMode, ConfigError, LegConfig};
pub use guess::{Against, GuessError, GuessSchedule, Schedule};
use hsv_dynamics::derived::flight_path_angle_and_grad;
use problem::AlphaFloor;
pub use problem::GammaFinal;
pub use problem::LegProblem;

/// Errors of a leg solve (each one line).
#[derive(Debug, thiserror::Error)]
pub enum LegError {
    /// Configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Vehicle file or tables.
    #[error("{file}: vehicle: {message}")]
    Vehicle {
        /// Config file.
        file: String,
        /// Vehicle error (one line).
        message: String,
    },
    /// Guess construction.
    #[error("{file}: guess: {source}")]
    Guess {
        /// Config file.
        file: String,
        /// Cause.
        source: GuessError,
    },
    /// Leg 3 set-up or solve ([`leg3::Leg3Error`]).
    #[error("{file}: {source}")]
    Leg3 {
        /// Config file.
        file: String,
        /// Cause.
        source: leg3::Leg3Error,
    },
    /// The previous leg, solved on the way, was stopped by the observer
    /// (Ctrl-C) before converging: its best iterate and set-up, for the
    /// caller to report and write (`hsv solve` does).
    #[error(
        "{file}: leg {} stopped by the observer (Ctrl-C) after {} iterations; leg {next} not started",
        summary.leg,
        summary.iterations
    )]
    PreviousInterrupted {
        /// Config file (of the leg not started).
        file: String,
        /// The leg not started.
        next: u32,
        /// The previous leg's set-up (its problem builds the history).
        setup: Box<LegSetup>,
        /// The previous leg's summary (the interrupted best iterate).
        summary: Box<LegSummary>,
    },
    /// Solver failure without a usable iterate.
    #[error("{file}: leg {leg}: solver: {message}")]
    Solve {
        /// Config file.
        file: String,
        /// Leg.
        leg: u32,
        /// Message.
        message: String,
    },
}

/// A fully set-up leg: problem, guess and solver options.
#[derive(Debug)]
pub struct LegSetup {
    /// The configuration.
    pub config: LegConfig,
    /// The problem.
    pub problem: LegProblem,
    /// The initial guess.
    pub guess: Guess,
    /// Solver options.
    pub options: SolverOptions,
    /// The previous leg's result when it was solved on the way.
    pub previous: Option<Box<LegSummary>>,
}

/// Result of a leg solve, with the figures the CLI reports.
#[derive(Debug, Clone)]
pub struct LegSummary {
    /// Leg number.
    pub leg: u32,
    /// Converged to the tolerances (penalty schedule included).
    pub converged: bool,
    /// Accepted iterations.
    pub iterations: usize,
    /// Wall time of this leg's solve \[s\].
    pub wall_s: f64,
    /// Total cost J \[lb\] (propellant + penalties + smoothing).
    pub cost_lb: f64,
    /// Propellant used on the leg \[lb\].
    pub propellant_lb: f64,
    /// Leg duration \[s\].
    pub final_time_s: f64,
    /// Final state: (name, value), units in the names.
    pub final_state: Vec<(&'static str, f64)>,
    /// Terminal constraints (name, value).
    pub terminal: Vec<(String, f64)>,
    /// Largest Q on the leg's grid \[psf\].
    pub q_max_psf: f64,
    /// Share of the leg's time with |Q - Q_D| <= 5 psf.
    pub q_within_5psf_fraction: f64,
    /// Lowest altitude on the leg's grid \[ft\] (no ground constraint is imposed).
    pub altitude_min_ft: f64,
    /// Heat flux along the leg (seed IV.B.2): peak, limit, time over it.
    pub heat: HeatStats,
    /// Optimality measure (relative to the cost scale).
    pub optimality: f64,
    /// Final augmented state (9) (the next leg's initial state).
    pub x_final: [f64; 9],
    /// Solver failure message when the best iterate is reported.
    pub failure: Option<String>,
    /// Set when the quasi-Newton solve failed and the leg was solved again
    /// by steepest descent (what happened to the first attempt).
    pub fallback: Option<String>,
    /// With `target.gamma_final_max_deg`: the end flight-path angle \[deg\] of the solve
    /// without the bound when it exceeded it, so that the leg was solved again with
    /// `gamma(tau)` on the bound (`None`: the bound was not active, or not set).
    pub gamma_free_end_deg: Option<f64>,
    /// The solver's solution (grid histories).
    pub solution: Solution,
    /// The previous leg, when it was solved on the way.
    pub previous: Option<Box<LegSummary>>,
}

pub(crate) fn vehicle_for(cfg: &LegConfig) -> Result<Vehicle, LegError> {
    let verr = |message: String| LegError::Vehicle {
        file: cfg.file.clone(),
        message,
    };
    let (text, name, dir) = match &cfg.vehicle.file {
        None => (
            Vehicle::winged_cone_toml().to_string(),
            "data/winged-cone/vehicle.toml (embedded)".to_string(),
            None,
        ),
        Some(f) => {
            let p = cfg.dir.join(f);
            let t = std::fs::read_to_string(&p)
                .map_err(|e| verr(format!("{}: cannot read: {e}", p.display())))?;
            (
                t,
                p.display().to_string(),
                Some(p.parent().map(Path::to_path_buf).unwrap_or_default()),
            )
        }
    };
    let text = if cfg.vehicle.interpolation == "vehicle_file" {
        text
    } else {
        let mut doc: toml::Table = toml::from_str(&text)
            .map_err(|e| verr(format!("{name}: {}", e.message().replace('\n', " "))))?;
        for (sec, key) in [
            ("aero", "basic"),
            ("aero", "elevon"),
            ("aero", "cmq"),
            ("propulsion", "ct"),
            ("propulsion", "isp"),
        ] {
            if let Some(t) = doc
                .get_mut(sec)
                .and_then(|s| s.get_mut(key))
                .and_then(|t| t.as_table_mut())
            {
                t.insert(
                    "scheme".into(),
                    toml::Value::String(cfg.vehicle.interpolation.clone()),
                );
            }
        }
        toml::to_string(&doc).map_err(|e| verr(format!("{name}: {e}")))?
    };
    let one_line = |e: hsv_dynamics::vehicle::VehicleError| e.to_string().replace('\n', " ");
    let scales = table_scale::TableScales::of(&cfg.vehicle);
    if !scales.is_identity() {
        return table_scale::scaled_vehicle(&text, &name, dir.as_deref(), &scales).map_err(verr);
    }
    match dir {
        None => Vehicle::from_embedded_tables(&text, &name).map_err(|e| verr(one_line(e))),
        Some(d) => Vehicle::from_toml_str_with(&text, &name, &|rel: &str| {
            let p = d.join(rel);
            let n = p.display().to_string();
            std::fs::read_to_string(&p)
                .map(|t| (n.clone(), t))
                .map_err(|e| (n, e.to_string()))
        })
        .map_err(|e| verr(one_line(e))),
    }
}

fn schedule_of(cfg: &LegConfig) -> GuessSchedule {
    let g = &cfg.guess;
    GuessSchedule {
        against: if g.against == "mach" {
            Against::Mach
        } else {
            Against::Time
        },
        alpha_rad: Schedule {
            at: g.breakpoints.clone(),
            values: g.alpha_deg.iter().map(|a| deg_to_rad(*a)).collect(),
        },
        phi: Schedule {
            at: g.breakpoints.clone(),
            values: g.phi.clone(),
        },
        q_track_psf: g.q_track_psf.as_ref().map(|q| Schedule {
            at: g.breakpoints.clone(),
            values: q.clone(),
        }),
        track_time_constant_s: g.track_time_constant_s,
    }
}

fn options_of(cfg: &LegConfig) -> SolverOptions {
    let s = &cfg.solver;
    let method = match s.integrator.as_str() {
        "rk4" => Method::Rk4 {
            max_step: s.max_step_s,
        },
        "dormand_prince" => Method::DormandPrince {
            rtol: s.rtol,
            atol: s.atol,
        },
        _ => Method::Rk4Discrete {
            max_step: s.max_step_s,
        },
    };
    SolverOptions {
        method,
        weighting: if s.weighting == "min_h" {
            Weighting::MinH { floor: 1e-3 }
        } else {
            Weighting::Identity
        },
        max_iterations: s.max_iterations,
        tol_constraints: 1.0,
        tol_optimality: s.tol_optimality,
        refinements: 0,
        quasi_newton: s.quasi_newton,
        adapt_v: false,
        merit_rho: 1.0,
        penalty: PenaltySchedule {
            initial_gain: cfg.cost.k_q1_initial_lb_per_psf2_s,
            factor: cfg.cost.penalty_factor,
            max_gain: cfg.cost.penalty_max_lb_per_psf2_s,
            tol: cfg.cost.q_excess_tol_psf,
            multipliers: cfg.cost.penalty_multipliers,
            multiplier_looseness: cfg.cost.multiplier_looseness,
            ..PenaltySchedule::default()
        },
        ..SolverOptions::default()
    }
}

/// Build the leg from a validated config: vehicle, model, initial state
/// (solving the previous leg when the config says so), problem, guess.
pub fn setup(cfg: LegConfig, observer: &mut dyn Observer) -> Result<LegSetup, LegError> {
    if cfg.leg == 3 {
        return Err(ConfigError::Invalid {
            file: cfg.file.clone(),
            field: "leg".into(),
            message: "leg 3 is set up by legs::leg3::setup_config".into(),
        }
        .into());
    }
    let vehicle = vehicle_for(&cfg)?;
    let phi_max = cfg.controls.phi_max.unwrap_or(vehicle.limits.phi_max);
    let atm = AtmosphereKind::parse(&cfg.vehicle.atmosphere).unwrap_or_default();
    let model = Model7::new(
        vehicle,
        ModelOptions {
            atmosphere: Atmosphere::new(atm),
            engines: Engines {
                airbreathing: true,
                rocket: false,
            },
            elevon: ElevonMode::Trim,
            ..ModelOptions::default()
        },
    );
    let sched = schedule_of(&cfg);
    let mut previous = None;
    let x0: [f64; 9] = if let Some(s) = cfg.initial_state_or_default() {
        let mut x = [
            s.radius_ft,
            deg_to_rad(s.longitude_deg),
            deg_to_rad(s.latitude_deg),
            s.v_north_ft_s,
            s.v_east_ft_s,
            s.v_down_ft_s,
            lbm_to_slug(s.mass_lb),
            0.0,
            0.0,
        ];
        let alpha0 = s.alpha_deg.map_or(sched.alpha_rad.values[0], deg_to_rad);
        let phi0 = s.phi.unwrap_or(sched.phi.values[0]);
        x[7] = alpha0;
        x[8] = phi0.max(0.0).sqrt();
        x
    } else if let Some(mcap) = cfg
        .start
        .as_ref()
        .and_then(|s| s.previous_leg_mcap.as_ref())
    {
        start_from_mcap(&cfg, &cfg.dir.join(mcap))?
    } else {
        let prev = cfg
            .start
            .as_ref()
            .and_then(|s| s.previous_leg_config.as_ref())
            .map(|s| cfg.dir.join(s))
            .expect("validated: leg 2 has [initial_state] or [start]");
        let pcfg = LegConfig::load(&prev)?;
        if pcfg.leg + 1 != cfg.leg {
            return Err(ConfigError::Invalid {
                file: cfg.file.clone(),
                field: "start.previous_leg_config".into(),
                message: format!(
                    "{} is a leg-{} config; leg {} needs leg {}",
                    prev.display(),
                    pcfg.leg,
                    cfg.leg,
                    cfg.leg - 1
                ),
            }
            .into());
        }
        let (pst, sum) = solve_config_with_setup(pcfg, observer)?;
        if sum.solution.interrupted {
            return Err(LegError::PreviousInterrupted {
                file: cfg.file.clone(),
                next: cfg.leg,
                setup: Box::new(pst),
                summary: Box::new(sum),
            });
        }
        if sum.failure.is_some() || !sum.converged {
            return Err(LegError::Solve {
                file: cfg.file.clone(),
                leg: sum.leg,
                message: format!(
                    "the previous leg did not converge ({}); leg {} not started",
                    sum.failure.as_deref().unwrap_or("iteration limit"),
                    cfg.leg
                ),
            });
        }
        let x = sum.x_final;
        previous = Some(Box::new(sum));
        x
    };
    // Q-hold gain schedule (exactly 1.0 at the reference Q_D or without one)
    let gain_scale = cfg.controls.q_hold_gain_scale(cfg.target.q_target_psf);
    let mut problem = LegProblem::new(
        model,
        cfg.leg,
        x0,
        cfg.target.v_target_ft_s,
        cfg.target.q_target_psf,
        cfg.cost.k_q_lb_per_psf2_s,
        cfg.cost.smoothing_lb_s,
        cfg.controls.lag_s,
        phi_max,
        cfg.solver.max_time_s,
        [cfg.solver.tol_q_psf, cfg.solver.tol_qdot_psf_s],
    )
    .with_q_hold(
        deg_to_rad(cfg.controls.q_hold_kp_deg_per_psf) * gain_scale,
        deg_to_rad(cfg.controls.q_hold_kd_deg_per_psf_s) * gain_scale,
    );
    problem.alpha_min_rad = cfg.controls.alpha_min_deg.map(deg_to_rad);
    problem.alpha_floor = match cfg.controls.alpha_floor {
        AlphaFloorMode::Command => AlphaFloor::Command {
            blend_rad: deg_to_rad(cfg.controls.alpha_floor_blend_deg),
        },
        AlphaFloorMode::Penalty => AlphaFloor::Penalty,
    };
    problem.q_final_psf = cfg.target.q_final_psf;
    problem.gamma_final = cfg.target.gamma_final_deg.map(|g| GammaFinal {
        target_rad: deg_to_rad(g),
        tol_rad: deg_to_rad(cfg.solver.tol_gamma_deg),
    });
    if let Some(h) = &cfg.heat {
        problem.heat.model = HeatModel::parse(&h.heat_model).unwrap_or_default();
        problem.heat.limit_btu_ft2_s = h.heat_flux_limit_btu_ft2_s;
        problem.heat.reference_alpha_rad = h.reference_alpha_deg.map(deg_to_rad);
    }
    problem.control_scales = [
        cfg.solver.scale_throttle_control,
        deg_to_rad(cfg.solver.scale_alpha_deg),
    ];
    let guess = sched
        .build(&problem, cfg.solver.intervals)
        .map_err(|source| LegError::Guess {
            file: cfg.file.clone(),
            source,
        })?;
    let options = options_of(&cfg);
    Ok(LegSetup {
        config: cfg,
        problem,
        guess,
        options,
        previous,
    })
}

/// The end state of a previous leg from its MCAP history (the last sample of
/// the trajectory topic).
pub(crate) fn start_from_mcap(cfg: &LegConfig, path: &Path) -> Result<[f64; 9], LegError> {
    let field = "start.previous_leg_mcap";
    let bad = |message: String| -> LegError {
        ConfigError::Invalid {
            file: cfg.file.clone(),
            field: field.into(),
            message,
        }
        .into()
    };
    let h = crate::histories::read_mcap(path).map_err(|e| {
        bad(format!(
            "{}: {}",
            path.display(),
            e.to_string().replace('\n', " ")
        ))
    })?;
    if h.is_empty() {
        return Err(bad(format!(
            "{}: the trajectory has no samples",
            path.display()
        )));
    }
    let last = h.final_state();
    let mut x = [0.0; 9];
    for (i, n) in channels::STATES.iter().enumerate() {
        x[i] = last
            .iter()
            .find(|s| s.name == *n)
            .map(|s| s.value)
            .ok_or_else(|| {
                bad(format!(
                    "{}: no state channel `{n}` (not a leg-{} history of hsv solve)",
                    path.display(),
                    cfg.leg - 1
                ))
            })?;
    }
    if !x.iter().all(|v| v.is_finite()) {
        return Err(bad(format!(
            "{}: the last state is not finite",
            path.display()
        )));
    }
    Ok(x)
}

/// Heat-flux figures of a leg (seed IV.B.2), on the solution's grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeatStats {
    /// The model (`stagnation` or `windward`).
    pub model: HeatModel,
    /// Largest heat flux on the grid \[BTU/(ft^2 s)\].
    pub max_btu_ft2_s: f64,
    /// Time of the largest heat flux from the leg start \[s\].
    pub max_time_s: f64,
    /// The limit \[BTU/(ft^2 s)\] (`None`: not constrained).
    pub limit_btu_ft2_s: Option<f64>,
    /// Time above the limit (linear interpolation between grid samples) \[s\].
    pub time_over_limit_s: f64,
}

/// Heat-flux figures of a leg solution ([`HeatStats`]).
pub fn heat_stats(p: &LegProblem, sol: &Solution) -> HeatStats {
    let nb = sol.times.len();
    let n = sol.states.len().checked_div(nb).unwrap_or(0);
    let q: Vec<f64> = (0..nb)
        .map(|b| p.heat_flux_and_grad(&sol.states[b * n..(b + 1) * n]).0)
        .collect();
    let (imax, qmax) = q
        .iter()
        .copied()
        .enumerate()
        .fold(
            (0, f64::NEG_INFINITY),
            |a, (i, v)| if v > a.1 { (i, v) } else { a },
        );
    let lim = p.heat.limit_btu_ft2_s;
    HeatStats {
        model: p.heat.model,
        max_btu_ft2_s: qmax,
        max_time_s: sol.times.get(imax).copied().unwrap_or(0.0)
            - sol.times.first().copied().unwrap_or(0.0),
        limit_btu_ft2_s: lim,
        time_over_limit_s: lim.map_or(0.0, |l| time_over(&sol.times, &q, l)),
    }
}

/// Time during which `v > limit`, linear between samples.
pub fn time_over(t: &[f64], v: &[f64], limit: f64) -> f64 {
    let mut total = 0.0;
    for k in 1..t.len().min(v.len()) {
        let (a, b) = (v[k - 1] - limit, v[k] - limit);
        let dt = t[k] - t[k - 1];
        total += match (a > 0.0, b > 0.0) {
            (true, true) => dt,
            (false, false) => 0.0,
            (true, false) => dt * a / (a - b),
            (false, true) => dt * b / (b - a),
        };
    }
    total
}

/// Q statistics over a solution's grid: (max Q, share of time within 5 psf of Q_D).
pub fn q_stats(p: &LegProblem, sol: &Solution) -> (f64, f64) {
    q_band_stats(sol, p.q_d_psf, |x| p.q_and_grad(x).0)
}

/// Over a solution's grid (states of width `sol.states.len() / sol.times.len()`):
/// the largest Q and the share of the time with |Q - Q_D| <= 5 psf
/// (trapezoidal in time), for any leg problem's Q function.
pub fn q_band_stats(sol: &Solution, q_d_psf: f64, q_of: impl Fn(&[f64]) -> f64) -> (f64, f64) {
    let nb = sol.times.len();
    let n = sol.states.len().checked_div(nb).unwrap_or(0);
    let q: Vec<f64> = (0..nb)
        .map(|b| q_of(&sol.states[b * n..(b + 1) * n]))
        .collect();
    let qmax = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let inside = |v: f64| ((v - q_d_psf).abs() <= 5.0) as u8 as f64;
    let (mut within, mut total) = (0.0, 0.0);
    for b in 1..nb {
        let dt = sol.times[b] - sol.times[b - 1];
        within += 0.5 * dt * (inside(q[b]) + inside(q[b - 1]));
        total += dt;
    }
    (qmax, if total > 0.0 { within / total } else { 0.0 })
}

/// Named final state (units in the names).
pub fn named_state(p: &LegProblem, x: &[f64]) -> Vec<(&'static str, f64)> {
    let (q, _) = p.q_and_grad(x);
    let (qd, _) = p.qdot_and_grad(x);
    let vh = x[3].hypot(x[4]);
    vec![
        ("radius_ft", x[0]),
        ("altitude_ft", x[0] - p.model.options.planet.r_ref_ft),
        (
            "longitude_deg",
            hsv_dynamics::units::longitude_deg_east(x[1]),
        ),
        ("latitude_deg", rad_to_deg(x[2])),
        ("v_north_ft_s", x[3]),
        ("v_east_ft_s", x[4]),
        ("v_down_ft_s", x[5]),
        ("mass_lb", x[6] * G0_FT_S2),
        ("speed_ft_s", (vh * vh + x[5] * x[5]).sqrt()),
        ("mach", p.mach(x)),
        (
            "flight_path_angle_deg",
            rad_to_deg(flight_path_angle_and_grad([x[3], x[4], x[5]]).0),
        ),
        ("q_psf", q),
        ("qdot_psf_s", qd),
        ("alpha_deg", rad_to_deg(x[7])),
        ("phi", x[8] * x[8]),
    ]
}

/// Solve a prepared leg from its guess (a quasi-Newton solve whose step control collapses is
/// solved again by steepest descent; a step-control stop reports the best iterate, not
/// converged). With `target.gamma_final_max_deg` and a solve that ends steeper than the bound,
/// the leg is solved again with the end flight-path angle on the bound ([`GammaFinal`]) and
/// `setup.problem` keeps that condition (hence `&mut`); [`LegSummary::gamma_free_end_deg`]
/// reports it.
pub fn solve_setup(
    setup: &mut LegSetup,
    observer: &mut dyn Observer,
) -> Result<LegSummary, LegError> {
    let t0 = std::time::Instant::now();
    let mut run = attempt(setup, setup.guess.clone(), observer)?;
    // `target.gamma_final_max_deg`: the bound by an active set. A solve that ends steeper
    // than the bound is solved again with `gamma(tau) = bound` as a third terminal
    // constraint, from the same guess (iterations numbered on: leg 1 at 1600 psf ends at 39
    // deg free; from that solution the constrained solve stops in the step control at 28 deg,
    // from the config's guess it converges); the setup keeps the constrained problem, so later
    // solves of it (the sweep's retries) start constrained.
    let mut gamma_free_end_deg = None;
    if let (Some(max_deg), None) = (
        setup.config.target.gamma_final_max_deg,
        setup.problem.gamma_final,
    ) {
        let nb = run.sol.times.len();
        let xf = &run.sol.states[(nb - 1) * 9..nb * 9];
        let g_end = flight_path_angle_and_grad([xf[3], xf[4], xf[5]]).0;
        let bound = GammaFinal {
            target_rad: deg_to_rad(max_deg),
            tol_rad: deg_to_rad(setup.config.solver.tol_gamma_deg),
        };
        if g_end > bound.target_rad + bound.tol_rad && !run.sol.interrupted {
            gamma_free_end_deg = Some(rad_to_deg(g_end));
            setup.problem.gamma_final = Some(bound);
            let offset = run.sol.history.last().map_or(0, |r| r.iteration + 1);
            let wall = t0.elapsed().as_secs_f64();
            let mut shifted = Offset {
                inner: observer,
                offset,
                wall,
            };
            let mut second = attempt(setup, setup.guess.clone(), &mut shifted)?;
            continue_after(
                std::mem::take(&mut run.sol.history),
                offset,
                wall,
                &mut second.sol,
            );
            second.fallback = match (run.fallback.take(), second.fallback) {
                (Some(a), Some(b)) => Some(format!("{a}; {b}")),
                (a, b) => a.or(b),
            };
            run = second;
        }
    }
    let p = &setup.problem;
    let Attempt {
        sol,
        failure,
        fallback,
    } = run;
    let nb = sol.times.len();
    let mut x_final = [0.0; 9];
    x_final.copy_from_slice(&sol.states[(nb - 1) * 9..nb * 9]);
    let (q_max_psf, frac) = q_stats(p, &sol);
    let heat = heat_stats(p, &sol);
    let names = p.constraint_names_owned();
    Ok(LegSummary {
        leg: p.leg,
        converged: sol.converged,
        iterations: sol.iterations,
        wall_s: t0.elapsed().as_secs_f64(),
        cost_lb: sol.cost,
        propellant_lb: p.propellant_lb(&x_final),
        final_time_s: sol.final_time,
        final_state: named_state(p, &x_final),
        terminal: names
            .into_iter()
            .zip(sol.constraints.iter().copied())
            .collect(),
        q_max_psf,
        q_within_5psf_fraction: frac,
        altitude_min_ft: (0..nb)
            .map(|b| sol.states[b * 9] - p.model.options.planet.r_ref_ft)
            .fold(f64::INFINITY, f64::min),
        heat,
        optimality: sol.optimality / p.cost_ref_lb,
        x_final,
        failure,
        fallback,
        gamma_free_end_deg,
        solution: sol,
        previous: None,
    })
}

/// One solve of a set-up leg's problem from `guess`, with the steepest-descent fallback of a
/// quasi-Newton solve whose step control collapsed and the step control's best iterate kept.
struct Attempt {
    sol: Solution,
    failure: Option<String>,
    fallback: Option<String>,
}

fn attempt(
    setup: &LegSetup,
    guess: Guess,
    observer: &mut dyn Observer,
) -> Result<Attempt, LegError> {
    let p = &setup.problem;
    let t0 = std::time::Instant::now();
    let first = hsv_tpbvp::solve(p, guess.clone(), &setup.options, observer);
    // L-BFGS reaches better leg-1 minima but its path is sensitive to
    // last-bit changes; when its step control collapses, the leg is solved
    // again from the guess by the seed's steepest descent (docs/LEGS.md)
    // (the second attempt's iterations are numbered on from the first's, for
    // the observer and in the returned record, which holds both attempts)
    let mut fallback = None;
    let first = match first {
        Err(SolveError::StepFailure {
            iteration,
            cause,
            best,
            ..
        }) if setup.options.quasi_newton > 0 && !best.interrupted => {
            fallback = Some(format!(
                "quasi-Newton solve stopped at iteration {iteration} ({cause}); solved again by steepest descent"
            ));
            let earlier = best.history;
            let offset = earlier.last().map_or(0, |r| r.iteration + 1);
            let wall = t0.elapsed().as_secs_f64();
            let mut o = setup.options.clone();
            o.quasi_newton = 0;
            let mut shifted = Offset {
                inner: observer,
                offset,
                wall,
            };
            hsv_tpbvp::solve(p, guess, &o, &mut shifted).map(|mut s| {
                continue_after(earlier, offset, wall, &mut s);
                s
            })
        }
        r => r,
    };
    match first {
        Ok(sol) => Ok(Attempt {
            sol,
            failure: None,
            fallback,
        }),
        Err(SolveError::StepFailure {
            best,
            iteration,
            rejections,
            cause,
            ..
        }) => Ok(Attempt {
            sol: *best,
            failure: Some(format!(
                "step control failed at iteration {iteration} after {rejections} rejected steps ({cause})"
            )),
            fallback,
        }),
        Err(e) => Err(LegError::Solve {
            file: setup.config.file.clone(),
            leg: p.leg,
            message: e.to_string().replace('\n', " "),
        }),
    }
}

impl LegSummary {
    /// A figure of [`LegSummary::final_state`] by name (`"altitude_ft"`,
    /// `"flight_path_angle_deg"`, ...).
    pub fn final_value(&self, name: &str) -> Option<f64> {
        self.final_state
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| *v)
    }
}

impl LegProblem {
    fn constraint_names_owned(&self) -> Vec<String> {
        hsv_tpbvp::Problem::constraint_names(self)
    }
}

/// `s`, solved after the attempt whose records are `earlier` (through an [`Offset`] of
/// `offset` iterations and `wall` seconds), as its continuation: its iteration count and
/// records numbered on, `earlier` prepended to its history.
fn continue_after(mut earlier: Vec<IterationRecord>, offset: usize, wall: f64, s: &mut Solution) {
    s.iterations += offset;
    for r in &mut s.history {
        r.iteration += offset;
        r.wall_s += wall;
    }
    earlier.append(&mut s.history);
    s.history = earlier;
}

/// Forwards to an observer with the iteration numbers and wall times
/// shifted past the first attempt (the steepest-descent re-solve of
/// [`solve_setup`]).
struct Offset<'a> {
    inner: &'a mut dyn Observer,
    offset: usize,
    wall: f64,
}

impl Observer for Offset<'_> {
    fn on_iteration(&mut self, record: &IterationRecord) {
        let mut r = record.clone();
        r.iteration += self.offset;
        r.wall_s += self.wall;
        self.inner.on_iteration(&r);
    }
    fn on_rejection(&mut self, record: &hsv_tpbvp::RejectionRecord) {
        let mut r = record.clone();
        r.iteration += self.offset;
        self.inner.on_rejection(&r);
    }
    fn stop_requested(&mut self) -> bool {
        self.inner.stop_requested()
    }
}

/// Set up and solve a validated config (the previous leg first, if named).
pub fn solve_config(cfg: LegConfig, observer: &mut dyn Observer) -> Result<LegSummary, LegError> {
    solve_config_with_setup(cfg, observer).map(|(_, s)| s)
}

/// As [`solve_config`], also returning the set-up leg (problem, guess).
pub fn solve_config_with_setup(
    cfg: LegConfig,
    observer: &mut dyn Observer,
) -> Result<(LegSetup, LegSummary), LegError> {
    let mut s = setup(cfg, observer)?;
    let mut sum = solve_setup(&mut s, observer)?;
    sum.previous = s.previous.take();
    Ok((s, sum))
}

/// An observer that forwards to a closure (progress display).
pub struct Progress<F: FnMut(&IterationRecord)>(pub F);

impl<F: FnMut(&IterationRecord)> Observer for Progress<F> {
    fn on_iteration(&mut self, record: &IterationRecord) {
        (self.0)(record)
    }
}

/// The leg's history (trajectory with the derived channels, controls,
/// costates, iterations, summary with the config echoed), for MCAP output.
pub fn history(
    p: &LegProblem,
    sum: &LegSummary,
    config_text: &str,
) -> Result<crate::histories::History, crate::histories::HistoryError> {
    let names = p.constraint_names_owned();
    let mut h = crate::histories::History::from_solution(
        &sum.solution,
        p,
        &names,
        &format!("leg {}", sum.leg),
    )?;
    h.summary.config = serde_json::json!({ "toml": config_text });
    let e = &mut h.summary.extra;
    e.insert("propellant_lb".into(), serde_json::json!(sum.propellant_lb));
    e.insert("q_max_psf".into(), serde_json::json!(sum.q_max_psf));
    e.insert(
        "q_within_5psf_fraction".into(),
        serde_json::json!(sum.q_within_5psf_fraction),
    );
    let mut fs = serde_json::Map::new();
    for (n, v) in &sum.final_state {
        fs.insert((*n).to_string(), serde_json::json!(v));
    }
    e.insert("final_state".into(), serde_json::Value::Object(fs));
    let hs = &sum.heat;
    e.insert("heat_model".into(), serde_json::json!(hs.model.name()));
    e.insert(
        "heat_flux_max_btu_ft2_s".into(),
        serde_json::json!(hs.max_btu_ft2_s),
    );
    e.insert(
        crate::report::heat::LIMIT_KEY.into(),
        serde_json::json!(hs.limit_btu_ft2_s),
    );
    // the G&C report (docs/REPORT.md), made with the vehicle the leg flew
    let report = match crate::report::GncReport::from_history(&h, &p.model.vehicle) {
        Ok(r) => r.to_json(),
        Err(err) => serde_json::json!({ "error": err.to_string() }),
    };
    h.summary.extra.insert("gnc_report".into(), report);
    Ok(h)
}
