//! Full-frame latency (issue 6, "Latency harness"): a mocap frame published by a separate
//! process → retargeted → recognised against 32 models → guard-checked → robot command
//! received by another subscriber. Latency is measured from the frame's capture stamp (taken
//! in the publisher process just before it sends) to the command's arrival at the receiver.
//! p50, p99, p99.9 and max over ≥ 100k frames, in event mode and in spin mode, against the
//! 8.33 ms frame budget.
//!
//! `cargo bench --bench frame_latency` (100 000 frames per mode at 4 kHz, ~25 s a mode;
//! `FRAME_LATENCY_FRAMES` / `FRAME_LATENCY_RATE_HZ` override). Without `--bench` (e.g. under
//! `cargo test --benches`) it runs a 2 000-frame smoke pass.
//!
//! Processes and threads:
//! - **publisher** — this bench binary re-executed by [`Supervisor::spawn_process`]; it finds
//!   its role through [`child_main`] (`HOAPIMIT_NODE=bvh-publisher`). It streams the CMU clip
//!   `assets/mocap/115_02.bvh` as raw skeleton frames (cycling over its 401 frames), paced on
//!   absolute deadlines, each stamped with the wall clock just before `send`.
//! - **frame** thread — subscribes to `mocap` (event or spin), retargets with
//!   `Retargeter::for_skeleton` + `MappingConfig::cmu_cgspeed()`, pushes the pose into an
//!   `OnlineRecognizer` over 32 ten-state full-covariance HMMs (4 fitted with `Hmm::fit` on
//!   retargeted windows of the clip, each replicated 8×), checks it with
//!   `CollisionGuard::check_into`, and publishes a `RobotCommand` (the guard's hold rule of
//!   §II-B applied). The recogniser and retargeter restart at every clip cycle (a segment).
//! - **command** thread — subscribes to `robot_command` and records arrival − capture. It
//!   waits on events in both modes (`FRAME_LATENCY_SPIN_RECEIVER=1` makes it spin in spin
//!   mode too: two spinners on this 2-core machine starve the publisher process).

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::sync::mpsc;
use std::time::Duration;

use anyhow::{Context, Result, anyhow, bail};
use hmm::{Hmm, HmmConfig, OnlineRecognizer, Sequence};
use pipeline::latency::{LatencyStats, LatencySummary};
use pipeline::messages::{COMMAND_GUARD_BLOCKED, CommandMode, NONE_ID};
use pipeline::{
    Bus, BusConfig, Header, MocapFrame, NodeContext, NodeRegistry, NodeStatus, PaceMode, Pacer,
    RobotCommand, Supervisor, WaitMode, Wake, child_main,
};
use retarget::{Bvh, MappingConfig, Retargeter, TeacherFrame};
use sim::{CollisionGuard, RobotModel};

/// Number of models the recogniser runs against.
const MODELS: usize = 32;
/// Distinct fitted models (each replicated to reach [`MODELS`]).
const FITTED: usize = 4;
/// Source id of the publisher.
const SOURCE: u32 = 1;
/// Env: frames per mode.
const ENV_FRAMES: &str = "FRAME_LATENCY_FRAMES";
/// Env: publishing rate.
const ENV_RATE: &str = "FRAME_LATENCY_RATE_HZ";

fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn clip() -> Result<Bvh> {
    let p = asset("assets/mocap/115_02.bvh");
    Bvh::from_path(&p).with_context(|| format!("reading {}", p.display()))
}

fn env_u64(name: &str, default: u64) -> Result<u64> {
    match std::env::var(name) {
        Err(_) => Ok(default),
        Ok(v) => v
            .parse()
            .with_context(|| format!("{name}={v:?}: expected a non-negative integer")),
    }
}

// ---------------------------------------------------------------- publisher (child process)

fn bvh_publisher(ctx: &NodeContext) -> Result<()> {
    let rate = env_u64(ENV_RATE, 4_000)?.max(1);
    let count = env_u64(ENV_FRAMES, 0)?;
    let bvh = clip()?;
    let frames: Vec<MocapFrame> = bvh
        .frames()
        .map(|c| MocapFrame::skeleton(Header::new(SOURCE, 0, 0), c))
        .collect::<Option<_>>()
        .ok_or_else(|| anyhow!("the clip has more channels than a MocapFrame carries"))?;
    let publisher = ctx.publisher::<MocapFrame>()?;
    let clock = ctx.clock().clone();
    let mut pacer = Pacer::builder()
        .period_ns(1_000_000_000 / rate)
        .mode(PaceMode::Realtime)
        .build(clock.now_ns())?;
    let mut sequence = 0u64;
    while !ctx.stop_requested() && (count == 0 || sequence < count) {
        pacer.wait(clock.as_ref());
        let mut f = frames[(sequence % frames.len() as u64) as usize];
        f.header = Header::new(SOURCE, sequence, clock.now_ns());
        publisher.send(&f)?;
        sequence += 1;
    }
    Ok(())
}

fn child_registry() -> NodeRegistry {
    NodeRegistry::new().with("bvh-publisher", |ctx| {
        bvh_publisher(ctx).map_err(|e| pipeline::Error::NodeFailed {
            node: ctx.name().to_string(),
            detail: format!("{e:#}"),
        })
    })
}

// ---------------------------------------------------------------- the frame's work

/// Everything the frame thread needs, built before the run (not timed).
struct Stages {
    retargeter: Retargeter,
    recognizer: OnlineRecognizer,
    guard: CollisionGuard,
    clip_frames: u64,
}

fn build_stages() -> Result<Stages> {
    let bvh = clip()?;
    let mapping = MappingConfig::cmu_cgspeed()?;
    let mut retargeter = Retargeter::for_skeleton(bvh.skeleton(), &mapping)?;
    let poses = retargeter.retarget_clip(&bvh)?;
    retargeter.reset();
    let q: Vec<[f64; 9]> = poses.iter().map(|p| p.q).collect();
    // FITTED windows of the clip, each split into overlapping training sequences.
    let window = q.len() / FITTED;
    let mut fitted = Vec::with_capacity(FITTED);
    for k in 0..FITTED {
        let w = &q[k * window..(k + 1) * window];
        let seqs: Vec<Sequence> = (0..3)
            .map(|i| Sequence::from_frames(&w[i * window / 6..(i * window / 6 + window / 2)]))
            .collect::<hmm::Result<_>>()?;
        let refs: Vec<&Sequence> = seqs.iter().collect();
        let (h, _) = Hmm::fit(HmmConfig::default(), &refs)
            .with_context(|| format!("fitting model {k} on frames {}..", k * window))?;
        fitted.push(h);
    }
    let recognizer = OnlineRecognizer::new((0..MODELS).map(|i| (i as u32, &fitted[i % FITTED])))?;
    let urdf = asset("assets/hoap2.urdf");
    let model =
        RobotModel::from_urdf_file(&urdf).with_context(|| format!("loading {}", urdf.display()))?;
    Ok(Stages {
        retargeter,
        recognizer,
        guard: CollisionGuard::new(&model),
        clip_frames: bvh.num_frames() as u64,
    })
}

/// Per-stage time sums inside the frame thread, ns.
#[derive(Debug, Default, Clone, Copy)]
struct StageTimes {
    frames: u64,
    retarget: u64,
    recognise: u64,
    guard: u64,
    total: u64,
    /// p99 of the whole stage (receive → command sent), ns.
    total_p99: u64,
    blocked: u64,
    bad: u64,
}

fn frame_node(
    ctx: &NodeContext,
    mut st: Stages,
    ready: mpsc::Sender<()>,
) -> pipeline::Result<StageTimes> {
    let frames = ctx.subscriber::<MocapFrame>()?;
    let commands = ctx.publisher::<RobotCommand>()?;
    let _ = ready.send(());
    let clock = ctx.clock().clone();
    let mut t = StageTimes::default();
    let mut per_frame = LatencyStats::with_capacity(1 << 17);
    let mut pairs = Vec::with_capacity(16);
    let mut safe = [0.0; 9];
    ctx.wait_loop(&[&frames], Duration::from_millis(100), |_| {
        while let Some(f) = frames.receive()? {
            let t0 = clock.now_ns();
            if f.header.sequence % st.clip_frames == 0 {
                st.retargeter.reset();
                st.recognizer.reset();
            }
            let pose = st.retargeter.step(TeacherFrame::Skeleton(f.channels()));
            let t1 = clock.now_ns();
            let mut action = NONE_ID;
            if let Ok(p) = &pose
                && st.recognizer.push(&p.q).is_ok()
            {
                action = st.recognizer.best().map_or(NONE_ID, |(id, _)| id);
            }
            let t2 = clock.now_ns();
            let mut flags = 0;
            match &pose {
                Ok(p) if st.guard.check_into(&p.q, &mut pairs).is_ok() && pairs.is_empty() => {
                    safe = p.q;
                }
                Ok(_) => {
                    flags |= COMMAND_GUARD_BLOCKED;
                    t.blocked += 1;
                }
                Err(_) => t.bad += 1,
            }
            let t3 = clock.now_ns();
            commands.send(&RobotCommand {
                header: f.header,
                mode: CommandMode::Mimic.code(),
                action_id: action,
                step: 0,
                flags,
                joints: safe,
            })?;
            t.frames += 1;
            t.retarget += t1 - t0;
            t.recognise += t2 - t1;
            t.guard += t3 - t2;
            let dt = clock.now_ns() - t0;
            t.total += dt;
            per_frame.record(dt);
        }
        Ok(ControlFlow::Continue(()))
    })?;
    t.total_p99 = per_frame.summary().map_or(0, |s| s.p99_ns);
    Ok(t)
}

struct Received {
    latency: LatencyStats,
    missing: u64,
    received: u64,
}

fn command_node(
    ctx: &NodeContext,
    expect: u64,
    mode: WaitMode,
    ready: mpsc::Sender<()>,
) -> pipeline::Result<Received> {
    let commands =
        ctx.subscriber_with::<RobotCommand>(mode, ctx.bus().config().subscriber_buffer)?;
    let _ = ready.send(());
    let clock = ctx.clock().clone();
    let mut latency = LatencyStats::with_capacity(expect as usize);
    let mut last = 0;
    ctx.wait_loop(&[&commands], Duration::from_secs(3), |wake| {
        if wake == Wake::Idle {
            return Ok(ControlFlow::Break(()));
        }
        while let Some(c) = commands.receive()? {
            latency.record(clock.now_ns().saturating_sub(c.header.capture_time_ns));
            last = c.header.sequence;
        }
        Ok(if last + 1 >= expect {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        })
    })?;
    let s = commands.total_stats();
    Ok(Received {
        latency,
        missing: s.missing,
        received: s.received,
    })
}

struct ModeResult {
    summary: LatencySummary,
    lost: u64,
    stages: StageTimes,
}

/// Whether the command receiver spins too in spin mode (`FRAME_LATENCY_SPIN_RECEIVER=1`).
/// Off by default: with the frame thread spinning, a second spinner leaves the 2-core machine
/// no core for the publisher process, and the tail measures the scheduler, not the frame.
fn spin_receiver() -> bool {
    std::env::var("FRAME_LATENCY_SPIN_RECEIVER").is_ok_and(|v| v == "1")
}

fn run_mode(mode: WaitMode, frames: u64, rate_hz: u64) -> Result<ModeResult> {
    let stages = build_stages()?;
    let bus = Bus::new(
        BusConfig::new(BusConfig::unique_prefix("frame"))
            .wait_mode(mode)
            .subscriber_buffer(4096),
    )?;
    let sup = Supervisor::new(bus.clone());
    let (ready_tx, ready_rx) = mpsc::channel();
    let tx = ready_tx.clone();
    let rx_mode = if spin_receiver() {
        mode
    } else {
        WaitMode::Event
    };
    let receiver =
        sup.spawn_thread("command", move |ctx| command_node(ctx, frames, rx_mode, tx))?;
    let frame = sup.spawn_thread("frame", move |ctx| frame_node(ctx, stages, ready_tx))?;
    for _ in 0..2 {
        ready_rx
            .recv_timeout(Duration::from_secs(10))
            .context("a harness thread did not come up")?;
    }
    let exe = std::env::current_exe().context("locating the bench executable")?;
    let mut cmd = Command::new(exe);
    cmd.env(ENV_RATE, rate_hz.to_string())
        .env(ENV_FRAMES, frames.to_string());
    let mut child = sup.spawn_process("bvh-publisher", cmd)?;
    // The receiver ends by itself (last frame, or 3 s without commands); a publisher that
    // dies is reported.
    let mut receiver = receiver;
    let polls = (frames / rate_hz.max(1) + 60) * 20;
    for _ in 0..polls {
        if receiver.status()? != NodeStatus::Running {
            break;
        }
        if let NodeStatus::Failed(e) | NodeStatus::Killed(e) = child.status()? {
            bail!("the publisher process stopped: {e}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let rx = receiver
        .stop(Duration::from_secs(10))?
        .ok_or_else(|| anyhow!("the command receiver returned nothing"))?;
    child.stop(Duration::from_secs(10))?;
    let stages = frame
        .stop(Duration::from_secs(10))?
        .ok_or_else(|| anyhow!("the frame thread returned nothing"))?;
    bus.retire()?;
    let summary = rx
        .latency
        .summary()
        .ok_or_else(|| anyhow!("no robot command arrived"))?;
    Ok(ModeResult {
        summary,
        lost: rx.missing + frames.saturating_sub(rx.received),
        stages,
    })
}

fn main() -> ExitCode {
    if let Some(r) = child_main(&child_registry()) {
        return match r {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("frame_latency publisher: {e}");
                ExitCode::FAILURE
            }
        };
    }
    match parent() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("frame_latency: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn parent() -> Result<()> {
    let bench = std::env::args().any(|a| a == "--bench");
    let frames = env_u64(ENV_FRAMES, if bench { 100_000 } else { 2_000 })?;
    let rate = env_u64(ENV_RATE, 4_000)?.max(1);
    if frames == 0 {
        bail!("{ENV_FRAMES} must be at least 1");
    }
    println!(
        "full frame: publisher process (CMU 115_02 skeleton frames) -> retarget -> recognise \
         ({MODELS} HMMs) -> guard -> robot command received; {frames} frames per mode at \
         {rate} Hz; budget 8.33 ms"
    );
    println!(
        "mode = how the frame thread waits for mocap; the command receiver waits on events{}",
        if spin_receiver() {
            " (spins too in spin mode: FRAME_LATENCY_SPIN_RECEIVER=1)"
        } else {
            " in both modes"
        }
    );
    println!(
        "{:<6} {:>8} {:>10} {:>10} {:>10} {:>10} {:>9} {:>6} | {:>9} {:>9} {:>9} {:>9} {:>9} {:>8}",
        "mode",
        "frames",
        "p50 µs",
        "p99 µs",
        "p99.9 µs",
        "max µs",
        "p99/budg",
        "lost",
        "retarget",
        "recognise",
        "guard",
        "stage",
        "stage p99",
        "blocked",
    );
    let mut failed = Vec::new();
    for mode in [WaitMode::Event, WaitMode::Spin] {
        let name = format!("{mode:?}").to_lowercase();
        match run_mode(mode, frames, rate) {
            Ok(r) => {
                let s = r.summary;
                let n = r.stages.frames.max(1) as f64;
                let mean = |ns: u64| ns as f64 / n / 1e3;
                println!(
                    "{:<6} {:>8} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>8.3}% {:>6} | {:>7.2}µs \
                     {:>7.2}µs {:>7.2}µs {:>7.2}µs {:>7.1}µs {:>8}",
                    name,
                    s.count,
                    s.p50_ns as f64 / 1e3,
                    s.p99_ns as f64 / 1e3,
                    s.p999_ns as f64 / 1e3,
                    s.max_ns as f64 / 1e3,
                    100.0 * s.p99_ns as f64 / s.budget_ns as f64,
                    r.lost,
                    mean(r.stages.retarget),
                    mean(r.stages.recognise),
                    mean(r.stages.guard),
                    mean(r.stages.total),
                    r.stages.total_p99 as f64 / 1e3,
                    r.stages.blocked,
                );
                if r.stages.bad > 0 {
                    println!("{name}: {} frame(s) could not be retargeted", r.stages.bad);
                }
            }
            Err(e) => {
                eprintln!("{name}: {e:#}");
                failed.push(name);
            }
        }
    }
    println!(
        "per-stage columns: mean time inside the frame thread (stage = receive → command sent; its p99 too)"
    );
    if failed.is_empty() {
        Ok(())
    } else {
        bail!("failed: {}", failed.join(", "))
    }
}
