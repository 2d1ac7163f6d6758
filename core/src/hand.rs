//! What a hand is: joints, actuators, couplings, reference points and their kinematics.
//!
//! Two coordinate spaces are kept apart, as in ros2_control:
//! - the **joint space** `q` holds one value per movable joint of the model (URDF joint names are the
//!   interface);
//! - the **actuator space** `q_a` holds one value per independent coordinate. A coupled joint
//!   (a URDF `<mimic>`, a tendon, a cam) follows its actuator: `q_i = k * q_a[j] + c`.
//!
//! Postures, synergies and commands are all in actuator space. Angles are radians, lengths metres.

use crate::error::HandError;
use nalgebra::Point3;

/// The kind of a joint, as in URDF.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    Revolute,
    Continuous,
    Prismatic,
}

impl JointKind {
    /// `true` for joints whose value is an angle (radians).
    pub fn is_angular(self) -> bool {
        !matches!(self, JointKind::Prismatic)
    }
}

/// How a joint is driven: `q_joint = multiplier * q_a[actuator] + offset`.
///
/// An independent joint has `multiplier = 1`, `offset = 0` and owns its actuator.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Coupling {
    /// Index into the hand's actuators.
    pub actuator: usize,
    pub multiplier: f64,
    pub offset: f64,
}

impl Coupling {
    /// The coupling of a joint that owns actuator `actuator`.
    pub fn direct(actuator: usize) -> Self {
        Self {
            actuator,
            multiplier: 1.0,
            offset: 0.0,
        }
    }

    /// `true` when the joint is driven through a coupling rather than owning its actuator.
    pub fn is_coupled(&self) -> bool {
        self.multiplier != 1.0 || self.offset != 0.0
    }

    /// The joint value for an actuator value.
    #[inline]
    pub fn apply(&self, q_a: f64) -> f64 {
        self.multiplier * q_a + self.offset
    }
}

/// A movable joint of a hand.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointInfo {
    pub name: String,
    pub kind: JointKind,
    /// `[lower, upper]` in rad (or m for prismatic joints). Continuous joints have infinite limits.
    pub limits: [f64; 2],
    pub coupling: Coupling,
    /// `true` when the joint is driven by another joint's actuator (a mimic joint).
    pub mimic: bool,
}

/// An independent coordinate of a hand: what a command sets.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ActuatorInfo {
    /// The name of the joint that owns this actuator.
    pub name: String,
    pub kind: JointKind,
    /// The range in which *every* joint it drives stays within its limits.
    pub limits: [f64; 2],
    /// The largest force the actuator may exert (N·m for angular actuators, N for prismatic
    /// ones): the URDF `<limit effort>` of the joint that owns it, where the model gives one.
    /// Grasp analysis keeps joint torques within it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effort: Option<f64>,
}

/// A point on the hand whose position the kinematics reports: a fingertip by default, or any link
/// plus an offset in that link's frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReferencePoint {
    pub name: String,
    pub link: String,
    /// Offset in the link frame, metres.
    pub offset: [f64; 3],
}

/// A mesh file a hand model names for one of its links (a URDF `<visual>`), for viewers. The
/// model's loader keeps only files that exist.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkMesh {
    pub link: String,
    /// The file, resolved against the model's own path.
    pub file: std::path::PathBuf,
    /// The mesh's pose in the link frame (the visual's `<origin>`).
    pub origin: nalgebra::Isometry3<f64>,
    /// Scale per axis (URDF `scale`; mesh units to metres).
    pub scale: [f64; 3],
}

/// One finger of a hand at some posture (see [`HandKinematics::finger_chains`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FingerChain {
    /// The reference point at its tip.
    pub reference_point: usize,
    /// Actuators that move this finger and no other.
    pub actuators: Vec<usize>,
    /// Joint origins from the first of its own joints, then the reference point.
    pub points: Vec<Point3<f64>>,
    /// Per piece `points[k]`–`points[k + 1]`: the capsule radius of the links it spans, from the
    /// hand's collision geometry where the model has one (metres).
    pub radii: Vec<Option<f64>>,
    /// Per piece: the link the piece is part of (the child of the joint at its start), for
    /// [`HandKinematics::link_kinematics`]; empty where the hand names no links.
    pub links: Vec<String>,
}

impl FingerChain {
    /// The capsule radius of each piece: its own where known, else the nearest known one on the
    /// same finger (towards the palm first), else `default` (metres).
    pub fn capsule_radii(&self, default: f64) -> Vec<f64> {
        let n = self.points.len().saturating_sub(1);
        (0..n)
            .map(|k| {
                let own = self.radii.get(k).copied().flatten();
                own.or_else(|| {
                    (0..k)
                        .rev()
                        .find_map(|j| self.radii.get(j).copied().flatten())
                })
                .or_else(|| (k + 1..n).find_map(|j| self.radii.get(j).copied().flatten()))
                .unwrap_or(default)
            })
            .collect()
    }
}

/// A hand model: joints, actuators, couplings, reference points, forward kinematics and Jacobian.
///
/// Implementations must not allocate in [`reference_positions`](Self::reference_positions) or
/// [`reference_jacobian`](Self::reference_jacobian): they run inside control steps.
pub trait HandKinematics: Send + Sync {
    /// The hand's name, as given in config or in its model.
    fn name(&self) -> &str;
    /// Every movable joint, in the model's order.
    fn joints(&self) -> &[JointInfo];
    /// The independent coordinates (postures and commands live here).
    fn actuators(&self) -> &[ActuatorInfo];
    /// The points that kinematics reports. May be empty for joint-space-only hands.
    fn reference_points(&self) -> &[ReferencePoint];

    /// Positions of the reference points (metres, hand base frame) at actuator values `q_a`.
    fn reference_positions(&self, q_a: &[f64], out: &mut [Point3<f64>]) -> Result<(), HandError>;

    /// The Jacobian of the reference points in actuator space, `3·n_points × n_actuators`, row-major
    /// by point: rows `3i..3i+3` are the x, y, z velocity of point `i`.
    fn reference_jacobian(&self, q_a: &[f64], out: faer::MatMut<'_, f64>) -> Result<(), HandError>;

    /// Positions and Jacobian together (one pass over the kinematics where the hand can share
    /// the work); by default the two calls above.
    fn reference_kinematics(
        &self,
        q_a: &[f64],
        points: &mut [Point3<f64>],
        jacobian: faer::MatMut<'_, f64>,
    ) -> Result<(), HandError> {
        self.reference_positions(q_a, points)?;
        self.reference_jacobian(q_a, jacobian)
    }

    /// The hand's skeleton at `q_a` for drawing: segments between link origins (parent →
    /// child), in the base frame, metres. Empty for hands known only through their reference
    /// points or joints. Allocates; not for control loops.
    fn skeleton(&self, _q_a: &[f64]) -> Result<Vec<[Point3<f64>; 2]>, HandError> {
        Ok(Vec::new())
    }

    /// Each finger at `q_a`, for contact checks: the actuators that move it alone and the chain
    /// of points (base frame, metres) from its first own joint to its reference point. One per
    /// reference point; empty for hands without a kinematic tree. Allocates; not for control
    /// loops.
    fn finger_chains(&self, _q_a: &[f64]) -> Result<Vec<FingerChain>, HandError> {
        Ok(Vec::new())
    }

    /// The names of the hand's links (rigid bodies), for contacts placed on them; empty for
    /// hands known only through their reference points or joints.
    fn link_names(&self) -> Vec<String> {
        Vec::new()
    }

    /// The pose of link `link` in the base frame at `q_a`, and the spatial Jacobian of that link
    /// frame in actuator space (`6 × n_actuators`): rows 0–2 the velocity of the link frame's
    /// origin, rows 3–5 the link's angular velocity, both in the base frame. The velocity of a
    /// point `p` fixed to the link is then `J_v − [p − o]× J_ω`. Hands without link kinematics
    /// say so. Allocates nothing in [`KinematicTree`]'s implementation beyond the path walk.
    fn link_kinematics(
        &self,
        _q_a: &[f64],
        link: &str,
        _jacobian: faer::MatMut<'_, f64>,
    ) -> Result<nalgebra::Isometry3<f64>, HandError> {
        Err(HandError::Invalid {
            hand: self.name().to_string(),
            message: format!(
                "it gives no link kinematics, so nothing can be placed on link `{link}` (URDF, DH and built-in tree hands do)"
            ),
        })
    }

    /// The mesh files the model names for its links and that exist (URDF visuals), placed with
    /// [`link_kinematics`](Self::link_kinematics); empty by default. For viewers.
    fn link_meshes(&self) -> &[LinkMesh] {
        &[]
    }

    /// The hand's open posture, in actuator space: flat, fingers extended, the thumb abducted
    /// where the hand can. What a grasp program's `open` step aims at. By default every
    /// actuator at 0 clamped into its limits (for the shipped hands, fully extended); hands
    /// declare their own (a config's `open = { actuator = value }` on URDF and SynGrasp hands).
    /// Allocates; not for control loops.
    fn open_posture(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.n_actuators()];
        clamp_to_limits(self.actuators(), &mut q);
        q
    }

    /// Number of actuators.
    fn n_actuators(&self) -> usize {
        self.actuators().len()
    }

    /// Joint values from actuator values, through the couplings.
    fn joint_positions(&self, q_a: &[f64], q: &mut [f64]) -> Result<(), HandError> {
        let joints = self.joints();
        check_len(
            self.name(),
            "actuator vector",
            q_a.len(),
            self.n_actuators(),
        )?;
        check_len(self.name(), "joint vector", q.len(), joints.len())?;
        for (qj, j) in q.iter_mut().zip(joints) {
            *qj = j.coupling.apply(q_a[j.coupling.actuator]);
        }
        Ok(())
    }

    /// Index of the actuator named `name`.
    fn actuator_index(&self, name: &str) -> Option<usize> {
        self.actuators().iter().position(|a| a.name == name)
    }

    /// Index of the joint named `name`.
    fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints().iter().position(|j| j.name == name)
    }
}

/// A dimension check that names the hand.
pub fn check_len(
    hand: &str,
    what: &'static str,
    got: usize,
    expected: usize,
) -> Result<(), HandError> {
    if got == expected {
        Ok(())
    } else {
        Err(HandError::Dimension {
            hand: hand.to_string(),
            what,
            got,
            expected,
        })
    }
}

/// Checks the arguments of [`HandKinematics::reference_positions`] against the hand's sizes.
pub fn check_positions_args<H: HandKinematics + ?Sized>(
    hand: &H,
    q_a: &[f64],
    points: usize,
) -> Result<(), HandError> {
    check_len(
        hand.name(),
        "actuator vector",
        q_a.len(),
        hand.n_actuators(),
    )?;
    check_len(
        hand.name(),
        "reference point buffer",
        points,
        hand.reference_points().len(),
    )
}

/// Checks the arguments of [`HandKinematics::reference_jacobian`] against the hand's sizes.
pub fn check_jacobian_args<H: HandKinematics + ?Sized>(
    hand: &H,
    q_a: &[f64],
    rows: usize,
    cols: usize,
) -> Result<(), HandError> {
    check_len(
        hand.name(),
        "actuator vector",
        q_a.len(),
        hand.n_actuators(),
    )?;
    check_len(
        hand.name(),
        "Jacobian rows",
        rows,
        3 * hand.reference_points().len(),
    )?;
    check_len(hand.name(), "Jacobian columns", cols, hand.n_actuators())
}

/// Actuator limits from joint limits and couplings: the largest actuator range in which every joint
/// that the actuator drives stays inside its own limits.
///
/// Fails when the range is empty (the couplings and limits contradict each other).
pub fn actuator_limits(
    hand: &str,
    joints: &[JointInfo],
    n_actuators: usize,
) -> Result<Vec<[f64; 2]>, HandError> {
    let mut lim = vec![[f64::NEG_INFINITY, f64::INFINITY]; n_actuators];
    for j in joints {
        let c = j.coupling;
        if c.multiplier == 0.0 || !c.multiplier.is_finite() || !c.offset.is_finite() {
            return Err(HandError::Invalid {
                hand: hand.into(),
                message: format!(
                    "joint `{}`: coupling multiplier {} / offset {} must be finite and the multiplier non-zero",
                    j.name, c.multiplier, c.offset
                ),
            });
        }
        let a = (j.limits[0] - c.offset) / c.multiplier;
        let b = (j.limits[1] - c.offset) / c.multiplier;
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let l = &mut lim[c.actuator];
        l[0] = l[0].max(lo);
        l[1] = l[1].min(hi);
    }
    for (i, l) in lim.iter().enumerate() {
        if l[0] > l[1] {
            let names: Vec<&str> = joints
                .iter()
                .filter(|j| j.coupling.actuator == i)
                .map(|j| j.name.as_str())
                .collect();
            return Err(HandError::Invalid {
                hand: hand.into(),
                message: format!(
                    "the limits of the coupled joints {names:?} leave no value of their actuator inside all of them"
                ),
            });
        }
    }
    Ok(lim)
}

/// Clamps `q_a` to the hand's actuator limits; returns how many values were moved.
pub fn clamp_to_limits(actuators: &[ActuatorInfo], q_a: &mut [f64]) -> usize {
    let mut n = 0;
    for (v, a) in q_a.iter_mut().zip(actuators) {
        let c = v.clamp(a.limits[0], a.limits[1]);
        if c != *v {
            n += 1;
            *v = c;
        }
    }
    n
}

/// A hand known only in joint space: joints, couplings and limits, no geometry (no reference
/// points). Enough for posture synergies and joint-to-joint mappings.
#[derive(Debug, Clone)]
pub struct JointSpaceHand {
    name: String,
    joints: Vec<JointInfo>,
    actuators: Vec<ActuatorInfo>,
}

impl JointSpaceHand {
    /// A hand from its actuators `(name, kind)` and joints; each joint's coupling names an
    /// actuator index. Actuator limits follow from the joints ([`actuator_limits`]).
    pub fn new(
        name: &str,
        actuators: Vec<(String, JointKind)>,
        joints: Vec<JointInfo>,
    ) -> Result<Self, HandError> {
        for j in &joints {
            if j.coupling.actuator >= actuators.len() {
                return Err(HandError::Invalid {
                    hand: name.into(),
                    message: format!(
                        "joint `{}` is driven by actuator {}, but there are {}",
                        j.name,
                        j.coupling.actuator,
                        actuators.len()
                    ),
                });
            }
        }
        for (i, (a, _)) in actuators.iter().enumerate() {
            if !joints.iter().any(|j| j.coupling.actuator == i) {
                return Err(HandError::Invalid {
                    hand: name.into(),
                    message: format!("actuator `{a}` drives no joint"),
                });
            }
        }
        let lims = actuator_limits(name, &joints, actuators.len())?;
        Ok(Self {
            name: name.into(),
            actuators: actuators
                .into_iter()
                .zip(lims)
                .map(|((name, kind), limits)| ActuatorInfo {
                    name,
                    kind,
                    limits,
                    effort: None,
                })
                .collect(),
            joints,
        })
    }
}

impl HandKinematics for JointSpaceHand {
    fn name(&self) -> &str {
        &self.name
    }
    fn joints(&self) -> &[JointInfo] {
        &self.joints
    }
    fn actuators(&self) -> &[ActuatorInfo] {
        &self.actuators
    }
    fn reference_points(&self) -> &[ReferencePoint] {
        &[]
    }
    fn reference_positions(&self, q_a: &[f64], out: &mut [Point3<f64>]) -> Result<(), HandError> {
        check_positions_args(self, q_a, out.len())
    }
    fn reference_jacobian(&self, q_a: &[f64], out: faer::MatMut<'_, f64>) -> Result<(), HandError> {
        check_jacobian_args(self, q_a, out.nrows(), out.ncols())
    }
}

/// The open posture a hand declares (`open`: actuator name → value), checked: every name an
/// actuator, every value finite and within that actuator's limits; the others at 0, clamped.
pub fn declared_open(
    hand: &str,
    actuators: &[ActuatorInfo],
    open: &std::collections::BTreeMap<String, f64>,
) -> Result<Vec<f64>, HandError> {
    let mut q = vec![0.0; actuators.len()];
    clamp_to_limits(actuators, &mut q);
    for (name, &v) in open {
        let i = actuators
            .iter()
            .position(|a| &a.name == name)
            .ok_or_else(|| HandError::Invalid {
                hand: hand.to_string(),
                message: format!(
                    "`open` names `{name}`, which is not an actuator; actuators are {:?}",
                    actuators
                        .iter()
                        .map(|a| a.name.as_str())
                        .collect::<Vec<_>>()
                ),
            })?;
        let [lo, hi] = actuators[i].limits;
        if !v.is_finite() || v < lo || v > hi {
            return Err(HandError::Invalid {
                hand: hand.to_string(),
                message: format!(
                    "`open.{name}` = {v}: expected a finite value within the actuator's limits [{lo}, {hi}] (rad, or m if prismatic)"
                ),
            });
        }
        q[i] = v;
    }
    Ok(q)
}
