//! The discrete LTI model of Eq. 5, `x_{k+1} = A x_k + B ξ_k`, `σ_k = C x_k`, with its
//! simulation, poles and the paper's fit measure (Fig. 4: the correlation coefficient of each
//! output).

use nalgebra::{DMatrix, DVector};

/// Eq. 5 at sampling period `dt` (seconds).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lti {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub dt: f64,
}

impl Lti {
    pub fn order(&self) -> usize {
        self.a.nrows()
    }
    pub fn inputs(&self) -> usize {
        self.b.ncols()
    }
    pub fn outputs(&self) -> usize {
        self.c.nrows()
    }

    /// Outputs for inputs `u` (one row per sample), from state `x0`.
    pub fn simulate(&self, x0: &DVector<f64>, u: &DMatrix<f64>) -> DMatrix<f64> {
        let mut x = x0.clone();
        let mut y = DMatrix::zeros(u.nrows(), self.outputs());
        let mut next = DVector::zeros(self.order());
        for k in 0..u.nrows() {
            let yk = &self.c * &x;
            y.row_mut(k).copy_from(&yk.transpose());
            next.gemv(1.0, &self.a, &x, 0.0);
            next.gemv(1.0, &self.b, &u.row(k).transpose(), 1.0);
            std::mem::swap(&mut x, &mut next);
        }
        y
    }

    /// The eigenvalues of `A` (discrete poles), as (re, im), sorted by angle then modulus.
    pub fn poles(&self) -> Vec<(f64, f64)> {
        let mut p: Vec<(f64, f64)> = self
            .a
            .complex_eigenvalues()
            .iter()
            .map(|c| (c.re, c.im))
            .collect();
        p.sort_by(|x, y| {
            let key = |(re, im): &(f64, f64)| (im.atan2(*re).abs(), (re * re + im * im).sqrt());
            key(x)
                .partial_cmp(&key(y))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        p
    }

    /// The DC gain `C (I − A)⁻¹ B`: the steady output per unit constant input (the same for the
    /// zero-order-hold continuous equivalent). `None` when `A` has a pole at 1.
    pub fn dc_gain(&self) -> Option<DMatrix<f64>> {
        let n = self.order();
        let m = DMatrix::<f64>::identity(n, n) - &self.a;
        m.lu().solve(&self.b).map(|x| &self.c * x)
    }

    /// Whether every pole lies strictly inside the unit circle.
    pub fn is_stable(&self) -> bool {
        self.poles().iter().all(|(re, im)| re * re + im * im < 1.0)
    }
}

/// The correlation coefficient of each column of `a` with the same column of `b`.
pub fn correlations(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Vec<f64> {
    (0..a.ncols())
        .map(|j| {
            let (x, y) = (a.column(j), b.column(j));
            let (mx, my) = (x.mean(), y.mean());
            let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
            for (p, q) in x.iter().zip(y.iter()) {
                sxy += (p - mx) * (q - my);
                sxx += (p - mx) * (p - mx);
                syy += (q - my) * (q - my);
            }
            sxy / (sxx * syy).sqrt()
        })
        .collect()
}

/// The largest distance from each pole of `estimated` to the nearest pole of `truth` (matched
/// greedily, each true pole used once).
pub fn pole_distance(estimated: &[(f64, f64)], truth: &[(f64, f64)]) -> f64 {
    let mut left: Vec<(f64, f64)> = truth.to_vec();
    let mut worst: f64 = 0.0;
    for e in estimated {
        let Some((i, d)) = left
            .iter()
            .enumerate()
            .map(|(i, t)| (i, ((e.0 - t.0).powi(2) + (e.1 - t.1).powi(2)).sqrt()))
            .min_by(|a, b| a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal))
        else {
            return f64::INFINITY;
        };
        worst = worst.max(d);
        left.swap_remove(i);
    }
    worst
}
