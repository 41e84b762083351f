//! The cost of adapting an action to the box (issue 14), on the HOAP-2 of the shipped lab:
//! the IK of one HMM state as the adaptation runs it (both hands, joint limits, the waist's
//! mobility, the posture and orientation pulls), and a whole action's adaptation — every
//! state's IK, then the runtime's choice with the collision guard over every adapted state
//! and the interpolated path — which happens once per attempt, never in the frame loop.
//! The p99 of the single-state IK is printed beside criterion's estimates.

use std::hint::black_box;

use criterion::{Criterion, criterion_group};
use imitation::kinematics::nalgebra::Point3;
use imitation::kinematics::{Target, solve};
use imitation::{ActionOffsets, Body, BoxPose, HandStats, StateOffsets, adapt};
use vocabulary::{ActionId, Joints};

/// The lab, its robot and the learner's body of it.
fn lab() -> (sim::Scene, sim::RobotModel, Body) {
    let scene = sim::Scene::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/scenes/lab.json"
    ))
    .expect("scene");
    let model = sim::RobotModel::from_urdf_file(scene.urdf_path()).expect("urdf");
    let body = runtime::body(&scene, &model).expect("body");
    (scene, model, body)
}

/// Both hands on the sides of the box (a two-handed grip), within the limits.
const HUG: Joints = [0.0, 0.45, 0.04, 1.51, -0.48, 0.45, -0.04, -1.51, -0.48];

/// A ten-state action from `rest` into the grip, its hands box-relative from the fourth
/// state on (weights ramping in before), with offsets measured at the box's start.
fn action(body: &Body, rest: &Joints) -> (imitation::hmm::ReplayPlan, ActionOffsets) {
    let n = 10;
    let reference = body.box_pose(&[0.0; 9]);
    let t = reference.isometry();
    let mut waypoints = Vec::new();
    let mut states = Vec::new();
    for k in 0..n {
        let a = k as f64 / (n - 1) as f64;
        let q: Joints = std::array::from_fn(|i| rest[i] + a.min(0.7) / 0.7 * (HUG[i] - rest[i]));
        let hands = body.hands(&q);
        let weight = (k as f64 / 3.0).min(1.0);
        let stats = |h: usize| {
            let b = t.inverse_transform_point(&hands[h]);
            HandStats {
                box_mean: [b.x, b.y, b.z],
                box_spread_m: 0.005,
                body_mean: [hands[h].x, hands[h].y, hands[h].z],
                body_spread_m: 0.005,
                distance_m: 0.0,
                relevance: weight,
                weight,
            }
        };
        waypoints.push(q.to_vec());
        states.push(StateOffsets {
            frames: 30,
            hands: [stats(0), stats(1)],
        });
    }
    let plan = imitation::hmm::ReplayPlan {
        waypoints,
        durations_s: vec![0.25; n],
    };
    let offsets = ActionOffsets {
        action: ActionId(0),
        demonstrations: 10,
        reference,
        states,
    };
    (plan, offsets)
}

/// Today's box: 3 cm to the robot's left, 2 cm further away, turned 5°.
fn moved(body: &Body) -> BoxPose {
    let mut s = [0.0; 9];
    s[0] = 0.02;
    s[1] = 0.03;
    s[5] = 5f64.to_radians();
    body.box_pose(&s)
}

fn benches(c: &mut Criterion) {
    let (scene, model, body) = lab();
    let guard = sim::CollisionGuard::new(&model);
    let rest = scene.robot.rest_pose;
    let (plan, offsets) = action(&body, &rest);
    let now = moved(&body);

    // One state: the grip, both hands moved with the box.
    let adapted = adapt(&body, &offsets, &plan, &now).expect("adapt");
    let k = 8;
    let mean: Joints = plan.waypoints[k].as_slice().try_into().expect("9 values");
    let targets = [0, 1].map(|h| {
        (
            &body.chains()[h],
            Target {
                point: body.points()[h],
                goal: Point3::from(adapted.states[k].targets[h]),
                orientation: Some(body.chains()[h].frame(&mean).rotation),
            },
        )
    });
    let s = solve(&targets, body.limits(), &mean, &mean, body.ik()).expect("ik");
    println!(
        "adapt_ik_one_state: {} iterations, {:.3} mm left; whole action: {} iterations, \
         {:.3} mm worst, shift {:.1} mm",
        s.iterations,
        s.error_m * 1e3,
        adapted.iterations(),
        adapted.error_m * 1e3,
        adapted.shift_m * 1e3
    );
    p99(|| {
        black_box(solve(&targets, body.limits(), &mean, &mean, body.ik()).expect("ik"));
    });
    c.bench_function("adapt_ik_one_state", |b| {
        b.iter(|| solve(black_box(&targets), body.limits(), &mean, &mean, body.ik()).expect("ik"))
    });
    c.bench_function("adapt_whole_action_with_guard", |b| {
        b.iter(|| {
            let a = adapt(&body, &offsets, black_box(&plan), &now).expect("adapt");
            runtime::adaptation::choose(
                true,
                &plan,
                Some(&a),
                Some(&offsets),
                &rest,
                scene.frame_dt(),
                &guard,
            )
            .expect("choice")
        })
    });
}

/// Prints the median and the 99th percentile of `f` over 20 000 timed calls.
// Benchmarks are the one place outside the binary that reads the wall clock.
#[allow(clippy::disallowed_methods)]
fn p99(mut f: impl FnMut()) {
    let mut t = Vec::with_capacity(20_000);
    for _ in 0..2_000 {
        f();
    }
    for _ in 0..20_000 {
        let s = std::time::Instant::now();
        f();
        t.push(s.elapsed().as_secs_f64());
    }
    t.sort_by(f64::total_cmp);
    println!(
        "adapt_ik_one_state: median {:.2} µs, p99 {:.2} µs (20 000 calls)",
        t[t.len() / 2] * 1e6,
        t[t.len() * 99 / 100] * 1e6
    );
}

criterion_group! {
    name = group;
    config = Criterion::default().sample_size(50);
    targets = benches
}

fn main() {
    group();
    Criterion::default().configure_from_args().final_summary();
}
