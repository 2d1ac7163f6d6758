//! The subcommands of `synhand`, grouped by what they work on: each module holds a command's
//! arguments (clap) and its body together. `main.rs` only lists the commands and dispatches.
//! The groups with much code of their own keep their subcommands beside it: [`crate::emg`],
//! [`crate::grasp`], [`crate::grasp_net`], [`crate::muscle`], [`crate::runtime`].

pub mod bench;
#[cfg(feature = "zenoh")]
pub mod bench_bridges;
#[cfg(feature = "zenoh")]
pub mod bridge;
pub mod figures;
pub mod glove;
pub mod hands;
pub mod mapping;
pub mod node;
pub mod play;
pub mod record;
#[cfg(feature = "ros2")]
pub mod ros2;
pub mod synergies;
pub mod view;

use std::path::Path;
use synhand_core::{AngleUnit, Error, PostureSet};

/// `--posture`: `zero`, `midpoint`, or (with `allow_values`) comma-separated actuator values.
pub fn parse_posture(arg: &str, allow_values: bool) -> Result<synhand_core::InitialPosture, Error> {
    use synhand_core::{InitialPosture, NamedPosture};
    match arg {
        "zero" => Ok(InitialPosture::Named(NamedPosture::Zero)),
        "midpoint" => Ok(InitialPosture::Named(NamedPosture::Midpoint)),
        list if allow_values => list
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map(InitialPosture::Values)
            .map_err(|_| {
                Error::io(
                    "--posture",
                    format!("`{list}`: expected zero, midpoint or comma-separated numbers"),
                )
            }),
        other => Err(Error::io(
            "--posture",
            format!("`{other}`: expected zero or midpoint"),
        )),
    }
}

/// The posture table a command reads: `--data`, `--units`, `--sets` (shared by `eval` and
/// `compare`).
#[derive(clap::Args, Debug, Clone)]
pub struct TableArgs {
    /// A posture table (CSV path) or a shipped dataset name.
    #[arg(long)]
    pub data: String,
    /// Unit of the table's angles (for CSV paths).
    #[arg(long, value_parser = ["rad", "deg"])]
    pub units: Option<String>,
    /// Keep only rows whose `set` column is one of these.
    #[arg(long, value_delimiter = ',')]
    pub sets: Option<Vec<i64>>,
}

impl TableArgs {
    /// The table (a shipped dataset or a CSV in `--units`), restricted to `--sets`, on `hand`;
    /// what is poor about it is printed as warnings.
    pub fn read(
        &self,
        reg: &synhand_core::Registry,
        hand: &dyn synhand_core::HandKinematics,
    ) -> Result<PostureSet, Error> {
        let set = match reg.dataset(&self.data) {
            Some(ds) => PostureSet::parse(ds.csv, Path::new(ds.origin), ds.unit, hand)?,
            None => PostureSet::read(
                Path::new(&self.data),
                if self.units.as_deref() == Some("deg") {
                    AngleUnit::Deg
                } else {
                    AngleUnit::Rad
                },
                hand,
            )?,
        };
        let set = match &self.sets {
            Some(s) => set.select_sets(s)?,
            None => set,
        };
        for w in set.warnings() {
            eprintln!("warning: {w}");
        }
        Ok(set)
    }
}

/// A bridge between the bus and another transport, as [`bridge_loop`] drives it.
#[cfg(any(feature = "ros2", feature = "zenoh"))]
pub trait Carrier {
    /// Carries what waits on either side; how many messages moved.
    fn poll(&mut self) -> Result<usize, synhand_runtime::RuntimeError>;
    /// The last message it refused, and why.
    fn last_refusal(&self) -> Option<&str>;
}

/// The arguments every bridge takes.
#[cfg(any(feature = "ros2", feature = "zenoh"))]
#[derive(clap::Args, Debug, Clone)]
pub struct BridgeArgs {
    pub config: std::path::PathBuf,
    #[arg(long)]
    pub hand_id: Option<String>,
    #[arg(long)]
    pub prefix: Option<String>,
    /// Record everything the hand's local services carry to this MCAP file meanwhile.
    #[arg(long)]
    pub record: Option<std::path::PathBuf>,
    /// Print the bridge's counters as JSON (stdout) when stopped.
    #[arg(long)]
    pub json: bool,
}

#[cfg(any(feature = "ros2", feature = "zenoh"))]
impl BridgeArgs {
    /// The config with `--hand-id` and `--prefix` applied (and the signal handlers installed).
    pub fn load(&self) -> Result<synhand_core::Config, Error> {
        synhand_runtime::signals::install();
        crate::runtime::load(&self.config, self.hand_id.clone(), self.prefix.clone())
    }

    /// Runs `bridge` until SIGINT or SIGTERM, sleeping `idle` when nothing moved and printing
    /// each new refusal (at most once a second) as `who: ...`, with `--record` recording the
    /// local services meanwhile; then prints what `counters` says of it.
    pub fn serve<B: Carrier, C: serde::Serialize + std::fmt::Debug>(
        &self,
        config: &synhand_core::Config,
        bridge: &mut B,
        who: &str,
        idle: std::time::Duration,
        counters: impl FnOnce(&mut B) -> Result<C, synhand_runtime::RuntimeError>,
    ) -> Result<(), Error> {
        let recorder = match &self.record {
            Some(out) => Some(record::RecorderThread::start(config, out, &[&self.config])?),
            None => None,
        };
        let mut last_note = std::time::Instant::now();
        let mut said: Option<String> = None;
        while !synhand_runtime::signals::stop_requested() {
            if bridge.poll().map_err(|e| Error::io(&self.config, e))? == 0 {
                std::thread::sleep(idle);
            }
            if last_note.elapsed() > std::time::Duration::from_secs(1) {
                last_note = std::time::Instant::now();
                if bridge.last_refusal() != said.as_deref() {
                    if let Some(r) = bridge.last_refusal() {
                        eprintln!("{who}: {r}");
                    }
                    said = bridge.last_refusal().map(str::to_string);
                }
            }
        }
        let c = counters(bridge).map_err(|e| Error::io(&self.config, e))?;
        if let Some(r) = recorder {
            record::print_record_report(&r.finish()?);
        }
        if self.json {
            print_json(&c);
        } else {
            eprintln!("{who}: stopped: {c:?}");
        }
        Ok(())
    }
}

pub fn print_json(v: &impl serde::Serialize) {
    println!("{}", serde_json::to_string_pretty(v).unwrap_or_default());
}

/// A report (a JSON object) as text, one `key: value` line each, for a person: numbers to four
/// significant digits, lists of numbers on one line, nested objects indented. `--json` prints
/// the same report as JSON.
pub fn print_report(v: &serde_json::Value, indent: &str) {
    fn scalar(v: &serde_json::Value) -> Option<String> {
        match v {
            serde_json::Value::Number(n) => Some(match n.as_f64() {
                Some(x) if n.is_f64() => format!("{x:.4}"),
                _ => n.to_string(),
            }),
            serde_json::Value::String(s) => Some(s.clone()),
            serde_json::Value::Bool(b) => Some(b.to_string()),
            serde_json::Value::Null => Some("none".into()),
            _ => None,
        }
    }
    let Some(o) = v.as_object() else {
        println!("{indent}{}", scalar(v).unwrap_or_else(|| v.to_string()));
        return;
    };
    for (k, x) in o {
        if let Some(s) = scalar(x) {
            println!("{indent}{k}: {s}");
        } else if let Some(a) = x.as_array() {
            if a.is_empty() {
                println!("{indent}{k}: none");
            } else if let Some(items) = a.iter().map(scalar).collect::<Option<Vec<_>>>() {
                println!("{indent}{k}: {}", items.join(", "));
            } else {
                println!("{indent}{k}:");
                for item in a {
                    let row = item
                        .as_array()
                        .and_then(|p| p.iter().map(scalar).collect::<Option<Vec<_>>>())
                        .or_else(|| {
                            item.as_object().and_then(|o| {
                                o.iter()
                                    .map(|(k, x)| scalar(x).map(|s| format!("{k} {s}")))
                                    .collect::<Option<Vec<_>>>()
                            })
                        });
                    match row {
                        Some(row) => println!("{indent}  {}", row.join(", ")),
                        None => print_report(item, &format!("{indent}  ")),
                    }
                }
            }
        } else {
            println!("{indent}{k}:");
            print_report(x, &format!("{indent}  "));
        }
    }
}
