//! Typed errors of the vehicle loader. Every message names the vehicle file, the
//! field (dotted TOML path) and, where one applies, the allowed range or values.

use hsv_tables::TableError;
use thiserror::Error;

/// Any error from [`crate::vehicle::Vehicle::load`] and friends.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum VehicleError {
    /// A file could not be read.
    #[error("{file}: cannot read file: {message}")]
    Io {
        /// Path of the file.
        file: String,
        /// The operating system's message.
        message: String,
    },
    /// `vehicle.toml` is not valid TOML or does not fit the schema (unknown field,
    /// missing field, wrong type). The message of the TOML parser names the field
    /// and the line.
    #[error("{file}: {message}")]
    Schema {
        /// Path of the vehicle file.
        file: String,
        /// The parser's message, on one line.
        message: String,
    },
    /// A numeric parameter lies outside its allowed range.
    #[error("{file}: field `{field}` = {value} is outside the allowed range {}", range_text(*min, *max, *min_exclusive))]
    OutOfRange {
        /// Path of the vehicle file.
        file: String,
        /// Dotted field name, e.g. `rocket.isp_s`.
        field: String,
        /// The value found.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound (inclusive).
        max: f64,
        /// Whether the lower bound itself is excluded.
        min_exclusive: bool,
    },
    /// A parameter is not one of the allowed words, or two parameters contradict each other.
    #[error("{file}: field `{field}`: {message}")]
    Invalid {
        /// Path of the vehicle file.
        file: String,
        /// Dotted field name.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A table file named by the vehicle file failed to load.
    #[error("{file}: field `{field}` (table file `{table_file}`): {source}")]
    Table {
        /// Path of the vehicle file.
        file: String,
        /// Dotted field naming the table file, e.g. `aero.basic.file`.
        field: String,
        /// Path of the table file.
        table_file: String,
        /// The table crate's error (names line and column).
        source: Box<TableError>,
    },
    /// A table file lacks a variable the vehicle model needs.
    #[error(
        "{file}: field `{field}` (table file `{table_file}`): missing variable `{var}`; the file has: {available}"
    )]
    MissingVariable {
        /// Path of the vehicle file.
        file: String,
        /// Dotted field naming the table file.
        field: String,
        /// Path of the table file.
        table_file: String,
        /// The variable needed.
        var: String,
        /// Comma-separated variables present.
        available: Box<str>,
    },
    /// A table file's axes are not the ones the model needs (names and order).
    #[error(
        "{file}: field `{field}` (table file `{table_file}`): axes are ({found}), expected ({expected})"
    )]
    AxisMismatch {
        /// Path of the vehicle file.
        file: String,
        /// Dotted field naming the table file.
        field: String,
        /// Path of the table file.
        table_file: String,
        /// Axes found, comma-separated.
        found: Box<str>,
        /// Axes expected, comma-separated (`|` separates accepted alternatives).
        expected: Box<str>,
    },
}

fn range_text(min: f64, max: f64, min_exclusive: bool) -> String {
    format!("{}{min}, {max}]", if min_exclusive { "(" } else { "[" })
}
