//! The floor reference: a hand-written trapezoidal sweep of the same 44-section
//! /ɑ/ tract as `graphs/vowel_a_tract.ron` (Π sections, viscous and thermal
//! losses, yielding walls with stiffness, Flanagan radiation, the same Rosenberg source).
//! Every branch is a Norton companion; the constant tridiagonal nodal matrix is
//! eliminated once and each step is one forward and one backward sweep — close
//! to the least work a tube of N sections needs. The bench first checks that it
//! reproduces phonate's lip flow sample by sample (1e-9 relative), so the two
//! timings are of the same computation.

use criterion::{criterion_group, criterion_main, Criterion};
use phonate_core::circuit::Circuit;
use phonate_core::transient::Transient;
use phonate_core::{Graph, LoadOptions, PhysicalConstants};
use phonate_nodes::radiation::flanagan::flanagan_values;
use phonate_nodes::tract::{build_ladder, parse_area_file, Losses, SectionTopology, WallSpec};

struct Ladder {
    dt: f64,
    n: usize,
    // Series branches k = 0..n-1 between nodes k and k+1.
    g_s: Vec<f64>,
    a_s: Vec<f64>,
    k_s: Vec<f64>,
    i_s: Vec<f64>,
    v_s: Vec<f64>,
    // Shunts at nodes 0..=n: capacitor, conductance, wall (series R-L-C to ground).
    gc: Vec<f64>,
    ic: Vec<f64>,
    vc: Vec<f64>,
    gw: Vec<f64>,
    aw: Vec<f64>,
    kw: Vec<f64>,
    qcw: Vec<f64>,
    iw: Vec<f64>,
    qw: Vec<f64>,
    // Radiation: R_r parallel L_r at node n.
    r_rad: f64,
    gl: f64,
    il: f64,
    // Thomas factors and work.
    w: Vec<f64>,
    inv_d: Vec<f64>,
    sup: Vec<f64>,
    b: Vec<f64>,
    p: Vec<f64>,
    step: u64,
}

/// Series R-L trapezoidal companion: i_n = g·v_n + h, g = 1/(2L/dt + R),
/// h = g·(v_{n−1} + (2L/dt − R)·i_{n−1}).
fn rl(r: f64, l: f64, dt: f64) -> (f64, f64) {
    let a = 2.0 * l / dt + r;
    (1.0 / a, (2.0 * l / dt - r) / a)
}

/// Series R-L-C (elastance E = 1/C, charge q) trapezoidal companion:
/// i_n = g·v_n + h, g = 1/(2L/dt + R + E·dt/2),
/// h = g·(v_{n−1} + (2L/dt − R − E·dt/2)·i_{n−1} − 2E·q_{n−1}); returns (g, a, qc)
/// with h = g·v_{n−1} + a·i_{n−1} + qc·q_{n−1}.
fn rlc(r: f64, l: f64, e: f64, dt: f64) -> (f64, f64, f64) {
    let g = 1.0 / (2.0 * l / dt + r + 0.5 * e * dt);
    (g, g * (2.0 * l / dt - r - 0.5 * e * dt), -2.0 * g * e)
}

impl Ladder {
    fn new(k: &PhysicalConstants, dt: f64) -> Ladder {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let path = root.join("data/story1996_letalker_44sections.csv");
        let (lengths, areas) = parse_area_file(&path, &std::fs::read_to_string(&path).unwrap(), Some("aa"), None).unwrap();
        let losses = Losses { viscous: true, thermal: true, wall: Some(WallSpec { mass_g_cm2: 1.5, resistance_dyn_s_cm3: 1060.0, stiffness_dyn_cm3: 33300.0 }), loss_frequency_hz: 1000.0, shape_factor: 1.0 };
        let spec = build_ladder(k, &losses, SectionTopology::Pi, &lengths, &areas);
        let n = spec.series.len();
        let (r_rad, l_rad) = flanagan_values(k, areas[n - 1]);
        let mut lad = Ladder {
            dt,
            n,
            g_s: vec![0.0; n],
            a_s: vec![0.0; n],
            k_s: vec![0.0; n],
            i_s: vec![0.0; n],
            v_s: vec![0.0; n],
            gc: vec![0.0; n + 1],
            ic: vec![0.0; n + 1],
            vc: vec![0.0; n + 1],
            gw: vec![0.0; n + 1],
            aw: vec![0.0; n + 1],
            kw: vec![0.0; n + 1],
            qcw: vec![0.0; n + 1],
            iw: vec![0.0; n + 1],
            qw: vec![0.0; n + 1],
            r_rad,
            gl: dt / (2.0 * l_rad),
            il: 0.0,
            w: vec![0.0; n + 1],
            inv_d: vec![0.0; n + 1],
            sup: vec![0.0; n + 1],
            b: vec![0.0; n + 1],
            p: vec![0.0; n + 1],
            step: 0,
        };
        let mut diag = vec![0.0; n + 1];
        for (kk, s) in spec.series.iter().enumerate() {
            let (g, a) = rl(s.r, s.l, dt);
            lad.g_s[kk] = g;
            lad.a_s[kk] = a;
            lad.k_s[kk] = g;
            diag[kk] += g;
            diag[kk + 1] += g;
            lad.sup[kk] = -g;
        }
        for (j, sh) in spec.shunts.iter().enumerate() {
            lad.gc[j] = 2.0 * sh.c / dt;
            diag[j] += lad.gc[j] + sh.g;
            let wall = sh.wall.as_ref().unwrap();
            let (g, a, qc) = rlc(wall.r, wall.l, wall.elastance, dt);
            lad.gw[j] = g;
            lad.aw[j] = a;
            lad.kw[j] = g;
            lad.qcw[j] = qc;
            diag[j] += g;
        }
        diag[n] += 1.0 / r_rad + lad.gl;
        // Thomas elimination of the constant matrix (sub = sup, symmetric).
        lad.inv_d[0] = 1.0 / diag[0];
        for (j, &d) in diag.iter().enumerate().take(n + 1).skip(1) {
            lad.w[j] = lad.sup[j - 1] * lad.inv_d[j - 1];
            lad.inv_d[j] = 1.0 / (d - lad.w[j] * lad.sup[j - 1]);
        }
        lad
    }

    fn source(&self, t: f64) -> f64 {
        let ramp = if t < 0.01 { 0.5 * (1.0 - (std::f64::consts::PI * t / 0.01).cos()) } else { 1.0 };
        let period = 1.0 / 120.0;
        ramp * 500.0 * phonate_nodes::sources::rosenberg(phonate_nodes::sources::phase_in_period(t, period), period, 0.6, 2.0)
    }

    /// One trapezoidal step; returns the lip volume velocity.
    fn step(&mut self) -> f64 {
        let n = self.n;
        let t = self.step as f64 * self.dt;
        self.step += 1;
        // History sources (h of every companion) into the right-hand side.
        for j in 0..=n {
            // Capacitor: i = gc·v + hc, hc = −gc·v_prev − i_prev; wall: i = gw·v + hw.
            let hc = -self.gc[j] * self.vc[j] - self.ic[j];
            let hw = self.kw[j] * self.vc[j] + self.aw[j] * self.iw[j] + self.qcw[j] * self.qw[j];
            self.b[j] = -hc - hw;
        }
        for k in 0..n {
            let h = self.k_s[k] * self.v_s[k] + self.a_s[k] * self.i_s[k];
            self.b[k] -= h;
            self.b[k + 1] += h;
        }
        let hl = self.il + self.gl * self.vc[n];
        self.b[n] -= hl;
        self.b[0] += self.source(t);
        // Sweeps.
        for j in 1..=n {
            self.b[j] -= self.w[j] * self.b[j - 1];
        }
        self.p[n] = self.b[n] * self.inv_d[n];
        for j in (0..n).rev() {
            self.p[j] = (self.b[j] - self.sup[j] * self.p[j + 1]) * self.inv_d[j];
        }
        // Update the companions' states.
        for j in 0..=n {
            let v = self.p[j];
            let hc = -self.gc[j] * self.vc[j] - self.ic[j];
            self.ic[j] = self.gc[j] * v + hc;
            let hw = self.kw[j] * self.vc[j] + self.aw[j] * self.iw[j] + self.qcw[j] * self.qw[j];
            let i_prev = self.iw[j];
            self.iw[j] = self.gw[j] * v + hw;
            self.qw[j] += 0.5 * self.dt * (self.iw[j] + i_prev);
        }
        for k in 0..n {
            let v = self.p[k] - self.p[k + 1];
            let h = self.k_s[k] * self.v_s[k] + self.a_s[k] * self.i_s[k];
            self.i_s[k] = self.g_s[k] * v + h;
            self.v_s[k] = v;
        }
        self.il = self.gl * self.p[n] + hl;
        self.vc.copy_from_slice(&self.p);
        self.p[n] / self.r_rad + self.il
    }
}

fn benches(c: &mut Criterion) {
    phonate_nodes::link();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let g = Graph::load(&root.join("graphs/vowel_a_tract.ron"), &LoadOptions::default()).unwrap();
    let mut t = Transient::new(Circuit::build(&g).unwrap()).unwrap();
    let mut lad = Ladder::new(&g.constants, 1.0 / g.solver.sample_rate_hz);
    // Same computation: lip flow sample by sample.
    let mut worst: f64 = 0.0;
    let mut peak: f64 = 0.0;
    for _ in 0..4000 {
        t.step().unwrap();
        let ours = t.probe_values()[1];
        let floor = lad.step();
        worst = worst.max((ours - floor).abs());
        peak = peak.max(ours.abs());
    }
    assert!(worst <= 1e-9 * peak, "hand ladder differs from phonate: {worst} of {peak}");
    eprintln!("ladder floor reproduces phonate's lip flow to {:.1e} of its peak", worst / peak);
    c.bench_function("floor/hand_ladder_vowel_a", |b| b.iter(|| lad.step()));
    c.bench_function("floor/phonate_vowel_a", |b| b.iter(|| t.step().unwrap()));
}

criterion_group!(name = floor; config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3)); targets = benches);
criterion_main!(floor);
