//! The simulated teacher (DESIGN.md "One box, two bodies"): the robot's kinematic chain
//! scaled to adult size, standing at its own table with its own copy of the box, performing
//! scripted demonstrations with human variation, and emitting what a motion-capture system
//! would — the 9 joint angles (already in robot DOF space) and the box's pose, every 120 Hz
//! frame, each with a capture timestamp.
//!
//! # Body and hands
//!
//! The arms are the robot's chain ×[`crate::TeacherSpec::scale`], driven by position
//! motors and gravity-compensated (as a human's motor control is). The hands are not the
//! robot's 5 cm mittens but **claws**: a palm plate with a fixed finger pad on the inner
//! side and a thumb pad on the outer side that slides to pinch, held level by a wrist. The
//! wrist and fingers are the human DOF that the 9 robot angles do not capture — which is why
//! the teacher can lift the box with one hand (pinch) and the robot cannot. Every box
//! outcome comes from the teacher's own physics: nothing moves the box but contacts.
//!
//! # Demonstrations
//!
//! Each [`ActionKind`] is a short script of keyframes: wrist targets relative to the box
//! (solved by inverse kinematics, with the instructor's posture as the null-space
//! reference), wrist yaw and grip. Human variation per demonstration, seeded
//! (`rand_chacha`):
//!
//! | variation | value |
//! |---|---|
//! | speed | instructor speed × U(0.9, 1.1), clamped to 0.7–1.3 |
//! | amplitude (push distance, lift height) | instructor amplitude × U(0.92, 1.08) |
//! | joint noise | N(0, instructor `noise_deg`) per DOF per keyframe, in the posture; keyframes that touch the box keep their hand target (the noise goes into the arm's redundancy) |
//! | sloppy (probability `sloppy_probability`) | 3× noise on free keyframes, ±30 % uneven segment timing, one hesitation of 0.3–0.6 s |
//!
//! Interpolation between keyframes is smoothstep (zero velocity at each keyframe), with a
//! still lead-in of 0.3 s and a still tail of 0.6 s so that variance-based segmentation
//! (paper §II-A) sees the start and end.

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rapier3d::prelude::*;

use crate::convert::{pose_from_parry, pose_to_parry};
use crate::error::{Error, Result};
use crate::ik::{Goal, solve};
use crate::model::{LinkId, RobotModel};
use crate::physics::Station;
use crate::scene::Scene;
use vocabulary::{Dof, Joints, NUM_DOF};
use vocabulary::{OBSERVATION_LEN, Origin};

mod action;
mod claw;
mod instructor;
mod script;

pub use action::{Action, ActionKind, VARIANTS};
use claw::{Claw, build_claw, update_hands};
pub use instructor::{Instructor, InstructorBuilder};

/// One motion-capture frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MocapFrame {
    /// Frame number within the demonstration, from 0.
    pub seq: u64,
    /// Capture time of the joint angles, s (the caller's time base).
    pub joint_time: f64,
    /// The teacher's 9 joint angles in robot DOF order, radians (already extracted: the
    /// `retarget` crate's linear map applies as to any joint stream).
    pub joints: Joints,
    /// Capture time of the object pose, s.
    pub object_time: f64,
    /// The box's pose in O_v.
    pub object_pose: Isometry3<f64>,
}

/// A recorded demonstration with its ground truth.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Demonstration {
    /// The scripted action (ground truth for scoring experiments).
    pub action: Action,
    /// Hands used.
    pub hands: u8,
    /// Who demonstrated.
    pub instructor: String,
    /// The seed of its variation.
    pub seed: u64,
    /// Speed factor used.
    pub speed: f64,
    /// Amplitude factor used.
    pub amplitude: f64,
    /// Whether it was a sloppy one.
    pub sloppy: bool,
    /// Largest inverse-kinematics error over the keyframes that have a hand target, m (a
    /// scripting check: the box-touching ones are solved to well under 1 cm).
    pub max_ik_error: f64,
    /// The frames, 120 Hz.
    pub frames: Vec<MocapFrame>,
}

impl Demonstration {
    /// The joint-angle sequence.
    #[must_use]
    pub fn joint_trajectory(&self) -> Vec<Joints> {
        self.frames.iter().map(|f| f.joints).collect()
    }

    /// The box pose (O_v) at the first frame; identity if there are no frames.
    #[must_use]
    pub fn object_start(&self) -> Isometry3<f64> {
        self.frames
            .first()
            .map_or(Isometry3::identity(), |f| f.object_pose)
    }

    /// The box pose (O_v) at the last frame; identity if there are no frames.
    #[must_use]
    pub fn object_end(&self) -> Isometry3<f64> {
        self.frames
            .last()
            .map_or(Isometry3::identity(), |f| f.object_pose)
    }
}

/// The teacher at its table.
pub struct Teacher {
    station: Station,
    model: RobotModel,
    scene: Scene,
    claws: [Claw; 2],
    yaw: [f64; 2],
    grip: [f64; 2],
    origin: Origin,
}

impl std::fmt::Debug for Teacher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Teacher")
            .field("scene", &self.scene.source())
            .finish_non_exhaustive()
    }
}

/// +1 for the right hand (the midline is at +y), −1 for the left.
pub(super) fn inner(hand: usize) -> f64 {
    if hand == 0 { -1.0 } else { 1.0 }
}

impl Teacher {
    /// Build the teacher's world from the scene and the robot model (scaled by the scene's
    /// teacher scale).
    ///
    /// # Errors
    /// [`Error::Config`] for bad scale factors, [`Error::Physics`] if rapier refuses a joint.
    pub fn new(scene: &Scene, robot: &RobotModel) -> Result<Self> {
        let spec = &scene.teacher;
        let model = robot.scaled(spec.scale, spec.mass_scale)?;
        let (station, claws) = Self::build_world(scene, &model)?;
        let origin = Origin::uniform(station.base, spec.scale).map_err(|e| Error::Config {
            field: "teacher.scale",
            reason: e.to_string(),
        })?;
        let mut t = Teacher {
            station,
            model,
            scene: scene.clone(),
            claws,
            yaw: [0.0; 2],
            grip: [0.0; 2],
            origin,
        };
        t.place_claws();
        Ok(t)
    }

    /// A fresh physics world: body at rest, claws open, box at its start. Rebuilding (rather
    /// than moving bodies back) clears every solver cache, so a demonstration depends on
    /// its seed only, not on what was demonstrated before.
    fn build_world(scene: &Scene, model: &RobotModel) -> Result<(Station, [Claw; 2])> {
        let spec = &scene.teacher;
        let physics = spec.physics.as_ref().unwrap_or(&scene.physics);
        let mut station = Station::build(physics, &scene.box_spec, &spec.station, model, true)?;
        let forearms = [LinkId::LForearm, LinkId::RForearm];
        let hands = [LinkId::LHand, LinkId::RHand];
        let zero = model.forward_kinematics(&[0.0; NUM_DOF]);
        let mut claws = Vec::with_capacity(2);
        for hand in 0..2 {
            let forearm = station
                .body
                .bodies
                .iter()
                .find(|(l, _)| *l == forearms[hand])
                .map(|&(_, h)| h)
                .ok_or_else(|| Error::Physics {
                    reason: "teacher forearm body missing".into(),
                })?;
            let anchor = (zero[forearms[hand].index()].inverse() * zero[hands[hand].index()])
                .translation
                .vector;
            claws.push(build_claw(
                &mut station.world,
                &spec.hand,
                forearm,
                anchor,
                inner(hand),
                spec.station.gravity_compensation,
            ));
        }
        Ok((station, [claws[0], claws[1]]))
    }

    /// The teacher's (scaled) model.
    #[must_use]
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The human origin O_h: the teacher's base frame, scaled by its size (3.5).
    #[must_use]
    pub fn origin(&self) -> Origin {
        self.origin
    }

    /// Frame period, s.
    #[must_use]
    pub fn frame_dt(&self) -> f64 {
        self.station.frame_dt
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

    /// The box observation relative to `origin` (see [`crate::World::box_observation`]).
    #[must_use]
    pub fn box_observation(&self, origin: &Origin) -> [f64; OBSERVATION_LEN] {
        origin.observe(&self.box_pose(), &Vector3::repeat(1.0))
    }

    /// Measured joint angles.
    #[must_use]
    pub fn joint_angles(&self) -> Joints {
        self.station.body.joint_angles(&self.station.world)
    }

    /// Dynamic state bytes (body, claws, box), for determinism checks.
    #[must_use]
    pub fn state_bytes(&self) -> Vec<u8> {
        let extra: Vec<RigidBodyHandle> =
            self.claws.iter().flat_map(|c| [c.palm, c.thumb]).collect();
        self.station.state_bytes(&extra)
    }

    /// Teacher at rest, claws open and level, box at its start: a fresh world (see
    /// [`Teacher::demonstrate`]; every demonstration starts from here).
    ///
    /// # Errors
    /// [`Error::Physics`] if rapier refuses a joint (it accepted them when the teacher was
    /// built, so this is not expected).
    pub fn reset(&mut self) -> Result<()> {
        let (station, claws) = Self::build_world(&self.scene, &self.model)?;
        self.station = station;
        self.claws = claws;
        self.place_claws();
        Ok(())
    }

    /// Claws at the wrists, level and open.
    fn place_claws(&mut self) {
        self.yaw = [0.0; 2];
        self.grip = [0.0; 2];
        let base_rot = self.station.base.rotation;
        for c in &self.claws {
            let Some(fa) = self.station.world.bodies.get(c.forearm) else {
                continue;
            };
            let fa = pose_from_parry(fa.position());
            let wrist =
                Isometry3::from_parts(Translation3::from(fa * Point3::from(c.anchor)), base_rot);
            let thumb_rel = self.station.world.impulse_joints.get(c.grip).map(|j| {
                pose_from_parry(&j.data.local_frame1)
                    * pose_from_parry(&j.data.local_frame2).inverse()
            });
            for (h, rel) in [(c.palm, Some(Isometry3::identity())), (c.thumb, thumb_rel)] {
                if let (Some(rb), Some(rel)) = (self.station.world.bodies.get_mut(h), rel) {
                    rb.set_position(pose_to_parry(&(wrist * rel)), true);
                    rb.set_linvel(Vector::ZERO, true);
                    rb.set_angvel(Vector::ZERO, true);
                }
            }
        }
        self.apply_hand_targets();
    }

    /// Update wrist frames (claws level at the current yaw) and thumb set-points.
    fn apply_hand_targets(&mut self) {
        let base_rot = self.station.base.rotation;
        let yaw = self.yaw;
        let grip = self.grip;
        let claws = self.claws;
        update_hands(&mut self.station.world, &claws, &base_rot, &yaw, &grip);
    }

    /// One frame with the given body set-point, wrist yaws and grips.
    pub(crate) fn step(&mut self, q: &Joints, yaw: [f64; 2], grip: [f64; 2]) {
        let (q, _) = match self.model.limits().clamp(q) {
            Ok(v) => v,
            Err(_) => (*self.station.target(), vocabulary::DofMask::EMPTY),
        };
        self.station.set_target(&q);
        self.yaw = yaw;
        self.grip = grip;
        let base_rot = self.station.base.rotation;
        let claws = self.claws;
        self.station.step_frame(&mut |w| {
            update_hands(w, &claws, &base_rot, &yaw, &grip);
        });
    }

    /// A box pose (O_v) in the teacher's base frame.
    fn in_base(&self, pose: &Isometry3<f64>) -> Point3<f64> {
        let p = self.station.base.inverse() * pose;
        Point3::from(p.translation.vector)
    }

    /// Perform one demonstration from the initial state (teacher at rest, box at its start)
    /// and record it. `start_time` is the capture time of frame 0 (the caller's clock).
    ///
    /// # Errors
    /// [`Error::Config`] for a non-finite `start_time` or a variant out of range.
    pub fn demonstrate(
        &mut self,
        action: Action,
        instructor: &Instructor,
        seed: u64,
        start_time: f64,
    ) -> Result<Demonstration> {
        self.perform(action, instructor, seed, start_time, None)
    }

    /// Perform one demonstration with the box where an earlier one left it (`box_pose`, O_v,
    /// e.g. [`Demonstration::object_end`] of a push) instead of at its start: the teacher is
    /// at rest, the box is put at `box_pose` at rest, and every keyframe that touches the box
    /// is placed relative to that pose. This is how a multi-step task is shown (§III: the
    /// state-sequence model learns s_t → s_{t+1} → … from consecutive demonstrations), e.g. a
    /// lift from where a push left the box.
    ///
    /// The keyframes follow the box's position; its yaw is not followed (the scripts grasp
    /// the box square, which holds for the few degrees a push turns it).
    ///
    /// # Errors
    /// As [`Teacher::demonstrate`], and [`Error::Config`] (`box_pose`) for a non-finite pose
    /// or one whose centre is not above the teacher's table top.
    pub fn demonstrate_from(
        &mut self,
        action: Action,
        instructor: &Instructor,
        seed: u64,
        start_time: f64,
        box_pose: &Isometry3<f64>,
    ) -> Result<Demonstration> {
        let finite = box_pose.translation.vector.iter().all(|v| v.is_finite())
            && box_pose.rotation.coords.iter().all(|v| v.is_finite());
        if !finite {
            return Err(Error::Config {
                field: "box_pose",
                reason: "must be finite".into(),
            });
        }
        let b = self.in_base(box_pose);
        let table = &self.scene.teacher.station.table;
        let over = |v: f64, centre: f64, size: f64| (v - centre).abs() <= 0.5 * size;
        if !(over(b.x, table.top_center[0], table.size[0])
            && over(b.y, table.top_center[1], table.size[1]))
        {
            return Err(Error::Config {
                field: "box_pose",
                reason: format!(
                    "the box centre ({:.3}, {:.3}) m in the teacher's base frame is not above \
                     its table top",
                    b.x, b.y
                ),
            });
        }
        self.perform(action, instructor, seed, start_time, Some(box_pose))
    }

    /// [`Teacher::demonstrate`] from the box's start (`None`) or from `box_pose` (O_v).
    fn perform(
        &mut self,
        action: Action,
        instructor: &Instructor,
        seed: u64,
        start_time: f64,
        box_pose: Option<&Isometry3<f64>>,
    ) -> Result<Demonstration> {
        if !start_time.is_finite() {
            return Err(Error::Config {
                field: "start_time",
                reason: "must be finite".into(),
            });
        }
        if action.variant >= VARIANTS {
            return Err(Error::Config {
                field: "variant",
                reason: format!("must be < {VARIANTS}, got {}", action.variant),
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let speed = (instructor.speed * rng.random_range(0.9..1.1)).clamp(0.7, 1.3);
        let amplitude = instructor.amplitude * rng.random_range(0.92..1.08);
        let sloppy = rng.random::<f64>() < instructor.sloppy_probability;
        let b = self.in_base(box_pose.unwrap_or(&self.station.boxb.start));
        let keys = self.script(action, amplitude, b);
        let noise =
            Normal::new(0.0, instructor.noise_deg.to_radians()).map_err(|e| Error::Config {
                field: "noise_deg",
                reason: e.to_string(),
            })?;
        let rest = self.scene.teacher.station.rest_pose;
        let mut joint_keys = Vec::with_capacity(keys.len());
        let mut max_ik_error: f64 = 0.0;
        let mut prev = rest;
        for key in &keys {
            let precise = key.targets.iter().any(Option::is_some);
            let gain = if sloppy && !precise { 3.0 } else { 1.0 };
            let mut reference = key.posture;
            for (r, p) in reference.iter_mut().zip(&instructor.posture) {
                *r += p + gain * noise.sample(&mut rng);
            }
            let mut goals = Vec::new();
            let mut free = [false; NUM_DOF];
            for hand in 0..2 {
                if let Some(t) = key.targets[hand] {
                    goals.push(Goal {
                        link: [LinkId::LHand, LinkId::RHand][hand],
                        local: Point3::origin(),
                        target: t,
                    });
                    for d in [Dof::LEFT_ARM, Dof::RIGHT_ARM][hand] {
                        free[d.index()] = true;
                    }
                }
            }
            // A leaning posture lets the waist help the reach (one-handed actions).
            if key.posture[0] > 0.05 && !goals.is_empty() {
                free[0] = true;
            }
            let q = if goals.is_empty() {
                reference
            } else {
                // Start from the previous keyframe's arms where they are free so that the
                // solution stays on the same branch, regularised to the noisy posture.
                let mut start = reference;
                for i in 0..NUM_DOF {
                    if free[i] {
                        start[i] = 0.5 * (reference[i] + prev[i]);
                    }
                }
                let (q, err) = solve(&self.model, &start, &reference, &goals, &free, 2e-4)?;
                max_ik_error = max_ik_error.max(err);
                q
            };
            let (q, _) = self.model.limits().clamp(&q)?;
            prev = q;
            joint_keys.push(q);
        }
        // Timing.
        let dt = self.station.frame_dt;
        let mut segments: Vec<(f64, usize)> = Vec::with_capacity(keys.len() + 1);
        let hesitate = sloppy.then(|| rng.random_range(0..keys.len().max(1)));
        for (k, key) in keys.iter().enumerate() {
            let jitter = if sloppy {
                rng.random_range(0.75..1.3)
            } else {
                rng.random_range(0.95..1.05)
            };
            segments.push((key.duration * jitter / speed, k));
            if hesitate == Some(k) && k + 1 < keys.len() {
                segments.push((rng.random_range(0.3..0.6), k));
            }
        }

        self.reset()?;
        if let Some(pose) = box_pose {
            self.station.boxb.place(&mut self.station.world, pose);
            self.station.sync();
        }
        let mut frames = Vec::new();
        let mut seq = 0u64;
        let record = |t: &Teacher, frames: &mut Vec<MocapFrame>, seq: &mut u64| {
            let time = start_time + *seq as f64 * dt;
            frames.push(MocapFrame {
                seq: *seq,
                joint_time: time,
                joints: t.joint_angles(),
                object_time: time,
                object_pose: t.box_pose(),
            });
            *seq += 1;
        };
        let still = |t: &mut Teacher,
                     frames: &mut Vec<MocapFrame>,
                     seq: &mut u64,
                     secs: f64,
                     q: Joints,
                     yaw,
                     grip| {
            for _ in 0..(secs / dt).round() as usize {
                t.step(&q, yaw, grip);
                record(t, frames, seq);
            }
        };
        still(self, &mut frames, &mut seq, 0.3, rest, [0.0; 2], [0.0; 2]);
        let mut q0 = rest;
        let mut yaw0 = [0.0; 2];
        let mut grip0 = [0.0; 2];
        let mut last_key = usize::MAX;
        for &(secs, k) in &segments {
            let (q1, yaw1, grip1) = if last_key == k {
                // Hesitation: hold the key just reached.
                (q0, yaw0, grip0)
            } else {
                (joint_keys[k], keys[k].yaw, keys[k].grip)
            };
            let n = ((secs / dt).round() as usize).max(1);
            for i in 1..=n {
                let s = i as f64 / n as f64;
                let a = s * s * (3.0 - 2.0 * s);
                let mut q = [0.0; NUM_DOF];
                for j in 0..NUM_DOF {
                    q[j] = q0[j] + a * (q1[j] - q0[j]);
                }
                let lerp2 =
                    |x: [f64; 2], y: [f64; 2]| [x[0] + a * (y[0] - x[0]), x[1] + a * (y[1] - x[1])];
                self.step(&q, lerp2(yaw0, yaw1), lerp2(grip0, grip1));
                record(self, &mut frames, &mut seq);
            }
            q0 = q1;
            yaw0 = yaw1;
            grip0 = grip1;
            last_key = k;
        }
        still(self, &mut frames, &mut seq, 0.6, q0, yaw0, grip0);
        Ok(Demonstration {
            action,
            hands: action.kind.hands(),
            instructor: instructor.name.clone(),
            seed,
            speed,
            amplitude,
            sloppy,
            max_ik_error,
            frames,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    fn teacher() -> Teacher {
        let scene = Scene::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/scenes/lab.json"
        ))
        .unwrap();
        let model = RobotModel::from_urdf_file(scene.urdf_path()).unwrap();
        Teacher::new(&scene, &model).unwrap()
    }

    /// The box's centre in the teacher's base frame.
    fn at(t: &Teacher, pose: &Isometry3<f64>) -> Vector3<f64> {
        t.in_base(pose).coords
    }

    /// `pose` moved by `d` in the teacher's base frame.
    fn moved(t: &Teacher, pose: &Isometry3<f64>, d: Vector3<f64>) -> Isometry3<f64> {
        Translation3::from(t.station.base.rotation * d) * pose
    }

    #[test]
    fn a_lift_follows_a_box_placed_off_its_start() {
        let mut t = teacher();
        let ana = &Instructor::roster()[0];
        let start = at(&t, &t.box_start());
        let aside = moved(&t, &t.box_start(), Vector3::new(0.0, 0.06, 0.0));
        let lift = t
            .demonstrate_from(
                Action::plain(ActionKind::LiftTwoHands),
                ana,
                12,
                0.0,
                &aside,
            )
            .unwrap();
        let first = at(&t, &lift.object_start());
        assert!((first - at(&t, &aside)).norm() < 0.005, "{first:?}");
        let end = at(&t, &lift.object_end());
        assert!(end.z - start.z > 0.20, "lifted to {end:?}");
        assert!((end.y - first.y).abs() < 0.02, "{end:?} vs {first:?}");
    }

    /// A push to the left from the start, then `next` from where it left the box: the box's
    /// start, where the push left it, and where `next` left it (base frame), and `next`.
    fn push_left_then(
        next: ActionKind,
    ) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>, Demonstration) {
        let mut t = teacher();
        let ana = &Instructor::roster()[0];
        let start = at(&t, &t.box_start());
        let left = t
            .demonstrate(Action::plain(ActionKind::PushLeft), ana, 3, 0.0)
            .unwrap();
        let second = t
            .demonstrate_from(Action::plain(next), ana, 4, 0.0, &left.object_end())
            .unwrap();
        let (pushed, end) = (at(&t, &left.object_end()), at(&t, &second.object_end()));
        (start, pushed, end, second)
    }

    #[test]
    fn a_push_continues_from_where_the_last_push_left_the_box() {
        let (start, pushed, end, _) = push_left_then(ActionKind::PushRight);
        assert!(pushed.y - start.y > 0.10, "{pushed:?}");
        assert!(pushed.y - end.y > 0.10, "{end:?} from {pushed:?}");
        assert!((end.y - start.y).abs() < 0.03, "{end:?} vs {start:?}");
    }

    /// The limit of the scripts on the 9 robot DOF (no torso yaw, the right shoulder cannot
    /// roll inward past 1°): after a full push aside the two-handed lift cannot reach the
    /// box's far face, so it is not lifted. A push-then-lift task needs a shorter push.
    #[test]
    fn a_two_handed_lift_cannot_reach_a_box_a_full_push_aside() {
        let (_, pushed, end, lift) = push_left_then(ActionKind::LiftTwoHands);
        assert!(lift.max_ik_error > 0.03, "{}", lift.max_ik_error);
        assert!(end.z - pushed.z < 0.02, "{end:?} from {pushed:?}");
    }

    #[test]
    fn demonstrating_from_the_start_pose_is_the_plain_demonstration() {
        let mut t = teacher();
        let ben = &Instructor::roster()[1];
        let action = Action::plain(ActionKind::PushForward);
        let plain = t.demonstrate(action, ben, 5, 0.0).unwrap();
        let from = t
            .demonstrate_from(action, ben, 5, 0.0, &t.box_start())
            .unwrap();
        // Same keyframes and seed; only the box's placement step differs, so the paths agree
        // to well under a millimetre.
        assert_eq!(plain.frames.len(), from.frames.len());
        let d =
            (plain.object_end().translation.vector - from.object_end().translation.vector).norm();
        assert!(d < 1e-3, "{d}");
    }

    #[test]
    fn a_box_pose_off_the_table_or_not_finite_is_an_error() {
        let mut t = teacher();
        let ana = &Instructor::roster()[0];
        let action = Action::plain(ActionKind::LiftTwoHands);
        let mut off = t.box_start();
        off.translation.vector.y += 1.0;
        let nan = Isometry3::translation(f64::NAN, 0.0, 1.0);
        for pose in [off, nan] {
            match t.demonstrate_from(action, ana, 1, 0.0, &pose) {
                Err(Error::Config { field, .. }) => assert_eq!(field, "box_pose"),
                other => panic!("{other:?}"),
            }
        }
    }
}
