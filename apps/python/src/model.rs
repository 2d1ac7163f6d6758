//! Fitted synergy models from Python: PCA and GPLVM fitted on numpy arrays, saved and loaded.

use crate::hand::PyHand;
use crate::util::{array2, json_to_py, matrix, vector};
use crate::util::{Guard, Shared};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use synhand_core::{HandKinematics, PostureSet, SynergySource};

/// A synergy source on its own (not in a pipeline): encode and decode postures, its synergy
/// matrix, its fit report, and the model to save. Postures are in the hand's actuator order and
/// SI units (radians).
#[pyclass(name = "SynergyModel", module = "synhand")]
pub struct PySynergyModel {
    source: Shared<Box<dyn SynergySource>>,
    hand: Arc<dyn HandKinematics>,
}

fn syn_err(e: synhand_core::SynergyError) -> PyErr {
    crate::to_py(e.into())
}

impl PySynergyModel {
    fn lock(&self, py: Python<'_>) -> PyResult<Guard<'_, Box<dyn SynergySource>>> {
        self.source.lock(py)
    }

    /// The model as JSON, where the method has one.
    fn model(&self, py: Python<'_>) -> PyResult<Option<serde_json::Value>> {
        Ok(self.lock(py)?.model_json())
    }

    /// The model's field `key` as a vector, where it has one.
    fn model_vector<'py>(
        &self,
        py: Python<'py>,
        key: &str,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        Ok(self
            .model(py)?
            .and_then(|m| serde_json::from_value::<Vec<f64>>(m[key].clone()).ok())
            .map(|v| PyArray1::from_vec(py, v)))
    }

    fn posture(&self, q: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let py = q.py();
        let q = vector(q, "posture")?;
        let d = self.lock(py)?.posture_dim();
        if q.len() != d {
            return Err(PyValueError::new_err(format!(
                "posture has {} values, expected {d} (actuators of hand `{}`)",
                q.len(),
                self.hand.name()
            )));
        }
        Ok(q)
    }
}

/// A posture table from an `(N, len(names))` array in radians (or degrees with `degrees=True`:
/// angular actuators are converted, prismatic ones stay in metres).
fn posture_set(
    postures: &Bound<'_, PyAny>,
    names: Vec<String>,
    hand: &dyn HandKinematics,
    labels: Option<Vec<String>>,
    degrees: bool,
) -> PyResult<PostureSet> {
    let (n, c, data) = matrix(postures, "postures")?;
    if c != names.len() {
        return Err(PyValueError::new_err(format!(
            "postures have {c} columns but {} names were given",
            names.len()
        )));
    }
    let kinds: Vec<bool> = names
        .iter()
        .map(|nm| {
            hand.actuators()
                .iter()
                .find(|a| a.name == *nm)
                .map(|a| a.kind.is_angular())
                .unwrap_or(true)
        })
        .collect();
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..c)
                .map(|j| {
                    let v = data[i * c + j];
                    if degrees && kinds[j] {
                        v.to_radians()
                    } else {
                        v
                    }
                })
                .collect()
        })
        .collect();
    PostureSet::from_rows(Path::new("<numpy array>"), &names, &rows, labels, hand).map_err(syn_err)
}

#[pymethods]
impl PySynergyModel {
    /// The method (`pca`, `gplvm`).
    #[getter]
    fn method(&self, py: Python<'_>) -> PyResult<String> {
        Ok(self.lock(py)?.method().to_string())
    }

    /// The hand the synergies live on.
    #[getter]
    fn hand(&self) -> PyHand {
        PyHand {
            inner: self.hand.clone(),
        }
    }

    /// The input names (`z1`, `z2`, ...).
    #[getter]
    fn input_names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        Ok(self.lock(py)?.input_names().to_vec())
    }

    /// Number of synergies (latent dimension).
    #[getter]
    fn synergy_dim(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.lock(py)?.synergy_dim())
    }

    /// Number of posture values (the hand's actuators).
    #[getter]
    fn posture_dim(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.lock(py)?.posture_dim())
    }

    /// The posture for synergy coordinates `z`.
    fn decode<'py>(
        &self,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let z = vector(z, "z")?;
        let mut s = self.lock(py)?;
        let (nz, nq) = (s.synergy_dim(), s.posture_dim());
        if z.len() != s.input_dim() {
            return Err(PyValueError::new_err(format!(
                "z has {} values, expected {}",
                z.len(),
                s.input_dim()
            )));
        }
        let mut zz = vec![0.0; nz];
        let mut q = vec![0.0; nq];
        s.decode(&z, &mut zz, &mut q).map_err(syn_err)?;
        Ok(PyArray1::from_vec(py, q))
    }

    /// The synergy coordinates that best explain `posture`; with `within_limits`, those whose
    /// reconstruction stays inside the hand's limits (Xu et al., Eq. 19).
    #[pyo3(signature = (posture, within_limits = false))]
    fn encode<'py>(
        &self,
        py: Python<'py>,
        posture: &Bound<'py, PyAny>,
        within_limits: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.posture(posture)?;
        let s = self.lock(py)?;
        let mut z = vec![0.0; s.synergy_dim()];
        if within_limits {
            let l: Vec<[f64; 2]> = self.hand.actuators().iter().map(|a| a.limits).collect();
            s.encode_within_limits(&q, &l, &mut z).map_err(syn_err)?;
        } else {
            s.encode(&q, &mut z).map_err(syn_err)?;
        }
        Ok(PyArray1::from_vec(py, z))
    }

    /// The synergy matrix `S = dq/dz` at `z`, `(posture_dim, synergy_dim)`.
    fn synergy_matrix<'py>(
        &self,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let z = vector(z, "z")?;
        let s = self.lock(py)?;
        if z.len() != s.synergy_dim() {
            return Err(PyValueError::new_err(format!(
                "z has {} values, expected {}",
                z.len(),
                s.synergy_dim()
            )));
        }
        let mut m = faer::Mat::zeros(s.posture_dim(), s.synergy_dim());
        s.synergy_matrix(&z, m.as_mut()).map_err(syn_err)?;
        crate::util::mat_array(py, m.as_ref())
    }

    /// Reconstructs each posture (rows of `postures`, columns named by `names`, radians unless
    /// `degrees`) by encoding and decoding it: `{"errors_rad": [(label, err)], "xi_rad", "xi_deg",
    /// "within_limits"}`, where `xi = sum_i |j_i - j~_i| / N` (Xu et al., Eq. 18).
    #[pyo3(signature = (postures, names, within_limits = false, labels = None, degrees = false))]
    fn reconstruct<'py>(
        &self,
        py: Python<'py>,
        postures: &Bound<'py, PyAny>,
        names: Vec<String>,
        within_limits: bool,
        labels: Option<Vec<String>>,
        degrees: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let set = posture_set(postures, names, self.hand.as_ref(), labels, degrees)?;
        let l: Vec<[f64; 2]> = self.hand.actuators().iter().map(|a| a.limits).collect();
        let mut s = self.lock(py)?;
        let r = synhand_core::reconstruct(s.as_mut(), &set, within_limits.then_some(&l[..]))
            .map_err(syn_err)?;
        json_to_py(py, &serde_json::to_value(&r).unwrap_or_default())
    }

    /// The fit's figures (for PCA: singular values, variance ratios eta, xi, warnings).
    #[getter]
    fn fit_report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let r = self
            .lock(py)?
            .fit_report()
            .unwrap_or(serde_json::Value::Null);
        json_to_py(py, &r)
    }

    /// PCA: the cumulative variance ratio eta_k of the first k components, for every k
    /// (Xu et al., Eq. 4). None for other methods.
    #[getter]
    fn eta<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.model_vector(py, "variance_ratio")
    }

    /// PCA: all singular values of the centred posture matrix, largest first.
    #[getter]
    fn singular_values<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.model_vector(py, "singular_values")
    }

    /// Linear methods: the synergy basis, `(posture_dim, synergy_dim)` (orthonormal columns for
    /// PCA, each with its largest entry positive). None for non-linear methods.
    #[getter]
    fn basis<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let m = self.model(py)?;
        let Some(b) = m.and_then(|m| {
            serde_json::from_value::<Vec<Vec<f64>>>(m["synergies"]["basis"].clone()).ok()
        }) else {
            return Ok(None);
        };
        let (k, d) = (b.len(), b.first().map_or(0, Vec::len));
        let data: Vec<f64> = (0..d)
            .flat_map(|r| b.iter().map(move |col| col[r]))
            .collect();
        Ok(Some(array2(py, d, k, data)?))
    }

    /// The posture the synergies are centred on (PCA's mean or midpoint; the GPLVM's mean).
    #[getter]
    fn mean<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        let m = self.model(py)?;
        Ok(m.and_then(|m| {
            let v = if m["synergies"]["mean"].is_array() {
                m["synergies"]["mean"].clone()
            } else {
                m["mean"].clone()
            };
            serde_json::from_value::<Vec<f64>>(v).ok()
        })
        .map(|v| PyArray1::from_vec(py, v)))
    }

    /// xi over the postures it was fitted on, radians (Eq. 18), where the fit reports it.
    #[getter]
    fn xi(&self, py: Python<'_>) -> PyResult<Option<f64>> {
        Ok(self.model(py)?.and_then(|m| m["xi"].as_f64()))
    }

    /// The model as JSON-like Python objects (what `save` writes).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let m = self.model(py)?.ok_or_else(|| {
            crate::SynergyError::new_err("this method has no fitted model to save")
        })?;
        json_to_py(py, &m)
    }

    /// Saves the model as JSON (the format `synhand fit -o` writes and configs load with
    /// `model = "..."`), atomically: written to a temporary file and renamed.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let m = self.model(py)?.ok_or_else(|| {
            crate::SynergyError::new_err("this method has no fitted model to save")
        })?;
        synhand_core::output::write_model(&path, &m).map_err(crate::to_py)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let s = self.lock(py)?;
        Ok(format!(
            "SynergyModel({} on {:?}: {} synergies, {} actuators)",
            s.method(),
            self.hand.name(),
            s.synergy_dim(),
            s.posture_dim()
        ))
    }
}

fn hand_arg(hand: &Bound<'_, PyAny>) -> PyResult<Arc<dyn HandKinematics>> {
    if let Ok(h) = hand.cast::<PyHand>() {
        return Ok(h.get().inner.clone());
    }
    let p: PathBuf = hand.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err("hand: expected a synhand.Hand or a hand name")
    })?;
    crate::hand::hand(p).map(|h| h.inner)
}

fn centring(centre: &str) -> PyResult<synhand_pca::Centring> {
    serde_json::from_value(serde_json::Value::String(centre.to_string())).map_err(|_| {
        PyValueError::new_err(format!(
            "centre = {centre:?}: expected \"mean\" or \"midpoint\""
        ))
    })
}

/// Fits PCA postural synergies (Xu et al., Eq. 1-5) on `postures`, `(N, len(names))`, radians
/// (degrees with `degrees=True`), on `hand` (a Hand or a hand name). `names` are the columns'
/// actuator names and must name every actuator of the hand.
#[pyfunction]
#[pyo3(signature = (postures, names, hand, components = 2, centre = "mean", labels = None, degrees = false))]
fn fit_pca(
    postures: &Bound<'_, PyAny>,
    names: Vec<String>,
    hand: &Bound<'_, PyAny>,
    components: usize,
    centre: &str,
    labels: Option<Vec<String>>,
    degrees: bool,
) -> PyResult<PySynergyModel> {
    let hand = hand_arg(hand)?;
    let set = posture_set(postures, names, hand.as_ref(), labels, degrees)?;
    let model =
        synhand_pca::fit(&set, hand.as_ref(), centring(centre)?, components).map_err(syn_err)?;
    let src = synhand_pca::PcaSource::new(model).map_err(syn_err)?;
    Ok(PySynergyModel {
        source: Shared::new(Box::new(src)),
        hand,
    })
}

/// Fits a GPLVM (back-constrained; Xu et al., Eq. 6-12, 20) on `postures` as for `fit_pca`.
/// The GIL is released while it fits.
#[pyfunction]
#[pyo3(signature = (postures, names, hand, latent_dim = 2, iterations = 500, gamma_bc = 0.001, interpolants = 0, centre = "mean", labels = None, degrees = false))]
#[allow(clippy::too_many_arguments)]
fn fit_gplvm(
    py: Python<'_>,
    postures: &Bound<'_, PyAny>,
    names: Vec<String>,
    hand: &Bound<'_, PyAny>,
    latent_dim: usize,
    iterations: u64,
    gamma_bc: f64,
    interpolants: usize,
    centre: &str,
    labels: Option<Vec<String>>,
    degrees: bool,
) -> PyResult<PySynergyModel> {
    let hand = hand_arg(hand)?;
    let set = posture_set(postures, names, hand.as_ref(), labels, degrees)?;
    let opts = synhand_gplvm::FitOptions {
        latent_dim,
        iterations,
        gamma_bc,
        interpolants,
        centre: centring(centre)?,
    };
    let h = hand.clone();
    let model = py
        .detach(move || synhand_gplvm::fit(&set, h.as_ref(), opts, None))
        .map_err(syn_err)?;
    let src = synhand_gplvm::GplvmSource::new(model, hand.as_ref()).map_err(syn_err)?;
    Ok(PySynergyModel {
        source: Shared::new(Box::new(src)),
        hand,
    })
}

/// Loads a model saved by `SynergyModel.save` or `synhand fit -o` (pca, gplvm), on the hand
/// it names.
#[pyfunction]
fn load_model(path: PathBuf) -> PyResult<PySynergyModel> {
    let reg = crate::plugins::registry();
    let (hand, src) =
        synhand::cmd::synergies::load_model_file(&path, &reg).map_err(crate::to_py)?;
    Ok(PySynergyModel {
        source: Shared::new(src),
        hand,
    })
}

/// The synergy source a config builds (its source hand and `[synergy]` section), on its own.
#[pyfunction]
fn synergy_source(config: &Bound<'_, PyAny>) -> PyResult<PySynergyModel> {
    let c = crate::config::config_arg(config)?;
    let reg = crate::plugins::registry();
    let hand = reg.build_hand(&c.source).map_err(crate::to_py)?;
    let src = reg.build_synergy(&c.synergy, &hand).map_err(crate::to_py)?;
    Ok(PySynergyModel {
        source: Shared::new(src),
        hand,
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySynergyModel>()?;
    m.add_function(pyo3::wrap_pyfunction!(fit_pca, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(fit_gplvm, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(load_model, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(synergy_source, m)?)?;
    Ok(())
}
