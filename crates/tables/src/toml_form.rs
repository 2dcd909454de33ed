//! The TOML form: `[[axis]]` entries (`name`, strictly increasing `values`)
//! in table order, and a `[vars]` table of row-major value arrays.

use crate::MAX_DIMS;
use crate::axis::Axis;
use crate::error::{ParseFault, TableError};
use crate::set::TableSet;
use serde::Deserialize;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    axis: Spanned<Vec<FileAxis>>,
    vars: Spanned<std::collections::BTreeMap<String, Spanned<Vec<Spanned<toml::Value>>>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileAxis {
    name: Spanned<String>,
    values: Spanned<Vec<Spanned<f64>>>,
}

/// 1-based (line, column) of byte offset `pos` in `text`.
fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let pos = pos.min(text.len());
    let mut p = pos;
    while !text.is_char_boundary(p) {
        p -= 1;
    }
    let before = &text[..p];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Parse the TOML form.
pub(crate) fn parse(text: &str, src: &str) -> Result<TableSet, TableError> {
    let at = |pos: usize, fault: ParseFault| {
        let (l, c) = line_col(text, pos);
        TableError::Parse {
            source_name: src.to_string(),
            line: Some(l),
            column: Some(c),
            fault,
        }
    };
    let file: File = toml::from_str(text).map_err(|e| {
        let message = e
            .message()
            .lines()
            .next()
            .unwrap_or("invalid TOML")
            .to_string();
        let fault = ParseFault::Toml { message };
        match e.span() {
            Some(s) => at(s.start, fault),
            None => TableError::Parse {
                source_name: src.to_string(),
                line: None,
                column: None,
                fault,
            },
        }
    })?;
    let axis_span = file.axis.span();
    let faxes = file.axis.into_inner();
    if faxes.is_empty() || faxes.len() > MAX_DIMS {
        return Err(at(
            axis_span.start,
            ParseFault::AxisCount {
                count: faxes.len(),
                max: MAX_DIMS,
            },
        ));
    }
    let mut axes = Vec::with_capacity(faxes.len());
    let mut names: Vec<String> = Vec::new();
    for fa in faxes {
        let name = fa.name.get_ref().clone();
        if name.is_empty() {
            return Err(at(fa.name.span().start, ParseFault::EmptyAxisName));
        }
        if names.contains(&name) {
            return Err(at(
                fa.name.span().start,
                ParseFault::DuplicateColumn { name },
            ));
        }
        let vspan = fa.values.span();
        let vals = fa.values.into_inner();
        if vals.len() < 2 {
            return Err(at(
                vspan.start,
                ParseFault::TooFewPoints {
                    axis: name,
                    count: vals.len(),
                },
            ));
        }
        for (i, v) in vals.iter().enumerate() {
            let x = *v.get_ref();
            if !x.is_finite() {
                return Err(at(
                    v.span().start,
                    ParseFault::NonFinite {
                        column: name.clone(),
                        value: x,
                    },
                ));
            }
            if i > 0 && x <= *vals[i - 1].get_ref() {
                return Err(at(
                    v.span().start,
                    ParseFault::NonIncreasing {
                        axis: name.clone(),
                        index: i,
                        prev: *vals[i - 1].get_ref(),
                        value: x,
                    },
                ));
            }
        }
        let pts: Vec<f64> = vals.iter().map(|v| *v.get_ref()).collect();
        let axis = Axis::new(&name, pts).map_err(|e| {
            at(
                vspan.start,
                ParseFault::Toml {
                    message: e.to_string(),
                },
            )
        })?;
        names.push(name);
        axes.push(axis);
    }
    let total = axes
        .iter()
        .try_fold(1usize, |acc, a| acc.checked_mul(a.len()));
    let shape = axes
        .iter()
        .map(|a| a.len().to_string())
        .collect::<Vec<_>>()
        .join(" x ");
    let vars_span = file.vars.span();
    let vars_map = file.vars.into_inner();
    if vars_map.is_empty() {
        return Err(at(vars_span.start, ParseFault::NoVariables));
    }
    let mut vars = Vec::new();
    for (name, arr) in vars_map {
        if names.contains(&name) {
            return Err(at(arr.span().start, ParseFault::DuplicateColumn { name }));
        }
        let aspan = arr.span();
        let items = arr.into_inner();
        if Some(items.len()) != total {
            return Err(at(
                aspan.start,
                ParseFault::ValueCount {
                    var: name,
                    expected: total.unwrap_or(usize::MAX),
                    got: items.len(),
                    shape,
                },
            ));
        }
        let mut vals = Vec::with_capacity(items.len());
        for it in items {
            let x = match it.get_ref() {
                toml::Value::Float(f) => *f,
                toml::Value::Integer(i) => *i as f64,
                other => {
                    return Err(at(
                        it.span().start,
                        ParseFault::NotANumber {
                            column: name.clone(),
                            text: other.to_string().chars().take(40).collect(),
                        },
                    ));
                }
            };
            if !x.is_finite() {
                return Err(at(
                    it.span().start,
                    ParseFault::NonFinite {
                        column: name.clone(),
                        value: x,
                    },
                ));
            }
            vals.push(x);
        }
        vars.push((name, vals));
    }
    let comments = text
        .lines()
        .filter_map(|l| l.trim().strip_prefix('#').map(|c| c.trim().to_string()))
        .collect();
    Ok(TableSet {
        source: src.to_string(),
        axes,
        vars,
        comments,
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn line_col_counts_from_one() {
        assert_eq!(super::line_col("ab\ncd", 4), (2, 2));
        assert_eq!(super::line_col("", 0), (1, 1));
    }
}
