//! The squeeze: from a contact posture to a grasp that holds.
//!
//! After the fingers reach contact, a change of the synergy reference `Δz_r` (or of the joint
//! references, `S = I`) beyond the contact posture presses them on: by the quasi-static model
//! ([`QuasiStatic`]) the contact forces under an external wrench `w_k` are
//!
//! `λ_k(Δz_r) = E Δz_r + λ_g + Λ_w w_k`,
//!
//! with `E Δz_r` in the controllable internal forces, `λ_g` what the remaining gaps give and
//! `Λ_w w_k` the forces that resist the wrench through the grasp's compliance. Every `λ_k`
//! balances its `w_k` by construction (`G λ_k + w_k = 0`). The squeeze is the `Δz_r` for which,
//! for **every** wrench of the set at once:
//!
//! - each contact presses with at least `min_normal_force`;
//! - each contact force lies inside its friction cone shrunk by the margin, `‖f_t‖ ≤ (1 − m) μ f_n`
//!   (the exact circular cone, a second-order cone constraint), and a soft finger's torsion within
//!   `(1 − m) γ f_n`;
//! - each joint torque `τ = Jᵀ λ_k` within the actuator's effort limit times `t`,
//!
//! and the squeezed reference stays within the joint limits, and `t`, the largest torque as a
//! fraction of its limit, is smallest (plus [`FORCE_WEIGHT`] times the mean normal force, so
//! that of the least-effort squeezes one that presses no harder than it must is chosen). That is the
//! "least-effort" choice of internal forces of Gabiccini et al. ("On the role of hand synergies
//! in the optimal choice of grasping forces", Auton. Robots 31, 2011) posed with linearised cones
//! as a linear programme (their §4 minimises a smooth cost of the distance from the cone
//! boundaries by gradient flow; we minimise the worst normalised effort instead, which makes the
//! effort limits a hard bound), a second-order cone programme solved by Clarabel's
//! interior-point method. With no effort limit known it minimises the sum of normal forces
//! instead.
//!
//! The grasp **holds** when the programme is feasible with `t ≤ 1`. When it is not, no squeeze that the
//! synergies can express holds the object on this hand: a device-independent verdict.

use crate::contacts::Contact;
use crate::matrices::{blocks, normal_force, tangential_force};
use crate::quasistatic::QuasiStatic;
use crate::{linalg, GraspError};
use faer::{Mat, MatRef};
use nalgebra::Vector3;
use serde::Serialize;
use synhand_core::grasp::ContactModel;

/// What the squeeze must achieve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SqueezeProblem {
    /// The external wrenches on the object, `[f; m]` (N, N·m about the object centre).
    pub wrenches: Vec<[f64; 6]>,
    pub friction: f64,
    pub friction_margin: f64,
    pub min_normal_force: f64,
    pub torsional_friction: f64,
    /// Per actuator, its effort limit (N·m or N), where known.
    pub efforts: Vec<Option<f64>>,
    /// The contact posture and the actuators' limits: the squeezed reference `q + S Δz_r`
    /// stays within them (empty: no bound).
    pub posture: Vec<f64>,
    pub limits: Vec<[f64; 2]>,
}

/// The weight of the mean normal force (per newton) beside the effort ratio in the objective:
/// among the squeezes of least effort, one that presses no harder than it must.
pub const FORCE_WEIGHT: f64 = 1e-3;

/// The weight of a `mass` along ±x, ±y, ±z times `safety_factor`, as wrenches about the
/// object's centre of mass (taken at the object centre).
pub fn weight_wrenches(mass: f64, gravity: f64, safety_factor: f64) -> Vec<[f64; 6]> {
    let f = mass * gravity * safety_factor;
    let mut out = Vec::with_capacity(6);
    for a in 0..3 {
        for s in [1.0, -1.0] {
            let mut w = [0.0; 6];
            w[a] = s * f;
            out.push(w);
        }
    }
    out
}

/// One contact's force under one wrench.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactForce {
    pub link: String,
    /// N.
    pub normal: f64,
    /// N.
    pub tangential: f64,
    /// `‖f_t‖ / (μ f_n)`: under 1 inside the cone; at most `1 − margin` in a squeeze (up to the
    /// interior-point solver's tolerance, 1e-8 relative).
    pub friction_use: f64,
    /// The soft finger's torsional moment, N·m.
    pub torsion: Option<f64>,
}

/// The predicted forces under one wrench.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WrenchCase {
    pub wrench: [f64; 6],
    pub contacts: Vec<ContactForce>,
    /// Joint torques `Jᵀ λ`, per actuator.
    pub torques: Vec<f64>,
    /// `‖G λ + w‖`, N (N·m): the balance, zero up to rounding.
    pub balance_residual: f64,
}

/// The squeeze found, or why there is none.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Squeeze {
    /// Whether the grasp holds every wrench with this squeeze.
    pub holds: bool,
    /// Why not, when it does not.
    pub reason: Option<String>,
    /// `Δz_r` (synergy coordinates, or actuators for a joint squeeze).
    pub dz_r: Vec<f64>,
    /// The reference change it commands, `S Δz_r`, per actuator.
    pub dq_r: Vec<f64>,
    /// The largest joint torque as a fraction of its effort limit (over all wrenches).
    pub effort_ratio: Option<f64>,
    /// The smallest friction margin left, `1 − ‖f_t‖/(μ f_n)`, over all contacts and wrenches.
    pub friction_margin: f64,
    pub cases: Vec<WrenchCase>,
}

/// Rows `A v + s = b` of the conic programme, `v = [Δz_r; t]`, in one cone after another.
struct Conic {
    cols: usize,
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    cones: Vec<clarabel::solver::SupportedConeT<f64>>,
}

impl Conic {
    /// `s = b − A v` must lie in `cone`. Rows are scaled to a largest coefficient of 1 (a
    /// nonnegative cone's each on its own, a second-order cone's together, which keeps the
    /// cone); entries below 1e-10 of that are rounding residue and dropped.
    fn push(&mut self, rows: Vec<(Vec<f64>, f64)>, cone: clarabel::solver::SupportedConeT<f64>) {
        let joint = matches!(cone, clarabel::solver::SupportedConeT::SecondOrderConeT(_));
        let max_of = |a: &[f64]| a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let together = rows.iter().map(|(a, _)| max_of(a)).fold(0.0f64, f64::max);
        for (mut a, mut b) in rows {
            let big = if joint { together } else { max_of(&a) };
            let scale = if big > 1e-10 { big } else { 1.0 };
            for v in a.iter_mut() {
                *v = if v.abs() > 1e-10 * big {
                    *v / scale
                } else {
                    0.0
                };
            }
            b /= scale;
            self.a.push(a);
            self.b.push(b);
        }
        self.cones.push(cone);
    }

    fn matrix(&self) -> clarabel::algebra::CscMatrix<f64> {
        let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
        for c in 0..self.cols {
            for (r, row) in self.a.iter().enumerate() {
                if row[c] != 0.0 {
                    rowval.push(r);
                    nzval.push(row[c]);
                }
            }
            colptr.push(rowval.len());
        }
        clarabel::algebra::CscMatrix::new(self.a.len(), self.cols, colptr, rowval, nzval)
    }
}

impl Squeeze {
    /// The smallest and largest normal force over contacts and wrenches, N (`[0, 0]` without
    /// cases).
    pub fn normal_force_range(&self) -> [f64; 2] {
        let mut nf = [f64::INFINITY, f64::NEG_INFINITY];
        for c in &self.cases {
            for f in &c.contacts {
                nf[0] = nf[0].min(f.normal);
                nf[1] = nf[1].max(f.normal);
            }
        }
        if self.cases.is_empty() {
            [0.0; 2]
        } else {
            nf
        }
    }

    /// No squeeze, and why.
    pub fn refused(reason: String) -> Self {
        Squeeze {
            holds: false,
            reason: Some(reason),
            dz_r: vec![],
            dq_r: vec![],
            effort_ratio: None,
            friction_margin: 0.0,
            cases: vec![],
        }
    }
}

/// Finds the squeeze (see the module docs).
///
/// The contact forces depend on `Δz_r` only through its part in the row space of `E`
/// (`rank E ≤ 6 n_c − 6` directions; the rest moves the hand and the object without changing a
/// force), so the programme is first solved over that row space alone and without the joint
/// limits: a relaxation with fewer variables, whose least-norm answer `Δz_r = V_r x` is also
/// optimal for the whole programme when it keeps the joints within their limits. Only when it
/// does not is the whole programme (every `Δz_r`, the limits) solved; where that has no
/// solution the relaxation's tells whether the limits or the friction cones stop the grasp.
pub fn squeeze(
    qs: &QuasiStatic,
    contacts: &[Contact],
    gap: &[f64],
    p: &SqueezeProblem,
) -> Result<Squeeze, GraspError> {
    let relaxed = solve(qs, contacts, gap, p, qs.force_row_space(), false)?;
    let feasible = |s: &Squeeze| s.holds || s.effort_ratio.is_some();
    if !feasible(&relaxed) || p.limits.is_empty() || within_limits(&relaxed.dq_r, p) {
        return Ok(relaxed);
    }
    let nz = qs.s.ncols();
    let s = solve(
        qs,
        contacts,
        gap,
        p,
        Mat::<f64>::identity(nz, nz).as_ref(),
        true,
    )?;
    if feasible(&s) {
        return Ok(s);
    }
    let mut s = s;
    s.reason = Some(format!(
        "every squeeze that keeps the contact forces inside their friction cones (μ = {}, margin {}) would command joints past their limits{}: this grasp cannot hold this object on this hand",
        p.friction,
        p.friction_margin,
        match relaxed.effort_ratio {
            Some(r) => format!(" (without the limits, {:.2}× the effort limit)", r),
            None => String::new(),
        }
    ));
    Ok(s)
}

/// Whether the squeezed reference `q + Δq_r` stays within the actuators' limits.
fn within_limits(dq_r: &[f64], p: &SqueezeProblem) -> bool {
    p.limits
        .iter()
        .zip(&p.posture)
        .zip(dq_r)
        .all(|((lim, q), dq)| q + dq >= lim[0] && q + dq <= lim[1])
}

/// The programme over `Δz_r = B x` (`basis`: `n_z × m`), with the joint limits or without.
fn solve(
    qs: &QuasiStatic,
    contacts: &[Contact],
    gap: &[f64],
    p: &SqueezeProblem,
    basis: MatRef<'_, f64>,
    with_limits: bool,
) -> Result<Squeeze, GraspError> {
    use clarabel::solver::{
        DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    };
    let nz = basis.ncols();
    let nq = qs.j.ncols();
    let n = nz + 1; // x, then t
    let e_b = &qs.e * basis;
    let e = e_b.as_ref();
    let jt = qs.j.transpose();
    let jte = jt * e;
    let s_b = &qs.s * basis;
    let lw = qs.wrench_map();
    let lg = qs.gap_forces(gap);
    let bounded = p.efforts.iter().any(|e| e.is_some());
    // The programme is posed a hair inside the constraints (1e-6 relative, 1e-6 N) so that the
    // interior-point solution, accurate to its tolerances, satisfies the constraints as stated.
    const INSIDE: f64 = 1.0 - 1e-6;
    let mu = INSIDE * (1.0 - p.friction_margin) * p.friction;
    let gamma = INSIDE * (1.0 - p.friction_margin) * p.torsional_friction;
    let f_min = p.min_normal_force + 1e-6;
    let blk = blocks(contacts);
    // A component combination `Σ s_k λ_k` as (coefficients on v, constant).
    let comb = |coef: &[(usize, f64)], l0: &[f64]| -> (Vec<f64>, f64) {
        let mut a = vec![0.0; n];
        let mut c = 0.0;
        for &(k, s) in coef {
            for (col, v) in a.iter_mut().take(nz).enumerate() {
                *v += s * e[(k, col)];
            }
            c += s * l0[k];
        }
        (a, c)
    };
    let neg = |(a, c): (Vec<f64>, f64)| -> (Vec<f64>, f64) { (a.iter().map(|v| -v).collect(), c) };
    let mut conic = Conic {
        cols: n,
        a: vec![],
        b: vec![],
        cones: vec![],
    };
    let mut objective = vec![0.0; n];
    if bounded {
        objective[nz] = 1.0;
    }
    // The mean normal force's weight (every case, every contact): the sole objective without
    // effort limits.
    let force_weight = if bounded {
        FORCE_WEIGHT / (p.wrenches.len() * contacts.len()).max(1) as f64
    } else {
        1.0
    };
    // Joint limits on the squeezed reference: lo − q ≤ S B x ≤ hi − q.
    if with_limits && !p.limits.is_empty() {
        let mut rows = Vec::new();
        for (a, lim) in p.limits.iter().enumerate().take(nq) {
            let sa: Vec<f64> = (0..nz).map(|c| s_b[(a, c)]).collect();
            if sa.iter().all(|v| *v == 0.0) {
                continue;
            }
            let q = p.posture[a];
            let mut up = sa.clone();
            up.push(0.0);
            if lim[1].is_finite() {
                rows.push((up.clone(), lim[1] - q));
            }
            if lim[0].is_finite() {
                rows.push((up.iter().map(|v| -v).collect(), q - lim[0]));
            }
        }
        let k = rows.len();
        if k > 0 {
            conic.push(rows, NonnegativeConeT(k));
        }
    }
    // t ≥ 0
    let mut tr = vec![0.0; n];
    tr[nz] = -1.0;
    conic.push(vec![(tr, 0.0)], NonnegativeConeT(1));
    // The rows that bound a contact's normal force or torsion and a joint's torque have the
    // same coefficients under every wrench (the wrench only moves their constant), so each is
    // posed once with its tightest constant over the wrenches: an exact reduction (the
    // benchmark's grasp, 6 wrenches: 176 rows instead of 401 with the joint limits, 136 in the
    // relaxation). Only the friction cones differ per wrench.
    let mut nonneg: Vec<(Vec<f64>, f64)> = Vec::new();
    for (k, w) in p.wrenches.iter().enumerate() {
        let lw_w = linalg::mul_vec(lw.as_ref(), w);
        let l0: Vec<f64> = lg.iter().zip(lw_w).map(|(a, b)| a + b).collect();
        let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
        for (c, r) in contacts.iter().zip(&blk) {
            let r0 = r.start;
            match c.model {
                ContactModel::Frictionless => {
                    // s = λ − f_min ≥ 0
                    let (a, b) = neg(comb(&[(r0, 1.0)], &l0));
                    for (o, v) in objective.iter_mut().zip(&a).take(nz) {
                        *o -= force_weight * v;
                    }
                    rows.push((a, b - f_min));
                }
                ContactModel::HardFinger | ContactModel::SoftFinger => {
                    let nrm = c.normal;
                    let (t1, t2) = c.tangents();
                    let along = |d: Vector3<f64>| -> Vec<(usize, f64)> {
                        (0..3).map(|a| (r0 + a, d[a])).collect()
                    };
                    let (an, kn) = neg(comb(&along(nrm), &l0));
                    for (o, v) in objective.iter_mut().zip(&an).take(nz) {
                        *o -= force_weight * v;
                    }
                    rows.push((an.clone(), kn - f_min));
                    // (μ' f_n, t₁·f, t₂·f) in the second-order cone.
                    let cone = vec![
                        (an.iter().map(|v| mu * v).collect(), mu * kn),
                        neg(comb(&along(t1), &l0)),
                        neg(comb(&along(t2), &l0)),
                    ];
                    conic.push(cone, SecondOrderConeT(3));
                    if c.model == ContactModel::SoftFinger {
                        // γ' f_n ∓ m_n ≥ 0
                        for sign in [1.0, -1.0] {
                            let mut k = along(nrm * gamma);
                            k.push((r0 + 3, -sign));
                            rows.push(neg(comb(&k, &l0)));
                        }
                    }
                }
            }
        }
        // Torques: t τ_max ∓ (Jᵀ λ) ≥ 0.
        let tau0 = linalg::mul_vec(jt, &l0);
        for (a, lim) in p.efforts.iter().enumerate().take(nq) {
            let Some(lim) = lim else { continue };
            for sign in [1.0, -1.0] {
                let mut row: Vec<f64> = (0..nz).map(|c| sign * jte[(a, c)]).collect();
                row.push(-INSIDE * lim);
                rows.push((row, -sign * tau0[a]));
            }
        }
        if k == 0 {
            nonneg = rows;
        } else {
            for ((_, b), (_, nb)) in nonneg.iter_mut().zip(rows) {
                *b = b.min(nb);
            }
        }
    }
    // A torque row of a joint the squeeze cannot load (no coefficient on Δz_r, no load from
    // any wrench) says only t ≥ 0.
    nonneg.retain(|(row, b)| {
        row[..nz].iter().any(|v| v.abs() > 1e-10) || *b < -1e-10 || row[nz] == 0.0
    });
    let k = nonneg.len();
    if k > 0 {
        conic.push(nonneg, NonnegativeConeT(k));
    }
    let pm = clarabel::algebra::CscMatrix::<f64>::zeros((n, n));
    let a = conic.matrix();
    // Clarabel runs first without iterative refinement of its KKT solves (a third of its time
    // here); an answer that is not cleanly solved, or that misses a constraint as stated, is
    // computed again with it.
    let mut verdict = None;
    for refine in [false, true] {
        let settings = DefaultSettings::<f64> {
            verbose: false,
            max_iter: 400,
            iterative_refinement_enable: refine,
            ..Default::default()
        };
        let mut solver = DefaultSolver::new(&pm, &objective, &a, &conic.b, &conic.cones, settings)
            .map_err(|e| GraspError::Solver(format!("the squeeze programme: {e}")))?;
        solver.solve();
        let status = solver.solution.status;
        let v = &solver.solution.x;
        let found = match status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let dz_r = linalg::mul_vec(basis, &v[..nz]);
                answer(qs, contacts, gap, p, dz_r, bounded.then(|| v[nz])).map_err(|v| {
                    format!(
                        "the squeeze programme's answer misses its constraints at {v} (solver accuracy): no verdict for this grasp"
                    )
                })
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Err(format!(
                "no squeeze the synergies can command keeps every contact force inside its friction cone (μ = {}, margin {}) against all {} wrenches: this grasp cannot hold this object on this hand",
                p.friction,
                p.friction_margin,
                p.wrenches.len()
            )),
            other => Err(format!(
                "the squeeze programme ended {other:?}: no verdict for this grasp"
            )),
        };
        let clean = status == SolverStatus::Solved && found.is_ok();
        verdict = Some(found);
        if clean {
            break;
        }
    }
    Ok(match verdict.expect("solved at least once") {
        Ok(s) => s,
        Err(reason) => Squeeze::refused(reason),
    })
}

/// The squeeze `Δz_r` with its effort ratio `t` (where efforts bound it), its forces and
/// torques under each wrench, checked against the constraints as stated (the solver's own
/// accuracy is 1e-8 relative, and "almost solved" answers are less accurate still): `Err`
/// names the constraint it misses.
fn answer(
    qs: &QuasiStatic,
    contacts: &[Contact],
    gap: &[f64],
    p: &SqueezeProblem,
    dz_r: Vec<f64>,
    ratio: Option<f64>,
) -> Result<Squeeze, String> {
    let jt = qs.j.transpose();
    let blk = blocks(contacts);
    let dq_r = linalg::mul_vec(qs.s.as_ref(), &dz_r);
    let mut min_margin = f64::INFINITY;
    let mut cases = Vec::with_capacity(p.wrenches.len());
    for w in &p.wrenches {
        let lambda = qs.contact_forces(&dz_r, w, gap);
        let gl = linalg::mul_vec(qs.g.as_ref(), &lambda);
        let residual = gl
            .iter()
            .zip(w)
            .map(|(a, b)| (a + b) * (a + b))
            .sum::<f64>()
            .sqrt();
        let torques = linalg::mul_vec(jt, &lambda);
        let forces: Vec<ContactForce> = contacts
            .iter()
            .zip(&blk)
            .map(|(c, r)| {
                let l = &lambda[r.clone()];
                let fnorm = normal_force(c, l);
                let ft = tangential_force(c, l);
                let use_ = if c.model == ContactModel::Frictionless {
                    0.0
                } else {
                    ft / (p.friction * fnorm)
                };
                min_margin = min_margin.min(1.0 - use_);
                ContactForce {
                    link: c.link.clone(),
                    normal: fnorm,
                    tangential: ft,
                    friction_use: use_,
                    torsion: (c.model == ContactModel::SoftFinger).then(|| l[3]),
                }
            })
            .collect();
        cases.push(WrenchCase {
            wrench: *w,
            contacts: forces,
            torques,
            balance_residual: residual,
        });
    }
    let mut violated = None;
    for c in &cases {
        for f in &c.contacts {
            if f.normal < p.min_normal_force - 1e-9
                || f.friction_use > 1.0 - p.friction_margin + 1e-9
            {
                violated = Some(format!("contact on `{}`", f.link));
            }
        }
        if let Some(r) = ratio {
            for (t, e) in c.torques.iter().zip(&p.efforts) {
                if let Some(e) = e {
                    if t.abs() > r.max(0.0) * e * (1.0 + 1e-9) + 1e-12 {
                        violated = Some("a joint torque".into());
                    }
                }
            }
        }
    }
    if let Some(v) = violated {
        return Err(v);
    }
    let holds = ratio.is_none_or(|r| r <= 1.0 + 1e-9);
    Ok(Squeeze {
        holds,
        reason: (!holds).then(|| {
            format!(
                "the least-effort squeeze needs {:.2}× an actuator's effort limit: this grasp cannot hold this object on this hand",
                ratio.unwrap_or(f64::NAN)
            )
        }),
        dz_r,
        dq_r,
        effort_ratio: ratio,
        friction_margin: min_margin,
        cases,
    })
}
