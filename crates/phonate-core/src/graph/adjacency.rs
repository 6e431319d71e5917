//! Phase 6, adjacency: the cross-sectional area each port sees across its
//! junction, offered by a tube there (a radiation load takes the mouth area,
//! a glottis the tract's inlet area, from here).

use super::build::LoadEnv;
use super::parse::RawNode;
use super::set::NodeText;
use super::validate::LoadedSpec;
use super::PortRef;

/// For each node and port, the first tube area offered across its junction.
pub(crate) fn adjacent_areas(env: &LoadEnv, nodes: &[RawNode], texts: &[NodeText], specs: &[LoadedSpec], junctions: &[Vec<PortRef>]) -> Vec<Vec<Option<f64>>> {
    let mut adjacent: Vec<Vec<Option<f64>>> = specs.iter().map(|s| s.as_ref().map_or(Vec::new(), |(_, i)| vec![None; i.ports.len()])).collect();
    for junction in junctions {
        for p in junction {
            let PortRef::Port { node, port } = p else { continue };
            for q in junction {
                let PortRef::Port { node: qn, port: qp } = q else { continue };
                if qn == node || adjacent[*node][*port].is_some() {
                    continue;
                }
                if let Some((spec, _)) = &specs[*qn] {
                    let ctx = env.ctx(&nodes[*qn].name, &texts[*qn].set_fields, &[]);
                    adjacent[*node][*port] = spec.port_area_cm2(&ctx, *qp);
                }
            }
        }
    }
    adjacent
}
