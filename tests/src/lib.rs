//! Helpers shared by the workspace-level integration tests: load a graph from
//! text, run AC and transient analyses, read probes.

use std::path::{Path, PathBuf};

use phonate_core::ac::{self, AcPorts};
use phonate_core::circuit::Circuit;
use phonate_core::transient::Transient;
use phonate_core::{Graph, LoadOptions};

/// The repository root (the tests crate lives in `tests/`).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// A graph file of `graphs/`.
pub fn graph_path(name: &str) -> PathBuf {
    repo_root().join("graphs").join(name)
}

/// Loads a graph from text, as if it were a file in `graphs/`.
pub fn graph_from_text(text: &str, sets: &[(&str, &str)]) -> Graph {
    phonate_nodes::link();
    let opts = LoadOptions { sets: sets.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect(), ..Default::default() };
    match Graph::from_str("test.ron", text, &repo_root().join("graphs"), &opts) {
        Ok(g) => g,
        Err(e) => panic!("graph did not load:\n{e}"),
    }
}

/// Loads a graph file with `--set` edits.
pub fn load_graph(name: &str, sets: &[(&str, &str)]) -> Graph {
    phonate_nodes::link();
    let opts = LoadOptions { sets: sets.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect(), ..Default::default() };
    match Graph::load(&graph_path(name), &opts) {
        Ok(g) => g,
        Err(e) => panic!("graph did not load:\n{e}"),
    }
}

/// AC ports from node names: input element, output `node.output`.
pub fn ports(c: &Circuit, input: &str, output: &str) -> AcPorts {
    let (node, out) = output.split_once('.').unwrap();
    let oe = c.element_index(node).unwrap();
    let oi = c.element(oe).outputs().iter().position(|o| o.name == out).unwrap();
    AcPorts { input_element: c.element_index(input).unwrap(), output_element: oe, output: oi }
}

/// |H| in dB on a grid and the resonances picked from it.
pub fn ac_resonances(g: &Graph, input: &str, output: &str, f_max_hz: f64, df_hz: f64) -> Vec<phonate_analysis::Resonance> {
    let c = Circuit::build(g).unwrap();
    let p = ports(&c, input, output);
    let f: Vec<f64> = (1..=(f_max_hz / df_hz) as usize).map(|i| i as f64 * df_hz).collect();
    let h = ac::transfer(&c, &p, &f).unwrap();
    let db: Vec<f64> = h.iter().map(|z| 10.0 * (z.re * z.re + z.im * z.im).log10()).collect();
    phonate_analysis::resonances(&f, &db, 1.0)
}

/// Runs a transient and returns every probe's samples, in probe order.
pub fn run_probes(g: &Graph) -> Vec<Vec<f64>> {
    let c = Circuit::build(g).unwrap();
    let mut t = Transient::new(c).unwrap();
    let steps = (g.solver.duration_s * g.solver.sample_rate_hz).round() as usize;
    let mut out = vec![Vec::with_capacity(steps); t.circuit.probes.len()];
    for _ in 0..steps {
        t.step().unwrap();
        for (o, v) in out.iter_mut().zip(t.probe_values()) {
            o.push(*v);
        }
    }
    out
}

/// Runs the CLI in-process: (exit code, stdout, stderr).
pub fn cli(args: &[&str]) -> (i32, String, String) {
    let mut argv = vec!["phonate".to_string()];
    argv.extend(args.iter().map(|s| s.to_string()));
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = phonate_cli::main_with(&argv, &mut out, &mut err);
    (code, String::from_utf8_lossy(&out).into_owned(), String::from_utf8_lossy(&err).into_owned())
}

/// A fresh scratch directory under the target dir.
pub fn scratch(name: &str) -> PathBuf {
    let d = repo_root().join("target").join("test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Relative error |a/b − 1|.
pub fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}
