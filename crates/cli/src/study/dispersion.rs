//! Drawing one sample's dispersions from (study seed, sample index) alone.
//!
//! Sample `i` uses its own ChaCha8 generator: seeded with the study seed, on stream `i`
//! (`rand_chacha`'s 2^64 independent streams), so a sample does not depend on how many samples
//! are run, in which order, or on which thread. Every perturbation consumes a fixed number of
//! draws whatever its configuration (one Gaussian for its constant part, then [`MODES`]
//! (Gaussian wavenumber, uniform phase) pairs, whether its field is on or not), in a fixed
//! order (CL, CD, Cm: relative then additive; CT; Isp; density; initial state), so switching
//! one dispersion on or off leaves the others' values unchanged.
//!
//! Random functions of Mach (and of altitude for the density ratio) are sums of [`MODES`]
//! random Fourier modes (random Fourier features): amplitude `sigma sqrt(2/K)`, wavenumber
//! `w ~ N(0, 1/l^2)`, phase `U(0, 2 pi)`, i.e. a zero-mean field of variance `sigma^2` with the
//! Gaussian correlation `exp(-d^2 / (2 l^2))` at separation `d` (`l` the stated correlation
//! length), smooth with an analytic derivative ([`hsv_dynamics::dispersion::Perturbation`]).
//! Gaussian variates: Box-Muller on the generator's uniform doubles. For speed each field is
//! then tabulated ([`Perturbation::tabulate`]: cubic Hermite through the exact values and
//! slopes, [`KNOTS_PER_CORR_LENGTH`] knots per correlation length, over [`MACH_RANGE`] and
//! [`ALTITUDE_RANGE_FT`]; the summed modes outside).

use hsv_dynamics::dispersion::{
    CoefficientDispersion, FourierMode, Perturbation, VehicleDispersion,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::config::{AeroDispersion, RelativeDispersion, StudySection};

/// Fourier modes per random field.
pub const MODES: usize = 16;

/// The dispersions of one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Sample index.
    pub index: u64,
    /// Aerodynamic and propulsion dispersions (functions of Mach).
    pub vehicle: VehicleDispersion,
    /// Density ratio minus one, against geometric altitude \[ft\].
    pub density: Perturbation,
    /// Initial altitude error \[ft\].
    pub altitude_ft: f64,
    /// Initial speed error [ft/s].
    pub speed_ft_s: f64,
    /// Initial flight-path angle error \[rad\].
    pub flight_path_rad: f64,
    /// Initial mass error \[lb\].
    pub mass_lb: f64,
}

impl Sample {
    /// No dispersion at all.
    pub fn zero(index: u64) -> Self {
        Sample {
            index,
            vehicle: VehicleDispersion::default(),
            density: Perturbation::default(),
            altitude_ft: 0.0,
            speed_ft_s: 0.0,
            flight_path_rad: 0.0,
            mass_lb: 0.0,
        }
    }
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// `bias + sigma N(0,1)` plus a field of standard deviation `field_sigma` and correlation
/// length `ell`; always consumes one Gaussian, then [`MODES`] (Gaussian, uniform) pairs.
fn perturbation(
    rng: &mut ChaCha8Rng,
    bias: f64,
    sigma: f64,
    field_sigma: f64,
    ell: f64,
) -> Perturbation {
    let constant = bias + sigma * gauss(rng);
    let amp = field_sigma * (2.0 / MODES as f64).sqrt();
    let mut modes = Vec::new();
    for _ in 0..MODES {
        let w = gauss(rng);
        let ph = std::f64::consts::TAU * rng.random::<f64>();
        if field_sigma > 0.0 {
            modes.push(FourierMode {
                amplitude: amp,
                wavenumber: w / ell,
                phase: ph,
            });
        }
    }
    Perturbation::from_modes(constant, modes)
}

/// Mach range of the tabulated Mach fields.
pub const MACH_RANGE: (f64, f64) = (0.0, 30.0);
/// Altitude range of the tabulated density field \[ft\].
pub const ALTITUDE_RANGE_FT: (f64, f64) = (-5_000.0, 400_000.0);
/// Knot spacing of the tabulated fields, in correlation lengths (cubic Hermite through the
/// exact values and slopes: relative error below ~1e-6 of the field's sigma).
pub const KNOTS_PER_CORR_LENGTH: f64 = 16.0;
/// Most knots of one tabulated field (beyond: summed modes).
pub const MAX_KNOTS: usize = 100_000;

fn mach_field(p: Perturbation, ell: f64) -> Perturbation {
    p.tabulate(
        MACH_RANGE.0,
        MACH_RANGE.1,
        ell / KNOTS_PER_CORR_LENGTH,
        MAX_KNOTS,
    )
}

fn aero(rng: &mut ChaCha8Rng, a: &AeroDispersion) -> CoefficientDispersion {
    let ell = a.mach_corr_length;
    CoefficientDispersion {
        relative: mach_field(
            perturbation(rng, a.bias_frac, a.sigma_frac, a.mach_field_sigma_frac, ell),
            ell,
        ),
        additive: mach_field(
            perturbation(
                rng,
                a.additive_bias,
                a.additive_sigma,
                a.additive_mach_field_sigma,
                ell,
            ),
            ell,
        ),
    }
}

fn relative(rng: &mut ChaCha8Rng, a: &RelativeDispersion) -> Perturbation {
    let ell = a.mach_corr_length;
    mach_field(
        perturbation(rng, a.bias_frac, a.sigma_frac, a.mach_field_sigma_frac, ell),
        ell,
    )
}

/// Draw sample `index` of the study `s` (a pure function of `s.seed`, `index` and the
/// dispersion fields).
pub fn draw(s: &StudySection, index: u64) -> Sample {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    rng.set_stream(index);
    let cl = aero(&mut rng, &s.cl);
    let cd = aero(&mut rng, &s.cd);
    let cm = aero(&mut rng, &s.cm);
    let ct_relative = relative(&mut rng, &s.ct);
    let isp_relative = relative(&mut rng, &s.isp);
    let d = &s.density;
    let density = perturbation(
        &mut rng,
        d.bias_frac,
        d.sigma_frac,
        d.altitude_field_sigma_frac,
        d.altitude_corr_length_ft,
    )
    .tabulate(
        ALTITUDE_RANGE_FT.0,
        ALTITUDE_RANGE_FT.1,
        d.altitude_corr_length_ft / KNOTS_PER_CORR_LENGTH,
        MAX_KNOTS,
    );
    let i = &s.initial;
    Sample {
        index,
        vehicle: VehicleDispersion {
            cl,
            cd,
            cm,
            ct_relative,
            isp_relative,
        },
        density,
        altitude_ft: i.altitude_sigma_ft * gauss(&mut rng),
        speed_ft_s: i.speed_sigma_ft_s * gauss(&mut rng),
        flight_path_rad: i.flight_path_sigma_deg.to_radians() * gauss(&mut rng),
        mass_lb: i.mass_sigma_lb * gauss(&mut rng),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::config::StudyConfig;

    fn cfg(extra: &str) -> StudySection {
        let text = format!(
            "[study]\nleg_config = \"x.toml\"\nseed = 9\nsamples = 10\n{extra}\n[study.cd]\nsigma_frac = 0.05\nmach_field_sigma_frac = 0.02\nmach_corr_length = 2.0\n"
        );
        StudyConfig::parse(&text, "t.toml").unwrap().study
    }

    #[test]
    fn samples_depend_on_seed_and_index_only() {
        let s = cfg("");
        let a = draw(&s, 7);
        assert_eq!(a, draw(&s, 7));
        assert_ne!(a, draw(&s, 8));
        // switching another dispersion on leaves CD's draws unchanged
        let s2 = cfg("[study.cl]\nsigma_frac = 0.1");
        let b = draw(&s2, 7);
        assert_eq!(a.vehicle.cd, b.vehicle.cd);
        assert_ne!(a.vehicle.cl, b.vehicle.cl);
    }

    /// The Mach field has the stated variance and correlation (ensemble over samples).
    #[test]
    fn field_statistics() {
        let s = cfg("");
        let n = 4000;
        let (mut s0, mut s00, mut s01, mut s0f) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let p = &draw(&s, i).vehicle.cd.relative;
            let c = p.constant;
            let f0 = p.eval(5.0).0 - c;
            let f1 = p.eval(7.0).0 - c; // one correlation length apart
            s0 += c;
            s00 += f0 * f0;
            s01 += f0 * f1;
            s0f += c * c;
        }
        let n = n as f64;
        let var_f = s00 / n;
        let corr = s01 / s00;
        assert!((s0 / n).abs() < 0.004, "mean {}", s0 / n);
        assert!(((s0f / n).sqrt() / 0.05 - 1.0).abs() < 0.05);
        assert!(
            (var_f.sqrt() / 0.02 - 1.0).abs() < 0.06,
            "field sigma {}",
            var_f.sqrt()
        );
        // exp(-1/2) = 0.607 at one correlation length
        assert!((corr - (-0.5f64).exp()).abs() < 0.05, "corr {corr}");
    }
}
