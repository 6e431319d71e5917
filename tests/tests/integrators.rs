//! The three integrators on a lung-driven RC (a resistance into a compliance
//! to ground) against their textbook recurrences, computed here from the
//! method's definition, and a reset run against a fresh one.

use phonate_core::circuit::Circuit;
use phonate_core::transient::Transient;
use phonate_tests::*;

const R: f64 = 10.0;
const FS: f64 = 44100.0;

/// τ = RC = 5 steps, so the charge curve spans the 88 steps of the run.
fn compliance() -> f64 {
    5.0 / (FS * R)
}

fn rc_graph(integrator: &str) -> String {
    format!(
        r#"#![enable(implicit_some)]
(
    solver: (sample_rate_hz: {FS:?}, duration_s: 0.002, integrator: {integrator}),
    nodes: [
        (name: "lungs", kind: {{"pressure_source": (pressure_cmh2o: 1.0, onset_s: 0.0)}}),
        (name: "r", kind: {{"resistance": (resistance_dyn_s_cm5: {R:?})}}),
        (name: "c", kind: {{"compliance": (compliance_cm5_dyn: {:e})}}),
    ],
    connections: [["lungs.out", "r.a"], ["r.b", "c.a"], ["c.b", "ground"]],
    probes: [
        (name: "p_lungs", node: "lungs", output: "pressure"),
        (name: "u", node: "r", output: "flow"),
    ],
)"#,
        compliance()
    )
}

/// v_n of C·dv/dt = (P − v)/R by the named method from v = 0, for the
/// source samples `p` (P_0 = 0: the step starts after t = 0).
fn reference(method: &str, p: &[f64]) -> Vec<f64> {
    let a = 1.0 / (FS * R * compliance());
    let mut v = vec![0.0; p.len()];
    for n in 0..p.len() {
        let (v1, v2) = (if n >= 1 { v[n - 1] } else { 0.0 }, if n >= 2 { v[n - 2] } else { 0.0 });
        let p_prev = if n >= 1 { p[n - 1] } else { 0.0 };
        v[n] = match method {
            // (v_n − v_{n−1})/dt = (P_n − v_n)/(RC).
            "BackwardEuler" => (v1 + a * p[n]) / (1.0 + a),
            // (3v_n − 4v_{n−1} + v_{n−2})/(2dt) = (P_n − v_n)/(RC), backward Euler first.
            "Bdf2" if n == 0 => (v1 + a * p[n]) / (1.0 + a),
            "Bdf2" => (4.0 * v1 - v2 + 2.0 * a * p[n]) / (3.0 + 2.0 * a),
            // (v_n − v_{n−1})/dt = ((P_n − v_n) + (P_{n−1} − v_{n−1}))/(2RC).
            _ => ((1.0 - 0.5 * a) * v1 + 0.5 * a * (p[n] + p_prev)) / (1.0 + 0.5 * a),
        };
    }
    v
}

#[test]
fn when_rc_is_charged_expect_each_integrator_to_follow_its_recurrence() {
    for method in ["Trapezoidal", "BackwardEuler", "Bdf2"] {
        let g = graph_from_text(&rc_graph(method), &[]);
        let out = run_probes(&g);
        let (p, u) = (&out[0], &out[1]);
        assert_eq!(p[0], 0.0, "the step starts after t = 0");
        let v = reference(method, p);
        let peak = p[1] / R;
        // Both sides are the same recurrence in f64, evaluated in different
        // orders (a sparse solve against the closed form): they agree to a few
        // ulps of the peak flow. A wrong history term differs by O(a) ≈ 0.2.
        let worst = u.iter().zip(p).zip(&v).map(|((u, p), v)| (u - (p - v) / R).abs()).fold(0.0, f64::max) / peak;
        assert!(worst < 1e-12, "{method}: worst difference {worst:e} of the peak flow");
        // The charge completes: after 17 time constants the flow is e^−17 of its peak or less.
        assert!(u[u.len() - 1].abs() < 1e-6 * peak, "{method}: the compliance did not charge");
    }
}

#[test]
fn when_reset_expect_the_same_samples_as_a_fresh_run() {
    for method in ["Trapezoidal", "BackwardEuler", "Bdf2"] {
        let g = graph_from_text(&rc_graph(method), &[]);
        let mut t = Transient::new(Circuit::build(&g).unwrap()).unwrap();
        let run = |t: &mut Transient| -> Vec<f64> {
            (0..88).map(|_| {
                t.step().unwrap();
                t.probe_values()[1]
            }).collect()
        };
        let first = run(&mut t);
        t.reset();
        let second = run(&mut t);
        // The history is state: a reset that kept any of it would change the second run.
        assert_eq!(first, second, "{method}: a reset run differs from a fresh one");
    }
}
