//! Evaluation options: the interpolation scheme, the node-slope rule and the
//! per-axis out-of-range policy.

use crate::MAX_DIMS;

/// Interpolation scheme. All schemes return the value and the full gradient
/// in one fused pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scheme {
    /// The seed's dimension reduction (Draper 1991, section V.A.2, Fig. V-1):
    /// 1-D cubic Hermite splines along the first axis on the 2^(N-1) cell
    /// edges, the other axes' node slopes linearly interpolated along each
    /// spline; repeat along the next axis until one spline remains. Uses the
    /// node values and first slopes only. Its derivative along axis `k < N-1`
    /// jumps across cell faces normal to axis `k` (the linearly interpolated
    /// slopes change slope from cell to cell), contrary to the seed's claim
    /// of smooth first derivatives; see the crate README for the measured jump.
    Draper,
    /// Tensor-product cubic Hermite with the cross derivatives at every node:
    /// C1 everywhere. The default.
    #[default]
    TensorHermite,
    /// Multilinear interpolation (C0), for the seed's spline-versus-linear
    /// sensitivity study (section V.C.2.e).
    Linear,
}

/// Rule for the node slopes precomputed at build time (and, by applying the
/// same 1-D operator successively along each axis, the cross derivatives
/// needed by [`Scheme::TensorHermite`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Slopes {
    /// The seed's rule: at interior nodes the secant through the two
    /// neighbours (Eq. V.1), at the ends the last interval's slope (Eq. V.2).
    #[default]
    Draper,
    /// Fritsch-Carlson (1980) monotone slopes: start from the Eq. V.1/V.2
    /// slopes, set a slope to zero at local extrema and where a neighbouring
    /// secant vanishes, and scale slope pairs back into the circle
    /// `alpha^2 + beta^2 <= 9`. No overshoot for monotone data (e.g. the
    /// Isp step near Mach 3.5).
    MonotoneFritschCarlson,
}

/// What to do with a coordinate outside its axis' range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Extrapolate {
    /// Use the nearest boundary value (derivative along that axis is 0). Default.
    #[default]
    Clamp,
    /// Continue along the tangent at the boundary: the boundary value plus the
    /// boundary slope times the distance (Hermite schemes; with several axes out,
    /// the tensor product of these tangents); the end cell's
    /// linear function for [`Scheme::Linear`].
    LinearExtrapolate,
    /// Return [`crate::TableError::OutOfRange`].
    Error,
}

/// Options fixed when a [`crate::Table`] is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TableOptions {
    /// Interpolation scheme.
    pub scheme: Scheme,
    /// Node-slope rule (ignored by [`Scheme::Linear`]).
    pub slopes: Slopes,
    /// Out-of-range policy per axis (entries beyond the table's axis count are ignored).
    pub extrapolate: [Extrapolate; MAX_DIMS],
}

impl TableOptions {
    /// Options with the given scheme and the defaults otherwise.
    pub fn scheme(scheme: Scheme) -> TableOptions {
        TableOptions {
            scheme,
            ..TableOptions::default()
        }
    }

    /// Set the scheme.
    pub fn with_scheme(mut self, scheme: Scheme) -> TableOptions {
        self.scheme = scheme;
        self
    }

    /// Set the slope rule.
    pub fn with_slopes(mut self, slopes: Slopes) -> TableOptions {
        self.slopes = slopes;
        self
    }

    /// Set the out-of-range policy of every axis.
    pub fn with_extrapolate_all(mut self, e: Extrapolate) -> TableOptions {
        self.extrapolate = [e; MAX_DIMS];
        self
    }

    /// Set the out-of-range policy of axis `axis` (no effect if `axis >= MAX_DIMS`).
    pub fn with_extrapolate(mut self, axis: usize, e: Extrapolate) -> TableOptions {
        if axis < MAX_DIMS {
            self.extrapolate[axis] = e;
        }
        self
    }
}
