//! `synhand bridge zenoh`: a hand's services between machines over Zenoh
//! ([`synhand_bridge`]).

use std::time::Duration;
use synhand_core::Error;

/// Carry a hand's services to other machines.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum BridgeCommand {
    /// Over Zenoh: `--side node` on the machine that runs the node and the hand, `--side remote`
    /// on one that sends inputs or watches.
    Zenoh(ZenohArgs),
}

impl BridgeCommand {
    pub fn run(self) -> Result<(), Error> {
        match self {
            BridgeCommand::Zenoh(a) => a.run(),
        }
    }
}

#[derive(clap::Args, Debug, Clone)]
pub struct ZenohArgs {
    #[command(flatten)]
    pub common: super::BridgeArgs,
    /// `node`: inputs from Zenoh, everything else to it; `remote`: the other way round.
    #[arg(long, value_parser = ["node", "remote"])]
    pub side: String,
    /// Add a Zenoh endpoint to listen on (`tcp/0.0.0.0:7447`), after `[zenoh] listen`.
    #[arg(long)]
    pub listen: Vec<String>,
    /// Add a Zenoh endpoint to connect to (`tcp/192.168.1.20:7447`), after `[zenoh] connect`.
    #[arg(long)]
    pub connect: Vec<String>,
}

impl ZenohArgs {
    pub fn run(self) -> Result<(), Error> {
        let a = &self.common;
        let mut config = a.load()?;
        config.zenoh.listen.extend(self.listen.iter().cloned());
        config.zenoh.connect.extend(self.connect.iter().cloned());
        config
            .check_settings()
            .map_err(synhand_core::Error::Config)?;
        let side = if self.side == "node" {
            synhand_bridge::Side::Node
        } else {
            synhand_bridge::Side::Remote
        };
        let mut bridge =
            synhand_bridge::ZenohBridge::new(&config, side).map_err(|e| Error::io(&a.config, e))?;
        eprintln!(
            "synhand bridge zenoh [{}]: side {}, keys synhand/{}/*; listen {:?}, connect {:?}",
            bridge.hand_id(),
            self.side,
            bridge.hand_id(),
            config.zenoh.listen,
            config.zenoh.connect
        );
        a.serve(
            &config,
            &mut bridge,
            "synhand bridge zenoh",
            Duration::from_micros(200),
            |b| Ok(b.counters.clone()),
        )
    }
}

impl super::Carrier for synhand_bridge::ZenohBridge {
    fn poll(&mut self) -> Result<usize, synhand_runtime::RuntimeError> {
        synhand_bridge::ZenohBridge::poll(self)
    }
    fn last_refusal(&self) -> Option<&str> {
        self.last_refusal.as_deref()
    }
}
