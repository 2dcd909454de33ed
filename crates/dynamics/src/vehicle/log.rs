//! [`OutOfRangeLog`]: which table was evaluated outside its grid, on which axis,
//! how far, and what the table's extrapolation policy did about it.
//!
//! Fixed capacity, no allocation: one slot per (table, axis, side); each slot keeps
//! the number of out-of-range evaluations and the farthest value seen.

use std::fmt;

/// Extrapolation policy of one table axis, as named in `vehicle.toml`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// `"clamp"`: the boundary value is used (zero slope along that axis).
    Clamp,
    /// `"linear"`: continue along the boundary tangent.
    Linear,
}

impl Policy {
    /// The word used in `vehicle.toml`.
    pub fn as_str(self) -> &'static str {
        match self {
            Policy::Clamp => "clamp",
            Policy::Linear => "linear",
        }
    }
}

/// Side of the range that was left.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Below the first grid value.
    Below,
    /// Above the last grid value.
    Above,
}

/// One (table, axis, side) record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutOfRangeEntry {
    /// Table key, e.g. `aero.basic` (the `vehicle.toml` section naming the file).
    pub table: &'static str,
    /// Axis name as in the table file, e.g. `alpha_deg`.
    pub axis: &'static str,
    /// Which end of the range was passed.
    pub side: Side,
    /// The farthest value seen on this side, in the axis' own units.
    pub worst: f64,
    /// First grid value of the axis.
    pub lo: f64,
    /// Last grid value of the axis.
    pub hi: f64,
    /// The axis' extrapolation policy.
    pub policy: Policy,
    /// Number of out-of-range evaluations recorded.
    pub count: u64,
}

impl fmt::Display for OutOfRangeEntry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ends = match self.side {
            Side::Below => "starts",
            Side::Above => "ends",
        };
        let at = match self.side {
            Side::Below => self.lo,
            Side::Above => self.hi,
        };
        write!(
            f,
            "{} evaluated at {} = {} ({} time(s)); table {} at {} (range [{}, {}], extrapolation: {})",
            self.table,
            self.axis,
            self.worst,
            self.count,
            ends,
            at,
            self.lo,
            self.hi,
            self.policy.as_str()
        )
    }
}

/// Capacity of the log (5 tables x 3 axes x 2 sides = 30 are possible for the vehicle model).
pub const LOG_CAPACITY: usize = 32;

/// Collects out-of-range table evaluations without allocating.
#[derive(Debug, Clone, Copy)]
pub struct OutOfRangeLog {
    entries: [Option<OutOfRangeEntry>; LOG_CAPACITY],
    len: usize,
    /// Records that did not fit (cannot happen for the built-in tables).
    overflow: u64,
}

impl Default for OutOfRangeLog {
    fn default() -> Self {
        Self::new()
    }
}

impl OutOfRangeLog {
    /// An empty log.
    pub const fn new() -> Self {
        OutOfRangeLog {
            entries: [None; LOG_CAPACITY],
            len: 0,
            overflow: 0,
        }
    }

    /// Record one out-of-range coordinate.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &mut self,
        table: &'static str,
        axis: &'static str,
        value: f64,
        lo: f64,
        hi: f64,
        policy: Policy,
    ) {
        let side = if value < lo { Side::Below } else { Side::Above };
        for e in self.entries[..self.len].iter_mut().flatten() {
            if e.table == table && e.axis == axis && e.side == side {
                e.count += 1;
                let farther = match side {
                    Side::Below => value < e.worst,
                    Side::Above => value > e.worst,
                };
                if farther {
                    e.worst = value;
                }
                return;
            }
        }
        if self.len < LOG_CAPACITY {
            self.entries[self.len] = Some(OutOfRangeEntry {
                table,
                axis,
                side,
                worst: value,
                lo,
                hi,
                policy,
                count: 1,
            });
            self.len += 1;
        } else {
            self.overflow += 1;
        }
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of distinct (table, axis, side) records.
    pub fn len(&self) -> usize {
        self.len
    }

    /// The records, in the order first seen.
    pub fn entries(&self) -> impl Iterator<Item = &OutOfRangeEntry> {
        self.entries[..self.len].iter().flatten()
    }

    /// Find the record of one table axis (either side).
    pub fn find(&self, table: &str, axis: &str) -> Option<&OutOfRangeEntry> {
        self.entries().find(|e| e.table == table && e.axis == axis)
    }

    /// Forget everything.
    pub fn clear(&mut self) {
        *self = Self::new();
    }

    /// Merge another log into this one (counts add, the farthest value wins).
    pub fn merge(&mut self, other: &OutOfRangeLog) {
        for e in other.entries() {
            let before = self.find_side(e.table, e.axis, e.side).map(|x| x.count);
            self.record(e.table, e.axis, e.worst, e.lo, e.hi, e.policy);
            if let Some(x) = self.find_side_mut(e.table, e.axis, e.side) {
                x.count = before.unwrap_or(0) + e.count;
            }
        }
        self.overflow += other.overflow;
    }

    fn find_side(&self, table: &str, axis: &str, side: Side) -> Option<&OutOfRangeEntry> {
        self.entries()
            .find(|e| e.table == table && e.axis == axis && e.side == side)
    }

    fn find_side_mut(
        &mut self,
        table: &str,
        axis: &str,
        side: Side,
    ) -> Option<&mut OutOfRangeEntry> {
        self.entries[..self.len]
            .iter_mut()
            .flatten()
            .find(|e| e.table == table && e.axis == axis && e.side == side)
    }
}

impl fmt::Display for OutOfRangeLog {
    /// One line per record; `all tables within range` when empty.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return write!(f, "all tables within range");
        }
        for (i, e) in self.entries().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{e}")?;
        }
        if self.overflow > 0 {
            write!(
                f,
                "\n({} further records did not fit the log)",
                self.overflow
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_count_and_keep_the_farthest_value() {
        let mut log = OutOfRangeLog::new();
        assert!(log.is_empty());
        log.record("propulsion.ct", "mach", 25.3, 0.0, 25.0, Policy::Clamp);
        log.record("propulsion.ct", "mach", 26.0, 0.0, 25.0, Policy::Clamp);
        log.record("propulsion.ct", "mach", 25.5, 0.0, 25.0, Policy::Clamp);
        log.record("aero.basic", "alpha_deg", -3.0, -1.0, 12.0, Policy::Linear);
        assert_eq!(log.len(), 2);
        let e = log.find("propulsion.ct", "mach").unwrap();
        assert_eq!(e.count, 3);
        assert_eq!(e.worst, 26.0);
        let text = log.to_string();
        assert!(
            text.contains("propulsion.ct evaluated at mach = 26"),
            "{text}"
        );
        assert!(text.contains("table ends at 25"), "{text}");
        assert!(text.contains("extrapolation: clamp"), "{text}");
        assert!(text.contains("alpha_deg = -3"), "{text}");
        assert!(text.contains("table starts at -1"), "{text}");
        let mut other = OutOfRangeLog::new();
        other.merge(&log);
        other.merge(&log);
        assert_eq!(other.find("propulsion.ct", "mach").unwrap().count, 6);
    }
}
