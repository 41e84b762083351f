//! `hoapimit`: real-time Bayesian imitation learning for a HOAP-2 humanoid.
//!
//! One binary; each subcommand is one mode or tool of the system (see `hoapimit --help`).

mod cluster;
mod eval;
mod mimic;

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
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Cluster(args) => cluster::run(args),
        Command::Mimic(args) => mimic::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
