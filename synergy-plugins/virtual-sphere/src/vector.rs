//! Vector retargeting (the cost of dex-retargeting's `vector` retargeting and DexPilot's, for
//! comparison with the virtual sphere): the robot's joints are optimised each step so that its
//! palm-to-fingertip vectors and its thumb-to-fingertip vectors match the human's, rotated into
//! the robot's frame and scaled:
//!
//! `min_q  Σ_k w_k |v_k^r(q) − α R v_k^h|²`, with `v` the vectors from the base frame's origin
//! to each paired reference point (`w = 1`) and from the thumb's point to each other paired point
//! (`w = pinch_weight`), solved by `iterations` damped Gauss–Newton steps per control step from
//! the last step's solution, each clamped to the limits. The answer is smoothed by a first-order
//! low-pass filter (`low_pass_hz`; `a = 1 − exp(−2π f_c dt)`).
//!
//! `R` is the rotation that best carries the human's palm-to-point vectors onto the robot's at
//! the start (Kabsch over the pairs), unless `rotation_rpy` gives it; `α` is the ratio of the
//! robots' mean palm-to-point length to the human's at the start, unless `scale` gives it. The
//! thumb is the first pair unless `thumb` names the human point. Nothing is allocated per step.

use crate::mapping::pair_points;
use faer::Mat;
use nalgebra::{Matrix3, Point3, Rotation3, Vector3};
use std::sync::Arc;
use synhand_core::error::MappingError;
use synhand_core::linalg::{PseudoInverseSolver, RankTolerance};
use synhand_core::{HandKinematics, MappingStrategy, SourceMotion};

/// Parameters of the `vector-retargeting` mapping.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VectorRetargetingParams {
    /// `[[human point, robot point], ...]`; by default by name, else by order when the counts
    /// are equal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pairs: Option<Vec<[String; 2]>>,
    /// The human point that is the thumb (default: the first pair's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thumb: Option<String>,
    /// Weight of the thumb-to-fingertip vectors (DexPilot's pinch terms); 0: palm vectors only.
    #[serde(default = "one")]
    pub pinch_weight: f64,
    /// `α`; by default the ratio of the hands' mean palm-to-point lengths at the start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
    /// `R` as roll, pitch, yaw (rad) from the human's base frame to the robot's; by default fitted
    /// at the start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation_rpy: Option<[f64; 3]>,
    /// Gauss–Newton steps per control step.
    #[serde(default = "three")]
    pub iterations: usize,
    /// DLS damping λ, metres.
    #[serde(default = "damping")]
    pub damping: f64,
    /// Cut-off of the low-pass filter on the answer, Hz (0: none).
    #[serde(default = "cutoff")]
    pub low_pass_hz: f64,
}

fn one() -> f64 {
    1.0
}
fn three() -> usize {
    3
}
fn damping() -> f64 {
    5e-3
}
fn cutoff() -> f64 {
    10.0
}

impl Default for VectorRetargetingParams {
    fn default() -> Self {
        Self {
            pairs: None,
            thumb: None,
            pinch_weight: one(),
            scale: None,
            rotation_rpy: None,
            iterations: three(),
            damping: damping(),
            low_pass_hz: cutoff(),
        }
    }
}

fn merr(m: impl Into<String>) -> MappingError {
    MappingError::Invalid {
        mapping: "vector-retargeting".into(),
        message: m.into(),
    }
}

/// The `vector-retargeting` mapping strategy.
pub struct VectorRetargeting {
    source: Arc<dyn HandKinematics>,
    target: Arc<dyn HandKinematics>,
    params: VectorRetargetingParams,
    pairs: Vec<(usize, usize)>,
    /// Index into `pairs` of the thumb.
    thumb: usize,
    rot: Matrix3<f64>,
    alpha: f64,
    p_h: Vec<Point3<f64>>,
    p_r: Vec<Point3<f64>>,
    j_r: Mat<f64>,
    /// The stacked residual Jacobian: pairs' palm vectors, then thumb-to-point vectors.
    j: Mat<f64>,
    err: Vec<f64>,
    dq: Vec<f64>,
    /// The optimiser's answer (the warm start).
    q: Vec<f64>,
    /// The filtered output.
    out: Vec<f64>,
    solver: PseudoInverseSolver,
    started: bool,
}

impl VectorRetargeting {
    pub fn new(
        source: Arc<dyn HandKinematics>,
        target: Arc<dyn HandKinematics>,
        params: VectorRetargetingParams,
    ) -> Result<Self, String> {
        if source.reference_points().is_empty() || target.reference_points().is_empty() {
            return Err("both hands need reference points".into());
        }
        let pairs = pair_points(source.as_ref(), target.as_ref(), params.pairs.as_deref())?;
        if pairs.len() < 2 {
            return Err(format!(
                "{} pair(s) of reference points; vector retargeting needs at least 2",
                pairs.len()
            ));
        }
        let thumb = match &params.thumb {
            None => 0,
            Some(t) => pairs
                .iter()
                .position(|&(i, _)| source.reference_points()[i].name == *t)
                .ok_or_else(|| format!("thumb = `{t}` is not a paired human point"))?,
        };
        for (name, v, ok) in [
            ("damping", params.damping, params.damping >= 0.0),
            (
                "pinch_weight",
                params.pinch_weight,
                params.pinch_weight >= 0.0,
            ),
            ("low_pass_hz", params.low_pass_hz, params.low_pass_hz >= 0.0),
        ] {
            if !(v.is_finite() && ok) {
                return Err(format!("{name} must be finite and >= 0, found {v}"));
            }
        }
        if let Some(s) = params.scale {
            if !(s.is_finite() && s > 0.0) {
                return Err(format!("scale must be finite and > 0, found {s}"));
            }
        }
        if params.iterations == 0 {
            return Err("iterations must be at least 1".into());
        }
        let np = pairs.len();
        let rows = 3 * (2 * np - 1);
        let (nh, nr, na) = (
            source.reference_points().len(),
            target.reference_points().len(),
            target.n_actuators(),
        );
        Ok(Self {
            pairs,
            thumb,
            rot: Matrix3::identity(),
            alpha: 1.0,
            p_h: vec![Point3::origin(); nh],
            p_r: vec![Point3::origin(); nr],
            j_r: Mat::zeros(3 * nr, na),
            j: Mat::zeros(rows, na),
            err: vec![0.0; rows],
            dq: vec![0.0; na],
            q: vec![0.0; na],
            out: vec![0.0; na],
            solver: PseudoInverseSolver::new(rows, na),
            started: false,
            params,
            source,
            target,
        })
    }

    /// `R` and `α` in use (after reset).
    pub fn frame(&self) -> (Matrix3<f64>, f64) {
        (self.rot, self.alpha)
    }

    /// The human vector `k` (palm vectors first, then thumb-to-point) in the human's frame, and
    /// its weight.
    fn human_vector(&self, k: usize) -> (Vector3<f64>, f64) {
        let np = self.pairs.len();
        if k < np {
            (self.p_h[self.pairs[k].0].coords, 1.0)
        } else {
            let other = self.other(k - np);
            (
                self.p_h[self.pairs[other].0] - self.p_h[self.pairs[self.thumb].0],
                self.params.pinch_weight.sqrt(),
            )
        }
    }

    /// The `m`-th pair that is not the thumb.
    fn other(&self, m: usize) -> usize {
        if m < self.thumb {
            m
        } else {
            m + 1
        }
    }
}

impl MappingStrategy for VectorRetargeting {
    fn method(&self) -> &str {
        "vector-retargeting"
    }

    fn reset(&mut self, source: &[f64], target: &[f64]) -> Result<(), MappingError> {
        let herr = |e: synhand_core::HandError| merr(e.to_string());
        self.source
            .reference_positions(source, &mut self.p_h)
            .map_err(herr)?;
        self.target
            .reference_positions(target, &mut self.p_r)
            .map_err(herr)?;
        let (mut lh, mut lr) = (0.0, 0.0);
        let mut h = Matrix3::<f64>::zeros();
        for &(i, j) in &self.pairs {
            let (vh, vr) = (self.p_h[i].coords, self.p_r[j].coords);
            lh += vh.norm();
            lr += vr.norm();
            h += vh * vr.transpose();
        }
        if !(lh > 0.0 && lr > 0.0) {
            return Err(merr("the reference points sit at the hands' base origins"));
        }
        self.alpha = self.params.scale.unwrap_or(lr / lh);
        self.rot = match self.params.rotation_rpy {
            Some([r, p, y]) => *Rotation3::from_euler_angles(r, p, y).matrix(),
            None => synhand_core::linalg::kabsch_rotation(&h),
        };
        self.q.copy_from_slice(target);
        self.out.copy_from_slice(target);
        self.started = true;
        Ok(())
    }

    fn map(&mut self, motion: &SourceMotion<'_>, target: &mut [f64]) -> Result<(), MappingError> {
        if !self.started {
            return Err(merr("map before reset"));
        }
        let herr = |e: synhand_core::HandError| merr(e.to_string());
        self.source
            .reference_positions(motion.posture, &mut self.p_h)
            .map_err(herr)?;
        let np = self.pairs.len();
        let na = self.q.len();
        for _ in 0..self.params.iterations {
            self.target
                .reference_kinematics(&self.q, &mut self.p_r, self.j_r.as_mut())
                .map_err(herr)?;
            let jt = self.pairs[self.thumb].1;
            for k in 0..2 * np - 1 {
                let (vh, w) = self.human_vector(k);
                let want = self.rot * vh * self.alpha;
                let (a, b) = if k < np {
                    (self.pairs[k].1, None)
                } else {
                    (self.pairs[self.other(k - np)].1, Some(jt))
                };
                let have = match b {
                    None => self.p_r[a].coords,
                    Some(t) => self.p_r[a] - self.p_r[t],
                };
                for d in 0..3 {
                    let row = 3 * k + d;
                    self.err[row] = w * (want[d] - have[d]);
                    for c in 0..na {
                        let mut v = self.j_r[(3 * a + d, c)];
                        if let Some(t) = b {
                            v -= self.j_r[(3 * t + d, c)];
                        }
                        self.j[(row, c)] = w * v;
                    }
                }
            }
            self.solver
                .solve(
                    self.j.as_ref(),
                    &self.err,
                    &mut self.dq,
                    RankTolerance::Default,
                    self.params.damping,
                )
                .ok_or_else(|| merr("the SVD of the residual Jacobian failed"))?;
            for ((q, d), a) in self.q.iter_mut().zip(&self.dq).zip(self.target.actuators()) {
                *q = (*q + d).clamp(a.limits[0], a.limits[1]);
            }
        }
        let a = if self.params.low_pass_hz > 0.0 {
            1.0 - (-std::f64::consts::TAU * self.params.low_pass_hz * motion.dt).exp()
        } else {
            1.0
        };
        for (o, q) in self.out.iter_mut().zip(&self.q) {
            *o += a * (q - *o);
        }
        target.copy_from_slice(&self.out);
        Ok(())
    }
}
