//! The card's Markdown as a document of sections: [`Card`] holds what it
//! describes (the spec and the hashes) and writes one section per method,
//! in the card's order, with a few Markdown helpers (headings, paragraphs,
//! table heads, code blocks) so that each section reads as the text it
//! writes. The tables of columns, truth keys and topics come from
//! [`crate::dataset::schema`], the settings' units and descriptions from
//! [`super::words`].

use std::fmt::{self, Display, Formatter};

use super::words::{describe, unit, values_cell};
use super::{CardSpec, Factor, FileHash, HASHES_HEADING};
use crate::dataset::schema::{MANIFEST_COLUMNS, TOPICS, TRUTH_KEYS};
use crate::dataset::{MANIFEST, factor_column};

/// The card's Python example (the sweep tests run it on a real dataset).
const PYTHON: &str = include_str!("load.py");

/// The card of one dataset: what the sweep says of it, the recordings'
/// hashes (from the manifest, in its order) and the manifest's own hash.
pub struct Card<'a> {
    pub spec: &'a CardSpec,
    pub files: &'a [FileHash],
    pub manifest_sha256: &'a str,
}

impl Display for Card<'_> {
    fn fmt(&self, f: &mut Formatter<'_>) -> fmt::Result {
        self.introduction(f)?;
        self.provenance(f)?;
        self.factors(f)?;
        self.seeds(f)?;
        self.settings(f)?;
        self.ground_truth(f)?;
        self.layout(f)?;
        self.loading(f)?;
        self.hashes(f)
    }
}

/// A section heading and the blank line after it.
fn heading(f: &mut Formatter<'_>, title: &str) -> fmt::Result {
    writeln!(f, "## {title}\n")
}

/// A paragraph and the blank line after it.
fn para(f: &mut Formatter<'_>, text: impl Display) -> fmt::Result {
    writeln!(f, "{text}\n")
}

/// A table's header row and the rule under it.
fn table_head(f: &mut Formatter<'_>, columns: &[&str]) -> fmt::Result {
    let cells: String = columns
        .iter()
        .map(|c| {
            if c.is_empty() {
                " |".to_string()
            } else {
                format!(" {c} |")
            }
        })
        .collect();
    writeln!(f, "|{cells}")?;
    writeln!(f, "|{}", "---|".repeat(columns.len()))
}

/// A fenced code block and the blank line after it.
fn code(f: &mut Formatter<'_>, language: &str, lines: &[&str]) -> fmt::Result {
    writeln!(f, "```{language}")?;
    for l in lines {
        writeln!(f, "{l}")?;
    }
    writeln!(f, "```\n")
}

impl Card<'_> {
    /// `N replicate(s)`.
    fn replicates(&self) -> String {
        let n = self.spec.replicates;
        format!("{n} replicate{}", if n == 1 { "" } else { "s" })
    }

    /// The sweep's shape: the level counts of the factors that vary, then
    /// the replicates.
    fn shape(&self) -> String {
        let varied: Vec<&Factor> = self
            .spec
            .factors
            .iter()
            .filter(|f| f.levels.len() > 1)
            .collect();
        if varied.is_empty() {
            return format!("one combination of levels × {}", self.replicates());
        }
        let counts: Vec<String> = varied.iter().map(|f| f.levels.len().to_string()).collect();
        let keys: Vec<String> = varied.iter().map(|f| format!("`{}`", f.key)).collect();
        format!(
            "{} levels ({}) × {}",
            counts.join(" × "),
            keys.join(" × "),
            self.replicates()
        )
    }

    fn introduction(&self, f: &mut Formatter<'_>) -> fmt::Result {
        let spec = self.spec;
        writeln!(f, "# Dataset `{}`\n", spec.sweep_name)?;
        para(
            f,
            format_args!(
                "{} recordings of the crackrig virtual cracked-rotor test rig (the overhung rig of Varney & Green, \
                 \"Rotordynamic Crack Diagnosis: Distinguishing Crack Depth and Location\", DOI 10.1115/1.4025039), \
                 one per case of the factorial sweep `{}` over the base scenario `{}`: {}.",
                spec.cases,
                spec.sweep_name,
                spec.base_scenario,
                self.shape(),
            ),
        )?;
        para(
            f,
            "Each recording is one MCAP file of one run: what the rig's data-acquisition system records \
             (three eddy-current probe voltages with noise and ADC, a keyphasor, per-revolution 1X/2X \
             tracking), with the exact ground truth of the simulated crack beside it under `/truth/...`. \
             Ground truth is for scoring: a diagnosis should read only `/rig/...` and the `crackrig` metadata.",
        )
    }

    fn provenance(&self, f: &mut Formatter<'_>) -> fmt::Result {
        let spec = self.spec;
        let combinations = spec.cases / spec.replicates.max(1) as usize;
        heading(f, "Provenance")?;
        table_head(f, &["", ""])?;
        writeln!(f, "| generator | {} |", spec.software)?;
        writeln!(
            f,
            "| sweep file | `{}` (sweep `{}`) |",
            spec.sweep_file, spec.sweep_name
        )?;
        writeln!(f, "| base scenario | `{}` |", spec.base_scenario)?;
        writeln!(
            f,
            "| cases | {} ({combinations} combinations of levels × {}) |\n",
            spec.cases,
            self.replicates()
        )?;
        para(
            f,
            "Both files are in this directory, as the sweep ran them. Regenerate the dataset with the same \
             crackrig version, in this directory:",
        )?;
        code(
            f,
            "sh",
            &[&format!("crackrig sweep {} --out DIR", spec.sweep_file)],
        )?;
        para(
            f,
            "The same sweep file gives the same bytes, whatever the job count (`--jobs N`) or a split into \
             shards (`--shard K/N` on N machines, then `crackrig sweep --merge --out DIR`): every hash at the \
             end of this card is reproduced. An interrupted sweep resumes: rerun the command. Check a copy with:",
        )?;
        code(f, "sh", &["crackrig sweep --verify DIR"])
    }

    fn factors(&self, f: &mut Formatter<'_>) -> fmt::Result {
        let spec = self.spec;
        heading(f, "Factors")?;
        para(
            f,
            format_args!(
                "The cases are every combination of these levels, the first factor varying slowest and the \
                 replicates innermost. A case is the base scenario with its levels set, exactly as \
                 `crackrig simulate {} --set KEY=LEVEL ...` would set them, with its seed (below) and its case \
                 id as its name; the case's full scenario is in its recording (attachment \
                 `scenario-effective.toml`).",
                spec.base_scenario
            ),
        )?;
        table_head(
            f,
            &["factor (scenario key)", "manifest column", "unit", "levels"],
        )?;
        for factor in &spec.factors {
            let levels: Vec<String> = factor.levels.iter().map(|l| format!("`{l}`")).collect();
            let note = if factor.levels.len() == 1 {
                " (one level: the same in every case)"
            } else {
                ""
            };
            writeln!(
                f,
                "| `{}` | `{}` | {} | {}{note} |",
                factor.key,
                factor_column(&factor.key),
                unit(&factor.key),
                levels.join(", ")
            )?;
        }
        if spec.factors.is_empty() {
            writeln!(f, "| (none) | | | every case is the base scenario |")?;
        }
        writeln!(f)?;
        para(
            f,
            "`manifest.csv` has one column per factor holding the case's level, named `factor_` and the \
             factor's key with each dot made an underscore.",
        )
    }

    fn seeds(&self, f: &mut Formatter<'_>) -> fmt::Result {
        let spec = self.spec;
        heading(f, "Seeds")?;
        match spec.factors.iter().find(|f| f.key == "seed") {
            Some(seed) => para(
                f,
                format_args!(
                    "`seed` is a factor here: a case's seed is its `seed` level (one of {}) plus its replicate \
                     index (0 to {}).",
                    seed.levels.join(", "),
                    spec.replicates.saturating_sub(1)
                ),
            )?,
            None if spec.replicates == 1 => para(
                f,
                format_args!(
                    "A case's seed is the base scenario's seed plus its replicate index; with one replicate, \
                     every case has the seed {}.",
                    spec.base_seed
                ),
            )?,
            None => para(
                f,
                format_args!(
                    "A case's seed is the base scenario's seed ({}) plus its replicate index (0 to {}), so the \
                     seeds run from {} to {}.",
                    spec.base_seed,
                    spec.replicates - 1,
                    spec.base_seed,
                    spec.base_seed
                        .saturating_add(u64::from(spec.replicates - 1))
                ),
            )?,
        }
        para(
            f,
            "All cases of one replicate share a seed, so the factor levels are compared on the same noise \
             draw (common random numbers), and the replicates show the spread. The seed drives the probe \
             noise only. Each case's seed is in `manifest.csv` (column `seed`) and in its recording \
             (metadata `crackrig`, key `seed`).",
        )
    }

    fn settings(&self, f: &mut Formatter<'_>) -> fmt::Result {
        heading(f, "The rig and the instruments")?;
        para(
            f,
            "As every recording's `crackrig` metadata record gives them: what a monitoring system on the \
             real rig would know. The record also holds `software`, `scenario.name` (the case id) and \
             `seed`. Values that differ between cases are listed in case order.",
        )?;
        table_head(f, &["key", "value", "unit", "what"])?;
        for s in &self.spec.settings {
            writeln!(
                f,
                "| `{}` | {} | {} | {} |",
                s.key,
                values_cell(&s.values),
                unit(&s.key),
                describe(&s.key)
            )?;
        }
        writeln!(f)?;
        para(
            f,
            "Tilts are rotations of the rotor's centre of mass in the inertial frame: γξ about ξ (gravity \
             acts along +ξ) and γη about η, in radians. Probe k at angle a_k on the face reads the gap \
             `gap + r (γξ sin a_k − γη cos a_k)`. Phases are lags behind the keyphasor in the cosine \
             convention; speeds are shaft speeds in Hz.",
        )
    }

    fn ground_truth(&self, f: &mut Formatter<'_>) -> fmt::Result {
        heading(f, "Ground truth")?;
        para(
            f,
            "`manifest.csv`, one row per recording in case order, then one column per factor:",
        )?;
        para(
            f,
            "A column name means one thing in every table crackrig writes, and none holds a dot: \
             `case_id` names the case (the recording's file stem); `truth_...` is the simulated truth, \
             as the recording's `truth` metadata states it; `noise_...` is the probe noise, as its \
             `crackrig` metadata states it (the key with its dot made an underscore); `factor_...` is a \
             sweep factor's level. `crackdiag score DIR -o REPORT_DIR` writes `results.csv` with the same \
             `case_id`, `file`, `truth_...` and `noise_tilt_rad_rms` columns beside its estimates \
             (`est_...`) and their errors (`error_...`), so the two tables join on `case_id`.",
        )?;
        table_head(f, &["column", "unit", "what"])?;
        for (c, u, m) in MANIFEST_COLUMNS {
            writeln!(f, "| `{c}` | {u} | {m} |")?;
        }
        writeln!(f)?;
        para(
            f,
            "The same truth is in every recording: the metadata record `truth`, the topic `/truth/crack`, \
             and the attachment `truth.json` (which adds the sample count, duration, clipping, stability \
             and the speed profile's segments). The keys of the `truth` record:",
        )?;
        table_head(f, &["key", "unit", "what"])?;
        for (k, u, m) in TRUTH_KEYS {
            writeln!(f, "| `{k}` | {u} | {m} |")?;
        }
        writeln!(f)
    }

    /// The "Files" section: the directory's files, then the recordings'
    /// topics and their fields.
    fn layout(&self, f: &mut Formatter<'_>) -> fmt::Result {
        let spec = self.spec;
        heading(f, "Files")?;
        let width = 18.max(spec.base_scenario.len() + 2);
        let sweep_file = format!("the sweep file (sweep `{}`)", spec.sweep_name);
        let recordings = format!("one recording per case ({} files)", spec.cases);
        let rows = [
            ("DATASET.md", "this card"),
            (
                MANIFEST,
                "one row per recording: case, file, sha256, seed, truth, noise, levels",
            ),
            (spec.sweep_file.as_str(), sweep_file.as_str()),
            (spec.base_scenario.as_str(), "its base scenario"),
            ("CASE_ID.mcap", recordings.as_str()),
        ];
        let lines: Vec<String> = rows
            .iter()
            .map(|(file, what)| format!("{file:width$}{what}"))
            .collect();
        code(f, "", &lines.iter().map(String::as_str).collect::<Vec<_>>())?;
        para(
            f,
            "A recording is MCAP with zstd chunks. Every channel carries protobuf (package `crackrig.v1`) \
             with its FileDescriptorSet embedded as the schema, so standard readers decode it without \
             crackrig. Times are run time from t = 0 of the run: a message's log time is its `timestamp`.",
        )?;
        table_head(f, &["topic", "schema", "what"])?;
        for t in &TOPICS {
            writeln!(f, "| `{}` | `{}` | {} |", t.topic, t.schema, t.what)?;
        }
        writeln!(f)?;
        for t in &TOPICS {
            para(f, format_args!("`{}` (`{}`):", t.topic, t.schema))?;
            table_head(f, &["field", "unit", "what"])?;
            for (field, u, m) in t.fields {
                writeln!(f, "| `{field}` | {u} | {m} |")?;
            }
            writeln!(f)?;
        }
        para(
            f,
            "Metadata records: `crackrig` (the rig and instruments above, software, case id, seed) and `truth`.",
        )?;
        para(
            f,
            "Attachments: `scenario.toml` (the base scenario's exact text), `scenario-effective.toml` (the \
             case's scenario after its levels are set, every default written out: \
             `crackrig simulate scenario-effective.toml` reruns the case) and `truth.json`.",
        )
    }

    fn loading(&self, f: &mut Formatter<'_>) -> fmt::Result {
        heading(f, "Loading it")?;
        para(
            f,
            "Python, with the reference MCAP readers (`pip install mcap mcap-protobuf-support`): the truth \
             from the manifest, then each recording's metadata and its per-revolution 2X tilt.",
        )?;
        writeln!(f, "```python\n{PYTHON}```\n")?;
        para(f, "Run it as `python3 load.py DIR`. From the command line:")?;
        code(
            f,
            "sh",
            &[
                "crackrig info DIR/CASE_ID.mcap                  # channels, counts, metadata, scenario, truth",
                "crackrig replay DIR/CASE_ID.mcap --to ws        # play it live to Foxglove (ws://127.0.0.1:8765)",
                "crackrig replay DIR/CASE_ID.mcap --max-rate     # NDJSON on stdout; --format csv gives the probe samples",
                "crackdiag diagnose DIR/CASE_ID.mcap --json      # crack depth and location from the probes alone",
                "crackdiag score DIR -o REPORT_DIR               # diagnose every recording, score against its truth",
            ],
        )?;
        para(
            f,
            "Replay withholds `/truth/...` unless given `--include-truth`. In the Foxglove app, open a \
             recording as a local file; the crackrig repository's `examples/foxglove/crackrig.json` is a \
             layout for it (probe voltages, probe orbit, speed, 1X and 2X per revolution, the truth).",
        )
    }

    /// The hash list, last: [`super::listed_hashes`] reads it back.
    fn hashes(&self, f: &mut Formatter<'_>) -> fmt::Result {
        para(f, HASHES_HEADING)?;
        para(
            f,
            "The recordings, as in `manifest.csv` (column `sha256`), then the copies of the sweep file and \
             its base scenario, and `manifest.csv` itself. In `sha256sum` format: save the block as \
             `SHA256SUMS` in the dataset directory and run `sha256sum -c SHA256SUMS`, or run \
             `crackrig sweep --verify DIR`, which checks every file listed here and also reports recordings \
             the manifest does not list.",
        )?;
        writeln!(f, "```")?;
        for h in self.files {
            writeln!(f, "{}  {}", h.sha256, h.file)?;
        }
        for s in &self.spec.sources {
            writeln!(f, "{}  {}", s.sha256, s.file)?;
        }
        writeln!(f, "{}  {MANIFEST}", self.manifest_sha256)?;
        writeln!(f, "```")
    }
}
