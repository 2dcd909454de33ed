//! Vehicle-data tests: loader errors name file and field; grid nodes reproduce the digitized
//! TM-102610 values; aero/propulsion partials against central differences and num-dual; the
//! x_cg sign decision proved by the elevon trim history along a representative ascent.

use std::path::{Path, PathBuf};

use hsv_dynamics::vehicle::{OutOfRangeLog, Vehicle, VehicleError};
use num_dual::Dual64;

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/winged-cone")
}

// ------------------------------------------------------------------------------------------
// Loader

/// A scratch copy of the winged-cone directory, with `edit` applied to vehicle.toml.
struct Scratch {
    dir: PathBuf,
}

impl Scratch {
    fn new(tag: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("hsv-vehicle-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for f in std::fs::read_dir(data_dir()).unwrap() {
            let p = f.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
            }
        }
        Scratch { dir }
    }
    fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
    fn edit(&self, name: &str, f: impl Fn(String) -> String) -> &Self {
        let p = self.path(name);
        let t = std::fs::read_to_string(&p).unwrap();
        let n = f(t.clone());
        assert_ne!(t, n, "edit of {name} changed nothing");
        std::fs::write(&p, n).unwrap();
        self
    }
    fn load(&self) -> Result<Vehicle, VehicleError> {
        Vehicle::load(&self.path("vehicle.toml"))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn err_text(s: &Scratch) -> String {
    let e = s.load().expect_err("load must fail");
    let t = e.to_string();
    println!("error message: {t}");
    assert!(!t.contains('\n'), "one-line message: {t}");
    assert!(
        t.contains("vehicle.toml"),
        "message names the vehicle file: {t}"
    );
    t
}

#[test]
fn repository_file_loads_and_equals_the_embedded_default() {
    let v = Vehicle::load(&data_dir().join("vehicle.toml")).unwrap();
    let e = Vehicle::winged_cone();
    assert_eq!(v.reference, e.reference);
    assert_eq!(v.mass, e.mass);
    assert_eq!(v.rocket, e.rocket);
    assert_eq!(v.limits, e.limits);
    let mut log = OutOfRangeLog::new();
    for &(m, a, d) in &[(0.5, 3.0, -5.0), (7.3, 11.0, 13.0), (21.0, -0.5, -19.0)] {
        let x = v.aero(m, f64::to_radians(a), f64::to_radians(d), &mut log);
        let y = e.aero(m, f64::to_radians(a), f64::to_radians(d), &mut log);
        assert_eq!(x, y);
    }
}

#[test]
fn missing_table_file_names_file_and_field() {
    let s = Scratch::new("missing");
    s.edit("vehicle.toml", |t| {
        t.replace("\"aero_cmq.csv\"", "\"no_such_table.csv\"")
    });
    let t = err_text(&s);
    assert!(
        t.contains("no_such_table.csv") && t.contains("`aero.cmq.file`"),
        "{t}"
    );
}

#[test]
fn unknown_field_names_file_and_field() {
    let s = Scratch::new("unknown");
    s.edit("vehicle.toml", |t| {
        t.replace("isp_s = 450.0", "isp_s = 450.0\nisp_vac_s = 460.0")
    });
    let t = err_text(&s);
    assert!(
        t.contains("isp_vac_s") && t.contains("unknown field"),
        "{t}"
    );
    assert!(
        t.contains("line 81") && t.contains("in [rocket]"),
        "names the line and section: {t}"
    );
    let s = Scratch::new("missing-field");
    s.edit("vehicle.toml", |t| {
        t.replace("thrust_max_lbf = 100000.0", "")
    });
    let t = err_text(&s);
    assert!(t.contains("missing field `thrust_max_lbf`"), "{t}");
}

#[test]
fn out_of_range_parameter_names_file_field_and_range() {
    let s = Scratch::new("range");
    s.edit("vehicle.toml", |t| {
        t.replace("isp_s = 450.0", "isp_s = -5.0")
    });
    let t = err_text(&s);
    assert!(
        t.contains("`rocket.isp_s` = -5") && t.contains("(0, 10000]"),
        "{t}"
    );
    match s.load().unwrap_err() {
        VehicleError::OutOfRange {
            field,
            value,
            min,
            max,
            ..
        } => {
            assert_eq!(
                (field.as_str(), value, min, max),
                ("rocket.isp_s", -5.0, 0.0, 1e4)
            );
        }
        e => panic!("wrong variant {e:?}"),
    }
    let s = Scratch::new("range2");
    s.edit("vehicle.toml", |t| {
        t.replace("delta_e_max_deg = 20.0", "delta_e_max_deg = 120.0")
    });
    let t = err_text(&s);
    assert!(
        t.contains("`limits.delta_e_max_deg` = 120") && t.contains("[0, 90]"),
        "{t}"
    );
    let s = Scratch::new("range3");
    s.edit("vehicle.toml", |t| {
        t.replace("elevon_multiplier = 2.0", "elevon_multiplier = nan")
    });
    let t = err_text(&s);
    assert!(t.contains("`aero.elevon_multiplier` = NaN"), "{t}");
}

#[test]
fn table_missing_a_variable_names_file_field_and_variable() {
    let s = Scratch::new("var");
    s.edit("aero_elevon.csv", |t| {
        t.replace("delta_e_deg,dcl,dcd,dcm", "delta_e_deg,dcl,dcd,dcm_one")
    });
    let t = err_text(&s);
    assert!(
        t.contains("`aero.elevon.file`")
            && t.contains("aero_elevon.csv")
            && t.contains("missing variable `dcm`"),
        "{t}"
    );
}

#[test]
fn wrong_axes_bad_policy_and_broken_table_name_file_and_field() {
    let s = Scratch::new("axes");
    s.edit("aero_cmq.csv", |t| {
        t.replace("# axes: mach, alpha_deg", "# axes: alpha_deg, mach")
    });
    let t = err_text(&s);
    assert!(
        t.contains("`aero.cmq.file`")
            && t.contains("axes are (alpha_deg, mach), expected (mach, alpha_deg|alpha_rad)"),
        "{t}"
    );

    let s = Scratch::new("policy");
    s.edit("vehicle.toml", |t| {
        t.replace(
            "extrapolate = { mach = \"clamp\", alpha_deg = \"clamp\" }",
            "extrapolate = { mach = \"clamp\" }",
        )
    });
    let t = err_text(&s);
    assert!(
        t.contains("`aero.cmq.extrapolate`") && t.contains("alpha_deg"),
        "{t}"
    );

    let s = Scratch::new("policy2");
    s.edit("vehicle.toml", |t| {
        t.replace(
            "extrapolate = { mach = \"clamp\", alpha_deg = \"clamp\" }",
            "extrapolate = { mach = \"clamp\", alpha_deg = \"cubic\" }",
        )
    });
    let t = err_text(&s);
    assert!(
        t.contains("cubic") && t.contains("clamp") && t.contains("linear"),
        "{t}"
    );

    let s = Scratch::new("broken");
    s.edit("propulsion_isp.csv", |t| {
        t.replacen("\n0,0,0,1888,", "\n0,0,0,abc,", 1)
    });
    let t = err_text(&s);
    assert!(
        t.contains("`propulsion.isp.file`")
            && t.contains("propulsion_isp.csv")
            && t.contains("abc"),
        "{t}"
    );
}

#[test]
fn x_cg_convention_word_is_honoured() {
    let s = Scratch::new("xcg");
    s.edit("vehicle.toml", |t| {
        t.replace(
            "x_cg_ft = [-24.227373830, 8.264665e-5, -1.1e-10]\nx_cg_positive = \"forward\"",
            "x_cg_ft = [24.227373830, -8.264665e-5, 1.1e-10]\nx_cg_positive = \"aft\"",
        )
    });
    let v = s.load().unwrap();
    assert_eq!(
        v.mass_properties(250_000.0),
        Vehicle::winged_cone().mass_properties(250_000.0)
    );
}

#[test]
fn a_users_table_in_radians_swaps_in_without_code_change() {
    // Rewrite the Cmq table with its alpha axis in radians (`alpha_rad`): same model values.
    let s = Scratch::new("radians");
    s.edit("aero_cmq.csv", |t| {
        let mut out = String::new();
        for line in t.lines() {
            if line.starts_with('#') {
                out += &line.replace("axes: mach, alpha_deg", "axes: mach, alpha_rad");
            } else if line.starts_with("mach,") {
                out += &line.replace("alpha_deg", "alpha_rad");
            } else {
                let f: Vec<&str> = line.split(',').collect();
                let a: f64 = f[1].parse().unwrap();
                out += &format!("{},{:.17e},{}", f[0], a.to_radians(), f[2]);
            }
            out.push('\n');
        }
        out
    });
    s.edit("vehicle.toml", |t| {
        t.replace(
            "extrapolate = { mach = \"clamp\", alpha_deg = \"clamp\" }",
            "extrapolate = { mach = \"clamp\", alpha_rad = \"clamp\" }",
        )
    });
    let v = s.load().unwrap();
    let e = Vehicle::winged_cone();
    let mut log = OutOfRangeLog::new();
    for &(m, a) in &[(0.5, 3.0), (7.3, 11.0), (21.0, -0.5), (3.3, 5.5)] {
        let x = v.aero(m, f64::to_radians(a), 0.0, &mut log);
        let y = e.aero(m, f64::to_radians(a), 0.0, &mut log);
        assert!((x.cmq - y.cmq).abs() < 1e-12, "{} vs {}", x.cmq, y.cmq);
        assert!((x.dcmq[1] - y.dcmq[1]).abs() < 1e-9 * y.dcmq[1].abs().max(1.0));
    }
    assert_eq!(
        v.table("aero.cmq").unwrap().axis_names(),
        ["mach", "alpha_rad"]
    );
}

// ------------------------------------------------------------------------------------------
// Grid nodes equal the digitized values (copies in data/winged-cone/source/)

/// Rows of a CSV with `#` comments, as (header -> field) maps.
fn read_csv(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty());
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    lines
        .map(|l| {
            // the digitized files have a free-text last column that may hold commas: split at most n
            let f: Vec<&str> = l.splitn(header.len(), ',').collect();
            header
                .iter()
                .cloned()
                .zip(f.iter().map(|s| s.trim().to_string()))
                .collect()
        })
        .collect()
}

fn num(r: &std::collections::HashMap<String, String>, k: &str) -> Option<f64> {
    r.get(k)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().unwrap())
}

#[test]
fn grid_nodes_equal_the_digitized_values() {
    let v = Vehicle::winged_cone();
    let src = data_dir().join("source");
    let basic = v.table("aero.basic").unwrap();
    let mut n = 0;
    for r in read_csv(&src.join("tm102610_aero_basic_digitized.csv")) {
        let x = [num(&r, "mach").unwrap(), num(&r, "alpha_deg").unwrap()];
        for (k, var) in ["cl", "cd", "cm"].iter().enumerate() {
            let got = basic.var(k).eval(&x).unwrap().value;
            assert!(
                (got - num(&r, var).unwrap()).abs() < 1e-12,
                "{var} at {x:?}: {got}"
            );
            n += 1;
        }
    }
    assert_eq!(n, 297);
    let cmq = v.table("aero.cmq").unwrap();
    for r in read_csv(&src.join("tm102610_aero_cmq_digitized.csv")) {
        let x = [num(&r, "mach").unwrap(), num(&r, "alpha_deg").unwrap()];
        let got = cmq.var(0).eval(&x).unwrap().value;
        assert!(
            (got - num(&r, "cmq_per_rad").unwrap()).abs() < 1e-12,
            "cmq at {x:?}"
        );
    }
    // elevon: every digitized value reproduced; every empty source cell flagged as filled
    let el = v.table("aero.elevon").unwrap();
    let flags: std::collections::HashMap<String, (bool, bool)> =
        read_csv(&data_dir().join("aero_elevon.csv"))
            .into_iter()
            .map(|r| {
                let key = format!("{}/{}/{}", r["mach"], r["alpha_deg"], r["delta_e_deg"]);
                (key, (r["filled_dcl"] == "1", r["filled_dcd"] == "1"))
            })
            .collect();
    let (mut digitized, mut filled) = ([0; 3], [0; 2]);
    for r in read_csv(&src.join("tm102610_aero_elevon_digitized.csv")) {
        let x = [
            num(&r, "mach").unwrap(),
            num(&r, "alpha_deg").unwrap(),
            num(&r, "delta_e_deg").unwrap(),
        ];
        let key = format!("{}/{}/{}", fmt(x[0]), fmt(x[1]), fmt(x[2]));
        let fl = flags[&key];
        for (k, var) in ["dcl", "dcd", "dcm"].iter().enumerate() {
            match num(&r, var) {
                Some(want) => {
                    let got = el.var(k).eval(&x).unwrap().value;
                    assert!(
                        (got - want).abs() < 1e-12,
                        "{var} at {x:?}: {got} vs {want}"
                    );
                    assert!(
                        k == 2 || !if k == 0 { fl.0 } else { fl.1 },
                        "digitized {var} at {key} flagged filled"
                    );
                    digitized[k] += 1;
                }
                None => {
                    assert!(
                        if k == 0 { fl.0 } else { fl.1 },
                        "empty {var} at {key} not flagged"
                    );
                    filled[k] += 1;
                }
            }
        }
    }
    assert_eq!(digitized, [455, 99, 495]);
    assert_eq!(filled, [40, 396]);
    // propulsion: the M >= 3.5 breakpoints (phi snapped to 0, 0.5, 1, 2, 3, 5, 10) are grid nodes
    let ct = v.table("propulsion.ct").unwrap();
    let isp = v.table("propulsion.isp").unwrap();
    let snap = |p: f64| {
        [0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0]
            .into_iter()
            .find(|s| (s - p).abs() <= 0.04)
    };
    let mut nodes = 0;
    for (file, t, col) in [
        ("tm102610_fig34_CT_digitized.csv", ct, "ct_ft2_mid"),
        ("tm102610_fig35_Isp_digitized.csv", isp, "isp_s_mid"),
    ] {
        for r in read_csv(&src.join(file)) {
            let m = num(&r, "mach").unwrap();
            let phi = num(&r, "phi").unwrap();
            let want = num(&r, col).unwrap();
            if m < 3.5 && col == "isp_s_mid" {
                continue; // low-Mach Isp phi is not resolved (merged markers), see data/README.md
            }
            let p = if m >= 3.5 { snap(phi).unwrap() } else { phi };
            // CT at phi ~ 0 was set to 0 (fixed_zero), CT breakpoints at M < 3.5 are not all nodes
            if col == "ct_ft2_mid" && (p < 0.05 || (m < 3.5 && ![0.0, 3.0, 10.0].contains(&p))) {
                continue;
            }
            if col == "ct_ft2_mid" && m < 3.5 && (phi - p).abs() > 0.0 {
                continue;
            }
            for q in [0.0, 1000.0, 5000.0] {
                let got = t.var(0).eval(&[p, m, q]).unwrap().value;
                assert!(
                    (got - want).abs() < 1e-9 * want.abs().max(1.0),
                    "{col} at phi {p} M {m} q {q}: {got} vs {want}"
                );
            }
            nodes += 1;
        }
    }
    // CT: 7 Mach >= 3.5 x 4 nonzero breakpoints + 6 low-Mach points digitized exactly at a node; Isp: 46
    assert_eq!(nodes, 80);
    // fixed CT(phi = 0) = 0 at every Mach
    for &m in ct.var(0).axis(1).points() {
        assert_eq!(ct.var(0).eval(&[0.0, m, 500.0]).unwrap().value, 0.0);
    }
}

fn fmt(x: f64) -> String {
    // the same formatting as data/winged-cone/tools/build_tables.py (`{:.6g}`, integers without ".0")
    let s = format!("{x}");
    s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
}

// ------------------------------------------------------------------------------------------
// Partials: central differences and num-dual

/// Deterministic points spread over the envelope and beyond the grids (xorshift).
fn points(n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut s = seed;
    let mut u = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n).map(|_| [u(), u(), u()]).collect()
}

#[test]
fn aero_partials_match_central_differences_and_dual_numbers() {
    let v = Vehicle::winged_cone();
    let mut log = OutOfRangeLog::new();
    let el = v.table("aero.elevon").unwrap();
    let bs = v.table("aero.basic").unwrap();
    let cq = v.table("aero.cmq").unwrap();
    let mut worst_fd: f64 = 0.0;
    let mut worst_dual: f64 = 0.0;
    for p in points(400, 0x9e3779b97f4a7c15) {
        let mach = 0.2 + 25.0 * p[0];
        let alpha = f64::to_radians(-2.0 + 16.0 * p[1]);
        let de = f64::to_radians(-22.0 + 44.0 * p[2]);
        let a = v.aero(mach, alpha, de, &mut log);
        // analytic Jacobian of (CL, CD, Cm, Cmq) w.r.t. (Mach, alpha, delta_e), row-major 4 x 3
        let mut jan = [0.0; 12];
        for (row, d) in [a.dcl, a.dcd, a.dcm, a.dcmq].iter().enumerate() {
            jan[3 * row..3 * row + 3].copy_from_slice(d);
        }
        // the crate's finite-difference checker (Richardson central differences)
        let mut f = |x: &[f64], y: &mut [f64]| {
            let mut l = OutOfRangeLog::new();
            let a = v.aero(x[0], x[1], x[2], &mut l);
            y.copy_from_slice(&[a.cl, a.cd, a.cm, a.cmq]);
        };
        let mut jfd = [0.0; 12];
        let h = [1e-5 * mach.max(1.0), 1e-6, 1e-6];
        hsv_dynamics::fd::jacobian(&mut f, &[mach, alpha, de], &h, 4, &mut jfd);
        let (e, _, _) = hsv_dynamics::fd::column_scaled_error(&jan, &jfd, 4, 3, 1e-6);
        worst_fd = worst_fd.max(e);
        // num-dual: differentiate the same composition (basic + k elevon, deg = rad * 180/pi)
        for i in 0..3 {
            let mut xd = [Dual64::from(mach), Dual64::from(alpha), Dual64::from(de)];
            xd[i] = xd[i].derivative();
            let deg = Dual64::from(hsv_dynamics::units::DEG_PER_RAD);
            let xb = [xd[0], xd[1] * deg];
            let xe = [xd[0], xd[1] * deg, xd[2] * deg];
            for (k, an) in [a.dcl[i], a.dcd[i], a.dcm[i]].into_iter().enumerate() {
                let (b, _) = bs.var(k).eval_generic(&xb).unwrap();
                let (e, _) = el.var(k).eval_generic(&xe).unwrap();
                let d = (b + e * v.elevon_multiplier).eps;
                worst_dual = worst_dual.max((d - an).abs() / an.abs().max(1e-3));
            }
            let (q, _) = cq.var(0).eval_generic(&xb).unwrap();
            worst_dual = worst_dual.max((q.eps - a.dcmq[i]).abs() / a.dcmq[i].abs().max(1e-3));
            assert_eq!(q.re, a.cmq);
        }
    }
    println!(
        "aero partials: worst column-scaled FD error {worst_fd:.2e}, worst dual error {worst_dual:.2e}"
    );
    assert!(worst_fd < 1e-6, "{worst_fd}");
    // same kernel, different operation order (gradient x 180/pi vs dual seed x 180/pi): rounding only
    assert!(worst_dual < 1e-10, "{worst_dual}");
    assert!(!log.is_empty(), "the sample reaches beyond the grids");
}

#[test]
fn propulsion_partials_match_central_differences_and_dual_numbers() {
    let v = Vehicle::winged_cone();
    let mut log = OutOfRangeLog::new();
    let ct = v.table("propulsion.ct").unwrap();
    let isp = v.table("propulsion.isp").unwrap();
    let mut worst_fd: f64 = 0.0;
    let mut worst_dual: f64 = 0.0;
    for p in points(400, 0x2545f4914f6cdd1d) {
        let x = [2.2 * p[0], 26.0 * p[1], 6000.0 * p[2]];
        let a = v.propulsion(x[0], x[1], x[2], &mut log);
        let jan = [
            a.dct[0], a.dct[1], a.dct[2], a.disp[0], a.disp[1], a.disp[2],
        ];
        let mut f = |x: &[f64], y: &mut [f64]| {
            let mut l = OutOfRangeLog::new();
            let a = v.propulsion(x[0], x[1], x[2], &mut l);
            y.copy_from_slice(&[a.ct_ft2, a.isp_s]);
        };
        let mut jfd = [0.0; 6];
        let h = [1e-6, 1e-5 * x[1].max(1.0), 1e-2];
        hsv_dynamics::fd::jacobian(&mut f, &x, &h, 2, &mut jfd);
        // floor 1e-3 [ft^2/psf, s/psf]: the q column is identically 0 (degenerate axis) and the
        // differences there are rounding noise of ~1e-11
        let (e, _, _) = hsv_dynamics::fd::column_scaled_error(&jan, &jfd, 2, 3, 1e-3);
        worst_fd = worst_fd.max(e);
        for i in 0..3 {
            let mut xd = [Dual64::from(x[0]), Dual64::from(x[1]), Dual64::from(x[2])];
            xd[i] = xd[i].derivative();
            let (c, _) = ct.var(0).eval_generic(&xd).unwrap();
            let (s, _) = isp.var(0).eval_generic(&xd).unwrap();
            worst_dual = worst_dual.max((c.eps - a.dct[i]).abs() / a.dct[i].abs().max(1.0));
            worst_dual = worst_dual.max((s.eps - a.disp[i]).abs() / a.disp[i].abs().max(1.0));
        }
        // q_psf is a degenerate axis: no q dependence
        assert_eq!(a.dct[2], 0.0);
        assert_eq!(a.disp[2], 0.0);
    }
    println!(
        "propulsion partials: worst column-scaled FD error {worst_fd:.2e}, worst dual error {worst_dual:.2e}"
    );
    assert!(worst_fd < 1e-6, "{worst_fd}");
    assert!(worst_dual < 1e-10, "{worst_dual}");
}

// ------------------------------------------------------------------------------------------
// x_cg sign: the trim history along a representative ascent

/// Representative ascent (seed V.C.2.a, figs V-6/V-18 described in the text): alpha high at
/// takeoff, a transonic minimum, a gradual rise to Mach 6 and a decline above Mach 8; mass
/// falling nearly linearly with Mach from 299,000 lb. (Mach, alpha \[deg\]).
const ASCENT: [(f64, f64); 18] = [
    (0.3, 8.0),
    (0.5, 6.0),
    (0.7, 4.0),
    (0.9, 3.0),
    (1.2, 3.0),
    (1.5, 3.5),
    (2.0, 4.0),
    (2.5, 4.0),
    (3.0, 4.3),
    (3.5, 4.5),
    (4.0, 4.5),
    (5.0, 5.0),
    (6.0, 5.0),
    (8.0, 4.5),
    (10.0, 3.5),
    (12.0, 3.0),
    (15.0, 2.0),
    (20.0, 1.0),
];

fn schedule(mach: f64) -> (f64, f64) {
    schedule_shifted(mach, 0.0, 1.0)
}

/// The ascent with alpha shifted by `dalpha_deg` and the fuel burnt scaled by `burn`.
fn schedule_shifted(mach: f64, dalpha_deg: f64, burn: f64) -> (f64, f64) {
    let i = ASCENT
        .iter()
        .rposition(|p| p.0 <= mach)
        .unwrap()
        .min(ASCENT.len() - 2);
    let (m0, a0) = ASCENT[i];
    let (m1, a1) = ASCENT[i + 1];
    let alpha_deg = a0 + (mach - m0) / (m1 - m0) * (a1 - a0) + dalpha_deg;
    let mass_lbm = 299_000.0 - burn * 7_000.0 * mach;
    (alpha_deg.to_radians(), mass_lbm)
}

/// Moment coefficient about the c.g.: Cm_mrc + (x_cg / c)(CD sin a + CL cos a), x_cg aft-positive.
fn cm_cg(v: &Vehicle, mach: f64, alpha: f64, de: f64, x_cg_ft: f64) -> f64 {
    let mut log = OutOfRangeLog::new();
    let a = v.aero(mach, alpha, de, &mut log);
    a.cm + x_cg_ft / v.reference.c_ref_ft * (a.cd * alpha.sin() + a.cl * alpha.cos())
}

/// Trim deflection \[deg\] by bracketing + bisection within the limits, or None if no trim exists.
fn trim_deg(v: &Vehicle, mach: f64, x_sign: f64) -> Option<f64> {
    trim_deg_at(v, mach, schedule(mach), x_sign)
}

fn trim_deg_at(v: &Vehicle, mach: f64, (alpha, m): (f64, f64), x_sign: f64) -> Option<f64> {
    let x = x_sign * v.mass_properties(m).x_cg_ft;
    let f = |d: f64| cm_cg(v, mach, alpha, d, x);
    let (lo, hi) = (v.limits.delta_e_min_rad, v.limits.delta_e_max_rad);
    let n = 80;
    let mut a = lo;
    let mut fa = f(a);
    for k in 1..=n {
        let b = lo + (hi - lo) * k as f64 / n as f64;
        let fb = f(b);
        if fa * fb <= 0.0 {
            let (mut a, mut b, mut fa) = (a, b, fa);
            for _ in 0..60 {
                let c = 0.5 * (a + b);
                let fc = f(c);
                if fa * fc <= 0.0 {
                    b = c;
                } else {
                    a = c;
                    fa = fc;
                }
            }
            return Some((0.5 * (a + b)).to_degrees());
        }
        a = b;
        fa = fb;
    }
    None
}

#[test]
fn trim_deflection_reverses_near_mach_4() {
    let v = Vehicle::winged_cone();
    // With x_cg aft of the MRC (the model's sign): trim exists all along the ascent.
    let machs: Vec<f64> = (0..=394).map(|k| 0.3 + 0.05 * k as f64).collect();
    let trims: Vec<f64> = machs
        .iter()
        .map(|&m| trim_deg(&v, m, 1.0).unwrap_or_else(|| panic!("no trim at Mach {m}")))
        .collect();
    for (m, t) in machs.iter().zip(&trims).step_by(10) {
        println!("Mach {m:5.2}: trim delta_e = {t:7.2} deg (TE up +)");
    }
    let (imax, tmax) = trims
        .iter()
        .enumerate()
        .fold((0, f64::MIN), |b, (i, &t)| if t > b.1 { (i, t) } else { b });
    println!(
        "largest TE-up trim {tmax:.2} deg at Mach {:.2}",
        machs[imax]
    );
    // sign changes from + (TE up) to - (TE down) between Mach 2.5 and 6: exactly once
    let reversals: Vec<f64> = machs
        .windows(2)
        .zip(trims.windows(2))
        .filter(|(m, t)| m[0] >= 2.5 && m[1] <= 6.0 && t[0] > 0.0 && t[1] <= 0.0)
        .map(|(m, t)| m[0] + (m[1] - m[0]) * t[0] / (t[0] - t[1]))
        .collect();
    println!("trim deflection reverses at Mach {reversals:?} (seed: about Mach 4; notes: 3.1-3.4)");
    assert_eq!(reversals.len(), 1, "{reversals:?}");
    assert!((3.0..=4.5).contains(&reversals[0]), "{reversals:?}");
    let at = |m: f64| trims[machs.iter().position(|&x| (x - m).abs() < 1e-9).unwrap()];
    assert!(at(2.0) > 0.0 && at(3.0) > 0.0, "TE up at Mach 2-3");
    for m in [5.0, 8.0, 10.0, 15.0] {
        assert!(at(m) < 0.0, "TE down at Mach {m}: {}", at(m));
    }
    // notes: about -18 deg near Mach 14, near the -20 deg limit at high Mach
    assert!((-20.0..=-15.0).contains(&at(14.0)), "{}", at(14.0));
    // With the opposite sign (c.g. ahead of the MRC) the vehicle cannot be trimmed within
    // +-20 deg over part of the ascent, which the seed trimmed throughout.
    let untrimmable: Vec<f64> = machs
        .iter()
        .copied()
        .filter(|&m| trim_deg(&v, m, -1.0).is_none())
        .collect();
    println!(
        "opposite x_cg sign: no trim within +-20 deg at {} of {} Mach points ({:.2} to {:.2})",
        untrimmable.len(),
        machs.len(),
        untrimmable.first().unwrap_or(&f64::NAN),
        untrimmable.last().unwrap_or(&f64::NAN)
    );
    assert!(untrimmable.iter().any(|&m| (3.0..=6.0).contains(&m)));
    // Sensitivity of the reversal to the assumed ascent (printed; the seed's path is not known).
    for (da, burn) in [(-1.0, 1.0), (1.0, 1.0), (0.0, 0.8), (0.0, 1.2)] {
        let t: Vec<Option<f64>> = machs
            .iter()
            .map(|&m| trim_deg_at(&v, m, schedule_shifted(m, da, burn), 1.0))
            .collect();
        let rev = machs
            .windows(2)
            .zip(t.windows(2))
            .filter_map(|(m, t)| match (t[0], t[1]) {
                (Some(a), Some(b)) if m[0] >= 2.5 && m[1] <= 6.0 && a > 0.0 && b <= 0.0 => {
                    Some(m[0] + (m[1] - m[0]) * a / (a - b))
                }
                _ => None,
            })
            .collect::<Vec<_>>();
        println!("alpha {da:+} deg, fuel burn x{burn}: reversal at Mach {rev:?}");
    }
}
