//! Re-optimization (issue 8, capability 2): each sample's leg re-solved by the leg's own solver
//! ([`hsv_tpbvp::solve`], the nominal's options) under the sample's dispersions, warm-started
//! from the nominal's control history: the distribution of the minimum propellant a perfect
//! re-planner would reach, with the iterations and the converged flag of each solve.
//!
//! The solve's problem is the replay problem ([`super::replay`]): the nominal leg's costs,
//! cutoff and control law (lag, Q hold sensing the true Q) over the dispersed vehicle
//! ([`hsv_dynamics::dispersion::Dispersed`]) and the sample's density ratio `k(h)`, with the
//! terminal constraints on the true Q and dQ/dt, and the running cost (leg 2's
//! `K_Q (Q - Q_ref)^2`, Eq V.107) and path constraints (leg 1's `Q <= Q_D`, the heat-flux
//! limit) in the true air `(k rho, k' rho + k rho')`, so that a re-planned sample holds the
//! dynamic pressure it really flies. Its Jacobians are the leg's analytic ones over
//! the dispersed model plus the density ratio's altitude slope
//! ([`hsv_dynamics::dispersion::density_ratio_partial`]), checked against finite differences
//! (`crates/cli/tests/study.rs`). The mesh is the nominal's final mesh (no refinement).
//!
//! A solve stopped by its step control gives its best iterate, not converged (as the legs'
//! own solves do), like one that reaches the iteration limit; other solver errors are the
//! sample's failure.
//!
//! With a zero dispersion the warm start is the nominal's converged solution: the solve stops
//! at iteration 0 when the nominal met the tolerances on this mesh, and returns the nominal's
//! cost exactly (tested).

use hsv_tpbvp::{Guess, Problem, SolverOptions, Sweep};
use serde::{Deserialize, Serialize};

use super::Nominal;
use super::dispersion::Sample;
use super::replay::{self, MAX_STEPS, Outcome, Replay};
use crate::legs::LegProblem;

fn d_iters() -> usize {
    20
}

/// `[study.reoptimize]`: the re-solve's settings.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReoptimizeSettings {
    /// Iteration limit of each re-solve, [0, 10,000] (default 20).
    #[serde(default = "d_iters")]
    pub max_iterations: usize,
}

impl Default for ReoptimizeSettings {
    fn default() -> Self {
        ReoptimizeSettings {
            max_iterations: d_iters(),
        }
    }
}

/// The figures of one re-solve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SolveFigures {
    /// Accepted iterations.
    pub iterations: usize,
    /// Converged to the nominal's tolerances.
    pub converged: bool,
    /// Total cost J \[lb\] (propellant, penalties, smoothing).
    pub cost_lb: f64,
    /// Optimality measure at the stop relative to the leg's cost scale (converged below the
    /// nominal's `tol_optimality`, with the constraints met): how far from a stationary point
    /// a solve that did not converge stopped.
    pub optimality: f64,
    /// Wall time of the solve \[s\].
    pub wall_s: f64,
}

/// Re-solve leg `p` under the dispersions of `sample` from the nominal's controls; returns the
/// re-solved trajectory's figures (flown by the same forward integration as the other modes)
/// and the solve's.
pub fn resolve(
    p: &LegProblem,
    nominal: &Nominal,
    s: &ReoptimizeSettings,
    sample: &Sample,
) -> Result<(Outcome, SolveFigures), String> {
    let r = Replay::new(p, sample);
    let mut opts = nominal.options.clone().unwrap_or_else(|| SolverOptions {
        method: nominal.method,
        ..SolverOptions::default()
    });
    opts.method = nominal.method;
    opts.max_iterations = s.max_iterations;
    opts.refinements = 0;
    let guess = Guess {
        controls: nominal.controls.clone(),
        switches: vec![],
        params: vec![],
    };
    let sol = match hsv_tpbvp::solve(&r, guess, &opts, &mut ()) {
        Ok(s) => s,
        // as the legs' own solves (`legs::solve_setup`): when the step control stops (at the
        // merit's rounding floor, typically), its best iterate is the result, not converged;
        // the same as reaching the iteration limit (the record's `solve_converged` is false,
        // its `solve_iterations` below the limit)
        Err(hsv_tpbvp::SolveError::StepFailure { best, .. }) => *best,
        Err(e) => return Err(e.to_string()),
    };
    let figures = SolveFigures {
        iterations: sol.iterations,
        converged: sol.converged,
        cost_lb: sol.cost,
        optimality: sol.optimality / p.cost_ref_lb,
        wall_s: sol.wall_s,
    };
    // fly the re-solved controls (fresh context) for the same figures as the other modes
    let r = Replay::new(p, sample);
    let mut ctrl = sol.controls.clone();
    let pen = vec![1.0; r.n_inequalities()];
    let mut sweep = Sweep::new(&r);
    sweep
        .forward(&r, &mut ctrl, &[], &[], &pen, nominal.method, MAX_STEPS)
        .map_err(|e| e.to_string())?;
    let nb = sweep.n_boundaries();
    let xf = sweep.state(nb - 1).to_vec();
    let qdot_end = r.qdot_true(&xf);
    Ok((
        replay::outcome(p, &sweep, r.x0[6], |x| r.q_true_value(x), qdot_end),
        figures,
    ))
}
