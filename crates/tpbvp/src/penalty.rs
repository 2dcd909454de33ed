//! The inequality penalties of Eq V.9 as the sweeps evaluate them.
//!
//! Every inequality `c_j(t, x, u) <= 0` adds to the running cost
//!
//! ```text
//! K_j [ max(0, c_j + s_j(t))^2 - s_j(t)^2 ]
//! ```
//!
//! With no shift (`s_j = 0`) this is the seed's exterior penalty
//! `K_j max(0, c_j)^2` (Eq V.9), whose gain the solver raises while a
//! converged iterate still violates an inequality. With a shift it is the
//! Powell-Hestenes-Rockafellar augmented Lagrangian of the path inequality
//! with multiplier function `mu_j(t) = 2 K_j s_j(t) >= 0`: minimizing it at
//! a fixed gain and updating `s_j <- max(0, s_j + c_j)` (the method of
//! multipliers, `mu <- max(0, mu + 2 K c)`) converges to the constrained
//! optimum without the gain growing, so the subproblems keep their
//! conditioning (Bertsekas 1982, ch. 3; Nocedal & Wright 2006, section 17.4).
//!
//! The shift is a piecewise-linear function of time on the control nodes
//! (the same grid and the same interpolation as [`ControlHistory`]), stored
//! node-major with `n_inequalities` values per node; beyond the stored nodes
//! the last value is held, as the control history does.

use crate::control::ControlHistory;

/// The penalty gains and (optionally) the multiplier shifts one sweep uses.
///
/// Built from a gain slice (`&[f64]`, `&Vec<f64>`, `&[f64; N]`: no shift,
/// the plain Eq V.9 penalty) or with [`Penalties::with_shifts`].
#[derive(Debug, Clone, Copy)]
pub struct Penalties<'a> {
    gains: &'a [f64],
    shifts: &'a [f64],
}

impl<'a> Penalties<'a> {
    /// Gains `K_j` and node-major shifts `s[k * n_inequalities + j]` (an
    /// empty slice: no shift).
    pub fn with_shifts(gains: &'a [f64], shifts: &'a [f64]) -> Penalties<'a> {
        Penalties { gains, shifts }
    }

    /// The gains K_j.
    pub fn gains(&self) -> &'a [f64] {
        self.gains
    }

    fn gain(&self, j: usize) -> f64 {
        self.gains.get(j).copied().unwrap_or(0.0)
    }

    /// Shift s_j at control node `k` (held beyond the last stored node).
    pub fn shift_at_node(&self, j: usize, k: usize, ni: usize) -> f64 {
        if self.shifts.is_empty() || ni == 0 {
            return 0.0;
        }
        let nn = self.shifts.len() / ni;
        self.shifts[k.min(nn - 1) * ni + j]
    }

    /// Shift s_j(t) in control segment `seg` (linear between its nodes).
    pub fn shift_in_segment(
        &self,
        j: usize,
        ni: usize,
        ctrl: &ControlHistory,
        seg: usize,
        t: f64,
    ) -> f64 {
        if self.shifts.is_empty() || ni == 0 {
            return 0.0;
        }
        let nn = self.shifts.len() / ni;
        if seg + 1 >= nn {
            return self.shifts[(nn - 1) * ni + j];
        }
        let w1 = ((t - ctrl.node_time(seg)) / ctrl.spacing()).clamp(0.0, 1.0);
        (1.0 - w1) * self.shifts[seg * ni + j] + w1 * self.shifts[(seg + 1) * ni + j]
    }

    /// The penalty term of inequality j at value `c` and shift `s`: its
    /// value `K [max(0, c + s)^2 - s^2]` and its slope in c, `2 K max(0, c + s)`
    /// (zero where the term is inactive; there the Gauss-Newton curvature
    /// `2 K c_u^T c_u` is not added either).
    pub fn term(&self, j: usize, c: f64, s: f64) -> (f64, f64) {
        let k = self.gain(j);
        if s == 0.0 {
            // the plain Eq V.9 penalty (bit for bit the unshifted formula)
            if c > 0.0 {
                (k * c * c, 2.0 * k * c)
            } else {
                (0.0, 0.0)
            }
        } else {
            let a = (c + s).max(0.0);
            (k * (a * a - s * s), 2.0 * k * a)
        }
    }
}

impl<'a> From<&'a [f64]> for Penalties<'a> {
    fn from(gains: &'a [f64]) -> Self {
        Penalties { gains, shifts: &[] }
    }
}

impl<'a> From<&'a Vec<f64>> for Penalties<'a> {
    fn from(gains: &'a Vec<f64>) -> Self {
        Penalties {
            gains: gains.as_slice(),
            shifts: &[],
        }
    }
}

impl<'a, const N: usize> From<&'a [f64; N]> for Penalties<'a> {
    fn from(gains: &'a [f64; N]) -> Self {
        Penalties {
            gains: gains.as_slice(),
            shifts: &[],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unshifted_term_is_the_exterior_penalty() {
        let g = [3.0];
        let p = Penalties::from(&g);
        assert_eq!(p.term(0, 0.5, 0.0), (3.0 * 0.25, 3.0));
        assert_eq!(p.term(0, -0.5, 0.0), (0.0, 0.0));
    }

    #[test]
    fn shifted_term_slope_matches_central_differences() {
        let g = [2.0];
        let s = [0.3, 0.3];
        let p = Penalties::with_shifts(&g, &s);
        for c in [-0.5, -0.2, 0.1, 0.7] {
            let h = 1e-6;
            let fd = (p.term(0, c + h, 0.3).0 - p.term(0, c - h, 0.3).0) / (2.0 * h);
            assert!((fd - p.term(0, c, 0.3).1).abs() < 1e-8, "c {c}: {fd}");
        }
        // inactive below -s: the constant -K s^2 only
        assert_eq!(p.term(0, -0.5, 0.3), (-2.0 * 0.09, 0.0));
    }

    #[test]
    fn shift_interpolates_on_the_control_nodes_and_holds_beyond() {
        let ctrl = ControlHistory::uniform(1, 2.0, 2, |_, u| u[0] = 0.0);
        let g = [1.0, 1.0];
        // two inequalities, three nodes (t = 0, 1, 2)
        let s = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let p = Penalties::with_shifts(&g, &s);
        assert_eq!(p.shift_in_segment(0, 2, &ctrl, 0, 0.5), 1.0);
        assert_eq!(p.shift_in_segment(1, 2, &ctrl, 1, 1.5), 4.0);
        assert_eq!(p.shift_at_node(1, 7, 2), 5.0);
        assert_eq!(p.shift_in_segment(0, 2, &ctrl, 2, 2.5), 4.0);
    }
}
