//! Progress events of a run: what a stage reports while it works, and the plain sink
//! that prints them on stderr.

use std::io::{self, IsTerminal};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Receives progress events; the CLI can plug in a progress bar here.
pub trait ProgressSink: Send + Sync {
    /// Stage `index` (0-based) of `total` starts.
    fn stage_start(&self, index: usize, total: usize, id: &str, name: &str) {
        let _ = (index, total, id, name);
    }
    /// Progress inside a stage (`done` of `total` units of work).
    fn stage_progress(&self, index: usize, done: u64, total: u64, message: &str) {
        let _ = (index, done, total, message);
    }
    /// Stage `index` ended, successfully or not.
    fn stage_end(&self, index: usize, total: usize, id: &str, seconds: f64, ok: bool) {
        let _ = (index, total, id, seconds, ok);
    }
}

/// Progress events that go nowhere (`quiet`).
#[derive(Debug, Default)]
pub struct NoProgress;
impl ProgressSink for NoProgress {}

/// Plain progress lines on stderr: `[2/7] cp.optimize (cp) ...`. Progress inside a
/// stage is printed at most every `interval`, so logs stay short.
#[derive(Debug)]
pub struct StderrProgress {
    interval: Duration,
    state: Mutex<(usize, usize, Option<Instant>)>,
}

impl StderrProgress {
    pub fn new() -> Self {
        // A terminal gets frequent updates, a log file a line every few seconds.
        let secs = if io::stderr().is_terminal() { 0.5 } else { 5.0 };
        StderrProgress {
            interval: Duration::from_secs_f64(secs),
            state: Mutex::new((0, 0, None)),
        }
    }
}

impl Default for StderrProgress {
    fn default() -> Self {
        Self::new()
    }
}

impl ProgressSink for StderrProgress {
    fn stage_start(&self, index: usize, total: usize, id: &str, name: &str) {
        if let Ok(mut s) = self.state.lock() {
            *s = (index, total, Some(Instant::now()));
        }
        eprintln!("[{}/{total}] {name} ({id}) ...", index + 1);
    }
    fn stage_progress(&self, index: usize, done: u64, total: u64, message: &str) {
        let Ok(mut s) = self.state.lock() else { return };
        let now = Instant::now();
        // Warnings and notes are never throttled away.
        let warning = message.starts_with("warning:");
        let note = message.starts_with("note:");
        if !warning && !note && s.2.is_some_and(|t| now.duration_since(t) < self.interval) {
            return;
        }
        if note {
            eprintln!("[{}/{}]   {message}", index + 1, s.1);
            return;
        }
        s.2 = Some(now);
        eprintln!("[{}/{}]   {done}/{total} {message}", index + 1, s.1);
    }
    fn stage_end(&self, index: usize, total: usize, id: &str, seconds: f64, ok: bool) {
        let what = if ok { "done" } else { "FAILED" };
        eprintln!("[{}/{total}] {id} {what} in {seconds:.3} s", index + 1);
    }
}
