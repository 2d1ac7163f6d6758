//! # synhand-virtual-sphere
//!
//! Object-based mapping of synergies between hands with dissimilar kinematics (HANDS.DVI, §3):
//! the `virtual-sphere` mapping strategy ([`mapping`]), its fingertip-IK baseline `fingertip`
//! ([`fingertip`]), vector retargeting for comparison (`vector-retargeting`, [`vector`]: the
//! dex-retargeting / DexPilot cost), the exact minimum enclosing sphere ([`sphere`]) and the
//! fidelity report ([`fidelity`]).
//!
//! ```toml
//! [source]
//! hand = "paradigmatic"
//! [synergy]
//! method = "santello"
//! [target]
//! hand = "dlr-hit2"
//! [mapping]
//! method = "virtual-sphere"
//! rank_tolerance = "default"      # or { relative = 1e-6 } or { absolute = 1e-9 }
//! damping = 0.0                   # λ of the damped least-squares J_r^#
//! ```

pub mod fidelity;
pub mod fingertip;
pub mod mapping;
pub mod sphere;
pub mod vector;

pub use fingertip::{FingertipMapping, FingertipParams};
pub use mapping::{SphereMap, SphereState, VirtualSphereMapping, VirtualSphereParams};
pub use sphere::{min_enclosing_sphere, Sphere};
pub use vector::{VectorRetargeting, VectorRetargetingParams};

use synhand_core::registry::{MappingContext, Plugin, Registry};
use synhand_core::MappingStrategy;

/// Registers `virtual-sphere`, `fingertip` and `vector-retargeting`.
pub struct VirtualSpherePlugin;

impl Plugin for VirtualSpherePlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<VirtualSphereParams>(
            synhand_core::SectionKind::Mapping,
            "virtual-sphere",
        );
        registry
            .describe_params::<FingertipParams>(synhand_core::SectionKind::Mapping, "fingertip");
        registry.register_mapping(
            "virtual-sphere",
            "object-based mapping through virtual spheres (HANDS.DVI, Eq. 13), velocity level",
            Box::new(|ctx: &MappingContext<'_>| {
                let p: VirtualSphereParams = ctx.section.params()?;
                let m = SphereMap::new(ctx.source_hand.clone(), ctx.target_hand.clone(), p)
                    .map_err(|m| ctx.section.name_error(m))?;
                Ok(Box::new(VirtualSphereMapping::new(m)) as Box<dyn MappingStrategy>)
            }),
        );
        registry.register_mapping(
            "fingertip",
            "fingertip positions scaled about the virtual spheres, by damped least-squares IK (baseline)",
            Box::new(|ctx: &MappingContext<'_>| {
                let p: FingertipParams = ctx.section.params()?;
                let m = FingertipMapping::new(ctx.source_hand.clone(), ctx.target_hand.clone(), &p).map_err(|m| ctx.section.name_error(m))?;
                Ok(Box::new(m) as Box<dyn MappingStrategy>)
            }),
        );
        registry.describe_params::<VectorRetargetingParams>(
            synhand_core::SectionKind::Mapping,
            "vector-retargeting",
        );
        registry.register_mapping(
            "vector-retargeting",
            "palm-to-fingertip and thumb-to-fingertip vectors matched, scaled, by damped Gauss-Newton with a low-pass filter (dex-retargeting / DexPilot cost)",
            Box::new(|ctx: &MappingContext<'_>| {
                let p: VectorRetargetingParams = ctx.section.params()?;
                let m = VectorRetargeting::new(ctx.source_hand.clone(), ctx.target_hand.clone(), p)
                    .map_err(|m| ctx.section.name_error(m))?;
                Ok(Box::new(m) as Box<dyn MappingStrategy>)
            }),
        );
    }
}
