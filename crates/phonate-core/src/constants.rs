//! Physical constants of air at body temperature, in CGS units.
//!
//! Defaults are Childers' values (Appendix A10, Fig. A10.27); a graph may override
//! any of them in its `constants` block. Derived quantities are computed here,
//! never typed twice.

use serde::{Deserialize, Serialize};

/// 1 cm H2O in dyn/cm² (standard gravity 980.665 cm/s², water 1 g/cm³).
pub const DYN_CM2_PER_CMH2O: f64 = 980.665;

/// The constants every node reads through its build context.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicalConstants {
    /// Air density ρ, g/cm³: 1.14e-3, moist air at 37 °C (Childers Fig. A10.27).
    pub rho_g_cm3: f64,
    /// Sound speed c, cm/s: 3.53e4, moist air at 37 °C (Childers Fig. A10.27).
    pub c_cm_s: f64,
    /// Shear viscosity μ, poise (dyn·s/cm²): 1.86e-4 (Childers Fig. A10.27).
    pub mu_poise: f64,
    /// Heat-conduction coefficient λ, cal/(cm·s·K): 0.055e-3 (Childers Fig. A10.27).
    pub lambda_cal_cm_s_k: f64,
    /// Adiabatic constant η (ratio of specific heats): 1.4 (Childers Fig. A10.27).
    pub eta_adiabatic: f64,
    /// Specific heat at constant pressure c_p, cal/(g·K): 0.24 (Childers Fig. A10.27).
    pub cp_cal_g_k: f64,
    /// Tissue density, g/cm³: 1.04 (LeTalker `c.rho`, REFERENCE §1).
    pub tissue_density_g_cm3: f64,
}

impl Default for PhysicalConstants {
    fn default() -> Self {
        PhysicalConstants {
            rho_g_cm3: 1.14e-3,
            c_cm_s: 3.53e4,
            mu_poise: 1.86e-4,
            lambda_cal_cm_s_k: 0.055e-3,
            eta_adiabatic: 1.4,
            cp_cal_g_k: 0.24,
            tissue_density_g_cm3: 1.04,
        }
    }
}

impl PhysicalConstants {
    /// Characteristic impedance of air ρc, g/(cm²·s).
    pub fn rho_c(&self) -> f64 {
        self.rho_g_cm3 * self.c_cm_s
    }
    /// ρc², dyn/cm²: the bulk modulus of air under adiabatic compression.
    pub fn rho_c2(&self) -> f64 {
        self.rho_g_cm3 * self.c_cm_s * self.c_cm_s
    }

    /// Every problem with the constants, as (field, message).
    pub fn problems(&self) -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        let fields: [(&'static str, f64); 7] = [
            ("rho_g_cm3", self.rho_g_cm3),
            ("c_cm_s", self.c_cm_s),
            ("mu_poise", self.mu_poise),
            ("lambda_cal_cm_s_k", self.lambda_cal_cm_s_k),
            ("eta_adiabatic", self.eta_adiabatic),
            ("cp_cal_g_k", self.cp_cal_g_k),
            ("tissue_density_g_cm3", self.tissue_density_g_cm3),
        ];
        for (name, v) in fields {
            if !v.is_finite() || v <= 0.0 {
                out.push((name, format!("must be a finite number > 0, got {v}")));
            }
        }
        if self.eta_adiabatic.is_finite() && self.eta_adiabatic <= 1.0 {
            out.push(("eta_adiabatic", format!("must be > 1, got {}", self.eta_adiabatic)));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_default_constants_expect_rho_c_of_childers() {
        let k = PhysicalConstants::default();
        // 1.14e-3 g/cm³ × 3.53e4 cm/s = 40.242 g/(cm²·s).
        assert!((k.rho_c() - 40.242).abs() < 1e-9);
        assert!((k.rho_c2() - 40.242 * 3.53e4).abs() < 1e-6);
        assert!((DYN_CM2_PER_CMH2O - 980.665).abs() < 1e-12);
    }
}
