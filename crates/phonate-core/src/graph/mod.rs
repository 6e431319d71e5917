//! The `.ron` graph format: named nodes, connections between named ports,
//! probes and solver settings. Loading is a pipeline of named phases, one file
//! each, which [`Graph::from_str`] runs in this order: `parse` (text → raw
//! graph with spans; node names), `validate` (solver settings, constants),
//! `set` (`--set` edits the node texts), `validate` (node kinds, typed
//! specs), `topology` (connections → junctions), `paths` (where relative
//! paths resolve; the per-load file cache), `adjacency` (the tube area each
//! port sees), `build` (each node once, which checks its fields), `topology`
//! (dangling ports; short circuits and paths to ground with petgraph, on an
//! otherwise sound graph), `probes` and `controls` (the contours). Every problem is reported at once,
//! each with file, line:column, node and field (`diagnostics`), before the
//! solver ever sees a matrix; values accepted but atypical are kept as
//! [`Graph::warnings`]. `structure` is the last check, run by
//! [`crate::circuit::Circuit::build`] on the declared entries: a system
//! singular for every value is refused with the user's node names.

mod adjacency;
mod build;
mod controls;
mod diagnostics;
mod limits;
mod parse;
pub(crate) mod paths;
mod probes;
mod ron_text;
mod set;
pub(crate) mod structure;
mod suggest;
mod topology;
mod validate;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::constants::PhysicalConstants;
use crate::element::Element;
use crate::error::{Diagnostic, LoadError};
use crate::params::NodeInfo;
use crate::spec::{BuildCtx, FieldProblem, NodeSpec};
use build::{Built, LoadEnv};
use diagnostics::Src;
pub(crate) use diagnostics::ron_options;

pub use controls::ControlInput;
pub use limits::{input_text, read_input_bytes, read_input_text, MAX_INPUT_BYTES};
pub use paths::{FileCache, FileUse};
pub use ron_text::field_offset;
pub use set::{set_field, swap_node_kind};

/// The time integrator; the solver owns it, elements never see which one runs.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Integrator {
    /// Trapezoidal rule: second order, no numerical damping (default).
    #[default]
    Trapezoidal,
    /// Backward Euler: first order, strongly damped (damps F3 and F4 at 44.1 kHz).
    BackwardEuler,
    /// Second-order backward differentiation; the first step is backward Euler.
    Bdf2,
}

/// The most time steps one run may have (duration_s · sample_rate_hz): 2³²,
/// 27 h at 44.1 kHz. Each probe stores one f64 per step.
pub const MAX_STEPS: u64 = 1 << 32;

/// Solver settings of a graph.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    pub sample_rate_hz: f64,
    pub duration_s: f64,
    pub integrator: Integrator,
    /// Relative Newton tolerance; the absolute part is this times the unknown's typical scale.
    pub newton_rtol: f64,
    pub newton_max_iterations: usize,
    /// Solve nonlinear graphs by Newton on the nonlinear ports against the
    /// linear part factored once (one sparse solve per step), instead
    /// of refactoring at every Newton iteration.
    pub fast_path: bool,
    /// Solve constant matrices with the compiled triangular kernel
    /// (`kernel/`) instead of faer's general sparse solve.
    pub compiled_kernel: bool,
    /// How often contours are evaluated, Hz (None: at every step).
    pub control_rate_hz: Option<f64>,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            sample_rate_hz: 44100.0,
            duration_s: 0.1,
            integrator: Integrator::Trapezoidal,
            newton_rtol: 1e-10,
            newton_max_iterations: 50,
            fast_path: true,
            compiled_kernel: true,
            control_rate_hz: None,
        }
    }
}

/// A probe: a named output of a node, sampled at every step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSpec {
    pub name: String,
    pub node: String,
    pub output: String,
}

/// A port reference `node.port`, or the reference `ground`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PortRef {
    Ground,
    /// A port of a node that failed to load (only while validating).
    Unchecked,
    Port { node: usize, port: usize },
}

/// A node of a loaded graph.
#[derive(Debug)]
pub struct GraphNode {
    pub name: String,
    pub spec: Box<dyn NodeSpec>,
    pub info: NodeInfo,
    /// The spec as RON text after `--set` edits (for round-trips and records).
    pub ron: String,
    /// Area offered across each port's junction by a tube, cm².
    pub adjacent_area_cm2: Vec<Option<f64>>,
    /// Fields given by `--set`; their relative paths resolve against
    /// [`Graph::set_base_dir`].
    pub set_fields: Vec<String>,
    /// Where the node's kind starts in the graph file (1-based; 0 when
    /// not in a file), for problems found after loading.
    pub line: usize,
    pub col: usize,
}

/// A loaded, validated graph, with the elements its load built.
#[derive(Debug)]
pub struct Graph {
    pub file: String,
    pub base_dir: PathBuf,
    /// Where relative paths given by `--set` resolve (`paths.rs`).
    pub set_base_dir: PathBuf,
    pub solver: SolverSettings,
    pub constants: PhysicalConstants,
    pub nodes: Vec<GraphNode>,
    /// Junctions: each a set of ports that share one pressure.
    pub junctions: Vec<Vec<PortRef>>,
    pub probes: Vec<ProbeSpec>,
    /// Fields that follow contours (`controls:` and the load's inputs).
    pub controls: Vec<crate::controls::Control>,
    /// Values accepted but outside what the kinds or the solver consider
    /// typical ([`Graph::warnings`]).
    warnings: Vec<Diagnostic>,
    /// The files the load read; a node built again reads from here.
    files: FileCache,
    built: Built,
}

/// What one load did: how many times each node was built and each file read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoadStats {
    /// (node, builds), in graph order.
    pub builds: Vec<(String, usize)>,
    pub files: Vec<FileUse>,
}

/// Edits applied while loading.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// `NODE.FIELD = RON value` edits (`--set`).
    pub sets: Vec<(String, String)>,
    pub sample_rate_hz: Option<f64>,
    pub duration_s: Option<f64>,
    /// The directory relative paths in `sets` resolve against: the CLI passes
    /// the working directory. None: the graph's directory, as if the value
    /// were written in the file.
    pub set_base_dir: Option<PathBuf>,
    /// Contours given with the load (`--control`, the library's arrays),
    /// beside those of the file.
    pub controls: Vec<ControlInput>,
}


impl Graph {
    /// Reads and validates a graph file.
    pub fn load(path: &Path, opts: &LoadOptions) -> Result<Graph, LoadError> {
        let file = path.display().to_string();
        let text = read_input_text(path).map_err(|e| LoadError {
            diagnostics: vec![Diagnostic { file: file.clone(), line: 0, col: 0, node: None, field: None, message: format!("the graph: {e}") }],
        })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Graph::from_str(&file, &text, &base, opts)
    }

    /// Validates a graph given as text (`file` names it in diagnostics;
    /// relative paths in it resolve against `base_dir`). Runs the phases in order; each adds its
    /// problems to one list, so every problem is reported at once.
    pub fn from_str(file: &str, text: &str, base_dir: &Path, opts: &LoadOptions) -> Result<Graph, LoadError> {
        // A UTF-8 byte-order mark (some editors write one) is not part of the graph.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let src = Src::new(file, text);
        let raw = parse::parse(&src)?;
        if raw.nodes.is_empty() {
            // Nothing to simulate: a run would write a CSV of time alone.
            let off = text.find("nodes").unwrap_or(0);
            return Err(LoadError { diagnostics: vec![src.diag(off, None, Some("nodes"), "the graph has no nodes; a graph needs at least one node, connected, with a probe")] });
        }
        let mut diags: Vec<Diagnostic> = Vec::new();
        let solver = validate::solver(&src, raw.solver, opts, &mut diags);
        let constants = validate::constants(&src, raw.constants, &mut diags);
        let names = parse::names(&src, &raw.nodes, &mut diags);
        let texts = set::apply_sets(&raw.nodes, &names, &opts.sets, &mut diags);
        let specs = validate::specs(&src, &raw.nodes, &texts, &opts.sets, &mut diags);
        let infos: Vec<Option<NodeInfo>> = specs.iter().map(|s| s.as_ref().map(|(_, i)| i.clone())).collect();
        let junctions = topology::connect(&src, &raw.connections, &names, &infos, &mut diags);
        let set_base_dir = paths::set_base_dir(opts, base_dir);
        let files = FileCache::default();
        let env = LoadEnv { constants: &constants, base_dir, set_base_dir: &set_base_dir, sample_rate_hz: solver.sample_rate_hz, files: &files };
        let adjacent = adjacency::adjacent_areas(&env, &raw.nodes, &texts, &specs, &junctions.junctions);
        let built = build::build_all(&src, &env, &raw.nodes, &texts, &specs, &junctions.junctions, &adjacent, &mut diags);
        topology::dangling_ports(&src, &raw.nodes, &infos, &junctions, &mut diags);
        if diags.is_empty() {
            topology::check_paths_to_ground(&src, &raw.nodes, &raw.connections, &infos, &junctions, &mut diags);
        }
        let probes = probes::check_probes(&src, &raw.probes, &names, &built, &mut diags);
        let controls = controls::controls(&src, &raw.controls, &opts.controls, &raw.nodes, &names, &texts, (&env, &adjacent, &built), &mut diags);
        if !diags.is_empty() {
            diags.sort_by_key(|d| (d.file != file, d.line, d.col));
            return Err(LoadError { diagnostics: diags });
        }
        let mut warnings = validate::solver_warnings(&src, raw.solver, opts, &solver);
        warnings.extend(build::typical_warnings(&src, &raw.nodes, &specs, &opts.sets));
        warnings.extend(build::file_warnings(&src, &raw.nodes, &built));
        let nodes = raw
            .nodes
            .iter()
            .zip(specs)
            .zip(texts)
            .zip(adjacent)
            .map(|(((n, s), t), adjacent_area_cm2)| {
                let (spec, info) = s.expect("no diagnostics means every spec loaded");
                let (line, col) = src.line_col(src.offset_of(n.kind.get_ron()));
                GraphNode { name: n.name.clone(), spec, info, ron: t.text, adjacent_area_cm2, set_fields: t.set_fields, line, col }
            })
            .collect();
        let junctions = junctions.junctions;
        Ok(Graph { file: file.to_string(), base_dir: base_dir.to_path_buf(), set_base_dir, solver, constants, nodes, junctions, probes, controls, warnings, files, built })
    }

    /// Values the load accepted although they lie outside the range a kind
    /// declares typical (`#[param(typical = …)]`) or are unlikely solver
    /// settings (a sample rate below 8 kHz, fewer than 100 steps), each
    /// located like a problem. Commands print them as `warning: …` and `run`
    /// lists them in summary.json's `warnings`.
    pub fn warnings(&self) -> &[Diagnostic] {
        &self.warnings
    }

    pub fn node_index(&self, name: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n.name == name)
    }

    /// The context node `i` builds with (the same as during the load).
    pub fn build_ctx(&self, i: usize) -> BuildCtx<'_> {
        let n = &self.nodes[i];
        let env = LoadEnv { constants: &self.constants, base_dir: &self.base_dir, set_base_dir: &self.set_base_dir, sample_rate_hz: self.solver.sample_rate_hz, files: &self.files };
        env.ctx(&n.name, &n.set_fields, &n.adjacent_area_cm2)
    }

    /// Node `i`'s element: the one the load built, the first time it is asked
    /// for; afterwards (a second circuit from the same graph) a new build.
    pub(crate) fn take_element(&self, i: usize) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        match self.built.take(i) {
            Some(el) => Ok(el),
            None => self.built.build(i, self.nodes[i].spec.as_ref(), &self.build_ctx(i)),
        }
    }

    /// How many times each node was built and each file read, so far.
    pub fn stats(&self) -> LoadStats {
        LoadStats { builds: self.nodes.iter().enumerate().map(|(i, n)| (n.name.clone(), self.built.builds(i))).collect(), files: self.files.uses() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_setting_a_field_expect_replaced_and_others_kept() {
        let t = r#"{"k": (a: 1.0, b: [1, 2], // note
            c: "x,y")}"#;
        let out = set_field(t, "b", "[3]", &[]).unwrap();
        assert_eq!(out, r#"{"k": (a: 1.0, b: [3], c: "x,y")}"#);
        let out = set_field(t, "d", "2.0", &["a"]).unwrap();
        assert_eq!(out, r#"{"k": (b: [1, 2], c: "x,y", d: 2.0)}"#);
        assert_eq!(field_offset(t, "c"), t.find("c:"));
    }

    fn swap_test_kind() -> NodeInfo {
        NodeInfo { kind: "swap_test_kind", summary: "", citation: "", ports: &[], ports_conduct: true, params: &[], example: "", set_replaces: &[] }
    }
    inventory::submit! { crate::NodeKind { info: swap_test_kind } }

    #[test]
    fn when_swapping_a_node_kind_expect_only_its_tag_replaced() {
        let t = r#"(nodes: [(name: "a", kind: {"x": (v: 1.0)}), (name: "b", kind: { "y" : ()})])"#;
        let out = swap_node_kind(t, "b", "swap_test_kind").unwrap();
        assert_eq!(out, t.replace(r#""y""#, r#""swap_test_kind""#));
        assert!(swap_node_kind(t, "c", "swap_test_kind").unwrap_err().contains("no node `c`; nodes: a, b"));
        assert!(swap_node_kind(t, "a", "no_such_kind").unwrap_err().contains("unknown node kind `no_such_kind`; known kinds: swap_test_kind"));
    }
}
