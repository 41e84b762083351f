//! `hoapimit experiment multistep` end to end (issue 7): the state-sequence model through the
//! real pipeline. The teacher pushes the box left, then forward from there; given only the
//! goal, the robot must aim at the intermediate state first and then, from where its push
//! left the box and without a reset, at the goal.

use serde_json::Value;

mod common;

use common::{f, json, run_ok, u};

fn cm(v: &Value) -> [f64; 3] {
    [f(&v[0]), f(&v[1]), f(&v[2])]
}

#[test]
fn the_robot_aims_at_a_subgoal_first_then_at_the_goal_from_where_its_push_left_the_box() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().display().to_string();
    let v = json(&run_ok(&[
        "experiment",
        "multistep",
        "--seeds",
        "2",
        "--jobs",
        "2",
        "--json",
        "--out",
        &out_dir,
        "--no-log",
    ]));
    let results = v["results"].as_array().expect("per-seed results");
    assert_eq!(results.len(), 2);
    let mut two_step = 0;
    for r in results {
        let seed = u(&r["seed"]);
        assert_eq!(r["experiment"], "multistep");
        assert_eq!(u(&r["demonstrations"]), 10, "seed {seed}");
        assert!(u(&r["actions_found"]) >= 3, "seed {seed}: {}", r["actions"]);
        let attempts = r["attempts"].as_array().expect("attempt rows");
        assert_eq!(attempts.len(), 12, "seed {seed}");
        let episodes = u(&r["episodes"]);
        assert!(episodes >= 6, "seed {seed}: {episodes} episodes");
        // Every episode starts from the reset box and aims at the subgoal with the push to
        // the left: the first step of the two-step path start → pushed left → goal.
        assert_eq!(u(&r["first_decisions_subgoal"]), episodes, "seed {seed}");
        for a in attempts.iter().filter(|a| u(&a["step"]) == 1) {
            assert_eq!(a["target"]["kind"], "subgoal", "seed {seed}: {a}");
            assert_eq!(u(&a["target"]["steps"]), 2, "seed {seed}: {a}");
            assert_eq!(a["demonstrated"], "push_left (first)", "seed {seed}: {a}");
        }
        // After a reached subgoal the next decision is made where the push left the box (no
        // reset: the box has not moved in between) and aims at the goal itself.
        let mut continued = 0;
        for w in attempts.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            if a["target"]["kind"] == "subgoal" && a["reached_target"] == true {
                continued += 1;
                assert_eq!(u(&b["step"]), 2, "seed {seed}: {b}");
                assert_eq!(b["episode"], a["episode"], "seed {seed}: {b}");
                assert_eq!(b["target"]["kind"], "goal", "seed {seed}: {b}");
                let (end, start) = (cm(&a["end_cm"]), cm(&b["start_cm"]));
                let moved = (0..3)
                    .map(|d| (end[d] - start[d]).abs())
                    .fold(0.0, f64::max);
                assert!(
                    moved < 0.3,
                    "seed {seed}: reset in between? {end:?} → {start:?}"
                );
                assert!(
                    end[1] > 3.25,
                    "seed {seed}: the push left the start cell: {end:?}"
                );
            }
            if b["success"] == true {
                assert_eq!(u(&b["step"]), 2, "seed {seed}: the goal in one step: {b}");
            }
        }
        assert!(continued >= 4, "seed {seed}: {continued} subgoals reached");
        assert_eq!(u(&r["one_step_successes"]), 0, "seed {seed}");
        two_step += u(&r["two_step_successes"]);
    }
    // Measured over seeds 1–10: 12 of 64 episodes reach the goal, all in two steps (the robot's
    // push forward from where its push to the left leaves the box often tips the box instead).
    assert!(
        two_step >= 2,
        "{two_step} two-step successes over seeds 1-2"
    );
    for stem in ["multistep-seed1-path", "multistep-seed2-path"] {
        let png = dir.path().join(format!("{stem}.png"));
        let svg = dir.path().join(format!("{stem}.svg"));
        assert!(
            std::fs::read(&png)
                .is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 5000),
            "{} is not a drawn PNG",
            png.display()
        );
        assert!(
            std::fs::read_to_string(&svg).is_ok_and(|s| s.contains("<svg") && s.contains("<text")),
            "{} is not a labelled SVG",
            svg.display()
        );
    }
    assert!(dir.path().join("multistep-seed1.json").exists());
    assert!(dir.path().join("multistep-sweep.json").exists());
}
