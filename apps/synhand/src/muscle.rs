//! `synhand muscle`: the muscle model's levels from the command line.

use serde_json::json;
use std::path::Path;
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
    let mut w = csv::Writer::from_path(&csv_path).map_err(|e| Error::io(&csv_path, e))?;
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
    w.flush().map_err(|e| Error::io(&csv_path, e))?;
    let svg = output.join("grasps.svg");
    std::fs::write(&svg, synhand_render::contact_sheet(&frames, &view, 6))
        .map_err(|e| Error::io(&svg, e))?;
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
