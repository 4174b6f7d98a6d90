//! The `--set key=value` overrides of a scenario: the syntax of one pair
//! and how its value lands in the document's TOML table before the schema
//! reads it, so that an override is checked exactly as the file's own key
//! would be.

use crate::error::{Error, Result};

/// Splits a `--set` argument `key=value` at the first `=`.
pub fn parse_override(arg: &str) -> Result<(String, String)> {
    let bad = |why: &str| Error::Syntax {
        input: format!("--set {arg:?}"),
        message: format!("{why}; expects key=value with a dotted key, e.g. crack.depth_pct=30"),
    };
    let (key, value) = arg.split_once('=').ok_or_else(|| bad("no '='"))?;
    let (key, value) = (key.trim(), value.trim());
    if key.is_empty() {
        return Err(bad("empty key"));
    }
    let bare = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    };
    if !key.split('.').all(bare) {
        return Err(bad(
            "the key must be names of A-Z a-z 0-9 _ - joined by '.'",
        ));
    }
    if value.is_empty() {
        return Err(bad("empty value (write \"\" for an empty string)"));
    }
    Ok((key.to_string(), value.to_string()))
}

/// Sets `value` (TOML value text, or a bare word taken as a string) at the
/// dotted `key` of `table`, creating intermediate tables.
pub(super) fn set_dotted(table: &mut toml::Table, key: &str, value: &str) -> Result<()> {
    // Only a lone value counts: text like `1\nx = 2` is not one, so it
    // becomes a string and fails the schema instead of injecting a key.
    let parsed = value
        .parse::<toml::Value>()
        .unwrap_or_else(|_| toml::Value::String(value.to_string()));
    let parts: Vec<&str> = key.split('.').collect();
    let (last, path) = parts.split_last().expect("split yields at least one part");
    let mut here = table;
    for (i, part) in path.iter().enumerate() {
        let entry = here
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        here = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(Error::Toml {
                    document: format!("--set {key}={value}"),
                    message: format!("{} is a value, not a table", parts[..=i].join(".")),
                });
            }
        };
    }
    here.insert(last.to_string(), parsed);
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::super::test_support::{GFC, mentions, with};
    use super::super::*;

    #[test]
    fn overrides_change_values() {
        let s = with(&[
            "crack.depth_pct=30",
            "seed=9",
            "name=other-name",
            "speed.end_hz=60.5",
            "probes.angles_deg=[0, 90, 180]",
            "noise.adc_bits=12",
        ])
        .unwrap();
        assert_eq!(s.crack.depth_ratio, 0.3);
        assert_eq!(s.seed, 9);
        assert_eq!(s.name, "other-name");
        assert_eq!(
            s.speed,
            SpeedPlan::Ramp {
                start_hz: 45.0,
                end_hz: 60.5,
                rate_hz_per_s: 0.25
            }
        );
        assert_eq!(s.probes.angles[1], PI / 2.0);
        assert_eq!(s.noise.adc_bits, 12);
        assert_eq!(s.overrides.len(), 6);
        assert_eq!(s.overrides[0], ("crack.depth_pct".into(), "30".into()));
        // The source text is kept as read.
        assert_eq!(s.text, GFC);
        // Later overrides win, and whole tables can be created.
        let s = with(&[
            "crack.depth_pct=30",
            "crack.depth_pct=20",
            "run.on_unstable=\"record\"",
        ])
        .unwrap();
        assert_eq!(s.crack.depth_ratio, 0.2);
        assert_eq!(s.on_unstable, OnUnstable::Record);
    }

    #[test]
    fn parse_override_syntax() {
        assert_eq!(
            parse_override("crack.depth_pct=30").unwrap(),
            ("crack.depth_pct".to_string(), "30".to_string())
        );
        assert_eq!(
            parse_override(" probes.angles_deg = [0, 120, 240] ").unwrap(),
            ("probes.angles_deg".to_string(), "[0, 120, 240]".to_string())
        );
        assert_eq!(parse_override("a=b=c").unwrap().1, "b=c");
        for bad in [
            "crack.depth_pct",
            "=30",
            "crack..depth_pct=3",
            "crack.depth pct=3",
            "seed=",
        ] {
            let e = parse_override(bad).unwrap_err().to_string();
            mentions(&e, &["--set", bad.trim(), "key=value"]);
        }
    }
}
