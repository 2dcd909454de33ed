//! The MCAP histories of a study's worst samples: each is flown again (it depends on (seed,
//! index) only, so the re-flight is the study's own flight, bit for bit), in the open loop or
//! the closed loop, with its trajectory recorded on the integration grid, and written through
//! the MCAP writer ([`crate::histories::write_mcap`], atomic) as
//! `worst-<rank>-sample-<index>.mcap` or `worst-closed_loop-<rank>-sample-<index>.mcap`.
//!
//! Channels: the 9 leg states (`/trajectory`); the leg's derived channels as a solved leg's
//! MCAP has them (`mach`, `q_psf`, `alpha_deg`, `elevon_deg`, forces, heat flux, ...: see
//! [`derived_names`]), here as flown over the sample's dispersed model, so that `hsv report`
//! and `hsv plot` read them like a solve's; `q_true_psf` (the true dynamic pressure
//! `k(h) rho V^2 / 2`) and `density_ratio` `k`; and the solver controls (`/controls`) as flown
//! (the nominal history in the open loop, nominal plus correction in the closed loop). The
//! summary's terminal constraints are the sample's true `Q - Q_D` and dQ/dt at the cutoff; its
//! `extra` holds the sample index, the figures of the per-sample table (`outcome`) and the
//! dispersion constants.
//! The replay takes no solver step: `/solver/iterations` holds one record (iteration 0) with the
//! flown trajectory's propellant as `cost`, its duration and its miss (`violation` = `miss_tol`).

use std::path::{Path, PathBuf};

use hsv_tpbvp::{IterationRecord, Problem, Sweep};
use serde_json::{Map, Value, json};

use super::closed_loop::{ClosedLoopWork, Gains, fly_closed_loop};
use super::output::DISPERSION_COLUMNS;
use super::replay::{Outcome, Replay, Track, fly_sample};
use super::{Nominal, SampleRecord, config::StudySection, dispersion};
use crate::CliError;
use crate::histories::{History, Named, Series, Summary, write_mcap};
use crate::legs::channels::STATES;

/// Names of the derived channels of a sample history, units in the names: the leg's own
/// ([`crate::legs::channels::DERIVED`], as flown: over the sample's dispersed model, with the
/// Q hold sensing the true Q; `q_psf` there is the model atmosphere's), then the sample's
/// true dynamic pressure `k(h) rho V^2 / 2` and its density ratio `k`.
pub fn derived_names() -> Vec<String> {
    crate::legs::channels::DERIVED
        .iter()
        .chain(&["q_true_psf", "density_ratio"])
        .map(|s| s.to_string())
        .collect()
}

/// Fly the sample of the record `rec` of the study `s` again and record its history; also
/// returns its figures (equal to the record's). `guidance`: `None` flies the open loop (the
/// nominal control history), `Some(gains)` the closed loop of [`super::closed_loop`] with the
/// study's gains (the `/controls` channel then holds the commands flown: nominal plus
/// correction).
pub fn sample_history(
    nominal: &Nominal,
    s: &StudySection,
    rec: &SampleRecord,
    guidance: Option<&Gains>,
) -> Result<(History, Outcome), String> {
    let index = rec.index;
    let leg = nominal.template.build();
    let mut sweep = Sweep::new(&leg);
    let mut cl = ClosedLoopWork::default();
    let sample = dispersion::draw(s, index);
    let density = dispersion::draw(s, index).density;
    let sample_for_channels = dispersion::draw(s, index);
    let (outcome, track, flown): (Outcome, &dyn Track, Option<&[f64]>) = match guidance {
        None => {
            let o = fly_sample(&leg, &nominal.controls, nominal.method, sample, &mut sweep)?;
            (o, &sweep, None)
        }
        Some(g) => {
            let o = fly_closed_loop(&leg, &nominal.controls, nominal.method, g, &sample, &mut cl)?;
            (o, &cl, Some(cl.controls()))
        }
    };
    let nb = track.n_boundaries();
    let r_ref = leg.model.options.planet.r_ref_ft;
    let names_d = derived_names();
    let replay = Replay::new(&leg, &sample_for_channels);
    let mut time_s = Vec::with_capacity(nb);
    let mut states = Vec::with_capacity(nb * 9);
    let mut derived = Vec::with_capacity(nb * names_d.len());
    let mut controls = Vec::with_capacity(nb * 2);
    let mut ctrl = nominal.controls.clone();
    ctrl.fit_to(track.tau());
    let mut u = [0.0; 2];
    for b in 0..nb {
        let x = track.state(b);
        let t = track.time(b);
        time_s.push(t);
        states.extend_from_slice(x);
        match flown {
            Some(us) => u.copy_from_slice(&us[b * 2..b * 2 + 2]),
            None => ctrl.eval(t, &mut u),
        }
        controls.extend_from_slice(&u);
        derived.extend_from_slice(&replay.derived_channels(t, x, &u));
        let k = 1.0 + density.eval(x[0] - r_ref).0;
        derived.extend_from_slice(&[k * leg.q_and_grad(x).0, k]);
    }
    let loop_name = if guidance.is_some() {
        "closed loop"
    } else {
        "open loop"
    };
    let e = |e: crate::histories::HistoryError| e.to_string();
    let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let control_names = crate::histories::ChannelSource::control_names(&leg);
    let constraint_names = leg.constraint_names();
    let mut extra = Map::new();
    extra.insert("sample_index".into(), json!(index));
    extra.insert("propellant_lb".into(), json!(outcome.propellant_lb));
    extra.insert(
        "outcome".into(),
        serde_json::to_value(outcome).map_err(|x| x.to_string())?,
    );
    let disp: Map<String, Value> = DISPERSION_COLUMNS
        .iter()
        .zip(rec.dispersion)
        .map(|(n, v)| (n.to_string(), json!(v)))
        .collect();
    extra.insert("dispersion".into(), Value::Object(disp));
    let h = History {
        phase: vec![0; nb],
        states: Series::new("states", names(&STATES), states, nb).map_err(e)?,
        derived: Series::new("derived", names_d, derived, nb).map_err(e)?,
        controls: Series::new("controls", control_names, controls, nb).map_err(e)?,
        costates: Series::new("costates", Vec::new(), Vec::new(), nb).map_err(e)?,
        // the replay takes no solver step: one record (iteration 0), the flown trajectory's
        // figures, so that the iteration topic of the file is not empty
        iterations: vec![IterationRecord {
            iteration: 0,
            level: 0,
            nodes: nominal.controls.n_nodes(),
            cost: outcome.propellant_lb,
            final_time: outcome.final_time_s,
            violation: outcome.miss_tol,
            optimality: 0.0,
            alpha: 0.0,
            trust: 0.0,
            rejections: 0,
            fevals: if guidance.is_some() {
                cl.fevals()
            } else {
                sweep.total_fevals()
            },
            jevals: 0,
            wall_s: 0.0,
        }],
        summary: Summary {
            source: format!("study sample {index} ({loop_name}, {})", nominal.file),
            converged: nominal.converged,
            iterations: 0,
            wall_s: 0.0,
            cost: outcome.propellant_lb,
            final_time_s: outcome.final_time_s,
            violation: outcome.miss_tol,
            optimality: 0.0,
            terminal: constraint_names
                .into_iter()
                .zip([outcome.q_miss_psf, outcome.qdot_miss_psf_s])
                .map(|(name, value)| Named { name, value })
                .collect(),
            multipliers: Vec::new(),
            switch_times_s: Vec::new(),
            params: Vec::new(),
            config: json!({ "study_seed": s.seed, "sample_index": index }),
            extra,
        },
        time_s,
    };
    Ok((h, outcome))
}

/// The `n` worst samples by terminal miss (`miss_tol`, largest first; ties by
/// index), as in the study summary.
pub fn worst_of(records: &[SampleRecord], n: usize) -> Vec<&SampleRecord> {
    let mut ok: Vec<(&SampleRecord, f64)> = records
        .iter()
        .filter_map(|r| r.outcome.as_ref().ok().map(|o| (r, o.miss_tol)))
        .collect();
    ok.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.index.cmp(&b.0.index)));
    ok.into_iter().take(n).map(|(r, _)| r).collect()
}

/// Fly the samples `worst` (records of one mode, worst first) again, in the open loop
/// (`guidance` None) or the closed loop, and write their histories into `dir` as
/// `worst-<rank>-sample-<index>.mcap` (open loop) or `worst-closed_loop-<rank>-sample-<index>.mcap`
/// (rank from 1). Returns the files written.
pub fn write_worst(
    dir: &Path,
    nominal: &Nominal,
    s: &StudySection,
    worst: &[&SampleRecord],
    guidance: Option<&Gains>,
) -> Result<Vec<PathBuf>, CliError> {
    let prefix = if guidance.is_some() {
        "worst-closed_loop"
    } else {
        "worst"
    };
    let mut out = Vec::new();
    for (rank, rec) in worst.iter().enumerate() {
        let i = rec.index;
        let (h, _) = sample_history(nominal, s, rec, guidance)
            .map_err(|m| CliError::Invalid(format!("study sample {i}: re-flight: {m}")))?;
        let path = dir.join(format!("{prefix}-{}-sample-{i}.mcap", rank + 1));
        write_mcap(&path, &h).map_err(|e| CliError::Invalid(e.to_string()))?;
        out.push(path);
    }
    Ok(out)
}

/// Remove the worst-sample histories of an earlier study from `dir` (`worst-*-sample-*.mcap`),
/// so that the directory holds this study's only; returns how many were removed.
pub fn remove_old_worst(dir: &Path) -> Result<usize, CliError> {
    let mut n = 0;
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(0);
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let name = name.to_string_lossy();
        if name.starts_with("worst-") && name.contains("-sample-") && name.ends_with(".mcap") {
            std::fs::remove_file(e.path()).map_err(|source| CliError::Io {
                path: e.path().display().to_string(),
                source,
            })?;
            n += 1;
        }
    }
    Ok(n)
}
