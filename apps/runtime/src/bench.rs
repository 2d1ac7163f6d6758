//! `synhand bench-runtime`: end-to-end latency and the highest sustained step rate, for each
//! wait mode, across processes.
//!
//! The node runs as its own process (`synhand run`, started by the benchmark with a fresh hand
//! id). The benchmark process is the sender and the command subscriber: at each period it stamps
//! an input (`CLOCK_MONOTONIC`), publishes it, and spins on the command service until the
//! command that answers that input arrives. The latency is receipt time minus the input's stamp:
//! publish, the node's wake-up, one pipeline step, publish, receipt.
//!
//! The rate sweep restarts the node at each rate (`--rate`, so its timer runs at that rate too)
//! and sends for `sweep_seconds`; a rate is *sustained* when the node answers at least 99.9 % of
//! the inputs (none lost or left unanswered) and 99 % of them within one period. (Requiring every
//! input within one period would measure the VM's preemptions: a 5 ms pause of a vCPU, which this
//! machine shows a few times a minute, makes 50 inputs late at 10 kHz.)

use crate::{ipc, RuntimeError};
use std::path::PathBuf;
use std::process::{Child, Command as Process, Stdio};
use std::time::Duration;
use synhand_core::wire::{self, Command, Services};
use synhand_core::{Config, WaitMode};

/// What to measure.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// The config the node runs.
    pub config: PathBuf,
    /// The `synhand` executable that runs the node.
    pub exe: PathBuf,
    pub modes: Vec<WaitMode>,
    /// Latency run: rate and length.
    pub rate_hz: f64,
    pub seconds: f64,
    /// Rate sweep: rates and the length of each.
    pub sweep: Vec<f64>,
    pub sweep_seconds: f64,
    /// Also measure blocking mode with this `spin_before_s` (0: don't).
    pub spin_before_s: f64,
    /// Also measure each mode with the node started with [`realtime_flags`].
    pub realtime: bool,
}

/// The real-time tuning `--realtime` measures the node with, as `synhand run` flags: the PM
/// QoS request that keeps idle CPUs polling, locked memory, SCHED_FIFO at 80 in blocking mode
/// (not in busy-poll mode, where the kernel's real-time throttling would stall the never-sleeping
/// loop; see [`busy_fifo_warning`](crate::realtime::busy_fifo_warning)) and, with two CPUs or
/// more, the node pinned to the last CPU (the benchmark pins itself to CPU 0 meanwhile).
pub fn realtime_flags(mode: WaitMode) -> Vec<String> {
    let mut f: Vec<String> = ["--cpu-dma-latency-us", "0", "--lock-memory"]
        .map(String::from)
        .into();
    if mode == WaitMode::Blocking {
        f.extend(["--priority".to_string(), "80".to_string()]);
    }
    if let Some(cpu) = node_cpu() {
        f.extend(["--cpu".to_string(), cpu.to_string()]);
    }
    f
}

/// The CPU `--realtime` pins the node to: the last one, where there are two or more.
fn node_cpu() -> Option<usize> {
    let n = std::thread::available_parallelism().map_or(1, |n| n.get());
    (n >= 2).then(|| n - 1)
}

/// Latency figures of one wait mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Latency {
    /// `false`: the synhand node; `true`: the bare iceoryx2 echo (the transport alone).
    pub echo: bool,
    pub mode: WaitMode,
    /// The node's `spin_before_s`, µs (blocking mode; 0: plain blocking).
    pub spin_before_us: f64,
    /// The node ran with [`realtime_flags`].
    pub realtime: bool,
    pub rate_hz: f64,
    pub sent: u64,
    pub answered: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
    /// The first leg: input stamp to the start of the node's step (publish + wake-up).
    pub to_node_p50_us: f64,
    pub to_node_p99_us: f64,
}

/// One rate of the sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rate {
    pub mode: WaitMode,
    /// The node ran with [`realtime_flags`].
    pub realtime: bool,
    pub rate_hz: f64,
    pub sent: u64,
    /// Answered at all (within 50 ms).
    pub answered: u64,
    /// Answered before the next input was due.
    pub on_time: u64,
    pub p99_us: f64,
    pub sustained: bool,
}

/// Everything measured.
#[derive(Debug, Clone, Default)]
pub struct BenchReport {
    pub latency: Vec<Latency>,
    pub rates: Vec<Rate>,
    /// The config's own `[runtime.realtime]`, which every process of every row applies.
    pub config_realtime: synhand_core::RealtimeSettings,
}

impl BenchReport {
    /// The highest sustained rate of a mode, plain or real-time tuned (0 if none).
    pub fn max_rate(&self, mode: WaitMode, realtime: bool) -> f64 {
        self.rates
            .iter()
            .filter(|r| r.mode == mode && r.realtime == realtime && r.sustained)
            .map(|r| r.rate_hz)
            .fold(0.0, f64::max)
    }

    pub fn to_json(&self) -> serde_json::Value {
        let m = |w: WaitMode| match w {
            WaitMode::BusyPoll => "busy-poll",
            WaitMode::Blocking => "blocking",
        };
        serde_json::json!({
            "latency": self.latency.iter().map(|l| serde_json::json!({
                "process": if l.echo { "iceoryx2 echo" } else { "synhand node" },
                "mode": m(l.mode), "spin_before_us": l.spin_before_us, "realtime": l.realtime,
                "rate_hz": l.rate_hz, "sent": l.sent, "answered": l.answered,
                "p50_us": l.p50_us, "p99_us": l.p99_us, "max_us": l.max_us,
                "to_node_p50_us": l.to_node_p50_us, "to_node_p99_us": l.to_node_p99_us,
            })).collect::<Vec<_>>(),
            "rates": self.rates.iter().map(|r| serde_json::json!({
                "mode": m(r.mode), "realtime": r.realtime, "rate_hz": r.rate_hz, "sent": r.sent, "answered": r.answered,
                "on_time": r.on_time,
                "p99_us": r.p99_us, "sustained": r.sustained,
            })).collect::<Vec<_>>(),
            "max_sustained_hz": {
                "busy-poll": self.max_rate(WaitMode::BusyPoll, false),
                "blocking": self.max_rate(WaitMode::Blocking, false),
                "busy-poll, real-time tuned": self.max_rate(WaitMode::BusyPoll, true),
                "blocking, real-time tuned": self.max_rate(WaitMode::Blocking, true),
            }
        })
    }
}

struct NodeProcess(Child);

impl Drop for NodeProcess {
    fn drop(&mut self) {
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
        let _ = self.0.wait();
    }
}

fn spawn(
    opts: &BenchOptions,
    role: &str,
    mode: WaitMode,
    hand_id: &str,
    extra: &[&str],
) -> Result<NodeProcess, RuntimeError> {
    let wait = match mode {
        WaitMode::BusyPoll => "busy-poll",
        WaitMode::Blocking => "blocking",
    };
    let child = Process::new(&opts.exe)
        .arg(role)
        .arg(&opts.config)
        .args(["--wait", wait, "--hand-id", hand_id])
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| RuntimeError::Other(format!("cannot start {}: {e}", opts.exe.display())))?;
    Ok(NodeProcess(child))
}

/// A peer under test: the echo, or a node, `synhand run --quiet --rate <rate>` (and
/// `--spin-before` when given), with `realtime` started with [`realtime_flags`] and, beside a
/// pinned node, the benchmark kept to CPU 0 until this is dropped.
struct NodeUnderTest {
    _pin: Option<crate::realtime::PinnedThread>,
    _node: NodeProcess,
}

fn spawn_node(
    opts: &BenchOptions,
    mode: WaitMode,
    hand_id: &str,
    rate: f64,
    spin_before_s: Option<f64>,
    realtime: bool,
) -> Result<NodeUnderTest, RuntimeError> {
    let mut flags = vec![
        "--quiet".to_string(),
        "--rate".to_string(),
        rate.to_string(),
    ];
    if let Some(spin) = spin_before_s {
        flags.extend(["--spin-before".to_string(), spin.to_string()]);
    }
    if realtime {
        flags.extend(realtime_flags(mode));
    }
    let flags: Vec<&str> = flags.iter().map(String::as_str).collect();
    let node = spawn(opts, "run", mode, hand_id, &flags)?;
    let pin = (realtime && node_cpu().is_some()).then(|| crate::realtime::PinnedThread::to(0));
    Ok(NodeUnderTest {
        _pin: pin,
        _node: node,
    })
}

/// The `p`-th percentile of sorted values (nearest rank); NaN when empty.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((p / 100.0) * (sorted.len() - 1) as f64).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Ping-pong at `rate` for `seconds`; latencies (µs) of the inputs answered within `timeout_ns`,
/// and how many were answered before the next one was due.
pub struct PingPong {
    pub sent: u64,
    /// End-to-end latencies, µs.
    pub latency: Vec<f64>,
    /// Input stamp to the node's step start, µs.
    pub to_node: Vec<f64>,
    pub on_time: u64,
}

/// Ping-pong with the node `config` describes, over its own services (whatever carries them:
/// the node itself, or a bridge that offers them).
pub fn ping_pong(
    config: &Config,
    rate: f64,
    seconds: f64,
    warmup_s: f64,
) -> Result<PingPong, RuntimeError> {
    let hand_id = crate::hand_id(config);
    let services = Services::new(&config.runtime, &hand_id);
    let mut sender = crate::send::Sender::connect(config, Duration::from_secs(60))?;
    let iox = crate::iox_node("synhand-bench", &hand_id)?;
    let sub = loop {
        if let Some((f, _)) =
            wire::open_existing::<Command>(&iox, &services.command, wire::COMMAND_QOS)?
        {
            break f
                .subscriber_builder()
                .buffer_size(wire::COMMAND_QOS.buffer)
                .create()
                .map_err(ipc("command subscriber"))?;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let n = sender.len();
    let period_ns = (1e9 / rate) as u64;
    let timeout_ns = 50_000_000u64.max(period_ns);
    let warm = (warmup_s * rate) as u64;
    let total = warm + (seconds * rate).round() as u64;
    let mut lat = Vec::with_capacity(total as usize);
    let mut to_node = Vec::with_capacity(total as usize);
    let mut v = vec![0.0; n];
    let mut on_time = 0u64;
    let mut next = wire::monotonic_ns() + period_ns;
    for k in 0..total {
        if crate::signals::stop_requested() {
            break;
        }
        // Between inputs the benchmark polls its command subscriber, as a busy-polling
        // controller would (and takes the node's timer commands off the buffer).
        while wire::monotonic_ns() < next {
            while let Ok(Some(_)) = sub.receive() {}
            std::hint::spin_loop();
        }
        // A small sine on every input, inside any source's range.
        let x = 0.05 * (k as f64 * 0.01).sin();
        v.fill(x);
        let (seq, stamp) = sender.send(&v)?;
        let answered = loop {
            let mut got = None;
            while let Ok(Some(c)) = sub.receive() {
                if c.input_seq == seq {
                    got = Some((wire::monotonic_ns(), c.header.stamp_ns));
                }
            }
            if let Some(t) = got {
                break Some(t);
            }
            if wire::monotonic_ns() - stamp > timeout_ns {
                break None;
            }
            std::hint::spin_loop();
        };
        next += period_ns;
        if k < warm {
            continue;
        }
        if let Some((t, step)) = answered {
            lat.push((t - stamp) as f64 * 1e-3);
            to_node.push(step.saturating_sub(stamp) as f64 * 1e-3);
            if t < stamp + period_ns {
                on_time += 1;
            }
        }
        // Do not try to catch up a schedule that slipped by more than a period.
        let now = wire::monotonic_ns();
        if now > next + period_ns {
            next = now;
        }
    }
    Ok(PingPong {
        sent: total - warm,
        latency: lat,
        to_node,
        on_time,
    })
}

/// Runs the benchmark; `progress` is told what is being measured.
pub fn run(
    opts: &BenchOptions,
    mut progress: impl FnMut(&str),
) -> Result<BenchReport, RuntimeError> {
    let base = Config::load(&opts.config)?;
    let mut report = BenchReport {
        config_realtime: base.runtime.realtime.clone(),
        ..Default::default()
    };
    for (mi, &mode) in opts.modes.iter().enumerate() {
        let name = match mode {
            WaitMode::BusyPoll => "busy-poll",
            WaitMode::Blocking => "blocking",
        };
        let mut config = base.clone();
        // The bare echo, the node, in blocking mode the node with `spin_before_s`, and with
        // `--realtime` the node real-time tuned: (echo, spin_before_s, real-time).
        let mut variants = vec![(true, 0.0, false), (false, 0.0, false)];
        if mode == WaitMode::Blocking && opts.spin_before_s > 0.0 {
            variants.push((false, opts.spin_before_s, false));
        }
        if opts.realtime {
            variants.push((false, 0.0, true));
        }
        for (vi, (echo, spin, realtime)) in variants.into_iter().enumerate() {
            let what = match (echo, spin > 0.0, realtime) {
                (true, _, _) => "iceoryx2 echo".to_string(),
                (false, _, true) => "synhand node, real-time tuned".to_string(),
                (false, false, false) => "synhand node".to_string(),
                (false, true, false) => format!("synhand node, spinning {} us before", spin * 1e6),
            };
            progress(&format!(
                "{name}: latency of the {what}, {} s at {} Hz",
                opts.seconds, opts.rate_hz
            ));
            let hand_id = format!("bench-{}-{mi}-v{vi}", std::process::id());
            config.runtime.hand_id = Some(hand_id.clone());
            let _peer = if echo {
                NodeUnderTest {
                    _pin: None,
                    _node: spawn(opts, "bench-echo", mode, &hand_id, &[])?,
                }
            } else {
                spawn_node(opts, mode, &hand_id, opts.rate_hz, Some(spin), realtime)?
            };
            let mut pp = ping_pong(&config, opts.rate_hz, opts.seconds, 0.5)?;
            pp.latency.sort_by(|a, b| a.total_cmp(b));
            pp.to_node.sort_by(|a, b| a.total_cmp(b));
            let lat = &pp.latency;
            report.latency.push(Latency {
                echo,
                mode,
                spin_before_us: spin * 1e6,
                realtime,
                rate_hz: opts.rate_hz,
                sent: pp.sent,
                answered: lat.len() as u64,
                p50_us: percentile(lat, 50.0),
                p99_us: percentile(lat, 99.0),
                max_us: lat.last().copied().unwrap_or(f64::NAN),
                to_node_p50_us: percentile(&pp.to_node, 50.0),
                to_node_p99_us: percentile(&pp.to_node, 99.0),
            });
        }
        let tunings: &[bool] = if opts.realtime {
            &[false, true]
        } else {
            &[false]
        };
        for &realtime in tunings {
            for (ri, &rate) in opts.sweep.iter().enumerate() {
                let tuned = if realtime { ", real-time tuned" } else { "" };
                progress(&format!(
                    "{name}{tuned}: {rate} Hz for {} s",
                    opts.sweep_seconds
                ));
                let hand_id = format!("bench-{}-{mi}-{ri}-{}", std::process::id(), realtime as u8);
                let mut config = base.clone();
                config.runtime.hand_id = Some(hand_id.clone());
                let _node = spawn_node(opts, mode, &hand_id, rate, None, realtime)?;
                let mut pp = ping_pong(&config, rate, opts.sweep_seconds, 0.2)?;
                pp.latency.sort_by(|a, b| a.total_cmp(b));
                report.rates.push(Rate {
                    mode,
                    realtime,
                    rate_hz: rate,
                    sent: pp.sent,
                    answered: pp.latency.len() as u64,
                    on_time: pp.on_time,
                    p99_us: percentile(&pp.latency, 99.0),
                    sustained: pp.sent > 0
                        && pp.latency.len() as f64 >= 0.999 * pp.sent as f64
                        && percentile(&pp.latency, 99.0) < 1e6 / rate,
                });
            }
        }
    }
    Ok(report)
}

/// The transport alone, for comparison: subscribes to `<prefix>/<hand_id>/input` and answers each
/// input at once with a command that carries its sequence number and stamp, with no pipeline.
/// Blocking mode waits on the input's event, as the node does.
pub fn echo(config: &Config, mode: WaitMode, stop: impl Fn() -> bool) -> Result<(), RuntimeError> {
    use synhand_core::wire::{Input, Layout};
    let hand_id = crate::hand_id(config);
    let services = Services::new(&config.runtime, &hand_id);
    let iox = crate::iox_node("synhand-echo", &hand_id)?;
    let input =
        Layout::new(&hand_id, &["z1", "z2"]).with_kind(synhand_core::InputKind::SynergyCoordinates);
    let sub = crate::subscriber::<Input>(
        &iox,
        &services.input,
        &input,
        wire::INPUT_QOS,
        wire::INPUT_QOS.buffer,
    )?;
    let listener = crate::input_listener(&iox, &services, mode)?;
    let publisher = crate::publisher::<Command>(
        &iox,
        &services.command,
        &Layout::new(&hand_id, &["echo"]),
        wire::COMMAND_QOS,
    )?;
    // The same real-time settings as the node it stands beside.
    let _realtime = crate::realtime::hold_process(&config.runtime.realtime)?;
    crate::realtime::enter_loop(&config.runtime.realtime)?;
    let mut out = Command::default();
    while !stop() {
        if let Some(l) = &listener {
            let _ = l.timed_wait(|_| {}, Duration::from_millis(10));
        }
        while let Ok(Some(s)) = sub.receive() {
            out.header.seq += 1;
            out.header.stamp_ns = wire::monotonic_ns();
            out.input_seq = s.header.seq;
            out.input_stamp_ns = s.header.stamp_ns;
            out.values = s.values;
            let _ = publisher.send_copy(out);
        }
        if listener.is_none() {
            std::hint::spin_loop();
        }
    }
    Ok(())
}
