//! The rotor model as the library computes it, without the binaries: the
//! cracked shaft's compliance and Campbell diagram (model), properties
//! over random rigs and scenarios (properties), the breathing crack
//! (breathing), and the misaligned coupling and the seal rub
//! (misalignment, rub). One binary, so that these CPU-bound checks share
//! one link and one pool of test threads.

#[path = "../common/mod.rs"]
mod common;

mod breathing;
mod misalignment;
mod model;
mod properties;
mod rub;
