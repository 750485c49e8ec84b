//! Where a pipeline says what it is doing: progress bars and notes on stderr, or nothing.

use std::fmt::Display;

use indicatif::{ProgressBar, ProgressStyle};

/// Progress bars (with rate and ETA) and notes on stderr, or silence for a library caller that
/// reports on its own. Bars are hidden when stderr is not a terminal.
#[derive(Debug, Clone, Copy, Default)]
pub struct Progress {
    quiet: bool,
}

impl Progress {
    /// Bars and notes on stderr.
    pub fn stderr() -> Self {
        Self { quiet: false }
    }

    /// Nothing shown.
    pub fn quiet() -> Self {
        Self { quiet: true }
    }

    /// A bar of `len` steps drawn with the indicatif `template`.
    pub fn bar(&self, len: u64, template: &str) -> ProgressBar {
        if self.quiet {
            return ProgressBar::hidden();
        }
        ProgressBar::new(len).with_style(
            ProgressStyle::with_template(template)
                .expect("a valid template")
                .progress_chars("=> "),
        )
    }

    /// A line on stderr.
    pub fn note(&self, line: impl Display) {
        if !self.quiet {
            eprintln!("{line}");
        }
    }

    /// `warning: ...` on stderr.
    pub fn warn(&self, what: impl Display) {
        self.note(format_args!("warning: {what}"));
    }

    /// A line printed above `bar` (or alone when the bar is hidden).
    pub fn above(&self, bar: &ProgressBar, line: impl Display) {
        if bar.is_hidden() {
            self.note(line);
        } else {
            bar.println(line.to_string());
        }
    }
}
