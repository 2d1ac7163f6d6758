//! `synhand run`: the node. It composes the pipeline from a config, takes inputs from its input
//! service, steps, and publishes target actuator commands and the source-hand posture.
//!
//! ## Lifecycle (as ros2_control's)
//!
//! 1. [`RuntimeNode::configure`]: builds the pipeline, opens every service and port, allocates
//!    every buffer. Dead nodes of earlier runs are cleaned up first, so a killed run never blocks
//!    the next start.
//! 2. [`RuntimeNode::activate`]: publishes the schema and the initial command (mode `waiting`).
//! 3. [`RuntimeNode::cycle`], in a loop ([`RuntimeNode::run`]): allocates nothing and takes no
//!    lock. iceoryx2 0.10 itself takes one small `Rc` per published sample; under
//!    [`rt_alloc::RtAlloc`](crate::rt_alloc::RtAlloc) (installed by the `synhand` binary) those
//!    come from a fixed lock-free pool, and any heap allocation in the loop is counted and
//!    published (`heap_allocations`; the tests require 0).
//! 4. [`RuntimeNode::shutdown`]: publishes a last command (mode `stopped`) and releases the
//!    shared memory (dropping the ports and the iceoryx2 node).
//!
//! ## When the node steps
//!
//! A node steps as soon as an input arrives, and otherwise one period (`1 / rate_hz`) after its
//! previous step (1.5 periods after an input step, so that inputs arriving at the configured rate
//! are never raced by a timer step): inputs are answered at once (the end-to-end latency is one
//! step, not one period), and without inputs the node still publishes at `rate_hz`, which is
//! when stale input is noticed. Between steps it spins on the subscriber (`wait = "busy-poll"`) or sleeps on the
//! input's event (`wait = "blocking"`). The blocking mode `ppoll`s the event listener's socket
//! with the time left in the period, rather than through a `WaitSet`: iceoryx2 0.10's `WaitSet` fills a `Vec` on every wake
//! (waitset.rs, `wait_and_process_once_with_timeout`), which the loop must not do, and one
//! listener is all the node waits on.
//!
//! `spin_before_s` (blocking mode) is the middle way for periodic inputs: the node sleeps until
//! that long before the next input is due, then spins for it (at most twice that long) and sleeps
//! again. Periodic inputs then see busy-poll latency at a CPU cost of about
//! `2 · spin_before_s · rate_hz`; an input that comes early still wakes the node through its event.
//!
//! In busy-poll mode the node also loans a command sample and gives it back unsent every 20 µs
//! while it waits: after a millisecond of idling, the publish path is out of cache and one
//! round trip through iceoryx2 takes 7–8 µs on the development VM instead of 3 µs.
//!
//! ## Faults
//!
//! - An input that is not finite, has the wrong length, lies outside the source's input range,
//!   or carries another hand, layout or input kind is rejected and counted; the last valid
//!   command is held.
//! - No valid input for `input_timeout_s`: `on_stale = "hold"` keeps the last command,
//!   `"safe"` moves to `safe_posture` at no more than `safe_speed`. When inputs come back, the
//!   pipeline restarts from the posture the hand was sent last (a velocity-level mapping such as
//!   the virtual sphere integrates from there).
//! - A crashed peer is found by the supervisor thread, as a dead iceoryx2 node (whose shared
//!   memory it removes) or as a presence marker nobody holds ([`presence`](crate::presence):
//!   found even when another process cleaned the dead node up first); it is counted once and
//!   logged, and the node runs on.
//! - A second node for the same hand (the same command service) is refused before it opens a
//!   port, with the pid and start time of the running one ([`presence::Owner`](crate::presence::Owner)).
//! - SIGINT or SIGTERM end the loop; the node shuts down and exits 0.

use crate::monitor::{self, Shared};
use crate::{ipc, RuntimeError};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use synhand_core::wire::{
    self, Command, Counters, Header, Input, JointState, Layout, Mode, Posture, Schema, Services,
    Status, Values,
};
use synhand_core::{Config, Pipeline, Registry, RuntimeSettings, StaleBehaviour, WaitMode};

/// While spinning, how often the node touches its publish path so that it stays in cache.
const KEEP_WARM_NS: u64 = 20_000;

/// Overrides of the config, from the command line.
#[derive(Debug, Clone, Default)]
pub struct NodeOverrides {
    pub wait: Option<WaitMode>,
    /// Override `[runtime] spin_before_s`.
    pub spin_before_s: Option<f64>,
    pub rate_hz: Option<f64>,
    pub hand_id: Option<String>,
    pub prefix: Option<String>,
    /// Override `[runtime.realtime] priority`.
    pub priority: Option<u8>,
    /// Override `[runtime.realtime] cpu`.
    pub cpu: Option<usize>,
    /// Set `[runtime.realtime] lock_memory`.
    pub lock_memory: bool,
    /// Override `[runtime.realtime] cpu_dma_latency_us`.
    pub cpu_dma_latency_us: Option<u32>,
    /// No supervisor messages on stderr.
    pub quiet: bool,
}

impl NodeOverrides {
    /// The config with these overrides applied, checked by the same rules as a config file
    /// ([`Config::check_settings`]): a bad value is refused, naming the flag and the field it
    /// overrides (`--rate 0` as `[pipeline] rate_hz = 0` would be).
    pub fn apply(&self, config: &mut Config) -> Result<(), synhand_core::ConfigError> {
        if let Some(w) = self.wait {
            config.runtime.wait = w;
        }
        if let Some(r) = self.rate_hz {
            config.pipeline.rate_hz = r;
        }
        if let Some(s) = self.spin_before_s {
            config.runtime.spin_before_s = s;
        }
        if let Some(h) = &self.hand_id {
            config.runtime.hand_id = Some(h.clone());
        }
        if let Some(p) = &self.prefix {
            config.runtime.prefix = p.clone();
        }
        let rt = &mut config.runtime.realtime;
        rt.priority = self.priority.or(rt.priority);
        rt.cpu = self.cpu.or(rt.cpu);
        rt.lock_memory |= self.lock_memory;
        rt.cpu_dma_latency_us = self.cpu_dma_latency_us.or(rt.cpu_dma_latency_us);
        config.check_settings().map_err(|mut e| {
            let flag = match e.field.as_deref() {
                Some("pipeline.rate_hz") if self.rate_hz.is_some() => Some("--rate"),
                Some("runtime.spin_before_s") if self.spin_before_s.is_some() => {
                    Some("--spin-before")
                }
                Some("runtime.hand_id") if self.hand_id.is_some() => Some("--hand-id"),
                Some("runtime.prefix") if self.prefix.is_some() => Some("--prefix"),
                Some("runtime.realtime.priority") if self.priority.is_some() => Some("--priority"),
                Some("runtime.realtime.cpu") if self.cpu.is_some() => Some("--cpu"),
                Some("runtime.realtime.cpu_dma_latency_us")
                    if self.cpu_dma_latency_us.is_some() =>
                {
                    Some("--cpu-dma-latency-us")
                }
                _ => None,
            };
            if let Some(flag) = flag {
                e.message = format!(
                    "{} (given by {flag}, which overrides `{}`)",
                    e.message,
                    e.field.as_deref().unwrap_or("")
                );
                e.file = std::path::PathBuf::from(flag);
                e.line = None;
                e.column = None;
                e.field = None;
            }
            e
        })
    }
}

/// The senders a node has heard from (by iceoryx2 publisher id), each with the last sequence
/// number it sent. Inputs missed are counted per sender, so that several senders, each
/// numbering its own inputs from 1, give exact counts: for every sender, inputs accepted +
/// rejected + missed = its last sequence number. A sender's first input at sequence `s` counts
/// the `s − 1` before it as missed (sent before this node subscribed, or overwritten). A fixed
/// table (no allocation in the loop) of [`Senders::SLOTS`] senders, far more than the input
/// service admits at once; when more come and go, the one heard from longest ago is forgotten.
#[derive(Debug, Clone, Copy, Default)]
struct Senders {
    /// (publisher id, last seq, step last heard); id 0: free.
    slots: [(u128, u64, u64); Senders::SLOTS],
}

impl Senders {
    const SLOTS: usize = 32;

    /// Records input `seq` from `sender` at `step`; returns how many of its inputs were
    /// skipped since its previous one (all before `seq` for a sender heard for the first
    /// time; 0 for one whose numbering went back).
    fn observe(&mut self, sender: u128, seq: u64, step: u64) -> u64 {
        let sender = sender.max(1);
        if let Some(slot) = self.slots.iter_mut().find(|s| s.0 == sender) {
            let last = slot.1;
            *slot = (sender, seq, step);
            return seq.saturating_sub(last + 1);
        }
        // A free slot (id 0), else the one heard from least recently.
        let mut oldest = 0;
        for i in 1..Self::SLOTS {
            let (id, _, heard) = self.slots[i];
            let (oid, _, oheard) = self.slots[oldest];
            if oid != 0 && (id == 0 || heard < oheard) {
                oldest = i;
            }
        }
        self.slots[oldest] = (sender, seq, step);
        seq.saturating_sub(1)
    }
}

/// Why a cycle stepped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CycleKind {
    /// A valid input arrived.
    Input,
    /// Inputs arrived, none valid: the last command was held.
    Rejected,
    /// The period ended without input.
    Timer,
}

/// A configured node.
pub struct RuntimeNode {
    pipeline: Pipeline,
    settings: RuntimeSettings,
    hand_id: String,
    services: Services,
    // Ports. Field order is drop order: ports before the iceoryx2 node.
    input_sub: Subscriber<ipc::Service, Input, ()>,
    listener: Option<Listener<ipc::Service>>,
    /// The listener's socket, for `ppoll`.
    listener_fd: i32,
    command_pub: Publisher<ipc::Service, Command, ()>,
    posture_pub: Publisher<ipc::Service, Posture, ()>,
    status_pub: Publisher<ipc::Service, Status, ()>,
    schema_pub: Publisher<ipc::Service, Schema, ()>,
    /// The hand's joint states (`[runtime.feedback]`).
    state_sub: Subscriber<ipc::Service, JointState, ()>,
    schema: Box<Schema>,
    _iox: Node<ipc::Service>,
    // What inputs must carry.
    input_header: Header,
    input_kind: u32,
    input_ranges: Vec<(f64, f64)>,
    command_header: Header,
    posture_header: Header,
    // Buffers.
    input: Vec<f64>,
    command: Vec<f64>,
    safe: Vec<f64>,
    command_msg: Command,
    posture_msg: Posture,
    /// The hand's latest state, and whether one came.
    state: JointState,
    have_state: bool,
    /// The command sent before this step's (what the hand's tracking error is measured against).
    last_sent: Vec<f64>,
    holds: crate::feedback::FingerHolds,
    // State.
    mode: Mode,
    counters: Counters,
    senders: Senders,
    seq: u64,
    /// The status messages' own sequence (each publisher counts its messages from 1).
    status_seq: u64,
    posture_seq: u64,
    input_seq: u64,
    input_stamp_ns: u64,
    last_step_ns: u64,
    last_valid_ns: u64,
    next_status_ns: u64,
    period_ns: u64,
    timeout_ns: u64,
    status_period_ns: u64,
    restart_pipeline: bool,
    grace_ns: u64,
    spin_ns: u64,
    shared: Arc<Shared>,
    supervisor: Option<std::thread::JoinHandle<()>>,
    quiet: bool,
    /// `[runtime.realtime]`'s process-wide part (memory lock, PM QoS request), held until drop.
    realtime: crate::realtime::RealtimeGuard,
    /// This node's claim on the hand's commands, and its presence marker; released last.
    _owner: crate::presence::Owner,
    _peer: crate::presence::Peer,
}

impl RuntimeNode {
    /// Configure: everything that allocates happens here.
    pub fn configure(
        config: &Config,
        registry: &Registry,
        quiet: bool,
    ) -> Result<Self, RuntimeError> {
        let hand_id = crate::hand_id(config);
        let settings = config.runtime.clone();
        let services = Services::new(&settings, &hand_id);
        let pipeline = Pipeline::from_config(config, registry)?;
        let safe = crate::check_node(config, &pipeline)?;
        // Before any port: a second node for this hand is refused and the first drives on.
        let owner = crate::presence::Owner::claim(&services.command, "synhand run", &hand_id)?;
        let peer = crate::presence::Peer::join(&settings.prefix, &hand_id, "synhand run")?;
        let source = pipeline.source();
        let n_in = source.input_dim();
        let input_names: Vec<String> = source.input_names().to_vec();
        let actuators: Vec<String> = pipeline
            .command_layout()
            .iter()
            .map(|a| a.name.clone())
            .collect();
        let source_names: Vec<String> = pipeline
            .source_hand()
            .actuators()
            .iter()
            .map(|a| a.name.clone())
            .collect();
        let input_layout = Layout::new(&hand_id, &input_names).with_kind(source.input_kind());
        let command_layout = Layout::new(&hand_id, &actuators);
        let posture_layout = Layout::new(&hand_id, &source_names);
        let input_kind = wire::input_kind_code(source.input_kind());
        let input_ranges = (0..n_in).map(|i| source.input_range(i)).collect();

        monitor::clean_dead_nodes();
        let iox = crate::iox_node("synhand-run", &hand_id)?;
        let input_sub = crate::subscriber::<Input>(
            &iox,
            &services.input,
            &input_layout,
            wire::INPUT_QOS,
            wire::INPUT_QOS.buffer,
        )?;
        let listener = crate::input_listener(&iox, &services, settings.wait)?;
        // SAFETY: the descriptor is only polled, while `listener` (which owns it) lives.
        let listener_fd = listener
            .as_ref()
            .map(|l| unsafe { l.file_descriptor().native_handle() })
            .unwrap_or(-1);
        let command_pub = crate::publisher::<Command>(
            &iox,
            &services.command,
            &command_layout,
            wire::COMMAND_QOS,
        )?;
        let posture_pub = crate::publisher::<Posture>(
            &iox,
            &services.posture,
            &posture_layout,
            wire::MONITOR_QOS,
        )?;
        let status_pub = crate::publisher::<Status>(
            &iox,
            &services.status,
            &wire::status_layout(&hand_id),
            wire::MONITOR_QOS,
        )?;
        let schema_pub = crate::publisher::<Schema>(
            &iox,
            &services.schema,
            &wire::schema_layout(&hand_id),
            wire::SCHEMA_QOS,
        )?;
        // The hand's state has the command's layout (its actuators); only the newest is used.
        let state_sub = crate::subscriber::<JointState>(
            &iox,
            &services.state,
            &command_layout,
            wire::MONITOR_QOS,
            1,
        )?;
        let holds = crate::feedback::FingerHolds::new(
            pipeline.target_hand().as_ref(),
            pipeline.initial_target(),
            settings.feedback.clone(),
        )
        .map_err(synhand_core::Error::from)?;

        let mut schema = Box::new(Schema {
            header: command_layout.header(),
            hand_id: wire::name(&hand_id),
            target_hand: wire::name(pipeline.target_hand().name()),
            input_kind,
            n_inputs: n_in as u32,
            n_actuators: actuators.len() as u32,
            reserved: 0,
            input_layout: input_layout.hash,
            inputs: [[0; wire::NAME_LEN]; wire::CAPACITY],
            actuators: [[0; wire::NAME_LEN]; wire::CAPACITY],
            limits: [[0.0; 2]; wire::CAPACITY],
        });
        for (i, n) in input_names.iter().enumerate() {
            schema.inputs[i] = wire::name(n);
        }
        for (i, a) in pipeline.command_layout().iter().enumerate() {
            schema.actuators[i] = wire::name(&a.name);
            schema.limits[i] = a.limits;
        }

        let nt = actuators.len();
        let rate = config.pipeline.rate_hz;
        let shared = Arc::new(Shared::default());
        let mut node = Self {
            pipeline,
            hand_id,
            services,
            input_sub,
            listener,
            listener_fd,
            command_pub,
            posture_pub,
            status_pub,
            schema_pub,
            state_sub,
            schema,
            _iox: iox,
            input_header: input_layout.header(),
            input_kind,
            input_ranges,
            command_header: command_layout.header(),
            posture_header: posture_layout.header(),
            input: vec![0.0; n_in],
            command: vec![0.0; nt],
            safe,
            command_msg: Command::default(),
            posture_msg: Posture::default(),
            state: JointState::default(),
            have_state: false,
            last_sent: vec![0.0; nt],
            holds,
            mode: Mode::Waiting,
            counters: Counters::default(),
            senders: Senders::default(),
            seq: 0,
            status_seq: 0,
            posture_seq: 0,
            input_seq: 0,
            input_stamp_ns: 0,
            last_step_ns: 0,
            last_valid_ns: 0,
            next_status_ns: 0,
            period_ns: (1e9 / rate).round().max(1.0) as u64,
            timeout_ns: (settings.input_timeout_s * 1e9) as u64,
            status_period_ns: (1e9 / settings.status_rate_hz) as u64,
            restart_pipeline: false,
            grace_ns: 0,
            spin_ns: (settings.spin_before_s * 1e9) as u64,
            settings,
            shared,
            supervisor: None,
            quiet,
            realtime: Default::default(),
            _owner: owner,
            _peer: peer,
        };
        // Last, once everything is allocated: mlockall then locks what the loop will touch.
        node.realtime = crate::realtime::hold_process(&node.settings.realtime)?;
        Ok(node)
    }

    /// The hand id this node runs under.
    pub fn hand_id(&self) -> &str {
        &self.hand_id
    }
    /// Its service names.
    pub fn services(&self) -> &Services {
        &self.services
    }
    /// The counters so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }
    pub fn mode(&self) -> Mode {
        self.mode
    }
    /// The command last published.
    pub fn command(&self) -> &[f64] {
        &self.command
    }
    pub fn pipeline(&self) -> &Pipeline {
        &self.pipeline
    }

    /// Activate: publishes the schema and the initial command; starts the supervisor.
    pub fn activate(&mut self) -> Result<(), RuntimeError> {
        let now = wire::monotonic_ns();
        self.schema.header.seq = 1;
        self.schema.header.stamp_ns = now;
        self.schema_pub
            .send_copy(*self.schema)
            .map_err(ipc("publishing the schema"))?;
        let initial = self.pipeline.initial_target().to_vec();
        self.command.copy_from_slice(&initial);
        self.mode = Mode::Waiting;
        self.last_step_ns = now;
        self.last_valid_ns = now;
        self.next_status_ns = now;
        self.publish_command(now)?;
        // The first publish on each port faults its shared memory in: do it here, not in a step.
        self.posture_msg.header = self.posture_header;
        self.posture_seq += 1;
        self.posture_msg.header.seq = self.posture_seq;
        self.posture_msg.header.stamp_ns = now;
        self.posture_msg.tracking_error = f64::NAN;
        let _ = self.posture_msg.values.set(self.pipeline.source_posture());
        let _ = self.posture_pub.send_copy(self.posture_msg);
        self.publish_status(now);
        self.supervisor = Some(
            monitor::spawn(
                format!("synhand run [{}]", self.hand_id),
                (self.settings.prefix.clone(), self.hand_id.clone()),
                self.shared.clone(),
                self.quiet,
            )
            .map_err(|e| RuntimeError::Other(format!("cannot start the supervisor thread: {e}")))?,
        );
        Ok(())
    }

    /// Runs cycles until `stop()` says so (SIGINT/SIGTERM for the CLI) or `max_steps` have run.
    /// The calling thread first takes `[runtime.realtime]`'s priority and CPU.
    pub fn run(
        &mut self,
        stop: impl Fn() -> bool,
        max_steps: Option<u64>,
    ) -> Result<(), RuntimeError> {
        let thread = crate::realtime::enter_loop(&self.settings.realtime)?;
        if self.settings.wait == WaitMode::BusyPoll && self.settings.realtime.priority.is_some() {
            if let Some(w) = crate::realtime::busy_fifo_warning() {
                eprintln!("warning: synhand run [{}]: {w}", self.hand_id);
            }
        }
        if !self.quiet && self.settings.realtime.any() {
            let all: Vec<&str> = self
                .realtime
                .applied()
                .iter()
                .chain(&thread)
                .map(String::as_str)
                .collect();
            eprintln!(
                "synhand run [{}]: real-time: {}",
                self.hand_id,
                if all.is_empty() {
                    "nothing applied".to_string()
                } else {
                    all.join(", ")
                }
            );
        }
        let _rt = crate::rt_alloc::LoopGuard::enter();
        while !stop() {
            if let Some(m) = max_steps {
                if self.counters.steps >= m {
                    break;
                }
            }
            self.cycle(&stop)?;
        }
        Ok(())
    }

    /// One cycle: wait for an input or the end of the period, step, publish. Allocates nothing.
    pub fn cycle(&mut self, stop: &impl Fn() -> bool) -> Result<CycleKind, RuntimeError> {
        // After an input step the timer waits half a period longer, so that inputs arriving at
        // the configured rate are answered on arrival and never raced by a timer step.
        let deadline = self.last_step_ns + self.period_ns + self.grace_ns;
        match self.settings.wait {
            WaitMode::BusyPoll => {
                let mut warmed = wire::monotonic_ns();
                loop {
                    if self.input_sub.has_samples().unwrap_or(true) {
                        break;
                    }
                    let now = wire::monotonic_ns();
                    if now >= deadline || stop() {
                        break;
                    }
                    self.keep_warm(now, &mut warmed);
                    std::hint::spin_loop();
                }
            }
            WaitMode::Blocking => {
                // With `spin_before_s`, wake that long before the next input is due (one period
                // after the last) and spin until it comes, for at most twice that long.
                let (spin_from, spin_until) = if self.spin_ns > 0 && self.mode == Mode::Running {
                    let from = (self.last_valid_ns + self.period_ns).saturating_sub(self.spin_ns);
                    (from.min(deadline), (from + 2 * self.spin_ns).min(deadline))
                } else {
                    (deadline, deadline)
                };
                let mut warmed = 0;
                while let Some(l) = &self.listener {
                    if self.input_sub.has_samples().unwrap_or(true) || stop() {
                        break;
                    }
                    let now = wire::monotonic_ns();
                    if now >= deadline {
                        break;
                    }
                    if now >= spin_from && now < spin_until {
                        self.keep_warm(now, &mut warmed);
                        std::hint::spin_loop();
                        continue;
                    }
                    let wake = if now < spin_from { spin_from } else { deadline };
                    // Returns on an event (perhaps one left from an input already taken: the
                    // loop then waits again), at `wake`, or early on a signal.
                    wait_readable(self.listener_fd, wake - now);
                    // An input: step at once and leave its event in the socket (the next wait
                    // returns on it and takes it here), so that the receive syscall is not
                    // between the input and its command.
                    if self.input_sub.has_samples().unwrap_or(true) {
                        break;
                    }
                    let _ = l.try_wait(|_| {});
                }
            }
        }
        let t0 = wire::monotonic_ns();
        let mut valid = false;
        let mut arrived = false;
        loop {
            let sample = match self.input_sub.receive() {
                Ok(Some(s)) => s,
                Ok(None) => break,
                Err(_) => break,
            };
            arrived = true;
            // Every input counts for the sender's numbering, valid or not.
            let missed = self.senders.observe(
                sample.header().publisher_id().value(),
                sample.header.seq,
                self.counters.steps + 1,
            );
            self.counters.inputs_missed += missed;
            if self.accept(&sample) {
                valid = true;
            }
        }
        self.grace_ns = if valid { self.period_ns / 2 } else { 0 };
        let kind = if valid {
            self.step_on_input(t0);
            CycleKind::Input
        } else {
            self.on_no_input(t0);
            if arrived {
                CycleKind::Rejected
            } else {
                CycleKind::Timer
            }
        };
        self.publish_command(t0)?;
        if valid {
            self.posture_msg.header = self.posture_header;
            self.posture_seq += 1;
            self.posture_msg.header.seq = self.posture_seq;
            self.posture_msg.header.stamp_ns = t0;
            self.posture_msg.input_seq = self.input_seq;
            self.posture_msg.tracking_error =
                self.pipeline.source().tracking_error().unwrap_or(f64::NAN);
            let _ = self.posture_msg.values.set(self.pipeline.source_posture());
            let _ = self.posture_pub.send_copy(self.posture_msg);
        }
        self.counters.dead_peers = self.shared.dead_peers.load(Ordering::Relaxed);
        self.counters.heap_allocations = crate::rt_alloc::loop_heap_allocations();
        self.counters.steps += 1;
        let took = wire::monotonic_ns().saturating_sub(t0);
        self.counters.max_step_ns = self.counters.max_step_ns.max(took);
        if t0 >= self.next_status_ns {
            self.publish_status(t0);
            // Again at the status rate, for subscribers that joined since (a fixed-size copy).
            self.schema.header.seq += 1;
            self.schema.header.stamp_ns = t0;
            let _ = self.schema_pub.send_copy(*self.schema);
            self.next_status_ns = t0 + self.status_period_ns;
        }
        self.shared.store(self.mode as u32, &self.counters);
        self.last_step_ns = t0;
        Ok(kind)
    }

    /// While spinning: every [`KEEP_WARM_NS`] since `warmed`, loan a command sample and give it
    /// back unsent, which keeps the publish path in cache (measured: p50 7 -> 3 us, p99 20 ->
    /// 10 us end to end on the development VM).
    #[inline]
    fn keep_warm(&self, now: u64, warmed: &mut u64) {
        if now - *warmed > KEEP_WARM_NS {
            let _ = self.command_pub.loan_uninit();
            *warmed = now;
        }
    }

    /// Checks one input; copies it into `self.input` when valid. No allocation.
    fn accept(&mut self, msg: &Input) -> bool {
        let h = &msg.header;
        if h.hand != self.input_header.hand
            || h.layout != self.input_header.layout
            || msg.kind != self.input_kind
        {
            self.counters.rejected_foreign += 1;
            return false;
        }
        let Some(v) = msg.values.get() else {
            self.counters.rejected_length += 1;
            return false;
        };
        if v.len() != self.input.len() {
            self.counters.rejected_length += 1;
            return false;
        }
        if v.iter().any(|x| !x.is_finite()) {
            self.counters.rejected_not_finite += 1;
            return false;
        }
        if v.iter()
            .zip(&self.input_ranges)
            .any(|(&x, &(lo, hi))| x < lo || x > hi)
        {
            self.counters.rejected_range += 1;
            return false;
        }
        self.input.copy_from_slice(v);
        self.input_seq = h.seq;
        self.input_stamp_ns = h.stamp_ns;
        self.counters.inputs_accepted += 1;
        self.counters.last_input_seq = h.seq;
        true
    }

    fn step_on_input(&mut self, now: u64) {
        if self.restart_pipeline {
            // Back from stale: restart the pipeline from what the hand was sent last.
            let _ = self.pipeline.set_initial_target(&self.command);
            self.pipeline.reset();
            self.holds.release_all();
            self.restart_pipeline = false;
        }
        self.last_sent.copy_from_slice(&self.command);
        // `step` leaves `command` untouched on error: the last valid command is held.
        match self.pipeline.step(&self.input, &mut self.command) {
            Ok(_) => {
                self.mode = Mode::Running;
                self.last_valid_ns = now;
                // The hand's newest state holds the fingers that stopped (`[runtime.feedback]`).
                while let Ok(Some(s)) = self.state_sub.receive() {
                    if s.header.hand == self.command_header.hand
                        && s.header.layout == self.command_header.layout
                    {
                        self.state = *s;
                        self.have_state = true;
                    }
                }
                let state = self.have_state.then_some(&self.state);
                self.holds.apply(state, &self.last_sent, &mut self.command);
                self.counters.holds = self.holds.holds;
                self.counters.held_fingers = self.holds.mask();
            }
            Err(_) => self.counters.step_errors += 1,
        }
    }

    fn on_no_input(&mut self, now: u64) {
        let stale = matches!(self.mode, Mode::Running | Mode::StaleHold | Mode::StaleSafe)
            && now.saturating_sub(self.last_valid_ns) > self.timeout_ns;
        if !stale {
            return;
        }
        if self.mode == Mode::Running {
            self.counters.stale_events += 1;
            self.restart_pipeline = true;
            self.holds.release_all();
            self.counters.held_fingers = 0;
            self.mode = match self.settings.on_stale {
                StaleBehaviour::Hold => Mode::StaleHold,
                StaleBehaviour::Safe => Mode::StaleSafe,
            };
        }
        if self.mode == Mode::StaleSafe {
            let dt = now.saturating_sub(self.last_step_ns) as f64 * 1e-9;
            let max = self.settings.safe_speed * dt;
            for (c, &s) in self.command.iter_mut().zip(&self.safe) {
                *c += (s - *c).clamp(-max, max);
            }
            synhand_core::hand::clamp_to_limits(self.pipeline.command_layout(), &mut self.command);
        }
    }

    fn publish_command(&mut self, now: u64) -> Result<(), RuntimeError> {
        self.seq += 1;
        self.command_msg.header = self.command_header;
        self.command_msg.header.seq = self.seq;
        self.command_msg.header.stamp_ns = now;
        self.command_msg.input_seq = self.input_seq;
        self.command_msg.input_stamp_ns = self.input_stamp_ns;
        self.command_msg.mode = self.mode as u32;
        // The command fits: its length was checked against CAPACITY in configure.
        let _ = self.command_msg.values.set(&self.command);
        self.command_pub
            .send_copy(self.command_msg)
            .map_err(ipc("publishing a command"))?;
        Ok(())
    }

    fn publish_status(&mut self, now: u64) {
        let mut h = self.command_header;
        self.status_seq += 1;
        h.seq = self.status_seq;
        h.stamp_ns = now;
        let _ = self.status_pub.send_copy(Status {
            header: h,
            mode: self.mode as u32,
            heap_checked: crate::rt_alloc::installed() as u32,
            counters: self.counters,
            tracking_error: self.posture_msg.tracking_error,
        });
    }

    /// Shutdown: a last command in mode `stopped`, a last status; the ports and the iceoryx2
    /// node are dropped, which removes their shared memory.
    pub fn shutdown(mut self) -> Result<Counters, RuntimeError> {
        self.mode = Mode::Stopped;
        let now = wire::monotonic_ns();
        self.publish_command(now)?;
        self.publish_status(now);
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.supervisor.take() {
            let _ = h.join();
        }
        Ok(self.counters)
    }
}

impl Drop for RuntimeNode {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
    }
}

/// Sleeps until `fd` is readable (an event arrived) or `timeout_ns` passed. `ppoll` keeps the
/// timeout to the microsecond; the listener's own `timed_wait` is a socket receive timeout,
/// which the kernel rounds up to scheduler ticks (a blocking node stepped at ~130 Hz, not
/// 1 kHz, without inputs). Allocates nothing.
fn wait_readable(fd: i32, timeout_ns: u64) {
    let mut p = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: (timeout_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (timeout_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask.
    unsafe { libc::ppoll(&mut p, 1, &ts, std::ptr::null()) };
}

/// The values of a message as a `Vec` (for monitors and tests).
pub fn values(v: &Values) -> Vec<f64> {
    v.get().map(|s| s.to_vec()).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::Senders;

    #[test]
    fn senders_count_gaps_per_sender_exactly() {
        let mut s = Senders::default();
        // Four senders interleaved, each numbering from 1; sender 3 loses inputs 5 and 6.
        let mut missed = 0;
        let mut step = 1;
        for seq in 1..=10u64 {
            for id in 1..=4u128 {
                if id == 3 && (seq == 5 || seq == 6) {
                    continue;
                }
                missed += s.observe(id * 1000, seq, step);
                step += 1;
            }
        }
        assert_eq!(missed, 2);
        // A sender first heard at sequence 7 missed the 6 before; one whose numbering went
        // back (a restarted process that got the same id) counts nothing.
        assert_eq!(s.observe(99, 7, step), 6);
        assert_eq!(s.observe(99, 3, step + 1), 0);
        assert_eq!(s.observe(99, 4, step + 2), 0);
        // As many senders as slots, interleaved: none forgotten, nothing miscounted.
        let mut s = Senders::default();
        let mut missed = 0;
        for round in 1..=3u64 {
            for id in 1..=(Senders::SLOTS as u128) {
                missed += s.observe(id, round, round * 1000 + id as u64);
            }
        }
        assert_eq!(missed, 0);
        // One more: the least recently heard is the one forgotten.
        s.observe(1000, 1, 5000);
        assert!(s.slots.iter().all(|x| x.0 != 1));
    }
}
