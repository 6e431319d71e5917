//! Vocal-tract tube sections and the area-function tract.
//!
//! Each section of length l and area A (perimeter S = 2·S_A·sqrt(πA)) has the
//! elements of Childers Fig. A10.27 (Flanagan 1972 §3.8; REFERENCE §6.1):
//! series L = ρl/A and R = (S·l/A²)·sqrt(ρμω/2) (viscous loss), shunt
//! C = A·l/(ρc²) and G = (η−1)·S·l/(ρc²)·sqrt(λω/(2·c_p·ρ)) (heat conduction), and a
//! yielding-wall branch. R and G are evaluated at one frequency
//! (`loss_frequency_hz`), as in time-domain synthesis (IF72 p.1243).
//!
//! Wall units, resolved: Childers writes R_w = b/(S²l), L_w = m/(S²l),
//! C_w = S²l/k, derived for m, b, k *per unit length* (A10.5.2.2.6), but tabulates
//! per-unit-area values (Fig. A10.25: 1.5 g/cm², 1600 dyn·s/cm³). With
//! per-unit-area parameters the force on a wall patch of area S·l is p·S·l, which
//! gives R_w = b/(S·l), L_w = m/(S·l), C_w = S·l/k (dyn·s/cm⁵, g/cm⁴, cm⁵/dyn:
//! REFERENCE §6.2, VocalTractLab TdsModel.cpp). phonate takes per-unit-area
//! values and uses the S·l form; the wall's own resonance is then
//! sqrt(k/m)/(2π), independent of the section, which a test checks.
//!
//! Sections are symmetric: Π (half shunts at both ends, the default) or T (half
//! series arms on both sides); plain L-then-C sections shift F1 by about 1.5%.
//!
//! Zero area (a closed velopharyngeal port, closed lips): at A = 0 the
//! section's inertance ρl/A and viscous R are infinite and its series branch
//! is closed (U = 0, `ladder.rs` gives the limit), while its compliance
//! A·l/(ρc²), heat conduction G ∝ S and wall area S·l are 0, the limits of
//! their formulas (a wall of zero area moves no air). The pattern is that of
//! any area, so a contour may close and reopen a section; sections of
//! positive area keep their values bit for bit. A node must still hold some
//! air: zero areas need the Π form (a T section's midpoint would have no
//! shunt) and two neighbouring sections may not both be 0. A zero end
//! section leaves its port to the junction's other elements.

use std::path::Path;

use phonate_core::element::{AcOutput, ContourPoint, Element, LinearStamp, OutputInfo, ParamEffect, ParamUpdate, Setup, SpiceWriter, TextPoint, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::{PhysicalConstants, PortInfo};
use serde::{Deserialize, Serialize};

use crate::ladder::{Ladder, LadderSpec, SeriesBranch, Shunt, WallBranch};

/// Section topology.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SectionTopology {
    /// Half the shunt elements at each end of the section.
    #[default]
    Pi,
    /// Half the series arm on each side of the shunt.
    T,
}

/// Yielding-wall parameters per unit wall area (Childers Fig. A10.25).
///
/// Literature values: Ishizaka, French & Flanagan (1975) relaxed cheek 2.1 g/cm²,
/// 800 dyn·s/cm³, 84 500 dyn/cm³; tense cheek 1.5, 1060, 33 300; Flanagan et al.
/// (1975) 1.5, 1600, – (no stiffness); Maeda (1982) 1.5, 1400, 30 000.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    pub mass_g_cm2: f64,
    pub resistance_dyn_s_cm3: f64,
    /// 0 means no stiffness: an R-L wall branch, or, when `wall` follows a
    /// contour, the same entries as a stiff wall with zero elastance.
    #[serde(default)]
    pub stiffness_dyn_cm3: f64,
}

/// Loss switches shared by tube sections and tracts.
#[derive(Clone, Debug, PartialEq)]
pub struct Losses {
    pub viscous: bool,
    pub thermal: bool,
    pub wall: Option<WallSpec>,
    pub loss_frequency_hz: f64,
    pub shape_factor: f64,
}

impl Losses {
    /// The wall's values (the other loss fields have declared ranges).
    fn check(&self, c: &mut Checks) {
        if let Some(w) = &self.wall {
            c.positive("wall", w.mass_g_cm2);
            c.non_negative("wall", w.resistance_dyn_s_cm3);
            c.non_negative("wall", w.stiffness_dyn_cm3);
        }
    }
}

/// Per-section element values.
#[derive(Clone, Debug, PartialEq)]
pub struct SectionValues {
    pub r: f64,
    pub l: f64,
    pub c: f64,
    pub g: f64,
    /// Wall area S·l, cm².
    pub wall_area_cm2: f64,
}

/// Childers Fig. A10.27 values for one section (totals, not half-arms).
pub fn section_values(k: &PhysicalConstants, losses: &Losses, length_cm: f64, area_cm2: f64) -> SectionValues {
    if area_cm2 == 0.0 {
        // Closed: infinite inertance (the ladder's U = 0 row), no air, no wall.
        return SectionValues { r: 0.0, l: f64::INFINITY, c: 0.0, g: 0.0, wall_area_cm2: 0.0 };
    }
    let s = 2.0 * losses.shape_factor * (std::f64::consts::PI * area_cm2).sqrt();
    let omega = 2.0 * std::f64::consts::PI * losses.loss_frequency_hz;
    let rho = k.rho_g_cm3;
    let r = if losses.viscous { s * length_cm / (area_cm2 * area_cm2) * (rho * k.mu_poise * omega / 2.0).sqrt() } else { 0.0 };
    let g = if losses.thermal {
        (k.eta_adiabatic - 1.0) * s * length_cm / k.rho_c2() * (k.lambda_cal_cm_s_k * omega / (2.0 * k.cp_cal_g_k * rho)).sqrt()
    } else {
        0.0
    };
    SectionValues { r, l: rho * length_cm / area_cm2, c: area_cm2 * length_cm / k.rho_c2(), g, wall_area_cm2: s * length_cm }
}

fn wall_branch(w: &WallSpec, wall_area_cm2: f64) -> WallBranch {
    if wall_area_cm2 == 0.0 {
        // Zero wall area (a closed single section): the ladder's closed wall.
        return WallBranch { r: 0.0, l: f64::INFINITY, elastance: 0.0 };
    }
    WallBranch {
        r: w.resistance_dyn_s_cm3 / wall_area_cm2,
        l: w.mass_g_cm2 / wall_area_cm2,
        elastance: w.stiffness_dyn_cm3 / wall_area_cm2,
    }
}

/// Why a set of section areas cannot be built, if it cannot: a negative or
/// non-finite area, a zero area in the T form, or two neighbouring zeros
/// (the node between them would hold no air and its pressure would be
/// undefined).
pub fn area_problem(topology: SectionTopology, areas_cm2: &[f64]) -> Option<String> {
    if let Some(i) = areas_cm2.iter().position(|a| !(a.is_finite() && *a >= 0.0)) {
        return Some(format!("section {i}: area must be >= 0 (0 closes the section), got {}", areas_cm2[i]));
    }
    let zero = areas_cm2.iter().position(|&a| a == 0.0)?;
    if topology == SectionTopology::T {
        return Some(format!("section {zero}: a zero area needs topology Pi (a closed T section leaves its midpoint node without air)"));
    }
    let pair = areas_cm2.windows(2).position(|w| w[0] == 0.0 && w[1] == 0.0)?;
    Some(format!("sections {pair} and {}: both 0 cm^2, so the node between them holds no air; close one section", pair + 1))
}

/// Expands sections into a ladder of the chosen topology.
pub fn build_ladder(k: &PhysicalConstants, losses: &Losses, topology: SectionTopology, lengths_cm: &[f64], areas_cm2: &[f64]) -> LadderSpec {
    let n = lengths_cm.len();
    let walled = || Shunt { wall: losses.wall.as_ref().map(|_| WallBranch { r: 0.0, l: 0.0, elastance: 0.0 }), ..Shunt::default() };
    // A wall with stiffness needs its displacement; `Tract::new` adds it for
    // a wall that follows a contour.
    let wall_displacement = losses.wall.as_ref().is_some_and(|w| w.stiffness_dyn_cm3 > 0.0);
    let mut spec = match topology {
        SectionTopology::Pi => LadderSpec {
            n_nodes: n + 1,
            series: (0..n).map(|i| SeriesBranch { from: i, to: i + 1, r: 0.0, l: 0.0 }).collect(),
            shunts: (0..=n).map(|_| walled()).collect(),
            wall_displacement,
        },
        // Nodes: 0 = in, 1..=n = section midpoints, n+1 = out.
        SectionTopology::T => LadderSpec {
            n_nodes: n + 2,
            series: (0..=n).map(|j| SeriesBranch { from: j, to: j + 1, r: 0.0, l: 0.0 }).collect(),
            shunts: std::iter::once(Shunt::default()).chain((0..n).map(|_| walled())).chain(std::iter::once(Shunt::default())).collect(),
            wall_displacement,
        },
    };
    fill_ladder(&mut spec, k, losses, topology, lengths_cm, areas_cm2);
    spec
}

/// Writes the element values of the sections into a ladder that
/// [`build_ladder`] expanded for the same topology, section count and wall
/// presence: the build and the parameter phase (a contour on the areas or
/// the wall) share it, so a moved tract has the values of a tract built in
/// that shape, bit for bit. Allocates nothing.
pub fn fill_ladder(spec: &mut LadderSpec, k: &PhysicalConstants, losses: &Losses, topology: SectionTopology, lengths_cm: &[f64], areas_cm2: &[f64]) {
    let n = lengths_cm.len();
    let section = |i: usize| (i < n).then(|| section_values(k, losses, lengths_cm[i], areas_cm2[i]));
    // Walls of equal specific impedance in parallel are one wall of the summed area.
    let wall = |wall_area: f64| losses.wall.as_ref().map(|w| wall_branch(w, wall_area));
    let mut prev: Option<SectionValues> = None;
    match topology {
        SectionTopology::Pi => {
            for j in 0..=n {
                let cur = section(j);
                if let Some(v) = &cur {
                    spec.series[j].r = v.r;
                    spec.series[j].l = v.l;
                }
                let (mut c, mut g, mut wall_area) = (0.0, 0.0, 0.0);
                for v in prev.iter().chain(cur.iter()) {
                    c += 0.5 * v.c;
                    g += 0.5 * v.g;
                    wall_area += 0.5 * v.wall_area_cm2;
                }
                let sh = &mut spec.shunts[j];
                (sh.c, sh.g, sh.wall) = (c, g, wall(wall_area));
                prev = cur;
            }
        }
        SectionTopology::T => {
            for j in 0..=n {
                let cur = section(j);
                let (mut r, mut l) = (0.0, 0.0);
                for v in prev.iter().chain(cur.iter()) {
                    r += 0.5 * v.r;
                    l += 0.5 * v.l;
                }
                (spec.series[j].r, spec.series[j].l) = (r, l);
                if let Some(v) = &cur {
                    let sh = &mut spec.shunts[j + 1];
                    // A whole section's shunt (weight 1, exact).
                    (sh.c, sh.g, sh.wall) = (v.c, v.g, wall(v.wall_area_cm2));
                }
                prev = cur;
            }
        }
    }
}

const TUBE_PORTS: &[PortInfo] = &[
    PortInfo { name: "in", doc: "glottal side; positive flow runs in → out", grounded: true },
    PortInfo { name: "out", doc: "lip side", grounded: true },
];

/// One tube section (Childers Fig. A10.26) between `in` and `out`.
///
/// The loss fields (`topology` to `shape_factor`) are the same in
/// [`AreaFunctionSpec`]; each struct declares them, as the table is per kind.
#[phonate_core::node(
    kind = "tube_section",
    summary = "One lossy tube section: series R-L, shunt C-G and a yielding-wall branch",
    citation = "Childers A10.5.2, Figs. A10.26-A10.27; Flanagan (1972) §3.8; wall per unit area: Ishizaka, French & Flanagan (1975)",
    ports = TUBE_PORTS,
    example = r#"{"tube_section": (length_cm: 0.5, area_cm2: 5.0, wall: Some((mass_g_cm2: 1.5, resistance_dyn_s_cm3: 1600.0)))}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct TubeSectionSpec {
    /// section length
    #[param(unit = "cm", range = positive)]
    pub length_cm: f64,
    /// cross-sectional area (0 closes the section)
    #[param(unit = "cm^2", range = non_negative, typical = between(0.0, 20.0), varies)] // Fant (1960) quantises tract areas to 0.16-16 cm² (REFERENCE.md §8); 0 closes the section
    pub area_cm2: f64,
    /// symmetric section form
    #[param(unit = "-", range = "Pi | T", default, default_text = "Pi")]
    pub topology: SectionTopology,
    /// series R (viscous drag)
    #[param(unit = "bool", range = "true | false", default = true)]
    pub viscous_loss: bool,
    /// shunt G (heat conduction)
    #[param(unit = "bool", range = "true | false", default = true)]
    pub thermal_loss: bool,
    /// yielding wall per unit area (None = hard walls)
    #[param(unit = "-", range = "None | (mass_g_cm2, resistance_dyn_s_cm3, stiffness_dyn_cm3)", varies)]
    pub wall: Option<WallSpec>,
    /// frequency at which R and G are evaluated
    #[param(unit = "Hz", range = positive, default = 1000.0, varies)]
    pub loss_frequency_hz: f64,
    /// perimeter factor S_A (1 circular, 2 elliptic)
    #[param(unit = "-", range = positive, default = 1.0, varies)]
    pub shape_factor: f64,
}

impl TubeSectionSpec {
    fn losses(&self) -> Losses {
        Losses { viscous: self.viscous_loss, thermal: self.thermal_loss, wall: self.wall.clone(), loss_frequency_hz: self.loss_frequency_hz, shape_factor: self.shape_factor }
    }
}

impl BuildElement for TubeSectionSpec {
    fn offered_area_cm2(&self, _ctx: &BuildCtx, _port: usize) -> Option<f64> {
        Some(self.area_cm2)
    }
    fn build_element(&self, ctx: &BuildCtx, mut c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        let losses = self.losses();
        losses.check(&mut c);
        if self.area_cm2 == 0.0 && self.topology == SectionTopology::T {
            c.push("topology", "a zero area needs topology Pi (a closed T section leaves its midpoint node without air)");
        }
        c.into_result()?;
        let geometry = Geometry { lengths_cm: vec![self.length_cm], areas_cm2: vec![self.area_cm2], area_field: "area_cm2", section_length_cm: None };
        Ok(Box::new(Tract::new(ctx, losses, self.topology, geometry, "inline".into())))
    }
}

/// An area-function tract expanded into N sections.
///
/// Geometry from `areas_cm2` plus `section_length_cm`, or from `areas_file`: a
/// CSV `length_cm,area_cm2` (one row per section, glottis first), or one column
/// of a LeTalker-style table selected by name after `#`
/// (`data/story1996_letalker_44sections.csv#aa`, section length from
/// `section_length_cm`, default 0.396825 cm = c/(2·44.1 kHz) as in LeTalker).
/// `--set tract.areas_file=…` replaces whatever geometry the tract had. A
/// graph file reads it as, for example,
/// `{"area_function": (areas_file: "../data/story1996_letalker_44sections.csv#aa", wall: Some((mass_g_cm2: 1.5, resistance_dyn_s_cm3: 1600.0)))}`.
#[phonate_core::node(
    kind = "area_function",
    summary = "Vocal tract from an area function: N lossy sections glottis → lips",
    citation = "Childers A10.5.2 (Figs. A10.26-A10.27); Story, Titze & Hoffman (1996) JASA 100:537 (area functions via LeTalker)",
    ports = TUBE_PORTS,
    example = r#"{"area_function": (areas_cm2: [2.0, 4.0, 6.0], section_length_cm: 1.0)}"#,
    set_replaces = &[("areas_file", &["areas_cm2"]), ("areas_cm2", &["areas_file"])]
)]
#[derive(Clone, Debug, PartialEq)]
pub struct AreaFunctionSpec {
    /// areas glottis → lips (with section_length_cm; 0 closes a section)
    #[param(unit = "cm^2", range = "each >= 0, no two neighbours 0", typical = between(0.0, 20.0), varies)] // Fant (1960) quantises tract areas to 0.16-16 cm² (REFERENCE.md §8)
    pub areas_cm2: Option<Vec<f64>>,
    /// length of every section
    #[param(unit = "cm", range = "> 0", default_text = "None (0.396825 for tables)")]
    pub section_length_cm: Option<f64>,
    /// geometry file (replaces areas_cm2 when set)
    #[param(unit = "path", range = "CSV `length_cm,area_cm2`, or TABLE.csv#column", varies)]
    pub areas_file: Option<String>,
    /// symmetric section form
    #[param(unit = "-", range = "Pi | T", default, default_text = "Pi")]
    pub topology: SectionTopology,
    /// series R (viscous drag)
    #[param(unit = "bool", range = "true | false", default = true)]
    pub viscous_loss: bool,
    /// shunt G (heat conduction)
    #[param(unit = "bool", range = "true | false", default = true)]
    pub thermal_loss: bool,
    /// yielding wall per unit area (None = hard walls)
    #[param(unit = "-", range = "None | (mass_g_cm2, resistance_dyn_s_cm3, stiffness_dyn_cm3)", varies)]
    pub wall: Option<WallSpec>,
    /// frequency at which R and G are evaluated
    #[param(unit = "Hz", range = positive, default = 1000.0, varies)]
    pub loss_frequency_hz: f64,
    /// perimeter factor S_A (1 circular, 2 elliptic)
    #[param(unit = "-", range = positive, default = 1.0, varies)]
    pub shape_factor: f64,
}

/// Table section length of LeTalker: c/(2·fs) = 35000/(2·44100) cm.
pub const LETALKER_SECTION_LENGTH_CM: f64 = 35000.0 / (2.0 * 44100.0);

/// Parses a geometry file's `text` (read from `path`, which messages name):
/// `length_cm,area_cm2` rows, or the table column `column` (`TABLE.csv#column`).
pub fn parse_area_file(path: &Path, text: &str, column: Option<&str>, section_length_cm: Option<f64>) -> Result<(Vec<f64>, Vec<f64>), String> {
    let mut rows = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((_, header)) = rows.next() else { return Err(format!("{}: empty file", path.display())) };
    let head: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
    let (lcol, acol) = match column {
        Some(name) => {
            let matches = |h: &String| h == name || h.split('(').next() == Some(name) || h.split('(').nth(1).map(|x| x.trim_end_matches(')')) == Some(name);
            let found: Vec<usize> = (0..head.len()).filter(|&i| matches(&head[i])).collect();
            match found.as_slice() {
                [i] => (None, *i),
                [] => return Err(format!("{}: no column `{name}`; columns: {}", path.display(), head.join(", "))),
                many => {
                    let names: Vec<String> = many.iter().map(|&i| format!("`{}` (column {})", head[i], i + 1)).collect();
                    return Err(format!("{}: `{name}` names more than one column: {}", path.display(), names.join(", ")));
                }
            }
        }
        None => {
            let l = head.iter().position(|h| h == "length_cm");
            let a = head.iter().position(|h| h == "area_cm2");
            match (l, a) {
                (Some(l), Some(a)) => (Some(l), a),
                _ => return Err(format!("{}: expected a header `length_cm,area_cm2` (or select a table column with `#name`); found `{}`", path.display(), header.trim())),
            }
        }
    };
    let (mut lengths, mut areas) = (Vec::new(), Vec::new());
    for (ln, line) in rows {
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        if cols.len() != head.len() {
            return Err(format!("{}:{}: {} values, but the header has {} columns", path.display(), ln + 1, cols.len(), head.len()));
        }
        let get = |i: usize| cols.get(i).and_then(|s| s.parse::<f64>().ok()).filter(|v| v.is_finite());
        let a = get(acol).ok_or_else(|| format!("{}:{}: area is not a finite number", path.display(), ln + 1))?;
        let l = match lcol {
            Some(i) => get(i).ok_or_else(|| format!("{}:{}: length is not a finite number", path.display(), ln + 1))?,
            None => section_length_cm.unwrap_or(LETALKER_SECTION_LENGTH_CM),
        };
        if a <= 0.0 || l <= 0.0 {
            return Err(format!("{}:{}: areas and lengths must be > 0 (got length {l}, area {a})", path.display(), ln + 1));
        }
        lengths.push(l);
        areas.push(a);
    }
    if areas.is_empty() {
        return Err(format!("{}: no sections", path.display()));
    }
    Ok((lengths, areas))
}

impl AreaFunctionSpec {
    fn losses(&self) -> Losses {
        Losses { viscous: self.viscous_loss, thermal: self.thermal_loss, wall: self.wall.clone(), loss_frequency_hz: self.loss_frequency_hz, shape_factor: self.shape_factor }
    }
    /// Section lengths and areas, glottis first, and a description of their source.
    pub fn geometry(&self, ctx: &BuildCtx) -> Result<(Vec<f64>, Vec<f64>, String), Vec<FieldProblem>> {
        match (&self.areas_cm2, &self.areas_file) {
            (Some(_), Some(_)) => Err(vec![FieldProblem::field("areas_file", "give either areas_cm2 or areas_file, not both")]),
            (None, None) => Err(vec![FieldProblem::node("the tract needs areas_cm2 (with section_length_cm) or areas_file")]),
            (Some(a), None) => {
                let mut c = Checks::default();
                if a.is_empty() {
                    c.push("areas_cm2", "needs at least one section");
                }
                if let Some(m) = area_problem(self.topology, a) {
                    c.push("areas_cm2", m);
                }
                match self.section_length_cm {
                    None => c.push("section_length_cm", "required with areas_cm2"),
                    Some(l) => c.positive("section_length_cm", l),
                }
                c.into_result()?;
                let l = self.section_length_cm.unwrap();
                Ok((vec![l; a.len()], a.clone(), "areas_cm2 (inline)".into()))
            }
            (None, Some(f)) => {
                if let Some(l) = self.section_length_cm {
                    let mut c = Checks::default();
                    c.positive("section_length_cm", l);
                    c.into_result()?;
                }
                let (file, column) = match f.rsplit_once('#') {
                    Some((p, col)) => (p, Some(col)),
                    None => (f.as_str(), None),
                };
                let path = ctx.resolve("areas_file", file);
                let text = ctx.read_text(&path).map_err(|m| vec![FieldProblem::field("areas_file", m)])?;
                let (l, a) = parse_area_file(&path, &text, column, self.section_length_cm).map_err(|m| vec![FieldProblem::field("areas_file", m)])?;
                Ok((l, a, f.clone()))
            }
        }
    }
}

impl BuildElement for AreaFunctionSpec {
    fn offered_area_cm2(&self, ctx: &BuildCtx, port: usize) -> Option<f64> {
        // The end areas even when other fields are invalid (reported by build),
        // so neighbours do not report a second, derived problem.
        let a = match (&self.areas_cm2, &self.areas_file) {
            (Some(a), _) => a.clone(),
            (None, Some(_)) => self.geometry(ctx).ok()?.1,
            (None, None) => return None,
        };
        let v = if port == 0 { *a.first()? } else { *a.last()? };
        (v.is_finite() && v >= 0.0).then_some(v)
    }
    fn build_element(&self, ctx: &BuildCtx, mut c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        let losses = self.losses();
        losses.check(&mut c);
        let geometry = self.geometry(ctx);
        if let Err(p) = &geometry {
            c.problems.extend(p.iter().cloned());
        }
        c.into_result()?;
        let (lengths_cm, areas_cm2, source) = geometry.unwrap();
        let file_warnings = if self.areas_file.is_some() { table_warnings(&areas_cm2) } else { Vec::new() };
        let geometry = Geometry { lengths_cm, areas_cm2, area_field: "areas_cm2", section_length_cm: self.section_length_cm };
        let mut tract = Tract::new(ctx, losses, self.topology, geometry, source);
        tract.file_warnings = file_warnings;
        Ok(Box::new(tract))
    }
}

/// The sections of an area table outside the typical range `areas_cm2`
/// declares (one declaration: read from the kind's table).
fn table_warnings(areas_cm2: &[f64]) -> Vec<(&'static str, String)> {
    let info = AreaFunctionSpec::node_info();
    let Some((lo, hi)) = info.params.iter().find(|p| p.name == "areas_cm2").and_then(|p| p.typical) else { return Vec::new() };
    let mut outside = areas_cm2.iter().enumerate().filter(|(_, &a)| a < lo || a > hi);
    let Some((first, a)) = outside.next() else { return Vec::new() };
    let n = 1 + outside.count();
    vec![("areas_file", format!("{n} of {} areas of the table are outside the typical range {lo} to {hi} cm^2 (the first: section {}, {a} cm^2)", areas_cm2.len(), first + 1))]
}

/// A tract's sections, glottis first, and how its area field is named.
struct Geometry {
    lengths_cm: Vec<f64>,
    areas_cm2: Vec<f64>,
    /// `area_cm2` (one tube section) or `areas_cm2` (an area function).
    area_field: &'static str,
    /// The section length a table column takes (`areas_file` points).
    section_length_cm: Option<f64>,
}

/// A ladder, the values it was expanded from (a contour changes them and
/// the ladder is filled again), and a record of where its geometry came from.
struct Tract {
    ladder: Ladder,
    source: String,
    /// Areas of the table the graph names outside `areas_cm2`'s typical range.
    file_warnings: Vec<(&'static str, String)>,
    length_cm: f64,
    constants: PhysicalConstants,
    losses: Losses,
    topology: SectionTopology,
    geometry: Geometry,
}

impl Tract {
    fn new(ctx: &BuildCtx, losses: Losses, topology: SectionTopology, geometry: Geometry, source: String) -> Tract {
        let mut spec = build_ladder(ctx.constants, &losses, topology, &geometry.lengths_cm, &geometry.areas_cm2);
        spec.wall_displacement |= losses.wall.is_some() && ctx.follows_contour("wall");
        let length_cm = geometry.lengths_cm.iter().sum();
        Tract { ladder: Ladder::new(spec), source, file_warnings: Vec::new(), length_cm, constants: ctx.constants.clone(), losses, topology, geometry }
    }

    fn n_sections(&self) -> usize {
        self.geometry.areas_cm2.len()
    }

    /// An area array for this tract: one area >= 0 per section, under the
    /// rules of [`area_problem`] (the section count is fixed for the run: it
    /// sets the unknowns).
    fn check_areas(&self, field: &str, v: &[f64]) -> Result<(), String> {
        if v.len() != self.n_sections() {
            return Err(format!("{} areas, but the tract has {} sections (a section count shapes the system and is fixed for the run)", v.len(), self.n_sections()));
        }
        area_problem(self.topology, v).map_or(Ok(()), |m| Err(format!("`{field}` {m}")))
    }

    /// An area table point: the file read (relative to the graph file) and
    /// resampled onto this tract's sections.
    fn table_point(&self, t: &TextPoint) -> Result<Vec<f64>, String> {
        let f: String = t.parse()?;
        let (file, column) = match f.rsplit_once('#') {
            Some((p, col)) => (p, Some(col)),
            None => (f.as_str(), None),
        };
        let path = t.ctx().resolve("areas_file", file);
        let text = t.ctx().read_text(&path)?;
        let (lengths, areas) = parse_area_file(&path, &text, column, self.geometry.section_length_cm)?;
        Ok(resample_areas(&lengths, &areas, &self.geometry.lengths_cm))
    }

    /// A wall point: the wall struct as the node writes it; the tract must
    /// have been built with a wall (its unknowns exist only then).
    fn wall_point(&self, t: &TextPoint) -> Result<Vec<f64>, String> {
        if self.losses.wall.is_none() {
            return Err("the tract was built with hard walls (`wall: None`); a wall branch's unknowns exist only when the node gives a wall, so give `wall` a value in the node for it to follow a contour".into());
        }
        let w: Option<WallSpec> = t.parse()?;
        let Some(w) = w else { return Err("`None` would remove the wall branch, which shapes the system; give every point a wall".into()) };
        let v = [w.mass_g_cm2, w.resistance_dyn_s_cm3, w.stiffness_dyn_cm3];
        if !v.iter().all(|x| x.is_finite()) || w.mass_g_cm2 <= 0.0 || w.resistance_dyn_s_cm3 < 0.0 || w.stiffness_dyn_cm3 < 0.0 {
            return Err(format!("a wall needs mass_g_cm2 > 0, resistance_dyn_s_cm3 >= 0 and stiffness_dyn_cm3 >= 0, got {v:?}"));
        }
        Ok(v.to_vec())
    }
}

/// Resamples a table's areas (sections `lengths`, glottis first) onto
/// sections of lengths `target`: with equal counts, section i takes the
/// table's section i; otherwise both are laid along their own total length
/// from glottis (0) to lips (1) and each target section takes the
/// length-weighted mean of the table areas it overlaps, which keeps the
/// tract's volume (the table is stretched or shrunk to the node's length).
pub fn resample_areas(lengths: &[f64], areas: &[f64], target: &[f64]) -> Vec<f64> {
    if lengths.len() == target.len() {
        return areas.to_vec();
    }
    let (total, target_total): (f64, f64) = (lengths.iter().sum(), target.iter().sum());
    let mut out = Vec::with_capacity(target.len());
    let (mut x0, mut j, mut s0) = (0.0, 0, 0.0);
    for &l in target {
        let x1 = x0 + l / target_total;
        let mut acc = 0.0;
        // Table sections j.. overlapping [x0, x1] (positions as fractions of the length).
        while j < lengths.len() {
            let s1 = s0 + lengths[j] / total;
            acc += areas[j] * (s1.min(x1) - s0.max(x0)).max(0.0);
            if s1 > x1 || j + 1 == lengths.len() {
                break;
            }
            s0 = s1;
            j += 1;
        }
        out.push(acc / (x1 - x0));
        x0 = x1;
    }
    out
}

impl Element for Tract {
    fn setup(&mut self, s: &mut Setup) {
        self.ladder.setup(s)
    }
    fn file_warnings(&self) -> Vec<(&'static str, String)> {
        self.file_warnings.clone()
    }
    fn set_param(&mut self, u: &ParamUpdate) -> Result<ParamEffect, String> {
        let v = u.value();
        match u.field() {
            f if f == self.geometry.area_field || f == "areas_file" => {
                self.check_areas(f, v)?;
                self.geometry.areas_cm2.copy_from_slice(v);
            }
            "wall" => match (self.losses.wall.as_mut(), v) {
                // A wall that follows a contour was built with its displacement.
                (Some(w), &[m, r, k]) if self.ladder.spec.wall_displacement || k == 0.0 => (w.mass_g_cm2, w.resistance_dyn_s_cm3, w.stiffness_dyn_cm3) = (m, r, k),
                _ => return Err("a wall value is (mass_g_cm2, resistance_dyn_s_cm3, stiffness_dyn_cm3) on a tract built with a wall".into()),
            },
            "loss_frequency_hz" => self.losses.loss_frequency_hz = u.scalar(),
            "shape_factor" => self.losses.shape_factor = u.scalar(),
            f => return Err(format!("`{f}` cannot follow a contour")),
        }
        fill_ladder(&mut self.ladder.spec, &self.constants, &self.losses, self.topology, &self.geometry.lengths_cm, &self.geometry.areas_cm2);
        Ok(ParamEffect::Linear)
    }
    fn contour_point(&self, field: &str, point: ContourPoint) -> Result<Vec<f64>, String> {
        match (field, point) {
            (f, ContourPoint::Numbers(v)) if f == self.geometry.area_field => self.check_areas(f, v).map(|_| v.to_vec()),
            ("areas_file", ContourPoint::Text(t)) => self.table_point(&t),
            ("wall", ContourPoint::Text(t)) => self.wall_point(&t),
            ("wall" | "areas_file", _) => Err(format!("`{field}` takes the value the node writes for it, not numbers")),
            (_, ContourPoint::Numbers(v)) => Ok(v.to_vec()),
            (_, ContourPoint::Text(t)) => Err(format!("`{}` is not a number", t.text())),
        }
    }
    fn port_area_cm2(&self, port: usize) -> Option<f64> {
        let a = &self.geometry.areas_cm2;
        if port == 0 { a.first() } else { a.last() }.copied()
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        self.ladder.stamp_linear(s)
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        self.ladder.outputs()
    }
    fn output(&self, idx: usize, v: &View) -> f64 {
        self.ladder.output(idx, v)
    }
    fn ac_output(&self, idx: usize, ctx: &mut AcOutput) -> bool {
        self.ladder.ac_output(idx, ctx)
    }
    fn stored_energy(&self, v: &View) -> f64 {
        self.ladder.stored_energy(v)
    }
    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        self.ladder.netlist(w)
    }
    fn metadata(&self) -> Vec<(&'static str, String)> {
        vec![("geometry_source", self.source.clone()), ("n_sections", self.n_sections().to_string()), ("length_cm", format!("{:.6}", self.length_cm))]
    }
}
