//! A host for the pipeline's stock nodes as separate processes (used by the process tests and
//! the latency harness; the product's `hoapimit node NAME` hosts the real nodes the same way).
//!
//! Run by a [`pipeline::Supervisor`], which sets `HOAPIMIT_NODE` and `HOAPIMIT_BUS`. Nodes:
//!
//! - `mocap-publisher`: publishes robot-joint [`pipeline::MocapFrame`]s stamped with the wall
//!   clock just before sending. `PIPELINE_RATE_HZ` (default 120), `PIPELINE_COUNT` (0 = until
//!   stopped, default 0), `PIPELINE_SOURCE_ID` (default 1).

use std::process::ExitCode;

use pipeline::{
    Error, Header, MocapFrame, NodeContext, NodeRegistry, PaceMode, Pacer, Result, child_main,
};

fn env_u64(name: &'static str, default: u64) -> Result<u64> {
    match std::env::var(name) {
        Err(_) => Ok(default),
        Ok(v) => v.parse().map_err(|_| Error::InvalidConfig {
            field: name,
            value: v,
            reason: "expected a non-negative integer",
        }),
    }
}

fn mocap_publisher(ctx: &NodeContext) -> Result<()> {
    let rate = env_u64("PIPELINE_RATE_HZ", 120)?.max(1);
    let count = env_u64("PIPELINE_COUNT", 0)?;
    let source_id = u32::try_from(env_u64("PIPELINE_SOURCE_ID", 1)?).unwrap_or(u32::MAX);
    let publisher = ctx.publisher::<MocapFrame>()?;
    let clock = ctx.clock().clone();
    let mut pacer = Pacer::builder()
        .period_ns(1_000_000_000 / rate)
        .mode(PaceMode::Realtime)
        .build(clock.now_ns())?;
    let mut sequence = 0u64;
    while !ctx.stop_requested() && (count == 0 || sequence < count) {
        pacer.wait(clock.as_ref());
        let joints = [sequence as f64 * 1e-3; 9];
        let frame =
            MocapFrame::robot_joints(Header::new(source_id, sequence, clock.now_ns()), joints);
        publisher.send(&frame)?;
        sequence += 1;
    }
    Ok(())
}

fn main() -> ExitCode {
    let registry = NodeRegistry::new().with("mocap-publisher", mocap_publisher);
    match child_main(&registry) {
        None => {
            eprintln!(
                "pipeline-node: run by a pipeline::Supervisor (HOAPIMIT_NODE unset); nodes: {}",
                registry.names().join(", ")
            );
            ExitCode::from(2)
        }
        Some(Ok(())) => ExitCode::SUCCESS,
        Some(Err(e)) => {
            eprintln!("pipeline-node: {}", pipeline::chain(&e));
            ExitCode::FAILURE
        }
    }
}
