//! The muscle model as a synergy source: config → pipeline on the Shadow hand, bad parameters,
//! and a grasp program written in grasp parameters.

use synhand_core::{Config, HandKinematics, Pipeline, StepError};

fn pipeline() -> Pipeline {
    let c = Config::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../apps/synhand/configs/muscle-shadow.toml"
    ))
    .unwrap();
    Pipeline::from_config(&c, &synhand::registry()).unwrap()
}

fn idx(p: &Pipeline, name: &str) -> usize {
    p.command_layout()
        .iter()
        .position(|a| a.name == name)
        .unwrap()
}

#[test]
fn five_parameters_drive_the_shadow_hand_within_its_limits() {
    let mut p = pipeline();
    assert_eq!(p.source().input_dim(), 5);
    let n = p.command_layout().len();
    let (mut open, mut closed) = (vec![0.0; n], vec![0.0; n]);
    p.step(&[0.0, 1.0, 0.5, 0.0, 0.5], &mut open).unwrap();
    p.reset();
    p.step(&[0.0, 1.0, 0.5, 1.0, 0.5], &mut closed).unwrap();
    for (q, a) in closed.iter().zip(p.command_layout()) {
        assert!(
            q.is_finite() && *q >= a.limits[0] && *q <= a.limits[1],
            "{}: {q}",
            a.name
        );
    }
    // Closure flexes every finger: MCP and the coupled PIP + DIP (J1 = J2).
    for f in ["FF", "MF", "RF", "LF"] {
        let (j3, j2, j1) = (
            idx(&p, &format!("{f}J3")),
            idx(&p, &format!("{f}J2")),
            idx(&p, &format!("{f}J1")),
        );
        assert!(
            closed[j3] > open[j3] + 0.5,
            "{f}J3 {} vs {}",
            closed[j3],
            open[j3]
        );
        assert!(closed[j2] > open[j2] + 0.5, "{f}J2");
        assert!(
            (closed[j2] - closed[j1]).abs() < 1e-12,
            "J1 + J2 coupled equally"
        );
    }
    // The wrist is not part of the model.
    assert_eq!(closed[idx(&p, "WRJ1")], 0.0);
    // Opposition moves the thumb.
    let mut opposed = vec![0.0; n];
    p.reset();
    p.step(&[0.0, 1.0, 1.0, 0.0, 0.5], &mut opposed).unwrap();
    let th5 = idx(&p, "THJ5");
    assert!(
        opposed[th5] > open[th5] + 0.2,
        "THJ5 {} vs {}",
        opposed[th5],
        open[th5]
    );
}

#[test]
fn bad_parameters_are_errors_that_name_them() {
    let mut p = pipeline();
    let mut cmd = vec![0.0; p.command_layout().len()];
    let e = p.step(&[0.0, 0.0, 0.0, 1.5, 0.0], &mut cmd).unwrap_err();
    assert!(
        e.to_string().contains("closure") && e.to_string().contains("[0, 1]"),
        "{e}"
    );
    let e = p
        .step(&[0.0, f64::NAN, 0.0, 0.0, 0.0], &mut cmd)
        .unwrap_err();
    assert!(matches!(e, StepError::InputNotFinite { .. }), "{e}");
    assert!(e.to_string().contains("fingers"), "{e}");
    assert!(p.step(&[0.0; 4], &mut cmd).is_err());
}

#[test]
fn a_program_of_parameter_steps_plays_and_reaches_its_targets() {
    let path = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../apps/synhand/programs/muscle-tripod.toml"
    ));
    let (prog, text) = synhand_program::Program::load(path).unwrap();
    let mut p = pipeline();
    let reg = synhand::registry();
    let lib = synhand_program::GraspLibrary::for_pipeline(&p, &reg);
    let segs =
        synhand_program::compile(&prog, &text, path, &p, &lib, &reg, &[0.0; 5], None).unwrap();
    let pb = synhand_program::play(&mut p, &segs, None).unwrap();
    assert!(
        pb.target_errors.iter().all(|e| *e < 1e-12),
        "{:?}",
        pb.target_errors
    );
    let limits: Vec<[f64; 2]> = p.command_layout().iter().map(|a| a.limits).collect();
    for c in &pb.commands {
        for (v, l) in c.iter().zip(&limits) {
            assert!(*v >= l[0] && *v <= l[1]);
        }
    }
}

/// The fingers of the Shadow hand: one chain per fingertip, each with its own actuators only.
#[test]
fn shadow_fingers_have_their_own_actuators() {
    let p = pipeline();
    let hand = p.source_hand();
    let q = vec![0.0; hand.n_actuators()];
    let chains = hand.finger_chains(&q).unwrap();
    assert_eq!(chains.len(), 5);
    for c in &chains {
        let names: Vec<&str> = c
            .actuators
            .iter()
            .map(|&a| hand.actuators()[a].name.as_str())
            .collect();
        assert!(
            !names.iter().any(|n| n.starts_with("WR")),
            "the wrist is shared: {names:?}"
        );
        let prefix = &names[0][..2];
        assert!(names.iter().all(|n| n.starts_with(prefix)), "{names:?}");
        assert!(c.points.len() >= 4, "{names:?}: {} points", c.points.len());
    }
    // Capsule radii from the URDF's collision geometry: 7 mm cylinders on the proximal and
    // middle phalanges, the distal mesh unknown (it takes its finger's 7 mm).
    let index = &chains[0];
    assert_eq!(hand.actuators()[index.actuators[0]].name, "FFJ4");
    assert_eq!(index.radii, vec![None, Some(0.007), Some(0.007), None]);
    assert_eq!(index.capsule_radii(0.02), vec![0.007; 4]);
}

/// A 6 mm sphere where the index fingertip is halfway through closing the hand with
/// parameters [0, 1, 0.5, closure, 0.5].
fn sphere_in_the_index_path(p: &mut Pipeline) -> synhand_core::contact::Object {
    use synhand_core::contact::{Object, Shape};
    let hand = p.source_hand().clone();
    let mut cmd = vec![0.0; hand.n_actuators()];
    p.reset();
    p.step(&[0.0, 1.0, 0.5, 0.5, 0.5], &mut cmd).unwrap();
    let chains = hand.finger_chains(p.source_posture()).unwrap();
    let index = chains
        .iter()
        .find(|c| hand.actuators()[c.actuators[0]].name.starts_with("FF"))
        .unwrap();
    let tip = *index.points.last().unwrap();
    Object::new(
        Shape::Sphere { radius: 0.006 },
        nalgebra::Isometry3::translation(tip.x, tip.y, tip.z),
    )
    .unwrap()
}

/// Closing the hand by the closure parameter onto a small sphere in the index finger's way: the
/// index stops at first contact, the little finger does not touch and closes fully.
#[test]
fn a_finger_stops_at_its_first_contact_and_the_others_close_on() {
    use synhand_core::contact::close_until_contact;
    let mut p = pipeline();
    let hand = p.source_hand().clone();
    let n = hand.n_actuators();
    let params = |s: f64| [0.0, 1.0, 0.5, s, 0.5];
    let object = sphere_in_the_index_path(&mut p);
    let mut cmd = vec![0.0; n];
    let chains = hand.finger_chains(&vec![0.0; n]).unwrap();
    let mut q_open = vec![0.0; n];
    let closing = close_until_contact(hand.as_ref(), &object, 0.008, 100, |s, q| {
        p.reset();
        p.step(&params(s), &mut q_open).unwrap();
        q.copy_from_slice(p.source_posture());
    })
    .unwrap();
    let finger = |prefix: &str| {
        chains
            .iter()
            .position(|c| hand.actuators()[c.actuators[0]].name.starts_with(prefix))
            .unwrap()
    };
    let (ff, lf) = (finger("FF"), finger("LF"));
    assert!(closing.touched[ff], "{:?}", closing.touched);
    assert!(!closing.touched[lf], "{:?}", closing.touched);
    let stop = closing.stopped_at[ff].unwrap();
    assert!(
        stop > 10 && stop <= 55,
        "the index stops before or at halfway, at sample {stop}"
    );
    // The index is held where it stopped, short of full closure; the little finger closed fully.
    p.reset();
    p.step(&params(1.0), &mut cmd).unwrap();
    let closed = p.source_posture().to_vec();
    let j3 = |name: &str| {
        hand.actuators()
            .iter()
            .position(|a| a.name == name)
            .unwrap()
    };
    assert!(closing.posture[j3("FFJ3")] < closed[j3("FFJ3")] - 0.1);
    assert!((closing.posture[j3("LFJ3")] - closed[j3("LFJ3")]).abs() < 1e-12);
    // And the stopped finger's capsules do not penetrate the object.
    let after = hand.finger_chains(&closing.posture).unwrap();
    let d = after[ff]
        .points
        .windows(2)
        .map(|w| object.segment_distance(&w[0], &w[1]))
        .fold(f64::INFINITY, f64::min);
    assert!(d > 0.0, "the index penetrates by {d}");
}

/// The muscle model on the shipped Shadow hand, built directly (as `synhand muscle grasp` does).
fn model() -> (
    synhand_muscle::source::MuscleSource,
    synhand_core::KinematicTree,
) {
    let tree = synhand_hand_urdf::shipped("shadow", &Default::default())
        .unwrap()
        .unwrap();
    let primary = synhand_muscle::PrimaryConstraints::shipped().unwrap();
    let second = synhand_muscle::SecondLevel::shipped(&primary.muscles).unwrap();
    let m = synhand_muscle::source::MuscleSource::new(primary, second, &tree).unwrap();
    (m, tree)
}

/// Execution reports which digits touched against the contact scheme.
#[test]
fn execution_reports_the_touching_digits_against_the_contact_scheme() {
    use synhand_muscle::taxonomy::{Digit, Request, Target};
    let mut p = pipeline();
    let (m, tree) = model();
    let target = [0.0, 1.0, 0.5, 1.0, 0.5];
    let object = sphere_in_the_index_path(&mut p);
    let start = [0.0, 1.0, 0.5, 0.0, 0.5];
    let run = |scheme: Vec<Digit>| {
        let mut r = Request {
            target: Target::Parameters(target),
            contact: Some(scheme),
        }
        .resolve()
        .unwrap();
        // Judge the scheme only: every finger takes part, as the sphere was placed for.
        r.scheme = false;
        synhand_muscle::execution::execute(&m, &tree, &start, &r, &object, 100).unwrap()
    };
    let ok = run(vec![Digit::Index]);
    assert_eq!(ok.touched, vec![Digit::Index]);
    assert!(ok.success);
    let fail = run(vec![Digit::Thumb, Digit::Index]);
    assert!(!fail.success, "the thumb never reached the small sphere");
    assert_eq!(fail.expected, vec![Digit::Thumb, Digit::Index]);
    // A bad start is an error that names it.
    let r = Request {
        target: Target::Grasp("tripod".into()),
        contact: None,
    }
    .resolve()
    .unwrap();
    let e =
        synhand_muscle::execution::execute(&m, &tree, &[2.0, 0.0, 0.0, 0.0, 0.0], &r, &object, 10)
            .unwrap_err();
    assert!(e.contains("`power` = 2"), "{e}");
}

/// The paper's §IV grasps against the 33 mm can, each in its documented pose relative to the
/// palm (synergy-plugins/muscle/src/scene.rs): the intended digits touch and no other; the can
/// is clear of the palm; no finger ends inside the can; every command is within the limits.
#[test]
fn the_papers_grasps_touch_the_can_with_the_intended_digits_only() {
    use synhand_muscle::scene::{palm_clearance, scenes, PalmFrame};
    use synhand_muscle::taxonomy::Digit::*;
    let (m, tree) = model();
    let palm = PalmFrame::of(&tree).unwrap();
    let want = |id: &str| match id {
        "palmar-pinch" => vec![Thumb, Index],
        "tripod" => vec![Thumb, Index, Middle],
        "tripod-without-index" => vec![Thumb, Middle],
        "large-diameter" => vec![Thumb, Index, Middle, Ring, Little],
        "fixed-hook" => vec![Index, Middle, Ring, Little],
        other => panic!("unexpected scene {other}"),
    };
    let limits: Vec<[f64; 2]> = tree.actuators().iter().map(|a| a.limits).collect();
    for sc in scenes() {
        let can = sc.object(&palm);
        assert!(
            palm_clearance(&tree, &can).unwrap() >= 0.0,
            "{}: the can cuts into the palm",
            sc.id
        );
        let r = sc.run(&m, &tree).unwrap();
        assert_eq!(r.touched, want(sc.id), "{}: touched", sc.id);
        assert!(r.success, "{}: {:?} vs {:?}", sc.id, r.touched, r.expected);
        for (q, l) in r.posture.iter().zip(&limits) {
            assert!(q.is_finite() && *q >= l[0] && *q <= l[1], "{}", sc.id);
        }
        let chains = tree.finger_chains(&r.posture).unwrap();
        for c in &chains {
            let gap = can.clearance(
                &c.points,
                &c.capsule_radii(synhand_muscle::execution::DEFAULT_FINGER_RADIUS),
            );
            // A finger stops at the last sample before contact: it rests within one step of it.
            assert!(
                gap > -1e-9,
                "{}: finger {} ends {gap} m inside the can",
                sc.id,
                c.reference_point
            );
        }
    }
}

/// The outcome is not a knife edge: moving the can 5 mm along any palm axis (27 placements per
/// scene) changes no scene's touching digits.
#[test]
fn the_grasps_hold_when_the_can_moves_five_millimetres() {
    use synhand_muscle::scene::scenes;
    let (m, tree) = model();
    for sc in scenes() {
        let base = sc.run(&m, &tree).unwrap();
        for dn in [-1.0, 0.0, 1.0] {
            for dd in [-1.0, 0.0, 1.0] {
                for dr in [-1.0, 0.0, 1.0] {
                    let mut moved = sc.clone();
                    moved.centre = [
                        sc.centre[0] + 0.005 * dn,
                        sc.centre[1] + 0.005 * dd,
                        sc.centre[2] + 0.005 * dr,
                    ];
                    let r = moved.run(&m, &tree).unwrap();
                    assert_eq!(
                        r.touched,
                        base.touched,
                        "{} moved by {:?} x 5 mm",
                        sc.id,
                        [dn, dd, dr]
                    );
                }
            }
        }
    }
}

/// Fig. 3(d): the contact scheme says *which* fingers take part. With thumb + middle the index
/// is left out and misses the can; reading the scheme as a finger count only (one finger, which
/// the fingers parameter takes to be the index) would bring the index in and fail.
#[test]
fn a_contact_scheme_leaves_out_the_fingers_it_does_not_name() {
    use synhand_muscle::scene::{scene, PalmFrame};
    use synhand_muscle::taxonomy::Digit;
    let (m, tree) = model();
    let sc = scene("tripod-without-index").unwrap();
    let with_scheme = sc.run(&m, &tree).unwrap();
    assert_eq!(with_scheme.touched, vec![Digit::Thumb, Digit::Middle]);
    let mut count_only = sc.request.resolve().unwrap();
    count_only.scheme = false;
    let palm = PalmFrame::of(&tree).unwrap();
    let r = synhand_muscle::execution::execute(
        &m,
        &tree,
        &sc.start().unwrap(),
        &count_only,
        &sc.object(&palm),
        synhand_muscle::scene::SAMPLES,
    )
    .unwrap();
    assert!(
        r.touched.contains(&Digit::Index) && !r.success,
        "{:?}",
        r.touched
    );
    // And the index ends less flexed than in the plain tripod: it released the can.
    let tripod = scene("tripod").unwrap().run(&m, &tree).unwrap();
    let j3 = tree
        .actuators()
        .iter()
        .position(|a| a.name == "FFJ3")
        .unwrap();
    assert!(
        with_scheme.posture[j3] < tripod.posture[j3],
        "FFJ3 {} vs {}",
        with_scheme.posture[j3],
        tripod.posture[j3]
    );
}
