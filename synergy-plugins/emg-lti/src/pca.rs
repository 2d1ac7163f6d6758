//! PCA of a record (rows = samples) for Eq. 1–4: the mean, and the leading principal
//! directions as the columns of `W` (or `V`).

use nalgebra::{DMatrix, DVector};

/// A PCA basis: the directions as columns (`W` or `V`) and the mean.
pub type Basis = (DMatrix<f64>, DVector<f64>);

/// The mean and the `k` leading principal directions of `x` (samples in rows).
pub fn fit(x: &DMatrix<f64>, k: usize) -> Basis {
    let mean = DVector::from_fn(x.ncols(), |c, _| x.column(c).mean());
    let mut cov = DMatrix::<f64>::zeros(x.ncols(), x.ncols());
    for r in 0..x.nrows() {
        let d = x.row(r).transpose() - &mean;
        cov.ger(1.0, &d, &d, 1.0);
    }
    let eig = cov.symmetric_eigen();
    let mut idx: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    idx.sort_by(|&a, &b| {
        eig.eigenvalues[b]
            .partial_cmp(&eig.eigenvalues[a])
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let w = DMatrix::from_fn(x.ncols(), k.min(x.ncols()), |r, c| {
        eig.eigenvectors[(r, idx[c])]
    });
    (w, mean)
}

/// The fraction of variance of `x` the directions of `fit` explain.
pub fn explained(x: &DMatrix<f64>, basis: &Basis) -> f64 {
    let (w, mean) = basis;
    let (mut tot, mut kept) = (0.0, 0.0);
    for r in 0..x.nrows() {
        let d = x.row(r).transpose() - mean;
        tot += d.norm_squared();
        kept += (w.transpose() * &d).norm_squared();
    }
    kept / tot
}

/// `σ = Wᵀ (q − q_mean)` for each row (Eq. 1 and 4, centred).
pub fn project(x: &DMatrix<f64>, basis: &Basis) -> DMatrix<f64> {
    let (w, mean) = basis;
    let mut out = DMatrix::zeros(x.nrows(), w.ncols());
    for r in 0..x.nrows() {
        let s = w.transpose() * (x.row(r).transpose() - mean);
        out.row_mut(r).copy_from(&s.transpose());
    }
    out
}
