//! Properties: the segmenter and the learner never panic, whatever the input; NaN and ±∞
//! are refused with a typed error and never reach a model.

use imitation::{
    Config, Error, Event, Input, Learner, Mode, RobotObservation, SegmentEvent, SegmentationMode,
    Segmenter, SegmenterConfig, TeacherFrame,
};
use proptest::prelude::*;

/// Mostly ordinary joint values, sometimes huge, sometimes not finite.
fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -3.0f64..3.0,
        1 => prop::num::f64::ANY,
        1 => Just(f64::NAN),
    ]
}

fn frame() -> impl Strategy<Value = [f64; 9]> {
    prop::array::uniform9(value())
}

#[derive(Clone, Debug)]
enum Op {
    Frame([f64; 9]),
    /// A run of identical frames (stillness), so the detector ends segments too.
    Hold([f64; 9], u8),
    Start,
    Stop,
    ResetWindow,
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        10 => frame().prop_map(Op::Frame),
        2 => (prop::array::uniform9(-1.0f64..1.0), 1u8..40).prop_map(|(f, n)| Op::Hold(f, n)),
        1 => Just(Op::Start),
        1 => Just(Op::Stop),
        1 => Just(Op::ResetWindow),
    ]
}

fn segmenter_config() -> impl Strategy<Value = SegmenterConfig> {
    (
        2usize..20,
        1e-6f64..1e-1,
        0.1f64..1.0,
        1usize..4,
        1usize..8,
        2usize..10,
        any::<bool>(),
    )
        .prop_filter_map("valid", |(w, on, off_ratio, mv, still, min_seg, auto)| {
            SegmenterConfig::builder()
                .mode(if auto {
                    SegmentationMode::Automatic
                } else {
                    SegmentationMode::Manual
                })
                .window(w)
                .threshold_on(on)
                .threshold_off(on * off_ratio)
                .min_moving_frames(mv.min(w))
                .min_still_frames(still)
                .margin(0)
                .min_segment_frames(min_seg)
                .max_segment_frames(min_seg + 50)
                .build()
                .ok()
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn segmenter_never_panics_and_refuses_non_finite_frames(
        cfg in segmenter_config(),
        ops in prop::collection::vec(op(), 0..300),
    ) {
        let mut seg = Segmenter::new(cfg);
        let mut open: Option<u64> = None;
        // The first frame after the last closed segment.
        let mut next_free: Option<u64> = None;
        let mut t = 0u64;
        let mut check = |e: Option<SegmentEvent>, open: &mut Option<u64>| -> Result<(), TestCaseError> {
            match e {
                None => {}
                Some(SegmentEvent::Started { frame, .. }) => {
                    prop_assert!(open.is_none(), "started twice");
                    if let Some(next) = next_free {
                        prop_assert!(frame >= next, "segments overlap");
                    }
                    *open = Some(frame);
                }
                Some(SegmentEvent::Ended(s)) => {
                    prop_assert_eq!(Some(s.start_frame), *open);
                    prop_assert!(s.end_frame >= s.start_frame);
                    prop_assert_eq!(s.len() as u64, s.end_frame - s.start_frame + 1);
                    prop_assert!(s.len() >= cfg.min_segment_frames());
                    prop_assert!(s.len() <= cfg.max_segment_frames());
                    prop_assert_eq!(s.frames().len(), s.len() * 9);
                    prop_assert!(s.frames().iter().all(|v| v.is_finite()));
                    next_free = Some(s.end_frame + 1);
                    prop_assert!(s.into_sequence().is_ok());
                    *open = None;
                }
                Some(SegmentEvent::Discarded { start_frame, n_frames, .. }) => {
                    prop_assert_eq!(Some(start_frame), *open);
                    next_free = Some(start_frame + n_frames as u64);
                    *open = None;
                }
            }
            Ok(())
        };
        for op in ops {
            match op {
                Op::Frame(f) | Op::Hold(f, 1) => {
                    t += 1;
                    let before = seg.clone();
                    match seg.push(t, &f) {
                        Ok(e) => check(e, &mut open)?,
                        Err(Error::NonFinite { index, .. }) => {
                            prop_assert!(!f[index].is_finite());
                            prop_assert_eq!(&seg, &before);
                        }
                        Err(Error::Absurd { index, max, .. }) => {
                            prop_assert!(f[index].abs() > max);
                            prop_assert_eq!(&seg, &before);
                        }
                        Err(other) => prop_assert!(false, "unexpected {other:?}"),
                    }
                    prop_assert!(seg.variances().iter().all(|v| v.is_finite() && *v >= 0.0));
                }
                Op::Hold(f, n) => {
                    for _ in 0..n {
                        t += 1;
                        let e = seg.push(t, &f);
                        prop_assert!(e.is_ok());
                        check(e.unwrap(), &mut open)?;
                    }
                }
                Op::Start => check(seg.start(t), &mut open)?,
                Op::Stop => check(seg.stop(), &mut open)?,
                Op::ResetWindow => seg.reset_window(),
            }
        }
    }
}

#[derive(Clone, Debug)]
enum In {
    Teacher([f64; 9], Option<[f64; 9]>),
    Robot([f64; 9]),
    Event(Event),
}

fn state() -> impl Strategy<Value = [f64; 9]> {
    prop_oneof![
        6 => prop::array::uniform9(0.0f64..1.0),
        1 => prop::array::uniform9(value()),
    ]
}

fn input() -> impl Strategy<Value = In> {
    let mode = prop_oneof![
        Just(Mode::Idle),
        Just(Mode::Mimic),
        Just(Mode::Watch),
        Just(Mode::Imitate)
    ];
    prop_oneof![
        12 => (frame(), prop::option::of(state())).prop_map(|(j, o)| In::Teacher(j, o)),
        3 => state().prop_map(In::Robot),
        1 => Just(In::Event(Event::SegmentStart)),
        1 => Just(In::Event(Event::SegmentEnd)),
        1 => prop::option::of(state()).prop_map(|o| In::Event(Event::CaptureGoal { object: o })),
        1 => mode.prop_map(|m| In::Event(Event::SetMode(m))),
        1 => Just(In::Event(Event::BoxReset)),
        1 => Just(In::Event(Event::PlaybackFinished)),
    ]
}

fn tiny_config() -> Config {
    let hmm = hmm::HmmConfig::builder()
        .n_states(2)
        .max_iterations(2)
        .build()
        .unwrap();
    let seg = SegmenterConfig::builder()
        .min_segment_frames(2)
        .window(4)
        .build()
        .unwrap();
    Config::builder()
        .gesture_db(hmm::GestureDbConfig::builder().hmm(hmm).build().unwrap())
        .segmenter(seg)
        .playback_timeout_ns(50)
        .build()
        .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn learner_never_panics_and_bad_inputs_change_nothing(
        inputs in prop::collection::vec(input(), 0..120),
    ) {
        let mut learner = Learner::with_config(tiny_config()).unwrap();
        let mut now = 0u64;
        for i in inputs {
            now += 10;
            let input = match i {
                In::Teacher(joints, object) => Input::TeacherFrame(TeacherFrame { capture_ns: now, joints, object }),
                In::Robot(object) => Input::RobotObservation(RobotObservation { capture_ns: now, object }),
                In::Event(e) => Input::Event(e),
            };
            let before = learner.model().to_bytes().unwrap();
            let mode = learner.mode();
            let pending = learner.pending_attempt().copied();
            match learner.step(input, now) {
                Ok(_) => {}
                Err(e) => {
                    prop_assert!(
                        matches!(e, Error::NonFinite { .. } | Error::Absurd { .. } | Error::StateOffGrid { .. } | Error::NoGoalState),
                        "unexpected error {e:?}"
                    );
                    prop_assert_eq!(learner.model().to_bytes().unwrap(), before);
                    prop_assert_eq!(learner.mode(), mode);
                    prop_assert_eq!(learner.pending_attempt().copied(), pending);
                }
            }
        }
        // Nothing non-finite ever reached a database.
        let m = learner.model();
        for d in m.demonstrations() {
            prop_assert!(d.change.s_start.iter().chain(&d.change.s_end).all(|v| v.is_finite()));
        }
        for a in m.actions().actions() {
            prop_assert!(a.sequences.iter().all(|s| s.as_flat().iter().all(|v| v.is_finite())));
        }
    }
}

#[test]
fn nan_inputs_are_refused_with_the_component_named() {
    let mut learner = Learner::with_config(tiny_config()).unwrap();
    learner
        .step(Input::Event(Event::SetMode(Mode::Watch)), 1)
        .unwrap();
    learner.step(Input::Event(Event::SegmentStart), 2).unwrap();
    let mut joints = [0.0; 9];
    joints[4] = f64::NAN;
    let e = learner
        .step(
            Input::TeacherFrame(TeacherFrame {
                capture_ns: 3,
                joints,
                object: None,
            }),
            3,
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::NonFinite {
                input: "teacher joints",
                index: 4,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(learner.segmenter().open_frames().is_empty());
    let mut object = [0.5; 9];
    object[2] = f64::INFINITY;
    let e = learner
        .step(
            Input::RobotObservation(RobotObservation {
                capture_ns: 4,
                object,
            }),
            4,
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::NonFinite {
                input: "robot object",
                index: 2,
                ..
            }
        ),
        "{e:?}"
    );
    let e = learner
        .step(
            Input::TeacherFrame(TeacherFrame {
                capture_ns: 5,
                joints: [0.0; 9],
                object: Some(object),
            }),
            5,
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::NonFinite {
                input: "teacher object",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(learner.teacher_object().is_none());
    let e = learner
        .step(
            Input::Event(Event::CaptureGoal {
                object: Some(object),
            }),
            6,
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::NonFinite {
                input: "goal state",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(learner.model().goals().is_empty());
    // Absurd magnitudes are refused before any arithmetic on them.
    let mut far = [0.5; 9];
    far[0] = 1e300;
    let e = learner
        .step(
            Input::RobotObservation(RobotObservation {
                capture_ns: 7,
                object: far,
            }),
            7,
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::Absurd {
                input: "robot object",
                index: 0,
                ..
            }
        ),
        "{e:?}"
    );
    // A value beyond what the grid's cell keys hold (100 km at 1 cm bins) is refused too.
    far[0] = 1e5;
    let e = learner
        .step(
            Input::RobotObservation(RobotObservation {
                capture_ns: 7,
                object: far,
            }),
            7,
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::StateOffGrid {
                input: "robot object",
                ..
            }
        ),
        "{e:?}"
    );
}
