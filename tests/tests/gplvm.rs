//! The GPLVM synergy source on the shipped Xu table: ξ against midpoint PCA on the three sets,
//! reproducibility, the analytic synergy matrix, and the config swap from PCA.

use std::path::Path;
use synhand_core::{reconstruct, AngleUnit, Config, Pipeline, PostureSet, SynergySource};
use synhand_gplvm::{fit, FitOptions, GplvmSource};
use synhand_pca::{Centring, PcaSource};

fn xu() -> (synhand_core::KinematicTree, PostureSet) {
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

#[test]
fn gplvm_halves_midpoint_pca_xi_on_each_set_and_is_reproducible() {
    let (hand, all) = xu();
    for sets in [vec![1], vec![1, 2], vec![1, 2, 3]] {
        let set = all.select_sets(&sets).unwrap();
        let mut pca =
            PcaSource::new(synhand_pca::fit(&set, &hand, Centring::Midpoint, 2).unwrap()).unwrap();
        let xi_pca = reconstruct(&mut pca, &set, None).unwrap().xi_deg;
        let m1 = fit(&set, &hand, FitOptions::default(), None).unwrap();
        let m2 = fit(&set, &hand, FitOptions::default(), None).unwrap();
        assert_eq!(
            m1, m2,
            "sets {sets:?}: two fits with the same settings differ"
        );
        let mut g = GplvmSource::new(m1, &hand).unwrap();
        let xi_g = reconstruct(&mut g, &set, None).unwrap().xi_deg;
        assert!(
            xi_g <= 0.5 * xi_pca,
            "sets {sets:?}: GPLVM xi {xi_g:.2} deg vs PCA {xi_pca:.2} deg"
        );
        if sets.len() == 3 {
            // Xu et al. Fig. 5: fingertip position errors of the reproduced postures, on the
            // hand's (approximate) geometry. The paper, on the real hand: PCA 4.80-78.24 mm,
            // mean 26.29 mm; GPLVM 3.26-34.89 mm, mean 9.14 mm.
            let (p_mean, p_max) = tip_errors(&mut pca, &set, &hand);
            let (g_mean, g_max) = tip_errors(&mut g, &set, &hand);
            println!(
                "fingertip errors, 18 postures x 5 tips: PCA mean {:.2} mm (max {:.2}), GPLVM mean {:.2} mm (max {:.2})",
                p_mean * 1e3,
                p_max * 1e3,
                g_mean * 1e3,
                g_max * 1e3
            );
            assert!(g_mean < 0.6 * p_mean, "{g_mean} vs {p_mean}");
        }
    }
}

/// Mean and largest fingertip position error (m) of `set`'s postures reproduced by `source`
/// (encode, decode), over every posture and fingertip.
fn tip_errors(
    source: &mut dyn SynergySource,
    set: &PostureSet,
    hand: &synhand_core::KinematicTree,
) -> (f64, f64) {
    use synhand_core::HandKinematics;
    let n_pts = hand.reference_points().len();
    let (mut a, mut b) = (
        vec![nalgebra::Point3::origin(); n_pts],
        vec![nalgebra::Point3::origin(); n_pts],
    );
    let (mut z, mut zz) = (
        vec![0.0; source.synergy_dim()],
        vec![0.0; source.synergy_dim()],
    );
    let mut back = vec![0.0; hand.n_actuators()];
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0);
    for k in 0..set.len() {
        let q: Vec<f64> = (0..hand.n_actuators())
            .map(|r| set.postures[(r, k)])
            .collect();
        source.encode(&q, &mut z).unwrap();
        source.decode(&z, &mut zz, &mut back).unwrap();
        hand.reference_positions(&q, &mut a).unwrap();
        hand.reference_positions(&back, &mut b).unwrap();
        for (p, r) in a.iter().zip(&b) {
            let e = (p - r).norm();
            sum += e;
            max = max.max(e);
            n += 1;
        }
    }
    (sum / n as f64, max)
}

#[test]
fn synergy_matrix_is_the_derivative_of_decode() {
    let (hand, all) = xu();
    let set = all.select_sets(&[1]).unwrap();
    let mut g = GplvmSource::new(
        fit(
            &set,
            &hand,
            FitOptions {
                iterations: 100,
                ..Default::default()
            },
            None,
        )
        .unwrap(),
        &hand,
    )
    .unwrap();
    let z0 = g.original_latent()[2].clone();
    let z = [z0[0] + 0.3, z0[1] - 0.2];
    let mut s = faer::Mat::zeros(13, 2);
    g.synergy_matrix(&z, s.as_mut()).unwrap();
    let (mut qp, mut qm, mut zz) = (vec![0.0; 13], vec![0.0; 13], [0.0; 2]);
    for c in 0..2 {
        let h = 1e-6;
        let (mut zp, mut zm) = (z, z);
        zp[c] += h;
        zm[c] -= h;
        g.decode(&zp, &mut zz, &mut qp).unwrap();
        g.decode(&zm, &mut zz, &mut qm).unwrap();
        for r in 0..13 {
            let fd = (qp[r] - qm[r]) / (2.0 * h);
            assert!(
                (fd - s[(r, c)]).abs() < 1e-6 * (1.0 + fd.abs()),
                "S[{r},{c}] = {} vs {fd}",
                s[(r, c)]
            );
        }
    }
    // the variance is smallest near the data
    assert!(g.variance(&z0) < g.variance(&[z0[0] + 50.0, z0[1] + 50.0]));
}

#[test]
fn swapping_pca_for_gplvm_is_one_line_and_the_model_round_trips() {
    // the demo's own [synergy] section (components = 2, centre = "midpoint"), restricted to Set 1
    let base = "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\ndataset = \"xu2015\"\ncomponents = 2\ncentre = \"midpoint\"\nsets = [1]\n[target]\nhand = \"allegro\"\n";
    let demo = synhand::demo::DEMO_CONFIG;
    let mapping = &demo[demo.find("[mapping]").unwrap()..];
    for method in ["pca", "gplvm"] {
        let cfg = format!(
            "{}{mapping}",
            base.replace("method = \"pca\"", &format!("method = \"{method}\""))
        );
        let c = Config::parse(&cfg, "swap.toml").unwrap();
        let mut p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
        let mut cmd = vec![0.0; 16];
        p.step(&[0.1, -0.1], &mut cmd).unwrap();
        assert_eq!(p.source().method(), method);
        if method == "gplvm" {
            let json = p.source().model_json().unwrap();
            let model: synhand_gplvm::GplvmModel = serde_json::from_value(json).unwrap();
            let (hand, _) = xu();
            let mut back = GplvmSource::new(model, &hand).unwrap();
            let (mut a, mut b, mut z) = (vec![0.0; 13], vec![0.0; 13], [0.0; 2]);
            back.decode(&[0.1, -0.1], &mut z, &mut a).unwrap();
            p.source_mut().decode(&[0.1, -0.1], &mut z, &mut b).unwrap();
            assert_eq!(a, b);
        }
    }
}
