//! # hsv-tables: N-D cubic Hermite tables with fused gradients
//!
//! Aerodynamic and propulsion data of a hypersonic vehicle come as tables
//! over 1 to 6 independent variables (Mach, angle of attack, equivalence
//! ratio, ...). This crate holds such tables and evaluates them, value and
//! full gradient in one fused pass, with three schemes:
//!
//! * [`Scheme::Draper`]: the dimension-reduction cubic Hermite of the seed
//!   (Draper 1991, section V.A.2, Fig. V-1) with node slopes by Eqs. V.1-V.2;
//! * [`Scheme::TensorHermite`] (default): the tensor-product cubic Hermite
//!   with cross derivatives, C1 everywhere;
//! * [`Scheme::Linear`]: multilinear, for the seed's spline-versus-linear
//!   sensitivity study (section V.C.2.e).
//!
//! Node slopes ([`Slopes`]) are precomputed once, either by the seed's
//! secant rule or monotone (Fritsch-Carlson), and stored contiguously next
//! to the values. Uniform axes get an O(1) cell lookup; non-uniform ones an
//! O(1) bucket lookup plus a short scan (hinted in batches). Points outside an axis are clamped,
//! extrapolated along the boundary tangent, or rejected, per axis
//! ([`Extrapolate`]); every evaluation reports which axes were out of range.
//! A single evaluation allocates nothing; [`Table`] is `Send + Sync` and
//! cheap to clone (`Arc`).
//!
//! The kernels are generic over the scalar ([`Real`]): `f64` for speed, or a
//! num-dual number to differentiate exactly the code that runs. On x86_64
//! CPUs with AVX2 (detected at run time; `HSV_TABLES_SIMD=0` turns it off)
//! the kernels run through an AVX2 instantiation, and the 3-D tensor and
//! Draper schemes in `f64` through dedicated intrinsics kernels; both perform the same
//! operations in the same order as the baseline code (no FMA), so results
//! are the same bits on every x86_64 machine. A 3-D tensor [`MultiTable`]
//! whose last axis is degenerate (data constant along it, detected at build
//! time) runs from 2-D cell blocks, with the 3-D kernel's bits up to the
//! sign of an exact zero; [`TablePair`] evaluates two such tables sharing
//! their first and last axes with one set of weights.
//!
//! Units: the crate is unit-agnostic; axis and variable names carry the
//! units (`alpha_deg`), and derivatives are per unit of the axis.
//!
//! Files ([`TableSet::load`]): CSV long form or TOML; see the crate README.
//!
//! ```
//! use hsv_tables::{Extrapolate, Scheme, TableOptions, TableSet};
//! let csv = "# axes: mach, alpha_deg\n\
//!            mach,alpha_deg,cl\n\
//!            1,0,0.0\n1,4,0.2\n2,0,0.0\n2,4,0.1\n";
//! let set = TableSet::from_csv_str(csv, "cl.csv").unwrap();
//! let opts = TableOptions::scheme(Scheme::TensorHermite).with_extrapolate_all(Extrapolate::Clamp);
//! let cl = set.table("cl", opts).unwrap();
//! let mut grad = [0.0; 2];
//! let e = cl.eval_grad(&[1.5, 2.0], &mut grad).unwrap();
//! assert!((e.value - 0.075).abs() < 1e-12);
//! // Mach 2.5 is beyond the table: clamped, and reported.
//! let e = cl.eval(&[2.5, 2.0]).unwrap();
//! assert!(e.out_of_range.contains(0) && !e.out_of_range.contains(1));
//! ```

// Numeric kernels index several arrays in lockstep; explicit index loops
// are clearer there (and unroll better) than zipped iterators.
#![allow(clippy::needless_range_loop)]
#![deny(missing_docs)]

mod analysis;
mod axis;
mod csv;
mod degenerate;
mod error;
mod kernel;
mod multi;
mod options;
mod pair;
mod set;
pub mod slopes;
mod table;
mod toml_form;

pub use analysis::{CurvatureJump, FaceJump, curvature_jumps, face_derivative_jumps};
pub use axis::Axis;
pub use error::{BuildFault, ParseFault, TableError};
pub use kernel::Real;
pub use multi::{LastAxisCubic, LastAxisSection, MultiTable, SECTION_MAX_VARS};
pub use options::{Extrapolate, Scheme, Slopes, TableOptions};
pub use pair::TablePair;
pub use set::TableSet;
pub use table::{AxisMask, BatchOut, Eval, PARALLEL_THRESHOLD, Table};

/// Largest number of axes a table may have.
pub const MAX_DIMS: usize = 6;
