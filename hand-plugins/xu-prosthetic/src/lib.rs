//! # synhand-hand-xu-prosthetic
//!
//! The anthropomorphic prosthetic hand of Xu, Liu, Du and Zhu (IJHR 2016): 19 joints driven by
//! 13 servomotors, on approximate geometry (the paradigmatic hand's links; see [`geometry`]), so
//! it has fingertips for the virtual-sphere mapping and the paper's Fig. 5 errors.
//!
//! - Thumb: `T_rot`, `T_abd`, `T_mcp`, `T_ip`, each with its own motor.
//! - Fingers: `X_mcp` and `X_pip` with their own motors; each `X_dip` follows its `X_pip` 1:1
//!   (the paper: "close to 1:1").
//! - Abduction: one ball-screw-driven plate cam moves the index, ring and little abduction joints
//!   together. The paper gives no cam profile, so `R_abd` and `L_abd` follow `I_abd` 1:1 here, each
//!   positive in its own abduction direction (the paper's sign convention); the middle finger has
//!   no abduction joint.
//!
//! Limits (Table 1, degrees at this boundary, radians inside): `T_rot`, `T_mcp`, `T_ip` [0, 90];
//! `T_abd` [0, 70]; every `mcp` [0, 90]; every `pip` and `dip` [0, 100]; every `abd` [0, 20].
//!
//! The actuators are in the order of the paper's Table 1, which is the order of the shipped
//! posture table (`dataset = "xu2015"`, in degrees).

pub mod geometry;

use std::sync::Arc;
use synhand_core::error::HandError;
use synhand_core::registry::{Dataset, HandContext, Plugin, Registry};
use synhand_core::{AngleUnit, Coupling, HandKinematics, JointInfo, JointKind, JointSpaceHand};

/// The actuator names, in Table 1's order.
pub const ACTUATORS: [&str; 13] = [
    "T_rot", "T_mcp", "T_ip", "T_abd", "I_mcp", "M_mcp", "R_mcp", "L_mcp", "I_pip", "M_pip",
    "R_pip", "L_pip", "I_abd",
];

/// The shipped posture table (degrees).
pub const XU2015_TABLE1: &str = include_str!("../data/xu2015_table1.csv");

/// Builds the hand, with geometry ([`geometry`]: the paradigmatic hand's links; approximate).
pub fn xu_prosthetic_hand() -> Result<synhand_core::KinematicTree, HandError> {
    geometry::xu_tree(&geometry::THUMB)
}

/// The hand as joints only (no geometry): the joint-space model the geometry is checked against.
pub fn xu_prosthetic_joint_space() -> Result<JointSpaceHand, HandError> {
    let deg = std::f64::consts::PI / 180.0;
    let act = |n: &str| ACTUATORS.iter().position(|a| *a == n).unwrap();
    let range = |n: &str| -> [f64; 2] {
        let hi = match n {
            "T_abd" => 70.0,
            _ if n.ends_with("_abd") => 20.0,
            _ if n.ends_with("_pip") || n.ends_with("_dip") => 100.0,
            _ => 90.0,
        };
        [0.0, hi * deg]
    };
    let joint = |name: &str, driver: &str| JointInfo {
        name: name.into(),
        kind: JointKind::Revolute,
        limits: range(name),
        coupling: Coupling::direct(act(driver)),
        mimic: name != driver,
    };
    let mut joints = vec![
        joint("T_rot", "T_rot"),
        joint("T_abd", "T_abd"),
        joint("T_mcp", "T_mcp"),
        joint("T_ip", "T_ip"),
    ];
    for f in ["I", "M", "R", "L"] {
        match f {
            "I" => joints.push(joint("I_abd", "I_abd")),
            "M" => {}
            _ => joints.push(joint(&format!("{f}_abd"), "I_abd")),
        }
        joints.push(joint(&format!("{f}_mcp"), &format!("{f}_mcp")));
        joints.push(joint(&format!("{f}_pip"), &format!("{f}_pip")));
        joints.push(joint(&format!("{f}_dip"), &format!("{f}_pip")));
    }
    JointSpaceHand::new(
        "xu-prosthetic",
        ACTUATORS
            .iter()
            .map(|a| (a.to_string(), JointKind::Revolute))
            .collect(),
        joints,
    )
}

/// Registers the hand `xu-prosthetic` and the dataset `xu2015`.
pub struct XuProstheticPlugin;

impl Plugin for XuProstheticPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<synhand_core::schema::NoParams>(
            synhand_core::SectionKind::Source,
            "xu-prosthetic",
        );
        registry.register_hand(
            "xu-prosthetic",
            "13-actuator prosthetic hand of Xu et al. 2016 (joint space, 19 joints; DIP = PIP, cam-coupled abduction)",
            Box::new(|ctx: &HandContext<'_>| {
                let _: synhand_core::schema::NoParams = ctx.section.params()?;
                Ok(Arc::new(xu_prosthetic_hand()?) as Arc<dyn HandKinematics>)
            }),
        );
        registry.register_dataset(Dataset {
            name: "xu2015".into(),
            description:
                "18 postures of the Xu et al. prosthetic hand (Table 1; degrees; sets 1-3)".into(),
            hand: "xu-prosthetic".into(),
            unit: AngleUnit::Deg,
            csv: XU2015_TABLE1,
            origin: "hand-plugins/xu-prosthetic/data/xu2015_table1.csv",
            carry_from: None,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use synhand_core::PostureSet;

    #[test]
    fn hand_has_13_actuators_and_19_joints() {
        let h = xu_prosthetic_hand().unwrap();
        assert_eq!(h.n_actuators(), 13);
        assert_eq!(h.joints().len(), 19);
        let mut q = vec![0.0; 19];
        let mut qa = vec![0.0; 13];
        qa[act("I_pip")] = 0.5;
        qa[act("I_abd")] = 0.2;
        h.joint_positions(&qa, &mut q).unwrap();
        assert_eq!(q[h.joint_index("I_dip").unwrap()], 0.5);
        // on the paradigmatic hand's links, abduction away from the middle finger is negative
        assert_eq!(q[h.joint_index("L_abd").unwrap()], -0.2);
        assert_eq!(q[h.joint_index("R_abd").unwrap()], -0.2);
        // the same actuators, limits and joint names as the joint-space model
        let js = xu_prosthetic_joint_space().unwrap();
        assert_eq!(js.actuators(), h.actuators());
        let mut a: Vec<&str> = js.joints().iter().map(|j| j.name.as_str()).collect();
        let mut b: Vec<&str> = h.joints().iter().map(|j| j.name.as_str()).collect();
        a.sort();
        b.sort();
        assert_eq!(a, b);
    }

    fn act(n: &str) -> usize {
        ACTUATORS.iter().position(|a| *a == n).unwrap()
    }

    #[test]
    fn table_loads_within_limits() {
        let h = xu_prosthetic_hand().unwrap();
        let t = PostureSet::parse(XU2015_TABLE1, "xu.csv".as_ref(), AngleUnit::Deg, &h).unwrap();
        assert_eq!(t.len(), 18);
        assert_eq!(t.labels[1], "P2");
        assert!((t.postures[(0, 1)] - 81f64.to_radians()).abs() < 1e-12);
        for n in 0..t.len() {
            for (i, a) in h.actuators().iter().enumerate() {
                let v = t.postures[(i, n)];
                assert!(
                    v >= a.limits[0] - 1e-12 && v <= a.limits[1] + 1e-12,
                    "{} {}",
                    a.name,
                    t.labels[n]
                );
            }
        }
    }
}
