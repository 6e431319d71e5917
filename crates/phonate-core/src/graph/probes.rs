//! Phase 8, probes: each probe names a node and one of its outputs; the
//! outputs are asked of the element the build phase kept, not of a new one.

use std::collections::{HashMap, HashSet};

use ron::value::RawValue;

use super::build::Built;
use super::diagnostics::{ron_options, Src};
use super::ProbeSpec;
use crate::error::Diagnostic;

/// The probes, every problem reported (names used twice, unknown nodes or outputs).
pub(crate) fn check_probes(src: &Src, raw: &[&RawValue], names: &HashMap<String, usize>, built: &Built, diags: &mut Vec<Diagnostic>) -> Vec<ProbeSpec> {
    let mut probes = Vec::new();
    let mut probe_names: HashSet<String> = HashSet::new();
    for r in raw {
        let off = src.offset_of(r.get_ron());
        let p: ProbeSpec = match ron_options().from_str(r.get_ron()) {
            Ok(p) => p,
            Err(e) => {
                diags.push(src.ron_diag(r.get_ron(), &e, None));
                continue;
            }
        };
        if let Some(why) = super::parse::identifier_problem(&p.name) {
            // The name becomes `NAME.wav` under --out and a CSV header: it must stay a name.
            diags.push(src.diag(off, Some(&p.node), Some("name"), format!("probe name `{}` {why}", p.name.escape_debug())));
        }
        if !probe_names.insert(p.name.clone()) {
            diags.push(src.diag(off, Some(&p.node), Some("name"), format!("probe name `{}` is used twice", p.name)));
        }
        match names.get(&p.node) {
            None => diags.push(src.diag(off, Some(&p.node), Some("node"), format!("probe `{}` targets unknown node `{}`{}", p.name, p.node, super::suggest::hint(&p.node, names.keys().map(String::as_str))))),
            // A node that did not build has its own problem reported already.
            Some(&idx) => {
                if let Some(outs) = built.outputs(idx) {
                    if !outs.iter().any(|o| o.name == p.output) {
                        diags.push(src.diag(off, Some(&p.node), Some("output"), format!(
                            "node `{}` has no output `{}`; outputs: {}{}",
                            p.node,
                            p.output,
                            outs.iter().map(|o| o.name).collect::<Vec<_>>().join(", "),
                            super::suggest::hint(&p.output, outs.iter().map(|o| o.name))
                        )));
                    }
                }
            }
        }
        probes.push(p);
    }
    probes
}
