//! `import phonate`: the Python face of phonate (PyO3, abi3). Every call
//! goes through `phonate_api`, the library the CLI is a layer over, so a
//! Python run gives the samples, summary, resonances and sweep rows that
//! `phonate run`, `ac` and `sweep` write, and bad input raises the message
//! the CLI prints. Runs and sweeps release the GIL; Ctrl-C stops them
//! within a tenth of a second ([`interrupt`]).

mod convert;
mod graph;
mod interrupt;
mod sweep;

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

create_exception!(phonate, PhonateError, PyException, "Base class of every error phonate raises.");
create_exception!(phonate, GraphError, PhonateError, "Bad input: the graph, a `set` assignment, a control or an option (the CLI's exit 2), with the CLI's located message (file:line:column, node, field).");
create_exception!(phonate, SimulationError, PhonateError, "A failure while running (the CLI's exit 1): the time, the node and the value.");

/// The Python exception of a library error.
pub(crate) fn py_err(e: phonate_api::Error) -> PyErr {
    match e {
        phonate_api::Error::BadInput(m) => GraphError::new_err(m),
        phonate_api::Error::Failure(m) => SimulationError::new_err(m),
        phonate_api::Error::Interrupted => pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted"),
    }
}

/// Every registered node kind, as `phonate nodes --json` lists them: one dict
/// per kind with `kind`, `summary`, `citation`, `ports`, `fields` (name,
/// unit, range, default, doc, varies), `outputs`, `nonlinear`,
/// `transient_capable` and `example` (RON).
#[pyfunction]
fn nodes(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    phonate_api::link();
    let v = phonate_api::nodes::nodes_json();
    convert::json_to_py(py, &v["nodes"])
}

#[pymodule]
fn phonate(m: &Bound<'_, PyModule>) -> PyResult<()> {
    phonate_api::link();
    m.add("PhonateError", m.py().get_type::<PhonateError>())?;
    m.add("GraphError", m.py().get_type::<GraphError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    m.add_class::<graph::Graph>()?;
    m.add_class::<graph::RunResult>()?;
    m.add_function(wrap_pyfunction!(nodes, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
