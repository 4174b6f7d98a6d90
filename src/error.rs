//! Errors the library reports to its users. Every rejected input names the
//! field, the value it was given and the range that is allowed, so that a
//! scenario author can fix the file without reading the source.

use std::fmt;

/// The crate's error type.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A parameter is outside the range the model supports.
    #[error("{field} = {value} is out of range: {allowed}")]
    OutOfRange {
        field: String,
        value: String,
        allowed: String,
    },
    /// A name (preset, crack model, convention, ...) that is not known.
    #[error("{field} = {value:?} is not known: use one of {allowed}")]
    UnknownName {
        field: String,
        value: String,
        allowed: String,
    },
    /// A TOML document that does not parse or does not match the schema.
    #[error("{context}: {message}")]
    Parse { context: String, message: String },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// The model was asked for something it cannot give (for example a 2X
    /// resonance of a rotor whose forward mode never meets 2n).
    #[error("{0}")]
    Model(String),
}

/// Shorthand used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An out-of-range error for a numeric field.
    pub fn range(field: &str, value: impl fmt::Display, allowed: impl Into<String>) -> Self {
        Error::OutOfRange {
            field: field.to_string(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// An unknown-name error for an enumerated field.
    pub fn unknown(field: &str, value: &str, allowed: &[&str]) -> Self {
        Error::UnknownName {
            field: field.to_string(),
            value: value.to_string(),
            allowed: allowed.join(", "),
        }
    }

    /// An I/O error with the path it concerns.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}

/// Checks that `value` is finite and within `[lo, hi]`, naming `field` and its
/// unit in the error.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<f64> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Err(Error::range(
            field,
            value,
            format!("must be between {lo} and {hi}{unit}"),
        ))
    }
}

/// Checks that `value` is finite and strictly positive and at most `hi`.
pub fn check_positive(field: &str, value: f64, hi: f64, unit: &str) -> Result<f64> {
    if value.is_finite() && value > 0.0 && value <= hi {
        Ok(value)
    } else {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Err(Error::range(
            field,
            value,
            format!("must be greater than 0 and at most {hi}{unit}"),
        ))
    }
}
