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

/// The singular values of `a`, largest first (no singular vectors; nalgebra's SVD, which for
/// the grasp's small matrices is cheaper than faer's).
pub fn singular_values(a: MatRef<'_, f64>) -> Vec<f64> {
    if a.nrows() == 0 || a.ncols() == 0 {
        return vec![];
    }
    let m = nalgebra::DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)]);
    let mut sv: Vec<f64> = m.singular_values().iter().copied().collect();
    sv.sort_by(|x, y| y.total_cmp(x));
    sv
}

/// The singular values (largest first) and the thin left singular vectors of `a`
/// (`m × min(m, n)`), by nalgebra's SVD without right vectors: for the grasp's small matrices
/// (15 × 20) about half of faer's time, which also forms `V`.
pub fn svd_left(a: MatRef<'_, f64>) -> (Vec<f64>, Mat<f64>) {
    let (m, n) = (a.nrows(), a.ncols());
    let k = m.min(n);
    if k == 0 {
        return (vec![], Mat::zeros(m, 0));
    }
    let svd = nalgebra::DMatrix::from_fn(m, n, |i, j| a[(i, j)]).svd(true, false);
    let Some(u) = svd.u.as_ref() else {
        return (vec![0.0; k], Mat::identity(m, k));
    };
    // nalgebra does not sort the singular values.
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&x, &y| svd.singular_values[y].total_cmp(&svd.singular_values[x]));
    (
        order.iter().map(|&i| svd.singular_values[i]).collect(),
        Mat::from_fn(m, k, |i, j| u[(i, order[j])]),
    )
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

/// An orthonormal basis of the null space of `a` (`n × k`): the right singular vectors beyond
/// the numerical rank (nalgebra's SVD; `a` padded with zero rows to at least `n` rows, which
/// keeps its null space, so that all `n` right vectors are formed).
pub fn null_space(a: MatRef<'_, f64>) -> Mat<f64> {
    let (m, n) = (a.nrows(), a.ncols());
    if m == 0 || n == 0 {
        return Mat::identity(n, n);
    }
    let padded =
        nalgebra::DMatrix::from_fn(m.max(n), n, |i, j| if i < m { a[(i, j)] } else { 0.0 });
    let svd = padded.svd(false, true);
    let Some(v_t) = svd.v_t.as_ref() else {
        return Mat::zeros(n, 0);
    };
    let sv: Vec<f64> = svd.singular_values.iter().copied().collect();
    let smax = sv.iter().copied().fold(0.0, f64::max);
    let tol = tolerance(m, n, &[smax]);
    let null: Vec<usize> = (0..n).filter(|&i| sv[i] <= tol).collect();
    Mat::from_fn(n, null.len(), |i, j| v_t[(null[j], i)])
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

/// The inverse of a symmetric positive definite matrix, or `None` when it is not (a diagonal
/// one, such as the contact stiffness, inverted entry by entry).
pub fn spd_inverse(a: MatRef<'_, f64>) -> Option<Mat<f64>> {
    let n = a.nrows();
    if a.ncols() == n && (0..n).all(|i| (0..n).all(|j| i == j || a[(i, j)] == 0.0)) {
        let ok = (0..n).all(|i| a[(i, i)] > 0.0 && a[(i, i)].is_finite());
        return ok.then(|| Mat::from_fn(n, n, |i, j| if i == j { 1.0 / a[(i, i)] } else { 0.0 }));
    }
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

    /// An orthonormal basis of the range of `a` (`m × r`) from its thin SVD: the reference.
    fn svd_range(a: MatRef<'_, f64>) -> Mat<f64> {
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
            let (range, row) = (pivoted_range(x.as_ref()), pivoted_range(x.transpose()));
            assert_eq!((range.ncols(), row.ncols()), (r, r), "{m}x{n} of rank {r}");
            let by_svd = svd_range(x.as_ref());
            assert_eq!(by_svd.ncols(), r);
            let d = max_abs_diff(
                projector(range.as_ref()).as_ref(),
                projector(by_svd.as_ref()).as_ref(),
            );
            assert!(d < 1e-10, "{m}x{n}: projectors differ by {d}");
            let svd_row = svd_range(x.transpose());
            let d = max_abs_diff(
                projector(row.as_ref()).as_ref(),
                projector(svd_row.as_ref()).as_ref(),
            );
            assert!(d < 1e-10, "{m}x{n}: row-space projectors differ by {d}");
        }
    }
}
