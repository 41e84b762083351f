//! Watching, imitating and mimicry as one pure step function over inputs and an injected
//! clock (Fig. 1, §II, §III, §IV-B). [`Learner::step`] never reads a clock and never
//! blocks: every input carries its time, so a recorded session replays bit for bit.

use bayes_selector::{Decision, ForwardSource, Target};
use hmm::{OnlineRecognizer, ReplayPlan};
use std::collections::VecDeque;

use serde::{Deserialize, Serialize};
use vocabulary::ActionId;

use crate::adapt::Adapted;
use crate::config::{Config, Rearm};
use crate::error::{Error, Result, check_finite};
use crate::model::{Attempt, Model, ModelUpdate, State, WorldChange};
use crate::offsets::{Body, TrackPoint};
use crate::segmenter::{DiscardReason, Segment, SegmentEvent, Segmenter, Trigger};

/// The system's mode (§II: mimicry, watching, imitation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Mode {
    /// Nothing is learned or attempted (the state after start-up).
    #[default]
    Idle,
    /// The robot follows the teacher; motions are recognised but never committed to the
    /// databases (§IV, Fig. 2: "testing out actions without committing them").
    Mimic,
    /// Demonstrations are segmented and learned (§II-A, Fig. 1a).
    Watch,
    /// The robot selects, plays and learns from its own attempts (§III, §IV-B).
    Imitate,
}

/// One retargeted mocap frame of the teacher.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TeacherFrame {
    /// Capture time at the source.
    pub capture_ns: u64,
    /// S_t = {θ_1 … θ_9} on the robot's DOF (§II-A), radians.
    pub joints: [f64; vocabulary::NUM_DOF],
    /// The object in O_h, normalised (§II-C), if it was seen in this frame.
    pub object: Option<State>,
}

/// The object as the robot's side observes it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotObservation {
    /// Capture time at the source.
    pub capture_ns: u64,
    /// The object in O_r, normalised (§II-C).
    pub object: State,
}

/// A discrete event: the teacher's keys, the world, the robot.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Event {
    /// Start a demonstration (manual segmentation, §II-A).
    SegmentStart,
    /// End it.
    SegmentEnd,
    /// Capture the goal (§IV-B): `object` (O_h), or the teacher's latest object observation.
    CaptureGoal {
        /// The goal state, if the event carries one.
        object: Option<State>,
    },
    /// Switch mode (§IV-B: "no time or learning penalty for switching").
    SetMode(Mode),
    /// The world was reset (the human replaces the box, §IV-B footnote 4).
    BoxReset,
    /// The robot finished playing the requested action (or refused it on a predicted
    /// collision, §II-B, in which case it did not move).
    PlaybackFinished,
}

/// Everything [`Learner::step`] accepts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Input {
    /// A teacher frame (joints and, if seen, the object in O_h).
    TeacherFrame(TeacherFrame),
    /// The object on the robot's side (O_r).
    RobotObservation(RobotObservation),
    /// A discrete event.
    Event(Event),
}

/// Per-frame recognition P(a | O_1 … O_t) over the gesture database (Fig. 1, "Action").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recognition {
    /// Capture time of the frame.
    pub capture_ns: u64,
    /// Frames since the recogniser was reset (the segment so far).
    pub frames: usize,
    /// Action ids, in the order of the other vectors.
    pub ids: Vec<ActionId>,
    /// Posterior over actions (uniform prior), summing to 1.
    pub posterior: Vec<f64>,
    /// ln P(O_1 … O_t | action), summed over the frames.
    pub log_likelihoods: Vec<f64>,
}

/// A watched demonstration, learned.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentClosed {
    /// The action it was assigned to.
    pub action: ActionId,
    /// Whether that action was created for it (best score below ε, §II-A).
    pub created: bool,
    /// Frames in it.
    pub n_frames: usize,
    /// Capture time of its first frame.
    pub start_ns: u64,
    /// Capture time of its last frame.
    pub end_ns: u64,
    /// The object at its start (O_h), if seen.
    pub s_start: Option<State>,
    /// The object at its end (O_h), if seen.
    pub s_end: Option<State>,
    /// The best per-frame score under the models that existed before it.
    pub best: Option<(ActionId, f64)>,
}

/// The outcome of a robot attempt, measured from the observed end state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AttemptResult {
    /// 1-based attempt count of the model.
    pub iteration: u32,
    /// The action played.
    pub action: ActionId,
    /// The goal aimed at.
    pub goal: u32,
    /// Whether the end state lies in the goal region (never declared: measured).
    pub success: bool,
    /// Whether it lies in the attempt's target (a subgoal for a multi-step goal).
    pub reached_target: bool,
    /// Where it started (O_r).
    pub s_start: State,
    /// Where it ended (O_r).
    pub s_end: State,
    /// The forward model the decision used for this action (§III-B).
    pub forward_model_used: Option<ForwardSource>,
}

/// Why the robot cannot make an attempt yet.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Blocked {
    /// No goal captured.
    NoGoal,
    /// No action learned.
    NoActions,
    /// The selector refused (e.g. every action skipped by the unseen policy).
    Selector {
        /// What it said.
        reason: String,
    },
}

/// Why an attempt in flight was given up.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum AbandonReason {
    /// The world was reset before the end state was observed.
    WorldReset,
}

/// Everything [`Learner::step`] reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Output {
    /// The mode changed.
    ModeChanged {
        /// The previous mode.
        from: Mode,
        /// The new mode.
        to: Mode,
    },
    /// A demonstration began.
    SegmentStarted {
        /// Its first frame (segmenter frame index).
        frame: u64,
        /// Capture time of that frame, or of the key press.
        capture_ns: u64,
        /// Key or detector.
        trigger: Trigger,
    },
    /// Recognition after this frame.
    Recognition(Recognition),
    /// A demonstration was learned (watch mode).
    SegmentClosed(SegmentClosed),
    /// A demonstration ended in mimic mode: how it would be classified, not committed.
    SegmentClassified {
        /// Frames in it.
        n_frames: usize,
        /// The best action and its per-frame score, `None` if it would be a new action.
        best: Option<(ActionId, f64)>,
    },
    /// A demonstration was dropped by the segmenter.
    SegmentDiscarded {
        /// Its first frame.
        start_frame: u64,
        /// Its length.
        n_frames: usize,
        /// Why.
        reason: DiscardReason,
    },
    /// A demonstration could not be learned (the gesture database refused it).
    SegmentNotLearned {
        /// Its length.
        n_frames: usize,
        /// What the gesture database said.
        reason: String,
    },
    /// A database changed.
    ModelUpdated(ModelUpdate),
    /// A goal was captured and is now the one imitation aims at.
    GoalCaptured {
        /// Its id.
        goal: u32,
        /// The captured state (O_h).
        centre: State,
    },
    /// The world was reset; a new episode began.
    WorldReset {
        /// The new episode.
        episode: u32,
    },
    /// The selector's decision with its per-action breakdown (Fig. 4b).
    Decision(Decision),
    /// Play this action (§II-B): HMM state means, interpolated, collision-checked by the robot.
    PlayRequest {
        /// The action.
        action: ActionId,
        /// Its waypoints and dwell times, as demonstrated (blind replay).
        plan: ReplayPlan,
        /// The plan adapted to where the box is now ([`crate::adapt`]), when adaptation is on
        /// ([`Learner::set_adapt`]) and the action has hand offsets. The robot side plays it
        /// if it is reachable and passes the collision guard, else `plan`.
        adapted: Option<Box<Adapted>>,
    },
    /// An attempt finished and P_r learned from it.
    AttemptResult(AttemptResult),
    /// An attempt in flight was given up (P_r unchanged).
    AttemptAbandoned {
        /// The action that was playing.
        action: ActionId,
        /// Why.
        reason: AbandonReason,
    },
    /// The object already lies in the goal: no attempt (until the world is reset).
    AlreadyInGoal {
        /// The goal.
        goal: u32,
        /// The observed state (O_r).
        state: State,
    },
    /// Imitation is armed but cannot select (reported once per arming).
    CannotSelect(Blocked),
    /// An event that means nothing in the current state (e.g. a stop key with no segment open).
    Ignored {
        /// The event.
        event: Event,
        /// The mode at the time.
        mode: Mode,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Pending {
    attempt: Attempt,
    deadline_ns: u64,
    finished_ns: Option<u64>,
}

/// The learner: the [`Model`] plus what a live session needs around it (mode, segmenter,
/// recogniser, the attempt in flight). Only the model is saved; everything else restarts
/// empty, in [`Mode::Idle`].
///
/// Every input is validated before anything changes: an input refused with an error leaves
/// the learner exactly as it was.
#[derive(Clone, Debug)]
pub struct Learner {
    model: Model,
    mode: Mode,
    segmenter: Segmenter,
    recognizer: OnlineRecognizer,
    teacher_object: Option<State>,
    /// The teacher's last known object at segmenter frame j, in slot j mod W (for the
    /// start state of an automatic segment, which begins up to W frames back).
    objects: Vec<Option<State>>,
    segment_start_object: Option<State>,
    /// The teacher's object at segmenter frames `track_from..`: the box track of the open
    /// segment (and, between segments, of the last W frames an automatic start reaches back).
    track: VecDeque<Option<State>>,
    track_from: u64,
    adapt: bool,
    robot: Option<RobotObservation>,
    armed: bool,
    blocked_reported: bool,
    pending: Option<Pending>,
}

impl Learner {
    /// A learner around `model` (e.g. one just loaded).
    ///
    /// # Errors
    /// Only if the gesture database cannot build a recogniser (inconsistent models).
    pub fn new(model: Model) -> Result<Self> {
        let segmenter = Segmenter::new(model.config.segmenter);
        let recognizer = model.actions.recognizer()?;
        let w = model.config.segmenter.window();
        Ok(Self {
            model,
            mode: Mode::Idle,
            segmenter,
            recognizer,
            teacher_object: None,
            objects: vec![None; w],
            segment_start_object: None,
            track: VecDeque::new(),
            track_from: 0,
            adapt: false,
            robot: None,
            armed: false,
            blocked_reported: false,
            pending: None,
        })
    }

    /// Sets the robot body the hand offsets are learned on ([`Model::set_body`]).
    pub fn set_body(&mut self, body: Option<Body>) {
        self.model.set_body(body);
    }

    /// Whether play requests carry a plan adapted to the box (off by default; needs a body
    /// and learned offsets).
    pub fn set_adapt(&mut self, on: bool) {
        self.adapt = on;
    }

    /// Whether adaptation is on.
    #[must_use]
    pub fn adapt(&self) -> bool {
        self.adapt
    }

    /// A learner with empty databases.
    ///
    /// # Errors
    /// As [`Model::new`].
    pub fn with_config(config: Config) -> Result<Self> {
        Self::new(Model::new(config)?)
    }

    /// The databases.
    #[must_use]
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// The databases, giving up the session state.
    #[must_use]
    pub fn into_model(self) -> Model {
        self.model
    }
    /// The current mode.
    #[must_use]
    pub fn mode(&self) -> Mode {
        self.mode
    }
    /// The segmenter (variances, open segment).
    #[must_use]
    pub fn segmenter(&self) -> &Segmenter {
        &self.segmenter
    }
    /// The frame-by-frame recogniser over the current gesture database.
    #[must_use]
    pub fn recognizer(&self) -> &OnlineRecognizer {
        &self.recognizer
    }
    /// The attempt in flight, if any.
    #[must_use]
    pub fn pending_attempt(&self) -> Option<&Attempt> {
        self.pending.as_ref().map(|p| &p.attempt)
    }
    /// The teacher's latest object observation (O_h).
    #[must_use]
    pub fn teacher_object(&self) -> Option<&State> {
        self.teacher_object.as_ref()
    }
    /// The latest robot-side observation (O_r).
    #[must_use]
    pub fn robot_observation(&self) -> Option<&RobotObservation> {
        self.robot.as_ref()
    }
    /// Whether the next robot observation in imitate mode starts an attempt.
    #[must_use]
    pub fn is_armed(&self) -> bool {
        self.armed
    }

    /// The capture time before which a robot observation changes nothing but
    /// [`Learner::robot_observation`]: it produces no output, records no attempt, starts no
    /// selection and lets no deadline pass. `0` when the very next one may act (imitate mode,
    /// armed, nothing in flight), `u64::MAX` when none can (watch, mimic, idle or disarmed
    /// with no attempt in flight).
    ///
    /// A runtime that steps the robot in lockstep with the learner uses it to send commands
    /// ahead of the robot's observations without changing a single one of them: only
    /// observations from this time on can change what the learner asks for next. Teacher
    /// inputs and events are not covered (an event can change anything).
    #[must_use]
    pub fn robot_inert_until(&self) -> u64 {
        match &self.pending {
            None if self.mode == Mode::Imitate && self.armed => 0,
            None => u64::MAX,
            // The attempt ends with the first observation `settle_ns` after its playback
            // finished, or once its deadline has passed without a finish.
            Some(p) => match p.finished_ns {
                Some(fin) => fin.saturating_add(self.model.config.settle_ns),
                None => p.deadline_ns,
            },
        }
    }

    /// Saves the model atomically (see [`Model::save`]).
    ///
    /// # Errors
    /// As [`Model::save`].
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<()> {
        self.model.save(path)
    }

    /// Processes one input at time `now_ns` (the injected clock) and reports what happened.
    ///
    /// # Errors
    /// [`Error::NonFinite`], [`Error::Absurd`], [`Error::StateOffGrid`] or
    /// [`Error::NoGoalState`] for a bad input, which then changes nothing.
    pub fn step(&mut self, input: Input, now_ns: u64) -> Result<Vec<Output>> {
        let mut out = Vec::new();
        match input {
            Input::TeacherFrame(f) => self.on_teacher(&f, &mut out)?,
            Input::RobotObservation(o) => {
                self.model.check_state("robot object", &o.object)?;
                self.expire(now_ns);
                self.on_robot(o, now_ns, &mut out)?;
            }
            Input::Event(e) => self.on_event(e, now_ns, &mut out)?,
        }
        Ok(out)
    }

    /// An attempt whose playback never reported finishing ends at its deadline.
    fn expire(&mut self, now_ns: u64) {
        if let Some(p) = &mut self.pending
            && p.finished_ns.is_none()
            && now_ns >= p.deadline_ns
        {
            p.finished_ns = Some(p.deadline_ns);
        }
    }

    fn on_teacher(&mut self, f: &TeacherFrame, out: &mut Vec<Output>) -> Result<()> {
        check_finite("teacher joints", &f.joints)?;
        if let Some(o) = &f.object {
            self.model.check_state("teacher object", o)?;
            self.teacher_object = Some(*o);
        }
        if !matches!(self.mode, Mode::Watch | Mode::Mimic) {
            return Ok(());
        }
        let w = self.objects.len() as u64;
        let index = self.segmenter.frames_seen();
        let slot = (index % w) as usize;
        self.objects[slot] = self.teacher_object;
        if self.track_from + self.track.len() as u64 != index {
            self.track.clear();
            self.track_from = index;
        }
        self.track.push_back(self.teacher_object);
        let event = match self.segmenter.push(f.capture_ns, &f.joints) {
            Ok(e) => e,
            Err(e) => {
                self.track.pop_back();
                return Err(e);
            }
        };
        let result = self.on_pushed(f, event, out);
        if !self.segmenter.in_segment() {
            while self.track.len() as u64 > w {
                self.track.pop_front();
                self.track_from += 1;
            }
        }
        result
    }

    fn on_pushed(
        &mut self,
        f: &TeacherFrame,
        event: Option<SegmentEvent>,
        out: &mut Vec<Output>,
    ) -> Result<()> {
        let w = self.objects.len() as u64;
        match event {
            Some(SegmentEvent::Started {
                frame,
                capture_ns,
                trigger,
            }) => {
                self.segment_start_object = self.objects[(frame % w) as usize];
                out.push(Output::SegmentStarted {
                    frame,
                    capture_ns,
                    trigger,
                });
                // The segment may begin a few frames back (the detector's margin).
                self.recognizer.reset();
                for frame in self
                    .segmenter
                    .open_frames()
                    .chunks_exact(vocabulary::NUM_DOF)
                {
                    self.recognizer.push(frame)?;
                }
                self.report_recognition(f.capture_ns, out);
            }
            Some(other) => self.on_segment_event(other, out)?,
            None => {
                if self.segmenter.in_segment() || self.mode == Mode::Mimic {
                    self.recognizer.push(&f.joints)?;
                    self.report_recognition(f.capture_ns, out);
                }
            }
        }
        Ok(())
    }

    fn report_recognition(&self, capture_ns: u64, out: &mut Vec<Output>) {
        if self.recognizer.is_empty() {
            return;
        }
        out.push(Output::Recognition(Recognition {
            capture_ns,
            frames: self.recognizer.frames(),
            ids: self.recognizer.ids().to_vec(),
            posterior: self.recognizer.posterior().to_vec(),
            log_likelihoods: self.recognizer.log_likelihoods().to_vec(),
        }));
    }

    /// An end or a discard from the segmenter.
    fn on_segment_event(&mut self, event: SegmentEvent, out: &mut Vec<Output>) -> Result<()> {
        match event {
            SegmentEvent::Started {
                frame,
                capture_ns,
                trigger,
            } => {
                self.segment_start_object = self.teacher_object;
                self.recognizer.reset();
                out.push(Output::SegmentStarted {
                    frame,
                    capture_ns,
                    trigger,
                });
            }
            SegmentEvent::Ended(segment) => self.on_closed(segment, out)?,
            SegmentEvent::Discarded {
                start_frame,
                n_frames,
                reason,
            } => {
                self.segment_start_object = None;
                self.recognizer.reset();
                out.push(Output::SegmentDiscarded {
                    start_frame,
                    n_frames,
                    reason,
                });
            }
        }
        Ok(())
    }

    /// The box track of frames `start..start + n`: each frame's object, a frame without one
    /// taking the previous seen (or, before any, the first seen); `None` if the box was never
    /// seen or the frames are no longer buffered.
    fn track_of(&self, start: u64, n: usize) -> Option<Vec<TrackPoint>> {
        let from = usize::try_from(start.checked_sub(self.track_from)?).ok()?;
        if from + n > self.track.len() {
            return None;
        }
        let frames = self.track.range(from..from + n);
        let mut last = *frames.clone().flatten().next()?;
        Some(
            frames
                .map(|o| {
                    if let Some(o) = o {
                        last = *o;
                    }
                    [last[0], last[1], last[2], last[5]]
                })
                .collect(),
        )
    }

    fn on_closed(&mut self, segment: Segment, out: &mut Vec<Output>) -> Result<()> {
        let s_start = self.segment_start_object.take();
        let s_end = self.teacher_object;
        let track = self.track_of(segment.start_frame, segment.len());
        let (start_ns, end_ns, n_frames) = (segment.start_ns, segment.end_ns, segment.len());
        self.recognizer.reset();
        let seq = match segment.into_sequence() {
            Ok(seq) => seq,
            // Not expected (every frame was checked on arrival), but never an error after the
            // segmenter has moved on.
            Err(e) => {
                out.push(Output::SegmentNotLearned {
                    n_frames,
                    reason: e.to_string(),
                });
                return Ok(());
            }
        };
        if self.mode == Mode::Mimic {
            match self.model.classify(&seq) {
                Ok(best) => out.push(Output::SegmentClassified { n_frames, best }),
                Err(e) => out.push(Output::SegmentNotLearned {
                    n_frames,
                    reason: e.to_string(),
                }),
            }
            return Ok(());
        }
        let world = match (s_start, s_end) {
            (Some(s_start), Some(s_end)) => Some(WorldChange {
                s_start,
                s_end,
                start_ns,
                end_ns,
            }),
            _ => None,
        };
        match self.model.watch_tracked(seq, world.as_ref(), track) {
            Ok(w) => {
                out.push(Output::SegmentClosed(SegmentClosed {
                    action: w.assignment.action,
                    created: w.assignment.created,
                    n_frames,
                    start_ns,
                    end_ns,
                    s_start,
                    s_end,
                    best: w.assignment.best,
                }));
                out.extend(w.updates.into_iter().map(Output::ModelUpdated));
                // The database changed: rebuild the recogniser once, not per frame.
                self.recognizer = self.model.actions.recognizer()?;
                self.blocked_reported = false;
            }
            Err(e) => out.push(Output::SegmentNotLearned {
                n_frames,
                reason: e.to_string(),
            }),
        }
        Ok(())
    }

    fn on_robot(&mut self, o: RobotObservation, now_ns: u64, out: &mut Vec<Output>) -> Result<()> {
        self.robot = Some(o);
        if let Some(p) = self.pending
            && let Some(fin) = p.finished_ns
            && o.capture_ns >= fin.saturating_add(self.model.config.settle_ns)
        {
            let rec = self
                .model
                .record_attempt(&p.attempt, &o.object, o.capture_ns)?;
            self.pending = None;
            out.push(Output::ModelUpdated(ModelUpdate::RobotForward {
                action: p.attempt.action,
                n_robot: self
                    .model
                    .robot_samples(p.attempt.action, &p.attempt.s_start),
            }));
            out.push(Output::AttemptResult(AttemptResult {
                iteration: rec.iteration,
                action: p.attempt.action,
                goal: p.attempt.goal,
                success: rec.success,
                reached_target: rec.reached_target,
                s_start: p.attempt.s_start,
                s_end: o.object,
                forward_model_used: p.attempt.forward_source,
            }));
            let subgoal_reached =
                matches!(p.attempt.target, Target::Subgoal { .. }) && rec.reached_target;
            self.armed = match self.model.config.rearm {
                Rearm::Immediately => true,
                // A reached subgoal continues the plan from where the box now is.
                Rearm::OnReset => subgoal_reached,
            };
        }
        if self.mode == Mode::Imitate && self.armed && self.pending.is_none() {
            self.try_select(&o, now_ns, out)?;
        }
        Ok(())
    }

    fn blocked(&mut self, why: Blocked, out: &mut Vec<Output>) {
        if !self.blocked_reported {
            self.blocked_reported = true;
            out.push(Output::CannotSelect(why));
        }
    }

    /// §III-A: select, then request playback (§II-B).
    fn try_select(
        &mut self,
        o: &RobotObservation,
        now_ns: u64,
        out: &mut Vec<Output>,
    ) -> Result<()> {
        let Some(goal) = self.model.goal().map(|g| g.id()) else {
            self.blocked(Blocked::NoGoal, out);
            return Ok(());
        };
        if self.model.actions.is_empty() {
            self.blocked(Blocked::NoActions, out);
            return Ok(());
        }
        if self.model.goal_contains(goal, &o.object)? {
            self.armed = false;
            out.push(Output::AlreadyInGoal {
                goal,
                state: o.object,
            });
            return Ok(());
        }
        let decision = match self.model.select(&o.object) {
            Ok(d) => d,
            Err(Error::Selector(e)) => {
                self.blocked(
                    Blocked::Selector {
                        reason: e.to_string(),
                    },
                    out,
                );
                return Ok(());
            }
            Err(e) => return Err(e),
        };
        let action = decision.action;
        let plan = self.model.replay_plan(action)?;
        let forward_source = decision.score(action).and_then(|s| s.forward_source);
        let play_ns = (plan.total_s() * 1e9).round();
        // A plan's duration is finite and positive; saturate rather than wrap on absurd ones.
        let play_ns = if play_ns.is_finite() && play_ns < u64::MAX as f64 {
            play_ns as u64
        } else {
            u64::MAX
        };
        self.pending = Some(Pending {
            attempt: Attempt {
                action,
                goal,
                s_start: o.object,
                target: decision.target,
                forward_source,
                requested_ns: now_ns,
            },
            deadline_ns: now_ns
                .saturating_add(play_ns)
                .saturating_add(self.model.config.playback_timeout_ns),
            finished_ns: None,
        });
        self.armed = false;
        self.blocked_reported = false;
        let adapted = if self.adapt {
            self.model.adapt_plan(action, &o.object)?.map(Box::new)
        } else {
            None
        };
        out.push(Output::Decision(decision));
        out.push(Output::PlayRequest {
            action,
            plan,
            adapted,
        });
        Ok(())
    }

    fn on_event(&mut self, event: Event, now_ns: u64, out: &mut Vec<Output>) -> Result<()> {
        let ignored = |mode| Output::Ignored { event, mode };
        match event {
            Event::SegmentStart | Event::SegmentEnd => {
                self.expire(now_ns);
                if !matches!(self.mode, Mode::Watch | Mode::Mimic) {
                    out.push(ignored(self.mode));
                    return Ok(());
                }
                let e = if event == Event::SegmentStart {
                    self.segmenter.start(now_ns)
                } else {
                    self.segmenter.stop()
                };
                match e {
                    Some(e) => self.on_segment_event(e, out)?,
                    None => out.push(ignored(self.mode)),
                }
            }
            Event::CaptureGoal { object } => {
                let centre = object.or(self.teacher_object).ok_or(Error::NoGoalState)?;
                let (goal, update) = self.model.capture_goal(centre, now_ns)?;
                self.expire(now_ns);
                out.push(Output::GoalCaptured { goal, centre });
                out.push(Output::ModelUpdated(update));
                self.blocked_reported = false;
                if self.mode == Mode::Imitate {
                    self.armed = true;
                }
            }
            Event::SetMode(to) => {
                self.expire(now_ns);
                let from = self.mode;
                if to == from {
                    out.push(ignored(from));
                    return Ok(());
                }
                // Leaving watch or mimic closes an open demonstration as its stop key would:
                // nothing the teacher showed is lost (§IV-B).
                if let Some(e) = self.segmenter.stop() {
                    self.on_segment_event(e, out)?;
                }
                self.segmenter.reset_window();
                self.recognizer.reset();
                self.mode = to;
                if to == Mode::Imitate {
                    self.armed = true;
                    self.blocked_reported = false;
                }
                out.push(Output::ModeChanged { from, to });
            }
            Event::BoxReset => {
                self.expire(now_ns);
                self.model.reset_world();
                if let Some(p) = self.pending.take() {
                    out.push(Output::AttemptAbandoned {
                        action: p.attempt.action,
                        reason: AbandonReason::WorldReset,
                    });
                }
                self.armed = true;
                self.blocked_reported = false;
                out.push(Output::WorldReset {
                    episode: self.model.episode(),
                });
            }
            Event::PlaybackFinished => {
                self.expire(now_ns);
                match &mut self.pending {
                    Some(p) if p.finished_ns.is_none() => p.finished_ns = Some(now_ns),
                    _ => out.push(ignored(self.mode)),
                }
            }
        }
        Ok(())
    }
}
