//! The progress bar of the backward pass (`Options::progress`).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar over the backward pass's `stages` on standard error, or a hidden one unless `on`.
pub(super) fn progress_bar(on: bool, stages: usize) -> ProgressBar {
    if !on {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(stages as u64), ProgressDrawTarget::stderr());
    if let Ok(style) =
        ProgressStyle::with_template("DP backward [{bar:40}] {pos}/{len} stages, eta {eta}")
    {
        bar.set_style(style);
    }
    bar
}
