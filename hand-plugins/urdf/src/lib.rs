//! # synhand-hand-urdf
//!
//! A generic URDF hand (read with urdf-rs, kinematics by synhand's own allocation-free
//! [`KinematicTree`]) and the robot hands shipped with synhand.
//!
//! What it handles:
//! - revolute, continuous, prismatic and fixed joints (floating, planar and spherical are errors);
//! - `<mimic>` joints, also when the master is declared after its mimic, and chains of mimics;
//! - limits (a revolute or prismatic joint without `<limit>` is an error naming its line: urdf-rs
//!   would silently read it as lower = upper = 0 and freeze the joint);
//! - axes that are not exactly unit length (normalised);
//! - reference points from config, or the fingertips by default
//!   ([`KinematicTree::default_fingertips`]).
//!
//! Meshes are never read: kinematics needs none.
//!
//! Config:
//! ```toml
//! [target]
//! hand = "urdf"                       # or a shipped hand: "allegro", "leap", "shadow", ...
//! urdf = "path/to/hand.urdf"          # relative to the config file
//! reference_points = [ { link = "link_3.0_tip", offset = [0, 0, 0.01] } ]   # optional
//! base = { xyz = [0, 0, 0], rpy = [0, 0, 0] }                               # optional
//! ```

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use synhand_core::error::{Error, HandError};
use synhand_core::registry::{HandContext, Plugin, Registry};
use synhand_core::tree::{pose_xyz_rpy, Mimic, TreeJoint, TreeJointKind};
use synhand_core::{
    BasePose, HandKinematics, KinematicTree, KinematicTreeBuilder, ReferencePointSpec,
};

/// A robot hand model shipped with synhand.
#[derive(Debug, Clone, Copy)]
pub struct ShippedHand {
    /// The name used in config (`hand = "allegro"`).
    pub name: &'static str,
    pub description: &'static str,
    /// Path of the URDF inside this crate.
    pub path: &'static str,
    pub urdf: &'static str,
}

/// The shipped URDF hands (from dex-urdf; see `models/README.md` for provenance and licences).
pub const SHIPPED: &[ShippedHand] = &[
    ShippedHand {
        name: "allegro",
        description: "Wonik Allegro hand, right (URDF, 16 DoF; BSD)",
        path: "hand-plugins/urdf/models/allegro/allegro_hand_right.urdf",
        urdf: include_str!("../models/allegro/allegro_hand_right.urdf"),
    },
    ShippedHand {
        name: "leap",
        description: "LEAP hand, right (URDF, 16 DoF; MIT)",
        path: "hand-plugins/urdf/models/leap/leap_hand_right.urdf",
        urdf: include_str!("../models/leap/leap_hand_right.urdf"),
    },
    ShippedHand {
        name: "shadow",
        description:
            "Shadow Dexterous Hand, right, with forearm and wrist (URDF, 24 DoF; Apache-2.0)",
        path: "hand-plugins/urdf/models/shadow/shadow_hand_right.urdf",
        urdf: include_str!("../models/shadow/shadow_hand_right.urdf"),
    },
    ShippedHand {
        name: "dclaw",
        description: "ROBEL D'Claw gripper (URDF, 9 DoF; Apache-2.0)",
        path: "hand-plugins/urdf/models/dclaw/dclaw_gripper.urdf",
        urdf: include_str!("../models/dclaw/dclaw_gripper.urdf"),
    },
    ShippedHand {
        name: "dexmart",
        description: "DEXMART-like hand (URDF written for synhand, 15 DoF, Eq. 1-2 ranges; distal = medial by the passive tendon)",
        path: "hand-plugins/urdf/models/dexmart/dexmart_like.urdf",
        urdf: include_str!("../models/dexmart/dexmart_like.urdf"),
    },
    ShippedHand {
        name: "barrett",
        description: "BarrettHand BH8 (URDF, 8 joints as modelled, no couplings; BSD)",
        path: "hand-plugins/urdf/models/barrett/bhand_model_glb.urdf",
        urdf: include_str!("../models/barrett/bhand_model_glb.urdf"),
    },
];

/// Parameters of a URDF hand section.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UrdfHandParams {
    /// The URDF file (only for `hand = "urdf"`), relative to the config file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<String>,
    /// Reference points; the fingertips when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_points: Option<Vec<ReferencePointSpec>>,
    /// Pose of the URDF root link in the hand's base frame.
    #[serde(default)]
    pub base: BasePose,
}

fn model_err(file: &Path, line: Option<usize>, message: impl Into<String>) -> HandError {
    HandError::Model {
        file: file.to_path_buf(),
        line,
        message: message.into(),
    }
}

/// The line of `<joint name="NAME"` in the text, and whether that element holds a `<limit`.
fn joint_element(text: &str, name: &str) -> (Option<usize>, bool) {
    for pat in [format!("name=\"{name}\""), format!("name='{name}'")] {
        let mut from = 0;
        while let Some(rel) = text[from..].find(&pat) {
            let at = from + rel;
            from = at + pat.len();
            let open = match text[..at].rfind('<') {
                Some(o) => o,
                None => continue,
            };
            if !text[open..].starts_with("<joint") {
                continue;
            }
            let line = text[..open].matches('\n').count() + 1;
            let rest = &text[open..];
            let head_end = rest.find('>').unwrap_or(rest.len());
            if rest[..head_end].ends_with('/') {
                return (Some(line), false);
            }
            let end = rest.find("</joint").unwrap_or(rest.len());
            return (Some(line), rest[..end].contains("<limit"));
        }
    }
    (None, false)
}

/// Reads a URDF text into a kinematic tree.
pub fn tree_from_urdf(
    text: &str,
    file: &Path,
    params: &UrdfHandParams,
) -> Result<KinematicTree, HandError> {
    let robot = urdf_rs::read_from_string(text)
        .map_err(|e| model_err(file, None, format!("not a readable URDF: {e}")))?;
    let mut b = KinematicTreeBuilder::new(robot.name.clone());
    b.base = params.base.isometry();
    b.reference_points = params.reference_points.clone();
    if robot.joints.is_empty() {
        return Err(model_err(
            file,
            None,
            format!("robot `{}` has no joints", robot.name),
        ));
    }
    b.collision_radii = collision_radii(&robot);
    for j in &robot.joints {
        let (line, has_limit) = joint_element(text, &j.name);
        let kind = match j.joint_type {
            urdf_rs::JointType::Fixed => TreeJointKind::Fixed,
            urdf_rs::JointType::Revolute => TreeJointKind::Revolute,
            urdf_rs::JointType::Continuous => TreeJointKind::Continuous,
            urdf_rs::JointType::Prismatic => TreeJointKind::Prismatic,
            ref other => {
                return Err(model_err(
                    file,
                    line,
                    format!("joint `{}` has type {other:?}; a hand supports revolute, continuous, prismatic and fixed joints", j.name),
                ))
            }
        };
        if matches!(kind, TreeJointKind::Revolute | TreeJointKind::Prismatic) && !has_limit {
            return Err(model_err(
                file,
                line,
                format!(
                    "joint `{}` ({:?}) has no <limit>: URDF requires one for revolute and prismatic joints (use type=\"continuous\" for an unbounded revolute joint)",
                    j.name, j.joint_type
                ),
            ));
        }
        let mimic = j.mimic.as_ref().map(|m| Mimic {
            joint: m.joint.clone(),
            multiplier: m.multiplier.unwrap_or(1.0),
            offset: m.offset.unwrap_or(0.0),
        });
        if kind != TreeJointKind::Fixed && has_limit && j.limit.effort > 0.0 {
            b.efforts.insert(j.name.clone(), j.limit.effort);
        }
        b.joints.push(TreeJoint {
            name: j.name.clone(),
            kind,
            parent: j.parent.link.clone(),
            child: j.child.link.clone(),
            origin: pose_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0),
            axis: nalgebra::Vector3::from(j.axis.xyz.0),
            limits: [j.limit.lower, j.limit.upper],
            mimic,
        });
    }
    b.build().map_err(|e| match e {
        HandError::Invalid { message, .. } => model_err(file, None, message),
        other => other,
    })
}

/// The capsule radius of each link with round collision geometry: the largest radius of its
/// `<cylinder>`, `<capsule>` and `<sphere>` elements (boxes and meshes give none, and the
/// contact simulation falls back to a neighbouring link's radius).
fn collision_radii(robot: &urdf_rs::Robot) -> std::collections::BTreeMap<String, f64> {
    robot
        .links
        .iter()
        .filter_map(|l| {
            l.collision
                .iter()
                .filter_map(|c| match c.geometry {
                    urdf_rs::Geometry::Cylinder { radius, .. }
                    | urdf_rs::Geometry::Capsule { radius, .. }
                    | urdf_rs::Geometry::Sphere { radius } => Some(radius),
                    _ => None,
                })
                .filter(|r| r.is_finite() && *r > 0.0)
                .fold(None, |m: Option<f64>, r| Some(m.map_or(r, |m| m.max(r))))
                .map(|r| (l.name.clone(), r))
        })
        .collect()
}

/// Loads a URDF hand from a file.
pub fn load_urdf(path: &Path, params: &UrdfHandParams) -> Result<KinematicTree, HandError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| model_err(path, None, format!("cannot read the URDF: {e}")))?;
    tree_from_urdf(&text, path, params)
}

/// Loads a shipped hand by name.
pub fn shipped(name: &str, params: &UrdfHandParams) -> Option<Result<KinematicTree, HandError>> {
    SHIPPED
        .iter()
        .find(|h| h.name == name)
        .map(|h| tree_from_urdf(h.urdf, Path::new(h.path), params))
}

/// Registers `urdf` and every shipped hand.
pub struct UrdfHandsPlugin;

impl Plugin for UrdfHandsPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.register_hand(
            "urdf",
            "any URDF hand: `urdf = \"path\"` (reference points and base optional)",
            Box::new(|ctx: &HandContext<'_>| {
                let p: UrdfHandParams = ctx.section.params()?;
                let Some(path) = &p.urdf else {
                    return Err(ctx
                        .section
                        .error("urdf", "missing field `urdf`: the path of the URDF file")
                        .into());
                };
                let path: PathBuf = ctx.section.resolve_path(path);
                let t = load_urdf(&path, &p)?;
                Ok(Arc::new(t) as Arc<dyn HandKinematics>)
            }),
        );
        for h in SHIPPED {
            let name = h.name;
            registry.register_hand(
                name,
                h.description,
                Box::new(move |ctx: &HandContext<'_>| {
                    let p: UrdfHandParams = ctx.section.params()?;
                    if p.urdf.is_some() {
                        return Err(ctx
                            .section
                            .error("urdf", format!("`{name}` is a shipped hand; give `urdf` only with hand = \"urdf\""))
                            .into());
                    }
                    let t = shipped(name, &p).expect("registered from SHIPPED")?;
                    Ok::<_, Error>(Arc::new(t) as Arc<dyn HandKinematics>)
                }),
            );
        }
    }
}
