//! The virtual-sphere synergy mapping of HANDS.DVI (Salvietti et al.; Gioioso et al.), §3.
//!
//! At every step, for the paradigmatic (source) hand at `q_h` and the robot (target) hand at
//! `q_r`:
//! 1. the reference points `p_h`, `p_r`, the Jacobians `J_h`, `J_r` (actuator space, so coupled
//!    hands are handled) and the exact minimum enclosing spheres `(o_h, r_h)`, `(o_r, r_r)`;
//! 2. `A_h`, `A_r` (Eq. 5, 10): rows `[I  −S(p_i − o)  (p_i − o)]`, so that
//!    `ṗ = A [ȯ; ω; ṙ]` (Eq. 3–4, 9);
//! 3. the sphere motion of the human hand `[ȯ_h; ω_h; ṙ_h] = A_h^# J_h S_h ż` (Eq. 6);
//! 4. scaled by `K_c = diag(k_sc I₃, I₃, 1)`, `k_sc = r_r / r_h` (Eq. 7–8);
//! 5. imposed on the robot: `q̇_r = J_r^# A_r K_c A_h^# J_h S_h ż`, i.e.
//!    `S_r = J_r^# A_r K_c A_h^# J_h S_h` (Eq. 12–13);
//! 6. joint limits: joints that would leave their range within the step are saturated (moved
//!    exactly to the limit) and the remaining joints re-solved for the rest of the motion, until
//!    no new joint saturates;
//! 7. `q_r ← q_r + q̇_r Δt`.
//!
//! Everything is recomputed at every step from the current postures (SynGrasp's own example keeps
//! the first step's Jacobian; this does not).
//!
//! **Pseudo-inverses** use the SVD. Singular values at or below the rank tolerance count as zero;
//! by default that is Octave's `max(rows, cols) · σ_max · ε` (so results match `pinv`), and it
//! can be set relative or absolute (`rank_tolerance = { relative = 1e-6 }`). With `damping = λ`
//! (metres per radian), `J_r^#` becomes the damped least-squares inverse
//! `V diag(σ/(σ² + λ²)) Uᵀ`, which bounds joint speeds near singular configurations.
//!
//! **Frames.** Sphere motions are expressed in each hand's base frame, so the result depends on
//! how the two frames are aligned. By default each model keeps its own frame (the paradigmatic
//! hand: fingers along +y, palm facing −z); align a robot with the `base = { xyz, rpy }` field of
//! its hand section.

use crate::sphere::{min_enclosing_sphere_ordered, Sphere};
use faer::{Mat, MatMut, MatRef};
use nalgebra::Point3;
use std::sync::Arc;
use synhand_core::error::MappingError;
use synhand_core::linalg::{PseudoInverseSolver, RankTolerance};
use synhand_core::{HandKinematics, MappingStrategy, SourceMotion};

/// Parameters of the `virtual-sphere` mapping.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Default,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(deny_unknown_fields)]
pub struct VirtualSphereParams {
    /// Rank tolerance of every pseudo-inverse.
    #[serde(default)]
    pub rank_tolerance: RankTolerance,
    /// Damping λ of `J_r^#` (0: the plain pseudo-inverse).
    #[serde(default)]
    pub damping: f64,
}

/// The spheres, scale and sphere motions of one step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SphereState {
    pub human: Sphere,
    pub robot: Sphere,
    /// `k_sc = r_r / r_h`.
    pub k_sc: f64,
    /// `[ȯ_h; ω_h; ṙ_h]`.
    pub human_motion: [f64; 7],
    /// `K_c [ȯ_h; ω_h; ṙ_h]`, the motion asked of the robot's sphere.
    pub robot_motion: [f64; 7],
}

fn merr(m: impl Into<String>) -> MappingError {
    MappingError::Invalid {
        mapping: "virtual-sphere".into(),
        message: m.into(),
    }
}

/// `A` of Eq. 5 / 10 for `points` about `center`.
pub fn fill_a(points: &[Point3<f64>], center: &Point3<f64>, mut a: faer::MatMut<'_, f64>) {
    a.fill(0.0);
    for (i, p) in points.iter().enumerate() {
        let d = p - center;
        let r = 3 * i;
        for k in 0..3 {
            a[(r + k, k)] = 1.0;
            a[(r + k, 6)] = d[k];
        }
        // −S(d): ω ↦ −d × ω = ω × d
        a[(r, 4)] = d.z;
        a[(r, 5)] = -d.y;
        a[(r + 1, 3)] = -d.z;
        a[(r + 1, 5)] = d.x;
        a[(r + 2, 3)] = d.y;
        a[(r + 2, 4)] = -d.x;
    }
}

/// The normal equations of Eq. 6 in closed form: `G = AᵀA` (row-major 7 × 7, both triangles)
/// and `Aᵀv` for `A` of Eq. 5 about `center`: about 50 flops a point, where forming them from
/// `A` takes 28 dot products of length `3n`. With `d_i = p_i − o` and `A_i = [I  −S(d_i)  d_i]`:
/// `G = Σ A_iᵀA_i = [[n I, −S(D), D], [S(D), Σ(|d_i|² I − d_i d_iᵀ), 0], [Dᵀ, 0, Σ|d_i|²]]`
/// (`D = Σ d_i`; the `ω`–`ṙ` block vanishes since `S(d) d = 0`) and
/// `Aᵀv = [Σ v_i; Σ d_i × v_i; Σ d_i · v_i]`.
pub fn sphere_normal_equations(
    points: &[Point3<f64>],
    center: &Point3<f64>,
    v: &[f64],
    gram: &mut [f64; 49],
    atv: &mut [f64; 7],
) {
    use nalgebra::{Matrix3, Vector3};
    let (mut sum_d, mut sum_v, mut sum_dxv) =
        (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
    let (mut inertia, mut sum_dd, mut sum_dv) = (Matrix3::zeros(), 0.0, 0.0);
    for (p, vi) in points.iter().zip(v.chunks_exact(3)) {
        let d = p - center;
        let vi = Vector3::new(vi[0], vi[1], vi[2]);
        let dd = d.norm_squared();
        sum_d += d;
        sum_v += vi;
        sum_dxv += d.cross(&vi);
        inertia += Matrix3::from_diagonal_element(dd) - d * d.transpose();
        sum_dd += dd;
        sum_dv += d.dot(&vi);
    }
    let n = points.len() as f64;
    gram.fill(0.0);
    // S(D) = [[0, −D_z, D_y], [D_z, 0, −D_x], [−D_y, D_x, 0]]
    let s = Matrix3::new(
        0.0, -sum_d.z, sum_d.y, sum_d.z, 0.0, -sum_d.x, -sum_d.y, sum_d.x, 0.0,
    );
    for r in 0..3 {
        gram[r * 7 + r] = n;
        gram[r * 7 + 6] = sum_d[r];
        gram[6 * 7 + r] = sum_d[r];
        for c in 0..3 {
            gram[r * 7 + 3 + c] = -s[(r, c)];
            gram[(3 + r) * 7 + c] = s[(r, c)];
            gram[(3 + r) * 7 + 3 + c] = inertia[(r, c)];
        }
    }
    gram[48] = sum_dd;
    atv[..3].copy_from_slice(sum_v.as_slice());
    atv[3..6].copy_from_slice(sum_dxv.as_slice());
    atv[6] = sum_dv;
}

/// `y = M x` over the contiguous columns of `M`.
#[inline]
fn mat_vec(m: &Mat<f64>, x: &[f64], y: &mut [f64]) {
    y.fill(0.0);
    for (c, xc) in x.iter().enumerate() {
        if *xc == 0.0 {
            continue;
        }
        for (yr, mv) in y.iter_mut().zip(m.col_as_slice(c)) {
            *yr += mv * xc;
        }
    }
}

/// The buffers and solvers for one pair of hands: everything a step needs, allocated once.
pub struct SphereMap {
    pub source: Arc<dyn HandKinematics>,
    pub target: Arc<dyn HandKinematics>,
    pub params: VirtualSphereParams,
    p_h: Vec<Point3<f64>>,
    p_r: Vec<Point3<f64>>,
    j_h: Mat<f64>,
    j_r: Mat<f64>,
    j_masked: Mat<f64>,
    a_h: Mat<f64>,
    a_r: Mat<f64>,
    pinv_ah: PseudoInverseSolver,
    pinv_jr: PseudoInverseSolver,
    v_h: Vec<f64>,
    v_r: Vec<f64>,
    rhs: Vec<f64>,
    qdot_free: Vec<f64>,
    saturated: Vec<bool>,
    /// Welzl's point orders, kept between steps (the last support first).
    order_h: Vec<usize>,
    order_r: Vec<usize>,
}

impl SphereMap {
    /// Buffers for mapping `source` onto `target`; both need reference points.
    pub fn new(
        source: Arc<dyn HandKinematics>,
        target: Arc<dyn HandKinematics>,
        params: VirtualSphereParams,
    ) -> Result<Self, String> {
        let nh = source.reference_points().len();
        let nr = target.reference_points().len();
        for (h, n) in [(&source, nh), (&target, nr)] {
            if n == 0 {
                return Err(format!("hand `{}` has no reference points; the virtual sphere needs some (fingertips by default)", h.name()));
            }
            if n > crate::sphere::MAX_POINTS {
                return Err(format!(
                    "hand `{}` has {n} reference points; at most {} are supported",
                    h.name(),
                    crate::sphere::MAX_POINTS
                ));
            }
        }
        if !(params.damping.is_finite() && params.damping >= 0.0) {
            return Err(format!(
                "damping must be a finite value >= 0, found {}",
                params.damping
            ));
        }
        let (na_h, na_r) = (source.n_actuators(), target.n_actuators());
        Ok(Self {
            p_h: vec![Point3::origin(); nh],
            p_r: vec![Point3::origin(); nr],
            j_h: Mat::zeros(3 * nh, na_h),
            j_r: Mat::zeros(3 * nr, na_r),
            j_masked: Mat::zeros(3 * nr, na_r),
            a_h: Mat::zeros(3 * nh, 7),
            a_r: Mat::zeros(3 * nr, 7),
            pinv_ah: PseudoInverseSolver::new(3 * nh, 7),
            // a fingertip's three rows are one group: its finger's joints touch no other
            pinv_jr: PseudoInverseSolver::new(3 * nr, na_r).with_groups(3),
            v_h: vec![0.0; 3 * nh],
            v_r: vec![0.0; 3 * nr],
            rhs: vec![0.0; 3 * nr],
            qdot_free: vec![0.0; na_r],
            saturated: vec![false; na_r],
            order_h: (0..nh).collect(),
            order_r: (0..nr).collect(),
            source,
            target,
            params,
        })
    }

    /// The spheres and `A` matrices at `(q_h, q_r)`, and the human sphere motion for `q̇_h`.
    /// Fills `v_r` with the robot reference-point velocity `A_r K_c A_h^# J_h q̇_h`.
    fn prepare(
        &mut self,
        q_h: &[f64],
        qdot_h: &[f64],
        q_r: &[f64],
    ) -> Result<SphereState, MappingError> {
        let herr = |e: synhand_core::HandError| merr(e.to_string());
        self.source
            .reference_kinematics(q_h, &mut self.p_h, self.j_h.as_mut())
            .map_err(herr)?;
        self.target
            .reference_kinematics(q_r, &mut self.p_r, self.j_r.as_mut())
            .map_err(herr)?;
        let sh = min_enclosing_sphere_ordered(&self.p_h, &mut self.order_h)
            .ok_or_else(|| merr("no human sphere"))?;
        let sr = min_enclosing_sphere_ordered(&self.p_r, &mut self.order_r)
            .ok_or_else(|| merr("no robot sphere"))?;
        if !(sh.radius > 0.0) {
            return Err(merr(
                "the source hand's reference points coincide: its virtual sphere has radius 0",
            ));
        }
        let k_sc = sr.radius / sh.radius;
        fill_a(&self.p_h, &sh.center, self.a_h.as_mut());
        fill_a(&self.p_r, &sr.center, self.a_r.as_mut());
        // v_h = J_h q̇_h
        mat_vec(&self.j_h, qdot_h, &mut self.v_h);
        // [ȯ_h; ω_h; ṙ_h] = A_h^# v_h (Eq. 6); with three points or more A_h is tall, and its
        // normal equations are formed in closed form
        let mut xh = [0.0; 7];
        let tol = self.params.rank_tolerance;
        let solved = if self.p_h.len() >= 3 {
            let (mut gram, mut atv) = ([0.0; 49], [0.0; 7]);
            sphere_normal_equations(&self.p_h, &sh.center, &self.v_h, &mut gram, &mut atv);
            self.pinv_ah.solve_tall_with_gram(
                self.a_h.as_ref(),
                &self.v_h,
                &gram,
                &atv,
                &mut xh,
                tol,
                0.0,
            )
        } else {
            self.pinv_ah
                .solve(self.a_h.as_ref(), &self.v_h, &mut xh, tol, 0.0)
        };
        solved.ok_or_else(|| merr("the SVD of A_h failed"))?;
        let mut xr = xh;
        for v in xr.iter_mut().take(3) {
            *v *= k_sc;
        }
        mat_vec(&self.a_r, &xr, &mut self.v_r);
        Ok(SphereState {
            human: sh,
            robot: sr,
            k_sc,
            human_motion: xh,
            robot_motion: xr,
        })
    }

    /// One velocity-level step: writes `q̇_r` for source velocity `q̇_h` with the hands at
    /// `(q_h, q_r)`. With `dt = Some(Δt)`, joints that would leave their limits within `Δt`
    /// saturate and the others are re-solved (see the module docs); `None` ignores limits.
    pub fn velocity(
        &mut self,
        q_h: &[f64],
        qdot_h: &[f64],
        q_r: &[f64],
        dt: Option<f64>,
        qdot_r: &mut [f64],
    ) -> Result<SphereState, MappingError> {
        let state = self.prepare(q_h, qdot_h, q_r)?;
        let n = qdot_r.len();
        self.saturated.iter_mut().for_each(|s| *s = false);
        qdot_r.fill(0.0);
        let tol = self.params.rank_tolerance;
        let damping = self.params.damping;
        let acts = self.target.actuators();
        for round in 0..=n {
            if round == 0 {
                // nothing saturated yet: solve with J_r itself
                self.pinv_jr
                    .solve(
                        self.j_r.as_ref(),
                        &self.v_r,
                        &mut self.qdot_free,
                        tol,
                        damping,
                    )
                    .ok_or_else(|| merr("the SVD of J_r failed"))?;
            } else {
                // rhs = v_r − J_r[:, sat] q̇_sat ; J_masked = J_r with saturated columns zeroed
                self.rhs.copy_from_slice(&self.v_r);
                for c in 0..n {
                    let src = self.j_r.col_as_slice(c);
                    let dst = self.j_masked.col_as_slice_mut(c);
                    if self.saturated[c] {
                        for (r, v) in self.rhs.iter_mut().zip(src) {
                            *r -= v * qdot_r[c];
                        }
                        dst.fill(0.0);
                    } else {
                        dst.copy_from_slice(src);
                    }
                }
                self.pinv_jr
                    .solve(
                        self.j_masked.as_ref(),
                        &self.rhs,
                        &mut self.qdot_free,
                        tol,
                        damping,
                    )
                    .ok_or_else(|| merr("the SVD of J_r failed"))?;
            }
            let mut new_sat = false;
            for c in 0..n {
                if self.saturated[c] {
                    continue;
                }
                qdot_r[c] = self.qdot_free[c];
                if let Some(dt) = dt {
                    let next = q_r[c] + qdot_r[c] * dt;
                    let [lo, hi] = acts[c].limits;
                    if next > hi || next < lo {
                        let lim = if next > hi { hi } else { lo };
                        qdot_r[c] = (lim - q_r[c]) / dt;
                        self.saturated[c] = true;
                        new_sat = true;
                    }
                }
            }
            if !new_sat {
                break;
            }
        }
        Ok(state)
    }

    /// `S_r = J_r^# A_r K_c A_h^# J_h S_h` (Eq. 13) at `(q_h, q_r)`, without joint limits
    /// (`n_qr × n_z`), with the step's spheres. Allocates the result.
    pub fn synergy_matrix(
        &mut self,
        q_h: &[f64],
        s_h: MatRef<'_, f64>,
        q_r: &[f64],
    ) -> Result<(Mat<f64>, SphereState), MappingError> {
        let nz = s_h.ncols();
        let mut out = Mat::zeros(self.target.n_actuators(), nz);
        let mut col = vec![0.0; self.target.n_actuators()];
        let mut state = None;
        for k in 0..nz {
            let qdot_h: Vec<f64> = (0..s_h.nrows()).map(|r| s_h[(r, k)]).collect();
            state = Some(self.velocity(q_h, &qdot_h, q_r, None, &mut col)?);
            for (r, v) in col.iter().enumerate() {
                out[(r, k)] = *v;
            }
        }
        let state = match state {
            Some(s) => s,
            None => self.prepare(q_h, &vec![0.0; s_h.nrows()], q_r)?,
        };
        Ok((out, state))
    }

    /// How many pseudo-inverse solves fell back to the SVD (`A_h^#`, `J_r^#`).
    pub fn svd_solves(&self) -> (usize, usize) {
        (self.pinv_ah.svd_solves, self.pinv_jr.svd_solves)
    }

    /// The robot's reference points at the last step.
    pub fn robot_points(&self) -> &[Point3<f64>] {
        &self.p_r
    }
    /// The human reference points at the last step.
    pub fn human_points(&self) -> &[Point3<f64>] {
        &self.p_h
    }
}

/// The `virtual-sphere` mapping strategy.
pub struct VirtualSphereMapping {
    map: SphereMap,
    q_r: Vec<f64>,
    qdot_h: Vec<f64>,
    qdot_r: Vec<f64>,
    last: Option<SphereState>,
}

impl VirtualSphereMapping {
    pub fn new(map: SphereMap) -> Self {
        let (nh, nr) = (map.source.n_actuators(), map.target.n_actuators());
        Self {
            map,
            q_r: vec![0.0; nr],
            qdot_h: vec![0.0; nh],
            qdot_r: vec![0.0; nr],
            last: None,
        }
    }
    /// Spheres and scale of the last step.
    pub fn last_state(&self) -> Option<&SphereState> {
        self.last.as_ref()
    }
}

impl MappingStrategy for VirtualSphereMapping {
    fn method(&self) -> &str {
        "virtual-sphere"
    }
    fn needs_synergy_matrix(&self) -> bool {
        true
    }
    fn reset(&mut self, _source: &[f64], target: &[f64]) -> Result<(), MappingError> {
        if target.len() != self.q_r.len() {
            return Err(MappingError::Dimension {
                mapping: "virtual-sphere".into(),
                what: "initial target posture",
                got: target.len(),
                expected: self.q_r.len(),
            });
        }
        self.q_r.copy_from_slice(target);
        Ok(())
    }
    fn map(&mut self, motion: &SourceMotion<'_>, target: &mut [f64]) -> Result<(), MappingError> {
        // q̇_h = S_h ż (Eq. 1)
        let s = motion.synergy_matrix;
        self.qdot_h.fill(0.0);
        for (c, zc) in motion.z_velocity.iter().enumerate() {
            if *zc == 0.0 {
                continue;
            }
            match s.col(c).try_as_col_major() {
                Some(col) => {
                    for (q, v) in self.qdot_h.iter_mut().zip(col.as_slice()) {
                        *q += v * zc;
                    }
                }
                None => {
                    for (r, q) in self.qdot_h.iter_mut().enumerate() {
                        *q += s[(r, c)] * zc;
                    }
                }
            }
        }
        let st = self.map.velocity(
            motion.posture,
            &self.qdot_h,
            &self.q_r,
            Some(motion.dt),
            &mut self.qdot_r,
        )?;
        self.last = Some(st);
        for (q, v) in self.q_r.iter_mut().zip(&self.qdot_r) {
            *q += v * motion.dt;
        }
        target.copy_from_slice(&self.q_r);
        Ok(())
    }
    fn commanded(&mut self, command: &[f64]) {
        self.q_r.copy_from_slice(command);
    }
    /// The last step's [`SphereState`]: the human's and the robot's virtual spheres (each in its
    /// hand's base frame), `k_sc` and the two sphere motions.
    fn inspect(&self) -> Option<serde_json::Value> {
        self.last
            .as_ref()
            .and_then(|s| serde_json::to_value(s).ok())
    }
    /// Column `c` of `S_r` is the robot's joint velocity for `q̇_h = S_h e_c` at the current
    /// postures: the sphere map is linear in `q̇_h` (Eq. 1–10) when no joint limit saturates it.
    fn target_synergy_matrix(
        &mut self,
        source_posture: &[f64],
        s_h: MatRef<'_, f64>,
        mut s_r: MatMut<'_, f64>,
    ) -> Result<bool, MappingError> {
        if s_r.nrows() != self.q_r.len() || s_h.nrows() != self.qdot_h.len() {
            return Err(MappingError::Dimension {
                mapping: "virtual-sphere".into(),
                what: "synergy matrix rows (target, source)",
                got: s_r.nrows(),
                expected: self.q_r.len(),
            });
        }
        let mut qdot_h = vec![0.0; s_h.nrows()];
        let mut column = vec![0.0; self.q_r.len()];
        for c in 0..s_h.ncols() {
            for (r, q) in qdot_h.iter_mut().enumerate() {
                *q = s_h[(r, c)];
            }
            self.map
                .velocity(source_posture, &qdot_h, &self.q_r, None, &mut column)?;
            for (r, v) in column.iter().enumerate() {
                s_r[(r, c)] = *v;
            }
        }
        Ok(true)
    }
}

/// Which robot reference point follows which human reference point (fingertip mapping).
pub fn pair_points(
    source: &dyn HandKinematics,
    target: &dyn HandKinematics,
    pairs: Option<&[[String; 2]]>,
) -> Result<Vec<(usize, usize)>, String> {
    let sn: Vec<&str> = source
        .reference_points()
        .iter()
        .map(|r| r.name.as_str())
        .collect();
    let tn: Vec<&str> = target
        .reference_points()
        .iter()
        .map(|r| r.name.as_str())
        .collect();
    if let Some(p) = pairs {
        return p
            .iter()
            .map(|[a, b]| {
                let i = sn.iter().position(|x| x == a).ok_or_else(|| {
                    format!(
                        "`{a}` is not a reference point of `{}` ({sn:?})",
                        source.name()
                    )
                })?;
                let j = tn.iter().position(|x| x == b).ok_or_else(|| {
                    format!(
                        "`{b}` is not a reference point of `{}` ({tn:?})",
                        target.name()
                    )
                })?;
                Ok((i, j))
            })
            .collect();
    }
    let by_name: Vec<(usize, usize)> = tn
        .iter()
        .enumerate()
        .filter_map(|(j, t)| sn.iter().position(|s| s == t).map(|i| (i, j)))
        .collect();
    if by_name.len() == tn.len() {
        return Ok(by_name);
    }
    if sn.len() == tn.len() {
        return Ok((0..sn.len()).map(|i| (i, i)).collect());
    }
    Err(format!(
        "cannot pair the reference points of `{}` {sn:?} with those of `{}` {tn:?} by name or by count; give `pairs = [[\"human\", \"robot\"], ...]`",
        source.name(),
        target.name()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use synhand_core::linalg::PseudoInverseSolver;

    /// The closed-form normal equations equal `AᵀA` and `Aᵀv` of [`fill_a`]'s `A`, and the
    /// sphere motion solved from them equals the generic solve's and the SVD's.
    #[test]
    fn closed_form_normal_equations_of_eq_6_match_the_matrix() {
        let points: Vec<Point3<f64>> = (0..5)
            .map(|i| {
                let t = i as f64;
                Point3::new(
                    0.03 * t.cos() + 0.01,
                    0.09 + 0.01 * t,
                    0.02 * (1.3 * t).sin(),
                )
            })
            .collect();
        let center = Point3::new(0.012, 0.1, -0.004);
        let v: Vec<f64> = (0..15).map(|i| (0.7 * i as f64).sin()).collect();
        let mut a = Mat::zeros(15, 7);
        fill_a(&points, &center, a.as_mut());
        let (mut gram, mut atv) = ([0.0; 49], [0.0; 7]);
        sphere_normal_equations(&points, &center, &v, &mut gram, &mut atv);
        for r in 0..7 {
            for c in 0..7 {
                let want: f64 = (0..15).map(|i| a[(i, r)] * a[(i, c)]).sum();
                assert!((gram[r * 7 + c] - want).abs() < 1e-15, "G[{r},{c}]");
            }
            let want: f64 = (0..15).map(|i| a[(i, r)] * v[i]).sum();
            assert!((atv[r] - want).abs() < 1e-15, "Aᵀv[{r}]");
        }
        let tol = RankTolerance::Default;
        let mut s = PseudoInverseSolver::new(15, 7);
        let (mut x1, mut x2, mut x3) = ([0.0; 7], [0.0; 7], [0.0; 7]);
        s.solve_tall_with_gram(a.as_ref(), &v, &gram, &atv, &mut x1, tol, 0.0)
            .unwrap();
        s.solve(a.as_ref(), &v, &mut x2, tol, 0.0).unwrap();
        assert_eq!(s.svd_solves, 0);
        s.solve_svd(a.as_ref(), &v, &mut x3, tol, 0.0).unwrap();
        for i in 0..7 {
            assert!((x1[i] - x2[i]).abs() < 1e-12 * (1.0 + x2[i].abs()));
            assert!((x1[i] - x3[i]).abs() < 1e-10 * (1.0 + x3[i].abs()));
        }
        // collinear points: A has rank 6 (no rotation about the line), the SVD path answers
        let line: Vec<Point3<f64>> = (0..4)
            .map(|i| Point3::new(0.0, 0.02 * i as f64, 0.0))
            .collect();
        let mut a = Mat::zeros(12, 7);
        fill_a(&line, &center, a.as_mut());
        sphere_normal_equations(&line, &center, &v[..12], &mut gram, &mut atv);
        let mut s = PseudoInverseSolver::new(12, 7);
        let r = s.solve_tall_with_gram(a.as_ref(), &v[..12], &gram, &atv, &mut x1, tol, 0.0);
        assert_eq!((r, s.svd_solves), (Some(6), 1));
    }
}
