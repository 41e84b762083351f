//! MCAP recording and replay.
//!
//! A recording holds three kinds of channel:
//!
//! | channel | schema (encoding) | message encoding | from |
//! |---|---|---|---|
//! | `/raw/<topic>` for every topic | `hoapimit.<Type>` (`hoapimit.layout.v1`) | `hoapimit.repr_c.v1` | every payload, byte for byte |
//! | [`CHANNEL_TF`] | `foxglove.FrameTransforms` (`jsonschema`) | `json` | [`crate::WorldState`] |
//! | [`CHANNEL_SCENE`] | `foxglove.SceneUpdate` (`jsonschema`) | `json` | collision boxes + objects |
//! | [`CHANNEL_ROBOT_JOINTS`] | `foxglove.JointStates` (`jsonschema`) | `json` | [`crate::RobotCommand`] |
//! | [`CHANNEL_ROBOT_COMMAND`] | `hoapimit.json.Command` (`jsonschema`) | `json` | [`crate::RobotCommand`]: target, sent, limits |
//! | [`CHANNEL_TEACHER_JOINTS`] | `foxglove.JointStates` (`jsonschema`) | `json` | [`crate::RetargetedPose`] |
//! | [`CHANNEL_RECOGNITION`] | `hoapimit.json.Recognition` (`jsonschema`) | `json` | [`crate::RecognitionPosterior`] |
//! | [`CHANNEL_DECISIONS`] | `hoapimit.json.Decision` (`jsonschema`) | `json` | [`crate::Decision`] |
//! | [`CHANNEL_MODEL_UPDATES`] | `hoapimit.json.ModelUpdate` (`jsonschema`) | `json` | [`crate::ModelUpdate`] |
//! | [`CHANNEL_EVENTS`] | `hoapimit.json.Event` (`jsonschema`) | `json` | [`crate::Event`] |
//!
//! Every message's MCAP `log_time` and `publish_time` are its header's capture time (so a
//! deterministic run records deterministically) and its MCAP `sequence` is the low 32 bits of
//! the header's sequence. JSON messages carry the same time in their own `timestamp` field.
//! The raw channels are what replay reads ([`LogReader`]); the JSON ones are for people and
//! Foxglove, and write NaN/±Inf as `null`.

pub mod foxglove;
mod node;
mod reader;
mod recover;
mod writer;

pub use foxglove::CollisionBox;
pub use node::{RecordSummary, run_recorder};
pub use reader::{ChannelSummary, Cut, LogReader, LogSummary, RecordedMessage};
pub use recover::{Recovered, recover};
pub use writer::{McapRecorder, RecorderConfig};

/// Message encoding of the raw channels: the little-endian `#[repr(C)]` image of `MESSAGES.md`.
pub const RAW_MESSAGE_ENCODING: &str = "hoapimit.repr_c.v1";
/// Schema encoding of the raw channels: the schema data is a JSON layout table.
pub const RAW_SCHEMA_ENCODING: &str = "hoapimit.layout.v1";
/// Channel-metadata key naming the pipeline topic of a raw channel.
pub const META_TOPIC: &str = "hoapimit.topic";
/// Channel-metadata key holding the payload size in bytes of a raw channel.
pub const META_SIZE: &str = "hoapimit.payload_size";

/// `foxglove.FrameTransforms` channel.
pub const CHANNEL_TF: &str = "/tf";
/// `foxglove.SceneUpdate` channel.
pub const CHANNEL_SCENE: &str = "/scene";
/// `foxglove.JointStates` of robot commands.
pub const CHANNEL_ROBOT_JOINTS: &str = "/robot/joint_states";
/// Robot commands as JSON: target, pose sent, distance, what limited them.
pub const CHANNEL_ROBOT_COMMAND: &str = "/robot/command";
/// `foxglove.JointStates` of retargeted teacher poses.
pub const CHANNEL_TEACHER_JOINTS: &str = "/teacher/joint_states";
/// Recognition posteriors as JSON.
pub const CHANNEL_RECOGNITION: &str = "/recognition";
/// Decisions as JSON.
pub const CHANNEL_DECISIONS: &str = "/decisions";
/// Model updates as JSON.
pub const CHANNEL_MODEL_UPDATES: &str = "/model_updates";
/// Events as JSON.
pub const CHANNEL_EVENTS: &str = "/events";

/// Topic of the raw channel for `topic`.
pub fn raw_channel(topic: crate::Topic) -> String {
    format!("/raw/{}", topic.name())
}
