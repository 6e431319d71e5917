//! Phase 4, validate: the typed reading of every part, each problem located.
//! Solver settings and constants are read and range-checked here; each node's
//! text is matched to a registered kind and parsed into its spec. Range checks
//! of node fields belong to the kind and run when it is built (`build.rs`).

use ron::value::RawValue;

use super::diagnostics::{field_of_ron_error, offset_in, ron_options, Src};
use super::parse::{kind_tag, RawNode};
use super::ron_text::{field_at, field_offset};
use super::set::NodeText;
use super::{LoadOptions, SolverSettings, MAX_STEPS};
use crate::constants::PhysicalConstants;
use crate::error::{fmt_value, Diagnostic};
use crate::params::{self, NodeInfo};
use crate::spec::NodeSpec;

/// The solver settings with the command line's overrides, every problem reported.
pub(crate) fn solver(src: &Src, raw: Option<&RawValue>, opts: &LoadOptions, diags: &mut Vec<Diagnostic>) -> SolverSettings {
    let mut solver = SolverSettings::default();
    if let Some(s) = raw {
        match ron_options().from_str::<SolverSettings>(s.get_ron()) {
            Ok(v) => solver = v,
            Err(e) => diags.push(src.ron_diag(s.get_ron(), &e, Some("solver"))),
        }
    }
    if let Some(v) = opts.sample_rate_hz {
        solver.sample_rate_hz = v;
    }
    if let Some(v) = opts.duration_s {
        solver.duration_s = v;
    }
    let solver_off = raw.map_or(0, |s| src.offset_of(s.get_ron()));
    let at = |f: &str| raw.and_then(|s| field_offset(s.get_ron(), f)).map_or(solver_off, |o| solver_off + o);
    let mut push = |f: &str, m: String| diags.push(src.diag(at(f), Some("solver"), Some(f), m));
    let rate_ok = solver.sample_rate_hz.is_finite() && solver.sample_rate_hz > 0.0;
    if !rate_ok {
        push("sample_rate_hz", format!("must be > 0, got {}", fmt_value(solver.sample_rate_hz)));
    }
    if !(solver.duration_s.is_finite() && solver.duration_s > 0.0) {
        push("duration_s", format!("must be > 0, got {}", fmt_value(solver.duration_s)));
    } else if rate_ok {
        // A run is duration_s · sample_rate_hz steps, rounded: zero steps
        // would write empty outputs, and a count beyond MAX_STEPS cannot
        // be held in memory or counted exactly.
        let steps = (solver.duration_s * solver.sample_rate_hz).round();
        let (d, fs) = (fmt_value(solver.duration_s), fmt_value(solver.sample_rate_hz));
        if steps < 1.0 {
            push("duration_s", format!("{d} s is less than half a time step at {fs} Hz (0 steps); one step is {} s", fmt_value(1.0 / solver.sample_rate_hz)));
        } else if steps > MAX_STEPS as f64 {
            push("duration_s", format!("{d} s at {fs} Hz is {} steps, more than the {MAX_STEPS} one run can hold", fmt_value(steps)));
        }
    }
    if !(solver.newton_rtol.is_finite() && solver.newton_rtol > 0.0 && solver.newton_rtol < 1e-2) {
        push("newton_rtol", format!("must be between 0 and 1e-2 (exclusive), got {}", solver.newton_rtol));
    }
    if solver.newton_max_iterations == 0 {
        push("newton_max_iterations", "must be at least 1".into());
    }
    if let Some(r) = solver.control_rate_hz {
        if !(r.is_finite() && r > 0.0 && (!rate_ok || r <= solver.sample_rate_hz)) {
            push("control_rate_hz", format!("must be > 0 and at most the sample rate, got {}", fmt_value(r)));
        }
    }
    solver
}

/// The lowest sample rate that does not warn: 8 kHz keeps F1-F3 of an adult
/// vowel (below 3.5 kHz, Fant 1960; REFERENCE.md §8) under the Nyquist limit.
pub(crate) const LOW_SAMPLE_RATE_HZ: f64 = 8000.0;

/// Runs of fewer steps warn: one cycle of a 100 Hz voice at 8 kHz is 80
/// steps, so a shorter run holds no cycle to measure.
pub(crate) const FEW_STEPS: f64 = 100.0;

/// Solver settings that are accepted but unlikely to be meant: a sample
/// rate below 8 kHz, a run of fewer than 100 steps. Located at the field, or
/// at the command-line option that set it.
pub(crate) fn solver_warnings(src: &Src, raw: Option<&RawValue>, opts: &LoadOptions, solver: &SolverSettings) -> Vec<Diagnostic> {
    let solver_off = raw.map_or(0, |s| src.offset_of(s.get_ron()));
    let at = |f: &str, option: Option<f64>, flag: &str, m: String| match option {
        Some(_) => Diagnostic { file: flag.to_string(), line: 0, col: 0, node: None, field: None, message: m },
        None => {
            let o = raw.and_then(|s| field_offset(s.get_ron(), f)).map_or(solver_off, |o| solver_off + o);
            src.diag(o, Some("solver"), Some(f), m)
        }
    };
    let mut w = Vec::new();
    let fs = solver.sample_rate_hz;
    if fs < LOW_SAMPLE_RATE_HZ {
        w.push(at("sample_rate_hz", opts.sample_rate_hz, "--sample-rate-hz", format!(
            "{} Hz is below {} Hz: the tract's resonances above {} Hz alias (accepted)",
            fmt_value(fs), fmt_value(LOW_SAMPLE_RATE_HZ), fmt_value(fs / 2.0)
        )));
    }
    let steps = (solver.duration_s * fs).round();
    if steps < FEW_STEPS {
        w.push(at("duration_s", opts.duration_s, "--duration-s", format!(
            "{} s at {} Hz is {} steps, fewer than {}: too short to hold a voice cycle or measure a resonance (accepted)",
            fmt_value(solver.duration_s), fmt_value(fs), steps, FEW_STEPS
        )));
    }
    w
}

/// The physical constants, defaults where the graph gives none.
pub(crate) fn constants(src: &Src, raw: Option<&RawValue>, diags: &mut Vec<Diagnostic>) -> PhysicalConstants {
    let Some(c) = raw else { return PhysicalConstants::default() };
    match ron_options().from_str::<PhysicalConstants>(c.get_ron()) {
        Ok(constants) => {
            let off = src.offset_of(c.get_ron());
            for (f, m) in constants.problems() {
                let o = field_offset(c.get_ron(), f).map_or(off, |x| off + x);
                diags.push(src.diag(o, Some("constants"), Some(f), m));
            }
            constants
        }
        Err(e) => {
            diags.push(src.ron_diag(c.get_ron(), &e, Some("constants")));
            PhysicalConstants::default()
        }
    }
}

/// A node's spec and kind table, once its text has parsed.
pub(crate) type LoadedSpec = Option<(Box<dyn NodeSpec>, NodeInfo)>;

/// Each node's kind looked up and its (edited) text parsed into the spec.
pub(crate) fn specs(src: &Src, nodes: &[RawNode], texts: &[NodeText], sets: &[(String, String)], diags: &mut Vec<Diagnostic>) -> Vec<LoadedSpec> {
    nodes.iter().zip(texts).map(|(n, t)| spec(src, n, &t.text, sets, diags)).collect()
}

fn spec(src: &Src, n: &RawNode, text: &str, sets: &[(String, String)], diags: &mut Vec<Diagnostic>) -> LoadedSpec {
    let orig = n.kind.get_ron();
    let off = src.offset_of(orig);
    let Some(tag) = kind_tag(text) else {
        diags.push(src.diag(off, Some(&n.name), None, "a node kind is written `{\"kind_name\": (field: value, …)}`"));
        return None;
    };
    let Some(info) = params::lookup(&tag) else {
        let known: Vec<&str> = params::registered().iter().map(|k| k.kind).collect();
        diags.push(src.diag(off, Some(&n.name), None, format!("unknown node kind `{tag}`; known kinds: {}{}", known.join(", "), super::suggest::hint(&tag, known.iter().copied()))));
        return None;
    };
    match ron_options().from_str::<Box<dyn NodeSpec>>(text) {
        Ok(spec) => Some((spec, info)),
        Err(e) if text != orig => {
            // The position is in the edited text, which the file does not
            // hold: name the field it falls in instead.
            let msg = e.code.to_string();
            let at = offset_in(text, e.span.start.line, e.span.start.col);
            let field = field_of_ron_error(&msg).or_else(|| field_at(text, at));
            let msg = super::suggest::user_words(&msg) + &super::suggest::ron_hint(&msg);
            let mine: Vec<String> = sets.iter().filter(|(p, _)| p.split('.').next() == Some(n.name.as_str())).map(|(p, v)| format!("{p}={v}")).collect();
            diags.push(src.diag(off, Some(&n.name), field.as_deref(), format!("{msg} (after --set {})", mine.join(" --set "))));
            None
        }
        Err(e) => {
            diags.push(src.ron_diag(orig, &e, Some(&n.name)));
            None
        }
    }
}
