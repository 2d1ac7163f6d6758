//! `synhand record` and `synhand replay`: a hand's services to an MCAP file and back
//! ([`synhand_runtime::record`], [`synhand_runtime::replay`]); `synhand run --record` records
//! from inside the node's process, on a thread of its own.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use synhand_core::{wire::Services, Config, Error};
use synhand_runtime::record::{RecordReport, Recorder};
use synhand_runtime::replay::{ReplayOptions, ReplayReport};
use synhand_runtime::signals;

/// Record a hand's services (input, command, posture, state, status, schema) to MCAP.
#[derive(clap::Args, Debug, Clone)]
pub struct RecordArgs {
    pub config: PathBuf,
    /// The MCAP file to write (through a temporary file, renamed when done).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Stop after this many seconds (default: at SIGINT or SIGTERM).
    #[arg(long = "duration", value_name = "DURATION", allow_hyphen_values = true, value_parser = crate::args::seconds)]
    pub duration_s: Option<f64>,
    #[arg(long)]
    pub hand_id: Option<String>,
    #[arg(long)]
    pub prefix: Option<String>,
    /// Print the counts as JSON (stdout) when done.
    #[arg(long)]
    pub json: bool,
}

/// Publish an MCAP recording again, at its original rate.
#[derive(clap::Args, Debug, Clone)]
pub struct ReplayArgs {
    pub recording: PathBuf,
    /// Only these channels (comma-separated: input, command, posture, state, status, schema).
    #[arg(long, value_delimiter = ',')]
    pub only: Option<Vec<String>>,
    /// Playback speed (2: twice as fast).
    #[arg(long, default_value = "1", allow_hyphen_values = true)]
    pub speed: f64,
    /// Print the counts as JSON (stdout) when done.
    #[arg(long)]
    pub json: bool,
}

/// A recorder of `config`'s hand running on a thread of its own until `stop` is set.
pub struct RecorderThread {
    stop: Arc<AtomicBool>,
    handle: std::thread::JoinHandle<Result<RecordReport, Error>>,
}

impl RecorderThread {
    /// Starts recording `config`'s hand (its `[runtime]` services) to `output`; refuses an
    /// output that is one of `inputs`.
    pub fn start(config: &Config, output: &Path, inputs: &[&Path]) -> Result<Self, Error> {
        synhand_core::output::refuse_inputs(output, inputs)?;
        let hand_id = synhand_runtime::hand_id(config);
        let services = Services::new(&config.runtime, &hand_id);
        let names: Vec<String> = crate::registry()
            .build_hand(&config.source)?
            .actuators()
            .iter()
            .map(|a| a.name.clone())
            .collect();
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let flag = stop.clone();
        let out = output.to_path_buf();
        let output = output.to_path_buf();
        let handle = std::thread::Builder::new()
            .name("synhand-recorder".into())
            .spawn(move || {
                let err = |e: synhand_runtime::RuntimeError| Error::io(&output, e);
                let rec = Recorder::new(&services, &hand_id, names, &output).and_then(|mut r| {
                    r.connect_now()?;
                    Ok(r)
                });
                let _ = ready_tx.send(rec.as_ref().err().map(|e| e.to_string()));
                rec.map_err(err)?
                    .run(Duration::from_millis(1), || flag.load(Ordering::Relaxed))
                    .map_err(err)
            })
            .map_err(|e| Error::io(&out, e))?;
        if let Ok(Some(m)) = ready_rx.recv() {
            return Err(Error::io(&out, m));
        }
        Ok(Self { stop, handle })
    }

    /// Stops, drains what is left and finishes the file.
    pub fn finish(self) -> Result<RecordReport, Error> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle
            .join()
            .map_err(|_| Error::io("synhand-recorder", "the recorder thread panicked"))?
    }
}

/// What a recording holds, for a person.
pub fn print_record_report(r: &RecordReport) {
    let list = |m: &std::collections::BTreeMap<String, u64>| {
        m.iter()
            .map(|(k, v)| format!("{v} {k}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let missed: u64 = r.missed.values().sum();
    let before: u64 = r.before_start.values().sum();
    eprintln!(
        "recorded to {}: {}; {}{}",
        r.path.display(),
        if r.messages.is_empty() {
            "nothing".into()
        } else {
            list(&r.messages)
        },
        if missed == 0 {
            "none missed".into()
        } else {
            format!("MISSED {}", list(&r.missed))
        },
        if before == 0 {
            String::new()
        } else {
            format!(
                " (published before the recorder started: {})",
                list(&r.before_start)
            )
        }
    );
}

impl RecordArgs {
    /// `synhand record`.
    pub fn run(self) -> Result<(), Error> {
        signals::install();
        let config = crate::runtime::load(&self.config, self.hand_id.clone(), self.prefix.clone())?;
        let rec = RecorderThread::start(&config, &self.output, &[&self.config])?;
        let t0 = Instant::now();
        while !signals::stop_requested()
            && self
                .duration_s
                .is_none_or(|d| t0.elapsed().as_secs_f64() < d)
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        let r = rec.finish()?;
        if self.json {
            super::print_json(&r);
        } else {
            print_record_report(&r);
        }
        Ok(())
    }
}

impl ReplayArgs {
    /// `synhand replay`.
    pub fn run(self) -> Result<(), Error> {
        signals::install();
        if let Some(o) = &self.only {
            for c in o {
                if !synhand_runtime::record::CHANNELS.contains(&c.as_str()) {
                    return Err(Error::io(
                        "--only",
                        format!(
                            "`{c}` is not a channel; the channels are {}",
                            synhand_runtime::record::CHANNELS.join(", ")
                        ),
                    ));
                }
            }
        }
        let opts = ReplayOptions {
            only: self.only.clone(),
            speed: self.speed,
        };
        let r: ReplayReport =
            synhand_runtime::replay::replay(&self.recording, &opts, signals::stop_requested)
                .map_err(|e| Error::io("synhand replay", e))?;
        if self.json {
            super::print_json(&r);
        } else {
            eprintln!(
                "replayed {} in {:.2} s: {}",
                self.recording.display(),
                r.seconds,
                r.published
                    .iter()
                    .map(|(k, v)| format!("{v} {k}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        Ok(())
    }
}
