//! Glottis models: the glottal orifice flow law shared by every model, and the
//! self-oscillating and kinematic glottis nodes built on it.

pub mod body_cover;
pub mod body_cover_rules;
pub mod fixed;
pub mod gap;
pub mod mass_model;
mod mass_step;
pub mod orifice;
pub mod titze2002;
pub mod ribbon;
pub mod one_mass;
pub mod two_mass;
