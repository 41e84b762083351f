//! Goals are regions (DESIGN.md "States are regions"): a set of outcome cells, an optional
//! tolerance kernel, and the key the prior P(a | s, s_G) is conditioned on.

use serde::{Deserialize, Serialize};
use sparse_histogram::{BlurredRegion, CellKey, Discretizer, Kernel, Region};

use crate::{Error, Result};

/// What the prior P(a_t | s_t, s_G) conditions on for the goal s_G.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum GoalKey {
    /// A named goal region (e.g. 0 = "box held at chest height"), numbered by the caller.
    Id(u32),
    /// A goal identified by its captured state's cell on the selector's condition grid.
    Cell(CellKey),
}

/// A goal s_G: the outcome cells that count as reaching it, an optional tolerance kernel
/// (P(s_{t+1} ∈ goal) is then taken after blurring the forward histogram with it), and its
/// [`GoalKey`] for the prior.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GoalRepr", into = "GoalRepr")]
pub struct Goal {
    key: GoalKey,
    region: Region,
    tolerance: Option<Kernel>,
    /// The region seen through `tolerance`, built once (derived, not serialised).
    blurred: Option<BlurredRegion>,
}

#[derive(Serialize, Deserialize)]
struct GoalRepr {
    key: GoalKey,
    region: Region,
    tolerance: Option<Kernel>,
}

impl From<Goal> for GoalRepr {
    fn from(g: Goal) -> Self {
        Self {
            key: g.key,
            region: g.region,
            tolerance: g.tolerance,
        }
    }
}

impl TryFrom<GoalRepr> for Goal {
    type Error = Error;

    fn try_from(r: GoalRepr) -> Result<Self> {
        let g = Goal::new(r.key, r.region);
        match r.tolerance {
            Some(k) => g.with_tolerance(k),
            None => Ok(g),
        }
    }
}

impl Goal {
    /// A goal made of `region` (on the outcome grid), conditioned on as `key`.
    #[must_use]
    pub fn new(key: GoalKey, region: Region) -> Self {
        Self {
            key,
            region,
            tolerance: None,
            blurred: None,
        }
    }

    /// The goal captured at state `state` (the teacher's key press, §IV-B): cells within
    /// `radius` bins of its outcome cell (`None` = any value), keyed by its cell on
    /// `condition` grid.
    ///
    /// # Errors
    /// Discretizer errors for `state` or `radius`.
    pub fn captured(
        condition: &Discretizer,
        outcome: &Discretizer,
        state: &[f64],
        radius: &[Option<u32>],
    ) -> Result<Self> {
        let key = GoalKey::Cell(condition.cell(state)?);
        Ok(Self::new(key, outcome.region_around(state, radius)?))
    }

    /// Add a tolerance kernel (same dimensions as the region).
    ///
    /// # Errors
    /// [`Error::GoalGridMismatch`] if the kernel's dimensions differ.
    pub fn with_tolerance(mut self, kernel: Kernel) -> Result<Self> {
        if kernel.dims() != self.region.layout().dims() {
            return Err(Error::GoalGridMismatch {
                goal_dims: kernel.dims(),
                grid_dims: self.region.layout().dims(),
            });
        }
        self.blurred = Some(BlurredRegion::new(&self.region, &kernel)?);
        self.tolerance = Some(kernel);
        Ok(self)
    }

    /// The prior's key for this goal.
    #[must_use]
    pub fn key(&self) -> GoalKey {
        self.key
    }

    /// The outcome cells that reach the goal.
    #[must_use]
    pub fn region(&self) -> &Region {
        &self.region
    }

    /// The tolerance kernel, if any.
    #[must_use]
    pub fn tolerance(&self) -> Option<&Kernel> {
        self.tolerance.as_ref()
    }

    /// The region seen through the tolerance kernel, if there is one.
    #[must_use]
    pub fn blurred(&self) -> Option<&BlurredRegion> {
        self.blurred.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serde_round_trip_rebuilds_the_blurred_region() {
        let g = Discretizer::builder()
            .linear("X", 0.0, 0.01)
            .linear("Z", 0.0, 0.01)
            .build()
            .unwrap();
        let goal = Goal::captured(&g, &g, &[0.3, 0.35], &[None, Some(2)])
            .unwrap()
            .with_tolerance(Kernel::uniform_box(&[0, 1]).unwrap())
            .unwrap();
        assert_eq!(goal.key(), GoalKey::Cell(g.cell(&[0.3, 0.35]).unwrap()));
        assert!(goal.blurred().is_some());
        let json = serde_json::to_string(&goal).unwrap();
        let back: Goal = serde_json::from_str(&json).unwrap();
        assert_eq!(back, goal);
    }

    #[test]
    fn a_kernel_of_other_dimensions_is_refused() {
        let g = Discretizer::builder()
            .linear("Z", 0.0, 0.01)
            .build()
            .unwrap();
        let goal = Goal::new(GoalKey::Id(1), Region::everything(g.layout()));
        assert!(matches!(
            goal.with_tolerance(Kernel::uniform_box(&[1, 1]).unwrap()),
            Err(Error::GoalGridMismatch {
                goal_dims: 2,
                grid_dims: 1
            })
        ));
    }
}
