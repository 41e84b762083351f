//! The learner node: the paper's databases and mode logic (`imitation::Learner`) fed in a
//! deterministic order, the playback of selected actions (HMM state means — or, with
//! `--adapt on`, the plan adapted to the box when it is reachable and collision-free,
//! [`crate::adaptation`] — interpolated at 120 Hz, every target checked by the collision
//! guard, §II-B) and the robot's commands.
//!
//! Ordering (see [`super`]): inputs are keyed by (capture time, rank, source, sequence) and
//! applied once both the teacher's and the robot's watermarks have passed them; the command
//! for robot tick k is sent once everything up to tick k − 1 is applied.

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::time::Duration;

use anyhow::{Context, Result};
use imitation::bayes_selector::{self, ForwardSource};
use imitation::kinematics::nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use imitation::{Input, Learner, Mode, Output, RobotObservation, TeacherFrame};
use pipeline::{
    COMMAND_COLLISION_LIMITED, COMMAND_GUARD_BLOCKED, COMMAND_MAX_PAIRS, COMMAND_RAMP,
    COMMAND_RATE_LIMITED, CommandMode, ForwardModel, MAX_ACTIONS, NONE_ID, RECOGNITION_NOVEL,
    UpdateKind,
};
use pipeline::{
    Event, EventKind, FRAME_PERIOD_NS, Header, MocapFrame, NodeContext, Publisher, RetargetedPose,
    RobotCommand, Stamper, Subscriber, Wire, WorldState,
};
use serde::{Deserialize, Serialize};
use sim::{ActionPlayer, CollisionGuard, Followed, SafeFollower};

use super::Env;
use crate::adaptation::{self, AdaptationTotals, Adapting, AttemptAdaptation};
use crate::merge::{Join, Merge};
use crate::run::{COMMAND_RESET_WORLD, RunConfig, SOURCE_LEARNER, SOURCE_ROBOT};
use crate::shared::Progress;

/// The learner's settings for a run: the paper's defaults (10-state left-to-right HMMs,
/// ε = 0, manual segmentation; s_t cells of 5 cm / 30° / 0.5, s_{t+1} cells of 1 cm / 10° /
/// 0.1, centred on the box at rest), seeded.
pub(crate) fn learner_config(seed: u64) -> Result<imitation::Config> {
    Ok(imitation::Config::builder().seed(seed).build()?)
}

/// One demonstration as the learner classified it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentRow {
    /// The action (HMM) it was assigned to.
    pub action: u32,
    /// Whether it created that action (a new HMM, likelihood below ε).
    pub created: bool,
    /// Its length, frames.
    pub n_frames: usize,
    /// The best existing model's log-likelihood per frame, before the assignment (`None` with no model yet).
    pub best_log_likelihood_per_frame: Option<f64>,
    /// The box at its start (O_h, normalised).
    pub s_start: Option<[f64; 9]>,
    /// The box at its end (O_h, normalised).
    pub s_end: Option<[f64; 9]>,
}

/// One robot attempt (Fig. 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationRow {
    /// 1-based attempt number.
    pub iteration: u32,
    /// The action played.
    pub action: u32,
    /// The forward model Eq. 3 used for it.
    pub forward_model: ForwardModelSource,
    /// P_h's samples for (s_t, action).
    pub n_human: u64,
    /// P_r's samples for (s_t, action).
    pub n_robot: u64,
    /// ln P(a | s_t, s_G) of the chosen action.
    pub log_prior: f64,
    /// ln P(s_G | s_t, a) of the chosen action.
    pub log_forward: f64,
    /// Whether the box ended in the goal.
    pub success: bool,
    /// The box's height at the end, O_r metres above its start.
    pub end_z: f64,
    /// The box at the attempt's start (O_r).
    pub s_start: [f64; 9],
    /// The box at the attempt's end (O_r).
    pub s_end: [f64; 9],
    /// Targets the collision guard refused during the playback.
    pub blocked_frames: usize,
    /// Every eligible action's breakdown in the decision that chose this attempt (Fig. 4).
    pub scores: Vec<ScoreRow>,
    /// The s_{t+1} the decision aimed at: the goal, or a subgoal from the state-sequence
    /// model (§III-A).
    #[serde(default)]
    pub target: Option<bayes_selector::Target>,
    /// Whether the end state lies in that target (equal to `success` for the goal).
    #[serde(default)]
    pub reached_target: bool,
    /// How the plan was adapted to the box, when adaptation is on (absent when off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptation: Option<AttemptAdaptation>,
}

/// One action's terms in a decision (Eq. 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreRow {
    /// The action.
    pub action: u32,
    /// ln P(a | s_t, s_G).
    pub log_prior: f64,
    /// ln P(s_G | s_t, a).
    pub log_forward: f64,
    /// The forward model of its term.
    pub forward_model: ForwardModelSource,
    /// P_h's samples for (s_t, a).
    pub n_human: u64,
    /// P_r's samples for (s_t, a).
    pub n_robot: u64,
    /// The normalised posterior of Eq. 3.
    pub posterior: f64,
}

/// What the learner did in one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnerReport {
    /// Robot ticks commanded: the run's simulated lab time is `ticks` × 1/120 s.
    #[serde(default)]
    pub ticks: u64,
    /// Teacher frames applied.
    pub frames: u64,
    /// Robot world states applied.
    pub world_states: u64,
    /// Every demonstration, in order.
    pub segments: Vec<SegmentRow>,
    /// Every robot attempt, in order.
    pub iterations: Vec<IterationRow>,
    /// Every captured goal state.
    pub goals: Vec<[f64; 9]>,
    /// What the learner noticed on the way (abandoned attempts, segments not learned).
    pub notes: Vec<String>,
    /// Inputs the learner refused (named in `notes`).
    pub rejected_inputs: u64,
    /// What the databases hold at the end.
    pub summary: imitation::Summary,
    /// Messages lost on the way to the learner, per topic (sequence gaps).
    pub lost: BTreeMap<String, u64>,
    /// Why the run stopped.
    pub stopped_by: StopReason,
    /// The mode at the end.
    pub mode: Mode,
    /// Where the model database was saved.
    pub db: Option<std::path::PathBuf>,
    /// Adaptation counts, when adaptation is on (absent when off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptation: Option<AdaptationTotals>,
}

/// What waits in the merge queue.
#[derive(Debug, Clone, Copy)]
enum Item {
    Robot(RobotObservation),
    Teacher(TeacherFrame),
    Key(imitation::Event),
}

/// Mimicry's phase in the learner node.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Follow {
    /// Not mimicking (or no teacher pose yet).
    Idle,
    /// On the way to the first teacher pose of the mimicry (a file's source holds that pose
    /// meanwhile; a live stream goes on). `stuck` counts frames without progress.
    Ramp { to: [f64; 9], stuck: u32 },
    /// Following the teacher's latest pose.
    Following,
}

/// Writes what the follower sent into command `c`: the pose asked for and the pose sent, and
/// what limited it.
fn mark(c: &mut RobotCommand, out: &Followed) {
    c.target = out.target;
    c.joints = out.sent;
    if !out.rate_limited.is_empty() {
        c.flags |= COMMAND_RATE_LIMITED;
    }
    if out.collision_limited {
        c.flags |= COMMAND_COLLISION_LIMITED;
    }
    if out.held {
        c.flags |= COMMAND_GUARD_BLOCKED;
    }
    c.rate_limited = u32::from(out.rate_limited.bits());
    c.accel_exceeded = u32::from(out.accel_exceeded.bits());
    let pairs = out.pairs();
    c.pair_count = u32::try_from(pairs.len().min(COMMAND_MAX_PAIRS)).unwrap_or(0);
    for (slot, (a, b)) in c.pairs.chunks_exact_mut(2).zip(pairs) {
        // Link ids are below 18: a byte holds them.
        slot[0] = u8::try_from(a.index()).unwrap_or(u8::MAX);
        slot[1] = u8::try_from(b.index()).unwrap_or(u8::MAX);
    }
}

/// Frames without progress after which a ramp that cannot reach its pose (a colliding one)
/// gives way to following: half a second.
const RAMP_STUCK_FRAMES: u32 = 60;

/// Most ticks the learner commands ahead of the inputs it has applied (see
/// [`Node::command_ahead`]); well inside the robot's 512-sample command queue.
const MAX_AHEAD: u64 = 32;

struct Ports {
    mocap: Subscriber<MocapFrame>,
    poses: Subscriber<RetargetedPose>,
    world: Subscriber<WorldState>,
    events: Subscriber<Event>,
    commands: Publisher<RobotCommand>,
    decisions: Publisher<pipeline::Decision>,
    recognition: Publisher<pipeline::RecognitionPosterior>,
    updates: Publisher<pipeline::ModelUpdate>,
}

struct Node<'a> {
    run: &'a RunConfig,
    progress: &'a Progress,
    learner: Learner,
    guard: CollisionGuard,
    calibration: vocabulary::Calibration,
    frame_dt: f64,
    rest: [f64; 9],
    /// The inputs in their one order (capture time, rank, source, sequence).
    merge: Merge<Item>,
    /// Mocap frames paired with their retargeted poses.
    frames: Join<(u32, u64), MocapFrame, RetargetedPose>,
    next_command: u64,
    player: Option<(ActionPlayer, u32)>,
    /// Guard-refused targets of the last finished playback.
    last_blocked: usize,
    last_target: [f64; 9],
    reset_requested: bool,
    /// Capture time of the last reset command sent (0: none): until its box-reset event is
    /// applied, no command is sent ahead.
    reset_sent_ns: u64,
    mimic_pose: Option<[f64; 9]>,
    /// Every command passes it: joint, speed and acceleration limits, then the guard's
    /// nearest free pose (mimicry) or its check (playback).
    follower: SafeFollower,
    /// Mimicry's phase.
    follow: Follow,
    /// One sequence per topic, so that a gap in any of them means a lost message.
    stamp_recognition: Stamper,
    stamp_decision: Stamper,
    stamp_update: Stamper,
    decision: Option<(
        vocabulary::ActionId,
        bayes_selector::ActionScore,
        Vec<ScoreRow>,
    )>,
    last_segment: Option<imitation::SegmentClosed>,
    attempts: u32,
    stopped: Option<StopReason>,
    report: LearnerReport,
    /// O_v → O_r, for the measured hands.
    base_inverse: Isometry3<f64>,
    /// The adaptation of the attempt in flight (adaptation on), with the tick of its
    /// playback's frame 0.
    adapting: Option<(u64, Adapting)>,
}

fn wire_forward(f: Option<ForwardSource>) -> ForwardModel {
    match f {
        None => ForwardModel::None,
        Some(ForwardSource::Human) => ForwardModel::Human,
        Some(ForwardSource::Robot) => ForwardModel::Robot,
    }
}

/// The forward model a term of Eq. 3 used: the teacher's P_h, the robot's own P_r, or none
/// (no sample yet). In JSON `"human"`, `"robot"`, `"none"`, as other tools read them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ForwardModelSource {
    /// P_h, learned from the teacher's demonstrations.
    Human,
    /// P_r, learned from the robot's own attempts.
    Robot,
    /// Neither has a sample for this state and action.
    None,
}

impl ForwardModelSource {
    /// The paper's name: `"P_h"`, `"P_r"` or `"none"`.
    #[must_use]
    pub const fn paper_name(self) -> &'static str {
        match self {
            ForwardModelSource::Human => "P_h",
            ForwardModelSource::Robot => "P_r",
            ForwardModelSource::None => "none",
        }
    }
}

impl std::fmt::Display for ForwardModelSource {
    /// The JSON value: `human`, `robot` or `none`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ForwardModelSource::Human => "human",
            ForwardModelSource::Robot => "robot",
            ForwardModelSource::None => "none",
        })
    }
}

impl From<Option<ForwardSource>> for ForwardModelSource {
    fn from(f: Option<ForwardSource>) -> Self {
        match f {
            None => ForwardModelSource::None,
            Some(ForwardSource::Human) => ForwardModelSource::Human,
            Some(ForwardSource::Robot) => ForwardModelSource::Robot,
        }
    }
}

/// Why the learner node stopped the run. Its text (`Display`) is what the session's summary
/// prints and its JSON carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The run's attempt limit was reached.
    Attempts(u32),
    /// The teacher pressed the idle key and the run stops on idle.
    TeacherIdle,
    /// The supervisor asked the node to stop before either.
    StopRequested,
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Attempts(n) => write!(f, "{n} attempts"),
            StopReason::TeacherIdle => f.write_str("the teacher's idle key"),
            StopReason::StopRequested => f.write_str("a stop request before the run's end"),
        }
    }
}

fn wire_decision(header: Header, d: &bayes_selector::Decision) -> pipeline::Decision {
    let mut m = pipeline::Decision {
        header,
        action_id: d.action.0,
        selection: d.mode.selection().code(),
        ..pipeline::Decision::ZERO
    };
    for (i, s) in d.scores.iter().take(MAX_ACTIONS).enumerate() {
        m.candidate_ids[i] = s.action.0;
        m.forward_model[i] = wire_forward(s.forward_source).code();
        m.human_count[i] = u32::try_from(s.n_human).unwrap_or(u32::MAX);
        m.robot_count[i] = u32::try_from(s.n_robot).unwrap_or(u32::MAX);
        m.log_prior[i] = s.log_prior;
        m.log_forward[i] = s.log_forward;
        m.log_posterior[i] = s.posterior.ln();
        m.count = i as u32 + 1;
    }
    m
}

fn wire_recognition(
    header: Header,
    r: &imitation::Recognition,
    epsilon: f64,
) -> pipeline::RecognitionPosterior {
    let mut m = pipeline::RecognitionPosterior {
        header,
        best_index: NONE_ID,
        frames: u32::try_from(r.frames).unwrap_or(u32::MAX),
        threshold: epsilon,
        ..pipeline::RecognitionPosterior::ZERO
    };
    let mut best: Option<(usize, f64)> = None;
    for (i, ((id, p), ll)) in r
        .ids
        .iter()
        .zip(&r.posterior)
        .zip(&r.log_likelihoods)
        .take(MAX_ACTIONS)
        .enumerate()
    {
        let per_frame = ll / r.frames.max(1) as f64;
        m.action_ids[i] = id.0;
        m.log_posterior[i] = p.ln();
        m.log_likelihood_per_frame[i] = per_frame;
        m.count = i as u32 + 1;
        if best.is_none_or(|(_, b)| per_frame > b) {
            best = Some((i, per_frame));
        }
    }
    if let Some((i, b)) = best {
        m.best_index = i as u32;
        if b < epsilon {
            m.flags |= RECOGNITION_NOVEL;
        }
    }
    m
}

impl Node<'_> {
    /// Applies every queued input that both watermarks have passed, and sends the commands
    /// that became due. Returns whether the run's stop rule fired.
    fn advance(&mut self, ports: &Ports) -> Result<bool> {
        loop {
            let (Some(teacher), Some(t0), Some(bound)) = (
                self.merge.teacher_mark(),
                self.merge.t0(),
                self.merge.bound(),
            ) else {
                return Ok(false);
            };
            while let Some((key, item)) = self.merge.pop() {
                self.apply(ports, key.time_ns, item)?;
                if self.stopped.is_some() {
                    return Ok(true);
                }
            }
            // Command k answers everything up to tick k − 1.
            let due = t0 + (self.next_command - 1) * FRAME_PERIOD_NS <= bound;
            if !due {
                self.command_ahead(ports, t0, teacher, bound)?;
                return Ok(self.stopped.is_some());
            }
            self.command(ports, t0)?;
            if self.stopped.is_some() {
                return Ok(true);
            }
        }
    }

    /// Sends the commands whose content no input still to come can change, up to
    /// [`MAX_AHEAD`] ticks beyond what is applied, so that the robot steps them while the
    /// learner works instead of each tick waiting for a round trip (on this VM a sleeping
    /// thread takes 50–200 µs to wake: the lockstep spent most of a fast run waking up).
    ///
    /// Command k depends on the player, a requested reset, the mode and the mimic pose. The
    /// inputs between what is applied (`bound`) and tick k − 1 leave all of them as they are
    /// when: the teacher's are known that far (`teacher`) and none of them is a key (a key can
    /// change anything) and the mode is not mimic (whose frames are the commands); no reset
    /// is requested or still unanswered (its box-reset event re-arms the learner); the
    /// learner says robot observations before tick k − 1 are inert
    /// ([`Learner::robot_inert_until`]); and a playback in progress has frames left (its end
    /// is an input of its own). Then the commands are exactly those the lockstep would send,
    /// only earlier.
    fn command_ahead(&mut self, ports: &Ports, t0: u64, teacher: u64, bound: u64) -> Result<()> {
        if self.learner.mode() == Mode::Mimic || self.reset_requested || self.reset_sent_ns > bound
        {
            return Ok(());
        }
        let applied_tick = bound.saturating_sub(t0) / FRAME_PERIOD_NS;
        let first_key = self.merge.first_time(|item| matches!(item, Item::Key(_)));
        let inert = self.learner.robot_inert_until();
        loop {
            let answers = t0 + (self.next_command - 1) * FRAME_PERIOD_NS;
            let playing_on = self.player.as_ref().is_none_or(|(p, _)| !p.is_done());
            if self.next_command > applied_tick + MAX_AHEAD
                || answers > teacher
                || answers >= first_key
                || answers >= inert
                || !playing_on
            {
                return Ok(());
            }
            self.command(ports, t0)?;
            if self.stopped.is_some() || self.reset_requested {
                return Ok(());
            }
        }
    }

    fn step(&mut self, ports: &Ports, input: Input, t: u64) -> Result<()> {
        match self.learner.step(input, t) {
            Ok(out) => self.outputs(ports, t, out),
            Err(e) => {
                // A refused input changes nothing (imitation's contract): count it, go on.
                self.report.rejected_inputs += 1;
                if self.report.rejected_inputs <= 5 {
                    self.report
                        .notes
                        .push(format!("input at {t} ns refused: {}", pipeline::chain(&e)));
                }
                Ok(())
            }
        }
    }

    fn apply(&mut self, ports: &Ports, t: u64, item: Item) -> Result<()> {
        match item {
            Item::Teacher(f) => {
                self.report.frames += 1;
                self.progress.add_frame();
                if self.learner.mode() == Mode::Mimic {
                    self.mimic_pose = Some(f.joints);
                    if self.follow == Follow::Idle {
                        self.follow = Follow::Ramp {
                            to: f.joints,
                            stuck: 0,
                        };
                    }
                }
                self.step(ports, Input::TeacherFrame(f), t)
            }
            Item::Robot(o) => {
                self.report.world_states += 1;
                self.step(ports, Input::RobotObservation(o), t)
            }
            Item::Key(e) => self.step(ports, Input::Event(e), t),
        }
    }

    fn outputs(&mut self, ports: &Ports, t: u64, out: Vec<Output>) -> Result<()> {
        for o in out {
            match o {
                Output::Recognition(r) => {
                    let eps = self.learner.model().config().gesture_db().epsilon();
                    ports.recognition.send(&wire_recognition(
                        self.stamp_recognition.stamp(t),
                        &r,
                        eps,
                    ))?;
                }
                Output::SegmentClosed(c) => {
                    self.report.segments.push(SegmentRow {
                        action: c.action.0,
                        created: c.created,
                        n_frames: c.n_frames,
                        best_log_likelihood_per_frame: c.best.map(|b| b.1),
                        s_start: c.s_start,
                        s_end: c.s_end,
                    });
                    self.last_segment = Some(c);
                }
                Output::ModelUpdated(u) => self.model_update(ports, t, &u)?,
                Output::GoalCaptured { centre, .. } => self.report.goals.push(centre),
                Output::Decision(d) => {
                    ports
                        .decisions
                        .send(&wire_decision(self.stamp_decision.stamp(t), &d))?;
                    let all = d
                        .scores
                        .iter()
                        .map(|s| ScoreRow {
                            action: s.action.0,
                            log_prior: s.log_prior,
                            log_forward: s.log_forward,
                            forward_model: s.forward_source.into(),
                            n_human: s.n_human,
                            n_robot: s.n_robot,
                            posterior: s.posterior,
                        })
                        .collect();
                    self.decision = d.score(d.action).map(|s| (d.action, *s, all));
                }
                Output::PlayRequest {
                    action,
                    plan,
                    adapted,
                } => self.play(t, action.0, &plan, adapted.as_deref())?,
                Output::AttemptResult(r) => {
                    let blocked = self.last_blocked;
                    let (score, scores) = self
                        .decision
                        .take()
                        .filter(|(a, _, _)| *a == r.action)
                        .map_or((None, Vec::new()), |(_, s, all)| (Some(s), all));
                    self.report.iterations.push(IterationRow {
                        iteration: r.iteration,
                        action: r.action.0,
                        forward_model: r.forward_model_used.into(),
                        n_human: score.as_ref().map_or(0, |s| s.n_human),
                        n_robot: score.as_ref().map_or(0, |s| s.n_robot),
                        log_prior: score.as_ref().map_or(f64::NAN, |s| s.log_prior),
                        log_forward: score.as_ref().map_or(f64::NAN, |s| s.log_forward),
                        success: r.success,
                        end_z: r.s_end[2],
                        s_start: r.s_start,
                        s_end: r.s_end,
                        blocked_frames: blocked,
                        scores,
                        target: self
                            .learner
                            .model()
                            .attempts()
                            .last()
                            .map(|a| a.attempt.target),
                        reached_target: r.reached_target,
                        adaptation: self.adapting.take().map(|(_, a)| a.finish()),
                    });
                    // A reached subgoal short of the goal continues the plan from where the
                    // box now is (the learner has re-armed, §III-A); anything else ends the
                    // episode and the human puts the box back (footnote 4). For a goal
                    // target `reached_target == success`, so one-step tasks always reset.
                    self.reset_requested = !r.reached_target || r.success;
                    self.attempts += 1;
                    self.progress.add_attempt();
                    if self.run.max_attempts.is_some_and(|m| self.attempts >= m) {
                        self.stopped = Some(StopReason::Attempts(self.attempts));
                    }
                }
                Output::AlreadyInGoal { .. } => {
                    self.report
                        .notes
                        .push("the box was already in the goal: world reset".into());
                    self.reset_requested = true;
                }
                Output::CannotSelect(b) => {
                    self.report.notes.push(format!("cannot select: {b:?}"));
                }
                Output::AttemptAbandoned { action, reason } => {
                    self.player = None;
                    self.report.notes.push(format!(
                        "attempt with action {action} abandoned: {reason:?}"
                    ));
                }
                Output::ModeChanged { to, .. } => {
                    self.report.mode = to;
                    if to == Mode::Idle && self.run.stop_on_idle {
                        self.stopped = Some(StopReason::TeacherIdle);
                    }
                }
                Output::SegmentNotLearned { reason, .. } => {
                    self.report
                        .notes
                        .push(format!("segment not learned: {reason}"));
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn model_update(&mut self, ports: &Ports, t: u64, u: &imitation::ModelUpdate) -> Result<()> {
        use imitation::ModelUpdate as U;
        let mut m = pipeline::ModelUpdate {
            header: self.stamp_update.stamp(t),
            action_id: NONE_ID,
            log_likelihood_per_frame: f64::NAN,
            ..pipeline::ModelUpdate::ZERO
        };
        let seg = self.last_segment;
        match *u {
            U::NewAction { action } => {
                m.kind = UpdateKind::NewAction.code();
                m.action_id = action.0;
            }
            U::Retrained { action, .. } => {
                m.kind = UpdateKind::Retrained.code();
                m.action_id = action.0;
            }
            U::HumanForward { action, n_human } => {
                m.kind = UpdateKind::HumanForward.code();
                m.action_id = action.0;
                m.human_count = u32::try_from(n_human).unwrap_or(u32::MAX);
                if let Some(c) = seg {
                    m.start_state = c.s_start.unwrap_or([f64::NAN; 9]);
                    m.end_state = c.s_end.unwrap_or([f64::NAN; 9]);
                    m.log_likelihood_per_frame = c.best.map_or(f64::NAN, |b| b.1);
                }
            }
            U::RobotForward { action, n_robot } => {
                m.kind = UpdateKind::RobotForward.code();
                m.action_id = action.0;
                m.robot_count = u32::try_from(n_robot).unwrap_or(u32::MAX);
            }
            // Prior and state-sequence updates belong to the watched demonstration.
            _ => m.kind = UpdateKind::HumanForward.code(),
        }
        ports.updates.send(&m)?;
        Ok(())
    }

    /// Chooses the adapted plan or the demonstrated one ([`adaptation::choose`]) and starts
    /// playing it.
    fn play(
        &mut self,
        t: u64,
        action: u32,
        plan: &imitation::hmm::ReplayPlan,
        adapted: Option<&imitation::Adapted>,
    ) -> Result<()> {
        let offsets = self
            .learner
            .model()
            .action_offsets(vocabulary::ActionId(action));
        let choice = adaptation::choose(
            self.run.adapt,
            plan,
            adapted,
            offsets,
            &self.last_target,
            self.frame_dt,
            &self.guard,
        )
        .with_context(|| format!("action {action}"))?;
        if let Some(a) = &choice.adapting {
            self.report
                .adaptation
                .get_or_insert_with(Default::default)
                .count(a.report().played);
        }
        self.adapting = choice.adapting.map(|a| (self.next_command, a));
        match choice.player {
            Ok(p) => self.player = Some((p, action)),
            Err(e) => {
                // Not played: the robot did not move, which the next observation measures.
                self.report.notes.push(format!(
                    "action {action} could not be played: {}",
                    pipeline::chain(&e)
                ));
                self.step_finished(t)?;
            }
        }
        Ok(())
    }

    fn step_finished(&mut self, t: u64) -> Result<()> {
        // Playback-finished outputs nothing of interest (no decision, no result).
        match self
            .learner
            .step(Input::Event(imitation::Event::PlaybackFinished), t)
        {
            Ok(_) => Ok(()),
            Err(e) => {
                Err(anyhow::Error::new(e).context(format!("playback finished at {t} ns refused")))
            }
        }
    }

    /// Sends the command for the next robot tick.
    fn command(&mut self, ports: &Ports, t0: u64) -> Result<()> {
        let k = self.next_command;
        let t = t0 + k * FRAME_PERIOD_NS;
        self.next_command += 1;
        let mut c = RobotCommand {
            header: Header::new(SOURCE_LEARNER, k, t),
            mode: CommandMode::Hold.code(),
            action_id: NONE_ID,
            ..RobotCommand::ZERO
        };
        if self.learner.mode() != Mode::Mimic {
            self.follow = Follow::Idle;
            self.mimic_pose = None;
        }
        c.target = self.last_target;
        let mut held = true;
        if self.reset_requested {
            self.reset_requested = false;
            self.reset_sent_ns = t;
            self.player = None;
            self.last_target = self.rest;
            c.target = self.rest;
            c.joints = self.rest;
            self.follower.reset(&self.rest);
            held = false;
            c.flags |= COMMAND_RESET_WORLD;
        } else if let Some((player, action)) = &mut self.player {
            let action = *action;
            c.action_id = action;
            match player.next_command(&self.guard)? {
                Some(fc) => {
                    // The player checked its frame with the guard (holding when refused); the
                    // speed limit and the guard again on what the limit leaves.
                    let out = self.follower.follow_speed(&self.guard, &fc.target)?;
                    self.last_target = out.sent;
                    held = false;
                    mark(&mut c, &out);
                    c.mode = CommandMode::Playback.code();
                    c.step = u32::try_from(fc.frame).unwrap_or(u32::MAX);
                    if fc.blocked.is_some() {
                        c.flags |= COMMAND_GUARD_BLOCKED;
                    }
                }
                None => {
                    self.last_blocked = player.blocked_frames();
                    self.player = None;
                    self.step_finished(t)?;
                }
            }
        } else if self.learner.mode() == Mode::Mimic
            && let Some(q) = self.mimic_pose
        {
            // §II-B: a pose predicted to collide is not sent; the nearest free one is.
            let goal = match self.follow {
                Follow::Ramp { to, .. } => to,
                Follow::Idle | Follow::Following => q,
            };
            let before = *self.follower.last();
            let out = self.follower.follow(&self.guard, &goal)?;
            self.last_target = out.sent;
            held = false;
            mark(&mut c, &out);
            c.mode = CommandMode::Mimic.code();
            if let Follow::Ramp { to, stuck } = &mut self.follow {
                c.flags |= COMMAND_RAMP;
                *stuck = if out.sent == before { *stuck + 1 } else { 0 };
                if out.sent == *to || *stuck >= RAMP_STUCK_FRAMES {
                    self.follow = Follow::Following;
                }
            }
        }
        if held {
            self.follower.hold();
            c.joints = self.last_target;
        }
        ports.commands.send(&c)?;
        Ok(())
    }

    /// Moves newly received samples into the merge queue, in the order that makes the
    /// watermarks safe (frames before events: an event precedes its frame at the source).
    fn receive(&mut self, ports: &Ports) -> Result<()> {
        ports.mocap.drain(|f| {
            self.frames.left((f.header.source_id, f.header.sequence), f);
        })?;
        ports.poses.drain(|p| {
            self.frames
                .right((p.header.source_id, p.header.sequence), p);
        })?;
        while let Some((key, raw, pose)) = self.frames.pop() {
            let t = raw.header.capture_time_ns;
            let object = raw
                .objects()
                .iter()
                .find(|o| o.is_valid() && o.object_id == 0)
                .map(|o| self.calibration.teacher_state(&o.pose));
            self.merge.teacher_frame(
                t,
                key.0,
                key.1,
                Item::Teacher(TeacherFrame {
                    capture_ns: t,
                    joints: pose.joints,
                    object,
                }),
            );
        }
        ports.world.drain(|w| {
            if let Some((first_tick, a)) = &mut self.adapting
                && let Some(body) = self.learner.model().body()
                && let Some(frame) = w.header.sequence.checked_sub(*first_tick)
            {
                let poses = w.links().iter().filter_map(|l| {
                    let link = sim::LinkId::ALL.get(l.link_id as usize)?;
                    let (t, q) = (l.translation, l.rotation);
                    Some((
                        *link,
                        Isometry3::from_parts(
                            Translation3::new(t[0], t[1], t[2]),
                            UnitQuaternion::from_quaternion(Quaternion::new(
                                q[3], q[0], q[1], q[2],
                            )),
                        ),
                    ))
                });
                let hands = adaptation::hands_from_poses(body, &self.base_inverse, poses);
                a.measure(usize::try_from(frame).unwrap_or(usize::MAX), &hands);
            }
            let t = w.header.capture_time_ns;
            let item = w
                .objects()
                .iter()
                .find(|o| o.is_valid() && o.object_id == 0)
                .map(|o| {
                    Item::Robot(RobotObservation {
                        capture_ns: t,
                        object: self.calibration.robot_state(&o.pose),
                    })
                });
            self.merge
                .robot_world(t, w.header.source_id, w.header.sequence, item);
        })?;
        let calibration = self.calibration;
        let mut unknown = 0u64;
        ports.events.drain(|e| {
            let h = e.header;
            let robot = h.source_id == SOURCE_ROBOT;
            let event = match EventKind::from_code(e.kind) {
                Some(EventKind::SegmentStart) => Some(imitation::Event::SegmentStart),
                Some(EventKind::SegmentEnd) => Some(imitation::Event::SegmentEnd),
                Some(EventKind::GoalCapture) => Some(imitation::Event::CaptureGoal {
                    object: e
                        .object
                        .is_valid()
                        .then(|| calibration.teacher_state(&e.object.pose)),
                }),
                Some(EventKind::ModeSwitch) => {
                    use pipeline::Mode as W;
                    match W::from_code(e.mode) {
                        Some(W::Idle) => Some(imitation::Event::SetMode(Mode::Idle)),
                        Some(W::Mimic) => Some(imitation::Event::SetMode(Mode::Mimic)),
                        Some(W::Watch) => Some(imitation::Event::SetMode(Mode::Watch)),
                        Some(W::Imitate) => Some(imitation::Event::SetMode(Mode::Imitate)),
                        _ => None,
                    }
                }
                Some(EventKind::BoxReset) => Some(imitation::Event::BoxReset),
                _ => None,
            };
            match event {
                Some(ev) => {
                    self.merge.event(
                        h.capture_time_ns,
                        robot,
                        h.source_id,
                        h.sequence,
                        Item::Key(ev),
                    );
                }
                None => unknown += 1,
            }
        })?;
        if unknown > 0 {
            self.report
                .notes
                .push(format!("{unknown} event(s) of unknown kind ignored"));
        }
        Ok(())
    }
}

/// Runs the learner until its stop rule fires (or it is asked to stop), then saves the model
/// database (atomically) and writes its report.
pub(super) fn run(ctx: &NodeContext, env: &Env) -> Result<()> {
    let run = &env.run;
    let ports = Ports {
        mocap: ctx.subscriber()?,
        poses: ctx.subscriber()?,
        world: ctx.subscriber()?,
        events: ctx.subscriber()?,
        commands: ctx.publisher()?,
        decisions: ctx.publisher()?,
        recognition: ctx.publisher()?,
        updates: ctx.publisher()?,
    };
    let (scene, model) = run.load_scene()?;
    let mut learner = match &run.db_in {
        Some(p) if p.exists() => Learner::new(imitation::Model::load(p)?)?,
        _ => Learner::with_config(learner_config(run.seed)?)?,
    };
    // The hand offsets are learned whether or not this run adapts, so that a database is the
    // same either way.
    learner.set_body(Some(crate::run::body(&scene, &model)?));
    learner.set_adapt(run.adapt);
    let mut node = Node {
        run,
        progress: env.shared.progress(),
        learner,
        guard: CollisionGuard::new(&model),
        calibration: crate::run::calibration(&scene)?,
        frame_dt: scene.frame_dt(),
        rest: scene.robot.rest_pose,
        merge: Merge::default(),
        frames: Join::default(),
        next_command: 1,
        player: None,
        last_blocked: 0,
        last_target: scene.robot.rest_pose,
        reset_requested: false,
        reset_sent_ns: 0,
        mimic_pose: None,
        follower: SafeFollower::new(
            model.motion_limits(scene.robot.max_acceleration_rad_s2)?,
            scene.frame_dt(),
            &scene.robot.rest_pose,
            &CollisionGuard::new(&model),
        )?,
        follow: Follow::Idle,
        stamp_recognition: Stamper::new(SOURCE_LEARNER),
        stamp_decision: Stamper::new(SOURCE_LEARNER),
        stamp_update: Stamper::new(SOURCE_LEARNER),
        decision: None,
        last_segment: None,
        attempts: 0,
        stopped: None,
        report: LearnerReport {
            ticks: 0,
            frames: 0,
            world_states: 0,
            segments: Vec::new(),
            iterations: Vec::new(),
            goals: Vec::new(),
            notes: Vec::new(),
            rejected_inputs: 0,
            summary: imitation::Summary {
                actions: Vec::new(),
                demonstrations: 0,
                goals: 0,
                attempts: 0,
                successes: 0,
            },
            lost: BTreeMap::new(),
            stopped_by: StopReason::StopRequested,
            mode: Mode::Idle,
            db: run.db_out.clone(),
            adaptation: None,
        },
        base_inverse: scene.robot.base.isometry().inverse(),
        adapting: None,
    };
    env.mark_ready(ctx.name())?;
    let inputs: [&dyn pipeline::Input; 4] =
        [&ports.mocap, &ports.poses, &ports.world, &ports.events];
    ctx.wait_loop(&inputs, Duration::from_millis(100), |_| {
        let r: Result<bool> = node.receive(&ports).and_then(|()| node.advance(&ports));
        match r {
            Ok(true) => Ok(ControlFlow::Break(())),
            Ok(false) => Ok(ControlFlow::Continue(())),
            Err(e) => Err(pipeline::Error::Body(format!("{e:#}"))),
        }
    })?;
    let mut report = node.report;
    report.ticks = node.next_command - 1;
    report.stopped_by = node.stopped.unwrap_or(StopReason::StopRequested);
    report.summary = node.learner.model().summary();
    for (name, s) in [
        ("mocap", ports.mocap.total_stats()),
        ("retargeted", ports.poses.total_stats()),
        ("world", ports.world.total_stats()),
        ("events", ports.events.total_stats()),
    ] {
        report.lost.insert(name.into(), s.missing);
    }
    if let Some(p) = &run.db_out {
        node.learner
            .save(p)
            .with_context(|| format!("saving the model database {}", p.display()))?;
    }
    let path = run.report_path();
    std::fs::write(&path, serde_json::to_vec_pretty(&report)?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
