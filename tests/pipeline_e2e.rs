//! End-to-end scenarios of the real-time pipeline (issue 6): the `hoapimit` binary with its
//! nodes on real iceoryx2 services, as threads and as separate processes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use serde_json::Value;

mod common;

use common::{hoapimit, json, run_ok};

fn prefix(stem: &str) -> String {
    format!("e2e{stem}-{}", std::process::id())
}

fn path(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}

/// A short session: 4 lifts watched (one-handed twice as often), then 6 robot attempts.
fn short_session(dir: &Path, extra: &[&str]) -> Output {
    let db = path(dir, "live.db");
    let mut args = vec![
        "session",
        "--fast",
        "--demos",
        "4",
        "--iterations",
        "6",
        "--json",
        "--db",
        &db,
    ];
    args.extend_from_slice(extra);
    run_ok(&args)
}

#[test]
fn record_then_replay_gives_a_byte_identical_database_and_bad_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let log = path(dir.path(), "live.mcap");
    let p = prefix("rec");
    let live = json(&short_session(
        dir.path(),
        &["--record", &log, "--prefix", &p],
    ));
    assert_eq!(live["attempts"], 6);

    // Every command of the session (watching, then playbacks of the robot's attempts) moves
    // each DOF by at most its URDF velocity × dt (issue 15), resets aside.
    {
        use pipeline::COMMAND_RESET_WORLD;
        let commands = common::robot_commands(Path::new(&log));
        let max_step = 5.0 / 120.0; // assets/hoap2.urdf: velocity="5" on every DOF
        for w in commands.windows(2) {
            if w[1].flags & COMMAND_RESET_WORLD == 0 {
                for i in 0..9 {
                    let step = (w[1].joints[i] - w[0].joints[i]).abs();
                    assert!(step <= max_step * (1.0 + 1e-9), "DOF {i} stepped {step}");
                }
            }
        }
    }

    let replayed = path(dir.path(), "replayed.db");
    let out = json(&run_ok(&["replay", &log, "--db", &replayed, "--json"]));
    assert_eq!(out["attempts"], 6);
    assert_eq!(out["iterations"], live["iterations"]);
    let a = std::fs::read(dir.path().join("live.db")).unwrap();
    let b = std::fs::read(&replayed).unwrap();
    assert!(
        a == b,
        "replay produced a different database ({} vs {} bytes)",
        a.len(),
        b.len()
    );

    // The recording has the Foxglove channels with the sim's links and the Fig. 6 boxes.
    let summary = pipeline::record::LogSummary::read(Path::new(&log)).unwrap();
    for (channel, schema) in [
        ("/tf", "foxglove.FrameTransforms"),
        ("/scene", "foxglove.SceneUpdate"),
        ("/robot/joint_states", "foxglove.JointStates"),
        ("/teacher/joint_states", "foxglove.JointStates"),
    ] {
        let c = summary
            .channels
            .get(channel)
            .unwrap_or_else(|| panic!("{channel} missing"));
        assert_eq!(c.schema_name, schema);
        assert!(c.messages > 0, "{channel} is empty");
    }

    // An independent reader (the Python `mcap` package, installed by .ci/run) reads the same
    // session recording: every channel with the message count our reader found, the Foxglove
    // schemas, each JSON message's timestamp equal to its log time, raw records of the right
    // size. Skips loudly if python3 or the package is missing.
    let expected: serde_json::Map<String, Value> = summary
        .channels
        .iter()
        .map(|(topic, c)| (topic.clone(), Value::from(c.messages)))
        .collect();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/pipeline/tests/check_mcap.py");
    match Command::new("python3")
        .arg(&script)
        .arg(&log)
        .arg(Value::Object(expected).to_string())
        .output()
    {
        Ok(o) if o.status.code() == Some(3) => {
            eprintln!(
                "SKIPPED the independent MCAP reader check: python package `mcap` is not installed"
            );
        }
        Ok(o) => assert!(
            o.status.success(),
            "python mcap reader rejected the session log: {}",
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => eprintln!("SKIPPED the independent MCAP reader check: cannot run python3 ({e})"),
    }

    // A log cut in half (a crash) replays its intact prefix and says so, naming the file;
    // one with nothing readable is an error that names it; so is a corrupt database.
    let bytes = std::fs::read(&log).unwrap();
    let cut = path(dir.path(), "cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = hoapimit()
        .args(["replay", &cut, "--db", &path(dir.path(), "x.db")])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("cut.mcap") && err.contains("intact prefix"),
        "{err}"
    );
    let head = path(dir.path(), "head.mcap");
    std::fs::write(&head, &bytes[..200.min(bytes.len())]).unwrap();
    let out = hoapimit()
        .args(["replay", &head, "--db", &path(dir.path(), "y.db")])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("head.mcap"));

    let bad_db = path(dir.path(), "bad.db");
    let mut db = a.clone();
    let mid = db.len() / 2;
    db[mid] ^= 0x5a;
    std::fs::write(&bad_db, &db).unwrap();
    let out = hoapimit()
        .args(["imitate", "--fast", "--iterations", "1", "--db", &bad_db])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.db"), "{err}");
}

#[test]
fn watch_then_imitate_in_separate_processes_continues_the_same_database() {
    let dir = tempfile::tempdir().unwrap();
    let db = path(dir.path(), "model.db");
    let p = prefix("proc");
    let watched = json(&run_ok(&[
        "watch",
        "--fast",
        "--processes",
        "--demos",
        "4",
        "--json",
        "--db",
        &db,
        "--prefix",
        &p,
    ]));
    assert_eq!(watched["attempts"], 0);
    assert!(watched["actions_found"].as_u64().unwrap() >= 2, "{watched}");
    let imitated = json(&run_ok(&[
        "imitate",
        "--fast",
        "--processes",
        "--iterations",
        "6",
        "--json",
        "--db",
        &db,
        "--prefix",
        &p,
    ]));
    // Nothing watched was lost between the two runs (§IV-B: no penalty for switching).
    assert_eq!(imitated["actions_found"], watched["actions_found"]);
    assert_eq!(imitated["demonstrations"], watched["demonstrations"]);
    let it = imitated["iterations"].as_array().unwrap();
    assert_eq!(it.len(), 6);
    // §III-B: the forward model is P_h while n_h ≥ n_r, else P_r.
    for r in it {
        let (nh, nr) = (
            r["n_human"].as_u64().unwrap(),
            r["n_robot"].as_u64().unwrap(),
        );
        let expected = if nh >= nr { "human" } else { "robot" };
        assert_eq!(r["forward_model"], expected, "{r}");
    }
    // The prior favours the action demonstrated most; the robot's small hand fails with it
    // and it moves on to another action once P_r has more samples than P_h.
    let first = it[0]["action"].clone();
    assert!(
        it.iter()
            .filter(|r| r["action"] == first)
            .all(|r| r["success"] == false)
    );
    let switch = imitated["switch_iteration"]
        .as_u64()
        .expect("the robot switched action");
    assert!(it[switch as usize - 1]["success"] == true, "{imitated}");

    // The same two steps as threads of one process give the same bytes.
    let db2 = path(dir.path(), "threads.db");
    run_ok(&["watch", "--fast", "--demos", "4", "--db", &db2]);
    run_ok(&["imitate", "--fast", "--iterations", "6", "--db", &db2]);
    assert!(std::fs::read(&db).unwrap() == std::fs::read(&db2).unwrap());
}

/// Pids of `hoapimit node NAME` processes whose parent is `parent`.
fn node_pid(parent: u32, name: &str) -> Option<u32> {
    for entry in std::fs::read_dir("/proc").ok()? {
        let entry = entry.ok()?;
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmdline) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
            continue;
        };
        let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
        let is_node = args.len() >= 3 && args[1] == b"node" && args[2] == name.as_bytes();
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        let ppid = stat
            .rsplit(')')
            .next()
            .and_then(|rest| rest.split_whitespace().nth(1))
            .and_then(|p| p.parse::<u32>().ok());
        if is_node && ppid == Some(parent) {
            return Some(pid);
        }
    }
    None
}

#[test]
fn killing_a_node_process_stops_the_run_clearly_and_a_rerun_needs_no_cleanup() {
    let dir = tempfile::tempdir().unwrap();
    let p = prefix("kill");
    let db = path(dir.path(), "k.db");
    let child = hoapimit()
        .args([
            "session",
            "--fast",
            "--processes",
            "--demos",
            "25",
            "--prefix",
            &p,
            "--db",
            &db,
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut robot = None;
    for _ in 0..600 {
        robot = node_pid(child.id(), "robot");
        if robot.is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let robot = robot.expect("the robot node process started");
    std::thread::sleep(Duration::from_millis(1500)); // mid-run: the teacher is demonstrating
    let killed = Command::new("kill")
        .args(["-9", &robot.to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    assert!(
        !out.status.success(),
        "the run must not pretend it finished"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("\"robot\"") && err.contains("SIGKILL"),
        "{err}"
    );
    common::assert_says_each_thing_once(&common::error_text(&out), None);

    // Same prefix again, no manual cleanup: the dead node's shared memory is cleaned at start.
    let out = json(&run_ok(&[
        "session",
        "--fast",
        "--processes",
        "--demos",
        "4",
        "--iterations",
        "2",
        "--json",
        "--prefix",
        &p,
        "--db",
        &path(dir.path(), "again.db"),
    ]));
    assert_eq!(out["attempts"], 2);
}

const SAVE_LOOP: &str = "HOAPIMIT_TEST_SAVE_LOOP";

/// Helper process for the test below: saves two different models to one file, alternately,
/// until killed.
#[test]
#[ignore = "helper process of kill_during_a_model_save_leaves_a_loadable_database"]
fn save_loop_child() {
    let Ok(spec) = std::env::var(SAVE_LOOP) else {
        return;
    };
    let (a, target) = spec.split_once('|').expect("A|TARGET");
    let a = imitation::Model::load(a).expect("model A");
    let b = imitation::Model::new(a.config().clone()).expect("model B");
    loop {
        a.save(target).expect("save A");
        b.save(target).expect("save B");
    }
}

#[test]
fn kill_during_a_model_save_leaves_a_loadable_database() {
    let dir = tempfile::tempdir().unwrap();
    let a = path(dir.path(), "a.db");
    run_ok(&["watch", "--fast", "--demos", "3", "--db", &a]);
    let model_a = imitation::Model::load(&a).unwrap();
    let images = [
        model_a.to_bytes().unwrap(),
        imitation::Model::new(model_a.config().clone())
            .unwrap()
            .to_bytes()
            .unwrap(),
    ];
    let target: PathBuf = dir.path().join("target.db");
    for round in 0..8u64 {
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args(["--ignored", "--exact", "save_loop_child", "--nocapture"])
            .env(SAVE_LOOP, format!("{a}|{}", target.display()))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Let it get into its loop, then kill it at a different moment each round.
        std::thread::sleep(Duration::from_millis(300 + 37 * round));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        if !target.exists() {
            continue; // killed before its first save completed: nothing to check yet
        }
        let loaded = imitation::Model::load(&target).expect("a loadable database after kill -9");
        let bytes = loaded.to_bytes().unwrap();
        assert!(
            images.contains(&bytes),
            "round {round}: the database is neither the old nor the new model"
        );
    }
    assert!(target.exists(), "no save ever completed");
}

/// A run recorded in real time (capture times from the wall clock, not the fast epoch)
/// replays to the same database: the replay's flow control starts at the log's first frame
/// (it used to wait for a learner that could not start, and hung).
#[test]
fn a_real_time_recording_replays_to_the_same_database() {
    let dir = tempfile::tempdir().unwrap();
    let db = path(dir.path(), "rt.db");
    let log = path(dir.path(), "rt.mcap");
    let p = prefix("rt");
    run_ok(&[
        "watch", "--demos", "1", "--db", &db, "--record", &log, "--prefix", &p,
    ]);
    let replayed = path(dir.path(), "rt-replayed.db");
    run_ok(&["replay", &log, "--db", &replayed]);
    assert!(
        std::fs::read(&db).unwrap() == std::fs::read(&replayed).unwrap(),
        "the replay of a real-time recording differs from the live database"
    );
}
