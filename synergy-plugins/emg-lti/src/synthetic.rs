//! Synthetic recordings from a known LTI system, so that identification can be checked against
//! the truth (no public synchronised EMG + glove recording was found).
//!
//! A record is `trials` reach-to-grasp trials of [`TRIAL_S`] seconds back to back: rest, a reach
//! with extensor-led bursts, a grasp with flexor-led bursts, a hold. For each of 8 muscles the
//! activation envelope (raised-cosine bursts with seeded amplitudes and timings over a resting
//! tone) modulates white Gaussian noise into raw EMG at 1 kHz, plus a slow electrode drift
//! (0.1–0.3 Hz) and sensor noise. The raw EMG goes through the paper's conditioning
//! ([`EmgConditioner`]), is resampled to the identification rate (100 Hz) and reduced by PCA to
//! 5 muscle synergies `ξ` (Eq. 4); a seeded stable system of the given order turns `ξ` into 5
//! kinematic synergies, which a seeded orthonormal 22 × 5 basis and a mean posture turn into
//! 22 glove joints (Eq. 3), sampled at the CyberGlove's 90 Hz with noise. Identification then
//! sees only the EMG and the glove, as it would with real data.

use crate::control::to_discrete;
use crate::filter::{resample, EmgConditioner};
use crate::lti::Lti;
use crate::pca::Basis;
use nalgebra::{DMatrix, DVector};

pub const EMG_HZ: f64 = 1000.0;
pub const GLOVE_HZ: f64 = 90.0;
/// The rate the model is identified at (see the crate docs: identify at a rate that suits the
/// 8 Hz bandwidth).
pub const MODEL_HZ: f64 = 100.0;
pub const TRIAL_S: f64 = 3.0;
pub const MUSCLES: usize = 8;
pub const JOINTS: usize = 22;
pub const SYNERGIES: usize = 5;

/// The seeded generator the synthetic recordings are drawn from (core's SplitMix64).
pub use synhand_core::rng::Rng;

/// A seeded stable system of `order` at [`MODEL_HZ`]: continuous poles with real parts in
/// [−8, −1.5] rad/s, a complex pair (damped 2–4 rad/s oscillation) for every 4 states.
pub fn true_system(order: usize, inputs: usize, outputs: usize, seed: u64) -> Lti {
    let mut r = Rng::new(seed.wrapping_mul(7919));
    let mut ac = DMatrix::zeros(order, order);
    let mut i = 0;
    while i < order {
        let re = -r.range(1.5, 8.0);
        if order - i >= 2 && i % 4 == 0 {
            let im = r.range(2.0, 4.0);
            ac[(i, i)] = re;
            ac[(i + 1, i + 1)] = re;
            ac[(i, i + 1)] = im;
            ac[(i + 1, i)] = -im;
            i += 2;
        } else {
            ac[(i, i)] = re;
            i += 1;
        }
    }
    // Mix the modes so no state is an output by itself.
    let t = DMatrix::from_fn(order, order, |a, b| {
        r.normal() + if a == b { 2.0 } else { 0.0 }
    });
    let ti = t
        .clone()
        .try_inverse()
        .unwrap_or_else(|| DMatrix::identity(order, order));
    let ac = &t * ac * ti;
    let bc = DMatrix::from_fn(order, inputs, |_, _| r.normal() * 3.0);
    let c = DMatrix::from_fn(outputs, order, |_, _| r.normal() * 0.5);
    let (a, b) = to_discrete(&ac, &bc, 1.0 / MODEL_HZ);
    Lti {
        a,
        b,
        c,
        dt: 1.0 / MODEL_HZ,
    }
}

/// A glove joint's weight in the synthetic synergies and the range its mean posture is drawn
/// from, radians, by the joint's kind: flexions (MCP, PIP, DIP, the thumb's MCP and IP) 0.6 and
/// a mean in [0.3, 0.6]; the thumb's rotation 0.4, [0.3, 0.6]; abductions 0.12, [−0.05, 0.05];
/// the palm arch 0.25, [0.1, 0.3]; the wrist 0.2, [−0.1, 0.1]. With unit-size synergies this keeps
/// the postures where a hand goes.
pub fn joint_scale(joint: &str) -> (f64, f64, f64) {
    if joint.contains("abduction") && !joint.starts_with("wrist") {
        (0.12, -0.05, 0.05)
    } else if joint.starts_with("wrist") {
        (0.2, -0.1, 0.1)
    } else if joint == "thumb_rotation" {
        (0.4, 0.3, 0.6)
    } else if joint == "palm_arch" {
        (0.25, 0.1, 0.3)
    } else {
        (0.6, 0.3, 0.6)
    }
}

/// One synthetic recording and the truth behind it.
pub struct Recording {
    /// Raw EMG at [`EMG_HZ`], one row per sample, 8 channels.
    pub emg: DMatrix<f64>,
    /// Glove joints at [`GLOVE_HZ`], radians, 22 columns.
    pub glove: DMatrix<f64>,
    /// The system that produced the kinematic synergies, at [`MODEL_HZ`].
    pub truth: Lti,
    /// The glove's true synergy basis `w` (22 × 5; orthonormal columns with each joint's row
    /// scaled by [`joint_scale`]) and mean posture: the truth's output `σ` becomes the posture
    /// `w σ + mean`.
    pub glove_basis: Basis,
    pub trials: usize,
}

impl Recording {
    /// The raw EMG as a record of [`crate::MUSCLES`] at [`EMG_HZ`] (what [`crate::io`] reads).
    pub fn emg_record(&self) -> crate::io::Record {
        crate::io::Record {
            start_s: 0.0,
            names: crate::MUSCLES.iter().map(|s| s.to_string()).collect(),
            rate_hz: EMG_HZ,
            data: self.emg.clone(),
        }
    }

    /// The glove as a record of [`crate::CYBERGLOVE_JOINTS`] at [`GLOVE_HZ`].
    pub fn glove_record(&self) -> crate::io::Record {
        crate::io::Record {
            start_s: 0.0,
            names: crate::CYBERGLOVE_JOINTS
                .iter()
                .map(|s| s.to_string())
                .collect(),
            rate_hz: GLOVE_HZ,
            data: self.glove.clone(),
        }
    }

    /// The system and glove basis behind the recording.
    pub fn into_truth(self) -> crate::SyntheticTruth {
        crate::SyntheticTruth {
            system: self.truth,
            glove_basis: self.glove_basis,
        }
    }
}

fn burst(t: f64, onset: f64, width: f64) -> f64 {
    if t < onset || t > onset + width {
        0.0
    } else {
        0.5 - 0.5 * (std::f64::consts::TAU * (t - onset) / width).cos()
    }
}

/// `trials` reach-to-grasp trials driven through the true system of `order` (seeded).
pub fn recording(order: usize, trials: usize, seed: u64) -> Recording {
    let truth = true_system(order, SYNERGIES, SYNERGIES, seed);
    let mut r = Rng::new(seed);
    let n_emg = (trials as f64 * TRIAL_S * EMG_HZ) as usize;
    // Activation envelopes: per trial and muscle, a reach burst and a grasp burst.
    let mut env = DMatrix::<f64>::zeros(n_emg, MUSCLES);
    for tr in 0..trials {
        let t0 = tr as f64 * TRIAL_S;
        for mu in 0..MUSCLES {
            let flexor = mu >= MUSCLES / 2;
            let (a1, a2) = if flexor {
                (r.range(0.05, 0.3), r.range(0.4, 1.0))
            } else {
                (r.range(0.4, 1.0), r.range(0.05, 0.3))
            };
            let (o1, w1) = (t0 + r.range(0.4, 0.7), r.range(0.4, 0.8));
            let (o2, w2) = (t0 + r.range(1.3, 1.6), r.range(0.5, 1.0));
            let base = r.range(0.03, 0.08);
            let k0 = (t0 * EMG_HZ) as usize;
            for k in k0..(k0 + (TRIAL_S * EMG_HZ) as usize).min(n_emg) {
                let t = k as f64 / EMG_HZ;
                env[(k, mu)] = base + a1 * burst(t, o1, w1) + a2 * burst(t, o2, w2);
            }
        }
    }
    // Raw EMG: envelope-modulated noise, drift, sensor noise.
    let drift: Vec<(f64, f64, f64)> = (0..MUSCLES)
        .map(|_| {
            (
                r.range(0.1, 0.3),
                r.range(0.0, std::f64::consts::TAU),
                r.range(0.2, 0.5),
            )
        })
        .collect();
    let mut emg = DMatrix::<f64>::zeros(n_emg, MUSCLES);
    for k in 0..n_emg {
        let t = k as f64 / EMG_HZ;
        for mu in 0..MUSCLES {
            let (f, ph, amp) = drift[mu];
            emg[(k, mu)] = env[(k, mu)] * r.normal()
                + amp * (std::f64::consts::TAU * f * t + ph).sin()
                + 0.005 * r.normal();
        }
    }
    // What identification will see as input, and the kinematics it produces.
    let xi = emg_synergies(&emg, None).0;
    let x0 = DVector::zeros(order);
    let sigma = truth.simulate(&x0, &xi);
    // Glove: an orthonormal 22 × 5 basis, a mean posture, 90 Hz, noise.
    // Each joint's share scaled to its kind (flexions move most, abductions and the wrist
    // little), the mean posture a relaxed hand's: see [`joint_scale`].
    let mut w = DMatrix::from_fn(JOINTS, SYNERGIES, |_, _| r.normal())
        .qr()
        .q();
    let mut mean = DVector::zeros(JOINTS);
    for j in 0..JOINTS {
        let (scale, lo, hi) = joint_scale(crate::CYBERGLOVE_JOINTS[j]);
        w.row_mut(j).scale_mut(scale);
        mean[j] = r.range(lo, hi);
    }
    let n_glove = ((sigma.nrows() as f64 - 1.0) * GLOVE_HZ / MODEL_HZ) as usize + 1;
    let mut glove = DMatrix::zeros(n_glove, JOINTS);
    for g in 0..n_glove {
        let t = g as f64 * MODEL_HZ / GLOVE_HZ;
        let i = (t.floor() as usize).min(sigma.nrows() - 2);
        let f = t - i as f64;
        let s = sigma.row(i) * (1.0 - f) + sigma.row(i + 1) * f;
        let q = &w * s.transpose() + &mean;
        for j in 0..JOINTS {
            glove[(g, j)] = q[j] + 0.002 * r.normal();
        }
    }
    Recording {
        emg,
        glove,
        truth,
        glove_basis: (w, mean),
        trials,
    }
}

/// The paper's EMG path for a whole record at [`EMG_HZ`] (see [`emg_synergies_at`]).
pub fn emg_synergies(emg: &DMatrix<f64>, basis: Option<&Basis>) -> (DMatrix<f64>, Basis) {
    emg_synergies_at(emg, EMG_HZ, basis).expect("1 kHz suits the conditioning")
}

/// The paper's EMG path for a whole record sampled at `fs`: conditioning, resampling to
/// [`MODEL_HZ`], PCA to [`SYNERGIES`] components (Eq. 4, after removing the mean). Returns `ξ`
/// and the basis `(V, mean)` — given a basis, it is used instead of fitting one.
pub fn emg_synergies_at(
    emg: &DMatrix<f64>,
    fs: f64,
    basis: Option<&Basis>,
) -> Result<(DMatrix<f64>, Basis), crate::filter::FilterError> {
    let m = envelopes_at(emg, fs)?;
    let basis = match basis {
        Some(b) => b.clone(),
        None => crate::pca::fit(&m, SYNERGIES),
    };
    Ok((crate::pca::project(&m, &basis), basis))
}

/// Each channel of a raw record at `fs` conditioned ([`EmgConditioner`]) and resampled to
/// [`MODEL_HZ`]: the muscle activations PCA works on.
pub fn envelopes_at(
    emg: &DMatrix<f64>,
    fs: f64,
) -> Result<DMatrix<f64>, crate::filter::FilterError> {
    let mut cols = Vec::with_capacity(emg.ncols());
    for c in 0..emg.ncols() {
        let mut f = EmgConditioner::new(fs)?;
        let env: Vec<f64> = emg.column(c).iter().map(|&v| f.process(v)).collect();
        cols.push(resample(&env, fs, MODEL_HZ)?);
    }
    let n = cols[0].len();
    Ok(DMatrix::from_fn(n, emg.ncols(), |k, c| cols[c][k]))
}

/// The kinematic path for a glove at [`GLOVE_HZ`] (see [`kinematic_synergies_at`]).
pub fn kinematic_synergies(
    glove: &DMatrix<f64>,
    len: usize,
    basis: Option<&Basis>,
) -> (DMatrix<f64>, Basis) {
    kinematic_synergies_at(glove, GLOVE_HZ, len, basis).expect("fixed rates")
}

/// The kinematic path: the glove (at `fs`) resampled to [`MODEL_HZ`] (at most `len` samples)
/// and reduced by PCA (Eq. 1). Returns `σ` and `(W, q_mean)`.
pub fn kinematic_synergies_at(
    glove: &DMatrix<f64>,
    fs: f64,
    len: usize,
    basis: Option<&Basis>,
) -> Result<(DMatrix<f64>, Basis), crate::filter::FilterError> {
    let cols: Vec<Vec<f64>> = (0..glove.ncols())
        .map(|c| {
            let v: Vec<f64> = glove.column(c).iter().copied().collect();
            resample(&v, fs, MODEL_HZ)
        })
        .collect::<Result<_, _>>()?;
    let n = cols[0].len().min(len);
    let q = DMatrix::from_fn(n, glove.ncols(), |k, c| cols[c][k]);
    let basis = match basis {
        Some(b) => b.clone(),
        None => crate::pca::fit(&q, SYNERGIES),
    };
    Ok((crate::pca::project(&q, &basis), basis))
}
