//! `synhand._synhand`: the Python extension module behind `import synhand` (pyo3, numpy).
//!
//! The API mirrors the library, not the command line: [`config::PyConfig`] and
//! [`pipeline::PyPipeline`] (numpy in, numpy out, `run` with the GIL released), hands
//! ([`hand::PyHand`]: kinematics, Jacobians, limits, couplings), fitted synergy models
//! ([`model::PySynergyModel`]), grasp programs and the fidelity report ([`offline`]), the runtime
//! ([`runtime`]: a sender of inputs and a monitor of a node's services), and synergy sources and
//! mapping strategies written in Python ([`plugins`]), registered under a name and then used from
//! a TOML config like any built-in. The pure-Python part of the package
//! (`apps/python/python/synhand`) adds the base classes, docstrings and type stubs.
//!
//! Errors are raised as the exceptions below, carrying the library's own message (which names the
//! file, line and field for config errors).

use pyo3::prelude::*;
use pyo3::types::PyModule;

mod config;
mod hand;
mod model;
mod offline;
mod pipeline;
mod plugins;
mod runtime;
mod shipped;
mod util;

pyo3::create_exception!(
    _synhand,
    SynhandError,
    pyo3::exceptions::PyException,
    "Base class of synhand's errors."
);
pyo3::create_exception!(
    _synhand,
    ConfigError,
    SynhandError,
    "A config (or a plugin's section of it) is wrong; the message names the file, line and field."
);
pyo3::create_exception!(
    _synhand,
    StepError,
    SynhandError,
    "A pipeline step refused its input (wrong length, NaN, out of range) or a stage failed; no command was produced and the pipeline stays usable."
);
pyo3::create_exception!(
    _synhand,
    HandError,
    SynhandError,
    "A hand model is wrong or was asked something it cannot answer."
);
pyo3::create_exception!(
    _synhand,
    SynergyError,
    SynhandError,
    "A synergy source, its data or its model is wrong."
);
pyo3::create_exception!(
    _synhand,
    NodeError,
    SynhandError,
    "The runtime (iceoryx2 services of a node) failed or refused."
);

/// Converts the library's errors to the Python exception of their layer.
pub(crate) fn to_py(e: synhand_core::Error) -> PyErr {
    use synhand_core::Error as E;
    let msg = e.to_string();
    let mut layer = &e;
    while let E::InSection { error, .. } = layer {
        layer = error;
    }
    match layer {
        E::Config(_) => ConfigError::new_err(msg),
        E::Hand(_) => HandError::new_err(msg),
        E::Synergy(_) => SynergyError::new_err(msg),
        E::Step(_) => StepError::new_err(msg),
        // A plugin's own parameters and files are part of its config.
        E::Mapping(_) | E::Io { .. } | E::InSection { .. } => ConfigError::new_err(msg),
    }
}

#[pymodule]
fn _synhand(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SynhandError", py.get_type::<SynhandError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("StepError", py.get_type::<StepError>())?;
    m.add("HandError", py.get_type::<HandError>())?;
    m.add("SynergyError", py.get_type::<SynergyError>())?;
    m.add("NodeError", py.get_type::<NodeError>())?;
    config::register(m)?;
    hand::register(m)?;
    pipeline::register(m)?;
    model::register(m)?;
    offline::register(m)?;
    plugins::register(m)?;
    runtime::register(m)?;
    m.add_function(pyo3::wrap_pyfunction!(cli, m)?)?;
    Ok(())
}

/// Runs the `synhand` command line on `argv` (program name first) and returns its exit code:
/// what the `synhand` script of the Python package calls.
#[pyfunction]
fn cli(py: Python<'_>, argv: Vec<String>) -> u8 {
    py.detach(move || synhand::cli::exit_code(argv.into_iter().map(Into::into)))
}
