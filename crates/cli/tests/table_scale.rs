//! Table scale factors (`[vehicle] cl_scale`, `cd_scale`, `ct_scale`, `isp_scale`; issue 8
//! capability 3): the scaled vehicle equals the nominal one under the constant multiplicative
//! dispersion `k - 1` of `hsv_dynamics::dispersion::Dispersed` (values and partials, to
//! rounding); factors of exactly 1 leave a solve bit for bit unchanged; out-of-range factors
//! are typed errors naming the file, the field and the range; and a CD sweep of a short leg 2
//! converges at every point with the propellant rising with the drag.

use std::path::PathBuf;

use hsv_cli::config::{ConfigError, LegConfig};
use hsv_cli::legs::table_scale::{TableScales, scaled_vehicle};
use hsv_cli::study::sweep::{self, SweepConfig};
use hsv_dynamics::dispersion::{Dispersed, Perturbation, VehicleDispersion};
use hsv_dynamics::vehicle::{OutOfRangeLog, Vehicle};
use hsv_dynamics::vehicle_model::VehicleModel;

fn cases() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/cases")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-12)
}

/// The scaled tables against `Dispersed` with the constant relative errors `k - 1`: CL, CD,
/// Cm and their Mach/alpha/delta_e partials, CT and Isp with their partials, at points across
/// the tables (Mach 0.5-22, alpha -1..10 deg, delta_e -15..15 deg, phi 0.3-1.8, Q 200-2000
/// psf). Agreement to 1e-12 relative (measured 1.7e-13: rounding of the rescaled table values,
/// of `1 + (k - 1)` and of the interpolants' sums); the unscaled Cm and Cmq identical.
#[test]
fn scaled_tables_equal_a_constant_dispersion() {
    let s = TableScales {
        cl: 0.93,
        cd: 1.12,
        ct: 0.96,
        isp: 1.05,
    };
    let scaled = scaled_vehicle(Vehicle::winged_cone_toml(), "embedded", None, &s).unwrap();
    let mut d = VehicleDispersion::default();
    d.cl.relative = Perturbation::constant(s.cl - 1.0);
    d.cd.relative = Perturbation::constant(s.cd - 1.0);
    d.ct_relative = Perturbation::constant(s.ct - 1.0);
    d.isp_relative = Perturbation::constant(s.isp - 1.0);
    let disp = Dispersed::new(Vehicle::winged_cone(), d);
    let mut log = OutOfRangeLog::default();
    let mut worst = 0.0f64;
    let mut n = 0;
    for &mach in &[0.5, 1.2, 2.5, 4.7, 8.3, 13.0, 22.0] {
        for &alpha_deg in &[-1.0f64, 0.7, 3.3, 6.1, 10.0] {
            for &de_deg in &[-15.0f64, -2.5, 0.0, 8.0, 15.0] {
                let (al, de) = (alpha_deg.to_radians(), de_deg.to_radians());
                let a = VehicleModel::aero(&scaled, mach, al, de, &mut log);
                let b = disp.aero(mach, al, de, &mut log);
                let scale_cl = b.cl.abs().max(1e-3);
                let scale_cd = b.cd.abs().max(1e-3);
                worst = worst.max((a.cl - b.cl).abs() / scale_cl);
                worst = worst.max((a.cd - b.cd).abs() / scale_cd);
                for i in 0..3 {
                    worst = worst.max((a.dcl[i] - b.dcl[i]).abs() / b.dcl[i].abs().max(1e-3));
                    worst = worst.max((a.dcd[i] - b.dcd[i]).abs() / b.dcd[i].abs().max(1e-3));
                }
                assert_eq!(a.cm.to_bits(), b.cm.to_bits(), "Cm is not scaled");
                assert_eq!(a.cmq.to_bits(), b.cmq.to_bits(), "Cmq is not scaled");
                n += 1;
            }
        }
    }
    for &phi in &[0.3, 1.0, 1.8] {
        for &mach in &[1.0, 3.0, 6.5, 12.0, 20.0] {
            for &q in &[200.0, 1000.0, 2000.0] {
                let a = VehicleModel::propulsion(&scaled, phi, mach, q, &mut log);
                let b = disp.propulsion(phi, mach, q, &mut log);
                worst = worst.max(rel(a.ct_ft2, b.ct_ft2));
                worst = worst.max(rel(a.isp_s, b.isp_s));
                for i in 0..3 {
                    worst = worst.max((a.dct[i] - b.dct[i]).abs() / b.dct[i].abs().max(1e-3));
                    worst = worst.max((a.disp[i] - b.disp[i]).abs() / b.disp[i].abs().max(1e-3));
                }
                n += 1;
            }
        }
    }
    eprintln!("{n} points: largest relative difference {worst:.3e}");
    assert!(worst < 1e-12, "{worst}");
    // and the factors really act (against the nominal)
    let nominal = Vehicle::winged_cone();
    let a = VehicleModel::aero(&scaled, 6.0, 0.05, 0.0, &mut log);
    let b = VehicleModel::aero(&nominal, 6.0, 0.05, 0.0, &mut log);
    assert!(rel(a.cd / b.cd, 1.12) < 1e-13 && rel(a.cl / b.cl, 0.93) < 1e-13);
}

/// A config's factors reach the leg's vehicle; factors of exactly 1 solve leg 1 bit for bit as
/// without them; out-of-range or NaN factors fail validation naming the field and the range.
#[test]
fn config_factors_reach_the_vehicle_and_default_to_identity() {
    let text = std::fs::read_to_string(cases().join("leg1.toml")).unwrap();
    let with = |line: &str| {
        text.replace(
            "interpolation = \"vehicle_file\"",
            &format!("interpolation = \"vehicle_file\"\n{line}"),
        )
    };
    // factors of exactly 1: the plain solve, bit for bit
    let base = hsv_cli::legs::solve_config(LegConfig::parse(&text, "leg1.toml").unwrap(), &mut ())
        .unwrap();
    let ones = LegConfig::parse(
        &with("cl_scale = 1.0\ncd_scale = 1.0\nct_scale = 1.0\nisp_scale = 1.0"),
        "leg1.toml",
    )
    .unwrap();
    let one = hsv_cli::legs::solve_config(ones, &mut ()).unwrap();
    assert_eq!(one.iterations, base.iterations);
    assert_eq!(one.propellant_lb.to_bits(), base.propellant_lb.to_bits());
    assert_eq!(one.solution.states, base.solution.states);
    // a factor reaches the problem's vehicle
    let cfg = LegConfig::parse(&with("cd_scale = 1.25"), "leg1.toml").unwrap();
    let st = hsv_cli::legs::setup(cfg, &mut ()).unwrap();
    let mut log = OutOfRangeLog::default();
    let a = VehicleModel::aero(&st.problem.model.vehicle, 3.0, 0.04, 0.0, &mut log);
    let b = VehicleModel::aero(&Vehicle::winged_cone(), 3.0, 0.04, 0.0, &mut log);
    assert!(rel(a.cd, 1.25 * b.cd) < 1e-13, "{} {}", a.cd, b.cd);
    assert_eq!(a.cl.to_bits(), b.cl.to_bits());
    // errors
    for (line, field) in [
        ("cd_scale = 2.5", "vehicle.cd_scale"),
        ("cl_scale = 0.1", "vehicle.cl_scale"),
        ("ct_scale = nan", "vehicle.ct_scale"),
        ("isp_scale = -1.0", "vehicle.isp_scale"),
    ] {
        let e = LegConfig::parse(&with(line), "leg1.toml").unwrap_err();
        let s = e.to_string();
        assert!(matches!(e, ConfigError::Range { .. }), "{s}");
        assert!(
            s.contains("leg1.toml") && s.contains(field) && s.contains("[0.5, 2]"),
            "{s}"
        );
    }
}

/// A CD-scale sweep of a short leg 2 (fixed initial state, to 6000 ft/s, 40 intervals, the
/// shape of `tests/sweep.rs`): every point converges, and the propellant rises strictly with
/// CD (at the same Q profile more drag needs more thrust, hence more fuel, and the leg is
/// longer); the point at 1.0 is the plain solve.
#[test]
fn cd_scale_sweep_converges_and_propellant_rises_with_drag() {
    let dir = tempfile::tempdir().unwrap();
    let leg2 = std::fs::read_to_string(cases().join("leg2.toml"))
        .unwrap()
        .replace(
            "[start]\nprevious_leg_config = \"leg1.toml\"",
            "[initial_state]\nradius_ft = 20953000.0\nlongitude_deg = 279.97\nlatitude_deg = 28.87\nv_north_ft_s = 1982.0\nv_east_ft_s = -165.0\nv_down_ft_s = -200.0\nmass_lb = 285500.0\nalpha_deg = 3.8\nphi = 0.5",
        )
        .replace("v_target_ft_s = 20000.0", "v_target_ft_s = 6000.0")
        .replace("intervals = 400", "intervals = 40");
    std::fs::write(dir.path().join("leg2-short.toml"), &leg2).unwrap();
    let p = dir.path().join("sweep.toml");
    std::fs::write(
        &p,
        "[sweep]\nleg_config = \"leg2-short.toml\"\nthreads = 2\n[[sweep.parameter]]\nfield = \"vehicle.cd_scale\"\nvalues = [0.9, 0.95, 1.0, 1.05, 1.1]\n",
    )
    .unwrap();
    let cfg = SweepConfig::load(&p).unwrap();
    assert_eq!(cfg.start, 2, "the point at the base cd_scale = 1");
    let r = sweep::run(&cfg, 2, &|_, _| {}).unwrap();
    let plain =
        hsv_cli::legs::solve_config(LegConfig::parse(&leg2, "leg2-short.toml").unwrap(), &mut ())
            .unwrap();
    assert_eq!(
        r.points[2].propellant_lb.to_bits(),
        plain.propellant_lb.to_bits()
    );
    for w in r.points.windows(2) {
        eprintln!(
            "cd_scale {} -> {}: {} -> {} lb",
            w[0].values[0].1, w[1].values[0].1, w[0].propellant_lb, w[1].propellant_lb
        );
        assert!(w[1].propellant_lb > w[0].propellant_lb);
    }
    for pt in &r.points {
        assert!(pt.converged, "{pt:?}");
        assert!((pt.q_max_psf - 1000.0).abs() < 10.0, "{pt:?}");
    }
}

/// The shipped CD sweep validates: five factors on both legs, started at 1.0.
#[test]
fn shipped_cd_scale_sweep_validates() {
    let cfg = SweepConfig::load(&cases().join("cd-scale-sweep.toml")).unwrap();
    assert_eq!(cfg.chain, vec![1, 2]);
    assert_eq!(cfg.points.len(), 5);
    let k: Vec<f64> = cfg
        .points
        .iter()
        .map(|p| p.legs[1].vehicle.cd_scale)
        .collect();
    assert_eq!(k, vec![0.9, 0.95, 1.0, 1.05, 1.1]);
    assert_eq!(cfg.start, 2);
    assert_eq!(cfg.points[cfg.start].legs[0].vehicle.cd_scale, 1.0);
}
