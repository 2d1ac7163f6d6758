//! The grasp matrix `G` and the hand Jacobian `J` (Prattichizzo and Trinkle, "Grasping",
//! Springer Handbook of Robotics, ch. 28, §28.2; SynGrasp's `SGgraspMatrix` and
//! `SGjacobianMatrix`), in the hand's base frame.
//!
//! Contact `i` at `c_i`, object centre `o`, normal `n_i`. Its force components `λ_i` are, by
//! model (§28.2.2):
//! - frictionless: the normal force `f_n` (1 component); `G_i = [n_i; (c_i − o) × n_i]`;
//! - hard finger: the force `f ∈ ℝ³` in base-frame axes; `G_i = [I₃; [c_i − o]×]`;
//! - soft finger: `f` and the torsional moment `m_n` about `n_i`; `G_i = [I₃ 0; [c_i − o]× n_i]`.
//!
//! The object wrench is `w = G λ`. The hand Jacobian's rows are the matching components of the
//! velocity of the point of the contact's link that coincides with `c_i` (and, soft, of the
//! link's angular velocity about `n_i`): `J_i = H_i [J_v − [c_i − o_L]× J_ω; J_ω]`, in actuator
//! space (couplings included). Compatibility of rigid contacts is `J q̇ = Gᵀ u̇` for the object
//! twist `u̇ = [v; ω]` about `o`.

use crate::contacts::Contact;
use crate::GraspError;
use faer::Mat;
use nalgebra::{Point3, Vector3};
use synhand_core::grasp::ContactModel;
use synhand_core::HandKinematics;

/// The rows of `λ` that belong to each contact.
pub fn blocks(contacts: &[Contact]) -> Vec<std::ops::Range<usize>> {
    let mut at = 0;
    contacts
        .iter()
        .map(|c| {
            let r = at..at + c.model.components();
            at = r.end;
            r
        })
        .collect()
}

/// `n_l`, the number of contact force components.
pub fn force_components(contacts: &[Contact]) -> usize {
    contacts.iter().map(|c| c.model.components()).sum()
}

fn skew(v: &Vector3<f64>) -> [[f64; 3]; 3] {
    [[0.0, -v.z, v.y], [v.z, 0.0, -v.x], [-v.y, v.x, 0.0]]
}

/// The grasp matrix `G` (6 × n_l) about `centre`.
pub fn grasp_matrix(contacts: &[Contact], centre: &Point3<f64>) -> Mat<f64> {
    let mut g = Mat::zeros(6, force_components(contacts));
    for (c, r) in contacts.iter().zip(blocks(contacts)) {
        let d = c.point - centre;
        let k = skew(&d);
        match c.model {
            ContactModel::Frictionless => {
                let m = d.cross(&c.normal);
                for a in 0..3 {
                    g[(a, r.start)] = c.normal[a];
                    g[(3 + a, r.start)] = m[a];
                }
            }
            ContactModel::HardFinger | ContactModel::SoftFinger => {
                for a in 0..3 {
                    g[(a, r.start + a)] = 1.0;
                    for b in 0..3 {
                        g[(3 + a, r.start + b)] = k[a][b];
                    }
                }
                if c.model == ContactModel::SoftFinger {
                    for a in 0..3 {
                        g[(3 + a, r.start + 3)] = c.normal[a];
                    }
                }
            }
        }
    }
    g
}

/// The hand Jacobian `J` (n_l × n_actuators) at posture `q`.
pub fn hand_jacobian(
    hand: &dyn HandKinematics,
    q: &[f64],
    contacts: &[Contact],
) -> Result<Mat<f64>, GraspError> {
    let na = hand.n_actuators();
    let mut j = Mat::zeros(force_components(contacts), na);
    let mut link_j = Mat::<f64>::zeros(6, na);
    for (c, r) in contacts.iter().zip(blocks(contacts)) {
        let pose = hand.link_kinematics(q, &c.link, link_j.as_mut())?;
        let d = c.point.coords - pose.translation.vector;
        for a in 0..na {
            let w = Vector3::new(link_j[(3, a)], link_j[(4, a)], link_j[(5, a)]);
            let v = Vector3::new(link_j[(0, a)], link_j[(1, a)], link_j[(2, a)]) + w.cross(&d);
            match c.model {
                ContactModel::Frictionless => j[(r.start, a)] = c.normal.dot(&v),
                ContactModel::HardFinger | ContactModel::SoftFinger => {
                    for b in 0..3 {
                        j[(r.start + b, a)] = v[b];
                    }
                    if c.model == ContactModel::SoftFinger {
                        j[(r.start + 3, a)] = c.normal.dot(&w);
                    }
                }
            }
        }
    }
    Ok(j)
}

/// Each contact's normal force from its components of `λ`.
pub fn normal_force(c: &Contact, lambda: &[f64]) -> f64 {
    match c.model {
        ContactModel::Frictionless => lambda[0],
        _ => c.normal.dot(&Vector3::new(lambda[0], lambda[1], lambda[2])),
    }
}

/// Each contact's tangential force magnitude from its components of `λ` (0 frictionless).
pub fn tangential_force(c: &Contact, lambda: &[f64]) -> f64 {
    match c.model {
        ContactModel::Frictionless => 0.0,
        _ => {
            let f = Vector3::new(lambda[0], lambda[1], lambda[2]);
            (f - c.normal * c.normal.dot(&f)).norm()
        }
    }
}
