//! The integrator: α and the history h of `dQ/dt ≈ α·Q_n + h_n` for the
//! trapezoidal rule, backward Euler and BDF2, and the passes that keep h.
//!
//! - trapezoidal: α = 2/dt, h = −(α·Q_{n−1} + Q̇_{n−1}) = −(2α·Q_{n−1} + h_{n−1})
//!   (Q̇_{n−1} = α·Q_{n−1} + h_{n−1}), so h is carried from step to step and
//!   updated in one pass at the end of each, with no Q or Q̇ stored;
//! - backward Euler: α = 1/dt, h = −α·Q_{n−1};
//! - BDF2: α = 3/(2dt), h = −(4·Q_{n−1} − Q_{n−2})/(2dt) (backward Euler first).

use super::{simd, Transient};
use crate::element::Excite;
use crate::graph::Integrator;

impl Transient {
    /// α of this step, with h built from the stored Q (the trapezoidal rule's
    /// h was carried from the end of the last step by `store_history`).
    pub(super) fn alpha_and_history(&mut self) -> f64 {
        let dt = self.dt;
        let method = self.circuit.settings.integrator;
        let first = self.step_index == 0;
        let (hist, q, q2) = (&mut self.hist[..], &self.q_prev[..], &self.q_prev2[..]);
        match method {
            Integrator::Trapezoidal => 2.0 / dt,
            Integrator::BackwardEuler => {
                let a = 1.0 / dt;
                for (h, q) in hist.iter_mut().zip(q) {
                    *h = -a * q;
                }
                a
            }
            Integrator::Bdf2 if first => {
                let a = 1.0 / dt;
                for (h, q) in hist.iter_mut().zip(q) {
                    *h = -a * q;
                }
                a
            }
            Integrator::Bdf2 => {
                let a = 1.5 / dt;
                for ((h, q), q2) in hist.iter_mut().zip(q).zip(q2) {
                    *h = -(4.0 * q - q2) / (2.0 * dt);
                }
                a
            }
        }
    }

    /// b − h into `base_rhs`: the sources add into −h (which the trapezoidal
    /// rule's history pass at the end of the last step already wrote).
    pub(super) fn excite(&mut self, t_s: f64) {
        if !(self.rhs_is_minus_h && self.circuit.settings.integrator == Integrator::Trapezoidal) {
            for (r, h) in self.base_rhs.iter_mut().zip(&self.hist) {
                *r = -h;
            }
        }
        self.rhs_is_minus_h = false;
        let mut ex = Excite::new(t_s, self.dt, &mut self.base_rhs);
        for e in &self.circuit.elements {
            e.excite(&mut ex);
        }
        self.base_rhs[0] = 0.0;
    }

    /// The sources of this step added into lane `lane` of a batch's
    /// interleaved right-hand sides `b` (unknowns 1..n, W values each), which
    /// hold −h there: the same additions in the same order as `excite`.
    pub(super) fn excite_lane(&self, t_s: f64, b: &mut [f64], stride: usize, lane: usize) {
        let mut ex = Excite { t_s, dt_s: self.dt, b, stride, lane };
        for e in &self.circuit.elements {
            e.excite(&mut ex);
        }
    }

    /// At the accepted point: the trapezoidal rule's next h (and −h as the
    /// next right-hand side), or the Q the other methods build h from; with
    /// `check`, also the divergence test on x (`finite_and_bounded`), in the
    /// trapezoidal pass itself: false when it fails.
    pub(super) fn store_history(&mut self, alpha: f64, check: bool) -> bool {
        // Slices held in locals: a store through `self` would otherwise make
        // the compiler reload every pointer of `self` per entry.
        let (x, cd, h, rhs) = (&self.x[..], &self.c_split.diag[..], &mut self.hist[..], &mut self.base_rhs[..]);
        if self.circuit.settings.integrator == Integrator::Trapezoidal {
            // With Q_n = C·x + Q_nl(x) and Q̇_n = α·Q_n + h_n, the next step's
            // h_{n+1} = −(α·Q_n + Q̇_n) = −(2α·Q_n + h_n): one pass, no Q or Q̇
            // kept, and −h_{n+1} is the next right-hand side before its sources.
            let a2 = 2.0 * alpha;
            let q_nl = if self.circuit.is_linear() { None } else { Some(&self.q_nl[..]) };
            let inv_scale = &self.inv_scale[..];
            let ok = if check { simd::trapezoidal_history::<true>(h, rhs, x, cd, q_nl, a2, inv_scale) } else { simd::trapezoidal_history::<false>(h, rhs, x, cd, q_nl, a2, inv_scale) };
            for &(r, c, v) in &self.c_split.off {
                h[r as usize] -= a2 * (v * x[c as usize]);
                rhs[r as usize] = -h[r as usize];
            }
            self.rhs_is_minus_h = true;
            ok
        } else {
            // Q_n = C·x + Q_nl(x), from which the next step builds its h.
            std::mem::swap(&mut self.q_prev2, &mut self.q_prev);
            let q = &mut self.q_prev[..];
            if self.circuit.is_linear() {
                for ((q, x), c) in q.iter_mut().zip(x).zip(cd) {
                    *q = c * x;
                }
            } else {
                for (((q, x), c), qn) in q.iter_mut().zip(x).zip(cd).zip(&self.q_nl) {
                    *q = qn + c * x;
                }
            }
            for &(r, c, v) in &self.c_split.off {
                q[r as usize] += v * x[c as usize];
            }
            !check || self.finite_and_bounded()
        }
    }
}
