//! The runtime from Python: a sender of inputs to a running node (`synhand run`) and a monitor
//! of a hand's services, over iceoryx2, so that a Python hand driver or monitor needs no Rust.

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::time::Duration;
use synhand_core::wire::{self, Mode};

fn node_err(e: synhand_runtime::RuntimeError) -> PyErr {
    crate::NodeError::new_err(e.to_string())
}

/// Publishes inputs to the node a config runs: it learns the node's input layout from the
/// service, so it needs only the config's `[runtime]` section. The node checks every input
/// again (length, NaN, range, layout) and counts what it refuses.
#[pyclass(name = "Sender", module = "synhand", unsendable)]
pub struct PySender {
    inner: synhand_runtime::send::Sender,
}

#[pymethods]
impl PySender {
    /// Connects to `config`'s node (a Config or a path), waiting up to `wait` seconds for its
    /// input service. Raises NodeError when none comes up.
    #[new]
    #[pyo3(signature = (config, wait = 10.0))]
    fn new(py: Python<'_>, config: &Bound<'_, PyAny>, wait: f64) -> PyResult<Self> {
        let c = crate::config::config_arg(config)?;
        let wait = Duration::try_from_secs_f64(wait.max(0.0)).unwrap_or(Duration::ZERO);
        let t0 = std::time::Instant::now();
        // Tried again and again with the GIL released between tries (a sender is bound to its
        // thread, so the wait cannot run outside the GIL as a whole), and Ctrl-C interrupts it.
        loop {
            match synhand_runtime::send::Sender::connect(&c, Duration::ZERO) {
                Ok(inner) => return Ok(Self { inner }),
                Err(e) if t0.elapsed() >= wait => {
                    // Each try waits 0 s; say how long all of them waited.
                    let m = e.to_string().replace(
                        "(waited 0.0 s)",
                        &format!("(waited {:.1} s)", t0.elapsed().as_secs_f64()),
                    );
                    return Err(crate::NodeError::new_err(m));
                }
                Err(_) => {
                    py.detach(|| std::thread::sleep(Duration::from_millis(50)));
                    py.check_signals()?;
                }
            }
        }
    }

    /// Publishes one input and wakes the node; returns its sequence number. With `check`
    /// (the default) a wrong length or a non-finite value raises StepError here; `check=False`
    /// sends it anyway, for testing the node's own defences.
    #[pyo3(signature = (u, check = true))]
    fn send(&mut self, u: &Bound<'_, PyAny>, check: bool) -> PyResult<u64> {
        let v = crate::util::vector(u, "input")?;
        if check {
            if v.len() != self.inner.len() {
                return Err(crate::StepError::new_err(format!(
                    "input has length {}, the node takes {} ({:?})",
                    v.len(),
                    self.inner.len(),
                    self.inner.names().unwrap_or_default()
                )));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(crate::StepError::new_err(format!(
                    "input {i} is not finite: {}",
                    v[i]
                )));
            }
        }
        self.inner.send(&v).map(|(seq, _)| seq).map_err(node_err)
    }

    /// The node's input names, where its schema gives them.
    #[getter]
    fn input_names(&self) -> Option<Vec<String>> {
        self.inner.names().map(<[String]>::to_vec)
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }
}

/// Subscribes to everything a node and its hand publish: commands, source postures, the hand's
/// joint states, the node's status.
#[pyclass(name = "Monitor", module = "synhand", unsendable)]
pub struct PyMonitor {
    inner: synhand_runtime::client::Monitor,
}

fn command_dict<'py>(py: Python<'py>, c: &wire::Command) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("seq", c.header.seq)?;
    d.set_item("stamp_ns", c.header.stamp_ns)?;
    d.set_item("input_seq", c.input_seq)?;
    d.set_item("input_stamp_ns", c.input_stamp_ns)?;
    d.set_item(
        "mode",
        Mode::from_code(c.mode)
            .map(|m| m.name())
            .unwrap_or("unknown"),
    )?;
    d.set_item(
        "values",
        PyArray1::from_vec(py, synhand_runtime::node::values(&c.values)),
    )?;
    Ok(d)
}

#[pymethods]
impl PyMonitor {
    /// A monitor of `config`'s hand (a Config or a path; its `[runtime]` section).
    #[new]
    fn new(config: &Bound<'_, PyAny>) -> PyResult<Self> {
        let c = crate::config::config_arg(config)?;
        let mut inner = synhand_runtime::client::Monitor::for_config(&c).map_err(node_err)?;
        let _ = inner.connect();
        Ok(Self { inner })
    }

    /// Connects to services that came up since, takes every message waiting, and returns the
    /// commands among them in order (dicts: `seq`, `stamp_ns`, `input_seq`, `input_stamp_ns`,
    /// `mode`, `values`).
    fn poll<'py>(&mut self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let _ = self.inner.connect();
        let mut got = Vec::new();
        self.inner.poll_with(|c| got.push(*c));
        got.iter().map(|c| command_dict(py, c)).collect()
    }

    /// Polls until a command with `input_seq >= seq` arrives (any command when `seq` is 0), or
    /// `timeout` seconds pass; returns it, or None.
    #[pyo3(signature = (timeout = 5.0, seq = 0))]
    fn wait_command<'py>(
        &mut self,
        py: Python<'py>,
        timeout: f64,
        seq: u64,
    ) -> PyResult<Option<Bound<'py, PyDict>>> {
        let t = Duration::try_from_secs_f64(timeout.max(0.0)).unwrap_or(Duration::ZERO);
        let t0 = std::time::Instant::now();
        loop {
            let _ = self.inner.connect();
            self.inner.poll();
            if let Some(c) = self.inner.command() {
                if seq == 0 || c.input_seq >= seq {
                    return command_dict(py, c).map(Some);
                }
            }
            if t0.elapsed() >= t {
                return Ok(None);
            }
            py.detach(|| std::thread::sleep(Duration::from_millis(2)));
            py.check_signals()?;
        }
    }

    /// The last command received (see `poll`), or None.
    #[getter]
    fn command<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner
            .command()
            .map(|c| command_dict(py, c))
            .transpose()
    }

    /// The last source-hand posture the node published, or None.
    #[getter]
    fn posture<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner
            .posture()
            .map(|p| PyArray1::from_vec(py, synhand_runtime::node::values(&p.values)))
    }

    /// The tracking error in the node's last status (a source that tracks its input, the EMG
    /// controller), or None.
    #[getter]
    fn tracking_error(&self) -> Option<f64> {
        self.inner
            .status()
            .map(|s| s.tracking_error)
            .filter(|e| e.is_finite())
    }

    /// The hand's last joint state: `position`, `velocity`, `joints`, `effort`, `contact` (a
    /// bit per reference point), `command_seq`, `command_stale`; or None.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner
            .state()
            .map(|s| {
                let d = PyDict::new(py);
                d.set_item(
                    "position",
                    PyArray1::from_vec(py, synhand_runtime::node::values(&s.position)),
                )?;
                d.set_item(
                    "velocity",
                    PyArray1::from_vec(py, synhand_runtime::node::values(&s.velocity)),
                )?;
                d.set_item(
                    "joints",
                    PyArray1::from_vec(py, synhand_runtime::node::values(&s.joints)),
                )?;
                d.set_item(
                    "effort",
                    PyArray1::from_vec(py, synhand_runtime::node::values(&s.effort)),
                )?;
                d.set_item("contact", s.contact)?;
                d.set_item("command_seq", s.command_seq)?;
                d.set_item("command_stale", s.command_stale == 1)?;
                Ok(d)
            })
            .transpose()
    }

    /// The node's last status (mode and counters, as `synhand status --json`), or None.
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.inner
            .status()
            .map(|s| crate::util::json_to_py(py, &synhand::runtime::status_json(s)))
            .transpose()
    }

    /// The hand id monitored.
    #[getter]
    fn hand_id(&self) -> String {
        self.inner.hand_id.clone()
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySender>()?;
    m.add_class::<PyMonitor>()?;
    Ok(())
}
