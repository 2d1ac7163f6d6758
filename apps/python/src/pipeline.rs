//! `synhand.Pipeline`: the config's pipeline, stepped from Python.

use crate::hand::PyHand;
use crate::util::{array2, fill, Guard, Shared};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use synhand_core::{Pipeline, StepError};

/// The pipeline a config composes: input -> synergy source -> source-hand posture -> mapping
/// -> target-hand command, clamped to the target's limits.
///
/// `step(u)` runs one control step; `run(U)` runs many with the GIL released. A refused input
/// (wrong length, NaN, out of range) raises StepError and leaves the pipeline as it was.
#[pyclass(name = "Pipeline", module = "synhand")]
pub struct PyPipeline {
    inner: Shared<Pipeline>,
    input_buf: Vec<f64>,
    /// Actuators clamped in the last step.
    clamped: usize,
    rate_limited: usize,
}

fn step_err(e: StepError) -> PyErr {
    crate::StepError::new_err(e.to_string())
}

impl PyPipeline {
    fn lock(&self, py: Python<'_>) -> PyResult<Guard<'_, Pipeline>> {
        self.inner.lock(py)
    }
}

#[pymethods]
impl PyPipeline {
    /// Builds the pipeline of `config` (a `synhand.Config` or a path), with every built-in
    /// plugin and those registered from Python.
    #[new]
    fn new(config: &Bound<'_, PyAny>) -> PyResult<Self> {
        let c = crate::config::config_arg(config)?;
        let reg = crate::plugins::registry();
        let p = Pipeline::from_config(&c, &reg).map_err(crate::to_py)?;
        let n = p.source().input_dim();
        Ok(Self {
            inner: Shared::new(p),
            input_buf: vec![0.0; n],
            clamped: 0,
            rate_limited: 0,
        })
    }

    /// One control step: the target command for input `u` (length `len(input_names)`), as a new
    /// array, or written into `out` (a float64 array of length `len(actuator_names)`).
    #[pyo3(signature = (u, out = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
        out: Option<Bound<'py, PyArray1<f64>>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut buf = std::mem::take(&mut self.input_buf);
        let r = fill(u, &mut buf, "input")
            .map_err(|e| crate::StepError::new_err(e.value(py).to_string()));
        let r = r.and_then(|()| {
            let mut p = self.inner.lock(py)?;
            let m = p.target_hand().n_actuators();
            let arr = match out {
                Some(o) => {
                    if o.len() != m {
                        return Err(PyValueError::new_err(format!(
                            "out has length {}, expected {m} (target actuators)",
                            o.len()
                        )));
                    }
                    o
                }
                None => PyArray1::zeros(py, m, false),
            };
            let mut rw = arr.try_readwrite()?;
            let cmd = rw.as_slice_mut()?;
            let rep = p.step(&buf, cmd).map_err(step_err)?;
            drop(rw);
            Ok((arr, rep))
        });
        self.input_buf = buf;
        let (arr, rep) = r?;
        self.clamped = rep.clamped;
        self.rate_limited = rep.rate_limited;
        Ok(arr)
    }

    /// Runs one step per row of `inputs` (`(N, len(input_names))`) and returns the commands
    /// `(N, len(actuator_names))`. The GIL is released while it runs (Python-defined plugins
    /// take it back for their own calls). A refused row raises StepError naming the row; the
    /// rows before it have been stepped.
    fn run<'py>(
        &self,
        py: Python<'py>,
        inputs: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = inputs.as_array();
        let (n, k) = a.dim();
        let owned: Vec<f64>;
        let data: &[f64] = match a.as_slice() {
            Some(s) => s,
            None => {
                owned = a.iter().copied().collect();
                &owned
            }
        };
        let mut p = self.lock(py)?;
        let ni = p.source().input_dim();
        if k != ni {
            return Err(crate::StepError::new_err(format!(
                "inputs have {k} columns, expected {ni} ({:?})",
                p.source().input_names()
            )));
        }
        let m = p.target_hand().n_actuators();
        let mut out = vec![0.0; n * m];
        let pipe: &mut Pipeline = &mut p;
        let r = py.detach(|| {
            for (i, (u, c)) in data
                .chunks_exact(k.max(1))
                .zip(out.chunks_exact_mut(m))
                .enumerate()
            {
                pipe.step(&u[..k], c).map_err(|e| (i, e))?;
            }
            Ok::<(), (usize, StepError)>(())
        });
        drop(p);
        r.map_err(|(i, e)| crate::StepError::new_err(format!("row {i}: {e}")))?;
        array2(py, n, m, out)
    }

    /// Back to the state before the first step (stateful sources and mappings included).
    fn reset(&self, py: Python<'_>) -> PyResult<()> {
        self.lock(py)?.reset();
        Ok(())
    }

    /// The source's input names (synergy coordinates `z1`, ..., grasp parameters, ...).
    #[getter]
    fn input_names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        Ok(self.lock(py)?.source().input_names().to_vec())
    }

    /// The range each input must lie in, `(n_inputs, 2)` (infinite where unbounded).
    #[getter]
    fn input_ranges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.lock(py)?;
        let s = p.source();
        let v: Vec<f64> = (0..s.input_dim())
            .flat_map(|i| {
                let (lo, hi) = s.input_range(i);
                [lo, hi]
            })
            .collect();
        array2(py, s.input_dim(), 2, v)
    }

    /// What the input is: `synergy-coordinates`, `grasp-parameters`, `object-features`,
    /// `emg-sample`, `keypoints` or `glove-sample`.
    #[getter]
    fn input_kind(&self, py: Python<'_>) -> PyResult<String> {
        Ok(serde_json::to_value(self.lock(py)?.source().input_kind())
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default())
    }

    /// The synergy method's name.
    #[getter]
    fn method(&self, py: Python<'_>) -> PyResult<String> {
        Ok(self.lock(py)?.source().method().to_string())
    }

    /// The mapping's name.
    #[getter]
    fn mapping(&self, py: Python<'_>) -> PyResult<String> {
        Ok(self.lock(py)?.mapping().method().to_string())
    }

    /// The target hand's actuator names: one per command value.
    #[getter]
    fn actuator_names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        let p = self.lock(py)?;
        Ok(p.target_hand()
            .actuators()
            .iter()
            .map(|a| a.name.clone())
            .collect())
    }

    /// The target hand's joint names (URDF names; coupled joints follow their actuators).
    #[getter]
    fn joint_names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        let p = self.lock(py)?;
        Ok(p.target_hand()
            .joints()
            .iter()
            .map(|j| j.name.clone())
            .collect())
    }

    /// The target's actuator limits, `(n_actuators, 2)`; every command lies within them.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.lock(py)?;
        let a = p.target_hand().actuators();
        array2(py, a.len(), 2, a.iter().flat_map(|a| a.limits).collect())
    }

    /// The hand the synergies live on.
    #[getter]
    fn source_hand(&self, py: Python<'_>) -> PyResult<PyHand> {
        Ok(PyHand {
            inner: self.lock(py)?.source_hand().clone(),
        })
    }

    /// The hand the commands are for.
    #[getter]
    fn target_hand(&self, py: Python<'_>) -> PyResult<PyHand> {
        Ok(PyHand {
            inner: self.lock(py)?.target_hand().clone(),
        })
    }

    /// The source-hand posture of the last step (source actuators, radians).
    #[getter]
    fn source_posture<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(py, self.lock(py)?.source_posture()))
    }

    /// The synergy coordinates of the last step.
    #[getter]
    fn synergy_coordinates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(
            py,
            self.lock(py)?.synergy_coordinates(),
        ))
    }

    /// Step length in seconds (`1 / [pipeline] rate_hz`).
    #[getter]
    fn dt(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.lock(py)?.dt())
    }

    /// How many actuators the last step clamped into their limits.
    #[getter]
    fn clamped(&self) -> usize {
        self.clamped
    }

    /// How many actuators the last step's speed limit held back.
    #[getter]
    fn rate_limited(&self) -> usize {
        self.rate_limited
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let p = self.lock(py)?;
        Ok(format!(
            "Pipeline({} --{}--> {} --> {}: {} inputs, {} actuators)",
            p.source_hand().name(),
            p.source().method(),
            p.mapping().method(),
            p.target_hand().name(),
            p.source().input_dim(),
            p.target_hand().n_actuators()
        ))
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPipeline>()
}
