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
pub mod origin;
pub(crate) mod physics;
pub mod scene;
pub use origin::*;
pub use scene::*;
pub mod world;
pub use world::*;
pub(crate) mod ik;
#[cfg(test)]
mod probe_tests;
pub mod teacher;
pub use teacher::*;
pub mod playback;
pub use playback::*;
