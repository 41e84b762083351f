//! Sets of grid cells: goals are regions, not points (DESIGN.md "States are regions").

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};

use crate::kernel::Kernel;
use crate::layout::{CellKey, Layout};
use crate::{Error, Result};

/// A set of cells on one grid: either a box of index intervals (any dimension may be left
/// unconstrained, angular intervals may wrap) or an explicit cell set.
///
/// Membership is a handful of shifts and compares per constrained dimension, so summing a
/// histogram over a region ([`SparseHistogram::mass_in`](crate::SparseHistogram::mass_in)) costs
/// one pass over the histogram's occupied cells, however many cells the region spans.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RegionRepr", into = "RegionRepr")]
pub struct Region {
    layout: Layout,
    kind: Kind,
}

#[derive(Clone, Debug, PartialEq)]
enum Kind {
    /// `bounds` as given (clamped), `tests` the compiled raw-field checks.
    Box {
        bounds: Vec<Option<(i64, i64)>>,
        tests: Vec<RawTest>,
    },
    Cells(BTreeSet<CellKey>),
}

/// One constrained dimension. The raw field value `r` passes when
/// `(r − start) mod 2⁶⁴ ≤ span` (inverted for an interval through the wrap point: its
/// complement does not). Where the field lies inside one 64-bit half of the key, mask, start
/// and span are pre-shifted into that half, so the test is and/sub/compare with no shift:
/// it runs for every occupied cell of every action's histogram in a selection.
#[derive(Clone, Copy, Debug, PartialEq)]
struct RawTest {
    /// 0: the field lies in the key's low 64 bits, 1: in the high 64, 2: across both.
    word: u8,
    /// The field's shift in the key (used only when it straddles the halves).
    shift: u8,
    mask: u64,
    start: u64,
    span: u64,
    invert: bool,
}

impl RawTest {
    /// The test `lo ≤ raw ≤ hi`, or on the circle `raw ≥ lo || raw ≤ hi` when `lo > hi`.
    fn new(shift: u8, mask: u128, lo: u128, hi: u128) -> Self {
        let bits = 128 - mask.leading_zeros();
        let (word, s) = if u32::from(shift) + bits <= 64 {
            (0, u32::from(shift))
        } else if shift >= 64 {
            (1, u32::from(shift) - 64)
        } else {
            (2, 0)
        };
        // Raw values have at most 32 bits, so these casts are exact.
        let (mask, lo, hi) = (mask as u64, lo as u64, hi as u64);
        let (start, span, invert) = if lo <= hi {
            (lo, hi - lo, false)
        } else if lo == hi + 1 {
            // No gap: the interval wraps all the way round; (0 − 0) ≤ 0 always passes.
            return Self {
                word,
                shift,
                mask: 0,
                start: 0,
                span: 0,
                invert: false,
            };
        } else {
            // Outside the gap (hi, lo).
            (hi + 1, lo - hi - 2, true)
        };
        // Pre-shifting keeps the test exact: start + span < 2^bits, so a raw value below
        // `start` wraps to at least (2^bits − start)·2^s > span·2^s.
        Self {
            word,
            shift,
            mask: mask << s,
            start: start << s,
            span: span << s,
            invert,
        }
    }

    /// The test on the key's half that holds the field (`word` 0 or 1).
    #[inline]
    fn passes_word(self, half: u64) -> bool {
        ((half & self.mask).wrapping_sub(self.start) <= self.span) != self.invert
    }

    #[inline]
    fn passes(self, key: u128) -> bool {
        let r = match self.word {
            0 => key as u64,
            1 => (key >> 64) as u64,
            _ => (key >> self.shift) as u64,
        } & self.mask;
        (r.wrapping_sub(self.start) <= self.span) != self.invert
    }
}

impl Region {
    /// Every cell of the grid.
    #[must_use]
    pub fn everything(layout: &Layout) -> Self {
        Self {
            layout: layout.clone(),
            kind: Kind::Box {
                bounds: vec![None; layout.dims()],
                tests: Vec::new(),
            },
        }
    }

    /// The box of cells whose index in dimension `d` lies in `bounds[d] = (min, max)`
    /// (inclusive; `None` = unconstrained). On angular dimensions the interval is taken on the
    /// circle (an interval covering every bin constrains nothing); linear intervals are clipped
    /// to what keys can hold.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], or [`Error::InvalidDims`] if a linear `min > max`.
    pub fn cell_box(layout: &Layout, bounds: &[Option<(i64, i64)>]) -> Result<Self> {
        layout.check_dims(bounds.len())?;
        let mut tests = Vec::new();
        let mut kept = Vec::with_capacity(bounds.len());
        for (dim, (f, b)) in layout.fields().iter().zip(bounds).enumerate() {
            let Some((lo, hi)) = *b else {
                kept.push(None);
                continue;
            };
            if f.wrap > 0 {
                let n = i64::from(f.wrap);
                // `lo > hi` is read as running through the wrap point; an interval covering
                // every bin constrains nothing.
                if lo <= hi && hi - lo + 1 >= n {
                    kept.push(None);
                    continue;
                }
                let (rl, rh) = (lo.rem_euclid(n) as u128, hi.rem_euclid(n) as u128);
                tests.push(RawTest::new(f.shift, f.mask(), rl, rh));
                kept.push(Some((lo, hi)));
            } else {
                if lo > hi {
                    return Err(Error::InvalidDims {
                        dims: vec![dim],
                        reason: "region lower bound above upper bound",
                    });
                }
                let (min, max) = (i64::from(f.min), f.max());
                if hi < min || lo > max {
                    return Ok(Self::cells(layout, std::iter::empty()));
                }
                let (lo, hi) = (lo.max(min), hi.min(max));
                tests.push(RawTest::new(
                    f.shift,
                    f.mask(),
                    (lo - min) as u128,
                    (hi - min) as u128,
                ));
                kept.push(Some((lo, hi)));
            }
        }
        Ok(Self {
            layout: layout.clone(),
            kind: Kind::Box {
                bounds: kept,
                tests,
            },
        })
    }

    /// An explicit set of cells (e.g. the cells a goal was captured in).
    #[must_use]
    pub fn cells(layout: &Layout, cells: impl IntoIterator<Item = CellKey>) -> Self {
        Self {
            layout: layout.clone(),
            kind: Kind::Cells(cells.into_iter().collect()),
        }
    }

    /// The grid this region lives on.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Whether `key` is in the region.
    #[inline]
    #[must_use]
    pub fn contains(&self, key: CellKey) -> bool {
        match &self.kind {
            Kind::Box { tests, .. } => tests.iter().all(|t| t.passes(key.0)),
            Kind::Cells(set) => set.contains(&key),
        }
    }

    /// Σ weights[i] over keys[i] in the region (slices of equal length). The hot loop of a
    /// selection: tests are hoisted out of the per-cell loop and evaluated without early exit,
    /// so the loop has no data-dependent branch.
    #[inline]
    pub(crate) fn mass(&self, keys: &[CellKey], weights: &[f64]) -> f64 {
        match &self.kind {
            Kind::Box { tests, .. } => {
                let mut m = 0.0;
                if tests.iter().all(|t| t.word == 1) {
                    // The usual goal (X, Y, Z bounds: the top fields) reads only the high half.
                    for (k, w) in keys.iter().zip(weights) {
                        let h = (k.0 >> 64) as u64;
                        let inside = tests.iter().fold(true, |acc, t| acc & t.passes_word(h));
                        m += if inside { *w } else { 0.0 };
                    }
                } else {
                    for (k, w) in keys.iter().zip(weights) {
                        let inside = tests.iter().fold(true, |acc, t| acc & t.passes(k.0));
                        m += if inside { *w } else { 0.0 };
                    }
                }
                m
            }
            Kind::Cells(set) => keys
                .iter()
                .zip(weights)
                .filter(|(k, _)| set.contains(k))
                .map(|(_, w)| *w)
                .sum(),
        }
    }

    /// The explicit cell set, if this region is one.
    #[must_use]
    pub fn as_cells(&self) -> Option<&BTreeSet<CellKey>> {
        match &self.kind {
            Kind::Cells(set) => Some(set),
            Kind::Box { .. } => None,
        }
    }
}

/// A region seen through a tolerance kernel: membership weight Σ_k K(k)·[c + k ∈ region]
/// for every cell c. Built once per goal and evaluated against many histograms
/// ([`SparseHistogram::mass_in_blurred_region`](crate::SparseHistogram::mass_in_blurred_region)).
///
/// For a box it is Σ_k K(k)·[c ∈ box − k]: a weighted list of shifted boxes, one per distinct
/// shift of the constrained dimensions (a tolerance in θ does not move a Z-box at all), so
/// evaluating it is a few fast scans. An explicit cell set keeps the kernel and tests every
/// tap of every cell.
#[derive(Clone, Debug, PartialEq)]
pub enum BlurredRegion {
    /// Weighted shifted boxes, in tap-offset order (so sums are deterministic).
    Boxes {
        /// The grid.
        layout: Layout,
        /// (weight, shifted box) pairs; weights sum to 1.
        parts: Vec<(f64, Region)>,
    },
    /// An explicit set with its kernel.
    Cells {
        /// The cells.
        region: Region,
        /// The tolerance.
        kernel: Kernel,
    },
}

impl BlurredRegion {
    /// `region` blurred by `kernel`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if the kernel has other dimensions than the grid.
    pub fn new(region: &Region, kernel: &Kernel) -> Result<Self> {
        region.layout.check_dims(kernel.dims())?;
        let Kind::Box { bounds, .. } = &region.kind else {
            return Ok(Self::Cells {
                region: region.clone(),
                kernel: kernel.clone(),
            });
        };
        let dims: Vec<usize> = (0..bounds.len()).filter(|&d| bounds[d].is_some()).collect();
        let mut groups: BTreeMap<Vec<i32>, f64> = BTreeMap::new();
        for (off, kw) in kernel.taps() {
            let proj = dims.iter().map(|&d| off[d]).collect();
            *groups.entry(proj).or_insert(0.0) += kw;
        }
        let mut parts = Vec::with_capacity(groups.len());
        for (proj, kw) in groups {
            // c + k ∈ box  ⇔  c ∈ box − k (cells whose c + k is not representable are not in
            // the clipped, shifted box either).
            let mut moved = bounds.clone();
            for (&d, &o) in dims.iter().zip(&proj) {
                moved[d] = bounds[d].map(|(lo, hi)| (lo - i64::from(o), hi - i64::from(o)));
            }
            parts.push((kw, Region::cell_box(&region.layout, &moved)?));
        }
        Ok(Self::Boxes {
            layout: region.layout.clone(),
            parts,
        })
    }

    /// The grid.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        match self {
            Self::Boxes { layout, .. } => layout,
            Self::Cells { region, .. } => &region.layout,
        }
    }
}

#[derive(Serialize, Deserialize)]
enum RegionRepr {
    Box {
        layout: Layout,
        bounds: Vec<Option<(i64, i64)>>,
    },
    Cells {
        layout: Layout,
        cells: Vec<CellKey>,
    },
}

impl From<Region> for RegionRepr {
    fn from(r: Region) -> Self {
        match r.kind {
            Kind::Box { bounds, .. } => Self::Box {
                layout: r.layout,
                bounds,
            },
            Kind::Cells(set) => Self::Cells {
                layout: r.layout,
                cells: set.into_iter().collect(),
            },
        }
    }
}

impl TryFrom<RegionRepr> for Region {
    type Error = Error;

    fn try_from(r: RegionRepr) -> Result<Self> {
        match r {
            RegionRepr::Box { layout, bounds } => Self::cell_box(&layout, &bounds),
            RegionRepr::Cells { layout, cells } => {
                if let Some(bad) = cells.iter().find(|k| !layout.fits(**k)) {
                    return Err(Error::Corrupt {
                        what: format!("region cell {:#x} does not fit its layout", bad.0),
                    });
                }
                Ok(Self::cells(&layout, cells))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Discretizer;

    fn grid() -> Discretizer {
        Discretizer::builder()
            .linear("X", 0.0, 1.0)
            .angular("θ", 8)
            .build()
            .unwrap()
    }

    #[test]
    fn box_bounds_are_inclusive() {
        let g = grid();
        let r = Region::cell_box(g.layout(), &[Some((2, 4)), None]).unwrap();
        for x in [1.5, 2.0, 4.9, 5.0] {
            let inside = (2.0..5.0).contains(&x);
            assert_eq!(r.contains(g.cell(&[x, 1.0]).unwrap()), inside, "x = {x}");
        }
    }

    #[test]
    fn angular_intervals_wrap_through_pi() {
        let g = grid();
        let l = g.layout();
        // Bins 7, 0 (both sides of the ±π seam).
        let r = Region::cell_box(l, &[None, Some((7, 8))]).unwrap();
        let has = |bin: i64| r.contains(l.encode(&[0, bin]).unwrap());
        assert!(has(7) && has(0) && !has(1) && !has(6));
        // Spanning the whole circle constrains nothing.
        let all = Region::cell_box(l, &[None, Some((0, 7))]).unwrap();
        assert!((0..8).all(|b| all.contains(l.encode(&[0, b]).unwrap())));
    }

    #[test]
    fn reversed_interval_reaching_round_the_circle_holds_every_bin() {
        let g = grid();
        let l = g.layout();
        let r = Region::cell_box(l, &[None, Some((5, 4))]).unwrap();
        assert!((0..8).all(|b| r.contains(l.encode(&[0, b]).unwrap())));
        let r = Region::cell_box(l, &[None, Some((6, 1))]).unwrap();
        let inside: Vec<i64> = (0..8)
            .filter(|&b| r.contains(l.encode(&[0, b]).unwrap()))
            .collect();
        assert_eq!(inside, vec![0, 1, 6, 7]);
    }

    #[test]
    fn region_within_maps_continuous_bounds() {
        let g = grid();
        let r = g.region_within(&[Some((1.5, 3.2)), None]).unwrap();
        assert!(r.contains(g.cell(&[1.0, 0.0]).unwrap()));
        assert!(r.contains(g.cell(&[3.9, 0.0]).unwrap()));
        assert!(!r.contains(g.cell(&[4.0, 0.0]).unwrap()));
        assert!(g.region_within(&[Some((3.0, 1.0)), None]).is_err());
    }

    #[test]
    fn disjoint_linear_box_is_empty() {
        let g = Discretizer::builder()
            .linear_in("X", 0.0, 1.0, 0.0, 3.0)
            .build()
            .unwrap();
        let r = Region::cell_box(g.layout(), &[Some((10, 12))]).unwrap();
        assert!((0..4).all(|i| !r.contains(g.layout().encode(&[i]).unwrap())));
    }

    #[test]
    fn serde_round_trip() {
        let g = grid();
        let r = g.region_around(&[3.0, 0.0], &[Some(1), Some(2)]).unwrap();
        let back: Region = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(back, r);
        let c = Region::cells(g.layout(), [g.cell(&[0.0, 0.0]).unwrap()]);
        let back: Region = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
    }
}
