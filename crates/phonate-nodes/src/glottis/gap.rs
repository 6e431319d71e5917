//! The posterior glottal gap and the aspiration source shared by the mass
//! and ribbon glottis models.
//!
//! **Gap.** A parallel chink beside the vibrating glottis with its own flow
//! U_p (Cranen & Schroeter 1996's "parallel chink with separate flow and
//! inertance"; REFERENCE_NEXT.md §4.2 item 3, a-TBCM's parallel duct, item 2):
//!
//! ```text
//! p_in − p_out − P_asp = (ρ/2)·U_p|U_p| / A_p²  +  8πμ·T/A_p² · U_p  +  L_p·dU_p/dt
//! L_p = ρ·(T + 2·0.61·sqrt(A_p/π)) / A_p
//! ```
//!
//! the Bernoulli drop of a jet that loses its kinetic energy (Hanson 1995:
//! U_ch = A_ch·sqrt(2P_s/ρ)), the Poiseuille drop of a circular duct of length
//! T (a-TBCM's R_p), and the inertance with Cranen & Schroeter's end
//! corrections 0.61·sqrt(A/π) at both ends. T defaults to 0.3 cm, Hanson's
//! l_g of the chink inertance. The gap's flow joins the membranous flow: the
//! glottis's `flow` output is their sum (what the tract receives), `gap_flow`
//! the leak alone. Typical areas 0.03–0.1 cm² (data/glottal_leak_areas.csv).
//!
//! **Aspiration.** The noise law of [`crate::noise`] as a pressure source at the
//! glottal exit, in series with the total glottal flow: P_asp enters the flow
//! rows of the membranous glottis and of the gap, downstream of the
//! intraglottal pressures (which IF72 eq. 13 reckon from P_s). Re is that of
//! the total flow (low-passed at 500 Hz as in the noise node) through the
//! total open area (the smaller membranous area, max(0, ·), plus the gap) of
//! the accepted step, and the pressure of step n+1
//! follows from step n (explicit, as in the noise node).

use phonate_core::element::{Entry, LinearStamp, Load, Quantity, Setup, Unknown, View};
use phonate_core::spec::{BuildCtx, Checks};

use crate::noise::{reynolds, NoiseLaw, TurbulenceNoise, STREAM_ASPIRATION};

/// Cranen & Schroeter's end correction, × sqrt(A/π), at each end of the chink.
const END_CORRECTION: f64 = 0.61;

/// The gap branch: its geometry, air constants, flow unknown and entries.
struct Gap {
    area_cm2: f64,
    length_cm: f64,
    rho_g_cm3: f64,
    mu_poise: f64,
    u: Unknown,
    /// KCL (in, U_p), (out, U_p) and the branch's (U_p, in), (U_p, out): constant.
    linear: Option<[Entry; 4]>,
    /// (U_p, U_p): the nonlinear drop and the inertance.
    diagonal: Option<Entry>,
}

impl Gap {
    fn inertance(&self) -> f64 {
        let a = self.area_cm2;
        self.rho_g_cm3 * (self.length_cm + 2.0 * END_CORRECTION * (a / std::f64::consts::PI).sqrt()) / a
    }
    fn viscous(&self) -> f64 {
        8.0 * std::f64::consts::PI * self.mu_poise * self.length_cm / (self.area_cm2 * self.area_cm2)
    }
}

/// A glottis's optional posterior gap and aspiration source (default: neither).
#[derive(Default)]
pub struct GlottalLeak {
    gap: Option<Gap>,
    aspiration: Option<TurbulenceNoise>,
    rho_g_cm3: f64,
    mu_poise: f64,
}

impl GlottalLeak {
    /// From the spec fields `gap_area_cm2` (0: no gap), `gap_length_cm` and
    /// `aspiration`; problems go to `c`.
    pub fn build(ctx: &BuildCtx, c: &mut Checks, gap_area_cm2: f64, gap_length_cm: f64, aspiration: Option<&NoiseLaw>) -> GlottalLeak {
        if let Some(law) = aspiration {
            law.check(c, "aspiration", ctx.sample_rate_hz);
        }
        let (rho_g_cm3, mu_poise) = (ctx.constants.rho_g_cm3, ctx.constants.mu_poise);
        let gap = (gap_area_cm2 > 0.0).then_some(Gap { area_cm2: gap_area_cm2, length_cm: gap_length_cm, rho_g_cm3, mu_poise, u: Unknown::GROUND, linear: None, diagonal: None });
        GlottalLeak { gap, aspiration: aspiration.map(|l| TurbulenceNoise::new(l, STREAM_ASPIRATION, ctx.sample_rate_hz)), rho_g_cm3, mu_poise }
    }

    /// No gap and no aspiration: the glottis is exactly the model without them.
    pub fn is_none(&self) -> bool {
        self.gap.is_none() && self.aspiration.is_none()
    }

    /// Declares the gap's flow unknown and entries between `p_in` and `p_out`.
    pub fn setup(&mut self, s: &mut Setup, p_in: Unknown, p_out: Unknown) {
        if let Some(g) = self.gap.as_mut() {
            g.u = s.unknown("u_gap", Quantity::Flow);
            g.linear = Some([s.linear_entry(p_in, g.u), s.linear_entry(p_out, g.u), s.linear_entry(g.u, p_in), s.linear_entry(g.u, p_out)]);
            g.diagonal = Some(s.entry(g.u, g.u));
        }
    }

    pub fn stamp_linear(&self, s: &mut LinearStamp) {
        if let Some(g) = &self.gap {
            // KCL: U_p leaves `in`, enters `out`; branch row: … − p_in + p_out.
            for (e, v) in g.linear.expect("setup before stamp").iter().zip([1.0, -1.0, -1.0, 1.0]) {
                s.g(*e, v);
            }
        }
    }

    /// The gap row's nonlinear terms: drop(U_p) + P_asp and the inertance.
    pub fn load(&self, ctx: &mut Load) {
        let Some(g) = &self.gap else { return };
        let e = g.diagonal.expect("setup before load");
        let u = ctx.x(g.u);
        let kinetic = 0.5 * g.rho_g_cm3 / (g.area_cm2 * g.area_cm2);
        ctx.f(g.u, kinetic * u * u.abs() + g.viscous() * u + self.exit_pressure_dyn_cm2());
        ctx.df(e, 2.0 * kinetic * u.abs() + g.viscous());
        ctx.q(g.u, g.inertance() * u);
        ctx.dq(e, g.inertance());
    }

    /// The aspiration pressure of the step being solved (0 without one), dyn/cm².
    pub fn exit_pressure_dyn_cm2(&self) -> f64 {
        self.aspiration.as_ref().map_or(0.0, TurbulenceNoise::pressure_dyn_cm2)
    }

    /// The gap's flow at `view` (0 without a gap), cm³/s.
    pub fn gap_flow(&self, view: &View) -> f64 {
        self.gap.as_ref().map_or(0.0, |g| view.x(g.u))
    }

    /// The gap's area (0 without one), cm².
    pub fn gap_area_cm2(&self) -> f64 {
        self.gap.as_ref().map_or(0.0, |g| g.area_cm2)
    }

    /// After an accepted step with membranous flow `flow_cm3_s` through the
    /// open area `area_cm2`: the aspiration of the next step.
    pub fn accept(&mut self, view: &View, flow_cm3_s: f64, area_cm2: f64) {
        let (total_flow, total_area) = (flow_cm3_s + self.gap_flow(view), area_cm2.max(0.0) + self.gap_area_cm2());
        if let Some(n) = self.aspiration.as_mut() {
            // Re of the flow low-passed at 500 Hz (noise.rs), through the area of the step.
            let re = reynolds(self.rho_g_cm3, self.mu_poise, n.smooth_flow(total_flow), total_area);
            n.advance(re);
        }
    }

    pub fn reset(&mut self) {
        if let Some(n) = self.aspiration.as_mut() {
            n.reset();
        }
    }

    /// Facts for summary.json (none without a gap or aspiration).
    pub fn metadata(&self) -> Vec<(&'static str, String)> {
        let mut m = Vec::new();
        if let Some(g) = &self.gap {
            m.push(("gap_area_cm2", format!("{}", g.area_cm2)));
            m.push(("gap_law", "parallel chink: (rho/2) U|U|/A^2 + 8 pi mu T/A^2 U + L dU/dt (Cranen & Schroeter 1996)".to_string()));
        }
        if self.aspiration.is_some() {
            m.push(("aspiration", "P = G (Re^2 - Re_c^2) w(t) at the glottal exit, Re of the total flow and open area of the previous step".to_string()));
        }
        m
    }
}
