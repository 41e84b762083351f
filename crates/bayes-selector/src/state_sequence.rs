//! The state-sequence model P(s_{t+1} | s_t) (Fig. 1, "State sequence" database): which state
//! the teacher moved the object to next, used to propose the next subgoal s_{t+1} on the way to
//! a final goal s_G. A one-step task collapses s_{t+1} onto s_G (§III-A, §IV-B).

use std::cmp::{Ordering, Reverse};
use std::collections::{BTreeMap, BTreeSet, BinaryHeap};

use serde::{Deserialize, Serialize};
use sparse_histogram::{CellKey, Discretizer};

use crate::goal::Goal;
use crate::{Error, Result};

/// Why s_{t+1} was collapsed onto the final goal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Collapse {
    /// Subgoal search is off (`max_plan_steps = 0`): the task is one step by configuration.
    OneStepTask,
    /// The current state already lies in the goal.
    AlreadyInGoal,
    /// The most probable known path reaches the goal in one step.
    NextStepReachesGoal,
    /// No known sequence of states leads to the goal within the search limits.
    NoKnownPath,
}

/// The s_{t+1} that action selection aims at.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Target {
    /// s_{t+1} = s_G.
    Goal {
        /// Why.
        reason: Collapse,
    },
    /// An intermediate state: the first step of the most probable known path to the goal.
    Subgoal {
        /// Its cell on the condition grid.
        cell: CellKey,
        /// Steps of that path to the goal (≥ 2).
        steps: u32,
        /// ln Π P(s_{k+1} | s_k) along the path.
        log_prob: f64,
    },
}

/// Successor counts of one state cell, sorted by cell, each with its centre's outcome cell
/// (derived, not serialised) so the goal test during the search is one region lookup.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "Vec<(CellKey, u64)>", into = "Vec<(CellKey, u64)>")]
struct Successors {
    total: u64,
    /// The outcome cell of the state's own centre (derived, not serialised).
    centre: Option<CellKey>,
    next: Vec<Successor>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Successor {
    cell: CellKey,
    count: u64,
    /// The outcome cell of this condition cell's centre (`None` if off the outcome grid).
    centre: Option<CellKey>,
}

impl From<Successors> for Vec<(CellKey, u64)> {
    fn from(s: Successors) -> Self {
        s.next.into_iter().map(|n| (n.cell, n.count)).collect()
    }
}

impl TryFrom<Vec<(CellKey, u64)>> for Successors {
    type Error = Error;

    fn try_from(v: Vec<(CellKey, u64)>) -> Result<Self> {
        let mut s = Self::default();
        for (c, n) in v {
            if n == 0 || s.next.last().is_some_and(|l| l.cell >= c) {
                return Err(Error::Corrupt {
                    what: "state-sequence counts must be > 0 and sorted by cell".into(),
                });
            }
            s.next.push(Successor {
                cell: c,
                count: n,
                centre: None,
            });
            // `centre` fields are filled in by the model, which knows the grids.
            s.total = s.total.checked_add(n).ok_or_else(|| Error::Corrupt {
                what: "state-sequence counts overflow".into(),
            })?;
        }
        Ok(s)
    }
}

/// Transition counts between condition-grid cells; goals are tested on the outcome grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SequenceRepr", into = "SequenceRepr")]
pub struct StateSequenceModel {
    grid: Discretizer,
    outcome: Discretizer,
    transitions: BTreeMap<CellKey, Successors>,
}

impl StateSequenceModel {
    /// An empty model over `grid` (the forward model's condition grid) whose subgoal search
    /// tests goals on `outcome` (the forward model's outcome grid).
    ///
    /// # Errors
    /// [`Error::GridMismatch`] if the grids have different dimensions.
    pub fn new(grid: Discretizer, outcome: Discretizer) -> Result<Self> {
        if outcome.dims() != grid.dims() {
            return Err(Error::GridMismatch {
                condition: grid.dims(),
                outcome: outcome.dims(),
            });
        }
        Ok(Self {
            grid,
            outcome,
            transitions: BTreeMap::new(),
        })
    }

    /// The grid of states.
    #[must_use]
    pub fn grid(&self) -> &Discretizer {
        &self.grid
    }

    /// The grid goals are tested on.
    #[must_use]
    pub fn outcome_grid(&self) -> &Discretizer {
        &self.outcome
    }

    /// The outcome cell of `c`'s centre.
    fn centre_cell(&self, c: CellKey, buf: &mut [f64]) -> Option<CellKey> {
        self.grid.centre_into(c, buf).ok()?;
        self.outcome.cell(buf).ok()
    }

    /// Whether no transition was recorded.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.transitions.is_empty()
    }

    /// The teacher moved the object from `s` to `s_next`. Returns both cells.
    ///
    /// # Errors
    /// Grid errors for either state.
    pub fn observe(&mut self, s: &[f64], s_next: &[f64]) -> Result<(CellKey, CellKey)> {
        let a = self.grid.cell(s)?;
        let b = self.grid.cell(s_next)?;
        let mut buf = vec![0.0; self.grid.dims()];
        let centre = self.centre_cell(b, &mut buf);
        let own = self.centre_cell(a, &mut buf);
        let e = self.transitions.entry(a).or_insert_with(|| Successors {
            centre: own,
            ..Successors::default()
        });
        match e.next.binary_search_by_key(&b, |n| n.cell) {
            Ok(i) => e.next[i].count += 1,
            Err(i) => e.next.insert(
                i,
                Successor {
                    cell: b,
                    count: 1,
                    centre,
                },
            ),
        }
        e.total += 1;
        Ok((a, b))
    }

    /// P(s_{t+1} = c | s_t = s) for every recorded successor c, in key order.
    pub fn successors(&self, s: CellKey) -> impl Iterator<Item = (CellKey, f64)> + '_ {
        self.transitions.get(&s).into_iter().flat_map(|e| {
            let t = e.total as f64;
            e.next.iter().map(move |n| (n.cell, n.count as f64 / t))
        })
    }

    /// The next subgoal from cell `s` towards `goal`: the first step of the most probable known
    /// path (max Π P(s_{k+1}|s_k), a uniform-cost search over −ln P) of at most `max_steps`
    /// steps, expanding at most `max_nodes` states beyond `s` (dead ends are free). Ties break
    /// on cell order, so the answer is deterministic. A goal contains a state cell when it
    /// contains the outcome cell of the state cell's centre.
    ///
    /// # Errors
    /// [`Error::GoalGridMismatch`] if `goal` is not on the outcome grid.
    pub fn propose(
        &self,
        s: CellKey,
        goal: &Goal,
        max_steps: u32,
        max_nodes: u32,
    ) -> Result<Target> {
        let region = goal.region();
        if region.layout() != self.outcome.layout() {
            return Err(Error::GoalGridMismatch {
                goal_dims: region.layout().dims(),
                grid_dims: self.outcome.dims(),
            });
        }
        if max_steps == 0 {
            return Ok(Target::Goal {
                reason: Collapse::OneStepTask,
            });
        }
        let Some(from) = self.transitions.get(&s) else {
            let mut buf = vec![0.0; self.grid.dims()];
            let reason = if self
                .centre_cell(s, &mut buf)
                .is_some_and(|o| region.contains(o))
            {
                Collapse::AlreadyInGoal
            } else {
                Collapse::NoKnownPath
            };
            return Ok(Target::Goal { reason });
        };
        if from.centre.is_some_and(|o| region.contains(o)) {
            return Ok(Target::Goal {
                reason: Collapse::AlreadyInGoal,
            });
        }
        // Shortcut for the common one-step case, exact: a path through a non-goal successor
        // s₁ is at most as probable as P(s₁ | s), so if some successor in the goal is at least
        // as probable as every successor that can be continued from, the search would pop it
        // first (ties go to fewer steps).
        let (mut best_goal, mut best_on) = (0u64, 0u64);
        for n in &from.next {
            if n.centre.is_some_and(|o| region.contains(o)) {
                best_goal = best_goal.max(n.count);
            } else if max_steps > 1 && n.cell != s && self.transitions.contains_key(&n.cell) {
                best_on = best_on.max(n.count);
            }
        }
        if best_goal > 0 && best_goal >= best_on {
            return Ok(Target::Goal {
                reason: Collapse::NextStepReachesGoal,
            });
        }
        let mut heap = BinaryHeap::new();
        let push = |heap: &mut BinaryHeap<_>,
                    from: CellKey,
                    cost: f64,
                    steps: u32,
                    first: Option<CellKey>| {
            if let Some(e) = self.transitions.get(&from) {
                let t = e.total as f64;
                for n in &e.next {
                    heap.push(Reverse(Node {
                        cost: cost - (n.count as f64 / t).ln(),
                        steps: steps + 1,
                        cell: n.cell,
                        first: first.unwrap_or(n.cell),
                        in_goal: n.centre.is_some_and(|o| region.contains(o)),
                    }));
                }
            }
        };
        push(&mut heap, s, 0.0, 0, None);
        let mut settled = BTreeSet::from([s]);
        let mut expanded = 0u32;
        while let Some(Reverse(n)) = heap.pop() {
            if !settled.insert(n.cell) {
                continue;
            }
            if n.in_goal {
                return Ok(if n.steps == 1 {
                    Target::Goal {
                        reason: Collapse::NextStepReachesGoal,
                    }
                } else {
                    Target::Subgoal {
                        cell: n.first,
                        steps: n.steps,
                        log_prob: -n.cost,
                    }
                });
            }
            // Only states with recorded successors count against the budget: dead ends are free.
            if n.steps < max_steps && self.transitions.contains_key(&n.cell) {
                expanded += 1;
                if expanded > max_nodes {
                    break;
                }
                push(&mut heap, n.cell, n.cost, n.steps, Some(n.first));
            }
        }
        Ok(Target::Goal {
            reason: Collapse::NoKnownPath,
        })
    }
}

/// A search frontier entry, ordered by cost, then steps, then cells (total order, so the
/// search is deterministic).
#[derive(Clone, Copy, Debug)]
struct Node {
    cost: f64,
    steps: u32,
    cell: CellKey,
    first: CellKey,
    in_goal: bool,
}

impl Ord for Node {
    fn cmp(&self, o: &Self) -> Ordering {
        self.cost
            .total_cmp(&o.cost)
            .then(self.steps.cmp(&o.steps))
            .then(self.cell.cmp(&o.cell))
            .then(self.first.cmp(&o.first))
    }
}

impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

impl PartialEq for Node {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}

impl Eq for Node {}

#[derive(Serialize, Deserialize)]
struct SequenceRepr {
    grid: Discretizer,
    outcome: Discretizer,
    transitions: Vec<(CellKey, Successors)>,
}

impl From<StateSequenceModel> for SequenceRepr {
    fn from(m: StateSequenceModel) -> Self {
        Self {
            grid: m.grid,
            outcome: m.outcome,
            transitions: m.transitions.into_iter().collect(),
        }
    }
}

impl TryFrom<SequenceRepr> for StateSequenceModel {
    type Error = Error;

    fn try_from(r: SequenceRepr) -> Result<Self> {
        let mut m = Self::new(r.grid, r.outcome)?;
        let mut buf = vec![0.0; m.grid.dims()];
        for (c, mut s) in r.transitions {
            let fits = |k: CellKey| m.grid.layout().fits(k);
            if !fits(c) || !s.next.iter().all(|n| fits(n.cell)) {
                return Err(sparse_histogram::Error::KeyDoesNotFit { key: c.raw() }.into());
            }
            for n in &mut s.next {
                n.centre = m.centre_cell(n.cell, &mut buf);
            }
            s.centre = m.centre_cell(c, &mut buf);
            if m.transitions.insert(c, s).is_some() {
                return Err(Error::Corrupt {
                    what: "state-sequence cell stored twice".into(),
                });
            }
        }
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::goal::GoalKey;

    /// A line of cells 0..10 on X (1 m bins).
    fn grid() -> Discretizer {
        Discretizer::builder()
            .linear("X", 0.0, 1.0)
            .build()
            .unwrap()
    }

    fn goal_at(g: &Discretizer, x: f64) -> Goal {
        Goal::new(GoalKey::Id(0), g.region_around(&[x], &[Some(0)]).unwrap())
    }

    #[test]
    fn proposes_the_first_step_of_the_most_probable_path() {
        let g = grid();
        let mut m = StateSequenceModel::new(g.clone(), g.clone()).unwrap();
        // 0 → 1 → 3 (goal) seen twice; 0 → 2 → 3 seen once; 0 → 5 seen three times (dead end).
        for _ in 0..2 {
            m.observe(&[0.5], &[1.5]).unwrap();
            m.observe(&[1.5], &[3.5]).unwrap();
        }
        m.observe(&[0.5], &[2.5]).unwrap();
        m.observe(&[2.5], &[3.5]).unwrap();
        for _ in 0..3 {
            m.observe(&[0.5], &[5.5]).unwrap();
        }
        let s = g.cell(&[0.5]).unwrap();
        let t = m.propose(s, &goal_at(&g, 3.5), 8, 100).unwrap();
        match t {
            Target::Subgoal {
                cell,
                steps,
                log_prob,
            } => {
                assert_eq!(cell, g.cell(&[1.5]).unwrap());
                assert_eq!(steps, 2);
                // P(1|0) = 2/6, P(3|1) = 1.
                assert!((log_prob - (2.0f64 / 6.0).ln()).abs() < 1e-12);
            }
            other => panic!("expected a subgoal, got {other:?}"),
        }
    }

    #[test]
    fn collapses_for_one_step_tasks() {
        let g = grid();
        let mut m = StateSequenceModel::new(g.clone(), g.clone()).unwrap();
        m.observe(&[0.5], &[3.5]).unwrap();
        let s = g.cell(&[0.5]).unwrap();
        let goal = goal_at(&g, 3.5);
        let reason = |t| match t {
            Target::Goal { reason } => reason,
            other => panic!("expected a collapse, got {other:?}"),
        };
        assert_eq!(
            reason(m.propose(s, &goal, 8, 100).unwrap()),
            Collapse::NextStepReachesGoal
        );
        assert_eq!(
            reason(m.propose(s, &goal, 0, 100).unwrap()),
            Collapse::OneStepTask
        );
        let there = g.cell(&[3.5]).unwrap();
        assert_eq!(
            reason(m.propose(there, &goal, 8, 100).unwrap()),
            Collapse::AlreadyInGoal
        );
        let nowhere = goal_at(&g, 9.5);
        assert_eq!(
            reason(m.propose(s, &nowhere, 8, 100).unwrap()),
            Collapse::NoKnownPath
        );
    }

    #[test]
    fn search_depth_is_bounded() {
        let g = grid();
        let mut m = StateSequenceModel::new(g.clone(), g.clone()).unwrap();
        for i in 0..6 {
            let x = f64::from(i) + 0.5;
            m.observe(&[x], &[x + 1.0]).unwrap();
        }
        let s = g.cell(&[0.5]).unwrap();
        let goal = goal_at(&g, 6.5);
        assert!(matches!(
            m.propose(s, &goal, 6, 100).unwrap(),
            Target::Subgoal { steps: 6, .. }
        ));
        assert!(matches!(
            m.propose(s, &goal, 5, 100).unwrap(),
            Target::Goal {
                reason: Collapse::NoKnownPath
            }
        ));
    }

    #[test]
    fn serde_round_trip() {
        let g = grid();
        let mut m = StateSequenceModel::new(g.clone(), g).unwrap();
        m.observe(&[0.5], &[1.5]).unwrap();
        m.observe(&[0.5], &[2.5]).unwrap();
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(
            serde_json::from_str::<StateSequenceModel>(&json).unwrap(),
            m
        );
    }
}
