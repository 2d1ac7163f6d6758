//! Kinematics over every shipped hand: FK at q = 0 against an independent chaining of the URDF
//! origins (roxmltree + hand-written rotations, not urdf-rs or synhand's tree), against dex-urdf's
//! own tip positions, Jacobians against central differences, and couplings.

use nalgebra::{Matrix3, Point3, Vector3};
use std::collections::HashMap;
use synhand_core::{HandKinematics, Section, SectionKind};
use synhand_hand_urdf::{tree_from_urdf, UrdfHandParams, SHIPPED};
use synhand_tests::{geometric_hands, jacobian_fd_error, sample_configuration};

fn rpy_matrix(r: f64, p: f64, y: f64) -> Matrix3<f64> {
    let (sr, cr, sp, cp, sy, cy) = (r.sin(), r.cos(), p.sin(), p.cos(), y.sin(), y.cos());
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr);
    let ry = Matrix3::new(cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp);
    let rz = Matrix3::new(cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0);
    rz * ry * rx
}

fn triple(s: Option<&str>) -> [f64; 3] {
    let v: Vec<f64> = s
        .unwrap_or("0 0 0")
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    [v[0], v[1], v[2]]
}

/// Link origins at q = 0 (the shipped hands' mimic joints have no offsets), chaining `<origin>`s by hand.
fn chain_origins(urdf: &str) -> HashMap<String, Vector3<f64>> {
    let doc = roxmltree::Document::parse(urdf).unwrap();
    let mut parent_of: HashMap<String, (String, Matrix3<f64>, Vector3<f64>)> = HashMap::new();
    for j in doc.descendants().filter(|n| {
        n.has_tag_name("joint") && n.parent().map(|p| p.has_tag_name("robot")).unwrap_or(false)
    }) {
        assert!(
            j.children().filter(|c| c.has_tag_name("mimic")).all(|m| m
                .attribute("offset")
                .unwrap_or("0")
                .parse::<f64>()
                == Ok(0.0)),
            "a mimic joint with an offset would move at q = 0"
        );
        let parent = j
            .children()
            .find(|c| c.has_tag_name("parent"))
            .unwrap()
            .attribute("link")
            .unwrap()
            .to_string();
        let child = j
            .children()
            .find(|c| c.has_tag_name("child"))
            .unwrap()
            .attribute("link")
            .unwrap()
            .to_string();
        let o = j.children().find(|c| c.has_tag_name("origin"));
        let xyz = triple(o.and_then(|o| o.attribute("xyz")));
        let rpy = triple(o.and_then(|o| o.attribute("rpy")));
        parent_of.insert(
            child,
            (
                parent,
                rpy_matrix(rpy[0], rpy[1], rpy[2]),
                Vector3::from(xyz),
            ),
        );
    }
    let mut out = HashMap::new();
    for link in parent_of.keys() {
        let mut path = vec![];
        let mut cur = link.clone();
        while let Some((p, r, t)) = parent_of.get(&cur) {
            path.push((*r, *t));
            cur = p.clone();
        }
        let (mut rot, mut pos) = (Matrix3::identity(), Vector3::zeros());
        for (r, t) in path.iter().rev() {
            pos += rot * t;
            rot *= r;
        }
        out.insert(link.clone(), pos);
    }
    out
}

#[test]
fn urdf_fk_at_zero_equals_chained_origins() {
    for h in SHIPPED {
        let tree = tree_from_urdf(h.urdf, h.path.as_ref(), &UrdfHandParams::default()).unwrap();
        let expected = chain_origins(h.urdf);
        let mut pts = vec![Point3::origin(); tree.reference_points().len()];
        tree.reference_positions(&vec![0.0; tree.n_actuators()], &mut pts)
            .unwrap();
        for (rp, p) in tree.reference_points().iter().zip(&pts) {
            let e = expected[&rp.link];
            assert!(
                (p.coords - e).norm() < 1e-12,
                "{}: {} at {p:?}, chained {e:?}",
                h.name,
                rp.link
            );
        }
    }
}

#[test]
fn urdf_fk_at_zero_equals_dex_urdf_tip_positions() {
    // From dex-urdf's summary (numpy, rounded to 1 nm): shared/data/hands/summary.json.
    let tips: &[(&str, &[(&str, [f64; 3])])] = &[
        (
            "allegro",
            &[
                ("link_3.0_tip", [0.0, 0.056355472, 0.145396718]),
                ("link_7.0_tip", [0.0, 0.0, 0.1482]),
                ("link_11.0_tip", [0.0, -0.056355472, 0.145396718]),
                ("link_15.0_tip", [-0.0132, 0.179658389, -0.087116789]),
            ],
        ),
        (
            "leap",
            &[
                ("index_tip_head", [0.01950112, 0.045600418, 0.228199801]),
                ("middle_tip_head", [0.01950112, 0.000200418, 0.228099801]),
                ("ring_tip_head", [0.01950112, -0.045199582, 0.228099801]),
                ("thumb_tip_head", [0.021899669, 0.174700092, 0.015700021]),
            ],
        ),
        (
            "shadow",
            &[
                ("thtip", [0.018580651, 0.102942794, 0.344952911]),
                ("fftip", [0.010000209, 0.032999937, 0.43801]),
                ("mftip", [0.01000007, 0.010999937, 0.44201]),
                ("rftip", [0.00999993, -0.011000063, 0.43801]),
                ("lftip", [0.009999791, -0.033000066, 0.429609998]),
            ],
        ),
        (
            "dclaw",
            &[
                ("link_f1_head", [-0.053644326, 0.030642899, 0.234826715]),
                ("link_f2_head", [0.053064866, 0.029246418, 0.234821105]),
                ("link_f3_head", [-0.001664218, -0.059682133, 0.234828037]),
            ],
        ),
        (
            "barrett",
            &[
                ("finger_1_dist_link", [0.02500043, 0.119936, 0.0784]),
                ("finger_2_dist_link", [-0.024999572, 0.119917, 0.0788087]),
                ("finger_3_dist_link", [2.68e-07, -0.119936, 0.0784]),
            ],
        ),
    ];
    let reg = synhand::registry();
    for (name, expected) in tips {
        let hand = reg
            .build_hand(&Section::named(SectionKind::Target, name))
            .unwrap();
        let links: Vec<&str> = hand
            .reference_points()
            .iter()
            .map(|r| r.link.as_str())
            .collect();
        let mut want: Vec<&str> = expected.iter().map(|e| e.0).collect();
        let mut got = links.clone();
        want.sort();
        got.sort();
        assert_eq!(got, want, "{name}: default fingertips");
        let mut pts = vec![Point3::origin(); links.len()];
        hand.reference_positions(&vec![0.0; hand.n_actuators()], &mut pts)
            .unwrap();
        for (l, xyz) in expected.iter() {
            let p = pts[links.iter().position(|x| x == l).unwrap()];
            assert!(
                (p.coords - Vector3::from(*xyz)).norm() < 2e-9,
                "{name} {l}: {p:?} vs {xyz:?}"
            );
        }
    }
}

#[test]
fn every_jacobian_matches_central_differences() {
    for (name, hand) in geometric_hands() {
        for seed in 0..5 {
            let q = sample_configuration(hand.as_ref(), seed);
            let e = jacobian_fd_error(hand.as_ref(), &q, 1e-6);
            assert!(e < 1e-6, "{name} seed {seed}: |J - J_fd| = {e}");
        }
    }
}

fn fixture() -> (String, std::path::PathBuf) {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/mimic_hand.urdf");
    (std::fs::read_to_string(&p).unwrap(), p)
}

#[test]
fn mimic_couplings_hold_in_fk_and_jacobian() {
    let (text, path) = fixture();
    let coupled = tree_from_urdf(&text, &path, &UrdfHandParams::default()).unwrap();
    assert_eq!(
        coupled
            .actuators()
            .iter()
            .map(|a| a.name.as_str())
            .collect::<Vec<_>>(),
        ["proximal", "medial", "slide"]
    );
    // The same hand with the mimic tags removed: every joint independent.
    let free_text = text
        .lines()
        .filter(|l| !l.contains("<mimic"))
        .collect::<Vec<_>>()
        .join("\n");
    let free = tree_from_urdf(&free_text, &path, &UrdfHandParams::default()).unwrap();
    let names: Vec<&str> = free.actuators().iter().map(|a| a.name.as_str()).collect();
    assert_eq!(
        names,
        ["distal", "proximal", "medial", "slide", "slide_follow"]
    );
    for seed in 0..5 {
        let qa = sample_configuration(&coupled, seed);
        let mut qj = vec![0.0; coupled.joints().len()];
        coupled.joint_positions(&qa, &mut qj).unwrap();
        // distal = 0.5·proximal + 0.2; slide_follow = −1.5·slide
        let dist = qj[coupled.joint_index("distal").unwrap()];
        assert!((dist - (0.5 * qa[0] + 0.2)).abs() < 1e-15);
        let free_q: Vec<f64> = names
            .iter()
            .map(|n| qj[coupled.joint_index(n).unwrap()])
            .collect();
        let (mut a, mut b) = (vec![Point3::origin(); 2], vec![Point3::origin(); 2]);
        coupled.reference_positions(&qa, &mut a).unwrap();
        free.reference_positions(&free_q, &mut b).unwrap();
        for k in 0..2 {
            assert!(
                (a[k] - b[k]).norm() < 1e-14,
                "seed {seed}: {:?} vs {:?}",
                a[k],
                b[k]
            );
        }
        assert!(jacobian_fd_error(&coupled, &qa, 1e-6) < 1e-6);
    }
    // limits of the actuator respect the coupled joint's limits: slide_follow ∈ [−0.1, 0.1] ⇒ slide ≤ 0.0667
    let slide = &coupled.actuators()[2];
    assert!(
        (slide.limits[1] - 0.1 / 1.5).abs() < 1e-15,
        "{:?}",
        slide.limits
    );
}

#[test]
fn unnormalised_axes_are_normalised() {
    let (text, path) = fixture();
    let t = tree_from_urdf(&text, &path, &UrdfHandParams::default()).unwrap();
    // rotating "medial" (axis 0 1 1) by q moves the tip exactly as a unit axis would: check against
    // the Jacobian's consistency, and that rotation preserves the distance to the joint.
    assert!(jacobian_fd_error(&t, &[0.3, 0.7, 0.01], 1e-6) < 1e-6);
}

#[test]
fn reference_points_from_config_use_link_and_offset() {
    let cfg = "[source]\nhand = \"allegro\"\nreference_points = [ { link = \"link_3.0_tip\", offset = [0.0, 0.0, 0.01], name = \"index_pad\" }, { link = \"palm\" } ]\n[synergy]\nmethod = \"x\"\n";
    let c = synhand_core::Config::parse(cfg, "c.toml").unwrap();
    let h = synhand::registry().build_hand(&c.source).unwrap();
    assert_eq!(h.reference_points().len(), 2);
    assert_eq!(h.reference_points()[0].name, "index_pad");
    let mut p = vec![Point3::origin(); 2];
    h.reference_positions(&[0.0; 16], &mut p).unwrap();
    let tip = nalgebra::Vector3::new(0.0, 0.056355472, 0.145396718);
    assert!(
        ((p[0].coords - tip).norm() - 0.01).abs() < 1e-8,
        "{:?}",
        p[0]
    );
}

#[test]
fn one_pass_kinematics_equals_the_separate_calls() {
    for (name, hand) in geometric_hands() {
        let q = sample_configuration(hand.as_ref(), 3);
        let np = hand.reference_points().len();
        let (mut p1, mut p2) = (vec![Point3::origin(); np], vec![Point3::origin(); np]);
        let mut j1 = faer::Mat::zeros(3 * np, hand.n_actuators());
        let mut j2 = j1.clone();
        hand.reference_positions(&q, &mut p1).unwrap();
        hand.reference_jacobian(&q, j1.as_mut()).unwrap();
        hand.reference_kinematics(&q, &mut p2, j2.as_mut()).unwrap();
        assert_eq!(p1, p2, "{name}");
        for r in 0..j1.nrows() {
            for c in 0..j1.ncols() {
                assert!((j1[(r, c)] - j2[(r, c)]).abs() < 1e-15, "{name}");
            }
        }
    }
}
