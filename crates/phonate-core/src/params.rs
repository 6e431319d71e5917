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
