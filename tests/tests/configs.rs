//! Configs: a folder of bad configs where each must fail with its own error (file, line, field),
//! bad URDFs, the shipped configs, and the identity / joint-to-joint swap.

use std::path::{Path, PathBuf};
use synhand_core::{Config, Error, Pipeline};

fn fixtures(sub: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(sub);
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

fn expectation<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("# expect-{key}: ")))
}

/// What `synhand check` does: the pipeline, and what `run` and `sim-hand` check before they
/// touch the bus.
fn build(path: &Path) -> Result<Pipeline, Error> {
    let c = Config::load(path)?;
    let p = Pipeline::from_config(&c, &synhand::registry())?;
    let rt = |e: synhand_runtime::RuntimeError| match e {
        synhand_runtime::RuntimeError::Config(e) => Error::Config(e),
        synhand_runtime::RuntimeError::Synhand(e) => e,
        other => Error::io(path, other),
    };
    synhand_runtime::check_node(&c, &p).map_err(rt)?;
    synhand_runtime::check_sim(&c, p.target_hand().as_ref()).map_err(rt)?;
    Ok(p)
}

#[test]
fn every_bad_config_names_its_file_line_and_field() {
    let files = fixtures("configs/bad");
    assert!(files.len() >= 20);
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let err = match build(&f) {
            Ok(_) => panic!("{}: a bad config was accepted", f.display()),
            Err(e) => e,
        };
        let msg = err.to_string();
        if let Some(m) = expectation(&text, "message") {
            assert!(
                msg.contains(m),
                "{}: message `{msg}` lacks `{m}`",
                f.display()
            );
        }
        let fname = f.file_name().unwrap().to_str().unwrap();
        assert!(
            msg.contains(fname) || !matches!(err, Error::Config(_)),
            "{}: `{msg}` does not name the file",
            f.display()
        );
        if let Some(field) = expectation(&text, "field") {
            match &err {
                Error::Config(c) => {
                    assert_eq!(c.field.as_deref(), Some(field), "{}: {msg}", f.display())
                }
                other => panic!(
                    "{}: expected a config error naming `{field}`, got `{other}`",
                    f.display()
                ),
            }
        }
        if let Some(pat) = expectation(&text, "line-of") {
            let want = text
                .lines()
                .enumerate()
                .find(|(_, l)| !l.starts_with('#') && l.contains(pat))
                .map(|(i, _)| i + 1)
                .unwrap();
            match &err {
                Error::Config(c) => assert_eq!(c.line, Some(want), "{}: {msg}", f.display()),
                other => panic!(
                    "{}: expected a config error at line {want}, got `{other}`",
                    f.display()
                ),
            }
            assert!(
                msg.contains(&format!("{fname}:{want}:")),
                "{}: `{msg}`",
                f.display()
            );
        }
    }
}

#[test]
fn every_bad_urdf_gives_its_error_with_the_file() {
    for f in fixtures("urdf/bad") {
        let text = std::fs::read_to_string(&f).unwrap();
        let want = text.lines().find_map(|l| {
            l.trim()
                .strip_prefix("<!-- expect: ")
                .and_then(|s| s.strip_suffix(" -->"))
        });
        let err = synhand_hand_urdf::load_urdf(&f, &Default::default())
            .err()
            .unwrap_or_else(|| panic!("{} loaded", f.display()));
        let msg = err.to_string();
        assert!(
            msg.contains(f.file_name().unwrap().to_str().unwrap()),
            "{msg}"
        );
        match want {
            Some(w) => assert!(msg.contains(w), "{}: `{msg}` lacks `{w}`", f.display()),
            None => assert!(
                msg.contains("not a readable URDF") || msg.contains("not well-formed XML"),
                "{msg}"
            ),
        }
    }
    // the missing limit is located
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/urdf/bad/missing-limit.urdf");
    let msg = synhand_hand_urdf::load_urdf(&f, &Default::default())
        .err()
        .unwrap()
        .to_string();
    assert!(msg.contains("missing-limit.urdf:5:"), "{msg}");
}

#[test]
fn shipped_configs_build() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../apps/synhand/configs");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().and_then(|s| s.to_str()) == Some("toml") {
            build(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
    }
    assert!(n >= 2);
}

#[test]
fn good_fixture_configs_build_and_step() {
    for f in fixtures("configs/good") {
        let mut p = build(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let mut cmd = vec![0.0; p.target_hand().n_actuators()];
        let z = vec![0.1; p.source().input_dim()];
        p.step(&z, &mut cmd).unwrap();
        assert!(cmd.iter().all(|v| v.is_finite()));
    }
}

fn commands(config: &str, inputs: &[[f64; 2]]) -> Vec<Vec<f64>> {
    let c = Config::parse(config, "swap.toml").unwrap();
    let mut p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
    let mut cmd = vec![0.0; p.target_hand().n_actuators()];
    inputs
        .iter()
        .map(|z| {
            p.step(z, &mut cmd).unwrap();
            cmd.clone()
        })
        .collect()
}

#[test]
fn swapping_identity_for_unit_joint_to_joint_changes_nothing() {
    let base = "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\ndataset = \"xu2015\"\ncomponents = 2\ncentre = \"midpoint\"\n";
    let identity = format!("{base}[mapping]\nmethod = \"identity\"\n");
    let rows: Vec<String> = synhand_hand_xu_prosthetic::ACTUATORS
        .iter()
        .map(|a| format!("{{ source = \"{a}\", target = \"{a}\", scale = 1.0, offset = 0.0 }}"))
        .collect();
    let j2j = format!(
        "{base}[mapping]\nmethod = \"joint-to-joint\"\njoints = [{}]\n",
        rows.join(", ")
    );
    let inputs: Vec<[f64; 2]> = (0..200)
        .map(|i| [(i as f64 * 0.05).sin() * 2.0, (i as f64 * 0.03).cos()])
        .collect();
    let a = commands(&identity, &inputs);
    let b = commands(&j2j, &inputs);
    assert_eq!(a, b);
    // and no mapping section at all means identity
    assert_eq!(commands(base, &inputs), a);
}
