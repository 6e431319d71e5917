//! Criterion benches: one time step of each example graph (ns per step). The
//! real-time factor at 44.1 kHz is 1 / (44100 × seconds per step).

use criterion::{criterion_group, criterion_main, Criterion};
use phonate_core::circuit::Circuit;
use phonate_core::transient::Transient;
use phonate_core::{Graph, LoadOptions};

fn graph(name: &str) -> Graph {
    phonate_nodes::link();
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join("graphs").join(name);
    Graph::load(&p, &LoadOptions::default()).unwrap()
}

/// Steps 1 s of audio per iteration batch; criterion reports time per step.
fn bench_graph(c: &mut Criterion, name: &str) {
    let g = graph(name);
    let mut t = Transient::new(Circuit::build(&g).unwrap()).unwrap();
    // Warm up past the onset so the steady state is measured.
    for _ in 0..2000 {
        t.step().unwrap();
    }
    c.bench_function(&format!("step/{name}"), |b| b.iter(|| t.step().unwrap()));
}

fn benches(c: &mut Criterion) {
    for name in ["vowel_a_tract.ron", "uniform_tube.ron"] {
        bench_graph(c, name);
    }
}

criterion_group!(name = graphs; config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3)); targets = benches);
criterion_main!(graphs);
