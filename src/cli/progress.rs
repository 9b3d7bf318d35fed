//! Progress of parallel runs on stderr: one line redrawn in place on a terminal, plain
//! lines (one per finished run) when stderr is a file or a pipe.

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// Completed fractions are kept in permille: fine enough for a display, one atomic store per step.
const SCALE: f64 = 1000.0;

pub struct Progress {
    labels: Vec<String>,
    permille: Vec<AtomicU32>,
    done: Vec<AtomicBool>,
    threads: usize,
    terminal: bool,
    start: Instant,
}

impl Progress {
    pub fn new(labels: Vec<String>, threads: usize) -> Self {
        let n = labels.len();
        Progress {
            labels,
            permille: (0..n).map(|_| AtomicU32::new(0)).collect(),
            done: (0..n).map(|_| AtomicBool::new(false)).collect(),
            threads,
            terminal: std::io::stderr().is_terminal(),
            start: Instant::now(),
        }
    }

    /// Called by a worker after every step; lock-free.
    pub fn set(&self, job: usize, fraction: f64) {
        self.permille[job].store((fraction.clamp(0.0, 1.0) * SCALE) as u32, Ordering::Relaxed);
    }

    /// The one-line display.
    fn line(&self) -> String {
        let finished = self.done.iter().filter(|d| d.load(Ordering::Relaxed)).count();
        let mut line = format!("{finished}/{} runs done on {} threads, {:.1} s", self.labels.len(), self.threads, self.start.elapsed().as_secs_f64());
        for (i, label) in self.labels.iter().enumerate() {
            let p = self.permille[i].load(Ordering::Relaxed);
            if p > 0 && !self.done[i].load(Ordering::Relaxed) {
                line.push_str(&format!("  {label} {:.0}%", p as f64 / SCALE * 100.0));
            }
        }
        line
    }

    /// Redraws the line in place (terminal only).
    pub fn redraw(&self) {
        if self.terminal {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r\x1b[2K{}", self.line());
            let _ = err.flush();
        }
    }

    /// Marks a run ended (`how`: finished, failed, skipped); without a terminal, says so on its own line.
    pub fn ended(&self, job: usize, elapsed: Duration, how: &str) {
        self.done[job].store(true, Ordering::Relaxed);
        if self.terminal {
            self.redraw();
        } else {
            eprintln!("{} {how} after {:.2} s", self.labels[job], elapsed.as_secs_f64());
        }
    }

    /// Clears the line and reports the total time.
    pub fn close(&self) {
        if self.terminal {
            eprint!("\r\x1b[2K");
        }
        eprintln!("{} runs in {:.2} s (wall)", self.labels.len(), self.start.elapsed().as_secs_f64());
    }
}
