//! The bus: every message type, service name and QoS setting that synhand's processes share
//! over iceoryx2 (feature `ipc`). `synhand run`, `synhand sim-hand`, `synhand send` and
//! `synhand bench-runtime` all open their services through [`open_service`], so they agree on
//! QoS and on the hand they talk about.
//!
//! ## Messages
//!
//! Every message is `#[repr(C)]`, of fixed size (at most [`CAPACITY`] values), and starts with a
//! [`Header`]: the hand's id hash, the hash of the value layout (the names, in order), a sequence
//! number and a `CLOCK_MONOTONIC` timestamp in nanoseconds (one clock for every process on the
//! machine, so latencies can be measured across processes).
//!
//! | service (`<prefix>/<hand_id>/…`) | type | from → to |
//! |---|---|---|
//! | `input` | [`Input`] | sender → node: synergy coordinates, grasp parameters, object features or EMG |
//! | `input-event` | event | sender → node: wakes a node in blocking mode |
//! | `command` | [`Command`] | node → hand: target actuator positions |
//! | `posture` | [`Posture`] | node → monitors: the source-hand posture |
//! | `state` | [`JointState`] | hand → anyone: actuator and joint positions |
//! | `status` | [`Status`] | node → monitors: mode and counters |
//! | `schema` | [`Schema`] | node → anyone: the names behind each layout hash |
//!
//! ## Agreeing on the hand
//!
//! Each service carries the attributes `synhand.hand` (the hand id), `synhand.layout` (the layout
//! hash, hex) and `synhand.len` (its number of values), plus `synhand.kind` for the input. A
//! process that opens a service with other attributes gets [`WireError::Mismatch`], which names
//! both sides; a message whose header carries another hand or layout is rejected and counted.

use crate::synergy::InputKind;
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{AttributeKey, AttributeSet, AttributeValue, AttributeVerifier};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::{event, publish_subscribe};
use std::fmt::Debug;

/// Most values one message holds (actuators, joints, inputs).
pub const CAPACITY: usize = 64;
/// Bytes of one name in a [`Schema`] (UTF-8, zero-padded; longer names are cut).
pub const NAME_LEN: usize = 48;

/// The start of every message.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct Header {
    /// [`hash_name`] of the hand id.
    pub hand: u64,
    /// [`layout_hash`] of the value names.
    pub layout: u64,
    /// Counts up from 1 per publisher.
    pub seq: u64,
    /// [`monotonic_ns`] when the message was written.
    pub stamp_ns: u64,
}

/// Up to [`CAPACITY`] values.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct Values {
    pub len: u32,
    pub reserved: u32,
    pub data: [f64; CAPACITY],
}

impl Default for Values {
    fn default() -> Self {
        Self {
            len: 0,
            reserved: 0,
            data: [0.0; CAPACITY],
        }
    }
}

impl Values {
    /// Copies `v` in; fails when it has more than [`CAPACITY`] values.
    pub fn set(&mut self, v: &[f64]) -> Result<(), WireError> {
        if v.len() > CAPACITY {
            return Err(WireError::Capacity { len: v.len() });
        }
        self.data[..v.len()].copy_from_slice(v);
        self.len = v.len() as u32;
        Ok(())
    }
    pub fn from_slice(v: &[f64]) -> Result<Self, WireError> {
        let mut s = Self::default();
        s.set(v)?;
        Ok(s)
    }
    /// The values, or `None` when `len` claims more than [`CAPACITY`] (a corrupt message).
    pub fn get(&self) -> Option<&[f64]> {
        self.data.get(..self.len as usize)
    }
}

/// An input to the node's synergy source.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("synhand.v1.Input")]
pub struct Input {
    pub header: Header,
    /// [`input_kind_code`] of what the values are.
    pub kind: u32,
    pub reserved: u32,
    pub values: Values,
}

/// What the node is doing; carried by [`Command`] and [`Status`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Mode {
    /// Active, no valid input yet: holding the initial posture.
    Waiting = 1,
    /// Following valid inputs.
    Running = 2,
    /// Input stale: holding the last valid command.
    StaleHold = 3,
    /// Input stale: moving to the safe posture.
    StaleSafe = 4,
    /// Shutting down; the last command of this node.
    Stopped = 5,
}

impl Mode {
    pub fn from_code(c: u32) -> Option<Self> {
        Some(match c {
            1 => Mode::Waiting,
            2 => Mode::Running,
            3 => Mode::StaleHold,
            4 => Mode::StaleSafe,
            5 => Mode::Stopped,
            _ => return None,
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            Mode::Waiting => "waiting",
            Mode::Running => "running",
            Mode::StaleHold => "stale-hold",
            Mode::StaleSafe => "stale-safe",
            Mode::Stopped => "stopped",
        }
    }
}

/// Target actuator positions (SI: rad or m), always finite and inside the limits.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("synhand.v1.Command")]
pub struct Command {
    pub header: Header,
    /// Sequence number of the input this command answers (0: none yet).
    pub input_seq: u64,
    /// That input's timestamp: end-to-end latency is `now - input_stamp_ns`.
    pub input_stamp_ns: u64,
    /// [`Mode`] as a code.
    pub mode: u32,
    pub reserved: u32,
    pub values: Values,
}

/// The source-hand posture of the node's last step (monitoring).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("synhand.v1.Posture")]
pub struct Posture {
    pub header: Header,
    pub input_seq: u64,
    pub values: Values,
    /// For a source that tracks its input (the EMG controller), the last step's tracking error
    /// (max abs over the synergy coordinates); NaN for the others.
    pub tracking_error: f64,
}

/// What a hand (or the simulated one) measures.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("synhand.v1.JointState")]
pub struct JointState {
    /// `layout` is the hash of the actuator names.
    pub header: Header,
    /// Sequence number of the last command applied (0: none).
    pub command_seq: u64,
    /// 1 when no command arrived within the hand's timeout.
    pub command_stale: u32,
    pub reserved: u32,
    /// Actuator positions.
    pub position: Values,
    /// Actuator velocities.
    pub velocity: Values,
    /// Joint positions (couplings applied), in the hand's joint order.
    pub joints: Values,
    /// Actuator efforts (N·m for angular actuators, N for prismatic ones); empty where the hand
    /// does not measure them.
    pub effort: Values,
    /// Bit `i` set: the finger of reference point `i` is in contact (the hand's own sensing: a
    /// touch sensor, or the simulated hand's object).
    pub contact: u64,
}

/// The node's counters since it started.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct Counters {
    pub steps: u64,
    pub inputs_accepted: u64,
    /// Inputs the node never read: gaps in each sender's own sequence numbers (overwritten in
    /// the buffer; the node always uses the newest), and a sender's inputs before the first
    /// the node received. Counted per sender, so that for each sender accepted + rejected +
    /// missed is its last sequence number, however many send at once.
    pub inputs_missed: u64,
    pub rejected_not_finite: u64,
    pub rejected_length: u64,
    pub rejected_range: u64,
    /// Inputs for another hand, layout or input kind.
    pub rejected_foreign: u64,
    /// Steps whose source or mapping failed (the last command was held).
    pub step_errors: u64,
    /// Times the input went stale.
    pub stale_events: u64,
    /// Dead peer nodes found and cleaned up.
    pub dead_peers: u64,
    /// Longest step (receive, compute, publish), ns.
    pub max_step_ns: u64,
    pub last_input_seq: u64,
    /// Heap allocations made inside the control loop (0 is the contract; counted only when the
    /// process runs synhand's real-time allocator, see `Status::heap_checked`).
    pub heap_allocations: u64,
    /// Times a finger was held from the hand's state (`[runtime.feedback]`).
    pub holds: u64,
    /// Bit `i` set: the finger of the target's reference point `i` is held now.
    pub held_fingers: u64,
}

/// The node's mode and counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("synhand.v1.Status")]
pub struct Status {
    pub header: Header,
    pub mode: u32,
    /// 1 when `counters.heap_allocations` is measured (the node runs the real-time allocator).
    pub heap_checked: u32,
    pub counters: Counters,
    /// The last step's tracking error, for a source that tracks its input (as in
    /// [`Posture::tracking_error`]); NaN for the others.
    pub tracking_error: f64,
}

/// A fixed-size name.
pub type Name = [u8; NAME_LEN];

/// The names behind the layout hashes, published once with history 1.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
#[type_name("synhand.v1.Schema")]
pub struct Schema {
    /// `layout` is the command layout's hash.
    pub header: Header,
    pub hand_id: Name,
    pub target_hand: Name,
    pub input_kind: u32,
    pub n_inputs: u32,
    pub n_actuators: u32,
    pub reserved: u32,
    pub input_layout: u64,
    pub inputs: [Name; CAPACITY],
    pub actuators: [Name; CAPACITY],
    /// Actuator limits `[lo, hi]`.
    pub limits: [[f64; 2]; CAPACITY],
}

/// Copies a string into a [`Name`] (cut at [`NAME_LEN`] bytes, on a character boundary).
pub fn name(s: &str) -> Name {
    let mut n = [0u8; NAME_LEN];
    let mut end = s.len().min(NAME_LEN);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    n[..end].copy_from_slice(&s.as_bytes()[..end]);
    n
}

/// The string in a [`Name`].
pub fn name_str(n: &Name) -> &str {
    let end = n.iter().position(|&b| b == 0).unwrap_or(NAME_LEN);
    std::str::from_utf8(&n[..end]).unwrap_or("")
}

/// FNV-1a, 64 bit.
pub fn hash_name(s: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in s.as_bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// FNV-1a over the names, each ended by a zero byte, then the count: equal for two processes
/// exactly when they use the same names in the same order.
pub fn layout_hash<S: AsRef<str>>(names: &[S]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |b: u8| {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    for n in names {
        for &b in n.as_ref().as_bytes() {
            eat(b);
        }
        eat(0);
    }
    for b in (names.len() as u64).to_le_bytes() {
        eat(b);
    }
    h
}

/// The wire code of an input kind.
pub fn input_kind_code(k: InputKind) -> u32 {
    match k {
        InputKind::SynergyCoordinates => 1,
        InputKind::GraspParameters => 2,
        InputKind::ObjectFeatures => 3,
        InputKind::EmgSample => 4,
        InputKind::Keypoints => 5,
        InputKind::GloveSample => 6,
    }
}

/// Every input kind, for the lookups by code and by name.
const INPUT_KINDS: [InputKind; 6] = [
    InputKind::SynergyCoordinates,
    InputKind::GraspParameters,
    InputKind::ObjectFeatures,
    InputKind::EmgSample,
    InputKind::Keypoints,
    InputKind::GloveSample,
];

/// The input kind of a wire code.
pub fn input_kind_from_code(code: u32) -> Option<InputKind> {
    INPUT_KINDS
        .into_iter()
        .find(|k| input_kind_code(*k) == code)
}

/// Every input kind's name, comma-separated (for messages).
pub fn input_kind_names() -> String {
    INPUT_KINDS.map(input_kind_name).join(", ")
}

/// The name of an input kind, as in the `synhand.kind` attribute.
pub fn input_kind_name(k: InputKind) -> &'static str {
    match k {
        InputKind::SynergyCoordinates => "synergy-coordinates",
        InputKind::GraspParameters => "grasp-parameters",
        InputKind::ObjectFeatures => "object-features",
        InputKind::EmgSample => "emg-sample",
        InputKind::Keypoints => "keypoints",
        InputKind::GloveSample => "glove-sample",
    }
}

/// `CLOCK_MONOTONIC` in nanoseconds: the one clock every process on the machine shares.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The service names of one hand.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Services {
    pub input: String,
    pub input_event: String,
    pub command: String,
    pub posture: String,
    pub state: String,
    pub status: String,
    pub schema: String,
}

impl Services {
    /// `<prefix>/<hand_id>/<name>` for each, unless `[runtime.services]` overrides it
    /// ([`service_names`](crate::runtime::service_names), the one place these names are made).
    pub fn new(settings: &crate::runtime::RuntimeSettings, hand_id: &str) -> Self {
        let [input, input_event, command, posture, state, status, schema] =
            crate::runtime::service_names(settings, hand_id).map(|(_, name)| name);
        Self {
            input,
            input_event,
            command,
            posture,
            state,
            status,
            schema,
        }
    }
}

/// Quality of service of one publish-subscribe service. Every process opens a service with the
/// same constant, so the requirements of the opener always match those of the creator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Samples a subscriber buffers; the oldest is overwritten when full (safe overflow).
    pub buffer: usize,
    /// Samples a late subscriber receives on connecting.
    pub history: usize,
    pub max_publishers: usize,
    pub max_subscribers: usize,
    pub max_nodes: usize,
}

/// Inputs: the node drains its buffer each step and keeps the newest valid one. A subscriber
/// may buffer up to 256 (a recorder on a loaded machine: a quarter of a second at 1 kHz).
pub const INPUT_QOS: Qos = Qos {
    buffer: 256,
    history: 0,
    max_publishers: 4,
    max_subscribers: 4,
    max_nodes: 16,
};
/// Commands: a hand that connects late gets the last command. A hand needs only the newest
/// (it subscribes with a buffer of [`HAND_COMMAND_BUFFER`]); a recorder may buffer up to 256.
pub const COMMAND_QOS: Qos = Qos {
    buffer: 256,
    history: 1,
    max_publishers: 2,
    max_subscribers: 8,
    max_nodes: 16,
};
/// The command buffer of a hand's subscriber: it applies the newest command each tick.
pub const HAND_COMMAND_BUFFER: usize = 4;

/// Monitoring streams (posture, state, status). A subscriber may buffer up to 256 samples
/// (256 ms at 1 kHz): a recorder that is late by that much loses nothing.
pub const MONITOR_QOS: Qos = Qos {
    buffer: 256,
    history: 1,
    max_publishers: 2,
    max_subscribers: 8,
    max_nodes: 16,
};
/// The schema: the last sample is kept for late subscribers. The node publishes it again at the
/// status rate, and a subscriber may buffer up to 16 (1.6 s at the default 10 Hz), so that a
/// recorder that falls behind on a loaded machine misses no copy (a buffer of one lost copies
/// whenever a recorder's round took longer than one status period; 16 subscribers x 16 samples
/// of ~7 KiB is ~1.8 MiB of shared memory per publisher).
pub const SCHEMA_QOS: Qos = Qos {
    buffer: 16,
    history: 1,
    max_publishers: 2,
    max_subscribers: 16,
    max_nodes: 24,
};

/// What a service's attributes must say.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    pub hand_id: String,
    pub hash: u64,
    pub len: usize,
    /// The input kind's name, for the input service only.
    pub kind: Option<&'static str>,
}

impl Layout {
    pub fn new<S: AsRef<str>>(hand_id: &str, names: &[S]) -> Self {
        Self {
            hand_id: hand_id.to_string(),
            hash: layout_hash(names),
            len: names.len(),
            kind: None,
        }
    }
    pub fn with_kind(mut self, kind: InputKind) -> Self {
        self.kind = Some(input_kind_name(kind));
        self
    }
    /// The header fields `hand` and `layout` for this layout.
    pub fn header(&self) -> Header {
        Header {
            hand: hash_name(&self.hand_id),
            layout: self.hash,
            seq: 0,
            stamp_ns: 0,
        }
    }
    fn pairs(&self) -> Vec<(&'static str, String)> {
        let mut v = vec![
            ("synhand.hand", self.hand_id.clone()),
            ("synhand.layout", format!("{:016x}", self.hash)),
            ("synhand.len", self.len.to_string()),
        ];
        if let Some(k) = self.kind {
            v.push(("synhand.kind", k.to_string()));
        }
        v
    }
    fn verifier(&self, service: &str) -> Result<AttributeVerifier, WireError> {
        let mut v = AttributeVerifier::new();
        for (k, val) in self.pairs() {
            let bad = |what: &str| WireError::Service {
                service: service.to_string(),
                message: format!("the attribute {k}={val:?} is not a valid {what}"),
            };
            let key = AttributeKey::try_from(k).map_err(|_| bad("key"))?;
            let value = AttributeValue::try_from(val.as_str()).map_err(|_| bad("value"))?;
            v = v.require(&key, &value).map_err(|_| bad("attribute"))?;
        }
        Ok(v)
    }
    /// The attributes a service carries, as `key=value` pairs.
    pub fn describe(set: &AttributeSet) -> String {
        let mut parts = Vec::new();
        for a in set.iter() {
            parts.push(format!("{}={}", a.key(), a.value()));
        }
        if parts.is_empty() {
            "no synhand attributes".into()
        } else {
            parts.join(", ")
        }
    }
}

/// Errors of the bus.
#[derive(Debug, thiserror::Error)]
pub enum WireError {
    #[error("{len} values do not fit a message (at most {CAPACITY})")]
    Capacity { len: usize },
    #[error("service '{service}': {message}")]
    Service { service: String, message: String },
    #[error("service '{service}' belongs to another hand or layout: it carries {found}; this process expects {expected}")]
    Mismatch {
        service: String,
        found: String,
        expected: String,
    },
}

/// What an iceoryx2 error means for a synhand user, and what to do: the user never sees
/// iceoryx2's bare variant names (`ExceedsMaxSupportedPublishers`, `IncompatibleTypes`, ...),
/// only this. A variant not listed here is named as iceoryx2 names it.
pub fn explain(e: &impl Debug) -> String {
    let raw = format!("{e:?}");
    let name = raw
        .rsplit(['(', ':', ' '])
        .find(|s| !s.is_empty())
        .unwrap_or(&raw)
        .trim_end_matches(')')
        .to_string();
    let what = match name.as_str() {
        "ExceedsMaxSupportedPublishers" => format!(
            "it already has as many publishers as it allows ({} senders at once for a hand's input, \
             {} publishers of its commands): stop a `synhand send` or `play --online` of this hand, or \
             send to another hand",
            INPUT_QOS.max_publishers, COMMAND_QOS.max_publishers
        ),
        "ExceedsMaxSupportedSubscribers" => format!(
            "it already has as many subscribers as it allows (at most {} monitors, recorders \
             and `synhand status` at once): stop one of them",
            MONITOR_QOS.max_subscribers
        ),
        "ExceedsMaxSupportedNotifiers" | "ExceedsMaxSupportedListeners" => {
            "too many processes wait on or notify this hand's input event: stop a sender or a \
             second node"
                .into()
        }
        "ExceedsMaxNumberOfNodes" => {
            "too many processes have it open: stop some of the monitors and senders of this hand"
                .into()
        }
        "IncompatibleTypes"
        | "DoesNotSupportRequestedMinBufferSize"
        | "DoesNotSupportRequestedMinHistorySize"
        | "DoesNotSupportRequestedAmountOfPublishers"
        | "DoesNotSupportRequestedAmountOfSubscribers"
        | "DoesNotSupportRequestedAmountOfNodes"
        | "IncompatibleOverflowBehavior" => {
            "a process of another synhand version (or another program) created it with other \
             message types or settings: stop that process, or use another [runtime] prefix"
                .into()
        }
        "IncompatibleMessagingPattern" => {
            "this name is taken by a service of another kind (an event, not messages): two \
             services of [runtime.services] share a name, or another program uses it"
                .into()
        }
        "InsufficientPermissions" => {
            "permission denied: another user created it; run as that user, or use another \
             [runtime] prefix"
                .into()
        }
        "IsMarkedForDestruction" | "IsBeingCreatedByAnotherInstance" => {
            "another process is creating or removing it right now: try again in a moment".into()
        }
        "HangsInCreation" | "ServiceInCorruptedState" => {
            "a process died while creating it and left it unusable: remove the stale files \
             (`iox2 service list` shows it; or delete /tmp/iceoryx2 and /dev/shm/iox2_* when no \
             iceoryx2 process runs), or use another [runtime] prefix"
                .into()
        }
        "InvalidContent" | "ExceedsMaximumLength" | "InvalidName" => {
            "not a valid name: 1 to 255 characters, not empty, not starting with `iox2://`".into()
        }
        "Interrupt" => "interrupted by a signal".into(),
        _ => return format!("iceoryx2 failed ({raw})"),
    };
    what
}

fn service_error(service: &str, message: String) -> WireError {
    WireError::Service {
        service: service.to_string(),
        message,
    }
}

fn service_name(service: &str) -> Result<ServiceName, WireError> {
    ServiceName::new(service).map_err(|e| {
        service_error(
            service,
            format!("not a valid service name: {}", explain(&e)),
        )
    })
}

/// A publish-subscribe builder with `qos` (safe overflow: the oldest sample is overwritten).
fn pubsub<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    sn: &ServiceName,
    qos: Qos,
) -> iceoryx2::service::builder::publish_subscribe::Builder<T, (), ipc::Service> {
    node.service_builder(sn)
        .publish_subscribe::<T>()
        .enable_safe_overflow(true)
        .history_size(qos.history)
        .subscriber_max_buffer_size(qos.buffer)
        .max_publishers(qos.max_publishers)
        .max_subscribers(qos.max_subscribers)
        .max_nodes(qos.max_nodes)
}

/// Opens (or creates) a publish-subscribe service with the given QoS, checking its attributes.
pub fn open_service<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    service: &str,
    layout: &Layout,
    qos: Qos,
) -> Result<publish_subscribe::PortFactory<ipc::Service, T, ()>, WireError> {
    let err = |message: String| service_error(service, message);
    let sn = service_name(service)?;
    let builder = || pubsub::<T>(node, &sn, qos);
    match builder().open_or_create_with_attributes(&layout.verifier(service)?) {
        Ok(f) => Ok(f),
        Err(PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::IncompatibleAttributes,
        )) => {
            let found = match builder().open() {
                Ok(f) => Layout::describe(f.attributes()),
                Err(e) => format!("attributes that cannot be read ({})", explain(&e)),
            };
            let expected = layout
                .pairs()
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(", ");
            Err(WireError::Mismatch {
                service: service.to_string(),
                found,
                expected,
            })
        }
        Err(e) => Err(err(format!("cannot open or create it: {}", explain(&e)))),
    }
}

/// Opens a publish-subscribe service that must already exist, and reads the [`Layout`] its
/// attributes declare: for a process that learns the layout from the bus (the sender).
/// `Ok(None)` when the service does not exist (yet).
pub fn open_existing<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    service: &str,
    qos: Qos,
) -> Result<Option<(publish_subscribe::PortFactory<ipc::Service, T, ()>, Layout)>, WireError> {
    let err = |message: String| service_error(service, message);
    let sn = service_name(service)?;
    let f = match pubsub::<T>(node, &sn, qos).open() {
        Ok(f) => f,
        Err(PublishSubscribeOpenError::DoesNotExist) => return Ok(None),
        Err(e) => return Err(err(format!("cannot open it: {}", explain(&e)))),
    };
    let attrs = f.attributes();
    let get = |k: &str| -> Option<String> {
        let key = AttributeKey::try_from(k).ok()?;
        attrs.key_value(&key, 0).map(|v| v.to_string())
    };
    let missing = |k: &str| err(format!("it has no attribute {k} (not a synhand service?)"));
    let hand_id = get("synhand.hand").ok_or_else(|| missing("synhand.hand"))?;
    let hash = get("synhand.layout")
        .and_then(|h| u64::from_str_radix(&h, 16).ok())
        .ok_or_else(|| missing("synhand.layout"))?;
    let len = get("synhand.len")
        .and_then(|n| n.parse().ok())
        .ok_or_else(|| missing("synhand.len"))?;
    let kind = get("synhand.kind")
        .and_then(|k| input_kind_from_name(&k))
        .map(input_kind_name);
    Ok(Some((
        f,
        Layout {
            hand_id,
            hash,
            len,
            kind,
        },
    )))
}

/// The layout of a hand's status service.
pub fn status_layout(hand_id: &str) -> Layout {
    Layout::new(hand_id, &["status"])
}

/// The layout of a hand's schema service.
pub fn schema_layout(hand_id: &str) -> Layout {
    Layout::new(hand_id, &["schema"])
}

/// The input kind of a `synhand.kind` name.
pub fn input_kind_from_name(name: &str) -> Option<InputKind> {
    INPUT_KINDS
        .into_iter()
        .find(|k| input_kind_name(*k) == name)
}

/// Opens (or creates) an event service (the input's wake-up).
pub fn open_event(
    node: &Node<ipc::Service>,
    service: &str,
) -> Result<event::PortFactory<ipc::Service>, WireError> {
    let err = |message: String| service_error(service, message);
    let sn = service_name(service)?;
    node.service_builder(&sn)
        .event()
        .max_notifiers(8)
        .max_listeners(4)
        .max_nodes(16)
        .open_or_create()
        .map_err(|e| err(format!("cannot open or create it: {}", explain(&e))))
}

#[cfg(test)]
mod tests {

    #[test]
    fn iceoryx2_errors_are_explained_not_named() {
        use iceoryx2::port::publisher::PublisherCreateError;
        use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
        let e = explain(&PublisherCreateError::ExceedsMaxSupportedPublishers);
        assert!(e.starts_with("it already has as many publishers"), "{e}");
        assert!(e.contains("synhand send"), "{e}");
        let e = explain(&PublishSubscribeOpenError::IncompatibleTypes);
        assert!(e.contains("another synhand version"), "{e}");
        let e = service_name("").unwrap_err().to_string();
        assert!(
            e.contains("not a valid service name: not a valid name"),
            "{e}"
        );
    }

    use super::*;

    #[test]
    fn layout_hash_tells_order_and_count() {
        let a = layout_hash(&["a", "b"]);
        assert_eq!(a, layout_hash(&["a".to_string(), "b".to_string()]));
        assert_ne!(a, layout_hash(&["b", "a"]));
        assert_ne!(layout_hash(&["ab"]), layout_hash(&["a", "b"]));
        assert_ne!(layout_hash::<&str>(&[]), layout_hash(&[""]));
    }

    #[test]
    fn values_keep_capacity() {
        let mut v = Values::default();
        v.set(&[1.0, 2.0]).unwrap();
        assert_eq!(v.get(), Some(&[1.0, 2.0][..]));
        assert!(matches!(
            v.set(&[0.0; CAPACITY + 1]),
            Err(WireError::Capacity { len: 65 })
        ));
        v.len = CAPACITY as u32 + 1;
        assert_eq!(v.get(), None);
    }

    #[test]
    fn names_are_cut_on_char_boundaries() {
        let long = "é".repeat(40);
        let n = name(&long);
        assert_eq!(name_str(&n).chars().count(), NAME_LEN / 2);
        assert_eq!(name_str(&name("joint_1")), "joint_1");
    }

    #[test]
    fn message_sizes_are_fixed() {
        assert_eq!(std::mem::size_of::<Header>(), 32);
        assert_eq!(std::mem::size_of::<Values>(), 8 + 8 * CAPACITY);
        assert_eq!(std::mem::size_of::<Input>(), 32 + 8 + 8 + 8 * CAPACITY);
    }
}
