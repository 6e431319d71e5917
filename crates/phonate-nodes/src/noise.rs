//! Turbulence noise: a random pressure source in series with the flow where a
//! jet leaves a constriction, whose rms follows the Reynolds number of the
//! flow above a critical value (Flanagan & Cherry 1969; Stevens 1971; Sondhi &
//! Schroeter 1987; REFERENCE_NEXT.md §2, data/noise_source_models.csv).
//!
//! # The law
//!
//! ```text
//! P_n(t) = G · max(0, Re² − Re_c²) · w(t)          [dyn/cm²]
//! Re     = ρ·u·d/μ = 2ρ|U| / (μ·sqrt(π·A))         (u = U/A, d = 2·sqrt(A/π))
//! ```
//!
//! The form (Re² − Re_c² above Re_c) is Flanagan & Cherry's and Sondhi &
//! Schroeter's; their constants were not reached (REFERENCE_NEXT.md §2.1), so
//! the defaults are stated here: Re_c = 1700 with Re on the equivalent circular
//! diameter, as Elie & Laprie (2017) use after Sondhi & Schroeter, and
//! G = 2·10⁻⁵ dyn/cm², chosen so that U = 300 cm³/s through 0.1 cm²
//! (Re ≈ 6560) gives an rms of ≈ 800 dyn/cm², the scale of VocalTractLab's
//! /s/ source there (gain·v³·sqrt(A)·(1000/f_c)^1.5 = 1e-6·3000³·0.316·0.089
//! ≈ 760 dyn/cm², data/vtl_frication_source_parameters.csv).
//!
//! # Spectral shaping
//!
//! w(t) is Gaussian white noise through a one-pole low-pass at `cutoff_hz`
//! (y_n = a·y_{n−1} + (1 − a)·x_n, a = exp(−2π f_c/f_s)), scaled to unit rms:
//! flat below f_c and −6 dB/octave above, Shadle's (1985) /s/ source spectrum
//! (flat 0.8–4 kHz, −6 dB/oct to 10 kHz; data/fricative_spectra.csv), hence the
//! 4 kHz default.
//!
//! # Decisions
//!
//! - Explicit amplitude: the amplitude of step n+1 is computed from the flow
//!   accepted at step n, so the source is a known right-hand side and the
//!   system stays linear in it (the one-step lag is 23 µs at 44.1 kHz).
//! - The flow in Re is low-passed at 500 Hz first (one pole), as VocalTractLab
//!   does (`NOISE_CUTOFF_FREQ`, data/noise_source_models.csv): the amplitude
//!   follows the jet's mean flow, not the acoustic flow the source itself
//!   drives (without it, `fricative_s.ron` fed its own noise back into Re and
//!   reached bursts 28 times its rms).
//! - One sample of w is drawn per accepted step from the workspace generator
//!   ([`phonate_rng`]) seeded by `seed` (stream [`STREAM_NOISE`]), whatever the
//!   amplitude, so a seed gives the same stream on every run and job count.
//! - The constriction area for Re is `constriction_area_cm2`, or the area of
//!   the tube at `in` (the end-area hand-off); it is fixed for the run.

use phonate_core::element::{AcOutput, Complex, Element, Entry, Excite, LinearStamp, OutputInfo, Quantity, Setup, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::PortInfo;
use phonate_rng::{stream_seed, Xoshiro256};
use serde::{Deserialize, Serialize};

/// Stream index of the noise node under its seed.
pub const STREAM_NOISE: u64 = 0;
/// Stream index of a glottis model's aspiration source under its seed.
pub const STREAM_ASPIRATION: u64 = 1;

/// Reynolds number of flow `flow_cm3_s` through area `area_cm2` on the
/// equivalent circular diameter d = 2·sqrt(A/π): Re = 2ρ|U|/(μ·sqrt(πA)).
pub fn reynolds(rho_g_cm3: f64, mu_poise: f64, flow_cm3_s: f64, area_cm2: f64) -> f64 {
    if area_cm2 <= 0.0 {
        return 0.0;
    }
    2.0 * rho_g_cm3 * flow_cm3_s.abs() / (mu_poise * (std::f64::consts::PI * area_cm2).sqrt())
}

/// Corner of the one-pole low-pass on the flow that sets Re (VocalTractLab's 500 Hz).
pub const FLOW_CUTOFF_HZ: f64 = 500.0;

/// The seeded, low-passed noise of the law above and its current pressure.
#[derive(Clone, Debug)]
pub struct TurbulenceNoise {
    /// Pole of the flow's low-pass, and the low-passed flow, cm³/s.
    flow_pole: f64,
    flow_cm3_s: f64,
    gain_dyn_cm2: f64,
    critical_reynolds: f64,
    /// Pole of the one-pole low-pass.
    pole: f64,
    /// 1/rms of the low-pass output for unit white input, sqrt((1 + a)/(1 − a)).
    unit_rms: f64,
    seed: u64,
    rng: Xoshiro256,
    filtered: f64,
    pressure_dyn_cm2: f64,
}

impl TurbulenceNoise {
    pub fn new(law: &NoiseLaw, stream: u64, sample_rate_hz: f64) -> Self {
        let pole = (-2.0 * std::f64::consts::PI * law.cutoff_hz / sample_rate_hz).exp();
        let seed = stream_seed(law.seed, stream);
        TurbulenceNoise {
            flow_pole: (-2.0 * std::f64::consts::PI * FLOW_CUTOFF_HZ / sample_rate_hz).exp(),
            flow_cm3_s: 0.0,
            gain_dyn_cm2: law.gain_dyn_cm2,
            critical_reynolds: law.critical_reynolds,
            pole,
            unit_rms: ((1.0 + pole) / (1.0 - pole)).sqrt(),
            seed,
            rng: Xoshiro256::seed_from_u64(seed),
            filtered: 0.0,
            pressure_dyn_cm2: 0.0,
        }
    }
    /// Back to the start of the stream, silent.
    pub fn reset(&mut self) {
        self.rng = Xoshiro256::seed_from_u64(self.seed);
        self.filtered = 0.0;
        self.pressure_dyn_cm2 = 0.0;
        self.flow_cm3_s = 0.0;
    }
    /// Low-passes the accepted flow ([`FLOW_CUTOFF_HZ`]); returns the flow Re is taken of.
    pub fn smooth_flow(&mut self, flow_cm3_s: f64) -> f64 {
        self.flow_cm3_s = self.flow_pole * self.flow_cm3_s + (1.0 - self.flow_pole) * flow_cm3_s;
        self.flow_cm3_s
    }
    /// The rms of the source at Reynolds number `re`, dyn/cm².
    pub fn rms_dyn_cm2(&self, re: f64) -> f64 {
        self.gain_dyn_cm2 * (re * re - self.critical_reynolds * self.critical_reynolds).max(0.0)
    }
    /// Draws the next step's pressure for the Reynolds number of the accepted step.
    pub fn advance(&mut self, re: f64) {
        let x = self.rng.normal();
        self.filtered = self.pole * self.filtered + (1.0 - self.pole) * x;
        self.pressure_dyn_cm2 = self.rms_dyn_cm2(re) * self.unit_rms * self.filtered;
    }
    /// The pressure of the step being solved, dyn/cm².
    pub fn pressure_dyn_cm2(&self) -> f64 {
        self.pressure_dyn_cm2
    }
}

fn default_gain() -> f64 {
    2e-5
}
fn default_critical_reynolds() -> f64 {
    1700.0
}
fn default_cutoff() -> f64 {
    4000.0
}
fn default_seed() -> u64 {
    1
}

/// The constants of the noise law as a struct field of a glottis model
/// (`aspiration: (gain_dyn_cm2: …, critical_reynolds: …, cutoff_hz: …, seed: …)`);
/// every field has the noise node's default.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NoiseLaw {
    #[serde(default = "default_gain")]
    pub gain_dyn_cm2: f64,
    #[serde(default = "default_critical_reynolds")]
    pub critical_reynolds: f64,
    #[serde(default = "default_cutoff")]
    pub cutoff_hz: f64,
    #[serde(default = "default_seed")]
    pub seed: u64,
}

impl NoiseLaw {
    /// The problems of its values, reported at `field`.
    pub fn check(&self, c: &mut Checks, field: &str, sample_rate_hz: f64) {
        for (name, v) in [("gain_dyn_cm2", self.gain_dyn_cm2), ("critical_reynolds", self.critical_reynolds)] {
            if !(v.is_finite() && v >= 0.0) {
                c.push(field, format!("{name} must be >= 0, got {v}"));
            }
        }
        check_cutoff(c, field, self.cutoff_hz, sample_rate_hz);
    }
}

/// A cutoff is > 0 and below the Nyquist frequency, where the low-pass is defined.
fn check_cutoff(c: &mut Checks, field: &str, cutoff_hz: f64, sample_rate_hz: f64) {
    if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < 0.5 * sample_rate_hz) {
        c.push(field, format!("cutoff_hz must be > 0 and below half the sample rate ({} Hz), got {cutoff_hz}", 0.5 * sample_rate_hz));
    }
}

/// Turbulence noise at a constriction; see the module docs for the law,
/// its constants and the decisions. The node is an ideal pressure source
/// p_in − p_out = P_n(t) with its own flow unknown; in AC analysis it is a
/// short (P_n has no small-signal part) and it has no SPICE form.
///
/// The registered example is disabled: the conformance harness holds a
/// linear element's impulse response to its AC twin (here the short), which
/// the enabled source leaves by design (its amplitude grows as Re² of the
/// impulse's flow). The enabled source's law, stream and reset are checked
/// by this module's tests and `tests/tests/noise.rs`.
#[phonate_core::node(
    kind = "turbulence_noise",
    summary = "Turbulence noise: a seeded random pressure source in series with the flow, rms G(Re^2 - Re_c^2) above Re_c, low-passed",
    citation = "Flanagan & Cherry (1969); Stevens (1971); Sondhi & Schroeter (1987); constants: Elie & Laprie (2017), VocalTractLab, Shadle (1985)",
    ports = &[
        PortInfo { name: "in", doc: "upstream side (the constriction the jet leaves); positive flow runs in → out", grounded: false },
        PortInfo { name: "out", doc: "downstream side; p_in − p_out = P_n", grounded: false },
    ],
    example = r#"{"turbulence_noise": (constriction_area_cm2: 0.1, seed: 7, enabled: false)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseSpec {
    /// seed of the noise stream (same seed, same samples)
    #[param(unit = "-", range = "0 to 18446744073709551615", default = 1)]
    pub seed: u64,
    /// false silences the source (the node is then a short)
    #[param(unit = "bool", range = "true | false", default = true)]
    pub enabled: bool,
    /// gain G of the rms G(Re^2 - Re_c^2)
    #[param(unit = "dyn/cm^2", range = non_negative, default = 2e-5)]
    pub gain_dyn_cm2: f64,
    /// critical Reynolds number Re_c
    #[param(unit = "-", range = non_negative, default = 1700.0)]
    pub critical_reynolds: f64,
    /// corner of the one-pole low-pass of w(t)
    #[param(unit = "Hz", range = "> 0, below half the sample rate", default = 4000.0)]
    pub cutoff_hz: f64,
    /// area A of the constriction for Re
    #[param(unit = "cm^2", range = positive, default_text = "area of the tube at `in`")]
    pub constriction_area_cm2: Option<f64>,
}

impl BuildElement for NoiseSpec {
    fn build_element(&self, ctx: &BuildCtx, mut c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        check_cutoff(&mut c, "cutoff_hz", self.cutoff_hz, ctx.sample_rate_hz);
        let area = self.constriction_area_cm2.or(ctx.adjacent_area_cm2.first().copied().flatten());
        if area.is_none() {
            c.push("constriction_area_cm2", "not given, and no tube is connected at `in` to take it from");
        }
        // The amplitude follows the flow through the node: a side with
        // nothing else that conducts (only closed ends or flow sources) stops it.
        for (port, name) in [(0, "in"), (1, "out")] {
            if ctx.port_junction_conducts(port) == Some(false) {
                c.problems.push(FieldProblem::node(format!(
                    "no flow can run through the noise source: nothing else at the junction of `{}.{name}` conducts (only closed ends or flow sources); put it in series with the flow, between the constriction and the tube after it",
                    ctx.node_name
                )));
            }
        }
        c.into_result()?;
        let law = NoiseLaw { gain_dyn_cm2: self.gain_dyn_cm2, critical_reynolds: self.critical_reynolds, cutoff_hz: self.cutoff_hz, seed: self.seed };
        Ok(Box::new(Noise {
            noise: TurbulenceNoise::new(&law, STREAM_NOISE, ctx.sample_rate_hz),
            enabled: self.enabled,
            area_cm2: area.expect("checked"),
            rho_g_cm3: ctx.constants.rho_g_cm3,
            mu_poise: ctx.constants.mu_poise,
            ports: [Unknown::GROUND; 2],
            u: Unknown::GROUND,
            e: None,
            reynolds: 0.0,
        }))
    }
}

struct Noise {
    noise: TurbulenceNoise,
    enabled: bool,
    area_cm2: f64,
    rho_g_cm3: f64,
    mu_poise: f64,
    ports: [Unknown; 2],
    u: Unknown,
    e: Option<[Entry; 4]>,
    /// Re of the last accepted step (the `reynolds` output).
    reynolds: f64,
}

impl Element for Noise {
    fn setup(&mut self, s: &mut Setup) {
        self.ports = [s.port(0), s.port(1)];
        self.u = s.unknown("u", Quantity::Flow);
        let [a, b] = self.ports;
        self.e = Some([s.entry(a, self.u), s.entry(b, self.u), s.entry(self.u, a), s.entry(self.u, b)]);
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        let e = self.e.expect("setup before stamp");
        // KCL: U leaves `in`, enters `out`; branch row: p_in − p_out = P_n.
        s.g(e[0], 1.0);
        s.g(e[1], -1.0);
        s.g(e[2], 1.0);
        s.g(e[3], -1.0);
    }
    fn excite(&self, ctx: &mut Excite) {
        if self.enabled {
            ctx.add(self.u, self.noise.pressure_dyn_cm2());
        }
    }
    fn accept(&mut self, view: &View) {
        let flow = self.noise.smooth_flow(view.x(self.u));
        self.reynolds = reynolds(self.rho_g_cm3, self.mu_poise, flow, self.area_cm2);
        self.noise.advance(self.reynolds);
    }
    fn reset(&mut self) {
        self.noise.reset();
        self.reynolds = 0.0;
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        vec![OutputInfo::instant("flow", "cm3_s"), OutputInfo::instant("pressure", "dyn_cm2"), OutputInfo::instant("reynolds", "1")]
    }
    fn output(&self, idx: usize, view: &View) -> f64 {
        match idx {
            0 => view.x(self.u),
            // The source's pressure in the step just accepted: p_in − p_out.
            1 => view.x(self.ports[0]) - view.x(self.ports[1]),
            _ => self.reynolds,
        }
    }
    fn ac_output(&self, idx: usize, ctx: &mut AcOutput) -> bool {
        if idx != 0 {
            return false;
        }
        ctx.term(self.u, Complex { re: 1.0, im: 0.0 });
        true
    }
    fn metadata(&self) -> Vec<(&'static str, String)> {
        vec![
            ("law", "P_n = G (Re^2 - Re_c^2) w(t) above Re_c, Re = 2 rho |U| / (mu sqrt(pi A)) of the flow low-passed at 500 Hz, amplitude from the previous accepted step".into()),
            ("constriction_area_cm2", format!("{}", self.area_cm2)),
            ("enabled", format!("{}", self.enabled)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_flow_through_a_circle_expect_reynolds_on_its_diameter() {
        // U = 300 cm³/s through 0.1 cm²: u = 3000 cm/s, d = 2 sqrt(0.1/π) =
        // 0.356825 cm, ν = μ/ρ = 1.86e-4/1.14e-3: Re = u d/ν = 6560.9 (hand
        // computation; 1e-4 covers its rounding).
        let re = reynolds(1.14e-3, 1.86e-4, 300.0, 0.1);
        assert!((re - 6560.9).abs() < 0.7, "{re}");
        assert_eq!(reynolds(1.14e-3, 1.86e-4, 300.0, 0.0), 0.0);
    }

    #[test]
    fn when_noise_drawn_expect_the_law_rms_and_silence_below_re_c() {
        // rms over 200 000 draws of unit-rms noise: standard error of the
        // variance ≈ sqrt(2/N_eff), N_eff ≈ N(1 − a)/(1 + a) ≈ 55 000 at
        // 4 kHz / 44.1 kHz, so 0.6 %; 3 % is 5 standard errors.
        let law = NoiseLaw { gain_dyn_cm2: 2e-5, critical_reynolds: 1700.0, cutoff_hz: 4000.0, seed: 3 };
        let mut n = TurbulenceNoise::new(&law, STREAM_NOISE, 44100.0);
        let re = 6000.0;
        let expected = 2e-5 * (6000.0f64.powi(2) - 1700.0f64.powi(2));
        let mut sum2 = 0.0;
        let count = 200_000;
        for _ in 0..count {
            n.advance(re);
            sum2 += n.pressure_dyn_cm2().powi(2);
        }
        let rms = (sum2 / count as f64).sqrt();
        assert!((rms / expected - 1.0).abs() < 0.03, "{rms} vs {expected}");
        n.advance(1000.0);
        assert_eq!(n.pressure_dyn_cm2(), 0.0);
    }

    #[test]
    fn when_noise_reset_expect_the_same_stream_and_another_seed_differs() {
        let law = NoiseLaw { gain_dyn_cm2: 1.0, critical_reynolds: 0.0, cutoff_hz: 4000.0, seed: 3 };
        let draw = |n: &mut TurbulenceNoise| (0..100).map(|_| { n.advance(1.0); n.pressure_dyn_cm2() }).collect::<Vec<_>>();
        let mut a = TurbulenceNoise::new(&law, STREAM_NOISE, 44100.0);
        let first = draw(&mut a);
        a.reset();
        assert_eq!(draw(&mut a), first);
        let mut b = TurbulenceNoise::new(&NoiseLaw { seed: 4, ..law.clone() }, STREAM_NOISE, 44100.0);
        assert_ne!(draw(&mut b), first);
        let mut c = TurbulenceNoise::new(&law, STREAM_ASPIRATION, 44100.0);
        assert_ne!(draw(&mut c), first, "the aspiration stream of a seed is not the noise stream");
    }
}
