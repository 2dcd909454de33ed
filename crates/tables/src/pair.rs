//! [`TablePair`]: two multi-variable tables evaluated at the same point with
//! one cell search and one set of weights on the axes they share.

use crate::error::TableError;
use crate::kernel;
use crate::multi::MultiTable;
use crate::table::AxisMask;

/// Two [`MultiTable`]s `a` and `b` queried at the same point (e.g. an
/// engine's thrust coefficient and specific impulse on (phi, Mach, q)),
/// whose grids may differ on their middle axis (e.g. one extra Mach node).
///
/// When both are 3-D tensor-product tables with a degenerate last axis
/// ([`MultiTable::degenerate_last_axis`]) and the same first and last axes
/// (names and points), a point inside both tables is evaluated with one set
/// of lane-packed weights for the four distinct axes (AVX2): the results
/// are those of [`MultiTable::eval`] / [`MultiTable::eval_grad`] on each
/// table, bit for bit (every lane computes its axis' weights as the single
/// table does). Any other case (other tables, no AVX2, a coordinate out of
/// range or NaN) evaluates each table on its own, with its own
/// extrapolation policies and errors. Allocates nothing; `Send + Sync`;
/// clones share the data.
///
/// ```
/// use hsv_tables::{Axis, MultiTable, Scheme, TableOptions, TablePair};
/// let ax = |mach: Vec<f64>| vec![
///     Axis::new("phi", vec![0.0, 0.5, 1.0]).unwrap(),
///     Axis::new("mach", mach).unwrap(),
///     Axis::new("q_psf", vec![0.0, 5000.0]).unwrap(),
/// ];
/// let opts = TableOptions::scheme(Scheme::TensorHermite);
/// let data = |n: usize| (0..n).map(|i| ((i / 2) as f64 * 0.9).cos()).collect::<Vec<f64>>();
/// let ct = MultiTable::new("ct", ax(vec![1.0, 2.0, 4.0]), vec![("ct".into(), data(18))], opts)
///     .unwrap();
/// let isp = MultiTable::new("isp", ax(vec![1.0, 1.5, 2.0, 4.0]), vec![("isp".into(), data(24))],
///     opts).unwrap();
/// let pair = TablePair::new(&ct, &isp);
/// let x = [0.7, 1.8, 1200.0];
/// let (mut a, mut b) = ([0.0], [0.0]);
/// let [ma, mb] = pair.eval(&x, &mut a, &mut b);
/// assert!(!ma.unwrap().any() && !mb.unwrap().any());
/// let (mut a1, mut b1) = ([0.0], [0.0]);
/// ct.eval(&x, &mut a1).unwrap();
/// isp.eval(&x, &mut b1).unwrap();
/// assert_eq!((a, b), (a1, b1));
/// ```
#[derive(Debug, Clone)]
pub struct TablePair {
    a: MultiTable,
    b: MultiTable,
    /// Both flat, with the same axes 0 and 2.
    shared: bool,
}

impl TablePair {
    /// Pair `a` and `b` (clones share the data). Never fails: tables that
    /// do not share their weights are evaluated one after the other.
    pub fn new(a: &MultiTable, b: &MultiTable) -> TablePair {
        let shared = a.degenerate_last_axis()
            && b.degenerate_last_axis()
            && a.axes()[0] == b.axes()[0]
            && a.axes()[2] == b.axes()[2];
        TablePair {
            a: a.clone(),
            b: b.clone(),
            shared,
        }
    }

    /// True when points inside both tables take the shared-weight path
    /// (on CPUs with AVX2).
    pub fn is_shared(&self) -> bool {
        self.shared
    }

    /// The first table.
    pub fn first(&self) -> &MultiTable {
        &self.a
    }

    /// The second table.
    pub fn second(&self) -> &MultiTable {
        &self.b
    }

    /// True when the shared path may run for these buffers (lengths as the
    /// tables require).
    #[inline(always)]
    fn fits(&self, x: usize, va: usize, vb: usize, grads: Option<(usize, usize)>) -> bool {
        let (na, nb) = (self.a.nvars(), self.b.nvars());
        self.shared
            && x == 3
            && va >= na
            && vb >= nb
            && grads.is_none_or(|(ga, gb)| ga >= 3 * na && gb >= 3 * nb)
    }

    /// The shared-weight path alone: the values of `a`'s variables in
    /// `va[..a.nvars()]` and of `b`'s in `vb[..b.nvars()]` at `x`, and
    /// `true`, when the point lies inside both tables (no axis out of range)
    /// and the pair shares its weights on this CPU; otherwise `false` and
    /// nothing written (then use [`TablePair::eval`] or each table's own
    /// evaluation, which apply the extrapolation policies and report errors).
    /// The values are [`TablePair::eval`]'s, bit for bit.
    #[inline]
    pub fn eval_inside(&self, x: &[f64], va: &mut [f64], vb: &mut [f64]) -> bool {
        if !self.fits(x.len(), va.len(), vb.len(), None) {
            return false;
        }
        let (na, nb) = (self.a.nvars(), self.b.nvars());
        match (self.a.flat_parts(), self.b.flat_parts()) {
            (Some(a), Some(b)) => {
                kernel::pair_f64::<false>(a, b, x, &mut va[..na], &mut [], &mut vb[..nb], &mut [])
            }
            _ => false,
        }
    }

    /// [`TablePair::eval_inside`] with the gradients (`ga[v * 3 + k]`, `gb`
    /// alike, as [`TablePair::eval_grad`]).
    #[inline]
    pub fn eval_grad_inside(
        &self,
        x: &[f64],
        (va, ga): (&mut [f64], &mut [f64]),
        (vb, gb): (&mut [f64], &mut [f64]),
    ) -> bool {
        if !self.fits(x.len(), va.len(), vb.len(), Some((ga.len(), gb.len()))) {
            return false;
        }
        let (na, nb) = (self.a.nvars(), self.b.nvars());
        match (self.a.flat_parts(), self.b.flat_parts()) {
            (Some(a), Some(b)) => {
                kernel::pair_f64::<true>(a, b, x, &mut va[..na], ga, &mut vb[..nb], gb)
            }
            _ => false,
        }
    }

    /// The values of `a`'s variables in `va[..a.nvars()]` and of `b`'s in
    /// `vb[..b.nvars()]` at `x`, with each table's out-of-range mask (or
    /// error), as [`MultiTable::eval`] on each.
    #[inline]
    pub fn eval(
        &self,
        x: &[f64],
        va: &mut [f64],
        vb: &mut [f64],
    ) -> [Result<AxisMask, TableError>; 2] {
        if self.eval_inside(x, va, vb) {
            return [Ok(AxisMask(0)), Ok(AxisMask(0))];
        }
        [self.a.eval(x, va), self.b.eval(x, vb)]
    }

    /// Values and gradients of both tables at `x` (`ga[v * 3 + k]`: variable
    /// `v` of `a` along axis `k`, `gb` alike), with each table's mask or
    /// error, as [`MultiTable::eval_grad`] on each.
    #[inline]
    pub fn eval_grad(
        &self,
        x: &[f64],
        (va, ga): (&mut [f64], &mut [f64]),
        (vb, gb): (&mut [f64], &mut [f64]),
    ) -> [Result<AxisMask, TableError>; 2] {
        if self.eval_grad_inside(x, (&mut *va, &mut *ga), (&mut *vb, &mut *gb)) {
            return [Ok(AxisMask(0)), Ok(AxisMask(0))];
        }
        [self.a.eval_grad(x, va, ga), self.b.eval_grad(x, vb, gb)]
    }
}
