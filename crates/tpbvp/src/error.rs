//! Typed errors of the sweep and the solver.

use thiserror::Error;

use crate::solver::Solution;

/// A forward or backward integration failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IntegrationError {
    /// The cutoff function is not negative at t = 0.
    #[error("cutoff function Omega(0, x0) = {omega} must be negative at the start")]
    CutoffAtStart {
        /// Omega(0, x0).
        omega: f64,
    },
    /// The cutoff Omega = 0 was not reached by the problem's maximum time.
    #[error("cutoff Omega = 0 not reached by t_max = {t_max}")]
    NoCutoff {
        /// The problem's maximum time.
        t_max: f64,
    },
    /// A state, costate or cost became NaN or infinite.
    #[error("non-finite value in the integration at t = {t}")]
    NonFinite {
        /// Time of the failure.
        t: f64,
    },
    /// The adaptive step size fell below its floor.
    #[error("step size {h} underflow at t = {t}")]
    StepSizeUnderflow {
        /// Time of the failure.
        t: f64,
        /// Step size reached.
        h: f64,
    },
    /// More steps than allowed.
    #[error("too many integration steps ({steps}) at t = {t}")]
    TooManySteps {
        /// Time reached.
        t: f64,
        /// Steps taken.
        steps: usize,
    },
    /// The trajectory meets the cutoff surface tangentially (Omegadot = 0),
    /// so the transversality conditions (Eqs V.43, V.46) are undefined.
    #[error("cutoff crossed tangentially at t = {t} (dOmega/dt = {omega_dot})")]
    GrazingCutoff {
        /// Cutoff time.
        t: f64,
        /// dOmega/dt at the cutoff.
        omega_dot: f64,
    },
}

/// Invalid solver input.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum InputError {
    /// A vector has the wrong length.
    #[error("{what}: length {got}, expected {expected}")]
    Length {
        /// Which input.
        what: &'static str,
        /// Length given.
        got: usize,
        /// Length required.
        expected: usize,
    },
    /// A value is outside its allowed range.
    #[error("{what} = {value} outside the allowed range {range}")]
    Range {
        /// Which input.
        what: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
}

/// A solve failed.
#[derive(Debug, Error)]
pub enum SolveError {
    /// Inputs are inconsistent with the problem.
    #[error("invalid input: {0}")]
    Input(#[from] InputError),
    /// The initial guess cannot be integrated.
    #[error("initial guess: {0}")]
    InitialGuess(IntegrationError),
    /// Every trial step failed or increased the merit function, `rejections`
    /// times in a row; `best` is the best iterate found.
    #[error(
        "step control failed at iteration {iteration}: {rejections} consecutive rejected steps (last cause: {cause}); best iterate has cost {best_cost} and constraint violation {best_violation}"
    )]
    StepFailure {
        /// Iteration at which the solver gave up.
        iteration: usize,
        /// Consecutive rejections.
        rejections: usize,
        /// Last reason for a rejection.
        cause: String,
        /// Cost of the best iterate.
        best_cost: f64,
        /// Scaled violation of the best iterate.
        best_violation: f64,
        /// The best iterate.
        best: Box<Solution>,
    },
}
