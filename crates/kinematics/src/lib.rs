//! Kinematics of the robot's two hands as serial chains from the base frame O_r: forward
//! kinematics of a point on a hand, the exact (geometric) Jacobian, and a damped-least-squares
//! inverse kinematics that puts one or both hand points on targets within the joint limits,
//! pulled toward a reference posture and warm-started from a given pose.
//!
//! This is the IK of the paper's first extension (§V: "Inclusion of an inverse kinematics
//! solution will allow the system to modify paths from the HMM encoding of actions so that
//! constraints such as relative distance from hands to objects is obeyed"). A [`Chain`] is
//! plain data — fixed transforms and revolute axes — so the crate reads no URDF and knows no
//! simulator: the simulator builds the chains from its robot model, and a test there checks
//! that they give its forward kinematics.
//!
//! Why our own solver rather than a crate (`k`, `ik-geo`): the arm is 4 DOF plus a shared
//! waist, the solve runs once per HMM state when an action is chosen, and what matters is an
//! exact Jacobian, hard joint limits, a per-DOF mobility, posture and orientation goals in
//! the null space of the positions, and determinism (the same inputs give the same bits); a
//! 6×6 normal-equation solve on the stack does all of that without allocating, about 3 µs an
//! iteration (`crates/runtime/benches/adaptation.rs`; with the orientation pull a state
//! often runs all 100 iterations without settling: a cost measured, not yet paid down).
//!
//! ```
//! use kinematics::{Chain, Element, IkConfig, Target, solve};
//! use kinematics::nalgebra::{Isometry3, Point3, Vector3};
//! use vocabulary::{Dof, JointLimits, NUM_DOF};
//!
//! // A planar two-link "arm" on DOF 1 and 4 (both about z), 0.1 m links.
//! let z = Vector3::z_axis();
//! let chain = Chain::new(vec![
//!     Element::Revolute { dof: Dof::LeftShoulderPitch, axis: z, sign: 1.0 },
//!     Element::Fixed(Isometry3::translation(0.1, 0.0, 0.0)),
//!     Element::Revolute { dof: Dof::LeftElbow, axis: z, sign: 1.0 },
//!     Element::Fixed(Isometry3::translation(0.1, 0.0, 0.0)),
//! ])?;
//! let limits = JointLimits::new([-3.0; NUM_DOF], [3.0; NUM_DOF])?;
//! let target = Target::at(Point3::origin(), Point3::new(0.1, 0.1, 0.0));
//! let q0 = [0.0; NUM_DOF];
//! let s = solve(&[(&chain, target)], &limits, &q0, &q0, &IkConfig::default())?;
//! assert!(s.converged && s.error_m < 1e-4, "{s:?}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod chain;
mod error;
mod solve;

pub use chain::{Chain, Element};
pub use error::{Error, Result};
pub use solve::{IkConfig, Solution, Target, solve};

/// Re-exported so that callers use the same nalgebra as the API.
pub use nalgebra;
