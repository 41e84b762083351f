//! The mocap source node: the simulated teacher acting out a script (frames of its joints and
//! its box, and its key presses), a BVH file, or the recorded inputs of an MCAP log.
//!
//! Every frame is stamped at the source with its tick's capture time and a sequence number.
//! Key presses are events published *before* the frame of the same tick (the learner relies
//! on it, see [`super`]). In fast mode the source waits whenever it is [`FLOW_WINDOW`] ticks
//! ahead of the learner's latest robot command; in real time it never waits for anyone.

use anyhow::{Context, Result, bail};
use pipeline::messages::Mode as WireMode;
use pipeline::{
    Event, EventKind, FRAME_PERIOD_NS, Header, MocapFrame, NodeContext, ObjectPose, PaceMode,
    Pacer, Publisher, RobotCommand, Stamper, Subscriber,
};
use sim::{Action, Instructor, Teacher};

use super::{
    FAST_EPOCH_NS, FLOW_WINDOW, Pace, RunConfig, SOURCE_TEACHER, SourceSpec, Step, mark_ready,
    object_in_vicon, wait_until,
};

/// Converts the learner's mode to its wire code.
pub(crate) fn wire_mode(m: imitation::Mode) -> WireMode {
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
pub(crate) fn run(ctx: &NodeContext, run: &RunConfig) -> Result<()> {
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
    mark_ready(run, ctx.name())?;
    match &run.source {
        SourceSpec::Teacher(steps) => teacher(&mut out, run, steps),
        SourceSpec::Bvh { path, .. } => bvh(&mut out, path),
        SourceSpec::Replay(path) => replay(&mut out, path),
    }
}

fn teacher(out: &mut Emitter<'_>, run: &RunConfig, steps: &[Step]) -> Result<()> {
    let (scene, model) = run.load_scene()?;
    let mut teacher = Teacher::new(&scene, &model).context("building the simulated teacher")?;
    let roster = Instructor::roster();
    let rest = scene.teacher.station.rest_pose;
    let box_start = object_in_vicon(&teacher.box_start());
    let (mut joints, mut object) = (rest, box_start);
    for step in steps {
        match *step {
            Step::SetMode(m) => {
                let Some(t) = out.tick()? else { return Ok(()) };
                out.key(t, |h| Event::mode_switch(h, wire_mode(m)))?;
                out.joints(t, &joints, Some(object))?;
            }
            Step::Rest(n) => {
                (joints, object) = (rest, box_start);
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
                let demo = teacher
                    .demonstrate(Action { kind, variant }, &who, seed, 0.0)
                    .with_context(|| format!("demonstrating {kind:?} v{variant}"))?;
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
    let bvh = retarget::Bvh::from_path(path)
        .with_context(|| format!("reading BVH {}", path.display()))?;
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
    let log = pipeline::record::LogReader::open(path)?.read_all()?;
    let mut last: Option<MocapFrame> = None;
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
    out.key(t, |h| Event::mode_switch(h, WireMode::Idle))?;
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
