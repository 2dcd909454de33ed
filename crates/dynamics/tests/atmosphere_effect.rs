//! What the smooth atmosphere changes: a climb through the 11 km tropopause (where leg 1 meets
//! Q = 1000 psf) integrated with the exact US76 and with the C2 smooth model, same controls.
//! The trajectories agree to the smooth model's 1e-3 accuracy, while the Jacobian entry
//! d(v3')/dr, which a gradient optimizer integrates in its costate equations (Eq V.42), jumps
//! at the boundary with the exact model and is continuous with the smooth one.

use hsv_dynamics::EvalContext;
use hsv_dynamics::atmosphere::{Atmosphere, AtmosphereKind};
use hsv_dynamics::model7::{Control7, Model7, ModelOptions, State7};
use hsv_dynamics::vehicle::Vehicle;

struct Run {
    final_state: State7,
    max_step_jump_dfdr: f64,
    q_hist: Vec<f64>,
}

fn climb(kind: AtmosphereKind) -> Run {
    let m = Model7::new(
        Vehicle::winged_cone(),
        ModelOptions {
            atmosphere: Atmosphere::new(kind),
            ..ModelOptions::default()
        },
    );
    let r0 = m.options.planet.r_ref_ft;
    let gam: f64 = 12f64.to_radians();
    let v = 1_600.0;
    let mut x = State7::from([
        r0 + 30_000.0,
        4.9,
        0.5,
        v * gam.cos(),
        0.0,
        -v * gam.sin(),
        290_000.0 / 32.174,
    ]);
    let u = Control7::from([1.0, 0.0, 3f64.to_radians()]);
    let mut ctx = EvalContext::new();
    let dt = 0.02;
    let mut prev: Option<f64> = None;
    let mut max_jump: f64 = 0.0;
    let mut q_hist = Vec::new();
    for _ in 0..2500 {
        let e = m.eval(&x, &u, &mut ctx);
        let d = e.fx[(5, 0)];
        if let Some(p) = prev {
            max_jump = max_jump.max((d - p).abs() / p.abs());
        }
        prev = Some(d);
        let a = m.options.atmosphere.eval(x[0] - r0);
        let vv = x[3] * x[3] + x[4] * x[4] + x[5] * x[5];
        q_hist.push(0.5 * a.density_slug_ft3 * vv);
        let k1 = e.f;
        let k2 = m.f(&(x + k1 * (dt / 2.0)), &u, &mut ctx);
        let k3 = m.f(&(x + k2 * (dt / 2.0)), &u, &mut ctx);
        let k4 = m.f(&(x + k3 * dt), &u, &mut ctx);
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
    }
    Run {
        final_state: x,
        max_step_jump_dfdr: max_jump,
        q_hist,
    }
}

#[test]
fn smooth_atmosphere_removes_the_jacobian_jump_at_the_tropopause_and_keeps_the_trajectory() {
    let e = climb(AtmosphereKind::Us76);
    let s = climb(AtmosphereKind::Smooth);
    let t = climb(AtmosphereKind::Table1km);
    let r0 = 20_909_723.0;
    let h = |x: &State7| x[0] - r0;
    let vel = |x: &State7| (x[3] * x[3] + x[4] * x[4] + x[5] * x[5]).sqrt();
    assert!(
        h(&e.final_state) > 45_000.0,
        "the climb must cross 11 km: {}",
        h(&e.final_state)
    );
    let dq = e
        .q_hist
        .iter()
        .zip(&s.q_hist)
        .map(|(a, b)| ((a - b) / a).abs())
        .fold(0.0, f64::max);
    let dqt = e
        .q_hist
        .iter()
        .zip(&t.q_hist)
        .map(|(a, b)| ((a - b) / a).abs())
        .fold(0.0, f64::max);
    let (dh, dv, dm) = (
        h(&s.final_state) - h(&e.final_state),
        vel(&s.final_state) - vel(&e.final_state),
        s.final_state[6] - e.final_state[6],
    );
    eprintln!(
        "50 s climb 30,000 -> {:.0} ft ({:.0} ft/s): smooth - us76: altitude {dh:.2} ft, speed {dv:.3} ft/s, mass {dm:.3e} slug, max |dQ|/Q {dq:.2e} (table1km: {dqt:.2e}); largest step-to-step jump of d(v3')/dr: us76 {:.2e}, smooth {:.2e}, table1km {:.2e}",
        h(&e.final_state),
        vel(&e.final_state),
        e.max_step_jump_dfdr,
        s.max_step_jump_dfdr,
        t.max_step_jump_dfdr
    );
    assert!(dq < 1.5e-3);
    assert!(
        e.max_step_jump_dfdr > 20.0 * s.max_step_jump_dfdr,
        "{} vs {}",
        e.max_step_jump_dfdr,
        s.max_step_jump_dfdr
    );
}
