//! The fast path's step (`newton_fast`): the warm start or the port
//! iterations (`newton_reduced_with`), then the delta-form steps to the
//! general path's tolerance (`refine_ports_with`). The module doc of
//! `low_rank` says why each stage is there.

use super::dense::for_row_dots;
use super::LowRank;
use crate::transient::newton::Failure;
use crate::transient::simd::y_minus_z_times;
use crate::transient::Transient;

impl Transient {
    /// The fast path's step: y = A0⁻¹·(b − h) (the one sparse solve), then
    /// either a warm start in port coordinates, u extrapolated from the last
    /// two steps (valid while A0 is unchanged; the port iterations are then
    /// not needed), or the port iterations from the predictor; then the
    /// delta-form steps of `refine_ports_with`.
    pub(in crate::transient) fn newton_fast(&mut self, lr: &mut LowRank, t_s: f64, alpha: f64) -> Result<(), Failure> {
        // A batch may have solved it in a lane already (`Transient::presolved_target`).
        if !std::mem::take(&mut self.presolved) {
            self.solver.solve_main_into(&self.base_rhs, &mut lr.y);
        }
        lr.y[0] = 0.0;
        if lr.u_history >= 2 {
            for ((u, u1), u2) in lr.u.iter_mut().zip(&lr.u_prev).zip(&lr.u_prev2) {
                *u = 2.0 * u1 - u2;
            }
            if !lr.ports_only {
                y_minus_z_times::<false>(&mut self.x_iter, &lr.y, &lr.z_blocks, &lr.u, self.n, &self.inv_scale);
                self.x_iter[0] = 0.0;
            }
        } else {
            self.newton_reduced_with(lr, t_s, alpha)?;
        }
        let r = self.refine_ports_with(lr, t_s, alpha);
        if r.is_ok() {
            std::mem::swap(&mut lr.u_prev2, &mut lr.u_prev);
            lr.u_prev.copy_from_slice(&lr.u);
            lr.u_history += 1;
            lr.slow_run = if lr.last_refine_steps >= LowRank::SLOW_STEPS { lr.slow_run + 1 } else { 0 };
            if lr.slow_run >= LowRank::SLOW_RUN {
                lr.slow_run = 0;
                lr.ready = false;
                lr.numeric_refresh = true;
            }
        }
        r
    }

    /// Newton in the port space: the fast path. A0 = G + αC + J0 is factored
    /// once (J0 the nonlinear Jacobian at a reference point) with Z = A0⁻¹·P_K.
    /// With v = A0⁻¹·R(x_p) at the predictor x_p, every x = x_p + Δ with
    /// A0·Δ = −R(x_p) − P_K·σ is Δ = −v − Z·σ, and R(x) = 0 becomes σ = G(x)
    /// on the k rows K, G(x) = g(x) − g(x_p) − J0·Δ with g = F_nl + α·Q_nl.
    /// The Newton step on σ from any x, by the Woodbury identity, is
    ///   σ⁺ = G(x) − M⁻¹·E·(Δ + v + Z·G(x)),  M = I + E·Z,  E = J_nl(x) − J0,
    /// and reads only the unknowns C of the nonlinear entries, so one sparse
    /// solve (y = A0⁻¹·(b − h), which gives v on C) serves the whole step.
    /// It stops at √rtol with u = P_K·(g̃(x_p) + σ) in `u` (x = y − Z'·u, built
    /// whole only for elements that read beyond C): that form loses digits to
    /// cancellation when J0 is large (near closure), and the delta-form steps
    /// of `refine_ports_with` that follow restore them.
    fn newton_reduced_with(&mut self, lr: &mut LowRank, t_s: f64, alpha: f64) -> Result<(), Failure> {
        let rtol = self.circuit.settings.newton_rtol;
        let max_it = self.circuit.settings.newton_max_iterations;
        let (n, k, nc) = (self.n, lr.rows.len(), lr.cols.len());
        // The port iterations only bring the ports close: the delta-form steps
        // of `refine_ports_with` converge to rtol, and Newton's quadratic rate takes a
        // port step of √rtol to about rtol in one of them.
        let loose = 1.0 / rtol.sqrt();
        self.x_iter.copy_from_slice(&self.x);
        // v = A0⁻¹·R(x_p) = x_p − y + Z·g̃(x_p), y = A0⁻¹·(b − h) (in `lr.y`),
        // g̃ = g − J0·x: v is needed on C only (the rounding this form adds is
        // removed by the delta-form steps that follow).
        self.load_nonlinear_on(t_s, &lr.check_rows);
        for (g, &r) in lr.gp.iter_mut().zip(&lr.rows) {
            *g = self.f_nl[r] + alpha * self.q_nl[r];
        }
        lr.gtp.copy_from_slice(&lr.gp);
        for (e, &j0) in lr.entries.iter().zip(&lr.j0) {
            lr.gtp[e.row] -= j0 * self.x[lr.cols[e.ci]];
        }
        for ci in 0..nc {
            let c = lr.cols[ci];
            let zrow = &lr.zc[ci * k..(ci + 1) * k];
            lr.v_c[ci] = self.x[c] - lr.y[c] + zrow.iter().zip(&lr.gtp).map(|(z, g)| z * g).sum::<f64>();
        }
        lr.d_c.iter_mut().for_each(|d| *d = 0.0);
        let mut worst = (0usize, 0.0f64);
        for it in 0..max_it {
            if it > 0 {
                self.load_nonlinear_on(t_s, &lr.check_rows);
            }
            for ((g, &r), gp) in lr.gt.iter_mut().zip(&lr.rows).zip(&lr.gp) {
                *g = self.f_nl[r] + alpha * self.q_nl[r] - gp;
            }
            for (e, &j0) in lr.entries.iter().zip(&lr.j0) {
                lr.gt[e.row] -= j0 * lr.d_c[e.ci];
            }
            for ci in 0..nc {
                let zrow = &lr.zc[ci * k..(ci + 1) * k];
                lr.a_c[ci] = lr.d_c[ci] + lr.v_c[ci] + zrow.iter().zip(&lr.gt).map(|(z, g)| z * g).sum::<f64>();
            }
            if !lr.solve_capacitance(&self.df_nl, &self.dq_nl, alpha) {
                return Err(Failure::Singular);
            }
            for ((s, g), w) in lr.s.iter_mut().zip(&lr.gt).zip(&lr.w) {
                *s = g - w;
            }
            self.newton_iterations += 1;
            // The next iterate on C, and whether C has converged.
            let mut ok = true;
            worst = (0, 0.0);
            let mut finite = true;
            for ci in 0..nc {
                let c = lr.cols[ci];
                let zrow = &lr.zc[ci * k..(ci + 1) * k];
                let dn = -(lr.v_c[ci] + zrow.iter().zip(&lr.s).map(|(z, s)| z * s).sum::<f64>());
                let xn = self.x[c] + dn;
                let ratio = (dn - lr.d_c[ci]).abs() / (rtol * (xn.abs() + self.scale[c]));
                ok &= ratio <= loose;
                if !(ratio <= worst.1) {
                    worst = (c, ratio);
                }
                finite &= (xn * self.inv_scale[c]).abs() <= 1e12;
                lr.d_c[ci] = dn;
                self.x_iter[c] = xn;
            }
            if !finite {
                self.x.copy_from_slice(&self.x_iter);
                return Err(Failure::NotFinite);
            }
            // x = x_p − v − Z·σ = y − Z·(g̃(x_p) + σ) = y − Z'·u, u = P_K·(g̃(x_p) + σ).
            lr.u.iter_mut().for_each(|v| *v = 0.0);
            for ((&jc, g), s) in lr.k_in_check.iter().zip(&lr.gtp).zip(&lr.s) {
                lr.u[jc] = g + s;
            }
            if !lr.ports_only {
                y_minus_z_times::<false>(&mut self.x_iter, &lr.y, &lr.z_blocks, &lr.u, n, &self.inv_scale);
                self.x_iter[0] = 0.0;
            }
            if ok {
                return Ok(());
            }
        }
        self.x.copy_from_slice(&self.x_iter);
        Err(Failure::NotConverged { worst: worst.0, ratio: worst.1 })
    }

    /// Newton in delta form, x ← x − J⁻¹·R(x), from the port-space result,
    /// to the general path's tolerance. Every iterate is x = y − Z'·u with
    /// Z' = A0⁻¹·P_K' (K' = K and every other row a nonlinear element declares
    /// an entry in), so the rows outside K' hold up to rounding: A0·Z' = P_K'
    /// and only the rows K carry nonlinear terms. R is then computed on K'
    /// alone, and J⁻¹·r = Z'·(r_K' − P_K·M⁻¹·E·(Z'·r_K')_C) by Woodbury, so a
    /// step changes u only. The rows K' are where the rounding of y − Z'·u
    /// lands: its cancellation is largest in the unknowns the nonlinear rows
    /// drive (the glottal flow, the fold states), and K' holds every row they
    /// appear in. The iterate is built on the unknowns D that the rows K'
    /// read, and whole only when accepted. The result is left in `self.x`.
    fn refine_ports_with(&mut self, lr: &mut LowRank, t_s: f64, alpha: f64) -> Result<(), Failure> {
        let rtol = self.circuit.settings.newton_rtol;
        let max_it = self.circuit.settings.newton_max_iterations;
        let (n, kr) = (self.n, lr.check_rows.len());
        let mut worst = (0usize, f64::INFINITY);
        let mut whole = !lr.ports_only;
        for it in 0..max_it {
            if !whole {
                let (x_iter, y, d_rows) = (&mut self.x_iter, &lr.y, &lr.d_rows);
                for_row_dots(&lr.zd_check, d_rows.len(), &lr.u, |di, s| x_iter[d_rows[di]] = y[d_rows[di]] - s);
            }
            self.load_nonlinear_on(t_s, &lr.check_rows);
            let mut terms = &lr.check_terms[..];
            for ((rc, &r), &len) in lr.r_check.iter_mut().zip(&lr.check_rows).zip(&lr.check_len) {
                let (row, rest) = terms.split_at(len as usize);
                terms = rest;
                let mut acc = self.f_nl[r] + alpha * self.q_nl[r] - self.base_rhs[r];
                for &(c, v) in row {
                    acc += v * self.x_iter[c as usize];
                }
                *rc = acc;
            }
            let a_c = &mut lr.a_c;
            for_row_dots(&lr.zc_check, lr.cols.len(), &lr.r_check, |ci, s| a_c[ci] = s);
            if !lr.solve_capacitance(&self.df_nl, &self.dq_nl, alpha) {
                return Err(Failure::Singular);
            }
            // t = r_K' − P_K·w: the step is Δ = Z'·t, and x − Δ = y − Z'·(u + t).
            for (j, &jc) in lr.k_in_check.iter().enumerate() {
                lr.r_check[jc] -= lr.w[j];
            }
            for (u, t) in lr.u.iter_mut().zip(&lr.r_check) {
                *u += t;
            }
            self.newton_iterations += 1;
            // |Δ_i| ≤ Σ_j |Z'_ij|·|t_j| ≤ scale_i·Σ_j zmax_j·|t_j|, so the general
            // path's test |Δ_i| ≤ rtol·(|x_i| + scale_i) holds for every i when
            // Σ_j zmax_j·|t_j| ≤ rtol. Otherwise another step is cheaper than
            // checking row by row, which is done only on the last allowed step
            // (so a loose bound cannot fail a converged iterate) and for elements
            // that read the whole iterate.
            let bound: f64 = lr.zmax.iter().zip(&lr.r_check).map(|(z, t)| z * t.abs()).sum();
            // Accepted on the bound: x = y − Z'·u is built straight into x,
            // with the divergence test in the same pass.
            let accepted_whole = bound <= rtol;
            let ok = if accepted_whole {
                if !y_minus_z_times::<true>(&mut self.x, &lr.y, &lr.z_blocks, &lr.u, n, &self.inv_scale) {
                    return Err(Failure::NotFinite);
                }
                self.x[0] = 0.0;
                true
            } else if it + 1 < max_it && lr.ports_only {
                false
            } else {
                let mut ok = true;
                worst = (0, 0.0);
                for i in 1..n {
                    let (mut xi, mut di) = (lr.y[i], 0.0);
                    for j in 0..kr {
                        let z = lr.z_check[j * n + i];
                        xi -= z * lr.u[j];
                        di += z * lr.r_check[j];
                    }
                    self.x_iter[i] = xi;
                    let ratio = di.abs() / (rtol * (xi.abs() + self.scale[i]));
                    ok &= ratio <= 1.0;
                    if !(ratio <= worst.1) {
                        worst = (i, ratio);
                    }
                }
                whole = true;
                ok
            };
            self.x_iter[0] = 0.0;
            if ok {
                if !accepted_whole {
                    self.x.copy_from_slice(&self.x_iter);
                    if !self.finite_and_bounded() {
                        return Err(Failure::NotFinite);
                    }
                }
                // Q_nl at the accepted point x − Δ to first order, from the
                // last load at x: Q(x − Δ) = Q(x) − dQ/dx·Δ + O(Δ²), and
                // |Δ| ≤ rtol·(|x| + scale), so the remainder is below rounding.
                // Q_nl lives on K and reads C, where Δ = Z'_C·t.
                let a_c = &mut lr.a_c;
                for_row_dots(&lr.zc_check, lr.cols.len(), &lr.r_check, |ci, s| a_c[ci] = s);
                for e in &lr.entries {
                    self.q_nl[e.row_unknown] -= self.dq_nl[e.pos] * lr.a_c[e.ci];
                }
                self.q_at_accepted = true;
                lr.last_refine_steps = it + 1;
                return Ok(());
            }
            // Not converged: the next iterate is built on D (or whole, above).
        }
        self.x.copy_from_slice(&self.x_iter);
        Err(Failure::NotConverged { worst: worst.0, ratio: worst.1 })
    }
}
