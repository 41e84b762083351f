//! Nodes as separate OS processes: a round trip, and `kill -9` → detection → automatic cleanup
//! → a restart that works with no manual step.

mod common;

use std::process::Command;
use std::time::Duration;

use common::TestBus;
use pipeline::{Liveness, MocapFrame, NodeStatus, Subscriber, Supervisor, WaitMode};

const NODE_BIN: &str = env!("CARGO_BIN_EXE_pipeline-node");

/// One process test at a time: a child spawned by one test must not inherit the file
/// descriptors of another test's nodes while they are being created.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

fn publisher_command(rate_hz: u32, count: u64, source_id: u32) -> Command {
    let mut c = Command::new(NODE_BIN);
    c.env("PIPELINE_RATE_HZ", rate_hz.to_string())
        .env("PIPELINE_COUNT", count.to_string())
        .env("PIPELINE_SOURCE_ID", source_id.to_string());
    c
}

/// Receives until `n` frames arrived or `timeout` passed (polling: the test thread owns the
/// subscriber and must also watch the child).
fn receive_n(sub: &Subscriber<MocapFrame>, n: usize, timeout: Duration) -> Vec<MocapFrame> {
    let mut got = Vec::new();
    let step = Duration::from_millis(2);
    let mut waited = Duration::ZERO;
    while got.len() < n && waited < timeout {
        sub.drain(|m| got.push(m)).unwrap();
        std::thread::sleep(step);
        waited += step;
    }
    got
}

#[test]
fn frames_cross_two_processes() {
    let _serial = serial();
    let bus = TestBus::new("proc");
    let sup = Supervisor::new(bus.0.clone());
    let node = bus.node("parent").unwrap();
    let sub = node
        .subscriber_with::<MocapFrame>(WaitMode::Spin, 512)
        .unwrap();
    let mut child = sup
        .spawn_process("mocap-publisher", publisher_command(2000, 200, 4))
        .unwrap();
    let got = receive_n(&sub, 200, Duration::from_secs(20));
    assert_eq!(got.len(), 200);
    assert!(
        got.iter()
            .enumerate()
            .all(|(i, f)| f.header.sequence == i as u64)
    );
    assert!(got.iter().all(|f| f.header.source_id == 4));
    let s = sub.total_stats();
    assert_eq!((s.missing, s.gaps), (0, 0));
    // The child finishes by itself after its 200 frames.
    for _ in 0..500 {
        if child.status().unwrap() != NodeStatus::Running {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(child.status().unwrap(), NodeStatus::Finished);
}

#[test]
fn a_killed_node_is_detected_cleaned_and_restarted_without_manual_steps() {
    let _serial = serial();
    let bus = TestBus::new("kill");
    let sup = Supervisor::new(bus.0.clone());
    let node = bus.node("parent").unwrap();
    let sub = node
        .subscriber_with::<MocapFrame>(WaitMode::Spin, 512)
        .unwrap();

    let mut child = sup
        .spawn_process("mocap-publisher", publisher_command(1000, 0, 7))
        .unwrap();
    let pid = child.pid().map(|p| p as i32);
    assert!(receive_n(&sub, 20, Duration::from_secs(20)).len() >= 20);

    // kill -9 mid-run: no chance to clean up.
    child.kill().unwrap();
    let status = child.status().unwrap();
    assert!(
        matches!(&status, NodeStatus::Killed(s) if s.contains("SIGKILL")),
        "{status:?}"
    );

    // The parent sees the node as dead, with its pid.
    let dead: Vec<_> = bus
        .nodes()
        .unwrap()
        .into_iter()
        .filter(|n| n.liveness == Liveness::Dead)
        .collect();
    assert_eq!(dead.len(), 1, "{dead:?}");
    assert_eq!(
        (dead[0].name.as_str(), dead[0].pid),
        ("mocap-publisher", pid)
    );

    // Its stale shared memory is removed, and reported.
    let report = bus.cleanup_dead_nodes().unwrap();
    assert_eq!(report.removed.len(), 1, "{report}");
    assert!(report.failed.is_empty(), "{report}");
    assert!(
        bus.nodes()
            .unwrap()
            .iter()
            .all(|n| n.liveness != Liveness::Dead)
    );

    // A restarted child publishes to the same, still-running subscriber.
    let restarted = sup
        .spawn_process("mocap-publisher", publisher_command(1000, 0, 7))
        .unwrap();
    let after = receive_n(&sub, 20, Duration::from_secs(20));
    assert!(
        after.len() >= 20,
        "only {} frames after restart",
        after.len()
    );
    let s = sub.total_stats();
    assert!(s.restarts >= 1, "restart from sequence 0 not seen: {s:?}");
    // A graceful stop (stdin closed) ends it cleanly.
    restarted.stop(Duration::from_secs(10)).unwrap();
    sup.wait_for_node("mocap-publisher", false, Duration::from_secs(5))
        .unwrap();
}

#[test]
fn a_new_bus_cleans_what_a_killed_process_left_behind() {
    let _serial = serial();
    let bus = TestBus::new("stale");
    let sup = Supervisor::new(bus.0.clone());
    let parent = bus.node("parent").unwrap();
    let sub = parent
        .subscriber_with::<MocapFrame>(WaitMode::Spin, 64)
        .unwrap();
    let mut child = sup
        .spawn_process("mocap-publisher", publisher_command(500, 0, 1))
        .unwrap();
    // Kill it mid-run, once frames flow (a process killed inside iceoryx2's own node
    // creation can leave an entry iceoryx2 cannot remove; see README "Known limits").
    assert!(!receive_n(&sub, 3, Duration::from_secs(20)).is_empty());
    drop((sub, parent));
    child.kill().unwrap();
    // Starting the pipeline again on the same prefix needs no manual cleanup.
    let again = pipeline::Bus::new(bus.config().clone()).unwrap();
    assert_eq!(
        again.startup_cleanup().removed.len(),
        1,
        "{}",
        again.startup_cleanup()
    );
    assert!(again.nodes().unwrap().is_empty());
}
