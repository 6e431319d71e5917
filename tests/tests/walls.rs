//! Yielding walls: with a published, nonzero stiffness the wall branch holds
//! its static displacement and passes no DC flow, and its matrix pattern does
//! not depend on the stiffness's value.

use phonate_core::circuit::Circuit;
use phonate_tests::*;

/// (mean glottal flow, mean lip flow) over the whole cycles of the second half
/// of a run (the voice has settled by then). Cycles start where `cycle_probe`
/// rises through half its peak; whole cycles make the stored volume (air
/// compliance and wall displacement, which swings by up to ~1 cm³) the same at
/// both ends of the window, so only a DC leak separates the two means.
fn mean_flows(graph: &str, cycle_probe: &str, sets: &[(&str, &str)]) -> (f64, f64) {
    let g = load_graph(graph, sets);
    let names: Vec<String> = g.probes.iter().map(|p| p.name.clone()).collect();
    let probes = run_probes(&g);
    let col = |n: &str| &probes[names.iter().position(|x| x == n).unwrap_or_else(|| panic!("{graph} has no probe {n}"))];
    let c = col(cycle_probe);
    let half = 0.5 * c.iter().fold(f64::MIN, |m, &v| m.max(v));
    let starts: Vec<usize> = (c.len() / 2..c.len()).filter(|&i| c[i - 1] <= half && c[i] > half).collect();
    assert!(starts.len() > 10, "{graph}: only {} cycle starts", starts.len());
    let (i0, i1) = (starts[0], starts[starts.len() - 1]);
    let mean = |x: &[f64]| x[i0..i1].iter().sum::<f64>() / (i1 - i0) as f64;
    (mean(col("glottal_flow")), mean(col("lip_flow")))
}

const NO_STIFFNESS: &str = "(mass_g_cm2: 1.5, resistance_dyn_s_cm3: 1060.0, stiffness_dyn_cm3: 0.0)";

#[test]
fn when_walls_have_stiffness_expect_mean_lip_flow_equal_to_mean_glottal_flow() {
    // The walls store volume but, being stiff, pass no DC flow: the issue bounds
    // the difference of the mean flows by 0.1% (measured: 0.024% and 0.033%;
    // what remains is the thermal conductance G and the cycle-to-cycle change).
    // With stiffness 0 the walls are R-L shunts to the atmosphere and leak 3.7%.
    for (graph, cycle_probe) in [("vowel_a_tract.ron", "glottal_flow"), ("two_mass_a.ron", "ag1")] {
        let (glottal, lips) = mean_flows(graph, cycle_probe, &[]);
        assert!(rel(lips, glottal) < 1e-3, "{graph}: mean lip flow {lips} vs glottal {glottal}");
        let (glottal0, lips0) = mean_flows(graph, cycle_probe, &[("tract.wall", NO_STIFFNESS)]);
        assert!(rel(lips0, glottal0) > 1e-2, "{graph} without stiffness: {lips0} vs {glottal0} (the leak this test exists to catch)");
    }
}

#[test]
fn when_wall_stiffness_is_zero_expect_the_same_matrix_pattern() {
    // Contours (and sweeps) change values, never the pattern: a zero stiffness
    // is a zero elastance in the same entries.
    let stiff = Circuit::build(&load_graph("vowel_a_tract.ron", &[])).unwrap();
    let soft = Circuit::build(&load_graph("vowel_a_tract.ron", &[("tract.wall", NO_STIFFNESS)])).unwrap();
    assert_eq!(stiff.n_unknowns(), soft.n_unknowns());
    assert_eq!(stiff.nnz(), soft.nnz());
}
