//! Phase 2, set: `--set NODE.FIELD=RON_VALUE` assignments edit the node's RON
//! text, and each node remembers which of its fields came from the command
//! line (their relative paths resolve against the working directory, see
//! `paths.rs`). [`target`] is the one reading of a `NODE.FIELD` path.
//! Values pass through as RON: what a value means (a path with a
//! `#column`, a number) is the node kind's business, as in the file. A value
//! as a shell delivers it (`areas_file=data/a.csv#ii`, the quotes eaten) is
//! read as a string when it is not RON the field accepts, and a value the
//! field does not accept is reported at its `--set` argument.

use std::collections::HashMap;

use super::diagnostics::{ron_options, set_diag};
use super::parse::{kind_tag, sorted_names, RawGraph, RawNode};
use super::ron_text::{body_open, struct_fields};
use super::suggest::hint;
use crate::error::Diagnostic;
use crate::params;
use crate::spec::NodeSpec;

/// A node's RON text after the assignments, and the fields they set.
pub(crate) struct NodeText {
    pub text: String,
    pub set_fields: Vec<String>,
}

/// Applies every assignment in order; a bad one is reported under its own
/// `--set` label and leaves the text as it was.
pub(crate) fn apply_sets(nodes: &[RawNode], names: &HashMap<String, usize>, sets: &[(String, String)], diags: &mut Vec<Diagnostic>) -> Vec<NodeText> {
    let mut texts: Vec<NodeText> = nodes.iter().map(|n| NodeText { text: n.kind.get_ron().to_string(), set_fields: Vec::new() }).collect();
    for (path, value) in sets {
        let (idx, info, field) = match target(path, names, &texts) {
            Ok(t) => t,
            Err((node, field, message)) => {
                diags.push(set_diag(path, value, node, field, message));
                continue;
            }
        };
        let replaces: &[&str] = info.set_replaces.iter().find(|(f, _)| *f == field).map_or(&[], |(_, r)| r);
        match assign(&texts[idx].text, &info, field, value, replaces) {
            Ok(t) => {
                let n = &mut texts[idx];
                n.text = t;
                if !n.set_fields.iter().any(|f| f == field) {
                    n.set_fields.push(field.to_string());
                }
            }
            Err(m) => diags.push(set_diag(path, value, Some(&nodes[idx].name), Some(field), m)),
        }
    }
    texts
}

/// A failed `NODE.FIELD` lookup: the node and field it names, if any, and why.
type TargetError<'p> = (Option<&'p str>, Option<&'p str>, String);

/// The node (index, kind table) and field that `NODE.FIELD` names, or why
/// there is none (no dot, no such node, no such field: the valid ones listed).
pub(crate) fn target<'p>(path: &'p str, names: &HashMap<String, usize>, texts: &[NodeText]) -> Result<(usize, params::NodeInfo, &'p str), TargetError<'p>> {
    let Some((node, field)) = path.split_once('.') else {
        return Err((None, None, format!("`{path}` is not NODE.FIELD")));
    };
    let fail = |message: String| Err((Some(node), Some(field), message));
    let Some(&idx) = names.get(node) else {
        return fail(format!("no node `{node}`; nodes: {}{}", sorted_names(names), hint(node, names.keys().map(String::as_str))));
    };
    let Some(info) = kind_tag(&texts[idx].text).and_then(|t| params::lookup(&t)) else {
        return fail("the node's kind did not load".into());
    };
    if !info.params.iter().any(|p| p.name == field) {
        return fail(format!("`{}` ({}) has no field `{field}`; valid fields: {}{}", node, info.kind, info.params.iter().map(|p| p.name).collect::<Vec<_>>().join(", "), hint(field, info.params.iter().map(|p| p.name))));
    }
    Ok((idx, info, field))
}

/// Whether the node text parses into its spec.
fn parses(text: &str) -> bool {
    ron_options().from_str::<Box<dyn NodeSpec>>(text).is_ok()
}

/// `A:B` or `A:B:C` of numbers: a `sweep` range, not one value.
fn is_range(value: &str) -> bool {
    let parts: Vec<&str> = value.split(':').collect();
    (2..=3).contains(&parts.len()) && parts.iter().all(|p| p.trim().parse::<f64>().is_ok())
}

/// [`set_field`] for one `--set`, checked against the node's kind: a value the
/// field does not accept as RON but would as a string (no RON brackets, commas
/// or quotes in it) is quoted; otherwise the error says what was expected.
fn assign(text: &str, info: &params::NodeInfo, field: &str, value: &str, replaces: &[&str]) -> Result<String, String> {
    if is_range(value) {
        return Err(format!(
            "`{value}` is a range; ranges belong to `phonate sweep` (`phonate sweep GRAPH --set NODE.FIELD=START:STOP:STEP`), `--set` outside a sweep takes one value"
        ));
    }
    let edited = set_field(text, field, value, replaces)?;
    // A node already broken in the file is reported there, not here.
    if parses(&edited) || !parses(text) {
        return Ok(edited);
    }
    let bare = !value.trim().is_empty() && !value.contains(['"', '\'', '(', ')', '[', ']', '{', '}', ',']);
    if bare {
        let quoted = set_field(text, field, &format!("{value:?}"), replaces)?;
        if parses(&quoted) {
            return Ok(quoted);
        }
    }
    let why = ron_options().from_str::<Box<dyn NodeSpec>>(&edited).err().map(|e| e.code.to_string()).unwrap_or_default();
    let expected = match info.params.iter().find(|p| p.name == field) {
        Some(p) => {
            let mut parts: Vec<String> = Vec::new();
            if !p.unit.is_empty() && p.unit != "-" {
                parts.push(format!("in {}", p.unit));
            }
            if !p.range.is_empty() {
                parts.push(p.range.to_string());
            }
            if p.default != "required" {
                parts.push(format!("e.g. the default `{}`", p.default));
            }
            format!("expected {}: {}", parts.join(", "), p.doc).replace("expected : ", "expected: ")
        }
        None => "expected a RON value".to_string(),
    };
    Err(format!("`{value}` is not a valid `{field}` for `{}` ({why}); {expected}", info.kind))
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
/// through [`super::Graph::from_str`], so fields the new kind does not accept are
/// reported there. Errors name the unknown node or kind and list the valid ones.
pub fn swap_node_kind(text: &str, node: &str, new_kind: &str) -> Result<String, String> {
    let raw: RawGraph = ron_options().from_str(text).map_err(|e| format!("the graph does not parse: {}", e.code))?;
    let Some(n) = raw.nodes.iter().find(|n| n.name == node) else {
        let known: Vec<&str> = raw.nodes.iter().map(|n| n.name.as_str()).collect();
        return Err(format!("no node `{node}`; nodes: {}{}", known.join(", "), hint(node, known.iter().copied())));
    };
    if params::lookup(new_kind).is_none() {
        let known: Vec<&str> = params::registered().iter().map(|k| k.kind).collect();
        return Err(format!("unknown node kind `{new_kind}`; known kinds: {}{}. {}", known.join(", "), hint(new_kind, known.iter().copied()), super::validate::CUSTOM_KIND_HINT));
    }
    let kind = n.kind.get_ron();
    let base = text.as_ptr() as usize;
    let start = (kind.as_ptr() as usize).checked_sub(base).filter(|o| *o + kind.len() <= text.len()).ok_or("internal: node text outside the graph")?;
    // The tag is the first string literal of `{"tag": (…)}`.
    let open = kind.find('"').ok_or_else(|| format!("node `{node}`: a node kind is written `{{\"kind_name\": (…)}}`"))?;
    let close = kind[open + 1..].find('"').map(|c| open + 1 + c).ok_or_else(|| format!("node `{node}`: unterminated kind tag"))?;
    Ok(format!("{}{}{}", &text[..start + open + 1], new_kind, &text[start + close..]))
}
