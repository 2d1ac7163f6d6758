//! `synhand hands`, `hand show|sheet`, `check`: what is registered, what a hand is, whether a
//! config builds.

use std::path::PathBuf;
use synhand_core::{Config, Error, Pipeline};

/// Build the pipeline a config describes and print the fully resolved config.
#[derive(clap::Args, Debug, Clone)]
pub struct CheckArgs {
    pub config: PathBuf,
    /// Print the summary and the resolved config (as TOML text) as JSON.
    #[arg(long)]
    pub json: bool,
}

impl CheckArgs {
    /// `synhand check`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let Self { config, json } = self;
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
        let roles = joint_roles(&c, &p);
        if json {
            crate::cmd::print_json(&serde_json::json!({
                "config": config, "ok": true,
                "joint_roles": roles.as_ref().map(|r| r.iter().map(|(p, overridden)| serde_json::json!({
                    "role": p.role.to_string(), "source": p.source, "target": p.target,
                    "scale": p.scale, "offset": p.offset, "overridden": overridden,
                })).collect::<Vec<_>>()),
                "source_hand": p.source_hand().name(), "source_actuators": p.source_hand().n_actuators(),
                "method": p.source().method(), "mapping": p.mapping().method(),
                "target_hand": p.target_hand().name(), "target_actuators": p.target_hand().n_actuators(),
                "resolved": c.resolved(),
            }));
            return Ok(());
        }
        println!("# {}: OK. source hand `{}` ({} actuators) -> {} -> {} -> target hand `{}` ({} actuators)",
            config.display(), p.source_hand().name(), p.source_hand().n_actuators(), p.source().method(), p.mapping().method(), p.target_hand().name(), p.target_hand().n_actuators());
        if let Some(r) = &roles {
            println!("# joints paired by role (q_target = scale * q_source + offset; a `joints` row overrides):");
            for (p, overridden) in r {
                println!(
                    "#   {:<28} {:>18} -> {:<14} scale {:+} offset {:+.4}{}",
                    p.role.to_string(),
                    p.source,
                    p.target,
                    p.scale,
                    p.offset,
                    if *overridden {
                        "  (overridden by the table)"
                    } else {
                        ""
                    }
                );
            }
        }
        println!("# resolved config:");
        print!("{}", c.resolved());
        Ok(())
    }
}

/// The rows a `joint-to-joint` mapping pairs by role (`by_role`, or no `joints` table), each
/// with whether a table row overrides it; `None` for other mappings.
fn joint_roles(c: &Config, p: &Pipeline) -> Option<Vec<(synhand_core::roles::RolePair, bool)>> {
    if p.mapping().method() != "joint-to-joint" {
        return None;
    }
    let t: serde_json::Map<String, serde_json::Value> = c.mapping.params().ok()?;
    let table: Vec<String> = t
        .get("joints")
        .and_then(|v| v.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|r| r.get("target").and_then(|x| x.as_str()).map(String::from))
                .collect()
        })
        .unwrap_or_default();
    let by_role = t
        .get("by_role")
        .and_then(|v| v.as_bool())
        .unwrap_or(table.is_empty());
    if !by_role {
        return None;
    }
    let pairs =
        synhand_core::roles::correspondence(p.source_hand().as_ref(), p.target_hand().as_ref())
            .ok()?;
    Some(
        pairs
            .into_iter()
            .map(|r| {
                let o = table.contains(&r.target);
                (r, o)
            })
            .collect(),
    )
}

/// `synhand hands`: the registered hands, synergy methods, mappings and datasets.
pub fn list(json: bool) -> Result<(), Error> {
    let reg = crate::registry();
    if json {
        let named = |v: Vec<(&str, &str)>| {
            v.into_iter()
                .map(|(n, d)| serde_json::json!({"name": n, "description": d}))
                .collect::<Vec<_>>()
        };
        crate::cmd::print_json(&serde_json::json!({
            "hands": named(reg.hands().map(|(n, d)| (n.as_str(), d)).collect()),
            "synergy_methods": named(reg.synergies().map(|(n, d)| (n.as_str(), d)).collect()),
            "mappings": named(reg.mappings().map(|(n, d)| (n.as_str(), d)).collect()),
            "datasets": reg.datasets().map(|d| serde_json::json!({"name": d.name, "description": d.description, "hand": d.hand})).collect::<Vec<_>>(),
        }));
        return Ok(());
    }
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
    Ok(())
}

/// `synhand hand`: inspect a hand.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum HandCommand {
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
        #[arg(long)]
        json: bool,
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

impl HandCommand {
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        match self {
            HandCommand::Show {
                hand,
                json,
                render,
                view,
                posture,
            } => {
                let h = crate::show::resolve_hand(&hand, &reg)?;
                let s = crate::show::summarize(h.as_ref())?;
                if let Some(out) = &render {
                    let view =
                        synhand_render::View::parse(&view).map_err(|e| Error::io("--view", e))?;
                    let init = crate::cmd::parse_posture(&posture, true)?;
                    let q = init
                        .resolve(h.actuators())
                        .map_err(|e| Error::io("--posture", e))?;
                    let fig =
                        synhand_render::figure(h.as_ref(), &q, format!("{hand} ({posture})"))?;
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
                    crate::cmd::print_json(&s);
                } else {
                    print!("{}", crate::show::render(&s));
                }
            }
            HandCommand::Sheet {
                hands,
                output,
                view,
                posture,
                columns,
                json,
            } => {
                let view =
                    synhand_render::View::parse(&view).map_err(|e| Error::io("--view", e))?;
                let init = crate::cmd::parse_posture(&posture, false)?;
                let mut frames = Vec::new();
                for name in &hands {
                    let h = crate::show::resolve_hand(name, &reg)?;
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
                if json {
                    crate::cmd::print_json(
                        &serde_json::json!({"hands": hands, "output": output, "drawn": frames.len()}),
                    );
                } else {
                    println!("{} hands drawn to {}", frames.len(), output.display());
                }
            }
        }
        Ok(())
    }
}

/// The JSON Schema of configs (every registered plugin's parameters included) or of grasp
/// programs, for editors and validators.
#[derive(clap::Args, Debug, Clone)]
pub struct SchemaArgs {
    /// The grasp program format instead of the config.
    #[arg(long)]
    pub program: bool,
    /// Write it here instead of stdout.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
}

impl SchemaArgs {
    /// `synhand schema`.
    pub fn run(self) -> Result<(), Error> {
        let schema = if self.program {
            let mut s = synhand_core::schema::of::<synhand_program::Program>();
            if let Some(o) = s.as_object_mut() {
                o.insert(
                    "$schema".into(),
                    "https://json-schema.org/draft/2020-12/schema".into(),
                );
                o.insert("title".into(), "synhand grasp program".into());
            }
            s
        } else {
            crate::registry().config_schema()
        };
        let text = serde_json::to_string_pretty(&schema).unwrap_or_default() + "\n";
        match &self.output {
            Some(o) => synhand_core::output::write_atomic(o, text)?,
            None => print!("{text}"),
        }
        Ok(())
    }
}
