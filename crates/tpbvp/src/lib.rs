//! # hsv-tpbvp: generalized steepest-descent two-point boundary value solver
//!
//! A generic implementation of the Bryson-Denham steepest-descent method as
//! the seed (Draper 1991, sections V.A.3 and V.B.2.c, Eqs V.38-V.69) uses it:
//! forward integration of the state to a cutoff Omega = 0 (Eq V.40),
//! backward integration of the costate lambda (Eqs V.42-V.43) and of the
//! constraint adjoints Lambda (Eqs V.45-V.46), influence integrals and
//! switch-time terms (Eq V.47), and the corrections delta u and delta t_s
//! (Eqs V.54-V.56) for a requested cost change and constraint correction.
//! Dickmanns' min-H weighting (U = H_uu^-1 formed with lambda + Lambda nu,
//! after Gottlieb 1967) is the default. The crate knows nothing of vehicles.
//!
//! * [`Problem`]: the problem interface (slices, row-major matrices).
//! * [`ControlHistory`]: piecewise-linear control nodes that grow or shrink
//!   with the final time.
//! * [`integrate`]: RK4 and Dormand-Prince 5(4) with dense output and event
//!   location, used by both sweeps; [`Method::Rk4Discrete`] pairs the RK4
//!   forward sweep with its exact discrete adjoint.
//! * [`Sweep`]: the forward-backward sweep and first-order sensitivities.
//! * [`correction`]: influence integrals and Eqs V.54-V.56.
//! * [`solve`]: the iteration with step control, mesh refinement, penalty
//!   schedule, observer and typed errors.
//! * [`quasi_newton`]: optional L-BFGS acceleration of the cost part of the
//!   correction (off by default; an extension for ill-conditioned problems).
//!
//! Units: whatever the problem uses; the solver works in the problem's own
//! units and scales by the problem's [`Scales`].
//!
//! Data layout choice: the trait takes slices so that one monomorphised
//! solver serves any state dimension without const generics leaking into
//! the problem API; the sweep keeps every per-step vector in preallocated
//! flat buffers, so the RK4 hot loop allocates nothing (see
//! docs/BENCHMARKS.md, section hsv-tpbvp, for the measured sweep cost).

// Index loops mirror the row-major formulas of the seed; iterator rewrites
// would obscure them.
#![allow(clippy::needless_range_loop)]

pub mod control;
pub mod correction;
pub mod error;
pub mod integrate;
pub mod penalty;
pub mod problem;
pub mod quasi_newton;
pub mod solver;
pub mod sweep;

pub use control::ControlHistory;
pub use correction::{Correction, Influence, Weighting, Weights};
pub use error::{InputError, IntegrationError, SolveError};
pub use integrate::Method;
pub use penalty::Penalties;
pub use problem::{Problem, Scales};
pub use solver::{
    Guess, IterationRecord, Observer, PenaltySchedule, RejectionRecord, Solution, SolverOptions,
    solve, sweep_once,
};
pub use sweep::Sweep;
