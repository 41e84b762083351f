//! The retarget node: mocap frames → the teacher's pose on the robot's 9 DOF (§II-A: "a
//! simple linear mapping translates in real time from human movement ... to joint angles fit
//! to the robot DOFs"), clamped to the joint limits. The pose keeps the frame's header.

use std::ops::ControlFlow;
use std::time::Duration;

use anyhow::{Context, Result};
use pipeline::messages::{
    MOCAP_CHANNELS_VALID, MocapKind, POSE_CLAMPED, POSE_CLAMPED_DOF_SHIFT, POSE_HELD,
};
use pipeline::{MocapFrame, NodeContext, RetargetedPose, Wire};
use retarget::{LinearMap, MappingConfig, Retargeter, TeacherFrame};
use vocabulary::JointLimits;

use super::Env;
use crate::run::SourceSpec;

/// Runs the node until stopped.
pub(super) fn run(ctx: &NodeContext, env: &Env) -> Result<()> {
    let run = &env.run;
    let frames = ctx.subscriber::<MocapFrame>()?;
    let poses = ctx.publisher::<RetargetedPose>()?;
    env.mark_ready(ctx.name())?;
    // The simulated teacher already emits robot-DOF angles: identity map, HOAP-2 limits.
    let mut joints = Retargeter::joint_space(LinearMap::identity(), JointLimits::HOAP2);
    let mut skeleton = match &run.source {
        SourceSpec::Bvh { path, mapping } | SourceSpec::Mimic { path, mapping } => {
            let bvh = retarget::Bvh::from_path(path)
                .with_context(|| format!("reading BVH {}", path.display()))?;
            let config = match mapping {
                Some(p) => MappingConfig::from_path(p)
                    .with_context(|| format!("reading mapping {}", p.display()))?,
                None => MappingConfig::cmu_cgspeed()?,
            };
            Some(Retargeter::for_skeleton(bvh.skeleton(), &config)?)
        }
        _ => None,
    };
    let mut last = [0.0; 9];
    let mut bad = 0u64;
    ctx.wait_loop(&[&frames], Duration::from_millis(100), |_| {
        while let Some(f) = frames.receive()? {
            let pose = match (MocapKind::from_code(f.kind), f.flags & MOCAP_CHANNELS_VALID) {
                (_, 0) => None,
                (Some(MocapKind::RobotJoints), _) if f.channels().len() == 9 => {
                    let mut q = [0.0; 9];
                    q.copy_from_slice(f.channels());
                    joints.step(TeacherFrame::Joints(&q)).ok()
                }
                (Some(MocapKind::Skeleton), _) => skeleton
                    .as_mut()
                    .and_then(|r| r.step(TeacherFrame::Skeleton(f.channels())).ok()),
                _ => None,
            };
            let mut out = RetargetedPose {
                header: f.header,
                ..RetargetedPose::ZERO
            };
            match pose {
                Some(p) => {
                    last = p.q;
                    out.joints = p.q;
                    if !p.clamped.is_empty() {
                        out.flags |=
                            POSE_CLAMPED | (u32::from(p.clamped.bits()) << POSE_CLAMPED_DOF_SHIFT);
                    }
                }
                None => {
                    bad += 1;
                    out.joints = last;
                    out.flags |= POSE_HELD;
                }
            }
            poses.send(&out)?;
        }
        Ok(ControlFlow::Continue(()))
    })?;
    if bad > 0 {
        eprintln!("retarget: {bad} frame(s) could not be retargeted and held the previous pose");
    }
    Ok(())
}
