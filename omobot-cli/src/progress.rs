//! Progress bars on the terminal for the libraries' long runs (`omobot_eval::Progress`).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A progress bar in the workspace's style (hidden for fewer than two items).
pub fn progress_bar(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    let style = ProgressStyle::with_template("{prefix} {bar:40} {pos}/{len} [{elapsed_precise}, eta {eta}]")
        .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar.set_prefix(what.to_string());
    if len < 2 {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar
}

/// One bar per stage of a library run.
#[derive(Default)]
pub struct BarProgress {
    bar: std::sync::Mutex<Option<ProgressBar>>,
}

impl BarProgress {
    fn with_bar(&self, f: impl FnOnce(&ProgressBar)) {
        if let Ok(b) = self.bar.lock()
            && let Some(bar) = b.as_ref()
        {
            f(bar);
        }
    }
}

impl omobot_eval::Progress for BarProgress {
    fn begin(&self, stage: &str, total: usize) {
        if let Ok(mut b) = self.bar.lock() {
            *b = Some(progress_bar(total, stage));
        }
    }

    fn advance(&self) {
        self.with_bar(|b| b.inc(1));
    }

    fn end(&self) {
        if let Ok(mut b) = self.bar.lock()
            && let Some(bar) = b.take()
        {
            bar.finish_and_clear();
        }
    }
}
