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
//! The shifts are a piecewise-linear history on the control nodes: a
//! [`ControlHistory`] with one component per inequality and the controls'
//! node spacing, so they interpolate, hold beyond their last node and refine
//! exactly as the controls do.

use crate::control::ControlHistory;

/// The penalty gains and (optionally) the multiplier shifts one sweep uses.
///
/// Built from a gain slice (`&[f64]`, `&Vec<f64>`, `&[f64; N]`: no shift,
/// the plain Eq V.9 penalty) or with [`Penalties::with_shifts`].
#[derive(Debug, Clone, Copy)]
pub struct Penalties<'a> {
    gains: &'a [f64],
    shifts: Option<&'a ControlHistory>,
}

impl<'a> Penalties<'a> {
    /// Gains `K_j` and the shifts `s_j(t)` (component j of `shifts`, on the
    /// controls' node grid; `None`: no shift).
    pub fn with_shifts(gains: &'a [f64], shifts: Option<&'a ControlHistory>) -> Penalties<'a> {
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
    pub fn shift_at_node(&self, j: usize, k: usize) -> f64 {
        self.shifts
            .map_or(0.0, |h| h.node(k.min(h.n_nodes() - 1))[j])
    }

    /// Shift s_j(t) in control segment `seg` (linear between its nodes).
    pub fn shift_in_segment(&self, j: usize, seg: usize, t: f64) -> f64 {
        self.shifts
            .map_or(0.0, |h| h.component_in_segment(seg, t, j))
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
        Penalties {
            gains,
            shifts: None,
        }
    }
}

impl<'a> From<&'a Vec<f64>> for Penalties<'a> {
    fn from(gains: &'a Vec<f64>) -> Self {
        Penalties {
            gains: gains.as_slice(),
            shifts: None,
        }
    }
}

impl<'a, const N: usize> From<&'a [f64; N]> for Penalties<'a> {
    fn from(gains: &'a [f64; N]) -> Self {
        Penalties {
            gains: gains.as_slice(),
            shifts: None,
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
        let p = Penalties::from(&g);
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
        // two inequalities, three nodes (t = 0, 1, 2)
        let s = ControlHistory::from_nodes(2, 1.0, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        let g = [1.0, 1.0];
        let p = Penalties::with_shifts(&g, Some(&s));
        assert_eq!(p.shift_in_segment(0, 0, 0.5), 1.0);
        assert_eq!(p.shift_in_segment(1, 1, 1.5), 4.0);
        assert_eq!(p.shift_at_node(1, 7), 5.0);
        assert_eq!(p.shift_in_segment(0, 2, 2.5), 4.0);
        assert_eq!(Penalties::from(&g).shift_in_segment(0, 1, 1.5), 0.0);
    }
}
