//! Diagnosis speed: the bundled GFC run-up (100 s at 10 kHz) and dwell
//! (105.5 s) from file to estimate on one core, for each method: reading
//! and decompressing the file, rebuilding the tilts, order tracking, the
//! Bode curve, and the model work (the fit's grid and transient
//! Levenberg-Marquardt, or the paper method's contour and sweep
//! correction). The budget is 1 s for the run-up.

use criterion::{Criterion, criterion_group, criterion_main};
use std::path::Path;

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
criterion_main!(benches);
