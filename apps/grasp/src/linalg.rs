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

/// The singular values of `a`, largest first (no singular vectors: cheaper than [`svd`]).
pub fn singular_values(a: MatRef<'_, f64>) -> Vec<f64> {
    if a.nrows() == 0 || a.ncols() == 0 {
        return vec![];
    }
    a.singular_values()
        .unwrap_or_else(|_| vec![0.0; a.nrows().min(a.ncols())])
}

/// The singular values (largest first) and the full left singular vectors of `a` (`m × m`).
pub fn svd_left(a: MatRef<'_, f64>) -> (Vec<f64>, Mat<f64>) {
    let (m, n) = (a.nrows(), a.ncols());
    if m == 0 || n == 0 {
        return (vec![], Mat::identity(m, m));
    }
    match a.svd() {
        Ok(s) => {
            let d = s.S().column_vector();
            ((0..m.min(n)).map(|i| d[i]).collect(), s.U().to_owned())
        }
        Err(_) => (vec![0.0; m.min(n)], Mat::identity(m, m)),
    }
}

/// The numerical rank of a matrix of `rows × cols` with singular values `sigma`.
pub fn rank_of(rows: usize, cols: usize, sigma: &[f64]) -> usize {
    let tol = tolerance(rows, cols, sigma);
    sigma.iter().filter(|v| **v > tol).count()
}

/// The rank tolerance `max(m, n) · σ_max · ε` (Octave's and numpy's).
pub fn tolerance(rows: usize, cols: usize, sigma: &[f64]) -> f64 {
    let smax = sigma.first().copied().unwrap_or(0.0);
    rows.max(cols) as f64 * smax * f64::EPSILON * 10.0
}

/// The numerical rank of `a`.
pub fn rank(a: MatRef<'_, f64>) -> usize {
    rank_of(a.nrows(), a.ncols(), &singular_values(a))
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

/// Orthonormal bases of the range (`m × r`) and of the row space (`n × r`) of `a`, each by
/// [`pivoted_range`] (of `a` and of `aᵀ`).
pub fn range_and_row_space(a: MatRef<'_, f64>) -> (Mat<f64>, Mat<f64>) {
    (pivoted_range(a), pivoted_range(a.transpose()))
}

/// An orthonormal basis of the range of `a` by Gram–Schmidt with column pivoting (the column
/// with the largest remainder next, each orthogonalised twice): rank-revealing like a pivoted
/// QR, and for the grasp's matrices (tens of rows and columns) several times cheaper than an
/// SVD. Remainders below [`tolerance`] of the largest column end it.
pub fn pivoted_range(a: MatRef<'_, f64>) -> Mat<f64> {
    let (m, n) = (a.nrows(), a.ncols());
    let mut cols: Vec<Vec<f64>> = (0..n)
        .map(|j| (0..m).map(|i| a[(i, j)]).collect())
        .collect();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let largest = cols.iter().map(|c| norm(c)).fold(0.0, f64::max);
    let tol = tolerance(m, n, &[largest]);
    let mut q: Vec<Vec<f64>> = Vec::new();
    let mut left: Vec<usize> = (0..n).collect();
    while q.len() < m.min(n) && !left.is_empty() {
        let (k, best) = left
            .iter()
            .enumerate()
            .map(|(k, &j)| (k, norm(&cols[j])))
            .fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        if best <= tol {
            break;
        }
        let j = left.swap_remove(k);
        let mut v = std::mem::take(&mut cols[j]);
        for qk in &q {
            let d: f64 = qk.iter().zip(&v).map(|(a, b)| a * b).sum();
            for (x, y) in v.iter_mut().zip(qk) {
                *x -= d * y;
            }
        }
        let nv = norm(&v);
        if nv <= tol {
            continue;
        }
        v.iter_mut().for_each(|x| *x /= nv);
        for &i in &left {
            let c = &mut cols[i];
            let d: f64 = v.iter().zip(c.iter()).map(|(a, b)| a * b).sum();
            for (x, y) in c.iter_mut().zip(&v) {
                *x -= d * y;
            }
        }
        q.push(v);
    }
    Mat::from_fn(m, q.len(), |i, j| q[j][i])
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

/// `a⁻¹ b` by LU with partial pivoting, or `None` when `a` is singular.
pub fn solve(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Option<Mat<f64>> {
    use faer::linalg::solvers::Solve;
    let x = a.partial_piv_lu().solve(b);
    let finite = x.col_iter().all(|c| c.iter().all(|v| v.is_finite()));
    finite.then_some(x)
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

#[cfg(test)]
mod tests {
    use super::*;
    use synhand_core::rng::Rng;

    /// `Q Qᵀ` of an orthonormal basis: the projector onto its span.
    fn projector(q: MatRef<'_, f64>) -> Mat<f64> {
        q * q.transpose()
    }

    #[test]
    fn pivoted_gram_schmidt_finds_the_svds_range_and_rank() {
        let mut rng = Rng::new(3);
        for (m, n, r) in [(15, 20, 9), (18, 3, 3), (12, 12, 7), (6, 15, 6), (9, 20, 0)] {
            // A random m × n matrix of rank r (a product of m × r and r × n factors).
            let a = Mat::from_fn(m, r, |_, _| rng.normal());
            let b = Mat::from_fn(r, n, |_, _| rng.normal());
            let x = &a * &b;
            let (range, row) = range_and_row_space(x.as_ref());
            assert_eq!((range.ncols(), row.ncols()), (r, r), "{m}x{n} of rank {r}");
            let svd_range = super::range(x.as_ref());
            assert_eq!(svd_range.ncols(), r);
            let d = max_abs_diff(
                projector(range.as_ref()).as_ref(),
                projector(svd_range.as_ref()).as_ref(),
            );
            assert!(d < 1e-10, "{m}x{n}: projectors differ by {d}");
            let svd_row = super::range(x.transpose());
            let d = max_abs_diff(
                projector(row.as_ref()).as_ref(),
                projector(svd_row.as_ref()).as_ref(),
            );
            assert!(d < 1e-10, "{m}x{n}: row-space projectors differ by {d}");
        }
    }
}
