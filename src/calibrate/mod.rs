//! Calibration on the healthy machine: the rig as built read off recordings
//! of a tap test ([`ring_down`]: the modes of the free decay; [`rest_fit`]:
//! the rig parameters those modes determine).

pub mod rest_fit;
pub mod ring_down;
