//! The fidelity report: how well a mapping makes the robot's virtual sphere move as the human
//! one does.
//!
//! Any pipeline can be measured, whatever its mapping (so the virtual-sphere mapping and its
//! baselines are compared on the same footing). Along a synergy trajectory, at each step:
//! - the human sphere motion `x_h = [ȯ_h; ω_h; ṙ_h] = A_h^# ṗ_h` (Eq. 4, 6), from the reference
//!   point velocities of the source hand, and the motion asked of the robot,
//!   `x* = K_c x_h` (Eq. 7–8);
//! - the motion the robot achieves, the least-squares fit `x_r = A_r^# ṗ_r` of the robot's
//!   reference-point velocities;
//! - the angle between `ȯ*` and `ȯ_r` (the paper's metric, §4.1), the relative errors of `ω` and
//!   `ṙ`, and the relative residual `‖ṗ_r − A_r x*‖ / ‖A_r x*‖`.
//!
//! Velocities are finite differences over one control step, and `A` and `k_sc` are taken at the
//! start of each step.

use crate::mapping::fill_a;
use crate::sphere::{min_enclosing_sphere, Sphere};
use faer::Mat;
use nalgebra::{Point3, Vector3};
use serde::Serialize;
use synhand_core::linalg::{PseudoInverseSolver, RankTolerance};
use synhand_core::{Error, Pipeline};

/// One trajectory's figures (means over the steps where the quantity is defined).
#[derive(Debug, Clone, Serialize)]
pub struct TrajectoryFidelity {
    pub trajectory: String,
    /// Mean angle between the asked and achieved sphere-centre velocities, degrees.
    pub linear_velocity_angle_deg: f64,
    pub linear_velocity_angle_max_deg: f64,
    /// Mean `‖ω_r − ω*‖ / ‖ω*‖`.
    pub omega_relative_error: f64,
    /// Mean `|ṙ_r − ṙ*| / |ṙ*|`.
    pub rdot_relative_error: f64,
    /// Mean `‖ṗ_r − A_r x*‖ / ‖A_r x*‖`.
    pub residual_relative: f64,
    /// `k_sc` at the first step and its mean.
    pub k_sc_start: f64,
    pub k_sc_mean: f64,
    /// Steps where a command was clamped to the limits.
    pub steps_clamped: usize,
    pub steps: usize,
    /// The angle at each step where it is defined: `(t, degrees)`, `t` in seconds from the
    /// trajectory's start (for plots; not in the JSON report).
    #[serde(skip)]
    pub linear_velocity_angle_series: Vec<(f64, f64)>,
}

/// A report over the first synergies alone and one mixed trajectory.
#[derive(Debug, Clone, Serialize)]
pub struct FidelityReport {
    pub mapping: String,
    pub source_hand: String,
    pub target_hand: String,
    pub human_sphere_start: Sphere,
    pub robot_sphere_start: Sphere,
    pub trajectories: Vec<TrajectoryFidelity>,
}

/// How the trajectories are made.
#[derive(Debug, Clone, Copy)]
pub struct FidelityOptions {
    /// How many synergies are activated alone (then one mixed trajectory of all of them).
    pub synergies: usize,
    /// Length of each trajectory, seconds.
    pub duration_s: f64,
    /// Synergy amplitude reached at the end of a single-synergy ramp.
    pub amplitude: f64,
}

impl Default for FidelityOptions {
    fn default() -> Self {
        Self {
            synergies: 3,
            duration_s: 0.5,
            amplitude: 0.5,
        }
    }
}

struct Fit {
    solver_h: PseudoInverseSolver,
    solver_r: PseudoInverseSolver,
    a_h: Mat<f64>,
    a_r: Mat<f64>,
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let c = a.dot(b) / (a.norm() * b.norm());
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Runs one trajectory of synergy inputs through a fresh start of `pipe`.
fn run_trajectory(
    pipe: &mut Pipeline,
    name: &str,
    inputs: &[Vec<f64>],
    fit: &mut Fit,
) -> Result<(TrajectoryFidelity, Sphere, Sphere), Error> {
    pipe.reset();
    let sh_hand = pipe.source_hand().clone();
    let tr_hand = pipe.target_hand().clone();
    let (nh, nr) = (
        sh_hand.reference_points().len(),
        tr_hand.reference_points().len(),
    );
    let mut cmd = vec![0.0; tr_hand.n_actuators()];
    let mut prev: Option<(Vec<Point3<f64>>, Vec<Point3<f64>>, Sphere, Sphere)> = None;
    let (mut angles, mut om, mut rd, mut res, mut ks) = (vec![], vec![], vec![], vec![], vec![]);
    let mut series = Vec::new();
    let mut clamped = 0;
    let mut first = None;
    let dt = pipe.dt();
    for (step, u) in inputs.iter().enumerate() {
        let rep = pipe.step(u, &mut cmd)?;
        clamped += (rep.clamped > 0) as usize;
        let mut ph = vec![Point3::origin(); nh];
        let mut pr = vec![Point3::origin(); nr];
        sh_hand.reference_positions(pipe.source_posture(), &mut ph)?;
        tr_hand.reference_positions(&cmd, &mut pr)?;
        let sh =
            min_enclosing_sphere(&ph).ok_or_else(|| Error::io("fidelity", "no human sphere"))?;
        let sr =
            min_enclosing_sphere(&pr).ok_or_else(|| Error::io("fidelity", "no robot sphere"))?;
        if first.is_none() {
            first = Some((sh, sr));
        }
        if let Some((ph0, pr0, sh0, sr0)) = &prev {
            let k_sc = sr0.radius / sh0.radius;
            ks.push(k_sc);
            fill_a(ph0, &sh0.center, fit.a_h.as_mut());
            fill_a(pr0, &sr0.center, fit.a_r.as_mut());
            let vh: Vec<f64> = ph
                .iter()
                .zip(ph0)
                .flat_map(|(a, b)| ((a - b) / dt).iter().copied().collect::<Vec<_>>())
                .collect();
            let vr: Vec<f64> = pr
                .iter()
                .zip(pr0)
                .flat_map(|(a, b)| ((a - b) / dt).iter().copied().collect::<Vec<_>>())
                .collect();
            let mut xh = [0.0; 7];
            let mut xr = [0.0; 7];
            fit.solver_h
                .solve(fit.a_h.as_ref(), &vh, &mut xh, RankTolerance::Default, 0.0);
            fit.solver_r
                .solve(fit.a_r.as_ref(), &vr, &mut xr, RankTolerance::Default, 0.0);
            let mut xs = xh;
            xs.iter_mut().take(3).for_each(|v| *v *= k_sc);
            let (os, orr) = (
                Vector3::new(xs[0], xs[1], xs[2]),
                Vector3::new(xr[0], xr[1], xr[2]),
            );
            let (ws, wr) = (
                Vector3::new(xs[3], xs[4], xs[5]),
                Vector3::new(xr[3], xr[4], xr[5]),
            );
            let scale = sr0.radius.max(1e-9);
            // the asked motion's size, in m/s at the sphere surface
            let size = os.norm() + ws.norm() * scale + xs[6].abs() * scale;
            if size > 1e-9 {
                if os.norm() > 1e-3 * size {
                    let a = angle_deg(&os, &orr);
                    angles.push(a);
                    series.push((step as f64 * dt, a));
                }
                if ws.norm() * scale > 1e-3 * size {
                    om.push((wr - ws).norm() / ws.norm());
                }
                if xs[6].abs() * scale > 1e-3 * size {
                    rd.push((xr[6] - xs[6]).abs() / xs[6].abs());
                }
                let asked: Vec<f64> = (0..3 * nr)
                    .map(|r| (0..7).map(|c| fit.a_r[(r, c)] * xs[c]).sum())
                    .collect();
                let num: f64 = asked
                    .iter()
                    .zip(&vr)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let den: f64 = asked.iter().map(|a| a * a).sum::<f64>().sqrt();
                if den > 0.0 {
                    res.push(num / den);
                }
            }
        }
        prev = Some((ph, pr, sh, sr));
    }
    let (sh0, sr0) = first.ok_or_else(|| Error::io("fidelity", "empty trajectory"))?;
    Ok((
        TrajectoryFidelity {
            trajectory: name.into(),
            linear_velocity_angle_deg: mean(&angles),
            linear_velocity_angle_max_deg: angles.iter().copied().fold(f64::NAN, f64::max),
            omega_relative_error: mean(&om),
            rdot_relative_error: mean(&rd),
            residual_relative: mean(&res),
            k_sc_start: sr0.radius / sh0.radius,
            k_sc_mean: mean(&ks),
            steps_clamped: clamped,
            steps: inputs.len(),
            linear_velocity_angle_series: series,
        },
        sh0,
        sr0,
    ))
}

/// The fidelity report of a pipeline whose source takes synergy coordinates.
pub fn fidelity(pipe: &mut Pipeline, opts: FidelityOptions) -> Result<FidelityReport, Error> {
    let nz = pipe.source().input_dim();
    let k = opts.synergies.min(nz).max(1);
    let n = (opts.duration_s / pipe.dt()).round().max(2.0) as usize;
    let (nh, nr) = (
        pipe.source_hand().reference_points().len(),
        pipe.target_hand().reference_points().len(),
    );
    if nh == 0 || nr == 0 {
        return Err(Error::io("fidelity", "both hands need reference points"));
    }
    let mut fit = Fit {
        solver_h: PseudoInverseSolver::new(3 * nh, 7),
        solver_r: PseudoInverseSolver::new(3 * nr, 7),
        a_h: Mat::zeros(3 * nh, 7),
        a_r: Mat::zeros(3 * nr, 7),
    };
    let mut trajectories = Vec::new();
    let mut spheres = None;
    for s in 0..k {
        let inputs: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let mut z = vec![0.0; nz];
                z[s] = opts.amplitude * i as f64 / (n - 1) as f64;
                z
            })
            .collect();
        let (t, sh, sr) = run_trajectory(pipe, &format!("synergy {}", s + 1), &inputs, &mut fit)?;
        spheres.get_or_insert((sh, sr));
        trajectories.push(t);
    }
    let mixed: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let t = i as f64 / (n - 1) as f64;
            let mut z = vec![0.0; nz];
            for (s, zs) in z.iter_mut().enumerate().take(k) {
                *zs = opts.amplitude / (s + 1) as f64
                    * (std::f64::consts::PI * (s + 1) as f64 * t).sin();
            }
            z
        })
        .collect();
    let (t, _, _) = run_trajectory(pipe, &format!("mixed (synergies 1-{k})"), &mixed, &mut fit)?;
    trajectories.push(t);
    let (sh, sr) = spheres.unwrap();
    Ok(FidelityReport {
        mapping: pipe.mapping().method().into(),
        source_hand: pipe.source_hand().name().into(),
        target_hand: pipe.target_hand().name().into(),
        human_sphere_start: sh,
        robot_sphere_start: sr,
        trajectories,
    })
}
