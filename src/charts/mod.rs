//! What goes on each chart, in one place: [`model`] charts the model
//! (Campbell diagram, depth x location maps, loci, depth curves; `crackrig`),
//! [`diagnosis`] a diagnosis (the 2X Bode curve against the model of the
//! estimate, the map with the candidates; `crackdiag diagnose --plot-dir`),
//! [`accuracy`] a dataset's scores against noise (`crackdiag score -o`) and
//! [`vibration`] the plots a vibration engineer looks at first (`crackdiag
//! report`). The [`crate::plot`] module owns the drawing; this module owns the
//! pieces every chart shares: the file formats, the names of the files and
//! of the recording in titles, and the atomic write of each file.

pub mod accuracy;
pub mod diagnosis;
pub mod model;
pub mod vibration;

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::output::write_atomically;
use crate::plot;

/// The tilt the paper says must be resolved to tell depth from location
/// (Section 5.1) [rad].
pub const PAPER_RESOLUTION_RAD: f64 = 0.5e-4;

/// The file format of a chart (also `crackdiag --format`'s values).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Format {
    #[default]
    Png,
    Svg,
}

impl Format {
    /// The file extension, which is what tells the plot module the format.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// `dir/{stem}.{ext}`: where a chart named `stem` goes.
pub fn chart_path(dir: &Path, stem: &str, format: Format) -> PathBuf {
    dir.join(format!("{stem}.{}", format.extension()))
}

/// `dir/name.ext` -> `dir/name{suffix}.ext`.
pub fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(e) => format!("{stem}{suffix}.{}", e.to_string_lossy()),
        None => format!("{stem}{suffix}"),
    };
    path.with_file_name(name)
}

/// The recording's file name, without its directories, as titles name it.
pub fn recording_name(file: &str) -> String {
    Path::new(file)
        .file_name()
        .map_or_else(|| file.to_string(), |n| n.to_string_lossy().into_owned())
}

/// Draws a chart into `path` so that the file appears whole or not at all.
fn draw(
    path: &Path,
    f: impl FnOnce(&Path) -> std::result::Result<(), plot::PlotError>,
) -> Result<()> {
    write_atomically(path, |tmp| f(tmp).map_err(|e| Error::Model(e.to_string())))
}
