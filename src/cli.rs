//! Pieces only the command-line tools share: the inclusive
//! `start:stop:step` range syntax of grid flags, standard output that
//! survives a closed pipe ([`stdout`]), the exit statuses ([`exit`]), and
//! the completion scripts and man pages made from a tool's command tree
//! ([`shell`]).
//! Output files that appear whole or not at all are the library's
//! ([`crate::output`]).

pub mod exit;
pub mod shell;
pub mod stdout;

use crate::error::{Error, Result};

/// Parses `start:stop:step` (inclusive of stop, within round-off) or a
/// single number. `field` names the option in errors.
pub fn parse_range(field: &str, text: &str) -> Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(':').collect();
    let num = |s: &str| -> Result<f64> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                Error::range(
                    field,
                    format!("{text:?}"),
                    "expects start:stop:step or a number, e.g. 0:60:1",
                )
            })
    };
    match parts.as_slice() {
        [one] => Ok(vec![num(one)?]),
        [a, b, s] => {
            let (a, b, s) = (num(a)?, num(b)?, num(s)?);
            if s <= 0.0 {
                return Err(Error::range(field, text, "step must be greater than 0"));
            }
            if b < a {
                return Err(Error::range(field, text, "stop must not be below start"));
            }
            let n = ((b - a) / s + 1e-9).floor() as usize;
            if n > 1_000_000 {
                return Err(Error::range(field, text, "at most 1,000,000 values"));
            }
            Ok((0..=n).map(|i| a + s * i as f64).collect())
        }
        _ => Err(Error::range(
            field,
            format!("{text:?}"),
            "expects start:stop:step or a number, e.g. 0:60:1",
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_inclusive_and_checked() {
        assert_eq!(
            parse_range("x", "0:1:0.25").unwrap(),
            vec![0.0, 0.25, 0.5, 0.75, 1.0]
        );
        assert_eq!(parse_range("x", "0:200:1").unwrap().len(), 201);
        // 0.1 steps accumulate round-off; the stop value must still be included.
        assert_eq!(parse_range("x", "0:0.3:0.1").unwrap().len(), 4);
        assert_eq!(parse_range("x", "58").unwrap(), vec![58.0]);
        for bad in ["0:1", "1:0:1", "0:1:0", "a:b:c", "0:1:-1", "0:inf:1"] {
            let e = parse_range("--depth-pct", bad).unwrap_err().to_string();
            assert!(e.contains("--depth-pct"), "{e}");
        }
    }
}
