//! Control time histories: nodes plus linear interpolation.
//!
//! The history is what the steepest-descent iteration updates. Nodes are
//! equally spaced at `spacing` from t = 0; when the cutoff time tau moves,
//! nodes are appended (holding the last value, which is also how the history
//! extrapolates) or dropped beyond tau, so no value is ever resampled and the
//! free final time costs no interpolation noise. Mesh refinement halves the
//! spacing, which is exact for a piecewise-linear history.

/// A piecewise-linear control history u(t) with `m` components.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlHistory {
    m: usize,
    spacing: f64,
    /// Number of nodes (kept explicitly so that m = 0 histories still define
    /// the integration grid).
    n: usize,
    /// Node values, node-major: `values[k * m + i]`.
    values: Vec<f64>,
}

impl ControlHistory {
    /// A history with nodes `0, h, 2h, ...` covering `[0, t_end]` (at least
    /// two nodes), initialised from `guess(t, u)`.
    pub fn uniform(
        m: usize,
        t_end: f64,
        n_intervals: usize,
        mut guess: impl FnMut(f64, &mut [f64]),
    ) -> ControlHistory {
        let n_intervals = n_intervals.max(1);
        let spacing = t_end / n_intervals as f64;
        let mut values = vec![0.0; (n_intervals + 1) * m];
        for k in 0..=n_intervals {
            guess(k as f64 * spacing, &mut values[k * m..(k + 1) * m]);
        }
        ControlHistory {
            m,
            spacing,
            n: n_intervals + 1,
            values,
        }
    }

    /// Control dimension.
    pub fn m(&self) -> usize {
        self.m
    }
    /// Node spacing h.
    pub fn spacing(&self) -> f64 {
        self.spacing
    }
    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.n
    }
    /// Time of node k.
    pub fn node_time(&self, k: usize) -> f64 {
        k as f64 * self.spacing
    }
    /// Values at node k.
    pub fn node(&self, k: usize) -> &[f64] {
        &self.values[k * self.m..(k + 1) * self.m]
    }
    /// Mutable values at node k.
    pub fn node_mut(&mut self, k: usize) -> &mut [f64] {
        let m = self.m;
        &mut self.values[k * m..(k + 1) * m]
    }
    /// All node values, node-major.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
    /// Mutable node values, node-major.
    pub fn values_mut(&mut self) -> &mut [f64] {
        &mut self.values
    }

    /// A history from its node values (node-major, `values.len() / m` nodes,
    /// at least two) with nodes `0, spacing, 2 spacing, ...`.
    pub fn from_nodes(m: usize, spacing: f64, values: Vec<f64>) -> ControlHistory {
        let n = values.len().checked_div(m).unwrap_or(2);
        ControlHistory {
            m,
            spacing,
            n,
            values,
        }
    }

    /// Interpolation weights `(w0, w1)` of nodes `seg` and `seg + 1` at t.
    #[inline]
    fn weights(&self, seg: usize, t: f64) -> (f64, f64) {
        let w1 = ((t - self.node_time(seg)) / self.spacing).clamp(0.0, 1.0);
        (1.0 - w1, w1)
    }

    /// Evaluate u(t) into `out` within segment `seg` (between nodes `seg` and
    /// `seg + 1`); beyond the last node the last value is held.
    pub fn eval_in_segment(&self, seg: usize, t: f64, out: &mut [f64]) {
        let m = self.m;
        if m == 0 {
            return;
        }
        let n = self.n_nodes();
        if seg + 1 >= n {
            out.copy_from_slice(self.node(n - 1));
            return;
        }
        let (w0, w1) = self.weights(seg, t);
        let a = &self.values[seg * m..(seg + 1) * m];
        let b = &self.values[(seg + 1) * m..(seg + 2) * m];
        for i in 0..m {
            out[i] = w0 * a[i] + w1 * b[i];
        }
    }

    /// Component `i` of u(t) within segment `seg` (as [`ControlHistory::eval_in_segment`]).
    pub fn component_in_segment(&self, seg: usize, t: f64, i: usize) -> f64 {
        let (m, n) = (self.m, self.n_nodes());
        if seg + 1 >= n {
            return self.values[(n - 1) * m + i];
        }
        let (w0, w1) = self.weights(seg, t);
        w0 * self.values[seg * m + i] + w1 * self.values[(seg + 1) * m + i]
    }

    /// Evaluate u(t) (segment found from t).
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        let seg = self.segment_of(t);
        self.eval_in_segment(seg, t, out);
    }

    /// Index of the segment containing t (clamped to the history).
    pub fn segment_of(&self, t: f64) -> usize {
        let n = self.n_nodes();
        if n < 2 || t <= 0.0 {
            return 0;
        }
        ((t / self.spacing).floor() as usize).min(n - 2)
    }

    /// Make the history end with the first node at or after `t_end`
    /// (appending held values or dropping nodes as needed).
    pub fn fit_to(&mut self, t_end: f64) {
        let need = ((t_end / self.spacing).ceil() as usize).max(1) + 1;
        self.resize_nodes(need);
    }

    /// Resize to exactly `n_nodes` nodes, holding the last value when growing.
    pub fn resize_nodes(&mut self, n_nodes: usize) {
        let n_nodes = n_nodes.max(2);
        let cur = self.n;
        self.n = n_nodes;
        if self.m == 0 {
            return;
        }
        if n_nodes < cur {
            self.values.truncate(n_nodes * self.m);
        } else {
            for _ in cur..n_nodes {
                self.values
                    .extend_from_within((cur - 1) * self.m..cur * self.m);
            }
        }
    }

    /// Unwrap component `i` with period `period` along the nodes so that
    /// adjacent node values differ by at most half a period.
    pub fn unwrap(&mut self, i: usize, period: f64) {
        let m = self.m;
        for k in 1..self.n {
            let prev = self.values[(k - 1) * m + i];
            let v = &mut self.values[k * m + i];
            let d = *v - prev;
            *v -= period * (d / period).round();
        }
    }

    /// Halve the node spacing (exact for the piecewise-linear history).
    pub fn refine(&mut self) {
        let m = self.m;
        let n = self.n_nodes();
        self.n = 2 * n - 1;
        self.spacing *= 0.5;
        if m == 0 {
            return;
        }
        let mut v = Vec::with_capacity((2 * n - 1) * m);
        for k in 0..n {
            v.extend_from_slice(self.node(k));
            if k + 1 < n {
                for i in 0..m {
                    v.push(0.5 * (self.values[k * m + i] + self.values[(k + 1) * m + i]));
                }
            }
        }
        self.values = v;
    }
}
