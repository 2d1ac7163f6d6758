//! The grasp net (issue 6; Ficuciello et al. 2013): the generated grasps have the paper's sizes
//! and the two tasks' contacts; a seeded retrain keeps the held-out error (Eq. 3) under a stated
//! bound; the precision flag changes the net's grasp; the source runs in a config-built pipeline
//! without allocating and refuses inputs outside its training range; the reach to grasp goes
//! c̄ → ĉ₀ → ĉᵢ in 3 + 3 s.

use std::path::PathBuf;
use std::sync::OnceLock;
use synhand_core::{Config, HandKinematics, Pipeline, Section, SectionKind, StepError};
use synhand_grasp_net::generator::{precision_fingers, GeneratedGrasp};
use synhand_grasp_net::model::{self, Fit, GraspNetModel};
use synhand_grasp_net::objects::{self, GraspType, ObjectShape};
use synhand_grasp_net::train::{Stop, TrainSettings};

#[global_allocator]
static GLOBAL: synhand_tests::CountingAlloc = synhand_tests::CountingAlloc;
use synhand_tests::thread_allocations as allocations;

fn configs() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../apps/synhand/configs")
}

fn dexmart() -> std::sync::Arc<dyn HandKinematics> {
    synhand::registry()
        .build_hand(&Section::named(SectionKind::Source, "dexmart"))
        .unwrap()
}

/// The seed-1 fit, done once for every test that needs it.
fn fit() -> &'static Fit {
    static F: OnceLock<Fit> = OnceLock::new();
    F.get_or_init(|| {
        model::fit(
            dexmart().as_ref(),
            &TrainSettings {
                seed: 1,
                ..Default::default()
            },
        )
        .unwrap()
    })
}

fn by_label<'a>(grasps: &'a [GeneratedGrasp], label: &str) -> &'a GeneratedGrasp {
    grasps.iter().find(|g| g.spec.label() == label).unwrap()
}

#[test]
fn generated_grasps_have_the_papers_objects_and_each_tasks_contacts() {
    let f = fit();
    assert_eq!(f.synergy_grasps.len(), 36);
    assert_eq!(f.training_grasps.len(), 48);
    assert_eq!(f.held_out.len(), 8);
    let all = f
        .synergy_grasps
        .iter()
        .chain(&f.training_grasps)
        .chain(&f.held_out);
    for g in all {
        let touching: Vec<_> = g.digits.iter().filter(|d| d.touched).collect();
        assert!(touching.len() >= 2, "{}: {:?}", g.spec.label(), g.digits);
        match g.spec.grasp {
            GraspType::Precision => {
                assert!(
                    touching.iter().all(|d| d.fingertip_only),
                    "{}: a precision grasp touches with fingertips only: {:?}",
                    g.spec.label(),
                    g.digits
                );
                if g.spec.shape == ObjectShape::Sphere {
                    // the thumb and the fingers taking part, no more
                    assert!(touching.len() <= 1 + precision_fingers(g.spec.diameter));
                }
            }
            GraspType::Power => assert!(
                touching.iter().any(|d| d.pieces.len() > 1),
                "{}: a power grasp wraps some finger round the object: {:?}",
                g.spec.label(),
                g.digits
            ),
        }
    }
    // Fewer fingers for small spheres in precision: 2 digits at 2 cm, 5 at 9.3 cm.
    let t = &f.training_grasps;
    assert_eq!(by_label(t, "sphere-2.00cm-precision").digits_touching(), 2);
    assert_eq!(by_label(t, "sphere-9.30cm-precision").digits_touching(), 5);
    // The task changes the grasp: power and precision on one object differ by degrees per joint.
    for p in t.iter().filter(|g| g.spec.grasp == GraspType::Power) {
        let q = t
            .iter()
            .find(|g| {
                g.spec.grasp == GraspType::Precision
                    && g.spec.shape == p.spec.shape
                    && g.spec.diameter == p.spec.diameter
            })
            .unwrap();
        let e = p
            .posture
            .iter()
            .zip(&q.posture)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
            / 15.0;
        assert!(
            e.to_degrees() > 3.0,
            "{}: {:.2} deg",
            p.spec.label(),
            e.to_degrees()
        );
    }
}

/// The reproducibility bound: with seed 1, the held-out e (Eq. 3) averages under 2.0° and no
/// object exceeds 5.0° (measured: 1.40° and 3.52°; over seeds 1–20 the mean is 1.29–1.80° and
/// the largest object 2.90–4.10°; the paper reports 1.26–2.90°).
#[test]
fn retraining_with_a_fixed_seed_keeps_the_held_out_error_under_the_bound() {
    let f = fit();
    let m = &f.model;
    let t = &m.training;
    assert_eq!(
        (
            t.split.train.len(),
            t.split.validation.len(),
            t.split.test.len()
        ),
        (34, 7, 7)
    );
    assert_eq!(t.stop, Stop::ValidationStop, "{t:?}");
    assert!(
        t.best_epoch + 6 == t.epochs,
        "early stopping keeps the best validation epoch: {t:?}"
    );
    let e = &f.evaluation;
    assert!(e.mean_e_deg < 2.0, "mean e {:.2} deg", e.mean_e_deg);
    for o in &e.objects {
        assert!(o.e_deg < 5.0, "{}: e {:.2} deg", o.label, o.e_deg);
        // Eq. 3's error splits into the subspace's part and the net's part (triangle inequality)
        assert!(o.e_deg <= o.projection_deg + o.net_deg + 1e-9);
    }
    // The variance the three synergies keep (the paper: 80 %).
    assert!(m.variance_ratio[2] > 0.8, "{:?}", &m.variance_ratio[..3]);
    // The same seed trains the same net; another seed another one.
    let h = dexmart();
    let again = model::fit_model(
        h.as_ref(),
        &f.synergy_grasps,
        &f.training_grasps,
        &t.settings,
    )
    .unwrap();
    assert_eq!(again.net, m.net);
    let other = TrainSettings {
        seed: 2,
        ..t.settings
    };
    let other =
        model::fit_model(h.as_ref(), &f.synergy_grasps, &f.training_grasps, &other).unwrap();
    assert_ne!(other.net, m.net);
    // The shipped model is this training (up to floating-point summation order).
    let text = std::fs::read_to_string(configs().join("models/grasp-net-seed1.json")).unwrap();
    let shipped: GraspNetModel = serde_json::from_str(&text).unwrap();
    for g in &f.held_out {
        let (a, b) = (shipped.predict(&g.spec), m.predict(&g.spec));
        for k in 0..3 {
            assert!(
                (a[k] - b[k]).abs() < 1e-6,
                "{}: {a:?} vs {b:?}",
                g.spec.label()
            );
        }
    }
}

#[test]
fn the_precision_flag_changes_the_nets_grasp() {
    let f = fit();
    let e = &f.evaluation;
    let o = |l: &str| e.objects.iter().find(|o| o.label == l).unwrap();
    for x in &e.objects {
        match x.spec.grasp {
            // The net's precision grasps, executed on the objects, touch with fingertips only...
            GraspType::Precision => {
                assert!(x.net_fingertips_only, "{}: {:?}", x.label, x.net_contacts)
            }
            // ...its power grasps wrap.
            GraspType::Power => assert!(
                x.net_contacts.iter().any(|p| p.len() > 1),
                "{}: {:?}",
                x.label,
                x.net_contacts
            ),
        }
    }
    // ...and a small sphere gets fewer fingers than a large one.
    assert!(
        o("sphere-3.66cm-precision").net_digits_touching
            < o("sphere-6.98cm-precision").net_digits_touching
    );
    // The flag alone moves the posture: same object, other task.
    let m = &f.model;
    for g in f
        .held_out
        .iter()
        .filter(|g| g.spec.grasp == GraspType::Power)
    {
        let fe = g.spec.features();
        let power = m.posture(&m.net.predict(&fe));
        let precision = m.posture(&m.net.predict(&[fe[0], fe[1], 1.0]));
        let d = power
            .iter()
            .zip(&precision)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
            / 15.0;
        assert!(
            d.to_degrees() > 3.0,
            "{}: {:.2} deg",
            g.spec.label(),
            d.to_degrees()
        );
    }
}

#[test]
fn the_reach_to_grasp_goes_from_the_mean_to_the_open_hand_to_the_grasp() {
    let m = &fit().model;
    let spec = objects::held_out_set()[1];
    let a = m.predict(&spec);
    let a0 = m.open_alpha;
    assert_eq!(m.reach_alpha(&a, 0.0), [0.0; 3]);
    let close = |x: [f64; 3], y: [f64; 3]| (0..3).all(|k| (x[k] - y[k]).abs() < 1e-12);
    assert!(close(
        m.reach_alpha(&a, 1.5),
        std::array::from_fn(|k| 0.5 * a0[k])
    ));
    assert!(close(m.reach_alpha(&a, 3.0), a0));
    assert!(close(
        m.reach_alpha(&a, 4.5),
        std::array::from_fn(|k| 0.5 * (a0[k] + a[k]))
    ));
    assert!(close(m.reach_alpha(&a, 6.0), a));
    assert!(close(m.reach_alpha(&a, 9.0), a));
    // The open hand ĉ₀ has its flexion near zero: the projection of c₀ = 0.
    let open = m.posture(&a0);
    let fingers_flex: f64 = open[3..].iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(
        fingers_flex
            < m.posture(&[0.0; 3])[3..]
                .iter()
                .fold(0.0, |a: f64, v| a.max(v.abs()))
    );
}

#[test]
fn the_shipped_config_runs_the_net_in_a_pipeline_without_allocating() {
    let cfg = Config::load(configs().join("grasp-net.toml")).unwrap();
    let mut p = Pipeline::from_config(&cfg, &synhand::registry()).unwrap();
    assert_eq!(
        p.source().input_names(),
        ["diameter_m", "height_m", "precision"]
    );
    let mut cmd = vec![0.0; p.command_layout().len()];
    let limits: Vec<[f64; 2]> = p.command_layout().iter().map(|a| a.limits).collect();
    p.step(&[0.05, 0.05, 1.0], &mut cmd).unwrap();
    let before = allocations();
    for k in 0..100 {
        let d = 0.03 + 0.0005 * k as f64;
        p.step(&[d, 0.2, (k % 2) as f64], &mut cmd).unwrap();
        for (v, l) in cmd.iter().zip(&limits) {
            assert!(v.is_finite() && *v >= l[0] && *v <= l[1]);
        }
    }
    assert_eq!(allocations() - before, 0, "a step allocates");
    // Outside the training objects, or not a number: refused, naming the input.
    let e = p.step(&[0.15, 0.15, 0.0], &mut cmd).unwrap_err();
    assert!(matches!(e, StepError::Synergy(_)), "{e}");
    assert!(e.to_string().contains("diameter_m"), "{e}");
    assert!(p
        .step(&[0.05, f64::NAN, 0.0], &mut cmd)
        .unwrap_err()
        .to_string()
        .contains("height_m"));
    assert!(p.step(&[0.05, 0.05, 2.0], &mut cmd).is_err());
}

#[test]
fn a_model_on_the_wrong_hand_or_a_broken_file_is_refused_by_name() {
    let dir = std::env::temp_dir().join(format!("synhand-grasp-net-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = configs().join("models/grasp-net-seed1.json");
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let wrong = write(
        "wrong-hand.toml",
        format!(
            "[source]\nhand = \"allegro\"\n[synergy]\nmethod = \"grasp-net\"\nmodel = {:?}\n",
            model.display().to_string()
        ),
    );
    let e = Pipeline::from_config(&Config::load(&wrong).unwrap(), &synhand::registry())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("dexmart") && e.contains("allegro"), "{e}");
    let broken = write("broken.json", "{\"method\": \"grasp-net\"}".into());
    let cfg = write(
        "broken.toml",
        format!(
            "[source]\nhand = \"dexmart\"\n[synergy]\nmethod = \"grasp-net\"\nmodel = {:?}\n",
            broken.display().to_string()
        ),
    );
    let e = Pipeline::from_config(&Config::load(&cfg).unwrap(), &synhand::registry())
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("broken.json") && e.contains("not a grasp-net model"),
        "{e}"
    );
    let both = write(
        "both.toml",
        format!("[source]\nhand = \"dexmart\"\n[synergy]\nmethod = \"grasp-net\"\nmodel = {:?}\ntrain = {{ seed = 1 }}\n", model.display().to_string()),
    );
    let e = Pipeline::from_config(&Config::load(&both).unwrap(), &synhand::registry())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("exactly one"), "{e}");
}
