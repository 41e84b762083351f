//! Bayesian action selection (§III-A): score(a) = ln P(s_{t+1} | a, s_t) + ln P(a | s_t, s_G)
//! (Eq. 3), the MAP action, or a posterior sample ("probability matching", §V-B), with the
//! per-action breakdown behind the paper's Fig. 4b.

use std::collections::BTreeSet;
use std::iter::Peekable;

use rand::Rng;
use serde::{Deserialize, Serialize};
use sparse_histogram::{BlurredRegion, CellKey, Conditional, Discretizer, Region};

use crate::config::{SelectorConfig, UnseenPolicy};
use crate::forward_model::{ForwardModel, ForwardSource, pick};
use crate::goal::{Goal, GoalKey};
use crate::prior::{PriorModel, PriorSource, smoothed};
use crate::state_sequence::{StateSequenceModel, Target};
use crate::{ActionId, Error, Result};

/// How the chosen action was picked.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Mode {
    /// The maximum a-posteriori action (ties: lowest action id).
    Map,
    /// Drawn from the posterior with this uniform in [0, 1).
    Sampled {
        /// The uniform that picked the action (inverse CDF over ascending action ids).
        u: f64,
    },
}

impl Mode {
    /// Which kind of selection this was (without the uniform of a draw).
    #[must_use]
    pub const fn selection(self) -> vocabulary::Selection {
        match self {
            Mode::Map => vocabulary::Selection::Map,
            Mode::Sampled { .. } => vocabulary::Selection::Sample,
        }
    }
}

/// One action's terms in a decision (the bars of Fig. 4b).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionScore {
    /// The action.
    pub action: ActionId,
    /// ln P(a | s_t, s_G), floored at `log_floor`.
    pub log_prior: f64,
    /// Which counts the prior used.
    pub prior_source: PriorSource,
    /// n_a in the prior context used (0 for [`PriorSource::Uniform`]).
    pub prior_count: u64,
    /// N, all choices in the prior context used.
    pub prior_total: u64,
    /// ln P(s_{t+1} ∈ target | a, s_t), smoothed and floored.
    pub log_forward: f64,
    /// P_h or P_r by the §III-B rule; `None` when neither has a sample and the
    /// [`UnseenPolicy`] supplied the term.
    pub forward_source: Option<ForwardSource>,
    /// n_h(a, s_t).
    pub n_human: u64,
    /// n_r(a, s_t).
    pub n_robot: u64,
    /// Weight the used forward histogram puts on the target (after the tolerance kernel).
    pub target_mass: f64,
    /// Total weight of the used forward histogram.
    pub total_weight: f64,
    /// Whether a term was raised to `log_floor`.
    pub floored: bool,
    /// `log_prior + log_forward` (Eq. 3, up to the normaliser).
    pub score: f64,
    /// P(a | s_t, s_{t+1}, s_G) normalised over the eligible actions (Eq. 1).
    pub posterior: f64,
}

/// The outcome of one selection with everything that produced it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// The action to execute.
    pub action: ActionId,
    /// The MAP action (equal to `action` in [`Mode::Map`]).
    pub map_action: ActionId,
    /// How `action` was picked.
    pub mode: Mode,
    /// s_t's cell on the condition grid.
    pub condition: CellKey,
    /// The s_{t+1} aimed at: the goal itself, or a subgoal from the state-sequence model.
    pub target: Target,
    /// Every eligible action, ascending by id.
    pub scores: Vec<ActionScore>,
    /// Actions left out by [`UnseenPolicy::Skip`], ascending.
    pub skipped: Vec<ActionId>,
}

impl Decision {
    /// The breakdown of `action`, if it was eligible.
    #[must_use]
    pub fn score(&self, action: ActionId) -> Option<&ActionScore> {
        self.scores
            .binary_search_by_key(&action, |s| s.action)
            .ok()
            .map(|i| &self.scores[i])
    }
}

/// The three learned databases the selection needs — forward model (P_h, P_r), prior and
/// state sequence — plus the set of known actions and the settings. Plain data: every method
/// is a pure function of it and its arguments, and it serialises byte-identically for
/// identical histories.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SelectorRepr", into = "SelectorRepr")]
pub struct BayesSelector {
    config: SelectorConfig,
    actions: BTreeSet<ActionId>,
    forward: ForwardModel,
    prior: PriorModel,
    sequence: StateSequenceModel,
}

impl BayesSelector {
    /// Empty databases: conditions (s_t, the prior's state and the state sequence) on
    /// `condition`'s cells, outcomes (s_{t+1}, goals) on `outcome`'s, which may be finer.
    ///
    /// # Errors
    /// [`Error::GridMismatch`] if the grids have different dimensions.
    pub fn new(
        config: SelectorConfig,
        condition: Discretizer,
        outcome: Discretizer,
    ) -> Result<Self> {
        Self::from_parts(
            config,
            ForwardModel::new(condition.clone(), outcome.clone()),
            PriorModel::new(condition.clone()),
            StateSequenceModel::new(condition.clone(), outcome.clone())?,
            [],
        )
    }

    /// Assemble from separately stored databases; every action found in them is known.
    ///
    /// # Errors
    /// [`Error::GridMismatch`], or [`Error::Corrupt`] if the databases use different
    /// condition grids.
    pub fn from_parts(
        config: SelectorConfig,
        forward: ForwardModel,
        prior: PriorModel,
        sequence: StateSequenceModel,
        actions: impl IntoIterator<Item = ActionId>,
    ) -> Result<Self> {
        let (c, o) = (forward.condition_grid(), forward.outcome_grid());
        if c.dims() != o.dims() {
            return Err(Error::GridMismatch {
                condition: c.dims(),
                outcome: o.dims(),
            });
        }
        if prior.grid() != c || sequence.grid() != c || sequence.outcome_grid() != o {
            return Err(Error::Corrupt {
                what: "prior, state sequence and forward model use different grids".into(),
            });
        }
        let mut actions: BTreeSet<ActionId> = actions.into_iter().collect();
        actions.extend(forward.human().iter().map(|e| ActionId(e.1)));
        actions.extend(forward.robot().iter().map(|e| ActionId(e.1)));
        actions.extend(prior.actions());
        Ok(Self {
            config,
            actions,
            forward,
            prior,
            sequence,
        })
    }

    /// The settings.
    #[must_use]
    pub fn config(&self) -> &SelectorConfig {
        &self.config
    }

    /// Replace the settings (the databases are kept).
    pub fn set_config(&mut self, config: SelectorConfig) {
        self.config = config;
    }

    /// P_h and P_r.
    #[must_use]
    pub fn forward(&self) -> &ForwardModel {
        &self.forward
    }

    /// The prior model.
    #[must_use]
    pub fn prior(&self) -> &PriorModel {
        &self.prior
    }

    /// The state-sequence model.
    #[must_use]
    pub fn sequence(&self) -> &StateSequenceModel {
        &self.sequence
    }

    /// The condition grid (s_t).
    #[must_use]
    pub fn condition_grid(&self) -> &Discretizer {
        self.forward.condition_grid()
    }

    /// The outcome grid (s_{t+1}, goals).
    #[must_use]
    pub fn outcome_grid(&self) -> &Discretizer {
        self.forward.outcome_grid()
    }

    /// Known actions, ascending.
    pub fn actions(&self) -> impl ExactSizeIterator<Item = ActionId> + '_ {
        self.actions.iter().copied()
    }

    /// Make `action` selectable (e.g. a new HMM in the gesture database). Returns whether it
    /// was new. Actions seen by [`observe_human`](Self::observe_human) or
    /// [`observe_prior`](Self::observe_prior) are added automatically.
    pub fn add_action(&mut self, action: ActionId) -> bool {
        self.actions.insert(action)
    }

    /// A watched demonstration updates P_h (§III-B). Registers `action`.
    ///
    /// # Errors
    /// Grid errors (dimensions, NaN, range); nothing changes on error.
    pub fn observe_human(
        &mut self,
        action: ActionId,
        s_start: &[f64],
        s_end: &[f64],
    ) -> Result<()> {
        self.forward.observe_human(action, s_start, s_end)?;
        self.actions.insert(action);
        Ok(())
    }

    /// A robot attempt updates P_r with the observed end state (§III-B).
    ///
    /// # Errors
    /// [`Error::UnknownAction`] for an action the selector was never told about (the robot only
    /// executes known actions), or grid errors; nothing changes on error.
    pub fn observe_robot(
        &mut self,
        action: ActionId,
        s_start: &[f64],
        s_end: &[f64],
    ) -> Result<()> {
        if !self.actions.contains(&action) {
            return Err(Error::UnknownAction { action });
        }
        self.forward.observe_robot(action, s_start, s_end)
    }

    /// The teacher chose `action` in state `s` towards `goal`: updates the prior. Registers `action`.
    ///
    /// # Errors
    /// Grid errors for `s`.
    pub fn observe_prior(&mut self, action: ActionId, s: &[f64], goal: GoalKey) -> Result<()> {
        self.prior.observe(action, s, goal)?;
        self.actions.insert(action);
        Ok(())
    }

    /// The object went from `s` to `s_next` in a demonstration: updates the state sequence.
    ///
    /// # Errors
    /// Grid errors for either state.
    pub fn observe_transition(&mut self, s: &[f64], s_next: &[f64]) -> Result<()> {
        self.sequence.observe(s, s_next)?;
        Ok(())
    }

    /// One watched demonstration step, as in Fig. 1a: P_h, the prior and the state sequence.
    ///
    /// # Errors
    /// Grid errors; the states are checked before anything changes.
    pub fn observe_demonstration(
        &mut self,
        action: ActionId,
        s_start: &[f64],
        s_end: &[f64],
        goal: GoalKey,
    ) -> Result<()> {
        // Discretise everything first so that a bad state leaves all three databases untouched.
        self.condition_grid().cell(s_start)?;
        self.condition_grid().cell(s_end)?;
        self.outcome_grid().cell(s_end)?;
        self.observe_human(action, s_start, s_end)?;
        self.observe_prior(action, s_start, goal)?;
        self.observe_transition(s_start, s_end)
    }

    /// The MAP action for reaching `goal` from `s_t`, with its breakdown.
    ///
    /// # Errors
    /// Grid errors for `s_t`, [`Error::GoalGridMismatch`], [`Error::NoActions`] or
    /// [`Error::NoEligibleAction`].
    pub fn select(&self, s_t: &[f64], goal: &Goal) -> Result<Decision> {
        self.decide(s_t, goal, Mode::Map)
    }

    /// An action drawn from the posterior (probability matching, §V-B) with `rng`
    /// (seed it, e.g. `rand_chacha::ChaCha8Rng`, for replayable runs). One `f64` is drawn.
    ///
    /// # Errors
    /// As [`select`](Self::select).
    pub fn sample<R: Rng + ?Sized>(
        &self,
        s_t: &[f64],
        goal: &Goal,
        rng: &mut R,
    ) -> Result<Decision> {
        let u: f64 = rng.random();
        self.sample_with_uniform(s_t, goal, u)
    }

    /// An action drawn from the posterior by inverse CDF of `u` over ascending action ids.
    ///
    /// # Errors
    /// [`Error::InvalidUniform`] unless `0 ≤ u < 1`, else as [`select`](Self::select).
    pub fn sample_with_uniform(&self, s_t: &[f64], goal: &Goal, u: f64) -> Result<Decision> {
        if !(0.0..1.0).contains(&u) {
            return Err(Error::InvalidUniform { u });
        }
        self.decide(s_t, goal, Mode::Sampled { u })
    }

    fn check_goal(&self, goal: &Goal) -> Result<()> {
        let grid = self.outcome_grid().layout();
        let mismatch = Error::GoalGridMismatch {
            goal_dims: goal.region().layout().dims(),
            grid_dims: grid.dims(),
        };
        if goal.region().layout() != grid {
            return Err(mismatch);
        }
        if goal.tolerance().is_some_and(|k| k.dims() != grid.dims()) {
            return Err(mismatch);
        }
        Ok(())
    }

    /// The outcome cells covering condition cell `cell`.
    fn subgoal_region(&self, cell: CellKey) -> Result<Region> {
        let c = self.condition_grid();
        let bounds: Vec<Option<(f64, f64)>> = (0..c.dims())
            .map(|d| {
                c.bin_edges(cell, d).map(|(lo, hi)| {
                    // Half-open [lo, hi): stop just short of the next condition bin's edge.
                    (lo, hi - 1e-9 * (hi - lo))
                })
            })
            .collect();
        Ok(self.outcome_grid().region_within(&bounds)?)
    }

    fn decide(&self, s_t: &[f64], goal: &Goal, mode: Mode) -> Result<Decision> {
        self.check_goal(goal)?;
        if self.actions.is_empty() {
            return Err(Error::NoActions);
        }
        let cfg = &self.config;
        let s = self.condition_grid().cell(s_t)?;
        let target = if self.sequence.is_empty() {
            Target::Goal {
                reason: if cfg.max_plan_steps == 0 {
                    crate::Collapse::OneStepTask
                } else {
                    crate::Collapse::NoKnownPath
                },
            }
        } else {
            self.sequence
                .propose(s, goal, cfg.max_plan_steps, cfg.max_plan_nodes)?
        };
        let subgoal;
        let (region, blurred): (&Region, Option<&BlurredRegion>) = match target {
            Target::Goal { .. } => (goal.region(), goal.blurred()),
            Target::Subgoal { cell, .. } => {
                subgoal = self.subgoal_region(cell)?;
                (&subgoal, None)
            }
        };
        let (prior_source, prior_counts) = self.prior.context(s, goal.key(), cfg.prior_backoff);
        let k = self.actions.len();
        let mut human = self.forward.human().actions_at(s).peekable();
        let mut robot = self.forward.robot().actions_at(s).peekable();
        // The prior counts are sorted by action too: walk them alongside instead of a lookup
        // per action.
        let mut prior_iter = prior_counts.into_iter().flat_map(|c| c.iter()).peekable();
        let mut scores = Vec::with_capacity(k);
        let mut skipped = Vec::new();
        for &a in &self.actions {
            let h = entry_for(&mut human, a);
            let r = entry_for(&mut robot, a);
            let n_human = h.map_or(0, Conditional::samples);
            let n_robot = r.map_or(0, Conditional::samples);
            let (log_forward, forward_source, target_mass, total_weight, f_floor) = match pick(h, r)
            {
                Some((src, e)) => {
                    let hist = e.histogram();
                    let m = match blurred {
                        Some(b) => hist.mass_in_blurred_region(b)?,
                        None => hist.mass_in(region)?,
                    };
                    let w = hist.total();
                    // Beta(α·p₀, α·(1−p₀)) smoothing of the Bernoulli "reaches the target":
                    // finite even for an action that always failed (Fig. 4: the one-hand lift
                    // keeps a finite, low log-likelihood after iteration 14).
                    let p = ((m + cfg.forward_pseudo_count * cfg.forward_base_rate)
                        / (w + cfg.forward_pseudo_count))
                        .min(1.0);
                    let (l, fl) = floored_ln(p, cfg.log_floor);
                    (l, Some(src), m, w, fl)
                }
                None => match cfg.unseen {
                    UnseenPolicy::Skip => {
                        skipped.push(a);
                        continue;
                    }
                    UnseenPolicy::Smoothed => {
                        let (l, fl) = floored_ln(cfg.forward_base_rate, cfg.log_floor);
                        (l, None, 0.0, 0.0, fl)
                    }
                    UnseenPolicy::LogProb(v) => (v, None, 0.0, 0.0, false),
                },
            };
            while prior_iter.next_if(|(b, _)| *b < a).is_some() {}
            let n_a = prior_iter.next_if(|(b, _)| *b == a).map_or(0, |(_, n)| n);
            let (log_prior, p_floor) = floored_ln(
                smoothed(prior_counts, n_a, cfg.prior_pseudo_count, k),
                cfg.log_floor,
            );
            scores.push(ActionScore {
                action: a,
                log_prior,
                prior_source,
                prior_count: n_a,
                prior_total: prior_counts.map_or(0, |c| c.total()),
                log_forward,
                forward_source,
                n_human,
                n_robot,
                target_mass,
                total_weight,
                floored: f_floor || p_floor,
                score: log_prior + log_forward,
                posterior: 0.0,
            });
        }
        if scores.is_empty() {
            return Err(Error::NoEligibleAction {
                skipped: skipped.len(),
            });
        }
        // Eq. 1's normaliser by log-sum-exp; every score is finite (floored), so this is too.
        let mut best = 0;
        for (i, sc) in scores.iter().enumerate() {
            if sc.score > scores[best].score {
                best = i;
            }
        }
        let max = scores[best].score;
        let mut z = 0.0;
        for sc in &mut scores {
            // One exp per action, kept for the normaliser below.
            sc.posterior = (sc.score - max).exp();
            z += sc.posterior;
        }
        for sc in &mut scores {
            sc.posterior /= z;
        }
        let map_action = scores[best].action;
        let action = match mode {
            Mode::Map => map_action,
            Mode::Sampled { u } => {
                let mut acc = 0.0;
                scores
                    .iter()
                    .find(|sc| {
                        acc += sc.posterior;
                        u < acc
                    })
                    .or(scores.last())
                    .map_or(map_action, |sc| sc.action)
            }
        };
        Ok(Decision {
            action,
            map_action,
            mode,
            condition: s,
            target,
            scores,
            skipped,
        })
    }
}

/// Advance a (action-ascending) table range to `a` and return its entry, if any.
#[inline]
fn entry_for<'a, I>(it: &mut Peekable<I>, a: ActionId) -> Option<&'a Conditional>
where
    I: Iterator<Item = (u32, &'a Conditional)>,
{
    while it.next_if(|(b, _)| *b < a.0).is_some() {}
    it.next_if(|(b, _)| *b == a.0).map(|(_, e)| e)
}

/// ln p raised to `floor` (also for p = 0), and whether it was raised.
#[inline]
fn floored_ln(p: f64, floor: f64) -> (f64, bool) {
    let l = if p > 0.0 { p.ln() } else { f64::NEG_INFINITY };
    if l < floor { (floor, true) } else { (l, false) }
}

#[derive(Serialize, Deserialize)]
struct SelectorRepr {
    config: SelectorConfig,
    actions: Vec<ActionId>,
    forward: ForwardModel,
    prior: PriorModel,
    sequence: StateSequenceModel,
}

impl From<BayesSelector> for SelectorRepr {
    fn from(s: BayesSelector) -> Self {
        Self {
            config: s.config,
            actions: s.actions.into_iter().collect(),
            forward: s.forward,
            prior: s.prior,
            sequence: s.sequence,
        }
    }
}

impl TryFrom<SelectorRepr> for BayesSelector {
    type Error = Error;

    fn try_from(r: SelectorRepr) -> Result<Self> {
        Self::from_parts(r.config, r.forward, r.prior, r.sequence, r.actions)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Collapse;
    use approx::assert_relative_eq;
    use sparse_histogram::Kernel;

    /// 1-D "height" grid: 10 cm bins; the goal is Z in [0.3, 0.4).
    fn setup(config: SelectorConfig) -> (BayesSelector, Goal) {
        let g = Discretizer::builder()
            .linear("Z", 0.0, 0.1)
            .build()
            .unwrap();
        let sel = BayesSelector::new(config, g.clone(), g.clone()).unwrap();
        let goal = Goal::new(
            GoalKey::Id(0),
            g.region_within(&[Some((0.31, 0.39))]).unwrap(),
        );
        (sel, goal)
    }

    const TABLE: [f64; 1] = [0.05];
    const LIFTED: [f64; 1] = [0.35];

    #[test]
    fn empty_and_bad_requests_are_typed_errors() {
        let (mut sel, goal) = setup(SelectorConfig::default());
        assert_eq!(sel.select(&TABLE, &goal), Err(Error::NoActions));
        assert_eq!(
            sel.observe_robot(ActionId(3), &TABLE, &LIFTED),
            Err(Error::UnknownAction {
                action: ActionId(3)
            })
        );
        sel.observe_human(ActionId(3), &TABLE, &LIFTED).unwrap();
        assert!(matches!(
            sel.select(&[f64::NAN], &goal),
            Err(Error::Histogram(sparse_histogram::Error::NotFinite {
                dim: 0,
                ..
            }))
        ));
        assert!(matches!(
            sel.select(&[0.0, 0.0], &goal),
            Err(Error::Histogram(
                sparse_histogram::Error::DimensionMismatch { .. }
            ))
        ));
        assert!(matches!(
            sel.observe_human(ActionId(3), &TABLE, &[f64::INFINITY]),
            Err(Error::Histogram(_))
        ));
        let other = Discretizer::builder()
            .linear("Z", 0.0, 0.5)
            .build()
            .unwrap();
        let foreign = Goal::new(GoalKey::Id(0), Region::everything(other.layout()));
        assert!(matches!(
            sel.select(&TABLE, &foreign),
            Err(Error::GoalGridMismatch { .. })
        ));
        assert_eq!(
            sel.sample_with_uniform(&TABLE, &goal, 1.0),
            Err(Error::InvalidUniform { u: 1.0 })
        );
        assert!(matches!(
            sel.sample_with_uniform(&TABLE, &goal, f64::NAN),
            Err(Error::InvalidUniform { .. })
        ));
    }

    #[test]
    fn unseen_policies_are_explicit() {
        let skip = SelectorConfig::builder()
            .unseen(UnseenPolicy::Skip)
            .build()
            .unwrap();
        let (mut sel, goal) = setup(skip);
        sel.add_action(ActionId(1));
        assert_eq!(
            sel.select(&TABLE, &goal),
            Err(Error::NoEligibleAction { skipped: 1 })
        );
        sel.observe_human(ActionId(2), &TABLE, &LIFTED).unwrap();
        let d = sel.select(&TABLE, &goal).unwrap();
        assert_eq!(d.skipped, vec![ActionId(1)]);
        assert_eq!(d.action, ActionId(2));

        let fixed = SelectorConfig::builder()
            .unseen(UnseenPolicy::LogProb(-5.0))
            .build()
            .unwrap();
        let (mut sel, goal) = setup(fixed);
        sel.add_action(ActionId(1));
        let d = sel.select(&TABLE, &goal).unwrap();
        let s = d.score(ActionId(1)).unwrap();
        assert_eq!(s.log_forward, -5.0);
        assert_eq!(s.forward_source, None);
        // No prior data: uniform over one action.
        assert_eq!(s.prior_source, PriorSource::Uniform);
        assert_eq!(s.log_prior, 0.0);

        let (mut sel, goal) = setup(SelectorConfig::default());
        sel.add_action(ActionId(1));
        let s = *sel
            .select(&TABLE, &goal)
            .unwrap()
            .score(ActionId(1))
            .unwrap();
        assert_relative_eq!(s.log_forward, 0.5f64.ln());
    }

    #[test]
    fn zero_pseudo_counts_floor_instead_of_minus_infinity() {
        let cfg = SelectorConfig::builder()
            .forward_pseudo_count(0.0)
            .prior_pseudo_count(0.0)
            .unseen(UnseenPolicy::Skip)
            .log_floor(-20.0)
            .build()
            .unwrap();
        let (mut sel, goal) = setup(cfg);
        sel.observe_demonstration(ActionId(1), &TABLE, &TABLE, GoalKey::Id(0))
            .unwrap();
        sel.observe_human(ActionId(2), &TABLE, &LIFTED).unwrap();
        let d = sel.select(&TABLE, &goal).unwrap();
        let s1 = d.score(ActionId(1)).unwrap();
        assert_eq!(s1.log_forward, -20.0);
        assert!(s1.floored);
        // Action 2 was never chosen in the prior context: n_a = 0, β = 0.
        let s2 = d.score(ActionId(2)).unwrap();
        assert_eq!(s2.log_prior, -20.0);
        assert!(d.scores.iter().all(|s| s.score.is_finite()));
        assert_eq!(
            d.action,
            ActionId(1),
            "both at -20; the lower id wins the tie"
        );
    }

    #[test]
    fn posterior_sums_to_one_and_sampling_follows_it() {
        let (mut sel, goal) = setup(SelectorConfig::default());
        sel.observe_demonstration(ActionId(1), &TABLE, &LIFTED, GoalKey::Id(0))
            .unwrap();
        sel.observe_demonstration(ActionId(2), &TABLE, &TABLE, GoalKey::Id(0))
            .unwrap();
        let d = sel.select(&TABLE, &goal).unwrap();
        let total: f64 = d.scores.iter().map(|s| s.posterior).sum();
        assert_relative_eq!(total, 1.0, epsilon = 1e-12);
        let p1 = d.score(ActionId(1)).unwrap().posterior;
        assert_eq!(
            sel.sample_with_uniform(&TABLE, &goal, 0.0).unwrap().action,
            ActionId(1)
        );
        assert_eq!(
            sel.sample_with_uniform(&TABLE, &goal, p1 * 0.999)
                .unwrap()
                .action,
            ActionId(1)
        );
        assert_eq!(
            sel.sample_with_uniform(&TABLE, &goal, p1 * 1.001 + 1e-9)
                .unwrap()
                .action,
            ActionId(2)
        );
        assert_eq!(
            sel.sample_with_uniform(&TABLE, &goal, 0.999_999)
                .unwrap()
                .map_action,
            ActionId(1)
        );
    }

    #[test]
    fn tolerance_kernel_counts_near_misses() {
        let (mut sel, goal) = setup(SelectorConfig::default());
        // Ends at Z = 0.25: one bin below the goal.
        sel.observe_human(ActionId(1), &TABLE, &[0.25]).unwrap();
        let plain = *sel
            .select(&TABLE, &goal)
            .unwrap()
            .score(ActionId(1))
            .unwrap();
        assert_eq!(plain.target_mass, 0.0);
        let tol = goal
            .clone()
            .with_tolerance(Kernel::uniform_box(&[1]).unwrap())
            .unwrap();
        let blurred = *sel
            .select(&TABLE, &tol)
            .unwrap()
            .score(ActionId(1))
            .unwrap();
        assert_relative_eq!(blurred.target_mass, 1.0 / 3.0, epsilon = 1e-12);
        assert!(blurred.log_forward > plain.log_forward);
    }

    #[test]
    fn multi_step_goal_aims_at_the_subgoal() {
        let (mut sel, goal) = setup(SelectorConfig::default());
        let mid = [0.15];
        // Two-step task: action 1 pushes the box to the table edge, action 2 lifts it from there.
        sel.observe_demonstration(ActionId(1), &TABLE, &mid, GoalKey::Id(0))
            .unwrap();
        sel.observe_demonstration(ActionId(2), &mid, &LIFTED, GoalKey::Id(0))
            .unwrap();
        let d = sel.select(&TABLE, &goal).unwrap();
        assert!(matches!(d.target, Target::Subgoal { steps: 2, .. }));
        assert_eq!(d.action, ActionId(1));
        assert_eq!(d.score(ActionId(1)).unwrap().target_mass, 1.0);
        let d2 = sel.select(&mid, &goal).unwrap();
        assert_eq!(
            d2.target,
            Target::Goal {
                reason: Collapse::NextStepReachesGoal
            }
        );
        assert_eq!(d2.action, ActionId(2));
    }

    #[test]
    fn serde_round_trip_is_byte_identical() {
        let (mut sel, goal) = setup(SelectorConfig::default());
        sel.observe_demonstration(ActionId(1), &TABLE, &LIFTED, GoalKey::Id(0))
            .unwrap();
        sel.observe_demonstration(ActionId(2), &TABLE, &TABLE, GoalKey::Id(0))
            .unwrap();
        sel.observe_robot(ActionId(2), &TABLE, &LIFTED).unwrap();
        sel.add_action(ActionId(9));
        let json = serde_json::to_string(&sel).unwrap();
        let back: BayesSelector = serde_json::from_str(&json).unwrap();
        assert_eq!(back, sel);
        assert_eq!(serde_json::to_string(&back).unwrap(), json);
        assert_eq!(
            back.select(&TABLE, &goal).unwrap(),
            sel.select(&TABLE, &goal).unwrap()
        );
    }
}
