//! Phase 6, adjacency: the cross-sectional area each port sees across its
//! junction, offered by the tubes there (a radiation load takes the mouth area,
//! a glottis the tract's inlet area, from here).
//!
//! A port's neighbour is every other port at its junction that offers an
//! area, and the area it sees is their sum: at a two-port junction that is
//! the one tube across it (bit for bit the tube's own end area); at a
//! junction of three or more (pharynx, oral cavity and velopharyngeal port)
//! it is the total cross-section the flow through the port meets, which is
//! what a radiation load or an orifice there needs. The rule is the same at
//! run time (`Circuit::area_links`).

use super::build::LoadEnv;
use super::parse::RawNode;
use super::set::NodeText;
use super::validate::LoadedSpec;
use super::PortRef;

/// For each node and port, the sum of the tube areas offered by the other
/// ports of its junction (None when none offers one).
pub(crate) fn adjacent_areas(env: &LoadEnv, nodes: &[RawNode], texts: &[NodeText], specs: &[LoadedSpec], junctions: &[Vec<PortRef>]) -> Vec<Vec<Option<f64>>> {
    let mut adjacent: Vec<Vec<Option<f64>>> = specs.iter().map(|s| s.as_ref().map_or(Vec::new(), |(_, i)| vec![None; i.ports.len()])).collect();
    for junction in junctions {
        for p in junction {
            let PortRef::Port { node, port } = p else { continue };
            let mut sum: Option<f64> = None;
            for q in junction {
                let PortRef::Port { node: qn, port: qp } = q else { continue };
                if qn == node {
                    continue;
                }
                if let Some((spec, _)) = &specs[*qn] {
                    let ctx = env.ctx(&nodes[*qn].name, &texts[*qn].set_fields, &[]);
                    if let Some(a) = spec.port_area_cm2(&ctx, *qp) {
                        // The first area is taken as it is, so a two-port junction keeps its bits.
                        sum = Some(sum.map_or(a, |s| s + a));
                    }
                }
            }
            adjacent[*node][*port] = sum;
        }
    }
    adjacent
}
