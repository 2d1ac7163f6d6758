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
