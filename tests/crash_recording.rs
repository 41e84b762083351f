//! Logs that survive a crash (issue 16): a recorded run killed with `kill -9` at random
//! moments — its nodes as threads and as processes, the whole process group at once, as a
//! power cut would — leaves a log whose intact prefix `hoapimit recover` rewrites into a
//! complete file and `hoapimit replay` replays; the shared memory the dead run left is
//! cleaned by the next run.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use pipeline::record::LogReader;
use pipeline::{AnyMessage, Topic};

mod common;

use common::hoapimit;

const TRIALS: usize = 30;

fn watch(dir: &Path, name: &str, prefix: &str, processes: bool) -> Command {
    let mut c = hoapimit();
    c.args([
        "watch", "--fast", "--demos", "4", "--prefix", prefix, "--db",
    ])
    .arg(dir.join(format!("{name}.db")))
    .arg("--record")
    .arg(dir.join(format!("{name}.mcap")))
    .stdout(Stdio::null())
    .stderr(Stdio::null());
    if processes {
        c.arg("--processes");
    }
    c
}

/// The input messages (mocap frames, the teacher's keys) of a log by (source, sequence).
type Inputs = std::collections::BTreeMap<(u32, u32, u64), Vec<u8>>;

fn inputs(log: &Path) -> Inputs {
    let (messages, _) = LogReader::open(log).unwrap().read_prefix().unwrap();
    messages
        .into_iter()
        .map(|m| {
            let h = m.message.header();
            let kind = u32::from(matches!(m.message, AnyMessage::Event(_)));
            ((kind, h.source_id, h.sequence), m.message.to_bytes())
        })
        .collect()
}

/// A small deterministic generator for the kill moments.
fn uniform(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

fn shm_files_of(prefix: &str) -> usize {
    let dirs = [
        PathBuf::from("/dev/shm"),
        PathBuf::from("/tmp/iceoryx2/nodes"),
        PathBuf::from("/tmp/iceoryx2/services"),
    ];
    dirs.iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(&format!("{prefix}_"))
        })
        .count()
}

#[test]
#[allow(clippy::disallowed_methods)] // the kill moments are wall-clock times of a live run
fn killed_runs_leave_logs_that_recover_and_replay_and_no_stale_shared_memory() {
    let dir = tempfile::tempdir().unwrap();
    let pid = std::process::id();
    // The run as it goes when nothing kills it: its inputs are what every cut log's prefix
    // must be a prefix of (a seed's run is deterministic, threads or processes).
    let t0 = Instant::now();
    let status = watch(dir.path(), "whole", &format!("crashwhole-{pid}"), false)
        .status()
        .unwrap();
    assert!(status.success());
    let whole_s = t0.elapsed().as_secs_f64();
    let whole = inputs(&dir.path().join("whole.mcap"));
    assert!(whole.len() > 500, "{} inputs", whole.len());
    // A crash loses at most the chunk being written, and within a chunk no channel spans more
    // than the recorder's 250 ms of log time (plus one message): the loss bound per channel.
    // (Channels run apart in fast mode — the teacher up to 64 ticks ahead of the robot — so a
    // chunk as a whole may span more; the recorder closes it as soon as it does.)
    let bytes = std::fs::read(dir.path().join("whole.mcap")).unwrap();
    let (mut chunks, mut widest) = (0, 0);
    for r in pipeline::mcap::read::LinearReader::new(&bytes).unwrap() {
        if let pipeline::mcap::records::Record::Chunk { header, data } = r.unwrap() {
            chunks += 1;
            let mut span: std::collections::BTreeMap<u16, (u64, u64)> = Default::default();
            for rec in pipeline::mcap::read::ChunkReader::new(header, &data).unwrap() {
                if let pipeline::mcap::records::Record::Message { header: m, .. } = rec.unwrap() {
                    let e = span.entry(m.channel_id).or_insert((m.log_time, m.log_time));
                    *e = (e.0.min(m.log_time), e.1.max(m.log_time));
                }
            }
            widest = span.values().map(|(a, b)| b - a).fold(widest, u64::max);
        }
    }
    println!("{chunks} chunks; the widest channel in one spans {widest} ns of log time");
    assert!(
        widest <= 250_000_000 + 8_333_334,
        "a channel spans {widest} ns in one chunk"
    );
    assert!(chunks > 10, "{chunks} chunks");

    let mut rng = 0x9E37_79B9_7F4A_7C15_u64 ^ u64::from(pid);
    let (mut cut_logs, mut replays) = (0, 0);
    let mut prefixes = Vec::new();
    for trial in 0..TRIALS {
        let processes = trial % 3 == 2;
        let name = format!("cut{trial}");
        let prefix = format!("crash{trial}-{pid}");
        prefixes.push(prefix.clone());
        let mut cmd = watch(dir.path(), &name, &prefix, processes);
        // Its own process group: the kill takes the run and every node process at once.
        cmd.process_group(0);
        let mut child = cmd.spawn().unwrap();
        let at = (0.05 + 0.65 * uniform(&mut rng)) * whole_s * if processes { 1.6 } else { 1.0 };
        std::thread::sleep(Duration::from_secs_f64(at));
        let _ = Command::new("kill")
            .args(["-9", "--", &format!("-{}", child.id())])
            .status();
        let status = child.wait().unwrap();
        let log = dir.path().join(format!("{name}.mcap"));
        if status.success() || !log.exists() {
            continue; // finished before the kill, or killed before the file existed
        }
        let bytes = std::fs::read(&log).unwrap();
        if bytes.ends_with(pipeline::mcap::MAGIC) {
            continue; // the run had written its footer
        }
        cut_logs += 1;

        // `hoapimit recover` writes a complete file: strict readers accept it whole.
        let out = dir.path().join(format!("{name}-recovered.mcap"));
        let rec = hoapimit()
            .arg("recover")
            .arg(&log)
            .arg(&out)
            .arg("--json")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&rec.stderr);
        assert!(!stderr.contains("panicked"), "trial {trial}: {stderr}");
        if !rec.status.success() {
            // Only a log killed before its first chunk was complete has nothing to recover,
            // and the error says so by name.
            assert!(stderr.contains(&name), "trial {trial}: {stderr}");
            continue;
        }
        let report: serde_json::Value = serde_json::from_slice(&rec.stdout).unwrap();
        assert!(report["cut"].is_object(), "trial {trial}: {report}");
        LogReader::open_topics(&out, &Topic::ALL)
            .unwrap()
            .read_all()
            .unwrap_or_else(|e| panic!("trial {trial}: the recovered log is not intact: {e}"));
        // Its inputs are those of the uncut run, frame for frame: nothing altered, nothing
        // invented (a seed's run is deterministic; matched by source and sequence number).
        let got = inputs(&out);
        if got.is_empty() {
            // Killed before a chunk with an input was complete: the run's metadata and
            // whatever else was whole are kept, nothing to replay.
            continue;
        }
        for (key, bytes) in &got {
            assert!(
                whole.get(key) == Some(bytes),
                "trial {trial}: input {key:?} differs from the uncut run's"
            );
        }
        assert_eq!(report["messages"].as_u64().unwrap() as usize, {
            LogReader::open_topics(&out, &Topic::ALL)
                .unwrap()
                .read_all()
                .unwrap()
                .len()
                + json_messages(&out)
        });

        // Every third cut log is replayed, cut as it is and recovered: the same database.
        if trial % 3 == 0 {
            let replay = |log: &Path, db: &str| {
                let db = dir.path().join(db);
                let o = hoapimit()
                    .arg("replay")
                    .arg(log)
                    .arg("--db")
                    .arg(&db)
                    .output()
                    .unwrap();
                (o, db)
            };
            let (a, db_a) = replay(&log, &format!("{name}-a.db"));
            let err = String::from_utf8_lossy(&a.stderr);
            assert!(
                a.status.success(),
                "trial {trial}: replay of the cut log: {err}"
            );
            assert!(err.contains("cut") && err.contains(&name), "{err}");
            let (b, db_b) = replay(&out, &format!("{name}-b.db"));
            assert!(b.status.success());
            assert!(
                std::fs::read(db_a).unwrap() == std::fs::read(db_b).unwrap(),
                "trial {trial}: the cut and the recovered log replay to different databases"
            );
            replays += 1;
        }
    }
    println!("{TRIALS} kills: {cut_logs} cut logs recovered, {replays} replayed");
    assert!(
        cut_logs >= 20,
        "only {cut_logs} of {TRIALS} kills cut a log"
    );
    assert!(replays >= 3);

    // The dead runs left their shared memory; the next run cleans it (iceoryx2's dead-node
    // cleanup over every prefix whose nodes are all dead).
    let stale: usize = prefixes.iter().map(|p| shm_files_of(p)).sum();
    assert!(
        stale > 0,
        "the kills left nothing in /dev/shm: the check would prove nothing"
    );
    let status = watch(dir.path(), "after", &format!("crashafter-{pid}"), false)
        .status()
        .unwrap();
    assert!(status.success());
    for p in &prefixes {
        assert_eq!(shm_files_of(p), 0, "{p}: stale files left");
    }
}

/// Messages of the non-raw (JSON) channels of a log.
fn json_messages(log: &Path) -> usize {
    let bytes = std::fs::read(log).unwrap();
    pipeline::mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter(|m| {
            m.as_ref()
                .is_ok_and(|m| m.channel.message_encoding == "json")
        })
        .count()
}
