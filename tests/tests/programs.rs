//! Grasp programs: one program played on several hands, and bad programs' errors.

use std::path::{Path, PathBuf};
use synhand_core::{Config, Pipeline};
use synhand_program::{compile, play, GraspLibrary, Program};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

fn pipeline(config: &str) -> Pipeline {
    let c = Config::load(repo(config)).unwrap();
    Pipeline::from_config(&c, &synhand::registry()).unwrap()
}

#[test]
fn one_program_runs_on_several_hands_within_limits_and_reaches_every_target() {
    let path = repo("apps/synhand/programs/reach-to-grasp.toml");
    let (prog, text) = Program::load(&path).unwrap();
    let reg = synhand::registry();
    for cfg in [
        "apps/synhand/configs/demo.toml",
        "apps/synhand/configs/xu-leap.toml",
        "apps/synhand/configs/xu-shadow.toml",
        "apps/synhand/configs/xu-identity.toml",
        "apps/synhand/configs/xu-gplvm-allegro.toml",
    ] {
        let mut p = pipeline(cfg);
        let lib = GraspLibrary::for_pipeline(&p, &reg);
        assert!(
            lib.grasps.contains_key("cup")
                && lib.grasps.contains_key("P2")
                && lib.grasps.contains_key("open")
        );
        let start = vec![0.0; p.source().input_dim()];
        let segs = compile(&prog, &text, &path, &p, &lib, &reg, &start).unwrap();
        let pb = play(&mut p, &segs).unwrap();
        let acts = p.target_hand().actuators().to_vec();
        for c in &pb.commands {
            for (v, a) in c.iter().zip(&acts) {
                assert!(
                    v.is_finite() && *v >= a.limits[0] && *v <= a.limits[1],
                    "{cfg}: {} = {v}",
                    a.name
                );
            }
        }
        assert_eq!(pb.step_ends.len(), prog.steps.len());
        for (k, e) in pb.target_errors.iter().enumerate() {
            assert!(*e < 1e-12, "{cfg}: step {} ends {e} from its target", k + 1);
        }
        // the posture at the end of the cup step is the library's cup posture, decoded
        let cup = &lib.grasps["cup"];
        let end = pb.step_ends[1];
        let mut q = vec![0.0; p.source_hand().n_actuators()];
        let mut z = vec![0.0; 2];
        p.source_mut().decode(cup, &mut z, &mut q).unwrap();
        for (a, b) in q.iter().zip(&pb.source_postures[end]) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}

#[test]
fn bad_programs_name_the_step_and_the_field() {
    let dir = repo("tests/fixtures/programs/bad");
    let reg = synhand::registry();
    let p = pipeline("apps/synhand/configs/demo.toml");
    let lib = GraspLibrary::for_pipeline(&p, &reg);
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let f = e.unwrap().path();
        let text = std::fs::read_to_string(&f).unwrap();
        let want = |k: &str| {
            text.lines().find_map(|l| {
                l.strip_prefix(&format!("# expect-{k}: "))
                    .map(|s| s.to_string())
            })
        };
        let err = match Program::parse(&text, &f) {
            Err(e) => e,
            Ok(prog) => compile(&prog, &text, &f, &p, &lib, &reg, &[0.0, 0.0])
                .err()
                .unwrap_or_else(|| panic!("{} was accepted", f.display())),
        };
        let msg = err.to_string();
        if let Some(s) = want("step") {
            assert_eq!(err.step, Some(s.parse().unwrap()), "{}: {msg}", f.display());
            assert!(msg.contains(&format!("step {s}:")), "{msg}");
        }
        if let Some(x) = want("field") {
            assert_eq!(
                err.field.as_deref(),
                Some(x.as_str()),
                "{}: {msg}",
                f.display()
            );
        }
        if let Some(m) = want("message") {
            assert!(msg.contains(&m), "{}: `{msg}` lacks `{m}`", f.display());
        }
        assert!(err.line.is_some(), "{}: {msg}", f.display());
        n += 1;
    }
    assert!(n >= 7);
}

#[test]
fn a_grasp_unknown_to_the_method_names_where_it_is_known() {
    // The Santello source on the paradigmatic hand has no posture table, so no `cup`; the error
    // says which hand's table defines it.
    let text = "[[step]]\nkind = \"grasp\"\ngrasp = \"cup\"\nduration = 1.0\n";
    let f = Path::new("p.toml");
    let prog = Program::parse(text, f).unwrap();
    let reg = synhand::registry();
    let p = pipeline("apps/synhand/configs/santello-allegro.toml");
    let lib = GraspLibrary::for_pipeline(&p, &reg);
    let e = compile(&prog, text, f, &p, &lib, &reg, &[0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown grasp `cup` for method `santello`")
            && e.contains("`xu-prosthetic` (dataset xu2015)"),
        "{e}"
    );
}
