//! Sources: the lung pressure source and the volume-velocity source.
//!
//! The lung pressure is an ideal pressure source behind the trachea (Ishizaka &
//! Flanagan 1972, p.1242: constant subglottal pressure P_s), with a raised-cosine
//! onset ramp so the glottis starts from rest without a step. The volume-velocity
//! source drives a tract at its glottal end (Childers A10.5: the glottal flow as the
//! tract's source); its pulse train is Rosenberg's (1971) trigonometric pulse.
//!
//! A frequency that follows a contour advances a phase, φ(t) = ∫ f0 dt
//! ([`PhaseClock`]), so each pulse keeps its shape while F0 changes; f0·t
//! would jump in phase at every change.

use std::cell::Cell;
use std::f64::consts::PI;

use phonate_core::constants::DYN_CM2_PER_CMH2O;
use phonate_core::element::{ParamEffect, ParamUpdate, AcOutput, Complex, Element, Entry, Excite, LinearStamp, OutputInfo, Quantity, Setup, SpiceWriter, Unknown, View};
use phonate_core::spec::{BuildCtx, BuildElement, Checks, FieldProblem};
use phonate_core::PortInfo;
use serde::{Deserialize, Serialize};

/// Lung pressure: an ideal pressure source from the atmosphere to `out`.
///
/// P(t) = P_L · r(t), r = ½(1 − cos(π (t − delay)/onset)) during the onset, 1 after.
/// The flow out of the source is an unknown of the system (the subglottal flow).
/// `pressure_cmh2o` may follow a contour (the ramp still multiplies it);
/// `onset_s` and `delay_s` are fixed: they shape the start in time, which a
/// contour on the pressure already describes point by point.
#[phonate_core::node(
    kind = "pressure_source",
    summary = "Lung pressure: ideal pressure source with a raised-cosine onset ramp",
    citation = "Ishizaka & Flanagan (1972) p.1242 (constant subglottal pressure)",
    ports = &[PortInfo { name: "out", doc: "pressure P(t) above the atmosphere", grounded: true }],
    example = r#"{"pressure_source": (pressure_cmh2o: 8.0, onset_s: 0.01)}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct PressureSourceSpec {
    /// steady lung pressure
    #[param(unit = "cm H2O", range = non_negative, varies, typical = between(0.0, 40.0))] // IF72 Figs. 11-13 span 2-32 cm H2O (REFERENCE.md §2.10)
    pub pressure_cmh2o: f64,
    /// raised-cosine rise time (0 = step)
    #[param(unit = "s", range = non_negative, default = 0.01)]
    pub onset_s: f64,
    /// time before the rise starts
    #[param(unit = "s", range = non_negative, default = 0.0)]
    pub delay_s: f64,
}

impl BuildElement for PressureSourceSpec {
    fn build_element(&self, _ctx: &BuildCtx, c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        c.into_result()?;
        Ok(Box::new(PressureSource {
            p_dyn_cm2: self.pressure_cmh2o * DYN_CM2_PER_CMH2O,
            onset_s: self.onset_s,
            delay_s: self.delay_s,
            out: Unknown::GROUND,
            i: Unknown::GROUND,
            e_out_i: None,
            e_i_out: None,
        }))
    }
}

struct PressureSource {
    p_dyn_cm2: f64,
    onset_s: f64,
    delay_s: f64,
    out: Unknown,
    i: Unknown,
    e_out_i: Option<Entry>,
    e_i_out: Option<Entry>,
}

impl PressureSource {
    fn value(&self, t: f64) -> f64 {
        let tau = t - self.delay_s;
        if tau <= 0.0 {
            0.0
        } else if tau >= self.onset_s {
            self.p_dyn_cm2
        } else {
            self.p_dyn_cm2 * 0.5 * (1.0 - (PI * tau / self.onset_s).cos())
        }
    }
}

impl Element for PressureSource {
    fn set_param(&mut self, u: &ParamUpdate) -> Result<ParamEffect, String> {
        match u.field() {
            // The onset ramp still multiplies: a contour replaces the steady value.
            "pressure_cmh2o" => self.p_dyn_cm2 = u.scalar() * DYN_CM2_PER_CMH2O,
            f => return Err(format!("`{f}` cannot follow a contour")),
        }
        Ok(ParamEffect::Local)
    }

    fn setup(&mut self, s: &mut Setup) {
        self.out = s.port(0);
        self.i = s.unknown("u_source", Quantity::Flow);
        // KCL at `out`: the source pushes i into the node (−i leaves).
        self.e_out_i = Some(s.entry(self.out, self.i));
        // Branch row: p_out = P(t).
        self.e_i_out = Some(s.entry(self.i, self.out));
    }
    fn stamp_linear(&self, s: &mut LinearStamp) {
        s.g(self.e_out_i.unwrap(), -1.0);
        s.g(self.e_i_out.unwrap(), 1.0);
    }
    fn excite(&self, ctx: &mut Excite) {
        let v = self.value(ctx.t_s());
        ctx.add(self.i, v);
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        vec![OutputInfo::instant("flow", "cm3_s"), OutputInfo::instant("pressure", "dyn_cm2")]
    }
    fn output(&self, idx: usize, v: &View) -> f64 {
        match idx {
            0 => v.x(self.i),
            // The value the source promises (its branch row makes p_out equal
            // it), so the testkit can hold what it injects to it.
            _ => self.value(v.t_s()),
        }
    }
    fn ac_output(&self, idx: usize, ctx: &mut AcOutput) -> bool {
        ctx.term(if idx == 0 { self.i } else { self.out }, Complex { re: 1.0, im: 0.0 });
        true
    }
    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        let out = w.node(self.out);
        let mut pwl = String::from("PWL(0 0");
        let n = 16;
        for k in 0..=n {
            let t = self.delay_s + self.onset_s * k as f64 / n as f64;
            pwl.push_str(&format!(" {:.17e} {:.17e}", t, self.value(t)));
        }
        pwl.push(')');
        let name = w.voltage_source(&out, "0", &pwl);
        w.measure("flow", format!("-i({name})"));
        w.measure("pressure", format!("v({out})"));
        true
    }
}

/// Waveform of the volume-velocity source.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum Waveform {
    /// A discrete impulse at t = 0: volume `volume_cm3` delivered in one sample.
    Impulse { volume_cm3: f64 },
    /// Rosenberg (1971) pulses: rise ½(1 − cos(πt/Tp)), fall cos(π(t − Tp)/(2Tn)),
    /// Tp = OQ·T·SQ/(1 + SQ), Tn = OQ·T/(1 + SQ).
    PulseTrain { f0_hz: f64, amplitude_cm3_s: f64, open_quotient: f64, speed_quotient: f64 },
    /// U = amplitude·sin(2πft + phase).
    Sinusoid { f_hz: f64, amplitude_cm3_s: f64, phase_rad: f64 },
    /// Samples from a CSV `t_s,flow_cm3_s` (header line, `#` comments) or a
    /// WAV file (`FILE.wav#N` picks channel N from 1; a mono WAV needs no `#N`;
    /// sample i at t = i / rate, float samples as written, integer PCM as a
    /// fraction of full scale), in cm³/s, linearly interpolated, zero outside.
    Samples { file: String },
}

/// Volume-velocity source into `out` (the glottal end of a tract).
#[phonate_core::node(
    kind = "flow_source",
    summary = "Volume-velocity source: impulse, Rosenberg pulse train, sinusoid or CSV samples",
    citation = "Rosenberg (1971) JASA 49:583 (pulse shape); Childers A10.5 (glottal flow drives the tract)",
    ports = &[PortInfo { name: "out", doc: "volume velocity U(t) injected here", grounded: false }],
    ports_conduct = false,
    example = r#"{"flow_source": (waveform: PulseTrain(f0_hz: 120.0, amplitude_cm3_s: 500.0, open_quotient: 0.6, speed_quotient: 2.0))}"#
)]
#[derive(Clone, Debug, PartialEq)]
pub struct FlowSourceSpec {
    /// source waveform
    #[param(unit = "-", range = "Impulse(volume_cm3) | PulseTrain(f0_hz, amplitude_cm3_s, open_quotient, speed_quotient) | Sinusoid(f_hz, amplitude_cm3_s, phase_rad) | Samples(file)")]
    pub waveform: Waveform,
    /// raised-cosine fade-in
    #[param(unit = "s", range = non_negative, default = 0.0)]
    pub onset_s: f64,
    /// factor on the PulseTrain's f0_hz or the Sinusoid's f_hz (a contour on it
    /// glides the frequency with the phase integrated); Impulse and Samples have
    /// no frequency and take only 1
    #[param(unit = "-", range = positive, default = 1.0, varies)]
    pub f0_scale: f64,
    /// factor on the waveform's flow (every waveform)
    #[param(unit = "-", range = non_negative, default = 1.0, varies)]
    pub amplitude_scale: f64,
}

/// The samples of a `Samples` file: a WAV (told by its RIFF header) or a CSV.
fn read_samples(path: &std::path::Path, bytes: &[u8], channel: Option<usize>) -> Result<(Vec<f64>, Vec<f64>), String> {
    use phonate_glottogram::wav;
    if wav::is_wav(bytes) {
        let w = wav::read_wav_channel(bytes, channel).map_err(|m| format!("{}: {m}", path.display()))?;
        if w.samples.len() < 2 {
            return Err(format!("{}: fewer than two samples", path.display()));
        }
        let t = (0..w.samples.len()).map(|i| i as f64 / w.sample_rate_hz).collect();
        return Ok((t, w.samples));
    }
    if let Some(n) = channel {
        return Err(format!("{}: `#{n}` picks a WAV channel, but this file is not a WAV (no RIFF/WAVE header)", path.display()));
    }
    parse_samples(path, &phonate_core::graph::input_text(path, bytes.to_vec())?)
}

fn parse_samples(path: &std::path::Path, text: &str) -> Result<(Vec<f64>, Vec<f64>), String> {
    let (mut t, mut u) = (Vec::new(), Vec::new());
    let mut header_seen = false;
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        if cols.len() < 2 {
            return Err(format!("{}:{}: expected `t_s,flow_cm3_s`", path.display(), ln + 1));
        }
        match (cols[0].parse::<f64>(), cols[1].parse::<f64>()) {
            (Ok(a), Ok(b)) if a.is_finite() && b.is_finite() => {
                if let Some(&last) = t.last() {
                    if a <= last {
                        return Err(format!("{}:{}: time must increase", path.display(), ln + 1));
                    }
                }
                t.push(a);
                u.push(b);
            }
            _ if !header_seen && t.is_empty() => header_seen = true,
            _ => return Err(format!("{}:{}: not two finite numbers", path.display(), ln + 1)),
        }
    }
    if t.len() < 2 {
        return Err(format!("{}: fewer than two samples", path.display()));
    }
    Ok((t, u))
}

impl BuildElement for FlowSourceSpec {
    fn build_element(&self, ctx: &BuildCtx, mut c: Checks) -> Result<Box<dyn Element>, Vec<FieldProblem>> {
        let mut samples = None;
        match &self.waveform {
            Waveform::Impulse { volume_cm3 } => {
                c.finite("waveform", *volume_cm3);
            }
            Waveform::PulseTrain { f0_hz, amplitude_cm3_s, open_quotient, speed_quotient } => {
                if !(f0_hz.is_finite() && *f0_hz > 0.0) {
                    c.push("waveform", format!("PulseTrain f0_hz must be > 0, got {f0_hz}"));
                }
                if !amplitude_cm3_s.is_finite() {
                    c.push("waveform", format!("PulseTrain amplitude_cm3_s must be finite, got {amplitude_cm3_s}"));
                }
                if !(open_quotient.is_finite() && *open_quotient > 0.0 && *open_quotient <= 1.0) {
                    c.push("waveform", format!("PulseTrain open_quotient must be in (0, 1], got {open_quotient}"));
                }
                if !(speed_quotient.is_finite() && *speed_quotient > 0.0) {
                    c.push("waveform", format!("PulseTrain speed_quotient must be > 0, got {speed_quotient}"));
                }
            }
            Waveform::Sinusoid { f_hz, amplitude_cm3_s, phase_rad } => {
                if !(f_hz.is_finite() && *f_hz > 0.0 && amplitude_cm3_s.is_finite() && phase_rad.is_finite()) {
                    c.push("waveform", "Sinusoid needs f_hz > 0 and finite amplitude_cm3_s and phase_rad");
                }
            }
            Waveform::Samples { file } => {
                let (name, channel) = phonate_glottogram::wav::split_channel(file);
                let path = ctx.resolve("waveform", name);
                match ctx.read_bytes(&path).and_then(|bytes| read_samples(&path, &bytes, channel)) {
                    Ok(s) => samples = Some(s),
                    Err(m) => c.push("waveform", m),
                }
            }
        }
        let base_hz = base_frequency_hz(&self.waveform);
        if base_hz.is_none() && self.f0_scale != 1.0 {
            c.push("f0_scale", format!("{} has no frequency to scale; leave f0_scale at 1 (got {})", waveform_name(&self.waveform), self.f0_scale));
        }
        c.into_result()?;
        let dt_s = 1.0 / ctx.sample_rate_hz;
        let clock = base_hz.map(|f| PhaseClock::new(f * self.f0_scale, dt_s));
        Ok(Box::new(FlowSource { waveform: self.waveform.clone(), onset_s: self.onset_s, samples, out: Unknown::GROUND, dt_s, spec: self.clone(), clock, amplitude_scale: self.amplitude_scale, excited: Cell::new(None) }))
    }
}

/// The PulseTrain's or Sinusoid's frequency (Hz); None for the others.
fn base_frequency_hz(w: &Waveform) -> Option<f64> {
    match w {
        Waveform::PulseTrain { f0_hz, .. } => Some(*f0_hz),
        Waveform::Sinusoid { f_hz, .. } => Some(*f_hz),
        Waveform::Impulse { .. } | Waveform::Samples { .. } => None,
    }
}

fn waveform_name(w: &Waveform) -> &'static str {
    match w {
        Waveform::Impulse { .. } => "Impulse",
        Waveform::PulseTrain { .. } => "PulseTrain",
        Waveform::Sinusoid { .. } => "Sinusoid",
        Waveform::Samples { .. } => "Samples",
    }
}

struct FlowSource {
    waveform: Waveform,
    onset_s: f64,
    samples: Option<(Vec<f64>, Vec<f64>)>,
    out: Unknown,
    dt_s: f64,
    /// The spec as built, to return to on `reset`.
    spec: FlowSourceSpec,
    /// The phase of a PulseTrain or Sinusoid (None for the others).
    clock: Option<PhaseClock>,
    amplitude_scale: f64,
    /// The last value `excite` computed, and its time's bits: the probe
    /// reads the same t after the solve, with nothing between them that
    /// moves the clock or the scale, so it takes this instead of a second
    /// pulse (its cosine and divisions). Cleared whenever a field changes.
    excited: Cell<Option<(u64, f64)>>,
}

/// A phase that advances at a frequency which may change between steps:
/// cycles(t) = c_a + (t − t_a)·f for the frequency f set at the anchor t_a.
/// A change from f_old to f_new re-anchors one step after the last accepted
/// time t_n with c_n + dt·(f_old + f_new)/2 (the trapezoid rule, exact for a
/// frequency linear in time), so the phase is continuous and
/// φ(t) = 2π ∫ f dt. Until the frequency first changes the anchor is (0, 0)
/// and [`PhaseClock::local_time_s`] is t itself, bit for bit, so a constant
/// contour reproduces the static node exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseClock {
    f_hz: f64,
    anchor_t_s: f64,
    /// Fraction of a cycle at the anchor, in [0, 1).
    anchor_cycles: f64,
    last_accepted_t_s: Option<f64>,
    dt_s: f64,
}

impl PhaseClock {
    pub fn new(f_hz: f64, dt_s: f64) -> PhaseClock {
        PhaseClock { f_hz, anchor_t_s: 0.0, anchor_cycles: 0.0, last_accepted_t_s: None, dt_s }
    }
    pub fn f_hz(&self) -> f64 {
        self.f_hz
    }
    /// Cycles since the anchor's whole cycle, at `t_s`.
    pub fn cycles_at(&self, t_s: f64) -> f64 {
        self.anchor_cycles + (t_s - self.anchor_t_s) * self.f_hz
    }
    /// A time at which a motion of constant frequency f (the current one)
    /// started at t = 0 has the clock's phase: (t − t_a) + c_a/f. Equal to t
    /// while the anchor is (0, 0).
    pub fn local_time_s(&self, t_s: f64) -> f64 {
        (t_s - self.anchor_t_s) + self.anchor_cycles / self.f_hz
    }
    /// Sets the frequency for the coming step (a bitwise-equal value changes nothing).
    pub fn set_f_hz(&mut self, f_new_hz: f64) {
        if f_new_hz.to_bits() == self.f_hz.to_bits() {
            return;
        }
        if let Some(t_n) = self.last_accepted_t_s {
            let c = self.cycles_at(t_n) + self.dt_s * 0.5 * (self.f_hz + f_new_hz);
            self.anchor_t_s = t_n + self.dt_s;
            self.anchor_cycles = c - c.floor();
        }
        // Before the first step (the t = 0 values, `ac --at`) the anchor stays (0, 0).
        self.f_hz = f_new_hz;
    }
    pub fn accept(&mut self, t_s: f64) {
        self.last_accepted_t_s = Some(t_s);
    }
}

/// t mod `period` in [0, period), by the truncated quotient (one conversion
/// instruction): `rem_euclid` is exact but runs a software fmod that cost
/// about 6% of a step of /ɑ/; this differs from it by a few ulps of t.
pub fn phase_in_period(t: f64, period: f64) -> f64 {
    let tau = t - ((t / period) as i64) as f64 * period;
    if tau < 0.0 {
        tau + period
    } else if tau >= period {
        tau - period
    } else {
        tau
    }
}

/// Rosenberg pulse value in [0, 1] at phase `tau` (s) within a period `period`.
pub fn rosenberg(tau: f64, period: f64, oq: f64, sq: f64) -> f64 {
    let tp = oq * period * sq / (1.0 + sq);
    let tn = oq * period / (1.0 + sq);
    if tau < tp {
        0.5 * (1.0 - (PI * tau / tp).cos())
    } else if tau < tp + tn {
        (PI * (tau - tp) / (2.0 * tn)).cos()
    } else {
        0.0
    }
}

impl FlowSource {
    fn value(&self, t: f64, dt: f64) -> f64 {
        let ramp = if self.onset_s > 0.0 && t < self.onset_s { 0.5 * (1.0 - (PI * t / self.onset_s).cos()) } else { 1.0 };
        let v = match &self.waveform {
            // Half a sample either side of 0 counts as t = 0.
            Waveform::Impulse { volume_cm3 } => {
                if t.abs() < 0.5 * dt {
                    volume_cm3 / dt
                } else {
                    0.0
                }
            }
            Waveform::PulseTrain { amplitude_cm3_s, open_quotient, speed_quotient, .. } => {
                let clock = self.clock.as_ref().expect("a pulse train has a clock");
                let period = 1.0 / clock.f_hz();
                let tau = phase_in_period(clock.local_time_s(t), period);
                amplitude_cm3_s * rosenberg(tau, period, *open_quotient, *speed_quotient)
            }
            Waveform::Sinusoid { amplitude_cm3_s, phase_rad, .. } => {
                let clock = self.clock.as_ref().expect("a sinusoid has a clock");
                amplitude_cm3_s * (2.0 * PI * clock.f_hz() * clock.local_time_s(t) + phase_rad).sin()
            }
            Waveform::Samples { .. } => {
                let (ts, us) = self.samples.as_ref().expect("loaded at build");
                if t < ts[0] || t > ts[ts.len() - 1] {
                    0.0
                } else {
                    let k = ts.partition_point(|&x| x <= t).clamp(1, ts.len() - 1);
                    let w = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
                    us[k - 1] + w * (us[k] - us[k - 1])
                }
            }
        };
        // A scale of 1 multiplies exactly, so the static samples are unchanged.
        self.amplitude_scale * (ramp * v)
    }
}

impl FlowSource {
    /// The source sampled at the solver step over the whole `.tran` run (one
    /// point past its end), the piecewise-linear input the trapezoid sees.
    /// A point equal to both neighbours is left out (the same function), so
    /// ngspice's step is not cut at every sample of a closed phase.
    fn spice_pwl(&self, duration_s: f64) -> String {
        let dt = self.dt_s;
        let n = (duration_s / dt).ceil() as usize + 1;
        let u: Vec<f64> = (0..=n).map(|k| self.value(k as f64 * dt, dt)).collect();
        let mut s = String::new();
        for k in 0..=n {
            if k > 0 && k < n && u[k - 1] == u[k] && u[k] == u[k + 1] {
                continue;
            }
            s.push_str(&format!("{:.17e} {:.17e} ", k as f64 * dt, u[k]));
        }
        s.trim_end().to_string()
    }
}

impl Element for FlowSource {
    fn set_param(&mut self, u: &ParamUpdate) -> Result<ParamEffect, String> {
        self.excited.set(None);
        match (u.field(), self.clock.as_mut()) {
            ("amplitude_scale", _) => self.amplitude_scale = u.scalar(),
            ("f0_scale", Some(clock)) => {
                let base = base_frequency_hz(&self.waveform).expect("a clock has a frequency");
                clock.set_f_hz(base * u.scalar());
            }
            ("f0_scale", None) => return Err(format!("{} has no frequency; `f0_scale` cannot follow a contour", waveform_name(&self.waveform))),
            (f, _) => return Err(format!("`{f}` cannot follow a contour")),
        }
        Ok(ParamEffect::Local)
    }
    fn accept(&mut self, v: &View) {
        if let Some(c) = self.clock.as_mut() {
            c.accept(v.t_s());
        }
    }
    fn reset(&mut self) {
        self.excited.set(None);
        self.amplitude_scale = self.spec.amplitude_scale;
        self.clock = base_frequency_hz(&self.waveform).map(|f| PhaseClock::new(f * self.spec.f0_scale, self.dt_s));
    }
    fn setup(&mut self, s: &mut Setup) {
        self.out = s.port(0);
    }
    fn excite(&self, ctx: &mut Excite) {
        let v = self.value(ctx.t_s(), ctx.dt_s());
        self.excited.set((ctx.dt_s() == self.dt_s).then_some((ctx.t_s().to_bits(), v)));
        ctx.add(self.out, v);
    }
    fn outputs(&self) -> Vec<OutputInfo> {
        vec![OutputInfo::instant("flow", "cm3_s")]
    }
    fn output(&self, _idx: usize, v: &View) -> f64 {
        match self.excited.get() {
            Some((t, value)) if t == v.t_s().to_bits() => value,
            _ => self.value(v.t_s(), self.dt_s),
        }
    }
    fn netlist(&self, w: &mut SpiceWriter) -> bool {
        let out = w.node(self.out);
        let spec = match &self.waveform {
            Waveform::Sinusoid { amplitude_cm3_s, phase_rad, .. } if self.onset_s == 0.0 => {
                let (a, f) = (self.amplitude_scale * amplitude_cm3_s, self.clock.as_ref().expect("a sinusoid has a clock").f_hz());
                format!("SIN(0 {a:.17e} {f:.17e} 0 0 {:.17e}) AC 1", phase_rad.to_degrees())
            }
            // phonate starts from rest at t = −dt, so the sample V/dt at t = 0
            // delivers V over [−dt, dt]; ngspice starts at t = 0, so the same
            // volume V is a triangle on [0, dt] (responses agree up to dt/2).
            Waveform::Impulse { volume_cm3 } if self.onset_s == 0.0 => {
                format!("PWL(0 {:.17e} {:.17e} 0) AC 1", self.amplitude_scale * 2.0 * volume_cm3 / self.dt_s, self.dt_s)
            }
            _ => format!("PWL({}) AC 1", self.spice_pwl(w.duration_s())),
        };
        w.current_source("0", &out, &spec);
        true
    }
}
