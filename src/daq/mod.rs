//! The virtual rig's instruments: what a data-acquisition system attached
//! to the test rig would see, and the live order tracking a monitoring
//! system runs on it. Pure, allocation-free per sample; SI units inside
//! (m, rad, V, s).
//!
//! Per integration step the simulator, holding the inertial tilts and the
//! shaft angle, calls:
//!
//! 1. [`Keyphasor::push`] with the previous and current (t, theta): a pulse
//!    when the notch passes, timed between the samples;
//! 2. [`NoiseSource::sample`] for the probe-driver noise, then [`acquire`]
//!    (or [`ProbeChain::acquire`]): gap at each of the three probes, the
//!    probe's linear-range saturation, volts, noise, ADC; clipped samples
//!    are flagged;
//! 3. [`BlockBuilder::push`] to group samples into the blocks the recorder
//!    writes;
//! 4. and, on the monitoring side, [`ProbeArray::tilts_from_gaps`] back
//!    from the voltages and [`RevolutionTracker`] for speed, 1X and 2X once
//!    per revolution.
//!
//! Noise is stated one of three ways ([`NoiseLevel`]) and converted for the
//! probe geometry by [`NoiseFigures`]; the seed policy is in [`noise`].

pub mod adc;
pub mod blocks;
pub mod installed;
pub mod keyphasor;
pub mod noise;
pub mod order;
pub mod probes;

pub use adc::{Adc, ProbeChain, SampleOut, acquire};
pub use blocks::{Block, BlockBuilder};
pub use installed::{Installation, RunoutTerm};
pub use keyphasor::Keyphasor;
pub use noise::{NoiseFigures, NoiseLevel, NoiseSource, PROBE_NOISE_STREAMS, stream_rng};
pub use order::{FITTED_ORDERS, RevolutionSummary, RevolutionTracker};
pub use probes::{
    API670_GAP, API670_LINEAR_RANGE, API670_SENSITIVITY, DEFAULT_RADIUS, EQUAL_SPACING, ProbeArray,
};
