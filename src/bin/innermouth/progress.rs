//! The progress bar on stderr (frames, fps, ETA), silent with `--quiet` or
//! when stderr is not a terminal.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use innermouth::pipeline::Progress;

/// A frame counter with rate and ETA.
pub struct FrameBar {
    bar: ProgressBar,
}

impl FrameBar {
    /// A bar labelled `what`; hidden when `quiet`.
    pub fn new(what: &str, quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
        if quiet {
            bar.set_draw_target(ProgressDrawTarget::hidden());
        }
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} {wide_bar} {pos}/{len} frames  {per_sec}  ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_prefix(what.to_string());
        FrameBar { bar }
    }

    /// Updates from a job's progress report.
    pub fn update(&self, p: Progress) {
        if let Some(t) = p.total {
            if self.bar.length() != Some(t.max(p.done)) {
                self.bar.set_length(t.max(p.done));
            }
        }
        self.bar.set_position(p.done);
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
