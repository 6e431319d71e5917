//! phonate-nodes: the standard nodes of phonate.
//!
//! One file per model family, each citing its source. **Architecture
//! Invariant:** no node names a faer type; nodes stamp only through the core's
//! handles ([`phonate_core::element`]).

pub mod ends;
pub mod glottis;
pub mod ladder;
pub mod noise;
pub mod primitives;
pub mod radiation;
pub mod sources;
pub mod tract;

/// Forces the linker to keep this crate's node registrations (typetag and
/// inventory register through constructors in this crate's object files).
pub fn link() {}
