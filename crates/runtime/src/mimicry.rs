//! How a BVH file is followed in mimic mode: which leading frames are a calibration pose and
//! skipped, how long the robot takes to reach the first real pose before the file plays
//! (the ramp), and on which tick each followed frame is sent. The source node plays this plan
//! and `hoapimit mimic` reads its results with it, so both agree frame for frame.
//!
//! The ramp: the robot starts at rest (the scene's rest pose); the first followed pose can be
//! far from it. The source holds that pose for [`MimicPlan::ramp_ticks`] before the file's
//! second followed frame, long enough for the learner's speed- and acceleration-limited
//! follower to get there (the time-optimal rest-to-rest time of the slowest DOF, plus
//! [`RAMP_MARGIN_TICKS`] for the discrete braking). The learner marks the commands of the
//! ramp ([`pipeline::COMMAND_RAMP`]) until the robot is there; with a live stream, which
//! cannot wait, the same learner ramp runs while the stream goes on.

use std::path::Path;

use anyhow::{Context, Result, bail};
use pipeline::FRAME_PERIOD_NS;
use retarget::{Bvh, MappingConfig, ReferencePose, Retargeter, TeacherFrame};
use vocabulary::Joints;

/// Ticks of ramp beyond the time-optimal time: the limiter's braking takes up to three frames
/// more (its test), and three to settle.
pub const RAMP_MARGIN_TICKS: u64 = 6;

/// The plan of one mimicry (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct MimicPlan {
    /// Leading frames of the file that are a reference pose and are not followed.
    pub skipped: usize,
    /// The first followed frame retargeted: what the ramp goes to.
    pub first: Joints,
    /// Where the robot starts (the scene's rest pose).
    pub start: Joints,
    /// The time-optimal rest-to-rest time from `start` to `first`, seconds.
    pub ramp_s: f64,
    /// Ticks the source holds the first followed frame before the next one.
    pub ramp_ticks: u64,
    /// Tick of every followed frame (file frame `skipped + j`) counted from the end of the
    /// ramp: one per tick for a 120 Hz file, else the tick nearest the frame's time.
    pub ticks: Vec<u64>,
}

impl MimicPlan {
    /// The plan for `bvh` (read from `path`, named in errors) with the mapping `mapping`, the
    /// robot at rest at `start` and moving within `limits`; `keep_first_frame` keeps a
    /// leading reference pose.
    ///
    /// # Errors
    /// A file faster than the pipeline's tick, with no frames, or whose frames do not fit the
    /// mapping.
    pub fn new(
        bvh: &Bvh,
        path: &Path,
        mapping: &MappingConfig,
        start: &Joints,
        limits: &vocabulary::MotionLimits,
        keep_first_frame: bool,
    ) -> Result<Self> {
        if bvh.num_frames() == 0 {
            bail!("{}: the BVH file has no frames", path.display());
        }
        let skipped = if keep_first_frame {
            0
        } else {
            ReferencePose::new(bvh.skeleton(), mapping)
                .and_then(|mut r| r.leading(bvh))
                .with_context(|| format!("{}: looking for a reference pose", path.display()))?
        };
        let mut r = Retargeter::for_skeleton(bvh.skeleton(), mapping, *limits.position())
            .with_context(|| format!("{}: the mapping does not fit", path.display()))?;
        let row = bvh.frame(skipped).context("the first followed frame")?;
        let first = r
            .step(TeacherFrame::Skeleton(row))
            .with_context(|| format!("{}: frame {skipped}", path.display()))?
            .q;
        let ramp_s = limits.ramp_time(start, &first);
        let period = FRAME_PERIOD_NS as f64 * 1e-9;
        let ramp_ticks = if ramp_s > 0.0 {
            (ramp_s / period).ceil() as u64 + RAMP_MARGIN_TICKS
        } else {
            0
        };
        let ticks = crate::nodes::mimic_ticks(bvh.frame_time(), bvh.num_frames() - skipped, path)?;
        Ok(Self {
            skipped,
            first,
            start: *start,
            ramp_s,
            ramp_ticks,
            ticks,
        })
    }

    /// Tick of followed frame `j` counted from the mimic key.
    #[must_use]
    pub fn tick_of(&self, j: usize) -> Option<u64> {
        self.ticks.get(j).map(|t| t + self.ramp_ticks)
    }

    /// The pipeline sequence number of file frame `i` (the source's teacher frames are
    /// numbered in the order sent: the ramp's first, then the followed frames); `None` for a
    /// skipped frame.
    #[must_use]
    pub fn sequence_of(&self, i: usize) -> Option<u64> {
        (i >= self.skipped).then(|| self.ramp_ticks + (i - self.skipped) as u64)
    }
}

/// The plan of a mimicry run from its configuration: the file, mapping and scene.
///
/// # Errors
/// As [`MimicPlan::new`], and for a file, mapping or scene that cannot be read.
pub fn mimic_plan(
    run: &crate::RunConfig,
    path: &Path,
    mapping: Option<&Path>,
    keep_first_frame: bool,
) -> Result<(Bvh, MimicPlan)> {
    let bvh = Bvh::from_path(path)?;
    let config = match mapping {
        Some(p) => MappingConfig::from_path(p)?,
        None => MappingConfig::cmu_cgspeed()?,
    };
    let (scene, model) = run.load_scene()?;
    let limits = model.motion_limits(scene.robot.max_acceleration_rad_s2)?;
    let plan = MimicPlan::new(
        &bvh,
        path,
        &config,
        &scene.robot.rest_pose,
        &limits,
        keep_first_frame,
    )?;
    Ok((bvh, plan))
}
