//! Joint correspondence by role (issue 21): joint-to-joint mappings with no hand-written table,
//! checked against the tables written by hand for the shipped configs.

use std::collections::BTreeSet;
use std::path::PathBuf;
use synhand_core::{Config, HandKinematics, Pipeline};
use synhand_joint_map::roles;

fn repo(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

fn hand(name: &str) -> std::sync::Arc<dyn HandKinematics> {
    synhand::registry()
        .build_hand(&synhand_core::Section::named(
            synhand_core::SectionKind::Source,
            name,
        ))
        .unwrap()
}

fn pairs(source: &str, target: &str) -> BTreeSet<(String, String)> {
    let (s, t) = (hand(source), hand(target));
    roles::correspondence(s.as_ref(), t.as_ref())
        .unwrap()
        .into_iter()
        .map(|p| (p.source, p.target))
        .collect()
}

/// The `(source, target)` rows of a shipped config's joint table.
fn table(config: &str) -> BTreeSet<(String, String)> {
    let v: toml::Table = toml::from_str(&std::fs::read_to_string(repo(config)).unwrap()).unwrap();
    v["mapping"]["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["source"].as_str().unwrap().to_string(),
                r["target"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// From the geometry alone, the paradigmatic hand pairs with DLR/HIT II and with Allegro
/// exactly as the shipped tables written by hand pair them (all 20 and all 16 rows).
#[test]
fn roles_pair_the_paradigmatic_hand_as_the_hand_written_tables_do() {
    assert_eq!(
        pairs("paradigmatic", "dlr-hit2"),
        table("apps/synhand/configs/mapping/dlr-hit2-joint-to-joint.toml")
    );
    assert_eq!(
        pairs("paradigmatic", "allegro"),
        table("apps/synhand/configs/santello-allegro.toml")
    );
}

/// On Shadow (24 actuators, wrist and metacarpal included) the fingers' flexions and spreads
/// land on the joints their names say, the wrist gets no role, and the little finger's spread is
/// LFJ4, not its metacarpal LFJ5. The Xu hand's fingers pair as its shipped table does; its
/// thumb pairs from the tip (T_abd to THJ3, where the table says THJ4), which the table's
/// override fixes.
#[test]
fn roles_on_shadow_follow_its_joint_names() {
    let p = pairs("paradigmatic", "shadow");
    for (f, s) in [
        ("index", "FF"),
        ("middle", "MF"),
        ("ring", "RF"),
        ("little", "LF"),
    ] {
        for (j, k) in [
            ("DIP_flex", 1),
            ("PIP_flex", 2),
            ("MCP_flex", 3),
            ("MCP_abd", 4),
        ] {
            let row = (format!("{f}_{j}"), format!("{s}J{k}"));
            assert!(p.contains(&row), "{row:?} not in {p:?}");
        }
    }
    assert!(p.contains(&("thumb_IP_flex".into(), "THJ1".into())));
    assert!(p.contains(&("thumb_MCP_flex".into(), "THJ2".into())));
    assert!(
        !p.iter().any(|(_, t)| t.starts_with("WRJ") || t == "LFJ5"),
        "{p:?}"
    );
    let xu = pairs("xu-prosthetic", "shadow");
    let written = table("apps/synhand/configs/xu-shadow.toml");
    let fingers = |s: &BTreeSet<(String, String)>| -> BTreeSet<(String, String)> {
        s.iter()
            .filter(|(a, _)| !a.starts_with('T') && !a.ends_with("_abd"))
            .cloned()
            .collect()
    };
    assert_eq!(fingers(&xu), fingers(&written));
}

/// A hand whose fingers are alike (D'Claw's three) is refused with the reason, not guessed.
#[test]
fn a_hand_without_a_thumb_is_refused_with_the_reason() {
    let (s, t) = (hand("paradigmatic"), hand("dclaw"));
    let e = roles::correspondence(s.as_ref(), t.as_ref()).unwrap_err();
    assert!(e.contains("thumb") || e.contains("fingers"), "{e}");
}

/// The shipped by-role config runs: every command within limits, index flexion followed
/// one to one from the open postures, and its override row in force.
#[test]
fn the_by_role_config_maps_without_a_table_and_honours_its_override() {
    let c = Config::load(repo("apps/synhand/configs/mapping/shadow-by-role.toml")).unwrap();
    let mut p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
    let n = p.source().input_dim();
    let mut cmd = vec![0.0; p.target_hand().n_actuators()];
    for k in 0..20 {
        let z: Vec<f64> = (0..n)
            .map(|i| if i == 0 { 0.1 * k as f64 } else { 0.0 })
            .collect();
        p.step(&z, &mut cmd).unwrap();
        for (v, a) in cmd.iter().zip(p.target_hand().actuators()) {
            assert!(
                v.is_finite() && *v >= a.limits[0] && *v <= a.limits[1],
                "{}",
                a.name
            );
        }
    }
    let q = p.source_posture().to_vec();
    let sh = p.source_hand();
    let th = p.target_hand();
    let s = sh.joint_index("index_PIP_flex").unwrap();
    let t = th.actuator_index("FFJ2").unwrap();
    let (lo, hi) = (th.actuators()[t].limits[0], th.actuators()[t].limits[1]);
    let want = (th.open_posture()[t] + q[s] - sh.open_posture()[s]).clamp(lo, hi);
    assert!((cmd[t] - want).abs() < 1e-9, "FFJ2 {} vs {want}", cmd[t]);
    // the override: thumb_TM_abd drives THJ5 (by role it would drive THJ4)
    let t5 = th.actuator_index("THJ5").unwrap();
    let s_abd = sh.joint_index("thumb_TM_abd").unwrap();
    let want5 = (q[s_abd]).clamp(th.actuators()[t5].limits[0], th.actuators()[t5].limits[1]);
    assert!(
        (cmd[t5] - want5).abs() < 1e-9,
        "THJ5 {} vs {want5}",
        cmd[t5]
    );
}

/// GraspIt!'s human hand pairs with the paradigmatic hand on all 20 joints, so the taxonomy
/// written on the paradigmatic hand carries onto it (grasp libraries, `carry_from`).
#[test]
fn graspit_human_pairs_with_the_paradigmatic_hand_on_every_joint() {
    let (s, t) = (hand("paradigmatic"), hand("graspit-human"));
    let c = roles::correspondence(s.as_ref(), t.as_ref()).unwrap();
    assert_eq!(c.len(), 20);
    let got: BTreeSet<(String, String)> = c.into_iter().map(|p| (p.source, p.target)).collect();
    for f in ["index", "middle", "ring", "little"] {
        for (a, b) in [
            ("DIP_flex", "dip_flexion"),
            ("PIP_flex", "pip_flexion"),
            ("MCP_flex", "mcp_flexion"),
            ("MCP_abd", "mcp_abduction"),
        ] {
            let row = (format!("{f}_{a}"), format!("{f}_{b}"));
            assert!(got.contains(&row), "{row:?} not in {got:?}");
        }
    }
    for (a, b) in [
        ("thumb_IP_flex", "thumb_ip_flexion"),
        ("thumb_MCP_flex", "thumb_mcp_flexion"),
    ] {
        assert!(
            got.contains(&(a.to_string(), b.to_string())),
            "{a} not on {b}: {got:?}"
        );
    }
}
