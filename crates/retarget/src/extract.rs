//! Joint extraction: a skeleton pose → the 9 robot DOF, by decomposing relative rotations
//! onto the HOAP-2 joint axes (paper §II-A, "joint angles fit to the robot DOFs").
//!
//! # Frames
//!
//! * **BVH world / joint frames** — whatever the file uses. For the CMU cgspeed files:
//!   y up, x to the actor's left, z forward (the rest skeleton faces +z, arms out along ±x).
//! * **Robot frame** (DESIGN.md) — x forward, y left, z up. [`Axes`] is the signed
//!   permutation `C` with `v_robot = C · v_bvh`; for cgspeed `forward = +z, left = +x,
//!   up = +y`, a proper rotation (cyclic permutation).
//! * **Relative rotations** — for a reference joint `a` (torso, pelvis) and a joint `b` below
//!   it, `A = C · (G_a⁻¹ G_b) · Cᵀ`: the rotation of `b` relative to `a`, in robot axes. The
//!   actor's heading and the root's rotation cancel out of every angle.
//! * **Human upper-arm frame** `H = A · H₀`, where the rest frame `H₀` has columns
//!   `x = C·bone` (the upper-arm bone at rest: the sum of offsets from the upper-arm joint
//!   to the forearm joint), `y = −C·hinge` (the elbow hinge axis, made orthogonal to the
//!   bone; minus because the robot's elbow flexes with *negative* angles about y) and
//!   `z = x × y` (the side the forearm folds to). With this frame a human arm and the robot
//!   arm with the same `(pitch, roll, twist, elbow)` put the elbow and the hand in the same
//!   directions relative to the torso.
//!
//! # Decomposition
//!
//! The robot's left or right arm is `R_upper = Ry(pitch) · Rz(roll) · Rx(twist)` and
//! `R_fore = R_upper · Ry(elbow)` (DESIGN.md: pitch about y, roll about z, twist about x,
//! elbow about y; zero pose = arms straight forward). So `(pitch, roll, twist)` are the
//! Y-Z-X Euler angles of `H`, the elbow is the angle about y of `Hᵀ · H_forearm`, and the
//! waist pitch is the angle about y of the chest relative to the pelvis (positive = bending
//! forward, since the pelvis turns about −y relative to the torso).
//!
//! Y-Z-X is singular at roll = ±90° (arm straight out sideways, e.g. a T-pose): pitch and
//! twist then turn about the same axis and only their sum (left) or difference (right) is
//! defined. Near it ([`GimbalBand`]) the decomposition keeps continuity with the previous
//! frame: of the two Euler solutions it picks the one nearer the previous angles, it moves
//! pitch only by a smoothstep-weighted fraction of its raw change (all of it at the band's
//! outer edge, none at its inner edge), and it solves twist for that pitch. Every angle is
//! unwrapped against the previous frame, so nothing flips by ±2π or jumps by π between
//! frames except when the arm leaves the band on the far side of the singularity (roll
//! beyond ±(90° + band), outside the HOAP-2 roll range anyway).

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use nalgebra::{Matrix3, Vector3};

use crate::bvh::Skeleton;
use crate::error::{Error, Result};
use vocabulary::{Dof, DofMask, Joints, NUM_DOF};

/// Wrap an angle to `[−π, π]`.
#[must_use]
pub(crate) fn wrap_angle(a: f64) -> f64 {
    a - TAU * (a / TAU).round()
}

/// The representative of `a` (mod 2π) nearest to `reference`.
#[must_use]
pub(crate) fn unwrap_near(a: f64, reference: f64) -> f64 {
    reference + wrap_angle(a - reference)
}

/// The mapping from BVH axes to robot axes: a signed permutation with determinant +1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axes {
    c: Matrix3<f64>,
}

impl Axes {
    /// From the BVH axis that points forward, left and up, each `"+x"`, `"-y"`, ...
    ///
    /// # Errors
    /// [`Error::Config`] for an unknown name, a repeated axis, or a mirroring assignment.
    pub fn from_names(forward: &str, left: &str, up: &str) -> Result<Self> {
        let mut c = Matrix3::zeros();
        let mut used = [false; 3];
        for (row, (field, name)) in [("forward", forward), ("left", left), ("up", up)]
            .into_iter()
            .enumerate()
        {
            let (sign, axis) = match name.trim() {
                "+x" | "x" => (1.0, 0),
                "+y" | "y" => (1.0, 1),
                "+z" | "z" => (1.0, 2),
                "-x" => (-1.0, 0),
                "-y" => (-1.0, 1),
                "-z" => (-1.0, 2),
                other => {
                    return Err(Error::Config {
                        field: format!("axes.{field}"),
                        reason: format!("{other:?} is not one of +x -x +y -y +z -z"),
                    });
                }
            };
            if used[axis] {
                return Err(Error::Config {
                    field: format!("axes.{field}"),
                    reason: "two robot axes map to the same BVH axis".into(),
                });
            }
            used[axis] = true;
            c[(row, axis)] = sign;
        }
        if c.determinant() < 0.0 {
            return Err(Error::Config {
                field: "axes".into(),
                reason: "the assignment mirrors the skeleton (determinant −1)".into(),
            });
        }
        Ok(Self { c })
    }

    /// CMU cgspeed BVH: forward = +z, left = +x, up = +y.
    #[must_use]
    pub fn cmu_cgspeed() -> Self {
        Self {
            c: Matrix3::new(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0),
        }
    }

    /// The matrix `C` (`v_robot = C · v_bvh`).
    #[must_use]
    pub fn matrix(&self) -> &Matrix3<f64> {
        &self.c
    }

    fn apply(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.c * v
    }

    /// `C · R · Cᵀ`: a BVH-frame rotation expressed in robot axes.
    fn conjugate(&self, r: &Matrix3<f64>) -> Matrix3<f64> {
        self.c * r * self.c.transpose()
    }
}

/// How close to the shoulder's gimbal singularity (roll = ±90°) continuity takes over.
///
/// `d = 90° − |roll|`. For `d ≥ outer` the decomposition is exact; for `d ≤ inner` pitch is
/// held at its previous value; in between pitch follows a smoothstep-weighted fraction of
/// its raw change. Twist is always solved for the chosen pitch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GimbalBand {
    inner: f64,
    outer: f64,
}

impl GimbalBand {
    /// A band from its inner and outer distance to the singularity, radians.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless `0 ≤ inner < outer ≤ π/4`.
    pub fn new(inner: f64, outer: f64) -> Result<Self> {
        if inner.is_finite()
            && outer.is_finite()
            && inner >= 0.0
            && inner < outer
            && outer <= PI / 4.0
        {
            Ok(Self { inner, outer })
        } else {
            Err(Error::InvalidParameter {
                what: "gimbal band",
                reason: format!("need 0 ≤ inner < outer ≤ π/4 rad, got [{inner}, {outer}]"),
            })
        }
    }
    /// Inner edge (radians from the singularity).
    #[must_use]
    pub fn inner(&self) -> f64 {
        self.inner
    }
    /// Outer edge (radians from the singularity).
    #[must_use]
    pub fn outer(&self) -> f64 {
        self.outer
    }
    /// Weight of the raw pitch change at distance `d` from the singularity.
    fn weight(&self, d: f64) -> f64 {
        let x = ((d - self.inner) / (self.outer - self.inner)).clamp(0.0, 1.0);
        x * x * (3.0 - 2.0 * x)
    }
}

impl Default for GimbalBand {
    /// 2° … 10°.
    fn default() -> Self {
        Self {
            inner: 2f64.to_radians(),
            outer: 10f64.to_radians(),
        }
    }
}

/// The Y-Z-X Euler angles `(pitch, roll, twist)` of `h = Ry(pitch)·Rz(roll)·Rx(twist)`,
/// continuous with `prev` (see the module documentation). Returns the angles and whether
/// the gimbal band changed them from the exact decomposition.
#[must_use]
pub(crate) fn decompose_shoulder(
    h: &Matrix3<f64>,
    prev: Option<[f64; 3]>,
    band: &GimbalBand,
) -> ([f64; 3], bool) {
    let s = h[(1, 0)].clamp(-1.0, 1.0);
    let roll = s.asin();
    let cos_roll = (1.0 - s * s).sqrt();
    let d = FRAC_PI_2 - roll.abs();
    let (pitch, twist) = if cos_roll > 1e-12 {
        ((-h[(2, 0)]).atan2(h[(0, 0)]), (-h[(1, 2)]).atan2(h[(1, 1)]))
    } else {
        // Exactly singular: any pitch works; take the previous one (or 0) and solve twist.
        let p = prev.map_or(0.0, |p| p[0]);
        (p, twist_for(h, p, roll))
    };
    let principal = [pitch, roll, twist];
    let Some(prev) = prev else {
        return (principal, false);
    };
    // The other Euler solution (roll beyond ±90°), admissible only inside the band.
    let mut best = principal;
    if d < band.outer {
        let other = [pitch + PI, roll.signum() * PI - roll, twist + PI];
        if distance(&other, &prev) < distance(&principal, &prev) {
            best = other;
        }
    }
    let mut out = [0.0; 3];
    for i in 0..3 {
        out[i] = unwrap_near(best[i], prev[i]);
    }
    let w = band.weight(d);
    if w >= 1.0 {
        return (out, false);
    }
    out[0] = prev[0] + w * (out[0] - prev[0]);
    out[2] = unwrap_near(twist_for(h, out[0], out[1]), prev[2]);
    (out, true)
}

/// The twist that best completes `Ry(pitch)·Rz(roll)·Rx(twist) ≈ h` for given pitch and roll.
fn twist_for(h: &Matrix3<f64>, pitch: f64, roll: f64) -> f64 {
    let m = rot_z(roll).transpose() * rot_y(pitch).transpose() * h;
    (m[(2, 1)] - m[(1, 2)]).atan2(m[(1, 1)] + m[(2, 2)])
}

/// The angle of the rotation about y nearest to `m` (its y-axis "swing-free" part).
#[must_use]
pub(crate) fn angle_about_y(m: &Matrix3<f64>) -> f64 {
    (m[(0, 2)] - m[(2, 0)]).atan2(m[(0, 0)] + m[(2, 2)])
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|i| wrap_angle(a[i] - b[i]).powi(2)).sum()
}

fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

#[cfg(test)]
fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Names of the joints that drive one robot arm.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmJoints {
    /// The torso (chest) joint the shoulder hangs from, e.g. `Spine1`.
    pub torso: String,
    /// The upper-arm joint, e.g. `LeftArm`.
    pub upper_arm: String,
    /// The forearm joint, e.g. `LeftForeArm`.
    pub forearm: String,
    /// The elbow hinge axis in the upper-arm joint's BVH frame; a positive rotation about it
    /// flexes the elbow. Need not be unit length.
    pub elbow_flexion_axis: [f64; 3],
}

/// Names of the joints that drive the waist.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaistJoints {
    /// The pelvis joint, e.g. `Hips`.
    pub pelvis: String,
    /// The chest joint, e.g. `Spine1`; a descendant of `pelvis`.
    pub chest: String,
}

#[derive(Debug, Clone)]
struct ArmBinding {
    torso: usize,
    upper: usize,
    fore: usize,
    rest: Matrix3<f64>,
    /// Index of this arm's pitch in the DOF vector (1 or 5).
    first_dof: usize,
}

/// A skeleton bound to the robot DOF: computes the 9 raw robot-convention angles of one
/// motion row, allocation-free.
#[derive(Debug, Clone)]
pub struct Extractor {
    axes: Axes,
    band: GimbalBand,
    pelvis: usize,
    chest: usize,
    arms: [ArmBinding; 2],
    /// Joints whose global rotation is needed, ascending (parents before children).
    needed: Vec<usize>,
    parents: Vec<Option<usize>>,
    /// Scratch: global rotations with the root's own rotation left out (it cancels).
    global: Vec<Matrix3<f64>>,
    num_channels: usize,
    skeleton: Skeleton,
}

impl Extractor {
    /// Bind `skeleton` to the robot DOF.
    ///
    /// # Errors
    /// [`Error::UnknownJoint`], [`Error::NotDescendant`] or [`Error::Config`] when the joint
    /// names or the hinge axes do not fit the skeleton.
    pub fn new(
        skeleton: &Skeleton,
        axes: Axes,
        waist: &WaistJoints,
        left: &ArmJoints,
        right: &ArmJoints,
        band: GimbalBand,
    ) -> Result<Self> {
        let find = |field: &str, name: &str| skeleton.require(field, name);
        let below = |field: &str, a: usize, b: usize| {
            if skeleton.is_ancestor(a, b) && a != b {
                Ok(())
            } else {
                Err(Error::NotDescendant {
                    field: field.to_owned(),
                    ancestor: skeleton.joints()[a].name().to_owned(),
                    joint: skeleton.joints()[b].name().to_owned(),
                })
            }
        };
        let pelvis = find("waist.pelvis", &waist.pelvis)?;
        let chest = find("waist.chest", &waist.chest)?;
        below("waist.chest", pelvis, chest)?;
        let bind = |side: &str, arm: &ArmJoints, first_dof: usize| -> Result<ArmBinding> {
            let torso = find(&format!("{side}.torso"), &arm.torso)?;
            let upper = find(&format!("{side}.upper_arm"), &arm.upper_arm)?;
            let fore = find(&format!("{side}.forearm"), &arm.forearm)?;
            below(&format!("{side}.upper_arm"), torso, upper)?;
            below(&format!("{side}.forearm"), upper, fore)?;
            // The bone at rest: offsets from the upper-arm joint down to the forearm joint.
            let mut bone = Vector3::zeros();
            let mut j = fore;
            while j != upper {
                bone += skeleton.joints()[j].offset();
                j = skeleton.joints()[j].parent().unwrap_or(upper);
            }
            let rest = rest_frame(&axes, &bone, &Vector3::from(arm.elbow_flexion_axis)).map_err(
                |reason| Error::Config {
                    field: format!("{side}.elbow_flexion_axis"),
                    reason,
                },
            )?;
            Ok(ArmBinding {
                torso,
                upper,
                fore,
                rest,
                first_dof,
            })
        };
        let arms = [bind("left_arm", left, 1)?, bind("right_arm", right, 5)?];
        let mut is_needed = vec![false; skeleton.len()];
        let bound = [
            pelvis,
            chest,
            arms[0].torso,
            arms[0].upper,
            arms[0].fore,
            arms[1].torso,
            arms[1].upper,
            arms[1].fore,
        ];
        for j in bound {
            let mut k = Some(j);
            while let Some(i) = k {
                is_needed[i] = true;
                k = skeleton.joints()[i].parent();
            }
        }
        let needed = (0..skeleton.len()).filter(|&i| is_needed[i]).collect();
        Ok(Self {
            axes,
            band,
            pelvis,
            chest,
            arms,
            needed,
            parents: skeleton.joints().iter().map(|j| j.parent()).collect(),
            global: vec![Matrix3::identity(); skeleton.len()],
            num_channels: skeleton.num_channels(),
            skeleton: skeleton.clone(),
        })
    }

    /// Channels per motion row this extractor expects.
    #[must_use]
    pub fn num_channels(&self) -> usize {
        self.num_channels
    }

    /// The bound skeleton.
    #[must_use]
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The rest frame `H₀` of the left (`0`) or right (`1`) upper arm, robot axes.
    #[must_use]
    pub fn rest_frame(&self, arm: usize) -> Option<&Matrix3<f64>> {
        self.arms.get(arm).map(|a| &a.rest)
    }

    /// Raw robot-convention angles of one motion row (validated by the caller: right length,
    /// finite), continuous with `prev` when given. Returns the DOF that the gimbal band
    /// adjusted.
    pub(crate) fn extract(
        &mut self,
        frame: &[f64],
        prev: Option<&Joints>,
        out: &mut Joints,
    ) -> DofMask {
        for &i in &self.needed {
            match self.parents[i] {
                Some(p) => {
                    let local = *self.skeleton.local_rotation(i, frame).matrix();
                    self.global[i] = self.global[p] * local;
                }
                None => self.global[i] = Matrix3::identity(),
            }
        }
        let rel = |a: usize, b: usize| {
            self.axes
                .conjugate(&(self.global[a].transpose() * self.global[b]))
        };

        let waist = angle_about_y(&rel(self.pelvis, self.chest));
        out[0] = prev.map_or(waist, |p| unwrap_near(waist, p[0]));

        let mut singular = DofMask::EMPTY;
        for arm in &self.arms {
            let k = arm.first_dof;
            let h = rel(arm.torso, arm.upper) * arm.rest;
            let hf = rel(arm.torso, arm.fore) * arm.rest;
            let prev3 = prev.map(|p| [p[k], p[k + 1], p[k + 2]]);
            let (ang, blended) = decompose_shoulder(&h, prev3, &self.band);
            out[k..k + 3].copy_from_slice(&ang);
            if blended {
                singular.insert(Dof::ALL[k]);
                singular.insert(Dof::ALL[k + 2]);
            }
            let elbow = angle_about_y(&(h.transpose() * hf));
            out[k + 3] = prev.map_or(elbow, |p| unwrap_near(elbow, p[k + 3]));
        }
        debug_assert_eq!(out.len(), NUM_DOF);
        singular
    }
}

/// `H₀ = [x y z]` with `x = C·bone`, `y = −C·hinge ⟂ x`, `z = x × y`.
fn rest_frame(
    axes: &Axes,
    bone: &Vector3<f64>,
    hinge: &Vector3<f64>,
) -> std::result::Result<Matrix3<f64>, String> {
    let x = axes.apply(bone);
    let h = axes.apply(hinge);
    if !(x.iter().chain(h.iter()).all(|v| v.is_finite())) {
        return Err("not finite".into());
    }
    let (xn, hn) = (x.norm(), h.norm());
    if xn < 1e-9 || hn < 1e-9 {
        return Err("the upper-arm bone or the hinge axis has zero length".into());
    }
    let x = x / xn;
    let h = h / hn;
    let perp = h - x * x.dot(&h);
    // The hinge must be far from the bone (more than ~25°), or twist is meaningless.
    if perp.norm() < 0.42 {
        return Err(format!(
            "the hinge axis is within 25° of the upper-arm bone (angle {:.1}°)",
            x.dot(&h).clamp(-1.0, 1.0).acos().to_degrees()
        ));
    }
    let y = -perp.normalize();
    let z = x.cross(&y);
    Ok(Matrix3::from_columns(&[x, y, z]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn yzx(p: f64, r: f64, t: f64) -> Matrix3<f64> {
        rot_y(p) * rot_z(r) * rot_x(t)
    }

    #[test]
    fn wrap_and_unwrap() {
        assert_relative_eq!(wrap_angle(3.0 * PI / 2.0), -PI / 2.0, epsilon = 1e-12);
        assert_relative_eq!(unwrap_near(-3.1, 3.1), TAU - 3.1, epsilon = 1e-12);
        assert_relative_eq!(unwrap_near(0.2, 0.1), 0.2);
    }

    #[test]
    fn cgspeed_axes_are_a_rotation() {
        let a = Axes::from_names("+z", "+x", "+y").unwrap();
        assert_eq!(a, Axes::cmu_cgspeed());
        assert_relative_eq!(a.matrix().determinant(), 1.0);
        assert!(Axes::from_names("+z", "-x", "+y").is_err()); // mirrored
        assert!(Axes::from_names("+z", "+z", "+y").is_err());
        assert!(Axes::from_names("forward", "+x", "+y").is_err());
    }

    #[test]
    fn decomposition_recovers_angles_away_from_gimbal() {
        let band = GimbalBand::default();
        let (a, blended) = decompose_shoulder(&yzx(1.2, 0.3, -0.7), None, &band);
        assert!(!blended);
        assert_relative_eq!(a[0], 1.2, epsilon = 1e-12);
        assert_relative_eq!(a[1], 0.3, epsilon = 1e-12);
        assert_relative_eq!(a[2], -0.7, epsilon = 1e-12);
    }

    #[test]
    fn exact_singularity_keeps_previous_pitch() {
        // roll = +90°: Ry(p)·Rz(90°)·Rx(t) = Rz(90°)·Rx(p + t), only the sum is defined.
        let band = GimbalBand::default();
        let h = yzx(0.4, FRAC_PI_2, 0.1);
        let (a, blended) = decompose_shoulder(&h, Some([0.3, 1.5, 0.0]), &band);
        assert!(blended);
        assert_relative_eq!(a[0], 0.3, epsilon = 1e-9);
        assert_relative_eq!(a[1], FRAC_PI_2, epsilon = 1e-6);
        assert_relative_eq!(a[0] + a[2], 0.5, epsilon = 1e-6);
        // Without a previous frame: pitch 0, all of it in twist.
        let (a, _) = decompose_shoulder(&h, None, &band);
        assert_relative_eq!(yzx(a[0], a[1], a[2]), h, epsilon = 1e-6);
    }

    #[test]
    fn passing_through_the_singularity_sideways_does_not_flip() {
        // The arm sweeps horizontally from forward-left (yaw 60°) to slightly behind
        // "straight out to the left" (roll 90°). The principal Euler branch would flip pitch
        // and twist by π at the crossing; the continuity rule stays on the branch with roll
        // going past 90° while inside the band.
        let band = GimbalBand::default();
        let mut prev: Option<[f64; 3]> = None;
        for k in 0..=79 {
            let yaw = (60.0 + f64::from(k) * 0.5).to_radians(); // 60° … 99.5°
            let h = rot_z(yaw);
            let (a, _) = decompose_shoulder(&h, prev, &band);
            if let Some(l) = prev {
                for i in 0..3 {
                    assert!(
                        (a[i] - l[i]).abs() < 0.01,
                        "step {k} dof {i}: {a:?} after {l:?}"
                    );
                }
            }
            // Both branches reconstruct the rotation exactly on this path.
            assert_relative_eq!(yzx(a[0], a[1], a[2]), h, epsilon = 1e-9);
            prev = Some(a);
        }
        assert_relative_eq!(prev.unwrap()[1], 99.5f64.to_radians(), epsilon = 1e-9);
        // Leaving the band on the far side restores the principal branch (|roll| ≤ 90°).
        let h = rot_z(110f64.to_radians());
        let (a, blended) = decompose_shoulder(&h, prev, &band);
        assert!(!blended);
        assert_relative_eq!(a[1], 70f64.to_radians(), epsilon = 1e-9);
        assert_relative_eq!(yzx(a[0], a[1], a[2]), h, epsilon = 1e-9);
    }

    #[test]
    fn angle_about_y_projects() {
        assert_relative_eq!(angle_about_y(&rot_y(0.7)), 0.7, epsilon = 1e-12);
        // A pure rotation about x or z has no y part.
        assert_relative_eq!(angle_about_y(&rot_x(0.5)), 0.0, epsilon = 1e-12);
        assert_relative_eq!(angle_about_y(&rot_z(0.5)), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn rest_frame_of_cgspeed_left_arm() {
        // Bone along BVH +x, hinge (0, −cos30°, sin30°): H₀ = Rz(90°)·Rx(60°).
        let h0 = rest_frame(
            &Axes::cmu_cgspeed(),
            &Vector3::new(4.93, 0.0, 0.0),
            &Vector3::new(0.0, -(3f64.sqrt()) / 2.0, 0.5),
        )
        .unwrap();
        assert_relative_eq!(h0, rot_z(FRAC_PI_2) * rot_x(PI / 3.0), epsilon = 1e-12);
        assert!(rest_frame(&Axes::cmu_cgspeed(), &Vector3::x(), &Vector3::x()).is_err());
        assert!(rest_frame(&Axes::cmu_cgspeed(), &Vector3::zeros(), &Vector3::y()).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn decomposition_reconstructs_outside_band(
            p in -3.1f64..3.1, r in -1.35f64..1.35, t in -3.1f64..3.1
        ) {
            let h = yzx(p, r, t);
            let (a, blended) = decompose_shoulder(&h, None, &GimbalBand::default());
            prop_assert!(!blended);
            let back = yzx(a[0], a[1], a[2]);
            prop_assert!((back - h).abs().max() < 1e-9);
        }

        #[test]
        fn continuity_from_a_nearby_previous_frame(
            p in -3.0f64..3.0, r in -1.5f64..1.5, t in -3.0f64..3.0,
            dp in -0.01f64..0.01, dr in -0.01f64..0.01, dt in -0.01f64..0.01
        ) {
            // A small motion never produces a large change of the chosen angles, unless the
            // singularity lets pitch and twist trade off (then only their sum is continuous).
            let band = GimbalBand::default();
            let (a0, _) = decompose_shoulder(&yzx(p, r, t), None, &band);
            let (a1, _) = decompose_shoulder(&yzx(p + dp, r + dr, t + dt), Some(a0), &band);
            prop_assert!((a1[1] - a0[1]).abs() < 0.05);
            if FRAC_PI_2 - r.abs() > band.outer() + 0.02 {
                prop_assert!((a1[0] - a0[0]).abs() < 0.05);
                prop_assert!((a1[2] - a0[2]).abs() < 0.05);
            }
        }
    }
}
