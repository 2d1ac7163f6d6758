//! PCA on the shipped Xu et al. table: η (Eq. 17) and ξ (Eq. 18) against an independent
//! computation (nalgebra's symmetric eigen-decomposition of J̃J̃ᵀ, not faer's SVD), the
//! limit-constrained decode (Eq. 19), and the model's JSON round trip.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use std::path::Path;
use synhand_core::{reconstruct, AngleUnit, Config, HandKinematics, PostureSet, SynergySource};
use synhand_pca::{fit, Centring, PcaSource};

fn xu_table() -> (synhand_core::KinematicTree, PostureSet) {
    let hand = synhand_hand_xu_prosthetic::xu_prosthetic_hand().unwrap();
    let set = PostureSet::parse(
        synhand_hand_xu_prosthetic::XU2015_TABLE1,
        Path::new("xu.csv"),
        AngleUnit::Deg,
        &hand,
    )
    .unwrap();
    (hand, set)
}

/// η and ξ for 2 components, midpoint centring, computed without synhand.
fn independent(hand: &dyn HandKinematics, set: &PostureSet) -> (f64, f64) {
    let d = set.postures.nrows();
    let n = set.len();
    let mid: Vec<f64> = hand
        .actuators()
        .iter()
        .map(|a| 0.5 * (a.limits[0] + a.limits[1]))
        .collect();
    let x = DMatrix::from_fn(d, n, |r, c| set.postures[(r, c)] - mid[r]);
    let eig = SymmetricEigen::new(&x * x.transpose());
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].partial_cmp(&eig.eigenvalues[a]).unwrap());
    let total: f64 = eig.eigenvalues.iter().map(|v| v.max(0.0)).sum();
    let eta = (eig.eigenvalues[order[0]] + eig.eigenvalues[order[1]]) / total;
    let u = DMatrix::from_fn(d, 2, |r, c| eig.eigenvectors[(r, order[c])]);
    let mut xi = 0.0;
    for c in 0..n {
        let col: DVector<f64> = x.column(c).into();
        let rec = &u * (u.transpose() * &col);
        xi += (col - rec).norm();
    }
    (eta, xi / n as f64)
}

#[test]
fn eta_and_xi_match_an_independent_computation_on_three_sets() {
    let (hand, all) = xu_table();
    // (sets, the paper's η for its fuller sets J1/J2/J3, for the record)
    for (sets, n) in [(vec![1], 9), (vec![1, 2], 15), (vec![1, 2, 3], 18)] {
        let set = all.select_sets(&sets).unwrap();
        assert_eq!(set.len(), n);
        let model = fit(&set, &hand, Centring::Midpoint, 2).unwrap();
        let mut src = PcaSource::new(model.clone()).unwrap();
        let rec = reconstruct(&mut src, &set, None).unwrap();
        let (eta, xi) = independent(&hand, &set);
        assert!(
            (model.variance_ratio[1] - eta).abs() < 1e-9,
            "sets {sets:?}: eta {} vs {eta}",
            model.variance_ratio[1]
        );
        assert!(
            (rec.xi_rad - xi).abs() < 1e-9,
            "sets {sets:?}: xi {} vs {xi}",
            rec.xi_rad
        );
    }
}

#[test]
fn midpoint_eta_on_sets_1_and_2_is_near_the_papers() {
    // The paper prints 72.29% for J2 (21 postures); the shipped subset (15) gives 72.4%.
    let (hand, all) = xu_table();
    let m = fit(
        &all.select_sets(&[1, 2]).unwrap(),
        &hand,
        Centring::Midpoint,
        2,
    )
    .unwrap();
    assert!(
        (m.variance_ratio[1] - 0.7237).abs() < 5e-4,
        "{}",
        m.variance_ratio[1]
    );
}

#[test]
fn constrained_decode_keeps_every_reconstruction_within_the_limits() {
    let (hand, all) = xu_table();
    let model = fit(&all, &hand, Centring::Midpoint, 2).unwrap();
    let src = PcaSource::new(model).unwrap();
    let limits: Vec<[f64; 2]> = hand.actuators().iter().map(|a| a.limits).collect();
    let (mut outside_free, mut outside_constrained) = (0, 0);
    let d = all.postures.nrows();
    let mut z = [0.0; 2];
    let mut q = vec![0.0; d];
    for n in 0..all.len() {
        let p: Vec<f64> = (0..d).map(|r| all.postures[(r, n)]).collect();
        let out = |q: &[f64]| {
            q.iter()
                .zip(&limits)
                .any(|(v, l)| *v < l[0] - 1e-9 || *v > l[1] + 1e-9)
        };
        src.encode(&p, &mut z).unwrap();
        src.linear().reconstruct(&z, &mut q);
        let free_err: f64 = p
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        outside_free += out(&q) as usize;
        src.encode_within_limits(&p, &limits, &mut z).unwrap();
        src.linear().reconstruct(&z, &mut q);
        let con_err: f64 = p
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        outside_constrained += out(&q) as usize;
        assert!(
            con_err >= free_err - 1e-9,
            "the constrained optimum cannot beat the free one"
        );
    }
    assert!(
        outside_free > 0,
        "the full set has postures that reconstruct outside the limits"
    );
    assert_eq!(outside_constrained, 0);
}

#[test]
fn model_json_round_trips_and_config_can_load_it() {
    let (hand, all) = xu_table();
    let model = fit(&all, &hand, Centring::Mean, 3).unwrap();
    let dir = std::env::temp_dir().join(format!("synhand-pca-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.json");
    std::fs::write(&path, serde_json::to_string(&model).unwrap()).unwrap();
    let cfg =
        "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\nmodel = \"model.json\"\n"
            .to_string();
    std::fs::write(dir.join("c.toml"), &cfg).unwrap();
    let c = Config::load(dir.join("c.toml")).unwrap();
    let reg = synhand::registry();
    let h = reg.build_hand(&c.source).unwrap();
    let mut loaded = reg.build_synergy(&c.synergy, &h).unwrap();
    let mut fresh = PcaSource::new(model).unwrap();
    let (mut z1, mut z2, mut q1, mut q2) = ([0.0; 3], [0.0; 3], vec![0.0; 13], vec![0.0; 13]);
    loaded.decode(&[0.1, -0.2, 0.05], &mut z1, &mut q1).unwrap();
    fresh.decode(&[0.1, -0.2, 0.05], &mut z2, &mut q2).unwrap();
    assert_eq!(q1, q2);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_fit_reports_xi_and_errors_equal_to_reconstruct() {
    let (hand, all) = xu_table();
    let model = fit(&all, &hand, Centring::Midpoint, 2).unwrap();
    let mut src = PcaSource::new(model.clone()).unwrap();
    let rec = reconstruct(&mut src, &all, None).unwrap();
    assert!((model.xi - rec.xi_rad).abs() < 1e-12);
    for (a, b) in model.training_errors.iter().zip(&rec.errors_rad) {
        assert_eq!(a.0, b.0);
        assert!((a.1 - b.1).abs() < 1e-12);
    }
}
