//! `synhand play` and `examples`: grasp programs, offline and online.

use serde_json::json;
use std::path::PathBuf;
use synhand_core::{Config, Error, Pipeline};

/// Play a grasp program offline (target commands as CSV and one picture per step), or
/// online: publish its inputs in real time to a running `synhand run` node of the config.
#[derive(clap::Args, Debug, Clone)]
pub struct PlayArgs {
    pub program: PathBuf,
    #[arg(long)]
    pub config: PathBuf,
    /// Send the program's inputs to the config's running node instead of stepping here.
    #[arg(long)]
    pub online: bool,
    /// With --online: seconds to wait for the node.
    #[arg(long, default_value = "10", value_parser = crate::args::seconds)]
    pub wait: f64,
    /// Output directory (commands.csv, steps.svg).
    #[arg(short, long, default_value = "out/play")]
    pub output: PathBuf,
    /// `azimuth,elevation` in degrees for the pictures.
    #[arg(long, default_value = "30,25", allow_hyphen_values = true)]
    pub view: String,
    /// Print the playback's report (steps, contacts, each grasp's quality and squeeze) as
    /// JSON.
    #[arg(long)]
    pub json: bool,
}

impl PlayArgs {
    /// `synhand play`.
    pub fn run(self) -> Result<(), Error> {
        self.play(true)
    }

    /// Plays the program; prints its report when `report` (`examples` plays quietly).
    fn play(self, report: bool) -> Result<(), Error> {
        let reg = crate::registry();
        let Self {
            program,
            config,
            online,
            wait,
            output,
            view,
            json,
        } = self;
        let view = synhand_render::View::parse(&view).map_err(|e| Error::io("--view", e))?;
        let cfg = Config::load(&config)?;
        let mut p = Pipeline::from_config(&cfg, &reg)?;
        let (prog, segs) = synhand_program::load_and_compile(&program, &cfg, &p, &reg)?;
        let grasping = synhand_program::Grasping::of(&cfg);
        let pb =
            synhand_program::play_with_grasp(&mut p, &segs, cfg.object.as_ref(), Some(&grasping))?;
        if online {
            let f = &cfg.runtime.feedback;
            let feedback = f.contact || f.tracking_error.is_some() || f.effort.is_some();
            if let (Some(seg), false) = (segs.iter().find(|s| s.until_contact), feedback) {
                return Err(Error::io(
                    &program,
                    format!("step {}: `close-until-contact` online needs the node to stop fingers from the hand's state, and `[runtime.feedback]` turns that off", seg.step),
                ));
            }
            let names: Vec<String> = p
                .target_hand()
                .reference_points()
                .iter()
                .map(|r| r.name.clone())
                .collect();
            return crate::runtime::play_online(
                &cfg,
                &prog.name,
                &segs,
                &pb,
                crate::runtime::OnlineOptions {
                    dt: p.dt(),
                    wait_s: wait,
                    json,
                    reference_points: names,
                },
            );
        }
        let acts: Vec<String> = p
            .target_hand()
            .actuators()
            .iter()
            .map(|a| a.name.clone())
            .collect();
        crate::io::write_commands(&output.join("commands.csv"), &acts, p.dt(), &pb.commands)?;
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
            if let (Some(o), true) = (&cfg.object, std::sync::Arc::ptr_eq(&hand, p.target_hand())) {
                f.show_object(hand.as_ref(), &postures[end], o);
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
        if !report {
            return Ok(());
        }
        if json {
            let steps: Vec<_> = segs
                .iter()
                .zip(&pb.step_ends)
                .zip(&pb.target_errors)
                .map(|((s, end), err)| json!({"step": s.step, "kind": s.kind, "label": s.label, "last_sample": end, "target_error": err}))
                .collect();
            super::print_json(&json!({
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
        Ok(())
    }
}

/// The README's example pictures: the reach-to-grasp program on every example hand (`-o apps/synhand/docs` regenerates the README's own).
#[derive(clap::Args, Debug, Clone)]
pub struct ExamplesArgs {
    #[arg(short, long, default_value = "out/examples")]
    pub output: PathBuf,
    /// Print the pictures written as JSON.
    #[arg(long)]
    pub json: bool,
}

impl ExamplesArgs {
    /// `synhand examples`.
    pub fn run(self) -> Result<(), Error> {
        let Self { output, json } = self;
        let program = crate::shipped("apps/synhand/programs/reach-to-grasp.toml");
        let mut written = Vec::new();
        for (name, view) in [
            ("paradigmatic", "200,40"),
            ("allegro", "30,25"),
            ("shadow", "30,25"),
            ("leap", "30,25"),
            ("dlr-hit2", "30,25"),
            ("gplvm-allegro", "30,25"),
        ] {
            let config = crate::shipped(&match name {
                "allegro" => "apps/synhand/configs/demo.toml".to_string(),
                n => format!("apps/synhand/configs/xu-{n}.toml"),
            });
            let out = std::env::temp_dir()
                .join(format!("synhand-examples-{}-{name}", std::process::id()));
            PlayArgs {
                program: program.clone(),
                config,
                online: false,
                wait: 0.0,
                output: out.clone(),
                view: view.into(),
                json: false,
            }
            .play(false)?;
            std::fs::create_dir_all(&output).map_err(|e| Error::io(&output, e))?;
            let dest = output.join(format!("reach-to-grasp-{name}.svg"));
            let svg = std::fs::read(out.join("steps.svg")).map_err(|e| Error::io(&dest, e))?;
            synhand_core::output::write_atomic(&dest, svg)?;
            let _ = std::fs::remove_dir_all(&out);
            if !json {
                println!("  -> {}", dest.display());
            }
            written.push(dest);
        }
        if json {
            super::print_json(&json!({ "program": program, "written": written }));
        }
        Ok(())
    }
}

/// A source's grasp library: every grasp a program can name under this config, its inputs, and
/// how closely its inputs reproduce the posture it was defined by (decoded, then compared
/// joint by joint on the source hand).
#[derive(clap::Args, Debug, Clone)]
pub struct GraspsArgs {
    pub config: PathBuf,
    #[arg(long)]
    pub json: bool,
}

impl GraspsArgs {
    /// `synhand grasps`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let cfg = Config::load(&self.config)?;
        let mut p = Pipeline::from_config(&cfg, &reg)?;
        let lib = synhand_program::GraspLibrary::for_pipeline(&p, &reg);
        let na = p.source_hand().n_actuators();
        let nz = p.source().synergy_dim();
        let mut rows = Vec::new();
        for (name, u) in &lib.grasps {
            let (mut z, mut q) = (vec![0.0; nz], vec![0.0; na]);
            let decoded = p.source_mut().decode(u, &mut z, &mut q).is_ok();
            let err = match (lib.definitions.get(name), decoded) {
                (Some(def), true) => {
                    let d: Vec<f64> = def.iter().zip(&q).map(|(a, b)| (a - b).abs()).collect();
                    let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt();
                    Some((rms, d.iter().copied().fold(0.0, f64::max)))
                }
                _ => None,
            };
            rows.push((name.clone(), u.clone(), err));
        }
        if self.json {
            super::print_json(&json!({
                "config": self.config,
                "method": p.source().method(),
                "source_hand": p.source_hand().name(),
                "sources": lib.sources,
                "grasps": rows.iter().map(|(n, u, e)| json!({
                    "name": n, "inputs": u,
                    "rms_error_rad": e.map(|e| e.0), "max_error_rad": e.map(|e| e.1),
                })).collect::<Vec<_>>(),
            }));
            return Ok(());
        }
        println!(
            "{} grasps of `{}` on `{}` (from {}):",
            rows.len(),
            p.source().method(),
            p.source_hand().name(),
            if lib.sources.is_empty() {
                "the method itself".to_string()
            } else {
                lib.sources.join(", ")
            }
        );
        println!(
            "  {:<28} {:>12} {:>12}  inputs",
            "grasp", "rms (deg)", "max (deg)"
        );
        for (n, u, e) in &rows {
            let (a, b) = match e {
                Some((r, m)) => (
                    format!("{:.2}", r.to_degrees()),
                    format!("{:.2}", m.to_degrees()),
                ),
                None => ("-".into(), "-".into()),
            };
            println!(
                "  {n:<28} {a:>12} {b:>12}  [{}]",
                u.iter()
                    .map(|v| format!("{v:.3}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        Ok(())
    }
}
