//! The paper's §IV grasps (Fig. 3 and 4: palmar pinch, tripod, tripod with the index left out by
//! the contact scheme, large diameter, fixed hook) against a can-sized cylinder on the shipped
//! Shadow hand, each with the can in a documented pose relative to the palm.
//!
//! ## The palm frame
//!
//! Origin: the centre of the palm's front (palmar) face, the point (11, −12, 42) mm of the URDF's
//! `palm` link (its collision boxes end at y = −12 mm on the palmar side and span z = −3 … 87 mm).
//! Axes, as the [`Scene::centre`] coordinates are written:
//!
//! - **normal** `n`: out of the palm (the URDF palm link's −y);
//! - **distal** `d`: along the fingers, towards the fingertips (+z); the knuckles (MCP joints)
//!   lie at d ≈ 53 mm;
//! - **radial** `r`: across the palm towards the index and thumb (+x); the middle finger lies at
//!   r ≈ 0, the index at +22 mm, the little finger at −44 mm.
//!
//! The can is a cylinder of radius 33 mm (a standard 330 ml can) and height 115 mm. As in the
//! paper (§IV-B: "the hand has to be placed carefully", "the hand has to be placed very close"),
//! each grasp has its own hand placement; [`Scene::why`] says why each pose is where it is, and
//! [`palm_clearance`] checks that the can never cuts into the palm.
//!
//! Each grasp starts from the open hand with the target's parameters except closure 0 and
//! adduction 0 (fingers spread, §IV-B: "the initial configuration of the hand specifies abducted
//! fingers, while the final one is adducted") and closes linearly in parameter space.

use crate::execution::{execute, GraspResult};
use crate::source::MuscleSource;
use crate::taxonomy::{Digit, Request, Target};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use synhand_core::contact::{Object, Shape};
use synhand_core::{HandKinematics, KinematicTree};

/// The can: radius 33 mm, height 115 mm.
pub const CAN: Shape = Shape::Cylinder {
    radius: 0.033,
    height: 0.115,
};

/// Interpolation samples of a scene's execution (1 % of the motion each).
pub const SAMPLES: usize = 100;

/// The palm's front-face centre in the URDF `palm` link frame, metres.
const PALM_FACE: [f64; 3] = [0.011, -0.012, 0.042];

/// The palm's collision volume in the `palm` link frame (the bounding box of the URDF's two main
/// palm boxes): centre and size, metres.
const PALM_BOX: ([f64; 3], [f64; 3]) = ([0.011, 0.0, 0.042], [0.062, 0.024, 0.090]);

/// Directions of the palm frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    Normal,
    Distal,
    Radial,
}

/// One of the paper's grasps with the can's pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// A short id (`palmar-pinch`).
    pub id: &'static str,
    pub request: Request,
    /// The can's centre in the palm frame (normal, distal, radial), metres.
    pub centre: [f64; 3],
    /// The palm-frame direction of the can's axis.
    pub axis: Axis,
    /// Why the can is placed there.
    pub why: &'static str,
}

/// The palm frame (see the module docs) in the hand's base frame. Its coordinates are written
/// (normal, distal, radial); normal × distal points ulnar, so as a basis it is left-handed, and it
/// maps points and directions rather than being an [`Isometry3`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PalmFrame {
    pub origin: Point3<f64>,
    pub normal: Vector3<f64>,
    pub distal: Vector3<f64>,
    pub radial: Vector3<f64>,
}

impl PalmFrame {
    /// The frame from the tree's `palm` link at rest (the model keeps the wrist at 0).
    pub fn of(hand: &KinematicTree) -> Result<Self, String> {
        let palm = palm_pose(hand)?;
        Ok(Self {
            origin: palm * Point3::from(PALM_FACE),
            normal: palm * -Vector3::y(),
            distal: palm * Vector3::z(),
            radial: palm * Vector3::x(),
        })
    }

    /// The base-frame point of palm coordinates `[n, d, r]`, metres.
    pub fn point(&self, c: [f64; 3]) -> Point3<f64> {
        self.origin + self.normal * c[0] + self.distal * c[1] + self.radial * c[2]
    }

    /// The palm coordinates `[n, d, r]` of a base-frame point.
    pub fn coords(&self, p: &Point3<f64>) -> [f64; 3] {
        let v = p - self.origin;
        [
            v.dot(&self.normal),
            v.dot(&self.distal),
            v.dot(&self.radial),
        ]
    }

    /// The base-frame direction of a palm axis.
    pub fn axis(&self, a: Axis) -> Vector3<f64> {
        match a {
            Axis::Normal => self.normal,
            Axis::Distal => self.distal,
            Axis::Radial => self.radial,
        }
    }
}

/// The pose of the `palm` link in the hand's base frame, at rest.
fn palm_pose(hand: &KinematicTree) -> Result<Isometry3<f64>, String> {
    let li = hand
        .links()
        .iter()
        .position(|l| l.name == "palm")
        .ok_or_else(|| format!("hand `{}` has no link named `palm`", hand.name()))?;
    let poses = hand
        .link_poses(&vec![0.0; hand.n_actuators()])
        .map_err(|e| e.to_string())?;
    Ok(poses[li])
}

impl Scene {
    /// The can in the hand's base frame.
    pub fn object(&self, palm: &PalmFrame) -> Object {
        // The cylinder's own axis is z; turn it onto the palm axis (any turn about it will do).
        let rot = UnitQuaternion::rotation_between(&Vector3::z(), &palm.axis(self.axis))
            .unwrap_or_else(|| {
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
            });
        let c = palm.point(self.centre);
        Object::new(
            CAN,
            Isometry3::from_parts(Translation3::from(c.coords), rot),
        )
        .expect("the can's dimensions are positive")
    }

    /// The start: the target's parameters with the hand open (closure 0) and the fingers spread
    /// (adduction 0).
    pub fn start(&self) -> Result<[f64; 5], String> {
        let mut p = self
            .request
            .resolve()
            .map_err(|e| e.to_string())?
            .parameters;
        p[3] = 0.0;
        p[4] = 0.0;
        Ok(p)
    }

    /// Executes the scene's grasp on `hand` driven by `model`.
    pub fn run(&self, model: &MuscleSource, hand: &KinematicTree) -> Result<GraspResult, String> {
        let palm = PalmFrame::of(hand)?;
        let request = self.request.resolve().map_err(|e| e.to_string())?;
        execute(
            model,
            hand,
            &self.start()?,
            &request,
            &self.object(&palm),
            SAMPLES,
        )
    }
}

/// The smallest signed distance from the palm's collision volume to the object's surface,
/// metres, over a grid of points filling the volume (2 mm or finer): negative when the object
/// cuts into the palm.
pub fn palm_clearance(hand: &KinematicTree, object: &Object) -> Result<f64, String> {
    let palm = palm_pose(hand)?;
    let (c, size) = PALM_BOX;
    let steps = size.map(|s| (s / 0.002).ceil() as usize);
    let mut min = f64::INFINITY;
    for i in 0..=steps[0] {
        for j in 0..=steps[1] {
            for k in 0..=steps[2] {
                let f = |n: usize, m: usize, axis: usize| {
                    c[axis] - 0.5 * size[axis] + size[axis] * n as f64 / m as f64
                };
                let p = Point3::new(f(i, steps[0], 0), f(j, steps[1], 1), f(k, steps[2], 2));
                min = min.min(object.signed_distance(&(palm * p)));
            }
        }
    }
    Ok(min)
}

fn grasp(name: &str, contact: Option<Vec<Digit>>) -> Request {
    Request {
        target: Target::Grasp(name.into()),
        contact,
    }
}

/// Where the pinch, tripod and modified-tripod scenes put the can (one scene, as Fig. 3(b)–(d)).
const PRECISION_CAN: [f64; 3] = [0.070, 0.080, 0.030];

/// The five scenes of §IV. Every can stands along the radial axis: the hand comes at a standing
/// can from its side, thumb up, as the paper's arm reaches the can on its table.
pub fn scenes() -> Vec<Scene> {
    vec![
        Scene {
            id: "palmar-pinch",
            request: grasp("Palmar Pinch", None),
            centre: PRECISION_CAN,
            axis: Axis::Radial,
            why: "Fig. 3(b): the can 37 mm clear of the palm, its centre 27 mm beyond the knuckles \
                  and 30 mm towards the thumb, so the fingertips close on its far side and the \
                  thumb on its near side; the other fingers curl under it",
        },
        Scene {
            id: "tripod",
            request: grasp("Tripod", None),
            centre: PRECISION_CAN,
            axis: Axis::Radial,
            why: "Fig. 3(c): the pinch's can; the fingers parameter (0.25) adds the middle finger",
        },
        Scene {
            id: "tripod-without-index",
            request: grasp("Tripod", Some(vec![Digit::Thumb, Digit::Middle])),
            centre: PRECISION_CAN,
            axis: Axis::Radial,
            why: "Fig. 3(d): the same can and grasp id, with the contact scheme thumb + middle, \
                  which leaves the index's own muscles out so it curls past the can",
        },
        Scene {
            id: "large-diameter",
            request: grasp("Large Diameter", None),
            centre: [0.040, 0.070, -0.010],
            axis: Axis::Radial,
            why: "Fig. 4(c): the hand very close (the can 7 mm from the palm), the can across the \
                  proximal phalanges and centred on the four fingers (they lie at r = 22 … −44 mm), \
                  so every finger wraps it and the thumb closes over it",
        },
        Scene {
            id: "fixed-hook",
            request: grasp("Fixed Hook", None),
            centre: [0.060, 0.110, -0.010],
            axis: Axis::Radial,
            why: "§IV-B's fourth scene: the can 27 mm clear of the palm, across the middle \
                  phalanges (57 mm beyond the knuckles) and centred on the four fingers, which \
                  curl and hook over it; the adducted thumb stays along the palm",
        },
    ]
}

/// The scene with this id.
pub fn scene(id: &str) -> Result<Scene, String> {
    scenes().into_iter().find(|s| s.id == id).ok_or_else(|| {
        format!(
            "unknown scene `{id}`: the scenes are {}",
            scenes().iter().map(|s| s.id).collect::<Vec<_>>().join(", ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palm_coordinates_round_trip_and_a_bad_scene_is_named() {
        let f = PalmFrame {
            origin: Point3::new(0.1, 0.2, 0.3),
            normal: Vector3::x(),
            distal: Vector3::z(),
            radial: Vector3::y(),
        };
        let p = f.point([0.01, 0.02, 0.03]);
        let c = f.coords(&p);
        for (a, b) in c.iter().zip([0.01, 0.02, 0.03]) {
            assert!((a - b).abs() < 1e-15);
        }
        let e = scene("tripple").unwrap_err();
        assert!(
            e.contains("unknown scene `tripple`") && e.contains("fixed-hook"),
            "{e}"
        );
        assert_eq!(scenes().len(), 5);
    }
}
