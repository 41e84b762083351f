//! The forward model P(s_{t+1} | a_t, s_t), kept twice (§III-B): P_h learned by watching the
//! human, P_r from the robot's own attempts, with the sample counts that decide between them.

use serde::{Deserialize, Serialize};
use sparse_histogram::{CellKey, Conditional, ConditionalTable, Discretizer};

use crate::{ActionId, Error, Result};

/// Which forward model a term came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ForwardSource {
    /// P_h, from watching the teacher.
    Human,
    /// P_r, from the robot's own attempts.
    Robot,
}

/// P_h and P_r over the same condition and outcome grids.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ForwardRepr", into = "ForwardRepr")]
pub struct ForwardModel {
    human: ConditionalTable,
    robot: ConditionalTable,
}

#[derive(Serialize, Deserialize)]
struct ForwardRepr {
    human: ConditionalTable,
    robot: ConditionalTable,
}

impl ForwardModel {
    /// Empty P_h and P_r conditioning on `condition` cells and predicting `outcome` cells.
    #[must_use]
    pub fn new(condition: Discretizer, outcome: Discretizer) -> Self {
        Self {
            human: ConditionalTable::new(condition.clone(), outcome.clone()),
            robot: ConditionalTable::new(condition, outcome),
        }
    }

    /// P_h.
    #[must_use]
    pub fn human(&self) -> &ConditionalTable {
        &self.human
    }

    /// P_r.
    #[must_use]
    pub fn robot(&self) -> &ConditionalTable {
        &self.robot
    }

    /// The condition grid (shared by both tables).
    #[must_use]
    pub fn condition_grid(&self) -> &Discretizer {
        self.human.condition_grid()
    }

    /// The outcome grid (shared by both tables).
    #[must_use]
    pub fn outcome_grid(&self) -> &Discretizer {
        self.human.outcome_grid()
    }

    /// One watched demonstration: the teacher's `action` took the object from `from` to `to`.
    ///
    /// # Errors
    /// Grid errors for `from` or `to` (dimensions, NaN, range).
    pub fn observe_human(&mut self, action: ActionId, from: &[f64], to: &[f64]) -> Result<()> {
        self.human.observe(action.0, from, to)?;
        Ok(())
    }

    /// One robot attempt: the robot's `action` took the object from `from` to the *observed*
    /// `to` (§III-B: the system "can only observe effects on the world state").
    ///
    /// # Errors
    /// Grid errors for `from` or `to`.
    pub fn observe_robot(&mut self, action: ActionId, from: &[f64], to: &[f64]) -> Result<()> {
        self.robot.observe(action.0, from, to)?;
        Ok(())
    }

    /// (n_h, n_r) for `action` in condition cell `s`.
    #[must_use]
    pub fn samples(&self, s: CellKey, action: ActionId) -> (u64, u64) {
        (
            self.human.samples(s, action.0),
            self.robot.samples(s, action.0),
        )
    }

    /// §III-B: "the system uses P_h if the number of samples collected for
    /// P_h(·|a_t, s_t) ≥ P_r(·|a_t, s_t), and P_r otherwise". `None` when neither has a sample.
    #[must_use]
    pub fn choose(&self, s: CellKey, action: ActionId) -> Option<(ForwardSource, &Conditional)> {
        pick(self.human.get(s, action.0), self.robot.get(s, action.0))
    }
}

/// The §III-B rule on two optional entries.
#[inline]
pub(crate) fn pick<'a>(
    human: Option<&'a Conditional>,
    robot: Option<&'a Conditional>,
) -> Option<(ForwardSource, &'a Conditional)> {
    let nh = human.map_or(0, Conditional::samples);
    let nr = robot.map_or(0, Conditional::samples);
    match (human, robot) {
        (Some(h), _) if nh >= nr => Some((ForwardSource::Human, h)),
        (_, Some(r)) => Some((ForwardSource::Robot, r)),
        (Some(h), None) => Some((ForwardSource::Human, h)),
        (None, None) => None,
    }
}

impl From<ForwardModel> for ForwardRepr {
    fn from(m: ForwardModel) -> Self {
        Self {
            human: m.human,
            robot: m.robot,
        }
    }
}

impl TryFrom<ForwardRepr> for ForwardModel {
    type Error = Error;

    fn try_from(r: ForwardRepr) -> Result<Self> {
        if r.human.condition_grid() != r.robot.condition_grid()
            || r.human.outcome_grid() != r.robot.outcome_grid()
        {
            return Err(Error::Corrupt {
                what: "P_h and P_r are on different grids".into(),
            });
        }
        Ok(Self {
            human: r.human,
            robot: r.robot,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> ForwardModel {
        let g = Discretizer::builder()
            .linear("Z", 0.0, 0.1)
            .build()
            .unwrap();
        ForwardModel::new(g.clone(), g)
    }

    #[test]
    fn human_model_is_used_while_it_has_at_least_as_many_samples() {
        let mut m = model();
        let s = m.condition_grid().cell(&[0.0]).unwrap();
        assert!(m.choose(s, ActionId(1)).is_none());
        m.observe_robot(ActionId(1), &[0.0], &[0.0]).unwrap();
        // n_h = 0 < n_r = 1.
        assert_eq!(m.choose(s, ActionId(1)).unwrap().0, ForwardSource::Robot);
        m.observe_human(ActionId(1), &[0.0], &[0.3]).unwrap();
        // n_h = 1 ≥ n_r = 1: ties go to P_h.
        assert_eq!(m.choose(s, ActionId(1)).unwrap().0, ForwardSource::Human);
        m.observe_robot(ActionId(1), &[0.0], &[0.0]).unwrap();
        assert_eq!(m.samples(s, ActionId(1)), (1, 2));
        assert_eq!(m.choose(s, ActionId(1)).unwrap().0, ForwardSource::Robot);
    }

    #[test]
    fn bad_states_are_refused() {
        let mut m = model();
        assert!(m.observe_human(ActionId(1), &[f64::NAN], &[0.0]).is_err());
        assert!(m.observe_robot(ActionId(1), &[0.0, 1.0], &[0.0]).is_err());
        assert!(m.human().is_empty() && m.robot().is_empty());
    }
}
