//! `synhand grasp`: grasps judged by mechanics (the `synhand-grasp` crate) from the command
//! line: one grasp analysed, the shipped scenes' squeeze verdicts, and HANDS.DVI's §4.1 object
//! motion experiment.

use faer::Mat;
use nalgebra::{Point3, Vector3};
use serde::Serialize;
use serde_json::json;
use std::path::{Path, PathBuf};
use synhand_core::grasp::{ContactModel, GraspSettings, ObjectProperties};
use synhand_core::{Config, Error, HandKinematics, Pipeline};
use synhand_grasp::contacts::{centroid, Contact};
use synhand_grasp::{Analysis, Grasp, Options};

/// `synhand grasp ...`.
#[derive(clap::Subcommand, Debug)]
pub enum GraspCommand {
    /// One grasp: contacts, G, J, ranks, force closure, ε, σ_min(G), the quasi-static response
    /// and, with an object mass, the squeeze. The grasp is a close-until-contact of the config's
    /// target hand on its [object] towards a named grasp (--grasp), or contacts from a file
    /// (--contacts, at --posture or the target's initial posture).
    Analyze(AnalyzeArgs),
    /// Which of the shipped grasps hold an object of --mass kg: the muscle model's five §IV
    /// scenes on Shadow and the grasp net's eight held-out objects on the DEXMART-like hand.
    Scenes {
        #[arg(long, default_value = "0.2", value_parser = crate::args::positive)]
        mass: f64,
        #[arg(long)]
        json: bool,
    },
    /// HANDS.DVI §4.1: the paradigmatic hand holds a cube with its fingertips and four
    /// synergies move it; the same motion mapped onto DLR/HIT II and ModHa by the virtual
    /// sphere, joint to joint and fingertip IK; the cube's motion on each.
    Experiment {
        /// The folder of the mapping configs (default: the shipped ones).
        #[arg(long)]
        configs: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
}

fn err(what: &str, e: impl std::fmt::Display) -> Error {
    Error::io(what, e.to_string())
}

fn values(arg: &str, what: &str, n: Option<usize>) -> Result<Vec<f64>, Error> {
    let v: Result<Vec<f64>, _> = arg.split(',').map(|s| s.trim().parse::<f64>()).collect();
    let v = v.map_err(|e| err(what, format!("expected comma-separated numbers: {e}")))?;
    if v.iter().any(|x| !x.is_finite()) {
        return Err(err(what, "values must be finite"));
    }
    if let Some(n) = n {
        if v.len() != n {
            return Err(err(what, format!("expected {n} values, found {}", v.len())));
        }
    }
    Ok(v)
}

/// Runs one `synhand grasp` command.
pub fn run(cmd: GraspCommand) -> Result<(), Error> {
    match cmd {
        GraspCommand::Analyze(a) => analyze(&a),
        GraspCommand::Scenes { mass, json } => {
            let rows = scenes(mass)?;
            print_scenes(&rows, mass, json);
            Ok(())
        }
        GraspCommand::Experiment { configs, json } => {
            let dir = configs
                .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/mapping"));
            let e = experiment(&dir)?;
            print_experiment(&e, json);
            Ok(())
        }
    }
}

/// What `synhand grasp analyze` is asked.
#[derive(clap::Args, Debug)]
pub struct AnalyzeArgs {
    pub config: PathBuf,
    /// A grasp of the source's library to close towards (`open` first, then
    /// close-until-contact).
    #[arg(long, conflicts_with = "contacts")]
    pub grasp: Option<String>,
    /// Contacts as link, point and normal in the link frame (TOML or JSON).
    #[arg(long)]
    pub contacts: Option<PathBuf>,
    /// With --contacts: the target's posture (comma-separated radians, actuator order).
    #[arg(long, requires = "contacts")]
    pub posture: Option<String>,
    /// A synergy reference change to report the quasi-static response to (comma-separated).
    #[arg(long)]
    pub dz: Option<String>,
    /// An external wrench on the object, fx,fy,fz,mx,my,mz (N, N·m).
    #[arg(long)]
    pub wrench: Option<String>,
    /// The object instead of the config's: a TOML file with one `[object]` section (shape,
    /// size and pose in the target's base frame, mass, friction, stiffness), as in a config.
    #[arg(long)]
    pub object: Option<PathBuf>,
    /// Also ε of the L∞ grasp wrench space (every normal force at most 1; about 1 ms more).
    #[arg(long)]
    pub linf: bool,
    /// ε from Qhull's whole hull (the reference) instead of the inner polytope.
    #[arg(long)]
    pub qhull: bool,
    /// Draw the hand, the object, the contacts, normals and friction cones to this SVG.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

/// The analysis `synhand grasp analyze` prints.
pub fn analysis(a: &AnalyzeArgs) -> Result<(Analysis, String), Error> {
    let reg = crate::registry();
    let mut cfg = Config::load(&a.config)?;
    if let Some(o) = &a.object {
        cfg.replace_object(o)?;
    }
    let mut pipe = Pipeline::from_config(&cfg, &reg)?;
    let target = pipe.target_hand().clone();
    let na = target.n_actuators();
    let wrench = match &a.wrench {
        Some(w) => {
            let v = values(w, "--wrench", Some(6))?;
            Some(std::array::from_fn(|i| v[i]))
        }
        None => None,
    };
    let squeeze = cfg
        .grasp
        .squeeze
        .unwrap_or(cfg.object_properties.mass.is_some());
    let mut options = Options {
        dz_r: None,
        wrench,
        squeeze,
        linf: a.linf,
        qhull: a.qhull,
    };
    let (analysis, space) = if let Some(file) = &a.contacts {
        let q = match &a.posture {
            Some(p) => values(p, "--posture", Some(na))?,
            None => pipe.initial_target().to_vec(),
        };
        let f = synhand_grasp::ContactFile::load(file)
            .map_err(|e| err(&file.display().to_string(), e))?;
        let (contacts, centre) = f
            .contacts(target.as_ref(), &q, cfg.grasp.contact_model)
            .map_err(|e| err(&file.display().to_string(), e))?;
        // The actuators that move a contact: non-zero columns of J.
        let j = synhand_grasp::matrices::hand_jacobian(target.as_ref(), &q, &contacts)
            .map_err(|e| err("contacts", e))?;
        let moves: Vec<bool> = (0..na)
            .map(|c| (0..j.nrows()).any(|r| j[(r, c)] != 0.0))
            .collect();
        let (s, names, space) = squeeze_synergies(&mut pipe, &moves, &cfg, a, &mut options)?;
        let g = Grasp {
            hand: target.as_ref(),
            q,
            contacts,
            centre,
            synergies: s,
            synergy_names: names,
        };
        (
            synhand_grasp::analyze(&g, &cfg.grasp, &cfg.object_properties, &options)
                .map_err(|e| err("grasp", e))?,
            space,
        )
    } else {
        let name = a.grasp.as_deref().ok_or_else(|| {
            err(
                "synhand grasp analyze",
                "name a grasp to close towards (--grasp NAME) or give contacts (--contacts FILE)",
            )
        })?;
        let object = cfg.object.ok_or_else(|| {
            err(
                &a.config.display().to_string(),
                "--grasp closes the hand on the config's [object]: add one (shape, size, pose in the target hand's base frame)",
            )
        })?;
        let text = format!(
            "name = \"analyze {name}\"\n[[step]]\nkind = \"open\"\nduration = 1.0\n[[step]]\nkind = \"close-until-contact\"\ngrasp = \"{name}\"\nduration = 1.0\n"
        );
        let prog = synhand_program::Program::parse(&text, Path::new("<grasp>"))
            .map_err(|e| err("--grasp", e))?;
        let lib = synhand_program::GraspLibrary::for_pipeline(&pipe, &reg);
        let start = vec![0.0; pipe.source().input_dim()];
        let start = lib.get("open").cloned().unwrap_or(start);
        let segs = synhand_program::compile(
            &prog,
            &text,
            Path::new("<grasp>"),
            &pipe,
            &lib,
            &reg,
            &start,
            Some(&object),
        )
        .map_err(|e| err("--grasp", e))?;
        let pb = synhand_program::play(&mut pipe, &segs, Some(&object))?;
        let c = pb
            .contacts
            .last()
            .ok_or_else(|| err("--grasp", "the closing reported no contacts"))?;
        let hand = target.as_ref();
        let moves = synhand_grasp::contact_actuators(hand, &c.contact_posture, &c.contact_pieces)
            .map_err(|e| err("grasp", e))?;
        let (s, names, space) = squeeze_synergies(&mut pipe, &moves, &cfg, a, &mut options)?;
        let an = synhand_grasp::analyze_closing(
            hand,
            &c.contact_posture,
            &object,
            &c.contact_pieces,
            s,
            names,
            &cfg.grasp,
            &cfg.object_properties,
            &options,
        )
        .map_err(|e| err(&format!("grasp `{name}`"), e))?;
        (an, space)
    };
    if let Some(path) = &a.svg {
        let fig = figure(
            target.as_ref(),
            &analysis,
            cfg.object.as_ref(),
            &cfg.object_properties,
        )?;
        crate::io::write_atomic(path, fig.as_bytes())?;
    }
    Ok((analysis, space.to_string()))
}

/// The synergy matrix the squeeze goes through ([`synhand_grasp::pipeline_synergies`]), and
/// `--dz` read against its columns.
fn squeeze_synergies(
    pipe: &mut Pipeline,
    moves: &[bool],
    cfg: &Config,
    a: &AnalyzeArgs,
    options: &mut Options,
) -> Result<(Mat<f64>, Vec<String>, &'static str), Error> {
    let (s, names, space) =
        synhand_grasp::pipeline_synergies(pipe, moves, cfg.grasp.squeeze_through)
            .map_err(|e| err("synergies", e))?;
    if let Some(d) = &a.dz {
        options.dz_r = Some(values(
            d,
            &format!("--dz (one per {space} coordinate: {names:?})"),
            Some(s.ncols()),
        )?);
    }
    Ok((s, names, space))
}

fn analyze(a: &AnalyzeArgs) -> Result<(), Error> {
    let (an, space) = analysis(a)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&an).unwrap_or_default());
        return Ok(());
    }
    println!(
        "grasp on `{}`: {} contacts ({}), the squeeze through {space} {:?}",
        an.hand,
        an.contacts.len(),
        an.contacts
            .iter()
            .map(|c| c.link.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        an.synergies
    );
    let r = &an.ranks;
    println!(
        "  rank G {} , rank J {}, rank J S {}; internal forces {} (controllable by the synergies: {}); rigid-body motions {}",
        r.rank_g,
        r.rank_j,
        r.rank_js,
        r.internal_forces,
        r.controllable_internal_forces
            .map(|c| c.to_string())
            .unwrap_or_else(|| "-".into()),
        r.rigid_body_motions.len()
    );
    let q = &an.quality;
    println!(
        "  force closure: {} (μ = {}, {} cone edges); ε L1 = {:.4}{}; σ_min(G) = {:.4}, isotropy {:.4} (torque scale {:.1} mm)",
        if q.force_closure { "yes" } else { "no" },
        q.cones.friction,
        q.cones.edges,
        q.epsilon_l1.value,
        q.epsilon_linf
            .as_ref()
            .map(|e| format!(", ε L∞ = {:.4}", e.value))
            .unwrap_or_default(),
        q.sigma_min_g,
        q.isotropy,
        q.cones.torque_scale * 1e3
    );
    if let Some(e) = &an.quasistatic_error {
        println!("  quasi-static model: none: {e}");
    }
    if let Some(resp) = &an.response {
        println!(
            "  response: object moves {:.3} mm, turns {:.3} deg; contact energy {:.3e} J",
            1e3 * Vector3::new(resp.du[0], resp.du[1], resp.du[2]).norm(),
            Vector3::new(resp.du[3], resp.du[4], resp.du[5])
                .norm()
                .to_degrees(),
            resp.contact_energy
        );
    }
    if let Some(s) = &an.squeeze {
        if s.holds {
            let [lo, hi] = s.normal_force_range();
            println!(
                "  squeeze: holds {} wrenches; normal forces {lo:.2}..{hi:.2} N, friction margin left {:.2}, effort {}",
                s.cases.len(),
                s.friction_margin,
                s.effort_ratio
                    .map(|r| format!("{:.0}% of the limit", 100.0 * r))
                    .unwrap_or_else(|| "unbounded (no effort limits known)".into())
            );
        } else {
            println!(
                "  squeeze: cannot hold: {}",
                s.reason.as_deref().unwrap_or("")
            );
        }
    }
    if let Some(p) = &a.svg {
        println!("  picture: {}", p.display());
    }
    Ok(())
}

/// The hand at the contact posture with the object, the contact points, their normals and
/// friction cones (SVG).
pub fn figure(
    hand: &dyn HandKinematics,
    a: &Analysis,
    object: Option<&synhand_core::contact::Object>,
    props: &ObjectProperties,
) -> Result<String, Error> {
    let mut f = synhand_render::figure(
        hand,
        &a.posture,
        format!(
            "{}: {} contacts, closure {}, ε {:.3}",
            a.hand,
            a.contacts.len(),
            if a.quality.force_closure { "yes" } else { "no" },
            a.quality.epsilon_l1.value
        ),
    )?;
    if let Some(o) = object {
        f.outline = synhand_render::object_wire(o);
    }
    let mu = props.friction_or_default();
    let len = 0.015;
    for (i, c) in a.contacts.iter().enumerate() {
        f.points.push((format!("c{i}"), c.point));
        // The normal, drawn outward from the surface, and the cone of forces the finger may
        // apply, drawn on the finger's side.
        f.outline.push([c.point, c.point - c.normal * len]);
        let (t1, t2) = c.tangents();
        for j in 0..8 {
            let th = 2.0 * std::f64::consts::PI * j as f64 / 8.0;
            let d = (c.normal + (t1 * th.cos() + t2 * th.sin()) * mu).normalize();
            f.outline.push([c.point, c.point - d * len]);
        }
    }
    Ok(synhand_render::svg(&f, &synhand_render::View::default()))
}

/// One row of `synhand grasp scenes`.
#[derive(Debug, Clone, Serialize)]
pub struct SceneRow {
    pub set: String,
    pub grasp: String,
    pub hand: String,
    /// The analysis with the squeeze through the method's synergies.
    pub analysis: Analysis,
    /// The squeeze through the contact fingers' joints one by one (what a fully actuated hand
    /// could command), for comparison.
    pub joint_squeeze: Option<synhand_grasp::Squeeze>,
}

/// The squeeze verdicts for the muscle model's §IV scenes on Shadow and the grasp net's
/// held-out objects on the DEXMART-like hand, each with an object of `mass` kg (default
/// `[grasp]` settings: hard fingers, μ = 0.5, safety factor 2, margin 0.2).
pub fn scenes(mass: f64) -> Result<Vec<SceneRow>, Error> {
    if !(mass.is_finite() && mass > 0.0) {
        return Err(err(
            "--mass",
            format!("expected a positive mass in kg, found {mass}"),
        ));
    }
    let props = ObjectProperties {
        mass: Some(mass),
        ..Default::default()
    };
    let mut rows = Vec::new();
    // The muscle model's scenes: S = ∂q/∂(grasp parameters) at the request's parameters.
    let (model, tree) = crate::muscle::shadow_model()?;
    use synhand_core::SynergySource;
    let palm = synhand_muscle::scene::PalmFrame::of(&tree).map_err(|e| err("shadow", e))?;
    for s in synhand_muscle::scene::scenes() {
        let r = s.run(&model, &tree).map_err(|e| err(s.id, e))?;
        let object = s.object(&palm);
        let params = s.request.resolve().map_err(|e| err(s.id, e))?.parameters;
        let mut sm = Mat::zeros(tree.n_actuators(), 5);
        model
            .synergy_matrix(&params, sm.as_mut())
            .map_err(|e| err(s.id, e))?;
        let moves = synhand_grasp::contact_actuators(&tree, &r.posture, &r.contact_pieces)
            .map_err(|e| err(s.id, e))?;
        let (analysis, joint_squeeze) = both_squeezes(
            &tree,
            &r.posture,
            &object,
            &r.contact_pieces,
            synhand_grasp::masked(sm, &moves),
            model.input_names().to_vec(),
            &moves,
            &props,
        )
        .map_err(|e| err(s.id, e))?;
        rows.push(SceneRow {
            set: "muscle §IV".into(),
            grasp: s.id.to_string(),
            hand: tree.name().to_string(),
            analysis,
            joint_squeeze,
        });
    }
    // The grasp net's held-out objects, executed on the DEXMART-like hand: S = E.
    let m = crate::grasp_net::load_model(None)?;
    let hand = crate::grasp_net::dexmart()?;
    let generator = synhand_grasp_net::generator::Generator::new(hand.as_ref())
        .map_err(|e| err("dexmart", e))?;
    let lin = m.linear_synergies().map_err(|e| err("grasp-net", e))?;
    for spec in synhand_grasp_net::objects::held_out_set() {
        let alpha = m.predict(&spec);
        let target = m.posture(&alpha);
        let g = generator
            .execute(&spec, &target)
            .map_err(|e| err(&spec.label(), e))?;
        let pieces: Vec<Vec<usize>> = g.digits.iter().map(|d| d.pieces.clone()).collect();
        let mut sm = Mat::zeros(hand.n_actuators(), lin.synergy_dim());
        lin.synergy_matrix(&alpha, sm.as_mut())
            .map_err(|e| err("grasp-net", e))?;
        let moves = synhand_grasp::contact_actuators(hand.as_ref(), &g.posture, &pieces)
            .map_err(|e| err(&spec.label(), e))?;
        let (analysis, joint_squeeze) = both_squeezes(
            hand.as_ref(),
            &g.posture,
            &g.object,
            &pieces,
            synhand_grasp::masked(sm, &moves),
            (1..=lin.synergy_dim())
                .map(|k| format!("alpha{k}"))
                .collect(),
            &moves,
            &props,
        )
        .map_err(|e| err(&spec.label(), e))?;
        rows.push(SceneRow {
            set: "grasp net, held out".into(),
            grasp: spec.label(),
            hand: hand.name().to_string(),
            analysis,
            joint_squeeze,
        });
    }
    Ok(rows)
}

/// A closing analysed with the squeeze through `s`, and the squeeze through the joints that
/// `moves` marks (default `[grasp]` settings).
#[allow(clippy::too_many_arguments)]
fn both_squeezes(
    hand: &dyn HandKinematics,
    q: &[f64],
    object: &synhand_core::contact::Object,
    pieces: &[Vec<usize>],
    s: Mat<f64>,
    names: Vec<String>,
    moves: &[bool],
    props: &ObjectProperties,
) -> Result<(Analysis, Option<synhand_grasp::Squeeze>), synhand_grasp::GraspError> {
    let settings = GraspSettings::default();
    let options = Options {
        squeeze: true,
        ..Default::default()
    };
    let a = synhand_grasp::analyze_closing(
        hand, q, object, pieces, s, names, &settings, props, &options,
    )?;
    let (sj, nj) = synhand_grasp::joint_synergies(hand, moves);
    let j = synhand_grasp::analyze_closing(
        hand, q, object, pieces, sj, nj, &settings, props, &options,
    )?;
    Ok((a, j.squeeze))
}

fn print_scenes(rows: &[SceneRow], mass: f64, json_out: bool) {
    if json_out {
        let v: Vec<_> = rows
            .iter()
            .map(|r| {
                json!({
                    "set": r.set, "grasp": r.grasp, "hand": r.hand,
                    "summary": synhand_grasp::Summary::of(&r.analysis, "synergies"),
                    "joint_squeeze": r.joint_squeeze,
                    "analysis": r.analysis,
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({"mass_kg": mass, "grasps": v}))
                .unwrap_or_default()
        );
        return;
    }
    println!("Which grasps hold a {mass} kg object against its weight × 2 in all six directions (hard fingers, μ = 0.5, margin 0.2, K_c 1000 N/m, K_q 2 N·m/rad):");
    let verdict = |s: Option<&synhand_grasp::Squeeze>| match s {
        Some(s) if s.holds => {
            let [lo, hi] = s.normal_force_range();
            format!(
                "holds ({lo:.2}..{hi:.2} N, effort {:.1}%)",
                100.0 * s.effort_ratio.unwrap_or(f64::NAN)
            )
        }
        Some(s) => match s.effort_ratio {
            Some(r) => format!("no (needs {r:.2}× the effort limit)"),
            None if s.reason.as_deref().is_some_and(|r| r.contains("rank G")) => {
                "no (object not restrained)".into()
            }
            None if s
                .reason
                .as_deref()
                .is_some_and(|r| r.contains("past their limits")) =>
            {
                "no (joint limits)".into()
            }
            None => "no (friction cones)".into(),
        },
        None => "-".into(),
    };
    for r in rows {
        let a = &r.analysis;
        println!(
            "  {:<20} {:<26} {} contacts, force closure {:<3}, ε {:.3}; through the synergies: {:<32} through the joints: {}",
            r.set,
            r.grasp,
            a.contacts.len(),
            if a.quality.force_closure { "yes" } else { "no" },
            a.quality.epsilon_l1.value,
            verdict(a.squeeze.as_ref()),
            verdict(r.joint_squeeze.as_ref())
        );
    }
}

/// One hand's cube motion in the §4.1 experiment.
#[derive(Debug, Clone, Serialize)]
pub struct CubeMotion {
    pub hand: String,
    pub mapping: String,
    /// The cube's translation at the end of the motion, metres (hand base frame).
    pub translation: [f64; 3],
    /// Its rotation vector at the end, radians.
    pub rotation: [f64; 3],
    /// Per step, the translation so far.
    pub path: Vec<[f64; 3]>,
    /// The mean angle between the human and this hand's translation steps, degrees.
    pub mean_angle_deg: f64,
    /// The angle between the final translations, degrees.
    pub final_angle_deg: f64,
    /// `‖Δp_robot‖ / ‖Δp_human‖`.
    pub length_ratio: f64,
    /// `‖Δp_robot − Δp_human‖` of the final translations, metres: how far this cube ends from
    /// where the human hand's went (both in their hands' base frames, unscaled).
    pub translation_error: f64,
    /// `‖θ_robot − θ_human‖ / ‖θ_human‖` of the final rotation vectors (rotations are not
    /// scaled by the mapping, so they compare directly).
    pub rotation_error: f64,
}

/// The §4.1 experiment's result.
#[derive(Debug, Clone, Serialize)]
pub struct Experiment {
    /// The synergy reference change (first four Santello synergies) at the end of the motion.
    pub dz: Vec<f64>,
    pub human: CubeMotion,
    pub robots: Vec<CubeMotion>,
    /// The paper's object displacements: human, ModHa, DLR/HIT II (mm).
    pub paper_mm: [f64; 3],
}

/// Steps of the §4.1 motion.
pub const EXPERIMENT_STEPS: usize = 100;
/// The human cube's displacement the motion is scaled to, metres (the paper's 5.9 mm).
pub const EXPERIMENT_HUMAN_MM: f64 = 5.9;

/// Contacts at a hand's reference points (fingertips), hard fingers, normals towards the
/// centre of the smallest sphere enclosing them (HANDS.DVI's virtual object, whose centre §4.1
/// tracks): a grasp of a cube by the fingertips (the first-order model sees the contact points
/// and normals only).
pub fn fingertip_contacts(
    hand: &dyn HandKinematics,
    q: &[f64],
) -> Result<(Vec<Contact>, Point3<f64>), Error> {
    let n = hand.reference_points().len();
    let mut pts = vec![Point3::origin(); n];
    hand.reference_positions(q, &mut pts)?;
    let mut c: Vec<Contact> = hand
        .reference_points()
        .iter()
        .zip(&pts)
        .map(|(r, p)| Contact {
            link: r.link.clone(),
            finger: Some(r.name.clone()),
            point: *p,
            normal: Vector3::z(),
            model: ContactModel::HardFinger,
            gap: 0.0,
        })
        .collect();
    let o = synhand_virtual_sphere::min_enclosing_sphere(&pts)
        .map(|s| s.center)
        .unwrap_or_else(|| centroid(&c));
    for x in &mut c {
        let d = o - x.point;
        x.normal = d / d.norm().max(1e-12);
    }
    Ok((c, o))
}

/// The quasi-static model of a fingertip cube grasp on `hand` at `q`, driven through `s`.
fn cube_model(
    hand: &dyn HandKinematics,
    q: &[f64],
    s: Mat<f64>,
) -> Result<synhand_grasp::QuasiStatic, Error> {
    let (contacts, o) = fingertip_contacts(hand, q)?;
    let g = synhand_grasp::matrices::grasp_matrix(&contacts, &o);
    let j = synhand_grasp::matrices::hand_jacobian(hand, q, &contacts)
        .map_err(|e| err("jacobian", e))?;
    let settings = GraspSettings::default();
    let k =
        synhand_grasp::HandStiffness::resolve(hand, &settings).map_err(|e| err("stiffness", e))?;
    let kc = synhand_grasp::quasistatic::contact_stiffness(
        &contacts,
        synhand_core::grasp::DEFAULT_CONTACT_STIFFNESS,
        settings.torsional_stiffness,
    );
    synhand_grasp::QuasiStatic::new(
        g.as_ref(),
        j.as_ref(),
        s.as_ref(),
        synhand_grasp::Stiffness {
            contact: kc,
            joint: k.joint_stiffness,
            synergy: None,
        },
    )
    .map_err(|e| err(hand.name(), e))
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let d = a.norm() * b.norm();
    if d < 1e-300 {
        return 0.0;
    }
    (a.dot(b) / d).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Runs the §4.1 experiment on the mapping configs in `dir`
/// (`{dlr-hit2,modular}-{virtual-sphere,joint-to-joint,fingertip}.toml`).
///
/// The human: the paradigmatic hand at its configs' start (the Santello mean), contacts at its
/// five fingertips, the cube's centre at their centroid. Of the unit combinations of the first
/// four synergies, the one that moves the cube most (the top right-singular vector of the
/// cube-motion map `∂Δu/∂Δz_r`), scaled so the human cube moves 5.9 mm (the paper's human
/// figure), is ramped in [`EXPERIMENT_STEPS`] steps through each config's pipeline. Each robot
/// holds its own cube at its fingertips' centroid; the cube moves by the quasi-static model with
/// the robot's commands as joint references (`Δu = V_q X Δq_r`), linearised at the grasp, as
/// the human's does with `S Δz_r`.
pub fn experiment(dir: &Path) -> Result<Experiment, Error> {
    let reg = crate::registry();
    let names = [
        ("dlr-hit2", "virtual-sphere"),
        ("dlr-hit2", "joint-to-joint"),
        ("dlr-hit2", "fingertip"),
        ("modular", "virtual-sphere"),
        ("modular", "joint-to-joint"),
        ("modular", "fingertip"),
    ];
    // The human side from the first config.
    let first = Config::load(dir.join("dlr-hit2-virtual-sphere.toml"))?;
    let mut pipe = Pipeline::from_config(&first, &reg)?;
    let nu = pipe.source().input_dim();
    let mut cmd = vec![0.0; pipe.target_hand().n_actuators()];
    let z0 = vec![0.0; nu];
    pipe.step(&z0, &mut cmd)?;
    let human = pipe.source_hand().clone();
    let qh0 = pipe.source_posture().to_vec();
    let nq = human.n_actuators();
    let mut s_full = Mat::zeros(nq, pipe.source().synergy_dim());
    pipe.source()
        .synergy_matrix(pipe.synergy_coordinates(), s_full.as_mut())
        .map_err(|e| err("santello", e))?;
    let s4 = Mat::from_fn(nq, 4, |r, c| s_full[(r, c)]);
    let qs_h = cube_model(human.as_ref(), &qh0, s4.clone())?;
    let v = qs_h.object_motion_map();
    let vt = Mat::from_fn(3, 4, |r, c| v[(r, c)]);
    let (sv, right) = synhand_grasp::linalg::svd(vt.as_ref());
    let scale = EXPERIMENT_HUMAN_MM * 1e-3 / sv[0];
    let dz: Vec<f64> = (0..4).map(|k| right[(k, 0)] * scale).collect();
    let gap0 = vec![0.0; qs_h.g.ncols()];
    let human_motion = |t: f64| -> Vec<f64> {
        let d: Vec<f64> = dz.iter().map(|x| x * t).collect();
        qs_h.solve(&d, &[0.0; 6], &gap0).du
    };
    let path_h: Vec<[f64; 3]> = (0..=EXPERIMENT_STEPS)
        .map(|k| {
            let u = human_motion(k as f64 / EXPERIMENT_STEPS as f64);
            [u[0], u[1], u[2]]
        })
        .collect();
    let end_h = human_motion(1.0);
    let rot_h = Vector3::new(end_h[3], end_h[4], end_h[5]);
    let motion =
        |hand: &str, mapping: &str, path: Vec<[f64; 3]>, end: &[f64], reference: &[[f64; 3]]| {
            let v3 = |p: &[f64; 3]| Vector3::new(p[0], p[1], p[2]);
            let mut angles = 0.0;
            let mut n = 0;
            for k in 1..path.len() {
                let a = v3(&path[k]) - v3(&path[k - 1]);
                let b = v3(&reference[k]) - v3(&reference[k - 1]);
                if a.norm() > 0.0 && b.norm() > 0.0 {
                    angles += angle_deg(&a, &b);
                    n += 1;
                }
            }
            let t = Vector3::new(end[0], end[1], end[2]);
            let th = v3(reference.last().unwrap());
            CubeMotion {
                hand: hand.to_string(),
                mapping: mapping.to_string(),
                translation: [end[0], end[1], end[2]],
                rotation: [end[3], end[4], end[5]],
                path,
                mean_angle_deg: if n > 0 { angles / n as f64 } else { 0.0 },
                final_angle_deg: angle_deg(&t, &th),
                length_ratio: t.norm() / th.norm(),
                translation_error: (t - th).norm(),
                rotation_error: (Vector3::new(end[3], end[4], end[5]) - rot_h).norm()
                    / rot_h.norm(),
            }
        };
    let human_row = motion(
        "paradigmatic",
        "(the human hand)",
        path_h.clone(),
        &end_h,
        &path_h,
    );
    let mut robots = Vec::new();
    for (hand, mapping) in names {
        let cfg = Config::load(dir.join(format!("{hand}-{mapping}.toml")))?;
        let mut p = Pipeline::from_config(&cfg, &reg)?;
        let robot = p.target_hand().clone();
        let nr = robot.n_actuators();
        let mut c = vec![0.0; nr];
        let mut u = vec![0.0; nu];
        p.step(&u, &mut c)?;
        let qr0 = c.clone();
        let qs_r = cube_model(robot.as_ref(), &qr0, Mat::identity(nr, nr))?;
        let gap = vec![0.0; qs_r.g.ncols()];
        let mut path = vec![[0.0; 3]];
        let mut end = vec![0.0; 6];
        for k in 1..=EXPERIMENT_STEPS {
            let t = k as f64 / EXPERIMENT_STEPS as f64;
            for (i, d) in dz.iter().enumerate() {
                u[i] = d * t;
            }
            p.step(&u, &mut c)?;
            let dq: Vec<f64> = c.iter().zip(&qr0).map(|(a, b)| a - b).collect();
            end = qs_r.solve(&dq, &[0.0; 6], &gap).du;
            path.push([end[0], end[1], end[2]]);
        }
        robots.push(motion(hand, mapping, path, &end, &path_h));
    }
    Ok(Experiment {
        dz,
        human: human_row,
        robots,
        paper_mm: [5.9, 3.61, 7.69],
    })
}

fn print_experiment(e: &Experiment, json_out: bool) {
    if json_out {
        println!("{}", serde_json::to_string_pretty(e).unwrap_or_default());
        return;
    }
    let mm = |p: &[f64; 3]| 1e3 * Vector3::new(p[0], p[1], p[2]).norm();
    let deg = |p: &[f64; 3]| Vector3::new(p[0], p[1], p[2]).norm().to_degrees();
    println!(
        "HANDS.DVI §4.1: a cube held at the fingertips, moved by the first four Santello synergies (Δz_r = {:?})",
        e.dz.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>()
    );
    println!(
        "  human (paradigmatic): cube moves {:.2} mm, turns {:.2} deg (the paper's human cube: {} mm)",
        mm(&e.human.translation),
        deg(&e.human.rotation),
        e.paper_mm[0]
    );
    for r in &e.robots {
        let paper = match r.hand.as_str() {
            "modular" => format!(" (paper, ModHa: {} mm)", e.paper_mm[1]),
            _ => format!(" (paper, DLR/HIT II: {} mm)", e.paper_mm[2]),
        };
        println!(
            "  {:<9} {:<15} cube moves {:6.2} mm{paper}, turns {:5.2} deg; direction off the human's by {:5.1} deg at the end, {:5.1} deg per step on average; length ratio {:.2}; ends {:.2} mm from the human's cube; rotation error {:.0}%",
            r.hand,
            r.mapping,
            mm(&r.translation),
            deg(&r.rotation),
            r.final_angle_deg,
            r.mean_angle_deg,
            r.length_ratio,
            1e3 * r.translation_error,
            100.0 * r.rotation_error
        );
    }
}
