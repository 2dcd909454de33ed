//! Known optima, each solved from its documented default guess
//! (`Benchmark::default_guess`, stated in `guess_description`).

#![allow(clippy::needless_range_loop)]

use hsv_problems::{
    Benchmark, Brachistochrone, BrysonDenham, DoubleIntegratorSwitch, OrbitRaising, Zermelo,
};
use hsv_tpbvp::{Solution, solve};

fn run(b: &dyn Benchmark) -> Solution {
    let sol = solve(b, b.default_guess(), &b.default_options(), &mut ()).expect("solve");
    eprintln!(
        "{}: converged {} iterations {} fevals {} wall {:.4} s objective {:?} switches {:?} violation {:.2e} optimality {:.2e}",
        b.name(),
        sol.converged,
        sol.iterations,
        sol.fevals,
        sol.wall_s,
        b.objective(&sol),
        sol.switches,
        sol.violation,
        sol.optimality
    );
    assert!(sol.converged, "{} did not converge", b.name());
    sol
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn brachistochrone_time() {
    let b = Brachistochrone::default();
    let sol = run(&b);
    let e = rel(sol.final_time, 1.8016031);
    assert!(e < 1e-5, "t_f = {} rel error {e:e}", sol.final_time);
    // the guess (straight chute, 2.258 s) is far from the optimum
    assert!(sol.history[0].final_time > 2.2);
}

#[test]
fn zermelo_time() {
    let b = Zermelo::default();
    let sol = run(&b);
    let tf = b.final_time(&sol);
    let e = rel(tf, 5.26493205);
    assert!(e < 1e-5, "t_f = {tf} rel error {e:e}");
}

#[test]
fn orbit_raising_radius() {
    let b = OrbitRaising::default();
    let sol = run(&b);
    let r_f = -sol.cost;
    let e = rel(r_f, 1.5252777);
    assert!(e < 1e-5, "r_f = {r_f} rel error {e:e}");
}

#[test]
fn double_integrator_switch_times() {
    let b = DoubleIntegratorSwitch;
    let sol = run(&b);
    let s5 = 5f64.sqrt();
    let (t1, t2) = ((3.0 - s5) / 2.0, (3.0 + s5) / 2.0);
    assert!(
        (sol.switches[0] - t1).abs() < 1e-6,
        "t_s1 = {}",
        sol.switches[0]
    );
    assert!(
        (sol.switches[1] - t2).abs() < 1e-6,
        "t_s2 = {}",
        sol.switches[1]
    );
    assert!((sol.cost - (3.0 - s5)).abs() < 1e-6, "fuel = {}", sol.cost);
}

/// The Bryson-Denham state inequality x <= 1/9 by the method of multipliers:
/// J = 4/(9 l) = 4 within 1e-3 (measured: 1882 iterations, J = 3.998858,
/// x_max = l (1 + 6.2e-4), 9 multiplier updates with the gain raised from
/// 1 to 1e4 along them). The growing penalty alone (`bryson-denham-penalty`)
/// is still short of the optimality tolerance after 20,000 iterations
/// (J = 3.996564, x_max = l (1 + 1.7e-3)); it is run and printed, not
/// asserted.
#[test]
fn bryson_denham_state_inequality() {
    let b = BrysonDenham::default();
    let sol = run(&b);
    let x_max = b.objective(&sol)[1].1;
    assert!(x_max - 1.0 <= 1e-3, "x_max / l = {x_max}");
    let e = rel(sol.cost, b.optimal_cost());
    assert!(e < 1e-3, "J = {} rel error {e:e}", sol.cost);
    let p = BrysonDenham {
        multipliers: false,
        ..b
    };
    let s = solve(&p, p.default_guess(), &p.default_options(), &mut ()).expect("solve");
    eprintln!(
        "{}: converged {} iterations {} objective {:?}",
        p.name(),
        s.converged,
        s.iterations,
        p.objective(&s)
    );
}

/// Bryson's minimum time to climb (dymos data, with dymos' path bounds
/// M <= 1.8 and h >= 100 m as Eq V.9 penalties), from the guidance-law
/// guess (451.8 s). Reference 324.0 s within 0.2 %.
#[test]
fn min_time_climb_time() {
    let b = hsv_problems::MinTimeClimb::dymos().unwrap();
    let sol = run(&b);
    let tf = b.final_time(&sol);
    let e = rel(tf, 324.0);
    assert!(e < 2e-3, "t_f = {tf} rel error {e:e}");
    assert!(
        sol.history[0].cost > 440.0,
        "the guess is far from the optimum"
    );
}

/// An observer that asks to stop (Ctrl-C in the front ends) ends the solve
/// cleanly after that iteration, returning the current iterate marked
/// `interrupted`, identical to the same solve limited to that many iterations.
#[test]
fn observer_stop_returns_the_current_iterate() {
    struct StopAt(usize, usize);
    impl hsv_tpbvp::Observer for StopAt {
        fn on_iteration(&mut self, r: &hsv_tpbvp::IterationRecord) {
            self.1 = r.iteration;
        }
        fn stop_requested(&mut self) -> bool {
            self.1 >= self.0
        }
    }
    let b = Brachistochrone::default();
    let mut obs = StopAt(5, 0);
    let sol = solve(&b, b.default_guess(), &b.default_options(), &mut obs).expect("solve");
    assert!(sol.interrupted && !sol.converged);
    assert_eq!(sol.iterations, 5);
    let mut opts = b.default_options();
    opts.max_iterations = 5;
    let capped = solve(&b, b.default_guess(), &opts, &mut ()).expect("solve");
    assert!(!capped.interrupted);
    assert_eq!(capped.cost.to_bits(), sol.cost.to_bits());
}

/// The observer sees every rejected trial step: on Bryson-Denham (steepest descent, no
/// step-control restarts) the rejections it is told of for each iteration number are the
/// `rejections` of that iteration's record, each with the merit ratio's figures.
#[test]
fn observer_sees_every_rejected_step() {
    #[derive(Default)]
    struct Count {
        records: Vec<hsv_tpbvp::IterationRecord>,
        rejected: std::collections::BTreeMap<usize, usize>,
        last: Option<hsv_tpbvp::RejectionRecord>,
    }
    impl hsv_tpbvp::Observer for Count {
        fn on_iteration(&mut self, r: &hsv_tpbvp::IterationRecord) {
            self.records.push(r.clone());
        }
        fn on_rejection(&mut self, r: &hsv_tpbvp::RejectionRecord) {
            let n = self.rejected.entry(r.iteration).or_default();
            *n += 1;
            assert_eq!(r.rejection, *n);
            assert!(r.step > 0.0 && r.step <= 1.0 && r.trust > 0.0, "{r:?}");
            self.last = Some(r.clone());
        }
    }
    let b = BrysonDenham::default();
    let mut c = Count::default();
    let sol = solve(&b, b.default_guess(), &b.default_options(), &mut c).expect("solve");
    assert!(sol.converged);
    let total: usize = c.records.iter().map(|r| r.rejections).sum();
    eprintln!("{} iterations, {total} rejected trials", sol.iterations);
    assert!(total > 0, "no rejection to observe");
    for r in &c.records {
        assert_eq!(
            c.rejected.get(&r.iteration).copied().unwrap_or(0),
            r.rejections,
            "iteration {}",
            r.iteration
        );
    }
    let last = c.last.unwrap();
    assert!(
        last.cause.contains("merit ratio") || !last.merit_change.is_finite(),
        "{last:?}"
    );
}
