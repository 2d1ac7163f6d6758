//! The quasi-static model of a grasp with (soft) synergies, in closed form: Prattichizzo,
//! Malvezzi and Bicchi, "On motion and force controllability of grasping hands with postural
//! synergies" (RSS 2010), and Gabiccini, Bicchi, Prattichizzo and Malvezzi, "On the role of
//! hand synergies in the optimal choice of grasping forces" (Auton. Robots, 2011), as
//! SynGrasp's `SGquasistatic` solves it (geometric terms neglected).
//!
//! Unknowns: the object displacement `Δu` (6, about the object centre), the joint displacement
//! `Δq` (actuator space), the synergy displacement `Δz`, the contact-force change `Δλ`. Inputs:
//! the synergy reference change `Δz_r`, an external wrench `w` on the object, and each
//! contact's remaining gap `g` (its normal times the gap, zero for pressed contacts). Equations:
//!
//! - contacts: `Δλ = K_c (J Δq − Gᵀ Δu − g)`;
//! - object: `G Δλ + w = 0`;
//! - joints (the position controller): `Jᵀ Δλ = K_q (S Δz − Δq)`;
//! - synergies: `Sᵀ Jᵀ Δλ = K_z (Δz_r − Δz)`, or `Δz = Δz_r` for rigid synergies.
//!
//! With `G_K = K_c Gᵀ (G K_c Gᵀ)⁻¹`, `P_g = (I − G_K G) K_c`, `P_q = P_g J`, `U = Jᵀ P_q`,
//! `X = (U + K_q)⁻¹ K_q`, `Z = Sᵀ U X S`, `Y = (Z + K_z)⁻¹ K_z` and `b = P_g g + G_K w`:
//!
//! - `Δz = Y Δz_r + (Z + K_z)⁻¹ Sᵀ K_q (U + K_q)⁻¹ Jᵀ b` (rigid: `Δz = Δz_r`);
//! - `Δq = X S Δz + (U + K_q)⁻¹ Jᵀ b`;
//! - `Δu = (G K_c Gᵀ)⁻¹ (G K_c J Δq − G K_c g + w)`;
//! - `Δλ = P_q Δq − b`, `Δτ = Jᵀ Δλ`, `Δσ = Sᵀ Δτ`.
//!
//! With `g = 0` and `w = 0` these are SynGrasp's `Δz = Y Δz_r`, `Δq = X S Δz`, `Δu = V_q Δq`,
//! `Δλ = P_q Δq` (METHOD-NOTES); the `g` and `w` terms follow from the same equations. The
//! contact-force change that `Δz_r` produces, `E Δz_r`, lies in `ker G` by construction: the
//! **controllable internal forces** are the range of `E`.

use crate::linalg;
use crate::GraspError;
use faer::{Mat, MatRef};
use serde::Serialize;

/// The stiffnesses of a grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct Stiffness {
    /// `K_c`, n_l × n_l, symmetric positive definite.
    pub contact: Mat<f64>,
    /// `diag(K_q)`, one per actuator, N·m/rad (N/m).
    pub joint: Vec<f64>,
    /// `diag(K_z)`, one per synergy; `None`: rigid synergies.
    pub synergy: Option<Vec<f64>>,
}

/// The solved model's linear maps.
#[derive(Debug, Clone)]
pub struct QuasiStatic {
    pub g: Mat<f64>,
    pub j: Mat<f64>,
    pub s: Mat<f64>,
    pub stiffness: Stiffness,
    /// `(G K_c Gᵀ)⁻¹`.
    a: Mat<f64>,
    g_k: Mat<f64>,
    p_g: Mat<f64>,
    p_q: Mat<f64>,
    /// `T = (U + K_q)⁻¹ Jᵀ`.
    t: Mat<f64>,
    x: Mat<f64>,
    /// `(Z + K_z)⁻¹` (soft synergies).
    n_z: Option<Mat<f64>>,
    /// `∂Δλ/∂Δz_r`.
    pub e: Mat<f64>,
    /// `∂Δλ/∂b`.
    l_b: Mat<f64>,
    /// `K_c⁻¹`, for the contact energy and the object stiffness.
    kc_inv: Mat<f64>,
    /// `(n_z × n_z)` how the synergies move under a reference change alone: `I`, or
    /// `Y = (Z + K_z)⁻¹ K_z` with soft synergies (`Δz = Y Δz_r`).
    y: Option<Mat<f64>>,
    /// An orthonormal basis of the row space of `E` (the reference changes that change a
    /// force); its size is `rank E`, the number of controllable internal forces.
    e_row_space: Mat<f64>,
}

/// The response to one input.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Response {
    /// Object displacement `[Δx, Δy, Δz, Δθx, Δθy, Δθz]`, metres and radians.
    pub du: Vec<f64>,
    pub dq: Vec<f64>,
    pub dz: Vec<f64>,
    pub dlambda: Vec<f64>,
    pub dtau: Vec<f64>,
    pub dsigma: Vec<f64>,
    /// The elastic energy stored in the contacts, `½ Δλᵀ K_c⁻¹ Δλ` (HANDS.DVI Eq. 19), joules.
    pub contact_energy: f64,
}

impl QuasiStatic {
    /// Solves the model's maps for `G` (6 × n_l), `J` (n_l × n_q), `S` (n_q × n_z).
    pub fn new(
        g: MatRef<'_, f64>,
        j: MatRef<'_, f64>,
        s: MatRef<'_, f64>,
        stiffness: Stiffness,
    ) -> Result<Self, GraspError> {
        let (nl, nq, nz) = (g.ncols(), j.ncols(), s.ncols());
        if j.nrows() != nl
            || s.nrows() != nq
            || stiffness.contact.nrows() != nl
            || stiffness.joint.len() != nq
        {
            return Err(GraspError::Solver(format!(
                "quasi-static model: sizes do not agree (G 6×{nl}, J {}×{nq}, S {}×{nz}, K_c {}, K_q {})",
                j.nrows(),
                s.nrows(),
                stiffness.contact.nrows(),
                stiffness.joint.len()
            )));
        }
        let rank_g = linalg::rank(g);
        if rank_g < 6 {
            return Err(GraspError::Unrestrained(format!(
                "the contacts do not restrain the object (rank G = {rank_g} < 6): it has a motion that no contact resists"
            )));
        }
        let kc = stiffness.contact.as_ref();
        let kc_inv = linalg::spd_inverse(kc).ok_or_else(|| {
            GraspError::Solver(
                "the contact stiffness K_c is not symmetric positive definite".into(),
            )
        })?;
        let gk = g * kc;
        let gkgt = &gk * g.transpose();
        let a = linalg::spd_inverse(gkgt.as_ref()).ok_or_else(|| {
            GraspError::Unrestrained(format!(
                "the contacts do not restrain the object (rank G = {} < 6): it has a motion that no contact resists",
                linalg::rank(g)
            ))
        })?;
        let g_k = kc * g.transpose() * &a;
        let p_g = kc - &g_k * &gk;
        let p_q = &p_g * j;
        let u = j.transpose() * &p_q;
        let kq = Mat::from_fn(nq, nq, |r, c| if r == c { stiffness.joint[r] } else { 0.0 });
        // X = (U + K_q)⁻¹ K_q and T = (U + K_q)⁻¹ Jᵀ from one factorisation.
        let rhs = Mat::from_fn(nq, nq + nl, |r, c| {
            if c < nq {
                kq[(r, c)]
            } else {
                j[(c - nq, r)]
            }
        });
        let xt = linalg::solve((&u + &kq).as_ref(), rhs.as_ref())
            .ok_or_else(|| GraspError::Solver("U + K_q is singular".into()))?;
        let x = xt.subcols(0, nq).to_owned();
        let t = xt.subcols(nq, nl).to_owned();
        let ident = Mat::<f64>::identity(nl, nl);
        let (n_z, y, e, l_b) = match &stiffness.synergy {
            None => {
                let e = &p_q * &x * s;
                let l_b = &p_q * &t - &ident;
                (None, None, e, l_b)
            }
            Some(kz) => {
                if kz.len() != nz {
                    return Err(GraspError::Solver(format!(
                        "{} synergy stiffnesses for {nz} synergies",
                        kz.len()
                    )));
                }
                let z = s.transpose() * &u * &x * s;
                let kzm = Mat::from_fn(nz, nz, |r, c| if r == c { kz[r] } else { 0.0 });
                let n_z = linalg::inverse((&z + &kzm).as_ref())
                    .ok_or_else(|| GraspError::Solver("Z + K_z is singular".into()))?;
                let y = &n_z * &kzm;
                let e = &p_q * &x * s * &y;
                let l_b = &p_q * (&x * s * &n_z * s.transpose() * &kq * &t + &t) - &ident;
                (Some(n_z), Some(y), e, l_b)
            }
        };
        let e_row_space = linalg::pivoted_range(e.transpose());
        Ok(Self {
            g: g.to_owned(),
            j: j.to_owned(),
            s: s.to_owned(),
            stiffness,
            a,
            g_k,
            p_g,
            p_q,
            t,
            x,
            n_z,
            e,
            l_b,
            kc_inv,
            y,
            e_row_space,
        })
    }

    /// `b = P_g g + G_K w`.
    fn b(&self, w: &[f64], gap: &[f64]) -> Vec<f64> {
        let pg = linalg::mul_vec(self.p_g.as_ref(), gap);
        let gw = linalg::mul_vec(self.g_k.as_ref(), w);
        pg.iter().zip(gw).map(|(a, b)| a + b).collect()
    }

    /// The contact forces for a reference change, a wrench and the gaps: `E Δz_r + L_b b`, with
    /// one step of iterative refinement of the object's balance (`λ ← λ − G_K (G λ + w)`, exact
    /// since `G G_K = I`), so that rounding in the precomputed maps does not show in `G λ + w`.
    pub fn contact_forces(&self, dz_r: &[f64], w: &[f64], gap: &[f64]) -> Vec<f64> {
        let b = self.b(w, gap);
        let a = linalg::mul_vec(self.e.as_ref(), dz_r);
        let c = linalg::mul_vec(self.l_b.as_ref(), &b);
        let mut l: Vec<f64> = a.iter().zip(c).map(|(x, y)| x + y).collect();
        let gl = linalg::mul_vec(self.g.as_ref(), &l);
        let r: Vec<f64> = gl.iter().zip(w).map(|(a, b)| a + b).collect();
        let fix = linalg::mul_vec(self.g_k.as_ref(), &r);
        for (x, f) in l.iter_mut().zip(fix) {
            *x -= f;
        }
        l
    }

    /// `∂Δλ/∂w` (n_l × 6) and the forces the gaps alone produce (`g` as given).
    pub fn wrench_map(&self) -> Mat<f64> {
        &self.l_b * &self.g_k
    }

    /// The forces that the gaps alone produce.
    pub fn gap_forces(&self, gap: &[f64]) -> Vec<f64> {
        linalg::mul_vec((&self.l_b * &self.p_g).as_ref(), gap)
    }

    /// Solves the model for `Δz_r`, `w` and the gaps `g` (n_l, zeros for pressed contacts).
    pub fn solve(&self, dz_r: &[f64], w: &[f64], gap: &[f64]) -> Response {
        let (j, s, g) = (self.j.as_ref(), self.s.as_ref(), self.g.as_ref());
        let b = self.b(w, gap);
        let mjtb = linalg::mul_vec(self.t.as_ref(), &b);
        let dz = match &self.n_z {
            None => dz_r.to_vec(),
            Some(n_z) => {
                let kz = self.stiffness.synergy.as_ref().unwrap();
                let kq_m = mjtb
                    .iter()
                    .zip(&self.stiffness.joint)
                    .map(|(v, k)| v * k)
                    .collect::<Vec<_>>();
                let st = linalg::mul_vec(s.transpose(), &kq_m);
                let rhs: Vec<f64> = dz_r
                    .iter()
                    .zip(kz)
                    .zip(st)
                    .map(|((r, k), t)| k * r + t)
                    .collect();
                linalg::mul_vec(n_z.as_ref(), &rhs)
            }
        };
        let sdz = linalg::mul_vec(s, &dz);
        let xsdz = linalg::mul_vec(self.x.as_ref(), &sdz);
        let dq: Vec<f64> = xsdz.iter().zip(&mjtb).map(|(a, b)| a + b).collect();
        // Δu = A (G K_c (J Δq − g) + w)
        let jdq = linalg::mul_vec(j, &dq);
        let rel: Vec<f64> = jdq.iter().zip(gap).map(|(a, b)| a - b).collect();
        let kc_rel = linalg::mul_vec(self.stiffness.contact.as_ref(), &rel);
        let gk_rel = linalg::mul_vec(g, &kc_rel);
        let rhs: Vec<f64> = gk_rel.iter().zip(w).map(|(a, b)| a + b).collect();
        let du = linalg::mul_vec(self.a.as_ref(), &rhs);
        let pq = linalg::mul_vec(self.p_q.as_ref(), &dq);
        let dlambda: Vec<f64> = pq.iter().zip(&b).map(|(a, b)| a - b).collect();
        let dtau = linalg::mul_vec(j.transpose(), &dlambda);
        let dsigma = linalg::mul_vec(s.transpose(), &dtau);
        let contact_energy = self.contact_energy(&dlambda);
        Response {
            du,
            dq,
            dz,
            dlambda,
            dtau,
            dsigma,
            contact_energy,
        }
    }

    /// `½ λᵀ K_c⁻¹ λ` (HANDS.DVI Eq. 19).
    pub fn contact_energy(&self, lambda: &[f64]) -> f64 {
        0.5 * linalg::mul_vec(self.kc_inv.as_ref(), lambda)
            .iter()
            .zip(lambda)
            .map(|(a, b)| a * b)
            .sum::<f64>()
    }

    /// An orthonormal basis of the controllable internal forces (the range of `E`).
    pub fn controllable_internal_forces(&self) -> Mat<f64> {
        linalg::pivoted_range(self.e.as_ref())
    }

    /// `rank E`: how many internal forces the synergies control.
    pub fn controllable_internal_force_count(&self) -> usize {
        self.e_row_space.ncols()
    }

    /// An orthonormal basis of the row space of `E`: the reference changes that change a
    /// contact force (the rest move the hand and the object and leave every force as it is).
    pub fn force_row_space(&self) -> MatRef<'_, f64> {
        self.e_row_space.as_ref()
    }

    /// Per synergy, the contact energy `½ λᵀ K_c⁻¹ λ` of a unit reference change (HANDS.DVI
    /// Eq. 19): its forces are the column of `E`.
    pub fn synergy_energies(&self) -> Vec<f64> {
        (0..self.e.ncols())
            .map(|k| {
                let col: Vec<f64> = self.e.col(k).iter().copied().collect();
                self.contact_energy(&col)
            })
            .collect()
    }

    /// The object's stiffness seen through the hand, `G (K_c⁻¹ + J C_q Jᵀ)⁻¹ Gᵀ` with the
    /// joint-and-synergy compliance `C_q = K_q⁻¹ + S K_z⁻¹ Sᵀ` (6 × 6; `Δu = K⁻¹ w` under a
    /// wrench alone).
    pub fn object_stiffness(&self) -> Option<Mat<f64>> {
        let nq = self.j.ncols();
        let mut cq = Mat::from_fn(nq, nq, |r, c| {
            if r == c {
                1.0 / self.stiffness.joint[r]
            } else {
                0.0
            }
        });
        if let Some(kz) = &self.stiffness.synergy {
            let nz = kz.len();
            let ckz = Mat::from_fn(nz, nz, |r, c| if r == c { 1.0 / kz[r] } else { 0.0 });
            cq = &cq + &self.s * ckz * self.s.transpose();
        }
        let c = &self.kc_inv + &self.j * cq * self.j.transpose();
        let keq = linalg::spd_inverse(c.as_ref())?;
        Some(&self.g * keq * self.g.transpose())
    }

    /// `∂Δu/∂Δz_r` (6 × n_z): the object motion per unit of synergy reference, the columns of
    /// [`QuasiStatic::solve`]'s `Δu` for unit references with no wrench and no gaps:
    /// `A G K_c J X S Y` (`Δq = X S Δz`, `Δz = Y Δz_r`).
    pub fn object_motion_map(&self) -> Mat<f64> {
        let xs = &self.x * &self.s;
        let dq = match &self.y {
            None => xs,
            Some(y) => xs * y,
        };
        &self.a * (&self.g * (&self.stiffness.contact * (&self.j * dq)))
    }
}

/// The block-diagonal contact stiffness: `k` on each force component, `k_t` on soft fingers'
/// torsion.
pub fn contact_stiffness(
    contacts: &[crate::contacts::Contact],
    k: f64,
    k_torsion: f64,
) -> Mat<f64> {
    let n = crate::matrices::force_components(contacts);
    let mut m = Mat::zeros(n, n);
    for (c, r) in contacts.iter().zip(crate::matrices::blocks(contacts)) {
        for i in r.clone() {
            m[(i, i)] = k;
        }
        if c.model == synhand_core::grasp::ContactModel::SoftFinger {
            m[(r.end - 1, r.end - 1)] = k_torsion;
        }
    }
    m
}
