//! The model databases of the paper's Fig. 1 and the watch/imitate logic as pure step
//! functions (Grimes, Rashid & Rao, "Towards a Real-Time Bayesian Imitation System for a
//! Humanoid Robot").
//!
//! - [`Model`]: the four databases — Action (the `hmm` gesture database), Prior, Forward
//!   Model (P_h and P_r) and State sequence (`bayes-selector`) — with the [`Config`] that
//!   produced them, the captured goals and the sampling generator's state. [`Model::save`]
//!   is atomic (temporary file, fsync, rename, fsync of the directory) in a versioned format
//!   with a CRC-32; [`Model::load`] names the file in every error (missing, truncated,
//!   corrupted, unknown version, malformed).
//! - [`offsets`](ActionOffsets) and [`adapt`]: the paper's first extension — both hands'
//!   positions per action and HMM state in the frame of the box (learned on the robot's
//!   [`Body`] while watching, persisted with the Action database), which states follow the
//!   box, and a replay plan adapted by IK to where the box is now ([`Model::adapt_plan`];
//!   [`Learner::set_adapt`] puts it into every play request).
//! - [`Segmenter`]: §II-A segmentation, manual (the teacher's keys) or automatic (every
//!   DOF's windowed variance against a threshold, with hysteresis), frame by frame.
//! - [`Learner::step`]: one input ([`Input`]: a teacher frame, a robot-side observation or
//!   an [`Event`]) at an injected time, giving [`Output`]s: recognition posteriors,
//!   learned segments, database updates, decisions, play requests and measured attempt
//!   results. No clock, no threads, no I/O: a recorded session replays bit for bit.
//!
//! States are the normalised object observation [X, Y, Z, θx, θy, θz, σx, σy, σz] (§II-C):
//! O_h while watching, O_r while imitating; a goal captured in O_h is used unchanged in O_r,
//! which is the paper's human → robot scaling (§IV-B).
//!
//! ```
//! use imitation::{Config, Event, Input, Learner, Mode, Output, RobotObservation, TeacherFrame};
//! # fn main() -> imitation::Result<()> {
//! let hmm = hmm::HmmConfig::builder().n_states(3).build()?;
//! let config = Config::builder()
//!     .gesture_db(hmm::GestureDbConfig::builder().hmm(hmm).build()?)
//!     .build()?;
//! let mut learner = Learner::with_config(config)?;
//! let table = [0.30, 0.0, 0.06, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
//! let lifted = [0.30, 0.0, 0.35, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
//! let mut now = 0u64; // the injected clock: 120 Hz ticks
//! let mut tick = || {
//!     now += 8_333_333;
//!     now
//! };
//!
//! // Watching: the teacher lifts the box twice, pressing start and stop (§II-A).
//! learner.step(Input::Event(Event::SetMode(Mode::Watch)), tick())?;
//! for demo in 0..2 {
//!     learner.step(Input::Event(Event::SegmentStart), tick())?;
//!     for i in 0..30 {
//!         let x = i as f64 / 29.0;
//!         let mut joints = [0.0; 9];
//!         joints[1] = 1.5 * x + 0.01 * (i as f64 * 1.3 + demo as f64).sin();
//!         joints[4] = -0.5 * x + 0.01 * (i as f64 * 0.7).cos();
//!         let object = Some(if i < 15 { table } else { lifted });
//!         let t = tick();
//!         learner.step(Input::TeacherFrame(TeacherFrame { capture_ns: t, joints, object }), t)?;
//!     }
//!     learner.step(Input::Event(Event::SegmentEnd), tick())?;
//! }
//! assert_eq!(learner.model().actions().len(), 1);
//! learner.step(Input::Event(Event::CaptureGoal { object: None }), tick())?;
//!
//! // Imitating: the robot sees the box on the table, selects and asks to play (§III).
//! learner.step(Input::Event(Event::SetMode(Mode::Imitate)), tick())?;
//! let robot = |capture_ns, object| Input::RobotObservation(RobotObservation { capture_ns, object });
//! let t = tick();
//! let out = learner.step(robot(t, table), t)?;
//! assert!(out.iter().any(|o| matches!(o, Output::PlayRequest { .. })));
//! learner.step(Input::Event(Event::PlaybackFinished), tick())?;
//! let t = tick();
//! let out = learner.step(robot(t, lifted), t)?;
//! let success = out.iter().find_map(|o| match o {
//!     Output::AttemptResult(r) => Some(r.success),
//!     _ => None,
//! });
//! assert_eq!(success, Some(true)); // measured: the end state lies in the goal region
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

mod adapt;
mod config;
mod error;
mod learner;
mod model;
mod offsets;
mod persist;
mod rng;
mod segmenter;

pub use bayes_selector;
pub use hmm;
pub use kinematics;

pub use adapt::{Adapted, MAX_ERROR_M, StateFit, adapt};
pub use config::{Config, ConfigBuilder, GoalTolerance, Rearm};
pub use error::{Error, Result};
pub use learner::{
    AbandonReason, AttemptResult, Blocked, Event, Input, Learner, Mode, Output, Recognition,
    RobotObservation, SegmentClosed, TeacherFrame,
};
pub use model::{
    ActionSummary, Attempt, AttemptRecord, CapturedGoal, Demonstration, Model, ModelUpdate, State,
    Summary, Watched, WorldChange,
};
pub use offsets::{
    ActionOffsets, Body, BoxPose, CONTACT_M, FAR_M, HandStats, MIN_BODY_SPREAD_M, SPREAD_RATIO,
    StateOffsets, TrackPoint,
};
pub use persist::{FORMAT_VERSION, MAGIC, temp_path};
pub use rng::SplitMix64;
pub use segmenter::{
    DiscardReason, Segment, SegmentEvent, SegmentationMode, Segmenter, SegmenterConfig,
    SegmenterConfigBuilder, Trigger,
};

pub(crate) use vocabulary::ActionId;
