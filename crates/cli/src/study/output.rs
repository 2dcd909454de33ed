//! Study results: the per-sample CSV and the aggregate statistics.
//!
//! Why CSV rather than Parquet (measured, docs/ROBUSTNESS.md "The per-sample file"): a
//! 10,000-sample leg-2 study is 4.3 MB of CSV written in 55-86 ms (0.2 % of the study's wall
//! time; Parquet: 2.0 MB in ~20 ms), read by `pandas.read_csv` in 24 ms bit-exact (the values are
//! written with Rust's shortest round-trip formatting), and by polars, spreadsheets and `awk`
//! without a dependency. The `parquet`/`arrow` crates would add 24 crates to the CLI's 129 and
//! minutes of clean build, and Parquet readers need `pyarrow`, for no gain at this size; revisit
//! for million-sample studies.

use std::collections::BTreeMap;

use serde::Serialize;

use super::config::Mode;
use super::replay::Outcome;
use super::{ModeRecord, Nominal, SampleRecord};
use crate::output::fmt_f64;

/// Names (with units) of the dispersion columns: the constant parts of the perturbations (a
/// Mach or altitude field comes on top and is not tabulated).
pub const DISPERSION_COLUMNS: [&str; 13] = [
    "cl_relative",
    "cl_additive",
    "cd_relative",
    "cd_additive",
    "cm_relative",
    "cm_additive",
    "ct_relative",
    "isp_relative",
    "density_relative",
    "initial_altitude_error_ft",
    "initial_speed_error_ft_s",
    "initial_flight_path_error_deg",
    "initial_mass_error_lb",
];

/// Names (with units) of the outcome columns, in [`outcome_values`] order.
pub const OUTCOME_COLUMNS: [&str; 10] = [
    "final_time_s",
    "q_miss_psf",
    "qdot_miss_psf_s",
    "miss_tol",
    "q_max_psf",
    "q_min_psf",
    "time_outside_5psf_s",
    "propellant_lb",
    "altitude_min_ft",
    "altitude_final_ft",
];

/// The outcome's values in [`OUTCOME_COLUMNS`] order.
pub fn outcome_values(o: &Outcome) -> [f64; 10] {
    [
        o.final_time_s,
        o.q_miss_psf,
        o.qdot_miss_psf_s,
        o.miss_tol,
        o.q_max_psf,
        o.q_min_psf,
        o.time_outside_5psf_s,
        o.propellant_lb,
        o.altitude_min_ft,
        o.altitude_final_ft,
    ]
}

/// `,status,outcome columns` of one record (status `ok` or the quoted integration error, whose
/// outcome cells are then empty).
fn push_outcome(s: &mut String, outcome: &Result<Outcome, String>) {
    match outcome {
        Ok(o) => {
            s.push_str(",ok");
            for v in outcome_values(o) {
                s.push(',');
                s.push_str(&fmt_f64(v));
            }
        }
        Err(e) => {
            s.push_str(",\"");
            s.push_str(&e.replace('"', "'"));
            s.push('"');
            s.push_str(&",".repeat(OUTCOME_COLUMNS.len()));
        }
    }
}

/// `,dispersion columns` of one record.
fn push_dispersion(s: &mut String, dispersion: &[f64]) {
    for v in dispersion {
        s.push(',');
        s.push_str(&fmt_f64(*v));
    }
}

/// The per-sample table as CSV: `index, status, outcome columns, dispersion columns`
/// (status `ok` or the integration error; a failed sample's outcome cells are empty).
pub fn to_csv(records: &[SampleRecord]) -> String {
    let mut s = String::from("index,status,");
    s.push_str(&OUTCOME_COLUMNS.join(","));
    s.push(',');
    s.push_str(&DISPERSION_COLUMNS.join(","));
    s.push('\n');
    for r in records {
        s.push_str(&r.index.to_string());
        push_outcome(&mut s, &r.outcome);
        push_dispersion(&mut s, &r.dispersion);
        s.push('\n');
    }
    s
}

/// The per-sample table of a study in one or more modes ([`super::run_study`]) as CSV:
/// `index, mode, status, outcome columns, solve_iterations, solve_converged, solve_cost_lb,
/// solve_optimality, dispersion columns` (the solve columns filled in mode `reoptimize` only).
pub fn to_csv_modes(records: &[ModeRecord]) -> String {
    let mut s = String::from("index,mode,status,");
    s.push_str(&OUTCOME_COLUMNS.join(","));
    s.push_str(",solve_iterations,solve_converged,solve_cost_lb,solve_optimality,");
    s.push_str(&DISPERSION_COLUMNS.join(","));
    s.push('\n');
    for mr in records {
        let r = &mr.record;
        s.push_str(&r.index.to_string());
        s.push(',');
        s.push_str(mr.mode.name());
        push_outcome(&mut s, &r.outcome);
        match &mr.solve {
            Some(f) => {
                s.push_str(&format!(",{},{},", f.iterations, f.converged));
                s.push_str(&fmt_f64(f.cost_lb));
                s.push(',');
                s.push_str(&fmt_f64(f.optimality));
            }
            None => s.push_str(",,,,"),
        }
        push_dispersion(&mut s, &r.dispersion);
        s.push('\n');
    }
    s
}

/// The statistics of one mode of a study.
#[derive(Debug, Clone, Serialize)]
pub struct ModeSummary {
    /// The mode.
    pub mode: Mode,
    /// Samples flown.
    pub samples: usize,
    /// Samples whose integration (or solve) failed (excluded from the statistics).
    pub failed: usize,
    /// Statistics per outcome column.
    pub statistics: BTreeMap<&'static str, Stats>,
    /// Largest terminal misses (`miss_tol`), worst first.
    pub worst_cases: Vec<WorstCase>,
    /// Mode reoptimize: statistics of the solves' iterations.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solve_iterations: Option<Stats>,
    /// Mode reoptimize: number of converged solves.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solve_converged: Option<usize>,
}

/// Aggregate the records of a study in one or more modes: the [`Summary`] of the first mode
/// listed (its `statistics`, `worst_cases`, `failed`), with every mode's in `by_mode`.
pub fn summarize_modes(nominal: &Nominal, records: &[ModeRecord], worst: usize) -> Summary {
    let mut modes: Vec<Mode> = Vec::new();
    for r in records {
        if !modes.contains(&r.mode) {
            modes.push(r.mode);
        }
    }
    let mut by_mode = BTreeMap::new();
    let mut first = None;
    for &m in &modes {
        let recs: Vec<SampleRecord> = records
            .iter()
            .filter(|r| r.mode == m)
            .map(|r| r.record.clone())
            .collect();
        let solves: Vec<_> = records
            .iter()
            .filter(|r| r.mode == m)
            .filter_map(|r| r.solve)
            .collect();
        let s = summarize(nominal, &recs, worst);
        let ms = ModeSummary {
            mode: m,
            samples: s.samples,
            failed: s.failed,
            statistics: s.statistics.clone(),
            worst_cases: s.worst_cases.clone(),
            solve_iterations: (m == Mode::Reoptimize).then(|| {
                Stats::of(
                    &solves
                        .iter()
                        .map(|f| f.iterations as f64)
                        .collect::<Vec<_>>(),
                )
            }),
            solve_converged: (m == Mode::Reoptimize)
                .then(|| solves.iter().filter(|f| f.converged).count()),
        };
        by_mode.insert(m.name(), ms);
        if first.is_none() {
            first = Some(s);
        }
    }
    let mut out = first.unwrap_or_else(|| summarize(nominal, &[], worst));
    out.modes = modes.iter().map(|m| m.name()).collect();
    out.by_mode = by_mode;
    out
}

/// Statistics of one column over the successful samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n - 1).
    pub sigma: f64,
    /// Smallest.
    pub min: f64,
    /// 1st percentile (linear between order statistics).
    pub p1: f64,
    /// 5th percentile.
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Stats {
    /// Statistics of `v` (NaN fields when empty).
    pub fn of(v: &[f64]) -> Stats {
        let n = v.len();
        if n == 0 {
            let nan = f64::NAN;
            return Stats {
                mean: nan,
                sigma: nan,
                min: nan,
                p1: nan,
                p5: nan,
                p50: nan,
                p95: nan,
                p99: nan,
                max: nan,
            };
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        let pct = |p: f64| {
            let h = p / 100.0 * (n - 1) as f64;
            let i = h.floor() as usize;
            let j = (i + 1).min(n - 1);
            s[i] + (h - i as f64) * (s[j] - s[i])
        };
        Stats {
            mean,
            sigma: var.sqrt(),
            min: s[0],
            p1: pct(1.0),
            p5: pct(5.0),
            p50: pct(50.0),
            p95: pct(95.0),
            p99: pct(99.0),
            max: s[n - 1],
        }
    }
}

/// A worst case by terminal miss.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorstCase {
    /// Sample index (reproducible from the seed alone).
    pub index: u64,
    /// The flown figures.
    pub outcome: Outcome,
    /// The constant parts of its dispersions, by column name.
    pub dispersion: BTreeMap<&'static str, f64>,
}

/// The aggregate result of a study.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Leg file of the nominal.
    pub nominal_file: String,
    /// The nominal solve converged.
    pub nominal_converged: bool,
    /// The nominal trajectory's figures (the same forward integration as the samples).
    pub nominal: Outcome,
    /// Samples flown.
    pub samples: usize,
    /// Samples whose integration failed (excluded from the statistics).
    pub failed: usize,
    /// Statistics per outcome column.
    pub statistics: BTreeMap<&'static str, Stats>,
    /// Largest terminal misses (`miss_tol`), worst first.
    pub worst_cases: Vec<WorstCase>,
    /// The modes summarised ([`summarize_modes`]; empty from [`summarize`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub modes: Vec<&'static str>,
    /// Per mode ([`summarize_modes`]; empty from [`summarize`]).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub by_mode: BTreeMap<&'static str, ModeSummary>,
}

/// Aggregate the records of a study.
pub fn summarize(nominal: &Nominal, records: &[SampleRecord], worst: usize) -> Summary {
    let ok: Vec<(&SampleRecord, &Outcome)> = records
        .iter()
        .filter_map(|r| r.outcome.as_ref().ok().map(|o| (r, o)))
        .collect();
    let mut statistics = BTreeMap::new();
    for (c, name) in OUTCOME_COLUMNS.iter().enumerate() {
        let v: Vec<f64> = ok.iter().map(|(_, o)| outcome_values(o)[c]).collect();
        statistics.insert(*name, Stats::of(&v));
    }
    let mut by_miss = ok.clone();
    by_miss.sort_by(|a, b| {
        b.1.miss_tol
            .total_cmp(&a.1.miss_tol)
            .then(a.0.index.cmp(&b.0.index))
    });
    let worst_cases = by_miss
        .iter()
        .take(worst)
        .map(|(r, o)| WorstCase {
            index: r.index,
            outcome: **o,
            dispersion: DISPERSION_COLUMNS
                .iter()
                .copied()
                .zip(r.dispersion.iter().copied())
                .collect(),
        })
        .collect();
    Summary {
        nominal_file: nominal.file.clone(),
        nominal_converged: nominal.converged,
        nominal: nominal.outcome,
        samples: records.len(),
        failed: records.len() - ok.len(),
        statistics,
        worst_cases,
        modes: Vec::new(),
        by_mode: BTreeMap::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles() {
        let v: Vec<f64> = (0..=100).map(f64::from).collect();
        let s = Stats::of(&v);
        assert_eq!(
            (s.p1, s.p5, s.p50, s.p95, s.p99),
            (1.0, 5.0, 50.0, 95.0, 99.0)
        );
        assert_eq!(s.mean, 50.0);
        // sum (i - 50)^2 / (n - 1) = 2 (50 51 101 / 6) / 100 = 858.5
        assert!((s.sigma - 858.5f64.sqrt()).abs() < 1e-12);
    }
}
