//! The glove calibration: per sensor `i`, a gain and an offset, `q_i = g_i r_i + o_i` (`r_i` the
//! raw reading in the glove's own units, `q_i` the joint angle in radians), fitted from a few
//! reference postures whose joint angles are known.
//!
//! ## The fit
//! Each reference posture `p` gives, per sensor, the mean reading `r̄_ip` over its frames and a
//! target angle `q_ip` (or none: the posture says nothing of that sensor). Per sensor:
//!
//! - where its targets span at least `min_span` (10° by default) over at least two postures,
//!   `g_i, o_i = argmin Σ_p (g r̄_ip + o − q_ip)²` (a straight-line least-squares fit over the
//!   postures, each weighted alike however many frames it has): `fit = "gain-and-offset"`;
//! - where they do not (every reference posture holds the sensor at one angle: the abduction
//!   sensors between a flat hand and a fist), only the offset is fitted,
//!   `o_i = mean_p (q_ip − g_i r̄_ip)`, with the gain of an earlier calibration (`previous`) or
//!   a nominal gain: `fit = "offset"`. A flat hand alone with an earlier calibration is how a
//!   glove is re-zeroed each time it is put on.
//!
//! A sensor that no posture constrains, or whose readings do not change while its targets do
//! (a dead sensor or a column in the wrong place), is refused by name.
//!
//! What the fit cannot know: how well the wearer matched the reference postures. A subject
//! asked for a fist does not flex every joint to the nominal angle; that error goes into the
//! gains. `residual_rad` (the fit's RMS over the postures) shows it only where a sensor has
//! more postures than unknowns.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// How a sensor's calibration was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Fit {
    /// Gain and offset, from postures that move the sensor.
    GainAndOffset,
    /// Offset only; the gain was kept (an earlier calibration's, or the nominal one).
    Offset,
}

/// One sensor's calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SensorCalibration {
    /// The joint the sensor measures (an actuator of the glove's hand).
    pub name: String,
    /// `g_i`, radians per raw unit.
    pub gain: f64,
    /// `o_i`, radians.
    pub offset: f64,
    pub fit: Fit,
    /// RMS of `g r̄_p + o − q_p` over the reference postures, radians (0 where the fit is exact).
    #[serde(default)]
    pub residual_rad: f64,
    /// The reading noise within the postures, as an angle: `|g|` times the pooled standard
    /// deviation of the readings about each posture's mean, radians.
    #[serde(default)]
    pub noise_rad: f64,
}

/// A glove calibration: what `synhand glove calibrate` writes and `[synergy] method = "glove"`
/// reads (TOML).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GloveCalibration {
    /// The reference postures it was fitted from, by name.
    #[serde(default)]
    pub postures: Vec<String>,
    /// One entry per sensor.
    pub sensor: Vec<SensorCalibration>,
}

/// One reference posture: its recorded readings and the joint angles it stands for.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferencePosture {
    pub name: String,
    /// One row per frame, one reading per sensor (in the sensor order given to [`calibrate`]).
    pub readings: Vec<Vec<f64>>,
    /// Per sensor, its angle in this posture (radians), or `None` where the posture says nothing.
    pub angles: Vec<Option<f64>>,
    /// The file the readings were read from, if any.
    pub recording: Option<std::path::PathBuf>,
}

/// Settings of [`calibrate`].
#[derive(Debug, Clone, Copy)]
pub struct CalibrateOptions<'a> {
    /// The smallest span of a sensor's target angles for which its gain is fitted, radians.
    pub min_span: f64,
    /// An earlier calibration whose gains are kept where the gain cannot be fitted.
    pub previous: Option<&'a GloveCalibration>,
    /// The gain used where it cannot be fitted and `previous` has none; `None`: such a sensor is
    /// refused.
    pub nominal_gain: Option<f64>,
}

impl Default for CalibrateOptions<'_> {
    fn default() -> Self {
        Self {
            min_span: 10f64.to_radians(),
            previous: None,
            nominal_gain: None,
        }
    }
}

impl GloveCalibration {
    /// The identity: every reading is already the angle in radians (gain 1, offset 0).
    pub fn identity(names: &[String]) -> Self {
        Self {
            postures: Vec::new(),
            sensor: names
                .iter()
                .map(|n| SensorCalibration {
                    name: n.clone(),
                    gain: 1.0,
                    offset: 0.0,
                    fit: Fit::Offset,
                    residual_rad: 0.0,
                    noise_rad: 0.0,
                })
                .collect(),
        }
    }

    /// The entry of sensor `name`.
    pub fn get(&self, name: &str) -> Option<&SensorCalibration> {
        self.sensor.iter().find(|s| s.name == name)
    }

    /// Parses a calibration file's text (`file` names it in errors).
    pub fn parse(text: &str, file: &Path) -> Result<Self, String> {
        let c: Self = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| format!(":{}", text[..s.start].lines().count().max(1)))
                .unwrap_or_default();
            format!(
                "{}{line}: not a glove calibration: {}",
                file.display(),
                e.message()
            )
        })?;
        for s in &c.sensor {
            if !(s.gain.is_finite() && s.offset.is_finite()) {
                return Err(format!(
                    "{}: sensor `{}`: gain and offset must be finite numbers",
                    file.display(),
                    s.name
                ));
            }
        }
        for (i, s) in c.sensor.iter().enumerate() {
            if c.sensor[..i].iter().any(|t| t.name == s.name) {
                return Err(format!(
                    "{}: sensor `{}` is listed twice",
                    file.display(),
                    s.name
                ));
            }
        }
        Ok(c)
    }

    /// Reads a calibration file.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = synhand_core::output::read_input(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        Self::parse(&text, path)
    }

    /// The calibration as the TOML [`parse`](Self::parse) reads, with a comment on the model.
    pub fn to_toml(&self) -> String {
        let body = toml::to_string(self).unwrap_or_default();
        format!(
            "# synhand glove calibration: q = gain * r + offset per sensor (q in radians, r the\n\
             # glove's raw reading); written by `synhand glove calibrate`.\n{body}"
        )
    }

    /// Gains and offsets in the order of `names` (the hand's actuators): every name must have an
    /// entry and every entry a name; the message lists what is missing or unknown.
    pub fn ordered(&self, names: &[String]) -> Result<(Vec<f64>, Vec<f64>), String> {
        let missing: Vec<&str> = names
            .iter()
            .filter(|n| self.get(n).is_none())
            .map(String::as_str)
            .collect();
        let unknown: Vec<&str> = self
            .sensor
            .iter()
            .filter(|s| !names.contains(&s.name))
            .map(|s| s.name.as_str())
            .collect();
        if !missing.is_empty() || !unknown.is_empty() {
            let mut m = String::new();
            if !missing.is_empty() {
                m += &format!("no entry for {}", missing.join(", "));
            }
            if !unknown.is_empty() {
                if !m.is_empty() {
                    m += "; ";
                }
                m += &format!(
                    "entries for joints the hand does not have: {} (its joints: {})",
                    unknown.join(", "),
                    names.join(", ")
                );
            }
            return Err(m);
        }
        Ok(names
            .iter()
            .map(|n| {
                let s = self.get(n).expect("checked above");
                (s.gain, s.offset)
            })
            .unzip())
    }
}

/// Fits a calibration for the sensors `names` from reference postures (see the module's docs).
pub fn calibrate(
    names: &[String],
    postures: &[ReferencePosture],
    options: &CalibrateOptions<'_>,
) -> Result<GloveCalibration, String> {
    if postures.is_empty() {
        return Err("no reference postures".into());
    }
    for p in postures {
        if p.readings.is_empty() {
            return Err(format!("reference posture `{}` has no frames", p.name));
        }
        if p.angles.len() != names.len() || p.readings.iter().any(|r| r.len() != names.len()) {
            return Err(format!(
                "reference posture `{}`: expected {} sensors",
                p.name,
                names.len()
            ));
        }
    }
    let mut sensors = Vec::with_capacity(names.len());
    for (i, name) in names.iter().enumerate() {
        // (mean reading, target, sum of squared deviations, frames) per constraining posture.
        let pts: Vec<(f64, f64, f64, usize)> = postures
            .iter()
            .filter_map(|p| {
                let q = p.angles[i]?;
                let n = p.readings.len();
                let mean = p.readings.iter().map(|r| r[i]).sum::<f64>() / n as f64;
                let ss = p
                    .readings
                    .iter()
                    .map(|r| (r[i] - mean).powi(2))
                    .sum::<f64>();
                Some((mean, q, ss, n))
            })
            .collect();
        if pts.is_empty() {
            return Err(format!(
                "sensor `{name}`: no reference posture gives its angle (postures: {}); give it one, or a default angle",
                postures.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ")
            ));
        }
        let (qmin, qmax) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        let k = pts.len() as f64;
        let r_mean = pts.iter().map(|p| p.0).sum::<f64>() / k;
        let q_mean = pts.iter().map(|p| p.1).sum::<f64>() / k;
        let (gain, offset, fit) = if pts.len() >= 2 && qmax - qmin >= options.min_span {
            let srr: f64 = pts.iter().map(|p| (p.0 - r_mean).powi(2)).sum();
            let srq: f64 = pts.iter().map(|p| (p.0 - r_mean) * (p.1 - q_mean)).sum();
            let r_span = pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max)
                - pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
            let r_scale = pts.iter().map(|p| p.0.abs()).fold(0.0, f64::max).max(1.0);
            if r_span <= 1e-9 * r_scale {
                return Err(format!(
                    "sensor `{name}`: reads {r_mean} in every reference posture although its angle changes by {:.1}°: a dead sensor, or a column in the wrong place",
                    (qmax - qmin).to_degrees()
                ));
            }
            let g = srq / srr;
            (g, q_mean - g * r_mean, Fit::GainAndOffset)
        } else {
            let g = options
                .previous
                .and_then(|c| c.get(name))
                .map(|s| s.gain)
                .or(options.nominal_gain)
                .ok_or_else(|| {
                    format!(
                        "sensor `{name}`: the reference postures hold it within {:.1}° ({}), so its gain cannot be fitted; add a posture that moves it by at least {:.0}°, or keep an earlier calibration's gains (offset-only re-zeroing)",
                        (qmax - qmin).to_degrees(),
                        postures
                            .iter()
                            .filter_map(|p| p.angles[i].map(|q| format!("{} {:.1}°", p.name, q.to_degrees())))
                            .collect::<Vec<_>>()
                            .join(", "),
                        options.min_span.to_degrees()
                    )
                })?;
            (g, q_mean - g * r_mean, Fit::Offset)
        };
        let residual = (pts
            .iter()
            .map(|p| (gain * p.0 + offset - p.1).powi(2))
            .sum::<f64>()
            / k)
            .sqrt();
        let frames: usize = pts.iter().map(|p| p.3).sum();
        let dof = frames.saturating_sub(pts.len()).max(1);
        let noise = gain.abs() * (pts.iter().map(|p| p.2).sum::<f64>() / dof as f64).sqrt();
        sensors.push(SensorCalibration {
            name: name.clone(),
            gain,
            offset,
            fit,
            residual_rad: residual,
            noise_rad: noise,
        });
    }
    Ok(GloveCalibration {
        postures: postures.iter().map(|p| p.name.clone()).collect(),
        sensor: sensors,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("s{i}")).collect()
    }

    /// A glove with sensor `i` reading `r = (q − o_i) / g_i`, plus a deterministic ripple.
    fn record(g: &[f64], o: &[f64], q: &[f64], frames: usize, ripple: f64) -> Vec<Vec<f64>> {
        (0..frames)
            .map(|f| {
                (0..g.len())
                    .map(|i| (q[i] - o[i]) / g[i] + ripple * ((f * 7 + i * 3) as f64).sin())
                    .collect()
            })
            .collect()
    }

    #[test]
    fn gains_and_offsets_come_back_from_two_postures() {
        let g = [0.01, -0.02, 0.005];
        let o = [0.3, -0.1, 1.0];
        let flat = [0.0, 0.0, 0.0];
        let fist = [1.5, 1.2, 0.9];
        let p = vec![
            ReferencePosture {
                name: "flat".into(),
                readings: record(&g, &o, &flat, 20, 0.0),
                angles: flat.iter().map(|&x| Some(x)).collect(),
                recording: None,
            },
            ReferencePosture {
                name: "fist".into(),
                readings: record(&g, &o, &fist, 20, 0.0),
                angles: fist.iter().map(|&x| Some(x)).collect(),
                recording: None,
            },
        ];
        let c = calibrate(&names(3), &p, &CalibrateOptions::default()).unwrap();
        for i in 0..3 {
            assert!((c.sensor[i].gain - g[i]).abs() < 1e-12 * g[i].abs().max(1.0));
            assert!((c.sensor[i].offset - o[i]).abs() < 1e-12);
            assert_eq!(c.sensor[i].fit, Fit::GainAndOffset);
            assert!(c.sensor[i].residual_rad < 1e-12);
        }
        let back = GloveCalibration::parse(&c.to_toml(), Path::new("c.toml")).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn a_sensor_the_postures_do_not_move_needs_an_earlier_gain() {
        let g = [0.01, 0.02];
        let o = [0.0, 0.2];
        let a = [0.0, 0.0];
        let b = [1.0, 0.0];
        let p = vec![
            ReferencePosture {
                name: "flat".into(),
                readings: record(&g, &o, &a, 5, 0.0),
                angles: a.iter().map(|&x| Some(x)).collect(),
                recording: None,
            },
            ReferencePosture {
                name: "fist".into(),
                readings: record(&g, &o, &b, 5, 0.0),
                angles: b.iter().map(|&x| Some(x)).collect(),
                recording: None,
            },
        ];
        let e = calibrate(&names(2), &p, &CalibrateOptions::default()).unwrap_err();
        assert!(
            e.contains("sensor `s1`") && e.contains("flat 0.0°, fist 0.0°"),
            "{e}"
        );
        let earlier = GloveCalibration {
            postures: vec![],
            sensor: vec![SensorCalibration {
                name: "s1".into(),
                gain: 0.02,
                offset: 0.0,
                fit: Fit::GainAndOffset,
                residual_rad: 0.0,
                noise_rad: 0.0,
            }],
        };
        let opts = CalibrateOptions {
            previous: Some(&earlier),
            ..Default::default()
        };
        let c = calibrate(&names(2), &p, &opts).unwrap();
        assert_eq!(c.sensor[1].fit, Fit::Offset);
        assert_eq!(c.sensor[1].gain, 0.02);
        assert!((c.sensor[1].offset - 0.2).abs() < 1e-12);
    }

    #[test]
    fn dead_and_unconstrained_sensors_are_named() {
        let p = vec![
            ReferencePosture {
                name: "flat".into(),
                readings: vec![vec![5.0, 1.0]; 3],
                angles: vec![Some(0.0), None],
                recording: None,
            },
            ReferencePosture {
                name: "fist".into(),
                readings: vec![vec![5.0, 2.0]; 3],
                angles: vec![Some(1.0), None],
                recording: None,
            },
        ];
        let e = calibrate(&names(2), &p, &CalibrateOptions::default()).unwrap_err();
        assert!(
            e.contains("sensor `s0`") && e.contains("dead sensor"),
            "{e}"
        );
        let mut p2 = p.clone();
        p2[0].readings = vec![vec![4.0, 1.0]; 3];
        let e = calibrate(&names(2), &p2, &CalibrateOptions::default()).unwrap_err();
        assert!(
            e.contains("sensor `s1`") && e.contains("no reference posture"),
            "{e}"
        );
    }

    #[test]
    fn noise_is_reported_as_an_angle() {
        let g = [0.01];
        let o = [0.0];
        let p: Vec<ReferencePosture> = [0.0, 1.0]
            .iter()
            .map(|&q| ReferencePosture {
                name: format!("q{q}"),
                readings: record(&g, &o, &[q], 400, 2.0),
                angles: vec![Some(q)],
                recording: None,
            })
            .collect();
        let c = calibrate(&names(1), &p, &CalibrateOptions::default()).unwrap();
        // A sine ripple of amplitude 2 counts has a standard deviation of about √2 counts.
        assert!(
            (c.sensor[0].noise_rad - 0.01 * 2f64.sqrt()).abs() < 2e-3,
            "{}",
            c.sensor[0].noise_rad
        );
    }

    #[test]
    fn a_calibration_must_cover_the_hand() {
        let c = GloveCalibration::identity(&names(2));
        let e = c
            .ordered(&["s0".into(), "s1".into(), "s2".into()])
            .unwrap_err();
        assert!(e.contains("no entry for s2"), "{e}");
        let e = c.ordered(&["s0".into()]).unwrap_err();
        assert!(e.contains("does not have: s1"), "{e}");
        let e = GloveCalibration::parse(
            "[[sensor]]\nname = \"a\"\ngain = 1.0\noffset = 0.0\nfit = \"gain\"\n",
            Path::new("c.toml"),
        )
        .unwrap_err();
        assert!(e.starts_with("c.toml:5:"), "{e}");
    }
}
