//! The crate's error type.

use std::path::PathBuf;
use std::time::Duration;

/// Everything that can go wrong in the pipeline's transport, nodes and logs.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The service-name prefix cannot be used.
    #[error("invalid service prefix {prefix:?}: {reason}")]
    InvalidPrefix {
        /// The rejected prefix.
        prefix: String,
        /// Why it was rejected.
        reason: &'static str,
    },
    /// A configuration value is out of range.
    #[error("invalid configuration: {field} = {value}: {reason}")]
    InvalidConfig {
        /// Which setting.
        field: &'static str,
        /// Its value, as text.
        value: String,
        /// The accepted range.
        reason: &'static str,
    },
    /// An iceoryx2 call failed.
    #[error("iceoryx2 {operation} failed for {name:?}: {detail}")]
    Ipc {
        /// What was being done (`open service`, `create publisher`, `send`, …).
        operation: &'static str,
        /// Service or node name.
        name: String,
        /// iceoryx2's error, as text.
        detail: String,
    },
    /// The iceoryx2 configuration file could not be loaded.
    #[error("cannot load iceoryx2 config {path}: {detail}")]
    IpcConfig {
        /// The file.
        path: PathBuf,
        /// iceoryx2's error, as text.
        detail: String,
    },
    /// No node is registered under this name.
    #[error("unknown node {name:?} (known: {known})")]
    UnknownNode {
        /// The requested name.
        name: String,
        /// Registered names, comma-separated.
        known: String,
    },
    /// A node's body returned an error or panicked.
    #[error("node {node:?} failed: {detail}")]
    NodeFailed {
        /// The node.
        node: String,
        /// Its error or panic message.
        detail: String,
    },
    /// What a node's body reported (the supervisor, which knows the node, names it).
    #[error("{0}")]
    Body(String),
    /// A node process could not be started or waited for.
    #[error("node {node:?}: process {action} failed")]
    Process {
        /// The node.
        node: String,
        /// `spawn`, `wait` or `kill`.
        action: &'static str,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A node process exited unsuccessfully or was killed.
    #[error("node {node:?} died: {status}")]
    NodeDied {
        /// The node.
        node: String,
        /// Exit status as text (`signal: 9 (SIGKILL)`, `exit status: 3`).
        status: String,
    },
    /// The environment handed to a child node process is malformed.
    #[error("child node environment variable {variable} is invalid: {detail}")]
    ChildEnv {
        /// The variable.
        variable: &'static str,
        /// What was wrong.
        detail: String,
    },
    /// Something did not happen in time.
    #[error("timed out after {waited:?} waiting for {what}")]
    Timeout {
        /// What was awaited.
        what: String,
        /// How long.
        waited: Duration,
    },
    /// A file could not be read or written.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP library rejected the file: corrupt, truncated or not MCAP.
    #[error("{path}: corrupt or truncated MCAP")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The MCAP library's error.
        #[source]
        source: mcap::McapError,
    },
    /// A raw message in an MCAP file does not decode as its schema says.
    #[error(
        "{path}: message #{index} on {topic:?} (log time {log_time} ns) has {actual} bytes, \
         schema {schema:?} needs {expected}"
    )]
    BadRecord {
        /// The file.
        path: PathBuf,
        /// Position of the message in the file (0-based).
        index: u64,
        /// MCAP channel topic.
        topic: String,
        /// Schema name.
        schema: String,
        /// Message log time.
        log_time: u64,
        /// Bytes present.
        actual: usize,
        /// Bytes required.
        expected: usize,
    },
    /// A raw channel in an MCAP file has a schema this build does not know.
    #[error("{path}: channel {topic:?} has unknown raw schema {schema:?} (layout {layout})")]
    UnknownSchema {
        /// The file.
        path: PathBuf,
        /// MCAP channel topic.
        topic: String,
        /// Schema name found.
        schema: String,
        /// Layout version found in the channel metadata.
        layout: String,
    },
    /// JSON encoding failed.
    #[error("JSON for {context}")]
    Json {
        /// What was encoded.
        context: &'static str,
        /// serde_json's error.
        #[source]
        source: serde_json::Error,
    },
    /// The recorder's writer thread is gone (it failed earlier; its error was returned then
    /// or is returned by `finish`).
    #[error("recorder for {path} is no longer running")]
    RecorderGone {
        /// The MCAP file.
        path: PathBuf,
    },
}

/// Result with the crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn ipc(
        operation: &'static str,
        name: impl Into<String>,
        detail: impl core::fmt::Debug,
    ) -> Self {
        Error::Ipc {
            operation,
            name: name.into(),
            detail: format!("{detail:?}"),
        }
    }
}

/// An error and every cause below it, each said once: `"outer: inner: innermost"`. For the
/// places that keep an error as text (a node's failure status, a report's notes); a
/// terminal reporter prints the same chain with `{:#}`.
#[must_use]
pub fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut next = e.source();
    while let Some(cause) = next {
        out.push_str(": ");
        out.push_str(&cause.to_string());
        next = cause.source();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chain_says_each_cause_once() {
        let e = Error::Io {
            path: PathBuf::from("run.mcap"),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        };
        assert_eq!(e.to_string(), "run.mcap");
        assert_eq!(chain(&e), "run.mcap: no such file");
    }
}
