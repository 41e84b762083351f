//! The paper's "simple linear mapping" from human joint angles to robot DOF (§II-A; §II-C:
//! "simple linear transformations sufficed for the upper body imitation shown here").
//!
//! `q_robot = M · q_human + b`, with `M` a 9×9 matrix (diagonal = per-DOF gains) and `b`
//! an offset, both fitted by least squares from calibration pairs or read from the mapping
//! file.

use nalgebra::{DMatrix, SMatrix, SVector};

use crate::error::{Error, Result};
use vocabulary::{Joints, NUM_DOF};

type Mat9 = SMatrix<f64, NUM_DOF, NUM_DOF>;
type Vec9 = SVector<f64, NUM_DOF>;

/// One calibration example: the angles extracted from the human and the robot angles they
/// should produce.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CalibrationPair {
    /// Extracted human angles (robot convention), radians.
    pub human: Joints,
    /// Target robot angles, radians.
    pub robot: Joints,
}

/// An affine map of joint vectors, `q ↦ M·q + b`.
///
/// In the mapping file it is written as either per-DOF gains or a full row-major matrix:
///
/// ```json
/// { "gain": [1, 1, 1, 1, 1, 1, 1, 1, 1], "offset_rad": [0, 0, 0, 0, 0, 0, 0, 0, 0] }
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "LinearMapRepr", into = "LinearMapRepr")]
pub struct LinearMap {
    matrix: Mat9,
    offset: Vec9,
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct LinearMapRepr {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gain: Option<Joints>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    matrix: Option<[Joints; NUM_DOF]>,
    offset_rad: Joints,
}

impl TryFrom<LinearMapRepr> for LinearMap {
    type Error = Error;
    fn try_from(r: LinearMapRepr) -> Result<Self> {
        match (r.gain, r.matrix) {
            (Some(g), None) => LinearMap::diagonal(g, r.offset_rad),
            (None, Some(m)) => LinearMap::new(m, r.offset_rad),
            _ => Err(Error::Config {
                field: "linear_map".into(),
                reason: "give exactly one of `gain` (9 values) or `matrix` (9 rows of 9)".into(),
            }),
        }
    }
}

impl From<LinearMap> for LinearMapRepr {
    fn from(m: LinearMap) -> Self {
        let offset_rad = m.offset.into();
        if m.is_diagonal() {
            LinearMapRepr {
                gain: Some(std::array::from_fn(|i| m.matrix[(i, i)])),
                matrix: None,
                offset_rad,
            }
        } else {
            LinearMapRepr {
                gain: None,
                matrix: Some(std::array::from_fn(|i| {
                    std::array::from_fn(|j| m.matrix[(i, j)])
                })),
                offset_rad,
            }
        }
    }
}

fn check_finite(what: &'static str, values: impl IntoIterator<Item = f64>) -> Result<()> {
    if values.into_iter().all(f64::is_finite) {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            what,
            reason: "contains NaN or ±inf".into(),
        })
    }
}

impl LinearMap {
    /// `q ↦ q`.
    #[must_use]
    pub fn identity() -> Self {
        Self {
            matrix: Mat9::identity(),
            offset: Vec9::zeros(),
        }
    }

    /// Per-DOF gains and offsets: `q_i ↦ gain_i · q_i + offset_i`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite value.
    pub fn diagonal(gain: Joints, offset: Joints) -> Result<Self> {
        check_finite("linear map gain", gain)?;
        check_finite("linear map offset", offset)?;
        Ok(Self {
            matrix: Mat9::from_diagonal(&Vec9::from(gain)),
            offset: Vec9::from(offset),
        })
    }

    /// A full matrix (row-major: `rows[i][j]` weighs human DOF `j` into robot DOF `i`).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite value.
    pub fn new(rows: [Joints; NUM_DOF], offset: Joints) -> Result<Self> {
        check_finite("linear map matrix", rows.iter().flatten().copied())?;
        check_finite("linear map offset", offset)?;
        Ok(Self {
            matrix: Mat9::from_fn(|i, j| rows[i][j]),
            offset: Vec9::from(offset),
        })
    }

    /// The matrix `M`.
    #[must_use]
    pub fn matrix(&self) -> &SMatrix<f64, NUM_DOF, NUM_DOF> {
        &self.matrix
    }

    /// The offset `b`.
    #[must_use]
    pub fn offset(&self) -> &SVector<f64, NUM_DOF> {
        &self.offset
    }

    /// Whether `M` is diagonal (a per-DOF map).
    #[must_use]
    pub fn is_diagonal(&self) -> bool {
        (0..NUM_DOF).all(|i| (0..NUM_DOF).all(|j| i == j || self.matrix[(i, j)] == 0.0))
    }

    /// `M · q + b`.
    #[must_use]
    pub fn apply(&self, q: &Joints) -> Joints {
        (self.matrix * Vec9::from(*q) + self.offset).into()
    }

    /// Fit per-DOF gain and offset by least squares, each DOF on its own
    /// (`robot_i ≈ gain_i · human_i + offset_i`).
    ///
    /// # Errors
    /// [`Error::Calibration`] with fewer than 2 pairs, a non-finite value, or a DOF whose
    /// human angle does not vary across the pairs.
    pub fn fit_per_dof(pairs: &[CalibrationPair]) -> Result<Self> {
        check_pairs(pairs, 2)?;
        let n = pairs.len() as f64;
        let mut gain = [0.0; NUM_DOF];
        let mut offset = [0.0; NUM_DOF];
        for i in 0..NUM_DOF {
            let mx = pairs.iter().map(|p| p.human[i]).sum::<f64>() / n;
            let my = pairs.iter().map(|p| p.robot[i]).sum::<f64>() / n;
            let sxx: f64 = pairs.iter().map(|p| (p.human[i] - mx).powi(2)).sum();
            let sxy: f64 = pairs
                .iter()
                .map(|p| (p.human[i] - mx) * (p.robot[i] - my))
                .sum();
            let scale = pairs.iter().map(|p| p.human[i].abs()).fold(1.0, f64::max);
            if sxx <= 1e-12 * n * scale * scale {
                return Err(Error::Calibration {
                    reason: format!("DOF {i}: the human angle does not vary across the pairs"),
                });
            }
            gain[i] = sxy / sxx;
            offset[i] = my - gain[i] * mx;
        }
        Self::diagonal(gain, offset)
    }

    /// Fit the full affine map (all 9×9 gains and the offset) by least squares.
    ///
    /// # Errors
    /// [`Error::Calibration`] with fewer than 10 pairs, a non-finite value, or pairs whose
    /// human angles do not span all 9 DOF (rank-deficient design).
    pub fn fit_affine(pairs: &[CalibrationPair]) -> Result<Self> {
        check_pairs(pairs, NUM_DOF + 1)?;
        let n = pairs.len();
        let x = DMatrix::from_fn(n, NUM_DOF + 1, |r, c| {
            if c < NUM_DOF { pairs[r].human[c] } else { 1.0 }
        });
        let y = DMatrix::from_fn(n, NUM_DOF, |r, c| pairs[r].robot[c]);
        let svd = x.svd(true, true);
        let smax = svd.singular_values.max();
        let smin = svd.singular_values.min();
        // NaN-safe: a NaN singular value also fails the fit.
        if smin.is_nan() || smin <= 1e-10 * smax {
            return Err(Error::Calibration {
                reason: format!(
                    "the {n} pairs do not determine a 9×9 affine map (singular values {smin:.3e} … {smax:.3e})"
                ),
            });
        }
        let beta = svd
            .solve(&y, 1e-12 * smax)
            .map_err(|e| Error::Calibration {
                reason: e.to_string(),
            })?;
        // beta is 10×9: rows 0..9 are Mᵀ, row 9 is b.
        let rows: [Joints; NUM_DOF] =
            std::array::from_fn(|i| std::array::from_fn(|j| beta[(j, i)]));
        let offset: Joints = std::array::from_fn(|i| beta[(NUM_DOF, i)]);
        Self::new(rows, offset).map_err(|e| Error::Calibration {
            reason: e.to_string(),
        })
    }
}

impl Default for LinearMap {
    fn default() -> Self {
        Self::identity()
    }
}

fn check_pairs(pairs: &[CalibrationPair], needed: usize) -> Result<()> {
    if pairs.len() < needed {
        return Err(Error::Calibration {
            reason: format!("{} pairs given, at least {needed} needed", pairs.len()),
        });
    }
    if let Some(k) = pairs
        .iter()
        .position(|p| !p.human.iter().chain(&p.robot).all(|v| v.is_finite()))
    {
        return Err(Error::Calibration {
            reason: format!("pair {k} contains NaN or ±inf"),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_pairs(n: usize, truth: &LinearMap, noise: f64, seed: u64) -> Vec<CalibrationPair> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let human: Joints = std::array::from_fn(|_| rng.random_range(-1.5..1.5));
                let mut robot = truth.apply(&human);
                for r in &mut robot {
                    *r += noise * rng.random_range(-1.0..1.0);
                }
                CalibrationPair { human, robot }
            })
            .collect()
    }

    #[test]
    fn identity_and_diagonal_apply() {
        let q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9];
        assert_eq!(LinearMap::identity().apply(&q), q);
        let m = LinearMap::diagonal([2.0; NUM_DOF], [0.5; NUM_DOF]).unwrap();
        assert_relative_eq!(m.apply(&q)[3], 1.3, epsilon = 1e-12);
        assert!(m.is_diagonal());
        assert!(LinearMap::diagonal([f64::NAN; NUM_DOF], [0.0; NUM_DOF]).is_err());
    }

    #[test]
    fn per_dof_fit_recovers_gains() {
        let truth = LinearMap::diagonal(
            [1.0, 0.8, 1.2, -1.0, 0.9, 0.8, 1.2, -1.0, 0.9],
            [0.1, 0.0, -0.05, 0.2, 0.0, 0.0, 0.05, -0.2, 0.0],
        )
        .unwrap();
        let fit = LinearMap::fit_per_dof(&random_pairs(50, &truth, 0.0, 1)).unwrap();
        assert_relative_eq!(fit.matrix(), truth.matrix(), epsilon = 1e-9);
        assert_relative_eq!(fit.offset(), truth.offset(), epsilon = 1e-9);
    }

    #[test]
    fn affine_fit_recovers_a_coupled_map_and_roundtrips_json() {
        let mut rows = [[0.0; NUM_DOF]; NUM_DOF];
        for (i, row) in rows.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        rows[3][1] = 0.3; // twist picks up some pitch
        rows[0][4] = -0.1;
        let truth = LinearMap::new(rows, [0.01; NUM_DOF]).unwrap();
        let fit = LinearMap::fit_affine(&random_pairs(40, &truth, 1e-3, 2)).unwrap();
        assert_relative_eq!(fit.matrix(), truth.matrix(), epsilon = 5e-3);
        assert_relative_eq!(fit.offset(), truth.offset(), epsilon = 5e-3);
        let json = serde_json::to_string(&fit).unwrap();
        assert!(json.contains("\"matrix\""));
        let back: LinearMap = serde_json::from_str(&json).unwrap();
        // serde_json's default float parser may differ from the printed value in the last bit.
        assert_relative_eq!(back.matrix(), fit.matrix(), max_relative = 1e-15);
        assert_relative_eq!(back.offset(), fit.offset(), max_relative = 1e-15);
    }

    #[test]
    fn degenerate_calibrations_are_errors() {
        let truth = LinearMap::identity();
        assert!(matches!(
            LinearMap::fit_per_dof(&random_pairs(1, &truth, 0.0, 3)),
            Err(Error::Calibration { .. })
        ));
        assert!(matches!(
            LinearMap::fit_affine(&random_pairs(9, &truth, 0.0, 3)),
            Err(Error::Calibration { .. })
        ));
        // The elbow never moves: its gain cannot be fitted.
        let mut pairs = random_pairs(20, &truth, 0.0, 4);
        for p in &mut pairs {
            p.human[4] = -0.5;
        }
        assert!(LinearMap::fit_per_dof(&pairs).is_err());
        assert!(LinearMap::fit_affine(&pairs).is_err());
        pairs[0].robot[2] = f64::INFINITY;
        assert!(LinearMap::fit_per_dof(&pairs).is_err());
    }

    #[test]
    fn config_form_needs_exactly_one_of_gain_or_matrix() {
        let z = "[0,0,0,0,0,0,0,0,0]";
        let ok = format!("{{\"gain\": [1,1,1,1,1,1,1,1,1], \"offset_rad\": {z}}}");
        assert_eq!(
            serde_json::from_str::<LinearMap>(&ok).unwrap(),
            LinearMap::identity()
        );
        let none = format!("{{\"offset_rad\": {z}}}");
        assert!(serde_json::from_str::<LinearMap>(&none).is_err());
        let short = format!("{{\"gain\": [1,1], \"offset_rad\": {z}}}");
        assert!(serde_json::from_str::<LinearMap>(&short).is_err());
    }
}
