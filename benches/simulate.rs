//! End-to-end simulation speed: the bundled GFC run-up (100 s at 10 kHz,
//! 1e6 samples of three probes) from scenario to finished MCAP file,
//! reported as time per run; samples per second and the real-time factor
//! follow (1e6 samples, 100 s of run). Peak memory is measured outside the
//! benchmark (`/usr/bin/time -v crackrig simulate ...`, see README).

use criterion::{Criterion, criterion_group, criterion_main};
use std::path::Path;

use crackrig::scenario::Scenario;
use crackrig::simulate::{Options, simulate};

fn bench(c: &mut Criterion) {
    let s = Scenario::from_file(Path::new("scenarios/gfc-40pct-6mm-runup.toml"), &[]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("runup.mcap");
    let mut g = c.benchmark_group("simulate");
    g.sample_size(10);
    g.throughput(criterion::Throughput::Elements(
        (s.duration_s() * s.daq.sample_rate) as u64,
    ));
    g.bench_function("gfc run-up 100 s at 10 kHz, end to end", |b| {
        b.iter(|| simulate(&s, &out, &Options::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
