//! The `synhand` command line.

use clap::{Parser, Subcommand};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use synhand::{bench, demo, io, registry, show};
use synhand_core::{
    reconstruct, AngleUnit, Config, Error, Pipeline, PostureSet, Section, SectionKind,
    SynergySource,
};

#[derive(Parser)]
#[command(
    name = "synhand",
    version,
    about = "Device-independent synergy control of robot hands"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the registered hands, synergy methods, mappings and datasets.
    Hands,
    /// Inspect a hand.
    Hand {
        #[command(subcommand)]
        what: HandCommand,
    },
    /// Build the pipeline a config describes and print the fully resolved config.
    Check { config: PathBuf },
    /// Fit the config's synergy source and save its model.
    Fit {
        config: PathBuf,
        /// Where to write the model (JSON).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Print machine-readable results.
        #[arg(long)]
        json: bool,
    },
    /// Reconstruct a posture table through a fitted source: per-posture errors and xi (Eq. 18).
    Eval {
        /// A config, or a model saved by `synhand fit`.
        source: PathBuf,
        /// A posture table (CSV path) or a shipped dataset name.
        #[arg(long)]
        data: String,
        /// Unit of the table's angles (for CSV paths).
        #[arg(long, value_parser = ["rad", "deg"])]
        units: Option<String>,
        /// Keep only rows whose `set` column is one of these.
        #[arg(long, value_delimiter = ',')]
        sets: Option<Vec<i64>>,
        /// Encode within the joint limits (Xu et al., Eq. 19).
        #[arg(long)]
        within_limits: bool,
        #[arg(long)]
        json: bool,
    },
    /// Reconstruct one posture table through several configs' synergy sources, side by side
    /// (e.g. PCA and GPLVM): per-posture errors and xi, degrees.
    Compare {
        #[arg(required = true)]
        configs: Vec<PathBuf>,
        /// A shipped dataset name or a CSV path.
        #[arg(long)]
        data: String,
        #[arg(long, value_parser = ["rad", "deg"])]
        units: Option<String>,
        #[arg(long, value_delimiter = ',')]
        sets: Option<Vec<i64>>,
        #[arg(long)]
        json: bool,
    },
    /// Run a config's pipeline over an inputs CSV and write the target commands.
    Map {
        config: PathBuf,
        #[arg(long)]
        input: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
    },
    /// The main job on shipped defaults: fit PCA, map a synergy trajectory onto Allegro.
    Demo {
        /// Output directory.
        #[arg(short, long, default_value = "out/demo")]
        output: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// How well each config's mapping moves the robot's virtual sphere as the human one moves
    /// (HANDS.DVI §4.1): the first synergies alone and one mixed trajectory.
    Fidelity {
        /// One or more configs (e.g. the virtual-sphere mapping and its baselines).
        #[arg(required = true)]
        configs: Vec<PathBuf>,
        /// How many synergies to activate one at a time.
        #[arg(long, default_value_t = 3)]
        synergies: usize,
        #[arg(long)]
        json: bool,
    },
    /// S_r = J_r# A_r K_c A_h# J_h S_h (HANDS.DVI Eq. 13), k_sc and both spheres at given postures.
    SynergyMap {
        config: PathBuf,
        /// Source-hand actuator values (rad, comma-separated); default: the source's decode of z = 0.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_parser = synhand::args::finite)]
        qh: Option<Vec<f64>>,
        /// Target-hand actuator values (rad, comma-separated); default: [pipeline] initial_target.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_parser = synhand::args::finite)]
        qr: Option<Vec<f64>>,
        #[arg(long)]
        json: bool,
    },
    /// Play a grasp program offline (target commands as CSV and one picture per step), or
    /// online: publish its inputs in real time to a running `synhand run` node of the config.
    Play {
        program: PathBuf,
        #[arg(long)]
        config: PathBuf,
        /// Send the program's inputs to the config's running node instead of stepping here.
        #[arg(long)]
        online: bool,
        /// With --online: seconds to wait for the node.
        #[arg(long, default_value = "10", value_parser = synhand::args::seconds)]
        wait: f64,
        /// Output directory (commands.csv, steps.svg).
        #[arg(short, long, default_value = "out/play")]
        output: PathBuf,
        /// `azimuth,elevation` in degrees for the pictures.
        #[arg(long, default_value = "30,25", allow_hyphen_values = true)]
        view: String,
        /// Print the playback's report (steps, contacts, each grasp's quality and squeeze) as
        /// JSON.
        #[arg(long)]
        json: bool,
    },
    /// Regenerate the README's example pictures: the reach-to-grasp program on every example hand.
    Examples {
        #[arg(short, long, default_value = "apps/synhand/docs")]
        output: PathBuf,
    },
    /// The PCA and GPLVM pictures (Xu et al. Fig. 3-4) on the shipped table's three sets, as SVG.
    SynergyFigures {
        #[arg(short, long, default_value = "apps/synhand/docs")]
        output: PathBuf,
    },
    /// Run the node: compose the config's pipeline, take inputs over iceoryx2, publish commands.
    Run {
        config: PathBuf,
        /// Override `[runtime] wait`: busy-poll or blocking.
        #[arg(long, value_parser = synhand::runtime::parse_wait)]
        wait: Option<synhand_core::WaitMode>,
        /// Override `[runtime] spin_before_s` (blocking mode).
        #[arg(long, allow_hyphen_values = true)]
        spin_before: Option<f64>,
        /// Override `[pipeline] rate_hz`.
        #[arg(long, allow_hyphen_values = true)]
        rate: Option<f64>,
        /// Override `[runtime] hand_id`.
        #[arg(long)]
        hand_id: Option<String>,
        /// Override `[runtime] prefix`.
        #[arg(long)]
        prefix: Option<String>,
        /// Override `[runtime.realtime] priority`: SCHED_FIFO priority of the control loop.
        #[arg(long, value_parser = clap::value_parser!(u8).range(1..=99))]
        priority: Option<u8>,
        /// Override `[runtime.realtime] cpu`: pin the control loop to this CPU.
        #[arg(long)]
        cpu: Option<usize>,
        /// Set `[runtime.realtime] lock_memory`: mlockall once configured.
        #[arg(long)]
        lock_memory: bool,
        /// Override `[runtime.realtime] cpu_dma_latency_us`: hold this PM QoS request (µs).
        #[arg(long, value_parser = clap::value_parser!(u32).range(0..=i32::MAX as i64))]
        cpu_dma_latency_us: Option<u32>,
        /// No messages from the supervisor on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// A simulated hand: follows the commands of the config's target hand, publishes joint states.
    SimHand {
        config: PathBuf,
        #[arg(long)]
        hand_id: Option<String>,
        #[arg(long)]
        prefix: Option<String>,
    },
    /// Publish inputs to a running node: from a CSV file, stdin, or a sine or ramp generator.
    Send {
        config: PathBuf,
        /// One input per row, in the node's input order (optional header row of names).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// One input per line of stdin, comma-separated.
        #[arg(long)]
        stdin: bool,
        /// `AMPLITUDE,FREQUENCY_HZ`
        #[arg(long, allow_hyphen_values = true)]
        sine: Option<String>,
        /// `FROM,TO,SECONDS`
        #[arg(long, allow_hyphen_values = true)]
        ramp: Option<String>,
        /// Drive only this input component (0-based) with --sine or --ramp; the others stay 0.
        #[arg(long)]
        component: Option<usize>,
        #[arg(long, default_value = "1000", allow_hyphen_values = true, value_parser = synhand::args::rate)]
        rate: f64,
        /// Seconds a generator runs.
        #[arg(long, allow_hyphen_values = true, value_parser = synhand::args::seconds)]
        duration: Option<f64>,
        /// Seconds to wait for the node.
        #[arg(long, default_value = "10", allow_hyphen_values = true, value_parser = synhand::args::seconds)]
        wait: f64,
        /// Send rows of the wrong length or with non-finite values (to test a node's defences).
        #[arg(long)]
        unchecked: bool,
        #[arg(long)]
        hand_id: Option<String>,
        #[arg(long)]
        prefix: Option<String>,
    },
    /// The running node's mode and counters, and the hand's last state.
    Status {
        config: PathBuf,
        #[arg(long)]
        hand_id: Option<String>,
        #[arg(long)]
        prefix: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Measure the runtime across processes: end-to-end latency and the highest sustained step rate.
    BenchRuntime {
        /// The node's config.
        #[arg(default_value = "apps/synhand/configs/demo.toml")]
        config: PathBuf,
        /// Seconds of the latency run.
        #[arg(long, default_value = "10", value_parser = synhand::args::seconds)]
        seconds: f64,
        #[arg(long, default_value = "1000", value_parser = synhand::args::rate)]
        rate: f64,
        /// Rates of the sweep, Hz.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "1000,2000,5000,10000,20000,50000",
            value_parser = synhand::args::rate
        )]
        sweep: Vec<f64>,
        #[arg(long, default_value = "1", value_parser = synhand::args::seconds)]
        sweep_seconds: f64,
        /// Also measure blocking mode with this `spin_before_s` (seconds; 0: don't).
        #[arg(long, default_value = "3e-4", value_parser = synhand::args::seconds_or_zero)]
        spin_before: f64,
        /// Only this wait mode.
        #[arg(long, value_parser = synhand::runtime::parse_wait)]
        wait: Option<synhand_core::WaitMode>,
        /// Also measure each mode with the node real-time tuned: `cpu_dma_latency_us = 0`,
        /// `lock_memory`, `priority = 80` (blocking mode only), pinned to the last CPU while the
        /// benchmark keeps to CPU 0 (needs root, or CAP_SYS_NICE and CAP_IPC_LOCK; what is
        /// refused is warned about).
        #[arg(long)]
        realtime: bool,
        #[arg(long)]
        json: bool,
    },
    /// The peer `bench-runtime` measures the bare transport with: answers each input at once.
    #[command(hide = true)]
    BenchEcho {
        config: PathBuf,
        #[arg(long, value_parser = synhand::runtime::parse_wait)]
        wait: synhand_core::WaitMode,
        #[arg(long)]
        hand_id: String,
    },
    /// The EMG-driven LTI synergy model.
    #[command(name = "emg-lti")]
    EmgLti {
        #[command(subcommand)]
        what: EmgCommand,
    },
    /// The neural grasp net (Ficuciello et al.): generate grasps, train, evaluate, predict,
    /// reach to grasp.
    #[command(name = "grasp-net")]
    GraspNet {
        #[command(subcommand)]
        what: GraspNetCommand,
    },
    /// The muscle model (Flavigné and Perdereau).
    Muscle {
        #[command(subcommand)]
        what: MuscleCommand,
    },
    /// Grasps judged by mechanics: contacts, grasp matrix, force closure, ε, the quasi-static
    /// model and the squeeze (SynGrasp's analysis; HANDS.DVI §4).
    Grasp {
        #[command(subcommand)]
        what: synhand::grasp::GraspCommand,
    },
    /// Time the hot paths (build with --release).
    Bench {
        /// Fewer iterations (a smoke run).
        #[arg(long)]
        quick: bool,
        /// Only the grasp-analysis figures.
        #[arg(long)]
        grasp_only: bool,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum EmgCommand {
    /// Write a seeded synthetic recording from a known system, in the real-data CSV format:
    /// emg.csv (t, 8 raw channels at 1 kHz), glove.csv (t, 22 joints in radians at 90 Hz),
    /// truth.json (the system and its glove basis).
    Synthesize {
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value_t = 8)]
        order: usize,
        #[arg(long, default_value_t = 30)]
        trials: usize,
        /// The folder to write into (created).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Identify the model (subspace + prediction error, order chosen on validation data), report
    /// its fit, and step the output-regulation controller.
    Identify(synhand::emg::IdentifyArgs),
}

#[derive(Subcommand)]
enum GraspNetCommand {
    /// Close the DEXMART-like hand on every object (36 synergy grasps, 48 training grasps, 8
    /// held-out grasps), stopping each link at contact: grasps.csv (radians, contacts) and one
    /// SVG contact sheet per set.
    Generate {
        /// The folder to write into (created).
        #[arg(short, long)]
        output: PathBuf,
        /// Picture view: azimuth,elevation in degrees.
        #[arg(long, default_value = "-60,25")]
        view: String,
    },
    /// Generate the grasps, compute the synergies (PCA, 3), train the 3-5-3 net by
    /// Levenberg-Marquardt, and report the held-out errors (Eq. 3).
    Train {
        /// Seeds the 70/15/15 split and the Nguyen-Widrow initial weights.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Save the model as JSON.
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Held-out errors (Eq. 3) of a saved model (default: the shipped one), or their spread over
    /// training seeds 1..=N.
    Evaluate {
        #[arg(long, conflicts_with = "seeds")]
        model: Option<PathBuf>,
        #[arg(long)]
        seeds: Option<u64>,
        /// Also draw the generated and the net's executed grasps of the held-out objects, side
        /// by side, to this SVG (the paper's Fig. 6).
        #[arg(long, conflicts_with = "seeds")]
        svg: Option<PathBuf>,
        /// Picture view: azimuth,elevation in degrees.
        #[arg(long, default_value = "-60,25")]
        view: String,
        #[arg(long)]
        json: bool,
    },
    /// The net's synergy weights and posture for one object (beside the generator's grasp).
    Predict {
        #[arg(long)]
        model: Option<PathBuf>,
        #[command(flatten)]
        object: synhand::grasp_net::ObjectArgs,
        #[arg(long)]
        json: bool,
    },
    /// The reach to grasp (c_bar -> open hand in 3 s -> grasp in 3 s, alpha linear) through a
    /// config's pipeline onto its target hand, one sample per step at the config's rate, as CSV.
    Reach {
        #[arg(long, default_value = "apps/synhand/configs/grasp-net.toml")]
        config: PathBuf,
        #[command(flatten)]
        object: synhand::grasp_net::ObjectArgs,
        #[arg(short, long)]
        output: PathBuf,
    },
}

#[derive(Subcommand)]
enum MuscleCommand {
    /// Solve the primary synergy matrix (22 DoFs x 29 muscles) from its constraint file by LP,
    /// and report which constraints bind.
    Solve {
        /// A constraint file (default: the shipped synergy-plugins/muscle/data/primary.toml).
        #[arg(long)]
        constraints: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// The 33 Feix taxonomy grasps through the muscle model on Shadow: a posture table (CSV) and
    /// a contact sheet (SVG).
    Grasps {
        #[arg(short, long, default_value = "out/grasps")]
        output: PathBuf,
        /// `azimuth,elevation` in degrees.
        #[arg(long, default_value = "30,25", allow_hyphen_values = true)]
        view: String,
        #[arg(long)]
        json: bool,
    },
    /// The paper's §IV grasps (palmar pinch, tripod, tripod without the index, large diameter,
    /// fixed hook) against a 33 mm can on Shadow: which digits touched, against the expected.
    Scenes {
        /// Also draw the final postures with the can (scenes.svg) here.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// `azimuth,elevation` in degrees (default: along the can's axis).
        #[arg(long, default_value = "90,0", allow_hyphen_values = true)]
        view: String,
        #[arg(long)]
        json: bool,
    },
    /// Execute one grasp request against the can: from the open hand, linear in parameter
    /// space, each finger stopping at its first contact.
    Grasp {
        /// A taxonomy grasp: id (1-33) or name ("tripod", "large diameter").
        grasp: Option<String>,
        /// Raw parameters instead: power,fingers,opposition,closure,adduction in [0, 1].
        #[arg(long, allow_hyphen_values = true)]
        parameters: Option<String>,
        /// The contact scheme: the digits that must touch (`thumb,middle`); it also says which
        /// fingers take part.
        #[arg(long)]
        contact: Option<String>,
        /// Take a §IV scene's request and can (see `synhand muscle scenes`); flags override.
        #[arg(long)]
        scene: Option<String>,
        /// The can's centre in the palm frame, millimetres: normal,distal,radial.
        #[arg(long, allow_hyphen_values = true)]
        at: Option<String>,
        /// The palm axis the can's axis lies along: normal, distal or radial (default radial).
        #[arg(long)]
        axis: Option<String>,
        /// Start parameters (default: the target's, with closure 0 and adduction 0).
        #[arg(long, allow_hyphen_values = true)]
        from: Option<String>,
        /// Also draw the final posture with the can (scenes.svg) here.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// `azimuth,elevation` in degrees (default: along the can's axis).
        #[arg(long, default_value = "90,0", allow_hyphen_values = true)]
        view: String,
        #[arg(long)]
        json: bool,
    },
}

#[derive(Subcommand)]
enum HandCommand {
    /// Draw several hands side by side, at one scale, to an SVG contact sheet.
    Sheet {
        /// Registered hand names, .urdf paths or configs.
        #[arg(required = true)]
        hands: Vec<String>,
        #[arg(short, long)]
        output: PathBuf,
        /// `azimuth,elevation` in degrees.
        #[arg(long, default_value = "30,25", allow_hyphen_values = true)]
        view: String,
        /// `zero` (clamped into the limits) or `midpoint`.
        #[arg(long, default_value = "midpoint")]
        posture: String,
        #[arg(long, default_value_t = 4)]
        columns: usize,
    },
    /// Joints, limits, couplings, and the reference points at q = 0.
    Show {
        /// A registered hand name, a .urdf path, or a config (.toml; its target hand).
        hand: String,
        #[arg(long)]
        json: bool,
        /// Also draw the hand to this SVG file.
        #[arg(long)]
        render: Option<PathBuf>,
        /// Viewpoint for --render: `azimuth,elevation` in degrees.
        #[arg(long, default_value = "30,25", allow_hyphen_values = true)]
        view: String,
        /// Posture for --render: `zero` (clamped into the limits), `midpoint`, or actuator values in rad, comma-separated.
        #[arg(long, default_value = "zero", allow_hyphen_values = true)]
        posture: String,
    },
}

/// The control loops of `synhand run` stay off the heap: see `synhand_runtime::rt_alloc`.
#[global_allocator]
static ALLOC: synhand_runtime::rt_alloc::RtAlloc = synhand_runtime::rt_alloc::RtAlloc;

fn main() -> ExitCode {
    // Die quietly when the reader of stdout goes away (`synhand ... | head`), as Unix tools do,
    // instead of panicking on a failed print.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    // Long GPLVM fits show a progress bar on a terminal.
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        synhand_gplvm::set_progress_factory(Box::new(|n| {
            let bar = indicatif::ProgressBar::new(n);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "GPLVM fit {bar:40} {pos}/{len} iterations, -log L per datum = {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            Box::new(move |i, nll| {
                bar.set_position(i);
                bar.set_message(format!("{nll:.4}"));
                if i >= n {
                    bar.finish_and_clear();
                }
            })
        }));
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `--posture`: `zero`, `midpoint`, or (with `allow_values`) comma-separated actuator values.
fn parse_posture(arg: &str, allow_values: bool) -> Result<synhand_core::InitialPosture, Error> {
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

/// `--data` (a shipped dataset name or a CSV path, in `--units`), restricted to `--sets`.
fn read_table(
    reg: &synhand_core::Registry,
    data: &str,
    units: Option<&str>,
    sets: Option<&[i64]>,
    hand: &dyn synhand_core::HandKinematics,
) -> Result<PostureSet, Error> {
    let set = match reg.dataset(data) {
        Some(ds) => PostureSet::parse(ds.csv, Path::new(ds.origin), ds.unit, hand)?,
        None => PostureSet::read(
            Path::new(data),
            if units == Some("deg") {
                AngleUnit::Deg
            } else {
                AngleUnit::Rad
            },
            hand,
        )?,
    };
    let set = match sets {
        Some(s) => set.select_sets(s)?,
        None => set,
    };
    for w in set.warnings() {
        eprintln!("warning: {w}");
    }
    Ok(set)
}

fn print_json(v: &impl serde::Serialize) {
    println!("{}", serde_json::to_string_pretty(v).unwrap_or_default());
}

fn run(cli: Cli) -> Result<(), Error> {
    let reg = registry();
    match cli.command {
        Command::Hands => {
            println!("hands:");
            for (n, d) in reg.hands() {
                println!("  {n:<16} {d}");
            }
            println!("synergy methods:");
            for (n, d) in reg.synergies() {
                println!("  {n:<16} {d}");
            }
            println!("mappings:");
            for (n, d) in reg.mappings() {
                println!("  {n:<16} {d}");
            }
            println!("datasets:");
            for d in reg.datasets() {
                println!("  {:<16} {} (hand `{}`)", d.name, d.description, d.hand);
            }
        }
        Command::Hand {
            what:
                HandCommand::Show {
                    hand,
                    json,
                    render,
                    view,
                    posture,
                },
        } => {
            let h = show::resolve_hand(&hand, &reg)?;
            let s = show::summarize(h.as_ref())?;
            if let Some(out) = &render {
                let view =
                    synhand_render::View::parse(&view).map_err(|e| Error::io("--view", e))?;
                let init = parse_posture(&posture, true)?;
                let q = init
                    .resolve(h.actuators())
                    .map_err(|e| Error::io("--posture", e))?;
                let fig = synhand_render::figure(h.as_ref(), &q, format!("{hand} ({posture})"))?;
                if fig.segments.is_empty() && fig.points.is_empty() {
                    return Err(Error::io(
                        out,
                        format!(
                            "hand `{}` has no geometry to draw (a joint-space hand)",
                            h.name()
                        ),
                    ));
                }
                synhand_core::output::write_atomic(out, synhand_render::svg(&fig, &view))?;
                eprintln!("drawing written to {}", out.display());
            }
            if json {
                print_json(&s);
            } else {
                print!("{}", show::render(&s));
            }
        }
        Command::Hand {
            what:
                HandCommand::Sheet {
                    hands,
                    output,
                    view,
                    posture,
                    columns,
                },
        } => {
            let view = synhand_render::View::parse(&view).map_err(|e| Error::io("--view", e))?;
            let init = parse_posture(&posture, false)?;
            let mut frames = Vec::new();
            for name in &hands {
                let h = show::resolve_hand(name, &reg)?;
                let q = init
                    .resolve(h.actuators())
                    .map_err(|e| Error::io("--posture", e))?;
                frames.push(synhand_render::figure(h.as_ref(), &q, name.clone())?);
            }
            if let Some(d) = output.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(d).map_err(|e| Error::io(d, e))?;
            }
            synhand_core::output::write_atomic(
                &output,
                synhand_render::contact_sheet(&frames, &view, columns),
            )?;
            println!("{} hands drawn to {}", frames.len(), output.display());
        }
        Command::Check { config } => {
            let c = Config::load(&config)?;
            let p = Pipeline::from_config(&c, &reg)?;
            // What `run` and `sim-hand` check before they touch the bus, checked here too.
            let rt = |e: synhand_runtime::RuntimeError| match e {
                synhand_runtime::RuntimeError::Config(e) => Error::Config(e),
                synhand_runtime::RuntimeError::Synhand(e) => e,
                other => Error::io(&config, other),
            };
            synhand_runtime::check_node(&c, &p).map_err(rt)?;
            synhand_runtime::check_sim(&c, p.target_hand().as_ref()).map_err(rt)?;
            println!("# {}: OK. source hand `{}` ({} actuators) -> {} -> {} -> target hand `{}` ({} actuators)",
                config.display(), p.source_hand().name(), p.source_hand().n_actuators(), p.source().method(), p.mapping().method(), p.target_hand().name(), p.target_hand().n_actuators());
            println!("# resolved config:");
            print!("{}", c.resolved());
        }
        Command::Fit {
            config,
            output,
            json,
        } => {
            let c = Config::load(&config)?;
            let hand = reg.build_hand(&c.source)?;
            let src = reg.build_synergy(&c.synergy, &hand)?;
            let model = src.model_json().ok_or_else(|| {
                Error::io(
                    &config,
                    format!("method `{}` has no fitted model to save", src.method()),
                )
            })?;
            if let Some(o) = &output {
                synhand_core::output::refuse_inputs(o, &[&config])?;
                synhand_core::output::write_model(o, &model)?;
            }
            let report = src.fit_report().unwrap_or(json!({}));
            for w in report["warnings"].as_array().into_iter().flatten() {
                eprintln!("warning: {}", w.as_str().unwrap_or_default());
            }
            if json {
                print_json(&json!({ "config": config, "model": output, "fit": report }));
            } else {
                println!("fitted `{}` on hand `{}`", src.method(), hand.name());
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).unwrap_or_default()
                );
                if let Some(o) = output {
                    println!("model written to {}", o.display());
                }
            }
        }
        Command::Eval {
            source,
            data,
            units,
            sets,
            within_limits,
            json,
        } => {
            let (hand, mut src): (_, Box<dyn SynergySource>) =
                if source.extension().and_then(|e| e.to_str()) == Some("json") {
                    let text = synhand_core::output::read_input(&source)
                        .map_err(|e| Error::io(&source, e))?;
                    let v: serde_json::Value =
                        serde_json::from_str(&text).map_err(|e| Error::io(&source, e))?;
                    let hand_name = v["hand"]
                        .as_str()
                        .ok_or_else(|| Error::io(&source, "the model names no `hand`"))?;
                    let hand = reg.build_hand(&Section::named(SectionKind::Source, hand_name))?;
                    // Any model `fit` saves: dispatch on its `method`.
                    let src: Box<dyn SynergySource> =
                        match v["method"].as_str() {
                            Some("pca") => {
                                Box::new(synhand_pca::PcaSource::load(&source, hand.as_ref())?)
                            }
                            Some("gplvm") => {
                                Box::new(synhand_gplvm::GplvmSource::load(&source, hand.as_ref())?)
                            }
                            other => {
                                return Err(Error::io(
                                    &source,
                                    format!(
                                    "a model of method {}; `eval` reads the models `synhand fit` \
                                     saves (pca, gplvm); for another method give its config",
                                    other.map(|m| format!("`{m}`")).unwrap_or("(none named)".into())
                                ),
                                ))
                            }
                        };
                    (hand, src)
                } else {
                    let c = Config::load(&source)?;
                    let hand = reg.build_hand(&c.source)?;
                    let src = reg.build_synergy(&c.synergy, &hand)?;
                    (hand, src)
                };
            let set = read_table(
                &reg,
                &data,
                units.as_deref(),
                sets.as_deref(),
                hand.as_ref(),
            )?;
            let limits: Vec<[f64; 2]> = hand.actuators().iter().map(|a| a.limits).collect();
            let r = reconstruct(src.as_mut(), &set, within_limits.then_some(&limits[..]))?;
            let report = src.fit_report().unwrap_or(json!({}));
            if json {
                print_json(&json!({
                    "method": src.method(),
                    "hand": hand.name(),
                    "data": data,
                    "postures": set.len(),
                    "within_limits": within_limits,
                    "fit": report,
                    "xi_rad": r.xi_rad,
                    "xi_deg": r.xi_deg,
                    "cup_error_deg": set.metadata("label").and_then(|l| l.iter().position(|x| x == "cup")).map(|i| r.errors_rad[i].1.to_degrees()),
                    "errors": r.errors_rad.iter().map(|(l, e)| json!({"posture": l, "error_rad": e, "error_deg": e.to_degrees()})).collect::<Vec<_>>(),
                }));
            } else {
                println!(
                    "{} on `{}`: {} postures{}",
                    src.method(),
                    hand.name(),
                    set.len(),
                    if within_limits {
                        ", encoded within the joint limits (Eq. 19)"
                    } else {
                        ""
                    }
                );
                if let Some(e) = report.get("eta") {
                    println!("eta = {e}");
                }
                for (l, e) in &r.errors_rad {
                    println!("  {l:<12} |error| = {:>8.3} deg", e.to_degrees());
                }
                println!("xi = {:.3} deg ({:.5} rad)", r.xi_deg, r.xi_rad);
            }
        }
        Command::Compare {
            configs,
            data,
            units,
            sets,
            json,
        } => {
            let mut columns = Vec::new();
            let mut labels = Vec::new();
            for c in &configs {
                let cfg = Config::load(c)?;
                let hand = reg.build_hand(&cfg.source)?;
                let mut src = reg.build_synergy(&cfg.synergy, &hand)?;
                let set = read_table(
                    &reg,
                    &data,
                    units.as_deref(),
                    sets.as_deref(),
                    hand.as_ref(),
                )?;
                let r = reconstruct(src.as_mut(), &set, None)?;
                labels = set
                    .labels
                    .iter()
                    .zip(
                        set.metadata("label")
                            .map(|l| l.to_vec())
                            .unwrap_or_else(|| vec![String::new(); set.len()]),
                    )
                    .map(|(a, b)| format!("{a} {b}"))
                    .collect();
                columns.push((c.display().to_string(), src.method().to_string(), r));
            }
            if json {
                print_json(
                    &columns
                        .iter()
                        .map(|(c, m, r)| json!({"config": c, "method": m, "xi_deg": r.xi_deg, "errors_deg": r.errors_rad.iter().map(|e| e.1.to_degrees()).collect::<Vec<_>>()}))
                        .collect::<Vec<_>>(),
                );
            } else {
                print!("{:<22}", "posture (error, deg)");
                for (_, m, _) in &columns {
                    print!(" {m:>10}");
                }
                println!();
                for (i, l) in labels.iter().enumerate() {
                    print!("{l:<22}");
                    for (_, _, r) in &columns {
                        print!(" {:>10.2}", r.errors_rad[i].1.to_degrees());
                    }
                    println!();
                }
                print!("{:<22}", "xi (Eq. 18)");
                for (_, _, r) in &columns {
                    print!(" {:>10.2}", r.xi_deg);
                }
                println!();
                for (c, m, _) in &columns {
                    println!("  {m}: {c}");
                }
            }
        }
        Command::SynergyFigures { output } => {
            std::fs::create_dir_all(&output).map_err(|e| Error::io(&output, e))?;
            let mut svs = Vec::new();
            for (tag, sets) in [
                ("sets1", vec![1]),
                ("sets12", vec![1, 2]),
                ("sets123", vec![1, 2, 3]),
            ] {
                let mut parts = Vec::new();
                for m in ["pca", "gplvm"] {
                    let path =
                        PathBuf::from(format!("apps/synhand/configs/synergies/xu-{m}-{tag}.toml"));
                    let cfg = Config::load(&path)?;
                    let hand = reg.build_hand(&cfg.source)?;
                    let src = reg.build_synergy(&cfg.synergy, &hand)?;
                    let ds = reg
                        .dataset("xu2015")
                        .ok_or_else(|| Error::io("xu2015", "not registered"))?;
                    let set =
                        PostureSet::parse(ds.csv, Path::new(ds.origin), ds.unit, hand.as_ref())?
                            .select_sets(&sets)?;
                    parts.push((m, hand, src, set));
                }
                let label = format!(
                    "sets {}",
                    sets.iter()
                        .map(|s| s.to_string())
                        .collect::<Vec<_>>()
                        .join("+")
                );
                for (m, hand, mut src, set) in parts {
                    let file = output.join(format!("{m}-{tag}.svg"));
                    let svg = if m == "gplvm" {
                        let cfgp = Config::load(format!(
                            "apps/synhand/configs/synergies/xu-gplvm-{tag}.toml"
                        ))?;
                        let h = reg.build_hand(&cfgp.source)?;
                        let model: synhand_gplvm::GplvmModel =
                            serde_json::from_value(src.model_json().unwrap_or_default())
                                .map_err(|e| Error::io(&file, e))?;
                        let g = synhand_gplvm::GplvmSource::new(model, h.as_ref())?;
                        synhand::figures::latent_space(
                            &g,
                            &set.labels,
                            &format!("GPLVM latent space, {label} ({} postures)", set.len()),
                        )
                    } else {
                        if let Some(r) = src.fit_report() {
                            let sv: Vec<f64> = r["singular_values_deg"]
                                .as_array()
                                .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
                                .unwrap_or_default();
                            svs.push((label.clone(), sv));
                        }
                        synhand::figures::actuation_zone(
                            src.as_mut(),
                            hand.as_ref(),
                            &set,
                            &format!("PCA actuation zone, {label} (midpoint centring)"),
                        )
                    };
                    synhand_core::output::write_atomic(&file, svg)?;
                    println!("  -> {}", file.display());
                }
            }
            let file = output.join("pca-singular-values.svg");
            synhand_core::output::write_atomic(&file, synhand::figures::singular_values(&svs))?;
            println!("  -> {}", file.display());
        }
        Command::Map {
            config,
            input,
            output,
        } => {
            io::refuse_inputs(&output, &[&config, &input])?;
            let c = Config::load(&config)?;
            let mut p = Pipeline::from_config(&c, &reg)?;
            let names = p.source().input_names().to_vec();
            let inputs = io::read_inputs(&input, &names)?;
            let mut cmd = vec![0.0; p.target_hand().n_actuators()];
            let mut rows = Vec::with_capacity(inputs.len());
            let mut clamped = 0;
            for (i, u) in inputs.iter().enumerate() {
                let r = p
                    .step(u, &mut cmd)
                    .map_err(|e| Error::io(&input, format!("data row {}: {e}", i + 1)))?;
                clamped += (r.clamped > 0) as usize;
                rows.push(cmd.clone());
            }
            let acts: Vec<String> = p
                .target_hand()
                .actuators()
                .iter()
                .map(|a| a.name.clone())
                .collect();
            io::write_commands(&output, &acts, p.dt(), &rows)?;
            println!(
                "{} steps -> {} ({} steps clamped to the limits of `{}`)",
                rows.len(),
                output.display(),
                clamped,
                p.target_hand().name()
            );
        }
        Command::Demo { output, json } => {
            let s = demo::run(&output, &reg)?;
            if json {
                print_json(&s);
            } else {
                println!("synhand demo ({})", s.config);
                println!("  {} synergies of `{}` fitted by {} on {} postures: eta = {:.2}%, xi = {:.2} deg", s.components, s.source_hand, s.method, s.postures_fitted, 100.0 * s.eta, s.xi_deg);
                println!(
                    "  trajectory through {} encoded grasps: {}",
                    s.grasps_visited.len(),
                    s.grasps_visited.join(", ")
                );
                println!("  mapped joint to joint onto `{}`: {} steps ({:.2} s at 1 kHz), {} steps clamped, max limit violation {}", s.target_hand, s.steps, s.duration_s, s.steps_clamped, s.max_limit_violation);
                println!("  mean step time {:.2} us", s.mean_step_us);
                println!("  commands written to {}", s.commands);
            }
        }
        Command::Fidelity {
            configs,
            synergies,
            json,
        } => {
            let mut reports = Vec::new();
            for c in &configs {
                let cfg = Config::load(c)?;
                let mut p = Pipeline::from_config(&cfg, &reg)?;
                let opts = synhand_virtual_sphere::fidelity::FidelityOptions {
                    synergies,
                    ..Default::default()
                };
                let r = synhand_virtual_sphere::fidelity::fidelity(&mut p, opts)?;
                reports.push(json!({ "config": c, "report": r }));
                if !json {
                    println!(
                        "{}: `{}` -> {} -> `{}`",
                        c.display(),
                        r.source_hand,
                        r.mapping,
                        r.target_hand
                    );
                    println!(
                        "  spheres at start: human r = {:.4} m, robot r = {:.4} m",
                        r.human_sphere_start.radius, r.robot_sphere_start.radius
                    );
                    println!(
                        "  {:<24} {:>10} {:>10} {:>10} {:>10} {:>10} {:>8} {:>8}",
                        "trajectory",
                        "angle deg",
                        "max deg",
                        "omega err",
                        "rdot err",
                        "residual",
                        "k_sc",
                        "clamped"
                    );
                    for t in &r.trajectories {
                        println!(
                            "  {:<24} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>8.3} {:>8}",
                            t.trajectory,
                            t.linear_velocity_angle_deg,
                            t.linear_velocity_angle_max_deg,
                            t.omega_relative_error,
                            t.rdot_relative_error,
                            t.residual_relative,
                            t.k_sc_start,
                            t.steps_clamped
                        );
                    }
                }
            }
            if json {
                print_json(&reports);
            }
        }
        Command::SynergyMap {
            config,
            qh,
            qr,
            json,
        } => {
            let cfg = Config::load(&config)?;
            let mut p = Pipeline::from_config(&cfg, &reg)?;
            let sh = p.source_hand().clone();
            let th = p.target_hand().clone();
            let q_h = match qh {
                Some(v) => v,
                None => {
                    let nz = p.source().synergy_dim();
                    let mut z = vec![0.0; nz];
                    let mut q = vec![0.0; sh.n_actuators()];
                    let u = vec![0.0; p.source().input_dim()];
                    p.source_mut().decode(&u, &mut z, &mut q)?;
                    q
                }
            };
            let q_r = match qr {
                Some(v) => v,
                None => cfg
                    .pipeline
                    .initial_target
                    .resolve(th.actuators())
                    .map_err(|m| cfg.pipeline_error("initial_target", m))?,
            };
            let nz = p.source().synergy_dim();
            let mut s_h = faer::Mat::zeros(sh.n_actuators(), nz);
            p.source().synergy_matrix(&vec![0.0; nz], s_h.as_mut())?;
            let params: synhand_virtual_sphere::VirtualSphereParams =
                if cfg.mapping.name == "virtual-sphere" {
                    cfg.mapping.params()?
                } else {
                    Default::default()
                };
            let mut m = synhand_virtual_sphere::SphereMap::new(sh.clone(), th.clone(), params)
                .map_err(|e| Error::io(&config, e))?;
            let (s_r, st) = m
                .synergy_matrix(&q_h, s_h.as_ref(), &q_r)
                .map_err(|e| Error::io(&config, e))?;
            let rows: Vec<Vec<f64>> = (0..s_r.nrows())
                .map(|r| (0..s_r.ncols()).map(|c| s_r[(r, c)]).collect())
                .collect();
            if json {
                print_json(&json!({
                    "source_hand": sh.name(), "target_hand": th.name(), "q_h": q_h, "q_r": q_r,
                    "human_sphere": st.human, "robot_sphere": st.robot, "k_sc": st.k_sc,
                    "target_actuators": th.actuators().iter().map(|a| a.name.clone()).collect::<Vec<_>>(),
                    "s_r": rows,
                }));
            } else {
                println!(
                    "human sphere: centre {:?} r = {:.6} m",
                    st.human.center.coords.as_slice(),
                    st.human.radius
                );
                println!(
                    "robot sphere: centre {:?} r = {:.6} m",
                    st.robot.center.coords.as_slice(),
                    st.robot.radius
                );
                println!("k_sc = {:.6}", st.k_sc);
                println!(
                    "S_r ({} x {}), rows = target actuators:",
                    s_r.nrows(),
                    s_r.ncols()
                );
                for (a, r) in th.actuators().iter().zip(&rows) {
                    println!(
                        "  {:<20} {}",
                        a.name,
                        r.iter()
                            .map(|v| format!("{v:>9.4}"))
                            .collect::<Vec<_>>()
                            .join(" ")
                    );
                }
            }
        }
        Command::Examples { output } => {
            let program = PathBuf::from("apps/synhand/programs/reach-to-grasp.toml");
            for (name, view) in [
                ("paradigmatic", "200,40"),
                ("allegro", "30,25"),
                ("shadow", "30,25"),
                ("leap", "30,25"),
                ("dlr-hit2", "30,25"),
                ("gplvm-allegro", "30,25"),
            ] {
                let config = PathBuf::from(match name {
                    "allegro" => "apps/synhand/configs/demo.toml".to_string(),
                    n => format!("apps/synhand/configs/xu-{n}.toml"),
                });
                let out = std::env::temp_dir()
                    .join(format!("synhand-examples-{}-{name}", std::process::id()));
                run(Cli {
                    command: Command::Play {
                        program: program.clone(),
                        config,
                        online: false,
                        wait: 0.0,
                        output: out.clone(),
                        view: view.into(),
                        json: false,
                    },
                })?;
                std::fs::create_dir_all(&output).map_err(|e| Error::io(&output, e))?;
                let dest = output.join(format!("reach-to-grasp-{name}.svg"));
                std::fs::copy(out.join("steps.svg"), &dest).map_err(|e| Error::io(&dest, e))?;
                let _ = std::fs::remove_dir_all(&out);
                println!("  -> {}", dest.display());
            }
        }
        Command::Play {
            program,
            config,
            online,
            wait,
            output,
            view,
            json,
        } => {
            let view = synhand_render::View::parse(&view).map_err(|e| Error::io("--view", e))?;
            let (prog, text) = synhand_program::Program::load(&program).map_err(|e| {
                Error::io(
                    &program,
                    e.to_string()
                        .trim_start_matches(&format!("{}: ", program.display()))
                        .to_string(),
                )
            })?;
            let cfg = Config::load(&config)?;
            let mut p = Pipeline::from_config(&cfg, &reg)?;
            let lib = synhand_program::GraspLibrary::for_pipeline(&p, &reg);
            let start = vec![0.0; p.source().input_dim()];
            let segs = synhand_program::compile(
                &prog,
                &text,
                &program,
                &p,
                &lib,
                &reg,
                &start,
                cfg.object.as_ref(),
            )
            .map_err(|e| {
                Error::io(
                    &program,
                    e.to_string()
                        .trim_start_matches(&format!("{}: ", program.display()))
                        .to_string(),
                )
            })?;
            let grasping = synhand_program::Grasping::of(&cfg);
            let pb = synhand_program::play_with_grasp(
                &mut p,
                &segs,
                cfg.object.as_ref(),
                Some(&grasping),
            )?;
            if online {
                if let Some(seg) = segs.iter().find(|s| s.until_contact) {
                    return Err(Error::io(
                        &program,
                        format!("step {}: `close-until-contact` plays offline only: the node streams synergy inputs and has no model of the object", seg.step),
                    ));
                }
                return synhand::runtime::play_online(&cfg, &prog.name, &segs, &pb, p.dt(), wait);
            }
            let acts: Vec<String> = p
                .target_hand()
                .actuators()
                .iter()
                .map(|a| a.name.clone())
                .collect();
            io::write_commands(&output.join("commands.csv"), &acts, p.dt(), &pb.commands)?;
            // pictures: the target hand if it has geometry, else the source hand
            let (hand, postures) = if !p.target_hand().reference_points().is_empty() {
                (p.target_hand().clone(), &pb.commands)
            } else {
                (p.source_hand().clone(), &pb.source_postures)
            };
            let mut frames = Vec::new();
            for (seg, &end) in segs.iter().zip(&pb.step_ends) {
                let mut f = synhand_render::figure(
                    hand.as_ref(),
                    &postures[end],
                    format!("{}. {}", seg.step, seg.label),
                )?;
                // The object lives in the target hand's frame.
                if let (Some(o), true) =
                    (&cfg.object, std::sync::Arc::ptr_eq(&hand, p.target_hand()))
                {
                    f.outline = synhand_render::object_wire(o);
                }
                frames.push(f);
            }
            let sheet = output.join("steps.svg");
            let drawn = frames
                .iter()
                .any(|f| !f.segments.is_empty() || !f.points.is_empty());
            if drawn {
                synhand_core::output::write_atomic(
                    &sheet,
                    synhand_render::contact_sheet(&frames, &view, frames.len().min(5)),
                )?;
            }
            if json {
                let steps: Vec<_> = segs
                    .iter()
                    .zip(&pb.step_ends)
                    .zip(&pb.target_errors)
                    .map(|((s, end), err)| json!({"step": s.step, "kind": s.kind, "label": s.label, "last_sample": end, "target_error": err}))
                    .collect();
                print_json(&json!({
                    "program": prog.name,
                    "source_hand": p.source_hand().name(),
                    "method": p.source().method(),
                    "target_hand": p.target_hand().name(),
                    "samples": pb.commands.len(),
                    "dt": p.dt(),
                    "clamped_samples": pb.clamped_steps,
                    "steps": steps,
                    "contacts": pb.contacts.iter().map(|c| json!({
                        "step": c.step,
                        "touched": c.touched,
                        "stopped_at": c.stopped_at,
                        "contact_pieces": c.contact_pieces,
                        "grasp": match &c.grasp {
                            Some(Ok(g)) => json!(g),
                            Some(Err(e)) => json!({"error": e}),
                            None => serde_json::Value::Null,
                        },
                    })).collect::<Vec<_>>(),
                    "commands_csv": output.join("commands.csv"),
                }));
                return Ok(());
            }
            println!("`{}` on `{}` via {} -> `{}`: {} steps, {} samples ({:.2} s), {} samples clamped, largest end-of-step distance to target {:.2e}",
                prog.name, p.source_hand().name(), p.source().method(), p.target_hand().name(), segs.len(), pb.commands.len(), pb.commands.len() as f64 * p.dt(), pb.clamped_steps,
                pb.target_errors.iter().copied().fold(0.0, f64::max));
            for c in &pb.contacts {
                println!(
                    "  step {}: touched the object with {}",
                    c.step,
                    if c.touched.is_empty() {
                        "nothing".to_string()
                    } else {
                        c.touched.join(", ")
                    }
                );
                match &c.grasp {
                    Some(Ok(g)) => {
                        println!(
                            "    grasp: {} contacts, force closure {}, ε {:.3}, σ_min(G) {:.3}",
                            g.contacts,
                            if g.force_closure { "yes" } else { "no" },
                            g.epsilon_l1,
                            g.sigma_min_g
                        );
                        if let Some(s) = &g.squeeze {
                            if s.holds {
                                println!("    squeeze through the {}: holds; normal forces {:.2}..{:.2} N, effort {}, friction margin {:.2}{}", g.squeeze_space, s.normal_force[0], s.normal_force[1], s.effort_ratio.map(|r| format!("{:.0}% of the limit", 100.0 * r)).unwrap_or_else(|| "unbounded".into()), s.friction_margin, if s.clamped > 0 { format!(" ({} actuators clamped at their limits)", s.clamped) } else { String::new() });
                            } else {
                                println!(
                                    "    squeeze through the {}: none, {}",
                                    g.squeeze_space,
                                    s.reason.as_deref().unwrap_or("")
                                );
                            }
                        }
                    }
                    Some(Err(e)) => println!("    grasp analysis: {e}"),
                    None => {}
                }
            }
            println!("  commands: {}", output.join("commands.csv").display());
            if drawn {
                println!("  pictures: {}", sheet.display());
            } else {
                println!("  no pictures: neither hand has geometry");
            }
        }
        Command::Run {
            config,
            wait,
            spin_before,
            rate,
            hand_id,
            prefix,
            priority,
            cpu,
            lock_memory,
            cpu_dma_latency_us,
            quiet,
        } => {
            let o = synhand_runtime::node::NodeOverrides {
                wait,
                spin_before_s: spin_before,
                rate_hz: rate,
                hand_id,
                prefix,
                priority,
                cpu,
                lock_memory,
                cpu_dma_latency_us,
                quiet,
            };
            synhand::runtime::run_node(&config, &o)?;
        }
        Command::SimHand {
            config,
            hand_id,
            prefix,
        } => synhand::runtime::sim_hand(&config, hand_id, prefix)?,
        Command::Send {
            config,
            csv,
            stdin,
            sine,
            ramp,
            component,
            rate,
            duration,
            wait,
            unchecked,
            hand_id,
            prefix,
        } => {
            let a = synhand::runtime::SendArgs {
                csv,
                stdin,
                sine,
                ramp,
                component,
                rate_hz: rate,
                duration_s: duration,
                wait_s: wait,
                unchecked,
                hand_id,
                prefix,
            };
            synhand::runtime::send(&config, &a)?;
        }
        Command::Status {
            config,
            hand_id,
            prefix,
            json,
        } => synhand::runtime::status(&config, hand_id, prefix, json)?,
        Command::BenchRuntime {
            config,
            seconds,
            rate,
            sweep,
            sweep_seconds,
            spin_before,
            wait,
            realtime,
            json,
        } => {
            let exe = std::env::current_exe().map_err(|e| Error::io("synhand", e))?;
            let modes = match wait {
                Some(w) => vec![w],
                None => vec![
                    synhand_core::WaitMode::BusyPoll,
                    synhand_core::WaitMode::Blocking,
                ],
            };
            let o = synhand_runtime::bench::BenchOptions {
                config,
                exe,
                modes,
                rate_hz: rate,
                seconds,
                sweep,
                sweep_seconds,
                spin_before_s: spin_before,
                realtime,
            };
            synhand::runtime::bench_runtime(&o, json)?;
        }
        Command::BenchEcho {
            config,
            wait,
            hand_id,
        } => synhand::runtime::bench_echo(&config, wait, hand_id)?,
        Command::EmgLti {
            what:
                EmgCommand::Synthesize {
                    seed,
                    order,
                    trials,
                    output,
                },
        } => synhand::emg::synthesize(seed, order, trials, &output)?,
        Command::EmgLti {
            what: EmgCommand::Identify(args),
        } => synhand::emg::identify(&args)?,
        Command::Grasp { what } => synhand::grasp::run(what)?,
        Command::GraspNet { what } => match what {
            GraspNetCommand::Generate { output, view } => {
                synhand::grasp_net::generate(&output, &view)?
            }
            GraspNetCommand::Train { seed, output, json } => {
                synhand::grasp_net::train(seed, output.as_deref(), json)?
            }
            GraspNetCommand::Evaluate {
                model,
                seeds,
                svg,
                view,
                json,
            } => {
                synhand::grasp_net::evaluate(model.as_deref(), seeds, svg.as_deref(), &view, json)?
            }
            GraspNetCommand::Predict {
                model,
                object,
                json,
            } => synhand::grasp_net::predict(model.as_deref(), &object, json)?,
            GraspNetCommand::Reach {
                config,
                object,
                output,
            } => synhand::grasp_net::reach(&config, &object, &output)?,
        },
        Command::Muscle {
            what: MuscleCommand::Solve { constraints, json },
        } => synhand::muscle::solve(constraints.as_deref(), json)?,
        Command::Muscle {
            what: MuscleCommand::Grasps { output, view, json },
        } => synhand::muscle::grasps(&output, &view, json)?,
        Command::Muscle {
            what: MuscleCommand::Scenes { output, view, json },
        } => synhand::muscle::scenes(output.as_deref(), &view, json)?,
        Command::Muscle {
            what:
                MuscleCommand::Grasp {
                    grasp,
                    parameters,
                    contact,
                    scene,
                    at,
                    axis,
                    from,
                    output,
                    view,
                    json,
                },
        } => synhand::muscle::grasp(&synhand::muscle::GraspArgs {
            grasp,
            parameters,
            contact,
            scene,
            at,
            axis,
            from,
            output,
            view,
            json,
        })?,
        Command::Bench {
            quick,
            grasp_only,
            json,
        } => {
            let r = if grasp_only {
                bench::run_grasp(&reg, quick)?
            } else {
                bench::run(&reg, quick)?
            };
            if json {
                print_json(&r);
            } else {
                println!(
                    "machine: {} ({} cores), {} build",
                    r.machine, r.cores, r.profile
                );
                for f in &r.figures {
                    println!(
                        "  {:<90} median {:>9.1} ns  min {:>9.1} ns",
                        f.name, f.median_ns, f.min_ns
                    );
                }
            }
        }
    }
    Ok(())
}
