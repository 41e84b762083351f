//! Shared set-up for the scenario tests: the lab scene, the model, and the "HMM-like"
//! replay of a demonstration on the robot.
#![allow(dead_code)] // each test binary uses a different part of the harness

use sim::testing::bin_means;
use sim::{
    CollisionGuard, Demonstration, PlaybackConfig, PlaybackResult, RobotModel, Scene, Teacher,
    World, play_action,
};

pub(crate) fn lab() -> (Scene, RobotModel) {
    let scene = Scene::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/scenes/lab.json"
    ))
    .expect("lab scene");
    let model = RobotModel::from_urdf_file(scene.urdf_path()).expect("HOAP-2 URDF");
    (scene, model)
}

/// States per action, as the paper's left-to-right HMMs (§II-A).
pub(crate) const STATES: usize = 10;

/// Replay a demonstration on the robot the way imitate mode does: 10 state means (equal
/// time bins of the joint trajectory, which is how the HMMs are initialised), linearly
/// interpolated, guard-checked, from the robot's rest pose and a freshly reset box.
pub(crate) fn replay(
    world: &mut World,
    guard: &CollisionGuard,
    demo: &Demonstration,
) -> PlaybackResult {
    let (waypoints, durations) =
        bin_means(&demo.joint_trajectory(), STATES, world.frame_dt()).expect("bins");
    world.reset().expect("reset");
    let origin = world.robot_origin();
    play_action(
        world,
        guard,
        &waypoints,
        &durations,
        &origin,
        &PlaybackConfig::default(),
    )
    .expect("playback")
}

/// The robot lifted the box: it rose at least 5 cm (a quarter of the way to the robot's
/// chest), is held off the table at the end, and no target was blocked.
pub(crate) fn robot_lifted(r: &PlaybackResult) -> bool {
    r.final_object[2] - r.start_object[2] > 0.05 && !r.failed_by_collision
}

/// The box's displacement in the teacher's base frame (metres, unscaled), start → end.
pub(crate) fn teacher_displacement(teacher: &Teacher, demo: &Demonstration) -> [f64; 3] {
    let base = *teacher.origin().pose();
    let a = (base.inverse() * demo.object_start()).translation.vector;
    let b = (base.inverse() * demo.object_end()).translation.vector;
    [b.x - a.x, b.y - a.y, b.z - a.z]
}
