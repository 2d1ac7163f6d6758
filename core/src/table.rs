//! Posture tables: CSV files of hand postures, one posture per row, one joint per column.
//!
//! # Format
//! - Lines starting with `#` are comments.
//! - The first other line is a header that names the columns.
//! - Columns whose header is the name of one of the hand's **actuators** hold posture values; the
//!   table must have one such column for every actuator, in any order.
//! - Every other column is metadata (an id, a label, a set number). An `id` column (else `label`)
//!   names each posture; a `set` column can be used to select rows.
//! - **Units:** angles are in the unit the caller states ([`AngleUnit`]); degrees are accepted here,
//!   at the boundary, and converted to radians, which is what synhand uses everywhere inside.
//!   Prismatic joints are always in metres.

use crate::error::SynergyError;
use crate::hand::HandKinematics;
use std::path::{Path, PathBuf};

/// The unit of angles in a posture table.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum AngleUnit {
    #[default]
    Rad,
    Deg,
}

impl AngleUnit {
    /// Factor from this unit to radians.
    pub fn to_rad(self) -> f64 {
        match self {
            AngleUnit::Rad => 1.0,
            AngleUnit::Deg => std::f64::consts::PI / 180.0,
        }
    }
}

/// A posture table read for one hand: values in actuator order, in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct PostureSet {
    /// Where the table came from.
    pub origin: PathBuf,
    /// Actuator names, in the hand's order (the rows of `postures`).
    pub actuators: Vec<String>,
    /// One label per posture (the `id` column, else `label`, else `row N`).
    pub labels: Vec<String>,
    /// Metadata columns: name and one value per posture.
    pub metadata: Vec<(String, Vec<String>)>,
    /// `D × N`: column `n` is posture `n`, radians (metres for prismatic joints).
    pub postures: faer::Mat<f64>,
    /// The line of each posture in the file.
    pub lines: Vec<usize>,
}

fn table_err(origin: &Path, line: Option<usize>, message: impl Into<String>) -> SynergyError {
    SynergyError::Table {
        file: origin.to_path_buf(),
        line,
        message: message.into(),
    }
}

impl PostureSet {
    /// Reads a table from text for `hand`.
    pub fn parse(
        text: &str,
        origin: &Path,
        unit: AngleUnit,
        hand: &dyn HandKinematics,
    ) -> Result<Self, SynergyError> {
        let mut rdr = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .flexible(false)
            .from_reader(text.as_bytes());
        let header: Vec<String> = rdr
            .headers()
            .map_err(|e| {
                table_err(
                    origin,
                    e.position().map(|p| p.line() as usize),
                    format!("cannot read the header: {e}"),
                )
            })?
            .iter()
            .map(|s| s.to_string())
            .collect();
        if header.is_empty() || header.iter().all(|h| h.is_empty()) {
            return Err(table_err(origin, None, "the table has no header line"));
        }
        // Two columns of one name: which one holds the joint is anyone's guess.
        for (c, h) in header.iter().enumerate() {
            if let Some(first) = header[..c].iter().position(|x| x == h) {
                return Err(table_err(
                    origin,
                    Some(1),
                    format!(
                        "the header names `{h}` twice (columns {} and {}); every column needs a \
                         name of its own",
                        first + 1,
                        c + 1
                    ),
                ));
            }
        }
        let acts = hand.actuators();
        let mut col_of = Vec::with_capacity(acts.len());
        let mut missing = Vec::new();
        for a in acts {
            match header.iter().position(|h| *h == a.name) {
                Some(c) => col_of.push(c),
                None => missing.push(a.name.clone()),
            }
        }
        if !missing.is_empty() {
            return Err(table_err(
                origin,
                Some(1),
                format!(
                    "no column for actuator(s) {missing:?} of hand `{}`; the header has {header:?}",
                    hand.name()
                ),
            ));
        }
        let meta_cols: Vec<usize> = (0..header.len()).filter(|c| !col_of.contains(c)).collect();
        let label_col = header
            .iter()
            .position(|h| h == "id")
            .or_else(|| header.iter().position(|h| h == "label"));
        let mut values: Vec<Vec<f64>> = Vec::new();
        let mut labels = Vec::new();
        let mut lines = Vec::new();
        let mut metadata: Vec<(String, Vec<String>)> = meta_cols
            .iter()
            .map(|&c| (header[c].clone(), Vec::new()))
            .collect();
        for rec in rdr.records() {
            let rec = rec.map_err(|e| {
                table_err(
                    origin,
                    e.position().map(|p| p.line() as usize),
                    format!("{e} (every row needs {} fields)", header.len()),
                )
            })?;
            let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
            let mut row = Vec::with_capacity(acts.len());
            for (a, &c) in acts.iter().zip(&col_of) {
                let s = &rec[c];
                let v: f64 = s.parse().map_err(|_| {
                    table_err(
                        origin,
                        Some(line),
                        format!("column `{}`: `{s}` is not a number", a.name),
                    )
                })?;
                if !v.is_finite() {
                    return Err(table_err(
                        origin,
                        Some(line),
                        format!("column `{}`: value {v} is not finite", a.name),
                    ));
                }
                let f = if a.kind.is_angular() {
                    unit.to_rad()
                } else {
                    1.0
                };
                row.push(v * f);
            }
            values.push(row);
            labels.push(match label_col {
                Some(c) => rec[c].to_string(),
                None => format!("row {}", labels.len() + 1),
            });
            for (m, &c) in metadata.iter_mut().zip(&meta_cols) {
                m.1.push(rec[c].to_string());
            }
            lines.push(line);
        }
        if values.is_empty() {
            return Err(table_err(
                origin,
                None,
                "the table has a header but no postures",
            ));
        }
        let postures = faer::Mat::from_fn(acts.len(), values.len(), |i, j| values[j][i]);
        Ok(Self {
            origin: origin.to_path_buf(),
            actuators: acts.iter().map(|a| a.name.clone()).collect(),
            labels,
            metadata,
            postures,
            lines,
        })
    }

    /// A table from postures already in memory (a numpy array, a recording): `rows[n]` is
    /// posture `n` with one value per name in `names` (any order, SI units: radians, metres for
    /// prismatic joints). `names` must name every actuator of `hand` and nothing else; `labels`
    /// (one per posture) default to `row N`. `origin` names the data in messages.
    pub fn from_rows(
        origin: &Path,
        names: &[String],
        rows: &[Vec<f64>],
        labels: Option<Vec<String>>,
        hand: &dyn HandKinematics,
    ) -> Result<Self, SynergyError> {
        let acts = hand.actuators();
        let valid = || {
            acts.iter()
                .map(|a| a.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        for (c, n) in names.iter().enumerate() {
            if names[..c].contains(n) {
                return Err(table_err(
                    origin,
                    None,
                    format!("the name `{n}` is given twice"),
                ));
            }
            if !acts.iter().any(|a| a.name == *n) {
                return Err(table_err(
                    origin,
                    None,
                    format!(
                        "`{n}` is not an actuator of hand `{}`; its actuators are {}",
                        hand.name(),
                        valid()
                    ),
                ));
            }
        }
        let col_of: Vec<usize> = match acts
            .iter()
            .map(|a| names.iter().position(|n| *n == a.name).ok_or(&a.name))
            .collect::<Result<Vec<_>, _>>()
        {
            Ok(c) => c,
            Err(missing) => {
                return Err(table_err(
                    origin,
                    None,
                    format!(
                        "no values for actuator `{missing}` of hand `{}`; give all of {}",
                        hand.name(),
                        valid()
                    ),
                ))
            }
        };
        if rows.is_empty() {
            return Err(table_err(origin, None, "there are no postures"));
        }
        for (n, r) in rows.iter().enumerate() {
            if r.len() != names.len() {
                return Err(table_err(
                    origin,
                    None,
                    format!(
                        "posture {n} has {} values, expected {} (one per name)",
                        r.len(),
                        names.len()
                    ),
                ));
            }
            if let Some(c) = r.iter().position(|v| !v.is_finite()) {
                return Err(table_err(
                    origin,
                    None,
                    format!(
                        "posture {n}: `{}` is {}, not a finite value",
                        names[c], r[c]
                    ),
                ));
            }
        }
        let labels = match labels {
            Some(l) if l.len() != rows.len() => {
                return Err(table_err(
                    origin,
                    None,
                    format!("{} labels for {} postures", l.len(), rows.len()),
                ))
            }
            Some(l) => l,
            None => (1..=rows.len()).map(|i| format!("row {i}")).collect(),
        };
        Ok(Self {
            origin: origin.to_path_buf(),
            actuators: acts.iter().map(|a| a.name.clone()).collect(),
            labels,
            metadata: Vec::new(),
            postures: faer::Mat::from_fn(acts.len(), rows.len(), |i, j| rows[j][col_of[i]]),
            lines: vec![0; rows.len()],
        })
    }

    /// Reads a table from a file.
    pub fn read(
        path: &Path,
        unit: AngleUnit,
        hand: &dyn HandKinematics,
    ) -> Result<Self, SynergyError> {
        let text = crate::output::read_input(path)
            .map_err(|e| table_err(path, None, format!("cannot read: {e}")))?;
        Self::parse(&text, path, unit, hand)
    }

    /// Number of postures.
    pub fn len(&self) -> usize {
        self.postures.ncols()
    }

    /// `true` when the table holds no posture.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values of metadata column `name`.
    pub fn metadata(&self, name: &str) -> Option<&[String]> {
        self.metadata
            .iter()
            .find(|m| m.0 == name)
            .map(|m| m.1.as_slice())
    }

    /// The actuators whose column holds one value in every posture (a joint that never moved,
    /// or a column filled in by hand): they carry no information for a fit, and a method that
    /// normalises by the spread would divide by zero.
    pub fn constant_actuators(&self) -> Vec<&str> {
        (0..self.postures.nrows())
            .filter(|&r| {
                let first = self.postures[(r, 0)];
                (1..self.postures.ncols()).all(|c| self.postures[(r, c)] == first)
            })
            .map(|r| self.actuators[r].as_str())
            .collect()
    }

    /// What is poor, not wrong, about the data, as messages for the user (the CLI prints them
    /// as warnings): constant columns, fewer postures than actuators.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        let constant = self.constant_actuators();
        if !constant.is_empty() && self.len() > 1 {
            w.push(format!(
                "{}: the column(s) {constant:?} hold one value in all {} postures: those joints \
                 never move in this data, and every synergy fitted on it leaves them fixed",
                self.origin.display(),
                self.len()
            ));
        }
        if self.len() < 3 {
            w.push(format!(
                "{}: only {} posture(s); a synergy fit needs several",
                self.origin.display(),
                self.len()
            ));
        }
        w
    }

    /// Keeps the postures for which `keep(index)` is true.
    pub fn retain(&self, keep: impl Fn(usize) -> bool) -> Self {
        let idx: Vec<usize> = (0..self.len()).filter(|&i| keep(i)).collect();
        Self {
            origin: self.origin.clone(),
            actuators: self.actuators.clone(),
            labels: idx.iter().map(|&i| self.labels[i].clone()).collect(),
            metadata: self
                .metadata
                .iter()
                .map(|(n, v)| (n.clone(), idx.iter().map(|&i| v[i].clone()).collect()))
                .collect(),
            postures: faer::Mat::from_fn(self.postures.nrows(), idx.len(), |r, c| {
                self.postures[(r, idx[c])]
            }),
            lines: idx.iter().map(|&i| self.lines[i]).collect(),
        }
    }

    /// Keeps the postures whose `set` column is one of `sets`. Fails if there is no `set` column or
    /// nothing is left.
    pub fn select_sets(&self, sets: &[i64]) -> Result<Self, SynergyError> {
        let col = self.metadata("set").ok_or_else(|| {
            table_err(
                &self.origin,
                Some(1),
                "`sets` was given but the table has no `set` column",
            )
        })?;
        let keep: Vec<bool> = col
            .iter()
            .map(|s| s.parse::<i64>().map(|v| sets.contains(&v)).unwrap_or(false))
            .collect();
        let out = self.retain(|i| keep[i]);
        if out.is_empty() {
            return Err(table_err(
                &self.origin,
                None,
                format!("no posture has a `set` in {sets:?}"),
            ));
        }
        Ok(out)
    }

    /// Keeps the postures whose label is in `labels`; every label must exist.
    pub fn select_labels(&self, labels: &[String]) -> Result<Self, SynergyError> {
        for l in labels {
            if !self.labels.contains(l) {
                return Err(table_err(
                    &self.origin,
                    None,
                    format!("no posture labelled `{l}`; labels are {:?}", self.labels),
                ));
            }
        }
        Ok(self.retain(|i| labels.contains(&self.labels[i])))
    }
}
