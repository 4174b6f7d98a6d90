//! Where a run-up's time goes against its budget, printed as ratios: the
//! bundled GFC run-up (100 s at 10 kHz) end to end, its bytes, and the
//! physical limit that the compression sets.
//!
//! The limit is the run's uncompressed chunk bytes over zstd's throughput
//! at the writer's level on those same bytes, measured here: no writer
//! that compresses one chunk at a time can finish faster. The budget is the
//! time per sample that a target real-time factor allows. Nothing here is
//! asserted; run it with `cargo bench --bench budget` (on a quiet machine:
//! other jobs inflate every figure), and for one core
//! `taskset -c 0 cargo bench --bench budget`.

use std::path::Path;
use std::time::Instant;

use crackrig::record::writer::ZSTD_LEVEL;
use crackrig::scenario::Scenario;
use crackrig::simulate::{Options, simulate};

const SCENARIO: &str = "scenarios/gfc-40pct-6mm-runup.toml";
const RUNS: usize = 7;

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

/// Every chunk of `file`, decompressed.
fn chunks(file: &[u8]) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    for record in mcap::read::LinearReader::new(file).expect("an MCAP file") {
        if let mcap::records::Record::Chunk { header, data } = record.expect("an intact record") {
            let n = header.uncompressed_size as usize;
            out.push(zstd::bulk::decompress(&data, n).expect("a zstd chunk"));
        }
    }
    out
}

fn main() {
    let s = Scenario::from_file(Path::new(SCENARIO), &[]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("runup.mcap");
    let samples = (s.duration_s() * s.daq.sample_rate).floor() + 1.0;
    let run_s = s.duration_s();

    let mut walls = Vec::new();
    for _ in 0..RUNS {
        let t = Instant::now();
        simulate(&s, &out, &Options::default()).unwrap();
        walls.push(t.elapsed().as_secs_f64());
    }
    let wall = median(walls);
    let file = std::fs::read(&out).unwrap();
    let chunks = chunks(&file);
    let raw: usize = chunks.iter().map(Vec::len).sum();

    let mut zstd_s = Vec::new();
    let mut compressed = 0;
    for _ in 0..RUNS {
        let t = Instant::now();
        compressed = chunks
            .iter()
            .map(|c| zstd::bulk::compress(c, ZSTD_LEVEL as i32).unwrap().len())
            .sum::<usize>();
        zstd_s.push(t.elapsed().as_secs_f64());
    }
    let zstd_s = median(zstd_s);

    let ns = |secs: f64| secs / samples * 1e9;
    println!("{SCENARIO}: {samples} samples, {run_s} s of run, median of {RUNS}");
    println!(
        "  end to end          {:8.1} ms  {:6.1} ns/sample  {:6.0}x real time",
        wall * 1e3,
        ns(wall),
        run_s / wall
    );
    println!(
        "  file                {:8} bytes  {:.3} bytes/sample ({} uncompressed chunk bytes, {:.3}/sample)",
        file.len(),
        file.len() as f64 / samples,
        raw,
        raw as f64 / samples
    );
    println!(
        "  zstd level {ZSTD_LEVEL} alone   {:8.1} ms  {:6.1} ns/sample  {:6.0} MB/s -> at most {:.0}x real time \
         (chunks compress to {compressed} bytes)",
        zstd_s * 1e3,
        ns(zstd_s),
        raw as f64 / zstd_s / 1e6,
        run_s / zstd_s
    );
    for target in [1000.0, 2000.0] {
        let budget = run_s / target;
        println!(
            "  budget at {target:>4}x       {:8.1} ms  {:6.1} ns/sample  measured/budget {:.2}, zstd/budget {:.2}",
            budget * 1e3,
            ns(budget),
            wall / budget,
            zstd_s / budget
        );
    }
}
