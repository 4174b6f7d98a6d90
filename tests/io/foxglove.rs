//! The Foxglove layout `examples/foxglove/crackrig.json` against a real
//! recording: every message path it plots names a topic the file has and a
//! field of that topic's protobuf schema, read from the FileDescriptorSet in
//! the file (what Foxglove itself reads). Renaming a field or a topic makes
//! the layout's panels go blank without a word in the app; this test says
//! which path broke instead.

use std::path::Path;
use std::process::Command;

use crackrig::record::Recording;
use prost_reflect::{DescriptorPool, Kind, MessageDescriptor};
use serde_json::Value;

const LAYOUT: &str = "examples/foxglove/crackrig.json";

/// One step of a Foxglove message path after the topic.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    /// `.name`
    Field(String),
    /// `[2]`, `[-1]`, `[$i]`: one element.
    Index,
    /// `[:]`, `[1:3]`: a slice.
    Slice,
    /// `{name==value}`: keeps the elements whose field matches.
    Filter(String),
    /// `.@abs`, `.@derivative`, ...: a math modifier on the values.
    Modifier(String),
}

/// Splits a message path (Foxglove's syntax: docs.foxglove.dev, "Message
/// path syntax") into its topic and steps.
fn parse_path(path: &str) -> Result<(String, Vec<Step>), String> {
    let rest = path
        .strip_prefix('/')
        .ok_or_else(|| format!("{path}: a message path starts with the topic's '/'"))?;
    if rest.starts_with('"') {
        return Err(format!(
            "{path}: quoted topic names are not used by this layout"
        ));
    }
    let end = rest.find(['.', '[', '{']).unwrap_or(rest.len());
    let topic = format!("/{}", &rest[..end]);
    let mut s = &rest[end..];
    let mut steps = Vec::new();
    while !s.is_empty() {
        if let Some(r) = s.strip_prefix(".@") {
            let n = r
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(r.len());
            steps.push(Step::Modifier(r[..n].to_string()));
            s = &r[n..];
        } else if let Some(r) = s.strip_prefix('.') {
            let n = r
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(r.len());
            if n == 0 {
                return Err(format!("{path}: empty field name"));
            }
            steps.push(Step::Field(r[..n].to_string()));
            s = &r[n..];
        } else if let Some(r) = s.strip_prefix('[') {
            let close = r.find(']').ok_or_else(|| format!("{path}: unclosed '['"))?;
            let inner = r[..close].trim();
            let number = |t: &str| t.is_empty() || t.starts_with('$') || t.parse::<i64>().is_ok();
            let step = match inner.split_once(':') {
                Some((a, b)) if number(a.trim()) && number(b.trim()) => Step::Slice,
                None if !inner.is_empty() && number(inner) => Step::Index,
                _ => return Err(format!("{path}: bad index or slice [{inner}]")),
            };
            steps.push(step);
            s = &r[close + 1..];
        } else if let Some(r) = s.strip_prefix('{') {
            let close = r
                .find('}')
                .ok_or_else(|| format!("{path}: unclosed '{{'"))?;
            let field = r[..close]
                .split("==")
                .next()
                .map(str::trim)
                .filter(|f| !f.is_empty())
                .ok_or_else(|| format!("{path}: a filter reads {{field==value}}"))?;
            steps.push(Step::Filter(field.to_string()));
            s = &r[close + 1..];
        } else {
            return Err(format!("{path}: cannot read {s:?}"));
        }
    }
    Ok((topic, steps))
}

/// What a path points at in a message.
#[derive(Debug, Clone, PartialEq)]
struct Leaf {
    kind: Kind,
    /// Still a repeated field (not indexed): many values per message.
    many: bool,
}

impl Leaf {
    fn is_plottable(&self) -> bool {
        matches!(
            self.kind,
            Kind::Double
                | Kind::Float
                | Kind::Int32
                | Kind::Int64
                | Kind::Uint32
                | Kind::Uint64
                | Kind::Sint32
                | Kind::Sint64
                | Kind::Fixed32
                | Kind::Fixed64
                | Kind::Sfixed32
                | Kind::Sfixed64
                | Kind::Bool
        )
    }
}

/// Walks `steps` through the message `root`.
fn resolve(root: &MessageDescriptor, steps: &[Step]) -> Result<Leaf, String> {
    let mut leaf = Leaf {
        kind: Kind::Message(root.clone()),
        many: false,
    };
    // A repeated field reached but not yet indexed or sliced.
    let mut unindexed = false;
    for step in steps {
        match step {
            Step::Field(name) => {
                if unindexed {
                    return Err(format!(
                        "{name}: the field before it is repeated; index or slice it first ([:])"
                    ));
                }
                let Kind::Message(m) = &leaf.kind else {
                    return Err(format!("{name}: {:?} has no fields", leaf.kind));
                };
                let f = m.get_field_by_name(name).ok_or_else(|| {
                    let names: Vec<String> = m.fields().map(|f| f.name().to_string()).collect();
                    format!(
                        "{} has no field {name} (it has {})",
                        m.full_name(),
                        names.join(", ")
                    )
                })?;
                if f.is_map() {
                    return Err(format!("{name}: map fields are not plotted by this layout"));
                }
                unindexed = f.is_list();
                leaf.kind = f.kind();
                leaf.many |= f.is_list();
            }
            Step::Index | Step::Slice => {
                if !unindexed {
                    return Err("an index or slice on a field that is not repeated".into());
                }
                unindexed = false;
                if *step == Step::Index && leaf.many {
                    // One element of the only list so far.
                    leaf.many = false;
                }
            }
            Step::Filter(name) => {
                let Kind::Message(m) = &leaf.kind else {
                    return Err(format!("filter on {name}: {:?} has no fields", leaf.kind));
                };
                if m.get_field_by_name(name).is_none() {
                    return Err(format!("filter: {} has no field {name}", m.full_name()));
                }
            }
            Step::Modifier(name) => {
                const MODIFIERS: [&str; 12] = [
                    "abs",
                    "acos",
                    "asin",
                    "atan",
                    "ceil",
                    "cos",
                    "derivative",
                    "floor",
                    "negative",
                    "round",
                    "sin",
                    "sqrt",
                ];
                if !MODIFIERS.contains(&name.as_str()) {
                    return Err(format!("unknown modifier .@{name}"));
                }
            }
        }
    }
    if unindexed {
        // Foxglove plots a repeated field only through a slice or an index.
        return Err("a repeated field needs [:] (or an index) to be plotted".into());
    }
    Ok(leaf)
}

/// The recording's schemas, by topic: the message descriptor Foxglove would
/// decode each channel with.
struct Schemas {
    by_topic: Vec<(String, MessageDescriptor)>,
}

impl Schemas {
    fn of(path: &Path) -> Schemas {
        let rec = Recording::open(path).unwrap();
        let schemas = rec.schemas().unwrap();
        let by_topic = rec
            .channels()
            .into_iter()
            .map(|ch| {
                let s = schemas
                    .iter()
                    .find(|s| s.name == ch.schema_name)
                    .unwrap_or_else(|| panic!("{}: no schema {}", ch.topic, ch.schema_name));
                assert_eq!(s.encoding, "protobuf", "{}", ch.topic);
                let pool = DescriptorPool::decode(s.data.as_slice()).unwrap();
                let m = pool.get_message_by_name(&s.name).unwrap_or_else(|| {
                    panic!("{}: {} is not in its FileDescriptorSet", ch.topic, s.name)
                });
                (ch.topic, m)
            })
            .collect();
        Schemas { by_topic }
    }

    fn check(&self, path: &str) -> Result<Leaf, String> {
        let (topic, steps) = parse_path(path)?;
        let (_, m) = self
            .by_topic
            .iter()
            .find(|(t, _)| *t == topic)
            .ok_or_else(|| {
                let topics: Vec<&str> = self.by_topic.iter().map(|(t, _)| t.as_str()).collect();
                format!(
                    "{path}: no topic {topic} in the recording (it has {})",
                    topics.join(", ")
                )
            })?;
        resolve(m, &steps).map_err(|e| format!("{path}: {e}"))
    }
}

/// Every string in `v` that reads as a message path (starts with '/'), with
/// the JSON pointer where it sits.
fn message_paths(v: &Value, at: String, out: &mut Vec<(String, String)>) {
    match v {
        Value::String(s) if s.starts_with('/') => out.push((at, s.clone())),
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                message_paths(item, format!("{at}/{i}"), out);
            }
        }
        Value::Object(map) => {
            for (k, item) in map {
                message_paths(item, format!("{at}/{k}"), out);
            }
        }
        _ => {}
    }
}

/// The panel ids at the leaves of the layout's mosaic tree.
fn mosaic_leaves(v: &Value, out: &mut Vec<String>) {
    match v {
        Value::String(id) => out.push(id.clone()),
        Value::Object(node) => {
            let dir = node.get("direction").and_then(Value::as_str);
            assert!(
                matches!(dir, Some("row" | "column")),
                "mosaic node without a row/column direction: {node:?}"
            );
            mosaic_leaves(&node["first"], out);
            mosaic_leaves(&node["second"], out);
        }
        other => panic!("not a mosaic node: {other}"),
    }
}

fn layout() -> Value {
    serde_json::from_str(&std::fs::read_to_string(LAYOUT).unwrap()).unwrap()
}

fn recording() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tmp.mcap");
    let out = Command::new(env!("CARGO_BIN_EXE_crackrig"))
        .args(["simulate", "fixtures/tiny-gfc.toml", "-o"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (dir, path)
}

#[test]
fn layout_is_an_importable_foxglove_layout() {
    let l = layout();
    for key in [
        "configById",
        "globalVariables",
        "userNodes",
        "playbackConfig",
        "layout",
    ] {
        assert!(l.get(key).is_some(), "{LAYOUT} has no {key}");
    }
    let configs = l["configById"].as_object().unwrap();
    let mut leaves = Vec::new();
    mosaic_leaves(&l["layout"], &mut leaves);
    let mut ids: Vec<&String> = configs.keys().collect();
    ids.sort();
    let mut placed: Vec<&String> = leaves.iter().collect();
    placed.sort();
    assert_eq!(
        placed, ids,
        "every panel placed once, and every placed panel configured"
    );
    for id in ids {
        // Foxglove takes the panel type from the id, before the '!'.
        let kind = id.split('!').next().unwrap();
        assert!(
            ["Plot", "RawMessages", "SourceInfo"].contains(&kind),
            "{id}: a panel type this test does not check"
        );
    }
}

#[test]
fn every_message_path_of_the_layout_is_in_the_recording() {
    let (_dir, path) = recording();
    let schemas = Schemas::of(&path);
    let l = layout();
    let mut paths = Vec::new();
    message_paths(&l["configById"], "/configById".into(), &mut paths);
    assert!(paths.len() >= 10, "{paths:?}");
    let mut topics = std::collections::BTreeSet::new();
    let broken: Vec<String> = paths
        .iter()
        .filter_map(|(at, p)| {
            topics.insert(parse_path(p).map(|t| t.0).unwrap_or_default());
            schemas.check(p).err().map(|e| format!("{at}: {e}"))
        })
        .collect();
    assert!(
        broken.is_empty(),
        "broken paths in {LAYOUT}:\n{}",
        broken.join("\n")
    );
    for t in [
        "/rig/probes",
        "/rig/revolution",
        "/truth/state",
        "/truth/crack",
    ] {
        assert!(topics.contains(t), "the layout shows nothing of {t}");
    }

    // A Plot must plot numbers, as one value per message on a time axis or
    // a whole array of the latest message on an index or path x axis.
    for (id, cfg) in l["configById"].as_object().unwrap() {
        if !id.starts_with("Plot!") {
            continue;
        }
        let x = cfg["xAxisVal"].as_str().unwrap_or("timestamp");
        let mut series: Vec<&str> = cfg["paths"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["value"].as_str().unwrap())
            .collect();
        if let Some(xp) = cfg.get("xAxisPath").and_then(|p| p["value"].as_str()) {
            assert!(
                matches!(x, "custom" | "currentCustom"),
                "{id}: xAxisPath with {x}"
            );
            series.push(xp);
        }
        assert!(!series.is_empty(), "{id}: no series");
        for p in series {
            let leaf = schemas.check(p).unwrap();
            assert!(
                leaf.is_plottable(),
                "{id}: {p} is {:?}, not a number",
                leaf.kind
            );
            match x {
                "timestamp" => assert!(!leaf.many, "{id}: {p} has many values per message"),
                "index" | "currentCustom" => {
                    assert!(leaf.many, "{id}: {p} is one value, {x} plots an array")
                }
                other => panic!("{id}: x axis {other} is not checked here"),
            }
        }
    }
}

#[test]
fn the_checker_catches_renamed_fields_and_topics() {
    let (_dir, path) = recording();
    let schemas = Schemas::of(&path);
    for good in [
        "/rig/probes.probe_a[:]",
        "/rig/probes.probe_a[0]",
        "/rig/probes.probe_a[-1]",
        "/rig/probes.probe_b[1:3]",
        "/rig/revolution.tilt_2x_rad",
        "/rig/revolution.tilt_2x_rad.@derivative",
        "/rig/revolution.timestamp.seconds",
        "/truth/crack",
        "/truth/crack.model",
    ] {
        schemas.check(good).unwrap_or_else(|e| panic!("{e}"));
    }
    for (bad, says) in [
        ("/rig/probes.probe_d[:]", "no field probe_d"),
        ("/rig/probes.probe_a", "needs [:]"),
        ("/rig/probes.probe_a[:].x", "has no fields"),
        ("/rig/revolution.tilt_2x", "no field tilt_2x"),
        ("/rig/revolution.speed_hz[0]", "not repeated"),
        ("/rig/revolutions.speed_hz", "no topic /rig/revolutions"),
        ("rig/probes.probe_a[:]", "starts with"),
        ("/rig/revolution.speed_hz.@nope", "unknown modifier"),
    ] {
        let e = schemas.check(bad).unwrap_err();
        assert!(e.contains(says), "{bad}: {e}");
    }
    assert!(!schemas.check("/rig/revolution.speed_hz").unwrap().many);
    assert!(schemas.check("/rig/probes.probe_c[:]").unwrap().many);
    assert!(!schemas.check("/rig/probes.probe_c[3]").unwrap().many);
}
