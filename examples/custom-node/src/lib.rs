//! phonate-custom-node: an example of a node crate that lives outside phonate.
//! It adds one node kind, the Helmholtz side-branch resonator
//! ([`helmholtz::HelmholtzResonatorSpec`], tag `helmholtz_resonator`), registered
//! through typetag and `phonate_core::inventory` exactly like the built-in kinds.
//!
//! Registrations run from constructors in this crate's object files, so a
//! binary sees the kind only if this crate is linked into it: call [`link`]
//! (any reference to the crate does) from the binary's `main`, as
//! `src/main.rs` does. Plugins loaded at run time (dylibs) are not supported.

pub mod helmholtz;

/// References this crate (and the standard nodes) so the linker keeps their
/// node registrations in the final binary. Call it once from `main` or a test.
pub fn link() {
    phonate_nodes::link();
}
