//! Recording a hand's services to MCAP, and replaying a recording.
//!
//! [`Recorder`] subscribes to everything a node and its hand publish (input, command, posture,
//! state, status, schema) and writes each message to an [MCAP](https://mcap.dev) file, one
//! channel per service (topic `/<hand_id>/<service>`), as JSON with a JSON Schema per channel
//! (`message_encoding = "json"`, `schema encoding = "jsonschema"`), which Foxglove and the
//! `mcap` tools read. Each message keeps its wire header (hand and layout hashes, the
//! publisher's sequence number and its monotonic stamp) and carries the names of its values
//! (inputs, actuators, source joints), as ROS 2's `JointState` carries `name`. The MCAP log time
//! is the receive time and the publish time the message's own stamp, both as nanoseconds of the
//! Unix epoch (the monotonic stamps shifted by one offset read at the start).
//!
//! Each channel's metadata holds the service name and the layout attributes it was opened with
//! (`synhand.hand`, `synhand.layout`, `synhand.len`, `synhand.kind`), so [`replay`] can publish
//! on the same services with the same layouts: a node started on the replayed inputs, or a
//! monitor on the replayed commands and states, cannot tell them from the originals.
//!
//! Nothing is lost silently: the recorder counts, per channel, the gaps in the publishers'
//! sequence numbers while it records (`missed`), and apart from them what a publisher had sent
//! before the recorder could subscribe (`before_start`), and writes the counts with the file's
//! `synhand` metadata record. The file is written to a temporary name and renamed when
//! finished.

use crate::{ipc, RuntimeError};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use mcap::records::{MessageHeader, Metadata};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};
use synhand_core::wire::{
    self, Command, Header, Input, JointState, Layout, Mode, Posture, Schema, Services, Status,
    Values,
};

/// The wire header, as recorded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct HeaderRecord {
    /// Hash of the hand id.
    pub hand: u64,
    /// Hash of the value names.
    pub layout: u64,
    /// The publisher's sequence number (from 1).
    pub seq: u64,
    /// The publisher's `CLOCK_MONOTONIC` stamp, ns.
    pub stamp_ns: u64,
}

impl From<&Header> for HeaderRecord {
    fn from(h: &Header) -> Self {
        Self {
            hand: h.hand,
            layout: h.layout,
            seq: h.seq,
            stamp_ns: h.stamp_ns,
        }
    }
}

impl HeaderRecord {
    /// The header as it goes on the wire.
    pub fn wire_header(&self) -> Header {
        Header {
            hand: self.hand,
            layout: self.layout,
            seq: self.seq,
            stamp_ns: self.stamp_ns,
        }
    }
}

/// An input to the node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct InputRecord {
    pub header: HeaderRecord,
    /// The input kind (`synergy-coordinates`, `keypoints`, ...).
    pub kind: String,
    pub name: Vec<String>,
    pub value: Vec<f64>,
}

/// A command to the hand: target positions, rad or m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct CommandRecord {
    pub header: HeaderRecord,
    pub input_seq: u64,
    pub input_stamp_ns: u64,
    pub mode: String,
    pub name: Vec<String>,
    pub position: Vec<f64>,
}

/// The source hand's posture of one step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PostureRecord {
    pub header: HeaderRecord,
    pub input_seq: u64,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    /// The source's tracking error, where it tracks its input.
    pub tracking_error: Option<f64>,
}

/// What the hand measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StateRecord {
    pub header: HeaderRecord,
    pub command_seq: u64,
    pub command_stale: bool,
    /// Actuator names.
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    /// Joint positions (couplings applied), in the hand's joint order.
    pub joints: Vec<f64>,
    pub effort: Vec<f64>,
    /// Bit `i`: the finger of reference point `i` touches.
    pub contact: u64,
}

/// The node's mode and counters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct StatusRecord {
    pub header: HeaderRecord,
    pub mode: String,
    pub heap_checked: bool,
    pub counters: BTreeMap<String, u64>,
    pub tracking_error: Option<f64>,
}

/// The names behind the layouts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SchemaRecord {
    pub header: HeaderRecord,
    pub hand_id: String,
    pub target_hand: String,
    pub input_kind: String,
    pub input_layout: u64,
    pub inputs: Vec<String>,
    pub actuators: Vec<String>,
    pub limits: Vec<[f64; 2]>,
}

/// The recorded services, in the order of [`Services`].
pub const CHANNELS: [&str; 6] = ["input", "command", "posture", "state", "status", "schema"];

fn counters(c: &wire::Counters) -> BTreeMap<String, u64> {
    [
        ("steps", c.steps),
        ("inputs_accepted", c.inputs_accepted),
        ("inputs_missed", c.inputs_missed),
        ("rejected_not_finite", c.rejected_not_finite),
        ("rejected_length", c.rejected_length),
        ("rejected_range", c.rejected_range),
        ("rejected_foreign", c.rejected_foreign),
        ("step_errors", c.step_errors),
        ("stale_events", c.stale_events),
        ("dead_peers", c.dead_peers),
        ("max_step_ns", c.max_step_ns),
        ("last_input_seq", c.last_input_seq),
        ("heap_allocations", c.heap_allocations),
        ("holds", c.holds),
        ("held_fingers", c.held_fingers),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

fn values(v: &Values) -> Vec<f64> {
    v.get().unwrap_or(&[]).to_vec()
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn name_list(names: &[wire::Name], n: u32) -> Vec<String> {
    names
        .iter()
        .take(n as usize)
        .map(|s| wire::name_str(s).to_string())
        .collect()
}

/// What a recording holds, per channel.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RecordReport {
    pub path: PathBuf,
    /// Messages written, per channel.
    pub messages: BTreeMap<String, u64>,
    /// Messages lost while recording (gaps in a publisher's sequence numbers after the first
    /// message the recorder saw from it), per channel: 0 is the contract.
    pub missed: BTreeMap<String, u64>,
    /// Messages published before the recorder could subscribe (the first sequence number seen,
    /// less one), per channel: a publisher that started first, not a loss while recording.
    pub before_start: BTreeMap<String, u64>,
}

struct Channel<T: std::fmt::Debug + ZeroCopySend + 'static> {
    service: String,
    sub: Option<Subscriber<ipc::Service, T, ()>>,
    layout: Option<Layout>,
    id: Option<u16>,
    qos: wire::Qos,
    last_seq: u64,
}

impl<T: std::fmt::Debug + ZeroCopySend + 'static> Channel<T> {
    fn new(service: &str, qos: wire::Qos) -> Self {
        Self {
            service: service.to_string(),
            sub: None,
            layout: None,
            id: None,
            qos,
            last_seq: 0,
        }
    }

    fn connect(&mut self, iox: &Node<ipc::Service>) -> Result<(), RuntimeError> {
        if self.sub.is_some() {
            return Ok(());
        }
        if let Some((f, layout)) = wire::open_existing::<T>(iox, &self.service, self.qos)? {
            self.sub = Some(
                f.subscriber_builder()
                    .buffer_size(self.qos.buffer)
                    .create()
                    .map_err(ipc("recorder subscriber"))?,
            );
            self.layout = Some(layout);
        }
        Ok(())
    }
}

/// A recorder of one hand's services (see the module docs).
pub struct Recorder {
    iox: Node<ipc::Service>,
    hand_id: String,
    input: Channel<Input>,
    command: Channel<Command>,
    posture: Channel<Posture>,
    state: Channel<JointState>,
    status: Channel<Status>,
    schema: Channel<Schema>,
    /// Source-hand joint names (for the posture channel), from whoever starts the recorder.
    posture_names: Vec<String>,
    inputs: Vec<String>,
    actuators: Vec<String>,
    input_kind: String,
    /// `None` once finished.
    writer: Option<mcap::Writer<BufWriter<std::fs::File>>>,
    services: Services,
    tmp: PathBuf,
    path: PathBuf,
    /// Unix-epoch ns minus monotonic ns.
    offset_ns: i128,
    report: RecordReport,
    last_connect: Option<Instant>,
}

fn mcap_err(path: &Path) -> impl Fn(mcap::McapError) -> RuntimeError + '_ {
    move |e| RuntimeError::Other(format!("{}: {e}", path.display()))
}

fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

impl Recorder {
    /// A recorder of the services `services` of hand `hand_id`, writing to `path` (through a
    /// temporary file beside it). `posture_names` names the source hand's joints.
    pub fn new(
        services: &Services,
        hand_id: &str,
        posture_names: Vec<String>,
        path: &Path,
    ) -> Result<Self, RuntimeError> {
        let iox = crate::iox_node("synhand-recorder", hand_id)?;
        let file_name = path
            .file_name()
            .and_then(|s| s.to_str())
            .ok_or_else(|| RuntimeError::Other(format!("{}: not a file name", path.display())))?;
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir)
            .map_err(|e| RuntimeError::Other(format!("{}: {e}", dir.display())))?;
        let tmp = dir.join(format!(".{file_name}.{}.partial", std::process::id()));
        let file = std::fs::File::create(&tmp)
            .map_err(|e| RuntimeError::Other(format!("{}: {e}", tmp.display())))?;
        let writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("synhand ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(mcap_err(&tmp))?;
        Ok(Self {
            iox,
            hand_id: hand_id.to_string(),
            input: Channel::new(&services.input, wire::INPUT_QOS),
            command: Channel::new(&services.command, wire::COMMAND_QOS),
            posture: Channel::new(&services.posture, wire::MONITOR_QOS),
            state: Channel::new(&services.state, wire::MONITOR_QOS),
            status: Channel::new(&services.status, wire::MONITOR_QOS),
            schema: Channel::new(&services.schema, wire::SCHEMA_QOS),
            posture_names,
            inputs: Vec::new(),
            actuators: Vec::new(),
            input_kind: String::new(),
            writer: Some(writer),
            services: services.clone(),
            tmp,
            path: path.to_path_buf(),
            offset_ns: unix_ns() as i128 - wire::monotonic_ns() as i128,
            report: RecordReport {
                path: path.to_path_buf(),
                ..Default::default()
            },
            last_connect: None,
        })
    }

    /// Connects to the services that exist now (called by [`poll`](Self::poll) at most every
    /// 50 ms; call it once before the publishers start so that their first messages are kept).
    pub fn connect_now(&mut self) -> Result<(), RuntimeError> {
        self.last_connect = None;
        self.connect()
    }

    fn connect(&mut self) -> Result<(), RuntimeError> {
        if self
            .last_connect
            .is_some_and(|t| t.elapsed() < Duration::from_millis(50))
        {
            return Ok(());
        }
        self.last_connect = Some(Instant::now());
        self.schema.connect(&self.iox)?;
        self.input.connect(&self.iox)?;
        self.command.connect(&self.iox)?;
        self.posture.connect(&self.iox)?;
        self.state.connect(&self.iox)?;
        self.status.connect(&self.iox)?;
        Ok(())
    }

    /// The channel id of `name`, adding its schema and channel on first use.
    #[allow(clippy::too_many_arguments)]
    fn channel_id<R: schemars::JsonSchema>(
        writer: &mut mcap::Writer<BufWriter<std::fs::File>>,
        tmp: &Path,
        hand_id: &str,
        name: &str,
        service: &str,
        event: Option<&str>,
        layout: Option<&Layout>,
        slot: &mut Option<u16>,
    ) -> Result<u16, RuntimeError> {
        if let Some(id) = *slot {
            return Ok(id);
        }
        let schema = serde_json::to_vec(&schemars::schema_for!(R)).unwrap_or_default();
        let sid = writer
            .add_schema(&format!("synhand.v1.{name}"), "jsonschema", &schema)
            .map_err(mcap_err(tmp))?;
        let mut meta = BTreeMap::new();
        meta.insert("synhand.service".to_string(), service.to_string());
        if let Some(e) = event {
            meta.insert("synhand.event".to_string(), e.to_string());
        }
        if let Some(l) = layout {
            meta.insert("synhand.hand".into(), l.hand_id.clone());
            meta.insert("synhand.layout".into(), format!("{:016x}", l.hash));
            meta.insert("synhand.len".into(), l.len.to_string());
            if let Some(k) = l.kind {
                meta.insert("synhand.kind".into(), k.to_string());
            }
        }
        let id = writer
            .add_channel(sid, &format!("/{hand_id}/{name}"), "json", &meta)
            .map_err(mcap_err(tmp))?;
        *slot = Some(id);
        Ok(id)
    }

    fn write<R: Serialize + schemars::JsonSchema>(
        &mut self,
        name: &'static str,
        header: &Header,
        record: &R,
    ) -> Result<(), RuntimeError> {
        let (service, layout, slot, last) = match name {
            "input" => (
                &self.input.service,
                &self.input.layout,
                &mut self.input.id,
                &mut self.input.last_seq,
            ),
            "command" => (
                &self.command.service,
                &self.command.layout,
                &mut self.command.id,
                &mut self.command.last_seq,
            ),
            "posture" => (
                &self.posture.service,
                &self.posture.layout,
                &mut self.posture.id,
                &mut self.posture.last_seq,
            ),
            "state" => (
                &self.state.service,
                &self.state.layout,
                &mut self.state.id,
                &mut self.state.last_seq,
            ),
            "status" => (
                &self.status.service,
                &self.status.layout,
                &mut self.status.id,
                &mut self.status.last_seq,
            ),
            _ => (
                &self.schema.service,
                &self.schema.layout,
                &mut self.schema.id,
                &mut self.schema.last_seq,
            ),
        };
        let writer = self
            .writer
            .as_mut()
            .ok_or_else(|| RuntimeError::Other("the recording is finished".into()))?;
        let event = (name == "input").then_some(self.services.input_event.as_str());
        let id = Self::channel_id::<R>(
            writer,
            &self.tmp,
            &self.hand_id,
            name,
            service,
            event,
            layout.as_ref(),
            slot,
        )?;
        // A gap in one publisher's sequence is a loss; before its first message, what it
        // published before the recorder subscribed. A lower number is another publisher, or a
        // restart.
        if *last == 0 && header.seq > 1 {
            *self
                .report
                .before_start
                .entry(name.to_string())
                .or_insert(0) += header.seq - 1;
        } else if *last != 0 && header.seq > *last + 1 {
            *self.report.missed.entry(name.to_string()).or_insert(0) += header.seq - *last - 1;
        }
        *last = header.seq;
        let data =
            serde_json::to_vec(record).map_err(|e| RuntimeError::Other(format!("{name}: {e}")))?;
        let publish = (header.stamp_ns as i128 + self.offset_ns).max(0) as u64;
        writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: id,
                    sequence: header.seq as u32,
                    log_time: unix_ns(),
                    publish_time: publish,
                },
                &data,
            )
            .map_err(mcap_err(&self.tmp))?;
        *self.report.messages.entry(name.to_string()).or_insert(0) += 1;
        Ok(())
    }

    /// Takes every message waiting on every service and writes it; returns how many.
    pub fn poll(&mut self) -> Result<usize, RuntimeError> {
        self.connect()?;
        let mut n = 0;
        let mut schemas = Vec::new();
        if let Some(s) = &self.schema.sub {
            while let Ok(Some(m)) = s.receive() {
                schemas.push(Box::new(*m));
            }
        }
        for m in schemas {
            self.inputs = name_list(&m.inputs, m.n_inputs);
            self.actuators = name_list(&m.actuators, m.n_actuators);
            self.input_kind = wire::input_kind_from_code(m.input_kind)
                .map(wire::input_kind_name)
                .unwrap_or("unknown")
                .to_string();
            let r = SchemaRecord {
                header: (&m.header).into(),
                hand_id: wire::name_str(&m.hand_id).to_string(),
                target_hand: wire::name_str(&m.target_hand).to_string(),
                input_kind: self.input_kind.clone(),
                input_layout: m.input_layout,
                inputs: self.inputs.clone(),
                actuators: self.actuators.clone(),
                limits: m.limits[..(m.n_actuators as usize).min(wire::CAPACITY)].to_vec(),
            };
            self.write("schema", &m.header, &r)?;
            n += 1;
        }
        macro_rules! drain {
            ($chan:ident, $name:literal, |$m:ident| $rec:expr) => {{
                let mut got = Vec::new();
                if let Some(s) = &self.$chan.sub {
                    while let Ok(Some(m)) = s.receive() {
                        got.push(*m);
                    }
                }
                for $m in got {
                    let r = $rec;
                    self.write($name, &$m.header, &r)?;
                    n += 1;
                }
            }};
        }
        drain!(input, "input", |m| InputRecord {
            header: (&m.header).into(),
            kind: wire::input_kind_from_code(m.kind)
                .map(wire::input_kind_name)
                .unwrap_or("unknown")
                .to_string(),
            name: self.inputs.clone(),
            value: values(&m.values),
        });
        drain!(command, "command", |m| CommandRecord {
            header: (&m.header).into(),
            input_seq: m.input_seq,
            input_stamp_ns: m.input_stamp_ns,
            mode: Mode::from_code(m.mode)
                .map_or("unknown", Mode::name)
                .to_string(),
            name: self.actuators.clone(),
            position: values(&m.values),
        });
        drain!(posture, "posture", |m| PostureRecord {
            header: (&m.header).into(),
            input_seq: m.input_seq,
            name: self.posture_names.clone(),
            position: values(&m.values),
            tracking_error: finite(m.tracking_error),
        });
        drain!(state, "state", |m| StateRecord {
            header: (&m.header).into(),
            command_seq: m.command_seq,
            command_stale: m.command_stale == 1,
            name: self.actuators.clone(),
            position: values(&m.position),
            velocity: values(&m.velocity),
            joints: values(&m.joints),
            effort: values(&m.effort),
            contact: m.contact,
        });
        drain!(status, "status", |m| StatusRecord {
            header: (&m.header).into(),
            mode: Mode::from_code(m.mode)
                .map_or("unknown", Mode::name)
                .to_string(),
            heap_checked: m.heap_checked == 1,
            counters: counters(&m.counters),
            tracking_error: finite(m.tracking_error),
        });
        Ok(n)
    }

    /// The counts so far.
    pub fn report(&self) -> &RecordReport {
        &self.report
    }

    /// Drains what is left, writes the `synhand` metadata (hand id, counts, missed), finishes
    /// the file and renames it into place.
    pub fn finish(mut self) -> Result<RecordReport, RuntimeError> {
        self.poll()?;
        let mut meta = BTreeMap::new();
        meta.insert("hand_id".to_string(), self.hand_id.clone());
        for c in CHANNELS {
            meta.insert(
                format!("messages.{c}"),
                self.report
                    .messages
                    .get(c)
                    .copied()
                    .unwrap_or(0)
                    .to_string(),
            );
            meta.insert(
                format!("missed.{c}"),
                self.report.missed.get(c).copied().unwrap_or(0).to_string(),
            );
            meta.insert(
                format!("before_start.{c}"),
                self.report
                    .before_start
                    .get(c)
                    .copied()
                    .unwrap_or(0)
                    .to_string(),
            );
        }
        let mut writer = self
            .writer
            .take()
            .ok_or_else(|| RuntimeError::Other("the recording is finished".into()))?;
        writer
            .write_metadata(&Metadata {
                name: "synhand".into(),
                metadata: meta,
            })
            .map_err(mcap_err(&self.tmp))?;
        writer.finish().map_err(mcap_err(&self.tmp))?;
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| RuntimeError::Other(format!("{}: {e}", self.tmp.display())))?;
        file.sync_all()
            .map_err(|e| RuntimeError::Other(format!("{}: {e}", self.tmp.display())))?;
        std::fs::rename(&self.tmp, &self.path)
            .map_err(|e| RuntimeError::Other(format!("{}: {e}", self.path.display())))?;
        Ok(std::mem::take(&mut self.report))
    }

    /// Records until `stop()`, polling every `period`; then finishes.
    pub fn run(
        mut self,
        period: Duration,
        stop: impl Fn() -> bool,
    ) -> Result<RecordReport, RuntimeError> {
        while !stop() {
            if self.poll()? == 0 {
                std::thread::sleep(period);
            }
        }
        self.finish()
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        // An unfinished recording leaves no partial file behind (finish renames it first).
        if let Some(mut w) = self.writer.take() {
            let _ = w.finish();
        }
        let _ = std::fs::remove_file(&self.tmp);
    }
}
