//! `synhand bridge zenoh`: a hand's services between machines over Zenoh
//! ([`synhand_bridge`]).

use std::path::PathBuf;
use std::time::Duration;
use synhand_core::Error;
use synhand_runtime::signals;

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
    pub config: PathBuf,
    /// `node`: inputs from Zenoh, everything else to it; `remote`: the other way round.
    #[arg(long, value_parser = ["node", "remote"])]
    pub side: String,
    /// Add a Zenoh endpoint to listen on (`tcp/0.0.0.0:7447`), after `[zenoh] listen`.
    #[arg(long)]
    pub listen: Vec<String>,
    /// Add a Zenoh endpoint to connect to (`tcp/192.168.1.20:7447`), after `[zenoh] connect`.
    #[arg(long)]
    pub connect: Vec<String>,
    #[arg(long)]
    pub hand_id: Option<String>,
    #[arg(long)]
    pub prefix: Option<String>,
    /// Record everything the hand's local services carry to this MCAP file meanwhile.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Print the counters as JSON (stdout) when stopped.
    #[arg(long)]
    pub json: bool,
}

impl ZenohArgs {
    pub fn run(self) -> Result<(), Error> {
        signals::install();
        let mut config =
            crate::runtime::load(&self.config, self.hand_id.clone(), self.prefix.clone())?;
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
        let err = |e: synhand_runtime::RuntimeError| Error::io(&self.config, e);
        let mut bridge = synhand_bridge::ZenohBridge::new(&config, side).map_err(err)?;
        let recorder = match &self.record {
            Some(out) => Some(crate::cmd::record::RecorderThread::start(
                &config,
                out,
                &[&self.config],
            )?),
            None => None,
        };
        eprintln!(
            "synhand bridge zenoh [{}]: side {}, keys synhand/{}/*; listen {:?}, connect {:?}",
            bridge.hand_id(),
            self.side,
            bridge.hand_id(),
            config.zenoh.listen,
            config.zenoh.connect
        );
        super::bridge_loop(
            &mut bridge,
            "synhand bridge zenoh",
            Duration::from_micros(200),
            &self.config,
        )?;
        let c = bridge.counters.clone();
        if let Some(r) = recorder {
            crate::cmd::record::print_record_report(&r.finish()?);
        }
        if self.json {
            super::print_json(&c);
        } else {
            eprintln!("synhand bridge zenoh: stopped: {c:?}");
        }
        Ok(())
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
