//! The `basis` method: a fixed linear basis read from a file. The Santello basis written as CSV
//! reproduces the `santello` source exactly; GraspIt!'s eigengrasps decode as GraspIt computes
//! them (evaluated here from the XML on its own) and drive the virtual sphere onto Allegro from a
//! shipped config; bad files are refused with the file, the line and what was expected.

use std::path::{Path, PathBuf};
use synhand_core::{Config, HandKinematics, Pipeline, SynergySource};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("synhand-basis-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn pipeline_in(dir: &Path, text: &str) -> Result<Pipeline, synhand_core::Error> {
    let f = dir.join("config.toml");
    std::fs::write(&f, text).unwrap();
    let c = Config::load(&f)?;
    Pipeline::from_config(&c, &synhand::registry())
}

#[test]
fn the_santello_basis_as_csv_is_the_santello_source() {
    let s = synhand_santello::santello_synergies().unwrap();
    let mut csv = String::from("# the Santello basis, rows shuffled\njoint,origin");
    for k in 1..=15 {
        csv.push_str(&format!(",s{k}"));
    }
    csv.push('\n');
    let n = s.actuators().len();
    for r in (0..n).rev() {
        csv.push_str(&format!("{},{:e}", s.actuators()[r], s.mean()[r]));
        for c in 0..15 {
            csv.push_str(&format!(",{:e}", s.basis()[(r, c)]));
        }
        csv.push('\n');
    }
    let d = tmp("santello");
    std::fs::write(d.join("santello.csv"), csv).unwrap();
    let mut p = pipeline_in(
        &d,
        "[source]\nhand = \"paradigmatic\"\n[synergy]\nmethod = \"basis\"\nfile = \"santello.csv\"\ncomponents = 4\n",
    )
    .unwrap();
    let mut santello = s.truncated(4).unwrap();
    let z = [0.7, -0.3, 0.2, 0.1];
    let (mut q1, mut q2, mut zz) = (vec![0.0; n], vec![0.0; n], vec![0.0; 4]);
    p.source_mut().decode(&z, &mut zz, &mut q1).unwrap();
    santello.decode(&z, &mut zz, &mut q2).unwrap();
    for (a, b) in q1.iter().zip(&q2) {
        assert!((a - b).abs() < 1e-12);
    }
    let (mut e1, mut e2) = (vec![0.0; 4], vec![0.0; 4]);
    p.source().encode(&q1, &mut e1).unwrap();
    santello.encode(&q2, &mut e2).unwrap();
    for ((a, b), w) in e1.iter().zip(&e2).zip(&z) {
        assert!((a - b).abs() < 1e-9 && (a - w).abs() < 1e-9);
    }
}

/// GraspIt's eigengrasp decode, from the XML alone: each EG normalised, sparse entries 0,
/// `q = origin + Eᵀ a`.
fn graspit_decode(xml: &str, a: &[f64]) -> Vec<f64> {
    let doc = roxmltree::Document::parse(xml).unwrap();
    let root = doc.root_element();
    let n: usize = root.attribute("dimensions").unwrap().parse().unwrap();
    let vals = |node: roxmltree::Node| -> Vec<f64> {
        let dv = node.children().find(|c| c.has_tag_name("DimVals")).unwrap();
        (0..n)
            .map(|k| {
                dv.attribute(format!("d{k}").as_str())
                    .map(|v| v.trim().parse::<f64>().unwrap())
                    .unwrap_or(0.0)
            })
            .collect()
    };
    let mut q = vals(root.children().find(|c| c.has_tag_name("ORIGIN")).unwrap());
    for (eg, ak) in root.children().filter(|c| c.has_tag_name("EG")).zip(a) {
        let e = vals(eg);
        let norm = e.iter().map(|x| x * x).sum::<f64>().sqrt();
        for (qi, ei) in q.iter_mut().zip(&e) {
            *qi += ak * ei / norm;
        }
    }
    q
}

#[test]
fn graspit_eigengrasps_decode_as_graspit_does_and_drive_the_virtual_sphere() {
    let c = Config::load(repo(
        "apps/synhand/configs/graspit-eigengrasps-allegro.toml",
    ))
    .unwrap();
    let mut p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
    let xml = std::fs::read_to_string(repo(
        "hand-plugins/graspit/models/human_hand/eigen/human_eigen_cgdb.xml",
    ))
    .unwrap();
    let a = [0.4, -0.25];
    let want = graspit_decode(&xml, &a);
    let mut q = vec![0.0; 20];
    let mut z = vec![0.0; 2];
    p.source_mut().decode(&a, &mut z, &mut q).unwrap();
    for (k, (x, y)) in q.iter().zip(&want).enumerate() {
        assert!((x - y).abs() < 1e-12, "d{k}: {x} vs {y}");
    }
    // the origin is inside every DOF's range, so nothing was clamped
    let acts = p.target_hand().actuators().to_vec();
    let mut cmd = vec![0.0; p.command_layout().len()];
    p.step(&[0.0, 0.0], &mut cmd).unwrap();
    let first = cmd.clone();
    for k in 1..=400 {
        let s = k as f64 / 400.0;
        p.step(&[1.5 * s, -0.5 * s], &mut cmd).unwrap();
        for (v, a) in cmd.iter().zip(&acts) {
            assert!(
                v.is_finite() && *v >= a.limits[0] && *v <= a.limits[1],
                "{} = {v}",
                a.name
            );
        }
    }
    let moved = first
        .iter()
        .zip(&cmd)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.05, "Allegro moved only {moved} rad");
}

#[test]
fn bad_basis_files_name_the_file_the_line_and_what_was_expected() {
    let d = tmp("bad");
    let hand =
        "[source]\nhand = \"paradigmatic\"\n[synergy]\nmethod = \"basis\"\nfile = \"b.csv\"\n";
    let names: Vec<String> = synhand_santello::santello_synergies()
        .unwrap()
        .actuators()
        .to_vec();
    let rows = |skip: usize, bad: Option<&str>| {
        let mut s = String::from("joint,origin,s1\n");
        for (i, n) in names.iter().enumerate().skip(skip) {
            let v = if i == 3 { bad.unwrap_or("0.1") } else { "0.1" };
            s.push_str(&format!("{n},0,{v}\n"));
        }
        s
    };
    let cases: Vec<(String, &str)> = vec![
        (
            rows(0, Some("abc")),
            "line 5: column `s1`: `abc` is not a finite number",
        ),
        (rows(1, None), "does not name: [\"thumb_TM_abd\"]"),
        (
            rows(0, None).replace("index_MCP_abd", "index_abd"),
            "joint `index_abd` is not an actuator of hand",
        ),
        (
            "name,value\n".to_string(),
            "line 1: expected the header `joint,origin,",
        ),
    ];
    for (text, want) in cases {
        std::fs::write(d.join("b.csv"), &text).unwrap();
        let e = pipeline_in(&d, hand).err().expect("refused").to_string();
        assert!(
            e.contains("b.csv") && e.contains(want),
            "{e}\n(wanted {want})"
        );
    }
    // XML: dimensions that do not match the hand, an attribute beyond them, not XML
    let xml_hand = hand.replace("b.csv", "e.xml");
    for (text, want) in [
        (
            "<EigenGrasps dimensions=\"3\"><EG><DimVals d0=\"1\"/></EG></EigenGrasps>",
            "dimensions=\"3\", but 20 actuators",
        ),
        (
            "<EigenGrasps dimensions=\"20\">\n<EG><DimVals d20=\"1\"/></EG></EigenGrasps>",
            "line 2: attribute `d20`: expected d0 … d19",
        ),
        ("<EigenGrasps", "not XML"),
    ] {
        std::fs::write(d.join("e.xml"), text).unwrap();
        let e = pipeline_in(&d, &xml_hand)
            .err()
            .expect("refused")
            .to_string();
        assert!(
            e.contains("e.xml") && e.contains(want),
            "{e}\n(wanted {want})"
        );
    }
}

/// An eigengrasp file without an origin takes each DOF's range midpoint, and one outside a
/// DOF's range is clamped into it; trailing spaces in values are read.
#[test]
fn a_missing_origin_is_the_midpoint_and_an_origin_outside_is_clamped() {
    let d = tmp("origin");
    let hand = synhand_hand_graspit::load(Path::new(synhand_hand_graspit::MODEL_PATH)).unwrap();
    let cfg = format!(
        "[source]\nhand = \"graspit-human\"\n[synergy]\nmethod = \"basis\"\nfile = \"e.xml\"\n"
    );
    std::fs::write(
        d.join("e.xml"),
        "<EigenGrasps dimensions=\"20\"><EG><DimVals d1=\"2.0 \"/></EG></EigenGrasps>",
    )
    .unwrap();
    let mut p = pipeline_in(&d, &cfg).unwrap();
    let mut q = vec![0.0; 20];
    p.source_mut().decode(&[0.5], &mut [0.0], &mut q).unwrap();
    for (i, a) in hand.actuators().iter().enumerate() {
        let mid = 0.5 * (a.limits[0] + a.limits[1]);
        let want = if i == 1 { mid + 0.5 } else { mid };
        assert!(
            (q[i] - want).abs() < 1e-12,
            "{}: {} vs {want}",
            a.name,
            q[i]
        );
    }
    std::fs::write(
        d.join("e.xml"),
        "<EigenGrasps dimensions=\"20\"><EG><DimVals d1=\"1\"/></EG><ORIGIN><DimVals d0=\"5\" d1=\"0.2\"/></ORIGIN></EigenGrasps>",
    )
    .unwrap();
    let mut p = pipeline_in(&d, &cfg).unwrap();
    p.source_mut().decode(&[0.0], &mut [0.0], &mut q).unwrap();
    assert!((q[0] - hand.actuators()[0].limits[1]).abs() < 1e-12);
    assert!((q[1] - 0.2).abs() < 1e-12 && q[2] == 0.0);
}
