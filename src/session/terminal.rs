//! The teacher's keys from standard input: single key presses on a terminal (no echo, no
//! line buffering: `stty`, restored at the end), one key per line otherwise.

use std::io::{BufRead, IsTerminal, Read};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};

use anyhow::{Context, Result, bail};
use runtime::{KEY_HELP, Key, KeyLog};

/// The running key reader.
pub(crate) struct Keys {
    /// `stty -g` of the terminal before raw mode, to restore.
    saved: Option<String>,
    /// The first bad line of a key script.
    error: Arc<Mutex<Option<String>>>,
}

fn stty(args: &[&str]) -> Result<String> {
    let out = Command::new("stty")
        .args(args)
        .stdin(Stdio::inherit())
        .stderr(Stdio::inherit())
        .output()
        .context("running stty for the terminal's key mode")?;
    if !out.status.success() {
        bail!("stty {args:?} failed: {}", out.status);
    }
    Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

impl Keys {
    /// Starts reading keys into the interactive source of this process.
    pub(crate) fn start() -> Result<(Self, mpsc::Receiver<Key>)> {
        let (tx, rx) = mpsc::channel();
        let error = Arc::new(Mutex::new(None));
        let saved = if std::io::stdin().is_terminal() {
            match stty(&["-g"]) {
                Ok(saved) => {
                    // Single bytes as typed, no echo; Ctrl-C arrives as a key (quit,
                    // which saves).
                    stty(&["-icanon", "-echo", "-isig", "min", "1", "time", "0"])?;
                    eprintln!("keys: {KEY_HELP}\r");
                    Some(saved)
                }
                Err(e) => {
                    eprintln!("{e:#}: reading one key per line (press Enter after each)");
                    None
                }
            }
        } else {
            None
        };
        let tty = saved.is_some();
        let bad = error.clone();
        std::thread::Builder::new()
            .name("keys".into())
            .spawn(move || {
                if tty {
                    read_presses(&tx);
                } else if let Err(e) = read_lines(&tx) {
                    *bad.lock().unwrap_or_else(|e| e.into_inner()) = Some(e);
                }
                // Dropping the sender is end of input: the source presses q.
            })
            .context("starting the key reader")?;
        Ok((Self { saved, error }, rx))
    }

    /// Whether keys come from a terminal in raw mode (a status line can be redrawn).
    pub(crate) fn tty(&self) -> bool {
        self.saved.is_some()
    }

    /// Restores the terminal; fails if a line of a key script was not a key.
    pub(crate) fn finish(mut self) -> Result<()> {
        self.restore();
        if let Some(e) = self.error.lock().unwrap_or_else(|e| e.into_inner()).take() {
            bail!("{e}");
        }
        Ok(())
    }

    fn restore(&mut self) {
        if let Some(saved) = self.saved.take() {
            let _ = stty(&[saved.as_str()]);
            eprintln!();
        }
    }
}

impl Drop for Keys {
    fn drop(&mut self) {
        self.restore();
    }
}

fn read_presses(tx: &mpsc::Sender<Key>) {
    let mut stdin = std::io::stdin().lock();
    let mut byte = [0u8; 1];
    while matches!(stdin.read(&mut byte), Ok(1)) {
        let key = match byte[0] {
            // Ctrl-C, Ctrl-D: quit like q.
            3 | 4 => Some(Key::Quit),
            b => Key::from_char(char::from(b)),
        };
        match key {
            Some(k) => {
                if tx.send(k).is_err() || k == Key::Quit {
                    return;
                }
            }
            None => eprint!("\x07"),
        }
    }
}

fn read_lines(tx: &mpsc::Sender<Key>) -> Result<(), String> {
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line.map_err(|e| format!("stdin line {}: {e}", n + 1))?;
        let text = line.trim();
        if text.is_empty() {
            continue;
        }
        let mut chars = text.chars();
        let key = match (chars.next(), chars.next()) {
            (Some(c), None) => Key::from_char(c),
            _ => None,
        };
        let Some(key) = key else {
            return Err(format!(
                "stdin line {}: {text:?} is not a key (one per line: {KEY_HELP})",
                n + 1
            ));
        };
        if tx.send(key).is_err() || key == Key::Quit {
            return Ok(());
        }
    }
    Ok(())
}

/// Redraws the interactive status line on stderr after a key.
pub(super) fn status_line(log: &KeyLog) {
    let mode = log
        .mode
        .map_or("—".to_string(), |m| format!("{m:?}").to_lowercase());
    // Raw mode: return to the line start and clear it; no newline. Short enough for one line
    // of an 80-column terminal (a wrapped line cannot be cleared); the full key map was
    // printed at the start.
    eprint!(
        "\r\x1b[2K[{mode}] demos {} · manual segments {}{} · keys 1 2 f l r s g w i m . q",
        log.demos.len(),
        log.manual_segments,
        if log.segment_open { " (open)" } else { "" },
    );
}
