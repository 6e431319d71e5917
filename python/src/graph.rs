//! `phonate.Graph` (a graph source with its `set` assignments, validated at
//! construction) and `phonate.RunResult` (a run's samples as numpy arrays
//! and its summary dict).

use std::path::PathBuf;

use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use phonate_api::{load, run, summary, RunControl, Source};

use crate::{convert, interrupt, py_err};

/// A validated phonate graph: its source (a .ron file or RON text) and its
/// `set` assignments. Build one with `Graph.load` or `Graph.from_str`.
#[pyclass(module = "phonate", frozen)]
pub struct Graph {
    source: Source,
    sets: Vec<(String, String)>,
    file: String,
}

/// The samples and summary of one run (`Graph.run`).
#[pyclass(module = "phonate", frozen)]
pub struct RunResult {
    /// Times of the samples, s (numpy float64): step k is at k / sample_rate_hz, as signals.csv's `t_s`.
    #[pyo3(get)]
    t_s: Py<PyArray1<f64>>,
    /// One numpy float64 array per probe, keyed like the columns of signals.csv (`PROBE_UNIT`).
    #[pyo3(get)]
    signals: Py<PyDict>,
    /// What the summary is measured on (the CLI's streamed view of the run),
    /// until the summary is first asked for: the voice measures cost tens
    /// of milliseconds a second of run, which a caller who only wants the
    /// samples need not pay.
    pending: std::sync::Mutex<Option<Pending>>,
    summary: std::sync::OnceLock<Py<PyAny>>,
}

/// What a run's summary is measured on: the streamed view of the run, its
/// glottis probes and the graph's warnings.
type Pending = (run::RunOutput, Vec<(String, String)>, serde_json::Value);

impl Graph {
    fn options(&self, sample_rate_hz: Option<f64>, duration_s: Option<f64>, controls: Vec<phonate_core::graph::ControlInput>) -> phonate_core::LoadOptions {
        phonate_core::LoadOptions { controls, ..load::options(self.sets.clone(), sample_rate_hz, duration_s) }
    }

    fn new(py: Python<'_>, source: Source, sets: Vec<(String, String)>) -> PyResult<Graph> {
        let opts = load::options(sets.clone(), None, None);
        // Loaded and set up as `phonate check` does, so a graph that check refuses raises here.
        let file = py
            .detach(|| -> Result<String, phonate_api::Error> {
                let g = load(&source, &opts)?;
                phonate_core::circuit::Circuit::build(&g)?;
                Ok(g.file)
            })
            .map_err(py_err)?;
        Ok(Graph { source, sets, file })
    }
}

#[pymethods]
impl Graph {
    /// Loads and validates the .ron graph at `path`. `set` edits node fields
    /// as `--set` does: {"NODE.FIELD": value}, where a str is a RON value as
    /// written (a file is '"my.csv"'; relative paths resolve against the
    /// working directory) and a number, bool or list of numbers is that
    /// value. Raises GraphError with the CLI's located message.
    #[staticmethod]
    #[pyo3(signature = (path, set = None))]
    fn load(py: Python<'_>, path: PathBuf, set: Option<&Bound<'_, PyDict>>) -> PyResult<Graph> {
        Graph::new(py, Source::File(path), convert::sets(set)?)
    }

    /// Loads and validates a graph from RON text. Relative paths inside it
    /// resolve against `base_dir` (default: the working directory); messages
    /// name the text `name`. `set` is as for Graph.load.
    #[staticmethod]
    #[pyo3(signature = (text, base_dir = None, set = None, name = "<string>".to_string()))]
    fn from_str(py: Python<'_>, text: String, base_dir: Option<PathBuf>, set: Option<&Bound<'_, PyDict>>, name: String) -> PyResult<Graph> {
        let base_dir = match base_dir {
            Some(d) => d,
            None => std::env::current_dir().map_err(|e| crate::GraphError::new_err(format!("base_dir: the working directory is unreadable ({e}); give base_dir")))?,
        };
        Graph::new(py, Source::Text { name, text, base_dir }, convert::sets(set)?)
    }

    /// The graph's file name as messages and summary["graph"] give it.
    #[getter]
    fn file(&self) -> &str {
        &self.file
    }

    /// Runs the graph in time, as `phonate run` does, and returns a RunResult
    /// with `t_s` (numpy float64 times, s), `signals` (dict of numpy float64
    /// arrays keyed like the columns of signals.csv) and `summary` (the dict
    /// of summary.json, without `wav`). `duration_s` and `sample_rate_hz`
    /// override the graph's solver settings; `controls` lets fields follow
    /// contours: {"NODE.FIELD": (t_s_array, value_array)}, linear between the
    /// points and held outside them, as `--control`. The GIL is released;
    /// Ctrl-C raises KeyboardInterrupt within a second. Raises GraphError for
    /// bad input and SimulationError when the run fails (time, node, value).
    #[pyo3(signature = (duration_s = None, sample_rate_hz = None, controls = None))]
    fn run(&self, py: Python<'_>, duration_s: Option<f64>, sample_rate_hz: Option<f64>, controls: Option<&Bound<'_, PyDict>>) -> PyResult<RunResult> {
        let opts = self.options(sample_rate_hz, duration_s, convert::controls(controls)?);
        let source = &self.source;
        let work = |cancel: &std::sync::atomic::AtomicBool| -> Result<(run::RunOutput, Pending), phonate_api::Error> {
            let g = load(source, &opts)?;
            let r = run::simulate(&g, RunControl { cancel: Some(cancel), progress: None })?;
            // The summary is measured as the streamed `phonate run` measures, so the two agree.
            let voice = summary::voice_probes(&g);
            let view = summary::streamed_view(&r, &voice);
            Ok((r, (view, voice, summary::warnings(&g))))
        };
        let (r, pending) = interrupt::run(py, work, |_| Ok(()))?.map_err(py_err)?;
        let dt_s = 1.0 / r.sample_rate_hz;
        let t_s: Vec<f64> = (0..r.steps).map(|k| k as f64 * dt_s).collect();
        let signals = PyDict::new(py);
        for (name, unit, _, samples) in r.probes {
            // The Vec becomes the array's buffer: no per-sample copy.
            signals.set_item(format!("{name}_{unit}"), samples.into_pyarray(py))?;
        }
        Ok(RunResult { t_s: t_s.into_pyarray(py).unbind(), signals: signals.unbind(), pending: std::sync::Mutex::new(Some(pending)), summary: std::sync::OnceLock::new() })
    }

    /// The AC analysis of `phonate ac`: a unit volume velocity driven into
    /// node `input` (default "glottis"), measured at probe or NODE.OUTPUT
    /// `output` (default "lips.flow"), on df_hz, 2·df_hz, … up to f_max_hz,
    /// with every contour frozen at time `at` (s). Returns a dict: "f_hz",
    /// "magnitude" (|H|), "magnitude_db" (response.csv's column), "phase_rad"
    /// (numpy float64 arrays) and "resonances" (a list of {"f_hz",
    /// "bandwidth_hz"} dicts, resonances.json's list).
    #[pyo3(signature = (f_max_hz = 5000.0, df_hz = 1.0, input = None, output = None, at = 0.0))]
    fn ac<'py>(&self, py: Python<'py>, f_max_hz: f64, df_hz: f64, input: Option<String>, output: Option<String>, at: f64) -> PyResult<Bound<'py, PyDict>> {
        let opts = self.options(None, None, Vec::new());
        let source = &self.source;
        let r = py
            .detach(|| -> Result<phonate_api::ac::AcOutputData, phonate_api::Error> {
                let g = load(source, &opts)?;
                phonate_api::ac::ac_at(&g, at, input.as_deref(), output.as_deref(), f_max_hz, df_hz)
            })
            .map_err(py_err)?;
        let d = PyDict::new(py);
        d.set_item("f_hz", r.f_hz.into_pyarray(py))?;
        d.set_item("magnitude", r.magnitude.into_pyarray(py))?;
        d.set_item("magnitude_db", r.magnitude_db.into_pyarray(py))?;
        d.set_item("phase_rad", r.phase_rad.into_pyarray(py))?;
        let res = PyList::empty(py);
        for x in &r.resonances {
            let e = PyDict::new(py);
            e.set_item("f_hz", x.f_hz)?;
            e.set_item("bandwidth_hz", x.bandwidth_hz)?;
            res.append(e)?;
        }
        d.set_item("resonances", res)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!("Graph({:?})", self.file)
    }
}

#[pymethods]
impl RunResult {
    /// The dict that summary.json holds (without its `wav` object: no files
    /// are written), measured when first read, with the GIL released.
    #[getter]
    fn summary(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        if let Some(s) = self.summary.get() {
            return Ok(s.clone_ref(py));
        }
        let pending = self.pending.lock().expect("no panics hold it").take();
        if let Some((view, voice, warnings)) = pending {
            let s = py.detach(|| {
                let mut extra = summary::summary_extra_of(&view, &voice);
                extra.insert("warnings".into(), warnings);
                summary::summary_json(&view, extra)
            });
            let _ = self.summary.set(convert::json_to_py(py, &s)?.unbind());
        }
        // Another thread took the view first and is measuring it: wait for it without the GIL.
        loop {
            if let Some(s) = self.summary.get() {
                return Ok(s.clone_ref(py));
            }
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(1)));
        }
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let n = self.t_s.bind(py).len().unwrap_or(0);
        let keys: Vec<String> = self.signals.bind(py).keys().iter().map(|k| k.to_string()).collect();
        format!("RunResult({n} samples; signals: {})", keys.join(", "))
    }
}
