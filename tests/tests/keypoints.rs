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
