//! One vehicle table: a table file's variables on a shared grid, with the axis
//! units converted (deg <-> rad by the axis-name suffix), the per-axis
//! extrapolation policy of `vehicle.toml`, and out-of-range logging.

use hsv_tables::{
    Extrapolate, LastAxisCubic, LastAxisSection, MultiTable, Scheme, Slopes, Table, TableOptions,
    TablePair, TableSet,
};

use super::config::{Check, PolicyName, SchemeName, SlopesName, TableRef};
use super::error::VehicleError;
use super::log::{OutOfRangeLog, Policy};
use crate::units;

/// Largest axis count of a vehicle table.
pub(crate) const MAX_AXES: usize = 3;

/// Largest variable count of a vehicle table (CL, CD, Cm).
const MAX_VARS: usize = 3;

/// One axis the model needs: accepted file names and, per name, the factor that
/// turns the model's coordinate (rad for angles) into the file's coordinate.
pub(crate) struct AxisSpec {
    pub accepted: &'static [(&'static str, f64)],
}

/// Angles given in degrees: model coordinate \[rad\] x DEG_PER_RAD = table coordinate \[deg\].
const DEG: f64 = units::DEG_PER_RAD;

pub(crate) const MACH: AxisSpec = AxisSpec {
    accepted: &[("mach", 1.0)],
};
pub(crate) const ALPHA: AxisSpec = AxisSpec {
    accepted: &[("alpha_deg", DEG), ("alpha_rad", 1.0)],
};
pub(crate) const DELTA_E: AxisSpec = AxisSpec {
    accepted: &[("delta_e_deg", DEG), ("delta_e_rad", 1.0)],
};
pub(crate) const PHI: AxisSpec = AxisSpec {
    accepted: &[("phi", 1.0)],
};
pub(crate) const Q_PSF: AxisSpec = AxisSpec {
    accepted: &[("q_psf", 1.0)],
};

/// The variables of one vehicle table, evaluated together: one cell search and one
/// set of basis weights for all of them ([`MultiTable`], bit-identical to evaluating
/// each variable's [`Table`]).
#[derive(Debug, Clone)]
pub struct VehicleTable {
    key: &'static str,
    file: String,
    ndim: usize,
    axis_names: [&'static str; MAX_AXES],
    scale: [f64; MAX_AXES],
    lo: [f64; MAX_AXES],
    hi: [f64; MAX_AXES],
    policy: [Policy; MAX_AXES],
    vars: Vec<Table>,
    multi: MultiTable,
}

impl VehicleTable {
    /// Build from a parsed table set, checking axes (names, order) and variables.
    pub(crate) fn build(
        check: &Check<'_>,
        key: &'static str,
        tref: &TableRef,
        set: &TableSet,
        axes: &[AxisSpec],
        vars: &[&str],
    ) -> Result<VehicleTable, VehicleError> {
        let field = format!("{key}.file");
        let found = set.axis_names();
        let expected = axes
            .iter()
            .map(|a| {
                a.accepted
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join("|")
            })
            .collect::<Vec<_>>()
            .join(", ");
        let mismatch = || VehicleError::AxisMismatch {
            file: check.file.to_string(),
            field: field.clone(),
            table_file: set.source().to_string(),
            found: found.join(", ").into(),
            expected: expected.as_str().into(),
        };
        if found.len() != axes.len() {
            return Err(mismatch());
        }
        let mut axis_names = [""; MAX_AXES];
        let mut scale = [1.0; MAX_AXES];
        let mut lo = [0.0; MAX_AXES];
        let mut hi = [0.0; MAX_AXES];
        let mut policy = [Policy::Clamp; MAX_AXES];
        let mut opts = TableOptions::scheme(match tref.scheme {
            SchemeName::Draper => Scheme::Draper,
            SchemeName::TensorHermite => Scheme::TensorHermite,
            SchemeName::Linear => Scheme::Linear,
        })
        .with_slopes(match tref.slopes {
            SlopesName::Draper => Slopes::Draper,
            SlopesName::Monotone => Slopes::MonotoneFritschCarlson,
        });
        for (i, spec) in axes.iter().enumerate() {
            let (name, s) = spec
                .accepted
                .iter()
                .find(|(n, _)| *n == found[i])
                .copied()
                .ok_or_else(mismatch)?;
            axis_names[i] = name;
            scale[i] = s;
            let ax = &set.axes()[i];
            lo[i] = ax.lo();
            hi[i] = ax.hi();
            let p = tref.extrapolate.get(name).ok_or_else(|| {
                check.invalid(
                    &format!("{key}.extrapolate"),
                    format!(
                        "no policy for axis `{name}`; give `{name} = \"clamp\"` or `\"linear\"`"
                    ),
                )
            })?;
            policy[i] = match p {
                PolicyName::Clamp => Policy::Clamp,
                PolicyName::Linear => Policy::Linear,
            };
            opts = opts.with_extrapolate(
                i,
                match p {
                    PolicyName::Clamp => Extrapolate::Clamp,
                    PolicyName::Linear => Extrapolate::LinearExtrapolate,
                },
            );
        }
        if let Some(extra) = tref
            .extrapolate
            .keys()
            .find(|k| !axis_names[..axes.len()].contains(&k.as_str()))
        {
            return Err(check.invalid(
                &format!("{key}.extrapolate.{extra}"),
                format!(
                    "`{extra}` is not an axis of the table; its axes are: {}",
                    found.join(", ")
                ),
            ));
        }
        let mut tables = Vec::with_capacity(vars.len());
        for v in vars {
            if set.values(v).is_none() {
                return Err(VehicleError::MissingVariable {
                    file: check.file.to_string(),
                    field: field.clone(),
                    table_file: set.source().to_string(),
                    var: v.to_string(),
                    available: set.vars().join(", ").into(),
                });
            }
            let t = set.table(v, opts).map_err(|source| VehicleError::Table {
                file: check.file.to_string(),
                field: field.clone(),
                table_file: set.source().to_string(),
                source: Box::new(source),
            })?;
            tables.push(t);
        }
        assert!(
            (1..=MAX_VARS).contains(&tables.len()),
            "vehicle tables have 1 to {MAX_VARS} variables"
        );
        // Same axes and options by construction: cannot fail.
        let multi =
            MultiTable::from_tables(key, &tables).map_err(|source| VehicleError::Table {
                file: check.file.to_string(),
                field: field.clone(),
                table_file: set.source().to_string(),
                source: Box::new(source),
            })?;
        Ok(VehicleTable {
            key,
            file: set.source().to_string(),
            ndim: axes.len(),
            axis_names,
            scale,
            lo,
            hi,
            policy,
            vars: tables,
            multi,
        })
    }

    /// The `vehicle.toml` key of the table (e.g. `aero.basic`).
    pub fn key(&self) -> &'static str {
        self.key
    }

    /// The table file it was loaded from.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// Axis names as in the file.
    pub fn axis_names(&self) -> &[&'static str] {
        &self.axis_names[..self.ndim]
    }

    /// Range `[lo, hi]` of axis `i`, in the file's units.
    pub fn range(&self, i: usize) -> (f64, f64) {
        (self.lo[i], self.hi[i])
    }

    /// Extrapolation policy of axis `i`.
    pub fn policy(&self, i: usize) -> Policy {
        self.policy[i]
    }

    /// Factor from the model's coordinate to the file's (e.g. rad -> deg).
    pub fn scale(&self, i: usize) -> f64 {
        self.scale[i]
    }

    /// The underlying table of variable number `k` (order of the model's variable list).
    pub fn var(&self, k: usize) -> &Table {
        &self.vars[k]
    }

    /// Evaluate every variable at model coordinates `x` (angles in rad): values in
    /// `val[k]`, gradients with respect to the model coordinates in `grad[k]`.
    /// Out-of-range axes are recorded once per call in `log`.
    #[inline]
    pub(crate) fn eval(
        &self,
        x: &[f64],
        val: &mut [f64],
        grad: &mut [[f64; MAX_AXES]],
        log: &mut OutOfRangeLog,
    ) {
        let n = self.ndim;
        let xt = self.table_coords(x);
        let nv = self.vars.len();
        let mut g = [0.0; MAX_VARS * MAX_AXES];
        // NaN coordinates are the only error possible here (lengths are fixed by
        // construction, policies are never `Error`): propagate NaN to the caller.
        let any_oor = match self
            .multi
            .eval_grad(&xt[..n], &mut val[..nv], &mut g[..nv * n])
        {
            Ok(mask) => mask.any(),
            Err(_) => {
                val[..nv].fill(f64::NAN);
                g.fill(f64::NAN);
                false
            }
        };
        for k in 0..nv {
            for i in 0..n {
                grad[k][i] = g[k * n + i] * self.scale[i];
            }
        }
        if any_oor {
            self.log_out_of_range(&xt[..n], log);
        }
    }

    /// `self` and `other` (3-D, the same model coordinates and unit factors) as a
    /// [`TablePair`] that evaluates both with one set of weights (e.g. the engine's CT and
    /// Isp on (phi, Mach, q_psf), whose q_psf axis is degenerate); `None` when the tables do
    /// not share their weights (then evaluate each on its own).
    pub(crate) fn pair(&self, other: &VehicleTable) -> Option<TablePair> {
        if self.ndim != 3 || other.ndim != 3 || self.scale != other.scale {
            return None;
        }
        let p = TablePair::new(&self.multi, &other.multi);
        p.is_shared().then_some(p)
    }

    /// [`VehicleTable::eval_values`] of `a` (values in `va`) and of `b` (in `vb`) at the
    /// model coordinates `x`, through their [`VehicleTable::pair`] `pair`: the same values,
    /// bit for bit, and the same out-of-range records (`a`'s, then `b`'s).
    #[inline]
    pub(crate) fn eval_values_pair(
        (a, b): (&VehicleTable, &VehicleTable),
        pair: &TablePair,
        x: &[f64],
        (va, vb): (&mut [f64], &mut [f64]),
        log: &mut OutOfRangeLog,
    ) {
        let s = &a.scale;
        let xt = [x[0] * s[0], x[1] * s[1], x[2] * s[2]];
        // inside both tables: nothing to record
        if !pair.eval_inside(&xt, va, vb) {
            a.eval_values(x, va, log);
            b.eval_values(x, vb, log);
        }
    }

    /// [`VehicleTable::eval`] of `a` (values `va`, gradients `ga`) and of `b` (`vb`, `gb`) at
    /// `x` through their [`VehicleTable::pair`] `pair`: the same results, bit for bit, and
    /// the same out-of-range records (`a`'s, then `b`'s).
    #[inline]
    pub(crate) fn eval_pair(
        (a, b): (&VehicleTable, &VehicleTable),
        pair: &TablePair,
        x: &[f64],
        (va, ga): (&mut [f64], &mut [[f64; MAX_AXES]]),
        (vb, gb): (&mut [f64], &mut [[f64; MAX_AXES]]),
        log: &mut OutOfRangeLog,
    ) {
        let s = &a.scale;
        let xt = [x[0] * s[0], x[1] * s[1], x[2] * s[2]];
        let (na, nb) = (a.vars.len(), b.vars.len());
        let (mut fa, mut fb) = ([0.0; MAX_VARS * MAX_AXES], [0.0; MAX_VARS * MAX_AXES]);
        let inside = pair.eval_grad_inside(
            &xt,
            (&mut va[..na], &mut fa[..na * 3]),
            (&mut vb[..nb], &mut fb[..nb * 3]),
        );
        if !inside {
            a.eval(x, va, ga, log);
            b.eval(x, vb, gb, log);
            return;
        }
        for (t, gf, out) in [(a, &fa, ga), (b, &fb, gb)] {
            for k in 0..t.vars.len() {
                for i in 0..3 {
                    out[k][i] = gf[k * 3 + i] * t.scale[i];
                }
            }
        }
    }

    /// Record the out-of-range axes of the table coordinates `xt` in `log`.
    #[cold]
    fn log_out_of_range(&self, xt: &[f64], log: &mut OutOfRangeLog) {
        for (i, &xi) in xt.iter().enumerate() {
            if xi < self.lo[i] || xi > self.hi[i] {
                log.record(
                    self.key,
                    self.axis_names[i],
                    xi,
                    self.lo[i],
                    self.hi[i],
                    self.policy[i],
                );
            }
        }
    }

    /// The model coordinates `x` converted to the table's.
    #[inline(always)]
    fn table_coords(&self, x: &[f64]) -> [f64; MAX_AXES] {
        let mut xt = [0.0; MAX_AXES];
        for i in 0..self.ndim {
            xt[i] = x[i] * self.scale[i];
        }
        xt
    }

    /// [`VehicleTable::eval`] without the gradients: the same values (bit for bit) and the
    /// same out-of-range records.
    #[inline]
    pub(crate) fn eval_values(&self, x: &[f64], val: &mut [f64], log: &mut OutOfRangeLog) {
        let n = self.ndim;
        let xt = self.table_coords(x);
        let nv = self.vars.len();
        let any_oor = match self.multi.eval(&xt[..n], &mut val[..nv]) {
            Ok(mask) => mask.any(),
            Err(_) => {
                val[..nv].fill(f64::NAN);
                false
            }
        };
        if any_oor {
            self.log_out_of_range(&xt[..n], log);
        }
    }

    /// The out-of-range records [`VehicleTable::eval`] makes at `x`, without evaluating.
    #[inline]
    pub(crate) fn log_only(&self, x: &[f64], log: &mut OutOfRangeLog) {
        let n = self.ndim;
        let xt = self.table_coords(x);
        // a NaN coordinate is an evaluation error, which records nothing
        if xt[..n].iter().any(|v| v.is_nan()) {
            return;
        }
        if (0..n).any(|i| xt[i] < self.lo[i] || xt[i] > self.hi[i]) {
            self.log_out_of_range(&xt[..n], log);
        }
    }

    /// `k` times this table plus `base`, a table on this table's leading axes (constant along
    /// the last one), as one table with this table's key, axes and variable names
    /// ([`MultiTable::scaled_plus_leading`]); `None` when they do not combine (scheme, axes,
    /// policies, variable count).
    pub(crate) fn scaled_plus_leading(&self, k: f64, base: &VehicleTable) -> Option<VehicleTable> {
        if base.ndim + 1 != self.ndim || base.scale[..base.ndim] != self.scale[..base.ndim] {
            return None;
        }
        let multi = self
            .multi
            .scaled_plus_leading(self.key, k, &base.multi)
            .ok()?;
        Some(VehicleTable {
            multi,
            ..self.clone()
        })
    }

    /// True when an evaluation at the model coordinates `x` would record nothing (every
    /// coordinate inside its axis; a NaN is not).
    #[inline]
    pub(crate) fn in_range(&self, x: &[f64]) -> bool {
        let xt = self.table_coords(x);
        (0..self.ndim).all(|i| xt[i] >= self.lo[i] && xt[i] <= self.hi[i])
    }

    /// The `NV` variables on the cell of the LAST axis holding `x` as cubics
    /// ([`MultiTable::last_axis_cubic`], in TABLE coordinates: the cell bounds and `t` are
    /// in the file's units, e.g. deg, see [`VehicleTable::scale`]), sharing `section` with
    /// [`VehicleTable::eval_last`]. `None` when the table has no such form, the last
    /// coordinate is outside its axis, or a fixed coordinate is out of range or NaN (the
    /// caller then evaluates with [`VehicleTable::eval_last`], which records the
    /// out-of-range axes and applies the policies). Records nothing.
    #[inline]
    pub(crate) fn last_axis_cubic<const NV: usize>(
        &self,
        x: &[f64],
        section: &mut LastAxisSection<NV>,
    ) -> Option<LastAxisCubic<NV>> {
        let xt = self.table_coords(x);
        match self.multi.last_axis_cubic(&xt[..self.ndim], section) {
            Ok(Some(c)) if !c.mask.any() => Some(c),
            _ => None,
        }
    }

    /// The `NV` variables' values and derivatives with respect to the LAST model coordinate
    /// at `x`, as [`VehicleTable::eval`]'s `val[k]` and `grad[k][ndim - 1]` (bit for bit,
    /// same out-of-range records), with the contraction over the other axes reused from
    /// `section` while they stay put ([`MultiTable::eval_last`]).
    #[inline]
    pub(crate) fn eval_last<const NV: usize>(
        &self,
        x: &[f64],
        section: &mut LastAxisSection<NV>,
        val: &mut [f64; NV],
        dlast: &mut [f64; NV],
        log: &mut OutOfRangeLog,
    ) {
        let n = self.ndim;
        let xt = self.table_coords(x);
        let any_oor = match self.multi.eval_last(&xt[..n], section, val, dlast) {
            Ok(mask) => mask.any(),
            Err(_) => {
                val.fill(f64::NAN);
                dlast.fill(f64::NAN);
                false
            }
        };
        for d in dlast.iter_mut() {
            *d *= self.scale[n - 1];
        }
        if any_oor {
            self.log_out_of_range(&xt[..n], log);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{OutOfRangeLog, Vehicle};
    use super::MAX_AXES;

    /// CT and Isp through their shared-weight pair (the winged cone's q_psf axis is degenerate)
    /// against each table on its own and against the single-variable 3-D tables: the same
    /// values and partials (bit for bit; against the 3-D kernel up to the sign of an exact
    /// zero) and the same out-of-range records, inside and outside the grid.
    #[test]
    fn engine_pair_equals_the_separate_tables() {
        let v = Vehicle::winged_cone();
        assert!(
            v.engine.is_some(),
            "CT and Isp share phi and q_psf, q_psf is degenerate"
        );
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a == 0.0 && b == 0.0);
        let (mut log_pair, mut log_sep) = (OutOfRangeLog::new(), OutOfRangeLog::new());
        let mut n = 0;
        for i in 0..23 {
            for j in 0..29 {
                for q in [-50.0, 0.0, 730.0, 1999.5, 5000.0, 5200.0] {
                    let (phi, mach) = (-0.3 + 0.55 * i as f64, -0.5 + 0.93 * j as f64);
                    let p = v.propulsion(phi, mach, q, &mut log_pair);
                    let pv = v.propulsion_values(phi, mach, q, &mut log_pair);
                    let x = [phi, mach, q];
                    let (mut vc, mut gc) = ([0.0; 1], [[0.0; MAX_AXES]; 1]);
                    let (mut vi, mut gi) = ([0.0; 1], [[0.0; MAX_AXES]; 1]);
                    v.ct.eval(&x, &mut vc, &mut gc, &mut log_sep);
                    v.isp.eval(&x, &mut vi, &mut gi, &mut log_sep);
                    v.ct.eval_values(&x, &mut vc, &mut log_sep);
                    v.isp.eval_values(&x, &mut vi, &mut log_sep);
                    assert_eq!(p.ct_ft2.to_bits(), vc[0].to_bits(), "{x:?}");
                    assert_eq!(p.isp_s.to_bits(), vi[0].to_bits(), "{x:?}");
                    assert_eq!(
                        (pv.ct_ft2.to_bits(), pv.isp_s.to_bits()),
                        (p.ct_ft2.to_bits(), p.isp_s.to_bits())
                    );
                    assert_eq!(p.dct.map(f64::to_bits), gc[0].map(f64::to_bits), "{x:?}");
                    assert_eq!(p.disp.map(f64::to_bits), gi[0].map(f64::to_bits), "{x:?}");
                    // the 3-D kernel of the single-variable tables
                    for (t, val, d) in [
                        (v.ct.var(0), p.ct_ft2, p.dct),
                        (v.isp.var(0), p.isp_s, p.disp),
                    ] {
                        let mut g = [0.0; 3];
                        let e = t.eval_grad(&x, &mut g).unwrap();
                        assert!(same(e.value, val), "{x:?}");
                        assert!((0..3).all(|k| same(g[k], d[k])), "{x:?}");
                    }
                    n += 1;
                }
            }
        }
        assert_eq!(n, 23 * 29 * 6);
        assert!(!log_pair.is_empty());
        assert_eq!(log_pair.to_string(), log_sep.to_string());
        // NaN: NaN out, nothing recorded
        let p = v.propulsion(f64::NAN, 5.0, 1000.0, &mut log_pair);
        assert!(p.ct_ft2.is_nan() && p.isp_s.is_nan() && p.dct[1].is_nan());
        assert!(
            v.propulsion_values(0.5, f64::NAN, 1000.0, &mut log_pair)
                .isp_s
                .is_nan()
        );
    }
}
