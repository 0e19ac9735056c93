//! PNG plots of a solve (placeholder until the plotting backend is wired).

use std::path::Path;

use crate::problems::{Summary, TraceRow};

/// Writes the plots of one solve into `dir`.
pub fn solve_plots(_dir: &Path, _summary: &Summary, _trace: &[TraceRow]) -> anyhow::Result<()> {
    Ok(())
}
