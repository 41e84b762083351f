//! Shared rapier plumbing: an articulated body built from a [`RobotModel`], a station
//! (floor, table, box, body) and its fixed-rate stepping. Used by the robot's
//! [`crate::World`] and by the teacher.

use nalgebra::{Isometry3, Translation3, Vector3};
use rapier3d::prelude::*;

use crate::convert::{pose_from_parry, pose_to_parry, vec_to_parry};
use crate::error::{Error, Result};
use crate::model::{LinkId, RobotModel};
use crate::scene::{BoxSpec, PhysicsSpec, StationSpec};
use vocabulary::{Joints, NUM_DOF};

/// Collision group of a body's links: they touch the world, never each other (self
/// collision is the guard's job, paper §II-B; this also keeps adjacent links from jamming).
pub(crate) const GROUP_BODY: Group = Group::GROUP_1;
/// Collision group of the floor, tables and boxes.
pub(crate) const GROUP_WORLD: Group = Group::GROUP_2;

pub(crate) fn body_groups() -> InteractionGroups {
    InteractionGroups::new(GROUP_BODY, GROUP_WORLD, InteractionTestMode::And)
}

pub(crate) fn world_groups() -> InteractionGroups {
    InteractionGroups::new(
        GROUP_WORLD,
        GROUP_BODY | GROUP_WORLD,
        InteractionTestMode::And,
    )
}

/// An articulated body: the model's rigid bodies joined by a rapier multibody whose root
/// (the pelvis) is fixed, with a force-based position motor on each of the 9 DOF.
#[derive(Debug, Clone)]
pub(crate) struct Articulation {
    /// One rigid body per simulated body, with the link that frames it.
    pub(crate) bodies: Vec<(LinkId, RigidBodyHandle)>,
    /// Colliders with the link each belongs to.
    pub(crate) colliders: Vec<(LinkId, ColliderHandle)>,
    /// Per DOF: the multibody joint and the sign (simulator angle = sign × DOF angle).
    dofs: Vec<(MultibodyJointHandle, f64)>,
    pub(crate) max_speed: Joints,
    stiffness: f32,
    damping: f32,
}

impl Articulation {
    /// Build the body at `base` (pelvis frame in O_v) in pose `q0`. With `skip_hands` the
    /// hand boxes are left out (the teacher's claws replace them).
    pub(crate) fn build(
        world: &mut PhysicsWorld,
        model: &RobotModel,
        base: &Isometry3<f64>,
        q0: &Joints,
        spec: &StationSpec,
        skip_hands: bool,
    ) -> Result<Self> {
        let limits = *model.limits();
        let (q0, _) = limits.clamp(q0)?;
        let fk = model.forward_kinematics(&q0);
        let sim_bodies = model.sim_bodies();
        let mut bodies = Vec::with_capacity(sim_bodies.len());
        let mut colliders = Vec::new();
        let gravity_scale = if spec.gravity_compensation { 0.0 } else { 1.0 };
        for b in &sim_bodies {
            let pose = pose_to_parry(&(base * fk[b.link.index()]));
            let builder = if b.parent.is_none() {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            };
            let inertia = b.inertia.map(|v| v as f32);
            let mprops = MassProperties::with_inertia_matrix(
                vec_to_parry(&b.com),
                b.mass as f32,
                Matrix::from_cols_array(&[
                    inertia[(0, 0)],
                    inertia[(1, 0)],
                    inertia[(2, 0)],
                    inertia[(0, 1)],
                    inertia[(1, 1)],
                    inertia[(2, 1)],
                    inertia[(0, 2)],
                    inertia[(1, 2)],
                    inertia[(2, 2)],
                ]),
            );
            let rb = builder
                .pose(pose)
                .additional_mass_properties(mprops)
                .gravity_scale(gravity_scale)
                .can_sleep(false)
                .build();
            let h = world.bodies.insert(rb);
            for (link, bx) in &b.boxes {
                let is_hand = matches!(link, LinkId::LHand | LinkId::RHand);
                if skip_hands && is_hand {
                    continue;
                }
                let he = bx.half_extents;
                let c = ColliderBuilder::cuboid(he.x as f32, he.y as f32, he.z as f32)
                    .position(pose_to_parry(&bx.origin))
                    .density(0.0)
                    .friction(if is_hand {
                        spec.hand_friction
                    } else {
                        spec.link_friction
                    } as f32)
                    .friction_combine_rule(CoefficientCombineRule::Average)
                    .restitution(0.0)
                    .collision_groups(body_groups())
                    .build();
                let ch = world.colliders.insert_with_parent(c, h, &mut world.bodies);
                colliders.push((*link, ch));
            }
            bodies.push((b.link, h));
        }
        let mut dofs = vec![(MultibodyJointHandle::invalid(), 1.0); NUM_DOF];
        let mut max_speed = [0.0; NUM_DOF];
        for (bi, b) in sim_bodies.iter().enumerate() {
            let (Some(p), Some(j)) = (b.parent, &b.joint) else {
                continue;
            };
            let spec_j = model.dof_joint(j.dof).ok_or_else(|| Error::Physics {
                reason: format!("no joint for DOF {}", j.dof),
            })?;
            let (lo, hi) = if j.sign > 0.0 {
                (spec_j.lower, spec_j.upper)
            } else {
                (-spec_j.upper, -spec_j.lower)
            };
            let target = (j.sign * q0[j.dof]) as f32;
            let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(pose_to_parry(&j.frame1))
                .local_frame2(pose_to_parry(&j.frame2))
                .limits(JointAxis::AngX, [lo as f32, hi as f32])
                .motor_model(JointAxis::AngX, MotorModel::ForceBased)
                .set_motor(
                    JointAxis::AngX,
                    target,
                    0.0,
                    spec.motor.stiffness as f32,
                    spec.motor.damping as f32,
                )
                .motor_max_force(
                    JointAxis::AngX,
                    (spec_j.effort * spec.motor.max_torque_scale) as f32,
                )
                .contacts_enabled(false)
                .build();
            let handle = world
                .multibody_joints
                .insert(bodies[p].1, bodies[bi].1, joint, true)
                .ok_or_else(|| Error::Physics {
                    reason: format!("multibody joint for {} refused", spec_j.name),
                })?;
            dofs[j.dof] = (handle, j.sign);
            max_speed[j.dof] = spec_j.velocity;
        }
        let art = Articulation {
            bodies,
            colliders,
            dofs,
            max_speed,
            stiffness: spec.motor.stiffness as f32,
            damping: spec.motor.damping as f32,
        };
        art.teleport(world, &q0);
        Ok(art)
    }

    /// Set the joint coordinates to `q` at rest (zero velocity) and move the bodies there.
    pub(crate) fn teleport(&self, world: &mut PhysicsWorld, q: &Joints) {
        let current = self.joint_angles(world);
        let mut slots = Vec::with_capacity(NUM_DOF);
        for (d, &(h, sign)) in self.dofs.iter().enumerate() {
            if let Some((mb, link)) = world.multibody_joints.get(h)
                && let Some(l) = mb.link(link)
            {
                slots.push((l.assembly_id(), (sign * (q[d] - current[d])) as f32));
            }
        }
        let Some((mb, _)) = world.multibody_joints.get_mut(self.dofs[0].0) else {
            return;
        };
        let mut disp = vec![0.0f32; mb.ndofs()];
        for (i, v) in slots {
            if let Some(slot) = disp.get_mut(i) {
                *slot = v;
            }
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
        for &(_, h) in &self.bodies {
            if let Some(rb) = world.bodies.get_mut(h) {
                rb.set_linvel(Vector::ZERO, true);
                rb.set_angvel(Vector::ZERO, true);
            }
        }
    }

    /// Measured joint angles (simulator coordinates turned back into DOF angles).
    pub(crate) fn joint_angles(&self, world: &PhysicsWorld) -> Joints {
        let mut q = [0.0; NUM_DOF];
        for (d, &(h, sign)) in self.dofs.iter().enumerate() {
            if let Some((mb, link)) = world.multibody_joints.get(h)
                && let Some(l) = mb.link(link)
            {
                q[d] = sign * f64::from(l.joint().coords()[3]);
            }
        }
        q
    }

    /// Measured joint speeds, rad/s.
    pub(crate) fn joint_velocities(&self, world: &PhysicsWorld) -> Joints {
        let mut v = [0.0; NUM_DOF];
        for (d, &(h, sign)) in self.dofs.iter().enumerate() {
            if let Some((mb, link)) = world.multibody_joints.get(h)
                && let Some(l) = mb.link(link)
                && let Some(&w) = mb.joint_velocity(l).iter().next()
            {
                v[d] = sign * f64::from(w);
            }
        }
        v
    }

    /// Set every motor's set-point.
    pub(crate) fn set_targets(&self, world: &mut PhysicsWorld, q: &Joints, qd: &Joints) {
        for (d, &(h, sign)) in self.dofs.iter().enumerate() {
            if let Some((mb, link)) = world.multibody_joints.get_mut(h)
                && let Some(l) = mb.link_mut(link)
            {
                l.joint.data.set_motor(
                    JointAxis::AngX,
                    (sign * q[d]) as f32,
                    (sign * qd[d]) as f32,
                    self.stiffness,
                    self.damping,
                );
            }
        }
    }

    /// World poses of the bodies' link frames.
    pub(crate) fn body_poses(&self, world: &PhysicsWorld) -> Vec<(LinkId, Isometry3<f64>)> {
        self.bodies
            .iter()
            .filter_map(|&(l, h)| {
                world
                    .bodies
                    .get(h)
                    .map(|rb| (l, pose_from_parry(rb.position())))
            })
            .collect()
    }
}

/// A dynamic box on a table.
#[derive(Debug, Clone)]
pub(crate) struct BoxBody {
    pub(crate) handle: RigidBodyHandle,
    pub(crate) start: Isometry3<f64>,
}

impl BoxBody {
    pub(crate) fn pose(&self, world: &PhysicsWorld) -> Isometry3<f64> {
        world
            .bodies
            .get(self.handle)
            .map_or(self.start, |rb| pose_from_parry(rb.position()))
    }

    pub(crate) fn reset(&self, world: &mut PhysicsWorld) {
        self.place(world, &self.start);
    }

    /// Put the box at `pose`, at rest.
    pub(crate) fn place(&self, world: &mut PhysicsWorld, pose: &Isometry3<f64>) {
        if let Some(rb) = world.bodies.get_mut(self.handle) {
            rb.set_position(pose_to_parry(pose), true);
            rb.set_linvel(Vector::ZERO, true);
            rb.set_angvel(Vector::ZERO, true);
            rb.reset_forces(true);
            rb.reset_torques(true);
        }
    }
}

/// A physics world with floor, one table, one box and one articulated body, stepped at a
/// fixed frame rate with substeps; motor set-points move linearly across the substeps of a
/// frame.
pub(crate) struct Station {
    pub(crate) world: PhysicsWorld,
    pub(crate) body: Articulation,
    pub(crate) boxb: BoxBody,
    pub(crate) base: Isometry3<f64>,
    pub(crate) frame_dt: f64,
    pub(crate) substeps: u32,
    pub(crate) frame: u64,
    /// Set-point at the start and end of the current frame, and its rate.
    prev_target: Joints,
    target: Joints,
    target_rate: Joints,
}

impl Station {
    pub(crate) fn build(
        physics: &PhysicsSpec,
        box_spec: &BoxSpec,
        station: &StationSpec,
        model: &RobotModel,
        skip_hands: bool,
    ) -> Result<Self> {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -physics.gravity as f32);
        let frame_dt = 1.0 / physics.frame_rate_hz;
        world.integration_parameters.dt = (frame_dt / f64::from(physics.substeps)) as f32;
        world.integration_parameters.num_solver_iterations = physics.solver_iterations as usize;
        world.integration_parameters.max_ccd_substeps = 0;
        let base = station.base.isometry();

        // Floor: the top face is z = 0 of O_v.
        let floor = ColliderBuilder::cuboid(50.0, 50.0, 0.05)
            .translation(Vector::new(0.0, 0.0, -0.05))
            .friction(0.5)
            .collision_groups(world_groups())
            .build();
        world.colliders.insert(floor);

        let t = &station.table;
        let table_center = base
            * Translation3::new(
                t.top_center[0],
                t.top_center[1],
                t.top_center[2] - 0.5 * t.size[2],
            );
        let table = ColliderBuilder::cuboid(
            (0.5 * t.size[0]) as f32,
            (0.5 * t.size[1]) as f32,
            (0.5 * t.size[2]) as f32,
        )
        .position(pose_to_parry(&table_center))
        .friction(t.friction as f32)
        .friction_combine_rule(CoefficientCombineRule::Average)
        .collision_groups(world_groups())
        .build();
        world.colliders.insert(table);

        let bs = &station.box_start;
        let start = base
            * Isometry3::new(
                Vector3::new(
                    bs.xyz[0],
                    bs.xyz[1],
                    t.top_center[2] + 0.5 * box_spec.size[2],
                ),
                Vector3::new(0.0, 0.0, bs.yaw),
            );
        let rb = RigidBodyBuilder::dynamic()
            .pose(pose_to_parry(&start))
            .can_sleep(false)
            .build();
        let handle = world.bodies.insert(rb);
        let c = ColliderBuilder::cuboid(
            (0.5 * box_spec.size[0]) as f32,
            (0.5 * box_spec.size[1]) as f32,
            (0.5 * box_spec.size[2]) as f32,
        )
        .mass(box_spec.mass as f32)
        .friction(box_spec.friction as f32)
        .friction_combine_rule(CoefficientCombineRule::Average)
        .restitution(0.0)
        .collision_groups(world_groups())
        .build();
        world
            .colliders
            .insert_with_parent(c, handle, &mut world.bodies);

        let body = Articulation::build(
            &mut world,
            model,
            &base,
            &station.rest_pose,
            station,
            skip_hands,
        )?;
        let q0 = body.joint_angles(&world);
        Ok(Station {
            world,
            body,
            boxb: BoxBody { handle, start },
            base,
            frame_dt,
            substeps: physics.substeps,
            frame: 0,
            prev_target: q0,
            target: q0,
            target_rate: [0.0; NUM_DOF],
        })
    }

    /// The set-point the motors reach at the end of this frame.
    pub(crate) fn target(&self) -> &Joints {
        &self.target
    }

    /// Set the motors' set-point for the next frame (already clamped and rate limited by
    /// the caller).
    pub(crate) fn set_target(&mut self, q: &Joints) {
        self.prev_target = self.target;
        self.target = *q;
        for i in 0..NUM_DOF {
            self.target_rate[i] = (self.target[i] - self.prev_target[i]) / self.frame_dt;
        }
    }

    /// Whether the next frame keeps the set-point where it is (a hold, or a command to the
    /// pose already set).
    pub(crate) fn is_holding(&self) -> bool {
        self.prev_target == self.target
    }

    /// Hold the current set-point (no motion within the next frame).
    pub(crate) fn hold(&mut self) {
        self.prev_target = self.target;
        self.target_rate = [0.0; NUM_DOF];
    }

    /// One frame: all substeps, set-point interpolated across them.
    pub(crate) fn step_frame(&mut self, before_substep: &mut dyn FnMut(&mut PhysicsWorld)) {
        let n = f64::from(self.substeps);
        for s in 0..self.substeps {
            let a = f64::from(s + 1) / n;
            let q: Joints = std::array::from_fn(|i| {
                self.prev_target[i] + a * (self.target[i] - self.prev_target[i])
            });
            self.body
                .set_targets(&mut self.world, &q, &self.target_rate);
            before_substep(&mut self.world);
            self.world.step();
        }
        // The set-point's rate belonged to this frame: a frame stepped without a new command
        // holds (its velocity feed-forward would otherwise keep driving the joints, and a
        // joint would settle ~damping·rate/stiffness past its set-point).
        self.prev_target = self.target;
        self.target_rate = [0.0; NUM_DOF];
        self.frame += 1;
    }

    /// Bring colliders, broad and narrow phase up to date with moved bodies without letting
    /// time pass (rapier steps with `dt = 0` only apply user changes).
    pub(crate) fn sync(&mut self) {
        let dt = self.world.integration_parameters.dt;
        self.world.integration_parameters.dt = 0.0;
        self.world.step();
        self.world.integration_parameters.dt = dt;
    }

    /// Move the body to `q` at rest, set-point = `q`.
    pub(crate) fn reset_body(&mut self, q: &Joints) {
        self.body.teleport(&mut self.world, q);
        let q = self.body.joint_angles(&self.world);
        self.prev_target = q;
        self.target = q;
        self.target_rate = [0.0; NUM_DOF];
        self.body.set_targets(&mut self.world, &q, &[0.0; NUM_DOF]);
        self.sync();
    }

    /// Bytes of the dynamic state: body and box poses and velocities, joint coordinates.
    pub(crate) fn state_bytes(&self, extra: &[RigidBodyHandle]) -> Vec<u8> {
        let mut out = Vec::with_capacity(1024);
        let mut put = |v: f32| out.extend_from_slice(&v.to_le_bytes());
        let handles = self
            .body
            .bodies
            .iter()
            .map(|&(_, h)| h)
            .chain(std::iter::once(self.boxb.handle))
            .chain(extra.iter().copied());
        for h in handles {
            if let Some(rb) = self.world.bodies.get(h) {
                let p = rb.position();
                for v in [
                    p.translation.x,
                    p.translation.y,
                    p.translation.z,
                    p.rotation.x,
                    p.rotation.y,
                    p.rotation.z,
                    p.rotation.w,
                ] {
                    put(v);
                }
                let (lv, av) = (rb.linvel(), rb.angvel());
                for v in [lv.x, lv.y, lv.z, av.x, av.y, av.z] {
                    put(v);
                }
            }
        }
        for q in self.body.joint_angles(&self.world) {
            out.extend_from_slice(&q.to_le_bytes());
        }
        out
    }
}
