//! crackrig: a virtual copy of the cracked overhung rotor test rig of
//! "Rotordynamic Crack Diagnosis: Distinguishing Crack Depth and Location"
//! (J. Eng. Gas Turbines Power, DOI 10.1115/1.4025039). The modules follow
//! the data path, each using only modules listed before it (one file
//! excepted, docs/architecture.md):
//!
//! - [`error`]: errors that name the field, the value and the allowed range;
//!   [`names`]: the spelling of enumerated values; [`output`]: output files
//!   that appear whole or not at all
//! - [`quadrature`], [`solve`]: numerical building blocks
//! - [`rig`]: rig parameters, presets and the `[rig]` table
//! - [`crack`]: crack models and the compliance at the rotor's centre of mass (Eqs. 6, 11-22), and the breathing crack
//! - [`dynamics`]: Eq. (2): matrices, free response (Campbell, 2X resonance, stability),
//!   harmonic balance, the rotor at rest and time integration
//! - [`faults`]: faults beside the crack (misalignment, rub) and the run's fault class;
//!   [`maps`]: depth x location maps and loci (Figs. 6-11); [`model_summary`]: `crackrig model`
//! - [`daq`]: the virtual rig's instruments: probes, noise, ADC, keyphasor, per-revolution tracking
//! - [`scenario`]: scenario files, speed profiles, sweeps and `--set` overrides
//! - [`record`]: the MCAP layout: protobuf schemas, writer, streaming reader, info, doctor
//! - [`simulate`]: run-ups from scenario to recording; [`dataset`]: sweeps into datasets with a manifest and a card
//! - [`replay`]: recordings played back in real time to stdout, UDP or a Foxglove WebSocket server
//! - [`analysis`]: tilts from probes, order tracking, the 2X Bode curve, spectra, resonance, detection and fault evidence
//! - [`calibrate`]: calibration on the healthy machine: the rig as built from a tap test, slow-roll runout, the calibrated rig file
//! - [`diagnose`]: fault class, crack depth and location from the 2X curve (the paper's method and a fit), and scoring
//! - [`charts`]: what goes on each chart; [`plot`] (the `crackrig-plot` crate) draws it
//! - [`cli`]: what only the binaries share: range syntax, stdout, exit statuses,
//!   shell completions and man pages
//!
//! docs/architecture.md says what each module owns and may use; the
//! `layers` test holds the code to it.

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
#[cfg(test)]
mod layers;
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
