//! The command-line arguments of the pipeline commands (`session`, `watch`, `imitate`,
//! `replay`, `node`).

use std::path::PathBuf;

use runtime::Pace;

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
    /// Adapt each chosen action to where the box is (hand offsets learned in the box's frame
    /// and inverse kinematics, README "Adaptation"); `off` replays the demonstrated joint
    /// angles blindly, as the paper does. Watching learns the offsets either way.
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    pub(crate) adapt: OnOff,
}

/// A switch on the command line: `on` or `off`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum OnOff {
    /// Enabled.
    On,
    /// Disabled.
    Off,
}

impl OnOff {
    pub(crate) fn on(self) -> bool {
        self == OnOff::On
    }
}

impl PipelineArgs {
    pub(super) fn pace(&self, default: Pace) -> Pace {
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
