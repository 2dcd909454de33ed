//! Solution histories: named channels against time, the solver's iteration
//! record and a summary, and their MCAP form (viewable in Foxglove).
//!
//! A [`History`] is built from a [`hsv_tpbvp::Solution`] by
//! [`History::from_solution`] with a [`ChannelSource`]: the problem's names
//! for its states and controls (units in the names: `altitude_ft`, `q_psf`,
//! `v_m_s`) and any derived channels it can evaluate at a sample (Mach,
//! dynamic pressure, ...). Costate channels are named after the states:
//! `lambda_<state>` for the costates and `Lambda_<constraint>__<state>` for
//! the constraint adjoints (Eqs V.42-V.46), in the solver's independent
//! variable. [`write_mcap`] and [`read_mcap`] move a history through an MCAP
//! file (JSON messages with `jsonschema` schemas, zstd chunks, `log_time` =
//! simulation time in ns); the topics are documented in `docs/MCAP.md`.
//!
//! Channel naming convention: `<quantity>[_<unit>[_<per-unit>...]]`, e.g.
//! `qdot_psf_s` is psf/s and `accel_inertial_ft_s2` is ft/s^2; see
//! [`naming::split_unit`]. The time axis is `time_s`.
//!
//! ```
//! use hsv_cli::histories::{History, benchmarks};
//! let bench = hsv_problems::by_name("brachistochrone").unwrap();
//! let sol = hsv_tpbvp::solve(bench.as_ref(), bench.default_guess(),
//!                            &bench.default_options(), &mut ()).unwrap();
//! let channels = benchmarks::channels("brachistochrone").unwrap();
//! let h = History::from_solution(&sol, channels.as_ref(), &bench.constraint_names(),
//!                                "problem brachistochrone").unwrap();
//! assert_eq!(h.states.names(), ["x_m", "y_m", "v_m_s"]);
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("b.mcap");
//! hsv_cli::histories::write_mcap(&path, &h).unwrap();
//! let back = hsv_cli::histories::read_mcap(&path).unwrap();
//! assert_eq!(back.time_s, h.time_s);
//! ```

pub mod benchmarks;
pub mod error;
pub mod mcap_file;
pub mod naming;

pub use error::HistoryError;
pub use mcap_file::{read_mcap, write_mcap};

use hsv_tpbvp::{IterationRecord, Solution};
use serde_json::{Map, Value};

/// Field names reserved in every sampled message.
pub const RESERVED: &[&str] = &["time_s", "phase"];

/// Channels sampled on a common time grid: `names.len()` values per sample,
/// stored row-major (sample-major).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    names: Vec<String>,
    values: Vec<f64>,
}

impl Series {
    /// A series of `values.len() / names.len()` samples. With no names the
    /// series holds no values.
    pub fn new(
        what: &'static str,
        names: Vec<String>,
        values: Vec<f64>,
        rows: usize,
    ) -> Result<Series, HistoryError> {
        let expected = rows * names.len();
        if values.len() != expected {
            return Err(HistoryError::Shape {
                what,
                got: values.len(),
                expected,
                rows,
                width: names.len(),
            });
        }
        Ok(Series { names, values })
    }

    /// Channel names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Channels per sample.
    pub fn width(&self) -> usize {
        self.names.len()
    }

    /// All values, sample-major.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The values of sample `i` (one per channel).
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.names.len();
        &self.values[i * w..(i + 1) * w]
    }

    /// Position of channel `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Every sample of channel `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.index(name)?;
        let w = self.names.len();
        Some(self.values.iter().skip(j).step_by(w).copied().collect())
    }
}

/// A named value (terminal constraints, objectives).
#[derive(Debug, Clone, PartialEq)]
pub struct Named {
    /// Name, units in it.
    pub name: String,
    /// Value.
    pub value: f64,
}

/// The solve at a glance, written as the last message of the file
/// (topic `/summary`).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// What was solved, e.g. `problem brachistochrone` or `leg 2`.
    pub source: String,
    /// Converged to the tolerances.
    pub converged: bool,
    /// Accepted iterations.
    pub iterations: usize,
    /// Solver wall time, s.
    pub wall_s: f64,
    /// Cost J.
    pub cost: f64,
    /// Physical final time (last sample), s.
    pub final_time_s: f64,
    /// Scaled terminal-constraint violation max |Psi_i / psi_ref_i|.
    pub violation: f64,
    /// Final optimality measure Q.
    pub optimality: f64,
    /// Terminal constraints Psi by name.
    pub terminal: Vec<Named>,
    /// Constraint multiplier estimates nu, in constraint order.
    pub multipliers: Vec<f64>,
    /// Switch times, in the solver's independent variable.
    pub switch_times_s: Vec<f64>,
    /// Initial-state parameters.
    pub params: Vec<f64>,
    /// The configuration the solve ran with, echoed (any JSON; `null` if none).
    pub config: Value,
    /// Further application figures (objectives, propellant, reports), by name.
    pub extra: Map<String, Value>,
}

/// A solution history: samples on the solver's integration grid, the
/// iteration record and the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct History {
    /// Physical time of each sample, s.
    pub time_s: Vec<f64>,
    /// Phase (number of switch times passed) of each sample.
    pub phase: Vec<usize>,
    /// State channels (topic `/trajectory`).
    pub states: Series,
    /// Derived channels (topic `/trajectory`, after the states).
    pub derived: Series,
    /// Control channels (topic `/controls`).
    pub controls: Series,
    /// Costates and constraint adjoints (topic `/costates`).
    pub costates: Series,
    /// One record per solver iteration (topic `/solver/iterations`).
    pub iterations: Vec<IterationRecord>,
    /// The summary (topic `/summary`).
    pub summary: Summary,
}

/// What a problem tells the history about its channels.
pub trait ChannelSource {
    /// State names, units in them (one per state).
    fn state_names(&self) -> Vec<String>;
    /// Control names, units in them (one per control).
    fn control_names(&self) -> Vec<String>;
    /// Derived-channel names, units in them.
    fn derived_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Evaluate the derived channels at one sample (solver time `t`, state
    /// `x`, control `u`, phase); `out` has one slot per derived name.
    fn derived(
        &self,
        t: f64,
        x: &[f64],
        u: &[f64],
        phase: usize,
        out: &mut [f64],
    ) -> Result<(), String> {
        let _ = (t, x, u, phase, out);
        Ok(())
    }
    /// Physical time, s, of solver time `t` at state `x` (differs from `t`
    /// for time-scaled problems).
    fn time_s(&self, t: f64, x: &[f64]) -> f64 {
        let _ = x;
        t
    }
}

fn check_names<'a>(names: impl IntoIterator<Item = &'a String>) -> Result<(), HistoryError> {
    let mut seen = std::collections::HashSet::new();
    for n in names {
        if n.is_empty() {
            return Err(HistoryError::BadName {
                name: n.clone(),
                problem: "empty",
            });
        }
        if RESERVED.contains(&n.as_str()) {
            return Err(HistoryError::BadName {
                name: n.clone(),
                problem: "reserved (time_s and phase are written by the history)",
            });
        }
        if !seen.insert(n.as_str()) {
            return Err(HistoryError::BadName {
                name: n.clone(),
                problem: "repeated",
            });
        }
    }
    Ok(())
}

/// Check that `got` values fill `rows` samples of `width` channels.
pub(crate) fn check_shape(
    what: &'static str,
    got: usize,
    rows: usize,
    width: usize,
) -> Result<(), HistoryError> {
    if got == rows * width {
        Ok(())
    } else {
        Err(HistoryError::Shape {
            what,
            got,
            expected: rows * width,
            rows,
            width,
        })
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), HistoryError> {
    if got == expected {
        Ok(())
    } else {
        Err(HistoryError::Names {
            what,
            got,
            expected,
        })
    }
}

/// Phase of each grid point: the number of switch times passed. A switch
/// time that appears twice on the grid (the two sides of a switch) counts
/// as passed from its second occurrence on.
fn phases(times: &[f64], switches: &[f64]) -> Vec<usize> {
    (0..times.len())
        .map(|i| {
            let t = times[i];
            let before = switches.iter().filter(|&&s| s < t).count();
            let at = switches.iter().filter(|&&s| s == t).count();
            if at > 0 && i > 0 && times[i - 1] == t {
                before + at
            } else {
                before
            }
        })
        .collect()
}

impl History {
    /// Build a history from a solve result: states, controls, costates and
    /// constraint adjoints on the solver's grid, the derived channels the
    /// source evaluates, the iteration record and the summary
    /// (`config = null`, `extra` empty: fill them in before writing).
    pub fn from_solution(
        sol: &Solution,
        channels: &dyn ChannelSource,
        constraint_names: &[String],
        source: &str,
    ) -> Result<History, HistoryError> {
        let rows = sol.times.len();
        let state_names = channels.state_names();
        let control_names = channels.control_names();
        let derived_names = channels.derived_names();
        let n = sol
            .states
            .len()
            .checked_div(rows)
            .unwrap_or(state_names.len());
        let m = (sol.control_values.len())
            .checked_div(rows)
            .unwrap_or(control_names.len());
        check_len("state", state_names.len(), n)?;
        check_len("control", control_names.len(), m)?;
        check_len("constraint", constraint_names.len(), sol.constraints.len())?;
        let q = constraint_names.len();
        let states = Series::new("states", state_names.clone(), sol.states.clone(), rows)?;
        let controls = Series::new("controls", control_names, sol.control_values.clone(), rows)?;

        let mut costate_names: Vec<String> =
            state_names.iter().map(|s| format!("lambda_{s}")).collect();
        for c in constraint_names {
            for s in &state_names {
                costate_names.push(format!("Lambda_{c}__{s}"));
            }
        }
        check_shape("costates", sol.costates.len(), rows, n)?;
        check_shape(
            "constraint adjoints",
            sol.constraint_adjoints.len(),
            rows,
            n * q,
        )?;
        let mut costate_values = Vec::with_capacity(rows * n * (1 + q));
        for k in 0..rows {
            costate_values.extend_from_slice(&sol.costates[k * n..(k + 1) * n]);
            let adj = &sol.constraint_adjoints[k * n * q..(k + 1) * n * q];
            // solver layout: n x q row-major per sample; channels: constraint-major
            for j in 0..q {
                for i in 0..n {
                    costate_values.push(adj[i * q + j]);
                }
            }
        }
        let costates = Series::new("costates", costate_names, costate_values, rows)?;
        check_names(
            states
                .names()
                .iter()
                .chain(&derived_names)
                .chain(controls.names())
                .chain(costates.names()),
        )?;

        let phase = phases(&sol.times, &sol.switches);
        let mut time_s = Vec::with_capacity(rows);
        let nd = derived_names.len();
        let mut derived_values = vec![0.0; rows * nd];
        for k in 0..rows {
            let x = states.row(k);
            let u = controls.row(k);
            let ts = channels.time_s(sol.times[k], x);
            if !(ts.is_finite() && (0.0..=1.8e10).contains(&ts)) {
                return Err(HistoryError::Time {
                    index: k,
                    time_s: ts,
                });
            }
            time_s.push(ts);
            channels
                .derived(
                    sol.times[k],
                    x,
                    u,
                    phase[k],
                    &mut derived_values[k * nd..(k + 1) * nd],
                )
                .map_err(|message| HistoryError::Derived {
                    time_s: ts,
                    message,
                })?;
        }
        let derived = Series::new("derived", derived_names, derived_values, rows)?;
        let summary = Summary {
            source: source.to_string(),
            converged: sol.converged,
            iterations: sol.iterations,
            wall_s: sol.wall_s,
            cost: sol.cost,
            final_time_s: time_s.last().copied().unwrap_or(0.0),
            violation: sol.violation,
            optimality: sol.optimality,
            terminal: constraint_names
                .iter()
                .zip(&sol.constraints)
                .map(|(name, &value)| Named {
                    name: name.clone(),
                    value,
                })
                .collect(),
            multipliers: sol.multipliers.clone(),
            switch_times_s: sol.switches.clone(),
            params: sol.params.clone(),
            config: Value::Null,
            extra: Map::new(),
        };
        Ok(History {
            time_s,
            phase,
            states,
            derived,
            controls,
            costates,
            iterations: sol.history.clone(),
            summary,
        })
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Every sample of a trajectory (state or derived) or control channel.
    pub fn channel(&self, name: &str) -> Option<Vec<f64>> {
        if name == "time_s" {
            return Some(self.time_s.clone());
        }
        self.states
            .column(name)
            .or_else(|| self.derived.column(name))
            .or_else(|| self.controls.column(name))
            .or_else(|| self.costates.column(name))
    }

    /// The last sample's states by name (the next leg's initial state).
    pub fn final_state(&self) -> Vec<Named> {
        match self.len() {
            0 => Vec::new(),
            k => self
                .states
                .names()
                .iter()
                .zip(self.states.row(k - 1))
                .map(|(name, &value)| Named {
                    name: name.clone(),
                    value,
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_count_switches_with_duplicate_grid_points() {
        let t = [0.0, 0.5, 1.0, 1.0, 1.5, 2.0, 2.0, 3.0];
        assert_eq!(phases(&t, &[1.0, 2.0]), vec![0, 0, 0, 1, 1, 1, 2, 2]);
        assert_eq!(phases(&t, &[]), vec![0; 8]);
    }

    #[test]
    fn series_rejects_wrong_shape_and_reads_columns() {
        let e = Series::new("states", vec!["a".into(), "b".into()], vec![1.0; 5], 3);
        assert!(matches!(e, Err(HistoryError::Shape { expected: 6, .. })));
        let s = Series::new(
            "states",
            vec!["a".into(), "b".into()],
            vec![1.0, 2.0, 3.0, 4.0],
            2,
        )
        .unwrap();
        assert_eq!(s.column("b").unwrap(), vec![2.0, 4.0]);
        assert_eq!(s.row(1), &[3.0, 4.0]);
        assert!(s.column("c").is_none());
    }

    #[test]
    fn names_must_be_unique_and_not_reserved() {
        let names = ["x".to_string(), "x".to_string()];
        assert!(matches!(
            check_names(&names),
            Err(HistoryError::BadName {
                problem: "repeated",
                ..
            })
        ));
        let names = ["time_s".to_string()];
        assert!(check_names(&names).is_err());
    }
}
