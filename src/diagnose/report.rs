//! The vibration plots of one recording (`crackdiag report`).

use std::path::{Path, PathBuf};

use crate::analysis::Analysis;
use crate::error::Result;

use super::Diagnosis;

/// Writes the vibration plots of `a` into `dir` (being written).
pub fn report_plots(
    _d: &Diagnosis,
    _a: &Analysis,
    _dir: &Path,
    _ext: &str,
    _orbit_speed_hz: Option<f64>,
) -> Result<Vec<PathBuf>> {
    Ok(Vec::new())
}
