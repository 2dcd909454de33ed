//! The Dickmanns 3-D point-mass model (NASA TM X-64679, 1972): states, planet, aerodynamics,
//! rocket thrust, the Hamiltonian, adjoint equations, extremal controls and gradient-method terms.
//!
//! # Units
//! The crate's internal system: **ft, s, slug, lbf, rad** (the mass state `m` is in slug; the
//! seed's mass ratio is obtained by giving an initial mass of 1 and scaling `b`, `S`, `A_e`).
//!
//! # States, controls (seed Eqs 9-15)
//! `x = (U, chi_i, r, r_dot, Lambda, m, theta)` ([`State`] indices in [`ix`]): horizontal
//! inertial speed U [ft/s], inertial azimuth chi_i from north over east \[rad\], radius r \[ft\],
//! radial rate r_dot [ft/s], geocentric latitude Lambda \[rad\], mass m \[slug\], planet-fixed
//! longitude theta \[rad\]. `u = (C_L, mu, sigma, epsilon, b)` ([`Control`], indices in [`iu`]):
//! lift coefficient, aerodynamic bank angle \[rad\], thrust angle in the vertical plane through U
//! (positive up) \[rad\], thrust angle out of it (positive towards increasing chi_i) \[rad\], mass
//! flow [slug/s].
//!
//! # The state equations (derivation of what the OCR lost)
//! The seed's radius-normal frame g has x along U, z along the radius vector; we write force
//! components as `F = (F_x, F_y, F_z)` with x along U, y horizontal to the right of U (towards
//! increasing chi_i) and z UP. The inertial velocity is `v = U e_x + r_dot e_z`, so the inertial
//! angular momentum is `r U` (normal to the plane of r and v) and, for a point on a sphere
//! moving along a great circle, the heading changes as `chi_dot = (U/r) sin chi tan Lambda`.
//! Newton's law in the rotating g frame (its rotation rate is `(U/r)` about the normal to the
//! orbit plane plus `F_y/(m U)` about the radius) gives:
//!
//! ```text
//! U_dot      = -U r_dot / r                 + F_x / m                       (Eq 9)
//! chi_dot    =  U sin chi tan Lambda / r     + F_y / (m U)                   (Eq 10)
//! r_dot      =  r_dot                                                        (Eq 11)
//! r_ddot     =  U^2 / r - g(r, Lambda)       + F_z / m                       (Eq 12)
//! Lambda_dot =  U cos chi / r                                                (Eq 13)
//! m_dot      = -b                                                            (Eq 14)
//! theta_dot  =  U sin chi / (r cos Lambda) - omega                           (Eq 15)
//! ```
//!
//! The readable fragments of Eqs 9-10 (`-U r_dot/r + (T/m) cos eps cos sigma - (qS/m)[C_D cos
//! gamma_a cos dchi_a + C_L(cos mu sin gamma_a cos dchi_a + sin mu sin dchi_a)]`, `(U/r) sin
//! chi tan Lambda + T sin eps/(m U)`) agree with this form term by term.
//!
//! *Gravity.* Only the vertical component carries J2 (seed: "the J2 term is taken into account
//! in the vertical gravity component"), `g = (mu/r^2) [1 - J (a/r)^2 (3 sin^2 Lambda - 1)]`
//! with `J = (3/2) J2` (the seed's J is the factor of the radial derivative of the J2 potential;
//! see [`crate::gravity`]). The field is central, so angular momentum is conserved, but with
//! J2 it is not a gradient field, so energy is conserved only with J2 off (tested).
//!
//! *Shape (Eq 18).* `h = r - R_0 + dR(Lambda)`, `dR = a_2 Lambda^2 + a_3 |Lambda|^3`, the
//! third-order polynomial with zero slope at 0 and pi/2: with `L = pi/2` and `D` the
//! pole-equator difference, `a_2 = 3 D / L^2`, `a_3 = -2 D / L^3` (so `dR(L) = D`, `dR'(0) =
//! dR'(L) = 0`; the largest slope, at `Lambda = pi/4`, is `1.5 D / L`: with D = 21 km,
//! 20 km/rad, 0.18 deg against the sphere, the seed's "almost 0.2 deg"). `|Lambda|^3` keeps the
//! shape symmetric about the equator and C2.
//!
//! *Air-relative velocity (Eqs 1-7).* Winds are positive for north and east wind (blowing FROM
//! north / east), planet rotation adds `-r omega cos Lambda` to the east component:
//! `V_NS = U cos chi + W_NS`, `V_EW = U sin chi + W_EW - r omega cos Lambda`, `V_V = r_dot`
//! (no vertical wind). In g components, `v_a = (V_EW sin chi + V_NS cos chi, V_EW cos chi - V_NS
//! sin chi, r_dot) = (v1, v2, v3)`, `V_ah = |(v1, v2)|` (Eq 3), `sin gamma_a = v3/V`, `cos dchi_a
//! = v1/V_ah`, `sin dchi_a = v2/V_ah` (Eq 7).
//!
//! *Forces (Eq 8).* Drag along `-v_a/V`; lift `C_L q S (cos mu e_1 + sin mu e_2)` with
//! `e_1 = (-sin g cos dchi, -sin g sin dchi, cos g)` (up, in the vertical plane of v_a) and
//! `e_2 = (-sin dchi, cos dchi, 0)` (horizontal, to the right): these are the seed's `-n_1, -n_2,
//! n_3`. Thrust `T = b U_e - p_a A_e` (Eq 19) along `(cos eps cos sigma, sin eps, cos eps sin
//! sigma)`. Drag polar `C_D = C_D0 + C_1 C_L + C_2 C_L^2 + C_3 C_L^3` (Eq 16), coefficients
//! functions of Mach from 1-D tables (hsv-tables), optionally plus viscous-interaction
//! increments tabulated over `V'_inf = M sqrt(C / Re_L)` ([`ViscousInteraction`], Sutherland
//! viscosity; its f_x terms are in the num-dual checks). Ambient pressure is `p_a = rho a^2 / 1.4`
//! (the Standard's own relation, exact for every atmosphere of [`crate::atmosphere`]), so that
//! its altitude derivative follows from the density and speed-of-sound derivatives.
//!
//! # Hamiltonian (Eqs 20-28)
//! `H = lambda . f = H_I + H_T + H_A` ([`Hamiltonian`]). With the "primer" `p = (lambda_U/m,
//! lambda_chi/(m U), lambda_rdot/m)`, `H_T = T p . t_hat - lambda_m b` and `H_A = p . F_A`; the
//! seed's H1..H3 are `H1 = m p . v_a / V`, `H2 = -m p . e_1`, `H3 = -m p . e_2`, and
//! `H_A = -(q S/m)[C_D H1 + C_L (H2 cos mu + H3 sin mu)]` (Eqs 23-24).
//!
//! *Aligned path (Eqs 25-29)*: no rotation and no wind, `v_a = (U, 0, r_dot)`, `dchi_a = 0`,
//! `gamma_a = gamma_i = atan(r_dot/U)`: [`Dickmanns`] with [`Switches::aligned`] evaluates the
//! reduced equations (fewer terms, no square roots of the wind triangle).
//!
//! # Adjoints (Eqs 42-69, A-1..A-56)
//! `lambda_dot = -dH/dx` ([`Dickmanns::adjoint_rhs`]) is formed from the analytic f_x of
//! [`Dickmanns::eval`] (the seed's appendix partials written as the chain rule through
//! `(v1, v2, v3, V_ah, V, rho, a, Mach, g, h)`); `lambda_theta_dot = 0` (Eq 50: nothing depends
//! on longitude). Proven against num-dual gradients of the generic Hamiltonian
//! ([`Dickmanns::hamiltonian_generic`]) and Richardson finite differences (tests).
//!
//! # Extremal controls (Tables 1-3) and gradient terms (Eqs 72-74)
//! [`extremal`]: bang-bang mass flow from the switching function `SWT = U_e |p| - lambda_m`,
//! thrust along `+-p` (the primer vector), bank angle from `(p.e1, p.e2)` and C_L from the
//! roots of `dH/dC_L = 0` compared with the bounds 0 and C_L,max. [`Dickmanns::gradient_terms`]
//! gives G = f_u, H_u and H_uu.
//!
//! # Control-dependent state constraints (Eqs 76-90)
//! [`Constraint`]: heating rate and normal acceleration, the boundary lift coefficient from
//! `C = 0` and the boundary-arc adjoints ([`Dickmanns::boundary_adjoint_rhs`]).
//!
//! # Betts' shuttle reentry
//! [`BettsShuttle`]: the constants of `data/shuttle-reentry/` on this model (aligned path,
//! exponential atmosphere, polar and heating rate rewritten in C_L); the problem itself is
//! `hsv_problems::shuttle_reentry` (its heating limit as boundary arcs through
//! [`Constraint::boundary_cl_between`]) and its indirect refinement, shooting on these adjoints
//! with [`extremal`] controls, `hsv_problems::shuttle_shooting` (docs/DICKMANNS.md).
//!
//! # Switches (Tables 4-5)
//! [`Switches`]: oblateness, J2, rotation, atmosphere terms, thrust terms, aligned path; the
//! switching-function results of Table 5 ("on the C_L,max bound", thrust on/off) are returned
//! by [`extremal`] as [`AeroBound`] / [`FlowBound`]; flight on the heating or normal-acceleration
//! boundary is selected by calling [`Dickmanns::boundary_adjoint_rhs`] with that [`Constraint`].
//!
//! ```
//! use hsv_dynamics::dickmanns::{Dickmanns, State, Control};
//! let model = Dickmanns::example_vehicle();
//! let x = State::from([24_000.0, 0.5, 20_902_900.0 + 250_000.0, -300.0, 0.3, 6_000.0, 0.1]);
//! let u = Control::from([0.4, 0.2, 0.0, 0.0, 0.0]);
//! let e = model.eval(&x, &u);
//! assert!(e.f[0] < 0.0); // drag decelerates
//! ```

mod constraints;
mod control;
mod model;
mod shuttle;
#[cfg(test)]
mod tests;

pub use constraints::{Constraint, Heating};
pub use control::{AeroBound, Extremal, Extremize, FlowBound, extremal};
pub use model::{
    AirModel, Coefficient, Dickmanns, DickmannsError, Eval, GradientTerms, Hamiltonian, Polar,
    R_AIR_FT2_S2_R, Rocket, SUTHERLAND_BETA, SUTHERLAND_S_R, Shape, Switches, ViscousInteraction,
    Wind,
};
pub use shuttle::{BettsEnd, BettsShuttle};

/// Number of states.
pub const NX: usize = 7;
/// Number of controls.
pub const NU: usize = 5;
/// State vector `(U, chi_i, r, r_dot, Lambda, m, theta)`.
pub type State = nalgebra::SVector<f64, NX>;
/// Control vector `(C_L, mu, sigma, epsilon, b)`.
pub type Control = nalgebra::SVector<f64, NU>;

/// State indices.
pub mod ix {
    /// Horizontal inertial speed U [ft/s].
    pub const U: usize = 0;
    /// Inertial azimuth chi_i \[rad\].
    pub const CHI: usize = 1;
    /// Radius r \[ft\].
    pub const R: usize = 2;
    /// Radial rate r_dot [ft/s].
    pub const RDOT: usize = 3;
    /// Geocentric latitude Lambda \[rad\].
    pub const LAT: usize = 4;
    /// Mass m \[slug\].
    pub const M: usize = 5;
    /// Planet-fixed longitude theta \[rad\].
    pub const LON: usize = 6;
}

/// Control indices.
pub mod iu {
    /// Lift coefficient C_L [-].
    pub const CL: usize = 0;
    /// Bank angle mu \[rad\].
    pub const MU: usize = 1;
    /// Thrust angle in the vertical plane sigma \[rad\].
    pub const SIGMA: usize = 2;
    /// Thrust angle out of the vertical plane epsilon \[rad\].
    pub const EPS: usize = 3;
    /// Mass flow b [slug/s].
    pub const B: usize = 4;
}
