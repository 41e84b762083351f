//! The crate's one error type (STYLE.md §5).

use thiserror::Error;

/// Everything that can go wrong in this crate. Each variant names what was wrong and where.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// A vector, index list, kernel or region had the wrong number of dimensions.
    #[error("expected {expected} dimensions, got {got}")]
    DimensionMismatch {
        /// Dimensions the grid has.
        expected: usize,
        /// Dimensions that were supplied.
        got: usize,
    },
    /// A state component was NaN or infinite.
    #[error("dimension {dim} ({name}): value {value} is not finite")]
    NotFinite {
        /// Index of the offending dimension.
        dim: usize,
        /// Its configured name.
        name: String,
        /// The value that was supplied.
        value: f64,
    },
    /// A state component fell outside the dimension's configured range.
    #[error("dimension {dim} ({name}): value {value} outside the configured range [{min}, {max}]")]
    OutOfRange {
        /// Index of the offending dimension.
        dim: usize,
        /// Its configured name.
        name: String,
        /// The value that was supplied.
        value: f64,
        /// Lower end of the range.
        min: f64,
        /// Upper end of the range.
        max: f64,
    },
    /// A cell index does not fit the bits the key packing gives this dimension.
    #[error("dimension {dim}: cell index {index} outside the key's range [{min}, {max}]")]
    IndexOutOfKeyRange {
        /// Index of the offending dimension.
        dim: usize,
        /// The cell index that was computed or supplied.
        index: i64,
        /// Smallest representable index.
        min: i64,
        /// Largest representable index.
        max: i64,
    },
    /// A dimension's configuration is unusable.
    #[error("dimension {dim} ({name}): invalid {field}: {reason}")]
    InvalidDimension {
        /// Index of the offending dimension.
        dim: usize,
        /// Its configured name.
        name: String,
        /// Which setting is wrong.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// The grid has no dimensions at all.
    #[error("a discretizer needs at least one dimension")]
    NoDimensions,
    /// The packed key would need more than 128 bits.
    #[error("the grid needs {bits} key bits; at most 128 fit in a cell key")]
    KeyTooWide {
        /// Bits the configuration asks for.
        bits: u32,
    },
    /// A key that the grid's layout could not have packed (foreign grid or corrupt data).
    #[error("cell key {key:#x} does not fit this grid's layout")]
    KeyDoesNotFit {
        /// The raw key.
        key: u128,
    },
    /// A sample weight was NaN, infinite, zero or negative.
    #[error("invalid weight {weight}: weights must be finite and > 0")]
    InvalidWeight {
        /// The weight that was supplied.
        weight: f64,
    },
    /// A removal asked for more weight than the cell (or table entry) holds.
    #[error("cannot remove weight {weight} from a cell holding {held}")]
    RemoveExceedsWeight {
        /// Weight asked to be removed.
        weight: f64,
        /// Weight the cell holds.
        held: f64,
    },
    /// A probability was asked of a histogram with zero total weight.
    #[error("the histogram is empty: no probability is defined")]
    EmptyHistogram,
    /// Two histograms, a histogram and a region/kernel, or two tables are on different grids.
    #[error("grid layouts differ ({left_dims}-D vs {right_dims}-D or different bins)")]
    LayoutMismatch {
        /// Dimensions of the left operand.
        left_dims: usize,
        /// Dimensions of the right operand.
        right_dims: usize,
    },
    /// A list of dimension indices was unusable (out of range, repeated, unsorted, empty).
    #[error("invalid dimension list {dims:?}: {reason}")]
    InvalidDims {
        /// The list that was supplied.
        dims: Vec<usize>,
        /// Why it was refused.
        reason: &'static str,
    },
    /// A convolution kernel was unusable.
    #[error("invalid kernel: {reason}")]
    InvalidKernel {
        /// Why it was refused.
        reason: String,
    },
    /// A Dirichlet pseudo-count or its support size was unusable.
    #[error("invalid pseudo-count {alpha} over a support of {support} cells")]
    InvalidPseudoCount {
        /// The pseudo-count.
        alpha: f64,
        /// The number of cells the pseudo-count is spread over.
        support: u64,
    },
    /// A table has no sample for this condition (and action).
    #[error("no samples for action {action} in this condition cell")]
    NoSamples {
        /// The action (or tag) asked about.
        action: u32,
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
