//! The `.ron` graph format: named nodes, connections between named ports,
//! probes and solver settings. Loading reports every problem at once, each with
//! file, line:column, node and field; the topology is checked (petgraph) before
//! the solver ever sees a matrix.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use petgraph::graph::{NodeIndex, UnGraph};
use ron::value::RawValue;
use serde::{Deserialize, Serialize};

use crate::constants::PhysicalConstants;
use crate::error::{fmt_value, Diagnostic, LoadError};
use crate::params::{self, NodeInfo};
use crate::spec::{BuildCtx, NodeSpec};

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
    /// (`kernel.rs`) instead of faer's general sparse solve.
    pub compiled_kernel: bool,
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

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGraph<'a> {
    #[serde(default)]
    solver: Option<&'a RawValue>,
    #[serde(default)]
    constants: Option<&'a RawValue>,
    #[serde(borrow)]
    nodes: Vec<RawNode<'a>>,
    #[serde(borrow, default)]
    connections: Vec<Vec<&'a RawValue>>,
    #[serde(borrow, default)]
    probes: Vec<&'a RawValue>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNode<'a> {
    name: String,
    #[serde(borrow)]
    kind: &'a RawValue,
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
}

/// A loaded, validated graph.
#[derive(Debug)]
pub struct Graph {
    pub file: String,
    pub base_dir: PathBuf,
    pub solver: SolverSettings,
    pub constants: PhysicalConstants,
    pub nodes: Vec<GraphNode>,
    /// Junctions: each a set of ports that share one pressure.
    pub junctions: Vec<Vec<PortRef>>,
    pub probes: Vec<ProbeSpec>,
}

/// Edits applied while loading.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// `NODE.FIELD = RON value` edits (`--set`).
    pub sets: Vec<(String, String)>,
    pub sample_rate_hz: Option<f64>,
    pub duration_s: Option<f64>,
}

struct Src<'a> {
    file: &'a str,
    text: &'a str,
}

impl Src<'_> {
    fn offset_of(&self, s: &str) -> usize {
        let base = self.text.as_ptr() as usize;
        let p = s.as_ptr() as usize;
        if p >= base && p <= base + self.text.len() {
            p - base
        } else {
            0
        }
    }
    fn line_col(&self, offset: usize) -> (usize, usize) {
        let before = &self.text[..offset.min(self.text.len())];
        let line = before.matches('\n').count() + 1;
        let col = before.rfind('\n').map_or(before.chars().count(), |i| before[i + 1..].chars().count()) + 1;
        (line, col)
    }
    fn diag(&self, offset: usize, node: Option<&str>, field: Option<&str>, message: impl Into<String>) -> Diagnostic {
        let (line, col) = self.line_col(offset);
        Diagnostic {
            file: self.file.to_string(),
            line,
            col,
            node: node.map(str::to_string),
            field: field.map(str::to_string),
            message: message.into(),
        }
    }
    /// A diagnostic from a ron error whose span is relative to `within`.
    fn ron_diag(&self, within: &str, e: &ron::error::SpannedError, node: Option<&str>) -> Diagnostic {
        let base = self.offset_of(within);
        let off = base + offset_in(within, e.span.start.line, e.span.start.col);
        let msg = e.code.to_string();
        let field = field_of_ron_error(&msg);
        self.diag(off, node, field.as_deref(), msg)
    }
}

fn offset_in(text: &str, line: usize, col: usize) -> usize {
    let mut off = 0;
    for (i, l) in text.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            let chars: usize = l.chars().take(col.saturating_sub(1)).map(char::len_utf8).sum();
            return off + chars;
        }
        off += l.len();
    }
    off.min(text.len())
}

fn field_of_ron_error(msg: &str) -> Option<String> {
    // serde's messages name fields in backquotes: "unknown field `x`", "missing field `x`".
    for key in ["unknown field `", "missing field `", "Unexpected missing field named `", "field `"] {
        if let Some(i) = msg.find(key) {
            let rest = &msg[i + key.len()..];
            return rest.find('`').map(|j| rest[..j].to_string());
        }
    }
    for key in ["Unexpected field named `", "No field named `"] {
        if let Some(i) = msg.find(key) {
            let rest = &msg[i + key.len()..];
            return rest.find('`').map(|j| rest[..j].to_string());
        }
    }
    None
}

fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// One field of a RON struct body: its name, where the field starts, where
/// its value starts (after the colon) and where it ends.
type FieldSpan = (String, usize, usize, usize);

/// Byte ranges of the top-level `name: value` fields of a RON struct body
/// `( … )` starting at `open` (the index of `(`), and the index of the
/// closing `)`. Skips strings and comments.
fn struct_fields(text: &str, open: usize) -> Option<(Vec<FieldSpan>, usize)> {
    let b = text.as_bytes();
    let mut i = open + 1;
    let mut depth = 0i32;
    let mut fields = Vec::new();
    let mut item_start = i;
    loop {
        if i >= b.len() {
            return None;
        }
        match b[i] {
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    if b[i] == b'\\' {
                        i += 1;
                    }
                    i += 1;
                }
            }
            b'/' if i + 1 < b.len() && b[i + 1] == b'/' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if i + 1 < b.len() && b[i + 1] == b'*' => {
                i += 2;
                while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                    i += 1;
                }
                i += 1;
            }
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' if depth > 0 => depth -= 1,
            b',' | b')' if depth == 0 => {
                let item = &text[item_start..i];
                if let Some(colon) = top_level_colon(item) {
                    let name = strip_comments(&item[..colon]).trim().to_string();
                    if !name.is_empty() {
                        fields.push((name, item_start, item_start + colon + 1, i));
                    }
                }
                if b[i] == b')' {
                    return Some((fields, i));
                }
                item_start = i + 1;
            }
            _ => {}
        }
        i += 1;
    }
}

fn strip_comments(s: &str) -> String {
    s.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join(" ")
}

fn top_level_colon(item: &str) -> Option<usize> {
    let b = item.as_bytes();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'/' if i + 1 < b.len() && b[i + 1] == b'/' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b':' => return Some(i),
            b'"' | b'(' | b'[' | b'{' => return None,
            _ => {}
        }
        i += 1;
    }
    None
}

/// The `(` that opens the fields of `{"tag": (…)}` or `{"tag": Name(…)}`.
fn body_open(kind_text: &str) -> Option<usize> {
    let b = kind_text.as_bytes();
    let mut i = 0;
    let mut in_str = false;
    let mut seen_colon = false;
    while i < b.len() {
        let ch = b[i];
        if in_str {
            if ch == b'\\' {
                i += 1;
            } else if ch == b'"' {
                in_str = false;
            }
        } else if ch == b'"' {
            in_str = true;
        } else if ch == b':' {
            seen_colon = true;
        } else if ch == b'(' && seen_colon {
            return Some(i);
        }
        i += 1;
    }
    None
}

/// The top-level field of a node's RON text whose `name: value` holds the byte `at`.
fn field_at(kind_text: &str, at: usize) -> Option<String> {
    let open = body_open(kind_text)?;
    let (fields, _) = struct_fields(kind_text, open)?;
    fields.into_iter().find(|f| f.1 <= at && at <= f.3).map(|f| f.0)
}

/// Offset (within `kind_text`) of the field named `field`, for diagnostics.
pub fn field_offset(kind_text: &str, field: &str) -> Option<usize> {
    let open = body_open(kind_text)?;
    let (fields, _) = struct_fields(kind_text, open)?;
    fields.iter().find(|f| f.0 == field).map(|f| {
        let item = &kind_text[f.1..f.2];
        f.1 + item.find(field).unwrap_or(0)
    })
}

/// Applies `field = value` to a node's RON text; removes the fields it replaces.
pub fn set_field(kind_text: &str, field: &str, value: &str, replaces: &[&str]) -> Result<String, String> {
    let open = body_open(kind_text).ok_or_else(|| "node spec has no field list `( … )`".to_string())?;
    let (fields, close) = struct_fields(kind_text, open).ok_or_else(|| "unbalanced node spec".to_string())?;
    let mut kept: Vec<String> = Vec::new();
    let mut found = false;
    for (name, start, colon, end) in &fields {
        if name == field {
            kept.push(format!("{field}: {value}"));
            found = true;
        } else if !replaces.contains(&name.as_str()) {
            let _ = colon;
            let item: Vec<&str> = kind_text[*start..*end].lines().filter(|l| !l.trim_start().starts_with("//")).map(str::trim).collect();
            kept.push(item.join(" ").trim().to_string());
        }
    }
    if !found {
        kept.push(format!("{field}: {value}"));
    }
    Ok(format!("{}{}{}", &kind_text[..=open], kept.join(", "), &kind_text[close..]))
}

/// Replaces the kind tag of node `node` in a graph's text by `new_kind`, keeping
/// its fields (`--swap` in `phonate compare`: the radiation loads share field
/// names, so a text-level swap of the tag is enough). The edited text still goes
/// through [`Graph::from_str`], so fields the new kind does not accept are
/// reported there. Errors name the unknown node or kind and list the valid ones.
pub fn swap_node_kind(text: &str, node: &str, new_kind: &str) -> Result<String, String> {
    let raw: RawGraph = ron_options().from_str(text).map_err(|e| format!("the graph does not parse: {}", e.code))?;
    let Some(n) = raw.nodes.iter().find(|n| n.name == node) else {
        let known: Vec<&str> = raw.nodes.iter().map(|n| n.name.as_str()).collect();
        return Err(format!("no node `{node}`; nodes: {}", known.join(", ")));
    };
    if params::lookup(new_kind).is_none() {
        let known: Vec<&str> = params::registered().iter().map(|k| k.kind).collect();
        return Err(format!("unknown node kind `{new_kind}`; known kinds: {}", known.join(", ")));
    }
    let kind = n.kind.get_ron();
    let base = text.as_ptr() as usize;
    let start = (kind.as_ptr() as usize).checked_sub(base).filter(|o| *o + kind.len() <= text.len()).ok_or("internal: node text outside the graph")?;
    // The tag is the first string literal of `{"tag": (…)}`.
    let open = kind.find('"').ok_or_else(|| format!("node `{node}`: a node kind is written `{{\"kind_name\": (…)}}`"))?;
    let close = kind[open + 1..].find('"').map(|c| open + 1 + c).ok_or_else(|| format!("node `{node}`: unterminated kind tag"))?;
    Ok(format!("{}{}{}", &text[..start + open + 1], new_kind, &text[start + close..]))
}

fn parse_port_ref(s: &str, names: &HashMap<String, usize>, infos: &[Option<NodeInfo>]) -> Result<PortRef, String> {
    if s == "ground" {
        return Ok(PortRef::Ground);
    }
    let Some((node, port)) = s.rsplit_once('.') else {
        return Err(format!("`{s}` is not a port reference: write `node.port` or `ground`"));
    };
    let Some(&idx) = names.get(node) else {
        let mut known: Vec<&String> = names.keys().collect();
        known.sort();
        return Err(format!("unknown node `{node}` in `{s}`; nodes: {}", known.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")));
    };
    let Some(info) = &infos[idx] else {
        // The node's own problem is already reported; its ports are not checked.
        return Ok(PortRef::Unchecked);
    };
    match info.ports.iter().position(|p| p.name == port) {
        Some(p) => Ok(PortRef::Port { node: idx, port: p }),
        None => Err(format!(
            "node `{node}` ({}) has no port `{port}`; ports: {}",
            info.kind,
            info.ports.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
        )),
    }
}

impl Graph {
    /// Reads and validates a graph file.
    pub fn load(path: &Path, opts: &LoadOptions) -> Result<Graph, LoadError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| LoadError {
            diagnostics: vec![Diagnostic { file: file.clone(), line: 0, col: 0, node: None, field: None, message: format!("cannot read the graph: {e}") }],
        })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Graph::from_str(&file, &text, &base, opts)
    }

    /// Validates a graph given as text (`file` names it in diagnostics).
    pub fn from_str(file: &str, text: &str, base_dir: &Path, opts: &LoadOptions) -> Result<Graph, LoadError> {
        let src = Src { file, text };
        let mut diags: Vec<Diagnostic> = Vec::new();
        let raw: RawGraph = match ron_options().from_str(text) {
            Ok(r) => r,
            Err(e) => {
                let msg = e.code.to_string();
                let field = field_of_ron_error(&msg);
                return Err(LoadError {
                    diagnostics: vec![Diagnostic { file: file.to_string(), line: e.span.start.line, col: e.span.start.col, node: None, field, message: msg }],
                });
            }
        };

        let mut solver = SolverSettings::default();
        if let Some(s) = raw.solver {
            match ron_options().from_str::<SolverSettings>(s.get_ron()) {
                Ok(v) => solver = v,
                Err(e) => diags.push(src.ron_diag(s.get_ron(), &e, Some("solver"))),
            }
        }
        if let Some(v) = opts.sample_rate_hz {
            solver.sample_rate_hz = v;
        }
        if let Some(v) = opts.duration_s {
            solver.duration_s = v;
        }
        let solver_off = raw.solver.map_or(0, |s| src.offset_of(s.get_ron()));
        let solver_field_off = |f: &str| raw.solver.and_then(|s| field_offset(s.get_ron(), f)).map_or(solver_off, |o| solver_off + o);
        if !(solver.sample_rate_hz.is_finite() && solver.sample_rate_hz > 0.0) {
            diags.push(src.diag(solver_field_off("sample_rate_hz"), Some("solver"), Some("sample_rate_hz"), format!("must be > 0, got {}", fmt_value(solver.sample_rate_hz))));
        }
        if !(solver.duration_s.is_finite() && solver.duration_s > 0.0) {
            diags.push(src.diag(solver_field_off("duration_s"), Some("solver"), Some("duration_s"), format!("must be > 0, got {}", fmt_value(solver.duration_s))));
        } else if solver.sample_rate_hz.is_finite() && solver.sample_rate_hz > 0.0 {
            // A run is duration_s · sample_rate_hz steps, rounded: zero steps
            // would write empty outputs, and a count beyond MAX_STEPS cannot
            // be held in memory or counted exactly.
            let steps = (solver.duration_s * solver.sample_rate_hz).round();
            if steps < 1.0 {
                diags.push(src.diag(
                    solver_field_off("duration_s"),
                    Some("solver"),
                    Some("duration_s"),
                    format!("{} s is less than half a time step at {} Hz (0 steps); one step is {} s", fmt_value(solver.duration_s), fmt_value(solver.sample_rate_hz), fmt_value(1.0 / solver.sample_rate_hz)),
                ));
            } else if steps > MAX_STEPS as f64 {
                diags.push(src.diag(
                    solver_field_off("duration_s"),
                    Some("solver"),
                    Some("duration_s"),
                    format!("{} s at {} Hz is {} steps, more than the {MAX_STEPS} one run can hold", fmt_value(solver.duration_s), fmt_value(solver.sample_rate_hz), fmt_value(steps)),
                ));
            }
        }
        if !(solver.newton_rtol.is_finite() && solver.newton_rtol > 0.0 && solver.newton_rtol < 1e-2) {
            diags.push(src.diag(solver_field_off("newton_rtol"), Some("solver"), Some("newton_rtol"), format!("must be between 0 and 1e-2 (exclusive), got {}", solver.newton_rtol)));
        }
        if solver.newton_max_iterations == 0 {
            diags.push(src.diag(solver_field_off("newton_max_iterations"), Some("solver"), Some("newton_max_iterations"), "must be at least 1"));
        }

        let mut constants = PhysicalConstants::default();
        if let Some(c) = raw.constants {
            match ron_options().from_str::<PhysicalConstants>(c.get_ron()) {
                Ok(v) => {
                    constants = v;
                    let off = src.offset_of(c.get_ron());
                    for (f, m) in constants.problems() {
                        let o = field_offset(c.get_ron(), f).map_or(off, |x| off + x);
                        diags.push(src.diag(o, Some("constants"), Some(f), m));
                    }
                }
                Err(e) => diags.push(src.ron_diag(c.get_ron(), &e, Some("constants"))),
            }
        }

        // Names first, so connections and --set can refer to them.
        let mut names: HashMap<String, usize> = HashMap::new();
        for (i, n) in raw.nodes.iter().enumerate() {
            let off = src.offset_of(n.kind.get_ron());
            if n.name.is_empty() || n.name == "ground" || n.name.contains('.') || n.name.contains(char::is_whitespace) {
                diags.push(src.diag(off, Some(&n.name), None, "node names must be non-empty, without dots or spaces, and not `ground`"));
            }
            if names.insert(n.name.clone(), i).is_some() {
                diags.push(src.diag(off, Some(&n.name), None, "a node with this name is defined more than once"));
            }
        }

        // Apply --set edits to the node texts.
        let mut texts: Vec<String> = raw.nodes.iter().map(|n| n.kind.get_ron().to_string()).collect();
        let known_tag = |t: &str| -> Option<String> {
            ron_options().from_str::<BTreeMap<String, &RawValue>>(t).ok().and_then(|m| m.into_keys().next())
        };
        for (path, value) in &opts.sets {
            let Some((node, field)) = path.split_once('.') else {
                diags.push(Diagnostic { file: format!("--set {path}={value}"), line: 0, col: 0, node: None, field: None, message: format!("`{path}` is not NODE.FIELD") });
                continue;
            };
            let Some(&idx) = names.get(node) else {
                let mut known: Vec<&String> = names.keys().collect();
                known.sort();
                diags.push(Diagnostic { file: format!("--set {path}={value}"), line: 0, col: 0, node: Some(node.into()), field: Some(field.into()), message: format!("no node `{node}`; nodes: {}", known.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")) });
                continue;
            };
            let Some(info) = known_tag(&texts[idx]).and_then(|t| params::lookup(&t)) else {
                diags.push(Diagnostic { file: format!("--set {path}={value}"), line: 0, col: 0, node: Some(node.into()), field: Some(field.into()), message: "the node's kind did not load".into() });
                continue;
            };
            if !info.params.iter().any(|p| p.name == field) {
                diags.push(Diagnostic {
                    file: format!("--set {path}={value}"), line: 0, col: 0, node: Some(node.into()), field: Some(field.into()),
                    message: format!("`{}` ({}) has no field `{field}`; valid fields: {}", node, info.kind, info.params.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")),
                });
                continue;
            }
            let replaces: &[&str] = info.set_replaces.iter().find(|(f, _)| *f == field).map_or(&[], |(_, r)| r);
            match set_field(&texts[idx], field, value, replaces) {
                Ok(t) => texts[idx] = t,
                Err(m) => diags.push(Diagnostic { file: format!("--set {path}={value}"), line: 0, col: 0, node: Some(node.into()), field: Some(field.into()), message: m }),
            }
        }

        // Node specs: kind lookup, typed parse, then build-time validation.
        let mut specs: Vec<Option<(Box<dyn NodeSpec>, NodeInfo)>> = Vec::new();
        for (i, n) in raw.nodes.iter().enumerate() {
            let orig = n.kind.get_ron();
            let edited = texts[i] != orig;
            let off = src.offset_of(orig);
            let tag = known_tag(&texts[i]);
            let Some(tag) = tag else {
                diags.push(src.diag(off, Some(&n.name), None, "a node kind is written `{\"kind_name\": (field: value, …)}`"));
                specs.push(None);
                continue;
            };
            let Some(info) = params::lookup(&tag) else {
                let known: Vec<&str> = params::registered().iter().map(|k| k.kind).collect();
                diags.push(src.diag(off, Some(&n.name), None, format!("unknown node kind `{tag}`; known kinds: {}", known.join(", "))));
                specs.push(None);
                continue;
            };
            let spec: Box<dyn NodeSpec> = match ron_options().from_str(&texts[i]) {
                Ok(s) => s,
                Err(e) => {
                    if edited {
                        // The position is in the edited text, which the file
                        // does not hold: name the field it falls in instead.
                        let msg = e.code.to_string();
                        let at = offset_in(&texts[i], e.span.start.line, e.span.start.col);
                        let field = field_of_ron_error(&msg).or_else(|| field_at(&texts[i], at));
                        let sets: Vec<String> = opts.sets.iter().filter(|(p, _)| p.split('.').next() == Some(n.name.as_str())).map(|(p, v)| format!("{p}={v}")).collect();
                        diags.push(src.diag(off, Some(&n.name), field.as_deref(), format!("{msg} (after --set {})", sets.join(" --set "))));
                    } else {
                        diags.push(src.ron_diag(orig, &e, Some(&n.name)));
                    }
                    specs.push(None);
                    continue;
                }
            };
            specs.push(Some((spec, info)));
        }
        // Connections: junctions of ports.
        let infos: Vec<Option<NodeInfo>> = specs.iter().map(|s| s.as_ref().map(|(_, i)| i.clone())).collect();
        let mut port_use: HashMap<PortRef, usize> = HashMap::new();
        let mut junctions: Vec<Vec<PortRef>> = Vec::new();
        for conn in &raw.connections {
            let off = conn.first().map_or(0, |r| src.offset_of(r.get_ron()));
            if conn.len() < 2 {
                diags.push(src.diag(off, None, None, "a connection joins at least two ports"));
                continue;
            }
            let mut junction = Vec::new();
            for r in conn {
                let roff = src.offset_of(r.get_ron());
                let s: String = match ron_options().from_str(r.get_ron()) {
                    Ok(s) => s,
                    Err(_) => {
                        diags.push(src.diag(roff, None, None, "a port reference is a string, \"node.port\""));
                        continue;
                    }
                };
                match parse_port_ref(&s, &names, &infos) {
                    Ok(PortRef::Unchecked) => {}
                    Ok(p) => {
                        if p != PortRef::Ground {
                            if let Some(prev) = port_use.insert(p.clone(), junctions.len()) {
                                let node = s.rsplit_once('.').map(|x| x.0);
                                let again = if prev == junctions.len() { "twice in the same connection" } else { "in two connections; list all its partners in one connection" };
                                diags.push(src.diag(roff, node, None, format!("port `{s}` is connected {again}")));
                            }
                        }
                        junction.push(p);
                    }
                    Err(m) => diags.push(src.diag(roff, s.split('.').next(), None, m)),
                }
            }
            junctions.push(junction);
        }
        // Areas offered across each junction (tube ends), then build once to validate values.
        let mut adjacent: Vec<Vec<Option<f64>>> = specs.iter().map(|s| s.as_ref().map_or(Vec::new(), |(_, i)| vec![None; i.ports.len()])).collect();
        for junction in &junctions {
            for p in junction {
                let PortRef::Port { node, port } = p else { continue };
                for q in junction {
                    let PortRef::Port { node: qn, port: qp } = q else { continue };
                    if qn == node {
                        continue;
                    }
                    if let Some((spec, _)) = &specs[*qn] {
                        let ctx = BuildCtx { constants: &constants, base_dir, sample_rate_hz: solver.sample_rate_hz, node_name: &raw.nodes[*qn].name, adjacent_area_cm2: &[] };
                        if let Some(a) = spec.port_area_cm2(&ctx, *qp) {
                            if adjacent[*node][*port].is_none() {
                                adjacent[*node][*port] = Some(a);
                            }
                        }
                    }
                }
            }
        }
        let mut build_problems: Vec<Vec<crate::spec::FieldProblem>> = vec![Vec::new(); specs.len()];
        for (i, s) in specs.iter().enumerate() {
            let Some((spec, _)) = s else { continue };
            let ctx = BuildCtx { constants: &constants, base_dir, sample_rate_hz: solver.sample_rate_hz, node_name: &raw.nodes[i].name, adjacent_area_cm2: &adjacent[i] };
            if let Err(problems) = spec.build(&ctx) {
                build_problems[i] = problems;
            }
        }
        // A tube that failed offers no end area, so a neighbour that takes its
        // area from it (a radiation load, a glottis) fails too, with a message
        // that no tube is connected. Such a node is built again with a
        // stand-in area at those ports; if that succeeds, its problems were
        // only the consequence, and the tube's own are the ones to fix.
        let failed: Vec<bool> = build_problems.iter().map(|p| !p.is_empty()).collect();
        for i in 0..specs.len() {
            let Some((spec, _)) = &specs[i] else { continue };
            if !failed[i] {
                continue;
            }
            let mut stand_in = adjacent[i].clone();
            for junction in &junctions {
                let next_to_failed = junction.iter().any(|q| matches!(q, PortRef::Port { node, .. } if *node != i && failed[*node]));
                for p in junction {
                    if let PortRef::Port { node, port } = p {
                        if *node == i && next_to_failed && stand_in[*port].is_none() {
                            stand_in[*port] = Some(1.0);
                        }
                    }
                }
            }
            let ctx = BuildCtx { constants: &constants, base_dir, sample_rate_hz: solver.sample_rate_hz, node_name: &raw.nodes[i].name, adjacent_area_cm2: &stand_in };
            if stand_in != adjacent[i] && spec.build(&ctx).is_ok() {
                build_problems[i].clear();
            }
        }
        for (i, problems) in build_problems.into_iter().enumerate() {
            let n = &raw.nodes[i];
            let off = src.offset_of(n.kind.get_ron());
            for p in problems {
                let o = p.field.as_deref().and_then(|f| field_offset(n.kind.get_ron(), f)).map_or(off, |x| off + x);
                diags.push(src.diag(o, Some(&n.name), p.field.as_deref(), p.message));
            }
        }
        // Dangling ports.
        for (i, info) in infos.iter().enumerate() {
            let Some(info) = info else { continue };
            for (p, port) in info.ports.iter().enumerate() {
                if !port_use.contains_key(&PortRef::Port { node: i, port: p }) {
                    let off = src.offset_of(raw.nodes[i].kind.get_ron());
                    diags.push(src.diag(off, Some(&raw.nodes[i].name), None, format!("port `{}.{}` is not connected", raw.nodes[i].name, port.name)));
                }
            }
        }
        // Path to the pressure reference (petgraph): vertices are junctions plus ground.
        if diags.is_empty() {
            let mut g: UnGraph<(), ()> = UnGraph::new_undirected();
            let ground = g.add_node(());
            let jv: Vec<NodeIndex> = junctions.iter().map(|_| g.add_node(())).collect();
            for (j, junction) in junctions.iter().enumerate() {
                if junction.contains(&PortRef::Ground) {
                    g.add_edge(jv[j], ground, ());
                }
            }
            for (i, info) in infos.iter().enumerate() {
                let info = info.as_ref().expect("checked above");
                let port_j: Vec<NodeIndex> = (0..info.ports.len()).map(|p| jv[port_use[&PortRef::Port { node: i, port: p }]]).collect();
                if info.ports_conduct {
                    for w in port_j.windows(2) {
                        g.add_edge(w[0], w[1], ());
                    }
                }
                for (p, port) in info.ports.iter().enumerate() {
                    if port.grounded {
                        g.add_edge(port_j[p], ground, ());
                    }
                }
                if info.ports.len() >= 2 && info.ports_conduct && port_j.windows(2).any(|w| w[0] == w[1]) {
                    let off = src.offset_of(raw.nodes[i].kind.get_ron());
                    diags.push(src.diag(off, Some(&raw.nodes[i].name), None, "two ports of this node are connected to each other (short circuit)"));
                }
            }
            let mut reach = petgraph::visit::Dfs::new(&g, ground);
            let mut reached = vec![false; g.node_count()];
            while let Some(v) = reach.next(&g) {
                reached[v.index()] = true;
            }
            for (j, junction) in junctions.iter().enumerate() {
                if !reached[jv[j].index()] {
                    let names_here: Vec<String> = junction
                        .iter()
                        .filter_map(|p| match p {
                            PortRef::Port { node, port } => Some(format!("{}.{}", raw.nodes[*node].name, infos[*node].as_ref().unwrap().ports[*port].name)),
                            _ => None,
                        })
                        .collect();
                    let first_node = match &junction[0] {
                        PortRef::Port { node, .. } => *node,
                        _ => 0,
                    };
                    let off = raw.connections.get(j).and_then(|c| c.first()).map_or(0, |r| src.offset_of(r.get_ron()));
                    diags.push(src.diag(off, Some(&raw.nodes[first_node].name), None, format!(
                        "the junction of {} has no path to the pressure reference (ground); flow sources and closed ends do not conduct",
                        names_here.join(", ")
                    )));
                }
            }
        }

        // Probes.
        let mut probes = Vec::new();
        let mut probe_names: HashMap<String, ()> = HashMap::new();
        for r in &raw.probes {
            let off = src.offset_of(r.get_ron());
            let p: ProbeSpec = match ron_options().from_str(r.get_ron()) {
                Ok(p) => p,
                Err(e) => {
                    diags.push(src.ron_diag(r.get_ron(), &e, None));
                    continue;
                }
            };
            if probe_names.insert(p.name.clone(), ()).is_some() {
                diags.push(src.diag(off, Some(&p.node), Some("name"), format!("probe name `{}` is used twice", p.name)));
            }
            match names.get(&p.node) {
                None => diags.push(src.diag(off, Some(&p.node), Some("node"), format!("probe `{}` targets unknown node `{}`", p.name, p.node))),
                Some(&idx) => {
                    if let Some((spec, _)) = &specs[idx] {
                        let ctx = BuildCtx { constants: &constants, base_dir, sample_rate_hz: solver.sample_rate_hz, node_name: &p.node, adjacent_area_cm2: &adjacent[idx] };
                        if let Ok(el) = spec.build(&ctx) {
                            let outs = el.outputs();
                            if !outs.iter().any(|o| o.name == p.output) {
                                diags.push(src.diag(off, Some(&p.node), Some("output"), format!(
                                    "node `{}` has no output `{}`; outputs: {}",
                                    p.node, p.output, outs.iter().map(|o| o.name).collect::<Vec<_>>().join(", ")
                                )));
                            }
                        }
                    }
                }
            }
            probes.push(p);
        }

        if !diags.is_empty() {
            diags.sort_by_key(|d| (d.file != file, d.line, d.col));
            return Err(LoadError { diagnostics: diags });
        }
        let nodes = raw
            .nodes
            .iter()
            .zip(specs)
            .zip(texts)
            .zip(adjacent)
            .map(|(((n, s), ron), adjacent_area_cm2)| {
                let (spec, info) = s.expect("no diagnostics means every spec loaded");
                GraphNode { name: n.name.clone(), spec, info, ron, adjacent_area_cm2 }
            })
            .collect();
        Ok(Graph { file: file.to_string(), base_dir: base_dir.to_path_buf(), solver, constants, nodes, junctions, probes })
    }

    pub fn node_index(&self, name: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n.name == name)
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
