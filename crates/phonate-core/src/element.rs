//! The runtime side of a node: an [`Element`] declares its unknowns and matrix
//! entries once ([`Setup`]) and afterwards only adds values through the handles it
//! kept (two-phase stamping, as in SPICE-family simulators).
//!
//! The system is a differential-algebraic equation in residual form
//! `F(x, t) + d/dt Q(x) = b(t)`, one row per unknown. Elements give their
//! algebraic terms F, their storage terms Q and the Jacobians dF/dx, dQ/dx
//! (Xyce's split); the solver owns the integrator and never tells an element which
//! method runs. Linear elements stamp constant matrices G = dF/dx and C = dQ/dx
//! once; nonlinear elements are loaded at every Newton iteration.
//!
//! Unknown 0 is the pressure reference (ground, the atmosphere): it always reads 0
//! and every write to its row or column lands in a trash slot, so elements never
//! branch on ground.

use crate::constants::PhysicalConstants;

/// An unknown of the system and the row of its equation: a node pressure
/// (dyn/cm²), a branch volume velocity (cm³/s) or a mechanical state.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Unknown(pub(crate) u32);

impl Unknown {
    /// The pressure reference (the atmosphere).
    pub const GROUND: Unknown = Unknown(0);
    pub fn is_ground(self) -> bool {
        self.0 == 0
    }
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A matrix entry (row, column) declared at setup; values are added through it.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Entry(pub(crate) u32);

/// The four entries of a two-terminal branch between unknowns `a` and `b`.
#[derive(Copy, Clone, Debug)]
pub struct Pair {
    pub aa: Entry,
    pub ab: Entry,
    pub ba: Entry,
    pub bb: Entry,
}

/// What an unknown measures; sets its Newton tolerance scale and its unit.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum Quantity {
    /// Pressure, dyn/cm².
    Pressure,
    /// Volume velocity, cm³/s.
    Flow,
    /// Rate of change of volume velocity, cm³/s².
    FlowRate,
    /// Displacement, cm.
    Displacement,
    /// Velocity, cm/s.
    Velocity,
    /// Volume (a wall's volume displacement), cm³.
    Volume,
}

impl Quantity {
    /// Typical magnitude, used as the absolute part of the Newton tolerance.
    pub fn scale(self) -> f64 {
        match self {
            Quantity::Pressure => 1e3,
            Quantity::Flow => 1e2,
            Quantity::FlowRate => 1e6,
            Quantity::Displacement => 1e-2,
            Quantity::Velocity => 1e1,
            // A wall patch moves ~1e-3 cm³ at F1 (U_w of a few cm³/s).
            Quantity::Volume => 1e-3,
        }
    }
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Pressure => "dyn_cm2",
            Quantity::Flow => "cm3_s",
            Quantity::FlowRate => "cm3_s2",
            Quantity::Displacement => "cm",
            Quantity::Velocity => "cm_s",
            Quantity::Volume => "cm3",
        }
    }
}

#[derive(Clone, Debug)]
pub(crate) struct UnknownInfo {
    pub name: String,
    pub element: Option<usize>,
    pub quantity: Quantity,
}

/// Declarations made by one element at build time.
pub struct Setup<'a> {
    pub(crate) element_idx: usize,
    pub(crate) ports: &'a [Unknown],
    pub(crate) unknowns: &'a mut Vec<UnknownInfo>,
    pub(crate) entries: &'a mut Vec<(Unknown, Unknown)>,
    pub(crate) nonlinear_entries: &'a mut Vec<u32>,
    pub(crate) nonlinear: bool,
    pub(crate) constants: &'a PhysicalConstants,
}

impl Setup<'_> {
    /// The pressure unknown at the element's port `i` (in [`crate::NodeInfo::ports`] order).
    pub fn port(&self, i: usize) -> Unknown {
        self.ports[i]
    }
    pub fn n_ports(&self) -> usize {
        self.ports.len()
    }
    /// A new internal unknown with its own equation row.
    pub fn unknown(&mut self, name: impl Into<String>, quantity: Quantity) -> Unknown {
        let u = Unknown(self.unknowns.len() as u32);
        self.unknowns.push(UnknownInfo { name: name.into(), element: Some(self.element_idx), quantity });
        u
    }
    /// Declares the matrix entry (row, col); ground rows and columns go to the trash slot.
    pub fn entry(&mut self, row: Unknown, col: Unknown) -> Entry {
        let e = Entry(self.entries.len() as u32);
        self.entries.push((row, col));
        if self.nonlinear {
            self.nonlinear_entries.push(e.0);
        }
        e
    }
    /// Declares an entry of the constant part, for a nonlinear element's
    /// linear terms (a KCL ±U, a kinematic dx/dt − v): its values go through
    /// [`Element::stamp_linear`], never through [`Element::load`]. The fast
    /// path's port space is the rows of the other entries, so every linear
    /// term declared here makes it smaller.
    pub fn linear_entry(&mut self, row: Unknown, col: Unknown) -> Entry {
        let e = Entry(self.entries.len() as u32);
        self.entries.push((row, col));
        e
    }
    /// The four entries of a branch between `a` and `b`.
    pub fn pair(&mut self, a: Unknown, b: Unknown) -> Pair {
        Pair { aa: self.entry(a, a), ab: self.entry(a, b), ba: self.entry(b, a), bb: self.entry(b, b) }
    }
    pub fn constants(&self) -> &PhysicalConstants {
        self.constants
    }
}

/// Constant linear stamps: G = dF/dx and C = dQ/dx.
pub struct LinearStamp<'a> {
    pub(crate) pos: &'a [u32],
    pub(crate) g: &'a mut [f64],
    pub(crate) c: &'a mut [f64],
}

impl LinearStamp<'_> {
    pub fn g(&mut self, e: Entry, v: f64) {
        self.g[self.pos[e.0 as usize] as usize] += v;
    }
    pub fn c(&mut self, e: Entry, v: f64) {
        self.c[self.pos[e.0 as usize] as usize] += v;
    }
    /// A conductance `g` between the two unknowns of `p` (KCL rows).
    pub fn pair_g(&mut self, p: &Pair, g: f64) {
        self.g(p.aa, g);
        self.g(p.ab, -g);
        self.g(p.ba, -g);
        self.g(p.bb, g);
    }
    /// A compliance `c` between the two unknowns of `p`.
    pub fn pair_c(&mut self, p: &Pair, c: f64) {
        self.c(p.aa, c);
        self.c(p.ab, -c);
        self.c(p.ba, -c);
        self.c(p.bb, c);
    }
}

/// Time-dependent sources b(t) on the right-hand side.
pub struct Excite<'a> {
    pub(crate) t_s: f64,
    pub(crate) dt_s: f64,
    pub(crate) b: &'a mut [f64],
    /// 1: `b` is indexed by unknown. W: `b` is a batch's interleaved
    /// right-hand sides (unknowns 1..n, W values each) and this lane's
    /// value of unknown i is at (i − 1)·W + `lane`; ground takes nothing.
    pub(crate) stride: usize,
    pub(crate) lane: usize,
}

impl<'a> Excite<'a> {
    /// Sources into `b`, indexed by unknown (ground's entry is the caller's to clear).
    pub(crate) fn new(t_s: f64, dt_s: f64, b: &'a mut [f64]) -> Excite<'a> {
        Excite { t_s, dt_s, b, stride: 1, lane: 0 }
    }
}

impl Excite<'_> {
    pub fn t_s(&self) -> f64 {
        self.t_s
    }
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }
    pub fn add(&mut self, row: Unknown, v: f64) {
        let i = row.index();
        if self.stride == 1 {
            self.b[i] += v;
        } else if i > 0 {
            self.b[(i - 1) * self.stride + self.lane] += v;
        }
    }
}

/// One Newton evaluation of a nonlinear element at the current iterate.
pub struct Load<'a> {
    pub(crate) x: &'a [f64],
    pub(crate) t_s: f64,
    pub(crate) pos: &'a [u32],
    pub(crate) f: &'a mut [f64],
    pub(crate) q: &'a mut [f64],
    pub(crate) df: &'a mut [f64],
    pub(crate) dq: &'a mut [f64],
}

impl Load<'_> {
    pub fn x(&self, u: Unknown) -> f64 {
        self.x[u.index()]
    }
    pub fn t_s(&self) -> f64 {
        self.t_s
    }
    /// Adds to the algebraic term F of `row`.
    pub fn f(&mut self, row: Unknown, v: f64) {
        self.f[row.index()] += v;
    }
    /// Adds to the storage term Q of `row`.
    pub fn q(&mut self, row: Unknown, v: f64) {
        self.q[row.index()] += v;
    }
    /// Adds to dF/dx at `e`.
    pub fn df(&mut self, e: Entry, v: f64) {
        self.df[self.pos[e.0 as usize] as usize] += v;
    }
    /// Adds to dQ/dx at `e`.
    pub fn dq(&mut self, e: Entry, v: f64) {
        self.dq[self.pos[e.0 as usize] as usize] += v;
    }
    /// Adds `df` to dF/dx and `dq` to dQ/dx at `e`, as `df` then `dq` would,
    /// with one look-up of the entry's position.
    pub fn df_dq(&mut self, e: Entry, df: f64, dq: f64) {
        let p = self.pos[e.0 as usize] as usize;
        self.df[p] += df;
        self.dq[p] += dq;
    }
}

/// The state of the whole system at one instant, for outputs and step acceptance.
pub struct View<'a> {
    pub(crate) x: &'a [f64],
    pub(crate) t_s: f64,
    /// 1: `x` is indexed by unknown. W: `x` is a batch's interleaved
    /// solutions (unknowns 1..n, W values each), this lane's at `lane`.
    pub(crate) stride: usize,
    pub(crate) lane: usize,
}

impl<'a> View<'a> {
    pub fn new_for_tests(x: &'a [f64], t_s: f64) -> Self {
        View::new(x, t_s)
    }
    /// `x` indexed by unknown (ground at 0).
    pub(crate) fn new(x: &'a [f64], t_s: f64) -> Self {
        View { x, t_s, stride: 1, lane: 0 }
    }
    pub fn x(&self, u: Unknown) -> f64 {
        let i = u.index();
        match (self.stride, i) {
            (1, _) => self.x[i],
            (_, 0) => 0.0,
            (w, _) => self.x[(i - 1) * w + self.lane],
        }
    }
    pub fn t_s(&self) -> f64 {
        self.t_s
    }
}

/// A complex number for AC stamps (re, im).
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct Complex {
    pub re: f64,
    pub im: f64,
}

/// Extra frequency-dependent admittance entries for AC analysis.
pub struct AcStamp<'a> {
    pub(crate) omega: f64,
    pub(crate) pos: &'a [u32],
    pub(crate) vals: &'a mut [faer::c64],
}

impl AcStamp<'_> {
    /// Angular frequency ω, rad/s.
    pub fn omega(&self) -> f64 {
        self.omega
    }
    pub fn add(&mut self, e: Entry, v: Complex) {
        let p = self.pos[e.0 as usize] as usize;
        self.vals[p] += faer::c64::new(v.re, v.im);
    }
}

/// The output of an element as a linear combination of unknowns, for AC analysis.
pub struct AcOutput<'a> {
    pub(crate) omega: f64,
    pub(crate) terms: &'a mut Vec<(Unknown, Complex)>,
}

impl AcOutput<'_> {
    pub fn omega(&self) -> f64 {
        self.omega
    }
    pub fn term(&mut self, u: Unknown, coefficient: Complex) {
        self.terms.push((u, coefficient));
    }
}

/// How an output is computed from the solution.
#[derive(Clone, Debug, PartialEq)]
pub enum OutputKind {
    /// Read directly from the solution at each sample.
    Instant,
    /// `scale` × the time derivative of output `of` (backward difference at the
    /// sample rate), e.g. the radiated pressure from the lip volume velocity.
    Derivative { of: usize, scale: f64 },
}

/// A named quantity an element can report as a probe.
#[derive(Clone, Debug)]
pub struct OutputInfo {
    pub name: &'static str,
    /// Unit as it appears in column names, e.g. `cm3_s`.
    pub unit: &'static str,
    pub kind: OutputKind,
    /// Whether the output is sound (written as a WAV when probed).
    pub audio: bool,
}

impl OutputInfo {
    pub fn instant(name: &'static str, unit: &'static str) -> Self {
        OutputInfo { name, unit, kind: OutputKind::Instant, audio: false }
    }
}

/// A SPICE netlist writer for the linear part of the graph.
pub struct SpiceWriter<'a> {
    pub(crate) prefix: String,
    pub(crate) node_names: &'a [String],
    pub(crate) lines: &'a mut Vec<String>,
    pub(crate) measures: &'a mut Vec<(String, String)>,
    pub(crate) counter: usize,
    pub(crate) duration_s: f64,
}

impl SpiceWriter<'_> {
    /// The `.tran` stop time: a sampled source must cover it.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }
    /// The SPICE node name of a pressure unknown (`0` for ground).
    pub fn node(&self, u: Unknown) -> String {
        if u.is_ground() {
            "0".to_string()
        } else {
            self.node_names[u.index()].clone()
        }
    }
    /// A fresh internal node name private to this element.
    pub fn internal(&mut self, hint: &str) -> String {
        self.counter += 1;
        format!("{}_{}{}", self.prefix, hint, self.counter)
    }
    fn name(&mut self, letter: char) -> String {
        self.counter += 1;
        format!("{}{}_{}", letter, self.prefix, self.counter)
    }
    pub fn resistor(&mut self, a: &str, b: &str, ohms: f64) {
        let n = self.name('R');
        self.lines.push(format!("{n} {a} {b} {ohms:.17e}"));
    }
    pub fn inductor(&mut self, a: &str, b: &str, henry: f64) {
        let n = self.name('L');
        self.lines.push(format!("{n} {a} {b} {henry:.17e}"));
    }
    pub fn capacitor(&mut self, a: &str, b: &str, farad: f64) {
        let n = self.name('C');
        self.lines.push(format!("{n} {a} {b} {farad:.17e}"));
    }
    /// A current source pushing `spec` (a SPICE source description) into node `into`.
    pub fn current_source(&mut self, from: &str, into: &str, spec: &str) {
        let n = self.name('I');
        self.lines.push(format!("{n} {from} {into} {spec}"));
    }
    /// A voltage (pressure) source with `plus` at `spec` above `minus`.
    pub fn voltage_source(&mut self, plus: &str, minus: &str, spec: &str) -> String {
        let n = self.name('V');
        self.lines.push(format!("{n} {plus} {minus} {spec}"));
        n
    }
    /// Declares how output `output` of this element reads in ngspice (`i(Vx)`, `v(n)`).
    pub fn measure(&mut self, output: &str, expr: String) {
        self.measures.push((format!("{}.{}", self.prefix, output), expr));
    }
    pub fn comment(&mut self, text: &str) {
        self.lines.push(format!("* {text}"));
    }
}

/// A new value of a field that follows a contour, applied in the parameter
/// phase at the start of a step (before the sources): one number for a scalar
/// field, one per element for an array field.
pub struct ParamUpdate<'a> {
    pub(crate) field: &'a str,
    pub(crate) value: &'a [f64],
}

impl<'a> ParamUpdate<'a> {
    pub fn new(field: &'a str, value: &'a [f64]) -> Self {
        ParamUpdate { field, value }
    }
    pub fn field(&self) -> &str {
        self.field
    }
    pub fn value(&self) -> &[f64] {
        self.value
    }
    /// The value of a scalar field.
    pub fn scalar(&self) -> f64 {
        self.value[0]
    }
}

/// What a parameter change touched.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ParamEffect {
    /// Only what the element computes at each step (its sources, its
    /// nonlinear load, its derived constants): the matrix is unchanged.
    Local,
    /// The values [`Element::stamp_linear`] writes (a section's R, L, C, G,
    /// a radiation load's R and L): the solver stamps G and C again and
    /// refactors numerically on the same pattern. An element returns it
    /// only from a field whose change can reach its linear stamps.
    Linear,
}

impl ParamEffect {
    /// The effect of two changes together.
    pub fn and(self, other: ParamEffect) -> ParamEffect {
        if self == ParamEffect::Linear || other == ParamEffect::Linear {
            ParamEffect::Linear
        } else {
            ParamEffect::Local
        }
    }
}

/// One point of a contour, as [`Element::contour_point`] receives it at load.
pub enum ContourPoint<'a> {
    /// A number or an array of numbers, finite and inside the field's declared range.
    Numbers(&'a [f64]),
    /// Any other RON value (an area table's path as a string, a wall's
    /// struct), with the node's build context to resolve and read the files
    /// it names.
    Text(TextPoint<'a>),
}

/// A contour point written as RON text other than numbers.
pub struct TextPoint<'a> {
    pub(crate) text: &'a str,
    pub(crate) ctx: &'a crate::spec::BuildCtx<'a>,
}

impl<'a> TextPoint<'a> {
    pub fn text(&self) -> &str {
        self.text
    }
    /// The node's build context (paths resolve against the graph file).
    pub fn ctx(&self) -> &crate::spec::BuildCtx<'a> {
        self.ctx
    }
    /// The text as a value of the field's type, read as the graph file is
    /// (implicit `Some`).
    pub fn parse<T: serde::de::DeserializeOwned>(&self) -> Result<T, String> {
        crate::graph::ron_options().from_str(self.text).map_err(|e| format!("`{}`: {}", self.text, e.code))
    }
}

/// A runtime node: built from a [`crate::NodeSpec`], never serialized.
///
/// The stamping methods (`setup`, `stamp_linear`, `excite`, `load`,
/// `stamp_ac`, `netlist`) take one context argument, so new solver features
/// extend the contexts instead of breaking node crates; the outputs take an
/// index and a [`View`] (or an [`AcOutput`] context), and the lifecycle hooks
/// (`reset`, `is_nonlinear`, `transient_capable`) take none.
pub trait Element: Send {
    /// Declares unknowns and matrix entries; keeps the handles.
    fn setup(&mut self, s: &mut Setup);
    /// Constant G and C values of the linear part (called once per build).
    fn stamp_linear(&self, _s: &mut LinearStamp) {}
    /// Time-dependent sources at `ctx.t_s()`.
    fn excite(&self, _ctx: &mut Excite) {}
    /// Whether [`Element::load`] must run at every Newton iteration.
    fn is_nonlinear(&self) -> bool {
        false
    }
    /// Applies a new value of a field its kind declares `varies` (the
    /// parameter phase): the element recomputes what it derives from the
    /// field. The value was checked against the field's range at load.
    fn set_param(&mut self, u: &ParamUpdate) -> Result<ParamEffect, String> {
        Err(format!("`{}` cannot follow a contour", u.field))
    }
    /// The numbers one contour point of `field` stands for, as
    /// [`Element::set_param`] will receive them, checked against the built
    /// element at load (an area array's length against the section count; an
    /// area table read and resampled onto the sections). The default takes
    /// numbers as they are and nothing else.
    fn contour_point(&self, field: &str, point: ContourPoint) -> Result<Vec<f64>, String> {
        match point {
            ContourPoint::Numbers(v) => Ok(v.to_vec()),
            ContourPoint::Text(t) => Err(format!("`{}` is not a number or an array of numbers, which is what `{field}` takes", t.text)),
        }
    }
    /// The cross-sectional area this element offers at `port` now, cm²
    /// (tubes only): after a change of its linear stamps the solver hands it
    /// to the other elements of the junction ([`Element::set_adjacent_area`]).
    fn port_area_cm2(&self, _port: usize) -> Option<f64> {
        None
    }
    /// The tubes across the junction of `port` now offer `area_cm2` in all
    /// (summed at a junction of three or more ports: `graph/adjacency.rs`;
    /// the lip area a radiation load takes, the inlet area of a glottis). An
    /// element that took that area from its own field, or never reads one,
    /// keeps what it has.
    fn set_adjacent_area(&mut self, _port: usize, _area_cm2: f64) -> ParamEffect {
        ParamEffect::Local
    }
    /// (field, message) for values the element read from a file the graph
    /// names that lie outside the physiological range its kind declares
    /// (`typical`): warnings, never refusals. Values written in the graph
    /// itself are checked from the spec (`NodeSpec::typical_warnings`).
    fn file_warnings(&self) -> Vec<(&'static str, String)> {
        Vec::new()
    }
    /// Nonlinear terms and their Jacobians at the current iterate. F and Q go
    /// only to rows that hold an entry declared with [`Setup::entry`]; terms
    /// on [`Setup::linear_entry`] entries belong in `stamp_linear`.
    fn load(&self, _ctx: &mut Load) {}
    /// Called once per accepted time step (lagged state such as contact flags).
    fn accept(&mut self, _view: &View) {}
    /// Returns lagged state to its initial value before a new run.
    fn reset(&mut self) {}
    /// Whether the element can run in the time domain (an AC-only reference load cannot).
    fn transient_capable(&self) -> bool {
        true
    }
    /// Frequency-dependent admittance added to G + jωC in AC analysis.
    fn stamp_ac(&self, _s: &mut AcStamp) {}
    /// The outputs a probe may name.
    fn outputs(&self) -> Vec<OutputInfo> {
        Vec::new()
    }
    /// Value of an [`OutputKind::Instant`] output.
    fn output(&self, _idx: usize, _view: &View) -> f64 {
        f64::NAN
    }
    /// An output as a linear combination of unknowns (AC); false when not linear.
    fn ac_output(&self, _idx: usize, _ctx: &mut AcOutput) -> bool {
        false
    }
    /// Energy stored in the element, erg (for conservation tests).
    fn stored_energy(&self, _view: &View) -> f64 {
        0.0
    }
    /// Facts about the built element for summary.json (e.g. the geometry source);
    /// a value that reads as a number, a boolean or a `[..]` list of numbers is
    /// written there as a JSON number, boolean or array, anything else as a string.
    fn metadata(&self) -> Vec<(&'static str, String)> {
        Vec::new()
    }
    /// Writes the element as SPICE lines; false when it has no linear netlist form.
    fn netlist(&self, _w: &mut SpiceWriter) -> bool {
        false
    }
}
