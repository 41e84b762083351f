//! The workspace's layering, checked on the manifests (what `cargo tree` would show, without
//! running cargo): algorithm crates use no physics, IPC, network, log format or runtime;
//! `pipeline` uses no algorithm crate; nothing below the binary depends on `runtime` but the
//! binary itself.

use std::collections::BTreeSet;

const ALGORITHMS: [&str; 6] = [
    "hmm",
    "kinematics",
    "sparse-histogram",
    "bayes-selector",
    "retarget",
    "imitation",
];

/// The names in the `[dependencies]` table of `crates/<name>/Cargo.toml`.
fn dependencies(name: &str) -> BTreeSet<String> {
    let path = format!("{}/crates/{name}/Cargo.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut deps = BTreeSet::new();
    let mut inside = false;
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            inside = line == "[dependencies]";
            continue;
        }
        if inside && let Some((dep, _)) = line.split_once('=') {
            let dep = dep.trim();
            if !dep.is_empty() && !dep.starts_with('#') {
                deps.insert(dep.split('.').next().unwrap_or(dep).to_string());
            }
        }
    }
    deps
}

#[test]
fn algorithm_crates_use_no_physics_ipc_network_logs_or_runtime() {
    let forbidden = [
        "rapier3d",
        "parry3d",
        "rapier3d-urdf",
        "urdf-rs",
        "iceoryx2",
        "zenoh",
        "mcap",
        "sim",
        "pipeline",
        "runtime",
    ];
    for c in ALGORITHMS {
        let deps = dependencies(c);
        assert!(
            !deps.is_empty() || c == "sparse-histogram",
            "{c}: no dependencies read"
        );
        for f in forbidden {
            assert!(!deps.contains(f), "{c} depends on {f}: {deps:?}");
        }
    }
}

#[test]
fn pipeline_uses_no_algorithm_crate_and_vocabulary_uses_no_other_crate() {
    let deps = dependencies("pipeline");
    assert!(deps.contains("iceoryx2"), "{deps:?}");
    for a in ALGORITHMS.iter().chain(&["sim", "runtime"]) {
        assert!(!deps.contains(*a), "pipeline depends on {a}");
    }
    let vocabulary = dependencies("vocabulary");
    let ours = ALGORITHMS.iter().chain(&["sim", "runtime", "pipeline"]);
    for a in ours {
        assert!(!vocabulary.contains(*a), "vocabulary depends on {a}");
    }
}

#[test]
fn only_the_binary_depends_on_the_runtime() {
    for c in ALGORITHMS.iter().chain(&["sim", "pipeline", "vocabulary"]) {
        assert!(
            !dependencies(c).contains("runtime"),
            "{c} depends on runtime"
        );
    }
    assert!(dependencies("runtime").contains("pipeline"));
}
