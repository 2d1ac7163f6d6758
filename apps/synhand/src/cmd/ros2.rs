//! `synhand ros2`: the bridge between a hand's services and ROS 2 topics
//! ([`synhand_ros2`]).

use std::path::PathBuf;
use std::time::Duration;
use synhand_core::Error;
use synhand_runtime::signals;

/// Bridge a hand's services and ROS 2 topics over DDS (commands, source posture and status out;
/// synergy inputs and joint states in).
#[derive(clap::Args, Debug, Clone)]
pub struct Ros2Args {
    pub config: PathBuf,
    /// Override `[ros2] domain_id` (and `ROS_DOMAIN_ID`).
    #[arg(long)]
    pub domain_id: Option<u16>,
    #[arg(long)]
    pub hand_id: Option<String>,
    #[arg(long)]
    pub prefix: Option<String>,
    /// Record everything the hand's local services carry to this MCAP file meanwhile.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Print the bridge's counters as JSON (stdout) when stopped.
    #[arg(long)]
    pub json: bool,
}

impl Ros2Args {
    pub fn run(self) -> Result<(), Error> {
        signals::install();
        let mut config =
            crate::runtime::load(&self.config, self.hand_id.clone(), self.prefix.clone())?;
        if let Some(d) = self.domain_id {
            config.ros2.domain_id = Some(d);
        }
        let names: Vec<String> = crate::registry()
            .build_hand(&config.source)?
            .actuators()
            .iter()
            .map(|a| a.name.clone())
            .collect();
        let err = |e: synhand_runtime::RuntimeError| Error::io(&self.config, e);
        let mut bridge = synhand_ros2::Ros2Bridge::new(&config, names).map_err(err)?;
        let recorder = match &self.record {
            Some(out) => Some(crate::cmd::record::RecorderThread::start(
                &config,
                out,
                &[&self.config],
            )?),
            None => None,
        };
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
        super::bridge_loop(
            &mut bridge,
            "synhand ros2",
            Duration::from_micros(500),
            &self.config,
        )?;
        let c = bridge.run(|| true).map_err(err)?;
        if let Some(r) = recorder {
            crate::cmd::record::print_record_report(&r.finish()?);
        }
        if self.json {
            super::print_json(&c);
        } else {
            eprintln!("synhand ros2: stopped: {c:?}");
        }
        Ok(())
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
