//! CSV input and output of the CLI.
//!
//! - **Inputs** (`synhand map --input`): one row per step. A header names the source's inputs
//!   (`z1`, `z2`, ... for synergy coordinates) in any order, with an optional `t` column
//!   (seconds). Without a header (the first row is all numbers), the columns are the inputs in
//!   the source's order, or `t` and then the inputs when there is one more column. A `t` column
//!   must rise by the pipeline's period (`1 / [pipeline] rate_hz`, within 1 %), since `map` steps
//!   once per row; the commands then carry the input's times.
//! - **Commands** (`-o commands.csv`): `step,t,<target actuator names...>`, radians (metres for
//!   prismatic actuators), `t` in seconds. Command values are written in their shortest exact
//!   form (parsing them back gives the same `f64`), so nothing is lost between `synhand map` and
//!   a reader.

use std::path::Path;
use synhand_core::Error;

/// The rows of an inputs CSV, columns in the source's order, and the `t` column if it has one.
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    pub rows: Vec<Vec<f64>>,
    pub t: Option<Vec<f64>>,
}

/// Reads an inputs CSV (see the module docs) for a source with inputs `names`, stepped every
/// `dt` seconds.
pub fn read_inputs(path: &Path, names: &[String], dt: f64) -> Result<Inputs, Error> {
    let text = synhand_core::output::read_input(path).map_err(|e| Error::io(path, e))?;
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut records = rdr.records();
    let first = match records.next() {
        Some(r) => r.map_err(|e| Error::io(path, e))?,
        None => return Err(Error::io(path, "the file has no rows")),
    };
    let first_line = first.position().map(|p| p.line()).unwrap_or(1);
    let headerless = first.iter().all(|f| f.parse::<f64>().is_ok());
    let (header, mut pending): (Vec<String>, Option<csv::StringRecord>) = if headerless {
        let w = first.len();
        let header = if w == names.len() {
            names.to_vec()
        } else if w == names.len() + 1 {
            std::iter::once("t".to_string())
                .chain(names.iter().cloned())
                .collect()
        } else {
            return Err(Error::io(
                path,
                format!(
                    "line {first_line}: no header, and {w} columns; a headerless file has one \
                     column per input ({}: {names:?}) or `t` and then those",
                    names.len()
                ),
            ));
        };
        (header, Some(first))
    } else {
        (first.iter().map(|s| s.to_string()).collect(), None)
    };
    let mut cols = Vec::with_capacity(names.len());
    for n in names {
        match header.iter().position(|h| h == n) {
            Some(c) => cols.push(c),
            None => {
                return Err(Error::io(
                    path,
                    format!("line {first_line}: no column `{n}`; the configured source takes inputs {names:?}, the header has {header:?}"),
                ))
            }
        }
    }
    for (c, h) in header.iter().enumerate() {
        if !names.contains(h) && h != "t" {
            return Err(Error::io(
                path,
                format!("line {first_line}: unknown column `{h}`; expected {names:?} and optionally `t`"),
            ));
        }
        if header[..c].contains(h) {
            return Err(Error::io(
                path,
                format!("line {first_line}: the column `{h}` is named twice"),
            ));
        }
    }
    let t_col = header.iter().position(|h| h == "t");
    let mut rows = Vec::new();
    let mut t = Vec::new();
    loop {
        let rec = match pending.take() {
            Some(r) => r,
            None => match records.next() {
                Some(r) => r.map_err(|e| Error::io(path, e))?,
                None => break,
            },
        };
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        if rec.len() != header.len() {
            return Err(Error::io(
                path,
                format!(
                    "line {line}: {} fields, expected {}",
                    rec.len(),
                    header.len()
                ),
            ));
        }
        let num = |c: usize, n: &str| -> Result<f64, Error> {
            let s = &rec[c];
            s.parse::<f64>().map_err(|_| {
                Error::io(
                    path,
                    format!("line {line}: column `{n}`: `{s}` is not a number"),
                )
            })
        };
        let mut row = Vec::with_capacity(cols.len());
        for (&c, n) in cols.iter().zip(names) {
            row.push(num(c, n)?);
        }
        if let Some(c) = t_col {
            let v = num(c, "t")?;
            if let Some(&prev) = t.last() {
                let step: f64 = v - prev;
                if !(step.is_finite() && (step - dt).abs() <= 0.01 * dt) {
                    return Err(Error::io(
                        path,
                        format!(
                            "line {line}: `t` steps by {step} s, but the pipeline steps every {dt} s \
                             ([pipeline] rate_hz = {}) and `map` takes one row per step: resample \
                             the inputs, or set rate_hz to the file's rate",
                            1.0 / dt
                        ),
                    ));
                }
            }
            t.push(v);
        }
        rows.push(row);
    }
    Ok(Inputs {
        rows,
        t: t_col.map(|_| t),
    })
}

/// Writes commands as CSV, atomically ([`synhand_core::output`]).
pub fn write_commands(
    path: &Path,
    actuators: &[String],
    dt: f64,
    rows: &[Vec<f64>],
) -> Result<(), Error> {
    write_commands_at(path, actuators, |i| i as f64 * dt, rows)
}

/// Writes commands as CSV with the time of row `i` given by `t(i)`.
pub fn write_commands_at(
    path: &Path,
    actuators: &[String],
    t: impl Fn(usize) -> f64,
    rows: &[Vec<f64>],
) -> Result<(), Error> {
    synhand_core::output::write_atomic_with(path, |w| {
        let mut w = csv::Writer::from_writer(w);
        let mut head = vec!["step".to_string(), "t".to_string()];
        head.extend(actuators.iter().cloned());
        w.write_record(&head)?;
        for (i, r) in rows.iter().enumerate() {
            let mut rec = vec![i.to_string(), format!("{:.6}", t(i))];
            // Shortest round-trip form: the file holds the command's exact bits.
            rec.extend(r.iter().map(|v| format!("{v}")));
            w.write_record(&rec)?;
        }
        w.flush()
    })
}

pub use synhand_core::output::{refuse_inputs, write_atomic};
