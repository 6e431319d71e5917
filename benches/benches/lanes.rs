//! Criterion benches of a batch (issue 22): 8 variants of one graph per
//! step, one after another (`lanes1`: eight single transients) and in one
//! batch of 8 lanes (`lanes8`) or two of 4 (`lanes4`), so each figure is
//! the cost of 8 voice-steps and their ratio the throughput gained per core.
//! Variants: two_mass_a over tension_q 0.8…1.5 (nonlinear, the fast path's
//! y-solve in the lanes) and vowel_a_tract over the pulse train's f0_scale
//! 0.8…1.5 (linear, the whole solve in the lanes), run past their onsets.
//! `cargo bench -p phonate-benches --bench lanes`.

use criterion::{criterion_group, criterion_main, Criterion};
use phonate_core::circuit::Circuit;
use phonate_core::transient::batch::Batch;
use phonate_core::transient::Transient;
use phonate_core::{Graph, LoadOptions};

/// `graphs/NAME` with `--set PATH=VALUE`.
fn graph(name: &str, path: &str, value: f64) -> Graph {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join("graphs");
    let opts = LoadOptions { sets: vec![(path.to_string(), format!("{value:?}"))], ..LoadOptions::default() };
    Graph::load(&dir.join(name), &opts).unwrap()
}

/// Eight transients of the variants, run past their onsets (50 ms).
fn warmed(name: &str, path: &str) -> Vec<Transient> {
    (0..8)
        .map(|i| {
            let g = graph(name, path, 0.8 + 0.1 * i as f64);
            let mut t = Transient::new(Circuit::build(&g).unwrap()).unwrap();
            for _ in 0..(0.05 * g.solver.sample_rate_hz) as usize {
                t.step().unwrap();
            }
            t
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    phonate_nodes::link();
    for (name, path) in [("two_mass_a.ron", "glottis.tension_q"), ("vowel_a_tract.ron", "glottis.f0_scale")] {
        let stem = name.trim_end_matches(".ron");
        let mut singles = warmed(name, path);
        c.bench_function(&format!("lanes/{stem}/lanes1"), |b| b.iter(|| singles.iter_mut().for_each(|t| t.step().unwrap())));
        let mut four: Vec<Batch<4>> = [warmed(name, path)].into_iter().flat_map(|mut v| [Batch::new(v.split_off(4)), Batch::new(v)]).collect();
        c.bench_function(&format!("lanes/{stem}/lanes4"), |b| b.iter(|| four.iter_mut().for_each(|b| b.step())));
        let mut eight = Batch::<8>::new(warmed(name, path));
        c.bench_function(&format!("lanes/{stem}/lanes8"), |b| b.iter(|| eight.step()));
        assert!(eight.any_running() && four.iter().all(|b| b.any_running()));
    }
}

criterion_group!(name = lanes; config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3)); targets = benches);
criterion_main!(lanes);
