//! The `emg-lti` synergy source: one raw EMG sample of every channel per call, a posture out.
//!
//! Per call (at the EMG rate, 1 kHz): each channel is conditioned (band-pass, rectification,
//! 8 Hz envelope) and passed through the order-24 anti-aliasing FIR; every `emg_hz / model_hz`
//! calls the envelopes are projected onto the muscle synergies (`ξ = Vᵀ(m − m̄)`, Eq. 4), the
//! model steps (`x ← A x + B ξ`, `σ = C x`, Eq. 5) and the posture is `q = W σ + q̄` (Eq. 3);
//! between model steps the posture holds. The synergy coordinates `z` are `σ`. Everything is
//! sized at construction: a call allocates nothing. A rejected sample (wrong channel count, NaN)
//! never reaches the state (the pipeline checks inputs first), so the stream keeps its last
//! valid state.

use crate::filter::{EmgConditioner, Fir};
use crate::lti::Lti;
use faer::MatMut;
use nalgebra::{DMatrix, DVector};
use synhand_core::error::SynergyError;
use synhand_core::{InputKind, SynergySource};

/// A fitted EMG-driven model, as saved to JSON.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EmgLtiModel {
    /// EMG channel names (the source's inputs).
    pub channels: Vec<String>,
    /// The glove joints (the source hand's actuators).
    pub joints: Vec<String>,
    /// Raw EMG rate, Hz.
    pub emg_hz: f64,
    /// Eq. 5 at its own period (`model.dt`).
    pub model: Lti,
    /// `V` (channels × synergies) and the envelope mean.
    pub emg_basis: crate::pca::Basis,
    /// `W` (joints × synergies) and the mean posture, radians.
    pub kinematic_basis: crate::pca::Basis,
    /// The fraction of variance the synergies keep: of the EMG envelopes, of the glove joints.
    #[serde(default)]
    pub variance_explained: [f64; 2],
}

impl EmgLtiModel {
    /// Checks that every size agrees and every number is finite.
    pub fn check(&self) -> Result<(), String> {
        let (v, mv) = &self.emg_basis;
        let (w, mw) = &self.kinematic_basis;
        let m = &self.model;
        let bad = |what: &str| Err(format!("the model's {what} do not agree"));
        if v.nrows() != self.channels.len() || mv.len() != self.channels.len() {
            return bad("EMG basis and channel count");
        }
        if w.nrows() != self.joints.len() || mw.len() != self.joints.len() {
            return bad("kinematic basis and joint count");
        }
        if m.b.ncols() != v.ncols()
            || m.c.nrows() != w.ncols()
            || m.a.nrows() != m.a.ncols()
            || m.b.nrows() != m.a.nrows()
            || m.c.ncols() != m.a.nrows()
        {
            return bad("A, B, C and synergy counts");
        }
        let ratio = self.emg_hz * m.dt;
        if !(ratio.is_finite() && ratio >= 1.0 && (ratio - ratio.round()).abs() < 1e-9) {
            return Err(format!(
                "the EMG rate ({} Hz) must be a whole multiple of the model rate ({} Hz)",
                self.emg_hz,
                1.0 / m.dt
            ));
        }
        let finite = |x: &DMatrix<f64>| x.iter().all(|v| v.is_finite());
        if ![&m.a, &m.b, &m.c, v, w].into_iter().all(finite)
            || !mv.iter().chain(mw.iter()).all(|x| x.is_finite())
        {
            return Err("the model has non-finite numbers".into());
        }
        if !m.is_stable() {
            return Err(
                "the model's A is not stable (a pole on or outside the unit circle)".into(),
            );
        }
        Ok(())
    }
}

/// The streaming source.
pub struct EmgLtiSource {
    model: EmgLtiModel,
    conditioners: Vec<EmgConditioner>,
    anti_alias: Vec<Fir>,
    ratio: usize,
    count: usize,
    envelope: DVector<f64>,
    xi: DVector<f64>,
    x: DVector<f64>,
    next: DVector<f64>,
    sigma: DVector<f64>,
    posture: DVector<f64>,
}

impl EmgLtiSource {
    pub fn new(model: EmgLtiModel) -> Result<Self, String> {
        model.check()?;
        let ch = model.channels.len();
        let conditioners = (0..ch)
            .map(|_| EmgConditioner::new(model.emg_hz))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| e.to_string())?;
        let cut = 100f64.min(0.45 * model.emg_hz);
        let anti_alias = (0..ch)
            .map(|_| Fir::low_pass(24, cut, model.emg_hz))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| e.to_string())?;
        let (n, k, j) = (
            model.model.order(),
            model.model.inputs(),
            model.joints.len(),
        );
        let mut s = Self {
            ratio: (model.emg_hz * model.model.dt).round() as usize,
            count: 0,
            envelope: DVector::zeros(ch),
            xi: DVector::zeros(k),
            x: DVector::zeros(n),
            next: DVector::zeros(n),
            sigma: DVector::zeros(model.model.outputs()),
            posture: DVector::zeros(j),
            conditioners,
            anti_alias,
            model,
        };
        s.reset();
        Ok(s)
    }

    pub fn model(&self) -> &EmgLtiModel {
        &self.model
    }

    /// The hidden state `x`.
    pub fn state(&self) -> &DVector<f64> {
        &self.x
    }
}

impl SynergySource for EmgLtiSource {
    fn method(&self) -> &str {
        "emg-lti"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::EmgSample
    }
    fn input_names(&self) -> &[String] {
        &self.model.channels
    }
    fn synergy_dim(&self) -> usize {
        self.model.model.outputs()
    }
    fn posture_dim(&self) -> usize {
        self.model.joints.len()
    }

    fn decode(
        &mut self,
        input: &[f64],
        z: &mut [f64],
        posture: &mut [f64],
    ) -> Result<(), SynergyError> {
        synhand_core::synergy::check_decode(self, input, z, posture)?;
        for (c, &v) in input.iter().enumerate() {
            let e = self.conditioners[c].process(v);
            self.envelope[c] = self.anti_alias[c].process(e);
        }
        self.count += 1;
        if self.count >= self.ratio {
            self.count = 0;
            let (v, mv) = &self.model.emg_basis;
            let (w, mw) = &self.model.kinematic_basis;
            let m = &self.model.model;
            // ξ = Vᵀ (m − m̄)
            self.envelope -= mv;
            self.xi.gemv_tr(1.0, v, &self.envelope, 0.0);
            self.envelope += mv;
            // x ← A x + B ξ; σ = C x (Eq. 5: σ_k from x_k, then the state moves on)
            self.sigma.gemv(1.0, &m.c, &self.x, 0.0);
            self.next.gemv(1.0, &m.a, &self.x, 0.0);
            self.next.gemv(1.0, &m.b, &self.xi, 1.0);
            std::mem::swap(&mut self.x, &mut self.next);
            // q = W σ + q̄
            self.posture.copy_from(mw);
            self.posture.gemv(1.0, w, &self.sigma, 1.0);
        }
        posture.copy_from_slice(self.posture.as_slice());
        z.copy_from_slice(self.sigma.as_slice());
        Ok(())
    }

    fn synergy_matrix(&self, _z: &[f64], mut s: MatMut<'_, f64>) -> Result<(), SynergyError> {
        let w = &self.model.kinematic_basis.0;
        for r in 0..w.nrows() {
            for c in 0..w.ncols() {
                s[(r, c)] = w[(r, c)];
            }
        }
        Ok(())
    }

    fn synergy_matrix_is_constant(&self) -> bool {
        true
    }

    /// The hand at its mean posture, the state at zero, the filters empty.
    fn reset(&mut self) {
        for c in &mut self.conditioners {
            c.reset();
        }
        for f in &mut self.anti_alias {
            f.reset();
        }
        self.count = 0;
        self.x.fill(0.0);
        self.sigma.fill(0.0);
        self.posture.copy_from(&self.model.kinematic_basis.1);
    }

    fn model_json(&self) -> Option<serde_json::Value> {
        serde_json::to_value(&self.model).ok()
    }
}
