//! Typed errors: bad input ([`LoadError`], a list of [`Diagnostic`]s) and
//! failures while running ([`SimError`]).

use std::fmt;

/// A number as a message shows it: plain in the usual range, in exponent
/// form when very large or small (`{}` on 1e300 prints 301 digits).
pub fn fmt_value(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e7).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// One problem in a graph file, located as precisely as the input allows.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    pub file: String,
    /// 1-based; 0 when the problem has no place in a file (a --set, an unreadable file).
    pub line: usize,
    pub col: usize,
    pub node: Option<String>,
    pub field: Option<String>,
    pub message: String,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Line 0: no place in a file (a command-line --set, an unreadable file).
        if self.line == 0 {
            write!(f, "{}: ", self.file)?;
        } else {
            write!(f, "{}:{}:{}: ", self.file, self.line, self.col)?;
        }
        if let Some(n) = &self.node {
            write!(f, "node `{n}`: ")?;
        }
        if let Some(fl) = &self.field {
            write!(f, "field `{fl}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

/// Every problem found while loading a graph (bad input: exit code 2).
#[derive(Clone, Debug, PartialEq)]
pub struct LoadError {
    pub diagnostics: Vec<Diagnostic>,
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.diagnostics.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for LoadError {}

/// Where an unknown is, in the user's names: "unknown `u` of node `n`", or
/// for a junction's pressure (whose `node` is "the junction of `a.x` and
/// `b.y`") "the pressure at the junction of `a.x` and `b.y`".
fn place(node: &str, unknown: &str) -> String {
    if node.starts_with("the junction of") || node == "a junction" {
        format!("the {unknown} at {node}")
    } else {
        format!("unknown `{unknown}` of node `{node}`")
    }
}

/// A failure while running a simulation (exit code 1), or, for
/// [`SimError::Unsupported`] alone, a request the circuit cannot serve.
/// `node` names the element, or for a junction's pressure the ports that
/// meet there ("the junction of `lungs.out` and `glottis.in`"); never an
/// internal name.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("non-finite value {value} in {} at t = {t_s:.6} s", place(node, unknown))]
    NonFinite { t_s: f64, node: String, unknown: String, value: f64 },
    #[error("diverged: {} reached {value:e} at t = {t_s:.6} s", place(node, unknown))]
    Diverged { t_s: f64, node: String, unknown: String, value: f64 },
    #[error("Newton did not converge in {iterations} iterations at t = {t_s:.6} s; worst: {} (value {value:e}, last change {change:e})", place(node, unknown))]
    NewtonFailed { t_s: f64, iterations: usize, node: String, unknown: String, value: f64, change: f64 },
    /// The factorization failed; faer does not say at which pivot.
    #[error("the system matrix could not be factored at t = {t_s:.6} s: {detail}")]
    Singular { t_s: f64, detail: String },
    /// The AC analysis failed at one frequency (no time is involved).
    #[error("AC analysis at {f_hz} Hz: {detail}")]
    AcFailed { f_hz: f64, detail: String },
    /// Bad input found when the analysis is set up (exit code 2): an AC-only
    /// node in a transient run, an AC port on ground, an output with no AC
    /// form. The solver never reports a failure while running this way.
    #[error("{0}")]
    Unsupported(String),
}
