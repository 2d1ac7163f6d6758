//! CSV input and output of the CLI.
//!
//! - **Inputs** (`synhand map --input`): a header naming the source's inputs (`z1`, `z2`, ... for
//!   synergy coordinates), in any order; an optional `t` column is ignored. One row per step.
//! - **Commands** (`-o commands.csv`): `step,t,<target actuator names...>`, radians (metres for
//!   prismatic actuators), `t` in seconds.

use std::path::Path;
use synhand_core::Error;

/// Reads an inputs CSV; returns one row per step, columns in `names` order.
pub fn read_inputs(path: &Path, names: &[String]) -> Result<Vec<Vec<f64>>, Error> {
    let text = synhand_core::output::read_input(path).map_err(|e| Error::io(path, e))?;
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| Error::io(path, e))?
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut cols = Vec::with_capacity(names.len());
    for n in names {
        match header.iter().position(|h| h == n) {
            Some(c) => cols.push(c),
            None => {
                return Err(Error::io(
                    path,
                    format!("line 1: no column `{n}`; the configured source takes inputs {names:?}, the header has {header:?}"),
                ))
            }
        }
    }
    for h in &header {
        if !names.contains(h) && h != "t" {
            return Err(Error::io(
                path,
                format!("line 1: unknown column `{h}`; expected {names:?} and optionally `t`"),
            ));
        }
    }
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| Error::io(path, e))?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let mut row = Vec::with_capacity(cols.len());
        for (&c, n) in cols.iter().zip(names) {
            let s = &rec[c];
            row.push(s.parse::<f64>().map_err(|_| {
                Error::io(
                    path,
                    format!("line {line}: column `{n}`: `{s}` is not a number"),
                )
            })?);
        }
        rows.push(row);
    }
    Ok(rows)
}

/// Writes commands as CSV, atomically ([`synhand_core::output`]).
pub fn write_commands(
    path: &Path,
    actuators: &[String],
    dt: f64,
    rows: &[Vec<f64>],
) -> Result<(), Error> {
    synhand_core::output::write_atomic_with(path, |w| {
        let mut w = csv::Writer::from_writer(w);
        let mut head = vec!["step".to_string(), "t".to_string()];
        head.extend(actuators.iter().cloned());
        w.write_record(&head)?;
        for (i, r) in rows.iter().enumerate() {
            let mut rec = vec![i.to_string(), format!("{:.6}", i as f64 * dt)];
            rec.extend(r.iter().map(|v| format!("{v:.9}")));
            w.write_record(&rec)?;
        }
        w.flush()
    })
}

pub use synhand_core::output::{refuse_inputs, write_atomic};
