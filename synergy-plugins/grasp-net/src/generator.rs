//! The grasp generator: it closes a DEXMART-like hand on a sphere or a cylinder and stops each
//! link at contact. It stands in for the 36 human grasps Ficuciello et al. mapped joint to joint
//! (§2.2) and for the mapped grasps of their training and test objects (§2.3, §3.2), which we do
//! not have.
//!
//! # How a grasp is generated
//!
//! Frames are the hand's base frame: `x` toward the fingers, `y` radial (toward the thumb), `z`
//! out of the palm's front. The palm's front face is the plane `z = 0`.
//!
//! - **Power** (the object against the palm, every digit wraps it): the object rests on the
//!   palm, [`PALM_GAP`] off its face, centred under the proximal phalanges ([`POWER_X`]); a
//!   cylinder lies across the palm (its axis along `y`). Each finger's proximal and medial joints
//!   close together toward their upper limits; the thumb swings into opposition
//!   (`thumb_base`, `thumb_abd`) in the first half of the closing and flexes throughout. Fingers
//!   spread in proportion to a sphere's diameter and stay parallel on a cylinder.
//! - **Precision** (fingertips only): the digits close with the proximal joints leading and the
//!   medial joints nearly straight, so the fingertip pads meet the object. The object is placed
//!   where the fingertips of the digits taking part meet a ball of its size: at the centroid of
//!   those fingertips at the point of the closing where their mean distance from that centroid is
//!   the object's radius plus a finger's. A sphere is pinched by the thumb and the
//!   [`precision_fingers`] nearest the index (fewer for smaller spheres); the fingers not taking
//!   part curl into the palm. A cylinder, whose side offers room to every finger (§2.3), is held
//!   by all five digits.
//!
//! Closing runs from the open hand in [`SAMPLES`] steps under
//! `StopRule::Link` ([`synhand_core::contact::StopRule`]): a link that touches holds the
//! joints that move it, the joints beyond it go on, and what has not touched by the end of the
//! closing ends at its target. Capsule radii come from the URDF's collision cylinders.

use crate::objects::{GraspSpec, GraspType, ObjectShape};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use synhand_core::contact::DEFAULT_FINGER_RADIUS;
use synhand_core::contact::{close_until_contact_with, Object, Shape, StopRule};
use synhand_core::HandKinematics;

/// Closing samples from the open hand to the closing's end.
pub const SAMPLES: usize = 400;
/// Gap between the palm's front face and an object in a power grasp, metres.
pub const PALM_GAP: f64 = 0.002;
/// Where a power-grasped object's centre lies along the palm (`x`), metres: over the finger
/// roots, at the palm's distal edge, so the proximal phalanges close on it and the outer ones wrap.
pub const POWER_X: f64 = 0.085;
/// The end of a precision closing, radians: finger proximal and medial flexion, thumb abduction
/// (toward the fingers) and thumb medial flexion; there the index and thumb tips meet.
pub const PINCH: [f64; 4] = [1.30, 0.70, 0.35, 0.17];
/// The plane the thumb moves in when opposed, `y`, metres (the DEXMART-like hand's).
pub const POWER_THUMB_Y: f64 = 0.035;
/// Where the thumb's root lies along the palm (`x`), metres (the DEXMART-like hand's).
pub const THUMB_ROOT_X: f64 = 0.030;
/// Room left between a power-grasped object and the rising thumb, metres.
pub const THUMB_CLEARANCE: f64 = 0.008;
/// How far past a planned posture [`Generator::execute`] commands the hand, as a fraction of
/// the path from the start: a position-controlled hand is commanded beyond the planned grasp so
/// that links a few degrees short of the object still close onto it.
pub const EXECUTE_OVERSHOOT: f64 = 1.3;
/// The digits, in the hand's reference-point order.
pub const DIGITS: [&str; 5] = ["thumb", "index", "middle", "ring", "little"];

/// The actuators of a DEXMART-like hand, by role.
#[derive(Debug, Clone)]
struct Layout {
    /// Per finger (index..little): abduction, proximal, medial.
    fingers: [[usize; 3]; 4],
    /// thumb_base, thumb_abd, thumb_medial.
    thumb: [usize; 3],
    limits: Vec<[f64; 2]>,
}

impl Layout {
    fn of(hand: &dyn HandKinematics) -> Result<Self, String> {
        let find = |n: &str| {
            hand.actuator_index(n).ok_or_else(|| {
                format!(
                    "the grasp generator needs a DEXMART-like hand with actuator `{n}`; hand `{}` has {:?}",
                    hand.name(),
                    hand.actuators().iter().map(|a| a.name.as_str()).collect::<Vec<_>>()
                )
            })
        };
        let mut fingers = [[0; 3]; 4];
        for (k, f) in DIGITS[1..].iter().enumerate() {
            fingers[k] = [
                find(&format!("{f}_abd"))?,
                find(&format!("{f}_proximal"))?,
                find(&format!("{f}_medial"))?,
            ];
        }
        let thumb = [
            find("thumb_base")?,
            find("thumb_abd")?,
            find("thumb_medial")?,
        ];
        let refs: Vec<&str> = hand
            .reference_points()
            .iter()
            .map(|r| r.name.as_str())
            .collect();
        if refs.len() != 5 {
            return Err(format!(
                "the grasp generator needs five fingertips (thumb, index, middle, ring, little); hand `{}` has reference points {refs:?}",
                hand.name()
            ));
        }
        Ok(Self {
            fingers,
            thumb,
            limits: hand.actuators().iter().map(|a| a.limits).collect(),
        })
    }

    fn upper(&self, a: usize) -> f64 {
        self.limits[a][1]
    }
}

/// Fingers (besides the thumb) that take part in a precision grasp of a sphere of `diameter`:
/// the index alone under 3.5 cm, index and middle under 5.5 cm, three fingers under 7.5 cm, all
/// four above.
pub fn precision_fingers(diameter: f64) -> usize {
    if diameter < 0.035 {
        1
    } else if diameter < 0.055 {
        2
    } else if diameter < 0.075 {
        3
    } else {
        4
    }
}

/// One digit's contacts in a generated grasp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DigitContact {
    pub digit: String,
    /// Whether any of its links touched the object.
    pub touched: bool,
    /// The links that touched, as pieces of its chain (the last is the fingertip's phalanx).
    pub pieces: Vec<usize>,
    /// Whether only the fingertip's phalanx touched.
    pub fingertip_only: bool,
}

/// A generated grasp: the object, the posture the closing stopped at and the contacts.
#[derive(Debug, Clone)]
pub struct GeneratedGrasp {
    pub spec: GraspSpec,
    /// The object, in the hand's base frame.
    pub object: Object,
    /// The final posture, actuator order, radians.
    pub posture: Vec<f64>,
    pub digits: Vec<DigitContact>,
}

impl GeneratedGrasp {
    /// Digits that touched the object.
    pub fn digits_touching(&self) -> usize {
        self.digits.iter().filter(|d| d.touched).count()
    }
}

/// Closes a DEXMART-like hand on the objects of `specs`.
pub struct Generator<'h> {
    hand: &'h dyn HandKinematics,
    layout: Layout,
}

impl<'h> Generator<'h> {
    /// Fails unless `hand` has the DEXMART-like actuators and five fingertips.
    pub fn new(hand: &'h dyn HandKinematics) -> Result<Self, String> {
        Ok(Self {
            layout: Layout::of(hand)?,
            hand,
        })
    }

    /// The closing's posture at `s` in [0, 1] (0: the open hand).
    fn closing(&self, spec: &GraspSpec, s: f64, q: &mut [f64]) {
        let l = &self.layout;
        q.iter_mut().for_each(|v| *v = 0.0);
        let early = (2.0 * s).min(1.0);
        match spec.grasp {
            GraspType::Power => {
                let spread = match spec.shape {
                    ObjectShape::Sphere => {
                        0.2 * (spec.diameter / crate::objects::DIAMETER_RANGE[1])
                    }
                    ObjectShape::Cylinder => 0.0,
                };
                for (k, f) in l.fingers.iter().enumerate() {
                    q[f[0]] = s * spread * [1.0, 0.33, -0.33, -1.0][k];
                    q[f[1]] = s * l.upper(f[1]);
                    q[f[2]] = s * l.upper(f[2]);
                }
                // The thumb rises into opposition first, then tilts toward the fingers and
                // flexes round the object.
                let rise = (s / 0.4).min(1.0);
                let wrap = ((s - 0.4) / 0.6).clamp(0.0, 1.0);
                q[l.thumb[0]] = rise * l.upper(l.thumb[0]);
                q[l.thumb[1]] = wrap * 0.5 * l.upper(l.thumb[1]);
                q[l.thumb[2]] = wrap * l.upper(l.thumb[2]);
            }
            GraspType::Precision => {
                let n = match spec.shape {
                    ObjectShape::Sphere => precision_fingers(spec.diameter),
                    ObjectShape::Cylinder => 4,
                };
                for (k, f) in l.fingers.iter().enumerate() {
                    if k < n {
                        q[f[1]] = s * PINCH[0];
                        q[f[2]] = s * PINCH[1];
                    } else {
                        // Not taking part: curl into the palm, out of the way, early.
                        q[f[1]] = early * l.upper(f[1]);
                        q[f[2]] = early * l.upper(f[2]);
                    }
                }
                // The thumb is opposed before the closing starts (the pre-shape).
                q[l.thumb[0]] = l.upper(l.thumb[0]);
                q[l.thumb[1]] = s * PINCH[2];
                q[l.thumb[2]] = s * PINCH[3];
            }
        }
    }

    /// Digits taking part in the grasp (0 = thumb).
    fn taking_part(&self, spec: &GraspSpec) -> Vec<usize> {
        match (spec.grasp, spec.shape) {
            (GraspType::Precision, ObjectShape::Sphere) => {
                (0..=precision_fingers(spec.diameter)).collect()
            }
            _ => (0..5).collect(),
        }
    }

    /// Where the object goes, in the hand's base frame.
    fn placement(&self, spec: &GraspSpec) -> Result<Isometry3<f64>, String> {
        let r = 0.5 * spec.diameter;
        let axis_y = match spec.shape {
            ObjectShape::Sphere => UnitQuaternion::identity(),
            ObjectShape::Cylinder => {
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
            }
        };
        match spec.grasp {
            // The fingers' axes lie in the palm's plane, so the object rests on the front of
            // their capsules; a sphere sits toward the thumb (whose plane is y = 35 mm) by as
            // much as it needs to meet it.
            GraspType::Power => {
                let y = match spec.shape {
                    ObjectShape::Sphere => {
                        (POWER_THUMB_Y - 0.8 * (r + DEFAULT_FINGER_RADIUS)).max(0.0)
                    }
                    ObjectShape::Cylinder => 0.0,
                };
                // Far enough along the palm that the thumb rises into opposition clear of it.
                let x = POWER_X.max(THUMB_ROOT_X + r + DEFAULT_FINGER_RADIUS + THUMB_CLEARANCE);
                Ok(Isometry3::from_parts(
                    Translation3::new(x, y, r + DEFAULT_FINGER_RADIUS + PALM_GAP),
                    axis_y,
                ))
            }
            GraspType::Precision => {
                let fingers: Vec<usize> = self.taking_part(spec)[1..].to_vec();
                let n = self.hand.reference_points().len();
                let mut q = vec![0.0; self.hand.n_actuators()];
                let mut tips = vec![Point3::origin(); n];
                let target = r + DEFAULT_FINGER_RADIUS;
                // The opposition axis: from the thumb's tip to the centroid of the fingers' tips
                // (the two virtual fingers). Its midpoint is the object's centre; half its length
                // (across a cylinder's axis, in x-z) is the object's radius plus a finger's.
                let mut axis_at = |s: f64| {
                    self.closing(spec, s, &mut q);
                    self.hand
                        .reference_positions(&q, &mut tips)
                        .map_err(|e| e.to_string())?;
                    let vf2 = fingers
                        .iter()
                        .fold(Vector3::zeros(), |acc, &d| acc + tips[d].coords)
                        / fingers.len() as f64;
                    let mut d = vf2 - tips[0].coords;
                    if spec.shape == ObjectShape::Cylinder {
                        d.y = 0.0;
                    }
                    Ok::<_, String>((
                        tips[0].coords + 0.5 * (vf2 - tips[0].coords),
                        0.5 * d.norm(),
                    ))
                };
                let (_, h0) = axis_at(0.0)?;
                let (_, h1) = axis_at(1.0)?;
                if !(h1 < target && target < h0) {
                    return Err(format!(
                        "{}: half the thumb-to-fingers span runs from {:.1} to {:.1} mm over the closing, which does not include the object's radius plus a finger's, {:.1} mm",
                        spec.label(),
                        h0 * 1e3,
                        h1 * 1e3,
                        target * 1e3
                    ));
                }
                // The span shrinks as the digits close: find where it is the target.
                let (mut lo, mut hi) = (0.0, 1.0);
                let mut c = Vector3::zeros();
                for _ in 0..50 {
                    let mid = 0.5 * (lo + hi);
                    let (cm, hm) = axis_at(mid)?;
                    c = cm;
                    if hm > target {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                if spec.shape == ObjectShape::Cylinder {
                    c.y = 0.0;
                }
                Ok(Isometry3::from_parts(Translation3::from(c), axis_y))
            }
        }
    }

    /// Generates one grasp.
    pub fn generate(&self, spec: &GraspSpec) -> Result<GeneratedGrasp, String> {
        self.close(spec, None)
    }

    /// Executes a grasp planned elsewhere (the net's posture `target`) on the object of `spec`,
    /// placed as [`generate`](Self::generate) places it: the hand goes from the same start
    /// posture straight toward `target` in joint space and on past it by
    /// [`EXECUTE_OVERSHOOT`] (clamped to the limits), each link stopping at contact. What
    /// touches, and with which links, is the grasp the plan gives.
    pub fn execute(&self, spec: &GraspSpec, target: &[f64]) -> Result<GeneratedGrasp, String> {
        if target.len() != self.hand.n_actuators() || target.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "{}: the planned posture must hold {} finite values",
                spec.label(),
                self.hand.n_actuators()
            ));
        }
        let mut start = vec![0.0; target.len()];
        self.closing(spec, 0.0, &mut start);
        let mut t: Vec<f64> = start
            .iter()
            .zip(target)
            .map(|(a, b)| a + EXECUTE_OVERSHOOT * (b - a))
            .collect();
        synhand_core::hand::clamp_to_limits(self.hand.actuators(), &mut t);
        self.close(spec, Some(&t))
    }

    fn close(&self, spec: &GraspSpec, target: Option<&[f64]>) -> Result<GeneratedGrasp, String> {
        let r = 0.5 * spec.diameter;
        let shape = match spec.shape {
            ObjectShape::Sphere => Shape::Sphere { radius: r },
            ObjectShape::Cylinder => Shape::Cylinder {
                radius: r,
                height: spec.height(),
            },
        };
        let object = Object::new(shape, self.placement(spec)?)?;
        let closing = close_until_contact_with(
            self.hand,
            &object,
            DEFAULT_FINGER_RADIUS,
            SAMPLES,
            StopRule::Link,
            |s, q| match target {
                None => self.closing(spec, s, q),
                Some(t) => {
                    self.closing(spec, 0.0, q);
                    q.iter_mut().zip(t).for_each(|(v, t)| *v += s * (t - *v));
                }
            },
        )
        .map_err(|e| e.to_string())?;
        if !closing.penetrating_at_start.is_empty() {
            return Err(format!(
                "{}: the open hand already touches the object (digits {:?})",
                spec.label(),
                closing.penetrating_at_start
            ));
        }
        let chains = self
            .hand
            .finger_chains(&closing.posture)
            .map_err(|e| e.to_string())?;
        let digits = chains
            .iter()
            .map(|c| {
                let f = c.reference_point;
                let pieces = closing.contact_pieces[f].clone();
                let last = c.points.len().saturating_sub(2);
                DigitContact {
                    digit: DIGITS.get(f).unwrap_or(&"?").to_string(),
                    touched: closing.touched[f],
                    fingertip_only: !pieces.is_empty() && pieces.iter().all(|&p| p == last),
                    pieces,
                }
            })
            .collect();
        Ok(GeneratedGrasp {
            spec: *spec,
            object,
            posture: closing.posture,
            digits,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use synhand_core::{Registry, Section, SectionKind};

    fn hand(name: &str) -> std::sync::Arc<dyn HandKinematics> {
        let mut r = Registry::new();
        r.add_plugin(&synhand_hand_urdf::UrdfHandsPlugin);
        r.build_hand(&Section::named(SectionKind::Source, name))
            .unwrap()
    }

    fn at_surface(h: &dyn HandKinematics, g: &GeneratedGrasp) {
        let chains = h.finger_chains(&g.posture).unwrap();
        for (c, d) in chains.iter().zip(&g.digits) {
            let gap = g
                .object
                .clearance(&c.points, &c.capsule_radii(DEFAULT_FINGER_RADIUS));
            assert!(
                gap > 0.0,
                "{}: {} penetrates by {gap}",
                g.spec.label(),
                d.digit
            );
            if d.touched {
                assert!(
                    gap < 0.003,
                    "{}: {} stopped {gap} m off",
                    g.spec.label(),
                    d.digit
                );
            }
        }
    }

    #[test]
    fn precision_grasps_use_fingertips_and_fewer_fingers_for_small_spheres() {
        let h = hand("dexmart");
        let g = Generator::new(h.as_ref()).unwrap();
        for (d, digits) in [(0.02, 2), (0.045, 3), (0.093, 5)] {
            let spec = GraspSpec::new(ObjectShape::Sphere, d, GraspType::Precision);
            let grasp = g.generate(&spec).unwrap();
            assert_eq!(grasp.digits_touching(), digits, "{:?}", grasp.digits);
            assert!(grasp.digits[0].touched, "the thumb opposes");
            assert!(grasp
                .digits
                .iter()
                .filter(|d| d.touched)
                .all(|d| d.fingertip_only));
            at_surface(h.as_ref(), &grasp);
        }
    }

    #[test]
    fn power_grasps_wrap_the_object_with_every_digit() {
        let h = hand("dexmart");
        let g = Generator::new(h.as_ref()).unwrap();
        let spec = GraspSpec::new(ObjectShape::Cylinder, 0.05, GraspType::Power);
        let grasp = g.generate(&spec).unwrap();
        assert_eq!(grasp.digits_touching(), 5, "{:?}", grasp.digits);
        // proximal phalanges (piece 1) close on it and the outer phalanges go on to wrap it
        let wraps = grasp.digits[1..]
            .iter()
            .filter(|d| d.pieces.contains(&1) && d.pieces.len() > 1)
            .count();
        assert!(wraps >= 3, "{:?}", grasp.digits);
        at_surface(h.as_ref(), &grasp);
        // Executing the generated posture itself gives the same contacts.
        let again = g.execute(&spec, &grasp.posture).unwrap();
        assert_eq!(again.digits_touching(), 5);
    }

    #[test]
    fn a_hand_without_the_dexmart_actuators_is_refused_by_name() {
        let h = hand("allegro");
        let e = Generator::new(h.as_ref()).err().unwrap();
        assert!(
            e.contains("actuator `index_abd`") && e.contains("allegro"),
            "{e}"
        );
        let d = hand("dexmart");
        let g = Generator::new(d.as_ref()).unwrap();
        let spec = GraspSpec::new(ObjectShape::Sphere, 0.05, GraspType::Power);
        assert!(g
            .execute(&spec, &[f64::NAN; 15])
            .unwrap_err()
            .contains("finite"));
        assert!(g.execute(&spec, &[0.0; 3]).is_err());
    }
}
