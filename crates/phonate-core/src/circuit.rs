//! Assembly: a validated [`Graph`] becomes one sparse system. Junctions become
//! pressure unknowns, elements declare their internal unknowns and entries, and
//! the sparsity pattern is frozen (CSC, in faer's layout) before any value is
//! stamped.

use crate::constants::PhysicalConstants;
use crate::element::{Element, LinearStamp, ParamEffect, OutputInfo, Quantity, Setup, Unknown, UnknownInfo};
use crate::error::{Diagnostic, LoadError};
use crate::graph::{Graph, PortRef, SolverSettings};

/// A probe resolved to an element output.
#[derive(Clone, Debug)]
pub struct Probe {
    pub name: String,
    pub element: usize,
    pub output: usize,
    pub info: OutputInfo,
}

impl Probe {
    /// Column name in `signals.csv`: `name_unit`.
    pub fn column(&self) -> String {
        format!("{}_{}", self.name, self.info.unit)
    }
}

/// The assembled system: elements, unknowns, the frozen pattern and the
/// constant linear values.
pub struct Circuit {
    pub(crate) elements: Vec<Box<dyn Element>>,
    pub(crate) element_names: Vec<String>,
    pub(crate) element_ports: Vec<Vec<Unknown>>,
    pub(crate) element_port_names: Vec<Vec<&'static str>>,
    pub(crate) unknowns: Vec<UnknownInfo>,
    /// SPICE-safe names of the pressure unknowns (index = unknown).
    pub(crate) node_names: Vec<String>,
    /// "the junction of `a.x` and `b.y`" per junction pressure unknown, for messages.
    junction_phrases: Vec<String>,
    /// Number of junction pressures (unknowns 1..=n_junctions).
    pub n_junctions: usize,
    /// Entry handle → position in the value arrays; `nnz` is the trash slot.
    pub(crate) pos: Vec<u32>,
    pub(crate) col_ptr: Vec<usize>,
    pub(crate) row_idx: Vec<usize>,
    /// (row, col) of each stored value, in unknown numbering.
    pub(crate) value_rc: Vec<(u32, u32)>,
    pub(crate) g: Vec<f64>,
    pub(crate) c: Vec<f64>,
    /// Value positions written by nonlinear elements (deduplicated).
    pub(crate) nonlinear_positions: Vec<u32>,
    pub(crate) nonlinear_elements: Vec<usize>,
    /// Rows of every entry a nonlinear element declares, linear ones
    /// included (sorted): where the fast path checks its residual.
    pub(crate) nonlinear_element_rows: Vec<usize>,
    pub probes: Vec<Probe>,
    /// (neighbour, its port) ← the (tube, port)s it took its area from at
    /// build, summed (`graph/adjacency.rs`), so it follows their end areas
    /// when a contour moves one of them.
    pub(crate) area_links: Vec<AreaLink>,
    /// Fields that follow contours (the transient's parameter phase applies them).
    pub controls: Vec<crate::controls::Control>,
    pub constants: PhysicalConstants,
    pub settings: SolverSettings,
    pub graph_file: String,
}

impl Circuit {
    /// Sets up the elements and freezes the pattern. The first circuit of a
    /// graph takes the elements its load built (each node is built once per
    /// load); a later one builds its own from the specs, reading no file again.
    /// The graph stays shared (`&`): callers read it after the build, and the
    /// testkit builds several circuits from one graph.
    pub fn build(graph: &Graph) -> Result<Circuit, LoadError> {
        let Junctions { mut unknowns, node_names, junction_unknown } = Junctions::of(graph);
        let n_junctions = unknowns.len() - 1;
        let (mut elements, element_ports) = take_elements(graph, &junction_unknown)?;
        let mut entries: Vec<(Unknown, Unknown)> = Vec::new();
        let mut nonlinear_entries = Vec::new();
        let mut nonlinear_elements = Vec::new();
        let mut nonlinear_element_rows = Vec::new();
        for (i, el) in elements.iter_mut().enumerate() {
            let first_entry = entries.len();
            let nonlinear = el.is_nonlinear();
            if nonlinear {
                nonlinear_elements.push(i);
            }
            let mut s = Setup {
                element_idx: i,
                ports: &element_ports[i],
                unknowns: &mut unknowns,
                entries: &mut entries,
                nonlinear_entries: &mut nonlinear_entries,
                nonlinear,
                constants: &graph.constants,
            };
            el.setup(&mut s);
            if nonlinear {
                nonlinear_element_rows.extend(entries[first_entry..].iter().filter(|(r, c)| !r.is_ground() && !c.is_ground()).map(|(r, _)| r.index()));
            }
        }
        nonlinear_element_rows.sort_unstable();
        nonlinear_element_rows.dedup();
        let junction_of = junction_of(&junction_unknown, unknowns.len());
        crate::graph::structure::check(graph, &unknowns, &entries, &junction_of)?;
        let phrases = crate::graph::structure::junction_phrases(graph);
        let junction_phrases = junction_of.iter().map(|j| j.map_or_else(String::new, |j| phrases[j].clone())).collect();
        let Pattern { value_rc, col_ptr, row_idx, pos } = Pattern::freeze(&entries, unknowns.len());
        let nnz = row_idx.len();
        let mut nonlinear_positions: Vec<u32> = nonlinear_entries.iter().map(|&e| pos[e as usize]).filter(|&p| p as usize != nnz).collect();
        nonlinear_positions.sort_unstable();
        nonlinear_positions.dedup();
        let mut g = vec![0.0; nnz + 1];
        let mut c = vec![0.0; nnz + 1];
        for el in &elements {
            el.stamp_linear(&mut LinearStamp { pos: &pos, g: &mut g, c: &mut c });
        }
        g[nnz] = 0.0;
        c[nnz] = 0.0;
        let area_links = area_links(graph, &elements);
        let mut probes = Vec::new();
        for p in &graph.probes {
            let e = graph.node_index(&p.node).expect("validated probe node");
            let outs = elements[e].outputs();
            let o = outs.iter().position(|o| o.name == p.output).expect("validated probe output");
            probes.push(Probe { name: p.name.clone(), element: e, output: o, info: outs[o].clone() });
        }
        Ok(Circuit {
            elements,
            element_names: graph.nodes.iter().map(|n| n.name.clone()).collect(),
            element_ports,
            element_port_names: graph.nodes.iter().map(|n| n.info.ports.iter().map(|p| p.name).collect()).collect(),
            unknowns,
            node_names,
            junction_phrases,
            n_junctions,
            pos,
            col_ptr,
            row_idx,
            value_rc,
            g,
            c,
            nonlinear_positions,
            nonlinear_elements,
            nonlinear_element_rows,
            probes,
            area_links,
            controls: graph.controls.clone(),
            constants: graph.constants.clone(),
            settings: graph.solver.clone(),
            graph_file: graph.file.clone(),
        })
    }

    /// Sets every contour's value at `t_s` on its element, as the transient's
    /// parameter phase does at that time, so an AC analysis sees that
    /// instant (`phonate ac --at`).
    /// A change of the linear stamps is stamped into G and C here, and the
    /// result is `Linear`.
    pub fn freeze_controls_at(&mut self, t_s: f64) -> Result<ParamEffect, crate::error::SimError> {
        let mut effect = ParamEffect::Local;
        for k in 0..self.controls.len() {
            let c = &self.controls[k];
            let mut v = vec![0.0; c.contour.width()];
            c.contour.eval_into(t_s, &mut v);
            let e = apply_control(c, &v, self.elements[c.node].as_mut(), &self.element_names[c.node])?;
            if e == ParamEffect::Linear {
                effect = ParamEffect::Linear.and(self.hand_off_areas(self.controls[k].node)?);
            }
        }
        if effect == ParamEffect::Linear {
            self.restamp_linear();
        }
        Ok(effect)
    }

    /// Hands the end areas of `tube` (whose stamps changed) to the elements
    /// that took theirs from it; allocates nothing. An element that follows
    /// a sum that closed to 0 (a closed end section under a radiation load)
    /// would leave its junction without any element: refused, naming both.
    pub(crate) fn hand_off_areas(&mut self, tube: usize) -> Result<ParamEffect, crate::error::SimError> {
        let mut effect = ParamEffect::Local;
        for link in &self.area_links {
            if !link.from.iter().any(|&(from, _)| from == tube) {
                continue;
            }
            if let Some(a) = summed_area(&self.elements, &link.from) {
                let e = self.elements[link.to.0].set_adjacent_area(link.to.1, a);
                if a == 0.0 && e == ParamEffect::Linear {
                    let (to, port) = (&self.element_names[link.to.0], self.element_port_names[link.to.0][link.to.1]);
                    return Err(crate::error::SimError::Unsupported(format!(
                        "node `{to}`: port `{port}` takes its area from `{}`, which a contour closed to 0 cm^2: give `{to}` its own area_cm2, or close an inner section",
                        self.element_names[tube]
                    )));
                }
                effect = effect.and(e);
            }
        }
        Ok(effect)
    }

    /// G and C stamped again from every element, in the build's order, so
    /// the values equal those of a build of the same configuration bit for
    /// bit; the pattern is the frozen one. Allocates nothing.
    pub(crate) fn restamp_linear(&mut self) {
        self.g.iter_mut().for_each(|v| *v = 0.0);
        self.c.iter_mut().for_each(|v| *v = 0.0);
        for el in &self.elements {
            el.stamp_linear(&mut LinearStamp { pos: &self.pos, g: &mut self.g, c: &mut self.c });
        }
        let nnz = self.nnz();
        self.g[nnz] = 0.0;
        self.c[nnz] = 0.0;
    }

    /// Number of unknowns, ground excluded.
    pub fn n_unknowns(&self) -> usize {
        self.unknowns.len() - 1
    }
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }
    pub fn is_linear(&self) -> bool {
        self.nonlinear_elements.is_empty()
    }
    pub fn element_index(&self, name: &str) -> Option<usize> {
        self.element_names.iter().position(|n| n == name)
    }
    pub fn element_names(&self) -> &[String] {
        &self.element_names
    }
    pub fn element(&self, i: usize) -> &dyn Element {
        self.elements[i].as_ref()
    }
    pub fn port_names(&self, i: usize) -> &[&'static str] {
        &self.element_port_names[i]
    }
    pub fn element_ports(&self, i: usize) -> &[Unknown] {
        &self.element_ports[i]
    }
    /// (node, unknown) names of an unknown, for error messages; a junction's
    /// pressure is ("the junction of `a.x` and `b.y`", "pressure"), in the
    /// user's names (see [`crate::error::SimError`]).
    pub fn describe(&self, u: usize) -> (String, String) {
        let info = &self.unknowns[u];
        match info.element {
            Some(e) => (self.element_names[e].clone(), info.name.clone()),
            None => (self.junction_phrases[u].clone(), "pressure".to_string()),
        }
    }
    pub(crate) fn scale(&self, u: usize) -> f64 {
        self.unknowns[u].quantity.scale()
    }
}

/// The pressure unknowns of the junctions: junction j is unknown j+1 unless it
/// holds ground; `node_names` are their SPICE names.
struct Junctions {
    unknowns: Vec<UnknownInfo>,
    node_names: Vec<String>,
    junction_unknown: Vec<Unknown>,
}

impl Junctions {
    fn of(graph: &Graph) -> Junctions {
        let mut unknowns = vec![UnknownInfo { name: "ground".into(), element: None, quantity: Quantity::Pressure }];
        let mut node_names = vec!["0".to_string()];
        let mut junction_unknown = Vec::new();
        for junction in &graph.junctions {
            if junction.contains(&PortRef::Ground) {
                junction_unknown.push(Unknown::GROUND);
                continue;
            }
            let name = junction
                .iter()
                .find_map(|p| match p {
                    PortRef::Port { node, port } => Some(format!("{}_{}", graph.nodes[*node].name, graph.nodes[*node].info.ports[*port].name)),
                    _ => None,
                })
                .unwrap_or_default();
            let spice: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
            junction_unknown.push(Unknown(unknowns.len() as u32));
            unknowns.push(UnknownInfo { name: format!("p({name})"), element: None, quantity: Quantity::Pressure });
            node_names.push(spice);
        }
        Junctions { unknowns, node_names, junction_unknown }
    }
}

/// For each unknown, the junction whose pressure it is (ground excluded).
fn junction_of(junction_unknown: &[Unknown], n: usize) -> Vec<Option<usize>> {
    let mut of = vec![None; n];
    for (j, u) in junction_unknown.iter().enumerate().filter(|(_, u)| !u.is_ground()) {
        of[u.index()] = Some(j);
    }
    of
}

/// The graph's elements (taken from its load, or built anew) and the unknown
/// of each element's ports; every problem of every node at once.
/// The elements in graph order and the unknowns of each one's ports.
type Elements = (Vec<Box<dyn Element>>, Vec<Vec<Unknown>>);

fn take_elements(graph: &Graph, junction_unknown: &[Unknown]) -> Result<Elements, LoadError> {
    let diag = |node: &str, message: String| Diagnostic { file: graph.file.clone(), line: 0, col: 0, node: Some(node.to_string()), field: None, message };
    let mut elements: Vec<Box<dyn Element>> = Vec::new();
    let mut element_ports = Vec::new();
    let mut errors = Vec::new();
    for (i, node) in graph.nodes.iter().enumerate() {
        match graph.take_element(i) {
            Ok(el) => elements.push(el),
            Err(p) => {
                errors.extend(p.into_iter().map(|p| diag(&node.name, p.message)));
                continue;
            }
        }
        let ports: Vec<Unknown> = (0..node.info.ports.len())
            .map(|p| {
                let j = graph.junctions.iter().position(|j| j.contains(&PortRef::Port { node: i, port: p })).expect("validated: every port is connected");
                junction_unknown[j]
            })
            .collect();
        element_ports.push(ports);
    }
    if !errors.is_empty() {
        return Err(LoadError { diagnostics: errors });
    }
    Ok((elements, element_ports))
}

/// The frozen CSC pattern (matrix index = unknown − 1) and each declared
/// entry's position in it (`nnz` for the trash slot of a ground entry).
struct Pattern {
    value_rc: Vec<(u32, u32)>,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    pos: Vec<u32>,
}

impl Pattern {
    fn freeze(entries: &[(Unknown, Unknown)], n: usize) -> Pattern {
        // Every unknown's diagonal is in the pattern, so the symbolic LU always sees a full structure.
        let mut rc: Vec<(u32, u32)> = entries.iter().filter(|(r, c)| !r.is_ground() && !c.is_ground()).map(|(r, c)| (r.0, c.0)).collect();
        rc.extend((1..n as u32).map(|i| (i, i)));
        rc.sort_by_key(|&(r, c)| (c, r));
        rc.dedup();
        let nnz = rc.len();
        let mut counts = vec![0usize; n];
        for &(_, c) in &rc {
            counts[c as usize] += 1; // column c (1-based) counts into counts[c], shifted below
        }
        let mut col_ptr = vec![0usize; n];
        for j in 1..n {
            col_ptr[j] = col_ptr[j - 1] + counts[j];
        }
        let row_idx: Vec<usize> = rc.iter().map(|&(r, _)| r as usize - 1).collect();
        let pos: Vec<u32> = entries
            .iter()
            .map(|(r, c)| {
                if r.is_ground() || c.is_ground() {
                    nnz as u32
                } else {
                    rc.binary_search_by_key(&(c.0, r.0), |&(rr, cc)| (cc, rr)).expect("entry in pattern") as u32
                }
            })
            .collect();
        Pattern { value_rc: rc, col_ptr, row_idx, pos }
    }
}

/// A port and the tube ends whose areas it sees, summed (every other port
/// of its junction that offers an area; one at a two-port junction).
#[derive(Clone, Debug)]
pub(crate) struct AreaLink {
    pub(crate) to: (usize, usize),
    pub(crate) from: Vec<(usize, usize)>,
}

/// The sum of the end areas `from` offer, the first taken as it is (a
/// two-port junction keeps its bits); allocates nothing.
fn summed_area(elements: &[Box<dyn Element>], from: &[(usize, usize)]) -> Option<f64> {
    from.iter().filter_map(|&(e, p)| elements[e].port_area_cm2(p)).fold(None, |s, a| Some(s.map_or(a, |s: f64| s + a)))
}

/// For each port, the tubes across its junction it takes its area from:
/// every other port there whose element offers an area, in the junction's
/// order (the rule of `graph/adjacency.rs`, on the built elements).
fn area_links(graph: &Graph, elements: &[Box<dyn Element>]) -> Vec<AreaLink> {
    let mut links = Vec::new();
    for junction in &graph.junctions {
        for p in junction {
            let PortRef::Port { node, port } = *p else { continue };
            let from: Vec<(usize, usize)> = junction
                .iter()
                .filter_map(|q| match *q {
                    PortRef::Port { node: qn, port: qp } if qn != node && elements[qn].port_area_cm2(qp).is_some() => Some((qn, qp)),
                    _ => None,
                })
                .collect();
            if !from.is_empty() {
                links.push(AreaLink { to: (node, port), from });
            }
        }
    }
    links
}

/// Hands one contour's value to its element; a refusal names the node and the control.
pub(crate) fn apply_control(c: &crate::controls::Control, value: &[f64], element: &mut dyn Element, node: &str) -> Result<ParamEffect, crate::error::SimError> {
    element
        .set_param(&crate::element::ParamUpdate::new(&c.field, value))
        .map_err(|m| crate::error::SimError::Unsupported(format!("node `{node}`: control `{}`: {m}", c.path)))
}
