//! `synhand send`: publishes inputs to a node, from a CSV file, from stdin, or from a sine or
//! ramp generator.
//!
//! The sender learns what the node expects from the input service's attributes (hand id, layout
//! hash, number of values, input kind), so it needs only the config's `[runtime]` section, and
//! it waits for the node to come up. CSV rows are one input each, comma-separated, in the
//! node's input order; a first row of names is checked against the node's schema. Values are in
//! the source's own units (synergy coordinates are unitless; angles in radians).
//!
//! By default the sender refuses a row of the wrong length or with a value that is not finite,
//! naming the line. `--unchecked` sends such rows anyway: the node is the safety boundary, and
//! this is how its defences are tested.

use crate::{ipc, RuntimeError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use synhand_core::wire::{self, Header, Input, Layout, Services};
use synhand_core::Config;

/// Where the inputs come from.
#[derive(Debug, Clone)]
pub enum SignalSource {
    /// One input per row.
    Csv(PathBuf),
    /// One input per line of stdin, sent as it is read.
    Stdin,
    /// A recording of hand landmarks for a `keypoints` node: a CSV whose header names the
    /// landmark columns (`wrist_x`, ..., in any order; the node's names, so a MediaPipe-order file
    /// feeds a MANO-order node) and optionally `t` (seconds: the rows are sent at their recorded
    /// times instead of `--rate`); without a header, one value per input (63, or 70 with a
    /// wrist pose) per row in the node's order.
    Keypoints(PathBuf),
    /// `amplitude · sin(2π f t)` on one component (or all).
    Sine {
        amplitude: f64,
        frequency_hz: f64,
        component: Option<usize>,
    },
    /// From `from` to `to` in `seconds`, then held; on one component (or all).
    Ramp {
        from: f64,
        to: f64,
        seconds: f64,
        component: Option<usize>,
    },
}

/// How to send.
#[derive(Debug, Clone)]
pub struct SendOptions {
    pub source: SignalSource,
    pub rate_hz: f64,
    /// How long a generator runs (default 10 s for a sine, the ramp's length plus 0.5 s for a
    /// ramp); ignored for CSV and stdin.
    pub duration_s: Option<f64>,
    /// How long to wait for the node's input service.
    pub wait_s: f64,
    /// Send rows of the wrong length or with non-finite values.
    pub unchecked: bool,
}

/// A connected sender.
pub struct Sender {
    publisher: Publisher<ipc::Service, Input, ()>,
    notifier: Notifier<ipc::Service>,
    _iox: Node<ipc::Service>,
    layout: Layout,
    header: Header,
    kind: u32,
    msg: Input,
    names: Option<Vec<String>>,
    /// Marks this sender present: if it crashes, the node's supervisor reports it.
    _peer: crate::presence::Peer,
}

impl Sender {
    /// Connects to the node a config describes, waiting up to `wait` for its input service.
    pub fn connect(config: &Config, wait: Duration) -> Result<Self, RuntimeError> {
        let hand_id = crate::hand_id(config);
        let services = Services::new(&config.runtime, &hand_id);
        let peer = crate::presence::Peer::join(&config.runtime.prefix, &hand_id, "synhand send")?;
        let iox = crate::iox_node("synhand-send", &hand_id)?;
        let t0 = Instant::now();
        let (factory, layout) = loop {
            if let Some(found) =
                wire::open_existing::<Input>(&iox, &services.input, wire::INPUT_QOS)?
            {
                break found;
            }
            if t0.elapsed() > wait || crate::signals::stop_requested() {
                return Err(RuntimeError::Other(format!(
                    "no node serves '{}' (waited {:.1} s): is `synhand run` running with this config?",
                    services.input,
                    wait.as_secs_f64()
                )));
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let kind = layout
            .kind
            .and_then(wire::input_kind_from_name)
            .map(wire::input_kind_code)
            .unwrap_or(0);
        let publisher = factory
            .publisher_builder()
            .create()
            .map_err(ipc("input publisher"))?;
        let notifier = wire::open_event(&iox, &services.input_event)?
            .notifier_builder()
            .create()
            .map_err(ipc("input notifier"))?;
        // The names, if the node's schema says them within a second: the node creates its
        // input service before its schema service and publishes the schema at activation (and
        // again at its status rate), so a sender that found the input may wait a moment.
        let mut names = None;
        let t0 = Instant::now();
        let mut sub = None;
        while t0.elapsed() < Duration::from_secs(1) {
            if sub.is_none() {
                if let Some((f, _)) =
                    wire::open_existing::<wire::Schema>(&iox, &services.schema, wire::SCHEMA_QOS)?
                {
                    sub = f.subscriber_builder().create().ok();
                }
            }
            if let Some(Ok(Some(s))) = sub.as_ref().map(|s| s.receive()) {
                if s.input_layout == layout.hash {
                    names = Some(
                        s.inputs[..s.n_inputs as usize]
                            .iter()
                            .map(|n| wire::name_str(n).to_string())
                            .collect(),
                    );
                }
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(Self {
            header: layout.header(),
            layout,
            publisher,
            notifier,
            _iox: iox,
            kind,
            msg: Input::default(),
            names,
            _peer: peer,
        })
    }

    /// How many values an input has.
    pub fn len(&self) -> usize {
        self.layout.len
    }
    pub fn is_empty(&self) -> bool {
        self.layout.len == 0
    }
    /// The node's input names, when its schema was available.
    pub fn names(&self) -> Option<&[String]> {
        self.names.as_deref()
    }
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The node's input kind, by name (`unknown` where the node did not say).
    pub fn kind_name(&self) -> &'static str {
        wire::input_kind_from_code(self.kind)
            .map(wire::input_kind_name)
            .unwrap_or("unknown")
    }

    /// Publishes one input (any length up to the capacity: the node checks it) and wakes the
    /// node. Returns the input's sequence number and timestamp.
    pub fn send(&mut self, values: &[f64]) -> Result<(u64, u64), RuntimeError> {
        self.header.seq += 1;
        self.header.stamp_ns = wire::monotonic_ns();
        self.msg.header = self.header;
        self.msg.kind = self.kind;
        self.msg.values.set(values)?;
        self.publisher
            .send_copy(self.msg)
            .map_err(ipc("publishing an input"))?;
        let _ = self.notifier.notify();
        Ok((self.header.seq, self.header.stamp_ns))
    }
}

/// What a send run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SendReport {
    pub sent: u64,
    pub seconds: f64,
}

/// Connects and sends everything the options describe; stops early on SIGINT/SIGTERM.
pub fn run(config: &Config, opts: &SendOptions) -> Result<SendReport, RuntimeError> {
    if !(opts.rate_hz.is_finite() && opts.rate_hz > 0.0) {
        return Err(RuntimeError::Other(format!(
            "--rate: expected a positive rate in Hz, found {}",
            opts.rate_hz
        )));
    }
    // Read a CSV before connecting, so that a bad file fails at once.
    let rows = match &opts.source {
        SignalSource::Csv(p) | SignalSource::Keypoints(p) => Some(read_csv(p)?),
        _ => None,
    };
    let mut sender = Sender::connect(config, Duration::from_secs_f64(opts.wait_s))?;
    let n = sender.len();
    let period = Duration::from_secs_f64(1.0 / opts.rate_hz);
    let t0 = Instant::now();
    let mut sent = 0u64;
    let mut next = t0;
    let mut pace = |sent: &mut u64| {
        *sent += 1;
        next += period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        }
    };
    match &opts.source {
        SignalSource::Csv(path) => {
            let (header, rows) = rows.unwrap_or_default();
            if let (Some((line, h)), Some(names)) = (&header, sender.names()) {
                if h != names {
                    return Err(RuntimeError::Other(format!(
                        "{}:{line}: the columns are {h:?}; the node's inputs are {names:?}",
                        path.display()
                    )));
                }
            }
            for (line, row) in rows {
                if crate::signals::stop_requested() {
                    break;
                }
                if !opts.unchecked {
                    check_row(path, line, &row, n)?;
                }
                sender.send(&row)?;
                pace(&mut sent);
            }
        }
        SignalSource::Keypoints(path) => {
            let (header, rows) = rows.unwrap_or_default();
            let keypoints = wire::input_kind_code(synhand_core::InputKind::Keypoints);
            if sender.kind != keypoints {
                return Err(RuntimeError::Other(format!(
                    "--keypoints: the node's input is {}, not keypoints (its config's [synergy] method is not `keypoints`)",
                    sender.kind_name()
                )));
            }
            let names = sender.names().map(<[String]>::to_vec);
            let (cols, t_col) = keypoint_columns(path, header.as_ref(), names.as_deref(), n)?;
            let mut row_out = vec![0.0; n];
            let mut t_first = None;
            for (line, row) in rows {
                if crate::signals::stop_requested() {
                    break;
                }
                let width = header.as_ref().map_or(n, |h| h.1.len());
                if row.len() != width {
                    return Err(RuntimeError::Other(format!(
                        "{}:{line}: {} values, expected {width}",
                        path.display(),
                        row.len()
                    )));
                }
                for (o, &c) in row_out.iter_mut().zip(&cols) {
                    *o = row[c];
                }
                if !opts.unchecked {
                    check_row(path, line, &row_out, n)?;
                }
                match t_col {
                    Some(c) => {
                        let t = row[c];
                        let t0r = *t_first.get_or_insert(t);
                        let due = t0 + Duration::from_secs_f64((t - t0r).max(0.0));
                        let now = Instant::now();
                        if due > now {
                            std::thread::sleep(due - now);
                        }
                        sender.send(&row_out)?;
                        sent += 1;
                    }
                    None => {
                        sender.send(&row_out)?;
                        pace(&mut sent);
                    }
                }
            }
        }
        SignalSource::Stdin => {
            let stdin = std::io::stdin();
            for (i, line) in stdin.lock().lines().enumerate() {
                if crate::signals::stop_requested() {
                    break;
                }
                let line = line.map_err(|e| RuntimeError::Other(format!("stdin: {e}")))?;
                let t = line.trim();
                if t.is_empty() || t.starts_with('#') {
                    continue;
                }
                let row = parse_row(t)
                    .map_err(|m| RuntimeError::Other(format!("stdin:{}: {m}", i + 1)))?;
                if !opts.unchecked {
                    check_row(Path::new("stdin"), i + 1, &row, n)?;
                }
                sender.send(&row)?;
                sent += 1;
            }
        }
        SignalSource::Sine { component, .. } | SignalSource::Ramp { component, .. } => {
            check_component(*component, n)?;
            let Some((dur, value)) = generator(&opts.source, opts.duration_s) else {
                return Err(RuntimeError::Other("not a generator".into()));
            };
            let mut v = vec![0.0; n];
            let steps = (dur * opts.rate_hz).round() as u64;
            for k in 0..steps {
                if crate::signals::stop_requested() {
                    break;
                }
                fill(&mut v, *component, value(k as f64 / opts.rate_hz));
                sender.send(&v)?;
                pace(&mut sent);
            }
        }
    }
    Ok(SendReport {
        sent,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// A generator's length (seconds) and its value at time t.
type Generator = (f64, Box<dyn Fn(f64) -> f64>);

fn generator(source: &SignalSource, duration_s: Option<f64>) -> Option<Generator> {
    match *source {
        SignalSource::Sine {
            amplitude,
            frequency_hz,
            ..
        } => Some((
            duration_s.unwrap_or(10.0),
            Box::new(move |t| amplitude * (2.0 * std::f64::consts::PI * frequency_hz * t).sin()),
        )),
        SignalSource::Ramp {
            from, to, seconds, ..
        } => Some((
            duration_s.unwrap_or(seconds + 0.5),
            Box::new(move |t| {
                let s = if seconds > 0.0 {
                    (t / seconds).min(1.0)
                } else {
                    1.0
                };
                from + (to - from) * s
            }),
        )),
        SignalSource::Csv(_) | SignalSource::Keypoints(_) | SignalSource::Stdin => None,
    }
}

fn fill(v: &mut [f64], component: Option<usize>, x: f64) {
    match component {
        Some(c) => v[c] = x,
        None => v.fill(x),
    }
}

fn check_component(c: Option<usize>, n: usize) -> Result<(), RuntimeError> {
    match c {
        Some(c) if c >= n => Err(RuntimeError::Other(format!(
            "--component {c}: the node takes {n} inputs (components 0 to {})",
            n.saturating_sub(1)
        ))),
        _ => Ok(()),
    }
}

fn check_row(path: &Path, line: usize, row: &[f64], n: usize) -> Result<(), RuntimeError> {
    if row.len() != n {
        return Err(RuntimeError::Other(format!(
            "{}:{line}: expected {n} values (the node's inputs), found {}",
            path.display(),
            row.len()
        )));
    }
    if let Some(i) = row.iter().position(|x| !x.is_finite()) {
        return Err(RuntimeError::Other(format!(
            "{}:{line}: value {} (column {}) is {}; inputs must be finite",
            path.display(),
            row[i],
            i + 1,
            row[i]
        )));
    }
    Ok(())
}

/// Where each of the node's inputs is in a keypoints CSV, and its `t` column.
fn keypoint_columns(
    path: &Path,
    header: Option<&(usize, Vec<String>)>,
    names: Option<&[String]>,
    n: usize,
) -> Result<(Vec<usize>, Option<usize>), RuntimeError> {
    let Some((line, h)) = header else {
        return Ok(((0..n).collect(), None));
    };
    let Some(names) = names else {
        return Err(RuntimeError::Other(format!(
            "{}:{line}: the node publishes no input names to match the header against",
            path.display()
        )));
    };
    let mut cols = Vec::with_capacity(n);
    for name in names {
        match h.iter().position(|c| c == name) {
            Some(c) => cols.push(c),
            None => {
                return Err(RuntimeError::Other(format!(
                    "{}:{line}: no column `{name}`; a keypoints recording names the node's inputs {names:?} (any order) and optionally `t`",
                    path.display()
                )))
            }
        }
    }
    for c in h {
        if c != "t" && !names.contains(c) {
            return Err(RuntimeError::Other(format!(
                "{}:{line}: unknown column `{c}`; expected the node's inputs and optionally `t`",
                path.display()
            )));
        }
    }
    Ok((cols, h.iter().position(|c| c == "t")))
}

fn parse_row(line: &str) -> Result<Vec<f64>, String> {
    line.split(',')
        .enumerate()
        .map(|(i, f)| {
            f.trim()
                .parse::<f64>()
                .map_err(|_| format!("column {}: expected a number, found {:?}", i + 1, f.trim()))
        })
        .collect()
}

/// A CSV of inputs: an optional header row of names (with its line), then numbered rows.
type CsvRows = (Option<(usize, Vec<String>)>, Vec<(usize, Vec<f64>)>);

fn read_csv(path: &Path) -> Result<CsvRows, RuntimeError> {
    let text = synhand_core::output::read_input(path)
        .map_err(|e| RuntimeError::Other(format!("{}: cannot read it: {e}", path.display())))?;
    let mut header = None;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        match parse_row(t) {
            Ok(r) => rows.push((i + 1, r)),
            Err(m) => {
                if header.is_none() && rows.is_empty() {
                    header = Some((i + 1, t.split(',').map(|s| s.trim().to_string()).collect()));
                } else {
                    return Err(RuntimeError::Other(format!(
                        "{}:{}: {m}",
                        path.display(),
                        i + 1
                    )));
                }
            }
        }
    }
    if rows.is_empty() {
        return Err(RuntimeError::Other(format!(
            "{}: no rows of inputs",
            path.display()
        )));
    }
    Ok((header, rows))
}
