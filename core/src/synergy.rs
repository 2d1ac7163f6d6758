//! Synergy sources: low-dimensional inputs to postures of the hand the synergies live on.
//!
//! A source separates three things:
//! - its **input** `u` (what arrives each step: synergy coordinates, grasp parameters, object
//!   features, an EMG sample; see [`InputKind`]);
//! - its **synergy coordinates** `z` (the latent point the posture is generated from; for PCA and
//!   GPLVM `z = u`, for the grasp net `z` is the net's output α, for the EMG model the state's
//!   output σ);
//! - the **posture** `q_h` in the source hand's actuator space (radians).
//!
//! `S = ∂q_h/∂z` is the local synergy matrix that velocity-level mappings use
//! (`q̇_h = S ż`).

use crate::error::SynergyError;
use faer::MatMut;

/// What a source's input is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InputKind {
    /// Synergy coordinates `z` directly (PCA, GPLVM, fixed bases).
    SynergyCoordinates,
    /// Grasp parameters (the muscle model's five parameters in [0, 1]).
    GraspParameters,
    /// Object features (the grasp net: diameter, height, precision flag).
    ObjectFeatures,
    /// One sample of every EMG channel (the EMG-driven LTI model, which has state).
    EmgSample,
    /// Hand landmarks in metres (21 points, x, y, z each: the `keypoints` source).
    Keypoints,
    /// One raw reading per sensor of a data glove (the `glove` source), in the glove's units.
    GloveSample,
}

/// A synergy source. Implementations must not allocate in `decode` or `synergy_matrix`.
pub trait SynergySource: Send {
    /// The method's registered name (`pca`, `gplvm`, ...).
    fn method(&self) -> &str;
    /// What the input is.
    fn input_kind(&self) -> InputKind;
    /// One name per input component (for CSV headers and error messages).
    fn input_names(&self) -> &[String];
    /// The range each input component must lie in; `(-inf, inf)` by default.
    fn input_range(&self, _index: usize) -> (f64, f64) {
        (f64::NEG_INFINITY, f64::INFINITY)
    }
    /// Dimension of the synergy coordinates `z`.
    fn synergy_dim(&self) -> usize;
    /// Dimension of the posture (the source hand's actuator count).
    fn posture_dim(&self) -> usize;

    /// Input dimension.
    fn input_dim(&self) -> usize {
        self.input_names().len()
    }

    /// Produces the posture (and the synergy coordinates it came from) for `input`.
    ///
    /// Stateful sources advance their state by one sample, which is why this takes `&mut self`.
    fn decode(
        &mut self,
        input: &[f64],
        z: &mut [f64],
        posture: &mut [f64],
    ) -> Result<(), SynergyError>;

    /// The synergy coordinates that best explain `posture`, where the method has an inverse.
    fn encode(&self, _posture: &[f64], _z: &mut [f64]) -> Result<(), SynergyError> {
        Err(SynergyError::NotInvertible(self.method().to_string()))
    }

    /// The synergy coordinates that best explain `posture` while keeping the reconstruction inside
    /// `limits` (Xu et al., Eq. 19), where the method supports it.
    fn encode_within_limits(
        &self,
        _posture: &[f64],
        _limits: &[[f64; 2]],
        _z: &mut [f64],
    ) -> Result<(), SynergyError> {
        Err(SynergyError::NotInvertible(format!(
            "{} (limit-constrained encode)",
            self.method()
        )))
    }

    /// The local synergy matrix `S = ∂q_h/∂z` at `z` (`posture_dim × synergy_dim`).
    fn synergy_matrix(&self, z: &[f64], s: MatMut<'_, f64>) -> Result<(), SynergyError>;

    /// `true` when `S` does not depend on `z` (linear sources), so a pipeline computes it once.
    fn synergy_matrix_is_constant(&self) -> bool {
        false
    }

    /// Back to the initial state (stateful sources).
    fn reset(&mut self) {}

    /// For sources that track a target given as their input (the EMG controller): how far the
    /// last step's synergy coordinates were from it (max abs). `None` for the others.
    fn tracking_error(&self) -> Option<f64> {
        None
    }

    /// The fitted model as JSON, for sources fitted from data (what `synhand fit` saves).
    fn model_json(&self) -> Option<serde_json::Value> {
        None
    }

    /// Figures of the fit (singular values, variance ratios, ...), as JSON.
    fn fit_report(&self) -> Option<serde_json::Value> {
        None
    }
}

/// How well a source reproduces a set of postures: each posture is encoded, decoded again, and
/// compared (Xu et al., Eq. 5 and 18).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Reconstruction {
    /// Per posture: label and `‖j_i − j̃_i‖` in radians.
    pub errors_rad: Vec<(String, f64)>,
    /// `ξ = Σ_i ‖j_i − j̃_i‖ / N` (Eq. 18), radians.
    pub xi_rad: f64,
    /// `ξ` in degrees (the paper's unit).
    pub xi_deg: f64,
    /// Whether the limit-constrained encode (Eq. 19) was used.
    pub within_limits: bool,
}

/// Reconstructs every posture of `set` through `source` (`encode` then `decode`, or the
/// limit-constrained encode when `limits` is given) and reports the errors.
pub fn reconstruct(
    source: &mut dyn SynergySource,
    set: &crate::table::PostureSet,
    limits: Option<&[[f64; 2]]>,
) -> Result<Reconstruction, SynergyError> {
    if source.input_kind() != InputKind::SynergyCoordinates {
        return Err(SynergyError::NotInvertible(format!(
            "{} (its input is not its synergy coordinates, so a posture cannot be re-generated from them)",
            source.method()
        )));
    }
    let d = source.posture_dim();
    check_dim(
        source.method(),
        "posture table rows",
        set.postures.nrows(),
        d,
    )?;
    let nz = source.synergy_dim();
    let mut z = vec![0.0; nz];
    let mut zz = vec![0.0; nz];
    let mut back = vec![0.0; d];
    let mut errors = Vec::with_capacity(set.len());
    for n in 0..set.len() {
        let q: Vec<f64> = (0..d).map(|r| set.postures[(r, n)]).collect();
        match limits {
            Some(l) => source.encode_within_limits(&q, l, &mut z)?,
            None => source.encode(&q, &mut z)?,
        }
        source.decode(&z, &mut zz, &mut back)?;
        let e = q
            .iter()
            .zip(&back)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        errors.push((set.labels[n].clone(), e));
    }
    let xi = errors.iter().map(|e| e.1).sum::<f64>() / errors.len().max(1) as f64;
    Ok(Reconstruction {
        errors_rad: errors,
        xi_rad: xi,
        xi_deg: xi.to_degrees(),
        within_limits: limits.is_some(),
    })
}

/// Reads a fitted model saved as JSON (`what` names the kind, for the error).
pub fn load_model<T: serde::de::DeserializeOwned>(
    path: &std::path::Path,
    what: &str,
) -> Result<T, SynergyError> {
    let text = crate::output::read_input(path).map_err(|e| SynergyError::Model {
        file: path.to_path_buf(),
        message: format!("cannot read: {e}"),
    })?;
    serde_json::from_str(&text).map_err(|e| SynergyError::Model {
        file: path.to_path_buf(),
        message: format!("not a {what} model: {e}"),
    })
}

/// Checks that a model fitted on hand `model_hand` with `model_actuators` fits `hand`.
pub fn check_model_hand(
    path: &std::path::Path,
    model_hand: &str,
    model_actuators: &[String],
    hand: &dyn crate::hand::HandKinematics,
) -> Result<(), SynergyError> {
    if model_hand != hand.name() {
        return Err(SynergyError::Model {
            file: path.to_path_buf(),
            message: format!(
                "the model was fitted on hand `{model_hand}`, but the configured hand is `{}`: \
                 fit a model on this hand, or configure hand `{model_hand}`",
                hand.name()
            ),
        });
    }
    let names: Vec<&str> = hand.actuators().iter().map(|a| a.name.as_str()).collect();
    if model_actuators
        .iter()
        .map(|s| s.as_str())
        .collect::<Vec<_>>()
        != names
    {
        return Err(SynergyError::Model {
            file: path.to_path_buf(),
            message: format!(
                "the model is for hand `{model_hand}` with actuators {model_actuators:?}, but the configured hand `{}` has {names:?}",
                hand.name()
            ),
        });
    }
    Ok(())
}

/// The one check of the slices a [`SynergySource::decode`] receives: the input, the synergy
/// coordinates and the posture each of the source's own length. Every source calls it first;
/// the pipeline checks the values (finite, in range) before it calls the source.
pub fn check_decode<S: SynergySource + ?Sized>(
    source: &S,
    input: &[f64],
    z: &[f64],
    posture: &[f64],
) -> Result<(), SynergyError> {
    check_dim(source.method(), "input", input.len(), source.input_dim())?;
    check_dim(
        source.method(),
        "synergy coordinates",
        z.len(),
        source.synergy_dim(),
    )?;
    check_dim(
        source.method(),
        "posture",
        posture.len(),
        source.posture_dim(),
    )
}

/// Checks a slice length for a source.
pub fn check_dim(
    source: &str,
    what: &'static str,
    got: usize,
    expected: usize,
) -> Result<(), SynergyError> {
    if got == expected {
        Ok(())
    } else {
        Err(SynergyError::Dimension {
            source_name: source.to_string(),
            what,
            got,
            expected,
        })
    }
}
