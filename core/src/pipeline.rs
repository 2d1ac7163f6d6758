//! The pipeline: input → synergy source → source-hand posture → mapping → target command.
//!
//! All buffers are allocated when the pipeline is built; [`Pipeline::step`] allocates nothing.
//! A step either returns a command that is finite and inside the target's actuator limits, or an
//! error and no command.

use crate::config::Config;
use crate::error::{Error, StepError};
use crate::hand::{ActuatorInfo, HandKinematics};
use crate::mapping::{MappingStrategy, SourceMotion};
use crate::registry::Registry;
use crate::synergy::SynergySource;
use faer::Mat;
use std::sync::Arc;

/// What one step did besides producing its command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepReport {
    /// How many command values were clamped to the target's limits.
    pub clamped: usize,
    /// How many command values the joint-speed bound held back (`[pipeline] max_joint_speed`).
    pub rate_limited: usize,
}

/// A composed pipeline. Build it from a [`Config`] with [`Pipeline::from_config`] or from parts
/// with [`Pipeline::new`].
pub struct Pipeline {
    source_hand: Arc<dyn HandKinematics>,
    target_hand: Arc<dyn HandKinematics>,
    source: Box<dyn SynergySource>,
    mapping: Box<dyn MappingStrategy>,
    dt: f64,
    started: bool,
    initial_target: Vec<f64>,
    /// The largest change of one command value in one step (`max_joint_speed · dt`), if bounded.
    max_step: Option<f64>,
    last_command: Vec<f64>,
    z: Vec<f64>,
    z_prev: Vec<f64>,
    z_dot: Vec<f64>,
    q_h: Vec<f64>,
    q_h_prev: Vec<f64>,
    q_h_dot: Vec<f64>,
    s_h: Mat<f64>,
    target: Vec<f64>,
}

impl Pipeline {
    /// Builds every piece a config names, through the registry, and checks their sizes.
    pub fn from_config(config: &Config, registry: &Registry) -> Result<Self, Error> {
        let source_hand = registry.build_hand(&config.source)?;
        let source = registry.build_synergy(&config.synergy, &source_hand)?;
        Self::from_config_with_source(config, registry, source_hand, source)
    }

    /// As [`from_config`](Self::from_config), but with a synergy source the caller built for
    /// `source_hand` (the config's `[source]` hand) in place of `[synergy]`'s: a method's own
    /// tooling drives the config's mapping and target this way (the grasp net's reach-to-grasp
    /// path steps its synergy weights through the config's pipeline).
    pub fn from_config_with_source(
        config: &Config,
        registry: &Registry,
        source_hand: Arc<dyn HandKinematics>,
        source: Box<dyn SynergySource>,
    ) -> Result<Self, Error> {
        let target_hand = if config.target.explicit {
            registry.build_hand(&config.target)?
        } else {
            source_hand.clone()
        };
        let mapping = registry.build_mapping(
            &config.mapping,
            &source_hand,
            &target_hand,
            (source.posture_dim(), source.synergy_dim()),
        )?;
        let initial = config
            .pipeline
            .initial_target
            .resolve(target_hand.actuators())
            .map_err(|m| config.pipeline_error("initial_target", m))?;
        let mut p = Self::new(
            source_hand,
            target_hand,
            source,
            mapping,
            config.pipeline.rate_hz,
        )?;
        p.initial_target = initial;
        if let Some(v) = config.pipeline.max_joint_speed {
            p.set_max_joint_speed(Some(v))
                .map_err(|m| config.pipeline_error("max_joint_speed", m))?;
        }
        Ok(p)
    }

    /// A pipeline from parts. Fails if the source's posture does not fit the source hand.
    pub fn new(
        source_hand: Arc<dyn HandKinematics>,
        target_hand: Arc<dyn HandKinematics>,
        source: Box<dyn SynergySource>,
        mapping: Box<dyn MappingStrategy>,
        rate_hz: f64,
    ) -> Result<Self, Error> {
        if source.posture_dim() != source_hand.n_actuators() {
            return Err(Error::Step(StepError::Synergy(
                crate::error::SynergyError::Dimension {
                    source_name: source.method().to_string(),
                    what: "posture (source hand actuators)",
                    got: source.posture_dim(),
                    expected: source_hand.n_actuators(),
                },
            )));
        }
        let nz = source.synergy_dim();
        let nq = source.posture_dim();
        let nt = target_hand.n_actuators();
        let mut initial_target = vec![0.0; nt];
        crate::hand::clamp_to_limits(target_hand.actuators(), &mut initial_target);
        let s_h = if mapping.needs_synergy_matrix() {
            Mat::zeros(nq, nz)
        } else {
            Mat::zeros(0, 0)
        };
        Ok(Self {
            source_hand,
            target_hand,
            source,
            mapping,
            dt: 1.0 / rate_hz,
            started: false,
            last_command: initial_target.clone(),
            initial_target,
            max_step: None,
            z: vec![0.0; nz],
            z_prev: vec![0.0; nz],
            z_dot: vec![0.0; nz],
            q_h: vec![0.0; nq],
            q_h_prev: vec![0.0; nq],
            q_h_dot: vec![0.0; nq],
            s_h,
            target: vec![0.0; nt],
        })
    }

    pub fn source_hand(&self) -> &Arc<dyn HandKinematics> {
        &self.source_hand
    }
    pub fn target_hand(&self) -> &Arc<dyn HandKinematics> {
        &self.target_hand
    }
    pub fn source(&self) -> &dyn SynergySource {
        self.source.as_ref()
    }
    pub fn source_mut(&mut self) -> &mut dyn SynergySource {
        self.source.as_mut()
    }
    pub fn mapping(&self) -> &dyn MappingStrategy {
        self.mapping.as_ref()
    }
    /// The mapped synergies `S_r = ∂q_r/∂z` at the last step's posture and synergy coordinates
    /// ([`MappingStrategy::target_synergy_matrix`]; target actuators × synergies), or `None`
    /// where the mapping cannot give them. Allocates: for analyses, not for control steps.
    pub fn target_synergy_matrix(&mut self) -> Result<Option<Mat<f64>>, StepError> {
        let nz = self.source.synergy_dim();
        let mut s_h = Mat::zeros(self.source.posture_dim(), nz);
        self.source.synergy_matrix(&self.z, s_h.as_mut())?;
        let mut s_r = Mat::zeros(self.target_hand.n_actuators(), nz);
        let given = self
            .mapping
            .target_synergy_matrix(&self.q_h, s_h.as_ref(), s_r.as_mut())?;
        Ok(given.then_some(s_r))
    }
    /// The target actuators (the command's layout).
    pub fn command_layout(&self) -> &[ActuatorInfo] {
        self.target_hand.actuators()
    }
    /// The source-hand posture of the last step.
    pub fn source_posture(&self) -> &[f64] {
        &self.q_h
    }
    /// The synergy coordinates of the last step.
    pub fn synergy_coordinates(&self) -> &[f64] {
        &self.z
    }
    /// The posture the target hand starts from (clamped to its limits).
    pub fn initial_target(&self) -> &[f64] {
        &self.initial_target
    }
    /// Step length, seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Sets the posture the target hand starts from (clamped to its limits); takes effect at the
    /// next [`reset`](Self::reset) or first step.
    pub fn set_initial_target(&mut self, q: &[f64]) -> Result<(), StepError> {
        if q.len() != self.initial_target.len() {
            return Err(StepError::CommandLength {
                got: q.len(),
                expected: self.initial_target.len(),
            });
        }
        self.initial_target.copy_from_slice(q);
        crate::hand::clamp_to_limits(self.target_hand.actuators(), &mut self.initial_target);
        Ok(())
    }

    /// Forgets the motion history and the source's state; the next step starts afresh.
    pub fn reset(&mut self) {
        self.started = false;
        self.source.reset();
    }

    /// Bounds how fast any target actuator may move, rad/s (m/s for prismatic ones); `None`
    /// removes the bound. Fails on a speed that is not finite and positive.
    pub fn set_max_joint_speed(&mut self, speed: Option<f64>) -> Result<(), String> {
        match speed {
            Some(v) if !(v.is_finite() && v > 0.0) => Err(format!(
                "{v}: expected a positive speed in rad/s (m/s for prismatic joints)"
            )),
            _ => {
                self.max_step = speed.map(|v| v * self.dt);
                Ok(())
            }
        }
    }

    /// The mapping's output in the last step, before the pipeline clamped it to the target's
    /// limits and to the joint-speed bound: where it differs from the command, the pipeline held
    /// that actuator back (a viewer marks it).
    pub fn mapped_target(&self) -> &[f64] {
        &self.target
    }

    /// One control step: checks `input`, decodes it, maps it and writes the clamped command.
    ///
    /// Allocates nothing. On error `command` is left untouched.
    pub fn step(&mut self, input: &[f64], command: &mut [f64]) -> Result<StepReport, StepError> {
        let ni = self.source.input_dim();
        if input.len() != ni {
            return Err(StepError::InputLength {
                got: input.len(),
                expected: ni,
            });
        }
        if command.len() != self.target.len() {
            return Err(StepError::CommandLength {
                got: command.len(),
                expected: self.target.len(),
            });
        }
        for (i, &v) in input.iter().enumerate() {
            if !v.is_finite() {
                return Err(StepError::InputNotFinite {
                    index: i,
                    name: self.source.input_names()[i].clone(),
                    value: v,
                });
            }
            let (lo, hi) = self.source.input_range(i);
            if v < lo || v > hi {
                return Err(StepError::Synergy(
                    crate::error::SynergyError::InputOutOfRange {
                        source_name: self.source.method().to_string(),
                        index: i,
                        name: self.source.input_names()[i].clone(),
                        value: v,
                        lo,
                        hi,
                    },
                ));
            }
        }
        self.source.decode(input, &mut self.z, &mut self.q_h)?;
        if let Some(i) = self.q_h.iter().position(|v| !v.is_finite()) {
            return Err(StepError::NotFinite {
                stage: "the synergy source",
                name: self.source_hand.actuators()[i].name.clone(),
            });
        }
        if !self.started {
            self.z_dot.fill(0.0);
            self.q_h_dot.fill(0.0);
            self.mapping.reset(&self.q_h, &self.initial_target)?;
        } else {
            let inv = 1.0 / self.dt;
            for i in 0..self.z.len() {
                self.z_dot[i] = (self.z[i] - self.z_prev[i]) * inv;
            }
            for i in 0..self.q_h.len() {
                self.q_h_dot[i] = (self.q_h[i] - self.q_h_prev[i]) * inv;
            }
        }
        if self.mapping.needs_synergy_matrix()
            && !(self.started && self.source.synergy_matrix_is_constant())
        {
            self.source.synergy_matrix(&self.z, self.s_h.as_mut())?;
        }
        let motion = SourceMotion {
            posture: &self.q_h,
            velocity: &self.q_h_dot,
            z: &self.z,
            z_velocity: &self.z_dot,
            synergy_matrix: self.s_h.as_ref(),
            dt: self.dt,
        };
        self.mapping.map(&motion, &mut self.target)?;
        if let Some(i) = self.target.iter().position(|v| !v.is_finite()) {
            return Err(StepError::NotFinite {
                stage: "the mapping",
                name: self.target_hand.actuators()[i].name.clone(),
            });
        }
        command.copy_from_slice(&self.target);
        let clamped = crate::hand::clamp_to_limits(self.target_hand.actuators(), command);
        if !self.started {
            self.last_command.copy_from_slice(&self.initial_target);
        }
        let mut rate_limited = 0;
        if let Some(m) = self.max_step {
            for (c, last) in command.iter_mut().zip(&self.last_command) {
                let d = *c - last;
                if d.abs() > m {
                    *c = last + m.copysign(d);
                    rate_limited += 1;
                }
            }
        }
        self.last_command.copy_from_slice(command);
        self.mapping.commanded(command);
        self.started = true;
        self.z_prev.copy_from_slice(&self.z);
        self.q_h_prev.copy_from_slice(&self.q_h);
        Ok(StepReport {
            clamped,
            rate_limited,
        })
    }
}
