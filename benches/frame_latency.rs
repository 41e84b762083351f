//! Full-frame latency (issue 6, "Latency harness"): a mocap frame published by a separate
//! process → retargeted → recognised against 32 models → guard-checked → robot command
//! received by another subscriber. Latency is measured from the frame's capture stamp (taken
//! in the publisher process just before it sends) to the command's arrival at the receiver.
//! p50, p99, p99.9 and max over ≥ 100k frames, in event mode and in spin mode, against the
//! 8.33 ms frame budget.
//!
//! `cargo bench --bench frame_latency` (100 000 frames per mode at 4 kHz, ~25 s a mode;
//! `FRAME_LATENCY_FRAMES` / `FRAME_LATENCY_RATE_HZ` override, `FRAME_LATENCY_MODES=event`
//! runs one mode). Without `--bench` (e.g. under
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
//!   the learner's `SafeFollower` (limits, then the guard's nearest free pose, §II-B), and
//!   publishes a `RobotCommand`. The recogniser and retargeter restart at every clip cycle (a segment).
//! - **command** thread — subscribes to `robot_command` and records arrival − capture. It
//!   waits on events in both modes (`FRAME_LATENCY_SPIN_RECEIVER=1` makes it spin in spin
//!   mode too: two spinners on this 2-core machine starve the publisher process).
//!
//! **Real-time tuning** (opt-in: `cargo bench --bench frame_latency -- --rt`, or
//! `FRAME_LATENCY_RT=1`): what a robotics deployment would do on a shared machine. Every
//! process locks its memory (`mlockall(MCL_CURRENT | MCL_FUTURE)`); the frame thread runs
//! `SCHED_FIFO` (priority 80) pinned to CPU 1; the publisher process and the command thread
//! run `SCHED_FIFO` (priority 70) pinned to CPU 0, so the stage never shares its core with
//! the frames' producer. In spin mode the frame thread is pinned but stays `SCHED_OTHER`: a
//! spinning FIFO thread is throttled by the kernel's RT-bandwidth limit (50 ms a second). Needs root or `CAP_SYS_NICE` + `CAP_IPC_LOCK`; a refused call is
//! an error, not a silent fallback. Without it everything runs under the default scheduler.
//!
//! **Idle polling** (opt-in: `-- --poll-idle`, or `FRAME_LATENCY_POLL_IDLE=1`; combines with
//! `--rt`): in event mode a `SCHED_IDLE` spinner on every CPU keeps the vCPUs from halting
//! between frames, the user-space form of booting with `idle=poll` (see [`IdlePollers`]).
//!
//! A counting global allocator records how many heap allocations the frame thread makes
//! while it handles frames (receive → command sent); the `allocs` column reports them. A
//! second line per mode splits the latency into capture → taken by the frame thread (the
//! wake-up), the stage, and command sent → received (the second wake-up).

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::sync::mpsc;
use std::time::Duration;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use anyhow::{Context, Result, anyhow, bail};
use hmm::{Hmm, HmmConfig, OnlineRecognizer, Sequence};
use pipeline::latency::{LatencyStats, LatencySummary};
use pipeline::{
    Bus, BusConfig, Header, MocapFrame, NodeContext, NodeRegistry, NodeStatus, PaceMode, Pacer,
    RobotCommand, Supervisor, WaitMode, Wake, child_main,
};
use pipeline::{COMMAND_COLLISION_LIMITED, CommandMode, NONE_ID};
use retarget::{Bvh, MappingConfig, Retargeter, TeacherFrame};
use sim::{CollisionGuard, RobotModel, SafeFollower, Scene};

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
/// Env: real-time tuning (`1`), also set by `--rt` and passed on to the publisher process.
const ENV_RT: &str = "FRAME_LATENCY_RT";

// ---------------------------------------------------------------- allocation counting

thread_local! {
    /// Heap allocations (alloc, alloc_zeroed, realloc) made by the current thread.
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

/// The system allocator, counting allocations per thread.
struct CountingAlloc;

// SAFETY: every call is forwarded unchanged to `System`; the counter is a const-initialised
// thread-local without a destructor, so touching it never allocates or re-enters.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

fn thread_allocs() -> u64 {
    ALLOCS.with(Cell::get)
}

// ---------------------------------------------------------------- real-time tuning

/// Env: idle polling (`1`), also set by `--poll-idle`.
const ENV_POLL_IDLE: &str = "FRAME_LATENCY_POLL_IDLE";

/// CPU time the hypervisor gave to others while this VM wanted it (`steal` in /proc/stat),
/// in clock ticks, summed over all CPUs; `None` where the kernel does not report it.
fn steal_ticks() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let cpu = stat.lines().find(|l| l.starts_with("cpu "))?;
    cpu.split_whitespace().nth(8)?.parse().ok()
}

/// Env: which modes to run, comma-separated (`event`, `spin`; default both).
const ENV_MODES: &str = "FRAME_LATENCY_MODES";

fn modes() -> Result<Vec<WaitMode>> {
    let Ok(list) = std::env::var(ENV_MODES) else {
        return Ok(vec![WaitMode::Event, WaitMode::Spin]);
    };
    list.split(',')
        .map(|m| match m.trim() {
            "event" => Ok(WaitMode::Event),
            "spin" => Ok(WaitMode::Spin),
            other => bail!("{ENV_MODES}={list:?}: unknown mode {other:?} (event, spin)"),
        })
        .collect()
}

fn poll_idle_requested() -> bool {
    std::env::args().any(|a| a == "--poll-idle")
        || std::env::var(ENV_POLL_IDLE).is_ok_and(|v| v == "1")
}

fn rt_requested() -> bool {
    std::env::args().any(|a| a == "--rt") || std::env::var(ENV_RT).is_ok_and(|v| v == "1")
}

/// SCHED_FIFO, CPU pinning and memory locking through the C library std already links.
#[cfg(target_os = "linux")]
mod rt {
    use anyhow::{Result, bail};
    use std::io;

    #[repr(C)]
    struct SchedParam {
        sched_priority: i32,
    }
    const SCHED_FIFO: i32 = 1;
    const MCL_CURRENT: i32 = 1;
    const MCL_FUTURE: i32 = 2;
    /// glibc's `cpu_set_t`: 1024 bits.
    type CpuSet = [u64; 16];

    unsafe extern "C" {
        fn sched_setscheduler(pid: i32, policy: i32, param: *const SchedParam) -> i32;
        fn sched_setaffinity(pid: i32, size: usize, mask: *const CpuSet) -> i32;
        fn mlockall(flags: i32) -> i32;
    }

    /// Locks the process's current and future pages in RAM (no page faults later).
    pub(super) fn lock_memory() -> Result<()> {
        // SAFETY: plain syscall wrapper, no pointers.
        if unsafe { mlockall(MCL_CURRENT | MCL_FUTURE) } != 0 {
            bail!("mlockall: {}", io::Error::last_os_error());
        }
        Ok(())
    }

    /// Pins the calling thread to `cpu`.
    fn pin_current_thread(cpu: usize) -> Result<()> {
        let mut set: CpuSet = [0; 16];
        set[cpu / 64] |= 1 << (cpu % 64);
        // SAFETY: pid 0 is the calling thread; `set` outlives the call and has the size given.
        if unsafe { sched_setaffinity(0, std::mem::size_of::<CpuSet>(), &set) } != 0 {
            bail!(
                "sched_setaffinity(cpu {cpu}): {}",
                io::Error::last_os_error()
            );
        }
        Ok(())
    }

    /// Sets the calling thread's scheduling policy.
    fn set_current_policy(policy: i32, priority: i32, what: &str) -> Result<()> {
        let param = SchedParam {
            sched_priority: priority,
        };
        // SAFETY: pid 0 is the calling thread; `param` outlives the call.
        if unsafe { sched_setscheduler(0, policy, &param) } != 0 {
            bail!("sched_setscheduler({what}): {}", io::Error::last_os_error());
        }
        Ok(())
    }

    /// Pins the calling thread to `cpu` and makes it SCHED_IDLE: it runs only when nothing
    /// else on that CPU can, and any wake-up preempts it at once.
    pub(super) fn make_current_thread_idle_class(cpu: usize) -> Result<()> {
        const SCHED_IDLE: i32 = 5;
        pin_current_thread(cpu)?;
        set_current_policy(SCHED_IDLE, 0, "SCHED_IDLE")
    }

    /// Pins the calling thread to `cpu` and, with `Some(priority)`, makes it SCHED_FIFO.
    pub(super) fn make_current_thread_rt(priority: Option<i32>, cpu: usize) -> Result<()> {
        pin_current_thread(cpu)?;
        match priority {
            Some(p) => set_current_policy(SCHED_FIFO, p, &format!("SCHED_FIFO {p}")),
            None => Ok(()),
        }
    }
}

#[cfg(not(target_os = "linux"))]
mod rt {
    use anyhow::{Result, bail};
    pub(super) fn make_current_thread_idle_class(_: usize) -> Result<()> {
        bail!("idle polling is implemented for Linux only")
    }
    pub(super) fn lock_memory() -> Result<()> {
        bail!("real-time tuning is implemented for Linux only")
    }
    pub(super) fn make_current_thread_rt(_: Option<i32>, _: usize) -> Result<()> {
        bail!("real-time tuning is implemented for Linux only")
    }
}

/// Idle pollers (`--poll-idle`): one `SCHED_IDLE` thread per CPU that spins while the CPU
/// has nothing else to run, so that no CPU ever executes `HLT`.
///
/// On a virtual machine without a guest idle driver (this one: cpuidle "none"), an idle vCPU
/// halts and leaves the host; waking a thread there takes a host-side reschedule, tens to
/// hundreds of microseconds when the host is busy, and that, not the work, is the event-mode
/// tail on a quiet machine. This is the user-space form of booting with `idle=poll` (or of
/// holding `/dev/cpu_dma_latency` at 0 where a cpuidle driver exists), which a real-time
/// deployment would configure; it costs a fully busy CPU per core. The pipeline's own
/// threads still block in their WaitSets: event mode stays event mode.
struct IdlePollers {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    threads: Vec<std::thread::JoinHandle<Result<()>>>,
}

impl IdlePollers {
    fn start() -> Result<Self> {
        use std::sync::atomic::{AtomicBool, Ordering};
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let mut threads = Vec::with_capacity(cpus);
        for cpu in 0..cpus {
            let stop = stop.clone();
            threads.push(
                std::thread::Builder::new()
                    .name(format!("idle-poll-{cpu}"))
                    .spawn(move || {
                        rt::make_current_thread_idle_class(cpu)?;
                        while !stop.load(Ordering::Relaxed) {
                            std::hint::spin_loop();
                        }
                        Ok(())
                    })
                    .context("spawning an idle poller")?,
            );
        }
        Ok(IdlePollers { stop, threads })
    }

    fn finish(self) -> Result<()> {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        for t in self.threads {
            t.join()
                .map_err(|_| anyhow!("an idle poller panicked"))?
                .context("idle poller")?;
        }
        Ok(())
    }
}

/// CPU of the frame thread under `--rt`.
const RT_STAGE_CPU: usize = 1;
/// CPU of the publisher process and the command thread under `--rt`.
const RT_IO_CPU: usize = 0;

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
    if rt_requested() {
        rt::lock_memory()?;
        rt::make_current_thread_rt(Some(70), RT_IO_CPU)?;
    }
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
    follower: SafeFollower,
    clip_frames: u64,
}

fn build_stages() -> Result<Stages> {
    let bvh = clip()?;
    let mapping = MappingConfig::cmu_cgspeed()?;
    let urdf = asset("assets/hoap2.urdf");
    let model =
        RobotModel::from_urdf_file(&urdf).with_context(|| format!("loading {}", urdf.display()))?;
    let mut retargeter = Retargeter::for_skeleton(bvh.skeleton(), &mapping, *model.limits())?;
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
    let recognizer = OnlineRecognizer::new(
        (0..MODELS).map(|i| (vocabulary::ActionId(i as u32), &fitted[i % FITTED])),
    )?;
    let guard = CollisionGuard::new(&model);
    let rest = Scene::from_file(asset("assets/scenes/lab.json"))?.robot;
    let follower = SafeFollower::new(
        model.motion_limits(rest.max_acceleration_rad_s2)?,
        1.0 / 120.0,
        &rest.rest_pose,
        &guard,
    )?;
    Ok(Stages {
        retargeter,
        recognizer,
        follower,
        guard,
        clip_frames: bvh.num_frames() as u64,
    })
}

/// Per-stage time sums inside the frame thread, ns.
#[derive(Debug, Default, Clone)]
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
    /// Heap allocations by the frame thread while handling frames (receive → command sent).
    allocs: u64,
    /// Heap allocations by the frame thread over its whole wait loop (waits included).
    loop_allocs: u64,
    /// Capture → taken off the `mocap` subscriber, per frame.
    inbound: Option<LatencySummary>,
    /// Receive → command sent, per frame.
    stage: Option<LatencySummary>,
    /// Capture → command sent, by sequence number (u64::MAX: never sent).
    sent: Vec<u64>,
}

fn rt_node_error(ctx: &NodeContext, e: anyhow::Error) -> pipeline::Error {
    pipeline::Error::NodeFailed {
        node: ctx.name().to_string(),
        detail: format!("real-time tuning: {e:#}"),
    }
}

fn frame_node(
    ctx: &NodeContext,
    mut st: Stages,
    expect: u64,
    rt: bool,
    ready: mpsc::Sender<()>,
) -> pipeline::Result<StageTimes> {
    if rt {
        // A SCHED_FIFO thread that never sleeps is stopped by the kernel's RT-bandwidth limit
        // (sched_rt_runtime_us: 50 ms of every second go to normal tasks), so in spin mode the
        // frame thread is only pinned.
        let fifo = (ctx.bus().config().wait_mode == WaitMode::Event).then_some(80);
        rt::make_current_thread_rt(fifo, RT_STAGE_CPU).map_err(|e| rt_node_error(ctx, e))?;
    }
    let frames = ctx.subscriber::<MocapFrame>()?;
    let commands = ctx.publisher::<RobotCommand>()?;
    let _ = ready.send(());
    let clock = ctx.clock().clone();
    let mut t = StageTimes::default();
    let mut per_frame = LatencyStats::with_capacity(expect as usize + 1024);
    let mut inbound = LatencyStats::with_capacity(expect as usize + 1024);
    t.sent = vec![u64::MAX; expect as usize];
    let mut safe = [0.0; 9];
    let loop_start = thread_allocs();
    ctx.wait_loop(&[&frames], Duration::from_millis(100), |_| {
        let a0 = thread_allocs();
        while let Some(f) = frames.receive()? {
            let t0 = clock.now_ns();
            inbound.record(t0.saturating_sub(f.header.capture_time_ns));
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
                action = st.recognizer.best().map_or(NONE_ID, |(id, _)| id.0);
            }
            let t2 = clock.now_ns();
            let mut flags = 0;
            let mut target = safe;
            // The learner's path (issue 15): joint, speed and acceleration limits, then the
            // guard's nearest free pose.
            match pose.as_ref().map(|p| st.follower.follow(&st.guard, &p.q)) {
                Ok(Ok(out)) => {
                    safe = out.sent;
                    target = out.target;
                    if out.collision_limited {
                        flags |= COMMAND_COLLISION_LIMITED;
                        t.blocked += 1;
                    }
                }
                _ => t.bad += 1,
            }
            let t3 = clock.now_ns();
            commands.send(&RobotCommand {
                header: f.header,
                mode: CommandMode::Mimic.code(),
                action_id: action,
                step: 0,
                flags,
                joints: safe,
                target,
                ..RobotCommand::default()
            })?;
            let t4 = clock.now_ns();
            if let Some(v) = t.sent.get_mut(f.header.sequence as usize) {
                *v = t4.saturating_sub(f.header.capture_time_ns);
            }
            t.frames += 1;
            t.retarget += t1 - t0;
            t.recognise += t2 - t1;
            t.guard += t3 - t2;
            let dt = t4 - t0;
            t.total += dt;
            per_frame.record(dt);
        }
        t.allocs += thread_allocs() - a0;
        Ok(ControlFlow::Continue(()))
    })?;
    t.loop_allocs = thread_allocs() - loop_start;
    t.stage = per_frame.summary();
    t.total_p99 = t.stage.map_or(0, |s| s.p99_ns);
    t.inbound = inbound.summary();
    Ok(t)
}

struct Received {
    latency: LatencyStats,
    /// Capture → command received, by sequence number (u64::MAX: never received).
    arrived: Vec<u64>,
    missing: u64,
    received: u64,
}

fn command_node(
    ctx: &NodeContext,
    expect: u64,
    mode: WaitMode,
    rt: bool,
    ready: mpsc::Sender<()>,
) -> pipeline::Result<Received> {
    if rt {
        rt::make_current_thread_rt(Some(70), RT_IO_CPU).map_err(|e| rt_node_error(ctx, e))?;
    }
    let commands =
        ctx.subscriber_with::<RobotCommand>(mode, ctx.bus().config().subscriber_buffer)?;
    let _ = ready.send(());
    let clock = ctx.clock().clone();
    let mut latency = LatencyStats::with_capacity(expect as usize);
    let mut arrived = vec![u64::MAX; expect as usize];
    let mut last = 0;
    ctx.wait_loop(&[&commands], Duration::from_secs(3), |wake| {
        if wake == Wake::Idle {
            return Ok(ControlFlow::Break(()));
        }
        while let Some(c) = commands.receive()? {
            let dt = clock.now_ns().saturating_sub(c.header.capture_time_ns);
            latency.record(dt);
            if let Some(v) = arrived.get_mut(c.header.sequence as usize) {
                *v = dt;
            }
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
        arrived,
        missing: s.missing,
        received: s.received,
    })
}

struct ModeResult {
    summary: LatencySummary,
    /// Command sent → received, per frame.
    outbound: Option<LatencySummary>,
    lost: u64,
    stages: StageTimes,
}

/// Whether the command receiver spins too in spin mode (`FRAME_LATENCY_SPIN_RECEIVER=1`).
/// Off by default: with the frame thread spinning, a second spinner leaves the 2-core machine
/// no core for the publisher process, and the tail measures the scheduler, not the frame.
fn spin_receiver() -> bool {
    std::env::var("FRAME_LATENCY_SPIN_RECEIVER").is_ok_and(|v| v == "1")
}

fn run_mode(mode: WaitMode, frames: u64, rate_hz: u64, rt: bool) -> Result<ModeResult> {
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
    let receiver = sup.spawn_thread("command", move |ctx| {
        command_node(ctx, frames, rx_mode, rt, tx)
    })?;
    let frame = sup.spawn_thread("frame", move |ctx| {
        frame_node(ctx, stages, frames, rt, ready_tx)
    })?;
    for _ in 0..2 {
        ready_rx
            .recv_timeout(Duration::from_secs(10))
            .context("a harness thread did not come up")?;
    }
    let exe = std::env::current_exe().context("locating the bench executable")?;
    let mut cmd = Command::new(exe);
    cmd.env(ENV_RATE, rate_hz.to_string())
        .env(ENV_FRAMES, frames.to_string())
        .env(ENV_RT, if rt { "1" } else { "0" });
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
    let mut outbound = LatencyStats::with_capacity(frames as usize);
    for (sent, arrived) in stages.sent.iter().zip(&rx.arrived) {
        if *sent != u64::MAX && *arrived != u64::MAX {
            outbound.record(arrived.saturating_sub(*sent));
        }
    }
    Ok(ModeResult {
        summary,
        outbound: outbound.summary(),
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
    let rt = rt_requested();
    if rt {
        rt::lock_memory().context("--rt")?;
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
        "scheduling: {}",
        if rt {
            "REAL-TIME (--rt): mlockall in both processes; frame thread SCHED_FIFO 80 on CPU 1 \
             (spin mode: pinned only); \
             publisher process and command thread SCHED_FIFO 70 on CPU 0"
        } else {
            "default (SCHED_OTHER, no pinning, no memory locking; --rt for the tuned setup)"
        }
    );
    println!(
        "{:<6} {:>8} {:>10} {:>10} {:>10} {:>10} {:>9} {:>6} | {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>7}",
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
        "allocs",
    );
    let poll_idle = poll_idle_requested();
    if poll_idle {
        println!(
            "idle polling (--poll-idle): in event mode a SCHED_IDLE spinner on every CPU, so no \
             vCPU halts between frames (the user-space form of idle=poll); not in spin mode, \
             whose spinning frame thread keeps its CPU busy anyway and would only lose time \
             slices to a poller on the same CPU"
        );
    }
    let mut failed = Vec::new();
    for mode in modes()? {
        let name = format!("{mode:?}").to_lowercase();
        let pollers = if poll_idle && mode == WaitMode::Event {
            Some(IdlePollers::start()?)
        } else {
            None
        };
        let steal0 = steal_ticks();
        let wall = pipeline::WallClock::new();
        use pipeline::Clock as _;
        let started = wall.now_ns();
        let result = run_mode(mode, frames, rate, rt);
        if let Some(p) = pollers {
            p.finish()?;
        }
        let steal_note = match (steal0, steal_ticks()) {
            (Some(a), Some(b)) => {
                // USER_HZ is 100 on every Linux configuration that matters here.
                let stolen_ms = b.saturating_sub(a) * 10;
                let wall_ms = (wall.now_ns().saturating_sub(started) / 1_000_000).max(1);
                let cpus = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
                Some(format!(
                    "{name}: steal time {stolen_ms} ms over {wall_ms} ms × {cpus} CPUs \
                     ({:.2} %): the hypervisor ran something else while this VM was runnable",
                    100.0 * stolen_ms as f64 / (wall_ms * cpus) as f64
                ))
            }
            _ => None,
        };
        match result {
            Ok(r) => {
                let s = r.summary;
                let n = r.stages.frames.max(1) as f64;
                let mean = |ns: u64| ns as f64 / n / 1e3;
                println!(
                    "{:<6} {:>8} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>8.3}% {:>6} | {:>7.2}µs \
                     {:>7.2}µs {:>7.2}µs {:>7.2}µs {:>7.1}µs {:>8} {:>7}",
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
                    r.stages.allocs,
                );
                let q = |s: Option<LatencySummary>| {
                    s.map_or("-".to_string(), |s| {
                        format!(
                            "{:.1} / {:.1} / {:.1}",
                            s.p50_ns as f64 / 1e3,
                            s.p99_ns as f64 / 1e3,
                            s.p999_ns as f64 / 1e3
                        )
                    })
                };
                println!(
                    "{name}: where the time goes, p50 / p99 / p99.9 µs: capture → frame thread {} | \
                     stage {} | command sent → received {}",
                    q(r.stages.inbound),
                    q(r.stages.stage),
                    q(r.outbound)
                );
                if r.stages.loop_allocs != r.stages.allocs {
                    println!(
                        "{name}: the frame thread's wait loop allocated {} time(s) in all \
                         (setup of the wait included)",
                        r.stages.loop_allocs
                    );
                }
                if r.stages.bad > 0 {
                    println!("{name}: {} frame(s) could not be retargeted", r.stages.bad);
                }
            }
            Err(e) => {
                eprintln!("{name}: {e:#}");
                failed.push(name);
            }
        }
        if let Some(note) = steal_note {
            println!("{note}");
        }
    }
    println!(
        "per-stage columns: mean time inside the frame thread (stage = receive → command sent; its p99 too); \
         allocs = heap allocations by the frame thread while handling frames"
    );
    if failed.is_empty() {
        Ok(())
    } else {
        bail!("failed: {}", failed.join(", "))
    }
}
