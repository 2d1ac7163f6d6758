//! What the page draws of a hand at a posture, as JSON, in the hand's base frame (metres).
//!
//! - `capsules`: `[ax, ay, az, bx, by, bz, r]` per finger piece: the segment between two joint
//!   origins (or the last joint and the fingertip) swept by the radius of the hand's collision
//!   geometry ([`FingerChain::capsule_radii`](synhand_core::FingerChain::capsule_radii),
//!   [`DEFAULT_FINGER_RADIUS`] where the model gives none).
//! - `bones`: `[ax, ay, az, bx, by, bz]` per segment of the skeleton (every link, palm and wrist
//!   included), drawn thin.
//! - `points`: the reference points, `{"name", "p": [x, y, z]}`.
//!
//! Contacts ([`contacts`]) are found as the grasp analysis finds them
//! ([`synhand_grasp::contacts::pieces_near`], [`synhand_grasp::contacts::contacts_from_closing`]):
//! every finger piece within [`synhand_render::CONTACT_TOLERANCE`] of the object's surface.

use nalgebra::Point3;
use serde_json::{json, Value};
use synhand_core::contact::{Object, Shape, DEFAULT_FINGER_RADIUS};
use synhand_core::{HandError, HandKinematics};

fn seg(a: &Point3<f64>, b: &Point3<f64>) -> [f64; 6] {
    [a.x, a.y, a.z, b.x, b.y, b.z]
}

/// The capsules, skeleton (cropped at the fingers' ball), palm and reference points of `hand` at
/// actuator values `q`: the SVG pictures' [`synhand_render::figure`], as JSON.
pub fn hand(hand: &dyn HandKinematics, q: &[f64]) -> Result<Value, HandError> {
    let f = synhand_render::figure(hand, q, "")?;
    let p3 = |p: &Point3<f64>| [p.x, p.y, p.z];
    let capsules: Vec<[f64; 7]> = f
        .capsules
        .iter()
        .map(|([a, b], r)| [a.x, a.y, a.z, b.x, b.y, b.z, *r])
        .collect();
    let bones: Vec<[f64; 6]> = f.segments.iter().map(|[a, b]| seg(a, b)).collect();
    let points: Vec<Value> = f
        .points
        .iter()
        .map(|(name, p)| json!({"name": name, "p": p3(p)}))
        .collect();
    let palm: Vec<[f64; 3]> = f.palm.iter().map(p3).collect();
    Ok(json!({"capsules": capsules, "bones": bones, "points": points, "palm": palm}))
}

/// The pose of each of the hand's link meshes ([`HandKinematics::link_meshes`]) in its base
/// frame at `q`, column-major 4 × 4 (the link's pose times the visual's origin); `null` for a
/// mesh whose link cannot be placed.
pub fn mesh_poses(hand: &dyn HandKinematics, q: &[f64]) -> Vec<Option<Vec<f64>>> {
    let mut jac = synhand_core::faer::Mat::<f64>::zeros(6, hand.n_actuators());
    hand.link_meshes()
        .iter()
        .map(|m| {
            hand.link_kinematics(q, &m.link, jac.as_mut())
                .ok()
                .map(|pose| (pose * m.origin).to_homogeneous().as_slice().to_vec())
        })
        .collect()
}

/// An object as the page draws it: its shape and dimensions (metres) and its pose in the target
/// hand's base frame as a column-major 4 × 4 matrix (three.js's `Matrix4.fromArray` order).
pub fn object(object: &Object) -> Value {
    let pose: Vec<f64> = object.pose.to_homogeneous().as_slice().to_vec();
    let shape = match object.shape {
        Shape::Sphere { radius } => json!({"shape": "sphere", "radius": radius}),
        Shape::Cylinder { radius, height } => {
            json!({"shape": "cylinder", "radius": radius, "height": height})
        }
        Shape::Box { size } => json!({"shape": "box", "size": size}),
    };
    json!({"shape": shape, "pose": pose})
}

/// The contacts of `hand` at `q` with `object`: per touching finger piece, the point on the
/// object's surface, the inward normal (into the object) and the finger. Empty when nothing
/// touches.
pub fn contacts(hand: &dyn HandKinematics, q: &[f64], object: &Object) -> Vec<Value> {
    synhand_grasp::contacts::touching(
        hand,
        q,
        object,
        DEFAULT_FINGER_RADIUS,
        synhand_render::CONTACT_TOLERANCE,
    )
    .unwrap_or_default()
    .iter()
    .map(|c| {
        json!({
            "point": [c.point.x, c.point.y, c.point.z],
            "normal": [c.normal.x, c.normal.y, c.normal.z],
            "finger": c.finger, "link": c.link,
        })
    })
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;

    #[test]
    fn an_object_pose_is_column_major() {
        let o = Object::new(
            Shape::Sphere { radius: 0.03 },
            Isometry3::translation(0.1, 0.2, 0.3),
        )
        .unwrap();
        let v = object(&o);
        let pose: Vec<f64> = serde_json::from_value(v["pose"].clone()).unwrap();
        assert_eq!(&pose[12..15], &[0.1, 0.2, 0.3]);
        assert_eq!(v["shape"]["radius"], 0.03);
    }
}
