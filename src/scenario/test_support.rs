//! Helpers shared by the scenario tests: a small GFC run-up scenario, `--set`
//! overrides applied to it, and checks of error messages and of the TOML
//! round trip.

use super::{Scenario, parse_override};
use crate::error::Result;

pub(super) const GFC: &str = r#"
name = "t"
[crack]
model = "gfc"
depth_pct = 40.0
location_mm = 6.35
[speed]
profile = "ramp"
start_hz = 45.0
end_hz = 70.0
rate_hz_per_s = 0.25
[noise]
tilt_rad_rms = 1e-5
"#;

pub(super) fn ov(pairs: &[&str]) -> Vec<(String, String)> {
    pairs.iter().map(|a| parse_override(a).unwrap()).collect()
}

pub(super) fn with(pairs: &[&str]) -> Result<Scenario> {
    Scenario::from_toml(GFC, "t.toml", &ov(pairs))
}

pub(super) fn err(pairs: &[&str]) -> String {
    with(pairs).unwrap_err().to_string()
}

/// Asserts that `msg` mentions every one of `parts`.
pub(super) fn mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "{msg:?} should mention {p:?}");
    }
}

pub(super) fn assert_round_trip(s: &Scenario) {
    let text = s.to_toml();
    let mut back =
        Scenario::from_toml(&text, "round trip", &[]).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(back.to_toml(), text);
    back.text = s.text.clone();
    back.overrides = s.overrides.clone();
    assert_eq!(&back, s, "\n{text}");
}
