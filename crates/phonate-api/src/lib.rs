//! phonate as a library: what the `phonate` command does, without files or a
//! terminal. Load a graph ([`load`]: a path or a string, `--set`
//! assignments, controls as `(t, value)` arrays), run it in time feeding each
//! step's probe values to a sink ([`run`]), the summary.json object
//! ([`summary`]), the AC analysis ([`ac`]), sweeps over a grid with shards,
//! cancellation and progress ([`sweep`]), and the node list ([`nodes`]).
//! The CLI (`phonate-cli`) writes files around it; the Python module
//! (`python/`) hands its buffers to numpy.
//!
//! **Architecture Invariant:** this crate neither prints nor parses command
//! lines; errors are [`Error`] values that keep the CLI's messages, so a
//! caller of the library and a user of the CLI read the same words.

pub mod ac;
pub mod batch;
pub mod load;
pub mod nodes;
pub mod run;
pub mod summary;
pub mod sweep;

pub use load::{load, Source};
pub use run::{RunControl, RunOutput, Stats};

/// Links the standard node kinds into the binary that uses this crate
/// (node kinds register at link time).
pub fn link() {
    phonate_nodes::link();
}

/// What went wrong: bad input (the CLI's exit 2, Python's `GraphError`), a
/// failure while running (exit 1, `SimulationError`), or a cancelled run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    #[error("{0}")]
    BadInput(String),
    #[error("{0}")]
    Failure(String),
    /// The cancel flag of [`RunControl`] was set.
    #[error("interrupted")]
    Interrupted,
}

impl From<phonate_core::LoadError> for Error {
    fn from(e: phonate_core::LoadError) -> Self {
        Error::BadInput(e.to_string())
    }
}

impl From<phonate_core::SimError> for Error {
    fn from(e: phonate_core::SimError) -> Self {
        match e {
            // Found at setup: the input asks for something the solver cannot do.
            phonate_core::SimError::Unsupported(m) => Error::BadInput(m),
            other => Error::Failure(other.to_string()),
        }
    }
}
