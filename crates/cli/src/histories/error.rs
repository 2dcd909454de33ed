//! Typed errors of the history builder and the MCAP reader/writer.

use thiserror::Error;

/// Errors building a [`super::History`] or moving one through an MCAP file.
#[derive(Debug, Error)]
pub enum HistoryError {
    /// A series' value count does not match its names and sample count.
    #[error(
        "history: {what} has {got} values, expected {expected} ({rows} samples x {width} channels)"
    )]
    Shape {
        /// Which series (`states`, `controls`, ...).
        what: &'static str,
        /// Values present.
        got: usize,
        /// Values expected.
        expected: usize,
        /// Samples.
        rows: usize,
        /// Channels per sample.
        width: usize,
    },
    /// The problem's channel names do not match the solution's dimensions.
    #[error("history: {what}: {got} channel names given, the solution has {expected}")]
    Names {
        /// Which names (`state`, `control`, `constraint`, `derived`).
        what: &'static str,
        /// Names given.
        got: usize,
        /// Dimension of the solution.
        expected: usize,
    },
    /// A channel name is empty, repeated, or collides with a reserved field.
    #[error("history: channel name {name:?} is {problem}")]
    BadName {
        /// The offending name.
        name: String,
        /// What is wrong with it.
        problem: &'static str,
    },
    /// A sample time is not finite or is negative (it becomes an MCAP log_time in ns).
    #[error(
        "history: sample {index} has time {time_s} s; times must be finite and in [0, 1.8e10] s"
    )]
    Time {
        /// Sample index.
        index: usize,
        /// The time, s.
        time_s: f64,
    },
    /// A derived channel could not be evaluated.
    #[error("history: derived channels at t = {time_s} s: {message}")]
    Derived {
        /// Time of the sample, s.
        time_s: f64,
        /// What failed.
        message: String,
    },
    /// An I/O error on a named file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The MCAP container could not be written or parsed.
    #[error("{path}: MCAP: {source}")]
    Mcap {
        /// The file.
        path: String,
        /// The underlying error.
        source: mcap::McapError,
    },
    /// A message is not the JSON its schema describes.
    #[error("{path}: topic {topic}, message {index}: {problem}")]
    Message {
        /// The file.
        path: String,
        /// The topic.
        topic: String,
        /// Index of the message on its topic (0-based).
        index: usize,
        /// What is wrong.
        problem: String,
    },
    /// A required topic is absent.
    #[error("{path}: topic {topic} is missing; not an hsv history file (see docs/MCAP.md)")]
    MissingTopic {
        /// The file.
        path: String,
        /// The missing topic.
        topic: String,
    },
}

impl From<HistoryError> for crate::CliError {
    fn from(e: HistoryError) -> Self {
        crate::CliError::Invalid(e.to_string())
    }
}
