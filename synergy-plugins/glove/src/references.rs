//! Reference postures for a calibration, from files: a TOML list of postures, each with its
//! joint angles and a CSV recording of the glove held in it.
//!
//! ```toml
//! units = "deg"                  # the unit of the angles below ("deg" or "rad"); required
//!
//! [[posture]]
//! name = "flat"                  # hand flat on a table, fingers together, thumb alongside
//! recording = "flat.csv"         # relative to this file
//! default = 0.0                  # the angle of every sensor `angles` does not list
//!
//! [[posture]]
//! name = "fist"
//! recording = "fist.csv"
//! angles = { index_mcp = 90, index_pip = 100 }   # sensors not listed (and no default): unknown
//! ```
//!
//! A recording has a header row naming its columns: one per sensor (the hand's joint names,
//! any order), and optionally `t`, `time` or `frame`, which are ignored. Every row is one frame;
//! lines starting with `#` are comments. Its readings are in the glove's raw units.

use crate::calibration::ReferencePosture;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use synhand_core::AngleUnit;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    units: AngleUnit,
    posture: Vec<PostureSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PostureSpec {
    name: String,
    recording: String,
    #[serde(default)]
    default: Option<f64>,
    #[serde(default)]
    angles: BTreeMap<String, f64>,
}

/// Columns of a recording that are not sensors.
const META: [&str; 3] = ["t", "time", "frame"];

fn unknown_sensor(name: &str, sensors: &[String]) -> String {
    match synhand_core::registry::nearest(name, sensors) {
        Some(n) => format!("`{name}` is not a sensor of the hand; did you mean `{n}`?"),
        None => format!(
            "`{name}` is not a sensor of the hand (its sensors: {})",
            sensors.join(", ")
        ),
    }
}

/// Reads the reference postures that `path` lists, for the sensors `sensors` (the glove hand's
/// actuators, in order). Errors name the file and, where there is one, the line.
pub fn read_references(path: &Path, sensors: &[String]) -> Result<Vec<ReferencePosture>, String> {
    let text = synhand_core::output::read_input(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let line_of = |offset: usize| text[..offset].lines().count().max(1);
    let file: File = toml::from_str(&text).map_err(|e| {
        let line = e
            .span()
            .map(|s| format!(":{}", line_of(s.start)))
            .unwrap_or_default();
        format!(
            "{}{line}: not a reference posture list: {}",
            path.display(),
            e.message()
        )
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let to_rad = file.units.to_rad();
    let mut out = Vec::with_capacity(file.posture.len());
    for p in &file.posture {
        let here = |m: String| format!("{}: posture `{}`: {m}", path.display(), p.name);
        let mut angles = vec![p.default.map(|d| d * to_rad); sensors.len()];
        for (name, &v) in &p.angles {
            let i = sensors
                .iter()
                .position(|s| s == name)
                .ok_or_else(|| here(unknown_sensor(name, sensors)))?;
            if !v.is_finite() {
                return Err(here(format!("`{name}` = {v} is not a finite angle")));
            }
            angles[i] = Some(v * to_rad);
        }
        let rec = dir.join(&p.recording);
        let readings = read_recording(&rec, sensors).map_err(here)?;
        out.push(ReferencePosture {
            name: p.name.clone(),
            readings,
            angles,
            recording: Some(rec),
        });
    }
    Ok(out)
}

/// Reads a recording's frames, each in the order of `sensors`.
pub fn read_recording(path: &Path, sensors: &[String]) -> Result<Vec<Vec<f64>>, String> {
    let text = synhand_core::output::read_input(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut rows = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with('#') && !l.trim().is_empty());
    let Some((hl, header)) = rows.next() else {
        return Err(format!("{}: empty file", path.display()));
    };
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut index = vec![None; sensors.len()];
    for (c, name) in cols.iter().enumerate() {
        if META.contains(name) {
            continue;
        }
        match sensors.iter().position(|s| s == name) {
            Some(i) if index[i].is_none() => index[i] = Some(c),
            Some(_) => {
                return Err(format!(
                    "{}:{}: column `{name}` appears twice",
                    path.display(),
                    hl + 1
                ))
            }
            None => {
                return Err(format!(
                    "{}:{}: column {}",
                    path.display(),
                    hl + 1,
                    unknown_sensor(name, sensors)
                ))
            }
        }
    }
    let missing: Vec<&str> = sensors
        .iter()
        .zip(&index)
        .filter(|(_, c)| c.is_none())
        .map(|(s, _)| s.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "{}:{}: no column for {}",
            path.display(),
            hl + 1,
            missing.join(", ")
        ));
    }
    let mut frames = Vec::new();
    for (i, l) in rows {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if f.len() != cols.len() {
            return Err(format!(
                "{}:{}: expected {} fields, found {}",
                path.display(),
                i + 1,
                cols.len(),
                f.len()
            ));
        }
        let mut frame = Vec::with_capacity(sensors.len());
        for c in index.iter().flatten() {
            let s = f[*c];
            let v: f64 = s
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| {
                    format!(
                        "{}:{}: column `{}`: `{s}` is not a finite number",
                        path.display(),
                        i + 1,
                        cols[*c]
                    )
                })?;
            frame.push(v);
        }
        frames.push(frame);
    }
    if frames.is_empty() {
        return Err(format!("{}: no frames", path.display()));
    }
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sensors() -> Vec<String> {
        vec!["a".into(), "b".into()]
    }

    fn dir(tag: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("synhand-glove-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn postures_read_with_defaults_units_and_any_column_order() {
        let d = dir("refs");
        std::fs::write(d.join("flat.csv"), "t,b,a\n0,10,1\n0.1,12,3\n").unwrap();
        std::fs::write(
            d.join("refs.toml"),
            "units = \"deg\"\n[[posture]]\nname = \"flat\"\nrecording = \"flat.csv\"\ndefault = 0.0\nangles = { b = 90 }\n",
        )
        .unwrap();
        let p = read_references(&d.join("refs.toml"), &sensors()).unwrap();
        assert_eq!(p[0].readings, vec![vec![1.0, 10.0], vec![3.0, 12.0]]);
        assert_eq!(p[0].angles[0], Some(0.0));
        assert!((p[0].angles[1].unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }

    #[test]
    fn bad_files_are_named_with_their_lines() {
        let d = dir("bad");
        std::fs::write(d.join("r.csv"), "a,c\n1,2\n").unwrap();
        let e = read_recording(&d.join("r.csv"), &sensors()).unwrap_err();
        assert!(e.contains("r.csv:1: column `c` is not a sensor"), "{e}");
        std::fs::write(d.join("r.csv"), "a,b\n1,2\n# note\n1,x\n").unwrap();
        let e = read_recording(&d.join("r.csv"), &sensors()).unwrap_err();
        assert!(e.contains("r.csv:4: column `b`: `x`"), "{e}");
        std::fs::write(d.join("r.csv"), "a\n1\n").unwrap();
        let e = read_recording(&d.join("r.csv"), &sensors()).unwrap_err();
        assert!(e.contains("no column for b"), "{e}");
        std::fs::write(
            d.join("refs.toml"),
            "units = \"deg\"\n[[posture]]\nname = \"fist\"\nrecording = \"r.csv\"\nangles = { bb = 1 }\n",
        )
        .unwrap();
        let e = read_references(&d.join("refs.toml"), &sensors()).unwrap_err();
        assert!(e.contains("posture `fist`: `bb` is not a sensor"), "{e}");
        std::fs::write(d.join("refs.toml"), "units = \"grad\"\n").unwrap();
        let e = read_references(&d.join("refs.toml"), &sensors()).unwrap_err();
        assert!(e.contains("refs.toml:1:"), "{e}");
    }
}
