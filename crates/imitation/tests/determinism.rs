//! Determinism is a test (STYLE.md §10): the same inputs give byte-identical model files, a
//! session saved and reloaded midway ends byte-identical to one run straight through, and
//! posterior sampling replays from the seed saved in the model.

mod common;

use common::{Gesture, Noise, Session, held, on_table};
use imitation::bayes_selector::Mode as DecisionMode;
use imitation::{Config, Event, Learner, Mode, Model};
use vocabulary::{ActionId, Selection};

/// Watching: six lifts, goal capture.
fn teach(s: &mut Session) {
    let mut noise = Noise::new(17);
    s.mode(Mode::Watch);
    for i in 0..6 {
        let kind = if i % 3 == 1 {
            Gesture::TwoHands
        } else {
            Gesture::OneHand
        };
        s.rest(12, on_table(0.0), &mut noise);
        s.demonstrate(
            kind,
            48 + i,
            on_table(0.0),
            held(0.002 * i as f64),
            &mut noise,
        );
    }
    s.event(Event::CaptureGoal {
        object: Some(held(0.0)),
    });
}

/// Imitating: `n` attempts; the one-hand lift (the first action) fails.
fn imitate(s: &mut Session, n: usize) -> Vec<ActionId> {
    let one = s.learner.model().demonstrations()[0].action;
    s.mode(Mode::Imitate);
    (0..n)
        .map(|_| {
            let (d, _) = s.attempt(on_table(0.0), |a| {
                if a == one {
                    on_table(0.01)
                } else {
                    held(0.003)
                }
            });
            d.expect("a decision").action
        })
        .collect()
}

fn config(selection: Selection, seed: u64) -> Config {
    common::config_builder()
        .selection(selection)
        .seed(seed)
        .build()
        .unwrap()
}

fn straight_through(c: &Config) -> (Vec<u8>, Vec<ActionId>) {
    let mut s = Session::new(c.clone());
    teach(&mut s);
    // Two imitation blocks, as in the reloaded run (whose second block starts with the mode
    // switch a restarted learner needs; here it is a no-op that takes the same clock tick).
    let mut chosen = imitate(&mut s, 7);
    chosen.extend(imitate(&mut s, 13));
    (s.learner.model().to_bytes().unwrap(), chosen)
}

#[test]
fn identical_inputs_give_identical_files() {
    for c in [config(Selection::Map, 0), config(Selection::Sample, 5)] {
        let (a, _) = straight_through(&c);
        let (b, _) = straight_through(&c);
        assert_eq!(a, b);
        // And the file reloads to the same bytes.
        let m = Model::from_bytes(&a, "mem".as_ref()).unwrap();
        assert_eq!(m.to_bytes().unwrap(), a);
    }
}

#[test]
fn save_and_reload_midway_ends_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    for c in [config(Selection::Map, 0), config(Selection::Sample, 5)] {
        let (whole, chosen) = straight_through(&c);
        let path = dir.path().join("mid.db");
        let mut s = Session::new(c.clone());
        teach(&mut s);
        let mut first = imitate(&mut s, 7);
        s.learner.save(&path).unwrap();
        let now = s.now;
        drop(s);
        // A new process: load, and carry on with the same inputs.
        let mut s = Session::from_learner(Learner::new(Model::load(&path).unwrap()).unwrap());
        s.now = now;
        first.extend(imitate(&mut s, 13));
        assert_eq!(first, chosen);
        assert_eq!(s.learner.model().to_bytes().unwrap(), whole);
    }
}

#[test]
fn sampling_follows_the_seed_and_the_posterior() {
    let (_, map) = straight_through(&config(Selection::Map, 0));
    let (_, a) = straight_through(&config(Selection::Sample, 1));
    let (_, b) = straight_through(&config(Selection::Sample, 2));
    let (_, a2) = straight_through(&config(Selection::Sample, 1));
    assert_eq!(a, a2, "same seed, same draws");
    assert_ne!(a, b, "another seed draws differently");
    assert_ne!(a, map, "probability matching is not MAP");
    // Every sampled decision says so and carries its uniform.
    let mut s = Session::new(config(Selection::Sample, 1));
    teach(&mut s);
    s.mode(Mode::Imitate);
    let (d, _) = s.attempt(on_table(0.0), |_| held(0.0));
    let d = d.unwrap();
    assert!(matches!(d.mode, DecisionMode::Sampled { u } if (0.0..1.0).contains(&u)));
    assert!(d.score(d.action).unwrap().posterior > 0.0);
}
