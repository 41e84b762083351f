//! Model files: a versioned header with a checksum, a deterministic JSON body, and an atomic
//! save (temporary file in the same directory, fsync, rename, fsync of the directory).
//!
//! ```text
//! hoapimit-model v2 crc32=1a2b3c4d len=123456\n
//! {"config":{...},"actions":{...},...}          ← exactly `len` bytes, CRC-32 (IEEE) = crc32
//! ```
//!
//! The body is serde_json of [`Model`] with `float_roundtrip` (every f64 reloads bit for bit)
//! and only ordered containers, so identical histories give byte-identical files and
//! save → load → save is the identity on bytes.
//!
//! **Crash safety.** The new bytes go to `.<name>.tmp-<pid>` beside the target; it is
//! fsynced, renamed over the target (atomic on POSIX file systems), and the directory is
//! fsynced so that the rename itself survives a power cut. A process killed at any point
//! leaves the target either untouched or completely replaced: a reader never sees a partial
//! model. A leftover temporary file of a killed save is harmless and is overwritten by the
//! next save from a process with the same id.

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::model::Model;

/// The format version this build writes. It also reads version 1 (before hand offsets and
/// box tracks, issue 14): such a file loads with no offsets, so nothing is adapted until the
/// actions are demonstrated again.
pub const FORMAT_VERSION: u32 = 2;

/// The versions this build reads.
const READS: [&str; 2] = ["v1", "v2"];

/// First word of every model file.
pub const MAGIC: &str = "hoapimit-model";

/// Longest header accepted; anything longer without a newline is not a model file.
const MAX_HEADER: usize = 128;

fn excerpt(bytes: &[u8]) -> String {
    String::from_utf8_lossy(&bytes[..bytes.len().min(80)]).into_owned()
}

impl Model {
    /// The model file's bytes: header line and JSON body.
    ///
    /// # Errors
    /// [`Error::Serialize`] (not expected: every field is finite plain data).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let body = serde_json::to_vec(self).map_err(|e| Error::Serialize {
            reason: e.to_string(),
        })?;
        let crc = crc32fast::hash(&body);
        let mut out = format!(
            "{MAGIC} v{FORMAT_VERSION} crc32={crc:08x} len={}\n",
            body.len()
        )
        .into_bytes();
        out.extend_from_slice(&body);
        Ok(out)
    }

    /// Parses a model file's bytes; `path` names the file in errors.
    ///
    /// # Errors
    /// [`Error::NotAModel`], [`Error::UnknownVersion`], [`Error::BadHeader`],
    /// [`Error::TruncatedHeader`], [`Error::Truncated`], [`Error::Corrupt`] or [`Error::Malformed`], each naming `path`.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self> {
        let path_buf = || path.to_path_buf();
        let Some(nl) = bytes.iter().take(MAX_HEADER).position(|&b| b == b'\n') else {
            // No header line: a file cut inside its header, or something else entirely.
            if bytes.len() < MAX_HEADER
                && MAGIC
                    .as_bytes()
                    .starts_with(&bytes[..bytes.len().min(MAGIC.len())])
            {
                return Err(Error::TruncatedHeader {
                    path: path_buf(),
                    found: bytes.len() as u64,
                });
            }
            return Err(Error::NotAModel {
                path: path_buf(),
                found: excerpt(bytes),
            });
        };
        let header = std::str::from_utf8(&bytes[..nl]).map_err(|_| Error::NotAModel {
            path: path_buf(),
            found: excerpt(&bytes[..nl]),
        })?;
        let mut fields = header.split(' ');
        if fields.next() != Some(MAGIC) {
            return Err(Error::NotAModel {
                path: path_buf(),
                found: excerpt(header.as_bytes()),
            });
        }
        let version = fields.next().unwrap_or("");
        if !READS.contains(&version) {
            return Err(Error::UnknownVersion {
                path: path_buf(),
                found: version.to_string(),
                supported: FORMAT_VERSION,
            });
        }
        let bad_header = |reason: &str| Error::BadHeader {
            path: path_buf(),
            header: excerpt(header.as_bytes()),
            reason: reason.to_string(),
        };
        let crc = fields
            .next()
            .and_then(|f| f.strip_prefix("crc32="))
            .filter(|h| h.len() == 8)
            .and_then(|h| u32::from_str_radix(h, 16).ok())
            .ok_or_else(|| bad_header("expected crc32=<8 hex digits>"))?;
        let len = fields
            .next()
            .and_then(|f| f.strip_prefix("len="))
            .and_then(|n| n.parse::<u64>().ok())
            .ok_or_else(|| bad_header("expected len=<decimal byte count>"))?;
        if fields.next().is_some() {
            return Err(bad_header("unexpected field after len"));
        }
        let body = &bytes[nl + 1..];
        let found = body.len() as u64;
        if found < len {
            return Err(Error::Truncated {
                path: path_buf(),
                expected: len,
                found,
            });
        }
        if found > len {
            return Err(Error::Malformed {
                path: path_buf(),
                reason: format!("{} bytes after the {len}-byte body", found - len),
            });
        }
        let actual = crc32fast::hash(body);
        if actual != crc {
            return Err(Error::Corrupt {
                path: path_buf(),
                expected: crc,
                found: actual,
            });
        }
        serde_json::from_slice(body).map_err(|e| Error::Malformed {
            path: path_buf(),
            reason: e.to_string(),
        })
    }

    /// Saves atomically to `path` (see the module docs): after a crash at any point the file
    /// holds either the previous model or this one.
    ///
    /// # Errors
    /// [`Error::Io`] naming the file or directory and the operation that failed; the target
    /// is untouched and the temporary file removed.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let bytes = self.to_bytes()?;
        write_atomic(path.as_ref(), &bytes)
    }

    /// Loads a model saved by [`Model::save`].
    ///
    /// # Errors
    /// [`Error::Missing`] if there is no such file, [`Error::Io`] if it cannot be read, and
    /// the errors of [`Model::from_bytes`]; each names the file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = fs::read(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                Error::Missing {
                    path: path.to_path_buf(),
                }
            } else {
                Error::Io {
                    path: path.to_path_buf(),
                    op: "read",
                    source: e,
                }
            }
        })?;
        Self::from_bytes(&bytes, path)
    }
}

/// The temporary file a save of `path` writes first.
#[must_use]
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "model".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// temp + fsync + rename + fsync(dir). Any failure removes the temporary file.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |p: &Path, op: &'static str| {
        let p = p.to_path_buf();
        move |source| Error::Io {
            path: p,
            op,
            source,
        }
    };
    if path.file_name().is_none() {
        return Err(Error::Io {
            path: path.to_path_buf(),
            op: "save",
            source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path"),
        });
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .open(&tmp)
            .map_err(io(&tmp, "create"))?;
        f.write_all(bytes).map_err(io(&tmp, "write"))?;
        f.sync_all().map_err(io(&tmp, "fsync"))?;
        drop(f);
        fs::rename(&tmp, path).map_err(io(path, "rename"))
    })();
    if result.is_err() {
        // Best effort: the error that matters is the one being returned.
        let _ = fs::remove_file(&tmp);
        return result;
    }
    sync_dir(&dir).map_err(io(&dir, "fsync directory"))
}

#[cfg(unix)]
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    File::open(dir)?.sync_all()
}

#[cfg(not(unix))]
fn sync_dir(_dir: &Path) -> std::io::Result<()> {
    // Directories cannot be opened for syncing on this platform; the rename is as durable
    // as the file system makes it.
    let _ = File::open;
    Ok(())
}
