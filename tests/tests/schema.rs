//! `synhand schema` describes every shipped config and program: each validates against the
//! generated JSON Schema (the jsonschema crate, draft 2020-12), and configs that break the
//! schema's rules are refused by it.

use std::path::{Path, PathBuf};

fn files(dir: &str, ext: &str) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(dir);
    let mut out = Vec::new();
    let mut stack = vec![root];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().and_then(|x| x.to_str()) == Some(ext) {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn as_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap();
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn errors(v: &jsonschema::Validator, doc: &serde_json::Value) -> Vec<String> {
    v.iter_errors(doc)
        .map(|e| format!("{} at {}", e, e.instance_path()))
        .collect()
}

#[test]
fn every_shipped_config_validates_against_the_schema() {
    let schema = synhand::registry().config_schema();
    let v = jsonschema::validator_for(&schema).expect("the schema is a valid JSON Schema");
    let configs = files("apps/synhand/configs", "toml");
    assert!(configs.len() >= 20, "{}", configs.len());
    for f in configs
        .iter()
        .chain(&files("tests/fixtures/configs/good", "toml"))
    {
        let e = errors(&v, &as_json(f));
        assert!(e.is_empty(), "{}: {e:?}", f.display());
    }
}

#[test]
fn the_schema_refuses_what_the_config_parser_refuses() {
    let schema = synhand::registry().config_schema();
    let v = jsonschema::validator_for(&schema).unwrap();
    let ok: serde_json::Value = toml::from_str(
        "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\ndataset = \"xu2015\"\ncomponents = 2\n",
    )
    .unwrap();
    assert!(v.is_valid(&ok), "{:?}", errors(&v, &ok));
    for bad in [
        // an unknown plugin
        "[source]\nhand = \"no-such-hand\"\n[synergy]\nmethod = \"pca\"\n",
        // an unknown field of a plugin
        "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\ndataset = \"xu2015\"\nbogus = 1\n",
        // a field of another plugin
        "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\nlatent_dim = 2\n",
        // a wrong type
        "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\ncomponents = \"two\"\n",
        // an unknown section
        "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\n[bogus]\nx = 1\n",
        // a hand without parameters given one
        "[source]\nhand = \"cyberglove\"\nbogus_field = 1\n[synergy]\nmethod = \"emg-lti\"\n",
        // a runtime field of the wrong type
        "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\n[runtime]\nwait = \"sometimes\"\n",
    ] {
        let doc: serde_json::Value = toml::from_str(bad).unwrap();
        assert!(!v.is_valid(&doc), "the schema accepted:\n{bad}");
        // ...as the parser does.
        let parsed = synhand_core::Config::parse(bad, "bad.toml")
            .map_err(|e| e.to_string())
            .and_then(|c| {
                synhand_core::Pipeline::from_config(&c, &synhand::registry())
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            });
        assert!(parsed.is_err(), "the parser accepted:\n{bad}");
    }
}

#[test]
fn every_shipped_program_validates_against_the_program_schema() {
    let mut schema = synhand_core::schema::of::<synhand_program::Program>();
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema".into();
    let v = jsonschema::validator_for(&schema).unwrap();
    let programs = files("apps/synhand/programs", "toml");
    assert!(!programs.is_empty());
    for f in &programs {
        let e = errors(&v, &as_json(f));
        assert!(e.is_empty(), "{}: {e:?}", f.display());
    }
    let bad: serde_json::Value =
        toml::from_str("[[step]]\nkind = \"teleport\"\nduration = 1.0\n").unwrap();
    assert!(!v.is_valid(&bad));
}
