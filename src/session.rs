//! `hoapimit session | watch | imitate | replay | node`: the real-time pipeline of Fig. 1 run
//! end to end — the nodes of the `runtime` crate as threads of this process (default) or as
//! `hoapimit node NAME` processes, supervised, with a one-screen summary at the end.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use std::sync::Arc;

use anyhow::{Context, Result, bail};
use runtime::{
    KeyLog, Launch, LearnerReport, META_RUN, NodeName, Observer, Pace, Progress, RunConfig,
    RunMeta, Shared, SourceSpec, Step,
};
use serde::Serialize;
use sim::ActionKind;

/// Options every pipeline command shares.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct PipelineArgs {
    /// Model database: loaded if it exists, saved (atomically) at the end — so `watch` then
    /// `imitate` on the same file continues where the last run stopped.
    #[arg(long)]
    pub(crate) db: Option<PathBuf>,
    /// Record every service to this MCAP file (Foxglove channels, raw inputs for `replay`).
    #[arg(long)]
    pub(crate) record: Option<PathBuf>,
    /// Pace the source at 120 Hz against absolute deadlines.
    #[arg(long, conflicts_with = "fast")]
    pub(crate) realtime: bool,
    /// Run as fast as the nodes go (headless experiments).
    #[arg(long)]
    pub(crate) fast: bool,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
    /// Seed of the teacher's variation and of the learner.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Scene file (robot, table, box, teacher).
    #[arg(long, default_value_os_t = crate::default_scene())]
    pub(crate) scene: PathBuf,
    /// Run every node as a separate `hoapimit node NAME` process instead of a thread.
    #[arg(long)]
    pub(crate) processes: bool,
    /// iceoryx2 service prefix (default: unique to this run). Reusing the prefix of a run that
    /// crashed is fine: its dead nodes' shared memory is cleaned at start.
    #[arg(long)]
    pub(crate) prefix: Option<String>,
    /// The teacher's keys instead of a script: the simulated teacher stands at rest and acts
    /// when told — 1 one-hand lift, 2 two-hand lift, f/l/r push forward/left/right (each
    /// with its start/stop keys), s start/stop a segment by hand, g capture the goal,
    /// w/i/m watch/imitate/mimic, `.` let one second pass, q quit (saves the database). On a
    /// terminal single keys are read as pressed (with a status line); otherwise one key per
    /// line of standard input (scripts; in `--fast` time passes only through keys). Real
    /// time by default.
    #[arg(long)]
    pub(crate) interactive: bool,
}

impl PipelineArgs {
    fn pace(&self, default: Pace) -> Pace {
        if self.realtime {
            Pace::Realtime
        } else if self.fast {
            Pace::Fast
        } else {
            default
        }
    }
}

/// Arguments of `hoapimit session`.
#[derive(Debug, clap::Args)]
pub(crate) struct SessionArgs {
    #[command(flatten)]
    pub(crate) common: PipelineArgs,
    /// Demonstrations of the box lift the teacher gives (one-handed twice as often as
    /// two-handed).
    #[arg(long, default_value_t = 25)]
    pub(crate) demos: usize,
    /// Robot attempts.
    #[arg(long, default_value_t = 40)]
    pub(crate) iterations: u32,
}

/// Arguments of `hoapimit watch`.
#[derive(Debug, clap::Args)]
pub(crate) struct WatchArgs {
    #[command(flatten)]
    pub(crate) common: PipelineArgs,
    /// Demonstrations the simulated teacher gives.
    #[arg(long, default_value_t = 25)]
    pub(crate) demos: usize,
    /// Watch a BVH file instead of the simulated teacher (one demonstration, no object).
    #[arg(long)]
    pub(crate) bvh: Option<PathBuf>,
    /// Joint mapping for `--bvh` (default: the shipped CMU mapping).
    #[arg(long)]
    pub(crate) mapping: Option<PathBuf>,
}

/// Arguments of `hoapimit imitate`.
#[derive(Debug, clap::Args)]
pub(crate) struct ImitateArgs {
    #[command(flatten)]
    pub(crate) common: PipelineArgs,
    /// Robot attempts.
    #[arg(long, default_value_t = 40)]
    pub(crate) iterations: u32,
}

/// Arguments of `hoapimit replay`.
#[derive(Debug, clap::Args)]
pub(crate) struct ReplayArgs {
    /// MCAP log written by `--record`.
    pub(crate) log: PathBuf,
    /// Where to save the resulting model database.
    #[arg(long)]
    pub(crate) db: PathBuf,
    /// Database the live run started from (when it ran with an existing `--db`).
    #[arg(long)]
    pub(crate) from: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
    /// Run every node as a separate process.
    #[arg(long)]
    pub(crate) processes: bool,
    /// iceoryx2 service prefix (default: unique to this run).
    #[arg(long)]
    pub(crate) prefix: Option<String>,
}

/// Arguments of `hoapimit node`.
#[derive(Debug, clap::Args)]
pub(crate) struct NodeArgs {
    /// One of: source, retarget, learner, robot, recorder.
    pub(crate) name: String,
}

/// The teacher's demonstrations: one- and two-handed box lifts, one-handed twice as often
/// (DESIGN.md "The teacher's mix makes the prior"), by the three instructors in turn, mostly
/// the plain variant.
pub(crate) fn lift_demos(n: usize, seed: u64) -> Vec<Step> {
    (0..n)
        .map(|i| Step::Demo {
            kind: if i % 3 == 1 {
                ActionKind::LiftTwoHands
            } else {
                ActionKind::LiftOneHand
            },
            variant: if i % 7 == 6 { 1 } else { 0 },
            instructor: i % 3,
            seed: seed.wrapping_mul(1000).wrapping_add(i as u64),
            speed: 1.0,
        })
        .collect()
}

/// Watch `n` lifts and capture the goal at the end of the last (the box held at chest height).
pub(crate) fn watch_script(n: usize, seed: u64) -> Vec<Step> {
    let mut s = vec![Step::SetMode(imitation::Mode::Watch), Step::Rest(30)];
    for (i, d) in lift_demos(n, seed).into_iter().enumerate() {
        if i > 0 {
            s.push(Step::Rest(30));
        }
        s.push(d);
    }
    s.push(Step::CaptureGoal);
    s
}

pub(crate) fn kinds(steps: &[Step]) -> Vec<ActionKind> {
    steps
        .iter()
        .filter_map(|s| match s {
            Step::Demo { kind, .. } => Some(*kind),
            _ => None,
        })
        .collect()
}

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

/// What the summary says about one action.
#[derive(Debug, Serialize)]
struct ActionLine {
    action: u32,
    sequences: usize,
    /// Watched demonstrations of each scripted kind assigned to it (ground truth).
    demonstrated: BTreeMap<String, usize>,
    n_human: u64,
    n_robot: u64,
    attempts: u32,
    successes: u32,
    forward_model: runtime::ForwardModelSource,
}

/// The end-of-run summary.
#[derive(Debug, Serialize)]
struct Summary {
    command: String,
    seed: u64,
    actions_found: usize,
    actions: Vec<ActionLine>,
    demonstrations: usize,
    goal: Option<[f64; 9]>,
    attempts: usize,
    successes: usize,
    success_rate: Option<f64>,
    /// First iteration whose action differs from iteration 1's.
    switch_iteration: Option<u32>,
    iterations: Vec<runtime::IterationRow>,
    segments: Vec<runtime::SegmentRow>,
    stopped_by: String,
    rejected_inputs: u64,
    lost: BTreeMap<String, u64>,
    notes: Vec<String>,
    db: Option<PathBuf>,
    wall_s: f64,
}

fn summarise(
    command: &str,
    seed: u64,
    report: LearnerReport,
    script: &[ActionKind],
    wall_s: f64,
) -> Summary {
    let mut demonstrated: BTreeMap<vocabulary::ActionId, BTreeMap<String, usize>> = BTreeMap::new();
    for (seg, kind) in report.segments.iter().zip(script) {
        *demonstrated
            .entry(vocabulary::ActionId(seg.action))
            .or_default()
            .entry(kind.name().to_string())
            .or_default() += 1;
    }
    let actions: Vec<ActionLine> = report
        .summary
        .actions
        .iter()
        .map(|a| ActionLine {
            action: a.action.0,
            sequences: a.sequences,
            demonstrated: demonstrated.remove(&a.action).unwrap_or_default(),
            n_human: a.n_human,
            n_robot: a.n_robot,
            attempts: a.attempts,
            successes: a.successes,
            forward_model: a.last_forward.into(),
        })
        .collect();
    let it = &report.iterations;
    let successes = it.iter().filter(|r| r.success).count();
    let switch_iteration = it
        .first()
        .and_then(|first| it.iter().find(|r| r.action != first.action))
        .map(|r| r.iteration);
    Summary {
        command: command.into(),
        seed,
        actions_found: actions.len(),
        actions,
        demonstrations: report.summary.demonstrations,
        goal: report.goals.last().copied(),
        attempts: it.len(),
        successes,
        success_rate: (!it.is_empty()).then(|| successes as f64 / it.len() as f64),
        switch_iteration,
        iterations: report.iterations,
        segments: report.segments,
        stopped_by: report.stopped_by.to_string(),
        rejected_inputs: report.rejected_inputs,
        lost: report.lost,
        notes: report.notes,
        db: report.db,
        wall_s,
    }
}

fn print(s: &Summary, json: bool) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string(s)?);
        return Ok(());
    }
    println!(
        "hoapimit {} (seed {}): {} demonstrations with a world change, {} robot attempts, {:.1} s",
        s.command, s.seed, s.demonstrations, s.attempts, s.wall_s
    );
    println!("actions found: {}", s.actions_found);
    println!(
        "  action  seqs  demonstrated                         n_h   n_r  tries  ok  forward model"
    );
    for a in &s.actions {
        let demo: Vec<String> = a
            .demonstrated
            .iter()
            .map(|(k, n)| format!("{n}×{k}"))
            .collect();
        println!(
            "  {:>6}  {:>4}  {:<35}  {:>3}  {:>4}  {:>5}  {:>2}  {}",
            a.action,
            a.sequences,
            demo.join(", "),
            a.n_human,
            a.n_robot,
            a.attempts,
            a.successes,
            a.forward_model.paper_name()
        );
    }
    if let Some(g) = s.goal {
        println!(
            "goal: box at X {:.3} Y {:.3} Z {:.3} (O_h, scaled to the robot)",
            g[0], g[1], g[2]
        );
    }
    if !s.iterations.is_empty() {
        println!(
            "success rate: {}/{} ({:.0} %); action switch at iteration {}",
            s.successes,
            s.attempts,
            100.0 * s.success_rate.unwrap_or(0.0),
            s.switch_iteration
                .map_or("— (none)".to_string(), |i| i.to_string())
        );
        println!("  iter  action  model   n_h  n_r  ln prior  ln forward  box Z   success");
        for r in &s.iterations {
            println!(
                "  {:>4}  {:>6}  {:<5} {:>4} {:>4}  {:>8.3}  {:>10.3}  {:>6.3}  {}",
                r.iteration,
                r.action,
                r.forward_model.paper_name(),
                r.n_human,
                r.n_robot,
                r.log_prior,
                r.log_forward,
                r.end_z,
                if r.success { "yes" } else { "no" }
            );
        }
    }
    let lost: u64 = s.lost.values().sum();
    if lost > 0 || s.rejected_inputs > 0 {
        println!(
            "lost messages: {:?}; refused inputs: {}",
            s.lost, s.rejected_inputs
        );
    }
    for n in s.notes.iter().take(8) {
        println!("note: {n}");
    }
    if let Some(db) = &s.db {
        println!("model database saved to {}", db.display());
    }
    println!("stopped by {}", s.stopped_by);
    Ok(())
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
        let status: Option<runtime::StatusLine> = k.tty().then(|| Box::new(status_line) as _);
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

/// Redraws the interactive status line on stderr after a key.
fn status_line(log: &KeyLog) {
    let mode = log
        .mode
        .map_or("—".to_string(), |m| format!("{m:?}").to_lowercase());
    // Raw mode: return to the line start and clear it; no newline. Short enough for one line
    // of an 80-column terminal (a wrapped line cannot be cleared); the full key map was
    // printed at the start.
    eprint!(
        "\r\x1b[2K[{mode}] demos {} · manual segments {}{} · keys 1 2 f l r s g w i m . q",
        log.demos.len(),
        log.manual_segments,
        if log.segment_open { " (open)" } else { "" },
    );
}

/// The teacher's keys from standard input: single key presses on a terminal (no echo, no
/// line buffering: `stty`, restored at the end), one key per line otherwise.
mod terminal {
    use std::io::{BufRead, IsTerminal, Read};
    use std::process::{Command, Stdio};
    use std::sync::mpsc;
    use std::sync::{Arc, Mutex};

    use anyhow::{Context, Result, bail};

    use runtime::{KEY_HELP, Key};

    /// The running key reader.
    pub(super) struct Keys {
        /// `stty -g` of the terminal before raw mode, to restore.
        saved: Option<String>,
        /// The first bad line of a key script.
        error: Arc<Mutex<Option<String>>>,
    }

    fn stty(args: &[&str]) -> Result<String> {
        let out = Command::new("stty")
            .args(args)
            .stdin(Stdio::inherit())
            .stderr(Stdio::inherit())
            .output()
            .context("running stty for the terminal's key mode")?;
        if !out.status.success() {
            bail!("stty {args:?} failed: {}", out.status);
        }
        Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
    }

    impl Keys {
        /// Starts reading keys into the interactive source of this process.
        pub(super) fn start() -> Result<(Self, mpsc::Receiver<Key>)> {
            let (tx, rx) = mpsc::channel();
            let error = Arc::new(Mutex::new(None));
            let saved = if std::io::stdin().is_terminal() {
                match stty(&["-g"]) {
                    Ok(saved) => {
                        // Single bytes as typed, no echo; Ctrl-C arrives as a key (quit,
                        // which saves).
                        stty(&["-icanon", "-echo", "-isig", "min", "1", "time", "0"])?;
                        eprintln!("keys: {KEY_HELP}\r");
                        Some(saved)
                    }
                    Err(e) => {
                        eprintln!("{e:#}: reading one key per line (press Enter after each)");
                        None
                    }
                }
            } else {
                None
            };
            let tty = saved.is_some();
            let bad = error.clone();
            std::thread::Builder::new()
                .name("keys".into())
                .spawn(move || {
                    if tty {
                        read_presses(&tx);
                    } else if let Err(e) = read_lines(&tx) {
                        *bad.lock().unwrap_or_else(|e| e.into_inner()) = Some(e);
                    }
                    // Dropping the sender is end of input: the source presses q.
                })
                .context("starting the key reader")?;
            Ok((Self { saved, error }, rx))
        }

        /// Whether keys come from a terminal in raw mode (a status line can be redrawn).
        pub(super) fn tty(&self) -> bool {
            self.saved.is_some()
        }

        /// Restores the terminal; fails if a line of a key script was not a key.
        pub(super) fn finish(mut self) -> Result<()> {
            self.restore();
            if let Some(e) = self.error.lock().unwrap_or_else(|e| e.into_inner()).take() {
                bail!("{e}");
            }
            Ok(())
        }

        fn restore(&mut self) {
            if let Some(saved) = self.saved.take() {
                let _ = stty(&[saved.as_str()]);
                eprintln!();
            }
        }
    }

    impl Drop for Keys {
        fn drop(&mut self) {
            self.restore();
        }
    }

    fn read_presses(tx: &mpsc::Sender<Key>) {
        let mut stdin = std::io::stdin().lock();
        let mut byte = [0u8; 1];
        while matches!(stdin.read(&mut byte), Ok(1)) {
            let key = match byte[0] {
                // Ctrl-C, Ctrl-D: quit like q.
                3 | 4 => Some(Key::Quit),
                b => Key::from_char(char::from(b)),
            };
            match key {
                Some(k) => {
                    if tx.send(k).is_err() || k == Key::Quit {
                        return;
                    }
                }
                None => eprint!("\x07"),
            }
        }
    }

    fn read_lines(tx: &mpsc::Sender<Key>) -> Result<(), String> {
        for (n, line) in std::io::stdin().lock().lines().enumerate() {
            let line = line.map_err(|e| format!("stdin line {}: {e}", n + 1))?;
            let text = line.trim();
            if text.is_empty() {
                continue;
            }
            let mut chars = text.chars();
            let key = match (chars.next(), chars.next()) {
                (Some(c), None) => Key::from_char(c),
                _ => None,
            };
            let Some(key) = key else {
                return Err(format!(
                    "stdin line {}: {text:?} is not a key (one per line: {KEY_HELP})",
                    n + 1
                ));
            };
            if tx.send(key).is_err() || key == Key::Quit {
                return Ok(());
            }
        }
        Ok(())
    }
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
fn read_meta(log: &Path) -> Result<RunMeta> {
    // Checks every CRC first: a corrupt or truncated log is an error naming the file.
    pipeline::record::LogReader::open(log)?.read_all()?;
    let bytes = std::fs::read(log).with_context(|| format!("reading {}", log.display()))?;
    let reader = pipeline::mcap::read::LinearReader::new(&bytes)
        .with_context(|| format!("{}: not a readable MCAP file", log.display()))?;
    for record in reader {
        let record = record.with_context(|| format!("{}: bad MCAP record", log.display()))?;
        if let pipeline::mcap::records::Record::Metadata(m) = record
            && m.name == "hoapimit.run"
            && let Some(json) = m.metadata.get(META_RUN)
        {
            return serde_json::from_str(json)
                .with_context(|| format!("{}: bad run metadata", log.display()));
        }
    }
    bail!(
        "{}: no hoapimit run metadata: not a recording of hoapimit --record",
        log.display()
    )
}

/// `hoapimit replay`.
pub(crate) fn replay(args: &ReplayArgs) -> Result<()> {
    let meta = read_meta(&args.log)?;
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
        stop_on_idle: meta.stop_on_idle,
        record: None,
        run_dir: run_dir(&prefix)?,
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
