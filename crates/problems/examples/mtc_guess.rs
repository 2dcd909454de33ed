//! Print the min-time-climb guidance guess trajectory (development aid).
use hsv_problems::MinTimeClimb;
use hsv_tpbvp::{Method, sweep_once};

fn main() {
    let p = MinTimeClimb::dymos().unwrap();
    let mut g = p.guidance_guess(50);
    println!("T guess {}", g.params[0]);
    let s = sweep_once(
        &p,
        &mut g,
        &[],
        Method::Rk4 {
            max_step: f64::INFINITY,
        },
    )
    .unwrap();
    for b in (0..s.n_boundaries()).step_by(3) {
        let x = s.state(b);
        let mut u = [0.0];
        g.controls.eval(s.time(b), &mut u);
        println!(
            "s {:.3} h {:8.1} v {:7.2} gam {:7.4} m {:8.1} alpha {:7.4} E {:8.0}",
            s.time(b),
            x[0],
            x[1],
            x[2],
            x[3],
            u[0],
            x[0] + x[1] * x[1] / 19.6133
        );
    }
    println!("psi {:?} cost {}", s.psi, s.cost);
}
