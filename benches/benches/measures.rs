//! Criterion benches of a run's voice measures, which a sweep computes for
//! every row: 0.25 s of two_mass_a (its steady half, as summary.json
//! measures it) through the voice and perturbation measures with their
//! band-limited signals computed once and shared (`shared`, what
//! `phonate run` and `phonate sweep` do) and with each measure
//! band-limiting for itself (`apart`), so the ratio is what the sharing
//! saves; and the per-second measures of the whole run (`per_second`).
//! `cargo bench -p phonate-benches --bench measures`.

use criterion::{criterion_group, criterion_main, Criterion};
use phonate_analysis::perturbation::{self, PraatLimits};
use phonate_analysis::voice::{self, LimitedSignals, VoiceConfig, VoiceSignals};
use phonate_core::circuit::Circuit;
use phonate_core::transient::Transient;
use phonate_core::{Graph, LoadOptions};

/// The probes `names` of 0.25 s of two_mass_a, and its sample rate.
fn run(names: &[&str]) -> (Vec<Vec<f64>>, f64) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join("graphs");
    let g = Graph::load(&dir.join("two_mass_a.ron"), &LoadOptions::default()).unwrap();
    let fs = g.solver.sample_rate_hz;
    let mut t = Transient::new(Circuit::build(&g).unwrap()).unwrap();
    let index: Vec<usize> = names.iter().map(|n| t.circuit.probes.iter().position(|p| p.name == *n).unwrap()).collect();
    let mut cols = vec![Vec::new(); names.len()];
    for _ in 0..(0.25 * fs) as usize {
        t.step().unwrap();
        for (c, &i) in cols.iter_mut().zip(&index) {
            c.push(t.probe_values()[i]);
        }
    }
    (cols, fs)
}

fn benches(c: &mut Criterion) {
    phonate_nodes::link();
    let (cols, fs) = run(&["glottal_flow", "min_area", "ag1", "ag2"]);
    let half = |v: &Vec<f64>| v[v.len() / 2..].to_vec();
    let (flow, area, ag1, ag2) = (half(&cols[0]), half(&cols[1]), half(&cols[2]), half(&cols[3]));
    let steady = VoiceSignals { sample_rate_hz: fs, flow_cm3_s: &flow, area_cm2: Some(&area), edges_cm2: Some((&ag1, &ag2)) };
    let (cfg, lim) = (VoiceConfig::default(), PraatLimits::default());
    assert!(voice::measure(&steady, &cfg).f0_hz.is_some(), "the steady half oscillates");
    c.bench_function("measures/two_mass_a/shared", |b| {
        b.iter(|| {
            let l = LimitedSignals::of(&steady, &cfg);
            (voice::measure_limited(&steady, &cfg, &l), perturbation::measure_limited(&lim, &l))
        })
    });
    c.bench_function("measures/two_mass_a/apart", |b| b.iter(|| (voice::measure(&steady, &cfg), perturbation::measure(&steady, &cfg, &lim))));
    let whole = VoiceSignals { sample_rate_hz: fs, flow_cm3_s: &cols[0], area_cm2: Some(&cols[1]), edges_cm2: Some((&cols[2], &cols[3])) };
    let track = phonate_analysis::f0_track::f0_track(&cols[1], fs);
    c.bench_function("measures/two_mass_a/per_second", |b| b.iter(|| phonate_analysis::per_second::per_second(&whole, &track, 0.0, &cfg)));
}

criterion_group!(name = measures; config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3)); targets = benches);
criterion_main!(measures);
