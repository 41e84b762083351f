//! The paper's box-lift experiment (§IV-B, Fig. 4) through the step function: the teacher
//! demonstrates one- and two-hand lifts (more one-hand, so the prior favours it), captures the
//! goal, and the robot imitates. Its one-hand lifts fail (measured from the box's end state);
//! once n_r > n_h for the one-hand lift, P_r takes over and the robot switches to two hands.

mod common;

use common::{Gesture, Noise, Session, attempt_result, held, on_table};
use imitation::bayes_selector::{ForwardSource, PriorSource};
use imitation::{Event, GoalTolerance, Mode, ModelUpdate, Output};
use vocabulary::ActionId;

const ONE_HAND_DEMOS: usize = 13;
const TWO_HAND_DEMOS: usize = 3;

/// Watch 13 one-hand and 3 two-hand lifts (mixed order), then capture the goal.
fn watched() -> (Session, ActionId, ActionId) {
    let mut s = Session::new(common::config_builder().build().expect("valid config"));
    let mut noise = Noise::new(7);
    s.mode(Mode::Watch);
    let mut one = Vec::new();
    let mut two = Vec::new();
    let order: Vec<Gesture> = (0..ONE_HAND_DEMOS + TWO_HAND_DEMOS)
        .map(|i| {
            if i % 5 == 2 {
                Gesture::TwoHands
            } else {
                Gesture::OneHand
            }
        })
        .collect();
    assert_eq!(
        order.iter().filter(|g| **g == Gesture::TwoHands).count(),
        TWO_HAND_DEMOS
    );
    for (i, kind) in order.into_iter().enumerate() {
        s.rest(15, on_table(0.0), &mut noise);
        let len = 50 + (i * 7) % 20;
        let closed = s.demonstrate(
            kind,
            len,
            on_table(0.0),
            held(0.004 * (i % 3) as f64),
            &mut noise,
        );
        assert_eq!(closed.n_frames, len);
        assert_eq!(closed.s_start, Some(on_table(0.0)));
        match kind {
            Gesture::OneHand => one.push(closed.action),
            Gesture::TwoHands => two.push(closed.action),
        }
    }
    // §II-A: every demonstration of a kind lands in the same HMM; the two kinds differ.
    assert!(one.iter().all(|a| *a == one[0]), "one-hand lifts: {one:?}");
    assert!(two.iter().all(|a| *a == two[0]), "two-hand lifts: {two:?}");
    assert_ne!(one[0], two[0]);
    assert_eq!(s.learner.model().actions().len(), 2);

    // The teacher holds the box at chest height and presses the goal key (§IV-B).
    s.frame(common::REST, Some(held(0.0)));
    let out = s.event(Event::CaptureGoal { object: None });
    assert!(out.iter().any(|o| matches!(
        o,
        Output::ModelUpdated(ModelUpdate::Prior { goal: 0, counted }) if *counted == ONE_HAND_DEMOS + TWO_HAND_DEMOS
    )));
    (s, one[0], two[0])
}

#[test]
fn robot_forward_model_takes_over_and_the_robot_switches_to_two_hands() {
    let (mut s, one, two) = watched();
    s.mode(Mode::Imitate);
    let start = on_table(0.0);
    let mut chosen = Vec::new();
    let mut n_robot = std::collections::BTreeMap::<ActionId, u64>::new();
    for it in 1..=40u32 {
        let (d, out) = s.attempt(start, |a| {
            if a == one {
                // Too small a hand: the box slides on the table (DESIGN.md "One box, two bodies").
                on_table(0.01 * f64::from(it % 3))
            } else if it == 22 || it == 31 {
                on_table(0.02) // an occasional slip of the two-hand lift
            } else {
                held(0.005)
            }
        });
        let d = d.expect("a decision every iteration");
        let r = attempt_result(&out).expect("an attempt result every iteration");
        assert_eq!(r.action, d.action);
        assert_eq!(r.iteration, it);
        // Success is measured: exactly when the end state is in the goal region.
        assert_eq!(r.success, r.s_end[2] > 0.30, "iteration {it}: {r:?}");
        // §III-B: P_h while n_h ≥ n_r, else P_r, per action.
        let score = d.score(d.action).expect("the chosen action was scored");
        let nr = n_robot.get(&d.action).copied().unwrap_or(0);
        assert_eq!(score.n_robot, nr);
        let expected = if score.n_human >= nr {
            ForwardSource::Human
        } else {
            ForwardSource::Robot
        };
        assert_eq!(r.forward_model_used, Some(expected), "iteration {it}");
        *n_robot.entry(d.action).or_default() += 1;
        if it == 1 {
            // Fig. 4b, iteration 1: the teacher's mix makes the prior favour one hand.
            let (p1, p2) = (d.score(one).unwrap(), d.score(two).unwrap());
            assert!(p1.log_prior > p2.log_prior);
            assert_eq!(p1.prior_source, PriorSource::StateGoal);
            assert_eq!(p1.n_human, ONE_HAND_DEMOS as u64);
            assert_eq!(p2.n_human, TWO_HAND_DEMOS as u64);
        }
        chosen.push(d.action);
    }
    // "After iteration 14 ... the system instead begins to execute a two-handed lift."
    assert_eq!(&chosen[..14], &[one; 14]);
    assert_eq!(&chosen[14..], &[two; 26]);

    let summary = s.learner.model().summary();
    let line = |a| summary.actions.iter().find(|l| l.action == a).unwrap();
    assert_eq!(line(one).attempts, 14);
    assert_eq!(line(one).successes, 0);
    assert_eq!(line(one).last_forward, Some(ForwardSource::Human));
    assert_eq!(line(two).attempts, 26);
    assert_eq!(line(two).successes, 24);
    assert_eq!(line(two).last_forward, Some(ForwardSource::Robot));
    assert_eq!(line(one).n_human, ONE_HAND_DEMOS as u64);
    assert_eq!(line(one).n_robot, 14);
    assert_eq!((summary.attempts, summary.successes), (40, 24));

    // The prior did not change during imitation (§IV-B: "the prior distribution does not
    // change over time").
    let d = s
        .learner
        .model()
        .selector()
        .select(&start, s.learner.model().goal().unwrap().goal())
        .unwrap();
    assert!(d.score(one).unwrap().log_prior > d.score(two).unwrap().log_prior);
    assert!(d.score(two).unwrap().log_forward > d.score(one).unwrap().log_forward);
}

#[test]
fn goal_region_follows_the_configured_tolerance() {
    let (s, _, _) = watched();
    let model = s.learner.model();
    let g = model.goal().expect("captured").id();
    assert!(model.goal_contains(g, &held(0.0)).unwrap());
    // Z within ±5 cm, X/Y within ±10 cm, any angle: the default GoalTolerance.
    assert_eq!(model.config().goal_tolerance(), &GoalTolerance::default());
    let mut s2 = held(0.0);
    s2[2] += 0.04;
    s2[5] = 2.0; // turned: angles are free
    assert!(model.goal_contains(g, &s2).unwrap());
    s2[2] += 0.03; // now 7 cm above
    assert!(!model.goal_contains(g, &s2).unwrap());
    let mut s3 = held(0.0);
    s3[0] += 0.08;
    assert!(model.goal_contains(g, &s3).unwrap());
    s3[0] += 0.05;
    assert!(!model.goal_contains(g, &s3).unwrap());
    assert!(!model.goal_contains(g, &on_table(0.0)).unwrap());
}

#[test]
fn already_in_goal_makes_no_attempt_and_a_failed_attempt_waits_for_a_reset() {
    let (mut s, one, _) = watched();
    s.mode(Mode::Imitate);
    let out = s.robot(held(0.0));
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::AlreadyInGoal { goal: 0, .. }))
    );
    assert!(!out.iter().any(|o| matches!(o, Output::Decision(_))));
    // Not re-armed until the world is reset.
    assert!(s.robot(on_table(0.0)).is_empty());
    s.event(Event::BoxReset);
    let out = s.robot(on_table(0.0));
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::PlayRequest { action, .. } if *action == one))
    );
    // While playing, observations only update the state; a reset abandons the attempt and
    // leaves P_r untouched.
    assert!(s.robot(on_table(0.0)).is_empty());
    let out = s.event(Event::BoxReset);
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::AttemptAbandoned { .. }))
    );
    assert!(s.learner.model().selector().forward().robot().is_empty());
    assert!(s.learner.model().attempts().is_empty());
}

#[test]
fn an_attempt_without_playback_finished_ends_at_its_deadline() {
    let (mut s, _, _) = watched();
    s.mode(Mode::Imitate);
    let out = s.robot(on_table(0.0));
    let plan_s = out
        .iter()
        .find_map(|o| match o {
            Output::PlayRequest { plan, .. } => Some(plan.total_s()),
            _ => None,
        })
        .expect("a play request");
    let timeout = s.learner.model().config().playback_timeout_ns();
    let deadline = s.now + (plan_s * 1e9).round() as u64 + timeout;
    // Before the deadline nothing completes.
    while s.now + common::FRAME_NS < deadline {
        assert!(attempt_result(&s.robot(on_table(0.0))).is_none());
    }
    let mut done = None;
    for _ in 0..3 {
        done = done.or(attempt_result(&s.robot(on_table(0.0))));
    }
    let r = done.expect("the deadline ended the attempt");
    assert!(!r.success);
}

#[test]
fn without_goal_or_actions_imitation_reports_why_once() {
    let mut s = Session::new(common::config_builder().build().unwrap());
    s.mode(Mode::Imitate);
    let out = s.robot(on_table(0.0));
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::CannotSelect(imitation::Blocked::NoGoal)))
    );
    assert!(s.robot(on_table(0.0)).is_empty(), "reported once");
    s.event(Event::CaptureGoal {
        object: Some(held(0.0)),
    });
    let out = s.robot(on_table(0.0));
    assert!(
        out.iter()
            .any(|o| matches!(o, Output::CannotSelect(imitation::Blocked::NoActions)))
    );
    // Capturing without a teacher observation and without a state is a typed error.
    let mut fresh = Session::new(common::config_builder().build().unwrap());
    let err = fresh
        .learner
        .step(
            imitation::Input::Event(Event::CaptureGoal { object: None }),
            1,
        )
        .unwrap_err();
    assert!(matches!(err, imitation::Error::NoGoalState));
}

#[test]
fn multi_step_goal_follows_the_state_sequence_through_a_subgoal() {
    // Two steps (Fig. 1's "State sequence"): slide the box to the table's edge, then lift it
    // from there. The goal (held) is two transitions away from the table's centre.
    let mut s = Session::new(common::config_builder().build().unwrap());
    let mut noise = Noise::new(3);
    s.mode(Mode::Watch);
    let centre = on_table(0.0);
    let edge = on_table(0.12);
    let lifted = {
        let mut h = held(0.0);
        h[0] = edge[0];
        h
    };
    let mut slide = None;
    let mut lift = None;
    for i in 0..4 {
        s.rest(15, centre, &mut noise);
        slide = Some(
            s.demonstrate(Gesture::OneHand, 50 + i, centre, edge, &mut noise)
                .action,
        );
        s.rest(15, edge, &mut noise);
        lift = Some(
            s.demonstrate(Gesture::TwoHands, 55 + i, edge, lifted, &mut noise)
                .action,
        );
        s.event(Event::BoxReset);
    }
    let (slide, lift) = (slide.unwrap(), lift.unwrap());
    assert_ne!(slide, lift);
    s.event(Event::CaptureGoal {
        object: Some(lifted),
    });
    s.mode(Mode::Imitate);
    // From the centre the target is the edge (a subgoal), and the slide is chosen.
    let out = s.robot(centre);
    let d = out
        .iter()
        .find_map(|o| match o {
            Output::Decision(d) => Some(d.clone()),
            _ => None,
        })
        .expect("a decision");
    assert!(matches!(
        d.target,
        imitation::bayes_selector::Target::Subgoal { steps: 2, .. }
    ));
    assert_eq!(d.action, slide);
    s.event(Event::PlaybackFinished);
    let out = s.robot(edge);
    let r = attempt_result(&out).expect("result");
    assert!(r.reached_target && !r.success);
    // The subgoal was reached: the plan continues without a reset, now lifting.
    let d2 = out
        .iter()
        .find_map(|o| match o {
            Output::Decision(d) => Some(d.clone()),
            _ => None,
        })
        .expect("the next step is selected at once");
    assert_eq!(d2.action, lift);
    s.event(Event::PlaybackFinished);
    let r = attempt_result(&s.robot(lifted)).expect("result");
    assert!(r.success && r.reached_target);
    // Prior of the goal counts both steps of each of the 4 chains.
    let prior = s.learner.model().selector().prior();
    let any = prior
        .counts_any_state(imitation::bayes_selector::GoalKey::Id(0))
        .expect("goal counts");
    assert_eq!((any.count(slide), any.count(lift)), (4, 4));
}
