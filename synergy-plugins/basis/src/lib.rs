//! # synhand-basis
//!
//! The `basis` synergy method: a fixed linear basis `E` and origin `q₀` read from a file,
//! `q = q₀ + E z` (the model of Santello's synergies and of GraspIt!'s eigengrasps), on any hand
//! whose actuators the file names. `encode` is the pseudo-inverse `z = E⁺ (q − q₀)` (the rows
//! need not be orthogonal); `S = E`, constant.
//!
//! ```toml
//! [synergy]
//! method = "basis"
//! file = "eigengrasps.xml"   # relative to the config; `.csv` or GraspIt!'s `.xml`
//! components = 2             # optional: the first k synergies (default: all)
//! # joints = [...]           # XML only: the actuator each dimension dK drives (default: the
//! #                          # hand's actuators in order, as many as the file's dimensions)
//! ```
//!
//! **CSV** (radians; `#` comments): a header `joint,origin,<one column per synergy>`, then one row
//! per actuator of the hand, by name, in any order. Every actuator must be named once.
//!
//! **GraspIt! eigengrasp XML**, read as GraspIt's `src/eigenGrasp.cpp` reads it: `<EigenGrasps
//! dimensions="N">`, one `<EG>` per eigengrasp with sparse `<DimVals dK="…"/>` (a missing `dK` is
//! 0; values are trimmed), each EG **normalised to unit length**; an optional `<ORIGIN>` (absent
//! or empty: the middle of each actuator's range) clamped into the ranges; an optional `<NORM>`
//! of per-dimension scales (1 by default), so `q = q₀ + norm ⊙ (Eᵀ a)`. `<EigenValue>` and
//! `<Limits>` are read past. Values are radians (GraspIt's revolute DOFs).

use faer::Mat;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use synhand_core::error::SynergyError;
use synhand_core::registry::{Plugin, Registry, SynergyContext};
use synhand_core::{HandKinematics, LinearSynergies, SynergySource};

/// Parameters of a `basis` section.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BasisParams {
    /// The basis file, relative to the config: `.csv` or GraspIt!'s eigengrasp `.xml`.
    pub file: String,
    /// The first `components` synergies (default: every one in the file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub components: Option<usize>,
    /// XML only: the actuator each dimension `dK` drives, in order (default: the hand's
    /// actuators in their order).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joints: Option<Vec<String>>,
}

/// An error in a basis file: `synergy model FILE: line N: message`.
fn err(file: &Path, line: Option<usize>, message: impl Into<String>) -> SynergyError {
    SynergyError::Model {
        file: file.to_path_buf(),
        message: match line {
            Some(l) => format!("line {l}: {}", message.into()),
            None => message.into(),
        },
    }
}

/// A basis as read: per named actuator its origin and its row of `E` (one value per synergy).
#[derive(Debug, Clone, PartialEq)]
pub struct BasisFile {
    pub rows: Vec<(String, f64, Vec<f64>)>,
}

/// Reads the CSV form.
pub fn read_csv(text: &str, file: &Path) -> Result<BasisFile, SynergyError> {
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let header = rdr
        .headers()
        .map_err(|e| err(file, e.position().map(|p| p.line() as usize), e.to_string()))?
        .clone();
    if header.get(0) != Some("joint") || header.get(1) != Some("origin") || header.len() < 3 {
        return Err(err(
            file,
            Some(1),
            format!(
                "expected the header `joint,origin,<one column per synergy>`, found `{}`",
                header.iter().collect::<Vec<_>>().join(",")
            ),
        ));
    }
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec =
            rec.map_err(|e| err(file, e.position().map(|p| p.line() as usize), e.to_string()))?;
        let line = rec.position().map(|p| p.line() as usize);
        let mut vals = Vec::with_capacity(rec.len() - 1);
        for (i, s) in rec.iter().enumerate().skip(1) {
            let v: f64 = s
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    err(
                        file,
                        line,
                        format!(
                            "column `{}`: `{s}` is not a finite number",
                            header.get(i).unwrap_or("?")
                        ),
                    )
                })?;
            vals.push(v);
        }
        let origin = vals.remove(0);
        rows.push((rec[0].to_string(), origin, vals));
    }
    if rows.is_empty() {
        return Err(err(file, None, "no rows: expected one per actuator"));
    }
    Ok(BasisFile { rows })
}

/// The line of a node in `text`.
fn line_of(doc: &roxmltree::Document<'_>, node: roxmltree::Node<'_, '_>) -> Option<usize> {
    Some(doc.text_pos_at(node.range().start).row as usize)
}

/// Sparse `<DimVals dK="v"/>` of `node` into `out` (length `n`).
fn dim_vals(
    doc: &roxmltree::Document<'_>,
    node: roxmltree::Node<'_, '_>,
    n: usize,
    file: &Path,
) -> Result<Option<Vec<f64>>, SynergyError> {
    let Some(dv) = node.children().find(|c| c.has_tag_name("DimVals")) else {
        return Ok(None);
    };
    let mut out = vec![0.0; n];
    let mut any = false;
    for a in dv.attributes() {
        let k: usize = a
            .name()
            .strip_prefix('d')
            .and_then(|k| k.parse().ok())
            .filter(|k| *k < n)
            .ok_or_else(|| {
                err(
                    file,
                    line_of(doc, dv),
                    format!(
                        "attribute `{}`: expected d0 … d{} (the file's dimensions are {n})",
                        a.name(),
                        n - 1
                    ),
                )
            })?;
        let v: f64 = a
            .value()
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| {
                err(
                    file,
                    line_of(doc, dv),
                    format!("`{}` = `{}` is not a finite number", a.name(), a.value()),
                )
            })?;
        out[k] = v;
        any = true;
    }
    Ok(any.then_some(out))
}

/// Reads GraspIt!'s eigengrasp XML onto `actuators` (one per dimension, in order), whose
/// `limits` give the default origin (their midpoints) and its clamp.
pub fn read_graspit(
    text: &str,
    file: &Path,
    actuators: &[(String, [f64; 2])],
) -> Result<BasisFile, SynergyError> {
    let doc = roxmltree::Document::parse(text)
        .map_err(|e| err(file, Some(e.pos().row as usize), format!("not XML: {e}")))?;
    let root = doc.root_element();
    if !root.has_tag_name("EigenGrasps") {
        return Err(err(
            file,
            line_of(&doc, root),
            format!("expected <EigenGrasps>, found <{}>", root.tag_name().name()),
        ));
    }
    let n: usize = root
        .attribute("dimensions")
        .and_then(|d| d.trim().parse().ok())
        .ok_or_else(|| {
            err(
                file,
                line_of(&doc, root),
                "<EigenGrasps> needs dimensions=\"N\" (the robot's number of DOFs)",
            )
        })?;
    if n != actuators.len() {
        return Err(err(
            file,
            line_of(&doc, root),
            format!(
                "dimensions=\"{n}\", but {} actuators are named for it ({:?}); give `joints` with one actuator per dimension",
                actuators.len(),
                actuators.iter().map(|a| a.0.as_str()).collect::<Vec<_>>()
            ),
        ));
    }
    let mut egs: Vec<Vec<f64>> = Vec::new();
    for eg in root.children().filter(|c| c.has_tag_name("EG")) {
        let mut v = dim_vals(&doc, eg, n, file)?.unwrap_or_else(|| vec![0.0; n]);
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm == 0.0 {
            return Err(err(
                file,
                line_of(&doc, eg),
                format!("eigengrasp {} is zero", egs.len() + 1),
            ));
        }
        v.iter_mut().for_each(|x| *x /= norm);
        egs.push(v);
    }
    if egs.is_empty() {
        return Err(err(file, line_of(&doc, root), "no <EG> eigengrasp"));
    }
    let mid: Vec<f64> = actuators
        .iter()
        .map(|(_, [lo, hi])| {
            if lo.is_finite() && hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                0.0
            }
        })
        .collect();
    let origin = match root.children().find(|c| c.has_tag_name("ORIGIN")) {
        Some(o) => dim_vals(&doc, o, n, file)?.unwrap_or(mid),
        None => mid,
    };
    let scale = match root.children().find(|c| c.has_tag_name("NORM")) {
        Some(o) => dim_vals(&doc, o, n, file)?.unwrap_or_else(|| vec![1.0; n]),
        None => vec![1.0; n],
    };
    let rows = actuators
        .iter()
        .enumerate()
        .map(|(i, (name, [lo, hi]))| {
            (
                name.clone(),
                origin[i].clamp(*lo, *hi),
                egs.iter().map(|e| scale[i] * e[i]).collect(),
            )
        })
        .collect();
    Ok(BasisFile { rows })
}

/// The basis on `hand`: its rows put in the hand's actuator order, every actuator named once.
pub fn on_hand(
    b: &BasisFile,
    hand: &dyn HandKinematics,
    components: Option<usize>,
    file: &Path,
) -> Result<LinearSynergies, SynergyError> {
    let acts = hand.actuators();
    let names: Vec<&str> = acts.iter().map(|a| a.name.as_str()).collect();
    let k_file = b.rows[0].2.len();
    let mut found: Vec<Option<&(String, f64, Vec<f64>)>> = vec![None; acts.len()];
    for r in &b.rows {
        let i = names.iter().position(|n| *n == r.0).ok_or_else(|| {
            err(
                file,
                None,
                format!(
                    "joint `{}` is not an actuator of hand `{}`; its actuators are {names:?}",
                    r.0,
                    hand.name()
                ),
            )
        })?;
        if found[i].is_some() {
            return Err(err(file, None, format!("joint `{}` is named twice", r.0)));
        }
        if r.2.len() != k_file {
            return Err(err(
                file,
                None,
                format!(
                    "joint `{}` has {} synergy values, the first row {k_file}",
                    r.0,
                    r.2.len()
                ),
            ));
        }
        found[i] = Some(r);
    }
    let missing: Vec<&str> = names
        .iter()
        .zip(&found)
        .filter(|(_, f)| f.is_none())
        .map(|(n, _)| *n)
        .collect();
    if !missing.is_empty() {
        return Err(err(
            file,
            None,
            format!(
                "hand `{}` has actuators the basis does not name: {missing:?} (give each a row; zeros hold it at its origin)",
                hand.name()
            ),
        ));
    }
    let k = components.unwrap_or(k_file);
    if k == 0 || k > k_file {
        return Err(err(
            file,
            None,
            format!("components = {k}: the file has {k_file} synergies (1 to {k_file})"),
        ));
    }
    let rows: Vec<&(String, f64, Vec<f64>)> = found.into_iter().flatten().collect();
    let basis = Mat::from_fn(rows.len(), k, |r, c| rows[r].2[c]);
    LinearSynergies::new(
        "basis",
        names.iter().map(|s| s.to_string()).collect(),
        rows.iter().map(|r| r.1).collect(),
        basis,
    )
}

/// Reads `path` (CSV or GraspIt! XML, by extension) onto `hand`.
pub fn load(
    path: &Path,
    hand: &dyn HandKinematics,
    params: &BasisParams,
) -> Result<LinearSynergies, SynergyError> {
    let text = synhand_core::output::read_input(path)
        .map_err(|e| err(path, None, format!("cannot read: {e}")))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let b = match ext.as_str() {
        "csv" => {
            if params.joints.is_some() {
                return Err(err(
                    path,
                    None,
                    "`joints` is for eigengrasp XML files: a CSV names its joints in its rows",
                ));
            }
            read_csv(&text, path)?
        }
        "xml" => {
            let acts = hand.actuators();
            let named: Vec<(String, [f64; 2])> = match &params.joints {
                None => acts.iter().map(|a| (a.name.clone(), a.limits)).collect(),
                Some(j) => j
                    .iter()
                    .map(|n| {
                        acts.iter()
                            .find(|a| &a.name == n)
                            .map(|a| (a.name.clone(), a.limits))
                            .ok_or_else(|| {
                                err(
                                    path,
                                    None,
                                    format!(
                                        "`joints` names `{n}`, which is not an actuator of hand `{}`; its actuators are {:?}",
                                        hand.name(),
                                        acts.iter().map(|a| a.name.as_str()).collect::<Vec<_>>()
                                    ),
                                )
                            })
                    })
                    .collect::<Result<_, _>>()?,
            };
            read_graspit(&text, path, &named)?
        }
        _ => {
            return Err(err(
                path,
                None,
                "expected a `.csv` basis or a GraspIt! eigengrasp `.xml` file",
            ))
        }
    };
    on_hand(&b, hand, params.components, path)
}

/// Registers `basis`.
pub struct BasisPlugin;

impl Plugin for BasisPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<BasisParams>(synhand_core::SectionKind::Synergy, "basis");
        registry.register_synergy(
            "basis",
            "a fixed linear basis and origin from a file (CSV, or GraspIt!'s eigengrasp XML), on any hand whose actuators it names",
            Box::new(|ctx: &SynergyContext<'_>| {
                let p: BasisParams = ctx.section.params()?;
                let path: PathBuf = ctx.section.resolve_path(&p.file);
                let s = load(&path, ctx.hand.as_ref(), &p)?;
                Ok(Box::new(s) as Box<dyn SynergySource>)
            }),
        );
    }
}
