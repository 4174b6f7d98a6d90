//! The virtual rig's recordings: `simulate` against harmonic balance and
//! its own bytes (simulate), datasets from `sweep` (sweep), the rig's
//! calibration from tap tests and slow rolls (calibrate), and the signals
//! the analyzer reads off a recording in any valid order (signals).

#[path = "../common/mod.rs"]
mod common;

mod calibrate;
mod signals;
mod simulate;
mod sweep;
