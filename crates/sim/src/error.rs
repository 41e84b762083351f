//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in this crate.
///
/// Errors about a file name the file and the element (URDF) or field path / position
/// (scene JSON) where the problem was found. No variant is ever produced by a panic: a
/// library never panics on input (STYLE.md §5).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read.
    #[error("{}: cannot read", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The URDF is not well-formed XML or does not follow the URDF schema.
    #[error("{file}: element <robot>: URDF does not parse: {reason}")]
    UrdfParse {
        /// The file (or the label given for an in-memory string).
        file: String,
        /// The parser's message.
        reason: String,
    },
    /// The URDF parses but does not describe the HOAP-2 model this crate simulates.
    #[error("{file}: {element}: {reason}")]
    UrdfInvalid {
        /// The file (or the label given for an in-memory string).
        file: String,
        /// The offending element, e.g. `joint "l_elbow" <limit>`.
        element: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The scene file is not valid JSON or does not match the scene schema.
    #[error("{file}: line {line}, column {column}: {reason}")]
    SceneSyntax {
        /// The scene file (or label).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message (it names the field when one is missing or unknown).
        reason: String,
    },
    /// A scene field has a value the simulator cannot use.
    #[error("{file}: field `{element}`: {reason}")]
    SceneInvalid {
        /// The scene file (or label).
        file: String,
        /// JSON path of the field, e.g. `box.size[1]`.
        element: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A joint target (or pose given to the guard or IK) is NaN or infinite.
    #[error("DOF {dof} ({name}): value {value} is not finite")]
    NonFiniteTarget {
        /// DOF index, 0..9.
        dof: usize,
        /// DOF name.
        name: &'static str,
        /// The value.
        value: f64,
    },
    /// Playback was given waypoints and durations that do not describe an action.
    #[error("action: {reason}")]
    BadAction {
        /// What is wrong.
        reason: String,
    },
    /// A builder or configuration value out of its documented range.
    #[error("config `{field}`: {reason}")]
    Config {
        /// The parameter.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A time step that is not a positive multiple of the simulator's frame period.
    #[error("time step {dt} s is not a positive multiple of the frame period {frame_dt} s")]
    BadTimeStep {
        /// The requested step.
        dt: f64,
        /// The frame period.
        frame_dt: f64,
    },
    /// The physics engine refused to build something (should not happen for a validated
    /// model; reported instead of panicking).
    #[error("physics: {reason}")]
    Physics {
        /// What failed.
        reason: String,
    },
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

impl From<vocabulary::NonFinite> for Error {
    fn from(e: vocabulary::NonFinite) -> Self {
        Error::NonFiniteTarget {
            dof: e.dof.index(),
            name: e.dof.name(),
            value: e.value,
        }
    }
}
