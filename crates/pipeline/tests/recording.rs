//! MCAP recording: write → read back bit-exact, Foxglove channels, corruption errors, the
//! recorder node over real iceoryx2, and an independent reader (Python `mcap`).

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use common::{TestBus, frame};
use pipeline::record::{
    CollisionBox, LogReader, LogSummary, McapRecorder, RecorderConfig, run_recorder,
};
use pipeline::{
    AnyMessage, Decision, Error, Event, EventKind, Header, Message, MocapFrame, ModelUpdate,
    PaceMode, Pacer, RecognitionPosterior, RetargetedPose, RobotCommand, Stamper, Supervisor,
    Topic, Wire, WorldState,
};
use pipeline::{CommandMode, ForwardModel, LinkPose, Mode, ObjectPose, Origin, RECOGNITION_NOVEL};

fn one_of_each(seq: u64) -> Vec<AnyMessage> {
    let t = 2_000_000_000 + seq * 8_333_333;
    let h = |src| Header::new(src, seq, t);
    let mut world = WorldState {
        header: h(20),
        object_count: 1,
        link_count: 2,
        ..WorldState::ZERO
    };
    world.objects[0] = ObjectPose::new(
        0,
        Origin::Robot,
        [0.3, 0.0, 0.1, 0.0, 0.0, 0.5, 0.2, 0.15, 0.12],
    );
    world.links[0] = LinkPose {
        link_id: 0,
        reserved: 0,
        translation: [0.0, 0.0, 0.29],
        rotation: [0.0, 0.0, 0.0, 1.0],
    };
    world.links[1] = LinkPose {
        link_id: 1,
        reserved: 0,
        translation: [-0.034, 0.0995, 0.38],
        rotation: [0.0, 0.0, 0.0, 1.0],
    };
    let mut recog = RecognitionPosterior {
        header: h(30),
        count: 2,
        best_index: 1,
        frames: 240,
        flags: RECOGNITION_NOVEL,
        threshold: -12.5,
        ..RecognitionPosterior::ZERO
    };
    recog.action_ids[..2].copy_from_slice(&[4, 9]);
    recog.log_posterior[..2].copy_from_slice(&[-3.0, f64::NEG_INFINITY]);
    recog.log_likelihood_per_frame[..2].copy_from_slice(&[f64::NAN, -20.0]);
    let mut decision = Decision {
        header: h(40),
        action_id: 9,
        count: 1,
        ..Decision::ZERO
    };
    decision.candidate_ids[0] = 9;
    decision.forward_model[0] = ForwardModel::Robot.code();
    decision.log_prior[0] = -0.1;
    let update = ModelUpdate {
        header: h(50),
        kind: 3,
        action_id: 9,
        human_count: 3,
        robot_count: 1,
        log_likelihood_per_frame: -1.25,
        ..ModelUpdate::ZERO
    };
    vec![
        frame(1, seq).into_any(),
        RetargetedPose {
            header: h(1),
            joints: [0.1; 9],
            ..RetargetedPose::ZERO
        }
        .into_any(),
        RobotCommand {
            header: h(1),
            mode: CommandMode::Mimic.code(),
            action_id: u32::MAX,
            joints: [-0.2; 9],
            ..RobotCommand::ZERO
        }
        .into_any(),
        world.into_any(),
        Event::mode_switch(h(60), Mode::Watch).into_any(),
        recog.into_any(),
        decision.into_any(),
        update.into_any(),
    ]
}

fn config() -> RecorderConfig {
    RecorderConfig {
        link_names: vec!["torso".into(), "l_link1".into()],
        collision_boxes: vec![CollisionBox {
            id: "torso_box".into(),
            frame_id: "torso".into(),
            center: [0.0; 3],
            rotation: [0.0, 0.0, 0.0, 1.0],
            size: [0.1, 0.15, 0.2],
        }],
        metadata: BTreeMap::from([("seed".into(), "42".into())]),
        ..RecorderConfig::default()
    }
}

fn write_log(path: &Path, frames: u64) -> Vec<AnyMessage> {
    let mut rec = McapRecorder::create(path, config()).unwrap();
    let mut all = Vec::new();
    for seq in 0..frames {
        for m in one_of_each(seq) {
            rec.record(&m).unwrap();
            all.push(m);
        }
    }
    rec.finish().unwrap();
    all
}

#[test]
fn every_message_reads_back_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("all.mcap");
    let written = write_log(&path, 50);
    let back = LogReader::open_topics(&path, &Topic::ALL)
        .unwrap()
        .read_all()
        .unwrap();
    assert_eq!(back.len(), written.len());
    for (w, r) in written.iter().zip(&back) {
        assert_eq!(r.message.to_bytes(), w.to_bytes());
        assert_eq!(r.log_time, w.header().capture_time_ns);
    }
}

#[test]
fn replay_reads_only_the_inputs_in_recorded_order() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("inputs.mcap");
    let written = write_log(&path, 20);
    let inputs: Vec<AnyMessage> = written
        .into_iter()
        .filter(|m| m.topic().is_input())
        .collect();
    let back: Vec<Vec<u8>> = LogReader::open(&path)
        .unwrap()
        .map(|r| r.unwrap().message.to_bytes())
        .collect();
    assert_eq!(back.len(), 40);
    // Compared as bytes: the frames hold NaNs, which `==` would call unequal.
    assert_eq!(
        back,
        inputs.iter().map(AnyMessage::to_bytes).collect::<Vec<_>>()
    );
}

#[test]
fn foxglove_and_json_channels_have_the_exact_schema_names() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fox.mcap");
    write_log(&path, 3);
    let s = LogSummary::read(&path).unwrap();
    let expect = [
        ("/tf", "foxglove.FrameTransforms"),
        ("/scene", "foxglove.SceneUpdate"),
        ("/robot/joint_states", "foxglove.JointStates"),
        ("/robot/command", "hoapimit.json.Command"),
        ("/teacher/joint_states", "foxglove.JointStates"),
        ("/recognition", "hoapimit.json.Recognition"),
        ("/decisions", "hoapimit.json.Decision"),
        ("/model_updates", "hoapimit.json.ModelUpdate"),
        ("/events", "hoapimit.json.Event"),
    ];
    for (topic, schema) in expect {
        let c = &s.channels[topic];
        assert_eq!(
            (
                c.schema_name.as_str(),
                c.schema_encoding.as_str(),
                c.message_encoding.as_str()
            ),
            (schema, "jsonschema", "json"),
            "{topic}"
        );
    }
    assert_eq!(s.channels["/raw/mocap"].schema_name, "hoapimit.MocapFrame");
    assert_eq!(s.channels["/raw/mocap"].messages, 3);
    // The scene is written once: object sizes never changed.
    assert_eq!(s.channels["/scene"].messages, 1);
}

#[test]
fn truncated_files_give_an_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("whole.mcap");
    write_log(&path, 30);
    let bytes = std::fs::read(&path).unwrap();
    for cut in [
        0,
        5,
        8,
        100,
        bytes.len() / 2,
        bytes.len() - 20,
        bytes.len() - 1,
    ] {
        let t = dir.path().join(format!("cut{cut}.mcap"));
        std::fs::write(&t, &bytes[..cut]).unwrap();
        let result: pipeline::Result<Vec<_>> = LogReader::open(&t).and_then(|r| r.read_all());
        match result {
            Err(Error::Mcap { path, .. }) => assert_eq!(path, t),
            other => panic!("cut at {cut}: expected an MCAP error, got {other:?}"),
        }
        assert!(LogSummary::read(&t).is_err());
    }
}

#[test]
fn corrupt_files_give_an_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ok.mcap");
    write_log(&path, 30);
    let mut bytes = std::fs::read(&path).unwrap();
    let mid = bytes.len() / 2;
    for b in &mut bytes[mid..mid + 64] {
        *b ^= 0x5a;
    }
    let bad = dir.path().join("flipped.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    match LogReader::open(&bad).and_then(|r| r.read_all()) {
        Err(e) => assert!(e.to_string().contains("flipped.mcap"), "{e}"),
        Ok(v) => panic!("corruption not detected ({} messages read)", v.len()),
    }

    let text = dir.path().join("notes.mcap");
    std::fs::write(&text, b"this is not an mcap file at all").unwrap();
    assert!(matches!(
        LogReader::open(&text),
        Err(Error::Mcap {
            source: pipeline::mcap::McapError::BadMagic,
            ..
        })
    ));

    let missing = dir.path().join("missing.mcap");
    assert!(matches!(LogReader::open(&missing), Err(Error::Io { path, .. }) if path == missing));
}

#[test]
fn a_raw_message_of_the_wrong_size_is_a_bad_record() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("short.mcap");
    let mut w = pipeline::mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(&path).unwrap(),
    ))
    .unwrap();
    let schema = w
        .add_schema("hoapimit.MocapFrame", "hoapimit.layout.v1", b"{}")
        .unwrap();
    let meta = BTreeMap::from([("hoapimit.topic".to_string(), "mocap".to_string())]);
    let ch = w
        .add_channel(schema, "/raw/mocap", "hoapimit.repr_c.v1", &meta)
        .unwrap();
    let header = pipeline::mcap::records::MessageHeader {
        channel_id: ch,
        sequence: 0,
        log_time: 5,
        publish_time: 5,
    };
    w.write_to_known_channel(&header, &[0u8; 100]).unwrap();
    w.finish().unwrap();
    drop(w);
    match LogReader::open(&path).unwrap().next() {
        Some(Err(Error::BadRecord {
            actual, expected, ..
        })) => assert_eq!((actual, expected), (100, MocapFrame::SIZE)),
        other => panic!("{other:?}"),
    }
}

#[test]
fn two_recordings_of_the_same_messages_are_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    write_log(&a, 40);
    write_log(&b, 40);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn the_recorder_node_loses_nothing_from_a_120hz_pipeline_running_fast() {
    let bus = TestBus::new("rec");
    let sup = Supervisor::new(bus.0.clone());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("live.mcap");
    let rec_path = path.clone();
    let recorder = sup
        .spawn_thread("recorder", move |ctx| {
            run_recorder(ctx, &rec_path, RecorderConfig::default())
        })
        .unwrap();
    sup.wait_for_node("recorder", true, Duration::from_secs(10))
        .unwrap();
    // Give the recorder a moment to open its subscribers (they exist before the node is
    // listed as alive only once created).
    std::thread::sleep(Duration::from_millis(200));
    const FRAMES: u64 = 600;
    let source = sup
        .spawn_thread("teacher", |ctx| {
            let frames = ctx.publisher::<MocapFrame>()?;
            let events = ctx.publisher::<Event>()?;
            // 10× the real rate, on absolute deadlines.
            let mut pacer = Pacer::builder()
                .period_ns(833_333)
                .mode(PaceMode::Realtime)
                .build(ctx.clock().now_ns())?;
            let mut ev = Stamper::new(3);
            for seq in 0..FRAMES {
                let tick = pacer.wait(ctx.clock().as_ref());
                let mut f = frame(1, seq);
                f.header.capture_time_ns = tick.deadline_ns;
                frames.send(&f)?;
                if seq % 100 == 0 {
                    events.send(&Event::new(
                        ev.stamp(tick.deadline_ns),
                        EventKind::SegmentStart,
                    ))?;
                }
            }
            Ok(pacer.stats())
        })
        .unwrap();
    let pace = source.stop(Duration::from_secs(30)).unwrap().unwrap();
    assert_eq!(pace.ticks, FRAMES);
    std::thread::sleep(Duration::from_millis(100));
    let summary = recorder.stop(Duration::from_secs(30)).unwrap().unwrap();
    assert_eq!(summary.missing(), 0, "{summary}");
    assert_eq!(summary.sequence["mocap"].received, FRAMES, "{summary}");
    assert_eq!(summary.sequence["events"].received, 6, "{summary}");
    let back = LogReader::open(&path).unwrap().read_all().unwrap();
    let mocap: Vec<u64> = back
        .iter()
        .filter(|r| r.message.topic() == Topic::Mocap)
        .map(|r| r.message.header().sequence)
        .collect();
    assert_eq!(mocap, (0..FRAMES).collect::<Vec<_>>());
}

#[test]
fn an_independent_python_reader_accepts_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("py.mcap");
    write_log(&path, 12);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/check_mcap.py");
    let expected = serde_json::json!({
        "/raw/mocap": 12, "/raw/events": 12, "/raw/world": 12, "/tf": 12, "/scene": 1,
        "/robot/joint_states": 12, "/robot/command": 12, "/teacher/joint_states": 12,
        "/recognition": 12,
        "/decisions": 12, "/model_updates": 12, "/events": 12,
    });
    let out = match std::process::Command::new("python3")
        .arg(&script)
        .arg(&path)
        .arg(expected.to_string())
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            eprintln!(
                "\n*** SKIPPED an_independent_python_reader_accepts_the_recording: python3 not runnable ({e}) ***\n"
            );
            return;
        }
    };
    if out.status.code() == Some(3) {
        eprintln!(
            "\n*** SKIPPED an_independent_python_reader_accepts_the_recording: {} (pip install mcap) ***\n",
            String::from_utf8_lossy(&out.stderr).trim()
        );
        return;
    }
    assert!(
        out.status.success(),
        "python mcap reader rejected the file:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A log cut at any byte (a crash mid-write) keeps its complete chunks: `read_prefix` returns
/// exactly the first messages written, says where the damage is, and `recover` rewrites them
/// into a file strict readers accept whole, with the run's metadata.
#[test]
fn a_log_cut_anywhere_keeps_its_complete_chunks_and_recovers() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("whole.mcap");
    // 400 frames at 120 Hz span 3.3 s of log time: chunks close every 250 ms.
    let mut rec = McapRecorder::create(&path, config()).unwrap();
    let mut written = Vec::new();
    for seq in 0..400 {
        for m in one_of_each(seq) {
            rec.record(&m).unwrap();
            written.push(m);
        }
    }
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut kept_before = 0;
    for k in 1..=40 {
        let at = bytes.len() * k / 41;
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &bytes[..at]).unwrap();
        let (prefix, damage) = LogReader::open_topics(&cut, &Topic::ALL)
            .unwrap()
            .read_prefix()
            .unwrap();
        let damage = damage.expect("a cut file is damaged");
        assert_eq!(damage.file_bytes, at as u64);
        assert!(
            damage.to_string().contains("damaged after them"),
            "{damage}"
        );
        assert!(prefix.len() >= kept_before, "a longer cut keeps no less");
        kept_before = prefix.len();
        for (r, w) in prefix.iter().zip(&written) {
            assert_eq!(r.message.to_bytes(), w.to_bytes(), "cut at {at}");
        }
        if prefix.is_empty() {
            continue;
        }
        let out = dir.path().join("recovered.mcap");
        let report = pipeline::record::recover(&cut, &out).unwrap();
        assert!(report.cut.is_some());
        assert_eq!(report.metadata, 1, "the run metadata is kept");
        let back = LogReader::open_topics(&out, &Topic::ALL)
            .unwrap()
            .read_all()
            .unwrap();
        assert_eq!(back.len(), prefix.len(), "cut at {at}");
        let summary = LogSummary::read(&out).unwrap();
        assert!(summary.channels.contains_key("/tf"));
    }
    assert!(
        kept_before > written.len() / 2,
        "the last cuts keep most of the file"
    );
    // An intact file recovers to itself (nothing cut, nothing lost).
    let out = dir.path().join("again.mcap");
    let report = pipeline::record::recover(&path, &out).unwrap();
    assert!(report.cut.is_none());
    assert_eq!(
        LogReader::open_topics(&out, &Topic::ALL)
            .unwrap()
            .read_all()
            .unwrap()
            .len(),
        written.len()
    );
    // A file with nothing readable is an error naming it.
    let magic_only = dir.path().join("magic-only.mcap");
    std::fs::write(&magic_only, &bytes[..8]).unwrap();
    let e = pipeline::record::recover(&magic_only, &dir.path().join("x.mcap")).unwrap_err();
    assert!(e.to_string().contains("magic-only.mcap"), "{e}");
}
