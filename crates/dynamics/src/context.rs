//! Per-trajectory evaluation context: the out-of-range log, the trim warm start and trim
//! statistics. No allocation: evaluate millions of points with one context.

use crate::trim::{TrimResult, TrimStatus};
use crate::vehicle::OutOfRangeLog;

/// Where a trim failed (kept for the solve's report).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoTrimReport {
    /// Mach number.
    pub mach: f64,
    /// Angle of attack \[rad\].
    pub alpha_rad: f64,
    /// Deflection returned (at a limit) \[rad\].
    pub delta_e_rad: f64,
    /// Moment-coefficient residual left.
    pub residual: f64,
}

/// Trim statistics of a context.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrimStats {
    /// Trim solves.
    pub solves: u64,
    /// Aerodynamic evaluations spent in them.
    pub evaluations: u64,
    /// Solves with no trim inside the deflection limits.
    pub no_trim: u64,
    /// Largest |residual| among converged solves.
    pub worst_residual: f64,
    /// The last failure.
    pub last_no_trim: Option<NoTrimReport>,
}

/// Mutable state carried along a trajectory evaluation.
#[derive(Debug, Clone, Default)]
pub struct EvalContext {
    /// Out-of-range table evaluations.
    pub log: OutOfRangeLog,
    /// Warm start of the trim secant iteration (previous solution) \[rad\].
    pub delta_e_prev_rad: f64,
    /// Trim statistics.
    pub trim: TrimStats,
}

impl EvalContext {
    /// A fresh context.
    pub fn new() -> Self {
        Self::default()
    }

    pub(crate) fn record_trim(&mut self, t: &TrimResult, mach: f64, alpha: f64) {
        self.trim.solves += 1;
        self.trim.evaluations += t.evaluations as u64;
        match t.status {
            TrimStatus::Converged => {
                self.delta_e_prev_rad = t.delta_e_rad;
                self.trim.worst_residual = self.trim.worst_residual.max(t.residual.abs());
            }
            TrimStatus::NoTrim { .. } => {
                self.trim.no_trim += 1;
                self.trim.last_no_trim = Some(NoTrimReport {
                    mach,
                    alpha_rad: alpha,
                    delta_e_rad: t.delta_e_rad,
                    residual: t.residual,
                });
            }
        }
    }
}
