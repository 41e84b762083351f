//! The three origins of paper §II-C: O_v (the mocap system's own origin, the lab), O_h (the
//! human) and O_r (the robot), and the object observation `[X, Y, Z, θx, θy, θz, σx, σy, σz]`
//! expressed relative to one of them ("All observations are translated, rotated, and scaled
//! to match the current coordinate origin").
//!
//! An [`Origin`] is a pose in O_v plus a per-axis scale: a point `p_o` in origin coordinates
//! is `p_v = t + R · (s ⊙ p_o)` in O_v, and `p_o = (Rᵀ · (p_v − t)) ⊘ s`. Scale is what makes
//! the human's and the robot's states comparable: with the human origin scaled by the
//! teacher's size (DESIGN.md: 3.5× the robot) and the robot origin by the robot's (1), "at
//! chest height" is the same number in O_h and in O_r.
//!
//! Conventions: angles `θ = (θx, θy, θz)` are fixed-axis roll-pitch-yaw,
//! `R_obj = Rz(θz)·Ry(θy)·Rx(θx)` (nalgebra's `euler_angles`). An object's orientation is
//! transformed by the origin's rotation only (a non-uniform scale of a rigid frame is not a
//! rotation); its scale factors are divided by the origin's scale per axis, which is exact
//! for a uniform origin scale or an object aligned with the origin's axes.
//!
//! [`Origin::observe`] and [`Origin::point_from_vicon`] are the arithmetic of every run's
//! observations: their operation order is part of the results' bits (an experiment's JSON is
//! byte-identical across versions), so they are not "simplified".

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::error::{Error, Result};

/// Length of an object observation.
pub const OBSERVATION_LEN: usize = 9;

/// An object observation `[X, Y, Z, θx, θy, θz, σx, σy, σz]` (paper §II-C) as named parts.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObjectObservation {
    /// `(X, Y, Z)`.
    pub position: Vector3<f64>,
    /// `(θx, θy, θz)`, radians, fixed-axis roll-pitch-yaw.
    pub orientation: Vector3<f64>,
    /// `(σx, σy, σz)`, the object's linear scale factors.
    pub scale: Vector3<f64>,
}

impl ObjectObservation {
    /// From the 9-vector.
    ///
    /// # Errors
    /// [`Error::Invalid`] if a value is NaN or infinite.
    pub fn from_array(v: [f64; OBSERVATION_LEN]) -> Result<Self> {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(Error::Invalid {
                what: "object observation",
                reason: format!("component {i} is {}", v[i]),
            });
        }
        Ok(Self {
            position: Vector3::new(v[0], v[1], v[2]),
            orientation: Vector3::new(v[3], v[4], v[5]),
            scale: Vector3::new(v[6], v[7], v[8]),
        })
    }

    /// The 9-vector.
    #[must_use]
    pub fn to_array(&self) -> [f64; OBSERVATION_LEN] {
        let (p, o, s) = (self.position, self.orientation, self.scale);
        [p.x, p.y, p.z, o.x, o.y, o.z, s.x, s.y, s.z]
    }

    /// The orientation as a rotation.
    #[must_use]
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_euler_angles(self.orientation.x, self.orientation.y, self.orientation.z)
    }

    /// The object's pose (position and orientation).
    #[must_use]
    pub fn isometry(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.position),
            UnitQuaternion::from_euler_angles(
                self.orientation.x,
                self.orientation.y,
                self.orientation.z,
            ),
        )
    }

    fn with_rotation(position: Vector3<f64>, r: &Rotation3<f64>, scale: Vector3<f64>) -> Self {
        let (x, y, z) = r.euler_angles();
        Self {
            position,
            orientation: Vector3::new(x, y, z),
            scale,
        }
    }
}

/// A coordinate origin: a pose relative to O_v, and a per-axis scale (metres of O_v per unit
/// of this origin). Serialized as `{"translation": [3], "rpy_rad": [3], "scale": [3]}`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "OriginRepr", into = "OriginRepr")]
pub struct Origin {
    pose: Isometry3<f64>,
    scale: Vector3<f64>,
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct OriginRepr {
    translation: [f64; 3],
    rpy_rad: [f64; 3],
    scale: [f64; 3],
}

impl TryFrom<OriginRepr> for Origin {
    type Error = Error;
    fn try_from(r: OriginRepr) -> Result<Self> {
        Origin::from_rpy(r.translation, r.rpy_rad, r.scale)
    }
}

impl From<Origin> for OriginRepr {
    fn from(o: Origin) -> Self {
        let (a, b, c) = o.pose.rotation.euler_angles();
        OriginRepr {
            translation: o.pose.translation.vector.into(),
            rpy_rad: [a, b, c],
            scale: o.scale.into(),
        }
    }
}

impl Origin {
    /// O_v itself.
    #[must_use]
    pub fn vicon() -> Self {
        Self {
            pose: Isometry3::identity(),
            scale: Vector3::repeat(1.0),
        }
    }

    /// An origin at `pose` (in O_v) with per-axis `scale`.
    ///
    /// # Errors
    /// [`Error::Invalid`] unless every value is finite and every scale positive.
    pub fn new(pose: Isometry3<f64>, scale: Vector3<f64>) -> Result<Self> {
        let finite = pose
            .translation
            .vector
            .iter()
            .chain(pose.rotation.coords.iter())
            .all(|v| v.is_finite());
        if !finite || !scale.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(Error::Invalid {
                what: "origin",
                reason: format!(
                    "translation {:?} and rotation must be finite, scale {:?} positive",
                    pose.translation.vector.as_slice(),
                    scale.as_slice()
                ),
            });
        }
        Ok(Self { pose, scale })
    }

    /// An origin at `pose` with the same scale on every axis.
    ///
    /// # Errors
    /// As [`Origin::new`].
    pub fn uniform(pose: Isometry3<f64>, scale: f64) -> Result<Self> {
        Self::new(pose, Vector3::repeat(scale))
    }

    /// As [`Origin::new`] with the rotation as roll-pitch-yaw (radians).
    ///
    /// # Errors
    /// As [`Origin::new`].
    pub fn from_rpy(translation: [f64; 3], rpy: [f64; 3], scale: [f64; 3]) -> Result<Self> {
        if !rpy.iter().all(|v| v.is_finite()) {
            return Err(Error::Invalid {
                what: "origin",
                reason: format!("rotation {rpy:?} is not finite"),
            });
        }
        Self::new(
            Isometry3::from_parts(
                Translation3::from(Vector3::from(translation)),
                UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
            ),
            Vector3::from(scale),
        )
    }

    /// The origin's frame in O_v.
    #[must_use]
    pub fn pose(&self) -> &Isometry3<f64> {
        &self.pose
    }
    /// Translation relative to O_v.
    #[must_use]
    pub fn translation(&self) -> &Vector3<f64> {
        &self.pose.translation.vector
    }
    /// Rotation relative to O_v.
    #[must_use]
    pub fn rotation(&self) -> &UnitQuaternion<f64> {
        &self.pose.rotation
    }
    /// Per-axis scale.
    #[must_use]
    pub fn scale(&self) -> &Vector3<f64> {
        &self.scale
    }

    /// A point of O_v in this origin's coordinates: `(Rᵀ · (p_v − t)) ⊘ s`.
    #[must_use]
    pub fn point_from_vicon(&self, p_v: &Vector3<f64>) -> Vector3<f64> {
        self.pose
            .inverse_transform_vector(&(p_v - self.pose.translation.vector))
            .component_div(&self.scale)
    }

    /// A point of this origin in O_v: `t + R · (s ⊙ p_o)`.
    #[must_use]
    pub fn point_to_vicon(&self, p_o: &Vector3<f64>) -> Vector3<f64> {
        self.pose.translation.vector + self.pose.rotation * p_o.component_mul(&self.scale)
    }

    /// The observation of an object at `pose` (in O_v) whose size relative to the scene's
    /// reference object is `relative_size` (`(1, 1, 1)` for the scene's box), in this
    /// origin's coordinates.
    #[must_use]
    pub fn observe(
        &self,
        pose: &Isometry3<f64>,
        relative_size: &Vector3<f64>,
    ) -> [f64; OBSERVATION_LEN] {
        let p = self.point_from_vicon(&pose.translation.vector);
        let r = self.pose.rotation.inverse() * pose.rotation;
        let (ax, ay, az) = r.euler_angles();
        let s = relative_size.component_div(&self.scale);
        [p.x, p.y, p.z, ax, ay, az, s.x, s.y, s.z]
    }

    /// An observation made in O_v, expressed relative to this origin.
    #[must_use]
    pub fn observation_from_vicon(&self, obs: &ObjectObservation) -> ObjectObservation {
        let r = self.pose.rotation.to_rotation_matrix().inverse() * obs.rotation();
        ObjectObservation::with_rotation(
            self.point_from_vicon(&obs.position),
            &r,
            obs.scale.component_div(&self.scale),
        )
    }

    /// An observation relative to this origin, expressed in O_v.
    #[must_use]
    pub fn observation_to_vicon(&self, obs: &ObjectObservation) -> ObjectObservation {
        let r = self.pose.rotation.to_rotation_matrix() * obs.rotation();
        ObjectObservation::with_rotation(
            self.point_to_vicon(&obs.position),
            &r,
            obs.scale.component_mul(&self.scale),
        )
    }
}

impl Default for Origin {
    fn default() -> Self {
        Self::vicon()
    }
}

/// Names of the three origins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum OriginId {
    /// O_v, the mocap system's origin (the lab).
    Vicon,
    /// O_h, the human's origin (watch mode).
    Human,
    /// O_r, the robot's origin (imitate mode).
    Robot,
}

/// The human and robot origins (O_v is the identity by definition).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Origins {
    /// O_h.
    pub human: Origin,
    /// O_r.
    pub robot: Origin,
}

impl Origins {
    /// The origin called `id`.
    #[must_use]
    pub fn get(&self, id: OriginId) -> Origin {
        match id {
            OriginId::Vicon => Origin::vicon(),
            OriginId::Human => self.human,
            OriginId::Robot => self.robot,
        }
    }

    /// Re-express one physical object's observation from origin `from` to origin `to`.
    #[must_use]
    pub fn convert(
        &self,
        obs: &ObjectObservation,
        from: OriginId,
        to: OriginId,
    ) -> ObjectObservation {
        if from == to {
            return *obs;
        }
        let v = self.get(from).observation_to_vicon(obs);
        self.get(to).observation_from_vicon(&v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn box_obs() -> ObjectObservation {
        ObjectObservation::from_array([1.0, 2.0, 0.5, 0.0, 0.0, 0.3, 1.0, 1.0, 1.0]).unwrap()
    }

    #[test]
    fn hand_computed_transform() {
        // O_h at (1, 0, 0), turned 90° about z, scale 2: the box at (1, 2, 0.5) in O_v is
        // 2 m along O_h's x axis (= O_v's y) → Rᵀ·(0, 2, 0.5) = (2, 0, 0.5), ⊘ 2 → (1, 0, 0.25).
        let h = Origin::from_rpy([1.0, 0.0, 0.0], [0.0, 0.0, FRAC_PI_2], [2.0; 3]).unwrap();
        let o = h.observation_from_vicon(&box_obs());
        assert_relative_eq!(o.position, Vector3::new(1.0, 0.0, 0.25), epsilon = 1e-12);
        assert_relative_eq!(o.orientation.z, 0.3 - FRAC_PI_2, epsilon = 1e-12);
        assert_relative_eq!(o.scale, Vector3::repeat(0.5), epsilon = 1e-12);
        // `observe` is the same transform on a pose.
        let a = h.observe(&box_obs().isometry(), &box_obs().scale);
        assert_relative_eq!(
            ObjectObservation::from_array(a).unwrap().position,
            o.position,
            epsilon = 1e-12
        );
        assert_relative_eq!(a[5], 0.3 - FRAC_PI_2, epsilon = 1e-12);
    }

    #[test]
    fn scaled_rotated_origin() {
        let o = Origin::uniform(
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
    }

    #[test]
    fn human_to_robot_scaling() {
        // Teacher 3.5× the robot, both facing +x at different places: a box at the human's
        // chest height, seen from the robot's origin, is 3.5× higher in robot units.
        let origins = Origins {
            human: Origin::from_rpy([0.0, 0.0, 0.0], [0.0; 3], [3.5; 3]).unwrap(),
            robot: Origin::from_rpy([5.0, 0.0, 0.0], [0.0; 3], [1.0; 3]).unwrap(),
        };
        let chest =
            ObjectObservation::from_array([0.1, 0.0, 0.4, 0.0, 0.0, 0.0, 0.2, 0.2, 0.2]).unwrap();
        let same_box = origins.convert(&chest, OriginId::Human, OriginId::Robot);
        assert_relative_eq!(
            same_box.position,
            Vector3::new(0.35 - 5.0, 0.0, 1.4),
            epsilon = 1e-12
        );
        assert_relative_eq!(same_box.scale, Vector3::repeat(0.7), epsilon = 1e-12);
        // The normalised state placed physically at the robot: its O_v position.
        let at_robot = origins.robot.observation_to_vicon(&chest);
        assert_relative_eq!(
            at_robot.position,
            Vector3::new(5.1, 0.0, 0.4),
            epsilon = 1e-12
        );
    }

    #[test]
    fn invalid_origins_and_observations_are_errors() {
        assert!(Origin::from_rpy([0.0; 3], [0.0; 3], [1.0, 0.0, 1.0]).is_err());
        assert!(Origin::from_rpy([f64::NAN, 0.0, 0.0], [0.0; 3], [1.0; 3]).is_err());
        assert!(Origin::from_rpy([0.0; 3], [f64::INFINITY, 0.0, 0.0], [1.0; 3]).is_err());
        assert!(Origin::uniform(Isometry3::identity(), 0.0).is_err());
        assert!(
            ObjectObservation::from_array([0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0, 1.0, 1.0, 1.0])
                .is_err()
        );
        let bad = r#"{"translation":[0,0,0],"rpy_rad":[0,0,0],"scale":[1,-1,1]}"#;
        assert!(serde_json::from_str::<Origin>(bad).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]
        #[test]
        fn conversion_roundtrips(
            t in prop::array::uniform3(-5.0f64..5.0),
            rpy in prop::array::uniform3(-3.0f64..3.0),
            s in prop::array::uniform3(0.2f64..5.0),
            p in prop::array::uniform3(-5.0f64..5.0),
            th in prop::array::uniform3(-3.0f64..3.0),
        ) {
            let o = Origin::from_rpy(t, rpy, s).unwrap();
            let obs = ObjectObservation::from_array(
                [p[0], p[1], p[2], th[0], th[1], th[2], 0.3, 0.2, 0.1]).unwrap();
            let back = o.observation_to_vicon(&o.observation_from_vicon(&obs));
            prop_assert!((back.position - obs.position).norm() < 1e-9);
            prop_assert!((back.scale - obs.scale).norm() < 1e-12);
            // Compare orientations as rotations (Euler angles are not unique).
            let d = back.rotation().matrix() - obs.rotation().matrix();
            prop_assert!(d.abs().max() < 1e-9);
            let json = serde_json::to_string(&o).unwrap();
            let o2: Origin = serde_json::from_str(&json).unwrap();
            prop_assert!((o2.point_to_vicon(&obs.position) - o.point_to_vicon(&obs.position)).norm() < 1e-9);
        }
    }
}
