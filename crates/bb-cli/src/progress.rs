//! Progress on stderr: a bar with an ETA on a terminal (indicatif draws nothing when stderr
//! is not one). The fit's own lines (round, candidate, elapsed, time left) are printed
//! above the bar, so a log file shows where a long fit is too.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::time::{Duration, Instant};

/// A run shorter than this shows no bar.
const SHOW_AFTER: Duration = Duration::from_secs(1);

/// A bar that stays hidden for its first second.
fn delayed_bar(len: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Progress of a simulation, in simulated seconds; a Ctrl-C stops it at the next sample.
pub struct RunProgress {
    bar: ProgressBar,
    start: Instant,
    shown: bool,
}

impl RunProgress {
    /// For a run to `t_end` (s).
    pub fn new(t_end: f64) -> Self {
        // Milliseconds of simulated time: the bar's integer positions.
        let len = (t_end * 1e3).clamp(1.0, u64::MAX as f64 / 2.0) as u64;
        RunProgress {
            bar: delayed_bar(len, "{bar:40} {msg}  elapsed {elapsed}  ETA {eta}"),
            start: Instant::now(),
            shown: false,
        }
    }

    /// At a sample instant `t`: `false` when a stop was asked for.
    pub fn at(&mut self, t: f64) -> bool {
        if !self.shown && self.start.elapsed() >= SHOW_AFTER {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        if self.shown {
            self.bar.set_position((t * 1e3) as u64);
            self.bar.set_message(format!("t = {t:.1} s"));
        }
        !crate::interrupt::requested()
    }

    /// Remove the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Progress of a fit: the count of candidate fits done against the count the search makes
/// if it stops after the current round; a Ctrl-C stops it between candidates.
pub struct FitProgress {
    bar: ProgressBar,
}

impl FitProgress {
    /// A new bar (drawn only on a terminal).
    pub fn new() -> Self {
        let bar = ProgressBar::with_draw_target(Some(1), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} fits  elapsed {elapsed}  ETA {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        FitProgress { bar }
    }

    /// Remove the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl bb_core::fit::Progress for FitProgress {
    fn message(&mut self, line: &str) {
        self.bar.suspend(|| eprintln!("{line}"));
    }

    fn step(&mut self, done: usize, total: usize, line: &str) {
        self.bar.set_length(total.max(1) as u64);
        self.bar.set_position(done as u64);
        self.bar.suspend(|| eprintln!("{line}"));
    }

    fn cancelled(&mut self) -> bool {
        crate::interrupt::requested()
    }
}

/// A bar over a count of work units reported from any thread (the windows of a
/// prediction); drawn only on a terminal.
pub fn count_bar(what: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(1), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what}  elapsed {{elapsed}}  ETA {{eta}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}
