//! Parameter tables and the registry of node kinds.
//!
//! Every node kind submits a [`NodeKind`] with `inventory::submit!`; the table
//! feeds validation messages, `phonate nodes` and `docs/nodes.md`.

/// One field of a node spec.
#[derive(Clone, Debug)]
pub struct ParamInfo {
    pub name: &'static str,
    pub unit: &'static str,
    /// Allowed range, as text (e.g. `> 0`, `0 to 1`).
    pub range: &'static str,
    /// Default as RON text, or `required`.
    pub default: &'static str,
    pub doc: &'static str,
    /// Whether the field may follow a time contour (`controls:` in a graph).
    pub varies: bool,
    /// The physiological range (lo, hi) the kind declares: a value outside
    /// it is accepted with a warning, never refused (`typical = between(lo, hi)`).
    pub typical: Option<(f64, f64)>,
}

/// One port of a node kind.
#[derive(Clone, Debug)]
pub struct PortInfo {
    pub name: &'static str,
    pub doc: &'static str,
    /// Whether the element conducts from this port to the pressure reference.
    pub grounded: bool,
}

/// The static description of a node kind.
#[derive(Clone, Debug)]
pub struct NodeInfo {
    /// The stable typetag name used in `.ron` files.
    pub kind: &'static str,
    pub summary: &'static str,
    pub citation: &'static str,
    pub ports: &'static [PortInfo],
    /// Whether the ports conduct among themselves (false for an ideal flow source).
    pub ports_conduct: bool,
    pub params: &'static [ParamInfo],
    /// A complete RON example of the kind, `{"kind": (...)}`.
    pub example: &'static str,
    /// Fields that `--set FIELD` clears (setting `areas_file` replaces `areas_cm2`).
    pub set_replaces: &'static [(&'static str, &'static [&'static str])],
}

/// A registered node kind.
pub struct NodeKind {
    pub info: fn() -> NodeInfo,
}

inventory::collect!(NodeKind);

/// Every registered node kind, sorted by tag.
pub fn registered() -> Vec<NodeInfo> {
    let mut v: Vec<NodeInfo> = inventory::iter::<NodeKind>.into_iter().map(|k| (k.info)()).collect();
    v.sort_by(|a, b| a.kind.cmp(b.kind));
    v
}

/// The registered kind with this tag.
pub fn lookup(kind: &str) -> Option<NodeInfo> {
    registered().into_iter().find(|i| i.kind == kind)
}

/// The disagreements between a kind's table and its struct, one line each:
/// a field missing from `params`, a row that is no field, or a numeric default
/// text that differs from the value a missing field takes. The example is
/// parsed and serialized back, which writes every field of the struct, so a
/// kind whose table is written by hand (not with `#[phonate_core::node]`) is
/// checked the same way.
pub fn table_mismatches(info: &NodeInfo) -> Result<Vec<String>, String> {
    use ron::Value;
    let opts = ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    let spec: Box<dyn crate::NodeSpec> = opts.from_str(info.example).map_err(|e| format!("{}: example does not parse: {e}", info.kind))?;
    let text = ron::to_string(&spec).map_err(|e| format!("{}: does not serialize: {e}", info.kind))?;
    // `{"kind": (field: value, ...)}` → the (name, value) pairs of the struct.
    let fields = |text: &str| -> Result<Vec<(String, Value)>, String> {
        let outer: Value = opts.from_str(text).map_err(|e| format!("{}: {e} in {text}", info.kind))?;
        let inner = match outer {
            Value::Map(m) => m.into_iter().next().map(|(_, v)| v),
            _ => None,
        };
        match inner {
            Some(Value::Map(m)) => Ok(m.into_iter().filter_map(|(k, v)| if let Value::String(k) = k { Some((k, v)) } else { None }).collect()),
            // A struct without fields serializes as `()`.
            Some(Value::Unit) | Some(Value::Seq(_)) => Ok(Vec::new()),
            other => Err(format!("{}: not a struct of named fields: {other:?}", info.kind)),
        }
    };
    let serialized = fields(&text)?;
    let given: Vec<String> = fields(info.example)?.into_iter().map(|(k, _)| k).collect();
    let mut problems = Vec::new();
    for (name, value) in &serialized {
        match info.params.iter().find(|p| p.name == name) {
            None => problems.push(format!("{}: field `{name}` is missing from the parameter table", info.kind)),
            Some(p) => {
                let default = p.default.parse::<f64>().ok();
                if let (Some(d), Value::Number(n), false) = (default, value, given.contains(name)) {
                    if n.into_f64() != d {
                        problems.push(format!("{}: field `{name}` defaults to {} but the table says {}", info.kind, n.into_f64(), p.default));
                    }
                }
            }
        }
    }
    for p in info.params {
        if !serialized.iter().any(|(k, _)| k == p.name) {
            problems.push(format!("{}: table row `{}` is not a field of the struct", info.kind, p.name));
        }
    }
    Ok(problems)
}
