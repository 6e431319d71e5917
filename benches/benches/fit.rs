//! Criterion bench: one ribbon-model fit (`phonate_glottogram::fit`) of a
//! synthetic area waveform (8 cycles at 10 kHz) with a reduced budget of
//! 4 restarts × 2000 annealing moves and 300 refinement evaluations, on one
//! thread, so it runs in seconds. The CLI's default is 8 × 20 000 moves.

use criterion::{criterion_group, criterion_main, Criterion};
use phonate_glottogram::fit::{fit_ribbon, FitConfig, Waveform};
use phonate_glottogram::{glottograms, ContactCorrection, EggParams, Grid, RibbonParams, Sampling};

fn area() -> Waveform {
    let p = RibbonParams { f0_hz: 120.0, xi_m_cm: 0.1, qa: 0.2, qs: 0.5, phi_v_rad: 1.2, phi_h_rad: 0.5, phi_m_rad: 0.8, length_cm: 1.4, thickness_cm: 0.3 };
    let s = Sampling { t_start_s: 0.0, sample_rate_hz: 10_000.0, n_samples: (8.0 / p.f0_hz * 10_000.0) as usize };
    let g = glottograms(&p, &Grid::default(), &ContactCorrection::Incompressible { boundary_cm: 0.1 }, &EggParams::default(), &s);
    Waveform { t_s: g.t_s, values: g.projected_area_cm2 }
}

fn benches(c: &mut Criterion) {
    let w = area();
    let cfg = FitConfig { restarts: 4, iterations: 2000, refine_evaluations: 300, jobs: 1, ..FitConfig::default() };
    let mut g = c.benchmark_group("fit");
    g.sample_size(10);
    g.bench_function("ribbon_area_4x2000", |b| b.iter(|| fit_ribbon(&w, None, &cfg, &|_| {}).unwrap()));
    g.finish();
}

criterion_group!(group, benches);
criterion_main!(group);
