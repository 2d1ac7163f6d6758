//! Synergy sources and mapping strategies written in Python.
//!
//! `synhand.register_synergy(name, cls)` and `synhand.register_mapping(name, cls)` put a Python
//! class into every registry this module builds ([`registry`]), so `[synergy] method = "name"`
//! in a TOML config builds it like a built-in: the factory calls `cls(params, hand)` (or
//! `cls(params, source_hand, target_hand)` for a mapping) with the section's other keys as a
//! dict. The adapters below call its methods with the GIL taken; a Python exception or a wrong
//! answer becomes the step's error, never a command. Unlike the built-ins they allocate (numpy
//! arrays per call): the cost per step is measured by `apps/python/bench.py`.

use crate::hand::PyHand;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use synhand_core::error::{Error, MappingError, SynergyError};
use synhand_core::registry::{MappingContext, SynergyContext};
use synhand_core::wire;
use synhand_core::{InputKind, MappingStrategy, Registry, SourceMotion, SynergySource};

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Synergy,
    Mapping,
}

struct PyPlugin {
    kind: Kind,
    name: String,
    description: String,
    class: Arc<Py<PyAny>>,
}

static PLUGINS: Mutex<Vec<PyPlugin>> = Mutex::new(Vec::new());

/// Every built-in plugin and the Python-registered ones.
pub fn registry() -> Registry {
    let mut r = synhand::registry();
    let plugins = PLUGINS.lock().unwrap_or_else(|p| p.into_inner());
    for p in plugins.iter() {
        let class = p.class.clone();
        let name = p.name.clone();
        match p.kind {
            Kind::Synergy => {
                r.register_synergy(
                    &p.name,
                    &p.description,
                    Box::new(move |ctx: &SynergyContext<'_>| build_source(&name, &class, ctx)),
                );
            }
            Kind::Mapping => {
                r.register_mapping(
                    &p.name,
                    &p.description,
                    Box::new(move |ctx: &MappingContext<'_>| build_mapping(&name, &class, ctx)),
                );
            }
        }
    }
    r
}

fn register_class(
    kind: Kind,
    name: &str,
    class: Bound<'_, PyAny>,
    description: Option<String>,
) -> PyResult<()> {
    let builtin = synhand::registry();
    let taken = match kind {
        Kind::Synergy => builtin.synergies().any(|(n, _)| n == name),
        Kind::Mapping => builtin.mappings().any(|(n, _)| n == name),
    };
    if taken {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "`{name}` is a built-in {}; choose another name",
            if kind == Kind::Synergy {
                "synergy method"
            } else {
                "mapping"
            }
        )));
    }
    if !class.is_callable() {
        return Err(pyo3::exceptions::PyTypeError::new_err(
            "expected a class (or a callable that builds the plugin)",
        ));
    }
    let description = description.unwrap_or_else(|| {
        class
            .getattr("__doc__")
            .ok()
            .and_then(|d| d.extract::<String>().ok())
            .and_then(|d| {
                d.lines()
                    .map(str::trim)
                    .find(|l| !l.is_empty())
                    .map(str::to_string)
            })
            .unwrap_or_else(|| "defined in Python".to_string())
    });
    let mut plugins = PLUGINS.lock().unwrap_or_else(|p| p.into_inner());
    // Registering a name again replaces it (a notebook cell run twice).
    plugins.retain(|p| !(p.kind == kind && p.name == name));
    plugins.push(PyPlugin {
        kind,
        name: name.to_string(),
        description,
        class: Arc::new(class.unbind()),
    });
    Ok(())
}

/// Registers `cls` as the synergy method `name`: `[synergy] method = "name"` in a config then
/// builds `cls(params, hand)`.
#[pyfunction]
#[pyo3(signature = (name, cls, description = None))]
fn register_synergy(
    name: &str,
    cls: Bound<'_, PyAny>,
    description: Option<String>,
) -> PyResult<()> {
    register_class(Kind::Synergy, name, cls, description)
}

/// Registers `cls` as the mapping `name`: `[mapping] method = "name"` in a config then builds
/// `cls(params, source_hand, target_hand)`.
#[pyfunction]
#[pyo3(signature = (name, cls, description = None))]
fn register_mapping(
    name: &str,
    cls: Bound<'_, PyAny>,
    description: Option<String>,
) -> PyResult<()> {
    register_class(Kind::Mapping, name, cls, description)
}

/// Removes a Python-registered plugin (both kinds of that name); says whether one was there.
#[pyfunction]
fn unregister(name: &str) -> bool {
    let mut plugins = PLUGINS.lock().unwrap_or_else(|p| p.into_inner());
    let n = plugins.len();
    plugins.retain(|p| p.name != name);
    plugins.len() != n
}

/// The section's parameters (every key but the plugin's name) as a Python dict.
fn params<'py>(
    py: Python<'py>,
    section: &synhand_core::Section,
) -> Result<Bound<'py, PyAny>, Error> {
    let p: BTreeMap<String, serde_json::Value> = section.params()?;
    crate::util::json_to_py(py, &serde_json::to_value(p).unwrap_or_default())
        .map_err(|e| section.error("", e.to_string()).into())
}

/// A Python exception as text: `Type: message`.
fn describe(py: Python<'_>, e: &PyErr) -> String {
    let t = e
        .get_type(py)
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "Exception".into());
    format!("{t}: {}", e.value(py))
}

fn attr<'py, T: for<'a> FromPyObject<'a, 'py>>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> Result<Option<T>, String> {
    match obj.getattr(name) {
        Ok(v) if v.is_none() => Ok(None),
        Ok(v) => v
            .extract::<T>()
            .map(Some)
            .map_err(|e| format!("attribute `{name}`: {}", describe(obj.py(), &e.into()))),
        Err(_) => Ok(None),
    }
}

fn build_source(
    name: &str,
    class: &Py<PyAny>,
    ctx: &SynergyContext<'_>,
) -> Result<Box<dyn SynergySource>, Error> {
    Python::attach(|py| {
        let sec_err = |m: String| -> Error { ctx.section.name_error(m).into() };
        let params = params(py, ctx.section)?;
        let hand = Py::new(
            py,
            PyHand {
                inner: ctx.hand.clone(),
            },
        )
        .map_err(|e| sec_err(describe(py, &e)))?;
        let obj = class.bind(py).call1((params, hand)).map_err(|e| {
            sec_err(format!(
                "`{name}` (Python) failed to build: {}",
                describe(py, &e)
            ))
        })?;
        let names: Vec<String> = attr(&obj, "input_names")
            .map_err(&sec_err)?
            .ok_or_else(|| {
                sec_err(format!(
                    "`{name}` (Python) has no `input_names`: a list of its inputs' names"
                ))
            })?;
        let nz: usize = attr(&obj, "synergy_dim")
            .map_err(&sec_err)?
            .unwrap_or(names.len());
        let nq = ctx.hand.n_actuators();
        if let Some(d) = attr::<usize>(&obj, "posture_dim").map_err(&sec_err)? {
            if d != nq {
                return Err(sec_err(format!(
                    "`{name}` (Python) says posture_dim = {d}, but hand `{}` has {nq} actuators",
                    ctx.hand.name()
                )));
            }
        }
        let kind: Option<String> = attr(&obj, "input_kind").map_err(&sec_err)?;
        let input_kind = match kind.as_deref() {
            None => InputKind::SynergyCoordinates,
            Some(k) => wire::input_kind_from_name(k).ok_or_else(|| {
                sec_err(format!(
                    "`{name}` (Python): input_kind `{k}` is none of {}",
                    wire::input_kind_names()
                ))
            })?,
        };
        if input_kind == InputKind::SynergyCoordinates && nz != names.len() {
            return Err(sec_err(format!(
                "`{name}` (Python): its input is its synergy coordinates, so synergy_dim ({nz}) must equal len(input_names) ({})",
                names.len()
            )));
        }
        let ranges: Vec<(f64, f64)> =
            match attr::<Vec<(f64, f64)>>(&obj, "input_ranges").map_err(&sec_err)? {
                Some(r) if r.len() != names.len() => {
                    return Err(sec_err(format!(
                        "`{name}` (Python): {} input_ranges for {} inputs",
                        r.len(),
                        names.len()
                    )))
                }
                Some(r) => r,
                None => vec![(f64::NEG_INFINITY, f64::INFINITY); names.len()],
            };
        let constant = attr::<bool>(&obj, "synergy_matrix_is_constant")
            .map_err(&sec_err)?
            .unwrap_or(false);
        Ok(Box::new(PySource {
            method: name.to_string(),
            obj: obj.unbind(),
            names,
            ranges,
            input_kind,
            nz,
            nq,
            constant,
        }) as Box<dyn SynergySource>)
    })
}

/// A synergy source whose methods are a Python object's.
struct PySource {
    method: String,
    obj: Py<PyAny>,
    names: Vec<String>,
    ranges: Vec<(f64, f64)>,
    input_kind: InputKind,
    nz: usize,
    nq: usize,
    constant: bool,
}

impl PySource {
    fn err(&self, message: String) -> SynergyError {
        SynergyError::Plugin {
            source_name: self.method.clone(),
            message,
        }
    }
}

/// Copies a Python vector result into `out`, refusing a wrong length ([`crate::util::fill`]).
fn copy_out(r: &Bound<'_, PyAny>, out: &mut [f64], what: &str) -> Result<(), String> {
    crate::util::fill(r, out, what).map_err(|e| e.value(r.py()).to_string())
}

impl SynergySource for PySource {
    fn method(&self) -> &str {
        &self.method
    }
    fn input_kind(&self) -> InputKind {
        self.input_kind
    }
    fn input_names(&self) -> &[String] {
        &self.names
    }
    fn input_range(&self, index: usize) -> (f64, f64) {
        self.ranges[index]
    }
    fn synergy_dim(&self) -> usize {
        self.nz
    }
    fn posture_dim(&self) -> usize {
        self.nq
    }
    fn synergy_matrix_is_constant(&self) -> bool {
        self.constant
    }

    /// `decode(u)` returns the posture, or `(z, posture)` when the synergy coordinates are not
    /// the input.
    fn decode(
        &mut self,
        input: &[f64],
        z: &mut [f64],
        posture: &mut [f64],
    ) -> Result<(), SynergyError> {
        Python::attach(|py| {
            let u = PyArray1::from_slice(py, input);
            let r = self
                .obj
                .bind(py)
                .call_method1("decode", (u,))
                .map_err(|e| self.err(format!("decode: {}", describe(py, &e))))?;
            match r.cast::<PyTuple>() {
                Ok(t) if t.len() == 2 => {
                    let zz = t.get_item(0).map_err(|e| self.err(describe(py, &e)))?;
                    let q = t.get_item(1).map_err(|e| self.err(describe(py, &e)))?;
                    copy_out(&zz, z, "decode's z").map_err(|m| self.err(m))?;
                    copy_out(&q, posture, "decode's posture").map_err(|m| self.err(m))
                }
                _ => {
                    if self.input_kind != InputKind::SynergyCoordinates {
                        return Err(self.err(
                            "decode must return (z, posture): its input is not its synergy coordinates".into(),
                        ));
                    }
                    z.copy_from_slice(input);
                    copy_out(&r, posture, "decode's posture").map_err(|m| self.err(m))
                }
            }
        })
    }

    fn encode(&self, posture: &[f64], z: &mut [f64]) -> Result<(), SynergyError> {
        Python::attach(|py| {
            let obj = self.obj.bind(py);
            if !obj.hasattr("encode").unwrap_or(false) {
                return Err(SynergyError::NotInvertible(self.method.clone()));
            }
            let q = PyArray1::from_slice(py, posture);
            let r = obj.call_method1("encode", (q,)).map_err(|e| {
                if e.is_instance_of::<pyo3::exceptions::PyNotImplementedError>(py) {
                    SynergyError::NotInvertible(self.method.clone())
                } else {
                    self.err(format!("encode: {}", describe(py, &e)))
                }
            })?;
            copy_out(&r, z, "encode's z").map_err(|m| self.err(m))
        })
    }

    fn synergy_matrix(&self, z: &[f64], mut s: faer::MatMut<'_, f64>) -> Result<(), SynergyError> {
        Python::attach(|py| {
            let zz = PyArray1::from_slice(py, z);
            let r = self
                .obj
                .bind(py)
                .call_method1("synergy_matrix", (zz,))
                .map_err(|e| self.err(format!("synergy_matrix: {}", describe(py, &e))))?;
            let (nr, nc, data) = crate::util::matrix(&r, "synergy_matrix")
                .map_err(|e| self.err(describe(py, &e)))?;
            if (nr, nc) != (self.nq, self.nz) {
                return Err(self.err(format!(
                    "synergy_matrix has shape ({nr}, {nc}), expected ({}, {}) (posture_dim, synergy_dim)",
                    self.nq, self.nz
                )));
            }
            for i in 0..nr {
                for j in 0..nc {
                    s[(i, j)] = data[i * nc + j];
                }
            }
            Ok(())
        })
    }

    fn reset(&mut self) {
        Python::attach(|py| {
            let obj = self.obj.bind(py);
            if obj.hasattr("reset").unwrap_or(false) {
                // `reset` has no way to fail in the trait; a failing Python reset shows at once.
                if let Err(e) = obj.call_method0("reset") {
                    e.print(py);
                }
            }
        })
    }
}

fn build_mapping(
    name: &str,
    class: &Py<PyAny>,
    ctx: &MappingContext<'_>,
) -> Result<Box<dyn MappingStrategy>, Error> {
    Python::attach(|py| {
        let sec_err = |m: String| -> Error { ctx.section.name_error(m).into() };
        let params = params(py, ctx.section)?;
        let sh = Py::new(
            py,
            PyHand {
                inner: ctx.source_hand.clone(),
            },
        )
        .map_err(|e| sec_err(describe(py, &e)))?;
        let th = Py::new(
            py,
            PyHand {
                inner: ctx.target_hand.clone(),
            },
        )
        .map_err(|e| sec_err(describe(py, &e)))?;
        let obj = class.bind(py).call1((params, sh, th)).map_err(|e| {
            sec_err(format!(
                "`{name}` (Python) failed to build: {}",
                describe(py, &e)
            ))
        })?;
        let needs_s = attr::<bool>(&obj, "needs_synergy_matrix")
            .map_err(&sec_err)?
            .unwrap_or(false);
        let motion = Py::new(py, PyMotion::default()).map_err(|e| sec_err(describe(py, &e)))?;
        Ok(Box::new(PyMapping {
            method: name.to_string(),
            obj: obj.unbind(),
            needs_s,
            motion,
        }) as Box<dyn MappingStrategy>)
    })
}

/// What a Python mapping sees of the source hand at one step (`map(motion)`).
#[pyclass(name = "Motion", module = "synhand", get_all)]
#[derive(Default)]
pub struct PyMotion {
    /// Source-hand posture (actuators, radians).
    posture: Option<Py<PyAny>>,
    /// Its velocity by finite difference over the step (zero at the first step).
    velocity: Option<Py<PyAny>>,
    /// Synergy coordinates.
    z: Option<Py<PyAny>>,
    /// Their velocity.
    z_velocity: Option<Py<PyAny>>,
    /// `S_h = dq_h/dz` when the mapping sets `needs_synergy_matrix`, else None.
    synergy_matrix: Option<Py<PyAny>>,
    /// Step length, seconds.
    dt: f64,
}

struct PyMapping {
    method: String,
    obj: Py<PyAny>,
    needs_s: bool,
    motion: Py<PyMotion>,
}

impl PyMapping {
    fn err(&self, message: String) -> MappingError {
        MappingError::Invalid {
            mapping: self.method.clone(),
            message,
        }
    }
}

impl MappingStrategy for PyMapping {
    fn method(&self) -> &str {
        &self.method
    }
    fn needs_synergy_matrix(&self) -> bool {
        self.needs_s
    }
    fn reset(
        &mut self,
        source_posture: &[f64],
        target_posture: &[f64],
    ) -> Result<(), MappingError> {
        Python::attach(|py| {
            let obj = self.obj.bind(py);
            if !obj.hasattr("reset").unwrap_or(false) {
                return Ok(());
            }
            obj.call_method1(
                "reset",
                (
                    PyArray1::from_slice(py, source_posture),
                    PyArray1::from_slice(py, target_posture),
                ),
            )
            .map(|_| ())
            .map_err(|e| self.err(format!("reset: {}", describe(py, &e))))
        })
    }

    fn map(&mut self, motion: &SourceMotion<'_>, target: &mut [f64]) -> Result<(), MappingError> {
        Python::attach(|py| {
            {
                let mut m = self.motion.borrow_mut(py);
                m.posture = Some(PyArray1::from_slice(py, motion.posture).into_any().unbind());
                m.velocity = Some(
                    PyArray1::from_slice(py, motion.velocity)
                        .into_any()
                        .unbind(),
                );
                m.z = Some(PyArray1::from_slice(py, motion.z).into_any().unbind());
                m.z_velocity = Some(
                    PyArray1::from_slice(py, motion.z_velocity)
                        .into_any()
                        .unbind(),
                );
                m.synergy_matrix = if self.needs_s {
                    Some(
                        crate::util::mat_array(py, motion.synergy_matrix)
                            .map_err(|e| self.err(describe(py, &e)))?
                            .into_any()
                            .unbind(),
                    )
                } else {
                    None
                };
                m.dt = motion.dt;
            }
            let r = self
                .obj
                .bind(py)
                .call_method1("map", (self.motion.bind(py),))
                .map_err(|e| self.err(format!("map: {}", describe(py, &e))))?;
            copy_out(&r, target, "map's target posture").map_err(|m| self.err(m))
        })
    }

    fn commanded(&mut self, command: &[f64]) {
        Python::attach(|py| {
            let obj = self.obj.bind(py);
            if obj.hasattr("commanded").unwrap_or(false) {
                if let Err(e) = obj.call_method1("commanded", (PyArray1::from_slice(py, command),))
                {
                    e.print(py);
                }
            }
        })
    }
}

/// The Python-registered plugins: `{"synergy_methods": [...], "mappings": [...]}`.
#[pyfunction]
fn registered<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let plugins = PLUGINS.lock().unwrap_or_else(|p| p.into_inner());
    let d = PyDict::new(py);
    let names = |k: Kind| {
        plugins
            .iter()
            .filter(|p| p.kind == k)
            .map(|p| p.name.clone())
            .collect::<Vec<_>>()
    };
    d.set_item("synergy_methods", names(Kind::Synergy))?;
    d.set_item("mappings", names(Kind::Mapping))?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMotion>()?;
    m.add_function(pyo3::wrap_pyfunction!(register_synergy, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(register_mapping, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(unregister, m)?)?;
    m.add_function(pyo3::wrap_pyfunction!(registered, m)?)?;
    Ok(())
}
