//! Temporary design probes (ignored).
#![allow(dead_code, clippy::all, missing_docs)]
use crate::ik::{Goal, solve};
use crate::*;
use nalgebra::Point3;

fn setup() -> (Scene, RobotModel) {
    let scene = Scene::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/scenes/lab.json"
    ))
    .unwrap();
    let model = RobotModel::from_urdf_file(scene.urdf_path()).unwrap();
    (scene, model)
}

fn env_f(name: &str, d: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(d)
}

pub(crate) fn two_hand_keys(t: &RobotModel, rest: &JointAngles) -> Vec<JointAngles> {
    let bx = env_f("BX", 0.39);
    let zs = env_f("ZS", -0.04);
    let ysq = env_f("YSQ", 0.165);
    let wp: Vec<[f64; 3]> = vec![
        [0.1, 0.5, 0.0],
        [bx, 0.36, zs],
        [bx, ysq, zs],
        [bx, ysq, 0.25],
        [bx, ysq, 0.30],
    ];
    let tw = env_f("TW", 1.2);
    let reference = [0.0, 0.8, 0.3, tw, -1.2, 0.8, -0.3, -tw, -1.2];
    let mut free = [true; 9];
    free[0] = false;
    let mut keys = vec![*rest];
    let mut q = *rest;
    for w in &wp {
        let goals = [
            Goal {
                link: LinkId::LHand,
                local: Point3::origin(),
                target: Point3::new(w[0], w[1], w[2]),
            },
            Goal {
                link: LinkId::RHand,
                local: Point3::origin(),
                target: Point3::new(w[0], -w[1], w[2]),
            },
        ];
        let (qq, err) = solve(t, &reference, &reference, &goals, &free, 1e-3).unwrap();
        println!(
            "key {w:?} err {err:.4} q {:?}",
            qq.iter().map(|v| format!("{v:.2}")).collect::<Vec<_>>()
        );
        q = qq;
        keys.push(q);
    }
    keys
}

fn smooth(keys: &[JointAngles], seg: f64, dt: f64) -> Vec<JointAngles> {
    let mut out = Vec::new();
    for k in 1..keys.len() {
        let n = (seg / dt).round() as usize;
        for i in 1..=n {
            let s = i as f64 / n as f64;
            let a = s * s * (3.0 - 2.0 * s);
            let mut q = [0.0; 9];
            for j in 0..9 {
                q[j] = keys[k - 1][j] + a * (keys[k][j] - keys[k - 1][j]);
            }
            out.push(q);
        }
    }
    out
}

#[test]
#[ignore]
fn probe_two_hand_robot() {
    let (scene, model) = setup();
    let teacher = model
        .scaled(scene.teacher.scale, scene.teacher.mass_scale)
        .unwrap();
    let keys = two_hand_keys(&teacher, &scene.robot.rest_pose);
    let traj = smooth(&keys, env_f("SEG", 0.8), 1.0 / 120.0);
    let guard = CollisionGuard::new(&model);
    let mut w = World::new(&scene, &model).unwrap();
    let z0 = w.box_pose().translation.z;
    for (k, q) in traj.iter().enumerate() {
        if !guard.is_free(q) {
            println!("frame {k} collides {:?}", guard.check(q).unwrap());
        }
        w.command(q).unwrap();
        w.step();
        if k % 24 == 0 {
            let b = w.box_pose();
            let fk = model.forward_kinematics(&w.joint_angles());
            let lh = fk[LinkId::LHand.index()].translation.vector;
            println!(
                "f {k} box {:.3} {:.3} {:.3} | lhand {:.3} {:.3} {:.3}",
                b.translation.x,
                b.translation.y,
                b.translation.z - z0,
                lh.x,
                lh.y,
                lh.z
            );
        }
    }
    for _ in 0..120 {
        w.step();
    }
    let b = w.box_pose();
    let (r, p, y) = b.rotation.euler_angles();
    println!(
        "final box dz {:.3} pos {:?} rpy {:.2} {:.2} {:.2}",
        b.translation.z - z0,
        b.translation.vector,
        r,
        p,
        y
    );
}

fn arm(p: f64, r: f64, t: f64, e: f64) -> JointAngles {
    [0.0, p, r, t, e, p, -r, -t, e]
}

pub(crate) fn robot_keys(rest: &JointAngles) -> Vec<JointAngles> {
    let p = env_f("P", 0.9);
    let r = env_f("R", 0.0);
    let t = env_f("T", 1.5);
    let e = env_f("E", -0.45);
    let dp = env_f("DP", 0.7);
    let ro = env_f("RO", 0.5);
    vec![
        *rest,
        arm(p + 0.3, ro + 0.3, t, e * 0.5),
        arm(p, ro, t, e),
        arm(p, r, t, e),
        arm(p - dp, r, t, e),
        arm(p - dp, r, t, e),
    ]
}

fn run_robot(keys: &[JointAngles], seed: u64, verbose: bool) -> (f64, f64, f64) {
    use rand::{Rng, SeedableRng};
    let (scene, model) = setup();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let noise = env_f("NOISE", 0.02);
    let keys: Vec<JointAngles> = keys
        .iter()
        .enumerate()
        .map(|(i, k)| {
            let mut k = *k;
            if i > 0 {
                for j in 1..9 {
                    k[j] += noise * (rng.random::<f64>() * 2.0 - 1.0);
                }
            }
            k
        })
        .collect();
    let traj = smooth(&keys, env_f("SEG", 0.8), 1.0 / 120.0);
    let guard = CollisionGuard::new(&model);
    let mut w = World::new(&scene, &model).unwrap();
    let z0 = w.box_pose().translation.z;
    let mut blocked = 0;
    for (k, q) in traj.iter().enumerate() {
        if !guard.is_free(q) {
            blocked += 1;
            continue;
        }
        w.command(q).unwrap();
        w.step();
        if verbose && k % 24 == 0 {
            let b = w.box_pose();
            let (r, p, y) = b.rotation.euler_angles();
            println!(
                "f {k} box {:.3} {:.3} {:.3} rpy {:.2} {:.2} {:.2}",
                b.translation.x,
                b.translation.y,
                b.translation.z - z0,
                r,
                p,
                y
            );
        }
    }
    for _ in 0..120 {
        w.step();
    }
    let b = w.box_pose();
    let (r, p, _) = b.rotation.euler_angles();
    if blocked > 0 {
        println!("blocked {blocked}");
    }
    (b.translation.z - z0, r.abs().max(p.abs()), b.translation.y)
}

#[test]
#[ignore]
fn probe_robot_space() {
    let (scene, _) = setup();
    let keys = robot_keys(&scene.robot.rest_pose);
    let n = env_f("N", 10.0) as u64;
    let mut ok = 0;
    for seed in 0..n {
        let (dz, tilt, y) = run_robot(&keys, seed, seed == 0 && std::env::var("V").is_ok());
        println!("seed {seed}: dz {dz:.3} tilt {tilt:.2} y {y:.3}");
        if dz > 0.05 && tilt < 0.35 {
            ok += 1;
        }
    }
    println!("OK {ok}/{n}");
}

#[test]
#[ignore]
fn probe_geometry() {
    let (scene, model) = setup();
    let q = arm(
        env_f("P", 0.9),
        env_f("R", 0.0),
        env_f("T", 1.5),
        env_f("E", -0.45),
    );
    let fk = model.forward_kinematics(&q);
    for l in [LinkId::LHand, LinkId::RHand] {
        let h = fk[l.index()];
        let c = h * Point3::new(0.025, 0.0, 0.0);
        let tip_in = h * Point3::new(0.05, 0.0, 0.0);
        println!(
            "{l}: center {:.3} {:.3} {:.3} tip {:.3} {:.3} {:.3} x {:.2?} z {:.2?}",
            c.x,
            c.y,
            c.z,
            tip_in.x,
            tip_in.y,
            tip_in.z,
            (h.rotation * nalgebra::Vector3::x()).as_slice(),
            (h.rotation * nalgebra::Vector3::z()).as_slice()
        );
        // the 8 corners: min |y|
        let b = &model.link(l).boxes[0];
        let mut miny = f64::MAX;
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let p = h
                        * b.origin
                        * Point3::new(
                            sx * b.half_extents.x,
                            sy * b.half_extents.y,
                            sz * b.half_extents.z,
                        );
                    miny = miny.min(p.y.abs());
                }
            }
        }
        println!("   innermost |y| {miny:.3}");
    }
    let t = &scene.robot.table;
    println!(
        "box faces y ±{:.3}, x {:.3}..{:.3}, z {:.3}..{:.3}",
        scene.box_spec.size[1] / 2.0,
        scene.robot.box_start.xyz[0] - scene.box_spec.size[0] / 2.0,
        scene.robot.box_start.xyz[0] + scene.box_spec.size[0] / 2.0,
        t.top_center[2],
        t.top_center[2] + scene.box_spec.size[2]
    );
}

#[test]
#[ignore]
fn probe_teacher_wrists() {
    let (scene, model) = setup();
    let t = model.scaled(3.5, 10.0).unwrap();
    for q in [
        arm(0.45, 0.0, 1.5, -0.4),
        arm(0.4, 0.8, 1.5, -0.3),
        arm(0.3, 0.8, 1.5, -0.3),
        arm(0.45, 0.5, 1.5, -0.4),
        arm(0.35, 0.5, 1.5, -0.4),
    ] {
        let fk = t.forward_kinematics(&q);
        let l = fk[LinkId::LHand.index()];
        let f = fk[LinkId::LForearm.index()];
        println!(
            "q {:?}: L wrist {:.3} {:.3} {:.3}  forearm dir {:.2?}",
            &q[1..5],
            l.translation.x,
            l.translation.y,
            l.translation.z,
            (f.rotation * nalgebra::Vector3::x()).as_slice()
        );
    }
    let _ = scene;
}

#[test]
#[ignore]
fn probe_teacher() {
    let (scene, model) = setup();
    let mut t = Teacher::new(&scene, &model).unwrap();
    let base = t.origin().pose;
    let roster = Instructor::roster();
    let kinds: Vec<ActionKind> = match std::env::var("KIND").ok().as_deref() {
        Some("2") => vec![ActionKind::LiftTwoHands],
        Some("1") => vec![ActionKind::LiftOneHand],
        Some("p") => vec![
            ActionKind::PushForward,
            ActionKind::PushLeft,
            ActionKind::PushRight,
        ],
        Some("pl") => vec![ActionKind::PushLeft],
        _ => ActionKind::ALL.to_vec(),
    };
    let n = env_f("N", 2.0) as u64;
    for kind in kinds {
        for seed in 0..n {
            let ins = &roster[(seed % 3) as usize];
            let a = Action {
                kind,
                variant: (seed % 3) as u8,
            };
            let d = t.demonstrate(a, ins, seed, 0.0).unwrap();
            let s = base.inverse() * d.object_start();
            let e = base.inverse() * d.object_end();
            let dp = e.translation.vector - s.translation.vector;
            let (r, p, y) = e.rotation.euler_angles();
            println!(
                "{:?} v{} {} seed {seed}: frames {} ik {:.4} d {:.3} {:.3} {:.3} rpy {:.2} {:.2} {:.2} sloppy {}",
                kind,
                a.variant,
                ins.name,
                d.frames.len(),
                d.max_ik_error,
                dp.x,
                dp.y,
                dp.z,
                r,
                p,
                y,
                d.sloppy
            );
            if std::env::var("V").is_ok() {
                for f in d.frames.iter().step_by(30) {
                    let b = base.inverse() * f.object_pose;
                    println!(
                        "   t {:.2} box {:.3} {:.3} {:.3} q {:?}",
                        f.joint_time,
                        b.translation.x,
                        b.translation.y,
                        b.translation.z,
                        f.joints
                            .iter()
                            .map(|v| format!("{v:.2}"))
                            .collect::<Vec<_>>()
                    );
                }
            }
        }
    }
}

#[test]
#[ignore]
fn probe_claws() {
    let (scene, model) = setup();
    let mut t = Teacher::new(&scene, &model).unwrap();
    for c in t.claw_poses() {
        println!(
            "claw {:.3?} rot {:.2?}",
            c.translation.vector.as_slice(),
            c.rotation.euler_angles()
        );
    }
    let fk = t.model().forward_kinematics(&t.joint_angles());
    println!(
        "wrists L {:.3?} R {:.3?}",
        fk[LinkId::LHand.index()].translation.vector.as_slice(),
        fk[LinkId::RHand.index()].translation.vector.as_slice()
    );
    for _ in 0..60 {
        t.step(&scene.teacher.station.rest_pose, [0.0; 2], [0.0; 2]);
    }
    for c in t.claw_poses() {
        println!(
            "after 0.5s claw {:.3?} rot {:.2?}",
            c.translation.vector.as_slice(),
            c.rotation.euler_angles()
        );
    }
}

#[test]
#[ignore]
fn probe_reach() {
    use rand::{Rng, SeedableRng};
    let (_, model) = setup();
    let t = model.scaled(3.5, 10.0).unwrap();
    let target = Point3::new(env_f("X", 0.494), env_f("Y", -0.047), env_f("Z", 0.056));
    let mut free = [false; 9];
    for i in [5, 6, 7, 8] {
        free[i] = true;
    }
    let waist = env_f("W", 0.55);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let lim = *t.limits();
    let mut best = (f64::MAX, [0.0; 9]);
    for _ in 0..50 {
        let mut q0 = [0.0; 9];
        for i in 0..9 {
            q0[i] = rng.random_range(lim.lower[i]..lim.upper[i]);
        }
        q0[0] = waist;
        let (q, err) = solve(
            &t,
            &q0,
            &q0,
            &[Goal {
                link: LinkId::RHand,
                local: Point3::origin(),
                target,
            }],
            &free,
            1e-6,
        )
        .unwrap();
        if err < best.0 {
            best = (err, q);
        }
    }
    println!(
        "best err {:.4} q {:?}",
        best.0,
        best.1.iter().map(|v| format!("{v:.2}")).collect::<Vec<_>>()
    );
}

#[test]
#[ignore]
fn probe_replay() {
    let (scene, model) = setup();
    let mut t = Teacher::new(&scene, &model).unwrap();
    let mut w = World::new(&scene, &model).unwrap();
    let guard = CollisionGuard::new(&model);
    let roster = Instructor::roster();
    let kind = match std::env::var("KIND").ok().as_deref() {
        Some("1") => ActionKind::LiftOneHand,
        Some("pf") => ActionKind::PushForward,
        Some("pl") => ActionKind::PushLeft,
        Some("pr") => ActionKind::PushRight,
        _ => ActionKind::LiftTwoHands,
    };
    let n = env_f("N", 10.0) as u64;
    let states = env_f("S", 10.0) as usize;
    let mut ok = 0;
    for seed in 0..n {
        let ins = &roster[(seed % 3) as usize];
        let a = Action {
            kind,
            variant: (seed % 3) as u8,
        };
        let d = t.demonstrate(a, ins, seed, 0.0).unwrap();
        let tb = t.origin().pose;
        let td = (tb.inverse() * d.object_end()).translation.vector
            - (tb.inverse() * d.object_start()).translation.vector;
        let (wp, du) = bin_means(&d.joint_trajectory(), states, 1.0 / 120.0).unwrap();
        w.reset();
        let o = w.robot_origin();
        let r = play_action(&mut w, &guard, &wp, &du, &o, &PlaybackConfig::default()).unwrap();
        let dz = r.final_object[2] - r.start_object[2];
        let dx = r.final_object[0] - r.start_object[0];
        let dy = r.final_object[1] - r.start_object[1];
        let tilt = r.final_object[3].abs().max(r.final_object[4].abs());
        let lifted = dz > 0.05 && !r.failed_by_collision;
        if lifted {
            ok += 1;
        }
        println!(
            "seed {seed} v{} {} sl {} teacher d {:.2} {:.2} {:.2} | robot d {dx:.3} {dy:.3} {dz:.3} rpy {:.2} {:.2} {:.2} blocked {} {:?} err {:.3}",
            a.variant,
            ins.name,
            d.sloppy,
            td.x,
            td.y,
            td.z,
            r.final_object[3],
            r.final_object[4],
            r.final_object[5],
            r.blocked_frames,
            r.first_collision,
            r.max_tracking_error
        );
    }
    println!("lifted {ok}/{n}");
}
