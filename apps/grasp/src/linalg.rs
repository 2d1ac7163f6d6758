//! Small dense helpers on faer for the analysis (these allocate; none runs in a control step).

use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, MatRef};

/// The singular values (largest first) and the right singular vectors of `a` (full: `n × n`).
pub fn svd(a: MatRef<'_, f64>) -> (Vec<f64>, Mat<f64>) {
    let (m, n) = (a.nrows(), a.ncols());
    if m == 0 || n == 0 {
        return (vec![], Mat::identity(n, n));
    }
    match a.svd() {
        Ok(s) => {
            let d = s.S().column_vector();
            ((0..m.min(n)).map(|i| d[i]).collect(), s.V().to_owned())
        }
        Err(_) => (vec![0.0; m.min(n)], Mat::identity(n, n)),
    }
}

/// The rank tolerance `max(m, n) · σ_max · ε` (Octave's and numpy's).
pub fn tolerance(rows: usize, cols: usize, sigma: &[f64]) -> f64 {
    let smax = sigma.first().copied().unwrap_or(0.0);
    rows.max(cols) as f64 * smax * f64::EPSILON * 10.0
}

/// The numerical rank of `a`.
pub fn rank(a: MatRef<'_, f64>) -> usize {
    let (s, _) = svd(a);
    let tol = tolerance(a.nrows(), a.ncols(), &s);
    s.iter().filter(|v| **v > tol).count()
}

/// An orthonormal basis of the null space of `a` (`n × k`).
pub fn null_space(a: MatRef<'_, f64>) -> Mat<f64> {
    let n = a.ncols();
    if a.nrows() == 0 {
        return Mat::identity(n, n);
    }
    let (s, v) = svd(a);
    let tol = tolerance(a.nrows(), n, &s);
    let r = s.iter().filter(|x| **x > tol).count();
    let k = n - r;
    Mat::from_fn(n, k, |i, j| v[(i, r + j)])
}

/// An orthonormal basis of the range of `a` (`m × r`).
pub fn range(a: MatRef<'_, f64>) -> Mat<f64> {
    let m = a.nrows();
    if a.ncols() == 0 || m == 0 {
        return Mat::zeros(m, 0);
    }
    match a.thin_svd() {
        Ok(s) => {
            let d = s.S().column_vector();
            let sv: Vec<f64> = (0..d.nrows()).map(|i| d[i]).collect();
            let tol = tolerance(m, a.ncols(), &sv);
            let r = sv.iter().filter(|x| **x > tol).count();
            let u = s.U();
            Mat::from_fn(m, r, |i, j| u[(i, j)])
        }
        Err(_) => Mat::zeros(m, 0),
    }
}

/// The inverse of a symmetric positive definite matrix, or `None` when it is not.
pub fn spd_inverse(a: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let llt = a.llt(faer::Side::Lower).ok()?;
    let inv = llt.inverse();
    let finite = inv.col_iter().all(|c| c.iter().all(|v| v.is_finite()));
    finite.then_some(inv)
}

/// The inverse of a square matrix by LU with partial pivoting, or `None` when it is singular.
pub fn inverse(a: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let inv = a.partial_piv_lu().inverse();
    let finite = inv.col_iter().all(|c| c.iter().all(|v| v.is_finite()));
    finite.then_some(inv)
}

/// `a` as a vector of rows (for JSON).
pub fn rows(a: MatRef<'_, f64>) -> Vec<Vec<f64>> {
    (0..a.nrows())
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)]).collect())
        .collect()
}

/// `a x`.
pub fn mul_vec(a: MatRef<'_, f64>, x: &[f64]) -> Vec<f64> {
    (0..a.nrows())
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)] * x[j]).sum())
        .collect()
}

/// `max |a_ij − b_ij|`.
pub fn max_abs_diff(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    let mut m = 0.0f64;
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            m = m.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    m
}
