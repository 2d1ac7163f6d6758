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

/// Points sampled along each capsule segment.
pub const SEGMENT_SAMPLES: usize = 33;

/// An object's shape, in its own frame (centred at the origin; a cylinder's axis is z).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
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
}

/// Closes `hand` along `posture_at(s)` for `s` = 1/samples … 1, checking contact at each sample.
/// A finger whose capsules (radii from the hand's collision geometry, `default_radius` where it
/// has none) touch the object stops: its own actuators keep the values
/// of the last sample before the contact for the rest of the motion, while the other fingers go
/// on. Actuators shared by several fingers (a wrist) follow the trajectory.
pub fn close_until_contact(
    hand: &dyn HandKinematics,
    object: &Object,
    default_radius: f64,
    samples: usize,
    mut posture_at: impl FnMut(f64, &mut [f64]),
) -> Result<Closing, HandError> {
    let n = hand.n_actuators();
    let mut prev = vec![0.0; n];
    posture_at(0.0, &mut prev);
    let start = hand.finger_chains(&prev)?;
    let radii: Vec<Vec<f64>> = start
        .iter()
        .map(|f| f.capsule_radii(default_radius))
        .collect();
    let penetrating_at_start: Vec<usize> = start
        .iter()
        .filter(|f| object.touches(&f.points, &radii[f.reference_point]))
        .map(|f| f.reference_point)
        .collect();
    let nf = start.len();
    let mut stopped_at: Vec<Option<usize>> = vec![None; nf];
    for &f in &penetrating_at_start {
        stopped_at[f] = Some(0);
    }
    let mut held = prev.clone();
    let mut q = vec![0.0; n];
    for k in 1..=samples.max(1) {
        posture_at(k as f64 / samples.max(1) as f64, &mut q);
        for f in &start {
            if stopped_at[f.reference_point].is_some() {
                for &a in &f.actuators {
                    q[a] = held[a];
                }
            }
        }
        let chains = hand.finger_chains(&q)?;
        for f in &chains {
            if stopped_at[f.reference_point].is_none()
                && object.touches(&f.points, &radii[f.reference_point])
            {
                stopped_at[f.reference_point] = Some(k);
                for &a in &f.actuators {
                    held[a] = prev[a];
                    q[a] = prev[a];
                }
            }
        }
        prev.copy_from_slice(&q);
    }
    Ok(Closing {
        touched: stopped_at.iter().map(|s| s.is_some()).collect(),
        stopped_at,
        posture: prev,
        penetrating_at_start,
    })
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
