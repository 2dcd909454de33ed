//! Time the pieces of a min-time-climb sweep (development aid).
use hsv_problems::{Benchmark, MinTimeClimb};
use hsv_tpbvp::{Problem, Sweep};
use std::time::Instant;

fn main() {
    let p = MinTimeClimb::dymos().unwrap();
    let mut g = p.default_guess();
    let method = p.default_options().method;
    let mut s = Sweep::new(&p);
    let n = 200;
    let t0 = Instant::now();
    for _ in 0..n {
        s.forward(
            &p,
            &mut g.controls,
            &g.switches,
            &g.params,
            &[1.0, 1.0],
            method,
            1_000_000,
        )
        .unwrap();
    }
    let tf = t0.elapsed().as_secs_f64() / n as f64;
    let t0 = Instant::now();
    for _ in 0..n {
        s.backward(&p, &g.controls, &g.switches, &g.params, &[1.0, 1.0], method)
            .unwrap();
    }
    let tb = t0.elapsed().as_secs_f64() / n as f64;
    let x = [5000.0, 250.0, 0.1, 18000.0, 320.0];
    let u = [0.05];
    let mut f = [0.0; 5];
    let mut fx = [0.0; 25];
    let mut fu = [0.0; 5];
    let t0 = Instant::now();
    let m = 100_000;
    for k in 0..m {
        let xx = [x[0] + k as f64 * 1e-3, x[1], x[2], x[3], x[4]];
        p.dynamics(0.0, &xx, &u, 0, &mut f);
    }
    let td = t0.elapsed().as_secs_f64() / m as f64;
    let t0 = Instant::now();
    for k in 0..m {
        let xx = [x[0] + k as f64 * 1e-3, x[1], x[2], x[3], x[4]];
        p.dynamics_jacobians(0.0, &xx, &u, 0, &mut fx, &mut fu);
    }
    let tj = t0.elapsed().as_secs_f64() / m as f64;
    println!(
        "forward {:.1} us, backward {:.1} us, steps {}, f {:.0} ns, jac {:.0} ns",
        tf * 1e6,
        tb * 1e6,
        s.steps.len(),
        td * 1e9,
        tj * 1e9
    );
}
