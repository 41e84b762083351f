//! Publish-subscribe through real iceoryx2 shared memory, across threads.

mod common;

use std::ops::ControlFlow;
use std::time::Duration;

use common::{TestBus, frame};
use pipeline::{BusConfig, Event, EventKind, Header, MocapFrame, Supervisor, WaitMode, Wake, Wire};

fn round_trip(mode: WaitMode) {
    let bus = TestBus::mode("rt", mode);
    let sup = Supervisor::new(bus.0.clone());
    const N: u64 = 300;
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let sub = sup
        .spawn_thread("sub", move |ctx| {
            let s = ctx.subscriber::<MocapFrame>()?;
            ready_tx.send(()).ok();
            let mut got = Vec::new();
            ctx.wait_loop(&[&s], Duration::from_secs(5), |wake| {
                if wake == Wake::Idle {
                    return Err(pipeline::Error::Timeout {
                        what: "frames".into(),
                        waited: Duration::from_secs(5),
                    });
                }
                s.drain(|m| got.push(m))?;
                Ok(if got.len() as u64 >= N {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                })
            })?;
            Ok((got, s.total_stats()))
        })
        .unwrap();
    ready_rx.recv_timeout(Duration::from_secs(10)).unwrap();
    let publisher = sup
        .spawn_thread("pub", |ctx| {
            let p = ctx.publisher::<MocapFrame>()?;
            for seq in 0..N {
                p.send(&frame(9, seq))?;
                if seq % 32 == 0 {
                    std::thread::sleep(Duration::from_micros(200));
                }
            }
            Ok(())
        })
        .unwrap();
    publisher.stop(Duration::from_secs(10)).unwrap();
    let (got, stats) = sub.stop(Duration::from_secs(10)).unwrap().unwrap();
    assert_eq!(got.len() as u64, N);
    for (seq, m) in got.iter().enumerate() {
        assert_eq!(m.to_bytes(), frame(9, seq as u64).to_bytes(), "frame {seq}");
    }
    assert_eq!((stats.received, stats.missing, stats.gaps), (N, 0, 0));
}

#[test]
fn frames_cross_threads_bit_exact_in_event_mode() {
    round_trip(WaitMode::Event);
}

#[test]
fn frames_cross_threads_bit_exact_in_spin_mode() {
    round_trip(WaitMode::Spin);
}

#[test]
fn a_full_queue_loses_its_oldest_and_later_gaps_are_counted() {
    let bus = TestBus::new("gap");
    let node = bus.node("n").unwrap();
    let sub = node.subscriber_with::<Event>(WaitMode::Event, 4).unwrap();
    let publisher = node.publisher::<Event>().unwrap();
    for seq in 0..10 {
        publisher
            .send(&Event::new(
                Header::new(2, seq, seq),
                EventKind::SegmentStart,
            ))
            .unwrap();
    }
    let mut seqs = Vec::new();
    sub.drain(|e| seqs.push(e.header.sequence)).unwrap();
    // Overwrite-oldest kept the newest four; the loss before the first one received shows
    // as `first_sequence`, a loss after it as a gap.
    assert_eq!(seqs, vec![6, 7, 8, 9]);
    let s = sub.total_stats();
    assert_eq!(
        (s.received, s.missing, s.gaps, s.first_sequence),
        (4, 0, 0, 6)
    );
    publisher
        .send(&Event::new(Header::new(2, 12, 12), EventKind::SegmentEnd))
        .unwrap();
    sub.drain(|_| {}).unwrap();
    let s = sub.total_stats();
    assert_eq!((s.received, s.missing, s.gaps), (5, 2, 1));
}

#[test]
fn the_first_overwritten_frames_after_a_subscriber_falls_behind_are_reported() {
    let bus = TestBus::new("behind");
    let node = bus.node("n").unwrap();
    let sub = node
        .subscriber_with::<MocapFrame>(WaitMode::Spin, 8)
        .unwrap();
    let publisher = node.publisher::<MocapFrame>().unwrap();
    publisher.send(&frame(1, 0)).unwrap();
    assert!(sub.receive().unwrap().is_some());
    for seq in 1..=20 {
        publisher.send(&frame(1, seq)).unwrap();
    }
    sub.drain(|_| {}).unwrap();
    let s = sub.total_stats();
    assert_eq!((s.received, s.missing, s.last_sequence), (9, 12, 20));
}

#[test]
fn buses_with_different_prefixes_do_not_see_each_other() {
    let a = TestBus::new("isoA");
    let b = TestBus::new("isoB");
    let na = a.node("same-name").unwrap();
    let nb = b.node("same-name").unwrap();
    let sub_b = nb.subscriber::<MocapFrame>().unwrap();
    let pub_a = na.publisher::<MocapFrame>().unwrap();
    assert_eq!(pub_a.send(&frame(1, 0)).unwrap(), 0);
    assert_eq!(sub_b.receive().unwrap(), None);
    assert_eq!(a.nodes().unwrap().len(), 1);
}

#[test]
fn a_waiting_node_stops_promptly_when_asked() {
    let bus = TestBus::new("stop");
    let sup = Supervisor::new(bus.0.clone());
    let h = sup
        .spawn_thread("waiter", |ctx| {
            let s = ctx.subscriber::<Event>()?;
            let mut wakes = 0;
            ctx.wait_loop(&[&s], Duration::from_secs(3600), |_| {
                wakes += 1;
                Ok(ControlFlow::Continue(()))
            })?;
            Ok(wakes)
        })
        .unwrap();
    std::thread::sleep(Duration::from_millis(50));
    // Stop is seen within one 20 ms poll: no data ever arrived, so no wake either.
    assert_eq!(h.stop(Duration::from_secs(5)).unwrap(), Some(0));
}

#[test]
fn a_failing_node_reports_its_error_by_name() {
    let bus = TestBus::new("fail");
    let sup = Supervisor::new(bus.0.clone());
    let h = sup
        .spawn_thread("bad", |ctx| -> pipeline::Result<()> {
            ctx.subscriber_with::<Event>(WaitMode::Event, 1_000_000)?;
            Ok(())
        })
        .unwrap();
    let err = h.stop(Duration::from_secs(5)).unwrap_err().to_string();
    assert!(err.contains("\"bad\"") && err.contains("buffer"), "{err}");
}

#[test]
fn an_invalid_prefix_is_a_typed_error() {
    assert!(matches!(
        pipeline::Bus::new(BusConfig::new("no/slashes")),
        Err(pipeline::Error::InvalidPrefix { .. })
    ));
}
