//! Hot paths of the robot side, compared with the 120 Hz frame budget (8.33 ms):
//! one simulated frame (robot + box, all substeps) idle and while squeezing the box,
//! the teacher's world per frame of a demonstration (push, two-handed lift), one
//! collision-guard check, forward kinematics of one pose, the IK of one adapted HMM state.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group};
use sim::testing::bin_means;
use sim::{
    Action, ActionKind, ActionPlayer, CollisionGuard, Instructor, PlaybackConfig, RobotModel,
    Scene, Teacher, World,
};
use vocabulary::Joints;

const BUDGET_S: f64 = 1.0 / 120.0;

/// The shipped lab, or the scene file named by `SIM_BENCH_SCENE` (to compare physics
/// settings: substeps, solver iterations).
fn lab() -> (Scene, RobotModel) {
    let path = std::env::var_os("SIM_BENCH_SCENE").map_or_else(
        || {
            std::path::PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../assets/scenes/lab.json"
            ))
        },
        std::path::PathBuf::from,
    );
    let scene = Scene::from_file(&path).expect("scene");
    let model = RobotModel::from_urdf_file(scene.urdf_path()).expect("urdf");
    (scene, model)
}

/// The robot holding the box between its hands (a seeded two-handed lift replayed).
fn squeezing_world(scene: &Scene, model: &RobotModel) -> World {
    let mut teacher = Teacher::new(scene, model).expect("teacher");
    let demo = teacher
        .demonstrate(
            Action::plain(ActionKind::LiftTwoHands),
            &Instructor::roster()[0],
            1,
            0.0,
        )
        .expect("demo");
    let mut world = World::new(scene, model).expect("world");
    // Always simulated: a still grip would otherwise come to rest and skip its frames.
    world.set_rest_skip(false);
    let guard = CollisionGuard::new(model);
    let (w, d) = bin_means(&demo.joint_trajectory(), 10, world.frame_dt()).expect("bins");
    let mut player = ActionPlayer::new(
        &world.commanded(),
        &w,
        &d,
        world.frame_dt(),
        &PlaybackConfig::default(),
    )
    .expect("player");
    while let Some(c) = player.next_command(&guard).expect("guard") {
        world.command(&c.target).expect("command");
        world.step();
    }
    world
}

fn hug() -> Joints {
    [0.0, 0.45, 0.04, 1.51, -0.48, 0.45, -0.04, -1.51, -0.48]
}

fn benches_fn(c: &mut Criterion) {
    let (scene, model) = lab();
    let guard = CollisionGuard::new(&model);

    // At rest and holding: frames pass unsimulated (`World`'s rest skip), after the world
    // has settled; the same world simulated anyway is the physics' own idle cost.
    let mut idle = World::new(&scene, &model).expect("world");
    c.bench_function("sim_frame_idle", |b| b.iter(|| idle.step()));
    let mut awake = World::new(&scene, &model).expect("world");
    awake.set_rest_skip(false);
    c.bench_function("sim_frame_idle_simulated", |b| b.iter(|| awake.step()));

    let mut held = squeezing_world(&scene, &model);
    c.bench_function("sim_frame_squeezing_box", |b| b.iter(|| held.step()));

    let mut buf = Vec::with_capacity(guard.pairs().len());
    let free = hug();
    c.bench_function("guard_check_free_pose", |b| {
        b.iter(|| {
            guard
                .check_into(black_box(&free), &mut buf)
                .expect("finite")
        })
    });
    let q = std::f64::consts::FRAC_PI_2;
    let crossed = [0.0, 0.0, 0.0, q, -1.45, 0.0, 0.0, -q, -1.45];
    c.bench_function("guard_check_colliding_pose", |b| {
        b.iter(|| {
            guard
                .check_into(black_box(&crossed), &mut buf)
                .expect("finite")
        })
    });
    // The teacher's world: one whole demonstration (its rebuild, IK keyframes and every
    // frame); `budget_report` divides by the frames.
    let mut teacher = Teacher::new(&scene, &model).expect("teacher");
    let roster = Instructor::roster();
    for (name, kind) in [
        ("teacher_push_forward", ActionKind::PushForward),
        ("teacher_lift_two_hands", ActionKind::LiftTwoHands),
    ] {
        c.bench_function(name, |b| {
            b.iter(|| {
                teacher
                    .demonstrate(Action::plain(kind), &roster[0], 1, 0.0)
                    .expect("demo")
            })
        });
    }
    c.bench_function("forward_kinematics", |b| {
        b.iter(|| model.forward_kinematics(black_box(&free)))
    });

    // IK for one HMM state (issue 14's adaptation): both hands of the hug pose moved 3 cm
    // aside and 2 cm forward (a box not where the teacher's was), warm-started from the
    // demonstrated pose and pulled toward it.
    let left = model.chain_to(sim::LinkId::LHand).expect("chain");
    let right = model.chain_to(sim::LinkId::RHand).expect("chain");
    let hand = kinematics::nalgebra::Point3::origin();
    let offset = kinematics::nalgebra::Vector3::new(0.02, 0.03, 0.0);
    let targets = [
        (
            &left,
            kinematics::Target {
                point: hand,
                goal: left.point(&free, &hand) + offset,
                orientation: None,
            },
        ),
        (
            &right,
            kinematics::Target {
                point: hand,
                goal: right.point(&free, &hand) + offset,
                orientation: None,
            },
        ),
    ];
    let config = kinematics::IkConfig::default();
    let s = kinematics::solve(&targets, model.limits(), &free, &free, &config).expect("ik");
    println!(
        "ik_one_state: {} iterations, {:.3} mm left, converged {}",
        s.iterations,
        s.error_m * 1e3,
        s.converged
    );
    c.bench_function("ik_one_state_two_hands", |b| {
        b.iter(|| {
            kinematics::solve(black_box(&targets), model.limits(), &free, &free, &config)
                .expect("ik")
        })
    });
}

/// Mean time of `f` over `n` calls, s.
// Benchmarks are the one place outside the binary that reads the wall clock
// (clippy.toml forbids it elsewhere).
#[allow(clippy::disallowed_methods)]
fn mean(n: u32, mut f: impl FnMut()) -> f64 {
    for _ in 0..n / 10 {
        f();
    }
    let t = std::time::Instant::now();
    for _ in 0..n {
        f();
    }
    t.elapsed().as_secs_f64() / f64::from(n)
}

fn budget_report() {
    let (scene, model) = lab();
    let guard = CollisionGuard::new(&model);
    let mut idle = World::new(&scene, &model).expect("world");
    let mut awake = World::new(&scene, &model).expect("world");
    awake.set_rest_skip(false);
    let mut held = squeezing_world(&scene, &model);
    let mut buf = Vec::with_capacity(guard.pairs().len());
    let free = hug();
    let mut teacher = Teacher::new(&scene, &model).expect("teacher");
    let roster = Instructor::roster();
    let per_frame = |teacher: &mut Teacher, kind| {
        let frames = teacher
            .demonstrate(Action::plain(kind), &roster[0], 1, 0.0)
            .expect("demo")
            .frames
            .len();
        mean(20, || {
            black_box(
                teacher
                    .demonstrate(Action::plain(kind), &roster[0], 1, 0.0)
                    .expect("demo"),
            );
        }) / frames as f64
    };
    let teacher_push = per_frame(&mut teacher, ActionKind::PushForward);
    let teacher_lift = per_frame(&mut teacher, ActionKind::LiftTwoHands);
    let rows = [
        (
            "sim frame, idle (at rest: skipped)",
            mean(2000, || idle.step()),
        ),
        ("sim frame, idle, simulated", mean(2000, || awake.step())),
        ("sim frame, squeezing the box", mean(2000, || held.step())),
        ("teacher frame, push forward", teacher_push),
        ("teacher frame, two-handed lift", teacher_lift),
        (
            "guard check (free pose)",
            mean(100_000, || {
                guard
                    .check_into(black_box(&free), &mut buf)
                    .expect("finite")
            }),
        ),
        (
            "forward kinematics",
            mean(100_000, || {
                black_box(model.forward_kinematics(black_box(&free)));
            }),
        ),
    ];
    println!("\nfraction of the 120 Hz frame budget (8.33 ms):");
    for (name, s) in rows {
        println!(
            "  {name:<32} {:>9.2} µs  = {:>7.4} % of budget",
            s * 1e6,
            100.0 * s / BUDGET_S
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(3));
    targets = benches_fn
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    budget_report();
}
