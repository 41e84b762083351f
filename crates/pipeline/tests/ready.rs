//! The readiness handshake: a source started once its consumers said "ready" loses nothing,
//! and a node that never signals stays pending.
//!
//! Regression: the control service first took the data services' limit of 4 publishers, so
//! the fifth node of a run could not say ready.

mod common;

use std::ops::ControlFlow;
use std::time::Duration;

use common::{TestBus, frame};
use pipeline::{MocapFrame, NodeStatus, Supervisor, Wake};

#[test]
fn a_source_started_after_every_ready_signal_reaches_every_subscriber_from_its_first_frame() {
    let bus = TestBus::new("ready");
    let sup = Supervisor::new(bus.0.clone());
    // Subscribed before any node starts: no signal can be missed.
    let mut watch = bus.ready_watch().unwrap();
    const N: u64 = 50;
    let consumer = |name: &'static str| {
        sup.spawn_thread(name, move |ctx| {
            let s = ctx.subscriber::<MocapFrame>()?;
            let ready = ctx.ready_port()?;
            ready.signal()?;
            let mut got = Vec::new();
            ctx.wait_loop(&[&s], Duration::from_secs(10), |wake| {
                if wake == Wake::Idle {
                    return Ok(ControlFlow::Break(()));
                }
                s.drain(|m| got.push(m.header.sequence))?;
                Ok(if got.len() as u64 >= N {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                })
            })?;
            Ok(got)
        })
        .unwrap()
    };
    // More nodes than a data service has publishers (4): every node of a run signals.
    let names = [
        "consumer-a",
        "consumer-b",
        "consumer-c",
        "consumer-d",
        "consumer-e",
    ];
    let handles: Vec<_> = names.iter().map(|n| consumer(n)).collect();
    let mut waited = 0;
    while !watch.pending(&names).unwrap().is_empty() {
        watch.wait(Duration::from_millis(20)).unwrap();
        waited += 1;
        assert!(waited < 1000, "consumers never signalled ready");
    }
    assert!(!watch.is_ready("never-started").unwrap());
    let source = sup
        .spawn_thread("source", |ctx| {
            let p = ctx.publisher::<MocapFrame>()?;
            for seq in 0..N {
                p.send(&frame(1, seq))?;
            }
            // Samples a subscriber has not connected to yet go with their publisher's data
            // segment (iceoryx2 drops them with it): like a real source, it stays until told.
            while !ctx.stop_requested() {
                std::thread::sleep(Duration::from_millis(2));
            }
            Ok(())
        })
        .unwrap();
    // Every consumer stops by itself once it has N frames (or idles out after 10 s): asking
    // it to stop earlier would cut off what it had not drained yet.
    let mut handles = handles;
    let mut polls = 0;
    while handles
        .iter_mut()
        .any(|h| h.status().unwrap() == NodeStatus::Running)
    {
        std::thread::sleep(Duration::from_millis(5));
        polls += 1;
        assert!(polls < 4000, "consumers neither finished nor idled out");
    }
    source.stop(Duration::from_secs(10)).unwrap();
    for h in handles {
        let got = h.stop(Duration::from_secs(20)).unwrap().unwrap();
        assert_eq!(
            got,
            (0..N).collect::<Vec<_>>(),
            "the first frames were lost"
        );
    }
    drop(watch);
}
