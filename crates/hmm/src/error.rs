//! The one error type of the crate.

/// Everything that can go wrong in this crate. Every variant names what was wrong and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HmmError {
    /// A sequence has no frames.
    #[error("sequence {sequence} is empty")]
    EmptySequence {
        /// Index of the offending sequence in the input.
        sequence: usize,
    },
    /// A sequence has fewer frames than the configured minimum.
    #[error("sequence {sequence} has {len} frames, fewer than the minimum of {min}")]
    SequenceTooShort {
        /// Index of the offending sequence in the input.
        sequence: usize,
        /// Its length in frames.
        len: usize,
        /// The configured minimum.
        min: usize,
    },
    /// Observation dimension does not match the model or the other sequences.
    #[error("dimension mismatch: expected {expected}, got {got}")]
    DimensionMismatch {
        /// Dimension the model or the first sequence has.
        expected: usize,
        /// Dimension that was supplied.
        got: usize,
    },
    /// A frame holds NaN, ±Inf, or a value beyond [`crate::MAX_ABS_VALUE`].
    #[error("frame {frame}, dimension {dim} holds a non-finite or absurd value ({value})")]
    NonFiniteValue {
        /// Frame index inside its sequence.
        frame: usize,
        /// Dimension index inside the frame.
        dim: usize,
        /// The value found.
        value: f64,
    },
    /// No sequences were supplied where at least one is needed.
    #[error("no training sequences")]
    NoSequences,
    /// A hyper-parameter is outside its range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// The parameter's name as in the builder.
        name: &'static str,
        /// Why it was rejected.
        reason: String,
    },
    /// A covariance matrix is not symmetric positive definite and cannot be repaired.
    #[error("covariance of state {state} is not positive definite (pivot {pivot} = {value})")]
    NotPositiveDefinite {
        /// The HMM state.
        state: usize,
        /// The Cholesky pivot that failed.
        pivot: usize,
        /// The value of that pivot.
        value: f64,
    },
    /// Model parameters handed in (or loaded) are inconsistent.
    #[error("invalid model: {reason}")]
    InvalidModel {
        /// What is inconsistent.
        reason: String,
    },
    /// An action id that the database does not hold.
    #[error("unknown action {0}")]
    UnknownAction(vocabulary::ActionId),
    /// Every model gave a log-likelihood of −∞ (the sequence is impossible under all of them).
    #[error("sequence is impossible under every model")]
    Impossible,
    /// A malformed line in a CSV dataset.
    #[error("line {line}: {reason}")]
    Csv {
        /// 1-based line number.
        line: usize,
        /// What is wrong on it.
        reason: String,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, HmmError>;
