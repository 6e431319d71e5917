//! The six conformance checks. Each builds its own harness ([`crate::harness`])
//! so they can run in any order and in parallel.

use phonate_core::ac::{self, AcPorts};
use phonate_core::circuit::Circuit;
use phonate_core::element::{OutputKind, View};
use phonate_core::harness::{load_element, unknown_scales, StampBuffers};
use phonate_core::transient::Transient;
use phonate_core::{NodeInfo, NodeSpec};
use phonate_rng::Xoshiro256;

use crate::harness::{harness, parse_example, Drive, Harness};
use crate::{Check, Config, ConformanceError, Outcome};

type CheckResult = Result<Outcome, ConformanceError>;

fn fail(info: &NodeInfo, check: Check, detail: impl Into<String>) -> ConformanceError {
    ConformanceError::new(info.kind, check, detail)
}

fn ron_text(info: &NodeInfo, spec: &dyn NodeSpec, what: &str) -> Result<String, ConformanceError> {
    ron::to_string(spec).map_err(|e| fail(info, Check::RoundTrip, format!("the {what} spec does not serialize: {e}")))
}

/// The example parses; serialized back it carries the kind's tag; re-parsed and
/// re-serialized it gives the same RON text and the same field values (compared
/// by their `Debug` form, which catches fields skipped on serialization).
pub fn check_round_trip(info: &NodeInfo) -> CheckResult {
    let spec0 = parse_example(info)?;
    if spec0.info().kind != info.kind {
        return Err(fail(info, Check::RoundTrip, format!("the example parses as kind `{}`, but its NodeSpec::info() says `{}`", info.kind, spec0.info().kind)));
    }
    let s1 = ron_text(info, spec0.as_ref(), "parsed")?;
    if !s1.starts_with(&format!("{{\"{}\":", info.kind)) {
        return Err(fail(info, Check::RoundTrip, format!("serialized as `{s1}`, which is not tagged `{{\"{}\": …}}`", info.kind)));
    }
    let opts = ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    let spec1: Box<dyn NodeSpec> = opts.from_str(&s1).map_err(|e| fail(info, Check::RoundTrip, format!("the serialized spec `{s1}` does not parse back: {e}")))?;
    let s2 = ron_text(info, spec1.as_ref(), "re-parsed")?;
    if s1 != s2 {
        return Err(fail(info, Check::RoundTrip, format!("serialization is not stable:\n  first:  {s1}\n  second: {s2}")));
    }
    let (d0, d1) = (format!("{spec0:?}"), format!("{spec1:?}"));
    if d0 != d1 {
        return Err(fail(info, Check::RoundTrip, format!("fields change in the round trip through `{s1}`:\n  parsed:    {d0}\n  re-parsed: {d1}")));
    }
    Ok(Outcome::Passed(s1))
}

/// Runs `steps` steps and returns every probe's samples.
fn run(t: &mut Transient, steps: usize) -> Result<Vec<Vec<f64>>, String> {
    let mut out = vec![Vec::with_capacity(steps); t.circuit.probes.len()];
    for k in 0..steps {
        t.step().map_err(|e| format!("step {k}: {e}"))?;
        for (o, v) in out.iter_mut().zip(t.probe_values()) {
            o.push(*v);
        }
    }
    Ok(out)
}

fn transient(info: &NodeInfo, check: Check, h: &Harness) -> Result<Transient, ConformanceError> {
    let c = Circuit::build(&h.graph).map_err(|e| fail(info, check, format!("the harness circuit does not build: {e}")))?;
    Transient::new(c).map_err(|e| fail(info, check, format!("the harness cannot run: {e}")))
}

/// The example builds inside the harness and, unless it is AC-only, runs
/// `cfg.steps` steps under the pressure drive with finite probes.
pub fn check_build(info: &NodeInfo, cfg: &Config) -> CheckResult {
    let h = harness(info, cfg, Drive::PRESSURE)?;
    let c = Circuit::build(&h.graph).map_err(|e| fail(info, Check::Build, format!("the harness circuit does not build: {e}\n{}", h.text)))?;
    let tubes = if h.tubes { ", with adjacent tubes" } else { "" };
    if !h.transient_capable {
        return Ok(Outcome::Passed(format!("{} unknowns{tubes}; AC-only, not stepped", c.n_unknowns())));
    }
    let n = c.n_unknowns();
    let mut t = Transient::new(c).map_err(|e| fail(info, Check::Build, format!("the harness cannot run: {e}")))?;
    let probes = run(&mut t, cfg.steps).map_err(|e| fail(info, Check::Build, format!("the harness run fails at {e}\n{}", h.text)))?;
    for (p, s) in t.circuit.probes.iter().zip(&probes) {
        if let Some(k) = s.iter().position(|v| !v.is_finite()) {
            return Err(fail(info, Check::Build, format!("probe `{}` is {} at step {k}", p.name, s[k])));
        }
    }
    Ok(Outcome::Passed(format!("{n} unknowns{tubes}; {} steps", cfg.steps)))
}

/// For nonlinear elements: at `cfg.jacobian_states` states (harness solution
/// snapshots under the pressure drive, each perturbed by up to 5% of every
/// unknown's typical scale), every entry of dF/dx and dQ/dx written by `load`
/// matches the central difference of F and Q with step h_j = 1e-6·(|x_j| + s_j).
/// The error of entry (i, j) is measured as a change of row i for a typical
/// change s_j of unknown j, |J_an − J_fd|·s_j, and must stay below
/// `cfg.jacobian_rtol`·(max_k |J_fd(i, k)|·s_k + |F_i|) (the row's own scale).
/// Entries the element depends on but never declared show up as J_an = 0.
pub fn check_jacobian(info: &NodeInfo, cfg: &Config) -> CheckResult {
    let h = harness(info, cfg, Drive::PRESSURE)?;
    if !h.nonlinear {
        return Ok(Outcome::Skipped("linear element: G and C are constant stamps".into()));
    }
    let mut snapshots = Vec::new();
    let c = Circuit::build(&h.graph).map_err(|e| fail(info, Check::Jacobian, format!("the harness circuit does not build: {e}")))?;
    let n = c.n_unknowns() + 1;
    let circuit = if h.transient_capable {
        let mut t = transient(info, Check::Jacobian, &h)?;
        let every = (cfg.steps / cfg.jacobian_states.max(1)).max(1);
        for k in 0..cfg.steps {
            t.step().map_err(|e| fail(info, Check::Jacobian, format!("the harness run fails at step {k}: {e}")))?;
            if (k + 1) % every == 0 && snapshots.len() < cfg.jacobian_states {
                snapshots.push((t.t_s(), t.x().to_vec()));
            }
        }
        t.circuit
    } else {
        snapshots = (0..cfg.jacobian_states).map(|_| (0.0, vec![0.0; n])).collect();
        c
    };
    let dut = circuit.element_index("dut").expect("the harness names the node under test `dut`");
    let scales = unknown_scales(&circuit);
    let mut rng = Xoshiro256::seed_from_u64(cfg.seed);
    let mut worst = (0.0f64, String::new());
    for (t_s, base) in &snapshots {
        let x: Vec<f64> = base.iter().enumerate().map(|(i, v)| if i == 0 { 0.0 } else { v + 0.05 * scales[i] * rng.symmetric() }).collect();
        let l0 = load_element(&circuit, dut, &x, *t_s);
        let mut fd_f = vec![0.0; n * n];
        let mut fd_q = vec![0.0; n * n];
        for j in 1..n {
            let hj = 1e-6 * (x[j].abs() + scales[j]);
            let mut xp = x.clone();
            xp[j] += hj;
            let mut xm = x.clone();
            xm[j] -= hj;
            let (lp, lm) = (load_element(&circuit, dut, &xp, *t_s), load_element(&circuit, dut, &xm, *t_s));
            for i in 1..n {
                fd_f[i * n + j] = (lp.f[i] - lm.f[i]) / (2.0 * hj);
                fd_q[i * n + j] = (lp.q[i] - lm.q[i]) / (2.0 * hj);
            }
        }
        for (what, an, fd, val) in [("dF/dx", &l0.df, &fd_f, &l0.f), ("dQ/dx", &l0.dq, &fd_q, &l0.q)] {
            for i in 1..n {
                let row_scale = (1..n).map(|k| fd[i * n + k].abs() * scales[k]).fold(0.0, f64::max) + val[i].abs();
                for j in 1..n {
                    let (a, d) = (an[i * n + j], fd[i * n + j]);
                    let err = (a - d).abs() * scales[j];
                    let allowed = cfg.jacobian_rtol * row_scale;
                    let ratio = if allowed > 0.0 { err / allowed } else if err > 0.0 { f64::INFINITY } else { 0.0 };
                    if !(ratio <= 1.0) || !a.is_finite() {
                        let (rn, ru) = circuit.describe(i);
                        let (cn, cu) = circuit.describe(j);
                        return Err(fail(
                            info,
                            Check::Jacobian,
                            format!(
                                "{what} at row `{ru}` ({rn}), column `{cu}` ({cn}), t = {t_s:.6} s: analytic {a:e}, central difference {d:e} (error {err:e} × scale, allowed {allowed:e})"
                            ),
                        ));
                    }
                    if ratio > worst.0 {
                        worst = (ratio, format!("{what} ({}, {})", circuit.describe(i).1, circuit.describe(j).1));
                    }
                }
            }
        }
    }
    Ok(Outcome::Passed(format!("{} states; worst entry {} at {:.2e} of the tolerance", snapshots.len(), worst.1, worst.0)))
}

fn first_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> Option<(usize, usize, f64, f64)> {
    for (p, (x, y)) in a.iter().zip(b).enumerate() {
        for (k, (u, v)) in x.iter().zip(y).enumerate() {
            if u.to_bits() != v.to_bits() {
                return Some((p, k, *u, *v));
            }
        }
    }
    None
}

/// Two runs of `cfg.steps` steps with `Transient::reset` between them, and a
/// third run on a freshly built circuit, give bit-identical probe samples.
/// Skipped for AC-only kinds.
pub fn check_determinism(info: &NodeInfo, cfg: &Config) -> CheckResult {
    let h = harness(info, cfg, Drive::PRESSURE)?;
    if !h.transient_capable {
        return Ok(Outcome::Skipped("AC-only kind: not stepped".into()));
    }
    let runs_fail = |e: String| fail(info, Check::Determinism, format!("the harness run fails at {e}"));
    let mut t = transient(info, Check::Determinism, &h)?;
    let a = run(&mut t, cfg.steps).map_err(runs_fail)?;
    t.reset();
    let b = run(&mut t, cfg.steps).map_err(runs_fail)?;
    let names: Vec<String> = t.circuit.probes.iter().map(|p| p.name.clone()).collect();
    if let Some((p, k, u, v)) = first_difference(&a, &b) {
        return Err(fail(info, Check::Determinism, format!("after reset, probe `{}` differs at step {k}: {u:e} then {v:e} (state kept across reset?)", names[p])));
    }
    let mut fresh = transient(info, Check::Determinism, &h)?;
    let c = run(&mut fresh, cfg.steps).map_err(runs_fail)?;
    if let Some((p, k, u, v)) = first_difference(&a, &c) {
        return Err(fail(info, Check::Determinism, format!("a fresh build differs from the first run: probe `{}` at step {k}: {u:e} vs {v:e}", names[p])));
    }
    Ok(Outcome::Passed(format!("{} probes × {} steps bit-identical in 3 runs", a.len(), cfg.steps)))
}

/// Nothing allocates per step: `Transient::step` over `cfg.steps` steps of the
/// harness (after 20 warm-up steps), and, on the node alone, 100 rounds of
/// `stamp_linear`, `excite`, `load`, `stamp_ac`, `output` and `stored_energy`.
/// `allocations` reads a counter the caller installed (see [`crate::counting`]);
/// the check first verifies that the counter sees an allocation.
pub fn check_no_allocation(info: &NodeInfo, cfg: &Config, allocations: &dyn Fn() -> usize) -> CheckResult {
    let before = allocations();
    drop(std::hint::black_box(Box::new(std::hint::black_box(1u64))));
    if allocations() == before {
        return Err(fail(info, Check::NoAllocation, "the allocation counter did not see a Box::new: install phonate_testkit::install_counting_allocator!() in the test binary"));
    }
    let h = harness(info, cfg, Drive::PRESSURE)?;
    let mut step_allocs = None;
    let (circuit, x, t_s) = if h.transient_capable {
        let mut t = transient(info, Check::NoAllocation, &h)?;
        let runs_fail = |e: String| fail(info, Check::NoAllocation, format!("the harness run fails at {e}"));
        // The first steps may factor and set up the nonlinear fast path.
        run(&mut t, 20).map_err(runs_fail)?;
        let a0 = allocations();
        for k in 0..cfg.steps {
            t.step().map_err(|e| runs_fail(format!("step {k}: {e}")))?;
        }
        step_allocs = Some(allocations() - a0);
        let x = t.x().to_vec();
        let ts = t.t_s();
        (t.circuit, x, ts)
    } else {
        let c = Circuit::build(&h.graph).map_err(|e| fail(info, Check::NoAllocation, format!("the harness circuit does not build: {e}")))?;
        let n = c.n_unknowns() + 1;
        (c, vec![0.0; n], 0.0)
    };
    let dut = circuit.element_index("dut").expect("the harness names the node under test `dut`");
    let el = circuit.element(dut);
    let outputs = el.outputs();
    let instant: Vec<usize> = (0..outputs.len()).filter(|&i| outputs[i].kind == OutputKind::Instant).collect();
    let mut bufs = StampBuffers::new(&circuit);
    let dt = 1.0 / cfg.sample_rate_hz;
    let mut counts = [0usize; 5];
    let mut sink = 0.0;
    for round in 0..100 {
        let t = t_s + round as f64 * dt;
        let a = allocations();
        bufs.stamp_linear(&circuit, dut);
        let b = allocations();
        bufs.excite(&circuit, dut, t, dt);
        let c = allocations();
        if h.nonlinear {
            bufs.load(&circuit, dut, &x, t);
        }
        let d = allocations();
        sink += bufs.stamp_ac(&circuit, dut, 2.0 * std::f64::consts::PI * 1000.0);
        let e = allocations();
        let view = View::new_for_tests(&x, t);
        for &i in &instant {
            sink += el.output(i, &view);
        }
        sink += el.stored_energy(&view);
        let f = allocations();
        for (k, (u, v)) in [(a, b), (b, c), (c, d), (d, e), (e, f)].into_iter().enumerate() {
            counts[k] += v - u;
        }
    }
    std::hint::black_box(sink);
    let names = ["stamp_linear", "excite", "load", "stamp_ac", "output/stored_energy"];
    let mut bad: Vec<String> = counts.iter().zip(names).filter(|(c, _)| **c > 0).map(|(c, n)| format!("{n}: {c} allocations in 100 calls")).collect();
    if let Some(s) = step_allocs {
        if s > 0 {
            bad.push(format!("Transient::step: {s} allocations in {} steps", cfg.steps));
        }
    }
    if !bad.is_empty() {
        return Err(fail(info, Check::NoAllocation, bad.join("; ")));
    }
    Ok(Outcome::Passed(match step_allocs {
        Some(_) => format!("0 allocations in {} steps and 100 stamp rounds", cfg.steps),
        None => "AC-only: 0 allocations in 100 stamp rounds".into(),
    }))
}

/// The time-domain check: a source injects what its parameters promise
/// ([`crate::source`]), and a linear element's impulse response matches its
/// AC transfer ([`impulse_against_ac`]).
pub fn check_frequency_response(info: &NodeInfo, cfg: &Config) -> CheckResult {
    let source = crate::source::check_source_waveform(info, cfg)?;
    let response = impulse_against_ac(info, cfg)?;
    Ok(match (source, response) {
        (Outcome::Passed(s), Outcome::Passed(r) | Outcome::Skipped(r)) => Outcome::Passed(format!("{s}; {r}")),
        (Outcome::Skipped(_), r) => r,
    })
}

/// For linear, transient-capable elements: the response to a one-sample
/// volume-velocity impulse of 1 cm³ at port 0 (the difference of a run with the
/// impulse and one without, so sources inside the node cancel) has a DFT that
/// equals, times dt, the AC transfer H(j·2πf_a) at f_a = (fs/π)·tan(πf/fs): the
/// trapezoidal rule is the bilinear transform (as in
/// `tests/tests/tube.rs::when_trapezoidal_impulse_response_expect_bilinear_warped_ac_response`).
/// Compared for every probe with a linear AC form up to fs/4, relative to the
/// probe's peak |H|. Nonlinear kinds are skipped; AC-only kinds only need a
/// finite AC response.
pub fn impulse_against_ac(info: &NodeInfo, cfg: &Config) -> CheckResult {
    let quiet = Drive { pressure_cmh2o: 0.0, impulse_volume_cm3: 0.0 };
    let impulse = Drive { pressure_cmh2o: 0.0, impulse_volume_cm3: 1.0 };
    let h0 = harness(info, cfg, quiet)?;
    if h0.nonlinear {
        return Ok(Outcome::Skipped("nonlinear element: linearized only in AC".into()));
    }
    let h1 = harness(info, cfg, impulse)?;
    let c = Circuit::build(&h1.graph).map_err(|e| fail(info, Check::FrequencyResponse, format!("the harness circuit does not build: {e}")))?;
    let input_element = c.element_index("drive_u").expect("the harness has a flow drive `drive_u`");
    let n = cfg.response_steps;
    let fs = cfg.sample_rate_hz;
    let bins: Vec<usize> = (1..n / 4).step_by((n / 4 / 256).max(1)).collect();
    let fa: Vec<f64> = bins.iter().map(|&k| (fs / std::f64::consts::PI) * (std::f64::consts::PI * k as f64 / n as f64).tan()).collect();
    if !h1.transient_capable {
        let mut checked = 0;
        for p in &c.probes {
            let ports = AcPorts { input_element, output_element: p.element, output: p.output };
            let hz = ac::transfer(&c, &ports, &fa).map_err(|e| fail(info, Check::FrequencyResponse, format!("AC analysis fails for probe `{}`: {e}", p.name)))?;
            if hz.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
                return Err(fail(info, Check::FrequencyResponse, format!("non-finite AC response at probe `{}`", p.name)));
            }
            checked += 1;
        }
        return Ok(Outcome::Passed(format!("AC-only: finite AC response at {checked} probes")));
    }
    let runs_fail = |e: String| fail(info, Check::FrequencyResponse, format!("the harness run fails at {e}"));
    let with = run(&mut transient(info, Check::FrequencyResponse, &h1)?, n).map_err(runs_fail)?;
    let without = run(&mut transient(info, Check::FrequencyResponse, &h0)?, n).map_err(runs_fail)?;
    let dt = 1.0 / fs;
    let mut worst = (0.0f64, String::new());
    let mut compared = 0;
    for (pi, p) in c.probes.iter().enumerate() {
        if p.info.kind != OutputKind::Instant {
            continue;
        }
        let ports = AcPorts { input_element, output_element: p.element, output: p.output };
        let Ok(hz) = ac::transfer(&c, &ports, &fa) else { continue }; // no linear AC form
        let y: Vec<f64> = with[pi].iter().zip(&without[pi]).map(|(a, b)| a - b).collect();
        let peak_y = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let tail = y[n - n / 16..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if peak_y > 0.0 && tail > 1e-9 * peak_y {
            return Err(fail(info, Check::FrequencyResponse, format!("probe `{}`: the impulse response has not decayed after {n} steps (tail/peak {:.1e}); the node is unstable or nearly lossless in the harness", p.name, tail / peak_y)));
        }
        let spec = phonate_analysis::spectrum::fft(&y, n);
        let peak_h = hz.iter().map(|z| (z.re * z.re + z.im * z.im).sqrt()).fold(0.0, f64::max);
        if peak_h == 0.0 && peak_y == 0.0 {
            continue; // e.g. a port held at p = 0 by an open end
        }
        for (i, &k) in bins.iter().enumerate() {
            let d = spec[k] * dt;
            let err = ((d.re - hz[i].re).powi(2) + (d.im - hz[i].im).powi(2)).sqrt() / peak_h.max(1e-300);
            if !(err <= cfg.response_rtol) {
                return Err(fail(
                    info,
                    Check::FrequencyResponse,
                    format!(
                        "probe `{}` at {:.1} Hz: DFT of the impulse response {:.6e}{:+.6e}i, AC at the warped {:.1} Hz {:.6e}{:+.6e}i (error {err:.2e} of the peak, allowed {:.0e})",
                        p.name, k as f64 * fs / n as f64, d.re, d.im, fa[i], hz[i].re, hz[i].im, cfg.response_rtol
                    ),
                ));
            }
            if err >= worst.0 {
                worst = (err, p.name.clone());
            }
        }
        compared += 1;
    }
    if compared == 0 {
        return Err(fail(info, Check::FrequencyResponse, "no probe of the harness has a linear AC form"));
    }
    Ok(Outcome::Passed(format!("{compared} probes × {} bins to {:.0} Hz; worst error {:.2e} of the peak ({})", bins.len(), fs / 4.0, worst.0, worst.1)))
}
