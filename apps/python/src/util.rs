//! Conversions between Python objects and the library's slices, and JSON to Python.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

/// A 1-D float vector from a numpy array (any float dtype, any stride) or a sequence of numbers.
pub fn vector(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray1<'_, f64>>() {
        return Ok(match a.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => a.as_array().iter().copied().collect(),
        });
    }
    let np = obj.py().import("numpy")?;
    let a = np
        .call_method1("asarray", (obj, np.getattr("float64")?))
        .map_err(|e| {
            PyTypeError::new_err(format!("{what}: expected a 1-D array of numbers ({e})"))
        })?;
    let a: PyReadonlyArray1<'_, f64> = a.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "{what}: expected a 1-D array of numbers, got shape {}",
            a.getattr("shape")
                .map(|s| s.to_string())
                .unwrap_or_default()
        ))
    })?;
    Ok(a.as_array().iter().copied().collect())
}

/// Fills `out` from a 1-D float array or sequence of exactly `out.len()` numbers, without
/// allocating when `obj` is a contiguous float64 array.
pub fn fill(obj: &Bound<'_, PyAny>, out: &mut [f64], what: &str) -> PyResult<()> {
    if let Ok(a) = obj.extract::<PyReadonlyArray1<'_, f64>>() {
        let n = a.as_array().len();
        if n != out.len() {
            return Err(PyValueError::new_err(format!(
                "{what} has length {n}, expected {}",
                out.len()
            )));
        }
        match a.as_slice() {
            Ok(s) => out.copy_from_slice(s),
            Err(_) => out
                .iter_mut()
                .zip(a.as_array().iter())
                .for_each(|(o, v)| *o = *v),
        }
        return Ok(());
    }
    let v = vector(obj, what)?;
    if v.len() != out.len() {
        return Err(PyValueError::new_err(format!(
            "{what} has length {}, expected {}",
            v.len(),
            out.len()
        )));
    }
    out.copy_from_slice(&v);
    Ok(())
}

/// A 2-D float array (rows) from a numpy array or nested sequences: `(rows, cols, data)`,
/// data row-major.
pub fn matrix(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(usize, usize, Vec<f64>)> {
    let owned;
    let a: &Bound<'_, PyAny> = if obj.extract::<PyReadonlyArray2<'_, f64>>().is_ok() {
        obj
    } else {
        let np = obj.py().import("numpy")?;
        owned = np
            .call_method1("asarray", (obj, np.getattr("float64")?))
            .map_err(|e| {
                PyTypeError::new_err(format!("{what}: expected a 2-D array of numbers ({e})"))
            })?;
        &owned
    };
    let a: PyReadonlyArray2<'_, f64> = a.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "{what}: expected a 2-D array of numbers, got shape {}",
            a.getattr("shape")
                .map(|s| s.to_string())
                .unwrap_or_default()
        ))
    })?;
    let v = a.as_array();
    let (r, c) = v.dim();
    let data = match v.as_slice() {
        Some(s) => s.to_vec(),
        None => v.iter().copied().collect(),
    };
    Ok((r, c, data))
}

/// A `rows × cols` numpy array from row-major data.
pub fn array2<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, data).reshape([rows, cols])
}

/// A numpy array of rows (all of one length `cols`).
pub fn rows_array<'py>(
    py: Python<'py>,
    rows: &[Vec<f64>],
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let mut data = Vec::with_capacity(rows.len() * cols);
    for r in rows {
        data.extend_from_slice(r);
    }
    array2(py, rows.len(), cols, data)
}

/// A faer matrix as a numpy array.
pub fn mat_array<'py>(
    py: Python<'py>,
    m: faer::MatRef<'_, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (r, c) = (m.nrows(), m.ncols());
    let mut data = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            data.push(m[(i, j)]);
        }
    }
    array2(py, r, c, data)
}

/// A JSON value as Python objects (dicts, lists, floats, ...), through the `json` module.
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A value shared by a Python object's methods: a mutex whose waiters release the GIL (a thread
/// blocked on it while holding the GIL would stop the holder, which may need the GIL for a
/// Python plugin's call), and that refuses re-entry from the thread that holds it (a plugin
/// calling back into the pipeline that is stepping it) instead of deadlocking.
pub struct Shared<T> {
    inner: std::sync::Mutex<T>,
    holder: std::sync::atomic::AtomicUsize,
}

thread_local!(static THREAD_TAG: u8 = const { 0 });

fn thread_tag() -> usize {
    THREAD_TAG.with(|t| t as *const u8 as usize)
}

/// The lock of a [`Shared`] value.
pub struct Guard<'a, T> {
    guard: std::sync::MutexGuard<'a, T>,
    holder: &'a std::sync::atomic::AtomicUsize,
}

impl<T> std::ops::Deref for Guard<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.guard
    }
}

impl<T> std::ops::DerefMut for Guard<'_, T> {
    fn deref_mut(&mut self) -> &mut T {
        &mut self.guard
    }
}

impl<T> Drop for Guard<'_, T> {
    fn drop(&mut self) {
        self.holder.store(0, std::sync::atomic::Ordering::Release);
    }
}

impl<T> Shared<T> {
    pub fn new(value: T) -> Self {
        Self {
            inner: std::sync::Mutex::new(value),
            holder: std::sync::atomic::AtomicUsize::new(0),
        }
    }

    /// Locks, waiting with the GIL released while another thread holds it.
    pub fn lock(&self, py: Python<'_>) -> PyResult<Guard<'_, T>> {
        use std::sync::atomic::Ordering;
        use std::sync::TryLockError;
        let me = thread_tag();
        loop {
            let guard = match self.inner.try_lock() {
                Ok(g) => g,
                // A panic in a step leaves nothing half-written that the next step relies on
                // (a step writes its command last), so a poisoned lock is taken over.
                Err(TryLockError::Poisoned(p)) => p.into_inner(),
                Err(TryLockError::WouldBlock) => {
                    if self.holder.load(Ordering::Acquire) == me {
                        return Err(crate::SynhandError::new_err(
                            "this object is busy in a call further up this thread's stack (a Python plugin cannot call back into the pipeline or model that is running it)",
                        ));
                    }
                    py.detach(|| std::thread::sleep(std::time::Duration::from_micros(20)));
                    continue;
                }
            };
            self.holder.store(me, Ordering::Release);
            return Ok(Guard {
                guard,
                holder: &self.holder,
            });
        }
    }
}
