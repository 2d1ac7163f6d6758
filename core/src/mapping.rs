//! Mapping strategies: motion of the source hand to motion of the target hand.

use crate::error::MappingError;
use faer::{MatMut, MatRef};

/// What a mapping sees of the source hand at one step.
#[derive(Debug, Clone, Copy)]
pub struct SourceMotion<'a> {
    /// Source-hand posture `q_h` (actuator space).
    pub posture: &'a [f64],
    /// `q̇_h`, by finite difference over the step (zero at the first step).
    pub velocity: &'a [f64],
    /// Synergy coordinates `z`.
    pub z: &'a [f64],
    /// `ż`, by finite difference over the step.
    pub z_velocity: &'a [f64],
    /// `S_h = ∂q_h/∂z` at `z`, when the mapping asked for it ([`MappingStrategy::needs_synergy_matrix`]);
    /// a `0 × 0` view otherwise.
    pub synergy_matrix: MatRef<'a, f64>,
    /// Step length in seconds.
    pub dt: f64,
}

/// Maps source-hand motion to a target-hand posture (target actuator space).
///
/// Strategies are built with both hands' kinematics, so they can use Jacobians and reference
/// points. They may keep state (velocity-level methods integrate). Implementations must not
/// allocate in [`map`](Self::map).
pub trait MappingStrategy: Send {
    /// The registered name (`identity`, `joint-to-joint`, ...).
    fn method(&self) -> &str;

    /// Whether [`SourceMotion::synergy_matrix`] must be filled in.
    fn needs_synergy_matrix(&self) -> bool {
        false
    }

    /// Sets the initial state: called once before the first step, with the first source posture
    /// and the target posture the hand starts from.
    fn reset(
        &mut self,
        _source_posture: &[f64],
        _target_posture: &[f64],
    ) -> Result<(), MappingError> {
        Ok(())
    }

    /// Writes the target posture for this step.
    fn map(&mut self, motion: &SourceMotion<'_>, target: &mut [f64]) -> Result<(), MappingError>;

    /// Tells an incremental strategy what was actually commanded (after clamping), so that it
    /// integrates from the hand's real command rather than from its own unclamped state.
    fn commanded(&mut self, _command: &[f64]) {}

    /// What the last [`map`](Self::map) computed besides the target posture, as JSON, for
    /// viewers and logs (the virtual-sphere mapping's two spheres and their scale); `None` (the
    /// default) where there is nothing more to show. Not called in a control step (it may
    /// allocate).
    fn inspect(&self) -> Option<serde_json::Value> {
        None
    }

    /// The mapped synergies `S_r = ∂q_r/∂z` (target actuators × synergies) at the current
    /// state: how the target's posture moves per unit of synergy coordinate through this
    /// mapping, given the source posture `q_h` and its `S_h = ∂q_h/∂z` (HANDS.DVI §3: the
    /// robot's synergies are the human's mapped, `q̇_r = S_r ż`). Writes `s_r` and returns
    /// `true`; `false` (the default) where the mapping cannot say, and then a grasp analysis
    /// commands the target's joints instead. Not called in a control step (it may allocate).
    fn target_synergy_matrix(
        &mut self,
        _source_posture: &[f64],
        _s_h: MatRef<'_, f64>,
        _s_r: MatMut<'_, f64>,
    ) -> Result<bool, MappingError> {
        Ok(false)
    }
}
