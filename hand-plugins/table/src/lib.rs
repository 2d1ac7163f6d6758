//! # synhand-hand-table
//!
//! `hand = "table"`: a joint-space hand whose actuators are the numeric columns of a posture
//! table (a CyberGlove recording, say), for fitting synergies to data that comes without a hand
//! model. Each column is a revolute joint; its limits are the range the data covers
//! (`limits = "data"`, the default) or `[−π, π]` (`limits = "pi"`).
//!
//! ```toml
//! [source]
//! hand = "table"
//! table = "/path/to/recording.csv"   # read from where the user keeps it; nothing is copied
//! units = "rad"                      # or "deg"
//! ```
//!
//! Columns named `id`, `label`, `set`, `t` or `time` are metadata, not joints.

use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;
use synhand_core::error::HandError;
use synhand_core::registry::{HandContext, Plugin, Registry};
use synhand_core::{AngleUnit, Coupling, HandKinematics, JointInfo, JointKind, JointSpaceHand};

/// Where the limits of a table hand come from.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum TableLimits {
    #[default]
    Data,
    Pi,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct TableHandParams {
    table: String,
    #[serde(default)]
    units: AngleUnit,
    #[serde(default)]
    limits: TableLimits,
}

const META: [&str; 5] = ["id", "label", "set", "t", "time"];

/// The hand a table describes.
pub fn hand_from_table(
    path: &Path,
    unit: AngleUnit,
    limits: TableLimits,
) -> Result<JointSpaceHand, HandError> {
    let err = |m: String| HandError::Model {
        file: path.to_path_buf(),
        line: None,
        message: m,
    };
    let text =
        synhand_core::output::read_input(path).map_err(|e| err(format!("cannot read: {e}")))?;
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| err(e.to_string()))?
        .iter()
        .map(|s| s.to_string())
        .collect();
    let cols: Vec<usize> = (0..header.len())
        .filter(|&c| !META.contains(&header[c].as_str()))
        .collect();
    if cols.is_empty() {
        return Err(err("the table has no joint columns".into()));
    }
    let mut lo = vec![f64::INFINITY; cols.len()];
    let mut hi = vec![f64::NEG_INFINITY; cols.len()];
    for rec in rdr.records() {
        let rec = rec.map_err(|e| err(e.to_string()))?;
        for (k, &c) in cols.iter().enumerate() {
            let v: f64 = rec[c].parse().map_err(|_| {
                err(format!(
                    "column `{}`: `{}` is not a number",
                    header[c], &rec[c]
                ))
            })?;
            let v = v * unit.to_rad();
            lo[k] = lo[k].min(v);
            hi[k] = hi[k].max(v);
        }
    }
    if !lo[0].is_finite() {
        return Err(err("the table has no rows".into()));
    }
    let name = format!(
        "table:{}",
        path.file_name().and_then(|s| s.to_str()).unwrap_or("table")
    );
    let joints = cols
        .iter()
        .enumerate()
        .map(|(k, &c)| JointInfo {
            name: header[c].clone(),
            kind: JointKind::Revolute,
            limits: match limits {
                TableLimits::Data => [lo[k], hi[k]],
                TableLimits::Pi => [-std::f64::consts::PI, std::f64::consts::PI],
            },
            coupling: Coupling::direct(k),
            mimic: false,
        })
        .collect();
    JointSpaceHand::new(
        &name,
        cols.iter()
            .map(|&c| (header[c].clone(), JointKind::Revolute))
            .collect(),
        joints,
    )
}

/// Registers `table`.
pub struct TableHandPlugin;

impl Plugin for TableHandPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<TableHandParams>(synhand_core::SectionKind::Source, "table");
        registry.register_hand(
            "table",
            "a joint-space hand whose joints are a posture table's columns: `table = \"path.csv\"`",
            Box::new(|ctx: &HandContext<'_>| {
                let p: TableHandParams = ctx.section.params()?;
                let h = hand_from_table(&ctx.section.resolve_path(&p.table), p.units, p.limits)?;
                Ok(Arc::new(h) as Arc<dyn HandKinematics>)
            }),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_makes_a_hand_with_its_columns_and_data_range() {
        let dir = std::env::temp_dir().join(format!("synhand-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("glove.csv");
        std::fs::write(&f, "t,A,B\n0,0.1,-1\n1,0.3,2\n").unwrap();
        let h = hand_from_table(&f, AngleUnit::Rad, TableLimits::Data).unwrap();
        assert_eq!(
            h.actuators()
                .iter()
                .map(|a| a.name.as_str())
                .collect::<Vec<_>>(),
            ["A", "B"]
        );
        assert_eq!(h.actuators()[1].limits, [-1.0, 2.0]);
        std::fs::remove_dir_all(&dir).ok();
    }
}
