//! Shared harness of the retarget integration tests: the shipped clips and mapping.

#![allow(dead_code)] // reason: each test binary uses a different subset of the harness

use std::path::PathBuf;

use retarget::{Bvh, MappingConfig, Retargeter};
use vocabulary::{Dof, JointLimits, NUM_DOF};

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

/// The HOAP-2's joint limits as its URDF (`assets/hoap2.urdf`, the robot's one definition,
/// which the simulator's model reads too) gives them: `<limit lower upper>` of each DOF's
/// joint.
pub(crate) fn urdf_limits() -> JointLimits {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/hoap2.urdf");
    let text = std::fs::read_to_string(&path).expect("assets/hoap2.urdf");
    let attr = |tag: &str, name: &str| -> f64 {
        let at = tag.find(&format!("{name}=\"")).expect("limit attribute") + name.len() + 2;
        let end = tag[at..].find('"').expect("closing quote");
        tag[at..at + end].parse().expect("a number")
    };
    let (mut lower, mut upper) = ([0.0; NUM_DOF], [0.0; NUM_DOF]);
    for d in Dof::ALL {
        let joint = text
            .find(&format!("<joint name=\"{}\"", d.name()))
            .unwrap_or_else(|| panic!("joint {} in the URDF", d.name()));
        let limit = joint + text[joint..].find("<limit ").expect("a <limit>");
        let tag = &text[limit..limit + text[limit..].find("/>").expect("limit ends")];
        lower[d.index()] = attr(tag, "lower");
        upper[d.index()] = attr(tag, "upper");
    }
    JointLimits::new(lower, upper).expect("the URDF's limits are intervals")
}

/// A retargeter for the clip with the shipped cgspeed mapping and the URDF's limits.
pub(crate) fn retargeter(bvh: &Bvh) -> Retargeter {
    let config = MappingConfig::cmu_cgspeed().expect("shipped mapping parses");
    Retargeter::for_skeleton(bvh.skeleton(), &config, urdf_limits())
        .expect("mapping fits the skeleton")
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
