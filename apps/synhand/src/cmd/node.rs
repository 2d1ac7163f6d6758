//! The arguments of the runtime subcommands (`run`, `sim-hand`, `send`, `status`,
//! `bench-runtime`); their work is in [`crate::runtime`].

use std::path::PathBuf;
use synhand_core::Error;

/// Run the node: compose the config's pipeline, take inputs over iceoryx2, publish commands.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    pub config: PathBuf,
    /// Override `[runtime] wait`: busy-poll or blocking.
    #[arg(long, value_parser = crate::runtime::parse_wait)]
    pub wait: Option<synhand_core::WaitMode>,
    /// Override `[runtime] spin_before_s` (blocking mode).
    #[arg(long, allow_hyphen_values = true)]
    pub spin_before: Option<f64>,
    /// Override `[pipeline] rate_hz`.
    #[arg(long, allow_hyphen_values = true)]
    pub rate: Option<f64>,
    /// Override `[runtime] hand_id`.
    #[arg(long)]
    pub hand_id: Option<String>,
    /// Override `[runtime] prefix`.
    #[arg(long)]
    pub prefix: Option<String>,
    /// Override `[runtime.realtime] priority`: SCHED_FIFO priority of the control loop.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=99))]
    pub priority: Option<u8>,
    /// Override `[runtime.realtime] cpu`: pin the control loop to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Set `[runtime.realtime] lock_memory`: mlockall once configured.
    #[arg(long)]
    pub lock_memory: bool,
    /// Override `[runtime.realtime] cpu_dma_latency_us`: hold this PM QoS request (µs).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=i32::MAX as i64))]
    pub cpu_dma_latency_us: Option<u32>,
    /// No messages from the supervisor on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// Record everything the hand's services carry to this MCAP file while the node runs.
    #[arg(long)]
    pub record: Option<PathBuf>,
}

impl RunArgs {
    /// `synhand run`.
    pub fn run(self) -> Result<(), Error> {
        let Self {
            config,
            wait,
            spin_before,
            rate,
            hand_id,
            prefix,
            priority,
            cpu,
            lock_memory,
            cpu_dma_latency_us,
            quiet,
            record,
        } = self;
        let o = synhand_runtime::node::NodeOverrides {
            wait,
            spin_before_s: spin_before,
            rate_hz: rate,
            hand_id,
            prefix,
            priority,
            cpu,
            lock_memory,
            cpu_dma_latency_us,
            quiet,
        };
        crate::runtime::run_node(&config, &o, record.as_deref())?;
        Ok(())
    }
}

/// A simulated hand: follows the commands of the config's target hand, publishes joint states.
#[derive(clap::Args, Debug, Clone)]
pub struct SimHandArgs {
    pub config: PathBuf,
    #[arg(long)]
    pub hand_id: Option<String>,
    #[arg(long)]
    pub prefix: Option<String>,
}

impl SimHandArgs {
    /// `synhand sim-hand`.
    pub fn run(self) -> Result<(), Error> {
        let Self {
            config,
            hand_id,
            prefix,
        } = self;
        crate::runtime::sim_hand(&config, hand_id, prefix)?;
        Ok(())
    }
}

/// Publish inputs to a running node: from a CSV file, stdin, or a sine or ramp generator.
#[derive(clap::Args, Debug, Clone)]
pub struct SendArgs {
    pub config: PathBuf,
    #[command(flatten)]
    pub signal: crate::runtime::SignalArgs,
}

impl SendArgs {
    /// `synhand send`.
    pub fn run(self) -> Result<(), Error> {
        crate::runtime::send(&self.config, &self.signal)
    }
}

/// The running node's mode and counters, and the hand's last state.
#[derive(clap::Args, Debug, Clone)]
pub struct StatusArgs {
    pub config: PathBuf,
    #[arg(long)]
    pub hand_id: Option<String>,
    #[arg(long)]
    pub prefix: Option<String>,
    #[arg(long)]
    pub json: bool,
}

impl StatusArgs {
    /// `synhand status`.
    pub fn run(self) -> Result<(), Error> {
        let Self {
            config,
            hand_id,
            prefix,
            json,
        } = self;
        crate::runtime::status(&config, hand_id, prefix, json)?;
        Ok(())
    }
}

/// Measure the runtime across processes: end-to-end latency and the highest sustained step rate.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchRuntimeArgs {
    /// The node's config (default: the shipped demo config).
    #[arg(default_value_os_t = crate::shipped("apps/synhand/configs/demo.toml"))]
    pub config: PathBuf,
    /// Seconds of the latency run.
    #[arg(long, default_value = "10", value_parser = crate::args::seconds)]
    pub seconds: f64,
    #[arg(long, default_value = "1000", value_parser = crate::args::rate)]
    pub rate: f64,
    /// Rates of the sweep, Hz.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1000,2000,5000,10000,20000,50000",
        value_parser = crate::args::rate
    )]
    pub sweep: Vec<f64>,
    #[arg(long, default_value = "1", value_parser = crate::args::seconds)]
    pub sweep_seconds: f64,
    /// Also measure blocking mode with this `spin_before_s` (seconds; 0: don't).
    #[arg(long, default_value = "3e-4", value_parser = crate::args::seconds_or_zero)]
    pub spin_before: f64,
    /// Only this wait mode.
    #[arg(long, value_parser = crate::runtime::parse_wait)]
    pub wait: Option<synhand_core::WaitMode>,
    /// Also measure each mode with the node real-time tuned: `cpu_dma_latency_us = 0`,
    /// `lock_memory`, `priority = 80` (blocking mode only), pinned to the last CPU while the
    /// benchmark keeps to CPU 0 (needs root, or CAP_SYS_NICE and CAP_IPC_LOCK; what is
    /// refused is warned about).
    #[arg(long)]
    pub realtime: bool,
    #[arg(long)]
    pub json: bool,
}

impl BenchRuntimeArgs {
    /// `synhand bench-runtime`.
    pub fn run(self) -> Result<(), Error> {
        let Self {
            config,
            seconds,
            rate,
            sweep,
            sweep_seconds,
            spin_before,
            wait,
            realtime,
            json,
        } = self;
        let exe = std::env::current_exe().map_err(|e| Error::io("synhand", e))?;
        let modes = match wait {
            Some(w) => vec![w],
            None => vec![
                synhand_core::WaitMode::BusyPoll,
                synhand_core::WaitMode::Blocking,
            ],
        };
        let o = synhand_runtime::bench::BenchOptions {
            config,
            exe,
            modes,
            rate_hz: rate,
            seconds,
            sweep,
            sweep_seconds,
            spin_before_s: spin_before,
            realtime,
        };
        crate::runtime::bench_runtime(&o, json)?;
        Ok(())
    }
}

/// The peer `bench-runtime` measures the bare transport with: answers each input at once.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchEchoArgs {
    pub config: PathBuf,
    #[arg(long, value_parser = crate::runtime::parse_wait)]
    pub wait: synhand_core::WaitMode,
    #[arg(long)]
    pub hand_id: String,
}

impl BenchEchoArgs {
    /// `synhand bench-echo`.
    pub fn run(self) -> Result<(), Error> {
        let Self {
            config,
            wait,
            hand_id,
        } = self;
        crate::runtime::bench_echo(&config, wait, hand_id)?;
        Ok(())
    }
}
