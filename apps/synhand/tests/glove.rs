//! The glove path as a user takes it: a synthetic CyberGlove (each sensor reads
//! `r = (q − o) / g` in whole counts, with noise) held in the shipped reference postures,
//! `synhand glove calibrate` on its recordings, then `synhand map` of raw readings through the
//! calibrated config gives the commands the true angles give.

use std::path::{Path, PathBuf};
use std::process::Command;
use synhand_core::rng::Rng;
use synhand_emg_lti::CYBERGLOVE_JOINTS;

const CONFIG: &str = "configs/glove-shadow.toml";

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("synhand-glove-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn synhand(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_synhand"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

/// A glove: per sensor a gain (rad per count, either sign) and an offset.
struct Glove {
    gain: Vec<f64>,
    offset: Vec<f64>,
}

impl Glove {
    fn new(seed: u64) -> Self {
        let mut rng = Rng::new(seed);
        let n = CYBERGLOVE_JOINTS.len();
        let gain = (0..n)
            .map(|_| {
                let g = 0.006 + 0.004 * rng.uniform();
                if rng.uniform() < 0.5 {
                    -g
                } else {
                    g
                }
            })
            .collect();
        let offset = (0..n).map(|_| -1.0 + 2.0 * rng.uniform()).collect();
        Self { gain, offset }
    }

    /// `frames` readings of posture `q`, in whole counts after `noise` counts (σ) of noise.
    fn record(&self, q: &[f64], frames: usize, noise: f64, rng: &mut Rng) -> Vec<Vec<f64>> {
        (0..frames)
            .map(|_| {
                (0..q.len())
                    .map(|i| {
                        let r = (q[i] - self.offset[i]) / self.gain[i] + noise * rng.normal();
                        if noise > 0.0 {
                            r.round()
                        } else {
                            r
                        }
                    })
                    .collect()
            })
            .collect()
    }
}

fn write_csv(path: &Path, rows: &[Vec<f64>], with_t: bool) {
    let mut s = String::new();
    if with_t {
        s += "t,";
    }
    s += &CYBERGLOVE_JOINTS.join(",");
    s.push('\n');
    for (k, r) in rows.iter().enumerate() {
        if with_t {
            s += &format!("{},", k as f64 / 90.0);
        }
        s += &r
            .iter()
            .map(|v| format!("{v:?}"))
            .collect::<Vec<_>>()
            .join(",");
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

/// The shipped reference postures (angles in radians, `None` where a posture says nothing).
fn shipped_postures() -> Vec<(String, String, Vec<Option<f64>>)> {
    let text = include_str!("../../../synergy-plugins/glove/references/cyberglove.toml");
    let v: toml::Value = toml::from_str(text).unwrap();
    v["posture"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let default = p.get("default").and_then(|d| d.as_float());
            let angles = CYBERGLOVE_JOINTS
                .iter()
                .map(|j| {
                    p.get("angles")
                        .and_then(|a| a.get(*j))
                        .and_then(|x| x.as_float().or(x.as_integer().map(|i| i as f64)))
                        .or(default)
                        .map(f64::to_radians)
                })
                .collect();
            (
                p["name"].as_str().unwrap().to_string(),
                p["recording"].as_str().unwrap().to_string(),
                angles,
            )
        })
        .collect()
}

/// Records the wearer in every shipped posture (exactly, where it names an angle; 0.3 rad where
/// it does not) into `dir`, beside a copy of the references file.
fn record_session(dir: &Path, glove: &Glove, noise: f64, seed: u64) -> PathBuf {
    let mut rng = Rng::new(seed);
    for (_, file, angles) in shipped_postures() {
        let q: Vec<f64> = angles.iter().map(|a| a.unwrap_or(0.3)).collect();
        write_csv(
            &dir.join(file),
            &glove.record(&q, 60, noise, &mut rng),
            true,
        );
    }
    let refs = dir.join("references.toml");
    std::fs::write(
        &refs,
        include_str!("../../../synergy-plugins/glove/references/cyberglove.toml"),
    )
    .unwrap();
    refs
}

/// Held-out postures: flexions 0–1.4 rad, abductions and the rest ±0.3 rad.
fn held_out(n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            CYBERGLOVE_JOINTS
                .iter()
                .map(|j| {
                    if j.ends_with("mcp") || j.ends_with("pip") || j.ends_with("dip") {
                        1.4 * rng.uniform()
                    } else {
                        -0.3 + 0.6 * rng.uniform()
                    }
                })
                .collect()
        })
        .collect()
}

fn commands(path: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').skip(2).map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// Calibrates, writes the calibrated config beside the calibration, and returns it.
fn calibrate(dir: &Path, refs: &Path, extra: &[&str]) -> (PathBuf, serde_json::Value) {
    let cal = dir.join("calibration.toml");
    let mut args = vec![
        "glove",
        "calibrate",
        CONFIG,
        "--references",
        refs.to_str().unwrap(),
        "-o",
        cal.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let o = synhand(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let config = dir.join("glove-shadow.toml");
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(CONFIG))
        .unwrap()
        .replace(
            "# calibration = \"my-session/calibration.toml\"",
            "calibration = \"calibration.toml\"",
        );
    assert!(text.contains("calibration = \"calibration.toml\""));
    std::fs::write(&config, text).unwrap();
    (config, report)
}

/// `synhand map` of raw readings through `config` and of the true angles through the shipped
/// (uncalibrated: readings are radians) config; the largest difference of the commands, and the
/// RMS difference of the source postures' angles (through an identity target, the joint angles).
fn compare(dir: &Path, config: &Path, glove: &Glove, truth: &[Vec<f64>]) -> f64 {
    let mut rng = Rng::new(9);
    let raw: Vec<Vec<f64>> = truth
        .iter()
        .map(|q| glove.record(q, 1, 0.0, &mut rng).remove(0))
        .collect();
    write_csv(&dir.join("raw.csv"), &raw, false);
    write_csv(&dir.join("true.csv"), truth, false);
    let (a, b) = (dir.join("a.csv"), dir.join("b.csv"));
    for (cfg, input, out) in [
        (config.to_str().unwrap(), dir.join("raw.csv"), &a),
        (CONFIG, dir.join("true.csv"), &b),
    ] {
        let o = synhand(&[
            "map",
            cfg,
            "--input",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (a, b) = (commands(&a), commands(&b));
    assert_eq!(a.len(), truth.len());
    a.iter()
        .zip(&b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn a_calibrated_glove_commands_what_its_true_angles_command() {
    let dir = tmp("exact");
    let glove = Glove::new(3);
    let refs = record_session(&dir, &glove, 0.0, 1);
    let (config, report) = calibrate(&dir, &refs, &[]);
    assert_eq!(report["gain_and_offset"], 22, "{report}");
    for (i, s) in report["sensors"].as_array().unwrap().iter().enumerate() {
        assert_eq!(s["name"], CYBERGLOVE_JOINTS[i]);
        let g = s["gain"].as_f64().unwrap();
        assert!(
            (g - glove.gain[i]).abs() < 1e-9 * glove.gain[i].abs(),
            "{s}"
        );
        assert!(
            (s["offset"].as_f64().unwrap() - glove.offset[i]).abs() < 1e-9,
            "{s}"
        );
    }
    let worst = compare(&dir, &config, &glove, &held_out(40, 5));
    assert!(worst < 1e-9, "commands differ by {worst} rad");
}

#[test]
fn a_noisy_glove_in_whole_counts_lands_within_a_degree() {
    let dir = tmp("noisy");
    let glove = Glove::new(4);
    // σ = 1 count of noise, rounded to whole counts (8-bit sensors at ~0.5° per count).
    let refs = record_session(&dir, &glove, 1.0, 2);
    let (config, report) = calibrate(&dir, &refs, &[]);
    let noise: Vec<f64> = report["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["noise_rad"].as_f64().unwrap())
        .collect();
    for (i, n) in noise.iter().enumerate() {
        // σ of one count plus rounding (1/12 count²), as an angle.
        let expected = glove.gain[i].abs() * (1.0f64 + 1.0 / 12.0).sqrt();
        assert!(
            (n / expected - 1.0).abs() < 0.2,
            "sensor {i}: {n} vs {expected}"
        );
    }
    let worst = compare(&dir, &config, &glove, &held_out(40, 6));
    eprintln!("noisy glove: commands within {:.3}°", worst.to_degrees());
    assert!(
        worst < 1f64.to_radians(),
        "commands differ by {}°",
        worst.to_degrees()
    );
}

#[test]
fn a_flat_hand_re_zeroes_a_glove_with_its_earlier_gains() {
    let dir = tmp("rezero");
    let glove = Glove::new(5);
    let refs = record_session(&dir, &glove, 0.0, 1);
    let (_, _) = calibrate(&dir, &refs, &[]);
    let earlier = dir.join("earlier.toml");
    std::fs::rename(dir.join("calibration.toml"), &earlier).unwrap();
    // Put on again: every sensor sits differently (offsets move), gains stay.
    let mut moved = Glove::new(5);
    for (k, o) in moved.offset.iter_mut().enumerate() {
        *o += 0.05 * (k as f64).sin();
    }
    let mut rng = Rng::new(7);
    write_csv(
        &dir.join("flat.csv"),
        &moved.record(&[0.0; 22], 30, 0.0, &mut rng),
        false,
    );
    std::fs::write(
        dir.join("flat-only.toml"),
        "units = \"deg\"\n[[posture]]\nname = \"flat\"\nrecording = \"flat.csv\"\ndefault = 0.0\n",
    )
    .unwrap();
    let (config, report) = calibrate(
        &dir,
        &dir.join("flat-only.toml"),
        &["--previous", earlier.to_str().unwrap()],
    );
    assert_eq!(report["offset_only"], 22, "{report}");
    let worst = compare(&dir, &config, &moved, &held_out(20, 8));
    assert!(worst < 1e-9, "commands differ by {worst} rad");
    // Without the earlier gains, a flat hand alone cannot calibrate: the message says why.
    let o = synhand(&[
        "glove",
        "calibrate",
        CONFIG,
        "--references",
        dir.join("flat-only.toml").to_str().unwrap(),
        "-o",
        dir.join("c.toml").to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        e.contains("sensor `thumb_rotation`") && e.contains("gain cannot be fitted"),
        "{e}"
    );
}

#[test]
fn bad_recordings_and_outputs_are_refused_by_name() {
    let dir = tmp("bad");
    let glove = Glove::new(6);
    let refs = record_session(&dir, &glove, 0.0, 1);
    let fist = std::fs::read_to_string(dir.join("fist.csv")).unwrap();
    let mut lines: Vec<String> = fist.lines().map(str::to_string).collect();
    let mut fields: Vec<String> = lines[2].split(',').map(String::from).collect();
    fields[1] = "NaN".into(); // line 3, column `thumb_rotation` (after `t`)
    lines[2] = fields.join(",");
    std::fs::write(dir.join("fist.csv"), lines.join("\n")).unwrap();
    let out = dir.join("c.toml");
    let o = synhand(&[
        "glove",
        "calibrate",
        CONFIG,
        "--references",
        refs.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        e.contains("fist.csv:3: column `thumb_rotation`: `NaN` is not a finite number"),
        "{e}"
    );
    assert!(!out.exists());
    // An output that is one of the inputs (a recording) is refused, and the recording kept.
    std::fs::write(dir.join("fist.csv"), fist.clone()).unwrap();
    let o = synhand(&[
        "glove",
        "calibrate",
        CONFIG,
        "--references",
        refs.to_str().unwrap(),
        "-o",
        dir.join("flat.csv").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(std::fs::read_to_string(dir.join("flat.csv"))
        .unwrap()
        .starts_with("t,thumb_rotation"));
    // A calibration that names a sensor the hand does not have is refused at load, by field.
    std::fs::write(
        dir.join("calibration.toml"),
        "[[sensor]]\nname = \"index_mpc\"\ngain = 1.0\noffset = 0.0\nfit = \"offset\"\n",
    )
    .unwrap();
    let cfg = dir.join("glove-shadow.toml");
    std::fs::write(
        &cfg,
        "[source]\nhand = \"cyberglove\"\n[synergy]\nmethod = \"glove\"\ncalibration = \"calibration.toml\"\n[target]\nhand = \"cyberglove\"\n[mapping]\nmethod = \"identity\"\n",
    )
    .unwrap();
    let o = synhand(&["check", cfg.to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        e.contains("synergy.calibration")
            && e.contains("no entry for thumb_rotation")
            && e.contains("index_mpc"),
        "{e}"
    );
}
