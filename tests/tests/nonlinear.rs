//! The nonlinear solver: steady Bernoulli–Poiseuille flow through a fixed
//! orifice against its closed form, and the low-rank fast path against the
//! general refactoring path.

use phonate_tests::*;

fn orifice_graph(fast: bool, tract: bool) -> String {
    let (tract_node, conn) = if tract {
        (
            r#"(name: "tract", kind: {"area_function": (areas_file: "../data/story1996_letalker_44sections.csv#aa", wall: (mass_g_cm2: 1.5, resistance_dyn_s_cm3: 1600.0))}),
        (name: "lips", kind: {"flanagan_radiation": ()}),"#,
            r#"["glottis.out", "tract.in"], ["tract.out", "lips.in"]"#,
        )
    } else {
        (r#"(name: "lips", kind: {"open_end": ()}),"#, r#"["glottis.out", "lips.in"]"#)
    };
    format!(
        r#"#![enable(implicit_some)]
(
    solver: (duration_s: 0.05, fast_path: {fast}, newton_rtol: 1e-12),
    nodes: [
        (name: "lungs", kind: {{"pressure_source": (pressure_cmh2o: 8.0, onset_s: 0.005)}}),
        (name: "glottis", kind: {{"orifice": (area1_cm2: 0.05, area2_cm2: 0.04, tract_area_cm2: 5.0)}}),
        {tract_node}
    ],
    connections: [["lungs.out", "glottis.in"], {conn}],
    probes: [(name: "ug", node: "glottis", output: "flow")],
)"#
    )
}

#[test]
fn when_fixed_orifice_under_constant_pressure_expect_bernoulli_poiseuille_flow() {
    // Steady state: P = k·U² + R_v·U with k = (ρ/2)[0.37/A1² + (1 − 2N(1 − N))/A2²],
    // N = A2/A_t, R_v = 12μ·l²(d1/A1³ + d2/A2³) (IF72 eq. 9). Into an ideal open
    // end the drop is the full lung pressure 8 cm H2O.
    for fast in [true, false] {
        let g = graph_from_text(&orifice_graph(fast, false), &[]);
        let u = *run_probes(&g)[0].last().unwrap();
        let (rho, mu) = (1.14e-3, 1.86e-4);
        let (a1, a2, at, l, d1, d2) = (0.05f64, 0.04f64, 5.0f64, 1.4f64, 0.25, 0.05);
        let n = a2 / at;
        let k = 0.5 * rho * (0.37 / (a1 * a1) + (1.0 - 2.0 * n * (1.0 - n)) / (a2 * a2));
        let rv = 12.0 * mu * l * l * (d1 / a1.powi(3) + d2 / a2.powi(3));
        let p = 8.0 * 980.665;
        let exact = (-rv + (rv * rv + 4.0 * k * p).sqrt()) / (2.0 * k);
        println!("fast {fast}: U = {u:.6} cm³/s, closed form {exact:.6}");
        // 45 ms after a 5 ms onset the flow has settled (L/R ≈ 0.1 ms) to rounding.
        assert!(rel(u, exact) < 1e-9, "{u} vs {exact}");
    }
}

#[test]
fn when_fast_path_and_general_path_expect_same_samples() {
    // Both converge Newton to rtol 1e-12 on the same equations; the samples agree
    // to 1e-9 of the signal's peak (issue 8).
    let a = run_probes(&graph_from_text(&orifice_graph(true, true), &[]));
    let b = run_probes(&graph_from_text(&orifice_graph(false, true), &[]));
    let peak = b[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = a[0].iter().zip(&b[0]).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / peak;
    println!("fast vs general: worst difference {worst:.2e} of the peak flow {peak:.1} cm³/s");
    assert!(worst < 1e-9);
}

/// Every graph's probes under two solver configurations.
fn probes_with(g: &phonate_core::Graph, fast: bool, kernel: bool, rtol: f64) -> Option<Vec<Vec<f64>>> {
    probes_with_iterates(g, fast, kernel, rtol, false)
}

fn probes_with_iterates(g: &phonate_core::Graph, fast: bool, kernel: bool, rtol: f64, full_iterates: bool) -> Option<Vec<Vec<f64>>> {
    let mut c = phonate_core::circuit::Circuit::build(g).unwrap();
    c.settings.fast_path = fast;
    c.settings.compiled_kernel = kernel;
    c.settings.newton_rtol = rtol;
    let mut t = phonate_core::transient::Transient::new(c).ok()?;
    t.full_iterates = full_iterates;
    let steps = (0.05 * g.solver.sample_rate_hz) as usize;
    let mut out = vec![Vec::new(); t.circuit.probes.len()];
    for _ in 0..steps {
        t.step().unwrap();
        for (o, v) in out.iter_mut().zip(t.probe_values()) {
            o.push(*v);
        }
    }
    // The kernel checks itself against faer's solve and steps aside on a
    // mismatch; here it must be the one in use, or the comparison is void.
    assert_eq!(t.uses_compiled_kernel(), kernel, "{}: compiled kernel in use", g.file);
    // The level order (kernel::level_order) is chosen from the structure of
    // every graph here: ladders, a glottis between two tracts, a source.
    assert_eq!(t.kernel_in_level_order(), kernel, "{}: kernel in level order", g.file);
    Some(out)
}

#[test]
fn when_every_graph_runs_on_fast_kernel_and_general_faer_paths_expect_same_samples() {
    // The low-rank fast path and the compiled kernel against the general path
    // (refactor with faer at every Newton iteration, faer's solve): both converge
    // Newton to rtol 1e-12, so the samples agree to 1e-9 of each probe's peak
    // (issue 8), on every graph in graphs/ including the self-oscillating ones.
    for entry in std::fs::read_dir(repo_root().join("graphs")).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().and_then(|e| e.to_str()) != Some("ron") {
            continue;
        }
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let g = load_graph(&name, &[]);
        let (Some(a), Some(b), Some(c)) = (probes_with(&g, true, true, 1e-12), probes_with(&g, false, false, 1e-12), probes_with_iterates(&g, true, true, 1e-12, true)) else { continue };
        let worst_of = |a: &[Vec<f64>]| {
            let mut worst: f64 = 0.0;
            for (x, y) in a.iter().zip(&b) {
                let peak = y.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
                worst = worst.max(x.iter().zip(y).map(|(u, v)| (u - v).abs()).fold(0.0, f64::max) / peak);
            }
            worst
        };
        let (worst, worst_full) = (worst_of(&a), worst_of(&c));
        println!("{name}: fast path + kernel vs general faer path: worst {worst:.2e} of peak ({worst_full:.2e} rebuilding every unknown at every port iteration)");
        assert!(worst < 1e-9, "{name}: {worst}");
        assert!(worst_full < 1e-9, "{name} (full iterates): {worst_full}");
    }
}

#[test]
fn when_the_fast_path_reference_is_taken_in_the_closed_phase_expect_general_path_samples() {
    // The port-space form is weakest with its reference point in the closed
    // phase: the flow row's J0 is then R_v(ε/2) ≈ 9e15 dyn·s/cm⁵, the port
    // coordinate u = g − J0·U reaches 2e14 dyn/cm² as the folds reopen, and
    // an iterate x = y − Z'·u satisfies the flow row only to ulp(u) ≈ 0.03
    // dyn/cm² (transient/low_rank/mod.rs). Port iterations alone (the earlier attempt)
    // disagreed there by 1.0e-9 of the peak at the first reopening of
    // two_mass_schwa and by O(1) later; the delta-form closing step on the
    // true residual must keep the general path's samples to 1e-9 of each
    // probe's peak (issue 8's agreement limit) with a new A0 at every closed step.
    for name in ["two_mass_schwa.ron", "two_mass_a.ron", "one_mass_a.ron"] {
        let g = load_graph(name, &[]);
        let Some(general) = probes_with(&g, false, false, 1e-12) else { panic!("{name} runs") };
        let mut c = phonate_core::circuit::Circuit::build(&g).unwrap();
        c.settings.newton_rtol = 1e-12;
        let mut t = phonate_core::transient::Transient::new(c).unwrap();
        let flow = t.circuit.probes.iter().position(|p| p.name == "glottal_flow").expect("a glottal_flow probe");
        let mut fast = vec![Vec::new(); t.circuit.probes.len()];
        let mut closed_refs = 0;
        for _ in 0..general[0].len() {
            t.step().unwrap();
            for (o, v) in fast.iter_mut().zip(t.probe_values()) {
                o.push(*v);
            }
            // Closed: the viscous term holds U near 1e-12 cm³/s (orifice.rs).
            if t.probe_values()[flow].abs() < 1e-9 {
                t.refresh_fast_path_reference();
                closed_refs += 1;
            }
        }
        let mut worst: f64 = 0.0;
        for (x, y) in fast.iter().zip(&general) {
            let peak = y.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
            worst = worst.max(x.iter().zip(y).map(|(u, v)| (u - v).abs()).fold(0.0, f64::max) / peak);
        }
        println!("{name}: {closed_refs} reference points in the closed phase, worst {worst:.2e} of peak against the general path");
        // The 0.05 s run must reach closure, or the case is void.
        assert!(closed_refs > 0, "{name}: the folds never closed");
        assert!(worst < 1e-9, "{name}: {worst}");
    }
}
