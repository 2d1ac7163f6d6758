//! Synchronised recordings from CSV, for bringing real data (Ninapro, KIN-MUS UJI, a lab's own).
//!
//! Two files, each with a header row:
//!
//! - **EMG**: a `t` column (seconds), then one column per channel (raw signal, any linear
//!   unit), at a constant rate of at least 1 kHz (the 20–450 Hz band-pass needs it).
//! - **Glove**: a `t` column (seconds), then one column per joint, **radians**, at a constant
//!   rate (the CyberGlove gives 90 Hz).
//!
//! Both start at the same instant. Lines starting with `#` are comments. Errors name the file,
//! the line and the column.

use nalgebra::DMatrix;
use std::path::Path;

/// A record read from CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub names: Vec<String>,
    /// Samples per second, from the `t` column.
    pub rate_hz: f64,
    /// The time of the first sample, seconds (the `t` column's clock).
    pub start_s: f64,
    /// One row per sample.
    pub data: DMatrix<f64>,
}

impl Record {
    /// The time just after the last sample, seconds.
    pub fn end_s(&self) -> f64 {
        self.start_s + self.data.nrows() as f64 / self.rate_hz
    }

    /// The samples from `from_s` on, until `to_s` (seconds on the record's clock).
    pub fn window(&self, from_s: f64, to_s: f64) -> Record {
        let first = (((from_s - self.start_s) * self.rate_hz).ceil().max(0.0) as usize)
            .min(self.data.nrows());
        let last = (((to_s - self.start_s) * self.rate_hz).floor().max(0.0) as usize)
            .clamp(first, self.data.nrows());
        Record {
            names: self.names.clone(),
            rate_hz: self.rate_hz,
            start_s: self.start_s + first as f64 / self.rate_hz,
            data: self.data.rows(first, last - first).into_owned(),
        }
    }
}

/// Reads one record; `min_rate` is the lowest rate accepted.
pub fn read(path: &Path, min_rate: f64) -> Result<Record, String> {
    let here = |line: usize, m: String| format!("{}:{line}: {m}", path.display());
    let text = synhand_core::output::read_input(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut rows = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with('#') && !l.trim().is_empty());
    let Some((hl, header)) = rows.next() else {
        return Err(format!("{}: empty file", path.display()));
    };
    let cols: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
    if cols.first().map(|s| s.as_str()) != Some("t") || cols.len() < 2 {
        return Err(here(
            hl + 1,
            "the header must be `t` (seconds) and then the channels".into(),
        ));
    }
    let mut t = Vec::new();
    let mut vals = Vec::new();
    for (i, l) in rows {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != cols.len() {
            return Err(here(
                i + 1,
                format!("expected {} fields, found {}", cols.len(), f.len()),
            ));
        }
        for (c, s) in f.iter().enumerate() {
            let v: f64 = s
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    here(
                        i + 1,
                        format!("column `{}`: `{s}` is not a finite number", cols[c]),
                    )
                })?;
            if c == 0 {
                t.push((i + 1, v));
            } else {
                vals.push(v);
            }
        }
    }
    if t.len() < 2 {
        return Err(format!("{}: fewer than two samples", path.display()));
    }
    let dt = (t[t.len() - 1].1 - t[0].1) / (t.len() - 1) as f64;
    for w in t.windows(2) {
        let d = w[1].1 - w[0].1;
        if !(d > 0.0 && (d - dt).abs() <= 0.01 * dt) {
            return Err(here(
                w[1].0,
                format!("`t` must rise at a constant step (about {dt} s); found a step of {d} s"),
            ));
        }
    }
    let rate = 1.0 / dt;
    if rate < min_rate {
        return Err(format!(
            "{}: sampled at {rate:.1} Hz; at least {min_rate} Hz is needed",
            path.display()
        ));
    }
    let n = cols.len() - 1;
    Ok(Record {
        names: cols[1..].to_vec(),
        rate_hz: rate,
        start_s: t[0].1,
        data: DMatrix::from_row_slice(t.len(), n, &vals),
    })
}

/// Writes a record in the format [`read`] takes: `t` from 0 at `rate_hz`, then the columns.
pub fn write(path: &Path, names: &[&str], rate_hz: f64, data: &DMatrix<f64>) -> Result<(), String> {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(data.nrows() * (data.ncols() + 1) * 12);
    s.push('t');
    for n in names {
        s.push(',');
        s.push_str(n);
    }
    s.push('\n');
    for k in 0..data.nrows() {
        let _ = write!(s, "{:.6}", k as f64 / rate_hz);
        for v in data.row(k).iter() {
            let _ = write!(s, ",{v:.6e}");
        }
        s.push('\n');
    }
    synhand_core::output::write_atomic(path, s).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_reads_and_bad_lines_are_named() {
        let d = std::env::temp_dir().join(format!("emg-io-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let f = d.join("emg.csv");
        std::fs::write(&f, "# emg\nt,a,b\n0,1,2\n0.001,3,4\n0.002,5,6\n").unwrap();
        let r = read(&f, 1000.0).unwrap();
        assert_eq!(r.names, ["a", "b"]);
        assert!((r.rate_hz - 1000.0).abs() < 1e-6);
        assert_eq!(r.data[(2, 1)], 6.0);
        // Written to another file: a file this process read is never an output.
        let g = d.join("emg-written.csv");
        assert!(write(&f, &["a", "b"], 1000.0, &r.data)
            .unwrap_err()
            .contains("also an input"));
        write(&g, &["a", "b"], 1000.0, &r.data).unwrap();
        assert_eq!(
            read(&g, 1000.0).unwrap(),
            r,
            "write then read gives the record back"
        );
        std::fs::write(&f, "t,a\n0,1\n0.001,nan\n").unwrap();
        let e = read(&f, 1000.0).unwrap_err();
        assert!(e.contains("emg.csv:3: column `a`: `nan`"), "{e}");
        std::fs::write(&f, "t,a\n0,1\n0.01,2\n").unwrap();
        assert!(read(&f, 1000.0).unwrap_err().contains("at least 1000 Hz"));
        std::fs::write(&f, "t,a\n0,1\n0.001,2\n0.005,3\n").unwrap();
        assert!(read(&f, 100.0).unwrap_err().contains("constant step"));
    }
}
