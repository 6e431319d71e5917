//! The AC analysis of a graph: the transfer function from a unit volume
//! velocity driven into one node to one output, on a uniform frequency
//! grid, and its resonances with −3 dB bandwidths (phonate_analysis).

use phonate_core::ac::{self, AcPorts};
use phonate_core::circuit::Circuit;

use crate::Error;

/// The node driven by default: the glottis end (DESIGN.md).
pub const DEFAULT_INPUT: &str = "glottis";
/// The output measured by default: the radiated (lip) volume velocity.
pub const DEFAULT_OUTPUT: &str = "lips.flow";

/// The most frequencies one AC analysis evaluates.
pub const MAX_FREQUENCIES: usize = 1_000_000;

/// An AC response and its resonances.
pub struct AcOutputData {
    pub f_hz: Vec<f64>,
    pub magnitude_db: Vec<f64>,
    pub phase_rad: Vec<f64>,
    /// |H| as a ratio (the square root of the power that `magnitude_db` is 10·log10 of).
    pub magnitude: Vec<f64>,
    pub resonances: Vec<phonate_analysis::Resonance>,
}

/// Resolves the driven node and the measured output (a probe name or
/// NODE.OUTPUT) against a circuit; `None` takes the defaults.
pub fn resolve_ports(c: &Circuit, input: Option<&str>, output: Option<&str>) -> Result<AcPorts, Error> {
    let input = input.unwrap_or(DEFAULT_INPUT);
    let input_element = c.element_index(input).ok_or_else(|| Error::BadInput(format!("--input: no node `{input}`; nodes: {}", c.element_names().join(", "))))?;
    let output = output.unwrap_or(DEFAULT_OUTPUT);
    let (oe, oi) = if let Some(p) = c.probes.iter().find(|p| p.name == output) {
        (p.element, p.output)
    } else {
        let (node, out) = output.split_once('.').ok_or_else(|| Error::BadInput(format!("--output `{output}`: not a probe name nor NODE.OUTPUT")))?;
        let e = c.element_index(node).ok_or_else(|| Error::BadInput(format!("--output: no node `{node}`; nodes: {}", c.element_names().join(", "))))?;
        let outs = c.element(e).outputs();
        let i = outs
            .iter()
            .position(|o| o.name == out)
            .ok_or_else(|| Error::BadInput(format!("--output: node `{node}` has no output `{out}`; outputs: {}", outs.iter().map(|o| o.name).collect::<Vec<_>>().join(", "))))?;
        (e, i)
    };
    Ok(AcPorts { input_element, output_element: oe, output: oi })
}

/// The AC analysis on a uniform grid df..=f_max.
pub fn analyse(c: &Circuit, ports: &AcPorts, f_max_hz: f64, df_hz: f64) -> Result<AcOutputData, Error> {
    if !(f_max_hz > 0.0 && df_hz > 0.0 && df_hz < f_max_hz) {
        return Err(Error::BadInput(format!("need 0 < df-hz < f-max-hz, got {df_hz}, {f_max_hz}")));
    }
    // One complex sparse factorization per frequency: a million is minutes.
    let points = (f_max_hz / df_hz).floor();
    if points > MAX_FREQUENCIES as f64 {
        return Err(Error::BadInput(format!("--f-max-hz {f_max_hz} / --df-hz {df_hz} is {points:e} frequencies, more than {MAX_FREQUENCIES}; raise df-hz")));
    }
    let n = points as usize;
    let f: Vec<f64> = (1..=n).map(|i| i as f64 * df_hz).collect();
    let h = ac::transfer(c, ports, &f)?;
    let magnitude_db: Vec<f64> = h.iter().map(|z| 10.0 * (z.re * z.re + z.im * z.im).max(1e-300).log10()).collect();
    let magnitude = h.iter().map(|z| z.re.hypot(z.im)).collect();
    let phase_rad = h.iter().map(|z| z.im.atan2(z.re)).collect();
    let resonances = phonate_analysis::resonances(&f, &magnitude_db, 1.0);
    Ok(AcOutputData { f_hz: f, magnitude_db, phase_rad, magnitude, resonances })
}

/// `phonate ac` on a loaded graph: contours frozen at `at_s` (the transfer
/// function of that instant; 0 is where a run starts), then [`analyse`].
pub fn ac_at(g: &phonate_core::Graph, at_s: f64, input: Option<&str>, output: Option<&str>, f_max_hz: f64, df_hz: f64) -> Result<AcOutputData, Error> {
    if !(at_s.is_finite() && at_s >= 0.0) {
        return Err(Error::BadInput(format!("--at must be a time >= 0 s, got {at_s}")));
    }
    let mut c = Circuit::build(g)?;
    c.freeze_controls_at(at_s)?;
    let ports = resolve_ports(&c, input, output)?;
    analyse(&c, &ports, f_max_hz, df_hz)
}
