//! Parameter sweeps (issue 8, capability 3): one or more leg-config fields over a list or a
//! grid, each point solved warm-started from an already solved neighbour, summarised in a
//! trade table (propellant, convergence, iterations, max Q, wall time per point).
//!
//! A sweep file holds one `[sweep]` table:
//!
//! ```toml
//! [sweep]
//! leg_config = "leg2.toml"        # the base leg, relative to the sweep file
//! combine = "grid"                # grid (Cartesian product) | zip (the i-th values together)
//! threads = 0                     # points of one wave solved in parallel (0: all cores)
//! [[sweep.parameter]]
//! field = "target.q_target_psf"   # dotted field of the leg config(s)
//! legs = [1, 2]                   # legs of the chain it is set on (default: all)
//! from = 500.0                    # from/to/points (linear), or values = [...]
//! to = 2000.0
//! points = 20
//! ```
//!
//! **Which legs are solved.** A leg-2 base config that starts from `[start]
//! previous_leg_config` is solved as the chain legs 1 -> 2 at every point: leg 2 starts from
//! leg 1's end state *at that point*. This matters for Q_D: leg 1 ends where Q reaches Q_D
//! (its terminal constraints `Q - Q_D = 0`, `dQ/dt = 0` at 2000 ft/s, Eq V.96), so a leg 2
//! held at another Q_D from the 1000-psf leg-1 end would start off its own constraint with a
//! transient the optimum does not have. A leg-2 config with `[initial_state]` (or
//! `previous_leg_mcap`) is solved alone; a leg-1 config alone.
//!
//! **Order and warm starts.** The point whose values are nearest the base config's own values
//! (for a field the base leaves at its default, e.g. `vehicle.cd_scale`, the swept value that
//! parses to the base config itself) is solved first, from the config's guess (cold): when the base is on the grid it is the
//! plain leg solve. The others are solved in waves of increasing grid distance from it, each
//! from the control history (and switch times, parameters) of a neighbour one grid step
//! closer to the start, per leg of the chain ([`Point::warm_from`]). The points of one wave
//! are independent and solved in parallel; each depends on its parent only, so the table does
//! not depend on the thread count. A point whose parent failed is solved cold. A leg whose
//! warm start fails is solved again from the config's guess: after a step-control failure
//! always, after the iteration limit when the guess's `q_track_psf` profile exceeds the point's
//! Q_D (then from that profile capped at Q_D); the cold solve is reported if it converges. A
//! leg solved cold (the start point, or a point whose parent failed) that fails is solved
//! again from the capped profile when its profile exceeds Q_D.
//!
//! In the chain, leg 2 of every point is set up with the `[initial_state]` of leg 1's end
//! state (for its guess, which a warm start replaces) and then starts from that end state
//! exactly (`LegProblem::x0`).
//!
//! ```no_run
//! use hsv_cli::study::sweep::{self, SweepConfig};
//! let cfg = SweepConfig::load("data/cases/qlimit-sweep.toml".as_ref()).unwrap();
//! let r = sweep::run(&cfg, 0, &|done, total| eprintln!("{done}/{total}")).unwrap();
//! print!("{}", sweep::to_csv(&cfg, &r.points));
//! println!("{:?}", sweep::summarize(&cfg, &r).min_propellant);
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use hsv_dynamics::units::{G0_FT_S2, rad_to_deg};
use hsv_tpbvp::Guess;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::StudyError;
use crate::config::{Check, ConfigError, LegConfig};
use crate::legs::{self, LegSummary};
use crate::output::fmt_f64;

/// A sweep file: one `[sweep]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The sweep.
    pub sweep: SweepSection,
}

fn d_combine() -> String {
    "grid".into()
}

/// The `[sweep]` section.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSection {
    /// The base leg config (legs 1 or 2), relative to the sweep file.
    pub leg_config: String,
    /// `grid` (every combination of the parameters' values) or `zip` (the parameters have
    /// equal numbers of values; point i takes the i-th of each).
    #[serde(default = "d_combine")]
    pub combine: String,
    /// Worker threads for the points of one wave (0: rayon's default), [0, 1024]. The table
    /// does not depend on it.
    #[serde(default)]
    pub threads: usize,
    /// Solve every point from the config's guess instead of a neighbour's solution (for
    /// measuring what the warm start saves).
    #[serde(default)]
    pub cold: bool,
    /// The swept parameters, 1 to 4.
    pub parameter: Vec<Parameter>,
    /// Directory of the file (set by [`SweepConfig::load`]).
    #[serde(skip)]
    pub dir: PathBuf,
}

/// One swept field.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    /// Dotted field of the leg config, e.g. `target.q_target_psf` or `vehicle.interpolation`.
    pub field: String,
    /// Legs of the chain the field is set on (default: every leg solved).
    #[serde(default)]
    pub legs: Option<Vec<u32>>,
    /// Explicit values (numbers, strings or booleans), 1 to 1000 of them.
    #[serde(default)]
    pub values: Option<Vec<toml::Value>>,
    /// First value of a linear range (with `to` and `points`).
    #[serde(default)]
    pub from: Option<f64>,
    /// Last value of a linear range.
    #[serde(default)]
    pub to: Option<f64>,
    /// Number of values of a linear range, [2, 1000].
    #[serde(default)]
    pub points: Option<usize>,
}

impl Parameter {
    /// The parameter's values in order.
    pub fn value_list(&self) -> Vec<toml::Value> {
        if let Some(v) = &self.values {
            return v.clone();
        }
        let (a, b, n) = (
            self.from.unwrap_or(0.0),
            self.to.unwrap_or(0.0),
            self.points.unwrap_or(2),
        );
        (0..n)
            .map(|i| {
                let v = if i + 1 == n {
                    b
                } else {
                    a + (b - a) * i as f64 / (n - 1) as f64
                };
                toml::Value::Float(v)
            })
            .collect()
    }
}

/// A validated sweep: the section and every point's leg configs.
#[derive(Debug, Clone)]
pub struct SweepConfig {
    /// Sweep file name used in errors.
    pub file: String,
    /// The section.
    pub sweep: SweepSection,
    /// Legs solved at every point (`[1]`, `[2]` or `[1, 2]`).
    pub chain: Vec<u32>,
    /// The points in table order: parameter values and one config per leg of the chain.
    pub points: Vec<PointConfig>,
    /// Index of the point solved first (cold).
    pub start: usize,
}

/// One point of a sweep before solving.
#[derive(Debug, Clone)]
pub struct PointConfig {
    /// Grid index per parameter.
    pub grid: Vec<usize>,
    /// The parameters' values at the point.
    pub values: Vec<toml::Value>,
    /// The leg configs of the chain at the point (leg 2's `[start]` still names leg 1).
    pub legs: Vec<LegConfig>,
}

/// True when the file at `path` holds a `[sweep]` table (so `hsv study` runs a sweep).
pub fn is_sweep_file(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| toml::from_str::<toml::Table>(&t).ok())
        .is_some_and(|t| t.contains_key("sweep"))
}

fn invalid(file: &str, field: impl Into<String>, message: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        file: file.into(),
        field: field.into(),
        message: message.into(),
    }
}

fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        file: path.display().to_string(),
        message: e.to_string(),
    })
}

/// The value at a dotted path of a TOML table.
fn get<'a>(t: &'a toml::Table, path: &str) -> Option<&'a toml::Value> {
    let mut parts = path.split('.');
    let mut v = t.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v)
}

/// Set the value at a dotted path (intermediate tables created); an integer given for a
/// field whose base value is a float becomes a float.
fn set(t: &mut toml::Table, path: &str, v: &toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = path.split('.').collect();
    let mut cur = t;
    for p in &parts[..parts.len() - 1] {
        cur = cur
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("`{p}` is not a table"))?;
    }
    let key = parts[parts.len() - 1];
    let v = match (cur.get(key), v) {
        (Some(toml::Value::Float(_)), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
        _ => v.clone(),
    };
    cur.insert(key.to_string(), v);
    Ok(())
}

/// Distance of a value to the base config's value (0 when equal; numbers by magnitude).
fn distance(v: &toml::Value, base: Option<&toml::Value>) -> f64 {
    let num = |x: &toml::Value| match x {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    match (num(v), base.and_then(num)) {
        (Some(a), Some(b)) => (a - b).abs(),
        _ if base == Some(v) => 0.0,
        _ => f64::INFINITY,
    }
}

/// A value as table text (numbers with round-trip formatting, strings bare).
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => fmt_f64(*f),
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

impl SweepConfig {
    /// Read and validate a sweep file and every point's leg configs.
    pub fn load(path: &Path) -> Result<SweepConfig, ConfigError> {
        let file = path.display().to_string();
        let text = read(path)?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::parse(&text, &file, &dir)
    }

    /// Parse and validate the text of a sweep file (`file` names it in errors, `dir` is the
    /// directory the leg config is relative to).
    pub fn parse(text: &str, file: &str, dir: &Path) -> Result<SweepConfig, ConfigError> {
        let f: SweepFile = toml::from_str(text).map_err(|e| ConfigError::Syntax {
            file: file.into(),
            line: e.span().map_or(0, |s| {
                text[..s.start.min(text.len())].matches('\n').count() + 1
            }),
            message: e.message().replace('\n', " ").trim().to_string(),
        })?;
        let mut s = f.sweep;
        s.dir = dir.to_path_buf();
        let c = Check::section(file, "sweep.");
        if !(s.combine == "grid" || s.combine == "zip") {
            return Err(invalid(
                file,
                "sweep.combine",
                format!("`{}` is not one of grid, zip", s.combine),
            ));
        }
        c.count("threads", s.threads, 0, 1024)?;
        c.count(
            "parameter (number of [[sweep.parameter]])",
            s.parameter.len(),
            1,
            4,
        )?;

        // the base chain
        let base_path = dir.join(&s.leg_config);
        let base_text = read(&base_path)
            .map_err(|e| invalid(file, "sweep.leg_config", e.to_string().replace('\n', " ")))?;
        let base_cfg = LegConfig::parse(&base_text, &base_path.display().to_string())?;
        let base_table: toml::Table = toml::from_str(&base_text)
            .map_err(|e| invalid(file, "sweep.leg_config", e.to_string()))?;
        let mut chain_paths = vec![base_path.clone()];
        let mut chain = vec![base_cfg.leg];
        match base_cfg.leg {
            1 => {}
            2 if base_cfg.initial_state.is_none()
                && base_cfg
                    .start
                    .as_ref()
                    .is_some_and(|st| st.previous_leg_mcap.is_none()) =>
            {
                let prev = base_cfg
                    .start
                    .as_ref()
                    .and_then(|st| st.previous_leg_config.clone())
                    .ok_or_else(|| invalid(file, "sweep.leg_config", "leg 2 without a start"))?;
                chain_paths.insert(0, base_path.parent().unwrap_or(dir).join(prev));
                chain.insert(0, 1);
            }
            2 => {}
            l => {
                return Err(invalid(
                    file,
                    "sweep.leg_config",
                    format!("a leg-{l} config: sweeps solve legs 1 and 2"),
                ));
            }
        }
        let mut tables = Vec::new();
        for p in &chain_paths {
            let t = if *p == base_path {
                base_table.clone()
            } else {
                let txt = read(p)?;
                LegConfig::parse(&txt, &p.display().to_string())?;
                toml::from_str(&txt)
                    .map_err(|e| invalid(file, "sweep.leg_config", e.to_string()))?
            };
            tables.push(t);
        }

        // parameters
        let mut lists = Vec::new();
        for (i, p) in s.parameter.iter().enumerate() {
            let pre = format!("sweep.parameter[{i}].");
            let pc = Check::section(file, &pre);
            if p.field.is_empty() || p.field.split('.').any(str::is_empty) {
                return Err(invalid(file, format!("{pre}field"), "an empty dotted path"));
            }
            if p.field.starts_with("leg") && !p.field.contains('.') || p.field.starts_with("start")
            {
                return Err(invalid(
                    file,
                    format!("{pre}field"),
                    format!("`{}` cannot be swept (it defines the chain)", p.field),
                ));
            }
            match (&p.values, p.from, p.to, p.points) {
                (Some(v), None, None, None) => {
                    pc.count("values (number of)", v.len(), 1, 1000)?;
                }
                (None, Some(a), Some(b), Some(n)) => {
                    pc.range("from", a, -1e12, 1e12)?;
                    pc.range("to", b, -1e12, 1e12)?;
                    pc.count("points", n, 2, 1000)?;
                }
                _ => {
                    return Err(invalid(
                        file,
                        format!("{pre}values"),
                        "give either `values = [...]` or all of `from`, `to` and `points`",
                    ));
                }
            }
            if let Some(l) = &p.legs
                && (l.is_empty() || l.iter().any(|x| !chain.contains(x)))
            {
                return Err(invalid(
                    file,
                    format!("{pre}legs"),
                    format!("{l:?}: each must be a leg solved at every point, one of {chain:?}"),
                ));
            }
            lists.push(p.value_list());
        }
        let counts: Vec<usize> = lists.iter().map(Vec::len).collect();
        let grids: Vec<Vec<usize>> = if s.combine == "zip" {
            if counts.iter().any(|&n| n != counts[0]) {
                return Err(invalid(
                    file,
                    "sweep.combine",
                    format!("zip needs equal numbers of values per parameter, got {counts:?}"),
                ));
            }
            (0..counts[0]).map(|k| vec![k; counts.len()]).collect()
        } else {
            let total: usize = counts.iter().product();
            c.count("parameter (grid points)", total, 1, 10_000)?;
            (0..total)
                .map(|mut k| {
                    // first parameter varies slowest
                    let mut g = vec![0; counts.len()];
                    for d in (0..counts.len()).rev() {
                        g[d] = k % counts[d];
                        k /= counts[d];
                    }
                    g
                })
                .collect()
        };

        // every point's configs, validated now (before any solve)
        let mut points = Vec::with_capacity(grids.len());
        for g in grids {
            let values: Vec<toml::Value> = g
                .iter()
                .enumerate()
                .map(|(d, &k)| lists[d][k].clone())
                .collect();
            let mut legs_cfg = Vec::new();
            for (li, (leg, path)) in chain.iter().zip(&chain_paths).enumerate() {
                let mut t = tables[li].clone();
                for (d, p) in s.parameter.iter().enumerate() {
                    if p.legs.as_ref().is_none_or(|l| l.contains(leg)) {
                        set(&mut t, &p.field, &values[d])
                            .map_err(|m| invalid(file, format!("sweep.parameter[{d}].field"), m))?;
                    }
                }
                let txt = toml::to_string(&t).map_err(|e| invalid(file, "sweep", e.to_string()))?;
                let name = path.display().to_string();
                let mut cfg = LegConfig::parse(&txt, &name).map_err(|e| {
                    let which: Vec<String> = s
                        .parameter
                        .iter()
                        .zip(&values)
                        .map(|(p, v)| format!("{} = {}", p.field, value_text(v)))
                        .collect();
                    invalid(
                        file,
                        "sweep.parameter",
                        format!(
                            "the point {} makes an invalid leg-{leg} config: {}",
                            which.join(", "),
                            e.to_string().replace('\n', " ")
                        ),
                    )
                })?;
                cfg.dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
                legs_cfg.push(cfg);
            }
            points.push(PointConfig {
                grid: g,
                values,
                legs: legs_cfg,
            });
        }
        // the start: nearest the base config's own values (the last leg's, else the first's)
        // a field the base config leaves at its default: the swept value that parses to the
        // same config as the base (its Debug form) is the base's value
        let last_table = tables.last().unwrap();
        let debug_of = |t: &toml::Table| -> Option<String> {
            let txt = toml::to_string(t).ok()?;
            LegConfig::parse(&txt, "base")
                .ok()
                .map(|c| format!("{c:?}"))
        };
        let base_debug = debug_of(last_table);
        let defaults: Vec<Option<toml::Value>> = s
            .parameter
            .iter()
            .zip(&lists)
            .map(|(p, list)| {
                if get(last_table, &p.field).is_some() || get(&tables[0], &p.field).is_some() {
                    return None;
                }
                list.iter()
                    .find(|v| {
                        let mut t = last_table.clone();
                        set(&mut t, &p.field, v).is_ok()
                            && base_debug.is_some()
                            && debug_of(&t) == base_debug
                    })
                    .cloned()
            })
            .collect();
        let base_values: Vec<Option<&toml::Value>> = s
            .parameter
            .iter()
            .zip(&defaults)
            .map(|(p, d)| {
                get(last_table, &p.field)
                    .or_else(|| get(&tables[0], &p.field))
                    .or(d.as_ref())
            })
            .collect();
        let start = (0..points.len())
            .min_by(|&a, &b| {
                let d = |i: usize| -> Vec<f64> {
                    points[i]
                        .values
                        .iter()
                        .zip(&base_values)
                        .map(|(v, b)| distance(v, *b))
                        .collect()
                };
                d(a).partial_cmp(&d(b)).unwrap_or(std::cmp::Ordering::Equal)
            })
            .unwrap_or(0);
        Ok(SweepConfig {
            file: file.into(),
            sweep: s,
            chain,
            points,
            start,
        })
    }

    /// The waves of the solve order: wave 0 is the start point; every point of wave k has a
    /// parent in wave k-1 one grid step away (the first such point in table order).
    /// Returns `(waves, parent per point)`.
    pub fn waves(&self) -> (Vec<Vec<usize>>, Vec<Option<usize>>) {
        let n = self.points.len();
        let mut parent = vec![None; n];
        let mut seen = vec![false; n];
        let mut waves = vec![vec![self.start]];
        seen[self.start] = true;
        let step = |a: &[usize], b: &[usize]| -> bool {
            if self.sweep.combine == "zip" {
                a[0].abs_diff(b[0]) == 1
            } else {
                a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).sum::<usize>() == 1
            }
        };
        loop {
            let last = waves.last().unwrap().clone();
            let mut next = Vec::new();
            for i in 0..n {
                if seen[i] {
                    continue;
                }
                if let Some(&p) = last
                    .iter()
                    .find(|&&p| step(&self.points[p].grid, &self.points[i].grid))
                {
                    parent[i] = Some(p);
                    next.push(i);
                }
            }
            if next.is_empty() {
                break;
            }
            for &i in &next {
                seen[i] = true;
            }
            waves.push(next);
        }
        (waves, parent)
    }
}

/// The figures of one leg at one point.
#[derive(Debug, Clone, Serialize)]
pub struct LegPoint {
    /// Leg number.
    pub leg: u32,
    /// Converged to the tolerances.
    pub converged: bool,
    /// Accepted iterations of the solve reported.
    pub iterations: usize,
    /// When the warm-started solve failed (step control; or the iteration limit, when the
    /// config guess's Q-tracking profile exceeds the point's Q_D) and the leg, solved again
    /// from the config's guess (that profile capped at Q_D), converged (that solve is
    /// reported): the failed attempt's iterations; likewise a failed cold solve (the
    /// point's parent failed) followed by a converged solve from the capped profile. (When
    /// the second solve does not converge either, the first attempt is reported.)
    pub warm_failed_iterations: Option<usize>,
    /// Propellant used on the leg \[lb\].
    pub propellant_lb: f64,
    /// Largest Q on the leg's grid \[psf\].
    pub q_max_psf: f64,
    /// Lowest flown angle of attack on the leg's grid \[deg\] (against the leg's
    /// `controls.alpha_min_deg`: how far the solution leaves the aero data).
    pub alpha_min_deg: f64,
    /// Leg duration \[s\].
    pub final_time_s: f64,
    /// Wall time of the leg's solves (a failed warm attempt included) \[s\].
    pub wall_s: f64,
    /// Terminal constraints at the end of the solve reported (name, value).
    pub terminal: Vec<(String, f64)>,
    /// Optimality measure at the stop (relative to the cost scale; converged below the leg's
    /// `tol_optimality`).
    pub optimality: f64,
    /// Solver failure (best iterate reported), if any.
    pub failure: Option<String>,
    /// Earth-relative flight-path angle at the leg's cutoff \[deg\].
    pub gamma_end_deg: f64,
    /// With `target.gamma_final_max_deg` active: the end flight-path angle of the solve
    /// without the bound \[deg\] (the leg was then solved again on the bound).
    pub gamma_free_end_deg: Option<f64>,
}

/// One point of the trade table.
#[derive(Debug, Clone, Serialize)]
pub struct Point {
    /// Position in the table (grid order, first parameter slowest).
    pub index: usize,
    /// Parameter values by field (`legs` lists the legs they were set on).
    pub values: Vec<(String, String)>,
    /// Numeric parameter values (NaN for strings and booleans), for plots.
    #[serde(skip)]
    pub numeric: Vec<f64>,
    /// The point whose solutions were the guess (None: solved from the config's guess).
    pub warm_from: Option<usize>,
    /// Solve wave (grid distance from the start point).
    pub wave: usize,
    /// Every leg converged.
    pub converged: bool,
    /// Iterations summed over the legs (failed warm attempts included).
    pub iterations: usize,
    /// Propellant summed over the legs \[lb\].
    pub propellant_lb: f64,
    /// Largest Q over the legs \[psf\].
    pub q_max_psf: f64,
    /// Lowest flown angle of attack over the legs \[deg\].
    pub alpha_min_deg: f64,
    /// Duration of the legs together \[s\].
    pub final_time_s: f64,
    /// Final altitude of the last leg \[ft\].
    pub altitude_final_ft: f64,
    /// Final mass \[lb\].
    pub mass_final_lb: f64,
    /// Wall time of the point's solves \[s\].
    pub wall_s: f64,
    /// Per-leg figures.
    pub legs: Vec<LegPoint>,
    /// Why the point has no solution, if it has none.
    pub error: Option<String>,
}

/// Solutions of a point (the warm start of its children).
#[derive(Debug, Clone)]
pub struct PointSolutions {
    /// One guess per leg of the chain.
    pub guesses: Vec<Guess>,
    /// The last leg's summary.
    pub last: Box<LegSummary>,
}

/// The result of a sweep.
#[derive(Debug, Clone)]
pub struct SweepResult {
    /// The table in point order.
    pub points: Vec<Point>,
    /// Per point: the solutions (None when it failed).
    pub solutions: Vec<Option<PointSolutions>>,
    /// Wall time of the whole sweep \[s\].
    pub wall_s: f64,
}

fn guess_of(sum: &LegSummary) -> Guess {
    Guess {
        controls: sum.solution.controls.clone(),
        switches: sum.solution.switches.clone(),
        params: sum.solution.params.clone(),
    }
}

/// The `[initial_state]` of the state `x` (units of the config; the exact state is set on the
/// problem afterwards).
fn initial_state_table(x: &[f64; 9]) -> toml::Table {
    let mut t = toml::Table::new();
    let mut put = |k: &str, v: f64| {
        t.insert(k.into(), toml::Value::Float(v));
    };
    put("radius_ft", x[0]);
    put("longitude_deg", rad_to_deg(x[1]));
    put("latitude_deg", rad_to_deg(x[2]));
    put("v_north_ft_s", x[3]);
    put("v_east_ft_s", x[4]);
    put("v_down_ft_s", x[5]);
    put("mass_lb", x[6] * G0_FT_S2);
    put("alpha_deg", rad_to_deg(x[7]));
    put("phi", x[8] * x[8]);
    t
}

/// A leg config starting from the state `x` instead of its `[start]`.
fn started_from(cfg: &LegConfig, x: &[f64; 9]) -> Result<LegConfig, String> {
    let mut c = cfg.clone();
    c.start = None;
    let t = initial_state_table(x);
    c.initial_state = Some(
        toml::Value::Table(t)
            .try_into()
            .map_err(|e: toml::de::Error| e.to_string())?,
    );
    c.validate().map_err(|e| e.to_string())?;
    Ok(c)
}

/// The guess of `cfg` (for leg 2 of a chain: the `[initial_state]` form of leg 1's end) with
/// its `guess.q_track_psf` capped at `target.q_target_psf`; `None` when no value exceeds Q_D
/// (the config's own guess).
fn capped_guess(cfg: &LegConfig) -> Option<Result<Guess, String>> {
    let q_d = cfg.target.q_target_psf;
    let qt = cfg.guess.q_track_psf.as_ref()?;
    if qt.iter().all(|q| *q <= q_d) {
        return None;
    }
    let mut c = cfg.clone();
    c.guess.q_track_psf = Some(qt.iter().map(|q| q.min(q_d)).collect());
    Some(
        legs::setup(c, &mut ())
            .map(|s| s.guess)
            .map_err(|e| e.to_string()),
    )
}

/// Solve the chain of one point from `warm` (one guess per leg) or cold.
fn solve_point(
    pc: &PointConfig,
    warm: Option<&[Guess]>,
) -> (Vec<LegPoint>, Result<PointSolutions, String>) {
    let mut legs_out = Vec::new();
    let mut guesses = Vec::new();
    let mut x_prev: Option<[f64; 9]> = None;
    let mut last = None;
    for (li, cfg) in pc.legs.iter().enumerate() {
        let cfg = match x_prev {
            Some(x) => match started_from(cfg, &x) {
                Ok(c) => c,
                Err(e) => return (legs_out, Err(e)),
            },
            None => cfg.clone(),
        };
        let mut setup = match legs::setup(cfg, &mut ()) {
            Ok(s) => s,
            Err(e) => return (legs_out, Err(e.to_string())),
        };
        if let Some(x) = x_prev {
            setup.problem.x0 = x;
        }
        let cold_guess = warm.map(|w| std::mem::replace(&mut setup.guess, w[li].clone()));
        let mut sum = match legs::solve_setup(&mut setup, &mut ()) {
            Ok(s) => s,
            Err(e) => return (legs_out, Err(e.to_string())),
        };
        // a warm start whose step control failed: solved again from the config's guess; one
        // that reached its iteration limit: solved again when the guess's Q-tracking profile
        // exceeds the point's Q_D, from that profile capped at Q_D (a profile above the limit
        // starts the leg in violation: leg 1 at 500 psf from the shipped 1000-psf profile
        // does not converge in 2000 iterations, from the capped one in 463)
        let mut warm_failed = None;
        let unsolved = sum.failure.is_some() || !sum.converged;
        // (a point solved cold because its parent failed gets the capped profile too: leg 1
        // at 500 psf when 579 psf failed)
        let capped = if unsolved {
            capped_guess(&setup.config)
        } else {
            None
        };
        let retry = match (cold_guess, capped) {
            (_, Some(Err(e))) => return (legs_out, Err(e)),
            (_, Some(Ok(c))) => Some(c),
            (Some(g), None) if sum.failure.is_some() => Some(g),
            _ => None,
        };
        if let Some(g) = retry {
            setup.guess = g;
            match legs::solve_setup(&mut setup, &mut ()) {
                // the cold solve is reported when it converged
                Ok(c) if c.converged && c.failure.is_none() => {
                    warm_failed = Some((sum.iterations, sum.wall_s));
                    sum = c;
                }
                // else the warm attempt, its wall time including the cold attempt
                Ok(c) => sum.wall_s += c.wall_s,
                Err(_) => {}
            }
        }
        legs_out.push(LegPoint {
            leg: sum.leg,
            converged: sum.converged,
            iterations: sum.iterations,
            warm_failed_iterations: warm_failed.map(|w| w.0),
            propellant_lb: sum.propellant_lb,
            q_max_psf: sum.q_max_psf,
            alpha_min_deg: flown_alpha_min_deg(&sum.solution),
            final_time_s: sum.final_time_s,
            wall_s: sum.wall_s + warm_failed.map_or(0.0, |w| w.1),
            terminal: sum.terminal.clone(),
            optimality: sum.optimality,
            failure: sum.failure.clone(),
            gamma_end_deg: sum.final_value("flight_path_angle_deg").unwrap_or(f64::NAN),
            gamma_free_end_deg: sum.gamma_free_end_deg,
        });
        guesses.push(guess_of(&sum));
        if li + 1 < pc.legs.len() && (sum.failure.is_some() || !sum.converged) {
            return (
                legs_out,
                Err(format!(
                    "leg {} did not converge ({}); leg {} not started",
                    sum.leg,
                    sum.failure.as_deref().unwrap_or("iteration limit"),
                    sum.leg + 1
                )),
            );
        }
        x_prev = Some(sum.x_final);
        last = Some(Box::new(sum));
    }
    match last {
        Some(last) => (legs_out, Ok(PointSolutions { guesses, last })),
        None => (legs_out, Err("no leg solved".into())),
    }
}

fn numeric(v: &toml::Value) -> f64 {
    match v {
        toml::Value::Float(f) => *f,
        toml::Value::Integer(i) => *i as f64,
        _ => f64::NAN,
    }
}

/// Solve point `i` of wave `wave` of a sweep from `warm` (the guesses of point `from`, one
/// per leg of the chain) or cold, as [`run`] does for each point: the same call gives the same
/// bits wherever it runs (the distributed sweeps of the Python wheel send the warm start as
/// bytes, [`super::sweep_remote`]).
pub fn solve_point_at(
    cfg: &SweepConfig,
    i: usize,
    wave: usize,
    from: Option<usize>,
    warm: Option<&[Guess]>,
) -> (Point, Option<PointSolutions>) {
    let pc = &cfg.points[i];
    let t = std::time::Instant::now();
    let (legs_out, r) = solve_point(pc, warm);
    let wall = t.elapsed().as_secs_f64();
    let (sol, error) = match r {
        Ok(s) => (Some(s), None),
        Err(e) => (None, Some(e)),
    };
    let named = |k: &str| {
        sol.as_ref()
            .and_then(|s| s.last.final_value(k))
            .unwrap_or(f64::NAN)
    };
    let p = Point {
        index: i,
        values: cfg
            .sweep
            .parameter
            .iter()
            .zip(&pc.values)
            .map(|(p, v)| (p.field.clone(), value_text(v)))
            .collect(),
        numeric: pc.values.iter().map(numeric).collect(),
        warm_from: from,
        wave,
        converged: error.is_none() && legs_out.iter().all(|l| l.converged && l.failure.is_none()),
        iterations: legs_out
            .iter()
            .map(|l| l.iterations + l.warm_failed_iterations.unwrap_or(0))
            .sum(),
        propellant_lb: if error.is_none() {
            legs_out.iter().map(|l| l.propellant_lb).sum()
        } else {
            f64::NAN
        },
        q_max_psf: legs_out
            .iter()
            .map(|l| l.q_max_psf)
            .fold(f64::NEG_INFINITY, f64::max),
        alpha_min_deg: legs_out
            .iter()
            .map(|l| l.alpha_min_deg)
            .fold(f64::INFINITY, f64::min),
        final_time_s: legs_out.iter().map(|l| l.final_time_s).sum(),
        altitude_final_ft: named("altitude_ft"),
        mass_final_lb: named("mass_lb"),
        wall_s: wall,
        legs: legs_out,
        error,
    };
    (p, sol)
}

/// Run the sweep: the start point cold, then wave after wave warm-started (unless
/// `[sweep] cold`), `threads` workers per wave (0: rayon's default). `on_point(done, total)`
/// is called after each point (from the worker threads).
pub fn run(
    cfg: &SweepConfig,
    threads: usize,
    on_point: &(dyn Fn(usize, usize) + Sync),
) -> Result<SweepResult, StudyError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| StudyError::ThreadPool(e.to_string()))?;
    let t0 = std::time::Instant::now();
    let n = cfg.points.len();
    let (waves, parent) = cfg.waves();
    let mut points: Vec<Option<Point>> = vec![None; n];
    let mut sols: Vec<Option<PointSolutions>> = vec![None; n];
    let done = AtomicUsize::new(0);
    for (w, wave) in waves.iter().enumerate() {
        let results: Vec<(usize, Point, Option<PointSolutions>)> = pool.install(|| {
            wave.par_iter()
                .map(|&i| {
                    let from = if cfg.sweep.cold {
                        None
                    } else {
                        parent[i].filter(|p| sols[*p].is_some())
                    };
                    let warm = from.and_then(|p| sols[p].as_ref()).map(|s| &s.guesses[..]);
                    let (p, sol) = solve_point_at(cfg, i, w, from, warm);
                    on_point(done.fetch_add(1, Ordering::Relaxed) + 1, n);
                    (i, p, sol)
                })
                .collect()
        });
        for (i, p, s) in results {
            points[i] = Some(p);
            sols[i] = s;
        }
    }
    Ok(SweepResult {
        points: points.into_iter().flatten().collect(),
        solutions: sols,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// The lowest flown angle of attack (state 7 of the leg problems) over a solution's grid
/// \[deg\].
fn flown_alpha_min_deg(sol: &hsv_tpbvp::Solution) -> f64 {
    let n = crate::legs::problem::N;
    sol.states
        .chunks_exact(n)
        .map(|x| x[7].to_degrees())
        .fold(f64::INFINITY, f64::min)
}

/// Column names of the trade table after the parameter columns, units in the names.
pub const TABLE_COLUMNS: [&str; 13] = [
    "converged",
    "propellant_lb",
    "iterations",
    "q_max_psf",
    "alpha_min_deg",
    "final_time_s",
    "altitude_final_ft",
    "mass_final_lb",
    "wall_s",
    "warm_from",
    "wave",
    "legs_iterations",
    "legs_gamma_end_deg",
];

/// The trade table as CSV: `index`, one column per parameter (its field), then
/// [`TABLE_COLUMNS`] and `error` (`legs_iterations` per leg, e.g. `1241;130`, or `50+97` for a
/// failed warm attempt of 50 iterations and the cold re-solve of 97; `legs_gamma_end_deg` the
/// legs' end flight-path angles, `20.000*` when `target.gamma_final_max_deg` was active).
pub fn to_csv(cfg: &SweepConfig, points: &[Point]) -> String {
    let mut s = String::from("index");
    for p in &cfg.sweep.parameter {
        s.push(',');
        s.push_str(&p.field);
    }
    for c in TABLE_COLUMNS {
        s.push(',');
        s.push_str(c);
    }
    s.push_str(",error\n");
    for p in points {
        s.push_str(&p.index.to_string());
        for (_, v) in &p.values {
            s.push(',');
            s.push_str(&csv_cell(v));
        }
        let its: Vec<String> = p
            .legs
            .iter()
            .map(|l| match l.warm_failed_iterations {
                Some(w) => format!("{w}+{}", l.iterations),
                None => l.iterations.to_string(),
            })
            .collect();
        let gammas: Vec<String> = p
            .legs
            .iter()
            .map(|l| {
                let star = if l.gamma_free_end_deg.is_some() {
                    "*"
                } else {
                    ""
                };
                format!("{:.3}{star}", l.gamma_end_deg)
            })
            .collect();
        for c in [
            p.converged.to_string(),
            fmt_f64(p.propellant_lb),
            p.iterations.to_string(),
            fmt_f64(p.q_max_psf),
            fmt_f64(p.alpha_min_deg),
            fmt_f64(p.final_time_s),
            fmt_f64(p.altitude_final_ft),
            fmt_f64(p.mass_final_lb),
            fmt_f64(p.wall_s),
            p.warm_from.map_or(String::new(), |w| w.to_string()),
            p.wave.to_string(),
            its.join(";"),
            gammas.join(";"),
            p.error.clone().unwrap_or_default(),
        ] {
            s.push(',');
            s.push_str(&csv_cell(&c));
        }
        s.push('\n');
    }
    s
}

fn csv_cell(v: &str) -> String {
    if v.contains([',', '"', '\n']) {
        format!("\"{}\"", v.replace('"', "'").replace('\n', " "))
    } else {
        v.to_string()
    }
}

/// The aggregate of a sweep (the `--json` object without the file paths).
#[derive(Debug, Clone, Serialize)]
pub struct SweepSummary {
    /// Sweep file.
    pub sweep_file: String,
    /// Legs solved at every point.
    pub legs: Vec<u32>,
    /// Swept fields.
    pub parameters: Vec<String>,
    /// Number of points.
    pub points: usize,
    /// Points with every leg converged.
    pub converged: usize,
    /// Points without a solution.
    pub failed: usize,
    /// The point solved first (from the config's guess).
    pub start_index: usize,
    /// Warm starts were used.
    pub warm_start: bool,
    /// Iterations over all points.
    pub iterations_total: usize,
    /// Iterations of the start point (cold).
    pub iterations_start: usize,
    /// Mean iterations of the other points.
    pub iterations_mean_others: f64,
    /// The lowest propellant among the converged points: its index, values and propellant.
    pub min_propellant: Option<BTreeMap<String, serde_json::Value>>,
    /// Wall time of the sweep \[s\].
    pub wall_s: f64,
    /// Sum of the points' wall times \[s\] (larger than `wall_s` when waves run in parallel).
    pub points_wall_s: f64,
}

/// Aggregate a sweep.
pub fn summarize(cfg: &SweepConfig, r: &SweepResult) -> SweepSummary {
    summarize_points(cfg, &r.points, r.wall_s)
}

/// [`summarize`] of a table assembled elsewhere (the points of a distributed sweep,
/// [`super::sweep_remote`]) that took `wall_s` in all.
pub fn summarize_points(cfg: &SweepConfig, pts: &[Point], wall_s: f64) -> SweepSummary {
    let others: Vec<&Point> = pts.iter().filter(|p| p.index != cfg.start).collect();
    let min = pts
        .iter()
        .filter(|p| p.converged)
        .min_by(|a, b| a.propellant_lb.total_cmp(&b.propellant_lb))
        .map(|p| {
            let mut m = BTreeMap::new();
            m.insert("index".to_string(), serde_json::json!(p.index));
            m.insert(
                "propellant_lb".to_string(),
                serde_json::json!(p.propellant_lb),
            );
            for (k, v) in &p.values {
                m.insert(k.clone(), serde_json::json!(v));
            }
            m
        });
    SweepSummary {
        sweep_file: cfg.file.clone(),
        legs: cfg.chain.clone(),
        parameters: cfg
            .sweep
            .parameter
            .iter()
            .map(|p| p.field.clone())
            .collect(),
        points: pts.len(),
        converged: pts.iter().filter(|p| p.converged).count(),
        failed: pts.iter().filter(|p| p.error.is_some()).count(),
        start_index: cfg.start,
        warm_start: !cfg.sweep.cold,
        iterations_total: pts.iter().map(|p| p.iterations).sum(),
        iterations_start: pts
            .iter()
            .find(|p| p.index == cfg.start)
            .map_or(0, |p| p.iterations),
        iterations_mean_others: if others.is_empty() {
            0.0
        } else {
            others.iter().map(|p| p.iterations as f64).sum::<f64>() / others.len() as f64
        },
        min_propellant: min,
        wall_s,
        points_wall_s: pts.iter().map(|p| p.wall_s).sum(),
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> crate::CliError + '_ {
    move |source| crate::CliError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// `hsv study SWEEP.toml`: validate, run (`threads` overrides `[sweep] threads`), and write
/// into `dir` (created if missing), atomically: `sweep-table.csv` ([`to_csv`]),
/// `sweep-table.json` (the [`Point`]s), `sweep-propellant.png`
/// ([`super::plots::write_sweep_plot`]) and `sweep-summary.json`: the [`SweepSummary`] plus
/// `table_csv`, `table_json`, `plot_png` (paths) and `threads`. Returns that object.
pub fn run_to_dir(
    path: &Path,
    dir: &Path,
    threads: Option<usize>,
    on_point: &(dyn Fn(usize, usize) + Sync),
) -> Result<serde_json::Value, crate::CliError> {
    use crate::CliError;
    use crate::output::write_atomic;
    let mut cfg = SweepConfig::load(path).map_err(|e| CliError::Invalid(e.to_string()))?;
    if let Some(t) = threads {
        Check::section(&cfg.file, "")
            .count("--threads", t, 0, 1024)
            .map_err(|e| CliError::Invalid(e.to_string()))?;
        cfg.sweep.threads = t;
    }
    let r = run(&cfg, cfg.sweep.threads, on_point).map_err(|e| CliError::Invalid(e.to_string()))?;
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let csv = dir.join("sweep-table.csv");
    write_atomic(&csv, to_csv(&cfg, &r.points).as_bytes()).map_err(io_err(&csv))?;
    let tj = dir.join("sweep-table.json");
    let text =
        serde_json::to_string_pretty(&r.points).map_err(|e| CliError::Invalid(e.to_string()))?;
    write_atomic(&tj, text.as_bytes()).map_err(io_err(&tj))?;
    let png = super::plots::write_sweep_plot(dir, &cfg, &r.points)?;
    let mut v =
        serde_json::to_value(summarize(&cfg, &r)).map_err(|e| CliError::Invalid(e.to_string()))?;
    let threads = if cfg.sweep.threads == 0 {
        rayon::current_num_threads()
    } else {
        cfg.sweep.threads
    };
    if let serde_json::Value::Object(m) = &mut v {
        m.insert(
            "table_csv".into(),
            serde_json::json!(csv.display().to_string()),
        );
        m.insert(
            "table_json".into(),
            serde_json::json!(tj.display().to_string()),
        );
        m.insert(
            "plot_png".into(),
            serde_json::json!(png.map(|p| p.display().to_string())),
        );
        m.insert("threads".into(), serde_json::json!(threads));
    }
    let sj = dir.join("sweep-summary.json");
    let text = serde_json::to_string_pretty(&v).map_err(|e| CliError::Invalid(e.to_string()))?;
    write_atomic(&sj, text.as_bytes()).map_err(io_err(&sj))?;
    Ok(v)
}
