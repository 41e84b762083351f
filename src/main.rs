//! `hoapimit`: real-time Bayesian imitation learning for a HOAP-2 humanoid.
//!
//! One binary; each subcommand is one mode or tool of the system (see `hoapimit --help`).

mod cluster;
mod eval;
mod experiment;
mod mimic;
mod session;

use clap::{Parser, Subcommand};

/// Real-time Bayesian imitation learning for a HOAP-2 humanoid (Grimes, Rashid & Rao).
#[derive(Debug, Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Cluster recorded joint-angle sequences into actions with the gesture database
    /// (left-to-right HMMs, novelty threshold ε; paper §II-A) and report the labels.
    Cluster(cluster::ClusterArgs),
    /// Make the simulated HOAP-2 follow a motion-capture file frame by frame (mimicry,
    /// §II): retargeted onto the 9 DOF, clamped to the joint limits, each pose checked for
    /// self-collision before it is sent (§II-B).
    Mimic(mimic::MimicArgs),
    /// The main job: the simulated teacher demonstrates box lifts (one-handed more often than
    /// two-handed) and captures the goal (box held at chest height), then the robot imitates
    /// for 40 iterations through the real-time pipeline, learning its own forward model P_r
    /// (§III-B, §IV-B, Fig. 4); prints what it learned. Runs on built-in defaults, no lab.
    Session(session::SessionArgs),
    /// Watch the teacher (simulated by default, or `--bvh FILE`): each demonstration between
    /// the start/stop keys is classified against the action database (new HMM below ε) and
    /// its effect on the box updates P_h, the prior and the state sequence (§II-A, Fig. 1a);
    /// the goal is captured at the end. With `--db` the databases persist across runs.
    Watch(session::WatchArgs),
    /// Imitate: from the box's state and the captured goal the robot picks the MAP action
    /// (Eq. 3), replays it (HMM state means, guard-checked), measures the result and updates
    /// P_r; the box is reset between attempts. Needs a `--db` that watching filled.
    Imitate(session::ImitateArgs),
    /// The paper's experiments end to end through the pipeline, with their figures: `push`
    /// (§IV-A, Fig. 3a), `lift` (§IV-B, Figs. 3b and 4), `instructors` (§IV-C, Fig. 5),
    /// `multistep` (the state-sequence model of §III-A, which the paper does not show);
    /// `--seeds N` reports the spread over seeds.
    Experiment(experiment::ExperimentArgs),
    /// Feed the recorded inputs (mocap frames, the teacher's keys) of an MCAP log back through
    /// the same nodes; the model database is byte-identical to the live run's.
    Replay(session::ReplayArgs),
    /// Rewrite a recording cut by a crash (`kill -9`, a power cut) into a complete MCAP file:
    /// every intact chunk, the run's metadata, a summary, indexes and statistics.
    Recover(RecoverArgs),
    /// Run one pipeline node as this process (started by `--processes` runs; not for hand use).
    #[command(hide = true)]
    Node(session::NodeArgs),
}

/// The scene `--scene` defaults to: `assets/scenes/lab.json` of the working directory when
/// it has one (a checkout, or a lab's own copy), else that of the source tree this binary was
/// built from, so that `hoapimit` run from any directory finds its built-in scene.
pub(crate) fn default_scene() -> std::path::PathBuf {
    let local = std::path::PathBuf::from("assets/scenes/lab.json");
    if local.exists() {
        return local;
    }
    let built = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/lab.json");
    if built.exists() { built } else { local }
}

/// Arguments of `hoapimit recover`.
#[derive(Debug, clap::Args)]
struct RecoverArgs {
    /// The cut recording.
    cut: std::path::PathBuf,
    /// Where to write the complete one (must differ from the input).
    out: std::path::PathBuf,
    /// Print what was kept as one JSON object.
    #[arg(long)]
    json: bool,
}

fn recover(args: &RecoverArgs) -> anyhow::Result<()> {
    if args.cut == args.out {
        anyhow::bail!(
            "{}: recover writes a new file; give another output path",
            args.out.display()
        );
    }
    let r = pipeline::record::recover(&args.cut, &args.out)?;
    if args.json {
        println!("{}", serde_json::to_string(&r)?);
        return Ok(());
    }
    let span = r.log_time.map_or_else(String::new, |(a, b)| {
        format!(", log time {:.3}–{:.3} s", a as f64 * 1e-9, b as f64 * 1e-9)
    });
    println!(
        "{}: {} messages on {} channels{span}, {} metadata record(s) written",
        args.out.display(),
        r.messages,
        r.channels,
        r.metadata
    );
    match &r.cut {
        Some(cut) => println!("{}: {cut}", args.cut.display()),
        None => println!("{}: intact (nothing was lost)", args.cut.display()),
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Cluster(args) => cluster::run(args),
        Command::Mimic(args) => mimic::run(args),
        Command::Session(args) => session::session(args),
        Command::Watch(args) => session::watch(args),
        Command::Imitate(args) => session::imitate(args),
        Command::Replay(args) => session::replay(args),
        Command::Recover(args) => recover(args),
        Command::Experiment(args) => experiment::run(args),
        Command::Node(args) => session::node(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
