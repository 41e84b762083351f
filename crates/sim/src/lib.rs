//! (in progress)
#![allow(missing_docs)]
pub mod collision_guard;
pub(crate) mod convert;
pub mod dof;
pub mod error;
pub mod model;
pub use collision_guard::*;
pub use dof::*;
pub use error::{Error, Result};
pub use model::*;
