//! AC (small-signal, frequency-domain) analysis of the same circuit: the
//! admittance matrix Y(ω) = G + jωC (plus frequency-dependent AC stamps) is
//! solved for a unit volume velocity injected at the input port.
//!
//! The input node's own element is removed (it becomes the ideal unit source),
//! other independent sources are zeroed by superposition (pressure sources become
//! shorts, flow sources opens), and nonlinear elements are linearized at rest.

use faer::c64;
use faer::sparse::linalg::lu as splu;

use crate::circuit::Circuit;
use crate::element::{AcOutput, AcStamp, Complex, LinearStamp, Load, Unknown};
use crate::error::SimError;
use crate::transient::linear_solver::SparseLu;

/// Where the unit source goes and what is measured.
#[derive(Clone, Debug)]
pub struct AcPorts {
    /// Element whose port receives the unit volume velocity (its own stamp is removed).
    pub input_element: usize,
    /// Element and output index measured.
    pub output_element: usize,
    pub output: usize,
}

/// The port of `element` that receives the AC input: its port named `out`, else its last port.
pub fn input_port(circuit: &Circuit, element: usize) -> Unknown {
    let ports = &circuit.element_ports[element];
    let names = circuit.port_names(element);
    let i = names.iter().position(|n| *n == "out").unwrap_or(ports.len() - 1);
    ports[i]
}

/// Transfer function (output per unit input volume velocity) at each frequency.
pub fn transfer(circuit: &Circuit, ports: &AcPorts, f_hz: &[f64]) -> Result<Vec<Complex>, SimError> {
    let n = circuit.unknowns.len();
    let nnz = circuit.nnz();
    let mut g = vec![0.0; nnz + 1];
    let mut c = vec![0.0; nnz + 1];
    for (i, el) in circuit.elements.iter().enumerate() {
        if i != ports.input_element {
            el.stamp_linear(&mut LinearStamp { pos: &circuit.pos, g: &mut g, c: &mut c });
        }
    }
    // Nonlinear elements: Jacobians at the zero (rest) state.
    let x0 = vec![0.0; n];
    let (mut f, mut q) = (vec![0.0; n], vec![0.0; n]);
    let (mut df, mut dq) = (vec![0.0; nnz + 1], vec![0.0; nnz + 1]);
    for &e in &circuit.nonlinear_elements {
        if e != ports.input_element {
            let mut ctx = Load { x: &x0, t_s: 0.0, pos: &circuit.pos, f: &mut f, q: &mut q, df: &mut df, dq: &mut dq };
            circuit.elements[e].load(&mut ctx);
        }
    }
    // The removed element's internal unknowns are decoupled with a unit diagonal.
    let mut decouple = Vec::new();
    for (u, info) in circuit.unknowns.iter().enumerate().skip(1) {
        if info.element == Some(ports.input_element) {
            let k = circuit.value_rc.binary_search_by_key(&(u as u32, u as u32), |&(r, cc)| (cc, r)).expect("diagonal in pattern");
            decouple.push(k);
        }
    }
    let input = input_port(circuit, ports.input_element);
    if input.is_ground() {
        return Err(SimError::Unsupported("the AC input port is connected to ground".into()));
    }
    // The same symbolic analysis as the transient's, on complex values.
    let mut lu = SparseLu::<c64>::new(&circuit.col_ptr, &circuit.row_idx)
        .map_err(|e| SimError::AcFailed { f_hz: 0.0, detail: format!("the sparsity pattern could not be factored ({e:?})") })?;
    let mut numeric = splu::NumericLu::<usize, c64>::new();
    let mut vals = vec![c64::new(0.0, 0.0); nnz + 1];
    let mut x = vec![c64::new(0.0, 0.0); n - 1];
    let mut terms = Vec::new();
    let mut out = Vec::with_capacity(f_hz.len());
    for &f in f_hz {
        let omega = 2.0 * std::f64::consts::PI * f;
        for k in 0..=nnz {
            vals[k] = c64::new(g[k] + df[k], omega * (c[k] + dq[k]));
        }
        for (i, el) in circuit.elements.iter().enumerate() {
            if i != ports.input_element {
                el.stamp_ac(&mut AcStamp { omega, pos: &circuit.pos, vals: &mut vals });
            }
        }
        for &k in &decouple {
            vals[k] = c64::new(1.0, 0.0);
        }
        lu.factor(&mut numeric, &circuit.col_ptr, &circuit.row_idx, &vals[..nnz])
            .map_err(|e| SimError::AcFailed { f_hz: f, detail: format!("the matrix is singular ({e:?})") })?;
        x.iter_mut().for_each(|v| *v = c64::new(0.0, 0.0));
        x[input.index() - 1] = c64::new(1.0, 0.0);
        lu.solve(&numeric, &mut x);
        terms.clear();
        let ok = circuit.elements[ports.output_element].ac_output(ports.output, &mut AcOutput { omega, terms: &mut terms });
        if !ok {
            return Err(SimError::Unsupported(format!(
                "output `{}` of node `{}` has no linear AC form",
                circuit.elements[ports.output_element].outputs()[ports.output].name,
                circuit.element_names[ports.output_element]
            )));
        }
        let mut h = c64::new(0.0, 0.0);
        for (u, co) in &terms {
            if !u.is_ground() {
                h += x[u.index() - 1] * c64::new(co.re, co.im);
            }
        }
        if !(h.re.is_finite() && h.im.is_finite()) {
            return Err(SimError::AcFailed { f_hz: f, detail: "the response is not finite (a field value may overflow: an area or length near 1e308, say)".into() });
        }
        out.push(Complex { re: h.re, im: h.im });
    }
    Ok(out)
}
