//! The muscle model as a synergy source: config → pipeline on the Shadow hand, bad parameters,
//! and a grasp program written in grasp parameters.

use synhand_core::{Config, Pipeline, StepError};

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
    let segs = synhand_program::compile(&prog, &text, path, &p, &lib, &reg, &[0.0; 5]).unwrap();
    let pb = synhand_program::play(&mut p, &segs).unwrap();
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
