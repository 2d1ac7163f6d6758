//! # synhand-runtime
//!
//! synhand as a set of processes over iceoryx2 shared memory:
//!
//! ```text
//!  synhand send ──input──▶ synhand run ──command──▶ synhand sim-hand (or a real driver)
//!                 (event)   (pipeline)  ──posture, status, schema──▶ monitors
//!                                          ◀──state── hand
//! ```
//!
//! - [`node`]: the node, with its lifecycle (configure → activate → run → shutdown); the loop
//!   allocates and locks nothing.
//! - [`sim`]: the simulated hand: a first-order servo per actuator with speed and position limits.
//! - [`send`]: publishes inputs from a CSV file, stdin, or a sine or ramp generator.
//! - [`bench`](mod@bench): end-to-end latency and the highest sustained step rate.
//! - [`realtime`]: `[runtime.realtime]`: SCHED_FIFO, CPU pinning, mlockall, `/dev/cpu_dma_latency`.
//! - [`client`]: subscribe to a hand's services from any program (tests, monitors).
//! - [`presence`]: one owner per hand; crashed peers found whoever cleaned up after them.
//!
//! Messages, service names and QoS are in [`synhand_core::wire`].

pub mod bench;
pub mod client;
pub mod feedback;
pub mod node;
pub mod presence;
pub mod realtime;
pub mod record;
pub mod replay;
pub mod rt_alloc;
pub mod send;
pub mod signals;
pub mod sim;

mod monitor;

use synhand_core::wire::WireError;

/// Errors of the runtime processes.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error(transparent)]
    Synhand(#[from] synhand_core::Error),
    #[error(transparent)]
    Config(#[from] synhand_core::ConfigError),
    #[error(transparent)]
    Wire(#[from] WireError),
    #[error("{0}")]
    Ipc(String),
    /// Another process owns the hand's commands or states ([`presence::Owner`]).
    #[error("{0}")]
    Owned(String),
    #[error("{0}")]
    Other(String),
}

pub(crate) fn ipc<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> RuntimeError + '_ {
    move |e| RuntimeError::Ipc(format!("{what}: {}", synhand_core::wire::explain(&e)))
}

/// The iceoryx2 node of one synhand process: named `<role>/<hand_id>`, with iceoryx2's own
/// signal handling off (the process installs its own, see [`signals`]), dead nodes of earlier
/// runs cleaned up first.
pub fn iox_node(
    role: &str,
    hand_id: &str,
) -> Result<iceoryx2::node::Node<iceoryx2::service::ipc::Service>, RuntimeError> {
    use iceoryx2::prelude::*;
    init_logging();
    let name = format!("{role}/{hand_id}");
    let name = NodeName::new(&name).map_err(ipc("node name"))?;
    let node = NodeBuilder::new()
        .name(&name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(ipc("cannot create the node"))?;
    Ok(node)
}

/// iceoryx2 logs errors only, unless `IOX2_LOG_LEVEL` says otherwise.
pub fn init_logging() {
    use iceoryx2::prelude::*;
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| set_log_level_from_env_or(LogLevel::Error));
}

/// Everything `synhand run` checks before it touches the bus, for `synhand check` to run
/// too: distinct, valid service names, a `safe_posture` of one finite value per target
/// actuator, message capacities.
pub fn check_node(
    config: &synhand_core::Config,
    pipeline: &synhand_core::Pipeline,
) -> Result<Vec<f64>, RuntimeError> {
    let hand_id = hand_id(config);
    synhand_core::runtime::check_distinct_services(&config.runtime, &hand_id)
        .map_err(|(field, m)| config.field_error("runtime", &field, m))?;
    let source = pipeline.source();
    for (what, n) in [
        ("inputs", source.input_dim()),
        ("target actuators", pipeline.command_layout().len()),
        ("source actuators", pipeline.source_hand().n_actuators()),
    ] {
        if n > synhand_core::wire::CAPACITY {
            return Err(RuntimeError::Other(format!(
                "{}: the pipeline has {n} {what}; a message holds at most {}",
                config.file().display(),
                synhand_core::wire::CAPACITY
            )));
        }
    }
    let safe = config
        .runtime
        .safe_posture
        .resolve(pipeline.command_layout())
        .map_err(|m| config.field_error("runtime", "safe_posture", m))?;
    Ok(safe)
}

/// Everything `synhand sim-hand` checks before it touches the bus: its service names and a
/// `[sim] initial` of one finite value per actuator of `hand` (the config's target hand).
pub fn check_sim(
    config: &synhand_core::Config,
    hand: &dyn synhand_core::HandKinematics,
) -> Result<Vec<f64>, RuntimeError> {
    synhand_core::runtime::check_distinct_services(&config.runtime, &hand_id(config))
        .map_err(|(field, m)| config.field_error("runtime", &field, m))?;
    if hand.actuators().len() > synhand_core::wire::CAPACITY
        || hand.joints().len() > synhand_core::wire::CAPACITY
    {
        return Err(RuntimeError::Other(format!(
            "hand '{}' has more than {} actuators or joints",
            hand.name(),
            synhand_core::wire::CAPACITY
        )));
    }
    Ok(config
        .sim
        .initial
        .resolve(hand.actuators())
        .map_err(|m| config.field_error("sim", "initial", m))?)
}

/// The hand id a config runs under: `[runtime] hand_id`, else the target hand's plugin name.
pub fn hand_id(config: &synhand_core::Config) -> String {
    config
        .runtime
        .hand_id
        .clone()
        .unwrap_or_else(|| config.target.name.clone())
}

type Iox = iceoryx2::node::Node<iceoryx2::service::ipc::Service>;

/// A publisher on a service opened with [`wire::open_service`](synhand_core::wire::open_service).
pub(crate) fn publisher<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    iox: &Iox,
    service: &str,
    layout: &synhand_core::wire::Layout,
    qos: synhand_core::wire::Qos,
) -> Result<
    iceoryx2::port::publisher::Publisher<iceoryx2::service::ipc::Service, T, ()>,
    RuntimeError,
> {
    synhand_core::wire::open_service::<T>(iox, service, layout, qos)?
        .publisher_builder()
        .create()
        .map_err(|e| {
            RuntimeError::Ipc(format!(
                "publisher on '{service}': {}",
                synhand_core::wire::explain(&e)
            ))
        })
}

/// A subscriber with a buffer of `buffer` samples.
pub(crate) fn subscriber<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    iox: &Iox,
    service: &str,
    layout: &synhand_core::wire::Layout,
    qos: synhand_core::wire::Qos,
    buffer: usize,
) -> Result<
    iceoryx2::port::subscriber::Subscriber<iceoryx2::service::ipc::Service, T, ()>,
    RuntimeError,
> {
    synhand_core::wire::open_service::<T>(iox, service, layout, qos)?
        .subscriber_builder()
        .buffer_size(buffer)
        .create()
        .map_err(|e| {
            RuntimeError::Ipc(format!(
                "subscriber on '{service}': {}",
                synhand_core::wire::explain(&e)
            ))
        })
}

/// The listener on the input's event, in blocking mode; none in busy-poll mode.
pub(crate) fn input_listener(
    iox: &Iox,
    services: &synhand_core::wire::Services,
    mode: synhand_core::WaitMode,
) -> Result<Option<iceoryx2::port::listener::Listener<iceoryx2::service::ipc::Service>>, RuntimeError>
{
    match mode {
        synhand_core::WaitMode::Blocking => Ok(Some(
            synhand_core::wire::open_event(iox, &services.input_event)?
                .listener_builder()
                .create()
                .map_err(ipc("input listener"))?,
        )),
        synhand_core::WaitMode::BusyPoll => Ok(None),
    }
}
