//! phonate-glottogram: kinematic (ribbon) models of the vocal folds and the
//! glottographic waveforms they imply (Childers App. A10.6–A10.7; Titze 1984).
//!
//! - [`kinematics`]: the Childers–Wu ribbon displacement ξ(y, z, t)
//!   ([`RibbonParams`], Fig. A10.30) and Titze's four-parameter form
//!   ([`TitzeParams`], Fig. A10.20) on an M × N grid ([`Grid`]).
//! - [`glottogram`]: projected and minimum glottal area, contact area with the
//!   incompressibility correction, EGG, at one instant or sampled over an interval.
//! - [`mass_panels`]: the same glottograms for a two-mass model drawn as two panels.
//! - [`fit`]: fitting the ribbon model to measured area and EGG waveforms by
//!   simulated annealing (A10.8, Fig. A10.31; Wu 1996).
//! - [`f0`]: a robust autocorrelation F0 estimate, for checking synthesized flows.
//! - [`wav`]: WAV input (16/24/32-bit PCM, 32-bit float, one chosen channel) for measured waveforms.
//!
//! **Architecture Invariant:** this crate knows nothing of the solver (no
//! phonate-core, no faer); nodes and commands call it, and so can parameter
//! fitting (Wu 1996, A10.8), which needs only [`RibbonParams`] and the waveform
//! functions.

pub mod f0;
pub mod fit;
pub mod glottogram;
pub mod kinematics;
pub mod mass_panels;
pub mod wav;

pub use glottogram::{areas_at, glottograms, minimum_area_cm2, projected_and_contact_cm2, AreasAt, ContactCorrection, EggParams, Glottograms, Sampling};
pub use kinematics::{displacement_grid_cm, FoldDisplacement, FoldKinematics, Grid, ParamProblem, RibbonParams, TitzeParams, DEFAULT_PHI_M_RAD};
