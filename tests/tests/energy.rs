//! Energy: trapezoidal integration of a linear network is the implicit
//! midpoint rule, so without losses the stored energy Σ½Li² + Σ½Cp² is
//! conserved to rounding, and with losses it can only decrease.

use phonate_core::circuit::Circuit;
use phonate_core::transient::Transient;
use phonate_tests::*;

fn energies(text: &str, steps: usize) -> Vec<f64> {
    let g = graph_from_text(text, &[]);
    let mut t = Transient::new(Circuit::build(&g).unwrap()).unwrap();
    (0..steps)
        .map(|_| {
            t.step().unwrap();
            t.stored_energy()
        })
        .collect()
}

fn tube(lossy: bool, lips: &str) -> String {
    let areas = "[0.6, 0.5, 0.3, 0.4, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 6.5, 5.0, 4.0, 3.0]";
    let losses = if lossy { "wall: (mass_g_cm2: 1.5, resistance_dyn_s_cm3: 1600.0, stiffness_dyn_cm3: 30000.0)" } else { "viscous_loss: false, thermal_loss: false" };
    format!(
        r#"#![enable(implicit_some)]
(
    nodes: [
        (name: "glottis", kind: {{"flow_source": (waveform: Impulse(volume_cm3: 0.5))}}),
        (name: "tract", kind: {{"area_function": (areas_cm2: {areas}, section_length_cm: 1.25, {losses})}}),
        (name: "lips", kind: {lips}),
    ],
    connections: [["glottis.out", "tract.in"], ["tract.out", "lips.in"]],
)"#
    )
}

#[test]
fn when_lossless_graph_without_excitation_expect_constant_energy() {
    // The impulse enters through steps 0 and 1 (the trapezoid averages b_0 and
    // b_1); from step 1 on nothing is injected or lost.
    let e = energies(&tube(false, r#"{"closed_end": ()}"#), 5000);
    let e0 = e[1];
    let worst = e[1..].iter().map(|v| (v - e0).abs() / e0).fold(0.0, f64::max);
    println!("lossless: E = {e0:.6e} erg, worst relative drift {worst:.2e} over 5000 steps");
    // Rounding of ~4·10⁴ solves of a well-conditioned system: 1e-10 is generous.
    assert!(worst < 1e-10, "{worst}");
    assert!(e0 > 0.0);
}

#[test]
fn when_lossy_graph_without_excitation_expect_energy_only_decreases() {
    // Midpoint rule: E_{n+1} − E_n = −dt·(dissipated power at the midpoint) ≤ 0.
    let e = energies(&tube(true, r#"{"flanagan_radiation": ()}"#), 5000);
    let mut increases = 0;
    for w in e[1..].windows(2) {
        if w[1] > w[0] * (1.0 + 1e-12) {
            increases += 1;
        }
    }
    println!("lossy: E from {:.6e} to {:.6e} erg, {increases} increases", e[1], e[e.len() - 1]);
    assert_eq!(increases, 0);
    assert!(e[e.len() - 1] < 0.5 * e[1]);
}
