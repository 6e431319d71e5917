//! A lumped transmission-line ladder: series R-L branches between junctions and
//! shunt C, G and yielding-wall R_w-L_w-C_w branches from junctions to the
//! atmosphere (Childers Fig. A10.26/A10.27; Flanagan 1972 §3.8). Tube sections
//! and area-function tracts both expand into one of these.
//!
//! The wall's unknowns are its flow U_w and, when it has a stiffness or its
//! parameters follow a contour, its volume displacement ξ_w (dξ_w/dt = U_w),
//! with the stiffness as an elastance E_w = 1/C_w. A varying wall keeps ξ_w
//! even at E_w = 0, so the matrix pattern never depends on a value; a wall
//! without stiffness that never changes is R_w-L_w alone (its ξ_w would only
//! integrate U_w, a third more unknowns on a walled tract for nothing).
//!
//! A closed branch (a tube section of zero area, where the inertance ρl/A
//! is infinite, or a wall of zero area) is written with `l = ∞` and keeps its
//! entries: its row becomes U = 0. That is the limit of the branch row
//! multiplied by A^{3/2}/k_v (k_v·U + ρl·√A·dU/dt − A^{3/2}·Δp = 0 with the
//! viscous R = k_v/A^{3/2}) as A → 0, so the flow through a closing section
//! falls continuously to zero; without viscous loss the decision is the
//! same (a closed tube passes no volume velocity). Branches of finite
//! inertance are stamped as before, bit for bit.

use phonate_core::element::{Element, Entry, LinearStamp, OutputInfo, Quantity, Setup, SpiceWriter, Unknown, View, AcOutput, Complex};

/// A series branch between ladder nodes `from` and `to`: p_from − p_to = R·U + L·dU/dt;
/// `l = ∞` is a closed branch (U = 0).
#[derive(Clone, Debug)]
pub struct SeriesBranch {
    pub from: usize,
    pub to: usize,
    pub r: f64,
    pub l: f64,
}

/// A yielding-wall branch to the atmosphere: p = R_w·U_w + L_w·dU_w/dt + E_w·ξ_w,
/// dξ_w/dt = U_w; E_w = 1/C_w (dyn/cm⁵) is 0 for a wall without stiffness;
/// `l = ∞` is a wall of zero area (U_w = 0, ξ_w holds).
#[derive(Clone, Debug)]
pub struct WallBranch {
    pub r: f64,
    pub l: f64,
    pub elastance: f64,
}

/// Shunt elements at one ladder node.
#[derive(Clone, Debug, Default)]
pub struct Shunt {
    pub c: f64,
    pub g: f64,
    pub wall: Option<WallBranch>,
}

/// The ladder description: nodes 0 and `n_nodes − 1` are the ports `in` and `out`.
#[derive(Clone, Debug)]
pub struct LadderSpec {
    pub n_nodes: usize,
    pub series: Vec<SeriesBranch>,
    pub shunts: Vec<Shunt>,
    /// Walls carry the displacement ξ_w (a wall with stiffness, or one that
    /// may vary); false: R_w-L_w branches, whose elastance must stay 0.
    pub wall_displacement: bool,
}

struct SeriesHandles {
    u: Unknown,
    e_from_u: Entry,
    e_to_u: Entry,
    e_u_from: Entry,
    e_u_to: Entry,
    e_uu: Entry,
}

struct WallHandles {
    u: Unknown,
    e_p_u: Entry,
    e_u_p: Entry,
    e_uu: Entry,
    xi: Option<DisplacementHandles>,
}

struct DisplacementHandles {
    xi: Unknown,
    e_u_xi: Entry,
    e_xi_u: Entry,
    e_xi_xi: Entry,
}

/// The runtime ladder.
pub struct Ladder {
    pub spec: LadderSpec,
    nodes: Vec<Unknown>,
    series: Vec<SeriesHandles>,
    shunt_diag: Vec<Entry>,
    walls: Vec<Option<WallHandles>>,
}

impl Ladder {
    pub fn new(spec: LadderSpec) -> Ladder {
        Ladder { spec, nodes: Vec::new(), series: Vec::new(), shunt_diag: Vec::new(), walls: Vec::new() }
    }
    pub fn node(&self, i: usize) -> Unknown {
        self.nodes[i]
    }
}

impl Element for Ladder {
    fn setup(&mut self, s: &mut Setup) {
        let n = self.spec.n_nodes;
        self.nodes = (0..n)
            .map(|i| if i == 0 { s.port(0) } else if i == n - 1 { s.port(1) } else { s.unknown(format!("p[{i}]"), Quantity::Pressure) })
            .collect();
        for (k, b) in self.spec.series.iter().enumerate() {
            let u = s.unknown(format!("u[{k}]"), Quantity::Flow);
            let (f, t) = (self.nodes[b.from], self.nodes[b.to]);
            self.series.push(SeriesHandles { u, e_from_u: s.entry(f, u), e_to_u: s.entry(t, u), e_u_from: s.entry(u, f), e_u_to: s.entry(u, t), e_uu: s.entry(u, u) });
        }
        for (i, sh) in self.spec.shunts.iter().enumerate() {
            let p = self.nodes[i];
            self.shunt_diag.push(s.entry(p, p));
            let displacement = self.spec.wall_displacement;
            let w = sh.wall.as_ref().map(|_| {
                let u = s.unknown(format!("u_wall[{i}]"), Quantity::Flow);
                let xi = displacement.then(|| {
                    let xi = s.unknown(format!("xi_wall[{i}]"), Quantity::Volume);
                    DisplacementHandles { xi, e_u_xi: s.entry(u, xi), e_xi_u: s.entry(xi, u), e_xi_xi: s.entry(xi, xi) }
                });
                WallHandles { u, e_p_u: s.entry(p, u), e_u_p: s.entry(u, p), e_uu: s.entry(u, u), xi }
            });
            self.walls.push(w);
        }
    }

    fn stamp_linear(&self, s: &mut LinearStamp) {
        for (b, h) in self.spec.series.iter().zip(&self.series) {
            // KCL: U leaves `from`, enters `to`. Branch row: R·U + L·dU/dt − p_from + p_to = 0.
            s.g(h.e_from_u, 1.0);
            s.g(h.e_to_u, -1.0);
            if b.l.is_infinite() {
                // Closed (zero area): the row is U = 0, same entries.
                s.g(h.e_uu, 1.0);
                continue;
            }
            s.g(h.e_u_from, -1.0);
            s.g(h.e_u_to, 1.0);
            s.g(h.e_uu, b.r);
            s.c(h.e_uu, b.l);
        }
        for (i, sh) in self.spec.shunts.iter().enumerate() {
            s.g(self.shunt_diag[i], sh.g);
            s.c(self.shunt_diag[i], sh.c);
            if let (Some(w), Some(h)) = (&sh.wall, &self.walls[i]) {
                if w.l.is_infinite() {
                    // A wall of zero area moves no air: U_w = 0, and dξ_w/dt = U_w holds ξ_w.
                    s.g(h.e_p_u, 1.0);
                    s.g(h.e_uu, 1.0);
                    if let Some(d) = &h.xi {
                        s.g(d.e_xi_u, -1.0);
                        s.c(d.e_xi_xi, 1.0);
                    }
                    continue;
                }
                // Wall row: R_w·U_w + L_w·dU_w/dt + E_w·ξ_w − p = 0; displacement row: dξ_w/dt − U_w = 0.
                s.g(h.e_p_u, 1.0);
                s.g(h.e_u_p, -1.0);
                s.g(h.e_uu, w.r);
                s.c(h.e_uu, w.l);
                if let Some(d) = &h.xi {
                    s.g(d.e_u_xi, w.elastance);
                    s.g(d.e_xi_u, -1.0);
                    s.c(d.e_xi_xi, 1.0);
                }
            }
        }
    }

    fn outputs(&self) -> Vec<OutputInfo> {
        vec![
            OutputInfo::instant("pressure_in", "dyn_cm2"),
            OutputInfo::instant("pressure_out", "dyn_cm2"),
            OutputInfo::instant("flow_first", "cm3_s"),
            OutputInfo::instant("flow_last", "cm3_s"),
        ]
    }
    fn output(&self, idx: usize, v: &View) -> f64 {
        match idx {
            0 => v.x(self.nodes[0]),
            1 => v.x(self.nodes[self.nodes.len() - 1]),
            2 => v.x(self.series[0].u),
            _ => v.x(self.series[self.series.len() - 1].u),
        }
    }
    fn ac_output(&self, idx: usize, ctx: &mut AcOutput) -> bool {
        let u = match idx {
            0 => self.nodes[0],
            1 => self.nodes[self.nodes.len() - 1],
            2 => self.series[0].u,
            _ => self.series[self.series.len() - 1].u,
        };
        ctx.term(u, Complex { re: 1.0, im: 0.0 });
        true
    }

    fn stored_energy(&self, v: &View) -> f64 {
        let mut e = 0.0;
        // A closed branch carries no flow and stores nothing (∞·0 is not a number).
        for (b, h) in self.spec.series.iter().zip(&self.series).filter(|(b, _)| b.l.is_finite()) {
            e += 0.5 * b.l * v.x(h.u).powi(2);
        }
        for (i, sh) in self.spec.shunts.iter().enumerate() {
            e += 0.5 * sh.c * v.x(self.nodes[i]).powi(2);
            if let (Some(w), Some(h)) = (sh.wall.as_ref().filter(|w| w.l.is_finite()), &self.walls[i]) {
                e += 0.5 * w.l * v.x(h.u).powi(2) + h.xi.as_ref().map_or(0.0, |d| 0.5 * w.elastance * v.x(d.xi).powi(2));
            }
        }
        e
    }

    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        let names: Vec<String> = self.nodes.iter().enumerate().map(|(i, &u)| if i == 0 || i == self.nodes.len() - 1 { w.node(u) } else { w.internal("n") }).collect();
        // A closed branch is an open circuit: nothing is written for it.
        for b in self.spec.series.iter().filter(|b| b.l.is_finite()) {
            let (f, t) = (names[b.from].clone(), names[b.to].clone());
            if b.r > 0.0 {
                let mid = w.internal("s");
                w.resistor(&f, &mid, b.r);
                w.inductor(&mid, &t, b.l);
            } else {
                w.inductor(&f, &t, b.l);
            }
        }
        for (i, sh) in self.spec.shunts.iter().enumerate() {
            let p = names[i].clone();
            if sh.c > 0.0 {
                w.capacitor(&p, "0", sh.c);
            }
            if sh.g > 0.0 {
                w.resistor(&p, "0", 1.0 / sh.g);
            }
            if let Some(wall) = sh.wall.as_ref().filter(|w| w.l.is_finite()) {
                let m1 = w.internal("w");
                w.resistor(&p, &m1, wall.r);
                // SPICE has no zero elastance: a wall without stiffness is R-L to ground.
                if wall.elastance > 0.0 {
                    let m2 = w.internal("w");
                    w.inductor(&m1, &m2, wall.l);
                    w.capacitor(&m2, "0", 1.0 / wall.elastance);
                } else {
                    w.inductor(&m1, "0", wall.l);
                }
            }
        }
        true
    }
}
