//! The virtual-sphere mapping: S_r (HANDS.DVI Eq. 13) against an independent evaluation written
//! here from the model numbers (homogeneous DH matrices, SynGrasp's Jacobian formula, a
//! brute-force sphere, nalgebra's SVD pseudo-inverse), and the fidelity figures the issue asks for.

use nalgebra::{DMatrix, DVector, Matrix4, Vector3};
use std::path::Path;
use synhand_core::{Config, Pipeline, Section, SectionKind};
use synhand_virtual_sphere::fidelity::{fidelity, FidelityOptions};
use synhand_virtual_sphere::{SphereMap, VirtualSphereParams};

fn repo(p: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

/// Fingertips (m) and fingertip Jacobian of a SynGrasp DH model, computed with 4×4 matrices.
fn dh_hand(file: &str, q: &[f64]) -> (Vec<Vector3<f64>>, DMatrix<f64>) {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(repo(file)).unwrap()).unwrap();
    let fingers = v["fingers"].as_array().unwrap();
    let n: usize = fingers
        .iter()
        .map(|f| f["dh"].as_array().unwrap().len())
        .sum();
    let mut tips = vec![];
    let mut jac = DMatrix::zeros(3 * fingers.len(), n);
    let mut col = 0;
    for (fi, f) in fingers.iter().enumerate() {
        let b = f["base"].as_array().unwrap();
        let mut t = Matrix4::from_fn(|r, c| b[r][c].as_f64().unwrap());
        t.fixed_view_mut::<3, 1>(0, 3).scale_mut(1e-3);
        let mut frames = vec![];
        for row in f["dh"].as_array().unwrap() {
            frames.push(t);
            let (al, a, d) = (
                row["alpha"].as_f64().unwrap(),
                row["a"].as_f64().unwrap() * 1e-3,
                row["d"].as_f64().unwrap() * 1e-3,
            );
            let th = q[col + frames.len() - 1];
            let (ct, st, ca, sa) = (th.cos(), th.sin(), al.cos(), al.sin());
            // Rz(θ)·Tz(d)·Tx(a)·Rx(α)
            let m = Matrix4::new(
                ct,
                -st * ca,
                st * sa,
                a * ct,
                st,
                ct * ca,
                -ct * sa,
                a * st,
                0.0,
                sa,
                ca,
                d,
                0.0,
                0.0,
                0.0,
                1.0,
            );
            t *= m;
        }
        let tip = Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)]);
        for (k, fr) in frames.iter().enumerate() {
            let z = Vector3::new(fr[(0, 2)], fr[(1, 2)], fr[(2, 2)]);
            let o = Vector3::new(fr[(0, 3)], fr[(1, 3)], fr[(2, 3)]);
            let c = z.cross(&(tip - o));
            for r in 0..3 {
                jac[(3 * fi + r, col + k)] = c[r];
            }
        }
        col += frames.len();
        tips.push(tip);
    }
    (tips, jac)
}

/// Minimum enclosing sphere by brute force over subsets of 2–4 points.
fn sphere(p: &[Vector3<f64>]) -> (Vector3<f64>, f64) {
    let n = p.len();
    let mut best = (Vector3::zeros(), f64::INFINITY);
    for mask in 1u32..(1 << n) {
        let s: Vec<Vector3<f64>> = (0..n)
            .filter(|i| mask & (1 << i) != 0)
            .map(|i| p[i])
            .collect();
        let cand = match s.len() {
            2 => Some((s[0] + s[1]) / 2.0),
            3 => {
                // centre in the plane of the three points: solve with the plane normal
                let (a, b) = (s[1] - s[0], s[2] - s[0]);
                let nrm = a.cross(&b);
                let m =
                    nalgebra::Matrix3::from_rows(&[a.transpose(), b.transpose(), nrm.transpose()]);
                m.try_inverse().map(|mi| {
                    s[0] + mi * Vector3::new(a.norm_squared() / 2.0, b.norm_squared() / 2.0, 0.0)
                })
            }
            4 => {
                let m = nalgebra::Matrix3::from_rows(&[
                    (s[1] - s[0]).transpose(),
                    (s[2] - s[0]).transpose(),
                    (s[3] - s[0]).transpose(),
                ]);
                let rhs = Vector3::new(
                    (s[1] - s[0]).norm_squared(),
                    (s[2] - s[0]).norm_squared(),
                    (s[3] - s[0]).norm_squared(),
                ) / 2.0;
                m.try_inverse().map(|mi| s[0] + mi * rhs)
            }
            _ => None,
        };
        if let Some(c) = cand {
            let r = (s[0] - c).norm();
            if p.iter().all(|x| (x - c).norm() <= r + 1e-12) && r < best.1 {
                best = (c, r);
            }
        }
    }
    best
}

fn a_matrix(p: &[Vector3<f64>], o: &Vector3<f64>) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(3 * p.len(), 7);
    for (i, pi) in p.iter().enumerate() {
        let d = pi - o;
        a.view_mut((3 * i, 0), (3, 3))
            .copy_from(&nalgebra::Matrix3::identity());
        a.view_mut((3 * i, 3), (3, 3))
            .copy_from(&(-d.cross_matrix()));
        a.view_mut((3 * i, 6), (3, 1)).copy_from(&d);
    }
    a
}

fn pinv(m: &DMatrix<f64>) -> DMatrix<f64> {
    let svd = m.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let tol = m.nrows().max(m.ncols()) as f64 * smax * f64::EPSILON;
    svd.pseudo_inverse(tol).unwrap()
}

fn santello() -> (DVector<f64>, DMatrix<f64>) {
    let read = |f: &str| -> Vec<Vec<f64>> {
        std::fs::read_to_string(repo(f))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').skip(2).map(|x| x.parse().unwrap()).collect())
            .collect()
    };
    let s = read("synergy-plugins/santello/data/santello_synergies.csv");
    let m = read("synergy-plugins/santello/data/santello_mean_posture.csv");
    (
        DVector::from_iterator(20, m.iter().map(|r| r[0])),
        DMatrix::from_fn(20, 15, |r, c| s[r][c]),
    )
}

#[test]
fn s_r_on_the_modular_hand_equals_an_independent_evaluation_of_eq_13() {
    let (qm, s_h) = santello();
    let q_r: Vec<f64> = [
        std::f64::consts::FRAC_PI_4,
        std::f64::consts::FRAC_PI_3,
        std::f64::consts::FRAC_PI_3,
    ]
    .repeat(3);
    // independent
    let (ph, jh) = dh_hand(
        "hand-plugins/syngrasp/models/paradigmatic_hand.json",
        qm.as_slice(),
    );
    let (pr, jr) = dh_hand("hand-plugins/syngrasp/models/modular_hand.json", &q_r);
    let (oh, rh) = sphere(&ph);
    let (or, rr) = sphere(&pr);
    let mut kc = DMatrix::identity(7, 7);
    for i in 0..3 {
        kc[(i, i)] = rr / rh;
    }
    let expected = pinv(&jr) * a_matrix(&pr, &or) * kc * pinv(&a_matrix(&ph, &oh)) * &jh * &s_h;
    // synhand
    let reg = synhand::registry();
    let para = reg
        .build_hand(&Section::named(SectionKind::Source, "paradigmatic"))
        .unwrap();
    let modular = reg
        .build_hand(&Section::named(SectionKind::Target, "modular"))
        .unwrap();
    let mut map = SphereMap::new(para, modular, VirtualSphereParams::default()).unwrap();
    let s_h_faer = faer::Mat::from_fn(20, 15, |r, c| s_h[(r, c)]);
    let (s_r, st) = map
        .synergy_matrix(qm.as_slice(), s_h_faer.as_ref(), &q_r)
        .unwrap();
    assert!(
        (st.k_sc - rr / rh).abs() < 1e-12,
        "{} vs {}",
        st.k_sc,
        rr / rh
    );
    assert!((st.human.radius - rh).abs() < 1e-12 && (st.robot.radius - rr).abs() < 1e-12);
    let mut worst: f64 = 0.0;
    for r in 0..9 {
        for c in 0..15 {
            worst = worst.max((s_r[(r, c)] - expected[(r, c)]).abs());
        }
    }
    assert!(worst < 1e-9, "max |S_r - independent| = {worst}");
    assert!(expected.norm() > 1e-3, "a non-trivial S_r");
    // J_r has rank 6 of 9 (each finger is planar: its out-of-plane row is zero but for rounding
    // and parallel to an in-plane row), which the solver's fast path now recognises
    assert_eq!(map.svd_solves(), (0, 0), "no pseudo-inverse needed the SVD");
}

fn report(config: &str) -> synhand_virtual_sphere::fidelity::FidelityReport {
    let c = Config::load(repo(config)).unwrap();
    let mut p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
    fidelity(
        &mut p,
        FidelityOptions {
            synergies: 3,
            duration_s: 0.2,
            amplitude: 0.5,
        },
    )
    .unwrap()
}

#[test]
fn dlr_hit2_follows_each_of_the_first_three_synergies_within_one_degree() {
    let r = report("apps/synhand/configs/mapping/dlr-hit2-virtual-sphere.toml");
    for t in &r.trajectories[..3] {
        assert!(
            t.linear_velocity_angle_deg < 1.0,
            "{}: {}",
            t.trajectory,
            t.linear_velocity_angle_deg
        );
    }
    let m = report("apps/synhand/configs/mapping/modular-virtual-sphere.toml");
    let dlr: f64 = r
        .trajectories
        .iter()
        .map(|t| t.linear_velocity_angle_deg)
        .sum();
    let modha: f64 = m
        .trajectories
        .iter()
        .map(|t| t.linear_velocity_angle_deg)
        .sum();
    assert!(
        modha.is_finite() && modha > dlr,
        "ModHa's error ({modha}) must exceed DLR/HIT II's ({dlr})"
    );
}

#[test]
fn the_report_runs_from_config_on_shipped_urdf_hands() {
    for h in ["allegro", "leap", "shadow", "dclaw"] {
        let r = report(&format!(
            "apps/synhand/configs/mapping/{h}-virtual-sphere.toml"
        ));
        assert_eq!(r.trajectories.len(), 4, "{h}");
        assert!(
            r.trajectories
                .iter()
                .all(|t| t.residual_relative.is_finite()),
            "{h}"
        );
    }
}

#[test]
fn virtual_sphere_steps_stay_within_limits() {
    let c = Config::load(repo(
        "apps/synhand/configs/mapping/allegro-virtual-sphere.toml",
    ))
    .unwrap();
    let mut p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
    let acts = p.target_hand().actuators().to_vec();
    let mut cmd = vec![0.0; acts.len()];
    for i in 0..600 {
        let mut z = vec![0.0; 15];
        z[0] = 3.0 * (i as f64 * 0.01).sin();
        z[1] = 2.0 * (i as f64 * 0.013).cos() - 2.0;
        p.step(&z, &mut cmd).unwrap();
        for (v, a) in cmd.iter().zip(&acts) {
            assert!(v.is_finite() && *v >= a.limits[0] && *v <= a.limits[1]);
        }
    }
}

#[test]
fn saturated_joints_stop_at_their_limit_and_the_others_take_over() {
    let reg = synhand::registry();
    let para = reg
        .build_hand(&Section::named(SectionKind::Source, "paradigmatic"))
        .unwrap();
    let dlr = reg
        .build_hand(&Section::named(SectionKind::Target, "dlr-hit2"))
        .unwrap();
    let mut map =
        SphereMap::new(para.clone(), dlr.clone(), VirtualSphereParams::default()).unwrap();
    let (qm, s_h) = santello();
    let qdot_h: Vec<f64> = (0..20).map(|r| 50.0 * s_h[(r, 0)]).collect();
    let mid: Vec<f64> = dlr
        .actuators()
        .iter()
        .map(|a| 0.5 * (a.limits[0] + a.limits[1]))
        .collect();
    let dt = 1e-3;
    // unconstrained velocity, then put the fastest joint right at the limit it moves toward
    let mut free = vec![0.0; 20];
    map.velocity(qm.as_slice(), &qdot_h, &mid, None, &mut free)
        .unwrap();
    // the fastest flexion joint: its finger's other flexion joints can make up for it
    // (an abduction joint is alone in its direction, so nothing could)
    let (jmax, _) = free
        .iter()
        .enumerate()
        .filter(|(c, _)| dlr.actuators()[*c].name.contains("flex"))
        .max_by(|a, b| a.1.abs().partial_cmp(&b.1.abs()).unwrap())
        .unwrap();
    let lim = dlr.actuators()[jmax].limits;
    let mut q_r = mid.clone();
    q_r[jmax] = if free[jmax] > 0.0 {
        lim[1] - 1e-6
    } else {
        lim[0] + 1e-6
    };
    let mut sat = vec![0.0; 20];
    map.velocity(qm.as_slice(), &qdot_h, &q_r, Some(dt), &mut sat)
        .unwrap();
    let next = q_r[jmax] + sat[jmax] * dt;
    assert!(
        (next - if free[jmax] > 0.0 { lim[1] } else { lim[0] }).abs() < 1e-12,
        "the saturated joint lands on its limit"
    );
    for (c, a) in dlr.actuators().iter().enumerate() {
        let n = q_r[c] + sat[c] * dt;
        assert!(
            n >= a.limits[0] - 1e-12 && n <= a.limits[1] + 1e-12,
            "{}",
            a.name
        );
    }
    // re-solving must track the asked robot point velocity better than clamping the free solution
    let mut clamped = vec![0.0; 20];
    map.velocity(qm.as_slice(), &qdot_h, &q_r, None, &mut clamped)
        .unwrap();
    for (c, a) in dlr.actuators().iter().enumerate() {
        clamped[c] = ((q_r[c] + clamped[c] * dt).clamp(a.limits[0], a.limits[1]) - q_r[c]) / dt;
    }
    let asked = {
        let mut v = vec![0.0; 20];
        map.velocity(qm.as_slice(), &qdot_h, &q_r, None, &mut v)
            .unwrap();
        v
    };
    let j = {
        let mut j = faer::Mat::zeros(15, 20);
        dlr.reference_jacobian(&q_r, j.as_mut()).unwrap();
        j
    };
    let tip_err = |qd: &[f64]| -> f64 {
        (0..15)
            .map(|r| {
                (0..20)
                    .map(|c| j[(r, c)] * (qd[c] - asked[c]))
                    .sum::<f64>()
                    .powi(2)
            })
            .sum::<f64>()
            .sqrt()
    };
    assert!(
        tip_err(&sat) < tip_err(&clamped),
        "re-solve {} vs clamp {}",
        tip_err(&sat),
        tip_err(&clamped)
    );
}

/// The Xu hand, with its approximate geometry, drives the virtual-sphere mapping onto Allegro
/// from the shipped config: along its first synergy the robot's fingertips move (the sphere is
/// carried over), every command finite and within Allegro's limits.
#[test]
fn the_xu_hand_drives_the_virtual_sphere_onto_allegro_from_a_shipped_config() {
    let c = Config::load(repo("apps/synhand/configs/xu-allegro-virtual-sphere.toml")).unwrap();
    let mut p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
    assert_eq!(p.source_hand().reference_points().len(), 5);
    let mut cmd = vec![0.0; p.command_layout().len()];
    let acts = p.target_hand().actuators().to_vec();
    p.step(&[0.0, 0.0], &mut cmd).unwrap();
    let first = cmd.clone();
    for k in 1..=500 {
        let z1 = 0.8 * k as f64 / 500.0;
        p.step(&[z1, 0.0], &mut cmd).unwrap();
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

/// The DLR/HIT II as built (each distal joint coupled 1:1 to its middle joint: 15 actuators)
/// still follows the first three synergies within one degree: its fingertip Jacobian is
/// 15 × 15 and of full rank, so the "practically zero" error of the 20-joint model is not an
/// artefact of the independent distal joints. The coupled joints move together in every command.
#[test]
fn the_coupled_dlr_hit2_follows_the_synergies_as_closely_as_the_20_joint_model() {
    let r = report("apps/synhand/configs/mapping/dlr-hit2-coupled-virtual-sphere.toml");
    let free = report("apps/synhand/configs/mapping/dlr-hit2-virtual-sphere.toml");
    for (t, f) in r.trajectories.iter().zip(&free.trajectories) {
        assert!(
            t.linear_velocity_angle_deg < 1.0,
            "{}: {}",
            t.trajectory,
            t.linear_velocity_angle_deg
        );
        assert!(
            (t.linear_velocity_angle_deg - f.linear_velocity_angle_deg).abs() < 0.05,
            "{}: {} vs {}",
            t.trajectory,
            t.linear_velocity_angle_deg,
            f.linear_velocity_angle_deg
        );
    }
    let c = Config::load(repo(
        "apps/synhand/configs/mapping/dlr-hit2-coupled-virtual-sphere.toml",
    ))
    .unwrap();
    let p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
    let h = p.target_hand();
    assert_eq!(h.n_actuators(), 15);
    let mut q = vec![0.0; h.joints().len()];
    let qa: Vec<f64> = (0..15).map(|i| 0.05 * i as f64).collect();
    h.joint_positions(&qa, &mut q).unwrap();
    for f in ["thumb", "index", "middle", "ring", "little"] {
        let j3 = h.joint_index(&format!("{f}_J3_flex")).unwrap();
        let j4 = h.joint_index(&format!("{f}_J4_flex")).unwrap();
        assert_eq!(q[j3], q[j4], "{f}");
    }
}
