//! `synhand grasp-net`: generate the grasps, train the net, evaluate it on the held-out objects,
//! predict a grasp and play the reach to grasp through a config's pipeline (Ficuciello et al.).

use serde_json::json;
use std::path::{Path, PathBuf};
use synhand_core::{Config, Error, HandKinematics, Pipeline, Section, SectionKind};
use synhand_grasp_net::generator::GeneratedGrasp;
use synhand_grasp_net::model::{self, GraspNetModel, REACH_PHASE_S};
use synhand_grasp_net::objects::{self, GraspSpec, GraspType, ObjectShape};
use synhand_grasp_net::train::TrainSettings;

/// The model shipped with the configs (`synhand grasp-net train --seed 1`).
pub const SHIPPED_MODEL: &str = include_str!("../configs/models/grasp-net-seed1.json");

pub(crate) fn dexmart() -> Result<std::sync::Arc<dyn HandKinematics>, Error> {
    crate::registry().build_hand(&Section::named(SectionKind::Source, "dexmart"))
}

fn err(what: &str, m: impl std::fmt::Display) -> Error {
    Error::io(what, m)
}

/// Reads a saved model (the shipped one when `path` is `None`).
pub fn load_model(path: Option<&Path>) -> Result<GraspNetModel, Error> {
    let (text, name) = match path {
        Some(p) => (
            synhand_core::output::read_input(p).map_err(|e| Error::io(p, e))?,
            p.display().to_string(),
        ),
        None => (
            SHIPPED_MODEL.to_string(),
            "the shipped grasp-net model".into(),
        ),
    };
    let m: GraspNetModel = serde_json::from_str(&text).map_err(|e| {
        err(
            &name,
            format!("line {}: not a grasp-net model: {e}", e.line()),
        )
    })?;
    m.check().map_err(|e| err(&name, e))?;
    Ok(m)
}

fn contacts(g: &GeneratedGrasp) -> String {
    g.digits
        .iter()
        .filter(|d| d.touched)
        .map(|d| {
            let p: Vec<String> = d.pieces.iter().map(|p| p.to_string()).collect();
            format!("{}:{}", d.digit, p.join("+"))
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// `synhand grasp-net generate`: every generated grasp as a posture table and contact sheets.
pub fn generate(output: &Path, view: &str, json: bool) -> Result<(), Error> {
    let view = synhand_render::View::parse(view).map_err(|e| err("--view", e))?;
    let hand = dexmart()?;
    std::fs::create_dir_all(output).map_err(|e| Error::io(output, e))?;
    let csv_path = output.join("grasps.csv");
    // Written whole, then atomically (core::output): never a truncated file.
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head: Vec<String> = [
        "id",
        "set",
        "shape",
        "diameter_m",
        "height_m",
        "precision",
        "digits",
        "fingertip_only",
        "contacts",
        "object_x",
        "object_y",
        "object_z",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    head.extend(hand.actuators().iter().map(|a| a.name.clone()));
    w.write_record(&head).map_err(|e| Error::io(&csv_path, e))?;
    let mut summary = Vec::new();
    for (set, specs) in [
        ("synergy", objects::synergy_set()),
        ("training", objects::training_set()),
        ("held-out", objects::held_out_set()),
    ] {
        let grasps = model::generate(hand.as_ref(), &specs).map_err(|e| err(set, e))?;
        let mut frames = Vec::new();
        for g in &grasps {
            let s = &g.spec;
            let t = g.object.pose.translation.vector;
            let tips = g.digits.iter().filter(|d| d.fingertip_only).count();
            let mut rec = vec![
                s.label(),
                set.to_string(),
                format!("{:?}", s.shape).to_lowercase(),
                format!("{:.5}", s.diameter),
                format!("{:.5}", s.height()),
                format!("{}", s.grasp.flag()),
                g.digits_touching().to_string(),
                tips.to_string(),
                contacts(g),
                format!("{:.5}", t.x),
                format!("{:.5}", t.y),
                format!("{:.5}", t.z),
            ];
            rec.extend(g.posture.iter().map(|v| format!("{v:.6}")));
            w.write_record(&rec).map_err(|e| Error::io(&csv_path, e))?;
            let mut f = synhand_render::figure(hand.as_ref(), &g.posture, s.label())?;
            f.show_object(hand.as_ref(), &g.posture, &g.object);
            frames.push(f);
        }
        let svg = output.join(format!("{set}.svg"));
        synhand_core::output::write_atomic(&svg, synhand_render::contact_sheet(&frames, &view, 8))?;
        summary.push((set, grasps.len(), svg));
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::io(&csv_path, e.to_string()))?;
    synhand_core::output::write_atomic(&csv_path, bytes)?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "hand": hand.name(), "grasps_csv": csv_path,
                "sets": summary.iter().map(|(set, n, svg)| json!({"set": set, "grasps": n, "svg": svg})).collect::<Vec<_>>(),
            }))
            .unwrap_or_default()
        );
        return Ok(());
    }
    println!("grasps generated on `{}` (radians; id, set, object, contacts as digit:pieces, 3 = the fingertip's phalanx):\n  {}", hand.name(), csv_path.display());
    for (set, n, svg) in summary {
        println!("  {set:9} {n:3} grasps, pictures {}", svg.display());
    }
    Ok(())
}

fn evaluation_json(e: &model::Evaluation) -> serde_json::Value {
    serde_json::to_value(e).unwrap_or_default()
}

fn print_evaluation(e: &model::Evaluation) {
    println!(
        "  held-out objects: e = ||c_i - c_n|| / 15 (Eq. 3), degrees; the paper reports 1.26-2.90\n  (projection: what 3 synergies cannot express; net: the net's own part; digits: touching in the\n  generated grasp / in the net's grasp executed on the object; its contacts: pieces per digit\n  thumb..little, 3 = the fingertip's phalanx)"
    );
    println!(
        "    {:28} {:>6} {:>11} {:>6} {:>10} {:>7}  net grasp contacts",
        "object", "e", "projection", "net", "max joint", "digits"
    );
    for o in &e.objects {
        let c: Vec<String> = o
            .net_contacts
            .iter()
            .map(|p| {
                if p.is_empty() {
                    "-".into()
                } else {
                    p.iter()
                        .map(|k| k.to_string())
                        .collect::<Vec<_>>()
                        .join("+")
                }
            })
            .collect();
        println!(
            "    {:28} {:6.2} {:11.2} {:6.2} {:10.1} {:>3} / {:<1}  {}{}",
            o.label,
            o.e_deg,
            o.projection_deg,
            o.net_deg,
            o.max_joint_deg,
            o.digits_touching,
            o.net_digits_touching,
            c.join(" "),
            if o.net_fingertips_only {
                "  (fingertips only)"
            } else {
                ""
            }
        );
    }
    println!("    mean {:.2}, largest {:.2}", e.mean_e_deg, e.max_e_deg);
}

/// `synhand grasp-net train`.
pub fn train(seed: u64, output: Option<&Path>, json_out: bool) -> Result<(), Error> {
    let hand = dexmart()?;
    let settings = TrainSettings {
        seed,
        ..Default::default()
    };
    let fit = model::fit(hand.as_ref(), &settings).map_err(|e| err("grasp-net", e))?;
    let m = &fit.model;
    if let Some(p) = output {
        synhand_core::output::write_model(p, m)?;
    }
    let t = &m.training;
    if json_out {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "variance_ratio": m.variance_ratio,
                "open_alpha": m.open_alpha,
                "training": t,
                "generation_s": fit.generation_s,
                "held_out": evaluation_json(&fit.evaluation),
                "model": output,
            }))
            .unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "grasp net on `{}` (seed {seed}):\n  synergies from {} generated grasps: eta_2 = {:.1} %, eta_3 = {:.1} % (the paper: 70 %, 80 %)",
        m.hand,
        m.synergy_postures,
        100.0 * m.variance_ratio[1],
        100.0 * m.variance_ratio[2]
    );
    println!(
        "  training: {} / {} / {} patterns (train / validation / test), {} epochs, kept epoch {}, stop: {:?}\n  mse (normalised outputs): train {:.2e}, validation {:.2e}, test {:.2e}\n  time: grasp generation {:.2} s, training {:.1} ms",
        t.split.train.len(),
        t.split.validation.len(),
        t.split.test.len(),
        t.epochs,
        t.best_epoch,
        t.stop,
        t.mse_train,
        t.mse_validation,
        t.mse_test,
        fit.generation_s,
        1e3 * t.seconds
    );
    print_evaluation(&fit.evaluation);
    if let Some(p) = output {
        println!("  saved {}", p.display());
    }
    Ok(())
}

/// `synhand grasp-net evaluate`: a saved model on the held-out objects, or the spread over
/// training seeds `1..=seeds`.
pub fn evaluate(
    model_path: Option<&Path>,
    seeds: Option<u64>,
    svg: Option<&Path>,
    view: &str,
    json_out: bool,
) -> Result<(), Error> {
    let hand = dexmart()?;
    let held =
        model::generate(hand.as_ref(), &objects::held_out_set()).map_err(|e| err("held-out", e))?;
    let Some(n) = seeds else {
        let m = load_model(model_path)?;
        synhand_grasp_net::hand_matches(&m, hand.as_ref()).map_err(|e| err("--model", e))?;
        let e = model::evaluate(hand.as_ref(), &m, &held).map_err(|e| err("grasp-net", e))?;
        if let Some(path) = svg {
            let view = synhand_render::View::parse(view).map_err(|e| err("--view", e))?;
            let mut frames = Vec::new();
            for (g, o) in held.iter().zip(&e.objects) {
                for (q, who) in [(&g.posture, "generated"), (&o.net_executed_posture, "net")] {
                    let mut f =
                        synhand_render::figure(hand.as_ref(), q, format!("{}: {who}", o.label))?;
                    f.show_object(hand.as_ref(), q, &g.object);
                    frames.push(f);
                }
            }
            synhand_core::output::write_atomic(
                path,
                synhand_render::contact_sheet(&frames, &view, 4),
            )?;
        }
        if json_out {
            println!(
                "{}",
                serde_json::to_string_pretty(&evaluation_json(&e)).unwrap_or_default()
            );
        } else {
            println!(
                "grasp net {} (seed {}):",
                model_path
                    .map(|p| p.display().to_string())
                    .unwrap_or("shipped".into()),
                m.training.settings.seed
            );
            print_evaluation(&e);
        }
        return Ok(());
    };
    if n == 0 {
        return Err(err("--seeds", "expected at least 1 seed"));
    }
    let syn =
        model::generate(hand.as_ref(), &objects::synergy_set()).map_err(|e| err("synergy", e))?;
    let tr =
        model::generate(hand.as_ref(), &objects::training_set()).map_err(|e| err("training", e))?;
    let mut per_seed = Vec::new();
    for seed in 1..=n {
        let s = TrainSettings {
            seed,
            ..Default::default()
        };
        let m = model::fit_model(hand.as_ref(), &syn, &tr, &s).map_err(|e| err("grasp-net", e))?;
        let e = model::evaluate(hand.as_ref(), &m, &held).map_err(|e| err("grasp-net", e))?;
        per_seed.push((seed, e, m.training.clone()));
    }
    let stats = |v: Vec<f64>| {
        let mut v = v;
        v.sort_by(|a, b| a.total_cmp(b));
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (v[0], v[v.len() / 2], mean, v[v.len() - 1])
    };
    let labels: Vec<String> = held.iter().map(|g| g.spec.label()).collect();
    let per_object: Vec<_> = labels
        .iter()
        .enumerate()
        .map(|(k, l)| {
            (
                l.clone(),
                stats(per_seed.iter().map(|p| p.1.objects[k].e_deg).collect()),
            )
        })
        .collect();
    let mean_e = stats(per_seed.iter().map(|p| p.1.mean_e_deg).collect());
    let max_e = stats(per_seed.iter().map(|p| p.1.max_e_deg).collect());
    let epochs = stats(per_seed.iter().map(|p| p.2.epochs as f64).collect());
    let secs = stats(per_seed.iter().map(|p| p.2.seconds).collect());
    if json_out {
        let q =
            |s: (f64, f64, f64, f64)| json!({"min": s.0, "median": s.1, "mean": s.2, "max": s.3});
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "seeds": n,
                "per_object_e_deg": per_object.iter().map(|(l, s)| json!({"object": l, "e_deg": q(*s)})).collect::<Vec<_>>(),
                "mean_e_deg": q(mean_e),
                "max_e_deg": q(max_e),
                "epochs": q(epochs),
                "training_s": q(secs),
                "per_seed": per_seed.iter().map(|(s, e, t)| json!({"seed": s, "mean_e_deg": e.mean_e_deg, "max_e_deg": e.max_e_deg, "epochs": t.epochs, "stop": t.stop, "mse_validation": t.mse_validation})).collect::<Vec<_>>(),
            }))
            .unwrap_or_default()
        );
        return Ok(());
    }
    println!("grasp net over training seeds 1..={n} (same grasps, different splits and initial weights):");
    println!(
        "  e (Eq. 3), degrees: {:28} {:>6} {:>7} {:>6} {:>6}",
        "object", "min", "median", "mean", "max"
    );
    for (l, s) in &per_object {
        println!(
            "                      {l:28} {:6.2} {:7.2} {:6.2} {:6.2}",
            s.0, s.1, s.2, s.3
        );
    }
    println!(
        "  mean over objects:  {:28} {:6.2} {:7.2} {:6.2} {:6.2}",
        "", mean_e.0, mean_e.1, mean_e.2, mean_e.3
    );
    println!(
        "  largest object:     {:28} {:6.2} {:7.2} {:6.2} {:6.2}",
        "", max_e.0, max_e.1, max_e.2, max_e.3
    );
    println!(
        "  epochs {:.0}-{:.0} (median {:.0}); training {:.1}-{:.1} ms",
        epochs.0,
        epochs.3,
        epochs.1,
        1e3 * secs.0,
        1e3 * secs.3
    );
    Ok(())
}

/// What an object and task on the command line are.
#[derive(clap::Args, Debug, Clone)]
pub struct ObjectArgs {
    /// The object's diameter, metres.
    #[arg(long, value_parser = crate::args::positive)]
    pub diameter: f64,
    /// The object's height, metres (default: the diameter, a sphere; 0.2 for --cylinder).
    #[arg(long, value_parser = crate::args::positive)]
    pub height: Option<f64>,
    /// A 20 cm cylinder (sets the height).
    #[arg(long, conflicts_with = "height")]
    pub cylinder: bool,
    /// A precision grasp (fingertips) instead of a power grasp.
    #[arg(long)]
    pub precision: bool,
}

impl ObjectArgs {
    fn features(&self) -> Result<[f64; 3], Error> {
        let h = if self.cylinder {
            objects::CYLINDER_HEIGHT
        } else {
            self.height.unwrap_or(self.diameter)
        };
        for (n, v) in [("--diameter", self.diameter), ("--height", h)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(err(n, format!("{v}: expected a positive size in metres")));
            }
        }
        Ok([self.diameter, h, if self.precision { 1.0 } else { 0.0 }])
    }

    fn spec(&self) -> Option<GraspSpec> {
        let shape = if self.cylinder
            || self
                .height
                .is_some_and(|h| (h - objects::CYLINDER_HEIGHT).abs() < 1e-9)
        {
            ObjectShape::Cylinder
        } else if self.height.is_none_or(|h| (h - self.diameter).abs() < 1e-9) {
            ObjectShape::Sphere
        } else {
            return None;
        };
        let g = if self.precision {
            GraspType::Precision
        } else {
            GraspType::Power
        };
        Some(GraspSpec::new(shape, self.diameter, g))
    }
}

fn check_range(m: &GraspNetModel, f: &[f64; 3]) -> Result<(), Error> {
    for (k, n) in [(0, "--diameter"), (1, "--height")] {
        let (lo, hi) = m.input_range(k);
        if f[k] < lo - 1e-12 || f[k] > hi + 1e-12 {
            return Err(err(
                n,
                format!(
                    "{} m lies outside the sizes the net was trained on, [{lo}, {hi}] m",
                    f[k]
                ),
            ));
        }
    }
    Ok(())
}

/// `synhand grasp-net predict`: the net's weights and posture for one object, beside the
/// generator's grasp of it where the object is a sphere or a 20 cm cylinder.
pub fn predict(model_path: Option<&Path>, obj: &ObjectArgs, json_out: bool) -> Result<(), Error> {
    let m = load_model(model_path)?;
    let f = obj.features()?;
    check_range(&m, &f)?;
    let alpha = m.net.predict(&f);
    let q = m.posture(&alpha);
    let hand = dexmart()?;
    let generated = match obj.spec() {
        Some(spec) => {
            let g = synhand_grasp_net::generator::Generator::new(hand.as_ref())
                .and_then(|g| g.generate(&spec))
                .map_err(|e| err("generator", e))?;
            Some(g)
        }
        None => None,
    };
    let e = generated.as_ref().map(|g| {
        (g.posture
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
            / q.len() as f64)
            .to_degrees()
    });
    if json_out {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "features": {"diameter_m": f[0], "height_m": f[1], "precision": f[2]},
                "alpha": alpha,
                "actuators": m.synergies.actuators,
                "posture_rad": q,
                "generated_posture_rad": generated.as_ref().map(|g| g.posture.clone()),
                "e_deg": e,
            }))
            .unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "diameter {} m, height {} m, {}: alpha = [{:.4}, {:.4}, {:.4}]",
        f[0],
        f[1],
        if f[2] > 0.5 { "precision" } else { "power" },
        alpha[0],
        alpha[1],
        alpha[2]
    );
    let limits: Vec<[f64; 2]> = hand.actuators().iter().map(|a| a.limits).collect();
    println!("  {:16} {:>8} {:>10}", "actuator", "net deg", "generated");
    let mut outside = false;
    for (k, n) in m.synergies.actuators.iter().enumerate() {
        let g = generated
            .as_ref()
            .map(|g| format!("{:.1}", g.posture[k].to_degrees()))
            .unwrap_or_default();
        let out = limits
            .get(k)
            .is_some_and(|l| q[k] < l[0] - 1e-9 || q[k] > l[1] + 1e-9);
        outside |= out;
        let mark = if out { "*" } else { " " };
        println!("  {n:16} {:8.1}{mark} {g:>10}", q[k].to_degrees());
    }
    if outside {
        println!("  * outside the joint's limits: a pipeline clamps it before it reaches the hand");
    }
    if let Some(e) = e {
        println!(
            "  e = ||c - c_n|| / 15 = {e:.2} deg (Eq. 3, on the net's posture before clamping)"
        );
    }
    Ok(())
}

/// `synhand grasp-net reach`: the reach to grasp of §3.3 through `config`'s pipeline (its
/// `[synergy]` must be `grasp-net`), one sample per pipeline step at the config's `rate_hz`,
/// written as CSV: `t`, `alpha1..3`, then the command to each target actuator (radians).
pub fn reach(config: &Path, obj: &ObjectArgs, output: &Path, json: bool) -> Result<(), Error> {
    let cfg = Config::load(config)?;
    let reg = crate::registry();
    let source_hand = reg.build_hand(&cfg.source)?;
    let source = reg.build_synergy(&cfg.synergy, &source_hand)?;
    if source.method() != "grasp-net" {
        return Err(cfg
            .field_error(
                "synergy",
                "method",
                format!(
                    "`{}`: the reach to grasp needs `grasp-net`",
                    source.method()
                ),
            )
            .into());
    }
    let m: GraspNetModel = source
        .model_json()
        .and_then(|v| serde_json::from_value(v).ok())
        .ok_or_else(|| err("grasp-net", "the source gave no model"))?;
    let f = obj.features()?;
    check_range(&m, &f)?;
    let alpha = m.net.predict(&f);
    let lin = m.linear_synergies().map_err(|e| err("grasp-net", e))?;
    let mut p = Pipeline::from_config_with_source(&cfg, &reg, source_hand, Box::new(lin))?;
    let names: Vec<String> = p.command_layout().iter().map(|a| a.name.clone()).collect();
    let mut cmd = vec![0.0; names.len()];
    // Written whole, then atomically (core::output): never a truncated file.
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec![
        "t".to_string(),
        "alpha1".into(),
        "alpha2".into(),
        "alpha3".into(),
    ];
    head.extend(names.iter().cloned());
    w.write_record(&head).map_err(|e| Error::io(output, e))?;
    let rate_hz = 1.0 / p.dt();
    let steps = (2.0 * REACH_PHASE_S * rate_hz).round() as usize;
    for k in 0..=steps {
        let t = k as f64 * p.dt();
        let a = m.reach_alpha(&alpha, t);
        p.step(&a, &mut cmd)?;
        let mut rec = vec![format!("{t:.4}")];
        rec.extend(a.iter().map(|v| format!("{v:.6}")));
        rec.extend(cmd.iter().map(|v| format!("{v:.6}")));
        w.write_record(&rec).map_err(|e| Error::io(output, e))?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::io(output, e.to_string()))?;
    synhand_core::output::write_atomic(output, bytes)?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "samples": steps + 1, "rate_hz": rate_hz, "seconds": 2.0 * REACH_PHASE_S,
                "open_alpha": m.open_alpha, "alpha": alpha,
                "target_hand": p.target_hand().name(), "mapping": p.mapping().method(),
                "output": output,
            }))
            .unwrap_or_default()
        );
        return Ok(());
    }
    println!(
        "reach to grasp ({} samples at {rate_hz} Hz, {} s): c_bar -> open (alpha_0 = [{:.3}, {:.3}, {:.3}]) -> grasp (alpha = [{:.3}, {:.3}, {:.3}]) on `{}` through `{}`:\n  {}",
        steps + 1,
        2.0 * REACH_PHASE_S,
        m.open_alpha[0],
        m.open_alpha[1],
        m.open_alpha[2],
        alpha[0],
        alpha[1],
        alpha[2],
        p.target_hand().name(),
        p.mapping().method(),
        output.display()
    );
    Ok(())
}

#[derive(clap::Subcommand, Debug, Clone)]
pub enum GraspNetCommand {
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
        #[arg(long)]
        json: bool,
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
        object: crate::grasp_net::ObjectArgs,
        #[arg(long)]
        json: bool,
    },
    /// The reach to grasp (c_bar -> open hand in 3 s -> grasp in 3 s, alpha linear) through a
    /// config's pipeline onto its target hand, one sample per step at the config's rate, as CSV.
    Reach {
        /// Default: the shipped grasp-net config.
        #[arg(long, default_value_os_t = crate::shipped("apps/synhand/configs/grasp-net.toml"))]
        config: PathBuf,
        #[command(flatten)]
        object: crate::grasp_net::ObjectArgs,
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long)]
        json: bool,
    },
}

impl GraspNetCommand {
    /// Runs the subcommand.
    pub fn run(self) -> Result<(), Error> {
        match self {
            GraspNetCommand::Generate { output, view, json } => {
                crate::grasp_net::generate(&output, &view, json)?
            }
            GraspNetCommand::Train { seed, output, json } => {
                crate::grasp_net::train(seed, output.as_deref(), json)?
            }
            GraspNetCommand::Evaluate {
                model,
                seeds,
                svg,
                view,
                json,
            } => crate::grasp_net::evaluate(model.as_deref(), seeds, svg.as_deref(), &view, json)?,
            GraspNetCommand::Predict {
                model,
                object,
                json,
            } => crate::grasp_net::predict(model.as_deref(), &object, json)?,
            GraspNetCommand::Reach {
                config,
                object,
                output,
                json,
            } => crate::grasp_net::reach(&config, &object, &output, json)?,
        }
        Ok(())
    }
}
