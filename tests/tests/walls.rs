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

/// vowel_a_tract.ron with its tract's wall given by `wall` and, when
/// `contour` holds, a contour on the wall that keeps that value.
fn vowel_with_wall(wall: &str, contour: bool) -> phonate_core::Graph {
    let text = std::fs::read_to_string(graph_path("vowel_a_tract.ron")).unwrap();
    let text = if contour { text.replacen("    probes: [", &format!("    controls: [(path: \"tract.wall\", points: [(0.0, {wall}), (1.0, {wall})])],\n    probes: ["), 1) } else { text };
    graph_from_text(&text, &[("tract.wall", wall)])
}

#[test]
fn when_a_wall_may_vary_expect_its_pattern_not_to_depend_on_the_stiffness_value() {
    // The pattern follows structure, never a value: a wall that follows a
    // contour carries its displacement ξ_w even at zero stiffness, the same
    // pattern as a stiff wall, while a static wall without stiffness is
    // R_w-L_w alone: one unknown (ξ_w) and three entries (U_w·E_w, ξ_w·U_w,
    // ξ_w·ξ_w) fewer per walled shunt, 45 shunts on the 44-section Pi ladder.
    const STIFF: &str = "(mass_g_cm2: 1.5, resistance_dyn_s_cm3: 1060.0, stiffness_dyn_cm3: 33300.0)";
    let stiff = Circuit::build(&vowel_with_wall(STIFF, false)).unwrap();
    let soft = Circuit::build(&vowel_with_wall(NO_STIFFNESS, false)).unwrap();
    let soft_varying = Circuit::build(&vowel_with_wall(NO_STIFFNESS, true)).unwrap();
    assert_eq!((stiff.n_unknowns(), stiff.nnz()), (soft.n_unknowns() + 45, soft.nnz() + 3 * 45));
    assert_eq!((soft_varying.n_unknowns(), soft_varying.nnz()), (stiff.n_unknowns(), stiff.nnz()));
    // At E_w = 0 the extra ξ_w only integrates U_w and feeds nothing back, so
    // the runs agree to rounding (a different elimination of the same
    // equations): 1e-9 of each probe's peak.
    let (a, b) = (run_probes(&vowel_with_wall(NO_STIFFNESS, true)), run_probes(&vowel_with_wall(NO_STIFFNESS, false)));
    for (x, y) in a.iter().zip(&b) {
        let peak = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let worst = x.iter().zip(y).map(|(u, v)| (u - v).abs()).fold(0.0, f64::max);
        assert!(worst <= 1e-9 * peak, "{worst} of peak {peak}");
    }
}
