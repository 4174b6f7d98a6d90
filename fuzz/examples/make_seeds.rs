//! Writes the seed corpora of the fuzz targets into `fuzz/corpus/<target>/`:
//! the bundled fixtures and scenarios, plus small recordings in the layouts
//! other MCAP writers use (uncompressed chunks, no chunks, no summary, no
//! statistics), which let the fuzzer reach the records inside chunks
//! without having to get past zstd first. Run from `fuzz/`:
//! `cargo run --example make_seeds`.

use std::collections::BTreeMap;
use std::path::Path;

use crackrig::record::proto::{
    self, KeyphasorPulse, ProbeBlock, Revolution, TruthCrack, TruthState,
};
use crackrig::record::{CHANNELS, FILE_DESCRIPTOR_SET};
use prost::Message as _;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus");
    let dir = |t: &str| -> std::io::Result<std::path::PathBuf> {
        let d = corpus.join(t);
        std::fs::create_dir_all(&d)?;
        Ok(d)
    };

    // Scenarios: every bundled file, and a few --set lines.
    let scen = dir("scenario")?;
    for sub in ["scenarios", "fixtures"] {
        for e in std::fs::read_dir(root.join(sub))? {
            let p = e?.path();
            if p.extension().is_some_and(|x| x == "toml") {
                std::fs::copy(&p, scen.join(p.file_name().unwrap()))?;
            }
        }
    }
    std::fs::write(
        scen.join("overrides.txt"),
        "crack.depth_pct=30\nspeed.duration_s=1\nnoise.adc_bits=12\ndaq.truth_rate_hz=100\n\
         speed.profile=dwell\nspeed.speeds_hz=[50.0, 51.0]\nrig.preset=\"paper-inboard\"\n",
    )?;

    // Recordings.
    let fixture = std::fs::read(root.join("fixtures/tiny-gfc.mcap"))?;
    for t in ["mcap_read", "replay_encode"] {
        let d = dir(t)?;
        std::fs::write(d.join("tiny-gfc.mcap"), &fixture)?;
        let layouts: [(&str, mcap::WriteOptions); 5] = [
            (
                "uncompressed-chunks.mcap",
                mcap::WriteOptions::new()
                    .compression(None)
                    .chunk_size(Some(2048)),
            ),
            (
                "zstd-small-chunks.mcap",
                mcap::WriteOptions::new().chunk_size(Some(1024)),
            ),
            (
                "no-chunks.mcap",
                mcap::WriteOptions::new().use_chunks(false),
            ),
            (
                "no-summary.mcap",
                mcap::WriteOptions::new()
                    .compression(None)
                    .emit_summary_records(false)
                    .emit_summary_offsets(false),
            ),
            (
                "no-statistics.mcap",
                mcap::WriteOptions::new()
                    .compression(None)
                    .emit_statistics(false),
            ),
        ];
        for (name, options) in layouts {
            write_sample(&d.join(name), options)?;
        }
    }
    // Single messages for replay_encode: selector byte, then the message.
    let d = dir("replay_encode")?;
    for (i, bytes) in sample_messages().into_iter().enumerate() {
        let mut input = vec![i as u8];
        input.extend_from_slice(&bytes);
        std::fs::write(d.join(format!("message-{i}.bin")), input)?;
    }
    std::fs::write(
        d.join("message-json.bin"),
        b"\x05{\"a\": [1, 2.5, null], \"b\": \"x\"}",
    )?;
    println!("wrote seeds under {}", corpus.display());
    Ok(())
}

/// One message of each schema, in `CHANNELS` order.
fn sample_messages() -> Vec<Vec<u8>> {
    let ts = Some(proto::timestamp_from_ns(1_500_000));
    vec![
        ProbeBlock {
            timestamp: ts,
            first_sample: 3,
            sample_rate_hz: 2000.0,
            probe_a: vec![-10.0, -10.5, -9.75],
            probe_b: vec![-9.0, -9.5, -9.25],
            probe_c: vec![-11.0, -10.0, -10.125],
            clipped_samples: 1,
        }
        .encode_to_vec(),
        KeyphasorPulse {
            timestamp: ts,
            revolution: 4,
            time_s: 0.0015,
        }
        .encode_to_vec(),
        Revolution {
            timestamp: ts,
            revolution: 4,
            speed_hz: 53.9,
            tilt_1x_rad: 1e-4,
            tilt_1x_phase_deg: 12.0,
            tilt_2x_rad: 3e-3,
            tilt_2x_phase_deg: 150.0,
            tilt_2x_forward_rad: 3e-3,
            tilt_2x_backward_rad: 1e-7,
            tilt_xi_mean_rad: -2e-4,
            tilt_eta_mean_rad: 4e-4,
        }
        .encode_to_vec(),
        TruthState {
            timestamp: ts,
            speed_hz: 53.9,
            angle_rad: 1.0,
            tilt_xi_rad: 1e-3,
            tilt_eta_rad: -1e-3,
            tilt_2x_steady_rad: 3e-3,
            stable: true,
        }
        .encode_to_vec(),
        TruthCrack {
            timestamp: ts,
            model: "gfc".into(),
            depth_pct: 40.0,
            location_mm: 6.35,
            location_pct: 7.14,
            c45: "full".into(),
            resonance_2x_hz: 53.99,
            peak_2x_rad: 3.9e-3,
            peak_2x_speed_hz: 53.988,
        }
        .encode_to_vec(),
    ]
}

/// A small recording with every channel, metadata and an attachment.
fn write_sample(
    path: &Path,
    options: mcap::WriteOptions,
) -> Result<(), Box<dyn std::error::Error>> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut w = options.compression_threads(0).create(file)?;
    let mut ids = Vec::new();
    for (topic, schema) in CHANNELS {
        let s = w.add_schema(schema, "protobuf", FILE_DESCRIPTOR_SET)?;
        ids.push(w.add_channel(s, topic, "protobuf", &BTreeMap::new())?);
    }
    let messages = sample_messages();
    for k in 0..6u64 {
        for (i, bytes) in messages.iter().enumerate() {
            // Probe blocks stamped with their first sample, written late, as
            // crackrig's writer does (the reorder lag of replay).
            let t = 1_000_000 * k + if i == 0 { 0 } else { 500_000 };
            let header = mcap::records::MessageHeader {
                channel_id: ids[i],
                sequence: k as u32,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, bytes)?;
        }
    }
    let mut meta = BTreeMap::new();
    meta.insert("seed".to_string(), "7".to_string());
    w.write_metadata(&mcap::records::Metadata {
        name: "crackrig".into(),
        metadata: meta,
    })?;
    w.attach(&mcap::Attachment {
        log_time: 0,
        create_time: 0,
        name: "scenario.toml".into(),
        media_type: "application/toml".into(),
        data: std::borrow::Cow::Borrowed(b"name = \"x\"\n"),
    })?;
    w.finish()?;
    Ok(())
}
