//! `synhand hand show`: what a hand is.

use nalgebra::Point3;
use serde::Serialize;
use std::path::Path;
use std::sync::Arc;
use synhand_core::{Config, Error, HandKinematics, Registry, Section, SectionKind};

/// Everything `hand show` prints.
#[derive(Debug, Clone, Serialize)]
pub struct HandSummary {
    pub name: String,
    pub actuators: Vec<ActuatorRow>,
    pub joints: Vec<JointRow>,
    /// Reference points at q = 0 (every actuator at 0), metres, hand base frame.
    pub reference_points_at_zero: Vec<PointRow>,
    /// Actuators whose range excludes 0.
    pub zero_outside_limits: Vec<String>,
    /// The declared open posture (what a program's `open` aims at), per actuator, radians.
    pub open_posture: Vec<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ActuatorRow {
    pub name: String,
    pub kind: String,
    pub lower: f64,
    pub upper: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct JointRow {
    pub name: String,
    pub kind: String,
    pub lower: f64,
    pub upper: f64,
    /// `None` for joints that own their actuator.
    pub coupling: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct PointRow {
    pub name: String,
    pub link: String,
    pub xyz: [f64; 3],
}

/// Builds the hand `what` names: a registered name, a `.urdf` path or a config (its target hand).
pub fn resolve_hand(what: &str, registry: &Registry) -> Result<Arc<dyn HandKinematics>, Error> {
    let p = Path::new(what);
    if what.ends_with(".urdf") {
        let params = synhand_hand_urdf::UrdfHandParams::default();
        return Ok(Arc::new(synhand_hand_urdf::load_urdf(p, &params)?));
    }
    if what.ends_with(".toml") {
        let c = Config::load(p)?;
        let sec = if c.target.explicit {
            &c.target
        } else {
            &c.source
        };
        return registry.build_hand(sec);
    }
    registry.build_hand(&Section::named(SectionKind::Target, what))
}

/// Summarises a hand.
pub fn summarize(hand: &dyn HandKinematics) -> Result<HandSummary, Error> {
    let acts = hand.actuators();
    let q0 = vec![0.0; acts.len()];
    let mut pts = vec![Point3::origin(); hand.reference_points().len()];
    hand.reference_positions(&q0, &mut pts)?;
    Ok(HandSummary {
        name: hand.name().to_string(),
        actuators: acts
            .iter()
            .map(|a| ActuatorRow {
                name: a.name.clone(),
                kind: format!("{:?}", a.kind).to_lowercase(),
                lower: a.limits[0],
                upper: a.limits[1],
            })
            .collect(),
        joints: hand
            .joints()
            .iter()
            .map(|j| JointRow {
                name: j.name.clone(),
                kind: format!("{:?}", j.kind).to_lowercase(),
                lower: j.limits[0],
                upper: j.limits[1],
                coupling: (j.mimic || j.coupling.is_coupled()).then(|| {
                    format!(
                        "= {} * {} + {}",
                        j.coupling.multiplier, acts[j.coupling.actuator].name, j.coupling.offset
                    )
                }),
            })
            .collect(),
        reference_points_at_zero: hand
            .reference_points()
            .iter()
            .zip(&pts)
            .map(|(r, p)| PointRow {
                name: r.name.clone(),
                link: r.link.clone(),
                xyz: [p.x, p.y, p.z],
            })
            .collect(),
        zero_outside_limits: acts
            .iter()
            .filter(|a| a.limits[0] > 0.0 || a.limits[1] < 0.0)
            .map(|a| a.name.clone())
            .collect(),
        open_posture: hand.open_posture(),
    })
}

/// The summary as text.
pub fn render(s: &HandSummary) -> String {
    let mut o = String::new();
    o.push_str(&format!(
        "hand `{}`: {} actuators, {} joints, {} reference points\n",
        s.name,
        s.actuators.len(),
        s.joints.len(),
        s.reference_points_at_zero.len()
    ));
    o.push_str("\nactuators (limits in rad | deg)\n");
    for a in &s.actuators {
        o.push_str(&format!(
            "  {:<22} {:<10} [{:>8.4}, {:>8.4}] | [{:>8.2}, {:>8.2}]\n",
            a.name,
            a.kind,
            a.lower,
            a.upper,
            a.lower.to_degrees(),
            a.upper.to_degrees()
        ));
    }
    o.push_str("\njoints\n");
    for j in &s.joints {
        o.push_str(&format!(
            "  {:<22} {:<10} [{:>8.4}, {:>8.4}] {}\n",
            j.name,
            j.kind,
            j.lower,
            j.upper,
            j.coupling.as_deref().unwrap_or("")
        ));
    }
    o.push_str("\nreference points at q = 0 (m, hand base frame)\n");
    for p in &s.reference_points_at_zero {
        o.push_str(&format!(
            "  {:<22} on {:<22} ({:>9.5}, {:>9.5}, {:>9.5})\n",
            p.name, p.link, p.xyz[0], p.xyz[1], p.xyz[2]
        ));
    }
    if s.reference_points_at_zero.is_empty() {
        o.push_str("  (none: a joint-space hand)\n");
    }
    let declared: Vec<String> = s
        .actuators
        .iter()
        .zip(&s.open_posture)
        .filter(|(_, v)| **v != 0.0)
        .map(|(a, v)| format!("{} = {v:.4}", a.name))
        .collect();
    o.push_str(&format!(
        "\nopen posture: {}\n",
        if declared.is_empty() {
            "every actuator at 0".to_string()
        } else {
            format!("every actuator at 0 but {}", declared.join(", "))
        }
    ));
    if !s.zero_outside_limits.is_empty() {
        o.push_str(&format!(
            "\nnote: q = 0 lies outside the limits of {:?}\n",
            s.zero_outside_limits
        ));
    }
    o
}
