//! Diagnosis speed: the bundled GFC run-up (100 s at 10 kHz) and dwell
//! (105.5 s) from file to estimate on one core, for each method: reading
//! and decompressing the file, rebuilding the tilts, order tracking, the
//! Bode curve, and the model work (the fit's grid and transient
//! Levenberg-Marquardt, or the paper method's contour and sweep
//! correction). The budget is 1 s for the run-up.
//!
//! Then the long run: `scenarios/hour-runup.toml` (the run-up over 3600 s,
//! 36e6 samples, simulated once into target/bench-data/ and reused), whose
//! budget is 10 s wall on two cores (issue 14). One diagnosis takes
//! seconds, so it is timed three times and the medians printed, per
//! recorded second beside the bundled run-up's, with the part that reads
//! and order-tracks the signals: a ratio near 1 says the time grows no
//! faster than the run. `cargo bench --bench diagnose -- hour` runs only
//! this part.

use criterion::{Criterion, criterion_group};
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crackrig::analysis::{ReadOptions, Signals};
use crackrig::diagnose::{Method, Options, diagnose};
use crackrig::scenario::Scenario;
use crackrig::simulate::simulate;

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let mut g = c.benchmark_group("diagnose");
    g.sample_size(10);
    for name in ["gfc-40pct-6mm-runup", "gfc-40pct-6mm-dwell"] {
        let s = Scenario::from_file(Path::new(&format!("scenarios/{name}.toml")), &[]).unwrap();
        let file = dir.path().join(format!("{name}.mcap"));
        simulate(&s, &file, &crackrig::simulate::Options::default()).unwrap();
        for method in [Method::Fit, Method::Paper] {
            let opts = Options {
                method,
                ..Options::default()
            };
            g.bench_function(format!("{name}, {method:?}"), |b| {
                b.iter(|| diagnose(&file, &opts).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);

/// The recording of `scenarios/{name}.toml` under target/bench-data/,
/// simulated on first use; the file name carries a hash of the scenario's
/// text, so an edited scenario is simulated again.
fn cached(name: &str) -> PathBuf {
    let path = PathBuf::from(format!("scenarios/{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut h = std::collections::hash_map::DefaultHasher::new();
    text.hash(&mut h);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-data");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(format!("{name}-{:016x}.mcap", h.finish()));
    if !file.exists() {
        eprintln!(
            "simulating {} into {} (once)",
            path.display(),
            file.display()
        );
        let s = Scenario::from_file(&path, &[]).unwrap();
        let partial = file.with_extension("partial.mcap");
        simulate(&s, &partial, &crackrig::simulate::Options::default()).unwrap();
        std::fs::rename(&partial, &file).unwrap();
    }
    file
}

/// Median wall time [s] of `runs` calls of `f`.
fn median_s(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// Diagnosis time of the one-hour run-up per recorded second, against the
/// bundled run-up's.
fn hour() {
    let opts = Options::default();
    let mut rows = Vec::new();
    for name in ["gfc-40pct-6mm-runup", "hour-runup"] {
        let file = cached(name);
        let (d, _) = diagnose(&file, &opts).unwrap();
        let recorded_s = d.signals.duration_s;
        let signals = median_s(3, || {
            Signals::read(&file, ReadOptions::default()).unwrap();
        });
        let whole = median_s(3, || {
            diagnose(&file, &opts).unwrap();
        });
        println!(
            "diagnose {name} ({recorded_s:.0} s recorded, {} revolutions): {whole:.2} s wall \
             ({:.2} ms per recorded second, {:.0}x real time); reading and order tracking {signals:.2} s \
             ({:.2} ms per recorded second)",
            d.signals.revolutions,
            1e3 * whole / recorded_s,
            recorded_s / whole,
            1e3 * signals / recorded_s,
        );
        rows.push((whole / recorded_s, signals / recorded_s));
    }
    println!(
        "per recorded second, hour-runup / gfc-40pct-6mm-runup: {:.2} (whole diagnosis), {:.2} (reading and \
         order tracking); medians of 3",
        rows[1].0 / rows[0].0,
        rows[1].1 / rows[0].1
    );
}

fn main() {
    // `cargo bench --bench diagnose -- FILTER`: criterion's cases match
    // FILTER themselves; the hour-long case runs when FILTER names it or
    // there is none.
    let filter = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .unwrap_or_default();
    if filter != "hour" {
        benches();
        Criterion::default().configure_from_args().final_summary();
    }
    if filter.is_empty() || "hour".contains(filter.as_str()) {
        hour();
    }
}
