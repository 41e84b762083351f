//! Invariants of action selection over random histories: the posterior is a distribution,
//! every term is finite, MAP is the arg-max, sampling follows the posterior's CDF, the §III-B
//! switching rule holds for every action, and identical histories give identical bytes
//! (what record → replay byte-identical databases depend on).

use bayes_selector::sparse_histogram::Discretizer;
use bayes_selector::{
    BayesSelector, ForwardSource, Goal, GoalKey, Mode, SelectorConfig, UnseenPolicy,
};
use proptest::prelude::*;
use vocabulary::ActionId;

/// One thing that can happen to the databases.
#[derive(Clone, Debug)]
enum Event {
    Demo { action: u32, from: f64, to: f64 },
    Robot { action: u32, from: f64, to: f64 },
    NewAction(u32),
}

fn event() -> impl Strategy<Value = Event> {
    let x = || 0.0..1.0f64;
    prop_oneof![
        4 => (0u32..6, x(), x()).prop_map(|(action, from, to)| Event::Demo { action, from, to }),
        4 => (0u32..6, x(), x()).prop_map(|(action, from, to)| Event::Robot { action, from, to }),
        1 => (0u32..8).prop_map(Event::NewAction),
    ]
}

fn config() -> impl Strategy<Value = SelectorConfig> {
    (
        0.0..3.0f64,
        0.05..1.0f64,
        0.0..3.0f64,
        any::<bool>(),
        0u8..3,
    )
        .prop_map(|(a, p0, b, backoff, u)| {
            let unseen = match u {
                0 => UnseenPolicy::Skip,
                1 => UnseenPolicy::LogProb(-7.0),
                _ if a > 0.0 => UnseenPolicy::Smoothed,
                _ => UnseenPolicy::Skip,
            };
            SelectorConfig::builder()
                .forward_pseudo_count(a)
                .forward_base_rate(p0)
                .prior_pseudo_count(b)
                .prior_backoff(backoff)
                .unseen(unseen)
                .build()
                .expect("generated within range")
        })
}

/// A 2-D world (X, Z) on a 0.25 condition grid and a 0.05 outcome grid.
fn replay(config: SelectorConfig, events: &[Event]) -> BayesSelector {
    let condition = Discretizer::builder()
        .linear("X", 0.0, 0.25)
        .linear("Z", 0.0, 0.25)
        .build()
        .expect("valid grid");
    let outcome = Discretizer::builder()
        .linear("X", 0.0, 0.05)
        .linear("Z", 0.0, 0.05)
        .build()
        .expect("valid grid");
    let mut sel = BayesSelector::new(config, condition, outcome).expect("same dims");
    for e in events {
        match *e {
            Event::Demo { action, from, to } => sel
                .observe_demonstration(ActionId(action), &[from, 0.1], &[from, to], GoalKey::Id(0))
                .expect("valid states"),
            Event::Robot { action, from, to } => {
                // The robot only runs actions it knows; others are refused with a typed error.
                let known = sel.actions().any(|a| a == ActionId(action));
                let r = sel.observe_robot(ActionId(action), &[from, 0.1], &[from, to]);
                assert_eq!(r.is_ok(), known);
            }
            Event::NewAction(a) => {
                sel.add_action(ActionId(a));
            }
        }
    }
    sel
}

fn goal(sel: &BayesSelector) -> Goal {
    let region = sel
        .outcome_grid()
        .region_within(&[None, Some((0.6, 1.0))])
        .expect("valid goal");
    Goal::new(GoalKey::Id(0), region)
}

proptest! {
    #[test]
    fn decisions_are_well_formed(
        config in config(),
        events in prop::collection::vec(event(), 1..60),
        s in 0.0..1.0f64,
        u in 0.0..1.0f64,
    ) {
        let sel = replay(config, &events);
        let g = goal(&sel);
        let Ok(d) = sel.select(&[s, 0.1], &g) else {
            // Only the documented refusals: nothing known, or everything skipped.
            let e = sel.select(&[s, 0.1], &g).expect_err("same call");
            let documented = matches!(
                e,
                bayes_selector::Error::NoActions | bayes_selector::Error::NoEligibleAction { .. }
            );
            prop_assert!(documented, "unexpected refusal {:?}", e);
            return Ok(());
        };
        let total: f64 = d.scores.iter().map(|sc| sc.posterior).sum();
        prop_assert!((total - 1.0).abs() < 1e-9);
        prop_assert_eq!(d.scores.len() + d.skipped.len(), sel.actions().len());
        let best = d.scores.iter().map(|sc| sc.score).fold(f64::NEG_INFINITY, f64::max);
        for sc in &d.scores {
            prop_assert!(sc.score.is_finite() && sc.log_prior.is_finite() && sc.log_forward.is_finite());
            prop_assert!(sc.log_prior <= 0.0 && sc.log_forward <= 1e-12);
            prop_assert!(sc.log_prior >= config.log_floor() && sc.log_forward >= config.log_floor().min(-7.0));
            prop_assert!((sc.score - (sc.log_prior + sc.log_forward)).abs() < 1e-12);
            // §III-B: P_h while n_h ≥ n_r, else P_r.
            let expected = match (sc.n_human, sc.n_robot) {
                (0, 0) => None,
                (h, r) if h >= r => Some(ForwardSource::Human),
                _ => Some(ForwardSource::Robot),
            };
            prop_assert_eq!(sc.forward_source, expected);
            prop_assert!(sc.target_mass <= sc.total_weight + 1e-12);
        }
        let map = d.score(d.map_action).expect("MAP is eligible");
        prop_assert_eq!(map.score, best);
        // The first action reaching the best score (ties → lowest id).
        prop_assert_eq!(d.scores.iter().find(|sc| sc.score == best).map(|sc| sc.action), Some(d.map_action));

        // Inverse-CDF sampling over ascending action ids.
        let sd = sel.sample_with_uniform(&[s, 0.1], &g, u).expect("same inputs");
        prop_assert_eq!(sd.mode, Mode::Sampled { u });
        let mut acc = 0.0;
        let expected = d.scores.iter().find(|sc| { acc += sc.posterior; u < acc }).map_or(
            d.scores.last().map(|sc| sc.action),
            |sc| Some(sc.action),
        );
        prop_assert_eq!(Some(sd.action), expected);
        prop_assert_eq!(&sd.scores, &d.scores);
    }

    #[test]
    fn identical_histories_give_identical_bytes(
        config in config(),
        events in prop::collection::vec(event(), 1..60),
    ) {
        let a = replay(config, &events);
        let b = replay(config, &events);
        let (ja, jb) = (serde_json::to_string(&a).expect("serialisable"), serde_json::to_string(&b).expect("serialisable"));
        prop_assert_eq!(&ja, &jb);
        let back: BayesSelector = serde_json::from_str(&ja).expect("valid data");
        prop_assert_eq!(&back, &a);
        prop_assert_eq!(serde_json::to_string(&back).expect("serialisable"), ja);
        let g = goal(&a);
        prop_assert_eq!(back.select(&[0.3, 0.1], &g), a.select(&[0.3, 0.1], &g));
    }

    #[test]
    fn robot_experience_never_changes_the_prior(
        events in prop::collection::vec(event(), 1..40),
        extra in prop::collection::vec((0u32..6, 0.0..1.0f64), 1..20),
    ) {
        let mut sel = replay(SelectorConfig::default(), &events);
        let g = goal(&sel);
        let Ok(before) = sel.select(&[0.3, 0.1], &g) else { return Ok(()); };
        for (a, to) in extra {
            let _ = sel.observe_robot(ActionId(a), &[0.3, 0.1], &[0.3, to]);
        }
        let after = sel.select(&[0.3, 0.1], &g).expect("still actions");
        for (x, y) in before.scores.iter().zip(&after.scores) {
            prop_assert_eq!(x.action, y.action);
            prop_assert_eq!(x.log_prior, y.log_prior);
        }
    }
}
