//! The words every hoapimit crate shares, defined once.
//!
//! * [`Dof`], [`Joints`], [`DofMask`] — the HOAP-2's 9 degrees of freedom in the order of
//!   every joint vector of the workspace (DESIGN.md), their names (which are also the URDF
//!   joint names) and sets of them.
//! * [`JointLimits`] and [`MotionLimits`] — lower and upper bounds, speeds and accelerations
//!   per DOF, and [`RateLimiter`], which keeps a stream of commands within them. The numbers
//!   come from one place, the robot's URDF (and the scene's acceleration limit), read by the
//!   simulator's model: no crate keeps a copy.
//! * [`Origin`], [`ObjectObservation`], [`Origins`], [`OriginId`] — the three origins of paper
//!   §II-C (O_v, O_h, O_r) and the object observation `[X, Y, Z, θx, θy, θz, σx, σy, σz]`
//!   expressed relative to one of them.
//! * [`Calibration`] — the O_h ↔ O_r correspondence that makes a teacher's box state and a
//!   robot's box state the same numbers (DESIGN.md "One box, two bodies").
//! * [`ActionId`] and [`Selection`] — an action of the gesture database, and how the robot
//!   picks one (the MAP action of Eq. 3, or a draw from the posterior).
//!
//! Pure types and arithmetic: no files, no clock, no threads. Algorithm crates (`hmm`,
//! `bayes-selector`, `retarget`, `imitation`) may depend on it.
//!
//! ```
//! use vocabulary::{Dof, JointLimits, NUM_DOF};
//!
//! // Elbows that only flex (in the robot this comes from its URDF).
//! let mut upper = [1.5; NUM_DOF];
//! upper[Dof::LeftElbow.index()] = 0.01745;
//! let limits = JointLimits::new([-1.5; NUM_DOF], upper)?;
//! let mut q = [0.0; NUM_DOF];
//! q[Dof::LeftElbow.index()] = 0.5; // hyper-extended
//! let (sent, clamped) = limits.clamp(&q)?;
//! assert_eq!(clamped.iter().collect::<Vec<_>>(), vec![Dof::LeftElbow]);
//! assert_eq!(sent[Dof::LeftElbow.index()], 0.01745);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod action;
mod calibration;
mod dof;
mod error;
mod limits;
mod motion;
mod origin;

pub use action::{ActionId, Selection};
pub use calibration::Calibration;
pub use dof::{Dof, DofMask, Joints, NUM_DOF, ensure_finite};
pub use error::{Error, NonFinite, Result};
pub use limits::JointLimits;
pub use motion::{MotionLimits, Proposal, RateLimiter};
pub use origin::{OBSERVATION_LEN, ObjectObservation, Origin, OriginId, Origins};

/// Re-exported so that callers use the same nalgebra as the API.
pub use nalgebra;
