//! Latency of one IPC hop: a mocap publisher in a separate process → this process, where an
//! injectable *stage* turns the frame into a robot command; latency is measured from the
//! frame's capture stamp to the end of the stage. Percentiles over ≥ 100k frames, in event
//! mode and in spin mode, against the 8.33 ms frame budget.
//!
//! `cargo bench -p pipeline --bench ipc_latency` (100 000 frames per mode at 4 kHz, ~55 s;
//! `PIPELINE_FRAMES` / `PIPELINE_RATE_HZ` override). Without `--bench` (e.g. under
//! `cargo test --benches`) it runs a 2 000-frame smoke pass.
//!
//! The stage is where the full frame plugs in later (retarget → recognise against 32 models
//! → collision guard); today it is a copy into a [`RobotCommand`].

use std::ops::ControlFlow;
use std::process::{Command, ExitCode};
use std::time::Duration;

use pipeline::CommandMode;
use pipeline::latency::{LatencyStats, LatencySummary};
use pipeline::{Bus, BusConfig, MocapFrame, RobotCommand, Supervisor, WaitMode, Wake, Wire};

/// What runs between receiving a frame and having a command: injectable.
type Stage<'a> = &'a mut dyn FnMut(&MocapFrame) -> RobotCommand;

fn copy_stage(f: &MocapFrame) -> RobotCommand {
    let mut c = RobotCommand {
        header: f.header,
        mode: CommandMode::Mimic.code(),
        action_id: u32::MAX,
        ..RobotCommand::ZERO
    };
    c.joints.copy_from_slice(&f.channels[..9]);
    c
}

struct HopResult {
    summary: Option<LatencySummary>,
    missing: u64,
}

fn one_hop(
    mode: WaitMode,
    frames: u64,
    rate_hz: u64,
    stage: Stage<'_>,
) -> pipeline::Result<HopResult> {
    let bus = Bus::new(
        BusConfig::new(BusConfig::unique_prefix("lat"))
            .wait_mode(mode)
            .subscriber_buffer(4096),
    )?;
    let sup = Supervisor::new(bus.clone());
    let node = bus.node("stage")?;
    let sub = node.subscriber::<MocapFrame>()?;
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_pipeline-node"));
    cmd.env("PIPELINE_RATE_HZ", rate_hz.to_string())
        .env("PIPELINE_COUNT", frames.to_string())
        .env("PIPELINE_SOURCE_ID", "1");
    let child = sup.spawn_process("mocap-publisher", cmd)?;
    let clock = node.clock().clone();
    let mut lat = LatencyStats::with_capacity(frames as usize);
    let mut sink = 0.0;
    node.wait_loop(&[&sub], Duration::from_secs(3), |wake| {
        if wake == Wake::Idle {
            return Ok(ControlFlow::Break(()));
        }
        while let Some(f) = sub.receive()? {
            let c = stage(&f);
            lat.record(clock.now_ns().saturating_sub(f.header.capture_time_ns));
            sink += c.joints[0];
        }
        Ok(if lat.len() as u64 >= frames {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        })
    })?;
    std::hint::black_box(sink);
    child.stop(Duration::from_secs(10))?;
    let s = sub.total_stats();
    let missing = s.missing + frames.saturating_sub(s.received);
    drop((sub, node));
    bus.retire()?;
    Ok(HopResult {
        summary: lat.summary(),
        missing,
    })
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() -> ExitCode {
    let bench = std::env::args().any(|a| a == "--bench");
    let frames = env_u64("PIPELINE_FRAMES", if bench { 100_000 } else { 2_000 });
    let rate = env_u64("PIPELINE_RATE_HZ", 4_000);
    println!(
        "one IPC hop, publisher process -> subscriber + stage; {frames} frames at {rate} Hz; budget 8.33 ms"
    );
    println!(
        "{:<6} {:>8} {:>10} {:>10} {:>10} {:>10} {:>9} {:>8}",
        "mode", "frames", "p50 µs", "p99 µs", "p99.9 µs", "max µs", "p99/budg", "missing"
    );
    let mut ok = true;
    for mode in [WaitMode::Event, WaitMode::Spin] {
        let mut stage = copy_stage;
        match one_hop(mode, frames, rate, &mut stage) {
            Ok(HopResult {
                summary: Some(s),
                missing,
            }) => println!(
                "{:<6} {:>8} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>8.3}% {:>8}",
                format!("{mode:?}").to_lowercase(),
                s.count,
                s.p50_ns as f64 / 1e3,
                s.p99_ns as f64 / 1e3,
                s.p999_ns as f64 / 1e3,
                s.max_ns as f64 / 1e3,
                100.0 * s.p99_ns as f64 / s.budget_ns as f64,
                missing
            ),
            Ok(HopResult { summary: None, .. }) => {
                eprintln!("{mode:?}: no frame arrived");
                ok = false;
            }
            Err(e) => {
                eprintln!("{mode:?}: {e}");
                ok = false;
            }
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
