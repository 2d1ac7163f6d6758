//! # synhand-emg-lti
//!
//! EMG-driven dynamic synergies after "Relating postural synergies to low-D muscular
//! activations" (the paper in `shared/papers/emg-lti-muscular-activations-synergies.md`): an LTI
//! model (Eq. 5) from 5 muscle synergies of 8 EMG channels to 5 kinematic synergies of a
//! 22-sensor glove, and the output-regulation controller of Eq. 6–8.
//!
//! - [`filter`]: the EMG conditioning and the resampling FIR, designed in code.
//! - [`pca`]: Eq. 1–4.
//! - [`subspace`] (PO-MOESP) then [`pem`] (prediction error, Levenberg–Marquardt), with the order
//!   chosen on validation data in [`identify`].
//! - [`control`]: the continuous equivalent (exact inverse ZOH), MIMO pole placement, `G`.
//! - [`synthetic`]: recordings from a known system, to test identification against the truth.
//! - [`source`]: `method = "emg-lti"`, one EMG sample in, a posture out, no allocation.
//!
//! Identification runs at 100 Hz, not at the EMG's 1 kHz: with an 8 Hz input, subspace methods
//! are ill-conditioned at 1 kHz (METHOD-NOTES); the source conditions EMG at 1 kHz and steps the
//! model every tenth sample.
//!
//! ```toml
//! [source]
//! hand = "cyberglove"            # the 22 glove sensors as a hand (synhand-hand-cyberglove)
//! [synergy]
//! method = "emg-lti"
//! model = "my-model.json"        # saved by `synhand emg-lti identify -o`
//! # or: synthetic = { seed = 1 } # identify a seeded synthetic recording at load (order 8)
//! ```
//!
//! ## Bringing real data
//!
//! [`io`] reads a synchronised recording as two CSV files: EMG (a `t` column in seconds, then
//! one column per channel, raw volts or any linear unit, at a constant rate of at least 1 kHz)
//! and glove (a `t` column, then the 22 joints in radians, at a constant rate). Ninapro's and
//! KIN-MUS UJI's MATLAB files hold the same signals; export their `emg` and `glove` arrays with
//! timestamps to these CSVs.

pub mod control;
pub mod filter;
pub mod identify;
pub mod io;
pub mod lti;
mod normal;
pub mod pca;
pub mod pem;
mod sensitivity;
mod small_lu;
pub mod source;
pub mod subspace;
pub mod synthetic;
pub mod tracking;

use serde::{Deserialize, Serialize};
use synhand_core::registry::{Plugin, Registry, SynergyContext};
use synhand_core::SynergySource;

pub use source::{EmgLtiModel, EmgLtiSource};

/// The CyberGlove II's 22 sensors (the paper's glove), in the model's joint order: the
/// `cyberglove` hand's actuators (`synhand-hand-cyberglove`).
pub use synhand_hand_cyberglove::CYBERGLOVE_JOINTS;

/// The 8 muscles the paper records.
pub const MUSCLES: [&str; 8] = [
    "extensor_carpi_ulnaris",
    "extensor_carpi_radialis",
    "flexor_carpi_ulnaris",
    "flexor_carpi_radialis",
    "extensor_digitorum",
    "flexor_digitorum_superficialis",
    "abductor_pollicis_longus",
    "flexor_pollicis_brevis",
];

/// Identifies a model from a synchronised recording ([`io`]): EMG of any channel count at
/// ≥ 1 kHz, glove joints in radians; the record is split into `trials` equal parts for training,
/// validation and test (see [`identify`]).
pub fn identify_recording(
    emg: &io::Record,
    glove: &io::Record,
    trials: usize,
    max_order: usize,
) -> Result<(EmgLtiModel, identify::Identified), String> {
    if emg.names.len() < synthetic::SYNERGIES || glove.names.len() < synthetic::SYNERGIES {
        return Err(format!(
            "{} EMG channels and {} glove joints: the model needs at least {} of each",
            emg.names.len(),
            glove.names.len(),
            synthetic::SYNERGIES
        ));
    }
    // The two recordings share the `t` clock: keep the time both cover, and refuse two that
    // never overlap (their samples would be paired with no relation in time).
    let (from, to) = (
        emg.start_s.max(glove.start_s),
        emg.end_s().min(glove.end_s()),
    );
    if to - from < 1.0 {
        return Err(format!(
            "the EMG ({:.3} to {:.3} s) and the glove ({:.3} to {:.3} s) recordings {}: they \
             must be recorded together, on one clock (`t`, seconds)",
            emg.start_s,
            emg.end_s(),
            glove.start_s,
            glove.end_s(),
            if to <= from {
                "never overlap in time".to_string()
            } else {
                format!(
                    "overlap for {:.3} s only; at least 1 s is needed",
                    to - from
                )
            }
        ));
    }
    let (emg, glove) = (&emg.window(from, to), &glove.window(from, to));
    let m = synthetic::envelopes_at(&emg.data, emg.rate_hz).map_err(|e| e.to_string())?;
    let vb = pca::fit(&m, synthetic::SYNERGIES);
    let xi = pca::project(&m, &vb);
    let (sigma, wb) =
        synthetic::kinematic_synergies_at(&glove.data, glove.rate_hz, xi.nrows(), None)
            .map_err(|e| e.to_string())?;
    let n = xi.nrows().min(sigma.nrows());
    let (xi, sigma) = (xi.rows(0, n).into_owned(), sigma.rows(0, n).into_owned());
    let id = identify::identify(
        &xi,
        &sigma,
        trials,
        1.0 / synthetic::MODEL_HZ,
        max_order,
        20,
    )
    .map_err(|e| e.to_string())?;
    let model = EmgLtiModel {
        channels: emg.names.clone(),
        joints: glove.names.clone(),
        emg_hz: emg.rate_hz.round(),
        model: id.model.clone(),
        variance_explained: [pca::explained(&m, &vb), pca::explained(&glove.data, &wb)],
        emg_basis: vb,
        kinematic_basis: wb,
    };
    model.check()?;
    Ok((model, id))
}

/// What produced a synthetic recording.
#[derive(Debug, Clone)]
pub struct SyntheticTruth {
    /// The true system, from the muscle synergies to its own output coordinates.
    pub system: lti::Lti,
    /// Its outputs to glove joints: `q = w σ + mean`.
    pub glove_basis: pca::Basis,
}

impl SyntheticTruth {
    /// The DC-gain check of METHOD-NOTES: the controller's steady input for `sigma_d`, fed to
    /// the true plant, against the posture the model promises (`W σ_d`); the largest joint
    /// difference, radians. Both are displacements from each one's mean posture, so the number
    /// measures the DC-gain mismatch only.
    pub fn dc_error(
        &self,
        model: &EmgLtiModel,
        controller: &control::Controller,
        sigma_d: &nalgebra::DVector<f64>,
    ) -> Option<f64> {
        let u = controller.steady_input(sigma_d);
        let plant = &self.glove_basis.0 * self.system.dc_gain()? * u;
        let promised = &model.kinematic_basis.0 * sigma_d;
        Some((plant - promised).abs().max())
    }
}

/// A seeded synthetic recording identified into a model, through the same
/// [`identify_recording`] a real recording takes (orders 1..=12): (model, the identification
/// report, the truth).
pub fn synthetic_model(
    seed: u64,
    order: usize,
    trials: usize,
) -> Result<(EmgLtiModel, identify::Identified, SyntheticTruth), String> {
    let rec = synthetic::recording(order, trials, seed);
    let (model, id) = identify_recording(&rec.emg_record(), &rec.glove_record(), trials, 12)?;
    Ok((model, id, rec.into_truth()))
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct Synthetic {
    seed: u64,
    #[serde(default = "default_order")]
    order: usize,
    #[serde(default = "default_trials")]
    trials: usize,
}
fn default_order() -> usize {
    8
}
fn default_trials() -> usize {
    30
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct EmgLtiParams {
    #[serde(default)]
    model: Option<String>,
    #[serde(default)]
    synthetic: Option<Synthetic>,
}

/// Registers the `emg-lti` source (its glove's hand, `cyberglove`, is `synhand-hand-cyberglove`'s).
pub struct EmgLtiPlugin;

impl Plugin for EmgLtiPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<EmgLtiParams>(synhand_core::SectionKind::Synergy, "emg-lti");
        registry.register_synergy(
            "emg-lti",
            "EMG-driven LTI synergies: 8 EMG channels -> 5 muscle synergies -> order-n model -> 5 kinematic synergies -> 22 glove joints",
            Box::new(|ctx: &SynergyContext<'_>| {
                let p: EmgLtiParams = ctx.section.params()?;
                let model = match (&p.model, &p.synthetic) {
                    (Some(f), None) => {
                        ctx.section.read_json_model::<EmgLtiModel>("model", f, "an emg-lti model")?
                    }
                    (None, Some(s)) => {
                        if !(1..=12).contains(&s.order) || s.trials < 5 {
                            return Err(ctx
                                .section
                                .error("synthetic", "expected order in 1..=12 and trials >= 5")
                                .into());
                        }
                        synthetic_model(s.seed, s.order, s.trials)
                            .map_err(|e| ctx.section.error("synthetic", e))?
                            .0
                    }
                    _ => {
                        return Err(ctx
                            .section
                            .error("model", "give exactly one of `model = \"file.json\"` and `synthetic = { seed = N }`")
                            .into())
                    }
                };
                let names: Vec<&str> = ctx.hand.actuators().iter().map(|a| a.name.as_str()).collect();
                if names != model.joints.iter().map(|s| s.as_str()).collect::<Vec<_>>() {
                    return Err(ctx
                        .section
                        .name_error(format!(
                            "the model's joints are the glove's {} ({}...), but hand `{}` has actuators {:?}: use `hand = \"cyberglove\"` in [source]",
                            model.joints.len(),
                            model.joints.first().map(|s| s.as_str()).unwrap_or(""),
                            ctx.hand.name(),
                            names
                        ))
                        .into());
                }
                let s = EmgLtiSource::new(model).map_err(|e| ctx.section.error("model", e))?;
                Ok(Box::new(s) as Box<dyn SynergySource>)
            }),
        );
        registry
            .describe_params::<TrackParams>(synhand_core::SectionKind::Synergy, "emg-lti-track");
        registry.register_synergy(
            "emg-lti-track",
            "the EMG-LTI output-regulation controller (Eq. 7) as a stage: a desired synergy posture in, the identified model's closed-loop posture out",
            Box::new(|ctx: &SynergyContext<'_>| {
                let p: TrackParams = ctx.section.params()?;
                let model = ctx
                    .section
                    .read_json_model::<EmgLtiModel>("model", &p.model, "an emg-lti model")?;
                let names: Vec<&str> = ctx.hand.actuators().iter().map(|a| a.name.as_str()).collect();
                if names != model.joints.iter().map(|s| s.as_str()).collect::<Vec<_>>() {
                    return Err(ctx
                        .section
                        .name_error(format!(
                            "the model's joints are the glove's {}, but hand `{}` has other actuators: use `hand = \"cyberglove\"` in [source]",
                            model.joints.len(),
                            ctx.hand.name()
                        ))
                        .into());
                }
                let poles: Option<Vec<(f64, f64)>> =
                    p.poles.as_ref().map(|v| v.iter().map(|&[re, im]| (re, im)).collect());
                let dt = p.rate_hz.map_or(model.model.dt, |r| 1.0 / r);
                let s = tracking::EmgLtiTracking::new(&model, poles.as_deref(), dt)
                    .map_err(|e| ctx.section.error(if p.poles_given() { "poles" } else { "model" }, e.to_string()))?;
                Ok(Box::new(s) as Box<dyn SynergySource>)
            }),
        );
    }
}

/// Parameters of `emg-lti-track`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrackParams {
    /// The identified model (what `synhand emg-lti identify -o` writes), relative to the config.
    pub model: String,
    /// Closed-loop poles `[re, im]`, rad/s; default −4 … −(n + 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poles: Option<Vec<[f64; 2]>>,
    /// The rate the stage is stepped at, Hz: set it to `[pipeline] rate_hz` (default: the
    /// model's own rate).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
}

impl TrackParams {
    fn poles_given(&self) -> bool {
        self.poles.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recordings_that_never_overlap_in_time_are_refused() {
        let rec = synthetic::recording(4, 3, 1);
        let emg = rec.emg_record();
        let mut glove = rec.glove_record();
        glove.start_s = emg.end_s() + 5.0;
        let e = identify_recording(&emg, &glove, 3, 8).unwrap_err();
        assert!(e.contains("never overlap in time"), "{e}");
        glove.start_s = emg.end_s() - 0.5;
        let e = identify_recording(&emg, &glove, 3, 8).unwrap_err();
        assert!(e.contains("overlap for 0.500 s only"), "{e}");
    }
}
