//! Translational equations of motion over a rotating spherical Earth, in the LVLH
//! north-east-down frame of the seed's figure V-4 with Earth-relative velocity components.
//! These are the seed's lost Eqs V.19 (9-state) and V.70 (7-state), re-derived here.
//!
//! # Derivation
//! Position: radius `r`, longitude `nu` (`x_2`), geocentric latitude `mu` (`x_3`). Frame 1-2-3 =
//! north, east, down at the vehicle. Earth-relative velocity `v = v1 n + v2 e + v3 d`.
//!
//! *Kinematics.* `R = -r d`, and the frame turns relative to the Earth with the transport rate
//! `w_en = (nu' cos mu, -mu', -nu' sin mu)` (NED). Equating `dR/dt|_Earth = v` gives
//! `r' = -v3`, `mu' = v1 / r`, `nu' = v2 / (r cos mu)`, so `w_en = (v2/r, -v1/r, -v2 tan(mu)/r)`.
//!
//! *Dynamics.* In the Earth frame (rate `W = w_e (cos mu, 0, -sin mu)` in NED):
//! `a_I = dv/dt|_Earth + 2 W x v + W x (W x R)`, and `dv/dt|_Earth = v'_NED + w_en x v`, so
//! `v'_NED = F/m + g - w_en x v - 2 W x v - W x (W x R)` with
//! * `-w_en x v = ((v1 v3 - v2^2 tan mu)/r, (v1 v2 tan mu + v2 v3)/r, -(v1^2 + v2^2)/r)` (transport),
//! * `-2 W x v = w_e (-2 v2 sin mu, 2 (v1 sin mu + v3 cos mu), -2 v2 cos mu)` (Coriolis),
//! * `-W x (W x R) = w_e^2 r (-sin mu cos mu, 0, -cos^2 mu)` (centripetal).
//!
//! Hence (Eq V.70 rows 1-6; V.19 adds `theta' = q`, `q' = M_q / I_yy`):
//! ```text
//! r'  = -v3
//! nu' = v2 / (r cos mu)
//! mu' = v1 / r
//! v1' = F1/m + g_n + (v1 v3 - v2^2 tan mu)/r - 2 w_e v2 sin mu - r w_e^2 sin mu cos mu
//! v2' = F2/m       + (v1 v2 tan mu + v2 v3)/r + 2 w_e (v1 sin mu + v3 cos mu)
//! v3' = F3/m + g_d - (v1^2 + v2^2)/r - 2 w_e v2 cos mu - r w_e^2 cos^2 mu
//! m'  = -(Q C_T / Isp_a + Phi_R T_R / Isp_R) / g0          [slug/s]
//! ```
//! with `g_d = mu_e / r^2`, `g_n = 0` for the seed's field (`F_g = mu_e m / r^2` in `F3`, Eq V.90)
//! and `F = (F1, F2, F3)` from Eqs V.73-V.75.
//!
//! *Check against the appendix.* Differentiating with respect to latitude gives exactly the
//! seed's Eq B.6 column: `nu'`: `v2 sin mu / (r cos^2 mu)`;
//! `v1'`: `-v2^2/(r cos^2 mu) - 2 w_e v2 cos mu - r w_e^2 cos 2mu`; `v2'`: `v1 v2/(r cos^2 mu) + 2 w_e (v1 cos mu - v3 sin mu)`; `v3'`:
//! `2 w_e v2 sin mu + r w_e^2 sin 2mu` — which fixes the signs of every Coriolis and centripetal
//! term; the appendix columns B.2 (longitude: forces only) and B.7 (mass: `F/m` only) agree too.
//! The tests integrate an unpowered trajectory both with these equations and in inertial
//! Cartesian coordinates (agreement 1e-8 after 1000 s) and check inertial energy and angular
//! momentum conservation over an orbit.

use num_dual::DualNum;

/// Scalars the models are generic over: `f64` and num-dual's dual numbers.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// The dual part of `x` alone (`x - re(x)`), for lifting f64 partials into dual numbers.
#[inline]
pub(crate) fn dpart<D: Scalar>(x: D) -> D {
    x - D::from(x.re())
}

/// Rows r', nu', mu', v1', v2', v3' for the specific-force-plus-gravity components
/// `(a_n, a_e, a_d)` (per unit mass), rotation rate `w` [rad/s].
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn translational<D: Scalar>(
    r: D,
    lat: D,
    v1: D,
    v2: D,
    v3: D,
    a_n: D,
    a_e: D,
    a_d: D,
    w: f64,
) -> [D; 6] {
    let (s, c) = (lat.sin(), lat.cos());
    let t = s / c;
    let ir = r.recip();
    [
        -v3,
        v2 * ir / c,
        v1 * ir,
        a_n + (v1 * v3 - v2 * v2 * t) * ir - v2 * s * (2.0 * w) - r * s * c * (w * w),
        a_e + (v1 * v2 * t + v2 * v3) * ir + (v1 * s + v3 * c) * (2.0 * w),
        a_d - (v1 * v1 + v2 * v2) * ir - v2 * c * (2.0 * w) - r * c * c * (w * w),
    ]
}

/// Analytic partials of the kinematic, transport, Coriolis and centripetal terms of
/// [`translational`] (everything except `a_n, a_e, a_d`): rows r', nu', mu', v1', v2', v3';
/// columns (r, lat, v1, v2, v3).
#[inline]
pub fn translational_partials(
    r: f64,
    lat: f64,
    v1: f64,
    v2: f64,
    v3: f64,
    w: f64,
) -> [[f64; 5]; 6] {
    let (s, c) = lat.sin_cos();
    let t = s / c;
    let ir = 1.0 / r;
    let ir2 = ir * ir;
    let sec2 = 1.0 / (c * c);
    let w2 = w * w;
    [
        [0.0, 0.0, 0.0, 0.0, -1.0],
        [-v2 * ir2 / c, v2 * s * ir * sec2, 0.0, ir / c, 0.0],
        [-v1 * ir2, 0.0, ir, 0.0, 0.0],
        [
            -(v1 * v3 - v2 * v2 * t) * ir2 - w2 * s * c,
            -v2 * v2 * ir * sec2 - 2.0 * w * v2 * c - r * w2 * (c * c - s * s),
            v3 * ir,
            -2.0 * v2 * t * ir - 2.0 * w * s,
            v1 * ir,
        ],
        [
            -(v1 * v2 * t + v2 * v3) * ir2,
            v1 * v2 * ir * sec2 + 2.0 * w * (v1 * c - v3 * s),
            v2 * t * ir + 2.0 * w * s,
            (v1 * t + v3) * ir,
            v2 * ir + 2.0 * w * c,
        ],
        [
            (v1 * v1 + v2 * v2) * ir2 - w2 * c * c,
            2.0 * w * v2 * s + 2.0 * r * w2 * s * c,
            -2.0 * v1 * ir,
            -2.0 * v2 * ir - 2.0 * w * c,
            0.0,
        ],
    ]
}
