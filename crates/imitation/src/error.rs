//! The crate's one error type (STYLE.md §5).

use std::path::PathBuf;

use thiserror::Error;

use crate::ActionId;

/// Everything that can go wrong in this crate. Every variant names what was wrong and where:
/// the input and component, the setting, or the file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// The gesture database (HMM training, scoring, replay plans) refused something.
    #[error(transparent)]
    Hmm(#[from] hmm::HmmError),
    /// The selector (forward models, prior, state sequence) refused something.
    #[error(transparent)]
    Selector(#[from] bayes_selector::Error),
    /// A grid operation failed outside the selector (building a goal region).
    #[error(transparent)]
    Grid(#[from] sparse_histogram::Error),
    /// The inverse kinematics refused an adaptation's input (a non-finite pose or target).
    #[error(transparent)]
    Kinematics(#[from] kinematics::Error),
    /// A setting is outside its documented range.
    #[error("invalid setting {field}: {reason}")]
    InvalidConfig {
        /// The setting, as named in the builder.
        field: &'static str,
        /// Why it was refused.
        reason: String,
    },
    /// An input holds NaN or ±∞; it is refused before it reaches any model.
    #[error("{input}: component {index} is {value}, not a finite number")]
    NonFinite {
        /// Which input (e.g. `"teacher joints"`, `"robot object"`).
        input: &'static str,
        /// Index of the offending component.
        index: usize,
        /// The value found.
        value: f64,
    },
    /// An input holds a value of absurd magnitude (beyond [`hmm::MAX_ABS_VALUE`]): a unit or
    /// parsing bug upstream. Refused like a non-finite value, since squaring it overflows.
    #[error("{input}: component {index} is {value}, beyond ±{max}")]
    Absurd {
        /// Which input.
        input: &'static str,
        /// Index of the offending component.
        index: usize,
        /// The value found.
        value: f64,
        /// The largest magnitude accepted.
        max: f64,
    },
    /// A frame of the wrong length reached the segmenter.
    #[error("{input}: expected {expected} values, got {got}")]
    DimensionMismatch {
        /// Which input.
        input: &'static str,
        /// Values the configuration expects.
        expected: usize,
        /// Values supplied.
        got: usize,
    },
    /// An object state cannot be placed on one of the model's grids (out of a configured range
    /// or beyond what cell keys hold); refused before it reaches any model.
    #[error("{input} is not on the {grid} grid")]
    StateOffGrid {
        /// Which input.
        input: &'static str,
        /// `"condition"` or `"outcome"`.
        grid: &'static str,
        /// What the grid said.
        #[source]
        source: sparse_histogram::Error,
    },
    /// A goal capture without a state: no object observation from the teacher yet.
    #[error("cannot capture a goal: no object observation from the teacher yet")]
    NoGoalState,
    /// Selection was asked for before a goal was captured.
    #[error("no goal has been captured: nothing to imitate towards")]
    NoGoal,
    /// An action id the gesture database does not hold.
    #[error("unknown action {action}")]
    UnknownAction {
        /// The id.
        action: ActionId,
    },
    /// A goal id the model does not hold.
    #[error("unknown goal {goal}")]
    UnknownGoal {
        /// The id.
        goal: u32,
    },
    /// The model file does not exist.
    #[error("{path}: no such model file", path = path.display())]
    Missing {
        /// The file.
        path: PathBuf,
    },
    /// A file-system operation failed.
    #[error("{path}: {op} failed", path = path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What was being done (`"open"`, `"write"`, `"fsync"`, `"rename"` …).
        op: &'static str,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with the model header.
    #[error("{path}: not a hoapimit model file (first line {found:?})", path = path.display())]
    NotAModel {
        /// The file.
        path: PathBuf,
        /// The start of its first line (at most 80 characters).
        found: String,
    },
    /// The file is a model in a format version this build cannot read.
    #[error(
        "{path}: model format {found:?} is not supported (this build reads v1 to v{supported})",
        path = path.display()
    )]
    UnknownVersion {
        /// The file.
        path: PathBuf,
        /// The version field found.
        found: String,
        /// The version this build reads and writes.
        supported: u32,
    },
    /// The header line is cut off or its fields cannot be parsed.
    #[error("{path}: bad model header {header:?}: {reason}", path = path.display())]
    BadHeader {
        /// The file.
        path: PathBuf,
        /// The header as found (at most 80 characters).
        header: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The file ends inside its header line: it was cut off (or is empty).
    #[error(
        "{path}: truncated: the file ends after {found} bytes, inside its header",
        path = path.display()
    )]
    TruncatedHeader {
        /// The file.
        path: PathBuf,
        /// Bytes present.
        found: u64,
    },
    /// The body is shorter than the header says: the file was cut off.
    #[error(
        "{path}: truncated: the header promises {expected} body bytes, the file holds {found}",
        path = path.display()
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Body length from the header.
        expected: u64,
        /// Body bytes present.
        found: u64,
    },
    /// The body's checksum does not match the header: the file is corrupted.
    #[error(
        "{path}: corrupted: header crc32={expected:08x}, body crc32={found:08x}",
        path = path.display()
    )]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Checksum from the header.
        expected: u32,
        /// Checksum of the body.
        found: u32,
    },
    /// The body passed the checksum but is not a valid model (written by a broken build, or
    /// hand-edited with the checksum recomputed).
    #[error("{path}: malformed model body: {reason}", path = path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What the parser or the consistency check said.
        reason: String,
    },
    /// The model could not be serialised (a bug: every field is plain finite data).
    #[error("cannot serialise the model: {reason}")]
    Serialize {
        /// What serde_json said.
        reason: String,
    },
    /// A deserialised model breaks an invariant between its databases.
    #[error("inconsistent model: {what}")]
    Inconsistent {
        /// What does not fit.
        what: String,
    },
}

/// Result with this crate's [`Error`](enum@Error).
pub type Result<T> = std::result::Result<T, Error>;

/// Refuses NaN, ±∞ and absurd magnitudes, naming the input and the component.
pub(crate) fn check_finite(input: &'static str, values: &[f64]) -> Result<()> {
    for (index, &value) in values.iter().enumerate() {
        if !value.is_finite() {
            return Err(Error::NonFinite {
                input,
                index,
                value,
            });
        }
        if value.abs() > hmm::MAX_ABS_VALUE {
            return Err(Error::Absurd {
                input,
                index,
                value,
                max: hmm::MAX_ABS_VALUE,
            });
        }
    }
    Ok(())
}
