//! Adaptation end to end (issue 14): `hoapimit experiment offsets` through the real pipeline
//! (the teacher's demonstrations learned by the nodes, hand offsets included), then the robot
//! acting on boxes placed up to 5 cm from the teacher's start, blind beside adapted; and
//! `--adapt off` reproducing the results from before adaptation existed.

use serde_json::Value;

mod common;

use common::{f, json, run_ok, u};

/// One attempt per cell (the study uses 20; one keeps CI short and still plays 200
/// adapted and 200 blind attempts over the grid).
#[test]
fn adapted_pushes_succeed_where_blind_ones_fall_off() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().display().to_string();
    let v = json(&run_ok(&[
        "experiment",
        "offsets",
        "--attempts",
        "1",
        "--jobs",
        "2",
        "--json",
        "--out",
        &out,
        "--no-log",
    ]));
    assert_eq!(v["experiment"], "offsets");
    assert_eq!(u(&v["seed"]), 1);
    let cells = v["cells"].as_array().expect("cells");
    assert_eq!(cells.len(), 4 * 25, "four actions on a 5 × 5 grid");
    let keys = [
        "action",
        "dx_cm",
        "dy_cm",
        "attempts",
        "blind_successes",
        "adapted_successes",
        "fallbacks",
        "contact_error_mm",
    ];
    for c in cells {
        let obj = c.as_object().expect("a cell is an object");
        assert_eq!(obj.len(), keys.len(), "{c}");
        for k in keys {
            assert!(obj.contains_key(k), "{k} missing in {c}");
        }
        assert_eq!(u(&c["attempts"]), 1);
        for k in ["blind_successes", "adapted_successes", "fallbacks"] {
            assert!(u(&c[k]) <= 1, "{c}");
        }
        let (dx, dy) = (f(&c["dx_cm"]), f(&c["dy_cm"]));
        assert!(
            [-5.0, -2.5, 0.0, 2.5, 5.0].contains(&dx) && [-5.0, -2.5, 0.0, 2.5, 5.0].contains(&dy)
        );
    }
    // Every action was learned with hand offsets.
    for a in v["actions"].as_array().expect("actions") {
        assert_eq!(a["has_offsets"], true, "{a}");
        assert_eq!(u(&a["demonstrations"]), 10, "{a}");
    }
    // The pushes to the side: adapted replay succeeds at least as often as blind replay over
    // the grid, and on the far side of each push's hand (where blind replay falls off) more
    // often.
    let sum = |action: &str, key: &str, pick: &dyn Fn(&Value) -> bool| -> u64 {
        cells
            .iter()
            .filter(|c| c["action"] == action && pick(c))
            .map(|c| u(&c[key]))
            .sum()
    };
    let all = |_: &Value| true;
    for push in ["push_left", "push_right"] {
        let (b, a) = (
            sum(push, "blind_successes", &all),
            sum(push, "adapted_successes", &all),
        );
        assert!(a >= b, "{push}: adapted {a} < blind {b}");
        assert!(a >= 23, "{push}: adapted {a}/25");
    }
    let far_left = |c: &Value| f(&c["dy_cm"]) == -5.0;
    assert!(
        sum("push_left", "adapted_successes", &far_left)
            > sum("push_left", "blind_successes", &far_left),
        "push_left from a box 5 cm to the robot's right"
    );
    // Contact errors are measured for adapted plays, in mm.
    let errors: Vec<f64> = cells
        .iter()
        .filter(|c| c["action"] == "push_left" && !c["contact_error_mm"].is_null())
        .map(|c| f(&c["contact_error_mm"]))
        .collect();
    assert!(!errors.is_empty() && errors.iter().all(|e| (0.0..200.0).contains(e)));
    let png = dir.path().join("offsets-seed1.png");
    assert!(
        std::fs::read(&png).is_ok_and(|b| b.starts_with(b"\x89PNG")),
        "{}",
        png.display()
    );
    assert!(dir.path().join("offsets-seed1.json").exists());
}

/// `--adapt off` is the system before adaptation: the multistep experiment's JSON for seed 1
/// is the one saved before issue 14 (`tests/data/multistep-seed1-blind.json`, from commit
/// 58dc3c2), but for its wall time.
#[test]
fn adapt_off_reproduces_the_results_from_before_adaptation() {
    let got = json(&run_ok(&[
        "experiment",
        "multistep",
        "--seed",
        "1",
        "--adapt",
        "off",
        "--json",
    ]));
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/multistep-seed1-blind.json"
    );
    let want: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let strip = |mut v: Value| {
        v.as_object_mut().unwrap().remove("wall_s");
        v
    };
    assert_eq!(strip(got), strip(want));
}
