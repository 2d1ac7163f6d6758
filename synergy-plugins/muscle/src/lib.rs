//! # synhand-muscle
//!
//! The learning-free muscle model of D. Flavigné and V. Perdereau, "A Learning-free Method for
//! Anthropomorphic Grasping" (§III):
//!
//! - [`primary`]: the first level, the 22 × 29 primary synergy matrix from muscle activations to
//!   the DoFs of a human-like hand (Table I), its coefficients solved by linear programming from
//!   an editable constraint file, with a report of the constraints that bind.
//!
//! - [`secondary`]: the second level, five grasp parameters in [0, 1] → 29 activations
//!   (Eq. 5–7), the `f_i(P)` in a data file.
//!
//! - [`source`]: the `muscle` synergy source on the shipped Shadow hand (the remap of the 22
//!   DoFs onto its actuators, J1 + J2 coupled as the paper does).
//!
//! - [`taxonomy`]: the 33 Feix grasps with their five parameters (one rule per parameter), and
//!   requests (a grasp id, name or raw parameters, plus an optional contact scheme).
//!
//! - [`execution`]: a request executed from the current parameters by linear interpolation, each
//!   finger stopping at its first contact with an object primitive; which digits touched against
//!   the contact scheme.
//!
//! - [`scene`]: the paper's §IV grasps against a can-sized cylinder, each in a documented pose
//!   relative to the palm (`synhand muscle grasp`).
//!
//! ```toml
//! [source]
//! hand = "shadow"
//! [synergy]
//! method = "muscle"
//! constraints = "my-primary.toml"    # optional: default, the shipped data/primary.toml
//! functions = "my-secondary.toml"    # optional: default, the shipped data/secondary.toml
//! ```

pub mod execution;
pub mod primary;
pub mod scene;
pub mod secondary;
pub mod source;
pub mod taxonomy;

pub use primary::{PrimaryConstraints, PrimaryError, PrimarySolution};
pub use secondary::{check_parameters, ParameterError, SecondLevel, PARAMETERS};

use serde::{Deserialize, Serialize};
use synhand_core::registry::{NamedGrasps, Plugin, Registry, SynergyContext};

/// The `open` grasp of grasp programs under the muscle model: a power grasp of all four fingers,
/// thumb adducted, the hand open (closure 0) and the fingers spread (adduction 0).
pub const OPEN: [f64; 5] = [0.0, 1.0, 0.0, 0.0, 0.0];
use synhand_core::SynergySource;

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct MuscleParams {
    /// A primary constraint file (relative to the config), instead of the shipped one.
    #[serde(default)]
    constraints: Option<String>,
    /// A second-level function file, instead of the shipped one.
    #[serde(default)]
    functions: Option<String>,
}

/// Registers the `muscle` synergy source.
pub struct MusclePlugin;

impl Plugin for MusclePlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<MuscleParams>(synhand_core::SectionKind::Synergy, "muscle");
        registry.register_synergy(
            "muscle",
            "learning-free two-level muscle model (Flavigne & Perdereau): 5 grasp parameters -> 29 muscles -> 22 DoFs -> Shadow",
            Box::new(|ctx: &SynergyContext<'_>| {
                let p: MuscleParams = ctx.section.params()?;
                let primary = match &p.constraints {
                    Some(f) => PrimaryConstraints::load(&ctx.section.resolve_path(f)),
                    None => PrimaryConstraints::shipped(),
                }
                .map_err(|e| ctx.section.error("constraints", e.to_string()))?;
                let functions = p.functions.as_ref().map(|f| ctx.section.resolve_path(f));
                let second = SecondLevel::load(functions.as_deref(), &primary.muscles)
                    .map_err(|e| ctx.section.error("functions", e.to_string()))?;
                let s = source::MuscleSource::new(primary, second, ctx.hand.as_ref())
                    .map_err(|m| ctx.section.name_error(m))?;
                Ok(Box::new(s) as Box<dyn SynergySource>)
            }),
        );
        match taxonomy::grasps() {
            Ok(g) => {
                let mut grasps: Vec<(String, Vec<f64>)> = g
                    .into_iter()
                    .map(|g| (g.name, g.parameters.to_vec()))
                    .collect();
                grasps.push(("open".into(), OPEN.to_vec()));
                registry.register_named_grasps(NamedGrasps {
                    method: "muscle".into(),
                    origin: "the Feix taxonomy's 33 grasps".into(),
                    grasps,
                });
            }
            // The table is compiled in and tested; a broken edit shows here and in its tests.
            Err(e) => eprintln!("synhand-muscle: the taxonomy table does not parse: {e}"),
        }
    }
}
