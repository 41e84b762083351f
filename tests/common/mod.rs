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
