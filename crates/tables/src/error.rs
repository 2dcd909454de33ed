//! Typed errors of the table crate: loading (file, line, column, fault),
//! building (axis and value validation) and evaluation (out of range, bad
//! point). Every variant renders as one line.

use thiserror::Error;

/// Any error returned by `hsv_tables`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TableError {
    /// A table file (CSV long form or TOML) is malformed. `line` and
    /// `column` are 1-based; they are absent when the fault concerns the
    /// whole file (for example a missing grid point).
    #[error("{source_name}{}: {fault}", location(*line, *column))]
    Parse {
        /// File name (or the name given to `from_*_str`).
        source_name: String,
        /// 1-based line, when the fault is on one line.
        line: Option<usize>,
        /// 1-based column (CSV: field number; TOML: character column).
        column: Option<usize>,
        /// What is wrong.
        fault: ParseFault,
    },
    /// Axes or values handed to [`crate::Table::new`] or [`crate::Axis::new`] are invalid.
    #[error("table `{table}`: {fault}")]
    Build {
        /// Table (or axis) name.
        table: String,
        /// What is wrong.
        fault: BuildFault,
    },
    /// A coordinate lies outside its axis and that axis' policy is
    /// [`crate::Extrapolate::Error`].
    #[error(
        "table `{table}`: {axis} = {value} is outside the table range [{lo}, {hi}] (policy: error)"
    )]
    OutOfRange {
        /// Table name.
        table: String,
        /// Axis name.
        axis: String,
        /// The offending coordinate.
        value: f64,
        /// Lowest grid value of the axis.
        lo: f64,
        /// Highest grid value of the axis.
        hi: f64,
    },
    /// A coordinate is NaN.
    #[error("table `{table}`: coordinate `{axis}` is NaN")]
    NanCoordinate {
        /// Table name.
        table: String,
        /// Axis name.
        axis: String,
    },
    /// The point or an output buffer has the wrong length.
    #[error("table `{table}`: {what} has {got} entries, expected {expected}")]
    Length {
        /// Table name.
        table: String,
        /// Which argument (`point`, `gradient buffer`, ...).
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// An error at one point of a batch evaluation (0-based index).
    #[error("point {index}: {source}")]
    AtPoint {
        /// Index of the point in the batch.
        index: usize,
        /// The error at that point.
        source: Box<TableError>,
    },
    /// A variable name asked of a [`crate::TableSet`] is not in it.
    #[error("{source_name}: no variable `{var}`; the file has: {available}")]
    UnknownVariable {
        /// File name.
        source_name: String,
        /// Name asked for.
        var: String,
        /// Comma-separated names that exist.
        available: String,
    },
    /// A file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// Path of the file.
        path: String,
        /// The I/O error's message.
        message: String,
    },
}

fn location(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(":{l}:{c}"),
        (Some(l), None) => format!(":{l}"),
        _ => String::new(),
    }
}

/// What is wrong in a table file.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParseFault {
    /// The CSV has no `# axes: NAME, NAME, ...` comment line.
    #[error("no `# axes: NAME, NAME, ...` comment line naming the axis columns")]
    MissingAxesLine,
    /// More than one `# axes:` line.
    #[error("second `# axes:` line (the first is on line {first_line})")]
    DuplicateAxesLine {
        /// Line of the first `# axes:` comment.
        first_line: usize,
    },
    /// The `# axes:` line names no axis, or an empty name.
    #[error("empty axis name in `# axes:` line")]
    EmptyAxisName,
    /// Number of axes is not in 1..=6.
    #[error("{count} axes; a table has 1 to {max} axes")]
    AxisCount {
        /// Axes found.
        count: usize,
        /// The maximum, [`crate::MAX_DIMS`].
        max: usize,
    },
    /// The file has no header line (only comments or nothing).
    #[error("no header line")]
    MissingHeader,
    /// A header column name is empty.
    #[error("empty column name in header")]
    EmptyColumnName,
    /// A column name appears twice (header, axis list or TOML keys).
    #[error("column `{name}` appears twice")]
    DuplicateColumn {
        /// The repeated name.
        name: String,
    },
    /// An axis named in `# axes:` is not a header column.
    #[error("axis `{axis}` named in `# axes:` is not a header column")]
    AxisNotInHeader {
        /// The axis name.
        axis: String,
    },
    /// Every column is an axis: there is no dependent variable.
    #[error("no dependent-variable column (every column is an axis)")]
    NoVariables,
    /// A data row has the wrong number of fields.
    #[error("{got} fields, the header has {expected}")]
    FieldCount {
        /// Fields in the header.
        expected: usize,
        /// Fields on this line.
        got: usize,
    },
    /// A field is not a number.
    #[error("column `{column}`: `{text}` is not a number")]
    NotANumber {
        /// Column name.
        column: String,
        /// The text found (truncated to 40 characters).
        text: String,
    },
    /// A value is NaN or infinite.
    #[error("column `{column}`: value {value} is not finite")]
    NonFinite {
        /// Column name.
        column: String,
        /// The value.
        value: f64,
    },
    /// An axis has fewer than two distinct values.
    #[error("axis `{axis}` has {count} distinct value(s); at least 2 are needed")]
    TooFewPoints {
        /// Axis name.
        axis: String,
        /// Distinct values found.
        count: usize,
    },
    /// Axis values (TOML form) do not strictly increase.
    #[error(
        "axis `{axis}`: value {value} at index {index} does not exceed the previous value {prev}"
    )]
    NonIncreasing {
        /// Axis name.
        axis: String,
        /// 0-based index of the offending value.
        index: usize,
        /// The previous value.
        prev: f64,
        /// The offending value.
        value: f64,
    },
    /// A grid point appears twice (CSV long form).
    #[error("grid point ({point}) appears again; first on line {first_line}")]
    DuplicatePoint {
        /// The point, `name=value, ...`.
        point: String,
        /// Line of the first occurrence.
        first_line: usize,
    },
    /// A grid point is missing (CSV long form).
    #[error("grid point ({point}) is missing from the {shape} grid")]
    MissingPoint {
        /// The point, `name=value, ...`.
        point: String,
        /// Grid shape, e.g. `11 x 9`.
        shape: String,
    },
    /// A TOML values array has the wrong length.
    #[error("variable `{var}` has {got} values, the {shape} grid needs {expected}")]
    ValueCount {
        /// Variable name.
        var: String,
        /// Values needed.
        expected: usize,
        /// Values given.
        got: usize,
        /// Grid shape.
        shape: String,
    },
    /// The TOML is not valid TOML or not of the table form.
    #[error("{message}")]
    Toml {
        /// The TOML parser's message (first line).
        message: String,
    },
    /// The file extension is neither `.csv` nor `.toml`.
    #[error("unknown table file type; expected a `.csv` or `.toml` file")]
    UnknownFormat,
}

/// What is wrong with axes or values given to [`crate::Table::new`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BuildFault {
    /// Number of axes is not in 1..=6.
    #[error("{count} axes; a table has 1 to {max} axes")]
    AxisCount {
        /// Axes given.
        count: usize,
        /// The maximum, [`crate::MAX_DIMS`].
        max: usize,
    },
    /// An axis has fewer than 2 points.
    #[error("axis `{axis}` has {count} point(s); at least 2 are needed")]
    TooFewPoints {
        /// Axis name.
        axis: String,
        /// Points given.
        count: usize,
    },
    /// Axis values are not strictly increasing (or repeat).
    #[error(
        "axis `{axis}`: value {value} at index {index} does not exceed the previous value {prev}"
    )]
    NonIncreasing {
        /// Axis name.
        axis: String,
        /// 0-based index.
        index: usize,
        /// Previous value.
        prev: f64,
        /// Offending value.
        value: f64,
    },
    /// An axis value or a table value is NaN or infinite.
    #[error("{what} at index {index} is {value}, must be finite")]
    NonFinite {
        /// `axis `name`` or `values`.
        what: String,
        /// 0-based index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// `values.len()` differs from the product of the axis lengths.
    #[error("{got} values given, the grid has {expected} points")]
    ValueCount {
        /// Grid points.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// Two axes have the same name.
    #[error("axis name `{name}` is used twice")]
    DuplicateAxisName {
        /// The name.
        name: String,
    },
    /// A [`crate::MultiTable`] was asked for with no variable.
    #[error("no dependent variable given; a multi-variable table needs at least 1")]
    NoVariables,
    /// Two variables of a [`crate::MultiTable`] have the same name.
    #[error("variable name `{name}` is used twice")]
    DuplicateVariable {
        /// The name.
        name: String,
    },
    /// A table given to [`crate::MultiTable::from_tables`] is not on the
    /// first table's grid (axis names and points) or not built with its options.
    #[error(
        "table `{var}` differs from `{first}` in its {what}; a multi-variable table needs one grid and one set of options"
    )]
    NotShared {
        /// The first table's name.
        first: String,
        /// The differing table's name.
        var: String,
        /// `axes` or `options`.
        what: &'static str,
    },
}
