//! The real pipeline nodes of Fig. 1 — mocap source, retarget, learner, robot, recorder — as
//! bodies that run as threads of one process or as `hoapimit node NAME` processes.
//!
//! # Data flow and determinism
//!
//! ```text
//! source ──mocap──▶ retarget ──retargeted──▶ learner ──robot_command──▶ robot
//!   │  └──────────────mocap (object)─────────▶  ▲  ▲                      │
//!   └──events (teacher keys)───────────────────┘  └──world, events (reset)─┘
//! ```
//!
//! The learner is the one place where streams meet, so it alone decides the order in which
//! inputs reach [`imitation::Learner::step`]: every input is keyed by (capture time, rank,
//! source, sequence) and applied only once the watermark of every stream has passed it.
//! A source sends its events *before* the frame of the same tick, through the same thread, so
//! an event is always queued by the time a later frame of that source is seen. The robot is
//! in lockstep with the learner: it steps tick k only on the learner's command for tick k,
//! which the learner sends once it has applied every input up to tick k − 1. In fast mode
//! the source never runs more than [`FLOW_WINDOW`] ticks ahead of the learner, so no queue
//! overflows. Together with the deterministic simulator, the same inputs give the same model
//! bytes whatever the thread timing — which is what makes replay byte-identical.

pub(crate) mod learner;
pub(crate) mod retarget;
pub(crate) mod robot;
pub(crate) mod source;

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use pipeline::{NodeContext, NodeRegistry, ObjectPose};
use serde::{Deserialize, Serialize};
use sim::nalgebra::{Isometry3, Vector3};
use vocabulary::{Calibration, Origin};

/// Source id of the teacher (simulated teacher, BVH file, replay, or an external bridge).
pub(crate) const SOURCE_TEACHER: u32 = 1;
/// Source id of the learner node (decisions, recognition, model updates, robot commands).
pub(crate) const SOURCE_LEARNER: u32 = 3;
/// Source id of the robot node (world states, box resets).
pub(crate) const SOURCE_ROBOT: u32 = 4;

/// `RobotCommand.flags` bit 1 (bit 0 is `COMMAND_GUARD_BLOCKED`): reset the world — robot to
/// its rest pose, box to its start (the human's job in the paper, §IV-B footnote 4).
pub(crate) const COMMAND_RESET_WORLD: u32 = 1 << 1;

/// Ticks a fast-mode source may run ahead of the learner (well inside the 512-sample queues).
pub(crate) const FLOW_WINDOW: u64 = 64;

/// Capture time of tick 0 in fast mode: a fixed virtual epoch, so fast runs are reproducible.
pub(crate) const FAST_EPOCH_NS: u64 = 1_000_000_000;

/// Node names, in start order (the source starts last, once the others are subscribed).
pub(crate) const NODE_NAMES: [&str; 5] = ["recorder", "robot", "retarget", "learner", "source"];

/// Where the mocap frames come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) enum SourceSpec {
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
    },
    /// The simulated teacher driven by the keys a human presses (see [`source::Key`]),
    /// starting in `mode`. Runs as a thread of the process that reads the keys.
    Interactive {
        /// The mode pressed at the first tick.
        mode: imitation::Mode,
    },
}

/// One step of the simulated teacher's script.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(crate) enum Step {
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
pub(crate) enum Pace {
    /// 120 Hz against absolute deadlines.
    Realtime,
    /// As fast as the learner keeps up.
    Fast,
}

/// Everything the nodes of one run share (serialised into child processes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct RunConfig {
    /// Scene file.
    pub(crate) scene: PathBuf,
    /// Mocap source.
    pub(crate) source: SourceSpec,
    /// Pacing.
    pub(crate) pace: Pace,
    /// Seed of the learner's configuration.
    pub(crate) seed: u64,
    /// Model database to start from, if it exists.
    pub(crate) db_in: Option<PathBuf>,
    /// Where to save the model database at the end.
    pub(crate) db_out: Option<PathBuf>,
    /// Stop after this many robot attempts.
    pub(crate) max_attempts: Option<u32>,
    /// Stop when the teacher switches to idle.
    pub(crate) stop_on_idle: bool,
    /// MCAP file the recorder writes.
    pub(crate) record: Option<PathBuf>,
    /// Directory for the learner's report.
    pub(crate) run_dir: PathBuf,
}

impl RunConfig {
    /// The learner's report file.
    pub(crate) fn report_path(&self) -> PathBuf {
        self.run_dir.join("learner-report.json")
    }

    pub(crate) fn load_scene(&self) -> Result<(sim::Scene, sim::RobotModel)> {
        let scene = sim::Scene::from_file(&self.scene)
            .with_context(|| format!("loading scene {}", self.scene.display()))?;
        let model = sim::RobotModel::from_urdf_file(scene.urdf_path())
            .with_context(|| format!("loading {}", scene.urdf_path().display()))?;
        Ok((scene, model))
    }
}

thread_local! {
    /// The readiness port of the node running on this thread (see [`with_ready`]).
    static READY: RefCell<Option<pipeline::ReadyPort>> = const { RefCell::new(None) };
}

/// Runs a node body with its end of the readiness handshake ([`pipeline::ready`]) installed,
/// so that [`mark_ready`] can signal from inside the body.
pub(crate) fn with_ready<T>(
    ctx: &NodeContext,
    body: impl FnOnce() -> pipeline::Result<T>,
) -> pipeline::Result<T> {
    let port = ctx.ready_port()?;
    READY.with(|r| *r.borrow_mut() = Some(port));
    let out = body();
    // The port outlives the body's own ports: a signal is delivered from its memory.
    READY.with(|r| r.borrow_mut().take());
    out
}

/// Tells the supervisor that node `name` has created every port it reads from, so the source
/// may start: a real handshake over iceoryx2 (`<prefix>/ready`), which the supervisor waits
/// on before it starts the source.
pub(crate) fn mark_ready(_run: &RunConfig, name: &str) -> Result<()> {
    signal_ready(name)
}

/// [`mark_ready`] for a node without a [`RunConfig`] (an observer of the run).
pub(crate) fn signal_ready(name: &str) -> Result<()> {
    READY.with(|r| match &*r.borrow() {
        Some(port) => port
            .signal()
            .map(|_| ())
            .with_context(|| format!("node {name}: signalling ready")),
        None => anyhow::bail!("node {name}: started outside nodes::registry, no ready port"),
    })
}

/// The O_h ↔ O_r calibration of a scene: the teacher's origin (its base frame scaled by its
/// size, §II-C, §IV-B), the robot's (scale 1), and where each side's box starts.
pub(crate) fn calibration(scene: &sim::Scene) -> Result<Calibration> {
    let teacher = Origin::uniform(scene.teacher.station.base.isometry(), scene.teacher.scale)?;
    let robot = Origin::uniform(scene.robot.base.isometry(), 1.0)?;
    Ok(Calibration::new(
        teacher,
        &box_start(&scene.teacher.station, &scene.box_spec),
        &robot,
        &box_start(&scene.robot, &scene.box_spec),
    ))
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
        pipeline::messages::Origin::Mocap,
        [t.x, t.y, t.z, ax, ay, az, 1.0, 1.0, 1.0],
    )
}

/// The robot-side observation of the box in O_r (scale 1: already normalised).
pub(crate) fn robot_object(world: &sim::World) -> ObjectPose {
    let s = world.box_observation(&world.robot_origin());
    ObjectPose::new(0, pipeline::messages::Origin::Robot, s)
}

pub(crate) fn as_pipeline_error(ctx: &NodeContext, e: anyhow::Error) -> pipeline::Error {
    pipeline::Error::NodeFailed {
        node: ctx.name().to_string(),
        detail: format!("{e:#}"),
    }
}

/// The real nodes by name, for threads and for `hoapimit node NAME`.
pub(crate) fn registry(run: RunConfig) -> NodeRegistry {
    let r1 = run.clone();
    let r2 = run.clone();
    let r3 = run.clone();
    let r4 = run.clone();
    let r5 = run;
    NodeRegistry::new()
        .with("source", move |ctx| {
            with_ready(ctx, || {
                source::run(ctx, &r1).map_err(|e| as_pipeline_error(ctx, e))
            })
        })
        .with("retarget", move |ctx| {
            with_ready(ctx, || {
                retarget::run(ctx, &r2).map_err(|e| as_pipeline_error(ctx, e))
            })
        })
        .with("learner", move |ctx| {
            with_ready(ctx, || {
                learner::run(ctx, &r3).map_err(|e| as_pipeline_error(ctx, e))
            })
        })
        .with("robot", move |ctx| {
            with_ready(ctx, || {
                robot::run(ctx, &r4).map_err(|e| as_pipeline_error(ctx, e))
            })
        })
        .with("recorder", move |ctx| {
            with_ready(ctx, || {
                record(ctx, &r5).map_err(|e| as_pipeline_error(ctx, e))
            })
        })
}

/// Metadata written into every recording: what replay needs to rebuild the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct RunMeta {
    /// Learner configuration seed.
    pub(crate) seed: u64,
    /// Stop rule: attempts.
    pub(crate) max_attempts: Option<u32>,
    /// Stop rule: the teacher's idle key.
    pub(crate) stop_on_idle: bool,
    /// Scene file of the live run.
    pub(crate) scene: PathBuf,
    /// Whether the live run started from an existing database.
    pub(crate) started_from_db: bool,
}

/// The MCAP metadata key of [`RunMeta`] inside the recorder's `hoapimit.run` record.
pub(crate) const META_RUN: &str = "run";

fn record(ctx: &NodeContext, run: &RunConfig) -> Result<()> {
    let Some(path) = &run.record else {
        mark_ready(run, ctx.name())?;
        return Ok(());
    };
    let (_, model) = run.load_scene()?;
    let meta = RunMeta {
        seed: run.seed,
        max_attempts: run.max_attempts,
        stop_on_idle: run.stop_on_idle,
        scene: run.scene.clone(),
        started_from_db: run.db_in.as_ref().is_some_and(|p| p.exists()),
    };
    let mut config = pipeline::record::RecorderConfig {
        link_names: sim::LinkId::ALL
            .iter()
            .map(|l| l.urdf_name().to_string())
            .collect(),
        object_names: vec!["box".into()],
        collision_boxes: collision_boxes(&model),
        ..Default::default()
    };
    config
        .metadata
        .insert(META_RUN.into(), serde_json::to_string(&meta)?);
    if path.exists() {
        std::fs::remove_file(path).with_context(|| format!("replacing {}", path.display()))?;
    }
    // `run_recorder` signals ready itself, once its subscribers exist and the file is open.
    let summary = pipeline::record::run_recorder(ctx, path, config)
        .with_context(|| format!("recording {}", path.display()))?;
    if summary.missing() > 0 {
        eprintln!("recorder: {summary}");
    }
    Ok(())
}

/// The robot's collision boxes (Fig. 6) for the recorder's `/scene` channel.
pub(crate) fn collision_boxes(model: &sim::RobotModel) -> Vec<pipeline::record::CollisionBox> {
    let mut out = Vec::new();
    for link in sim::LinkId::ALL {
        for (i, b) in model.link(link).boxes.iter().enumerate() {
            let t = b.origin.translation.vector;
            let q = b.origin.rotation.coords;
            out.push(pipeline::record::CollisionBox {
                id: format!("{}_{i}", link.urdf_name()),
                frame_id: link.urdf_name().to_string(),
                center: [t.x, t.y, t.z],
                rotation: [q.x, q.y, q.z, q.w],
                size: [
                    2.0 * b.half_extents.x,
                    2.0 * b.half_extents.y,
                    2.0 * b.half_extents.z,
                ],
            });
        }
    }
    out
}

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

/// Reads a file named in an error message.
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("reading {}", path.display()))
}
