//! `synhand demo`: the README's main job on shipped defaults.
//!
//! Fits PCA (2 components, midpoint centring, Xu et al.'s convention) on the shipped posture table
//! of the Xu prosthetic hand, plays a synergy trajectory through the encoded daily-object grasps
//! (Set 1), maps it joint to joint onto the shipped Allegro hand at 1 kHz, writes the commands as
//! CSV and returns a summary.

use serde::Serialize;
use std::path::Path;
use synhand_core::{reconstruct, Config, Error, Pipeline, PostureSet, Registry};

/// The shipped demo config.
pub const DEMO_CONFIG: &str = include_str!("../configs/demo.toml");
/// Where the demo config lives in the repository.
pub const DEMO_CONFIG_PATH: &str = "apps/synhand/configs/demo.toml";

/// Minimum-jerk blend `10s³ − 15s⁴ + 6s⁵` of `s ∈ [0, 1]`.
pub fn min_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// A trajectory through `waypoints` (synergy coordinates): `move_s` seconds of minimum-jerk motion
/// to each, then `hold_s` seconds holding it, sampled at `dt`.
pub fn waypoint_trajectory(
    start: &[f64],
    waypoints: &[Vec<f64>],
    move_s: f64,
    hold_s: f64,
    dt: f64,
) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    let mut from = start.to_vec();
    let n_move = (move_s / dt).round() as usize;
    let n_hold = (hold_s / dt).round() as usize;
    for w in waypoints {
        for i in 1..=n_move {
            let a = min_jerk(i as f64 / n_move as f64);
            out.push(from.iter().zip(w).map(|(f, t)| f + a * (t - f)).collect());
        }
        for _ in 0..n_hold {
            out.push(w.clone());
        }
        from = w.clone();
    }
    out
}

/// What the demo reports.
#[derive(Debug, Clone, Serialize)]
pub struct DemoSummary {
    pub config: String,
    pub source_hand: String,
    pub target_hand: String,
    pub method: String,
    pub postures_fitted: usize,
    pub components: usize,
    /// η of the kept components (Eq. 17).
    pub eta: f64,
    /// ξ over the fitted postures (Eq. 18), degrees.
    pub xi_deg: f64,
    pub grasps_visited: Vec<String>,
    pub steps: usize,
    pub duration_s: f64,
    /// Steps where at least one command value was clamped to the Allegro limits.
    pub steps_clamped: usize,
    /// The commands file.
    pub commands: String,
    /// Largest command excursion outside the limits (always 0: every command is clamped).
    pub max_limit_violation: f64,
    /// Mean wall time of one pipeline step in this run, microseconds (unoptimised builds are slower).
    pub mean_step_us: f64,
}

/// Runs the demo, writing `commands.csv` into `out_dir`.
pub fn run(out_dir: &Path, registry: &Registry) -> Result<DemoSummary, Error> {
    let config = Config::parse(DEMO_CONFIG, DEMO_CONFIG_PATH)?;
    let mut pipe = Pipeline::from_config(&config, registry)?;
    let report = pipe.source().fit_report().unwrap_or_default();
    let source_hand = pipe.source_hand().clone();
    let ds = registry
        .dataset("xu2015")
        .ok_or_else(|| Error::io("xu2015", "the shipped dataset is not registered"))?;
    let all = PostureSet::parse(ds.csv, Path::new(ds.origin), ds.unit, source_hand.as_ref())?;
    let fit = reconstruct(pipe.source_mut(), &all, None)?;
    let grasps = all.select_sets(&[1])?;
    let k = pipe.source().synergy_dim();
    let mut waypoints = Vec::new();
    for n in 0..grasps.len() {
        let q: Vec<f64> = (0..grasps.postures.nrows())
            .map(|r| grasps.postures[(r, n)])
            .collect();
        let mut z = vec![0.0; k];
        pipe.source().encode(&q, &mut z)?;
        waypoints.push(z);
    }
    let traj = waypoint_trajectory(&vec![0.0; k], &waypoints, 0.5, 0.25, pipe.dt());
    let nt = pipe.target_hand().n_actuators();
    let mut cmd = vec![0.0; nt];
    let mut rows = Vec::with_capacity(traj.len());
    let mut clamped = 0;
    let t0 = std::time::Instant::now();
    for z in &traj {
        let r = pipe.step(z, &mut cmd)?;
        if r.clamped > 0 {
            clamped += 1;
        }
        rows.push(cmd.clone());
    }
    let elapsed = t0.elapsed().as_secs_f64();
    let acts = pipe.target_hand().actuators().to_vec();
    let mut viol: f64 = 0.0;
    for r in &rows {
        for (v, a) in r.iter().zip(&acts) {
            viol = viol.max(a.limits[0] - v).max(v - a.limits[1]);
        }
    }
    let path = out_dir.join("commands.csv");
    crate::io::write_commands(
        &path,
        &acts.iter().map(|a| a.name.clone()).collect::<Vec<_>>(),
        pipe.dt(),
        &rows,
    )?;
    Ok(DemoSummary {
        config: DEMO_CONFIG_PATH.into(),
        source_hand: source_hand.name().into(),
        target_hand: pipe.target_hand().name().into(),
        method: pipe.source().method().into(),
        postures_fitted: report["postures"].as_u64().unwrap_or(0) as usize,
        components: k,
        eta: report["eta"].as_f64().unwrap_or(f64::NAN),
        xi_deg: fit.xi_deg,
        grasps_visited: grasps
            .labels
            .iter()
            .zip(grasps.metadata("label").unwrap_or(&[]))
            .map(|(a, b)| format!("{a} {b}"))
            .collect(),
        steps: rows.len(),
        duration_s: rows.len() as f64 * pipe.dt(),
        steps_clamped: clamped,
        commands: path.display().to_string(),
        max_limit_violation: viol.max(0.0),
        mean_step_us: elapsed / rows.len().max(1) as f64 * 1e6,
    })
}
