//! Random configs and URDFs: each is a clear error or a valid hand, never a panic.
//!
//! Property tests (proptest, stable Rust) over configs built from the schema's own sections,
//! keys and plugin names with random values (NaN, infinities, negatives, huge numbers, wrong
//! types, unknown keys), and over the shipped Allegro URDF with random damage (cut, repeated
//! or inserted text, numbers replaced by NaN or 1e309, elements and comments inserted). The
//! fuzz targets in `tests/fuzz` (cargo-fuzz, nightly) search the same spaces for longer.

use proptest::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use synhand_core::{Config, HandKinematics, Pipeline};

const HANDS: &[&str] = &[
    "xu-prosthetic",
    "allegro",
    "leap",
    "shadow",
    "dclaw",
    "barrett",
    "paradigmatic",
    "dlr-hit2",
    "modha",
    "dexmart",
    "cyberglove",
    "urdf",
    "table",
    "dynamic",
    "no-such-hand",
];
const METHODS: &[&str] = &["pca", "santello", "identity", "no-such-method"];
const MAPPINGS: &[&str] = &[
    "identity",
    "joint-map",
    "virtual-sphere",
    "fingertip-ik",
    "nope",
];
const KEYS: &[&str] = &[
    "dataset",
    "components",
    "centre",
    "units",
    "sets",
    "model",
    "urdf",
    "base",
    "reference_points",
    "joints",
    "damping",
    "rate_hz",
    "initial_target",
    "max_joint_speed",
    "hand_id",
    "prefix",
    "input_timeout_s",
    "safe_posture",
    "safe_speed",
    "status_rate_hz",
    "spin_before_s",
    "time_constant_s",
    "max_velocity",
    "initial",
    "mass",
    "friction",
    "shape",
    "radius",
    "bogus",
];

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("-1".to_string()),
        Just("0".to_string()),
        Just("1e-320".to_string()),
        Just("1e308".to_string()),
        Just("9223372036854775807".to_string()),
        (-3.0f64..3.0).prop_map(|v| format!("{v}")),
        (0u32..40).prop_map(|v| v.to_string()),
        Just("\"xu2015\"".to_string()),
        Just("\"zero\"".to_string()),
        Just("\"midpoint\"".to_string()),
        Just("\"\"".to_string()),
        Just("\"../../no/such/file\"".to_string()),
        Just("[]".to_string()),
        Just("[nan, 1]".to_string()),
        proptest::collection::vec(-2.0f64..2.0, 0..20).prop_map(|v| format!("{v:?}")),
        Just("{ xyz = [0, 0, nan], rpy = [0, 0, 0] }".to_string()),
        Just("true".to_string()),
    ]
}

fn fields() -> impl Strategy<Value = String> {
    proptest::collection::vec((prop::sample::select(KEYS), value()), 0..4).prop_map(|kv| {
        kv.into_iter()
            .map(|(k, v)| format!("{k} = {v}\n"))
            .collect::<String>()
    })
}

/// A config of random sections, plugin names and fields.
fn random_config() -> impl Strategy<Value = String> {
    (
        prop::sample::select(HANDS),
        prop::sample::select(METHODS),
        prop::option::of((prop::sample::select(MAPPINGS), prop::sample::select(HANDS))),
        fields(),
        fields(),
        fields(),
        prop::sample::select(&["pipeline", "runtime", "sim", "object", "grasp", "runtime.services"][..]),
        fields(),
    )
        .prop_map(|(hand, method, target, f_src, f_syn, f_map, section, f_sec)| {
            let mut s = format!("[source]\nhand = \"{hand}\"\n{f_src}\n[synergy]\nmethod = \"{method}\"\n{f_syn}\n");
            if let Some((mapping, target)) = target {
                s.push_str(&format!("[mapping]\nmethod = \"{mapping}\"\n{f_map}\n[target]\nhand = \"{target}\"\n"));
            }
            s.push_str(&format!("[{section}]\n{f_sec}"));
            s
        })
}

const SHIPPED: &[&str] = &[
    include_str!("../../apps/synhand/configs/demo.toml"),
    include_str!("../../apps/synhand/configs/xu-identity.toml"),
    include_str!("../../apps/synhand/configs/santello-allegro.toml"),
    include_str!("../../apps/synhand/configs/xu-leap.toml"),
];

/// A shipped config with random fields added to one of its sections (or a new one).
fn damaged_config() -> impl Strategy<Value = String> {
    (
        prop::sample::select(SHIPPED),
        prop::sample::select(
            &[
                "source",
                "synergy",
                "mapping",
                "target",
                "pipeline",
                "runtime",
                "sim",
                "grasp",
                "runtime.services",
            ][..],
        ),
        fields(),
    )
        .prop_map(|(base, section, f)| {
            let header = format!("[{section}]\n");
            match base.find(&header) {
                Some(at) => {
                    let at = at + header.len();
                    format!("{}{f}{}", &base[..at], &base[at..])
                }
                None => format!("{base}\n{header}{f}"),
            }
        })
}

fn config() -> impl Strategy<Value = String> {
    prop_oneof![random_config(), damaged_config()]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn a_random_config_is_a_clear_error_or_a_pipeline_that_steps_within_limits(text in config(), z in proptest::collection::vec(-3.0f64..3.0, 0..6)) {
        let reg = synhand::registry();
        let r = catch_unwind(AssertUnwindSafe(|| {
            let c = match Config::parse(&text, "random.toml") {
                Ok(c) => c,
                Err(e) => return Err(e.to_string()),
            };
            let mut p = Pipeline::from_config(&c, &reg).map_err(|e| e.to_string())?;
            let mut cmd = vec![0.0; p.target_hand().n_actuators()];
            let n = p.source().input_dim();
            let u: Vec<f64> = (0..n).map(|i| z.get(i).copied().unwrap_or(0.0)).collect();
            if p.step(&u, &mut cmd).is_ok() {
                for (v, a) in cmd.iter().zip(p.command_layout()) {
                    assert!(v.is_finite() && *v >= a.limits[0] && *v <= a.limits[1],
                        "command {v} outside {:?} of `{}`", a.limits, a.name);
                }
            }
            Ok(())
        }));
        match r {
            Err(_) => panic!("panicked on\n{text}"),
            Ok(Err(msg)) => prop_assert!(!msg.trim().is_empty() && !msg.contains("panicked"), "empty error for\n{text}"),
            Ok(Ok(())) => {}
        }
    }
}

const ALLEGRO: &str =
    include_str!("../../hand-plugins/urdf/models/allegro/allegro_hand_right.urdf");

#[derive(Debug, Clone)]
enum Damage {
    Cut(usize, usize),
    Repeat(usize, usize),
    Insert(usize, &'static str),
    Number(usize, &'static str),
}

fn damage() -> impl Strategy<Value = Damage> {
    let n = ALLEGRO.len();
    prop_oneof![
        (0..n, 1usize..400).prop_map(|(a, l)| Damage::Cut(a, l)),
        (0..n, 1usize..400).prop_map(|(a, l)| Damage::Repeat(a, l)),
        (
            0..n,
            prop::sample::select(
                &[
                    "<",
                    ">",
                    "\"",
                    "<joint name=\"j\" type=\"revolute\">",
                    "</joint>",
                    "<limit/>",
                    "<!--",
                    "-->",
                    "<link name=\"x\"/>",
                    "<mimic joint=\"joint_0.0\"/>",
                    "<![CDATA[",
                    "&amp;",
                    "&bogus;",
                    "<x><y><z>",
                    "\u{0}",
                    "é",
                ][..]
            )
        )
            .prop_map(|(a, s)| Damage::Insert(a, s)),
        (
            0usize..400,
            prop::sample::select(&["nan", "inf", "-1e309", "1e309", "-0", "", "1 2 3 4"][..])
        )
            .prop_map(|(k, s)| Damage::Number(k, s)),
    ]
}

fn apply(text: &str, d: &[Damage]) -> String {
    let mut s = text.as_bytes().to_vec();
    for d in d {
        let n = s.len();
        match *d {
            Damage::Cut(a, l) if a < n => {
                s.drain(a..(a + l).min(n));
            }
            Damage::Repeat(a, l) if a < n => {
                let part = s[a..(a + l).min(n)].to_vec();
                s.splice(a..a, part);
            }
            Damage::Insert(a, t) => {
                let a = a.min(n);
                s.splice(a..a, t.bytes());
            }
            Damage::Number(k, t) => {
                // The k-th number inside quotes.
                let txt = String::from_utf8_lossy(&s).into_owned();
                let mut count = 0;
                let mut at = None;
                let b = txt.as_bytes();
                for i in 1..b.len() {
                    if (b[i].is_ascii_digit() || b[i] == b'-') && b[i - 1] == b'"' {
                        if count == k {
                            let end = txt[i..].find('"').map(|e| i + e).unwrap_or(i);
                            at = Some((i, end));
                            break;
                        }
                        count += 1;
                    }
                }
                if let Some((i, e)) = at {
                    s.splice(i..e, t.bytes());
                }
            }
            _ => {}
        }
    }
    String::from_utf8_lossy(&s).into_owned()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn a_damaged_urdf_is_a_clear_error_or_a_valid_hand(d in proptest::collection::vec(damage(), 1..4)) {
        let text = apply(ALLEGRO, &d);
        let r = catch_unwind(AssertUnwindSafe(|| {
            synhand_hand_urdf::tree_from_urdf(
                &text,
                std::path::Path::new("damaged.urdf"),
                &Default::default(),
            )
        }));
        let Ok(r) = r else { panic!("panicked on damage {d:?}") };
        match r {
            Err(e) => prop_assert!(e.to_string().contains("damaged.urdf") || e.to_string().contains("hand"), "{e}"),
            Ok(t) => {
                // A valid hand: joints, ordered finite-or-unbounded limits, finite kinematics.
                prop_assert!(!t.joints().is_empty());
                let q: Vec<f64> = t
                    .actuators()
                    .iter()
                    .map(|a| {
                        prop_assert!(!(a.limits[0] > a.limits[1]), "limits {:?}", a.limits);
                        let m = 0.5 * (a.limits[0] + a.limits[1]);
                        Ok(if m.is_finite() { m } else { 0.0 })
                    })
                    .collect::<Result<_, TestCaseError>>()?;
                let mut p = vec![nalgebra::Point3::origin(); t.reference_points().len()];
                if t.reference_positions(&q, &mut p).is_ok() {
                    prop_assert!(p.iter().all(|x| x.coords.iter().all(|v| v.is_finite())), "{p:?}");
                }
            }
        }
    }
}

/// The random configs are not all refused at once: some build and step a pipeline, so the
/// property above tests pipelines and not only the parser.
#[test]
fn the_random_configs_reach_the_pipeline() {
    use proptest::strategy::ValueTree;
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let reg = synhand::registry();
    let (mut parsed, mut built) = (0, 0);
    for _ in 0..300 {
        let text = config().new_tree(&mut runner).unwrap().current();
        if let Ok(c) = Config::parse(&text, "random.toml") {
            parsed += 1;
            if Pipeline::from_config(&c, &reg).is_ok() {
                built += 1;
            }
        }
    }
    eprintln!("{parsed} parsed, {built} built of 300");
    assert!(
        parsed >= 30 && built >= 10,
        "{parsed} parsed, {built} built of 300"
    );
}
