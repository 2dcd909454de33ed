//! The CSV long form: `#` comment lines (one of them `# axes: NAME, ...`),
//! a header, then one row per grid point in any order.

use crate::MAX_DIMS;
use crate::axis::Axis;
use crate::error::{ParseFault, TableError};
use crate::set::TableSet;

fn perr(src: &str, line: Option<usize>, column: Option<usize>, fault: ParseFault) -> TableError {
    TableError::Parse {
        source_name: src.to_string(),
        line,
        column,
        fault,
    }
}

fn truncate(s: &str) -> String {
    s.chars().take(40).collect()
}

/// Parse the CSV long form.
pub(crate) fn parse(text: &str, src: &str) -> Result<TableSet, TableError> {
    let mut comments = Vec::new();
    let mut axes_line: Option<(usize, Vec<String>)> = None;
    let mut header: Option<(usize, Vec<String>)> = None;
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (ln0, raw) in text.split('\n').enumerate() {
        let ln = ln0 + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        let trimmed = line.trim();
        if trimmed.is_empty() {
            continue;
        }
        if let Some(c) = trimmed.strip_prefix('#') {
            let body = c.trim();
            let lower = body.to_ascii_lowercase();
            if lower.starts_with("axes:") {
                if let Some((first, _)) = &axes_line {
                    return Err(perr(
                        src,
                        Some(ln),
                        None,
                        ParseFault::DuplicateAxesLine { first_line: *first },
                    ));
                }
                let names: Vec<String> =
                    body[5..].split(',').map(|s| s.trim().to_string()).collect();
                if names.iter().any(String::is_empty) {
                    return Err(perr(src, Some(ln), None, ParseFault::EmptyAxisName));
                }
                if names.len() > MAX_DIMS {
                    return Err(perr(
                        src,
                        Some(ln),
                        None,
                        ParseFault::AxisCount {
                            count: names.len(),
                            max: MAX_DIMS,
                        },
                    ));
                }
                for (i, n) in names.iter().enumerate() {
                    if names[..i].contains(n) {
                        return Err(perr(
                            src,
                            Some(ln),
                            None,
                            ParseFault::DuplicateColumn { name: n.clone() },
                        ));
                    }
                }
                axes_line = Some((ln, names));
            }
            comments.push(body.to_string());
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        match &header {
            None => {
                let names: Vec<String> = fields.iter().map(|s| s.to_string()).collect();
                for (i, n) in names.iter().enumerate() {
                    if n.is_empty() {
                        return Err(perr(
                            src,
                            Some(ln),
                            Some(i + 1),
                            ParseFault::EmptyColumnName,
                        ));
                    }
                    if names[..i].contains(n) {
                        return Err(perr(
                            src,
                            Some(ln),
                            Some(i + 1),
                            ParseFault::DuplicateColumn { name: n.clone() },
                        ));
                    }
                }
                header = Some((ln, names));
            }
            Some((_, names)) => {
                if fields.len() != names.len() {
                    return Err(perr(
                        src,
                        Some(ln),
                        None,
                        ParseFault::FieldCount {
                            expected: names.len(),
                            got: fields.len(),
                        },
                    ));
                }
                let mut vals = Vec::with_capacity(fields.len());
                for (i, f) in fields.iter().enumerate() {
                    let v: f64 = f.parse().map_err(|_| {
                        perr(
                            src,
                            Some(ln),
                            Some(i + 1),
                            ParseFault::NotANumber {
                                column: names[i].clone(),
                                text: truncate(f),
                            },
                        )
                    })?;
                    if !v.is_finite() {
                        return Err(perr(
                            src,
                            Some(ln),
                            Some(i + 1),
                            ParseFault::NonFinite {
                                column: names[i].clone(),
                                value: v,
                            },
                        ));
                    }
                    vals.push(v);
                }
                rows.push((ln, vals));
            }
        }
    }
    let (axes_ln, axis_names) =
        axes_line.ok_or_else(|| perr(src, None, None, ParseFault::MissingAxesLine))?;
    if axis_names.is_empty() {
        return Err(perr(
            src,
            Some(axes_ln),
            None,
            ParseFault::AxisCount {
                count: 0,
                max: MAX_DIMS,
            },
        ));
    }
    let (header_ln, names) =
        header.ok_or_else(|| perr(src, None, None, ParseFault::MissingHeader))?;
    let mut axis_cols = Vec::with_capacity(axis_names.len());
    for a in &axis_names {
        match names.iter().position(|n| n == a) {
            Some(c) => axis_cols.push(c),
            None => {
                return Err(perr(
                    src,
                    Some(header_ln),
                    None,
                    ParseFault::AxisNotInHeader { axis: a.clone() },
                ));
            }
        }
    }
    let var_cols: Vec<usize> = (0..names.len())
        .filter(|c| !axis_cols.contains(c))
        .collect();
    if var_cols.is_empty() {
        return Err(perr(src, Some(header_ln), None, ParseFault::NoVariables));
    }
    // Distinct sorted values of every axis.
    let mut axis_vals: Vec<Vec<f64>> = Vec::with_capacity(axis_cols.len());
    for (k, &c) in axis_cols.iter().enumerate() {
        let mut v: Vec<f64> = rows.iter().map(|(_, r)| r[c]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        if v.len() < 2 {
            return Err(perr(
                src,
                None,
                Some(c + 1),
                ParseFault::TooFewPoints {
                    axis: axis_names[k].clone(),
                    count: v.len(),
                },
            ));
        }
        axis_vals.push(v);
    }
    let nd = axis_cols.len();
    let point_str = |idx: &[usize]| -> String {
        (0..nd)
            .map(|k| format!("{}={}", axis_names[k], axis_vals[k][idx[k]]))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let shape = axis_vals
        .iter()
        .map(|v| v.len().to_string())
        .collect::<Vec<_>>()
        .join(" x ");
    // Index tuple of every row, sorted to find duplicates and gaps.
    let mut keyed: Vec<([usize; MAX_DIMS], usize, usize)> = rows
        .iter()
        .enumerate()
        .map(|(r, (ln, vals))| {
            let mut idx = [0usize; MAX_DIMS];
            for k in 0..nd {
                // The value is in the list by construction.
                idx[k] = axis_vals[k].partition_point(|&a| a < vals[axis_cols[k]]);
            }
            (idx, *ln, r)
        })
        .collect();
    keyed.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
    for w in keyed.windows(2) {
        if w[0].0 == w[1].0 {
            return Err(perr(
                src,
                Some(w[1].1),
                None,
                ParseFault::DuplicatePoint {
                    point: point_str(&w[0].0[..nd]),
                    first_line: w[0].1,
                },
            ));
        }
    }
    let total = axis_vals
        .iter()
        .try_fold(1usize, |acc, v| acc.checked_mul(v.len()));
    if total != Some(keyed.len()) {
        // Fewer rows than grid points: walk the grid in order to the first gap.
        let mut idx = [0usize; MAX_DIMS];
        for (have, _, _) in &keyed {
            if have[..nd] != idx[..nd] {
                break;
            }
            // increment idx lexicographically (last axis fastest)
            let mut k = nd;
            while k > 0 {
                k -= 1;
                idx[k] += 1;
                if idx[k] < axis_vals[k].len() {
                    break;
                }
                idx[k] = 0;
            }
        }
        return Err(perr(
            src,
            None,
            None,
            ParseFault::MissingPoint {
                point: point_str(&idx[..nd]),
                shape,
            },
        ));
    }
    let mut vars: Vec<(String, Vec<f64>)> = var_cols
        .iter()
        .map(|&c| (names[c].clone(), Vec::with_capacity(keyed.len())))
        .collect();
    // keyed is in row-major order now.
    for (_, _, r) in &keyed {
        for (j, &c) in var_cols.iter().enumerate() {
            vars[j].1.push(rows[*r].1[c]);
        }
    }
    let mut axes = Vec::with_capacity(nd);
    for (k, v) in axis_vals.into_iter().enumerate() {
        axes.push(Axis::new(&axis_names[k], v).map_err(|e| {
            perr(
                src,
                None,
                None,
                ParseFault::Toml {
                    message: e.to_string(),
                },
            )
        })?);
    }
    Ok(TableSet {
        source: src.to_string(),
        axes,
        vars,
        comments,
    })
}
