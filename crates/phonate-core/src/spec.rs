//! The serializable side of a node: a [`NodeSpec`] validates itself and builds
//! an [`Element`].

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::constants::PhysicalConstants;
use crate::element::Element;
use crate::graph::FileCache;
use crate::params::NodeInfo;

/// What a spec may read while building. Made only by [`BuildCtx::new`] (the
/// private fields keep struct literals out), so a new field is one edit.
pub struct BuildCtx<'a> {
    pub constants: &'a PhysicalConstants,
    /// Directory of the graph file; relative paths in specs resolve against it.
    pub base_dir: &'a Path,
    pub sample_rate_hz: f64,
    pub node_name: &'a str,
    /// For each port, the cross-sectional area (cm²) offered by the tubes on
    /// the other side of its junction, summed, if any (radiation loads and glottis models
    /// read the lip and tract-inlet areas from here).
    pub adjacent_area_cm2: &'a [Option<f64>],
    /// The load's cache, so each file is read once per load; None reads directly.
    files: Option<&'a FileCache>,
    /// Fields given on the command line (`--set`) and the directory their
    /// relative paths resolve against.
    command_line: Option<(&'a Path, &'a [String])>,
    /// Fields of this node that follow a contour in the load.
    contour_fields: &'a [String],
    /// For each port, whether anything else at its junction conducts flow
    /// (ground, a grounded port, or a port of a conducting node); None when
    /// the build was not given the junctions.
    junction_conducts: Option<&'a [bool]>,
}

impl<'a> BuildCtx<'a> {
    pub fn new(constants: &'a PhysicalConstants, base_dir: &'a Path, sample_rate_hz: f64, node_name: &'a str, adjacent_area_cm2: &'a [Option<f64>]) -> Self {
        BuildCtx { constants, base_dir, sample_rate_hz, node_name, adjacent_area_cm2, files: None, command_line: None, contour_fields: &[], junction_conducts: None }
    }
    /// Reads files through `files` (one read per file per load).
    pub fn with_files(self, files: &'a FileCache) -> Self {
        BuildCtx { files: Some(files), ..self }
    }
    /// `fields` were given on the command line: their relative paths resolve against `dir`.
    pub fn with_command_line_fields(self, dir: &'a Path, fields: &'a [String]) -> Self {
        BuildCtx { command_line: Some((dir, fields)), ..self }
    }
    /// `fields` of this node follow contours in the load.
    pub fn with_contour_fields(self, fields: &'a [String]) -> Self {
        BuildCtx { contour_fields: fields, ..self }
    }
    /// Whether top-level field `field` follows a contour in the load. A node
    /// whose structure would otherwise depend on the field's value (a wall
    /// without stiffness has no displacement unknown) builds the structure
    /// any value needs, so the pattern never depends on a value.
    pub fn follows_contour(&self, field: &str) -> bool {
        self.contour_fields.iter().any(|f| f == field)
    }
    /// Per port, whether anything else at its junction conducts ([`Self::port_junction_conducts`]).
    pub fn with_junction_conducts(self, flags: &'a [bool]) -> Self {
        BuildCtx { junction_conducts: Some(flags), ..self }
    }
    /// Whether anything other than this port at the junction of `port`
    /// conducts flow: false when only closed ends or flow sources share it,
    /// None when unknown (a build outside a graph load).
    pub fn port_junction_conducts(&self, port: usize) -> Option<bool> {
        self.junction_conducts.and_then(|f| f.get(port).copied())
    }
    /// The path that `path`, written in top-level field `field` of this node,
    /// names: relative paths resolve against the graph file's directory, or
    /// against the working directory when the field came from `--set`.
    pub fn resolve(&self, field: &str, path: &str) -> PathBuf {
        let base = match self.command_line {
            Some((dir, fields)) if fields.iter().any(|f| f == field) => dir,
            _ => self.base_dir,
        };
        crate::graph::paths::resolve(base, path)
    }
    /// The text of a file (resolve it first), read once per load; the error names the path.
    pub fn read_text(&self, path: &Path) -> Result<Arc<str>, String> {
        match self.files {
            Some(files) => files.read_text(path),
            None => crate::graph::paths::read_file(path),
        }
    }
    /// The bytes of a file (a WAV), read once per load like [`Self::read_text`].
    pub fn read_bytes(&self, path: &Path) -> Result<Arc<[u8]>, String> {
        match self.files {
            Some(files) => files.read_bytes(path),
            None => crate::graph::read_input_bytes(path).map(Arc::from),
        }
    }
}

/// A problem with one field (or the node as a whole when `field` is None).
#[derive(Clone, Debug, PartialEq)]
pub struct FieldProblem {
    pub field: Option<String>,
    pub message: String,
}

impl FieldProblem {
    pub fn field(field: &str, message: impl Into<String>) -> Self {
        FieldProblem { field: Some(field.to_string()), message: message.into() }
    }
    pub fn node(message: impl Into<String>) -> Self {
        FieldProblem { field: None, message: message.into() }
    }
}

/// Collects every problem of a spec, so a user sees them all at once.
#[derive(Default, Debug)]
pub struct Checks {
    pub problems: Vec<FieldProblem>,
}

impl Checks {
    pub fn finite(&mut self, field: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.problems.push(FieldProblem::field(field, format!("must be finite, got {v}")));
            return false;
        }
        true
    }
    /// v > 0 (areas, lengths, masses, sample rates).
    pub fn positive(&mut self, field: &str, v: f64) {
        if self.finite(field, v) && v <= 0.0 {
            self.problems.push(FieldProblem::field(field, format!("must be > 0, got {v}")));
        }
    }
    /// v ≥ 0 (resistances, loss factors).
    pub fn non_negative(&mut self, field: &str, v: f64) {
        if self.finite(field, v) && v < 0.0 {
            self.problems.push(FieldProblem::field(field, format!("must be >= 0, got {v}")));
        }
    }
    pub fn range(&mut self, field: &str, v: f64, lo: f64, hi: f64) {
        if self.finite(field, v) && !(lo..=hi).contains(&v) {
            self.problems.push(FieldProblem::field(field, format!("must be between {lo} and {hi}, got {v}")));
        }
    }
    /// Every element of `values` > 0 (areas per section).
    pub fn each_positive(&mut self, field: &str, values: &[f64]) {
        for (i, &v) in values.iter().enumerate() {
            if !(v.is_finite() && v > 0.0) {
                self.problems.push(FieldProblem::field(field, format!("element {i}: must be > 0, got {v}")));
            }
        }
    }
    pub fn push(&mut self, field: &str, message: impl Into<String>) {
        self.problems.push(FieldProblem::field(field, message));
    }
    pub fn into_result(self) -> Result<(), Vec<FieldProblem>> {
        if self.problems.is_empty() {
            Ok(())
        } else {
            Err(self.problems)
        }
    }
}

/// The numbers of a field that a `typical` range applies to: a number, each
/// element of a list, an `Option`'s value when set.
pub trait TypicalValues {
    fn each_value(&self, f: &mut dyn FnMut(usize, f64));
}

impl TypicalValues for f64 {
    fn each_value(&self, f: &mut dyn FnMut(usize, f64)) {
        f(0, *self)
    }
}

impl TypicalValues for Vec<f64> {
    fn each_value(&self, f: &mut dyn FnMut(usize, f64)) {
        for (i, &v) in self.iter().enumerate() {
            f(i, v)
        }
    }
}

impl<T: TypicalValues> TypicalValues for Option<T> {
    fn each_value(&self, f: &mut dyn FnMut(usize, f64)) {
        if let Some(v) = self {
            v.each_value(f)
        }
    }
}

/// A warning for `field` when any of its numbers lies outside the typical
/// `lo`..=`hi` (`unit` for the message). A list names how many and the
/// first; non-finite values are the range check's to refuse, not this one's.
pub fn typical_check(warnings: &mut Vec<FieldProblem>, field: &str, value: &dyn TypicalValues, lo: f64, hi: f64, unit: &str) {
    let (mut outside, mut first, mut count, mut list) = (0usize, None, 0usize, false);
    value.each_value(&mut |i, v| {
        count += 1;
        list |= i > 0;
        if v.is_finite() && !(lo..=hi).contains(&v) {
            outside += 1;
            first.get_or_insert((i, v));
        }
    });
    let Some((i, v)) = first else { return };
    let unit = if unit == "-" { String::new() } else { format!(" {unit}") };
    let (v, lo_t, hi_t) = (crate::error::fmt_value(v), crate::error::fmt_value(lo), crate::error::fmt_value(hi));
    let message = if list || count > 1 {
        let verb = if outside == 1 { "is" } else { "are" };
        format!("{outside} of {count} values {verb} outside the typical range {lo_t} to {hi_t}{unit} (the first: element {i}, {v}{unit}); accepted, but check the units")
    } else {
        format!("{v}{unit} is outside the typical range {lo_t} to {hi_t}{unit}; accepted, but check the units")
    };
    warnings.push(FieldProblem::field(field, message));
}

/// A node kind as written in a `.ron` graph.
///
/// Implementations use `#[typetag::serde(name = "stable_tag")]`,
/// `#[serde(deny_unknown_fields)]` and a unit in every field name; the
/// `#[phonate_core::node]` attribute writes all of that from one declaration
/// and leaves [`BuildElement`] to the node. The trait has no generics or
/// associated items so a compiled node set stays possible.
#[typetag::serde]
pub trait NodeSpec: Send + Sync + std::fmt::Debug {
    /// The static parameter table (same as the registered [`crate::NodeKind`]).
    fn info(&self) -> NodeInfo;
    /// Validates every field and builds the runtime element, or lists every problem.
    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Element>, Vec<FieldProblem>>;
    /// The cross-sectional area this node offers at `port`, cm² (tubes only).
    fn port_area_cm2(&self, _ctx: &BuildCtx, _port: usize) -> Option<f64> {
        None
    }
    /// The problems of the declared field ranges alone, without building
    /// (a contour's points are checked this way, one spec per point).
    fn declared_problems(&self) -> Vec<FieldProblem> {
        Vec::new()
    }
    /// Fields whose values lie outside the physiological range the kind
    /// declares (`typical`): warnings, never refusals.
    fn typical_warnings(&self) -> Vec<FieldProblem> {
        Vec::new()
    }
}

/// The hand-written half of a kind declared with `#[phonate_core::node]`: the
/// generated [`NodeSpec`] impl calls it.
pub trait BuildElement {
    /// Builds the runtime element. `checks` already holds the problems of the
    /// declared ranges; add the hand-written checks, then `checks.into_result()?`
    /// before using any value, so every problem is reported at once.
    fn build_element(&self, ctx: &BuildCtx, checks: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>>;
    /// The cross-sectional area this node offers at `port`, cm² (tubes only).
    fn offered_area_cm2(&self, _ctx: &BuildCtx, _port: usize) -> Option<f64> {
        None
    }
}
