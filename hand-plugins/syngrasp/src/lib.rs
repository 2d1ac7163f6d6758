//! # synhand-hand-syngrasp
//!
//! Hands given as SynGrasp Denavit–Hartenberg tables (`models/`, see its README for provenance):
//! - `paradigmatic`: the 20-DoF paradigmatic human hand of Gabiccini et al. used by the HANDS.DVI
//!   object-based mapping (5 fingers × 4 joints), the hand the Santello synergies live on;
//! - `dlr-hit2`: the DLR/HIT II hand (5 × 4 joints, as SynGrasp models it: the last two joints of
//!   each finger independent, although the real hand couples them);
//! - `dlr-hit2-coupled`: the same model with each distal joint following its middle joint 1:1,
//!   as the real hand is built (15 actuators);
//! - `modular`: the ModHa modular hand (3 planar fingers × 3 joints).
//!
//! The DH convention is SynGrasp's (`SGDHMatrix.m`): row `[alpha, a, theta, d]`,
//! `A_i = Rz(theta)·Tz(d)·Tx(a)·Rx(alpha)`, the joint value **replaces** theta, and the fingertip is
//! the origin of the last frame. Each finger becomes a branch of a [`KinematicTree`]: joint `i`
//! rotates about z of the frame before row `i` (the base for joint 1), so its origin is the fixed
//! part `Tz(d)·Tx(a)·Rx(alpha)` of row `i − 1`. Lengths are converted from mm to metres.
//!
//! **Limits.** SynGrasp gives these hands only the placeholder `[0, π/2]` of `SGmakeHand`, which
//! its own Santello mean posture violates (thumb TM flexion 1.76 rad, TM abduction −0.98 rad).
//! synhand therefore uses `[−π, π]` for every joint of the paradigmatic hand, so that the model
//! behaves as in SynGrasp (where only `SGcloseHand` looks at limits), and keeps `[0, π/2]` for the
//! robot hands. Override per joint with `limits = { joint_name = [lower, upper] }`.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use synhand_core::error::HandError;
use synhand_core::registry::{HandContext, Plugin, Registry};
use synhand_core::tree::{TreeJoint, TreeJointKind};
use synhand_core::{
    BasePose, HandKinematics, KinematicTree, KinematicTreeBuilder, ReferencePointSpec,
};

/// One DH row, `[alpha, a, theta, d]` (a and d in mm).
#[derive(Debug, Clone, Deserialize)]
pub struct DhRow {
    pub joint: String,
    pub alpha: f64,
    pub a: f64,
    pub theta: f64,
    pub d: f64,
}

/// A finger: base transform (4×4, mm) and DH rows.
#[derive(Debug, Clone, Deserialize)]
pub struct DhFinger {
    pub name: String,
    pub base: [[f64; 4]; 4],
    pub dh: Vec<DhRow>,
}

/// Joint limits of a SynGrasp model file.
#[derive(Debug, Clone, Deserialize)]
pub struct DhLimits {
    pub lower_rad: Vec<f64>,
    pub upper_rad: Vec<f64>,
}

/// A SynGrasp hand model file (the JSON in `models/`).
#[derive(Debug, Clone, Deserialize)]
pub struct DhHandFile {
    pub name: String,
    pub joint_order: Vec<String>,
    pub fingers: Vec<DhFinger>,
    pub joint_limits: DhLimits,
}

/// A shipped SynGrasp model.
#[derive(Debug, Clone, Copy)]
pub struct ShippedDhHand {
    pub name: &'static str,
    pub description: &'static str,
    pub path: &'static str,
    pub json: &'static str,
    /// Limits to use instead of the file's placeholder (see the crate docs).
    pub limits_override: Option<[f64; 2]>,
    /// Joints that follow another joint 1:1 (`(joint, master)`), where the real hand couples
    /// them and the SynGrasp model does not; empty for SynGrasp's own models.
    pub couplings: &'static [(&'static str, &'static str)],
    /// The hand's name, where it is not the model file's.
    pub rename: Option<&'static str>,
}

/// The DLR/HIT II's coupled joints: in each finger the distal joint follows the middle joint
/// 1:1 (a steel-wire coupling in the real hand: 3 actuators per finger, 15 in all).
pub const DLR_HIT2_COUPLINGS: &[(&str, &str)] = &[
    ("thumb_J4_flex", "thumb_J3_flex"),
    ("index_J4_flex", "index_J3_flex"),
    ("middle_J4_flex", "middle_J3_flex"),
    ("ring_J4_flex", "ring_J3_flex"),
    ("little_J4_flex", "little_J3_flex"),
];

pub const SHIPPED: &[ShippedDhHand] = &[
    ShippedDhHand {
        name: "paradigmatic",
        description: "20-DoF paradigmatic human hand (SynGrasp DH model; Gabiccini et al. 2011)",
        path: "hand-plugins/syngrasp/models/paradigmatic_hand.json",
        json: include_str!("../models/paradigmatic_hand.json"),
        limits_override: Some([-std::f64::consts::PI, std::f64::consts::PI]),
        couplings: &[],
        rename: None,
    },
    ShippedDhHand {
        name: "dlr-hit2",
        description: "DLR/HIT II hand as SynGrasp models it (DH, 20 joints; placeholder limits [0, pi/2])",
        path: "hand-plugins/syngrasp/models/dlr_hit2_hand.json",
        json: include_str!("../models/dlr_hit2_hand.json"),
        limits_override: None,
        couplings: &[],
        rename: None,
    },
    ShippedDhHand {
        name: "dlr-hit2-coupled",
        description: "DLR/HIT II hand as built: SynGrasp's DH model with each distal joint coupled 1:1 to its middle joint (15 actuators; placeholder limits [0, pi/2])",
        path: "hand-plugins/syngrasp/models/dlr_hit2_hand.json",
        json: include_str!("../models/dlr_hit2_hand.json"),
        limits_override: None,
        couplings: DLR_HIT2_COUPLINGS,
        rename: Some("DLR/HIT II hand (SynGrasp's DH model, distal joints coupled 1:1: 15 actuators)"),
    },
    ShippedDhHand {
        name: "modular",
        description: "ModHa modular hand, 3 planar fingers x 3 joints (SynGrasp DH model; placeholder limits [0, pi/2])",
        path: "hand-plugins/syngrasp/models/modular_hand.json",
        json: include_str!("../models/modular_hand.json"),
        limits_override: None,
        couplings: &[],
        rename: None,
    },
];

/// Parameters of a SynGrasp hand section.
#[derive(Debug, Clone, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DhHandParams {
    /// Reference points; the fingertips (`<finger>_tip`) when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_points: Option<Vec<ReferencePointSpec>>,
    /// Pose of the model's frame in the hand's base frame.
    #[serde(default)]
    pub base: BasePose,
    /// Per-joint limit overrides, radians (over `ranges`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub limits: BTreeMap<String, [f64; 2]>,
    /// The paradigmatic hand's joint ranges: `"open"` (±π, the default: SynGrasp's own Santello
    /// mean posture lies outside Table 2 on six joints) or `"hands-dvi-table2"` (HANDS.DVI
    /// Table 2, [`TABLE2_DEG`]).
    #[serde(default, skip_serializing_if = "Ranges::is_default")]
    pub ranges: Ranges,
    /// The hand's open posture (what a program's `open` aims at): joint name → radians; the
    /// others at 0 (flat: every SynGrasp hand is extended at 0), clamped into their limits.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub open: BTreeMap<String, f64>,
}

/// Which ranges a SynGrasp hand's joints take (see [`DhHandParams::ranges`]).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "kebab-case")]
pub enum Ranges {
    /// The shipped defaults (±π on the paradigmatic hand, `[0, π/2]` on the robot hands).
    #[default]
    Open,
    /// HANDS.DVI Table 2 ("allowed ranges for the joint angle variables"), paradigmatic hand only.
    HandsDviTable2,
}

impl Ranges {
    fn is_default(&self) -> bool {
        *self == Ranges::Open
    }
}

/// HANDS.DVI Table 2's joint ranges, degrees, as the paradigmatic hand's joints take them: per
/// finger the MCP flexion (the table's q1), abduction (q2), PIP (q3) and DIP (q4); the thumb's
/// rotation (q1) is `thumb_TM_flex`, its abduction (q2) `thumb_TM_abd`, then MCP (q3) and IP
/// (q4), whose flexion the table gives as negative. The assignment of the thumb's columns is
/// ours (the paper names TR, TA, TM, TI; SynGrasp's rows carry no names): it is the one under
/// which SynGrasp's Santello mean posture is nearest to inside. Even so that posture lies
/// outside on six joints: thumb TM flexion 100.8° (table ≤ 80°), TM abduction −56.3° (≥ −55°),
/// IP 5.2° (≤ 0°), index abduction 26.0° (≤ 15°), ring −12.8° (≥ −10°), little −30.3° (≥ −12°).
pub const TABLE2_DEG: [(&str, [f64; 2]); 20] = [
    ("thumb_TM_abd", [-55.0, 0.0]),
    ("thumb_TM_flex", [-10.0, 80.0]),
    ("thumb_MCP_flex", [-55.0, 0.0]),
    ("thumb_IP_flex", [-40.0, 0.0]),
    ("index_MCP_abd", [-15.0, 15.0]),
    ("index_MCP_flex", [0.0, 90.0]),
    ("index_PIP_flex", [0.0, 110.0]),
    ("index_DIP_flex", [0.0, 90.0]),
    ("middle_MCP_abd", [-12.0, 12.0]),
    ("middle_MCP_flex", [0.0, 90.0]),
    ("middle_PIP_flex", [0.0, 110.0]),
    ("middle_DIP_flex", [0.0, 90.0]),
    ("ring_MCP_abd", [-10.0, 10.0]),
    ("ring_MCP_flex", [0.0, 90.0]),
    ("ring_PIP_flex", [0.0, 110.0]),
    ("ring_DIP_flex", [0.0, 90.0]),
    ("little_MCP_abd", [-12.0, 12.0]),
    ("little_MCP_flex", [0.0, 90.0]),
    ("little_PIP_flex", [0.0, 110.0]),
    ("little_DIP_flex", [0.0, 90.0]),
];

fn model_err(file: &Path, message: impl Into<String>) -> HandError {
    HandError::Model {
        file: file.to_path_buf(),
        line: None,
        message: message.into(),
    }
}

/// The fixed part of a DH row, `Tz(d)·Tx(a)·Rx(alpha)`, with lengths converted from mm to m.
fn dh_fixed(r: &DhRow) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, r.d * 1e-3),
        UnitQuaternion::identity(),
    ) * Isometry3::from_parts(
        Translation3::new(r.a * 1e-3, 0.0, 0.0),
        UnitQuaternion::identity(),
    ) * Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), r.alpha),
    )
}

/// Builds the kinematic tree of a SynGrasp model file.
pub fn tree_from_dh(
    file: &DhHandFile,
    origin: &Path,
    default_limits: Option<[f64; 2]>,
    params: &DhHandParams,
) -> Result<KinematicTree, HandError> {
    let tree = builder_from_dh(file, origin, default_limits, params)?.build()?;
    // SynGrasp's joint order is the model's: check that the tree kept it.
    let names: Vec<&str> = tree.actuators().iter().map(|a| a.name.as_str()).collect();
    if names
        != file
            .joint_order
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
    {
        return Err(model_err(
            origin,
            "the DH rows are not in joint_order's order",
        ));
    }
    Ok(tree)
}

/// The shipped paradigmatic hand's DH model file (for hands built on its geometry).
pub fn paradigmatic_file() -> Result<DhHandFile, HandError> {
    let h = &SHIPPED[0];
    serde_json::from_str::<DhHandFile>(h.json)
        .map_err(|e| model_err(Path::new(h.path), e.to_string()))
}

/// The paradigmatic hand's tree, not yet built (SynGrasp's ±π placeholder limits, no `ranges`):
/// the links other hands' approximate geometry is laid on (the Xu and CyberGlove hands).
pub fn paradigmatic_builder() -> Result<KinematicTreeBuilder, HandError> {
    builder_from_dh(
        &paradigmatic_file()?,
        Path::new(SHIPPED[0].path),
        None,
        &Default::default(),
    )
}

/// The tree builder of a SynGrasp model file, before it is built: for hands that take a
/// SynGrasp hand's geometry with their own joints (the Xu hand).
pub fn builder_from_dh(
    file: &DhHandFile,
    origin: &Path,
    default_limits: Option<[f64; 2]>,
    params: &DhHandParams,
) -> Result<KinematicTreeBuilder, HandError> {
    let n = file.joint_order.len();
    if file.joint_limits.lower_rad.len() != n || file.joint_limits.upper_rad.len() != n {
        return Err(model_err(
            origin,
            format!("joint_limits must have {n} values each (one per joint in joint_order)"),
        ));
    }
    let mut b = KinematicTreeBuilder::new(file.name.clone());
    b.base = params.base.isometry();
    b.open = params.open.clone();
    b.reference_points = Some(params.reference_points.clone().unwrap_or_else(|| {
        file.fingers
            .iter()
            .map(|f| ReferencePointSpec {
                name: Some(f.name.clone()),
                link: format!("{}_tip", f.name),
                offset: [0.0; 3],
            })
            .collect()
    }));
    let table2: BTreeMap<&str, [f64; 2]> = match params.ranges {
        Ranges::Open => BTreeMap::new(),
        Ranges::HandsDviTable2 => {
            if TABLE2_DEG
                .iter()
                .any(|(j, _)| !file.joint_order.iter().any(|n| n == j))
            {
                return Err(model_err(
                    origin,
                    "`ranges = \"hands-dvi-table2\"` is for the paradigmatic hand (HANDS.DVI Table 2 names its joints)",
                ));
            }
            TABLE2_DEG
                .iter()
                .map(|(j, [lo, hi])| (*j, [lo.to_radians(), hi.to_radians()]))
                .collect()
        }
    };
    for (k, _) in params.limits.iter() {
        if !file.joint_order.contains(k) {
            return Err(model_err(
                origin,
                format!(
                    "`limits` names joint `{k}`, which the model does not have; joints are {:?}",
                    file.joint_order
                ),
            ));
        }
    }
    for f in &file.fingers {
        let m = Matrix3::from_fn(|r, c| f.base[r][c]);
        let rot = Rotation3::from_matrix_eps(&m, 1e-12, 100, Rotation3::identity());
        if (rot.matrix() - m).abs().max() > 1e-5 {
            return Err(model_err(
                origin,
                format!("finger `{}`: the base rotation is not orthonormal", f.name),
            ));
        }
        let base = Isometry3::from_parts(
            Translation3::new(
                f.base[0][3] * 1e-3,
                f.base[1][3] * 1e-3,
                f.base[2][3] * 1e-3,
            ),
            UnitQuaternion::from_rotation_matrix(&rot),
        );
        if f.dh.is_empty() {
            return Err(model_err(
                origin,
                format!("finger `{}` has no DH rows", f.name),
            ));
        }
        let mut parent = "palm".to_string();
        for (i, row) in f.dh.iter().enumerate() {
            let ji = file
                .joint_order
                .iter()
                .position(|j| *j == row.joint)
                .ok_or_else(|| {
                    model_err(
                        origin,
                        format!(
                            "DH row names joint `{}`, which is not in joint_order",
                            row.joint
                        ),
                    )
                })?;
            let limits = params
                .limits
                .get(&row.joint)
                .copied()
                .or_else(|| table2.get(row.joint.as_str()).copied())
                .or(default_limits)
                .unwrap_or([
                    file.joint_limits.lower_rad[ji],
                    file.joint_limits.upper_rad[ji],
                ]);
            let child = format!("{}_link{}", f.name, i + 1);
            b.joints.push(TreeJoint {
                name: row.joint.clone(),
                kind: TreeJointKind::Revolute,
                parent: parent.clone(),
                child: child.clone(),
                origin: if i == 0 { base } else { dh_fixed(&f.dh[i - 1]) },
                axis: Vector3::z(),
                limits,
                mimic: None,
            });
            parent = child;
        }
        b.joints.push(TreeJoint {
            name: format!("{}_tip_joint", f.name),
            kind: TreeJointKind::Fixed,
            parent,
            child: format!("{}_tip", f.name),
            origin: dh_fixed(f.dh.last().unwrap()),
            axis: Vector3::z(),
            limits: [0.0, 0.0],
            mimic: None,
        });
    }
    Ok(b)
}

/// Loads a shipped model by name.
pub fn shipped(name: &str, params: &DhHandParams) -> Option<Result<KinematicTree, HandError>> {
    let h = SHIPPED.iter().find(|h| h.name == name)?;
    Some(
        serde_json::from_str::<DhHandFile>(h.json)
            .map_err(|e| model_err(Path::new(h.path), e.to_string()))
            .and_then(|f| {
                if h.couplings.is_empty() && h.rename.is_none() {
                    return tree_from_dh(&f, Path::new(h.path), h.limits_override, params);
                }
                let mut b = builder_from_dh(&f, Path::new(h.path), h.limits_override, params)?;
                if let Some(n) = h.rename {
                    b.name = n.to_string();
                }
                for j in b.joints.iter_mut() {
                    if let Some((_, master)) = h.couplings.iter().find(|(c, _)| *c == j.name) {
                        j.mimic = Some(synhand_core::tree::Mimic {
                            joint: master.to_string(),
                            multiplier: 1.0,
                            offset: 0.0,
                        });
                    }
                }
                b.build()
            }),
    )
}

/// Registers the shipped SynGrasp hands.
pub struct SynGraspHandsPlugin;

impl Plugin for SynGraspHandsPlugin {
    fn build(&self, registry: &mut Registry) {
        for h in SHIPPED {
            let name = h.name;
            registry.describe_params::<DhHandParams>(synhand_core::SectionKind::Source, name);
            registry.register_hand(
                name,
                h.description,
                Box::new(move |ctx: &HandContext<'_>| {
                    let p: DhHandParams = ctx.section.params()?;
                    let t = shipped(name, &p)
                        .ok_or_else(|| ctx.section.name_error("not a shipped SynGrasp hand"))??;
                    Ok(Arc::new(t) as Arc<dyn HandKinematics>)
                }),
            );
        }
        registry.register_dataset(synhand_core::registry::Dataset {
            name: "feix-paradigmatic".into(),
            description: "the 33 Feix taxonomy grasps on the paradigmatic hand (generated from the muscle model on Shadow by IK; radians)".into(),
            hand: PARADIGMATIC_NAME.into(),
            unit: synhand_core::AngleUnit::Rad,
            csv: FEIX_PARADIGMATIC,
            origin: "hand-plugins/syngrasp/data/feix_taxonomy_paradigmatic.csv",
            carry_from: Some("paradigmatic"),
        });
    }
}

/// The 33 Feix taxonomy grasps on the paradigmatic hand, radians (see `data/README.md`).
pub const FEIX_PARADIGMATIC: &str = include_str!("../data/feix_taxonomy_paradigmatic.csv");

/// The name the paradigmatic hand reports (its model's `name`), which its datasets name.
pub const PARADIGMATIC_NAME: &str = "SynGrasp paradigmatic human hand (20 DoF)";

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn paradigmatic_fingertips_at_zero_match_syngrasp() {
        // fingertips_at_q0_mm of paradigmatic_hand.json, computed by SynGrasp under Octave
        let expected = [
            [-37.0, 95.0, 0.0],
            [-24.0, 155.0, 0.0],
            [-8.0, 165.0, 0.0],
            [8.0, 155.0, 0.0],
            [24.0, 135.0, 0.0],
        ];
        let t = shipped("paradigmatic", &DhHandParams::default())
            .unwrap()
            .unwrap();
        assert_eq!(t.n_actuators(), 20);
        let mut p = vec![Point3::origin(); 5];
        t.reference_positions(&[0.0; 20], &mut p).unwrap();
        for (pi, e) in p.iter().zip(expected) {
            for k in 0..3 {
                assert!((pi[k] - e[k] * 1e-3).abs() < 1e-12, "{pi:?} vs {e:?}");
            }
        }
    }

    #[test]
    fn all_shipped_models_load() {
        for h in SHIPPED {
            let t = shipped(h.name, &DhHandParams::default()).unwrap().unwrap();
            assert!(t.n_actuators() >= 9, "{}", h.name);
            assert!(!t.reference_points().is_empty());
        }
    }
}
