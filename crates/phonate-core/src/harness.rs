//! Access to one element of a built [`Circuit`] for conformance tests
//! (`phonate-testkit`): evaluate its `load` at any state, restamp its linear
//! and AC entries, and read the unknowns' typical scales, without running the
//! solver. Not used by the solver itself.
//!
//! States `x` are indexed by unknown, with index 0 the pressure reference
//! (ground); their length is `circuit.n_unknowns() + 1`.

use crate::circuit::Circuit;
use crate::element::{AcStamp, Complex, Excite, LinearStamp, Load};

/// Preallocated buffers for evaluating one element repeatedly. After
/// [`StampBuffers::new`], none of its methods allocates (so a counting allocator
/// around them measures the element alone).
pub struct StampBuffers {
    n: usize,
    /// F and Q of the last [`StampBuffers::load`], one value per unknown.
    pub f: Vec<f64>,
    pub q: Vec<f64>,
    /// dF/dx and dQ/dx of the last load, one value per stored matrix entry
    /// (plus the trash slot last).
    pub df: Vec<f64>,
    pub dq: Vec<f64>,
    /// G and C of the last [`StampBuffers::stamp_linear`], per stored entry.
    pub g: Vec<f64>,
    pub c: Vec<f64>,
    /// The right-hand side b(t) of the last [`StampBuffers::excite`].
    pub b: Vec<f64>,
    ac: Vec<faer::c64>,
}

impl StampBuffers {
    pub fn new(circuit: &Circuit) -> StampBuffers {
        let n = circuit.unknowns.len();
        let nnz = circuit.nnz();
        StampBuffers {
            n,
            f: vec![0.0; n],
            q: vec![0.0; n],
            df: vec![0.0; nnz + 1],
            dq: vec![0.0; nnz + 1],
            g: vec![0.0; nnz + 1],
            c: vec![0.0; nnz + 1],
            b: vec![0.0; n],
            ac: vec![faer::c64::new(0.0, 0.0); nnz + 1],
        }
    }

    /// Clears F, Q and the Jacobians, then calls `element`'s `load` at `x`.
    pub fn load(&mut self, circuit: &Circuit, element: usize, x: &[f64], t_s: f64) {
        assert_eq!(x.len(), self.n, "x has one value per unknown, ground first");
        self.f.iter_mut().chain(self.q.iter_mut()).chain(self.df.iter_mut()).chain(self.dq.iter_mut()).for_each(|v| *v = 0.0);
        let mut ctx = Load { x, t_s, pos: &circuit.pos, f: &mut self.f, q: &mut self.q, df: &mut self.df, dq: &mut self.dq };
        circuit.elements[element].load(&mut ctx);
        // Ground row and trash slot carry no equation.
        self.f[0] = 0.0;
        self.q[0] = 0.0;
    }

    /// Clears G and C, then calls `element`'s `stamp_linear`.
    pub fn stamp_linear(&mut self, circuit: &Circuit, element: usize) {
        self.g.iter_mut().chain(self.c.iter_mut()).for_each(|v| *v = 0.0);
        circuit.elements[element].stamp_linear(&mut LinearStamp { pos: &circuit.pos, g: &mut self.g, c: &mut self.c });
    }

    /// Clears b, then calls `element`'s `excite` at `t_s`.
    pub fn excite(&mut self, circuit: &Circuit, element: usize, t_s: f64, dt_s: f64) {
        self.b.iter_mut().for_each(|v| *v = 0.0);
        circuit.elements[element].excite(&mut Excite::new(t_s, dt_s, &mut self.b));
    }

    /// Clears the AC values, calls `element`'s `stamp_ac` at ω, and returns the
    /// sum of the absolute values it wrote (a cheap fingerprint of the stamp).
    pub fn stamp_ac(&mut self, circuit: &Circuit, element: usize, omega: f64) -> f64 {
        self.ac.iter_mut().for_each(|v| *v = faer::c64::new(0.0, 0.0));
        circuit.elements[element].stamp_ac(&mut AcStamp { omega, pos: &circuit.pos, vals: &mut self.ac });
        self.ac.iter().map(|v| v.re.abs() + v.im.abs()).sum()
    }

    /// The AC value at stored entry `k` of the last [`StampBuffers::stamp_ac`].
    pub fn ac_value(&self, k: usize) -> Complex {
        Complex { re: self.ac[k].re, im: self.ac[k].im }
    }
}

/// F, Q and dense Jacobians of one element at one state.
#[derive(Clone, Debug)]
pub struct ElementLoad {
    /// Number of unknowns including ground (index 0).
    pub n: usize,
    pub f: Vec<f64>,
    pub q: Vec<f64>,
    /// dF/dx, row-major n × n (row = equation, column = unknown); ground row and column are zero.
    pub df: Vec<f64>,
    pub dq: Vec<f64>,
}

impl ElementLoad {
    pub fn df_at(&self, row: usize, col: usize) -> f64 {
        self.df[row * self.n + col]
    }
    pub fn dq_at(&self, row: usize, col: usize) -> f64 {
        self.dq[row * self.n + col]
    }
}

/// Evaluates `element`'s `load` at `x` and returns F, Q and dense dF/dx, dQ/dx.
/// Entries the element wrote at ground rows or columns (the trash slot) are dropped.
pub fn load_element(circuit: &Circuit, element: usize, x: &[f64], t_s: f64) -> ElementLoad {
    let mut b = StampBuffers::new(circuit);
    b.load(circuit, element, x, t_s);
    let n = b.n;
    let mut df = vec![0.0; n * n];
    let mut dq = vec![0.0; n * n];
    for (k, &(r, c)) in circuit.value_rc.iter().enumerate() {
        df[r as usize * n + c as usize] += b.df[k];
        dq[r as usize * n + c as usize] += b.dq[k];
    }
    ElementLoad { n, f: b.f, q: b.q, df, dq }
}

/// The typical magnitude of every unknown (index 0, ground, is 1), in its unit:
/// the absolute part of the Newton tolerance, and a natural finite-difference scale.
pub fn unknown_scales(circuit: &Circuit) -> Vec<f64> {
    circuit.unknowns.iter().enumerate().map(|(i, u)| if i == 0 { 1.0 } else { u.quantity.scale() }).collect()
}

/// Names of the unknowns owned by `element` (its internal unknowns), with their indices.
pub fn element_unknowns(circuit: &Circuit, element: usize) -> Vec<(usize, String)> {
    circuit.unknowns.iter().enumerate().filter(|(_, u)| u.element == Some(element)).map(|(i, u)| (i, u.name.clone())).collect()
}

/// The (row, column) in unknown numbering of stored entry `k`.
pub fn entry_row_col(circuit: &Circuit, k: usize) -> (usize, usize) {
    let (r, c) = circuit.value_rc[k];
    (r as usize, c as usize)
}
