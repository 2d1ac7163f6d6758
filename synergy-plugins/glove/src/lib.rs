//! # synhand-glove
//!
//! The `glove` synergy source: a data glove's raw sensor readings → the joint angles of the
//! glove's hand, `q_i = g_i r_i + o_i` per sensor, each clamped into its joint's limits. The
//! glove's hand is any hand whose actuators are the sensors: the 22-sensor
//! `cyberglove` hand, or a `table` hand whose columns name them (a CyberGlove recording).
//!
//! ```toml
//! [source]
//! hand = "cyberglove"
//! [synergy]
//! method = "glove"
//! calibration = "my-glove.toml"   # from `synhand glove calibrate`; relative to this config
//! ```
//!
//! Without `calibration` the readings are taken as the angles themselves, in radians (a glove
//! whose driver calibrates). The gains and offsets come from [`calibration::calibrate`]: a few
//! reference postures (flat hand, fist, spread fingers, ...) recorded with the glove on, whose
//! joint angles are known ([`references`] reads them from files).
//!
//! The synergy coordinates are the joint angles themselves (`S = I`): the glove's posture feeds
//! any joint-space mapping (`joint-to-joint` onto a robot hand) directly. One step allocates
//! nothing.

pub mod calibration;
pub mod references;

pub use calibration::{
    calibrate, CalibrateOptions, Fit, GloveCalibration, ReferencePosture, SensorCalibration,
};

use serde::{Deserialize, Serialize};
use synhand_core::error::{Error, SynergyError};
use synhand_core::registry::{Plugin, Registry, SynergyContext};
use synhand_core::{HandKinematics, InputKind, SynergySource};

/// Parameters of the `glove` section.
#[derive(Debug, Clone, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GloveParams {
    /// A calibration file (TOML, as `synhand glove calibrate` writes it), relative to the config.
    /// Without one, every reading is its joint's angle in radians.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<String>,
}

/// The source: one gain, offset and pair of limits per sensor.
pub struct GloveSource {
    names: Vec<String>,
    gain: Vec<f64>,
    offset: Vec<f64>,
    limits: Vec<[f64; 2]>,
    /// How many joints the last step clamped into their limits.
    pub last_clamped: usize,
}

impl GloveSource {
    /// The source for `hand` (its actuators are the sensors) with `calibration`.
    pub fn new(hand: &dyn HandKinematics, calibration: &GloveCalibration) -> Result<Self, Error> {
        let names: Vec<String> = hand.actuators().iter().map(|a| a.name.clone()).collect();
        let (gain, offset) = calibration.ordered(&names).map_err(|m| {
            fit_err(format!(
                "the calibration does not fit hand `{}`: {m}",
                hand.name()
            ))
        })?;
        Ok(Self {
            limits: hand.actuators().iter().map(|a| a.limits).collect(),
            names,
            gain,
            offset,
            last_clamped: 0,
        })
    }
}

fn fit_err(message: String) -> SynergyError {
    SynergyError::Fit {
        source_name: "glove".into(),
        message,
    }
}

impl SynergySource for GloveSource {
    fn method(&self) -> &str {
        "glove"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::GloveSample
    }
    fn input_names(&self) -> &[String] {
        &self.names
    }
    fn synergy_dim(&self) -> usize {
        self.names.len()
    }
    fn posture_dim(&self) -> usize {
        self.names.len()
    }

    /// `q_i = clamp(g_i r_i + o_i, limits_i)`; `z = q`.
    fn decode(
        &mut self,
        input: &[f64],
        z: &mut [f64],
        posture: &mut [f64],
    ) -> Result<(), SynergyError> {
        synhand_core::synergy::check_dim("glove", "input", input.len(), self.names.len())?;
        let mut clamped = 0;
        for (i, &r) in input.iter().enumerate() {
            let q = self.gain[i] * r + self.offset[i];
            if !q.is_finite() {
                return Err(fit_err(format!(
                    "sensor `{}` read {r}, which is not a finite angle",
                    self.names[i]
                )));
            }
            let [lo, hi] = self.limits[i];
            let c = q.clamp(lo, hi);
            clamped += usize::from(c != q);
            posture[i] = c;
            z[i] = c;
        }
        self.last_clamped = clamped;
        Ok(())
    }

    fn encode(&self, posture: &[f64], z: &mut [f64]) -> Result<(), SynergyError> {
        z.copy_from_slice(posture);
        Ok(())
    }

    /// `S = I`.
    fn synergy_matrix(&self, _z: &[f64], mut s: faer::MatMut<'_, f64>) -> Result<(), SynergyError> {
        for r in 0..s.nrows() {
            for c in 0..s.ncols() {
                s[(r, c)] = if r == c { 1.0 } else { 0.0 };
            }
        }
        Ok(())
    }

    fn synergy_matrix_is_constant(&self) -> bool {
        true
    }
}

/// Registers `glove`.
pub struct GlovePlugin;

impl Plugin for GlovePlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<GloveParams>(synhand_core::SectionKind::Synergy, "glove");
        registry.register_synergy(
            "glove",
            "a data glove's raw readings to its hand's joint angles, by a per-sensor gain and offset (synhand glove calibrate)",
            Box::new(|ctx: &SynergyContext<'_>| {
                let p: GloveParams = ctx.section.params()?;
                let names: Vec<String> =
                    ctx.hand.actuators().iter().map(|a| a.name.clone()).collect();
                let cal = match &p.calibration {
                    None => GloveCalibration::identity(&names),
                    Some(f) => GloveCalibration::load(&ctx.section.resolve_path(f))
                        .map_err(|m| ctx.section.error("calibration", m))?,
                };
                let s = GloveSource::new(ctx.hand.as_ref(), &cal).map_err(|e| match e {
                    Error::Synergy(SynergyError::Fit { message, .. }) => {
                        ctx.section.error("calibration", message).into()
                    }
                    other => ctx.section.locate(other),
                })?;
                Ok(Box::new(s) as Box<dyn SynergySource>)
            }),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use synhand_core::{Coupling, JointInfo, JointKind, JointSpaceHand};

    fn hand() -> JointSpaceHand {
        let names = ["mcp", "pip"];
        JointSpaceHand::new(
            "two",
            names
                .iter()
                .map(|n| (n.to_string(), JointKind::Revolute))
                .collect(),
            names
                .iter()
                .enumerate()
                .map(|(k, n)| JointInfo {
                    name: n.to_string(),
                    kind: JointKind::Revolute,
                    limits: [0.0, 1.5],
                    coupling: Coupling::direct(k),
                    mimic: false,
                })
                .collect(),
        )
        .unwrap()
    }

    #[test]
    fn readings_become_angles_within_limits() {
        let h = hand();
        let mut cal = GloveCalibration::identity(&["pip".into(), "mcp".into()]);
        cal.sensor[0].gain = 0.01; // pip
        cal.sensor[1].offset = 0.5; // mcp
        let mut s = GloveSource::new(&h, &cal).unwrap();
        let (mut z, mut q) = ([0.0; 2], [0.0; 2]);
        s.decode(&[0.25, 100.0], &mut z, &mut q).unwrap();
        assert_eq!(q, [0.75, 1.0]);
        assert_eq!(z, q);
        assert_eq!(s.last_clamped, 0);
        s.decode(&[2.0, 1000.0], &mut z, &mut q).unwrap();
        assert_eq!(q, [1.5, 1.5]);
        assert_eq!(s.last_clamped, 2);
        assert!(s.decode(&[1.0], &mut z, &mut q).is_err());
    }

    #[test]
    fn a_calibration_for_another_hand_is_refused() {
        let cal = GloveCalibration::identity(&["mcp".into(), "dip".into()]);
        let e = GloveSource::new(&hand(), &cal).err().unwrap().to_string();
        assert!(e.contains("no entry for pip") && e.contains("dip"), "{e}");
    }
}
