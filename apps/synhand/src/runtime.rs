//! The runtime subcommands: `run`, `sim-hand`, `send`, `status`, `bench-runtime`. The work is
//! in [`synhand_runtime`]; this module reads arguments and prints.

use std::path::{Path, PathBuf};
use std::time::Duration;
use synhand_core::wire::{self, Mode};
use synhand_core::{Config, Error, WaitMode};
use synhand_runtime::bench::{BenchOptions, BenchReport};
use synhand_runtime::node::{NodeOverrides, RuntimeNode};
use synhand_runtime::send::{SendOptions, SignalSource};
use synhand_runtime::{signals, RuntimeError};

fn err(config: &Path) -> impl Fn(RuntimeError) -> Error + '_ {
    move |e| match e {
        RuntimeError::Synhand(e) => e,
        RuntimeError::Config(e) => Error::Config(e),
        other => Error::io(config, other),
    }
}

/// `--wait`.
pub fn parse_wait(s: &str) -> Result<WaitMode, String> {
    match s {
        "busy-poll" => Ok(WaitMode::BusyPoll),
        "blocking" => Ok(WaitMode::Blocking),
        _ => Err(format!("expected busy-poll or blocking, found {s:?}")),
    }
}

/// The config with `--hand-id` and `--prefix` applied.
pub(crate) fn load(
    path: &Path,
    hand_id: Option<String>,
    prefix: Option<String>,
) -> Result<Config, Error> {
    let mut config = Config::load(path)?;
    NodeOverrides {
        hand_id,
        prefix,
        ..Default::default()
    }
    .apply(&mut config)?;
    Ok(config)
}

/// `synhand run`: configure, activate, run until SIGINT/SIGTERM, shut down; with `record`,
/// everything the hand's services carry is recorded to that MCAP file meanwhile.
pub fn run_node(
    path: &Path,
    overrides: &NodeOverrides,
    record: Option<&Path>,
) -> Result<(), Error> {
    signals::install();
    let mut config = Config::load(path)?;
    overrides.apply(&mut config)?;
    let reg = crate::registry();
    let mut node = RuntimeNode::configure(&config, &reg, overrides.quiet).map_err(err(path))?;
    let s = node.services().clone();
    if !overrides.quiet {
        eprintln!(
            "synhand run [{}]: {} -> {} at {} Hz ({:?}); input '{}', commands '{}'",
            node.hand_id(),
            config.synergy.name,
            node.pipeline().target_hand().name(),
            config.pipeline.rate_hz,
            config.runtime.wait,
            s.input,
            s.command
        );
    }
    let recorder = match record {
        Some(out) => Some(crate::cmd::record::RecorderThread::start(
            &config,
            out,
            &[path],
        )?),
        None => None,
    };
    node.activate().map_err(err(path))?;
    node.run(signals::stop_requested, None).map_err(err(path))?;
    let c = node.shutdown().map_err(err(path))?;
    if let Some(r) = recorder {
        let r = r.finish()?;
        if !overrides.quiet {
            crate::cmd::record::print_record_report(&r);
        }
    }
    if !overrides.quiet {
        eprintln!(
            "synhand run: stopped{}: {} steps, {} inputs accepted, rejected {} not finite / {} wrong length / {} out of range / {} foreign, {} step errors, {} stale, {} dead peers, {} heap allocations in the loop, longest step {:.1} us",
            signals::signal().map(|s| format!(" by signal {s}")).unwrap_or_default(),
            c.steps, c.inputs_accepted, c.rejected_not_finite, c.rejected_length, c.rejected_range,
            c.rejected_foreign, c.step_errors, c.stale_events, c.dead_peers, c.heap_allocations, c.max_step_ns as f64 * 1e-3
        );
    }
    Ok(())
}

/// `synhand sim-hand`.
pub fn sim_hand(path: &Path, hand_id: Option<String>, prefix: Option<String>) -> Result<(), Error> {
    signals::install();
    let config = load(path, hand_id, prefix)?;
    let reg = crate::registry();
    let mut sim = synhand_runtime::sim::SimHand::configure(&config, &reg).map_err(err(path))?;
    eprintln!(
        "synhand sim-hand [{}]: {} actuators, tau {} s, speed limit {}, {} Hz",
        sim.hand_id(),
        sim.positions().len(),
        config.sim.time_constant_s,
        config.sim.max_velocity,
        config.sim.rate_hz
    );
    sim.run(signals::stop_requested).map_err(err(path))?;
    let c = sim.counters();
    eprintln!(
        "synhand sim-hand: stopped: {} ticks, {} commands applied, {} rejected, {} times without commands",
        c.ticks, c.commands, c.rejected, c.stale_events
    );
    Ok(())
}

/// The signal of `synhand send`, from its flags.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SignalArgs {
    /// One input per row, in the node's input order (optional header row of names).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// One input per line of stdin, comma-separated.
    #[arg(long)]
    pub stdin: bool,
    /// A recording of hand landmarks for a `keypoints` node: columns named by the node's inputs
    /// (`wrist_x`, ..., any order) and optionally `t` (seconds: sent at the recorded times),
    /// or one value per input per row in the node's order (63, or 70 with a wrist pose).
    #[arg(long)]
    pub keypoints: Option<PathBuf>,
    /// `AMPLITUDE,FREQUENCY_HZ`
    #[arg(long, allow_hyphen_values = true)]
    pub sine: Option<String>,
    /// `FROM,TO,SECONDS`
    #[arg(long, allow_hyphen_values = true)]
    pub ramp: Option<String>,
    /// Drive only this input component (0-based) with --sine or --ramp; the others stay 0.
    #[arg(long)]
    pub component: Option<usize>,
    #[arg(long = "rate", value_name = "RATE", default_value = "1000", allow_hyphen_values = true, value_parser = crate::args::rate)]
    pub rate_hz: f64,
    /// Seconds a generator runs.
    #[arg(long = "duration", value_name = "DURATION", allow_hyphen_values = true, value_parser = crate::args::seconds)]
    pub duration_s: Option<f64>,
    /// Seconds to wait for the node.
    #[arg(long = "wait", value_name = "WAIT", default_value = "10", allow_hyphen_values = true, value_parser = crate::args::seconds)]
    pub wait_s: f64,
    /// Send rows of the wrong length or with non-finite values (to test a node's defences).
    #[arg(long)]
    pub unchecked: bool,
    #[arg(long)]
    pub hand_id: Option<String>,
    #[arg(long)]
    pub prefix: Option<String>,
    /// Print what was sent as JSON (stdout) when done.
    #[arg(long)]
    pub json: bool,
}

fn numbers(flag: &str, s: &str, n: usize, what: &str) -> Result<Vec<f64>, Error> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if v.len() == n && v.iter().all(|x| x.is_finite()) => Ok(v),
        _ => Err(Error::io(flag, format!("`{s}`: expected {what}"))),
    }
}

/// `synhand send`.
pub fn send(path: &Path, a: &SignalArgs) -> Result<(), Error> {
    signals::install();
    let config = load(path, a.hand_id.clone(), a.prefix.clone())?;
    let chosen = [
        a.csv.is_some(),
        a.keypoints.is_some(),
        a.stdin,
        a.sine.is_some(),
        a.ramp.is_some(),
    ];
    if chosen.iter().filter(|&&c| c).count() != 1 {
        return Err(Error::io(
            "synhand send",
            "give exactly one of --csv FILE, --keypoints FILE, --stdin, --sine AMPLITUDE,HZ or --ramp FROM,TO,SECONDS",
        ));
    }
    let source = if let Some(p) = &a.csv {
        SignalSource::Csv(p.clone())
    } else if let Some(p) = &a.keypoints {
        SignalSource::Keypoints(p.clone())
    } else if a.stdin {
        SignalSource::Stdin
    } else if let Some(s) = &a.sine {
        let v = numbers("--sine", s, 2, "AMPLITUDE,FREQUENCY_HZ")?;
        SignalSource::Sine {
            amplitude: v[0],
            frequency_hz: v[1],
            component: a.component,
        }
    } else {
        let v = numbers(
            "--ramp",
            a.ramp.as_deref().unwrap_or(""),
            3,
            "FROM,TO,SECONDS",
        )?;
        SignalSource::Ramp {
            from: v[0],
            to: v[1],
            seconds: v[2],
            component: a.component,
        }
    };
    let opts = SendOptions {
        source,
        rate_hz: a.rate_hz,
        duration_s: a.duration_s,
        wait_s: a.wait_s,
        unchecked: a.unchecked,
    };
    let r = synhand_runtime::send::run(&config, &opts).map_err(err(path))?;
    if a.json {
        println!(
            "{}",
            serde_json::json!({"config": path, "sent": r.sent, "seconds": r.seconds})
        );
    } else {
        eprintln!("synhand send: {} inputs in {:.2} s", r.sent, r.seconds);
    }
    Ok(())
}

/// A node's status message as JSON: its mode and counters (what `synhand status --json` prints
/// under `status`).
pub fn status_json(s: &wire::Status) -> serde_json::Value {
    let c = &s.counters;
    serde_json::json!({
        "mode": Mode::from_code(s.mode).map(|m| m.name()).unwrap_or("unknown"),
        "steps": c.steps, "inputs_accepted": c.inputs_accepted,
        "rejected_not_finite": c.rejected_not_finite, "rejected_length": c.rejected_length,
        "rejected_range": c.rejected_range, "rejected_foreign": c.rejected_foreign,
        "step_errors": c.step_errors, "stale_events": c.stale_events,
        "dead_peers": c.dead_peers, "max_step_us": c.max_step_ns as f64 * 1e-3,
        "inputs_missed": c.inputs_missed,
        "heap_allocations": if s.heap_checked == 1 { serde_json::json!(c.heap_allocations) } else { serde_json::json!("not measured") },
        "last_input_seq": c.last_input_seq,
        "holds": c.holds, "held_fingers": c.held_fingers,
    })
}

/// `synhand status`: the node's mode and counters, the hand's last state.
pub fn status(
    path: &Path,
    hand_id: Option<String>,
    prefix: Option<String>,
    json: bool,
) -> Result<(), Error> {
    let config = load(path, hand_id, prefix)?;
    let mut m = synhand_runtime::client::Monitor::for_config(&config).map_err(err(path))?;
    // the hand's state too, where a hand publishes one (its history reaches a new subscriber
    // with the hand's next message or connection update)
    m.wait_until(Duration::from_millis(500), |m| {
        m.status().is_some() && m.schema().is_some() && m.state().is_some()
    });
    let names: Vec<String> = m
        .schema()
        .map(|s| {
            s.actuators[..s.n_actuators as usize]
                .iter()
                .map(|n| wire::name_str(n).to_string())
                .collect()
        })
        .unwrap_or_default();
    let status = m.status().map(status_json);
    let command = m
        .command()
        .map(|c| synhand_runtime::node::values(&c.values));
    let state = m.state().map(|s| {
        serde_json::json!({
            "position": synhand_runtime::node::values(&s.position),
            "command_stale": s.command_stale == 1,
        })
    });
    let v = serde_json::json!({
        "hand_id": m.hand_id, "services": {
            "input": m.services.input, "command": m.services.command, "state": m.services.state,
            "status": m.services.status, "posture": m.services.posture, "schema": m.services.schema,
        },
        "actuators": names, "status": status, "command": command, "state": state,
        "tracking_error": m.status().map(|s| s.tracking_error).filter(|e| e.is_finite()),
    });
    if json {
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else {
        println!(
            "hand {} (services under {})",
            m.hand_id,
            m.services.input.trim_end_matches("/input")
        );
        match m.status() {
            None => println!("  node: none publishes on '{}'", m.services.status),
            Some(st) => {
                let c = &st.counters;
                println!(
                    "  node: mode {}, {} steps, {} inputs accepted (last seq {}), {} missed",
                    v["status"]["mode"].as_str().unwrap_or("unknown"),
                    c.steps,
                    c.inputs_accepted,
                    c.last_input_seq,
                    c.inputs_missed
                );
                println!(
                    "        rejected: {} not finite, {} wrong length, {} out of range, {} foreign; \
                     {} step errors, {} stale events, {} dead peers, max step {:.1} us",
                    c.rejected_not_finite,
                    c.rejected_length,
                    c.rejected_range,
                    c.rejected_foreign,
                    c.step_errors,
                    c.stale_events,
                    c.dead_peers,
                    c.max_step_ns as f64 * 1e-3
                );
            }
        }
        let fmt = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        if let Some(c) = &command {
            println!("  command (rad): [{}]", fmt(c));
        }
        match m.state() {
            None => println!("  hand: none publishes on '{}'", m.services.state),
            Some(s) => println!(
                "  hand: position (rad) [{}]{}",
                fmt(&synhand_runtime::node::values(&s.position)),
                if s.command_stale == 1 {
                    ", command stale"
                } else {
                    ""
                }
            ),
        }
    }
    // No node, or one that has stopped: not a healthy hand, whatever was printed.
    let running = m
        .status()
        .is_some_and(|s| Mode::from_code(s.mode) != Some(Mode::Stopped));
    if !running {
        return Err(Error::io(
            path,
            format!(
                "no node is running for hand `{}` (nothing on '{}'): start `synhand run {}`",
                m.hand_id,
                m.services.status,
                path.display()
            ),
        ));
    }
    Ok(())
}

/// How `play --online` runs.
pub struct OnlineOptions {
    /// The pipeline's period, seconds.
    pub dt: f64,
    /// How long to wait for the node.
    pub wait_s: f64,
    /// Print the report as JSON.
    pub json: bool,
    /// The target hand's reference point names (for the fingers held and in contact).
    pub reference_points: Vec<String>,
}

/// `synhand play --online`: publishes a compiled program's inputs in real time to the config's
/// running node, and reports, per `close-until-contact` step (with the `wait` steps that follow
/// it), which fingers the node held from the hand's state and which the hand said touched,
/// beside what the offline playback touched.
pub fn play_online(
    config: &Config,
    name: &str,
    segments: &[synhand_program::Segment],
    offline: &synhand_program::Playback,
    opts: OnlineOptions,
) -> Result<(), Error> {
    signals::install();
    let path = config.file().to_path_buf();
    let e = err(&path);
    let mut sender =
        synhand_runtime::send::Sender::connect(config, Duration::from_secs_f64(opts.wait_s))
            .map_err(&e)?;
    let n = segments.first().map(|s| s.from.len()).unwrap_or(0);
    if sender.len() != n {
        return Err(Error::io(
            &path,
            format!(
                "the running node takes {} inputs; this config's pipeline has {n}: is the node running another config?",
                sender.len()
            ),
        ));
    }
    let mut monitor = synhand_runtime::client::Monitor::for_config(config).map_err(&e)?;
    let _ = monitor.connect();
    let period = Duration::from_secs_f64(opts.dt);
    let t0 = std::time::Instant::now();
    let mut next = t0;
    let mut last_seq = 0;
    let mut sent = 0usize;
    // Per segment: the fingers held (node status) and in contact (hand state) while it played.
    let mut held = vec![0u64; segments.len()];
    let mut touching = vec![0u64; segments.len()];
    synhand_program::for_each_input(segments, |i, u| {
        if signals::stop_requested() {
            return Err(Error::io(&path, "interrupted"));
        }
        last_seq = sender.send(u).map_err(&e)?.0;
        sent += 1;
        next += period;
        let now = std::time::Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        }
        if sent.is_multiple_of(10) {
            let _ = monitor.connect();
        }
        monitor.poll();
        held[i] |= monitor.status().map_or(0, |s| s.counters.held_fingers);
        touching[i] |= monitor.state().map_or(0, |s| s.contact);
        Ok(())
    })?;
    let answered = monitor.wait_until(Duration::from_secs(2), |m| {
        m.command().map(|c| c.input_seq) == Some(last_seq)
    });
    // The status comes at its own rate: look once more after the end.
    let _ = monitor.wait_until(Duration::from_millis(300), |_| false);
    if let (Some(last), Some(s)) = (held.last_mut(), monitor.status()) {
        *last |= s.counters.held_fingers;
    }
    let names = |mask: u64| -> Vec<String> {
        opts.reference_points
            .iter()
            .enumerate()
            .filter(|(i, _)| *i < 64 && mask & (1 << i) != 0)
            .map(|(_, n)| n.clone())
            .collect()
    };
    // A hold spans a close-until-contact step and the close and wait steps that follow it, as
    // offline; its report goes with the last of its close-until-contact steps.
    let mut steps = Vec::new();
    let mut offline_contacts = offline.contacts.iter();
    let mut k = 0;
    while k < segments.len() {
        if !segments[k].until_contact {
            k += 1;
            continue;
        }
        let mut end = k;
        while end + 1 < segments.len()
            && (segments[end + 1].until_contact || segments[end + 1].kind == "wait")
        {
            end += 1;
        }
        let last_close = (k..=end)
            .rev()
            .find(|&j| segments[j].until_contact)
            .unwrap_or(k);
        let (h, t) = (k..=end).fold((0, 0), |(h, t), j| (h | held[j], t | touching[j]));
        let off = offline_contacts
            .by_ref()
            .find(|c| c.step == segments[last_close].step);
        steps.push(serde_json::json!({
            "step": segments[last_close].step,
            "held": names(h),
            "in_contact": names(t),
            "offline_touched": off.map(|c| c.touched.clone()).unwrap_or_default(),
        }));
        k = end + 1;
    }
    let last = monitor
        .command()
        .map(|c| synhand_runtime::node::values(&c.values));
    let diff = match (answered, &last, offline.commands.last()) {
        (true, Some(got), Some(want)) => Some(
            got.iter()
                .zip(want)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max),
        ),
        _ => None,
    };
    if opts.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "program": name, "online": true, "inputs": sent,
                "seconds": t0.elapsed().as_secs_f64(), "service": monitor.services.input,
                "answered_last_input": answered, "max_difference_from_offline": diff,
                "contact_steps": steps,
                "holds": monitor.status().map(|s| s.counters.holds),
            }))
            .unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "`{name}` online: {sent} inputs in {:.2} s to '{}'",
        t0.elapsed().as_secs_f64(),
        monitor.services.input
    );
    for s in &steps {
        println!(
            "  step {}: the node held {} (the hand said in contact: {}); offline touched {}",
            s["step"], s["held"], s["in_contact"], s["offline_touched"]
        );
    }
    match diff {
        Some(d) => println!(
            "  the node answered the last input; its command differs from the offline playback by at most {d:.2e} (rad or m)"
        ),
        None => println!("  the node's answer to the last input was not seen within 2 s"),
    }
    Ok(())
}

/// `synhand bench-echo`: the bare-transport peer of `bench-runtime`.
pub fn bench_echo(path: &Path, wait: WaitMode, hand_id: String) -> Result<(), Error> {
    signals::install();
    let mut config = Config::load(path)?;
    config.runtime.hand_id = Some(hand_id);
    synhand_runtime::bench::echo(&config, wait, signals::stop_requested).map_err(err(path))
}

/// `synhand bench-runtime`.
pub fn bench_runtime(opts: &BenchOptions, json: bool) -> Result<(), Error> {
    signals::install();
    let r: BenchReport = synhand_runtime::bench::run(opts, |m| eprintln!("bench-runtime: {m}"))
        .map_err(err(&opts.config))?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&r.to_json()).unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "machine: {} ({} cores); node: {}",
        crate::bench::cpu_model(),
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(0),
        opts.config.display()
    );
    if opts.realtime {
        for m in &opts.modes {
            println!(
                "real-time tuned node, {m:?}: synhand run {}",
                synhand_runtime::bench::realtime_flags(*m).join(" ")
            );
        }
    }
    if r.config_realtime.any() {
        println!(
            "the config's [runtime.realtime] (every process): {:?}",
            r.config_realtime
        );
    }
    println!("end-to-end latency, input publish -> command receipt (the iceoryx2 echo answers with no pipeline: the transport alone):");
    for l in &r.latency {
        println!(
            "  {:<10} {:<18} {:>6} Hz  {:>6} inputs ({} answered)  p50 {:>7.1} us  p99 {:>7.1} us  max {:>8.1} us  (input -> node step: p50 {:.1} us, p99 {:.1} us)",
            format!("{:?}", l.mode),
            match (l.echo, l.spin_before_us > 0.0, l.realtime) {
                (true, _, _) => "iceoryx2 echo".to_string(),
                (false, _, true) => "node, real-time".to_string(),
                (false, false, false) => "synhand node".to_string(),
                (false, true, false) => format!("node, spin {:.0} us", l.spin_before_us),
            },
            l.rate_hz, l.sent, l.answered, l.p50_us, l.p99_us, l.max_us,
            l.to_node_p50_us, l.to_node_p99_us
        );
    }
    println!("step rate (sustained: >= 99.9 % of inputs answered, p99 latency below one period):");
    for x in &r.rates {
        println!(
            "  {:<14} {:>7} Hz  {:>6} inputs, {:>6} answered, {:>6} within a period  p99 {:>7.1} us  {}",
            format!("{:?}{}", x.mode, if x.realtime { ", rt" } else { "" }),
            x.rate_hz,
            x.sent,
            x.answered,
            x.on_time,
            x.p99_us,
            if x.sustained {
                "sustained"
            } else {
                "NOT sustained"
            }
        );
    }
    for m in &opts.modes {
        println!(
            "  highest sustained rate, {:?}: {} Hz",
            m,
            r.max_rate(*m, false)
        );
        if opts.realtime {
            println!(
                "  highest sustained rate, {:?}, real-time tuned: {} Hz",
                m,
                r.max_rate(*m, true)
            );
        }
    }
    Ok(())
}
