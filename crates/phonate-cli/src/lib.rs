//! The `phonate` command line. **Architecture Invariant:** this is the only crate
//! that prints, parses arguments, or uses anyhow.

pub mod commands;
pub mod outdir;
pub mod output;
pub mod stream;

use std::io::Write;

use clap::Parser;

/// Exit codes of the contract (DESIGN.md).
pub const EXIT_OK: i32 = 0;
pub const EXIT_FAILURE: i32 = 1;
pub const EXIT_BAD_INPUT: i32 = 2;

/// An error with its exit code: bad input (2) or a failure while running (1).
#[derive(Debug)]
pub enum CliError {
    BadInput(String),
    Failure(String),
}

impl CliError {
    pub fn code(&self) -> i32 {
        match self {
            CliError::BadInput(_) => EXIT_BAD_INPUT,
            CliError::Failure(_) => EXIT_FAILURE,
        }
    }
    pub fn message(&self) -> &str {
        match self {
            CliError::BadInput(m) | CliError::Failure(m) => m,
        }
    }
}

impl From<phonate_core::LoadError> for CliError {
    fn from(e: phonate_core::LoadError) -> Self {
        CliError::BadInput(e.to_string())
    }
}
impl From<phonate_core::SimError> for CliError {
    fn from(e: phonate_core::SimError) -> Self {
        match e {
            phonate_core::SimError::Unsupported(m) => CliError::BadInput(m),
            other => CliError::Failure(other.to_string()),
        }
    }
}
impl From<phonate_api::Error> for CliError {
    fn from(e: phonate_api::Error) -> Self {
        match e {
            phonate_api::Error::BadInput(m) => CliError::BadInput(m),
            phonate_api::Error::Failure(m) => CliError::Failure(m),
            phonate_api::Error::Interrupted => CliError::Failure("interrupted".into()),
        }
    }
}
impl From<anyhow::Error> for CliError {
    fn from(e: anyhow::Error) -> Self {
        CliError::Failure(format!("{e:#}"))
    }
}

/// Runs the command line with `args` (including the program name), writing to
/// `out` and `err`; returns the exit code.
pub fn main_with(args: &[String], out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    phonate_nodes::link();
    let cli = match commands::Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_BAD_INPUT } else { EXIT_OK };
            if code == EXIT_OK {
                let _ = write!(out, "{e}");
            } else {
                let _ = write!(err, "{e}");
            }
            return code;
        }
    };
    match commands::dispatch(cli, out, err) {
        Ok(()) => EXIT_OK,
        Err(e) => {
            let _ = writeln!(err, "error: {}", e.message());
            e.code()
        }
    }
}
