//! Each check can fail: deliberately broken node kinds (a wrong Jacobian, an
//! allocating load, a field lost on serialization, state kept across reset, an
//! AC stamp the time domain does not have) fail exactly their check, and a
//! correct nonlinear node of the same family passes every check.

use phonate_core::element::{AcOutput, AcStamp, Complex, Element, Entry, LinearStamp, Load, OutputInfo, Pair, Setup, Unknown, View};
use phonate_core::spec::{BuildCtx, FieldProblem};
use phonate_core::{NodeInfo, NodeKind, NodeSpec, ParamInfo, PortInfo};
use phonate_testkit::counting::allocations_on_this_thread;
use phonate_testkit::{check_all, Check, Config, Outcome};
use serde::{Deserialize, Serialize};

phonate_testkit::install_counting_allocator!();

const PORTS: &[PortInfo] = &[
    PortInfo { name: "a", doc: "first terminal; positive flow a → b", grounded: false },
    PortInfo { name: "b", doc: "second terminal", grounded: false },
];

fn info(kind: &'static str, example: &'static str) -> NodeInfo {
    NodeInfo {
        kind,
        summary: "test node of phonate-testkit",
        citation: "-",
        ports: PORTS,
        ports_conduct: true,
        params: &[ParamInfo { name: "k", unit: "-", range: "> 0", default: "required", doc: "coefficient", varies: false, typical: None }],
        example,
        set_replaces: &[],
    }
}

/// What is wrong with a test node.
#[derive(Copy, Clone, PartialEq)]
enum Flaw {
    None,
    /// dF/dv = 2kv² instead of 3kv².
    Jacobian,
    /// `load` allocates a Vec at every call.
    Allocates,
    /// An output counts accepted steps and `reset` does not clear it.
    KeepsStateAcrossReset,
    /// A linear conductance whose `stamp_ac` adds an admittance the time domain lacks.
    AcOnlyAdmittance,
    /// A correct linear conductance U = k·(p_a − p_b).
    Linear,
}

/// Cubic conductance U = k·(p_a − p_b)³ (nonlinear), or linear U = k·(p_a − p_b).
struct TestElement {
    k: f64,
    flaw: Flaw,
    a: Unknown,
    b: Unknown,
    pair: Option<Pair>,
    steps: u64,
}

impl TestElement {
    fn boxed(k: f64, flaw: Flaw) -> Box<dyn Element> {
        Box::new(TestElement { k, flaw, a: Unknown::GROUND, b: Unknown::GROUND, pair: None, steps: 0 })
    }
    fn linear(&self) -> bool {
        matches!(self.flaw, Flaw::KeepsStateAcrossReset | Flaw::AcOnlyAdmittance | Flaw::Linear)
    }
}

impl Element for TestElement {
    fn setup(&mut self, s: &mut Setup) {
        self.a = s.port(0);
        self.b = s.port(1);
        self.pair = Some(s.pair(self.a, self.b));
    }
    fn is_nonlinear(&self) -> bool {
        !self.linear()
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        if self.linear() {
            s.pair_g(self.pair.as_ref().unwrap(), self.k);
        }
    }
    fn stamp_ac(&self, s: &mut AcStamp) {
        if self.flaw == Flaw::AcOnlyAdmittance {
            let p = self.pair.as_ref().unwrap();
            let y = Complex { re: 0.5 * self.k, im: 0.0 };
            let minus = Complex { re: -y.re, im: 0.0 };
            s.add(p.aa, y);
            s.add(p.bb, y);
            s.add(p.ab, minus);
            s.add(p.ba, minus);
        }
    }
    fn load(&self, ctx: &mut Load) {
        let p = self.pair.as_ref().unwrap();
        let v = ctx.x(self.a) - ctx.x(self.b);
        let i = self.k * v * v * v;
        let mut di = 3.0 * self.k * v * v;
        if self.flaw == Flaw::Jacobian {
            di = 2.0 * self.k * v * v;
        }
        if self.flaw == Flaw::Allocates {
            let scratch = std::hint::black_box(vec![v; 4]);
            di += 0.0 * scratch[0];
        }
        ctx.f(self.a, i);
        ctx.f(self.b, -i);
        let entries: [(Entry, f64); 4] = [(p.aa, di), (p.ab, -di), (p.ba, -di), (p.bb, di)];
        for (e, v) in entries {
            ctx.df(e, v);
        }
    }
    fn accept(&mut self, _view: &View) {
        self.steps += 1;
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        vec![OutputInfo::instant("flow", "cm3_s")]
    }
    fn output(&self, _idx: usize, v: &View) -> f64 {
        let dv = v.x(self.a) - v.x(self.b);
        let u = if self.linear() { self.k * dv } else { self.k * dv * dv * dv };
        if self.flaw == Flaw::KeepsStateAcrossReset {
            u + self.steps as f64
        } else {
            u
        }
    }
    fn ac_output(&self, _idx: usize, ctx: &mut AcOutput) -> bool {
        if !self.linear() {
            return false;
        }
        ctx.term(self.a, Complex { re: self.k, im: 0.0 });
        ctx.term(self.b, Complex { re: -self.k, im: 0.0 });
        true
    }
}

macro_rules! test_kind {
    ($spec:ident, $tag:literal, $example:literal, $flaw:expr) => {
        #[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
        #[serde(deny_unknown_fields)]
        struct $spec {
            k: f64,
        }
        phonate_core::inventory::submit! { NodeKind { info: || info($tag, $example) } }
        #[typetag::serde(name = $tag)]
        impl NodeSpec for $spec {
            fn info(&self) -> NodeInfo {
                info($tag, $example)
            }
            fn build(&self, _ctx: &BuildCtx) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
                Ok(TestElement::boxed(self.k, $flaw))
            }
        }
    };
}

// k = 1e-7 cm³/s per (dyn/cm²)³: about 100 cm³/s at a 1000 dyn/cm² drop, like a glottis.
test_kind!(CubicSpec, "testkit_cubic", r#"{"testkit_cubic": (k: 1e-7)}"#, Flaw::None);
test_kind!(WrongJacobianSpec, "testkit_wrong_jacobian", r#"{"testkit_wrong_jacobian": (k: 1e-7)}"#, Flaw::Jacobian);
test_kind!(AllocatingSpec, "testkit_allocating", r#"{"testkit_allocating": (k: 1e-7)}"#, Flaw::Allocates);
test_kind!(UnresetSpec, "testkit_unreset", r#"{"testkit_unreset": (k: 0.05)}"#, Flaw::KeepsStateAcrossReset);
test_kind!(AcOnlySpec, "testkit_ac_admittance", r#"{"testkit_ac_admittance": (k: 0.05)}"#, Flaw::AcOnlyAdmittance);

/// A linear conductance whose `gain` is skipped on serialization: the example's
/// value 2.0 comes back as the default 1.0.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct LossySerdeSpec {
    k: f64,
    #[serde(skip_serializing, default = "one")]
    gain: f64,
}
fn one() -> f64 {
    1.0
}
const LOSSY_EXAMPLE: &str = r#"{"testkit_lossy_serde": (k: 0.05, gain: 2.0)}"#;
phonate_core::inventory::submit! { NodeKind { info: || info("testkit_lossy_serde", LOSSY_EXAMPLE) } }
#[typetag::serde(name = "testkit_lossy_serde")]
impl NodeSpec for LossySerdeSpec {
    fn info(&self) -> NodeInfo {
        info("testkit_lossy_serde", LOSSY_EXAMPLE)
    }
    fn build(&self, _ctx: &BuildCtx) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        Ok(TestElement::boxed(self.k * self.gain, Flaw::Linear))
    }
}

fn lookup(kind: &str) -> NodeInfo {
    phonate_nodes::link();
    phonate_core::params::lookup(kind).unwrap_or_else(|| panic!("test kind `{kind}` is not registered"))
}

/// Runs every check and returns the checks that failed, printing the report.
fn failed_checks(kind: &str) -> Vec<Check> {
    let report = check_all(&lookup(kind), &Config::default(), Some(&allocations_on_this_thread));
    println!("{report}");
    for e in report.failures() {
        assert_eq!(e.kind, kind);
        assert!(e.to_string().contains(kind), "the message names the kind: {e}");
    }
    report.failures().iter().map(|e| e.check).collect()
}

#[test]
fn when_correct_cubic_conductance_expect_every_check_passes() {
    assert_eq!(failed_checks("testkit_cubic"), vec![]);
}

#[test]
fn when_jacobian_has_wrong_factor_expect_only_jacobian_check_fails() {
    // 2kv² instead of 3kv²: a 33% error in every entry, far above the 1e-5 tolerance.
    assert_eq!(failed_checks("testkit_wrong_jacobian"), vec![Check::Jacobian]);
}

#[test]
fn when_load_allocates_expect_only_no_allocation_check_fails() {
    assert_eq!(failed_checks("testkit_allocating"), vec![Check::NoAllocation]);
    let e = phonate_testkit::check_no_allocation(&lookup("testkit_allocating"), &Config::default(), &allocations_on_this_thread).unwrap_err();
    // Once per Newton load and once per stamp round: both are reported.
    assert!(e.detail.contains("load: 100 allocations in 100 calls"), "{e}");
    assert!(e.detail.contains("Transient::step"), "{e}");
}

#[test]
fn when_field_is_skipped_on_serialization_expect_only_round_trip_fails() {
    assert_eq!(failed_checks("testkit_lossy_serde"), vec![Check::RoundTrip]);
    let e = phonate_testkit::check_round_trip(&lookup("testkit_lossy_serde")).unwrap_err();
    assert!(e.detail.contains("gain: 2.0") && e.detail.contains("gain: 1.0"), "{e}");
}

#[test]
fn when_state_survives_reset_expect_only_determinism_fails() {
    assert_eq!(failed_checks("testkit_unreset"), vec![Check::Determinism]);
}

#[test]
fn when_ac_stamp_has_no_time_domain_twin_expect_only_frequency_response_fails() {
    assert_eq!(failed_checks("testkit_ac_admittance"), vec![Check::FrequencyResponse]);
}

#[test]
fn when_allocation_counter_is_not_installed_expect_the_check_refuses() {
    let e = phonate_testkit::check_no_allocation(&lookup("testkit_cubic"), &Config::default(), &|| 0).unwrap_err();
    assert_eq!(e.check, Check::NoAllocation);
    assert!(e.detail.contains("install_counting_allocator"), "{e}");
}

#[test]
fn when_kind_has_no_example_expect_round_trip_fails_naming_it() {
    let e = phonate_testkit::check_round_trip(&info("testkit_no_example", "")).unwrap_err();
    assert_eq!((e.kind.as_str(), e.check), ("testkit_no_example", Check::RoundTrip));
    assert!(e.detail.contains("no RON example"), "{e}");
}

#[test]
fn when_linear_builtin_resistance_expect_jacobian_skipped_and_response_passes() {
    let report = check_all(&lookup("resistance"), &Config::default(), Some(&allocations_on_this_thread));
    println!("{report}");
    assert!(report.passed(), "{report}");
    assert!(matches!(report.results[2].1, Ok(Outcome::Skipped(_))));
    assert!(matches!(report.results[5].1, Ok(Outcome::Passed(_))));
}

#[test]
fn when_example_takes_its_area_from_an_adjacent_tube_expect_harness_adds_tubes_and_checks_pass() {
    // The documented examples of the radiation load and the orifice read the
    // mouth and tract-inlet areas from the connected tube.
    for (kind, example) in [("flanagan_radiation", r#"{"flanagan_radiation": ()}"#), ("orifice", r#"{"orifice": (area1_cm2: 0.05)}"#)] {
        let info = NodeInfo { example, ..lookup(kind) };
        let h = phonate_testkit::harness::harness(&info, &Config::default(), phonate_testkit::harness::Drive::PRESSURE).unwrap();
        assert!(h.tubes, "{kind}: the harness should add tubes\n{}", h.text);
        let report = check_all(&info, &Config::default(), Some(&allocations_on_this_thread));
        println!("{report}");
        assert!(report.passed(), "{report}");
    }
}
