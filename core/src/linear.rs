//! Linear synergies: `q = q̄ + E z`, the model behind PCA and fixed synergy bases (Santello et al.).

use crate::error::SynergyError;
use crate::linalg::{active_set_qp_in, pseudo_inverse, QpWorkspace};
use crate::synergy::{check_dim, InputKind, SynergySource};
use faer::{Mat, MatMut, MatRef};

/// A linear synergy model: mean posture `q̄` (length `D`) and basis `E` (`D × k`).
///
/// - decode: `q = q̄ + E z` (Xu et al., Eq. 4);
/// - encode: `z = E^† (q − q̄)` (Ficuciello et al., Eq. 5), with `E^†` the pseudo-inverse (for an
///   orthonormal PCA basis it is `Eᵀ`; the Santello basis is not orthonormal);
/// - `S = ∂q/∂z = E`, constant.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearSynergies {
    method: String,
    actuators: Vec<String>,
    input_names: Vec<String>,
    mean: Vec<f64>,
    basis: Mat<f64>,
    pinv: Mat<f64>,
    /// `EᵀE`, the Hessian of the constrained decode (Eq. 19).
    gram: Mat<f64>,
}

/// The serialised form of [`LinearSynergies`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearSynergiesModel {
    /// Actuator names of the hand, in the order of `mean` and of each basis column.
    pub actuators: Vec<String>,
    /// `q̄`, radians.
    pub mean: Vec<f64>,
    /// The columns of `E`: `basis[k]` is synergy `k`.
    pub basis: Vec<Vec<f64>>,
}

impl LinearSynergies {
    /// A model from a mean and a basis; fails on inconsistent sizes or non-finite values.
    pub fn new(
        method: &str,
        actuators: Vec<String>,
        mean: Vec<f64>,
        basis: Mat<f64>,
    ) -> Result<Self, SynergyError> {
        check_dim(method, "mean posture", mean.len(), actuators.len())?;
        check_dim(method, "synergy basis rows", basis.nrows(), actuators.len())?;
        if basis.ncols() == 0 {
            return Err(SynergyError::Fit {
                source_name: method.into(),
                message: "the basis has no synergy".into(),
            });
        }
        let finite = mean.iter().all(|v| v.is_finite())
            && (0..basis.nrows()).all(|r| (0..basis.ncols()).all(|c| basis[(r, c)].is_finite()));
        if !finite {
            return Err(SynergyError::Fit {
                source_name: method.into(),
                message: "the mean posture or the basis holds a non-finite value".into(),
            });
        }
        let (pinv, _) = pseudo_inverse(basis.as_ref(), None, 0.0);
        let gram = basis.transpose() * &basis;
        Ok(Self {
            method: method.into(),
            input_names: (1..=basis.ncols()).map(|i| format!("z{i}")).collect(),
            actuators,
            mean,
            basis,
            pinv,
            gram,
        })
    }

    /// From the serialised form.
    pub fn from_model(method: &str, m: LinearSynergiesModel) -> Result<Self, SynergyError> {
        let d = m.actuators.len();
        for (k, col) in m.basis.iter().enumerate() {
            if col.len() != d {
                return Err(SynergyError::Fit {
                    source_name: method.into(),
                    message: format!("basis column {k} has {} values, expected {d}", col.len()),
                });
            }
        }
        let basis = Mat::from_fn(d, m.basis.len(), |r, c| m.basis[c][r]);
        Self::new(method, m.actuators, m.mean, basis)
    }

    /// To the serialised form.
    pub fn to_model(&self) -> LinearSynergiesModel {
        LinearSynergiesModel {
            actuators: self.actuators.clone(),
            mean: self.mean.clone(),
            basis: (0..self.basis.ncols())
                .map(|c| {
                    (0..self.basis.nrows())
                        .map(|r| self.basis[(r, c)])
                        .collect()
                })
                .collect(),
        }
    }

    /// Keeps the first `k` synergies.
    pub fn truncated(&self, k: usize) -> Result<Self, SynergyError> {
        if k == 0 || k > self.basis.ncols() {
            return Err(SynergyError::Fit {
                source_name: self.method.clone(),
                message: format!(
                    "asked for {k} synergies; the basis has {}",
                    self.basis.ncols()
                ),
            });
        }
        let b = Mat::from_fn(self.basis.nrows(), k, |r, c| self.basis[(r, c)]);
        Self::new(&self.method, self.actuators.clone(), self.mean.clone(), b)
    }

    pub fn mean(&self) -> &[f64] {
        &self.mean
    }
    pub fn basis(&self) -> faer::MatRef<'_, f64> {
        self.basis.as_ref()
    }
    pub fn actuators(&self) -> &[String] {
        &self.actuators
    }

    /// `q = q̄ + E z`, written into `posture`.
    #[inline]
    pub fn reconstruct(&self, z: &[f64], posture: &mut [f64]) {
        posture.copy_from_slice(&self.mean);
        for (c, zc) in z.iter().enumerate() {
            for (p, e) in posture.iter_mut().zip(self.basis.col_as_slice(c)) {
                *p += e * zc;
            }
        }
    }

    /// Synergy coordinates within the limits (Xu et al., Eq. 19):
    /// `min_z ‖q − q̄ − E z‖` subject to `lower ≤ q̄ + E z ≤ upper`, solved exactly as a QP.
    ///
    /// Needs the mean posture inside the limits (it is the feasible start `z = 0`).
    pub fn encode_within_limits(
        &self,
        posture: &[f64],
        limits: &[[f64; 2]],
        z: &mut [f64],
    ) -> Result<(), SynergyError> {
        let d = self.actuators.len();
        let k = self.basis.ncols();
        check_dim(&self.method, "posture", posture.len(), d)?;
        check_dim(&self.method, "limits", limits.len(), d)?;
        check_dim(&self.method, "synergy coordinates", z.len(), k)?;
        for (i, l) in limits.iter().enumerate() {
            if self.mean[i] < l[0] - 1e-12 || self.mean[i] > l[1] + 1e-12 {
                return Err(SynergyError::Fit {
                    source_name: self.method.clone(),
                    message: format!(
                        "the mean posture of actuator `{}` ({}) lies outside its limits [{}, {}]; the constrained decode needs it inside",
                        self.actuators[i], self.mean[i], l[0], l[1]
                    ),
                });
            }
        }
        let e = &self.basis;
        EQ19.with_borrow_mut(|buf| {
            let Eq19Buffers { g, a, b, zq, qp } = buf;
            g.clear();
            g.extend((0..k).map(|c| {
                let col = e.col_as_slice(c);
                (0..d)
                    .map(|r| col[r] * (posture[r] - self.mean[r]))
                    .sum::<f64>()
            }));
            // one row per finite bound, `±E_i z ≤ ±(bound − q̄_i)`, row-major (k per row)
            a.clear();
            b.clear();
            for (i, l) in limits.iter().enumerate() {
                for (sign, bound) in [(1.0, l[1]), (-1.0, l[0])] {
                    if bound.is_finite() {
                        a.extend((0..k).map(|c| sign * e[(i, c)]));
                        b.push(sign * (bound - self.mean[i]));
                    }
                }
            }
            let a = MatRef::from_row_major_slice(a, b.len(), k);
            // the feasible start z = 0 (the mean posture, inside the limits)
            zq.clear();
            zq.resize(k, 0.0);
            if active_set_qp_in(qp, self.gram.as_ref(), g, a, b, zq) {
                z.copy_from_slice(zq);
                Ok(())
            } else {
                Err(SynergyError::Fit {
                    source_name: self.method.clone(),
                    message: "the constrained decode did not converge".into(),
                })
            }
        })
    }
}

/// The buffers of [`LinearSynergies::encode_within_limits`], one set per thread: after the first
/// call on a thread (or a larger problem), an encode allocates nothing.
#[derive(Default)]
struct Eq19Buffers {
    /// `g = Eᵀ (q − q̄)`.
    g: Vec<f64>,
    /// The limit rows, row-major.
    a: Vec<f64>,
    b: Vec<f64>,
    /// The QP's iterate (`z` is written only on success).
    zq: Vec<f64>,
    qp: QpWorkspace,
}

thread_local! {
    static EQ19: std::cell::RefCell<Eq19Buffers> = std::cell::RefCell::new(Eq19Buffers::default());
}

impl SynergySource for LinearSynergies {
    fn method(&self) -> &str {
        &self.method
    }
    fn input_kind(&self) -> InputKind {
        InputKind::SynergyCoordinates
    }
    fn input_names(&self) -> &[String] {
        &self.input_names
    }
    fn synergy_dim(&self) -> usize {
        self.basis.ncols()
    }
    fn posture_dim(&self) -> usize {
        self.actuators.len()
    }
    fn decode(
        &mut self,
        input: &[f64],
        z: &mut [f64],
        posture: &mut [f64],
    ) -> Result<(), SynergyError> {
        check_dim(&self.method, "input", input.len(), self.basis.ncols())?;
        check_dim(
            &self.method,
            "synergy coordinates",
            z.len(),
            self.basis.ncols(),
        )?;
        check_dim(&self.method, "posture", posture.len(), self.actuators.len())?;
        z.copy_from_slice(input);
        self.reconstruct(input, posture);
        Ok(())
    }
    fn encode(&self, posture: &[f64], z: &mut [f64]) -> Result<(), SynergyError> {
        check_dim(&self.method, "posture", posture.len(), self.actuators.len())?;
        check_dim(
            &self.method,
            "synergy coordinates",
            z.len(),
            self.basis.ncols(),
        )?;
        for (c, zc) in z.iter_mut().enumerate() {
            *zc = (0..posture.len())
                .map(|r| self.pinv[(c, r)] * (posture[r] - self.mean[r]))
                .sum();
        }
        Ok(())
    }
    fn encode_within_limits(
        &self,
        posture: &[f64],
        limits: &[[f64; 2]],
        z: &mut [f64],
    ) -> Result<(), SynergyError> {
        LinearSynergies::encode_within_limits(self, posture, limits, z)
    }
    fn synergy_matrix(&self, _z: &[f64], mut s: MatMut<'_, f64>) -> Result<(), SynergyError> {
        check_dim(
            &self.method,
            "synergy matrix rows",
            s.nrows(),
            self.basis.nrows(),
        )?;
        check_dim(
            &self.method,
            "synergy matrix columns",
            s.ncols(),
            self.basis.ncols(),
        )?;
        s.copy_from(&self.basis);
        Ok(())
    }
    fn synergy_matrix_is_constant(&self) -> bool {
        true
    }
    fn model_json(&self) -> Option<serde_json::Value> {
        serde_json::to_value(self.to_model()).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_inverts_decode_for_non_orthonormal_basis() {
        let e = Mat::from_fn(3, 2, |r, c| [[1.0, 0.5], [0.0, 2.0], [1.0, 1.0]][r][c]);
        let mut s = LinearSynergies::new(
            "t",
            vec!["a".into(), "b".into(), "c".into()],
            vec![0.1, 0.2, 0.3],
            e,
        )
        .unwrap();
        let mut q = [0.0; 3];
        let mut z = [0.0; 2];
        s.decode(&[0.7, -0.2], &mut z, &mut q).unwrap();
        let mut back = [0.0; 2];
        s.encode(&q, &mut back).unwrap();
        assert!((back[0] - 0.7).abs() < 1e-12 && (back[1] + 0.2).abs() < 1e-12);
    }

    #[test]
    fn constrained_encode_stays_within_limits() {
        let e = Mat::from_fn(2, 1, |r, _| [1.0, 1.0][r]);
        let s = LinearSynergies::new("t", vec!["a".into(), "b".into()], vec![0.0, 0.0], e).unwrap();
        let mut z = [0.0];
        // unconstrained answer is z = 2, but a ≤ 1
        s.encode_within_limits(&[2.0, 2.0], &[[-1.0, 1.0], [-5.0, 5.0]], &mut z)
            .unwrap();
        assert!((z[0] - 1.0).abs() < 1e-12, "{z:?}");
    }
}
