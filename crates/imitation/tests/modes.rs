//! §IV-B: "There is no time or learning penalty for switching between system modes (mimicry,
//! watching, imitation)" and "the human can intervene ... and show the robot a new action ...
//! at any time". Interleaved sessions build the same databases as sessions done in blocks,
//! wherever the inputs to each database are the same.

mod common;

use common::{FRAME_NS, Gesture, Noise, REST, Session, attempt_result, gesture, held, on_table};
use imitation::bayes_selector::sparse_histogram::ConditionalTable;
use imitation::{Config, Event, Mode, Model, Output, SegmentationMode, SegmenterConfig};
use vocabulary::ActionId;

/// The four databases as bytes: Action (gesture DB) and Forward/Prior/State sequence (selector).
fn databases(m: &Model) -> (Vec<u8>, Vec<u8>) {
    (
        serde_json::to_vec(m.actions()).unwrap(),
        serde_json::to_vec(m.selector()).unwrap(),
    )
}

/// Demonstrations without their times: (episode, action, s_start, s_end).
fn demos(m: &Model) -> Vec<(u32, ActionId, [f64; 9], [f64; 9])> {
    m.demonstrations()
        .iter()
        .map(|d| (d.episode, d.action, d.change.s_start, d.change.s_end))
        .collect()
}

/// The robot's outcome: one hand fails (DESIGN.md "One box, two bodies"), two hands lift.
fn outcome(one_hand: ActionId) -> impl Fn(ActionId) -> [f64; 9] {
    move |a| {
        if a == one_hand {
            on_table(0.01)
        } else {
            held(0.005)
        }
    }
}

fn demo(s: &mut Session, kind: Gesture, i: usize, noise: &mut Noise) -> ActionId {
    s.rest(12, on_table(0.0), noise);
    s.demonstrate(kind, 50 + i, on_table(0.0), held(0.0), noise)
        .action
}

/// Mimicry with motion and keys: classified, never committed.
fn mimic_block(s: &mut Session, noise: &mut Noise) {
    s.mode(Mode::Mimic);
    s.rest(10, on_table(0.0), noise);
    s.event(Event::SegmentStart);
    for q in gesture(Gesture::TwoHands, 55, noise, 0.02) {
        s.frame(q, Some(held(0.0)));
    }
    let out = s.event(Event::SegmentEnd);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::SegmentClassified { n_frames: 55, .. })),
        "{out:?}"
    );
    assert!(
        !out.iter()
            .any(|o| matches!(o, Output::SegmentClosed(_) | Output::ModelUpdated(_)))
    );
}

#[test]
fn mimicry_and_idle_between_demonstrations_change_no_database() {
    let config = common::config_builder().build().unwrap();
    let kinds = [
        Gesture::OneHand,
        Gesture::OneHand,
        Gesture::TwoHands,
        Gesture::OneHand,
    ];
    // Blocks: watch everything, capture, imitate.
    let mut a = Session::new(config.clone());
    let mut noise = Noise::new(1);
    a.mode(Mode::Watch);
    for (i, k) in kinds.iter().enumerate() {
        demo(&mut a, *k, i, &mut noise);
    }
    a.event(Event::CaptureGoal {
        object: Some(held(0.0)),
    });
    a.mode(Mode::Imitate);
    let one = a.learner.model().demonstrations()[0].action;
    for _ in 0..6 {
        a.attempt(on_table(0.0), outcome(one));
    }

    // Interleaved: mimicry between demonstrations, idle spells, teacher frames while
    // imitating, mode switches everywhere.
    let mut b = Session::new(config);
    let mut noise = Noise::new(1);
    let mut other = Noise::new(99);
    for (i, k) in kinds.iter().enumerate() {
        b.mode(Mode::Watch);
        demo(&mut b, *k, i, &mut noise);
        mimic_block(&mut b, &mut other);
        b.mode(Mode::Idle);
        b.rest(5, on_table(0.0), &mut other);
    }
    b.mode(Mode::Watch);
    b.event(Event::CaptureGoal {
        object: Some(held(0.0)),
    });
    for i in 0..6 {
        b.mode(Mode::Imitate);
        b.frame(REST, Some(on_table(0.0)));
        let (d, out) = b.attempt(on_table(0.0), outcome(one));
        assert!(d.is_some() && attempt_result(&out).is_some(), "attempt {i}");
        mimic_block(&mut b, &mut other);
    }
    assert_eq!(databases(a.learner.model()), databases(b.learner.model()));
    assert_eq!(demos(a.learner.model()), demos(b.learner.model()));
    let results = |m: &Model| -> Vec<(ActionId, bool)> {
        m.attempts()
            .iter()
            .map(|r| (r.attempt.action, r.success))
            .collect()
    };
    assert_eq!(results(a.learner.model()), results(b.learner.model()));
}

#[test]
fn the_prior_does_not_depend_on_when_the_goal_is_captured() {
    // Two-step chains (slide to the edge, lift from there), with a failed teacher attempt
    // and world resets; the goal captured before, in the middle of, or after the teaching.
    let run = |capture_after: usize| {
        let mut s = Session::new(common::config_builder().build().unwrap());
        let mut noise = Noise::new(5);
        s.mode(Mode::Watch);
        let (centre, edge) = (on_table(0.0), on_table(0.12));
        let mut lifted = held(0.0);
        lifted[0] = edge[0];
        let capture = |s: &mut Session| {
            s.event(Event::CaptureGoal {
                object: Some(lifted),
            });
        };
        for round in 0..4 {
            if round == capture_after {
                capture(&mut s);
            }
            s.rest(12, centre, &mut noise);
            s.demonstrate(Gesture::OneHand, 50 + round, centre, edge, &mut noise);
            s.rest(12, edge, &mut noise);
            // Round 2: the teacher's lift fails (the box stays at the edge), then succeeds.
            if round == 2 {
                s.demonstrate(Gesture::TwoHands, 52, edge, edge, &mut noise);
                s.rest(12, edge, &mut noise);
            }
            s.demonstrate(Gesture::TwoHands, 55 + round, edge, lifted, &mut noise);
            s.event(Event::BoxReset);
        }
        if capture_after >= 4 {
            capture(&mut s);
        }
        s.learner.into_model()
    };
    let (before, middle, after) = (run(0), run(2), run(4));
    assert_eq!(databases(&before), databases(&after));
    assert_eq!(databases(&middle), databases(&after));
    // Each round is one chain into the goal: slide + lift, and in round 2 slide + failed
    // lift + lift (at most max_plan_steps = 8 long).
    let prior = after.selector().prior();
    let any = prior
        .counts_any_state(imitation::bayes_selector::GoalKey::Id(0))
        .unwrap();
    assert_eq!(any.total(), 4 * 2 + 1);
}

#[test]
fn teaching_during_imitation_loses_nothing() {
    let config = common::config_builder().build().unwrap();
    let first = [
        Gesture::OneHand,
        Gesture::OneHand,
        Gesture::TwoHands,
        Gesture::OneHand,
        Gesture::OneHand,
    ];
    let second = [Gesture::TwoHands, Gesture::TwoHands, Gesture::TwoHands];
    // Interleaved: teach, imitate, teach more (the teacher intervenes), imitate again.
    let mut c = Session::new(config.clone());
    let mut noise = Noise::new(3);
    c.mode(Mode::Watch);
    for (i, k) in first.iter().enumerate() {
        demo(&mut c, *k, i, &mut noise);
    }
    c.event(Event::CaptureGoal {
        object: Some(held(0.0)),
    });
    let one = c.learner.model().demonstrations()[0].action;
    c.mode(Mode::Imitate);
    for _ in 0..5 {
        c.attempt(on_table(0.0), outcome(one));
    }
    c.mode(Mode::Watch);
    for (i, k) in second.iter().enumerate() {
        demo(&mut c, *k, first.len() + i, &mut noise);
    }
    c.mode(Mode::Imitate);
    let (d, _) = c.attempt(on_table(0.0), outcome(one));
    let two = c.learner.model().demonstrations()[2].action;
    // The new demonstrations count at once: n_h(two) = 1 + 3, prior counts included.
    let d = d.unwrap();
    assert_eq!(d.score(two).unwrap().n_human, 4);
    assert_eq!(d.score(two).unwrap().prior_count, 4);
    for _ in 0..4 {
        c.attempt(on_table(0.0), outcome(one));
    }

    // Blocks: all the teaching first, then the same number of attempts.
    let mut e = Session::new(config);
    let mut noise = Noise::new(3);
    e.mode(Mode::Watch);
    for (i, k) in first.iter().chain(&second).enumerate() {
        demo(&mut e, *k, i, &mut noise);
    }
    e.event(Event::CaptureGoal {
        object: Some(held(0.0)),
    });
    e.mode(Mode::Imitate);
    for _ in 0..10 {
        e.attempt(on_table(0.0), outcome(one));
    }

    let (mc, me) = (c.learner.model(), e.learner.model());
    // Every database fed by the teacher is identical: the Action database, P_h, the prior
    // and the state sequence.
    assert_eq!(
        serde_json::to_vec(mc.actions()).unwrap(),
        serde_json::to_vec(me.actions()).unwrap()
    );
    let sel = |m: &Model| {
        (
            serde_json::to_vec(m.selector().forward().human()).unwrap(),
            serde_json::to_vec(m.selector().prior()).unwrap(),
            serde_json::to_vec(m.selector().sequence()).unwrap(),
        )
    };
    assert_eq!(sel(mc), sel(me));
    // P_r is exactly what the robot's own attempts taught, in either session (they chose
    // differently, since the teacher's extra two-hand lifts came earlier in one of them).
    for m in [mc, me] {
        let cfg: &Config = m.config();
        let mut rebuilt =
            ConditionalTable::new(cfg.condition_grid().clone(), cfg.outcome_grid().clone());
        for r in m.attempts() {
            rebuilt
                .observe(r.attempt.action.0, &r.attempt.s_start, &r.s_end)
                .unwrap();
        }
        assert_eq!(&rebuilt, m.selector().forward().robot());
        assert_eq!(m.attempts().len(), 10);
    }
}

#[test]
fn leaving_watch_mid_demonstration_learns_it_as_a_stop_key_would() {
    let config = common::config_builder().build().unwrap();
    let script = |switch_instead_of_stop: bool| {
        let mut s = Session::new(config.clone());
        let mut noise = Noise::new(8);
        s.mode(Mode::Watch);
        demo(&mut s, Gesture::OneHand, 0, &mut noise);
        s.rest(12, on_table(0.0), &mut noise);
        s.event(Event::SegmentStart);
        for q in gesture(Gesture::OneHand, 57, &mut noise, 0.01) {
            s.frame(q, Some(held(0.0)));
        }
        if !switch_instead_of_stop {
            s.event(Event::SegmentEnd);
        }
        let out = s.mode(Mode::Imitate);
        let closed = out.iter().any(|o| matches!(o, Output::SegmentClosed(_)));
        assert_eq!(closed, switch_instead_of_stop);
        s.learner.into_model()
    };
    assert_eq!(databases(&script(false)), databases(&script(true)));
}

#[test]
fn automatic_segmentation_survives_mode_switches_during_rest() {
    let seg = SegmenterConfig::builder()
        .mode(SegmentationMode::Automatic)
        .build()
        .unwrap();
    let config = common::config_builder().segmenter(seg).build().unwrap();
    // rest, lift, hold, lower, rest: the lift and the lowering are found by the detector.
    let run = |mimic_in_rest: bool| {
        let mut s = Session::new(config.clone());
        let mut noise = Noise::new(13);
        let mut other = Noise::new(77);
        s.mode(Mode::Watch);
        for i in 0..3 {
            s.rest(20, on_table(0.0), &mut noise);
            if mimic_in_rest {
                mimic_block(&mut s, &mut other);
                s.mode(Mode::Watch);
            }
            s.rest(20, on_table(0.0), &mut noise);
            let kind = if i == 1 {
                Gesture::TwoHands
            } else {
                Gesture::OneHand
            };
            let frames = gesture(kind, 60 + i, &mut noise, 0.005);
            let last = *frames.last().unwrap();
            for (t, q) in frames.iter().enumerate() {
                let obj = if t < 30 { on_table(0.0) } else { held(0.0) };
                s.frame(*q, Some(obj));
            }
            for _ in 0..30 {
                let mut q = last;
                for v in &mut q {
                    *v += 0.002 * noise.next();
                }
                s.frame(q, Some(held(0.0)));
            }
            for (t, q) in frames.iter().rev().enumerate() {
                let obj = if t < 30 { held(0.0) } else { on_table(0.0) };
                s.frame(*q, Some(obj));
            }
            s.rest(30, on_table(0.0), &mut noise);
        }
        let closed = s
            .outputs
            .iter()
            .filter(|o| matches!(o, Output::SegmentClosed(_)))
            .count();
        assert_eq!(closed, 6, "a lift and a lowering per round");
        s.learner.into_model()
    };
    let (a, b) = (run(false), run(true));
    assert_eq!(databases(&a), databases(&b));
    assert_eq!(demos(&a), demos(&b));
    // Lift and lower of each round: 6 demonstrations, the lifts from table to held.
    assert_eq!(a.demonstrations().len(), 6, "{:?}", demos(&a));
    for pair in a.demonstrations().chunks(2) {
        assert_eq!(pair[0].change.s_start, on_table(0.0));
        assert_eq!(pair[0].change.s_end, held(0.0));
        assert_eq!(pair[1].change.s_end, on_table(0.0));
    }
}

/// What a runtime may rely on to command the robot ahead of its observations: the learner
/// names the time from which a robot observation can act, and observations before it change
/// nothing but the latest observation.
#[test]
fn robot_observations_are_inert_exactly_where_the_learner_says() {
    let config = common::config_builder().build().unwrap();
    let mut s = Session::new(config);
    let mut noise = Noise::new(5);
    // Idle and watch: no observation can act.
    assert_eq!(s.learner.robot_inert_until(), u64::MAX);
    s.mode(Mode::Watch);
    assert_eq!(s.learner.robot_inert_until(), u64::MAX);
    let one = demo(&mut s, Gesture::OneHand, 0, &mut noise);
    demo(&mut s, Gesture::TwoHands, 1, &mut noise);
    s.event(Event::CaptureGoal {
        object: Some(held(0.0)),
    });
    assert_eq!(s.learner.robot_inert_until(), u64::MAX);
    // Imitate, armed, nothing in flight: the next observation selects.
    s.mode(Mode::Imitate);
    assert!(s.learner.is_armed());
    assert_eq!(s.learner.robot_inert_until(), 0);
    let out = s.robot(on_table(0.0));
    assert!(out.iter().any(|o| matches!(o, Output::PlayRequest { .. })));
    // In flight, playback not finished: inert until the attempt's deadline.
    let deadline = s.learner.robot_inert_until();
    assert!(deadline > s.now && deadline < u64::MAX, "{deadline}");
    let before = serde_json::to_vec(s.learner.model()).unwrap();
    for _ in 0..50 {
        assert!(
            s.robot(on_table(0.001)).is_empty(),
            "an inert observation acts"
        );
    }
    assert_eq!(serde_json::to_vec(s.learner.model()).unwrap(), before);
    assert!(s.learner.pending_attempt().is_some());
    // Playback finished: inert until it has settled (settle_ns after the finish), and the
    // first observation from then on records the attempt.
    s.event(Event::PlaybackFinished);
    let until = s.learner.robot_inert_until();
    assert!(until <= s.now + FRAME_NS, "{until} vs {}", s.now);
    let result = s.robot(outcome(one)(one));
    assert!(attempt_result(&result).is_some());
    // Recorded, not re-armed until the box is put back (OnReset): nothing can act.
    assert!(!s.learner.is_armed());
    assert_eq!(s.learner.robot_inert_until(), u64::MAX);
    s.event(Event::BoxReset);
    assert_eq!(s.learner.robot_inert_until(), 0);
}
