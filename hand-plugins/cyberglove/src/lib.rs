//! # synhand-hand-cyberglove
//!
//! The `cyberglove` hand: the 22 sensors of a CyberGlove II as the joints of a human hand, on
//! the paradigmatic hand's links (SynGrasp's 20-DoF human-hand model, metres), so that a glove,
//! or a model fitted to glove recordings, has fingertips and can drive the virtual-sphere
//! mapping; and the Feix taxonomy grasps on it (the `feix-cyberglove` dataset), so that every
//! source on the glove's hand has the same named grasps as the paradigmatic hand.
//!
//! **Approximate.** The glove measures angles, not bones: the geometry is the paradigmatic
//! hand's, and the sensors map onto its joints as [`ON_PARADIGMATIC`] says:
//! - each finger's MCP, PIP and DIP flexion sensor moves the same joint (flexion positive
//!   towards the palm in both);
//! - the glove measures abduction *between* fingers (positive apart), the model each finger's
//!   own: the middle finger's abduction is held at 0 (as CyberGlove's own hand model does), the
//!   index takes `middle_index_abduction`, the ring `ring_middle_abduction`, and the little
//!   finger `little_ring_abduction` (a joint follows one sensor, so a reading of the little
//!   finger's spread from the ring is taken as its spread from the middle finger's line: the
//!   ring's own spread is not added, and with both spread the ring–little gap opens less than the
//!   glove says; the taxonomy table, written the other way, is exact there);
//! - the thumb's rotation across the palm and its abduction from the index are the Xu hand's
//!   `T_rot` and `T_abd`, assigned to the two trapeziometacarpal joints as the Xu hand's
//!   geometry assigns them (chosen there by opposition: `synhand_hand_xu_prosthetic::geometry`);
//!   a test checks the glove's *opposition* and *spread* calibration postures do what their
//!   names say on this geometry;
//! - `palm_arch`, `wrist_flexion` and `wrist_abduction` are joints that move no finger link
//!   (the paradigmatic palm is rigid, and the hand's frame is the palm's: a wrist motion is not a
//!   grasp motion), so mappings see them only joint to joint.
//!
//! The limits stay the sensors' raw range, [−π, π] per joint (a robot hand's apply after
//! mapping; the EMG model's recordings use the full range).

use nalgebra::{Isometry3, Vector3};
use std::path::Path;
use std::sync::Arc;
use synhand_core::error::HandError;
use synhand_core::registry::{HandContext, Plugin, Registry};
use synhand_core::tree::{Mimic, ReferencePointSpec, TreeJoint, TreeJointKind};
use synhand_core::{HandKinematics, KinematicTree, KinematicTreeBuilder};

/// The CyberGlove II's 22 sensors (the EMG-LTI paper's glove), in the hand's actuator order.
pub const CYBERGLOVE_JOINTS: [&str; 22] = [
    "thumb_rotation",
    "thumb_mcp",
    "thumb_ip",
    "thumb_index_abduction",
    "index_mcp",
    "index_pip",
    "index_dip",
    "middle_mcp",
    "middle_pip",
    "middle_dip",
    "middle_index_abduction",
    "ring_mcp",
    "ring_pip",
    "ring_dip",
    "ring_middle_abduction",
    "little_mcp",
    "little_pip",
    "little_dip",
    "little_ring_abduction",
    "palm_arch",
    "wrist_flexion",
    "wrist_abduction",
];

/// The hand's name, which its datasets name.
pub const NAME: &str = "cyberglove";

/// Per sensor, the paradigmatic joint it moves and the sign (`q_joint = sign · sensor`), or
/// `None` for the sensors that move no link (see the crate docs).
pub const ON_PARADIGMATIC: [(&str, Option<(&str, f64)>); 22] = [
    ("thumb_rotation", Some(("thumb_TM_abd", -1.0))),
    ("thumb_mcp", Some(("thumb_MCP_flex", 1.0))),
    ("thumb_ip", Some(("thumb_IP_flex", 1.0))),
    ("thumb_index_abduction", Some(("thumb_TM_flex", 1.0))),
    ("index_mcp", Some(("index_MCP_flex", 1.0))),
    ("index_pip", Some(("index_PIP_flex", 1.0))),
    ("index_dip", Some(("index_DIP_flex", 1.0))),
    ("middle_mcp", Some(("middle_MCP_flex", 1.0))),
    ("middle_pip", Some(("middle_PIP_flex", 1.0))),
    ("middle_dip", Some(("middle_DIP_flex", 1.0))),
    ("middle_index_abduction", Some(("index_MCP_abd", 1.0))),
    ("ring_mcp", Some(("ring_MCP_flex", 1.0))),
    ("ring_pip", Some(("ring_PIP_flex", 1.0))),
    ("ring_dip", Some(("ring_DIP_flex", 1.0))),
    ("ring_middle_abduction", Some(("ring_MCP_abd", -1.0))),
    ("little_mcp", Some(("little_MCP_flex", 1.0))),
    ("little_pip", Some(("little_PIP_flex", 1.0))),
    ("little_dip", Some(("little_DIP_flex", 1.0))),
    ("little_ring_abduction", Some(("little_MCP_abd", -1.0))),
    ("palm_arch", None),
    ("wrist_flexion", None),
    ("wrist_abduction", None),
];

/// The paradigmatic joint the glove cannot move (held at 0).
pub const HELD: &str = "middle_MCP_abd";

/// The 33 Feix taxonomy grasps on this hand, radians (see `data/README.md`).
pub const FEIX_CYBERGLOVE: &str = include_str!("../data/feix_taxonomy_cyberglove.csv");

fn invalid(message: String) -> HandError {
    HandError::Invalid {
        hand: NAME.into(),
        message,
    }
}

/// Builds the hand (see the crate docs).
pub fn cyberglove_hand() -> Result<KinematicTree, HandError> {
    let mut b: KinematicTreeBuilder = synhand_hand_syngrasp::paradigmatic_builder()?;
    b.name = NAME.into();
    let pi = std::f64::consts::PI;
    let children: Vec<String> = b.joints.iter().map(|j| j.child.clone()).collect();
    let root = b
        .joints
        .iter()
        .map(|j| j.parent.clone())
        .find(|p| !children.contains(p))
        .ok_or_else(|| invalid("the paradigmatic model has no root link".into()))?;
    for j in b.joints.iter_mut() {
        if j.kind == TreeJointKind::Fixed {
            continue;
        }
        if j.name == HELD {
            j.kind = TreeJointKind::Fixed;
            j.name = format!("{HELD}_held");
            continue;
        }
        let (sensor, sign) = ON_PARADIGMATIC
            .iter()
            .find_map(|(s, on)| on.filter(|(p, _)| *p == j.name).map(|(_, k)| (*s, k)))
            .ok_or_else(|| invalid(format!("no sensor moves the joint `{}`", j.name)))?;
        j.name = sensor.into();
        j.axis *= sign;
        j.limits = [-pi, pi];
    }
    for (sensor, on) in ON_PARADIGMATIC {
        if on.is_none() {
            b.joints.push(TreeJoint {
                name: sensor.into(),
                kind: TreeJointKind::Revolute,
                parent: root.clone(),
                child: format!("{sensor}_link"),
                origin: Isometry3::identity(),
                axis: Vector3::z(),
                limits: [-pi, pi],
                mimic: None::<Mimic>,
            });
        }
    }
    b.reference_points = Some(
        ["thumb", "index", "middle", "ring", "little"]
            .iter()
            .map(|f| ReferencePointSpec {
                name: None,
                link: format!("{f}_tip"),
                offset: [0.0; 3],
            })
            .collect(),
    );
    // actuators in the glove's order: the builder takes them in joint order
    let rank = |n: &str| {
        CYBERGLOVE_JOINTS
            .iter()
            .position(|a| *a == n)
            .unwrap_or(CYBERGLOVE_JOINTS.len())
    };
    b.joints.sort_by_key(|j| rank(&j.name));
    b.build()
}

/// The glove's sensors for a paradigmatic posture `q` (its 20 joints by name): each sensor the
/// value of the joint it moves, sign applied; the held joint and the sensors that move no link
/// are lost (0).
pub fn from_paradigmatic(names: &[String], q: &[f64]) -> Result<[f64; 22], String> {
    let mut s = [0.0; 22];
    for (k, (sensor, on)) in ON_PARADIGMATIC.iter().enumerate() {
        debug_assert_eq!(*sensor, CYBERGLOVE_JOINTS[k]);
        if let Some((joint, sign)) = on {
            let i = names
                .iter()
                .position(|n| n == joint)
                .ok_or_else(|| format!("the posture has no joint `{joint}`"))?;
            s[k] = sign * q[i];
        }
    }
    Ok(s)
}

/// Generates [`FEIX_CYBERGLOVE`] from the paradigmatic hand's taxonomy table (what the shipped
/// file holds; a test regenerates and compares it). `fingertip_error_mm`: the largest distance
/// between a fingertip of the paradigmatic posture and the glove's, what the glove cannot
/// express (the middle finger's abduction, the ring's spread under the little finger).
pub fn feix_table() -> Result<String, String> {
    let para = synhand_hand_syngrasp::shipped("paradigmatic", &Default::default())
        .expect("the paradigmatic hand is shipped")
        .map_err(|e| e.to_string())?;
    let glove = cyberglove_hand().map_err(|e| e.to_string())?;
    let set = synhand_core::PostureSet::parse(
        synhand_hand_syngrasp::FEIX_PARADIGMATIC,
        Path::new("hand-plugins/syngrasp/data/feix_taxonomy_paradigmatic.csv"),
        synhand_core::AngleUnit::Rad,
        &para,
    )
    .map_err(|e| e.to_string())?;
    let column = |name: &str| {
        set.metadata(name)
            .map(|v| v.to_vec())
            .ok_or(format!("the paradigmatic table has no `{name}` column"))
    };
    let (label, objects) = (column("label")?, column("objects")?);
    let mut out = String::from(
        "# The 33 grasps of the Feix taxonomy on the `cyberglove` hand (the CyberGlove II's 22 sensors on the\n\
         # paradigmatic hand's links), joint angles in radians. Generated from\n\
         # hand-plugins/syngrasp/data/feix_taxonomy_paradigmatic.csv by synhand_hand_cyberglove::feix_table:\n\
         # each sensor takes the paradigmatic joint it moves (ON_PARADIGMATIC); palm arch and wrist 0.\n\
         # fingertip_error_mm: the largest fingertip distance from the paradigmatic posture (what the glove's\n\
         # hand cannot express: the middle finger's abduction, the ring's spread under the little finger).\n",
    );
    out += "id,label,objects,fingertip_error_mm,";
    out += &CYBERGLOVE_JOINTS.join(",");
    out.push('\n');
    let mut jac = synhand_core::faer::Mat::<f64>::zeros(15, 22);
    let mut jac_p = synhand_core::faer::Mat::<f64>::zeros(15, 20);
    let mut tips = vec![nalgebra::Point3::origin(); 5];
    let mut tips_p = vec![nalgebra::Point3::origin(); 5];
    for n in 0..set.len() {
        let qp: Vec<f64> = (0..set.postures.nrows())
            .map(|r| set.postures[(r, n)])
            .collect();
        let s = from_paradigmatic(&set.actuators, &qp)?;
        para.reference_kinematics(&qp, &mut tips_p, jac_p.as_mut())
            .map_err(|e| e.to_string())?;
        glove
            .reference_kinematics(&s, &mut tips, jac.as_mut())
            .map_err(|e| e.to_string())?;
        let err = tips
            .iter()
            .zip(&tips_p)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        out += &format!(
            "{},{},{},{:.2}",
            set.labels[n],
            label[n],
            objects[n],
            err * 1e3
        );
        for v in s {
            out += &format!(",{:.6}", v + 0.0); // no `-0.000000`
        }
        out.push('\n');
    }
    Ok(out)
}

/// Registers the `cyberglove` hand and the `feix-cyberglove` dataset.
pub struct CyberGlovePlugin;

impl Plugin for CyberGlovePlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<synhand_core::schema::NoParams>(
            synhand_core::SectionKind::Source,
            NAME,
        );
        registry.register_hand(
            NAME,
            "the CyberGlove II's 22 sensors as a hand, on the paradigmatic hand's links (approximate geometry; the EMG-LTI model's and the glove source's hand)",
            Box::new(|_ctx: &HandContext<'_>| {
                Ok(Arc::new(cyberglove_hand()?) as Arc<dyn HandKinematics>)
            }),
        );
        registry.register_dataset(synhand_core::registry::Dataset {
            name: "feix-cyberglove".into(),
            description: "the 33 Feix taxonomy grasps on the cyberglove hand (from feix-paradigmatic, sensor by sensor; radians)".into(),
            hand: NAME.into(),
            unit: synhand_core::AngleUnit::Rad,
            csv: FEIX_CYBERGLOVE,
            origin: "hand-plugins/cyberglove/data/feix_taxonomy_cyberglove.csv",
            carry_from: None,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    fn tips(h: &KinematicTree, deg: &[(&str, f64)]) -> Vec<Point3<f64>> {
        let mut q = vec![0.0; 22];
        for (n, v) in deg {
            q[CYBERGLOVE_JOINTS.iter().position(|s| s == n).unwrap()] = v.to_radians();
        }
        let mut p = vec![Point3::origin(); 5];
        let mut j = synhand_core::faer::Mat::<f64>::zeros(15, 22);
        h.reference_kinematics(&q, &mut p, j.as_mut()).unwrap();
        p
    }

    #[test]
    fn the_hand_has_the_22_sensors_in_order_and_five_fingertips() {
        let h = cyberglove_hand().unwrap();
        let names: Vec<&str> = h.actuators().iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, CYBERGLOVE_JOINTS);
        assert_eq!(h.reference_points().len(), 5);
        // at 0, the fingertips are the paradigmatic hand's
        let para = synhand_hand_syngrasp::shipped("paradigmatic", &Default::default())
            .unwrap()
            .unwrap();
        let mut p = vec![Point3::origin(); 5];
        let mut j = synhand_core::faer::Mat::<f64>::zeros(15, 20);
        para.reference_kinematics(&[0.0; 20], &mut p, j.as_mut())
            .unwrap();
        for (a, b) in tips(&h, &[]).iter().zip(&p) {
            assert!((a - b).norm() < 1e-12);
        }
    }

    /// The wrist and palm-arch sensors move no fingertip.
    #[test]
    fn the_wrist_and_palm_arch_move_no_fingertip() {
        let h = cyberglove_hand().unwrap();
        let t0 = tips(&h, &[]);
        let t1 = tips(
            &h,
            &[
                ("wrist_flexion", 60.0),
                ("wrist_abduction", 30.0),
                ("palm_arch", 40.0),
            ],
        );
        for (a, b) in t0.iter().zip(&t1) {
            assert!((a - b).norm() < 1e-12);
        }
    }

    /// The glove's calibration postures (synergy-plugins/glove/references/cyberglove.toml) do
    /// what their names say on this geometry: *spread* moves adjacent fingertips apart and the
    /// thumb's tip away from the index's; *opposition* brings the thumb's tip to the little
    /// finger's.
    #[test]
    fn the_calibration_postures_spread_and_oppose_on_this_geometry() {
        let h = cyberglove_hand().unwrap();
        let flat = tips(&h, &[]);
        let spread = tips(
            &h,
            &[
                ("middle_index_abduction", 20.0),
                ("ring_middle_abduction", 15.0),
                ("little_ring_abduction", 20.0),
                ("thumb_index_abduction", 60.0),
            ],
        );
        let d = |p: &[Point3<f64>], a: usize, b: usize| (p[a] - p[b]).norm();
        // ring to little by less: the little finger's joint takes its reading as its spread
        // from the middle finger's line, and the ring moves towards it (see the crate docs)
        for (a, b, by) in [(0, 1, 5e-3), (1, 2, 5e-3), (2, 3, 5e-3), (3, 4, 5e-4)] {
            assert!(
                d(&spread, a, b) > d(&flat, a, b) + by,
                "fingers {a}-{b}: {:.1} mm spread vs {:.1} mm flat",
                d(&spread, a, b) * 1e3,
                d(&flat, a, b) * 1e3
            );
        }
        // the thumb's two base sensors as signed: the posture's own signs bring the thumb
        // nearest the little finger (the paradigmatic thumb does not reach it: its TM axes are
        // SynGrasp's)
        let opposition = |r: f64, a: f64| {
            let t = tips(
                &h,
                &[
                    ("thumb_rotation", r),
                    ("thumb_index_abduction", a),
                    ("thumb_mcp", 20.0),
                    ("thumb_ip", 20.0),
                    ("little_mcp", 60.0),
                    ("little_pip", 40.0),
                    ("little_dip", 20.0),
                    ("palm_arch", 40.0),
                ],
            );
            d(&t, 0, 4)
        };
        let own = opposition(70.0, 40.0);
        assert!(
            own < 0.6 * d(&flat, 0, 4),
            "thumb to little tip: {:.1} mm in opposition vs {:.1} mm flat",
            own * 1e3,
            d(&flat, 0, 4) * 1e3
        );
        for (r, a) in [(-70.0, 40.0), (70.0, -40.0), (-70.0, -40.0)] {
            assert!(
                own < opposition(r, a),
                "rotation {r}, abduction {a} opposes better"
            );
        }
    }

    /// The shipped table is what [`feix_table`] generates from the paradigmatic one.
    #[test]
    fn the_shipped_taxonomy_table_is_regenerated_exactly() {
        let t = feix_table().unwrap();
        if std::env::var_os("SYNHAND_WRITE_TABLES").is_some() {
            synhand_core::output::write_atomic(
                std::path::Path::new(concat!(
                    env!("CARGO_MANIFEST_DIR"),
                    "/data/feix_taxonomy_cyberglove.csv"
                )),
                &t,
            )
            .unwrap();
        }
        assert_eq!(
            t, FEIX_CYBERGLOVE,
            "regenerate with SYNHAND_WRITE_TABLES=1 cargo test -p synhand-hand-cyberglove"
        );
    }
}
