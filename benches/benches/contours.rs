//! Criterion benches of graphs whose contours move at every step (the
//! `graphs` bench runs past its graphs' contours): the diphthong's tract
//! (areas, hence G, C, the lips' load and a numeric refactor at every step)
//! against the static vowel_a_tract.ron, and f0_glide.ron with tension and
//! lung pressure changing at every step against the static two_mass_a.ron,
//! and (no target) f0_glide.ron's voice with its tract moving instead.
//! Each contour is a ramp over 10⁴ s, so every step sees a new value and the
//! run stays near the static graph's operating point. The targets:
//! at most 2× and 1.3× the static graphs' per-step costs.
//! `cargo bench -p phonate-benches --bench contours`.

use criterion::{criterion_group, criterion_main, Criterion};
use phonate_core::circuit::Circuit;
use phonate_core::transient::Transient;
use phonate_core::{Graph, LoadOptions};

/// `graphs/NAME` with its `controls:` section replaced by `controls` (None: as it is).
fn graph(name: &str, controls: Option<&str>) -> Graph {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join("graphs");
    let mut text = std::fs::read_to_string(dir.join(name)).unwrap();
    if let Some(c) = controls {
        let start = text.find("    controls: [").expect("the graph has controls");
        let end = start + text[start..].find("\n    ],\n").unwrap() + "\n    ],\n".len();
        text = format!("{}    controls: [{c}],\n{}", &text[..start], &text[end..]);
    }
    Graph::from_str(name, &text, &dir, &LoadOptions::default()).unwrap()
}

/// A transient of `g` run past its onset (50 ms), as the graphs bench does.
fn warmed(g: &Graph) -> Transient {
    let mut t = Transient::new(Circuit::build(g).unwrap()).unwrap();
    for _ in 0..(0.05 * g.solver.sample_rate_hz) as usize {
        t.step().unwrap();
    }
    t
}

fn benches(c: &mut Criterion) {
    phonate_nodes::link();
    let table = "../data/story1996_letalker_44sections.csv";
    let cases = [
        ("vowel_a_tract", graph("vowel_a_tract.ron", None)),
        ("diphthong_ai_moving", graph("diphthong_ai.ron", Some(&format!("(path: \"tract.areas_file\", points: [(0.0, \"{table}#aa\"), (1e4, \"{table}#ii\")])")))),
        ("two_mass_a", graph("two_mass_a.ron", None)),
        // Not an issue target: a nonlinear graph whose tract moves, so each
        // step also refactors the fast path's A0 and rebuilds its port matrix.
        ("two_mass_a_tract_moving", graph("f0_glide.ron", Some(&format!("(path: \"tract.areas_file\", points: [(0.0, \"{table}#aa\"), (1e4, \"{table}#ii\")])")))),
        (
            "f0_glide_moving",
            graph("f0_glide.ron", Some("(path: \"glottis.tension_q\", points: [(0.0, 1.0), (1e4, 1.6)]), (path: \"lungs.pressure_cmh2o\", points: [(0.0, 8.0), (1e4, 10.0)])")),
        ),
    ];
    for (name, g) in &cases {
        let mut t = warmed(g);
        c.bench_function(&format!("contours/{name}"), |b| b.iter(|| t.step().unwrap()));
    }
}

criterion_group!(name = contours; config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3)); targets = benches);
criterion_main!(contours);
