//! `phonate.sweep`: the library's sweep over a grid (rayon, `jobs`
//! threads), optionally one shard of it, returned as the rows of sweep.csv.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use phonate_api::batch::Lanes;
use phonate_api::sweep::{header, Axis, Metrics, Parallel, Shard, SweepPlan};

use crate::{convert, interrupt, py_err, GraphError};

/// One finished run of a sweep: its metrics, or its error message.
type RowResult = Result<Metrics, String>;

/// Runs the graph at `path` for every combination of the values in `grid`
/// ({"NODE.FIELD": values}, the first field varying slowest), in parallel
/// on `jobs` threads (default: one per core), each stepping `lanes` runs
/// together ("auto", 1, 4 or 8, as `phonate sweep --lanes`; the rows do
/// not depend on it), as `phonate sweep` does.
/// Returns one dict per run in grid order, with the keys and values of a
/// row of sweep.csv: the swept fields, every numeric summary metric under
/// dotted keys ("voice.f0_hz", "probes.glottal_flow.rms"; None where the
/// CSV cell is empty) and "error" (None, or the message of a run that
/// failed). `set` fixes fields for every run (as Graph.load), `controls` as
/// Graph.run. `shard=(i, n)` runs only the i-th (from 0) of n disjoint,
/// contiguous blocks of the grid, as `phonate sweep --shard i/n`.
/// `progress(done, total)` is called about every 50 ms. The GIL is
/// released; Ctrl-C raises KeyboardInterrupt within a second.
#[pyfunction]
#[pyo3(signature = (path, grid, jobs = None, lanes = None, duration_s = None, sample_rate_hz = None, set = None, controls = None, shard = None, progress = None))]
#[allow(clippy::too_many_arguments)] // Python's keyword arguments, each a documented option.
pub fn sweep<'py>(
    py: Python<'py>,
    path: PathBuf,
    grid: &Bound<'py, PyDict>,
    jobs: Option<usize>,
    lanes: Option<Bound<'py, PyAny>>,
    duration_s: Option<f64>,
    sample_rate_hz: Option<f64>,
    set: Option<&Bound<'py, PyDict>>,
    controls: Option<&Bound<'py, PyDict>>,
    shard: Option<(usize, usize)>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyList>> {
    let mut axes = Vec::new();
    for (k, v) in grid.iter() {
        let path: String = k.extract().map_err(|_| GraphError::new_err("grid: keys are NODE.FIELD strings"))?;
        let values = convert::floats(&format!("grid[{path:?}]"), &v)?;
        axes.push(Axis { path, values });
    }
    if axes.is_empty() {
        return Err(GraphError::new_err("sweep: give at least one field in grid, {\"NODE.FIELD\": values}"));
    }
    let lanes = match lanes {
        None => Lanes::Auto,
        Some(v) => {
            let text = v.extract::<String>().or_else(|_| v.extract::<i64>().map(|n| n.to_string())).map_err(|_| GraphError::new_err("lanes: \"auto\", 1, 4 or 8"))?;
            Lanes::parse(&text).map_err(py_err)?
        }
    };
    let shard = shard.map(|(i, n)| Shard::new(i, n)).transpose().map_err(py_err)?;
    let plan = SweepPlan { graph: path, fixed: convert::sets(set)?, axes, controls: convert::controls(controls)?, sample_rate_hz, duration_s };
    py.detach(|| plan.check()).map_err(py_err)?;
    let grid_values = plan.combinations();
    let block = shard.map_or(0..grid_values.len(), |s| s.rows(grid_values.len()));
    let combos = &grid_values[block];
    let results: Mutex<Vec<Option<RowResult>>> = Mutex::new(vec![None; combos.len()]);
    let done = AtomicUsize::new(0);
    let todo: Vec<usize> = (0..combos.len()).collect();
    let work = |cancel: &std::sync::atomic::AtomicBool| {
        // Ctrl-C stops the runs in flight too: a Python caller wants control back.
        plan.run_rows(combos, &todo, Parallel { jobs, lanes }, cancel, Some(cancel), |i, r| {
            results.lock().expect("no panics hold it")[i] = Some(r);
            done.fetch_add(1, Ordering::Relaxed);
        })
    };
    let tick = |_: Python<'_>| -> PyResult<()> {
        match &progress {
            Some(f) => f.call1((done.load(Ordering::Relaxed), combos.len())).map(|_| ()),
            None => Ok(()),
        }
    };
    interrupt::run(py, work, tick)?.map_err(py_err)?;
    rows(py, &plan.axes, combos, results.into_inner().expect("no panics hold it"))
}

/// The rows as dicts under sweep.csv's header (the first run that finished
/// without error gives the metric keys, as in the CSV).
fn rows<'py>(py: Python<'py>, axes: &[Axis], combos: &[Vec<f64>], results: Vec<Option<RowResult>>) -> PyResult<Bound<'py, PyList>> {
    let first_ok = results.iter().flatten().find_map(|r| r.as_ref().ok());
    let keys = header(axes, first_ok);
    let metric_keys = &keys[axes.len()..keys.len() - 1];
    let list = PyList::empty(py);
    for (values, r) in combos.iter().zip(results) {
        let d = PyDict::new(py);
        for (a, v) in axes.iter().zip(values) {
            d.set_item(&a.path, *v)?;
        }
        let r = r.unwrap_or_else(|| Err("interrupted".into()));
        for k in metric_keys {
            let v = r.as_ref().ok().and_then(|m| m.iter().find(|(x, _)| x == k)).and_then(|(_, v)| *v);
            d.set_item(k, v)?;
        }
        d.set_item("error", r.err())?;
        list.append(d)?;
    }
    Ok(list)
}
