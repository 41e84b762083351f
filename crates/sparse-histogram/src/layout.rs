//! Packed grid cells: a [`CellKey`] holds every dimension's bin index in its own bit field,
//! and a [`Layout`] says where each field sits (see the discretizer's docs for why). The
//! discretizer makes keys from states; regions and histograms only read them.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// A packed grid cell: every dimension's index in its own bit field (see [`Layout`]).
///
/// Keys only mean something together with the [`Layout`] that packed them.
/// Serialised as the bare `u128`; containers store their [`Layout`] beside it and check on
/// load that every key fits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct CellKey(pub(crate) u128);

impl CellKey {
    /// The packed bits (for hashing or debugging; decode with [`Layout::decode`]).
    #[must_use]
    pub fn raw(self) -> u128 {
        self.0
    }
}

/// One dimension's bit field inside a [`CellKey`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct Field {
    /// Position of the field's lowest bit.
    pub(crate) shift: u8,
    /// Width of the field, 1..=32.
    pub(crate) bits: u8,
    /// Cell index stored as raw 0.
    pub(crate) min: i32,
    /// Number of bins on the circle for angular dimensions (indices wrap modulo it), 0 if linear.
    pub(crate) wrap: u32,
    /// Fingerprint of the dimension's binning (name, origin, width or period, range).
    pub(crate) print: u64,
}

impl Field {
    #[inline]
    pub(crate) fn mask(self) -> u128 {
        (1u128 << self.bits) - 1
    }

    #[inline]
    pub(crate) fn max(self) -> i64 {
        i64::from(self.min) + (1i64 << self.bits) - 1
    }

    /// Raw field value of `key`.
    #[inline]
    pub(crate) fn raw(self, key: u128) -> u128 {
        (key >> self.shift) & self.mask()
    }

    /// Cell index of `key` in this dimension.
    #[inline]
    pub(crate) fn index(self, key: u128) -> i64 {
        // The raw value has at most 32 bits.
        self.raw(key) as i64 + i64::from(self.min)
    }

    /// Raw value for cell index `index` (wrapped if angular), or `None` if it does not fit.
    #[inline]
    pub(crate) fn to_raw(self, index: i64) -> Option<u128> {
        let n = i64::from(self.wrap);
        // Integer division only when an angular index actually left [0, bins).
        let index = if n > 0 && !(0..n).contains(&index) {
            index.rem_euclid(n)
        } else {
            index
        };
        let raw = index.checked_sub(i64::from(self.min))?;
        (0..=(1i64 << self.bits) - 1)
            .contains(&raw)
            .then_some(raw as u128)
    }
}

/// How a grid packs cell indices into keys. Shared (cheaply cloned) by every histogram on
/// the grid; two histograms combine only if their layouts are equal.
///
/// Besides the bit fields it carries a fingerprint of the grid's bins (origins, widths,
/// periods, names), so two grids that pack alike but bin differently (1 cm vs 5 cm) are
/// still told apart.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    fields: Arc<[Field]>,
}

/// FNV-1a, 64 bit: a fixed, dependency-free hash so fingerprints are the same on every run
/// and machine (they are serialised).
pub(crate) fn fnv1a(seed: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(seed, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

pub(crate) const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

impl Layout {
    pub(crate) fn from_fields(fields: Vec<Field>) -> Result<Self> {
        if fields.is_empty() {
            return Err(Error::NoDimensions);
        }
        let total: u32 = fields.iter().map(|f| u32::from(f.bits)).sum();
        if total > 128 {
            return Err(Error::KeyTooWide { bits: total });
        }
        let mut expected_shift = total;
        for (dim, f) in fields.iter().enumerate() {
            let corrupt = |what: &str| Error::Corrupt {
                what: format!("layout dimension {dim}: {what}"),
            };
            if f.bits == 0 || f.bits > 32 {
                return Err(corrupt("field width must be 1..=32 bits"));
            }
            expected_shift -= u32::from(f.bits);
            if u32::from(f.shift) != expected_shift {
                return Err(corrupt(
                    "fields must be packed contiguously, dimension 0 highest",
                ));
            }
            if f.max() > i64::from(i32::MAX) {
                return Err(corrupt("index range exceeds i32"));
            }
            if f.wrap > 0 && (f.min != 0 || i64::from(f.wrap) > f.max() + 1) {
                return Err(corrupt("angular field must hold indices 0..bins"));
            }
        }
        Ok(Self {
            fields: fields.into(),
        })
    }

    /// Pack fields contiguously (dimension 0 highest) from (bits, min, wrap, print).
    pub(crate) fn pack(specs: impl IntoIterator<Item = (u8, i32, u32, u64)>) -> Result<Self> {
        let specs: Vec<_> = specs.into_iter().collect();
        let total: u32 = specs.iter().map(|s| u32::from(s.0)).sum();
        if total > 128 {
            return Err(Error::KeyTooWide { bits: total });
        }
        let mut shift = total;
        let fields = specs
            .into_iter()
            .map(|(bits, min, wrap, print)| {
                shift -= u32::from(bits);
                Field {
                    // `shift` < 128 here.
                    shift: shift as u8,
                    bits,
                    min,
                    wrap,
                    print,
                }
            })
            .collect();
        Self::from_fields(fields)
    }

    pub(crate) fn fields(&self) -> &[Field] {
        &self.fields
    }

    /// Number of dimensions.
    #[must_use]
    pub fn dims(&self) -> usize {
        self.fields.len()
    }

    /// Smallest and largest cell index a key can hold in `dim`, or `None` if `dim` is out of range.
    #[must_use]
    pub fn index_bounds(&self, dim: usize) -> Option<(i64, i64)> {
        self.fields.get(dim).map(|f| (i64::from(f.min), f.max()))
    }

    /// Bins on the circle if `dim` is angular (indices wrap modulo it), `None` if linear or absent.
    #[must_use]
    pub fn wrap_bins(&self, dim: usize) -> Option<u32> {
        self.fields
            .get(dim)
            .and_then(|f| (f.wrap > 0).then_some(f.wrap))
    }

    /// Pack cell indices into a key; angular indices wrap.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] or [`Error::IndexOutOfKeyRange`].
    pub fn encode(&self, indices: &[i64]) -> Result<CellKey> {
        self.check_dims(indices.len())?;
        let mut key = 0u128;
        for (dim, (f, &i)) in self.fields.iter().zip(indices).enumerate() {
            key |= f.to_raw(i).ok_or(Error::IndexOutOfKeyRange {
                dim,
                index: i,
                min: i64::from(f.min),
                max: f.max(),
            })? << f.shift;
        }
        Ok(CellKey(key))
    }

    /// The cell indices of `key`.
    #[must_use]
    pub fn decode(&self, key: CellKey) -> Vec<i64> {
        self.fields.iter().map(|f| f.index(key.0)).collect()
    }

    /// The cell index of `key` in `dim`, or `None` if `dim` is out of range.
    #[must_use]
    pub fn index(&self, key: CellKey, dim: usize) -> Option<i64> {
        self.fields.get(dim).map(|f| f.index(key.0))
    }

    /// The same cell moved by `delta[d]` bins in every dimension (wrapping angular ones), or
    /// `None` if it leaves the key range. `delta.len()` must equal `dims()` (checked by callers).
    #[inline]
    pub(crate) fn offset(&self, key: u128, delta: &[i32]) -> Option<u128> {
        let mut out = key;
        // Kernels are mostly zeros (a tolerance in Z only): touch only the moved fields.
        for (f, &d) in self.fields.iter().zip(delta) {
            if d != 0 {
                let raw = f.to_raw(f.index(key) + i64::from(d))?;
                out = (out & !(f.mask() << f.shift)) | (raw << f.shift);
            }
        }
        Some(out)
    }

    /// The layout of the kept dimensions (strictly increasing), repacked.
    pub(crate) fn project(&self, keep: &[usize]) -> Result<Self> {
        check_dim_list(keep, self.dims())?;
        Self::pack(keep.iter().map(|&d| {
            let f = self.fields[d];
            (f.bits, f.min, f.wrap, f.print)
        }))
    }

    /// Whether `key` could have been packed by this layout (used to validate loaded data).
    #[must_use]
    pub fn fits(&self, key: CellKey) -> bool {
        let total: u32 = self.fields.iter().map(|f| u32::from(f.bits)).sum();
        (total == 128 || key.0 >> total == 0)
            && self
                .fields
                .iter()
                .all(|f| f.wrap == 0 || f.raw(key.0) < u128::from(f.wrap))
    }

    pub(crate) fn check_dims(&self, got: usize) -> Result<()> {
        if got == self.dims() {
            Ok(())
        } else {
            Err(Error::DimensionMismatch {
                expected: self.dims(),
                got,
            })
        }
    }

    pub(crate) fn check_same(&self, other: &Self) -> Result<()> {
        if Arc::ptr_eq(&self.fields, &other.fields) || self == other {
            Ok(())
        } else {
            Err(Error::LayoutMismatch {
                left_dims: self.dims(),
                right_dims: other.dims(),
            })
        }
    }
}

impl Serialize for Layout {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        self.fields.serialize(s)
    }
}

impl<'de> Deserialize<'de> for Layout {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let fields = Vec::<Field>::deserialize(d)?;
        Self::from_fields(fields).map_err(serde::de::Error::custom)
    }
}

/// `dims` must be non-empty, strictly increasing and below `n`.
pub(crate) fn check_dim_list(dims: &[usize], n: usize) -> Result<()> {
    let bad = |reason| {
        Err(Error::InvalidDims {
            dims: dims.to_vec(),
            reason,
        })
    };
    if dims.is_empty() {
        return bad("no dimension given");
    }
    if dims.windows(2).any(|w| w[0] >= w[1]) {
        return bad("dimensions must be strictly increasing");
    }
    if dims.iter().any(|&d| d >= n) {
        return bad("dimension index out of range");
    }
    Ok(())
}
