//! From a continuous state vector to an integer grid cell and back (paper §II-C: "we
//! discretize the observation vector").
//!
//! A cell is packed into one [`CellKey`] (a `u128`): every dimension gets a fixed bit field,
//! dimension 0 in the most significant bits, so keys are `Copy`, hash and compare in one
//! instruction pair, never allocate, and sort lexicographically by cell index. A bounded
//! dimension (angular, or linear with a range) gets exactly the bits its bin count needs; an
//! unbounded linear one gets an explicit or an even share of the rest: the 9-D object state
//! with three 36-bin angles gives each of its six linear dimensions 18 bits (±131072 bins,
//! ±1.3 km at 1 cm). Unlike a `Box<[i32]>` key, inserting into or querying a histogram never
//! allocates for the key, and a goal test is a mask and a compare on the packed bits.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::layout::{CellKey, FNV_OFFSET, Layout, fnv1a};
use crate::region::Region;
use crate::{Error, Result};

/// How one dimension is binned.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum DimKind {
    /// A position or scale: bin `i` covers `[origin + i·width, origin + (i+1)·width)`.
    Linear {
        /// Lower edge of bin 0.
        origin: f64,
        /// Bin width, > 0.
        width: f64,
        /// Values outside `[min, max]` are refused; `None` accepts any finite value the key holds.
        range: Option<(f64, f64)>,
    },
    /// An angle: values wrap modulo `period` (2π for radians, i.e. onto (−π, π]) and the circle
    /// is split into `bins` equal bins starting at `origin`.
    Angular {
        /// Lower edge of bin 0 (−π for the usual (−π, π] convention).
        origin: f64,
        /// Length of the circle, > 0.
        period: f64,
        /// Bins on the circle, ≥ 1.
        bins: u32,
    },
}

/// One configured dimension: a name for error messages, its binning and optionally the key
/// bits an unbounded linear dimension gets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DimSpec {
    /// Name used in error messages (e.g. `"X"`, `"θz"`).
    pub name: String,
    /// How values are binned.
    pub kind: DimKind,
    /// Key bits for an unbounded linear dimension (1..=32); `None` shares the remaining bits
    /// evenly. Ignored (must be `None`) for bounded dimensions, which get what they need.
    pub bits: Option<u8>,
}

/// Maps D-dimensional state vectors to grid cells ([`CellKey`]) and back to cell centres.
///
/// Built once by [`DiscretizerBuilder`], which validates every dimension:
///
/// | name | default | meaning | range |
/// |---|---|---|---|
/// | `origin` (linear) | — | lower edge of bin 0 | finite |
/// | `width` (linear) | — | bin width (1 cm for X/Y/Z, DESIGN.md) | finite, > 0 |
/// | `range` (linear) | none | accepted values `[min, max]`; outside → [`Error::OutOfRange`] | finite, min ≤ max |
/// | `origin` (angular) | −π | lower edge of bin 0 | finite |
/// | `period` (angular) | 2π | circle length; values wrap modulo it | finite, > 0 |
/// | `bins` (angular) | — | bins on the circle | ≥ 1 |
/// | `bits` (unbounded linear) | even share of 128 | key bits, index range ±2^(bits−1) | 1..=32 |
#[derive(Clone, Debug, PartialEq)]
pub struct Discretizer {
    specs: Vec<DimSpec>,
    layout: Layout,
}

impl Discretizer {
    /// Start configuring a grid.
    pub fn builder() -> DiscretizerBuilder {
        DiscretizerBuilder::default()
    }

    /// The packing of this grid's keys.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Number of dimensions.
    #[must_use]
    pub fn dims(&self) -> usize {
        self.specs.len()
    }

    /// The validated dimension configurations.
    #[must_use]
    pub fn specs(&self) -> &[DimSpec] {
        &self.specs
    }

    /// The cell holding `x`. Allocation-free.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NotFinite`], [`Error::OutOfRange`] or
    /// [`Error::IndexOutOfKeyRange`] (value beyond what the key's bits hold).
    pub fn cell(&self, x: &[f64]) -> Result<CellKey> {
        self.layout.check_dims(x.len())?;
        let mut key = 0u128;
        for (dim, ((spec, f), &v)) in self
            .specs
            .iter()
            .zip(self.layout.fields().iter())
            .zip(x)
            .enumerate()
        {
            let index = self.index_of(dim, spec, v)?;
            key |= f.to_raw(index).ok_or(Error::IndexOutOfKeyRange {
                dim,
                index,
                min: i64::from(f.min),
                max: f.max(),
            })? << f.shift;
        }
        Ok(CellKey(key))
    }

    /// Cell index of value `v` in dimension `dim` (no key-range check).
    fn index_of(&self, dim: usize, spec: &DimSpec, v: f64) -> Result<i64> {
        if !v.is_finite() {
            return Err(Error::NotFinite {
                dim,
                name: spec.name.clone(),
                value: v,
            });
        }
        match spec.kind {
            DimKind::Linear {
                origin,
                width,
                range,
            } => {
                if let Some((min, max)) = range
                    && !(min..=max).contains(&v)
                {
                    return Err(Error::OutOfRange {
                        dim,
                        name: spec.name.clone(),
                        value: v,
                        min,
                        max,
                    });
                }
                Ok(floor_i64((v - origin) / width))
            }
            DimKind::Angular {
                origin,
                period,
                bins,
            } => {
                // Turns from `origin`, wrapped to [0, 1) by subtracting the floor (cheaper than
                // `rem_euclid`, which is an fmod call on the hot path).
                let turns = (v - origin) / period;
                let frac = turns - floor_i64(turns) as f64;
                let i = floor_i64(frac * f64::from(bins));
                // Rounding can land exactly on 1.0 for tiny negative inputs.
                Ok(i.clamp(0, i64::from(bins) - 1))
            }
        }
    }

    /// `[lower, upper)` edges of `key`'s bin in `dim` (angular edges unwrapped, lower in
    /// `[origin, origin + period)`), or `None` if `dim` is out of range.
    #[must_use]
    pub fn bin_edges(&self, key: CellKey, dim: usize) -> Option<(f64, f64)> {
        let spec = self.specs.get(dim)?;
        let i = self.layout.fields()[dim].index(key.0) as f64;
        Some(match spec.kind {
            DimKind::Linear { origin, width, .. } => {
                (origin + i * width, origin + (i + 1.0) * width)
            }
            DimKind::Angular {
                origin,
                period,
                bins,
            } => {
                let w = period / f64::from(bins);
                (origin + i * w, origin + (i + 1.0) * w)
            }
        })
    }

    /// Centre of `key`'s cell written into `out` (angles wrapped to (−period/2, period/2]).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] if `out` has the wrong length.
    pub fn centre_into(&self, key: CellKey, out: &mut [f64]) -> Result<()> {
        self.layout.check_dims(out.len())?;
        for (dim, o) in out.iter_mut().enumerate() {
            let (lo, hi) = self.bin_edges(key, dim).unwrap_or((0.0, 0.0));
            let c = 0.5 * (lo + hi);
            *o = match self.specs[dim].kind {
                DimKind::Angular { period, .. } => wrap_half_open(c, period),
                DimKind::Linear { .. } => c,
            };
        }
        Ok(())
    }

    /// Centre of `key`'s cell (angles wrapped to (−period/2, period/2]).
    #[must_use]
    pub fn centre(&self, key: CellKey) -> Vec<f64> {
        let mut out = vec![0.0; self.dims()];
        // Length matches by construction.
        let _ = self.centre_into(key, &mut out);
        out
    }

    /// The grid restricted to the kept dimensions (strictly increasing): the grid of a
    /// histogram marginalised with [`SparseHistogram::marginalize`](crate::SparseHistogram::marginalize).
    ///
    /// # Errors
    /// [`Error::InvalidDims`].
    pub fn project(&self, keep: &[usize]) -> Result<Self> {
        let layout = self.layout.project(keep)?;
        let specs = keep.iter().map(|&d| self.specs[d].clone()).collect();
        Ok(Self { specs, layout })
    }

    /// The region of cells within `radius[d]` bins of `x`'s cell in every dimension
    /// (`None` = any value in that dimension): a goal with a box tolerance.
    ///
    /// # Errors
    /// As [`Discretizer::cell`], plus [`Error::DimensionMismatch`] for `radius`.
    pub fn region_around(&self, x: &[f64], radius: &[Option<u32>]) -> Result<Region> {
        let key = self.cell(x)?;
        self.layout.check_dims(radius.len())?;
        let bounds: Vec<Option<(i64, i64)>> = radius
            .iter()
            .enumerate()
            .map(|(d, r)| {
                r.map(|r| {
                    let i = self.layout.fields()[d].index(key.0);
                    (i - i64::from(r), i + i64::from(r))
                })
            })
            .collect();
        Region::cell_box(&self.layout, &bounds)
    }

    /// The region of cells overlapping `[min, max]` in every bounded dimension (`None` = any):
    /// e.g. "Z at chest height ± 3 cm, anything else". Angular bounds may wrap (`min > max`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`], [`Error::NotFinite`] or [`Error::InvalidDimension`]
    /// (`min > max` on a linear dimension).
    pub fn region_within(&self, bounds: &[Option<(f64, f64)>]) -> Result<Region> {
        self.layout.check_dims(bounds.len())?;
        let mut cells = Vec::with_capacity(bounds.len());
        for (dim, (spec, b)) in self.specs.iter().zip(bounds).enumerate() {
            let Some((lo, hi)) = *b else {
                cells.push(None);
                continue;
            };
            let ilo = self.index_of(dim, &unranged(spec), lo)?;
            let ihi = self.index_of(dim, &unranged(spec), hi)?;
            match spec.kind {
                DimKind::Linear { .. } => {
                    if lo > hi {
                        return Err(Error::InvalidDimension {
                            dim,
                            name: spec.name.clone(),
                            field: "region bounds",
                            reason: format!("min {lo} > max {hi}"),
                        });
                    }
                    cells.push(Some((ilo, ihi)));
                }
                DimKind::Angular { period, .. } => {
                    if (hi - lo).abs() >= period {
                        cells.push(None);
                    } else {
                        cells.push(Some((ilo, ihi)));
                    }
                }
            }
        }
        Region::cell_box(&self.layout, &cells)
    }
}

/// The same spec without a range, so region bounds may reach past the accepted values.
fn unranged(spec: &DimSpec) -> DimSpec {
    let mut s = spec.clone();
    if let DimKind::Linear { range, .. } = &mut s.kind {
        *range = None;
    }
    s
}

/// ⌊t⌋ as an integer, saturating beyond i64 (anything that far is outside every key range).
/// `f64::floor` is a libm call on the baseline x86-64 target; this is a cast and a compare.
#[inline]
fn floor_i64(t: f64) -> i64 {
    let i = t as i64;
    if (i as f64) > t {
        i.saturating_sub(1)
    } else {
        i
    }
}

/// `v` wrapped into `(−period/2, period/2]`.
fn wrap_half_open(v: f64, period: f64) -> f64 {
    let half = 0.5 * period;
    let turns = (v + half) / period;
    let w = (turns - turns.floor()) * period - half;
    if w <= -half { w + period } else { w }
}

impl Serialize for Discretizer {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        // The layout is derived: storing the specs alone keeps files small and makes
        // deserialisation re-run every check of `build()`.
        self.specs.serialize(s)
    }
}

impl<'de> Deserialize<'de> for Discretizer {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let specs = Vec::<DimSpec>::deserialize(d)?;
        DiscretizerBuilder { specs }
            .build()
            .map_err(serde::de::Error::custom)
    }
}

/// Consuming builder for [`Discretizer`]; see its table for every setting and its range.
#[derive(Clone, Debug, Default)]
#[must_use]
pub struct DiscretizerBuilder {
    specs: Vec<DimSpec>,
}

impl DiscretizerBuilder {
    /// Add an unbounded linear dimension.
    pub fn linear(self, name: impl Into<String>, origin: f64, width: f64) -> Self {
        self.dim(DimSpec {
            name: name.into(),
            kind: DimKind::Linear {
                origin,
                width,
                range: None,
            },
            bits: None,
        })
    }

    /// Add a linear dimension accepting values in `[min, max]` only.
    pub fn linear_in(
        self,
        name: impl Into<String>,
        origin: f64,
        width: f64,
        min: f64,
        max: f64,
    ) -> Self {
        self.dim(DimSpec {
            name: name.into(),
            kind: DimKind::Linear {
                origin,
                width,
                range: Some((min, max)),
            },
            bits: None,
        })
    }

    /// Add an angle in radians, wrapped onto (−π, π] and split into `bins` bins from −π.
    pub fn angular(self, name: impl Into<String>, bins: u32) -> Self {
        self.dim(DimSpec {
            name: name.into(),
            kind: DimKind::Angular {
                origin: -PI,
                period: 2.0 * PI,
                bins,
            },
            bits: None,
        })
    }

    /// Add any configured dimension.
    pub fn dim(mut self, spec: DimSpec) -> Self {
        self.specs.push(spec);
        self
    }

    /// The paper's 9-D object observation [X, Y, Z, θx, θy, θz, σx, σy, σz] (§II-C):
    /// positions in bins of `position_width` (DESIGN.md: 1 cm), angles in `angle_bins` bins
    /// around the circle, scales in bins of `scale_width`.
    ///
    /// The cells are *centred* on the resting state — position 0, angle 0, scale 1 — not
    /// bounded by it: an object at rest jitters by a fraction of a millimetre or degree from
    /// one observation to the next, and with a cell edge at its value it would fall on either
    /// side of it at random (the same box at rest read as two states).
    pub fn object_state(position_width: f64, angle_bins: u32, scale_width: f64) -> Self {
        let half_angle = PI / f64::from(angle_bins.max(1));
        let angular = |name: &str| DimSpec {
            name: name.into(),
            kind: DimKind::Angular {
                origin: -PI - half_angle,
                period: 2.0 * PI,
                bins: angle_bins,
            },
            bits: None,
        };
        Self::default()
            .linear("X", -0.5 * position_width, position_width)
            .linear("Y", -0.5 * position_width, position_width)
            .linear("Z", -0.5 * position_width, position_width)
            .dim(angular("θx"))
            .dim(angular("θy"))
            .dim(angular("θz"))
            .linear("σx", 1.0 - 0.5 * scale_width, scale_width)
            .linear("σy", 1.0 - 0.5 * scale_width, scale_width)
            .linear("σz", 1.0 - 0.5 * scale_width, scale_width)
    }

    /// Validate every dimension and pack the key layout.
    ///
    /// # Errors
    /// [`Error::NoDimensions`], [`Error::InvalidDimension`] naming the dimension and the
    /// setting, or [`Error::KeyTooWide`].
    pub fn build(self) -> Result<Discretizer> {
        if self.specs.is_empty() {
            return Err(Error::NoDimensions);
        }
        // (bits, min, wrap) per dimension; bits 0 = unbounded, decided below.
        let mut fields: Vec<(u8, i32, u32)> = Vec::with_capacity(self.specs.len());
        for (dim, spec) in self.specs.iter().enumerate() {
            let bad = |field: &'static str, reason: String| Error::InvalidDimension {
                dim,
                name: spec.name.clone(),
                field,
                reason,
            };
            match spec.kind {
                DimKind::Linear {
                    origin,
                    width,
                    range,
                } => {
                    if !origin.is_finite() {
                        return Err(bad("origin", format!("{origin} is not finite")));
                    }
                    if !(width.is_finite() && width > 0.0) {
                        return Err(bad("width", format!("{width} must be finite and > 0")));
                    }
                    match range {
                        Some((min, max)) => {
                            if !(min.is_finite() && max.is_finite() && min <= max) {
                                return Err(bad(
                                    "range",
                                    format!("[{min}, {max}] must be finite with min ≤ max"),
                                ));
                            }
                            if spec.bits.is_some() {
                                return Err(bad(
                                    "bits",
                                    "a ranged dimension sizes its own key field".into(),
                                ));
                            }
                            let lo = ((min - origin) / width).floor();
                            let hi = ((max - origin) / width).floor();
                            if lo < f64::from(i32::MIN) || hi > f64::from(i32::MAX) {
                                return Err(bad(
                                    "range",
                                    "more bins than an i32 index holds".into(),
                                ));
                            }
                            let n = (hi - lo) as u64 + 1;
                            let bits = bits_for(n);
                            if bits > 32 || lo as i64 + (1i64 << bits) - 1 > i64::from(i32::MAX) {
                                return Err(bad(
                                    "range",
                                    format!("{n} bins need more than 32 key bits"),
                                ));
                            }
                            fields.push((bits as u8, lo as i32, 0));
                        }
                        None => match spec.bits {
                            Some(b) if (1..=32).contains(&b) => {
                                fields.push((b, i32::MIN >> (32 - b), 0))
                            }
                            Some(b) => return Err(bad("bits", format!("{b} is not in 1..=32"))),
                            None => fields.push((0, 0, 0)),
                        },
                    }
                }
                DimKind::Angular {
                    origin,
                    period,
                    bins,
                } => {
                    if !origin.is_finite() {
                        return Err(bad("origin", format!("{origin} is not finite")));
                    }
                    if !(period.is_finite() && period > 0.0) {
                        return Err(bad("period", format!("{period} must be finite and > 0")));
                    }
                    if bins == 0 {
                        return Err(bad(
                            "bins",
                            "an angular dimension needs at least one bin".into(),
                        ));
                    }
                    if spec.bits.is_some() {
                        return Err(bad(
                            "bits",
                            "an angular dimension sizes its own key field".into(),
                        ));
                    }
                    fields.push((bits_for(u64::from(bins)) as u8, 0, bins));
                }
            }
        }
        let fixed: u32 = fields.iter().map(|f| u32::from(f.0)).sum();
        let open = fields.iter().filter(|f| f.0 == 0).count() as u32;
        if let Some(share) = 128u32.saturating_sub(fixed).checked_div(open) {
            if share == 0 {
                return Err(Error::KeyTooWide { bits: fixed + open });
            }
            let share = share.min(32) as u8;
            for f in fields.iter_mut().filter(|f| f.0 == 0) {
                *f = (share, i32::MIN >> (32 - share), 0);
            }
        }
        let layout = Layout::pack(
            fields
                .into_iter()
                .zip(&self.specs)
                .map(|((bits, min, wrap), spec)| (bits, min, wrap, fingerprint(spec))),
        )?;
        Ok(Discretizer {
            specs: self.specs,
            layout,
        })
    }
}

/// A fingerprint of one dimension's binning settings.
fn fingerprint(s: &DimSpec) -> u64 {
    {
        let h = fnv1a(FNV_OFFSET, s.name.as_bytes());
        let nums: [f64; 4] = match s.kind {
            DimKind::Linear {
                origin,
                width,
                range,
            } => {
                let (a, b) = range.unwrap_or((f64::NAN, f64::NAN));
                [origin, width, a, b]
            }
            DimKind::Angular {
                origin,
                period,
                bins,
            } => [origin, period, f64::from(bins), -1.0],
        };
        nums.iter()
            .fold(h, |h, v| fnv1a(h, &v.to_bits().to_le_bytes()))
    }
}

/// Bits needed to store `n ≥ 1` distinct values (at least 1).
fn bits_for(n: u64) -> u32 {
    (64 - (n.max(2) - 1).leading_zeros()).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn grid() -> Discretizer {
        Discretizer::builder()
            .linear("X", 0.0, 0.01)
            .linear_in("Z", -1.0, 0.05, -1.0, 1.0)
            .angular("θ", 36)
            .build()
            .unwrap()
    }

    #[test]
    fn floor_matches_f64_floor() {
        for t in [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999,
            -2.000_001,
            1e15 + 0.5,
            -1e15 - 0.5,
        ] {
            assert_eq!(floor_i64(t), t.floor() as i64, "t = {t}");
        }
        assert_eq!(floor_i64(1e300), i64::MAX);
        assert_eq!(floor_i64(-1e300), i64::MIN);
    }

    #[test]
    fn bits_for_counts_values() {
        assert_eq!(bits_for(1), 1);
        assert_eq!(bits_for(2), 1);
        assert_eq!(bits_for(3), 2);
        assert_eq!(bits_for(36), 6);
        assert_eq!(bits_for(1 << 20), 20);
    }

    #[test]
    fn unbounded_dims_share_the_remaining_bits() {
        let d = grid();
        let f = d.layout().fields();
        // Z: 41 bins -> 6 bits; θ: 36 bins -> 6 bits; X gets min(32, 116).
        assert_eq!((f[1].bits, f[2].bits, f[0].bits), (6, 6, 32));
        let nine = DiscretizerBuilder::object_state(0.01, 36, 0.1)
            .build()
            .unwrap();
        let f = nine.layout().fields();
        assert_eq!(f[3].bits, 6);
        // 128 - 18 = 110 over six linear dims.
        assert_eq!(f[0].bits, 18);
    }

    #[test]
    fn cell_and_centre_round_trip() {
        let d = grid();
        let x = [0.123, 0.31, 3.0];
        let key = d.cell(&x).unwrap();
        // θ: (3 + π) / 10° = 35.2.
        assert_eq!(d.layout().decode(key), vec![12, 26, 35]);
        let c = d.centre(key);
        assert_relative_eq!(c[0], 0.125, epsilon = 1e-12);
        assert_relative_eq!(c[1], 0.325, epsilon = 1e-12);
        // Bin 35 of 36 from −π covers [−π + 35·10°, π).
        assert_relative_eq!(c[2], -PI + 35.5 * (2.0 * PI / 36.0), epsilon = 1e-12);
        assert_eq!(d.cell(&c).unwrap(), key);
    }

    #[test]
    fn angles_wrap_onto_the_circle() {
        let d = grid();
        let a = d.cell(&[0.0, 0.0, 0.1]).unwrap();
        let b = d.cell(&[0.0, 0.0, 0.1 + 2.0 * PI]).unwrap();
        let c = d.cell(&[0.0, 0.0, 0.1 - 4.0 * PI]).unwrap();
        assert_eq!(a, b);
        assert_eq!(a, c);
        // π and −π are the same angle.
        assert_eq!(
            d.cell(&[0.0, 0.0, PI]).unwrap(),
            d.cell(&[0.0, 0.0, -PI]).unwrap()
        );
        // Centres are reported in (−π, π].
        let top = d.cell(&[0.0, 0.0, PI - 1e-3]).unwrap();
        assert!(d.centre(top)[2] <= PI && d.centre(top)[2] > 0.0);
    }

    #[test]
    fn bad_values_are_typed_errors() {
        let d = grid();
        assert!(matches!(
            d.cell(&[0.0, 0.0]),
            Err(Error::DimensionMismatch {
                expected: 3,
                got: 2
            })
        ));
        assert!(matches!(
            d.cell(&[f64::NAN, 0.0, 0.0]),
            Err(Error::NotFinite { dim: 0, .. })
        ));
        assert!(matches!(
            d.cell(&[0.0, 0.0, f64::INFINITY]),
            Err(Error::NotFinite { dim: 2, .. })
        ));
        assert!(matches!(
            d.cell(&[0.0, 1.5, 0.0]),
            Err(Error::OutOfRange { dim: 1, .. })
        ));
        assert!(matches!(
            d.cell(&[1e300, 0.0, 0.0]),
            Err(Error::IndexOutOfKeyRange { dim: 0, .. })
        ));
    }

    #[test]
    fn bad_configuration_is_refused_at_build() {
        assert_eq!(Discretizer::builder().build(), Err(Error::NoDimensions));
        assert!(matches!(
            Discretizer::builder().linear("X", 0.0, 0.0).build(),
            Err(Error::InvalidDimension { field: "width", .. })
        ));
        assert!(matches!(
            Discretizer::builder().linear("X", f64::NAN, 1.0).build(),
            Err(Error::InvalidDimension {
                field: "origin",
                ..
            })
        ));
        assert!(matches!(
            Discretizer::builder()
                .linear_in("X", 0.0, 1.0, 2.0, 1.0)
                .build(),
            Err(Error::InvalidDimension { field: "range", .. })
        ));
        assert!(matches!(
            Discretizer::builder().angular("θ", 0).build(),
            Err(Error::InvalidDimension { field: "bins", .. })
        ));
        let wide = (0..5).fold(Discretizer::builder(), |b, i| {
            b.dim(DimSpec {
                name: format!("d{i}"),
                kind: DimKind::Linear {
                    origin: 0.0,
                    width: 1.0,
                    range: None,
                },
                bits: Some(32),
            })
        });
        assert_eq!(wide.build(), Err(Error::KeyTooWide { bits: 160 }));
    }

    #[test]
    fn keys_sort_lexicographically_by_index() {
        let d = Discretizer::builder()
            .linear("a", 0.0, 1.0)
            .linear("b", 0.0, 1.0)
            .build()
            .unwrap();
        let k = |a: f64, b: f64| d.cell(&[a, b]).unwrap();
        assert!(k(-1.0, 5.0) < k(0.0, -5.0));
        assert!(k(0.0, -5.0) < k(0.0, 4.0));
    }

    #[test]
    fn project_keeps_bins_of_the_kept_dimensions() {
        let d = grid();
        let p = d.project(&[0, 2]).unwrap();
        assert_eq!(p.dims(), 2);
        let full = d.cell(&[0.5, 0.0, 1.0]).unwrap();
        let part = p.cell(&[0.5, 1.0]).unwrap();
        assert_eq!(
            p.layout().decode(part),
            vec![d.layout().decode(full)[0], d.layout().decode(full)[2]]
        );
        assert!(matches!(d.project(&[2, 0]), Err(Error::InvalidDims { .. })));
    }

    #[test]
    fn serde_round_trip_rebuilds_and_validates() {
        let d = grid();
        let json = serde_json::to_string(&d).unwrap();
        let back: Discretizer = serde_json::from_str(&json).unwrap();
        assert_eq!(back, d);
        let broken = json.replace("0.05", "-0.05");
        assert!(serde_json::from_str::<Discretizer>(&broken).is_err());
    }
}

#[cfg(test)]
mod object_state_tests {
    use super::*;

    #[test]
    fn object_state_cells_are_centred_on_the_resting_state() {
        let d = DiscretizerBuilder::object_state(0.01, 36, 0.1)
            .build()
            .unwrap();
        let rest = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let key = d.cell(&rest).unwrap();
        // Jitter well inside half a cell either way stays in the same cell.
        for sign in [-1.0, 1.0] {
            let jittered: Vec<f64> = rest
                .iter()
                .enumerate()
                .map(|(i, v)| v + sign * if (3..6).contains(&i) { 0.01 } else { 0.002 })
                .collect();
            assert_eq!(d.cell(&jittered).unwrap(), key);
        }
        let centre = d.centre(key);
        for (c, r) in centre.iter().zip(rest) {
            assert!((c - r).abs() < 1e-12, "{centre:?}");
        }
    }
}
