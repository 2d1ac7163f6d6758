//! Offline work on a config: grasp programs played to arrays, the grasp library, and the
//! virtual-sphere fidelity report.

use crate::util::{json_to_py, rows_array};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use synhand_core::{Error, Pipeline};

/// Plays a grasp program (a TOML file as `synhand play` takes) offline through `config`'s
/// pipeline, as `synhand play` does: `close-until-contact` steps stop each finger on the
/// config's object, and grasps are judged (and squeezed where the object has a mass).
///
/// Returns a dict: `commands` `(N, n_actuators)`, `source_postures` `(N, n_source)`, `t` `(N,)`
/// seconds, `actuator_names`, `steps` (per program step: `label`, `end` (index of its last
/// sample), `target_error`), `clamped_steps`, and `contacts` (per close-until-contact step:
/// what touched, and the grasp's quality and squeeze).
#[pyfunction]
fn play<'py>(
    py: Python<'py>,
    program: PathBuf,
    config: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = crate::config::config_arg(config)?;
    let reg = crate::plugins::registry();
    let mut p = Pipeline::from_config(&cfg, &reg).map_err(crate::to_py)?;
    let (_, segs) = synhand_program::load_and_compile(&program, &cfg, &p, &reg)
        .map_err(|e| crate::ConfigError::new_err(e.to_string()))?;
    let grasping = synhand_program::Grasping::of(&cfg);
    let pb = py
        .detach(|| {
            synhand_program::play_with_grasp(&mut p, &segs, cfg.object.as_ref(), Some(&grasping))
        })
        .map_err(|e| crate::to_py(Error::Step(e)))?;
    let m = p.target_hand().n_actuators();
    let d = p.source_hand().n_actuators();
    let dt = p.dt();
    let out = PyDict::new(py);
    out.set_item("commands", rows_array(py, &pb.commands, m)?)?;
    out.set_item("source_postures", rows_array(py, &pb.source_postures, d)?)?;
    out.set_item(
        "t",
        PyArray1::from_vec(py, (0..pb.commands.len()).map(|i| i as f64 * dt).collect()),
    )?;
    out.set_item(
        "actuator_names",
        p.target_hand()
            .actuators()
            .iter()
            .map(|a| a.name.clone())
            .collect::<Vec<_>>(),
    )?;
    let steps: Vec<Bound<'py, PyDict>> = segs
        .iter()
        .zip(&pb.step_ends)
        .zip(&pb.target_errors)
        .map(|((s, &end), &err)| {
            let d = PyDict::new(py);
            d.set_item("step", s.step)?;
            d.set_item("label", &s.label)?;
            d.set_item("end", end)?;
            d.set_item("target_error", err)?;
            Ok(d)
        })
        .collect::<PyResult<_>>()?;
    out.set_item("steps", steps)?;
    out.set_item("clamped_steps", pb.clamped_steps)?;
    out.set_item(
        "contacts",
        json_to_py(py, &serde_json::to_value(&pb.contacts).unwrap_or_default())?,
    )?;
    Ok(out)
}

/// The grasps a program can name under `config`: `{name: inputs}` (the source's inputs for each
/// grasp of its library).
#[pyfunction]
fn grasps<'py>(py: Python<'py>, config: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let cfg = crate::config::config_arg(config)?;
    let reg = crate::plugins::registry();
    let p = Pipeline::from_config(&cfg, &reg).map_err(crate::to_py)?;
    let lib = synhand_program::GraspLibrary::for_pipeline(&p, &reg);
    let out = PyDict::new(py);
    for (name, u) in &lib.grasps {
        out.set_item(name, PyArray1::from_slice(py, u))?;
    }
    Ok(out)
}

/// How faithfully `config`'s mapping moves the target's virtual sphere as the source's moves
/// (HANDS.DVI §4.1), as `synhand fidelity --json` reports it: the first `synergies` synergies
/// alone, then one mixed trajectory, each `duration` seconds reaching `amplitude`.
#[pyfunction]
#[pyo3(signature = (config, synergies = 3, duration = 0.5, amplitude = 0.5))]
fn fidelity<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyAny>,
    synergies: usize,
    duration: f64,
    amplitude: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let cfg = crate::config::config_arg(config)?;
    let reg = crate::plugins::registry();
    let mut p = Pipeline::from_config(&cfg, &reg).map_err(crate::to_py)?;
    let opts = synhand_virtual_sphere::fidelity::FidelityOptions {
        synergies,
        duration_s: duration,
        amplitude,
    };
    let r = py
        .detach(|| synhand_virtual_sphere::fidelity::fidelity(&mut p, opts))
        .map_err(crate::to_py)?;
    json_to_py(py, &serde_json::to_value(&r).unwrap_or_default())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(pyo3::wrap_pyfunction!(play, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(grasps, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(fidelity, m)?)?;
    Ok(())
}
