//! crackrig: a virtual copy of the cracked overhung rotor test rig of
//! "Rotordynamic Crack Diagnosis: Distinguishing Crack Depth and Location"
//! (J. Eng. Gas Turbines Power, DOI 10.1115/1.4025039). The modules follow
//! the data path, each using only those above it:
//!
//! - [`error`]: errors that name the field, the value and the allowed range
//! - [`quadrature`], [`solve`]: numerical building blocks
//! - [`rig`]: rig parameters, presets and the `[rig]` table
//! - [`crack`]: crack models and the compliance at the rotor's centre of mass (Eqs. 6, 11-22)
//! - [`dynamics`]: Eq. (2): matrices, free response (Campbell, 2X resonance, stability),
//!   harmonic balance and time integration
//! - [`maps`]: depth x location maps and loci of constant 2X resonance speed (Figs. 6-11)
//! - [`scenario`]: scenario files, speed profiles, sweeps and `--set` overrides
//! - [`daq`]: the virtual rig's instruments: probes, noise, ADC, keyphasor, per-revolution tracking
//! - [`record`]: the MCAP layout: protobuf schemas, writer, reader
//! - [`simulate`]: run-ups from scenario to recording; [`dataset`]: sweeps into datasets with a manifest
//! - [`analysis`]: tilts from probes, order tracking, the 2X Bode curve, resonance and detection
//! - [`calibrate`]: calibration on the healthy machine: the rig as built from a tap test, slow-roll runout, the calibrated rig file
//! - [`diagnose`]: crack depth and location from the 2X curve (the paper's method and a fit), and scoring
//! - [`replay`]: recordings played back in real time to stdout, UDP or a Foxglove WebSocket server
//! - [`plot`]: charts of all of the above
//! - [`output`]: output files that appear whole or not at all
//! - [`cli`]: what only the binaries share: range syntax, stdout, exit statuses

pub mod analysis;
pub mod calibrate;
pub mod charts;
pub mod cli;
pub mod crack;
pub mod daq;
pub mod dataset;
pub mod diagnose;
pub mod dynamics;
pub mod error;
pub mod faults;
pub mod maps;
pub mod model_summary;
pub mod names;
pub mod output;
/// The charts, from the `crackrig-plot` workspace crate (crates/plot).
pub use crackrig_plot as plot;
pub mod quadrature;
pub mod record;
pub mod replay;
pub mod rig;
pub mod scenario;
pub mod simulate;
pub mod solve;

pub use crack::{C45Convention, Crack, CrackModel};
pub use dynamics::Rotor;
pub use error::{Error, Result};
pub use rig::Rig;
