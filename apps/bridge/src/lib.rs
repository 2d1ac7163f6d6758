//! # synhand-bridge
//!
//! `synhand bridge zenoh <config> --side node|remote`: one hand's services carried between the
//! local iceoryx2 bus and [Zenoh](https://zenoh.io) key expressions `synhand/<hand_id>/<service>`,
//! so that a glove computer and a robot computer run one pipeline. Each machine runs a bridge:
//!
//! | service | `--side node` (runs the node and the hand) | `--side remote` (runs `send`, monitors) |
//! |---|---|---|
//! | input | Zenoh → bus | bus → Zenoh |
//! | command, posture, status, schema | bus → Zenoh | Zenoh → bus |
//! | state | bus → Zenoh | Zenoh → bus |
//!
//! A message crosses as its wire struct's bytes (the same header: hand and layout hashes, the
//! publisher's sequence number and stamp), with the service's layout attributes as the Zenoh
//! attachment (`hand=..;layout=..;len=..;kind=..`). The receiving bridge opens its local service
//! with that layout: where a local process already holds the service with another layout, the
//! message is refused and the refusal names both (`rejected_layout`). A payload of the wrong
//! size, or one whose header names another hand or layout than its attachment, is refused
//! (`rejected_malformed`); an input with a value that is not finite or with another length than
//! its layout says is refused before the node sees it (`rejected_not_finite`,
//! `rejected_length`). Both machines must store numbers alike (little-endian: x86-64, AArch64).
//!
//! The remote side learns the node's input layout from the schema it imports, and offers the
//! input service locally with it, so `synhand send` there connects as it would to a node.
//! When a bridge stops, the node sees no input and goes stale as configured (`on_stale`).

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use synhand_core::runtime::{ZenohMode, ZenohSettings};
use synhand_core::wire::{self, Layout, Services};
use synhand_core::Config;
use synhand_runtime::RuntimeError;
use zenoh::Wait;

/// Which machine a bridge serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The machine that runs the node (and the hand).
    Node,
    /// A machine that sends inputs or watches.
    Remote,
}

/// Plain-old-data wire messages: `repr(C)`, no padding, every bit pattern valid (integers,
/// floats and byte arrays only), so a message is its bytes.
///
/// # Safety
/// Implement only for such types.
unsafe trait Pod: Copy + std::fmt::Debug + ZeroCopySend + 'static {
    fn header(&self) -> &wire::Header;
    /// The values whose length must match the layout, and be finite, where checked.
    fn checked_values(&self) -> Option<&wire::Values> {
        None
    }
    /// Whether the header's layout is the service's (the status and the schema carry the
    /// command's).
    fn header_has_service_layout() -> bool {
        true
    }
}
// SAFETY: each is repr(C) of u64, u32, f64 and u8 arrays laid out without padding (see
// synhand_core::wire).
unsafe impl Pod for wire::Input {
    fn header(&self) -> &wire::Header {
        &self.header
    }
    fn checked_values(&self) -> Option<&wire::Values> {
        Some(&self.values)
    }
}
// SAFETY: as above.
unsafe impl Pod for wire::Command {
    fn header(&self) -> &wire::Header {
        &self.header
    }
}
// SAFETY: as above.
unsafe impl Pod for wire::Posture {
    fn header(&self) -> &wire::Header {
        &self.header
    }
}
// SAFETY: as above.
unsafe impl Pod for wire::JointState {
    fn header(&self) -> &wire::Header {
        &self.header
    }
}
// SAFETY: as above.
unsafe impl Pod for wire::Status {
    fn header(&self) -> &wire::Header {
        &self.header
    }
    fn header_has_service_layout() -> bool {
        false
    }
}
// SAFETY: as above.
unsafe impl Pod for wire::Schema {
    fn header(&self) -> &wire::Header {
        &self.header
    }
    fn header_has_service_layout() -> bool {
        false
    }
}

fn bytes_of<T: Pod>(v: &T) -> &[u8] {
    // SAFETY: T is Pod: its bytes are all initialised.
    unsafe { std::slice::from_raw_parts((v as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
}

fn from_bytes<T: Pod>(b: &[u8]) -> Option<T> {
    (b.len() == std::mem::size_of::<T>()).then(|| {
        // SAFETY: the length is T's and every bit pattern is a valid T (Pod).
        unsafe { std::ptr::read_unaligned(b.as_ptr().cast::<T>()) }
    })
}

/// A layout as the attachment carries it.
pub fn layout_attachment(l: &Layout) -> String {
    format!(
        "hand={};layout={:016x};len={};kind={}",
        l.hand_id,
        l.hash,
        l.len,
        l.kind.unwrap_or("")
    )
}

/// The layout an attachment carries.
pub fn parse_layout(s: &str) -> Option<Layout> {
    let mut m = BTreeMap::new();
    for part in s.split(';') {
        let (k, v) = part.split_once('=')?;
        m.insert(k, v);
    }
    Some(Layout {
        hand_id: m.get("hand")?.to_string(),
        hash: u64::from_str_radix(m.get("layout")?, 16).ok()?,
        len: m.get("len")?.parse().ok()?,
        kind: m
            .get("kind")
            .filter(|k| !k.is_empty())
            .and_then(|k| wire::input_kind_from_name(k))
            .map(wire::input_kind_name),
    })
}

/// What a bridge has carried and refused.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct BridgeCounters {
    /// Messages carried from the bus to Zenoh, per service.
    pub exported: BTreeMap<String, u64>,
    /// Messages carried from Zenoh to the bus, per service.
    pub imported: BTreeMap<String, u64>,
    pub rejected_malformed: u64,
    pub rejected_layout: u64,
    pub rejected_length: u64,
    pub rejected_not_finite: u64,
}

type Iox = Node<ipc::Service>;

struct Export<T: Pod> {
    name: &'static str,
    service: String,
    qos: wire::Qos,
    sub: Option<(Subscriber<ipc::Service, T, ()>, String)>,
    publisher: zenoh::pubsub::Publisher<'static>,
}

impl<T: Pod> Export<T> {
    fn poll(
        &mut self,
        iox: &Iox,
        connect: bool,
        c: &mut BridgeCounters,
    ) -> Result<usize, RuntimeError> {
        if self.sub.is_none() && connect {
            if let Some((f, layout)) = wire::open_existing::<T>(iox, &self.service, self.qos)? {
                let s = f
                    .subscriber_builder()
                    .buffer_size(self.qos.buffer)
                    .create()
                    .map_err(|e| RuntimeError::Ipc(wire::explain(&e)))?;
                self.sub = Some((s, layout_attachment(&layout)));
            }
        }
        let Some((sub, attachment)) = &self.sub else {
            return Ok(0);
        };
        let mut n = 0;
        while let Ok(Some(m)) = sub.receive() {
            self.publisher
                .put(bytes_of(&*m).to_vec())
                .attachment(attachment.as_bytes().to_vec())
                .wait()
                .map_err(|e| RuntimeError::Other(format!("zenoh put on {}: {e}", self.name)))?;
            *c.exported.entry(self.name.to_string()).or_insert(0) += 1;
            n += 1;
        }
        Ok(n)
    }
}

struct Import<T: Pod> {
    name: &'static str,
    service: String,
    qos: wire::Qos,
    subscriber:
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    port: Option<(Publisher<ipc::Service, T, ()>, Layout)>,
    /// For the input: the node's wake-up event.
    notifier: Option<iceoryx2::port::notifier::Notifier<ipc::Service>>,
    event: Option<String>,
}

impl<T: Pod> Import<T> {
    fn poll(
        &mut self,
        iox: &Iox,
        c: &mut BridgeCounters,
        refusal: &mut Option<String>,
    ) -> Result<Vec<T>, RuntimeError> {
        let mut got = Vec::new();
        while let Ok(Some(s)) = self.subscriber.try_recv() {
            let layout = s.attachment().and_then(|a| {
                std::str::from_utf8(&a.to_bytes())
                    .ok()
                    .and_then(parse_layout)
            });
            let msg = from_bytes::<T>(&s.payload().to_bytes());
            let (Some(layout), Some(msg)) = (layout, msg) else {
                c.rejected_malformed += 1;
                *refusal = Some(format!(
                    "{}: a payload of {} bytes ({} expected) or without its layout attachment",
                    s.key_expr(),
                    s.payload().len(),
                    std::mem::size_of::<T>()
                ));
                continue;
            };
            let h = msg.header();
            if h.hand != wire::hash_name(&layout.hand_id)
                || (T::header_has_service_layout() && h.layout != layout.hash)
            {
                c.rejected_malformed += 1;
                *refusal = Some(format!(
                    "{}: the message's header names another hand or layout than its attachment",
                    s.key_expr()
                ));
                continue;
            }
            if let Some(v) = msg.checked_values() {
                match v.get() {
                    Some(v) if v.len() != layout.len => {
                        c.rejected_length += 1;
                        continue;
                    }
                    None => {
                        c.rejected_length += 1;
                        continue;
                    }
                    Some(v) if v.iter().any(|x| !x.is_finite()) => {
                        c.rejected_not_finite += 1;
                        continue;
                    }
                    _ => {}
                }
            }
            if self.port.as_ref().is_none_or(|(_, l)| *l != layout) {
                match wire::open_service::<T>(iox, &self.service, &layout, self.qos) {
                    Ok(f) => {
                        let p = f
                            .publisher_builder()
                            .create()
                            .map_err(|e| RuntimeError::Ipc(wire::explain(&e)))?;
                        self.port = Some((p, layout.clone()));
                    }
                    Err(e @ wire::WireError::Mismatch { .. }) => {
                        c.rejected_layout += 1;
                        *refusal = Some(format!(
                            "{} from Zenoh ({}) refused here: {e}",
                            self.name,
                            layout_attachment(&layout)
                        ));
                        continue;
                    }
                    Err(e) => return Err(e.into()),
                }
                if let Some(ev) = &self.event {
                    self.notifier = Some(
                        wire::open_event(iox, ev)?
                            .notifier_builder()
                            .create()
                            .map_err(|e| RuntimeError::Ipc(wire::explain(&e)))?,
                    );
                }
            }
            let (p, _) = self.port.as_ref().expect("opened above");
            p.send_copy(msg)
                .map_err(|e| RuntimeError::Ipc(wire::explain(&e)))?;
            if let Some(n) = &self.notifier {
                let _ = n.notify();
            }
            *c.imported.entry(self.name.to_string()).or_insert(0) += 1;
            got.push(msg);
        }
        Ok(got)
    }
}

/// The Zenoh configuration of `[zenoh]` (its file first, then its fields).
pub fn zenoh_config(config: &Config) -> Result<zenoh::Config, RuntimeError> {
    let z: &ZenohSettings = &config.zenoh;
    let bad = |m: String| RuntimeError::Other(format!("[zenoh]: {m}"));
    let mut c = match &z.config_file {
        Some(f) => {
            let dir = config.file().parent().unwrap_or(std::path::Path::new("."));
            let path = dir.join(f);
            zenoh::Config::from_file(&path)
                .map_err(|e| bad(format!("config_file {}: {e}", path.display())))?
        }
        None => zenoh::Config::default(),
    };
    let set = |c: &mut zenoh::Config, k: &str, v: String| {
        c.insert_json5(k, &v)
            .map_err(|e| bad(format!("{k} = {v}: {e}")))
    };
    if let Some(m) = z.mode {
        let m = match m {
            ZenohMode::Peer => "peer",
            ZenohMode::Client => "client",
        };
        set(&mut c, "mode", format!("\"{m}\""))?;
    }
    if !z.listen.is_empty() {
        set(
            &mut c,
            "listen/endpoints",
            serde_json::to_string(&z.listen).unwrap_or_default(),
        )?;
    }
    if !z.connect.is_empty() {
        set(
            &mut c,
            "connect/endpoints",
            serde_json::to_string(&z.connect).unwrap_or_default(),
        )?;
    }
    let multicast = z.multicast_scouting.unwrap_or(false);
    set(&mut c, "scouting/multicast/enabled", multicast.to_string())?;
    Ok(c)
}

/// A bridge of one hand (see the crate docs).
pub struct ZenohBridge {
    iox: Iox,
    hand_id: String,
    services: Services,
    _session: zenoh::Session,
    side: Side,
    ex_input: Option<Export<wire::Input>>,
    ex_command: Option<Export<wire::Command>>,
    ex_posture: Option<Export<wire::Posture>>,
    ex_state: Option<Export<wire::JointState>>,
    ex_status: Option<Export<wire::Status>>,
    ex_schema: Option<Export<wire::Schema>>,
    im_input: Option<Import<wire::Input>>,
    im_command: Option<Import<wire::Command>>,
    im_posture: Option<Import<wire::Posture>>,
    im_state: Option<Import<wire::JointState>>,
    im_status: Option<Import<wire::Status>>,
    im_schema: Option<Import<wire::Schema>>,
    /// The remote side's local input service, made from the imported schema.
    offered_input: Option<(
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<
            ipc::Service,
            wire::Input,
            (),
        >,
        Layout,
    )>,
    last_connect: Option<Instant>,
    pub counters: BridgeCounters,
    /// The last refusal, for the supervisor's messages.
    pub last_refusal: Option<String>,
}

/// The key of a service: `synhand/<hand_id>/<service>`.
pub fn key(hand_id: &str, service: &str) -> String {
    format!("synhand/{hand_id}/{service}")
}

impl ZenohBridge {
    pub fn new(config: &Config, side: Side) -> Result<Self, RuntimeError> {
        let hand_id = synhand_runtime::hand_id(config);
        let services = Services::new(&config.runtime, &hand_id);
        let session = zenoh::open(zenoh_config(config)?)
            .wait()
            .map_err(|e| RuntimeError::Other(format!("cannot open the Zenoh session: {e}")))?;
        let iox = synhand_runtime::iox_node("synhand-bridge", &hand_id)?;
        let zerr = |e: zenoh::Error| RuntimeError::Other(format!("zenoh: {e}"));
        macro_rules! export {
            ($name:literal, $svc:expr, $qos:expr) => {
                Some(Export {
                    name: $name,
                    service: $svc.clone(),
                    qos: $qos,
                    sub: None,
                    publisher: session
                        .declare_publisher(key(&hand_id, $name))
                        .wait()
                        .map_err(zerr)?,
                })
            };
        }
        macro_rules! import {
            ($name:literal, $svc:expr, $qos:expr, $event:expr) => {
                Some(Import {
                    name: $name,
                    service: $svc.clone(),
                    qos: $qos,
                    subscriber: session
                        .declare_subscriber(key(&hand_id, $name))
                        .wait()
                        .map_err(zerr)?,
                    port: None,
                    notifier: None,
                    event: $event,
                })
            };
        }
        let s = &services;
        let node = side == Side::Node;
        let mut b = Self {
            ex_input: None,
            ex_command: None,
            ex_posture: None,
            ex_state: None,
            ex_status: None,
            ex_schema: None,
            im_input: None,
            im_command: None,
            im_posture: None,
            im_state: None,
            im_status: None,
            im_schema: None,
            offered_input: None,
            iox,
            hand_id: hand_id.clone(),
            services: services.clone(),
            _session: session.clone(),
            side,
            last_connect: None,
            counters: BridgeCounters::default(),
            last_refusal: None,
        };
        if node {
            b.im_input = import!(
                "input",
                s.input,
                wire::INPUT_QOS,
                Some(s.input_event.clone())
            );
            b.ex_command = export!("command", s.command, wire::COMMAND_QOS);
            b.ex_posture = export!("posture", s.posture, wire::MONITOR_QOS);
            b.ex_state = export!("state", s.state, wire::MONITOR_QOS);
            b.ex_status = export!("status", s.status, wire::MONITOR_QOS);
            b.ex_schema = export!("schema", s.schema, wire::SCHEMA_QOS);
        } else {
            b.ex_input = export!("input", s.input, wire::INPUT_QOS);
            b.im_command = import!("command", s.command, wire::COMMAND_QOS, None);
            b.im_posture = import!("posture", s.posture, wire::MONITOR_QOS, None);
            b.im_state = import!("state", s.state, wire::MONITOR_QOS, None);
            b.im_status = import!("status", s.status, wire::MONITOR_QOS, None);
            b.im_schema = import!("schema", s.schema, wire::SCHEMA_QOS, None);
        }
        Ok(b)
    }

    pub fn side(&self) -> Side {
        self.side
    }
    pub fn hand_id(&self) -> &str {
        &self.hand_id
    }

    /// One round: everything waiting on either side is carried across. Returns how many
    /// messages moved.
    pub fn poll(&mut self) -> Result<usize, RuntimeError> {
        let connect = self
            .last_connect
            .is_none_or(|t| t.elapsed() > Duration::from_millis(50));
        if connect {
            self.last_connect = Some(Instant::now());
        }
        let c = &mut self.counters;
        let iox = &self.iox;
        let mut n = 0;
        macro_rules! ex {
            ($f:ident) => {
                if let Some(e) = self.$f.as_mut() {
                    n += e.poll(iox, connect, c)?;
                }
            };
        }
        ex!(ex_command);
        ex!(ex_posture);
        ex!(ex_state);
        ex!(ex_status);
        ex!(ex_schema);
        ex!(ex_input);
        macro_rules! im {
            ($f:ident) => {
                match self.$f.as_mut() {
                    Some(i) => i.poll(iox, c, &mut self.last_refusal)?,
                    None => Vec::new(),
                }
            };
        }
        n += im!(im_input).len();
        n += im!(im_command).len();
        n += im!(im_posture).len();
        n += im!(im_state).len();
        n += im!(im_status).len();
        let schemas = im!(im_schema);
        n += schemas.len();
        // The remote side offers the node's input service locally, with the node's layout.
        if let Some(s) = schemas.last() {
            let layout = Layout {
                hand_id: self.hand_id.clone(),
                hash: s.input_layout,
                len: s.n_inputs as usize,
                kind: wire::input_kind_from_code(s.input_kind).map(wire::input_kind_name),
            };
            if self
                .offered_input
                .as_ref()
                .is_none_or(|(_, l)| *l != layout)
            {
                match wire::open_service::<wire::Input>(
                    &self.iox,
                    &self.services.input,
                    &layout,
                    wire::INPUT_QOS,
                ) {
                    Ok(f) => {
                        wire::open_event(&self.iox, &self.services.input_event)?;
                        self.offered_input = Some((f, layout));
                        if let Some(e) = self.ex_input.as_mut() {
                            e.sub = None; // reconnect with the new layout
                        }
                    }
                    Err(e @ wire::WireError::Mismatch { .. }) => {
                        self.counters.rejected_layout += 1;
                        self.last_refusal = Some(format!(
                            "the node's input ({}) cannot be offered here: {e}",
                            layout_attachment(&layout)
                        ));
                    }
                    Err(e) => return Err(e.into()),
                }
            }
        }
        Ok(n)
    }

    /// Bridges until `stop()`.
    pub fn run(&mut self, stop: impl Fn() -> bool) -> Result<BridgeCounters, RuntimeError> {
        while !stop() {
            if self.poll()? == 0 {
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        Ok(self.counters.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_cross_in_the_attachment() {
        let l = Layout::new("allegro", &["z1", "z2"])
            .with_kind(synhand_core::InputKind::SynergyCoordinates);
        assert_eq!(parse_layout(&layout_attachment(&l)), Some(l.clone()));
        let m = Layout::new("allegro", &["a", "b", "c"]);
        assert_eq!(parse_layout(&layout_attachment(&m)), Some(m));
        assert_eq!(parse_layout("hand=x;layout=zz;len=1;kind="), None);
    }

    #[test]
    fn a_message_is_its_bytes() {
        let mut c = wire::Command::default();
        c.header.seq = 7;
        c.values.set(&[0.5, -1.0]).unwrap();
        let b = bytes_of(&c).to_vec();
        assert_eq!(b.len(), std::mem::size_of::<wire::Command>());
        assert_eq!(from_bytes::<wire::Command>(&b), Some(c));
        assert_eq!(from_bytes::<wire::Command>(&b[1..]), None);
    }
}
