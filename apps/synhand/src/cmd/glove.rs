//! `synhand glove calibrate`: a data glove's per-sensor gain and offset from reference postures
//! (see [`synhand_glove::calibration`]), written as the file `[synergy] calibration` names.

use serde_json::json;
use std::path::{Path, PathBuf};
use synhand_core::{Config, Error};
use synhand_glove::{calibrate, references, CalibrateOptions, Fit, GloveCalibration};

/// Data gloves.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum GloveCommand {
    /// Fit a calibration from reference postures recorded with the glove on.
    Calibrate(CalibrateArgs),
}

impl GloveCommand {
    pub fn run(self) -> Result<(), Error> {
        match self {
            GloveCommand::Calibrate(a) => a.run(),
        }
    }
}

/// `synhand glove calibrate CONFIG --references REFS.toml -o CALIBRATION.toml`.
#[derive(clap::Args, Debug, Clone)]
pub struct CalibrateArgs {
    /// A config whose `[source]` hand is the glove's (its actuators are the sensors).
    pub config: PathBuf,
    /// The reference postures: a TOML list of postures, each with its joint angles and a CSV
    /// recording of the glove in it (format: `synhand_glove::references`).
    #[arg(long)]
    pub references: PathBuf,
    /// An earlier calibration: its gains are kept for sensors the references do not move
    /// (re-zeroing with a flat hand alone).
    #[arg(long)]
    pub previous: Option<PathBuf>,
    /// The gain (rad per raw unit) of sensors whose gain can be neither fitted nor kept.
    #[arg(long, allow_hyphen_values = true)]
    pub nominal_gain: Option<f64>,
    /// The smallest span of a sensor's reference angles, in degrees, for which its gain is fitted.
    #[arg(long, default_value = "10")]
    pub min_span_deg: f64,
    /// Where to write the calibration (TOML).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

fn io_err(path: &Path) -> impl Fn(String) -> Error + '_ {
    move |m| Error::io(path, m)
}

impl CalibrateArgs {
    pub fn run(self) -> Result<(), Error> {
        if !(self.min_span_deg.is_finite() && self.min_span_deg > 0.0) {
            return Err(Error::io(
                "--min-span-deg",
                format!(
                    "{}: expected a positive number of degrees",
                    self.min_span_deg
                ),
            ));
        }
        if let Some(g) = self.nominal_gain.filter(|g| !g.is_finite() || *g == 0.0) {
            return Err(Error::io(
                "--nominal-gain",
                format!("{g}: expected a finite, non-zero gain"),
            ));
        }
        let reg = crate::registry();
        let c = Config::load(&self.config)?;
        let hand = reg.build_hand(&c.source)?;
        let sensors: Vec<String> = hand.actuators().iter().map(|a| a.name.clone()).collect();
        let postures = references::read_references(&self.references, &sensors)
            .map_err(io_err(&self.references))?;
        let previous = match &self.previous {
            Some(p) => Some(GloveCalibration::load(p).map_err(io_err(p))?),
            None => None,
        };
        let mut inputs: Vec<&Path> = vec![&self.config, &self.references];
        inputs.extend(self.previous.as_deref());
        inputs.extend(postures.iter().filter_map(|p| p.recording.as_deref()));
        synhand_core::output::refuse_inputs(&self.output, &inputs)?;
        let opts = CalibrateOptions {
            min_span: self.min_span_deg.to_radians(),
            previous: previous.as_ref(),
            nominal_gain: self.nominal_gain,
        };
        let cal = calibrate(&sensors, &postures, &opts).map_err(io_err(&self.references))?;
        synhand_core::output::write_atomic(&self.output, cal.to_toml())?;
        let fitted = cal
            .sensor
            .iter()
            .filter(|s| s.fit == Fit::GainAndOffset)
            .count();
        if self.json {
            super::print_json(&json!({
                "config": self.config, "references": self.references, "output": self.output,
                "hand": hand.name(), "postures": cal.postures,
                "gain_and_offset": fitted, "offset_only": cal.sensor.len() - fitted,
                "sensors": cal.sensor,
            }));
        } else {
            println!(
                "glove calibration of hand `{}` from {} postures ({}): {} sensors with gain and offset, {} offset only",
                hand.name(),
                cal.postures.len(),
                cal.postures.join(", "),
                fitted,
                cal.sensor.len() - fitted
            );
            for s in &cal.sensor {
                println!(
                    "  {:<24} gain {:>12.6e}  offset {:>9.4} rad  {:<15} residual {:.2}°  noise {:.2}°",
                    s.name,
                    s.gain,
                    s.offset,
                    match s.fit {
                        Fit::GainAndOffset => "gain-and-offset",
                        Fit::Offset => "offset",
                    },
                    s.residual_rad.to_degrees(),
                    s.noise_rad.to_degrees()
                );
            }
            println!("written to {}", self.output.display());
        }
        Ok(())
    }
}
