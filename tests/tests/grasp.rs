//! Grasp analysis across crates (issue 16): G and J against an independent construction, the
//! quasi-static model's equations, the squeeze verdicts on the shipped scenes, the §4.1
//! experiment, bad input, and a program's commands that include the squeeze.

use faer::Mat;
use nalgebra::{Point3, Vector3};
use synhand_core::grasp::{ContactModel, GraspSettings, ObjectProperties};
use synhand_core::rng::Rng;
use synhand_core::{HandKinematics, KinematicTree};
use synhand_grasp::contacts::Contact;
use synhand_grasp::{linalg, matrices, QuasiStatic, Stiffness};

fn hands() -> Vec<KinematicTree> {
    vec![
        synhand_hand_urdf::shipped("allegro", &Default::default())
            .unwrap()
            .unwrap(),
        synhand_hand_syngrasp::shipped("paradigmatic", &Default::default())
            .unwrap()
            .unwrap(),
    ]
}

fn random_posture(h: &KinematicTree, rng: &mut Rng) -> Vec<f64> {
    h.actuators()
        .iter()
        .map(|a| {
            let (lo, hi) = (a.limits[0].max(-3.0), a.limits[1].min(3.0));
            rng.range(lo, hi)
        })
        .collect()
}

/// Random contacts on random links that a movable joint moves.
fn random_contacts(h: &KinematicTree, q: &[f64], rng: &mut Rng, n: usize) -> Vec<Contact> {
    let poses = h.link_poses(q).unwrap();
    let movable: Vec<usize> = h
        .links()
        .iter()
        .enumerate()
        .filter(|(_, l)| l.parent_joint.is_some())
        .map(|(i, _)| i)
        .collect();
    let models = [
        ContactModel::HardFinger,
        ContactModel::SoftFinger,
        ContactModel::Frictionless,
    ];
    (0..n)
        .map(|k| {
            let li = movable[(rng.next_u64() % movable.len() as u64) as usize];
            let off = Vector3::new(
                rng.range(-0.02, 0.02),
                rng.range(-0.02, 0.02),
                rng.range(-0.02, 0.02),
            );
            let nrm = Vector3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
            Contact {
                link: h.links()[li].name.clone(),
                finger: None,
                point: poses[li] * Point3::from(off),
                normal: nrm,
                model: models[k % 3],
                gap: 0.0,
            }
        })
        .collect()
}

/// The velocity Jacobian of a point fixed to link `li`, from the link poses and the tree's
/// joints alone: `Σ k_j z_j × (p − o_j)` over the revolute joints above the link.
fn independent_point_jacobian(
    h: &KinematicTree,
    q: &[f64],
    li: usize,
    p: &Point3<f64>,
) -> (Mat<f64>, Mat<f64>) {
    let poses = h.link_poses(q).unwrap();
    let na = h.n_actuators();
    let mut jv = Mat::zeros(3, na);
    let mut jw = Mat::zeros(3, na);
    let mut cur = li;
    while let Some(tj) = h.links()[cur].parent_joint {
        let j = &h.tree_joints()[tj];
        let parent = h.links().iter().position(|l| l.name == j.parent).unwrap();
        if let Some(info) = h.joints().iter().find(|i| i.name == j.name) {
            let frame = poses[parent] * j.origin;
            let z = frame.rotation * j.axis.normalize();
            let o = frame.translation.vector;
            let c = info.coupling;
            let v = z.cross(&(p.coords - o));
            for r in 0..3 {
                jv[(r, c.actuator)] += c.multiplier * v[r];
                jw[(r, c.actuator)] += c.multiplier * z[r];
            }
        }
        cur = parent;
    }
    (jv, jw)
}

#[test]
fn g_and_j_equal_an_independent_construction_on_two_hands() {
    let mut rng = Rng::new(16);
    for h in hands() {
        for _ in 0..5 {
            let q = random_posture(&h, &mut rng);
            let contacts = random_contacts(&h, &q, &mut rng, 6);
            let o = Point3::new(
                rng.range(-0.05, 0.05),
                rng.range(-0.05, 0.05),
                rng.range(0.0, 0.1),
            );
            let g = matrices::grasp_matrix(&contacts, &o);
            let j = matrices::hand_jacobian(&h, &q, &contacts).unwrap();
            let nl: usize = contacts.iter().map(|c| c.model.components()).sum();
            let mut g2 = Mat::<f64>::zeros(6, nl);
            let mut j2 = Mat::<f64>::zeros(nl, h.n_actuators());
            let mut col = 0;
            for c in &contacts {
                let li = h.links().iter().position(|l| l.name == c.link).unwrap();
                let (jv, jw) = independent_point_jacobian(&h, &q, li, &c.point);
                let d = c.point - o;
                let force = |g2: &mut Mat<f64>, at: usize, f: Vector3<f64>| {
                    let m = d.cross(&f);
                    for r in 0..3 {
                        g2[(r, at)] = f[r];
                        g2[(3 + r, at)] = m[r];
                    }
                };
                match c.model {
                    ContactModel::Frictionless => {
                        force(&mut g2, col, c.normal);
                        for a in 0..h.n_actuators() {
                            j2[(col, a)] = (0..3).map(|r| c.normal[r] * jv[(r, a)]).sum();
                        }
                        col += 1;
                    }
                    _ => {
                        for (k, e) in [Vector3::x(), Vector3::y(), Vector3::z()]
                            .into_iter()
                            .enumerate()
                        {
                            force(&mut g2, col + k, e);
                            for a in 0..h.n_actuators() {
                                j2[(col + k, a)] = jv[(k, a)];
                            }
                        }
                        col += 3;
                        if c.model == ContactModel::SoftFinger {
                            for r in 0..3 {
                                g2[(3 + r, col)] = c.normal[r];
                            }
                            for a in 0..h.n_actuators() {
                                j2[(col, a)] = (0..3).map(|r| c.normal[r] * jw[(r, a)]).sum();
                            }
                            col += 1;
                        }
                    }
                }
            }
            assert!(
                linalg::max_abs_diff(g.as_ref(), g2.as_ref()) < 1e-12,
                "G on {}",
                h.name()
            );
            assert!(
                linalg::max_abs_diff(j.as_ref(), j2.as_ref()) < 1e-12,
                "J on {}",
                h.name()
            );
        }
    }
}

/// A hard- and soft-finger grasp on Allegro at a random posture, with soft synergies.
fn allegro_model(rng: &mut Rng, soft_synergies: bool) -> (QuasiStatic, Vec<Contact>) {
    let h = &hands()[0];
    let q = random_posture(h, rng);
    let mut contacts = random_contacts(h, &q, rng, 6);
    for (k, c) in contacts.iter_mut().enumerate() {
        c.model = if k % 2 == 0 {
            ContactModel::HardFinger
        } else {
            ContactModel::SoftFinger
        };
    }
    let o = synhand_grasp::contacts::centroid(&contacts);
    let g = matrices::grasp_matrix(&contacts, &o);
    let j = matrices::hand_jacobian(h, &q, &contacts).unwrap();
    let na = h.n_actuators();
    let nz = 5;
    let s = Mat::from_fn(na, nz, |_, _| rng.range(-1.0, 1.0));
    let kc = synhand_grasp::quasistatic::contact_stiffness(&contacts, 800.0, 0.02);
    let qs = QuasiStatic::new(
        g.as_ref(),
        j.as_ref(),
        s.as_ref(),
        Stiffness {
            contact: kc,
            joint: (0..na).map(|_| rng.range(1.0, 5.0)).collect(),
            synergy: soft_synergies.then(|| vec![3.0; nz]),
        },
    )
    .unwrap();
    (qs, contacts)
}

#[test]
fn the_quasi_static_solution_satisfies_equilibrium_and_compatibility() {
    let mut rng = Rng::new(7);
    for soft in [false, true] {
        let (qs, _) = allegro_model(&mut rng, soft);
        let nl = qs.g.ncols();
        let nz = qs.s.ncols();
        let dz_r: Vec<f64> = (0..nz).map(|_| rng.range(-0.1, 0.1)).collect();
        let w: Vec<f64> = (0..6).map(|_| rng.range(-2.0, 2.0)).collect();
        let gap: Vec<f64> = (0..nl).map(|_| rng.range(0.0, 1e-3)).collect();
        let r = qs.solve(&dz_r, &w, &gap);
        let (g, j, s) = (qs.g.as_ref(), qs.j.as_ref(), qs.s.as_ref());
        // object: G Δλ + w = 0
        let gl = linalg::mul_vec(g, &r.dlambda);
        for k in 0..6 {
            assert!(
                (gl[k] + w[k]).abs() < 1e-9,
                "object equilibrium {k}: {}",
                gl[k] + w[k]
            );
        }
        // contacts: Δλ = K_c (J Δq − Gᵀ Δu − g)
        let jdq = linalg::mul_vec(j, &r.dq);
        let gtu = linalg::mul_vec(g.transpose(), &r.du);
        let rel: Vec<f64> = (0..nl).map(|i| jdq[i] - gtu[i] - gap[i]).collect();
        let kl = linalg::mul_vec(qs.stiffness.contact.as_ref(), &rel);
        for i in 0..nl {
            assert!((kl[i] - r.dlambda[i]).abs() < 1e-9, "compatibility {i}");
        }
        // joints: Jᵀ Δλ = K_q (S Δz − Δq)
        let sdz = linalg::mul_vec(s, &r.dz);
        for a in 0..qs.j.ncols() {
            let rhs = qs.stiffness.joint[a] * (sdz[a] - r.dq[a]);
            assert!((r.dtau[a] - rhs).abs() < 1e-9, "joint equilibrium {a}");
        }
        // synergies: Sᵀ Jᵀ Δλ = K_z (Δz_r − Δz), or Δz = Δz_r
        for k in 0..nz {
            match &qs.stiffness.synergy {
                Some(kz) => assert!((r.dsigma[k] - kz[k] * (dz_r[k] - r.dz[k])).abs() < 1e-9),
                None => assert_eq!(r.dz[k], dz_r[k]),
            }
        }
        // Δz_r alone changes internal forces only: G E = 0.
        let ge = &qs.g * &qs.e;
        assert!(linalg::max_abs_diff(ge.as_ref(), Mat::<f64>::zeros(6, nz).as_ref()) < 1e-9);
    }
}

#[test]
fn a_reference_change_in_the_internal_force_subspace_leaves_the_object_still() {
    // Joint references on all 16 Allegro actuators: more inputs than object motions, so some
    // reference changes only squeeze.
    let mut rng = Rng::new(3);
    let h = &hands()[0];
    let q = random_posture(h, &mut rng);
    // One hard-finger contact on each of the four fingertips, normals towards their centroid.
    let mut tips = vec![Point3::origin(); h.reference_points().len()];
    h.reference_positions(&q, &mut tips).unwrap();
    let mid = Point3::from(tips.iter().map(|p| p.coords).sum::<Vector3<f64>>() / tips.len() as f64);
    let contacts: Vec<Contact> = h
        .reference_points()
        .iter()
        .zip(&tips)
        .map(|(r, p)| Contact {
            link: r.link.clone(),
            finger: None,
            point: *p,
            normal: (mid - p).normalize(),
            model: ContactModel::HardFinger,
            gap: 0.0,
        })
        .collect();
    let o = synhand_grasp::contacts::centroid(&contacts);
    let g = matrices::grasp_matrix(&contacts, &o);
    let j = matrices::hand_jacobian(h, &q, &contacts).unwrap();
    let na = h.n_actuators();
    let qs = QuasiStatic::new(
        g.as_ref(),
        j.as_ref(),
        Mat::<f64>::identity(na, na).as_ref(),
        Stiffness {
            contact: synhand_grasp::quasistatic::contact_stiffness(&contacts, 1000.0, 0.01),
            joint: vec![2.0; na],
            synergy: None,
        },
    )
    .unwrap();
    let v = qs.object_motion_map();
    let null = linalg::null_space(v.as_ref());
    assert!(null.ncols() > 0);
    // Of those, the one that squeezes most (some actuators move no contact at all).
    let en = &qs.e * &null;
    let (_, right) = linalg::svd(en.as_ref());
    let w: Vec<f64> = (0..null.ncols()).map(|k| right[(k, 0)]).collect();
    let dz = linalg::mul_vec(null.as_ref(), &w);
    let r = qs.solve(&dz, &[0.0; 6], &vec![0.0; g.ncols()]);
    assert!(r.du.iter().all(|u| u.abs() < 1e-12), "{:?}", r.du);
    assert!(r.dlambda.iter().any(|l| l.abs() > 1e-3), "it squeezes");
    // The object's stiffness through the hand is symmetric positive definite, and a wrench alone
    // moves the object by its inverse.
    let k = qs.object_stiffness().unwrap();
    assert!(linalg::max_abs_diff(k.as_ref(), k.transpose()) < 1e-9 * k[(0, 0)].abs().max(1.0));
    assert!(linalg::spd_inverse(k.as_ref()).is_some());
    let w = [1.0, -0.5, 0.3, 0.01, 0.02, -0.01];
    let r = qs.solve(&vec![0.0; na], &w, &vec![0.0; g.ncols()]);
    let ku = linalg::mul_vec(k.as_ref(), &r.du);
    for i in 0..6 {
        assert!((ku[i] - w[i]).abs() < 1e-9, "K Δu = w ({i})");
    }
}

#[test]
fn the_squeeze_verdicts_on_the_shipped_scenes_hold_up() {
    let rows = synhand::grasp::scenes(0.2).unwrap();
    assert_eq!(
        rows.len(),
        13,
        "five muscle scenes and eight held-out objects"
    );
    let settings = GraspSettings::default();
    let mut held = 0;
    for r in &rows {
        let a = &r.analysis;
        for sq in [a.squeeze.as_ref(), r.joint_squeeze.as_ref()]
            .into_iter()
            .flatten()
        {
            if !sq.holds {
                assert!(sq.reason.is_some(), "{}: a verdict says why", r.grasp);
                continue;
            }
            held += 1;
            assert_eq!(sq.cases.len(), 6, "{}", r.grasp);
            for c in &sq.cases {
                assert!(
                    c.balance_residual < 1e-9,
                    "{}: balance {}",
                    r.grasp,
                    c.balance_residual
                );
                for f in &c.contacts {
                    assert!(f.normal >= settings.min_normal_force - 1e-9, "{}", r.grasp);
                    assert!(
                        f.friction_use <= 1.0 - settings.friction_margin + 1e-9,
                        "{}: {} uses {} of its cone",
                        r.grasp,
                        f.link,
                        f.friction_use
                    );
                }
                for (t, e) in c.torques.iter().zip(&a.stiffness.efforts) {
                    if let Some(e) = e {
                        assert!(t.abs() <= e + 1e-9, "{}: torque {t} over {e}", r.grasp);
                    }
                }
            }
        }
    }
    assert!(held > 0, "some grasp holds the 0.2 kg object");
    // Two hard fingers leave the object a free rotation: the pinch cannot hold.
    let pinch = rows.iter().find(|r| r.grasp == "palmar-pinch").unwrap();
    assert!(!pinch.analysis.quality.force_closure);
    assert!(!pinch.analysis.squeeze.as_ref().unwrap().holds);
}

#[test]
fn the_hands_dvi_object_motion_experiment_runs_from_shipped_configs() {
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../apps/synhand/configs/mapping");
    let e = synhand::grasp::experiment(&dir).unwrap();
    let human_mm = 1e3 * Vector3::from(e.human.translation).norm();
    assert!((human_mm - 5.9).abs() < 1e-6, "{human_mm}");
    let dlr = |m: &str| {
        e.robots
            .iter()
            .find(|r| r.hand == "dlr-hit2" && r.mapping == m)
            .unwrap()
    };
    let (vs, jj, ft) = (
        dlr("virtual-sphere"),
        dlr("joint-to-joint"),
        dlr("fingertip"),
    );
    // The virtual sphere moves the cube closer to the human hand's motion than both baselines:
    // its final translation ends nearer the human cube's, and its rotation is far nearer.
    for (name, base) in [("joint-to-joint", jj), ("fingertip", ft)] {
        assert!(
            vs.translation_error < base.translation_error,
            "translation: virtual sphere {} m off, {name} {} m",
            vs.translation_error,
            base.translation_error
        );
        assert!(
            vs.rotation_error < base.rotation_error,
            "rotation: virtual sphere {}, {name} {}",
            vs.rotation_error,
            base.rotation_error
        );
    }
    // Its translation direction is better than joint to joint's and as good as fingertip IK's
    // (within 1°), which tracks the fingertips' positions.
    assert!(vs.final_angle_deg < jj.final_angle_deg);
    assert!(vs.final_angle_deg < ft.final_angle_deg + 1.0);
}

#[test]
fn bad_contacts_are_clear_errors_naming_the_field() {
    let h = &hands()[0];
    let q = vec![0.0; h.n_actuators()];
    let dir = std::env::temp_dir().join(format!("synhand-grasp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        synhand_grasp::ContactFile::load(&p).unwrap()
    };
    let f = file(
        "zero.toml",
        "[[contact]]\nlink = \"link_3.0_tip\"\npoint = [0, 0, 0]\nnormal = [0, 0, 0]\n",
    );
    let e = f.contacts(h, &q, ContactModel::HardFinger).unwrap_err();
    assert!(e.to_string().contains("contact[0].normal"), "{e}");
    let f = file(
        "nan.toml",
        "[[contact]]\nlink = \"link_3.0_tip\"\npoint = [0, 0, 0]\nnormal = [nan, 0, 1]\n",
    );
    assert!(f
        .contacts(h, &q, ContactModel::HardFinger)
        .unwrap_err()
        .to_string()
        .contains("normal"));
    let f = file(
        "link.toml",
        "[[contact]]\nlink = \"pinky\"\npoint = [0, 0, 0]\nnormal = [0, 0, 1]\n",
    );
    let e = f.contacts(h, &q, ContactModel::HardFinger).unwrap_err();
    assert!(
        e.to_string().contains("contact[0].link") && e.to_string().contains("no link `pinky`"),
        "{e}"
    );
    let f = file("none.toml", "object_centre = [0, 0, 0.1]\n");
    let e = f.contacts(h, &q, ContactModel::HardFinger).unwrap_err();
    assert!(e.to_string().contains("no contacts"), "{e}");
    // μ ≤ 0 in [object] is refused at load with its line.
    let cfg = "[source]\nhand = \"allegro\"\n[synergy]\nmethod = \"pca\"\n[object]\nshape = \"sphere\"\nradius = 0.03\nfriction = 0.0\n";
    let e = synhand_core::Config::parse(cfg, "c.toml").unwrap_err();
    assert_eq!(e.field.as_deref(), Some("object.friction"), "{e}");
    assert_eq!(e.line, Some(8), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Plays a close-until-contact of the DEXMART-like hand (through the grasp net's synergies,
/// from the open hand towards the net's grasp and 30 % past it) on a held-out object, with the
/// squeeze through the contact fingers' joints.
fn play_on(label: &str) -> (synhand_program::Playback, Vec<f64>) {
    let reg = synhand::registry();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../apps/synhand/configs");
    let cfg = synhand_core::Config::load(dir.join("grasp-net.toml")).unwrap();
    let hand = reg.build_hand(&cfg.source).unwrap();
    let m = synhand::grasp_net::load_model(None).unwrap();
    let spec = synhand_grasp_net::objects::held_out_set()
        .into_iter()
        .find(|s| s.label() == label)
        .unwrap();
    let alpha = m.predict(&spec);
    let g = synhand_grasp_net::generator::Generator::new(hand.as_ref())
        .unwrap()
        .execute(&spec, &m.posture(&alpha))
        .unwrap();
    let lin = m.linear_synergies().unwrap();
    let mut p =
        synhand_core::Pipeline::from_config_with_source(&cfg, &reg, hand, Box::new(lin)).unwrap();
    let to: Vec<f64> = (0..3)
        .map(|k| m.open_alpha[k] + 1.3 * (alpha[k] - m.open_alpha[k]))
        .collect();
    let segs = vec![synhand_program::Segment {
        step: 1,
        kind: "close-until-contact",
        label: "close".into(),
        from: m.open_alpha.to_vec(),
        to,
        samples: 300,
        interpolation: synhand_program::Interpolation::Linear,
        until_contact: true,
    }];
    let grasping = synhand_program::Grasping {
        settings: GraspSettings {
            squeeze_through: synhand_core::grasp::SqueezeSpace::Joints,
            ..Default::default()
        },
        properties: ObjectProperties {
            mass: Some(0.2),
            ..Default::default()
        },
    };
    let pb =
        synhand_program::play_with_grasp(&mut p, &segs, Some(&g.object), Some(&grasping)).unwrap();
    (pb, g.posture)
}

#[test]
fn a_played_close_until_contact_includes_the_squeeze_where_the_grasp_holds() {
    let mut held = 0;
    for label in [
        "sphere-3.66cm-precision",
        "sphere-6.98cm-precision",
        "sphere-6.98cm-power",
    ] {
        let (pb, _) = play_on(label);
        let c = &pb.contacts[0];
        let summary = c.grasp.as_ref().unwrap().as_ref().unwrap();
        let sq = summary.squeeze.as_ref().unwrap();
        let last = pb.commands.last().unwrap();
        if sq.holds {
            held += 1;
            // The commands end at the contact posture plus the squeeze on the held actuators,
            // and they are longer than the closing by the squeeze's samples.
            assert_eq!(
                pb.commands.len(),
                300 + 30,
                "{label}: 0.3 s of squeeze at 100 Hz"
            );
            let moved = last
                .iter()
                .zip(&c.contact_posture)
                .filter(|(a, b)| (*a - *b).abs() > 1e-6)
                .count();
            assert!(moved > 0, "{label}: the squeeze is in the commands");
            assert_eq!(
                sq.clamped, 0,
                "{label}: the squeeze respects the joint limits"
            );
            // Each actuator moved by its squeeze (the held ones) or not at all.
            for (k, (a, b)) in last.iter().zip(&c.contact_posture).enumerate() {
                let d = a - b;
                assert!(
                    (d - sq.dq_r[k]).abs() < 1e-9 || d.abs() < 1e-12,
                    "{label}: actuator {k} moved {d}, squeeze {}",
                    sq.dq_r[k]
                );
            }
            eprintln!("{label}: holds, effort {:?}", sq.effort_ratio);
            assert!(sq.balance_residual < 1e-9);
        } else {
            assert_eq!(
                pb.commands.len(),
                300,
                "{label}: no squeeze, no extra samples"
            );
            assert!(sq.reason.is_some());
        }
    }
    assert!(
        held > 0,
        "a held-out object's closing holds 0.2 kg with a joint squeeze"
    );
}

#[test]
fn the_mapped_synergies_are_the_mappings_derivative() {
    // S_r from the mapping (what a squeeze on a mapped config is commanded through) against a
    // finite difference of the pipeline's own commands under a small step of each synergy.
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../apps/synhand/configs/mapping");
    let reg = synhand::registry();
    for name in [
        "dlr-hit2-joint-to-joint",
        "dlr-hit2-virtual-sphere",
        "allegro-virtual-sphere",
    ] {
        let cfg = synhand_core::Config::load(dir.join(format!("{name}.toml"))).unwrap();
        let settle = |p: &mut synhand_core::Pipeline, u: &[f64]| -> Vec<f64> {
            let mut c = vec![0.0; p.target_hand().n_actuators()];
            p.step(u, &mut c).unwrap();
            p.step(u, &mut c).unwrap();
            c
        };
        let mut p = synhand_core::Pipeline::from_config(&cfg, &reg).unwrap();
        let nu = p.source().input_dim();
        // Away from the mean, where every DLR joint is inside its limits.
        let u0: Vec<f64> = (0..nu).map(|k| if k < 3 { 0.05 } else { 0.0 }).collect();
        let c0 = settle(&mut p, &u0);
        let s_r = p
            .target_synergy_matrix()
            .unwrap()
            .expect("this mapping gives S_r");
        assert_eq!(s_r.nrows(), c0.len());
        let limits: Vec<[f64; 2]> = p
            .target_hand()
            .actuators()
            .iter()
            .map(|a| a.limits)
            .collect();
        let free = |a: usize| c0[a] > limits[a][0] + 1e-3 && c0[a] < limits[a][1] - 1e-3;
        let h = 1e-6;
        let (mut checked, mut moving) = (0, 0);
        for k in 0..nu.min(s_r.ncols()).min(4) {
            let mut q = synhand_core::Pipeline::from_config(&cfg, &reg).unwrap();
            settle(&mut q, &u0);
            let mut u = u0.clone();
            u[k] += h;
            let mut c = vec![0.0; c0.len()];
            q.step(&u, &mut c).unwrap();
            let scale = (0..c0.len()).map(|a| s_r[(a, k)].abs()).fold(0.0, f64::max);
            moving += (scale > 1e-2) as usize;
            for a in (0..c0.len()).filter(|a| free(*a)) {
                let fd = (c[a] - c0[a]) / h;
                assert!(
                    (fd - s_r[(a, k)]).abs() <= 1e-4 * scale.max(1e-3),
                    "{name}: ∂q_r[{a}]/∂z[{k}]: finite difference {fd}, S_r {}",
                    s_r[(a, k)]
                );
                checked += 1;
            }
        }
        assert!(checked > 10, "{name}: {checked} entries checked");
        assert!(moving >= 3, "{name}: the synergies move the robot's joints");
    }
}
