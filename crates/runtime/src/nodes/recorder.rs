//! The recorder node: every channel of the run into one MCAP file, with the metadata replay
//! needs to rebuild the run ([`RunMeta`]) and the robot's collision boxes for the `/scene`
//! channel.

use anyhow::{Context, Result};
use pipeline::NodeContext;

use super::Env;
use crate::run::{META_RUN, RunMeta};

pub(super) fn run(ctx: &NodeContext, env: &Env) -> Result<()> {
    let run = &env.run;
    let Some(path) = &run.record else {
        env.mark_ready(ctx.name())?;
        return Ok(());
    };
    let (_, model) = run.load_scene()?;
    let meta = RunMeta {
        seed: run.seed,
        max_attempts: run.max_attempts,
        stop_on_idle: run.stop_on_idle,
        scene: run.scene.clone(),
        started_from_db: run.db_in.as_ref().is_some_and(|p| p.exists()),
        adapt: run.adapt,
    };
    let mut config = pipeline::record::RecorderConfig {
        link_names: sim::LinkId::ALL
            .iter()
            .map(|l| l.urdf_name().to_string())
            .collect(),
        object_names: vec!["box".into()],
        collision_boxes: collision_boxes(&model),
        ..Default::default()
    };
    config
        .metadata
        .insert(META_RUN.into(), serde_json::to_string(&meta)?);
    if path.exists() {
        std::fs::remove_file(path).with_context(|| format!("replacing {}", path.display()))?;
    }
    // `run_recorder` signals ready itself, once its subscribers exist and the file is open.
    let summary = pipeline::record::run_recorder(ctx, path, config)
        .with_context(|| format!("recording {}", path.display()))?;
    if summary.missing() > 0 {
        eprintln!("recorder: {summary}");
    }
    Ok(())
}

/// The robot's collision boxes (Fig. 6) for the recorder's `/scene` channel.
pub(super) fn collision_boxes(model: &sim::RobotModel) -> Vec<pipeline::record::CollisionBox> {
    let mut out = Vec::new();
    for link in sim::LinkId::ALL {
        for (i, b) in model.link(link).boxes.iter().enumerate() {
            let t = b.origin.translation.vector;
            let q = b.origin.rotation.coords;
            out.push(pipeline::record::CollisionBox {
                id: format!("{}_{i}", link.urdf_name()),
                frame_id: link.urdf_name().to_string(),
                center: [t.x, t.y, t.z],
                rotation: [q.x, q.y, q.z, q.w],
                size: [
                    2.0 * b.half_extents.x,
                    2.0 * b.half_extents.y,
                    2.0 * b.half_extents.z,
                ],
            });
        }
    }
    out
}
