//! The teacher's hands: a claw per forearm (palm and finger pad, a thumb pad on a prismatic
//! joint), levelled at the wrist's yaw and driven to a grip every substep.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;

use crate::convert::{pose_from_parry, pose_to_parry};
use crate::physics::body_groups;
use crate::scene::ClawSpec;

#[derive(Debug, Clone, Copy)]
pub(super) struct Claw {
    pub(super) palm: RigidBodyHandle,
    pub(super) thumb: RigidBodyHandle,
    pub(super) forearm: RigidBodyHandle,
    pub(super) wrist: ImpulseJointHandle,
    pub(super) grip: ImpulseJointHandle,
    /// Wrist point in the forearm body frame.
    pub(super) anchor: Vector3<f64>,
    /// Thumb travel from open to touching the finger pad, m.
    pub(super) travel: f64,
    pub(super) force: f64,
}

/// Build one claw (palm + finger pad, thumb pad on a prismatic joint) attached to the
/// forearm at `anchor` by a wrist joint whose frame is updated each substep.
pub(super) fn build_claw(
    world: &mut PhysicsWorld,
    spec: &ClawSpec,
    forearm: RigidBodyHandle,
    anchor: Vector3<f64>,
    inner: f64,
    gravity_compensation: bool,
) -> Claw {
    let [pl, w, t] = spec.palm;
    let (h, tp, c) = (spec.pad_height, spec.pad_thickness, spec.inner_offset);
    let gs = if gravity_compensation { 0.0 } else { 1.0 };
    let f = |v: f64| v as f32;
    let palm = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .gravity_scale(gs)
            .can_sleep(false)
            .build(),
    );
    let yc = inner * c;
    let pad_z = -0.5 * t - 0.5 * h;
    let material = |b: ColliderBuilder, mass: f64| {
        b.mass(f(mass))
            .friction(f(spec.friction))
            .friction_combine_rule(CoefficientCombineRule::Average)
            .collision_groups(body_groups())
            .build()
    };
    let palm_c = material(
        ColliderBuilder::cuboid(f(0.5 * pl), f(0.5 * w), f(0.5 * t)).translation(Vector::new(
            f(0.5 * pl),
            f(yc),
            0.0,
        )),
        0.6 * spec.mass,
    );
    world
        .colliders
        .insert_with_parent(palm_c, palm, &mut world.bodies);
    let finger_c = material(
        ColliderBuilder::cuboid(f(0.5 * pl), f(0.5 * tp), f(0.5 * h)).translation(Vector::new(
            f(0.5 * pl),
            f(yc + inner * (0.5 * w - 0.5 * tp)),
            f(pad_z),
        )),
        0.4 * spec.mass,
    );
    world
        .colliders
        .insert_with_parent(finger_c, palm, &mut world.bodies);
    let thumb = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .gravity_scale(gs)
            .can_sleep(false)
            .build(),
    );
    let thumb_c = material(
        ColliderBuilder::cuboid(f(0.5 * pl), f(0.5 * tp), f(0.5 * h)),
        0.25 * spec.mass,
    );
    world
        .colliders
        .insert_with_parent(thumb_c, thumb, &mut world.bodies);
    let wrist = world.impulse_joints.insert(
        forearm,
        palm,
        GenericJointBuilder::new(JointAxesMask::LOCKED_FIXED_AXES)
            .local_frame1(Pose::from_translation(Vector::new(
                f(anchor.x),
                f(anchor.y),
                f(anchor.z),
            )))
            .contacts_enabled(false)
            .build(),
        true,
    );
    // Thumb: slides along the claw's inner direction (its local x after this rotation).
    let slide = if inner > 0.0 {
        Rotation::from_rotation_arc(Vector::X, Vector::Y)
    } else {
        Rotation::from_rotation_arc(Vector::X, -Vector::Y)
    };
    let open = Vector::new(f(0.5 * pl), f(yc - inner * (0.5 * w - 0.5 * tp)), f(pad_z));
    let travel = w - 2.0 * tp - 0.004;
    let grip = world.impulse_joints.insert(
        palm,
        thumb,
        GenericJointBuilder::new(JointAxesMask::LOCKED_PRISMATIC_AXES)
            .local_frame1(Pose::from_parts(open, slide))
            .local_frame2(Pose::from_parts(Vector::ZERO, slide))
            .limits(JointAxis::LinX, [0.0, f(travel)])
            .motor_model(JointAxis::LinX, MotorModel::ForceBased)
            .motor_position(
                JointAxis::LinX,
                0.0,
                f(20.0 * spec.grip_force),
                f(spec.grip_force),
            )
            .motor_max_force(JointAxis::LinX, f(spec.grip_force))
            .contacts_enabled(false)
            .build(),
        true,
    );
    Claw {
        palm,
        thumb,
        forearm,
        wrist,
        grip,
        anchor,
        travel,
        force: spec.grip_force,
    }
}

/// Keep each claw level at its yaw (the human wrist) and drive its thumb (the fingers).
pub(super) fn update_hands(
    world: &mut PhysicsWorld,
    claws: &[Claw; 2],
    base_rot: &UnitQuaternion<f64>,
    yaw: &[f64; 2],
    grip: &[f64; 2],
) {
    for (hand, c) in claws.iter().enumerate() {
        let Some(fa) = world.bodies.get(c.forearm) else {
            continue;
        };
        let fa_rot = pose_from_parry(fa.position()).rotation;
        let desired = base_rot * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw[hand]);
        let rel = fa_rot.inverse() * desired;
        let frame1 = Isometry3::from_parts(Translation3::from(c.anchor), rel);
        if let Some(j) = world.impulse_joints.get_mut(c.wrist, false) {
            j.data.set_local_frame1(pose_to_parry(&frame1));
        }
        if let Some(j) = world.impulse_joints.get_mut(c.grip, false) {
            // Closing aims past the finger pad so that the pinch is force limited.
            let target = grip[hand].clamp(0.0, 1.0) * (c.travel + 0.02);
            j.data.set_motor_position(
                JointAxis::LinX,
                target as f32,
                (20.0 * c.force) as f32,
                c.force as f32,
            );
        }
    }
}
