//! Phase 1, parse: RON text → the raw graph, whose parts borrow the text
//! (`RawValue`), so every later problem can be located by its span; and the
//! table of node names that connections, `--set` and probes refer to.

use std::collections::{BTreeMap, HashMap};

use ron::value::RawValue;
use serde::Deserialize;

use super::diagnostics::{field_of_ron_error, ron_options, Src};
use crate::error::{Diagnostic, LoadError};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGraph<'a> {
    #[serde(default)]
    pub solver: Option<&'a RawValue>,
    #[serde(default)]
    pub constants: Option<&'a RawValue>,
    #[serde(borrow)]
    pub nodes: Vec<RawNode<'a>>,
    #[serde(borrow, default)]
    pub connections: Vec<Vec<&'a RawValue>>,
    #[serde(borrow, default)]
    pub probes: Vec<&'a RawValue>,
    #[serde(borrow, default)]
    pub controls: Vec<&'a RawValue>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawNode<'a> {
    pub name: String,
    #[serde(borrow)]
    pub kind: &'a RawValue,
}

/// The raw graph, or the one syntax error that stops parsing.
pub(crate) fn parse<'a>(src: &Src<'a>) -> Result<RawGraph<'a>, LoadError> {
    ron_options().from_str(src.text).map_err(|e| {
        let message = e.code.to_string();
        let field = field_of_ron_error(&message);
        let message = super::suggest::user_words(&message) + &super::suggest::ron_hint(&message);
        LoadError { diagnostics: vec![Diagnostic { file: src.file.to_string(), line: e.span.start.line, col: e.span.start.col, node: None, field, message }] }
    })
}

/// Node name → index, reporting names that are malformed or defined twice.
pub(crate) fn names(src: &Src, nodes: &[RawNode], diags: &mut Vec<Diagnostic>) -> HashMap<String, usize> {
    let mut names: HashMap<String, usize> = HashMap::new();
    for (i, n) in nodes.iter().enumerate() {
        let off = src.offset_of(n.kind.get_ron());
        if let Some(why) = identifier_problem(&n.name) {
            diags.push(src.diag(off, Some(&n.name), Some("name"), format!("node name `{}` {why}", n.name.escape_debug())));
        } else if n.name == "ground" {
            diags.push(src.diag(off, Some(&n.name), Some("name"), "`ground` is the reference, not a node name"));
        }
        if names.insert(n.name.clone(), i).is_some() {
            diags.push(src.diag(off, Some(&n.name), None, "a node with this name is defined more than once"));
        }
    }
    names
}

/// The longest node or probe name: a probe's name plus `.wav` stays a short file name.
pub(crate) const MAX_NAME_CHARS: usize = 64;

/// Why `name` is not an identifier (ASCII letters, digits, `_`, `-`), if it is
/// not. Probe names become file names (`NAME.wav`) and CSV headers, so a
/// slash, a dot, a comma or a newline must never reach them.
pub(crate) fn identifier_problem(name: &str) -> Option<String> {
    if name.is_empty() {
        return Some("is empty; names are letters, digits, `_` and `-`".into());
    }
    let bad: String = name.chars().filter(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-')).collect();
    if !bad.is_empty() {
        return Some(format!("has characters other than letters, digits, `_` and `-` ({})", bad.escape_debug()));
    }
    if name.chars().count() > MAX_NAME_CHARS {
        return Some(format!("is longer than {MAX_NAME_CHARS} characters"));
    }
    None
}

/// The kind tag of a node's text `{"tag": (…)}`, if it has that shape.
pub(crate) fn kind_tag(text: &str) -> Option<String> {
    ron_options().from_str::<BTreeMap<String, &RawValue>>(text).ok().and_then(|m| m.into_keys().next())
}

/// The known node names, sorted, for messages that list them.
pub(crate) fn sorted_names(names: &HashMap<String, usize>) -> String {
    let mut known: Vec<&str> = names.keys().map(String::as_str).collect();
    known.sort_unstable();
    known.join(", ")
}
