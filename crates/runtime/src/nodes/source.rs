//! The mocap source node: the simulated teacher acting out a script (frames of its joints and
//! its box, and its key presses), a BVH file, or the recorded inputs of an MCAP log.
//!
//! Every frame is stamped at the source with its tick's capture time and a sequence number.
//! Key presses are events published *before* the frame of the same tick (the learner relies
//! on it, see [`super`]). In fast mode the source waits whenever it is [`FLOW_WINDOW`] ticks
//! ahead of the learner's latest robot command; in real time it never waits for anyone.

use std::sync::mpsc::{RecvTimeoutError, TryRecvError};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use pipeline::Mode as WireMode;
use pipeline::{
    Event, EventKind, FRAME_PERIOD_NS, Header, MocapFrame, NodeContext, ObjectPose, PaceMode,
    Pacer, Publisher, RobotCommand, Stamper, Subscriber,
};
use sim::{Action, ActionKind, Instructor, Teacher};

use super::Env;
use crate::run::{
    FAST_EPOCH_NS, FLOW_WINDOW, Pace, RunConfig, SOURCE_TEACHER, SourceSpec, Step, object_in_vicon,
    wait_until,
};
use crate::shared::Shared;

/// Converts the learner's mode to its wire code.
pub(super) fn wire_mode(m: imitation::Mode) -> WireMode {
    match m {
        imitation::Mode::Idle => WireMode::Idle,
        imitation::Mode::Mimic => WireMode::Mimic,
        imitation::Mode::Watch => WireMode::Watch,
        imitation::Mode::Imitate => WireMode::Imitate,
    }
}

struct Emitter<'a> {
    ctx: &'a NodeContext,
    mocap: Publisher<MocapFrame>,
    events: Publisher<Event>,
    progress: Subscriber<RobotCommand>,
    frames: Stamper,
    keys: Stamper,
    pacer: Pacer,
    fast: bool,
    /// Capture time of the learner's latest robot command (its progress).
    learner_ns: u64,
}

impl Emitter<'_> {
    /// Waits until the learner is close enough to `t` (fast mode); `false` if stopped.
    fn flow(&mut self, t: u64) -> Result<bool> {
        if !self.fast {
            return Ok(!self.ctx.stop_requested());
        }
        let limit = FLOW_WINDOW * FRAME_PERIOD_NS;
        let progress = &self.progress;
        let learner_ns = &mut self.learner_ns;
        wait_until(self.ctx, || {
            progress.drain(|c| *learner_ns = (*learner_ns).max(c.header.capture_time_ns))?;
            Ok(t <= learner_ns.saturating_add(limit))
        })
    }

    /// The next tick's capture time, after pacing and flow control; `None` once stopped.
    fn tick(&mut self) -> Result<Option<u64>> {
        let t = self.pacer.wait(&**self.ctx.clock()).deadline_ns;
        Ok(self.flow(t)?.then_some(t))
    }

    fn key(&mut self, t: u64, make: impl FnOnce(Header) -> Event) -> Result<()> {
        let e = make(self.keys.stamp(t));
        self.events.send(&e)?;
        Ok(())
    }

    fn joints(&mut self, t: u64, joints: &[f64; 9], object: Option<ObjectPose>) -> Result<()> {
        let mut f = MocapFrame::robot_joints(self.frames.stamp(t), *joints);
        if let Some(o) = object {
            f.push_object(o);
        }
        self.mocap.send(&f)?;
        Ok(())
    }
}

/// Runs the source until its script is over and then streams idle frames until stopped.
pub(super) fn run(ctx: &NodeContext, env: &Env) -> Result<()> {
    let run = &env.run;
    let fast = run.pace == Pace::Fast;
    // Tick 0: a fixed virtual epoch in fast mode (reproducible), now in real time.
    let t0 = if fast {
        FAST_EPOCH_NS
    } else {
        ctx.clock().now_ns()
    };
    let mut out = Emitter {
        ctx,
        mocap: ctx.publisher()?,
        events: ctx.publisher()?,
        progress: ctx.subscriber()?,
        frames: Stamper::new(SOURCE_TEACHER),
        keys: Stamper::new(SOURCE_TEACHER),
        pacer: Pacer::builder()
            .mode(if fast {
                PaceMode::Fast
            } else {
                PaceMode::Realtime
            })
            .build(t0)?,
        fast,
        learner_ns: t0,
    };
    env.mark_ready(ctx.name())?;
    match &run.source {
        SourceSpec::Teacher(steps) => teacher(&mut out, run, steps),
        SourceSpec::Bvh { path, .. } => bvh(&mut out, path),
        SourceSpec::Replay(path) => replay(&mut out, path),
        SourceSpec::Mimic {
            path,
            mapping,
            keep_first_frame,
        } => mimic(&mut out, run, path, mapping.as_deref(), *keep_first_frame),
        SourceSpec::Interactive { mode } => interactive(&mut out, run, &env.shared, *mode),
    }
}

fn teacher(out: &mut Emitter<'_>, run: &RunConfig, steps: &[Step]) -> Result<()> {
    let (scene, model) = run.load_scene()?;
    let mut teacher = Teacher::new(&scene, &model).context("building the simulated teacher")?;
    let roster = Instructor::roster();
    let rest = scene.teacher.station.rest_pose;
    let box_start = object_in_vicon(&teacher.box_start());
    let (mut joints, mut object) = (rest, box_start);
    // Where the last demonstration left the teacher's box (O_v), and whether the next one
    // starts from there (after `Step::KeepBox`).
    let mut box_end = teacher.box_start();
    let mut from_here = false;
    for step in steps {
        match *step {
            Step::SetMode(m) => {
                let Some(t) = out.tick()? else { return Ok(()) };
                out.key(t, |h| Event::mode_switch(h, wire_mode(m)))?;
                out.joints(t, &joints, Some(object))?;
            }
            Step::Rest(n) => {
                (joints, object) = (rest, box_start);
                from_here = false;
                for _ in 0..n {
                    let Some(t) = out.tick()? else { return Ok(()) };
                    out.joints(t, &joints, Some(object))?;
                }
            }
            Step::KeepBox(n) => {
                joints = rest;
                from_here = true;
                for _ in 0..n {
                    let Some(t) = out.tick()? else { return Ok(()) };
                    out.joints(t, &joints, Some(object))?;
                }
            }
            Step::Demo {
                kind,
                variant,
                instructor,
                seed,
                speed,
            } => {
                let mut who = roster[instructor % roster.len()].clone();
                who.speed *= speed;
                let action = Action { kind, variant };
                let demo = if std::mem::take(&mut from_here) {
                    teacher.demonstrate_from(action, &who, seed, 0.0, &box_end)
                } else {
                    teacher.demonstrate(action, &who, seed, 0.0)
                }
                .with_context(|| format!("demonstrating {kind:?} v{variant}"))?;
                box_end = demo.object_end();
                for (i, f) in demo.frames.iter().enumerate() {
                    let Some(t) = out.tick()? else { return Ok(()) };
                    if i == 0 {
                        out.key(t, |h| Event::new(h, EventKind::SegmentStart))?;
                    }
                    (joints, object) = (f.joints, object_in_vicon(&f.object_pose));
                    out.joints(t, &joints, Some(object))?;
                }
                let Some(t) = out.tick()? else { return Ok(()) };
                out.key(t, |h| Event::new(h, EventKind::SegmentEnd))?;
                out.joints(t, &joints, Some(object))?;
            }
            Step::CaptureGoalAt(offset) => {
                // In O_v: the offset turned by the teacher's base and grown to its size.
                let base = scene.teacher.station.base.isometry();
                let d = sim::nalgebra::Vector3::from(offset) * scene.teacher.scale;
                let pose =
                    sim::nalgebra::Translation3::from(base.rotation * d) * teacher.box_start();
                object = object_in_vicon(&pose);
                let Some(t) = out.tick()? else { return Ok(()) };
                out.key(t, |h| {
                    let mut e = Event::new(h, EventKind::GoalCapture);
                    e.object = object;
                    e
                })?;
                out.joints(t, &joints, Some(object))?;
            }
            Step::CaptureGoal => {
                let Some(t) = out.tick()? else { return Ok(()) };
                // No object in the event: the learner takes the teacher's latest observation.
                out.key(t, |h| Event::new(h, EventKind::GoalCapture))?;
                out.joints(t, &joints, Some(object))?;
            }
        }
    }
    while let Some(t) = out.tick()? {
        out.joints(t, &joints, Some(object))?;
    }
    Ok(())
}

fn bvh(out: &mut Emitter<'_>, path: &std::path::Path) -> Result<()> {
    let bvh = retarget::Bvh::from_path(path)?;
    let skeleton_frame = |h: Header, row: &[f64]| {
        MocapFrame::skeleton(h, row).with_context(|| {
            format!(
                "{}: {} channels per frame, more than a mocap frame carries",
                path.display(),
                row.len()
            )
        })
    };
    let mut last: Option<Vec<f64>> = None;
    for (i, row) in bvh.frames().enumerate() {
        let Some(t) = out.tick()? else { return Ok(()) };
        if i == 0 {
            out.key(t, |h| Event::mode_switch(h, WireMode::Watch))?;
            out.key(t, |h| Event::new(h, EventKind::SegmentStart))?;
        }
        let f = skeleton_frame(out.frames.stamp(t), row)?;
        out.mocap.send(&f)?;
        last = Some(row.to_vec());
    }
    let Some(last) = last else {
        bail!("{}: the BVH file has no frames", path.display());
    };
    let Some(t) = out.tick()? else { return Ok(()) };
    out.key(t, |h| Event::new(h, EventKind::SegmentEnd))?;
    out.key(t, |h| Event::mode_switch(h, WireMode::Idle))?;
    loop {
        let f = skeleton_frame(out.frames.stamp(t), &last)?;
        out.mocap.send(&f)?;
        if out.tick()?.is_none() {
            return Ok(());
        }
    }
}

fn replay(out: &mut Emitter<'_>, path: &std::path::Path) -> Result<()> {
    // A log cut by a crash replays its intact prefix (`hoapimit replay` says so).
    let (log, _) = pipeline::record::LogReader::open(path)?.read_prefix()?;
    let mut last: Option<MocapFrame> = None;
    let mut next_key = 0;
    // The learner's clock starts at the log's first frame: a real-time recording's capture
    // times are the wall clock's, not the fast epoch, and flow control would wait for a
    // learner that cannot start (a replay of any real-time log hung here).
    if let Some(first) = log.iter().find_map(|m| match &m.message {
        pipeline::AnyMessage::Mocap(f) => Some(f.header.capture_time_ns),
        _ => None,
    }) {
        out.learner_ns = first;
    }
    for m in log {
        match m.message {
            pipeline::AnyMessage::Mocap(f) => {
                if !out.flow(f.header.capture_time_ns)? {
                    return Ok(());
                }
                out.mocap.send(&f)?;
                last = Some(f);
            }
            // Only the teacher's keys are inputs: the robot's resets are recomputed.
            pipeline::AnyMessage::Event(e) if e.header.source_id == SOURCE_TEACHER => {
                out.events.send(&e)?;
                next_key = e.header.sequence + 1;
            }
            _ => {}
        }
    }
    let Some(mut f) = last else {
        bail!("{}: the log holds no mocap frames", path.display());
    };
    // The log ended before the run's stop rule fired: end the run there, as the idle key does.
    let mut seq = f.header.sequence + 1;
    let t = f.header.capture_time_ns + FRAME_PERIOD_NS;
    // Numbered after the recorded keys: the learner takes a repeated number for a repeat.
    out.events.send(&Event::mode_switch(
        Header::new(SOURCE_TEACHER, next_key, t),
        WireMode::Idle,
    ))?;
    let mut t = t;
    loop {
        if !out.flow(t)? {
            return Ok(());
        }
        f.header = Header::new(SOURCE_TEACHER, seq, t);
        out.mocap.send(&f)?;
        seq += 1;
        t += FRAME_PERIOD_NS;
    }
}

/// Ticks at which the frames of a file with frame period `dt_s` are sent: one frame per tick
/// when the file runs at the pipeline's 120 Hz (within 1 %: files round their frame time),
/// otherwise frame i at the tick nearest its time. Files faster than 120 Hz would need two
/// frames on one tick, which would leave one without a robot command: refused.
pub fn mimic_ticks(dt_s: f64, frames: usize, path: &std::path::Path) -> Result<Vec<u64>> {
    let period = FRAME_PERIOD_NS as f64 * 1e-9;
    if !(dt_s.is_finite() && dt_s > 0.0) {
        bail!(
            "{}: frame time {dt_s} s is not a positive number",
            path.display()
        );
    }
    let ratio = dt_s / period;
    if (ratio - 1.0).abs() < 0.01 {
        return Ok((0..frames as u64).collect());
    }
    if ratio < 1.0 {
        bail!(
            "{}: {:.1} Hz; mimic through the pipeline follows files of at most 120 Hz (its tick)",
            path.display(),
            1.0 / dt_s
        );
    }
    Ok((0..frames)
        .map(|i| (i as f64 * ratio).round() as u64)
        .collect())
}

/// Mimicry (§II, Fig. 2b) as [`crate::MimicPlan`] says: the mimic key; the first followed
/// frame held through the ramp; every followed file frame on its tick (a leading reference
/// pose is not sent); then the idle key, which ends the run (the learner stops on it), then
/// the last frame again until stopped.
fn mimic(
    out: &mut Emitter<'_>,
    run: &RunConfig,
    path: &std::path::Path,
    mapping: Option<&std::path::Path>,
    keep_first_frame: bool,
) -> Result<()> {
    let (bvh, plan) = crate::mimic_plan(run, path, mapping, keep_first_frame)?;
    let lead = plan.ramp_ticks;
    let ticks: Vec<u64> = (0..lead)
        .chain(plan.ticks.iter().map(|t| t + lead))
        .collect();
    let Some(&last_tick) = ticks.last() else {
        bail!("{}: the BVH file has no frames", path.display());
    };
    let first = bvh
        .frame(plan.skipped)
        .context("the first followed frame")?;
    let rows = std::iter::repeat_n(first, lead as usize).chain(bvh.frames().skip(plan.skipped));
    let skeleton_frame = |h: Header, row: &[f64]| {
        MocapFrame::skeleton(h, row).with_context(|| {
            format!(
                "{}: {} channels per frame, more than a mocap frame carries",
                path.display(),
                row.len()
            )
        })
    };
    let mut frames = rows.zip(&ticks).peekable();
    let mut last: &[f64] = &[];
    for tick in 0..=last_tick + 1 {
        let Some(t) = out.tick()? else { return Ok(()) };
        if tick == 0 {
            out.key(t, |h| Event::mode_switch(h, WireMode::Mimic))?;
        }
        if tick == last_tick + 1 {
            out.key(t, |h| Event::mode_switch(h, WireMode::Idle))?;
        }
        if let Some((row, _)) = frames.next_if(|(_, k)| **k == tick) {
            out.mocap.send(&skeleton_frame(out.frames.stamp(t), row)?)?;
            last = row;
        } else if tick == last_tick + 1 {
            // The idle key travels with a frame, as every key does (the learner's watermark).
            out.mocap
                .send(&skeleton_frame(out.frames.stamp(t), last)?)?;
        }
    }
    while let Some(t) = out.tick()? {
        out.mocap
            .send(&skeleton_frame(out.frames.stamp(t), last)?)?;
    }
    Ok(())
}

/// A key the human teacher presses in interactive mode (in the paper "the human presses
/// keys" to start and stop a demonstration, capture the goal and switch modes, §II-A, §IV).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// The simulated teacher demonstrates this action, with the start and stop keys around
    /// it unless a manual segment is open.
    Demo(ActionKind),
    /// Start a segment by hand, or stop the open one.
    Segment,
    /// Capture the goal: the box where it is now.
    Goal,
    /// Switch to this mode.
    Mode(imitation::Mode),
    /// Let one second (120 frames) pass: in fast mode time moves only through keys, so a
    /// script waits for the robot's attempts with it.
    Wait,
    /// End the run (the idle key): the learner stops and saves its database.
    Quit,
}

/// The key map, as the help line shows it.
pub const KEY_HELP: &str = "1 one-hand lift · 2 two-hand lift · f/l/r push \
     forward/left/right · s segment start/stop · g goal · w watch · i imitate · m mimic · \
     . wait 1 s · q quit";

impl Key {
    /// The key bound to `c`, if any.
    pub fn from_char(c: char) -> Option<Self> {
        Some(match c {
            '1' => Key::Demo(ActionKind::LiftOneHand),
            '2' => Key::Demo(ActionKind::LiftTwoHands),
            'f' => Key::Demo(ActionKind::PushForward),
            'l' => Key::Demo(ActionKind::PushLeft),
            'r' => Key::Demo(ActionKind::PushRight),
            's' => Key::Segment,
            'g' => Key::Goal,
            'w' => Key::Mode(imitation::Mode::Watch),
            'i' => Key::Mode(imitation::Mode::Imitate),
            'm' => Key::Mode(imitation::Mode::Mimic),
            '.' => Key::Wait,
            'q' => Key::Quit,
            _ => return None,
        })
    }
}

/// What the interactive teacher has done so far, for the status line and the summary.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct KeyLog {
    /// Every demonstration bracketed by its own start/stop keys, in order.
    pub demos: Vec<ActionKind>,
    /// Segments started and stopped by hand.
    pub manual_segments: usize,
    /// Keys applied.
    pub keys: usize,
    /// The mode last pressed.
    pub mode: Option<imitation::Mode>,
    /// Whether a manual segment is open.
    pub segment_open: bool,
}

/// Frames the teacher stands at rest, box put back, before each demonstration (as in the
/// scripted sessions).
const REST_BEFORE_DEMO: u32 = 30;

/// The simulated teacher driven by keys. In real time the teacher stands still between keys
/// while the ticks go on (the robot keeps working); in fast mode no tick passes without a key
/// (`.` lets one second pass), so a key script gives the same run every time.
fn interactive(
    out: &mut Emitter<'_>,
    run: &RunConfig,
    shared: &Shared,
    start: imitation::Mode,
) -> Result<()> {
    let keys = shared
        .take_keys()
        .context("interactive source: no key stream (it runs only inside the command's process)")?;
    let (scene, model) = run.load_scene()?;
    let mut teacher = Teacher::new(&scene, &model).context("building the simulated teacher")?;
    let roster = Instructor::roster();
    let rest = scene.teacher.station.rest_pose;
    let box_start = object_in_vicon(&teacher.box_start());
    let (mut joints, mut object) = (rest, box_start);
    let mut segment_open = false;
    let mut demos = 0u64;
    let Some(t) = out.tick()? else { return Ok(()) };
    out.key(t, |h| Event::mode_switch(h, wire_mode(start)))?;
    out.joints(t, &joints, Some(object))?;
    shared.update_log(|l| l.mode = Some(start));
    loop {
        let key = if out.fast {
            match keys.recv_timeout(Duration::from_millis(20)) {
                Ok(k) => k,
                Err(RecvTimeoutError::Timeout) if out.ctx.stop_requested() => return Ok(()),
                Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => Key::Quit,
            }
        } else {
            match keys.try_recv() {
                Ok(k) => k,
                Err(TryRecvError::Empty) => {
                    let Some(t) = out.tick()? else { return Ok(()) };
                    out.joints(t, &joints, Some(object))?;
                    continue;
                }
                Err(TryRecvError::Disconnected) => Key::Quit,
            }
        };
        match key {
            Key::Demo(kind) => {
                for _ in 0..REST_BEFORE_DEMO {
                    let Some(t) = out.tick()? else { return Ok(()) };
                    (joints, object) = (rest, box_start);
                    out.joints(t, &joints, Some(object))?;
                }
                let who = &roster[(demos as usize) % roster.len()];
                let seed = run.seed.wrapping_mul(1000).wrapping_add(demos);
                demos += 1;
                let demo = teacher
                    .demonstrate(Action { kind, variant: 0 }, who, seed, 0.0)
                    .with_context(|| format!("demonstrating {kind:?}"))?;
                let bracket = !segment_open;
                for (i, f) in demo.frames.iter().enumerate() {
                    let Some(t) = out.tick()? else { return Ok(()) };
                    if i == 0 && bracket {
                        out.key(t, |h| Event::new(h, EventKind::SegmentStart))?;
                    }
                    (joints, object) = (f.joints, object_in_vicon(&f.object_pose));
                    out.joints(t, &joints, Some(object))?;
                }
                if bracket {
                    let Some(t) = out.tick()? else { return Ok(()) };
                    out.key(t, |h| Event::new(h, EventKind::SegmentEnd))?;
                    out.joints(t, &joints, Some(object))?;
                }
                shared.update_log(|l| {
                    l.keys += 1;
                    if bracket {
                        l.demos.push(kind);
                    }
                });
            }
            Key::Segment => {
                let Some(t) = out.tick()? else { return Ok(()) };
                let kind = if segment_open {
                    EventKind::SegmentEnd
                } else {
                    EventKind::SegmentStart
                };
                out.key(t, |h| Event::new(h, kind))?;
                out.joints(t, &joints, Some(object))?;
                segment_open = !segment_open;
                shared.update_log(|l| {
                    l.keys += 1;
                    l.segment_open = segment_open;
                    if !segment_open {
                        l.manual_segments += 1;
                    }
                });
            }
            Key::Goal => {
                let Some(t) = out.tick()? else { return Ok(()) };
                // As the scripted teacher: the learner takes the teacher's latest observation.
                out.key(t, |h| Event::new(h, EventKind::GoalCapture))?;
                out.joints(t, &joints, Some(object))?;
                shared.update_log(|l| l.keys += 1);
            }
            Key::Mode(m) => {
                let Some(t) = out.tick()? else { return Ok(()) };
                out.key(t, |h| Event::mode_switch(h, wire_mode(m)))?;
                out.joints(t, &joints, Some(object))?;
                shared.update_log(|l| {
                    l.keys += 1;
                    l.mode = Some(m);
                });
            }
            Key::Wait => {
                for _ in 0..pipeline::FRAME_RATE_HZ {
                    let Some(t) = out.tick()? else { return Ok(()) };
                    out.joints(t, &joints, Some(object))?;
                }
                shared.update_log(|l| l.keys += 1);
            }
            Key::Quit => {
                let Some(t) = out.tick()? else { return Ok(()) };
                out.key(t, |h| Event::mode_switch(h, WireMode::Idle))?;
                out.joints(t, &joints, Some(object))?;
                shared.update_log(|l| {
                    l.keys += 1;
                    l.mode = Some(imitation::Mode::Idle);
                });
                // The learner stops on the idle key; frames go on until the stop request.
                while let Some(t) = out.tick()? {
                    out.joints(t, &joints, Some(object))?;
                }
                return Ok(());
            }
        }
    }
}
