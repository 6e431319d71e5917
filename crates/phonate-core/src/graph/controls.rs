//! Phase: controls. The graph's `controls:` section and the contours given
//! with the load (`--control NODE.FIELD=FILE.csv`, or arrays from the library)
//! become [`Control`]s: each names a field its kind declares `varies`, has
//! finite, strictly increasing times, and every point's value is of the
//! field's type and inside its declared range (checked on the node's spec with
//! the value set, so the messages are the field's own). One control per path.
//! A control's `generators` ([`GeneratorSpec`]) multiply a field of one
//! number; without `points` they multiply the field's value in the node.

use std::collections::HashMap;

use ron::value::RawValue;
use serde::Deserialize;

use super::diagnostics::{ron_options, Src};
use super::parse::RawNode;
use super::set::{set_field, target, NodeText};
use super::build::{Built as BuiltElements, LoadEnv};
use crate::controls::{check_times, Contour, Control, GeneratorSpec, Interpolation};
use crate::element::{ContourPoint, TextPoint};
use crate::error::Diagnostic;
use crate::params::NodeInfo;
use crate::spec::NodeSpec;

/// A contour given with the load rather than in the file: `label` locates its
/// problems (e.g. `--control glottis.tension_q=q.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct ControlInput {
    pub path: String,
    pub times_s: Vec<f64>,
    pub values: Vec<f64>,
    pub interpolation: Interpolation,
    pub label: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawControl<'a> {
    path: String,
    #[serde(borrow, default)]
    points: Vec<(f64, &'a RawValue)>,
    #[serde(default)]
    interpolation: Interpolation,
    #[serde(borrow, default)]
    generators: Vec<&'a RawValue>,
}

/// The syntax of a control, for messages.
const CONTROL_SYNTAX: &str = "a control is (path: \"NODE.FIELD\", points: [(T_S, VALUE), …], interpolation: Linear | Step | Smooth, generators: [Flutter(amplitude_percent: …), Jitter(percent: …, seed: …), Shimmer(percent: …, seed: …, period_s: …)]), with points, generators or both";

/// Where a problem is reported: a place in the graph file, or a label.
enum Place<'s, 'a> {
    File(&'s Src<'a>, usize),
    Label(&'s str),
}

impl Place<'_, '_> {
    fn diag(&self, node: Option<&str>, field: Option<&str>, message: String) -> Diagnostic {
        match self {
            Place::File(src, off) => src.diag(*off, node, field, message),
            Place::Label(l) => Diagnostic { file: l.to_string(), line: 0, col: 0, node: node.map(str::to_string), field: field.map(str::to_string), message },
        }
    }
}

/// What the points are checked against beyond the spec: the load's build
/// environment, each node's adjacent areas and the built elements.
pub(crate) type Built<'e, 'a> = (&'e LoadEnv<'a>, &'e [Vec<Option<f64>>], &'e BuiltElements);

/// Every control of the file and of the load, checked; problems go to `diags`.
#[allow(clippy::too_many_arguments)] // the load's parts, each owned by an earlier phase
pub(crate) fn controls(src: &Src, raw: &[&RawValue], inputs: &[ControlInput], nodes: &[RawNode], names: &HashMap<String, usize>, texts: &[NodeText], built: Built, diags: &mut Vec<Diagnostic>) -> Vec<Control> {
    let mut out: Vec<Control> = Vec::new();
    let mut seen: HashMap<String, ()> = HashMap::new();
    let mut add = |c: Control, place: &Place, diags: &mut Vec<Diagnostic>| {
        if seen.insert(c.path.clone(), ()).is_some() {
            let (node, field) = c.path.split_once('.').unwrap_or((&c.path, ""));
            diags.push(place.diag(Some(node), Some(field), format!("`{}` has two controls; give each field one contour", c.path)));
        } else {
            out.push(c);
        }
    };
    for r in raw {
        let place = Place::File(src, src.offset_of(r.get_ron()));
        let rc: RawControl = match ron_options().from_str(r.get_ron()) {
            Ok(c) => c,
            Err(e) => {
                diags.push(place.diag(None, None, format!("{CONTROL_SYNTAX}: {}", e.code)));
                continue;
            }
        };
        let points: Vec<(f64, String, Place)> = rc.points.iter().map(|(t, v)| (*t, v.get_ron().trim().to_string(), Place::File(src, src.offset_of(v.get_ron())))).collect();
        let generators: Vec<(Result<GeneratorSpec, String>, Place)> = rc
            .generators
            .iter()
            .map(|g| (ron_options().from_str::<GeneratorSpec>(g.get_ron()).map_err(|e| format!("`{}`: {}", g.get_ron().trim(), e.code)), Place::File(src, src.offset_of(g.get_ron()))))
            .collect();
        if let Some(c) = control(&rc.path, &points, &generators, rc.interpolation, &place, names, nodes, texts, built, diags) {
            add(c, &place, diags);
        }
    }
    for input in inputs {
        let place = Place::Label(&input.label);
        let points: Vec<(f64, String, Place)> = input.times_s.iter().zip(&input.values).map(|(&t, &v)| (t, format!("{v:?}"), Place::Label(&input.label))).collect();
        if let Some(c) = control(&input.path, &points, &[], input.interpolation, &place, names, nodes, texts, built, diags) {
            add(c, &place, diags);
        }
    }
    out
}

/// A generator as parsed, or why it did not parse, and where it is written.
type RawGenerator<'s, 'a> = (Result<GeneratorSpec, String>, Place<'s, 'a>);

/// One control: the field, the times, each point's value, the generators;
/// None after a problem.
#[allow(clippy::too_many_arguments)]
fn control(path: &str, points: &[(f64, String, Place)], generators: &[RawGenerator], interpolation: Interpolation, place: &Place, names: &HashMap<String, usize>, nodes: &[RawNode], texts: &[NodeText], built: Built, diags: &mut Vec<Diagnostic>) -> Option<Control> {
    let (idx, info, field) = match target(path, names, texts) {
        Ok(t) => t,
        Err((node, field, message)) => {
            diags.push(place.diag(node, field, message));
            return None;
        }
    };
    let node = nodes[idx].name.as_str();
    let param = info.params.iter().find(|p| p.name == field).expect("target checked the field");
    if !param.varies {
        diags.push(place.diag(Some(node), Some(field), not_varying(&info, field)));
        return None;
    }
    let specs = checked_generators(generators, node, field, param.unit, diags)?;
    // Without points, the generators multiply the field's value in the node.
    let own: Vec<(f64, String, Place)>;
    let points = if points.is_empty() {
        if specs.is_empty() {
            diags.push(place.diag(Some(node), Some(field), format!("the control has no points and no generators: a contour needs at least one point, or generators that multiply the field's value; {CONTROL_SYNTAX}")));
            return None;
        }
        match static_value(&texts[idx].text, field) {
            Ok(v) => {
                own = vec![(0.0, v, Place::Label(""))];
                &own[..]
            }
            Err(m) => {
                diags.push(place.diag(Some(node), Some(field), m));
                return None;
            }
        }
    } else {
        points
    };
    let times: Vec<f64> = points.iter().map(|p| p.0).collect();
    if let Err(m) = check_times(&times) {
        diags.push(place.diag(Some(node), Some(field), m));
        return None;
    }
    let mut values: Vec<f64> = Vec::new();
    let mut width = None;
    let mut ok = true;
    let (env, adjacent, elements) = built;
    // Relative paths in a point resolve against the graph file (a point is never a `--set`).
    let ctx = env.ctx(node, &[], &adjacent[idx]);
    for (i, (_, text, at)) in points.iter().enumerate() {
        let value = point_value(text, &texts[idx].text, &info, field).and_then(|v| {
            let point = match &v {
                Some(numbers) => ContourPoint::Numbers(numbers),
                None => ContourPoint::Text(TextPoint { text, ctx: &ctx }),
            };
            // A node that failed to build has its own problems reported.
            elements.with_element(idx, |el| el.contour_point(field, point)).unwrap_or_else(|| Ok(v.unwrap_or_default()))
        });
        match value {
            Ok(v) if width.is_none_or(|w| w == v.len()) => {
                width = Some(v.len());
                values.extend(v);
            }
            Ok(v) => {
                diags.push(at.diag(Some(node), Some(field), format!("point {}: {} values where the first point has {}", i + 1, v.len(), width.unwrap_or(0))));
                ok = false;
            }
            Err(m) if matches!(at, Place::Label("")) => {
                diags.push(place.diag(Some(node), Some(field), format!("the field's value in the node, which the generators multiply: {m}")));
                ok = false;
            }
            Err(m) => {
                diags.push(at.diag(Some(node), Some(field), format!("point {}: {m}", i + 1)));
                ok = false;
            }
        }
    }
    // No width: the node failed to build (its problems are reported), so
    // a point it would read could not be read.
    let width = width.filter(|&w| ok && w > 0)?;
    if !specs.is_empty() && width != 1 {
        let g = generators.iter().map(|(s, _)| s.as_ref().map_or("?", |s| s.name())).collect::<Vec<_>>().join(", ");
        diags.push(place.diag(Some(node), Some(field), format!("generators ({g}) multiply a field of one number; `{field}` takes {width} numbers a point")));
        return None;
    }
    Some(Control { node: idx, path: path.to_string(), field: field.to_string(), contour: Contour::new(times, values, width, interpolation).with_generators(specs) })
}

/// The generators of one control, each checked where it is written: its
/// numbers, one of each kind, and a cycle for Jitter and Shimmer (their own
/// period on a field in Hz, else `period_s`). None after a problem.
fn checked_generators(generators: &[RawGenerator], node: &str, field: &str, unit: &str, diags: &mut Vec<Diagnostic>) -> Option<Vec<GeneratorSpec>> {
    let mut specs: Vec<GeneratorSpec> = Vec::new();
    let mut ok = true;
    for (g, at) in generators {
        let mut fail = |m: String| {
            diags.push(at.diag(Some(node), Some(field), m));
            ok = false;
        };
        let spec = match g {
            Ok(s) => s,
            Err(m) => {
                fail(format!("a generator is Flutter(amplitude_percent: …), Jitter(percent: …, seed: …, period_s: …) or Shimmer(percent: …, seed: …, period_s: …) (period_s optional on a field in Hz): {m}"));
                continue;
            }
        };
        let problems = spec.problems();
        if !problems.is_empty() {
            fail(problems.join("; "));
            continue;
        }
        if specs.iter().any(|s| s.name() == spec.name()) {
            fail(format!("a second {} on `{field}`: give each kind of generator once per control", spec.name()));
            continue;
        }
        if let (true, None) = spec.cycle_period_s() {
            if unit != "Hz" {
                fail(format!(
                    "{} on `{field}` ({unit}) needs `period_s`: the cycle is the period of the field itself only for a frequency (a field in Hz)",
                    spec.name()
                ));
                continue;
            }
        }
        specs.push(spec.clone());
    }
    ok.then_some(specs)
}

/// The RON text of `field`'s value in the node (written, `--set` or the
/// kind's default), which generators without points multiply.
fn static_value(node_text: &str, field: &str) -> Result<String, String> {
    let spec: Box<dyn NodeSpec> = ron_options().from_str(node_text).map_err(|e| format!("the node does not parse: {}", e.code))?;
    let text = ron::to_string(&spec).map_err(|e| format!("the node does not serialize: {e}"))?;
    let value: ron::Value = ron::from_str(&text).map_err(|e| format!("the node does not serialize: {e}"))?;
    let fields = match value {
        ron::Value::Map(m) => m.into_iter().next().map(|(_, v)| v),
        _ => None,
    };
    let Some(ron::Value::Map(fields)) = fields else {
        return Err("the node's fields could not be read".into());
    };
    let v = fields.into_iter().find(|(k, _)| matches!(k, ron::Value::String(s) if s == field)).map(|(_, v)| v);
    let v = match v {
        Some(ron::Value::Option(Some(inner))) => *inner,
        Some(ron::Value::Option(None)) | None => {
            return Err(format!("`{field}` has no value in the node (the kind derives it when it is not given); generators without points need one: give `{field}` in the node, or points"));
        }
        Some(v) => v,
    };
    ron::to_string(&v).map_err(|e| format!("`{field}`: {e}"))
}

/// Why a field cannot follow a contour, with the fields of the kind that can.
fn not_varying(info: &NodeInfo, field: &str) -> String {
    let can: Vec<&str> = info.params.iter().filter(|p| p.varies).map(|p| p.name).collect();
    let which = if can.is_empty() { format!("no field of `{}` can", info.kind) } else { format!("fields of `{}` that can: {}", info.kind, can.join(", ")) };
    format!("`{field}` cannot follow a contour: a field that shapes the system (a section count, a port, a choice of form) is fixed for the run, and `{}` declares no contour for this one ({which})", info.kind)
}

/// A point's value: a number or an array of numbers (finite), or None for
/// any other value of the field's type (a string, a struct), which the
/// element reads ([`crate::element::Element::contour_point`]). Either way it
/// is inside the field's declared range (the node's spec with the value set
/// must raise no problem on this field).
fn point_value(text: &str, node_text: &str, info: &NodeInfo, field: &str) -> Result<Option<Vec<f64>>, String> {
    let opts = ron_options();
    let v: Option<Vec<f64>> = if let Ok(x) = opts.from_str::<f64>(text) {
        Some(vec![x])
    } else {
        opts.from_str::<Vec<f64>>(text).ok()
    };
    if let Some(v) = &v {
        if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
            return Err(format!("values must be finite, got {bad}"));
        }
        if v.is_empty() {
            return Err("an empty array".into());
        }
    }
    let replaces: &[&str] = info.set_replaces.iter().find(|(f, _)| *f == field).map_or(&[], |(_, r)| r);
    let edited = set_field(node_text, field, text, replaces)?;
    let spec: Box<dyn NodeSpec> = opts.from_str(&edited).map_err(|e| match &v {
        Some(_) => format!("`{text}` does not fit the field: {}", e.code),
        None => format!("`{text}` is not a number or an array of numbers, nor a value of the field: {}", e.code),
    })?;
    let problems: Vec<String> = spec.declared_problems().into_iter().filter(|p| p.field.as_deref() == Some(field)).map(|p| p.message).collect();
    if problems.is_empty() {
        Ok(v)
    } else {
        Err(problems.join("; "))
    }
}
