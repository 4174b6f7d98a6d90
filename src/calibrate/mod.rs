//! Calibration on the healthy machine, as engineers do it before they trust
//! a diagnosis: the rig as built read off recordings of it. A tap test at
//! rest gives the modes of the free decay ([`ring_down`]) and the rig
//! parameters those modes determine ([`rest_fit`]); a slow roll gives each
//! probe's runout ([`runout`], slow-roll compensation); [`session`] sorts
//! the recordings it is given and combines what each yields; [`rig_file`]
//! is the calibrated rig file that `crackdiag calibrate` writes and
//! `crackdiag diagnose --rig` reads, with the calibrated parameters, their
//! uncertainty and the runout.

pub mod rest_fit;
pub mod rig_file;
pub mod ring_down;
pub mod runout;
pub mod session;
