//! Sparse grid histograms over discretised world states (paper §II-C, Eq. 4).
//!
//! The paper represents every state distribution "nonparametrically using sparse grids ...
//! learning simply involves updating histogram counts", and relies on histograms for
//! "integration and convolution between arbitrary distributions". This crate provides:
//!
//! - [`Discretizer`]: per-dimension origin, bin width, optional range and angular wrapping,
//!   mapping a D-dimensional state (by default the 9-D object observation
//!   [X, Y, Z, θx, θy, θz, σx, σy, σz]) to a compact, `Copy` [`CellKey`] and back.
//! - [`SparseHistogram`]: weights on occupied cells only; add/remove, probabilities with an
//!   optional Dirichlet pseudo-count, marginalisation of any dimension subset (Eq. 4),
//!   convolution with a [`Kernel`], merge, normalised iteration, serde.
//! - [`Region`]: a set of cells (a box of index intervals or an explicit set): goals are
//!   regions, and P(next ∈ goal) is a sum over them.
//! - [`ConditionalTable`]: P(next | condition, action) with per-entry sample counts, the
//!   shape of the forward models P_h and P_r of §III-B.
//!
//! Everything is plain data with pure methods; maps are `BTreeMap`s, so iteration and
//! serialised bytes depend only on the history of operations, never on hash seeds.
//!
//! ```
//! use sparse_histogram::{ConditionalTable, DiscretizerBuilder, Kernel};
//!
//! # fn main() -> sparse_histogram::Result<()> {
//! // 9-D box state: 1 cm positions, 10° angles, 0.1 scale bins.
//! let grid = DiscretizerBuilder::object_state(0.01, 36, 0.1).build()?;
//! let mut forward = ConditionalTable::new(grid.clone(), grid.clone());
//! let on_table = [0.30, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
//! let lifted = [0.30, 0.0, 0.25, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
//! forward.observe(7, &on_table, &lifted)?;
//! forward.observe(7, &on_table, &on_table)?;
//!
//! // Goal: Z between 20 and 30 cm, anything else.
//! let mut bounds = vec![None; 9];
//! bounds[2] = Some((0.20, 0.30));
//! let goal = grid.region_within(&bounds)?;
//! let s = forward.condition_cell(&on_table)?;
//! assert_eq!(forward.samples(s, 7), 2);
//! assert!((forward.prob_in(s, 7, &goal, None)? - 0.5).abs() < 1e-12);
//!
//! // Eq. 4: the X-Y map of where action 7 leaves the box.
//! let xy = forward.marginal(s, 7, &[0, 1])?;
//! assert_eq!(xy.len(), 1);
//!
//! // A ±1 cm tolerance in Z, as a kernel.
//! let mut r = [0u32; 9];
//! r[2] = 1;
//! let tol = Kernel::uniform_box(&r)?;
//! assert!(forward.prob_in(s, 7, &goal, Some(&tol))? <= 0.5 + 1e-12);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

mod conditional;
mod discretizer;
mod error;
mod histogram;
mod kernel;
mod layout;
mod region;

pub use conditional::{Conditional, ConditionalTable};
pub use discretizer::{DimKind, DimSpec, Discretizer, DiscretizerBuilder};
pub use error::{Error, Result};
pub use histogram::SparseHistogram;
pub use kernel::{Kernel, MAX_TAPS};
pub use layout::{CellKey, Layout};
pub use region::{BlurredRegion, Region};
