//! `synhand bench-bridges`: end-to-end latency and sustained rate through each path to a node:
//! its iceoryx2 services directly, two Zenoh bridges over loopback TCP, and the ROS 2 bridge
//! (`--ros2`, inside a network namespace), measured in one run against one node.

use serde_json::json;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;
use synhand_core::{Config, Error};
use synhand_runtime::bench::{percentile, PingPong};

/// Latency and rate through each path to a node (build with --release).
#[derive(clap::Args, Debug, Clone)]
pub struct BenchBridgesArgs {
    pub config: PathBuf,
    /// Rate of the latency runs, Hz.
    #[arg(long, default_value = "1000")]
    pub rate: f64,
    /// Seconds of each latency run.
    #[arg(long, default_value = "5")]
    pub seconds: f64,
    /// Rates of the sustained-rate sweep, Hz.
    #[arg(long, value_delimiter = ',', default_value = "1000,2000,5000")]
    pub sweep: Vec<f64>,
    /// Seconds of each sweep run.
    #[arg(long, default_value = "2")]
    pub sweep_seconds: f64,
    /// Also through the ROS 2 bridge. DDS discovers by multicast on every interface, so this
    /// refuses to run outside a network namespace of its own (`apps/ros2/bench.sh` makes one).
    #[arg(long)]
    pub ros2: bool,
    #[arg(long)]
    pub json: bool,
}

struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        unsafe { libc::kill(self.0.id() as i32, libc::SIGINT) };
        let t0 = std::time::Instant::now();
        while t0.elapsed() < Duration::from_secs(5) {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(args: &[String]) -> Result<Proc, Error> {
    let exe = std::env::current_exe().map_err(|e| Error::io("synhand", e))?;
    Command::new(&exe)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .map(Proc)
        .map_err(|e| Error::io(&exe, e))
}

/// The network interfaces of this process's namespace besides its own (loopback, `synhand*`),
/// from `/proc/net/dev` (per namespace, unlike `/sys/class/net`).
fn foreign_interfaces() -> Vec<String> {
    std::fs::read_to_string("/proc/net/dev")
        .map(|t| {
            t.lines()
                .skip(2)
                .filter_map(|l| l.split(':').next().map(|n| n.trim().to_string()))
                .filter(|n| n != "lo" && !n.starts_with("synhand"))
                .collect()
        })
        .unwrap_or_default()
}

fn figures(path: &str, rate: f64, mut pp: PingPong) -> serde_json::Value {
    pp.latency.sort_by(f64::total_cmp);
    let l = &pp.latency;
    json!({
        "path": path, "rate_hz": rate, "sent": pp.sent, "answered": l.len(),
        "on_time": pp.on_time,
        "p50_us": percentile(l, 50.0), "p99_us": percentile(l, 99.0),
        "max_us": l.last().copied().unwrap_or(f64::NAN),
        "sustained": pp.sent > 0 && l.len() as f64 >= 0.999 * pp.sent as f64
            && percentile(l, 99.0) < 1e6 / rate,
    })
}

impl BenchBridgesArgs {
    pub fn run(self) -> Result<(), Error> {
        if self.ros2 {
            let other = foreign_interfaces();
            if !other.is_empty() {
                return Err(Error::io(
                    "--ros2",
                    format!(
                        "DDS would discover over {}: run inside a network namespace of its own (apps/ros2/bench.sh)",
                        other.join(", ")
                    ),
                ));
            }
        }
        let pid = std::process::id();
        let hand = format!("bb-{pid}");
        let (pa, pb) = (format!("bbA-{pid}"), format!("bbB-{pid}"));
        let load = |prefix: &str| -> Result<Config, Error> {
            crate::runtime::load(&self.config, Some(hand.clone()), Some(prefix.to_string()))
        };
        let (ca, cb) = (load(&pa)?, load(&pb)?);
        let cfg = self.config.to_string_lossy().to_string();
        let top = self.sweep.iter().copied().fold(self.rate, f64::max);
        let base = |role: &str, prefix: &str| -> Vec<String> {
            vec![
                role.into(),
                cfg.clone(),
                "--hand-id".into(),
                hand.clone(),
                "--prefix".into(),
                prefix.into(),
            ]
        };
        let mut run = base("run", &pa);
        run.extend(["--quiet".into(), "--rate".into(), top.to_string()]);
        let _node = spawn(&run)?;
        let err = |e: synhand_runtime::RuntimeError| Error::io(&self.config, e);
        let mut out = Vec::new();
        let mut measure =
            |path: &str,
             f: &dyn Fn(f64, f64) -> Result<PingPong, synhand_runtime::RuntimeError>|
             -> Result<(), Error> {
                eprintln!("{path}: latency at {} Hz for {} s", self.rate, self.seconds);
                out.push(figures(
                    path,
                    self.rate,
                    f(self.rate, self.seconds).map_err(err)?,
                ));
                for &r in &self.sweep {
                    eprintln!("{path}: {r} Hz for {} s", self.sweep_seconds);
                    let mut v = figures(path, r, f(r, self.sweep_seconds).map_err(err)?);
                    v["sweep"] = json!(true);
                    out.push(v);
                }
                Ok(())
            };
        measure("iceoryx2 (the node's services)", &|r, s| {
            synhand_runtime::bench::ping_pong(&ca, r, s, 0.5)
        })?;
        {
            let port = {
                let l =
                    std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| Error::io("tcp", e))?;
                l.local_addr().map_err(|e| Error::io("tcp", e))?.port()
            };
            let mut a = base("bridge", &pa);
            a.splice(1..1, ["zenoh".to_string()]);
            a.extend([
                "--side".into(),
                "node".into(),
                "--listen".into(),
                format!("tcp/127.0.0.1:{port}"),
            ]);
            let mut b = base("bridge", &pb);
            b.splice(1..1, ["zenoh".to_string()]);
            b.extend([
                "--side".into(),
                "remote".into(),
                "--connect".into(),
                format!("tcp/127.0.0.1:{port}"),
            ]);
            let _ba = spawn(&a)?;
            std::thread::sleep(Duration::from_millis(500));
            let _bb = spawn(&b)?;
            measure("Zenoh (two bridges over loopback TCP)", &|r, s| {
                synhand_runtime::bench::ping_pong(&cb, r, s, 0.5)
            })?;
        }
        if self.ros2 {
            let _bridge = spawn(&base("ros2", &pa))?;
            measure(
                "ROS 2 (the bridge, DDS over the namespace's veth)",
                &|r, s| synhand_ros2::bench::ping_pong(&ca, r, s, 0.5),
            )?;
        }
        if self.json {
            super::print_json(&json!({
                "config": self.config, "machine": crate::bench::cpu_model(), "cores": std::thread::available_parallelism().map_or(1, |n| n.get()), "figures": out,
            }));
        } else {
            for f in &out {
                println!(
                    "  {:<52} {:>6} Hz  p50 {:>8.1} us  p99 {:>8.1} us  answered {}/{}{}",
                    f["path"].as_str().unwrap_or(""),
                    f["rate_hz"],
                    f["p50_us"].as_f64().unwrap_or(f64::NAN),
                    f["p99_us"].as_f64().unwrap_or(f64::NAN),
                    f["answered"],
                    f["sent"],
                    if f["sweep"] == true {
                        if f["sustained"] == true {
                            "  sustained"
                        } else {
                            "  not sustained"
                        }
                    } else {
                        ""
                    }
                );
            }
        }
        Ok(())
    }
}
