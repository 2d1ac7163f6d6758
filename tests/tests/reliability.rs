//! Data that is wrong is refused and data that is merely poor is reported (issue 20's
//! reproducers): duplicate and constant table columns, a model for another hand, a GPLVM
//! centring setting that must take effect.

use std::path::Path;
use synhand_core::{Config, HandKinematics, PostureSet, Section, SectionKind};

fn xu() -> (
    synhand_core::Registry,
    std::sync::Arc<dyn HandKinematics>,
    &'static str,
) {
    let reg = synhand::registry();
    let hand = reg
        .build_hand(&Section::named(SectionKind::Source, "xu-prosthetic"))
        .unwrap();
    let csv = reg.dataset("xu2015").unwrap().csv;
    (reg, hand, csv)
}

/// The table with its comment lines dropped, as (header, rows).
fn table(csv: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = csv
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty());
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|s| s.trim().to_string()).collect())
        .collect();
    (header, rows)
}

fn join(header: &[String], rows: &[Vec<String>]) -> String {
    let mut s = header.join(",") + "\n";
    for r in rows {
        s.push_str(&r.join(","));
        s.push('\n');
    }
    s
}

#[test]
fn a_table_with_a_duplicate_column_is_refused() {
    let (_, hand, csv) = xu();
    let (mut header, mut rows) = table(csv);
    let a = hand.actuators()[2].name.clone();
    let c = header.iter().position(|h| *h == a).unwrap();
    header.push(a.clone());
    for r in &mut rows {
        let v = r[c].clone();
        r.push(v);
    }
    let e = PostureSet::parse(
        &join(&header, &rows),
        Path::new("dup.csv"),
        Default::default(),
        hand.as_ref(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("dup.csv:1") && e.contains(&format!("names `{a}` twice")),
        "{e}"
    );
}

#[test]
fn a_constant_column_is_warned_about_and_the_warning_kept_with_the_model() {
    let (_, hand, csv) = xu();
    let (header, mut rows) = table(csv);
    let a = hand.actuators()[4].name.clone();
    let c = header.iter().position(|h| *h == a).unwrap();
    for r in &mut rows {
        r[c] = "0.25".into();
    }
    let set = PostureSet::parse(
        &join(&header, &rows),
        Path::new("const.csv"),
        synhand_core::AngleUnit::Deg,
        hand.as_ref(),
    )
    .unwrap();
    assert_eq!(set.constant_actuators(), vec![a.as_str()]);
    let w = set.warnings();
    assert!(
        w.len() == 1 && w[0].contains(&a) && w[0].contains("never move"),
        "{w:?}"
    );
    let model = synhand_pca::fit(&set, hand.as_ref(), synhand_pca::Centring::Mean, 2).unwrap();
    assert_eq!(model.warnings, w);
    // The shipped table has none.
    let shipped = PostureSet::parse(
        csv,
        Path::new("xu.csv"),
        synhand_core::AngleUnit::Deg,
        hand.as_ref(),
    )
    .unwrap();
    assert!(shipped.warnings().is_empty(), "{:?}", shipped.warnings());
}

#[test]
fn a_model_saved_for_another_hand_is_refused_by_name() {
    let (reg, hand, _) = xu();
    let dir = std::env::temp_dir().join(format!("synhand-reliability-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let c = Config::parse(
        "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\ndataset = \"xu2015\"\n",
        "x.toml",
    )
    .unwrap();
    let src = reg.build_synergy(&c.synergy, &hand).unwrap();
    let mut model = src.model_json().unwrap();
    // Same joint names, another hand: a URDF copy, a left hand, a re-named model.
    model["hand"] = "xu-prosthetic-copy".into();
    let f = dir.join("other.json");
    std::fs::write(&f, serde_json::to_string(&model).unwrap()).unwrap();
    let e = synhand_pca::PcaSource::load(&f, hand.as_ref())
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("other.json") && e.contains("fitted on hand `xu-prosthetic-copy`"),
        "{e}"
    );
}

#[test]
fn gplvm_centre_midpoint_is_honoured() {
    let (reg, hand, _) = xu();
    let fit = |centre: &str| {
        let c = Config::parse(
            &format!("[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"gplvm\"\ndataset = \"xu2015\"\niterations = 5\ninterpolants = 0\ncentre = \"{centre}\"\n"),
            "g.toml",
        )
        .unwrap();
        let src = reg.build_synergy(&c.synergy, &hand).unwrap();
        let m = src.model_json().unwrap();
        m["mean"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect::<Vec<f64>>()
    };
    let mid = fit("midpoint");
    for (m, a) in mid.iter().zip(hand.actuators()) {
        let want = 0.5 * (a.limits[0] + a.limits[1]).to_degrees();
        assert!((m - want).abs() < 1e-9, "{}: {m} vs {want}", a.name);
    }
    let mean = fit("mean");
    assert!(
        mean.iter().zip(&mid).any(|(a, b)| (a - b).abs() > 1.0),
        "the data mean equals the midpoints: {mean:?}"
    );
}
