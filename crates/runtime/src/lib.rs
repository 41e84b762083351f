//! The runtime layer between the paper's algorithms and the command line: the real pipeline
//! nodes of Fig. 1 — mocap source, retarget, learner, robot, recorder — as bodies that run as
//! threads of one process or as processes of their own, the run's configuration and shared
//! state, and the supervisor that starts, watches and stops one run.
//!
//! * [`RunConfig`] — what one run is: its [`SourceSpec`], [`Pace`], seed, databases, stop
//!   rules and log.
//! * [`execute`] with a [`Launch`] — one run, supervised, returning the learner's
//!   [`LearnerReport`]; [`child_main`] is the body of a node process.
//! * [`Shared`] — the run's state shared with the command (progress, keys), passed to every
//!   node: no process-wide statics.
//! * [`registry`] — the nodes by [`NodeName`].
//!
//! It depends on `pipeline` (transport, logs), `imitation` (the databases and mode logic),
//! `sim` (robot, guard, teacher) and `retarget`; `pipeline` depends on none of them.
//!
//! # Data flow and determinism
//!
//! ```text
//! source ──mocap──▶ retarget ──retargeted──▶ learner ──robot_command──▶ robot
//!   │  └──────────────mocap (object)─────────▶  ▲  ▲                      │
//!   └──events (teacher keys)───────────────────┘  └──world, events (reset)─┘
//! ```
//!
//! The learner is the one place where streams meet, so it alone decides the order in which
//! inputs reach `imitation::Learner::step`: every input is keyed by (capture time, rank,
//! source, sequence) and applied only once the watermark of every stream has passed it.
//! A source sends its events *before* the frame of the same tick, through the same thread, so
//! an event is always queued by the time a later frame of that source is seen. The robot is
//! in lockstep with the learner: it steps tick k only on the learner's command for tick k,
//! which the learner sends once it has applied every input up to tick k − 1. In fast mode
//! the source never runs more than [`FLOW_WINDOW`] ticks ahead of the learner, so no queue
//! overflows. Together with the deterministic simulator, the same inputs give the same model
//! bytes whatever the thread timing — which is what makes replay byte-identical.

pub mod adaptation;
mod merge;
mod mimicry;
mod nodes;
mod run;
mod shared;
mod supervisor;

pub use adaptation::{AdaptationTotals, AttemptAdaptation, Played};
pub use mimicry::{MimicPlan, RAMP_MARGIN_TICKS, mimic_plan};
pub use nodes::{
    ForwardModelSource, IterationRow, KEY_HELP, Key, KeyLog, LearnerReport, NodeName, Ready,
    ScoreRow, SegmentRow, StopReason, mimic_ticks, registry,
};
pub use run::{
    FAST_EPOCH_NS, FLOW_WINDOW, META_RUN, Pace, RunConfig, RunMeta, SOURCE_LEARNER, SOURCE_ROBOT,
    SOURCE_TEACHER, SourceSpec, Step, body, calibration,
};
pub use shared::{Progress, Shared, StatusLine};
pub use supervisor::{
    ENV_RUN, Launch, Observer, ObserverBody, ProcessCommand, child_main, execute,
};
