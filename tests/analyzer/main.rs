//! The crack analyzer on simulated recordings: the estimate and its
//! region, warnings and hostile files (diagnose), the fault classes of the
//! labelled dataset (classify), and the report's plots (report).

#[path = "../common/mod.rs"]
mod common;

mod classify;
mod diagnose;
mod report;
