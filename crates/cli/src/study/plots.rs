//! Study and sweep figures as PNG: histograms and scatter plots of a study's samples, and the
//! trade curve of a sweep (propellant and iterations against the first swept parameter).
//!
//! Drawn with the same font, tick labels, ranges and PNG encoder as `hsv plot`
//! ([`crate::commands::plot`]); every file is written atomically.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::SampleRecord;
use super::output::{OUTCOME_COLUMNS, outcome_values};
use super::sweep::{Point, SweepConfig};
use crate::CliError;
use crate::commands::plot::{FAMILY, encode_png, range, register_font, styled_chart};

/// Figure size \[px\].
pub const SIZE: (u32, u32) = (1000, 700);

/// A histogram of `values` (finite ones) in `bins` equal bins, with the nominal value, if
/// given, as a red vertical line.
pub fn histogram(
    values: &[f64],
    bins: usize,
    nominal: Option<f64>,
    title: &str,
    x_label: &str,
) -> Result<Vec<u8>, String> {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let bins = bins.max(1);
    let (lo, hi) = range(v.iter().copied().chain(nominal)).unwrap_or((0.0, 1.0));
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    for x in &v {
        let k = (((x - lo) / w) as usize).min(bins - 1);
        counts[k] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(0).max(1) as f64 * 1.08;
    render(|root| {
        let mut chart = styled_chart(
            root,
            title,
            22,
            70,
            ((lo, hi), (0.0, top)),
            (x_label, "samples"),
        )?;
        chart
            .draw_series(counts.iter().enumerate().map(|(k, &c)| {
                let x0 = lo + k as f64 * w;
                Rectangle::new(
                    [(x0, 0.0), (x0 + w, c as f64)],
                    RGBColor(70, 110, 200).filled(),
                )
            }))
            .map_err(|e| e.to_string())?;
        if let Some(x) = nominal.filter(|x| x.is_finite()) {
            chart
                .draw_series(LineSeries::new([(x, 0.0), (x, top)], RED.stroke_width(2)))
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    })
}

/// A scatter plot of `points`, `marked` points drawn larger in red (worst cases).
pub fn scatter(
    points: &[(f64, f64)],
    marked: &[(f64, f64)],
    title: &str,
    x_label: &str,
    y_label: &str,
) -> Result<Vec<u8>, String> {
    let fin = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let xr = range(points.iter().filter(fin).map(|p| p.0)).unwrap_or((0.0, 1.0));
    let yr = range(points.iter().filter(fin).map(|p| p.1)).unwrap_or((0.0, 1.0));
    render(|root| {
        let mut chart = styled_chart(root, title, 22, 90, (xr, yr), (x_label, y_label))?;
        chart
            .draw_series(
                points
                    .iter()
                    .filter(fin)
                    .map(|p| Circle::new(*p, 3, BLUE.mix(0.6).filled())),
            )
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(
                marked
                    .iter()
                    .filter(fin)
                    .map(|p| Circle::new(*p, 6, RED.filled())),
            )
            .map_err(|e| e.to_string())?;
        Ok(())
    })
}

/// One named line: `(legend, points)`.
pub type Series = (String, Vec<(f64, f64)>);

/// One panel: `(title, y label, lines)`.
pub type LinePanel = (String, String, Vec<Series>);

/// Stacked panels of lines with point markers, all against the same `x_label`.
pub fn line_panels(
    panels: &[LinePanel],
    x_label: &str,
    size: (u32, u32),
) -> Result<Vec<u8>, String> {
    const COLORS: [RGBColor; 6] = [
        RGBColor(40, 80, 200),
        RGBColor(200, 50, 40),
        RGBColor(30, 150, 60),
        RGBColor(160, 60, 170),
        RGBColor(220, 140, 20),
        RGBColor(60, 60, 60),
    ];
    render_sized(size, |root| {
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (area, (title, y_label, series)) in areas.iter().zip(panels) {
            let all = || series.iter().flat_map(|s| s.1.iter());
            let xr = range(all().map(|p| p.0)).unwrap_or((0.0, 1.0));
            let yr = range(all().map(|p| p.1)).unwrap_or((0.0, 1.0));
            let mut chart =
                styled_chart(area, title, 18, 90, (xr, yr), (x_label, y_label.as_str()))?;
            for (k, (name, pts)) in series.iter().enumerate() {
                let c = COLORS[k % COLORS.len()];
                let pts: Vec<(f64, f64)> = pts
                    .iter()
                    .copied()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .collect();
                let s = chart
                    .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                    .map_err(|e| e.to_string())?;
                if series.len() > 1 {
                    s.label(name.as_str()).legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                }
                chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, 4, c.filled())))
                    .map_err(|e| e.to_string())?;
            }
            if series.len() > 1 {
                chart
                    .configure_series_labels()
                    .label_font((FAMILY, 14))
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()
                    .map_err(|e| e.to_string())?;
            }
        }
        Ok(())
    })
}

type Root<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

fn render(draw: impl FnOnce(&Root) -> Result<(), String>) -> Result<Vec<u8>, String> {
    render_sized(SIZE, draw)
}

fn render_sized(
    size: (u32, u32),
    draw: impl FnOnce(&Root) -> Result<(), String>,
) -> Result<Vec<u8>, String> {
    register_font();
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    encode_png(&rgb, size)
}

fn write(dir: &Path, name: &str, bytes: Result<Vec<u8>, String>) -> Result<PathBuf, CliError> {
    let path = dir.join(name);
    let bytes = bytes.map_err(|e| CliError::Invalid(format!("plot {}: {e}", path.display())))?;
    crate::output::write_atomic(&path, &bytes).map_err(|source| CliError::Io {
        path: path.display().to_string(),
        source,
    })?;
    Ok(path)
}

fn column(records: &[SampleRecord], name: &str) -> Vec<f64> {
    let c = OUTCOME_COLUMNS.iter().position(|n| *n == name).unwrap_or(0);
    records
        .iter()
        .map(|r| {
            r.outcome
                .as_ref()
                .map_or(f64::NAN, |o| outcome_values(o)[c])
        })
        .collect()
}

/// The study figures of one mode's records, written into `dir`: histograms of the propellant,
/// the terminal miss and the largest Q (`hist_<column><suffix>.png`, the nominal as a red line)
/// and scatter plots of the propellant and the terminal miss against the largest Q
/// (`scatter_<y>_vs_<x><suffix>.png`, the samples `worst` in red). `mode` names the mode in
/// the titles (`suffix` "" for the open loop, `_closed_loop`, `_reoptimize`). Returns the
/// files written.
pub fn write_study_plots(
    dir: &Path,
    records: &[SampleRecord],
    nominal: &super::replay::Outcome,
    worst: &[u64],
    mode: &str,
    suffix: &str,
) -> Result<Vec<PathBuf>, CliError> {
    let nom = outcome_values(nominal);
    let nominal_of = |name: &str| {
        OUTCOME_COLUMNS
            .iter()
            .position(|n| *n == name)
            .map(|c| nom[c])
    };
    let n_ok = records.iter().filter(|r| r.outcome.is_ok()).count();
    let bins = ((n_ok as f64).sqrt().ceil() as usize).clamp(5, 60);
    let mut out = Vec::new();
    for (name, label) in [
        ("propellant_lb", "propellant (lb)"),
        ("miss_tol", "terminal miss (in tolerances)"),
        ("q_max_psf", "max Q (psf)"),
    ] {
        let v = column(records, name);
        let title = format!("{name}, {mode}: {n_ok} samples (red: nominal)");
        out.push(write(
            dir,
            &format!("hist_{name}{suffix}.png"),
            histogram(&v, bins, nominal_of(name), &title, label),
        )?);
    }
    let qmax = column(records, "q_max_psf");
    for (name, label) in [
        ("propellant_lb", "propellant (lb)"),
        ("miss_tol", "terminal miss (in tolerances)"),
    ] {
        let y = column(records, name);
        let pts: Vec<(f64, f64)> = qmax.iter().copied().zip(y.iter().copied()).collect();
        let marked: Vec<(f64, f64)> = records
            .iter()
            .zip(&pts)
            .filter(|(r, _)| worst.contains(&r.index))
            .map(|(_, p)| *p)
            .collect();
        out.push(write(
            dir,
            &format!("scatter_{name}_vs_q_max_psf{suffix}.png"),
            scatter(
                &pts,
                &marked,
                &format!("{name} vs max Q, {mode} (red: the worst cases by terminal miss)"),
                "max Q (psf)",
                label,
            ),
        )?);
    }
    Ok(out)
}

/// The sweep's trade curve `sweep-propellant.png`: propellant and iterations against the
/// first swept parameter (numeric), one line per combination of the others (the points not
/// converged to the tolerances drawn again as a second line). Returns the file,
/// or None when the first parameter is not numeric.
pub fn write_sweep_plot(
    dir: &Path,
    cfg: &SweepConfig,
    points: &[Point],
) -> Result<Option<PathBuf>, CliError> {
    if points.iter().all(|p| !p.numeric[0].is_finite()) {
        return Ok(None);
    }
    let field = &cfg.sweep.parameter[0].field;
    let mut groups: Vec<(String, Vec<&Point>)> = Vec::new();
    for p in points {
        let key: Vec<String> = p.values[1..]
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        let key = key.join(", ");
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push(p),
            None => groups.push((key, vec![p])),
        }
    }
    // per group: the points with a solution, and those of them not converged to the
    // tolerances (a second series, so that they are told apart)
    let series = |f: &dyn Fn(&Point) -> f64| -> Vec<Series> {
        let mut out = Vec::new();
        for (k, ps) in &groups {
            for (label, keep) in [
                (
                    "",
                    &(|p: &Point| p.error.is_none()) as &dyn Fn(&Point) -> bool,
                ),
                ("not converged", &|p: &Point| {
                    p.error.is_none() && !p.converged
                }),
            ] {
                let mut v: Vec<(f64, f64)> = ps
                    .iter()
                    .filter(|p| keep(p))
                    .map(|p| (p.numeric[0], f(p)))
                    .collect();
                v.sort_by(|a, b| a.0.total_cmp(&b.0));
                let name = match (k.is_empty(), label.is_empty()) {
                    (true, true) => "all points solved".to_string(),
                    (true, false) => label.to_string(),
                    (false, true) => k.clone(),
                    (false, false) => format!("{k} ({label})"),
                };
                if !v.is_empty() {
                    out.push((name, v));
                }
            }
        }
        out
    };
    let legs: Vec<String> = cfg.chain.iter().map(u32::to_string).collect();
    let panels = vec![
        (
            format!("propellant, legs {}, against {field}", legs.join("+")),
            "propellant (lb)".to_string(),
            series(&|p| p.propellant_lb),
        ),
        (
            "max Q on the legs".to_string(),
            "max Q (psf)".to_string(),
            series(&|p| p.q_max_psf),
        ),
        (
            "solver iterations (the start point cold, the others warm-started)".to_string(),
            "iterations".to_string(),
            series(&|p| p.iterations as f64),
        ),
    ];
    let bytes = line_panels(&panels, field, (SIZE.0, SIZE.1 * 3 / 2));
    write(dir, "sweep-propellant.png", bytes).map(Some)
}
