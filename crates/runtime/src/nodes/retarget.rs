//! The retarget node: mocap frames → the teacher's pose on the robot's 9 DOF (§II-A: "a
//! simple linear mapping translates in real time from human movement ... to joint angles fit
//! to the robot DOFs"), clamped to the joint limits. The pose keeps the frame's header.

use std::ops::ControlFlow;
use std::time::Duration;

use anyhow::Result;
use pipeline::{MOCAP_CHANNELS_VALID, MocapKind, POSE_CLAMPED, POSE_CLAMPED_DOF_SHIFT, POSE_HELD};
use pipeline::{MocapFrame, NodeContext, RetargetedPose, Wire};
use retarget::{LinearMap, MappingConfig, Retargeter, TeacherFrame};

use super::Env;
use crate::run::SourceSpec;

/// Runs the node until stopped.
pub(super) fn run(ctx: &NodeContext, env: &Env) -> Result<()> {
    let run = &env.run;
    let frames = ctx.subscriber::<MocapFrame>()?;
    let poses = ctx.publisher::<RetargetedPose>()?;
    env.mark_ready(ctx.name())?;
    // The simulated teacher already emits robot-DOF angles: identity map, and the limits the
    // robot itself clamps to (its URDF's).
    let (_, model) = run.load_scene()?;
    let mut joints = Retargeter::joint_space(LinearMap::identity(), *model.limits());
    let mut skeleton = match &run.source {
        SourceSpec::Bvh { path, mapping } | SourceSpec::Mimic { path, mapping, .. } => {
            let bvh = retarget::Bvh::from_path(path)?;
            let config = match mapping {
                Some(p) => MappingConfig::from_path(p)?,
                None => MappingConfig::cmu_cgspeed()?,
            };
            Some(Retargeter::for_skeleton(
                bvh.skeleton(),
                &config,
                *model.limits(),
            )?)
        }
        _ => None,
    };
    let mut last = [0.0; 9];
    let mut held = Held::default();
    ctx.wait_loop(&[&frames], Duration::from_millis(100), |_| {
        while let Some(f) = frames.receive()? {
            let pose = match (MocapKind::from_code(f.kind), f.flags & MOCAP_CHANNELS_VALID) {
                (_, 0) => Err(("the frame's channels are not valid", None)),
                (Some(MocapKind::RobotJoints), _) if f.channels().len() == 9 => {
                    let mut q = [0.0; 9];
                    q.copy_from_slice(f.channels());
                    joints
                        .step(TeacherFrame::Joints(&q))
                        .map_err(|e| ("retargeting failed", Some(e.to_string())))
                }
                (Some(MocapKind::RobotJoints), _) => Err((
                    "a robot-joints frame without 9 channels",
                    Some(format!("{} channels", f.channels().len())),
                )),
                (Some(MocapKind::Skeleton), _) => match skeleton.as_mut() {
                    Some(r) => r
                        .step(TeacherFrame::Skeleton(f.channels()))
                        .map_err(|e| ("retargeting failed", Some(e.to_string()))),
                    None => Err(("a skeleton frame in a run without a BVH skeleton", None)),
                },
                _ => Err((
                    "a frame of unknown kind",
                    Some(format!("kind code {}", f.kind)),
                )),
            };
            let mut out = RetargetedPose {
                header: f.header,
                ..RetargetedPose::ZERO
            };
            match pose {
                Ok(p) => {
                    last = p.q;
                    out.joints = p.q;
                    if !p.clamped.is_empty() {
                        out.flags |=
                            POSE_CLAMPED | (u32::from(p.clamped.bits()) << POSE_CLAMPED_DOF_SHIFT);
                    }
                }
                Err((reason, detail)) => {
                    held.count(reason, detail);
                    out.joints = last;
                    out.flags |= POSE_HELD;
                }
            }
            poses.send(&out)?;
        }
        Ok(ControlFlow::Continue(()))
    })?;
    if let Some(report) = held.report() {
        eprintln!("retarget: {report}");
    }
    Ok(())
}

/// Frames that held the previous pose, counted per reason, with the first one's detail.
#[derive(Debug, Default)]
struct Held {
    by_reason: std::collections::BTreeMap<&'static str, (u64, Option<String>)>,
}

impl Held {
    fn count(&mut self, reason: &'static str, detail: Option<String>) {
        let e = self.by_reason.entry(reason).or_insert((0, detail));
        e.0 += 1;
    }

    /// `"N frame(s) held the previous pose: n × reason (first: detail); …"`, if any did.
    fn report(&self) -> Option<String> {
        let total: u64 = self.by_reason.values().map(|(n, _)| n).sum();
        if total == 0 {
            return None;
        }
        let parts: Vec<String> = self
            .by_reason
            .iter()
            .map(|(reason, (n, first))| match first {
                Some(d) => format!("{n} × {reason} (first: {d})"),
                None => format!("{n} × {reason}"),
            })
            .collect();
        Some(format!(
            "{total} frame(s) held the previous pose: {}",
            parts.join("; ")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::Held;

    #[test]
    fn held_frames_are_counted_per_reason_with_the_first_detail() {
        let mut h = Held::default();
        assert_eq!(h.report(), None);
        h.count("retargeting failed", Some("frame 3: DOF 4 is NaN".into()));
        h.count("retargeting failed", Some("frame 9: DOF 1 is NaN".into()));
        h.count("the frame's channels are not valid", None);
        assert_eq!(
            h.report().unwrap(),
            "3 frame(s) held the previous pose: 2 × retargeting failed (first: frame 3: DOF 4 \
             is NaN); 1 × the frame's channels are not valid"
        );
    }
}
