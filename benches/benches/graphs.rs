//! Criterion benches of whole graphs. `cargo bench -p phonate-benches --bench graphs`.
//!
//! `two_mass_a_1s`: one second of `graphs/two_mass_a.ron` (lungs, trachea,
//! Ishizaka-Flanagan two-mass glottis, Story /ɑ/ tract with walls, Flanagan
//! radiation) at 44.1 kHz: 44 100 implicit steps with Newton on the glottis. The
//! time per iteration divided by 44 100 is the cost of one step; 1 s divided by
//! it is the real-time factor. Both are also printed once after a timed run.

use std::path::PathBuf;
use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};

fn two_mass_transient() -> (phonate_core::transient::Transient, u64) {
    phonate_nodes::link();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../graphs/two_mass_a.ron");
    let opts = phonate_core::LoadOptions { sets: Vec::new(), sample_rate_hz: Some(44100.0), duration_s: Some(1.0) };
    let g = phonate_core::Graph::load(&path, &opts).expect("two_mass_a.ron loads");
    let steps = (g.solver.duration_s * g.solver.sample_rate_hz).round() as u64;
    let circuit = phonate_core::circuit::Circuit::build(&g).expect("builds");
    (phonate_core::transient::Transient::new(circuit).expect("transient"), steps)
}

fn run_once(tr: &mut phonate_core::transient::Transient, steps: u64) {
    tr.reset();
    for _ in 0..steps {
        tr.step().expect("two_mass_a.ron runs");
    }
}

fn bench_two_mass(c: &mut Criterion) {
    let (mut tr, steps) = two_mass_transient();
    let start = Instant::now();
    run_once(&mut tr, steps);
    let wall = start.elapsed().as_secs_f64();
    eprintln!(
        "two_mass_a, 1 s at 44.1 kHz: {steps} steps in {wall:.3} s = {:.0} ns per step, real-time factor {:.3}, {:.2} Newton iterations per step",
        wall * 1e9 / steps as f64,
        1.0 / wall,
        tr.newton_iterations as f64 / steps as f64
    );
    let mut group = c.benchmark_group("graphs");
    group.sample_size(10);
    group.bench_function("two_mass_a_1s", |b| b.iter(|| run_once(&mut tr, steps)));
    group.finish();
}

criterion_group!(benches, bench_two_mass);
criterion_main!(benches);
