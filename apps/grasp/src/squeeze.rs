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
//!   (the cone linearised into the inscribed pyramid of `cone_edges` faces, which lies inside the
//!   true cone), and a soft finger's torsion within `(1 − m) γ f_n`;
//! - each joint torque `τ = Jᵀ λ_k` within the actuator's effort limit times `t`,
//!
//! and `t`, the largest torque as a fraction of its limit, is smallest. That is the
//! "least-effort" choice of internal forces of Gabiccini et al. ("On the role of hand synergies
//! in the optimal choice of grasping forces", Auton. Robots 31, 2011) posed with linearised cones
//! as a linear programme (their §4 minimises a smooth cost of the distance from the cone
//! boundaries by gradient flow; we minimise the worst normalised effort instead, which makes the
//! effort limits a hard bound and the answer exact), solved by `microlp`'s simplex. With no
//! effort limit known the LP minimises the sum of normal forces instead.
//!
//! The grasp **holds** when the LP is feasible with `t ≤ 1`. When it is not, no squeeze that the
//! synergies can express holds the object on this hand: a device-independent verdict.

use crate::contacts::Contact;
use crate::matrices::{blocks, normal_force, tangential_force};
use crate::quasistatic::QuasiStatic;
use crate::{linalg, GraspError};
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
    pub cone_edges: usize,
    /// Per actuator, its effort limit (N·m or N), where known.
    pub efforts: Vec<Option<f64>>,
}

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
    /// `‖f_t‖ / (μ f_n)`: under 1 inside the cone; at most `1 − margin` in a squeeze.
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

/// Finds the squeeze (see the module docs).
pub fn squeeze(
    qs: &QuasiStatic,
    contacts: &[Contact],
    gap: &[f64],
    p: &SqueezeProblem,
) -> Result<Squeeze, GraspError> {
    use microlp::{ComparisonOp, OptimizationDirection, Problem};
    let nz = qs.s.ncols();
    let nq = qs.j.ncols();
    let e = qs.e.as_ref();
    let jt = qs.j.transpose();
    // Jᵀ E: torque per unit Δz_r.
    let jte = jt * e;
    let lw = qs.wrench_map();
    let lg = qs.gap_forces(gap);
    let bounded = p.efforts.iter().any(|e| e.is_some());
    let mut lp = Problem::new(OptimizationDirection::Minimize);
    let x: Vec<_> = (0..nz)
        .map(|_| lp.add_var(0.0, (f64::NEG_INFINITY, f64::INFINITY)))
        .collect();
    let t = lp.add_var(if bounded { 1.0 } else { 0.0 }, (0.0, f64::INFINITY));
    let mu = (1.0 - p.friction_margin) * p.friction;
    let face = (std::f64::consts::PI / p.cone_edges as f64).cos();
    let blk = blocks(contacts);
    // Affine rows `a·x + c` of λ's components for one wrench.
    let lambda0 = |w: &[f64; 6]| -> Vec<f64> {
        let lw_w = linalg::mul_vec(lw.as_ref(), w);
        lg.iter().zip(lw_w).map(|(a, b)| a + b).collect()
    };
    let row = |k: usize| -> Vec<f64> { (0..nz).map(|c| e[(k, c)]).collect() };
    let comb = |coef: &[(usize, f64)]| -> Vec<f64> {
        let mut a = vec![0.0; nz];
        for &(k, s) in coef {
            for (c, v) in a.iter_mut().enumerate() {
                *v += s * e[(k, c)];
            }
        }
        a
    };
    let add = |lp: &mut Problem,
               a: &[f64],
               extra: Option<(microlp::Variable, f64)>,
               op: ComparisonOp,
               rhs: f64| {
        // Entries that are rounding residue are dropped, and each row is scaled to a largest
        // coefficient of 1 (the simplex wants coefficients within about 1e6 of each other).
        let big = a
            .iter()
            .chain(extra.iter().map(|e| &e.1))
            .fold(0.0f64, |m, v| m.max(v.abs()));
        if big <= 1e-10 {
            return;
        }
        let mut expr: Vec<(microlp::Variable, f64)> = x
            .iter()
            .zip(a)
            .filter(|(_, v)| v.abs() > 1e-9 * big)
            .map(|(v, c)| (*v, *c / big))
            .collect();
        if let Some((v, c)) = extra {
            expr.push((v, c / big));
        }
        lp.add_constraint(expr.as_slice(), op, rhs / big);
    };
    let mut normal_rows: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
    for w in &p.wrenches {
        let l0 = lambda0(w);
        let mut sum_n_a = vec![0.0; nz];
        let mut sum_n_c = 0.0;
        for (c, r) in contacts.iter().zip(&blk) {
            let r0 = r.start;
            match c.model {
                ContactModel::Frictionless => {
                    // λ ≥ f_min
                    add(
                        &mut lp,
                        &row(r0),
                        None,
                        ComparisonOp::Ge,
                        p.min_normal_force - l0[r0],
                    );
                    for (s, v) in sum_n_a.iter_mut().zip(row(r0)) {
                        *s += v;
                    }
                    sum_n_c += l0[r0];
                }
                ContactModel::HardFinger | ContactModel::SoftFinger => {
                    let n = c.normal;
                    let (t1, t2) = c.tangents();
                    let fnc: Vec<(usize, f64)> = (0..3).map(|a| (r0 + a, n[a])).collect();
                    let fn_a = comb(&fnc);
                    let fn_c: f64 = (0..3).map(|a| n[a] * l0[r0 + a]).sum();
                    add(
                        &mut lp,
                        &fn_a,
                        None,
                        ComparisonOp::Ge,
                        p.min_normal_force - fn_c,
                    );
                    for (s, v) in sum_n_a.iter_mut().zip(&fn_a) {
                        *s += v;
                    }
                    sum_n_c += fn_c;
                    for j in 0..p.cone_edges {
                        let phi =
                            2.0 * std::f64::consts::PI * (j as f64 + 0.5) / p.cone_edges as f64;
                        let d = t1 * phi.cos() + t2 * phi.sin();
                        // d·f − μ cos(π/m) n·f ≤ 0
                        let k: Vec<(usize, f64)> =
                            (0..3).map(|a| (r0 + a, d[a] - mu * face * n[a])).collect();
                        let a = comb(&k);
                        let cst: f64 = k.iter().map(|&(i, s)| s * l0[i]).sum();
                        add(&mut lp, &a, None, ComparisonOp::Le, -cst);
                    }
                    if c.model == ContactModel::SoftFinger {
                        let g = (1.0 - p.friction_margin) * p.torsional_friction;
                        for sign in [1.0, -1.0] {
                            // sign·m_n − γ n·f ≤ 0
                            let mut k: Vec<(usize, f64)> =
                                (0..3).map(|a| (r0 + a, -g * n[a])).collect();
                            k.push((r0 + 3, sign));
                            let a = comb(&k);
                            let cst: f64 = k.iter().map(|&(i, s)| s * l0[i]).sum();
                            add(&mut lp, &a, None, ComparisonOp::Le, -cst);
                        }
                    }
                }
            }
        }
        normal_rows.push((sum_n_a, vec![sum_n_c]));
        // Torques: |Jᵀ λ| ≤ t τ_max.
        let tau0 = linalg::mul_vec(jt, &l0);
        for (a, lim) in p.efforts.iter().enumerate().take(nq) {
            let Some(lim) = lim else { continue };
            let ra: Vec<f64> = (0..nz).map(|c| jte[(a, c)]).collect();
            if ra.iter().all(|v| v.abs() <= 1e-10) && tau0[a].abs() <= 1e-10 {
                continue;
            }
            add(&mut lp, &ra, Some((t, -lim)), ComparisonOp::Le, -tau0[a]);
            add(&mut lp, &ra, Some((t, *lim)), ComparisonOp::Ge, -tau0[a]);
        }
    }
    if !bounded {
        // Minimise the sum of normal forces over the wrenches: one variable bounds it.
        let s = lp.add_var(1.0, (f64::NEG_INFINITY, f64::INFINITY));
        let mut total = vec![0.0; nz];
        let mut cst = 0.0;
        for (a, c) in &normal_rows {
            for (tv, v) in total.iter_mut().zip(a) {
                *tv += v;
            }
            cst += c[0];
        }
        add(&mut lp, &total, Some((s, -1.0)), ComparisonOp::Le, -cst);
    }
    let none = |reason: String| Squeeze {
        holds: false,
        reason: Some(reason),
        dz_r: vec![],
        dq_r: vec![],
        effort_ratio: None,
        friction_margin: 0.0,
        cases: vec![],
    };
    let sol = match lp.solve() {
        Ok(microlp::SolveOutcome::Solution(s)) => s,
        Ok(_) => {
            return Err(GraspError::Solver(
                "the squeeze LP stopped before it found a solution".into(),
            ))
        }
        Err(microlp::Error::Infeasible) => {
            return Ok(none(format!(
                "no squeeze the synergies can command keeps every contact force inside its friction cone (μ = {}, margin {}) against all {} wrenches: this grasp cannot hold this object on this hand",
                p.friction,
                p.friction_margin,
                p.wrenches.len()
            )))
        }
        Err(e) => {
            return Ok(none(format!(
                "the squeeze LP failed numerically ({e}): no verdict for this grasp"
            )))
        }
    };
    let dz_r: Vec<f64> = x.iter().map(|v| sol[*v]).collect();
    let dq_r = linalg::mul_vec(qs.s.as_ref(), &dz_r);
    let ratio = bounded.then(|| sol[t]);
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
