//! The whole method: generated grasps → synergy subspace (PCA, 3 components; §2.2) → targets
//! `α = E†(c − c̄)` (Eq. 5) → the trained network (§2.3) → held-out errors (Eq. 3) and the
//! reach-to-grasp path (§3.3).

use crate::generator::{GeneratedGrasp, Generator};
use crate::net::{Net, INPUTS, OUTPUTS};
use crate::objects::{self, GraspSpec};
use crate::train::{train, TrainReport, TrainSettings};
use faer::Mat;
use serde::{Deserialize, Serialize};
use synhand_core::{HandKinematics, LinearSynergies, LinearSynergiesModel, PostureSet};

/// Synergies kept (§2.2: the first three).
pub const SYNERGIES: usize = 3;
/// The open hand's and the closing's durations in the reach to grasp, seconds (§3.3).
pub const REACH_PHASE_S: f64 = 3.0;

/// A trained grasp net: its synergy subspace, its network and how it was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspNetModel {
    /// Always `"grasp-net"`.
    pub method: String,
    /// The hand the grasps were generated on.
    pub hand: String,
    /// `c̄` and `E` (3 columns), actuator order of `hand`, radians.
    pub synergies: LinearSynergiesModel,
    /// `η_k` of the PCA for k = 1..15 (the paper: 70 % for two, 80 % for three).
    pub variance_ratio: Vec<f64>,
    /// Postures the subspace was computed from.
    pub synergy_postures: usize,
    /// The open hand `c₀` (every joint at zero: flexion and abduction) and its weights
    /// `α₀ = E†(c₀ − c̄)` (§3.3).
    pub open_posture: Vec<f64>,
    pub open_alpha: [f64; SYNERGIES],
    pub net: Net,
    pub training: TrainReport,
}

impl GraspNetModel {
    /// The synergy subspace as a source whose input is α (for reach-to-grasp paths).
    pub fn linear_synergies(&self) -> Result<LinearSynergies, String> {
        LinearSynergies::from_model("grasp-net", self.synergies.clone()).map_err(|e| e.to_string())
    }

    /// Checks sizes and finiteness (a model read from a file).
    pub fn check(&self) -> Result<(), String> {
        let d = self.synergies.actuators.len();
        if self.method != "grasp-net" {
            return Err(format!("method is `{}`, expected `grasp-net`", self.method));
        }
        if self.synergies.basis.len() != SYNERGIES {
            return Err(format!(
                "synergies.basis has {} columns, expected {SYNERGIES}",
                self.synergies.basis.len()
            ));
        }
        if self.open_posture.len() != d {
            return Err(format!(
                "open_posture has {} values, expected {d} (one per actuator)",
                self.open_posture.len()
            ));
        }
        if !self.net.is_finite() || self.open_alpha.iter().any(|v| !v.is_finite()) {
            return Err("the net or open_alpha holds a non-finite value".into());
        }
        self.linear_synergies().map(|_| ())
    }

    /// `ĉ = c̄ + E α` (Eq. 4), radians.
    pub fn posture(&self, alpha: &[f64; SYNERGIES]) -> Vec<f64> {
        let mut q = self.synergies.mean.clone();
        for (k, col) in self.synergies.basis.iter().enumerate() {
            q.iter_mut().zip(col).for_each(|(p, e)| *p += e * alpha[k]);
        }
        q
    }

    /// `α = E†(c − c̄)` (Eq. 5; `E` is orthonormal, so `E† = Eᵀ`).
    pub fn alpha(&self, posture: &[f64]) -> [f64; SYNERGIES] {
        weights(&self.synergies, posture)
    }

    /// The range the net's input `index` may take: the sizes it was trained on (diameter and
    /// height, metres), and [0, 1] for the precision flag. A small network does not
    /// extrapolate, so the source and the CLI refuse objects outside them.
    pub fn input_range(&self, index: usize) -> (f64, f64) {
        let r = &self.net.input;
        match index {
            0 | 1 => (r.min[index], r.max[index]),
            _ => (0.0, 1.0),
        }
    }

    /// The net's synergy weights for an object and task.
    pub fn predict(&self, spec: &GraspSpec) -> [f64; SYNERGIES] {
        self.net.predict(&spec.features())
    }

    /// The reach-to-grasp path of §3.3 at time `t` (s): from `c̄` (α = 0) to the open hand `ĉ₀`
    /// in [`REACH_PHASE_S`], then to the grasp's weights `alpha` in as long again, α linear in
    /// time in each phase; held at `alpha` afterwards.
    pub fn reach_alpha(&self, alpha: &[f64; SYNERGIES], t: f64) -> [f64; SYNERGIES] {
        let a0 = self.open_alpha;
        if t <= REACH_PHASE_S {
            let s = (t / REACH_PHASE_S).max(0.0);
            std::array::from_fn(|k| s * a0[k])
        } else {
            let s = ((t - REACH_PHASE_S) / REACH_PHASE_S).min(1.0);
            std::array::from_fn(|k| a0[k] + s * (alpha[k] - a0[k]))
        }
    }
}

/// Eq. 3 for one held-out object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectError {
    pub label: String,
    pub spec: GraspSpec,
    /// `e = ‖cᵢ − cₙᵢ‖ / 15` (Eq. 3), degrees: the generator's grasp against the net's.
    pub e_deg: f64,
    /// The part of it the subspace cannot express: `‖cᵢ − ĉᵢ‖ / 15`, `ĉᵢ` the projection of `cᵢ`.
    pub projection_deg: f64,
    /// The net's own part: `‖ĉᵢ − cₙᵢ‖ / 15`.
    pub net_deg: f64,
    /// The largest single-joint error `max |cᵢ − cₙᵢ|`, degrees.
    pub max_joint_deg: f64,
    /// Digits the generated grasp touches with.
    pub digits_touching: usize,
    /// The net's grasp executed on the object ([`Generator::execute`]): digits that touch, and
    /// whether every one of them touches with its fingertip's phalanx only.
    pub net_digits_touching: usize,
    pub net_fingertips_only: bool,
    /// Per digit (thumb..little) in the executed net grasp: the pieces that touched.
    pub net_contacts: Vec<Vec<usize>>,
    /// Where the executed net grasp stopped (actuator order, radians).
    pub net_executed_posture: Vec<f64>,
}

/// The held-out evaluation of a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub objects: Vec<ObjectError>,
    /// Mean and largest `e` over the objects, degrees.
    pub mean_e_deg: f64,
    pub max_e_deg: f64,
}

/// Everything a fit produced besides the model.
#[derive(Debug, Clone)]
pub struct Fit {
    pub model: GraspNetModel,
    pub synergy_grasps: Vec<GeneratedGrasp>,
    pub training_grasps: Vec<GeneratedGrasp>,
    pub held_out: Vec<GeneratedGrasp>,
    pub evaluation: Evaluation,
    /// Seconds spent generating the grasps.
    pub generation_s: f64,
}

/// Generates the grasps of `specs`.
pub fn generate(
    hand: &dyn HandKinematics,
    specs: &[GraspSpec],
) -> Result<Vec<GeneratedGrasp>, String> {
    let g = Generator::new(hand)?;
    let mut job = synhand_core::progress::start("grasp generation", specs.len() as u64);
    specs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            job.tick(i as u64, &s.label());
            g.generate(s)
        })
        .collect()
}

/// A posture table of generated grasps (for PCA and for writing out).
pub fn posture_set(
    hand: &dyn HandKinematics,
    grasps: &[GeneratedGrasp],
    origin: &str,
) -> PostureSet {
    let d = hand.n_actuators();
    PostureSet {
        origin: origin.into(),
        actuators: hand.actuators().iter().map(|a| a.name.clone()).collect(),
        labels: grasps.iter().map(|g| g.spec.label()).collect(),
        metadata: Vec::new(),
        postures: Mat::from_fn(d, grasps.len(), |r, c| grasps[c].posture[r]),
        lines: (0..grasps.len()).collect(),
    }
}

/// The grasp-net method from scratch on `hand` (a DEXMART-like hand): generate the 36 synergy
/// grasps, the 48 training grasps and the 8 held-out grasps; PCA; train; evaluate.
pub fn fit(hand: &dyn HandKinematics, settings: &TrainSettings) -> Result<Fit, String> {
    let t0 = std::time::Instant::now();
    let synergy_grasps = generate(hand, &objects::synergy_set())?;
    let training_grasps = generate(hand, &objects::training_set())?;
    let held_out = generate(hand, &objects::held_out_set())?;
    let generation_s = t0.elapsed().as_secs_f64();
    let model = fit_model(hand, &synergy_grasps, &training_grasps, settings)?;
    let evaluation = evaluate(hand, &model, &held_out)?;
    Ok(Fit {
        model,
        synergy_grasps,
        training_grasps,
        held_out,
        evaluation,
        generation_s,
    })
}

/// PCA on `synergy_grasps` and the network trained on `training_grasps`.
pub fn fit_model(
    hand: &dyn HandKinematics,
    synergy_grasps: &[GeneratedGrasp],
    training_grasps: &[GeneratedGrasp],
    settings: &TrainSettings,
) -> Result<GraspNetModel, String> {
    let set = posture_set(hand, synergy_grasps, "generated synergy grasps");
    let pca = synhand_pca::fit(&set, hand, synhand_pca::Centring::Mean, SYNERGIES)
        .map_err(|e| e.to_string())?;
    let mut open_posture = vec![0.0; hand.n_actuators()];
    synhand_core::hand::clamp_to_limits(hand.actuators(), &mut open_posture);
    let features: Vec<[f64; INPUTS]> = training_grasps.iter().map(|g| g.spec.features()).collect();
    let targets: Vec<[f64; OUTPUTS]> = training_grasps
        .iter()
        .map(|g| weights(&pca.synergies, &g.posture))
        .collect();
    let (net, training) = train(&features, &targets, settings)?;
    Ok(GraspNetModel {
        method: "grasp-net".into(),
        hand: hand.name().to_string(),
        open_alpha: weights(&pca.synergies, &open_posture),
        open_posture,
        synergies: pca.synergies,
        variance_ratio: pca.variance_ratio,
        synergy_postures: synergy_grasps.len(),
        net,
        training,
    })
}

/// `α = Eᵀ(c − c̄)` for an orthonormal (PCA) basis: Eq. 5, the training targets and
/// [`GraspNetModel::alpha`].
fn weights(s: &LinearSynergiesModel, posture: &[f64]) -> [f64; SYNERGIES] {
    std::array::from_fn(|k| {
        s.basis[k]
            .iter()
            .zip(posture)
            .zip(&s.mean)
            .map(|((e, c), m)| e * (c - m))
            .sum()
    })
}

/// Eq. 3 on each of `grasps` (the generator's postures against the net's), and the net's grasp
/// executed on each object.
pub fn evaluate(
    hand: &dyn HandKinematics,
    model: &GraspNetModel,
    grasps: &[GeneratedGrasp],
) -> Result<Evaluation, String> {
    let dist = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let n = model.synergies.actuators.len() as f64;
    let generator = Generator::new(hand)?;
    let mut objects = Vec::with_capacity(grasps.len());
    for g in grasps {
        let c = &g.posture;
        let projected = model.posture(&model.alpha(c));
        let cn = model.posture(&model.predict(&g.spec));
        let executed = generator.execute(&g.spec, &cn)?;
        let touching: Vec<_> = executed.digits.iter().filter(|d| d.touched).collect();
        objects.push(ObjectError {
            label: g.spec.label(),
            spec: g.spec,
            e_deg: (dist(c, &cn) / n).to_degrees(),
            projection_deg: (dist(c, &projected) / n).to_degrees(),
            net_deg: (dist(&projected, &cn) / n).to_degrees(),
            max_joint_deg: c
                .iter()
                .zip(&cn)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
                .to_degrees(),
            digits_touching: g.digits_touching(),
            net_digits_touching: touching.len(),
            net_fingertips_only: !touching.is_empty() && touching.iter().all(|d| d.fingertip_only),
            net_contacts: executed.digits.iter().map(|d| d.pieces.clone()).collect(),
            net_executed_posture: executed.posture,
        });
    }
    let mean = objects.iter().map(|o| o.e_deg).sum::<f64>() / objects.len().max(1) as f64;
    let max = objects.iter().map(|o| o.e_deg).fold(0.0, f64::max);
    Ok(Evaluation {
        objects,
        mean_e_deg: mean,
        max_e_deg: max,
    })
}
