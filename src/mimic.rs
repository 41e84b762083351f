//! `hoapimit mimic`: the robot's upper body follows a teacher's motion frame by frame
//! (paper §II, Fig. 2b) — through the real pipeline of Fig. 1: the BVH file is the mocap
//! source in mimic mode, the retarget node maps each frame onto the 9 DOF and clamps it, the
//! learner checks every target with the collision guard (§II-B) and commands the robot node
//! (the rapier HOAP-2), which holds its pose when a target is refused.
//!
//! The trajectory and the summary are read off the pipeline's own topics by a collector node
//! of this process (its own iceoryx2 ports on the run's prefix): the retargeted poses (with
//! their clamp flags) and the robot commands (with the guard's blocked flag). Every input
//! frame must come back as one pose and one command; a missing one is an error, never a gap.

use std::collections::BTreeMap;
use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use pipeline::{COMMAND_GUARD_BLOCKED, CommandMode, POSE_HELD};
use pipeline::{FRAME_PERIOD_NS, NodeContext, RetargetedPose, RobotCommand, Subscriber};
use retarget::{Bvh, MappingConfig};
use serde::Serialize;
use sim::{CollisionGuard, LinkId};

use runtime::{Observer, Pace, RunConfig, SOURCE_TEACHER, Shared, SourceSpec};

use crate::session;

/// Arguments of `hoapimit mimic`.
#[derive(Debug, clap::Args)]
pub(crate) struct MimicArgs {
    /// BVH motion-capture file to follow (e.g. assets/mocap/115_02.bvh, CMU "pick box up").
    #[arg(long)]
    pub(crate) bvh: PathBuf,
    /// Joint mapping (skeleton joint names, axes, linear map); defaults to the shipped CMU
    /// cgspeed → HOAP-2 mapping (assets/retarget/cmu_cgspeed_hoap2.json).
    #[arg(long)]
    pub(crate) mapping: Option<PathBuf>,
    /// Scene file (robot, table, box, physics).
    #[arg(long, default_value_os_t = crate::default_scene())]
    pub(crate) scene: PathBuf,
    /// Run as fast as possible instead of at the file's frame rate.
    #[arg(long)]
    pub(crate) fast: bool,
    /// Write the retargeted trajectory as CSV: frame,t,q0..q8,clamped,blocked (radians;
    /// `clamped` is the bit mask of clamped DOF, `blocked` 1 when the guard refused the pose).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Print a machine-readable summary as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
    /// Record every service to this MCAP file (Foxglove channels; see `hoapimit session`).
    #[arg(long)]
    pub(crate) record: Option<PathBuf>,
    /// Run every node as a separate `hoapimit node NAME` process instead of a thread.
    #[arg(long)]
    pub(crate) processes: bool,
    /// iceoryx2 service prefix (default: unique to this run).
    #[arg(long)]
    pub(crate) prefix: Option<String>,
}

#[derive(Serialize)]
struct Blocked {
    frame: u64,
    pairs: Vec<(String, String)>,
}

#[derive(Serialize)]
struct Summary {
    bvh: String,
    frames: usize,
    frame_rate_hz: f64,
    /// Frames with at least one DOF clamped to a limit.
    clamped: usize,
    clamped_per_dof: [usize; 9],
    /// Frames whose pose the collision guard refused (the robot held its previous pose).
    blocked: usize,
    /// The refused frames with the link pairs the guard finds in collision.
    blocked_frames: Vec<Blocked>,
    /// Frames the retarget node could not map (it repeated the previous pose).
    held: usize,
    /// Largest frame-to-frame change of each DOF in the retargeted trajectory, radians.
    max_jump_rad: [f64; 9],
    /// Robot commands the learner sent (one per robot tick until the idle key).
    commands: usize,
    /// Messages lost on the way to the learner, per topic (sequence gaps; all 0 expected).
    lost: BTreeMap<String, u64>,
    wall_s: f64,
    realtime: bool,
    processes: bool,
    record: Option<PathBuf>,
}

/// What the collector node read off the pipeline.
#[derive(Debug, Default)]
struct Collected {
    /// The teacher's retargeted poses by sequence.
    poses: BTreeMap<u64, RetargetedPose>,
    /// The learner's robot commands by capture time.
    commands: BTreeMap<u64, RobotCommand>,
    /// Sequence gaps seen by the collector: (poses, commands).
    missing: (u64, u64),
}

/// The collector: subscribes to the retargeted poses and robot commands, says ready, and
/// keeps everything until it is stopped (after the learner), then drains what is queued.
fn collector(ctx: &NodeContext, out: &Mutex<Option<Collected>>) -> pipeline::Result<()> {
    // The readiness port first: it outlives the subscribers (a signal is sent from its memory).
    let ready = runtime::Ready::new(ctx)?;
    // Queues of the bus's full size (512 samples, 4.3 s at 120 Hz): in fast mode the source
    // runs at most FLOW_WINDOW ticks ahead of the learner, so they never fill.
    let n = ctx.bus().config().subscriber_buffer;
    let poses: Subscriber<RetargetedPose> = ctx.subscriber_with(ctx.bus().config().wait_mode, n)?;
    let commands: Subscriber<RobotCommand> =
        ctx.subscriber_with(ctx.bus().config().wait_mode, n)?;
    ready.signal()?;
    let mut got = Collected::default();
    let drain = |got: &mut Collected| -> pipeline::Result<()> {
        poses.drain(|p| {
            if p.header.source_id == SOURCE_TEACHER {
                got.poses.insert(p.header.sequence, p);
            }
        })?;
        commands.drain(|c| {
            got.commands.insert(c.header.capture_time_ns, c);
        })?;
        Ok(())
    };
    ctx.wait_loop(&[&poses, &commands], Duration::from_millis(100), |_| {
        drain(&mut got)?;
        Ok(ControlFlow::Continue(()))
    })?;
    drain(&mut got)?;
    got.missing = (poses.total_stats().missing, commands.total_stats().missing);
    *out.lock().unwrap_or_else(|e| e.into_inner()) = Some(got);
    Ok(())
}

/// One row of the trajectory: a file frame as the pipeline handled it.
struct Row {
    pose: RetargetedPose,
    blocked: bool,
}

/// Pairs every file frame with its pose and the command that answered it. The learner's
/// command for robot tick k carries the latest teacher pose of a tick before k, so the frame
/// sent at capture time t is answered by the command stamped t + one frame period.
fn rows(collected: &Collected, frames: usize) -> Result<Vec<Row>> {
    let (lost_poses, lost_commands) = collected.missing;
    if lost_poses + lost_commands > 0 {
        bail!(
            "the collector lost {lost_poses} retargeted pose(s) and {lost_commands} robot \
             command(s) (queue overflow)"
        );
    }
    let mut out = Vec::with_capacity(frames);
    for i in 0..frames as u64 {
        let Some(pose) = collected.poses.get(&i) else {
            bail!("frame {i}: no retargeted pose came back from the retarget node");
        };
        let t = pose.header.capture_time_ns + FRAME_PERIOD_NS;
        let Some(cmd) = collected.commands.get(&t) else {
            bail!("frame {i}: no robot command answered it (expected one stamped {t} ns)");
        };
        let blocked = cmd.flags & COMMAND_GUARD_BLOCKED != 0;
        if !blocked && CommandMode::from_code(cmd.mode) != Some(CommandMode::Mimic) {
            bail!(
                "frame {i}: the command for it is mode {} without the guard's flag: the \
                 learner was not mimicking",
                cmd.mode
            );
        }
        out.push(Row {
            pose: *pose,
            blocked,
        });
    }
    Ok(out)
}

fn check_mapping(path: Option<&Path>) -> Result<()> {
    match path {
        Some(p) => {
            MappingConfig::from_path(p)?;
        }
        None => {
            MappingConfig::cmu_cgspeed()?;
        }
    }
    Ok(())
}

fn write_csv(path: &Path, rows: &[Row], dt: f64) -> Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(w, "frame,t,q0,q1,q2,q3,q4,q5,q6,q7,q8,clamped,blocked")?;
    for (k, r) in rows.iter().enumerate() {
        write!(w, "{k},{:.6}", k as f64 * dt)?;
        for q in r.pose.joints {
            write!(w, ",{q:.9}")?;
        }
        writeln!(w, ",{},{}", r.pose.clamped_dofs(), u8::from(r.blocked))?;
    }
    w.flush()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Runs the command.
pub(crate) fn run(args: &MimicArgs) -> Result<()> {
    // Read up front so that a bad file is named before any node starts.
    let bvh = Bvh::from_path(&args.bvh)?;
    check_mapping(args.mapping.as_deref())?;
    let dt = bvh.frame_time();
    // Refuses files faster than the pipeline's tick before anything starts.
    runtime::mimic_ticks(dt, bvh.num_frames(), &args.bvh)?;
    let prefix = session::unique_prefix(&args.prefix);
    let realtime = !args.fast;
    let run = RunConfig {
        scene: args.scene.clone(),
        source: SourceSpec::Mimic {
            path: args.bvh.clone(),
            mapping: args.mapping.clone(),
        },
        pace: if realtime { Pace::Realtime } else { Pace::Fast },
        seed: 1,
        db_in: None,
        db_out: None,
        max_attempts: None,
        stop_on_idle: true,
        record: args.record.clone(),
        run_dir: session::run_dir(&prefix)?,
        // Mimicry plays no action.
        adapt: false,
    };
    let (_, model) = run.load_scene()?;
    let collected = Arc::new(Mutex::new(None));
    let sink = collected.clone();
    let observer = Observer {
        name: "mimic-collector",
        body: Box::new(move |ctx| collector(ctx, &sink)),
    };
    let start = session::wall();
    let report = session::execute_with(
        &run,
        &prefix,
        args.processes,
        None,
        vec![observer],
        Arc::new(Shared::default()),
        true,
    )?;
    let wall_s = start.elapsed().as_secs_f64();
    let collected = collected
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .take()
        .context("the collector node ended without its results")?;
    let rows = rows(&collected, bvh.num_frames())?;
    if let Some(p) = &args.out {
        write_csv(p, &rows, dt)?;
    }

    let guard = CollisionGuard::new(&model);
    let mut summary = Summary {
        bvh: args.bvh.display().to_string(),
        frames: rows.len(),
        frame_rate_hz: bvh.frame_rate(),
        clamped: 0,
        clamped_per_dof: [0; 9],
        blocked: 0,
        blocked_frames: Vec::new(),
        held: 0,
        max_jump_rad: [0.0; 9],
        commands: collected.commands.len(),
        lost: report.lost,
        wall_s,
        realtime,
        processes: args.processes,
        record: args.record.clone(),
    };
    let mut pairs: Vec<(LinkId, LinkId)> = Vec::new();
    for (k, r) in rows.iter().enumerate() {
        let mask = r.pose.clamped_dofs();
        summary.clamped += usize::from(mask != 0);
        for (i, n) in summary.clamped_per_dof.iter_mut().enumerate() {
            *n += usize::from(mask & (1 << i) != 0);
        }
        summary.held += usize::from(r.pose.flags & POSE_HELD != 0);
        if k > 0 {
            let prev = rows[k - 1].pose.joints;
            for (i, m) in summary.max_jump_rad.iter_mut().enumerate() {
                *m = m.max((r.pose.joints[i] - prev[i]).abs());
            }
        }
        if r.blocked {
            summary.blocked += 1;
            // The decision is the learner's (the command's flag); the pairs explain it.
            guard.check_into(&r.pose.joints, &mut pairs)?;
            summary.blocked_frames.push(Blocked {
                frame: k as u64,
                pairs: pairs
                    .iter()
                    .map(|(a, b)| (a.urdf_name().to_string(), b.urdf_name().to_string()))
                    .collect(),
            });
        }
    }
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print(&summary);
    }
    Ok(())
}

fn print(s: &Summary) {
    println!(
        "{}: {} frames at {:.1} Hz, through the pipeline ({}{})",
        s.bvh,
        s.frames,
        s.frame_rate_hz,
        if s.processes { "processes" } else { "threads" },
        s.record
            .as_ref()
            .map(|p| format!(", recorded to {}", p.display()))
            .unwrap_or_default()
    );
    println!(
        "  clamped frames: {} (per DOF {:?})",
        s.clamped, s.clamped_per_dof
    );
    println!("  blocked by the collision guard: {}", s.blocked);
    for b in &s.blocked_frames {
        println!("    frame {}: {:?}", b.frame, b.pairs);
    }
    if s.held > 0 {
        println!(
            "  frames that could not be retargeted (previous pose held): {}",
            s.held
        );
    }
    println!("  max frame-to-frame jump (rad): {:.3?}", s.max_jump_rad);
    println!(
        "  robot commands: {}; lost messages: {:?}",
        s.commands, s.lost
    );
    println!(
        "  wall time: {:.2} s ({})",
        s.wall_s,
        if s.realtime { "real time" } else { "fast" }
    );
}
