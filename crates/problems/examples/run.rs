//! Solve a benchmark and print the convergence record (development aid).
use hsv_problems::by_name;
use hsv_tpbvp::solve;

fn main() {
    let name = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "brachistochrone".into());
    let verbose = std::env::args().nth(2).is_some();
    let b = by_name(&name).expect("unknown problem");
    let mut opts = b.default_options();
    if let Ok(f) = std::env::var("FLOOR") {
        let f: f64 = f.parse().unwrap();
        opts.weighting = if f <= 0.0 {
            hsv_tpbvp::Weighting::Identity
        } else {
            hsv_tpbvp::Weighting::MinH { floor: f }
        };
    }
    if let Ok(r) = std::env::var("TOLC") {
        opts.tol_constraints = r.parse().unwrap();
    }
    if let Ok(r) = std::env::var("TOLO") {
        opts.tol_optimality = r.parse().unwrap();
    }
    if let Ok(r) = std::env::var("MAXIT") {
        opts.max_iterations = r.parse().unwrap();
    }
    if let Ok(r) = std::env::var("MAXSTEP") {
        opts.method = hsv_tpbvp::Method::Rk4 {
            max_step: r.parse().unwrap(),
        };
    }
    if let Ok(r) = std::env::var("QN") {
        opts.quasi_newton = r.parse().unwrap();
    }
    if std::env::var_os("NOADAPTV").is_some() {
        opts.adapt_v = false;
    }
    if let Ok(r) = std::env::var("RHO") {
        opts.merit_rho = r.parse().unwrap();
    }
    if let Ok(r) = std::env::var("REFINE") {
        opts.refinements = r.parse().unwrap();
    }
    let mut obs = |r: &hsv_tpbvp::IterationRecord| {
        if verbose {
            println!(
                "it {:4} lvl {} nodes {:4} J {:.10} tau {:.8} viol {:.2e} opt {:.2e} alpha {:.2e} trust {:.2e} rej {}",
                r.iteration,
                r.level,
                r.nodes,
                r.cost,
                r.final_time,
                r.violation,
                r.optimality,
                r.alpha,
                r.trust,
                r.rejections
            );
        }
    };
    match solve(b.as_ref(), b.default_guess(), &opts, &mut obs) {
        Ok(s) => {
            if std::env::var_os("DUMP").is_some() {
                for (k, t) in s.times.iter().enumerate().step_by(8) {
                    println!(
                        "t {t:.4} u {:?} x {:?}",
                        &s.control_values[k * b.n_controls()..(k + 1) * b.n_controls()],
                        &s.states[k * b.n_states()..(k + 1) * b.n_states()]
                    );
                }
            }
            println!(
                "{name}: converged {} iters {} fevals {} wall {:.4}s J {:.10} tf {:.10} viol {:.2e} opt {:.2e} obj {:?} sw {:?}",
                s.converged,
                s.iterations,
                s.fevals,
                s.wall_s,
                s.cost,
                b.final_time(&s),
                s.violation,
                s.optimality,
                b.objective(&s),
                s.switches
            )
        }
        Err(e) => println!("{name}: error {e}"),
    }
}
