//! Small convolution kernels over cell offsets: the tolerance region around a goal (§II-C:
//! histograms "facilitate integration and convolution between arbitrary distributions").

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Most taps a kernel may have; a tolerance region is small by construction.
pub const MAX_TAPS: usize = 1 << 16;

/// A normalised kernel: weights over integer cell offsets, summing to 1, taps sorted by
/// offset so every pass over it is deterministic.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "KernelRepr", into = "KernelRepr")]
pub struct Kernel {
    dims: usize,
    /// `taps × dims` offsets, row-major.
    offsets: Vec<i32>,
    weights: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
struct KernelRepr {
    dims: usize,
    taps: Vec<(Vec<i32>, f64)>,
}

impl Kernel {
    /// A kernel from `(offset, weight)` taps; weights are normalised to sum to 1 and repeated
    /// offsets merged.
    ///
    /// # Errors
    /// [`Error::InvalidKernel`] for no dimensions, no taps, more than [`MAX_TAPS`] taps, an
    /// offset of the wrong length, or a weight that is not finite and > 0.
    pub fn new(dims: usize, taps: impl IntoIterator<Item = (Vec<i32>, f64)>) -> Result<Self> {
        let bad = |reason: String| Err(Error::InvalidKernel { reason });
        if dims == 0 {
            return bad("a kernel needs at least one dimension".into());
        }
        let mut taps: Vec<(Vec<i32>, f64)> = taps.into_iter().collect();
        if taps.is_empty() {
            return bad("a kernel needs at least one tap".into());
        }
        if taps.len() > MAX_TAPS {
            return bad(format!("{} taps, at most {MAX_TAPS}", taps.len()));
        }
        for (off, w) in &taps {
            if off.len() != dims {
                return bad(format!(
                    "offset {off:?} has {} dimensions, not {dims}",
                    off.len()
                ));
            }
            if !(w.is_finite() && *w > 0.0) {
                return bad(format!("weight {w} at {off:?} must be finite and > 0"));
            }
        }
        taps.sort_by(|a, b| a.0.cmp(&b.0));
        let mut offsets = Vec::with_capacity(taps.len() * dims);
        let mut weights: Vec<f64> = Vec::with_capacity(taps.len());
        let mut last: Option<&Vec<i32>> = None;
        for (off, w) in &taps {
            if last == Some(off) {
                if let Some(lw) = weights.last_mut() {
                    *lw += w;
                }
            } else {
                offsets.extend_from_slice(off);
                weights.push(*w);
                last = Some(off);
            }
        }
        let sum: f64 = weights.iter().sum();
        if !sum.is_finite() {
            return bad("weights overflow".into());
        }
        // Already-normalised weights (e.g. a deserialised kernel) are kept bit for bit, so a
        // save/load cycle is the identity.
        if (sum - 1.0).abs() > 1e-12 {
            for w in &mut weights {
                *w /= sum;
            }
        }
        Ok(Self {
            dims,
            offsets,
            weights,
        })
    }

    /// Uniform weight on every offset within `radius[d]` bins in each dimension: a box
    /// tolerance of (2r+1) cells per dimension.
    ///
    /// # Errors
    /// [`Error::InvalidKernel`] if `radius` is empty or the box has more than [`MAX_TAPS`] taps.
    pub fn uniform_box(radius: &[u32]) -> Result<Self> {
        let n = radius
            .iter()
            .try_fold(1usize, |acc, &r| acc.checked_mul(2 * r as usize + 1))
            .filter(|&n| n <= MAX_TAPS)
            .ok_or_else(|| Error::InvalidKernel {
                reason: format!("box of radius {radius:?} has more than {MAX_TAPS} taps"),
            })?;
        let mut taps = Vec::with_capacity(n);
        let mut off: Vec<i32> = radius.iter().map(|&r| -(r as i32)).collect();
        for _ in 0..n {
            taps.push((off.clone(), 1.0));
            // Odometer increment.
            for (o, &r) in off.iter_mut().zip(radius).rev() {
                if *o < r as i32 {
                    *o += 1;
                    break;
                }
                *o = -(r as i32);
            }
        }
        Self::new(radius.len(), taps)
    }

    /// The kernel that leaves a histogram unchanged.
    ///
    /// # Errors
    /// [`Error::InvalidKernel`] if `dims == 0`.
    pub fn identity(dims: usize) -> Result<Self> {
        Self::new(dims, [(vec![0; dims], 1.0)])
    }

    /// Number of dimensions.
    #[must_use]
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// The `(offset, weight)` taps, sorted by offset; weights sum to 1.
    pub fn taps(&self) -> impl Iterator<Item = (&[i32], f64)> + '_ {
        self.offsets
            .chunks_exact(self.dims)
            .zip(self.weights.iter().copied())
    }

    /// Number of taps.
    #[must_use]
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// Always false: a kernel has at least one tap.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }
}

impl From<Kernel> for KernelRepr {
    fn from(k: Kernel) -> Self {
        let taps = k.taps().map(|(o, w)| (o.to_vec(), w)).collect();
        Self { dims: k.dims, taps }
    }
}

impl TryFrom<KernelRepr> for Kernel {
    type Error = Error;

    fn try_from(r: KernelRepr) -> Result<Self> {
        Self::new(r.dims, r.taps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn box_kernel_is_uniform_and_normalised() {
        let k = Kernel::uniform_box(&[1, 0, 2]).unwrap();
        assert_eq!(k.len(), 3 * 5);
        assert!(k.taps().all(|(_, w)| (w - 1.0 / 15.0).abs() < 1e-15));
        assert_relative_eq!(k.taps().map(|t| t.1).sum::<f64>(), 1.0, epsilon = 1e-12);
        assert!(k.taps().any(|(o, _)| o == [1, 0, -2]));
    }

    #[test]
    fn repeated_offsets_merge() {
        let k = Kernel::new(1, [(vec![0], 1.0), (vec![1], 1.0), (vec![0], 2.0)]).unwrap();
        let taps: Vec<_> = k.taps().map(|(o, w)| (o.to_vec(), w)).collect();
        assert_eq!(taps, vec![(vec![0], 0.75), (vec![1], 0.25)]);
    }

    #[test]
    fn bad_kernels_are_refused() {
        assert!(Kernel::new(0, [(vec![], 1.0)]).is_err());
        assert!(Kernel::new(1, []).is_err());
        assert!(Kernel::new(2, [(vec![0], 1.0)]).is_err());
        assert!(Kernel::new(1, [(vec![0], f64::NAN)]).is_err());
        assert!(Kernel::new(1, [(vec![0], -1.0)]).is_err());
        assert!(Kernel::uniform_box(&[100, 100, 100]).is_err());
    }

    #[test]
    fn serde_round_trip_validates() {
        let k = Kernel::uniform_box(&[1, 1]).unwrap();
        let json = serde_json::to_string(&k).unwrap();
        assert_eq!(serde_json::from_str::<Kernel>(&json).unwrap(), k);
        assert!(serde_json::from_str::<Kernel>(r#"{"dims":1,"taps":[[[0],-1.0]]}"#).is_err());
    }
}
