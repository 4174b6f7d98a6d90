//! Benchmarks of the rotor model's hot paths, with the targets of issue 2:
//! one harmonic-balance point, one 2X resonance solve, a 201-speed Campbell
//! diagram (target < 1 ms) and a 61 x 101 GFC map of 2X resonance speed and
//! peak 2X tilt (target < 50 ms), all on one core.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use crackrig::crack::{C45Convention, Crack, CrackModel};
use crackrig::dynamics::Rotor;
use crackrig::maps;
use crackrig::rig::Rig;

fn bench(c: &mut Criterion) {
    let rig = Rig::paper();
    let crack = Crack::new(CrackModel::Gfc, 40.0, 6.35, C45Convention::Full, &rig).unwrap();
    let rotor = Rotor::new(&rig, &crack).unwrap();
    c.bench_function("harmonic balance point (2X at one speed)", |b| {
        b.iter(|| black_box(&rotor).steady_state(black_box(53.9)))
    });
    c.bench_function("2X resonance solve", |b| {
        b.iter(|| black_box(&rotor).resonance_2x_hz())
    });
    c.bench_function("2X peak search", |b| b.iter(|| black_box(&rotor).peak_2x()));
    let speeds: Vec<f64> = (0..=200).map(f64::from).collect();
    c.bench_function("Campbell diagram, 201 speeds", |b| {
        b.iter(|| black_box(&rotor).campbell(black_box(&speeds)))
    });
    let depths: Vec<f64> = (0..=60).map(f64::from).collect();
    let locs: Vec<f64> = (0..=100).map(f64::from).collect();
    let mut g = c.benchmark_group("maps");
    g.sample_size(20);
    g.bench_function("GFC map 61 x 101 (resonance + peak)", |b| {
        b.iter(|| {
            maps::map(
                &rig,
                CrackModel::Gfc,
                C45Convention::Full,
                black_box(&depths),
                &locs,
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
