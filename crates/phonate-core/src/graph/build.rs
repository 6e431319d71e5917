//! Phase 7, build: every node's spec builds its element once, which checks its
//! field values (problems located at the field); the elements are kept for
//! the probe check and for [`crate::circuit::Circuit::build`], so a load
//! builds each node once and reads each file once.

use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use super::diagnostics::Src;
use super::parse::RawNode;
use super::paths::FileCache;
use super::ron_text::field_offset;
use super::set::NodeText;
use super::validate::LoadedSpec;
use super::PortRef;
use crate::constants::PhysicalConstants;
use crate::element::Element;
use crate::error::Diagnostic;
use crate::spec::{BuildCtx, FieldProblem, NodeSpec};

/// What every node of one load builds with.
pub(crate) struct LoadEnv<'a> {
    pub constants: &'a PhysicalConstants,
    pub base_dir: &'a Path,
    pub set_base_dir: &'a Path,
    pub sample_rate_hz: f64,
    pub files: &'a FileCache,
}

impl<'a> LoadEnv<'a> {
    pub fn ctx(&self, node_name: &'a str, set_fields: &'a [String], adjacent_area_cm2: &'a [Option<f64>]) -> BuildCtx<'a> {
        BuildCtx::new(self.constants, self.base_dir, self.sample_rate_hz, node_name, adjacent_area_cm2)
            .with_files(self.files)
            .with_command_line_fields(self.set_base_dir, set_fields)
    }
}

/// The elements a load built, each taken by the first circuit built from the
/// graph, and how many times each node was built.
pub(crate) struct Built {
    elements: Mutex<Vec<Option<Box<dyn Element>>>>,
    builds: Vec<AtomicUsize>,
}

impl Built {
    pub fn new(n_nodes: usize) -> Built {
        Built { elements: Mutex::new((0..n_nodes).map(|_| None).collect()), builds: (0..n_nodes).map(|_| AtomicUsize::new(0)).collect() }
    }
    /// Builds node `i` from its spec, counted.
    pub fn build(&self, i: usize, spec: &dyn NodeSpec, ctx: &BuildCtx) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        self.builds[i].fetch_add(1, Ordering::Relaxed);
        spec.build(ctx)
    }
    fn elements(&self) -> std::sync::MutexGuard<'_, Vec<Option<Box<dyn Element>>>> {
        // A poisoned lock only means a build panicked; the vector is still whole.
        self.elements.lock().unwrap_or_else(|p| p.into_inner())
    }
    pub fn take(&self, i: usize) -> Option<Box<dyn Element>> {
        self.elements()[i].take()
    }
    pub fn builds(&self, i: usize) -> usize {
        self.builds[i].load(Ordering::Relaxed)
    }
    /// `f` of node `i`'s element, if it built (a contour's points are checked on it).
    pub fn with_element<R>(&self, i: usize, f: impl FnOnce(&dyn Element) -> R) -> Option<R> {
        self.elements()[i].as_deref().map(f)
    }
    /// The outputs of node `i`'s element, if it built.
    pub fn outputs(&self, i: usize) -> Option<Vec<crate::element::OutputInfo>> {
        self.elements()[i].as_ref().map(|el| el.outputs())
    }
}

impl std::fmt::Debug for Built {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kept = self.elements().iter().filter(|e| e.is_some()).count();
        write!(f, "Built {{ {kept} of {} elements kept }}", self.builds.len())
    }
}

/// Values outside the typical ranges the kinds declare, located at their
/// field, or at the `--set` that gave them.
pub(crate) fn typical_warnings(src: &Src, nodes: &[RawNode], specs: &[LoadedSpec], sets: &[(String, String)]) -> Vec<Diagnostic> {
    let mut w = Vec::new();
    for (n, s) in nodes.iter().zip(specs) {
        let Some((spec, _)) = s else { continue };
        let off = src.offset_of(n.kind.get_ron());
        for p in spec.typical_warnings() {
            let field = p.field.as_deref().unwrap_or_default();
            let set = sets.iter().rev().find(|(path, _)| path.split_once('.') == Some((n.name.as_str(), field)));
            w.push(match set {
                Some((path, value)) => super::diagnostics::set_diag(path, value, Some(&n.name), p.field.as_deref(), p.message),
                None => {
                    let o = field_offset(n.kind.get_ron(), field).map_or(off, |x| off + x);
                    src.diag(o, Some(&n.name), p.field.as_deref(), p.message)
                }
            });
        }
    }
    w
}

/// [`typical_warnings`] for the values the built elements read from files
/// (an area table), located at the field that names the file.
pub(crate) fn file_warnings(src: &Src, nodes: &[RawNode], built: &Built) -> Vec<Diagnostic> {
    let mut w = Vec::new();
    for (i, n) in nodes.iter().enumerate() {
        let off = src.offset_of(n.kind.get_ron());
        for (field, message) in built.with_element(i, |e| e.file_warnings()).unwrap_or_default() {
            let o = field_offset(n.kind.get_ron(), field).map_or(off, |x| off + x);
            w.push(src.diag(o, Some(&n.name), Some(field), message));
        }
    }
    w
}

/// Per node and port, whether anything else at the port's junction conducts
/// (ground, a grounded port, a port of a conducting node); a node that did
/// not load counts as conducting, so its neighbours are not blamed for it.
fn junction_conducts(specs: &[LoadedSpec], junctions: &[Vec<PortRef>]) -> Vec<Vec<bool>> {
    let mut flags: Vec<Vec<bool>> = specs.iter().map(|s| s.as_ref().map_or(Vec::new(), |(_, i)| vec![true; i.ports.len()])).collect();
    for junction in junctions {
        let carries = |q: &PortRef| match q {
            PortRef::Port { node, port } => specs[*node].as_ref().is_none_or(|(_, i)| i.ports_conduct || i.ports[*port].grounded),
            _ => true,
        };
        for p in junction {
            if let PortRef::Port { node, port } = p {
                if let Some(f) = flags[*node].get_mut(*port) {
                    *f = junction.iter().any(|q| q != p && carries(q));
                }
            }
        }
    }
    flags
}

/// Builds every node that loaded; problems are located at their field.
#[allow(clippy::too_many_arguments)] // the load's parts, each owned by an earlier phase
/// The fields of each node that a control names (`controls:` paths and the
/// load's own contours), read before the build so a node can build the
/// structure a varying field needs ([`BuildCtx::follows_contour`]). Paths
/// that name no node are left to the controls phase to report.
pub(crate) fn contour_fields(raw: &[&ron::value::RawValue], inputs: &[String], names: &HashMap<String, usize>, n_nodes: usize) -> Vec<Vec<String>> {
    // Only `path` is read; the controls phase checks the rest.
    #[derive(serde::Deserialize)]
    struct PathOnly {
        path: String,
    }
    let mut out = vec![Vec::new(); n_nodes];
    let paths = raw.iter().filter_map(|r| r.into_rust::<PathOnly>().ok().map(|p| p.path)).chain(inputs.iter().cloned());
    for path in paths {
        if let Some((node, field)) = path.split_once('.') {
            if let Some(&i) = names.get(node) {
                out[i].push(field.to_string());
            }
        }
    }
    out
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn build_all(src: &Src, env: &LoadEnv, nodes: &[RawNode], texts: &[NodeText], specs: &[LoadedSpec], junctions: &[Vec<PortRef>], adjacent: &[Vec<Option<f64>>], contours: &[Vec<String>], diags: &mut Vec<Diagnostic>) -> Built {
    let built = Built::new(nodes.len());
    let mut problems: Vec<Vec<FieldProblem>> = vec![Vec::new(); specs.len()];
    let conducts = junction_conducts(specs, junctions);
    {
        let mut elements = built.elements();
        for (i, s) in specs.iter().enumerate() {
            let Some((spec, _)) = s else { continue };
            match built.build(i, spec.as_ref(), &env.ctx(&nodes[i].name, &texts[i].set_fields, &adjacent[i]).with_contour_fields(&contours[i]).with_junction_conducts(&conducts[i])) {
                Ok(el) => elements[i] = Some(el),
                Err(p) => problems[i] = p,
            }
        }
    }
    // A tube that failed offers no end area, so a neighbour that takes its
    // area from it (a radiation load, a glottis) fails too, with a message
    // that no tube is connected. Such a node is built again with a stand-in
    // area at those ports; if that succeeds, its problems were only the
    // consequence, and the tube's own are the ones to fix. (Only a graph
    // that fails builds a node twice.)
    let failed: Vec<bool> = problems.iter().map(|p| !p.is_empty()).collect();
    // The junctions each node is in, so a failed node looks at its own, not all.
    let mut node_junctions: Vec<Vec<usize>> = vec![Vec::new(); specs.len()];
    for (k, junction) in junctions.iter().enumerate() {
        for p in junction {
            if let PortRef::Port { node, .. } = p {
                node_junctions[*node].push(k);
            }
        }
    }
    for i in 0..specs.len() {
        let Some((spec, _)) = &specs[i] else { continue };
        if !failed[i] {
            continue;
        }
        let mut stand_in = adjacent[i].clone();
        for junction in node_junctions[i].iter().map(|&k| &junctions[k]) {
            let next_to_failed = junction.iter().any(|q| matches!(q, PortRef::Port { node, .. } if *node != i && failed[*node]));
            for p in junction {
                if let PortRef::Port { node, port } = p {
                    if *node == i && next_to_failed && stand_in[*port].is_none() {
                        stand_in[*port] = Some(1.0);
                    }
                }
            }
        }
        if stand_in != adjacent[i] && built.build(i, spec.as_ref(), &env.ctx(&nodes[i].name, &texts[i].set_fields, &stand_in).with_contour_fields(&contours[i])).is_ok() {
            problems[i].clear();
        }
    }
    for (i, problems) in problems.into_iter().enumerate() {
        let n = &nodes[i];
        let off = src.offset_of(n.kind.get_ron());
        for p in problems {
            let o = p.field.as_deref().and_then(|f| field_offset(n.kind.get_ron(), f)).map_or(off, |x| off + x);
            diags.push(src.diag(o, Some(&n.name), p.field.as_deref(), p.message));
        }
    }
    built
}
