//! phonate-testkit: the conformance checks that every node kind, built-in or
//! custom, passes. Each check takes only the kind's registered [`NodeInfo`]
//! (its RON example is the test input), builds a small harness circuit around
//! it ([`harness`]) and returns a typed [`ConformanceError`] naming the kind and
//! the check when it fails:
//!
//! - [`check_round_trip`]: the example parses, serializes back and re-parses to
//!   the same spec (same RON text, same field values);
//! - [`check_build`]: the example builds in the harness and runs;
//! - [`check_jacobian`]: for nonlinear elements, dF/dx and dQ/dx from `load`
//!   against central finite differences of F and Q at random states;
//! - [`check_determinism`]: two runs with `reset` between, and a run of a fresh
//!   build, give bit-identical probe samples;
//! - [`check_no_allocation`]: stepping, loading and stamping allocate nothing
//!   (needs a counting allocator installed by the test binary, see [`counting`]);
//! - [`check_frequency_response`], the time-domain check: a source injects
//!   the waveform its parameters promise, sign and scale ([`source`]), and for
//!   linear elements the trapezoidal impulse response's DFT matches the AC
//!   transfer at bilinear-warped frequencies.
//!
//! [`check_all`] runs every check; a custom node crate calls it from its tests:
//!
//! ```text
//! phonate_testkit::install_counting_allocator!();
//!
//! #[test]
//! fn when_checking_my_kind_expect_conformance() {
//!     my_crate::link();
//!     let info = phonate_core::params::lookup("my_kind").unwrap();
//!     let report = phonate_testkit::check_all(&info, &Default::default(), Some(&phonate_testkit::counting::allocations_on_this_thread));
//!     assert!(report.passed(), "{report}");
//! }
//! ```

pub mod checks;
pub mod counting;
pub mod harness;
pub mod source;

use std::fmt;
use std::path::PathBuf;

pub use checks::{check_build, check_determinism, check_frequency_response, check_jacobian, check_no_allocation, check_round_trip};

use phonate_core::NodeInfo;

/// The conformance checks.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub enum Check {
    RoundTrip,
    Build,
    Jacobian,
    Determinism,
    NoAllocation,
    FrequencyResponse,
}

impl Check {
    pub const ALL: [Check; 6] = [Check::RoundTrip, Check::Build, Check::Jacobian, Check::Determinism, Check::NoAllocation, Check::FrequencyResponse];
    pub fn name(self) -> &'static str {
        match self {
            Check::RoundTrip => "RON round-trip",
            Check::Build => "build on example parameters",
            Check::Jacobian => "Jacobian against finite differences",
            Check::Determinism => "determinism on reset and re-run",
            Check::NoAllocation => "no allocation in the stamp",
            Check::FrequencyResponse => "time domain against frequency domain",
        }
    }
}

impl fmt::Display for Check {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A failed check: the kind, the check and what went wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("node kind `{kind}` fails the check `{check}`: {detail}")]
pub struct ConformanceError {
    pub kind: String,
    pub check: Check,
    pub detail: String,
}

impl ConformanceError {
    pub fn new(kind: &str, check: Check, detail: impl Into<String>) -> Self {
        ConformanceError { kind: kind.to_string(), check, detail: detail.into() }
    }
}

/// A check that did not fail.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Passed, with what was measured (e.g. the worst relative error).
    Passed(String),
    /// Not applicable to this kind (e.g. the Jacobian check of a linear element).
    Skipped(String),
}

/// Settings of the checks. `Config::default()` is what the registry gate uses.
#[derive(Clone, Debug)]
pub struct Config {
    /// Directory against which relative paths in examples resolve.
    pub base_dir: PathBuf,
    pub sample_rate_hz: f64,
    /// Steps of each run in the build, determinism and allocation checks.
    pub steps: usize,
    /// Number of random states of the Jacobian check.
    pub jacobian_states: usize,
    /// Seed of the random states (the checks are deterministic).
    pub seed: u64,
    /// Allowed Jacobian error, relative to the row's scale (see [`check_jacobian`]).
    pub jacobian_rtol: f64,
    /// Length of the impulse response of the frequency-response check (a power of two).
    pub response_steps: usize,
    /// Allowed |DFT − AC|, relative to the peak of |AC| (see [`check_frequency_response`]).
    pub response_rtol: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            base_dir: PathBuf::from("."),
            sample_rate_hz: 44100.0,
            steps: 400,
            jacobian_states: 6,
            seed: 0x0005_eed0_fa10,
            // Central differences with h = 1e-6 of the scale: truncation ~1e-12 and
            // rounding ~1e-10 relative; 1e-5 leaves room for steep terms (1/A³,
            // U|U| near 0) while a wrong factor or a missing entry (≥ 1e-3) fails.
            jacobian_rtol: 1e-5,
            response_steps: 16384,
            // tests/tests/tube.rs shows the trapezoid equals the bilinear transform
            // to ~1e-7 on a 35-section tube; 1e-6 of the peak is the same bound.
            response_rtol: 1e-6,
        }
    }
}

/// The outcome of every check on one kind.
#[derive(Clone, Debug)]
pub struct Report {
    pub kind: String,
    pub results: Vec<(Check, Result<Outcome, ConformanceError>)>,
}

impl Report {
    pub fn passed(&self) -> bool {
        self.results.iter().all(|(_, r)| r.is_ok())
    }
    pub fn failures(&self) -> Vec<&ConformanceError> {
        self.results.iter().filter_map(|(_, r)| r.as_ref().err()).collect()
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}:", self.kind)?;
        for (c, r) in &self.results {
            match r {
                Ok(Outcome::Passed(m)) => writeln!(f, "  ok    {c}: {m}")?,
                Ok(Outcome::Skipped(m)) => writeln!(f, "  skip  {c}: {m}")?,
                Err(e) => writeln!(f, "  FAIL  {c}: {}", e.detail)?,
            }
        }
        Ok(())
    }
}

/// Runs every check on `info`. Without an allocation counter the no-allocation
/// check is reported as a failure, so a gate cannot silently skip it.
pub fn check_all(info: &NodeInfo, cfg: &Config, allocations: Option<&dyn Fn() -> usize>) -> Report {
    let results = vec![
        (Check::RoundTrip, check_round_trip(info)),
        (Check::Build, check_build(info, cfg)),
        (Check::Jacobian, check_jacobian(info, cfg)),
        (Check::Determinism, check_determinism(info, cfg)),
        (
            Check::NoAllocation,
            match allocations {
                Some(a) => check_no_allocation(info, cfg, a),
                None => Err(ConformanceError::new(info.kind, Check::NoAllocation, "no allocation counter given (install phonate_testkit::install_counting_allocator!())")),
            },
        ),
        (Check::FrequencyResponse, check_frequency_response(info, cfg)),
    ];
    Report { kind: info.kind.to_string(), results }
}
