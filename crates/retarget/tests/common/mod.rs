//! Shared harness of the retarget integration tests: the shipped clips and mapping.

#![allow(dead_code)] // reason: each test binary uses a different subset of the harness

use std::path::PathBuf;

use retarget::{Bvh, MappingConfig, Retargeter};

/// `assets/mocap/` of the workspace.
pub(crate) fn mocap_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/mocap")
}

/// The CMU "pick box up" clip (subject 115, trial 02), as bytes.
pub(crate) fn clip_bytes() -> Vec<u8> {
    std::fs::read(mocap_dir().join("115_02.bvh")).expect("assets/mocap/115_02.bvh")
}

/// The parsed clip.
pub(crate) fn clip() -> Bvh {
    Bvh::from_path(mocap_dir().join("115_02.bvh")).expect("clip parses")
}

/// A retargeter for the clip with the shipped cgspeed mapping.
pub(crate) fn retargeter(bvh: &Bvh) -> Retargeter {
    let config = MappingConfig::cmu_cgspeed().expect("shipped mapping parses");
    Retargeter::for_skeleton(bvh.skeleton(), &config).expect("mapping fits the skeleton")
}

/// Channel index of `joint`'s channel `k` (0-based within the joint).
pub(crate) fn channel(bvh: &Bvh, joint: &str, k: usize) -> usize {
    let j = bvh.skeleton().joint_index(joint).expect("joint exists");
    bvh.skeleton().joints()[j].first_channel() + k
}

/// Degrees → radians.
pub(crate) fn deg(d: f64) -> f64 {
    d.to_radians()
}
