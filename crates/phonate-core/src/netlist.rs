//! Export of the linear part of a circuit as an ngspice netlist (pressure as
//! voltage, volume velocity as current), with `.ac` and fixed-step trapezoidal
//! `.tran` control blocks, so ngspice can check the solver on the same circuit.

use crate::circuit::Circuit;
use crate::element::SpiceWriter;

/// The netlist text and the ngspice expressions of every element output it can measure.
pub struct Netlist {
    pub text: String,
    /// `node.output` → ngspice expression.
    pub measures: Vec<(String, String)>,
    /// Nodes left out (nonlinear or without a netlist form).
    pub skipped: Vec<String>,
    /// `NODE.FIELD` paths that follow a contour: the netlist holds the
    /// built (t = 0) value, so its transient is not the run's.
    pub frozen_contours: Vec<String>,
}

impl Netlist {
    /// One line per way this netlist differs from the circuit phonate runs;
    /// empty when it is complete.
    pub fn gaps(&self) -> Vec<String> {
        let mut gaps: Vec<String> = self.skipped.iter().map(|n| format!("node `{n}` has no linear SPICE form (a nonlinear element) and is left out")).collect();
        gaps.extend(self.frozen_contours.iter().map(|p| format!("`{p}` follows a contour; the netlist holds its value at t = 0")));
        gaps
    }
}

/// Options of the control blocks.
#[derive(Clone, Debug)]
pub struct NetlistOptions {
    pub ac_f_max_hz: f64,
    pub ac_points: usize,
    /// Expressions written by `wrdata` (default: every measure).
    pub outputs: Vec<String>,
}

impl Default for NetlistOptions {
    fn default() -> Self {
        NetlistOptions { ac_f_max_hz: 5000.0, ac_points: 5000, outputs: Vec::new() }
    }
}

pub fn netlist(circuit: &Circuit, opts: &NetlistOptions) -> Netlist {
    let mut lines = Vec::new();
    let mut measures = Vec::new();
    let mut skipped = Vec::new();
    for (i, el) in circuit.elements.iter().enumerate() {
        let mut w = SpiceWriter {
            prefix: circuit.element_names[i].chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect(),
            node_names: &circuit.node_names,
            lines: &mut lines,
            measures: &mut measures,
            counter: 0,
            duration_s: circuit.settings.duration_s,
        };
        w.comment(&format!("node {}", circuit.element_names[i]));
        // The writer needs the element's port unknowns; element_ports maps them.
        if !el.netlist(&mut w) {
            lines.push(format!("* (node {} has no linear netlist form; left out)", circuit.element_names[i]));
            skipped.push(circuit.element_names[i].clone());
        }
    }
    let dt = 1.0 / circuit.settings.sample_rate_hz;
    let t = circuit.settings.duration_s;
    let outs: Vec<String> = if opts.outputs.is_empty() { measures.iter().map(|m| m.1.clone()).collect() } else { opts.outputs.clone() };
    let out_list = outs.join(" ");
    let mut text = String::new();
    text.push_str(&format!("* phonate netlist of {} (CGS acoustic analogue: V = dyn/cm^2, I = cm^3/s)\n", circuit.graph_file));
    for l in &lines {
        text.push_str(l);
        text.push('\n');
    }
    // A huge trtol keeps ngspice's step at dt once it has grown there (truncation
    // error never rejects it); tight reltol/abstol would make it shrink the step.
    text.push_str(&format!(
        ".options method=trap maxord=2 trtol=1e9 noinit\n\
         .control\n\
         set wr_singlescale\n\
         set wr_vecnames\n\
         option numdgt=17\n\
         ac lin {} {} {}\n\
         wrdata ac.txt {}\n\
         tran {dt:.17e} {t:.17e} 0 {dt:.17e} uic\n\
         wrdata tran.txt {}\n\
         .endc\n\
         .end\n",
        opts.ac_points,
        opts.ac_f_max_hz / opts.ac_points as f64,
        opts.ac_f_max_hz,
        out_list,
        out_list
    ));
    let frozen_contours = circuit.controls.iter().map(|c| c.path.clone()).collect();
    Netlist { text, measures, skipped, frozen_contours }
}
