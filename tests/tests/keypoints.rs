//! Hand keypoints as the input of a pipeline: a human hand's landmarks drive a robot hand through
//! the paradigmatic hand and the virtual sphere, bad frames are refused without a command, and a
//! frame allocates nothing.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use synhand_core::{Config, Pipeline, StepError, SynergySource};
use synhand_keypoints::{KeypointsParams, KeypointsSource, N_LANDMARKS};

#[global_allocator]
static GLOBAL: synhand_tests::CountingAlloc = synhand_tests::CountingAlloc;
use synhand_tests::thread_allocations as allocations;

fn teleop() -> Pipeline {
    let c = Config::parse(
        include_str!("../../apps/synhand/configs/keypoints-allegro.toml"),
        "apps/synhand/configs/keypoints-allegro.toml",
    )
    .unwrap();
    Pipeline::from_config(&c, &synhand::registry()).unwrap()
}

/// Landmarks of the paradigmatic hand at `q`, seen by a camera.
fn frame(src: &mut KeypointsSource, q: &[f64]) -> Vec<f64> {
    let camera = Isometry3::from_parts(
        Translation3::new(0.1, 0.0, 0.5),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 1.0),
    );
    let lm: [Point3<f64>; N_LANDMARKS] = src.ik().model_landmarks(q).unwrap();
    lm.iter()
        .flat_map(|p| {
            let x = camera * p;
            [x.x, x.y, x.z]
        })
        .collect()
}

fn posture(s: f64) -> Vec<f64> {
    let mut q = vec![0.0; 20];
    q[..4].copy_from_slice(&[-0.7, 1.3, -0.3, 0.3]);
    for f in 1..5 {
        q[4 * f] = 0.15 - 0.1 * f as f64;
        for k in 1..4 {
            q[4 * f + k] = 0.1 + 1.1 * s;
        }
    }
    q
}

#[test]
fn landmarks_drive_allegro_through_the_virtual_sphere() {
    let mut p = teleop();
    let mut src = KeypointsSource::new(p.source_hand(), &KeypointsParams::default()).unwrap();
    assert_eq!(p.source().input_dim(), 63);
    assert_eq!(p.source().input_names()[0], "wrist_x");
    let mut cmd = vec![0.0; p.target_hand().n_actuators()];
    let limits: Vec<[f64; 2]> = p
        .target_hand()
        .actuators()
        .iter()
        .map(|a| a.limits)
        .collect();
    let mut first = None;
    for i in 0..=60 {
        let f = frame(&mut src, &posture(i as f64 / 60.0));
        p.step(&f, &mut cmd).unwrap();
        assert!(cmd
            .iter()
            .zip(&limits)
            .all(|(c, l)| c.is_finite() && *c >= l[0] && *c <= l[1]));
        // the human posture the IK found is the one the landmarks came from
        let q = p.source_posture();
        let truth = posture(i as f64 / 60.0);
        let rms = (q
            .iter()
            .zip(&truth)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / 20.0)
            .sqrt();
        assert!(
            rms.to_degrees() < 0.5,
            "frame {i}: {} deg",
            rms.to_degrees()
        );
        first.get_or_insert_with(|| cmd.clone());
    }
    // closing the human hand closed the robot's: its fingers' flexion grew
    let moved: f64 = cmd
        .iter()
        .zip(first.as_ref().unwrap())
        .map(|(a, b)| (a - b).abs())
        .sum();
    assert!(moved > 0.5, "Allegro moved by {moved} rad in all");
}

#[test]
fn bad_frames_are_refused_and_the_next_good_one_goes_on() {
    let mut p = teleop();
    let mut src = KeypointsSource::new(p.source_hand(), &KeypointsParams::default()).unwrap();
    let mut cmd = vec![0.0; p.target_hand().n_actuators()];
    let good = frame(&mut src, &posture(0.3));
    p.step(&good, &mut cmd).unwrap();
    let before = cmd.clone();
    let mut nan = good.clone();
    nan[20] = f64::NAN;
    assert!(matches!(
        p.step(&nan, &mut cmd),
        Err(StepError::InputNotFinite { index: 20, .. })
    ));
    assert!(matches!(
        p.step(&good[..60], &mut cmd),
        Err(StepError::InputLength {
            got: 60,
            expected: 63
        })
    ));
    let e = p.step(&vec![0.2; 63], &mut cmd).unwrap_err().to_string();
    assert!(e.contains("degenerate landmarks"), "{e}");
    assert_eq!(cmd, before, "a refused frame left the command as it was");
    p.step(&frame(&mut src, &posture(0.35)), &mut cmd).unwrap();
}

#[test]
fn one_frame_allocates_nothing() {
    let mut p = teleop();
    let mut src = KeypointsSource::new(p.source_hand(), &KeypointsParams::default()).unwrap();
    let frames: Vec<Vec<f64>> = (0..10)
        .map(|i| frame(&mut src, &posture(i as f64 / 10.0)))
        .collect();
    let mut cmd = vec![0.0; p.target_hand().n_actuators()];
    p.step(&frames[0], &mut cmd).unwrap();
    let (mut z, mut q) = (vec![0.0; 20], vec![0.0; 20]);
    src.decode(&frames[0], &mut z, &mut q).unwrap();
    let n0 = allocations();
    for f in &frames[1..] {
        src.decode(f, &mut z, &mut q).unwrap();
    }
    assert_eq!(allocations() - n0, 0, "the IK allocated");
    let n0 = allocations();
    for f in &frames[1..] {
        p.step(f, &mut cmd).unwrap();
    }
    assert_eq!(allocations() - n0, 0, "the teleoperation step allocated");
}

/// Vector retargeting onto Allegro: after holding a human posture, Allegro's palm-to-tip and
/// thumb-to-tip vectors are the human's, rotated and scaled, as nearly as its joints allow (far
/// nearer than at the start); the low-pass filter lags; a step allocates nothing.
#[test]
fn vector_retargeting_matches_the_human_vectors() {
    use synhand_core::{MappingStrategy, SourceMotion};
    use synhand_virtual_sphere::{VectorRetargeting, VectorRetargetingParams};
    let c = Config::parse(
        include_str!("../../apps/synhand/configs/keypoints-allegro-vector.toml"),
        "apps/synhand/configs/keypoints-allegro-vector.toml",
    )
    .unwrap();
    let reg = synhand::registry();
    let p = Pipeline::from_config(&c, &reg).unwrap();
    let (human, robot) = (p.source_hand().clone(), p.target_hand().clone());
    let pairs: Vec<[String; 2]> = [
        ("thumb", "link_15.0_tip"),
        ("index", "link_3.0_tip"),
        ("middle", "link_7.0_tip"),
        ("ring", "link_11.0_tip"),
    ]
    .iter()
    .map(|(a, b)| [a.to_string(), b.to_string()])
    .collect();
    let params = |low_pass_hz: f64| VectorRetargetingParams {
        pairs: Some(pairs.clone()),
        low_pass_hz,
        ..Default::default()
    };
    let mut m = VectorRetargeting::new(human.clone(), robot.clone(), params(0.0)).unwrap();
    let mut lagged = VectorRetargeting::new(human.clone(), robot.clone(), params(2.0)).unwrap();
    let start: Vec<f64> = robot
        .actuators()
        .iter()
        .map(|a| 0.5 * (a.limits[0] + a.limits[1]))
        .collect();
    let q0 = posture(0.0);
    m.reset(&q0, &start).unwrap();
    lagged.reset(&q0, &start).unwrap();
    let (rot, alpha) = m.frame();
    assert!(alpha > 0.5 && alpha < 3.0, "alpha {alpha}");
    let idx = |hand: &dyn synhand_core::HandKinematics, n: &str| {
        hand.reference_points()
            .iter()
            .position(|r| r.name == n)
            .unwrap()
    };
    let residual = |q_r: &[f64], q_h: &[f64]| {
        let mut ph = vec![Point3::origin(); human.reference_points().len()];
        let mut pr = vec![Point3::origin(); robot.reference_points().len()];
        human.reference_positions(q_h, &mut ph).unwrap();
        robot.reference_positions(q_r, &mut pr).unwrap();
        let (ht, rt) = (
            idx(human.as_ref(), "thumb"),
            idx(robot.as_ref(), "link_15.0_tip"),
        );
        let mut e = 0.0;
        for [a, b] in &pairs {
            let (i, j) = (idx(human.as_ref(), a), idx(robot.as_ref(), b));
            e += (rot * ph[i].coords * alpha - pr[j].coords).norm_squared();
            if i != ht {
                e += (rot * (ph[i] - ph[ht]) * alpha - (pr[j] - pr[rt])).norm_squared();
            }
        }
        e.sqrt()
    };
    let q_h = posture(0.8);
    let zero = vec![0.0; 20];
    let s_h = faer::Mat::<f64>::zeros(0, 0);
    let motion = SourceMotion {
        posture: &q_h,
        velocity: &zero,
        z: &q_h,
        z_velocity: &zero,
        synergy_matrix: s_h.as_ref(),
        dt: 1.0 / 30.0,
    };
    let (mut out, mut slow) = (vec![0.0; 16], vec![0.0; 16]);
    m.map(&motion, &mut out).unwrap();
    lagged.map(&motion, &mut slow).unwrap();
    let first_move: f64 = out.iter().zip(&start).map(|(a, b)| (a - b).abs()).sum();
    let lag_move: f64 = slow.iter().zip(&start).map(|(a, b)| (a - b).abs()).sum();
    assert!(
        lag_move < 0.5 * first_move,
        "the 2 Hz filter moved {lag_move} of {first_move}"
    );
    let before = residual(&start, &q_h);
    let n0 = allocations();
    for _ in 0..30 {
        m.map(&motion, &mut out).unwrap();
    }
    assert_eq!(allocations() - n0, 0, "vector retargeting allocated");
    let after = residual(&out, &q_h);
    eprintln!("vector residual {before:.4} m at the start, {after:.4} m after; alpha {alpha:.3}");
    assert!(
        after < 0.3 * before,
        "vector residual {after} m after, {before} m at the start"
    );
    let limits = robot.actuators();
    assert!(out
        .iter()
        .zip(limits)
        .all(|(q, a)| *q >= a.limits[0] && *q <= a.limits[1]));
}

/// `model` projects the IK's posture onto any linear synergy model of the paradigmatic hand
/// (here Santello's written out as a fitted model would be): the same answer as `synergies = 3`
/// on the built-in basis; a model of another hand is refused by field, naming both joint lists.
#[test]
fn keypoints_project_onto_a_model_named_by_config() {
    let dir = std::env::temp_dir().join(format!("synhand-kp-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let santello = synhand_santello::santello_synergies().unwrap();
    let model = serde_json::json!({ "method": "pca", "synergies": santello.to_model() });
    std::fs::write(dir.join("model.json"), model.to_string()).unwrap();
    let config = |extra: &str| {
        let path = dir.join("kp.toml");
        std::fs::write(
            &path,
            format!("[source]\nhand = \"paradigmatic\"\n[synergy]\nmethod = \"keypoints\"\n{extra}\n[target]\nhand = \"paradigmatic\"\n[mapping]\nmethod = \"identity\"\n"),
        )
        .unwrap();
        Config::load(&path)
            .map_err(synhand_core::Error::from)
            .and_then(|c| Pipeline::from_config(&c, &synhand::registry()))
    };
    let mut by_model = config("model = \"model.json\"\nsynergies = 3").unwrap();
    let mut built_in = config("synergies = 3").unwrap();
    let mut src =
        KeypointsSource::new(by_model.source_hand(), &KeypointsParams::default()).unwrap();
    let (mut a, mut b) = (vec![0.0; 20], vec![0.0; 20]);
    for i in 0..10 {
        let f = frame(&mut src, &posture(i as f64 / 10.0));
        by_model.step(&f, &mut a).unwrap();
        built_in.step(&f, &mut b).unwrap();
        assert_eq!(by_model.synergy_coordinates().len(), 3);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-12, "{a:?} vs {b:?}");
        }
    }
    let mut other = santello.to_model();
    other.actuators[0] = "T_rot".into();
    std::fs::write(
        dir.join("model.json"),
        serde_json::to_string(&other).unwrap(),
    )
    .unwrap();
    let e = config("model = \"model.json\"").err().unwrap().to_string();
    assert!(
        e.contains("synergy.model") && e.contains("T_rot") && e.contains("paradigmatic"),
        "{e}"
    );
}
