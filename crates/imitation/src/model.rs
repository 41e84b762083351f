//! The paper's four databases in one value (Fig. 1): Action (the gesture database), Prior,
//! Forward Model (P_h and P_r) and State sequence, with the configuration that produced them,
//! the captured goals, and the provenance the prior is built from.

use std::collections::BTreeSet;

use bayes_selector::sparse_histogram::CellKey;
use bayes_selector::{BayesSelector, Decision, ForwardSource, Goal, GoalKey, Target};
use hmm::{Assignment, GestureDatabase, ReplayPlan, Sequence};
use serde::{Deserialize, Serialize};
use vocabulary::ActionId;

use crate::adapt::{Adapted, adapt};
use crate::config::Config;
use crate::error::{Error, Result, check_finite};
use crate::offsets::{ActionOffsets, Body, TrackPoint, learn};
use crate::rng::SplitMix64;
use vocabulary::OBSERVATION_LEN;
use vocabulary::Selection;

/// An object state [X, Y, Z, θx, θy, θz, σx, σy, σz] (§II-C): O_h while watching, O_r while
/// imitating, both normalised so that the same numbers are the same state.
pub type State = [f64; OBSERVATION_LEN];

/// One watched demonstration's effect on the world: the object's state at the start and at
/// the end of the segment (§II-A: "the effects that motion had on objects in the world").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldChange {
    /// s_t, at the segment's start (O_h).
    pub s_start: State,
    /// s_{t+1}, at its end (O_h).
    pub s_end: State,
    /// Capture time of the segment's first frame.
    pub start_ns: u64,
    /// Capture time of its last frame.
    pub end_ns: u64,
}

/// A demonstration as remembered by the model: the evidence behind P_h, the prior and the
/// state sequence.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Demonstration {
    /// The world episode it happened in (a world reset starts a new one).
    pub episode: u32,
    /// The action the gesture database assigned it to.
    pub action: ActionId,
    /// Frames in its joint sequence.
    pub n_frames: usize,
    /// The object's states and the times.
    pub change: WorldChange,
}

/// A goal captured by the teacher (§IV-B: "the human also captures the desired goal state
/// using the motion capture system (by pressing a key)").
#[derive(Clone, Debug, PartialEq)]
pub struct CapturedGoal {
    id: u32,
    centre: State,
    captured_ns: u64,
    goal: Goal,
}

impl CapturedGoal {
    /// Its id (the prior's [`GoalKey::Id`]).
    #[must_use]
    pub fn id(&self) -> u32 {
        self.id
    }
    /// The teacher's object state at the key press (O_h, normalised).
    #[must_use]
    pub fn centre(&self) -> &State {
        &self.centre
    }
    /// When it was captured.
    #[must_use]
    pub fn captured_ns(&self) -> u64 {
        self.captured_ns
    }
    /// The region: the captured cell widened by the configured tolerance.
    #[must_use]
    pub fn goal(&self) -> &Goal {
        &self.goal
    }
}

/// A robot attempt in flight: what was chosen, from where, towards what.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    /// The action played.
    pub action: ActionId,
    /// The goal it aimed at.
    pub goal: u32,
    /// s_t (O_r) when it was chosen.
    pub s_start: State,
    /// The s_{t+1} aimed at: the goal, or a subgoal from the state-sequence model.
    pub target: Target,
    /// The forward model the decision used for it (§III-B).
    pub forward_source: Option<ForwardSource>,
    /// When the play request was issued.
    pub requested_ns: u64,
}

/// A finished robot attempt, measured (DESIGN.md "Success is measured, not declared").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AttemptRecord {
    /// 1-based count of attempts in this model.
    pub iteration: u32,
    /// What was attempted.
    pub attempt: Attempt,
    /// The observed end state (O_r).
    pub s_end: State,
    /// When it was observed.
    pub observed_ns: u64,
    /// Whether `s_end` lies in the goal region.
    pub success: bool,
    /// Whether `s_end` lies in the target (equal to `success` unless the target was a subgoal).
    pub reached_target: bool,
}

/// A change to a database, for logs and progress displays.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ModelUpdate {
    /// A new action (HMM) entered the gesture database.
    NewAction {
        /// Its id.
        action: ActionId,
    },
    /// An action's HMM was retrained on its sequences.
    Retrained {
        /// Its id.
        action: ActionId,
        /// Sequences it has been assigned so far.
        sequences: usize,
    },
    /// P_h learned a demonstration (§III-B).
    HumanForward {
        /// The action.
        action: ActionId,
        /// n_h(a, s_t) after the update.
        n_human: u64,
    },
    /// The state sequence P(s_{t+1} | s_t) learned a transition (Fig. 1).
    StateSequence {
        /// s_t's condition cell.
        from: CellKey,
        /// s_{t+1}'s condition cell.
        to: CellKey,
    },
    /// The prior P(a | s, s_G) counted demonstrations towards a goal.
    Prior {
        /// The goal.
        goal: u32,
        /// Demonstrations counted by this update.
        counted: usize,
    },
    /// P_r learned a robot attempt (§III-B).
    RobotForward {
        /// The action.
        action: ActionId,
        /// n_r(a, s_t) after the update.
        n_robot: u64,
    },
}

/// What learning one demonstration did.
#[derive(Clone, Debug, PartialEq)]
pub struct Watched {
    /// The gesture database's decision (§II-A).
    pub assignment: Assignment,
    /// Every database change, in order.
    pub updates: Vec<ModelUpdate>,
}

/// One action's line in a [`Summary`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionSummary {
    /// The action.
    pub action: ActionId,
    /// Sequences the gesture database assigned to it.
    pub sequences: usize,
    /// P_h samples over all states.
    pub n_human: u64,
    /// P_r samples over all states.
    pub n_robot: u64,
    /// Robot attempts.
    pub attempts: u32,
    /// Of which succeeded.
    pub successes: u32,
    /// The forward model its latest attempt's decision used.
    pub last_forward: Option<ForwardSource>,
}

/// What the model has learned, in one screen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Per action, ascending id.
    pub actions: Vec<ActionSummary>,
    /// Demonstrations with a world change.
    pub demonstrations: usize,
    /// Goals captured.
    pub goals: usize,
    /// Robot attempts.
    pub attempts: u32,
    /// Of which succeeded.
    pub successes: u32,
}

/// The paper's four model databases and what produced them (Fig. 1).
///
/// - **Action**: the gesture database of left-to-right HMMs (§II-A).
/// - **Forward Model**: P_h(s_{t+1} | a, s_t) from watching and P_r from the robot's own
///   attempts, with the §III-B sample-count switch.
/// - **Prior**: P(a | s_t, s_G), the teacher's choices towards a goal (Eq. 3).
/// - **State sequence**: P(s_{t+1} | s_t), for subgoals of multi-step goals.
///
/// Plus the [`Config`], the captured goals, the demonstrations and attempts (the evidence,
/// kept so the prior of a goal captured late counts every demonstration that reached it), the
/// world episode, and the state of the sampling generator. Everything is plain data with
/// ordered maps: identical histories serialise to identical bytes ([`Model::save`]).
///
/// **The prior of a goal.** Demonstrations usually come before the goal is captured (§IV-B:
/// "at the end of training, the human also captures the desired goal state"), so the prior
/// cannot be keyed by a goal at the time of watching. Instead, each goal's prior counts the
/// demonstrations that led to it: every demonstration that ended inside the goal region,
/// together with the demonstrations just before it in the same world episode that led there
/// (at most `max(1, max_plan_steps)` steps, stopping at the previous one that ended in the
/// goal). The count is the same whether the goal is captured before, between or after the
/// demonstrations, so switching modes costs nothing (§IV-B).
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub(crate) config: Config,
    pub(crate) actions: GestureDatabase,
    pub(crate) selector: BayesSelector,
    pub(crate) demonstrations: Vec<Demonstration>,
    pub(crate) goals: Vec<CapturedGoal>,
    pub(crate) active_goal: Option<u32>,
    pub(crate) episode: u32,
    pub(crate) attempts: Vec<AttemptRecord>,
    pub(crate) rng: SplitMix64,
    /// Hand offsets per action (the Action database's part of the first extension).
    pub(crate) offsets: Vec<ActionOffsets>,
    /// The box track of every sequence of every action, aligned with the gesture database's
    /// sequences (`None`: the box was not seen, or the file predates tracks).
    pub(crate) tracks: Vec<ActionTracks>,
    /// The robot the offsets are learned on (not persisted: it comes from the robot model).
    pub(crate) body: Option<Body>,
}

/// The box tracks of one action's sequences (see [`Model::watch_tracked`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ActionTracks {
    pub(crate) action: ActionId,
    pub(crate) tracks: Vec<Option<Vec<TrackPoint>>>,
}

impl Model {
    /// Empty databases with `config`.
    ///
    /// # Errors
    /// Only if `config` is inconsistent, which [`ConfigBuilder::build`](crate::ConfigBuilder::build)
    /// rules out.
    pub fn new(config: Config) -> Result<Self> {
        let actions = GestureDatabase::new(config.gesture_db)?;
        let selector = BayesSelector::new(
            config.selector,
            config.condition_grid.clone(),
            config.outcome_grid.clone(),
        )?;
        Ok(Self {
            rng: SplitMix64::new(config.seed),
            config,
            actions,
            selector,
            demonstrations: Vec::new(),
            goals: Vec::new(),
            active_goal: None,
            episode: 0,
            attempts: Vec::new(),
            offsets: Vec::new(),
            tracks: Vec::new(),
            body: None,
        })
    }

    /// The settings that produced the databases.
    #[must_use]
    pub fn config(&self) -> &Config {
        &self.config
    }
    /// The Action database (§II-A).
    #[must_use]
    pub fn actions(&self) -> &GestureDatabase {
        &self.actions
    }
    /// Forward Model, Prior and State sequence, with the selection logic (§III).
    #[must_use]
    pub fn selector(&self) -> &BayesSelector {
        &self.selector
    }
    /// Demonstrations that had a world change, in order.
    #[must_use]
    pub fn demonstrations(&self) -> &[Demonstration] {
        &self.demonstrations
    }
    /// Every goal captured, by id.
    #[must_use]
    pub fn goals(&self) -> &[CapturedGoal] {
        &self.goals
    }
    /// The goal imitation aims at (the latest captured).
    #[must_use]
    pub fn goal(&self) -> Option<&CapturedGoal> {
        self.active_goal.and_then(|g| self.goals.get(g as usize))
    }
    /// Robot attempts, in order.
    #[must_use]
    pub fn attempts(&self) -> &[AttemptRecord] {
        &self.attempts
    }
    /// The robot the hand offsets are learned on and plans adapted for.
    #[must_use]
    pub fn body(&self) -> Option<&Body> {
        self.body.as_ref()
    }
    /// Sets the robot body: from now on every watched demonstration with a box track updates
    /// its action's hand offsets ([`crate::ActionOffsets`]), and [`Model::adapt_plan`] can adapt.
    /// Offsets already learned (e.g. loaded) are kept.
    pub fn set_body(&mut self, body: Option<Body>) {
        self.body = body;
    }
    /// Every action's learned hand offsets, by action id.
    #[must_use]
    pub fn offsets(&self) -> &[ActionOffsets] {
        &self.offsets
    }
    /// One action's learned hand offsets, if any.
    #[must_use]
    pub fn action_offsets(&self, action: ActionId) -> Option<&ActionOffsets> {
        self.offsets.iter().find(|o| o.action == action)
    }
    /// The replay plan of `action` adapted to the box at `s_now` (O_r) — [`crate::adapt`].
    /// `None` when there is no body or the action has no offsets (nothing to adapt with).
    ///
    /// # Errors
    /// Unknown action; an inconsistent plan; IK refusing non-finite input.
    pub fn adapt_plan(&self, action: ActionId, s_now: &State) -> Result<Option<Adapted>> {
        let (Some(body), Some(offsets)) = (&self.body, self.action_offsets(action)) else {
            return Ok(None);
        };
        let plan = self.replay_plan(action)?;
        Ok(Some(adapt(body, offsets, &plan, &body.box_pose(s_now))?))
    }
    /// The current world episode (incremented by every world reset).
    #[must_use]
    pub fn episode(&self) -> u32 {
        self.episode
    }

    /// Checks that `s` is finite and lies on both grids, so that no later update can fail on
    /// it.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::StateOffGrid`] naming `input`.
    pub fn check_state(&self, input: &'static str, s: &State) -> Result<()> {
        check_finite(input, s)?;
        for (grid, g) in [
            ("condition", &self.config.condition_grid),
            ("outcome", &self.config.outcome_grid),
        ] {
            g.cell(s).map_err(|source| Error::StateOffGrid {
                input,
                grid,
                source,
            })?;
        }
        Ok(())
    }

    /// Classifies `seq` without learning (mimicry, §IV: "determining how variations in motion
    /// will be classified"): the best action and its per-frame score, `None` if novel.
    ///
    /// # Errors
    /// Gesture-database errors (e.g. wrong dimension).
    pub fn classify(&self, seq: &Sequence) -> Result<Option<(ActionId, f64)>> {
        Ok(self.actions.classify(seq)?)
    }

    /// Learns one watched demonstration (Fig. 1a): the joint sequence trains the gesture
    /// database (new action below ε, else the winner is retrained, §II-A); the world change,
    /// if the object was seen, updates P_h, the state sequence and the prior of every goal it
    /// led to.
    ///
    /// # Errors
    /// Bad states ([`Model::check_state`]) are refused before anything changes; gesture
    /// database errors (too short, wrong dimension, training failure) leave it unchanged.
    pub fn watch(&mut self, seq: Sequence, world: Option<&WorldChange>) -> Result<Watched> {
        self.watch_tracked(seq, world, None)
    }

    /// [`Model::watch`] with the box's track over the sequence's frames (one point per frame,
    /// in the learner's state coordinates): with a body set, the action's hand offsets are
    /// relearned from all its tracked sequences under the retrained HMM.
    ///
    /// # Errors
    /// As [`Model::watch`]; a track whose length is not the sequence's is refused first.
    pub fn watch_tracked(
        &mut self,
        seq: Sequence,
        world: Option<&WorldChange>,
        track: Option<Vec<TrackPoint>>,
    ) -> Result<Watched> {
        if let Some(t) = &track {
            if t.len() != seq.len() {
                return Err(Error::Inconsistent {
                    what: format!(
                        "a box track of {} points for a demonstration of {} frames",
                        t.len(),
                        seq.len()
                    ),
                });
            }
            for p in t {
                check_finite("box track", p)?;
            }
        }
        if seq.dim() != vocabulary::NUM_DOF {
            return Err(Error::DimensionMismatch {
                input: "demonstration",
                expected: vocabulary::NUM_DOF,
                got: seq.dim(),
            });
        }
        if let Some(w) = world {
            self.check_state("demonstration start state", &w.s_start)?;
            self.check_state("demonstration end state", &w.s_end)?;
        }
        let n_frames = seq.len();
        let assignment = self.actions.observe(seq)?;
        let a = assignment.action;
        self.learn_offsets(a, track)?;
        let mut updates = Vec::with_capacity(4);
        updates.push(if assignment.created {
            ModelUpdate::NewAction { action: a }
        } else {
            ModelUpdate::Retrained {
                action: a,
                sequences: self.actions.action(a).map_or(0, |x| x.assigned),
            }
        });
        self.selector.add_action(a);
        if let Some(w) = world {
            self.selector.observe_human(a, &w.s_start, &w.s_end)?;
            let from = self.config.condition_grid.cell(&w.s_start)?;
            let to = self.config.condition_grid.cell(&w.s_end)?;
            updates.push(ModelUpdate::HumanForward {
                action: a,
                n_human: self.selector.forward().samples(from, a).0,
            });
            self.selector.observe_transition(&w.s_start, &w.s_end)?;
            updates.push(ModelUpdate::StateSequence { from, to });
            self.demonstrations.push(Demonstration {
                episode: self.episode,
                action: a,
                n_frames,
                change: *w,
            });
            let end = self.demonstrations.len() - 1;
            for g in 0..self.goals.len() {
                if self.in_goal(g, &w.s_end) {
                    let counted = self.credit_chain(g, end)?;
                    updates.push(ModelUpdate::Prior {
                        goal: g as u32,
                        counted,
                    });
                }
            }
        }
        Ok(Watched {
            assignment,
            updates,
        })
    }

    /// Captures a goal at `centre` (O_h, §IV-B): the region is the cells within the configured
    /// tolerance, it becomes the goal imitation aims at, and its prior counts every
    /// demonstration so far that led to it. Returns the goal's id and the prior update.
    ///
    /// # Errors
    /// Bad states are refused before anything changes.
    pub fn capture_goal(&mut self, centre: State, captured_ns: u64) -> Result<(u32, ModelUpdate)> {
        self.check_state("goal state", &centre)?;
        let id = u32::try_from(self.goals.len()).map_err(|_| Error::Inconsistent {
            what: "more than 2^32 goals".into(),
        })?;
        let goal = self.build_goal(id, &centre)?;
        self.goals.push(CapturedGoal {
            id,
            centre,
            captured_ns,
            goal,
        });
        self.active_goal = Some(id);
        let g = id as usize;
        let mut counted = 0;
        for i in 0..self.demonstrations.len() {
            if self.in_goal(g, &self.demonstrations[i].change.s_end) {
                counted += self.credit_chain(g, i)?;
            }
        }
        Ok((id, ModelUpdate::Prior { goal: id, counted }))
    }

    fn build_goal(&self, id: u32, centre: &State) -> Result<Goal> {
        let bounds = self.config.goal_tolerance.bounds(centre);
        let region = self.config.outcome_grid.region_within(&bounds)?;
        Ok(Goal::new(GoalKey::Id(id), region))
    }

    /// Whether `s` lies in goal `goal`'s region.
    ///
    /// # Errors
    /// [`Error::UnknownGoal`], or a state off the outcome grid.
    pub fn goal_contains(&self, goal: u32, s: &State) -> Result<bool> {
        let g = self
            .goals
            .get(goal as usize)
            .ok_or(Error::UnknownGoal { goal })?;
        let cell = self
            .config
            .outcome_grid
            .cell(s)
            .map_err(|source| Error::StateOffGrid {
                input: "state",
                grid: "outcome",
                source,
            })?;
        Ok(g.goal.region().contains(cell))
    }

    fn in_goal(&self, g: usize, s: &State) -> bool {
        match (self.goals.get(g), self.config.outcome_grid.cell(s)) {
            (Some(goal), Ok(cell)) => goal.goal.region().contains(cell),
            _ => false,
        }
    }

    /// Counts in goal `g`'s prior the chain of demonstrations that ends with demonstration
    /// `end` (see the type's docs). Returns how many were counted.
    fn credit_chain(&mut self, g: usize, end: usize) -> Result<usize> {
        let cap = (self.config.selector.max_plan_steps() as usize).max(1);
        let episode = self.demonstrations[end].episode;
        let mut first = end;
        while first > 0 && end - first + 1 < cap {
            let prev = &self.demonstrations[first - 1];
            if prev.episode != episode || self.in_goal(g, &prev.change.s_end) {
                break;
            }
            first -= 1;
        }
        for i in first..=end {
            let d = self.demonstrations[i];
            self.selector
                .observe_prior(d.action, &d.change.s_start, GoalKey::Id(g as u32))?;
        }
        Ok(end - first + 1)
    }

    /// A new world episode: the box was reset (§IV-B footnote 4). Demonstrations before and
    /// after it are never chained into one path.
    pub fn reset_world(&mut self) {
        self.episode = self.episode.saturating_add(1);
    }

    /// The action to execute from `s_t` (O_r) towards the active goal (Eq. 3): MAP, or a draw
    /// from the posterior with the model's generator (which then advances).
    ///
    /// # Errors
    /// [`Error::NoGoal`], bad states, or the selector's errors (no action yet); the
    /// generator does not advance on error.
    pub fn select(&mut self, s_t: &State) -> Result<Decision> {
        self.check_state("current state", s_t)?;
        let goal = self.goal().ok_or(Error::NoGoal)?;
        match self.config.selection {
            Selection::Map => Ok(self.selector.select(s_t, goal.goal())?),
            Selection::Sample => {
                let mut rng = self.rng;
                let u = rng.next_f64();
                let d = self.selector.sample_with_uniform(s_t, goal.goal(), u)?;
                self.rng = rng;
                Ok(d)
            }
        }
    }

    /// The replay plan of `action` (§II-B: HMM state means in left-to-right order, with
    /// their dwell times) at the configured frame rate.
    ///
    /// # Errors
    /// [`Error::Hmm`] for an unknown action.
    pub fn replay_plan(&self, action: ActionId) -> Result<ReplayPlan> {
        Ok(self
            .actions
            .replay_plan(action, self.config.replay_rate_hz)?)
    }

    /// Records a finished robot attempt (§III-B): P_r learns the *observed* end state, and
    /// success is whether that state lies in the goal region.
    ///
    /// # Errors
    /// Bad states, unknown goal or action; nothing changes on error.
    pub fn record_attempt(
        &mut self,
        attempt: &Attempt,
        s_end: &State,
        observed_ns: u64,
    ) -> Result<AttemptRecord> {
        self.check_state("attempt start state", &attempt.s_start)?;
        self.check_state("attempt end state", s_end)?;
        let success = self.goal_contains(attempt.goal, s_end)?;
        if self.actions.action(attempt.action).is_err() {
            return Err(Error::UnknownAction {
                action: attempt.action,
            });
        }
        let reached_target = match attempt.target {
            Target::Subgoal { cell, .. } => self.config.condition_grid.cell(s_end)? == cell,
            Target::Goal { .. } => success,
        };
        self.selector
            .observe_robot(attempt.action, &attempt.s_start, s_end)?;
        let iteration = u32::try_from(self.attempts.len() + 1).unwrap_or(u32::MAX);
        let record = AttemptRecord {
            iteration,
            attempt: *attempt,
            s_end: *s_end,
            observed_ns,
            success,
            reached_target,
        };
        self.attempts.push(record);
        Ok(record)
    }

    /// n_r(a, s) after [`Model::record_attempt`], for the update notice.
    pub(crate) fn robot_samples(&self, action: ActionId, s: &State) -> u64 {
        self.config
            .condition_grid
            .cell(s)
            .map_or(0, |c| self.selector.forward().samples(c, action).1)
    }

    /// What has been learned: actions, samples per forward model, attempts and successes.
    #[must_use]
    pub fn summary(&self) -> Summary {
        let fwd = self.selector.forward();
        let actions = self
            .actions
            .actions()
            .iter()
            .map(|a| {
                let n_human = fwd
                    .human()
                    .iter()
                    .filter(|e| e.1 == a.id.0)
                    .map(|e| e.2.samples())
                    .sum();
                let n_robot = fwd
                    .robot()
                    .iter()
                    .filter(|e| e.1 == a.id.0)
                    .map(|e| e.2.samples())
                    .sum();
                let mut mine = self.attempts.iter().filter(|r| r.attempt.action == a.id);
                let attempts = mine.clone().count() as u32;
                let successes = mine.clone().filter(|r| r.success).count() as u32;
                ActionSummary {
                    action: a.id,
                    sequences: a.assigned,
                    n_human,
                    n_robot,
                    attempts,
                    successes,
                    last_forward: mine.next_back().and_then(|r| r.attempt.forward_source),
                }
            })
            .collect();
        Summary {
            actions,
            demonstrations: self.demonstrations.len(),
            goals: self.goals.len(),
            attempts: self.attempts.len() as u32,
            successes: self.attempts.iter().filter(|r| r.success).count() as u32,
        }
    }

    /// Checks the invariants between the databases (run on every load).
    /// Records `track` for the sequence just assigned to `a` (aligned with the gesture
    /// database's sequences, which a cap may have shortened from the front) and, with a body,
    /// relearns the action's offsets.
    fn learn_offsets(&mut self, a: ActionId, track: Option<Vec<TrackPoint>>) -> Result<()> {
        let action = self.actions.action(a)?;
        let n = action.sequences.len();
        let k = match self.tracks.iter().position(|t| t.action == a) {
            Some(k) => k,
            None => {
                self.tracks.push(ActionTracks {
                    action: a,
                    tracks: Vec::new(),
                });
                self.tracks.len() - 1
            }
        };
        let tracks = &mut self.tracks[k].tracks;
        tracks.push(track);
        if tracks.len() > n {
            tracks.drain(..tracks.len() - n);
        }
        while tracks.len() < n {
            tracks.insert(0, None);
        }
        let Some(body) = &self.body else {
            return Ok(());
        };
        let learned = learn(body, a, &action.hmm, &action.sequences, tracks)?;
        self.offsets.retain(|o| o.action != a);
        if let Some(o) = learned {
            let at = self.offsets.partition_point(|o| o.action < a);
            self.offsets.insert(at, o);
        }
        Ok(())
    }

    fn validate(&self) -> Result<()> {
        let bad = |what: String| Err(Error::Inconsistent { what });
        if self.actions.config() != &self.config.gesture_db {
            return bad("the gesture database's settings differ from the config".into());
        }
        if self.selector.config() != &self.config.selector {
            return bad("the selector's settings differ from the config".into());
        }
        if self.selector.condition_grid() != &self.config.condition_grid
            || self.selector.outcome_grid() != &self.config.outcome_grid
        {
            return bad("the selector's grids differ from the config".into());
        }
        let ids: BTreeSet<ActionId> = self.actions.actions().iter().map(|a| a.id).collect();
        if ids.len() != self.actions.len() {
            return bad("the gesture database repeats an action id".into());
        }
        if let Some(a) = self.selector.actions().find(|a| !ids.contains(a)) {
            return bad(format!(
                "the selector knows action {a}, the gesture database does not"
            ));
        }
        for (i, d) in self.demonstrations.iter().enumerate() {
            if !ids.contains(&d.action) {
                return bad(format!(
                    "demonstration {i} names unknown action {}",
                    d.action
                ));
            }
            if d.episode > self.episode {
                return bad(format!(
                    "demonstration {i} is in episode {} after the current {}",
                    d.episode, self.episode
                ));
            }
            self.check_state("demonstration start state", &d.change.s_start)?;
            self.check_state("demonstration end state", &d.change.s_end)?;
        }
        for o in &self.offsets {
            let Ok(action) = self.actions.action(o.action) else {
                return bad(format!("hand offsets name unknown action {}", o.action));
            };
            if o.states.len() != action.hmm.n_states() {
                return bad(format!(
                    "action {}: hand offsets for {} states, the HMM has {}",
                    o.action,
                    o.states.len(),
                    action.hmm.n_states()
                ));
            }
        }
        for t in &self.tracks {
            let Ok(action) = self.actions.action(t.action) else {
                return bad(format!("box tracks name unknown action {}", t.action));
            };
            if t.tracks.len() > action.sequences.len() {
                return bad(format!(
                    "action {}: {} box tracks for {} sequences",
                    t.action,
                    t.tracks.len(),
                    action.sequences.len()
                ));
            }
            for (i, (tr, seq)) in t
                .tracks
                .iter()
                .rev()
                .zip(action.sequences.iter().rev())
                .enumerate()
            {
                if let Some(tr) = tr
                    && tr.len() != seq.len()
                {
                    return bad(format!(
                        "action {}: the box track of its sequence {} has {} points for {} frames",
                        t.action,
                        action.sequences.len() - 1 - i,
                        tr.len(),
                        seq.len()
                    ));
                }
            }
        }
        for (i, g) in self.goals.iter().enumerate() {
            if g.id as usize != i {
                return bad(format!("goal {i} has id {}", g.id));
            }
        }
        if let Some(g) = self.active_goal
            && g as usize >= self.goals.len()
        {
            return bad(format!("active goal {g} does not exist"));
        }
        for (i, r) in self.attempts.iter().enumerate() {
            if !ids.contains(&r.attempt.action) {
                return bad(format!(
                    "attempt {i} names unknown action {}",
                    r.attempt.action
                ));
            }
            if r.attempt.goal as usize >= self.goals.len() {
                return bad(format!("attempt {i} names unknown goal {}", r.attempt.goal));
            }
            if r.iteration as usize != i + 1 {
                return bad(format!("attempt {i} has iteration {}", r.iteration));
            }
        }
        Ok(())
    }
}

/// A goal as stored: the region is derived from the centre and the config on load.
#[derive(Serialize, Deserialize)]
struct GoalRecord {
    id: u32,
    centre: State,
    captured_ns: u64,
}

/// The serialised form, borrowed for writing (no copy of the databases on save).
#[derive(Serialize)]
struct ModelReprRef<'a> {
    config: &'a Config,
    actions: &'a GestureDatabase,
    selector: &'a BayesSelector,
    demonstrations: &'a [Demonstration],
    goals: Vec<GoalRecord>,
    active_goal: Option<u32>,
    episode: u32,
    attempts: &'a [AttemptRecord],
    rng: SplitMix64,
    offsets: &'a [ActionOffsets],
    tracks: &'a [ActionTracks],
}

/// The serialised form, owned for reading.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelRepr {
    config: Config,
    actions: GestureDatabase,
    selector: BayesSelector,
    demonstrations: Vec<Demonstration>,
    goals: Vec<GoalRecord>,
    active_goal: Option<u32>,
    episode: u32,
    attempts: Vec<AttemptRecord>,
    rng: SplitMix64,
    /// Absent in format v1 (nothing is adapted).
    #[serde(default)]
    offsets: Vec<ActionOffsets>,
    /// Absent in format v1.
    #[serde(default)]
    tracks: Vec<ActionTracks>,
}

impl Serialize for Model {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        ModelReprRef {
            config: &self.config,
            actions: &self.actions,
            selector: &self.selector,
            demonstrations: &self.demonstrations,
            goals: self
                .goals
                .iter()
                .map(|g| GoalRecord {
                    id: g.id,
                    centre: g.centre,
                    captured_ns: g.captured_ns,
                })
                .collect(),
            active_goal: self.active_goal,
            episode: self.episode,
            attempts: &self.attempts,
            rng: self.rng,
            offsets: &self.offsets,
            tracks: &self.tracks,
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for Model {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let r = ModelRepr::deserialize(d)?;
        Model::try_from(r).map_err(serde::de::Error::custom)
    }
}

impl TryFrom<ModelRepr> for Model {
    type Error = Error;
    fn try_from(r: ModelRepr) -> Result<Self> {
        // Re-run the gesture database's config checks (its serde form does not).
        GestureDatabase::new(*r.actions.config())?;
        let mut m = Model {
            config: r.config,
            actions: r.actions,
            selector: r.selector,
            demonstrations: r.demonstrations,
            goals: Vec::with_capacity(r.goals.len()),
            active_goal: r.active_goal,
            episode: r.episode,
            attempts: r.attempts,
            rng: r.rng,
            offsets: r.offsets,
            tracks: r.tracks,
            body: None,
        };
        for g in r.goals {
            m.check_state("goal state", &g.centre)?;
            let goal = m.build_goal(g.id, &g.centre)?;
            m.goals.push(CapturedGoal {
                id: g.id,
                centre: g.centre,
                captured_ns: g.captured_ns,
                goal,
            });
        }
        m.validate()?;
        Ok(m)
    }
}
