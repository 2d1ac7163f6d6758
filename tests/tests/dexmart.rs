//! The DEXMART-like hand (issue 6's hand, Ficuciello et al. §2.1): the ranges of Eq. 1–2, the
//! passive medial–distal coupling, flexion toward the palm, and a closing that stops on objects
//! of the paper's sizes.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use synhand_core::contact::{close_until_contact, Object, Shape, DEFAULT_FINGER_RADIUS};
use synhand_core::{HandKinematics, Section, SectionKind};

fn hand() -> std::sync::Arc<dyn HandKinematics> {
    synhand::registry()
        .build_hand(&Section::named(SectionKind::Source, "dexmart"))
        .unwrap()
}

#[test]
fn fifteen_actuators_with_the_ranges_of_eq_1_and_2() {
    let h = hand();
    assert_eq!(h.n_actuators(), 15);
    let deg = |n: &str| {
        let a = h.actuators().iter().find(|a| a.name == n).unwrap();
        [a.limits[0].to_degrees(), a.limits[1].to_degrees()]
    };
    let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4;
    for f in ["index", "middle", "ring", "little"] {
        assert!(close(deg(&format!("{f}_abd")), [-15.0, 15.0]), "{f}");
        assert!(close(deg(&format!("{f}_proximal")), [0.0, 90.0]), "{f}");
        assert!(close(deg(&format!("{f}_medial")), [0.0, 110.0]), "{f}");
    }
    assert!(close(deg("thumb_base"), [0.0, 90.0]));
    assert!(close(deg("thumb_abd"), [0.0, 60.0]));
    assert!(close(deg("thumb_medial"), [0.0, 90.0]));
    // The passive tendon: each distal joint follows its medial joint 1:1.
    let mut qa = vec![0.0; 15];
    let medial = h
        .actuators()
        .iter()
        .position(|a| a.name == "ring_medial")
        .unwrap();
    qa[medial] = 0.7;
    let mut q = vec![0.0; h.joints().len()];
    h.joint_positions(&qa, &mut q).unwrap();
    let j = h
        .joints()
        .iter()
        .position(|j| j.name == "ring_distal")
        .unwrap();
    assert!((q[j] - 0.7).abs() < 1e-12);
}

#[test]
fn flexion_moves_the_fingertips_toward_the_palm_side() {
    let h = hand();
    let n = h.reference_points().len();
    assert_eq!(n, 5);
    let mut open = vec![Point3::origin(); n];
    let mut bent = vec![Point3::origin(); n];
    h.reference_positions(&[0.0; 15], &mut open).unwrap();
    let mut q = vec![0.0; 15];
    for (i, a) in h.actuators().iter().enumerate() {
        if a.name.ends_with("proximal") || a.name.ends_with("medial") {
            q[i] = 0.6;
        }
    }
    h.reference_positions(&q, &mut bent).unwrap();
    for k in 1..n {
        // fingers: tips rise out of the palm's front (+z) and come back toward the wrist (−x)
        assert!(bent[k].z > open[k].z + 0.03, "finger {k}: {:?}", bent[k]);
        assert!(bent[k].x < open[k].x - 0.03, "finger {k}: {:?}", bent[k]);
    }
}

#[test]
fn closing_on_a_sphere_stops_the_fingers_at_its_surface() {
    let h = hand();
    // A 6 cm sphere held over the palm, as in a power grasp.
    let at = Isometry3::from_parts(
        Translation3::new(0.075, 0.005, 0.04),
        UnitQuaternion::identity(),
    );
    let ball = Object::new(Shape::Sphere { radius: 0.03 }, at).unwrap();
    let lim: Vec<[f64; 2]> = h.actuators().iter().map(|a| a.limits).collect();
    let names: Vec<String> = h.actuators().iter().map(|a| a.name.clone()).collect();
    let closing = close_until_contact(h.as_ref(), &ball, DEFAULT_FINGER_RADIUS, 200, |s, q| {
        for (i, n) in names.iter().enumerate() {
            let target = if n.ends_with("_abd") && !n.starts_with("thumb") {
                0.0
            } else if n == "thumb_abd" {
                0.5
            } else {
                lim[i][1]
            };
            q[i] = s * target;
        }
    })
    .unwrap();
    eprintln!(
        "touched {:?} at samples {:?}",
        closing.touched, closing.stopped_at
    );
    assert!(closing.penetrating_at_start.is_empty());
    let fingers = closing.touched.iter().filter(|t| **t).count();
    assert_eq!(
        fingers, 5,
        "the thumb opposes and every finger closes on the ball: {:?}",
        closing.touched
    );
    // Stopped fingers are at the surface: every capsule clear of the ball by at most a few mm.
    let chains = h.finger_chains(&closing.posture).unwrap();
    for (f, c) in chains.iter().enumerate() {
        if closing.touched[f] {
            let r = c.capsule_radii(DEFAULT_FINGER_RADIUS);
            let gap = ball.clearance(&c.points, &r);
            assert!((0.0..0.01).contains(&gap), "finger {f}: clearance {gap}");
        }
    }
}
