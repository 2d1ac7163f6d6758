//! `synhand emg-lti`: identify the EMG-driven LTI model and run its controller.

use nalgebra::DMatrix;
use serde_json::json;
use std::path::{Path, PathBuf};
use synhand_core::Error;
use synhand_emg_lti::control::{default_poles, Controller};
use synhand_emg_lti::{identify_recording, io, lti, synthetic, CYBERGLOVE_JOINTS, MUSCLES};

/// `synhand emg-lti synthesize`: a seeded recording from a known system of `order`, written as
/// `emg.csv`, `glove.csv` (the [`io`] format a real recording comes in) and `truth.json`.
pub fn synthesize(
    seed: u64,
    order: usize,
    trials: usize,
    dir: &Path,
    json: bool,
) -> Result<(), Error> {
    if !(1..=12).contains(&order) || trials < 5 {
        return Err(Error::io(
            "--order",
            format!(
                "order {order}, {trials} trials: expected an order in 1..=12 and at least 5 trials"
            ),
        ));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let rec = synthetic::recording(order, trials, seed);
    let emg = dir.join("emg.csv");
    io::write(&emg, &MUSCLES, synthetic::EMG_HZ, &rec.emg).map_err(|m| Error::io(&emg, m))?;
    let glove = dir.join("glove.csv");
    io::write(&glove, &CYBERGLOVE_JOINTS, synthetic::GLOVE_HZ, &rec.glove)
        .map_err(|m| Error::io(&glove, m))?;
    let truth = dir.join("truth.json");
    let v = json!({
        "seed": seed,
        "trials": trials,
        "system": rec.truth,
        "glove_basis": rec.glove_basis,
        "note": "system: x' = A x + B xi, sigma = C x at 100 Hz, xi = the muscle synergies of emg.csv (synhand_emg_lti::synthetic::emg_synergies); glove = w sigma + mean + noise at 90 Hz",
    });
    synhand_core::output::write_atomic(
        &truth,
        serde_json::to_string_pretty(&v).unwrap_or_default(),
    )?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "emg": emg, "emg_samples": rec.emg.nrows(), "emg_channels": rec.emg.ncols(),
                "glove": glove, "glove_samples": rec.glove.nrows(), "glove_joints": rec.glove.ncols(),
                "truth": truth,
            }))
            .unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "{}: {} EMG samples x {} channels; {}: {} glove samples x {} joints; {}",
        emg.display(),
        rec.emg.nrows(),
        rec.emg.ncols(),
        glove.display(),
        rec.glove.nrows(),
        rec.glove.ncols(),
        truth.display()
    );
    Ok(())
}

/// What `synhand emg-lti identify` is asked.
#[derive(clap::Args, Debug, Clone)]
pub struct IdentifyArgs {
    /// A seeded synthetic recording from a known system.
    #[arg(long)]
    pub synthetic: Option<u64>,
    /// The synthetic system's order.
    #[arg(long, default_value_t = 8)]
    pub true_order: usize,
    /// A real recording: EMG CSV (t, channels; >= 1 kHz).
    #[arg(long)]
    pub emg: Option<PathBuf>,
    /// ... and glove CSV (t, joints in radians).
    #[arg(long)]
    pub glove: Option<PathBuf>,
    /// Trials in the record (it is split by trials: 60 % train, 20 % validate, 20 % test).
    #[arg(long, default_value_t = 30)]
    pub trials: usize,
    #[arg(long, default_value_t = 12)]
    pub max_order: usize,
    /// Closed-loop poles in rad/s, comma-separated, complex ones as -3+2j beside their
    /// conjugates (default -4, -5, ... one per state).
    #[arg(long, allow_hyphen_values = true)]
    pub poles: Option<String>,
    /// Write the controller's trajectory through the first test trial (t, 22 joints) as CSV.
    #[arg(long)]
    pub trajectory: Option<PathBuf>,
    /// Save the model (JSON) for `method = "emg-lti"`, `model = "..."`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also draw the per-output correlations (training and held-out trials) to this SVG.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

/// Closed-loop poles from `-4,-5,-3+2j,-3-2j` (rad/s): real poles, and complex ones as
/// `re±imj`, each with its conjugate next to it.
pub fn parse_poles(text: &str) -> Result<Vec<(f64, f64)>, String> {
    text.split(',')
        .map(|t| {
            let t = t.trim();
            let bad = || format!("`{t}`: expected a real pole like -4 or a complex one like -3+2j");
            if let Some(body) = t.strip_suffix('j') {
                let cut = body
                    .char_indices()
                    .skip(1)
                    .filter(|(_, c)| *c == '+' || *c == '-')
                    .map(|(i, _)| i)
                    .last()
                    .ok_or_else(bad)?;
                let re = body[..cut].parse::<f64>().map_err(|_| bad())?;
                let im = body[cut..].parse::<f64>().map_err(|_| bad())?;
                Ok((re, im))
            } else {
                t.parse::<f64>().map(|v| (v, 0.0)).map_err(|_| bad())
            }
        })
        .collect()
}

/// Identifies a model, designs the controller and drives it through the first test trial (from
/// its first posture to `σ_d`, its last, as the paper's §III does); with a synthetic record,
/// checks the controller's steady input against the true plant.
pub fn identify(a: &IdentifyArgs) -> Result<(), Error> {
    let inputs: Vec<&Path> = [&a.emg, &a.glove]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
        .collect();
    for out in [&a.output, &a.trajectory].into_iter().flatten() {
        synhand_core::output::refuse_inputs(out, &inputs)?;
    }
    let (emg, glove, truth) = match (&a.synthetic, &a.emg, &a.glove) {
        (Some(seed), None, None) => {
            let rec = synthetic::recording(a.true_order, a.trials, *seed);
            (rec.emg_record(), rec.glove_record(), Some(rec.into_truth()))
        }
        (None, Some(e), Some(g)) => (
            io::read(e, 900.0).map_err(|m| Error::io(e, m))?,
            io::read(g, 1.0).map_err(|m| Error::io(g, m))?,
            None,
        ),
        _ => {
            return Err(Error::io(
                "--synthetic",
                "give --synthetic SEED, or --emg FILE and --glove FILE",
            ))
        }
    };
    let source = a.emg.as_deref().unwrap_or(Path::new("--synthetic"));
    let (model, id) = identify_recording(&emg, &glove, a.trials, a.max_order)
        .map_err(|m| Error::io(source, m))?;
    let (glove, glove_hz) = (glove.data, glove.rate_hz);
    let n = model.model.order();
    let poles = match &a.poles {
        Some(p) => parse_poles(p).map_err(|m| Error::io("--poles", m))?,
        None => default_poles(n),
    };
    let ctl = Controller::design(&model.model, &poles).map_err(|e| Error::io("--poles", e))?;
    // As the paper's §III: the first test trial's final posture is σ_d, and the closed loop
    // starts from the state at rest at the trial's initial posture; a trial's length at 1 ms.
    let (w, qm) = &model.kinematic_basis;
    let per = glove.nrows() / a.trials;
    let trial = a.trials * 4 / 5;
    let to_sigma = |row: usize| w.transpose() * (glove.row(row).transpose() - qm);
    let (sigma_0, sigma_d) = (to_sigma(trial * per), to_sigma(trial * per + per - 1));
    let q_recorded = glove.row(trial * per + per - 1).transpose();
    let steps = (per as f64 / glove_hz * 1000.0).round() as usize + 1;
    let x0 = ctl.rest_state(&sigma_0);
    // Steady state: simulated on past the trial to 20 time constants of the slowest pole.
    let slowest = poles
        .iter()
        .map(|p| p.0.abs())
        .fold(f64::INFINITY, f64::min);
    let settle_s = (20.0 / slowest).max(steps as f64 / 1000.0);
    let total = (settle_s * 1000.0).round() as usize + 1;
    let y = ctl.simulate(&x0, &sigma_d, 0.001, total.max(steps));
    let end_err = (y.row(steps - 1).transpose() - &sigma_d).abs().max();
    let last = y.nrows() - 1;
    let err = (y.row(last).transpose() - &sigma_d).abs().max();
    let q_final = w * y.row(last).transpose() + qm;
    let q_want = w * &sigma_d + qm;
    let joint_err = (&q_final - q_want).abs().max();
    let recorded_err = (&q_final - &q_recorded).abs().max();
    if let Some(path) = &a.trajectory {
        let q = DMatrix::from_fn(steps, w.nrows(), |k, j| {
            qm[j] + (w.row(j) * y.row(k).transpose())[0]
        });
        let names: Vec<&str> = model.joints.iter().map(|s| s.as_str()).collect();
        io::write(path, &names, 1000.0, &q).map_err(|m| Error::io(path, m))?;
    }
    let pole_distance = truth
        .as_ref()
        .map(|t| lti::pole_distance(&id.model.poles(), &t.system.poles()));
    let plant_dc_error = truth
        .as_ref()
        .and_then(|t| t.dc_error(&model, &ctl, &sigma_d));
    let u_ss = ctl.steady_input(&sigma_d);
    if let Some(out) = &a.output {
        synhand_core::output::write_model(out, &model)?;
    }
    if let Some(path) = &a.svg {
        let title = format!(
            "EMG-LTI model, order {}: correlation per output{}",
            id.order,
            if a.synthetic.is_some() {
                " (synthetic data)"
            } else {
                ""
            }
        );
        let chart = crate::figures::output_correlations(
            &id.correlation_train,
            &id.correlation_test,
            &title,
        )
        .map_err(|e| Error::io(path, e))?;
        synhand_core::output::write_atomic(path, chart)?;
    }
    if a.json {
        let v = json!({
            "order": id.order,
            "true_order": truth.as_ref().map(|t| t.system.order()),
            "variance_explained": {"emg": model.variance_explained[0], "glove": model.variance_explained[1]},
            "validation_error": id.validation_error,
            "validation_error_refined": id.validation_error_refined,
            "singular_values": id.singular_values,
            "correlation_train": id.correlation_train,
            "correlation_test": id.correlation_test,
            "pem": id.pem,
            "pole_distance": pole_distance,
            "poles": id.model.poles(),
            "controller": {"poles": poles, "trial": trial, "steady_state_error": err, "settle_s": settle_s, "error_at_trial_end": end_err, "joint_error_rad": joint_err, "recorded_posture_error_rad": recorded_err, "trajectory": a.trajectory, "plant_dc_error_rad": plant_dc_error, "steady_input": u_ss.as_slice(), "sigma_d": sigma_d.as_slice()},
            "model": a.output,
        });
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        return Ok(());
    }
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "order {} chosen on validation data{}",
        id.order,
        truth
            .as_ref()
            .map(|t| format!(" (true order {})", t.system.order()))
            .unwrap_or_default()
    );
    let k = model.emg_basis.0.ncols();
    println!(
        "  synergies: {k} of {} EMG channels keep {:.1} % of the envelopes' variance, {k} of {} glove joints {:.1} % of the posture variance",
        model.channels.len(),
        100.0 * model.variance_explained[0],
        model.joints.len(),
        100.0 * model.variance_explained[1]
    );
    println!(
        "  validation error by order 1..{} (subspace; - : no stable model): {}",
        id.validation_error.len(),
        id.validation_error
            .iter()
            .map(|v| if v.is_finite() {
                format!("{v:.2e}")
            } else {
                "-".into()
            })
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!(
        "  after refinement: {}",
        id.validation_error_refined
            .iter()
            .enumerate()
            .filter_map(|(k, v)| v.map(|v| format!("order {} {v:.2e}", k + 1)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "  correlation per output: train {} (min {:.4}), test {} (min {:.4})",
        id.correlation_train
            .iter()
            .map(|v| format!("{v:.4}"))
            .collect::<Vec<_>>()
            .join(" "),
        min(&id.correlation_train),
        id.correlation_test
            .iter()
            .map(|v| format!("{v:.4}"))
            .collect::<Vec<_>>()
            .join(" "),
        min(&id.correlation_test)
    );
    println!(
        "  prediction-error refinement: {} iterations, cost {:.3e} -> {:.3e}",
        id.pem.iterations, id.pem.cost_before, id.pem.cost_after
    );
    if let Some(d) = pole_distance {
        println!("  poles: largest distance to the true discrete poles {d:.2e}");
    }
    println!(
        "controller: poles {} rad/s; trial {} from its first posture to its last: error in sigma {end_err:.2e} at the trial's end ({:.1} s), steady state (at {settle_s:.1} s) {err:.2e} in sigma and {joint_err:.2e} rad on the 22 joints; {recorded_err:.3} rad from the recorded final posture (5 synergies of 22 joints)",
        poles
            .iter()
            .map(|(r, i)| if *i == 0.0 { format!("{r}") } else { format!("{r}{i:+}j") })
            .collect::<Vec<_>>()
            .join(", "),
        trial + 1,
        (steps - 1) as f64 / 1000.0,
    );
    if let Some(p) = &a.trajectory {
        println!(
            "  trajectory (t, 22 joints in radians, 1 kHz): {}",
            p.display()
        );
    }
    let dc_cond = model.model.dc_gain().map(|g| {
        let sv = g.singular_values();
        sv.max() / sv.min()
    });
    println!(
        "  steady input |u|max {:.3} (muscle synergies); model DC gain condition number {}",
        u_ss.amax(),
        dc_cond
            .map(|c| format!("{c:.3e}"))
            .unwrap_or_else(|| "-".into())
    );
    if let Some(d) = plant_dc_error {
        println!(
            "  against the true plant (the DC-gain check): the steady input moves the glove joints within {d:.2e} rad of the promised posture"
        );
    }
    if let Some(out) = &a.output {
        println!("model: {}", out.display());
    }
    Ok(())
}

#[derive(clap::Subcommand, Debug, Clone)]
pub enum EmgCommand {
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
        #[arg(long)]
        json: bool,
    },
    /// Identify the model (subspace + prediction error, order chosen on validation data), report
    /// its fit, and step the output-regulation controller.
    Identify(crate::emg::IdentifyArgs),
}

impl EmgCommand {
    /// Runs the subcommand.
    pub fn run(self) -> Result<(), Error> {
        match self {
            EmgCommand::Synthesize {
                seed,
                order,
                trials,
                output,
                json,
            } => crate::emg::synthesize(seed, order, trials, &output, json)?,
            EmgCommand::Identify(args) => crate::emg::identify(&args)?,
        }
        Ok(())
    }
}
