//! The `synhand` command line: the list of commands and the dispatch. Each command's arguments
//! and body live together beside it ([`crate::cmd`] and the method modules). The binary
//! (`apps/synhand/src/main.rs`) and the Python package's `synhand` script both run [`main_with`].

use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::process::ExitCode;
use synhand_core::Error;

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
    Hands {
        #[arg(long)]
        json: bool,
    },
    /// Inspect a hand.
    Hand {
        #[command(subcommand)]
        what: crate::cmd::hands::HandCommand,
    },
    /// Build the pipeline a config describes and print the fully resolved config.
    Check(crate::cmd::hands::CheckArgs),
    /// The JSON Schema of configs (with every plugin's parameters) or of grasp programs.
    Schema(crate::cmd::hands::SchemaArgs),
    /// Fit the config's synergy source and save its model.
    Fit(crate::cmd::synergies::FitArgs),
    /// Reconstruct a posture table through a fitted source: per-posture errors and xi (Eq. 18).
    Eval(crate::cmd::synergies::EvalArgs),
    /// Reconstruct one posture table through several configs' synergy sources, side by side
    /// (e.g. PCA and GPLVM): per-posture errors and xi, degrees.
    Compare(crate::cmd::synergies::CompareArgs),
    /// Run a config's pipeline over an inputs CSV and write the target commands.
    Map(crate::cmd::mapping::MapArgs),
    /// The main job on shipped defaults: fit PCA, map a synergy trajectory onto Allegro.
    Demo(crate::cmd::mapping::DemoArgs),
    /// How well each config's mapping moves the robot's virtual sphere as the human one moves
    /// (HANDS.DVI §4.1): the first synergies alone and one mixed trajectory.
    Fidelity(crate::cmd::mapping::FidelityArgs),
    /// S_r = J_r# A_r K_c A_h# J_h S_h (HANDS.DVI Eq. 13), k_sc and both spheres at given postures.
    SynergyMap(crate::cmd::mapping::SynergyMapArgs),
    /// Play a grasp program offline (target commands as CSV and one picture per step), or
    /// online: publish its inputs in real time to a running `synhand run` node of the config.
    Play(crate::cmd::play::PlayArgs),
    /// A config's grasp library: the grasps a program can name, their inputs, and how closely
    /// they reproduce the postures they were defined by.
    Grasps(crate::cmd::play::GraspsArgs),
    /// The README's example pictures: the reach-to-grasp program on every example hand (`-o apps/synhand/docs` regenerates the README's own).
    Examples(crate::cmd::play::ExamplesArgs),
    /// Every figure the README shows, in one command (`-o apps/synhand/docs` rewrites them).
    Figures(crate::cmd::figures::FiguresArgs),
    /// The PCA and GPLVM pictures (Xu et al. Fig. 3-4) on the shipped table's three sets, as SVG.
    SynergyFigures(crate::cmd::synergies::SynergyFiguresArgs),
    /// Show a config's two hands in 3-D in the browser, a slider per input stepping the real
    /// pipeline (a local page on 127.0.0.1).
    View(crate::cmd::view::ViewArgs),
    /// Run the node: compose the config's pipeline, take inputs over iceoryx2, publish commands.
    Run(crate::cmd::node::RunArgs),
    /// A simulated hand: follows the commands of the config's target hand, publishes joint states.
    SimHand(crate::cmd::node::SimHandArgs),
    /// Publish inputs to a running node: from a CSV file, stdin, or a sine or ramp generator.
    Send(crate::cmd::node::SendArgs),
    /// The running node's mode and counters, and the hand's last state.
    Status(crate::cmd::node::StatusArgs),
    /// Record a hand's services (input, command, posture, state, status, schema) to MCAP.
    Record(crate::cmd::record::RecordArgs),
    /// Publish an MCAP recording again at its original rate.
    Replay(crate::cmd::record::ReplayArgs),
    /// Bridge a hand's services and ROS 2 topics over DDS (no ROS installation needed).
    #[cfg(feature = "ros2")]
    Ros2(crate::cmd::ros2::Ros2Args),
    /// Latency and sustained rate through each path to a node: iceoryx2, Zenoh, ROS 2.
    #[cfg(feature = "zenoh")]
    BenchBridges(crate::cmd::bench_bridges::BenchBridgesArgs),
    /// Carry a hand's services between machines (over Zenoh).
    #[cfg(feature = "zenoh")]
    Bridge {
        #[command(subcommand)]
        what: crate::cmd::bridge::BridgeCommand,
    },
    /// Measure the runtime across processes: end-to-end latency and the highest sustained step rate.
    BenchRuntime(crate::cmd::node::BenchRuntimeArgs),
    /// The peer `bench-runtime` measures the bare transport with: answers each input at once.
    #[command(hide = true)]
    BenchEcho(crate::cmd::node::BenchEchoArgs),
    /// The EMG-driven LTI synergy model.
    #[command(name = "emg-lti")]
    EmgLti {
        #[command(subcommand)]
        what: crate::emg::EmgCommand,
    },
    /// The neural grasp net (Ficuciello et al.): generate grasps, train, evaluate, predict,
    /// reach to grasp.
    #[command(name = "grasp-net")]
    GraspNet {
        #[command(subcommand)]
        what: crate::grasp_net::GraspNetCommand,
    },
    /// The muscle model (Flavigné and Perdereau).
    Muscle {
        #[command(subcommand)]
        what: crate::muscle::MuscleCommand,
    },
    /// Grasps judged by mechanics: contacts, grasp matrix, force closure, ε, the quasi-static
    /// model and the squeeze (SynGrasp's analysis; HANDS.DVI §4).
    Grasp {
        #[command(subcommand)]
        what: crate::grasp::GraspCommand,
    },
    /// Data gloves: calibrate a glove's sensors from reference postures.
    Glove {
        #[command(subcommand)]
        what: crate::cmd::glove::GloveCommand,
    },
    /// Time the hot paths (build with --release).
    Bench(crate::cmd::bench::BenchArgs),
}

/// Runs the command line on `args` (the program name first, as `std::env::args_os` gives them):
/// parses them (printing help or a usage error and returning its code), runs the command and
/// prints its error. Restores SIGPIPE's default disposition, so use it in a process of its own.
pub fn main_with(args: impl IntoIterator<Item = OsString>) -> ExitCode {
    ExitCode::from(exit_code(args))
}

/// As [`main_with`], returning the exit status as a number (0: success).
pub fn exit_code(args: impl IntoIterator<Item = OsString>) -> u8 {
    // Die quietly when the reader of stdout goes away (`synhand ... | head`), as Unix tools do,
    // instead of panicking on a failed print.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return e.exit_code().clamp(0, 255) as u8;
        }
    };
    // Long jobs (GPLVM fits, EMG-LTI order selection, grasp generation) show a progress bar,
    // on a terminal only.
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        synhand_core::progress::set_factory(Box::new(|job, n| {
            let bar = indicatif::ProgressBar::new(n);
            bar.set_style(
                indicatif::ProgressStyle::with_template(&format!(
                    "{job} {{bar:40}} {{pos}}/{{len}} {{msg}}"
                ))
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            Box::new(move |i, msg| {
                bar.set_position(i);
                bar.set_message(msg.to_string());
                if i >= n {
                    bar.finish_and_clear();
                }
            })
        }));
    }
    match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            1
        }
    }
}

fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Check(a) => a.run(),
        Command::Schema(a) => a.run(),
        Command::Fit(a) => a.run(),
        Command::Eval(a) => a.run(),
        Command::Compare(a) => a.run(),
        Command::Map(a) => a.run(),
        Command::Demo(a) => a.run(),
        Command::Fidelity(a) => a.run(),
        Command::SynergyMap(a) => a.run(),
        Command::Play(a) => a.run(),
        Command::Grasps(a) => a.run(),
        Command::Examples(a) => a.run(),
        Command::Figures(a) => a.run(),
        Command::SynergyFigures(a) => a.run(),
        Command::View(a) => a.run(),
        Command::Run(a) => a.run(),
        Command::SimHand(a) => a.run(),
        Command::Send(a) => a.run(),
        Command::Status(a) => a.run(),
        Command::Record(a) => a.run(),
        Command::Replay(a) => a.run(),
        #[cfg(feature = "ros2")]
        Command::Ros2(a) => a.run(),
        #[cfg(feature = "zenoh")]
        Command::Bridge { what } => what.run(),
        #[cfg(feature = "zenoh")]
        Command::BenchBridges(a) => a.run(),
        Command::BenchRuntime(a) => a.run(),
        Command::BenchEcho(a) => a.run(),
        Command::Bench(a) => a.run(),
        Command::Hands { json } => crate::cmd::hands::list(json),
        Command::Hand { what } => what.run(),
        Command::EmgLti { what } => what.run(),
        Command::GraspNet { what } => what.run(),
        Command::Muscle { what } => what.run(),
        Command::Grasp { what } => crate::grasp::run(what),
        Command::Glove { what } => what.run(),
    }
}
