//! Progress display for long work: a bar on a terminal, silence otherwise.

use std::time::Duration;

use cg_engine::run::{Control, Progress};
use cg_format::status::Phase;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A progress bar for one run; hidden when stderr is not a terminal.
pub struct RunBar {
    bar: ProgressBar,
    phase: Option<Phase>,
}

impl RunBar {
    /// A bar drawing to stderr (hidden if stderr is not a terminal).
    pub fn new(label: &str) -> Self {
        let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr());
        bar.set_prefix(label.to_string());
        bar.enable_steady_tick(Duration::from_millis(250));
        Self { bar, phase: None }
    }

    /// Feed a progress report; never asks the run to stop.
    pub fn update(&mut self, p: &Progress) -> Control {
        if self.phase != Some(p.phase) {
            let template = match p.phase {
                Phase::Preparing => "{prefix} preparing packing [{bar:30}] {percent}% {elapsed}",
                _ => "{prefix} [{bar:30}] {msg} ETA {eta}",
            };
            self.bar.set_style(
                ProgressStyle::with_template(template)
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            self.phase = Some(p.phase);
        }
        self.bar.set_position((p.fraction * 1000.0) as u64);
        if p.phase == Phase::Shearing {
            self.bar.set_message(format!(
                "strain {:.3}/{:.3}, {:.0} steps/s",
                p.strain, p.strain_total, p.steps_per_second
            ));
        }
        Control::Continue
    }

    /// Remove the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
