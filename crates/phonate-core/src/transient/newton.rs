//! The nonlinear solve of one step: the order of attempts (fast path, its
//! refresh, the general path), the general Newton in delta form that
//! refactors J at every iteration, the loads it needs, and the error a user
//! sees when every attempt failed.

use super::Transient;
use crate::element::Load;
use crate::error::SimError;

/// Why a Newton attempt failed (no strings: cheap on the fallback path).
#[derive(Clone, Copy, Debug)]
pub(super) enum Failure {
    Singular,
    NotFinite,
    NotConverged { worst: usize, ratio: f64 },
}

/// The divergence test of the whole solver: |x_i|·(1/scale_i) ≤ 1e12, which
/// NaN fails. `simd::bounded` runs the same test on every unknown at once.
fn is_bounded(x: f64, inv_scale: f64) -> bool {
    (x * inv_scale).abs() <= 1e12
}

/// The unknown to blame when `simd::bounded` failed on `x`: the first one
/// (from 1; 0 is ground) that fails the same test, else the largest relative
/// to its scale, so a failed test always names an unknown.
fn unbounded_unknown(x: &[f64], inv_scale: &[f64]) -> usize {
    if let Some(i) = (1..x.len()).find(|&i| !is_bounded(x[i], inv_scale[i])) {
        return i;
    }
    (1..x.len()).fold(1, |best, i| if (x[i] * inv_scale[i]).abs() > (x[best] * inv_scale[best]).abs() { i } else { best })
}

impl Transient {
    /// The nonlinear graph's step from the predictor in `x`: the fast path
    /// when it is ready (prepared here at the first step and at a new α),
    /// else, or when it fails after a refresh of its reference point, the
    /// general path. The accepted point is left in `x`, its Q_nl in `q_nl`.
    pub(super) fn solve_nonlinear(&mut self, t_s: f64, alpha: f64) -> Result<(), SimError> {
        self.set_linear_jacobian(alpha);
        self.q_at_accepted = false;
        let fast = self.circuit.settings.fast_path && self.low_rank.is_some();
        let mut use_fast = fast;
        if fast && !self.low_rank.as_ref().is_some_and(|lr| lr.is_ready_at(alpha)) {
            self.x_iter.copy_from_slice(&self.x);
            self.load_nonlinear(t_s);
            use_fast = self.prepare_low_rank(alpha);
            if !use_fast {
                // A0 is singular at this point: keep to the general path.
                self.low_rank = None;
            }
        }
        // Linear predictor x ≈ 2x_{n−1} − x_{n−2} as Newton's start: on smooth
        // parts of the solution it is O(dt²) accurate and saves an iteration;
        // the converged point does not depend on the start. `x_prev2` then
        // holds x_{n−1}, the restart point of a failed attempt.
        // A warm start (`newton_fast`) reads no predictor and rebuilds x
        // whole, so x_{n−1} only moves to `x_prev2`.
        let warm = use_fast && self.low_rank.as_ref().is_some_and(|lr| lr.can_warm_start());
        if warm {
            std::mem::swap(&mut self.x, &mut self.x_prev2);
        } else {
            let extrapolate = self.step_index >= 2;
            for (x, x2) in self.x.iter_mut().zip(self.x_prev2.iter_mut()) {
                let last = *x;
                if extrapolate {
                    *x = 2.0 * last - *x2;
                }
                *x2 = last;
            }
        }
        if self.newton(t_s, alpha, use_fast).is_err() {
            // The reference point of the low-rank update is too far from this
            // state (the k×k system lost its conditioning, or Newton stalled):
            // refresh A0 here and retry, then fall back to refactoring.
            self.x.copy_from_slice(&self.x_prev2);
            let mut done = false;
            if use_fast {
                self.low_rank_refreshes += 1;
                self.x_iter.copy_from_slice(&self.x);
                self.load_nonlinear(t_s);
                if self.prepare_low_rank(alpha) {
                    done = self.newton(t_s, alpha, true).is_ok();
                }
                if !done {
                    self.x.copy_from_slice(&self.x_prev2);
                }
            }
            if !done {
                if let Err(f) = self.newton(t_s, alpha, false) {
                    return Err(self.describe_failure(f, t_s));
                }
            }
        }
        // Storage terms at the accepted point, for the history (the fast
        // path has them to first order in the last step, exact to rounding).
        if !self.q_at_accepted {
            self.x_iter.copy_from_slice(&self.x);
            self.load_nonlinear(t_s);
        }
        Ok(())
    }

    /// Newton from `self.x`: on the fast path in the port space, then in delta
    /// form by `refine_ports_with`; else in delta form, refactoring J at every
    /// iteration. The result is left in `self.x`.
    /// Failures carry no strings, so a failed fast attempt that falls back
    /// allocates nothing.
    pub(super) fn newton(&mut self, t_s: f64, alpha: f64, fast: bool) -> Result<(), Failure> {
        if fast {
            let mut lr = self.low_rank.take().expect("fast path prepared");
            let r = self.newton_fast(&mut lr, t_s, alpha);
            self.low_rank = Some(lr);
            return r;
        }
        self.x_iter.copy_from_slice(&self.x);
        let rtol = self.circuit.settings.newton_rtol;
        let max_it = self.circuit.settings.newton_max_iterations;
        let mut worst = (0usize, 0.0f64);
        for _ in 0..max_it {
            self.load_nonlinear(t_s);
            self.compute_residual(alpha);
            self.jac[..self.nnz].copy_from_slice(&self.jac_lin[..self.nnz]);
            for &p in &self.circuit.nonlinear_positions {
                let p = p as usize;
                self.jac[p] += self.df_nl[p] + alpha * self.dq_nl[p];
            }
            if self.solver.factor_general(&self.circuit, &self.jac[..self.nnz]).is_err() {
                return Err(Failure::Singular);
            }
            self.solver.solve_general(&mut self.residual);
            self.newton_iterations += 1;
            let mut ok = true;
            for ((x, &xi), (&d, &sc)) in self.x.iter_mut().zip(&self.x_iter).zip(self.residual.iter().zip(&self.scale)).skip(1) {
                let xn = xi - d;
                ok &= d.abs() <= rtol * (xn.abs() + sc);
                *x = xn;
            }
            self.x[0] = 0.0;
            if !self.finite_and_bounded() {
                return Err(Failure::NotFinite);
            }
            self.x_iter.copy_from_slice(&self.x);
            if ok {
                return Ok(());
            }
        }
        // The unknown that moved most, relative to its tolerance, in the last iteration.
        for i in 1..self.n {
            let r = self.residual[i].abs() / (rtol * (self.x[i].abs() + self.scale[i]));
            if !(r <= worst.1) {
                worst = (i, r);
            }
        }
        Err(Failure::NotConverged { worst: worst.0, ratio: worst.1 })
    }

    /// The error a user sees for a failure of the last Newton attempt: always
    /// a failure while running (exit 1), never a complaint about the input.
    pub(super) fn describe_failure(&self, f: Failure, t_s: f64) -> SimError {
        match f {
            Failure::Singular => SimError::Singular { t_s, detail: "the Newton matrix is singular".into() },
            Failure::NotFinite => self.unbounded_error(t_s),
            Failure::NotConverged { worst, ratio } => {
                let (node, unknown) = self.circuit.describe(worst);
                let rtol = self.circuit.settings.newton_rtol;
                SimError::NewtonFailed {
                    t_s,
                    iterations: self.circuit.settings.newton_max_iterations,
                    node,
                    unknown,
                    value: self.x[worst],
                    change: ratio * rtol * (self.x[worst].abs() + self.circuit.scale(worst)),
                }
            }
        }
    }

    /// One pass: NaN fails the comparison, so it is caught with divergence.
    pub(super) fn finite_and_bounded(&self) -> bool {
        super::simd::bounded(&self.x, &self.inv_scale)
    }

    /// `x` failed the divergence test: the unknown that did, by node and name.
    pub(super) fn unbounded_error(&self, t_s: f64) -> SimError {
        let i = unbounded_unknown(&self.x, &self.inv_scale);
        let (node, unknown) = self.circuit.describe(i);
        let value = self.x[i];
        if value.is_finite() {
            SimError::Diverged { t_s, node, unknown, value }
        } else {
            SimError::NonFinite { t_s, node, unknown, value }
        }
    }

    /// R(x_iter) = (G + αC)·x + F_nl + α·Q_nl − (b − h), after `load_nonlinear`;
    /// by rows, so each entry is accumulated in a register.
    fn compute_residual(&mut self, alpha: f64) {
        let x = &self.x_iter;
        self.residual[0] = 0.0;
        for i in 1..self.n {
            let (a, b) = (self.csr_ptr[i - 1] as usize, self.csr_ptr[i] as usize);
            let mut acc = self.f_nl[i] + alpha * self.q_nl[i] - self.base_rhs[i];
            for (&c, &v) in self.csr_col[a..b].iter().zip(&self.csr_val[a..b]) {
                acc += v * x[c as usize];
            }
            self.residual[i] = acc;
        }
    }

    /// Loads every nonlinear element at `x_iter` into the F, Q and Jacobian buffers.
    pub(super) fn load_nonlinear(&mut self, t_s: f64) {
        self.f_nl.iter_mut().for_each(|v| *v = 0.0);
        self.q_nl.iter_mut().for_each(|v| *v = 0.0);
        self.load_elements(t_s);
    }

    /// As `load_nonlinear`, clearing F and Q only on `rows`: the fast path's
    /// rows K', where its elements were checked to write (`check_ports`) and
    /// the only rows it reads. The general path loads whole.
    pub(super) fn load_nonlinear_on(&mut self, t_s: f64, rows: &[usize]) {
        for &r in rows {
            self.f_nl[r] = 0.0;
            self.q_nl[r] = 0.0;
        }
        self.load_elements(t_s);
    }

    fn load_elements(&mut self, t_s: f64) {
        for &p in &self.circuit.nonlinear_positions {
            self.df_nl[p as usize] = 0.0;
            self.dq_nl[p as usize] = 0.0;
        }
        for &e in &self.circuit.nonlinear_elements {
            let mut ctx = Load {
                x: &self.x_iter,
                t_s,
                pos: &self.circuit.pos,
                f: &mut self.f_nl,
                q: &mut self.q_nl,
                df: &mut self.df_nl,
                dq: &mut self.dq_nl,
            };
            self.circuit.elements[e].load(&mut ctx);
        }
        self.f_nl[0] = 0.0;
        self.q_nl[0] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_a_value_fails_the_bound_by_rounding_alone_expect_it_named() {
        // v = 1e12·s rounded passes `|v| > 1e12·s` (the old per-unknown test)
        // yet fails `|v·(1/s)| ≤ 1e12` (the test that stops Newton): the old
        // description then found no unknown and fell back to `Unsupported`,
        // a bad-input exit 2 for a failure while running. Search such an s.
        let s = (1..10_000)
            .map(|i| 1.0 + i as f64 * 1e-4)
            .find(|&s| {
                let v = 1e12 * s;
                !(v.abs() > 1e12 * s) && !is_bounded(v, 1.0 / s)
            })
            .expect("a scale where the two forms of the test disagree");
        let x = [0.0, 1.0, 1e12 * s, 2.0];
        let inv_scale = [0.0, 1.0, 1.0 / s, 1.0];
        assert!(!crate::transient::simd::bounded(&x, &inv_scale));
        assert_eq!(unbounded_unknown(&x, &inv_scale), 2);
    }

    #[test]
    fn when_values_are_not_finite_expect_the_first_one_named() {
        let inv_scale = [0.0, 1.0, 1.0, 1.0];
        assert_eq!(unbounded_unknown(&[0.0, 1.0, f64::NAN, f64::INFINITY], &inv_scale), 2);
        assert_eq!(unbounded_unknown(&[0.0, f64::NEG_INFINITY, 1.0, 1.0], &inv_scale), 1);
        // Everything bounded (only ground failed): the largest is named.
        assert_eq!(unbounded_unknown(&[f64::NAN, 1.0, -3.0, 2.0], &inv_scale), 2);
    }
}
