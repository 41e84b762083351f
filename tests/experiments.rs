//! The paper's experiments end to end (issue 7): `hoapimit experiment push | lift |
//! instructors` through the real pipeline, asserting the paper's qualitative results over a
//! sweep of seeds, determinism, and the figures.

use std::path::Path;

use serde_json::Value;

mod common;

use common::{f, hoapimit, json, run_ok, u};

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n") && b.len() > 5000)
}

fn is_svg(path: &Path) -> bool {
    std::fs::read_to_string(path).is_ok_and(|s| s.contains("<svg") && s.contains("<text"))
}

fn figure_pair(dir: &Path, stem: &str) {
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    assert!(is_png(&png), "{} is not a drawn PNG", png.display());
    assert!(is_svg(&svg), "{} is not a labelled SVG", svg.display());
}

/// `experiment NAME` over seeds 1–10, two at a time, figures and JSON into `dir`.
fn sweep_of_ten(name: &str, dir: &Path) -> Value {
    let out_dir = dir.display().to_string();
    json(&run_ok(&[
        "experiment",
        name,
        "--seeds",
        "10",
        "--jobs",
        "2",
        "--json",
        "--out",
        &out_dir,
        "--no-log",
    ]))
}

#[test]
fn push_finds_three_actions_and_labels_all_90_on_at_least_9_of_10_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let v = sweep_of_ten("push", dir.path());
    let results = v["results"].as_array().expect("per-seed results");
    assert_eq!(results.len(), 10);
    let mut correct = 0;
    for r in results {
        let seed = u(&r["seed"]);
        assert_eq!(r["experiment"], "push");
        assert_eq!(u(&r["demonstrations"]), 90, "seed {seed}");
        assert_eq!(
            r["labels"].as_array().map(Vec::len),
            Some(90),
            "seed {seed}"
        );
        let ok = u(&r["actions_found"]) == 3 && u(&r["labelled_correctly"]) == 90;
        correct += usize::from(ok);
        // Each action's forward model is a normalised X-Y histogram on 1 cm cells whose mass
        // lies where its pushes moved the box.
        assert_eq!(f(&r["cell_cm"]), 1.0, "seed {seed}");
        for a in r["actions"].as_array().unwrap() {
            let cells = a["forward_xy"].as_array().unwrap();
            let total: f64 = cells.iter().map(|c| f(&c[2])).sum();
            assert!((total - 1.0).abs() < 1e-9, "seed {seed}: mass {total}");
            let n = u(&a["samples"]);
            let demos: u64 = a["demonstrated"].as_object().unwrap().values().map(u).sum();
            assert_eq!(n, demos, "seed {seed}: n_h equals the pushes assigned");
            let (x, y) = (f(&a["mean_end_cm"][0]), f(&a["mean_end_cm"][1]));
            if ok {
                match a["matched"].as_str().unwrap() {
                    "push_forward" => assert!(x > 2.0 && y.abs() < x, "seed {seed}: {x} {y}"),
                    "push_left" => assert!(y > 2.0 && x.abs() < y, "seed {seed}: {x} {y}"),
                    "push_right" => assert!(y < -2.0 && x.abs() < -y, "seed {seed}: {x} {y}"),
                    other => panic!("seed {seed}: matched to {other}"),
                }
            }
        }
        figure_pair(dir.path(), &format!("push-seed{seed}-fig3a"));
        assert!(dir.path().join(format!("push-seed{seed}.json")).exists());
        assert!(
            !dir.path().join(format!("push-seed{seed}.mcap")).exists(),
            "--no-log"
        );
    }
    assert!(correct >= 9, "all 90 labelled on only {correct}/10 seeds");
    assert_eq!(u(&v["distribution"]["all_correct"]), correct as u64);
}

fn hands(it: &Value) -> Option<u64> {
    it["hands"].as_u64()
}

#[test]
fn the_lift_switches_to_two_hands_and_stays_there_on_at_least_9_of_10_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let v = sweep_of_ten("lift", dir.path());
    let results = v["results"].as_array().expect("per-seed results");
    assert_eq!(results.len(), 10);
    let mut paper = 0;
    for r in results {
        let seed = u(&r["seed"]);
        assert_eq!(r["experiment"], "lift");
        assert_eq!(u(&r["demonstrations"]), 25);
        let its = r["iterations"].as_array().unwrap();
        assert_eq!(its.len(), 40, "seed {seed}: 40 iterations");
        for (k, it) in its.iter().enumerate() {
            assert_eq!(u(&it["i"]), k as u64 + 1);
            let m = it["forward_model"].as_str().unwrap();
            assert!(m == "human" || m == "robot", "seed {seed}: {m}");
            assert!(f(&it["log_prior"]) <= 0.0 && f(&it["log_forward"]) <= 0.0);
            assert!(it["success"].is_boolean());
        }
        // The prior favours one-handed lifting: the first attempt is one-handed, on P_h.
        let first = &its[0];
        let starts_one_handed = hands(first) == Some(1) && first["forward_model"] == "human";
        // The switch as the issue defines it, recomputed from the table.
        let last_not_two = its.iter().rposition(|it| hands(it) != Some(2));
        let switch = match last_not_two {
            None => Some(1),
            Some(k) if k + 1 < its.len() => Some(k as u64 + 2),
            Some(_) => None,
        };
        assert_eq!(r["switch_iteration"].as_u64(), switch, "seed {seed}");
        let last10 = its[30..].iter().filter(|it| hands(it) == Some(2)).count();
        assert_eq!(u(&r["last10_two_handed"]), last10 as u64);
        // Success is measured: the one-handed lift never gets the box up, and the
        // two-handed one mostly does.
        for it in its {
            if hands(it) == Some(1) {
                assert_eq!(
                    it["success"], false,
                    "seed {seed}: a one-handed success {it}"
                );
            }
        }
        let two: Vec<&Value> = its.iter().filter(|it| hands(it) == Some(2)).collect();
        let two_ok = two.iter().filter(|it| it["success"] == true).count();
        assert!(
            two_ok * 10 >= two.len() * 8,
            "seed {seed}: {two_ok}/{}",
            two.len()
        );
        // Why it switched (§III-B): once n_r > n_h for the one-handed action, it is scored
        // with P_r, which has seen only failures.
        if let Some(s) = switch {
            let at = &its[s as usize - 1];
            let prev = &its[s as usize - 2];
            if hands(prev) == Some(1) {
                let a = u(&prev["action"]);
                let term = at["terms"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|t| u(&t["action"]) == a)
                    .expect("the one-handed action is still scored");
                assert_eq!(term["forward_model"], "robot", "seed {seed}: {term}");
            }
        }
        if starts_one_handed && switch.is_some() && last10 >= 6 {
            paper += 1;
        }
        for fig in ["fig4a", "fig4b", "fig3b"] {
            figure_pair(dir.path(), &format!("lift-seed{seed}-{fig}"));
        }
    }
    assert!(paper >= 9, "the paper's result on only {paper}/10 seeds");

    // One seed alone (one job) gives the same table as in the sweep: deterministic, and
    // independent of what ran beside it.
    // With the log: the MCAP holds the run.
    let alone_dir = tempfile::tempdir().unwrap();
    let alone_out = alone_dir.path().display().to_string();
    let alone = json(&run_ok(&[
        "experiment",
        "lift",
        "--seed",
        "3",
        "--json",
        "--out",
        &alone_out,
    ]));
    let swept = results.iter().find(|r| u(&r["seed"]) == 3).unwrap();
    assert_eq!(alone["iterations"], swept["iterations"]);
    assert_eq!(alone["actions"], swept["actions"]);
    // The lab time simulated is part of the result (its speed is `sim_s / wall_s`): the same
    // for a seed however it ran, and 25 demonstrations plus 40 attempts of several seconds.
    assert_eq!(alone["sim_s"], swept["sim_s"]);
    let sim_s = f(&alone["sim_s"]);
    assert!((200.0..800.0).contains(&sim_s), "sim_s {sim_s}");
    assert!(f(&alone["wall_s"]) > 0.0);
    let log = alone_dir.path().join("lift-seed3.mcap");
    let bytes = std::fs::read(&log).expect("the MCAP log");
    assert!(
        bytes.starts_with(b"\x89MCAP0\r\n"),
        "{} is not MCAP",
        log.display()
    );
}

#[test]
fn two_instructors_at_two_speeds_are_one_action_deterministically() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().display().to_string();
    let a = json(&run_ok(&[
        "experiment",
        "instructors",
        "--seed",
        "5",
        "--json",
        "--out",
        &out_dir,
    ]));
    assert_eq!(a["experiment"], "instructors");
    assert_eq!(u(&a["demonstrations"]), 4);
    assert_eq!(a["same_action"], true, "{a}");
    let paths = a["paths"].as_array().unwrap();
    let mut who: Vec<(String, f64)> = paths
        .iter()
        .map(|p| {
            (
                p["instructor"].as_str().unwrap().to_string(),
                f(&p["speed_factor"]),
            )
        })
        .collect();
    who.sort_by(|x, y| x.partial_cmp(y).unwrap());
    assert_eq!(
        who,
        vec![
            ("ana".into(), 0.85),
            ("ana".into(), 1.15),
            ("ben".into(), 0.85),
            ("ben".into(), 1.15)
        ]
    );
    for p in paths {
        // A left-to-right path: starts in state 1, never goes back, covers every frame.
        let runs = p["runs"].as_array().unwrap();
        assert_eq!(u(&runs[0][0]), 1, "{p}");
        let states: Vec<u64> = runs.iter().map(|r| u(&r[0])).collect();
        assert!(states.windows(2).all(|w| w[1] > w[0]), "{p}");
        let frames: u64 = runs.iter().map(|r| u(&r[1])).sum();
        assert_eq!(frames, u(&p["frames"]));
    }
    // The quicker demonstration of an instructor is the shorter one.
    for name in ["ana", "ben"] {
        let len = |s: f64| {
            paths
                .iter()
                .find(|p| p["instructor"] == name && f(&p["speed_factor"]) == s)
                .map(|p| u(&p["frames"]))
                .unwrap()
        };
        assert!(len(1.15) < len(0.85), "{name}");
    }
    figure_pair(dir.path(), "instructors-seed5-fig5");
    assert!(dir.path().join("instructors-seed5.mcap").exists());
    assert!(dir.path().join("instructors-seed5.json").exists());

    // The same seed again: the same result.
    let b = json(&run_ok(&[
        "experiment",
        "instructors",
        "--seed",
        "5",
        "--json",
    ]));
    assert_eq!(a["paths"], b["paths"]);
}

#[test]
fn bad_experiment_arguments_are_refused_clearly() {
    let out = hoapimit()
        .args(["experiment", "lift", "--seeds", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--seeds"));
    let out = hoapimit()
        .args(["experiment", "push", "--scene", "no/such/scene.json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no/such/scene.json"), "{err}");
}
