//! Hands from shared libraries: the Rust example plugin (built here as a cdylib), a plugin written
//! in C against `synhand_hand.h`, and every way a library can be wrong.

use nalgebra::Point3;
use std::path::{Path, PathBuf};
use std::process::Command;
use synhand_core::{Config, Error, HandKinematics, Pipeline};
use synhand_hand_dynamic::DynamicHand;
use synhand_tests::jacobian_fd_error;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// Builds the example plugin with the same cargo and target directory, and returns its path.
fn example_plugin() -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let target = std::env::var("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|_| workspace().join("target"));
    let status = Command::new(cargo)
        .current_dir(workspace())
        .args([
            "build",
            "--quiet",
            "-p",
            "synhand-example-hand",
            "--target-dir",
        ])
        .arg(&target)
        .status()
        .expect("cargo runs");
    assert!(status.success(), "building the example plugin failed");
    let lib = target.join("debug").join(format!(
        "{}synhand_example_hand{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    assert!(lib.exists(), "{}", lib.display());
    lib
}

/// Compiles C source into a shared library in a temporary folder.
fn c_library(name: &str, source: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("synhand-c-plugins-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join(format!("{name}.c"));
    std::fs::write(&src, source).unwrap();
    let out = dir.join(format!("lib{name}.so"));
    let include = workspace().join("hand-plugins/abi/include");
    let status = Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        .args(["-shared", "-fPIC", "-O1", "-o"])
        .arg(&out)
        .arg("-I")
        .arg(&include)
        .arg(&src)
        .status()
        .expect("a C compiler (cc) runs");
    assert!(status.success(), "cc failed on {name}");
    out
}

#[test]
fn the_rust_example_plugin_loads_and_its_kinematics_are_right() {
    let lib = example_plugin();
    let hand = DynamicHand::load(&lib, &serde_json::json!({ "coupling": 0.5 })).unwrap();
    assert_eq!(hand.name(), "example-gripper");
    assert_eq!(hand.n_actuators(), 2);
    assert_eq!(hand.joints().len(), 4);
    // distal = 0.5·proximal, so the actuator range is bounded by the distal limit 1.2 / 0.5 and the proximal 1.5
    assert_eq!(hand.actuators()[0].limits, [0.0, 1.5]);
    let mut q = vec![0.0; 4];
    hand.joint_positions(&[0.4, 0.2], &mut q).unwrap();
    assert_eq!(q, vec![0.4, 0.2, 0.2, 0.1]);
    let mut p = vec![Point3::origin(); 2];
    hand.reference_positions(&[0.0, 0.0], &mut p).unwrap();
    assert!(
        (p[0] - Point3::new(0.0, 0.03, 0.09)).norm() < 1e-15,
        "{:?}",
        p[0]
    );
    for q in [[0.1, 0.2], [0.7, 1.1], [1.4, 0.0]] {
        assert!(jacobian_fd_error(&hand, &q, 1e-6) < 1e-6);
    }
    // bad config: the plugin's own message comes back
    let e = DynamicHand::load(&lib, &serde_json::json!({ "fingers": 3 }))
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("refused to create a hand") && e.contains("unknown config key `fingers`"),
        "{e}"
    );
}

#[test]
fn a_dynamic_hand_runs_in_a_pipeline_from_config() {
    let lib = example_plugin();
    let dir = std::env::temp_dir().join(format!("synhand-dyn-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = format!(
        "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\ndataset = \"xu2015\"\n[target]\nhand = \"dynamic\"\nlibrary = \"{}\"\nconfig = {{ width = 0.08 }}\n[mapping]\nmethod = \"joint-to-joint\"\njoints = [ {{ source = \"T_mcp\", target = \"left_proximal\" }}, {{ source = \"I_mcp\", target = \"right_proximal\" }} ]\n",
        lib.display()
    );
    let c = Config::parse(&cfg, dir.join("dyn.toml")).unwrap();
    let mut p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
    let mut cmd = [0.0; 2];
    for i in 0..50 {
        p.step(&[i as f64 * 0.1, 0.0], &mut cmd).unwrap();
        assert!(cmd.iter().all(|v| (0.0..=1.5).contains(v)));
    }
    // mapping to a coupled joint of the plugin is refused by name
    let bad = cfg.replace("target = \"left_proximal\"", "target = \"left_distal\"");
    let c = Config::parse(&bad, dir.join("dyn.toml")).unwrap();
    let e = Pipeline::from_config(&c, &synhand::registry())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("coupled joint"), "{e}");
    drop(p);
    std::fs::remove_dir_all(&dir).ok();
}

const C_HAND: &str = r#"
#include "synhand_hand.h"
#include <math.h>
/* A one-joint pendulum finger of length 0.1 m, written in C. */
static int dummy;
#ifdef FILL_ERROR
#include <string.h>
/* Refuses, filling the whole error buffer with no terminating NUL. */
static void *create(const char *cfg, char *err, size_t n) { (void)cfg; memset(err, 'x', n); return 0; }
#else
static void *create(const char *cfg, char *err, size_t n) { (void)cfg; (void)err; (void)n; return &dummy; }
#endif
static void destroy(void *h) { (void)h; }
static const char *name(void *h) { (void)h; return "c-pendulum"; }
static size_t one(void *h) { (void)h; return 1; }
static int32_t actuator(void *h, size_t i, SynhandActuator *o) { (void)h; if (i) return 1; o->name = "swing"; o->kind = SYNHAND_REVOLUTE; return 0; }
static int32_t joint(void *h, size_t i, SynhandJoint *o) { (void)h; if (i) return 1;
  o->name = "swing"; o->kind = SYNHAND_REVOLUTE; o->lower = -1; o->upper = 1; o->actuator = 0; o->multiplier = 1; o->offset = 0; return 0; }
static int32_t refpt(void *h, size_t i, SynhandReferencePoint *o) { (void)h; if (i) return 1;
  o->name = "tip"; o->link = "finger"; o->offset[0] = o->offset[1] = o->offset[2] = 0; return 0; }
static int32_t pos(void *h, const double *q, size_t na, double *out, size_t n) { (void)h; if (na != 1 || n != 3) return 1;
  out[0] = 0; out[1] = 0.1 * sin(q[0]); out[2] = 0.1 * cos(q[0]); return 0; }
static int32_t jac(void *h, const double *q, size_t na, double *out, size_t r, size_t c, ptrdiff_t rs, ptrdiff_t cs) {
  (void)h; (void)cs; if (na != 1 || r != 3 || c != 1) return 1;
  out[0] = 0; out[rs] = 0.1 * cos(q[0]); out[2 * rs] = -0.1 * sin(q[0]); return 0; }
static const SynhandHandVTable table = { SYNHAND_HAND_ABI_VERSION, sizeof(SynhandHandVTable), create, destroy, name,
  one, one, one, actuator, joint, refpt, pos, jac };
uint32_t synhand_hand_abi_version(void) { return VERSION; }
#ifndef NO_TABLE
const SynhandHandVTable *synhand_hand_plugin(void) { return &table; }
#endif
"#;

#[test]
fn a_plugin_written_in_c_loads() {
    let lib = c_library(
        "c_pendulum",
        &format!("#define VERSION SYNHAND_HAND_ABI_VERSION\n{C_HAND}"),
    );
    let hand = DynamicHand::load(&lib, &serde_json::json!({})).unwrap();
    assert_eq!(hand.name(), "c-pendulum");
    let mut p = [Point3::origin()];
    hand.reference_positions(&[0.3], &mut p).unwrap();
    assert!((p[0].y - 0.1 * 0.3f64.sin()).abs() < 1e-15);
    assert!(jacobian_fd_error(&hand, &[0.3], 1e-6) < 1e-6);
}

fn load_err(lib: &Path) -> String {
    match DynamicHand::load(lib, &serde_json::json!({})) {
        Ok(_) => panic!("{} loaded", lib.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_plugins_are_clear_errors() {
    let wrong_version = c_library("wrong_version", &format!("#define VERSION 99u\n{C_HAND}"));
    let e = load_err(&wrong_version);
    assert!(
        e.contains("plugin ABI version 99") && e.contains("libwrong_version.so"),
        "{e}"
    );

    let no_table = c_library(
        "no_table",
        &format!("#define VERSION SYNHAND_HAND_ABI_VERSION\n#define NO_TABLE\n{C_HAND}"),
    );
    let e = load_err(&no_table);
    assert!(e.contains("missing symbol `synhand_hand_plugin`"), "{e}");

    // An error message that fills the buffer without a NUL is read up to the buffer's end and
    // no further (valgrind saw the host read past the 1,024-byte block).
    let unterminated = c_library(
        "unterminated_error",
        &format!("#define VERSION SYNHAND_HAND_ABI_VERSION\n#define FILL_ERROR\n{C_HAND}"),
    );
    let e = load_err(&unterminated);
    let xs = e.chars().filter(|&c| c == 'x').count();
    assert!(e.contains("refused to create a hand"), "{e}");
    assert!((1024..1024 + 8).contains(&xs), "{xs} x in {e}");

    let not_plugin = c_library("not_a_plugin", "int answer(void) { return 42; }\n");
    let e = load_err(&not_plugin);
    assert!(e.contains("not a synhand hand plugin"), "{e}");

    let e = load_err(Path::new("/no/such/libhand.so"));
    assert!(
        e.contains("/no/such/libhand.so") && e.contains("no such file"),
        "{e}"
    );

    let text = std::env::temp_dir().join(format!("synhand-not-elf-{}.so", std::process::id()));
    std::fs::write(&text, "not a library").unwrap();
    let e = load_err(&text);
    assert!(e.contains("cannot be loaded as a shared library"), "{e}");
    std::fs::remove_file(&text).ok();

    // through a config, the error also names the config and the section
    let cfg = format!(
        "[source]\nhand = \"dynamic\"\nlibrary = \"{}\"\n[synergy]\nmethod = \"pca\"\n",
        wrong_version.display()
    );
    let c = Config::parse(&cfg, "plugin.toml").unwrap();
    match Pipeline::from_config(&c, &synhand::registry()) {
        Err(Error::InSection { location, .. }) => {
            assert!(location.starts_with("plugin.toml:2"), "{location}")
        }
        Err(other) => panic!("{other}"),
        Ok(_) => panic!("loaded"),
    }
}
