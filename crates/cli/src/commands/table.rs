//! `hsv table info FILE` and `hsv table eval FILE POINTS.csv`: inspect and
//! evaluate an N-D table file (CSV long form or TOML, see
//! crates/tables/README.md).

use crate::CliError;
use crate::output::fmt_f64;
use clap::{Subcommand, ValueEnum};
use hsv_tables::{
    Extrapolate, Scheme, Slopes, TableOptions, TableSet, curvature_jumps, face_derivative_jumps,
};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Interpolation scheme (command-line spelling of [`hsv_tables::Scheme`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum SchemeArg {
    /// The seed's dimension-reduction cubic Hermite (Draper 1991, V.A.2).
    Draper,
    /// Tensor-product cubic Hermite with cross derivatives (C1).
    #[default]
    Tensor,
    /// Multilinear.
    Linear,
}

/// Node-slope rule (command-line spelling of [`hsv_tables::Slopes`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum SlopesArg {
    /// Secant slopes, Eqs. V.1-V.2.
    #[default]
    Draper,
    /// Fritsch-Carlson monotone slopes.
    Monotone,
}

/// Out-of-range policy for every axis (command-line spelling of [`hsv_tables::Extrapolate`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum ExtrapolateArg {
    /// Evaluate at the nearest boundary.
    #[default]
    Clamp,
    /// Continue along the boundary tangent.
    Linear,
    /// Fail with an error naming the point, axis and range.
    Error,
}

/// `hsv table ...` subcommands.
#[derive(Debug, Subcommand)]
pub enum TableCommand {
    /// Print the axes (ranges, spacing), the value ranges and the grid
    /// intervals where the second difference jumps most.
    Info {
        /// Table file (.csv long form or .toml).
        file: PathBuf,
    },
    /// Evaluate the table at the points of a CSV file; prints CSV
    /// `<axes>,value,d_<axis>...` with one row per point, in input order.
    Eval {
        /// Table file (.csv long form or .toml).
        file: PathBuf,
        /// Points: a header naming the table's axes (any order), one point per row.
        points: PathBuf,
        /// Dependent variable to evaluate (default: the first in the file).
        #[arg(long)]
        var: Option<String>,
        /// Interpolation scheme.
        #[arg(long, value_enum, default_value_t)]
        scheme: SchemeArg,
        /// Node-slope rule.
        #[arg(long, value_enum, default_value_t)]
        slopes: SlopesArg,
        /// Out-of-range policy for every axis.
        #[arg(long, value_enum, default_value_t)]
        extrapolate: ExtrapolateArg,
    },
}

/// Run a `hsv table` subcommand, writing its result to `out`.
pub fn run(cmd: TableCommand, out: &mut impl Write) -> Result<(), CliError> {
    match cmd {
        TableCommand::Info { file } => info(&file, out),
        TableCommand::Eval {
            file,
            points,
            var,
            scheme,
            slopes,
            extrapolate,
        } => {
            let opts = TableOptions::scheme(match scheme {
                SchemeArg::Draper => Scheme::Draper,
                SchemeArg::Tensor => Scheme::TensorHermite,
                SchemeArg::Linear => Scheme::Linear,
            })
            .with_slopes(match slopes {
                SlopesArg::Draper => Slopes::Draper,
                SlopesArg::Monotone => Slopes::MonotoneFritschCarlson,
            })
            .with_extrapolate_all(match extrapolate {
                ExtrapolateArg::Clamp => Extrapolate::Clamp,
                ExtrapolateArg::Linear => Extrapolate::LinearExtrapolate,
                ExtrapolateArg::Error => Extrapolate::Error,
            });
            eval(&file, &points, var.as_deref(), opts, out)
        }
    }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> CliError + '_ {
    move |source| CliError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn stdout_err(source: std::io::Error) -> CliError {
    CliError::Io {
        path: "<stdout>".to_string(),
        source,
    }
}

fn info(file: &Path, out: &mut impl Write) -> Result<(), CliError> {
    let set = TableSet::load(file)?;
    let axes = set.axes();
    let shape: Vec<String> = axes.iter().map(|a| a.len().to_string()).collect();
    let npts: usize = axes.iter().map(|a| a.len()).product();
    let mut s = String::new();
    use std::fmt::Write as _;
    let _ = writeln!(s, "file: {}", file.display());
    let _ = writeln!(
        s,
        "grid: {} = {} points; {} axes; {} variable(s): {}",
        shape.join(" x "),
        npts,
        axes.len(),
        set.vars().len(),
        set.vars().join(", ")
    );
    for (k, a) in axes.iter().enumerate() {
        let p = a.points();
        let gaps: Vec<f64> = p.windows(2).map(|w| w[1] - w[0]).collect();
        let (hmin, hmax) = gaps.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &g| {
            (lo.min(g), hi.max(g))
        });
        let spacing = if a.is_uniform() {
            format!("uniform, step {}", fmt_f64(gaps[0]))
        } else {
            format!("non-uniform, steps {} to {}", fmt_f64(hmin), fmt_f64(hmax))
        };
        let _ = writeln!(
            s,
            "axis {k} `{}`: {} points in [{}, {}], {spacing}; points: {}",
            a.name(),
            a.len(),
            fmt_f64(a.lo()),
            fmt_f64(a.hi()),
            p.iter().map(|&x| fmt_f64(x)).collect::<Vec<_>>().join(" ")
        );
    }
    for v in set.vars() {
        let vals = set.values(v).unwrap_or(&[]);
        let (lo, hi) = vals
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
        let _ = writeln!(
            s,
            "variable `{v}`: values in [{}, {}]",
            fmt_f64(lo),
            fmt_f64(hi)
        );
    }
    for v in set.vars() {
        let vals = set.values(v).unwrap_or(&[]);
        let jumps = curvature_jumps(axes, vals, 5);
        if jumps.is_empty() {
            let _ = writeln!(
                s,
                "variable `{v}`: no axis has 4 or more points; no second-difference jumps"
            );
            continue;
        }
        let _ = writeln!(
            s,
            "variable `{v}`: largest second-difference jumps |D2[i+1] - D2[i]| (in units of the largest |D2| along that axis):"
        );
        for j in jumps {
            let a = &axes[j.axis];
            let others: Vec<String> = (0..axes.len())
                .filter(|&i| i != j.axis)
                .map(|i| format!("{}={}", axes[i].name(), fmt_f64(axes[i].points()[j.at[i]])))
                .collect();
            let at = if others.is_empty() {
                String::new()
            } else {
                format!(" at {}", others.join(", "))
            };
            let _ = writeln!(
                s,
                "  along `{}` in [{}, {}]{at}: {} ({:.3})",
                a.name(),
                fmt_f64(a.points()[j.interval]),
                fmt_f64(a.points()[j.interval + 1]),
                fmt_f64(j.jump),
                j.relative
            );
        }
        // The seed's scheme: how much its derivative jumps across cell faces
        // (sampled; skipped for large tables to keep `info` fast).
        let work = npts.saturating_mul(1 << axes.len().saturating_sub(1));
        if axes.len() > 1 && work <= 200_000 {
            let d = set.table(v, TableOptions::scheme(Scheme::Draper))?;
            let t = set.table(v, TableOptions::scheme(Scheme::TensorHermite))?;
            let jt = face_derivative_jumps(&t, 2);
            for fj in face_derivative_jumps(&d, 2) {
                if fj.axis + 1 == axes.len() {
                    continue;
                }
                let name = axes[fj.axis].name();
                let tensor = jt
                    .iter()
                    .find(|j| j.axis == fj.axis)
                    .map_or(0.0, |j| j.max_rel);
                let _ = writeln!(
                    s,
                    "  draper scheme: d/d{name} jumps by up to {} ({:.2}% of max |d/d{name}|) across `{name}` faces, at ({}); tensor scheme: {:.1e} of max",
                    fmt_f64(fj.max_abs),
                    100.0 * fj.max_rel,
                    fj.at
                        .iter()
                        .map(|&x| fmt_f64(x))
                        .collect::<Vec<_>>()
                        .join(", "),
                    tensor
                );
            }
        }
    }
    out.write_all(s.as_bytes()).map_err(stdout_err)
}

fn eval(
    file: &Path,
    points: &Path,
    var: Option<&str>,
    opts: TableOptions,
    out: &mut impl Write,
) -> Result<(), CliError> {
    let set = TableSet::load(file)?;
    let var = match var {
        Some(v) => v.to_string(),
        None => set.vars()[0].to_string(),
    };
    let table = set.table(&var, opts)?;
    let names = table.axis_names();
    let nd = names.len();
    let text = std::fs::read_to_string(points).map_err(io_err(points))?;
    let pname = points.display().to_string();
    let invalid = |line: usize, msg: String| CliError::Invalid(format!("{pname}:{line}: {msg}"));
    // Column of each table axis in the points file.
    let mut cols: Option<Vec<usize>> = None;
    let mut ncols = 0;
    let mut s = String::new();
    s.push_str(&names.join(","));
    s.push_str(",value");
    for n in &names {
        s.push_str(",d_");
        s.push_str(n);
    }
    s.push('\n');
    let mut x = vec![0.0; nd];
    let mut g = vec![0.0; nd];
    for (i, raw) in text.lines().enumerate() {
        let ln = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        match &cols {
            None => {
                for (c, f) in fields.iter().enumerate() {
                    if !names.contains(f) {
                        return Err(invalid(
                            ln,
                            format!(
                                "column {} `{f}` is not an axis of table `{var}` (axes: {})",
                                c + 1,
                                names.join(", ")
                            ),
                        ));
                    }
                    if fields[..c].contains(f) {
                        return Err(invalid(ln, format!("column `{f}` appears twice")));
                    }
                }
                let mut cs = Vec::with_capacity(nd);
                for n in &names {
                    match fields.iter().position(|f| f == n) {
                        Some(c) => cs.push(c),
                        None => {
                            return Err(invalid(
                                ln,
                                format!("header has no column for axis `{n}`"),
                            ));
                        }
                    }
                }
                ncols = fields.len();
                cols = Some(cs);
            }
            Some(cs) => {
                if fields.len() != ncols {
                    return Err(invalid(
                        ln,
                        format!("{} fields, the header has {ncols}", fields.len()),
                    ));
                }
                for (k, &c) in cs.iter().enumerate() {
                    x[k] = fields[c].parse::<f64>().map_err(|_| {
                        invalid(
                            ln,
                            format!(
                                "column {} (`{}`): `{}` is not a number",
                                c + 1,
                                names[k],
                                fields[c]
                            ),
                        )
                    })?;
                }
                let e = table
                    .eval_grad(&x, &mut g)
                    .map_err(|e| invalid(ln, e.to_string()))?;
                for &xk in &x {
                    s.push_str(&fmt_f64(xk));
                    s.push(',');
                }
                s.push_str(&fmt_f64(e.value));
                for &gk in &g {
                    s.push(',');
                    s.push_str(&fmt_f64(gk));
                }
                s.push('\n');
            }
        }
    }
    if cols.is_none() {
        return Err(CliError::Invalid(format!("{pname}: no header line")));
    }
    out.write_all(s.as_bytes()).map_err(stdout_err)
}
