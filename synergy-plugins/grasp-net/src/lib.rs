//! # synhand-grasp-net
//!
//! Neural grasp synthesis with postural synergies (Ficuciello et al. 2013): object features and a
//! task go in, the weights of three postural synergies come out, and a hand closes on the object.
//!
//! ```text
//!  generator (objects.rs, generator.rs): close the DEXMART-like hand on spheres and cylinders,
//!      each link stopping at contact, in power and in precision
//!    → 36 grasps → PCA, 3 components: c̄, E                                 (§2.2)
//!    → 48 grasps (12 spheres + 12 cylinders, 2–9.3 cm, × power/precision)
//!    → targets α = E†(c − c̄)                                                (Eq. 5)
//!    → net 3-5(tanh)-3(linear), min–max, Nguyen–Widrow, Levenberg–Marquardt,
//!      70/15/15 seeded split, early stopping                                 (§2.3)
//!    → 8 held-out objects: e = ‖cᵢ − cₙᵢ‖ / 15                              (Eq. 3)
//!    → reach to grasp: c̄ → ĉ₀ (3 s) → ĉᵢ (3 s), α linear                    (§3.3)
//! ```
//!
//! The source is `grasp-net` (input: diameter m, height m, precision flag); its hand is
//! `dexmart` (hand-plugins/urdf). Config:
//! ```toml
//! [source]
//! hand = "dexmart"
//! [synergy]
//! method = "grasp-net"
//! model = "models/grasp-net-seed1.json"   # saved by `synhand grasp-net train -o ...`
//! # train = { seed = 1 }                  # or: generate and train at load (~2 s)
//! ```

pub mod generator;
pub mod model;
pub mod net;
pub mod objects;
pub mod source;
pub mod train;

pub use model::{evaluate, fit, Evaluation, Fit, GraspNetModel};
pub use source::GraspNetSource;

use serde::{Deserialize, Serialize};
use synhand_core::registry::{Plugin, Registry, SynergyContext};
use synhand_core::{HandKinematics, SynergySource};

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct Train {
    seed: u64,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct GraspNetParams {
    #[serde(default)]
    model: Option<String>,
    #[serde(default)]
    train: Option<Train>,
}

/// Registers the `grasp-net` synergy source.
pub struct GraspNetPlugin;

/// Checks that `model` was trained on a hand with `hand`'s actuators, in its order.
pub fn hand_matches(model: &GraspNetModel, hand: &dyn HandKinematics) -> Result<(), String> {
    let names: Vec<&str> = hand.actuators().iter().map(|a| a.name.as_str()).collect();
    if names
        != model
            .synergies
            .actuators
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
    {
        return Err(format!(
            "the model was trained on hand `{}` with actuators {:?}, but the configured hand `{}` has {names:?}: configure the hand it was trained on in [source] (`hand = \"dexmart\"` for the shipped models)",
            model.hand,
            model.synergies.actuators,
            hand.name(),
        ));
    }
    Ok(())
}

impl Plugin for GraspNetPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<GraspNetParams>(synhand_core::SectionKind::Synergy, "grasp-net");
        registry.register_synergy(
            "grasp-net",
            "neural grasp synthesis (Ficuciello et al. 2013): diameter, height, precision flag -> 3-5-3 net -> 3 synergy weights -> DEXMART-like hand posture",
            Box::new(|ctx: &SynergyContext<'_>| {
                let p: GraspNetParams = ctx.section.params()?;
                let model = match (&p.model, &p.train) {
                    (Some(f), None) => {
                        let m: GraspNetModel =
                            ctx.section.read_json_model("model", f, "a grasp-net model")?;
                        m.check().map_err(|e| {
                            ctx.section.error("model", format!("{}: {e}", ctx.section.resolve_path(f).display()))
                        })?;
                        m
                    }
                    (None, Some(t)) => {
                        let settings = train::TrainSettings {
                            seed: t.seed,
                            ..Default::default()
                        };
                        fit(ctx.hand.as_ref(), &settings)
                            .map_err(|e| ctx.section.error("train", e))?
                            .model
                    }
                    _ => {
                        return Err(ctx
                            .section
                            .error("model", "give exactly one of `model = \"file.json\"` and `train = { seed = N }`")
                            .into())
                    }
                };
                hand_matches(&model, ctx.hand.as_ref()).map_err(|m| ctx.section.name_error(m))?;
                let s = GraspNetSource::new(model).map_err(|e| ctx.section.error("model", e))?;
                Ok(Box::new(s) as Box<dyn SynergySource>)
            }),
        );
    }
}
