//! The elevon trim on the cells' cubics (`VehicleModel::aero_cell`: the winged cone's
//! total-coefficient table, basic plus twice the elevon increments combined at load time; the
//! folded moment cubic of `trim::Iterates`) against the same trim on the tables (a wrapper
//! that hides the cubics, so every iterate evaluates `aero_basic_values` + `aero_delta`): the
//! cubics equal the table coefficients to rounding, the dispersion wrapper transforms them as it transforms the tables' values (and
//! leaves them bit for bit at zero dispersion), and the trim solutions agree to rounding.

use hsv_dynamics::dispersion::{Dispersed, Perturbation, VehicleDispersion};
use hsv_dynamics::trim::{TRIM_TOL, TrimOutput, TrimStatus, trim_elevon_output};
use hsv_dynamics::vehicle::{
    Aero, AeroCell, AeroDelta, ElevonSection, Limits, MassProperties, OutOfRangeLog, Propulsion,
    PropulsionAlpha, Reference, Rocket, Vehicle,
};
use hsv_dynamics::vehicle_model::VehicleModel;

/// `V` without its cubics: the trim's table path.
struct NoCells<V>(V);

impl<V: VehicleModel> VehicleModel for NoCells<V> {
    fn reference(&self) -> Reference {
        self.0.reference()
    }
    fn rocket(&self) -> Rocket {
        self.0.rocket()
    }
    fn limits(&self) -> Limits {
        self.0.limits()
    }
    fn aero(&self, mach: f64, alpha: f64, delta_e: f64, log: &mut OutOfRangeLog) -> Aero {
        self.0.aero(mach, alpha, delta_e, log)
    }
    fn aero_basic(&self, mach: f64, alpha: f64, log: &mut OutOfRangeLog) -> Option<Aero> {
        self.0.aero_basic(mach, alpha, log)
    }
    fn aero_with_basic(
        &self,
        basic: Option<&Aero>,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        log: &mut OutOfRangeLog,
    ) -> Aero {
        self.0.aero_with_basic(basic, mach, alpha, delta_e, log)
    }
    fn aero_basic_values(&self, mach: f64, alpha: f64, log: &mut OutOfRangeLog) -> Option<Aero> {
        self.0.aero_basic_values(mach, alpha, log)
    }
    fn aero_delta(
        &self,
        basic: Option<&Aero>,
        mach: f64,
        alpha: f64,
        delta_e: f64,
        section: &mut ElevonSection,
        log: &mut OutOfRangeLog,
    ) -> AeroDelta {
        self.0.aero_delta(basic, mach, alpha, delta_e, section, log)
    }
    fn propulsion(&self, phi: f64, mach: f64, q: f64, log: &mut OutOfRangeLog) -> Propulsion {
        self.0.propulsion(phi, mach, q, log)
    }
    fn propulsion_alpha(
        &self,
        mach: f64,
        alpha: f64,
        log: &mut OutOfRangeLog,
    ) -> Option<PropulsionAlpha> {
        self.0.propulsion_alpha(mach, alpha, log)
    }
    fn mass_properties(&self, mass_lbm: f64) -> MassProperties {
        self.0.mass_properties(mass_lbm)
    }
}

/// Points (Mach, alpha, delta_e) over the tables' range (deterministic).
fn points(n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|i| {
            let f = |k: f64| ((i as f64 + 0.5) * k).fract();
            [
                0.3 + 23.9 * f(0.618_034),
                (-1.0 + 13.0 * f(0.414_214)).to_radians(),
                (-20.0 + 40.0 * f(0.732_051)).to_radians(),
            ]
        })
        .collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

fn assert_delta_close(a: &AeroDelta, b: &AeroDelta, what: &str) {
    for (x, y, name) in [
        (a.cl, b.cl, "cl"),
        (a.cd, b.cd, "cd"),
        (a.cm, b.cm, "cm"),
        (a.dcl_de, b.dcl_de, "dcl_de"),
        (a.dcd_de, b.dcd_de, "dcd_de"),
        (a.dcm_de, b.dcm_de, "dcm_de"),
    ] {
        assert!(close(x, y, 1e-14), "{what} {name}: {x:e} vs {y:e}");
    }
}

fn cell_at<V: VehicleModel>(v: &V, p: [f64; 3], sec: &mut ElevonSection) -> Option<AeroCell> {
    v.aero_cell(p[0], p[1], p[2], sec)
}

/// The winged cone's cells: on the cell holding delta_e, equal to `aero_delta` to rounding;
/// none beyond the delta_e axis or with Mach out of range; nothing recorded.
#[test]
fn cells_equal_the_tables_to_rounding() {
    let v = Vehicle::winged_cone();
    let mut log = OutOfRangeLog::new();
    for p in points(2000) {
        let mut sec = ElevonSection::default();
        let c = cell_at(&v, p, &mut sec).expect("inside the tables");
        let x = c.coordinate(p[2]).expect("on its cell");
        let b = VehicleModel::aero_basic_values(&v, p[0], p[1], &mut log);
        let mut sec2 = ElevonSection::default();
        let t = VehicleModel::aero_delta(&v, b.as_ref(), p[0], p[1], p[2], &mut sec2, &mut log);
        assert_delta_close(&c.eval(x), &t, &format!("{p:?}"));
    }
    assert!(log.is_empty(), "{log}");
    let mut sec = ElevonSection::default();
    let mid = [6.0, 0.05, 0.0];
    assert!(cell_at(&v, [mid[0], mid[1], 25f64.to_radians()], &mut sec).is_none());
    assert!(cell_at(&v, [30.0, mid[1], mid[2]], &mut sec).is_none());
    assert!(cell_at(&v, [mid[0], 20f64.to_radians(), mid[2]], &mut sec).is_none());
}

fn dispersion(c: f64) -> VehicleDispersion {
    let mut d = VehicleDispersion::default();
    d.cl.relative = Perturbation::constant(0.03 * c);
    d.cl.additive = Perturbation::constant(0.002 * c);
    d.cd.relative = Perturbation::constant(0.05 * c);
    d.cd.additive = Perturbation::constant(-0.001 * c);
    d.cm.relative = Perturbation::constant(-0.02 * c);
    d.cm.additive = Perturbation::constant(0.0005 * c);
    d
}

/// The dispersion wrapper's cells: the inner cells bit for bit at zero dispersion and unit
/// density ratio; otherwise its `aero_delta` to rounding.
#[test]
fn dispersed_cells_follow_the_dispersed_tables() {
    let v = Vehicle::winged_cone();
    let zero = Dispersed::new(&v, VehicleDispersion::default());
    let disp = Dispersed::new(&v, dispersion(1.0));
    disp.set_density_ratio(1.04);
    let mut log = OutOfRangeLog::new();
    for p in points(500) {
        let mut s = [ElevonSection::default(); 3];
        let inner = cell_at(&v, p, &mut s[0]).unwrap();
        let z = cell_at(&zero, p, &mut s[1]).unwrap();
        assert_eq!(format!("{inner:?}"), format!("{z:?}"));
        let c = cell_at(&disp, p, &mut s[2]).unwrap();
        let b = disp.aero_basic_values(p[0], p[1], &mut log);
        let mut sec = ElevonSection::default();
        let t = disp.aero_delta(b.as_ref(), p[0], p[1], p[2], &mut sec, &mut log);
        assert_delta_close(&c.eval(c.coordinate(p[2]).unwrap()), &t, &format!("{p:?}"));
    }
}

/// The trim on the cubics against the trim on the tables over the envelope (with and without
/// an engine moment, warm starts near and far): the same status and deflection to rounding
/// (1e-14 rad; observed 2e-15), residuals within the tolerance; `Full` and `Values` give the same deflection,
/// residual, slope and coefficient values bit for bit.
#[test]
fn trim_on_cubics_matches_trim_on_tables() {
    let v = Vehicle::winged_cone();
    let disp = Dispersed::new(&v, dispersion(1.0));
    disp.set_density_ratio(0.97);
    let mut worst: f64 = 0.0;
    let mut converged = 0;
    for (i, p) in points(1500).into_iter().enumerate() {
        let k = 0.05 + 0.1 * ((i as f64) * 0.37).fract();
        let cm_e = if i % 3 == 0 { 0.002 } else { 0.0 };
        let warm = if i % 2 == 0 { p[2] } else { 0.0 };
        for (fast, slow) in [
            (
                trim_elevon_output(
                    &v,
                    p[0],
                    p[1],
                    k,
                    cm_e,
                    warm,
                    TrimOutput::Values,
                    &mut OutOfRangeLog::new(),
                ),
                trim_elevon_output(
                    &NoCells(&v),
                    p[0],
                    p[1],
                    k,
                    cm_e,
                    warm,
                    TrimOutput::Values,
                    &mut OutOfRangeLog::new(),
                ),
            ),
            (
                trim_elevon_output(
                    &disp,
                    p[0],
                    p[1],
                    k,
                    cm_e,
                    warm,
                    TrimOutput::Values,
                    &mut OutOfRangeLog::new(),
                ),
                trim_elevon_output(
                    &NoCells(&disp),
                    p[0],
                    p[1],
                    k,
                    cm_e,
                    warm,
                    TrimOutput::Values,
                    &mut OutOfRangeLog::new(),
                ),
            ),
        ] {
            assert_eq!(
                std::mem::discriminant(&fast.status),
                std::mem::discriminant(&slow.status),
                "{p:?} {fast:?} {slow:?}"
            );
            if fast.status == TrimStatus::Converged {
                converged += 1;
                assert!(fast.residual.abs() <= TRIM_TOL && slow.residual.abs() <= TRIM_TOL);
                let e = (fast.delta_e_rad - slow.delta_e_rad).abs();
                worst = worst.max(e);
                assert!(e < 1e-14, "{p:?}: {e:e}");
                assert!(close(fast.g_delta, slow.g_delta, 1e-12));
            }
        }
        let values = trim_elevon_output(
            &disp,
            p[0],
            p[1],
            k,
            cm_e,
            warm,
            TrimOutput::Values,
            &mut OutOfRangeLog::new(),
        );
        let full = trim_elevon_output(
            &disp,
            p[0],
            p[1],
            k,
            cm_e,
            warm,
            TrimOutput::Full,
            &mut OutOfRangeLog::new(),
        );
        assert_eq!(values.delta_e_rad.to_bits(), full.delta_e_rad.to_bits());
        assert_eq!(values.residual.to_bits(), full.residual.to_bits());
        assert_eq!(values.g_delta.to_bits(), full.g_delta.to_bits());
        assert_eq!(values.evaluations, full.evaluations);
        let (a, b) = (values.aero, full.aero);
        assert_eq!(
            [a.cl, a.cd, a.cm, a.dcl[2], a.dcd[2], a.dcm[2]].map(f64::to_bits),
            [b.cl, b.cd, b.cm, b.dcl[2], b.dcd[2], b.dcm[2]].map(f64::to_bits)
        );
    }
    assert!(converged > 2000, "{converged}");
    eprintln!("largest deflection difference {worst:e} rad over {converged} trims");
}
