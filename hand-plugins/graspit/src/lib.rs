//! # synhand-hand-graspit
//!
//! `graspit-human`: GraspIt!'s 20-DOF human hand (`HumanHand20DOF.xml`), built from the DH
//! transcription `models/human_hand/kinematics.json` (see `models/README.md`): per finger a base
//! transform, then per joint `A_i = Rz(θ_i)·Tz(d_i)·Tx(a_i)·Rx(α_i)` with
//! `θ_i = ratio·q[dof] + offset` (GraspIt's `src/joint.cpp`); joint `i` turns about z of the
//! frame before `A_i`, so in the tree its origin is the fixed part of row `i − 1` followed by
//! `Rz(offset_i)`. The fingertip reference points are the tip points read from GraspIt's meshes
//! (`tip_point_in_last_link_frame_mm`). Its actuators are GraspIt's 20 DOFs in their order
//! (`index_mcp_abduction` … `thumb_ip_flexion`), so GraspIt's eigengrasp files drive it
//! through the `basis` method with no joint table.
//!
//! The data is GPL-3.0-or-later and read at run time, not embedded:
//!
//! ```toml
//! [source]
//! hand = "graspit-human"
//! # model = "path/to/kinematics.json"   # default: this crate's models/human_hand/kinematics.json
//! ```

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use synhand_core::error::HandError;
use synhand_core::registry::{HandContext, Plugin, Registry};
use synhand_core::tree::{TreeJoint, TreeJointKind};
use synhand_core::{HandKinematics, KinematicTree, KinematicTreeBuilder, ReferencePointSpec};

/// Where the shipped model lives (read at run time: GPL data, see `models/README.md`).
pub const MODEL_PATH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/models/human_hand/kinematics.json"
);

/// The default eigengrasps of the 20-DOF hand (GraspIt's `human_eigen_cgdb.xml`).
pub const EIGENGRASPS_PATH: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/models/human_hand/eigen/human_eigen_cgdb.xml"
);

#[derive(Debug, Clone, Deserialize)]
struct Joint {
    dof: usize,
    coupling_ratio: f64,
    theta_offset_deg: f64,
    d_mm: f64,
    a_mm: f64,
    alpha_deg: f64,
    min_deg: f64,
    max_deg: f64,
}

#[derive(Debug, Clone, Deserialize)]
struct Chain {
    finger: String,
    base_transform_matrix: [[f64; 4]; 4],
    joints: Vec<Joint>,
    tip_point_in_last_link_frame_mm: [f64; 3],
}

#[derive(Debug, Clone, Deserialize)]
struct Model {
    dof_names: Vec<String>,
    chains: Vec<Chain>,
}

#[derive(Debug, Clone, Deserialize)]
struct File {
    models: std::collections::BTreeMap<String, Model>,
}

/// Parameters of a `graspit-human` section.
#[derive(Debug, Clone, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GraspitHandParams {
    /// The kinematics file (default: the shipped transcription), relative to the config.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
}

fn model_err(file: &Path, message: impl Into<String>) -> HandError {
    HandError::Model {
        file: file.to_path_buf(),
        line: None,
        message: message.into(),
    }
}

fn fixed(j: &Joint) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(j.a_mm * 1e-3, 0.0, j.d_mm * 1e-3),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), j.alpha_deg.to_radians()),
    )
}

fn rz(deg: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg.to_radians()),
    )
}

/// The human hand from the kinematics file's text.
pub fn human_hand(text: &str, file: &Path) -> Result<KinematicTree, HandError> {
    let f: File = serde_json::from_str(text).map_err(|e| model_err(file, e.to_string()))?;
    let m = f
        .models
        .get("HumanHand20DOF")
        .ok_or_else(|| model_err(file, "no `HumanHand20DOF` model"))?;
    let mut b = KinematicTreeBuilder::new("graspit-human");
    let mut tips = Vec::new();
    let mut joints: Vec<(usize, TreeJoint)> = Vec::new();
    for c in &m.chains {
        let t = c.base_transform_matrix;
        let rot = Matrix3::from_fn(|r, k| t[r][k]);
        let r = Rotation3::from_matrix_eps(&rot, 1e-12, 100, Rotation3::identity());
        // the XML gives 4 decimals: the nearest rotation is within about 1e-4 of them
        if (r.matrix() - rot).abs().max() > 1e-3 {
            return Err(model_err(
                file,
                format!("chain `{}`: the base rotation is not orthonormal", c.finger),
            ));
        }
        let base = Isometry3::from_parts(
            Translation3::new(t[0][3] * 1e-3, t[1][3] * 1e-3, t[2][3] * 1e-3),
            UnitQuaternion::from_rotation_matrix(&r),
        );
        let mut parent = "palm".to_string();
        for (i, j) in c.joints.iter().enumerate() {
            if j.coupling_ratio != 1.0 {
                return Err(model_err(
                    file,
                    format!(
                        "chain `{}` joint {i}: coupled joints (ratio {}) are not supported",
                        c.finger, j.coupling_ratio
                    ),
                ));
            }
            let name = m.dof_names.get(j.dof).ok_or_else(|| {
                model_err(
                    file,
                    format!("chain `{}` joint {i}: dof {} has no name", c.finger, j.dof),
                )
            })?;
            let child = format!("{}_link{}", c.finger, i + 1);
            let pre = if i == 0 {
                base
            } else {
                fixed(&c.joints[i - 1])
            };
            joints.push((
                j.dof,
                TreeJoint {
                    name: name.clone(),
                    kind: TreeJointKind::Revolute,
                    parent: parent.clone(),
                    child: child.clone(),
                    origin: pre * rz(j.theta_offset_deg),
                    axis: Vector3::z(),
                    limits: [j.min_deg.to_radians(), j.max_deg.to_radians()],
                    mimic: None,
                },
            ));
            parent = child;
        }
        let last = c
            .joints
            .last()
            .ok_or_else(|| model_err(file, format!("chain `{}` has no joints", c.finger)))?;
        let tip = c.tip_point_in_last_link_frame_mm;
        joints.push((
            usize::MAX,
            TreeJoint {
                name: format!("{}_tip_joint", c.finger),
                kind: TreeJointKind::Fixed,
                parent,
                child: format!("{}_tip", c.finger),
                origin: fixed(last)
                    * Isometry3::translation(tip[0] * 1e-3, tip[1] * 1e-3, tip[2] * 1e-3),
                axis: Vector3::z(),
                limits: [0.0, 0.0],
                mimic: None,
            },
        ));
        tips.push(ReferencePointSpec {
            name: Some(c.finger.clone()),
            link: format!("{}_tip", c.finger),
            offset: [0.0; 3],
        });
    }
    // actuators in GraspIt's DOF order (the eigengrasp files' d0 … d19)
    joints.sort_by_key(|(dof, _)| *dof);
    b.joints = joints.into_iter().map(|(_, j)| j).collect();
    b.reference_points = Some(tips);
    let tree = b.build()?;
    let names: Vec<&str> = tree.actuators().iter().map(|a| a.name.as_str()).collect();
    if names != m.dof_names.iter().map(|s| s.as_str()).collect::<Vec<_>>() {
        return Err(model_err(
            file,
            format!(
                "the actuators {names:?} are not the DOFs {:?} in order",
                m.dof_names
            ),
        ));
    }
    Ok(tree)
}

/// Loads the human hand from `path`.
pub fn load(path: &Path) -> Result<KinematicTree, HandError> {
    let text = synhand_core::output::read_input(path).map_err(|e| {
        model_err(
            path,
            format!("cannot read GraspIt!'s human-hand kinematics (GPL data read at run time; see hand-plugins/graspit/models/README.md): {e}"),
        )
    })?;
    human_hand(&text, path)
}

/// Registers `graspit-human`.
pub struct GraspitHandsPlugin;

impl Plugin for GraspitHandsPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<GraspitHandParams>(
            synhand_core::SectionKind::Source,
            "graspit-human",
        );
        registry.register_hand(
            "graspit-human",
            "GraspIt!'s 20-DOF human hand (DH from HumanHand20DOF.xml; its eigengrasps drive it via method = \"basis\"; GPL data read at run time)",
            Box::new(|ctx: &HandContext<'_>| {
                let p: GraspitHandParams = ctx.section.params()?;
                let path: PathBuf = match &p.model {
                    Some(m) => ctx.section.resolve_path(m),
                    None => PathBuf::from(MODEL_PATH),
                };
                Ok(Arc::new(load(&path)?) as Arc<dyn HandKinematics>)
            }),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    /// The fingertips at q = 0 and at the cgdb eigengrasp origin are the transcription's check
    /// values (computed by its own numpy script from the robot XML and GraspIt's meshes).
    #[test]
    fn fingertips_match_the_transcriptions_check_values() {
        let text = std::fs::read_to_string(MODEL_PATH).unwrap();
        let hand = human_hand(&text, Path::new(MODEL_PATH)).unwrap();
        assert_eq!(hand.n_actuators(), 20);
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let m = &v["models"]["HumanHand20DOF"];
        let mut pts = vec![Point3::origin(); 5];
        hand.reference_positions(&[0.0; 20], &mut pts).unwrap();
        for (c, p) in m["chains"].as_array().unwrap().iter().zip(&pts) {
            let want = &c["zero_config_check_mm"]["tip_point"];
            for k in 0..3 {
                let w = want[k].as_f64().unwrap() * 1e-3;
                assert!(
                    (p[k] - w).abs() < 1e-4,
                    "{} at 0: {p} vs {want}",
                    c["finger"]
                );
            }
        }
        let check = &m["eigengrasp_origin_check_mm"];
        let q: Vec<f64> = check["q_rad"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        hand.reference_positions(&q, &mut pts).unwrap();
        for (f, p) in ["index", "middle", "ring", "little", "thumb"]
            .iter()
            .zip(&pts)
        {
            let want = &check["tip_points"][f];
            for k in 0..3 {
                let w = want[k].as_f64().unwrap() * 1e-3;
                assert!((p[k] - w).abs() < 1e-4, "{f} at the origin: {p} vs {want}");
            }
        }
    }
}
