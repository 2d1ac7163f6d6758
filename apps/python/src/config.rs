//! `synhand.Config`: a parsed config file.

use pyo3::prelude::*;
use std::path::PathBuf;
use synhand_core::Config;

/// A parsed synhand config: source hand, synergy source, mapping, target hand and settings.
///
/// Relative paths inside it (models, tables, URDFs) are relative to the config file.
#[pyclass(name = "Config", module = "synhand", frozen)]
#[derive(Clone)]
pub struct PyConfig {
    pub inner: Config,
}

#[pymethods]
impl PyConfig {
    /// Reads and parses a config file. Raises ConfigError naming the file, line and field.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Config::load(&path)
            .map(|inner| Self { inner })
            .map_err(|e| crate::to_py(e.into()))
    }

    /// Parses config text. `path` names it in messages, and relative paths in it are relative
    /// to `path`'s directory (the working directory by default).
    #[staticmethod]
    #[pyo3(signature = (text, path = None))]
    fn parse(text: &str, path: Option<PathBuf>) -> PyResult<Self> {
        let p = path.unwrap_or_else(|| PathBuf::from("<string>"));
        Config::parse(text, &p)
            .map(|inner| Self { inner })
            .map_err(|e| crate::to_py(e.into()))
    }

    /// A config shipped with synhand, by name (`"demo"`, `"xu-shadow"`, `"mapping/dlr-hit2-fingertip"`,
    /// ...; see `shipped_configs()`), embedded in the package, so it works from any directory.
    #[staticmethod]
    fn shipped(name: &str) -> PyResult<Self> {
        let name = name.trim_end_matches(".toml");
        match crate::shipped::SHIPPED.iter().find(|(n, _, _)| *n == name) {
            Some((_, path, text)) => Config::parse(text, path)
                .map(|inner| Self { inner })
                .map_err(|e| crate::to_py(e.into())),
            None => Err(crate::ConfigError::new_err(format!(
                "no shipped config `{name}`; shipped: {}",
                shipped_configs().join(", ")
            ))),
        }
    }

    /// The file the config was read from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.inner.file().to_path_buf()
    }

    /// The config with every default filled in, as TOML (after a pipeline was built from it,
    /// with each plugin's resolved parameters).
    fn resolved(&self) -> String {
        self.inner.resolved()
    }

    /// The hand id the runtime uses for this config (`[runtime] hand_id`, else the target hand).
    #[getter]
    fn hand_id(&self) -> String {
        synhand_runtime::hand_id(&self.inner)
    }

    /// The names of the four plugins: (source hand, synergy method, mapping, target hand).
    #[getter]
    fn plugins(&self) -> (String, String, String, String) {
        let c = &self.inner;
        (
            c.source.name.clone(),
            c.synergy.name.clone(),
            c.mapping.name.clone(),
            c.target.name.clone(),
        )
    }

    fn __repr__(&self) -> String {
        let (s, m, p, t) = self.plugins();
        format!(
            "Config({:?}: {s} --{m}--> {p} --> {t})",
            self.inner.file().display().to_string()
        )
    }
}

/// The names `Config.shipped` takes.
#[pyfunction]
pub fn shipped_configs() -> Vec<String> {
    crate::shipped::SHIPPED
        .iter()
        .map(|(n, _, _)| n.to_string())
        .collect()
}

/// A config from a `Config` or a path.
pub fn config_arg(obj: &Bound<'_, PyAny>) -> PyResult<Config> {
    if let Ok(c) = obj.cast::<PyConfig>() {
        return Ok(c.get().inner.clone());
    }
    let path: PathBuf = obj.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err("expected a synhand.Config or a path to a config")
    })?;
    Config::load(&path).map_err(|e| crate::to_py(e.into()))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyConfig>()?;
    m.add_function(pyo3::wrap_pyfunction!(shipped_configs, m)?)
}
