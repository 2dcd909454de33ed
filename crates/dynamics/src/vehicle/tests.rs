//! Unit tests of the vehicle module (loader and model); file-based loader error tests
//! live in `tests/vehicle.rs`.

use super::*;

#[test]
fn embedded_winged_cone_loads_with_reference_values() {
    let v = Vehicle::winged_cone();
    assert_eq!(v.reference.s_ref_ft2, 3603.0);
    assert_eq!(v.reference.c_ref_ft, 80.0);
    assert_eq!(v.elevon_multiplier, 2.0);
    assert!((v.limits.delta_e_max_rad - 20f64.to_radians()).abs() < 1e-15);
    assert_eq!(
        v.table("aero.elevon").unwrap().axis_names(),
        ["mach", "alpha_deg", "delta_e_deg"]
    );
    assert_eq!(
        v.table("propulsion.ct").unwrap().axis_names(),
        ["phi", "mach", "q_psf"]
    );
}

#[test]
fn mass_fits_reproduce_the_seed_check_values() {
    // Seed Eq. V.14 gives -9.42 ft at 295,000 lb and -14.81 ft at 140,000 lb (fig. V-2);
    // the model returns them positive aft (TM convention). Eq. V.15: 9.74e6 and 4.26e6 slug ft^2.
    let v = Vehicle::winged_cone();
    let a = v.mass_properties(295_000.0);
    let b = v.mass_properties(140_000.0);
    assert!((a.x_cg_ft - 9.42).abs() < 0.005, "{a:?}");
    assert!((b.x_cg_ft - 14.81).abs() < 0.005, "{b:?}");
    assert!((a.iyy_slugft2 / 9.74e6 - 1.0).abs() < 2e-3, "{a:?}");
    assert!((b.iyy_slugft2 / 4.26e6 - 1.0).abs() < 2e-3, "{b:?}");
    // derivatives against central differences (polynomials: exact up to rounding)
    let h = 10.0;
    let p = v.mass_properties(200_000.0 + h);
    let m = v.mass_properties(200_000.0 - h);
    let c = v.mass_properties(200_000.0);
    assert!(((p.x_cg_ft - m.x_cg_ft) / (2.0 * h) - c.dx_cg_dm).abs() < 1e-12);
    // cubic: central-difference truncation error c3 h^2 = 6.1e-8, i.e. 1.4e-9 relative
    assert!(((p.iyy_slugft2 - m.iyy_slugft2) / (2.0 * h) / c.diyy_dm - 1.0).abs() < 5e-9);
    // fuel burn moves the c.g. aft
    assert!(c.dx_cg_dm < 0.0);
}

#[test]
fn elevon_increments_are_doubled_and_degrees_converted() {
    let v = Vehicle::winged_cone();
    let el = v.table("aero.elevon").unwrap();
    let bs = v.table("aero.basic").unwrap();
    let mut log = OutOfRangeLog::new();
    // at a grid node: total = basic + 2 x one-elevon value, all in table units
    let (m, a_deg, d_deg) = (6.0, 4.0_f64, -10.0_f64);
    let a = v.aero(m, a_deg.to_radians(), f64::to_radians(d_deg), &mut log);
    let b = bs.var(0).eval(&[m, a_deg]).unwrap().value;
    let e = el.var(0).eval(&[m, a_deg, d_deg]).unwrap().value;
    assert!((a.cl - (b + 2.0 * e)).abs() < 1e-14);
    // chain rule: d/d(alpha rad) = d/d(alpha deg) * 180/pi
    let mut g = [0.0; 3];
    el.var(2).eval_grad(&[m, 5.0, d_deg], &mut g).unwrap();
    let mut gb = [0.0; 2];
    bs.var(2).eval_grad(&[m, 5.0], &mut gb).unwrap();
    let a = v.aero(m, 5f64.to_radians(), f64::to_radians(d_deg), &mut log);
    let want = (gb[1] + 2.0 * g[1]) * units::DEG_PER_RAD;
    assert!((a.dcm[1] - want).abs() <= 1e-12 * want.abs().max(1.0));
    assert!((a.dcm[2] - 2.0 * g[2] * units::DEG_PER_RAD).abs() < 1e-12);
    assert!(log.is_empty());
}

#[test]
fn out_of_range_log_names_table_axis_value_range_and_policy() {
    let v = Vehicle::winged_cone();
    let mut log = OutOfRangeLog::new();
    let _ = v.aero(0.2, 14f64.to_radians(), 0.0, &mut log);
    let _ = v.propulsion(1.0, 25.3, 1000.0, &mut log);
    let text = log.to_string();
    let e = log.find("aero.basic", "alpha_deg").expect("alpha logged");
    assert!((e.worst - 14.0).abs() < 1e-9 && e.hi == 12.0 && e.policy == Policy::Linear);
    let e = log.find("aero.basic", "mach").expect("mach logged");
    assert!(e.worst == 0.2 && e.lo == 0.3 && e.policy == Policy::Clamp);
    assert!(log.find("aero.cmq", "alpha_deg").unwrap().policy == Policy::Clamp);
    assert!(
        text.contains("propulsion.ct evaluated at mach = 25.3 (1 time(s)); table ends at 25"),
        "{text}"
    );
    assert!(
        text.contains("propulsion.isp evaluated at mach = 25.3"),
        "{text}"
    );
    assert!(
        text.contains("aero.elevon evaluated at alpha_deg = 14"),
        "{text}"
    );
}

#[test]
fn clamped_mach_has_zero_slope_and_linear_alpha_continues_the_tangent() {
    let v = Vehicle::winged_cone();
    let mut log = OutOfRangeLog::new();
    let hi = v.aero(30.0, 2f64.to_radians(), 0.0, &mut log);
    let edge = v.aero(24.2, 2f64.to_radians(), 0.0, &mut log);
    assert_eq!(hi.cl, edge.cl);
    assert_eq!(hi.dcl[0], 0.0);
    let a12 = v.aero(2.0, 12f64.to_radians(), 0.0, &mut log);
    let a14 = v.aero(2.0, 14f64.to_radians(), 0.0, &mut log);
    let pred = a12.cl + a12.dcl[1] * 2f64.to_radians();
    assert!((a14.cl - pred).abs() < 1e-12, "{} vs {}", a14.cl, pred);
    assert!(a14.dcl[1] > 0.0);
}
