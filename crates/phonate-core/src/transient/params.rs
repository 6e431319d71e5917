//! The parameter phase: at the start of a step, before the sources, every
//! contour is evaluated at the step's time and a value that changed goes to
//! its element (`Element::set_param`), which recomputes what it derives from
//! it. A graph without contours skips the phase entirely, so its samples are
//! those of a build without it. `solver.control_rate_hz` evaluates the
//! contours every k-th step instead (k = round(sample rate / control rate)).

use crate::circuit::{apply_control, Circuit};
use crate::controls::Control;
use crate::element::ParamEffect;
use crate::error::SimError;

pub(crate) struct ParamPhase {
    controls: Vec<Control>,
    /// Where each control's value starts in `now` and `last`.
    offsets: Vec<usize>,
    now: Vec<f64>,
    /// The value each element last received (NaN: none yet, so the first
    /// step applies every contour).
    last: Vec<f64>,
    every: u64,
}

impl ParamPhase {
    pub(crate) fn new(controls: Vec<Control>, sample_rate_hz: f64, control_rate_hz: Option<f64>) -> ParamPhase {
        let mut offsets = Vec::with_capacity(controls.len());
        let mut total = 0;
        for c in &controls {
            offsets.push(total);
            total += c.contour.width();
        }
        let every = control_rate_hz.map_or(1, |r| ((sample_rate_hz / r).round() as u64).max(1));
        ParamPhase { controls, offsets, now: vec![0.0; total], last: vec![f64::NAN; total], every }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.controls.is_empty()
    }

    /// Forgets what was applied, so the next step applies every contour again.
    pub(crate) fn reset(&mut self) {
        self.last.iter_mut().for_each(|v| *v = f64::NAN);
    }

    /// Evaluates the contours at `t_s` and hands changed values to their
    /// elements, and a moved tube's end areas to its neighbours; Linear when
    /// some linear stamp changed (the caller stamps G and C again).
    /// Allocates nothing unless an element refuses a value.
    pub(crate) fn apply(&mut self, step_index: u64, t_s: f64, circuit: &mut Circuit) -> Result<ParamEffect, SimError> {
        let mut effect = ParamEffect::Local;
        // `is_multiple_of` is newer than the workspace's MSRV (1.86).
        #[allow(clippy::manual_is_multiple_of)]
        if step_index % self.every != 0 {
            return Ok(effect);
        }
        for (k, c) in self.controls.iter().enumerate() {
            let (a, b) = (self.offsets[k], self.offsets[k] + c.contour.width());
            c.contour.eval_into(t_s, &mut self.now[a..b]);
            // Bitwise: NaN in `last` never equals, so the first step applies.
            if self.now[a..b].iter().zip(&self.last[a..b]).all(|(x, y)| x.to_bits() == y.to_bits()) {
                continue;
            }
            let e = apply_control(c, &self.now[a..b], circuit.elements[c.node].as_mut(), &circuit.element_names[c.node])?;
            if e == ParamEffect::Linear {
                effect = ParamEffect::Linear.and(circuit.hand_off_areas(c.node)?);
            }
            self.last[a..b].copy_from_slice(&self.now[a..b]);
        }
        Ok(effect)
    }
}
