//! `synhand map`, `demo`, `fidelity`, `synergy-map`: running pipelines over inputs and judging
//! mappings.

use serde_json::json;
use std::path::PathBuf;
use synhand_core::{Config, Error, Pipeline};

/// Run a config's pipeline over an inputs CSV and write the target commands.
#[derive(clap::Args, Debug, Clone)]
pub struct MapArgs {
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    pub config: PathBuf,
    #[arg(long)]
    pub input: PathBuf,
    #[arg(short, long)]
    pub output: PathBuf,
}

impl MapArgs {
    /// `synhand map`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let Self {
            json,
            config,
            input,
            output,
        } = self;
        let c = Config::load(&config)?;
        let mut p = Pipeline::from_config(&c, &reg)?;
        let names = p.source().input_names().to_vec();
        let inputs = crate::io::read_inputs(&input, &names, p.dt())?;
        let mut cmd = vec![0.0; p.target_hand().n_actuators()];
        let mut rows = Vec::with_capacity(inputs.rows.len());
        let mut clamped = 0;
        for (i, u) in inputs.rows.iter().enumerate() {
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
        let dt = p.dt();
        match &inputs.t {
            // The input's own times, which rise by dt (checked when read).
            Some(t) => crate::io::write_commands_at(&output, &acts, |i| t[i], &rows)?,
            None => crate::io::write_commands(&output, &acts, dt, &rows)?,
        }
        if json {
            super::print_json(&json!({
                "config": config, "input": input, "output": output, "steps": rows.len(),
                "steps_clamped": clamped, "target_hand": p.target_hand().name(),
                "dt": dt, "input_times": inputs.t.is_some(),
            }));
        } else {
            println!(
                "{} steps -> {} ({} steps clamped to the limits of `{}`; t {})",
                rows.len(),
                output.display(),
                clamped,
                p.target_hand().name(),
                if inputs.t.is_some() {
                    "from the input"
                } else {
                    "from the pipeline's rate"
                }
            );
        }
        Ok(())
    }
}

/// The main job on shipped defaults: fit PCA, map a synergy trajectory onto Allegro.
#[derive(clap::Args, Debug, Clone)]
pub struct DemoArgs {
    /// Output directory.
    #[arg(short, long, default_value = "out/demo")]
    pub output: PathBuf,
    #[arg(long)]
    pub json: bool,
}

impl DemoArgs {
    /// `synhand demo`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let Self { output, json } = self;
        let s = crate::demo::run(&output, &reg)?;
        if json {
            super::print_json(&s);
        } else {
            println!("synhand demo ({})", s.config);
            println!(
                "  {} synergies of `{}` fitted by {} on {} postures: eta = {:.2}%, xi = {:.2} deg",
                s.components,
                s.source_hand,
                s.method,
                s.postures_fitted,
                100.0 * s.eta,
                s.xi_deg
            );
            println!(
                "  trajectory through {} encoded grasps: {}",
                s.grasps_visited.len(),
                s.grasps_visited.join(", ")
            );
            println!("  mapped joint to joint onto `{}`: {} steps ({:.2} s at 1 kHz), {} steps clamped, max limit violation {}", s.target_hand, s.steps, s.duration_s, s.steps_clamped, s.max_limit_violation);
            println!("  mean step time {:.2} us", s.mean_step_us);
            println!("  commands written to {}", s.commands);
        }
        Ok(())
    }
}

/// How well each config's mapping moves the robot's virtual sphere as the human one moves
/// (HANDS.DVI §4.1): the first synergies alone and one mixed trajectory.
#[derive(clap::Args, Debug, Clone)]
pub struct FidelityArgs {
    /// One or more configs (e.g. the virtual-sphere mapping and its baselines).
    #[arg(required = true)]
    pub configs: Vec<PathBuf>,
    /// How many synergies to activate one at a time.
    #[arg(long, default_value_t = 3)]
    pub synergies: usize,
    /// Also draw the velocity angle over time, every config in one chart, to this SVG.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

impl FidelityArgs {
    /// `synhand fidelity`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let Self {
            configs,
            synergies,
            svg,
            json,
        } = self;
        let mut reports = Vec::new();
        let mut drawn = Vec::new();
        for c in &configs {
            let cfg = Config::load(c)?;
            let mut p = Pipeline::from_config(&cfg, &reg)?;
            let opts = synhand_virtual_sphere::fidelity::FidelityOptions {
                synergies,
                ..Default::default()
            };
            let r = synhand_virtual_sphere::fidelity::fidelity(&mut p, opts)?;
            reports.push(json!({ "config": c, "report": r }));
            let name = c
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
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
            drawn.push((name, r));
        }
        if let Some(path) = &svg {
            let chart = crate::figures::fidelity_angles(&drawn).map_err(|e| Error::io(path, e))?;
            synhand_core::output::write_atomic(path, chart)?;
            if !json {
                println!("  -> {}", path.display());
            }
        }
        if json {
            super::print_json(&reports);
        }
        Ok(())
    }
}

/// S_r = J_r# A_r K_c A_h# J_h S_h (HANDS.DVI Eq. 13), k_sc and both spheres at given postures.
#[derive(clap::Args, Debug, Clone)]
pub struct SynergyMapArgs {
    pub config: PathBuf,
    /// Source-hand actuator values (rad, comma-separated); default: the source's decode of z = 0.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_parser = crate::args::finite)]
    pub qh: Option<Vec<f64>>,
    /// Target-hand actuator values (rad, comma-separated); default: [pipeline] initial_target.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_parser = crate::args::finite)]
    pub qr: Option<Vec<f64>>,
    #[arg(long)]
    pub json: bool,
}

impl SynergyMapArgs {
    /// `synhand synergy-map`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let Self {
            config,
            qh,
            qr,
            json,
        } = self;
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
            super::print_json(&json!({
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
        Ok(())
    }
}
