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
    // Self-oscillating glottis graphs, through closures (low-rank refreshes included).
    for graph in ["two_mass_a.ron", "ribbon_a.ron"] {
        let g = load_graph(graph, &[]);
        assert_eq!(allocations_in_steps(&g, true), 0, "{graph}");
    }
}
