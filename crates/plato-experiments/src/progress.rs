//! The runner's progress bar.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A progress bar over `total` control steps of work (see
/// [`iteration_work_steps`](crate::iteration_work_steps)), hidden unless
/// wanted and stderr is a terminal.
pub(crate) fn progress_bar(total: u64, wanted: bool, name: &str) -> ProgressBar {
    let pb = ProgressBar::new(total);
    if !(wanted && std::io::stderr().is_terminal()) {
        pb.set_draw_target(ProgressDrawTarget::hidden());
        return pb;
    }
    if let Ok(style) = ProgressStyle::with_template(
        "{prefix} [{elapsed_precise}] {bar:30} {percent}% of {human_len} control steps (eta {eta}) {msg}",
    ) {
        pb.set_style(style);
    }
    pb.set_prefix(name.to_string());
    pb
}
