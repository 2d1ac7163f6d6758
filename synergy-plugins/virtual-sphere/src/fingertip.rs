//! The fingertip-position baseline: robot reference points follow the human ones, scaled about
//! the virtual spheres' centres, solved by damped least-squares inverse kinematics.
//!
//! At reset, with spheres of radii `r_h⁰` and `r_r⁰`, `k = r_r⁰ / r_h⁰`, and the reference points
//! `p_h⁰`, `p_r⁰` are kept. At each step the target of robot point `j` (paired with human point
//! `i`) is its start plus the human point's displacement, scaled:
//! `p*_j = p_r,j⁰ + k (p_h,i − p_h,i⁰)` (so the start is consistent whatever the hands' shapes),
//! and `Δq_r = J^#_λ (p* − p_r)` (one damped Gauss–Newton step per control step,
//! `λ = damping`), clamped to the limits. Robot points without a pair are left free.

use crate::mapping::pair_points;
use crate::sphere::min_enclosing_sphere;
use faer::Mat;
use nalgebra::Point3;
use std::sync::Arc;
use synhand_core::error::MappingError;
use synhand_core::linalg::{PseudoInverseSolver, RankTolerance};
use synhand_core::{HandKinematics, MappingStrategy, SourceMotion};

/// Parameters of the `fingertip` mapping.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FingertipParams {
    /// `[[human point, robot point], ...]`; by default points are paired by name, else by order
    /// when the counts are equal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pairs: Option<Vec<[String; 2]>>,
    /// DLS damping λ, metres.
    #[serde(default = "default_damping")]
    pub damping: f64,
}

fn default_damping() -> f64 {
    1e-3
}

fn merr(m: impl Into<String>) -> MappingError {
    MappingError::Invalid {
        mapping: "fingertip".into(),
        message: m.into(),
    }
}

/// The `fingertip` mapping strategy.
pub struct FingertipMapping {
    source: Arc<dyn HandKinematics>,
    target: Arc<dyn HandKinematics>,
    pairs: Vec<(usize, usize)>,
    damping: f64,
    p_h: Vec<Point3<f64>>,
    p_r: Vec<Point3<f64>>,
    j_r: Mat<f64>,
    j_pairs: Mat<f64>,
    err: Vec<f64>,
    dq: Vec<f64>,
    q_r: Vec<f64>,
    solver: PseudoInverseSolver,
    p_h0: Vec<Point3<f64>>,
    p_r0: Vec<Point3<f64>>,
    k: f64,
}

impl FingertipMapping {
    pub fn new(
        source: Arc<dyn HandKinematics>,
        target: Arc<dyn HandKinematics>,
        params: &FingertipParams,
    ) -> Result<Self, String> {
        if source.reference_points().is_empty() || target.reference_points().is_empty() {
            return Err("both hands need reference points".into());
        }
        if !(params.damping.is_finite() && params.damping >= 0.0) {
            return Err(format!(
                "damping must be finite and >= 0, found {}",
                params.damping
            ));
        }
        let pairs = pair_points(source.as_ref(), target.as_ref(), params.pairs.as_deref())?;
        let np = pairs.len();
        let (nh, nr) = (
            source.reference_points().len(),
            target.reference_points().len(),
        );
        let na = target.n_actuators();
        Ok(Self {
            pairs,
            damping: params.damping,
            p_h: vec![Point3::origin(); nh],
            p_r: vec![Point3::origin(); nr],
            j_r: Mat::zeros(3 * nr, na),
            j_pairs: Mat::zeros(3 * np, na),
            err: vec![0.0; 3 * np],
            dq: vec![0.0; na],
            q_r: vec![0.0; na],
            solver: PseudoInverseSolver::new(3 * np, na).with_groups(3),
            p_h0: vec![Point3::origin(); nh],
            p_r0: vec![Point3::origin(); nr],
            k: 1.0,
            source,
            target,
        })
    }
}

impl MappingStrategy for FingertipMapping {
    fn method(&self) -> &str {
        "fingertip"
    }
    fn reset(&mut self, source: &[f64], target: &[f64]) -> Result<(), MappingError> {
        let herr = |e: synhand_core::HandError| merr(e.to_string());
        self.q_r.copy_from_slice(target);
        self.source
            .reference_positions(source, &mut self.p_h)
            .map_err(herr)?;
        self.target
            .reference_positions(target, &mut self.p_r)
            .map_err(herr)?;
        let sh = min_enclosing_sphere(&self.p_h).ok_or_else(|| merr("no human sphere"))?;
        let sr = min_enclosing_sphere(&self.p_r).ok_or_else(|| merr("no robot sphere"))?;
        if !(sh.radius > 0.0) {
            return Err(merr("the source hand's reference points coincide"));
        }
        self.p_h0.copy_from_slice(&self.p_h);
        self.p_r0.copy_from_slice(&self.p_r);
        self.k = sr.radius / sh.radius;
        Ok(())
    }
    fn map(&mut self, motion: &SourceMotion<'_>, target: &mut [f64]) -> Result<(), MappingError> {
        let herr = |e: synhand_core::HandError| merr(e.to_string());
        self.source
            .reference_positions(motion.posture, &mut self.p_h)
            .map_err(herr)?;
        self.target
            .reference_positions(&self.q_r, &mut self.p_r)
            .map_err(herr)?;
        self.target
            .reference_jacobian(&self.q_r, self.j_r.as_mut())
            .map_err(herr)?;
        for (k, &(i, j)) in self.pairs.iter().enumerate() {
            let want = self.p_r0[j] + (self.p_h[i] - self.p_h0[i]) * self.k;
            let e = want - self.p_r[j];
            for d in 0..3 {
                self.err[3 * k + d] = e[d];
                for c in 0..self.q_r.len() {
                    self.j_pairs[(3 * k + d, c)] = self.j_r[(3 * j + d, c)];
                }
            }
        }
        self.solver
            .solve(
                self.j_pairs.as_ref(),
                &self.err,
                &mut self.dq,
                RankTolerance::Default,
                self.damping,
            )
            .ok_or_else(|| merr("the SVD of J_r failed"))?;
        for ((q, d), a) in self
            .q_r
            .iter_mut()
            .zip(&self.dq)
            .zip(self.target.actuators())
        {
            *q = (*q + d).clamp(a.limits[0], a.limits[1]);
        }
        target.copy_from_slice(&self.q_r);
        Ok(())
    }
    fn commanded(&mut self, command: &[f64]) {
        self.q_r.copy_from_slice(command);
    }
}
