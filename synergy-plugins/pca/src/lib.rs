//! # synhand-pca
//!
//! Linear postural synergies by principal component analysis of a posture table (Xu et al. 2016,
//! §3.1): the posture matrix `J` (`D × N`, Eq. 1) is centred and decomposed by SVD,
//! `J = J̄ + U Σ Vᵀ` (Eq. 2); the first `k` left singular vectors are the synergies and a posture
//! is `j̃ = j̄ + Σ_m q_m u_m` (Eq. 4).
//!
//! - **Centring**: on the data mean, or on the midpoints of the joint ranges (`centre =
//!   "midpoint"`, the convention of Xu et al.'s Eq. 2).
//! - **Figures**: the singular values, the variance ratio `η_k = Σ_{m≤k} δ_m² / Σ_m δ_m²`
//!   (Eq. 17) and, through [`synhand_core::reconstruct`], the reconstruction error `ξ` (Eq. 18).
//! - **Encode** by the pseudo-inverse (Ficuciello et al., Eq. 5; `Uᵀ` here since `U` is
//!   orthonormal); **constrained encode** within the joint limits (Xu et al., Eq. 19).
//! - **Units**: the table may be in degrees (`units = "deg"`); everything inside is radians, and
//!   the singular values are reported in radians.
//!
//! Config:
//! ```toml
//! [synergy]
//! method = "pca"
//! dataset = "xu2015"        # a shipped table, or a CSV path relative to the config
//! units = "deg"             # for a CSV path: the unit of its angles (default "rad")
//! components = 2
//! centre = "midpoint"       # or "mean" (default)
//! sets = [1, 2]             # optional: keep rows whose `set` column is listed
//! # model = "pca.json"      # instead of dataset: a model saved by `synhand fit`
//! ```

use faer::Mat;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use synhand_core::error::{Error, SynergyError};
use synhand_core::registry::{Plugin, Registry, SynergyContext};
use synhand_core::{
    AngleUnit, HandKinematics, InputKind, LinearSynergies, LinearSynergiesModel, PostureSet,
    Section, SynergySource,
};

/// Where PCA centres the postures.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Centring {
    /// The mean posture of the data.
    #[default]
    Mean,
    /// The midpoints of the actuator ranges (Xu et al., Eq. 2).
    Midpoint,
}

/// Parameters of the `pca` section.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PcaParams {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dataset: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<AngleUnit>,
    #[serde(default = "two")]
    pub components: usize,
    #[serde(default)]
    pub centre: Centring,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sets: Option<Vec<i64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rows: Option<Vec<String>>,
    /// Keep every n-th posture only (long recordings).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub every: Option<usize>,
}

fn two() -> usize {
    2
}

/// A fitted PCA model, as saved to JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PcaModel {
    /// Always `"pca"`.
    pub method: String,
    /// The hand the postures were recorded on.
    pub hand: String,
    pub centre: Centring,
    /// Where the postures came from.
    pub dataset: String,
    /// Number of postures fitted.
    pub postures: usize,
    /// All singular values `δ_m` of the centred posture matrix, radians, largest first.
    pub singular_values: Vec<f64>,
    /// `η_k` for k = 1..=len (Eq. 17).
    pub variance_ratio: Vec<f64>,
    /// The kept synergies: mean (centre) and the first `components` left singular vectors.
    pub synergies: LinearSynergiesModel,
    /// `‖j_i − j̃_i‖` (Eq. 5) of every fitted posture, radians, with its label.
    pub training_errors: Vec<(String, f64)>,
    /// `ξ` over the fitted postures (Eq. 18), radians.
    pub xi: f64,
    /// What was poor about the data it was fitted on ([`PostureSet::warnings`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// Fits PCA on `set` (postures of `hand`), keeping `k` components.
pub fn fit(
    set: &PostureSet,
    hand: &dyn HandKinematics,
    centre: Centring,
    k: usize,
) -> Result<PcaModel, SynergyError> {
    let d = set.postures.nrows();
    let n = set.len();
    let err = |m: String| SynergyError::Fit {
        source_name: "pca".into(),
        message: m,
    };
    if k == 0 || k > d.min(n) {
        return Err(err(format!(
            "components = {k}, but {n} postures of {d} actuators allow 1 to {}",
            d.min(n)
        )));
    }
    let c: Vec<f64> = match centre {
        Centring::Mean => (0..d)
            .map(|r| (0..n).map(|j| set.postures[(r, j)]).sum::<f64>() / n as f64)
            .collect(),
        Centring::Midpoint => {
            let mut c = Vec::with_capacity(d);
            for a in hand.actuators() {
                if !(a.limits[0].is_finite() && a.limits[1].is_finite()) {
                    return Err(err(format!(
                        "centre = \"midpoint\" needs finite limits, but actuator `{}` is unbounded",
                        a.name
                    )));
                }
                c.push(0.5 * (a.limits[0] + a.limits[1]));
            }
            c
        }
    };
    let x = Mat::from_fn(d, n, |r, j| set.postures[(r, j)] - c[r]);
    let svd = x
        .thin_svd()
        .map_err(|e| err(format!("the SVD did not converge: {e:?}")))?;
    let s = svd.S().column_vector();
    let mut order: Vec<usize> = (0..s.nrows()).collect();
    order.sort_by(|&a, &b| s[b].partial_cmp(&s[a]).unwrap_or(std::cmp::Ordering::Equal));
    let sv: Vec<f64> = order.iter().map(|&i| s[i]).collect();
    let total: f64 = sv.iter().map(|v| v * v).sum();
    let mut acc = 0.0;
    let eta: Vec<f64> = sv
        .iter()
        .map(|v| {
            acc += v * v;
            if total > 0.0 {
                acc / total
            } else {
                1.0
            }
        })
        .collect();
    let u = svd.U();
    let basis: Vec<Vec<f64>> = order[..k]
        .iter()
        .map(|&col| {
            let mut v: Vec<f64> = (0..d).map(|r| u[(r, col)]).collect();
            // Deterministic sign: the largest-magnitude entry is positive.
            let imax = (0..d)
                .max_by(|&a, &b| v[a].abs().partial_cmp(&v[b].abs()).unwrap())
                .unwrap_or(0);
            if v[imax] < 0.0 {
                v.iter_mut().for_each(|x| *x = -*x);
            }
            v
        })
        .collect();
    // Reconstruction of the fitted postures: j̃ = c + U_k U_kᵀ (j − c) (Eq. 3–5, 18).
    let training_errors: Vec<(String, f64)> = (0..n)
        .map(|j| {
            let x: Vec<f64> = (0..d).map(|r| set.postures[(r, j)] - c[r]).collect();
            let mut res = x.clone();
            for b in &basis {
                let coef: f64 = b.iter().zip(&x).map(|(u, v)| u * v).sum();
                res.iter_mut().zip(b).for_each(|(r, u)| *r -= coef * u);
            }
            (
                set.labels[j].clone(),
                res.iter().map(|v| v * v).sum::<f64>().sqrt(),
            )
        })
        .collect();
    let xi = training_errors.iter().map(|e| e.1).sum::<f64>() / n as f64;
    Ok(PcaModel {
        training_errors,
        xi,
        warnings: set.warnings(),
        method: "pca".into(),
        hand: hand.name().to_string(),
        centre,
        dataset: set.origin.display().to_string(),
        postures: n,
        singular_values: sv,
        variance_ratio: eta,
        synergies: LinearSynergiesModel {
            actuators: set.actuators.clone(),
            mean: c,
            basis,
        },
    })
}

/// The `pca` synergy source: a fitted model and its linear synergies.
pub struct PcaSource {
    model: PcaModel,
    linear: LinearSynergies,
}

impl PcaSource {
    pub fn new(model: PcaModel) -> Result<Self, SynergyError> {
        let linear = LinearSynergies::from_model("pca", model.synergies.clone())?;
        Ok(Self { model, linear })
    }
    pub fn model(&self) -> &PcaModel {
        &self.model
    }
    pub fn linear(&self) -> &LinearSynergies {
        &self.linear
    }

    /// Loads a model saved by `synhand fit`, checking it belongs to `hand`.
    pub fn load(path: &Path, hand: &dyn HandKinematics) -> Result<Self, SynergyError> {
        let model: PcaModel = synhand_core::synergy::load_model(path, "PCA")?;
        synhand_core::synergy::check_model_hand(
            path,
            &model.hand,
            &model.synergies.actuators,
            hand,
        )?;
        Self::new(model).map_err(|e| SynergyError::Model {
            file: path.to_path_buf(),
            message: e.to_string(),
        })
    }
}

impl SynergySource for PcaSource {
    fn method(&self) -> &str {
        "pca"
    }
    fn input_kind(&self) -> InputKind {
        InputKind::SynergyCoordinates
    }
    fn input_names(&self) -> &[String] {
        self.linear.input_names()
    }
    fn synergy_dim(&self) -> usize {
        self.linear.synergy_dim()
    }
    fn posture_dim(&self) -> usize {
        self.linear.posture_dim()
    }
    fn decode(
        &mut self,
        input: &[f64],
        z: &mut [f64],
        posture: &mut [f64],
    ) -> Result<(), SynergyError> {
        self.linear.decode(input, z, posture)
    }
    fn encode(&self, posture: &[f64], z: &mut [f64]) -> Result<(), SynergyError> {
        self.linear.encode(posture, z)
    }
    fn encode_within_limits(
        &self,
        posture: &[f64],
        limits: &[[f64; 2]],
        z: &mut [f64],
    ) -> Result<(), SynergyError> {
        self.linear.encode_within_limits(posture, limits, z)
    }
    fn synergy_matrix(&self, z: &[f64], s: faer::MatMut<'_, f64>) -> Result<(), SynergyError> {
        self.linear.synergy_matrix(z, s)
    }
    fn synergy_matrix_is_constant(&self) -> bool {
        true
    }
    fn model_json(&self) -> Option<serde_json::Value> {
        serde_json::to_value(&self.model).ok()
    }
    fn fit_report(&self) -> Option<serde_json::Value> {
        let k = self.model.synergies.basis.len();
        Some(serde_json::json!({
            "method": "pca",
            "warnings": self.model.warnings,
            "centre": self.model.centre,
            "postures": self.model.postures,
            "components": k,
            "singular_values_rad": self.model.singular_values,
            "singular_values_deg": self.model.singular_values.iter().map(|v| v.to_degrees()).collect::<Vec<_>>(),
            "eta": self.model.variance_ratio.get(k - 1),
            "eta_by_components": self.model.variance_ratio,
            "xi_rad": self.model.xi,
            "xi_deg": self.model.xi.to_degrees(),
            "errors": self.model.training_errors.iter().map(|(l, e)| serde_json::json!({"posture": l, "error_rad": e, "error_deg": e.to_degrees()})).collect::<Vec<_>>(),
        }))
    }
}

/// Reads the posture table a section names: a shipped dataset, or a CSV path relative to the
/// config. Applies `sets` and `rows`.
pub fn read_dataset(
    section: &Section,
    registry: &Registry,
    hand: &dyn HandKinematics,
    dataset: &str,
    units: Option<AngleUnit>,
    sets: Option<&[i64]>,
    rows: Option<&[String]>,
    every: Option<usize>,
) -> Result<PostureSet, Error> {
    let set = if let Some(ds) = registry.dataset(dataset) {
        if units.is_some() {
            return Err(section
                .error(
                    "units",
                    format!(
                        "dataset `{dataset}` is shipped and declares its own units ({:?})",
                        ds.unit
                    ),
                )
                .into());
        }
        if ds.hand != hand.name() {
            return Err(section
                .error("dataset", format!("dataset `{dataset}` was recorded on hand `{}`, but the source hand is `{}`", ds.hand, hand.name()))
                .into());
        }
        PostureSet::parse(ds.csv, Path::new(ds.origin), ds.unit, hand)?
    } else {
        let path: PathBuf = section.resolve_path(dataset);
        if !path.exists() {
            let known: Vec<&str> = registry.datasets().map(|d| d.name.as_str()).collect();
            return Err(section
                .error("dataset", format!("`{dataset}` is neither a shipped dataset ({}) nor a file ({} does not exist)", known.join(", "), path.display()))
                .into());
        }
        PostureSet::read(&path, units.unwrap_or_default(), hand)?
    };
    let set = match sets {
        Some(s) => set.select_sets(s)?,
        None => set,
    };
    let set = match rows {
        Some(r) => set.select_labels(r)?,
        None => set,
    };
    Ok(match every {
        Some(0) => return Err(section.error("every", "expected a positive integer").into()),
        Some(n) => set.retain(|i| i % n == 0),
        None => set,
    })
}

/// What a fitted source's section asks for: a posture table to fit, or a saved model to load.
pub enum FitOrLoad {
    Fit(PostureSet),
    Load(PathBuf),
}

/// The table selection fields shared by fitted sources (`dataset` or `model`, `units`, `sets`,
/// `rows`, `every`).
pub struct TableSelection<'a> {
    pub dataset: Option<&'a str>,
    pub model: Option<&'a str>,
    pub units: Option<AngleUnit>,
    pub sets: Option<&'a [i64]>,
    pub rows: Option<&'a [String]>,
    pub every: Option<usize>,
}

/// Reads the posture table or resolves the model path a fitted source's section names.
pub fn fit_or_load(ctx: &SynergyContext<'_>, t: TableSelection<'_>) -> Result<FitOrLoad, Error> {
    match (t.dataset, t.model) {
        (Some(_), Some(_)) => Err(ctx
            .section
            .error(
                "model",
                "give either `dataset` (fit) or `model` (load), not both",
            )
            .into()),
        (None, None) => Err(ctx
            .section
            .error(
                "dataset",
                "missing field `dataset` (a posture table to fit) or `model` (a fitted model)",
            )
            .into()),
        (None, Some(m)) => Ok(FitOrLoad::Load(ctx.section.resolve_path(m))),
        (Some(ds), None) => Ok(FitOrLoad::Fit(read_dataset(
            ctx.section,
            ctx.registry,
            ctx.hand.as_ref(),
            ds,
            t.units,
            t.sets,
            t.rows,
            t.every,
        )?)),
    }
}

impl PcaParams {
    fn selection(&self) -> TableSelection<'_> {
        TableSelection {
            dataset: self.dataset.as_deref(),
            model: self.model.as_deref(),
            units: self.units,
            sets: self.sets.as_deref(),
            rows: self.rows.as_deref(),
            every: self.every,
        }
    }
}

/// Registers `pca`.
pub struct PcaPlugin;

impl Plugin for PcaPlugin {
    fn build(&self, registry: &mut Registry) {
        registry.describe_params::<PcaParams>(synhand_core::SectionKind::Synergy, "pca");
        registry.register_synergy(
            "pca",
            "linear postural synergies by PCA of a posture table (Xu et al. 2016)",
            Box::new(|ctx: &SynergyContext<'_>| {
                let p: PcaParams = ctx.section.params()?;
                let src = match fit_or_load(ctx, p.selection())? {
                    FitOrLoad::Load(path) => PcaSource::load(&path, ctx.hand.as_ref())?,
                    FitOrLoad::Fit(set) => {
                        let model = fit(&set, ctx.hand.as_ref(), p.centre, p.components)
                            .map_err(|e| ctx.section.error("components", e.to_string()))?;
                        PcaSource::new(model)?
                    }
                };
                Ok(Box::new(src) as Box<dyn SynergySource>)
            }),
        );
    }
}
