//! What the nodes of one run share with the command that started them, as one explicit value
//! handed to every node (no process-wide statics: two runs in one process, e.g. the seeds of
//! `experiment --jobs 2`, never see each other's counters or keys).
//!
//! Only nodes running as threads of the command's process see it; a node in its own process
//! gets a fresh one (its counters then stay at zero for the command, which shows a spinner).

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::Receiver;

use crate::nodes::{Key, KeyLog};

/// Counters the learner node advances, read by the command for its progress display.
#[derive(Debug, Default)]
pub struct Progress {
    attempts: AtomicU64,
    frames: AtomicU64,
}

impl Progress {
    /// Robot attempts finished so far.
    #[must_use]
    pub fn attempts(&self) -> u64 {
        self.attempts.load(Ordering::Relaxed)
    }
    /// Teacher frames applied so far.
    #[must_use]
    pub fn frames(&self) -> u64 {
        self.frames.load(Ordering::Relaxed)
    }
    pub(crate) fn add_attempt(&self) {
        self.attempts.fetch_add(1, Ordering::Relaxed);
    }
    pub(crate) fn add_frame(&self) {
        self.frames.fetch_add(1, Ordering::Relaxed);
    }
}

/// Redraws the command's status line after each key the interactive teacher applied.
pub type StatusLine = Box<dyn Fn(&KeyLog) + Send + Sync>;

/// The run's shared state: progress counters, and for an interactive run the key stream,
/// what the keys did, and the status line to redraw.
#[derive(Default)]
pub struct Shared {
    progress: Progress,
    keys: Mutex<Option<Receiver<Key>>>,
    key_log: Mutex<KeyLog>,
    status_line: Option<StatusLine>,
}

impl std::fmt::Debug for Shared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Shared")
            .field("progress", &self.progress)
            .finish_non_exhaustive()
    }
}

impl Shared {
    /// State for a run whose interactive source reads `keys`, redrawing `status_line` (if
    /// any) after each key.
    #[must_use]
    pub fn interactive(keys: Receiver<Key>, status_line: Option<StatusLine>) -> Self {
        Self {
            keys: Mutex::new(Some(keys)),
            status_line,
            ..Self::default()
        }
    }

    /// The learner's progress counters.
    #[must_use]
    pub fn progress(&self) -> &Progress {
        &self.progress
    }

    /// What the interactive source did so far.
    #[must_use]
    pub fn key_log(&self) -> KeyLog {
        self.key_log
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    }

    /// The key stream, for the one interactive source of the run.
    pub(crate) fn take_keys(&self) -> Option<Receiver<Key>> {
        self.keys
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take()
    }

    /// Changes the key log and redraws the status line.
    pub(crate) fn update_log(&self, f: impl FnOnce(&mut KeyLog)) {
        let mut log = self
            .key_log
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        f(&mut log);
        if let Some(draw) = &self.status_line {
            draw(&log);
        }
    }
}
