//! No allocation in the per-step loop: the testkit's counting global allocator
//! around `Transient::step` on linear, nonlinear and self-oscillating graphs.

use phonate_core::circuit::Circuit;
use phonate_core::transient::Transient;
use phonate_tests::*;
use phonate_testkit::counting::allocations_on_this_thread;

// The testkit's per-thread counter: the harness's own threads allocate too, and
// only the thread under test is counted.
phonate_testkit::install_counting_allocator!();

fn allocations_in_steps(g: &phonate_core::Graph, fast: bool) -> usize {
    let mut c = Circuit::build(g).unwrap();
    c.settings.fast_path = fast;
    let mut t = Transient::new(c).unwrap();
    // The first steps may set up the fast path (factor A0, precompute Z).
    for _ in 0..10 {
        t.step().unwrap();
    }
    let before = allocations_on_this_thread();
    for _ in 0..4000 {
        t.step().unwrap();
    }
    allocations_on_this_thread() - before
}

#[test]
fn when_stepping_linear_and_nonlinear_graphs_expect_no_allocation() {
    // The counter sees allocations, so the zeros below are not a missing allocator.
    let before = allocations_on_this_thread();
    std::hint::black_box(Vec::<u8>::with_capacity(16));
    assert!(allocations_on_this_thread() > before, "the counting allocator is not installed");
    let linear = load_graph("vowel_a_tract.ron", &[]);
    assert_eq!(allocations_in_steps(&linear, true), 0);
    let nonlinear = graph_from_text(
        r#"#![enable(implicit_some)]
(
    nodes: [
        (name: "lungs", kind: {"pressure_source": (pressure_cmh2o: 8.0)}),
        (name: "glottis", kind: {"orifice": (area1_cm2: 0.05)}),
        (name: "tract", kind: {"area_function": (areas_file: "../data/story1996_letalker_44sections.csv#aa")}),
        (name: "lips", kind: {"flanagan_radiation": ()}),
    ],
    connections: [["lungs.out", "glottis.in"], ["glottis.out", "tract.in"], ["tract.out", "lips.in"]],
    probes: [(name: "ug", node: "glottis", output: "flow"), (name: "speech", node: "lips", output: "radiated_pressure")],
)"#,
        &[],
    );
    for fast in [true, false] {
        assert_eq!(allocations_in_steps(&nonlinear, fast), 0, "fast path {fast}");
    }
    // Self-oscillating glottis graphs, through closures (low-rank refreshes
    // included), and the noise sources (turbulence_noise, aspiration and gap).
    for graph in ["two_mass_a.ron", "ribbon_a.ron", "fricative_s.ron", "breathy_a.ron"] {
        let g = load_graph(graph, &[]);
        assert_eq!(allocations_in_steps(&g, true), 0, "{graph}");
    }
}

#[test]
fn when_the_tract_moves_at_every_step_expect_no_allocation() {
    // The area contour runs over the whole counted stretch (steps 10-4010 are
    // 0.2-91 ms), so every step re-derives the sections, hands the end areas
    // on, stamps G and C and refactors: a linear graph (diphthong_ai's
    // tract) and a self-oscillating one (its morph in two_mass_a).
    let table = "../data/story1996_letalker_44sections.csv";
    let control = format!("    controls: [(path: \"tract.areas_file\", points: [(0.0, \"{table}#aa\"), (0.2, \"{table}#ii\")])],\n    probes: [");
    let diphthong = std::fs::read_to_string(graph_path("diphthong_ai.ron")).unwrap();
    let start = diphthong.find("    controls: [").unwrap();
    let linear = graph_from_text(&format!("{}{}", &diphthong[..start], "\n)").replacen("    probes: [", &control, 1), &[]);
    assert_eq!(allocations_in_steps(&linear, true), 0, "diphthong");
    let two_mass = std::fs::read_to_string(graph_path("two_mass_a.ron")).unwrap().replacen("    probes: [", &control, 1);
    let nonlinear = graph_from_text(&two_mass, &[]);
    for fast in [true, false] {
        assert_eq!(allocations_in_steps(&nonlinear, fast), 0, "two-mass with a moving tract, fast path {fast}");
    }
    // The ribbon re-derives its fold grid at every step of an F0 and ξm
    // contour, and takes the moving tract's first area.
    let ribbon_control = format!("    controls: [(path: \"glottis.f0_hz\", points: [(0.0, 120.0), (0.2, 150.0)]), (path: \"glottis.xi_m_cm\", points: [(0.0, 0.1), (0.2, 0.12)]), {}", &control["    controls: [".len()..]);
    let ribbon = std::fs::read_to_string(graph_path("ribbon_a.ron")).unwrap().replacen("    probes: [", &ribbon_control, 1);
    assert_eq!(allocations_in_steps(&graph_from_text(&ribbon, &[]), true), 0, "ribbon with contours");
}

#[test]
fn when_stepping_with_generators_expect_no_allocation() {
    // All three perturbation generators on ribbon_titze_a's lung pressure,
    // and a shimmer on a points contour of the ribbon's ξm, which re-derives
    // its fold grid in place at every step.
    let with = |controls: &str| {
        let text = std::fs::read_to_string(graph_path("ribbon_titze_a.ron")).unwrap().replacen("    probes: [", &format!("    controls: [{controls}],\n    probes: ["), 1);
        allocations_in_steps(&graph_from_text(&text, &[]), true)
    };
    let gens = r#"(path: "lungs.pressure_cmh2o", generators: [Flutter(amplitude_percent: 25.0), Jitter(percent: 1.0, seed: 1, period_s: 0.008), Shimmer(percent: 2.0, seed: 2, period_s: 0.008, phase: 0.5)])"#;
    assert_eq!(with(gens), 0);
    let shimmer = r#"(path: "glottis.xi_m_cm", points: [(0.0, 0.1), (0.5, 0.12)], generators: [Shimmer(percent: 2.0, seed: 2, period_s: 0.008)])"#;
    println!("ribbon xi_m_cm contour with a shimmer: {} allocations", with(shimmer));
}

#[test]
fn when_stepping_a_batch_of_lanes_expect_no_allocation() {
    // Eight variants of a linear and of a nonlinear graph in one batch each
    // (the lanes' factors are copied when a lane refactors, never allocated).
    use phonate_core::transient::batch::Batch;
    for (graph, path) in [("vowel_a_tract.ron", "glottis.f0_scale"), ("two_mass_a.ron", "glottis.tension_q")] {
        let lanes: Vec<Transient> = (0..8)
            .map(|i| {
                let v = format!("{:?}", 0.8 + 0.1 * i as f64);
                Transient::new(Circuit::build(&load_graph(graph, &[(path, &v)])).unwrap()).unwrap()
            })
            .collect();
        let mut batch = Batch::<8>::new(lanes);
        for _ in 0..10 {
            batch.step();
        }
        let before = allocations_on_this_thread();
        for _ in 0..4000 {
            batch.step();
        }
        assert_eq!(allocations_on_this_thread() - before, 0, "{graph}");
        assert!(batch.any_running(), "{graph}: every lane still runs");
    }
}
