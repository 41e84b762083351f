//! End to end: `hoapimit mimic` on the real CMU clip (subject 115, "pick box up"), through
//! the pipeline's nodes (see also `tests/mimic_pipeline.rs`).

use std::collections::BTreeMap;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

struct Row {
    q: [f64; 9],
    clamped: u16,
    blocked: bool,
}

fn run_mimic(dir: &std::path::Path) -> (serde_json::Value, Vec<Row>) {
    let csv = dir.join("mimic.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_hoapimit"))
        .current_dir(ROOT)
        .args([
            "mimic",
            "--bvh",
            "assets/mocap/115_02.bvh",
            "--fast",
            "--json",
            "--out",
        ])
        .arg(&csv)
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
    assert_eq!(
        lines.next(),
        Some("frame,t,q0,q1,q2,q3,q4,q5,q6,q7,q8,clamped,blocked")
    );
    let rows = lines
        .enumerate()
        .map(|(k, l)| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 13, "line {}", k + 2);
            assert_eq!(f[0].parse::<usize>().unwrap(), k);
            let mut q = [0.0; 9];
            for (i, v) in q.iter_mut().enumerate() {
                *v = f[2 + i].parse().unwrap();
            }
            Row {
                q,
                clamped: f[11].parse().unwrap(),
                blocked: f[12] == "1",
            }
        })
        .collect();
    (summary, rows)
}

#[test]
fn mimic_follows_the_whole_clip_within_limits_and_explains_every_blocked_pose() {
    let dir = tempfile::tempdir().unwrap();
    let (summary, rows) = run_mimic(dir.path());
    assert_eq!(summary["frames"], 401);
    assert_eq!(rows.len(), 401);
    assert_eq!(summary["frame_rate_hz"].as_f64().unwrap().round(), 120.0);
    // Every target within the HOAP-2 limits (DESIGN.md), clamped ones exactly at a bound.
    let limits = vocabulary::JointLimits::HOAP2;
    for (k, r) in rows.iter().enumerate() {
        assert!(
            limits.contains(&r.q),
            "frame {k} outside the limits: {:?}",
            r.q
        );
        for i in (0..9).filter(|i| r.clamped & (1 << i) != 0) {
            let at_bound = (r.q[i] - limits.lower()[i]).abs() < 1e-8
                || (r.q[i] - limits.upper()[i]).abs() < 1e-8;
            assert!(
                at_bound,
                "frame {k}: DOF {i} reported clamped but not at a limit"
            );
        }
    }
    let clamped_frames = rows.iter().filter(|r| r.clamped != 0).count();
    assert_eq!(clamped_frames as u64, summary["clamped"].as_u64().unwrap());
    // The guard's blocked set. The actor carries the box against his belly with the left
    // forearm: elbow flexed 60–90° and the upper arm twisted inward by 20–36°. The HOAP-2's
    // forearm is short and its torso deep for its size, so those poses put the left forearm
    // (or hand) through its own torso or pelvis box — the guard is doing its job (§II-B), and
    // the robot holds its previous pose. Every blocked frame must be one of those.
    let blocked: Vec<usize> = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.blocked)
        .map(|(k, _)| k)
        .collect();
    assert_eq!(blocked.len() as u64, summary["blocked"].as_u64().unwrap());
    for &k in &blocked {
        let q = rows[k].q;
        assert!(
            q[4] < -1.0 && q[3] > 0.35,
            "frame {k} blocked without the belly-carry pose: {q:?}"
        );
    }
    let mut pairs: BTreeMap<String, usize> = BTreeMap::new();
    let explained = summary["blocked_frames"].as_array().unwrap();
    assert_eq!(explained.len(), blocked.len());
    for (b, &k) in explained.iter().zip(&blocked) {
        // The learner's guard refused the frame (the robot command's flag); the guard, asked
        // again, names the colliding links: no frame is blocked without a collision.
        assert_eq!(b["frame"], k);
        assert!(
            !b["pairs"].as_array().unwrap().is_empty(),
            "frame {k} blocked with no colliding pair"
        );
        for p in b["pairs"].as_array().unwrap() {
            let (a, c) = (p[0].as_str().unwrap(), p[1].as_str().unwrap());
            assert!(
                matches!(a, "torso" | "pelvis") && matches!(c, "l_forearm" | "l_hand"),
                "unexplained collision {a}–{c} at frame {}",
                b["frame"]
            );
            *pairs.entry(format!("{a}-{c}")).or_default() += 1;
        }
    }
    // Most of the clip is free: the lift itself, the reach, the return.
    assert!(
        blocked.len() < rows.len() / 3,
        "{} of {} frames blocked",
        blocked.len(),
        rows.len()
    );
    // Frame 0 is the cgspeed converter's T-pose (shoulder roll ±82°): never blocked.
    assert!(!rows[0].blocked);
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
    let clip = std::path::Path::new(ROOT).join("assets/mocap/115_02.bvh");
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
