//! # synhand-santello
//!
//! The Santello et al. (1998) postural synergies mapped onto the 20-DoF paradigmatic hand by
//! Gabiccini et al. (2011), as SynGrasp ships them (`S_matrix.mat`, `qm.mat`; see `data/README.md`):
//! a fixed linear basis `q = q_m + S z` with `S` of size 20 × 15.
//!
//! The basis is not orthonormal, so `encode` uses the pseudo-inverse `S^†`.
//!
//! ```toml
//! [source]
//! hand = "paradigmatic"
//! [synergy]
//! method = "santello"
//! components = 2      # the first k columns of S; default 15, all of them (SynGrasp's mapping example)
//! ```

use faer::Mat;
use serde::{Deserialize, Serialize};
use synhand_core::error::SynergyError;
use synhand_core::registry::{Plugin, Registry, SynergyContext};
use synhand_core::{LinearSynergies, SynergySource};

pub const SYNERGIES_CSV: &str = include_str!("../data/santello_synergies.csv");
pub const MEAN_CSV: &str = include_str!("../data/santello_mean_posture.csv");

fn table_err(file: &str, line: Option<u64>, m: impl Into<String>) -> SynergyError {
    SynergyError::Table {
        file: file.into(),
        line: line.map(|l| l as usize),
        message: m.into(),
    }
}

fn read_rows(text: &str, file: &str) -> Result<Vec<(String, Vec<f64>)>, SynergyError> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec =
            rec.map_err(|e| table_err(file, e.position().map(|p| p.line()), e.to_string()))?;
        let line = rec.position().map(|p| p.line());
        let name = rec
            .get(1)
            .ok_or_else(|| table_err(file, line, "expected a joint_name column"))?
            .to_string();
        let vals = rec
            .iter()
            .skip(2)
            .map(|s| {
                s.parse::<f64>()
                    .map_err(|_| table_err(file, line, format!("`{s}` is not a number")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        out.push((name, vals));
    }
    Ok(out)
}

/// The full 15-synergy Santello basis on the paradigmatic hand's 20 joints.
pub fn santello_synergies() -> Result<LinearSynergies, SynergyError> {
    let s = read_rows(
        SYNERGIES_CSV,
        "synergy-plugins/santello/data/santello_synergies.csv",
    )?;
    let m = read_rows(
        MEAN_CSV,
        "synergy-plugins/santello/data/santello_mean_posture.csv",
    )?;
    if s.len() != m.len() || s.iter().zip(&m).any(|(a, b)| a.0 != b.0) {
        return Err(table_err(
            "synergy-plugins/santello/data",
            None,
            "the synergy matrix and the mean posture list different joints",
        ));
    }
    let k = s[0].1.len();
    let basis = Mat::from_fn(s.len(), k, |r, c| s[r].1[c]);
    LinearSynergies::new(
        "santello",
        s.iter().map(|r| r.0.clone()).collect(),
        m.iter().map(|r| r.1[0]).collect(),
        basis,
    )
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct SantelloParams {
    #[serde(default = "fifteen")]
    components: usize,
}

fn fifteen() -> usize {
    15
}

/// Registers `santello`.
pub struct SantelloPlugin;

impl Plugin for SantelloPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<SantelloParams>(synhand_core::SectionKind::Synergy, "santello");
        registry.register_synergy(
            "santello",
            "fixed Santello synergy basis on the paradigmatic hand (SynGrasp's 20x15 S and mean posture)",
            Box::new(|ctx: &SynergyContext<'_>| {
                let p: SantelloParams = ctx.section.params()?;
                let full = santello_synergies()?;
                let names: Vec<&str> = ctx.hand.actuators().iter().map(|a| a.name.as_str()).collect();
                if names != full.actuators().iter().map(|s| s.as_str()).collect::<Vec<_>>() {
                    return Err(ctx
                        .section
                        .name_error(format!(
                            "the Santello synergies live on the paradigmatic hand; the source hand `{}` has other joints. Use [source] hand = \"paradigmatic\"",
                            ctx.hand.name()
                        ))
                        .into());
                }
                let s = full.truncated(p.components).map_err(|e| ctx.section.error("components", e.to_string()))?;
                Ok(Box::new(s) as Box<dyn SynergySource>)
            }),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_20_by_15_and_not_orthonormal() {
        let s = santello_synergies().unwrap();
        assert_eq!(s.basis().nrows(), 20);
        assert_eq!(s.basis().ncols(), 15);
        let b = s.basis();
        let n2: Vec<f64> = (0..15)
            .map(|c| (0..20).map(|r| b[(r, c)] * b[(r, c)]).sum())
            .collect();
        let (lo, hi) = n2
            .iter()
            .fold((f64::MAX, 0.0f64), |(l, h), v| (l.min(*v), h.max(*v)));
        assert!(
            (lo - 0.94).abs() < 0.01 && (hi - 1.62).abs() < 0.01,
            "{lo} {hi}"
        );
        // middle abduction row is zero
        assert!((0..15).all(|c| b[(8, c)] == 0.0));
    }
}
