//! The network of Ficuciello et al. §2.3 (Fig. 2): three inputs (diameter, height, precision
//! flag), one hidden layer of five tanh units, three linear outputs (the synergy weights α).
//! Inputs and outputs are min–max normalised to [−1, 1] (MATLAB's `mapminmax`, the Neural Network
//! Toolbox default the paper used), and the weights start from the Nguyen–Widrow rule
//! ([`Net::nguyen_widrow`]).
//!
//! Fixed-size arrays throughout: a prediction allocates nothing.

use serde::{Deserialize, Serialize};
use synhand_core::rng::Rng;

/// Inputs: diameter (m), height (m), precision flag (1 precision, 0 power).
pub const INPUTS: usize = 3;
/// Hidden tanh units.
pub const HIDDEN: usize = 5;
/// Outputs: the synergy weights α₁..α₃.
pub const OUTPUTS: usize = 3;
/// Weights and biases: `HIDDEN·INPUTS + HIDDEN + OUTPUTS·HIDDEN + OUTPUTS`.
pub const PARAMS: usize = HIDDEN * INPUTS + HIDDEN + OUTPUTS * HIDDEN + OUTPUTS;

/// Min–max normalisation of each component onto [−1, 1] (`mapminmax`):
/// `y = 2 (x − min) / (max − min) − 1`. A component that never varies maps to 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MinMax<const N: usize> {
    #[serde(with = "arrays")]
    pub min: [f64; N],
    #[serde(with = "arrays")]
    pub max: [f64; N],
}

impl<const N: usize> MinMax<N> {
    /// The ranges of `rows`.
    pub fn fit(rows: &[[f64; N]]) -> Self {
        let mut min = [f64::INFINITY; N];
        let mut max = [f64::NEG_INFINITY; N];
        for r in rows {
            for k in 0..N {
                min[k] = min[k].min(r[k]);
                max[k] = max[k].max(r[k]);
            }
        }
        Self { min, max }
    }

    fn span(&self, k: usize) -> f64 {
        self.max[k] - self.min[k]
    }

    /// Onto [−1, 1].
    pub fn apply(&self, x: &[f64; N]) -> [f64; N] {
        std::array::from_fn(|k| {
            let s = self.span(k);
            if s > 0.0 {
                2.0 * (x[k] - self.min[k]) / s - 1.0
            } else {
                0.0
            }
        })
    }

    /// Back from [−1, 1].
    pub fn invert(&self, y: &[f64; N]) -> [f64; N] {
        std::array::from_fn(|k| self.min[k] + 0.5 * (y[k] + 1.0) * self.span(k))
    }

    /// Whether every bound is finite and `min <= max`.
    pub fn is_valid(&self) -> bool {
        (0..N).all(|k| {
            self.min[k].is_finite() && self.max[k].is_finite() && self.min[k] <= self.max[k]
        })
    }
}

/// serde for fixed-size arrays of any length (serde's own stop at 32 and need `Default`).
mod arrays {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    pub fn serialize<S: Serializer, const N: usize>(a: &[f64; N], s: S) -> Result<S::Ok, S::Error> {
        a.as_slice().serialize(s)
    }
    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<[f64; N], D::Error> {
        let v = Vec::<f64>::deserialize(d)?;
        v.try_into().map_err(|v: Vec<f64>| {
            serde::de::Error::invalid_length(v.len(), &"a fixed-length array")
        })
    }
}

/// The 3-5-3 network with its normalisations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Net {
    /// Hidden weights `W₁` (row per hidden unit), acting on normalised inputs.
    pub w1: [[f64; INPUTS]; HIDDEN],
    pub b1: [f64; HIDDEN],
    /// Output weights `W₂` (row per output).
    pub w2: [[f64; HIDDEN]; OUTPUTS],
    pub b2: [f64; OUTPUTS],
    /// Input normalisation (diameter m, height m, flag).
    pub input: MinMax<INPUTS>,
    /// Output normalisation (α).
    pub output: MinMax<OUTPUTS>,
}

impl Net {
    /// Nguyen–Widrow initialisation (MATLAB's `initnw`) for inputs normalised to [−1, 1]: each
    /// hidden unit's weight vector has a random direction and length `β = 0.7 · HIDDEN^(1/INPUTS)`,
    /// and the biases are spread evenly over [−β, β] (signed by the first weight), so the units'
    /// active regions tile the input space. The linear output layer, whose active region is
    /// unbounded, starts uniform in [−1, 1], as `initnw` does for it.
    pub fn nguyen_widrow(input: MinMax<INPUTS>, output: MinMax<OUTPUTS>, rng: &mut Rng) -> Self {
        let beta = 0.7 * (HIDDEN as f64).powf(1.0 / INPUTS as f64);
        let mut w1 = [[0.0; INPUTS]; HIDDEN];
        let mut b1 = [0.0; HIDDEN];
        for (j, row) in w1.iter_mut().enumerate() {
            let mut norm = 0.0;
            while norm < 1e-6 {
                for w in row.iter_mut() {
                    *w = rng.range(-1.0, 1.0);
                }
                norm = row.iter().map(|w| w * w).sum::<f64>().sqrt();
            }
            row.iter_mut().for_each(|w| *w *= beta / norm);
            let spread = -1.0 + 2.0 * j as f64 / (HIDDEN - 1) as f64;
            b1[j] = beta * spread * row[0].signum();
        }
        let mut w2 = [[0.0; HIDDEN]; OUTPUTS];
        let mut b2 = [0.0; OUTPUTS];
        for (row, b) in w2.iter_mut().zip(b2.iter_mut()) {
            for w in row.iter_mut() {
                *w = rng.range(-1.0, 1.0);
            }
            *b = rng.range(-1.0, 1.0);
        }
        Self {
            w1,
            b1,
            w2,
            b2,
            input,
            output,
        }
    }

    /// The network on normalised values: hidden activations and outputs.
    pub fn forward_normalised(&self, x: &[f64; INPUTS]) -> ([f64; HIDDEN], [f64; OUTPUTS]) {
        let a: [f64; HIDDEN] = std::array::from_fn(|j| {
            (self.b1[j] + (0..INPUTS).map(|i| self.w1[j][i] * x[i]).sum::<f64>()).tanh()
        });
        let y = std::array::from_fn(|k| {
            self.b2[k] + (0..HIDDEN).map(|j| self.w2[k][j] * a[j]).sum::<f64>()
        });
        (a, y)
    }

    /// The synergy weights α for object features (diameter m, height m, precision flag).
    pub fn predict(&self, features: &[f64; INPUTS]) -> [f64; OUTPUTS] {
        let (_, y) = self.forward_normalised(&self.input.apply(features));
        self.output.invert(&y)
    }

    /// All weights and biases, in the order `W₁` (row-major), `b₁`, `W₂` (row-major), `b₂`.
    pub fn params(&self) -> [f64; PARAMS] {
        let mut p = [0.0; PARAMS];
        let mut k = 0;
        let mut put = |v: f64| {
            p[k] = v;
            k += 1;
        };
        self.w1.iter().flatten().for_each(|&v| put(v));
        self.b1.iter().for_each(|&v| put(v));
        self.w2.iter().flatten().for_each(|&v| put(v));
        self.b2.iter().for_each(|&v| put(v));
        p
    }

    /// Sets the weights and biases from [`params`](Self::params)' order.
    pub fn set_params(&mut self, p: &[f64; PARAMS]) {
        let mut it = p.iter().copied();
        let mut next = || it.next().unwrap_or(0.0);
        self.w1.iter_mut().flatten().for_each(|v| *v = next());
        self.b1.iter_mut().for_each(|v| *v = next());
        self.w2.iter_mut().flatten().for_each(|v| *v = next());
        self.b2.iter_mut().for_each(|v| *v = next());
    }

    /// `∂y_k/∂p` for each output `k` at normalised input `x` (rows of the Jacobian the
    /// Levenberg–Marquardt training stacks), in [`params`](Self::params)' order.
    pub fn jacobian_rows(&self, x: &[f64; INPUTS]) -> [[f64; PARAMS]; OUTPUTS] {
        let (a, _) = self.forward_normalised(x);
        let mut rows = [[0.0; PARAMS]; OUTPUTS];
        let (o_w1, o_b1) = (0, HIDDEN * INPUTS);
        let (o_w2, o_b2) = (o_b1 + HIDDEN, o_b1 + HIDDEN + OUTPUTS * HIDDEN);
        for (k, row) in rows.iter_mut().enumerate() {
            for j in 0..HIDDEN {
                let d = self.w2[k][j] * (1.0 - a[j] * a[j]);
                for i in 0..INPUTS {
                    row[o_w1 + j * INPUTS + i] = d * x[i];
                }
                row[o_b1 + j] = d;
                row[o_w2 + k * HIDDEN + j] = a[j];
            }
            row[o_b2 + k] = 1.0;
        }
        rows
    }

    /// Whether every weight and bound is finite.
    pub fn is_finite(&self) -> bool {
        self.params().iter().all(|v| v.is_finite())
            && self.input.is_valid()
            && self.output.is_valid()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn net(seed: u64) -> Net {
        let input = MinMax::fit(&[[0.02, 0.02, 0.0], [0.093, 0.2, 1.0]]);
        let output = MinMax::fit(&[[-1.0, -0.5, -0.2], [1.0, 0.5, 0.3]]);
        Net::nguyen_widrow(input, output, &mut Rng::new(seed))
    }

    #[test]
    fn min_max_maps_the_ranges_onto_minus_one_one_and_back() {
        let m = MinMax::fit(&[[0.02, 5.0], [0.093, 5.0], [0.05, 5.0]]);
        assert_eq!(m.apply(&[0.02, 5.0]), [-1.0, 0.0]);
        assert_eq!(m.apply(&[0.093, 5.0])[0], 1.0);
        let x = [0.061, 5.0];
        let back = m.invert(&m.apply(&x));
        assert!((back[0] - x[0]).abs() < 1e-15 && back[1] == 5.0);
    }

    #[test]
    fn nguyen_widrow_gives_hidden_weights_of_length_beta_and_spread_biases() {
        let n = net(3);
        let beta = 0.7 * 5f64.powf(1.0 / 3.0);
        for j in 0..HIDDEN {
            let len = n.w1[j].iter().map(|w| w * w).sum::<f64>().sqrt();
            assert!((len - beta).abs() < 1e-12);
        }
        let b: Vec<f64> = n.b1.iter().map(|b| b.abs()).collect();
        assert!((b[0] - beta).abs() < 1e-12 && b[2].abs() < 1e-12 && (b[4] - beta).abs() < 1e-12);
        assert_ne!(net(3), net(4));
        assert_eq!(net(3), net(3));
    }

    #[test]
    fn the_jacobian_matches_finite_differences() {
        let n = net(11);
        let x = [0.3, -0.7, 1.0];
        let rows = n.jacobian_rows(&x);
        let p = n.params();
        for q in 0..PARAMS {
            let h = 1e-6;
            let (mut up, mut dn) = (n.clone(), n.clone());
            let (mut pu, mut pd) = (p, p);
            pu[q] += h;
            pd[q] -= h;
            up.set_params(&pu);
            dn.set_params(&pd);
            let (yu, yd) = (up.forward_normalised(&x).1, dn.forward_normalised(&x).1);
            for k in 0..OUTPUTS {
                let fd = (yu[k] - yd[k]) / (2.0 * h);
                assert!(
                    (fd - rows[k][q]).abs() < 1e-8,
                    "output {k} param {q}: {fd} vs {}",
                    rows[k][q]
                );
            }
        }
    }

    #[test]
    fn a_net_survives_json() {
        let n = net(5);
        let back: Net = serde_json::from_str(&serde_json::to_string(&n).unwrap()).unwrap();
        assert_eq!(n, back);
    }
}
