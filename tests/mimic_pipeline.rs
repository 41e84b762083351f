//! `hoapimit mimic` runs through the real pipeline (issues 5 and 6): the BVH file is the
//! mocap source, the retarget, learner and robot nodes do the work, and what the command
//! reports is what travelled over iceoryx2 — checked against an MCAP recording of the run,
//! and between threads and processes.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

use pipeline::record::LogReader;
use pipeline::{AnyMessage, FRAME_PERIOD_NS, Topic};
use pipeline::{COMMAND_GUARD_BLOCKED, CommandMode};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const CLIP: &str = "assets/mocap/115_02.bvh";
const CLIP_FRAMES: usize = 401;

fn mimic(dir: &Path, name: &str, extra: &[&str]) -> (serde_json::Value, String) {
    mimic_file(dir, name, Path::new(CLIP), extra)
}

fn mimic_file(dir: &Path, name: &str, bvh: &Path, extra: &[&str]) -> (serde_json::Value, String) {
    let csv = dir.join(format!("{name}.csv"));
    let prefix = format!("mimicpl{name}-{}", std::process::id());
    let out: Output = Command::new(env!("CARGO_BIN_EXE_hoapimit"))
        .current_dir(ROOT)
        .args(["mimic", "--fast", "--json", "--prefix", &prefix])
        .arg("--bvh")
        .arg(bvh)
        .arg("--out")
        .arg(&csv)
        .args(extra)
        .output()
        .expect("run hoapimit");
    assert!(
        out.status.success(),
        "hoapimit mimic {extra:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = serde_json::from_slice(&out.stdout).expect("one JSON summary on stdout");
    (summary, std::fs::read_to_string(&csv).expect("csv written"))
}

#[test]
fn every_frame_of_the_clip_crosses_the_pipeline_once_and_the_csv_is_what_the_topics_carried() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("mimic.mcap");
    let (summary, csv) = mimic(dir.path(), "rec", &["--record", log.to_str().unwrap()]);
    assert_eq!(summary["frames"], CLIP_FRAMES);
    for (topic, lost) in summary["lost"].as_object().unwrap() {
        assert_eq!(lost, 0, "{topic}: messages lost on the way to the learner");
    }

    let messages = LogReader::open_topics(&log, &[Topic::Retargeted, Topic::RobotCommand])
        .unwrap()
        .read_all()
        .unwrap();
    let mut poses = BTreeMap::new();
    let mut commands = BTreeMap::new();
    for m in messages {
        match m.message {
            AnyMessage::Retargeted(p) => {
                assert!(poses.insert(p.header.sequence, p).is_none(), "pose twice");
            }
            AnyMessage::RobotCommand(c) => {
                assert!(
                    commands.insert(c.header.sequence, c).is_none(),
                    "command twice"
                );
            }
            other => panic!("asked for two topics, got {:?}", other.topic()),
        }
    }
    // One robot command per input frame: the learner answers tick k with frame k − 1 and stops
    // at the idle key after the last frame. The retarget node also maps the source's frames
    // after the idle key (until the stop), so it has at least one pose per frame.
    assert_eq!(commands.len(), CLIP_FRAMES, "robot commands in the MCAP");
    assert!(poses.len() >= CLIP_FRAMES);
    assert_eq!(
        poses.keys().take(CLIP_FRAMES).copied().collect::<Vec<_>>(),
        (0..CLIP_FRAMES as u64).collect::<Vec<_>>(),
        "a frame is missing from the retargeted topic"
    );

    // The CSV is those topics: row k = pose k, and blocked exactly when command k + 1 says the
    // guard refused it; otherwise the robot was commanded exactly that pose, in mimic mode.
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), CLIP_FRAMES);
    let mut blocked = 0;
    for (k, row) in rows.iter().enumerate() {
        let pose = &poses[&(k as u64)];
        let cmd = &commands[&(k as u64 + 1)];
        assert_eq!(
            cmd.header.capture_time_ns,
            pose.header.capture_time_ns + FRAME_PERIOD_NS,
            "frame {k}: the command is not the next tick's"
        );
        for i in 0..9 {
            let q: f64 = row[2 + i].parse().unwrap();
            assert!((q - pose.joints[i]).abs() < 1e-8, "frame {k} DOF {i}");
        }
        assert_eq!(
            row[11].parse::<u16>().unwrap(),
            pose.clamped_dofs(),
            "frame {k}"
        );
        let refused = cmd.flags & COMMAND_GUARD_BLOCKED != 0;
        assert_eq!(row[12] == "1", refused, "frame {k}");
        if refused {
            blocked += 1;
        } else {
            assert_eq!(CommandMode::from_code(cmd.mode), Some(CommandMode::Mimic));
            assert_eq!(cmd.joints, pose.joints, "frame {k}: commanded another pose");
        }
    }
    assert_eq!(summary["blocked"], blocked);
    assert!(
        blocked > 0,
        "the CMU clip has guard-blocked frames (tests/mimic_cli.rs)"
    );
}

#[test]
fn processes_give_the_same_trajectory_as_threads() {
    let dir = tempfile::tempdir().unwrap();
    let (threads, a) = mimic(dir.path(), "threads", &[]);
    let (processes, b) = mimic(dir.path(), "procs", &["--processes"]);
    assert_eq!(processes["processes"], true);
    assert_eq!(threads["processes"], false);
    assert!(
        a == b,
        "the CSVs of a threaded and a multi-process run differ"
    );
    assert_eq!(threads["blocked"], processes["blocked"]);
    assert_eq!(threads["max_jump_rad"], processes["max_jump_rad"]);
}

#[test]
fn a_60_hz_file_is_followed_on_every_other_tick_with_the_same_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(Path::new(ROOT).join(CLIP)).unwrap();
    let slow = text.replacen("Frame Time: .0083333", "Frame Time: .0166667", 1);
    assert_ne!(slow, text, "the clip's frame-time line changed");
    let path = dir.path().join("slow60hz.bvh");
    std::fs::write(&path, slow).unwrap();
    let (at120, a) = mimic(dir.path(), "hz120", &[]);
    let (at60, b) = mimic_file(dir.path(), "hz60", &path, &[]);
    // Same frames, same poses, same guard decisions; only the time column and the number of
    // robot ticks (two per frame) differ.
    assert_eq!(at60["frames"], CLIP_FRAMES);
    assert_eq!(at60["commands"], 2 * CLIP_FRAMES - 1);
    assert_eq!(at120["commands"], CLIP_FRAMES);
    assert_eq!(at60["blocked"], at120["blocked"]);
    let strip_t = |csv: &str| -> Vec<String> {
        csv.lines()
            .map(|l| {
                let mut f: Vec<&str> = l.split(',').collect();
                f.remove(1);
                f.join(",")
            })
            .collect()
    };
    assert_eq!(strip_t(&a), strip_t(&b));
    let last_t: f64 = b
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (last_t - 400.0 * 0.0166667).abs() < 1e-5,
        "t of the last frame {last_t}"
    );
}

#[test]
fn a_mocap_file_faster_than_the_pipeline_tick_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(Path::new(ROOT).join(CLIP)).unwrap();
    let fast = text.replacen("Frame Time: .0083333", "Frame Time: 0.002", 1);
    assert_ne!(fast, text, "the clip's frame-time line changed");
    let path = dir.path().join("fast500hz.bvh");
    std::fs::write(&path, fast).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hoapimit"))
        .current_dir(ROOT)
        .args(["mimic", "--fast", "--bvh"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("fast500hz.bvh") && err.contains("500.0 Hz"),
        "{err}"
    );
}
