//! Criterion benches: one time step of every graph in graphs/ (ns per step;
//! the real-time factor at the graph's rate is 1 / (rate × seconds per step)).
//! Each graph is first run past its onset, so the steady state is measured.
//! `cargo bench -p phonate-benches --bench graphs`.

use criterion::{criterion_group, criterion_main, Criterion};
use phonate_core::circuit::Circuit;
use phonate_core::transient::Transient;
use phonate_core::{Graph, LoadOptions};

fn benches(c: &mut Criterion) {
    phonate_nodes::link();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join("graphs");
    let mut names: Vec<String> = std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(".ron")).collect();
    names.sort();
    for name in names {
        let g = Graph::load(&dir.join(&name), &LoadOptions::default()).unwrap();
        let Ok(mut t) = Transient::new(Circuit::build(&g).unwrap()) else { continue };
        let warm = (0.05 * g.solver.sample_rate_hz) as usize;
        for _ in 0..warm {
            t.step().unwrap();
        }
        let rate = g.solver.sample_rate_hz;
        let start = std::time::Instant::now();
        let n = 4000;
        for _ in 0..n {
            t.step().unwrap();
        }
        let per_step = start.elapsed().as_secs_f64() / n as f64;
        eprintln!("{name}: {:.0} ns per step, {:.1}x faster than real time at {rate} Hz (one timed run)", per_step * 1e9, 1.0 / (per_step * rate));
        c.bench_function(&format!("step/{name}"), |b| b.iter(|| t.step().unwrap()));
    }
}

criterion_group!(name = graphs; config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(2)); targets = benches);
criterion_main!(graphs);
