//! The robot's world: the HOAP-2 at its table with the box, stepped at 120 Hz.

use std::path::Path;

use nalgebra::{Isometry3, Vector3};

use crate::convert::pose_from_parry;
use crate::error::{Error, Result};
use crate::model::{LinkId, RobotModel};
use crate::physics::Station;
use crate::scene::Scene;
use vocabulary::{Dof, DofMask, JointLimits, Joints, NUM_DOF};
use vocabulary::{OBSERVATION_LEN, Origin};

/// What happened to one joint command.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CommandReport {
    /// The set-point actually sent to the motors.
    pub sent: Joints,
    /// DOF whose target was outside the joint limits and was clamped.
    pub clamped: DofMask,
    /// DOF whose target moved faster than the motor's maximum speed (5 rad/s) from the
    /// previous set-point; the set-point moves at that speed instead (a servo's slew limit).
    pub rate_limited: DofMask,
}

/// A joint-level robot interface that the simulator implements and a real HOAP-2 driver
/// could implement the same way.
pub trait RobotDriver {
    /// Send a target pose. Targets outside the joint limits are clamped (reported, the
    /// out-of-range value is never sent); non-finite targets are refused.
    ///
    /// # Errors
    /// [`Error::NonFiniteTarget`] (nothing is sent).
    fn command(&mut self, target: &Joints) -> Result<CommandReport>;

    /// Let `dt` seconds pass.
    ///
    /// # Errors
    /// [`Error::BadTimeStep`] if the driver cannot advance by `dt`.
    fn step(&mut self, dt: f64) -> Result<()>;

    /// The robot's measured state.
    fn observe(&self) -> RobotState;

    /// The joint limits commands are clamped to.
    fn limits(&self) -> &JointLimits;
}

/// Measured state of the robot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RobotState {
    /// Time since start, s.
    pub time: f64,
    /// Measured joint angles.
    pub joints: Joints,
    /// The last set-point sent.
    pub commanded: Joints,
}

/// Below these speeds (m/s, rad/s) for [`REST_FRAMES`] frames in a row, every body of the
/// world counts as at rest: a freshly built world settles there within about 30 frames and
/// then only creeps by floating-point noise (≈ 4 µm/s, 3e-5 rad/s).
const REST_SPEEDS: (f64, f64) = (1e-4, 1e-3);
const REST_FRAMES: u32 = 60;

/// The simulated robot, its table and the box.
///
/// A world at rest whose set-point holds is not simulated: [`World::step`] lets the frame
/// pass (time advances, the state stays bit for bit). Nothing can move it — the motors hold
/// their set-point, the box rests on the table or in a still grip — and stepping it would only
/// add rapier's floating-point creep. Any command that moves the set-point, any reset and any
/// teleport wakes it. [`World::set_rest_skip`] turns this off.
pub struct World {
    station: Station,
    model: RobotModel,
    scene: Scene,
    /// Frames in a row that ended with every body at rest.
    frames_at_rest: u32,
    rest_skip: bool,
    origin: Origin,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("scene", &self.scene.source())
            .field("frame", &self.station.frame)
            .finish_non_exhaustive()
    }
}

impl World {
    /// Build the robot's world from a scene and the robot model.
    ///
    /// # Errors
    /// [`Error::Physics`] if rapier refuses a joint (not expected for a validated model).
    pub fn new(scene: &Scene, model: &RobotModel) -> Result<Self> {
        let station = Station::build(&scene.physics, &scene.box_spec, &scene.robot, model, false)?;
        let origin = Origin::uniform(station.base, 1.0).map_err(|e| Error::Config {
            field: "robot.base",
            reason: e.to_string(),
        })?;
        Ok(World {
            origin,
            station,
            model: model.clone(),
            scene: scene.clone(),
            frames_at_rest: 0,
            rest_skip: true,
        })
    }

    /// Load a scene file and the URDF it names, and build the world.
    ///
    /// # Errors
    /// Scene and URDF errors naming the file and element.
    pub fn from_scene_file(path: impl AsRef<Path>) -> Result<Self> {
        let scene = Scene::from_file(path)?;
        let model = RobotModel::from_urdf_file(scene.urdf_path())?;
        World::new(&scene, &model)
    }

    /// The robot model.
    #[must_use]
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The scene.
    #[must_use]
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Frame period, s (1/120).
    #[must_use]
    pub fn frame_dt(&self) -> f64 {
        self.station.frame_dt
    }

    /// Frames stepped since construction.
    #[must_use]
    pub fn frame(&self) -> u64 {
        self.station.frame
    }

    /// Simulated time since construction, s.
    #[must_use]
    pub fn time(&self) -> f64 {
        self.station.frame as f64 * self.station.frame_dt
    }

    /// The robot origin O_r (base frame in O_v, scale 1).
    #[must_use]
    pub fn robot_origin(&self) -> Origin {
        self.origin
    }

    /// The resting pose from the scene.
    #[must_use]
    pub fn rest_pose(&self) -> Joints {
        self.scene.robot.rest_pose
    }

    /// Send a target pose (see [`RobotDriver::command`]).
    ///
    /// # Errors
    /// [`Error::NonFiniteTarget`]; nothing is sent.
    pub fn command(&mut self, target: &Joints) -> Result<CommandReport> {
        let (clamped_q, clamped) = self.model.limits().clamp(target)?;
        let prev = *self.station.target();
        let mut sent = clamped_q;
        let mut rate_limited = DofMask::EMPTY;
        let body = &self.station.body;
        for i in 0..NUM_DOF {
            let max = body.max_speed[i] * self.station.frame_dt;
            let d = sent[i] - prev[i];
            if d.abs() > max {
                sent[i] = prev[i] + max.copysign(d);
                rate_limited.insert(Dof::ALL[i]);
            }
        }
        self.station.set_target(&sent);
        Ok(CommandReport {
            sent,
            clamped,
            rate_limited,
        })
    }

    /// Keep the current set-point for the next frame.
    pub fn hold(&mut self) {
        self.station.hold();
    }

    /// Advance one frame (1/120 s, all substeps); a world at rest with its set-point held
    /// lets the frame pass without simulating it (see [`World`]).
    pub fn step(&mut self) {
        if self.is_resting() {
            self.station.frame += 1;
            return;
        }
        self.station.step_frame(&mut |_| {});
        let (v, w) = self.max_speeds();
        self.frames_at_rest = if v < REST_SPEEDS.0 && w < REST_SPEEDS.1 {
            self.frames_at_rest.saturating_add(1)
        } else {
            0
        };
    }

    /// Whether a world at rest skips its frames (on by default); off, every frame is
    /// simulated (for benchmarks of the physics, or to watch the creep).
    pub fn set_rest_skip(&mut self, on: bool) {
        self.rest_skip = on;
    }

    /// Whether the last [`World::step`] was skipped or would be: the world has been at rest
    /// long enough and its set-point holds.
    #[must_use]
    pub fn is_resting(&self) -> bool {
        self.rest_skip && self.frames_at_rest >= REST_FRAMES && self.station.is_holding()
    }

    /// The fastest any simulated body (robot links and box) moves: (linear m/s, angular
    /// rad/s), for deciding that the world is at rest.
    #[must_use]
    pub fn max_speeds(&self) -> (f64, f64) {
        let bodies = &self.station.world.bodies;
        let handles = self.station.body.bodies.iter().map(|&(_, h)| h);
        handles
            .chain(std::iter::once(self.station.boxb.handle))
            .filter_map(|h| bodies.get(h))
            .fold((0.0, 0.0), |(v, w), rb| {
                (
                    v.max(f64::from(rb.linvel().length())),
                    w.max(f64::from(rb.angvel().length())),
                )
            })
    }

    /// Measured joint angles.
    #[must_use]
    pub fn joint_angles(&self) -> Joints {
        self.station.body.joint_angles(&self.station.world)
    }

    /// Measured joint speeds, rad/s.
    #[must_use]
    pub fn joint_velocities(&self) -> Joints {
        self.station.body.joint_velocities(&self.station.world)
    }

    /// The current motor set-point.
    #[must_use]
    pub fn commanded(&self) -> Joints {
        *self.station.target()
    }

    /// Put the box back at its start, at rest (the human's job in the paper, footnote 4).
    pub fn reset_box(&mut self) {
        self.station.boxb.reset(&mut self.station.world);
        self.frames_at_rest = 0;
    }

    /// Start over: robot at its rest pose, box at its start, time 0 — a freshly built
    /// world, so that what happens next does not depend on what happened before (solver
    /// caches included). Between attempts in the paper's sense use [`World::reset_box`].
    ///
    /// # Errors
    /// [`Error::Physics`] if rapier refuses a joint (not expected: it accepted them once).
    pub fn reset(&mut self) -> Result<()> {
        let rest_skip = self.rest_skip;
        *self = World::new(&self.scene, &self.model)?;
        self.rest_skip = rest_skip;
        Ok(())
    }

    /// Start over as [`World::reset`] does, with the box put back the way a human does it
    /// (the paper's footnote 4): displaced from its start by the scene's
    /// [`crate::ResetNoise`] — Gaussian X and Y offsets and a yaw offset, each cut at
    /// 2.5 σ — drawn from `seed`, at rest on the table. Without `reset_noise` in the scene it
    /// is [`World::reset`]. Returns the offset `[dx m, dy m, dyaw rad]` in the robot's base
    /// frame.
    ///
    /// # Errors
    /// As [`World::reset`].
    pub fn reset_imprecise(&mut self, seed: u64) -> Result<[f64; 3]> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let Some(noise) = self.scene.robot.reset_noise else {
            self.reset()?;
            return Ok([0.0; 3]);
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut draw = |sigma: f64| {
            let z: f64 = StandardNormal.sample(&mut rng);
            sigma * z.clamp(-2.5, 2.5)
        };
        let offset = [
            draw(noise.position_sigma_m),
            draw(noise.position_sigma_m),
            draw(noise.yaw_sigma_deg.to_radians()),
        ];
        self.reset_with_offset(offset)?;
        Ok(offset)
    }

    /// Start over as [`World::reset`] does, with the box at rest displaced from its start by
    /// `[dx m, dy m, dyaw rad]` in the robot's base frame (the table plane).
    ///
    /// # Errors
    /// As [`World::reset`]; [`Error::Config`] if the offset is not finite.
    pub fn reset_with_offset(&mut self, offset: [f64; 3]) -> Result<()> {
        if offset.iter().any(|v| !v.is_finite()) {
            return Err(Error::Config {
                field: "box offset",
                reason: format!("must be finite, got {offset:?}"),
            });
        }
        self.reset()?;
        let base = self.station.base;
        let local = base.inverse() * self.station.boxb.start;
        let moved = Isometry3::new(
            local.translation.vector + Vector3::new(offset[0], offset[1], 0.0),
            Vector3::new(0.0, 0.0, offset[2]),
        ) * local.rotation;
        self.station
            .boxb
            .place(&mut self.station.world, &(base * moved));
        Ok(())
    }

    /// Move the robot to `q` at rest instantly (clamped to the limits), set-point = `q`.
    /// For tests and scenario set-up; normal motion goes through [`World::command`].
    ///
    /// # Errors
    /// [`Error::NonFiniteTarget`].
    pub fn set_joint_angles(&mut self, q: &Joints) -> Result<DofMask> {
        let (q, mask) = self.model.limits().clamp(q)?;
        self.station.reset_body(&q);
        self.frames_at_rest = 0;
        Ok(mask)
    }

    /// The box's pose in O_v.
    #[must_use]
    pub fn box_pose(&self) -> Isometry3<f64> {
        self.station.boxb.pose(&self.station.world)
    }

    /// The box's start pose in O_v.
    #[must_use]
    pub fn box_start(&self) -> Isometry3<f64> {
        self.station.boxb.start
    }

    /// The box as `[X, Y, Z, θx, θy, θz, σx, σy, σz]` relative to `origin` (σ = size
    /// relative to the scene's box, divided by the origin's scale; see [`vocabulary::Origin::observe`]).
    #[must_use]
    pub fn box_observation(&self, origin: &Origin) -> [f64; OBSERVATION_LEN] {
        origin.observe(&self.box_pose(), &Vector3::repeat(1.0))
    }

    /// Poses (O_v) of every robot collision box as rapier has them.
    #[must_use]
    pub fn collider_poses(&self) -> Vec<(LinkId, Isometry3<f64>)> {
        let w = &self.station.world;
        self.station
            .body
            .colliders
            .iter()
            .filter_map(|&(l, h)| {
                w.colliders
                    .get(h)
                    .map(|c| (l, pose_from_parry(c.position())))
            })
            .collect()
    }

    /// Poses (O_v) of the simulated bodies' frames (pelvis, torso, shoulder links, upper
    /// arms, forearms).
    #[must_use]
    pub fn body_poses(&self) -> Vec<(LinkId, Isometry3<f64>)> {
        self.station.body.body_poses(&self.station.world)
    }

    /// The dynamic state as bytes (poses, velocities, joint coordinates), for determinism
    /// checks: the same scene and the same commands give the same bytes.
    #[must_use]
    pub fn state_bytes(&self) -> Vec<u8> {
        self.station.state_bytes(&[])
    }
}

impl RobotDriver for World {
    fn command(&mut self, target: &Joints) -> Result<CommandReport> {
        World::command(self, target)
    }

    fn step(&mut self, dt: f64) -> Result<()> {
        let frame_dt = self.station.frame_dt;
        let n = dt / frame_dt;
        let k = n.round();
        if !(dt.is_finite() && k >= 1.0 && (n - k).abs() < 1e-6 && k < 1e9) {
            return Err(Error::BadTimeStep { dt, frame_dt });
        }
        for _ in 0..(k as u64) {
            World::step(self);
        }
        Ok(())
    }

    fn observe(&self) -> RobotState {
        RobotState {
            time: self.time(),
            joints: self.joint_angles(),
            commanded: self.commanded(),
        }
    }

    fn limits(&self) -> &JointLimits {
        self.model.limits()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision_guard::CollisionGuard;
    use std::f64::consts::PI;

    fn lab() -> (Scene, RobotModel) {
        let scene = Scene::from_file(crate::scene::tests::lab_path()).unwrap();
        let model = RobotModel::from_urdf_file(scene.urdf_path()).unwrap();
        (scene, model)
    }

    #[test]
    fn an_imprecise_reset_is_seeded_bounded_and_leaves_the_box_resting_on_the_table() {
        let (mut scene, model) = lab();
        scene.robot.reset_noise = None;
        let mut exact = World::new(&scene, &model).unwrap();
        assert_eq!(exact.reset_imprecise(7).unwrap(), [0.0; 3]);
        let d = exact.box_pose().translation.vector - exact.box_start().translation.vector;
        assert!(d.norm() < 1e-6, "put back exactly (to f32): {d:?}");

        scene.robot.reset_noise = Some(crate::ResetNoise {
            position_sigma_m: 0.01,
            yaw_sigma_deg: 4.0,
        });
        let mut world = World::new(&scene, &model).unwrap();
        let mut offsets = Vec::new();
        for seed in 0..40 {
            let o = world.reset_imprecise(seed).unwrap();
            assert!(
                o[0].abs() <= 0.025 + 1e-12 && o[1].abs() <= 0.025 + 1e-12,
                "{o:?}"
            );
            assert!(o[2].abs() <= 10f64.to_radians() + 1e-12, "{o:?}");
            // The box is where the offset says, in the robot's base frame.
            let base = world.station.base;
            let local = base.inverse() * world.box_pose();
            let start = base.inverse() * world.box_start();
            let d = local.translation.vector - start.translation.vector;
            assert!(
                (d.x - o[0]).abs() < 1e-6 && (d.y - o[1]).abs() < 1e-6,
                "{d:?} {o:?}"
            );
            assert!(d.z.abs() < 1e-6, "the box stays at table height: {d:?}");
            offsets.push(o);
        }
        // Seeded: the same seed puts it back the same way; different seeds differ.
        assert_eq!(world.reset_imprecise(3).unwrap(), offsets[3]);
        assert_ne!(offsets[3], offsets[4]);
        // The spread is the configured one (40 draws: within a factor of 2).
        let sd = (offsets.iter().map(|o| o[0] * o[0]).sum::<f64>() / 40.0).sqrt();
        assert!((0.005..0.02).contains(&sd), "X offset s.d. {sd}");
        // At rest on the table: a second of physics barely moves it.
        world.reset_imprecise(5).unwrap();
        let before = world.box_pose();
        for _ in 0..120 {
            world.step();
        }
        let after = world.box_pose();
        assert!(
            (after.translation.vector - before.translation.vector).norm() < 0.003,
            "{before:?} -> {after:?}"
        );
    }

    /// What the robot node relies on to stop simulating a world nobody acts on: held at its
    /// rest pose, the lab world comes to rest within a second, and an idle frame then
    /// changes nothing but the time.
    #[test]
    fn a_held_world_comes_to_rest_and_an_idle_frame_changes_nothing_but_time() {
        let (scene, model) = lab();
        let mut w = World::new(&scene, &model).unwrap();
        let mut still = 0;
        for _ in 0..120 {
            w.hold();
            w.step();
            let (v, a) = w.max_speeds();
            still = if v < 1e-4 && a < 1e-3 { still + 1 } else { 0 };
        }
        assert!(still >= 60, "at rest only for the last {still} frames");
        // At rest and held: frames pass, nothing is simulated, the state stays bit for bit.
        assert!(w.is_resting());
        let (before, frame) = (w.state_bytes(), w.frame());
        for _ in 0..10 {
            w.hold();
            w.step();
        }
        assert_eq!(w.state_bytes(), before);
        assert_eq!(w.frame(), frame + 10);
        // A command to the same pose still holds.
        let q = w.commanded();
        w.command(&q).unwrap();
        w.step();
        assert_eq!(w.state_bytes(), before);
        // One that moves wakes the world (in open space: at the table a hanging hand that
        // swings forward meets its near edge).
        let mut free = open_space();
        for _ in 0..120 {
            free.hold();
            free.step();
        }
        assert!(free.is_resting());
        let q = free.commanded();
        let mut moved = q;
        moved[1] -= 0.03;
        free.command(&moved).unwrap();
        assert!(!free.is_resting());
        for _ in 0..60 {
            free.step();
        }
        assert!(
            (free.joint_angles()[1] - moved[1]).abs() < 0.01,
            "{:?} -> {:?}",
            q,
            free.joint_angles()
        );
        // Off: every frame is simulated, and the creep shows.
        let mut awake = World::new(&scene, &model).unwrap();
        awake.set_rest_skip(false);
        for _ in 0..120 {
            awake.step();
        }
        assert!(!awake.is_resting());
        let before = awake.state_bytes();
        awake.step();
        assert_ne!(
            awake.state_bytes(),
            before,
            "a simulated frame changes the bits"
        );
    }

    /// The lab with the table and box moved out of the arms' way.
    fn open_space() -> World {
        let (mut scene, model) = lab();
        scene.robot.table.top_center[0] = 5.0;
        scene.robot.box_start.xyz[0] = 5.0;
        World::new(&scene, &model).unwrap()
    }

    /// The tracking bound stated in the README: free motion at up to ~2 rad/s (every DOF at
    /// once, waist included) stays within 0.01 rad (0.57°) of the set-point at every
    /// 120 Hz frame; holding the rest pose, within 0.006 rad.
    #[test]
    fn motors_track_within_the_stated_bound() {
        let mut w = open_space();
        let rest = w.rest_pose();
        let mut hold: f64 = 0.0;
        for _ in 0..60 {
            w.step();
        }
        let q = w.joint_angles();
        for i in 0..NUM_DOF {
            hold = hold.max((q[i] - rest[i]).abs());
        }
        assert!(hold < 0.006, "rest-pose sag {hold}");
        let mut worst: f64 = 0.0;
        for k in 0..240 {
            let t = f64::from(k) / 120.0;
            let s = 1.0 - (PI * t).cos(); // 0 → 2 → 0 over 2 s, peak rate π rad/s per unit
            let mut tgt = rest;
            tgt[0] = 0.2 * s;
            tgt[1] = rest[1] - 0.6 * s;
            tgt[2] = rest[2] + 0.3 * s;
            tgt[3] = 0.4 * s;
            tgt[4] = rest[4] - 0.5 * s;
            tgt[5] = rest[5] - 0.6 * s;
            tgt[6] = rest[6] - 0.3 * s;
            tgt[7] = -0.4 * s;
            tgt[8] = rest[8] - 0.5 * s;
            let r = w.command(&tgt).unwrap();
            assert!(r.clamped.is_empty() && r.rate_limited.is_empty());
            w.step();
            let q = w.joint_angles();
            for i in 0..NUM_DOF {
                worst = worst.max((q[i] - tgt[i]).abs());
            }
        }
        println!("tracking: hold {hold:.5} rad, moving {worst:.5} rad");
        assert!(worst < 0.01, "tracking error {worst} rad");
    }

    #[test]
    fn targets_outside_limits_are_clamped_and_reported_never_sent() {
        let mut w = open_space();
        let mut tgt = w.rest_pose();
        tgt[4] = 1.0; // elbow beyond its +0.01745 limit
        tgt[2] = -0.5; // left roll below −0.0175
        let r = w.command(&tgt).unwrap();
        assert!(r.clamped.contains(Dof::LeftElbow) && r.clamped.contains(Dof::LeftShoulderRoll));
        assert_eq!(r.clamped.count(), 2);
        let lim = *w.model().limits();
        assert!(
            lim.contains(&w.commanded()),
            "only in-limit set-points are sent"
        );
        for _ in 0..240 {
            w.command(&tgt).unwrap();
            w.step();
        }
        let q = w.joint_angles();
        assert!(q[4] <= lim.upper()[4] + 0.01, "{}", q[4]);
        assert!(q[2] >= lim.lower()[2] - 0.01, "{}", q[2]);
        let before = w.commanded();
        tgt[1] = f64::NAN;
        assert!(matches!(
            w.command(&tgt),
            Err(Error::NonFiniteTarget { dof: 1, .. })
        ));
        assert_eq!(w.commanded(), before, "nothing sent on a refused command");
    }

    #[test]
    fn fast_targets_are_rate_limited_to_the_motor_speed() {
        let mut w = open_space();
        let mut tgt = w.rest_pose();
        tgt[1] -= 1.0;
        let r = w.command(&tgt).unwrap();
        assert!(r.rate_limited.contains(Dof::LeftShoulderPitch));
        let step = (w.commanded()[1] - w.rest_pose()[1]).abs();
        assert!((step - 5.0 / 120.0).abs() < 1e-6, "{step}");
    }

    #[test]
    fn same_commands_give_identical_state_bytes() {
        let (scene, model) = lab();
        let run = || {
            let mut w = World::new(&scene, &model).unwrap();
            let mut tgt = w.rest_pose();
            for k in 0..90 {
                tgt[1] -= 0.004;
                tgt[5] -= 0.004;
                tgt[0] = 0.001 * f64::from(k);
                w.command(&tgt).unwrap();
                w.step();
            }
            w.reset_box();
            w.step();
            w.state_bytes()
        };
        let a = run();
        assert!(!a.is_empty());
        assert_eq!(a, run());
    }

    #[test]
    fn reset_box_restores_the_start_at_rest() {
        let from_file = World::from_scene_file(crate::scene::tests::lab_path()).unwrap();
        let d = from_file.box_start().translation.vector - from_file.box_pose().translation.vector;
        assert!(d.norm() < 1e-6);
        let mut w = open_space();
        let start = w.box_pose();
        for _ in 0..30 {
            w.step();
        }
        w.reset_box();
        assert_eq!(w.box_pose(), start);
        let o = w.box_observation(&w.robot_origin());
        assert!((o[0] - 5.0).abs() < 1e-6 && o[6] == 1.0);
    }

    #[test]
    fn driver_steps_whole_frames_only() {
        let mut w = open_space();
        RobotDriver::step(&mut w, 0.25).unwrap();
        assert_eq!(w.frame(), 30);
        assert!(matches!(
            RobotDriver::step(&mut w, 0.001),
            Err(Error::BadTimeStep { .. })
        ));
        assert!(RobotDriver::step(&mut w, f64::NAN).is_err());
        let s = w.observe();
        assert!((s.time - 0.25).abs() < 1e-12);
    }

    mod props {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(48))]
            /// The guard's forward kinematics places every box exactly where rapier's
            /// multibody puts the corresponding collider.
            #[test]
            fn guard_fk_matches_rapier_link_poses(u in proptest::array::uniform9(0.0f64..1.0)) {
                let mut w = open_space();
                let lim = *w.model().limits();
                let mut q = [0.0; NUM_DOF];
                for i in 0..NUM_DOF {
                    q[i] = lim.lower()[i] + u[i] * (lim.upper()[i] - lim.lower()[i]);
                }
                w.set_joint_angles(&q).unwrap();
                let measured = w.joint_angles();
                for i in 0..NUM_DOF {
                    prop_assert!((measured[i] - q[i]).abs() < 1e-5);
                }
                let guard = CollisionGuard::new(w.model());
                let base = *w.robot_origin().pose();
                let boxes = guard.posed_boxes(&q);
                let colliders = w.collider_poses();
                prop_assert_eq!(boxes.len(), colliders.len());
                // Same boxes per link, in the same order within each link.
                let by_link = |l: LinkId| colliders.iter().filter(move |(c, _)| *c == l).map(|(_, p)| *p);
                let mut pairs = Vec::new();
                for l in LinkId::ALL {
                    let g: Vec<_> = boxes.iter().filter(|b| b.0 == l).map(|b| b.1).collect();
                    let r: Vec<_> = by_link(l).collect();
                    prop_assert_eq!(g.len(), r.len());
                    pairs.extend(g.into_iter().zip(r).map(|(g, r)| (l, g, r)));
                }
                for (gl, gp, rp) in &pairs {
                    let gp = base * gp;
                    let dt = (gp.translation.vector - rp.translation.vector).norm();
                    let dr = gp.rotation.angle_to(&rp.rotation);
                    prop_assert!(dt < 1e-5, "{gl}: {dt} m");
                    prop_assert!(dr < 1e-4, "{gl}: {dr} rad");
                }
            }
        }
    }
}
