//! The `grasp-net` synergy source: object features in, synergy weights α out (the network), and
//! the posture `ĉ = c̄ + E α` (Eq. 4). Stateless and allocation-free per step.

use crate::model::{GraspNetModel, SYNERGIES};
use faer::MatMut;
use synhand_core::{InputKind, LinearSynergies, SynergyError, SynergySource};

/// A trained grasp net as a synergy source.
pub struct GraspNetSource {
    model: GraspNetModel,
    synergies: LinearSynergies,
    input_names: Vec<String>,
}

impl GraspNetSource {
    pub fn new(model: GraspNetModel) -> Result<Self, String> {
        model.check()?;
        Ok(Self {
            synergies: model.linear_synergies()?,
            model,
            input_names: vec!["diameter_m".into(), "height_m".into(), "precision".into()],
        })
    }

    pub fn model(&self) -> &GraspNetModel {
        &self.model
    }
}

impl SynergySource for GraspNetSource {
    fn method(&self) -> &str {
        "grasp-net"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::ObjectFeatures
    }
    fn input_names(&self) -> &[String] {
        &self.input_names
    }
    /// [`GraspNetModel::input_range`]: the sizes the net was trained on and the flag's [0, 1].
    /// Inside the box it saw only spheres (height = diameter) and 20 cm cylinders; other heights
    /// are its interpolation between the two.
    fn input_range(&self, index: usize) -> (f64, f64) {
        self.model.input_range(index)
    }
    fn synergy_dim(&self) -> usize {
        SYNERGIES
    }
    fn posture_dim(&self) -> usize {
        self.model.synergies.actuators.len()
    }
    fn decode(
        &mut self,
        input: &[f64],
        z: &mut [f64],
        posture: &mut [f64],
    ) -> Result<(), SynergyError> {
        synhand_core::synergy::check_decode(self, input, z, posture)?;
        let alpha = self.model.net.predict(&[input[0], input[1], input[2]]);
        z.copy_from_slice(&alpha);
        self.synergies.reconstruct(z, posture);
        Ok(())
    }
    /// `α = E†(c − c̄)` (Eq. 5).
    fn encode(&self, posture: &[f64], z: &mut [f64]) -> Result<(), SynergyError> {
        self.synergies.encode(posture, z)
    }
    fn synergy_matrix(&self, z: &[f64], s: MatMut<'_, f64>) -> Result<(), SynergyError> {
        self.synergies.synergy_matrix(z, s)
    }
    fn synergy_matrix_is_constant(&self) -> bool {
        true
    }
    fn model_json(&self) -> Option<serde_json::Value> {
        serde_json::to_value(&self.model).ok()
    }
    fn fit_report(&self) -> Option<serde_json::Value> {
        Some(serde_json::json!({
            "variance_ratio": self.model.variance_ratio,
            "training": self.model.training,
        }))
    }
}
