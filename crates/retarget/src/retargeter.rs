//! The streaming retargeter of the 120 Hz loop: one teacher frame in, one robot target out.
//!
//! Wiring a BVH file to the robot (what `hoapimit mimic` does; the collision guard and the
//! simulator live in the `sim` crate):
//!
//! ```
//! use retarget::{Bvh, MappingConfig, Retargeter, TeacherFrame, TrajectorySummary};
//!
//! let bvh = Bvh::from_path("../../assets/mocap/115_02.bvh")?;
//! // The robot's joint limits (in a deployment: the simulator's model of its URDF).
//! let limits = vocabulary::JointLimits::new([-3.0; 9], [3.0; 9])?;
//! let mut r = Retargeter::for_skeleton(bvh.skeleton(), &MappingConfig::cmu_cgspeed()?, limits)?;
//! let mut poses = Vec::with_capacity(bvh.num_frames());
//! for (k, row) in bvh.frames().enumerate() {
//!     let t = k as f64 * bvh.frame_time(); // capture time of the row, seconds
//!     let pose = r.step(TeacherFrame::Skeleton(row))?;
//!     // pose.q: 9 targets (radians, DESIGN.md order) → collision guard → robot at time t.
//!     // pose.clamped.count() / .bits(): the CSV's `clamped` column.
//!     poses.push(pose);
//! }
//! let summary = TrajectorySummary::from_poses(&poses);
//! assert_eq!(summary.frames, 401);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::bvh::{Bvh, Skeleton, check_frame};
use crate::error::{Error, Result};
use crate::extract::{Extractor, unwrap_near};
use crate::linear_map::LinearMap;
use crate::mapping::MappingConfig;
use vocabulary::{DofMask, JointLimits, Joints, NUM_DOF};

/// One frame from a teacher: raw skeleton channels (BVH file or live mocap stream) or joint
/// angles already in robot DOF order (the simulated teacher). Both go through the same
/// continuity, linear map, NaN check and clamp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TeacherFrame<'a> {
    /// One motion row of the bound skeleton, in file units (degrees, length units).
    Skeleton(&'a [f64]),
    /// Joint angles in [`Dof`](vocabulary::Dof) order, radians, robot conventions.
    Joints(&'a Joints),
}

/// The retargeted robot target of one frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RetargetedPose {
    /// 0-based index of the frame in the stream (counts every [`Retargeter::step`] call).
    pub frame: u64,
    /// Robot joint targets, radians, within the joint limits.
    pub q: Joints,
    /// The linear map's output before clamping.
    pub unclamped: Joints,
    /// The teacher's angles before the linear map (extracted from the skeleton, or as given),
    /// unwrapped against the previous frame: the `human` side of a calibration pair.
    pub human: Joints,
    /// DOF whose target was clamped to a limit.
    pub clamped: DofMask,
    /// Shoulder DOF (pitch and twist) that the gimbal band held for continuity.
    pub near_singular: DofMask,
}

/// Teacher frames → robot targets: extraction (for skeleton frames), unwrapping against the
/// previous frame, the linear map, a finiteness check and the joint-limit clamp.
///
/// Allocation-free per frame. A frame that fails ([`Error::FrameLength`],
/// [`Error::NonFiniteInput`], ...) leaves the continuity state unchanged, so the caller may
/// skip it (or hold the previous target) and go on.
#[derive(Debug, Clone)]
pub struct Retargeter {
    extractor: Option<Extractor>,
    map: LinearMap,
    limits: JointLimits,
    prev: Option<Joints>,
    frame: u64,
}

impl Retargeter {
    /// A retargeter for teachers that already emit robot-DOF angles (the simulated teacher);
    /// [`TeacherFrame::Skeleton`] frames are refused with [`Error::NoSkeleton`].
    #[must_use]
    pub fn joint_space(map: LinearMap, limits: JointLimits) -> Self {
        Self {
            extractor: None,
            map,
            limits,
            prev: None,
            frame: 0,
        }
    }

    /// A retargeter for `skeleton` (e.g. `bvh.skeleton()`) with the joints, axes, linear map
    /// and gimbal band of `config`, clamping to `limits` (the robot's, from its URDF).
    ///
    /// # Errors
    /// [`Error::UnknownJoint`], [`Error::NotDescendant`] or [`Error::Config`] when `config`
    /// does not fit the skeleton.
    pub fn for_skeleton(
        skeleton: &Skeleton,
        config: &MappingConfig,
        limits: JointLimits,
    ) -> Result<Self> {
        let extractor = Extractor::new(
            skeleton,
            config.axes()?,
            &config.waist,
            &config.left_arm,
            &config.right_arm,
            config.gimbal_band()?,
        )?;
        Ok(Self {
            extractor: Some(extractor),
            map: config.linear_map,
            limits,
            prev: None,
            frame: 0,
        })
    }

    /// Retarget one frame.
    ///
    /// # Errors
    /// [`Error::FrameLength`] or [`Error::NonFiniteInput`] for a bad frame,
    /// [`Error::NoSkeleton`] for skeleton channels without a bound skeleton,
    /// [`Error::NonFiniteOutput`] if the linear map overflows.
    pub fn step(&mut self, frame: TeacherFrame<'_>) -> Result<RetargetedPose> {
        let index = self.frame;
        self.frame += 1;
        let mut human = [0.0; NUM_DOF];
        let mut near_singular = DofMask::EMPTY;
        match frame {
            TeacherFrame::Skeleton(channels) => {
                let ex = self
                    .extractor
                    .as_mut()
                    .ok_or(Error::NoSkeleton { frame: index })?;
                check_frame(channels, ex.num_channels(), index)?;
                near_singular = ex.extract(channels, self.prev.as_ref(), &mut human);
            }
            TeacherFrame::Joints(q) => {
                check_frame(q, NUM_DOF, index)?;
                human = *q;
                if let Some(p) = &self.prev {
                    for i in 0..NUM_DOF {
                        human[i] = unwrap_near(human[i], p[i]);
                    }
                }
            }
        }
        let unclamped = self.map.apply(&human);
        let (q, clamped) = self
            .limits
            .clamp(&unclamped)
            .map_err(|e| Error::NonFiniteOutput {
                frame: index,
                dof: e.dof.index(),
            })?;
        self.prev = Some(human);
        Ok(RetargetedPose {
            frame: index,
            q,
            unclamped,
            human,
            clamped,
            near_singular,
        })
    }

    /// Retarget every frame of a clip from a fresh state (calls [`Self::reset`] first).
    ///
    /// # Errors
    /// As [`Self::step`]; the clip must use the bound skeleton's channel layout.
    pub fn retarget_clip(&mut self, bvh: &Bvh) -> Result<Vec<RetargetedPose>> {
        self.reset();
        bvh.frames()
            .map(|f| self.step(TeacherFrame::Skeleton(f)))
            .collect()
    }

    /// Forget the previous frame and restart the frame count (a new clip or stream).
    pub fn reset(&mut self) {
        self.prev = None;
        self.frame = 0;
    }

    /// Frames stepped since construction or the last [`Self::reset`].
    #[must_use]
    pub fn frames_seen(&self) -> u64 {
        self.frame
    }

    /// Replace the linear map (e.g. after a calibration fit); the continuity state is kept.
    pub fn set_map(&mut self, map: LinearMap) {
        self.map = map;
    }

    /// The linear map.
    #[must_use]
    pub fn map(&self) -> &LinearMap {
        &self.map
    }

    /// The joint limits.
    #[must_use]
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }

    /// The skeleton binding, if any.
    #[must_use]
    pub fn extractor(&self) -> Option<&Extractor> {
        self.extractor.as_ref()
    }
}

/// Statistics of a retargeted trajectory (e.g. for `hoapimit mimic --json`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrajectorySummary {
    /// Frames in the trajectory.
    pub frames: usize,
    /// Frames with at least one clamped DOF.
    pub clamped_frames: usize,
    /// Per DOF, the frames in which it was clamped.
    pub clamped_per_dof: [usize; NUM_DOF],
    /// Frames in which the gimbal band held a shoulder.
    pub near_singular_frames: usize,
    /// Per DOF, the largest `|q[k+1] − q[k]|` between consecutive frames, radians.
    pub max_jump: Joints,
}

impl TrajectorySummary {
    /// Summarise `poses` (in stream order).
    #[must_use]
    pub fn from_poses(poses: &[RetargetedPose]) -> Self {
        let mut s = Self {
            frames: poses.len(),
            clamped_frames: 0,
            clamped_per_dof: [0; NUM_DOF],
            near_singular_frames: 0,
            max_jump: [0.0; NUM_DOF],
        };
        for p in poses {
            s.clamped_frames += usize::from(!p.clamped.is_empty());
            s.near_singular_frames += usize::from(!p.near_singular.is_empty());
            for i in p.clamped.iter() {
                s.clamped_per_dof[i.index()] += 1;
            }
        }
        for w in poses.windows(2) {
            for (i, m) in s.max_jump.iter_mut().enumerate() {
                *m = m.max((w[1].q[i] - w[0].q[i]).abs());
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Limits shaped like the HOAP-2's where the tests look: the waist bends forward only
    /// (−0.0175), the left elbow flexes only (0.01745).
    fn limits() -> JointLimits {
        let mut lo = [-1.5; NUM_DOF];
        let mut hi = [1.5; NUM_DOF];
        lo[0] = -0.0175;
        hi[4] = 0.01745;
        JointLimits::new(lo, hi).unwrap()
    }

    #[test]
    fn joint_space_frames_are_mapped_clamped_and_checked() {
        let mut r = Retargeter::joint_space(LinearMap::identity(), limits());
        let mut q = [0.0; NUM_DOF];
        q[1] = 1.0;
        q[4] = 0.5; // elbow beyond its upper limit
        let p = r.step(TeacherFrame::Joints(&q)).unwrap();
        assert_eq!(p.frame, 0);
        assert_eq!(p.q[1], 1.0);
        assert_eq!(p.q[4], 0.01745);
        assert_eq!(p.unclamped[4], 0.5);
        assert_eq!(
            p.clamped.iter().collect::<Vec<_>>(),
            vec![vocabulary::Dof::LeftElbow]
        );

        let mut bad = q;
        bad[7] = f64::NAN;
        let e = r.step(TeacherFrame::Joints(&bad)).unwrap_err();
        assert!(matches!(
            e,
            Error::NonFiniteInput {
                frame: 1,
                index: 7,
                ..
            }
        ));
        assert!(matches!(
            r.step(TeacherFrame::Skeleton(&[0.0; 96])),
            Err(Error::NoSkeleton { frame: 2 })
        ));
        // The failed frames did not disturb continuity: an angle just past π is unwrapped
        // against the last good frame.
        let mut near = q;
        near[3] = 3.1;
        r.step(TeacherFrame::Joints(&near)).unwrap();
        near[3] = -3.1;
        let p = r.step(TeacherFrame::Joints(&near)).unwrap();
        assert_relative_eq!(p.human[3], std::f64::consts::TAU - 3.1, epsilon = 1e-12);
        assert_eq!(p.frame, 4);
        r.reset();
        assert_eq!(r.frames_seen(), 0);
    }

    #[test]
    fn summary_counts_clamps_and_jumps() {
        let mut r = Retargeter::joint_space(LinearMap::identity(), limits());
        let mut poses = Vec::new();
        for k in 0..4 {
            let mut q = [0.0; NUM_DOF];
            q[1] = 0.1 * f64::from(k);
            q[0] = if k == 2 { -1.0 } else { 0.5 }; // clamped once, at the waist
            poses.push(r.step(TeacherFrame::Joints(&q)).unwrap());
        }
        let s = TrajectorySummary::from_poses(&poses);
        assert_eq!(s.frames, 4);
        assert_eq!(s.clamped_frames, 1);
        assert_eq!(s.clamped_per_dof[0], 1);
        assert_relative_eq!(s.max_jump[1], 0.1, epsilon = 1e-12);
        assert_relative_eq!(s.max_jump[0], 0.5 + 0.0175, epsilon = 1e-12);
        assert_eq!(s.max_jump[2], 0.0);
    }

    #[test]
    fn overflowing_map_is_an_error_not_an_infinity() {
        let m = LinearMap::diagonal([1e308; NUM_DOF], [0.0; NUM_DOF]).unwrap();
        let mut r = Retargeter::joint_space(m, limits());
        let e = r.step(TeacherFrame::Joints(&[10.0; NUM_DOF])).unwrap_err();
        assert!(matches!(e, Error::NonFiniteOutput { frame: 0, dof: 0 }));
    }
}
