//! What the end-to-end tests share: running the `hoapimit` binary from the repository root.
#![allow(dead_code)] // each test binary uses a different part

use std::process::{Command, Output};

use serde_json::Value;

/// The binary under test, run from the repository root (so `assets/` resolves).
pub(crate) fn hoapimit() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hoapimit"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// Runs `hoapimit args` and fails the test with its stderr unless it succeeds.
pub(crate) fn run_ok(args: &[&str]) -> Output {
    let out = hoapimit().args(args).output().expect("hoapimit runs");
    assert!(
        out.status.success(),
        "hoapimit {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The one JSON object a `--json` run printed.
pub(crate) fn json(out: &Output) -> Value {
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

/// A JSON number the test expects as `f64`.
pub(crate) fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// A JSON number the test expects as `u64`.
pub(crate) fn u(v: &Value) -> u64 {
    v.as_u64()
        .unwrap_or_else(|| panic!("not an unsigned integer: {v}"))
}

/// The `error: …` text a failed run printed on stderr.
pub(crate) fn error_text(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr);
    let at = err
        .find("error: ")
        .unwrap_or_else(|| panic!("no error line in:\n{err}"));
    err[at + "error: ".len()..].trim().to_string()
}

/// Fails unless `message` says each of its parts once: split at ": " and "; ", no part
/// (of more than a few characters) appears twice, and `file`, if given, appears once.
pub(crate) fn assert_says_each_thing_once(message: &str, file: Option<&str>) {
    let parts: Vec<&str> = message
        .split(": ")
        .flat_map(|p| p.split("; "))
        .map(str::trim)
        .filter(|p| p.len() > 6)
        .collect();
    for (i, a) in parts.iter().enumerate() {
        for b in &parts[i + 1..] {
            assert!(a != b, "{a:?} is said twice in: {message}");
        }
    }
    if let Some(f) = file {
        assert_eq!(
            message.matches(f).count(),
            1,
            "{f} is not named once in: {message}"
        );
    }
}

/// The robot commands a recording holds, in the order the learner sent them.
pub(crate) fn robot_commands(log: &std::path::Path) -> Vec<pipeline::RobotCommand> {
    use pipeline::{AnyMessage, Topic};
    let mut commands: Vec<pipeline::RobotCommand> =
        pipeline::record::LogReader::open_topics(log, &[Topic::RobotCommand])
            .expect("the log opens")
            .read_all()
            .expect("the log reads")
            .into_iter()
            .filter_map(|m| match m.message {
                AnyMessage::RobotCommand(c) => Some(c),
                _ => None,
            })
            .collect();
    commands.sort_by_key(|c| c.header.sequence);
    commands
}
