//! Sparse grid histograms (§II-C: "we represent all state distributions nonparametrically
//! using sparse grids ... learning simply involves updating histogram counts").

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::kernel::Kernel;
use crate::layout::{CellKey, Layout, check_dim_list};
use crate::region::{BlurredRegion, Region};
use crate::{Error, Result};

/// Relative tolerance under which a removal empties a cell: `(h + w) − w` need not be `h`
/// bit for bit, and a cell left holding 1e-17 would be a phantom occupied cell.
const REMOVE_TOLERANCE: f64 = 1e-9;

/// Weights on occupied cells only, kept sorted by [`CellKey`] so iteration and serialised
/// bytes follow key order, never hash order (identical histories give identical bytes). The
/// running total makes every probability query one binary search.
///
/// Storage is two sorted vectors (keys, weights) rather than a tree: forward-model histograms
/// are small and read at every selection (profiling one 32-action selection put ~90 % of it in
/// summing histograms over the goal, which is now a walk over contiguous keys), while a sample
/// lands in an existing cell in O(log n) and a *new* cell costs one O(n) shift (a few µs at
/// 10k cells, see the `histogram` bench).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "HistogramRepr", into = "HistogramRepr")]
pub struct SparseHistogram {
    layout: Layout,
    keys: Vec<CellKey>,
    weights: Vec<f64>,
    total: f64,
}

impl SparseHistogram {
    /// An empty histogram on `layout`'s grid.
    #[must_use]
    pub fn new(layout: &Layout) -> Self {
        Self {
            layout: layout.clone(),
            keys: Vec::new(),
            weights: Vec::new(),
            total: 0.0,
        }
    }

    /// Rebuild from stored parts, checking every invariant.
    pub(crate) fn from_parts(
        layout: &Layout,
        total: f64,
        cells: impl IntoIterator<Item = (CellKey, f64)>,
    ) -> Result<Self> {
        let mut cells: Vec<(CellKey, f64)> = cells.into_iter().collect();
        cells.sort_by_key(|c| c.0);
        let mut sum = 0.0;
        for (i, &(k, w)) in cells.iter().enumerate() {
            if !layout.fits(k) {
                return Err(Error::KeyDoesNotFit { key: k.0 });
            }
            check_weight(w)?;
            if i > 0 && cells[i - 1].0 == k {
                return Err(Error::Corrupt {
                    what: format!("cell {:#x} stored twice", k.0),
                });
            }
            sum += w;
        }
        if !(total.is_finite() && total >= 0.0)
            || (total - sum).abs() > REMOVE_TOLERANCE * sum.max(1.0)
        {
            return Err(Error::Corrupt {
                what: format!("histogram total {total} but its cells sum to {sum}"),
            });
        }
        let (keys, weights) = cells.into_iter().unzip();
        Ok(Self {
            layout: layout.clone(),
            keys,
            weights,
            total,
        })
    }

    /// A histogram on `layout` from cells already sorted by key with no repeats.
    fn from_sorted(layout: Layout, cells: Vec<(CellKey, f64)>, total: f64) -> Self {
        let (keys, weights) = cells.into_iter().unzip();
        Self {
            layout,
            keys,
            weights,
            total,
        }
    }

    #[inline]
    fn find(&self, key: CellKey) -> std::result::Result<usize, usize> {
        self.keys.binary_search(&key)
    }

    /// The grid.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Add `weight` to `key`'s cell. Allocation-free unless the cell is new.
    ///
    /// # Errors
    /// [`Error::InvalidWeight`] or [`Error::KeyDoesNotFit`].
    pub fn add(&mut self, key: CellKey, weight: f64) -> Result<()> {
        check_weight(weight)?;
        if !self.layout.fits(key) {
            return Err(Error::KeyDoesNotFit { key: key.0 });
        }
        match self.find(key) {
            Ok(i) => self.weights[i] += weight,
            Err(i) => {
                self.keys.insert(i, key);
                self.weights.insert(i, weight);
            }
        }
        self.total += weight;
        Ok(())
    }

    /// Remove `weight` from `key`'s cell; a cell brought to zero (within a relative 1e-9)
    /// disappears, so add-then-remove restores the set of occupied cells.
    ///
    /// # Errors
    /// [`Error::InvalidWeight`], or [`Error::RemoveExceedsWeight`] if the cell holds less.
    pub fn remove(&mut self, key: CellKey, weight: f64) -> Result<()> {
        check_weight(weight)?;
        let held = self.weight(key);
        let left = held - weight;
        let tol = REMOVE_TOLERANCE * held.max(weight);
        if left < -tol {
            return Err(Error::RemoveExceedsWeight { weight, held });
        }
        if let Ok(i) = self.find(key) {
            if left <= tol {
                self.keys.remove(i);
                self.weights.remove(i);
            } else {
                self.weights[i] = left;
            }
        }
        self.total = if self.keys.is_empty() {
            0.0
        } else {
            (self.total - weight).max(0.0)
        };
        Ok(())
    }

    /// Weight held by `key`'s cell (0 if unoccupied).
    #[inline]
    #[must_use]
    pub fn weight(&self, key: CellKey) -> f64 {
        self.find(key).map_or(0.0, |i| self.weights[i])
    }

    /// Sum of all weights.
    #[must_use]
    pub fn total(&self) -> f64 {
        self.total
    }

    /// Number of occupied cells.
    #[must_use]
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// Whether no cell is occupied.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// P(cell) = w(cell) / W.
    ///
    /// # Errors
    /// [`Error::EmptyHistogram`].
    pub fn prob(&self, key: CellKey) -> Result<f64> {
        if self.total <= 0.0 {
            return Err(Error::EmptyHistogram);
        }
        Ok(self.weight(key) / self.total)
    }

    /// P(cell) under a symmetric Dirichlet(α) prior over `support` cells:
    /// (w(cell) + α) / (W + α·support), so unseen cells get a small defined probability and
    /// an empty histogram gives the uniform 1/support.
    ///
    /// # Errors
    /// [`Error::InvalidPseudoCount`] unless α is finite and > 0 and `support` ≥ the number of
    /// occupied cells (and ≥ 1).
    pub fn prob_smoothed(&self, key: CellKey, alpha: f64, support: u64) -> Result<f64> {
        if !(alpha.is_finite() && alpha > 0.0) || support == 0 || (support as usize) < self.len() {
            return Err(Error::InvalidPseudoCount { alpha, support });
        }
        Ok((self.weight(key) + alpha) / (self.total + alpha * support as f64))
    }

    /// Occupied cells and their weights, in key order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = (CellKey, f64)> + '_ {
        self.keys.iter().copied().zip(self.weights.iter().copied())
    }

    /// Occupied cells and their probabilities (summing to 1), in key order.
    ///
    /// # Errors
    /// [`Error::EmptyHistogram`].
    pub fn iter_normalized(&self) -> Result<impl ExactSizeIterator<Item = (CellKey, f64)> + '_> {
        if self.total <= 0.0 {
            return Err(Error::EmptyHistogram);
        }
        let t = self.total;
        Ok(self.iter().map(move |(k, w)| (k, w / t)))
    }

    /// Sum out every dimension not in `keep` (strictly increasing), as in Eq. 4
    /// (Σ_{Z'} Σ_{θ'x} Σ_{θ'y} Σ_{θ'z} … leaving X-Y). The result lives on
    /// `layout.project(keep)`, i.e. the grid of
    /// [`Discretizer::project`](crate::Discretizer::project).
    ///
    /// # Errors
    /// [`Error::InvalidDims`].
    pub fn marginalize(&self, keep: &[usize]) -> Result<Self> {
        let layout = self.layout.project(keep)?;
        let src = self.layout.fields();
        let dst = layout.fields();
        let project = |k: CellKey| {
            keep.iter()
                .zip(dst)
                .fold(0u128, |acc, (&d, f)| acc | (src[d].raw(k.0) << f.shift))
        };
        // At most one output cell per input cell.
        let mut keys: Vec<CellKey> = Vec::with_capacity(self.len());
        let mut weights: Vec<f64> = Vec::with_capacity(self.len());
        // Keeping a leading run of dimensions (X-Y of Eq. 4 is dims 0 and 1) maps sorted keys
        // to sorted keys: merge neighbours in one pass, with no sort and no scratch vector.
        if keep.iter().enumerate().all(|(i, &d)| i == d) {
            // The kept fields are the key's top bits: projecting is one shift.
            let drop = src[keep.len() - 1].shift;
            for (k, w) in self.iter() {
                let p = CellKey(k.0 >> drop);
                match keys.last() {
                    Some(last) if *last == p => {
                        if let Some(lw) = weights.last_mut() {
                            *lw += w;
                        }
                    }
                    _ => {
                        keys.push(p);
                        weights.push(w);
                    }
                }
            }
            return Ok(Self {
                layout,
                keys,
                weights,
                total: self.total,
            });
        }
        let mut moved: Vec<(u128, f64)> = self.iter().map(|(k, w)| (project(k), w)).collect();
        // Stable sort: cells merging into one are summed in their source (key) order, as in
        // the pass above, so the result (and the bytes it serialises to) is the same on every
        // run whichever path computed it.
        moved.sort_by_key(|e| e.0);
        for (k, w) in moved {
            match keys.last() {
                Some(last) if last.0 == k => {
                    if let Some(lw) = weights.last_mut() {
                        *lw += w;
                    }
                }
                _ => {
                    keys.push(CellKey(k));
                    weights.push(w);
                }
            }
        }
        Ok(Self {
            layout,
            keys,
            weights,
            total: self.total,
        })
    }

    /// Sum out the listed dimensions (strictly increasing); the complement of
    /// [`marginalize`](Self::marginalize).
    ///
    /// # Errors
    /// [`Error::InvalidDims`], including when every dimension would be summed out.
    pub fn sum_out(&self, dims: &[usize]) -> Result<Self> {
        check_dim_list(dims, self.layout.dims())?;
        let keep: Vec<usize> = (0..self.layout.dims())
            .filter(|d| !dims.contains(d))
            .collect();
        if keep.is_empty() {
            return Err(Error::InvalidDims {
                dims: dims.to_vec(),
                reason: "summing out every dimension leaves no grid",
            });
        }
        self.marginalize(&keep)
    }

    /// The histogram convolved with `kernel`: each cell's weight spread over its neighbours
    /// (angular dimensions wrap). The kernel sums to 1, so the total is unchanged.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], or [`Error::IndexOutOfKeyRange`] if weight would be
    /// spread past what keys can hold.
    pub fn convolve(&self, kernel: &Kernel) -> Result<Self> {
        self.layout.check_dims(kernel.dims())?;
        let mut out: BTreeMap<CellKey, f64> = BTreeMap::new();
        // A tree while spreading (every tap may open a new cell), then flattened once.
        for (k, w) in self.iter() {
            for (off, kw) in kernel.taps() {
                let moved = self
                    .layout
                    .offset(k.0, off)
                    .ok_or_else(|| self.overflow(k, off))?;
                *out.entry(CellKey(moved)).or_insert(0.0) += w * kw;
            }
        }
        Ok(Self::from_sorted(
            self.layout.clone(),
            out.into_iter().collect(),
            self.total,
        ))
    }

    /// The error for moving `k` by `off` past the key range.
    fn overflow(&self, k: CellKey, off: &[i32]) -> Error {
        let fields = self.layout.fields();
        let (dim, index, f) = fields
            .iter()
            .zip(off)
            .enumerate()
            .map(|(d, (f, &o))| (d, f.index(k.0) + i64::from(o), *f))
            .find(|(_, i, f)| f.to_raw(*i).is_none())
            .unwrap_or((0, 0, fields[0]));
        Error::IndexOutOfKeyRange {
            dim,
            index,
            min: i64::from(f.min),
            max: f.max(),
        }
    }

    /// Add every weight of `other` (same grid) into this histogram.
    ///
    /// # Errors
    /// [`Error::LayoutMismatch`].
    pub fn merge(&mut self, other: &Self) -> Result<()> {
        self.layout.check_same(&other.layout)?;
        // Linear merge of two sorted lists.
        let mut out = Vec::with_capacity(self.len() + other.len());
        let (mut i, mut j) = (0, 0);
        while i < self.keys.len() || j < other.keys.len() {
            let (ka, kb) = (self.keys.get(i), other.keys.get(j));
            match (ka, kb) {
                (Some(x), Some(y)) if x == y => {
                    out.push((*x, self.weights[i] + other.weights[j]));
                    i += 1;
                    j += 1;
                }
                (Some(x), Some(y)) if x > y => {
                    out.push((*y, other.weights[j]));
                    j += 1;
                }
                (Some(x), _) => {
                    out.push((*x, self.weights[i]));
                    i += 1;
                }
                (None, Some(y)) => {
                    out.push((*y, other.weights[j]));
                    j += 1;
                }
                (None, None) => break,
            }
        }
        let total = self.total + other.total;
        *self = Self::from_sorted(self.layout.clone(), out, total);
        Ok(())
    }

    /// Weight on the cells of `region`: one pass over the occupied cells (or over the region's
    /// cells when it is a smaller explicit set). Allocation-free.
    ///
    /// # Errors
    /// [`Error::LayoutMismatch`].
    #[inline]
    pub fn mass_in(&self, region: &Region) -> Result<f64> {
        self.layout.check_same(region.layout())?;
        if let Some(set) = region.as_cells()
            && set.len() < self.keys.len()
        {
            return Ok(set.iter().map(|k| self.weight(*k)).sum());
        }
        Ok(region.mass(&self.keys, &self.weights))
    }

    /// Weight on `region` after convolving with `kernel` (the goal's tolerance), without
    /// building the convolved histogram: Σ_c w(c) Σ_k K(k)·[c + k ∈ region]. Weight spread past
    /// the key range is simply outside the region. When the same goal is evaluated against
    /// many histograms, build its [`BlurredRegion`] once and use
    /// [`mass_in_blurred_region`](Self::mass_in_blurred_region) (same result, bit for bit).
    ///
    /// # Errors
    /// [`Error::LayoutMismatch`] or [`Error::DimensionMismatch`].
    pub fn mass_in_blurred(&self, region: &Region, kernel: &Kernel) -> Result<f64> {
        self.mass_in_blurred_region(&BlurredRegion::new(region, kernel)?)
    }

    /// Weight on a precomputed [`BlurredRegion`]. Allocation-free.
    ///
    /// # Errors
    /// [`Error::LayoutMismatch`].
    pub fn mass_in_blurred_region(&self, blurred: &BlurredRegion) -> Result<f64> {
        self.layout.check_same(blurred.layout())?;
        match blurred {
            BlurredRegion::Boxes { parts, .. } => Ok(parts
                .iter()
                .map(|(kw, r)| kw * r.mass(&self.keys, &self.weights))
                .sum()),
            BlurredRegion::Cells { region, kernel } => {
                let mut mass = 0.0;
                for (k, w) in self.iter() {
                    let hit: f64 = kernel
                        .taps()
                        .filter(|(off, _)| {
                            self.layout
                                .offset(k.0, off)
                                .is_some_and(|m| region.contains(CellKey(m)))
                        })
                        .map(|(_, kw)| kw)
                        .sum();
                    mass += w * hit;
                }
                Ok(mass)
            }
        }
    }

    /// P(cell ∈ region) = mass_in(region) / W.
    ///
    /// # Errors
    /// [`Error::EmptyHistogram`] or [`Error::LayoutMismatch`].
    pub fn prob_in(&self, region: &Region) -> Result<f64> {
        let m = self.mass_in(region)?;
        if self.total <= 0.0 {
            return Err(Error::EmptyHistogram);
        }
        Ok((m / self.total).min(1.0))
    }
}

pub(crate) fn check_weight(weight: f64) -> Result<()> {
    if weight.is_finite() && weight > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidWeight { weight })
    }
}

#[derive(Serialize, Deserialize)]
struct HistogramRepr {
    layout: Layout,
    total: f64,
    cells: Vec<(CellKey, f64)>,
}

impl From<SparseHistogram> for HistogramRepr {
    fn from(h: SparseHistogram) -> Self {
        Self {
            layout: h.layout,
            total: h.total,
            cells: h.keys.into_iter().zip(h.weights).collect(),
        }
    }
}

impl TryFrom<HistogramRepr> for SparseHistogram {
    type Error = Error;

    fn try_from(r: HistogramRepr) -> Result<Self> {
        Self::from_parts(&r.layout, r.total, r.cells)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Discretizer;
    use approx::assert_relative_eq;

    fn grid() -> Discretizer {
        Discretizer::builder()
            .linear("X", 0.0, 1.0)
            .linear("Y", 0.0, 1.0)
            .angular("θ", 4)
            .build()
            .unwrap()
    }

    fn key(g: &Discretizer, i: [i64; 3]) -> CellKey {
        g.layout().encode(&i).unwrap()
    }

    #[test]
    fn probabilities_follow_counts() {
        let g = grid();
        let mut h = SparseHistogram::new(g.layout());
        assert_eq!(h.prob(key(&g, [0, 0, 0])), Err(Error::EmptyHistogram));
        h.add(key(&g, [0, 0, 0]), 3.0).unwrap();
        h.add(key(&g, [1, 0, 0]), 1.0).unwrap();
        assert_relative_eq!(h.prob(key(&g, [0, 0, 0])).unwrap(), 0.75);
        assert_relative_eq!(h.prob(key(&g, [5, 5, 1])).unwrap(), 0.0);
        // Dirichlet(1) over 10 cells: (3 + 1) / (4 + 10).
        assert_relative_eq!(
            h.prob_smoothed(key(&g, [0, 0, 0]), 1.0, 10).unwrap(),
            4.0 / 14.0
        );
        assert_relative_eq!(
            h.prob_smoothed(key(&g, [7, 7, 1]), 1.0, 10).unwrap(),
            1.0 / 14.0
        );
        assert!(h.prob_smoothed(key(&g, [0, 0, 0]), 0.0, 10).is_err());
        assert!(h.prob_smoothed(key(&g, [0, 0, 0]), 1.0, 1).is_err());
    }

    #[test]
    fn bad_weights_and_removals_are_typed_errors() {
        let g = grid();
        let mut h = SparseHistogram::new(g.layout());
        let k = key(&g, [0, 0, 0]);
        for w in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(h.add(k, w), Err(Error::InvalidWeight { .. })));
        }
        h.add(k, 1.0).unwrap();
        assert!(matches!(
            h.remove(k, 2.0),
            Err(Error::RemoveExceedsWeight { .. })
        ));
        h.remove(k, 1.0).unwrap();
        assert!(h.is_empty());
        assert_eq!(h.total(), 0.0);
        // A key with bits beyond the layout's fields.
        assert!(matches!(
            h.add(CellKey(u128::MAX), 1.0),
            Err(Error::KeyDoesNotFit { .. })
        ));
    }

    #[test]
    fn eq4_marginal_to_xy_sums_the_rest() {
        let g = grid();
        let mut h = SparseHistogram::new(g.layout());
        h.add(key(&g, [1, 2, 0]), 1.0).unwrap();
        h.add(key(&g, [1, 2, 3]), 2.0).unwrap();
        h.add(key(&g, [0, 2, 3]), 4.0).unwrap();
        let xy = h.marginalize(&[0, 1]).unwrap();
        let p = g.project(&[0, 1]).unwrap();
        assert_eq!(xy.len(), 2);
        assert_relative_eq!(xy.weight(p.layout().encode(&[1, 2]).unwrap()), 3.0);
        assert_relative_eq!(xy.weight(p.layout().encode(&[0, 2]).unwrap()), 4.0);
        assert_eq!(xy, h.sum_out(&[2]).unwrap());
        assert!(h.sum_out(&[0, 1, 2]).is_err());
        assert!(h.marginalize(&[3]).is_err());
    }

    #[test]
    fn convolution_spreads_and_wraps() {
        let g = grid();
        let mut h = SparseHistogram::new(g.layout());
        h.add(key(&g, [0, 0, 3]), 2.0).unwrap();
        let k = Kernel::new(3, [(vec![0, 0, 0], 1.0), (vec![0, 0, 1], 1.0)]).unwrap();
        let c = h.convolve(&k).unwrap();
        assert_relative_eq!(c.total(), 2.0);
        assert_relative_eq!(c.weight(key(&g, [0, 0, 3])), 1.0);
        // θ bin 3 + 1 wraps to bin 0.
        assert_relative_eq!(c.weight(key(&g, [0, 0, 0])), 1.0);
        assert!(h.convolve(&Kernel::identity(2).unwrap()).is_err());
    }

    #[test]
    fn convolution_past_the_key_range_is_an_error() {
        let g = Discretizer::builder()
            .linear_in("X", 0.0, 1.0, 0.0, 1.0)
            .build()
            .unwrap();
        let mut h = SparseHistogram::new(g.layout());
        h.add(g.layout().encode(&[1]).unwrap(), 1.0).unwrap();
        let k = Kernel::uniform_box(&[1]).unwrap();
        assert!(matches!(
            h.convolve(&k),
            Err(Error::IndexOutOfKeyRange {
                dim: 0,
                index: 2,
                ..
            })
        ));
    }

    #[test]
    fn mass_in_region_with_and_without_tolerance() {
        let g = grid();
        let mut h = SparseHistogram::new(g.layout());
        h.add(key(&g, [0, 0, 0]), 1.0).unwrap();
        h.add(key(&g, [2, 0, 0]), 3.0).unwrap();
        let goal = Region::cell_box(g.layout(), &[Some((1, 1)), None, None]).unwrap();
        assert_eq!(h.mass_in(&goal).unwrap(), 0.0);
        // X ± 1 tolerance: each sample puts 1/3 of its weight in X = 1.
        let tol = Kernel::uniform_box(&[1, 0, 0]).unwrap();
        assert_relative_eq!(
            h.mass_in_blurred(&goal, &tol).unwrap(),
            4.0 / 3.0,
            epsilon = 1e-12
        );
        assert_relative_eq!(
            h.convolve(&tol).unwrap().mass_in(&goal).unwrap(),
            4.0 / 3.0,
            epsilon = 1e-12
        );
        let set = Region::cells(g.layout(), [key(&g, [2, 0, 0])]);
        assert_relative_eq!(h.prob_in(&set).unwrap(), 0.75);
        let other = Discretizer::builder()
            .linear("X", 0.0, 1.0)
            .build()
            .unwrap();
        assert!(matches!(
            h.mass_in(&Region::everything(other.layout())),
            Err(Error::LayoutMismatch { .. })
        ));
    }

    #[test]
    fn merge_adds_and_checks_the_grid() {
        let g = grid();
        let mut a = SparseHistogram::new(g.layout());
        let mut b = SparseHistogram::new(g.layout());
        a.add(key(&g, [0, 0, 0]), 1.0).unwrap();
        b.add(key(&g, [0, 0, 0]), 2.0).unwrap();
        b.add(key(&g, [1, 0, 0]), 1.0).unwrap();
        a.merge(&b).unwrap();
        assert_relative_eq!(a.weight(key(&g, [0, 0, 0])), 3.0);
        assert_relative_eq!(a.total(), 4.0);
        let xy = a.marginalize(&[0, 1]).unwrap();
        assert!(matches!(a.merge(&xy), Err(Error::LayoutMismatch { .. })));
    }

    #[test]
    fn normalized_iteration_sums_to_one() {
        let g = grid();
        let mut h = SparseHistogram::new(g.layout());
        for i in 0..7 {
            h.add(key(&g, [i, -i, i % 4]), 0.1 * (i + 1) as f64)
                .unwrap();
        }
        let s: f64 = h.iter_normalized().unwrap().map(|e| e.1).sum();
        assert_relative_eq!(s, 1.0, epsilon = 1e-12);
    }

    #[test]
    fn serde_checks_the_stored_total() {
        let g = grid();
        let mut h = SparseHistogram::new(g.layout());
        h.add(key(&g, [0, 0, 0]), 2.0).unwrap();
        let json = serde_json::to_string(&h).unwrap();
        assert_eq!(serde_json::from_str::<SparseHistogram>(&json).unwrap(), h);
        let lying = json.replace("\"total\":2.0", "\"total\":5.0");
        assert_ne!(lying, json);
        assert!(serde_json::from_str::<SparseHistogram>(&lying).is_err());
    }
}
