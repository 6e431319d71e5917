//! Loading a graph the way every command does: from a file or from text,
//! with `--set` assignments (relative paths in them against the working
//! directory) and controls, from a CSV file or from `(t, value)` arrays.

use std::path::{Path, PathBuf};

use phonate_core::controls::Interpolation;
use phonate_core::graph::ControlInput;
use phonate_core::{Graph, LoadOptions};

use crate::Error;

/// Where a graph's RON text comes from.
#[derive(Clone, Debug)]
pub enum Source {
    /// A `.ron` file; relative paths inside it resolve against its directory.
    File(PathBuf),
    /// RON text named `name` in messages; relative paths inside it resolve against `base_dir`.
    Text { name: String, text: String, base_dir: PathBuf },
}

/// Loads and validates a graph (every problem at once, located).
pub fn load(source: &Source, opts: &LoadOptions) -> Result<Graph, Error> {
    crate::link();
    Ok(match source {
        Source::File(p) => Graph::load(p, opts)?,
        Source::Text { name, text, base_dir } => Graph::from_str(name, text, base_dir, opts)?,
    })
}

/// Load options for `sets`: relative paths in them resolve against the
/// working directory, where the user typed them.
pub fn options(sets: Vec<(String, String)>, sample_rate_hz: Option<f64>, duration_s: Option<f64>) -> LoadOptions {
    // Without a working directory (it was removed), the graph's directory is the only base left.
    let set_base_dir = std::env::current_dir().ok();
    LoadOptions { sets, sample_rate_hz, duration_s, set_base_dir, controls: Vec::new() }
}

/// A contour given as arrays (linear between its points, held outside
/// them, as `--control`); `label` names it in messages. The graph's load
/// checks the path, the times and the values.
pub fn control_from_arrays(path: &str, times_s: Vec<f64>, values: Vec<f64>, label: String) -> ControlInput {
    ControlInput { path: path.to_string(), times_s, values, interpolation: Interpolation::Linear, label }
}

/// `--control PATH=FILE`: a contour read from a CSV file of `t_s,value`
/// lines, through the same bounded regular-file read as every graph input.
pub fn control_from_file(path: &str, file: &Path) -> Result<ControlInput, Error> {
    let label = format!("--control {path}={}", file.display());
    let text = phonate_core::graph::read_input_text(file).map_err(|m| Error::BadInput(format!("{label}: {m}")))?;
    let (times_s, values) = phonate_core::controls::parse_contour_csv(&text).map_err(|m| Error::BadInput(format!("{label}: {}: {m}", file.display())))?;
    Ok(control_from_arrays(path, times_s, values, label))
}
