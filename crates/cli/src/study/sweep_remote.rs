//! Sweeps beyond one process (issue 8, capability 5): a sweep point as an independent task.
//!
//! [`super::sweep::run`] solves the points wave by wave, each from the solutions of a point
//! of the wave before ([`SweepConfig::waves`]). The points of one wave are independent, so an
//! executor (the Python wheel's Ray and Dask executors) can solve them as tasks: the caller
//! sends each task the sweep file's text and directory, the point, its wave and its parent's
//! bytes (the warm start: the parent's control histories, one per leg); the task
//! ([`solve_point_task`]) rebuilds the [`SweepConfig`] (reading the leg configs at the same
//! paths), calls [`super::sweep::solve_point_at`] exactly as the local run does and returns
//! the point's figures and its own solutions as bytes ([`encode_point`]); the caller passes
//! them to the point's children and assembles the table ([`decode_point`]). The solve is the local run's
//! code on the same inputs, so the table equals `hsv study SWEEP.toml`'s bit for bit (wall
//! times aside).
//!
//! # Format
//! As [`super::remote`]'s: an 8-byte magic with the version (`HSVPNT01`), little-endian
//! `u64`s, `f64` bits, length-prefixed UTF-8 strings; bytes of another version are refused
//! with [`RemoteError::Version`]. A point: the [`Point`] (index, parameter values as text,
//! numeric values, the parent (`0`: none, `1` + index), wave, converged, iterations,
//! propellant, max Q, lowest alpha, duration, final altitude and mass, wall time, per-leg
//! figures, error), then the warm start of its children (`0`: none, `1` + the number of legs
//! and per leg its guess: controls (`m`, node spacing \[s\], node values), switch times,
//! parameters).

use std::path::Path;

use hsv_tpbvp::{ControlHistory, Guess};

use super::remote::{Reader, RemoteError, Writer};
use super::sweep::{self, LegPoint, Point, SweepConfig};

/// Magic of a solved point's bytes.
pub const POINT_MAGIC: &[u8; 8] = b"HSVPNT01";

fn put_opt_str(w: &mut Writer, s: &Option<String>) {
    match s {
        None => w.u64(0),
        Some(s) => {
            w.u64(1);
            w.str(s);
        }
    }
}

fn get_flag(r: &mut Reader, what: &str) -> Result<bool, RemoteError> {
    match r.u64()? {
        0 => Ok(false),
        1 => Ok(true),
        t => Err(r.err(format!("{what} tag {t} is not 0 or 1"))),
    }
}

fn get_opt_str(r: &mut Reader, what: &str) -> Result<Option<String>, RemoteError> {
    Ok(if get_flag(r, what)? {
        Some(r.str()?)
    } else {
        None
    })
}

fn put_guesses(w: &mut Writer, guesses: &[Guess]) {
    w.u64(guesses.len() as u64);
    for g in guesses {
        w.u64(g.controls.m() as u64);
        w.f64(g.controls.spacing());
        w.f64s(g.controls.values());
        w.f64s(&g.switches);
        w.f64s(&g.params);
    }
}

fn get_guesses(r: &mut Reader) -> Result<Vec<Guess>, RemoteError> {
    let n = r.len(8)?;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let m = r.u64()? as usize;
        let spacing = r.f64()?;
        let values = r.f64s()?;
        if m == 0
            || !values.len().is_multiple_of(m)
            || values.len() / m < 2
            || spacing.is_nan()
            || spacing <= 0.0
        {
            return Err(r.err(format!(
                "leg {k}: {} control values for {m} controls at spacing {spacing}: not a history",
                values.len()
            )));
        }
        out.push(Guess {
            controls: ControlHistory::from_nodes(m, spacing, values),
            switches: r.f64s()?,
            params: r.f64s()?,
        });
    }
    Ok(out)
}

fn put_leg(w: &mut Writer, l: &LegPoint) {
    w.u64(u64::from(l.leg));
    w.u64(u64::from(l.converged));
    w.u64(l.iterations as u64);
    match l.warm_failed_iterations {
        None => w.u64(0),
        Some(n) => {
            w.u64(1);
            w.u64(n as u64);
        }
    }
    for v in [
        l.propellant_lb,
        l.q_max_psf,
        l.alpha_min_deg,
        l.final_time_s,
        l.wall_s,
        l.optimality,
        l.gamma_end_deg,
    ] {
        w.f64(v);
    }
    w.u64(l.terminal.len() as u64);
    for (n, v) in &l.terminal {
        w.str(n);
        w.f64(*v);
    }
    put_opt_str(w, &l.failure);
    match l.gamma_free_end_deg {
        None => w.u64(0),
        Some(g) => {
            w.u64(1);
            w.f64(g);
        }
    }
}

fn get_leg(r: &mut Reader) -> Result<LegPoint, RemoteError> {
    let leg = r.u64()? as u32;
    let converged = get_flag(r, "converged")?;
    let iterations = r.u64()? as usize;
    let warm_failed_iterations = if get_flag(r, "warm-failed")? {
        Some(r.u64()? as usize)
    } else {
        None
    };
    let mut f = [0.0; 7];
    for v in &mut f {
        *v = r.f64()?;
    }
    let n = r.len(16)?;
    let mut terminal = Vec::with_capacity(n);
    for _ in 0..n {
        terminal.push((r.str()?, r.f64()?));
    }
    let failure = get_opt_str(r, "failure")?;
    let gamma_free_end_deg = if get_flag(r, "gamma bound")? {
        Some(r.f64()?)
    } else {
        None
    };
    Ok(LegPoint {
        leg,
        converged,
        iterations,
        warm_failed_iterations,
        propellant_lb: f[0],
        q_max_psf: f[1],
        alpha_min_deg: f[2],
        final_time_s: f[3],
        wall_s: f[4],
        terminal,
        optimality: f[5],
        failure,
        gamma_end_deg: f[6],
        gamma_free_end_deg,
    })
}

/// A solved point and the warm start of its children (`None`: the point has no solution).
pub fn encode_point(p: &Point, warm: Option<&[Guess]>) -> Vec<u8> {
    let mut w = Writer(POINT_MAGIC.to_vec());
    w.u64(p.index as u64);
    w.u64(p.values.len() as u64);
    for (k, v) in &p.values {
        w.str(k);
        w.str(v);
    }
    w.f64s(&p.numeric);
    match p.warm_from {
        None => w.u64(0),
        Some(i) => {
            w.u64(1);
            w.u64(i as u64);
        }
    }
    w.u64(p.wave as u64);
    w.u64(u64::from(p.converged));
    w.u64(p.iterations as u64);
    for v in [
        p.propellant_lb,
        p.q_max_psf,
        p.alpha_min_deg,
        p.final_time_s,
        p.altitude_final_ft,
        p.mass_final_lb,
        p.wall_s,
    ] {
        w.f64(v);
    }
    w.u64(p.legs.len() as u64);
    for l in &p.legs {
        put_leg(&mut w, l);
    }
    put_opt_str(&mut w, &p.error);
    match warm {
        None => w.u64(0),
        Some(g) => {
            w.u64(1);
            put_guesses(&mut w, g);
        }
    }
    w.0
}

/// The inverse of [`encode_point`].
pub fn decode_point(bytes: &[u8]) -> Result<(Point, Option<Vec<Guess>>), RemoteError> {
    let mut r = Reader::new(bytes, "sweep point", POINT_MAGIC)?;
    let index = r.u64()? as usize;
    let nv = r.len(16)?;
    let mut values = Vec::with_capacity(nv);
    for _ in 0..nv {
        values.push((r.str()?, r.str()?));
    }
    let numeric = r.f64s()?;
    let warm_from = if get_flag(&mut r, "parent")? {
        Some(r.u64()? as usize)
    } else {
        None
    };
    let wave = r.u64()? as usize;
    let converged = get_flag(&mut r, "converged")?;
    let iterations = r.u64()? as usize;
    let mut f = [0.0; 7];
    for v in &mut f {
        *v = r.f64()?;
    }
    let nl = r.len(8)?;
    let mut legs = Vec::with_capacity(nl);
    for _ in 0..nl {
        legs.push(get_leg(&mut r)?);
    }
    let error = get_opt_str(&mut r, "error")?;
    let warm = if get_flag(&mut r, "warm start")? {
        Some(get_guesses(&mut r)?)
    } else {
        None
    };
    r.end()?;
    Ok((
        Point {
            index,
            values,
            numeric,
            warm_from,
            wave,
            converged,
            iterations,
            propellant_lb: f[0],
            q_max_psf: f[1],
            alpha_min_deg: f[2],
            final_time_s: f[3],
            altitude_final_ft: f[4],
            mass_final_lb: f[5],
            wall_s: f[6],
            legs,
            error,
        },
        warm,
    ))
}

/// One task: point `i` of the sweep (the text of its file, named `file`, leg configs relative
/// to `dir`) solved in wave `wave`, warm-started from `parent`, the [`encode_point`] bytes of
/// point `from` (`None`, or a parent without solutions: cold, as the start point, a `[sweep]
/// cold` sweep and the child of a failed point are in the local run), returned as
/// [`encode_point`]'s bytes.
pub fn solve_point_task(
    text: &str,
    file: &str,
    dir: &Path,
    i: usize,
    wave: usize,
    from: Option<usize>,
    parent: Option<&[u8]>,
) -> Result<Vec<u8>, RemoteError> {
    let cfg = SweepConfig::parse(text, file, dir).map_err(super::StudyError::from)?;
    if i >= cfg.points.len() {
        return Err(RemoteError::Format {
            what: "sweep point",
            offset: 0,
            message: format!("point {i} of a sweep of {} points", cfg.points.len()),
        });
    }
    let warm = match parent {
        Some(b) => decode_point(b)?.1,
        None => None,
    };
    let from = from.filter(|_| warm.is_some());
    let (p, sol) = sweep::solve_point_at(&cfg, i, wave, from, warm.as_deref());
    Ok(encode_point(&p, sol.as_ref().map(|s| &s.guesses[..])))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point with every optional field set (and one without) survives the bytes bit for
    /// bit, NaN and infinities included, with its warm start; bytes of another version are
    /// refused.
    #[test]
    fn points_and_warm_starts_round_trip() {
        let leg = LegPoint {
            leg: 1,
            converged: true,
            iterations: 12,
            warm_failed_iterations: Some(50),
            propellant_lb: 12_345.678,
            q_max_psf: f64::NEG_INFINITY,
            alpha_min_deg: f64::NAN,
            final_time_s: 48.3,
            wall_s: 0.1,
            terminal: vec![("q".into(), -0.028), ("qdot".into(), 1e-300)],
            optimality: 9.6e-3,
            failure: Some("step control".into()),
            gamma_end_deg: 20.0,
            gamma_free_end_deg: Some(39.0),
        };
        let p = Point {
            index: 3,
            values: vec![("target.q_target_psf".into(), "1600".into())],
            numeric: vec![1600.0],
            warm_from: Some(2),
            wave: 1,
            converged: false,
            iterations: 62,
            propellant_lb: f64::NAN,
            q_max_psf: 1603.1,
            alpha_min_deg: -1.13,
            final_time_s: 1155.7,
            altitude_final_ft: 1.4e5,
            mass_final_lb: 1.7e5,
            wall_s: 0.6,
            legs: vec![
                leg.clone(),
                LegPoint {
                    warm_failed_iterations: None,
                    failure: None,
                    gamma_free_end_deg: None,
                    ..leg
                },
            ],
            error: Some("leg 2 not started".into()),
        };
        let g = Guess {
            controls: ControlHistory::from_nodes(2, 0.5, vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6]),
            switches: vec![1.5],
            params: vec![],
        };
        let b = encode_point(&p, Some(std::slice::from_ref(&g)));
        let (q, w) = decode_point(&b).unwrap();
        assert_eq!(format!("{q:?}"), format!("{p:?}"));
        assert_eq!(q.legs[0].alpha_min_deg.to_bits(), f64::NAN.to_bits());
        assert_eq!(w.unwrap(), vec![g.clone()]);
        let (_, none) = decode_point(&encode_point(&p, None)).unwrap();
        assert!(none.is_none());
        let (_, two) = decode_point(&encode_point(&p, Some(&[g.clone(), g]))).unwrap();
        assert_eq!(two.unwrap().len(), 2);
        let mut old = b.clone();
        old[..8].copy_from_slice(b"HSVPNT00");
        assert!(matches!(
            decode_point(&old).unwrap_err(),
            RemoteError::Version { .. }
        ));
        let e = decode_point(&b[..b.len() - 3]).unwrap_err().to_string();
        assert!(e.contains("sweep point"), "{e}");
    }
}
