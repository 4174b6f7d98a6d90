//! `crackrig info`: what a recording holds, readable like `ros2 bag info`
//! ([`Info::text`]) or as JSON (`Info` is `Serialize`).
//!
//! By default ([`info_with`] without `check`, `crackrig info`) a complete
//! file is described from its header and summary alone, with the metadata
//! and attachments read by the summary's indexes: no chunk is read, so the
//! time does not grow with the recording. A file that is still being
//! written, or truncated (no summary), is scanned once in bounded memory and
//! described from its intact prefix, marked incomplete rather than refused.
//!
//! The full check ([`info`], `crackrig info --check`) also reads every chunk
//! once, since a summary that is intact says nothing about the chunks it
//! indexes: a damaged chunk (its CRC or its zstd data) is an error that
//! names the chunk's offset, as in replay. It then puts the file through the
//! [`doctor`](super::doctor) (log-time order, chunk times, indexes,
//! statistics).
//!
//! The text shows the embedded `scenario.toml` and `truth.json` only when
//! asked ([`TextOptions`]); the JSON always carries both, as strings, since
//! a program reads the fields it wants and one call should give it all.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::doctor::{DoctorReport, doctor_file};
use super::reader::Recording;
use super::{ATTACHMENT_SCENARIO, ATTACHMENT_TRUTH};
use crate::error::Result;

/// What a recording holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Info {
    pub path: String,
    pub bytes: u64,
    /// Whether the file has a valid footer and summary.
    pub complete: bool,
    /// Why the file is incomplete (what was read is its intact prefix).
    pub problem: Option<String>,
    /// Library that wrote the file (MCAP header).
    pub library: String,
    pub messages: u64,
    /// Log time of the first and last message, in ns and s from t = 0.
    pub start_ns: u64,
    pub end_ns: u64,
    pub start_s: f64,
    pub end_s: f64,
    pub duration_s: f64,
    pub channels: Vec<ChannelSummary>,
    pub metadata: Vec<MetadataSummary>,
    pub attachments: Vec<AttachmentSummary>,
    /// Text of the `scenario.toml` attachment, if present.
    pub scenario_toml: Option<String>,
    /// Text of the `truth.json` attachment, if present.
    pub truth_json: Option<String>,
    /// What the doctor found in the whole file (for an incomplete file, its
    /// missing end is among the problems); None unless the check was asked
    /// for.
    pub doctor: Option<DoctorReport>,
}

/// What [`Info::text`] shows besides the summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TextOptions {
    /// The embedded `scenario.toml`.
    pub scenario: bool,
    /// The embedded `truth.json`.
    pub truth: bool,
}

/// One channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelSummary {
    pub id: u16,
    pub topic: String,
    pub schema: String,
    pub message_encoding: String,
    pub count: u64,
    /// Mean message rate, in Hz: (count - 1) / duration of the recording,
    /// exact for a periodic channel that spans the run (None with fewer than
    /// two messages or zero duration).
    pub rate_hz: Option<f64>,
}

/// One metadata record.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MetadataSummary {
    pub name: String,
    pub entries: BTreeMap<String, String>,
}

/// One attachment (without its data).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct AttachmentSummary {
    pub name: String,
    pub media_type: String,
    pub bytes: u64,
}

/// Describes the recording at `path` and checks it whole: every chunk's
/// CRC and the doctor (`crackrig info --check`).
pub fn info(path: &Path) -> Result<Info> {
    info_with(path, true)
}

/// Describes the recording at `path`; with `check`, as [`info`], else from
/// its summary only (see the module documentation).
pub fn info_with(path: &Path, check: bool) -> Result<Info> {
    let rec = Recording::open_prefix(path)?;
    if check {
        // Decompresses and CRC-checks every chunk (of the intact prefix, for
        // an incomplete file, which is intact by construction).
        for m in rec.messages() {
            m?;
        }
    }
    let duration_s = rec.duration_s();
    let channels = rec
        .channels()
        .into_iter()
        .map(|c| ChannelSummary {
            rate_hz: (c.message_count >= 2 && duration_s > 0.0)
                .then(|| (c.message_count - 1) as f64 / duration_s),
            id: c.id,
            topic: c.topic,
            schema: c.schema_name,
            message_encoding: c.message_encoding,
            count: c.message_count,
        })
        .collect();
    let metadata = rec
        .metadata()?
        .into_iter()
        .map(|(name, entries)| MetadataSummary { name, entries })
        .collect();
    let attachments = rec.attachments()?;
    let text_of = |name: &str| {
        attachments
            .iter()
            .find(|a| a.name == name)
            .map(|a| String::from_utf8_lossy(&a.data).into_owned())
    };
    let doctor = if check {
        Some(doctor_file(path)?)
    } else {
        None
    };
    Ok(Info {
        doctor,
        path: path.display().to_string(),
        bytes: rec.bytes(),
        complete: rec.is_complete(),
        problem: rec.problem().map(str::to_string),
        library: rec.library().to_string(),
        messages: rec.message_count(),
        start_ns: rec.start_ns(),
        end_ns: rec.end_ns(),
        start_s: rec.start_ns() as f64 * 1e-9,
        end_s: rec.end_ns() as f64 * 1e-9,
        duration_s,
        channels,
        metadata,
        scenario_toml: text_of(ATTACHMENT_SCENARIO),
        truth_json: text_of(ATTACHMENT_TRUTH),
        attachments: attachments
            .iter()
            .map(|a| AttachmentSummary {
                name: a.name.clone(),
                media_type: a.media_type.clone(),
                bytes: a.data.len() as u64,
            })
            .collect(),
    })
}

impl Info {
    /// A human-readable report, like `ros2 bag info`, with the embedded
    /// texts that `show` asks for.
    pub fn text(&self, show: &TextOptions) -> String {
        let mut s = String::new();
        let w = &mut s;
        let _ = writeln!(w, "Files:             {}", self.path);
        let _ = writeln!(w, "Bag size:          {}", human_bytes(self.bytes));
        let _ = writeln!(w, "Storage id:        mcap ({})", self.library);
        if self.complete {
            let _ = writeln!(w, "Status:            complete");
        } else {
            let _ = writeln!(
                w,
                "Status:            INCOMPLETE: {} (showing the intact prefix)",
                self.problem.as_deref().unwrap_or("no valid footer")
            );
        }
        let _ = writeln!(w, "Duration:          {:.6} s", self.duration_s);
        let _ = writeln!(
            w,
            "Start:             {:.6} s  (run time from t = 0)",
            self.start_s
        );
        let _ = writeln!(w, "End:               {:.6} s", self.end_s);
        let _ = writeln!(w, "Messages:          {}", self.messages);
        match &self.doctor {
            None => {
                let _ = writeln!(
                    w,
                    "Doctor:            not run (--check runs it and reads every chunk)"
                );
            }
            Some(d) => doctor_text(w, d),
        }
        let topic_width = self
            .channels
            .iter()
            .map(|c| c.topic.len())
            .max()
            .unwrap_or(0);
        let schema_width = self
            .channels
            .iter()
            .map(|c| c.schema.len())
            .max()
            .unwrap_or(0);
        for (i, c) in self.channels.iter().enumerate() {
            let label = if i == 0 {
                "Topic information: "
            } else {
                "                   "
            };
            let rate = c
                .rate_hz
                .map_or_else(|| "-".to_string(), |r| format!("{r:.3} Hz"));
            let _ = writeln!(
                w,
                "{label}Topic: {:<tw$} | Type: {:<sw$} | Count: {} | Rate: {} | Serialization Format: {}",
                c.topic,
                c.schema,
                c.count,
                rate,
                c.message_encoding,
                tw = topic_width,
                sw = schema_width,
            );
        }
        if self.channels.is_empty() {
            let _ = writeln!(w, "Topic information: (none)");
        }
        if self.metadata.is_empty() {
            let _ = writeln!(w, "Metadata:          (none)");
        }
        for (i, m) in self.metadata.iter().enumerate() {
            let label = if i == 0 {
                "Metadata:          "
            } else {
                "                   "
            };
            let _ = writeln!(w, "{label}{} ({} entries)", m.name, m.entries.len());
            let key_width = m.entries.keys().map(|k| k.len()).max().unwrap_or(0);
            for (k, v) in &m.entries {
                let _ = writeln!(w, "                     {k:<key_width$} = {v}");
            }
        }
        if self.attachments.is_empty() {
            let _ = writeln!(w, "Attachments:       (none)");
        }
        for (i, a) in self.attachments.iter().enumerate() {
            let label = if i == 0 {
                "Attachments:       "
            } else {
                "                   "
            };
            let _ = writeln!(
                w,
                "{label}{} | {} | {}",
                a.name,
                a.media_type,
                human_bytes(a.bytes)
            );
        }
        for (name, text, shown) in [
            (ATTACHMENT_SCENARIO, &self.scenario_toml, show.scenario),
            (ATTACHMENT_TRUTH, &self.truth_json, show.truth),
        ] {
            if !shown {
                continue;
            }
            let _ = writeln!(w, "\n--- {name} ---");
            match text {
                Some(text) => {
                    let _ = write!(w, "{text}");
                    if !text.ends_with('\n') {
                        let _ = writeln!(w);
                    }
                }
                None => {
                    let _ = writeln!(w, "(the recording has no {name} attachment)");
                }
            }
        }
        s
    }
}

fn human_bytes(n: u64) -> String {
    const UNITS: [&str; 4] = ["KiB", "MiB", "GiB", "TiB"];
    if n < 1024 {
        return format!("{n} B");
    }
    let mut v = n as f64;
    let mut unit = "B";
    for u in UNITS {
        if v < 1024.0 {
            break;
        }
        v /= 1024.0;
        unit = u;
    }
    format!("{v:.1} {unit} ({n} bytes)")
}

/// The doctor's lines of [`Info::text`].
fn doctor_text(w: &mut String, d: &DoctorReport) {
    if d.clean {
        let _ = writeln!(w, "Doctor:            clean");
    } else {
        let n = d.total();
        let _ = writeln!(
            w,
            "Doctor:            {n} problem{}",
            if n == 1 { "" } else { "s" }
        );
        for p in &d.problems {
            let _ = writeln!(w, "                     {p}");
        }
        if d.omitted > 0 {
            let _ = writeln!(w, "                     ... and {} more", d.omitted);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::testutil;

    #[test]
    fn info_describes_a_sample() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        let written = testutil::write_sample(&path, 120).unwrap();
        let info = info(&path).unwrap();
        assert!(info.complete);
        assert_eq!(info.problem, None);
        assert_eq!(info.bytes, written.bytes);
        assert_eq!(info.messages, written.total_messages());
        assert_eq!(info.channels.len(), 5);
        for c in &info.channels {
            assert_eq!(c.count, written.messages[&c.topic], "{}", c.topic);
            assert_eq!(c.message_encoding, "protobuf");
        }
        assert_eq!(info.channels[4].rate_hz, None, "one /truth/crack message");
        assert!(info.channels[0].rate_hz.unwrap() > 0.0);
        assert_eq!(info.start_ns, 0);
        assert!(info.duration_s > 1.0);
        assert_eq!(info.metadata[0].name, "scenario");
        assert_eq!(info.attachments.len(), 2);
        assert_eq!(info.scenario_toml.as_deref(), Some(testutil::SCENARIO_TOML));
        assert_eq!(info.truth_json.as_deref(), Some(testutil::TRUTH_JSON));

        let text = info.text(&TextOptions {
            scenario: false,
            truth: true,
        });
        for needle in [
            "Topic: /rig/probes",
            "crackrig.v1.ProbeBlock",
            "Status:            complete",
            "scenario.toml | application/toml",
            "--- truth.json ---",
            "crack.model",
            "Doctor:            clean",
        ] {
            assert!(text.contains(needle), "{needle:?} missing from\n{text}");
        }
        assert!(!text.contains("--- scenario.toml ---"), "{text}");
        // The embedded texts only on request.
        let summary = info.text(&TextOptions::default());
        assert!(text.starts_with(&summary), "{summary}");
        assert!(!summary.contains("\n--- "), "{summary}");
        let scenario = info.text(&TextOptions {
            scenario: true,
            truth: false,
        });
        assert_eq!(
            scenario,
            format!(
                "{summary}\n--- scenario.toml ---\n{}",
                testutil::SCENARIO_TOML
            )
        );
        let mut bare = info.clone();
        bare.truth_json = None;
        let text = bare.text(&TextOptions {
            scenario: false,
            truth: true,
        });
        assert!(
            text.ends_with("\n--- truth.json ---\n(the recording has no truth.json attachment)\n"),
            "{text}"
        );
        let json = serde_json::to_value(&info).unwrap();
        assert_eq!(json["channels"][0]["topic"], "/rig/probes");
        assert_eq!(json["complete"], true);
        assert_eq!(json["scenario_toml"], testutil::SCENARIO_TOML);
        assert_eq!(json["doctor"]["clean"], true);

        // Without the check: the same description, from the summary alone.
        let quick = info_with(&path, false).unwrap();
        assert_eq!(quick.doctor, None);
        assert_eq!(
            Info {
                doctor: info.doctor.clone(),
                ..quick.clone()
            },
            info
        );
        let text = quick.text(&TextOptions::default());
        assert!(
            text.contains("Doctor:            not run (--check"),
            "{text}"
        );
    }

    #[test]
    fn info_of_a_truncated_file_shows_the_prefix() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        testutil::write_sample(&path, 3000).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
        let info = info(&cut).unwrap();
        assert!(!info.complete);
        let problem = info.problem.clone().unwrap();
        assert!(problem.starts_with("truncated at byte"), "{problem}");
        assert!(info.messages > 0);
        assert_eq!(info.attachments.len(), 2);
        let text = info.text(&TextOptions::default());
        assert!(text.contains("INCOMPLETE"), "{text}");
    }

    #[test]
    fn info_of_a_file_with_a_damaged_chunk_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.mcap");
        testutil::write_sample(&path, 3000).unwrap();
        let mut bytes = std::fs::read(&path).unwrap();
        // The first chunk record, by the framing after the 8-byte magic.
        let mut pos = 8;
        while bytes[pos] != mcap::records::op::CHUNK {
            let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap());
            pos += 9 + len as usize;
        }
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        bytes[pos + 9 + len / 2] ^= 0x5a;
        std::fs::write(&path, &bytes).unwrap();
        let err = info(&path).unwrap_err().to_string();
        assert!(err.contains(&format!("chunk at byte {pos}")), "{err}");
        // Without the check the intact summary describes it: no chunk is read.
        let quick = info_with(&path, false).unwrap();
        assert!(quick.complete && quick.messages > 0);
    }

    #[test]
    fn info_of_a_text_file_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("notes.txt");
        std::fs::write(&path, "hello, this is not a recording\n").unwrap();
        let err = info(&path).unwrap_err().to_string();
        assert!(err.contains("not an MCAP file"), "{err}");
    }
}
