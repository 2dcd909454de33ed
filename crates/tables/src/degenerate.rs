//! A 3-D tensor-product table whose LAST axis is degenerate (the data do not
//! vary along it, e.g. an engine deck digitized without its dynamic-pressure
//! dependence), kept a second time as 2-D cell blocks for the AVX2 kernel
//! `kernel::avx2::flat3`.
//!
//! The axis is degenerate when, at every node, the record entries with a
//! derivative along the last axis are zero and the others are the same bits
//! as at the first node of that axis (detected when the table is built; the
//! tensor slopes of data that are constant along an axis are exactly zero,
//! for the seed's secant rule and for Fritsch-Carlson alike). The 3-D kernel
//! then reads, for the two corners along the last axis, the same records, so
//! its two partial sums along that axis are the same bits: the flat kernel
//! computes one of them from a 2-D cell block and folds it with the last
//! axis' weights as the 3-D kernel does (see `flat3` for the proof that the
//! results are the same bits, up to the sign of an exact zero).
//!
//! Block layout, per cell `(i0, i1)` of the first two axes and per variable,
//! 16 `f64` (4 vectors of 4 lanes, lane `2 c1 + d1` = corner `c1` along
//! axis 1, derivative `d1` along it, of the records at `(i0 + c0, i1 + c1, 0)`):
//! `[a_lo, b_lo, a_hi, b_hi]`, `a` = lower (`c0 = 0`), `b` = upper node along
//! axis 0, `lo` = no derivative along axis 0, `hi` = the derivative along it.

use crate::table::Inner;

/// `f64`s of one (cell, variable) block.
pub(crate) const BLOCK: usize = 16;

/// The 2-D cell blocks of a 3-D tensor-product table with a degenerate last
/// axis (see the module docs).
#[derive(Debug)]
pub(crate) struct DegenerateLast {
    /// Blocks, cell-major then variable, starting at `data[start]` (32-byte
    /// aligned: one block is two cache lines at most).
    data: Vec<f64>,
    start: usize,
    /// Cells along axis 1 (`n1 - 1`).
    cells1: usize,
    /// Number of variables.
    nv: usize,
}

impl DegenerateLast {
    /// The blocks of `inner` (a [`crate::MultiTable`]'s data: `nv`
    /// variables, records `vrec` apart) when it is a 3-D tensor-product
    /// table whose last axis is degenerate; `None` otherwise.
    pub(crate) fn detect(inner: &Inner, vrec: usize, nv: usize) -> Option<DegenerateLast> {
        if inner.opts.scheme != crate::Scheme::TensorHermite || inner.axes.len() != 3 || vrec != 8 {
            return None;
        }
        let n: Vec<usize> = inner.axes.iter().map(crate::Axis::len).collect();
        let rec = |i0: usize, i1: usize, i2: usize, v: usize| -> &[f64] {
            let node = (i0 * n[1] + i1) * n[2] + i2;
            &inner.data[inner.start + node * inner.rec + v * vrec..][..8]
        };
        for i0 in 0..n[0] {
            for i1 in 0..n[1] {
                for v in 0..nv {
                    let first = rec(i0, i1, 0, v);
                    for i2 in 0..n[2] {
                        let r = rec(i0, i1, i2, v);
                        // slot bit 0 = derivative along the last axis
                        let same = (0..8).all(|s| {
                            if s & 1 == 1 {
                                r[s] == 0.0
                            } else {
                                r[s].to_bits() == first[s].to_bits()
                            }
                        });
                        if !same {
                            return None;
                        }
                    }
                }
            }
        }
        let (cells0, cells1) = (n[0] - 1, n[1] - 1);
        let len = cells0 * cells1 * nv * BLOCK;
        // 4 spare f64s to align the first block to 32 bytes (never resized).
        let mut data = vec![0.0; len + 4];
        let start = ((32 - data.as_ptr() as usize % 32) % 32) / 8;
        for i0 in 0..cells0 {
            for i1 in 0..cells1 {
                for v in 0..nv {
                    let at = start + ((i0 * cells1 + i1) * nv + v) * BLOCK;
                    let blk = &mut data[at..at + BLOCK];
                    // vectors a_lo, b_lo, a_hi, b_hi: (node along axis 0, derivative along it)
                    for (j, &(c0, d0)) in [(0, 0), (1, 0), (0, 1), (1, 1)].iter().enumerate() {
                        for c1 in 0..2 {
                            let r = rec(i0 + c0, i1 + c1, 0, v);
                            for d1 in 0..2 {
                                // 3-D slot: d0 in bit 2, d1 in bit 1, no d2
                                blk[j * 4 + 2 * c1 + d1] = r[4 * d0 + 2 * d1];
                            }
                        }
                    }
                }
            }
        }
        Some(DegenerateLast {
            data,
            start,
            cells1,
            nv,
        })
    }

    /// The block of cell `(i0, i1)`, variable 0 (the other variables follow,
    /// [`BLOCK`] apart): `nv * BLOCK` entries. `i0`, `i1` are cell indices
    /// of the table's axes 0 and 1 (at most `len - 2`, as `Axis::locate`
    /// returns them).
    #[inline(always)]
    pub(crate) fn blocks(&self, i0: usize, i1: usize) -> &[f64] {
        let len = self.nv * BLOCK;
        let at = self.start + (i0 * self.cells1 + i1) * len;
        debug_assert!(i1 < self.cells1 && at + len <= self.data.len());
        // SAFETY: a cell `(i0, i1)` of the table has a block of `len`
        // entries at `at` (built for every cell, `i0 <= n0 - 2`, `i1 <= n1 - 2`).
        unsafe { self.data.get_unchecked(at..at + len) }
    }
}
