//! `synhand muscle`: the muscle model's levels from the command line.

use serde_json::json;
use std::path::{Path, PathBuf};
use synhand_core::Error;
use synhand_muscle::{PrimaryConstraints, PrimarySolution};

fn err(e: synhand_muscle::PrimaryError) -> Error {
    Error::io(
        e.file.clone(),
        format!(
            "{}{}",
            e.line.map(|l| format!("line {l}: ")).unwrap_or_default(),
            e.message
        ),
    )
}

/// `synhand muscle solve`: solve the primary synergy matrix and report what binds.
pub fn solve(constraints: Option<&Path>, json_out: bool) -> Result<(), Error> {
    let c = match constraints {
        Some(p) => PrimaryConstraints::load(p),
        None => PrimaryConstraints::shipped(),
    }
    .map_err(err)?;
    let s: PrimarySolution = c.solve().map_err(err)?;
    let binding = s.binding(&c);
    let at_min = s.at_minimum(&c);
    if json_out {
        let v = json!({
            "constraints": c.file,
            "muscles": c.muscles,
            "dofs": c.dofs.iter().map(|d| json!({"name": d.name, "range_rad": d.range})).collect::<Vec<_>>(),
            "coefficients_rad": c.coefficients.iter().zip(&s.coefficients).map(|(n, v)| (n.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "matrix_rad": s.matrix,
            "binding": binding.iter().map(|k| json!({"kind": k.kind, "constraint": k.label})).collect::<Vec<_>>(),
            "at_minimum": at_min,
            "violations": s.violations(&c, 1e-9).len(),
        });
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        return Ok(());
    }
    println!(
        "primary synergy matrix from {}: {} DoFs x {} muscles, {} coefficients, {} constraints",
        c.file.display(),
        c.dofs.len(),
        c.muscles.len(),
        c.coefficients.len(),
        c.constraints.len()
    );
    println!(
        "solved ({} objective; degrees per unit activation):",
        match c.objective {
            synhand_muscle::primary::Objective::Balanced => "balanced",
            synhand_muscle::primary::Objective::MinimumSum => "minimum-sum",
        }
    );
    for i in 0..c.dofs.len() {
        println!("  {}", s.equation(&c, i));
    }
    println!("binding constraints ({}):", binding.len());
    for k in &binding {
        println!("  {}", k.label);
    }
    println!(
        "coefficients at their minimum of {:.1} deg ({}): {}",
        c.min_coefficient.to_degrees(),
        at_min.len(),
        at_min.join(" ")
    );
    Ok(())
}

/// The shipped muscle-model config (Shadow hand).
pub const MUSCLE_SHADOW: &str = include_str!("../configs/muscle-shadow.toml");

/// `synhand muscle grasps`: the 33 taxonomy grasps through the muscle model on Shadow, as a
/// posture table (`grasps.csv`, radians) and a contact sheet (`grasps.svg`).
pub fn grasps(output: &Path, view: &str, json_out: bool) -> Result<(), Error> {
    let view = synhand_render::View::parse(view).map_err(|e| Error::io("--view", e))?;
    let grasps = synhand_muscle::taxonomy::grasps().map_err(|e| Error::io("taxonomy", e))?;
    let cfg =
        synhand_core::Config::parse(MUSCLE_SHADOW, "apps/synhand/configs/muscle-shadow.toml")?;
    let mut p = synhand_core::Pipeline::from_config(&cfg, &crate::registry())?;
    let hand = p.source_hand().clone();
    let names: Vec<String> = hand.actuators().iter().map(|a| a.name.clone()).collect();
    let mut cmd = vec![0.0; p.command_layout().len()];
    std::fs::create_dir_all(output).map_err(|e| Error::io(output, e))?;
    let csv_path = output.join("grasps.csv");
    // Written whole, then atomically (core::output): never a truncated file.
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec!["id".to_string(), "label".to_string()];
    head.extend(
        synhand_muscle::PARAMETERS
            .iter()
            .map(|(n, _)| format!("p_{n}")),
    );
    head.extend(names.iter().cloned());
    w.write_record(&head).map_err(|e| Error::io(&csv_path, e))?;
    let mut frames = Vec::new();
    let mut rows = Vec::new();
    for g in &grasps {
        p.reset();
        p.step(&g.parameters, &mut cmd)?;
        let q = p.source_posture().to_vec();
        let mut rec = vec![g.id.to_string(), g.name.to_lowercase().replace(' ', "_")];
        rec.extend(g.parameters.iter().map(|v| format!("{v}")));
        rec.extend(q.iter().map(|v| format!("{v:.6}")));
        w.write_record(&rec).map_err(|e| Error::io(&csv_path, e))?;
        frames.push(synhand_render::figure(
            hand.as_ref(),
            &q,
            format!("{}. {}", g.id, g.name),
        )?);
        rows.push(json!({"id": g.id, "name": g.name, "parameters": g.parameters, "contact": g.contact, "posture_rad": q}));
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::io(&csv_path, e.to_string()))?;
    synhand_core::output::write_atomic(&csv_path, bytes)?;
    let svg = output.join("grasps.svg");
    synhand_core::output::write_atomic(&svg, synhand_render::contact_sheet(&frames, &view, 6))?;
    if json_out {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({"grasps": rows})).unwrap_or_default()
        );
    } else {
        println!(
            "{} taxonomy grasps through the muscle model onto `{}`:\n  postures: {}\n  pictures: {}",
            grasps.len(),
            hand.name(),
            csv_path.display(),
            svg.display()
        );
    }
    Ok(())
}

/// `synhand muscle human-grasps`: the taxonomy on the paradigmatic hand, as a posture table.
pub fn human_grasps(output: &Path, json_out: bool) -> Result<(), Error> {
    let csv = crate::human_grasps::taxonomy_csv()?;
    synhand_core::output::write_atomic(output, csv.into_bytes())?;
    let (_, grasps) = crate::human_grasps::taxonomy_on_paradigmatic()?;
    let worst = grasps.iter().map(|g| g.bone_error_deg).fold(0.0, f64::max);
    if json_out {
        crate::cmd::print_json(
            &json!({"output": output, "grasps": grasps, "worst_bone_error_deg": worst}),
        );
    } else {
        println!(
            "{} taxonomy grasps on the paradigmatic hand: {} (largest bone error {worst:.1} deg)",
            grasps.len(),
            output.display()
        );
    }
    Ok(())
}

/// The muscle model on the shipped Shadow hand, from the shipped constraint and function files.
pub(crate) fn shadow_model() -> Result<
    (
        synhand_muscle::source::MuscleSource,
        synhand_core::KinematicTree,
    ),
    Error,
> {
    let tree = synhand_hand_urdf::shipped("shadow", &Default::default())
        .ok_or_else(|| Error::io("shadow", "the Shadow hand is not shipped"))??;
    let primary = PrimaryConstraints::shipped().map_err(err)?;
    let second = synhand_muscle::SecondLevel::shipped(&primary.muscles).map_err(err)?;
    let m = synhand_muscle::source::MuscleSource::new(primary, second, &tree)
        .map_err(|e| Error::io("synergy-plugins/muscle", e))?;
    Ok((m, tree))
}

/// What `synhand muscle grasp` is asked.
#[derive(clap::Args, Debug, Clone)]
pub struct GraspArgs {
    /// A taxonomy grasp: id (1-33) or name ("tripod", "large diameter").
    pub grasp: Option<String>,
    /// Raw parameters instead: power,fingers,opposition,closure,adduction in [0, 1].
    #[arg(long, allow_hyphen_values = true)]
    pub parameters: Option<String>,
    /// The contact scheme: the digits that must touch (`thumb,middle`); it also says which
    /// fingers take part.
    #[arg(long)]
    pub contact: Option<String>,
    /// Take a §IV scene's request and can (see `synhand muscle scenes`); flags override.
    #[arg(long)]
    pub scene: Option<String>,
    /// The can's centre in the palm frame, millimetres: normal,distal,radial.
    #[arg(long, allow_hyphen_values = true)]
    pub at: Option<String>,
    /// The palm axis the can's axis lies along: normal, distal or radial (default radial).
    #[arg(long)]
    pub axis: Option<String>,
    /// Start parameters (default: the target's, with closure 0 and adduction 0).
    #[arg(long, allow_hyphen_values = true)]
    pub from: Option<String>,
    /// Also draw the final posture with the can (scenes.svg) here.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// `azimuth,elevation` in degrees (default: along the can's axis).
    #[arg(long, default_value = "90,0", allow_hyphen_values = true)]
    pub view: String,
    #[arg(long)]
    pub json: bool,
}

fn numbers<const N: usize>(flag: &str, s: &str, unit: &str) -> Result<[f64; N], Error> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            Error::io(
                flag,
                format!("`{s}`: expected {N} comma-separated numbers{unit}"),
            )
        })?;
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(Error::io(
            flag,
            format!("`{s}`: expected {N} finite numbers{unit}, found {bad}"),
        ));
    }
    let n = v.len();
    v.try_into().map_err(|_| {
        Error::io(
            flag,
            format!("`{s}`: expected {N} comma-separated numbers{unit}, found {n}"),
        )
    })
}

/// `synhand muscle grasp`: one request executed against the can, with the touched digits.
pub fn grasp(a: &GraspArgs) -> Result<(), Error> {
    use synhand_muscle::scene::{Axis, Scene};
    use synhand_muscle::taxonomy::{Digit, Request, Target};
    let base = match &a.scene {
        Some(id) => Some(synhand_muscle::scene::scene(id).map_err(|e| Error::io("--scene", e))?),
        None => None,
    };
    let target = match (&a.grasp, &a.parameters) {
        (Some(_), Some(_)) => {
            return Err(Error::io(
                "--parameters",
                "give a grasp or --parameters, not both",
            ))
        }
        (Some(g), None) => Target::Grasp(g.clone()),
        (None, Some(p)) => Target::Parameters(numbers::<5>("--parameters", p, " in [0, 1]")?),
        (None, None) => match &base {
            Some(s) => s.request.target.clone(),
            None => {
                return Err(Error::io(
                    "grasp",
                    "give a grasp (a taxonomy id or name), --parameters or --scene",
                ))
            }
        },
    };
    let contact = match &a.contact {
        Some(c) => Some(
            c.split(',')
                .map(|d| {
                    Digit::from_name(d.trim()).ok_or_else(|| {
                        Error::io(
                            "--contact",
                            format!(
                                "`{}` is not a digit: thumb, index, middle, ring or little",
                                d.trim()
                            ),
                        )
                    })
                })
                .collect::<Result<Vec<_>, _>>()?,
        ),
        None if a.grasp.is_none() && a.parameters.is_none() => {
            base.as_ref().and_then(|s| s.request.contact.clone())
        }
        None => None,
    };
    let centre = match (&a.at, &base) {
        (Some(s), _) => {
            numbers::<3>("--at", s, " (normal, distal, radial; mm)")?.map(|v| v / 1000.0)
        }
        (None, Some(s)) => s.centre,
        (None, None) => {
            return Err(Error::io(
                "--at",
                "give the can's place: --scene ID or --at N,D,R (mm, palm frame)",
            ))
        }
    };
    let axis = match (a.axis.as_deref(), &base) {
        (Some("normal"), _) => Axis::Normal,
        (Some("distal"), _) => Axis::Distal,
        (Some("radial"), _) => Axis::Radial,
        (Some(o), _) => {
            return Err(Error::io(
                "--axis",
                format!("`{o}`: expected normal, distal or radial"),
            ))
        }
        (None, Some(s)) => s.axis,
        (None, None) => Axis::Radial,
    };
    let scene = Scene {
        id: base.as_ref().map_or("request", |s| s.id),
        request: Request { target, contact },
        centre,
        axis,
        why: base.as_ref().map_or("", |s| s.why),
    };
    let (model, tree) = shadow_model()?;
    let request = scene
        .request
        .resolve()
        .map_err(|e| Error::io("grasp", e.to_string()))?;
    let from = match &a.from {
        Some(f) => numbers::<5>("--from", f, " in [0, 1]")?,
        None => scene.start().map_err(|e| Error::io("grasp", e))?,
    };
    let palm = synhand_muscle::scene::PalmFrame::of(&tree).map_err(|e| Error::io("shadow", e))?;
    let can = scene.object(&palm);
    let clearance =
        synhand_muscle::scene::palm_clearance(&tree, &can).map_err(|e| Error::io("shadow", e))?;
    if clearance < 0.0 {
        return Err(Error::io(
            "--at",
            format!(
                "the can cuts {:.1} mm into the palm; move it out along the normal",
                -clearance * 1000.0
            ),
        ));
    }
    let r = synhand_muscle::execution::execute(
        &model,
        &tree,
        &from,
        &request,
        &can,
        synhand_muscle::scene::SAMPLES,
    )
    .map_err(|e| Error::io("grasp", e))?;
    report(
        &[(scene, r)],
        &tree,
        &palm,
        a.output.as_deref(),
        &a.view,
        a.json,
    )
}

/// `synhand muscle scenes`: the five §IV scenes.
pub fn scenes(output: Option<&Path>, view: &str, json_out: bool) -> Result<(), Error> {
    let (model, tree) = shadow_model()?;
    let palm = synhand_muscle::scene::PalmFrame::of(&tree).map_err(|e| Error::io("shadow", e))?;
    let mut runs = Vec::new();
    for s in synhand_muscle::scene::scenes() {
        let r = s.run(&model, &tree).map_err(|e| Error::io(s.id, e))?;
        runs.push((s, r));
    }
    report(&runs, &tree, &palm, output, view, json_out)
}

fn report(
    runs: &[(
        synhand_muscle::scene::Scene,
        synhand_muscle::execution::GraspResult,
    )],
    tree: &synhand_core::KinematicTree,
    palm: &synhand_muscle::scene::PalmFrame,
    output: Option<&Path>,
    view: &str,
    json_out: bool,
) -> Result<(), Error> {
    use synhand_core::HandKinematics;
    let view = synhand_render::View::parse(view).map_err(|e| Error::io("--view", e))?;
    let names: Vec<&str> = tree.actuators().iter().map(|a| a.name.as_str()).collect();
    let mut svg_path = None;
    if let Some(dir) = output {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let mut frames = Vec::new();
        for (s, r) in runs {
            let verdict = if r.success { "ok" } else { "FAILED" };
            let mut f = synhand_render::figure(tree, &r.posture, format!("{}: {verdict}", s.id))?;
            f.show_object(tree, &r.posture, &s.object(palm));
            frames.push(f);
        }
        let path = dir.join("scenes.svg");
        synhand_core::output::write_atomic(
            &path,
            synhand_render::contact_sheet(&frames, &view, 3),
        )?;
        svg_path = Some(path);
    }
    if json_out {
        let v: Vec<_> = runs
            .iter()
            .map(|(s, r)| {
                json!({
                    "scene": s.id,
                    "grasp": r.grasp,
                    "can_centre_palm_m": s.centre,
                    "can_axis": s.axis,
                    "expected": r.expected,
                    "touched": r.touched,
                    "success": r.success,
                    "stopped_at_sample": r.stopped_at,
                    "samples": synhand_muscle::scene::SAMPLES,
                    "posture_rad": names.iter().zip(&r.posture).map(|(n, q)| (n.to_string(), json!(q))).collect::<serde_json::Map<_, _>>(),
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({"runs": v, "picture": svg_path}))
                .unwrap_or_default()
        );
        return Ok(());
    }
    let list = |d: &[synhand_muscle::taxonomy::Digit]| {
        serde_json::to_string(d)
            .unwrap_or_default()
            .replace(['"', '[', ']'], "")
    };
    println!(
        "{:<22} {:<16} {:<20} {:<34} {:<34} result",
        "scene", "grasp", "can (n,d,r mm) axis", "expected", "touched"
    );
    for (s, r) in runs {
        let c = s.centre.map(|v| (v * 1000.0).round());
        println!(
            "{:<22} {:<16} {:<20} {:<34} {:<34} {}",
            s.id,
            r.grasp,
            format!("{},{},{} {:?}", c[0], c[1], c[2], s.axis).to_lowercase(),
            list(&r.expected),
            list(&r.touched),
            if r.success { "ok" } else { "FAILED" }
        );
    }
    if let Some(p) = svg_path {
        println!("picture: {}", p.display());
    }
    Ok(())
}

#[derive(clap::Subcommand, Debug, Clone)]
pub enum MuscleCommand {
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
    /// The 33 Feix taxonomy grasps on the paradigmatic human hand (the muscle model on Shadow,
    /// its landmarks, the keypoints source's inverse kinematics): the table the paradigmatic
    /// hand's grasp library ships (hand-plugins/syngrasp/data/feix_taxonomy_paradigmatic.csv).
    HumanGrasps {
        #[arg(short, long, default_value = "out/feix_taxonomy_paradigmatic.csv")]
        output: PathBuf,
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
    Grasp(GraspArgs),
}

impl MuscleCommand {
    /// Runs the subcommand.
    pub fn run(self) -> Result<(), Error> {
        match self {
            MuscleCommand::Solve { constraints, json } => {
                crate::muscle::solve(constraints.as_deref(), json)?
            }
            MuscleCommand::Grasps { output, view, json } => {
                crate::muscle::grasps(&output, &view, json)?
            }
            MuscleCommand::HumanGrasps { output, json } => human_grasps(&output, json)?,
            MuscleCommand::Scenes { output, view, json } => {
                crate::muscle::scenes(output.as_deref(), &view, json)?
            }
            MuscleCommand::Grasp(a) => crate::muscle::grasp(&a)?,
        }
        Ok(())
    }
}
