//! Betts' Space Shuttle maximum-crossrange reentry on the Dickmanns model: the constants of
//! `data/shuttle-reentry/betts_shuttle_max_crossrange.toml` (embedded), the polar and heating
//! rate rewritten in C_L, and the map between Betts' states `(h, phi, theta, v, gamma, psi)` and
//! the model's `(U, chi_i, r, r_dot, Lambda, m, theta)`.
//!
//! Betts' problem is spherical, non-rotating, calm and unpowered with an exponential
//! atmosphere: the model with oblateness, J2, rotation, wind and thrust off, and
//! [`AirModel::Exponential`]. Angle of attack enters only through `C_L = a0 + a1 alpha`
//! (alpha in degrees), so `alpha = (C_L - a0)/a1` and `C_D = b0 + b1 alpha + b2 alpha^2` is the
//! quadratic polar `C_D0 + C_1 C_L + C_2 C_L^2` with `C_D0 = b0 - b1 a0/a1 + b2 a0^2/a1^2`,
//! `C_1 = b1/a1 - 2 b2 a0/a1^2`, `C_2 = b2/a1^2`; the heating factor `q_a(alpha)` (a cubic in
//! alpha) is likewise a cubic in C_L. Betts' bank angle beta is the model's mu; with
//! `U = v cos gamma`, `r_dot = v sin gamma`, `chi_i = psi` his equations are the model's
//! (tested). The speed of sound only scales Mach, on which nothing depends here.

use serde::Deserialize;

use super::State;
use super::constraints::{Constraint, Heating};
use super::model::{
    AirModel, Coefficient, Dickmanns, DickmannsError, Polar, Rocket, Shape, Switches,
};

const TOML: &str =
    include_str!("../../../../data/shuttle-reentry/betts_shuttle_max_crossrange.toml");

#[derive(Deserialize)]
struct File {
    planet: PlanetT,
    atmosphere: AtmT,
    vehicle: VehicleT,
    heating: HeatT,
    initial: EndT,
    #[serde(rename = "final")]
    final_: EndT,
    bounds: BoundsT,
    expected: ExpectedT,
}
#[derive(Deserialize)]
struct PlanetT {
    earth_radius_ft: f64,
    mu_ft3_per_s2: f64,
    g0_ft_per_s2: f64,
}
#[derive(Deserialize)]
struct AtmT {
    rho0_slug_per_ft3: f64,
    scale_height_ft: f64,
}
#[derive(Deserialize)]
struct Lin {
    a0: f64,
    a1: f64,
}
#[derive(Deserialize)]
struct Quad {
    b0: f64,
    b1: f64,
    b2: f64,
}
#[derive(Deserialize)]
struct Cubic {
    c0: f64,
    c1: f64,
    c2: f64,
    c3: f64,
}
#[derive(Deserialize)]
struct VehicleT {
    weight_lb: f64,
    reference_area_ft2: f64,
    cl: Lin,
    cd: Quad,
}
#[derive(Deserialize)]
struct HeatT {
    q_a: Cubic,
    limit_btu_per_ft2_s: f64,
}
#[derive(Deserialize, Clone, Copy)]
struct EndT {
    h_ft: f64,
    #[serde(default)]
    theta_deg: f64,
    v_ft_per_s: f64,
    gamma_deg: f64,
    #[serde(default)]
    psi_deg: f64,
}
#[derive(Deserialize)]
struct BoundsT {
    alpha_deg: [f64; 2],
    beta_deg: [f64; 2],
}
#[derive(Deserialize)]
struct Res {
    t_f_s: f64,
    theta_f_deg: f64,
}
#[derive(Deserialize)]
struct ExpectedT {
    unconstrained: Res,
    heating_limited: Res,
}

/// One end of the trajectory in Betts' variables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BettsEnd {
    /// Altitude \[ft\].
    pub h_ft: f64,
    /// Latitude \[deg\].
    pub theta_deg: f64,
    /// Speed [ft/s].
    pub v_ft_s: f64,
    /// Flight-path angle \[deg\].
    pub gamma_deg: f64,
    /// Azimuth \[deg\].
    pub psi_deg: f64,
}

/// The shuttle problem's constants on the Dickmanns model.
#[derive(Debug, Clone)]
pub struct BettsShuttle {
    /// The model (spherical, non-rotating, calm, unpowered, exponential atmosphere).
    pub model: Dickmanns,
    /// Vehicle mass \[slug\].
    pub mass_slug: f64,
    /// C_L = a0 + a1 alpha_deg.
    pub cl_alpha: [f64; 2],
    /// alpha bounds \[deg\].
    pub alpha_bounds_deg: [f64; 2],
    /// Bank bounds \[deg\].
    pub bank_bounds_deg: [f64; 2],
    /// Heating-rate limit as a constraint on the model.
    pub heating: Constraint,
    /// Initial conditions.
    pub initial: BettsEnd,
    /// Final conditions (h, v, gamma).
    pub final_: BettsEnd,
    /// Published optimum (t_f \[s\], final latitude \[deg\]) without and with the heating limit.
    pub expected: [(f64, f64); 2],
}

/// Coefficients of `p(A + B c)` as a polynomial in c, for p of degree <= 3.
fn compose(p: [f64; 4], a: f64, b: f64) -> [f64; 4] {
    [
        p[0] + p[1] * a + p[2] * a * a + p[3] * a * a * a,
        p[1] * b + 2.0 * p[2] * a * b + 3.0 * p[3] * a * a * b,
        p[2] * b * b + 3.0 * p[3] * a * b * b,
        p[3] * b * b * b,
    ]
}

impl BettsShuttle {
    /// The embedded problem constants.
    pub fn load() -> Result<Self, DickmannsError> {
        let f: File = toml::from_str(TOML).map_err(|e| DickmannsError::Data {
            file: "data/shuttle-reentry/betts_shuttle_max_crossrange.toml",
            message: e.to_string(),
        })?;
        let Lin { a0, a1 } = f.vehicle.cl;
        let Quad { b0, b1, b2 } = f.vehicle.cd;
        // alpha = A + B C_L
        let (a, b) = (-a0 / a1, 1.0 / a1);
        let cd = compose([b0, b1, b2, 0.0], a, b);
        let q = &f.heating.q_a;
        let qa = compose([q.c0, q.c1, q.c2, q.c3], a, b);
        let model = Dickmanns {
            mu_ft3_s2: f.planet.mu_ft3_per_s2,
            j2: 0.0,
            r_j2_ft: f.planet.earth_radius_ft,
            omega_rad_s: 0.0,
            shape: Shape {
                r0_ft: f.planet.earth_radius_ft,
                a2_ft: 0.0,
                a3_ft: 0.0,
            },
            air: AirModel::Exponential {
                rho0_slug_ft3: f.atmosphere.rho0_slug_per_ft3,
                scale_height_ft: f.atmosphere.scale_height_ft,
                speed_of_sound_ft_s: 1000.0,
            },
            polar: Polar {
                c: [
                    Coefficient::Const(cd[0]),
                    Coefficient::Const(cd[1]),
                    Coefficient::Const(cd[2]),
                    Coefficient::Const(cd[3]),
                ],
                cl_max: Coefficient::Const(a0 + a1 * f.bounds.alpha_deg[1]),
                viscous: None,
            },
            wind: None,
            rocket: Rocket {
                exit_velocity_ft_s: 0.0,
                exit_area_ft2: 0.0,
                b_min_slug_s: 0.0,
                b_max_slug_s: 0.0,
            },
            s_ref_ft2: f.vehicle.reference_area_ft2,
            switches: Switches {
                oblateness: false,
                j2: false,
                rotation: false,
                atmosphere: true,
                thrust: false,
                aligned: true,
            },
        };
        model.validate()?;
        let end = |e: EndT| BettsEnd {
            h_ft: e.h_ft,
            theta_deg: e.theta_deg,
            v_ft_s: e.v_ft_per_s,
            gamma_deg: e.gamma_deg,
            psi_deg: e.psi_deg,
        };
        Ok(Self {
            model,
            mass_slug: f.vehicle.weight_lb / f.planet.g0_ft_per_s2,
            cl_alpha: [a0, a1],
            alpha_bounds_deg: f.bounds.alpha_deg,
            bank_bounds_deg: f.bounds.beta_deg,
            heating: Constraint::Heating(Heating {
                k: 17_700.0,
                n_rho: 0.5,
                m_vel: 3.07,
                v_ref_ft_s: 1e4,
                q: qa,
                limit: f.heating.limit_btu_per_ft2_s,
            }),
            initial: end(f.initial),
            final_: end(f.final_),
            expected: [
                (
                    f.expected.unconstrained.t_f_s,
                    f.expected.unconstrained.theta_f_deg,
                ),
                (
                    f.expected.heating_limited.t_f_s,
                    f.expected.heating_limited.theta_f_deg,
                ),
            ],
        })
    }

    /// The model state of Betts' `(h, phi, theta, v, gamma, psi)` (angles in rad).
    pub fn state(&self, h: f64, phi: f64, theta: f64, v: f64, gamma: f64, psi: f64) -> State {
        State::from([
            v * gamma.cos(),
            psi,
            self.model.shape.r0_ft + h,
            v * gamma.sin(),
            theta,
            self.mass_slug,
            phi,
        ])
    }

    /// Betts' `(h, phi, theta, v, gamma, psi)` of a model state.
    pub fn betts(&self, x: &State) -> [f64; 6] {
        let v = x[0].hypot(x[3]);
        [
            x[2] - self.model.shape.r0_ft,
            x[6],
            x[4],
            v,
            x[3].atan2(x[0]),
            x[1],
        ]
    }

    /// Lift coefficient of an angle of attack \[deg\].
    pub fn cl_of_alpha_deg(&self, alpha_deg: f64) -> f64 {
        self.cl_alpha[0] + self.cl_alpha[1] * alpha_deg
    }
}
