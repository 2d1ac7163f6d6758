//! Replaying an MCAP recording ([`crate::record`]) onto the bus at its original rate.
//!
//! Each recorded channel is published again on the service it was recorded from (its channel
//! metadata names it), opened with the recorded layout, so the layout checks of the processes
//! listening apply as they did live. Messages keep their recorded sequence numbers and are
//! stamped anew when sent (a node measures latency and staleness from the stamps), paced by
//! the recorded publish times (`speed` 2 plays twice as fast). Inputs also wake a blocking node,
//! as `synhand send` does.

use crate::record::{
    CommandRecord, InputRecord, PostureRecord, SchemaRecord, StateRecord, StatusRecord,
};
use crate::{ipc, RuntimeError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};
use synhand_core::wire::{self, Layout, Mode, Values};

/// What to replay.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    /// Only these channels (`input`, `command`, `posture`, `state`, `status`, `schema`); all
    /// when `None`.
    pub only: Option<Vec<String>>,
    /// Playback speed (1: as recorded).
    pub speed: f64,
}

/// What a replay did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct ReplayReport {
    /// Messages published, per channel.
    pub published: BTreeMap<String, u64>,
    pub seconds: f64,
}

enum Port {
    Input(
        Publisher<ipc::Service, wire::Input, ()>,
        Option<Box<Notifier<ipc::Service>>>,
    ),
    Command(Publisher<ipc::Service, wire::Command, ()>),
    Posture(Publisher<ipc::Service, wire::Posture, ()>),
    State(Publisher<ipc::Service, wire::JointState, ()>),
    Status(Publisher<ipc::Service, wire::Status, ()>),
    Schema(Publisher<ipc::Service, wire::Schema, ()>),
}

fn other(path: &Path) -> impl Fn(String) -> RuntimeError + '_ {
    move |m| RuntimeError::Other(format!("{}: {m}", path.display()))
}

fn layout_of(meta: &BTreeMap<String, String>) -> Option<Layout> {
    Some(Layout {
        hand_id: meta.get("synhand.hand")?.clone(),
        hash: u64::from_str_radix(meta.get("synhand.layout")?, 16).ok()?,
        len: meta.get("synhand.len")?.parse().ok()?,
        kind: meta
            .get("synhand.kind")
            .and_then(|k| wire::input_kind_from_name(k))
            .map(wire::input_kind_name),
    })
}

fn vals(v: &[f64]) -> Result<Values, RuntimeError> {
    Ok(Values::from_slice(v)?)
}

fn mode(name: &str) -> u32 {
    (1..=5)
        .find(|&c| Mode::from_code(c).is_some_and(|m| m.name() == name))
        .unwrap_or(0)
}

fn counters(c: &BTreeMap<String, u64>) -> wire::Counters {
    let g = |k: &str| c.get(k).copied().unwrap_or(0);
    wire::Counters {
        steps: g("steps"),
        inputs_accepted: g("inputs_accepted"),
        inputs_missed: g("inputs_missed"),
        rejected_not_finite: g("rejected_not_finite"),
        rejected_length: g("rejected_length"),
        rejected_range: g("rejected_range"),
        rejected_foreign: g("rejected_foreign"),
        step_errors: g("step_errors"),
        stale_events: g("stale_events"),
        dead_peers: g("dead_peers"),
        max_step_ns: g("max_step_ns"),
        last_input_seq: g("last_input_seq"),
        heap_allocations: g("heap_allocations"),
        holds: g("holds"),
        held_fingers: g("held_fingers"),
    }
}

/// Replays `path` until it ends or `stop()`.
pub fn replay(
    path: &Path,
    opts: &ReplayOptions,
    stop: impl Fn() -> bool,
) -> Result<ReplayReport, RuntimeError> {
    let err = other(path);
    if !(opts.speed.is_finite() && opts.speed > 0.0) {
        return Err(err(format!(
            "speed {}: expected a positive number",
            opts.speed
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| err(e.to_string()))?;
    let mut messages = Vec::new();
    for m in stream {
        let m = m.map_err(|e| err(format!("not a readable MCAP recording: {e}")))?;
        let kind = m.channel.topic.rsplit('/').next().unwrap_or("").to_string();
        if !crate::record::CHANNELS.contains(&kind.as_str()) {
            continue;
        }
        if opts.only.as_ref().is_some_and(|o| !o.contains(&kind)) {
            continue;
        }
        messages.push(m);
    }
    messages.sort_by_key(|m| m.publish_time);
    let hand = messages
        .first()
        .and_then(|m| m.channel.metadata.get("synhand.hand").cloned())
        .unwrap_or_else(|| "replay".into());
    let iox = crate::iox_node("synhand-replay", &hand)?;
    let mut ports: BTreeMap<u16, Port> = BTreeMap::new();
    let mut report = ReplayReport::default();
    let t0 = Instant::now();
    let p0 = messages.first().map_or(0, |m| m.publish_time);
    for m in &messages {
        if stop() {
            break;
        }
        let kind = m.channel.topic.rsplit('/').next().unwrap_or("");
        if let std::collections::btree_map::Entry::Vacant(slot) = ports.entry(m.channel.id) {
            let meta = &m.channel.metadata;
            let service = meta
                .get("synhand.service")
                .ok_or_else(|| err(format!("channel {} names no service", m.channel.topic)))?;
            let layout = layout_of(meta).ok_or_else(|| {
                err(format!(
                    "channel {} has no layout attributes",
                    m.channel.topic
                ))
            })?;
            let port = match kind {
                "input" => {
                    let p = crate::publisher(&iox, service, &layout, wire::INPUT_QOS)?;
                    let n = match meta.get("synhand.event") {
                        Some(e) => Some(Box::new(
                            wire::open_event(&iox, e)?
                                .notifier_builder()
                                .create()
                                .map_err(ipc("input notifier"))?,
                        )),
                        None => None,
                    };
                    Port::Input(p, n)
                }
                "command" => {
                    Port::Command(crate::publisher(&iox, service, &layout, wire::COMMAND_QOS)?)
                }
                "posture" => {
                    Port::Posture(crate::publisher(&iox, service, &layout, wire::MONITOR_QOS)?)
                }
                "state" => {
                    Port::State(crate::publisher(&iox, service, &layout, wire::MONITOR_QOS)?)
                }
                "status" => {
                    Port::Status(crate::publisher(&iox, service, &layout, wire::MONITOR_QOS)?)
                }
                _ => Port::Schema(crate::publisher(&iox, service, &layout, wire::SCHEMA_QOS)?),
            };
            slot.insert(port);
        }
        let due = Duration::from_nanos(((m.publish_time - p0) as f64 / opts.speed) as u64);
        while t0.elapsed() < due {
            if stop() {
                break;
            }
            let left = due.saturating_sub(t0.elapsed());
            std::thread::sleep(left.min(Duration::from_millis(5)));
        }
        let bad =
            |e: serde_json::Error| err(format!("{}: message {}: {e}", m.channel.topic, m.sequence));
        let now = wire::monotonic_ns();
        let send_err = ipc("replay publish");
        match ports.get_mut(&m.channel.id).expect("inserted above") {
            Port::Input(p, n) => {
                let r: InputRecord = serde_json::from_slice(&m.data).map_err(bad)?;
                let mut h = r.header.wire_header();
                h.stamp_ns = now;
                let msg = wire::Input {
                    header: h,
                    kind: wire::input_kind_from_name(&r.kind).map_or(0, wire::input_kind_code),
                    reserved: 0,
                    values: vals(&r.value)?,
                };
                p.send_copy(msg).map_err(send_err)?;
                if let Some(n) = n {
                    let _ = n.notify();
                }
            }
            Port::Command(p) => {
                let r: CommandRecord = serde_json::from_slice(&m.data).map_err(bad)?;
                let mut h = r.header.wire_header();
                h.stamp_ns = now;
                p.send_copy(wire::Command {
                    header: h,
                    input_seq: r.input_seq,
                    input_stamp_ns: r.input_stamp_ns,
                    mode: mode(&r.mode),
                    reserved: 0,
                    values: vals(&r.position)?,
                })
                .map_err(send_err)?;
            }
            Port::Posture(p) => {
                let r: PostureRecord = serde_json::from_slice(&m.data).map_err(bad)?;
                let mut h = r.header.wire_header();
                h.stamp_ns = now;
                p.send_copy(wire::Posture {
                    header: h,
                    input_seq: r.input_seq,
                    values: vals(&r.position)?,
                    tracking_error: r.tracking_error.unwrap_or(f64::NAN),
                })
                .map_err(send_err)?;
            }
            Port::State(p) => {
                let r: StateRecord = serde_json::from_slice(&m.data).map_err(bad)?;
                let mut h = r.header.wire_header();
                h.stamp_ns = now;
                p.send_copy(wire::JointState {
                    header: h,
                    command_seq: r.command_seq,
                    command_stale: r.command_stale as u32,
                    reserved: 0,
                    position: vals(&r.position)?,
                    velocity: vals(&r.velocity)?,
                    joints: vals(&r.joints)?,
                    effort: vals(&r.effort)?,
                    contact: r.contact,
                })
                .map_err(send_err)?;
            }
            Port::Status(p) => {
                let r: StatusRecord = serde_json::from_slice(&m.data).map_err(bad)?;
                let mut h = r.header.wire_header();
                h.stamp_ns = now;
                p.send_copy(wire::Status {
                    header: h,
                    mode: mode(&r.mode),
                    heap_checked: r.heap_checked as u32,
                    counters: counters(&r.counters),
                    tracking_error: r.tracking_error.unwrap_or(f64::NAN),
                })
                .map_err(send_err)?;
            }
            Port::Schema(p) => {
                let r: SchemaRecord = serde_json::from_slice(&m.data).map_err(bad)?;
                let mut s = wire::Schema {
                    header: r.header.wire_header(),
                    hand_id: wire::name(&r.hand_id),
                    target_hand: wire::name(&r.target_hand),
                    input_kind: wire::input_kind_from_name(&r.input_kind)
                        .map_or(0, wire::input_kind_code),
                    n_inputs: r.inputs.len().min(wire::CAPACITY) as u32,
                    n_actuators: r.actuators.len().min(wire::CAPACITY) as u32,
                    reserved: 0,
                    input_layout: r.input_layout,
                    inputs: [[0; wire::NAME_LEN]; wire::CAPACITY],
                    actuators: [[0; wire::NAME_LEN]; wire::CAPACITY],
                    limits: [[0.0; 2]; wire::CAPACITY],
                };
                for (i, n) in r.inputs.iter().take(wire::CAPACITY).enumerate() {
                    s.inputs[i] = wire::name(n);
                }
                for (i, n) in r.actuators.iter().take(wire::CAPACITY).enumerate() {
                    s.actuators[i] = wire::name(n);
                }
                for (i, l) in r.limits.iter().take(wire::CAPACITY).enumerate() {
                    s.limits[i] = *l;
                }
                p.send_copy(s).map_err(send_err)?;
            }
        }
        *report.published.entry(kind.to_string()).or_insert(0) += 1;
    }
    report.seconds = t0.elapsed().as_secs_f64();
    Ok(report)
}
