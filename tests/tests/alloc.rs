//! No allocation in the per-step loop: a counting global allocator around
//! `Transient::step` on a linear and a nonlinear graph.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use phonate_core::circuit::Circuit;
use phonate_core::transient::Transient;
use phonate_tests::*;

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only the thread under test counts: the test harness's own threads allocate too.
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count() {
    if COUNTING.with(|c| c.get()) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in_steps(g: &phonate_core::Graph, fast: bool) -> usize {
    let mut c = Circuit::build(g).unwrap();
    c.settings.fast_path = fast;
    let mut t = Transient::new(c).unwrap();
    // The first steps may set up the fast path (factor A0, precompute Z).
    for _ in 0..10 {
        t.step().unwrap();
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    for _ in 0..4000 {
        t.step().unwrap();
    }
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.load(Ordering::Relaxed) - before
}

#[test]
fn when_stepping_linear_and_nonlinear_graphs_expect_no_allocation() {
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
