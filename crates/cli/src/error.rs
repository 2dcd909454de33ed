//! The application layer's error type. Every variant renders as one line
//! that names the file, field or argument at fault.

use thiserror::Error;

/// Errors returned by the `hsv` commands.
#[derive(Debug, Error)]
pub enum CliError {
    /// A table could not be loaded or evaluated.
    #[error(transparent)]
    Table(#[from] hsv_tables::TableError),
    /// An I/O error on a named file.
    #[error("{path}: {source}")]
    Io {
        /// The file involved.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A command-line argument or input file is invalid.
    #[error("{0}")]
    Invalid(String),
}
