//! The HOAP-2 kinematic and inertial model, read from `assets/hoap2.urdf` (DESIGN.md table).
//!
//! # Frames
//!
//! The URDF is written as the DESIGN.md table is: the **torso** is the root, the waist pitch
//! joint hangs the pelvis from it, the legs hang from the pelvis on fixed joints. The
//! simulator stands the robot on the floor, so it fixes the **pelvis** and lets the waist
//! pitch bend the torso forward (positive waist pitch = leaning forward, DESIGN.md). Every
//! pose this module returns is therefore in the **base frame**: the pelvis link frame, at
//! the waist joint, 0.29 m above the floor, x forward, y left, z up. This is the robot
//! origin O_r of paper §II-C.
//!
//! # What the loader checks
//!
//! The file must parse as URDF and contain exactly the 18 links of [`LinkId`] and the 17
//! joints of the HOAP-2 tree (9 revolute DOF named as [`vocabulary::Dof::name`], 8 fixed), each
//! with the expected parent and child; masses positive, inertias positive, collision shapes
//! boxes with positive sizes, revolute joints with a non-zero axis and finite limits
//! `lower < upper`, positive effort and velocity. Values themselves (axes, limits, anchors)
//! are not forced to the table: the tests compare them to it. Every error names the file
//! and the element.

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::error::{Error, Result};
use vocabulary::{JointLimits, Joints, NUM_DOF};

/// Number of links in the model.
pub const N_LINKS: usize = 18;

/// Poses of all links (their URDF frames) in the base frame, indexed by [`LinkId::index`].
pub type LinkPoses = [Isometry3<f64>; N_LINKS];

/// The links of the HOAP-2 model.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[repr(u8)]
pub enum LinkId {
    /// Torso (the URDF root; carries the head box too).
    Torso = 0,
    /// Pelvis (fixed to the floor in the simulator).
    Pelvis,
    /// Left thigh.
    LThigh,
    /// Left shank.
    LShank,
    /// Left foot.
    LFoot,
    /// Right thigh.
    RThigh,
    /// Right shank.
    RShank,
    /// Right foot.
    RFoot,
    /// Left shoulder pitch link ("link1").
    LShoulderPitch,
    /// Left shoulder roll link ("link2", no collision box).
    LShoulderRoll,
    /// Left upper arm.
    LUpperArm,
    /// Left forearm.
    LForearm,
    /// Left hand (fixed to the forearm).
    LHand,
    /// Right shoulder pitch link.
    RShoulderPitch,
    /// Right shoulder roll link.
    RShoulderRoll,
    /// Right upper arm.
    RUpperArm,
    /// Right forearm.
    RForearm,
    /// Right hand.
    RHand,
}

impl LinkId {
    /// All links, in index order.
    pub const ALL: [LinkId; N_LINKS] = [
        LinkId::Torso,
        LinkId::Pelvis,
        LinkId::LThigh,
        LinkId::LShank,
        LinkId::LFoot,
        LinkId::RThigh,
        LinkId::RShank,
        LinkId::RFoot,
        LinkId::LShoulderPitch,
        LinkId::LShoulderRoll,
        LinkId::LUpperArm,
        LinkId::LForearm,
        LinkId::LHand,
        LinkId::RShoulderPitch,
        LinkId::RShoulderRoll,
        LinkId::RUpperArm,
        LinkId::RForearm,
        LinkId::RHand,
    ];

    /// Index into a [`LinkPoses`] array.
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }

    /// The link's name in the URDF.
    #[must_use]
    pub fn urdf_name(self) -> &'static str {
        match self {
            LinkId::Torso => "torso",
            LinkId::Pelvis => "pelvis",
            LinkId::LThigh => "l_thigh",
            LinkId::LShank => "l_shank",
            LinkId::LFoot => "l_foot",
            LinkId::RThigh => "r_thigh",
            LinkId::RShank => "r_shank",
            LinkId::RFoot => "r_foot",
            LinkId::LShoulderPitch => "l_shoulder_pitch_link",
            LinkId::LShoulderRoll => "l_shoulder_roll_link",
            LinkId::LUpperArm => "l_upper_arm",
            LinkId::LForearm => "l_forearm",
            LinkId::LHand => "l_hand",
            LinkId::RShoulderPitch => "r_shoulder_pitch_link",
            LinkId::RShoulderRoll => "r_shoulder_roll_link",
            LinkId::RUpperArm => "r_upper_arm",
            LinkId::RForearm => "r_forearm",
            LinkId::RHand => "r_hand",
        }
    }

    fn from_urdf_name(name: &str) -> Option<LinkId> {
        LinkId::ALL.into_iter().find(|l| l.urdf_name() == name)
    }
}

impl std::fmt::Display for LinkId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.urdf_name())
    }
}

/// The expected tree: (joint name, parent, child, DOF index for the revolute joints).
/// Listed parent-before-child, so one pass in this order is forward kinematics.
const TREE: [(&str, LinkId, LinkId, Option<usize>); N_LINKS - 1] = [
    ("waist_pitch", LinkId::Torso, LinkId::Pelvis, Some(0)),
    ("l_hip_fixed", LinkId::Pelvis, LinkId::LThigh, None),
    ("l_knee_fixed", LinkId::LThigh, LinkId::LShank, None),
    ("l_ankle_fixed", LinkId::LShank, LinkId::LFoot, None),
    ("r_hip_fixed", LinkId::Pelvis, LinkId::RThigh, None),
    ("r_knee_fixed", LinkId::RThigh, LinkId::RShank, None),
    ("r_ankle_fixed", LinkId::RShank, LinkId::RFoot, None),
    (
        "l_shoulder_pitch",
        LinkId::Torso,
        LinkId::LShoulderPitch,
        Some(1),
    ),
    (
        "l_shoulder_roll",
        LinkId::LShoulderPitch,
        LinkId::LShoulderRoll,
        Some(2),
    ),
    (
        "l_upper_arm_twist",
        LinkId::LShoulderRoll,
        LinkId::LUpperArm,
        Some(3),
    ),
    ("l_elbow", LinkId::LUpperArm, LinkId::LForearm, Some(4)),
    ("l_hand_fixed", LinkId::LForearm, LinkId::LHand, None),
    (
        "r_shoulder_pitch",
        LinkId::Torso,
        LinkId::RShoulderPitch,
        Some(5),
    ),
    (
        "r_shoulder_roll",
        LinkId::RShoulderPitch,
        LinkId::RShoulderRoll,
        Some(6),
    ),
    (
        "r_upper_arm_twist",
        LinkId::RShoulderRoll,
        LinkId::RUpperArm,
        Some(7),
    ),
    ("r_elbow", LinkId::RUpperArm, LinkId::RForearm, Some(8)),
    ("r_hand_fixed", LinkId::RForearm, LinkId::RHand, None),
];

/// One collision box of a link (paper Fig. 6).
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionBox {
    /// The box centre and orientation in the link frame.
    pub origin: Isometry3<f64>,
    /// Half extents along the box axes, metres.
    pub half_extents: Vector3<f64>,
}

/// Mass, centre of mass and inertia of a link, plus its collision boxes.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkSpec {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the link frame.
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, in link-frame axes, kg·m².
    pub inertia: Matrix3<f64>,
    /// Collision boxes (may be empty).
    pub boxes: Vec<CollisionBox>,
}

/// One joint of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpec {
    /// URDF name.
    pub name: &'static str,
    /// Parent link.
    pub parent: LinkId,
    /// Child link.
    pub child: LinkId,
    /// Child frame in the parent frame at zero angle.
    pub origin: Isometry3<f64>,
    /// Rotation axis in the child (= joint) frame; `None` for a fixed joint.
    pub axis: Option<Unit<Vector3<f64>>>,
    /// DOF index for a revolute joint.
    pub dof: Option<usize>,
    /// Lower limit, rad (0 for fixed joints).
    pub lower: f64,
    /// Upper limit, rad (0 for fixed joints).
    pub upper: f64,
    /// Maximum torque, N·m (0 for fixed joints).
    pub effort: f64,
    /// Maximum speed, rad/s (0 for fixed joints).
    pub velocity: f64,
}

/// A rigid body of the simulated articulation: a movable link plus the links welded to it
/// by fixed joints (the pelvis carries the legs, each forearm its hand).
#[derive(Debug, Clone, PartialEq)]
pub struct SimBody {
    /// The link whose frame is the body frame.
    pub link: LinkId,
    /// Index (into [`RobotModel::sim_bodies`]) of the parent body; `None` for the pelvis.
    pub parent: Option<usize>,
    /// The joint to the parent body; `None` for the pelvis.
    pub joint: Option<SimJoint>,
    /// Collision boxes in the body frame, with the link each belongs to.
    pub boxes: Vec<(LinkId, CollisionBox)>,
    /// Combined mass of the body's links, kg.
    pub mass: f64,
    /// Combined centre of mass, body frame.
    pub com: Vector3<f64>,
    /// Combined inertia about `com`, body-frame axes.
    pub inertia: Matrix3<f64>,
}

/// A revolute joint between two simulated bodies, in the simulator's parent → child
/// direction (pelvis → torso for the waist, which is the URDF's direction reversed).
#[derive(Debug, Clone, PartialEq)]
pub struct SimJoint {
    /// The DOF it drives.
    pub dof: usize,
    /// Joint frame on the parent body; its x axis is the rotation axis.
    pub frame1: Isometry3<f64>,
    /// Joint frame on the child body; its x axis is the rotation axis.
    pub frame2: Isometry3<f64>,
    /// Simulator joint angle = `sign` × DOF angle (−1 for the reversed waist).
    pub sign: f64,
}

/// The HOAP-2 model: link inertias and boxes, the joint tree, limits.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    links: Vec<LinkSpec>,
    joints: Vec<JointSpec>,
    dof_joint: [usize; NUM_DOF],
    limits: JointLimits,
    length_scale: f64,
    source: String,
}

fn invalid(file: &str, element: impl Into<String>, reason: impl Into<String>) -> Error {
    Error::UrdfInvalid {
        file: file.to_owned(),
        element: element.into(),
        reason: reason.into(),
    }
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn pose_of(file: &str, element: &str, p: &urdf_rs::Pose) -> Result<Isometry3<f64>> {
    if !finite3(&p.xyz.0) || !finite3(&p.rpy.0) {
        return Err(invalid(file, element, "origin xyz/rpy must be finite"));
    }
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    Ok(Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    ))
}

impl RobotModel {
    /// Load the model from a URDF file.
    ///
    /// # Errors
    /// [`Error::Io`] if the file cannot be read; [`Error::UrdfParse`] /
    /// [`Error::UrdfInvalid`] (naming the file and element) if it is not the HOAP-2 model.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_urdf_str(&text, &path.display().to_string())
    }

    /// Load the model from URDF text; `file` labels errors.
    ///
    /// # Errors
    /// As [`RobotModel::from_urdf_file`].
    pub fn from_urdf_str(text: &str, file: &str) -> Result<Self> {
        // urdf-rs reports XML and schema problems with the parser's message (which names
        // the position); the structural checks below name the element themselves.
        let robot = urdf_rs::read_from_string(text).map_err(|e| Error::UrdfParse {
            file: file.to_owned(),
            reason: e.to_string(),
        })?;

        let mut links: Vec<Option<LinkSpec>> = vec![None; N_LINKS];
        for link in &robot.links {
            let el = format!("link {:?}", link.name);
            let Some(id) = LinkId::from_urdf_name(&link.name) else {
                return Err(invalid(
                    file,
                    el,
                    "not a link of the HOAP-2 model (see sim::LinkId for the 18 names)",
                ));
            };
            if links[id.index()].is_some() {
                return Err(invalid(file, el, "declared twice"));
            }
            let inertial_el = format!("{el} <inertial>");
            let mass = link.inertial.mass.value;
            if !(mass.is_finite() && mass > 0.0) {
                return Err(invalid(
                    file,
                    format!("{inertial_el} <mass>"),
                    format!("mass must be positive and finite, got {mass}"),
                ));
            }
            let frame = pose_of(
                file,
                &format!("{inertial_el} <origin>"),
                &link.inertial.origin,
            )?;
            let i = &link.inertial.inertia;
            let local = Matrix3::new(
                i.ixx, i.ixy, i.ixz, //
                i.ixy, i.iyy, i.iyz, //
                i.ixz, i.iyz, i.izz,
            );
            let eig = local.symmetric_eigenvalues();
            if local.iter().any(|v| !v.is_finite()) || eig.iter().any(|&e| e <= 0.0) {
                return Err(invalid(
                    file,
                    format!("{inertial_el} <inertia>"),
                    "inertia must be finite and positive definite",
                ));
            }
            let r = frame.rotation.to_rotation_matrix();
            let inertia = r.matrix() * local * r.matrix().transpose();
            let mut boxes = Vec::with_capacity(link.collision.len());
            for (k, c) in link.collision.iter().enumerate() {
                let cel = format!("{el} <collision> #{k}");
                let urdf_rs::Geometry::Box { size } = &c.geometry else {
                    return Err(invalid(
                        file,
                        format!("{cel} <geometry>"),
                        "only <box> collision geometry is supported (paper Fig. 6 uses boxes)",
                    ));
                };
                if !size.0.iter().all(|s| s.is_finite() && *s > 0.0) {
                    return Err(invalid(
                        file,
                        format!("{cel} <geometry> <box>"),
                        format!("box size must be positive and finite, got {:?}", size.0),
                    ));
                }
                boxes.push(CollisionBox {
                    origin: pose_of(file, &format!("{cel} <origin>"), &c.origin)?,
                    half_extents: Vector3::from(size.0) * 0.5,
                });
            }
            links[id.index()] = Some(LinkSpec {
                mass,
                com: frame.translation.vector,
                inertia,
                boxes,
            });
        }
        let mut link_specs = Vec::with_capacity(N_LINKS);
        for (id, spec) in LinkId::ALL.iter().zip(links) {
            match spec {
                Some(s) => link_specs.push(s),
                None => {
                    return Err(invalid(
                        file,
                        format!("link {:?}", id.urdf_name()),
                        "missing",
                    ));
                }
            }
        }

        for j in &robot.joints {
            if !TREE.iter().any(|t| t.0 == j.name) {
                return Err(invalid(
                    file,
                    format!("joint {:?}", j.name),
                    "not a joint of the HOAP-2 model",
                ));
            }
        }
        let mut joints = Vec::with_capacity(TREE.len());
        let mut dof_joint = [0usize; NUM_DOF];
        let mut lower = [0.0; NUM_DOF];
        let mut upper = [0.0; NUM_DOF];
        for (ji, &(name, parent, child, dof)) in TREE.iter().enumerate() {
            let el = format!("joint {name:?}");
            let mut found = robot.joints.iter().filter(|j| j.name == name);
            let Some(j) = found.next() else {
                return Err(invalid(file, el, "missing"));
            };
            if found.next().is_some() {
                return Err(invalid(file, el, "declared twice"));
            }
            if j.parent.link != parent.urdf_name() {
                return Err(invalid(
                    file,
                    format!("{el} <parent>"),
                    format!(
                        "expected {:?}, found {:?}",
                        parent.urdf_name(),
                        j.parent.link
                    ),
                ));
            }
            if j.child.link != child.urdf_name() {
                return Err(invalid(
                    file,
                    format!("{el} <child>"),
                    format!("expected {:?}, found {:?}", child.urdf_name(), j.child.link),
                ));
            }
            let expected = if dof.is_some() {
                urdf_rs::JointType::Revolute
            } else {
                urdf_rs::JointType::Fixed
            };
            if j.joint_type != expected {
                return Err(invalid(
                    file,
                    el,
                    format!("type must be {expected:?}, found {:?}", j.joint_type),
                ));
            }
            let origin = pose_of(file, &format!("{el} <origin>"), &j.origin)?;
            let mut spec = JointSpec {
                name,
                parent,
                child,
                origin,
                axis: None,
                dof,
                lower: 0.0,
                upper: 0.0,
                effort: 0.0,
                velocity: 0.0,
            };
            if let Some(d) = dof {
                let a = Vector3::from(j.axis.xyz.0);
                let norm = a.norm();
                if !(norm.is_finite() && norm > 1e-9) {
                    return Err(invalid(
                        file,
                        format!("{el} <axis>"),
                        "axis must be finite and non-zero",
                    ));
                }
                spec.axis = Some(Unit::new_normalize(a));
                let l = &j.limit;
                if !(l.lower.is_finite() && l.upper.is_finite() && l.lower < l.upper) {
                    return Err(invalid(
                        file,
                        format!("{el} <limit>"),
                        format!(
                            "need finite lower < upper, got lower={} upper={}",
                            l.lower, l.upper
                        ),
                    ));
                }
                if !(l.effort.is_finite() && l.effort > 0.0) {
                    return Err(invalid(
                        file,
                        format!("{el} <limit>"),
                        format!("effort must be positive, got {}", l.effort),
                    ));
                }
                if !(l.velocity.is_finite() && l.velocity > 0.0) {
                    return Err(invalid(
                        file,
                        format!("{el} <limit>"),
                        format!("velocity must be positive, got {}", l.velocity),
                    ));
                }
                spec.lower = l.lower;
                spec.upper = l.upper;
                spec.effort = l.effort;
                spec.velocity = l.velocity;
                dof_joint[d] = ji;
                lower[d] = l.lower;
                upper[d] = l.upper;
            }
            joints.push(spec);
        }
        // Each limit was checked finite with lower < upper above; `new` says so again.
        let limits =
            JointLimits::new(lower, upper).map_err(|e| invalid(file, "<limit>", e.to_string()))?;
        Ok(RobotModel {
            links: link_specs,
            joints,
            dof_joint,
            limits,
            length_scale: 1.0,
            source: file.to_owned(),
        })
    }

    /// The same chain scaled: lengths × `length`, masses × `mass` (inertias × mass·length²),
    /// efforts × `mass·length` (gravity torques scale so). Used for the adult-sized teacher.
    ///
    /// # Errors
    /// [`Error::Config`] unless both factors are positive and finite.
    pub fn scaled(&self, length: f64, mass: f64) -> Result<RobotModel> {
        for (field, v) in [("length_scale", length), ("mass_scale", mass)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Config {
                    field,
                    reason: format!("must be positive and finite, got {v}"),
                });
            }
        }
        let mut m = self.clone();
        for l in &mut m.links {
            l.mass *= mass;
            l.com *= length;
            l.inertia *= mass * length * length;
            for b in &mut l.boxes {
                b.origin.translation.vector *= length;
                b.half_extents *= length;
            }
        }
        for j in &mut m.joints {
            j.origin.translation.vector *= length;
            j.effort *= mass * length;
        }
        m.length_scale *= length;
        Ok(m)
    }

    /// Length scale relative to the HOAP-2 (1 for the robot, ~3.5 for the teacher).
    #[must_use]
    pub fn length_scale(&self) -> f64 {
        self.length_scale
    }

    /// Where the model was read from (for messages).
    #[must_use]
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The link's inertia and boxes.
    #[must_use]
    pub fn link(&self, id: LinkId) -> &LinkSpec {
        &self.links[id.index()]
    }

    /// All joints, parent before child.
    #[must_use]
    pub fn joints(&self) -> &[JointSpec] {
        &self.joints
    }

    /// The revolute joint of DOF `dof` (0..9); `None` out of range.
    #[must_use]
    pub fn dof_joint(&self, dof: usize) -> Option<&JointSpec> {
        self.dof_joint.get(dof).map(|&j| &self.joints[j])
    }

    /// The joint limits of the 9 DOF (the URDF's `<limit lower upper>`).
    #[must_use]
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }

    /// The largest speed of each DOF, rad/s (the URDF's `<limit velocity>`).
    #[must_use]
    pub fn velocity_limits(&self) -> Joints {
        std::array::from_fn(|d| self.joints[self.dof_joint[d]].velocity)
    }

    /// Joint limits and speeds from the URDF with `acceleration` (rad/s², every DOF; the
    /// scene's `max_acceleration_rad_s2`): what every command to this robot is kept within.
    ///
    /// # Errors
    /// [`Error::Config`] if `acceleration` is not a positive number.
    pub fn motion_limits(&self, acceleration: f64) -> Result<vocabulary::MotionLimits> {
        vocabulary::MotionLimits::new(self.limits, self.velocity_limits(), [acceleration; NUM_DOF])
            .map_err(|e| Error::Config {
                field: "max_acceleration_rad_s2",
                reason: e.to_string(),
            })
    }

    /// The serial chain from the base frame O_r (pelvis) to link `end`, for
    /// [`kinematics`]: the URDF tree is rooted at the torso, so the chain first runs down the
    /// pelvis's branch reversed (the waist with sign −1), then out to `end`. Its forward
    /// kinematics equals [`RobotModel::forward_kinematics`] (tested).
    ///
    /// # Errors
    /// [`Error::Config`] if `end` is not below the torso, or the chain is refused.
    pub fn chain_to(&self, end: LinkId) -> Result<kinematics::Chain> {
        use kinematics::Element;
        // Joints from the torso down to `link`, root first.
        let path = |link: LinkId| -> Option<Vec<&JointSpec>> {
            let mut out = Vec::new();
            let mut at = link;
            while at != LinkId::Torso {
                let j = self.joints.iter().find(|j| j.child == at)?;
                out.push(j);
                at = j.parent;
            }
            out.reverse();
            Some(out)
        };
        let bad = || Error::Config {
            field: "chain end",
            reason: format!("link {} is not below the torso", end.urdf_name()),
        };
        let down = path(end).ok_or_else(bad)?;
        let pelvis = path(LinkId::Pelvis).ok_or_else(bad)?;
        let revolute = |j: &JointSpec, sign: f64| {
            j.axis.zip(j.dof).map(|(axis, d)| Element::Revolute {
                dof: vocabulary::Dof::ALL[d],
                axis,
                sign,
            })
        };
        let mut elements = Vec::new();
        // Pelvis → torso: each joint of the pelvis's branch undone, last first.
        for j in pelvis.iter().rev() {
            elements.extend(revolute(j, -1.0));
            elements.push(Element::Fixed(j.origin.inverse()));
        }
        for j in &down {
            elements.push(Element::Fixed(j.origin));
            elements.extend(revolute(j, 1.0));
        }
        kinematics::Chain::new(elements).map_err(|e| Error::Config {
            field: "chain",
            reason: e.to_string(),
        })
    }

    /// Total mass, kg.
    #[must_use]
    pub fn total_mass(&self) -> f64 {
        self.links.iter().map(|l| l.mass).sum()
    }

    /// Link frames in the torso (URDF root) frame.
    fn torso_frame_fk(&self, q: &Joints) -> LinkPoses {
        let mut t = [Isometry3::identity(); N_LINKS];
        for j in &self.joints {
            let mut pose = t[j.parent.index()] * j.origin;
            if let (Some(axis), Some(d)) = (j.axis, j.dof) {
                pose *= UnitQuaternion::from_axis_angle(&axis, q[d]);
            }
            t[j.child.index()] = pose;
        }
        t
    }

    /// Forward kinematics: every link frame in the base (pelvis, O_r) frame for pose `q`.
    ///
    /// Angles are used as given (no clamping); NaN propagates into the poses.
    #[must_use]
    pub fn forward_kinematics(&self, q: &Joints) -> LinkPoses {
        let mut t = self.torso_frame_fk(q);
        let base_inv = t[LinkId::Pelvis.index()].inverse();
        for p in &mut t {
            *p = base_inv * *p;
        }
        t[LinkId::Pelvis.index()] = Isometry3::identity();
        t
    }

    /// The rigid bodies of the simulated articulation, parent before child: the pelvis
    /// (fixed to the floor), the torso (on the reversed waist joint), then per arm the
    /// shoulder pitch link, shoulder roll link, upper arm, forearm (+ hand).
    #[must_use]
    pub fn sim_bodies(&self) -> Vec<SimBody> {
        let zero = self.torso_frame_fk(&[0.0; NUM_DOF]);
        // Body of each link: the nearest ancestor-or-self that is the child of a revolute
        // joint, or the torso / pelvis. Welded links ride on it.
        let mut body_of = [usize::MAX; N_LINKS];
        let mut bodies: Vec<SimBody> = Vec::new();
        fn push_body(
            bodies: &mut Vec<SimBody>,
            link: LinkId,
            parent: Option<usize>,
            joint: Option<SimJoint>,
        ) -> usize {
            bodies.push(SimBody {
                link,
                parent,
                joint,
                boxes: Vec::new(),
                mass: 0.0,
                com: Vector3::zeros(),
                inertia: Matrix3::zeros(),
            });
            bodies.len() - 1
        }
        body_of[LinkId::Pelvis.index()] = push_body(&mut bodies, LinkId::Pelvis, None, None);
        let waist = &self.joints[self.dof_joint[0]];
        let ra = axis_frame(waist.axis);
        body_of[LinkId::Torso.index()] = push_body(
            &mut bodies,
            LinkId::Torso,
            Some(0),
            Some(SimJoint {
                dof: 0,
                frame1: Isometry3::from_parts(Translation3::identity(), ra),
                frame2: waist.origin * ra,
                sign: -1.0,
            }),
        );
        for j in &self.joints {
            if j.dof == Some(0) {
                continue;
            }
            let pb = body_of[j.parent.index()];
            match j.dof {
                Some(d) => {
                    let ra = axis_frame(j.axis);
                    let parent_body_link = bodies[pb].link;
                    let t_body_parent =
                        zero[parent_body_link.index()].inverse() * zero[j.parent.index()];
                    let b = push_body(
                        &mut bodies,
                        j.child,
                        Some(pb),
                        Some(SimJoint {
                            dof: d,
                            frame1: t_body_parent * j.origin * ra,
                            frame2: Isometry3::from_parts(Translation3::identity(), ra),
                            sign: 1.0,
                        }),
                    );
                    body_of[j.child.index()] = b;
                }
                None => body_of[j.child.index()] = pb,
            }
        }
        // Boxes and combined mass properties.
        for id in LinkId::ALL {
            let b = body_of[id.index()];
            let t = zero[bodies[b].link.index()].inverse() * zero[id.index()];
            let spec = &self.links[id.index()];
            for bx in &spec.boxes {
                bodies[b].boxes.push((
                    id,
                    CollisionBox {
                        origin: t * bx.origin,
                        half_extents: bx.half_extents,
                    },
                ));
            }
        }
        for (bi, body) in bodies.iter_mut().enumerate() {
            let members: Vec<(LinkId, Isometry3<f64>)> = LinkId::ALL
                .into_iter()
                .filter(|id| body_of[id.index()] == bi)
                .map(|id| (id, zero[body.link.index()].inverse() * zero[id.index()]))
                .collect();
            let mass: f64 = members
                .iter()
                .map(|(id, _)| self.links[id.index()].mass)
                .sum();
            let com = members
                .iter()
                .map(|(id, t)| {
                    let s = &self.links[id.index()];
                    (t * nalgebra::Point3::from(s.com)).coords * s.mass
                })
                .sum::<Vector3<f64>>()
                / mass;
            let mut inertia = Matrix3::zeros();
            for (id, t) in &members {
                let s = &self.links[id.index()];
                let r = t.rotation.to_rotation_matrix();
                let d = (t * nalgebra::Point3::from(s.com)).coords - com;
                inertia += r.matrix() * s.inertia * r.matrix().transpose()
                    + s.mass * (Matrix3::identity() * d.norm_squared() - d * d.transpose());
            }
            body.mass = mass;
            body.com = com;
            body.inertia = inertia;
        }
        bodies
    }
}

/// A rotation taking +x to the joint axis (rapier's revolute joints turn about local x).
fn axis_frame(axis: Option<Unit<Vector3<f64>>>) -> UnitQuaternion<f64> {
    let a = axis.unwrap_or(Vector3::x_axis());
    UnitQuaternion::rotation_between(&Vector3::x(), &a).unwrap_or_else(|| {
        // a = −x: any half-turn about an axis orthogonal to x.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

#[cfg(test)]
mod tests {
    // 1.5708 below is the DESIGN table's rounded value (limits, hanging arms), not π/2.
    #![allow(clippy::approx_constant)]
    use super::*;
    use approx::assert_relative_eq;

    pub(crate) fn urdf_text() -> String {
        std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../assets/hoap2.urdf"
        ))
        .unwrap()
    }

    fn model() -> RobotModel {
        RobotModel::from_urdf_str(&urdf_text(), "hoap2.urdf").unwrap()
    }

    /// One DESIGN.md row: joint, anchor, axis, lower, upper, child, child mass.
    type Row = (&'static str, [f64; 3], [f64; 3], f64, f64, LinkId, f64);

    /// The motion limits are the URDF's speeds and the given acceleration.
    #[test]
    fn motion_limits_come_from_the_urdf() {
        let m = model();
        let l = m.motion_limits(50.0).unwrap();
        assert_eq!(l.position(), m.limits());
        assert_eq!(l.velocity(), &[5.0; NUM_DOF]);
        assert_eq!(l.acceleration(), &[50.0; NUM_DOF]);
        assert!(m.motion_limits(0.0).is_err());
    }

    /// The hands' chains give the model's forward kinematics, for any pose.
    #[test]
    fn hand_chains_give_the_models_forward_kinematics() {
        let m = model();
        for (k, end) in [LinkId::LHand, LinkId::RHand, LinkId::LForearm]
            .into_iter()
            .enumerate()
        {
            let chain = m.chain_to(end).unwrap();
            assert_eq!(chain.dofs().count(), 5, "waist + 4 arm DOF");
            for i in 0..20 {
                let q: Joints = std::array::from_fn(|d| ((i * 9 + d + k) as f64 * 0.37).sin());
                let fk = m.forward_kinematics(&q)[end.index()];
                let local = nalgebra::Point3::new(0.01, -0.02, 0.03);
                let d = (chain.point(&q, &local) - fk * local).norm();
                assert!(d < 1e-12, "{end:?} pose {i}: {d}");
            }
        }
        assert_eq!(
            m.chain_to(LinkId::Torso)
                .unwrap()
                .dofs()
                .iter()
                .collect::<Vec<_>>(),
            vec![vocabulary::Dof::WaistPitch],
            "from the pelvis, the torso is one reversed waist away"
        );
    }

    /// The HOAP-2's own chains: both hands of a hugging pose (its shoulder rolls 1.3° from
    /// their limits) moved 1–3 cm forward, back, up or aside are reached within 0.1 mm, inside
    /// the URDF limits, from the pose itself: the limited rolls' share goes to the other DOF.
    #[test]
    fn the_ik_reaches_both_hands_moved_a_few_centimetres() {
        let m = model();
        let (l, r) = (
            m.chain_to(LinkId::LHand).unwrap(),
            m.chain_to(LinkId::RHand).unwrap(),
        );
        let hug = [0.0, 0.45, 0.04, 1.51, -0.48, 0.45, -0.04, -1.51, -0.48];
        let hand = nalgebra::Point3::origin();
        for offset in [
            Vector3::new(0.02, 0.0, 0.0),
            Vector3::new(-0.02, 0.0, 0.01),
            Vector3::new(0.0, 0.01, 0.0),
            Vector3::new(0.0, -0.01, 0.0),
            Vector3::new(0.0, 0.03, 0.0),
        ] {
            let targets = [
                (
                    &l,
                    kinematics::Target {
                        point: hand,
                        goal: l.point(&hug, &hand) + offset,
                        orientation: None,
                    },
                ),
                (
                    &r,
                    kinematics::Target {
                        point: hand,
                        goal: r.point(&hug, &hand) + offset,
                        orientation: None,
                    },
                ),
            ];
            let s =
                kinematics::solve(&targets, m.limits(), &hug, &hug, &Default::default()).unwrap();
            assert!(s.converged && s.error_m < 1e-4, "{offset:?}: {s:?}");
            assert!(m.limits().contains(&s.q));
        }
    }

    /// The DESIGN.md table, row by row.
    #[test]
    fn urdf_matches_the_design_table() {
        let m = model();
        let table: [Row; 9] = [
            (
                "waist_pitch",
                [0.0, 0.0, 0.0],
                [0.0, -1.0, 0.0],
                -0.0175,
                1.5708,
                LinkId::Pelvis,
                0.498,
            ),
            (
                "l_shoulder_pitch",
                [-0.034, 0.0995, 0.090],
                [0.0, 1.0, 0.0],
                -1.5882,
                2.6354,
                LinkId::LShoulderPitch,
                0.199,
            ),
            (
                "l_shoulder_roll",
                [0.0; 3],
                [0.0, 0.0, 1.0],
                -0.0175,
                1.6755,
                LinkId::LShoulderRoll,
                0.201,
            ),
            (
                "l_upper_arm_twist",
                [0.0; 3],
                [1.0, 0.0, 0.0],
                -1.5882,
                1.5882,
                LinkId::LUpperArm,
                0.22,
            ),
            (
                "l_elbow",
                [0.101, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                -2.0071,
                0.01745,
                LinkId::LForearm,
                0.168,
            ),
            (
                "r_shoulder_pitch",
                [-0.034, -0.0995, 0.090],
                [0.0, 1.0, 0.0],
                -1.5882,
                2.6354,
                LinkId::RShoulderPitch,
                0.199,
            ),
            (
                "r_shoulder_roll",
                [0.0; 3],
                [0.0, 0.0, 1.0],
                -1.6755,
                0.0175,
                LinkId::RShoulderRoll,
                0.201,
            ),
            (
                "r_upper_arm_twist",
                [0.0; 3],
                [1.0, 0.0, 0.0],
                -1.5882,
                1.5882,
                LinkId::RUpperArm,
                0.22,
            ),
            (
                "r_elbow",
                [0.101, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                -2.0071,
                0.01745,
                LinkId::RForearm,
                0.168,
            ),
        ];
        let movable: Vec<_> = m.joints().iter().filter(|j| j.dof.is_some()).collect();
        assert_eq!(movable.len(), 9, "9 movable joints");
        for (d, (name, anchor, axis, lo, hi, child, mass)) in table.into_iter().enumerate() {
            let j = m.dof_joint(d).unwrap();
            assert_eq!(j.name, name);
            assert_eq!(vocabulary::Dof::ALL[d].name(), name);
            assert_eq!(j.child, child);
            assert_relative_eq!(
                j.origin.translation.vector,
                Vector3::from(anchor),
                epsilon = 1e-12
            );
            assert_relative_eq!(
                j.axis.unwrap().into_inner(),
                Vector3::from(axis),
                epsilon = 1e-12
            );
            assert_relative_eq!(j.lower, lo, epsilon = 1e-9);
            assert_relative_eq!(j.upper, hi, epsilon = 1e-9);
            assert_relative_eq!(m.link(child).mass, mass, epsilon = 1e-12);
            assert_eq!(j.effort, 9.0);
            assert_eq!(j.velocity, 5.0);
        }
        // Hands 0.100 m beyond the elbow-to-forearm frame, 0.047 kg; torso 2.376 kg.
        let hand = m
            .joints()
            .iter()
            .find(|j| j.name == "l_hand_fixed")
            .unwrap();
        assert_relative_eq!(hand.origin.translation.vector, Vector3::new(0.1, 0.0, 0.0));
        assert_relative_eq!(m.link(LinkId::LHand).mass, 0.047);
        assert_relative_eq!(m.link(LinkId::Torso).mass, 2.376);
        // Whole robot ≈ 7 kg; hips where the table says.
        assert!((m.total_mass() - 7.0).abs() < 0.1, "{}", m.total_mass());
        let hip = m.joints().iter().find(|j| j.name == "r_hip_fixed").unwrap();
        assert_relative_eq!(
            hip.origin.translation.vector,
            Vector3::new(-0.034, -0.039, -0.055)
        );
    }

    #[test]
    fn zero_pose_arms_point_forward_and_hanging_pose_hangs() {
        let m = model();
        let fk = m.forward_kinematics(&[0.0; NUM_DOF]);
        let hand = fk[LinkId::LHand.index()].translation.vector;
        // Shoulder (−0.034, 0.0995, 0.09) + 0.201 m along +x.
        assert_relative_eq!(hand, Vector3::new(0.167, 0.0995, 0.09), epsilon = 1e-9);
        let q = [0.0, 1.5708, 0.0, 0.0, 0.0, 1.5708, 0.0, 0.0, 0.0];
        let fk = m.forward_kinematics(&q);
        let hand = fk[LinkId::RHand.index()].translation.vector;
        assert_relative_eq!(
            hand,
            Vector3::new(-0.034, -0.0995, 0.09 - 0.201),
            epsilon = 1e-4
        );
    }

    #[test]
    fn waist_pitch_leans_the_torso_forward_over_a_fixed_pelvis() {
        let m = model();
        let mut q = [0.0; NUM_DOF];
        q[0] = 0.5;
        let fk = m.forward_kinematics(&q);
        assert_eq!(fk[LinkId::Pelvis.index()], Isometry3::identity());
        let head = fk[LinkId::Torso.index()] * nalgebra::Point3::new(0.0, 0.0, 0.2);
        assert!(head.x > 0.09 && head.z < 0.2, "{head}");
        // Legs do not move with the waist.
        let foot0 = m.forward_kinematics(&[0.0; NUM_DOF])[LinkId::LFoot.index()];
        assert_relative_eq!(fk[LinkId::LFoot.index()], foot0, epsilon = 1e-12);
        assert_relative_eq!(foot0.translation.z, -0.255, epsilon = 1e-12);
    }

    #[test]
    fn sim_bodies_reproduce_forward_kinematics() {
        let m = model();
        let bodies = m.sim_bodies();
        assert_eq!(bodies.len(), 10);
        let q = [0.3, 0.4, 0.2, -0.5, -1.0, 1.1, -0.3, 0.7, -0.2];
        let fk = m.forward_kinematics(&q);
        let mut poses: Vec<Isometry3<f64>> = Vec::new();
        for b in &bodies {
            let p = match (&b.parent, &b.joint) {
                (Some(p), Some(j)) => {
                    let rot =
                        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), j.sign * q[j.dof]);
                    poses[*p] * j.frame1 * rot * j.frame2.inverse()
                }
                _ => Isometry3::identity(),
            };
            assert_relative_eq!(p, fk[b.link.index()], epsilon = 1e-12);
            poses.push(p);
        }
        let total: f64 = bodies.iter().map(|b| b.mass).sum();
        assert_relative_eq!(total, m.total_mass(), epsilon = 1e-12);
    }

    #[test]
    fn scaling_scales_lengths_and_masses() {
        let m = model();
        let t = m.scaled(3.5, 10.0).unwrap();
        let q = [0.1, 0.2, 0.3, 0.4, -0.5, 0.6, -0.7, 0.8, -0.9];
        let a = m.forward_kinematics(&q)[LinkId::RHand.index()]
            .translation
            .vector;
        let b = t.forward_kinematics(&q)[LinkId::RHand.index()]
            .translation
            .vector;
        assert_relative_eq!(a * 3.5, b, epsilon = 1e-12);
        assert_relative_eq!(t.total_mass(), 10.0 * m.total_mass(), epsilon = 1e-9);
        assert!(m.scaled(0.0, 1.0).is_err());
    }

    fn err_of(text: &str) -> String {
        RobotModel::from_urdf_str(text, "bad.urdf")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn malformed_urdf_errors_name_file_and_element() {
        let good = urdf_text();
        let e = err_of("<robot name='x'><link name='torso'>");
        assert!(e.starts_with("bad.urdf"), "{e}");
        let e = err_of(&good.replace("lower=\"-2.00710\"", "lower=\"2.5\""));
        assert!(
            e.contains("bad.urdf") && e.contains("joint \"l_elbow\" <limit>"),
            "{e}"
        );
        let e = err_of(&good.replace("<link name=\"r_hand\">", "<link name=\"r_paw\">"));
        assert!(e.contains("link \"r_paw\""), "{e}");
        let e = err_of(&good.replace("<mass value=\"0.047\"/>", "<mass value=\"-1\"/>"));
        assert!(e.contains("<mass>"), "{e}");
        let e = err_of(&good.replace(
            "<joint name=\"r_elbow\" type=\"revolute\">",
            "<joint name=\"r_elbow\" type=\"continuous\">",
        ));
        assert!(e.contains("joint \"r_elbow\""), "{e}");
        let e = err_of(&good.replace("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>"));
        assert!(e.contains("<axis>"), "{e}");
        let e = err_of(&good.replace(
            "<box size=\"0.05 0.04 0.025\"/>",
            "<sphere radius=\"0.02\"/>",
        ));
        assert!(
            e.contains("link \"l_hand\" <collision> #0 <geometry>"),
            "{e}"
        );
        let e = err_of(&good.replace("<child link=\"l_forearm\"/>", "<child link=\"l_hand\"/>"));
        assert!(e.contains("joint \"l_elbow\" <child>"), "{e}");
        assert!(
            RobotModel::from_urdf_file("/nonexistent/hoap2.urdf")
                .unwrap_err()
                .to_string()
                .contains("/nonexistent/hoap2.urdf")
        );
    }

    mod props {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(200))]
            /// Truncated or corrupted URDF never panics the loader: it parses or it errors
            /// naming the file.
            #[test]
            fn corrupted_urdf_is_an_error_not_a_panic(cut in 0usize..20_000, at in 0usize..20_000, byte in 0u8..128) {
                let text = urdf_text();
                let cut = cut.min(text.len());
                let mut bytes = text.as_bytes()[..cut].to_vec();
                if !bytes.is_empty() {
                    let i = at % bytes.len();
                    bytes[i] = byte;
                }
                let s = String::from_utf8_lossy(&bytes);
                if let Err(e) = RobotModel::from_urdf_str(&s, "fuzz.urdf") {
                    prop_assert!(e.to_string().starts_with("fuzz.urdf"), "{e}");
                }
            }
        }
    }
}
