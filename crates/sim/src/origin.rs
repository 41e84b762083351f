//! Coordinate origins O_v, O_h, O_r and the object observation of paper §II-C.
//!
//! Kept deliberately small and with the **same conventions as `retarget::Origin`** (so the
//! two can be unified by replacing this module with a re-export): an origin is a pose in
//! O_v plus a scale; a point is `p_o = Rᵀ (p_v − t) / s`; the object's angles are the
//! fixed-axis roll-pitch-yaw of `Rᵀ R_obj` (`R = Rz(θz)·Ry(θy)·Rx(θx)`, nalgebra's
//! `euler_angles`); its scale factors σ are the box's size relative to the scene's
//! reference box size, divided by the origin's scale.
//!
//! O_v is the lab (the simulator's world frame). O_r is the robot's base frame (pelvis, at
//! the waist joint, scale 1). O_h is the teacher's base frame with scale = the teacher's
//! size relative to the robot (3.5), so that "at chest height" is the same number in O_h
//! and O_r (paper §IV-B: "the linear scaling that compensates for size differences").

use nalgebra::{Isometry3, Vector3};

use crate::error::{Error, Result};

/// Index of X, Y, Z, θx, θy, θz, σx, σy, σz in an observation.
pub const OBS_LEN: usize = 9;

/// An object observation `[X, Y, Z, θx, θy, θz, σx, σy, σz]`.
pub type Observation = [f64; OBS_LEN];

/// A coordinate origin: a pose in O_v and a uniform scale.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Origin {
    /// The origin's frame in O_v.
    pub pose: Isometry3<f64>,
    /// Metres of O_v per unit of this origin.
    pub scale: f64,
}

impl Origin {
    /// O_v itself.
    #[must_use]
    pub fn vicon() -> Self {
        Origin {
            pose: Isometry3::identity(),
            scale: 1.0,
        }
    }

    /// An origin at `pose` with `scale`.
    ///
    /// # Errors
    /// [`Error::Config`] unless the pose is finite and the scale positive and finite.
    pub fn new(pose: Isometry3<f64>, scale: f64) -> Result<Self> {
        let finite = pose
            .translation
            .vector
            .iter()
            .chain(pose.rotation.coords.iter())
            .all(|v| v.is_finite());
        if !(finite && scale.is_finite() && scale > 0.0) {
            return Err(Error::Config {
                field: "origin",
                reason: format!("pose must be finite and scale positive, got scale {scale}"),
            });
        }
        Ok(Origin { pose, scale })
    }

    /// A point of O_v in this origin's coordinates.
    #[must_use]
    pub fn point_from_vicon(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.pose
            .inverse_transform_vector(&(p - self.pose.translation.vector))
            / self.scale
    }

    /// A point of this origin in O_v.
    #[must_use]
    pub fn point_to_vicon(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.pose.translation.vector + self.pose.rotation * (p * self.scale)
    }

    /// Observation of a box at `pose` (in O_v) whose size relative to the reference size is
    /// `relative_size` (1, 1, 1 for the scene's box).
    #[must_use]
    pub fn observe(&self, pose: &Isometry3<f64>, relative_size: &Vector3<f64>) -> Observation {
        let p = self.point_from_vicon(&pose.translation.vector);
        let r = self.pose.rotation.inverse() * pose.rotation;
        let (ax, ay, az) = r.euler_angles();
        let s = relative_size / self.scale;
        [p.x, p.y, p.z, ax, ay, az, s.x, s.y, s.z]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    #[test]
    fn scaled_rotated_origin() {
        let o = Origin::new(
            Isometry3::new(Vector3::new(3.0, 0.0, 1.0), Vector3::new(0.0, 0.0, PI)),
            3.5,
        )
        .unwrap();
        // A box 0.7 m in front of the teacher (who faces −x), 0.35 m above its origin.
        let p = Vector3::new(3.0 - 0.7, 0.0, 1.35);
        let box_pose = Isometry3::new(p, Vector3::new(0.0, 0.0, PI + 0.1));
        let obs = o.observe(&box_pose, &Vector3::repeat(1.0));
        assert_relative_eq!(obs[0], 0.2, epsilon = 1e-12);
        assert_relative_eq!(obs[1], 0.0, epsilon = 1e-12);
        assert_relative_eq!(obs[2], 0.1, epsilon = 1e-12);
        assert_relative_eq!(obs[5], 0.1, epsilon = 1e-12);
        assert_relative_eq!(obs[6], 1.0 / 3.5, epsilon = 1e-12);
        assert_relative_eq!(
            o.point_to_vicon(&o.point_from_vicon(&p)),
            p,
            epsilon = 1e-12
        );
        assert!(Origin::new(Isometry3::identity(), 0.0).is_err());
    }
}
