//! The prior model P(a_t | s_t, s_G) (Eq. 3): the teacher's preference among actions in a
//! state for a goal, counted while watching and never changed by the robot's own attempts
//! (§IV-B: "the prior distribution does not change over time").

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use sparse_histogram::{CellKey, Discretizer};

use crate::goal::GoalKey;
use crate::{ActionId, Error, Result};

/// How many times each action was chosen in one context.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "Vec<(ActionId, u64)>", into = "Vec<(ActionId, u64)>")]
pub struct ActionCounts {
    total: u64,
    counts: BTreeMap<ActionId, u64>,
}

impl ActionCounts {
    /// Choices counted in this context (N).
    #[must_use]
    pub fn total(&self) -> u64 {
        self.total
    }

    /// Times `action` was chosen (n_a).
    #[inline]
    #[must_use]
    pub fn count(&self, action: ActionId) -> u64 {
        self.counts.get(&action).copied().unwrap_or(0)
    }

    /// (action, count) in ascending action order.
    pub fn iter(&self) -> impl Iterator<Item = (ActionId, u64)> + '_ {
        self.counts.iter().map(|(a, n)| (*a, *n))
    }

    fn add(&mut self, action: ActionId) {
        *self.counts.entry(action).or_insert(0) += 1;
        self.total += 1;
    }
}

impl From<ActionCounts> for Vec<(ActionId, u64)> {
    fn from(c: ActionCounts) -> Self {
        c.counts.into_iter().collect()
    }
}

impl TryFrom<Vec<(ActionId, u64)>> for ActionCounts {
    type Error = Error;

    fn try_from(v: Vec<(ActionId, u64)>) -> Result<Self> {
        let mut c = Self::default();
        for (a, n) in v {
            if n == 0 || c.counts.insert(a, n).is_some() {
                return Err(Error::Corrupt {
                    what: format!("prior count for action {a} is zero or repeated"),
                });
            }
            c.total = c.total.checked_add(n).ok_or_else(|| Error::Corrupt {
                what: "prior counts overflow".into(),
            })?;
        }
        Ok(c)
    }
}

/// Where a prior term's counts came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum PriorSource {
    /// Demonstrations from this state cell towards this goal.
    StateGoal,
    /// No demonstration from this state for this goal: demonstrations towards it from any state.
    AnyState,
    /// No demonstration towards this goal at all: 1/|A|.
    Uniform,
}

/// Counts of the teacher's action choices per (state cell, goal).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PriorRepr", into = "PriorRepr")]
pub struct PriorModel {
    grid: Discretizer,
    by_context: BTreeMap<(CellKey, GoalKey), ActionCounts>,
    /// Derived from `by_context` (not serialised): the back-off level.
    by_goal: BTreeMap<GoalKey, ActionCounts>,
}

impl PriorModel {
    /// An empty prior conditioning on `grid`'s cells (the forward model's condition grid).
    #[must_use]
    pub fn new(grid: Discretizer) -> Self {
        Self {
            grid,
            by_context: BTreeMap::new(),
            by_goal: BTreeMap::new(),
        }
    }

    /// The condition grid.
    #[must_use]
    pub fn grid(&self) -> &Discretizer {
        &self.grid
    }

    /// The teacher chose `action` in state `s` while pursuing `goal`. Returns `s`'s cell.
    ///
    /// # Errors
    /// Grid errors for `s`.
    pub fn observe(&mut self, action: ActionId, s: &[f64], goal: GoalKey) -> Result<CellKey> {
        let c = self.grid.cell(s)?;
        self.observe_cell(action, c, goal)?;
        Ok(c)
    }

    /// As [`observe`](Self::observe) with the cell given.
    ///
    /// # Errors
    /// [`sparse_histogram::Error::KeyDoesNotFit`] for a key of another grid.
    pub fn observe_cell(&mut self, action: ActionId, s: CellKey, goal: GoalKey) -> Result<()> {
        if !self.grid.layout().fits(s) {
            return Err(sparse_histogram::Error::KeyDoesNotFit { key: s.raw() }.into());
        }
        self.by_context.entry((s, goal)).or_default().add(action);
        self.by_goal.entry(goal).or_default().add(action);
        Ok(())
    }

    /// Counts for (s, goal), if any demonstration was seen there.
    #[must_use]
    pub fn counts(&self, s: CellKey, goal: GoalKey) -> Option<&ActionCounts> {
        self.by_context.get(&(s, goal))
    }

    /// Counts for `goal` from any state.
    #[must_use]
    pub fn counts_any_state(&self, goal: GoalKey) -> Option<&ActionCounts> {
        self.by_goal.get(&goal)
    }

    /// Every action that appears in some count, ascending.
    pub fn actions(&self) -> impl Iterator<Item = ActionId> + '_ {
        let mut all: Vec<ActionId> = self
            .by_goal
            .values()
            .flat_map(|c| c.counts.keys().copied())
            .collect();
        all.sort_unstable();
        all.dedup();
        all.into_iter()
    }

    /// The counts a prior term uses, and which level they come from.
    pub(crate) fn context(
        &self,
        s: CellKey,
        goal: GoalKey,
        backoff: bool,
    ) -> (PriorSource, Option<&ActionCounts>) {
        if let Some(c) = self.counts(s, goal) {
            return (PriorSource::StateGoal, Some(c));
        }
        if backoff && let Some(c) = self.counts_any_state(goal) {
            return (PriorSource::AnyState, Some(c));
        }
        (PriorSource::Uniform, None)
    }
}

/// P(a | context) = (n_a + β) / (N + β·k) over `k` known actions, given the action's count
/// `n_a` in `counts`, or 1/k without counts. May be 0 (β = 0 and n_a = 0); callers floor its log.
#[inline]
pub(crate) fn smoothed(counts: Option<&ActionCounts>, n_a: u64, beta: f64, k: usize) -> f64 {
    let k = k.max(1) as f64;
    match counts {
        Some(c) if c.total > 0 => (n_a as f64 + beta) / (c.total as f64 + beta * k),
        _ => 1.0 / k,
    }
}

#[derive(Serialize, Deserialize)]
struct PriorRepr {
    grid: Discretizer,
    contexts: Vec<(CellKey, GoalKey, ActionCounts)>,
}

impl From<PriorModel> for PriorRepr {
    fn from(p: PriorModel) -> Self {
        Self {
            grid: p.grid,
            contexts: p
                .by_context
                .into_iter()
                .map(|((s, g), c)| (s, g, c))
                .collect(),
        }
    }
}

impl TryFrom<PriorRepr> for PriorModel {
    type Error = Error;

    fn try_from(r: PriorRepr) -> Result<Self> {
        let mut p = Self::new(r.grid);
        for (s, g, c) in r.contexts {
            if !p.grid.layout().fits(s) {
                return Err(sparse_histogram::Error::KeyDoesNotFit { key: s.raw() }.into());
            }
            let by_goal = p.by_goal.entry(g).or_default();
            for (a, n) in c.iter() {
                *by_goal.counts.entry(a).or_insert(0) += n;
                by_goal.total += n;
            }
            if p.by_context.insert((s, g), c).is_some() {
                return Err(Error::Corrupt {
                    what: "prior context stored twice".into(),
                });
            }
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn prior() -> PriorModel {
        PriorModel::new(
            Discretizer::builder()
                .linear("X", 0.0, 1.0)
                .build()
                .unwrap(),
        )
    }

    #[test]
    fn smoothing_matches_hand_computation() {
        let mut p = prior();
        let g = GoalKey::Id(0);
        for _ in 0..3 {
            p.observe(ActionId(10), &[0.5], g).unwrap();
        }
        let s = p.observe(ActionId(20), &[0.5], g).unwrap();
        let (src, c) = p.context(s, g, true);
        assert_eq!(src, PriorSource::StateGoal);
        // (3 + 1) / (4 + 1·3) over three known actions.
        assert_relative_eq!(
            smoothed(c, c.map_or(0, |c| c.count(ActionId(10))), 1.0, 3),
            4.0 / 7.0
        );
        assert_relative_eq!(smoothed(c, 0, 1.0, 3), 1.0 / 7.0);
        assert_eq!(smoothed(c, 0, 0.0, 3), 0.0);
    }

    #[test]
    fn backoff_to_any_state_then_uniform() {
        let mut p = prior();
        let g = GoalKey::Id(0);
        p.observe(ActionId(10), &[0.5], g).unwrap();
        let elsewhere = p.grid().cell(&[7.0]).unwrap();
        assert_eq!(p.context(elsewhere, g, true).0, PriorSource::AnyState);
        assert_eq!(p.context(elsewhere, g, false).0, PriorSource::Uniform);
        assert_eq!(
            p.context(elsewhere, GoalKey::Id(1), true).0,
            PriorSource::Uniform
        );
        assert_relative_eq!(smoothed(None, 0, 1.0, 4), 0.25);
    }

    #[test]
    fn serde_rebuilds_the_backoff_level() {
        let mut p = prior();
        p.observe(ActionId(10), &[0.5], GoalKey::Id(0)).unwrap();
        p.observe(ActionId(11), &[1.5], GoalKey::Id(0)).unwrap();
        let s = p.grid().cell(&[3.0]).unwrap();
        p.observe(ActionId(11), &[3.0], GoalKey::Cell(s)).unwrap();
        let json = serde_json::to_string(&p).unwrap();
        let back: PriorModel = serde_json::from_str(&json).unwrap();
        assert_eq!(back, p);
        assert_eq!(serde_json::to_string(&back).unwrap(), json);
        assert_eq!(
            p.actions().collect::<Vec<_>>(),
            vec![ActionId(10), ActionId(11)]
        );
    }
}
