//! The `[rig_uncertainty]` and `[rig_correlation]` tables as one value: the
//! 1-sigma of each calibrated `[rig]` key and their correlations, made from
//! a covariance and turned back into one, and checked to be a covariance
//! at all (keys known and given once, correlations in [-1, 1] and positive
//! semi-definite together).

use std::collections::BTreeSet;

use nalgebra::DMatrix;

use crate::error::{Error, Result, check_range};
use crate::rig::RigTable;

/// The 1-sigma of the calibrated keys and their correlations, in the edge
/// units of the `[rig]` keys (GPa for `youngs_modulus_gpa`, ...).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Uncertainty {
    /// (key, 1-sigma), sorted by key.
    pub std: Vec<(String, f64)>,
    /// (key_a, key_b, r) with key_a < key_b, sorted; pairs not listed are
    /// uncorrelated.
    pub correlation: Vec<(String, String, f64)>,
}

impl Uncertainty {
    /// From a covariance over `keys` (edge units): sigma = sqrt of the
    /// diagonal, r = C_ab / (sigma_a sigma_b); zero correlations are left out.
    pub fn from_covariance(keys: &[&str], cov: &DMatrix<f64>) -> Result<Uncertainty> {
        let n = keys.len();
        if cov.nrows() != n || cov.ncols() != n {
            return Err(Error::range(
                "covariance",
                format!("{}x{}", cov.nrows(), cov.ncols()),
                format!("must be {n}x{n}, one row per key"),
            ));
        }
        let std: Vec<f64> = (0..n).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
        let mut out = Uncertainty {
            std: keys
                .iter()
                .map(|k| k.to_string())
                .zip(std.clone())
                .collect(),
            correlation: Vec::new(),
        };
        for i in 0..n {
            for j in i + 1..n {
                let s = std[i] * std[j];
                let r = if s > 0.0 {
                    (0.5 * (cov[(i, j)] + cov[(j, i)]) / s).clamp(-1.0, 1.0)
                } else {
                    0.0
                };
                if r != 0.0 {
                    out.correlation
                        .push((keys[i].to_string(), keys[j].to_string(), r));
                }
            }
        }
        out.canonicalise();
        out.validate()?;
        Ok(out)
    }

    /// The covariance matrix over the keys of [`std`](Self::std), in that
    /// order.
    pub fn covariance(&self) -> (Vec<String>, DMatrix<f64>) {
        let keys: Vec<String> = self.std.iter().map(|(k, _)| k.clone()).collect();
        let n = keys.len();
        let mut c = DMatrix::from_fn(
            n,
            n,
            |i, j| {
                if i == j { self.std[i].1.powi(2) } else { 0.0 }
            },
        );
        let index = |k: &str| keys.iter().position(|x| x == k);
        for (a, b, r) in &self.correlation {
            if let (Some(i), Some(j)) = (index(a), index(b)) {
                let v = r * self.std[i].1 * self.std[j].1;
                c[(i, j)] = v;
                c[(j, i)] = v;
            }
        }
        (keys, c)
    }

    /// The 1-sigma of `key`, if it was calibrated.
    pub fn std_of(&self, key: &str) -> Option<f64> {
        self.std.iter().find(|(k, _)| k == key).map(|(_, s)| *s)
    }

    /// The correlation of two keys (0 when not listed, 1 for a key with
    /// itself).
    pub fn correlation_of(&self, a: &str, b: &str) -> f64 {
        if a == b {
            return 1.0;
        }
        self.correlation
            .iter()
            .find(|(x, y, _)| (x == a && y == b) || (x == b && y == a))
            .map_or(0.0, |c| c.2)
    }

    pub(super) fn canonicalise(&mut self) {
        self.std.sort_by(|a, b| a.0.cmp(&b.0));
        for c in &mut self.correlation {
            if c.1 < c.0 {
                std::mem::swap(&mut c.0, &mut c.1);
            }
        }
        self.correlation
            .sort_by(|a, b| (&a.0, &a.1).cmp(&(&b.0, &b.1)));
    }

    /// Keys are numeric `[rig]` keys, each once; sigmas finite and not
    /// negative; each correlation between two listed keys, once, in
    /// [-1, 1], and together a positive semi-definite matrix (else no
    /// covariance has them).
    pub(super) fn validate(&self) -> Result<()> {
        let known = numeric_rig_keys();
        let mut seen = BTreeSet::new();
        for (k, s) in &self.std {
            if !known.contains(k) {
                return Err(Error::Toml {
                    document: "rig_uncertainty".into(),
                    message: format!(
                        "unknown key `{k}`: use one of the numeric [rig] keys ({})",
                        known.iter().cloned().collect::<Vec<_>>().join(", ")
                    ),
                });
            }
            if !seen.insert(k.as_str()) {
                return Err(Error::Toml {
                    document: "rig_uncertainty".into(),
                    message: format!("`{k}` is given twice"),
                });
            }
            if !(s.is_finite() && *s >= 0.0) {
                return Err(Error::range(
                    &format!("rig_uncertainty.{k}"),
                    s,
                    format!("must be finite and at least 0 (the 1-sigma of rig.{k}, in its unit)"),
                ));
            }
        }
        let mut pairs = BTreeSet::new();
        for (a, b, r) in &self.correlation {
            let key = format!("rig_correlation.\"{a}:{b}\"");
            for k in [a, b] {
                if !seen.contains(k.as_str()) {
                    return Err(Error::Toml {
                        document: "rig_correlation".into(),
                        message: format!(
                            "`{a}:{b}`: `{k}` has no 1-sigma in [rig_uncertainty] (listed there: {})",
                            seen.iter().cloned().collect::<Vec<_>>().join(", ")
                        ),
                    });
                }
            }
            if a == b {
                return Err(Error::Toml {
                    document: "rig_correlation".into(),
                    message: format!("`{a}:{b}` correlates a key with itself"),
                });
            }
            if !pairs.insert((a.min(b), a.max(b))) {
                return Err(Error::Toml {
                    document: "rig_correlation".into(),
                    message: format!("`{a}` and `{b}` are correlated twice"),
                });
            }
            check_range(&key, *r, -1.0, 1.0, "")?;
        }
        let (keys, _) = self.covariance();
        let n = keys.len();
        if n > 1 {
            let mut r = DMatrix::identity(n, n);
            for (i, a) in keys.iter().enumerate() {
                for (j, b) in keys.iter().enumerate() {
                    if i != j {
                        r[(i, j)] = self.correlation_of(a, b);
                    }
                }
            }
            let min = r.symmetric_eigenvalues().min();
            if min < -1e-9 {
                return Err(Error::range(
                    "rig_correlation",
                    format!("a matrix with smallest eigenvalue {min:.3e}"),
                    "must form a positive semi-definite correlation matrix (no covariance has these \
                     correlations)",
                ));
            }
        }
        Ok(())
    }
}

/// The keys of `[rig]` that hold numbers (every key but `preset`), from the
/// table type itself, so keys added to it are known here too.
pub(super) fn numeric_rig_keys() -> BTreeSet<String> {
    // The support and coupling keys are left out of a table when absent
    // (rigid, default); give them a value so that they are listed too.
    let every = RigTable {
        support_stiffness_n_per_m: Some(1.0),
        support_tilt_stiffness_n_m_per_rad: Some(1.0),
        coupling_radial_stiffness_n_per_m: Some(1.0),
        coupling_angular_stiffness_n_per_m: Some(1.0),
        coupling_distance_mm: Some(1.0),
        ..RigTable::default()
    };
    match serde_json::to_value(every) {
        Ok(serde_json::Value::Object(m)) => m.keys().filter(|k| *k != "preset").cloned().collect(),
        _ => BTreeSet::new(),
    }
}
