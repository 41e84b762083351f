//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in this crate.
///
/// Parse errors of a BVH file carry the 1-based `line` where the problem was found
/// ([`Error::line`]); errors of the streaming [`crate::Retargeter`] carry the 0-based `frame`
/// index of the stream instead. No variant is ever produced by a panic: a library never
/// panics on input (STYLE.md §5).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The bytes do not start with `HIERARCHY`: this is not a BVH file.
    #[error("line {line}: not a BVH file (expected `HIERARCHY`, found {found:?})")]
    NotBvh {
        /// Line of the first token.
        line: usize,
        /// The first token (lossy UTF-8, at most 32 characters).
        found: String,
    },
    /// A token that the grammar does not allow here.
    #[error("line {line}: expected {expected}, found {found:?}")]
    Syntax {
        /// Line of the offending token.
        line: usize,
        /// What the grammar wanted.
        expected: &'static str,
        /// The token (lossy UTF-8, at most 32 characters).
        found: String,
    },
    /// The input ended where more was required.
    #[error("line {line}: input ends inside {context}")]
    Truncated {
        /// Last line of the input.
        line: usize,
        /// What was being read.
        context: &'static str,
    },
    /// A token that should be a number is not one.
    #[error("line {line}: value {index} ({token:?}) is not a number")]
    BadNumber {
        /// Line of the token.
        line: usize,
        /// 0-based position of the value on its line (or in its statement).
        index: usize,
        /// The token (lossy UTF-8, at most 32 characters).
        token: String,
    },
    /// A number is NaN or infinite.
    #[error("line {line}: value {index} ({token:?}) is not finite")]
    NonFinite {
        /// Line of the token.
        line: usize,
        /// 0-based position of the value on its line (or in its statement).
        index: usize,
        /// The token as written.
        token: String,
    },
    /// A finite number whose magnitude no BVH file uses (see [`crate::ParseLimits`]).
    #[error("line {line}: value {index} = {value} exceeds the magnitude limit {limit}")]
    ValueOutOfRange {
        /// Line of the token.
        line: usize,
        /// 0-based position of the value on its line.
        index: usize,
        /// The value.
        value: f64,
        /// The limit it exceeds.
        limit: f64,
    },
    /// A declared or accumulated size above the configured limit.
    #[error("line {line}: {what} = {declared} exceeds the limit {limit}")]
    TooLarge {
        /// Line where the size was declared or exceeded.
        line: usize,
        /// Which size (`"joints"`, `"frames"`, ...).
        what: &'static str,
        /// The declared or reached size.
        declared: u64,
        /// The limit.
        limit: u64,
    },
    /// A CHANNELS statement names an unknown channel or repeats one.
    #[error("line {line}: joint {joint:?}: {reason} channel {channel:?}")]
    BadChannel {
        /// Line of the CHANNELS statement.
        line: usize,
        /// The joint.
        joint: String,
        /// `"unknown"` or `"repeated"`.
        reason: &'static str,
        /// The channel token.
        channel: String,
    },
    /// A joint name used twice in one hierarchy.
    #[error("line {line}: joint name {name:?} is used twice")]
    DuplicateJoint {
        /// Line of the second declaration.
        line: usize,
        /// The name.
        name: String,
    },
    /// The frame time is not a positive finite number.
    #[error("line {line}: frame time {value} is not a positive number of seconds")]
    BadFrameTime {
        /// Line of the `Frame Time:` statement.
        line: usize,
        /// The value read.
        value: f64,
    },
    /// A motion line with the wrong number of values.
    #[error(
        "line {line}: motion frame {frame} has {found} values, the hierarchy declares {expected} channels"
    )]
    ChannelCount {
        /// Line of the motion row.
        line: usize,
        /// 0-based frame index.
        frame: usize,
        /// Channels declared by the hierarchy.
        expected: usize,
        /// Values found on the line.
        found: usize,
    },
    /// Fewer motion lines than `Frames:` declared.
    #[error("line {line}: {declared} frames declared but the input ends after {found}")]
    MissingFrames {
        /// Last line of the input.
        line: usize,
        /// Frames declared.
        declared: u64,
        /// Frames read.
        found: usize,
    },
    /// More motion lines than `Frames:` declared.
    #[error("line {line}: more motion lines than the {declared} frames declared")]
    ExtraFrames {
        /// Line of the first extra row.
        line: usize,
        /// Frames declared.
        declared: u64,
    },
    /// A file could not be read, or a file's content failed to parse (`source` says why).
    #[error("{}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: Box<Error>,
    },
    /// An I/O error (only from the `from_path` conveniences, always wrapped in [`Error::File`]).
    #[error("I/O error")]
    Io(#[from] std::io::Error),
    /// A mapping configuration that is not valid JSON or does not fit the schema.
    #[error("line {line}, column {column}: mapping configuration: {message}")]
    Json {
        /// 1-based line in the JSON text.
        line: usize,
        /// 1-based column.
        column: usize,
        /// serde_json's message.
        message: String,
    },
    /// A mapping configuration whose values are inconsistent.
    #[error("mapping configuration field `{field}`: {reason}")]
    Config {
        /// Dotted path of the field (`"left_arm.elbow_axis"`).
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The mapping names a joint the skeleton does not have.
    #[error("mapping field `{field}`: the skeleton has no joint {name:?}")]
    UnknownJoint {
        /// Field that named it.
        field: String,
        /// The joint name.
        name: String,
    },
    /// The mapping relates two joints of which the first is not an ancestor of the second.
    #[error("mapping field `{field}`: joint {joint:?} is not a descendant of {ancestor:?}")]
    NotDescendant {
        /// Field that named them.
        field: String,
        /// The would-be ancestor.
        ancestor: String,
        /// The joint.
        joint: String,
    },
    /// A streamed frame of the wrong length.
    #[error("frame {frame}: {found} values, expected {expected}")]
    FrameLength {
        /// 0-based stream frame index.
        frame: u64,
        /// Values expected.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// A streamed frame containing NaN or ±inf.
    #[error("frame {frame}: value {index} is {value}, not finite")]
    NonFiniteInput {
        /// 0-based stream frame index.
        frame: u64,
        /// Index of the value in the frame.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The linear map produced a non-finite angle (an absurd gain or input magnitude).
    #[error("frame {frame}: the linear map produced a non-finite angle for DOF {dof}")]
    NonFiniteOutput {
        /// 0-based stream frame index.
        frame: u64,
        /// Robot DOF index.
        dof: usize,
    },
    /// A skeleton frame was given to a retargeter built without a skeleton.
    #[error(
        "frame {frame}: skeleton channels given to a joint-space retargeter (build it with `Retargeter::for_skeleton`)"
    )]
    NoSkeleton {
        /// 0-based stream frame index.
        frame: u64,
    },
    /// Calibration pairs that cannot determine the mapping.
    #[error("calibration: {reason}")]
    Calibration {
        /// Why the fit is impossible.
        reason: String,
    },
    /// Joint limits or an origin with invalid values.
    #[error("invalid {what}: {reason}")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// What is wrong.
        reason: String,
    },
}

impl Error {
    /// The 1-based line number of a parse error, looking through [`Error::File`].
    ///
    /// `None` for errors that are not tied to a line of a BVH or JSON text.
    #[must_use]
    pub fn line(&self) -> Option<usize> {
        match self {
            Error::NotBvh { line, .. }
            | Error::Syntax { line, .. }
            | Error::Truncated { line, .. }
            | Error::BadNumber { line, .. }
            | Error::NonFinite { line, .. }
            | Error::ValueOutOfRange { line, .. }
            | Error::TooLarge { line, .. }
            | Error::BadChannel { line, .. }
            | Error::DuplicateJoint { line, .. }
            | Error::BadFrameTime { line, .. }
            | Error::ChannelCount { line, .. }
            | Error::MissingFrames { line, .. }
            | Error::ExtraFrames { line, .. }
            | Error::Json { line, .. } => Some(*line),
            Error::File { source, .. } => source.line(),
            _ => None,
        }
    }

    pub(crate) fn from_json(e: &serde_json::Error) -> Self {
        // serde_json ends its message with the position, which the error says already.
        let message = e.to_string();
        let at = format!(" at line {} column {}", e.line(), e.column());
        Error::Json {
            line: e.line(),
            column: e.column(),
            message: message.strip_suffix(&at).unwrap_or(&message).to_owned(),
        }
    }
}

/// Shorthand for `std::result::Result<T, retarget::Error>`.
pub type Result<T> = std::result::Result<T, Error>;

/// A token for an error message: lossy UTF-8, cut to 32 characters so that a hostile file
/// cannot make an error message arbitrarily long.
pub(crate) fn snippet(bytes: &[u8]) -> String {
    const MAX: usize = 32;
    let s = String::from_utf8_lossy(bytes);
    if s.chars().count() > MAX {
        let mut cut: String = s.chars().take(MAX).collect();
        cut.push('…');
        cut
    } else {
        s.into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snippet_cuts_long_tokens() {
        let long = vec![b'a'; 100];
        let s = snippet(&long);
        assert_eq!(s.chars().count(), 33);
        assert!(s.ends_with('…'));
        assert_eq!(snippet(b"abc"), "abc");
    }

    #[test]
    fn line_looks_through_file_wrapper() {
        let inner = Error::Truncated {
            line: 7,
            context: "HIERARCHY",
        };
        let e = Error::File {
            path: "x.bvh".into(),
            source: Box::new(inner),
        };
        assert_eq!(e.line(), Some(7));
        // The file is the message, the cause its source: each said once in a chain.
        assert_eq!(e.to_string(), "x.bvh");
        let cause = std::error::Error::source(&e).map(ToString::to_string);
        assert!(cause.is_some_and(|c| c.starts_with("line 7")));
        assert_eq!(Error::NoSkeleton { frame: 3 }.line(), None);
    }
}
