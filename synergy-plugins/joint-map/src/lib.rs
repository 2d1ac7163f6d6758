//! # synhand-joint-map
//!
//! Joint-space mapping strategies:
//!
//! - `identity`: the target posture is the source posture. Source and target must have the same
//!   actuators (by name, in order).
//! - `joint-to-joint`: a name-correspondence table, `q_target = scale · q_source + offset`.
//!   A source name may be any joint of the source hand (a coupled joint is computed through its
//!   coupling); a target name must be an actuator of the target hand. Target actuators that no
//!   row names hold the posture the hand started from. Without `joints` (or with `by_role =
//!   true`, the table then overriding per target actuator), the joints pair by their roles,
//!   read off both hands' geometry ([`roles`]): finger, flexion from the tip, spread.
//!
//! ```toml
//! [mapping]
//! method = "joint-to-joint"
//! joints = [
//!   { source = "I_mcp", target = "joint_1.0" },
//!   { source = "T_rot", target = "joint_12.0", scale = 0.8, offset = 0.26 },
//! ]
//! ```

pub use synhand_core::roles;

use serde::{Deserialize, Serialize};
use synhand_core::error::MappingError;
use synhand_core::faer::{MatMut, MatRef};
use synhand_core::registry::{nearest, MappingContext, Plugin, Registry};
use synhand_core::{Coupling, MappingStrategy, SourceMotion};

/// `q_target = q_source`.
pub struct Identity;

impl MappingStrategy for Identity {
    fn method(&self) -> &str {
        "identity"
    }
    fn map(&mut self, motion: &SourceMotion<'_>, target: &mut [f64]) -> Result<(), MappingError> {
        if motion.posture.len() != target.len() {
            return Err(MappingError::Dimension {
                mapping: "identity".into(),
                what: "target posture",
                got: target.len(),
                expected: motion.posture.len(),
            });
        }
        target.copy_from_slice(motion.posture);
        Ok(())
    }
    /// `S_r = S_h`.
    fn target_synergy_matrix(
        &mut self,
        _source_posture: &[f64],
        s_h: MatRef<'_, f64>,
        mut s_r: MatMut<'_, f64>,
    ) -> Result<bool, MappingError> {
        if s_r.nrows() != s_h.nrows() || s_r.ncols() != s_h.ncols() {
            return Err(MappingError::Dimension {
                mapping: "identity".into(),
                what: "target synergy matrix rows",
                got: s_r.nrows(),
                expected: s_h.nrows(),
            });
        }
        s_r.copy_from(s_h);
        Ok(true)
    }
}

/// One row of the correspondence table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointPair {
    /// A joint of the source hand.
    pub source: String,
    /// An actuator of the target hand.
    pub target: String,
    #[serde(default = "one")]
    pub scale: f64,
    /// Radians (metres for prismatic targets).
    #[serde(default)]
    pub offset: f64,
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct JointToJointParams {
    /// The correspondence table. Absent: by role (see `by_role`).
    #[serde(default)]
    joints: Vec<JointPair>,
    /// Pair the hands' joints by their roles (finger, flexion from the tip or spread), read off
    /// both hands' geometry at their open postures ([`roles`]); rows in `joints` override the
    /// inferred row of the same target actuator. Default: true when `joints` is empty.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    by_role: Option<bool>,
}

#[derive(Debug, Clone, Copy)]
struct Row {
    /// How the source joint follows the source actuators.
    source: Coupling,
    target: usize,
    scale: f64,
    offset: f64,
}

/// `q_target[t] = scale · q_source_joint + offset` for each row.
pub struct JointToJoint {
    rows: Vec<Row>,
    rest: Vec<f64>,
}

impl MappingStrategy for JointToJoint {
    fn method(&self) -> &str {
        "joint-to-joint"
    }
    fn reset(&mut self, _source: &[f64], target: &[f64]) -> Result<(), MappingError> {
        if target.len() != self.rest.len() {
            return Err(MappingError::Dimension {
                mapping: "joint-to-joint".into(),
                what: "initial target posture",
                got: target.len(),
                expected: self.rest.len(),
            });
        }
        self.rest.copy_from_slice(target);
        Ok(())
    }
    fn map(&mut self, motion: &SourceMotion<'_>, target: &mut [f64]) -> Result<(), MappingError> {
        target.copy_from_slice(&self.rest);
        for r in &self.rows {
            target[r.target] =
                r.scale * r.source.apply(motion.posture[r.source.actuator]) + r.offset;
        }
        Ok(())
    }
    /// Row `t` of `S_r` is `scale · multiplier` times the row of `S_h` of the source actuator
    /// that drives `t`'s source joint; targets without a row do not move.
    fn target_synergy_matrix(
        &mut self,
        _source_posture: &[f64],
        s_h: MatRef<'_, f64>,
        mut s_r: MatMut<'_, f64>,
    ) -> Result<bool, MappingError> {
        if s_r.nrows() != self.rest.len() || s_r.ncols() != s_h.ncols() {
            return Err(MappingError::Dimension {
                mapping: "joint-to-joint".into(),
                what: "target synergy matrix rows",
                got: s_r.nrows(),
                expected: self.rest.len(),
            });
        }
        s_r.fill(0.0);
        for r in &self.rows {
            let k = r.scale * r.source.multiplier;
            for c in 0..s_h.ncols() {
                s_r[(r.target, c)] = k * s_h[(r.source.actuator, c)];
            }
        }
        Ok(true)
    }
}

/// Registers `identity` and `joint-to-joint`.
pub struct JointMapPlugin;

impl Plugin for JointMapPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<synhand_core::schema::NoParams>(
            synhand_core::SectionKind::Mapping,
            "identity",
        );
        registry.describe_params::<JointToJointParams>(
            synhand_core::SectionKind::Mapping,
            "joint-to-joint",
        );
        registry.register_mapping(
            "identity",
            "target posture = source posture (same hand)",
            Box::new(|ctx: &MappingContext<'_>| {
                let _: synhand_core::schema::NoParams = ctx.section.params()?;
                let s: Vec<&str> = ctx.source_hand.actuators().iter().map(|a| a.name.as_str()).collect();
                let t: Vec<&str> = ctx.target_hand.actuators().iter().map(|a| a.name.as_str()).collect();
                if s != t {
                    return Err(ctx
                        .section
                        .name_error(format!(
                            "identity needs the same actuators on both hands, but source `{}` has {} and target `{}` has {}; use method = \"joint-to-joint\" with a correspondence table",
                            ctx.source_hand.name(),
                            s.len(),
                            ctx.target_hand.name(),
                            t.len()
                        ))
                        .into());
                }
                Ok(Box::new(Identity) as Box<dyn MappingStrategy>)
            }),
        );
        registry.register_mapping(
            "joint-to-joint",
            "joint-name correspondence table with per-joint scale and offset",
            Box::new(|ctx: &MappingContext<'_>| {
                let p: JointToJointParams = ctx.section.params()?;
                let sh = ctx.source_hand;
                let th = ctx.target_hand;
                let mut rows = Vec::with_capacity(p.joints.len());
                let mut used = vec![false; th.n_actuators()];
                let by_role = p.by_role.unwrap_or(p.joints.is_empty());
                let inferred = if by_role {
                    roles::correspondence(sh.as_ref(), th.as_ref()).map_err(|e| {
                        ctx.section.error(
                            "joints",
                            format!("no table given and the joints cannot be paired by role: {e}"),
                        )
                    })?
                } else {
                    Vec::new()
                };
                for (i, pair) in p.joints.iter().enumerate() {
                    let field = format!("joints[{i}]");
                    let Some(sj) = sh.joint_index(&pair.source) else {
                        let names: Vec<String> = sh.joints().iter().map(|j| j.name.clone()).collect();
                        let hint = nearest(&pair.source, &names)
                            .map(|n| format!(" Did you mean `{n}`?"))
                            .unwrap_or_default();
                        let hint = format!("{hint} Its joints: {}.", names.join(", "));
                        return Err(ctx
                            .section
                            .error("joints", format!("{field}.source: `{}` is not a joint of source hand `{}`.{hint}", pair.source, sh.name()))
                            .into());
                    };
                    let Some(ta) = th.actuator_index(&pair.target) else {
                        let msg = match th.joint_index(&pair.target) {
                            Some(tj) => format!(
                                "{field}.target: `{}` is a coupled joint of `{}`, driven by actuator `{}`; map to the actuator",
                                pair.target,
                                th.name(),
                                th.actuators()[th.joints()[tj].coupling.actuator].name
                            ),
                            None => {
                                let names: Vec<String> = th.actuators().iter().map(|a| a.name.clone()).collect();
                                let hint = nearest(&pair.target, &names)
                                    .map(|n| format!(" Did you mean `{n}`?"))
                                    .unwrap_or_default();
                                let hint = format!("{hint} Its actuators: {}.", names.join(", "));
                                format!("{field}.target: `{}` is not an actuator of target hand `{}`.{hint}", pair.target, th.name())
                            }
                        };
                        return Err(ctx.section.error("joints", msg).into());
                    };
                    if used[ta] {
                        return Err(ctx.section.error("joints", format!("{field}.target: `{}` is mapped twice", pair.target)).into());
                    }
                    if !(pair.scale.is_finite() && pair.offset.is_finite()) {
                        return Err(ctx.section.error("joints", format!("{field}: scale and offset must be finite")).into());
                    }
                    used[ta] = true;
                    rows.push(Row {
                        source: sh.joints()[sj].coupling,
                        target: ta,
                        scale: pair.scale,
                        offset: pair.offset,
                    });
                }
                for r in inferred {
                    if !used[r.target_actuator] {
                        used[r.target_actuator] = true;
                        rows.push(Row {
                            source: r.source_coupling,
                            target: r.target_actuator,
                            scale: r.scale,
                            offset: r.offset,
                        });
                    }
                }
                if rows.is_empty() {
                    return Err(ctx
                        .section
                        .error("joints", "no joint of the target is mapped: give `joints`, or hands whose roles match")
                        .into());
                }
                Ok(Box::new(JointToJoint {
                    rows,
                    rest: vec![0.0; th.n_actuators()],
                }) as Box<dyn MappingStrategy>)
            }),
        );
    }
}
