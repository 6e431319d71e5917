//! The minimal circuit the checks build around one node kind (the "device under
//! test", node `dut`), from nothing but its registered [`NodeInfo`]:
//!
//! ```text
//!   drive_p (pressure_source) ── drive_r (10 dyn·s/cm⁵) ──┐
//!   drive_u (flow_source, impulse) ───────────────────────┤
//!                                                       port 0 ── dut ── port k
//!   shunt_0 (10 dyn·s/cm⁵ to ground) ─────────────────────┘          │
//!   [tube_0 (1 cm × 3 cm² section) ── tube_end_0 (10 to ground)]   shunt_k, [tube_k …]
//! ```
//!
//! Every port gets its own junction with a small resistance to the atmosphere,
//! so any kind (a source, a closed end, a two-port) has a path to ground and a
//! finite load. Port 0 is also driven: by a lung-like pressure source behind a
//! resistance (so an ideal pressure source under test is not shorted against
//! it) and by a volume-velocity impulse (the input of the AC comparison). When
//! the example does not build on its own because it takes an area from the
//! tube across a port (a radiation load, a glottis), every port also gets a
//! short lossless tube section of [`TUBE_AREA_CM2`] ending in a resistance.

use std::fmt::Write;

use phonate_core::element::{Element, OutputInfo};
use phonate_core::spec::{BuildCtx, FieldProblem};
use phonate_core::{Graph, LoadOptions, NodeInfo, NodeSpec, PhysicalConstants};

use crate::{Check, Config, ConformanceError};

/// Resistance of every harness shunt and of the drive, dyn·s/cm⁵: about a
/// quarter of the characteristic impedance ρc/A of a 1 cm² tube (40 dyn·s/cm⁵),
/// so the ports are loaded but not shorted.
pub const HARNESS_RESISTANCE_DYN_S_CM5: f64 = 10.0;

/// Area of the adjacent tube given to ports that need one, cm² (a mid-sized
/// vocal-tract section; Story et al. 1996 areas run 0.3–6 cm²).
pub const TUBE_AREA_CM2: f64 = 3.0;

/// What drives port 0.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Drive {
    /// Steady pressure behind the drive resistance, cm H2O (raised-cosine onset of 2 ms).
    pub pressure_cmh2o: f64,
    /// Volume of the one-sample flow impulse at t = 0, cm³.
    pub impulse_volume_cm3: f64,
}

impl Drive {
    /// Lung-like pressure only: 8 cm H2O, the IF72 default subglottal pressure.
    pub const PRESSURE: Drive = Drive { pressure_cmh2o: 8.0, impulse_volume_cm3: 0.0 };
}

/// The harness graph of one kind, loaded.
pub struct Harness {
    /// The graph as RON text (printed in failure messages).
    pub text: String,
    pub graph: Graph,
    /// Whether the ports were given adjacent tubes.
    pub tubes: bool,
    pub nonlinear: bool,
    pub transient_capable: bool,
    /// The outputs of the node under test (probed as `dut_<name>`).
    pub outputs: Vec<OutputInfo>,
}

fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// Parses a kind's example into a spec.
pub fn parse_example(info: &NodeInfo) -> Result<Box<dyn NodeSpec>, ConformanceError> {
    if info.example.trim().is_empty() {
        return Err(ConformanceError::new(info.kind, Check::RoundTrip, "the kind has no RON example (NodeInfo::example is empty); every kind must provide one"));
    }
    ron_options()
        .from_str::<Box<dyn NodeSpec>>(info.example)
        .map_err(|e| ConformanceError::new(info.kind, Check::RoundTrip, format!("the example `{}` does not parse: {e}", info.example)))
}

fn problems(p: &[FieldProblem]) -> String {
    p.iter().map(|p| format!("{}{}", p.field.as_deref().map(|f| format!("field `{f}`: ")).unwrap_or_default(), p.message)).collect::<Vec<_>>().join("; ")
}

/// Builds the example element alone, first without adjacent areas, then with a
/// tube of [`TUBE_AREA_CM2`] across every port; returns it and whether tubes were needed.
pub fn build_example(info: &NodeInfo, cfg: &Config) -> Result<(Box<dyn Element>, bool), ConformanceError> {
    let spec = parse_example(info)?;
    let constants = PhysicalConstants::default();
    let ctx = |areas: &[Option<f64>]| -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        spec.build(&BuildCtx::new(&constants, &cfg.base_dir, cfg.sample_rate_hz, "dut", areas))
    };
    let none = vec![None; info.ports.len()];
    let tubes = vec![Some(TUBE_AREA_CM2); info.ports.len()];
    match ctx(&none) {
        Ok(el) => Ok((el, false)),
        Err(p0) => match ctx(&tubes) {
            Ok(el) => Ok((el, true)),
            Err(p1) => Err(ConformanceError::new(
                info.kind,
                Check::Build,
                format!("the example `{}` does not build: {} (and with a {TUBE_AREA_CM2} cm² tube at every port: {})", info.example, problems(&p0), problems(&p1)),
            )),
        },
    }
}

/// The harness graph text for `info` with `drive`.
pub fn harness_text(info: &NodeInfo, cfg: &Config, drive: Drive, tubes: bool, outputs: &[OutputInfo]) -> String {
    let r = HARNESS_RESISTANCE_DYN_S_CM5;
    let mut nodes = String::new();
    let mut conns = String::new();
    let mut probes = String::new();
    let _ = writeln!(nodes, "        (name: \"dut\", kind: {}),", info.example.trim());
    let _ = writeln!(nodes, "        (name: \"drive_p\", kind: {{\"pressure_source\": (pressure_cmh2o: {:?}, onset_s: 0.002)}}),", drive.pressure_cmh2o);
    let _ = writeln!(nodes, "        (name: \"drive_r\", kind: {{\"resistance\": (resistance_dyn_s_cm5: {r:?})}}),");
    let _ = writeln!(nodes, "        (name: \"drive_u\", kind: {{\"flow_source\": (waveform: Impulse(volume_cm3: {:?}))}}),", drive.impulse_volume_cm3);
    let _ = writeln!(conns, "        [\"drive_p.out\", \"drive_r.a\"],");
    for (i, port) in info.ports.iter().enumerate() {
        let _ = writeln!(nodes, "        (name: \"shunt_{i}\", kind: {{\"resistance\": (resistance_dyn_s_cm5: {r:?})}}),");
        let mut junction = vec![format!("\"dut.{}\"", port.name), format!("\"shunt_{i}.a\"")];
        if i == 0 {
            junction.push("\"drive_r.b\"".into());
            junction.push("\"drive_u.out\"".into());
        }
        if tubes {
            let _ = writeln!(
                nodes,
                "        (name: \"tube_{i}\", kind: {{\"tube_section\": (length_cm: 1.0, area_cm2: {TUBE_AREA_CM2:?}, viscous_loss: false, thermal_loss: false)}}),"
            );
            let _ = writeln!(nodes, "        (name: \"tube_end_{i}\", kind: {{\"resistance\": (resistance_dyn_s_cm5: {r:?})}}),");
            junction.push(format!("\"tube_{i}.in\""));
            let _ = writeln!(conns, "        [\"tube_{i}.out\", \"tube_end_{i}.a\"],");
            let _ = writeln!(conns, "        [\"tube_end_{i}.b\", \"ground\"],");
        }
        let _ = writeln!(conns, "        [{}],", junction.join(", "));
        let _ = writeln!(conns, "        [\"shunt_{i}.b\", \"ground\"],");
        let _ = writeln!(probes, "        (name: \"shunt_{i}\", node: \"shunt_{i}\", output: \"flow\"),");
    }
    for o in outputs {
        let _ = writeln!(probes, "        (name: \"dut_{}\", node: \"dut\", output: \"{}\"),", o.name, o.name);
    }
    format!(
        "// Conformance harness of node kind `{kind}` (generated by phonate-testkit).\n#![enable(implicit_some)]\n(\n    solver: (sample_rate_hz: {fs:?}, duration_s: 0.01, integrator: Trapezoidal),\n    nodes: [\n{nodes}    ],\n    connections: [\n{conns}    ],\n    probes: [\n{probes}    ],\n)\n",
        kind = info.kind,
        fs = cfg.sample_rate_hz,
    )
}

/// Builds the harness graph of `info` with `drive`.
pub fn harness(info: &NodeInfo, cfg: &Config, drive: Drive) -> Result<Harness, ConformanceError> {
    let (el, tubes) = build_example(info, cfg)?;
    let outputs = el.outputs();
    let text = harness_text(info, cfg, drive, tubes, &outputs);
    let file = format!("harness({}).ron", info.kind);
    let graph = Graph::from_str(&file, &text, &cfg.base_dir, &LoadOptions::default())
        .map_err(|e| ConformanceError::new(info.kind, Check::Build, format!("the harness graph does not load:\n{e}\n--- harness ---\n{text}")))?;
    Ok(Harness { text, graph, tubes, nonlinear: el.is_nonlinear(), transient_capable: el.transient_capable(), outputs })
}
