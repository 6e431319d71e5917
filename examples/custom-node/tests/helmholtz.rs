//! The Helmholtz resonator: conformance (phonate-testkit), its parameter table
//! against its struct, its antiresonance in
//! a tract against the Kinsler & Frey formula, its example graph through the
//! custom phonate binary's entry point, and bad input.

use std::path::{Path, PathBuf};

use phonate_core::ac::{self, AcPorts};
use phonate_core::circuit::Circuit;
use phonate_core::{Graph, LoadOptions};

phonate_testkit::install_counting_allocator!();

fn crate_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn graph_from_text(text: &str) -> Graph {
    phonate_custom_node::link();
    Graph::from_str("test.ron", text, &crate_dir().join("graphs"), &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn cli(args: &[&str]) -> (i32, String, String) {
    phonate_custom_node::link();
    let mut argv = vec!["phonate-custom".to_string()];
    argv.extend(args.iter().map(|s| s.to_string()));
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = phonate_cli::main_with(&argv, &mut out, &mut err);
    (code, String::from_utf8_lossy(&out).into_owned(), String::from_utf8_lossy(&err).into_owned())
}

#[test]
fn when_checking_helmholtz_kind_expect_every_conformance_check_passes() {
    phonate_custom_node::link();
    let info = phonate_core::params::lookup("helmholtz_resonator").expect("registered through inventory");
    let report = phonate_testkit::check_all(&info, &phonate_testkit::Config::default(), Some(&phonate_testkit::counting::allocations_on_this_thread));
    println!("{report}");
    assert!(report.passed(), "{report}");
}

#[test]
fn when_helmholtz_serialized_expect_its_fields_equal_to_its_table() {
    phonate_custom_node::link();
    let info = phonate_core::params::lookup("helmholtz_resonator").expect("registered through inventory");
    assert_eq!(phonate_core::params::table_mismatches(&info), Ok(Vec::new()));
}

#[test]
fn when_resonator_hangs_from_a_lossless_tract_expect_zero_at_kinsler_frey_frequency() {
    // Kinsler & Frey §10.8: f = (c/2π)·sqrt(A/(V·l_eff)), l_eff = l + 1.7·sqrt(A/π),
    // computed here from the constants, not from the node's code: 685.71 Hz.
    let (a, l, v, c) = (0.5f64, 1.0f64, 20.0f64, 3.53e4f64);
    let f_h = c / (2.0 * std::f64::consts::PI) * (a / (v * (l + 1.7 * (a / std::f64::consts::PI).sqrt()))).sqrt();
    assert!((f_h - 685.71).abs() < 0.01);
    // With a lossless neck (R = 0) the branch impedance vanishes at f_h, so the
    // junction pressure and with it the lip flow are exactly zero there.
    let tube = ["5.0"; 10].join(", ");
    let text = format!(
        r#"#![enable(implicit_some)]
(
    nodes: [
        (name: "glottis", kind: {{"flow_source": (waveform: Impulse(volume_cm3: 1.0))}}),
        (name: "pharynx", kind: {{"area_function": (areas_cm2: [{tube}], section_length_cm: 0.875, viscous_loss: false, thermal_loss: false)}}),
        (name: "sinus", kind: {{"helmholtz_resonator": (neck_area_cm2: {a}, neck_length_cm: {l}, cavity_volume_cm3: {v})}}),
        (name: "mouth", kind: {{"area_function": (areas_cm2: [{tube}], section_length_cm: 0.875, viscous_loss: false, thermal_loss: false)}}),
        (name: "lips", kind: {{"flanagan_radiation": ()}}),
    ],
    connections: [["glottis.out", "pharynx.in"], ["pharynx.out", "sinus.in", "mouth.in"], ["mouth.out", "lips.in"]],
)"#
    );
    let g = graph_from_text(&text);
    let circuit = Circuit::build(&g).unwrap();
    let lips = circuit.element_index("lips").unwrap();
    let ports = AcPorts { input_element: circuit.element_index("glottis").unwrap(), output_element: lips, output: 0 };
    let df = 0.1;
    let f: Vec<f64> = (0..).map(|i| 0.7 * f_h + i as f64 * df).take_while(|&x| x < 1.3 * f_h).collect();
    let h = ac::transfer(&circuit, &ports, &f).unwrap();
    let mag: Vec<f64> = h.iter().map(|z| (z.re * z.re + z.im * z.im).sqrt()).collect();
    let (k, min) = mag.iter().enumerate().fold((0, f64::INFINITY), |b, (i, &m)| if m < b.1 { (i, m) } else { b });
    let peak = mag.iter().fold(0.0f64, |m, &x| m.max(x));
    println!("antiresonance at {:.2} Hz (|H| = {min:.3e}, peak {peak:.3e}); Kinsler & Frey {f_h:.2} Hz", f[k]);
    // The zero is exact; the 0.1 Hz grid puts the sampled minimum within 0.05 Hz
    // of it (7e-5 relative); 2e-4 allows for the grid alignment.
    assert!((f[k] - f_h).abs() / f_h < 2e-4, "{} vs {f_h}", f[k]);
    assert!(min < 1e-3 * peak, "the zero is deep: {min} vs peak {peak}");
}

#[test]
fn when_running_the_example_graph_through_the_custom_binary_expect_outputs() {
    let graph = crate_dir().join("graphs").join("side_branch.ron");
    let out = std::env::temp_dir().join("phonate_custom_node_side_branch");
    let _ = std::fs::remove_dir_all(&out);
    let (code, stdout, err) = cli(&["run", graph.to_str().unwrap(), "--out", out.to_str().unwrap(), "--duration-s", "0.05"]);
    assert_eq!(code, 0, "{err}");
    println!("{stdout}");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["steps"], 2205);
    // The resonance the node reports is the formula's (see graphs/side_branch.ron).
    let f = s["nodes"]["sinus"]["resonance_hz"].as_f64().expect("a number, as every numeric fact");
    assert!((f - 685.71).abs() < 0.01, "{f}");
    for p in ["glottal_flow", "sinus_flow", "lip_flow", "speech"] {
        let rms = s["probes"][p]["rms"].as_f64().unwrap();
        assert!(rms.is_finite() && rms > 0.0, "{p}: {rms}");
    }
    let (code, stdout, err) = cli(&["nodes"]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("helmholtz_resonator: Helmholtz side-branch resonator"), "the custom binary lists the custom kind");
}

#[test]
fn when_cavity_volume_negative_expect_bad_input_naming_the_field() {
    let graph = crate_dir().join("graphs").join("side_branch.ron");
    let (code, _, err) = cli(&["check", graph.to_str().unwrap(), "--set", "sinus.cavity_volume_cm3=-1.0"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("node `sinus`") && err.contains("field `cavity_volume_cm3`") && err.contains("must be > 0"), "{err}");
}
