//! End to end: `hoapimit mimic` on real CMU box pickups (subject 115), through the pipeline's
//! nodes (see also `tests/mimic_pipeline.rs`): a safe start, every command within the robot's
//! limits, the nearest free pose instead of a freeze, and a CSV that says what was sent.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use sim::{CollisionGuard, RobotModel};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
/// The clips of the kind: CMU subject 115 picking a box up (`assets/mocap/README.md`).
const CLIPS: &[&str] = &[
    "assets/mocap/115_02.bvh",
    "assets/mocap/115_03.bvh",
    "assets/mocap/115_04.bvh",
    "assets/mocap/115_05.bvh",
];

struct Row {
    q: [f64; 9],
    s: [f64; 9],
    clamped: u16,
    collision_limited: bool,
    skipped: bool,
}

const HEADER: &str = "frame,t,q0,q1,q2,q3,q4,q5,q6,q7,q8,s0,s1,s2,s3,s4,s5,s6,s7,s8,\
                      clamped,rate_limited,collision_limited,skipped";

fn run_mimic(dir: &Path, bvh: &str, extra: &[&str]) -> (serde_json::Value, Vec<Row>) {
    let csv = dir.join("mimic.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_hoapimit"))
        .current_dir(ROOT)
        .args(["mimic", "--bvh", bvh, "--fast", "--json", "--out"])
        .arg(&csv)
        .args(extra)
        .output()
        .expect("run hoapimit");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON summary");
    let text = std::fs::read_to_string(&csv).expect("csv written");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(HEADER));
    let rows = lines
        .enumerate()
        .map(|(k, l)| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 24, "line {}", k + 2);
            assert_eq!(f[0].parse::<usize>().unwrap(), k);
            let col = |i: usize| -> f64 { f[i].parse().unwrap() };
            Row {
                q: std::array::from_fn(|i| col(2 + i)),
                s: std::array::from_fn(|i| col(11 + i)),
                clamped: f[20].parse().unwrap(),
                collision_limited: f[22] == "1",
                skipped: f[23] == "1",
            }
        })
        .collect();
    (summary, rows)
}

fn model() -> RobotModel {
    RobotModel::from_urdf_file(Path::new(ROOT).join("assets/hoap2.urdf")).unwrap()
}

/// Everything the issue asks of a mimicry, on one clip.
fn check_clip(bvh: &str) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let (summary, rows) = run_mimic(dir.path(), bvh, &[]);
    let model = model();
    let guard = CollisionGuard::new(&model);
    let limits = model.limits();
    let dt = 1.0 / 120.0;
    let max_step = model.velocity_limits().map(|v| v * dt);
    assert_eq!(summary["frames"].as_u64().unwrap() as usize, rows.len());

    // The converter's T-pose is found from the pose and skipped, said so in the row.
    assert_eq!(summary["skipped"], 1, "{bvh}");
    assert!(rows[0].skipped && rows[1..].iter().all(|r| !r.skipped));
    // The ramp reached the first real pose before the file went on.
    assert_eq!(summary["ramp"]["reached"], true, "{bvh}");
    assert!(summary["ramp"]["commands"].as_u64().unwrap() > 0);

    let followed = &rows[1..];
    for (k, r) in followed.iter().enumerate() {
        // Targets within the URDF's limits, clamped ones exactly at a bound.
        assert!(limits.contains(&r.q), "{bvh} frame {k}: {:?}", r.q);
        for i in (0..9).filter(|i| r.clamped & (1 << i) != 0) {
            let at_bound = (r.q[i] - limits.lower()[i]).abs() < 1e-8
                || (r.q[i] - limits.upper()[i]).abs() < 1e-8;
            assert!(at_bound, "{bvh} frame {k}: DOF {i} clamped off a limit");
        }
        // Zero colliding poses sent, by the brute-force check.
        assert!(
            guard.check_brute_force(&r.s).unwrap().is_empty(),
            "{bvh} frame {k}: a colliding pose was sent: {:?}",
            r.s
        );
    }
    // No sent step exceeds velocity × dt (the CSV rows, to their 9 decimals; the summary's
    // exact figure covers every command, the ramp's too).
    for w in followed.windows(2) {
        for (i, limit) in max_step.iter().enumerate() {
            let step = (w[1].s[i] - w[0].s[i]).abs();
            assert!(step <= limit + 1e-9, "{bvh}: DOF {i} stepped {step}");
        }
    }
    for (i, step) in summary["max_sent_step_rad"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        assert!(
            step.as_f64().unwrap() <= max_step[i] * (1.0 + 1e-9),
            "{bvh} DOF {i}"
        );
    }
    // No frame holds the previous pose where a free pose closer to the target exists: for
    // every frame that did not move while its target did, a quarter of the allowed step of
    // any one DOF toward the target collides (the search's own resolution).
    for (k, w) in followed.windows(2).enumerate() {
        if w[1].s != w[0].s || w[1].q == w[0].q {
            continue;
        }
        for i in 0..9 {
            let e = w[1].q[i] - w[1].s[i];
            if e == 0.0 {
                continue;
            }
            let mut probe = w[1].s;
            probe[i] += e.signum() * e.abs().min(max_step[i]) / 4.0;
            assert!(
                !guard.is_free(&probe),
                "{bvh} frame {}: held while DOF {i} could move toward its target",
                k + 1
            );
        }
    }
    // The robot makes progress toward a changed target on at least 98 % of the frames.
    let stalled = summary["no_progress_fraction"].as_f64().unwrap();
    assert!(
        stalled < 0.02,
        "{bvh}: no progress on {:.1} % of frames",
        100.0 * stalled
    );

    // The collision-limited frames: the actor carries the box against the belly; the HOAP-2's
    // forearm is short and its torso deep for its size, so those poses put a forearm or hand
    // through its torso or pelvis (or, bending down with the box, a hand into a thigh), and
    // the robot is sent the nearest free pose instead. Every one is explained by the pairs
    // that collided: a forearm or hand against the body.
    let limited: Vec<usize> = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.collision_limited)
        .map(|(k, _)| k)
        .collect();
    assert_eq!(
        limited.len() as u64,
        summary["collision_limited"].as_u64().unwrap()
    );
    let explained = summary["limited_frames"].as_array().unwrap();
    assert_eq!(explained.len(), limited.len());
    let mut pairs: BTreeMap<String, usize> = BTreeMap::new();
    for (b, &k) in explained.iter().zip(&limited) {
        assert_eq!(b["frame"], k);
        let d = b["distance_rad"].as_f64().unwrap();
        let r = &rows[k];
        assert!((d - sim::distance(&r.q, &r.s)).abs() < 1e-6);
        assert!(
            !b["pairs"].as_array().unwrap().is_empty(),
            "frame {k}: no pair"
        );
        for p in b["pairs"].as_array().unwrap() {
            let (a, c) = (p[0].as_str().unwrap(), p[1].as_str().unwrap());
            assert!(
                matches!(
                    a,
                    "torso" | "pelvis" | "l_thigh" | "r_thigh" | "l_forearm" | "r_forearm"
                ) && matches!(c, "l_forearm" | "l_hand" | "r_forearm" | "r_hand"),
                "{bvh}: unexplained collision {a}–{c} at frame {k}"
            );
            *pairs.entry(format!("{a}-{c}")).or_default() += 1;
        }
    }
    println!(
        "{bvh}: {} frames, {} collision-limited ({pairs:?}), no progress {:.2} %, target−sent \
         mean {:.3} max {:.3} rad",
        rows.len(),
        limited.len(),
        100.0 * stalled,
        summary["target_distance_rad"]["mean"].as_f64().unwrap(),
        summary["target_distance_rad"]["max"].as_f64().unwrap()
    );
    summary
}

#[test]
fn every_box_pickup_starts_safely_stays_within_the_limits_and_never_freezes() {
    for bvh in CLIPS {
        if !Path::new(ROOT).join(bvh).exists() {
            panic!("{bvh} is listed but missing from assets/mocap");
        }
        check_clip(bvh);
    }
}

#[test]
fn keep_first_frame_follows_the_t_pose_after_a_longer_ramp() {
    let dir = tempfile::tempdir().unwrap();
    let (skipping, _) = run_mimic(dir.path(), CLIPS[0], &[]);
    let (keeping, rows) = run_mimic(dir.path(), CLIPS[0], &["--keep-first-frame"]);
    assert_eq!(keeping["skipped"], 0);
    assert!(rows.iter().all(|r| !r.skipped));
    // The T-pose (shoulder rolls ±82°) is far from the rest pose: the ramp to it is longer
    // than to the first captured pose, and reaches it.
    assert!(
        (rows[0].q[2] - 82f64.to_radians()).abs() < 1e-6,
        "{:?}",
        rows[0].q
    );
    assert!(
        keeping["ramp"]["planned_s"].as_f64().unwrap()
            > skipping["ramp"]["planned_s"].as_f64().unwrap()
    );
    assert_eq!(keeping["ramp"]["reached"], true);
    assert_eq!(rows[0].s, rows[0].q, "the ramp ends at the T-pose");
}

#[test]
fn mimic_reports_a_missing_or_broken_bvh_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n").unwrap();
    for path in [bad.to_str().unwrap(), "/nonexistent/clip.bvh"] {
        let out = Command::new(env!("CARGO_BIN_EXE_hoapimit"))
            .current_dir(ROOT)
            .args(["mimic", "--bvh", path, "--fast"])
            .output()
            .unwrap();
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(path.rsplit('/').next().unwrap()), "{err}");
    }
}

#[test]
fn the_built_in_scene_is_found_from_any_working_directory() {
    // No `assets/` here: the default `--scene` falls back to the source tree's lab scene.
    let dir = tempfile::tempdir().unwrap();
    let clip = Path::new(ROOT).join(CLIPS[0]);
    let out = Command::new(env!("CARGO_BIN_EXE_hoapimit"))
        .current_dir(dir.path())
        .args(["mimic", "--fast", "--json", "--bvh"])
        .arg(&clip)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // An explicit scene that does not exist is still an error naming it.
    let out = Command::new(env!("CARGO_BIN_EXE_hoapimit"))
        .current_dir(dir.path())
        .args(["mimic", "--fast", "--scene", "nowhere/lab.json", "--bvh"])
        .arg(&clip)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("nowhere/lab.json"));
}
