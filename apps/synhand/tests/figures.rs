//! `synhand figures` regenerates every figure the README shows, and each carries its axes:
//! charts their axis titles and tick labels, hand pictures their base-frame triad and scale bar.

use std::path::{Path, PathBuf};
use std::process::Command;
use synhand::figures::*;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The `apps/synhand/docs/*.svg` files the README shows.
fn readme_figures() -> Vec<String> {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let mut out: Vec<String> = readme
        .split("apps/synhand/docs/")
        .skip(1)
        .filter_map(|s| s.split(".svg").next())
        .filter(|n| !n.is_empty() && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '-'))
        .map(|n| format!("{n}.svg"))
        .collect();
    out.sort();
    out.dedup();
    out
}

/// Numbers drawn as text (tick labels).
fn numeric_texts(svg: &str) -> usize {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| t.split('>').nth(1)?.split('<').next())
        .filter(|s| s.trim().parse::<f64>().is_ok())
        .count()
}

#[test]
fn every_readme_figure_is_regenerated_and_has_its_axes() {
    let dir = std::env::temp_dir().join(format!("synhand-figures-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_synhand"))
        .args(["figures", "-o"])
        .arg(&dir)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let shown = readme_figures();
    assert!(shown.len() >= 11, "the README shows {shown:?}");
    for name in &shown {
        let path = dir.join(name);
        let svg = std::fs::read_to_string(&path).unwrap_or_else(|e| {
            panic!("the README shows {name}, `synhand figures` wrote none: {e}")
        });
        let chart_axes: Option<[&str; 2]> = if name.starts_with("gplvm-") {
            Some([X_AXIS_LATENT, Y_AXIS_LATENT])
        } else if name == "pca-singular-values.svg" {
            Some([X_AXIS_COMPONENT, Y_AXIS_SINGULAR])
        } else if name.starts_with("pca-") {
            Some([X_AXIS_SYNERGY, Y_AXIS_SYNERGY])
        } else if name.starts_with("fidelity-") {
            Some([X_AXIS_TIME, Y_AXIS_ANGLE])
        } else if name.starts_with("emg-lti-") {
            Some([X_AXIS_OUTPUT, Y_AXIS_CORRELATION])
        } else {
            None
        };
        match chart_axes {
            Some(axes) => {
                for a in axes {
                    assert!(svg.contains(a), "{name}: no axis title `{a}`");
                }
                assert!(numeric_texts(&svg) >= 8, "{name}: too few tick labels");
                if name.starts_with("gplvm-") {
                    assert!(svg.contains(Y_AXIS_VARIANCE), "{name}: no colour bar");
                }
            }
            None => {
                // A hand picture: the base frame's axes per frame and a scale bar.
                for axis in [">x</text>", ">y</text>", ">z</text>"] {
                    assert!(svg.contains(axis), "{name}: no base-frame axis {axis}");
                }
                assert!(svg.contains(" mm</text>"), "{name}: no scale bar");
            }
        }
    }
}
