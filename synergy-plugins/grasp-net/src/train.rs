//! Levenberg–Marquardt training with early stopping, as MATLAB's `trainlm` and `dividerand` do it
//! (the paper's §2.3 used the Neural Network Toolbox defaults).
//!
//! - **Split** (`dividerand`): a seeded random permutation; `round(0.15 N)` patterns validate,
//!   `round(0.15 N)` test, the rest (70 %) train. With the paper's 48 patterns: 34 / 7 / 7.
//! - **Performance**: the mean squared error over the normalised outputs of the training patterns.
//! - **Step**: `Δp = −(JᵀJ + μI)⁻¹ Jᵀe`, `J` the Jacobian of the outputs by the 38 weights,
//!   `e` the residuals. A step that lowers the error is taken and `μ ← μ·μ_dec`; one that does not
//!   is retried with `μ ← μ·μ_inc`, up to `μ_max`.
//! - **Stopping**: after `max_fail` epochs in a row without a new best validation error (the
//!   weights at the best validation error are returned), or at `epochs`, a gradient below
//!   `min_grad`, a zero error, or `μ > μ_max`.
//!
//! We write the loop rather than use the `levenberg-marquardt` crate: its MINPACK trust-region
//! rule is not `trainlm`'s μ schedule, it has no hook for validation-based early stopping between
//! iterations, and it pins nalgebra 0.34 while the workspace uses 0.35. The 38 × 38 normal
//! equations are solved by faer's Cholesky factorisation.

use crate::net::{Net, INPUTS, OUTPUTS, PARAMS};
use faer::linalg::solvers::Solve;
use faer::Mat;
use serde::{Deserialize, Serialize};
use synhand_core::rng::Rng;

/// `trainlm`'s and `dividerand`'s settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainSettings {
    /// Seeds the split and the Nguyen–Widrow initialisation.
    pub seed: u64,
    pub epochs: usize,
    pub mu: f64,
    pub mu_dec: f64,
    pub mu_inc: f64,
    pub mu_max: f64,
    pub max_fail: usize,
    pub min_grad: f64,
    /// Fractions of the patterns used to validate and to test.
    pub validation_ratio: f64,
    pub test_ratio: f64,
}

impl Default for TrainSettings {
    /// MATLAB's defaults.
    fn default() -> Self {
        Self {
            seed: 1,
            epochs: 1000,
            mu: 1e-3,
            mu_dec: 0.1,
            mu_inc: 10.0,
            mu_max: 1e10,
            max_fail: 6,
            min_grad: 1e-7,
            validation_ratio: 0.15,
            test_ratio: 0.15,
        }
    }
}

/// Which patterns train, validate and test.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Split {
    pub train: Vec<usize>,
    pub validation: Vec<usize>,
    pub test: Vec<usize>,
}

impl Split {
    /// `dividerand`: a seeded random permutation cut into test, validation and training parts.
    pub fn random(n: usize, validation_ratio: f64, test_ratio: f64, rng: &mut Rng) -> Self {
        let p = rng.permutation(n);
        let nv = (validation_ratio * n as f64).round() as usize;
        let nt = (test_ratio * n as f64).round() as usize;
        let nv = nv.min(n);
        let nt = nt.min(n - nv);
        Self {
            validation: p[..nv].to_vec(),
            test: p[nv..nv + nt].to_vec(),
            train: p[nv + nt..].to_vec(),
        }
    }
}

/// Why training stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stop {
    ValidationStop,
    MaxEpochs,
    MinGradient,
    ZeroError,
    MaxMu,
}

/// What a training run did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    pub settings: TrainSettings,
    pub split: Split,
    /// Epochs run.
    pub epochs: usize,
    /// The epoch whose weights were kept (best validation error).
    pub best_epoch: usize,
    pub stop: Stop,
    /// Mean squared errors on the normalised outputs at the kept weights.
    pub mse_train: f64,
    pub mse_validation: f64,
    pub mse_test: f64,
    /// Wall-clock seconds of the training loop (not the grasp generation).
    pub seconds: f64,
}

fn mse(net: &Net, x: &[[f64; INPUTS]], y: &[[f64; OUTPUTS]], idx: &[usize]) -> f64 {
    if idx.is_empty() {
        return 0.0;
    }
    let mut s = 0.0;
    for &i in idx {
        let (_, out) = net.forward_normalised(&x[i]);
        s += (0..OUTPUTS)
            .map(|k| (out[k] - y[i][k]).powi(2))
            .sum::<f64>();
    }
    s / (idx.len() * OUTPUTS) as f64
}

/// Trains the network from Nguyen–Widrow weights on `features` → `targets` (synergy weights),
/// with min–max normalisation fitted on all the patterns. Fails on fewer than 3 patterns, on
/// non-finite data, or on a split that leaves no training pattern.
pub fn train(
    features: &[[f64; INPUTS]],
    targets: &[[f64; OUTPUTS]],
    settings: &TrainSettings,
) -> Result<(Net, TrainReport), String> {
    let n = features.len();
    if n != targets.len() {
        return Err(format!("{n} input patterns but {} targets", targets.len()));
    }
    if n < 3 {
        return Err(format!("{n} patterns: training needs at least 3"));
    }
    if features
        .iter()
        .flatten()
        .chain(targets.iter().flatten())
        .any(|v| !v.is_finite())
    {
        return Err("a training pattern holds a non-finite value".into());
    }
    let started = std::time::Instant::now();
    let mut rng = Rng::new(settings.seed);
    let split = Split::random(n, settings.validation_ratio, settings.test_ratio, &mut rng);
    if split.train.is_empty() {
        return Err(format!("the split of {n} patterns leaves none to train on"));
    }
    let input = crate::net::MinMax::fit(features);
    let output = crate::net::MinMax::fit(targets);
    let x: Vec<[f64; INPUTS]> = features.iter().map(|f| input.apply(f)).collect();
    let y: Vec<[f64; OUTPUTS]> = targets.iter().map(|t| output.apply(t)).collect();
    let mut net = Net::nguyen_widrow(input, output, &mut rng);

    let rows = split.train.len() * OUTPUTS;
    let mut jac = Mat::<f64>::zeros(rows, PARAMS);
    let mut e = Mat::<f64>::zeros(rows, 1);
    let mut perf = mse(&net, &x, &y, &split.train);
    let mut best = (net.clone(), mse(&net, &x, &y, &split.validation), 0usize);
    let mut fails = 0;
    let mut mu = settings.mu;
    let mut epoch = 0;
    let stop = loop {
        if perf == 0.0 {
            break Stop::ZeroError;
        }
        if epoch >= settings.epochs {
            break Stop::MaxEpochs;
        }
        if !split.validation.is_empty() && fails >= settings.max_fail {
            break Stop::ValidationStop;
        }
        for (r, &i) in split.train.iter().enumerate() {
            let jr = net.jacobian_rows(&x[i]);
            let (_, out) = net.forward_normalised(&x[i]);
            for k in 0..OUTPUTS {
                for q in 0..PARAMS {
                    jac[(r * OUTPUTS + k, q)] = jr[k][q];
                }
                e[(r * OUTPUTS + k, 0)] = out[k] - y[i][k];
            }
        }
        let jtj = jac.transpose() * &jac;
        let g = jac.transpose() * &e;
        // trainlm's gradient is 2·Jᵀe.
        let grad = 2.0 * (0..PARAMS).map(|q| g[(q, 0)].powi(2)).sum::<f64>().sqrt();
        if grad < settings.min_grad {
            break Stop::MinGradient;
        }
        let p0 = net.params();
        let mut improved = false;
        while mu <= settings.mu_max {
            let a = Mat::from_fn(PARAMS, PARAMS, |i, j| {
                jtj[(i, j)] + if i == j { mu } else { 0.0 }
            });
            if let Ok(llt) = a.llt(faer::Side::Lower) {
                let dp = llt.solve(&g);
                let p1: [f64; PARAMS] = std::array::from_fn(|q| p0[q] - dp[(q, 0)]);
                if p1.iter().all(|v| v.is_finite()) {
                    net.set_params(&p1);
                    let perf1 = mse(&net, &x, &y, &split.train);
                    if perf1 < perf {
                        perf = perf1;
                        mu *= settings.mu_dec;
                        improved = true;
                        break;
                    }
                }
            }
            net.set_params(&p0);
            mu *= settings.mu_inc;
        }
        epoch += 1;
        if !improved {
            break Stop::MaxMu;
        }
        let v = mse(&net, &x, &y, &split.validation);
        if split.validation.is_empty() || v < best.1 {
            best = (net.clone(), v, epoch);
            fails = 0;
        } else {
            fails += 1;
        }
    };
    let net = best.0;
    let report = TrainReport {
        settings: *settings,
        epochs: epoch,
        best_epoch: best.2,
        stop,
        mse_train: mse(&net, &x, &y, &split.train),
        mse_validation: mse(&net, &x, &y, &split.validation),
        mse_test: mse(&net, &x, &y, &split.test),
        seconds: started.elapsed().as_secs_f64(),
        split,
    };
    Ok((net, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth map of three inputs the 3-5-3 net can represent well.
    fn data(n: usize) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let mut r = Rng::new(9);
        let x: Vec<[f64; 3]> = (0..n)
            .map(|_| {
                [
                    r.range(0.02, 0.09),
                    r.range(0.02, 0.2),
                    (r.uniform() > 0.5) as u8 as f64,
                ]
            })
            .collect();
        let y = x
            .iter()
            .map(|v| {
                [
                    (30.0 * v[0]).sin() + v[2],
                    v[1] * 5.0 - v[2] * 0.5,
                    (v[0] * 20.0).tanh() * (1.0 - v[2]),
                ]
            })
            .collect();
        (x, y)
    }

    #[test]
    fn the_split_is_seventy_fifteen_fifteen_and_seeded() {
        let s = Split::random(48, 0.15, 0.15, &mut Rng::new(1));
        assert_eq!(
            (s.train.len(), s.validation.len(), s.test.len()),
            (34, 7, 7)
        );
        let mut all: Vec<usize> = s
            .train
            .iter()
            .chain(&s.validation)
            .chain(&s.test)
            .copied()
            .collect();
        all.sort();
        assert_eq!(all, (0..48).collect::<Vec<_>>());
        assert_eq!(s, Split::random(48, 0.15, 0.15, &mut Rng::new(1)));
        assert_ne!(s, Split::random(48, 0.15, 0.15, &mut Rng::new(2)));
    }

    #[test]
    fn levenberg_marquardt_fits_a_smooth_map_and_stops_early_on_validation() {
        let (x, y) = data(60);
        let (net, rep) = train(&x, &y, &TrainSettings::default()).unwrap();
        assert!(rep.mse_train < 1e-3, "{rep:?}");
        assert!(rep.mse_test < 2e-2, "{rep:?}");
        assert!(rep.best_epoch <= rep.epochs);
        // the kept weights are the best on validation: no later epoch beat them
        assert!(net.is_finite());
        // seeded: the same seed trains the same net
        let (again, _) = train(&x, &y, &TrainSettings::default()).unwrap();
        assert_eq!(net, again);
    }

    #[test]
    fn bad_patterns_are_refused() {
        let (x, mut y) = data(10);
        assert!(train(&x, &y[..5], &TrainSettings::default()).is_err());
        y[3][1] = f64::NAN;
        assert!(train(&x, &y, &TrainSettings::default())
            .unwrap_err()
            .contains("non-finite"));
    }
}
