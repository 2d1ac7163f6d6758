//! The output-regulation controller as a runtime stage: the `emg-lti-track` synergy source.
//!
//! Its input is a desired synergy posture `σ_d` (the model's kinematic synergies; a grasp from
//! the library encodes to one, `σ_d = W⁺(q − q̄)`). Each step advances the identified model
//! closed by `u = −K x + G σ_d` (Eq. 7), discretised exactly at the step (`x ← Φ x + Γ G σ_d`,
//! `Φ = e^{(A − BK) Δt}`); its output `σ = C x` is the synergy coordinates and
//! `q = W σ + q̄` (Eq. 1–3) the posture. The model is the plant here: the controller drives what
//! the identification says the hand does, and `σ` settles on `σ_d` with the closed-loop poles
//! (`G` makes the steady-state error zero on the model by construction). The tracking error
//! `max_i |σ_i − σ_d,i|` of the last step is reported ([`SynergySource::tracking_error`]; the
//! node publishes it with each posture).
//!
//! ```toml
//! [source]
//! hand = "cyberglove"
//! [synergy]
//! method = "emg-lti-track"
//! model = "models/emg-lti-synthetic-seed1.json"
//! # poles = [[-4, 0], [-5, 0], ...]   # closed-loop poles, rad/s (default −4 … −(n + 3))
//! [pipeline]
//! rate_hz = 100.0                     # Φ and Γ are computed for this step
//! ```
//!
//! One step allocates nothing (in-place matrix-vector products on buffers made once).

use crate::control::{default_poles, to_discrete, Controller};
use crate::source::EmgLtiModel;
use nalgebra::{DMatrix, DVector};
use synhand_core::error::SynergyError;
use synhand_core::{InputKind, SynergySource};

/// The tracking source.
pub struct EmgLtiTracking {
    names: Vec<String>,
    controller: Controller,
    /// `Φ = e^{(A − BK) Δt}`.
    phi: DMatrix<f64>,
    /// `Γ G`: the drive per unit `σ_d`.
    drive: DMatrix<f64>,
    c: DMatrix<f64>,
    w: DMatrix<f64>,
    w_pinv: DMatrix<f64>,
    mean: DVector<f64>,
    x: DVector<f64>,
    next: DVector<f64>,
    sigma_d: DVector<f64>,
    sigma: DVector<f64>,
    posture: DVector<f64>,
    error: Option<f64>,
}

fn err(m: impl Into<String>) -> SynergyError {
    SynergyError::Fit {
        source_name: "emg-lti-track".into(),
        message: m.into(),
    }
}

impl EmgLtiTracking {
    /// The controller with `poles` (default [`default_poles`]) on `model`, stepped every `dt`
    /// seconds.
    pub fn new(
        model: &EmgLtiModel,
        poles: Option<&[(f64, f64)]>,
        dt: f64,
    ) -> Result<Self, SynergyError> {
        model.check().map_err(err)?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(err(format!(
                "the step must be a positive time, found {dt} s"
            )));
        }
        let n = model.model.order();
        let poles = poles.map(<[_]>::to_vec).unwrap_or_else(|| default_poles(n));
        let controller =
            Controller::design(&model.model, &poles).map_err(|e| err(e.to_string()))?;
        let acl = &controller.a - &controller.b * &controller.k;
        let (phi, gam) = to_discrete(&acl, &controller.b, dt);
        let drive = gam * &controller.g;
        let (w, mean) = model.kinematic_basis.clone();
        let w_pinv = w
            .clone()
            .pseudo_inverse(1e-12)
            .map_err(|e| err(format!("the kinematic basis has no pseudo-inverse: {e}")))?;
        let k = controller.c.nrows();
        Ok(Self {
            names: (1..=k).map(|i| format!("sigma_d{i}")).collect(),
            c: controller.c.clone(),
            controller,
            phi,
            drive,
            w,
            w_pinv,
            x: DVector::zeros(n),
            next: DVector::zeros(n),
            sigma_d: DVector::zeros(k),
            sigma: DVector::zeros(k),
            posture: mean.clone(),
            mean,
            error: None,
        })
    }

    /// The controller (its `K`, `G` and poles).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The model output `σ = C x` of the last step.
    pub fn sigma(&self) -> &DVector<f64> {
        &self.sigma
    }
}

impl SynergySource for EmgLtiTracking {
    fn method(&self) -> &str {
        "emg-lti-track"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::SynergyCoordinates
    }
    fn input_names(&self) -> &[String] {
        &self.names
    }
    fn synergy_dim(&self) -> usize {
        self.sigma.len()
    }
    fn posture_dim(&self) -> usize {
        self.mean.len()
    }

    /// One step of the closed loop towards `σ_d = input`.
    fn decode(
        &mut self,
        input: &[f64],
        z: &mut [f64],
        posture: &mut [f64],
    ) -> Result<(), SynergyError> {
        synhand_core::synergy::check_dim("emg-lti-track", "input", input.len(), self.sigma.len())?;
        synhand_core::synergy::check_dim(
            "emg-lti-track",
            "posture",
            posture.len(),
            self.mean.len(),
        )?;
        self.sigma_d.as_mut_slice().copy_from_slice(input);
        // x ← Φ x + Γ G σ_d
        self.next.gemv(1.0, &self.phi, &self.x, 0.0);
        self.next.gemv(1.0, &self.drive, &self.sigma_d, 1.0);
        std::mem::swap(&mut self.x, &mut self.next);
        self.sigma.gemv(1.0, &self.c, &self.x, 0.0);
        self.posture.copy_from(&self.mean);
        self.posture.gemv(1.0, &self.w, &self.sigma, 1.0);
        z.copy_from_slice(self.sigma.as_slice());
        posture.copy_from_slice(self.posture.as_slice());
        self.error = Some(
            self.sigma
                .iter()
                .zip(self.sigma_d.iter())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max),
        );
        Ok(())
    }

    /// `σ = W⁺ (q − q̄)`: the desired synergy posture of a hand posture (a grasp of the library).
    fn encode(&self, posture: &[f64], z: &mut [f64]) -> Result<(), SynergyError> {
        synhand_core::synergy::check_dim(
            "emg-lti-track",
            "posture",
            posture.len(),
            self.mean.len(),
        )?;
        let d = DVector::from_column_slice(posture) - &self.mean;
        z.copy_from_slice((&self.w_pinv * d).as_slice());
        Ok(())
    }

    fn synergy_matrix(&self, _z: &[f64], mut s: faer::MatMut<'_, f64>) -> Result<(), SynergyError> {
        for r in 0..self.w.nrows() {
            for c in 0..self.w.ncols() {
                s[(r, c)] = self.w[(r, c)];
            }
        }
        Ok(())
    }

    fn synergy_matrix_is_constant(&self) -> bool {
        true
    }

    fn reset(&mut self) {
        self.x.fill(0.0);
        self.sigma.fill(0.0);
        self.posture.copy_from(&self.mean);
        self.error = None;
    }

    fn tracking_error(&self) -> Option<f64> {
        self.error
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> EmgLtiModel {
        serde_json::from_str(include_str!(
            "../../../apps/synhand/configs/models/emg-lti-synthetic-seed1.json"
        ))
        .unwrap()
    }

    #[test]
    fn the_loop_reaches_sigma_d_on_the_model() {
        let m = model();
        let mut t = EmgLtiTracking::new(&m, None, 0.01).unwrap();
        let k = t.synergy_dim();
        // a grasp: a posture from the glove's range, encoded
        let mut q = m.kinematic_basis.1.clone();
        for (i, v) in q.iter_mut().enumerate() {
            *v += 0.2 * ((i % 5) as f64 - 2.0) / 2.0;
        }
        let mut sigma_d = vec![0.0; k];
        t.encode(q.as_slice(), &mut sigma_d).unwrap();
        let (mut z, mut p) = (vec![0.0; k], vec![0.0; t.posture_dim()]);
        let mut errs = Vec::new();
        for _ in 0..1000 {
            t.decode(&sigma_d, &mut z, &mut p).unwrap();
            errs.push(t.tracking_error().unwrap());
        }
        assert!(errs[0] > 1e-2, "it starts away from σ_d: {}", errs[0]);
        assert!(errs[999] < 1e-6, "steady-state error {}", errs[999]);
        // at rest the posture is the encoded grasp's projection on the synergies
        let back =
            &m.kinematic_basis.0 * DVector::from_column_slice(&sigma_d) + &m.kinematic_basis.1;
        assert!((DVector::from_column_slice(&p) - back).abs().max() < 1e-5);
        // and its rest state is the controller's
        let rest = t
            .controller()
            .rest_state(&DVector::from_column_slice(&sigma_d));
        assert!((&t.x - rest).abs().max() < 1e-6);
        t.reset();
        assert_eq!(t.tracking_error(), None);
    }

    #[test]
    fn wrong_sizes_and_steps_are_refused() {
        let m = model();
        assert!(EmgLtiTracking::new(&m, None, 0.0).is_err());
        assert!(EmgLtiTracking::new(&m, Some(&[(-1.0, 0.0)]), 0.01).is_err());
        let mut t = EmgLtiTracking::new(&m, None, 0.01).unwrap();
        let (mut z, mut p) = (vec![0.0; 5], vec![0.0; t.posture_dim()]);
        assert!(t.decode(&[0.0; 3], &mut z, &mut p).is_err());
    }
}
