//! Kinematic contact between a hand's fingers and an object primitive, and a closing simulation
//! that stops each finger at its first contact. Shared by the muscle model's grasp execution and
//! by anything else that closes a hand on an object (the grasp net's generator,
//! `close-until-contact` steps).
//!
//! Fingers are capsules: each piece of a [`FingerChain`](crate::hand::FingerChain) swept by its
//! radius — the hand's collision geometry where the model gives one (a URDF link's cylinder,
//! capsule or sphere), else the nearest known radius on the same finger, else a default the
//! caller gives ([`FingerChain::capsule_radii`](crate::hand::FingerChain::capsule_radii)). Objects are a sphere, a finite cylinder or a box at a pose in the hand's base frame.
//! Distances are exact for points ([`Object::signed_distance`]); a segment's distance is the
//! smallest over [`SEGMENT_SAMPLES`] points along it plus its ends, which is within
//! `length / (2 · (SEGMENT_SAMPLES − 1))` of the exact value (under 1 mm for a 5 cm phalanx).
//! Everything is in metres.

use crate::error::HandError;
use crate::hand::HandKinematics;
use nalgebra::{Isometry3, Point3, Vector3};

/// Capsule radius for finger pieces whose hand gives no round collision geometry on the whole
/// finger, metres (a robot finger is typically 15-20 mm thick).
pub const DEFAULT_FINGER_RADIUS: f64 = 0.009;

/// Points sampled along each capsule segment.
pub const SEGMENT_SAMPLES: usize = 33;

/// An object's shape, in its own frame (centred at the origin; a cylinder's axis is z).
#[derive(
    Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(tag = "shape", rename_all = "lowercase", deny_unknown_fields)]
pub enum Shape {
    Sphere { radius: f64 },
    Cylinder { radius: f64, height: f64 },
    Box { size: [f64; 3] },
}

/// A shape at a pose in the hand's base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Object {
    pub shape: Shape,
    pub pose: Isometry3<f64>,
}

impl Object {
    /// Checks the dimensions: finite and positive.
    pub fn new(shape: Shape, pose: Isometry3<f64>) -> Result<Self, String> {
        let dims: Vec<f64> = match shape {
            Shape::Sphere { radius } => vec![radius],
            Shape::Cylinder { radius, height } => vec![radius, height],
            Shape::Box { size } => size.to_vec(),
        };
        if dims.iter().any(|d| !(d.is_finite() && *d > 0.0)) {
            return Err(format!(
                "object dimensions must be finite and positive, found {dims:?} (metres)"
            ));
        }
        Ok(Self { shape, pose })
    }

    /// Signed distance from `p` to the surface: negative inside.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        let l = self.pose.inverse_transform_point(p);
        match self.shape {
            Shape::Sphere { radius } => l.coords.norm() - radius,
            Shape::Cylinder { radius, height } => {
                let dr = (l.x * l.x + l.y * l.y).sqrt() - radius;
                let dz = l.z.abs() - 0.5 * height;
                box_like(&[dr, dz])
            }
            Shape::Box { size } => box_like(&[
                l.x.abs() - 0.5 * size[0],
                l.y.abs() - 0.5 * size[1],
                l.z.abs() - 0.5 * size[2],
            ]),
        }
    }

    /// The point of the surface nearest to `p` and the surface's outward unit normal there, in
    /// the base frame (exact for the three shapes; for a point inside, the nearest face's point).
    /// `None` only for a point exactly on a sphere's centre or a cylinder's axis inside it,
    /// where no nearest point is unique.
    pub fn surface_point(&self, p: &Point3<f64>) -> Option<(Point3<f64>, Vector3<f64>)> {
        let l = self.pose.inverse_transform_point(p);
        let (q, n) = match self.shape {
            Shape::Sphere { radius } => {
                let d = l.coords.norm();
                if d < 1e-12 {
                    return None;
                }
                let n = l.coords / d;
                (Point3::from(n * radius), n)
            }
            Shape::Cylinder { radius, height } => {
                let h = 0.5 * height;
                let rho = (l.x * l.x + l.y * l.y).sqrt();
                let radial = if rho > 1e-12 {
                    Vector3::new(l.x / rho, l.y / rho, 0.0)
                } else {
                    Vector3::zeros()
                };
                let sz = if l.z >= 0.0 { 1.0 } else { -1.0 };
                let inside = rho <= radius && l.z.abs() <= h;
                if inside {
                    // The nearer of the side and the cap.
                    if radius - rho < h - l.z.abs() {
                        if rho <= 1e-12 {
                            return None;
                        }
                        (
                            Point3::new(radial.x * radius, radial.y * radius, l.z),
                            radial,
                        )
                    } else {
                        (Point3::new(l.x, l.y, sz * h), Vector3::new(0.0, 0.0, sz))
                    }
                } else {
                    let rc = rho.min(radius);
                    let zc = l.z.clamp(-h, h);
                    let q = Point3::new(radial.x * rc, radial.y * rc, zc);
                    let d = l - q;
                    let dn = d.norm();
                    if dn < 1e-15 {
                        return None;
                    }
                    (q, d / dn)
                }
            }
            Shape::Box { size } => {
                let h = Vector3::new(0.5 * size[0], 0.5 * size[1], 0.5 * size[2]);
                let inside = (0..3).all(|k| l[k].abs() <= h[k]);
                if inside {
                    let k = (0..3)
                        .min_by(|&a, &b| (h[a] - l[a].abs()).total_cmp(&(h[b] - l[b].abs())))
                        .unwrap();
                    let mut q = l;
                    let s = if l[k] >= 0.0 { 1.0 } else { -1.0 };
                    q[k] = s * h[k];
                    let mut n = Vector3::zeros();
                    n[k] = s;
                    (q, n)
                } else {
                    let q = Point3::new(
                        l.x.clamp(-h.x, h.x),
                        l.y.clamp(-h.y, h.y),
                        l.z.clamp(-h.z, h.z),
                    );
                    let d = l - q;
                    (q, d / d.norm())
                }
            }
        };
        Some((self.pose * q, self.pose.rotation * n))
    }

    /// The smallest signed distance from the segment `a`–`b` to the surface (sampled, see the
    /// module docs).
    pub fn segment_distance(&self, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
        let d: Vector3<f64> = b - a;
        (0..SEGMENT_SAMPLES)
            .map(|k| {
                let s = k as f64 / (SEGMENT_SAMPLES - 1) as f64;
                self.signed_distance(&(a + d * s))
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether a chain of capsules touches (or penetrates) the object: piece `k` runs from
    /// `points[k]` to `points[k + 1]` with radius `radii[k]`.
    pub fn touches(&self, points: &[Point3<f64>], radii: &[f64]) -> bool {
        self.clearance(points, radii) <= 0.0
    }

    /// The smallest gap between a chain of capsules and the object's surface (negative: the
    /// deepest penetration), metres; `+∞` for a chain of fewer than two points.
    pub fn clearance(&self, points: &[Point3<f64>], radii: &[f64]) -> f64 {
        points
            .windows(2)
            .zip(radii)
            .map(|(w, r)| self.segment_distance(&w[0], &w[1]) - r)
            .fold(f64::INFINITY, f64::min)
    }
}

/// The `[object]` section of a config: the object a hand closes on (`close-until-contact` steps),
/// in the **target hand's base frame**, metres and radians.
///
/// ```toml
/// [object]
/// shape = "cylinder"        # sphere | cylinder | box
/// radius = 0.033            # sphere, cylinder
/// height = 0.115            # cylinder (its axis is its own z)
/// # size = [0.05, 0.05, 0.1]  # box
/// xyz = [0.05, 0.0, 0.35]   # position
/// rpy = [0.0, 1.5708, 0.0]  # roll, pitch, yaw (URDF convention)
/// mass = 0.2                # optional, kg: close-until-contact steps then squeeze
/// friction = 0.5            # optional: Coulomb μ between fingers and object
/// stiffness = 1000.0        # optional: contact stiffness, N/m
/// ```
///
/// The physical properties are read into [`ObjectProperties`](crate::grasp::ObjectProperties).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObjectSettings {
    pub shape: ShapeKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 3]>,
    #[serde(default)]
    pub xyz: [f64; 3],
    #[serde(default)]
    pub rpy: [f64; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
}

/// The shapes an `[object]` can have.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum ShapeKind {
    Sphere,
    Cylinder,
    Box,
}

impl ObjectSettings {
    /// The object's mass, friction and contact stiffness, checked.
    pub fn properties(&self) -> Result<crate::grasp::ObjectProperties, (&'static str, String)> {
        let p = crate::grasp::ObjectProperties {
            mass: self.mass,
            friction: self.friction,
            stiffness: self.stiffness,
        };
        p.check()?;
        Ok(p)
    }

    /// The object, or the field that is wrong and why.
    pub fn object(&self) -> Result<Object, (&'static str, String)> {
        let need = |v: Option<f64>, field: &'static str| {
            v.ok_or((
                field,
                format!("a {:?} needs `{field}` (metres)", self.shape).to_lowercase(),
            ))
        };
        let refuse = |present: bool, field: &'static str| {
            if present {
                Err((
                    field,
                    format!("`{field}` does not apply to a {:?}", self.shape).to_lowercase(),
                ))
            } else {
                Ok(())
            }
        };
        let shape = match self.shape {
            ShapeKind::Sphere => {
                refuse(self.height.is_some(), "height")?;
                refuse(self.size.is_some(), "size")?;
                Shape::Sphere {
                    radius: need(self.radius, "radius")?,
                }
            }
            ShapeKind::Cylinder => {
                refuse(self.size.is_some(), "size")?;
                Shape::Cylinder {
                    radius: need(self.radius, "radius")?,
                    height: need(self.height, "height")?,
                }
            }
            ShapeKind::Box => {
                refuse(self.radius.is_some(), "radius")?;
                refuse(self.height.is_some(), "height")?;
                Shape::Box {
                    size: self.size.ok_or((
                        "size",
                        "a box needs `size` = [x, y, z] (metres)".to_string(),
                    ))?,
                }
            }
        };
        let field = match self.shape {
            ShapeKind::Box => "size",
            _ => "radius",
        };
        for (f, v) in [("xyz", self.xyz), ("rpy", self.rpy)] {
            if v.iter().any(|x| !x.is_finite()) {
                return Err((f, format!("expected finite numbers, found {v:?}")));
            }
        }
        let pose = crate::tree::pose_xyz_rpy(self.xyz, self.rpy);
        Object::new(shape, pose).map_err(|m| (field, m))
    }
}

/// The signed distance of a box-like shape from its per-axis excesses.
fn box_like(excess: &[f64]) -> f64 {
    let outside: f64 = excess
        .iter()
        .map(|e| e.max(0.0).powi(2))
        .sum::<f64>()
        .sqrt();
    let inside = excess
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        .min(0.0);
    outside + inside
}

/// What a closing simulation ended with.
#[derive(Debug, Clone, PartialEq)]
pub struct Closing {
    /// Per finger (reference point): whether it touched the object.
    pub touched: Vec<bool>,
    /// The sample at which each finger stopped (`None`: it never touched).
    pub stopped_at: Vec<Option<usize>>,
    /// The final posture (actuators).
    pub posture: Vec<f64>,
    /// Fingers already in contact at the first sample (the start posture penetrates the object).
    pub penetrating_at_start: Vec<usize>,
    /// Per finger: the pieces of its [`FingerChain`](crate::hand::FingerChain) that touched, in
    /// the order they did (piece `k` runs from `points[k]` to `points[k + 1]`; the last piece
    /// is the fingertip's phalanx).
    pub contact_pieces: Vec<Vec<usize>>,
}

/// What stops when a finger touches the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StopRule {
    /// The whole finger: every actuator of its own holds at the last sample before the contact.
    #[default]
    Finger,
    /// The touching link and the ones before it (GraspIt!'s auto-grasp rule): the actuators that
    /// move the touching piece hold; actuators further out go on, so a finger whose proximal
    /// phalanx touches first wraps its medial and distal phalanges round the object.
    Link,
}

/// Stops fingers at their first contact with an object along a stream of postures: each sample
/// goes through [`apply`](Self::apply), which puts back the held actuators and stops what now
/// touches, at its previous sample. Under [`StopRule::Finger`] a touching finger's own actuators
/// all hold; under [`StopRule::Link`] only those that move the touching piece. Actuators shared
/// by several fingers (a wrist) follow the stream. Capsule radii come from the hand's collision
/// geometry, `default_radius` where it has none.
pub struct ContactHold<'h> {
    hand: &'h dyn HandKinematics,
    object: Object,
    rule: StopRule,
    radii: Vec<Vec<f64>>,
    actuators: Vec<Vec<usize>>,
    /// Per finger, per piece: the finger's own actuators that move the piece.
    piece_actuators: Vec<Vec<Vec<usize>>>,
    stopped_at: Vec<Option<usize>>,
    contact_pieces: Vec<Vec<usize>>,
    is_held: Vec<bool>,
    held: Vec<f64>,
    prev: Vec<f64>,
    samples: usize,
    penetrating_at_start: Vec<usize>,
}

/// Which of each finger's own actuators move each of its pieces, found by turning each actuator
/// a little at `start` and seeing which chain points move (so it holds for any
/// [`HandKinematics`], built-in, URDF or loaded from a library). Piece `k` moves when point
/// `k + 1` does.
fn piece_actuators(
    hand: &dyn HandKinematics,
    start: &[f64],
    chains: &[crate::hand::FingerChain],
) -> Result<Vec<Vec<Vec<usize>>>, HandError> {
    const TURN: f64 = 1e-3;
    let limits: Vec<[f64; 2]> = hand.actuators().iter().map(|a| a.limits).collect();
    let mut q = start.to_vec();
    let mut out = Vec::with_capacity(chains.len());
    for (f, chain) in chains.iter().enumerate() {
        let pieces = chain.points.len().saturating_sub(1);
        let mut moves = vec![Vec::new(); pieces];
        for &a in &chain.actuators {
            // Turn inside the range where there is room on the upper side, else downward.
            let d = if start[a] + TURN <= limits[a][1] {
                TURN
            } else {
                -TURN
            };
            q[a] = start[a] + d;
            let turned = hand.finger_chains(&q)?;
            q[a] = start[a];
            let Some(c) = turned.get(f) else { continue };
            for (k, m) in moves.iter_mut().enumerate() {
                if (c.points[k + 1] - chain.points[k + 1]).norm() > 1e-9 {
                    m.push(a);
                }
            }
        }
        out.push(moves);
    }
    Ok(out)
}

impl<'h> ContactHold<'h> {
    /// Starts at posture `start` (the last posture before the stream). Fingers that already
    /// touch there are stopped at once (see [`Self::penetrating_at_start`]).
    pub fn new(
        hand: &'h dyn HandKinematics,
        object: &Object,
        default_radius: f64,
        start: &[f64],
    ) -> Result<Self, HandError> {
        Self::with_rule(hand, object, default_radius, start, StopRule::Finger)
    }

    /// As [`new`](Self::new), stopping by `rule`.
    pub fn with_rule(
        hand: &'h dyn HandKinematics,
        object: &Object,
        default_radius: f64,
        start: &[f64],
        rule: StopRule,
    ) -> Result<Self, HandError> {
        let chains = hand.finger_chains(start)?;
        let radii: Vec<Vec<f64>> = chains
            .iter()
            .map(|f| f.capsule_radii(default_radius))
            .collect();
        let penetrating_at_start: Vec<usize> = chains
            .iter()
            .filter(|f| object.touches(&f.points, &radii[f.reference_point]))
            .map(|f| f.reference_point)
            .collect();
        let mut stopped_at = vec![None; chains.len()];
        let mut is_held = vec![false; start.len()];
        for &f in &penetrating_at_start {
            stopped_at[f] = Some(0);
            for &a in &chains[f].actuators {
                is_held[a] = true;
            }
        }
        let piece_actuators = match rule {
            StopRule::Finger => Vec::new(),
            StopRule::Link => piece_actuators(hand, start, &chains)?,
        };
        Ok(Self {
            hand,
            object: *object,
            rule,
            radii,
            actuators: chains.iter().map(|f| f.actuators.clone()).collect(),
            piece_actuators,
            stopped_at,
            contact_pieces: vec![Vec::new(); chains.len()],
            is_held,
            held: start.to_vec(),
            prev: start.to_vec(),
            samples: 0,
            penetrating_at_start,
        })
    }

    /// Holds the stopped fingers in `q` (one sample of the stream) and stops those that touch.
    ///
    /// Under [`StopRule::Link`], holding the actuators of one piece changes where the pieces
    /// beyond it are, so the check repeats until nothing new touches (at most once per actuator).
    pub fn apply(&mut self, q: &mut [f64]) -> Result<(), HandError> {
        self.samples += 1;
        for (a, v) in q.iter_mut().enumerate() {
            if self.is_held[a] {
                *v = self.held[a];
            }
        }
        for _ in 0..=q.len() {
            let chains = self.hand.finger_chains(q)?;
            let mut held_more = false;
            for f in &chains {
                let i = f.reference_point;
                let r = &self.radii[i];
                match self.rule {
                    StopRule::Finger => {
                        if self.stopped_at[i].is_some() || !self.object.touches(&f.points, r) {
                            continue;
                        }
                        self.stopped_at[i] = Some(self.samples);
                        self.contact_pieces[i] = touching_pieces(&self.object, &f.points, r);
                        for j in 0..self.actuators[i].len() {
                            self.hold(self.actuators[i][j], q);
                        }
                    }
                    StopRule::Link => {
                        for k in touching_pieces(&self.object, &f.points, r) {
                            let acts = &self.piece_actuators[i][k];
                            if acts.iter().all(|&a| self.is_held[a]) {
                                continue;
                            }
                            self.stopped_at[i].get_or_insert(self.samples);
                            if !self.contact_pieces[i].contains(&k) {
                                self.contact_pieces[i].push(k);
                            }
                            for j in 0..self.piece_actuators[i][k].len() {
                                held_more |= self.hold(self.piece_actuators[i][k][j], q);
                            }
                        }
                    }
                }
            }
            if !held_more {
                break;
            }
        }
        self.prev.copy_from_slice(q);
        Ok(())
    }

    /// Holds actuator `a` at its previous sample; `true` if it was not held yet.
    fn hold(&mut self, a: usize, q: &mut [f64]) -> bool {
        let new = !self.is_held[a];
        if new {
            self.is_held[a] = true;
            self.held[a] = self.prev[a];
        }
        q[a] = self.held[a];
        new
    }

    /// Moves the held actuators' values by `delta` (per actuator; ignored for the others): a
    /// squeeze beyond the contact posture, which the hold then keeps.
    pub fn offset_held(&mut self, delta: &[f64]) {
        for (a, d) in delta.iter().enumerate().take(self.held.len()) {
            if self.is_held[a] {
                self.held[a] += d;
                self.prev[a] = self.held[a];
            }
        }
    }

    /// Whether actuator `a` is held.
    pub fn is_held(&self, a: usize) -> bool {
        self.is_held.get(a).copied().unwrap_or(false)
    }

    /// Per finger: the pieces that touched, in order.
    pub fn contact_pieces(&self) -> &[Vec<usize>] {
        &self.contact_pieces
    }

    /// Per finger (reference point): the sample (1-based; 0: at the start) at which it stopped.
    pub fn stopped_at(&self) -> &[Option<usize>] {
        &self.stopped_at
    }

    /// Fingers already in contact at the start posture.
    pub fn penetrating_at_start(&self) -> &[usize] {
        &self.penetrating_at_start
    }

    /// The last posture put out.
    pub fn posture(&self) -> &[f64] {
        &self.prev
    }
}

/// Closes `hand` along `posture_at(s)` for `s` = 1/samples … 1, checking contact at each sample
/// ([`ContactHold`]): a finger whose capsules touch the object keeps its own actuators at the
/// last sample before the contact for the rest of the motion, while the other fingers go on.
pub fn close_until_contact(
    hand: &dyn HandKinematics,
    object: &Object,
    default_radius: f64,
    samples: usize,
    posture_at: impl FnMut(f64, &mut [f64]),
) -> Result<Closing, HandError> {
    close_until_contact_with(
        hand,
        object,
        default_radius,
        samples,
        StopRule::Finger,
        posture_at,
    )
}

/// As [`close_until_contact`], stopping by `rule`.
pub fn close_until_contact_with(
    hand: &dyn HandKinematics,
    object: &Object,
    default_radius: f64,
    samples: usize,
    rule: StopRule,
    mut posture_at: impl FnMut(f64, &mut [f64]),
) -> Result<Closing, HandError> {
    let n = hand.n_actuators();
    let mut q = vec![0.0; n];
    posture_at(0.0, &mut q);
    let mut hold = ContactHold::with_rule(hand, object, default_radius, &q, rule)?;
    for k in 1..=samples.max(1) {
        posture_at(k as f64 / samples.max(1) as f64, &mut q);
        hold.apply(&mut q)?;
    }
    Ok(Closing {
        touched: hold.stopped_at().iter().map(|s| s.is_some()).collect(),
        stopped_at: hold.stopped_at().to_vec(),
        posture: hold.posture().to_vec(),
        penetrating_at_start: hold.penetrating_at_start().to_vec(),
        contact_pieces: hold.contact_pieces().to_vec(),
    })
}

/// The pieces of a capsule chain that touch the object.
fn touching_pieces(object: &Object, points: &[Point3<f64>], radii: &[f64]) -> Vec<usize> {
    points
        .windows(2)
        .zip(radii)
        .enumerate()
        .filter(|(_, (w, r))| object.segment_distance(&w[0], &w[1]) - *r <= 0.0)
        .map(|(k, _)| k)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn signed_distances_of_the_three_shapes() {
        let at = |x: f64, y: f64, z: f64| {
            Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
        };
        let s = Object::new(Shape::Sphere { radius: 0.05 }, at(1.0, 0.0, 0.0)).unwrap();
        assert!((s.signed_distance(&Point3::new(1.1, 0.0, 0.0)) - 0.05).abs() < 1e-12);
        assert!((s.signed_distance(&Point3::new(1.0, 0.0, 0.0)) + 0.05).abs() < 1e-12);
        let c = Object::new(
            Shape::Cylinder {
                radius: 0.033,
                height: 0.12,
            },
            at(0.0, 0.0, 0.0),
        )
        .unwrap();
        assert!((c.signed_distance(&Point3::new(0.05, 0.0, 0.0)) - 0.017).abs() < 1e-12);
        assert!((c.signed_distance(&Point3::new(0.0, 0.0, 0.08)) - 0.02).abs() < 1e-12);
        // beyond the rim: the distance to the edge circle
        let d = c.signed_distance(&Point3::new(0.036, 0.0, 0.064));
        assert!((d - 0.005).abs() < 1e-12, "{d}");
        let b = Object::new(
            Shape::Box {
                size: [0.1, 0.2, 0.3],
            },
            at(0.0, 0.0, 0.0),
        )
        .unwrap();
        assert!((b.signed_distance(&Point3::new(0.0, 0.0, 0.0)) + 0.05).abs() < 1e-12);
        assert!((b.signed_distance(&Point3::new(0.06, 0.0, 0.0)) - 0.01).abs() < 1e-12);
        // a rotated cylinder: axis along x
        let r = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        );
        let cx = Object::new(
            Shape::Cylinder {
                radius: 0.01,
                height: 1.0,
            },
            r,
        )
        .unwrap();
        assert!(cx.signed_distance(&Point3::new(0.4, 0.0, 0.0)) < 0.0);
        assert!(Object::new(Shape::Sphere { radius: -1.0 }, at(0.0, 0.0, 0.0)).is_err());
    }

    #[test]
    fn a_segment_through_an_object_touches_it() {
        let o = Object::new(Shape::Sphere { radius: 0.02 }, Isometry3::identity()).unwrap();
        let pts = [Point3::new(-0.1, 0.0, 0.0), Point3::new(0.1, 0.0, 0.0)];
        assert!(o.touches(&pts, &[0.0]));
        let far = [Point3::new(-0.1, 0.05, 0.0), Point3::new(0.1, 0.05, 0.0)];
        assert!(!o.touches(&far, &[0.01]));
        assert!(o.touches(&far, &[0.031]));
        assert!((o.clearance(&far, &[0.01]) - 0.02).abs() < 1e-12);
    }
}
