//! Human → HOAP-2 retargeting (paper §II-A, §II-C): a BVH reader with skeleton forward
//! kinematics, joint extraction onto the robot's 9 DOF, the paper's linear joint map with
//! least-squares calibration and joint-limit clamping (the DOF, limits and origins themselves
//! are `vocabulary`'s).
//!
//! The pipeline of one frame, whatever the teacher ([`TeacherFrame`]): skeleton channels →
//! [`Extractor`] (relative rotations torso/upper arm/forearm decomposed onto the robot axes,
//! continuous across frames) → [`LinearMap`] → NaN check → [`JointLimits`](vocabulary::JointLimits) clamp →
//! [`RetargetedPose`]. The simulated teacher, which already speaks robot DOF, enters at the
//! linear map through [`TeacherFrame::Joints`].
//!
//! Pure computation on bytes and numbers handed in: no threads, no clock, no I/O beyond the
//! thin `from_path` conveniences.
//!
//! ```
//! use retarget::{Bvh, MappingConfig, Retargeter, TeacherFrame};
//! use vocabulary::Dof;
//!
//! // A CMU cgspeed clip (here: a T-pose frame of the shipped clip, arms drooping 8°).
//! let bvh = Bvh::parse(include_bytes!("../../../assets/mocap/115_02.bvh"))?;
//! assert_eq!((bvh.num_frames(), bvh.skeleton().num_channels()), (401, 96));
//!
//! let config = MappingConfig::cmu_cgspeed()?;
//! // The robot's joint limits: in a deployment, the simulator's model of its URDF.
//! let limits = vocabulary::JointLimits::new([-3.0; 9], [3.0; 9])?;
//! let mut retargeter = Retargeter::for_skeleton(bvh.skeleton(), &config, limits)?;
//! let pose = retargeter.step(TeacherFrame::Skeleton(bvh.frame(0).ok_or("the clip has no frame 0")?))?;
//! // T-pose: left arm out sideways (roll 82°), pitch 90°, no elbow flexion.
//! assert!((pose.q[Dof::LeftShoulderRoll.index()] - 82f64.to_radians()).abs() < 1e-9);
//! assert!(pose.q[Dof::LeftElbow.index()].abs() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod bvh;
mod error;
mod extract;
mod linear_map;
mod mapping;
mod reference;
mod retargeter;

pub use nalgebra;

pub use bvh::{Bvh, Channel, Joint, ParseLimits, Pose, Skeleton};
pub use error::{Error, Result};
pub use extract::{ArmJoints, Axes, Extractor, GimbalBand, WaistJoints};
pub use linear_map::{CalibrationPair, LinearMap};
pub use mapping::{AxesNames, CMU_CGSPEED_JSON, MappingConfig};
pub use reference::{MAX_BEND_DEG, MAX_SPREAD_DEG, MAX_TILT_DEG, ReferencePose};
pub use retargeter::{RetargetedPose, Retargeter, TeacherFrame, TrajectorySummary};
