//! `hoapimit mimic` runs through the real pipeline (issues 5 and 6): the BVH file is the
//! mocap source, the retarget, learner and robot nodes do the work, and what the command
//! reports is what travelled over iceoryx2 — checked against an MCAP recording of the run,
//! and between threads and processes.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

use pipeline::record::LogReader;
use pipeline::{AnyMessage, FRAME_PERIOD_NS, Topic};
use pipeline::{COMMAND_COLLISION_LIMITED, COMMAND_RAMP, COMMAND_RATE_LIMITED, CommandMode};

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
    // The source sends the ramp (the first followed frame held for `ramp.ticks` ticks), then
    // every followed frame; frame 0, the converter's T-pose, is skipped. One robot command per
    // tick: the learner answers tick k with the frame of tick k − 1 and stops at the idle key
    // after the last frame. The retarget node also maps the frames after the idle key (until
    // the stop), so it has at least one pose per frame sent.
    let ramp = summary["ramp"]["ticks"].as_u64().unwrap() as usize;
    let sent = ramp + CLIP_FRAMES - 1;
    assert_eq!(summary["skipped"], 1);
    assert_eq!(commands.len(), sent, "robot commands in the MCAP");
    assert!(poses.len() >= sent);
    assert_eq!(
        poses.keys().take(sent).copied().collect::<Vec<_>>(),
        (0..sent as u64).collect::<Vec<_>>(),
        "a frame is missing from the retargeted topic"
    );
    let ramp_flagged = commands
        .values()
        .filter(|c| c.flags & COMMAND_RAMP != 0)
        .count();
    assert_eq!(summary["ramp"]["commands"], ramp_flagged);
    assert!(ramp_flagged > 0 && ramp_flagged <= ramp);

    // The CSV is those topics: row k (k ≥ 1) = pose ramp + k − 1, its s the pose command
    // ramp + k sent, its flags that command's; the skipped row 0 was never sent.
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), CLIP_FRAMES);
    assert_eq!(rows[0][23], "1", "row 0 is the skipped T-pose");
    let mut limited = 0;
    for (k, row) in rows.iter().enumerate().skip(1) {
        let seq = (ramp + k - 1) as u64;
        let pose = &poses[&seq];
        let cmd = &commands[&(seq + 1)];
        assert_eq!(
            cmd.header.capture_time_ns,
            pose.header.capture_time_ns + FRAME_PERIOD_NS,
            "frame {k}: the command is not the next tick's"
        );
        assert_eq!(CommandMode::from_code(cmd.mode), Some(CommandMode::Mimic));
        for i in 0..9 {
            let q: f64 = row[2 + i].parse().unwrap();
            assert!((q - pose.joints[i]).abs() < 1e-8, "frame {k} DOF {i}");
            let s: f64 = row[11 + i].parse().unwrap();
            assert!((s - cmd.joints[i]).abs() < 1e-8, "frame {k} DOF {i}");
            assert_eq!(
                cmd.target[i], pose.joints[i],
                "frame {k}: the command's target"
            );
        }
        assert_eq!(
            row[20].parse::<u16>().unwrap(),
            pose.clamped_dofs(),
            "frame {k}"
        );
        assert_eq!(
            row[21] == "1",
            cmd.flags & COMMAND_RATE_LIMITED != 0,
            "frame {k}"
        );
        let by_guard = cmd.flags & COMMAND_COLLISION_LIMITED != 0;
        assert_eq!(row[22] == "1", by_guard, "frame {k}");
        assert_eq!(row[23], "0");
        if by_guard {
            limited += 1;
            assert!(cmd.pair_count > 0, "frame {k}: limited with no pair named");
        } else if cmd.flags & COMMAND_RATE_LIMITED == 0 {
            assert_eq!(cmd.joints, pose.joints, "frame {k}: commanded another pose");
        }
    }
    assert_eq!(summary["collision_limited"], limited);
    assert!(
        limited > 0,
        "the CMU clip has collision-limited frames (tests/mimic_cli.rs)"
    );

    // The MCAP's `/robot/command` JSON channel says the same, command for command.
    let bytes = std::fs::read(&log).unwrap();
    let mut json = Vec::new();
    for m in pipeline::mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == pipeline::record::CHANNEL_ROBOT_COMMAND {
            json.push(serde_json::from_slice::<serde_json::Value>(&m.data).unwrap());
        }
    }
    assert_eq!(json.len(), commands.len());
    for (v, c) in json.iter().zip(commands.values()) {
        assert_eq!(v["sequence"], c.header.sequence);
        assert_eq!(
            v["collision_limited"],
            c.flags & COMMAND_COLLISION_LIMITED != 0
        );
        assert_eq!(v["ramp"], c.flags & COMMAND_RAMP != 0);
        for i in 0..9 {
            assert_eq!(v["sent"][i].as_f64().unwrap(), c.joints[i]);
            assert_eq!(v["target"][i].as_f64().unwrap(), c.target[i]);
        }
        assert_eq!(
            v["limiting_pairs"].as_array().unwrap().len(),
            c.pair_count as usize
        );
    }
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
    assert_eq!(threads["collision_limited"], processes["collision_limited"]);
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
    // Same frames, same targets; the robot has two ticks per frame at 60 Hz, so what it is
    // sent differs (it catches up between frames). Commands: the ramp, then one per tick up
    // to the last followed frame's.
    assert_eq!(at60["frames"], CLIP_FRAMES);
    let ramp = at120["ramp"]["ticks"].as_u64().unwrap() as usize;
    assert_eq!(at60["ramp"]["ticks"], at120["ramp"]["ticks"]);
    assert_eq!(at120["commands"], ramp + CLIP_FRAMES - 1);
    assert_eq!(at60["commands"], ramp + 2 * (CLIP_FRAMES - 2) + 1);
    let targets = |csv: &str| -> Vec<String> {
        csv.lines()
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                [&f[..1], &f[2..11], &f[20..21], &f[23..]]
                    .concat()
                    .join(",")
            })
            .collect()
    };
    assert_eq!(targets(&a), targets(&b));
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
