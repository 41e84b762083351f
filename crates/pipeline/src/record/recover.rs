//! Rewriting a recording cut by a crash into a complete one.
//!
//! A run killed mid-write (`kill -9`, a power cut, an e-stop) leaves an MCAP file with no
//! summary and footer and, usually, a chunk cut short at its end. [`recover`] reads every
//! intact chunk (each one's CRC checked before its messages are used), keeps the run's
//! metadata records, and writes them into a new file with a summary, chunk and message
//! indexes and statistics, which any MCAP reader (Foxglove, the Python `mcap` package) opens.
//! Nothing is invented: the output holds exactly the messages of the intact prefix, with
//! their channels, schemas, sequence numbers and times.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use crate::error::{Error, Result};

use super::reader::{Cut, open_mcap, strict_options};

/// What [`recover`] kept.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Recovered {
    /// Messages written to the output.
    pub messages: u64,
    /// Channels written.
    pub channels: usize,
    /// Metadata records kept.
    pub metadata: usize,
    /// First and last log time of the messages, nanoseconds.
    pub log_time: Option<(u64, u64)>,
    /// Where the input stops being readable (`None`: it was intact).
    pub cut: Option<Cut>,
}

/// Reads the intact prefix of `input` and writes it to `output` as a complete MCAP file.
///
/// # Errors
/// [`Error::Io`] or [`Error::Mcap`] naming the file: `input` missing or not an MCAP file,
/// nothing readable in it, or `output` not writable.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered> {
    let mcap_in = |source| Error::Mcap {
        path: input.to_path_buf(),
        source,
    };
    let file_bytes = std::fs::metadata(input)
        .map_err(|source| Error::Io {
            path: input.to_path_buf(),
            source,
        })?
        .len();
    // Messages, with their channels and schemas, up to the first damage.
    let mut messages = Vec::new();
    let mut cut = None;
    let (mut first, mut last) = (None, None);
    for m in mcap::io::MessageReader::new_with_options(open_mcap(input)?, strict_options()) {
        match m {
            Ok(m) => {
                first.get_or_insert(m.log_time);
                last = Some(m.log_time);
                messages.push(m);
            }
            Err(e) => {
                cut = Some(Cut {
                    messages: messages.len() as u64,
                    first_log_time: first,
                    last_log_time: last,
                    file_bytes,
                    reason: e.to_string(),
                });
                break;
            }
        }
    }
    // The run's metadata records (written before the first chunk), up to the same damage.
    let bytes = std::fs::read(input).map_err(|source| Error::Io {
        path: input.to_path_buf(),
        source,
    })?;
    let mut metadata = Vec::new();
    let records = mcap::read::LinearReader::new_with_options(
        &bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .map_err(mcap_in)?;
    for r in records {
        match r {
            Ok(mcap::records::Record::Metadata(m)) => metadata.push(m),
            Ok(_) => {}
            Err(_) => break,
        }
    }
    if messages.is_empty() && metadata.is_empty() {
        return Err(Error::Mcap {
            path: input.to_path_buf(),
            source: mcap::McapError::UnexpectedEof,
        });
    }

    let mcap_out = |source| Error::Mcap {
        path: output.to_path_buf(),
        source,
    };
    let file = File::create(output).map_err(|source| Error::Io {
        path: output.to_path_buf(),
        source,
    })?;
    let mut writer = mcap::WriteOptions::new()
        .profile("")
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .create(BufWriter::new(file))
        .map_err(mcap_out)?;
    // Channel ids of the output by the input's.
    let mut ids: BTreeMap<u16, u16> = BTreeMap::new();
    let mut schemas: BTreeMap<u16, u16> = BTreeMap::new();
    for m in &messages {
        let ch = &m.channel;
        if ids.contains_key(&ch.id) {
            continue;
        }
        let schema_id = match &ch.schema {
            Some(s) => match schemas.get(&s.id) {
                Some(&id) => id,
                None => {
                    let id = writer
                        .add_schema(&s.name, &s.encoding, &s.data)
                        .map_err(mcap_out)?;
                    schemas.insert(s.id, id);
                    id
                }
            },
            None => 0,
        };
        let id = writer
            .add_channel(schema_id, &ch.topic, &ch.message_encoding, &ch.metadata)
            .map_err(mcap_out)?;
        ids.insert(ch.id, id);
    }
    for md in &metadata {
        writer.write_metadata(md).map_err(mcap_out)?;
    }
    for m in &messages {
        let header = mcap::records::MessageHeader {
            channel_id: ids[&m.channel.id],
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        writer
            .write_to_known_channel(&header, &m.data)
            .map_err(mcap_out)?;
    }
    writer.finish().map_err(mcap_out)?;
    let file = writer.into_inner();
    file.into_inner()
        .map_err(|e| Error::Io {
            path: output.to_path_buf(),
            source: e.into_error(),
        })?
        .sync_all()
        .map_err(|source| Error::Io {
            path: output.to_path_buf(),
            source,
        })?;
    let log_time = messages
        .iter()
        .map(|m| m.log_time)
        .min()
        .zip(messages.iter().map(|m| m.log_time).max());
    Ok(Recovered {
        messages: messages.len() as u64,
        channels: ids.len(),
        metadata: metadata.len(),
        log_time,
        cut,
    })
}
