//! An allocation-free kinematic tree: the shared model behind URDF, DH and plugin hands.
//!
//! Every hand that synhand computes kinematics for itself is a tree of revolute, continuous,
//! prismatic and fixed joints (a DH chain is a tree with one branch per finger). The tree is built
//! once (all allocation happens in [`KinematicTreeBuilder::build`]); forward kinematics and the
//! Jacobian then walk a precomputed root-to-point path per reference point with stack values only.

use crate::error::HandError;
use crate::hand::{
    actuator_limits, check_jacobian_args, check_len, check_positions_args, ActuatorInfo, Coupling,
    HandKinematics, JointInfo, JointKind, ReferencePoint,
};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::{BTreeMap, BTreeSet};

/// The kind of a tree joint, fixed joints included.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TreeJointKind {
    Fixed,
    Revolute,
    Continuous,
    Prismatic,
}

/// A mimic relation: `q_self = multiplier * q_joint + offset`.
#[derive(Debug, Clone, PartialEq)]
pub struct Mimic {
    pub joint: String,
    pub multiplier: f64,
    pub offset: f64,
}

/// One joint of a tree as read from a model.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeJoint {
    pub name: String,
    pub kind: TreeJointKind,
    pub parent: String,
    pub child: String,
    /// Pose of the joint frame in the parent link frame.
    pub origin: Isometry3<f64>,
    /// Axis in the joint frame; normalised on build (it need not be exactly unit length).
    pub axis: Vector3<f64>,
    /// `[lower, upper]`; ignored for fixed and continuous joints.
    pub limits: [f64; 2],
    pub mimic: Option<Mimic>,
}

/// Where a reference point is wanted: a link and an offset in its frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ReferencePointSpec {
    /// Defaults to the link name.
    #[serde(default)]
    pub name: Option<String>,
    pub link: String,
    /// Offset in the link frame, metres.
    #[serde(default)]
    pub offset: [f64; 3],
}

/// Builds a [`KinematicTree`]; every check of the model happens here.
#[derive(Debug, Clone)]
pub struct KinematicTreeBuilder {
    pub name: String,
    /// Pose of the tree's root link in the hand's base frame.
    pub base: Isometry3<f64>,
    pub joints: Vec<TreeJoint>,
    /// `None`: the fingertips (see [`default_fingertips`](KinematicTree::default_fingertips)).
    pub reference_points: Option<Vec<ReferencePointSpec>>,
    /// Capsule radius of links, metres, from their collision geometry (a URDF's cylinders,
    /// capsules and spheres); used by [`HandKinematics::finger_chains`]. Links not named here
    /// have none.
    pub collision_radii: BTreeMap<String, f64>,
    /// Effort limits of joints (URDF `<limit effort>`, N·m or N), by joint name; an actuator
    /// takes the effort of the joint that owns it ([`ActuatorInfo::effort`]).
    pub efforts: BTreeMap<String, f64>,
    /// The hand's declared open posture ([`HandKinematics::open_posture`]): actuator values by
    /// actuator name (radians, metres for prismatic ones); actuators not named are at 0,
    /// clamped into their limits.
    pub open: BTreeMap<String, f64>,
    /// Mesh files of links, for viewers ([`HandKinematics::link_meshes`]).
    pub meshes: Vec<crate::hand::LinkMesh>,
}

#[derive(Debug, Clone)]
struct Motion {
    kind: JointKind,
    axis: Unit<Vector3<f64>>,
    coupling: Coupling,
}

/// A joint axis for the control-loop kinematics: most URDF axes are a coordinate axis, about
/// which a rotation only mixes two columns of the frame's rotation matrix.
#[derive(Debug, Clone, Copy)]
enum Axis {
    /// `±e_i`: (`i`, the sign).
    Coordinate(usize, f64),
    General([f64; 3]),
}

impl Axis {
    fn of(axis: &Unit<Vector3<f64>>) -> Self {
        for i in 0..3 {
            let others = (1..3).all(|d| axis[(i + d) % 3] == 0.0);
            if others && axis[i].abs() == 1.0 {
                return Axis::Coordinate(i, axis[i]);
            }
        }
        Axis::General([axis[0], axis[1], axis[2]])
    }
}

/// A rigid transform as a rotation matrix (column-major) and a translation, written out in
/// scalars for the control-loop kinematics: a rotation about a coordinate axis is 12
/// multiplications where a unit quaternion's product is 16, and a fixed origin without rotation
/// (most URDF joints) costs its translation only.
#[derive(Debug, Clone, Copy)]
struct Frame {
    r: [f64; 9],
    t: [f64; 3],
    /// What `r` is, so that composing with this frame does only the work it needs.
    kind: Rotation,
}

/// A fixed rotation's shape: most URDF joint origins have none, DH models turn about `x`.
#[derive(Debug, Clone, Copy)]
enum Rotation {
    Identity,
    /// About coordinate axis `i` by an angle with this (sine, cosine).
    About(usize, (f64, f64)),
    General,
}

impl Frame {
    fn of(iso: &Isometry3<f64>) -> Self {
        let m = iso.rotation.to_rotation_matrix().into_inner();
        let mut r = [0.0; 9];
        r.copy_from_slice(m.as_slice());
        let t = iso.translation.vector;
        let kind = if m == Matrix3::identity() {
            Rotation::Identity
        } else {
            // About e_i: column and row i are e_i; column j = (i + 1) mod 3 is c e_j + s e_k.
            (0..3)
                .find(|&i| (0..3).all(|o| (m[(o, i)] == 0.0 && m[(i, o)] == 0.0) || o == i))
                .filter(|&i| m[(i, i)] == 1.0)
                .map_or(Rotation::General, |i| {
                    let (j, k) = ((i + 1) % 3, (i + 2) % 3);
                    Rotation::About(i, (m[(k, j)], m[(j, j)]))
                })
        };
        Self {
            kind,
            r,
            t: [t[0], t[1], t[2]],
        }
    }

    /// `R v`.
    #[inline(always)]
    fn rotate(&self, v: &[f64; 3]) -> [f64; 3] {
        let r = &self.r;
        [
            r[0] * v[0] + r[3] * v[1] + r[6] * v[2],
            r[1] * v[0] + r[4] * v[1] + r[7] * v[2],
            r[2] * v[0] + r[5] * v[1] + r[8] * v[2],
        ]
    }

    /// `self ← self · f`.
    #[inline(always)]
    fn then(&mut self, f: &Frame) {
        let d = self.rotate(&f.t);
        for i in 0..3 {
            self.t[i] += d[i];
        }
        match f.kind {
            Rotation::Identity => {}
            Rotation::About(i, sc) => self.turn(Axis::Coordinate(i, 1.0), sc),
            Rotation::General => {
                let mut out = [0.0; 9];
                for c in 0..3 {
                    let col = self.rotate(&[f.r[3 * c], f.r[3 * c + 1], f.r[3 * c + 2]]);
                    out[3 * c..3 * c + 3].copy_from_slice(&col);
                }
                self.r = out;
            }
        }
    }

    /// The joint axis in the world, for this frame's rotation.
    #[inline(always)]
    fn axis(&self, axis: Axis) -> [f64; 3] {
        match axis {
            // (constant indices in each arm keep the frame in registers)
            Axis::Coordinate(0, sign) => [self.r[0] * sign, self.r[1] * sign, self.r[2] * sign],
            Axis::Coordinate(1, sign) => [self.r[3] * sign, self.r[4] * sign, self.r[5] * sign],
            Axis::Coordinate(_, sign) => [self.r[6] * sign, self.r[7] * sign, self.r[8] * sign],
            Axis::General(a) => self.rotate(&a),
        }
    }

    /// `self ← self · Rot(axis, q)` from `(sin q, cos q)`.
    #[inline(always)]
    fn turn(&mut self, axis: Axis, (sq, cq): (f64, f64)) {
        match axis {
            Axis::Coordinate(i, sign) => {
                // Rot(e_i, q) turns the other two axes (j, k) = (i + 1, i + 2) mod 3:
                // column j ← c·r_j + s·r_k, column k ← c·r_k − s·r_j.
                // (constant indices in each arm keep the frame in registers)
                let sq = sq * sign;
                match i {
                    0 => turn_columns::<1, 2>(&mut self.r, sq, cq),
                    1 => turn_columns::<2, 0>(&mut self.r, sq, cq),
                    _ => turn_columns::<0, 1>(&mut self.r, sq, cq),
                }
            }
            Axis::General(a) => {
                // Rodrigues: c I + s [a]× + (1 − c) a aᵀ, column by column.
                let v = 1.0 - cq;
                let rot = [
                    [
                        cq + v * a[0] * a[0],
                        v * a[0] * a[1] + sq * a[2],
                        v * a[0] * a[2] - sq * a[1],
                    ],
                    [
                        v * a[0] * a[1] - sq * a[2],
                        cq + v * a[1] * a[1],
                        v * a[1] * a[2] + sq * a[0],
                    ],
                    [
                        v * a[0] * a[2] + sq * a[1],
                        v * a[1] * a[2] - sq * a[0],
                        cq + v * a[2] * a[2],
                    ],
                ];
                let mut out = [0.0; 9];
                for (c, col) in rot.iter().enumerate() {
                    out[3 * c..3 * c + 3].copy_from_slice(&self.rotate(col));
                }
                self.r = out;
            }
        }
    }
}

/// Columns `J` and `K` of the column-major `r` turned by an angle with sine `sq` and cosine
/// `cq`: `r_J ← c r_J + s r_K`, `r_K ← c r_K − s r_J`.
#[inline(always)]
fn turn_columns<const J: usize, const K: usize>(r: &mut [f64; 9], sq: f64, cq: f64) {
    for row in 0..3 {
        let (a, b) = (r[3 * J + row], r[3 * K + row]);
        r[3 * J + row] = a * cq + b * sq;
        r[3 * K + row] = b * cq - a * sq;
    }
}

#[derive(Debug, Clone)]
struct Segment {
    /// Fixed transform before the joint motion (joint origin, with any fixed joints folded in).
    pre: Isometry3<f64>,
    /// `pre` as a [`Frame`], and the joint's axis, for the control-loop kinematics.
    pre_frame: Frame,
    axis: Axis,
    /// The joint's index into [`KinematicTree::joints`].
    joint: usize,
    motion: Motion,
    /// The links this joint moves up to the next movable joint on the path (its child and the
    /// children of the fixed joints after it): indices into `KinematicTree::links`.
    links: Vec<usize>,
}

#[derive(Debug, Clone)]
struct Path {
    segments: Vec<Segment>,
    /// The fixed part after the last movable joint, applied to the offset point.
    tail: Isometry3<f64>,
    offset: Point3<f64>,
    /// `tail · offset`: the point in the last movable joint's frame.
    point: [f64; 3],
    /// How many leading segments this path shares with the one before it (the same joints
    /// from the root: a wrist), whose frames its walk takes from that one's.
    prefix: usize,
}

/// A link of the tree, for drawing and inspection.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkInfo {
    pub name: String,
    /// The joint (index into [`KinematicTree::tree_joints`]) whose child this link is.
    pub parent_joint: Option<usize>,
    /// Capsule radius from the collision geometry, metres (see
    /// [`KinematicTreeBuilder::collision_radii`]).
    pub radius: Option<f64>,
}

/// A kinematic tree with couplings and reference points. Implements [`HandKinematics`].
#[derive(Debug, Clone)]
pub struct KinematicTree {
    name: String,
    base: Isometry3<f64>,
    /// `base` as a [`Frame`], for the walk.
    base_frame: Frame,
    tree_joints: Vec<TreeJoint>,
    links: Vec<LinkInfo>,
    joints: Vec<JointInfo>,
    /// For each tree joint, its index in `joints` (movable joints only).
    movable_index: Vec<Option<usize>>,
    actuators: Vec<ActuatorInfo>,
    reference_points: Vec<ReferencePoint>,
    paths: Vec<Path>,
    open: Vec<f64>,
    meshes: Vec<crate::hand::LinkMesh>,
}

fn invalid(hand: &str, message: impl Into<String>) -> HandError {
    HandError::Invalid {
        hand: hand.to_string(),
        message: message.into(),
    }
}

impl KinematicTreeBuilder {
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            base: Isometry3::identity(),
            joints: Vec::new(),
            reference_points: None,
            collision_radii: BTreeMap::new(),
            efforts: BTreeMap::new(),
            open: BTreeMap::new(),
            meshes: Vec::new(),
        }
    }

    /// Checks the model and builds the tree.
    pub fn build(self) -> Result<KinematicTree, HandError> {
        let name = self.name;
        let hand = name.as_str();
        if self.joints.is_empty() {
            return Err(invalid(hand, "the model has no joints"));
        }
        if !(self.base.translation.vector.iter().all(|v| v.is_finite())
            && self.base.rotation.coords.iter().all(|v| v.is_finite()))
        {
            return Err(invalid(
                hand,
                "the base pose (`base = { xyz, rpy }`) is not finite: expected metres and radians",
            ));
        }
        // Links and the parent joint of each.
        let mut link_index: BTreeMap<String, usize> = BTreeMap::new();
        let mut links: Vec<LinkInfo> = Vec::new();
        let mut add_link = |n: &str, links: &mut Vec<LinkInfo>| -> usize {
            *link_index.entry(n.to_string()).or_insert_with(|| {
                links.push(LinkInfo {
                    name: n.to_string(),
                    parent_joint: None,
                    radius: None,
                });
                links.len() - 1
            })
        };
        let mut seen_joint = BTreeSet::new();
        let mut joint_links = Vec::with_capacity(self.joints.len());
        for (ji, j) in self.joints.iter().enumerate() {
            if !seen_joint.insert(j.name.clone()) {
                return Err(invalid(
                    hand,
                    format!("joint `{}` is defined twice", j.name),
                ));
            }
            let p = add_link(&j.parent, &mut links);
            let c = add_link(&j.child, &mut links);
            if p == c {
                return Err(invalid(
                    hand,
                    format!(
                        "joint `{}` has link `{}` as both parent and child",
                        j.name, j.parent
                    ),
                ));
            }
            if let Some(prev) = links[c].parent_joint {
                return Err(invalid(
                    hand,
                    format!(
                        "link `{}` is the child of two joints, `{}` and `{}`: a hand must be a tree",
                        j.child, self.joints[prev].name, j.name
                    ),
                ));
            }
            links[c].parent_joint = Some(ji);
            joint_links.push((p, c));
            let o = &j.origin;
            if !(o.translation.vector.iter().all(|v| v.is_finite())
                && o.rotation.coords.iter().all(|v| v.is_finite()))
            {
                return Err(invalid(
                    hand,
                    format!("joint `{}` has a non-finite origin", j.name),
                ));
            }
        }
        for (link, &r) in &self.collision_radii {
            let li = *link_index.get(link).ok_or_else(|| {
                invalid(
                    hand,
                    format!("a collision radius is given for `{link}`, which is not a link of the model"),
                )
            })?;
            if !(r.is_finite() && r > 0.0) {
                return Err(invalid(
                    hand,
                    format!(
                        "link `{link}`: collision radius {r} must be finite and positive (metres)"
                    ),
                ));
            }
            links[li].radius = Some(r);
        }
        let roots: Vec<&str> = links
            .iter()
            .filter(|l| l.parent_joint.is_none())
            .map(|l| l.name.as_str())
            .collect();
        if roots.len() != 1 {
            return Err(invalid(
                hand,
                if roots.is_empty() {
                    "the joints form a cycle: no root link".to_string()
                } else {
                    format!(
                        "the model has {} root links {:?}; a hand needs exactly one",
                        roots.len(),
                        roots
                    )
                },
            ));
        }
        // Cycle check: walking up from every link must reach the root. Each link is walked
        // once (0: not yet, 1: on the current walk, 2: reaches the root), so the check is
        // linear in the links, also for a 10,000-joint serial chain.
        let mut state = vec![0u8; links.len()];
        let mut walk = Vec::new();
        for li in 0..links.len() {
            let mut cur = li;
            walk.clear();
            loop {
                match state[cur] {
                    2 => break,
                    1 => {
                        return Err(invalid(
                            hand,
                            format!("link `{}` lies on a cycle of joints", links[cur].name),
                        ))
                    }
                    _ => {}
                }
                state[cur] = 1;
                walk.push(cur);
                match links[cur].parent_joint {
                    Some(pj) => cur = joint_links[pj].0,
                    None => break,
                }
            }
            for &w in &walk {
                state[w] = 2;
            }
        }

        // Movable joints and actuators, in model order; mimic joints resolved transitively.
        let by_name: BTreeMap<&str, usize> = self
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.as_str(), i))
            .collect();
        let mut movable_index = vec![None; self.joints.len()];
        let mut joints: Vec<JointInfo> = Vec::new();
        let mut actuator_of: BTreeMap<usize, usize> = BTreeMap::new();
        let mut actuator_names: Vec<(String, JointKind)> = Vec::new();
        for (ji, j) in self.joints.iter().enumerate() {
            let kind = match j.kind {
                TreeJointKind::Fixed => continue,
                TreeJointKind::Revolute => JointKind::Revolute,
                TreeJointKind::Continuous => JointKind::Continuous,
                TreeJointKind::Prismatic => JointKind::Prismatic,
            };
            let limits = if kind == JointKind::Continuous {
                [f64::NEG_INFINITY, f64::INFINITY]
            } else {
                if !(j.limits[0].is_finite() && j.limits[1].is_finite())
                    || j.limits[0] > j.limits[1]
                {
                    return Err(invalid(
                        hand,
                        format!(
                            "joint `{}`: limits [{}, {}] must be finite with lower <= upper",
                            j.name, j.limits[0], j.limits[1]
                        ),
                    ));
                }
                j.limits
            };
            let n = j.axis.norm();
            if !(n.is_finite() && n > 1e-9) {
                return Err(invalid(
                    hand,
                    format!(
                        "joint `{}`: axis {:?} has no direction",
                        j.name,
                        j.axis.as_slice()
                    ),
                ));
            }
            movable_index[ji] = Some(joints.len());
            joints.push(JointInfo {
                name: j.name.clone(),
                kind,
                limits,
                coupling: Coupling::direct(usize::MAX),
                mimic: j.mimic.is_some(),
            });
            if j.mimic.is_none() {
                actuator_of.insert(ji, actuator_names.len());
                actuator_names.push((j.name.clone(), kind));
            }
        }
        if actuator_names.is_empty() {
            return Err(invalid(hand, "the model has no independent movable joint"));
        }
        for (ji, j) in self.joints.iter().enumerate() {
            let Some(mi) = movable_index[ji] else {
                continue;
            };
            let mut mult = 1.0;
            let mut off = 0.0;
            let mut cur = ji;
            let mut hops = 0;
            while let Some(m) = &self.joints[cur].mimic {
                let &master = by_name.get(m.joint.as_str()).ok_or_else(|| {
                    invalid(
                        hand,
                        format!(
                            "joint `{}` mimics `{}`, which does not exist",
                            self.joints[cur].name, m.joint
                        ),
                    )
                })?;
                if movable_index[master].is_none() {
                    return Err(invalid(
                        hand,
                        format!(
                            "joint `{}` mimics the fixed joint `{}`",
                            self.joints[cur].name, m.joint
                        ),
                    ));
                }
                if !(m.multiplier.is_finite() && m.offset.is_finite()) || m.multiplier == 0.0 {
                    return Err(invalid(
                        hand,
                        format!("joint `{}`: mimic multiplier {} and offset {} must be finite, multiplier non-zero", self.joints[cur].name, m.multiplier, m.offset),
                    ));
                }
                // q_cur = m.mult * q_master + m.off, and q_self = mult * q_cur + off
                off += mult * m.offset;
                mult *= m.multiplier;
                cur = master;
                hops += 1;
                if hops > self.joints.len() {
                    return Err(invalid(
                        hand,
                        format!("joint `{}`: its mimic relations form a cycle", j.name),
                    ));
                }
            }
            joints[mi].coupling = Coupling {
                actuator: actuator_of[&cur],
                multiplier: mult,
                offset: off,
            };
        }
        let lims = actuator_limits(hand, &joints, actuator_names.len())?;
        let actuators: Vec<ActuatorInfo> = actuator_names
            .into_iter()
            .zip(lims)
            .map(|((name, kind), limits)| ActuatorInfo {
                effort: self
                    .efforts
                    .get(&name)
                    .copied()
                    .filter(|e| e.is_finite() && *e > 0.0),
                name,
                kind,
                limits,
            })
            .collect();
        let open = crate::hand::declared_open(hand, &actuators, &self.open)?;

        if let Some(m) = self
            .meshes
            .iter()
            .find(|m| !links.iter().any(|l| l.name == m.link))
        {
            return Err(invalid(
                hand,
                format!(
                    "mesh {} is on link `{}`, which the tree has not",
                    m.file.display(),
                    m.link
                ),
            ));
        }
        let mut tree = KinematicTree {
            name,
            base: self.base,
            base_frame: Frame::of(&self.base),
            tree_joints: self.joints,
            links,
            joints,
            movable_index,
            actuators,
            reference_points: Vec::new(),
            paths: Vec::new(),
            open,
            meshes: self.meshes,
        };
        let specs = match self.reference_points {
            Some(s) => s,
            None => tree
                .default_fingertips()
                .into_iter()
                .map(|l| ReferencePointSpec {
                    name: None,
                    link: l,
                    offset: [0.0; 3],
                })
                .collect(),
        };
        tree.set_reference_points(&specs)?;
        Ok(tree)
    }
}

impl KinematicTree {
    /// The default reference points: the **fingertips**.
    ///
    /// A leaf link is a fingertip when some movable joint lies between it and the root, and the
    /// nearest such joint drives nothing but this leaf. That excludes leaves hanging off the palm
    /// through fixed joints only (Allegro's `wrist`, Panda's TCP) and sensors fixed to a link that
    /// carries whole fingers (Shadow's `imu` and `ee_link` below the wrist joints).
    pub fn default_fingertips(&self) -> Vec<String> {
        let has_children: BTreeSet<usize> = self
            .tree_joints
            .iter()
            .map(|j| self.link_index(&j.parent).unwrap())
            .collect();
        let mut tips = Vec::new();
        for (li, l) in self.links.iter().enumerate() {
            if has_children.contains(&li) {
                continue;
            }
            // nearest movable joint above
            let mut cur = li;
            let mut nearest = None;
            while let Some(pj) = self.links[cur].parent_joint {
                if self.movable_index[pj].is_some() {
                    nearest = Some(pj);
                    break;
                }
                cur = self.link_index(&self.tree_joints[pj].parent).unwrap();
            }
            let Some(nj) = nearest else { continue };
            let sub_root = self.link_index(&self.tree_joints[nj].child).unwrap();
            let leaves_below = self.leaves_below(sub_root);
            if leaves_below == 1 {
                tips.push(l.name.clone());
            }
        }
        tips
    }

    fn leaves_below(&self, link: usize) -> usize {
        let children: Vec<usize> = self
            .tree_joints
            .iter()
            .filter(|j| j.parent == self.links[link].name)
            .map(|j| self.link_index(&j.child).unwrap())
            .collect();
        if children.is_empty() {
            1
        } else {
            children.into_iter().map(|c| self.leaves_below(c)).sum()
        }
    }

    fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// The tree joints from the root to link `li`, root first.
    fn chain_to(&self, li: usize) -> Vec<usize> {
        let mut chain = Vec::new();
        let mut cur = li;
        while let Some(pj) = self.links[cur].parent_joint {
            chain.push(pj);
            cur = self.link_index(&self.tree_joints[pj].parent).unwrap();
        }
        chain.reverse();
        chain
    }

    /// Replaces the reference points (configure time; allocates).
    pub fn set_reference_points(&mut self, specs: &[ReferencePointSpec]) -> Result<(), HandError> {
        let mut points = Vec::with_capacity(specs.len());
        let mut paths = Vec::with_capacity(specs.len());
        let mut names = BTreeSet::new();
        for s in specs {
            let li = self.link_index(&s.link).ok_or_else(|| {
                let known: Vec<&str> = self.links.iter().map(|l| l.name.as_str()).collect();
                invalid(
                    &self.name,
                    format!(
                        "reference point on link `{}`, which does not exist; links are {known:?}",
                        s.link
                    ),
                )
            })?;
            if !s.offset.iter().all(|v| v.is_finite()) {
                return Err(invalid(
                    &self.name,
                    format!("reference point on `{}`: offset must be finite", s.link),
                ));
            }
            let name = s.name.clone().unwrap_or_else(|| s.link.clone());
            if !names.insert(name.clone()) {
                return Err(invalid(
                    &self.name,
                    format!("two reference points are named `{name}`"),
                ));
            }
            let chain = self.chain_to(li);
            let mut segments = Vec::new();
            let mut acc = Isometry3::identity();
            for &tj in &chain {
                let j = &self.tree_joints[tj];
                acc *= j.origin;
                let child = self.link_index(&j.child).unwrap();
                if let Some(mi) = self.movable_index[tj] {
                    let info = &self.joints[mi];
                    let axis = Unit::new_normalize(j.axis);
                    segments.push(Segment {
                        pre: acc,
                        pre_frame: Frame::of(&acc),
                        axis: Axis::of(&axis),
                        joint: mi,
                        motion: Motion {
                            kind: info.kind,
                            axis,
                            coupling: info.coupling,
                        },
                        links: vec![child],
                    });
                    acc = Isometry3::identity();
                } else if let Some(last) = segments.last_mut() {
                    last.links.push(child);
                }
            }
            let offset = Point3::new(s.offset[0], s.offset[1], s.offset[2]);
            // (Only a prefix at least as long as the previous path's own: the walk saves the
            // frame after it on the previous path's walk, which starts after its prefix.)
            let prefix = paths.last().map_or(0, |prev: &Path| {
                let shared = prev
                    .segments
                    .iter()
                    .zip(&segments)
                    .take_while(|(a, b)| a.joint == b.joint && a.pre == b.pre)
                    .count();
                if shared >= prev.prefix {
                    shared
                } else {
                    0
                }
            });
            paths.push(Path {
                prefix,
                segments,
                tail: acc,
                offset,
                point: {
                    let p = acc * offset;
                    [p.x, p.y, p.z]
                },
            });
            points.push(ReferencePoint {
                name,
                link: s.link.clone(),
                offset: s.offset,
            });
        }
        self.reference_points = points;
        self.paths = paths;
        Ok(())
    }

    /// Sets the pose of the root link in the hand's base frame.
    pub fn set_base(&mut self, base: Isometry3<f64>) {
        self.base = base;
        self.base_frame = Frame::of(&base);
    }

    /// The pose of the root link in the hand's base frame.
    pub fn base(&self) -> &Isometry3<f64> {
        &self.base
    }

    /// All joints of the tree, fixed ones included, as read from the model.
    pub fn tree_joints(&self) -> &[TreeJoint] {
        &self.tree_joints
    }

    /// All links.
    pub fn links(&self) -> &[LinkInfo] {
        &self.links
    }

    /// Poses of every link in the base frame at actuator values `q_a` (allocates; for drawing and
    /// inspection, not for control loops).
    pub fn link_poses(&self, q_a: &[f64]) -> Result<Vec<Isometry3<f64>>, HandError> {
        check_len(
            &self.name,
            "actuator vector",
            q_a.len(),
            self.actuators.len(),
        )?;
        let mut poses: Vec<Option<Isometry3<f64>>> = vec![None; self.links.len()];
        fn pose_of(
            t: &KinematicTree,
            li: usize,
            q_a: &[f64],
            poses: &mut Vec<Option<Isometry3<f64>>>,
        ) -> Isometry3<f64> {
            if let Some(p) = poses[li] {
                return p;
            }
            let p = match t.links[li].parent_joint {
                None => t.base,
                Some(tj) => {
                    let j = &t.tree_joints[tj];
                    let parent = pose_of(t, t.link_index(&j.parent).unwrap(), q_a, poses);
                    let mut m = parent * j.origin;
                    if let Some(mi) = t.movable_index[tj] {
                        let info = &t.joints[mi];
                        let q = info.coupling.apply(q_a[info.coupling.actuator]);
                        m *= joint_motion(info.kind, &Unit::new_normalize(j.axis), q);
                    }
                    m
                }
            };
            poses[li] = Some(p);
            p
        }
        for li in 0..self.links.len() {
            pose_of(self, li, q_a, &mut poses);
        }
        Ok(poses.into_iter().map(|p| p.unwrap()).collect())
    }
}

#[inline]
fn joint_motion(kind: JointKind, axis: &Unit<Vector3<f64>>, q: f64) -> Isometry3<f64> {
    match kind {
        JointKind::Prismatic => Isometry3::from_parts(
            Translation3::from(axis.into_inner() * q),
            UnitQuaternion::identity(),
        ),
        _ => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(axis, q),
        ),
    }
}

impl HandKinematics for KinematicTree {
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
        &self.reference_points
    }
    fn open_posture(&self) -> Vec<f64> {
        self.open.clone()
    }
    fn link_meshes(&self) -> &[crate::hand::LinkMesh] {
        &self.meshes
    }

    /// One walk per point ([`KinematicTree::walk`]): the joint axes and origins on the way are
    /// kept, then the columns `k_j · z_j × (p − o_j)` are formed from them.
    fn reference_kinematics(
        &self,
        q_a: &[f64],
        points: &mut [Point3<f64>],
        jac: faer::MatMut<'_, f64>,
    ) -> Result<(), HandError> {
        check_positions_args(self, q_a, points.len())?;
        check_jacobian_args(self, q_a, jac.nrows(), jac.ncols())?;
        self.walk(q_a, Some(points), Some(jac));
        Ok(())
    }

    fn link_names(&self) -> Vec<String> {
        self.links.iter().map(|l| l.name.clone()).collect()
    }

    /// One walk from the root to the link: each movable joint on the way adds
    /// `k_j · [z_j × (o_L − o_j); z_j]` (revolute) or `k_j · [z_j; 0]` (prismatic) to the column
    /// of its actuator, `o_L` the link frame's origin.
    fn link_kinematics(
        &self,
        q_a: &[f64],
        link: &str,
        mut jac: faer::MatMut<'_, f64>,
    ) -> Result<Isometry3<f64>, HandError> {
        check_len(
            &self.name,
            "actuator vector",
            q_a.len(),
            self.actuators.len(),
        )?;
        check_len(&self.name, "link Jacobian rows", jac.nrows(), 6)?;
        check_len(
            &self.name,
            "link Jacobian columns",
            jac.ncols(),
            self.actuators.len(),
        )?;
        let li = self.link_index(link).ok_or_else(|| {
            let known: Vec<&str> = self.links.iter().map(|l| l.name.as_str()).collect();
            invalid(
                &self.name,
                format!("it has no link `{link}`; its links are {known:?}"),
            )
        })?;
        let chain = self.chain_to(li);
        // Pass 1: the pose, with each movable joint's world axis and origin.
        let mut t = self.base;
        let mut axes: Vec<(Vector3<f64>, Vector3<f64>, JointKind, Coupling)> = Vec::new();
        for &tj in &chain {
            let j = &self.tree_joints[tj];
            t *= j.origin;
            if let Some(mi) = self.movable_index[tj] {
                let info = &self.joints[mi];
                let axis = Unit::new_normalize(j.axis);
                axes.push((
                    t.rotation * axis.into_inner(),
                    t.translation.vector,
                    info.kind,
                    info.coupling,
                ));
                t *= joint_motion(
                    info.kind,
                    &axis,
                    info.coupling.apply(q_a[info.coupling.actuator]),
                );
            }
        }
        jac.fill(0.0);
        let o = t.translation.vector;
        for (z, oj, kind, c) in axes {
            let (lin, ang) = match kind {
                JointKind::Prismatic => (z, Vector3::zeros()),
                _ => (z.cross(&(o - oj)), z),
            };
            for r in 0..3 {
                jac[(r, c.actuator)] += c.multiplier * lin[r];
                jac[(3 + r, c.actuator)] += c.multiplier * ang[r];
            }
        }
        Ok(t)
    }

    fn skeleton(&self, q_a: &[f64]) -> Result<Vec<[Point3<f64>; 2]>, HandError> {
        let poses = self.link_poses(q_a)?;
        let mut segs = Vec::new();
        for (li, l) in self.links.iter().enumerate() {
            if let Some(tj) = l.parent_joint {
                let parent = self.link_index(&self.tree_joints[tj].parent).unwrap();
                let a = Point3::from(poses[parent].translation.vector);
                let b = Point3::from(poses[li].translation.vector);
                if (b - a).norm() > 1e-9 {
                    segs.push([a, b]);
                }
            }
        }
        Ok(segs)
    }

    fn finger_chains(&self, q_a: &[f64]) -> Result<Vec<crate::hand::FingerChain>, HandError> {
        check_positions_args(self, q_a, self.paths.len())?;
        // How many paths each actuator moves: a finger's own actuators move one.
        let mut uses = vec![0usize; self.actuators.len()];
        for path in &self.paths {
            let mut seen = vec![false; self.actuators.len()];
            for s in &path.segments {
                seen[s.motion.coupling.actuator] = true;
            }
            for (u, s) in uses.iter_mut().zip(seen) {
                *u += s as usize;
            }
        }
        let mut out = Vec::with_capacity(self.paths.len());
        for (i, path) in self.paths.iter().enumerate() {
            let mut t = self.base;
            let mut points = Vec::new();
            let mut radii: Vec<Option<f64>> = Vec::new();
            let mut links: Vec<String> = Vec::new();
            let mut actuators = Vec::new();
            for s in &path.segments {
                t *= s.pre;
                let a = s.motion.coupling.actuator;
                if uses[a] == 1 {
                    if !actuators.contains(&a) {
                        actuators.push(a);
                    }
                    points.push(Point3::from(t.translation.vector));
                    radii.push(None);
                    links.push(self.links[s.links[0]].name.clone());
                }
                // The links this joint moves belong to the piece that starts at the last point.
                if let Some(r) = radii.last_mut() {
                    for &l in &s.links {
                        if let Some(lr) = self.links[l].radius {
                            *r = Some(r.map_or(lr, |x: f64| x.max(lr)));
                        }
                    }
                }
                let q = s.motion.coupling.apply(q_a[a]);
                t *= joint_motion(s.motion.kind, &s.motion.axis, q);
            }
            points.push(t * (path.tail * path.offset));
            if points.len() == 1 {
                radii.clear();
                links.clear();
            }
            out.push(crate::hand::FingerChain {
                reference_point: i,
                actuators,
                points,
                radii,
                links,
            });
        }
        Ok(out)
    }

    fn reference_positions(&self, q_a: &[f64], out: &mut [Point3<f64>]) -> Result<(), HandError> {
        check_positions_args(self, q_a, out.len())?;
        self.walk(q_a, Some(out), None);
        Ok(())
    }

    /// Column `a` of point `i` is `Σ_j k_j · (z_j × (p_i − o_j))` over the revolute joints `j` on
    /// the point's path driven by actuator `a` with multiplier `k_j` (`k_j · z_j` for prismatic ones).
    fn reference_jacobian(&self, q_a: &[f64], out: faer::MatMut<'_, f64>) -> Result<(), HandError> {
        check_jacobian_args(self, q_a, out.nrows(), out.ncols())?;
        self.walk(q_a, None, Some(out));
        Ok(())
    }
}

impl KinematicTree {
    /// The reference points and their Jacobian, each where asked for (the arguments checked by
    /// the caller): one walk from the root per point, in [`Frame`]s, each joint's sine and
    /// cosine formed once, and the frame after a prefix of joints that a point shares with the
    /// one before (a wrist) taken from that one's walk. The one code path of
    /// [`reference_positions`](HandKinematics::reference_positions),
    /// [`reference_jacobian`](HandKinematics::reference_jacobian) and
    /// [`reference_kinematics`](HandKinematics::reference_kinematics), so that they agree to the
    /// bit. Allocates nothing unless a chain has more than [`MAX_CHAIN`] movable joints.
    fn walk(
        &self,
        q_a: &[f64],
        mut points: Option<&mut [Point3<f64>]>,
        mut jac: Option<faer::MatMut<'_, f64>>,
    ) {
        if let Some(j) = jac.as_mut() {
            j.fill(0.0);
        }
        let longest = self
            .paths
            .iter()
            .map(|p| p.segments.len())
            .max()
            .unwrap_or(0);
        let (mut axes_s, mut origins_s) = ([[0.0; 3]; MAX_CHAIN], [[0.0; 3]; MAX_CHAIN]);
        let (mut axes_h, mut origins_h) = (Vec::new(), Vec::new());
        let (axes, origins) = if longest <= MAX_CHAIN {
            (&mut axes_s[..], &mut origins_s[..])
        } else {
            axes_h.resize(longest, [0.0; 3]);
            origins_h.resize(longest, [0.0; 3]);
            (&mut axes_h[..], &mut origins_h[..])
        };
        // Each joint's value, sine and cosine once, though several paths share it (a wrist).
        let mut motions = [(0.0, 0.0, 0.0); MAX_JOINTS];
        let cached = self.joints.len() <= MAX_JOINTS;
        if cached {
            for (m, j) in motions.iter_mut().zip(&self.joints) {
                let q = j.coupling.apply(q_a[j.coupling.actuator]);
                let (sq, cq) = if j.kind == JointKind::Prismatic {
                    (0.0, 1.0)
                } else {
                    q.sin_cos()
                };
                *m = (q, sq, cq);
            }
        }
        let base = self.base_frame;
        // The frame after the next path's shared prefix, saved on this path's walk.
        let mut saved = base;
        for (i, path) in self.paths.iter().enumerate() {
            let next_prefix = self.paths.get(i + 1).map_or(0, |p| p.prefix);
            let mut t = if path.prefix > 0 { saved } else { base };
            for (k, s) in path.segments.iter().enumerate().skip(path.prefix) {
                t.then(&s.pre_frame);
                axes[k] = t.axis(s.axis);
                origins[k] = t.t;
                let (q, sq, cq) = if cached {
                    motions[s.joint]
                } else {
                    let c = s.motion.coupling;
                    let q = c.apply(q_a[c.actuator]);
                    let (sq, cq) = q.sin_cos();
                    (q, sq, cq)
                };
                match s.motion.kind {
                    JointKind::Prismatic => {
                        for r in 0..3 {
                            t.t[r] += axes[k][r] * q;
                        }
                    }
                    _ => t.turn(s.axis, (sq, cq)),
                }
                if k + 1 == next_prefix {
                    saved = t;
                }
            }
            let d = t.rotate(&path.point);
            let p = [t.t[0] + d[0], t.t[1] + d[1], t.t[2] + d[2]];
            if let Some(out) = points.as_mut() {
                out[i] = Point3::new(p[0], p[1], p[2]);
            }
            let Some(jac) = jac.as_mut() else {
                continue;
            };
            for (k, s) in path.segments.iter().enumerate() {
                let c = s.motion.coupling;
                let z = axes[k];
                let col = match s.motion.kind {
                    JointKind::Prismatic => z,
                    _ => {
                        let o = origins[k];
                        let v = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
                        [
                            z[1] * v[2] - z[2] * v[1],
                            z[2] * v[0] - z[0] * v[2],
                            z[0] * v[1] - z[1] * v[0],
                        ]
                    }
                };
                for r in 0..3 {
                    jac[(3 * i + r, c.actuator)] += col[r] * c.multiplier;
                }
            }
        }
    }
}

/// Longest root-to-point chain of movable joints whose axes and origins
/// [`KinematicTree::walk`] keeps on the stack (longer chains keep them in a vector).
const MAX_CHAIN: usize = 32;
/// The most movable joints whose motions [`KinematicTree::walk`] forms once
/// on the stack (beyond it, per path).
const MAX_JOINTS: usize = 32;

/// A pose from URDF-style `xyz` and `rpy` (fixed-axis roll, pitch, yaw: `R = Rz(y)·Ry(p)·Rx(r)`).
pub fn pose_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rev(name: &str, parent: &str, child: &str, xyz: [f64; 3], axis: [f64; 3]) -> TreeJoint {
        TreeJoint {
            name: name.into(),
            kind: TreeJointKind::Revolute,
            parent: parent.into(),
            child: child.into(),
            origin: pose_xyz_rpy(xyz, [0.0; 3]),
            axis: Vector3::from(axis),
            limits: [-1.0, 1.0],
            mimic: None,
        }
    }

    fn planar_two_link() -> KinematicTree {
        let mut b = KinematicTreeBuilder::new("planar");
        b.joints
            .push(rev("j1", "base", "l1", [0.0; 3], [0.0, 0.0, 1.0]));
        b.joints
            .push(rev("j2", "l1", "l2", [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]));
        b.joints.push(TreeJoint {
            kind: TreeJointKind::Fixed,
            ..rev("tip", "l2", "tip", [0.5, 0.0, 0.0], [1.0, 0.0, 0.0])
        });
        b.build().unwrap()
    }

    #[test]
    fn the_link_rule_holds_the_touching_link_and_lets_the_next_one_close() {
        use crate::contact::{close_until_contact_with, Object, Shape, StopRule};
        let t = planar_two_link();
        // A ball above the first link: it meets the first link as j1 turns up.
        let ball = Object::new(
            Shape::Sphere { radius: 0.2 },
            pose_xyz_rpy([0.5, 0.45, 0.0], [0.0; 3]),
        )
        .unwrap();
        let close = |rule| {
            close_until_contact_with(&t, &ball, 0.01, 200, rule, |s, q| {
                q[0] = s;
                q[1] = s;
            })
            .unwrap()
        };
        let finger = close(StopRule::Finger);
        let link = close(StopRule::Link);
        assert!(finger.touched[0] && link.touched[0]);
        assert_eq!(finger.contact_pieces[0], vec![0]);
        assert_eq!(link.contact_pieces[0], vec![0]);
        // Both stop j1 at the same sample; the finger rule also stops j2 there...
        assert_eq!(finger.posture[0], link.posture[0]);
        assert!(
            finger.posture[0] > 0.2 && finger.posture[0] < 0.8,
            "{:?}",
            finger.posture
        );
        assert_eq!(finger.posture[1], finger.posture[0]);
        // ...the link rule lets j2 (which does not move the touching link) close to its limit.
        assert_eq!(link.posture[1], 1.0);
        // Nothing penetrates at the end.
        let chains = t.finger_chains(&link.posture).unwrap();
        assert!(ball.clearance(&chains[0].points, &[0.01, 0.01]) > -1e-9);
    }

    #[test]
    fn finger_pieces_take_their_links_collision_radii() {
        let mut b = KinematicTreeBuilder::new("planar");
        b.joints
            .push(rev("j1", "base", "l1", [0.0; 3], [0.0, 0.0, 1.0]));
        b.joints
            .push(rev("j2", "l1", "l2", [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]));
        b.joints.push(TreeJoint {
            kind: TreeJointKind::Fixed,
            ..rev("tip", "l2", "tip", [0.5, 0.0, 0.0], [1.0, 0.0, 0.0])
        });
        // l2's radius and the fixed tip link's (larger) one both belong to the second piece.
        b.collision_radii = [("l2".to_string(), 0.01), ("tip".to_string(), 0.02)].into();
        let t = b.clone().build().unwrap();
        let f = t.finger_chains(&[0.0, 0.0]).unwrap();
        assert_eq!(f[0].points.len(), 3);
        assert_eq!(f[0].radii, vec![None, Some(0.02)]);
        // The unknown first piece takes its finger's nearest known radius.
        assert_eq!(f[0].capsule_radii(0.5), vec![0.02, 0.02]);
        b.collision_radii = [("l9".to_string(), 0.01)].into();
        let e = b.clone().build().unwrap_err().to_string();
        assert!(e.contains("`l9`, which is not a link"), "{e}");
        b.collision_radii = [("l1".to_string(), -0.01)].into();
        let e = b.build().unwrap_err().to_string();
        assert!(e.contains("link `l1`: collision radius -0.01"), "{e}");
        let bare = planar_two_link().finger_chains(&[0.0, 0.0]).unwrap();
        assert_eq!(bare[0].capsule_radii(0.5), vec![0.5, 0.5]);
    }

    /// The control-loop walk (rotation matrices, coordinate axes, a shared wrist prefix) against
    /// the link poses (unit quaternions, one link at a time), on a tree with every kind of
    /// axis, origin rotation and joint: `+x`, `−y`, `z`, a general axis, a prismatic joint on a
    /// general axis, a coupled joint, origins turned about `x` and about a general axis, and
    /// three points of which two share the wrist's two joints and a third branches off it
    /// after the first.
    #[test]
    fn walk_agrees_with_the_link_poses_on_every_kind_of_axis() {
        let mut b = KinematicTreeBuilder::new("wristed");
        b.base = pose_xyz_rpy([0.01, -0.02, 0.03], [0.1, -0.2, 0.3]);
        // (name, parent, child, origin xyz, origin rpy, axis)
        type Row = (
            &'static str,
            &'static str,
            &'static str,
            [f64; 3],
            [f64; 3],
            [f64; 3],
        );
        let revolute: [Row; 7] = [
            (
                "w1",
                "base",
                "w1l",
                [0.0, 0.0, 0.1],
                [0.0; 3],
                [1.0, 0.0, 0.0],
            ),
            (
                "w2",
                "w1l",
                "palm",
                [0.0, 0.01, 0.0],
                [0.4, 0.0, 0.0],
                [0.0, -1.0, 0.0],
            ),
            (
                "a1",
                "palm",
                "a1l",
                [0.02, 0.0, 0.05],
                [0.0; 3],
                [0.0, 0.0, 1.0],
            ),
            (
                "a2",
                "a1l",
                "a2l",
                [0.0, 0.0, 0.04],
                [0.3, -0.5, 0.7],
                [1.0, 2.0, 3.0],
            ),
            (
                "b1",
                "palm",
                "b1l",
                [-0.02, 0.0, 0.05],
                [-0.6, 0.0, 0.0],
                [0.0, 1.0, 0.0],
            ),
            (
                "b2",
                "b1l",
                "b2l",
                [0.0, 0.0, 0.03],
                [0.0; 3],
                [0.0, 0.0, -1.0],
            ),
            (
                "c1",
                "w1l",
                "c1l",
                [0.0, -0.03, 0.02],
                [0.0, 0.0, 0.9],
                [0.0, 0.0, 1.0],
            ),
        ];
        for (name, parent, child, xyz, rpy, axis) in revolute {
            let mut t = rev(name, parent, child, xyz, axis);
            t.origin = pose_xyz_rpy(xyz, rpy);
            b.joints.push(t);
        }
        let mut slide = rev("s", "b2l", "b3l", [0.0, 0.0, 0.02], [0.2, 0.1, 0.0]);
        slide.kind = TreeJointKind::Prismatic;
        slide.limits = [0.0, 0.02];
        b.joints.push(slide);
        let mut coupled = rev("b4", "b3l", "b4l", [0.0, 0.0, 0.02], [1.0, 0.0, 0.0]);
        coupled.mimic = Some(Mimic {
            joint: "b2".into(),
            multiplier: 0.7,
            offset: 0.05,
        });
        b.joints.push(coupled);
        let point = |link: &str, offset| ReferencePointSpec {
            name: None,
            link: link.into(),
            offset,
        };
        b.reference_points = Some(vec![
            point("a2l", [0.0, 0.0, 0.02]),
            point("b4l", [0.01, 0.0, 0.015]),
            point("c1l", [0.0; 3]),
        ]);
        let t = b.build().unwrap();
        let prefixes: Vec<usize> = t.paths.iter().map(|p| p.prefix).collect();
        // (the third shares one joint with the second, whose own prefix is longer: it walks
        // from the root)
        assert_eq!(prefixes, [0, 2, 0]);
        let axes: Vec<String> = t.paths[1]
            .segments
            .iter()
            .map(|s| format!("{:?}", s.axis))
            .collect();
        assert!(
            axes[0].starts_with("Coordinate(0, 1.0)") && axes[1].starts_with("Coordinate(1, -1.0)")
        );
        let n = t.actuators().len();
        for seed in 0..5 {
            let q: Vec<f64> = (0..n)
                .map(|i| {
                    let [lo, hi] = t.actuators()[i].limits;
                    lo + (hi - lo) * (0.5 + 0.45 * ((seed * 7 + i * 3) as f64).sin())
                })
                .collect();
            let mut p = vec![Point3::origin(); 3];
            let mut jac = faer::Mat::zeros(9, n);
            t.reference_kinematics(&q, &mut p, jac.as_mut()).unwrap();
            let poses = t.link_poses(&q).unwrap();
            for (i, spec) in t.reference_points().iter().enumerate() {
                let li = t.link_index(&spec.link).unwrap();
                let want = poses[li] * Point3::from(spec.offset);
                assert!(
                    (p[i] - want).norm() < 1e-14,
                    "point {i}: {} vs {want}",
                    p[i]
                );
            }
            // The Jacobian against central differences of the walk's own points.
            for c in 0..n {
                let h = 1e-6;
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[c] += h;
                qm[c] -= h;
                let (mut pp, mut pm) = (vec![Point3::origin(); 3], vec![Point3::origin(); 3]);
                t.reference_positions(&qp, &mut pp).unwrap();
                t.reference_positions(&qm, &mut pm).unwrap();
                for i in 0..3 {
                    let fd = (pp[i] - pm[i]) / (2.0 * h);
                    for r in 0..3 {
                        assert!((jac[(3 * i + r, c)] - fd[r]).abs() < 1e-8, "J[{i},{c}]");
                    }
                }
            }
        }
    }

    #[test]
    fn planar_fk_matches_closed_form() {
        let t = planar_two_link();
        assert_eq!(t.reference_points()[0].link, "tip");
        let q = [0.3, -0.7];
        let mut p = [Point3::origin()];
        t.reference_positions(&q, &mut p).unwrap();
        let x = q[0].cos() + 0.5 * (q[0] + q[1]).cos();
        let y = q[0].sin() + 0.5 * (q[0] + q[1]).sin();
        assert!((p[0].x - x).abs() < 1e-12 && (p[0].y - y).abs() < 1e-12);
        let mut j = faer::Mat::zeros(3, 2);
        t.reference_jacobian(&q, j.as_mut()).unwrap();
        assert!((j[(0, 0)] + y).abs() < 1e-12);
        assert!((j[(0, 1)] + 0.5 * (q[0] + q[1]).sin()).abs() < 1e-12);
        assert!((j[(1, 0)] - x).abs() < 1e-12);
    }

    #[test]
    fn mimic_before_master_and_chained() {
        let mut b = KinematicTreeBuilder::new("m");
        let mut j2 = rev("j2", "l1", "l2", [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
        j2.mimic = Some(Mimic {
            joint: "j3".into(),
            multiplier: 2.0,
            offset: 0.1,
        });
        let mut j3 = rev("j3", "l2", "l3", [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
        j3.mimic = Some(Mimic {
            joint: "j1".into(),
            multiplier: 0.5,
            offset: 0.0,
        });
        b.joints.push(j2);
        b.joints
            .push(rev("j1", "base", "l1", [0.0; 3], [0.0, 0.0, 1.0]));
        b.joints.push(j3);
        let t = b.build().unwrap();
        assert_eq!(t.actuators().len(), 1);
        assert_eq!(t.actuators()[0].name, "j1");
        let mut q = [0.0; 3];
        t.joint_positions(&[0.4], &mut q).unwrap();
        // joints in model order: j2, j1, j3
        assert!((q[1] - 0.4).abs() < 1e-15);
        assert!((q[2] - 0.2).abs() < 1e-15);
        assert!((q[0] - (2.0 * 0.2 + 0.1)).abs() < 1e-15);
    }

    #[test]
    fn cycles_and_two_roots_are_errors() {
        let mut b = KinematicTreeBuilder::new("c");
        b.joints.push(rev("a", "x", "y", [0.0; 3], [0.0, 0.0, 1.0]));
        b.joints.push(rev("b", "u", "v", [0.0; 3], [0.0, 0.0, 1.0]));
        let e = b.build().unwrap_err().to_string();
        assert!(e.contains("2 root links"), "{e}");
        let mut b = KinematicTreeBuilder::new("c");
        let mut a = rev("a", "x", "y", [0.0; 3], [0.0, 0.0, 1.0]);
        a.mimic = Some(Mimic {
            joint: "b".into(),
            multiplier: 1.0,
            offset: 0.0,
        });
        let mut bb = rev("b", "y", "z", [0.0; 3], [0.0, 0.0, 1.0]);
        bb.mimic = Some(Mimic {
            joint: "a".into(),
            multiplier: 1.0,
            offset: 0.0,
        });
        b.joints.push(a);
        b.joints.push(bb);
        let e = b.build().unwrap_err().to_string();
        assert!(
            e.contains("no independent movable joint") || e.contains("cycle"),
            "{e}"
        );
    }
}

/// A base pose in config: `base = { xyz = [x, y, z], rpy = [r, p, y] }` (metres, radians; URDF
/// conventions). It places the model's root link in the hand's base frame, the frame in which
/// reference points and Jacobians are expressed.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(deny_unknown_fields)]
pub struct BasePose {
    #[serde(default)]
    pub xyz: [f64; 3],
    #[serde(default)]
    pub rpy: [f64; 3],
}

impl BasePose {
    pub fn isometry(&self) -> Isometry3<f64> {
        pose_xyz_rpy(self.xyz, self.rpy)
    }
}
