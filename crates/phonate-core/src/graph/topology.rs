//! Phase 5, topology: connections become junctions of ports (each port in
//! exactly one), and the junctions are checked as a circuit (petgraph): every
//! port connected, no node shorted across itself, and every junction with a
//! conducting path to the pressure reference, before the solver ever sees a
//! singular matrix.

use std::collections::HashMap;

use petgraph::graph::{NodeIndex, UnGraph};
use ron::value::RawValue;

use super::diagnostics::{ron_options, Src};
use super::parse::{sorted_names, RawNode};
use super::suggest::hint;
use super::PortRef;
use crate::error::Diagnostic;
use crate::params::NodeInfo;

/// The junctions and, for each connected port, the junction it is in.
pub(crate) struct Junctions {
    pub junctions: Vec<Vec<PortRef>>,
    pub port_use: HashMap<PortRef, usize>,
}

/// Reads the connections; ports of nodes that failed to load are left out
/// (their node's problem is already reported).
pub(crate) fn connect(src: &Src, connections: &[Vec<&RawValue>], names: &HashMap<String, usize>, infos: &[Option<NodeInfo>], diags: &mut Vec<Diagnostic>) -> Junctions {
    let mut port_use: HashMap<PortRef, usize> = HashMap::new();
    let mut junctions: Vec<Vec<PortRef>> = Vec::new();
    for conn in connections {
        let off = conn.first().map_or(0, |r| src.offset_of(r.get_ron()));
        if conn.len() < 2 {
            diags.push(src.diag(off, None, None, "a connection joins at least two ports"));
            continue;
        }
        let mut junction = Vec::new();
        for r in conn {
            let roff = src.offset_of(r.get_ron());
            let Ok(s) = ron_options().from_str::<String>(r.get_ron()) else {
                diags.push(src.diag(roff, None, None, "a port reference is a string, \"node.port\""));
                continue;
            };
            match parse_port_ref(&s, names, infos) {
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
    Junctions { junctions, port_use }
}

fn parse_port_ref(s: &str, names: &HashMap<String, usize>, infos: &[Option<NodeInfo>]) -> Result<PortRef, String> {
    if s == "ground" {
        return Ok(PortRef::Ground);
    }
    let Some((node, port)) = s.rsplit_once('.') else {
        return Err(format!("`{s}` is not a port reference: write `node.port` or `ground`"));
    };
    let Some(&idx) = names.get(node) else {
        return Err(format!("unknown node `{node}` in `{s}`; nodes: {}{}", sorted_names(names), hint(node, names.keys().map(String::as_str))));
    };
    let Some(info) = &infos[idx] else {
        // The node's own problem is already reported; its ports are not checked.
        return Ok(PortRef::Unchecked);
    };
    match info.ports.iter().position(|p| p.name == port) {
        Some(p) => Ok(PortRef::Port { node: idx, port: p }),
        None => Err(format!(
            "node `{node}` ({}) has no port `{port}`; ports: {}{}",
            info.kind,
            info.ports.iter().map(|p| p.name).collect::<Vec<_>>().join(", "),
            hint(port, info.ports.iter().map(|p| p.name))
        )),
    }
}


/// Ports that no connection names.
pub(crate) fn dangling_ports(src: &Src, nodes: &[RawNode], infos: &[Option<NodeInfo>], j: &Junctions, diags: &mut Vec<Diagnostic>) {
    for (i, info) in infos.iter().enumerate() {
        let Some(info) = info else { continue };
        for (p, port) in info.ports.iter().enumerate() {
            if !j.port_use.contains_key(&PortRef::Port { node: i, port: p }) {
                let off = src.offset_of(nodes[i].kind.get_ron());
                diags.push(src.diag(off, Some(&nodes[i].name), None, format!("port `{}.{}` is not connected", nodes[i].name, port.name)));
            }
        }
    }
}

/// Short circuits and junctions with no conducting path to ground. Runs only
/// on a graph with no other problem: every node loaded and every port in one
/// junction, so each junction is one connection, in order.
pub(crate) fn check_paths_to_ground(src: &Src, nodes: &[RawNode], connections: &[Vec<&RawValue>], infos: &[Option<NodeInfo>], j: &Junctions, diags: &mut Vec<Diagnostic>) {
    // Vertices are the junctions plus ground; a conducting node joins its ports.
    let mut g: UnGraph<(), ()> = UnGraph::new_undirected();
    let ground = g.add_node(());
    let jv: Vec<NodeIndex> = j.junctions.iter().map(|_| g.add_node(())).collect();
    for (k, junction) in j.junctions.iter().enumerate() {
        if junction.contains(&PortRef::Ground) {
            g.add_edge(jv[k], ground, ());
        }
    }
    for (i, info) in infos.iter().enumerate() {
        let info = info.as_ref().expect("every node loaded");
        let port_j: Vec<NodeIndex> = (0..info.ports.len()).map(|p| jv[j.port_use[&PortRef::Port { node: i, port: p }]]).collect();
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
            let off = src.offset_of(nodes[i].kind.get_ron());
            diags.push(src.diag(off, Some(&nodes[i].name), None, "two ports of this node are connected to each other (short circuit)"));
        }
    }
    let mut reach = petgraph::visit::Dfs::new(&g, ground);
    let mut reached = vec![false; g.node_count()];
    while let Some(v) = reach.next(&g) {
        reached[v.index()] = true;
    }
    for (k, junction) in j.junctions.iter().enumerate() {
        if reached[jv[k].index()] {
            continue;
        }
        let names_here: Vec<String> = junction
            .iter()
            .filter_map(|p| match p {
                PortRef::Port { node, port } => Some(format!("{}.{}", nodes[*node].name, infos[*node].as_ref().unwrap().ports[*port].name)),
                _ => None,
            })
            .collect();
        let first_node = match &junction[0] {
            PortRef::Port { node, .. } => *node,
            _ => 0,
        };
        let off = connections.get(k).and_then(|c| c.first()).map_or(0, |r| src.offset_of(r.get_ron()));
        diags.push(src.diag(off, Some(&nodes[first_node].name), None, format!(
            "the junction of {} has no path to the pressure reference (ground); flow sources and closed ends do not conduct",
            names_here.join(", ")
        )));
    }
}
