//! # synhand-ros2
//!
//! `synhand ros2 <config>`: a bridge between one hand's services on the iceoryx2 bus and ROS 2
//! topics over DDS, with no ROS installation: [ros2-client](https://crates.io/crates/ros2-client)
//! on RustDDS, both pure Rust, speak ROS 2's wire conventions (topic `rt/<name>`, type
//! `<pkg>::msg::dds_::<Type>_`, CDR), so rclcpp/rclpy nodes, `ros2 topic echo` and RViz see
//! the bridge as one more ROS 2 node.
//!
//! | direction | ROS 2 topic (`[ros2]` overrides) | type |
//! |---|---|---|
//! | out | `/<hand_id>/joint_commands` | `sensor_msgs/msg/JointState`: the target hand's actuator names and commanded positions |
//! | out | `/<hand_id>/source_posture` | `sensor_msgs/msg/JointState`: the source hand's posture |
//! | out | `/<hand_id>/status` | `std_msgs/msg/String`: the node's mode and counters and the bridge's, as JSON |
//! | in | `/<hand_id>/synergy_input` | `std_msgs/msg/Float64MultiArray`: one input; `layout.dim` labels name the source's inputs, in order |
//! | in | `/joint_states` | `sensor_msgs/msg/JointState`: the hand's measured state, by actuator name, to the hand's state service (the node's feedback) |
//!
//! Inputs get the checks of the iceoryx2 path before they are forwarded: an input whose labels
//! are not the node's input names (a foreign layout), whose length differs, or that holds a
//! value that is not finite is refused and counted (`rejected_foreign`, `rejected_length`,
//! `rejected_not_finite` in the bridge's status), never forwarded. A joint state that does not
//! name every actuator, or holds a non-finite position, is refused likewise. QoS (reliability,
//! history depth, deadline) comes from `[ros2.qos]`; the domain from `[ros2] domain_id`, else
//! `ROS_DOMAIN_ID`, else 0.

pub mod bench;
pub mod msg;

use msg::{Float64MultiArray, Header, JointStateMsg, StringMsg, Time};
use ros2_client::{Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions};
use rustdds::{policy, QosPolicies, QosPolicyBuilder};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use synhand_core::runtime::{Ros2Reliability, Ros2Settings};
use synhand_core::wire::{self, JointState, Layout, Services, Values};
use synhand_core::Config;
use synhand_runtime::client::Monitor;
use synhand_runtime::send::Sender;
use synhand_runtime::RuntimeError;

/// What the bridge has done since it started.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct BridgeCounters {
    pub commands_published: u64,
    pub postures_published: u64,
    pub statuses_published: u64,
    pub inputs_received: u64,
    pub inputs_forwarded: u64,
    pub rejected_foreign: u64,
    pub rejected_length: u64,
    pub rejected_not_finite: u64,
    /// Samples that do not decode as the topic's type.
    pub rejected_malformed: u64,
    /// Inputs that arrived while no node served the hand's input.
    pub rejected_no_node: u64,
    pub joint_states_received: u64,
    pub joint_states_forwarded: u64,
    pub joint_states_rejected: u64,
}

/// The topic names the bridge uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topics {
    pub commands: String,
    pub posture: String,
    pub status: String,
    pub input: String,
    pub joint_states: String,
}

impl Topics {
    /// The `[ros2]` names, or the defaults from `hand_id` (with every character a ROS name may
    /// not hold, such as `-`, made `_`, and `_` put before a leading digit).
    pub fn new(s: &Ros2Settings, hand_id: &str) -> Self {
        let mut ns: String = hand_id
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if !ns.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
            ns.insert(0, '_');
        }
        while ns.contains("__") {
            ns = ns.replace("__", "_");
        }
        let hand_id = ns.as_str();
        let or = |t: &Option<String>, d: &str| t.clone().unwrap_or_else(|| d.to_string());
        Self {
            commands: or(&s.commands_topic, &format!("/{hand_id}/joint_commands")),
            posture: or(&s.posture_topic, &format!("/{hand_id}/source_posture")),
            status: or(&s.status_topic, &format!("/{hand_id}/status")),
            input: or(&s.input_topic, &format!("/{hand_id}/synergy_input")),
            joint_states: or(&s.joint_states_topic, "/joint_states"),
        }
    }
}

/// The DDS domain: `[ros2] domain_id`, else `ROS_DOMAIN_ID`, else 0.
pub fn domain_id(s: &Ros2Settings) -> Result<u16, RuntimeError> {
    if let Some(d) = s.domain_id {
        return Ok(d);
    }
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(v) if !v.trim().is_empty() => v.trim().parse().map_err(|_| {
            RuntimeError::Other(format!(
                "ROS_DOMAIN_ID={v}: expected a domain id, a number from 0 to 232"
            ))
        }),
        _ => Ok(0),
    }
}

/// The QoS of every topic, from `[ros2.qos]`.
pub fn qos(s: &Ros2Settings) -> QosPolicies {
    let mut b = QosPolicyBuilder::new()
        .durability(policy::Durability::Volatile)
        .history(policy::History::KeepLast { depth: s.qos.depth });
    b = match s.qos.reliability {
        Ros2Reliability::Reliable => b.reliable(rustdds::Duration::from_millis(100)),
        Ros2Reliability::BestEffort => b.best_effort(),
    };
    if let Some(d) = s.qos.deadline_s {
        b = b.deadline(policy::Deadline(rustdds::Duration::from_frac_seconds(d)));
    }
    b.build()
}

fn ros_err(what: &str) -> impl Fn(String) -> RuntimeError + '_ {
    move |m| RuntimeError::Other(format!("ROS 2 {what}: {m}"))
}

/// `/a/b/c` as ros2-client's name (namespace `/a/b`, base `c`).
fn ros_name(topic: &str) -> Result<Name, RuntimeError> {
    let (ns, base) = topic.rsplit_once('/').unwrap_or(("", topic));
    Name::new(if ns.is_empty() { "/" } else { ns }, base)
        .map_err(|e| RuntimeError::Other(format!("`{topic}` is not a ROS 2 topic name: {e:?}")))
}

fn now() -> Time {
    let d = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    Time {
        sec: d.as_secs() as i32,
        nanosec: d.subsec_nanos(),
    }
}

/// Checks one ROS 2 input against the node's input names: the values to forward, or which
/// counter refuses it.
pub fn check_input(m: &Float64MultiArray, names: &[String]) -> Result<(), &'static str> {
    let labels: Vec<&str> = m.layout.dim.iter().map(|d| d.label.as_str()).collect();
    if labels.len() != names.len() || labels.iter().zip(names).any(|(a, b)| *a != b) {
        return Err("foreign");
    }
    if m.data.len() != names.len() {
        return Err("length");
    }
    if m.data.iter().any(|v| !v.is_finite()) {
        return Err("not_finite");
    }
    Ok(())
}

/// Maps a ROS 2 joint state onto the hand's actuators by name: positions (and velocities and
/// efforts where every actuator has one), or why not.
pub fn state_from_ros(m: &JointStateMsg, actuators: &[String]) -> Result<JointState, String> {
    let mut s = JointState::default();
    let mut pos = vec![0.0; actuators.len()];
    let mut vel = (m.velocity.len() == m.name.len()).then(|| vec![0.0; actuators.len()]);
    let mut eff = (m.effort.len() == m.name.len()).then(|| vec![0.0; actuators.len()]);
    if m.position.len() != m.name.len() {
        return Err(format!(
            "{} names and {} positions",
            m.name.len(),
            m.position.len()
        ));
    }
    for (i, a) in actuators.iter().enumerate() {
        let k = m
            .name
            .iter()
            .position(|n| n == a)
            .ok_or_else(|| format!("no position for actuator `{a}`"))?;
        if !m.position[k].is_finite() {
            return Err(format!("`{a}`: position {} is not finite", m.position[k]));
        }
        pos[i] = m.position[k];
        if let Some(v) = vel.as_mut() {
            v[i] = m.velocity[k];
        }
        if let Some(e) = eff.as_mut() {
            e[i] = m.effort[k];
        }
    }
    s.position = Values::from_slice(&pos).map_err(|e| e.to_string())?;
    if let Some(v) = vel {
        s.velocity = Values::from_slice(&v).map_err(|e| e.to_string())?;
    }
    if let Some(e) = eff {
        s.effort = Values::from_slice(&e).map_err(|e| e.to_string())?;
    }
    Ok(s)
}

/// The hand's state service, once the bridge forwards `/joint_states`: its publisher, the
/// claim on it, its layout and the iceoryx2 node that holds them.
type StatePort = (
    iceoryx2::port::publisher::Publisher<iceoryx2::service::ipc::Service, JointState, ()>,
    synhand_runtime::presence::Owner,
    Layout,
    iceoryx2::node::Node<iceoryx2::service::ipc::Service>,
);

/// The bridge of one hand (see the crate docs).
pub struct Ros2Bridge {
    config: Config,
    hand_id: String,
    services: Services,
    topics: Topics,
    posture_names: Vec<String>,
    _context: Context,
    _node: Node,
    commands_pub: ros2_client::Publisher<JointStateMsg>,
    posture_pub: ros2_client::Publisher<JointStateMsg>,
    status_pub: ros2_client::Publisher<StringMsg>,
    input_sub: ros2_client::Subscription<Float64MultiArray>,
    states_sub: ros2_client::Subscription<JointStateMsg>,
    monitor: Monitor,
    sender: Option<Sender>,
    last_connect: Option<Instant>,
    state_port: Option<StatePort>,
    state_seq: u64,
    last_posture_seq: u64,
    last_status_seq: u64,
    pub counters: BridgeCounters,
    /// The last refusal, for the supervisor's messages.
    pub last_refusal: Option<String>,
}

impl Ros2Bridge {
    /// Joins the DDS domain and creates the topics; the hand's services are found as they come.
    /// `posture_names` names the source hand's joints.
    pub fn new(config: &Config, posture_names: Vec<String>) -> Result<Self, RuntimeError> {
        let hand_id = synhand_runtime::hand_id(config);
        let services = Services::new(&config.runtime, &hand_id);
        let topics = Topics::new(&config.ros2, &hand_id);
        let domain = domain_id(&config.ros2)?;
        let context = Context::with_options(ContextOptions::new().domain_id(domain))
            .map_err(|e| ros_err("context")(format!("{e:?}")))?;
        let node_name = format!(
            "synhand_{}",
            hand_id.replace(|c: char| !c.is_ascii_alphanumeric(), "_")
        );
        let mut node = context
            .new_node(
                NodeName::new("/", &node_name)
                    .map_err(|e| ros_err("node name")(format!("{e:?}")))?,
                NodeOptions::new().enable_rosout(false),
            )
            .map_err(|e| ros_err("node")(format!("{e:?}")))?;
        let q = qos(&config.ros2);
        let joint_state = MessageTypeName::new("sensor_msgs", "JointState");
        let topic = |name: &str, ty: MessageTypeName| {
            node.create_topic(&ros_name(name)?, ty, &q)
                .map_err(|e| ros_err("topic")(format!("{name}: {e:?}")))
        };
        let t_cmd = topic(&topics.commands, joint_state.clone())?;
        let t_post = topic(&topics.posture, joint_state.clone())?;
        let t_status = topic(&topics.status, MessageTypeName::new("std_msgs", "String"))?;
        let t_input = topic(
            &topics.input,
            MessageTypeName::new("std_msgs", "Float64MultiArray"),
        )?;
        let t_states = topic(&topics.joint_states, joint_state)?;
        let p = |e: rustdds::dds::CreateError| ros_err("publisher")(format!("{e:?}"));
        let commands_pub = node.create_publisher(&t_cmd, None).map_err(p)?;
        let posture_pub = node.create_publisher(&t_post, None).map_err(p)?;
        let status_pub = node.create_publisher(&t_status, None).map_err(p)?;
        let input_sub = node.create_subscription(&t_input, None).map_err(p)?;
        let states_sub = node.create_subscription(&t_states, None).map_err(p)?;
        Ok(Self {
            config: config.clone(),
            monitor: Monitor::new(services.clone(), hand_id.clone())?,
            hand_id,
            services,
            topics,
            posture_names,
            _context: context,
            _node: node,
            commands_pub,
            posture_pub,
            status_pub,
            input_sub,
            states_sub,
            sender: None,
            last_connect: None,
            state_port: None,
            state_seq: 0,
            last_posture_seq: 0,
            last_status_seq: 0,
            counters: BridgeCounters::default(),
            last_refusal: None,
        })
    }

    pub fn topics(&self) -> &Topics {
        &self.topics
    }

    fn connect(&mut self) {
        if self
            .last_connect
            .is_some_and(|t| t.elapsed() < Duration::from_millis(100))
        {
            return;
        }
        self.last_connect = Some(Instant::now());
        let _ = self.monitor.connect();
        // A monitor that subscribed since gets the last state from the history now, not only
        // when the next one is published.
        if let Some((port, ..)) = &self.state_port {
            use iceoryx2::port::update_connections::UpdateConnections;
            let _ = port.update_connections();
        }
        if self.sender.as_ref().is_none_or(|s| s.names().is_none()) {
            if let Ok(s) = Sender::connect(&self.config, Duration::ZERO) {
                self.sender = Some(s);
            }
        }
    }

    fn joint_state_msg(&self, names: &[String], position: &[f64]) -> JointStateMsg {
        JointStateMsg {
            header: Header {
                stamp: now(),
                frame_id: self.hand_id.clone(),
            },
            name: names.to_vec(),
            position: position.to_vec(),
            velocity: Vec::new(),
            effort: Vec::new(),
        }
    }

    /// One round: everything waiting on either side is carried across. Returns how many
    /// messages moved.
    pub fn poll(&mut self) -> Result<usize, RuntimeError> {
        self.connect();
        let mut moved = 0;
        let mut commands = Vec::new();
        self.monitor.poll_with(|c| commands.push(*c));
        let actuators: Vec<String> = self
            .monitor
            .schema()
            .map(|s| {
                s.actuators[..s.n_actuators as usize]
                    .iter()
                    .map(|n| wire::name_str(n).to_string())
                    .collect()
            })
            .unwrap_or_default();
        for c in &commands {
            let m = self.joint_state_msg(&actuators, c.values.get().unwrap_or(&[]));
            self.commands_pub
                .publish(m)
                .map_err(|e| ros_err("publish")(format!("{e:?}")))?;
            self.counters.commands_published += 1;
            moved += 1;
        }
        if let Some(p) = self.monitor.posture().copied() {
            if p.header.seq != self.last_posture_seq {
                self.last_posture_seq = p.header.seq;
                let m = self.joint_state_msg(&self.posture_names, p.values.get().unwrap_or(&[]));
                self.posture_pub
                    .publish(m)
                    .map_err(|e| ros_err("publish")(format!("{e:?}")))?;
                self.counters.postures_published += 1;
                moved += 1;
            }
        }
        if let Some(s) = self.monitor.status().copied() {
            if s.header.seq != self.last_status_seq {
                self.last_status_seq = s.header.seq;
                self.publish_status(Some(&s))?;
                moved += 1;
            }
        }
        loop {
            let m = match self.input_sub.take() {
                Ok(Some((m, _))) => m,
                Ok(None) => break,
                // a sample that does not decode as a Float64MultiArray: counted, not forwarded
                Err(e) => {
                    self.counters.inputs_received += 1;
                    self.counters.rejected_malformed += 1;
                    self.last_refusal = Some(format!(
                        "a sample on {} that is not a std_msgs/msg/Float64MultiArray: {e:?}",
                        self.topics.input
                    ));
                    moved += 1;
                    if moved > 10_000 {
                        break;
                    }
                    continue;
                }
            };
            self.counters.inputs_received += 1;
            moved += 1;
            let Some(sender) = self.sender.as_mut() else {
                self.counters.rejected_no_node += 1;
                continue;
            };
            let Some(names) = sender.names() else {
                self.counters.rejected_no_node += 1;
                continue;
            };
            match check_input(&m, names) {
                Ok(()) => {
                    sender.send(&m.data)?;
                    self.counters.inputs_forwarded += 1;
                }
                Err(why) => {
                    match why {
                        "foreign" => self.counters.rejected_foreign += 1,
                        "length" => self.counters.rejected_length += 1,
                        _ => self.counters.rejected_not_finite += 1,
                    }
                    self.last_refusal = Some(format!(
                        "input on {} refused ({why}): labels {:?}, {} values; the node's inputs are {:?}",
                        self.topics.input,
                        m.layout.dim.iter().map(|d| d.label.as_str()).collect::<Vec<_>>(),
                        m.data.len(),
                        names
                    ));
                }
            }
        }
        loop {
            let m = match self.states_sub.take() {
                Ok(Some((m, _))) => m,
                Ok(None) => break,
                Err(e) => {
                    self.counters.joint_states_received += 1;
                    self.counters.joint_states_rejected += 1;
                    self.last_refusal = Some(format!(
                        "a sample on {} that is not a sensor_msgs/msg/JointState: {e:?}",
                        self.topics.joint_states
                    ));
                    moved += 1;
                    if moved > 10_000 {
                        break;
                    }
                    continue;
                }
            };
            self.counters.joint_states_received += 1;
            moved += 1;
            if actuators.is_empty() {
                self.counters.joint_states_rejected += 1;
                continue;
            }
            match state_from_ros(&m, &actuators) {
                Ok(mut s) => {
                    if self.state_port.is_none() {
                        let owner = synhand_runtime::presence::Owner::claim(
                            &self.services.state,
                            "synhand ros2",
                            &self.hand_id,
                        )?;
                        let iox = synhand_runtime::iox_node("synhand-ros2", &self.hand_id)?;
                        let layout = Layout::new(&self.hand_id, &actuators);
                        let port = wire::open_service::<JointState>(
                            &iox,
                            &self.services.state,
                            &layout,
                            wire::MONITOR_QOS,
                        )?
                        .publisher_builder()
                        .create()
                        .map_err(|e| RuntimeError::Ipc(wire::explain(&e)))?;
                        self.state_port = Some((port, owner, layout, iox));
                    }
                    let (port, _, layout, _) = self.state_port.as_ref().expect("set above");
                    self.state_seq += 1;
                    s.header = layout.header();
                    s.header.seq = self.state_seq;
                    s.header.stamp_ns = wire::monotonic_ns();
                    port.send_copy(s)
                        .map_err(|e| RuntimeError::Ipc(wire::explain(&e)))?;
                    self.counters.joint_states_forwarded += 1;
                }
                Err(why) => {
                    self.counters.joint_states_rejected += 1;
                    self.last_refusal = Some(format!(
                        "joint state on {} refused: {why}",
                        self.topics.joint_states
                    ));
                }
            }
        }
        Ok(moved)
    }

    /// The node's status (when there is one) and the bridge's counters, as JSON on the status
    /// topic.
    pub fn publish_status(&mut self, node: Option<&wire::Status>) -> Result<(), RuntimeError> {
        let v = serde_json::json!({
            "hand_id": self.hand_id,
            "node": node.map(|s| serde_json::json!({
                "mode": wire::Mode::from_code(s.mode).map(|m| m.name()).unwrap_or("unknown"),
                "steps": s.counters.steps,
                "inputs_accepted": s.counters.inputs_accepted,
                "inputs_missed": s.counters.inputs_missed,
                "rejected_not_finite": s.counters.rejected_not_finite,
                "rejected_length": s.counters.rejected_length,
                "rejected_range": s.counters.rejected_range,
                "rejected_foreign": s.counters.rejected_foreign,
                "step_errors": s.counters.step_errors,
                "holds": s.counters.holds,
            })),
            "bridge": self.counters,
        });
        self.status_pub
            .publish(StringMsg {
                data: v.to_string(),
            })
            .map_err(|e| ros_err("publish")(format!("{e:?}")))?;
        self.counters.statuses_published += 1;
        Ok(())
    }

    /// Bridges until `stop()`.
    pub fn run(&mut self, stop: impl Fn() -> bool) -> Result<BridgeCounters, RuntimeError> {
        while !stop() {
            if self.poll()? == 0 {
                std::thread::sleep(Duration::from_micros(500));
            }
        }
        let _ = self.publish_status(self.monitor.status().copied().as_ref());
        Ok(self.counters)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msg::{MultiArrayDimension, MultiArrayLayout};

    fn input(labels: &[&str], data: &[f64]) -> Float64MultiArray {
        Float64MultiArray {
            layout: MultiArrayLayout {
                dim: labels
                    .iter()
                    .map(|l| MultiArrayDimension {
                        label: l.to_string(),
                        size: 1,
                        stride: 1,
                    })
                    .collect(),
                data_offset: 0,
            },
            data: data.to_vec(),
        }
    }

    #[test]
    fn inputs_are_checked_as_on_the_bus() {
        let names = vec!["z1".to_string(), "z2".to_string()];
        assert_eq!(
            check_input(&input(&["z1", "z2"], &[0.1, 0.2]), &names),
            Ok(())
        );
        assert_eq!(
            check_input(&input(&["z2", "z1"], &[0.1, 0.2]), &names),
            Err("foreign")
        );
        assert_eq!(
            check_input(&input(&[], &[0.1, 0.2]), &names),
            Err("foreign")
        );
        assert_eq!(
            check_input(&input(&["z1", "z2"], &[0.1]), &names),
            Err("length")
        );
        assert_eq!(
            check_input(&input(&["z1", "z2"], &[f64::NAN, 0.2]), &names),
            Err("not_finite")
        );
    }

    #[test]
    fn joint_states_map_by_name() {
        let acts = vec!["a".to_string(), "b".to_string()];
        let m = JointStateMsg {
            header: Header::default(),
            name: vec!["b".into(), "a".into(), "c".into()],
            position: vec![2.0, 1.0, 9.0],
            velocity: vec![],
            effort: vec![0.2, 0.1, 0.0],
        };
        let s = state_from_ros(&m, &acts).unwrap();
        assert_eq!(s.position.get().unwrap(), &[1.0, 2.0]);
        assert_eq!(s.effort.get().unwrap(), &[0.1, 0.2]);
        assert!(s.velocity.get().unwrap().is_empty());
        let mut bad = m.clone();
        bad.name[0] = "x".into();
        assert!(state_from_ros(&bad, &acts).unwrap_err().contains("`b`"));
    }

    #[test]
    fn topics_default_from_the_hand() {
        let t = Topics::new(&Ros2Settings::default(), "allegro");
        assert_eq!(t.commands, "/allegro/joint_commands");
        assert_eq!(t.input, "/allegro/synergy_input");
        assert_eq!(t.joint_states, "/joint_states");
        assert!(ros_name("/allegro/joint_commands").is_ok());
        assert!(ros_name("/joint_states").is_ok());
        let t = Topics::new(&Ros2Settings::default(), "bench-12");
        assert_eq!(t.commands, "/bench_12/joint_commands");
        assert!(ros_name(&t.commands).is_ok());
        assert_eq!(
            Topics::new(&Ros2Settings::default(), "7a").input,
            "/_7a/synergy_input"
        );
    }
}
