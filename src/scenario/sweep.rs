//! Factorial sweeps: a sweep file names a base scenario and lists levels for
//! some of its keys; the cases are the full cartesian product of the levels,
//! each repeated for a number of seeded replicates. A case is nothing more
//! than the base scenario plus `--set` overrides, so any single case can be
//! reproduced with `crackrig simulate BASE --set ...` from its overrides.
//!
//! Order: the first factor written varies slowest and replicates innermost,
//! so case `index = combination * replicates + replicate`, with combinations
//! counted in mixed radix over the factors as written.
//!
//! Variants: a run whose fault classes differ is not a factorial (a
//! misalignment has keys a rub has not), so a sweep may also list named
//! variants, each a set of overrides:
//!
//! ```toml
//! [[sweep.variants]]
//! name = "misaligned-0.2mm"
//! set = { "crack.model" = "none", "misalignment.offset_mm" = 0.2 }
//! ```
//!
//! The variants act as one more factor, `variant`, written before all the
//! others (so it varies slowest): each case takes one variant's overrides,
//! then the factors' levels. Its name is part of the case id and fills the
//! manifest's `factor_variant` column. A key may not be both in a variant
//! and a factor (which would win would be a matter of order).
//!
//! Seed policy: a case's seed is the base scenario's seed plus its replicate
//! index (0-based). Replicate 0 reproduces the base seed, and every case of
//! one replicate shares a seed, so factor levels are compared on the same
//! noise draw (common random numbers) and replicates give the spread.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde::de::{self, MapAccess, SeqAccess, Visitor};

use super::{Scenario, check_name};
use crate::error::{Error, Result};

/// Most cases a sweep may expand to (replicates included).
pub const MAX_CASES: usize = 1_000_000;

/// A factorial sweep over a base scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    pub name: String,
    /// The base scenario file, resolved against the sweep file's directory.
    pub base_path: PathBuf,
    /// The base scenario's text.
    pub base_text: String,
    /// Dotted scenario keys with their levels, in the order written; with
    /// variants, `variant` first, whose levels are their names.
    pub factors: Vec<(String, Vec<toml::Value>)>,
    /// The named variants and their overrides (empty: none).
    pub variants: Vec<Variant>,
    /// Seeds per combination of levels, at least 1.
    pub replicates: u32,
    /// The sweep file's text.
    pub text: String,
    /// `sweep.base` as written, and the byte range of its value (quotes
    /// included) in `text`.
    base_ref: (String, std::ops::Range<usize>),
}

/// A named set of overrides ([module doc](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    pub name: String,
    /// Dotted scenario keys and their values, in the order written.
    pub set: Vec<(String, toml::Value)>,
}

/// The factor the variants make.
pub const VARIANT_FACTOR: &str = "variant";

/// One case of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Position in [`Sweep::cases`].
    pub index: usize,
    /// Unique and filename-safe, e.g. `c0007-depth20-loc6.35-noise1e-5-r1`;
    /// also the case's scenario name.
    pub id: String,
    /// The `--set` overrides that turn the base into this case: the factor
    /// levels, then `seed` and `name`.
    pub overrides: Vec<(String, String)>,
    /// The factor levels of this case as (dotted key, TOML value text).
    pub factors: Vec<(String, String)>,
    /// Replicate index, 0-based.
    pub replicate: u32,
    pub seed: u64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    sweep: SweepTable,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepTable {
    base: toml::Spanned<String>,
    name: String,
    #[serde(default = "one")]
    replicates: u32,
    #[serde(default)]
    factors: Node,
    #[serde(default)]
    variants: Vec<VariantTable>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct VariantTable {
    name: String,
    set: Node,
}

fn one() -> u32 {
    1
}

/// A TOML value whose tables keep their keys in document order, recovered
/// from the key spans (`toml::Table` sorts its keys, and "first factor
/// slowest" must mean the first one written).
#[derive(Debug)]
enum Node {
    Table(Vec<(String, Node)>),
    Leaf(toml::Value),
}

impl Default for Node {
    fn default() -> Self {
        Node::Table(Vec::new())
    }
}

impl<'de> Deserialize<'de> for Node {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        d.deserialize_any(NodeVisitor)
    }
}

struct NodeVisitor;

impl<'de> Visitor<'de> for NodeVisitor {
    type Value = Node;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a list of levels")
    }

    fn visit_bool<E>(self, v: bool) -> std::result::Result<Node, E> {
        Ok(Node::Leaf(toml::Value::Boolean(v)))
    }

    fn visit_i64<E>(self, v: i64) -> std::result::Result<Node, E> {
        Ok(Node::Leaf(toml::Value::Integer(v)))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<Node, E> {
        i64::try_from(v)
            .map(|v| Node::Leaf(toml::Value::Integer(v)))
            .map_err(|_| E::custom("integer out of range"))
    }

    fn visit_f64<E>(self, v: f64) -> std::result::Result<Node, E> {
        Ok(Node::Leaf(toml::Value::Float(v)))
    }

    fn visit_str<E>(self, v: &str) -> std::result::Result<Node, E> {
        Ok(Node::Leaf(toml::Value::String(v.to_string())))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Node, A::Error> {
        let mut levels = Vec::new();
        while let Some(v) = seq.next_element::<toml::Value>()? {
            levels.push(v);
        }
        Ok(Node::Leaf(toml::Value::Array(levels)))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<Node, A::Error> {
        let mut entries = Vec::new();
        while let Some(key) = map.next_key::<toml::Spanned<String>>()? {
            let start = key.span().start;
            entries.push((start, key.into_inner(), map.next_value::<Node>()?));
        }
        entries.sort_by_key(|(start, _, _)| *start);
        Ok(Node::Table(
            entries.into_iter().map(|(_, k, v)| (k, v)).collect(),
        ))
    }
}

/// Flattens nested tables into dotted keys, so that `crack.depth_pct = [..]`
/// (a dotted TOML key) means the same as `"crack.depth_pct" = [..]`.
fn flatten(prefix: &str, node: Node, out: &mut Vec<(String, toml::Value)>) {
    match node {
        Node::Leaf(v) => out.push((prefix.to_string(), v)),
        Node::Table(entries) => {
            for (k, v) in entries {
                let key = if prefix.is_empty() {
                    k
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
    }
}

impl Sweep {
    /// Reads a sweep file and its base scenario. Checks the sweep's own
    /// structure; [`Sweep::validate_all`] checks the levels.
    pub fn from_file(path: &Path) -> Result<Sweep> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let source = path.display().to_string();
        let parse = |message: String| Error::Toml {
            document: source.clone(),
            message,
        };
        let file: SweepFile =
            toml::from_str(&text).map_err(|e| parse(e.to_string().trim_end().to_string()))?;
        let table = file.sweep;
        check_name("sweep.name", &table.name)?;
        if table.replicates == 0 {
            return Err(Error::range("sweep.replicates", 0, "must be at least 1"));
        }
        let mut flat = Vec::new();
        flatten("", table.factors, &mut flat);
        let mut factors: Vec<(String, Vec<toml::Value>)> = Vec::new();
        let mut combinations: usize = 1;
        for (key, value) in flat {
            let field = format!("sweep.factors.\"{key}\"");
            if factors.iter().any(|(k, _)| *k == key) {
                return Err(parse(format!("{field} is given twice")));
            }
            if key == "name" {
                return Err(parse(format!(
                    "{field}: a case's name is its id, so name cannot be a factor"
                )));
            }
            if key == VARIANT_FACTOR {
                return Err(parse(format!(
                    "{field}: the variants are listed as [[sweep.variants]], not as a factor"
                )));
            }
            let levels = match value {
                toml::Value::Array(levels) if !levels.is_empty() => levels,
                toml::Value::Array(_) => {
                    return Err(Error::range(&field, "[]", "must list at least one level"));
                }
                other => {
                    return Err(Error::range(
                        &field,
                        other,
                        "must be a list of levels, e.g. [20.0, 40.0]",
                    ));
                }
            };
            if key == "seed"
                && !levels
                    .iter()
                    .all(|v| v.as_integer().is_some_and(|s| s >= 0))
            {
                return Err(Error::range(
                    &field,
                    toml::Value::Array(levels),
                    "must list non-negative integers",
                ));
            }
            combinations = combinations.saturating_mul(levels.len());
            factors.push((key, levels));
        }
        let variants = variants(table.variants, &factors, &parse)?;
        if !variants.is_empty() {
            combinations = combinations.saturating_mul(variants.len());
            let names = variants
                .iter()
                .map(|v| toml::Value::String(v.name.clone()))
                .collect();
            factors.insert(0, (VARIANT_FACTOR.to_string(), names));
        }
        if combinations.saturating_mul(table.replicates as usize) > MAX_CASES {
            return Err(parse(format!(
                "the sweep expands to more than {MAX_CASES} cases (levels multiplied, times \
                 sweep.replicates = {})",
                table.replicates
            )));
        }
        let base_path = path
            .parent()
            .unwrap_or_else(|| Path::new(""))
            .join(table.base.get_ref());
        let base_text =
            std::fs::read_to_string(&base_path).map_err(|e| Error::io(&base_path, e))?;
        // Read the seed now so that `cases` cannot fail; the rest of the
        // base is checked case by case in `validate_all`.
        toml::from_str::<toml::Table>(&base_text).map_err(|e| Error::Toml {
            document: base_path.display().to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        Ok(Sweep {
            name: table.name,
            base_path,
            base_text,
            factors,
            variants,
            replicates: table.replicates,
            text,
            base_ref: (table.base.get_ref().clone(), table.base.span()),
        })
    }

    /// The sweep file's text with `sweep.base` naming `base` instead, and
    /// nothing else changed (the text itself when it already names it).
    pub fn text_with_base(&self, base: &str) -> String {
        let (written, span) = &self.base_ref;
        if written == base {
            return self.text.clone();
        }
        let mut text = self.text.clone();
        text.replace_range(span.clone(), &toml::Value::String(base.into()).to_string());
        text
    }

    /// The base scenario's seed (0 when it gives none).
    fn base_seed(&self) -> u64 {
        toml::from_str::<toml::Table>(&self.base_text)
            .ok()
            .and_then(|t| t.get("seed").and_then(toml::Value::as_integer))
            .map_or(0, |s| s.max(0) as u64)
    }

    /// Number of cases, replicates included.
    pub fn len(&self) -> usize {
        self.factors
            .iter()
            .map(|(_, levels)| levels.len())
            .product::<usize>()
            * self.replicates as usize
    }

    /// Whether the sweep has no cases (never, once read).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every case, first factor slowest, replicates innermost.
    pub fn cases(&self) -> Vec<Case> {
        let total = self.len();
        let width = (total.saturating_sub(1)).to_string().len().max(4);
        let base_seed = self.base_seed();
        let mut cases = Vec::with_capacity(total);
        for index in 0..total {
            let replicate = (index % self.replicates as usize) as u32;
            let mut rest = index / self.replicates as usize;
            // Mixed radix with the last factor fastest.
            let mut picks = vec![0usize; self.factors.len()];
            for (pick, (_, levels)) in picks.iter_mut().zip(&self.factors).rev() {
                *pick = rest % levels.len();
                rest /= levels.len();
            }
            let mut id = format!("c{index:0width$}");
            let mut factors = Vec::with_capacity(self.factors.len());
            let mut seed = base_seed;
            for ((key, levels), &pick) in self.factors.iter().zip(&picks) {
                let level = &levels[pick];
                if key == "seed" {
                    seed = level.as_integer().map_or(seed, |s| s as u64);
                }
                // One-level factors set a constant for the whole sweep and
                // would only lengthen every id; a variant is its name.
                if levels.len() > 1 {
                    id.push('-');
                    if key != VARIANT_FACTOR {
                        id.push_str(&abbreviation(key));
                    }
                    id.push_str(&id_value(level));
                }
                factors.push((key.clone(), level.to_string()));
            }
            id.push_str(&format!("-r{replicate}"));
            let seed = seed.saturating_add(u64::from(replicate));
            let mut overrides: Vec<(String, String)> = Vec::new();
            for (key, level) in &factors {
                if key == VARIANT_FACTOR {
                    let name = self.factors[0].1[picks[0]].as_str().unwrap_or_default();
                    if let Some(v) = self.variants.iter().find(|v| v.name == name) {
                        overrides.extend(v.set.iter().map(|(k, x)| (k.clone(), x.to_string())));
                    }
                } else {
                    overrides.push((key.clone(), level.clone()));
                }
            }
            overrides.push(("seed".into(), seed.to_string()));
            overrides.push(("name".into(), format!("{id:?}")));
            cases.push(Case {
                index,
                id,
                overrides,
                factors,
                replicate,
                seed,
            });
        }
        cases
    }

    /// The scenario of one case: the base with the case's overrides.
    pub fn scenario(&self, case: &Case) -> Result<Scenario> {
        Scenario::from_toml(
            &self.base_text,
            &self.base_path.display().to_string(),
            &case.overrides,
        )
    }

    /// Builds every case's scenario, so that a bad level fails before any
    /// simulation; the error names the case and the key.
    pub fn validate_all(&self) -> Result<()> {
        for case in self.cases() {
            self.scenario(&case).map_err(|e| Error::Toml {
                document: format!("sweep {}, case {}", self.name, case.id),
                message: e.to_string(),
            })?;
        }
        Ok(())
    }
}

/// The variants of a sweep file, checked: names unique and filename-safe,
/// each setting at least one key, none of them a factor's, `seed` or
/// `name`.
fn variants(
    tables: Vec<VariantTable>,
    factors: &[(String, Vec<toml::Value>)],
    parse: &dyn Fn(String) -> Error,
) -> Result<Vec<Variant>> {
    let mut out: Vec<Variant> = Vec::new();
    for (i, t) in tables.into_iter().enumerate() {
        let field = format!("sweep.variants[{i}]");
        check_name(&format!("{field}.name"), &t.name)?;
        if out.iter().any(|v| v.name == t.name) {
            return Err(parse(format!(
                "{field}.name = {:?} names two variants",
                t.name
            )));
        }
        let mut set = Vec::new();
        flatten("", t.set, &mut set);
        if set.is_empty() {
            return Err(parse(format!(
                "{field}.set is empty: a variant sets at least one key"
            )));
        }
        for (key, _) in &set {
            if key == "name" || key == "seed" {
                return Err(parse(format!(
                    "{field}.set.\"{key}\": a case's {key} comes from the sweep (its id, the seed policy)"
                )));
            }
            if factors.iter().any(|(k, _)| k == key) {
                return Err(parse(format!(
                    "{field}.set.\"{key}\" is also a factor: give it in one place"
                )));
            }
        }
        out.push(Variant { name: t.name, set });
    }
    Ok(out)
}

/// The short label of a factor in case ids.
fn abbreviation(key: &str) -> String {
    let last = key.rsplit('.').next().unwrap_or(key);
    if key.starts_with("noise.") && last.ends_with("_rms") {
        return "noise".into();
    }
    match last {
        "location_mm" => "loc".into(),
        "mass_eccentricity_kg_m" => "imb".into(),
        _ => last.split('_').next().unwrap_or(last).to_string(),
    }
}

/// A level written for a file name: numbers short (exponents for the very
/// small and large), strings and arrays with anything unsafe replaced.
fn id_value(v: &toml::Value) -> String {
    let raw = match v {
        toml::Value::Float(f) => {
            let a = f.abs();
            if a != 0.0 && !(1e-3..1e6).contains(&a) {
                format!("{f:e}")
            } else {
                f.to_string()
            }
        }
        toml::Value::Array(items) => items.iter().map(id_value).collect::<Vec<_>>().join("_"),
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    raw.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
name = "base"
seed = 7
[crack]
model = "gfc"
depth_pct = 40.0
location_mm = 6.35
[speed]
profile = "ramp"
start_hz = 50.0
end_hz = 58.0
rate_hz_per_s = 1.0
[noise]
tilt_rad_rms = 1e-5
"#;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn sweep_with(factors: &str, replicates: &str) -> Result<Sweep> {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "base.toml", BASE);
        let p = write(
            dir.path(),
            "s.toml",
            &format!(
                "[sweep]\nbase = \"base.toml\"\nname = \"s\"\n{replicates}\n[sweep.factors]\n{factors}"
            ),
        );
        Sweep::from_file(&p)
    }

    #[test]
    fn cases_are_the_product_in_written_order() {
        let s = sweep_with(
            "\"noise.tilt_rad_rms\" = [0.0, 1e-5, 5e-5, 1e-4]\n\
             crack.location_mm = [6.35, 30.0]\n\
             \"crack.depth_pct\" = [20.0, 40.0]\n\
             \"daq.sample_rate_hz\" = [5000.0]\n",
            "replicates = 2",
        )
        .unwrap();
        let keys: Vec<_> = s.factors.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(
            keys,
            [
                "noise.tilt_rad_rms",
                "crack.location_mm",
                "crack.depth_pct",
                "daq.sample_rate_hz"
            ]
        );
        let cases = s.cases();
        assert_eq!(cases.len(), 4 * 2 * 2 * 2);
        assert_eq!(s.len(), 32);
        assert_eq!(cases[0].id, "c0000-noise0-loc6.35-depth20-r0");
        assert_eq!(cases[1].id, "c0001-noise0-loc6.35-depth20-r1");
        assert_eq!(cases[2].id, "c0002-noise0-loc6.35-depth40-r0");
        assert_eq!(cases[7].id, "c0007-noise0-loc30-depth40-r1");
        assert_eq!(cases[9].id, "c0009-noise1e-5-loc6.35-depth20-r1");
        assert_eq!(cases[31].id, "c0031-noise1e-4-loc30-depth40-r1");
        let mut ids: Vec<_> = cases.iter().map(|c| c.id.clone()).collect();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), 32);
        for (i, c) in cases.iter().enumerate() {
            assert_eq!(c.index, i);
            assert_eq!(c.seed, 7 + u64::from(c.replicate));
            assert!(
                c.id.chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || "._-".contains(ch))
            );
        }
        assert_eq!(
            cases[9].factors,
            [
                ("noise.tilt_rad_rms".to_string(), "0.00001".to_string()),
                ("crack.location_mm".to_string(), "6.35".to_string()),
                ("crack.depth_pct".to_string(), "20.0".to_string()),
                ("daq.sample_rate_hz".to_string(), "5000.0".to_string()),
            ]
        );
        s.validate_all().unwrap();
        let sc = s.scenario(&cases[9]).unwrap();
        assert_eq!(sc.name, cases[9].id);
        assert_eq!(sc.seed, 8);
        assert_eq!(sc.crack.depth_pct(), 20.0);
        assert_eq!(sc.daq.sample_rate, 5000.0);
        assert_eq!(sc.noise.level, super::super::NoiseLevel::TiltRadRms(1e-5));
    }

    #[test]
    fn bad_sweeps_are_rejected_by_name() {
        let err = |f: &str, r: &str| sweep_with(f, r).unwrap_err().to_string();
        let e = err("\"crack.depth_pct\" = []\n", "");
        assert!(
            e.contains("sweep.factors.\"crack.depth_pct\"") && e.contains("at least one"),
            "{e}"
        );
        let e = err("\"crack.depth_pct\" = 20.0\n", "");
        assert!(e.contains("crack.depth_pct") && e.contains("list"), "{e}");
        let e = err("\"crack.depth_pct\" = [20.0]\n", "replicates = 0");
        assert!(
            e.contains("sweep.replicates") && e.contains("at least 1"),
            "{e}"
        );
        let e = err("name = [\"a\"]\n", "");
        assert!(e.contains("name cannot be a factor"), "{e}");
        let e = err("\"crack.depth_pct\" = [20.0]\n", "replicate = 2");
        assert!(e.contains("replicate"), "{e}");

        // A misspelled key or a bad level fails in validate_all, naming the
        // case and the key.
        let s = sweep_with("\"crack.depht_pct\" = [20.0, 40.0]\n", "").unwrap();
        let e = s.validate_all().unwrap_err().to_string();
        assert!(
            e.contains("c0000-depht20-r0") && e.contains("depht_pct"),
            "{e}"
        );
        let s = sweep_with("\"crack.depth_pct\" = [20.0, 80.0]\n", "").unwrap();
        let e = s.validate_all().unwrap_err().to_string();
        assert!(
            e.contains("c0001-depth80-r0") && e.contains("crack.depth_pct") && e.contains("60"),
            "{e}"
        );
    }

    #[test]
    fn variants_are_a_slowest_factor_of_named_override_sets() {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "base.toml", BASE);
        let text = "[sweep]\nbase = \"base.toml\"\nname = \"s\"\nreplicates = 2\n\
                    [sweep.factors]\n\"noise.tilt_rad_rms\" = [1e-5, 1e-4]\n\
                    [[sweep.variants]]\nname = \"deep\"\nset = { \"crack.depth_pct\" = 40.0 }\n\
                    [[sweep.variants]]\nname = \"uncracked\"\n\
                    set = { crack = { model = \"none\" }, \"imbalance.phase_deg\" = 90.0 }\n";
        let s = Sweep::from_file(&write(dir.path(), "s.toml", text)).unwrap();
        assert_eq!(s.len(), 2 * 2 * 2);
        assert_eq!(s.factors[0].0, VARIANT_FACTOR);
        let cases = s.cases();
        let ids: Vec<&str> = cases.iter().map(|c| c.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "c0000-deep-noise1e-5-r0",
                "c0001-deep-noise1e-5-r1",
                "c0002-deep-noise1e-4-r0",
                "c0003-deep-noise1e-4-r1",
                "c0004-uncracked-noise1e-5-r0",
                "c0005-uncracked-noise1e-5-r1",
                "c0006-uncracked-noise1e-4-r0",
                "c0007-uncracked-noise1e-4-r1",
            ]
        );
        // The variant's overrides replace its factor; the level stays for
        // the manifest.
        assert_eq!(
            cases[6].overrides[..3],
            [
                ("crack.model".to_string(), "\"none\"".to_string()),
                ("imbalance.phase_deg".to_string(), "90.0".to_string()),
                ("noise.tilt_rad_rms".to_string(), "0.0001".to_string()),
            ]
        );
        assert_eq!(
            cases[6].factors[0],
            (VARIANT_FACTOR.to_string(), "\"uncracked\"".to_string())
        );
        s.validate_all().unwrap();
        let deep = s.scenario(&cases[1]).unwrap();
        assert_eq!(deep.crack.depth_pct(), 40.0);
        assert_eq!(deep.seed, 8);
        let none = s.scenario(&cases[6]).unwrap();
        assert_eq!(none.crack.model, crate::crack::CrackModel::None);
        assert_eq!(none.noise.level, super::super::NoiseLevel::TiltRadRms(1e-4));

        let bad = |variants: &str| {
            let t = format!(
                "[sweep]\nbase = \"base.toml\"\nname = \"s\"\n\
                 [sweep.factors]\n\"crack.depth_pct\" = [20.0, 40.0]\n{variants}"
            );
            Sweep::from_file(&write(dir.path(), "bad.toml", &t))
                .unwrap_err()
                .to_string()
        };
        let e = bad("[[sweep.variants]]\nname = \"a\"\nset = { \"crack.depth_pct\" = 30.0 }\n");
        assert!(
            e.contains("sweep.variants[0].set.\"crack.depth_pct\"") && e.contains("also a factor"),
            "{e}"
        );
        let e = bad("[[sweep.variants]]\nname = \"a\"\nset = { seed = 3 }\n");
        assert!(e.contains("seed"), "{e}");
        let e = bad("[[sweep.variants]]\nname = \"a\"\nset = {}\n");
        assert!(e.contains("sweep.variants[0].set is empty"), "{e}");
        let e = bad(
            "[[sweep.variants]]\nname = \"a\"\nset = { \"crack.location_mm\" = 5.0 }\n\
             [[sweep.variants]]\nname = \"a\"\nset = { \"crack.location_mm\" = 9.0 }\n",
        );
        assert!(
            e.contains("sweep.variants[1].name") && e.contains("two variants"),
            "{e}"
        );
        let e = bad("[[sweep.variants]]\nname = \"a b\"\nset = { \"crack.location_mm\" = 5.0 }\n");
        assert!(e.contains("sweep.variants[0].name"), "{e}");
    }

    #[test]
    fn the_base_can_be_renamed_in_the_text_alone() {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "base.toml", BASE);
        let text = "# a comment\n[sweep]\nbase = 'base.toml'   # relative\nname = \"s\"\n\
                    [sweep.factors]\n\"crack.depth_pct\" = [20.0]\n";
        let p = write(dir.path(), "s.toml", text);
        let s = Sweep::from_file(&p).unwrap();
        assert_eq!(s.text_with_base("base.toml"), text);
        let renamed = s.text_with_base("other \"dir\"/b.toml");
        // Only the value changed: comments and layout around it stay.
        let (before, after) = text.split_once("'base.toml'").unwrap();
        assert!(
            renamed.starts_with(before) && renamed.ends_with(after),
            "{renamed}"
        );
        let t: toml::Table = toml::from_str(&renamed).unwrap();
        assert_eq!(t["sweep"]["base"].as_str(), Some("other \"dir\"/b.toml"));
    }

    #[test]
    fn missing_base_names_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(
            dir.path(),
            "s.toml",
            "[sweep]\nbase = \"nope.toml\"\nname = \"s\"\n",
        );
        let e = Sweep::from_file(&p).unwrap_err().to_string();
        assert!(e.contains("nope.toml"), "{e}");
    }

    #[test]
    fn ids_are_filename_safe() {
        assert_eq!(
            id_value(&toml::Value::String("paper inboard/x".into())),
            "paper_inboard_x"
        );
        assert_eq!(id_value(&toml::Value::Float(5e-5)), "5e-5");
        assert_eq!(id_value(&toml::Value::Float(6.35)), "6.35");
        assert_eq!(id_value(&toml::Value::Integer(-3)), "-3");
        assert_eq!(abbreviation("noise.gap_um_rms"), "noise");
        assert_eq!(abbreviation("speed.rate_hz_per_s"), "rate");
        assert_eq!(abbreviation("seed"), "seed");
    }
}
