//! End to end: `hoapimit cluster` on the shipped push90 dataset (the paper's 90 push
//! demonstrations, Fig. 3a) finds the three actions and labels every sequence.

use std::process::Command;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/hmm");

fn hoapimit(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hoapimit"))
        .args(args)
        .output()
        .expect("run hoapimit")
}

#[test]
fn cluster_json_reports_three_actions_and_all_ninety_labels() {
    let out = hoapimit(&[
        "cluster",
        &format!("{DATA}/push90.csv"),
        "--labels",
        &format!("{DATA}/push90.labels.csv"),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["actions"], 3);
    assert_eq!(v["sequences"], 90);
    assert_eq!(v["labels"].as_object().expect("labels").len(), 90);
    assert_eq!(v["agreement"]["labelled_correctly"], 90);
    assert_eq!(v["agreement"]["purity"], 1.0);
    assert!(v["wall_s"].as_f64().expect("wall_s") > 0.0);
    let steps = v["steps"].as_array().expect("steps");
    assert_eq!(steps.iter().filter(|s| s["created"] == true).count(), 3);
    assert!(
        steps
            .iter()
            .all(|s| s["own_per_frame_ll"].as_f64().is_some_and(f64::is_finite))
    );
}

#[test]
fn hmmlearn_preset_matches_the_python_run_labels() {
    let out = hoapimit(&[
        "cluster",
        &format!("{DATA}/push90.csv"),
        "--hmmlearn",
        "--json",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let reference: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{DATA}/cluster_push90_eps0.json")).unwrap(),
    )
    .unwrap();
    for (seq, action) in reference["assignment"].as_object().unwrap() {
        assert_eq!(v["labels"][seq], *action, "seq {seq}");
    }
}

#[test]
fn a_huge_epsilon_makes_every_sequence_its_own_action() {
    let out = hoapimit(&[
        "cluster",
        &format!("{DATA}/push90.csv"),
        "--epsilon",
        "1e9",
        "--states",
        "3",
        "--iterations",
        "2",
        "--json",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["actions"], 90);
}

#[test]
fn malformed_csv_is_reported_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.csv");
    std::fs::write(&path, "seq,t,q0,q1\n0,0,0.1,0.2\n0,1,0.1,oops\n").unwrap();
    let out = hoapimit(&["cluster", path.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 3") && err.contains("bad.csv"), "{err}");
    let missing = hoapimit(&["cluster", "/nonexistent/file.csv"]);
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent/file.csv"));
}
