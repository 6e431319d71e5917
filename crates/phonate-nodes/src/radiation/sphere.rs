//! Reference curve: a circular piston set in a rigid sphere of radius 9 cm
//! (Morse 1948; Morse & Ingard 1968 §7.2; Fant 1960's head model), interpolated
//! from `data/radiation_piston_in_sphere_vs_baffle.csv` (REFERENCE §7.3).
//!
//! ⚠ The table is the project's own series evaluation (a spherical cap of area A
//! with uniform radial velocity, 801 Legendre terms), not a published table; its
//! checks are the free-monopole low-frequency limit R → ρω²/(4πc) and Fant's K
//! factor shape (REFERENCE §7.3, §10.8). It covers A = 1, 2, 5 and 8 cm² and
//! 50–8000 Hz in 50 Hz steps at ρ = 1.14e-3 g/cm³, c = 3.5e4 cm/s.
//!
//! Interpolation: the normalized impedance Z·A/(ρc) depends only on ka and a/R_s,
//! so a query at sound speed c is read at the table frequency f·(3.5e4/c) (the
//! same ka and kR_s), linearly in frequency and linearly in A between the two
//! bracketing areas, and scaled back by ρc/A. Outside the table it returns None
//! rather than extrapolate.

use phonate_core::element::Complex;
use phonate_core::PhysicalConstants;

const TABLE: &str = include_str!("../../../../data/radiation_piston_in_sphere_vs_baffle.csv");
/// ρ and c of the table.
const TABLE_RHO: f64 = 1.14e-3;
const TABLE_C: f64 = 3.5e4;

struct Row {
    area_cm2: f64,
    f_hz: f64,
    r: f64,
    x: f64,
}

fn rows() -> Vec<Row> {
    TABLE
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("A_cm2") && !l.trim().is_empty())
        .filter_map(|l| {
            let v: Vec<f64> = l.split(',').map(|s| s.trim().parse().unwrap_or(f64::NAN)).collect();
            (v.len() >= 4 && v.iter().all(|x| x.is_finite())).then(|| Row { area_cm2: v[0], f_hz: v[1], r: v[2], x: v[3] })
        })
        .collect()
}

/// The areas the table covers, cm².
pub fn table_areas_cm2() -> Vec<f64> {
    let mut a: Vec<f64> = rows().iter().map(|r| r.area_cm2).collect();
    a.dedup();
    a
}

/// Normalized Z·A/(ρc) of the table at one tabulated area, linear in f.
fn normalized_at(rows: &[Row], area: f64, f_table_hz: f64) -> Option<(f64, f64)> {
    let sel: Vec<&Row> = rows.iter().filter(|r| r.area_cm2 == area).collect();
    let z0 = TABLE_RHO * TABLE_C / area;
    let i = sel.windows(2).position(|w| w[0].f_hz <= f_table_hz && f_table_hz <= w[1].f_hz)?;
    let (a, b) = (sel[i], sel[i + 1]);
    let t = (f_table_hz - a.f_hz) / (b.f_hz - a.f_hz);
    Some(((a.r + t * (b.r - a.r)) / z0, (a.x + t * (b.x - a.x)) / z0))
}

/// Z = p/U of a piston of `area_cm2` in a 9 cm sphere at `f_hz`, dyn·s/cm⁵, or
/// None outside the table (A outside 1–8 cm², or f·3.5e4/c outside 50–8000 Hz).
pub fn sphere_piston_impedance(k: &PhysicalConstants, area_cm2: f64, f_hz: f64) -> Option<Complex> {
    let rows = rows();
    let areas = table_areas_cm2();
    let f_table = f_hz * TABLE_C / k.c_cm_s;
    let i = areas.windows(2).position(|w| w[0] <= area_cm2 && area_cm2 <= w[1])?;
    let (a0, a1) = (areas[i], areas[i + 1]);
    let (r0, x0) = normalized_at(&rows, a0, f_table)?;
    let (r1, x1) = normalized_at(&rows, a1, f_table)?;
    let t = (area_cm2 - a0) / (a1 - a0);
    let z0 = k.rho_c() / area_cm2;
    Some(Complex { re: z0 * (r0 + t * (r1 - r0)), im: z0 * (x0 + t * (x1 - x0)) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn when_sphere_at_a_tabulated_point_expect_the_table_value() {
        let k = PhysicalConstants { rho_g_cm3: TABLE_RHO, c_cm_s: TABLE_C, ..Default::default() };
        // Row `5.0,1000,0.135618,1.3704,…` of the table; exact up to rounding.
        let z = sphere_piston_impedance(&k, 5.0, 1000.0).unwrap();
        assert!((z.re - 0.135618).abs() < 1e-9 && (z.im - 1.3704).abs() < 1e-9, "{z:?}");
        assert!(sphere_piston_impedance(&k, 0.5, 1000.0).is_none());
        assert!(sphere_piston_impedance(&k, 5.0, 9000.0).is_none());
    }

    #[test]
    fn when_sphere_at_low_frequency_expect_the_free_monopole_resistance() {
        // A piston in a sphere radiates as a free monopole at low frequency:
        // R → ρω²/(4πc), half the baffled value (REFERENCE §7.3). 2%: the table's
        // first row (50 Hz) still carries a (kR_s)² correction of ≈ 0.6%.
        let k = PhysicalConstants::default();
        let f = 100.0;
        let w = 2.0 * std::f64::consts::PI * f;
        let z = sphere_piston_impedance(&k, 2.0, f).unwrap();
        let monopole = k.rho_g_cm3 * w * w / (4.0 * std::f64::consts::PI * k.c_cm_s);
        assert!((z.re / monopole - 1.0).abs() < 0.02, "{} vs {}", z.re, monopole);
    }
}
