//! # synhand-core
//!
//! The traits, config schema, registry and pipeline of synhand, a framework for programming robot
//! hands in a few *synergies* independently of the device.
//!
//! ```text
//!  input ──SynergySource──▶ source-hand posture q_h (+ S_h = ∂q_h/∂z)
//!        ──MappingStrategy──▶ target-hand posture q_r ──clamp──▶ actuator command
//! ```
//!
//! - [`HandKinematics`]: joints, actuators, couplings, reference points, FK and Jacobian.
//! - [`SynergySource`]: input → posture, `encode`, the local synergy matrix.
//! - [`MappingStrategy`]: source motion → target posture, possibly with state.
//! - [`Config`] and [`Registry`]: everything composed from a TOML file.
//! - [`Pipeline`]: one allocation-free `step(input) -> command`.
//!
//! Units are SI inside: radians, metres, seconds.

pub mod config;
pub mod contact;
pub mod error;
pub mod grasp;
pub mod hand;
pub mod linalg;
pub mod linear;
pub mod mapping;
pub mod output;
pub mod pipeline;
pub mod progress;
pub mod registry;
pub mod rng;
pub mod roles;
pub mod runtime;
pub mod schema;
pub mod synergy;
pub mod table;
pub mod threads;
pub mod tree;
#[cfg(feature = "ipc")]
pub mod wire;

pub use config::{Config, InitialPosture, NamedPosture, Section, SectionKind};
pub use error::{ConfigError, Error, HandError, MappingError, StepError, SynergyError};
pub use hand::{
    ActuatorInfo, Coupling, FingerChain, HandKinematics, JointInfo, JointKind, JointSpaceHand,
    LinkMesh, ReferencePoint,
};
pub use linear::{LinearSynergies, LinearSynergiesModel};
pub use mapping::{MappingStrategy, SourceMotion};
pub use pipeline::{Pipeline, StepReport};
pub use registry::{Dataset, Plugin, Registry};
pub use runtime::{
    FeedbackSettings, RealtimeSettings, RuntimeSettings, SimSettings, StaleBehaviour, WaitMode,
};
pub use synergy::{reconstruct, InputKind, Reconstruction, SynergySource};
pub use table::{AngleUnit, PostureSet};
pub use tree::{BasePose, KinematicTree, KinematicTreeBuilder, ReferencePointSpec};

pub use faer;
pub use nalgebra;
