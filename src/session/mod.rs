//! `hoapimit session | watch | imitate | replay | node`: the real-time pipeline of Fig. 1 run
//! end to end — the nodes of the `runtime` crate as threads of this process (default) or as
//! `hoapimit node NAME` processes, supervised, with a one-screen summary at the end.

use std::path::{Path, PathBuf};

use std::sync::Arc;

use anyhow::{Context, Result, bail};
use runtime::{
    Launch, LearnerReport, META_RUN, NodeName, Observer, Pace, Progress, RunConfig, RunMeta,
    Shared, SourceSpec, Step,
};
use sim::ActionKind;

mod args;
mod scripts;
mod summary;
mod terminal;

pub(crate) use args::{
    ImitateArgs, NodeArgs, OnOff, PipelineArgs, ReplayArgs, SessionArgs, WatchArgs,
};
pub(crate) use scripts::{kinds, watch_script};
use summary::{print, summarise};

pub(crate) fn unique_prefix(given: &Option<String>) -> String {
    given
        .clone()
        .unwrap_or_else(|| pipeline::BusConfig::unique_prefix("hoapimit"))
}

pub(crate) fn run_dir(prefix: &str) -> Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("hoapimit-run-{prefix}"));
    if dir.exists() {
        std::fs::remove_dir_all(&dir).with_context(|| format!("clearing {}", dir.display()))?;
    }
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    Ok(dir)
}

/// Runs the nodes of `run` on a bus under `prefix` until the learner's stop rule fires,
/// showing a progress bar of `bar_len` robot attempts (or a spinner of teacher frames).
pub(crate) fn execute(
    run: &RunConfig,
    prefix: &str,
    processes: bool,
    bar_len: Option<u64>,
) -> Result<LearnerReport> {
    execute_with(
        run,
        prefix,
        processes,
        bar_len,
        Vec::new(),
        Arc::new(Shared::default()),
        true,
    )
}

/// The command that starts node `name` as a `hoapimit node NAME` process.
fn node_process(name: NodeName) -> Result<std::process::Command> {
    let exe = std::env::current_exe().context("locating the hoapimit executable")?;
    let mut cmd = std::process::Command::new(exe);
    cmd.args(["node", name.as_str()]);
    Ok(cmd)
}

/// [`execute`] with observer nodes in this process and the run's shared state; `progress`
/// false hides the bar (the interactive status line owns the terminal).
pub(crate) fn execute_with(
    run: &RunConfig,
    prefix: &str,
    processes: bool,
    bar_len: Option<u64>,
    observers: Vec<Observer>,
    shared: Arc<Shared>,
    progress: bool,
) -> Result<LearnerReport> {
    let bar = match (progress, processes, bar_len) {
        (false, ..) => indicatif::ProgressBar::hidden(),
        (true, false, Some(n)) => indicatif::ProgressBar::new(n).with_message("robot attempts"),
        _ => indicatif::ProgressBar::new_spinner().with_message("teacher frames"),
    };
    let mut on_progress = |p: &Progress| {
        bar.set_position(if bar_len.is_some() {
            p.attempts()
        } else {
            p.frames()
        });
    };
    let launch = Launch {
        prefix,
        processes: processes.then_some(&node_process as runtime::ProcessCommand<'_>),
        observers,
        shared,
        on_progress: &mut on_progress,
    };
    let report = runtime::execute(run, launch);
    if report.is_ok() {
        bar.finish_and_clear();
    } else {
        bar.abandon();
    }
    report
}

#[allow(clippy::disallowed_methods)] // the binary owns the wall clock (for the summary only)
pub(crate) fn wall() -> std::time::Instant {
    std::time::Instant::now()
}

struct Plan {
    command: &'static str,
    source: SourceSpec,
    pace: Pace,
    max_attempts: Option<u32>,
    stop_on_idle: bool,
    bar: Option<u64>,
}

fn go(common: &PipelineArgs, mut plan: Plan, script: &[ActionKind]) -> Result<()> {
    let mut keys = None;
    let mut shared = Arc::new(Shared::default());
    if common.interactive {
        let mode = if plan.command == "imitate" {
            imitation::Mode::Imitate
        } else {
            imitation::Mode::Watch
        };
        plan.source = SourceSpec::Interactive { mode };
        // A human at the keys: real time unless told otherwise; q (the idle key) ends the run.
        plan.pace = if common.fast {
            Pace::Fast
        } else {
            Pace::Realtime
        };
        plan.stop_on_idle = true;
        plan.bar = None;
        let (k, rx) = terminal::Keys::start()?;
        let status: Option<runtime::StatusLine> =
            k.tty().then(|| Box::new(terminal::status_line) as _);
        shared = Arc::new(Shared::interactive(rx, status));
        keys = Some(k);
    }
    let prefix = unique_prefix(&common.prefix);
    let run = RunConfig {
        scene: common.scene.clone(),
        source: plan.source,
        pace: plan.pace,
        seed: common.seed,
        db_in: common.db.clone(),
        db_out: common.db.clone(),
        max_attempts: plan.max_attempts,
        stop_on_idle: plan.stop_on_idle,
        record: common.record.clone(),
        run_dir: run_dir(&prefix)?,
        adapt: common.adapt.on(),
    };
    let start = wall();
    let progress = keys.is_none();
    let report = execute_with(
        &run,
        &prefix,
        common.processes,
        plan.bar,
        Vec::new(),
        Arc::clone(&shared),
        progress,
    );
    let script: Vec<ActionKind> = match keys {
        Some(k) => {
            // Restores the terminal, and names a bad line of a key script.
            k.finish()?;
            let log = shared.key_log();
            // Demonstrations line up with segments only when no segment was keyed by hand.
            if log.manual_segments == 0 {
                log.demos
            } else {
                Vec::new()
            }
        }
        None => script.to_vec(),
    };
    let s = summarise(
        plan.command,
        common.seed,
        report?,
        &script,
        start.elapsed().as_secs_f64(),
    );
    print(&s, common.json)
}

/// `hoapimit session`.
pub(crate) fn session(args: &SessionArgs) -> Result<()> {
    let mut steps = watch_script(args.demos, args.common.seed);
    steps.push(Step::SetMode(imitation::Mode::Imitate));
    let script = kinds(&steps);
    let plan = Plan {
        command: "session",
        source: SourceSpec::Teacher(steps),
        pace: args.common.pace(Pace::Fast),
        max_attempts: Some(args.iterations),
        stop_on_idle: false,
        bar: Some(u64::from(args.iterations)),
    };
    go(&args.common, plan, &script)
}

/// `hoapimit watch`.
pub(crate) fn watch(args: &WatchArgs) -> Result<()> {
    let (source, script) = match &args.bvh {
        Some(path) => (
            SourceSpec::Bvh {
                path: path.clone(),
                mapping: args.mapping.clone(),
            },
            Vec::new(),
        ),
        None => {
            let mut steps = watch_script(args.demos, args.common.seed);
            steps.push(Step::SetMode(imitation::Mode::Idle));
            let script = kinds(&steps);
            (SourceSpec::Teacher(steps), script)
        }
    };
    let plan = Plan {
        command: "watch",
        source,
        pace: args.common.pace(Pace::Realtime),
        max_attempts: None,
        stop_on_idle: true,
        bar: None,
    };
    go(&args.common, plan, &script)
}

/// `hoapimit imitate`.
pub(crate) fn imitate(args: &ImitateArgs) -> Result<()> {
    let plan = Plan {
        command: "imitate",
        source: SourceSpec::Teacher(vec![Step::SetMode(imitation::Mode::Imitate)]),
        pace: args.common.pace(Pace::Realtime),
        max_attempts: Some(args.iterations),
        stop_on_idle: false,
        bar: Some(u64::from(args.iterations)),
    };
    go(&args.common, plan, &[])
}

/// The run description the recorder stored in `log`.
/// The run metadata of a log, and whether the log is cut (then the replay ends where its
/// readable inputs do).
fn read_meta(log: &Path) -> Result<(RunMeta, bool)> {
    // Checks every CRC first. A log cut by a crash replays its intact prefix (the replay
    // source reads the same prefix), said here; one with nothing readable is an error.
    let (inputs, cut) = pipeline::record::LogReader::open(log)?.read_prefix()?;
    if let Some(cut) = &cut {
        let frames = inputs
            .iter()
            .filter(|m| matches!(m.message, pipeline::AnyMessage::Mocap(_)))
            .count();
        if frames == 0 {
            bail!("{}: nothing could be read: {cut}", log.display());
        }
        eprintln!(
            "{}: the log is cut; replaying its intact prefix ({frames} mocap frames, {} input \
             messages): {cut}",
            log.display(),
            inputs.len()
        );
    }
    let bytes = std::fs::read(log).with_context(|| format!("reading {}", log.display()))?;
    let reader = pipeline::mcap::read::LinearReader::new_with_options(
        &bytes,
        pipeline::mcap::read::Options::IgnoreEndMagic.into(),
    )
    .with_context(|| format!("{}: not a readable MCAP file", log.display()))?;
    for record in reader {
        let Ok(record) = record else {
            // The damage the prefix check reported: the metadata comes before it or not at all.
            break;
        };
        if let pipeline::mcap::records::Record::Metadata(m) = record
            && m.name == "hoapimit.run"
            && let Some(json) = m.metadata.get(META_RUN)
        {
            let meta = serde_json::from_str(json)
                .with_context(|| format!("{}: bad run metadata", log.display()))?;
            return Ok((meta, cut.is_some()));
        }
    }
    bail!(
        "{}: no hoapimit run metadata: not a recording of hoapimit --record",
        log.display()
    )
}

/// `hoapimit replay`.
pub(crate) fn replay(args: &ReplayArgs) -> Result<()> {
    let (meta, cut) = read_meta(&args.log)?;
    if meta.started_from_db && args.from.is_none() {
        eprintln!(
            "warning: the live run started from an existing database; pass it with --from \
             for an identical result"
        );
    }
    if let Some(from) = &args.from {
        // Never modify the starting database: copy it to the output first.
        std::fs::copy(from, &args.db)
            .with_context(|| format!("copying {} to {}", from.display(), args.db.display()))?;
    } else if args.db.exists() {
        std::fs::remove_file(&args.db)
            .with_context(|| format!("replacing {}", args.db.display()))?;
    }
    let prefix = unique_prefix(&args.prefix);
    let run = RunConfig {
        scene: meta.scene.clone(),
        source: SourceSpec::Replay(args.log.clone()),
        pace: Pace::Fast,
        seed: meta.seed,
        db_in: Some(args.db.clone()),
        db_out: Some(args.db.clone()),
        max_attempts: meta.max_attempts,
        // A cut log ends where its readable inputs do: the source's closing idle key ends the
        // run there, whatever the recorded run's stop rule was waiting for.
        stop_on_idle: meta.stop_on_idle || cut,
        record: None,
        run_dir: run_dir(&prefix)?,
        adapt: meta.adapt,
    };
    let start = wall();
    let report = execute(
        &run,
        &prefix,
        args.processes,
        meta.max_attempts.map(u64::from),
    )?;
    let s = summarise(
        "replay",
        meta.seed,
        report,
        &[],
        start.elapsed().as_secs_f64(),
    );
    print(&s, args.json)
}

/// `hoapimit node NAME`: one node of a run, started by a supervisor.
pub(crate) fn node(args: &NodeArgs) -> Result<()> {
    runtime::child_main(&args.name)
}
