//! Action playback (paper §II-B): the joint positions encoded by the HMM state means are
//! played left to right, linearly interpolated at the frame rate; every target pose is
//! checked by the collision guard before it is sent. On a predicted collision the robot
//! stays in its previous state and the action is marked as failed.
//!
//! [`ActionPlayer`] is the frame-by-frame form (the pipeline calls
//! [`ActionPlayer::next_command`] once per 120 Hz frame and sends the result to any
//! [`crate::RobotDriver`]); [`play_action`] runs a whole action in the simulated
//! [`World`] and reports the object's final state.

use crate::collision_guard::CollisionGuard;
use crate::error::{Error, Result};
use crate::model::LinkId;
use crate::world::World;
use vocabulary::{Joints, NUM_DOF, ensure_finite};
use vocabulary::{OBSERVATION_LEN, Origin};

/// What to do when a target pose is predicted to collide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum CollisionPolicy {
    /// Hold the last safe pose for the rest of the action ("actions that have predicted
    /// collisions will not be replayed", §II-B). The default.
    #[default]
    Abort,
    /// Hold the last safe pose for that frame only and carry on when targets are free again
    /// (what mimic mode wants).
    Skip,
}

/// Playback settings.
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `settle` | 1.0 s | time the last pose is held before the object is observed | 0–10 s |
/// | `policy` | [`CollisionPolicy::Abort`] | reaction to a predicted collision | — |
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlaybackConfig {
    settle: f64,
    policy: CollisionPolicy,
}

impl Default for PlaybackConfig {
    fn default() -> Self {
        PlaybackConfig {
            settle: 1.0,
            policy: CollisionPolicy::Abort,
        }
    }
}

/// Builder for [`PlaybackConfig`].
#[must_use]
#[derive(Debug, Clone, Copy, Default)]
pub struct PlaybackConfigBuilder(PlaybackConfig);

impl PlaybackConfigBuilder {
    /// Hold time after the last waypoint, s.
    pub fn settle(mut self, s: f64) -> Self {
        self.0.settle = s;
        self
    }
    /// Reaction to a predicted collision.
    pub fn policy(mut self, p: CollisionPolicy) -> Self {
        self.0.policy = p;
        self
    }
    /// Validate.
    ///
    /// # Errors
    /// [`Error::Config`] if `settle` is outside 0–10 s.
    pub fn build(self) -> Result<PlaybackConfig> {
        if !(self.0.settle.is_finite() && (0.0..=10.0).contains(&self.0.settle)) {
            return Err(Error::Config {
                field: "settle",
                reason: format!("must be in [0, 10] s, got {}", self.0.settle),
            });
        }
        Ok(self.0)
    }
}

impl PlaybackConfig {
    /// A builder starting from the defaults.
    pub fn builder() -> PlaybackConfigBuilder {
        PlaybackConfigBuilder::default()
    }
    /// Hold time after the last waypoint, s.
    #[must_use]
    pub fn settle(&self) -> f64 {
        self.settle
    }
    /// Reaction to a predicted collision.
    #[must_use]
    pub fn policy(&self) -> CollisionPolicy {
        self.policy
    }
}

/// One frame's command from an [`ActionPlayer`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrameCommand {
    /// Frame index within the action, from 0.
    pub frame: usize,
    /// The pose to send (the interpolated target, clamped to the joint limits — or the
    /// previous safe pose when the target was blocked).
    pub target: Joints,
    /// The colliding pair if this frame's target was blocked.
    pub blocked: Option<(LinkId, LinkId)>,
    /// Whether the interpolated target had to be clamped to the joint limits.
    pub clamped: bool,
}

/// Frame-by-frame playback of one action.
#[derive(Debug, Clone)]
pub struct ActionPlayer {
    start: Joints,
    waypoints: Vec<Joints>,
    /// Frame at which each waypoint is reached.
    ends: Vec<usize>,
    settle_frames: usize,
    frame: usize,
    last_safe: Joints,
    aborted: bool,
    blocked: usize,
    clamped: usize,
    first_collision: Option<(usize, LinkId, LinkId)>,
    policy: CollisionPolicy,
}

impl ActionPlayer {
    /// Play `waypoints` (HMM state means, left to right) from the robot's pose `start`:
    /// `durations[i]` seconds to move linearly into waypoint `i` from the one before it
    /// (from `start` for `i = 0`), then hold the last waypoint for the configured settle
    /// time.
    ///
    /// # Errors
    /// [`Error::BadAction`] for empty or mismatched inputs, negative / non-finite
    /// durations, a total over 10 minutes or a non-positive frame period;
    /// [`Error::NonFiniteTarget`] for a non-finite pose.
    pub fn new(
        start: &Joints,
        waypoints: &[Joints],
        durations: &[f64],
        frame_dt: f64,
        config: &PlaybackConfig,
    ) -> Result<Self> {
        let bad = |reason: String| Err(Error::BadAction { reason });
        if waypoints.is_empty() {
            return bad("no waypoints".into());
        }
        if waypoints.len() != durations.len() {
            return bad(format!(
                "{} waypoints but {} durations (one duration per waypoint)",
                waypoints.len(),
                durations.len()
            ));
        }
        if !(frame_dt.is_finite() && frame_dt > 0.0) {
            return bad(format!("frame period {frame_dt} is not positive"));
        }
        ensure_finite(start)?;
        for w in waypoints {
            ensure_finite(w)?;
        }
        if let Some((i, d)) = durations
            .iter()
            .enumerate()
            .find(|(_, d)| !(d.is_finite() && **d >= 0.0))
        {
            return bad(format!("duration {i} = {d} is not a non-negative number"));
        }
        let total: f64 = durations.iter().sum();
        if total > 600.0 {
            return bad(format!("total duration {total} s exceeds 600 s"));
        }
        let mut ends = Vec::with_capacity(durations.len());
        let mut acc = 0usize;
        for d in durations {
            acc += ((d / frame_dt).round() as usize).max(1);
            ends.push(acc);
        }
        Ok(ActionPlayer {
            start: *start,
            waypoints: waypoints.to_vec(),
            ends,
            settle_frames: (config.settle / frame_dt).round() as usize,
            frame: 0,
            last_safe: *start,
            aborted: false,
            blocked: 0,
            clamped: 0,
            first_collision: None,
            policy: config.policy,
        })
    }

    /// The frame at which waypoint `k` is reached (the last waypoint for `k` past the end).
    #[must_use]
    pub fn waypoint_frame(&self, k: usize) -> usize {
        self.ends[k.min(self.ends.len() - 1)] - 1
    }

    /// Frames of motion (excluding the settle time).
    #[must_use]
    pub fn motion_frames(&self) -> usize {
        self.ends.last().copied().unwrap_or(0)
    }

    /// All frames, settle time included.
    #[must_use]
    pub fn total_frames(&self) -> usize {
        self.motion_frames() + self.settle_frames
    }

    /// The interpolated (unchecked, unclamped) target of frame `frame` (frame 0 is the
    /// first step away from the start; frames past the end give the last waypoint).
    #[must_use]
    pub fn target_at(&self, frame: usize) -> Joints {
        let f = frame + 1;
        let Some(seg) = self.ends.iter().position(|&e| f <= e) else {
            return self.waypoints[self.waypoints.len() - 1];
        };
        let begin = if seg == 0 { 0 } else { self.ends[seg - 1] };
        let from = if seg == 0 {
            self.start
        } else {
            self.waypoints[seg - 1]
        };
        let to = self.waypoints[seg];
        let a = (f - begin) as f64 / (self.ends[seg] - begin) as f64;
        let mut q = [0.0; NUM_DOF];
        for i in 0..NUM_DOF {
            q[i] = from[i] + a * (to[i] - from[i]);
        }
        q
    }

    /// Whether every frame has been issued.
    #[must_use]
    pub fn is_done(&self) -> bool {
        self.frame >= self.total_frames()
    }

    /// The next frame's command, guard-checked; `None` once the action is over.
    ///
    /// # Errors
    /// Propagates guard errors (none for the finite poses this player holds).
    pub fn next_command(&mut self, guard: &CollisionGuard) -> Result<Option<FrameCommand>> {
        if self.is_done() {
            return Ok(None);
        }
        let frame = self.frame;
        self.frame += 1;
        if self.aborted {
            self.blocked += 1;
            return Ok(Some(FrameCommand {
                frame,
                target: self.last_safe,
                blocked: None,
                clamped: false,
            }));
        }
        let raw = self.target_at(frame);
        let (target, mask) = guard.model().limits().clamp(&raw)?;
        let clamped = !mask.is_empty();
        if clamped {
            self.clamped += 1;
        }
        match guard.first_collision(&target)? {
            None => {
                self.last_safe = target;
                Ok(Some(FrameCommand {
                    frame,
                    target,
                    blocked: None,
                    clamped,
                }))
            }
            Some(pair) => {
                self.blocked += 1;
                if self.first_collision.is_none() {
                    self.first_collision = Some((frame, pair.0, pair.1));
                }
                if self.policy == CollisionPolicy::Abort {
                    self.aborted = true;
                }
                Ok(Some(FrameCommand {
                    frame,
                    target: self.last_safe,
                    blocked: Some(pair),
                    clamped,
                }))
            }
        }
    }

    /// Frames whose target was withheld.
    #[must_use]
    pub fn blocked_frames(&self) -> usize {
        self.blocked
    }

    /// Frames whose target was clamped to the joint limits.
    #[must_use]
    pub fn clamped_frames(&self) -> usize {
        self.clamped
    }

    /// Whether a collision was predicted (the action counts as failed, §II-B).
    #[must_use]
    pub fn failed_by_collision(&self) -> bool {
        self.first_collision.is_some()
    }

    /// The first predicted collision: frame and link pair.
    #[must_use]
    pub fn first_collision(&self) -> Option<(usize, LinkId, LinkId)> {
        self.first_collision
    }
}

/// The outcome of one played action.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlaybackResult {
    /// The object observation before the action (in the origin passed in).
    pub start_object: [f64; OBSERVATION_LEN],
    /// The object observation after the action and the settle time.
    pub final_object: [f64; OBSERVATION_LEN],
    /// Frames stepped (motion + settle).
    pub frames: usize,
    /// Frames whose target was withheld by the guard.
    pub blocked_frames: usize,
    /// Whether the guard predicted a collision (the action is marked as not succeeding).
    pub failed_by_collision: bool,
    /// The first predicted collision: frame and link pair.
    pub first_collision: Option<(usize, LinkId, LinkId)>,
    /// Frames whose interpolated target was clamped to the joint limits.
    pub clamped_frames: usize,
    /// Largest |measured − commanded| joint error over the action, rad.
    pub max_tracking_error: f64,
}

/// Play one action in the simulated world and observe the object in `origin` (usually
/// [`World::robot_origin`]). The robot starts from wherever it is.
///
/// # Errors
/// As [`ActionPlayer::new`].
pub fn play_action(
    world: &mut World,
    guard: &CollisionGuard,
    waypoints: &[Joints],
    durations: &[f64],
    origin: &Origin,
    config: &PlaybackConfig,
) -> Result<PlaybackResult> {
    let start = world.commanded();
    let mut player = ActionPlayer::new(&start, waypoints, durations, world.frame_dt(), config)?;
    let start_object = world.box_observation(origin);
    let mut max_err: f64 = 0.0;
    while let Some(cmd) = player.next_command(guard)? {
        world.command(&cmd.target)?;
        world.step();
        let q = world.joint_angles();
        let sent = world.commanded();
        for i in 0..NUM_DOF {
            max_err = max_err.max((q[i] - sent[i]).abs());
        }
    }
    Ok(PlaybackResult {
        start_object,
        final_object: world.box_observation(origin),
        frames: player.total_frames(),
        blocked_frames: player.blocked_frames(),
        failed_by_collision: player.failed_by_collision(),
        first_collision: player.first_collision(),
        clamped_frames: player.clamped_frames(),
        max_tracking_error: max_err,
    })
}

/// Waypoints and durations from a demonstrated joint trajectory, the way a trained
/// left-to-right HMM's state means summarise it: the trajectory cut into `states` equal
/// time bins, the mean pose of each bin, and each bin's length as the duration to reach
/// its mean. For tests and examples that need an "HMM-like" action without the `hmm`
/// crate.
///
/// # Errors
/// [`Error::BadAction`] if `states` is 0 or exceeds the trajectory length.
pub fn bin_means(
    trajectory: &[Joints],
    states: usize,
    frame_dt: f64,
) -> Result<(Vec<Joints>, Vec<f64>)> {
    if states == 0 || states > trajectory.len() {
        return Err(Error::BadAction {
            reason: format!(
                "{states} states for a trajectory of {} frames",
                trajectory.len()
            ),
        });
    }
    let n = trajectory.len();
    let mut means = Vec::with_capacity(states);
    let mut durations = Vec::with_capacity(states);
    for s in 0..states {
        let (a, b) = (s * n / states, (s + 1) * n / states);
        let mut m = [0.0; NUM_DOF];
        for q in &trajectory[a..b] {
            for i in 0..NUM_DOF {
                m[i] += q[i];
            }
        }
        for v in &mut m {
            *v /= (b - a) as f64;
        }
        means.push(m);
        durations.push((b - a) as f64 * frame_dt);
    }
    Ok((means, durations))
}

#[cfg(test)]
mod tests {
    // 1.5708 below is the DESIGN table's rounded value (limits, hanging arms), not π/2.
    #![allow(clippy::approx_constant)]
    use super::*;
    use crate::model::RobotModel;
    use crate::scene::Scene;
    use approx::assert_relative_eq;

    const DT: f64 = 1.0 / 120.0;

    fn model() -> RobotModel {
        RobotModel::from_urdf_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/hoap2.urdf"
        ))
        .unwrap()
    }

    #[test]
    fn interpolates_linearly_between_waypoints() {
        let start = [0.0; NUM_DOF];
        let a = [0.1; NUM_DOF];
        let b = [0.3; NUM_DOF];
        let p = ActionPlayer::new(
            &start,
            &[a, b],
            &[0.1, 0.05],
            DT,
            &PlaybackConfig::default(),
        )
        .unwrap();
        assert_eq!(p.motion_frames(), 12 + 6);
        assert_eq!(p.total_frames(), 18 + 120);
        assert_relative_eq!(p.target_at(5)[0], 0.1 * 6.0 / 12.0, epsilon = 1e-12);
        assert_relative_eq!(p.target_at(11)[3], 0.1, epsilon = 1e-12);
        assert_relative_eq!(p.target_at(14)[8], 0.1 + 0.2 * 3.0 / 6.0, epsilon = 1e-12);
        assert_eq!(p.target_at(17), b);
        assert_eq!(p.target_at(500), b);
    }

    #[test]
    fn bad_actions_are_errors() {
        let c = PlaybackConfig::default();
        let s = [0.0; NUM_DOF];
        assert!(ActionPlayer::new(&s, &[], &[], DT, &c).is_err());
        assert!(ActionPlayer::new(&s, &[s], &[1.0, 1.0], DT, &c).is_err());
        assert!(ActionPlayer::new(&s, &[s], &[-1.0], DT, &c).is_err());
        assert!(ActionPlayer::new(&s, &[s], &[f64::NAN], DT, &c).is_err());
        assert!(ActionPlayer::new(&s, &[s], &[1e4], DT, &c).is_err());
        assert!(ActionPlayer::new(&s, &[s], &[1.0], 0.0, &c).is_err());
        let mut w = s;
        w[2] = f64::INFINITY;
        assert!(matches!(
            ActionPlayer::new(&s, &[w], &[1.0], DT, &c),
            Err(Error::NonFiniteTarget { dof: 2, .. })
        ));
        assert!(PlaybackConfig::builder().settle(-1.0).build().is_err());
    }

    /// Hands folded into each other halfway through: the player withholds the target,
    /// keeps the last safe pose to the end and reports the collision (§II-B).
    #[test]
    fn colliding_target_is_held_and_the_action_fails() {
        let m = model();
        let guard = CollisionGuard::new(&m);
        let rest = [
            0.0, 1.5708, 0.1745, 0.0, -0.4363, 1.5708, -0.1745, 0.0, -0.4363,
        ];
        let crossed = [0.0, 0.0, 0.0, 1.5708, -1.45, 0.0, 0.0, -1.5708, -1.45];
        assert!(!guard.is_free(&crossed));
        let config = PlaybackConfig::builder().settle(0.1).build().unwrap();
        let mut p = ActionPlayer::new(&rest, &[crossed, rest], &[1.0, 1.0], DT, &config).unwrap();
        let mut sent = Vec::new();
        while let Some(c) = p.next_command(&guard).unwrap() {
            assert!(
                guard.is_free(&c.target),
                "a colliding pose was sent at frame {}",
                c.frame
            );
            sent.push(c);
        }
        assert!(p.failed_by_collision());
        let (f, a, b) = p.first_collision().unwrap();
        assert!(f > 0 && f < 120, "{f}");
        assert!(a < b);
        let held = sent[f].target;
        assert_eq!(held, sent[f - 1].target, "holds the previous pose");
        assert!(
            sent[f..].iter().all(|c| c.target == held),
            "aborted: nothing more replayed"
        );
        assert_eq!(p.blocked_frames(), sent.len() - f);
    }

    #[test]
    fn skip_policy_resumes_when_targets_are_free_again() {
        let m = model();
        let guard = CollisionGuard::new(&m);
        let rest = [
            0.0, 1.5708, 0.1745, 0.0, -0.4363, 1.5708, -0.1745, 0.0, -0.4363,
        ];
        let crossed = [0.0, 0.0, 0.0, 1.5708, -1.45, 0.0, 0.0, -1.5708, -1.45];
        let config = PlaybackConfig::builder()
            .settle(0.0)
            .policy(CollisionPolicy::Skip)
            .build()
            .unwrap();
        let mut p = ActionPlayer::new(&rest, &[crossed, rest], &[1.0, 1.0], DT, &config).unwrap();
        let mut last = None;
        while let Some(c) = p.next_command(&guard).unwrap() {
            last = Some(c);
        }
        assert!(p.failed_by_collision());
        assert!(p.blocked_frames() < p.total_frames());
        let last = last.unwrap().target;
        for i in 0..NUM_DOF {
            assert_relative_eq!(last[i], rest[i], epsilon = 1e-12);
        }
    }

    #[test]
    fn out_of_limit_waypoints_are_clamped_before_sending() {
        let m = model();
        let guard = CollisionGuard::new(&m);
        let rest = [
            0.0, 1.5708, 0.1745, 0.0, -0.4363, 1.5708, -0.1745, 0.0, -0.4363,
        ];
        let mut w = rest;
        w[4] = 1.0; // beyond the elbow's +0.01745
        let mut p = ActionPlayer::new(&rest, &[w], &[0.5], DT, &PlaybackConfig::default()).unwrap();
        while let Some(c) = p.next_command(&guard).unwrap() {
            assert!(m.limits().contains(&c.target));
        }
        assert!(p.clamped_frames() > 0);
    }

    #[test]
    fn play_action_moves_the_robot_and_reports_the_object() {
        let scene = Scene::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/scenes/lab.json"
        ))
        .unwrap();
        let m = model();
        let guard = CollisionGuard::new(&m);
        let mut world = World::new(&scene, &m).unwrap();
        let rest = world.rest_pose();
        let mut up = rest;
        up[5] = 0.6; // right arm forward, above the table
        let origin = world.robot_origin();
        let r = play_action(
            &mut world,
            &guard,
            &[up, rest],
            &[0.6, 0.6],
            &origin,
            &PlaybackConfig::builder().settle(0.2).build().unwrap(),
        )
        .unwrap();
        assert!(!r.failed_by_collision);
        assert_eq!(r.frames, 72 + 72 + 24);
        assert!(r.max_tracking_error < 0.05, "{}", r.max_tracking_error);
        assert_relative_eq!(r.start_object[0], 0.175, epsilon = 1e-3);
        let q = world.joint_angles();
        assert!((q[5] - rest[5]).abs() < 0.01);
    }

    #[test]
    fn bin_means_summarise_a_trajectory() {
        let traj: Vec<Joints> = (0..100).map(|k| [f64::from(k); NUM_DOF]).collect();
        let (m, d) = bin_means(&traj, 10, DT).unwrap();
        assert_eq!(m.len(), 10);
        assert_relative_eq!(m[0][0], 4.5);
        assert_relative_eq!(m[9][3], 94.5);
        assert_relative_eq!(d.iter().sum::<f64>(), 100.0 * DT, epsilon = 1e-12);
        assert!(bin_means(&traj, 0, DT).is_err());
        assert!(bin_means(&traj, 101, DT).is_err());
    }
}
