//! A far-field microphone for several radiating openings: the lips and the
//! nostrils radiate as simple sources at nearly one point, so the pressure
//! at distance r is ρ/(4πr)·d(U_mouth + U_nose)/dt (Stevens 1998; IF72
//! p.1247 for one opening; REFERENCE_NEXT.md §1.4: VocalTractLab and Maeda
//! both add the mouth and nostril volume velocities before the radiation
//! characteristic).
//!
//! The node measures the two volume velocities as SPICE measures a current:
//! each passes through a zero-pressure-drop branch (p_in = p_out) whose flow
//! is an unknown, so it is placed between a tube end and its radiation load.
//! The lips–nostrils spacing (about 2 cm) is neglected against r; at 25 cm
//! and 4 kHz it changes the path length by under 2 cm, a phase the simple
//! sum ignores, as VTL and Maeda do.

use phonate_core::element::{AcOutput, Complex, Element, Entry, LinearStamp, OutputInfo, OutputKind, Quantity, Setup, SpiceWriter, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::PortInfo;

const MICROPHONE_PORTS: &[PortInfo] = &[
    PortInfo { name: "mouth_in", doc: "lip end of the oral tract; flow runs mouth_in → mouth_out", grounded: false },
    PortInfo { name: "mouth_out", doc: "to the lip radiation load (same pressure as mouth_in)", grounded: false },
    PortInfo { name: "nose_in", doc: "nostril end of the nasal tract; flow runs nose_in → nose_out", grounded: false },
    PortInfo { name: "nose_out", doc: "to the nostril radiation load (same pressure as nose_in)", grounded: false },
];

/// Far-field pressure of the lip and nostril volume velocities at one distance.
///
/// Outputs: `flow` (U_mouth + U_nose, cm³/s), `radiated_pressure`
/// (ρ/(4πr)·d(U_mouth + U_nose)/dt at `mic_distance_cm`, audio), `mouth_flow`
/// and `nose_flow`. Ports: `mouth_in`–`mouth_out` and `nose_in`–`nose_out`,
/// each a pass-through with no pressure drop.
#[phonate_core::node(
    kind = "microphone",
    summary = "Far-field pressure ρ/(4πr)·d(U_mouth + U_nose)/dt of the lip and nostril flows passing through it",
    citation = "Stevens (1998) Acoustic Phonetics ch. 3 (simple source); Ishizaka & Flanagan (1972) p.1247; summed flows as in VocalTractLab TlModel.cpp and Maeda vtf_lib.c (REFERENCE_NEXT.md §1.4)",
    ports = MICROPHONE_PORTS,
    example = r#"{"microphone": (mic_distance_cm: 25.0)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct MicrophoneSpec {
    /// microphone distance r from the mouth and nostrils
    #[param(unit = "cm", range = positive, default = 25.0, typical = between(1.0, 1000.0))] // the far-field formula needs r beyond the openings' radii and spacing
    pub mic_distance_cm: f64,
}

impl BuildElement for MicrophoneSpec {
    fn build_element(&self, ctx: &BuildCtx, c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        c.into_result()?;
        let pressure_scale = ctx.constants.rho_g_cm3 / (4.0 * std::f64::consts::PI * self.mic_distance_cm);
        Ok(Box::new(Microphone { pressure_scale, ports: [Unknown::GROUND; 4], u: [Unknown::GROUND; 2], e: Vec::new() }))
    }
}

struct Microphone {
    pressure_scale: f64,
    ports: [Unknown; 4],
    /// Mouth and nose flows.
    u: [Unknown; 2],
    /// Per pass-through: (in, u), (out, u), (u, in), (u, out).
    e: Vec<[Entry; 4]>,
}

impl Element for Microphone {
    fn setup(&mut self, s: &mut Setup) {
        self.ports = [s.port(0), s.port(1), s.port(2), s.port(3)];
        self.u = [s.unknown("u_mouth", Quantity::Flow), s.unknown("u_nose", Quantity::Flow)];
        self.e = (0..2)
            .map(|k| {
                let (a, b, u) = (self.ports[2 * k], self.ports[2 * k + 1], self.u[k]);
                [s.entry(a, u), s.entry(b, u), s.entry(u, a), s.entry(u, b)]
            })
            .collect();
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        for e in &self.e {
            // KCL: U leaves `in`, enters `out`. Branch row: p_in − p_out = 0 (an ammeter).
            s.g(e[0], 1.0);
            s.g(e[1], -1.0);
            s.g(e[2], 1.0);
            s.g(e[3], -1.0);
        }
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        vec![
            OutputInfo::instant("flow", "cm3_s"),
            OutputInfo { name: "radiated_pressure", unit: "dyn_cm2", kind: OutputKind::Derivative { of: 0, scale: self.pressure_scale }, audio: true },
            OutputInfo::instant("mouth_flow", "cm3_s"),
            OutputInfo::instant("nose_flow", "cm3_s"),
        ]
    }
    fn output(&self, idx: usize, v: &View) -> f64 {
        match idx {
            2 => v.x(self.u[0]),
            3 => v.x(self.u[1]),
            _ => v.x(self.u[0]) + v.x(self.u[1]),
        }
    }
    fn ac_output(&self, idx: usize, ctx: &mut AcOutput) -> bool {
        let k = match idx {
            1 => Complex { re: 0.0, im: ctx.omega() * self.pressure_scale },
            _ => Complex { re: 1.0, im: 0.0 },
        };
        match idx {
            2 => ctx.term(self.u[0], k),
            3 => ctx.term(self.u[1], k),
            _ => {
                ctx.term(self.u[0], k);
                ctx.term(self.u[1], k);
            }
        }
        true
    }
    /// Two zero-volt sources (SPICE's ammeters); the sum is left to the reader.
    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        let names: Vec<String> = self.ports.iter().map(|&p| w.node(p)).collect();
        let mouth = w.voltage_source(&names[0], &names[1], "0");
        let nose = w.voltage_source(&names[2], &names[3], "0");
        w.measure("mouth_flow", format!("i({mouth})"));
        w.measure("nose_flow", format!("i({nose})"));
        true
    }
}
