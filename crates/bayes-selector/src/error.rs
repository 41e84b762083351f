//! The crate's one error type (STYLE.md §5).

use thiserror::Error;

use crate::ActionId;

/// Everything that can go wrong in this crate.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// A grid, histogram or kernel operation failed (bad state vector, NaN, wrong grid…).
    #[error(transparent)]
    Histogram(#[from] sparse_histogram::Error),
    /// A hyper-parameter is out of its documented range.
    #[error("invalid selector setting {field}: {reason}")]
    InvalidConfig {
        /// The setting.
        field: &'static str,
        /// Why it was refused.
        reason: String,
    },
    /// The condition and outcome grids do not have the same number of dimensions.
    #[error("condition grid has {condition} dimensions, outcome grid {outcome}")]
    GridMismatch {
        /// Dimensions of the condition grid.
        condition: usize,
        /// Dimensions of the outcome grid.
        outcome: usize,
    },
    /// The goal's region or tolerance kernel is not on the outcome grid.
    #[error(
        "the goal is not on the selector's outcome grid ({goal_dims}-D goal, {grid_dims}-D grid)"
    )]
    GoalGridMismatch {
        /// Dimensions of the goal's region.
        goal_dims: usize,
        /// Dimensions of the outcome grid.
        grid_dims: usize,
    },
    /// An action id the selector has never been told about.
    #[error("unknown action id {action}")]
    UnknownAction {
        /// The id.
        action: ActionId,
    },
    /// Selection was asked for before any action exists.
    #[error("no action is known yet: nothing to select from")]
    NoActions,
    /// Every known action was skipped by [`UnseenPolicy::Skip`](crate::UnseenPolicy::Skip).
    #[error("no eligible action: all {skipped} known actions have no forward-model data here")]
    NoEligibleAction {
        /// How many actions were skipped.
        skipped: usize,
    },
    /// A posterior-sampling uniform outside [0, 1).
    #[error("uniform draw {u} is not in [0, 1)")]
    InvalidUniform {
        /// The value supplied.
        u: f64,
    },
    /// Deserialised data broke an invariant.
    #[error("corrupt serialised data: {what}")]
    Corrupt {
        /// What was inconsistent.
        what: String,
    },
}

/// Result with this crate's [`Error`](enum@Error).
pub type Result<T> = std::result::Result<T, Error>;
