//! Every error path of the command line names what is wrong once: a bad BVH, a bad
//! database, a bad MCAP log, a bad scene, a bad recording list, and a node that fails inside
//! a run. The check splits the message at ": " and "; " and refuses any part said twice (the
//! old messages repeated their cause — `nan.bvh: line 237: … is not finite: line 237: … is
//! not finite` — or the file — `loading scene lab.json: lab.json: …`).

mod common;

use common::{assert_says_each_thing_once, error_text, hoapimit};

/// Runs `hoapimit args`, expects it to fail, and returns its error text.
fn fails(args: &[&str]) -> String {
    let out = hoapimit().args(args).output().expect("hoapimit runs");
    assert!(!out.status.success(), "hoapimit {args:?} should fail");
    error_text(&out)
}

/// A copy of the shipped clip with one value of its first frame replaced, and that frame's
/// line number.
fn bvh_with(dir: &std::path::Path, value: &str) -> (String, usize) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/mocap/115_02.bvh"
    ))
    .unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let frame0 = lines
        .iter()
        .position(|l| l.starts_with("Frame Time"))
        .unwrap()
        + 1;
    let mut values: Vec<&str> = lines[frame0].split_whitespace().collect();
    values[4] = value;
    lines[frame0] = values.join(" ");
    let path = dir.join(format!("{value}.bvh"));
    std::fs::write(&path, lines.join("\n")).unwrap();
    (path.to_string_lossy().into_owned(), frame0 + 1)
}

#[test]
fn a_bad_bvh_is_named_once_with_its_line_whether_read_up_front_or_by_a_node() {
    let dir = tempfile::tempdir().unwrap();
    let (nan, line) = bvh_with(dir.path(), "nan");
    let at = format!("line {line}: value 4");
    // `mimic` reads the file before any node starts.
    let e = fails(&["mimic", "--bvh", &nan, "--fast"]);
    assert!(e.contains(&at) && e.contains("not finite"), "{e}");
    assert_says_each_thing_once(&e, Some(&nan));
    // `watch --bvh` reads it in the retarget and source nodes: the supervisor names the node.
    let p = pipeline::BusConfig::unique_prefix("errbvh");
    let e = fails(&["watch", "--bvh", &nan, "--fast", "--prefix", &p]);
    assert!(e.contains("node \"") && e.contains(&at), "{e}");
    assert_says_each_thing_once(&e, Some(&nan));
    let missing = dir.path().join("missing.bvh");
    let missing = missing.to_string_lossy();
    let e = fails(&["mimic", "--bvh", &missing]);
    assert!(e.contains("No such file"), "{e}");
    assert_says_each_thing_once(&e, Some(&missing));
}

#[test]
fn a_bad_database_fails_the_learner_node_and_is_named_once() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("bad.db");
    std::fs::write(&db, "{\"not\": \"a model\"}\n").unwrap();
    let db = db.to_string_lossy();
    let p = pipeline::BusConfig::unique_prefix("errdb");
    let e = fails(&[
        "imitate",
        "--db",
        &db,
        "--fast",
        "--iterations",
        "1",
        "--prefix",
        &p,
    ]);
    assert!(
        e.contains("node \"learner\" failed") && e.contains("not a hoapimit model"),
        "{e}"
    );
    assert_says_each_thing_once(&e, Some(&db));
}

#[test]
fn a_bad_mcap_log_is_named_once() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("bad.mcap");
    std::fs::write(&log, b"not an MCAP file at all").unwrap();
    let log = log.to_string_lossy();
    let db = dir.path().join("out.db");
    let e = fails(&["replay", "--db", &db.to_string_lossy(), &log]);
    assert!(e.contains("MCAP"), "{e}");
    assert_says_each_thing_once(&e, Some(&log));
}

#[test]
fn a_bad_scene_is_named_once_with_its_position() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("bad.json");
    std::fs::write(&scene, "{\"robot\": 3}").unwrap();
    let scene = scene.to_string_lossy();
    let p = pipeline::BusConfig::unique_prefix("errscene");
    let e = fails(&["session", "--scene", &scene, "--fast", "--prefix", &p]);
    assert!(e.contains("line 1, column 11"), "{e}");
    assert!(
        !e.contains("at line 1 column 11"),
        "the position is said twice: {e}"
    );
    assert_says_each_thing_once(&e, Some(&scene));
}

#[test]
fn a_bad_recording_list_for_cluster_is_named_once() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("bad.csv");
    std::fs::write(&csv, "not,a,header\n").unwrap();
    let csv = csv.to_string_lossy();
    let e = fails(&["cluster", &csv]);
    assert_says_each_thing_once(&e, Some(&csv));
}

#[test]
fn the_check_catches_a_repeated_cause() {
    let old = "nan.bvh: line 237: value 5 (\"nan\") is not finite: line 237: value 5 (\"nan\") \
               is not finite";
    let caught = std::panic::catch_unwind(|| assert_says_each_thing_once(old, None));
    assert!(caught.is_err());
    let twice = "loading scene lab.json: lab.json: line 1, column 2: expected value";
    let caught = std::panic::catch_unwind(|| assert_says_each_thing_once(twice, Some("lab.json")));
    assert!(caught.is_err());
}
