//! Validated observation sequences.

use serde::{Deserialize, Serialize};

use crate::{HmmError, Result};

/// Largest magnitude accepted in an observation. Joint angles are a few radians; anything
/// near this bound is a unit or parsing bug, and squaring it would overflow the Mahalanobis
/// term to infinity.
pub const MAX_ABS_VALUE: f64 = 1e15;

/// A sequence of `len` frames of `dim` values, stored frame-major.
///
/// Construction checks that every value is finite and within [`MAX_ABS_VALUE`], so NaN or
/// Inf never reaches a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SequenceData", into = "SequenceData")]
pub struct Sequence {
    dim: usize,
    data: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
struct SequenceData {
    dim: usize,
    data: Vec<f64>,
}

impl TryFrom<SequenceData> for Sequence {
    type Error = HmmError;
    fn try_from(d: SequenceData) -> Result<Self> {
        Sequence::from_flat(d.dim, d.data)
    }
}

impl From<Sequence> for SequenceData {
    fn from(s: Sequence) -> Self {
        SequenceData {
            dim: s.dim,
            data: s.data,
        }
    }
}

impl Sequence {
    /// Builds a sequence from frame-major data (`data.len()` must be a multiple of `dim`).
    pub fn from_flat(dim: usize, data: Vec<f64>) -> Result<Self> {
        if dim == 0 {
            return Err(HmmError::InvalidParameter {
                name: "dim",
                reason: "observation dimension must be at least 1".into(),
            });
        }
        if !data.len().is_multiple_of(dim) {
            return Err(HmmError::DimensionMismatch {
                expected: dim,
                got: data.len() % dim,
            });
        }
        if data.is_empty() {
            return Err(HmmError::EmptySequence { sequence: 0 });
        }
        validate_values(&data, dim)?;
        Ok(Sequence { dim, data })
    }

    /// Builds a sequence from a slice of frames, each of the same length.
    pub fn from_frames<F: AsRef<[f64]>>(frames: &[F]) -> Result<Self> {
        let first = frames
            .first()
            .ok_or(HmmError::EmptySequence { sequence: 0 })?;
        let dim = first.as_ref().len();
        let mut data = Vec::with_capacity(dim * frames.len());
        for f in frames {
            let f = f.as_ref();
            if f.len() != dim {
                return Err(HmmError::DimensionMismatch {
                    expected: dim,
                    got: f.len(),
                });
            }
            data.extend_from_slice(f);
        }
        Sequence::from_flat(dim, data)
    }

    /// Observation dimension D.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of frames T.
    pub fn len(&self) -> usize {
        self.data.len() / self.dim
    }

    /// Always false: a `Sequence` has at least one frame.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Frame `t` (panics if `t >= len()`, like slice indexing).
    pub fn frame(&self, t: usize) -> &[f64] {
        &self.data[t * self.dim..(t + 1) * self.dim]
    }

    /// Iterator over the frames.
    pub fn frames(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        self.data.chunks_exact(self.dim)
    }

    /// The frame-major values.
    pub fn as_flat(&self) -> &[f64] {
        &self.data
    }
}

/// Checks that a frame-major buffer holds only finite values within [`MAX_ABS_VALUE`].
pub(crate) fn validate_values(data: &[f64], dim: usize) -> Result<()> {
    match data
        .iter()
        .position(|v| !v.is_finite() || v.abs() > MAX_ABS_VALUE)
    {
        Some(i) => Err(HmmError::NonFiniteValue {
            frame: i / dim,
            dim: i % dim,
            value: data[i],
        }),
        None => Ok(()),
    }
}

/// Checks one frame (used by the online filter).
pub(crate) fn validate_frame(frame: &[f64], dim: usize) -> Result<()> {
    if frame.len() != dim {
        return Err(HmmError::DimensionMismatch {
            expected: dim,
            got: frame.len(),
        });
    }
    validate_values(frame, dim)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_nan_inf_and_absurd_values_naming_the_frame() {
        let err = Sequence::from_flat(2, vec![0.0, 1.0, f64::NAN, 0.0]).unwrap_err();
        assert!(matches!(
            err,
            HmmError::NonFiniteValue {
                frame: 1,
                dim: 0,
                ..
            }
        ));
        let err = Sequence::from_flat(2, vec![0.0, f64::INFINITY]).unwrap_err();
        assert!(matches!(
            err,
            HmmError::NonFiniteValue {
                frame: 0,
                dim: 1,
                ..
            }
        ));
        assert!(Sequence::from_flat(1, vec![1e300]).is_err());
    }

    #[test]
    fn rejects_ragged_and_empty_input() {
        assert!(matches!(
            Sequence::from_flat(3, vec![0.0; 4]),
            Err(HmmError::DimensionMismatch { .. })
        ));
        assert!(matches!(
            Sequence::from_flat(3, vec![]),
            Err(HmmError::EmptySequence { .. })
        ));
        assert!(Sequence::from_frames(&[vec![1.0, 2.0], vec![1.0]]).is_err());
        assert!(Sequence::from_frames::<Vec<f64>>(&[]).is_err());
    }

    #[test]
    fn serde_round_trip_revalidates() {
        let s = Sequence::from_frames(&[[1.0, 2.0], [3.0, 4.0]]).unwrap();
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<Sequence>(&json).unwrap(), s);
        assert!(serde_json::from_str::<Sequence>(r#"{"dim":2,"data":[1.0]}"#).is_err());
    }
}
