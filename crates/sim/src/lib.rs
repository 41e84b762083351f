//! The robot side of hoapimit: a rapier simulation of the HOAP-2 at a table with a box, the
//! self-collision guard of paper §II-B / Fig. 6, action playback (HMM state means replayed
//! left to right at 120 Hz, every target guard-checked), and a simulated adult teacher who
//! demonstrates pushes and lifts on its own copy of the box, so that the paper's experiments
//! (§IV) run with no lab.
//!
//! * [`RobotModel`] — the HOAP-2 read from `assets/hoap2.urdf` (DESIGN.md table), forward
//!   kinematics in the base frame O_r.
//! * [`CollisionGuard`] — FK of a candidate pose, link boxes posed, every pair that can
//!   collide tested with parry; a few microseconds per check, allocation free.
//! * [`World`] — rapier world: fixed table, dynamic box, the robot as a multibody with
//!   force-based position motors on the 9 DOF; fixed 1/120 s frames with substeps;
//!   deterministic. Implements [`RobotDriver`], the interface a real HOAP-2 driver would
//!   implement too.
//! * [`play_action`] / [`ActionPlayer`] — playback of an action, whole or frame by frame.
//! * [`Teacher`] — the demonstrator: the same chain ×3.5 with pinching claws, scripted
//!   [`ActionKind`]s with human variation, several [`Instructor`]s, 120 Hz [`MocapFrame`]s.
//! * The DOF, joint limits and origins O_v / O_h / O_r are `vocabulary`'s; [`World`] observes
//!   its box through a `vocabulary::Origin`.
//!
//! Nothing here reads the wall clock: time is frames × 1/120 s, and capture timestamps are
//! offsets from a start time the caller passes in.
//!
//! # Example
//!
//! ```
//! use sim::{CollisionGuard, RobotModel, Scene, World};
//!
//! # fn main() -> sim::Result<()> {
//! let scene = Scene::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenes/lab.json"))?;
//! let model = RobotModel::from_urdf_file(scene.urdf_path())?;
//! let guard = CollisionGuard::new(&model);
//! let mut world = World::new(&scene, &model)?;
//!
//! // Raise both arms a little, checking the pose first (paper §II-B).
//! let mut target = world.rest_pose();
//! target[1] -= 0.3;
//! target[5] -= 0.3;
//! assert!(guard.is_free(&target));
//! for _ in 0..60 {
//!     world.command(&target)?;
//!     world.step();
//! }
//! let q = world.joint_angles();
//! assert!((q[1] - target[1]).abs() < 0.01);
//!
//! // The box, seen from the robot's origin: 0.175 m in front of the waist, unscaled.
//! let obs = world.box_observation(&world.robot_origin());
//! assert!((obs[0] - 0.175).abs() < 1e-3 && (obs[6] - 1.0).abs() < 1e-12);
//! # Ok(())
//! # }
//! ```

mod collision_guard;
pub(crate) mod convert;
mod error;
mod follow;
pub(crate) mod ik;
mod model;
pub(crate) mod physics;
mod playback;
mod scene;
mod teacher;
mod world;

pub use collision_guard::{CollisionGuard, DEFAULT_MARGIN, GuardBuilder};
pub use error::{Error, Result};
pub use follow::{Followed, MAX_REPORTED_PAIRS, SafeFollower, distance, largest_steps};
pub use model::{
    CollisionBox, JointSpec, LinkId, LinkPoses, LinkSpec, N_LINKS, RobotModel, SimBody, SimJoint,
};
pub use playback::{
    ActionPlayer, CollisionPolicy, FrameCommand, PlaybackConfig, PlaybackConfigBuilder,
    PlaybackResult, play_action,
};
pub use scene::{
    BoxSpec, ClawSpec, MotorSpec, PhysicsSpec, Placement, ResetNoise, Scene, StationSpec,
    TableSpec, TeacherSpec,
};
pub use teacher::{
    Action, ActionKind, Demonstration, Instructor, InstructorBuilder, MocapFrame, Teacher, VARIANTS,
};
/// Helpers for tests, benchmarks and examples (not for a robot's run).
pub mod testing {
    pub use crate::playback::bin_means;
}

pub use world::{CommandReport, RobotDriver, RobotState, World};

/// Re-exported so that callers use the same nalgebra as the API.
pub use nalgebra;
