//! The run's configuration: where the teacher's frames come from, the pacing, the seed,
//! the databases and the stop rules, the source ids and flags the nodes agree on, and the
//! O_h ↔ O_r calibration of a scene.

use std::path::PathBuf;

use anyhow::{Context, Result};
use pipeline::{NodeContext, ObjectPose};
use serde::{Deserialize, Serialize};
use sim::nalgebra::{Isometry3, Point3, Vector3};
use vocabulary::{Calibration, Origin};

/// Source id of the teacher (simulated teacher, BVH file, replay, or an external bridge).
pub const SOURCE_TEACHER: u32 = 1;
/// Source id of the learner node (decisions, recognition, model updates, robot commands).
pub const SOURCE_LEARNER: u32 = 3;
/// Source id of the robot node (world states, box resets).
pub const SOURCE_ROBOT: u32 = 4;

pub(crate) use pipeline::COMMAND_RESET_WORLD;

/// Ticks a fast-mode source may run ahead of the learner (well inside the 512-sample queues).
pub const FLOW_WINDOW: u64 = 64;

/// Capture time of tick 0 in fast mode: a fixed virtual epoch, so fast runs are reproducible.
pub const FAST_EPOCH_NS: u64 = 1_000_000_000;

/// Where the mocap frames come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SourceSpec {
    /// The simulated teacher acting out a script.
    Teacher(Vec<Step>),
    /// A BVH file played once (joint angles only: no object), then idle frames.
    Bvh {
        /// The file.
        path: PathBuf,
        /// Joint mapping (default: the shipped CMU mapping).
        mapping: Option<PathBuf>,
    },
    /// The recorded inputs of an MCAP log.
    Replay(PathBuf),
    /// A BVH file followed by the robot in mimic mode (§II, Fig. 2b): the mode key, then every
    /// file frame at its own time on the 120 Hz tick grid, then the idle key.
    Mimic {
        /// The file.
        path: PathBuf,
        /// Joint mapping (default: the shipped CMU mapping).
        mapping: Option<PathBuf>,
        /// Follow a leading reference pose (T-pose) too, instead of skipping it.
        #[serde(default)]
        keep_first_frame: bool,
    },
    /// The simulated teacher driven by the keys a human presses (see [`crate::Key`]),
    /// starting in `mode`. Runs as a thread of the process that reads the keys.
    Interactive {
        /// The mode pressed at the first tick.
        mode: imitation::Mode,
    },
}

/// One step of the simulated teacher's script.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Step {
    /// Press the mode key.
    SetMode(imitation::Mode),
    /// Demonstrate an action, pressing start and stop around it (manual segmentation, §II-A).
    Demo {
        /// The scripted action.
        kind: sim::ActionKind,
        /// Its variant.
        variant: u8,
        /// Index into [`sim::Instructor::roster`].
        instructor: usize,
        /// Seed of its human variation.
        seed: u64,
        /// Factor on the instructor's own speed (1 = their pace; the teacher keeps every
        /// demonstration within 0.7–1.3 of the script's timing).
        #[serde(default = "unit_speed")]
        speed: f64,
    },
    /// Stand at rest with the box put back at its start.
    Rest(u32),
    /// Stand at rest this many ticks with the box left where the last demonstration put it;
    /// the next [`Step::Demo`] starts from there instead of from the box's start (a
    /// multi-step task, §III-A: the state sequence learns s_t → s_{t+1} → … from
    /// consecutive demonstrations).
    KeepBox(u32),
    /// Press the goal key (the box is where the last demonstration left it).
    CaptureGoal,
    /// Put the box at this offset from its start and press the goal key with it there
    /// (§IV-B: the human shows the desired goal state to the motion capture). Metres, in the
    /// teacher's frame scaled to the robot (X forward, Y to its left, Z up), i.e. the state
    /// the learner will see (O_h normalised).
    CaptureGoalAt([f64; 3]),
}

fn unit_speed() -> f64 {
    1.0
}

/// Pacing of the source.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Pace {
    /// 120 Hz against absolute deadlines.
    Realtime,
    /// As fast as the learner keeps up.
    Fast,
}

/// Everything the nodes of one run share (serialised into child processes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// Scene file.
    pub scene: PathBuf,
    /// Mocap source.
    pub source: SourceSpec,
    /// Pacing.
    pub pace: Pace,
    /// Seed of the learner's configuration.
    pub seed: u64,
    /// Model database to start from, if it exists.
    pub db_in: Option<PathBuf>,
    /// Where to save the model database at the end.
    pub db_out: Option<PathBuf>,
    /// Stop after this many robot attempts.
    pub max_attempts: Option<u32>,
    /// Stop when the teacher switches to idle.
    pub stop_on_idle: bool,
    /// MCAP file the recorder writes.
    pub record: Option<PathBuf>,
    /// Directory for the learner's report.
    pub run_dir: PathBuf,
    /// Adapt each chosen action to where the box is (issue 14; `--adapt on|off`). Off
    /// replays the HMM means blindly, as the paper does.
    #[serde(default)]
    pub adapt: bool,
}

impl RunConfig {
    /// The learner's report file.
    pub fn report_path(&self) -> PathBuf {
        self.run_dir.join("learner-report.json")
    }

    /// The scene file and the robot model its URDF describes.
    ///
    /// # Errors
    /// The scene's or the URDF's error, naming the file.
    pub fn load_scene(&self) -> Result<(sim::Scene, sim::RobotModel)> {
        // Both readers name their file in every error.
        let scene = sim::Scene::from_file(&self.scene)?;
        let model = sim::RobotModel::from_urdf_file(scene.urdf_path())?;
        Ok((scene, model))
    }
}

/// The O_h ↔ O_r calibration of a scene: the teacher's origin (its base frame scaled by its
/// size, §II-C, §IV-B), the robot's (scale 1), and where each side's box starts.
pub fn calibration(scene: &sim::Scene) -> Result<Calibration> {
    let teacher = Origin::uniform(scene.teacher.station.base.isometry(), scene.teacher.scale)?;
    let robot = Origin::uniform(scene.robot.base.isometry(), 1.0)?;
    Ok(Calibration::new(
        teacher,
        &box_start(&scene.teacher.station, &scene.box_spec),
        &robot,
        &box_start(&scene.robot, &scene.box_spec),
    ))
}

/// The robot's body as the learner's hand offsets and adaptation see it
/// ([`imitation::Body`]): both hands as chains from the base frame O_r to the forearm (the
/// simulated body the hand is welded to, whose measured pose the world state carries), the
/// hand point at the centre of the hand's collision box, the URDF's limits, where the box's
/// learner state is zero in O_r, and the scene's box.
///
/// # Errors
/// A model whose forearms are not below the torso, or a hand without its fixed joint or
/// collision box.
pub fn body(scene: &sim::Scene, model: &sim::RobotModel) -> Result<imitation::Body> {
    use sim::LinkId;
    let hand =
        |forearm: LinkId, hand: LinkId| -> Result<(imitation::kinematics::Chain, Point3<f64>)> {
            let chain = model.chain_to(forearm)?;
            let weld = model
                .joints()
                .iter()
                .find(|j| j.parent == forearm && j.child == hand)
                .with_context(|| format!("no joint welds {} to its forearm", hand.urdf_name()))?;
            let centre = model
                .link(hand)
                .boxes
                .first()
                .map_or_else(Point3::origin, |b| {
                    Point3::from(b.origin.translation.vector)
                });
            Ok((chain, weld.origin * centre))
        };
    let (left, lp) = hand(LinkId::LForearm, LinkId::LHand)?;
    let (right, rp) = hand(LinkId::RForearm, LinkId::RHand)?;
    let base = scene.robot.base.isometry();
    let start = base.inverse() * box_start(&scene.robot, &scene.box_spec);
    let half = Vector3::from(scene.box_spec.size) * 0.5;
    Ok(imitation::Body::new(
        [left, right],
        [lp, rp],
        *model.limits(),
        start.translation.vector,
        half,
    )?)
}

/// Where a station's box starts, in O_v (on the table top, as `sim` places it).
fn box_start(station: &sim::StationSpec, box_spec: &sim::BoxSpec) -> Isometry3<f64> {
    let b = &station.box_start;
    station.base.isometry()
        * Isometry3::new(
            Vector3::new(
                b.xyz[0],
                b.xyz[1],
                station.table.top_center[2] + 0.5 * box_spec.size[2],
            ),
            Vector3::new(0.0, 0.0, b.yaw),
        )
}

/// A pose of O_v as a pipeline object `[X, Y, Z, θx, θy, θz, σx, σy, σz]` (σ = 1: the scene's
/// box).
pub(crate) fn object_in_vicon(pose: &Isometry3<f64>) -> ObjectPose {
    let t = pose.translation.vector;
    let (ax, ay, az) = pose.rotation.euler_angles();
    ObjectPose::new(
        0,
        pipeline::Origin::Mocap,
        [t.x, t.y, t.z, ax, ay, az, 1.0, 1.0, 1.0],
    )
}

/// The robot-side observation of the box in O_r (scale 1: already normalised).
pub(crate) fn robot_object(world: &sim::World) -> ObjectPose {
    let s = world.box_observation(&world.robot_origin());
    ObjectPose::new(0, pipeline::Origin::Robot, s)
}

/// Metadata written into every recording: what replay needs to rebuild the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMeta {
    /// Learner configuration seed.
    pub seed: u64,
    /// Stop rule: attempts.
    pub max_attempts: Option<u32>,
    /// Stop rule: the teacher's idle key.
    pub stop_on_idle: bool,
    /// Scene file of the live run.
    pub scene: PathBuf,
    /// Whether the live run started from an existing database.
    pub started_from_db: bool,
    /// Whether chosen actions were adapted to the box (absent in older logs: off).
    #[serde(default)]
    pub adapt: bool,
}

/// The MCAP metadata key of [`RunMeta`] inside the recorder's `hoapimit.run` record.
pub const META_RUN: &str = "run";

/// Waits (polling) until `f` is true or the node is asked to stop; `false` if stopped.
pub(crate) fn wait_until(ctx: &NodeContext, mut f: impl FnMut() -> Result<bool>) -> Result<bool> {
    loop {
        if f()? {
            return Ok(true);
        }
        if ctx.stop_requested() {
            return Ok(false);
        }
        std::thread::sleep(std::time::Duration::from_micros(50));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lab() -> (sim::Scene, sim::RobotModel) {
        let scene = sim::Scene::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/scenes/lab.json"
        ))
        .unwrap();
        let model = sim::RobotModel::from_urdf_file(scene.urdf_path()).unwrap();
        (scene, model)
    }

    /// The learner's body measures what the simulator does: its hand points, by the chains,
    /// are where the simulated forearms carry the hands' collision boxes, and its box state
    /// zero is where the box starts.
    #[test]
    fn the_body_is_the_simulated_robot() {
        let (scene, model) = lab();
        let body = body(&scene, &model).unwrap();
        let mut world = sim::World::new(&scene, &model).unwrap();
        let base_inv = scene.robot.base.isometry().inverse();
        for q in [
            scene.robot.rest_pose,
            [0.1, 0.45, 0.04, 1.51, -0.48, 0.45, -0.04, -1.51, -0.48],
        ] {
            world.set_joint_angles(&q).unwrap();
            let hands = body.hands(&q);
            let poses = world.body_poses();
            for (h, (forearm, hand)) in [
                (sim::LinkId::LForearm, sim::LinkId::LHand),
                (sim::LinkId::RForearm, sim::LinkId::RHand),
            ]
            .into_iter()
            .enumerate()
            {
                let pose = poses.iter().find(|(l, _)| *l == forearm).unwrap().1;
                let measured = base_inv * pose * body.points()[h];
                assert!((measured - hands[h]).norm() < 1e-6, "{forearm:?} at {q:?}");
                let fk = model.forward_kinematics(&q)[hand.index()];
                let centre = fk * Point3::from(model.link(hand).boxes[0].origin.translation.vector);
                assert!((centre - hands[h]).norm() < 1e-9, "{hand:?}");
            }
        }
        let start = body.box_pose(&[0.0; 9]);
        let placed = base_inv * world.box_pose();
        assert!(
            (placed.translation.vector - Vector3::new(start.x, start.y, start.z)).norm() < 1e-6
        );
    }
}
