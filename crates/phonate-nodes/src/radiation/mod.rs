//! Radiation loads at the lips.

pub mod flanagan;

use phonate_core::spec::{BuildCtx, FieldProblem};

/// The mouth area: the node's own `area_cm2`, else the area of the tube it terminates.
pub fn mouth_area(own: Option<f64>, ctx: &BuildCtx) -> Result<f64, FieldProblem> {
    match own.or(ctx.adjacent_area_cm2.first().copied().flatten()) {
        Some(a) if a.is_finite() && a > 0.0 => Ok(a),
        Some(a) => Err(FieldProblem::field("area_cm2", format!("must be > 0, got {a}"))),
        None => Err(FieldProblem::field("area_cm2", "not given, and no tube is connected to take the mouth area from")),
    }
}
