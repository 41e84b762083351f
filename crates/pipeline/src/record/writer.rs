//! [`McapRecorder`]: writes pipeline messages to an MCAP file (no threads, no iceoryx2).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use serde_json::{Value, json};

use super::foxglove::{self, CollisionBox};
use super::{
    CHANNEL_DECISIONS, CHANNEL_EVENTS, CHANNEL_MODEL_UPDATES, CHANNEL_RECOGNITION,
    CHANNEL_ROBOT_COMMAND, CHANNEL_ROBOT_JOINTS, CHANNEL_SCENE, CHANNEL_TEACHER_JOINTS, CHANNEL_TF,
    META_SIZE, META_TOPIC, RAW_MESSAGE_ENCODING, RAW_SCHEMA_ENCODING, raw_channel,
};
use crate::error::{Error, Result};
use crate::messages::{AnyMessage, Header, LinkPose, MocapFrame, ObjectPose, Topic};

/// What the recorder needs to know beyond the messages.
///
/// | name | default | meaning |
/// |---|---|---|
/// | `link_names` | `link0`, `link1`, … | name of [`LinkPose::link_id`] *i* in `/tf` |
/// | `object_names` | `["box"]` | name of object id *i* |
/// | `collision_boxes` | none | robot collision boxes drawn in `/scene` (Fig. 6) |
/// | `compress` | true | zstd chunks (single-threaded: the machine has two cores) |
/// | `flush_every` | 1024 | close a chunk after this many messages, so a crash loses little |
/// | `max_chunk_ns` | 250 ms | close a chunk once it spans this much log time: a crash loses at most this much (plus what is still queued to the recorder) |
/// | `metadata` | empty | run description (config, seeds) written as MCAP metadata `hoapimit.run` |
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RecorderConfig {
    /// Link names by id.
    pub link_names: Vec<String>,
    /// Object names by id.
    pub object_names: Vec<String>,
    /// Robot collision boxes.
    pub collision_boxes: Vec<CollisionBox>,
    /// zstd-compress chunks.
    pub compress: bool,
    /// Messages per chunk before a flush.
    pub flush_every: u64,
    /// Log time a chunk may span before it is closed and written, nanoseconds.
    #[serde(default = "default_max_chunk_ns")]
    pub max_chunk_ns: u64,
    /// Run metadata.
    pub metadata: BTreeMap<String, String>,
}

/// A quarter second: the loss bound of a crash (issue 16 asks for at most 1 s).
fn default_max_chunk_ns() -> u64 {
    250_000_000
}

impl Default for RecorderConfig {
    fn default() -> Self {
        Self {
            link_names: Vec::new(),
            object_names: vec!["box".into()],
            collision_boxes: Vec::new(),
            compress: true,
            flush_every: 1024,
            max_chunk_ns: default_max_chunk_ns(),
            metadata: BTreeMap::new(),
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Channels {
    raw: [u16; Topic::ALL.len()],
    tf: u16,
    scene: u16,
    robot_joints: u16,
    robot_command: u16,
    teacher_joints: u16,
    recognition: u16,
    decisions: u16,
    model_updates: u16,
    events: u16,
}

/// Writes every message it is given to raw, Foxglove and JSON channels of one MCAP file.
///
/// ```
/// use pipeline::record::{LogReader, McapRecorder, RecorderConfig};
/// use pipeline::{Event, EventKind, Header, Message};
///
/// let dir = tempfile::tempdir()?;
/// let path = dir.path().join("run.mcap");
/// let mut rec = McapRecorder::create(&path, RecorderConfig::default())?;
/// let e = Event::new(Header::new(1, 0, 1_000), EventKind::SegmentStart);
/// rec.record(&e.into_any())?;
/// rec.finish()?;
/// let back: Vec<_> = LogReader::open(&path)?.collect::<Result<_, _>>()?;
/// assert_eq!(back[0].message, e.into_any());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct McapRecorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    channels: Channels,
    config: RecorderConfig,
    since_flush: u64,
    /// Earliest and latest log time in the chunk being written (topics arrive out of time
    /// order: the teacher runs ahead of the robot).
    chunk_span: Option<(u64, u64)>,
    counts: BTreeMap<String, u64>,
    scene_sizes: Option<Vec<(u32, [f64; 3])>>,
}

impl std::fmt::Debug for McapRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapRecorder")
            .field("path", &self.path)
            .field("counts", &self.counts)
            .finish_non_exhaustive()
    }
}

fn raw_schema(topic: Topic) -> Result<Vec<u8>> {
    let nested = json!({
        "hoapimit.Header": Header::layout(),
        "hoapimit.ObjectPose": ObjectPose::layout(),
        "hoapimit.LinkPose": LinkPose::layout(),
    });
    serde_json::to_vec_pretty(&json!({
        "type_name": topic.type_name(),
        "size": topic.payload_size(),
        "alignment": 8,
        "endianness": "little",
        "documentation": "crates/pipeline/MESSAGES.md",
        "fields": topic.layout(),
        "nested": nested,
    }))
    .map_err(|source| Error::Json {
        context: "raw schema",
        source,
    })
}

impl McapRecorder {
    /// Creates (truncates) `path` and writes the header, schemas and channels.
    pub fn create(path: &Path, config: RecorderConfig) -> Result<Self> {
        let file = File::create(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mcap_err = |source| Error::Mcap {
            path: path.to_path_buf(),
            source,
        };
        let options = mcap::WriteOptions::new()
            .profile("")
            .compression(config.compress.then_some(mcap::Compression::Zstd))
            .compression_threads(0);
        let mut writer = options.create(BufWriter::new(file)).map_err(mcap_err)?;

        let mut raw = [0u16; Topic::ALL.len()];
        for (slot, topic) in raw.iter_mut().zip(Topic::ALL) {
            let schema = writer
                .add_schema(topic.type_name(), RAW_SCHEMA_ENCODING, &raw_schema(topic)?)
                .map_err(mcap_err)?;
            let meta = BTreeMap::from([
                (META_TOPIC.to_string(), topic.name().to_string()),
                (META_SIZE.to_string(), topic.payload_size().to_string()),
            ]);
            *slot = writer
                .add_channel(schema, &raw_channel(topic), RAW_MESSAGE_ENCODING, &meta)
                .map_err(mcap_err)?;
        }
        let mut json_channel = |topic: &str, schema_name: &str, schema: Value| -> Result<u16> {
            let data = serde_json::to_vec(&schema).map_err(|source| Error::Json {
                context: "JSON schema",
                source,
            })?;
            let id = writer
                .add_schema(schema_name, "jsonschema", &data)
                .map_err(mcap_err)?;
            writer
                .add_channel(id, topic, "json", &BTreeMap::new())
                .map_err(mcap_err)
        };
        use foxglove::schemas;
        let tf = json_channel(
            CHANNEL_TF,
            "foxglove.FrameTransforms",
            schemas::frame_transforms(),
        )?;
        let scene = json_channel(
            CHANNEL_SCENE,
            "foxglove.SceneUpdate",
            schemas::scene_update(),
        )?;
        let robot_joints = json_channel(
            CHANNEL_ROBOT_JOINTS,
            "foxglove.JointStates",
            schemas::joint_states(),
        )?;
        let robot_command = json_channel(
            CHANNEL_ROBOT_COMMAND,
            "hoapimit.json.Command",
            schemas::robot_command(),
        )?;
        let teacher_joints = json_channel(
            CHANNEL_TEACHER_JOINTS,
            "foxglove.JointStates",
            schemas::joint_states(),
        )?;
        let recognition = json_channel(
            CHANNEL_RECOGNITION,
            "hoapimit.json.Recognition",
            schemas::recognition(),
        )?;
        let decisions = json_channel(
            CHANNEL_DECISIONS,
            "hoapimit.json.Decision",
            schemas::decision(),
        )?;
        let model_updates = json_channel(
            CHANNEL_MODEL_UPDATES,
            "hoapimit.json.ModelUpdate",
            schemas::model_update(),
        )?;
        let events = json_channel(CHANNEL_EVENTS, "hoapimit.json.Event", schemas::event())?;

        if !config.metadata.is_empty() {
            writer
                .write_metadata(&mcap::records::Metadata {
                    name: "hoapimit.run".into(),
                    metadata: config.metadata.clone(),
                })
                .map_err(mcap_err)?;
        }
        Ok(Self {
            path: path.to_path_buf(),
            writer,
            channels: Channels {
                raw,
                tf,
                scene,
                robot_joints,
                robot_command,
                teacher_joints,
                recognition,
                decisions,
                model_updates,
                events,
            },
            config,
            since_flush: 0,
            chunk_span: None,
            counts: BTreeMap::new(),
            scene_sizes: None,
        })
    }

    fn write(&mut self, channel_id: u16, topic: &str, h: &Header, data: &[u8]) -> Result<()> {
        let header = MessageHeader {
            channel_id,
            // MCAP sequences are 32-bit; the full 64-bit number is in the raw payload.
            sequence: h.sequence as u32,
            log_time: h.capture_time_ns,
            publish_time: h.capture_time_ns,
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|source| Error::Mcap {
                path: self.path.clone(),
                source,
            })?;
        *self.counts.entry(topic.to_string()).or_insert(0) += 1;
        Ok(())
    }

    fn write_json(&mut self, channel_id: u16, topic: &str, h: &Header, v: &Value) -> Result<()> {
        let data = serde_json::to_vec(v).map_err(|source| Error::Json {
            context: "JSON channel message",
            source,
        })?;
        self.write(channel_id, topic, h, &data)
    }

    /// Writes `msg` to its raw channel and to the JSON channels derived from it.
    pub fn record(&mut self, msg: &AnyMessage) -> Result<()> {
        let topic = msg.topic();
        let h = *msg.header();
        let raw_id = self.channels.raw[topic.index()];
        self.write(raw_id, &raw_channel(topic), &h, &msg.to_bytes())?;
        let c = self.channels;
        match msg {
            AnyMessage::World(w) => {
                let v = foxglove::frame_transforms(
                    w,
                    &self.config.link_names,
                    &self.config.object_names,
                );
                self.write_json(c.tf, CHANNEL_TF, &h, &v)?;
                let sizes: Vec<(u32, [f64; 3])> = w
                    .objects()
                    .iter()
                    .filter(|o| o.is_valid())
                    .map(|o| (o.object_id, [o.pose[6], o.pose[7], o.pose[8]]))
                    .collect();
                // The scene changes rarely: write it first and whenever an object's size does.
                if self.scene_sizes.as_ref() != Some(&sizes) {
                    let v = foxglove::scene_update(
                        h.capture_time_ns,
                        &self.config.collision_boxes,
                        w.objects(),
                        &self.config.object_names,
                    );
                    self.write_json(c.scene, CHANNEL_SCENE, &h, &v)?;
                    self.scene_sizes = Some(sizes);
                }
            }
            AnyMessage::RobotCommand(cmd) => {
                let v = foxglove::command_joint_states(cmd);
                self.write_json(c.robot_joints, CHANNEL_ROBOT_JOINTS, &h, &v)?;
                let v = foxglove::robot_command(cmd, &self.config.link_names);
                self.write_json(c.robot_command, CHANNEL_ROBOT_COMMAND, &h, &v)?;
            }
            AnyMessage::Retargeted(p) => {
                let v = foxglove::pose_joint_states(p);
                self.write_json(c.teacher_joints, CHANNEL_TEACHER_JOINTS, &h, &v)?;
            }
            AnyMessage::Recognition(r) => {
                let v = foxglove::recognition(r);
                self.write_json(c.recognition, CHANNEL_RECOGNITION, &h, &v)?;
            }
            AnyMessage::Decision(d) => {
                let v = foxglove::decision(d);
                self.write_json(c.decisions, CHANNEL_DECISIONS, &h, &v)?;
            }
            AnyMessage::ModelUpdate(u) => {
                let v = foxglove::model_update(u);
                self.write_json(c.model_updates, CHANNEL_MODEL_UPDATES, &h, &v)?;
            }
            AnyMessage::Event(e) => {
                let v = foxglove::event(e);
                self.write_json(c.events, CHANNEL_EVENTS, &h, &v)?;
            }
            AnyMessage::Mocap(MocapFrame { .. }) => {}
        }
        self.since_flush += 1;
        let t = h.capture_time_ns;
        let (lo, hi) = self
            .chunk_span
            .map_or((t, t), |(a, b)| (a.min(t), b.max(t)));
        self.chunk_span = Some((lo, hi));
        if self.since_flush >= self.config.flush_every || hi - lo >= self.config.max_chunk_ns {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the current chunk and flushes it to the file.
    pub fn flush(&mut self) -> Result<()> {
        self.since_flush = 0;
        self.chunk_span = None;
        self.writer.flush().map_err(|source| Error::Mcap {
            path: self.path.clone(),
            source,
        })
    }

    /// Messages written so far, per MCAP channel topic.
    pub fn counts(&self) -> &BTreeMap<String, u64> {
        &self.counts
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the summary and footer and closes the file; returns per-channel counts.
    pub fn finish(mut self) -> Result<BTreeMap<String, u64>> {
        self.writer.finish().map_err(|source| Error::Mcap {
            path: self.path.clone(),
            source,
        })?;
        let file = self.writer.into_inner();
        file.into_inner()
            .map_err(|e| Error::Io {
                path: self.path.clone(),
                source: e.into_error(),
            })?
            .sync_all()
            .map_err(|source| Error::Io {
                path: self.path.clone(),
                source,
            })?;
        Ok(self.counts)
    }
}
