//! The `[grasp]` section of a config: how grasps are judged by mechanics (contact model,
//! friction cones, stiffnesses, the squeeze). The analysis itself is in the `synhand-grasp`
//! crate; the object's own physical properties (mass, friction, contact stiffness) are in
//! `[object]` ([`ObjectProperties`]).
//!
//! ```toml
//! [object]
//! shape = "cylinder"
//! radius = 0.033
//! height = 0.115
//! mass = 0.2                   # kg; with a mass, close-until-contact steps squeeze
//! friction = 0.5               # Coulomb friction coefficient μ between fingers and object
//! stiffness = 1000.0           # contact stiffness, N/m (per contact, along each axis)
//!
//! [grasp]
//! contact_model = "hard-finger"  # frictionless | hard-finger | soft-finger
//! torsional_friction = 0.005   # soft finger: the largest torsional moment per newton of
//!                              # normal force, metres
//! torsional_stiffness = 0.01   # soft finger: N·m/rad
//! cone_edges = 8               # edges of each linearised friction cone
//! joint_stiffness = 2.0        # the position controller's gain, N·m/rad (N/m), every actuator
//! # joint_stiffness = { default = 2.0, rh_FFJ3 = 4.0 }   # or per actuator
//! # effort = { default = 1.0 } # overrides the URDF <limit effort>, N·m (N)
//! # synergy_stiffness = 10.0   # K_z, per synergy; absent: rigid synergies
//! safety_factor = 2.0          # the external wrenches are the weight times this
//! friction_margin = 0.2        # contact forces stay within (1 − margin) of the cone
//! min_normal_force = 0.05      # N, every contact force at least this along its normal
//! gravity = 9.81               # m/s²
//! squeeze = true               # default: true when [object] has a mass
//! squeeze_through = "synergies"  # or "joints": the contact fingers' joints one by one
//! ```

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The physical properties of the config's object (`[object]`), all optional.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ObjectProperties {
    /// kg.
    pub mass: Option<f64>,
    /// Coulomb friction coefficient μ (> 0).
    pub friction: Option<f64>,
    /// Contact stiffness, N/m.
    pub stiffness: Option<f64>,
}

/// Friction coefficient used when neither `[object]` nor a contact file gives one.
pub const DEFAULT_FRICTION: f64 = 0.5;
/// Contact stiffness used when `[object]` gives none, N/m (a soft fingertip pad: about 1 N per
/// millimetre of compression).
pub const DEFAULT_CONTACT_STIFFNESS: f64 = 1000.0;

impl ObjectProperties {
    pub(crate) fn check(&self) -> Result<(), (&'static str, String)> {
        for (field, v, unit) in [
            ("mass", self.mass, "kg"),
            ("friction", self.friction, "(a coefficient)"),
            ("stiffness", self.stiffness, "N/m"),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err((
                        field,
                        format!("expected a positive number {unit}, found {v}"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// μ, or [`DEFAULT_FRICTION`].
    pub fn friction_or_default(&self) -> f64 {
        self.friction.unwrap_or(DEFAULT_FRICTION)
    }

    /// The contact stiffness, or [`DEFAULT_CONTACT_STIFFNESS`].
    pub fn stiffness_or_default(&self) -> f64 {
        self.stiffness.unwrap_or(DEFAULT_CONTACT_STIFFNESS)
    }
}

/// How a contact transmits force (Prattichizzo and Trinkle, "Grasping", Springer Handbook of
/// Robotics, §28.2.2).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "kebab-case")]
pub enum ContactModel {
    /// Point contact without friction: a normal force only (1 component).
    Frictionless,
    /// Point contact with friction: a force inside the friction cone (3 components).
    #[default]
    HardFinger,
    /// Soft finger: a force inside the friction cone and a torsional moment about the normal
    /// (4 components).
    SoftFinger,
}

impl ContactModel {
    /// Components of the contact force `λ_i`.
    pub fn components(self) -> usize {
        match self {
            ContactModel::Frictionless => 1,
            ContactModel::HardFinger => 3,
            ContactModel::SoftFinger => 4,
        }
    }
}

/// What a squeeze is commanded through.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "kebab-case")]
pub enum SqueezeSpace {
    /// The source's synergies (`Δq_r = S Δz_r`), where the target is the source hand; the
    /// target's joints otherwise.
    #[default]
    Synergies,
    /// The joints of the fingers in contact, each on its own (what a fully actuated position
    /// controller can command).
    Joints,
}

/// A value for every actuator, or a default with per-actuator exceptions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum PerActuator {
    All(f64),
    Table(BTreeMap<String, f64>),
}

impl PerActuator {
    /// The value for each actuator (`None` where the table has no entry and no `default`), or
    /// the name the table gives that the hand lacks.
    pub fn resolve(&self, names: &[&str]) -> Result<Vec<Option<f64>>, String> {
        match self {
            PerActuator::All(v) => Ok(vec![Some(*v); names.len()]),
            PerActuator::Table(t) => {
                for k in t.keys() {
                    if k != "default" && !names.contains(&k.as_str()) {
                        return Err(format!(
                            "the hand has no actuator `{k}`; its actuators are {names:?}"
                        ));
                    }
                }
                let d = t.get("default").copied();
                Ok(names.iter().map(|n| t.get(*n).copied().or(d)).collect())
            }
        }
    }

    fn values(&self) -> Vec<f64> {
        match self {
            PerActuator::All(v) => vec![*v],
            PerActuator::Table(t) => t.values().copied().collect(),
        }
    }
}

/// The `[grasp]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GraspSettings {
    #[serde(default)]
    pub contact_model: ContactModel,
    /// Soft finger: the largest torsional moment per newton of normal force, metres.
    #[serde(default = "default_torsional_friction")]
    pub torsional_friction: f64,
    /// Soft finger: the torsional contact stiffness, N·m/rad.
    #[serde(default = "default_torsional_stiffness")]
    pub torsional_stiffness: f64,
    /// Edges of each linearised friction cone (at least 3).
    #[serde(default = "default_cone_edges")]
    pub cone_edges: usize,
    /// Joint stiffness K_q, the position controller's gain, N·m/rad (N/m for prismatic).
    #[serde(default = "default_joint_stiffness")]
    pub joint_stiffness: PerActuator,
    /// Effort limits overriding the hand's own, N·m (N).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effort: Option<PerActuator>,
    /// Synergy stiffness K_z (the same for every synergy); absent: rigid synergies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub synergy_stiffness: Option<f64>,
    /// The external wrenches are the object's weight times this.
    #[serde(default = "default_safety_factor")]
    pub safety_factor: f64,
    /// Contact forces stay within `(1 − margin)` of the friction cone.
    #[serde(default = "default_friction_margin")]
    pub friction_margin: f64,
    /// The smallest normal force of every contact, N.
    #[serde(default = "default_min_normal_force")]
    pub min_normal_force: f64,
    /// m/s².
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// Whether `close-until-contact` steps squeeze; default: when `[object]` has a mass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub squeeze: Option<bool>,
    /// What the squeeze is commanded through.
    #[serde(default)]
    pub squeeze_through: SqueezeSpace,
    /// Duration of the squeeze after the closing, seconds.
    #[serde(default = "default_squeeze_duration")]
    pub squeeze_duration: f64,
    /// The torque scale ρ of the grasp wrench space (metres): moments are divided by it.
    /// Default: the largest distance from the object's centre to a contact.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_scale: Option<f64>,
}

fn default_torsional_friction() -> f64 {
    0.005
}
fn default_torsional_stiffness() -> f64 {
    0.01
}
fn default_cone_edges() -> usize {
    8
}
fn default_joint_stiffness() -> PerActuator {
    PerActuator::All(2.0)
}
fn default_safety_factor() -> f64 {
    2.0
}
fn default_friction_margin() -> f64 {
    0.2
}
fn default_min_normal_force() -> f64 {
    0.05
}
fn default_gravity() -> f64 {
    9.81
}
fn default_squeeze_duration() -> f64 {
    0.3
}

impl Default for GraspSettings {
    fn default() -> Self {
        Self {
            contact_model: ContactModel::default(),
            torsional_friction: default_torsional_friction(),
            torsional_stiffness: default_torsional_stiffness(),
            cone_edges: default_cone_edges(),
            joint_stiffness: default_joint_stiffness(),
            effort: None,
            synergy_stiffness: None,
            safety_factor: default_safety_factor(),
            friction_margin: default_friction_margin(),
            min_normal_force: default_min_normal_force(),
            gravity: default_gravity(),
            squeeze: None,
            squeeze_through: SqueezeSpace::default(),
            squeeze_duration: default_squeeze_duration(),
            torque_scale: None,
        }
    }
}

fn positive(field: &'static str, v: f64, unit: &str) -> Result<(), (&'static str, String)> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err((
            field,
            format!("expected a positive number{unit}, found {v}"),
        ))
    }
}

impl GraspSettings {
    /// Every value's valid range.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        positive("torsional_friction", self.torsional_friction, " of metres")?;
        positive("torsional_stiffness", self.torsional_stiffness, " N·m/rad")?;
        if !(3..=64).contains(&self.cone_edges) {
            return Err((
                "cone_edges",
                format!("expected 3 to 64 edges, found {}", self.cone_edges),
            ));
        }
        for v in self.joint_stiffness.values() {
            positive("joint_stiffness", v, " N·m/rad")?;
        }
        if let Some(e) = &self.effort {
            for v in e.values() {
                positive("effort", v, " N·m")?;
            }
        }
        if let Some(k) = self.synergy_stiffness {
            positive("synergy_stiffness", k, "")?;
        }
        if !(self.safety_factor.is_finite() && self.safety_factor >= 1.0) {
            return Err((
                "safety_factor",
                format!(
                    "expected a number of at least 1, found {}",
                    self.safety_factor
                ),
            ));
        }
        if !(self.friction_margin.is_finite() && (0.0..1.0).contains(&self.friction_margin)) {
            return Err((
                "friction_margin",
                format!(
                    "expected a fraction in [0, 1), found {}",
                    self.friction_margin
                ),
            ));
        }
        if !(self.min_normal_force.is_finite() && self.min_normal_force >= 0.0) {
            return Err((
                "min_normal_force",
                format!(
                    "expected 0 or a positive force in N, found {}",
                    self.min_normal_force
                ),
            ));
        }
        positive("gravity", self.gravity, " m/s²")?;
        positive("squeeze_duration", self.squeeze_duration, " of seconds")?;
        if let Some(r) = self.torque_scale {
            positive("torque_scale", r, " of metres")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_actuator_tables_resolve_by_name() {
        let t: PerActuator =
            toml::from_str::<BTreeMap<String, PerActuator>>("k = { default = 2.0, b = 3.0 }")
                .unwrap()
                .remove("k")
                .unwrap();
        assert_eq!(t.resolve(&["a", "b"]).unwrap(), vec![Some(2.0), Some(3.0)]);
        let bad = PerActuator::Table([("c".to_string(), 1.0)].into());
        assert!(bad.resolve(&["a"]).unwrap_err().contains("no actuator `c`"));
    }

    #[test]
    fn settings_check_their_ranges() {
        let mut s = GraspSettings::default();
        assert!(s.check().is_ok());
        s.friction_margin = 1.0;
        assert_eq!(s.check().unwrap_err().0, "friction_margin");
        s = GraspSettings {
            cone_edges: 2,
            ..Default::default()
        };
        assert_eq!(s.check().unwrap_err().0, "cone_edges");
        let p = ObjectProperties {
            friction: Some(0.0),
            ..Default::default()
        };
        assert_eq!(p.check().unwrap_err().0, "friction");
    }
}
