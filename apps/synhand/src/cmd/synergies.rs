//! `synhand fit`, `eval`, `compare`, `synergy-figures`: fitting synergy sources and measuring
//! how well they reconstruct posture tables.

use serde_json::json;
use std::path::{Path, PathBuf};
use synhand_core::{reconstruct, Config, Error, PostureSet, Section, SectionKind, SynergySource};

/// Fit the config's synergy source and save its model.
#[derive(clap::Args, Debug, Clone)]
pub struct FitArgs {
    pub config: PathBuf,
    /// Where to write the model (JSON).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Print machine-readable results.
    #[arg(long)]
    pub json: bool,
}

impl FitArgs {
    /// `synhand fit`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let Self {
            config,
            output,
            json,
        } = self;
        let c = Config::load(&config)?;
        let hand = reg.build_hand(&c.source)?;
        let src = reg.build_synergy(&c.synergy, &hand)?;
        let model = src.model_json().ok_or_else(|| {
            Error::io(
                &config,
                format!("method `{}` has no fitted model to save", src.method()),
            )
        })?;
        if let Some(o) = &output {
            synhand_core::output::refuse_inputs(o, &[&config])?;
            synhand_core::output::write_model(o, &model)?;
        }
        let report = src.fit_report().unwrap_or(json!({}));
        for w in report["warnings"].as_array().into_iter().flatten() {
            eprintln!("warning: {}", w.as_str().unwrap_or_default());
        }
        if json {
            super::print_json(&json!({ "config": config, "model": output, "fit": report }));
        } else {
            println!("fitted `{}` on hand `{}`", src.method(), hand.name());
            super::print_report(&report, "  ");
            if let Some(o) = output {
                println!("model written to {}", o.display());
            }
        }
        Ok(())
    }
}

/// Reconstruct a posture table through a fitted source: per-posture errors and xi (Eq. 18).
#[derive(clap::Args, Debug, Clone)]
pub struct EvalArgs {
    /// A config, or a model saved by `synhand fit`.
    pub source: PathBuf,
    #[command(flatten)]
    pub table: super::TableArgs,
    /// Encode within the joint limits (Xu et al., Eq. 19).
    #[arg(long)]
    pub within_limits: bool,
    #[arg(long)]
    pub json: bool,
}

impl EvalArgs {
    /// `synhand eval`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let Self {
            source,
            table,
            within_limits,
            json,
        } = self;
        let (hand, mut src): (_, Box<dyn SynergySource>) =
            if source.extension().and_then(|e| e.to_str()) == Some("json") {
                load_model_file(&source, &reg)?
            } else {
                let c = Config::load(&source)?;
                let hand = reg.build_hand(&c.source)?;
                let src = reg.build_synergy(&c.synergy, &hand)?;
                (hand, src)
            };
        let set = table.read(&reg, hand.as_ref())?;
        let limits: Vec<[f64; 2]> = hand.actuators().iter().map(|a| a.limits).collect();
        let r = reconstruct(src.as_mut(), &set, within_limits.then_some(&limits[..]))?;
        let report = src.fit_report().unwrap_or(json!({}));
        if json {
            super::print_json(&json!({
                "method": src.method(),
                "hand": hand.name(),
                "data": table.data,
                "postures": set.len(),
                "within_limits": within_limits,
                "fit": report,
                "xi_rad": r.xi_rad,
                "xi_deg": r.xi_deg,
                "cup_error_deg": set.metadata("label").and_then(|l| l.iter().position(|x| x == "cup")).map(|i| r.errors_rad[i].1.to_degrees()),
                "errors": r.errors_rad.iter().map(|(l, e)| json!({"posture": l, "error_rad": e, "error_deg": e.to_degrees()})).collect::<Vec<_>>(),
            }));
        } else {
            println!(
                "{} on `{}`: {} postures{}",
                src.method(),
                hand.name(),
                set.len(),
                if within_limits {
                    ", encoded within the joint limits (Eq. 19)"
                } else {
                    ""
                }
            );
            if let Some(e) = report.get("eta") {
                println!("eta = {e}");
            }
            for (l, e) in &r.errors_rad {
                println!("  {l:<12} |error| = {:>8.3} deg", e.to_degrees());
            }
            println!("xi = {:.3} deg ({:.5} rad)", r.xi_deg, r.xi_rad);
        }
        Ok(())
    }
}

/// Reconstruct one posture table through several configs' synergy sources, side by side
/// (e.g. PCA and GPLVM): per-posture errors and xi, degrees.
#[derive(clap::Args, Debug, Clone)]
pub struct CompareArgs {
    #[arg(required = true)]
    pub configs: Vec<PathBuf>,
    #[command(flatten)]
    pub table: super::TableArgs,
    #[arg(long)]
    pub json: bool,
}

impl CompareArgs {
    /// `synhand compare`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let Self {
            configs,
            table,
            json,
        } = self;
        let mut columns = Vec::new();
        let mut labels = Vec::new();
        for c in &configs {
            let cfg = Config::load(c)?;
            let hand = reg.build_hand(&cfg.source)?;
            let mut src = reg.build_synergy(&cfg.synergy, &hand)?;
            let set = table.read(&reg, hand.as_ref())?;
            let r = reconstruct(src.as_mut(), &set, None)?;
            labels = set
                .labels
                .iter()
                .zip(
                    set.metadata("label")
                        .map(|l| l.to_vec())
                        .unwrap_or_else(|| vec![String::new(); set.len()]),
                )
                .map(|(a, b)| format!("{a} {b}"))
                .collect();
            columns.push((c.display().to_string(), src.method().to_string(), r));
        }
        if json {
            super::print_json(
                &columns
                    .iter()
                    .map(|(c, m, r)| json!({"config": c, "method": m, "xi_deg": r.xi_deg, "errors_deg": r.errors_rad.iter().map(|e| e.1.to_degrees()).collect::<Vec<_>>()}))
                    .collect::<Vec<_>>(),
            );
        } else {
            print!("{:<22}", "posture (error, deg)");
            for (_, m, _) in &columns {
                print!(" {m:>10}");
            }
            println!();
            for (i, l) in labels.iter().enumerate() {
                print!("{l:<22}");
                for (_, _, r) in &columns {
                    print!(" {:>10.2}", r.errors_rad[i].1.to_degrees());
                }
                println!();
            }
            print!("{:<22}", "xi (Eq. 18)");
            for (_, _, r) in &columns {
                print!(" {:>10.2}", r.xi_deg);
            }
            println!();
            for (c, m, _) in &columns {
                println!("  {m}: {c}");
            }
        }
        Ok(())
    }
}

/// The PCA and GPLVM pictures (Xu et al. Fig. 3-4) on the shipped table's three sets, as SVG.
#[derive(clap::Args, Debug, Clone)]
pub struct SynergyFiguresArgs {
    #[arg(short, long, default_value = "out/synergy-figures")]
    pub output: PathBuf,
    /// Print the files written as JSON.
    #[arg(long)]
    pub json: bool,
}

impl SynergyFiguresArgs {
    /// `synhand synergy-figures`.
    pub fn run(self) -> Result<(), Error> {
        let reg = crate::registry();
        let Self { output, json } = self;
        std::fs::create_dir_all(&output).map_err(|e| Error::io(&output, e))?;
        let mut svs = Vec::new();
        let mut zones = Vec::new();
        let mut written = Vec::new();
        for (tag, sets) in [
            ("sets1", vec![1]),
            ("sets12", vec![1, 2]),
            ("sets123", vec![1, 2, 3]),
        ] {
            let mut parts = Vec::new();
            for m in ["pca", "gplvm"] {
                let path =
                    crate::shipped(&format!("apps/synhand/configs/synergies/xu-{m}-{tag}.toml"));
                let cfg = Config::load(&path)?;
                let hand = reg.build_hand(&cfg.source)?;
                let src = reg.build_synergy(&cfg.synergy, &hand)?;
                let ds = reg
                    .dataset("xu2015")
                    .ok_or_else(|| Error::io("xu2015", "not registered"))?;
                let set = PostureSet::parse(ds.csv, Path::new(ds.origin), ds.unit, hand.as_ref())?
                    .select_sets(&sets)?;
                parts.push((m, hand, src, set));
            }
            let label = format!(
                "sets {}",
                sets.iter()
                    .map(|s| s.to_string())
                    .collect::<Vec<_>>()
                    .join("+")
            );
            for (m, hand, mut src, set) in parts {
                let file = output.join(format!("{m}-{tag}.svg"));
                let svg = if m == "gplvm" {
                    let cfgp = Config::load(crate::shipped(&format!(
                        "apps/synhand/configs/synergies/xu-gplvm-{tag}.toml"
                    )))?;
                    let h = reg.build_hand(&cfgp.source)?;
                    let model: synhand_gplvm::GplvmModel =
                        serde_json::from_value(src.model_json().unwrap_or_default())
                            .map_err(|e| Error::io(&file, e))?;
                    let g = synhand_gplvm::GplvmSource::new(model, h.as_ref())?;
                    crate::figures::latent_space(
                        &g,
                        &crate::figures::posture_names(&set),
                        &format!("GPLVM latent space, {label} ({} postures)", set.len()),
                    )
                } else {
                    if let Some(r) = src.fit_report() {
                        let sv: Vec<f64> = r["singular_values_deg"]
                            .as_array()
                            .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
                            .unwrap_or_default();
                        svs.push((label.clone(), sv));
                    }
                    let zone = crate::figures::Zone::sample(
                        &format!("fit on {label}"),
                        src.as_mut(),
                        hand.as_ref(),
                        &set,
                    );
                    let svg = crate::figures::actuation_zone(
                        &zone,
                        &format!("PCA actuation zone, {label} (midpoint centring)"),
                    );
                    zones.push(zone);
                    svg
                }
                .map_err(|e| Error::io(&file, e))?;
                synhand_core::output::write_atomic(&file, svg)?;
                if !json {
                    println!("  -> {}", file.display());
                }
                written.push(file);
            }
        }
        for (name, svg) in [
            (
                "pca-actuation-zones.svg",
                crate::figures::actuation_zones(&zones),
            ),
            (
                "pca-singular-values.svg",
                crate::figures::singular_values(&svs),
            ),
        ] {
            let file = output.join(name);
            synhand_core::output::write_atomic(&file, svg.map_err(|e| Error::io(&file, e))?)?;
            if !json {
                println!("  -> {}", file.display());
            }
            written.push(file);
        }
        if json {
            super::print_json(&json!({ "written": written }));
        }
        Ok(())
    }
}

/// A model `synhand fit` saved (any method it saves: pca, gplvm), with the hand it names, built
/// from `registry`.
pub fn load_model_file(
    source: &std::path::Path,
    reg: &synhand_core::Registry,
) -> Result<
    (
        std::sync::Arc<dyn synhand_core::HandKinematics>,
        Box<dyn SynergySource>,
    ),
    Error,
> {
    let text = synhand_core::output::read_input(source).map_err(|e| Error::io(source, e))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| Error::io(source, e))?;
    let hand_name = v["hand"]
        .as_str()
        .ok_or_else(|| Error::io(source, "the model names no `hand`"))?;
    let hand = reg.build_hand(&Section::named(SectionKind::Source, hand_name))?;
    // Any model `fit` saves: dispatch on its `method`.
    let src: Box<dyn SynergySource> = match v["method"].as_str() {
        Some("pca") => Box::new(synhand_pca::PcaSource::load(source, hand.as_ref())?),
        Some("gplvm") => Box::new(synhand_gplvm::GplvmSource::load(source, hand.as_ref())?),
        other => {
            return Err(Error::io(
                source,
                format!(
                    "a model of method {}; only the models `synhand fit` saves (pca, gplvm) \
                     load alone; for another method give its config",
                    other
                        .map(|m| format!("`{m}`"))
                        .unwrap_or("(none named)".into())
                ),
            ))
        }
    };
    Ok((hand, src))
}
