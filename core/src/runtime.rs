//! The `[runtime]` and `[sim]` sections of a config: how `synhand run` and `synhand sim-hand`
//! behave on the bus. The messages themselves are in the `wire` module (compiled with the `ipc` feature).
//!
//! ```toml
//! [runtime]
//! hand_id = "allegro-left"     # default: the target hand's plugin name
//! prefix = "synhand"           # services are <prefix>/<hand_id>/<service>
//! wait = "busy-poll"           # or "blocking" (sleeps on the input's event)
//! spin_before_s = 0.0          # blocking: wake this long before the next input is due and spin (0, or 1e-7 to 1 s)
//! input_timeout_s = 0.1        # no valid input for this long: the input is stale (1e-4 to 1e6 s)
//! on_stale = "hold"            # or "safe": move to safe_posture at safe_speed
//! safe_posture = "zero"        # "zero", "midpoint" or a list in actuator order (radians)
//! safe_speed = 0.5             # rad/s (m/s for prismatic actuators), 1e-6 to 1e4
//! status_rate_hz = 10.0        # how often the node publishes its counters (1e-3 to 1e4 Hz)
//!
//! [runtime.services]           # optional: override any service name (each distinct)
//! input = "lab/left/synergies"
//!
//! [runtime.realtime]           # optional (Linux): real-time tuning of the node, all off by default
//! priority = 80                # SCHED_FIFO priority (1-99) of the control-loop thread
//! cpu = 1                      # pin the control-loop thread to this CPU
//! lock_memory = true           # mlockall once configured: no page faults in the loop
//! cpu_dma_latency_us = 0       # PM QoS request held while the node runs (0: idle CPUs poll)
//! required = false             # true: refuse to run without all of the above; false: warn
//!
//! [sim]                        # the simulated hand (synhand sim-hand)
//! time_constant_s = 0.02       # first-order servo: q' = (q_cmd - q) / tau (1e-6 to 1e3 s)
//! max_velocity = 4.0           # rad/s (m/s), per actuator (1e-6 to 1e4)
//! rate_hz = 1000.0             # 1e-3 to 1e6 Hz
//! command_timeout_s = 0.1      # no command for this long: hold and report it (1e-4 to 1e6 s)
//! ```

use crate::config::InitialPosture;
use serde::{Deserialize, Serialize};

/// How the node waits for its next input.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "kebab-case")]
pub enum WaitMode {
    /// Spin on the subscriber: about 1 µs from publish to receipt, one core kept busy.
    #[default]
    BusyPoll,
    /// Sleep on the input service's event until a sender notifies or the period ends: frees the
    /// core, costs a thread wake-up (tens of µs on a VM).
    Blocking,
}

/// What the node does when its input goes stale.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "kebab-case")]
pub enum StaleBehaviour {
    /// Keep sending the last valid command.
    #[default]
    Hold,
    /// Move each actuator towards the safe posture at no more than `safe_speed`.
    Safe,
}

/// Service-name overrides; an absent one is `<prefix>/<hand_id>/<name>`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ServiceOverrides {
    pub input: Option<String>,
    pub input_event: Option<String>,
    pub command: Option<String>,
    pub posture: Option<String>,
    pub state: Option<String>,
    pub status: Option<String>,
    pub schema: Option<String>,
}

/// The `[runtime]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RuntimeSettings {
    /// The hand's id on the bus (also hashed into every message). Default: the target hand's
    /// plugin name.
    #[serde(default)]
    pub hand_id: Option<String>,
    /// First part of every service name.
    #[serde(default = "default_prefix")]
    pub prefix: String,
    #[serde(default)]
    pub wait: WaitMode,
    /// Blocking mode only: wake this many seconds before the next input is due (one period
    /// after the last) and spin until it arrives, for at most twice as long. 0 (the default):
    /// sleep until the input's event.
    #[serde(default)]
    pub spin_before_s: f64,
    /// Seconds without a valid input after which the input is stale.
    #[serde(default = "default_timeout")]
    pub input_timeout_s: f64,
    #[serde(default)]
    pub on_stale: StaleBehaviour,
    /// Where `on_stale = "safe"` moves the hand (target actuator order, radians).
    #[serde(default)]
    pub safe_posture: InitialPosture,
    /// Largest speed of the move to the safe posture, rad/s (m/s for prismatic actuators).
    #[serde(default = "default_safe_speed")]
    pub safe_speed: f64,
    /// Rate of the status message (counters), Hz.
    #[serde(default = "default_status_rate")]
    pub status_rate_hz: f64,
    #[serde(default)]
    pub services: ServiceOverrides,
    #[serde(default)]
    pub realtime: RealtimeSettings,
    /// What the node does with the hand's state (`[runtime.feedback]`).
    #[serde(default)]
    pub feedback: FeedbackSettings,
}

/// The `[runtime.realtime]` table: how the node asks Linux for predictable timing, as a
/// real-time controller (ros2_control's `lock_memory`, `thread_priority`, `cpu_affinity`;
/// cyclictest's `/dev/cpu_dma_latency`) does. Every field is off by default: each needs
/// privileges (root, or `CAP_SYS_NICE` and `CAP_IPC_LOCK`) and each costs something.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RealtimeSettings {
    /// `SCHED_FIFO` priority (1–99) of the control-loop thread. The supervisor thread keeps the
    /// default scheduler. With `wait = "busy-poll"` the loop then owns its core: give it one
    /// (`cpu`) that nothing else needs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub priority: Option<u8>,
    /// Pin the control-loop thread to this CPU (0-based, as `taskset` counts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu: Option<usize>,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` once the node is configured: every page it has or
    /// will map stays in memory, so the loop never waits on a page fault.
    #[serde(default)]
    pub lock_memory: bool,
    /// Hold a PM QoS request of this many microseconds on `/dev/cpu_dma_latency` while the node
    /// runs: idle CPUs only enter states they leave within it. 0 keeps them polling instead of
    /// halting, which is what makes an event wake-up fast on a VM (the vCPU never leaves the
    /// guest) at the price of idle CPUs that spin. The request applies to the whole machine and
    /// ends when the node exits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_dma_latency_us: Option<u32>,
    /// `true`: refuse to run when any of the above cannot be had. `false` (default): say so on
    /// stderr and run without it.
    #[serde(default)]
    pub required: bool,
}

impl RealtimeSettings {
    /// Whether any setting asks for something.
    pub fn any(&self) -> bool {
        self.priority.is_some()
            || self.cpu.is_some()
            || self.lock_memory
            || self.cpu_dma_latency_us.is_some()
    }

    pub(crate) fn check(&self) -> Result<(), (&'static str, String)> {
        if let Some(p) = self.priority {
            if !(1..=99).contains(&p) {
                return Err((
                    "priority",
                    format!("expected a SCHED_FIFO priority from 1 to 99, found {p}"),
                ));
            }
        }
        if let Some(c) = self.cpu {
            // CPU_SETSIZE: the largest CPU number a cpu_set_t holds.
            if c >= 1024 {
                return Err((
                    "cpu",
                    format!("expected a CPU number below 1024, found {c}"),
                ));
            }
        }
        if let Some(us) = self.cpu_dma_latency_us {
            if us > i32::MAX as u32 {
                return Err((
                    "cpu_dma_latency_us",
                    format!("expected at most {} microseconds, found {us}", i32::MAX),
                ));
            }
        }
        Ok(())
    }
}

/// `[runtime.feedback]`: the node reads the hand's state and holds a finger (its own actuators
/// at the positions the state reports) when the hand says it touches, or when its tracking error
/// or effort crosses a threshold, as the offline close-until-contact step does; a held finger is
/// released by the first command that opens it (whose move from the held posture, projected on
/// the direction the finger was pushing, goes back by more than `release`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FeedbackSettings {
    /// Hold on the hand's contact flags (`JointState::contact`).
    #[serde(default = "default_true")]
    pub contact: bool,
    /// Hold when any of a finger's actuators lags its command by more than this, rad (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking_error: Option<f64>,
    /// Hold when any of a finger's actuators exerts more than this, N·m (N).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effort: Option<f64>,
    /// How far a command must open a held finger to release it, rad (m).
    #[serde(default = "default_release")]
    pub release: f64,
}

fn default_true() -> bool {
    true
}
fn default_release() -> f64 {
    0.01
}

impl Default for FeedbackSettings {
    fn default() -> Self {
        Self {
            contact: true,
            tracking_error: None,
            effort: None,
            release: default_release(),
        }
    }
}

/// The `[sim]` section: the simulated hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SimSettings {
    /// Time constant of the first-order servo, seconds.
    #[serde(default = "default_tau")]
    pub time_constant_s: f64,
    /// Speed limit of every actuator, rad/s (m/s for prismatic actuators).
    #[serde(default = "default_max_velocity")]
    pub max_velocity: f64,
    /// Servo and joint-state rate, Hz.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// Seconds without a command after which the hand holds and says so.
    #[serde(default = "default_timeout")]
    pub command_timeout_s: f64,
    /// Posture the simulated hand starts in.
    #[serde(default)]
    pub initial: InitialPosture,
    /// The effort it reports: `effort_gain · (q_cmd − q)`, a position servo's, N·m/rad.
    #[serde(default = "default_effort_gain")]
    pub effort_gain: f64,
}

fn default_effort_gain() -> f64 {
    1.0
}

fn default_prefix() -> String {
    "synhand".into()
}
fn default_timeout() -> f64 {
    0.1
}
fn default_safe_speed() -> f64 {
    0.5
}
fn default_status_rate() -> f64 {
    10.0
}
fn default_tau() -> f64 {
    0.02
}
fn default_max_velocity() -> f64 {
    4.0
}
fn default_rate() -> f64 {
    1000.0
}

impl Default for RuntimeSettings {
    fn default() -> Self {
        Self {
            hand_id: None,
            prefix: default_prefix(),
            wait: WaitMode::default(),
            spin_before_s: 0.0,
            input_timeout_s: default_timeout(),
            on_stale: StaleBehaviour::default(),
            safe_posture: InitialPosture::default(),
            safe_speed: default_safe_speed(),
            status_rate_hz: default_status_rate(),
            services: ServiceOverrides::default(),
            realtime: RealtimeSettings::default(),
            feedback: FeedbackSettings::default(),
        }
    }
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            time_constant_s: default_tau(),
            max_velocity: default_max_velocity(),
            rate_hz: default_rate(),
            command_timeout_s: default_timeout(),
            initial: InitialPosture::default(),
            effort_gain: default_effort_gain(),
        }
    }
}

impl RuntimeSettings {
    /// The first field that is out of its range, with what was expected. The ranges are the
    /// ones listed in the module docs' table; they hold for values from a config file and from
    /// the command line alike ([`Config::check_settings`](crate::Config::check_settings)).
    pub(crate) fn check(&self) -> Result<(), (&'static str, String)> {
        in_range("input_timeout_s", self.input_timeout_s, 1e-4, 1e6, "s")?;
        if self.spin_before_s != 0.0 {
            in_range("spin_before_s", self.spin_before_s, 1e-7, 1.0, "s")?;
        }
        in_range("safe_speed", self.safe_speed, 1e-6, 1e4, "rad/s")?;
        in_range("status_rate_hz", self.status_rate_hz, 1e-3, 1e4, "Hz")?;
        if let Some(id) = &self.hand_id {
            check_name_part("hand_id", id)?;
        }
        check_name_part("prefix", &self.prefix)?;
        if let InitialPosture::Values(v) = &self.safe_posture {
            if v.iter().any(|x| !x.is_finite()) {
                return Err((
                    "safe_posture",
                    format!("expected finite values (radians), found {v:?}"),
                ));
            }
        }
        self.services.check()?;
        in_range("feedback.release", self.feedback.release, 0.0, 10.0, "rad")?;
        if let Some(t) = self.feedback.tracking_error {
            in_range("feedback.tracking_error", t, 1e-6, 10.0, "rad")?;
        }
        if let Some(e) = self.feedback.effort {
            in_range("feedback.effort", e, 1e-9, 1e6, "N·m")?;
        }
        Ok(())
    }
}

impl ServiceOverrides {
    fn check(&self) -> Result<(), (&'static str, String)> {
        for (field, v) in [
            ("services.input", &self.input),
            ("services.input_event", &self.input_event),
            ("services.command", &self.command),
            ("services.posture", &self.posture),
            ("services.state", &self.state),
            ("services.status", &self.status),
            ("services.schema", &self.schema),
        ] {
            if let Some(name) = v {
                if name.is_empty()
                    || name.len() > 255
                    || name.starts_with("iox2://")
                    || !name.bytes().all(|b| b.is_ascii_graphic())
                {
                    return Err((
                        field,
                        format!(
                            "expected a service name of 1 to 255 printable ASCII characters \
                             without spaces, not starting with `iox2://`; found {name:?}"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The service names a hand's settings give, in the order input, input event, command,
/// posture, state, status, schema: each `<prefix>/<hand_id>/<name>` unless overridden.
pub fn service_names(settings: &RuntimeSettings, hand_id: &str) -> [(&'static str, String); 7] {
    let o = &settings.services;
    let n = |over: &Option<String>, name: &str| {
        over.clone()
            .unwrap_or_else(|| format!("{}/{}/{}", settings.prefix, hand_id, name))
    };
    [
        ("input", n(&o.input, "input")),
        ("input_event", n(&o.input_event, "input-event")),
        ("command", n(&o.command, "command")),
        ("posture", n(&o.posture, "posture")),
        ("state", n(&o.state, "state")),
        ("status", n(&o.status, "status")),
        ("schema", n(&o.schema, "schema")),
    ]
}

/// Two services of one hand with one name would mix their messages: refused, naming both.
pub fn check_distinct_services(
    settings: &RuntimeSettings,
    hand_id: &str,
) -> Result<(), (String, String)> {
    let names = service_names(settings, hand_id);
    for i in 0..names.len() {
        for j in 0..i {
            if names[i].1 == names[j].1 {
                return Err((
                    format!("services.{}", names[i].0),
                    format!(
                        "names the service {:?}, which is also the hand's {} service: every \
                         service needs a name of its own",
                        names[i].1, names[j].0
                    ),
                ));
            }
        }
    }
    Ok(())
}

impl SimSettings {
    pub(crate) fn check(&self) -> Result<(), (&'static str, String)> {
        in_range("time_constant_s", self.time_constant_s, 1e-6, 1e3, "s")?;
        in_range("max_velocity", self.max_velocity, 1e-6, 1e4, "rad/s")?;
        in_range("rate_hz", self.rate_hz, 1e-3, 1e6, "Hz")?;
        in_range("command_timeout_s", self.command_timeout_s, 1e-4, 1e6, "s")?;
        in_range("effort_gain", self.effort_gain, 0.0, 1e6, "N·m/rad")?;
        if let InitialPosture::Values(v) = &self.initial {
            if v.iter().any(|x| !x.is_finite()) {
                return Err((
                    "initial",
                    format!("expected finite values (radians), found {v:?}"),
                ));
            }
        }
        Ok(())
    }
}

/// What is wrong with `v` when it is not finite and within `[lo, hi]` (in `unit`): the one
/// range message, for config fields and command-line values alike.
pub fn range_error(v: f64, lo: f64, hi: f64, unit: &str) -> Option<String> {
    if v.is_finite() && v >= lo && v <= hi {
        None
    } else {
        Some(format!(
            "expected a number from {} to {} {unit}, found {}",
            number(lo),
            number(hi),
            number(v)
        ))
    }
}

/// `v` must be finite and within `[lo, hi]` (in `unit`).
pub(crate) fn in_range(
    field: &'static str,
    v: f64,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<(), (&'static str, String)> {
    match range_error(v, lo, hi, unit) {
        None => Ok(()),
        Some(m) => Err((field, m)),
    }
}

/// A number as a person writes it: plain in [1e-3, 1e6), else in e-notation.
pub fn number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-3..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Service names are `/`-separated; a part must be non-empty printable ASCII without spaces.
fn check_name_part(field: &'static str, s: &str) -> Result<(), (&'static str, String)> {
    if s.is_empty() || s.len() > 64 || !s.bytes().all(|b| b.is_ascii_graphic()) {
        return Err((
            field,
            format!("expected 1 to 64 printable ASCII characters without spaces, found {s:?}"),
        ));
    }
    Ok(())
}

/// How a ROS 2 topic's samples are delivered.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "kebab-case")]
pub enum Ros2Reliability {
    #[default]
    Reliable,
    BestEffort,
}

/// The QoS of the ROS 2 bridge's topics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Ros2Qos {
    #[serde(default)]
    pub reliability: Ros2Reliability,
    /// History depth (keep last), samples.
    #[serde(default = "default_ros2_depth")]
    pub depth: i32,
    /// The deadline each topic promises and expects, seconds (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deadline_s: Option<f64>,
}

fn default_ros2_depth() -> i32 {
    10
}

impl Default for Ros2Qos {
    fn default() -> Self {
        Self {
            reliability: Ros2Reliability::default(),
            depth: default_ros2_depth(),
            deadline_s: None,
        }
    }
}

/// The `[ros2]` section: `synhand ros2`, the bridge between a hand's services and ROS 2 topics.
/// Topic names default from the hand id (`[runtime] hand_id`, else the target hand's name).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Ros2Settings {
    /// The DDS domain; absent: `ROS_DOMAIN_ID`, else 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub domain_id: Option<u16>,
    /// `sensor_msgs/msg/JointState` of the target commands; default `/<hand_id>/joint_commands`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub commands_topic: Option<String>,
    /// `sensor_msgs/msg/JointState` of the source posture; default `/<hand_id>/source_posture`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub posture_topic: Option<String>,
    /// `std_msgs/msg/String` of the node's status as JSON; default `/<hand_id>/status`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub status_topic: Option<String>,
    /// `std_msgs/msg/Float64MultiArray` of synergy inputs; default `/<hand_id>/synergy_input`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_topic: Option<String>,
    /// `sensor_msgs/msg/JointState` of the hand's measured state; default `/joint_states`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_states_topic: Option<String>,
    #[serde(default)]
    pub qos: Ros2Qos,
}

impl Ros2Settings {
    pub(crate) fn check(&self) -> Result<(), (&'static str, String)> {
        if self.qos.depth < 1 {
            return Err((
                "qos.depth",
                format!("expected at least 1 sample, found {}", self.qos.depth),
            ));
        }
        if let Some(d) = self.qos.deadline_s {
            in_range("qos.deadline_s", d, 1e-6, 1e6, "s")?;
        }
        for (field, t) in [
            ("commands_topic", &self.commands_topic),
            ("posture_topic", &self.posture_topic),
            ("status_topic", &self.status_topic),
            ("input_topic", &self.input_topic),
            ("joint_states_topic", &self.joint_states_topic),
        ] {
            if let Some(t) = t {
                if !t.starts_with('/') || t.len() < 2 || t.ends_with('/') || t.contains("//") {
                    return Err((
                        field,
                        format!(
                            "`{t}`: expected an absolute ROS name such as /hand/joint_commands"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Zenoh's session mode.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum ZenohMode {
    #[default]
    Peer,
    Client,
}

/// The `[zenoh]` section: `synhand bridge zenoh`, a hand's services between machines.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ZenohSettings {
    /// A Zenoh configuration file (JSON5, Zenoh's own format), relative to this config; the
    /// fields below override it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config_file: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<ZenohMode>,
    /// Endpoints to listen on, e.g. `["tcp/0.0.0.0:7447"]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub listen: Vec<String>,
    /// Endpoints to connect to, e.g. `["tcp/192.168.1.20:7447"]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub connect: Vec<String>,
    /// Find peers by UDP multicast scouting (Zenoh's default); off unless set, so a bridge talks
    /// only to the endpoints it is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multicast_scouting: Option<bool>,
}

impl ZenohSettings {
    pub(crate) fn check(&self) -> Result<(), (&'static str, String)> {
        for (field, eps) in [("listen", &self.listen), ("connect", &self.connect)] {
            for e in eps {
                if !e.contains('/') {
                    return Err((
                        field,
                        format!("`{e}`: expected a Zenoh endpoint such as tcp/127.0.0.1:7447"),
                    ));
                }
            }
        }
        Ok(())
    }
}
