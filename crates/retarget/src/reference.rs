//! The calibration pose some captures start with, found from the pose itself.
//!
//! CMU's BVH conversions (and many others) begin with a T-pose the converter adds: both arms
//! straight out to the sides, horizontal. Retargeted, it sits 1.4–2.0 rad away from the
//! actor's first real pose, which a robot would be asked to cover in one frame. A frame is a
//! **reference pose** when, in the skeleton's own world frame (the mapping's `up` axis):
//!
//! * every arm segment (upper arm: shoulder → elbow, forearm: elbow → wrist) is within
//!   [`MAX_TILT_DEG`] of horizontal,
//! * each elbow is straight: forearm within [`MAX_BEND_DEG`] of its upper arm, and
//! * the two arms point in opposite directions: within [`MAX_SPREAD_DEG`] of a straight line.
//!
//! The test is invariant to where the actor stands and which way they face, and nothing in it
//! depends on a file's name. A human reaching for a box never holds both arms straight out
//! sideways, so captured motion does not pass it (tested on the shipped clips).

use nalgebra::Vector3;

use crate::bvh::{Bvh, Pose, Skeleton};
use crate::error::{Error, Result};
use crate::mapping::MappingConfig;

/// Largest angle of an arm segment from horizontal, degrees.
pub const MAX_TILT_DEG: f64 = 15.0;
/// Largest elbow bend, degrees.
pub const MAX_BEND_DEG: f64 = 20.0;
/// Largest deviation of the two upper arms from opposite directions, degrees.
pub const MAX_SPREAD_DEG: f64 = 30.0;

/// Finds reference poses in frames of one skeleton (see the module documentation).
#[derive(Debug, Clone)]
pub struct ReferencePose {
    up: Vector3<f64>,
    /// (upper arm, forearm, wrist) joint indices of the left and right arm.
    arms: [(usize, usize, Option<usize>); 2],
    pose: Pose,
}

impl ReferencePose {
    /// For `skeleton` with the arm joints and axes of `config`.
    ///
    /// # Errors
    /// [`Error::UnknownJoint`] or [`Error::Config`] when `config` does not fit the skeleton.
    pub fn new(skeleton: &Skeleton, config: &MappingConfig) -> Result<Self> {
        let axes = config.axes()?;
        // v_robot = C · v_bvh: the robot's up in BVH coordinates is C's third row.
        let up = axes.matrix().row(2).transpose();
        let arm = |side: &str, j: &crate::extract::ArmJoints| -> Result<_> {
            let upper = skeleton.require(&format!("{side}.upper_arm"), &j.upper_arm)?;
            let fore = skeleton.require(&format!("{side}.forearm"), &j.forearm)?;
            // The wrist: the forearm's first child joint, else its end site.
            let wrist = skeleton
                .joints()
                .iter()
                .position(|c| c.parent() == Some(fore));
            Ok((upper, fore, wrist))
        };
        Ok(Self {
            up,
            arms: [
                arm("left_arm", &config.left_arm)?,
                arm("right_arm", &config.right_arm)?,
            ],
            pose: Pose::new(skeleton),
        })
    }

    /// Whether motion row `frame` is a reference pose.
    ///
    /// # Errors
    /// [`Error::FrameLength`] or [`Error::NonFiniteInput`] for a bad row.
    pub fn is_reference(&mut self, skeleton: &Skeleton, frame: &[f64]) -> Result<bool> {
        skeleton.forward_kinematics(frame, &mut self.pose)?;
        let (tilt, bend, spread) = (
            MAX_TILT_DEG.to_radians().sin(),
            MAX_BEND_DEG.to_radians().cos(),
            MAX_SPREAD_DEG.to_radians().cos(),
        );
        let mut uppers = [Vector3::zeros(); 2];
        for (k, &(upper, fore, wrist)) in self.arms.iter().enumerate() {
            let p = |j: usize| self.pose.position(j);
            let (Some(shoulder), Some(elbow)) = (p(upper), p(fore)) else {
                return Ok(false);
            };
            let hand = match wrist {
                Some(w) => p(w),
                None => self.pose.end_site_position(skeleton, fore),
            };
            let Some(hand) = hand else { return Ok(false) };
            let (Some(a), Some(b)) = (
                (elbow - shoulder).try_normalize(1e-9),
                (hand - elbow).try_normalize(1e-9),
            ) else {
                return Ok(false);
            };
            if a.dot(&self.up).abs() > tilt || b.dot(&self.up).abs() > tilt || a.dot(&b) < bend {
                return Ok(false);
            }
            uppers[k] = a;
        }
        Ok(uppers[0].dot(&uppers[1]) <= -spread)
    }

    /// How many frames at the start of `bvh` are reference poses; 0 when every frame is one
    /// (a file of nothing but a reference pose is followed as it is).
    ///
    /// # Errors
    /// As [`ReferencePose::is_reference`], naming the frame.
    pub fn leading(&mut self, bvh: &Bvh) -> Result<usize> {
        for (i, row) in bvh.frames().enumerate() {
            let is = self
                .is_reference(bvh.skeleton(), row)
                .map_err(|e| match e {
                    Error::FrameLength {
                        expected, found, ..
                    } => Error::FrameLength {
                        frame: i as u64,
                        expected,
                        found,
                    },
                    Error::NonFiniteInput { index, value, .. } => Error::NonFiniteInput {
                        frame: i as u64,
                        index,
                        value,
                    },
                    other => other,
                })?;
            if !is {
                return Ok(i);
            }
        }
        Ok(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clip() -> Bvh {
        Bvh::parse(include_bytes!("../../../assets/mocap/115_02.bvh")).unwrap()
    }

    #[test]
    fn the_cgspeed_t_pose_is_found_and_the_motion_is_not() {
        let bvh = clip();
        let config = MappingConfig::cmu_cgspeed().unwrap();
        let mut r = ReferencePose::new(bvh.skeleton(), &config).unwrap();
        assert!(
            r.is_reference(bvh.skeleton(), bvh.frame(0).unwrap())
                .unwrap()
        );
        let captured = (1..bvh.num_frames())
            .filter(|&i| {
                r.is_reference(bvh.skeleton(), bvh.frame(i).unwrap())
                    .unwrap()
            })
            .count();
        assert_eq!(captured, 0, "no captured frame is a T-pose");
        assert_eq!(r.leading(&bvh).unwrap(), 1);
    }

    #[test]
    fn the_test_reads_the_pose_not_the_order_of_frames() {
        // The T-pose turned 90° about the vertical (the actor faces another way) is still one;
        // with an arm lowered, it is not.
        let bvh = clip();
        let config = MappingConfig::cmu_cgspeed().unwrap();
        let mut r = ReferencePose::new(bvh.skeleton(), &config).unwrap();
        let mut t = bvh.frame(0).unwrap().to_vec();
        let hips = bvh.skeleton().joint_index("Hips").unwrap();
        let first = bvh.skeleton().joints()[hips].first_channel();
        // Hips: Xpos Ypos Zpos Zrot Yrot Xrot; +90° about BVH y (up).
        t[first + 4] += 90.0;
        assert!(r.is_reference(bvh.skeleton(), &t).unwrap());
        let arm = bvh.skeleton().joint_index("LeftArm").unwrap();
        let c = bvh.skeleton().joints()[arm].first_channel();
        let mut lowered = bvh.frame(0).unwrap().to_vec();
        lowered[c] -= 60.0;
        assert!(!r.is_reference(bvh.skeleton(), &lowered).unwrap());
        // A bad row is an error, not a "no".
        assert!(r.is_reference(bvh.skeleton(), &t[1..]).is_err());
    }
}
