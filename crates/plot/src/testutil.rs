//! Helpers of the crate's tests: a fresh temporary directory per test and
//! the checks every written figure must pass.

use std::path::{Path, PathBuf};

use tempfile::TempDir;

use crate::theme::SIZE;

/// A fresh directory per call, so parallel tests never share files;
/// removed again when dropped.
pub(crate) fn temp_dir(tag: &str) -> TempDir {
    tempfile::Builder::new()
        .prefix(&format!("crackrig-plot-{tag}-"))
        .tempdir()
        .expect("create temp dir")
}

/// Check a written figure; with CRACKRIG_PLOT_KEEP=DIR set, also copy it
/// there for a person to look at.
pub(crate) fn assert_figure(path: &Path) {
    let bytes = std::fs::read(path).expect("figure written");
    assert!(
        bytes.len() > 5_000,
        "{} is only {} bytes",
        path.display(),
        bytes.len()
    );
    if path.extension().is_some_and(|e| e == "png") {
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR width and height, big-endian.
        let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert_eq!((w, h), SIZE);
    } else {
        let text = String::from_utf8_lossy(&bytes);
        assert!(text.starts_with("<svg width=\"1000\" height=\"700\""));
        assert!(text.trim_end().ends_with("</svg>"), "SVG not closed");
    }
    if let Ok(dir) = std::env::var("CRACKRIG_PLOT_KEEP") {
        let _ = std::fs::create_dir_all(&dir);
        if let Some(name) = path.file_name() {
            let _ = std::fs::copy(path, PathBuf::from(dir).join(name));
        }
    }
}
