//! Calibration on the healthy machine, as engineers do it before they trust
//! a diagnosis: [`runout`] estimates each probe's runout from a slow roll
//! (slow-roll compensation), and [`rig_file`] is the calibrated rig file
//! that `crackdiag calibrate` writes and `crackdiag diagnose --rig` reads,
//! with the calibrated parameters, their uncertainty and the runout.

pub mod rig_file;
pub mod runout;
