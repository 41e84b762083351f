//! Reading recordings back: the raw input messages in file order, and a channel summary.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use super::{META_TOPIC, RAW_MESSAGE_ENCODING};
use crate::error::{Error, Result};
use crate::messages::{AnyMessage, Topic};

/// One raw message read back from a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedMessage {
    /// Position among all messages of the file (0-based, every channel counted).
    pub index: u64,
    /// MCAP log time (the capture time), nanoseconds.
    pub log_time: u64,
    /// The payload, decoded from its exact bytes.
    pub message: AnyMessage,
}

/// Where a damaged recording stops being readable: what [`LogReader::read_prefix`] kept.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Cut {
    /// Messages of every channel read before the damage.
    pub messages: u64,
    /// Log time of the first of them, nanoseconds (`None`: none was read).
    pub first_log_time: Option<u64>,
    /// Log time of the last of them, nanoseconds (`None`: none was read).
    pub last_log_time: Option<u64>,
    /// Size of the file, bytes.
    pub file_bytes: u64,
    /// What the reader found where it stopped (a record cut short, a bad CRC, …).
    pub reason: String,
}

impl std::fmt::Display for Cut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let span = match (self.first_log_time, self.last_log_time) {
            (Some(a), Some(b)) => format!(
                ", the first {:.3} s of the log",
                b.saturating_sub(a) as f64 * 1e-9
            ),
            _ => String::new(),
        };
        write!(
            f,
            "{} messages read{span}; the file ({} bytes) is damaged after them: {}",
            self.messages, self.file_bytes, self.reason
        )
    }
}

/// Iterates the raw messages of chosen topics in file order (the order the recorder
/// received them), for replay. Any corruption or truncation ends the iteration with an error
/// naming the file; [`LogReader::read_prefix`] keeps what came before it instead.
pub struct LogReader {
    path: PathBuf,
    inner: mcap::io::MessageReader<BufReader<File>>,
    topics: Vec<Topic>,
    index: u64,
    first_log_time: Option<u64>,
    last_log_time: Option<u64>,
    failed: bool,
}

impl std::fmt::Debug for LogReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogReader")
            .field("path", &self.path)
            .field("topics", &self.topics)
            .field("index", &self.index)
            .finish_non_exhaustive()
    }
}

/// Linear-reader options that check every CRC the file has (chunks before their messages are
/// used, data section, summary) and refuse absurd record lengths from a corrupt length field.
pub(super) fn strict_options() -> mcap::sans_io::LinearReaderOptions {
    mcap::sans_io::LinearReaderOptions {
        prevalidate_chunk_crcs: true,
        validate_data_section_crc: true,
        validate_summary_section_crc: true,
        record_length_limit: Some(256 << 20),
        ..Default::default()
    }
}

pub(super) fn open_mcap(path: &Path) -> Result<BufReader<File>> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = File::open(path).map_err(io)?;
    // Check the magic first, so that "not an MCAP file" is the error and not a parse failure.
    let mut magic = [0u8; 8];
    let mut got = 0;
    while got < magic.len() {
        match file.read(&mut magic[got..]).map_err(io)? {
            0 => break,
            n => got += n,
        }
    }
    if got < magic.len() || magic != mcap::MAGIC {
        return Err(Error::Mcap {
            path: path.to_path_buf(),
            source: if got < magic.len() {
                mcap::McapError::UnexpectedEof
            } else {
                mcap::McapError::BadMagic
            },
        });
    }
    let file = File::open(path).map_err(io)?;
    Ok(BufReader::new(file))
}

impl LogReader {
    /// Reads the input topics ([`Topic::is_input`]: mocap frames and events).
    pub fn open(path: &Path) -> Result<Self> {
        let inputs: Vec<Topic> = Topic::ALL.into_iter().filter(|t| t.is_input()).collect();
        Self::open_topics(path, &inputs)
    }

    /// Reads the raw channels of `topics`.
    pub fn open_topics(path: &Path, topics: &[Topic]) -> Result<Self> {
        Ok(Self {
            path: path.to_path_buf(),
            inner: mcap::io::MessageReader::new_with_options(open_mcap(path)?, strict_options()),
            topics: topics.to_vec(),
            index: 0,
            first_log_time: None,
            last_log_time: None,
            failed: false,
        })
    }

    /// Every message of the chosen topics, or the first error.
    pub fn read_all(self) -> Result<Vec<RecordedMessage>> {
        self.collect()
    }

    /// The messages of the chosen topics up to the first damage (a log cut by a crash, a bad
    /// CRC), and where it is (`None`: the file is intact). Chunks are checked whole before
    /// their messages are used, so the prefix holds complete chunks only.
    ///
    /// # Errors
    /// Only for a message that is there but undecodable (an unknown schema or a wrong size:
    /// another program's file, not a cut one).
    pub fn read_prefix(mut self) -> Result<(Vec<RecordedMessage>, Option<Cut>)> {
        let mut out = Vec::new();
        while let Some(item) = self.next() {
            match item {
                Ok(m) => out.push(m),
                Err(Error::Mcap { source, .. }) => {
                    let file_bytes = std::fs::metadata(&self.path).map_or(0, |m| m.len());
                    let cut = Cut {
                        messages: self.index,
                        first_log_time: self.first_log_time,
                        last_log_time: self.last_log_time,
                        file_bytes,
                        reason: source.to_string(),
                    };
                    return Ok((out, Some(cut)));
                }
                Err(e) => return Err(e),
            }
        }
        Ok((out, None))
    }

    fn decode(&self, index: u64, m: &mcap::Message<'_>) -> Result<Option<RecordedMessage>> {
        let ch = &m.channel;
        if ch.message_encoding != RAW_MESSAGE_ENCODING {
            return Ok(None);
        }
        let schema = ch
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        let named = ch.metadata.get(META_TOPIC).cloned().unwrap_or_default();
        let topic = Topic::from_name(&named)
            .filter(|t| t.type_name() == schema)
            .ok_or_else(|| Error::UnknownSchema {
                path: self.path.clone(),
                topic: ch.topic.clone(),
                schema: schema.clone(),
                layout: ch
                    .schema
                    .as_ref()
                    .map(|s| s.encoding.clone())
                    .unwrap_or_default(),
            })?;
        if !self.topics.contains(&topic) {
            return Ok(None);
        }
        let message = AnyMessage::from_bytes(topic, &m.data).ok_or_else(|| Error::BadRecord {
            path: self.path.clone(),
            index,
            topic: ch.topic.clone(),
            schema,
            log_time: m.log_time,
            actual: m.data.len(),
            expected: topic.payload_size(),
        })?;
        Ok(Some(RecordedMessage {
            index,
            log_time: m.log_time,
            message,
        }))
    }
}

impl Iterator for LogReader {
    type Item = Result<RecordedMessage>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        loop {
            let m = match self.inner.next()? {
                Ok(m) => m,
                Err(source) => {
                    self.failed = true;
                    return Some(Err(Error::Mcap {
                        path: self.path.clone(),
                        source,
                    }));
                }
            };
            let index = self.index;
            self.index += 1;
            self.first_log_time.get_or_insert(m.log_time);
            self.last_log_time = Some(m.log_time);
            match self.decode(index, &m) {
                Ok(Some(r)) => return Some(Ok(r)),
                Ok(None) => continue,
                Err(e) => {
                    self.failed = true;
                    return Some(Err(e));
                }
            }
        }
    }
}

/// One channel of a recording.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ChannelSummary {
    /// Channel topic.
    pub topic: String,
    /// Schema name (empty if none).
    pub schema_name: String,
    /// Schema encoding.
    pub schema_encoding: String,
    /// Message encoding.
    pub message_encoding: String,
    /// Messages read.
    pub messages: u64,
}

/// Channels and message counts of a recording, from reading it end to end (so it also
/// validates the whole file).
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct LogSummary {
    /// Channels by topic.
    pub channels: BTreeMap<String, ChannelSummary>,
}

impl LogSummary {
    /// Reads `path` completely.
    pub fn read(path: &Path) -> Result<Self> {
        let mut out = Self::default();
        for m in mcap::io::MessageReader::new_with_options(open_mcap(path)?, strict_options()) {
            let m = m.map_err(|source| Error::Mcap {
                path: path.to_path_buf(),
                source,
            })?;
            let ch = &m.channel;
            out.channels
                .entry(ch.topic.clone())
                .or_insert_with(|| ChannelSummary {
                    topic: ch.topic.clone(),
                    schema_name: ch
                        .schema
                        .as_ref()
                        .map(|s| s.name.clone())
                        .unwrap_or_default(),
                    schema_encoding: ch
                        .schema
                        .as_ref()
                        .map(|s| s.encoding.clone())
                        .unwrap_or_default(),
                    message_encoding: ch.message_encoding.clone(),
                    messages: 0,
                })
                .messages += 1;
        }
        Ok(out)
    }
}
