//! The [`Problem`] trait: what the solver needs to know about an optimal
//! control problem in the Bolza form of the seed (Eqs V.38-V.46).
//!
//! All vectors are plain slices and all matrices are dense row-major slices
//! (`a[i * ncols + j]`). The solver owns every buffer and zeroes it before an
//! optional method is called, so a default (empty) implementation means
//! "identically zero".
//!
//! Sign conventions:
//! * the cutoff function Omega(t, x) is negative before the cutoff; forward
//!   integration ends at the first time it reaches zero (Eq V.40);
//! * the problem *minimises* J = phi(t, x(tau)) + integral of L (Eq V.39); a
//!   maximisation is written as minimising the negative;
//! * the terminal equality constraints are Psi(t, x(tau)) = 0 (Eq V.44);
//! * switch times t_s1 <= t_s2 <= ... split the trajectory into phases
//!   0, 1, ...: the dynamics and the running cost may change at each (Eq V.38);
//! * optional static parameters p enter only through the initial state
//!   x(0) = x0(p) (used for free final time by time scaling, see the
//!   problems crate).

/// An optimal control problem for the steepest-descent sweep.
///
/// Dimensions must be constant over the life of a solve.
pub trait Problem {
    /// State dimension n.
    fn n_states(&self) -> usize;
    /// Control dimension m (may be zero: switch times or parameters only).
    fn n_controls(&self) -> usize;
    /// Number q of terminal equality constraints Psi (Eq V.44).
    fn n_constraints(&self) -> usize;
    /// Number of switch (discontinuity) times (Eq V.38); phases are
    /// `0..=n_switches`.
    fn n_switches(&self) -> usize {
        0
    }
    /// Number of static parameters entering the initial state.
    fn n_params(&self) -> usize {
        0
    }
    /// Number of inequality constraints c(t, x, u) <= 0, each treated by the
    /// penalty of Eq V.9, K max(0, c)^2, added to the running cost.
    fn n_inequalities(&self) -> usize {
        0
    }

    /// Initial state x0(p) (length n).
    fn initial_state(&self, p: &[f64], x0: &mut [f64]);
    /// Jacobian dx0/dp (n x n_params, row-major). Default: zero.
    fn initial_state_jacobian(&self, p: &[f64], x0_p: &mut [f64]) {
        let _ = (p, x0_p);
    }

    /// State derivative f(t, x, u, phase) (Eq V.38).
    fn dynamics(&self, t: f64, x: &[f64], u: &[f64], phase: usize, f: &mut [f64]);
    /// Jacobians f_x (n x n) and f_u (n x m), row-major.
    fn dynamics_jacobians(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        phase: usize,
        fx: &mut [f64],
        fu: &mut [f64],
    );

    /// Running cost L(t, x, u, phase) (Eq V.39). Default: zero.
    fn running_cost(&self, t: f64, x: &[f64], u: &[f64], phase: usize) -> f64 {
        let _ = (t, x, u, phase);
        0.0
    }
    /// Gradients L_x (n) and L_u (m). Default: zero.
    fn running_cost_gradients(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        phase: usize,
        lx: &mut [f64],
        lu: &mut [f64],
    ) {
        let _ = (t, x, u, phase, lx, lu);
    }

    /// Terminal cost phi(t, x) (Eq V.39). Default: zero.
    fn terminal_cost(&self, t: f64, x: &[f64]) -> f64 {
        let _ = (t, x);
        0.0
    }
    /// Gradient phi_x (n); returns phi_t. Default: zero.
    fn terminal_cost_gradient(&self, t: f64, x: &[f64], phi_x: &mut [f64]) -> f64 {
        let _ = (t, x, phi_x);
        0.0
    }

    /// Cutoff function Omega(t, x): negative before the cutoff, zero at the
    /// terminal time tau (Eq V.40).
    fn cutoff(&self, t: f64, x: &[f64]) -> f64;
    /// Gradient Omega_x (n); returns Omega_t.
    fn cutoff_gradient(&self, t: f64, x: &[f64], omega_x: &mut [f64]) -> f64;

    /// Terminal equality constraints Psi(t, x) (q) (Eq V.44). Default: none.
    fn constraints(&self, t: f64, x: &[f64], psi: &mut [f64]) {
        let _ = (t, x, psi);
    }
    /// Jacobian Psi_x (q x n, row-major) and Psi_t (q).
    fn constraints_jacobian(&self, t: f64, x: &[f64], psi_x: &mut [f64], psi_t: &mut [f64]) {
        let _ = (t, x, psi_x, psi_t);
    }

    /// Hessian H_uu (m x m) of H = L + lambda^T f for the given multiplier
    /// vector lambda (the min-H weighting of Dickmanns Eqs 72-74 / Gottlieb).
    /// Return `false` (the default) if not provided; the solver then uses the
    /// scaled identity weighting.
    fn hamiltonian_uu(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        phase: usize,
        lambda: &[f64],
        huu: &mut [f64],
    ) -> bool {
        let _ = (t, x, u, phase, lambda, huu);
        false
    }

    /// Inequality constraint values c(t, x, u) (<= 0 when satisfied).
    fn inequalities(&self, t: f64, x: &[f64], u: &[f64], phase: usize, c: &mut [f64]) {
        let _ = (t, x, u, phase, c);
    }
    /// Jacobians c_x (n_ineq x n) and c_u (n_ineq x m), row-major.
    fn inequality_jacobians(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        phase: usize,
        cx: &mut [f64],
        cu: &mut [f64],
    ) {
        let _ = (t, x, u, phase, cx, cu);
    }

    /// State-triggered switching condition S(t, x) of `phase` (for problems
    /// without switch times): negative while the phase lasts; the phase ends,
    /// and `phase + 1` begins, where S reaches zero (located within the step
    /// like the cutoff). The costates jump there by
    /// `lambda- = lambda+ + S_x^T (H+ - H-) / Sdot-` and
    /// `Lambda- = Lambda+ + S_x^T Lambda+^T (f+ - f-) / Sdot-`, with
    /// `Sdot- = S_x f- + S_t`. Default: none.
    fn switch_condition(&self, t: f64, x: &[f64], phase: usize) -> Option<f64> {
        let _ = (t, x, phase);
        None
    }
    /// Gradient S_x (n) of the switching condition of `phase`; returns S_t.
    fn switch_condition_gradient(&self, t: f64, x: &[f64], phase: usize, sx: &mut [f64]) -> f64 {
        let _ = (t, x, phase, sx);
        0.0
    }

    /// Period of control component `i` if it is an angle (e.g. `2 pi`).
    /// Periodic components are unwrapped along the node history after every
    /// correction (adjacent nodes differ by less than half a period), so the
    /// linear interpolation between nodes never sweeps the long way round.
    /// Default: not periodic.
    fn control_period(&self, i: usize) -> Option<f64> {
        let _ = i;
        None
    }

    /// Forward integration fails (and the step is rejected) if the cutoff has
    /// not been reached by this time.
    fn max_time(&self) -> f64;

    /// Reference magnitudes used for scaling; see [`Scales`].
    fn scales(&self) -> Scales {
        Scales::unit(self)
    }

    /// Names of the terminal constraints (for reports). Default `psi0`, ...
    fn constraint_names(&self) -> Vec<String> {
        (0..self.n_constraints())
            .map(|i| format!("psi{i}"))
            .collect()
    }
}

/// Reference magnitudes: the solver measures everything in these units.
///
/// * `states` weights the adaptive integrator's error norm (absolute
///   tolerance per state = `atol * states[i]`);
/// * `controls` and `params` set the identity weighting U = diag(u_ref^2) *
///   t_ref / J_ref and V = diag(p_ref^2) / J_ref, and the trust region;
/// * `constraints` scales the violation measure max |Psi_i / psi_ref_i|;
/// * `cost` scales the optimality measure and the merit function;
/// * `time` is the reference duration t_ref.
#[derive(Debug, Clone, PartialEq)]
pub struct Scales {
    /// Per-state reference magnitude (n).
    pub states: Vec<f64>,
    /// Per-control reference magnitude (m).
    pub controls: Vec<f64>,
    /// Per-constraint reference magnitude (q).
    pub constraints: Vec<f64>,
    /// Per switch time then per parameter reference magnitude.
    pub params: Vec<f64>,
    /// Cost reference magnitude J_ref.
    pub cost: f64,
    /// Reference duration t_ref.
    pub time: f64,
}

impl Scales {
    /// All reference magnitudes equal to one.
    pub fn unit<P: Problem + ?Sized>(p: &P) -> Scales {
        Scales {
            states: vec![1.0; p.n_states()],
            controls: vec![1.0; p.n_controls()],
            constraints: vec![1.0; p.n_constraints()],
            params: vec![1.0; p.n_switches() + p.n_params()],
            cost: 1.0,
            time: 1.0,
        }
    }
}
