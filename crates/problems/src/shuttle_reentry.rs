//! Betts' Space Shuttle maximum-crossrange reentry on the Dickmanns model
//! (`hsv_dynamics::dickmanns`, aligned path: spherical, non-rotating, calm, unpowered,
//! exponential atmosphere): maximize the final latitude, from h = 260,000 ft, v = 25,600 ft/s,
//! gamma = -1 deg, psi = 90 deg to the cutoff v = 2,500 ft/s with h = 80,000 ft and gamma = -5 deg.
//! Controls `(C_L, mu)`. Published optimum (Betts): t_f = 2008.59 s, latitude 34.1412 deg.
//!
//! Units: the model's (ft, s, slug, rad).

use hsv_dynamics::dickmanns::{BettsShuttle, Control, NX, State};
use hsv_tpbvp::{ControlHistory, Guess, Method, Problem, Scales, Solution, SolverOptions};

use crate::Benchmark;

/// The heating inequality is `(Qdot - 70) / HEAT_SCALE <= 0` (dimensionless for the penalty).
const HEAT_SCALE: f64 = 70.0;

/// The problem.
#[derive(Debug, Clone)]
pub struct ShuttleReentry {
    /// Constants and model.
    pub shuttle: BettsShuttle,
    /// Impose the heating-rate limit (70 BTU/ft^2/s) as a path inequality (penalty, Eq V.9).
    pub heating_limit: bool,
}

impl ShuttleReentry {
    /// From the embedded data set.
    pub fn betts() -> Result<Self, hsv_dynamics::dickmanns::DickmannsError> {
        Ok(Self {
            shuttle: BettsShuttle::load()?,
            heating_limit: false,
        })
    }
    /// With the heating-rate limit (published optimum 30.6255 deg, t_f 2198.67 s).
    pub fn betts_heating_limited() -> Result<Self, hsv_dynamics::dickmanns::DickmannsError> {
        Ok(Self {
            heating_limit: true,
            ..Self::betts()?
        })
    }
    fn ctl(u: &[f64]) -> Control {
        Control::from([u[0], u[1], 0.0, 0.0, 0.0])
    }
}

impl Problem for ShuttleReentry {
    fn n_states(&self) -> usize {
        NX
    }
    fn n_controls(&self) -> usize {
        2
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn initial_state(&self, _p: &[f64], x0: &mut [f64]) {
        let i = &self.shuttle.initial;
        let x = self.shuttle.state(
            i.h_ft,
            0.0,
            i.theta_deg.to_radians(),
            i.v_ft_s,
            i.gamma_deg.to_radians(),
            i.psi_deg.to_radians(),
        );
        x0.copy_from_slice(x.as_slice());
    }
    fn dynamics(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize, f: &mut [f64]) {
        let xs = State::from_column_slice(x);
        f.copy_from_slice(self.shuttle.model.rhs(&xs, &Self::ctl(u)).as_slice());
    }
    fn dynamics_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    ) {
        let xs = State::from_column_slice(x);
        let e = self.shuttle.model.eval(&xs, &Self::ctl(u));
        for i in 0..NX {
            for j in 0..NX {
                fx[i * NX + j] = e.fx[(i, j)];
            }
            fu[i * 2] = e.fu[(i, 0)];
            fu[i * 2 + 1] = e.fu[(i, 1)];
        }
    }
    fn terminal_cost(&self, _t: f64, x: &[f64]) -> f64 {
        -x[4]
    }
    fn terminal_cost_gradient(&self, _t: f64, _x: &[f64], px: &mut [f64]) -> f64 {
        px[4] = -1.0;
        0.0
    }
    fn cutoff(&self, _t: f64, x: &[f64]) -> f64 {
        self.shuttle.final_.v_ft_s - x[0].hypot(x[3])
    }
    fn cutoff_gradient(&self, _t: f64, x: &[f64], ox: &mut [f64]) -> f64 {
        let v = x[0].hypot(x[3]);
        ox[0] = -x[0] / v;
        ox[3] = -x[3] / v;
        0.0
    }
    fn constraints(&self, _t: f64, x: &[f64], psi: &mut [f64]) {
        let f = &self.shuttle.final_;
        psi[0] = x[2] - self.shuttle.model.shape.r0_ft - f.h_ft;
        psi[1] = x[3].atan2(x[0]) - f.gamma_deg.to_radians();
    }
    fn constraints_jacobian(&self, _t: f64, x: &[f64], px: &mut [f64], _pt: &mut [f64]) {
        px[2] = 1.0;
        let v2 = x[0] * x[0] + x[3] * x[3];
        px[NX] = -x[3] / v2;
        px[NX + 3] = x[0] / v2;
    }
    fn hamiltonian_uu(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        l: &[f64],
        h: &mut [f64],
    ) -> bool {
        let xs = State::from_column_slice(x);
        let ls = State::from_column_slice(l);
        let g = self.shuttle.model.gradient_terms(&xs, &Self::ctl(u), &ls);
        h[0] = g.huu[(0, 0)];
        h[1] = g.huu[(0, 1)];
        h[2] = g.huu[(1, 0)];
        h[3] = g.huu[(1, 1)];
        true
    }
    fn n_inequalities(&self) -> usize {
        usize::from(self.heating_limit)
    }
    fn inequalities(&self, _t: f64, x: &[f64], u: &[f64], _phase: usize, c: &mut [f64]) {
        if self.heating_limit {
            let xs = State::from_column_slice(x);
            c[0] = self.shuttle.heating.value(&self.shuttle.model, &xs, u[0]) / HEAT_SCALE;
        }
    }
    fn inequality_jacobians(
        &self,
        _t: f64,
        x: &[f64],
        u: &[f64],
        _phase: usize,
        cx: &mut [f64],
        cu: &mut [f64],
    ) {
        if self.heating_limit {
            let xs = State::from_column_slice(x);
            let (_, gx, gcl) = self
                .shuttle
                .heating
                .gradient(&self.shuttle.model, &xs, u[0]);
            for j in 0..NX {
                cx[j] = gx[j] / HEAT_SCALE;
            }
            cu[0] = gcl / HEAT_SCALE;
            cu[1] = 0.0;
        }
    }
    fn max_time(&self) -> f64 {
        4000.0
    }
    fn scales(&self) -> Scales {
        Scales {
            states: vec![1e4, 1.0, 1e5, 1e3, 1.0, 1.0, 1.0],
            controls: vec![0.3, 1.0],
            constraints: vec![1e3, 0.01],
            params: vec![],
            cost: 0.1,
            time: 2000.0,
        }
    }
    fn constraint_names(&self) -> Vec<String> {
        vec!["h_f_minus_80000_ft".into(), "gamma_f_plus_5_deg".into()]
    }
}

impl Benchmark for ShuttleReentry {
    fn name(&self) -> &'static str {
        if self.heating_limit {
            "shuttle-reentry-heating"
        } else {
            "shuttle-reentry"
        }
    }
    fn default_guess(&self) -> Guess {
        let cl = self.shuttle.cl_of_alpha_deg(20.0);
        Guess {
            controls: ControlHistory::uniform(2, 2000.0, 40, |_, u| {
                u[0] = cl;
                u[1] = -1.2;
            }),
            switches: vec![],
            params: vec![],
        }
    }
    fn guess_description(&self) -> &'static str {
        "alpha = 20 deg, bank = -1.2 rad throughout; 40 intervals over 2000 s, refined twice"
    }
    fn default_options(&self) -> SolverOptions {
        SolverOptions {
            method: Method::Rk4 { max_step: 5.0 },
            refinements: 2,
            ..SolverOptions::default()
        }
    }
    fn objective(&self, sol: &Solution) -> Vec<(&'static str, f64)> {
        vec![("theta_f_deg", (-sol.cost).to_degrees())]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shuttle_max_crossrange_matches_betts() {
        let p = ShuttleReentry::betts().unwrap();
        let opts = p.default_options();
        let sol = hsv_tpbvp::solve(&p, p.default_guess(), &opts, &mut ());
        match sol {
            Ok(s) => {
                let th = (-s.cost).to_degrees();
                println!(
                    "shuttle: converged {} iterations {} theta_f {th:.6} deg t_f {:.3} s psi {:?} wall {:.2} s",
                    s.converged, s.iterations, s.final_time, s.constraints, s.wall_s
                );
                assert!(s.converged);
                assert!((th - 34.1412).abs() < 0.05, "{th}");
                assert!((s.final_time - 2008.59).abs() < 1.0, "{}", s.final_time);
            }
            Err(e) => panic!("{e}"),
        }
    }

    /// Slow (about 75 s on the 2-core machine: 20,000 steepest-descent iterations) and it ends
    /// at the iteration limit, not at the tolerances: run with `--ignored`. Last measured:
    /// theta_f = 30.6324 deg (Betts 30.6255), t_f = 2200.05 s (Betts 2198.67).
    #[test]
    #[ignore = "about 75 s and stops at the iteration limit; run with --ignored"]
    fn shuttle_max_crossrange_with_heating_limit_matches_betts() {
        // warm start from the unconstrained optimum
        let p0 = ShuttleReentry::betts().unwrap();
        let s0 = hsv_tpbvp::solve(&p0, p0.default_guess(), &p0.default_options(), &mut ()).unwrap();
        let p = ShuttleReentry::betts_heating_limited().unwrap();
        let mut opts = p.default_options();
        opts.refinements = 0;
        opts.max_iterations = 20000;
        opts.penalty = hsv_tpbvp::PenaltySchedule {
            initial_gain: 1e-3,
            factor: 10.0,
            max_gain: 1e6,
            tol: 1e-3,
        };
        let guess = Guess {
            controls: s0.controls.clone(),
            switches: vec![],
            params: vec![],
        };
        let sol = hsv_tpbvp::solve(&p, guess, &opts, &mut ());
        match sol {
            Ok(s) => {
                let th = (-s.cost).to_degrees();
                println!(
                    "shuttle heating: converged {} iterations {} theta_f {th:.4} deg t_f {:.2} s psi {:?}",
                    s.converged, s.iterations, s.final_time, s.constraints
                );
                assert!((th - 30.6255).abs() < 0.05, "{th}");
            }
            Err(e) => panic!("{e}"),
        }
    }
}
