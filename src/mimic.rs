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
use pipeline::{
    COMMAND_COLLISION_LIMITED, COMMAND_GUARD_BLOCKED, COMMAND_RAMP, COMMAND_RATE_LIMITED,
    CommandMode, POSE_HELD,
};
use pipeline::{FRAME_PERIOD_NS, NodeContext, RetargetedPose, RobotCommand, Subscriber};
use retarget::{Bvh, MappingConfig, Retargeter, TeacherFrame};
use serde::Serialize;
use sim::{CollisionGuard, LinkId};

use runtime::{MimicPlan, Observer, Pace, RunConfig, SOURCE_TEACHER, Shared, SourceSpec};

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
    /// Write the trajectory as CSV, one row per file frame:
    /// frame,t,q0..q8,s0..s8,clamped,rate_limited,collision_limited,skipped (radians; q the
    /// retargeted target, s the pose sent; `clamped` the bit mask of clamped DOF, the others
    /// 0/1; a skipped reference frame is never sent and its s is the rest pose).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Follow a reference pose (T-pose) at the start of the file instead of skipping it.
    #[arg(long)]
    pub(crate) keep_first_frame: bool,
    /// Draw one joint over time (target, sent, collision-limited spans) as
    /// DIR/mimic-CLIP.png and .svg (CLIP: the file name without its extension).
    #[arg(long, value_name = "DIR")]
    pub(crate) figure: Option<PathBuf>,
    /// The DOF the figure draws (0..8, DESIGN.md order; default: the one the guard kept
    /// farthest from its target).
    #[arg(long, value_parser = clap::value_parser!(u8).range(0..9))]
    pub(crate) figure_dof: Option<u8>,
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

/// A frame the collision guard limited: what was sent instead of the target, and why.
#[derive(Serialize)]
struct Limited {
    frame: u64,
    /// Euclidean distance between the target and the pose sent, radians.
    distance_rad: f64,
    /// Whether the robot held its previous pose (no free step toward the target).
    held: bool,
    /// The link pairs that collided in the speed-limited pose.
    pairs: Vec<(String, String)>,
}

/// The robot's way from its rest pose to the first followed pose.
#[derive(Serialize)]
struct Ramp {
    /// The time-optimal rest-to-rest time of the slowest DOF, seconds.
    planned_s: f64,
    /// Ticks the source held the first followed frame.
    ticks: u64,
    /// Commands the learner marked as the ramp.
    commands: usize,
    /// Whether the robot reached the first followed pose before the file went on.
    reached: bool,
    /// Distance between the first followed pose and the pose sent for it, radians.
    residual_rad: f64,
}

#[derive(Serialize)]
struct Distance {
    mean: f64,
    max: f64,
}

#[derive(Serialize)]
struct Summary {
    bvh: String,
    frames: usize,
    frame_rate_hz: f64,
    /// Leading frames that were a reference pose (T-pose) and not followed.
    skipped: usize,
    ramp: Ramp,
    /// Frames with at least one DOF clamped to a limit.
    clamped: usize,
    clamped_per_dof: [usize; 9],
    /// Followed frames whose sent pose the speed or acceleration limit kept short.
    rate_limited: usize,
    /// Followed frames where the guard refused the limited pose and a nearer free one was sent.
    collision_limited: usize,
    /// Time spent collision-limited, seconds.
    collision_limited_s: f64,
    /// The collision-limited frames: distance to the target and the colliding pairs.
    limited_frames: Vec<Limited>,
    /// Frames where no free step toward the target was found (the previous pose was held).
    blocked: usize,
    /// The held frames with the link pairs the guard finds in collision.
    blocked_frames: Vec<Blocked>,
    /// Followed frames whose target changed while the robot got no closer to it.
    no_progress: usize,
    /// `no_progress` over the followed frames whose target changed.
    no_progress_fraction: f64,
    /// Of `no_progress`, the frames the guard limited (the others: the acceleration limit
    /// still braking a DOF the target reversed).
    no_progress_collision: usize,
    /// Distance between target and sent pose over the followed frames, radians.
    target_distance_rad: Distance,
    /// Largest step of each DOF between consecutive commands sent (ramp included), radians.
    max_sent_step_rad: [f64; 9],
    /// The speed limit's step per frame of each DOF (URDF velocity × frame time), radians.
    max_step_limit_rad: [f64; 9],
    /// Commands whose change of speed exceeded the acceleration limit (stops the guard forced).
    accel_exceeded: usize,
    /// Frames the retarget node could not map (it repeated the previous pose).
    held: usize,
    /// Largest frame-to-frame change of each DOF in the followed retargeted trajectory (a
    /// skipped reference frame excluded), radians.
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
    /// The retargeted target (for a skipped frame: retargeted here, never sent).
    q: [f64; 9],
    clamped: u16,
    /// The retarget node repeated the previous pose.
    unmapped: bool,
    /// The command that answered it; `None` for a skipped frame.
    cmd: Option<RobotCommand>,
}

impl Row {
    fn skipped(&self) -> bool {
        self.cmd.is_none()
    }
    fn flag(&self, bit: u32) -> bool {
        self.cmd.is_some_and(|c| c.flags & bit != 0)
    }
}

/// Pairs every file frame with its pose and the command that answered it. The learner's
/// command for robot tick k carries the latest teacher pose of a tick before k, so the frame
/// sent at capture time t is answered by the command stamped t + one frame period. A skipped
/// reference frame is retargeted here for its row (`skipped_q`).
fn rows(
    collected: &Collected,
    plan: &MimicPlan,
    frames: usize,
    skipped_q: &[RetargetedQ],
) -> Result<Vec<Row>> {
    let (lost_poses, lost_commands) = collected.missing;
    if lost_poses + lost_commands > 0 {
        bail!(
            "the collector lost {lost_poses} retargeted pose(s) and {lost_commands} robot \
             command(s) (queue overflow)"
        );
    }
    let mut out = Vec::with_capacity(frames);
    for i in 0..frames {
        let Some(seq) = plan.sequence_of(i) else {
            let (q, clamped) = *skipped_q.get(i).context("a skipped frame's pose")?;
            out.push(Row {
                q,
                clamped,
                unmapped: false,
                cmd: None,
            });
            continue;
        };
        let Some(pose) = collected.poses.get(&seq) else {
            bail!("frame {i}: no retargeted pose came back from the retarget node");
        };
        let t = pose.header.capture_time_ns + FRAME_PERIOD_NS;
        let Some(cmd) = collected.commands.get(&t) else {
            bail!("frame {i}: no robot command answered it (expected one stamped {t} ns)");
        };
        if CommandMode::from_code(cmd.mode) != Some(CommandMode::Mimic) {
            bail!(
                "frame {i}: the command for it is mode {}: the learner was not mimicking",
                cmd.mode
            );
        }
        out.push(Row {
            q: pose.joints,
            clamped: pose.clamped_dofs(),
            unmapped: pose.flags & POSE_HELD != 0,
            cmd: Some(*cmd),
        });
    }
    Ok(out)
}

/// A skipped frame's retargeted pose and clamp mask.
type RetargetedQ = ([f64; 9], u16);

fn load_mapping(path: Option<&Path>) -> Result<MappingConfig> {
    Ok(match path {
        Some(p) => MappingConfig::from_path(p)?,
        None => MappingConfig::cmu_cgspeed()?,
    })
}

fn write_csv(path: &Path, rows: &[Row], rest: &[f64; 9], dt: f64) -> Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    write!(w, "frame,t")?;
    for i in 0..9 {
        write!(w, ",q{i}")?;
    }
    for i in 0..9 {
        write!(w, ",s{i}")?;
    }
    writeln!(w, ",clamped,rate_limited,collision_limited,skipped")?;
    for (k, r) in rows.iter().enumerate() {
        write!(w, "{k},{:.6}", k as f64 * dt)?;
        for q in r.q {
            write!(w, ",{q:.9}")?;
        }
        // A skipped frame is never sent: the robot is still at rest then.
        let sent = r.cmd.map_or(*rest, |c| c.joints);
        for s in sent {
            write!(w, ",{s:.9}")?;
        }
        writeln!(
            w,
            ",{},{},{},{}",
            r.clamped,
            u8::from(r.flag(COMMAND_RATE_LIMITED)),
            u8::from(r.flag(COMMAND_COLLISION_LIMITED)),
            u8::from(r.skipped())
        )?;
    }
    w.flush()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Runs the command.
pub(crate) fn run(args: &MimicArgs) -> Result<()> {
    // Read up front so that a bad file is named before any node starts.
    let bvh = Bvh::from_path(&args.bvh)?;
    let mapping = load_mapping(args.mapping.as_deref())?;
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
            keep_first_frame: args.keep_first_frame,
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
    let (scene, model) = run.load_scene()?;
    let (_, plan) = runtime::mimic_plan(
        &run,
        &args.bvh,
        args.mapping.as_deref(),
        args.keep_first_frame,
    )?;
    if plan.skipped > 0 {
        eprintln!(
            "{}: frame{} 0{} {} a reference pose (arms straight out, horizontal): skipped \
             (--keep-first-frame follows {})",
            args.bvh.display(),
            if plan.skipped > 1 { "s" } else { "" },
            if plan.skipped > 1 {
                format!("..{}", plan.skipped - 1)
            } else {
                String::new()
            },
            if plan.skipped > 1 { "are" } else { "is" },
            if plan.skipped > 1 { "them" } else { "it" },
        );
    }
    // The skipped frames' rows: retargeted here as the retarget node would have.
    let mut local = Retargeter::for_skeleton(bvh.skeleton(), &mapping, *model.limits())?;
    let mut skipped_q = Vec::with_capacity(plan.skipped);
    for row in bvh.frames().take(plan.skipped) {
        let p = local.step(TeacherFrame::Skeleton(row))?;
        skipped_q.push((p.q, p.clamped.bits()));
    }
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
    let rows = rows(&collected, &plan, bvh.num_frames(), &skipped_q)?;
    let rest = scene.robot.rest_pose;
    if let Some(p) = &args.out {
        write_csv(p, &rows, &rest, dt)?;
    }
    let limits = model.motion_limits(scene.robot.max_acceleration_rad_s2)?;
    let summary = summarise(
        args,
        &bvh,
        &plan,
        &rows,
        &collected,
        &model,
        &limits,
        scene.frame_dt(),
    )?;
    let summary = Summary {
        lost: report.lost,
        wall_s,
        realtime,
        ..summary
    };
    if let Some(dir) = &args.figure {
        let stem = args
            .bvh
            .file_stem()
            .map_or_else(|| "clip".into(), |s| s.to_string_lossy().into_owned());
        figure(&rows, dt, args.figure_dof, dir, &format!("mimic-{stem}"))?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print(&summary);
    }
    Ok(())
}

/// The figure of one joint: target and sent over the followed frames, the collision-limited
/// spans shaded.
fn figure(rows: &[Row], dt: f64, dof: Option<u8>, dir: &Path, stem: &str) -> Result<()> {
    use crate::experiment::plot::{TrackFigure, save};
    let followed = || {
        rows.iter()
            .enumerate()
            .filter_map(|(k, r)| Some((k, r, r.cmd?)))
    };
    let dof = dof.map_or_else(
        || {
            // The DOF the guard kept farthest from its target.
            let mut worst = [0.0f64; 9];
            for (_, r, c) in followed().filter(|(_, r, _)| r.flag(COMMAND_COLLISION_LIMITED)) {
                for (i, w) in worst.iter_mut().enumerate() {
                    *w = w.max((r.q[i] - c.joints[i]).abs());
                }
            }
            (0..9)
                .max_by(|&a, &b| worst[a].total_cmp(&worst[b]))
                .unwrap_or(0)
        },
        usize::from,
    );
    let points: Vec<(f64, f64, f64)> = followed()
        .map(|(k, r, c)| (k as f64 * dt, r.q[dof], c.joints[dof]))
        .collect();
    let mut limited: Vec<(f64, f64)> = Vec::new();
    for (k, r, _) in followed() {
        if r.flag(COMMAND_COLLISION_LIMITED) {
            let (a, b) = (k as f64 * dt - dt / 2.0, k as f64 * dt + dt / 2.0);
            match limited.last_mut() {
                Some(last) if (last.1 - a).abs() < 1e-9 => last.1 = b,
                _ => limited.push((a, b)),
            }
        }
    }
    let name = vocabulary::Dof::ALL[dof].name();
    let fig = TrackFigure {
        title: format!("{stem}: {name} — retargeted target and the pose sent"),
        y_label: format!("{name} (rad)"),
        points,
        limited,
        note: "sent = within the URDF's joint and speed limits and the scene's acceleration \
               limit, then the nearest pose the collision guard lets through"
            .into(),
    };
    for p in save(&fig, dir, stem)? {
        eprintln!("figure: {}", p.display());
    }
    Ok(())
}

fn pair_names(pairs: impl Iterator<Item = (u8, u8)>) -> Vec<(String, String)> {
    let name = |i: u8| {
        LinkId::ALL
            .get(usize::from(i))
            .map_or_else(|| format!("link{i}"), |l| l.urdf_name().to_string())
    };
    pairs.map(|(a, b)| (name(a), name(b))).collect()
}

/// The summary of the rows and every command (the ramp's too).
#[allow(clippy::too_many_arguments)] // reason: one call site; the parts are all different
fn summarise(
    args: &MimicArgs,
    bvh: &Bvh,
    plan: &MimicPlan,
    rows: &[Row],
    collected: &Collected,
    model: &sim::RobotModel,
    limits: &vocabulary::MotionLimits,
    frame_dt: f64,
) -> Result<Summary> {
    let guard = CollisionGuard::new(model);
    let sent: Vec<[f64; 9]> = collected.commands.values().map(|c| c.joints).collect();
    let ramp_cmds = collected
        .commands
        .values()
        .filter(|c| c.flags & COMMAND_RAMP != 0)
        .count();
    let first = rows.iter().find_map(|r| r.cmd.map(|c| (r.q, c)));
    let (residual, reached) = first.map_or((0.0, true), |(q, c)| {
        let d = sim::distance(&q, &c.joints);
        (d, c.flags & COMMAND_RAMP == 0 || d == 0.0)
    });
    let mut s = Summary {
        bvh: args.bvh.display().to_string(),
        frames: rows.len(),
        frame_rate_hz: bvh.frame_rate(),
        skipped: plan.skipped,
        ramp: Ramp {
            planned_s: plan.ramp_s,
            ticks: plan.ramp_ticks,
            commands: ramp_cmds,
            reached,
            residual_rad: residual,
        },
        clamped: 0,
        clamped_per_dof: [0; 9],
        rate_limited: 0,
        collision_limited: 0,
        collision_limited_s: 0.0,
        limited_frames: Vec::new(),
        blocked: 0,
        blocked_frames: Vec::new(),
        no_progress: 0,
        no_progress_fraction: 0.0,
        no_progress_collision: 0,
        target_distance_rad: Distance {
            mean: 0.0,
            max: 0.0,
        },
        max_sent_step_rad: sim::largest_steps(&sent),
        max_step_limit_rad: limits.max_step(frame_dt),
        accel_exceeded: collected
            .commands
            .values()
            .filter(|c| c.accel_exceeded != 0)
            .count(),
        held: 0,
        max_jump_rad: [0.0; 9],
        commands: collected.commands.len(),
        lost: BTreeMap::new(),
        wall_s: 0.0,
        realtime: false,
        processes: args.processes,
        record: args.record.clone(),
    };
    let mut pairs: Vec<(LinkId, LinkId)> = Vec::new();
    let (mut changed, mut distance_sum, mut followed) = (0usize, 0.0, 0usize);
    let mut prev: Option<&Row> = None;
    for (k, r) in rows.iter().enumerate() {
        let mask = r.clamped;
        s.clamped += usize::from(mask != 0);
        for (i, n) in s.clamped_per_dof.iter_mut().enumerate() {
            *n += usize::from(mask & (1 << i) != 0);
        }
        s.held += usize::from(r.unmapped);
        // The jumps of what the robot is asked to follow: a skipped frame is not.
        if let Some(p) = prev.filter(|p| !p.skipped() && !r.skipped()) {
            for (i, m) in s.max_jump_rad.iter_mut().enumerate() {
                *m = m.max((r.q[i] - p.q[i]).abs());
            }
        }
        let Some(c) = r.cmd else {
            prev = Some(r);
            continue;
        };
        followed += 1;
        let d = sim::distance(&r.q, &c.joints);
        distance_sum += d;
        s.target_distance_rad.max = s.target_distance_rad.max.max(d);
        s.rate_limited += usize::from(c.flags & COMMAND_RATE_LIMITED != 0);
        // Progress toward a changed target: the pose sent now is closer to it than the last.
        if let Some(pc) = prev.and_then(|p| p.cmd)
            && r.q != prev.map_or(r.q, |p| p.q)
        {
            changed += 1;
            if d >= sim::distance(&r.q, &pc.joints) {
                s.no_progress += 1;
                s.no_progress_collision += usize::from(c.flags & COMMAND_COLLISION_LIMITED != 0);
            }
        }
        if c.flags & COMMAND_COLLISION_LIMITED != 0 {
            s.collision_limited += 1;
            s.limited_frames.push(Limited {
                frame: k as u64,
                distance_rad: d,
                held: c.flags & COMMAND_GUARD_BLOCKED != 0,
                pairs: pair_names(c.limiting_pairs()),
            });
        }
        if c.flags & COMMAND_GUARD_BLOCKED != 0 {
            s.blocked += 1;
            // The decision is the learner's (the command's flag); the pairs explain it.
            guard.check_into(&r.q, &mut pairs)?;
            s.blocked_frames.push(Blocked {
                frame: k as u64,
                pairs: pairs
                    .iter()
                    .map(|(a, b)| (a.urdf_name().to_string(), b.urdf_name().to_string()))
                    .collect(),
            });
        }
        prev = Some(r);
    }
    s.collision_limited_s = s.collision_limited as f64 * frame_dt;
    s.target_distance_rad.mean = if followed > 0 {
        distance_sum / followed as f64
    } else {
        0.0
    };
    s.no_progress_fraction = if changed > 0 {
        s.no_progress as f64 / changed as f64
    } else {
        0.0
    };
    Ok(s)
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
    if s.skipped > 0 {
        println!("  reference pose skipped: {} frame(s)", s.skipped);
    }
    println!(
        "  ramp to the first pose: {:.2} s planned, {} commands, {} (residual {:.4} rad)",
        s.ramp.planned_s,
        s.ramp.commands,
        if s.ramp.reached {
            "reached"
        } else {
            "not reached"
        },
        s.ramp.residual_rad
    );
    println!(
        "  clamped frames: {} (per DOF {:?})",
        s.clamped, s.clamped_per_dof
    );
    println!(
        "  speed-limited frames: {}; collision-limited: {} ({:.2} s), of which held: {}",
        s.rate_limited, s.collision_limited, s.collision_limited_s, s.blocked
    );
    for b in &s.blocked_frames {
        println!("    held at frame {}: {:?}", b.frame, b.pairs);
    }
    println!(
        "  no progress toward a changed target: {} frames ({:.2} %; {} collision-limited)",
        s.no_progress,
        100.0 * s.no_progress_fraction,
        s.no_progress_collision
    );
    println!(
        "  target − sent (rad): mean {:.4}, max {:.4}",
        s.target_distance_rad.mean, s.target_distance_rad.max
    );
    println!(
        "  largest sent step (rad): {:.4?} (limit {:.4?})",
        s.max_sent_step_rad, s.max_step_limit_rad
    );
    if s.accel_exceeded > 0 {
        println!(
            "  commands over the acceleration limit (guard stops): {}",
            s.accel_exceeded
        );
    }
    if s.held > 0 {
        println!(
            "  frames that could not be retargeted (previous pose held): {}",
            s.held
        );
    }
    println!(
        "  max frame-to-frame jump of the target (rad): {:.3?}",
        s.max_jump_rad
    );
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
