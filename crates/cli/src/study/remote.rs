//! Studies beyond one process: the solved nominal and the sample records as bytes, so that a
//! distributed engine (the Python wheel's `hsv.executors`: Ray, Dask) can fly chunks of sample
//! indices on other processes or machines without solving the nominal again.
//!
//! The task boundary is "study section + nominal bytes + index range -> record bytes"
//! ([`fly_chunk`]): a task runs [`super::run_study`] on its range, so every study mode that
//! `run_study` dispatches on the [`StudySection`] is carried, and each record crosses whole:
//! its mode, the flown [`SampleRecord`] and the re-solve's [`SolveFigures`] (mode
//! `reoptimize`: iterations, converged flag, cost, wall time), i.e. the full [`ModeRecord`]
//! the CLI's CSV and summary are made of ([`super::output::to_csv_modes`],
//! [`super::output::summarize_modes`]). Each sample depends on (seed, index) only, so the
//! concatenated chunks equal the one-process run bit for bit.
//!
//! # The nominal's bytes ([`encode_nominal`], [`decode_nominal`])
//! A `Nominal` holds the vehicle model (tables), which has no serial form; what is sent is what
//! rebuilds it exactly: the leg config's TOML text and the absolute directory it was read from
//! (a `vehicle.file` it names must be readable at that path on the worker; the embedded vehicle
//! needs nothing), the nominal's initial state `x0` as exact bits (the end of the previous leg
//! when it was solved on the way), the control history (node spacing and values as bits), the
//! integrator, and the nominal's own figures. The worker rebuilds the leg problem and the
//! solver options through the same [`legs::setup`] as the solve, with the previous leg
//! replaced by an `[initial_state]` and then `x0` overwritten with the exact bits, flies the
//! nominal once and checks that its figures equal the sent ones bit for bit: a worker with other vehicle data or another build
//! is refused ([`RemoteError::Mismatch`]) rather than silently giving other numbers.
//!
//! # Format
//! Little-endian, self-describing only by an 8-byte magic whose last two digits are the
//! format's version (`HSVNOM02`, `HSVREC04`): `u64` integers, `f64` as their IEEE bits (so NaN
//! and infinities survive, unlike JSON), strings as a `u64` length and UTF-8 bytes. Bytes of
//! another version (e.g. `HSVREC01`, the records of a build before the re-solve figures were
//! carried) are refused with [`RemoteError::Version`], never misread. The bytes are an
//! exchange format between processes of the same build, not an archive format.
//!
//! A chunk of records (`HSVREC04`): the record count, then per record: the mode (`u64`, its
//! position in [`Mode::ALL`]), the sample index, the 13 dispersion constants
//! ([`DISPERSION_COLUMNS`]), the status (`1`: the 10 outcome figures of [`OUTCOME_COLUMNS`]
//! follow; `0`: the error text), and the re-solve (`0`: none; `1`: iterations, converged
//! `0`/`1`, cost \[lb\], optimality measure, wall time \[s\]; mode `reoptimize` only).
//!
//! ```no_run
//! use hsv_cli::study::{config::StudyConfig, remote};
//! let cfg = StudyConfig::load("data/cases/leg2-study.toml".as_ref()).unwrap();
//! let (nominal, bytes) = remote::solve_nominal(&cfg).unwrap();
//! // ... on a worker:
//! let nominal2 = remote::decode_nominal(&bytes).unwrap();
//! let chunk = remote::fly_chunk(&nominal2, &cfg.study, 0..10, 1).unwrap();
//! let records = remote::decode_records(&chunk).unwrap();
//! // (with mode reoptimize, equal but for the re-solves' wall times)
//! assert_eq!(records, hsv_cli::study::run_study(&nominal, &cfg.study, 0..10, 0).unwrap());
//! ```

use std::ops::Range;
use std::path::{Path, PathBuf};

use hsv_dynamics::units::{DEG_PER_RAD, slug_to_lbm};
use hsv_tpbvp::{ControlHistory, Method};
use thiserror::Error;

use super::config::{Mode, StudyConfig, StudySection};
use super::output::{DISPERSION_COLUMNS, OUTCOME_COLUMNS, outcome_values};
use super::reoptimize::SolveFigures;
use super::replay::Outcome;
use super::{ModeRecord, Nominal, SampleRecord, StudyError, run_study};
use crate::config::{InitialState, LegConfig};
use crate::legs;

/// Magic of a nominal's bytes (format version 02: the figures with `altitude_min_ft`; 01
/// without it).
pub const NOMINAL_MAGIC: &[u8; 8] = b"HSVNOM02";
/// Magic of a chunk of mode records (format version 03: the figures with `altitude_min_ft`;
/// 02 without it; 01 carried the flown records only, without the mode and the re-solve's
/// figures).
pub const RECORDS_MAGIC: &[u8; 8] = b"HSVREC04";

/// Errors of the serial forms.
#[derive(Debug, Error)]
pub enum RemoteError {
    /// The bytes are not what they claim to be.
    #[error("{what}: malformed bytes at offset {offset}: {message}")]
    Format {
        /// `nominal` or `records`.
        what: &'static str,
        /// Byte offset where decoding failed.
        offset: usize,
        /// What is wrong.
        message: String,
    },
    /// The bytes are of another version of the format (same kind, other version digits).
    #[error(
        "{what}: wire format version {got}, this build reads {want} \
         (bytes from another hsv version?)"
    )]
    Version {
        /// `nominal` or `records`.
        what: &'static str,
        /// The magic found, e.g. `HSVREC01`.
        got: String,
        /// The magic this build reads, e.g. `HSVREC04`.
        want: &'static str,
    },
    /// Rebuilding the nominal (its leg config, vehicle) or flying samples failed.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// The rebuilt nominal does not fly as the sent one did.
    #[error(
        "{file}: nominal: the rebuilt nominal's {column} is {got:e}, the sent one {want:e} \
         (other vehicle data or another build on this worker?)"
    )]
    Mismatch {
        /// Leg file.
        file: String,
        /// Outcome column that differs.
        column: &'static str,
        /// Value on this worker.
        got: f64,
        /// Value sent.
        want: f64,
    },
    /// The leg config file of a study cannot be read.
    #[error("{file}: cannot read: {message}")]
    Io {
        /// Path.
        file: String,
        /// OS message.
        message: String,
    },
}

/// Solve the study's nominal leg and encode it: `(nominal, bytes)`.
pub fn solve_nominal(cfg: &StudyConfig) -> Result<(Nominal, Vec<u8>), RemoteError> {
    let path = cfg.leg_config_path();
    let text = std::fs::read_to_string(&path).map_err(|e| RemoteError::Io {
        file: path.display().to_string(),
        message: e.to_string(),
    })?;
    let nominal = Nominal::solve_for(cfg)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let dir = std::path::absolute(&dir).unwrap_or(dir);
    let bytes = encode_nominal(&nominal, &text, &dir);
    Ok((nominal, bytes))
}

/// The bytes of `nominal`, solved from the leg config `leg_text` read from directory `leg_dir`
/// (see the module docs).
pub fn encode_nominal(nominal: &Nominal, leg_text: &str, leg_dir: &Path) -> Vec<u8> {
    let mut w = Writer(NOMINAL_MAGIC.to_vec());
    w.str(&nominal.file);
    w.str(leg_text);
    w.str(&leg_dir.to_string_lossy());
    for v in nominal.template.build().x0 {
        w.f64(v);
    }
    let c = &nominal.controls;
    w.u64(c.m() as u64);
    w.u64(c.n_nodes() as u64);
    w.f64(c.spacing());
    w.f64s(c.values());
    let (tag, a, b) = match nominal.method {
        Method::Rk4 { max_step } => (0, max_step, 0.0),
        Method::Rk4Discrete { max_step } => (1, max_step, 0.0),
        Method::DormandPrince { rtol, atol } => (2, rtol, atol),
    };
    w.u64(tag);
    w.f64(a);
    w.f64(b);
    w.u64(u64::from(nominal.converged));
    w.f64(nominal.solve_wall_s);
    w.f64s(&outcome_values(&nominal.outcome));
    w.0
}

/// The leg config a nominal's bytes were solved from: `(file name, TOML text)`, read without
/// rebuilding anything (to check that given bytes belong to a study's leg).
pub fn nominal_leg_config(bytes: &[u8]) -> Result<(String, String), RemoteError> {
    let mut r = Reader::new(bytes, "nominal", NOMINAL_MAGIC)?;
    Ok((r.str()?, r.str()?))
}

/// Rebuild a nominal from its bytes (see the module docs): the leg problem through
/// [`legs::setup`] from the sent config and exact initial state, the sent control history,
/// one nominal flight checked bit for bit against the sent figures.
pub fn decode_nominal(bytes: &[u8]) -> Result<Nominal, RemoteError> {
    let mut r = Reader::new(bytes, "nominal", NOMINAL_MAGIC)?;
    let file = r.str()?;
    let leg_text = r.str()?;
    let leg_dir = PathBuf::from(r.str()?);
    let mut x0 = [0.0; 9];
    for v in &mut x0 {
        *v = r.f64()?;
    }
    let m = r.u64()? as usize;
    let n = r.u64()? as usize;
    let spacing = r.f64()?;
    let values = r.f64s()?;
    if n < 2 || values.len() != n * m {
        return Err(r.err(format!(
            "control history of {n} nodes of {m} values with {} values",
            values.len()
        )));
    }
    let method = match (r.u64()?, r.f64()?, r.f64()?) {
        (0, max_step, _) => Method::Rk4 { max_step },
        (1, max_step, _) => Method::Rk4Discrete { max_step },
        (2, rtol, atol) => Method::DormandPrince { rtol, atol },
        (t, _, _) => return Err(r.err(format!("integrator tag {t} is not 0, 1 or 2"))),
    };
    let converged = r.u64()? != 0;
    let solve_wall_s = r.f64()?;
    let want = r.f64s()?;
    if want.len() != OUTCOME_COLUMNS.len() {
        return Err(r.err(format!(
            "{} nominal figures, expected {}",
            want.len(),
            OUTCOME_COLUMNS.len()
        )));
    }
    r.end()?;

    // The control history: one interval of exactly `spacing`, grown to `n` nodes.
    let mut controls = ControlHistory::uniform(m, spacing, 1, |_, u| u.fill(0.0));
    controls.resize_nodes(n);
    controls.values_mut().copy_from_slice(&values);

    let mut cfg = LegConfig::parse(&leg_text, &file).map_err(StudyError::from)?;
    cfg.dir = leg_dir;
    cfg.start = None;
    cfg.initial_state = Some(initial_state_of(&x0));
    let mut setup = legs::setup(cfg, &mut ()).map_err(StudyError::from)?;
    setup.problem.x0 = x0;
    let mut nominal = Nominal::from_solution(
        &setup.problem,
        controls,
        method,
        converged,
        solve_wall_s,
        file.clone(),
    )?;
    // the solve's options (re-optimization starts from them), as `Nominal::solve` sets them
    nominal.options = Some(setup.options.clone());
    let got = outcome_values(&nominal.outcome);
    for ((column, g), w) in OUTCOME_COLUMNS.iter().zip(got).zip(want) {
        if g.to_bits() != w.to_bits() {
            return Err(RemoteError::Mismatch {
                file,
                column,
                got: g,
                want: w,
            });
        }
    }
    Ok(nominal)
}

/// An `[initial_state]` near `x` (the guess of [`legs::setup`] starts from it; the problem's
/// exact `x0` is set afterwards).
fn initial_state_of(x: &[f64; 9]) -> InitialState {
    InitialState {
        radius_ft: x[0],
        longitude_deg: x[1] * DEG_PER_RAD,
        latitude_deg: x[2] * DEG_PER_RAD,
        v_north_ft_s: x[3],
        v_east_ft_s: x[4],
        v_down_ft_s: x[5],
        mass_lb: slug_to_lbm(x[6]),
        alpha_deg: Some(x[7] * DEG_PER_RAD),
        phi: Some(x[8] * x[8]),
    }
}

/// One task of a distributed study: fly the samples `indices` of study `s` in each of its
/// modes on `threads` threads ([`run_study`]) and encode their records (index-major, as
/// `run_study` returns them).
pub fn fly_chunk(
    nominal: &Nominal,
    s: &StudySection,
    indices: Range<u64>,
    threads: usize,
) -> Result<Vec<u8>, RemoteError> {
    let records = run_study(nominal, s, indices, threads)?;
    Ok(encode_records(&records))
}

/// Fewest bytes of one encoded record: mode, index, 13 dispersions, status, an empty error
/// text's length, the re-solve tag.
const MIN_RECORD_BYTES: usize = 8 * (2 + DISPERSION_COLUMNS.len() + 3);

/// The bytes of mode records (see the module docs for the layout).
pub fn encode_records(records: &[ModeRecord]) -> Vec<u8> {
    let mut w = Writer(RECORDS_MAGIC.to_vec());
    w.u64(records.len() as u64);
    for mr in records {
        let tag = Mode::ALL
            .iter()
            .position(|m| *m == mr.mode)
            .expect("every mode is in Mode::ALL");
        w.u64(tag as u64);
        let rec = &mr.record;
        w.u64(rec.index);
        for v in rec.dispersion {
            w.f64(v);
        }
        match &rec.outcome {
            Ok(o) => {
                w.u64(1);
                for v in outcome_values(o) {
                    w.f64(v);
                }
            }
            Err(e) => {
                w.u64(0);
                w.str(e);
            }
        }
        match &mr.solve {
            None => w.u64(0),
            Some(f) => {
                // destructured: a field added to the figures does not compile until it is sent
                let SolveFigures {
                    iterations,
                    converged,
                    cost_lb,
                    optimality,
                    wall_s,
                } = *f;
                w.u64(1);
                w.u64(iterations as u64);
                w.u64(u64::from(converged));
                w.f64(cost_lb);
                w.f64(optimality);
                w.f64(wall_s);
            }
        }
    }
    w.0
}

/// Mode records from their bytes ([`encode_records`]).
pub fn decode_records(bytes: &[u8]) -> Result<Vec<ModeRecord>, RemoteError> {
    let mut r = Reader::new(bytes, "records", RECORDS_MAGIC)?;
    let n = r.u64()?;
    // bound the allocation by the input
    if n > (bytes.len() / MIN_RECORD_BYTES) as u64 {
        return Err(r.err(format!("{n} records in {} bytes", bytes.len())));
    }
    let mut out = Vec::with_capacity(n as usize);
    for k in 0..n {
        let tag = r.u64()?;
        let Some(&mode) = Mode::ALL.get(tag as usize) else {
            return Err(r.err(format!(
                "record {k}: mode tag {tag} is not below {}",
                Mode::ALL.len()
            )));
        };
        let index = r.u64()?;
        let mut dispersion = [0.0; DISPERSION_COLUMNS.len()];
        for v in &mut dispersion {
            *v = r.f64()?;
        }
        let outcome = match r.u64()? {
            1 => {
                let mut v = [0.0; OUTCOME_COLUMNS.len()];
                for x in &mut v {
                    *x = r.f64()?;
                }
                Ok(outcome_from_values(v))
            }
            0 => Err(r.str()?),
            t => {
                return Err(r.err(format!(
                    "record {k} (sample {index}): status {t} is not 0 or 1"
                )));
            }
        };
        let solve = match r.u64()? {
            0 => None,
            1 => {
                if mode != Mode::Reoptimize {
                    return Err(r.err(format!(
                        "record {k} (sample {index}): re-solve figures in mode {mode}, \
                         only mode reoptimize has them"
                    )));
                }
                let iterations = r.u64()?;
                let iterations = usize::try_from(iterations).map_err(|_| {
                    r.err(format!(
                        "record {k} (sample {index}): {iterations} iterations"
                    ))
                })?;
                let converged = match r.u64()? {
                    0 => false,
                    1 => true,
                    c => {
                        return Err(r.err(format!(
                            "record {k} (sample {index}): converged flag {c} is not 0 or 1"
                        )));
                    }
                };
                Some(SolveFigures {
                    iterations,
                    converged,
                    cost_lb: r.f64()?,
                    optimality: r.f64()?,
                    wall_s: r.f64()?,
                })
            }
            t => {
                return Err(r.err(format!(
                    "record {k} (sample {index}): re-solve tag {t} is not 0 or 1"
                )));
            }
        };
        out.push(ModeRecord {
            mode,
            record: SampleRecord {
                index,
                dispersion,
                outcome,
            },
            solve,
        });
    }
    r.end()?;
    Ok(out)
}

/// Decode and concatenate chunks of records (in the order given).
pub fn decode_chunks<B: AsRef<[u8]>>(chunks: &[B]) -> Result<Vec<ModeRecord>, RemoteError> {
    let mut all = Vec::new();
    for c in chunks {
        all.extend(decode_records(c.as_ref())?);
    }
    Ok(all)
}

/// The inverse of [`outcome_values`].
fn outcome_from_values(v: [f64; 10]) -> Outcome {
    Outcome {
        final_time_s: v[0],
        q_miss_psf: v[1],
        qdot_miss_psf_s: v[2],
        miss_tol: v[3],
        q_max_psf: v[4],
        q_min_psf: v[5],
        time_outside_5psf_s: v[6],
        propellant_lb: v[7],
        altitude_min_ft: v[8],
        altitude_final_ft: v[9],
    }
}

/// The wire formats' writer (little-endian `u64`, `f64` bits, length-prefixed strings).
#[derive(Default)]
pub(super) struct Writer(pub(super) Vec<u8>);

impl Writer {
    pub(super) fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub(super) fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    pub(super) fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for x in v {
            self.f64(*x);
        }
    }
    pub(super) fn str(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.0.extend_from_slice(s.as_bytes());
    }
}

/// The wire formats' reader: typed errors with the offset, version checks by the magic.
pub(super) struct Reader<'a> {
    b: &'a [u8],
    at: usize,
    what: &'static str,
}

impl<'a> Reader<'a> {
    pub(super) fn new(
        b: &'a [u8],
        what: &'static str,
        magic: &'static [u8; 8],
    ) -> Result<Self, RemoteError> {
        let r = Reader { b, at: 0, what };
        // same kind (first 6 bytes), another version (last 2)
        if b.len() >= 8 && b[..6] == magic[..6] && b[..8] != magic[..] {
            return Err(RemoteError::Version {
                what,
                got: String::from_utf8_lossy(&b[..8]).into_owned(),
                want: std::str::from_utf8(magic).unwrap_or("?"),
            });
        }
        if b.len() < 8 || &b[..8] != magic {
            return Err(r.err(format!(
                "does not start with {}",
                String::from_utf8_lossy(magic)
            )));
        }
        Ok(Reader { at: 8, ..r })
    }
    pub(super) fn err(&self, message: String) -> RemoteError {
        RemoteError::Format {
            what: self.what,
            offset: self.at,
            message,
        }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], RemoteError> {
        if self.b.len() - self.at < n {
            return Err(self.err(format!("{n} bytes wanted, {} left", self.b.len() - self.at)));
        }
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    pub(super) fn u64(&mut self) -> Result<u64, RemoteError> {
        let s = self.take(8)?;
        Ok(u64::from_le_bytes(s.try_into().expect("8 bytes")))
    }
    pub(super) fn f64(&mut self) -> Result<f64, RemoteError> {
        Ok(f64::from_bits(self.u64()?))
    }
    pub(super) fn len(&mut self, unit: usize) -> Result<usize, RemoteError> {
        let n = self.u64()?;
        let left = (self.b.len() - self.at) / unit;
        if n > left as u64 {
            return Err(self.err(format!("length {n} but only {left} items left")));
        }
        Ok(n as usize)
    }
    pub(super) fn f64s(&mut self) -> Result<Vec<f64>, RemoteError> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    pub(super) fn str(&mut self) -> Result<String, RemoteError> {
        let n = self.len(1)?;
        let s = self.take(n)?;
        String::from_utf8(s.to_vec()).map_err(|e| self.err(e.to_string()))
    }
    pub(super) fn end(&self) -> Result<(), RemoteError> {
        if self.at != self.b.len() {
            return Err(self.err(format!("{} trailing bytes", self.b.len() - self.at)));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(index: u64, ok: bool) -> SampleRecord {
        let mut d = [0.0; 13];
        for (k, v) in d.iter_mut().enumerate() {
            *v = (index as f64 + 0.1) * (k as f64 - 6.0) / 7.0;
        }
        d[3] = -0.0;
        let outcome = if ok {
            Ok(outcome_from_values([
                1.0,
                -2.5e-300,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::MIN_POSITIVE,
                0.1 + 0.2,
                1e300,
                -7.5,
                -0.0,
            ]))
        } else {
            Err("step limit \"10\" reached: ü".to_string())
        };
        SampleRecord {
            index,
            dispersion: d,
            outcome,
        }
    }

    /// A record in mode `mode` (a re-solve's figures when `solve`).
    fn mrec(mode: Mode, index: u64, ok: bool, solve: Option<SolveFigures>) -> ModeRecord {
        ModeRecord {
            mode,
            record: rec(index, ok),
            solve,
        }
    }

    /// A record as bits: (mode, index, dispersion bits, outcome bits or the error, re-solve
    /// figures as bits (iterations, converged, cost, wall time when `wall`)).
    type Bits = (
        &'static str,
        u64,
        Vec<u64>,
        Result<Vec<u64>, String>,
        Option<Vec<u64>>,
    );

    fn bits_of(r: &[ModeRecord], wall: bool) -> Vec<Bits> {
        r.iter()
            .map(|m| {
                let r = &m.record;
                (
                    m.mode.name(),
                    r.index,
                    r.dispersion.iter().map(|v| v.to_bits()).collect(),
                    r.outcome
                        .as_ref()
                        .map(|o| outcome_values(o).iter().map(|v| v.to_bits()).collect())
                        .map_err(Clone::clone),
                    m.solve.map(|f| {
                        let mut v = vec![
                            f.iterations as u64,
                            u64::from(f.converged),
                            f.cost_lb.to_bits(),
                        ];
                        if wall {
                            v.push(f.wall_s.to_bits());
                        }
                        v
                    }),
                )
            })
            .collect()
    }

    /// Bit for bit, the re-solves' wall times included.
    fn bits(r: &[ModeRecord]) -> Vec<Bits> {
        bits_of(r, true)
    }

    /// Bit for bit but for the re-solves' wall times (two runs of the same study).
    fn bits_no_wall(r: &[ModeRecord]) -> Vec<Bits> {
        bits_of(r, false)
    }

    fn figures(iterations: usize, converged: bool, cost_lb: f64, wall_s: f64) -> SolveFigures {
        SolveFigures {
            iterations,
            converged,
            cost_lb,
            optimality: 3.5e-4,
            wall_s,
        }
    }

    #[test]
    fn records_round_trip_bit_for_bit() {
        let recs = vec![
            mrec(Mode::OpenLoop, 0, true, None),
            mrec(Mode::ClosedLoop, 7, false, None),
            mrec(
                Mode::Reoptimize,
                7,
                true,
                Some(figures(15, false, 17606.25 + 1e-9, 0.123_456_789)),
            ),
            mrec(Mode::Reoptimize, 8, false, None),
            mrec(
                Mode::Reoptimize,
                u64::MAX,
                true,
                Some(figures(usize::MAX, true, -0.0, f64::NAN)),
            ),
        ];
        let b = encode_records(&recs);
        assert_eq!(&b[..8], b"HSVREC04");
        let back = decode_records(&b).unwrap();
        assert_eq!(bits(&back), bits(&recs));
        let split = [encode_records(&recs[..2]), encode_records(&recs[2..])];
        assert_eq!(bits(&decode_chunks(&split).unwrap()), bits(&recs));
        assert!(decode_records(&encode_records(&[])).unwrap().is_empty());
        // the encoding is a function of the bits alone
        assert_eq!(encode_records(&back), b);
    }

    /// A re-solve's record through the task boundary: the figures the CLI's CSV and summary
    /// show (`to_csv_modes`, `summarize_modes`) are the same from the decoded records.
    #[test]
    fn reoptimize_record_round_trip_bit_for_bit() {
        let f = figures(12, true, 17_338.712_345_678, 1.0 / 3.0);
        let recs = vec![
            mrec(Mode::OpenLoop, 3, true, None),
            mrec(Mode::Reoptimize, 3, true, Some(f)),
        ];
        let back = decode_records(&encode_records(&recs)).unwrap();
        assert_eq!(bits(&back), bits(&recs));
        let g = back[1].solve.unwrap();
        assert_eq!(
            (
                g.iterations,
                g.converged,
                g.cost_lb.to_bits(),
                g.wall_s.to_bits()
            ),
            (12, true, f.cost_lb.to_bits(), f.wall_s.to_bits())
        );
        let csv = super::super::output::to_csv_modes(&back);
        assert_eq!(csv, super::super::output::to_csv_modes(&recs));
        assert!(csv.contains(",12,true,17338.71234567"), "{csv}");
    }

    /// A short leg 2 (fixed initial state, to 6000 ft/s, 40 intervals; as tests/study.rs).
    fn short_leg2() -> (String, PathBuf) {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/cases");
        let text = std::fs::read_to_string(dir.join("leg2.toml"))
            .unwrap()
            .replace(
                "[start]\nprevious_leg_config = \"leg1.toml\"",
                "[initial_state]\nradius_ft = 20953000.0\nlongitude_deg = 279.97\nlatitude_deg = 28.87\nv_north_ft_s = 1982.0\nv_east_ft_s = -165.0\nv_down_ft_s = -200.0\nmass_lb = 285500.0\nalpha_deg = 3.8\nphi = 0.5",
            )
            .replace("v_target_ft_s = 20000.0", "v_target_ft_s = 6000.0")
            .replace("intervals = 400", "intervals = 40");
        (text, dir)
    }

    const STUDY: &str = "[study]\nleg_config = \"leg2-short.toml\"\nseed = 5\nsamples = 9
[study.cd]\nsigma_frac = 0.05\nmach_field_sigma_frac = 0.02\nmach_corr_length = 1.5
[study.density]\nsigma_frac = 0.02\naltitude_field_sigma_frac = 0.03\naltitude_corr_length_ft = 20000.0
[study.initial]\naltitude_sigma_ft = 200.0\nmass_sigma_lb = 500.0\n";

    /// The nominal rebuilt from its bytes flies every sample bit for bit as the solved one,
    /// chunked or not; a tampered nominal is refused.
    #[test]
    fn nominal_round_trip_flies_the_same_samples() {
        let (text, dir) = short_leg2();
        let mut leg = LegConfig::parse(&text, "leg2-short.toml").unwrap();
        leg.dir = dir.clone();
        let solved = Nominal::solve(leg).unwrap();
        let nominal = &solved;
        // an x0 whose bits an [initial_state] in degrees and pounds would not give back
        let mut p = nominal.template.build();
        p.x0[1] = (p.x0[1] * 3.0).sin() + 1.0 / 3.0;
        p.x0[6] += 1e-9;
        let mut nominal = Nominal::from_solution(
            &p,
            nominal.controls.clone(),
            nominal.method,
            true,
            1.5,
            "leg2-short.toml".into(),
        )
        .unwrap();
        // the solver options re-optimization starts from (`from_solution` leaves them unset;
        // the decoded nominal has the leg's)
        nominal.options = solved.options.clone();
        let bytes = encode_nominal(&nominal, &text, &dir);
        let back = decode_nominal(&bytes).unwrap();
        assert_eq!(
            back.template.build().x0.map(f64::to_bits),
            p.x0.map(f64::to_bits)
        );
        assert_eq!(back.controls.values(), nominal.controls.values());
        assert_eq!(
            back.controls.spacing().to_bits(),
            nominal.controls.spacing().to_bits()
        );
        assert_eq!(back.controls.n_nodes(), nominal.controls.n_nodes());
        assert_eq!(back.method, nominal.method);
        assert_eq!((back.converged, back.solve_wall_s), (true, 1.5));
        // the solver options (re-optimization starts from them), as the solve had them
        assert!(back.options.is_some());
        assert_eq!(
            format!("{:?}", back.options),
            format!("{:?}", solved.options)
        );
        assert_eq!(encode_nominal(&back, &text, &dir), bytes);
        assert_eq!(
            nominal_leg_config(&bytes).unwrap(),
            ("leg2-short.toml".to_string(), text.clone())
        );

        let cfg = StudyConfig::parse(STUDY, "study.toml").unwrap();
        let s = &cfg.study;
        let whole = run_study(&nominal, s, 0..9, 2).unwrap();
        let chunks = [
            fly_chunk(&back, s, 0..4, 1).unwrap(),
            fly_chunk(&back, s, 4..5, 1).unwrap(),
            fly_chunk(&back, s, 5..9, 2).unwrap(),
        ];
        let remote = decode_chunks(&chunks).unwrap();
        assert_eq!(bits(&remote), bits(&whole));
        assert!(whole.iter().all(|r| r.record.outcome.is_ok()));
        // the samples differ from each other and from the nominal
        let prop: Vec<f64> = whole
            .iter()
            .map(|r| r.record.outcome.as_ref().unwrap().propellant_lb)
            .collect();
        assert!(prop.windows(2).all(|w| w[0] != w[1]), "{prop:?}");

        // every mode through the same task boundary (index-major records, one per mode), the
        // re-solve's figures with them (bit for bit but for their wall times)
        let modes = STUDY.replace(
            "samples = 9",
            "samples = 3\nmode = [\"open_loop\", \"closed_loop\", \"reoptimize\"]\n[study.reoptimize]\nmax_iterations = 3",
        );
        let cfg = StudyConfig::parse(&modes, "study.toml").unwrap();
        let s = &cfg.study;
        let whole = run_study(&nominal, s, 0..3, 2).unwrap();
        assert_eq!(whole.len(), 9);
        let chunks = [
            fly_chunk(&back, s, 0..1, 1).unwrap(),
            fly_chunk(&back, s, 1..3, 2).unwrap(),
        ];
        let remote = decode_chunks(&chunks).unwrap();
        assert_eq!(bits_no_wall(&remote), bits_no_wall(&whole));
        for (k, r) in remote.iter().enumerate() {
            assert_eq!(r.mode, s.mode.modes()[k % 3]);
            assert_eq!(r.solve.is_some(), r.mode == Mode::Reoptimize, "{r:?}");
        }
        let f = remote[2].solve.unwrap();
        assert!(
            f.iterations > 0 && f.cost_lb.is_finite() && f.wall_s > 0.0,
            "{f:?}"
        );
        assert_eq!(
            super::super::output::to_csv_modes(&remote),
            super::super::output::to_csv_modes(&whole)
        );

        // tampered: another initial mass, another nominal figure
        let x0_at =
            8 + 8 + "leg2-short.toml".len() + 8 + text.len() + 8 + dir.to_string_lossy().len();
        let mut bad = bytes.clone();
        bad[x0_at + 6 * 8] ^= 1;
        let e = decode_nominal(&bad).unwrap_err();
        assert!(matches!(e, RemoteError::Mismatch { .. }), "{e}");
        let mut bad = bytes.clone();
        let n = bad.len();
        bad[n - 8] ^= 1; // altitude_final_ft, the last figure
        let e = decode_nominal(&bad).unwrap_err().to_string();
        assert!(
            e.contains("altitude_final_ft") && e.contains("leg2-short.toml"),
            "{e}"
        );
        let e = decode_nominal(&bytes[..n - 1]).unwrap_err();
        assert!(matches!(e, RemoteError::Format { .. }), "{e}");
    }

    #[test]
    fn malformed_records_are_typed_errors() {
        let b = encode_records(&[
            mrec(Mode::OpenLoop, 1, true, None),
            mrec(Mode::Reoptimize, 2, false, None),
            mrec(Mode::Reoptimize, 3, true, Some(figures(4, true, 1.0, 2.0))),
        ]);
        for cut in [0, 7, 8, 15, 16, 40, b.len() - 9, b.len() - 1] {
            let e = decode_records(&b[..cut]).unwrap_err();
            assert!(matches!(e, RemoteError::Format { .. }), "{cut}: {e}");
        }
        let mut long = b.clone();
        long.push(0);
        assert!(
            decode_records(&long)
                .unwrap_err()
                .to_string()
                .contains("trailing")
        );
        let mut huge = RECORDS_MAGIC.to_vec();
        huge.extend_from_slice(&u64::MAX.to_le_bytes());
        assert!(matches!(
            decode_records(&huge),
            Err(RemoteError::Format { .. })
        ));
        let e = decode_nominal(&b).unwrap_err().to_string();
        assert!(e.contains("nominal") && e.contains("HSVNOM02"), "{e}");

        // bytes of another version of the format: a typed error naming both versions
        let mut old = b.clone();
        old[..8].copy_from_slice(b"HSVREC01");
        let e = decode_records(&old).unwrap_err();
        assert!(
            matches!(
                &e,
                RemoteError::Version { what: "records", got, want: "HSVREC04" } if got == "HSVREC01"
            ),
            "{e}"
        );
        assert!(e.to_string().contains("version HSVREC01"), "{e}");
        let mut nom = NOMINAL_MAGIC.to_vec();
        nom[7] = b'9';
        let e = decode_nominal(&nom).unwrap_err();
        assert!(
            matches!(
                e,
                RemoteError::Version {
                    what: "nominal",
                    ..
                }
            ),
            "{e}"
        );

        // a field out of range names the record and what is wrong
        let at_mode = 16; // magic, count, then the first record's mode tag
        let mut bad = b.clone();
        bad[at_mode] = 3;
        let e = decode_records(&bad).unwrap_err().to_string();
        assert!(e.contains("record 0") && e.contains("mode tag 3"), "{e}");
        // the last record's tail: re-solve tag, iterations, converged, cost, optimality, wall
        let tail = b.len() - 6 * 8;
        let mut bad = b.clone();
        bad[tail + 16] = 2;
        let e = decode_records(&bad).unwrap_err().to_string();
        assert!(
            e.contains("record 2 (sample 3)") && e.contains("converged flag 2"),
            "{e}"
        );
        let mut bad = b.clone();
        bad[tail] = 7;
        let e = decode_records(&bad).unwrap_err().to_string();
        assert!(e.contains("re-solve tag 7"), "{e}");
        // re-solve figures on an open-loop record
        let e = decode_records(&encode_records(&[mrec(
            Mode::OpenLoop,
            1,
            true,
            Some(figures(1, true, 0.0, 0.0)),
        )]))
        .unwrap_err()
        .to_string();
        assert!(e.contains("mode open_loop"), "{e}");
    }
}
