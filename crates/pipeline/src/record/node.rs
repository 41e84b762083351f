//! The recorder node: subscribes to every topic and writes MCAP on a thread of its own.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use super::writer::{McapRecorder, RecorderConfig};
use crate::error::{Error, Result};
use crate::messages::{
    AnyMessage, Decision, Event, Message, MocapFrame, ModelUpdate, RecognitionPosterior,
    RetargetedPose, RobotCommand, Topic, WorldState,
};
use crate::pacing::SourceStats;
use crate::transport::{Input, NodeContext, Subscriber, WaitMode};

/// What a recorder run wrote and what it saw lost.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct RecordSummary {
    /// The MCAP file.
    pub path: PathBuf,
    /// Messages written per MCAP channel.
    pub written: BTreeMap<String, u64>,
    /// Sequence counters per pipeline topic (summed over sources): `missing` > 0 means the
    /// recorder's queue overflowed and frames were lost.
    pub sequence: BTreeMap<String, SourceStats>,
    /// Most messages ever waiting for the writer thread.
    pub max_backlog: usize,
}

impl RecordSummary {
    /// Messages lost on the way to the recorder, over all topics.
    pub fn missing(&self) -> u64 {
        self.sequence.values().map(|s| s.missing).sum()
    }
}

impl std::fmt::Display for RecordSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "recorded {}", self.path.display())?;
        for (topic, s) in &self.sequence {
            writeln!(
                f,
                "  {topic:<14} received {:>8}  missing {:>6} in {:>4} gaps  restarts {:>3}  stale {:>3}",
                s.received, s.missing, s.gaps, s.restarts, s.stale
            )?;
        }
        write!(f, "  writer backlog peak {} messages", self.max_backlog)
    }
}

struct Subs {
    mocap: Subscriber<MocapFrame>,
    retargeted: Subscriber<RetargetedPose>,
    command: Subscriber<RobotCommand>,
    world: Subscriber<WorldState>,
    events: Subscriber<Event>,
    recognition: Subscriber<RecognitionPosterior>,
    decisions: Subscriber<Decision>,
    updates: Subscriber<ModelUpdate>,
}

impl Subs {
    fn new(ctx: &NodeContext) -> Result<Self> {
        // The recorder always sleeps on events: spinning it would take the second core.
        let n = ctx.bus().config().subscriber_buffer;
        Ok(Self {
            mocap: ctx.subscriber_with(WaitMode::Event, n)?,
            retargeted: ctx.subscriber_with(WaitMode::Event, n)?,
            command: ctx.subscriber_with(WaitMode::Event, n)?,
            world: ctx.subscriber_with(WaitMode::Event, n)?,
            events: ctx.subscriber_with(WaitMode::Event, n)?,
            recognition: ctx.subscriber_with(WaitMode::Event, n)?,
            decisions: ctx.subscriber_with(WaitMode::Event, n)?,
            updates: ctx.subscriber_with(WaitMode::Event, n)?,
        })
    }

    fn inputs(&self) -> [&dyn Input; 8] {
        [
            &self.mocap,
            &self.retargeted,
            &self.command,
            &self.world,
            &self.events,
            &self.recognition,
            &self.decisions,
            &self.updates,
        ]
    }

    fn drain_into(&self, batch: &mut Vec<AnyMessage>) -> Result<()> {
        fn take<M: Message>(s: &Subscriber<M>, batch: &mut Vec<AnyMessage>) -> Result<()> {
            s.drain(|m| batch.push(m.into_any())).map(|_| ())
        }
        take(&self.mocap, batch)?;
        take(&self.retargeted, batch)?;
        take(&self.command, batch)?;
        take(&self.world, batch)?;
        take(&self.events, batch)?;
        take(&self.recognition, batch)?;
        take(&self.decisions, batch)?;
        take(&self.updates, batch)?;
        // Within one wake-up, write in capture order (stable: ties keep topic order).
        batch.sort_by_key(|m| m.header().capture_time_ns);
        Ok(())
    }

    fn sequence(&self) -> BTreeMap<String, SourceStats> {
        let mut out = BTreeMap::new();
        let mut put = |t: Topic, s: SourceStats| {
            out.insert(t.name().to_string(), s);
        };
        put(Topic::Mocap, self.mocap.total_stats());
        put(Topic::Retargeted, self.retargeted.total_stats());
        put(Topic::RobotCommand, self.command.total_stats());
        put(Topic::World, self.world.total_stats());
        put(Topic::Events, self.events.total_stats());
        put(Topic::Recognition, self.recognition.total_stats());
        put(Topic::Decisions, self.decisions.total_stats());
        put(Topic::ModelUpdates, self.updates.total_stats());
        out
    }
}

/// Runs the recorder in the calling node until the node is asked to stop, then drains what
/// is queued, finishes the file and returns the summary.
///
/// The node thread only copies samples out of shared memory and hands them to a writer
/// thread through an unbounded queue, so neither slow disks nor compression ever make it fall
/// behind the publishers; publishers never wait for it in any case. Its subscriber queues hold
/// the bus's `subscriber_buffer` samples (4.3 s at 120 Hz by default) against scheduling stalls;
/// if they ever overflow, the loss shows as `missing` in the summary.
pub fn run_recorder(
    ctx: &NodeContext,
    path: &Path,
    config: RecorderConfig,
) -> Result<RecordSummary> {
    let subs = Subs::new(ctx)?;
    let mut recorder = McapRecorder::create(path, config)?;
    // Every subscriber and listener exists and the file is open: a supervisor may start the
    // source now (the handshake of `crate::ready`). The port lives until the recorder ends.
    let ready = ctx.ready_port()?;
    ready.signal()?;
    let (tx, rx) = mpsc::channel::<Vec<AnyMessage>>();
    let backlog = Arc::new(AtomicUsize::new(0));
    let writer_backlog = backlog.clone();
    let writer = std::thread::Builder::new()
        .name("mcap-writer".into())
        .spawn(move || -> Result<BTreeMap<String, u64>> {
            for batch in rx {
                writer_backlog.fetch_sub(batch.len(), Ordering::AcqRel);
                for m in &batch {
                    recorder.record(m)?;
                }
            }
            recorder.finish()
        })
        .map_err(|source| Error::Process {
            node: ctx.name().to_string(),
            action: "spawn",
            source,
        })?;

    let mut max_backlog = 0;
    let mut forward = |subs: &Subs| -> Result<bool> {
        let mut batch = Vec::new();
        subs.drain_into(&mut batch)?;
        if batch.is_empty() {
            return Ok(true);
        }
        let queued = backlog.fetch_add(batch.len(), Ordering::AcqRel) + batch.len();
        max_backlog = max_backlog.max(queued);
        Ok(tx.send(batch).is_ok())
    };
    let inputs = subs.inputs();
    let mut writer_alive = true;
    let looped = ctx.wait_loop(&inputs, Duration::from_millis(100), |_| {
        writer_alive = forward(&subs)?;
        Ok(if writer_alive {
            ControlFlow::Continue(())
        } else {
            ControlFlow::Break(())
        })
    });
    // Whatever arrived before the stop is still written.
    let drained = if writer_alive {
        forward(&subs).map(|_| ())
    } else {
        Ok(())
    };
    drop(tx);
    let written = match writer.join() {
        Ok(r) => r?,
        Err(_) => {
            return Err(Error::RecorderGone {
                path: path.to_path_buf(),
            });
        }
    };
    drop(ready);
    looped?;
    drained?;
    Ok(RecordSummary {
        path: path.to_path_buf(),
        written,
        sequence: subs.sequence(),
        max_backlog,
    })
}
