//! The one writer of every output file: nothing lost, nothing overwritten by mistake.
//!
//! Every file synhand writes (commands, models, figures, recordings, reports) goes through
//! [`write_atomic`] or [`write_atomic_with`]: the bytes go to a temporary file in the same folder,
//! which is flushed to disk (`fsync`) and then renamed over the destination. On a full disk, a
//! killed process or a failed generator the earlier file stays whole and the temporary file is
//! removed. An output that names one of the command's inputs is refused before anything is
//! written ([`refuse_inputs`]), and so is one that names any file this process has read through
//! [`read_input`] (configs, tables, models, URDFs, programs, recordings): the writer itself knows
//! the inputs, so no command can forget to check.

use crate::Error;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The files this process has read as inputs (canonical paths).
static INPUTS: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Reads an input file as text and remembers it: no output of this process may replace it.
pub fn read_input(path: &Path) -> std::io::Result<String> {
    let text = std::fs::read_to_string(path)?;
    let c = canonical(path);
    if let Ok(mut v) = INPUTS.lock() {
        if !v.contains(&c) {
            v.push(c);
        }
    }
    Ok(text)
}

/// Refuses `output` when it is one of `inputs` (the same file, through any path or link).
pub fn refuse_inputs(output: &Path, inputs: &[&Path]) -> Result<(), Error> {
    let out = canonical(output);
    for &i in inputs {
        if canonical(i) == out {
            return Err(Error::io(
                output,
                format!(
                    "is also an input of this command ({}); writing it would destroy the input: \
                     choose another output path",
                    i.display()
                ),
            ));
        }
    }
    Ok(())
}

/// The canonical form of a path that may not exist yet: its folder canonicalised, its name kept.
fn canonical(p: &Path) -> PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    let dir = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    match (dir.canonicalize(), p.file_name()) {
        (Ok(d), Some(n)) => d.join(n),
        _ => p.to_path_buf(),
    }
}

/// Writes `bytes` to `path` atomically (see the module docs); creates the folder.
pub fn write_atomic(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), Error> {
    write_atomic_with(path, |w| w.write_all(bytes.as_ref()))
}

/// Writes what `fill` writes to `path` atomically: through a temporary file in the same folder,
/// flushed and renamed over `path` only when `fill` and every write succeeded.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), Error> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)
        .map_err(|e| Error::io(dir, format!("cannot create the folder: {e}")))?;
    let read: Vec<PathBuf> = INPUTS.lock().map(|v| v.clone()).unwrap_or_default();
    let read: Vec<&Path> = read.iter().map(|p| p.as_path()).collect();
    refuse_inputs(path, &read)?;
    if path.is_dir() {
        return Err(Error::io(path, "is a folder; expected a file path"));
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    // Unique among this process's writers and other processes'.
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.{}-{n}.tmp", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(
            path,
            format!("cannot write ({e}); any earlier file there is unchanged"),
        ));
    }
    Ok(())
}

/// Writes a fitted model as JSON, atomically, refusing one that holds a non-finite number:
/// JSON has no NaN or infinity (serde writes them as `null`), so such a model could be saved
/// but never loaded again. The error names the first such value's place in the model.
pub fn write_model(path: &Path, model: &impl serde::Serialize) -> Result<(), Error> {
    let v = serde_json::to_value(model)
        .map_err(|e| Error::io(path, format!("the model cannot be written as JSON: {e}")))?;
    if let Some(at) = first_null(&v, String::new()) {
        return Err(Error::io(
            path,
            format!(
                "not written: the fitted model holds a non-finite value (NaN or infinity) at \
                 `{at}`, which JSON cannot hold; the data it was fitted on is degenerate (a \
                 constant or repeated column, too few postures) or holds non-finite values"
            ),
        ));
    }
    let text = serde_json::to_string_pretty(&v)
        .map_err(|e| Error::io(path, format!("the model cannot be written as JSON: {e}")))?;
    write_atomic(path, text + "\n")
}

/// The path of the first `null` in a model's JSON (models have no optional values; a `null` is
/// a non-finite number), apart from the static dimensions of nalgebra matrices and vectors:
/// those serialise as `[data, nrows, ncols]` with a dimension fixed at compile time (a
/// `DVector`'s one column) written as `null`.
fn first_null(v: &serde_json::Value, at: String) -> Option<String> {
    use serde_json::Value;
    match v {
        Value::Null => Some(if at.is_empty() {
            "(the model)".into()
        } else {
            at
        }),
        Value::Array(a)
            if a.len() == 3
                && a[0].is_array()
                && a[1..].iter().all(|d| d.is_null() || d.is_u64()) =>
        {
            first_null(&a[0], format!("{at}[0]"))
        }
        Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| first_null(x, format!("{at}[{i}]"))),
        serde_json::Value::Object(o) => o.iter().find_map(|(k, x)| {
            first_null(
                x,
                if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                },
            )
        }),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_with_vectors_is_written_and_a_nan_in_one_is_named() {
        let d = dir("model-vectors");
        let mut v = nalgebra::DVector::from_vec(vec![1.0, 2.0, 3.0]);
        let m = nalgebra::DMatrix::from_vec(2, 2, vec![1.0, 2.0, 3.0, 4.0]);
        // `synhand emg-lti identify -o` was refused for the DVector's static column count.
        write_model(&d.join("ok.json"), &(&m, &v)).unwrap();
        let back: (nalgebra::DMatrix<f64>, nalgebra::DVector<f64>) =
            serde_json::from_str(&std::fs::read_to_string(d.join("ok.json")).unwrap()).unwrap();
        assert_eq!((back.0, back.1), (m.clone(), v.clone()));
        v[2] = f64::NAN;
        let e = write_model(&d.join("nan.json"), &(&m, &v))
            .unwrap_err()
            .to_string();
        assert!(e.contains("`[1][0][2]`"), "{e}");
        assert!(!d.join("nan.json").exists());
    }

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("synhand-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_writer_that_fails_midway_leaves_the_old_file_whole() {
        let d = dir("midway");
        let f = d.join("commands.csv");
        std::fs::write(&f, "old contents\n").unwrap();
        let e = write_atomic_with(&f, |w| {
            w.write_all(b"new, partial")?;
            Err(std::io::Error::new(
                std::io::ErrorKind::StorageFull,
                "no space left on device",
            ))
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("commands.csv") && e.contains("no space") && e.contains("unchanged"),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "old contents\n");
        // No temporary file is left behind.
        let left: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert_eq!(left.len(), 1);
        write_atomic(&f, b"new\n").unwrap();
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "new\n");
    }

    #[test]
    fn a_model_with_a_non_finite_value_is_not_written() {
        let d = dir("model");
        let f = d.join("model.json");
        #[derive(serde::Serialize)]
        struct M {
            mean: Vec<f64>,
            basis: Vec<Vec<f64>>,
        }
        let bad = M {
            mean: vec![0.1, 0.2],
            basis: vec![vec![1.0], vec![f64::NAN]],
        };
        let e = write_model(&f, &bad).unwrap_err().to_string();
        assert!(
            e.contains("`basis[1][0]`") && e.contains("non-finite"),
            "{e}"
        );
        assert!(!f.exists());
        write_model(
            &f,
            &M {
                mean: vec![0.1],
                basis: vec![vec![1.0]],
            },
        )
        .unwrap();
        assert!(std::fs::read_to_string(&f).unwrap().contains("\"mean\""));
    }

    #[test]
    fn an_output_that_is_an_input_is_refused_through_any_path() {
        let d = dir("inputs");
        let f = d.join("x.csv");
        std::fs::write(&f, "t\n").unwrap();
        let other = d.join("sub").join("..").join("x.csv");
        std::fs::create_dir_all(d.join("sub")).unwrap();
        let e = refuse_inputs(&other, &[&f]).unwrap_err().to_string();
        assert!(e.contains("also an input"), "{e}");
        assert!(refuse_inputs(&d.join("y.csv"), &[&f]).is_ok());
        // A folder is not a file.
        assert!(write_atomic(&d, b"x").is_err());
        // A file read as an input is never replaced by an output, whoever writes it.
        let input = d.join("in.toml");
        std::fs::write(&input, "x = 1\n").unwrap();
        read_input(&input).unwrap();
        let e = write_atomic(&input, b"y = 2\n").unwrap_err().to_string();
        assert!(e.contains("also an input"), "{e}");
        assert_eq!(std::fs::read_to_string(&input).unwrap(), "x = 1\n");
    }
}
