//! The public force breakdown of the 9-state model ([`Model9::forces`],
//! [`hsv_dynamics::ForceBreakdown`]) reproduces the model's rates: the
//! resultant rebuilt from the scalar lift, drag, thrust and alpha (in the
//! wind frame, written independently here), divided by the mass, plus
//! gravity, through the translational equations, gives f's rows 1-6 to
//! 1e-12; the mass flow rebuilt from the thrusts and Isps gives f's mass row.

use hsv_dynamics::eom::translational;
use hsv_dynamics::model7::ModelOptions;
use hsv_dynamics::model9::{Control9, Model9, State9};
use hsv_dynamics::units::{G0_FT_S2, deg_to_rad};
use hsv_dynamics::vehicle::Vehicle;
use hsv_dynamics::vehicle_model::{TestVehicle, VehicleModel};
use hsv_dynamics::{Engines, EvalContext};

fn options(airbreathing: bool, rocket: bool) -> ModelOptions {
    ModelOptions {
        engines: Engines {
            airbreathing,
            rocket,
        },
        ..ModelOptions::default()
    }
}

/// A state at altitude `h` ft, speed `v` ft/s, flight-path angle and alpha
/// (deg), heading 80 deg, latitude 28.5 deg, mass `m` lb.
fn state(h: f64, v: f64, gamma_deg: f64, alpha_deg: f64, m_lb: f64) -> State9 {
    let (g, psi) = (deg_to_rad(gamma_deg), deg_to_rad(80.0));
    State9::from([
        hsv_dynamics::planet::R_REF_FT + h,
        -1.4,
        deg_to_rad(28.5),
        v * g.cos() * psi.cos(),
        v * g.cos() * psi.sin(),
        -v * g.sin(),
        g + deg_to_rad(alpha_deg),
        deg_to_rad(0.3),
        m_lb / G0_FT_S2,
    ])
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 1e-12 * scale.max(b.abs())
}

fn check<V: VehicleModel>(label: &str, model: &Model9<V>, x: &State9, u: &Control9) {
    let mut ctx = EvalContext::default();
    let f = model.f(x, u, &mut ctx);
    let b = model.forces(x, u, &mut ctx);
    let o = &model.options;
    let v = [x[3], x[4], x[5]];
    let vel = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let ev = v.map(|c| c / vel);
    // upward normal to the velocity in its vertical plane: -(e_d - (e_d . e_v) e_v), normalised
    let nd = [-ev[2] * ev[0], -ev[2] * ev[1], 1.0 - ev[2] * ev[2]];
    let nn = (nd[0] * nd[0] + nd[1] * nd[1] + nd[2] * nd[2]).sqrt();
    let up = nd.map(|c| -c / nn);
    let a = b.alpha_rad;
    let along = b.thrust_lbf * a.cos() - b.drag_lbf;
    let normal = b.thrust_lbf * a.sin() + b.lift_lbf;
    let fr: [f64; 3] = std::array::from_fn(|i| along * ev[i] + normal * up[i]);
    let fscale = b.thrust_lbf.abs() + b.drag_lbf.abs() + b.lift_lbf.abs();
    for (i, (r, m)) in fr.iter().zip(&b.force_ned_lbf).enumerate() {
        assert!(
            close(*r, *m, fscale),
            "{label}: force {i}: rebuilt {r} vs {m}"
        );
    }
    // alpha = theta - gamma (Eq V.24)
    let gamma = (-v[2] / v[0].hypot(v[1])).atan();
    assert!(close(a, x[6] - gamma, 1.0), "{label}: alpha");
    assert_eq!(b.delta_e_rad, u[2]);
    let m = x[8];
    let g = o.planet.gravity.accel(x[0], x[2]);
    let t = translational(
        x[0],
        x[2],
        v[0],
        v[1],
        v[2],
        fr[0] / m + g.g_n,
        fr[1] / m,
        fr[2] / m + g.g_d,
        o.planet.omega_rad_s,
    );
    let kin = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
    let acc = (f[3] * f[3] + f[4] * f[4] + f[5] * f[5]).sqrt();
    for i in 0..6 {
        let scale = if i < 3 { kin } else { acc };
        assert!(
            close(t[i], f[i], scale),
            "{label}: row {i}: from the breakdown {} vs f {}",
            t[i],
            f[i]
        );
    }
    // thrust and mass flow parts (Eqs V.30-V.35)
    assert!(close(
        b.thrust_airbreathing_lbf + b.thrust_rocket_lbf,
        b.thrust_lbf,
        b.thrust_lbf.abs()
    ));
    let mut mdot = 0.0;
    if o.engines.airbreathing {
        assert!(b.isp_airbreathing_s > 0.0, "{label}: isp");
        mdot += b.thrust_airbreathing_lbf / (G0_FT_S2 * b.isp_airbreathing_s);
    } else {
        assert_eq!(
            (b.thrust_airbreathing_lbf, b.isp_airbreathing_s),
            (0.0, 0.0)
        );
    }
    if o.engines.rocket {
        let rk = model.vehicle.rocket();
        assert_eq!(b.isp_rocket_s, rk.isp_s);
        assert!(close(
            b.thrust_rocket_lbf,
            rk.thrust_max_lbf / (1.0 + u[1] * u[1]),
            1.0
        ));
        mdot += b.thrust_rocket_lbf / (G0_FT_S2 * b.isp_rocket_s);
    } else {
        assert_eq!((b.thrust_rocket_lbf, b.isp_rocket_s), (0.0, 0.0));
    }
    assert!(close(mdot, b.mass_flow_slug_s, 0.0), "{label}: mass flow");
    assert!(close(-f[8], b.mass_flow_slug_s, 0.0), "{label}: mass row");
    // Q and Mach of the evaluation
    let at = o.atmosphere.eval(x[0] - o.planet.r_ref_ft);
    assert!(close(b.q_psf, 0.5 * at.density_slug_ft3 * vel * vel, 0.0));
    assert!(close(b.mach, vel / at.speed_of_sound_ft_s, 0.0));
    assert!(b.lift_lbf != 0.0 && b.drag_lbf > 0.0 && b.thrust_lbf > 0.0);
}

#[test]
fn nine_state_breakdown_reproduces_the_translational_and_mass_rates() {
    let points = [
        (
            state(2_000.0, 700.0, 5.0, 6.0, 290_000.0),
            [0.9, 1.5, -0.05],
        ),
        (
            state(60_000.0, 4_000.0, 3.0, 3.0, 260_000.0),
            [1.0, 0.7, 0.02],
        ),
        (
            state(95_000.0, 9_000.0, 1.0, 1.5, 220_000.0),
            [1.1, 2.0, 0.1],
        ),
        (
            state(120_000.0, 15_000.0, -0.5, 0.5, 200_000.0),
            [0.8, 0.3, -0.08],
        ),
    ];
    let cone = Vehicle::winged_cone();
    let test = TestVehicle::new();
    for (ab, rk) in [(true, false), (true, true), (false, true)] {
        let mc = Model9::new(cone.clone(), options(ab, rk));
        let mt = Model9::new(test, options(ab, rk));
        for (k, (x, [ua, ur, de])) in points.iter().enumerate() {
            let u = Control9::new(*ua, *ur, *de, 0.01);
            check(&format!("winged-cone ab={ab} rocket={rk} #{k}"), &mc, x, &u);
            check(
                &format!("test vehicle ab={ab} rocket={rk} #{k}"),
                &mt,
                x,
                &u,
            );
        }
    }
}

#[test]
fn breakdown_without_aerodynamics_has_no_lift_or_drag() {
    let o = ModelOptions {
        aerodynamics: false,
        ..options(true, true)
    };
    let m = Model9::new(TestVehicle::new(), o);
    let x = state(60_000.0, 4_000.0, 3.0, 3.0, 260_000.0);
    let b = m.forces(
        &x,
        &Control9::new(1.0, 0.5, 0.0, 0.0),
        &mut EvalContext::default(),
    );
    assert_eq!((b.lift_lbf, b.drag_lbf), (0.0, 0.0));
    assert!(b.thrust_lbf > 0.0);
}
