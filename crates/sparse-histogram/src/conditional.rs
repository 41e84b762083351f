//! Conditional tables P(next | condition, action): one sparse histogram over next-state
//! cells per (condition cell, action) with its sample count — the shape of a forward model
//! P(s_{t+1} | a_t, s_t) (§III-B) or of the state-sequence model P(s_{t+1} | s_t).
//!
//! The condition grid may be coarser than the outcome grid (DESIGN.md "States are regions").

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::discretizer::Discretizer;
use crate::histogram::{SparseHistogram, check_weight};
use crate::kernel::Kernel;
use crate::layout::CellKey;
use crate::region::Region;
use crate::{Error, Result};

/// The distribution for one (condition, action): outcome histogram and how many samples built it.
#[derive(Clone, Debug, PartialEq)]
pub struct Conditional {
    samples: u64,
    histogram: SparseHistogram,
}

impl Conditional {
    /// Samples observed (the n of §III-B's n_h ≥ n_r rule).
    #[must_use]
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Weights over outcome cells.
    #[must_use]
    pub fn histogram(&self) -> &SparseHistogram {
        &self.histogram
    }
}

/// P(next | condition, action) over two grids. Entries are ordered by (condition, action), so
/// every action of one condition cell is one contiguous range ([`ConditionalTable::actions_at`]).
/// The action is any `u32` label (bayes-selector uses gesture-database HMM ids).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TableRepr", into = "TableRepr")]
pub struct ConditionalTable {
    condition: Discretizer,
    outcome: Discretizer,
    entries: BTreeMap<(CellKey, u32), Conditional>,
}

impl ConditionalTable {
    /// An empty table conditioning on `condition`'s cells and predicting `outcome`'s.
    #[must_use]
    pub fn new(condition: Discretizer, outcome: Discretizer) -> Self {
        Self {
            condition,
            outcome,
            entries: BTreeMap::new(),
        }
    }

    /// The grid of conditions.
    #[must_use]
    pub fn condition_grid(&self) -> &Discretizer {
        &self.condition
    }

    /// The grid of outcomes.
    #[must_use]
    pub fn outcome_grid(&self) -> &Discretizer {
        &self.outcome
    }

    /// Record one sample: `action` taken in state `from` led to state `to`. Returns the
    /// (condition, outcome) cells it went to.
    ///
    /// # Errors
    /// Any [`Discretizer::cell`] error for `from` or `to`.
    pub fn observe(&mut self, action: u32, from: &[f64], to: &[f64]) -> Result<(CellKey, CellKey)> {
        self.observe_weighted(action, from, to, 1.0)
    }

    /// Record one sample of weight `weight`.
    ///
    /// # Errors
    /// As [`observe`](Self::observe), plus [`Error::InvalidWeight`].
    pub fn observe_weighted(
        &mut self,
        action: u32,
        from: &[f64],
        to: &[f64],
        weight: f64,
    ) -> Result<(CellKey, CellKey)> {
        let c = self.condition.cell(from)?;
        let o = self.outcome.cell(to)?;
        self.observe_cells(c, action, o, weight)?;
        Ok((c, o))
    }

    /// Record one sample given the cells directly.
    ///
    /// # Errors
    /// [`Error::KeyDoesNotFit`] for a key of another grid, or [`Error::InvalidWeight`].
    pub fn observe_cells(
        &mut self,
        condition: CellKey,
        action: u32,
        outcome: CellKey,
        weight: f64,
    ) -> Result<()> {
        check_weight(weight)?;
        if !self.condition.layout().fits(condition) {
            return Err(Error::KeyDoesNotFit { key: condition.0 });
        }
        let layout = self.outcome.layout();
        let e = self
            .entries
            .entry((condition, action))
            .or_insert_with(|| Conditional {
                samples: 0,
                histogram: SparseHistogram::new(layout),
            });
        // Add first: if it fails (foreign key) the count must not move either.
        if let Err(err) = e.histogram.add(outcome, weight) {
            if e.samples == 0 {
                self.entries.remove(&(condition, action));
            }
            return Err(err);
        }
        e.samples += 1;
        Ok(())
    }

    /// Undo one [`observe_weighted`](Self::observe_weighted) of the same arguments; an entry
    /// left with no sample disappears, so observe-then-forget restores the table.
    ///
    /// # Errors
    /// Discretizer errors, [`Error::NoSamples`] if there is no such entry, or
    /// [`Error::RemoveExceedsWeight`].
    pub fn forget(&mut self, action: u32, from: &[f64], to: &[f64], weight: f64) -> Result<()> {
        let c = self.condition.cell(from)?;
        let o = self.outcome.cell(to)?;
        self.forget_cells(c, action, o, weight)
    }

    /// Undo one [`observe_cells`](Self::observe_cells).
    ///
    /// # Errors
    /// [`Error::NoSamples`] or [`Error::RemoveExceedsWeight`].
    pub fn forget_cells(
        &mut self,
        condition: CellKey,
        action: u32,
        outcome: CellKey,
        weight: f64,
    ) -> Result<()> {
        let e = self
            .entries
            .get_mut(&(condition, action))
            .ok_or(Error::NoSamples { action })?;
        e.histogram.remove(outcome, weight)?;
        e.samples -= 1;
        if e.samples == 0 || e.histogram.is_empty() {
            self.entries.remove(&(condition, action));
        }
        Ok(())
    }

    /// The condition cell of state `from`.
    ///
    /// # Errors
    /// Any [`Discretizer::cell`] error.
    pub fn condition_cell(&self, from: &[f64]) -> Result<CellKey> {
        self.condition.cell(from)
    }

    /// The entry for (condition, action), if any sample was recorded.
    #[inline]
    #[must_use]
    pub fn get(&self, condition: CellKey, action: u32) -> Option<&Conditional> {
        self.entries.get(&(condition, action))
    }

    /// Samples recorded for (condition, action); 0 if none.
    #[inline]
    #[must_use]
    pub fn samples(&self, condition: CellKey, action: u32) -> u64 {
        self.get(condition, action).map_or(0, Conditional::samples)
    }

    /// Every action with samples in `condition`, in ascending action order.
    pub fn actions_at(&self, condition: CellKey) -> impl Iterator<Item = (u32, &Conditional)> + '_ {
        self.entries
            .range((condition, 0)..=(condition, u32::MAX))
            .map(|((_, a), e)| (*a, e))
    }

    /// Every entry, ordered by (condition, action).
    pub fn iter(&self) -> impl Iterator<Item = (CellKey, u32, &Conditional)> + '_ {
        self.entries.iter().map(|((c, a), e)| (*c, *a, e))
    }

    /// Number of (condition, action) entries.
    #[must_use]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether no sample was recorded.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// P(next ∈ region | condition, action), optionally after the tolerance `kernel`.
    ///
    /// # Errors
    /// [`Error::NoSamples`], [`Error::LayoutMismatch`] or [`Error::DimensionMismatch`].
    pub fn prob_in(
        &self,
        condition: CellKey,
        action: u32,
        region: &Region,
        kernel: Option<&Kernel>,
    ) -> Result<f64> {
        let e = self
            .get(condition, action)
            .ok_or(Error::NoSamples { action })?;
        let h = &e.histogram;
        let m = match kernel {
            Some(k) => h.mass_in_blurred(region, k)?,
            None => h.mass_in(region)?,
        };
        Ok((m / h.total()).min(1.0))
    }

    /// The outcome distribution of (condition, action) with every dimension but `keep` summed
    /// out (Eq. 4; `keep = [0, 1]` is the X-Y map of Fig. 3).
    ///
    /// # Errors
    /// [`Error::NoSamples`] or [`Error::InvalidDims`].
    pub fn marginal(
        &self,
        condition: CellKey,
        action: u32,
        keep: &[usize],
    ) -> Result<SparseHistogram> {
        self.get(condition, action)
            .ok_or(Error::NoSamples { action })?
            .histogram
            .marginalize(keep)
    }
}

#[derive(Serialize, Deserialize)]
struct TableRepr {
    condition: Discretizer,
    outcome: Discretizer,
    entries: Vec<EntryRepr>,
}

#[derive(Serialize, Deserialize)]
struct EntryRepr {
    condition: CellKey,
    action: u32,
    samples: u64,
    total: f64,
    cells: Vec<(CellKey, f64)>,
}

impl From<ConditionalTable> for TableRepr {
    fn from(t: ConditionalTable) -> Self {
        let entries = t
            .entries
            .into_iter()
            .map(|((condition, action), e)| EntryRepr {
                condition,
                action,
                samples: e.samples,
                total: e.histogram.total(),
                cells: e.histogram.iter().collect(),
            })
            .collect();
        Self {
            condition: t.condition,
            outcome: t.outcome,
            entries,
        }
    }
}

impl TryFrom<TableRepr> for ConditionalTable {
    type Error = Error;

    fn try_from(r: TableRepr) -> Result<Self> {
        let mut entries = BTreeMap::new();
        for e in r.entries {
            if !r.condition.layout().fits(e.condition) {
                return Err(Error::KeyDoesNotFit { key: e.condition.0 });
            }
            if e.samples == 0 || e.cells.is_empty() {
                return Err(Error::Corrupt {
                    what: format!("table entry for action {} has no samples", e.action),
                });
            }
            let histogram = SparseHistogram::from_parts(r.outcome.layout(), e.total, e.cells)?;
            let c = Conditional {
                samples: e.samples,
                histogram,
            };
            if entries.insert((e.condition, e.action), c).is_some() {
                return Err(Error::Corrupt {
                    what: format!("table entry for action {} stored twice", e.action),
                });
            }
        }
        Ok(Self {
            condition: r.condition,
            outcome: r.outcome,
            entries,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn table() -> ConditionalTable {
        // Conditions in 10 cm cells, outcomes in 1 cm cells (DESIGN.md "States are regions").
        let coarse = Discretizer::builder()
            .linear("X", 0.0, 0.1)
            .linear("Z", 0.0, 0.1)
            .build()
            .unwrap();
        let fine = Discretizer::builder()
            .linear("X", 0.0, 0.01)
            .linear("Z", 0.0, 0.01)
            .build()
            .unwrap();
        ConditionalTable::new(coarse, fine)
    }

    #[test]
    fn counts_per_condition_and_action() {
        let mut t = table();
        t.observe(7, &[0.02, 0.0], &[0.02, 0.305]).unwrap();
        t.observe(7, &[0.07, 0.03], &[0.02, 0.0]).unwrap();
        t.observe(3, &[0.05, 0.05], &[0.5, 0.5]).unwrap();
        let c = t.condition_cell(&[0.0, 0.0]).unwrap();
        assert_eq!(t.samples(c, 7), 2);
        assert_eq!(t.samples(c, 3), 1);
        assert_eq!(t.samples(c, 9), 0);
        let actions: Vec<u32> = t.actions_at(c).map(|(a, _)| a).collect();
        assert_eq!(actions, vec![3, 7]);
        let lifted = t
            .outcome_grid()
            .region_within(&[None, Some((0.3, 0.4))])
            .unwrap();
        assert_relative_eq!(t.prob_in(c, 7, &lifted, None).unwrap(), 0.5);
        assert!(matches!(
            t.prob_in(c, 9, &lifted, None),
            Err(Error::NoSamples { action: 9 })
        ));
    }

    #[test]
    fn forget_restores_the_table() {
        let mut t = table();
        t.observe(1, &[0.0, 0.0], &[0.1, 0.1]).unwrap();
        let before = t.clone();
        t.observe(1, &[0.0, 0.0], &[0.2, 0.1]).unwrap();
        t.observe(2, &[0.0, 0.0], &[0.2, 0.1]).unwrap();
        t.forget(2, &[0.0, 0.0], &[0.2, 0.1], 1.0).unwrap();
        t.forget(1, &[0.0, 0.0], &[0.2, 0.1], 1.0).unwrap();
        assert_eq!(t, before);
        assert!(t.forget(2, &[0.0, 0.0], &[0.2, 0.1], 1.0).is_err());
    }

    #[test]
    fn bad_input_leaves_the_table_untouched() {
        let mut t = table();
        assert!(t.observe(1, &[f64::NAN, 0.0], &[0.0, 0.0]).is_err());
        assert!(t.observe(1, &[0.0, 0.0], &[0.0]).is_err());
        assert!(
            t.observe_weighted(1, &[0.0, 0.0], &[0.0, 0.0], -1.0)
                .is_err()
        );
        let c = t.condition_cell(&[0.0, 0.0]).unwrap();
        assert!(t.observe_cells(c, 1, CellKey(u128::MAX), 1.0).is_err());
        assert!(t.is_empty());
    }

    #[test]
    fn eq4_marginal_of_an_entry() {
        let mut t = table();
        t.observe(1, &[0.0, 0.0], &[0.1, 0.1]).unwrap();
        t.observe(1, &[0.0, 0.0], &[0.1, 0.2]).unwrap();
        let c = t.condition_cell(&[0.0, 0.0]).unwrap();
        let x = t.marginal(c, 1, &[0]).unwrap();
        assert_eq!(x.len(), 1);
        assert_relative_eq!(x.total(), 2.0);
    }

    #[test]
    fn serde_round_trip_is_byte_stable() {
        let mut t = table();
        for i in 0..20 {
            let f = f64::from(i);
            t.observe(i % 3, &[0.01 * f, 0.0], &[0.02 * f, 0.3])
                .unwrap();
        }
        let json = serde_json::to_string(&t).unwrap();
        let back: ConditionalTable = serde_json::from_str(&json).unwrap();
        assert_eq!(back, t);
        assert_eq!(serde_json::to_string(&back).unwrap(), json);
    }
}
