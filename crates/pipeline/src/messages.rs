//! Fixed-layout payloads of every pipeline service.
//!
//! All payloads are `#[repr(C)]`, `ZeroCopySend`, padding-free, little-endian and made only of
//! fixed-size fields, so that they live directly in iceoryx2 shared memory and a process in any
//! language can publish them. `MESSAGES.md` beside this crate documents every byte; a test keeps
//! it equal to [`layout_markdown`].
//!
//! Every payload starts with a [`Header`]: who produced it, its sequence number from that
//! source, and when the data was captured. Variable-length content (skeleton channels, objects,
//! actions) sits in fixed arrays with an explicit count; entries past the count are zero.

use iceoryx2::prelude::ZeroCopySend;

use crate::wire::{FieldLayout, Wire, wire_struct};

/// Number of robot degrees of freedom (DESIGN.md: waist pitch + 4 per arm).
pub const ROBOT_DOF: usize = 9;
/// Maximum number of raw skeleton channels in one [`MocapFrame`] (a CMU BVH has 96).
pub const MAX_SKELETON_CHANNELS: usize = 128;
/// Maximum number of tracked objects in one frame or world state.
pub const MAX_OBJECTS: usize = 4;
/// Maximum number of robot links in one [`WorldState`].
pub const MAX_LINKS: usize = 16;
/// Maximum number of actions in a recognition posterior or a decision.
pub const MAX_ACTIONS: usize = 64;
/// Number of values in an object observation, `[X, Y, Z, θx, θy, θz, σx, σy, σz]` (§II-C).
pub const OBJECT_DIM: usize = vocabulary::OBSERVATION_LEN;

/// "No action" / "no index" marker in `u32` id fields.
pub const NONE_ID: u32 = u32::MAX;

/// Robot joint names in [`ROBOT_DOF`] order (DESIGN.md's pinned DOF order).
pub const JOINT_NAMES: [&str; ROBOT_DOF] = [
    "waist_pitch",
    "l_shoulder_pitch",
    "l_shoulder_roll",
    "l_upper_arm_twist",
    "l_elbow",
    "r_shoulder_pitch",
    "r_shoulder_roll",
    "r_upper_arm_twist",
    "r_elbow",
];

wire_struct! {
    /// Common first field of every payload.
    type_name = "hoapimit.Header";
    pub struct Header {
        /// When the data was captured at its source, nanoseconds since the Unix epoch
        /// (wall clock) or since the start of a run (manual clock). Never the receive time.
        pub capture_time_ns: u64,
        /// Sequence number from this source: 0 for its first message, +1 for each message.
        /// A gap means lost messages; a restart goes back to 0.
        pub sequence: u64,
        /// Who produced the message; unique per publishing source in one deployment.
        pub source_id: u32,
        /// Zero; reserved for a layout version.
        pub reserved: u32,
    }
}

impl Header {
    /// A header for `source_id`'s message number `sequence` captured at `capture_time_ns`.
    pub const fn new(source_id: u32, sequence: u64, capture_time_ns: u64) -> Self {
        Self {
            capture_time_ns,
            sequence,
            source_id,
            reserved: 0,
        }
    }
}

/// Origin that an object pose is expressed in (§II-C).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Origin {
    /// O_v: the mocap system's frame.
    Mocap,
    /// O_h: the human demonstrator's frame (watch mode).
    Human,
    /// O_r: the robot's frame (imitate mode).
    Robot,
}

impl Origin {
    /// Wire code of this origin.
    pub const fn code(self) -> u32 {
        match self {
            Origin::Mocap => 0,
            Origin::Human => 1,
            Origin::Robot => 2,
        }
    }

    /// Origin for a wire code, `None` if unknown.
    pub const fn from_code(code: u32) -> Option<Self> {
        match code {
            0 => Some(Origin::Mocap),
            1 => Some(Origin::Human),
            2 => Some(Origin::Robot),
            _ => None,
        }
    }
}

wire_struct! {
    /// One object observation `[X, Y, Z, θx, θy, θz, σx, σy, σz]` (§II-C).
    ///
    /// Position and scale in metres, angles in radians; the orientation is
    /// `Rz(θz)·Ry(θy)·Rx(θx)` (rotate about x, then y, then z, all about fixed axes).
    type_name = "hoapimit.ObjectPose";
    pub struct ObjectPose {
        /// Which object (0 = the box).
        pub object_id: u32,
        /// 1 if this observation is valid (object tracked this frame), 0 if not.
        pub valid: u32,
        /// [`Origin`] code the pose is expressed in.
        pub origin: u32,
        /// Zero.
        pub reserved: u32,
        /// `[X, Y, Z, θx, θy, θz, σx, σy, σz]`.
        pub pose: [f64; OBJECT_DIM],
    }
}

impl ObjectPose {
    /// A valid observation of `object_id` in `origin`.
    pub const fn new(object_id: u32, origin: Origin, pose: [f64; OBJECT_DIM]) -> Self {
        Self {
            object_id,
            valid: 1,
            origin: origin.code(),
            reserved: 0,
            pose,
        }
    }

    /// Whether the observation is flagged valid.
    pub const fn is_valid(&self) -> bool {
        self.valid != 0
    }
}

/// What the `channels` of a [`MocapFrame`] hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum MocapKind {
    /// `channels[..9]` are robot joint angles in [`JOINT_NAMES`] order, radians
    /// (already retargeted, e.g. by a bridge or the simulated teacher).
    RobotJoints,
    /// `channels[..channel_count]` are raw skeleton channels in the source's channel order
    /// (BVH: the `CHANNELS` order of the hierarchy; rotations in degrees, offsets in file units).
    Skeleton,
}

impl MocapKind {
    /// Wire code.
    pub const fn code(self) -> u32 {
        match self {
            MocapKind::RobotJoints => 1,
            MocapKind::Skeleton => 2,
        }
    }

    /// Kind for a wire code, `None` if unknown.
    pub const fn from_code(code: u32) -> Option<Self> {
        match code {
            1 => Some(MocapKind::RobotJoints),
            2 => Some(MocapKind::Skeleton),
            _ => None,
        }
    }
}

/// [`MocapFrame::flags`] bit: the channels are valid (the skeleton was tracked).
pub const MOCAP_CHANNELS_VALID: u32 = 1;

wire_struct! {
    /// One motion-capture frame coming into the pipeline (service `mocap`), 120 Hz.
    ///
    /// This is the message an external Vicon/OptiTrack bridge publishes; see `MESSAGES.md`.
    type_name = "hoapimit.MocapFrame";
    pub struct MocapFrame {
        /// Source, sequence and capture time.
        pub header: Header,
        /// [`MocapKind`] code: 1 robot joints, 2 raw skeleton channels.
        pub kind: u32,
        /// Number of valid entries in `channels` (9 for robot joints).
        pub channel_count: u32,
        /// Number of valid entries in `objects`.
        pub object_count: u32,
        /// Bit 0 ([`MOCAP_CHANNELS_VALID`]): channels tracked this frame.
        pub flags: u32,
        /// Joint angles or skeleton channels; entries past `channel_count` are zero.
        pub channels: [f64; MAX_SKELETON_CHANNELS],
        /// Object observations in O_v; entries past `object_count` are zero.
        pub objects: [ObjectPose; MAX_OBJECTS],
    }
}

impl MocapFrame {
    /// A frame carrying the robot's joint angles directly.
    pub fn robot_joints(header: Header, joints: [f64; ROBOT_DOF]) -> Self {
        let mut frame = Self {
            header,
            kind: MocapKind::RobotJoints.code(),
            channel_count: ROBOT_DOF as u32,
            flags: MOCAP_CHANNELS_VALID,
            ..Self::ZERO
        };
        frame.channels[..ROBOT_DOF].copy_from_slice(&joints);
        frame
    }

    /// A frame carrying raw skeleton channels; `None` if there are more than
    /// [`MAX_SKELETON_CHANNELS`].
    pub fn skeleton(header: Header, channels: &[f64]) -> Option<Self> {
        if channels.len() > MAX_SKELETON_CHANNELS {
            return None;
        }
        let mut frame = Self {
            header,
            kind: MocapKind::Skeleton.code(),
            channel_count: channels.len() as u32,
            flags: MOCAP_CHANNELS_VALID,
            ..Self::ZERO
        };
        frame.channels[..channels.len()].copy_from_slice(channels);
        Some(frame)
    }

    /// Adds an object observation; `false` (frame unchanged) if [`MAX_OBJECTS`] are present.
    pub fn push_object(&mut self, object: ObjectPose) -> bool {
        let n = self.object_count as usize;
        if n >= MAX_OBJECTS {
            return false;
        }
        self.objects[n] = object;
        self.object_count += 1;
        true
    }

    /// The valid channels, clamped to the array if `channel_count` is out of range.
    pub fn channels(&self) -> &[f64] {
        &self.channels[..(self.channel_count as usize).min(MAX_SKELETON_CHANNELS)]
    }

    /// The present objects, clamped to the array if `object_count` is out of range.
    pub fn objects(&self) -> &[ObjectPose] {
        &self.objects[..(self.object_count as usize).min(MAX_OBJECTS)]
    }
}

/// [`RetargetedPose::flags`] bit: at least one joint was clamped to its limit.
pub const POSE_CLAMPED: u32 = 1;
/// [`RetargetedPose::flags`] bit: the frame could not be retargeted (untracked or bad); the
/// pose repeats the previous one.
pub const POSE_HELD: u32 = 1 << 1;
/// [`RetargetedPose::flags`] bits `16 + i`: DOF `i` was clamped (the per-DOF detail of
/// [`POSE_CLAMPED`]).
pub const POSE_CLAMPED_DOF_SHIFT: u32 = 16;

wire_struct! {
    /// The teacher's pose mapped onto the robot's joints (service `retargeted`).
    type_name = "hoapimit.RetargetedPose";
    pub struct RetargetedPose {
        /// Header of the mocap frame this pose came from (same source, sequence, capture time).
        pub header: Header,
        /// Bit 0 ([`POSE_CLAMPED`]): clamped to joint limits; bit 1 ([`POSE_HELD`]): not
        /// retargeted, previous pose held; bits 16–24 ([`POSE_CLAMPED_DOF_SHIFT`]): which DOF
        /// were clamped.
        pub flags: u32,
        /// Zero.
        pub reserved: u32,
        /// Joint angles in [`JOINT_NAMES`] order, radians.
        pub joints: [f64; ROBOT_DOF],
    }
}

impl RetargetedPose {
    /// Bit mask of the clamped DOF (bit `i` for DOF `i`), from the flags.
    pub const fn clamped_dofs(&self) -> u16 {
        ((self.flags >> POSE_CLAMPED_DOF_SHIFT) & 0x1ff) as u16
    }
}

/// What a [`RobotCommand`] asks the robot to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum CommandMode {
    /// Hold the current pose.
    Hold,
    /// Follow the teacher (mimic mode).
    Mimic,
    /// Play back an action (imitate mode).
    Playback,
}

impl CommandMode {
    /// Wire code.
    pub const fn code(self) -> u32 {
        match self {
            CommandMode::Hold => 0,
            CommandMode::Mimic => 1,
            CommandMode::Playback => 2,
        }
    }

    /// Mode for a wire code, `None` if unknown.
    pub const fn from_code(code: u32) -> Option<Self> {
        match code {
            0 => Some(CommandMode::Hold),
            1 => Some(CommandMode::Mimic),
            2 => Some(CommandMode::Playback),
            _ => None,
        }
    }
}

/// [`RobotCommand::flags`] bit: the collision guard rejected the requested pose and no free
/// step toward it was found: the command holds the last safe pose.
pub const COMMAND_GUARD_BLOCKED: u32 = 1;
/// [`RobotCommand::flags`] bit: reset the world — the robot to its rest pose, the box to its
/// start (the human's job in the paper, §IV-B footnote 4).
pub const COMMAND_RESET_WORLD: u32 = 2;
/// [`RobotCommand::flags`] bit: the speed or acceleration limit kept at least one DOF short of
/// the target ([`RobotCommand::rate_limited`] names them).
pub const COMMAND_RATE_LIMITED: u32 = 4;
/// [`RobotCommand::flags`] bit: the collision guard refused the limited pose and the command
/// is the nearest free pose found instead ([`RobotCommand::pairs`] names what collided).
pub const COMMAND_COLLISION_LIMITED: u32 = 8;
/// [`RobotCommand::flags`] bit: the robot is on its way to the first pose of a mimicry, before
/// following.
pub const COMMAND_RAMP: u32 = 16;
/// Link pairs a [`RobotCommand`] can name ([`RobotCommand::pairs`]).
pub const COMMAND_MAX_PAIRS: usize = 8;

wire_struct! {
    /// A joint target for the robot (service `robot_command`), after the collision guard.
    type_name = "hoapimit.RobotCommand";
    pub struct RobotCommand {
        /// Header of the input this command answers (its capture time measures latency).
        pub header: Header,
        /// [`CommandMode`] code.
        pub mode: u32,
        /// Action being played back, [`NONE_ID`] if none.
        pub action_id: u32,
        /// Playback step within the action (0 when not playing back).
        pub step: u32,
        /// Bits [`COMMAND_GUARD_BLOCKED`], [`COMMAND_RESET_WORLD`], [`COMMAND_RATE_LIMITED`],
        /// [`COMMAND_COLLISION_LIMITED`], [`COMMAND_RAMP`].
        pub flags: u32,
        /// The pose sent: joint angles in [`JOINT_NAMES`] order, radians.
        pub joints: [f64; ROBOT_DOF],
        /// The pose asked for before the limits and the guard (the retargeted pose in mimicry,
        /// the playback frame, the held pose), radians.
        pub target: [f64; ROBOT_DOF],
        /// DOF bit mask (bit `i`: DOF `i`) the speed or acceleration limit kept short.
        pub rate_limited: u32,
        /// DOF bit mask whose change of speed exceeded the acceleration limit (a stop the
        /// guard forced).
        pub accel_exceeded: u32,
        /// Number of valid link pairs in `pairs`.
        pub pair_count: u32,
        /// Zero.
        pub reserved: u32,
        /// Link pairs that collided in the limited pose, as link-id bytes `(a, b)` (the
        /// recorder's `link_names` order); entries past `pair_count` are zero.
        pub pairs: [u8; 2 * COMMAND_MAX_PAIRS],
    }
}

impl RobotCommand {
    /// The valid link pairs of [`RobotCommand::pairs`], clamped to the array.
    pub fn limiting_pairs(&self) -> impl Iterator<Item = (u8, u8)> + '_ {
        let n = (self.pair_count as usize).min(COMMAND_MAX_PAIRS);
        self.pairs[..2 * n].chunks_exact(2).map(|p| (p[0], p[1]))
    }
}

wire_struct! {
    /// Pose of one robot link in the world: translation (m) and unit quaternion `(x, y, z, w)`.
    type_name = "hoapimit.LinkPose";
    pub struct LinkPose {
        /// Index into the deployment's link-name table (the recorder's `link_names`).
        pub link_id: u32,
        /// Zero.
        pub reserved: u32,
        /// Position in metres.
        pub translation: [f64; 3],
        /// Orientation quaternion `(x, y, z, w)`.
        pub rotation: [f64; 4],
    }
}

wire_struct! {
    /// The observed world (service `world`): objects and robot links.
    type_name = "hoapimit.WorldState";
    pub struct WorldState {
        /// Source (simulator or tracker), sequence and capture time.
        pub header: Header,
        /// Number of valid entries in `objects`.
        pub object_count: u32,
        /// Number of valid entries in `links`.
        pub link_count: u32,
        /// Object observations; entries past `object_count` are zero.
        pub objects: [ObjectPose; MAX_OBJECTS],
        /// Link poses; entries past `link_count` are zero.
        pub links: [LinkPose; MAX_LINKS],
    }
}

impl WorldState {
    /// The present objects, clamped to the array if `object_count` is out of range.
    pub fn objects(&self) -> &[ObjectPose] {
        &self.objects[..(self.object_count as usize).min(MAX_OBJECTS)]
    }

    /// The present links, clamped to the array if `link_count` is out of range.
    pub fn links(&self) -> &[LinkPose] {
        &self.links[..(self.link_count as usize).min(MAX_LINKS)]
    }
}

/// What happened, in an [`Event`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum EventKind {
    /// The teacher starts a demonstration (manual segmentation).
    SegmentStart,
    /// The teacher ends a demonstration.
    SegmentEnd,
    /// The teacher captures the current object state as the goal; `object` holds it.
    GoalCapture,
    /// Switch to the mode in `mode`.
    ModeSwitch,
    /// The world (box) was reset to its initial state; `object` holds the reset pose.
    BoxReset,
}

impl EventKind {
    /// Wire code.
    pub const fn code(self) -> u32 {
        match self {
            EventKind::SegmentStart => 1,
            EventKind::SegmentEnd => 2,
            EventKind::GoalCapture => 3,
            EventKind::ModeSwitch => 4,
            EventKind::BoxReset => 5,
        }
    }

    /// Kind for a wire code, `None` if unknown.
    pub const fn from_code(code: u32) -> Option<Self> {
        match code {
            1 => Some(EventKind::SegmentStart),
            2 => Some(EventKind::SegmentEnd),
            3 => Some(EventKind::GoalCapture),
            4 => Some(EventKind::ModeSwitch),
            5 => Some(EventKind::BoxReset),
            _ => None,
        }
    }
}

/// Operating mode of the system (§IV-B), carried by [`EventKind::ModeSwitch`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Mode {
    /// Nothing runs but recording.
    Idle,
    /// The robot follows the teacher.
    Mimic,
    /// The system watches and learns.
    Watch,
    /// The robot imitates towards a goal.
    Imitate,
}

impl Mode {
    /// Wire code.
    pub const fn code(self) -> u32 {
        match self {
            Mode::Idle => 0,
            Mode::Mimic => 1,
            Mode::Watch => 2,
            Mode::Imitate => 3,
        }
    }

    /// Mode for a wire code, `None` if unknown.
    pub const fn from_code(code: u32) -> Option<Self> {
        match code {
            0 => Some(Mode::Idle),
            1 => Some(Mode::Mimic),
            2 => Some(Mode::Watch),
            3 => Some(Mode::Imitate),
            _ => None,
        }
    }
}

wire_struct! {
    /// A discrete event (service `events`): the teacher's keys and world resets.
    type_name = "hoapimit.Event";
    pub struct Event {
        /// Source (keyboard, simulated teacher, sim), sequence and capture time.
        pub header: Header,
        /// [`EventKind`] code.
        pub kind: u32,
        /// [`Mode`] code for a mode switch, 0 otherwise.
        pub mode: u32,
        /// Captured goal (goal capture) or reset pose (box reset); `valid` = 0 otherwise.
        pub object: ObjectPose,
    }
}

impl Event {
    /// An event of `kind` with no mode and no object.
    pub fn new(header: Header, kind: EventKind) -> Self {
        Self {
            header,
            kind: kind.code(),
            ..Self::ZERO
        }
    }

    /// A mode switch to `mode`.
    pub fn mode_switch(header: Header, mode: Mode) -> Self {
        Self {
            mode: mode.code(),
            ..Self::new(header, EventKind::ModeSwitch)
        }
    }

    /// An event carrying an object pose (goal capture or box reset).
    pub fn with_object(header: Header, kind: EventKind, object: ObjectPose) -> Self {
        Self {
            object,
            ..Self::new(header, kind)
        }
    }
}

/// [`RecognitionPosterior::flags`] bit: the best per-frame log-likelihood was below ε, so
/// the segment is a new action.
pub const RECOGNITION_NOVEL: u32 = 1;

wire_struct! {
    /// Classification of one segment against the action database (service `recognition`).
    type_name = "hoapimit.RecognitionPosterior";
    pub struct RecognitionPosterior {
        /// Header of the frame that closed the segment.
        pub header: Header,
        /// Number of valid entries in the arrays.
        pub count: u32,
        /// Index (into the arrays) of the most probable action, [`NONE_ID`] if `count` is 0.
        pub best_index: u32,
        /// Segment length in frames.
        pub frames: u32,
        /// Bit 0 ([`RECOGNITION_NOVEL`]).
        pub flags: u32,
        /// ε, the per-frame log-likelihood threshold for a new action.
        pub threshold: f64,
        /// Action id of each entry.
        pub action_ids: [u32; MAX_ACTIONS],
        /// Normalised log posterior of each action.
        pub log_posterior: [f64; MAX_ACTIONS],
        /// Log-likelihood per frame of each action's HMM.
        pub log_likelihood_per_frame: [f64; MAX_ACTIONS],
    }
}

/// Which forward model the selector used for an action (§III-B).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum ForwardModel {
    /// No data for this (action, state).
    None,
    /// The human forward model P_h (n_h ≥ n_r).
    Human,
    /// The robot forward model P_r.
    Robot,
}

impl ForwardModel {
    /// Wire code.
    pub const fn code(self) -> u8 {
        match self {
            ForwardModel::None => 0,
            ForwardModel::Human => 1,
            ForwardModel::Robot => 2,
        }
    }

    /// Model for a wire code, `None` if unknown.
    pub const fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(ForwardModel::None),
            1 => Some(ForwardModel::Human),
            2 => Some(ForwardModel::Robot),
            _ => None,
        }
    }
}

wire_struct! {
    /// An action choice in imitate mode (service `decisions`).
    type_name = "hoapimit.Decision";
    pub struct Decision {
        /// Header of the world state the decision was made from.
        pub header: Header,
        /// Chosen action, [`NONE_ID`] if none applies.
        pub action_id: u32,
        /// Number of valid candidate entries.
        pub count: u32,
        /// [`Selection`](vocabulary::Selection) code ([`vocabulary::Selection::code`]).
        pub selection: u32,
        /// Zero.
        pub reserved: u32,
        /// Candidate action ids.
        pub candidate_ids: [u32; MAX_ACTIONS],
        /// [`ForwardModel`] code used for each candidate.
        pub forward_model: [u8; MAX_ACTIONS],
        /// Human demonstrations n_h behind each candidate's P_h.
        pub human_count: [u32; MAX_ACTIONS],
        /// Robot attempts n_r behind each candidate's P_r.
        pub robot_count: [u32; MAX_ACTIONS],
        /// log P(a | s_t, s_G).
        pub log_prior: [f64; MAX_ACTIONS],
        /// log P(s_{t+1} ∈ goal | a, s_t) under the chosen forward model.
        pub log_forward: [f64; MAX_ACTIONS],
        /// Normalised log posterior.
        pub log_posterior: [f64; MAX_ACTIONS],
    }
}

/// What changed in a [`ModelUpdate`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum UpdateKind {
    /// A new action (HMM) entered the database.
    NewAction,
    /// An existing action's HMM was retrained.
    Retrained,
    /// P_h, the prior and the state sequence learned from a demonstration.
    HumanForward,
    /// P_r learned from a robot attempt.
    RobotForward,
}

impl UpdateKind {
    /// Wire code.
    pub const fn code(self) -> u32 {
        match self {
            UpdateKind::NewAction => 1,
            UpdateKind::Retrained => 2,
            UpdateKind::HumanForward => 3,
            UpdateKind::RobotForward => 4,
        }
    }

    /// Kind for a wire code, `None` if unknown.
    pub const fn from_code(code: u32) -> Option<Self> {
        match code {
            1 => Some(UpdateKind::NewAction),
            2 => Some(UpdateKind::Retrained),
            3 => Some(UpdateKind::HumanForward),
            4 => Some(UpdateKind::RobotForward),
            _ => None,
        }
    }
}

wire_struct! {
    /// A change to the model databases (service `model_updates`), for the log.
    type_name = "hoapimit.ModelUpdate";
    pub struct ModelUpdate {
        /// Header of the input that caused the update.
        pub header: Header,
        /// [`UpdateKind`] code.
        pub kind: u32,
        /// Action concerned.
        pub action_id: u32,
        /// n_h for (action, start state) after the update.
        pub human_count: u32,
        /// n_r for (action, start state) after the update.
        pub robot_count: u32,
        /// Log-likelihood per frame of the segment under the action's HMM (NaN if n/a).
        pub log_likelihood_per_frame: f64,
        /// Object state at the start of the action.
        pub start_state: [f64; OBJECT_DIM],
        /// Object state at the end of the action.
        pub end_state: [f64; OBJECT_DIM],
    }
}

/// The pipeline's services, one per payload type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[non_exhaustive]
pub enum Topic {
    /// [`MocapFrame`]s in.
    Mocap,
    /// [`RetargetedPose`]s.
    Retargeted,
    /// [`RobotCommand`]s.
    RobotCommand,
    /// [`WorldState`]s.
    World,
    /// [`Event`]s.
    Events,
    /// [`RecognitionPosterior`]s.
    Recognition,
    /// [`Decision`]s.
    Decisions,
    /// [`ModelUpdate`]s.
    ModelUpdates,
}

impl Topic {
    /// Every topic, in a fixed order.
    pub const ALL: [Topic; 8] = [
        Topic::Mocap,
        Topic::Retargeted,
        Topic::RobotCommand,
        Topic::World,
        Topic::Events,
        Topic::Recognition,
        Topic::Decisions,
        Topic::ModelUpdates,
    ];

    /// Position in [`Topic::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Service name suffix (`<prefix>/<name>`).
    pub const fn name(self) -> &'static str {
        match self {
            Topic::Mocap => "mocap",
            Topic::Retargeted => "retargeted",
            Topic::RobotCommand => "robot_command",
            Topic::World => "world",
            Topic::Events => "events",
            Topic::Recognition => "recognition",
            Topic::Decisions => "decisions",
            Topic::ModelUpdates => "model_updates",
        }
    }

    /// Topic for a service name suffix.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }

    /// Cross-language type name of the payload (also the raw MCAP schema name).
    pub const fn type_name(self) -> &'static str {
        match self {
            Topic::Mocap => MocapFrame::TYPE_NAME,
            Topic::Retargeted => RetargetedPose::TYPE_NAME,
            Topic::RobotCommand => RobotCommand::TYPE_NAME,
            Topic::World => WorldState::TYPE_NAME,
            Topic::Events => Event::TYPE_NAME,
            Topic::Recognition => RecognitionPosterior::TYPE_NAME,
            Topic::Decisions => Decision::TYPE_NAME,
            Topic::ModelUpdates => ModelUpdate::TYPE_NAME,
        }
    }

    /// Payload size in bytes.
    pub const fn payload_size(self) -> usize {
        match self {
            Topic::Mocap => MocapFrame::SIZE,
            Topic::Retargeted => RetargetedPose::SIZE,
            Topic::RobotCommand => RobotCommand::SIZE,
            Topic::World => WorldState::SIZE,
            Topic::Events => Event::SIZE,
            Topic::Recognition => RecognitionPosterior::SIZE,
            Topic::Decisions => Decision::SIZE,
            Topic::ModelUpdates => ModelUpdate::SIZE,
        }
    }

    /// Layout table of the payload.
    pub fn layout(self) -> Vec<FieldLayout> {
        match self {
            Topic::Mocap => MocapFrame::layout(),
            Topic::Retargeted => RetargetedPose::layout(),
            Topic::RobotCommand => RobotCommand::layout(),
            Topic::World => WorldState::layout(),
            Topic::Events => Event::layout(),
            Topic::Recognition => RecognitionPosterior::layout(),
            Topic::Decisions => Decision::layout(),
            Topic::ModelUpdates => ModelUpdate::layout(),
        }
    }

    /// Whether the topic is an input from outside the pipeline (mocap frames and the
    /// teacher's events): replay feeds exactly these back; every other topic is recomputed.
    pub const fn is_input(self) -> bool {
        matches!(self, Topic::Mocap | Topic::Events)
    }
}

/// A payload type bound to its service.
pub trait Message: Wire + ZeroCopySend + core::fmt::Debug + Send + 'static {
    /// The service carrying this payload.
    const TOPIC: Topic;
    /// The common header.
    fn header(&self) -> &Header;
    /// The payload wrapped in [`AnyMessage`].
    fn into_any(self) -> AnyMessage;
}

/// Any payload, tagged with its topic.
// Unboxed on purpose: a copy of a fixed-size payload (at most 2.4 KB) costs less than an
// allocation per message on the 120 Hz path, and keeps `AnyMessage: Copy`.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum AnyMessage {
    /// See [`MocapFrame`].
    Mocap(MocapFrame),
    /// See [`RetargetedPose`].
    Retargeted(RetargetedPose),
    /// See [`RobotCommand`].
    RobotCommand(RobotCommand),
    /// See [`WorldState`].
    World(WorldState),
    /// See [`Event`].
    Event(Event),
    /// See [`RecognitionPosterior`].
    Recognition(RecognitionPosterior),
    /// See [`Decision`].
    Decision(Decision),
    /// See [`ModelUpdate`].
    ModelUpdate(ModelUpdate),
}

macro_rules! bind_topic {
    ($($ty:ident => $topic:ident, $variant:ident;)*) => {$(
        impl Message for $ty {
            const TOPIC: Topic = Topic::$topic;
            fn header(&self) -> &Header {
                &self.header
            }
            fn into_any(self) -> AnyMessage {
                AnyMessage::$variant(self)
            }
        }
    )*
        impl AnyMessage {
            /// The topic of this payload.
            pub const fn topic(&self) -> Topic {
                match self { $(AnyMessage::$variant(_) => Topic::$topic,)* }
            }

            /// The common header.
            pub const fn header(&self) -> &Header {
                match self { $(AnyMessage::$variant(m) => &m.header,)* }
            }

            /// The payload's byte image.
            pub fn to_bytes(&self) -> Vec<u8> {
                match self { $(AnyMessage::$variant(m) => m.to_bytes(),)* }
            }

            /// Decodes a `topic` payload from its exact byte image; `None` on a size mismatch.
            pub fn from_bytes(topic: Topic, bytes: &[u8]) -> Option<Self> {
                match topic { $(Topic::$topic => $ty::from_bytes(bytes).map(AnyMessage::$variant),)* }
            }
        }
    };
}

bind_topic! {
    MocapFrame => Mocap, Mocap;
    RetargetedPose => Retargeted, Retargeted;
    RobotCommand => RobotCommand, RobotCommand;
    WorldState => World, World;
    Event => Events, Event;
    RecognitionPosterior => Recognition, Recognition;
    Decision => Decisions, Decision;
    ModelUpdate => ModelUpdates, ModelUpdate;
}

/// The layout tables of `MESSAGES.md`: one Markdown table per nested struct and payload.
pub fn layout_markdown() -> String {
    let tables: [(&str, usize, Vec<FieldLayout>); 11] = [
        (Header::TYPE_NAME, Header::SIZE, Header::layout()),
        (
            ObjectPose::TYPE_NAME,
            ObjectPose::SIZE,
            ObjectPose::layout(),
        ),
        (LinkPose::TYPE_NAME, LinkPose::SIZE, LinkPose::layout()),
        (
            MocapFrame::TYPE_NAME,
            MocapFrame::SIZE,
            MocapFrame::layout(),
        ),
        (
            RetargetedPose::TYPE_NAME,
            RetargetedPose::SIZE,
            RetargetedPose::layout(),
        ),
        (
            RobotCommand::TYPE_NAME,
            RobotCommand::SIZE,
            RobotCommand::layout(),
        ),
        (
            WorldState::TYPE_NAME,
            WorldState::SIZE,
            WorldState::layout(),
        ),
        (Event::TYPE_NAME, Event::SIZE, Event::layout()),
        (
            RecognitionPosterior::TYPE_NAME,
            RecognitionPosterior::SIZE,
            RecognitionPosterior::layout(),
        ),
        (Decision::TYPE_NAME, Decision::SIZE, Decision::layout()),
        (
            ModelUpdate::TYPE_NAME,
            ModelUpdate::SIZE,
            ModelUpdate::layout(),
        ),
    ];
    let mut out = String::new();
    for (name, size, fields) in tables {
        out.push_str(&format!("### `{name}` — {size} bytes, alignment 8\n\n"));
        out.push_str("| offset | size | field | type |\n|---:|---:|---|---|\n");
        for f in fields {
            out.push_str(&format!(
                "| {} | {} | `{}` | `{}` |\n",
                f.offset, f.size, f.name, f.ty
            ));
        }
        out.push('\n');
    }
    out
}

/// Every payload has alignment 8 (it starts with a `u64`).
const _: () = assert!(core::mem::align_of::<MocapFrame>() == 8);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_joint_frame_keeps_joints_and_counts() {
        let joints = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9];
        let mut f = MocapFrame::robot_joints(Header::new(3, 7, 99), joints);
        assert_eq!(f.channels(), &joints);
        assert!(f.push_object(ObjectPose::new(0, Origin::Mocap, [1.0; OBJECT_DIM])));
        assert_eq!(f.objects().len(), 1);
        assert_eq!(MocapKind::from_code(f.kind), Some(MocapKind::RobotJoints));
    }

    #[test]
    fn too_many_objects_or_channels_are_refused() {
        let mut f = MocapFrame::ZERO;
        for _ in 0..MAX_OBJECTS {
            assert!(f.push_object(ObjectPose::ZERO));
        }
        assert!(!f.push_object(ObjectPose::ZERO));
        assert!(MocapFrame::skeleton(Header::ZERO, &[0.0; MAX_SKELETON_CHANNELS + 1]).is_none());
    }

    #[test]
    fn corrupt_counts_are_clamped_on_access() {
        let f = MocapFrame {
            channel_count: u32::MAX,
            object_count: 1000,
            ..MocapFrame::ZERO
        };
        assert_eq!(f.channels().len(), MAX_SKELETON_CHANNELS);
        assert_eq!(f.objects().len(), MAX_OBJECTS);
    }

    #[test]
    fn any_message_round_trips_through_bytes() {
        let e = Event::mode_switch(Header::new(1, 2, 3), Mode::Imitate);
        let any = e.into_any();
        let back = AnyMessage::from_bytes(Topic::Events, &any.to_bytes());
        assert_eq!(back, Some(any));
        assert_eq!(AnyMessage::from_bytes(Topic::Mocap, &any.to_bytes()), None);
    }

    #[test]
    fn codes_round_trip() {
        for k in [
            EventKind::SegmentStart,
            EventKind::SegmentEnd,
            EventKind::GoalCapture,
            EventKind::ModeSwitch,
            EventKind::BoxReset,
        ] {
            assert_eq!(EventKind::from_code(k.code()), Some(k));
        }
        for t in Topic::ALL {
            assert_eq!(Topic::from_name(t.name()), Some(t));
        }
        assert_eq!(EventKind::from_code(0), None);
    }
}
