//! # synhand-gplvm
//!
//! Nonlinear postural synergies: the back-constrained Gaussian-process latent variable model of
//! Xu et al. (2016), §3.2, as the `gplvm` synergy source.
//!
//! - A zero-mean GP per joint on the posture table centred on the data mean (Eq. 6), with the
//!   kernel `k(x_m, x_n) = θ_r exp(−½ γ_r ‖x_m − x_n‖²) + θ_bias + θ_white δ_mn` (Eq. 10) and
//!   the log marginal likelihood of Eq. 9.
//! - Back constraints (Eq. 11–12): `x_n = Σ_t a_t k_bc(j_n, j_t)`,
//!   `k_bc(j_m, j_n) = exp(−½ γ_bc ‖j_m − j_n‖²)`; the likelihood is maximised over `A` and the
//!   logarithms of `θ_r, γ_r, θ_bias, θ_white` (so they stay positive), with analytic gradients,
//!   by L-BFGS with a capped backtracking line search, from the paper's initial values
//!   `θ_r = γ_r = 1`, `θ_bias = θ_white = e⁻¹` (§3.2.3). `A` starts where `K_bc A` equals the
//!   standardised PCA scores of the data. Nothing is random, so fits are reproducible.
//! - **Units**: the paper's initial values and `γ_bc = 0.001` are in the units of postures in
//!   **degrees**, so the GP is fitted in degrees (`θ`'s in deg², `γ_bc` in deg⁻²); decode,
//!   encode and `S` convert at this boundary, and everything outside is in radians.
//! - Optional data augmentation (Eq. 20): `m` interpolants between every pair of postures
//!   (`j = n/(m+1) j_a + (m+1−n)/(m+1) j_b`); errors are always reported on the original postures.
//! - Decode: the posterior mean `j* = j̄ + J̃ K⁻¹ k_*` (Eq. 13–14); predictive variance Eq. 16;
//!   encode: the back-constraint map (Eq. 11); `S_h = ∂j*/∂x` analytic. Decode and `S_h` allocate
//!   nothing.
//!
//! ```toml
//! [synergy]
//! method = "gplvm"
//! dataset = "xu2015"
//! latent_dim = 2        # `components` is accepted too
//! centre = "mean"        # the default (Eq. 6); "midpoint" carries over from a PCA config
//! iterations = 500
//! gamma_bc = 0.001       # deg^-2, as in the paper
//! augment = false        # Eq. 20 interpolants
//! interpolants = 3
//! ```

use faer::linalg::solvers::DenseSolveCore;
use faer::Mat;
use serde::{Deserialize, Serialize};
use std::path::Path;
use synhand_core::error::{Error, SynergyError};
use synhand_core::registry::{Plugin, Registry, SynergyContext};
use synhand_core::synergy::check_dim;
use synhand_core::{AngleUnit, HandKinematics, InputKind, PostureSet, SynergySource};

mod objective;
use objective::Objective;

const DEG: f64 = 180.0 / std::f64::consts::PI;

/// The schema of [`GplvmParams`] names `components`, the alias of `latent_dim`, too.
fn components_alias(schema: &mut schemars::Schema) {
    if let Some(props) = schema.get_mut("properties").and_then(|p| p.as_object_mut()) {
        if let Some(l) = props.get("latent_dim").cloned() {
            props.insert("components".into(), l);
        }
    }
}

/// Parameters of the `gplvm` section.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(transform = components_alias)]
pub struct GplvmParams {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dataset: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<AngleUnit>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sets: Option<Vec<i64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rows: Option<Vec<String>>,
    /// Keep every n-th posture only (long recordings: the fit costs O(N³) per iteration).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub every: Option<usize>,
    /// Latent dimension; `components` is accepted too, so a PCA config swaps by `method` alone.
    #[serde(default = "two", alias = "components")]
    pub latent_dim: usize,
    /// Where the GP's zero mean sits: the data mean (Eq. 6, the default) or, as an option, the
    /// joint-range midpoints (what a midpoint-centred PCA config carries over). Honoured by
    /// the fit: the centred data `Y` and the decoder's mean are taken about this point.
    #[serde(default)]
    pub centre: synhand_pca::Centring,
    #[serde(default = "iters")]
    pub iterations: u64,
    #[serde(default = "gbc")]
    pub gamma_bc: f64,
    #[serde(default)]
    pub augment: bool,
    #[serde(default = "three")]
    pub interpolants: usize,
}

fn two() -> usize {
    2
}
fn three() -> usize {
    3
}
fn iters() -> u64 {
    500
}
fn gbc() -> f64 {
    0.001
}

/// Fit settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    pub latent_dim: usize,
    pub iterations: u64,
    /// deg⁻²
    pub gamma_bc: f64,
    /// Eq. 20 interpolants between every pair (0: none).
    pub interpolants: usize,
    /// Data mean (Eq. 6) or joint-range midpoints.
    #[serde(default)]
    pub centre: synhand_pca::Centring,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            latent_dim: 2,
            iterations: 500,
            gamma_bc: 0.001,
            interpolants: 0,
            centre: synhand_pca::Centring::Mean,
        }
    }
}

/// Kernel parameters of Eq. 10 (deg² for θ's, latent units for γ_r).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Kernel {
    pub theta_r: f64,
    pub gamma_r: f64,
    pub theta_bias: f64,
    pub theta_white: f64,
}

/// A fitted model, as saved to JSON. Postures inside are in degrees (see the crate docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GplvmModel {
    pub method: String,
    pub hand: String,
    pub actuators: Vec<String>,
    pub dataset: String,
    pub options: FitOptions,
    pub kernel: Kernel,
    /// `j̄`, degrees.
    pub mean: Vec<f64>,
    /// Fitted rows (postures and interpolants), degrees, `N × D` row-major.
    pub postures: Vec<Vec<f64>>,
    /// Back-constraint coefficients `A`, `N × q`.
    pub a: Vec<Vec<f64>>,
    /// Latent points `X = K_bc A`, `N × q`.
    pub latent: Vec<Vec<f64>>,
    /// How many of the rows are original postures (the first ones); the rest are interpolants.
    pub original: usize,
    /// Labels of the original postures.
    pub labels: Vec<String>,
    /// Final negative log marginal likelihood, and iterations run.
    pub nll: f64,
    pub iterations_run: u64,
    /// Objective evaluations the fit computed (line-search trials included); 0 in models saved
    /// before it was recorded.
    #[serde(default)]
    pub evaluations: u64,
    /// What was poor about the data it was fitted on ([`PostureSet::warnings`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

fn rbf(a: &[f64], b: &[f64], gamma: f64) -> f64 {
    let d2: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    let e = -0.5 * gamma * d2;
    // Below e^-300 (5e-131) the kernel is 0 for every purpose (postures are in degrees);
    // stopping there keeps libm off its slow path for large arguments (|x| > 512) and away from
    // subnormal results.
    if e < -300.0 {
        0.0
    } else {
        e.exp()
    }
}

/// Limited-memory BFGS (Nocedal & Wright, Alg. 7.4–7.5) with a backtracking line search on the
/// Armijo condition, capped at 40 halvings, that treats a non-finite cost (a covariance that is
/// not positive definite) as a failed trial. Written here rather than taken from argmin because
/// argmin 0.11's More–Thuente search aborts on the first non-finite value and its backtracking
/// search has no cap on its trials. Returns the best point, its cost and the iterations run.
fn lbfgs(
    f: impl Fn(&[f64]) -> (f64, Vec<f64>),
    x0: Vec<f64>,
    iterations: u64,
    mut progress: Option<Progress>,
) -> (Vec<f64>, f64, u64) {
    let m = 10;
    let mut x = x0;
    let (mut fx, mut g) = f(&x);
    let mut s_hist: std::collections::VecDeque<(Vec<f64>, Vec<f64>, f64)> =
        std::collections::VecDeque::new();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    let mut it = 0;
    while it < iterations {
        let gnorm = dot(&g, &g).sqrt();
        if !(gnorm > 1e-12) {
            break;
        }
        // two-loop recursion: d = −H g
        let mut q = g.clone();
        let mut alphas = Vec::with_capacity(s_hist.len());
        for (sv, yv, rho) in s_hist.iter().rev() {
            let a = rho * dot(sv, &q);
            q.iter_mut().zip(yv).for_each(|(qi, yi)| *qi -= a * yi);
            alphas.push(a);
        }
        let gamma = match s_hist.back() {
            Some((sv, yv, _)) => dot(sv, yv) / dot(yv, yv),
            None => 1.0 / gnorm.max(1.0),
        };
        q.iter_mut().for_each(|v| *v *= gamma);
        for ((sv, yv, rho), a) in s_hist.iter().zip(alphas.iter().rev()) {
            let b = rho * dot(yv, &q);
            q.iter_mut()
                .zip(sv)
                .for_each(|(qi, si)| *qi += (a - b) * si);
        }
        let mut d: Vec<f64> = q.iter().map(|v| -v).collect();
        let mut slope = dot(&g, &d);
        if !(slope < 0.0) {
            // not a descent direction: restart from steepest descent
            s_hist.clear();
            d = g.iter().map(|v| -v / gnorm.max(1.0)).collect();
            slope = dot(&g, &d);
        }
        let mut step = 1.0;
        let mut accepted = None;
        for _ in 0..40 {
            let xn: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + step * b).collect();
            let (fn_, gn) = f(&xn);
            if fn_.is_finite() && fn_ <= fx + 1e-4 * step * slope {
                accepted = Some((xn, fn_, gn));
                break;
            }
            step *= 0.5;
        }
        let Some((xn, fn_, gn)) = accepted else { break };
        let sv: Vec<f64> = xn.iter().zip(&x).map(|(a, b)| a - b).collect();
        let yv: Vec<f64> = gn.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&sv, &yv);
        if sy > 1e-12 * dot(&yv, &yv).sqrt() * dot(&sv, &sv).sqrt() {
            if s_hist.len() == m {
                s_hist.pop_front();
            }
            s_hist.push_back((sv, yv, 1.0 / sy));
        }
        x = xn;
        fx = fn_;
        g = gn;
        it += 1;
        if let Some(cb) = progress.as_mut() {
            cb(it, fx);
        }
    }
    (x, fx, it)
}

/// The rows to fit: the postures (degrees) and, with `m > 0`, Eq. 20's interpolants.
pub fn augmented_rows(postures_deg: &[Vec<f64>], m: usize) -> Vec<Vec<f64>> {
    let mut rows = postures_deg.to_vec();
    for i in 0..postures_deg.len() {
        for j in i + 1..postures_deg.len() {
            for k in 1..=m {
                let t = k as f64 / (m + 1) as f64;
                rows.push(
                    postures_deg[i]
                        .iter()
                        .zip(&postures_deg[j])
                        .map(|(a, b)| t * a + (1.0 - t) * b)
                        .collect(),
                );
            }
        }
    }
    rows
}

fn fit_err(m: impl Into<String>) -> SynergyError {
    SynergyError::Fit {
        source_name: "gplvm".into(),
        message: m.into(),
    }
}

fn prepare(
    set: &PostureSet,
    hand: &dyn HandKinematics,
    opts: &FitOptions,
) -> Result<(Vec<Vec<f64>>, Vec<f64>, Objective), SynergyError> {
    let d = set.postures.nrows();
    let scale: Vec<f64> = hand
        .actuators()
        .iter()
        .map(|a| if a.kind.is_angular() { DEG } else { 1.0 })
        .collect();
    let orig: Vec<Vec<f64>> = (0..set.len())
        .map(|n| (0..d).map(|r| set.postures[(r, n)] * scale[r]).collect())
        .collect();
    let rows = augmented_rows(&orig, opts.interpolants);
    let n = rows.len();
    if opts.latent_dim == 0 || opts.latent_dim > d {
        return Err(fit_err(format!(
            "latent_dim = {}, expected 1 to {d}",
            opts.latent_dim
        )));
    }
    if n < 2 {
        return Err(fit_err("a GPLVM needs at least two postures"));
    }
    if !(opts.gamma_bc.is_finite() && opts.gamma_bc > 0.0) {
        return Err(fit_err(format!(
            "gamma_bc must be > 0, found {}",
            opts.gamma_bc
        )));
    }
    // The GP's zero mean: the data mean (Eq. 6), or the joint-range midpoints when asked.
    let mean: Vec<f64> = match opts.centre {
        synhand_pca::Centring::Mean => (0..d)
            .map(|c| rows.iter().map(|r| r[c]).sum::<f64>() / n as f64)
            .collect(),
        synhand_pca::Centring::Midpoint => {
            let mut m = Vec::with_capacity(d);
            for (a, &sc) in hand.actuators().iter().zip(&scale) {
                if !(a.limits[0].is_finite() && a.limits[1].is_finite()) {
                    return Err(fit_err(format!(
                        "centre = \"midpoint\" needs finite limits, but actuator `{}` is unbounded",
                        a.name
                    )));
                }
                m.push(0.5 * (a.limits[0] + a.limits[1]) * sc);
            }
            m
        }
    };
    let y = Mat::from_fn(n, d, |i, c| rows[i][c] - mean[c]);
    let kbc = Mat::from_fn(n, n, |i, j| rbf(&rows[i], &rows[j], opts.gamma_bc));
    Ok((rows, mean, Objective::new(y, kbc, opts.latent_dim)))
}

/// The starting point: `A` with `K_bc A` ≈ the standardised PCA scores, and the paper's kernel values.
fn initial_params(obj: &Objective) -> Result<Vec<f64>, SynergyError> {
    let (n, q) = (obj.n(), obj.q);
    let svd = obj
        .y
        .thin_svd()
        .map_err(|e| fit_err(format!("SVD failed: {e:?}")))?;
    let (u, s) = (svd.U(), svd.S().column_vector());
    let mut x0 = Mat::from_fn(n, q, |i, c| u[(i, c)] * s[c]);
    for c in 0..q {
        let m: f64 = (0..n).map(|i| x0[(i, c)]).sum::<f64>() / n as f64;
        let sd = ((0..n).map(|i| (x0[(i, c)] - m).powi(2)).sum::<f64>() / n as f64)
            .sqrt()
            .max(1e-12);
        for i in 0..n {
            x0[(i, c)] = (x0[(i, c)] - m) / sd;
        }
    }
    let reg = Mat::from_fn(n, n, |i, j| {
        obj.kbc[(i, j)] + if i == j { 1e-6 } else { 0.0 }
    });
    let a = reg
        .llt(faer::Side::Lower)
        .map_err(|_| fit_err("the back-constraint kernel is not positive definite"))?
        .inverse()
        * &x0;
    let mut p = vec![0.0; n * q + 4];
    for t in 0..n {
        for c in 0..q {
            p[t * q + c] = a[(t, c)];
        }
    }
    p[n * q] = 0.0; // ln θ_r = ln 1
    p[n * q + 1] = 0.0; // ln γ_r
    p[n * q + 2] = -1.0; // ln θ_bias = −1
    p[n * q + 3] = -1.0; // ln θ_white
    Ok(p)
}

/// A progress callback: `(iteration, negative log-likelihood per datum, NLL / (N·D))`.
pub type Progress = Box<dyn FnMut(u64, f64) + Send>;

/// Fits the model on `set` (postures of `hand`), reporting each iteration to `progress`.
pub fn fit(
    set: &PostureSet,
    hand: &dyn HandKinematics,
    opts: FitOptions,
    progress: Option<Progress>,
) -> Result<GplvmModel, SynergyError> {
    let (rows, mean, obj) = prepare(set, hand, &opts)?;
    let (n, q) = (rows.len(), opts.latent_dim);
    let p0 = initial_params(&obj)?;
    let kbc = obj.kbc.clone();
    let (p, nll_scaled, iters) = lbfgs(|p| obj.scaled(p), p0, opts.iterations, progress);
    let nll = nll_scaled * (n * rows[0].len()) as f64;
    let off = n * q;
    let kernel = Kernel {
        theta_r: p[off].exp(),
        gamma_r: p[off + 1].exp(),
        theta_bias: p[off + 2].exp(),
        theta_white: p[off + 3].exp(),
    };
    let x = Mat::from_fn(n, q, |i, c| {
        (0..n).map(|t| kbc[(i, t)] * p[t * q + c]).sum::<f64>()
    });
    Ok(GplvmModel {
        method: "gplvm".into(),
        hand: hand.name().into(),
        actuators: set.actuators.clone(),
        dataset: set.origin.display().to_string(),
        options: opts,
        kernel,
        mean,
        postures: rows,
        a: (0..n)
            .map(|t| (0..q).map(|c| p[t * q + c]).collect())
            .collect(),
        latent: (0..n)
            .map(|i| (0..q).map(|c| x[(i, c)]).collect())
            .collect(),
        original: set.len(),
        labels: set.labels.clone(),
        nll,
        iterations_run: iters,
        evaluations: obj.evaluations(),
        warnings: set.warnings(),
    })
}

/// The `gplvm` synergy source: a fitted model ready to decode.
pub struct GplvmSource {
    model: GplvmModel,
    input_names: Vec<String>,
    /// `α = K⁻¹ Y`, N × D (degrees), row-major: row `n` is contiguous.
    alpha: Vec<f64>,
    /// `K⁻¹`, for the predictive variance.
    kinv: Mat<f64>,
    /// degrees → SI per actuator (π/180 for angles)
    to_si: Vec<f64>,
}

impl GplvmSource {
    pub fn new(model: GplvmModel, hand: &dyn HandKinematics) -> Result<Self, SynergyError> {
        let n = model.postures.len();
        let d = model.mean.len();
        check_dim(
            "gplvm",
            "model actuators",
            model.actuators.len(),
            hand.n_actuators(),
        )?;
        let k = model.kernel;
        let x = &model.latent;
        let kmat = Mat::from_fn(n, n, |i, j| {
            k.theta_r * rbf(&x[i], &x[j], k.gamma_r)
                + k.theta_bias
                + if i == j { k.theta_white } else { 0.0 }
        });
        let kinv = kmat
            .llt(faer::Side::Lower)
            .map_err(|_| fit_err("the model's covariance is not positive definite"))?
            .inverse();
        let y = Mat::from_fn(n, d, |i, c| model.postures[i][c] - model.mean[c]);
        let a = &kinv * &y;
        let alpha: Vec<f64> = (0..n)
            .flat_map(|i| (0..d).map(move |c| (i, c)))
            .map(|(i, c)| a[(i, c)])
            .collect();
        Ok(Self {
            input_names: (1..=model.options.latent_dim)
                .map(|i| format!("x{i}"))
                .collect(),
            to_si: hand
                .actuators()
                .iter()
                .map(|a| if a.kind.is_angular() { 1.0 / DEG } else { 1.0 })
                .collect(),
            alpha,
            kinv,
            model,
        })
    }

    pub fn model(&self) -> &GplvmModel {
        &self.model
    }

    /// `k(x, x_n)` without the white term (x is not a training input).
    #[inline]
    fn k_star(&self, z: &[f64], n: usize) -> f64 {
        let k = self.model.kernel;
        k.theta_r * rbf(z, &self.model.latent[n], k.gamma_r) + k.theta_bias
    }

    /// The predictive variance at `z` (Eq. 16), deg². Allocates.
    pub fn variance(&self, z: &[f64]) -> f64 {
        let n = self.model.postures.len();
        let ks: Vec<f64> = (0..n).map(|i| self.k_star(z, i)).collect();
        let k = self.model.kernel;
        let quad: f64 = (0..n)
            .map(|i| ks[i] * (0..n).map(|j| self.kinv[(i, j)] * ks[j]).sum::<f64>())
            .sum();
        (k.theta_r + k.theta_bias + k.theta_white - quad).max(0.0)
    }

    /// Latent points of the original postures.
    pub fn original_latent(&self) -> &[Vec<f64>] {
        &self.model.latent[..self.model.original]
    }

    /// Loads a saved model, checking it belongs to `hand`.
    pub fn load(path: &Path, hand: &dyn HandKinematics) -> Result<Self, SynergyError> {
        let model: GplvmModel = synhand_core::synergy::load_model(path, "GPLVM")?;
        synhand_core::synergy::check_model_hand(path, &model.hand, &model.actuators, hand)?;
        Self::new(model, hand).map_err(|e| SynergyError::Model {
            file: path.to_path_buf(),
            message: e.to_string(),
        })
    }
}

impl SynergySource for GplvmSource {
    fn method(&self) -> &str {
        "gplvm"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::SynergyCoordinates
    }
    fn input_names(&self) -> &[String] {
        &self.input_names
    }
    fn synergy_dim(&self) -> usize {
        self.model.options.latent_dim
    }
    fn posture_dim(&self) -> usize {
        self.model.mean.len()
    }
    /// `j* = j̄ + Σ_n α_n k(x, x_n)` (Eq. 13), converted to radians.
    fn decode(
        &mut self,
        input: &[f64],
        z: &mut [f64],
        posture: &mut [f64],
    ) -> Result<(), SynergyError> {
        synhand_core::synergy::check_decode(self, input, z, posture)?;
        z.copy_from_slice(input);
        posture.copy_from_slice(&self.model.mean);
        let d = self.posture_dim();
        for n in 0..self.model.postures.len() {
            let kn = self.k_star(input, n);
            for (p, a) in posture.iter_mut().zip(&self.alpha[n * d..(n + 1) * d]) {
                *p += a * kn;
            }
        }
        for (p, s) in posture.iter_mut().zip(&self.to_si) {
            *p *= s;
        }
        Ok(())
    }
    /// The back-constraint map `x = Σ_t a_t k_bc(j, j_t)` (Eq. 11).
    fn encode(&self, posture: &[f64], z: &mut [f64]) -> Result<(), SynergyError> {
        let q = self.synergy_dim();
        check_dim("gplvm", "posture", posture.len(), self.posture_dim())?;
        check_dim("gplvm", "synergy coordinates", z.len(), q)?;
        z.fill(0.0);
        let g = self.model.options.gamma_bc;
        for (t, jt) in self.model.postures.iter().enumerate() {
            let d2: f64 = posture
                .iter()
                .zip(jt)
                .zip(&self.to_si)
                .map(|((p, j), s)| (p / s - j).powi(2))
                .sum();
            let k = (-0.5 * g * d2).exp();
            for c in 0..q {
                z[c] += self.model.a[t][c] * k;
            }
        }
        Ok(())
    }
    /// `S = ∂j*/∂x = Σ_n α_n ⊗ ∂k(x, x_n)/∂x`, `∂k/∂x = −γ_r θ_r r_n (x − x_n)`, in rad per latent unit.
    fn synergy_matrix(&self, z: &[f64], mut s: faer::MatMut<'_, f64>) -> Result<(), SynergyError> {
        let q = self.synergy_dim();
        check_dim("gplvm", "synergy coordinates", z.len(), q)?;
        check_dim(
            "gplvm",
            "synergy matrix rows",
            s.nrows(),
            self.posture_dim(),
        )?;
        check_dim("gplvm", "synergy matrix columns", s.ncols(), q)?;
        s.fill(0.0);
        let k = self.model.kernel;
        for (n, xn) in self.model.latent.iter().enumerate() {
            let r = rbf(z, xn, k.gamma_r);
            for c in 0..q {
                let dk = -k.gamma_r * k.theta_r * r * (z[c] - xn[c]);
                let dd = self.posture_dim();
                for d in 0..dd {
                    s[(d, c)] += self.alpha[n * dd + d] * dk * self.to_si[d];
                }
            }
        }
        Ok(())
    }
    fn model_json(&self) -> Option<serde_json::Value> {
        serde_json::to_value(&self.model).ok()
    }
    fn fit_report(&self) -> Option<serde_json::Value> {
        Some(serde_json::json!({
            "method": "gplvm",
            "warnings": self.model.warnings,
            "postures": self.model.original,
            "rows_fitted": self.model.postures.len(),
            "latent_dim": self.model.options.latent_dim,
            "kernel": self.model.kernel,
            "gamma_bc": self.model.options.gamma_bc,
            "nll": self.model.nll,
            "iterations_run": self.model.iterations_run,
            "evaluations": self.model.evaluations,
        }))
    }
}

/// Registers `gplvm`.
pub struct GplvmPlugin;

impl Plugin for GplvmPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<GplvmParams>(synhand_core::SectionKind::Synergy, "gplvm");
        registry.register_synergy(
            "gplvm",
            "nonlinear postural synergies: back-constrained GPLVM (Xu et al. 2016, sec. 3.2)",
            Box::new(|ctx: &SynergyContext<'_>| {
                let p: GplvmParams = ctx.section.params()?;
                let sel = synhand_pca::TableSelection {
                    dataset: p.dataset.as_deref(),
                    model: p.model.as_deref(),
                    units: p.units,
                    sets: p.sets.as_deref(),
                    rows: p.rows.as_deref(),
                    every: p.every,
                };
                let src = match synhand_pca::fit_or_load(ctx, sel)? {
                    synhand_pca::FitOrLoad::Load(path) => {
                        GplvmSource::load(&path, ctx.hand.as_ref())?
                    }
                    synhand_pca::FitOrLoad::Fit(set) => {
                        let opts = FitOptions {
                            latent_dim: p.latent_dim,
                            iterations: p.iterations,
                            gamma_bc: p.gamma_bc,
                            interpolants: if p.augment { p.interpolants } else { 0 },
                            centre: p.centre,
                        };
                        // Reported through core's progress hook (a bar in the CLI).
                        let mut job = synhand_core::progress::start("GPLVM fit", opts.iterations);
                        let progress: Option<Progress> = job.shown().then(|| {
                            Box::new(move |i: u64, nll: f64| {
                                job.tick(i, &format!("-log L per datum {nll:.4}"))
                            }) as Progress
                        });
                        let model = fit(&set, ctx.hand.as_ref(), opts, progress)
                            .map_err(|e| ctx.section.error("latent_dim", e.to_string()))?;
                        GplvmSource::new(model, ctx.hand.as_ref())?
                    }
                };
                Ok::<_, Error>(Box::new(src) as Box<dyn SynergySource>)
            }),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toy() -> Objective {
        let rows: Vec<Vec<f64>> = (0..7)
            .map(|i| {
                let t = i as f64 * 0.6;
                vec![30.0 * t.sin(), 20.0 * t.cos(), 10.0 * (2.0 * t).sin()]
            })
            .collect();
        let n = rows.len();
        let mean: Vec<f64> = (0..3)
            .map(|c| rows.iter().map(|r| r[c]).sum::<f64>() / n as f64)
            .collect();
        Objective::new(
            Mat::from_fn(n, 3, |i, c| rows[i][c] - mean[c]),
            Mat::from_fn(n, n, |i, j| rbf(&rows[i], &rows[j], 0.001)),
            2,
        )
    }

    #[test]
    fn analytic_gradient_matches_central_differences() {
        let obj = toy();
        let mut p = initial_params(&obj).unwrap();
        // move off the initial values so every term is exercised
        let off = 7 * 2;
        p[off] = 5.0;
        p[off + 1] = -0.3;
        p[off + 2] = 1.0;
        p[off + 3] = 0.5;
        let (_, g) = obj.eval(&p);
        for k in 0..p.len() {
            let h = 1e-6 * (1.0 + p[k].abs());
            let mut pp = p.clone();
            let mut pm = p.clone();
            pp[k] += h;
            pm[k] -= h;
            let fd = (obj.eval(&pp).0 - obj.eval(&pm).0) / (2.0 * h);
            assert!(
                (fd - g[k]).abs() <= 1e-5 * (1.0 + fd.abs()),
                "parameter {k}: analytic {} vs fd {fd}",
                g[k]
            );
        }
    }

    #[test]
    fn augmentation_adds_m_interpolants_per_pair() {
        let rows = augmented_rows(&[vec![0.0], vec![4.0], vec![8.0]], 3);
        assert_eq!(rows.len(), 3 + 3 * 3);
        // Eq. 20 with n = 1: ¼ j_a + ¾ j_b = ¼·0 + ¾·4
        assert_eq!(rows[3], vec![3.0]);
        assert_eq!(rows[5], vec![1.0]);
    }
}
