//! The crate's errors.

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A chain, a target or a setting that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A chain with a non-finite transform, axis or sign other than ±1.
    #[error("chain element {index}: {reason}")]
    Chain {
        /// Index of the element.
        index: usize,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A pose, reference or target that is not finite.
    #[error("{what} is not finite")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// A setting out of range.
    #[error("IK setting {field}: {reason}")]
    Config {
        /// The setting.
        field: &'static str,
        /// The accepted range.
        reason: &'static str,
    },
    /// More targets than the solver holds.
    #[error("{0} targets given, at most 2 (one per hand)")]
    TooManyTargets(usize),
}
