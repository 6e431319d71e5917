//! The load of a mass-model glottis with the step's predicted areas
//! (`MassGlottis::lag_areas`, the default; [`super::two_mass`], "Explicit
//! decision"): the orifice's area-dependent parts, the damping switch, the
//! closure table and the inertive coefficients are then constant over the
//! step's Newton iterations, so they are computed once per step and each
//! iteration evaluates only what depends on the iterate.
//!
//! Every value is computed by the same expressions, in the same order, as
//! [`MassGlottis::local_load`] (the reference, which also serves
//! `lag_areas = false`), so the two agree to the bit (tested below). The
//! terms of the area columns are left out: the predicted areas do not depend
//! on this step's displacements, so `local_load` multiplies them by dA/dx = 0
//! and adds ±0 to entries that are never −0 (each starts at +0 and is built by
//! sums), which leaves them as they are. Only a non-finite factor would make
//! that product NaN, and then the flow row itself is not finite.

use super::mass_model::{MassGlottis, IN, N_LOCAL, OUT, U, V1, V2, X1, X2};
use super::orifice::{orifice_areas, OrificeAreas};

/// Rows of the nonlinear terms in a [`RowLoad`]: the flow and each mass's momentum.
pub(crate) const ROW_SLOT: [usize; N_LOCAL] = [usize::MAX, usize::MAX, 0, usize::MAX, 1, usize::MAX, 2];

/// F, Q and their Jacobians on the nonlinear rows only (U, V1, V2: see [`ROW_SLOT`]).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RowLoad {
    pub(crate) f: [f64; 3],
    pub(crate) q: [f64; 3],
    pub(crate) df: [[f64; N_LOCAL]; 3],
    pub(crate) dq: [[f64; N_LOCAL]; 3],
}

/// What the step's areas (after max(A, 0)) and contact flags fix, for the
/// areas and flags in `areas` and `contact`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct StepTerms {
    areas: [f64; 2],
    contact: [bool; 2],
    orifice: OrificeAreas,
    /// −2·kin1 and 0.5·R_v1 of the lower mass's pressure, the kinetic
    /// coefficient of the area change c12 and 2·c12 (IF72 eq. 13).
    kin1: f64,
    minus_2_kin1: f64,
    half_rv1: f64,
    half_rv2: f64,
    c12: f64,
    two_c12: f64,
    /// 2k and R_v1 + R_v2 of the orifice drop, L_g1 + L_g2.
    two_k: f64,
    rv_sum: f64,
    inertance: f64,
    /// Per mass: the damping r_j, the force area l_g·d_j, and l_g·d_j times
    /// the inertance share of its mean pressure (open glottis only).
    damping: [f64; 2],
    force_area: [f64; 2],
    inertive: [f64; 2],
    open: bool,
}

impl StepTerms {
    /// The terms for areas `a1`, `a2` (already max(A, 0)) and flags `contact`.
    pub(crate) fn new(g: &MassGlottis, a1: f64, a2: f64, contact: [bool; 2]) -> StepTerms {
        let orifice = orifice_areas(&g.geometry, a1, a2);
        StepTerms::with_orifice(g, orifice, contact)
    }

    /// As [`StepTerms::new`], with the orifice parts at the areas already computed.
    pub(crate) fn with_orifice(g: &MassGlottis, orifice: OrificeAreas, contact: [bool; 2]) -> StepTerms {
        let p = &g.params;
        let rho = g.geometry.rho_g_cm3;
        let OrificeAreas { p1, p2, k, rv1, rv2, l1, l2, .. } = orifice;
        let kin1 = 1.37 * 0.5 * rho / (p1 * p1);
        let c12 = 0.5 * rho * (1.0 / (p2 * p2) - 1.0 / (p1 * p1));
        let two = p.n_masses == 2;
        let inertive_share = [(0.5, 0.0), (1.0, 0.5)];
        let mut damping = [0.0; 2];
        let mut force_area = [0.0; 2];
        let mut inertive = [0.0; 2];
        for j in 0..p.n_masses {
            let zeta = if contact[j] { p.zeta_closed[j] } else { p.zeta_open[j] };
            damping[j] = 2.0 * zeta * (p.mass_g[j] * p.k_dyn_cm[j]).sqrt();
            force_area[j] = p.length_cm * p.thickness_cm[j];
            let (c1, c2) = inertive_share[j];
            let li = c1 * l1 + c2 * l2;
            inertive[j] = force_area[j] * li;
        }
        StepTerms {
            areas: [orifice.a1, orifice.a2],
            contact,
            orifice,
            kin1,
            minus_2_kin1: -2.0 * kin1,
            half_rv1: 0.5 * rv1,
            half_rv2: 0.5 * rv2,
            c12,
            two_c12: 2.0 * c12,
            two_k: 2.0 * k,
            rv_sum: rv1 + rv2,
            inertance: l1 + l2,
            damping,
            force_area,
            inertive,
            open: !contact[0] && (!two || !contact[1]),
        }
    }

    fn is_for(&self, a1: f64, a2: f64, contact: [bool; 2]) -> bool {
        self.areas == [a1, a2] && self.contact == contact
    }
}

/// A pressure's value and its derivatives by P_s and U (those by the areas
/// are not needed with predicted areas).
#[derive(Clone, Copy)]
struct Pressure {
    value: f64,
    d_ps: f64,
    d_u: f64,
}

impl MassGlottis {
    /// The nonlinear rows of [`MassGlottis::local_load`] at `s` when the areas
    /// are the step's predicted ones, from the step's terms (computed again
    /// when the areas or flags were set since the prediction, as tests do).
    pub(crate) fn lagged_rows(&self, s: &[f64; N_LOCAL]) -> RowLoad {
        let step = &self.step_terms;
        let [a1, a2] = self.area_step_cm2.map(|a| if a > 0.0 { a } else { 0.0 });
        let fresh;
        let st = if step.is_for(a1, a2, self.step_contact) {
            step
        } else {
            fresh = StepTerms::new(self, a1, a2, self.step_contact);
            &fresh
        };
        let p = &self.params;
        let two = p.n_masses == 2;
        let mut l = RowLoad { f: [0.0; 3], q: [0.0; 3], df: [[0.0; N_LOCAL]; 3], dq: [[0.0; N_LOCAL]; 3] };
        let (ps, p1, u) = (s[IN], s[OUT], s[U]);
        let OrificeAreas { k, rv1, rv2, .. } = st.orifice;
        let uu = u * u.abs();
        let au = u.abs();

        // Flow row, as `orifice_terms_for` and `local_load` build it.
        let dp = k * uu + st.rv_sum * u;
        l.f[0] = dp - ps + p1;
        if !self.leak.is_none() {
            l.f[0] += self.leak.exit_pressure_dyn_cm2();
        }
        l.df[0][U] += st.two_k * u.abs() + rv1 + rv2;
        l.df[0][IN] -= 1.0;
        l.df[0][OUT] += 1.0;
        l.q[0] = st.inertance * u;
        l.dq[0][U] += st.inertance;

        // The mean pressures on the masses (`mass_pressures_for`) and the closure table.
        let drop1 = rv1 * u;
        let m1 = Pressure { value: ps - st.kin1 * uu - 0.5 * drop1, d_ps: 1.0, d_u: st.minus_2_kin1 * au - st.half_rv1 };
        let drop2 = rv2 * u;
        let m2 = Pressure { value: m1.value - 0.5 * drop1 - st.c12 * uu - 0.5 * drop2, d_ps: 1.0, d_u: m1.d_u - st.half_rv1 - st.two_c12 * au - st.half_rv2 };
        let sub = Pressure { value: ps, d_ps: 1.0, d_u: 0.0 };
        let zero = Pressure { value: 0.0, d_ps: 0.0, d_u: 0.0 };
        let contact = st.contact;
        let (f1, f2) = if !two {
            (if contact[0] { sub } else { m1 }, zero)
        } else {
            match (contact[0], contact[1]) {
                (false, false) => (m1, m2),
                (true, _) => (sub, zero),
                (false, true) => (sub, sub),
            }
        };

        for j in 0..p.n_masses {
            let (xr, vr, slot) = if j == 0 { (X1, V1, 1) } else { (X2, V2, 2) };
            let (x, v) = (s[xr], s[vr]);
            let m = p.mass_g[j];
            let r = st.damping[j];
            let (sp, dsp) = self.spring(j, x);
            let force_area = st.force_area[j];
            let pr = if j == 0 { f1 } else { f2 };
            l.q[slot] = m * v;
            l.dq[slot][vr] = m;
            l.f[slot] = r * v + sp - force_area * pr.value;
            l.df[slot][vr] += r;
            l.df[slot][xr] += dsp;
            if two {
                let (xo, other) = if j == 0 { (X2, s[X2]) } else { (X1, s[X1]) };
                l.f[slot] += p.kc_dyn_cm * (x - other);
                l.df[slot][xr] += p.kc_dyn_cm;
                l.df[slot][xo] -= p.kc_dyn_cm;
            }
            l.df[slot][IN] -= force_area * pr.d_ps;
            l.df[slot][U] -= force_area * pr.d_u;
            if st.open {
                l.q[slot] += st.inertive[j] * u;
                l.dq[slot][U] += st.inertive[j];
            }
        }
        l
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::glottis::gap::GlottalLeak;
    use crate::glottis::mass_model::tests::ctx_with_tract;
    use crate::glottis::one_mass::OneMassSpec;
    use crate::glottis::two_mass::TwoMassSpec;

    /// Every nonlinear row's F and Q and every entry of the pattern, to the bit.
    fn check_same(g: &MassGlottis, s: &[f64; N_LOCAL]) {
        let full = g.local_load(s);
        let rows = g.lagged_rows(s);
        for r in [U, V1, V2].into_iter().take(1 + g.params.n_masses) {
            let slot = ROW_SLOT[r];
            assert_eq!(full.f[r].to_bits(), rows.f[slot].to_bits(), "F[{r}] at {s:?}");
            assert_eq!(full.q[r].to_bits(), rows.q[slot].to_bits(), "Q[{r}] at {s:?}");
            for c in 0..g.n_local() {
                let (a, b) = (full.df[r][c], rows.df[slot][c]);
                assert_eq!(a.to_bits(), b.to_bits(), "dF[{r}][{c}] {a} vs {b} at {s:?}");
                let (a, b) = (full.dq[r][c], rows.dq[slot][c]);
                assert_eq!(a.to_bits(), b.to_bits(), "dQ[{r}][{c}] {a} vs {b} at {s:?}");
            }
        }
    }

    fn states() -> Vec<[f64; N_LOCAL]> {
        vec![
            [7845.0, 300.0, 250.0, 0.02, 15.0, -0.005, -8.0],
            [7000.0, 900.0, -30.0, 0.01, -20.0, 0.03, 5.0],
            [7845.0, -200.0, 5.0, -0.025, -3.0, 0.004, 12.0],
            [7845.0, 12.5, 1e-12, -0.04, 0.0, -0.03, -0.5],
            [0.0; N_LOCAL],
        ]
    }

    #[test]
    fn when_areas_are_predicted_expect_the_rows_of_local_load_to_the_bit() {
        let k = phonate_core::PhysicalConstants::default();
        let ctx = ctx_with_tract(&k, &[None, Some(5.0)]);
        let two = TwoMassSpec::default();
        let one = OneMassSpec::default();
        let mut glottises = vec![two.build_glottis(&ctx, two.param_checks()).expect("valid"), one.build_glottis(&ctx, one.param_checks()).expect("valid")];
        let breathy = TwoMassSpec { gap_area_cm2: 0.03, ..TwoMassSpec::default() };
        glottises.push(breathy.build_glottis(&ctx, breathy.param_checks()).expect("valid"));
        for g in &mut glottises {
            assert!(g.lag_areas);
            let [a1, a2] = g.area_step_cm2.map(|a| a.max(0.0));
            assert!(g.step_terms.is_for(a1, a2, g.step_contact), "the prediction's terms are the step's");
            // The step's own terms (from the prediction), then areas and flags
            // set by hand (terms computed afresh), open, closed and at ε.
            for s in states() {
                check_same(g, &s);
            }
            for areas in [[0.07, 0.03], [-0.01, 0.02], [0.0, 0.0], [1e-7, -3e-3]] {
                for contact in [[false, false], [true, false], [false, true], [true, true]] {
                    g.area_step_cm2 = areas;
                    g.step_contact = contact;
                    for s in states() {
                        check_same(g, &s);
                    }
                }
            }
        }
        assert!(!glottises[2].leak.is_none() && GlottalLeak::default().is_none());
    }
}
