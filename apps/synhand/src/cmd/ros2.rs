//! `synhand ros2`: the bridge between a hand's services and ROS 2 topics
//! ([`synhand_ros2`]).

use std::time::Duration;
use synhand_core::Error;

/// Bridge a hand's services and ROS 2 topics over DDS (commands, source posture and status out;
/// synergy inputs and joint states in).
#[derive(clap::Args, Debug, Clone)]
pub struct Ros2Args {
    #[command(flatten)]
    pub common: super::BridgeArgs,
    /// Override `[ros2] domain_id` (and `ROS_DOMAIN_ID`).
    #[arg(long)]
    pub domain_id: Option<u16>,
}

impl Ros2Args {
    pub fn run(self) -> Result<(), Error> {
        let a = &self.common;
        let mut config = a.load()?;
        if let Some(d) = self.domain_id {
            config.ros2.domain_id = Some(d);
        }
        let names: Vec<String> = crate::registry()
            .build_hand(&config.source)?
            .actuators()
            .iter()
            .map(|a| a.name.clone())
            .collect();
        let err = |e: synhand_runtime::RuntimeError| Error::io(&a.config, e);
        let mut bridge = synhand_ros2::Ros2Bridge::new(&config, names).map_err(err)?;
        let t = bridge.topics().clone();
        eprintln!(
            "synhand ros2 [{}]: domain {}; out {} {} {}; in {} {}",
            synhand_runtime::hand_id(&config),
            synhand_ros2::domain_id(&config.ros2).map_err(err)?,
            t.commands,
            t.posture,
            t.status,
            t.input,
            t.joint_states
        );
        a.serve(
            &config,
            &mut bridge,
            "synhand ros2",
            Duration::from_micros(500),
            |b| b.run(|| true),
        )
    }
}

impl super::Carrier for synhand_ros2::Ros2Bridge {
    fn poll(&mut self) -> Result<usize, synhand_runtime::RuntimeError> {
        synhand_ros2::Ros2Bridge::poll(self)
    }
    fn last_refusal(&self) -> Option<&str> {
        self.last_refusal.as_deref()
    }
}
