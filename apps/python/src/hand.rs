//! `synhand.Hand`: a hand model's joints, actuators, couplings, reference points and kinematics.

use crate::util::{array2, mat_array, vector};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;
use synhand_core::HandKinematics;

/// A hand model. Postures and commands are in actuator space (one value per independent
/// coordinate, radians; metres for prismatic actuators); coupled joints follow their actuator
/// (`q_joint = multiplier * q_a + offset`).
#[pyclass(name = "Hand", module = "synhand", frozen)]
#[derive(Clone)]
pub struct PyHand {
    pub inner: Arc<dyn HandKinematics>,
}

impl PyHand {
    fn posture(&self, q: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let q = vector(q, "posture")?;
        if q.len() != self.inner.n_actuators() {
            return Err(PyValueError::new_err(format!(
                "posture has {} values, but hand `{}` has {} actuators {:?}",
                q.len(),
                self.inner.name(),
                self.inner.n_actuators(),
                self.actuator_names()
            )));
        }
        Ok(q)
    }
}

/// Two matrices (a pose and a Jacobian).
type Pair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

fn hand_err(e: synhand_core::HandError) -> PyErr {
    crate::to_py(e.into())
}

#[pymethods]
impl PyHand {
    /// The hand's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// The movable joints' names, in the model's order (the URDF names).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joints().iter().map(|j| j.name.clone()).collect()
    }

    /// The actuators' names (each the name of the joint that owns it).
    #[getter]
    fn actuator_names(&self) -> Vec<String> {
        self.inner
            .actuators()
            .iter()
            .map(|a| a.name.clone())
            .collect()
    }

    /// Number of actuators.
    #[getter]
    fn n_actuators(&self) -> usize {
        self.inner.n_actuators()
    }

    /// Actuator limits, `(n_actuators, 2)`: lower and upper, radians (metres for prismatic),
    /// the range in which every joint an actuator drives stays within its own limits.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = self.inner.actuators();
        array2(py, a.len(), 2, a.iter().flat_map(|a| a.limits).collect())
    }

    /// Joint limits, `(n_joints, 2)`, radians (metres for prismatic joints).
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let j = self.inner.joints();
        array2(py, j.len(), 2, j.iter().flat_map(|j| j.limits).collect())
    }

    /// Per joint: `{"joint", "kind", "actuator", "multiplier", "offset", "mimic"}`, where
    /// `q_joint = multiplier * q_a[actuator] + offset` and `actuator` is the actuator's name.
    #[getter]
    fn couplings<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let acts = self.inner.actuators();
        self.inner
            .joints()
            .iter()
            .map(|j| {
                let d = PyDict::new(py);
                d.set_item("joint", &j.name)?;
                d.set_item("kind", format!("{:?}", j.kind).to_lowercase())?;
                d.set_item("actuator", &acts[j.coupling.actuator].name)?;
                d.set_item("multiplier", j.coupling.multiplier)?;
                d.set_item("offset", j.coupling.offset)?;
                d.set_item("mimic", j.mimic)?;
                Ok(d)
            })
            .collect()
    }

    /// The reference points' names (fingertips by default).
    #[getter]
    fn reference_point_names(&self) -> Vec<String> {
        self.inner
            .reference_points()
            .iter()
            .map(|r| r.name.clone())
            .collect()
    }

    /// Per reference point: `{"name", "link", "offset"}` (offset in the link frame, metres).
    #[getter]
    fn reference_points<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner
            .reference_points()
            .iter()
            .map(|r| {
                let d = PyDict::new(py);
                d.set_item("name", &r.name)?;
                d.set_item("link", &r.link)?;
                d.set_item("offset", r.offset.to_vec())?;
                Ok(d)
            })
            .collect()
    }

    /// The names of the hand's links (empty for hands known only by reference points).
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.inner.link_names()
    }

    /// Joint values from actuator values `q` (couplings applied), in the joints' order.
    fn joint_positions<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.posture(q)?;
        let mut out = vec![0.0; self.inner.joints().len()];
        self.inner.joint_positions(&q, &mut out).map_err(hand_err)?;
        Ok(PyArray1::from_vec(py, out))
    }

    /// Forward kinematics of the reference points at actuator values `q`: `(n_points, 3)`,
    /// metres, in the hand's base frame.
    fn reference_positions<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.posture(q)?;
        let n = self.inner.reference_points().len();
        let mut p = vec![nalgebra::Point3::origin(); n];
        self.inner
            .reference_positions(&q, &mut p)
            .map_err(hand_err)?;
        array2(py, n, 3, p.iter().flat_map(|p| [p.x, p.y, p.z]).collect())
    }

    /// The reference points' Jacobian in actuator space, `(3 n_points, n_actuators)`: rows
    /// `3i..3i+3` are point `i`'s x, y, z velocity per unit actuator velocity.
    fn reference_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.posture(q)?;
        let n = self.inner.reference_points().len();
        let mut j = faer::Mat::zeros(3 * n, q.len());
        self.inner
            .reference_jacobian(&q, j.as_mut())
            .map_err(hand_err)?;
        mat_array(py, j.as_ref())
    }

    /// The pose of link `link` at actuator values `q` as a 4x4 homogeneous transform (base frame,
    /// metres), and its spatial Jacobian `(6, n_actuators)`: rows 0-2 the link origin's velocity,
    /// rows 3-5 the link's angular velocity, both in the base frame.
    fn link_kinematics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        link: &str,
    ) -> PyResult<Pair<'py>> {
        let q = self.posture(q)?;
        let mut j = faer::Mat::zeros(6, q.len());
        let pose = self
            .inner
            .link_kinematics(&q, link, j.as_mut())
            .map_err(hand_err)?;
        let h = pose.to_homogeneous();
        let t: Vec<f64> = (0..4)
            .flat_map(|r| (0..4).map(move |c| h[(r, c)]))
            .collect();
        Ok((array2(py, 4, 4, t)?, mat_array(py, j.as_ref())?))
    }

    /// `q` clamped into the actuator limits, and how many values were clamped.
    fn clamp<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, usize)> {
        let mut q = self.posture(q)?;
        if q.iter().any(|v| v.is_nan()) {
            return Err(PyValueError::new_err("posture holds NaN"));
        }
        let n = synhand_core::hand::clamp_to_limits(self.inner.actuators(), &mut q);
        Ok((PyArray1::from_vec(py, q), n))
    }

    fn __repr__(&self) -> String {
        format!(
            "Hand({:?}: {} joints, {} actuators, {} reference points)",
            self.inner.name(),
            self.inner.joints().len(),
            self.inner.n_actuators(),
            self.inner.reference_points().len()
        )
    }
}

/// A hand by registered name (`"allegro"`, `"paradigmatic"`, ...), a `.urdf` path, or a config
/// (`.toml`; its target hand). Python-registered plugins are not needed for hands.
#[pyfunction]
pub fn hand(what: std::path::PathBuf) -> PyResult<PyHand> {
    let reg = crate::plugins::registry();
    let s = what.to_string_lossy();
    synhand::show::resolve_hand(&s, &reg)
        .map(|inner| PyHand { inner })
        .map_err(crate::to_py)
}

/// The registered hands, synergy methods and mappings (built-in and Python), with their
/// one-line descriptions: `{"hands": {...}, "synergy_methods": {...}, "mappings": {...}}`.
#[pyfunction]
pub fn plugins<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let reg = crate::plugins::registry();
    let d = PyDict::new(py);
    let one = |it: Vec<(&String, &str)>| -> PyResult<Bound<'py, PyDict>> {
        let x = PyDict::new(py);
        for (n, desc) in it {
            x.set_item(n, desc)?;
        }
        Ok(x)
    };
    d.set_item("hands", one(reg.hands().collect())?)?;
    d.set_item("synergy_methods", one(reg.synergies().collect())?)?;
    d.set_item("mappings", one(reg.mappings().collect())?)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyHand>()?;
    m.add_function(pyo3::wrap_pyfunction!(hand, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(plugins, m)?)?;
    Ok(())
}
