//! Betts' shuttle reentry, both cases, as `hsv solve --problem shuttle-reentry[-heating]` runs
//! them, with the indirect (multiple-shooting) refinement and the figures for
//! docs/BENCHMARKS.md: `cargo run --release -p hsv-problems --example shuttle_heating`.

use hsv_problems::Benchmark;
use hsv_problems::shuttle_reentry::ShuttleReentry;
use hsv_problems::shuttle_shooting::{ShootingOptions, control_gap, refine};

fn main() {
    let t0 = std::time::Instant::now();
    let p0 = ShuttleReentry::betts().expect("embedded data");
    let s0 = hsv_tpbvp::solve(&p0, p0.default_guess(), &p0.default_options(), &mut ())
        .expect("unconstrained solve");
    println!(
        "unconstrained gradient: converged {} iterations {} theta_f {:.6} deg t_f {:.3} s psi {:?} wall {:.2} s; extremal-control gap {:?}",
        s0.converged,
        s0.iterations,
        (-s0.cost).to_degrees(),
        s0.final_time,
        s0.constraints,
        s0.wall_s,
        control_gap(&p0, &s0)
    );
    for segment_s in [1e4, 100.0] {
        let opts = ShootingOptions {
            segment_s,
            ..ShootingOptions::default()
        };
        println!("  indirect: {:?}", refine(&p0, &s0, &opts));
    }
    println!("unconstrained total {:.2} s", t0.elapsed().as_secs_f64());

    let p = ShuttleReentry::betts_heating_limited().expect("embedded data");
    let t0 = std::time::Instant::now();
    let pl = p.heating_pipeline().expect("heating pipeline");
    let c = &pl.continuation;
    println!(
        "heating continuation: {} iterations {:.2} s, steps (limit, theta_f deg, iterations) {:?}",
        c.iterations, c.wall_s, c.steps
    );
    println!(
        "rounds at the limit (gradient iterations, theta_f deg, shooting converged, Newton iterations) {:?}; extremal {:?}; pipeline {:.2} s",
        pl.rounds, pl.extremal, pl.wall_s
    );
    let s = hsv_tpbvp::solve(&p, pl.guess, &p.default_options(), &mut ()).expect("heating solve");
    println!(
        "heating gradient from the extremal guess: converged {} iterations {} theta_f {:.6} deg t_f {:.3} s qmax {:.4} psi {:?} optimality {:.2e} wall {:.2} s; extremal-control gap {:?}",
        s.converged,
        s.iterations,
        (-s.cost).to_degrees(),
        s.final_time,
        p.max_heat_rate(&s),
        s.constraints,
        s.optimality,
        s.wall_s,
        control_gap(&p, &s)
    );
    let r = p.indirect(&s);
    println!("  indirect from the final gradient solution: {r:?}");
    println!("heating total {:.2} s", t0.elapsed().as_secs_f64());
}
