//! The pipeline's contract: bad input is an error and never a command, every command is inside the
//! target's limits, and one step allocates nothing.

use synhand_core::{Config, Pipeline, StepError};

#[global_allocator]
static GLOBAL: synhand_tests::CountingAlloc = synhand_tests::CountingAlloc;
use synhand_tests::thread_allocations as allocations;

fn pipeline(cfg: &str, name: &str) -> Pipeline {
    let c = Config::parse(cfg, name).unwrap();
    Pipeline::from_config(&c, &synhand::registry()).unwrap()
}

fn demo() -> Pipeline {
    pipeline(synhand::demo::DEMO_CONFIG, "demo.toml")
}

#[test]
fn one_step_allocates_nothing() {
    for (mut p, label) in [
        (demo(), "xu pca -> allegro"),
        (
            pipeline(synhand::bench::SANTELLO_ALLEGRO, "santello-allegro.toml"),
            "santello -> allegro",
        ),
    ] {
        let mut cmd = vec![0.0; p.target_hand().n_actuators()];
        let mut z = vec![0.0; p.source().input_dim()];
        p.step(&z, &mut cmd).unwrap();
        let before = allocations();
        for i in 0..1000 {
            z[0] = 0.2 * (i as f64 * 0.01).sin();
            p.step(&z, &mut cmd).unwrap();
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{label}: {} allocations in 1000 steps",
            after - before
        );
    }
}

/// The virtual-sphere step on every shipped hand (issue 23: allocation-free on each), over a
/// slow oscillation of the first synergy so the spheres move and limits engage.
#[test]
fn a_virtual_sphere_step_allocates_nothing_on_any_shipped_hand() {
    for (hand, file, text) in synhand::bench::VS_EVERY_HAND {
        let mut p = pipeline(text, &format!("apps/synhand/configs/mapping/{file}"));
        let mut cmd = vec![0.0; p.target_hand().n_actuators()];
        let mut z = vec![0.0; p.source().input_dim()];
        p.step(&z, &mut cmd).unwrap();
        let before = allocations();
        for i in 0..500 {
            z[0] = 0.1 * (i as f64 * 0.02).sin();
            p.step(&z, &mut cmd).unwrap();
        }
        let n = allocations() - before;
        assert_eq!(n, 0, "{hand}: {n} allocations in 500 virtual-sphere steps");
    }
}

#[test]
fn nan_and_wrong_length_are_errors_and_leave_the_command_alone() {
    let mut p = demo();
    let mut cmd = vec![7.0; p.target_hand().n_actuators()];
    assert!(matches!(
        p.step(&[f64::NAN, 0.0], &mut cmd),
        Err(StepError::InputNotFinite { index: 0, .. })
    ));
    assert!(matches!(
        p.step(&[0.0, f64::INFINITY], &mut cmd),
        Err(StepError::InputNotFinite { index: 1, .. })
    ));
    assert!(matches!(
        p.step(&[0.0], &mut cmd),
        Err(StepError::InputLength {
            got: 1,
            expected: 2
        })
    ));
    assert!(matches!(
        p.step(&[0.0, 0.0, 0.0], &mut cmd),
        Err(StepError::InputLength { .. })
    ));
    let mut short = vec![0.0; 3];
    assert!(matches!(
        p.step(&[0.0, 0.0], &mut short),
        Err(StepError::CommandLength { .. })
    ));
    assert!(
        cmd.iter().all(|&v| v == 7.0),
        "a failed step must not write a command"
    );
    let e = p.step(&[f64::NAN, 0.0], &mut cmd).unwrap_err().to_string();
    assert!(e.contains("z1"), "{e}");
}

#[test]
fn every_command_is_within_the_limits_even_for_huge_inputs() {
    let mut p = demo();
    let acts = p.target_hand().actuators().to_vec();
    let mut cmd = vec![0.0; acts.len()];
    let mut clamped_steps = 0;
    for i in 0..400 {
        let a = i as f64 * 0.05;
        let z = [1e3 * a.sin(), -1e3 * a.cos()];
        let r = p.step(&z, &mut cmd).unwrap();
        clamped_steps += (r.clamped > 0) as usize;
        for (v, l) in cmd.iter().zip(&acts) {
            assert!(
                v.is_finite() && *v >= l.limits[0] && *v <= l.limits[1],
                "{}: {v} outside {:?}",
                l.name,
                l.limits
            );
        }
    }
    assert!(clamped_steps > 0, "inputs this large must hit the limits");
}

#[test]
fn unmapped_target_actuators_start_inside_their_limits() {
    // Allegro's joint_12.0 range is [0.263, 1.396]: the rest posture must be clamped into it, and
    // the little finger of the Xu hand has no Allegro joint.
    let mut p = demo();
    let mut cmd = vec![0.0; 16];
    p.step(&[0.0, 0.0], &mut cmd).unwrap();
    let i12 = p
        .target_hand()
        .actuators()
        .iter()
        .position(|a| a.name == "joint_12.0")
        .unwrap();
    assert!(cmd[i12] >= 0.263);
}

#[test]
fn the_limit_constrained_encode_allocates_nothing_after_its_first_call() {
    // Xu Eq. 19 on the demo's PCA (k = 2, 13 actuators): postures at or beyond the upper limits
    // (constraints active at the answer) and one inside them.
    let p = demo();
    let limits: Vec<[f64; 2]> = p
        .source_hand()
        .actuators()
        .iter()
        .map(|a| a.limits)
        .collect();
    let mut z = vec![0.0; p.source().synergy_dim()];
    let upper: Vec<f64> = limits.iter().map(|l| l[1]).collect();
    let beyond: Vec<f64> = limits.iter().map(|l| l[1] + 0.3).collect();
    let inside: Vec<f64> = limits.iter().map(|l| 0.5 * (l[0] + l[1])).collect();
    p.source()
        .encode_within_limits(&upper, &limits, &mut z)
        .unwrap();
    let before = allocations();
    for _ in 0..100 {
        for q in [&upper, &beyond, &inside] {
            p.source().encode_within_limits(q, &limits, &mut z).unwrap();
        }
    }
    assert_eq!(allocations() - before, 0);
    assert!(z.iter().all(|v| v.is_finite()));
}

#[test]
fn gplvm_decode_and_synergy_matrix_allocate_nothing() {
    let cfg = "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"gplvm\"\ndataset = \"xu2015\"\nsets = [1]\niterations = 50\n";
    let mut p = pipeline(cfg, "gplvm.toml");
    let mut cmd = vec![0.0; 13];
    let mut s = faer::Mat::zeros(13, 2);
    p.step(&[0.1, 0.1], &mut cmd).unwrap();
    let before = allocations();
    for i in 0..200 {
        let z = [0.1 + 0.001 * i as f64, -0.2];
        p.step(&z, &mut cmd).unwrap();
        p.source().synergy_matrix(&z, s.as_mut()).unwrap();
    }
    assert_eq!(allocations() - before, 0);
}

#[test]
fn a_joint_speed_bound_holds_every_command_back_and_never_allocates() {
    // The demo config (1 kHz) with a 2 rad/s bound: no command moves more than 2 mrad a step,
    // from the initial target at the first step, and a held-back joint catches up.
    let text =
        synhand::demo::DEMO_CONFIG.replace("[pipeline]", "[pipeline]\nmax_joint_speed = 2.0");
    assert!(
        text.contains("max_joint_speed"),
        "the demo config has a [pipeline] section"
    );
    let mut p = pipeline(&text, "demo.toml");
    let mut free = demo();
    let n = p.target_hand().n_actuators();
    let (mut cmd, mut prev, mut want) = (vec![0.0; n], p.initial_target().to_vec(), vec![0.0; n]);
    let step_max = 2.0 * p.dt();
    let mut limited = 0;
    let before = allocations();
    for i in 0..3000 {
        // a jump at step 0 and a fast swing after
        let z = [0.5 + 0.4 * (i as f64 * 0.05).sin(), 0.3];
        let r = p.step(&z, &mut cmd).unwrap();
        free.step(&z, &mut want).unwrap();
        limited += r.rate_limited;
        for k in 0..n {
            assert!(
                (cmd[k] - prev[k]).abs() <= step_max + 1e-12,
                "step {i}, actuator {k}"
            );
        }
        prev.copy_from_slice(&cmd);
    }
    assert_eq!(allocations() - before, 0);
    assert!(limited > 0, "the swing is faster than 2 rad/s somewhere");
    // Held still, the bounded pipeline reaches the free one's command.
    for _ in 0..3000 {
        p.step(&[0.5, 0.3], &mut cmd).unwrap();
        free.step(&[0.5, 0.3], &mut want).unwrap();
    }
    for k in 0..n {
        assert!(
            (cmd[k] - want[k]).abs() < 1e-9,
            "actuator {k}: {} vs {}",
            cmd[k],
            want[k]
        );
    }
    // A bound that is not a positive speed is refused when the config is read, naming the
    // field and its line.
    let bad =
        synhand::demo::DEMO_CONFIG.replace("[pipeline]", "[pipeline]\nmax_joint_speed = -1.0");
    let e = Config::parse(&bad, "demo.toml").unwrap_err().to_string();
    assert!(
        e.contains("demo.toml:")
            && e.contains("max_joint_speed")
            && e.contains("expected a number from"),
        "{e}"
    );
}
