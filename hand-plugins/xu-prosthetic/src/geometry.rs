//! The Xu hand with geometry: its 19 joints, couplings and limits on the paradigmatic hand's
//! links (SynGrasp's 20-DoF human-hand model, lengths in metres), so that it has fingertips and
//! can feed the virtual-sphere mapping and the paper's Fig. 5 fingertip errors.
//!
//! **Approximate.** The paper gives no link lengths or joint axes (only that the abduction axes
//! intersect the MCP axes); the hand is human-sized and anthropomorphic, so the paradigmatic
//! hand's lengths stand in for its own. The joints map as:
//! - fingers: `X_abd`, `X_mcp`, `X_pip`, `X_dip` on `x_MCP_abd`, `x_MCP_flex`, `x_PIP_flex`,
//!   `x_DIP_flex` (flexion positive towards the palm in both); the index's abduction is positive
//!   towards the thumb in both, the ring's and little's positive away from the middle finger,
//!   which is negative on the paradigmatic hand (so `R_abd = L_abd = −I_abd` on its joints); the
//!   middle finger's abduction joint is fixed at 0 (the Xu hand has none); each DIP follows its
//!   PIP 1:1;
//! - thumb: [`THUMB`], chosen among the 32 assignments of `T_rot` and `T_abd` to the two TM
//!   joints, with every sign, as the one that brings the thumb's tip closest to the index and
//!   middle tips over the nine daily-object grasps of Table 1 (a test re-runs the search).

use nalgebra::Vector3;
use synhand_core::error::HandError;
use synhand_core::tree::{Mimic, TreeJointKind};
use synhand_core::{KinematicTree, KinematicTreeBuilder};

/// The thumb: each Xu joint, the paradigmatic joint it moves, and the sign.
pub type ThumbMap = [(&'static str, &'static str, f64); 4];

/// The assignment the search picks (see the module docs).
pub const THUMB: ThumbMap = [
    ("T_rot", "thumb_TM_abd", -1.0),
    ("T_abd", "thumb_TM_flex", 1.0),
    ("T_mcp", "thumb_MCP_flex", 1.0),
    ("T_ip", "thumb_IP_flex", 1.0),
];

/// The Xu hand on the paradigmatic hand's links, with thumb assignment `thumb`.
pub fn xu_tree(thumb: &ThumbMap) -> Result<KinematicTree, HandError> {
    let mut b: KinematicTreeBuilder = synhand_hand_syngrasp::paradigmatic_builder()?;
    b.name = "xu-prosthetic".into();
    let deg = std::f64::consts::PI / 180.0;
    for j in b.joints.iter_mut() {
        if j.kind == TreeJointKind::Fixed {
            continue;
        }
        let para = j.name.clone();
        let (finger, rest) = para.split_once('_').unwrap_or(("", ""));
        if finger == "thumb" {
            let (xu, _, sign) = thumb
                .iter()
                .find(|(_, p, _)| *p == para)
                .copied()
                .ok_or_else(|| HandError::Invalid {
                    hand: "xu-prosthetic".into(),
                    message: format!("the thumb map leaves `{para}` unassigned"),
                })?;
            j.name = xu.into();
            j.axis = Vector3::z() * sign;
            j.limits = [0.0, if xu == "T_abd" { 70.0 } else { 90.0 } * deg];
            continue;
        }
        let f = match finger {
            "index" => "I",
            "middle" => "M",
            "ring" => "R",
            _ => "L",
        };
        match rest {
            "MCP_abd" if f == "M" => {
                j.kind = TreeJointKind::Fixed;
                j.name = "M_abd_fixed".into();
            }
            "MCP_abd" => {
                j.name = format!("{f}_abd");
                if f == "I" {
                    j.limits = [0.0, 20.0 * deg];
                } else {
                    j.limits = [-20.0 * deg, 0.0];
                    j.mimic = Some(Mimic {
                        joint: "I_abd".into(),
                        multiplier: -1.0,
                        offset: 0.0,
                    });
                }
            }
            "MCP_flex" => {
                j.name = format!("{f}_mcp");
                j.limits = [0.0, 90.0 * deg];
            }
            "PIP_flex" => {
                j.name = format!("{f}_pip");
                j.limits = [0.0, 100.0 * deg];
            }
            _ => {
                j.name = format!("{f}_dip");
                j.limits = [0.0, 100.0 * deg];
                j.mimic = Some(Mimic {
                    joint: format!("{f}_pip"),
                    multiplier: 1.0,
                    offset: 0.0,
                });
            }
        }
    }
    // actuators in Table 1's order: the builder takes them in joint order
    let rank = |n: &str| {
        crate::ACTUATORS
            .iter()
            .position(|a| *a == n)
            .unwrap_or(crate::ACTUATORS.len())
    };
    b.joints.sort_by_key(|j| rank(&j.name));
    b.build()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use synhand_core::HandKinematics;

    /// Mean distance from the thumb tip to the nearer of the index and middle tips over the
    /// nine daily-object grasps (P1-P9) of Table 1, metres.
    fn opposition(t: &KinematicTree) -> f64 {
        let set = synhand_core::PostureSet::parse(
            crate::XU2015_TABLE1,
            std::path::Path::new("xu2015_table1.csv"),
            synhand_core::AngleUnit::Deg,
            t,
        )
        .unwrap();
        let mut pts = vec![Point3::origin(); t.reference_points().len()];
        let mut sum = 0.0;
        for n in 0..9 {
            let q: Vec<f64> = (0..13).map(|r| set.postures[(r, n)]).collect();
            t.reference_positions(&q, &mut pts).unwrap();
            sum += (pts[0] - pts[1]).norm().min((pts[0] - pts[2]).norm());
        }
        sum / 9.0
    }

    #[test]
    fn the_xu_tree_has_table_1s_actuators_and_five_fingertips() {
        let t = xu_tree(&THUMB).unwrap();
        let names: Vec<&str> = t.actuators().iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, crate::ACTUATORS);
        assert_eq!(t.joints().len(), 19);
        assert_eq!(t.reference_points().len(), 5);
    }

    /// The shipped thumb assignment is the best of the 32 by the opposition score.
    #[test]
    fn the_thumb_assignment_is_the_search_optimum() {
        let mut best = (f64::INFINITY, THUMB);
        for swap in [false, true] {
            for signs in 0..16u32 {
                let s = |k: u32| if signs >> k & 1 == 1 { -1.0 } else { 1.0 };
                let (a, b) = if swap {
                    ("thumb_TM_flex", "thumb_TM_abd")
                } else {
                    ("thumb_TM_abd", "thumb_TM_flex")
                };
                let m: ThumbMap = [
                    ("T_rot", a, s(0)),
                    ("T_abd", b, s(1)),
                    ("T_mcp", "thumb_MCP_flex", s(2)),
                    ("T_ip", "thumb_IP_flex", s(3)),
                ];
                let d = opposition(&xu_tree(&m).unwrap());
                eprintln!("{m:?}: {:.1} mm", d * 1e3);
                if d < best.0 {
                    best = (d, m);
                }
            }
        }
        eprintln!("best {:?} {:.1} mm", best.1, best.0 * 1e3);
        assert_eq!(best.1, THUMB, "{:.1} mm", best.0 * 1e3);
    }
}
