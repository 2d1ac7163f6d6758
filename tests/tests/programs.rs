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
        assert!(lib.get("cup").is_some() && lib.get("P2").is_some() && lib.get("open").is_some());
        let start = vec![0.0; p.source().input_dim()];
        let segs = compile(&prog, &text, &path, &p, &lib, &reg, &start, None).unwrap();
        let pb = play(&mut p, &segs, None).unwrap();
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
        let cup = lib.get("cup").unwrap();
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
            Ok(prog) => compile(&prog, &text, &f, &p, &lib, &reg, &[0.0, 0.0], None)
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
    // The paradigmatic hand's table holds the taxonomy grasps, not the Xu table's gesture signs,
    // so Santello has no `sign_one`; the error says which hand's table defines it.
    let text = "[[step]]\nkind = \"grasp\"\ngrasp = \"sign_one\"\nduration = 1.0\n";
    let f = Path::new("p.toml");
    let prog = Program::parse(text, f).unwrap();
    let reg = synhand::registry();
    let p = pipeline("apps/synhand/configs/santello-allegro.toml");
    let lib = GraspLibrary::for_pipeline(&p, &reg);
    let e = compile(&prog, text, f, &p, &lib, &reg, &[0.0, 0.0], None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown grasp `sign_one` for method `santello`")
            && e.contains("hand `xu-prosthetic` (dataset xu2015"),
        "{e}"
    );
}

/// `close-until-contact` on the shipped can config: the program closes the muscle model's tripod
/// on the config's [object] and touches with the thumb, index and middle fingertips (the §IV
/// tripod scene's digits); the touched fingers hold through the wait, the open step releases
/// them without a jump, and every command is within the limits.
#[test]
fn a_program_closes_on_the_configs_object_holds_and_releases() {
    let c = Config::load(repo("apps/synhand/configs/muscle-shadow-can.toml")).unwrap();
    let object = c.object.expect("the config has an [object]");
    let reg = synhand::registry();
    let mut p = Pipeline::from_config(&c, &reg).unwrap();
    let path = repo("apps/synhand/programs/muscle-close-on-can.toml");
    let (prog, text) = Program::load(&path).unwrap();
    let lib = GraspLibrary::for_pipeline(&p, &reg);
    let start = vec![0.0; 5];
    // Without the object the step cannot be compiled.
    let e = compile(&prog, &text, &path, &p, &lib, &reg, &start, None).unwrap_err();
    assert_eq!((e.step, e.field.as_deref()), (Some(2), Some("kind")), "{e}");
    let segs = compile(&prog, &text, &path, &p, &lib, &reg, &start, Some(&object)).unwrap();
    let pb = play(&mut p, &segs, Some(&object)).unwrap();
    assert_eq!(pb.contacts.len(), 1);
    let mut touched = pb.contacts[0].touched.clone();
    touched.sort();
    assert_eq!(touched, ["fftip", "mftip", "thtip"]);
    let acts = p.target_hand().actuators().to_vec();
    for c in &pb.commands {
        for (v, a) in c.iter().zip(&acts) {
            assert!(
                v.is_finite() && *v >= a.limits[0] && *v <= a.limits[1],
                "{}",
                a.name
            );
        }
    }
    // Held through the wait: the index's actuators do not move in step 3.
    let ff: Vec<usize> = (0..acts.len())
        .filter(|&i| acts[i].name.starts_with("FF"))
        .collect();
    let (w0, w1) = (pb.step_ends[1], pb.step_ends[2]);
    for &i in &ff {
        assert_eq!(pb.commands[w0][i], pb.commands[w1][i], "{}", acts[i].name);
    }
    // Released smoothly: no command jumps by more than 20 mrad between 1 ms samples.
    let jump = pb
        .commands
        .windows(2)
        .flat_map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (a - b).abs()))
        .fold(0.0, f64::max);
    assert!(jump < 0.02, "largest step {jump} rad");
    // And the open step ends where opening without any contact ends.
    let mut free = Pipeline::from_config(&c, &reg).unwrap();
    let mut cmd = vec![0.0; acts.len()];
    free.step(lib.get("open").unwrap(), &mut cmd).unwrap();
    for (a, b) in pb.commands.last().unwrap().iter().zip(&cmd) {
        assert!((a - b).abs() < 1e-12);
    }
}

/// The same kind of step under PCA on Allegro: a small sphere where the first fingertip ends the
/// `cup` grasp stops that finger short of it while the other fingers close fully; the program
/// never names a joint.
#[test]
fn close_until_contact_works_under_pca_on_another_hand() {
    use synhand_core::contact::{Object, Shape};
    let text = "[[step]]\nkind = \"open\"\nduration = 0.2\n\n[[step]]\nkind = \"close-until-contact\"\ngrasp = \"cup\"\nduration = 1.0\n";
    let f = Path::new("close.toml");
    let prog = Program::parse(text, f).unwrap();
    let reg = synhand::registry();
    let mut p = pipeline("apps/synhand/configs/demo.toml");
    let lib = GraspLibrary::for_pipeline(&p, &reg);
    let cup = lib.get("cup").unwrap().clone();
    let hand = p.target_hand().clone();
    let mut at_cup = vec![0.0; hand.n_actuators()];
    p.step(&cup, &mut at_cup).unwrap();
    let chains = hand.finger_chains(&at_cup).unwrap();
    let tip = *chains[0].points.last().unwrap();
    let sphere = Object::new(
        Shape::Sphere { radius: 0.004 },
        nalgebra::Isometry3::translation(tip.x, tip.y, tip.z),
    )
    .unwrap();
    let segs = compile(&prog, text, f, &p, &lib, &reg, &[0.0, 0.0], Some(&sphere)).unwrap();
    let pb = play(&mut p, &segs, Some(&sphere)).unwrap();
    let c = &pb.contacts[0];
    assert_eq!(c.touched, [hand.reference_points()[0].name.clone()]);
    let stop = c.stopped_at[0].unwrap();
    assert!(
        stop > 100 && stop < 1000,
        "stopped at sample {stop} of 1000"
    );
    let end = pb.commands.last().unwrap();
    for (i, a) in hand.actuators().iter().enumerate() {
        let v = end[i];
        assert!(
            v.is_finite() && v >= a.limits[0] && v <= a.limits[1],
            "{}",
            a.name
        );
        let own = chains[0].actuators.contains(&i);
        let moved = (v - at_cup[i]).abs();
        if !own {
            assert!(
                moved < 1e-12,
                "{} of another finger ends at the cup grasp",
                a.name
            );
        }
    }
    let short = chains[0]
        .actuators
        .iter()
        .map(|&i| (end[i] - at_cup[i]).abs())
        .fold(0.0, f64::max);
    assert!(
        short > 0.05,
        "the stopped finger ends {short} rad from the cup grasp"
    );
}

/// Taxonomy names across methods: `tripod` is the Feix tripod under the muscle model, in any
/// spelling; under PCA on the Xu hand (whose table names objects, not taxonomy grasps) it is an
/// error that lists the method that can express it.
#[test]
fn taxonomy_grasp_names_mean_one_grasp_where_a_method_can_express_them() {
    let reg = synhand::registry();
    let muscle = pipeline("apps/synhand/configs/muscle-shadow.toml");
    let lib = GraspLibrary::for_pipeline(&muscle, &reg);
    assert_eq!(lib.get("Tripod"), Some(&vec![1.0, 0.25, 1.0, 1.0, 0.2]));
    assert_eq!(lib.get("large-diameter"), lib.get("Large Diameter"));
    assert_eq!(lib.grasps.len(), 34, "33 taxonomy grasps and `open`");
    let text = "[[step]]\nkind = \"grasp\"\ngrasp = \"tripod\"\nduration = 1.0\n";
    let f = Path::new("t.toml");
    let prog = Program::parse(text, f).unwrap();
    compile(&prog, text, f, &muscle, &lib, &reg, &[0.0; 5], None).unwrap();
    let pca = pipeline("apps/synhand/configs/demo.toml");
    let lib = GraspLibrary::for_pipeline(&pca, &reg);
    let e = compile(&prog, text, f, &pca, &lib, &reg, &[0.0, 0.0], None).unwrap_err();
    assert_eq!((e.step, e.field.as_deref()), (Some(1), Some("grasp")));
    let e = e.to_string();
    assert!(
        e.contains("unknown grasp `tripod` for method `pca`")
            && e.contains("method `muscle` (the Feix taxonomy's 33 grasps)"),
        "{e}"
    );
}

/// One program, unchanged, under three sources (PCA and the GPLVM on the Xu hand, Santello on
/// the paradigmatic hand), each onto four target hands: every command within limits, every step
/// reaching its target, and each named grasp's posture on the source hand where its library
/// defines it. `cup` and `tennis_ball` are postures of the Xu table under PCA and the GPLVM, and
/// the taxonomy grasps the paradigmatic hand's Feix table gives those objects under Santello.
#[test]
fn reach_to_grasp_plays_unchanged_under_three_sources_onto_four_hands() {
    let path = repo("apps/synhand/programs/reach-to-grasp.toml");
    let (prog, text) = Program::load(&path).unwrap();
    let reg = synhand::registry();
    // the GPLVM is fitted once (its configs differ in the target only)
    let fitted = pipeline("apps/synhand/configs/xu-gplvm-allegro.toml");
    let model = std::env::temp_dir().join(format!("synhand-gplvm-{}.json", std::process::id()));
    std::fs::write(
        &model,
        serde_json::to_string(&fitted.source().model_json().unwrap()).unwrap(),
    )
    .unwrap();
    let gplvm = |cfg: &str| {
        let text = std::fs::read_to_string(repo(cfg)).unwrap();
        let mut v: toml::Table = toml::from_str(&text).unwrap();
        let mut s = toml::Table::new();
        s.insert("method".into(), "gplvm".into());
        s.insert("model".into(), model.display().to_string().into());
        v.insert("synergy".into(), s.into());
        let c = Config::parse(&toml::to_string(&v).unwrap(), &repo(cfg)).unwrap();
        Pipeline::from_config(&c, &reg).unwrap()
    };
    let mut runs: Vec<(String, Pipeline)> = Vec::new();
    for cfg in [
        "apps/synhand/configs/demo.toml",
        "apps/synhand/configs/xu-leap.toml",
        "apps/synhand/configs/xu-shadow.toml",
        "apps/synhand/configs/xu-dlr-hit2.toml",
    ] {
        runs.push((format!("pca {cfg}"), pipeline(cfg)));
        runs.push((format!("gplvm {cfg}"), gplvm(cfg)));
    }
    for cfg in [
        "apps/synhand/configs/santello-allegro.toml",
        "apps/synhand/configs/mapping/leap-virtual-sphere.toml",
        "apps/synhand/configs/mapping/shadow-virtual-sphere.toml",
        "apps/synhand/configs/mapping/dlr-hit2-virtual-sphere.toml",
    ] {
        runs.push((format!("santello {cfg}"), pipeline(cfg)));
    }
    // GraspIt!'s eigengrasps on its human hand: the taxonomy carried there by joint role
    runs.push((
        "basis graspit-eigengrasps-allegro".into(),
        pipeline("apps/synhand/configs/graspit-eigengrasps-allegro.toml"),
    ));
    // the taxonomy's own synergies on the CyberGlove hand (its geometry feeds the sphere)
    runs.push((
        "glove-pca cyberglove-taxonomy-allegro".into(),
        pipeline("apps/synhand/configs/cyberglove-taxonomy-allegro.toml"),
    ));
    let mut targets = std::collections::BTreeMap::<String, Vec<String>>::new();
    for (name, mut p) in runs {
        let lib = GraspLibrary::for_pipeline(&p, &reg);
        let start = vec![0.0; p.source().input_dim()];
        let segs = compile(&prog, &text, &path, &p, &lib, &reg, &start, None)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let pb = play(&mut p, &segs, None).unwrap_or_else(|e| panic!("{name}: {e}"));
        let acts = p.target_hand().actuators().to_vec();
        for c in &pb.commands {
            for (v, a) in c.iter().zip(&acts) {
                assert!(
                    v.is_finite() && *v >= a.limits[0] && *v <= a.limits[1],
                    "{name}: {} = {v}",
                    a.name
                );
            }
        }
        assert_eq!(pb.step_ends.len(), prog.steps.len(), "{name}");
        for (k, e) in pb.target_errors.iter().enumerate() {
            assert!(*e < 1e-9, "{name}: step {} ends {e} from its target", k + 1);
        }
        // the cup step ends at the source posture the library's `cup` decodes to
        let mut q = vec![0.0; p.source_hand().n_actuators()];
        let mut z = vec![0.0; p.source().synergy_dim()];
        p.source_mut()
            .decode(lib.get("cup").unwrap(), &mut z, &mut q)
            .unwrap();
        let end = &pb.source_postures[pb.step_ends[1]];
        let gap = q
            .iter()
            .zip(end)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            gap < 1e-9,
            "{name}: cup ends {gap} rad from its decoded posture"
        );
        targets
            .entry(name.split(' ').next().unwrap().to_string())
            .or_default()
            .push(p.target_hand().name().to_string());
    }
    let _ = std::fs::remove_file(&model);
    for (m, t) in &targets {
        let mut t = t.clone();
        t.sort();
        t.dedup();
        if m != "glove-pca" && m != "basis" {
            assert!(t.len() >= 4, "{m}: only {t:?}");
        }
    }
}

/// Under Santello on the paradigmatic hand, the object names resolve to the Feix grasps the
/// hand's table assigns them, and every Feix grasp is in the library.
#[test]
fn the_paradigmatic_hand_knows_every_taxonomy_grasp_and_the_objects_grasps() {
    let reg = synhand::registry();
    let p = pipeline("apps/synhand/configs/santello-allegro.toml");
    let lib = GraspLibrary::for_pipeline(&p, &reg);
    assert_eq!(lib.get("cup"), lib.get("Medium Wrap"));
    assert_eq!(lib.get("tennis_ball"), lib.get("power sphere"));
    for g in synhand_muscle::taxonomy::grasps().unwrap() {
        assert!(lib.get(&g.name).is_some(), "{}", g.name);
    }
    assert!(lib.sources.contains(&"feix-paradigmatic".to_string()));
}

/// A source on the CyberGlove hand (PCA of the taxonomy on the glove) knows every Feix grasp and
/// the objects' grasps, each within 12 degrees (largest joint) of its definition with 4
/// synergies, as `synhand grasps` reports them (README).
#[test]
fn the_cyberglove_hand_knows_every_taxonomy_grasp_within_a_documented_error() {
    let reg = synhand::registry();
    let mut p = pipeline("apps/synhand/configs/cyberglove-taxonomy-allegro.toml");
    let lib = GraspLibrary::for_pipeline(&p, &reg);
    assert!(lib.sources.contains(&"feix-cyberglove".to_string()));
    assert_eq!(lib.get("cup"), lib.get("Medium Wrap"));
    let n = p.source_hand().n_actuators();
    for g in synhand_muscle::taxonomy::grasps().unwrap() {
        let z = lib.get(&g.name).unwrap_or_else(|| panic!("{}", g.name));
        let def = &lib.definitions[&synhand_core::registry::grasp_key(&g.name)];
        let mut q = vec![0.0; n];
        let mut zz = vec![0.0; z.len()];
        p.source_mut().decode(z, &mut zz, &mut q).unwrap();
        let worst = q
            .iter()
            .zip(def)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            worst.to_degrees() < 12.0,
            "{}: {:.2} deg",
            g.name,
            worst.to_degrees()
        );
    }
}

/// GraspIt!'s human hand has no table of its own: its library is the paradigmatic hand's
/// taxonomy carried by joint role, every Feix grasp included, and says where it came from.
#[test]
fn graspit_human_takes_the_taxonomy_carried_by_joint_role() {
    let reg = synhand::registry();
    let p = pipeline("apps/synhand/configs/graspit-eigengrasps-allegro.toml");
    let lib = GraspLibrary::for_pipeline(&p, &reg);
    assert!(
        lib.sources
            .iter()
            .any(|s| s.starts_with("feix-paradigmatic (carried by joint role")),
        "{:?}",
        lib.sources
    );
    for g in synhand_muscle::taxonomy::grasps().unwrap() {
        assert!(lib.get(&g.name).is_some(), "{}", g.name);
    }
    assert_eq!(lib.get("cup"), lib.get("Medium Wrap"));
    // each definition is a graspit-human posture within its limits
    let acts = p.source_hand().actuators().to_vec();
    for q in lib.definitions.values() {
        for (v, a) in q.iter().zip(&acts) {
            assert!(*v >= a.limits[0] && *v <= a.limits[1], "{} = {v}", a.name);
        }
    }
}

/// `open` on every shipped config whose source takes synergy coordinates: how far the source's
/// encoded `open` lands from the source hand's declared open posture, and how far the target's
/// last command of a one-step `open` program lands from the target hand's. Where the source
/// expresses the open hand (within 0.1 rad) and the mapping is joint by joint, the target must
/// end within 0.1 rad of its own open posture; every other case is reported with its reason
/// (too few synergies for the open hand; a velocity-level mapping, whose end depends on the
/// path). The README's table is this test's output (`cargo test ... -- --nocapture`).
#[test]
fn open_lands_near_each_hands_declared_open_posture_or_says_why_not() {
    let reg = synhand::registry();
    let text = "[[step]]\nkind = \"open\"\nduration = 0.5\n";
    let f = Path::new("open.toml");
    let prog = Program::parse(text, f).unwrap();
    let root = repo("apps/synhand/configs");
    let mut files = Vec::new();
    for d in [root.clone(), root.join("mapping")] {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    files.sort();
    let (mut checked, mut reported) = (0, 0);
    for path in files {
        let c = Config::load(&path).unwrap();
        let Ok(mut p) = Pipeline::from_config(&c, &reg) else {
            continue; // configs that need files made by other commands (models, recordings)
        };
        if p.source().input_kind() != synhand_core::InputKind::SynergyCoordinates {
            continue;
        }
        let lib = GraspLibrary::for_pipeline(&p, &reg);
        let z = lib
            .get("open")
            .unwrap_or_else(|| panic!("{}: no open", path.display()));
        let src_open = p.source_hand().open_posture();
        let mut q = vec![0.0; src_open.len()];
        let mut zz = vec![0.0; p.source().synergy_dim()];
        p.source_mut().decode(z, &mut zz, &mut q).unwrap();
        let e_src = q
            .iter()
            .zip(&src_open)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let start = vec![0.0; p.source().input_dim()];
        let segs = compile(&prog, text, f, &p, &lib, &reg, &start, None).unwrap();
        let pb = play(&mut p, &segs, None).unwrap();
        let last = pb.commands.last().unwrap();
        let tgt_open = p.target_hand().open_posture();
        let e_tgt = last
            .iter()
            .zip(&tgt_open)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let joint_level = matches!(p.mapping().method(), "identity" | "joint-to-joint");
        let why = if e_src > 0.1 {
            format!(
                "{} synergies of `{}` cannot express the open hand",
                p.source().synergy_dim(),
                p.source().method()
            )
        } else if !joint_level {
            format!(
                "`{}` is velocity-level: it ends where the path leads",
                p.mapping().method()
            )
        } else {
            assert!(
                e_tgt <= 0.1,
                "{}: the source expresses open ({e_src:.3} rad) but the target ends {e_tgt:.3} rad from its open posture",
                path.display()
            );
            checked += 1;
            "within 0.1 rad".to_string()
        };
        if why != "within 0.1 rad" {
            reported += 1;
        }
        println!(
            "| {} | {} k={} on {} | {} | {:.3} | {:.3} | {why} |",
            path.file_name().unwrap().to_string_lossy(),
            p.source().method(),
            p.source().synergy_dim(),
            p.source_hand().name(),
            p.target_hand().name(),
            e_src,
            e_tgt,
        );
    }
    assert!(checked + reported >= 20, "{checked} + {reported}");
}
