//! The §II-A segmenter on synthetic motion with known start and stop frames.

mod common;

use common::Noise;
use imitation::{
    DiscardReason, Error, Segment, SegmentEvent, SegmentationMode, Segmenter, SegmenterConfig,
    Trigger,
};

const NS: u64 = common::FRAME_NS;

fn auto() -> SegmenterConfig {
    SegmenterConfig::builder()
        .mode(SegmentationMode::Automatic)
        .build()
        .expect("valid settings")
}

/// Frame `t` of a stream at rest on [0.1 … 0.9], plus a constant-velocity motion of DOF 1 and
/// 4 over `moves` (inclusive ranges): 0.02 rad per frame, then held.
fn stream(t: u64, moves: &[(u64, u64)], noise: &mut Noise) -> [f64; 9] {
    let mut offset = 0.0;
    for &(a, b) in moves {
        if t >= a {
            offset += 0.02 * ((t.min(b) - a + 1) as f64);
        }
    }
    let mut q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9];
    q[1] += offset;
    q[4] -= 0.5 * offset;
    for v in &mut q {
        *v += 0.003 * noise.next(); // ~0.2° of mocap noise: variance 3e-6 rad²
    }
    q
}

fn run(seg: &mut Segmenter, frames: u64, moves: &[(u64, u64)]) -> Vec<(u64, SegmentEvent)> {
    let mut noise = Noise::new(11);
    let mut events = Vec::new();
    for t in 0..frames {
        let q = stream(t, moves, &mut noise);
        if let Some(e) = seg.push(t * NS, &q).expect("finite frame") {
            events.push((t, e));
        }
    }
    events
}

fn ended(events: &[(u64, SegmentEvent)]) -> Vec<&Segment> {
    events
        .iter()
        .filter_map(|(_, e)| match e {
            SegmentEvent::Ended(s) => Some(s),
            _ => None,
        })
        .collect()
}

#[test]
fn automatic_mode_finds_known_starts_and_stops() {
    let mut seg = Segmenter::new(auto());
    let moves = [(100, 159), (300, 379)];
    let events = run(&mut seg, 500, &moves);
    let segments = ended(&events);
    assert_eq!(segments.len(), 2, "{events:?}");
    for (s, &(a, b)) in segments.iter().zip(&moves) {
        // Within a few frames of the truth at either end (detection delay minus the margin).
        assert!(
            s.start_frame.abs_diff(a) <= 3,
            "start {} vs {a}",
            s.start_frame
        );
        assert!(s.end_frame.abs_diff(b) <= 3, "end {} vs {b}", s.end_frame);
        assert_eq!(s.len() as u64, s.end_frame - s.start_frame + 1);
        assert_eq!(s.start_ns, s.start_frame * NS);
        assert_eq!(s.end_ns, s.end_frame * NS);
        assert_eq!(
            (s.started_by, s.ended_by),
            (Trigger::Automatic, Trigger::Automatic)
        );
    }
    // The segment holds exactly the frames of those indices.
    let mut noise = Noise::new(11);
    let all: Vec<[f64; 9]> = (0..500).map(|t| stream(t, &moves, &mut noise)).collect();
    let s = segments[0];
    let expected: Vec<f64> = all[s.start_frame as usize..=s.end_frame as usize]
        .iter()
        .flatten()
        .copied()
        .collect();
    assert_eq!(s.frames(), &expected[..]);
    // Started events precede their Ended and name the same first frame.
    let starts: Vec<u64> = events
        .iter()
        .filter_map(|(_, e)| match e {
            SegmentEvent::Started { frame, .. } => Some(*frame),
            _ => None,
        })
        .collect();
    assert_eq!(
        starts,
        vec![segments[0].start_frame, segments[1].start_frame]
    );
}

#[test]
fn manual_mode_cuts_exactly_at_the_keys() {
    let mut seg = Segmenter::new(SegmenterConfig::default());
    let mut noise = Noise::new(5);
    let mut got = None;
    let mut frames = Vec::new();
    for t in 0..150u64 {
        if t == 50 {
            let e = seg.start(t * NS).expect("opens");
            assert_eq!(
                e,
                SegmentEvent::Started {
                    frame: 50,
                    capture_ns: 50 * NS,
                    trigger: Trigger::Manual
                }
            );
            assert!(seg.start(t * NS).is_none(), "a second start key is ignored");
        }
        // Motion in manual mode never triggers anything by itself.
        let q = stream(t, &[(20, 140)], &mut noise);
        if (50..100).contains(&t) {
            frames.extend_from_slice(&q);
        }
        assert!(seg.push(t * NS, &q).unwrap().is_none());
        if t == 99 {
            got = seg.stop();
        }
    }
    let Some(SegmentEvent::Ended(s)) = got else {
        panic!("expected a segment, got {got:?}");
    };
    assert_eq!((s.start_frame, s.end_frame, s.len()), (50, 99, 50));
    assert_eq!((s.start_ns, s.end_ns), (50 * NS, 99 * NS));
    assert_eq!(s.frames(), &frames[..]);
    assert!(seg.stop().is_none(), "stop with nothing open is ignored");
    // Start and stop pressed together: too short, discarded.
    seg.start(0);
    seg.push(0, &[0.0; 9]).unwrap();
    assert_eq!(
        seg.stop(),
        Some(SegmentEvent::Discarded {
            start_frame: 150,
            n_frames: 1,
            reason: DiscardReason::TooShort { min: 12 }
        })
    );
}

#[test]
fn a_glitch_is_discarded_and_slow_drift_never_starts_a_segment() {
    let mut seg = Segmenter::new(auto());
    let mut noise = Noise::new(2);
    let mut events = Vec::new();
    for t in 0..400u64 {
        let mut q = stream(t, &[], &mut noise);
        if t == 100 {
            q[3] += 0.3; // one bad marker frame
        }
        if t >= 200 {
            q[6] += 0.0025 * (t - 200) as f64; // variance 11.9·v² ≈ 7e-5: still
        }
        if let Some(e) = seg.push(t * NS, &q).unwrap() {
            events.push(e);
        }
    }
    assert!(matches!(events[0], SegmentEvent::Started { .. }));
    assert!(
        matches!(
            events[1],
            SegmentEvent::Discarded {
                reason: DiscardReason::TooShort { .. },
                ..
            }
        ),
        "{events:?}"
    );
    assert_eq!(events.len(), 2, "{events:?}");
}

#[test]
fn hysteresis_keeps_a_slowing_motion_in_one_segment() {
    let mut seg = Segmenter::new(auto());
    let mut noise = Noise::new(9);
    let mut events = Vec::new();
    for t in 0..400u64 {
        let mut q = stream(t, &[(100, 129)], &mut noise);
        // After the fast part, a slow continuation with a variance between the thresholds
        // (11.9·v² ≈ 2e-4 for v = 0.0041 rad/frame): neither moving enough to start nor still
        // enough to end.
        if (130..200).contains(&t) {
            q[1] += 0.0041 * (t - 129) as f64;
        } else if t >= 200 {
            q[1] += 0.0041 * 70.0;
        }
        if let Some(e) = seg.push(t * NS, &q).unwrap() {
            events.push(e);
        }
    }
    let segments: Vec<&Segment> = events
        .iter()
        .filter_map(|e| match e {
            SegmentEvent::Ended(s) => Some(s),
            _ => None,
        })
        .collect();
    assert_eq!(segments.len(), 1, "{events:?}");
    assert!(segments[0].start_frame.abs_diff(100) <= 3);
    // A slow motion's windows fall below `threshold_off` while they still hold a few moving
    // frames, so its estimated stop comes a little early (here by 4 of W = 12 frames).
    assert!(
        segments[0].end_frame.abs_diff(199) <= 6,
        "{:?}",
        segments[0].end_frame
    );
}

#[test]
fn too_long_segments_are_discarded_and_need_stillness_to_restart() {
    let cfg = SegmenterConfig::builder()
        .mode(SegmentationMode::Automatic)
        .max_segment_frames(100)
        .build()
        .unwrap();
    let mut seg = Segmenter::new(cfg);
    let events = run(&mut seg, 700, &[(50, 399), (500, 559)]);
    let kinds: Vec<&str> = events
        .iter()
        .map(|(_, e)| match e {
            SegmentEvent::Started { .. } => "start",
            SegmentEvent::Ended(_) => "end",
            SegmentEvent::Discarded { .. } => "discard",
        })
        .collect();
    assert_eq!(kinds, ["start", "discard", "start", "end"], "{events:?}");
    let SegmentEvent::Discarded {
        n_frames, reason, ..
    } = &events[1].1
    else {
        unreachable!()
    };
    assert_eq!(
        (*n_frames, *reason),
        (101, DiscardReason::TooLong { max: 100 })
    );
}

#[test]
fn keys_override_the_detector_in_automatic_mode() {
    let mut seg = Segmenter::new(auto());
    let mut noise = Noise::new(4);
    let moves = [(100, 159)];
    let mut events = Vec::new();
    for t in 0..300u64 {
        if t == 80 {
            events.push(seg.start(t * NS).expect("opens"));
        }
        if let Some(e) = seg.push(t * NS, &stream(t, &moves, &mut noise)).unwrap() {
            events.push(e);
        }
    }
    let SegmentEvent::Ended(s) = &events[1] else {
        panic!("{events:?}")
    };
    assert_eq!(
        (s.start_frame, s.started_by, s.ended_by),
        (80, Trigger::Manual, Trigger::Automatic)
    );
    assert!(s.end_frame.abs_diff(159) <= 3);
    // A stop key in mid-motion: the detector waits for stillness before the next start.
    let mut seg = Segmenter::new(auto());
    let mut noise = Noise::new(4);
    let mut events = Vec::new();
    for t in 0..300u64 {
        if t == 120 {
            events.push(seg.stop().expect("closes"));
        }
        if let Some(e) = seg.push(t * NS, &stream(t, &moves, &mut noise)).unwrap() {
            events.push(e);
        }
    }
    assert_eq!(events.len(), 2, "{events:?}");
    assert!(
        matches!(events[1], SegmentEvent::Ended(ref s) if s.ended_by == Trigger::Manual && s.end_frame == 119)
    );
}

#[test]
fn windowed_variances_do_not_drift_over_a_long_session() {
    let mut seg = Segmenter::new(auto());
    let w = seg.config().window();
    let mut noise = Noise::new(1);
    let mut history: Vec<[f64; 9]> = Vec::new();
    // A million frames far from zero (the worst case for running sums): 1000 rad offsets.
    for t in 0..1_000_000u64 {
        let mut q = [0.0; 9];
        for (k, v) in q.iter_mut().enumerate() {
            *v = 1000.0
                + k as f64
                + 0.3 * ((t as f64) * 0.01 * (k + 1) as f64).sin()
                + 0.01 * noise.next();
        }
        seg.push(t * NS, &q).unwrap();
        history.push(q);
        if history.len() > w {
            history.remove(0);
        }
        if t % 9_973 == 9_972 || t == 999_999 {
            for k in 0..9 {
                let mean = history.iter().map(|f| f[k]).sum::<f64>() / w as f64;
                let var = history.iter().map(|f| (f[k] - mean).powi(2)).sum::<f64>() / w as f64;
                let got = seg.variances()[k];
                assert!(
                    (got - var).abs() <= 1e-9 * var.max(1e-12) + 1e-12,
                    "frame {t}, dof {k}: {got} vs {var}"
                );
            }
        }
    }
}

#[test]
fn bad_frames_are_refused_and_change_nothing() {
    let mut seg = Segmenter::new(auto());
    let mut noise = Noise::new(8);
    for t in 0..50 {
        seg.push(t * NS, &stream(t, &[], &mut noise)).unwrap();
    }
    let before = seg.clone();
    let mut q = stream(50, &[], &mut noise);
    q[7] = f64::NAN;
    assert!(matches!(
        seg.push(50 * NS, &q),
        Err(Error::NonFinite { index: 7, .. })
    ));
    q[7] = f64::NEG_INFINITY;
    assert!(seg.push(50 * NS, &q).is_err());
    assert!(matches!(
        seg.push(50 * NS, &[0.0; 3]),
        Err(Error::DimensionMismatch {
            expected: 9,
            got: 3,
            ..
        })
    ));
    assert_eq!(seg, before);
}

#[test]
fn settings_are_checked_once() {
    let field = |r: imitation::Result<SegmenterConfig>| match r {
        Err(Error::InvalidConfig { field, .. }) => field,
        other => panic!("expected InvalidConfig, got {other:?}"),
    };
    let b = SegmenterConfig::builder;
    assert_eq!(field(b().dim(0).build()), "segmenter.dim");
    assert_eq!(field(b().window(1).build()), "segmenter.window");
    assert_eq!(
        field(b().threshold_on(0.0).build()),
        "segmenter.threshold_on"
    );
    assert_eq!(
        field(b().threshold_on(f64::NAN).build()),
        "segmenter.threshold_on"
    );
    assert_eq!(
        field(b().threshold_off(1.0).build()),
        "segmenter.threshold_off"
    );
    assert_eq!(
        field(b().min_moving_frames(0).build()),
        "segmenter.min_moving_frames"
    );
    assert_eq!(
        field(b().min_still_frames(0).build()),
        "segmenter.min_still_frames"
    );
    assert_eq!(field(b().margin(11).build()), "segmenter.margin");
    assert_eq!(
        field(b().min_segment_frames(1).build()),
        "segmenter.min_segment_frames"
    );
    assert_eq!(
        field(b().max_segment_frames(5).build()),
        "segmenter.max_segment_frames"
    );
    assert_eq!(b().build().unwrap(), SegmenterConfig::default());
}
