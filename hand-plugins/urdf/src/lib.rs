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
//! Meshes are never read: kinematics needs none. Those that exist on disk (STL, OBJ) are named
//! to viewers ([`HandKinematics::link_meshes`]).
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
use std::collections::BTreeMap;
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
    /// The hand's declared open posture where it is not every actuator at 0 (clamped): actuator
    /// name → value, radians. A config's `open` overrides it per actuator.
    pub open: &'static [(&'static str, f64)],
}

/// The shipped URDF hands (from dex-urdf; see `models/README.md` for provenance and licences).
pub const SHIPPED: &[ShippedHand] = &[
    ShippedHand {
        name: "allegro",
        description: "Wonik Allegro hand, right (URDF, 16 DoF; BSD)",
        path: "hand-plugins/urdf/models/allegro/allegro_hand_right.urdf",
        urdf: include_str!("../models/allegro/allegro_hand_right.urdf"),
        // the thumb's rotation cannot reach 0: at its lower limit it lies beside the palm
        open: &[("joint_12.0", 0.263)],
    },
    ShippedHand {
        name: "leap",
        description: "LEAP hand, right (URDF, 16 DoF; MIT)",
        path: "hand-plugins/urdf/models/leap/leap_hand_right.urdf",
        urdf: include_str!("../models/leap/leap_hand_right.urdf"),
        open: &[],
    },
    ShippedHand {
        name: "shadow",
        description:
            "Shadow Dexterous Hand, right, with forearm and wrist (URDF, 24 DoF; Apache-2.0)",
        path: "hand-plugins/urdf/models/shadow/shadow_hand_right.urdf",
        urdf: include_str!("../models/shadow/shadow_hand_right.urdf"),
        // the thumb abducted (THJ4, palmar abduction, [0, 1.22] rad) to half its range
        open: &[("THJ4", 0.61)],
    },
    ShippedHand {
        name: "dclaw",
        description: "ROBEL D'Claw gripper (URDF, 9 DoF; Apache-2.0)",
        path: "hand-plugins/urdf/models/dclaw/dclaw_gripper.urdf",
        urdf: include_str!("../models/dclaw/dclaw_gripper.urdf"),
        open: &[],
    },
    ShippedHand {
        name: "dexmart",
        description: "DEXMART-like hand (URDF written for synhand, 15 DoF, Eq. 1-2 ranges; distal = medial by the passive tendon)",
        path: "hand-plugins/urdf/models/dexmart/dexmart_like.urdf",
        urdf: include_str!("../models/dexmart/dexmart_like.urdf"),
        open: &[],
    },
    ShippedHand {
        name: "barrett",
        description: "BarrettHand BH8 (URDF, 8 joints as modelled, no couplings; BSD)",
        path: "hand-plugins/urdf/models/barrett/bhand_model_glb.urdf",
        urdf: include_str!("../models/barrett/bhand_model_glb.urdf"),
        open: &[],
    },
];

/// Parameters of a URDF hand section.
#[derive(Debug, Clone, Default, Serialize, Deserialize, schemars::JsonSchema)]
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
    /// The hand's open posture (what a program's `open` aims at): actuator name → value,
    /// radians (metres if prismatic), each within its limits; actuators not named keep the
    /// shipped hand's declaration, else 0 clamped into their limits.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub open: BTreeMap<String, f64>,
}

fn model_err(file: &Path, line: Option<usize>, message: impl Into<String>) -> HandError {
    HandError::Model {
        file: file.to_path_buf(),
        line,
        message: message.into(),
    }
}

/// The deepest element nesting a URDF may have. A hand's URDF nests about 5 deep
/// (`robot/link/collision/geometry/mesh`); urdf-rs's readers recurse once per level, so a
/// document nested thousands deep would overflow the stack and abort the process.
pub const MAX_XML_DEPTH: usize = 64;

/// Each `<joint>` of the robot: its line, and whether it has a `<limit>` child element.
struct JointElements(std::collections::HashMap<String, (usize, bool)>);

/// Reads the document as XML (roxmltree, which does not recurse) and checks what urdf-rs
/// would get wrong or crash on: nesting deeper than [`MAX_XML_DEPTH`], and per joint whether
/// it has a real `<limit>` element (not one in a comment, attributes with any spacing,
/// entities decoded). Linear in the document's size.
fn joint_elements(text: &str, file: &Path) -> Result<JointElements, HandError> {
    // XML parsers (roxmltree's included) recurse on nesting: bound it before any of them runs.
    if let Some((depth, line)) = too_deep(text, MAX_XML_DEPTH) {
        return Err(model_err(
            file,
            Some(line),
            format!(
                "elements nested {depth} deep; a URDF nests a few levels (at most {MAX_XML_DEPTH} are read)"
            ),
        ));
    }
    let opt = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    let doc = roxmltree::Document::parse_with_options(text, opt).map_err(|e| {
        let p = e.pos();
        model_err(
            file,
            Some(p.row as usize),
            format!("not well-formed XML: {e}"),
        )
    })?;
    // Lines by binary search over the line starts (roxmltree's text_pos_at rescans the text
    // from the start each time, which made loading quadratic).
    let starts: Vec<usize> = std::iter::once(0)
        .chain(text.match_indices('\n').map(|(i, _)| i + 1))
        .collect();
    let line = |n: roxmltree::Node| starts.partition_point(|&s| s <= n.range().start);
    // Depth of every node, from its parent's (document order visits parents first).
    let mut depth = vec![0usize; doc.descendants().count() + 1];
    for n in doc.descendants() {
        let d = n
            .parent()
            .map(|p| depth[p.id().get_usize()] + 1)
            .unwrap_or(0);
        depth[n.id().get_usize()] = d;
        if d > MAX_XML_DEPTH {
            return Err(model_err(
                file,
                Some(line(n)),
                format!(
                    "elements nested {d} deep; a URDF nests a few levels (at most {MAX_XML_DEPTH} are read)"
                ),
            ));
        }
    }
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(model_err(
            file,
            Some(line(root)),
            format!(
                "the root element is <{}>; a URDF's is <robot>",
                root.tag_name().name()
            ),
        ));
    }
    let mut joints = std::collections::HashMap::new();
    for j in root.children().filter(|n| n.has_tag_name("joint")) {
        if let Some(name) = j.attribute("name") {
            let has_limit = j.children().any(|c| c.has_tag_name("limit"));
            joints
                .entry(name.to_string())
                .or_insert((line(j), has_limit));
        }
    }
    Ok(JointElements(joints))
}

/// The first element nested deeper than `max`, as (depth, line): a lexical scan that skips
/// comments, CDATA, processing instructions, the DOCTYPE and quoted attribute values, so it
/// counts only real elements. Linear, without recursion.
fn too_deep(text: &str, max: usize) -> Option<(usize, usize)> {
    let b = text.as_bytes();
    let find = |from: usize, pat: &[u8]| -> usize {
        b[from..]
            .windows(pat.len())
            .position(|w| w == pat)
            .map(|p| from + p + pat.len())
            .unwrap_or(b.len())
    };
    let (mut i, mut depth) = (0usize, 0usize);
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = find(i + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = find(i + 9, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = find(i + 2, b"?>");
        } else if rest.starts_with(b"<!") {
            // DOCTYPE, with an optional internal subset in brackets.
            let gt = find(i + 2, b">");
            let br = b[i..gt].iter().position(|&c| c == b'[');
            i = if br.is_some() {
                find(i, b"]>").max(gt)
            } else {
                gt
            };
        } else {
            let closing = rest.get(1) == Some(&b'/');
            // To the end of the tag, outside quoted values.
            let mut j = i + 1;
            let mut quote = 0u8;
            while j < b.len() {
                let c = b[j];
                if quote != 0 {
                    if c == quote {
                        quote = 0;
                    }
                } else if c == b'"' || c == b'\'' {
                    quote = c;
                } else if c == b'>' {
                    break;
                }
                j += 1;
            }
            let self_closing = j > i && b[j - 1] == b'/';
            if closing {
                depth = depth.saturating_sub(1);
            } else if !self_closing {
                depth += 1;
                if depth > max {
                    let line = b[..i].iter().filter(|&&c| c == b'\n').count() + 1;
                    return Some((depth, line));
                }
            }
            i = j + 1;
        }
    }
    None
}

impl JointElements {
    fn get(&self, name: &str) -> (Option<usize>, bool) {
        match self.0.get(name) {
            Some(&(l, lim)) => (Some(l), lim),
            None => (None, false),
        }
    }
}

/// Reads a URDF text into a kinematic tree.
pub fn tree_from_urdf(
    text: &str,
    file: &Path,
    params: &UrdfHandParams,
) -> Result<KinematicTree, HandError> {
    let elements = joint_elements(text, file)?;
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
    b.meshes = visual_meshes(&robot, file);
    b.open = params.open.clone();
    for j in &robot.joints {
        let (line, has_limit) = elements.get(&j.name);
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

/// Where a URDF's mesh `filename` is on disk, if it is: `package://<package>/<path>` and
/// `file://` names, and plain paths relative to the URDF's folder. A `package://` name is looked
/// for as `<path>` in the URDF's folder and in each folder above it, also under `<package>/`
/// (a ROS package tree), since no ROS package index is consulted.
fn resolve_mesh(filename: &str, urdf: &Path) -> Option<PathBuf> {
    let dir = urdf.parent().unwrap_or(Path::new("."));
    if let Some(rest) = filename.strip_prefix("package://") {
        let (package, path) = rest.split_once('/')?;
        return dir
            .ancestors()
            .flat_map(|d| [d.join(path), d.join(package).join(path)])
            .find(|p| p.is_file());
    }
    let path = filename.strip_prefix("file://").unwrap_or(filename);
    let p = Path::new(path);
    let p = if p.is_absolute() {
        p.to_path_buf()
    } else {
        dir.join(p)
    };
    p.is_file().then_some(p)
}

/// The links' visual meshes that exist on disk in a format the viewer draws (STL, OBJ). Meshes
/// are only named here, never read: kinematics needs none.
fn visual_meshes(robot: &urdf_rs::Robot, urdf: &Path) -> Vec<synhand_core::LinkMesh> {
    let mut out = Vec::new();
    for l in &robot.links {
        for v in &l.visual {
            let urdf_rs::Geometry::Mesh { filename, scale } = &v.geometry else {
                continue;
            };
            let drawable = Path::new(filename)
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("stl") || e.eq_ignore_ascii_case("obj"));
            let Some(file) = resolve_mesh(filename, urdf).filter(|_| drawable) else {
                continue;
            };
            out.push(synhand_core::LinkMesh {
                link: l.name.clone(),
                file,
                origin: pose_xyz_rpy(v.origin.xyz.0, v.origin.rpy.0),
                scale: scale.map(|s| s.0).unwrap_or([1.0; 3]),
            });
        }
    }
    out
}

/// Loads a URDF hand from a file.
pub fn load_urdf(path: &Path, params: &UrdfHandParams) -> Result<KinematicTree, HandError> {
    let text = synhand_core::output::read_input(path)
        .map_err(|e| model_err(path, None, format!("cannot read the URDF: {e}")))?;
    tree_from_urdf(&text, path, params)
}

/// Loads a shipped hand by name.
pub fn shipped(name: &str, params: &UrdfHandParams) -> Option<Result<KinematicTree, HandError>> {
    SHIPPED.iter().find(|h| h.name == name).map(|h| {
        let mut p = params.clone();
        for (n, v) in h.open {
            p.open.entry(n.to_string()).or_insert(*v);
        }
        tree_from_urdf(h.urdf, Path::new(h.path), &p)
    })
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
        registry.describe_params::<UrdfHandParams>(synhand_core::SectionKind::Source, "urdf");
        for h in SHIPPED {
            let name = h.name;
            registry.describe_params::<UrdfHandParams>(synhand_core::SectionKind::Source, name);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn urdf(joint: &str) -> String {
        format!(
            r#"<?xml version="1.0"?>
<robot name="r">
  <link name="a"/>
  <link name="b"/>
  {joint}
</robot>
"#
        )
    }

    fn load(text: &str) -> Result<KinematicTree, HandError> {
        tree_from_urdf(text, Path::new("t.urdf"), &UrdfHandParams::default())
    }

    #[test]
    fn limits_are_checked_on_the_parsed_xml() {
        // Valid URDF that a text search got wrong: spaces around `=`, a commented-out joint of
        // the same name before the real one, an entity in the name.
        let spaced = urdf(
            r#"<joint name = "j" type = "revolute"><parent link="a"/><child link="b"/>
                 <axis xyz="0 0 1"/><limit lower = "-1" upper = "1" effort="1" velocity="1"/></joint>"#,
        );
        let t = load(&spaced).unwrap();
        assert_eq!(t.joints()[0].limits, [-1.0, 1.0]);
        let commented = urdf(
            r#"<!-- <joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint> -->
               <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
                 <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>"#,
        );
        assert_eq!(load(&commented).unwrap().joints()[0].limits, [-0.5, 0.5]);
        let entity = urdf(
            r#"<joint name="j&amp;k" type="revolute"><parent link="a"/><child link="b"/>
                 <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>"#,
        );
        assert_eq!(load(&entity).unwrap().joints()[0].name, "j&k");
        // A joint whose only <limit> is in a comment has none: refused, naming its line.
        let only_comment = urdf(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/>
                 <!-- <limit lower="-1" upper="1" effort="1" velocity="1"/> --></joint>"#,
        );
        let e = load(&only_comment).unwrap_err().to_string();
        assert!(
            e.contains("t.urdf:5") && e.contains("has no <limit>"),
            "{e}"
        );
    }

    #[test]
    fn deep_nesting_is_refused_not_a_stack_overflow() {
        let deep = format!(
            "<robot name=\"r\"><link name=\"a\">{}{}</link></robot>",
            "<x>".repeat(200_000),
            "</x>".repeat(200_000)
        );
        let e = load(&deep).unwrap_err().to_string();
        assert!(
            e.contains("nested") && e.contains(&MAX_XML_DEPTH.to_string()),
            "{e}"
        );
        let e = load("<robot name=\"r\"><link></robot>")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("t.urdf:1") && e.contains("not well-formed XML"),
            "{e}"
        );
    }

    #[test]
    fn ten_thousand_joints_load_in_linear_time() {
        let n = 10_000;
        let mut s = String::from("<robot name=\"chain\">\n<link name=\"l0\"/>\n");
        for i in 1..=n {
            s.push_str(&format!(
                "<link name=\"l{i}\"/>\n<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"0 0 0.01\"/><axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n",
                i - 1
            ));
        }
        s.push_str("</robot>\n");
        let t0 = std::time::Instant::now();
        let t = load(&s).unwrap();
        assert_eq!(t.joints().len(), n);
        // Not a timing assertion (benchmarks measure time): the quadratic loader took tens of
        // seconds here; linear work is well under this bound even in a debug build under load.
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(60),
            "{:?}",
            t0.elapsed()
        );
    }

    #[test]
    fn mesh_files_that_exist_are_named_to_viewers() {
        let dir = std::env::temp_dir().join(format!("synhand-urdf-meshes-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("meshes")).unwrap();
        std::fs::write(dir.join("meshes/a.stl"), "solid a\nendsolid a\n").unwrap();
        let text = r#"<robot name="r">
  <link name="a"><visual><origin xyz="0 0 0.01"/><geometry><mesh filename="meshes/a.stl" scale="2 2 2"/></geometry></visual></link>
  <link name="b"><visual><geometry><mesh filename="package://r/meshes/a.stl"/></geometry></visual>
    <visual><geometry><mesh filename="meshes/missing.stl"/></geometry></visual>
    <visual><geometry><mesh filename="meshes/a.dae"/></geometry></visual></link>
  <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;
        let t = tree_from_urdf(text, &dir.join("r.urdf"), &UrdfHandParams::default()).unwrap();
        let m = t.link_meshes();
        // The plain and the package:// names resolve; a missing file and a format the viewer
        // does not draw are left out.
        assert_eq!(m.len(), 2, "{m:?}");
        assert_eq!((m[0].link.as_str(), m[0].scale), ("a", [2.0; 3]));
        assert!((m[0].origin.translation.vector.z - 0.01).abs() < 1e-15);
        assert_eq!(m[1].link, "b");
        assert!(m.iter().all(|m| m.file.is_file()));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
