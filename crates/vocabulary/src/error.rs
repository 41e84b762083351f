//! Errors of the vocabulary's constructors.

use crate::dof::Dof;

/// Result with this crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A value that cannot be a limit, an origin or an observation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A DOF's limits are not a finite interval `lower <= upper`.
    #[error("joint limits of DOF {} ({}): [{lower}, {upper}] is not a finite interval", dof.index(), dof.name())]
    Limits {
        /// The DOF.
        dof: Dof,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// An origin or an observation with a value that is not finite, or a scale that is not
    /// positive.
    #[error("{what}: {reason}")]
    Invalid {
        /// What was being built (`"origin"`, `"object observation"`).
        what: &'static str,
        /// Which value is wrong.
        reason: String,
    },
}

/// A joint angle that is NaN or infinite (such a target is refused, never clamped into
/// something sendable).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("DOF {} ({}): value {value} is not finite", dof.index(), dof.name())]
pub struct NonFinite {
    /// The first DOF whose angle is not finite.
    pub dof: Dof,
    /// Its value.
    pub value: f64,
}
