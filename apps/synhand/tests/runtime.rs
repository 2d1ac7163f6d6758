//! The runtime as separate processes: `synhand run`, `synhand sim-hand` and `synhand send`
//! over iceoryx2, and how they behave when things go wrong.
//!
//! The scenarios run one at a time (a lock): they share the machine's two cores and iceoryx2's
//! list of nodes, and a node that starts cleans up every dead node it finds, which would hide a
//! crashed peer from another scenario. Each uses its own service prefix.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use synhand_core::wire::Mode;
use synhand_core::{Config, Pipeline};
use synhand_runtime::client::Monitor;

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("synhand-rt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The demo pipeline (Xu PCA -> Allegro, joint to joint) with a `[runtime]` section.
fn config(dir: &Path, name: &str, runtime: &str) -> PathBuf {
    let demo =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/demo.toml")).unwrap();
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "{demo}\n[runtime]\n{runtime}\n\n[sim]\ntime_constant_s = 0.01\nmax_velocity = 20.0\n"
        ),
    )
    .unwrap();
    p
}

struct Proc {
    child: Child,
    name: &'static str,
    log: PathBuf,
}

impl Proc {
    fn start(name: &'static str, dir: &Path, args: &[&str]) -> Proc {
        let log = dir.join(format!(
            "{name}-{}.log",
            Instant::now().elapsed().as_nanos()
        ));
        let f = std::fs::File::create(&log).unwrap();
        let child = Command::new(env!("CARGO_BIN_EXE_synhand"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(f)
            .spawn()
            .unwrap();
        Proc { child, name, log }
    }
    fn signal(&self, sig: i32) {
        unsafe { libc::kill(self.child.id() as i32, sig) };
    }
    fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }
    fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
    /// Waits for the process to end; its exit status and stderr.
    fn wait(mut self, timeout: Duration) -> (Option<std::process::ExitStatus>, String) {
        let t0 = Instant::now();
        loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                return (Some(s), self.log());
            }
            if t0.elapsed() > timeout {
                return (None, self.log());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            self.signal(libc::SIGKILL);
            let _ = self.child.wait();
        }
        let _ = self.name;
    }
}

/// One scenario: the lock, a fresh folder, and the demo config under its own service prefix
/// with `runtime` added to its `[runtime]` section.
fn scenario(name: &str, runtime: &str) -> (std::sync::MutexGuard<'static, ()>, PathBuf, PathBuf) {
    let g = serial();
    let dir = tmp(name);
    let cfg = config(
        &dir,
        &format!("{name}.toml"),
        &format!("prefix = \"t{}-{name}\"\n{runtime}", std::process::id()),
    );
    (g, dir, cfg)
}

fn monitor(cfg: &Path) -> Monitor {
    Monitor::for_config(&Config::load(cfg).unwrap()).unwrap()
}

fn mode(m: &Monitor) -> Option<Mode> {
    m.status().and_then(|s| Mode::from_code(s.mode))
}

use synhand_runtime::node::values;

/// Writes a CSV: `ramp` rows from 0 to `z`, then `hold` rows at `z`.
fn grasp_csv(path: &Path, z: &[f64], ramp: usize, hold: usize) -> Vec<Vec<f64>> {
    let mut rows = Vec::new();
    for k in 1..=ramp {
        let s = k as f64 / ramp as f64;
        rows.push(z.iter().map(|v| v * s).collect::<Vec<_>>());
    }
    for _ in 0..hold {
        rows.push(z.to_vec());
    }
    let mut f = std::fs::File::create(path).unwrap();
    writeln!(f, "z1,z2").unwrap();
    for r in &rows {
        writeln!(
            f,
            "{}",
            r.iter()
                .map(|v| format!("{v}"))
                .collect::<Vec<_>>()
                .join(",")
        )
        .unwrap();
    }
    rows
}

/// The command the config's pipeline gives after these inputs, computed in this process.
fn expected_command(cfg: &Path, rows: &[Vec<f64>]) -> Vec<f64> {
    let c = Config::load(cfg).unwrap();
    let mut p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
    let mut cmd = vec![0.0; p.command_layout().len()];
    for r in rows {
        p.step(r, &mut cmd).unwrap();
    }
    cmd
}

/// `synhand send` of a CSV at 1 kHz, waiting up to 30 s for the node.
fn send_csv(dir: &Path, cfg: &Path, csv: &Path) -> Proc {
    Proc::start(
        "send",
        dir,
        &[
            "send",
            s(cfg),
            "--csv",
            s(csv),
            "--rate",
            "1000",
            "--wait",
            "30",
        ],
    )
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn node_sim_hand_and_sender_run_a_grasp() {
    let (_g, dir, cfg) = scenario("grasp", "wait = \"busy-poll\"");
    let csv = dir.join("grasp.csv");
    let rows = grasp_csv(&csv, &[1.2, -0.4], 300, 200);
    let want = expected_command(&cfg, &rows);

    let node = Proc::start("run", &dir, &["run", s(&cfg)]);
    let sim = Proc::start("sim", &dir, &["sim-hand", s(&cfg)]);
    let mut m = monitor(&cfg);
    let limits: Vec<[f64; 2]> = {
        let c = Config::load(&cfg).unwrap();
        let p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
        p.command_layout().iter().map(|a| a.limits).collect()
    };
    let mut sender = send_csv(&dir, &cfg, &csv);
    // Every command seen is finite and inside the limits; the hand ends at the mapped posture.
    let mut seen = 0usize;
    let mut bad = None;
    let reached = {
        let t0 = Instant::now();
        loop {
            let _ = m.connect();
            m.poll_with(|c| {
                seen += 1;
                for (i, (&v, l)) in c.values.get().unwrap().iter().zip(&limits).enumerate() {
                    if !(v.is_finite() && v >= l[0] && v <= l[1]) {
                        bad = Some((i, v));
                    }
                }
            });
            let done = !sender.alive()
                && m.state()
                    .map(|st| max_diff(&values(&st.position), &want) < 1e-3)
                    .unwrap_or(false);
            if done || t0.elapsed() > Duration::from_secs(30) {
                break done;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    };
    let (st, log) = sender.wait(Duration::from_secs(1));
    assert!(
        st.map(|s| s.success()).unwrap_or(false),
        "send failed: {log}\nnode: {}",
        node.log()
    );
    assert!(bad.is_none(), "a command outside the limits: {bad:?}");
    // How many commands this monitor sees depends on the machine's load; that it sees some
    // does not.
    assert!(seen > 0, "no command seen");
    let cmd = values(&m.command().unwrap().values);
    assert!(
        max_diff(&cmd, &want) < 1e-9,
        "node's command {cmd:?} vs the pipeline's {want:?}"
    );
    assert!(
        reached,
        "the simulated hand did not reach the mapped posture: {:?} vs {want:?}\nsim: {}",
        m.state().map(|s| values(&s.position)),
        sim.log()
    );
    // The status comes at 10 Hz: wait for the one that counts every input.
    let n = rows.len() as u64;
    m.wait_until(Duration::from_secs(5), |m| {
        m.status()
            .map(|s| s.counters.inputs_accepted + s.counters.inputs_missed)
            == Some(n)
    });
    let st = m.status().unwrap().counters;
    assert_eq!(st.inputs_accepted + st.inputs_missed, n, "{st:?}");
    // The live process's loop made no heap allocation (measured by its real-time allocator).
    assert_eq!(m.status().unwrap().heap_checked, 1);
    assert_eq!(st.heap_allocations, 0, "{st:?}");
    assert_eq!(
        st.rejected_not_finite + st.rejected_length + st.rejected_range + st.rejected_foreign,
        0
    );
    // The schema names what the layouts hash.
    let schema = m.schema().expect("a schema");
    assert_eq!(schema.n_inputs, 2);
    assert_eq!(
        synhand_core::wire::name_str(&schema.actuators[0]),
        "joint_0.0"
    );
}

#[test]
fn nan_and_wrong_length_are_rejected_and_the_last_command_is_held() {
    let (_g, dir, cfg) = scenario("bad", "wait = \"blocking\"\ninput_timeout_s = 5.0");
    let good = dir.join("good.csv");
    let rows = grasp_csv(&good, &[0.8, 0.3], 50, 10);
    let want = expected_command(&cfg, &rows);
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "z1,z2\nNaN,0.1\n0.5\n0.1,0.2,0.3\ninf,0\n").unwrap();

    let node = Proc::start("run", &dir, &["run", s(&cfg)]);
    let send = |csv: &Path, extra: &[&str]| {
        let mut a = vec![
            "send",
            s(&cfg),
            "--csv",
            s(csv),
            "--rate",
            "500",
            "--wait",
            "30",
        ];
        a.extend_from_slice(extra);
        Command::new(env!("CARGO_BIN_EXE_synhand"))
            .args(&a)
            .output()
            .unwrap()
    };
    let o = send(&good, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The sender itself refuses a bad row, naming the file and line...
    let o = send(&bad, &[]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.csv:2") && err.contains("finite"), "{err}");
    // ...and with --unchecked the node refuses them.
    let o = send(&bad, &["--unchecked"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let mut m = monitor(&cfg);
    let ok = m.wait_until(Duration::from_secs(10), |m| {
        m.status()
            .map(|s| s.counters.rejected_not_finite == 2 && s.counters.rejected_length == 2)
            .unwrap_or(false)
    });
    assert!(
        ok,
        "counters: {:?}\nnode: {}",
        m.status().map(|s| s.counters),
        node.log()
    );
    let c = m.status().unwrap().counters;
    assert_eq!(c.inputs_accepted + c.inputs_missed, rows.len() as u64);
    assert_eq!(
        c.last_input_seq,
        rows.len() as u64,
        "the last valid input was the last good row"
    );
    assert_eq!(mode(&m), Some(Mode::Running));
    let cmd = m.command().unwrap();
    assert_eq!(cmd.input_seq, rows.len() as u64);
    assert!(max_diff(&values(&cmd.values), &want) < 1e-9);
    // The node's log thread reports the rejections as they come, every 100 ms: the two NaN rows
    // may fall in one report or two, so look for the running total.
    let t0 = Instant::now();
    let logged = |log: &str| {
        log.lines()
            .any(|l| l.contains("inputs rejected: not finite (total 2)"))
    };
    while !logged(&node.log()) && t0.elapsed() < Duration::from_secs(3) {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(logged(&node.log()), "{}", node.log());
}

#[test]
fn a_killed_sender_makes_the_input_stale_and_the_node_moves_to_the_safe_posture() {
    let (_g, dir, cfg) = scenario("stale", "wait = \"blocking\"\ninput_timeout_s = 0.2\non_stale = \"safe\"\nsafe_posture = \"midpoint\"\nsafe_speed = 5.0");
    let mut node = Proc::start("run", &dir, &["run", s(&cfg)]);
    let sender = Proc::start(
        "send",
        &dir,
        &[
            "send",
            s(&cfg),
            "--sine",
            "0.6,0.5",
            "--duration",
            "60",
            "--wait",
            "30",
        ],
    );
    let mut m = monitor(&cfg);
    assert!(
        m.wait_until(Duration::from_secs(30), |m| mode(m) == Some(Mode::Running)
            && m.status().unwrap().counters.inputs_accepted > 200),
        "the node never ran: {}",
        node.log()
    );
    let sender_pid = sender.child.id();
    sender.signal(libc::SIGKILL);
    let (status, _) = sender.wait(Duration::from_secs(2));
    assert!(status.is_some());
    assert!(
        m.wait_until(Duration::from_secs(5), |m| mode(m) == Some(Mode::StaleSafe)),
        "mode {:?}",
        mode(&m)
    );
    assert_eq!(m.status().unwrap().counters.stale_events, 1);
    // It moves to the midpoint of every actuator, within the limits, and stays there.
    let c = Config::load(&cfg).unwrap();
    let p = Pipeline::from_config(&c, &synhand::registry()).unwrap();
    let mid: Vec<f64> = p
        .command_layout()
        .iter()
        .map(|a| 0.5 * (a.limits[0] + a.limits[1]))
        .collect();
    assert!(
        m.wait_until(Duration::from_secs(10), |m| m
            .command()
            .map(|c| max_diff(&values(&c.values), &mid) < 1e-9)
            .unwrap_or(false)),
        "never reached the safe posture"
    );
    // The supervisor found the dead sender; the node runs on.
    assert!(
        m.wait_until(Duration::from_secs(10), |m| m
            .status()
            .unwrap()
            .counters
            .dead_peers
            >= 1),
        "dead peer not reported: {}",
        node.log()
    );
    assert!(node.alive());
    assert!(
        node.log()
            .contains(&format!("peer synhand send (pid {sender_pid}, started ")),
        "{}",
        node.log()
    );
}

#[test]
fn a_killed_node_restarts_and_the_hand_follows_again() {
    let (_g, dir, cfg) = scenario("restart", "wait = \"blocking\"");
    let a = dir.join("a.csv");
    let rows_a = grasp_csv(&a, &[1.0, 0.2], 100, 50);
    let b = dir.join("b.csv");
    let rows_b = grasp_csv(&b, &[-0.6, 0.5], 100, 50);
    let send = |csv: &Path| {
        let o = Command::new(env!("CARGO_BIN_EXE_synhand"))
            .args([
                "send",
                s(&cfg),
                "--csv",
                s(csv),
                "--rate",
                "1000",
                "--wait",
                "30",
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let mut sim = Proc::start("sim", &dir, &["sim-hand", s(&cfg)]);
    let node = Proc::start("run", &dir, &["run", s(&cfg)]);
    send(&a);
    let want_a = expected_command(&cfg, &rows_a);
    let mut m = monitor(&cfg);
    assert!(m.wait_until(Duration::from_secs(10), |m| m
        .state()
        .map(|s| max_diff(&values(&s.position), &want_a) < 1e-3)
        .unwrap_or(false)));

    node.signal(libc::SIGKILL);
    let _ = node.wait(Duration::from_secs(2));
    // The hand notices that commands stopped, holds, and runs on.
    assert!(
        m.wait_until(Duration::from_secs(5), |m| m
            .state()
            .map(|s| s.command_stale == 1)
            .unwrap_or(false)),
        "sim never noticed: {}",
        sim.log()
    );
    assert!(sim.alive());

    // A new node starts on the services the dead one left behind.
    let node2 = Proc::start("run2", &dir, &["run", s(&cfg)]);
    send(&b);
    // The second node started afresh from the initial posture: the pipeline maps b's rows alone.
    let want_b = expected_command(&cfg, &rows_b);
    assert!(
        m.wait_until(Duration::from_secs(10), |m| m
            .state()
            .map(|s| s.command_stale == 0 && max_diff(&values(&s.position), &want_b) < 1e-3)
            .unwrap_or(false)),
        "hand {:?} vs {want_b:?}\nnode2: {}\nsim: {}",
        m.state().map(|s| values(&s.position)),
        node2.log(),
        sim.log()
    );
}

#[test]
fn sigterm_stops_the_node_cleanly_and_releases_its_services() {
    let (_g, dir, cfg) = scenario("term", "wait = \"busy-poll\"");
    for sig in [libc::SIGTERM, libc::SIGINT] {
        let node = Proc::start("run", &dir, &["run", s(&cfg)]);
        {
            let mut m = monitor(&cfg);
            assert!(
                m.wait_until(Duration::from_secs(30), |m| m.status().is_some()),
                "no status: {}",
                node.log()
            );
        }
        node.signal(sig);
        let (status, log) = node.wait(Duration::from_secs(10));
        let status = status.expect("the node did not stop");
        assert!(status.success(), "exit {status:?}: {log}");
        assert!(log.contains(&format!("stopped by signal {sig}")), "{log}");
        // Nothing is left: the input service is gone.
        let c = Config::load(&cfg).unwrap();
        assert!(
            synhand_runtime::client::input_layout(&c).unwrap().is_none(),
            "the input service outlived the node"
        );
    }
}

#[test]
fn two_nodes_for_two_hands_run_side_by_side_and_do_not_mix() {
    let _g = serial();
    let dir = tmp("two");
    let pre = format!("t{}-two", std::process::id());
    let left = config(
        &dir,
        "left.toml",
        &format!("prefix = \"{pre}\"\nhand_id = \"left\"\nwait = \"blocking\""),
    );
    // The second hand: the Xu hand itself (no mapping), under another id.
    let right = dir.join("right.toml");
    std::fs::write(
        &right,
        format!(
            "[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\ndataset = \"xu2015\"\ncomponents = 2\n\
             [runtime]\nprefix = \"{pre}\"\nhand_id = \"right\"\nwait = \"blocking\"\n[sim]\ntime_constant_s = 0.01\nmax_velocity = 20.0\n"
        ),
    )
    .unwrap();
    let csv_l = dir.join("l.csv");
    let rows_l = grasp_csv(&csv_l, &[0.9, 0.1], 100, 50);
    let csv_r = dir.join("r.csv");
    let rows_r = grasp_csv(&csv_r, &[-0.5, 0.7], 100, 50);
    let _nl = Proc::start("run-left", &dir, &["run", s(&left)]);
    let _nr = Proc::start("run-right", &dir, &["run", s(&right)]);
    let _sl = Proc::start("sim-left", &dir, &["sim-hand", s(&left)]);
    let _sr = Proc::start("sim-right", &dir, &["sim-hand", s(&right)]);
    let sl = Proc::start(
        "send-left",
        &dir,
        &["send", s(&left), "--csv", s(&csv_l), "--wait", "30"],
    );
    let sr = Proc::start(
        "send-right",
        &dir,
        &["send", s(&right), "--csv", s(&csv_r), "--wait", "30"],
    );
    for p in [sl, sr] {
        let (st, log) = p.wait(Duration::from_secs(30));
        assert!(st.map(|s| s.success()).unwrap_or(false), "{log}");
    }
    for (cfg, rows) in [(&left, &rows_l), (&right, &rows_r)] {
        let want = expected_command(cfg, rows);
        let mut m = monitor(cfg);
        assert!(
            m.wait_until(Duration::from_secs(10), |m| m
                .state()
                .map(|s| max_diff(&values(&s.position), &want) < 1e-3)
                .unwrap_or(false)
                // Under load a node may find inputs overwritten; it uses the newest.
                && m.status().map(|s| s.counters.inputs_accepted + s.counters.inputs_missed)
                    == Some(rows.len() as u64)),
            "{}: {:?}",
            cfg.display(),
            m.status().map(|s| s.counters)
        );
    }
    // A hand that claims the id "left" but has other actuators is refused at connection: as a
    // second owner of its states, and (publishing its states elsewhere) by the command's layout.
    let wrong = dir.join("wrong.toml");
    let text = format!("[source]\nhand = \"xu-prosthetic\"\n[synergy]\nmethod = \"pca\"\ndataset = \"xu2015\"\n[runtime]\nprefix = \"{pre}\"\nhand_id = \"left\"\n");
    std::fs::write(&wrong, &text).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_synhand"))
        .args(["sim-hand", s(&wrong)])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("already has an owner"), "{err}");
    std::fs::write(
        &wrong,
        format!("{text}[runtime.services]\nstate = \"{pre}/left/state-of-another-hand\"\n"),
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_synhand"))
        .args(["sim-hand", s(&wrong)])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("belongs to another hand or layout") && err.contains("synhand.layout="),
        "{err}"
    );
}

#[test]
fn a_grasp_program_plays_online_through_the_node_onto_the_simulated_hand() {
    let (_g, dir, cfg) = scenario("play", "wait = \"blocking\"");
    let program = concat!(env!("CARGO_MANIFEST_DIR"), "/programs/reach-to-grasp.toml");
    // The offline playback of the same program: its last command.
    let offline = dir.join("offline");
    let o = Command::new(env!("CARGO_BIN_EXE_synhand"))
        .args(["play", program, "--config", s(&cfg), "-o", s(&offline)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(offline.join("commands.csv")).unwrap();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .skip(2) // the step and time columns
        .map(|v| v.parse().unwrap())
        .collect();

    let node = Proc::start("run", &dir, &["run", s(&cfg)]);
    let _sim = Proc::start("sim", &dir, &["sim-hand", s(&cfg)]);
    let o = Command::new(env!("CARGO_BIN_EXE_synhand"))
        .args([
            "play",
            program,
            "--config",
            s(&cfg),
            "--online",
            "--wait",
            "30",
        ])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{}\n{out}\nnode: {}",
        String::from_utf8_lossy(&o.stderr),
        node.log()
    );
    assert!(out.contains("inputs in"), "{out}");
    assert!(out.contains("the node answered the last input"), "{out}");
    let mut m = monitor(&cfg);
    assert!(
        m.wait_until(Duration::from_secs(10), |m| m
            .state()
            .map(|s| max_diff(&values(&s.position), &last) < 1e-3)
            .unwrap_or(false)),
        "hand {:?} vs offline {last:?}",
        m.state().map(|s| values(&s.position))
    );
    let cmd = values(&m.command().unwrap().values);
    assert!(max_diff(&cmd, &last) < 1e-6, "{cmd:?} vs {last:?}");
}

/// A field of `/proc/<pid>/...` (e.g. `VmLck:` of `status`, `policy` of `sched`), as a number.
fn proc_field(pid: u32, file: &str, key: &str) -> Option<i64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/{file}")).ok()?;
    text.lines()
        .find(|l| l.starts_with(key))?
        .split([':', ' ', '\t'])
        .filter(|t| !t.is_empty())
        .nth(1)?
        .parse()
        .ok()
}

#[test]
fn a_real_time_tuned_blocking_node_runs_a_grasp_with_what_the_kernel_granted() {
    let (_g, dir, cfg) = scenario(
        "realtime",
        "wait = \"blocking\"\n\n[runtime.realtime]\npriority = 10\ncpu = 0\nlock_memory = true\ncpu_dma_latency_us = 0\n",
    );
    let csv = dir.join("grasp.csv");
    let rows = grasp_csv(&csv, &[0.8, 0.3], 100, 50);
    let want = expected_command(&cfg, &rows);
    let node = Proc::start("run", &dir, &["run", s(&cfg)]);
    let mut m = monitor(&cfg);
    let sender = send_csv(&dir, &cfg, &csv);
    let (st, log) = sender.wait(Duration::from_secs(40));
    assert!(
        st.map(|s| s.success()).unwrap_or(false),
        "send: {log}\nnode: {}",
        node.log()
    );
    m.wait_until(Duration::from_secs(5), |m| {
        m.command()
            .map(|c| max_diff(&values(&c.values), &want) < 1e-9)
            .unwrap_or(false)
    });
    let cmd = values(&m.command().unwrap().values);
    assert!(max_diff(&cmd, &want) < 1e-9, "{cmd:?} vs {want:?}");
    // Each setting is either applied (and then visible in /proc) or warned about by name.
    let log = node.log();
    let line = log
        .lines()
        .find(|l| l.contains("real-time: "))
        .unwrap_or_else(|| panic!("no real-time line: {log}"));
    let pid = node.child.id();
    for (setting, granted) in [
        (
            "lock_memory",
            proc_field(pid, "status", "VmLck:").map(|kb| kb > 0),
        ),
        // The loop runs on the main thread: SCHED_FIFO is policy 1.
        (
            "priority = 10",
            proc_field(pid, "sched", "policy").map(|p| p == 1),
        ),
        ("cpu_dma_latency_us = 0", None),
        ("cpu = 0", None),
    ] {
        if line.contains(setting) {
            assert_ne!(
                granted,
                Some(false),
                "{setting} said applied, /proc disagrees: {line}"
            );
        } else {
            assert!(
                log.contains(&format!("warning: [runtime.realtime] {setting}")),
                "{setting} neither applied nor warned about: {log}"
            );
        }
    }
    node.signal(libc::SIGTERM);
    let (st, log) = node.wait(Duration::from_secs(5));
    assert_eq!(st.and_then(|s| s.code()), Some(0), "{log}");
}

/// `synhand status` of a config: exit status, stdout, stderr.
fn status_of(cfg: &Path) -> (bool, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_synhand"))
        .args(["status", s(cfg)])
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_second_node_or_hand_for_one_hand_is_refused_and_the_first_drives_on() {
    let (_g, dir, cfg) = scenario("owner", "wait = \"blocking\"\ninput_timeout_s = 60.0");
    // No node yet: status says so and fails.
    let (ok, _, err) = status_of(&cfg);
    assert!(!ok && err.contains("no node is running"), "{err}");

    let mut first = Proc::start("run-1", &dir, &["run", s(&cfg)]);
    let mut sim = Proc::start("sim-1", &dir, &["sim-hand", s(&cfg)]);
    let mut m = monitor(&cfg);
    assert!(
        m.wait_until(Duration::from_secs(30), |m| m.status().is_some()
            && m.state().is_some()),
        "the first node or hand never came up: {}\n{}",
        first.log(),
        sim.log()
    );
    let (ok, out, err) = status_of(&cfg);
    assert!(ok && out.contains("mode waiting"), "{out}{err}");

    // The same config again, and a node of another layout under the same hand id and prefix:
    // each refused before it touches the bus, naming the running node.
    let other = dir.join("other.toml");
    let text = std::fs::read_to_string(&cfg).unwrap();
    std::fs::write(
        &other,
        text.replace("components = 2", "components = 3") + "",
    )
    .unwrap();
    for c in [&cfg, &other] {
        let (st, log) = Proc::start("run-2", &dir, &["run", s(c)]).wait(Duration::from_secs(30));
        assert!(st.is_some_and(|s| !s.success()), "a second node ran: {log}");
        assert!(
            log.contains("already has an owner")
                && log.contains(&format!("pid {}", first.child.id()))
                && log.contains("started 20"),
            "{log}"
        );
    }
    let (st, log) =
        Proc::start("sim-2", &dir, &["sim-hand", s(&cfg)]).wait(Duration::from_secs(30));
    assert!(st.is_some_and(|s| !s.success()), "a second hand ran: {log}");
    assert!(
        log.contains("already has an owner") && log.contains(&format!("pid {}", sim.child.id())),
        "{log}"
    );

    // The first still drives the hand: a grasp sent now reaches it.
    let csv = dir.join("grasp.csv");
    let rows = grasp_csv(&csv, &[1.0, 0.2], 100, 50);
    let want = expected_command(&cfg, &rows);
    let (st, log) = send_csv(&dir, &cfg, &csv).wait(Duration::from_secs(60));
    assert!(st.is_some_and(|s| s.success()), "{log}");
    assert!(
        m.wait_until(Duration::from_secs(10), |m| m
            .state()
            .map(|s| max_diff(&values(&s.position), &want) < 1e-3)
            .unwrap_or(false)),
        "the hand did not follow the first node: {:?}",
        m.state().map(|s| values(&s.position))
    );
    assert!(first.alive() && sim.alive());

    // Once the first is gone, a new one may start.
    first.signal(libc::SIGTERM);
    let (st, log) = first.wait(Duration::from_secs(10));
    assert!(st.is_some_and(|s| s.success()), "{log}");
    let mut again = Proc::start("run-3", &dir, &["run", s(&cfg)]);
    let mut m2 = monitor(&cfg);
    assert!(
        m2.wait_until(Duration::from_secs(30), |m| mode(m) == Some(Mode::Waiting)),
        "{}",
        again.log()
    );
    assert!(again.alive());
}

#[test]
fn four_concurrent_senders_are_counted_exactly() {
    let (_g, dir, cfg) = scenario("senders", "wait = \"busy-poll\"\ninput_timeout_s = 60.0");
    let node = Proc::start("run", &dir, &["run", s(&cfg)]);
    let mut m = monitor(&cfg);
    assert!(
        m.wait_until(Duration::from_secs(30), |m| m.status().is_some()),
        "{}",
        node.log()
    );
    let per_sender = 3000u64;
    let senders: Vec<Proc> = (0..4)
        .map(|i| {
            let csv = dir.join(format!("s{i}.csv"));
            grasp_csv(&csv, &[0.2 * i as f64, 0.1], per_sender as usize - 100, 100);
            Proc::start(
                "send",
                &dir,
                &[
                    "send",
                    s(&cfg),
                    "--csv",
                    s(&csv),
                    "--rate",
                    "20000",
                    "--wait",
                    "30",
                ],
            )
        })
        .collect();
    for p in senders {
        let (st, log) = p.wait(Duration::from_secs(60));
        assert!(st.is_some_and(|s| s.success()), "{log}");
    }
    // Every input is either taken or counted missed, per sender, whatever the interleaving:
    // 4 x 3000, not the gaps between one sender's numbers and another's.
    let total = 4 * per_sender;
    m.wait_until(Duration::from_secs(10), |m| {
        m.status()
            .map(|s| s.counters.inputs_accepted + s.counters.inputs_missed)
            == Some(total)
    });
    let c = m.status().unwrap().counters;
    assert_eq!(c.inputs_accepted + c.inputs_missed, total, "{c:?}");
    assert_eq!(
        c.rejected_not_finite + c.rejected_length + c.rejected_range + c.rejected_foreign,
        0
    );
}

#[test]
fn a_crashed_sender_is_reported_even_when_another_process_cleaned_it_up_first() {
    let (_g, dir, cfg) = scenario("dead", "wait = \"blocking\"\ninput_timeout_s = 60.0");
    let node = Proc::start("run", &dir, &["run", s(&cfg), "--quiet"]);
    let mut m = monitor(&cfg);
    assert!(
        m.wait_until(Duration::from_secs(30), |m| m.status().is_some()),
        "{}",
        node.log()
    );
    let sender = Proc::start(
        "send",
        &dir,
        &[
            "send",
            s(&cfg),
            "--sine",
            "0.5,1",
            "--duration",
            "60",
            "--wait",
            "30",
        ],
    );
    assert!(
        m.wait_until(Duration::from_secs(30), |m| m
            .status()
            .is_some_and(|s| s.counters.inputs_accepted > 50)),
        "{}",
        node.log()
    );
    sender.signal(libc::SIGKILL);
    let _ = sender.wait(Duration::from_secs(5));
    // Another iceoryx2 process starts at once and removes the dead node before the node's
    // supervisor looks (iceoryx2 cleans dead nodes up on node creation).
    let mut other = Monitor::new(
        synhand_core::wire::Services::new(&Config::load(&cfg).unwrap().runtime, "someone-else"),
        "someone-else".into(),
    )
    .unwrap();
    let _ = other.connect();
    assert!(
        m.wait_until(Duration::from_secs(10), |m| m
            .status()
            .is_some_and(|s| s.counters.dead_peers == 1)),
        "{:?}",
        m.status().map(|s| s.counters)
    );
    // Once, not again.
    std::thread::sleep(Duration::from_millis(1500));
    assert_eq!(m.status().unwrap().counters.dead_peers, 1);
}

/// A recorded landmark stream drives a `keypoints` node (`send --keypoints`): the recording's
/// columns (MediaPipe order, with `t`) are matched by name to a MANO-order node, its commands
/// equal the offline pipeline's, and a degenerate frame is refused, counted, and the command held.
#[test]
fn a_keypoints_recording_drives_a_teleoperation_node() {
    let _g = serial();
    let dir = tmp("keypoints");
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/keypoints-allegro.toml"
    ))
    .unwrap()
    .replace("order = \"mediapipe\"", "order = \"mano\"");
    let cfg = dir.join("teleop.toml");
    std::fs::write(
        &cfg,
        format!(
            "{base}\n[runtime]\nprefix = \"t{}-kp\"\nwait = \"blocking\"\ninput_timeout_s = 5.0\n",
            std::process::id()
        ),
    )
    .unwrap();
    let config = Config::load(&cfg).unwrap();
    let reg = synhand::registry();
    let mut offline = Pipeline::from_config(&config, &reg).unwrap();
    let mut ik = synhand_keypoints::KeypointsSource::new(
        offline.source_hand(),
        &synhand_keypoints::KeypointsParams::default(),
    )
    .unwrap();
    // the recording: MediaPipe order with a time column, a hand closing, at 30 Hz
    let mp_names: Vec<String> = synhand_keypoints::input_names(
        synhand_keypoints::Order::Mediapipe,
        synhand_keypoints::Frame::Align,
    );
    let mut csv = format!("t,{}\n", mp_names.join(","));
    let mut frames = Vec::new();
    for i in 0..30 {
        let s = i as f64 / 29.0;
        let mut q = vec![0.0; 20];
        q[..4].copy_from_slice(&[-0.7, 1.3, -0.3, 0.3]);
        for f in 1..5 {
            for k in 1..4 {
                q[4 * f + k] = 0.1 + s;
            }
        }
        let lm = ik.ik().model_landmarks(&q).unwrap();
        let row: Vec<f64> = lm
            .iter()
            .flat_map(|p| [p.x, p.y + 0.3, p.z + 0.5])
            .collect();
        csv += &format!(
            "{},{}\n",
            i as f64 / 30.0,
            row.iter()
                .map(|v| format!("{v}"))
                .collect::<Vec<_>>()
                .join(",")
        );
        frames.push(row);
    }
    // a degenerate frame last: every landmark at one point
    csv += &format!("1.0,{}\n", vec!["0.1"; 63].join(","));
    let rec = dir.join("landmarks.csv");
    std::fs::write(&rec, csv).unwrap();
    // what the node should command: the offline pipeline over the good frames, in MANO order
    let mano_names = offline.source().input_names().to_vec();
    let mut want = vec![0.0; offline.target_hand().n_actuators()];
    for f in &frames {
        let u: Vec<f64> = mano_names
            .iter()
            .map(|n| f[mp_names.iter().position(|m| m == n).unwrap()])
            .collect();
        offline.step(&u, &mut want).unwrap();
    }

    let node = Proc::start("run", &dir, &["run", s(&cfg)]);
    let t0 = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_synhand"))
        .args(["send", s(&cfg), "--keypoints", s(&rec), "--wait", "30"])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stderr),
        node.log()
    );
    let mut m = monitor(&cfg);
    let ok = m.wait_until(Duration::from_secs(10), |m| {
        m.status().is_some_and(|s| s.counters.step_errors == 1)
    });
    assert!(
        ok,
        "counters: {:?}\n{}",
        m.status().map(|s| s.counters),
        node.log()
    );
    let c = m.status().unwrap().counters;
    assert_eq!(c.inputs_accepted + c.inputs_missed, 31);
    let cmd = m.command().unwrap();
    // the refused frame's command holds the last good frame's values
    assert_eq!(cmd.input_seq, 31);
    assert!(
        max_diff(&values(&cmd.values), &want) < 1e-6,
        "{:?} vs {want:?}",
        values(&cmd.values)
    );
    // the rows were paced by their `t` column (about a second), not by --rate
    assert!(t0.elapsed() > Duration::from_millis(900));
}

/// Online contact stop: `play --online` of the close-on-can program against a `sim-hand` that
/// holds the can. The simulated fingers stop at the surface and say so, the node holds them
/// from the hand's state, the same digits touch as offline, and no finger ever goes more than
/// 1 mm into the can.
#[test]
fn close_until_contact_plays_online_with_the_same_digits_touching() {
    let _g = serial();
    let dir = tmp("online-contact");
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/muscle-shadow-can.toml"
    ))
    .unwrap();
    let cfg = dir.join("can.toml");
    std::fs::write(
        &cfg,
        format!(
            "{base}\n[runtime]\nprefix = \"t{}-oc\"\nwait = \"blocking\"\ninput_timeout_s = 5.0\n\n[sim]\ntime_constant_s = 0.005\nmax_velocity = 8.0\n",
            std::process::id()
        ),
    )
    .unwrap();
    let program = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/programs/muscle-close-on-can.toml"
    );
    let config = Config::load(&cfg).unwrap();
    let object = config.object.unwrap();
    let reg = synhand::registry();
    let hand = reg.build_hand(&config.target).unwrap();
    let _node = Proc::start("run", &dir, &["run", s(&cfg)]);
    let _sim = Proc::start("sim", &dir, &["sim-hand", s(&cfg)]);
    let play = Command::new(env!("CARGO_BIN_EXE_synhand"))
        .args([
            "play",
            program,
            "--config",
            s(&cfg),
            "--online",
            "--json",
            "--wait",
            "30",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // While it plays: every state the hand publishes, checked against the can.
    let mut m = monitor(&cfg);
    let radii: Vec<Vec<f64>> = hand
        .finger_chains(&vec![0.0; hand.n_actuators()])
        .unwrap()
        .iter()
        .map(|c| c.capsule_radii(synhand_core::contact::DEFAULT_FINGER_RADIUS))
        .collect();
    let mut deepest = f64::INFINITY;
    let mut states = 0;
    let t0 = Instant::now();
    let mut play = play;
    while play.try_wait().unwrap().is_none() && t0.elapsed() < Duration::from_secs(60) {
        let _ = m.connect();
        m.poll();
        if let Some(st) = m.state() {
            let q = values(&st.position);
            if q.len() == hand.n_actuators() {
                for (c, r) in hand.finger_chains(&q).unwrap().iter().zip(&radii) {
                    deepest = deepest.min(object.clearance(&c.points, r));
                }
                states += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let out = play.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let steps = report["contact_steps"].as_array().unwrap();
    assert_eq!(steps.len(), 1, "{report}");
    let set = |v: &serde_json::Value| {
        let mut n: Vec<String> = v
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap().to_string())
            .collect();
        n.sort();
        n
    };
    let offline = set(&steps[0]["offline_touched"]);
    assert!(offline.len() >= 2, "{report}");
    assert_eq!(set(&steps[0]["held"]), offline, "{report}");
    assert!(
        report["holds"].as_u64().unwrap() >= offline.len() as u64,
        "{report}"
    );
    assert!(states > 100, "only {states} states seen");
    assert!(
        deepest > -1e-3,
        "a finger went {:.2} mm into the can",
        -deepest * 1e3
    );
    // the open step released every finger: the last command is the offline playback's
    let d = report["max_difference_from_offline"].as_f64().unwrap();
    assert!(
        d < 1e-9,
        "the last command differs from offline by {d}: {report}"
    );
}

/// The EMG controller as a node's stage: a desired synergy posture streamed to a node running
/// `emg-lti-track` is reached, and the node publishes the tracking error with its postures
/// (`synhand status --json`).
#[test]
fn a_node_tracks_a_desired_synergy_posture_and_reports_its_error() {
    let _g = serial();
    let dir = tmp("track");
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/emg-lti-track.toml"
    ))
    .unwrap()
    .replace(
        "models/",
        concat!(env!("CARGO_MANIFEST_DIR"), "/configs/models/"),
    );
    let cfg = dir.join("track.toml");
    std::fs::write(
        &cfg,
        format!(
            "{base}\n[runtime]\nprefix = \"t{}-track\"\nwait = \"blocking\"\ninput_timeout_s = 5.0\n",
            std::process::id()
        ),
    )
    .unwrap();
    let sigma_d = [0.3, -0.2, 0.1, 0.05, -0.1];
    let csv = dir.join("sigma_d.csv");
    let row = sigma_d.map(|v| v.to_string()).join(",");
    std::fs::write(
        &csv,
        format!(
            "sigma_d1,sigma_d2,sigma_d3,sigma_d4,sigma_d5\n{}",
            format!("{row}\n").repeat(500)
        ),
    )
    .unwrap();
    let node = Proc::start("run", &dir, &["run", s(&cfg)]);
    // postures arrive while the node steps: subscribe before sending
    let mut m = monitor(&cfg);
    m.wait_until(Duration::from_secs(30), |m| m.status().is_some());
    let send = Proc::start(
        "send",
        &dir,
        &[
            "send",
            s(&cfg),
            "--csv",
            s(&csv),
            "--rate",
            "100",
            "--wait",
            "30",
        ],
    );
    let mut errors = Vec::new();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(20) {
        m.poll();
        if let Some(p) = m.posture() {
            if p.input_seq > 0 && errors.last().map(|(seq, _)| *seq) != Some(p.input_seq) {
                errors.push((p.input_seq, p.tracking_error));
            }
            if p.input_seq == 500 {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let (status, log) = send.wait(Duration::from_secs(10));
    assert!(status.is_some_and(|s| s.success()), "{log}\n{}", node.log());
    let (first, last) = (errors.first().unwrap(), errors.last().unwrap());
    assert_eq!(last.0, 500, "{}", node.log());
    assert!(
        first.1 > 1e-2 && last.1 < 1e-6,
        "tracking error {first:?} -> {last:?}"
    );
    let st = Command::new(env!("CARGO_BIN_EXE_synhand"))
        .args(["status", s(&cfg), "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert!(v["tracking_error"].as_f64().unwrap() < 1e-6, "{v}");
}

/// The messages of one channel of an MCAP recording, as JSON, in file order.
fn mcap_channel(bytes: &[u8], channel: &str) -> Vec<serde_json::Value> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic.ends_with(&format!("/{channel}")))
        .map(|m| {
            assert_eq!(m.channel.message_encoding, "json");
            assert_eq!(
                m.channel.schema.as_ref().map(|s| s.encoding.as_str()),
                Some("jsonschema")
            );
            serde_json::from_slice(&m.data).unwrap()
        })
        .collect()
}

/// `synhand run --record` writes every input, command, posture, state and status with its
/// stamp and names to MCAP (JSON with JSON Schemas), misses none, and `synhand replay` of its
/// inputs drives a fresh node to the same command.
#[test]
fn a_recorded_run_holds_every_message_and_replays_into_a_fresh_node() {
    let (_g, dir, cfg) = scenario("record", "wait = \"busy-poll\"");
    let csv = dir.join("grasp.csv");
    let rows = grasp_csv(&csv, &[1.1, 0.3], 300, 100);
    let want = expected_command(&cfg, &rows);
    let mcap_path = dir.join("run.mcap");

    let node = Proc::start("run", &dir, &["run", s(&cfg), "--record", s(&mcap_path)]);
    let sim = Proc::start("sim", &dir, &["sim-hand", s(&cfg)]);
    let mut sender = send_csv(&dir, &cfg, &csv);
    let mut m = monitor(&cfg);
    let t0 = Instant::now();
    while sender.alive() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let (st, log) = sender.wait(Duration::from_secs(1));
    assert!(
        st.is_some_and(|s| s.success()),
        "send: {log}\nnode: {}",
        node.log()
    );
    assert!(
        m.wait_until(Duration::from_secs(10), |m| m
            .state()
            .is_some_and(|st| max_diff(&values(&st.position), &want) < 1e-3)),
        "the hand did not reach the command; sim: {}",
        sim.log()
    );
    std::thread::sleep(Duration::from_millis(300)); // a few status messages more
    drop(sim);
    node.signal(libc::SIGINT);
    let (st, log) = node.wait(Duration::from_secs(10));
    assert!(st.is_some_and(|s| s.success()), "node: {log}");
    assert!(log.contains("none missed"), "{log}");
    assert!(!dir.read_dir().unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .ends_with(".partial")));

    let bytes = std::fs::read(&mcap_path).unwrap();
    let inputs = mcap_channel(&bytes, "input");
    assert_eq!(inputs.len(), rows.len(), "every input is recorded");
    for (k, (i, r)) in inputs.iter().zip(&rows).enumerate() {
        assert_eq!(i["header"]["seq"], k as u64 + 1);
        assert_eq!(i["name"], serde_json::json!(["z1", "z2"]));
        let v: Vec<f64> = serde_json::from_value(i["value"].clone()).unwrap();
        assert_eq!(&v, r, "input {k} is recorded exactly");
    }
    let commands = mcap_channel(&bytes, "command");
    assert!(commands.len() >= rows.len(), "{} commands", commands.len());
    let seqs: Vec<u64> = commands
        .iter()
        .map(|c| c["header"]["seq"].as_u64().unwrap())
        .collect();
    assert!(
        seqs.windows(2).all(|w| w[1] == w[0] + 1),
        "commands in order, none missing"
    );
    assert_eq!(commands[0]["name"][0], "joint_0.0");
    let last_running = commands
        .iter()
        .rev()
        .find(|c| c["mode"] == "running")
        .unwrap();
    let pos: Vec<f64> = serde_json::from_value(last_running["position"].clone()).unwrap();
    assert!(max_diff(&pos, &want) < 1e-12, "{pos:?} vs {want:?}");
    assert_eq!(commands.last().unwrap()["mode"], "stopped");
    let states = mcap_channel(&bytes, "state");
    let postures = mcap_channel(&bytes, "posture");
    let statuses = mcap_channel(&bytes, "status");
    assert!(!states.is_empty() && !postures.is_empty() && !statuses.is_empty());
    // the source (Xu) hand's joints, named
    assert_eq!(
        postures[0]["name"].as_array().unwrap().len(),
        postures[0]["position"].as_array().unwrap().len()
    );
    assert_eq!(postures[0]["name"][0], "T_rot");
    assert_eq!(
        statuses.last().unwrap()["counters"]["inputs_accepted"]
            .as_u64()
            .unwrap()
            + statuses.last().unwrap()["counters"]["inputs_missed"]
                .as_u64()
                .unwrap(),
        rows.len() as u64
    );
    // the schema, again at the status rate for late subscribers
    assert!(!mcap_channel(&bytes, "schema").is_empty());

    // Replayed into a fresh node: the inputs alone, at their recorded pace.
    let node = Proc::start("run2", &dir, &["run", s(&cfg)]);
    let mut m = monitor(&cfg);
    assert!(m.wait_until(Duration::from_secs(20), |m| m.schema().is_some()));
    let o = Command::new(env!("CARGO_BIN_EXE_synhand"))
        .args(["replay", s(&mcap_path), "--only", "input", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["published"]["input"], rows.len() as u64, "{r}");
    // 400 inputs sent at 1 kHz take at least 0.35 s to replay
    assert!(r["seconds"].as_f64().unwrap() > 0.35, "{r}");
    assert!(
        m.wait_until(Duration::from_secs(10), |m| m
            .command()
            .is_some_and(|c| max_diff(&values(&c.values), &want) < 1e-12)),
        "the replayed inputs did not give the recorded command; node: {}",
        node.log()
    );
}
