//! The EMG-driven LTI source (issue 7) against systems whose truth is known: identification
//! recovers the order and the poles and fits held-out trials; the controller reaches σ_d; the
//! source streams raw EMG through a config-built pipeline without allocating, rejects bad samples
//! and keeps its state; saved models load from config.

use nalgebra::DVector;
use std::path::PathBuf;
use std::sync::OnceLock;
use synhand_core::{Config, Pipeline, StepError, SynergySource};
use synhand_emg_lti::control::{default_poles, Controller};
use synhand_emg_lti::identify::Identified;
use synhand_emg_lti::{lti, synthetic, synthetic_model, EmgLtiModel, EmgLtiSource, SyntheticTruth};

#[global_allocator]
static GLOBAL: synhand_tests::CountingAlloc = synhand_tests::CountingAlloc;
use synhand_tests::thread_allocations as allocations;

fn configs() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../apps/synhand/configs")
}

/// The shipped model (identified from seed 1) and the seed-1 recording it came from.
fn shipped() -> &'static (EmgLtiModel, synthetic::Recording) {
    static S: OnceLock<(EmgLtiModel, synthetic::Recording)> = OnceLock::new();
    S.get_or_init(|| {
        let text =
            std::fs::read_to_string(configs().join("models/emg-lti-synthetic-seed1.json")).unwrap();
        let m: EmgLtiModel = serde_json::from_str(&text).unwrap();
        (m, synthetic::recording(8, 30, 1))
    })
}

type Fit = (EmgLtiModel, Identified, SyntheticTruth);

/// The identification of seeded system `seed` (1..=3), done once for every test that needs it.
fn fit(seed: u64) -> &'static Fit {
    static FITS: [OnceLock<Fit>; 3] = [OnceLock::new(), OnceLock::new(), OnceLock::new()];
    FITS[(seed - 1) as usize].get_or_init(|| synthetic_model(seed, 8, 30).unwrap())
}

fn pipeline(config: &str) -> Pipeline {
    let c = Config::load(configs().join(config)).unwrap();
    Pipeline::from_config(&c, &synhand::registry()).unwrap()
}

#[test]
fn identification_recovers_known_order_8_systems() {
    let mut recovered = 0;
    for seed in 1..=3u64 {
        let (model, id, truth) = fit(seed);
        let d = lti::pole_distance(&id.model.poles(), &truth.system.poles());
        eprintln!(
            "seed {seed}: order {} (true 8); held-out correlation {:?}; largest pole distance {d:.2e}",
            id.order, id.correlation_test
        );
        // The paper's Fig. 4 measure, on trials identification never saw.
        assert_eq!(id.correlation_test.len(), 5);
        for (k, r) in id.correlation_test.iter().enumerate() {
            assert!(
                *r >= 0.95,
                "seed {seed}: output {k} held-out correlation {r}"
            );
        }
        if id.order == 8 {
            recovered += 1;
            // Discrete poles at 100 Hz lie near 0.95: a distance of 0.02 is about 2 rad/s.
            assert!(d < 0.02, "seed {seed}: poles {d:.3e} from the truth");
        }
        // The controller on the identified model: from rest to σ_d, zero steady-state error.
        let ctl = Controller::design(&model.model, &default_poles(id.order)).unwrap();
        let sd = DVector::from_vec(vec![0.4, -0.2, 0.15, 0.1, -0.05]);
        let y = ctl.simulate(&ctl.rest_state(&DVector::zeros(5)), &sd, 0.001, 8001);
        let err = (y.row(8000).transpose() - &sd).abs().max();
        assert!(err < 1e-6, "seed {seed}: steady-state error {err:.2e}");
        // Half-way it has not yet arrived: the response is a response, not a jump.
        let early = (y.row(100).transpose() - &sd).abs().max();
        assert!(
            early > 1e-2,
            "seed {seed}: at 0.1 s already within {early:.2e}"
        );
        // The DC-gain check against the true plant (METHOD-NOTES), reported.
        let dc = truth.dc_error(model, &ctl, &sd).unwrap();
        eprintln!(
            "seed {seed}: steady input on the true plant: {dc:.2e} rad from the promised posture"
        );
        assert!(dc.is_finite());
    }
    assert!(recovered >= 2, "the true order on {recovered} of 3 systems");
}

#[test]
fn the_shipped_model_is_the_one_its_command_makes() {
    // `synhand emg-lti identify --synthetic 1 -o ...` wrote the shipped file; identification is
    // deterministic, so the file and a fresh identification agree.
    let (shipped, _) = shipped();
    let (fresh, _, _) = fit(1);
    assert_eq!(fresh.model.order(), shipped.model.order());
    let d = (&fresh.model.a - &shipped.model.a).abs().max()
        + (&fresh.model.b - &shipped.model.b).abs().max()
        + (&fresh.model.c - &shipped.model.c).abs().max();
    assert!(
        d < 1e-6,
        "the shipped model differs from a fresh one by {d:.2e}"
    );
}

/// Linear interpolation of column `j` of a record at `fs` to time `t`.
fn at(data: &nalgebra::DMatrix<f64>, fs: f64, j: usize, t: f64) -> f64 {
    let x = t * fs;
    let i = (x.floor() as usize).min(data.nrows() - 2);
    let f = x - i as f64;
    data[(i, j)] * (1.0 - f) + data[(i + 1, j)] * f
}

#[test]
fn raw_emg_streams_through_the_config_to_glove_postures() {
    let (_, rec) = shipped();
    let mut p = pipeline("emg-lti-synthetic.toml");
    assert_eq!(p.source().input_dim(), 8);
    let mut cmd = vec![0.0; 22];
    let n = rec.emg.nrows();
    let mut out = nalgebra::DMatrix::<f64>::zeros(n, 22);
    for k in 0..n {
        let u: Vec<f64> = rec.emg.row(k).iter().copied().collect();
        p.step(&u, &mut cmd).unwrap();
        out.row_mut(k).copy_from_slice(&cmd);
    }
    // The last six trials (the identification's test trials): streamed postures against the
    // glove, sample by sample at the glove's 90 Hz. The stream lags by the causal filters' delay
    // (the anti-aliasing FIR's 12 ms and a model step), which identification removed offline.
    let t0 = 24.0 * synthetic::TRIAL_S;
    let t1 = 30.0 * synthetic::TRIAL_S - 0.1;
    let times: Vec<f64> = (0..)
        .map(|g| t0 + g as f64 / synthetic::GLOVE_HZ)
        .take_while(|t| *t < t1)
        .collect();
    let mut worst = 1.0f64;
    let mut worst_rms = 0.0f64;
    for j in 0..22 {
        let a: Vec<f64> = times
            .iter()
            .map(|&t| at(&out, synthetic::EMG_HZ, j, t))
            .collect();
        let b: Vec<f64> = times
            .iter()
            .map(|&t| at(&rec.glove, synthetic::GLOVE_HZ, j, t))
            .collect();
        let am = nalgebra::DVector::from_vec(a);
        let bm = nalgebra::DVector::from_vec(b);
        let r = lti::correlations(
            &nalgebra::DMatrix::from_column_slice(am.len(), 1, am.as_slice()),
            &nalgebra::DMatrix::from_column_slice(bm.len(), 1, bm.as_slice()),
        )[0];
        worst = worst.min(r);
        worst_rms = worst_rms.max(((&am - &bm).norm_squared() / am.len() as f64).sqrt());
    }
    eprintln!("streamed vs glove on the test trials: worst joint correlation {worst:.4}, worst RMS {worst_rms:.4} rad");
    assert!(worst > 0.95, "worst joint correlation {worst}");
    assert!(worst_rms < 0.05, "worst joint RMS {worst_rms} rad");
}

#[test]
fn bad_samples_are_refused_and_the_stream_keeps_its_state() {
    let (_, rec) = shipped();
    let mut good = pipeline("emg-lti-synthetic.toml");
    let mut hit = pipeline("emg-lti-synthetic.toml");
    let (mut c1, mut c2) = (vec![0.0; 22], vec![0.0; 22]);
    for k in 0..3000 {
        let u: Vec<f64> = rec.emg.row(k).iter().copied().collect();
        good.step(&u, &mut c1).unwrap();
        hit.step(&u, &mut c2).unwrap();
        if k % 500 == 250 {
            let held = c2.clone();
            let e = hit.step(&u[..7], &mut c2).unwrap_err();
            assert!(
                matches!(
                    e,
                    StepError::InputLength {
                        got: 7,
                        expected: 8
                    }
                ),
                "{e}"
            );
            let mut nan = u.clone();
            nan[5] = f64::NAN;
            let e = hit.step(&nan, &mut c2).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains("flexor_digitorum_superficialis") && msg.contains("NaN"),
                "{msg}"
            );
            assert_eq!(c2, held, "a refused sample leaves the command as it was");
        }
    }
    // The refused samples never reached the filters or the model: both streams agree exactly.
    assert_eq!(c1, c2);

    // The source itself, called directly, refuses too and keeps its state.
    let (m, _) = shipped();
    let mut s = EmgLtiSource::new(m.clone()).unwrap();
    let (mut z, mut q) = (vec![0.0; 5], vec![0.0; 22]);
    for k in 0..200 {
        let u: Vec<f64> = rec.emg.row(k).iter().copied().collect();
        s.decode(&u, &mut z, &mut q).unwrap();
    }
    let x = s.state().clone();
    assert!(s.decode(&[0.0; 9], &mut z, &mut q).is_err());
    assert_eq!(s.state(), &x);
}

#[test]
fn one_streaming_step_allocates_nothing() {
    let (_, rec) = shipped();
    for config in ["emg-lti-synthetic.toml", "emg-lti-shadow.toml"] {
        let mut p = pipeline(config);
        let mut cmd = vec![0.0; p.target_hand().n_actuators()];
        let rows: Vec<Vec<f64>> = (0..1000)
            .map(|k| rec.emg.row(k).iter().copied().collect())
            .collect();
        p.step(&rows[0], &mut cmd).unwrap();
        let before = allocations();
        for u in &rows[1..] {
            p.step(u, &mut cmd).unwrap();
        }
        let n = allocations() - before;
        assert_eq!(n, 0, "{config}: {n} allocations in 999 steps");
        for (a, v) in p.target_hand().actuators().iter().zip(&cmd) {
            assert!(v.is_finite() && *v >= a.limits[0] && *v <= a.limits[1]);
        }
    }
}

#[test]
fn configs_name_what_is_wrong() {
    let reg = synhand::registry();
    let dir = std::env::temp_dir().join(format!("synhand-emg-cfg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let build = |text: &str| {
        let f = dir.join("c.toml");
        std::fs::write(&f, text).unwrap();
        let c = Config::load(&f)?;
        Pipeline::from_config(&c, &reg).map(|_| ())
    };
    let e = build("[source]\nhand = \"cyberglove\"\n[synergy]\nmethod = \"emg-lti\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("model") && e.contains("synthetic"), "{e}");
    let e = build("[source]\nhand = \"cyberglove\"\n[synergy]\nmethod = \"emg-lti\"\nmodel = \"missing.json\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("missing.json") && e.contains("c.toml:5:"), "{e}");
    std::fs::write(dir.join("broken.json"), "{\"channels\": [1,").unwrap();
    let e = build("[source]\nhand = \"cyberglove\"\n[synergy]\nmethod = \"emg-lti\"\nmodel = \"broken.json\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("broken.json") && e.contains("not an emg-lti model"),
        "{e}"
    );
    let model = configs().join("models/emg-lti-synthetic-seed1.json");
    let e = build(&format!(
        "[source]\nhand = \"shadow\"\n[synergy]\nmethod = \"emg-lti\"\nmodel = \"{}\"\n",
        model.display()
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("cyberglove"), "{e}");
    // A model whose sizes disagree is refused with what disagrees.
    let (m, _) = shipped();
    let mut bad = m.clone();
    bad.channels.pop();
    std::fs::write(dir.join("bad.json"), serde_json::to_string(&bad).unwrap()).unwrap();
    let e = build(
        "[source]\nhand = \"cyberglove\"\n[synergy]\nmethod = \"emg-lti\"\nmodel = \"bad.json\"\n",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("channel count"), "{e}");
}

/// The controller as a pipeline stage (`emg-lti-track`, the shipped config): a desired synergy
/// posture encoded from a recorded posture is reached on the identified model (steady-state
/// error < 1e-6), the settled posture is that grasp's projection on the synergies, a step
/// allocates nothing, and the controller's steady input fed to the *true* plant lands within the
/// DC error the README documents for seed 1 (1.3e-4 rad).
#[test]
fn the_controller_stage_tracks_a_grasp_on_the_model_and_the_true_plant() {
    let mut p = pipeline("emg-lti-track.toml");
    let (model, rec) = shipped();
    // a grasp: the final posture of the first test trial (what `synhand emg-lti identify` takes
    // as σ_d, after the paper's §III), encoded
    let truth = SyntheticTruth {
        system: rec.truth.clone(),
        glove_basis: rec.glove_basis.clone(),
    };
    let per = rec.glove.nrows() / 30;
    let row = 24 * per + per - 1;
    let q_end: Vec<f64> = (0..rec.glove.ncols())
        .map(|j| rec.glove[(row, j)])
        .collect();
    let k = p.source().input_dim();
    let mut sigma_d = vec![0.0; k];
    p.source().encode(&q_end, &mut sigma_d).unwrap();
    let mut cmd = vec![0.0; p.target_hand().n_actuators()];
    p.step(&sigma_d, &mut cmd).unwrap();
    let first = p.source().tracking_error().unwrap();
    let n0 = allocations();
    for _ in 0..999 {
        p.step(&sigma_d, &mut cmd).unwrap();
    }
    assert_eq!(allocations() - n0, 0, "the controller stage allocated");
    let last = p.source().tracking_error().unwrap();
    assert!(
        first > 1e-2 && last < 1e-6,
        "tracking error {first} -> {last}"
    );
    let w = &model.kinematic_basis.0;
    let want = w * DVector::from_column_slice(&sigma_d) + &model.kinematic_basis.1;
    let got = DVector::from_column_slice(p.source_posture());
    assert!((got - want).abs().max() < 1e-5);
    // the same controller's steady input on the true plant
    let ctl = Controller::design(&model.model, &default_poles(model.model.order())).unwrap();
    let dc = truth
        .dc_error(model, &ctl, &DVector::from_column_slice(&sigma_d))
        .unwrap();
    let reach = (w * DVector::from_column_slice(&sigma_d)).abs().max();
    eprintln!("true-plant DC error for the encoded grasp: {dc:.2e} rad of a {reach:.3} rad move");
    // the README's table, seed 1: 1.3e-4 rad
    assert!(
        dc < 1.5e-4,
        "DC error on the true plant {dc} for a {reach} rad move"
    );
}
