//! The interactive mode (issue 6): the teacher's keys, here piped one per line, drive the
//! simulated teacher through the real pipeline exactly as the scripted teacher's keys do —
//! so the learner learns from them, and a recording of the run replays to the same database.

use std::io::Write;
use std::path::Path;
use std::process::{Output, Stdio};

use serde_json::Value;

mod common;

use common::hoapimit;

/// Runs `hoapimit ARGS --interactive` with `keys` on standard input.
fn with_keys(args: &[&str], keys: &str) -> Output {
    let mut child = hoapimit()
        .args(args)
        .arg("--interactive")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("hoapimit runs");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(keys.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

fn ok(out: Output) -> Value {
    assert!(
        out.status.success(),
        "hoapimit failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON summary on stdout")
}

fn path(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}

/// Watch three lifts (one-handed, two-handed, one-handed), capture the goal with the box held
/// up, imitate while 12 seconds pass, quit.
const SCRIPT: &str = "w\n1\n2\n1\ng\ni\n.\n.\n.\n.\n.\n.\n.\n.\n.\n.\n.\n.\nq\n";

#[test]
fn piped_keys_teach_and_imitate_and_the_recording_replays_to_the_same_database() {
    let dir = tempfile::tempdir().unwrap();
    let db = path(dir.path(), "keys.db");
    let log = path(dir.path(), "keys.mcap");
    let prefix = format!("keys-{}", std::process::id());
    let args = [
        "session", "--fast", "--json", "--db", &db, "--record", &log, "--prefix", &prefix,
    ];
    let live = ok(with_keys(&args, SCRIPT));
    // Three demonstrations, each bracketed by its own start/stop keys: three segments, two
    // actions (the one-handed lifts together), labelled by what the teacher was asked to do.
    assert_eq!(live["demonstrations"], 3, "{live}");
    let segments = live["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 3);
    assert_eq!(live["actions_found"], 2);
    assert_eq!(segments[0]["action"], segments[2]["action"]);
    assert_ne!(segments[0]["action"], segments[1]["action"]);
    let one_hand = live["actions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["action"] == segments[0]["action"])
        .unwrap();
    assert_eq!(one_hand["demonstrated"]["lift_one_hand"], 2);
    // The goal key captured the box held up at the end of the last lift.
    let goal = live["goal"].as_array().expect("goal captured");
    assert!(goal[2].as_f64().unwrap() > 0.05, "goal {goal:?}");
    // The robot attempted while the seconds passed; q ended the run.
    let attempts = live["attempts"].as_u64().unwrap();
    assert!(attempts >= 1, "no robot attempt in 12 s");
    assert_eq!(live["stopped_by"], "the teacher's idle key");

    // Keys are pipeline events like the scripted teacher's: replay reproduces the database.
    let replayed = path(dir.path(), "replayed.db");
    let out = ok(hoapimit()
        .args(["replay", &log, "--db", &replayed, "--json"])
        .output()
        .unwrap());
    assert_eq!(out["attempts"], attempts);
    assert_eq!(out["segments"], live["segments"]);
    let a = std::fs::read(&db).unwrap();
    let b = std::fs::read(&replayed).unwrap();
    assert!(a == b, "replay of the keyed run gave another database");

    // The same keys again give the same run — here with the other nodes as processes (the
    // keyed source stays a thread of the process that reads the keys): in fast mode time
    // passes only through keys.
    let again = path(dir.path(), "again.db");
    let prefix2 = format!("keys2-{}", std::process::id());
    let second = ok(with_keys(
        &[
            "session",
            "--fast",
            "--json",
            "--processes",
            "--db",
            &again,
            "--prefix",
            &prefix2,
        ],
        SCRIPT,
    ));
    assert_eq!(second["iterations"], live["iterations"]);
    assert!(
        std::fs::read(&again).unwrap() == a,
        "same keys, another database"
    );
}

#[test]
fn a_manual_segment_key_brackets_a_demonstration_and_end_of_input_quits() {
    let prefix = format!("keysman-{}", std::process::id());
    // s opens a segment by hand, the push is performed inside it, s closes it; no q: the end
    // of standard input quits (and the run still ends cleanly).
    let live = ok(with_keys(
        &["watch", "--fast", "--json", "--prefix", &prefix],
        "s\nf\ns\n",
    ));
    assert_eq!(live["segments"].as_array().unwrap().len(), 1, "{live}");
    assert_eq!(live["actions_found"], 1);
    assert_eq!(live["stopped_by"], "the teacher's idle key");
}

#[test]
fn a_line_that_is_not_a_key_is_named() {
    let prefix = format!("keysbad-{}", std::process::id());
    let out = with_keys(
        &["watch", "--fast", "--json", "--prefix", &prefix],
        "w\nlift\n",
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("stdin line 2") && err.contains("\"lift\""),
        "{err}"
    );
}

/// Mimic mode on a live stream (the simulated teacher driven by keys, which cannot wait for
/// the robot): the robot first ramps to the teacher's pose, then follows; every command of
/// the run moves each DOF by at most its URDF velocity × dt and is free of self-collision by
/// the brute-force check (issue 15).
#[test]
fn a_live_mimicry_ramps_first_and_every_command_is_within_the_limits() {
    use pipeline::{COMMAND_RAMP, COMMAND_RESET_WORLD, CommandMode};
    let dir = tempfile::tempdir().unwrap();
    let log = path(dir.path(), "mimic.mcap");
    let prefix = format!("keysmimic-{}", std::process::id());
    let args = [
        "session", "--fast", "--json", "--record", &log, "--prefix", &prefix,
    ];
    // Mimic, two lifts and a push followed live, quit.
    ok(with_keys(&args, "m\n1\n2\nf\n.\nq\n"));
    let commands = common::robot_commands(Path::new(&log));
    let mimic: Vec<_> = commands
        .iter()
        .filter(|c| CommandMode::from_code(c.mode) == Some(CommandMode::Mimic))
        .collect();
    assert!(mimic.len() > 300, "{} mimic commands", mimic.len());
    let ramp = mimic
        .iter()
        .take_while(|c| c.flags & COMMAND_RAMP != 0)
        .count();
    assert!(ramp >= 1, "the mimicry starts with its ramp");
    assert_eq!(
        mimic.iter().filter(|c| c.flags & COMMAND_RAMP != 0).count(),
        ramp,
        "ramp commands only at the start"
    );
    let model = sim::RobotModel::from_urdf_file(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/hoap2.urdf"),
    )
    .unwrap();
    let guard = sim::CollisionGuard::new(&model);
    let max_step = model.velocity_limits().map(|v| v / 120.0);
    for w in commands.windows(2) {
        assert!(guard.check_brute_force(&w[1].joints).unwrap().is_empty());
        if w[1].flags & COMMAND_RESET_WORLD != 0 {
            continue; // the world is reset: the robot is put back, not moved
        }
        for (i, limit) in max_step.iter().enumerate() {
            let step = (w[1].joints[i] - w[0].joints[i]).abs();
            assert!(
                step <= limit * (1.0 + 1e-9),
                "command {}: DOF {i} stepped {step} rad",
                w[1].header.sequence
            );
        }
    }
}
