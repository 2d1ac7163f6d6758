//! Joint roles: which finger a joint moves and what it does there, read off a hand's geometry,
//! so that two human-like hands can be mapped joint to joint without a hand-written table.
//!
//! Everything is inferred from the hand's kinematics at its declared open posture
//! ([`HandKinematics::open_posture`]), not from joint names (URDFs name joints `joint_1.0`,
//! `FFJ3` or `index_MCP_flex`):
//! - **fingers**: one per reference point ([`HandKinematics::finger_chains`]); the thumb is the
//!   finger whose distal joint axis is least parallel to the others' (at least three fingers,
//!   and a clear winner, else the hand is refused); the others are index, middle, ring, little in
//!   order of their tips across the palm from the thumb's side;
//! - **joints of a finger**: each own joint's axis is the jump in angular velocity from the link
//!   before it to its link. A joint whose axis is within 35° of the finger's distal joint axis is
//!   a *flexion* joint, numbered from the tip (0: distal, 1: middle, 2: proximal); of the others,
//!   the one that moves the tip most across the palm is the *spread* (abduction; Shadow's LFJ4,
//!   not its metacarpal LFJ5). The thumb's joints are numbered from the tip whatever their axes
//!   (thumbs differ most between hands; override them per joint). A joint that moves several
//!   fingers (the Xu hand's cam-coupled abduction, a wrist) has no role;
//! - **signs**: flexion positive when the tip moves towards the palm (the palm's normal is the
//!   mean tip velocity of the fingers' middle flexion joints, so a hand whose joints mostly flex
//!   positive defines it); spread positive away from the middle of the finger row (the middle
//!   finger: towards the thumb); the thumb's joints positive when its tip moves towards the
//!   palm and the fingers. A sign is read off the geometry only where the tip's velocity is
//!   within 60° of the convention's direction (|cos| ≥ [`CLEAR`]); elsewhere the joint keeps the
//!   hand's own convention (+1: URDF and DH hands flex positive). Allegro's first joints, for
//!   one, twist the straight finger about its length at the open posture, so their spread sign
//!   is the hand's own.
//!
//! Two hands then pair joint by joint where roles match, relative to their open postures:
//! `q_t = q_t,open + s_t s_s (q_s − q_s,open)` (`s` the role signs).

use crate::{Coupling, HandKinematics};
use faer::Mat;
use nalgebra::{Point3, Vector3};

/// A finger by its anatomical name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Finger {
    Thumb,
    Index,
    Middle,
    Ring,
    Little,
}

impl Finger {
    pub fn name(self) -> &'static str {
        match self {
            Finger::Thumb => "thumb",
            Finger::Index => "index",
            Finger::Middle => "middle",
            Finger::Ring => "ring",
            Finger::Little => "little",
        }
    }
}

/// What a joint does on its finger.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Action {
    /// Flexion, numbered from the tip (0: distal).
    Flex(u8),
    /// The finger's abduction at its base.
    Spread,
    /// A thumb joint, numbered from the tip.
    Thumb(u8),
}

/// A joint's role.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Role {
    pub finger: Finger,
    pub action: Action,
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.action {
            Action::Flex(k) => write!(
                f,
                "{} {} flexion",
                self.finger.name(),
                ["distal", "middle", "proximal"]
                    .get(k as usize)
                    .copied()
                    .unwrap_or("base")
            ),
            Action::Spread => write!(f, "{} spread", self.finger.name()),
            Action::Thumb(k) => write!(f, "thumb joint {} from the tip", k + 1),
        }
    }
}

/// One joint of a hand with its role.
#[derive(Debug, Clone)]
pub struct RoleJoint {
    pub role: Role,
    /// The joint's name (the hand's `joints()`).
    pub joint: String,
    /// How the joint follows the actuators.
    pub coupling: Coupling,
    /// +1 or −1: the joint's positive direction in the role's convention.
    pub sign: f64,
    /// How clearly the geometry gives the sign: |cos| of the angle between the tip's velocity
    /// and the convention's direction (near 0: the sign is a guess).
    pub clarity: f64,
}

/// Below this |cos| between a joint's tip velocity and the convention's direction, the sign is
/// not read off the geometry: the joint keeps the hand's own convention (+1).
pub const CLEAR: f64 = 0.5;

/// The roles of a hand's joints.
pub fn infer(hand: &dyn HandKinematics) -> Result<Vec<RoleJoint>, String> {
    let q0 = hand.open_posture();
    let chains = hand.finger_chains(&q0).map_err(|e| e.to_string())?;
    let chains: Vec<_> = chains.into_iter().filter(|c| !c.links.is_empty()).collect();
    if chains.len() < 3 {
        return Err(format!(
            "hand `{}` has {} fingers with links; roles need at least three (a thumb and two fingers)",
            hand.name(),
            chains.len()
        ));
    }
    let n = hand.n_actuators();
    let mut jac = Mat::<f64>::zeros(6, n);
    // per finger: per own joint, (axis, origin, coupling, joint name)
    struct Piece {
        axis: Vector3<f64>,
        origin: Point3<f64>,
        coupling: Coupling,
        joint: String,
    }
    let mut fingers: Vec<(Vec<Piece>, Point3<f64>)> = Vec::new();
    for c in &chains {
        let mut prev: Option<Vec<Vector3<f64>>> = None;
        let mut pieces = Vec::new();
        for (k, link) in c.links.iter().enumerate() {
            hand.link_kinematics(&q0, link, jac.as_mut())
                .map_err(|e| e.to_string())?;
            let w: Vec<Vector3<f64>> = (0..n)
                .map(|a| Vector3::new(jac[(3, a)], jac[(4, a)], jac[(5, a)]))
                .collect();
            let mut best: Option<(usize, Vector3<f64>)> = None;
            for &a in &c.actuators {
                let d = w[a] - prev.as_ref().map_or(Vector3::zeros(), |p| p[a]);
                if d.norm() > 1e-9 && best.is_none_or(|(_, b)| d.norm() > b.norm()) {
                    best = Some((a, d));
                }
            }
            prev = Some(w);
            let Some((a, col)) = best else {
                continue; // a prismatic joint: no role
            };
            // the joint that owns this column: driven by `a` with |multiplier| = |col|
            let Some(j) = hand.joints().iter().find(|j| {
                j.coupling.actuator == a
                    && (j.coupling.multiplier.abs() - col.norm()).abs() < 1e-6
                    && !pieces.iter().any(|p: &Piece| p.joint == j.name)
            }) else {
                continue;
            };
            pieces.push(Piece {
                axis: col / j.coupling.multiplier,
                origin: c.points[k],
                coupling: j.coupling,
                joint: j.name.clone(),
            });
        }
        if !pieces.is_empty() {
            fingers.push((pieces, *c.points.last().unwrap()));
        }
    }
    if fingers.len() < 3 {
        return Err(format!(
            "hand `{}` has {} fingers with revolute joints; roles need at least three",
            hand.name(),
            fingers.len()
        ));
    }
    let distal = |f: &(Vec<Piece>, Point3<f64>)| f.0.last().unwrap().axis.normalize();
    // the thumb: the distal axis least parallel to the others'
    let score: Vec<f64> = (0..fingers.len())
        .map(|i| {
            let di = distal(&fingers[i]);
            (0..fingers.len())
                .filter(|&j| j != i)
                .map(|j| di.dot(&distal(&fingers[j])).abs())
                .sum::<f64>()
                / (fingers.len() - 1) as f64
        })
        .collect();
    let mut order: Vec<usize> = (0..fingers.len()).collect();
    order.sort_by(|&a, &b| score[a].total_cmp(&score[b]));
    if score[order[1]] - score[order[0]] < 0.05 {
        return Err(format!(
            "hand `{}`: no finger stands out as the thumb (its distal axes are alike: scores {:.2} and {:.2}); give the joints as a table",
            hand.name(),
            score[order[0]],
            score[order[1]]
        ));
    }
    let thumb = order[0];
    let others: Vec<usize> = (0..fingers.len()).filter(|&i| i != thumb).collect();
    if others.len() > 4 {
        return Err(format!(
            "hand `{}` has {} fingers besides the thumb; roles know four",
            hand.name(),
            others.len()
        ));
    }
    // across the palm: the fingers' distal axes, sign-aligned to the first
    let d0 = distal(&fingers[others[0]]);
    let across = others
        .iter()
        .map(|&i| {
            let d = distal(&fingers[i]);
            if d.dot(&d0) < 0.0 {
                -d
            } else {
                d
            }
        })
        .sum::<Vector3<f64>>()
        .normalize();
    let thumb_base = fingers[thumb].0[0].origin.coords.dot(&across);
    let mut row: Vec<(usize, f64)> = others
        .iter()
        .map(|&i| (i, fingers[i].1.coords.dot(&across)))
        .collect();
    let mean = row.iter().map(|r| r.1).sum::<f64>() / row.len() as f64;
    // index nearest the thumb's side
    let towards_thumb = if thumb_base >= mean { 1.0 } else { -1.0 };
    row.sort_by(|a, b| (towards_thumb * b.1).total_cmp(&(towards_thumb * a.1)));
    let names = [Finger::Index, Finger::Middle, Finger::Ring, Finger::Little];
    // the tip's velocity for a unit turn of a piece's joint
    let tip_velocity = |p: &Piece, tip: &Point3<f64>| p.axis.cross(&(tip - p.origin));
    // the palm's normal: the fingers' middle flexion joints' tip velocities
    let mut normal = Vector3::zeros();
    for &i in &others {
        let (pieces, tip) = &fingers[i];
        let d = distal(&fingers[i]);
        let flex: Vec<&Piece> = pieces
            .iter()
            .filter(|p| p.axis.normalize().dot(&d).abs() > 35f64.to_radians().cos())
            .collect();
        if flex.len() >= 2 {
            normal += tip_velocity(flex[flex.len() - 2], tip).normalize();
        }
    }
    if normal.norm() < 1e-9 {
        return Err(format!(
            "hand `{}`: its fingers have no middle flexion joints to find the palm by",
            hand.name()
        ));
    }
    let normal = normal.normalize();
    let cos =
        |a: Vector3<f64>, b: Vector3<f64>| (a.dot(&b) / (a.norm() * b.norm()).max(1e-12)).abs();
    // the sign where the geometry gives it clearly, else the hand's own convention (+1)
    let signed = |v: Vector3<f64>, dir: Vector3<f64>| {
        if cos(v, dir) < CLEAR {
            1.0
        } else if v.dot(&dir) >= 0.0 {
            1.0
        } else {
            -1.0
        }
    };
    let mut out = Vec::new();
    for (rank, &(i, pos)) in row.iter().enumerate() {
        let finger = names[rank];
        let (pieces, tip) = &fingers[i];
        let d = distal(&fingers[i]);
        let mut flex = 0u8;
        let mut spread: Option<&Piece> = None;
        for p in pieces.iter().rev() {
            if p.axis.normalize().dot(&d).abs() > 35f64.to_radians().cos() {
                out.push(RoleJoint {
                    role: Role {
                        finger,
                        action: Action::Flex(flex),
                    },
                    joint: p.joint.clone(),
                    coupling: p.coupling,
                    sign: signed(tip_velocity(p, tip), normal),
                    clarity: cos(tip_velocity(p, tip), normal),
                });
                flex += 1;
            } else if spread.is_none_or(|q| {
                cos(tip_velocity(p, tip), across) > cos(tip_velocity(q, tip), across) + 1e-9
            }) {
                spread = Some(p); // the one that moves the tip most across the palm
            }
        }
        if let Some(p) = spread {
            let side: f64 =
                if (pos - mean).abs() < 1e-3 || row.len() % 2 == 1 && rank == row.len() / 2 {
                    towards_thumb
                } else {
                    (pos - mean).signum()
                };
            out.push(RoleJoint {
                role: Role {
                    finger,
                    action: Action::Spread,
                },
                joint: p.joint.clone(),
                coupling: p.coupling,
                sign: signed(tip_velocity(p, tip), across * side),
                clarity: cos(tip_velocity(p, tip), across),
            });
        }
    }
    let (pieces, tip) = &fingers[thumb];
    let centre = others
        .iter()
        .map(|&i| fingers[i].1.coords)
        .sum::<Vector3<f64>>()
        / others.len() as f64;
    let closing = normal + (centre - tip.coords).normalize();
    for (k, p) in pieces.iter().rev().enumerate() {
        out.push(RoleJoint {
            role: Role {
                finger: Finger::Thumb,
                action: Action::Thumb(k as u8),
            },
            joint: p.joint.clone(),
            coupling: p.coupling,
            sign: signed(tip_velocity(p, tip), closing),
            clarity: cos(tip_velocity(p, tip), closing),
        });
    }
    Ok(out)
}

/// One inferred row: the source joint, the target actuator, the role they share, and
/// `q_t = scale · q_s + offset` relative to the two open postures.
#[derive(Debug, Clone)]
pub struct RolePair {
    pub role: Role,
    pub source: String,
    pub source_coupling: Coupling,
    pub target: String,
    pub target_actuator: usize,
    pub scale: f64,
    pub offset: f64,
}

/// Pairs the target's actuators with the source's joints by role. Target joints that follow
/// another (couplings) are left to the joint that owns their actuator; target actuators whose
/// role the source lacks, or that have none, are left out (they hold the start posture).
pub fn correspondence(
    source: &dyn HandKinematics,
    target: &dyn HandKinematics,
) -> Result<Vec<RolePair>, String> {
    let s = infer(source).map_err(|e| format!("source: {e}"))?;
    let t = infer(target).map_err(|e| format!("target: {e}"))?;
    let s_open = source.open_posture();
    let t_open = target.open_posture();
    let mut out: Vec<RolePair> = Vec::new();
    // the joint that owns an actuator (named like it) first, then joints that follow it 1:1
    let owners = t
        .iter()
        .filter(|tj| tj.joint == target.actuators()[tj.coupling.actuator].name);
    let followers = t
        .iter()
        .filter(|tj| tj.joint != target.actuators()[tj.coupling.actuator].name);
    for tj in owners.chain(followers) {
        if tj.coupling.is_coupled() {
            continue;
        }
        let a = tj.coupling.actuator;
        if out.iter().any(|p| p.target_actuator == a) {
            continue;
        }
        let Some(sj) = s.iter().find(|sj| sj.role == tj.role) else {
            continue;
        };
        let scale = tj.sign * sj.sign;
        let qs_open = sj.coupling.apply(s_open[sj.coupling.actuator]);
        out.push(RolePair {
            role: tj.role,
            source: sj.joint.clone(),
            source_coupling: sj.coupling,
            target: target.actuators()[a].name.clone(),
            target_actuator: a,
            scale,
            offset: t_open[a] - scale * qs_open,
        });
    }
    out.sort_by_key(|p| p.role);
    Ok(out)
}
