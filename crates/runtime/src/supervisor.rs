//! Running one pipeline: the nodes of a [`RunConfig`] on a bus, started in order behind the
//! readiness handshake, watched until the learner's stop rule fires, stopped, their shared
//! memory released, and the learner's report read back.

use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use pipeline::{Bus, BusConfig, NodeContext, NodeHandle, NodeStatus, Supervisor};

use crate::nodes::{LearnerReport, NodeName, registry};
use crate::run::{RunConfig, SourceSpec};
use crate::shared::{Progress, Shared};

/// Environment variable carrying a node process's [`RunConfig`] as JSON.
pub const ENV_RUN: &str = "HOAPIMIT_RUN";

/// A node of the command's process that only watches the run (e.g. `mimic`'s collector):
/// started as a thread after the pipeline's consumers and before the source, like them it
/// must signal ready (with [`crate::Ready`]), and it is stopped with the recorder, after the
/// learner.
pub struct Observer {
    /// Its name on the bus.
    pub name: &'static str,
    /// Its body, run once on its own thread.
    pub body: ObserverBody,
}

impl std::fmt::Debug for Observer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Observer")
            .field("name", &self.name)
            .finish_non_exhaustive()
    }
}

/// The body of an [`Observer`].
pub type ObserverBody = Box<dyn FnOnce(&NodeContext) -> pipeline::Result<()> + Send>;

/// Makes the command that starts node `name` as a process of its own; the supervisor adds
/// [`ENV_RUN`] and the pipeline's own variables.
pub type ProcessCommand<'a> = &'a dyn Fn(NodeName) -> Result<std::process::Command>;

/// How to run one pipeline.
pub struct Launch<'a> {
    /// Prefix of every service name of the run (unique per run: `/dev/shm` is shared).
    pub prefix: &'a str,
    /// Start the nodes as processes with this command, or as threads (`None`). An
    /// interactive source always runs as a thread: it reads this process's keys.
    pub processes: Option<ProcessCommand<'a>>,
    /// Observer nodes of this process.
    pub observers: Vec<Observer>,
    /// The run's shared state.
    pub shared: Arc<Shared>,
    /// Called about every 20 ms while the run goes on, e.g. to draw a progress bar.
    pub on_progress: &'a mut dyn FnMut(&Progress),
}

impl std::fmt::Debug for Launch<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Launch")
            .field("prefix", &self.prefix)
            .field("processes", &self.processes.is_some())
            .field("observers", &self.observers)
            .finish_non_exhaustive()
    }
}

/// Runs the nodes of `run` until the learner's stop rule fires, and returns its report.
///
/// # Errors
/// A node that failed, was killed or finished early (named, with its pid for a process),
/// a node that never signalled ready, the bus's errors, and a report that cannot be read.
/// Every other node is stopped and the bus retired first: a rerun needs no cleanup.
pub fn execute(run: &RunConfig, launch: Launch<'_>) -> Result<LearnerReport> {
    let Launch {
        prefix,
        processes,
        observers,
        shared,
        on_progress,
    } = launch;
    let bus = Bus::new(BusConfig::new(prefix))?;
    if !bus.startup_cleanup().is_empty() {
        eprintln!("{}", bus.startup_cleanup());
    }
    let sup = Supervisor::new(bus.clone());
    let registry = registry(run, &shared);
    let run_json = serde_json::to_string(run)?;
    let spawn = |name: NodeName| -> Result<NodeHandle> {
        let keys_here =
            name == NodeName::Source && matches!(run.source, SourceSpec::Interactive { .. });
        match processes {
            Some(command) if !keys_here => {
                let mut cmd = command(name)?;
                cmd.env(ENV_RUN, &run_json);
                Ok(sup.spawn_process(name.as_str(), cmd)?)
            }
            _ => Ok(sup.spawn_registered(&registry, name.as_str())?),
        }
    };
    let mut handles: Vec<NodeHandle> = Vec::new();
    let mut observers = observers;
    let observer_names: Vec<&'static str> = observers.iter().map(|o| o.name).collect();
    let result = (|| -> Result<()> {
        // The handshake: subscribed before any node starts, so no "ready" can be missed.
        let mut watch = bus.ready_watch()?;
        // Everyone subscribes before the source publishes its first frame.
        for name in NodeName::START_ORDER {
            if name == NodeName::Recorder && run.record.is_none() {
                continue;
            }
            if name == NodeName::Source {
                for o in observers.drain(..) {
                    handles.push(sup.spawn_thread(o.name, o.body)?);
                }
                wait_ready(&mut watch, &mut handles)?;
            }
            handles.push(spawn(name)?);
        }
        monitor(&mut handles, shared.progress(), on_progress)
    })();
    // Stop the rest (the learner has finished): the recorder and the observers last, so they
    // drain everything.
    let mut stop_errors = Vec::new();
    handles.sort_by_key(|h| {
        h.name() == NodeName::Recorder.as_str() || observer_names.contains(&h.name())
    });
    for h in handles {
        let name = h.name().to_string();
        if let Err(e) = h.stop(Duration::from_secs(30)) {
            stop_errors.push(format!("{name}: {e}"));
        }
    }
    let _ = bus.retire();
    result?;
    if !stop_errors.is_empty() {
        bail!("stopping the nodes: {}", stop_errors.join("; "));
    }
    let path = run.report_path();
    let bytes = std::fs::read(&path)
        .with_context(|| format!("reading the learner's report {}", path.display()))?;
    let report: LearnerReport = serde_json::from_slice(&bytes)
        .with_context(|| format!("parsing the learner's report {}", path.display()))?;
    let _ = std::fs::remove_dir_all(&run.run_dir);
    Ok(report)
}

/// The body of a node process: reads its [`RunConfig`] from [`ENV_RUN`] and runs node `name`
/// of the registry until its supervisor stops it.
///
/// # Errors
/// A missing or unreadable [`ENV_RUN`], a name that is not the one the supervisor started,
/// and the node's own error.
pub fn child_main(name: &str) -> Result<()> {
    let json = std::env::var(ENV_RUN).with_context(|| {
        format!("{ENV_RUN} is not set: a node process is started by a pipeline run")
    })?;
    let run: RunConfig =
        serde_json::from_str(&json).with_context(|| format!("parsing {ENV_RUN}"))?;
    if std::env::var(pipeline::ENV_NODE).ok().as_deref() != Some(name) {
        bail!(
            "{} must name the node {name:?}: a node process is started by a pipeline run",
            pipeline::ENV_NODE,
        );
    }
    match pipeline::child_main(&registry(&run, &Arc::new(Shared::default()))) {
        Some(r) => Ok(r?),
        None => bail!("{} is not set", pipeline::ENV_NODE),
    }
}

fn status_text(s: &NodeStatus) -> String {
    match s {
        NodeStatus::Failed(d) => format!("failed: {d}"),
        NodeStatus::Killed(d) => format!("was killed ({d})"),
        NodeStatus::Finished => "finished".into(),
        other => format!("{other:?}"),
    }
}

fn check_alive(handles: &mut [NodeHandle]) -> Result<()> {
    for i in 0..handles.len() {
        let s = handles[i].status()?;
        // A node that finished because the learner just did (its ports closed between the
        // monitor's two looks) is the run's normal end, not a failure.
        if s == NodeStatus::Finished && learner_finished(handles)? {
            return Ok(());
        }
        let h = &handles[i];
        if matches!(s, NodeStatus::Failed(_) | NodeStatus::Killed(_))
            || (s == NodeStatus::Finished && h.name() != NodeName::Learner.as_str())
        {
            bail!(
                "node {:?}{} {}; the run stops (the others are stopped, their shared memory \
                 is released; a rerun needs no cleanup)",
                h.name(),
                h.pid().map(|p| format!(" (pid {p})")).unwrap_or_default(),
                status_text(&s)
            );
        }
    }
    Ok(())
}

fn learner_finished(handles: &mut [NodeHandle]) -> Result<bool> {
    for h in handles.iter_mut() {
        if h.name() == NodeName::Learner.as_str() {
            return Ok(h.status()? == NodeStatus::Finished);
        }
    }
    Ok(false)
}

/// Waits until every started node has signalled ready over iceoryx2, checking between
/// signals that none died (a dead node never signals).
fn wait_ready(watch: &mut pipeline::ReadyWatch, handles: &mut [NodeHandle]) -> Result<()> {
    const LIMIT: Duration = Duration::from_secs(60);
    #[allow(clippy::disallowed_methods)] // a timeout of the supervisor, not of the run's results
    let start = std::time::Instant::now();
    loop {
        check_alive(handles)?;
        let names: Vec<&str> = handles.iter().map(|h| h.name()).collect();
        let pending = watch.pending(&names)?;
        if pending.is_empty() {
            return Ok(());
        }
        if start.elapsed() > LIMIT {
            bail!(
                "node(s) {} did not signal ready within {} s",
                pending.join(", "),
                LIMIT.as_secs()
            );
        }
        // Wakes on the next signal; the timeout only bounds the time between liveness checks.
        watch.wait(Duration::from_millis(20))?;
    }
}

fn monitor(
    handles: &mut [NodeHandle],
    progress: &Progress,
    on_progress: &mut dyn FnMut(&Progress),
) -> Result<()> {
    loop {
        for h in handles.iter_mut() {
            if h.name() == NodeName::Learner.as_str() && h.status()? == NodeStatus::Finished {
                on_progress(progress);
                return Ok(());
            }
        }
        check_alive(handles)?;
        on_progress(progress);
        std::thread::sleep(Duration::from_millis(20));
    }
}
