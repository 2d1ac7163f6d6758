//! Subspace identification of Eq. 5 (no direct feed-through) by PO-MOESP (Verhaegen, 1994):
//! the starting point that [`crate::pem`] refines.
//!
//! With `i` block rows, the past inputs and outputs `Z_p = [U_p; Y_p]` instrument the future
//! outputs `Y_f` after the future inputs `U_f` are projected out. The LQ factorisation of
//! `[U_f; Z_p; Y_f]` (faer's QR of the transpose) gives `L₃₂`, whose column space is the
//! extended observability matrix `Γ_i`: its SVD yields the order's singular values and
//! `Γ_i = U_n S_n^{1/2}`. `C` is the first block row of `Γ_i`, `A` solves the shift equation
//! `Γ_i↑ A = Γ_i↓` in least squares, and `B` and the initial state solve
//! `y_k = C A^k x₀ + Σ_{t<k} C A^{k−1−t} B u_t` in least squares.

use crate::lti::Lti;
use faer::Mat;
use nalgebra::{DMatrix, DVector};

/// Why identification failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentError {
    #[error("{0}")]
    Data(String),
    #[error("a decomposition failed: {0}")]
    Numeric(String),
}

/// The block-row count used for orders up to `max_order`.
pub fn block_rows(max_order: usize) -> usize {
    (max_order + 3).max(2 * max_order / 2 + 3)
}

/// The singular values of `L₃₂` and the observability basis, computed once per record and block
/// rows, for any order up to `i · p`.
pub struct Projection {
    pub singular_values: Vec<f64>,
    u: DMatrix<f64>,
    p: usize,
    i: usize,
}

/// Checks `u` (N × m) and `y` (N × p): same length, finite, long enough for `i` block rows.
fn check(u: &DMatrix<f64>, y: &DMatrix<f64>, i: usize) -> Result<(), IdentError> {
    if u.nrows() != y.nrows() {
        return Err(IdentError::Data(format!(
            "the inputs have {} samples and the outputs {}",
            u.nrows(),
            y.nrows()
        )));
    }
    if let Some(k) = (0..u.nrows()).find(|&k| {
        u.row(k)
            .iter()
            .chain(y.row(k).iter())
            .any(|v| !v.is_finite())
    }) {
        return Err(IdentError::Data(format!("sample {k} is not finite")));
    }
    if u.nrows() < 2 * i + 10 * (u.ncols() + y.ncols()) * i {
        return Err(IdentError::Data(format!(
            "{} samples are too few for {i} block rows of {} inputs and {} outputs",
            u.nrows(),
            u.ncols(),
            y.ncols()
        )));
    }
    Ok(())
}

impl Projection {
    pub fn new(u: &DMatrix<f64>, y: &DMatrix<f64>, i: usize) -> Result<Self, IdentError> {
        check(u, y, i)?;
        let (m, p) = (u.ncols(), y.ncols());
        let j = u.nrows() - 2 * i + 1;
        // Hᵀ, j × 2i(m+p): columns U_f, U_p, Y_p, Y_f (block row b at time offset).
        let rows = 2 * i * (m + p);
        let ht = Mat::<f64>::from_fn(j, rows, |t, r| {
            let (blk, start) = if r < i * m {
                (r, i) // U_f
            } else if r < 2 * i * m {
                (r - i * m, 0) // U_p
            } else if r < 2 * i * m + i * p {
                (r - 2 * i * m, 0) // Y_p
            } else {
                (r - 2 * i * m - i * p, i) // Y_f
            };
            let (dim, src) = if r < 2 * i * m { (m, u) } else { (p, y) };
            let (b, c) = (blk / dim, blk % dim);
            src[(t + start + b, c)]
        });
        let qr = ht.qr();
        let r = qr.thin_R();
        // L = Rᵀ; L₃₂ = rows of Y_f, columns of Z_p = [U_p; Y_p].
        let (z0, zn, y0) = (i * m, i * (m + p), 2 * i * m + i * p);
        let l32 = DMatrix::from_fn(i * p, zn, |a, b| r[(z0 + b, y0 + a)]);
        let svd = l32.svd(true, false);
        let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
        idx.sort_by(|&a, &b| {
            svd.singular_values[b]
                .partial_cmp(&svd.singular_values[a])
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let uu = svd
            .u
            .ok_or_else(|| IdentError::Numeric("no left singular vectors".into()))?;
        let u_sorted = DMatrix::from_fn(uu.nrows(), idx.len(), |a, b| uu[(a, idx[b])]);
        let sv: Vec<f64> = idx.iter().map(|&k| svd.singular_values[k]).collect();
        let u_scaled = DMatrix::from_fn(uu.nrows(), idx.len(), |a, b| {
            u_sorted[(a, b)] * sv[b].sqrt()
        });
        Ok(Self {
            singular_values: sv,
            u: u_scaled,
            p,
            i,
        })
    }

    /// `(A, C)` of order `n`.
    pub fn a_c(&self, n: usize) -> Result<(DMatrix<f64>, DMatrix<f64>), IdentError> {
        let (p, i) = (self.p, self.i);
        if n == 0 || n > (i - 1) * p {
            return Err(IdentError::Data(format!(
                "order {n} is outside 1..={} for {i} block rows",
                (i - 1) * p
            )));
        }
        let g = self.u.columns(0, n);
        let c = g.rows(0, p).into_owned();
        let up = g.rows(0, (i - 1) * p).into_owned();
        let down = g.rows(p, (i - 1) * p).into_owned();
        let a = up
            .svd(true, true)
            .solve(&down, 1e-12)
            .map_err(|e| IdentError::Numeric(e.to_string()))?;
        Ok((a, c))
    }
}

/// `B` and `x₀` by least squares given `A`, `C` (the normal equations, solved by Cholesky with
/// a tiny ridge).
pub fn b_and_x0(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DVector<f64>), IdentError> {
    let (n, m, p, nt) = (a.nrows(), u.ncols(), c.nrows(), u.nrows());
    let np = n + n * m;
    // Regressors: the output response to each unknown, by simulation.
    // x0 column j: C A^k e_j; B entry (r, s): Σ C A^{k-1-t} e_r u_t[s].
    // The states of all `np` regressor systems side by side (n × np), stepped together.
    let mut ata = DMatrix::<f64>::zeros(np, np);
    let mut aty = DVector::<f64>::zeros(np);
    let mut states = DMatrix::<f64>::zeros(n, np);
    let mut next = DMatrix::<f64>::zeros(n, np);
    for j in 0..n {
        states[(j, j)] = 1.0;
    }
    let mut phi = DMatrix::<f64>::zeros(p, np);
    for k in 0..nt {
        phi.gemm(1.0, c, &states, 0.0);
        ata.gemm_tr(1.0, &phi, &phi, 1.0);
        aty.gemv_tr(1.0, &phi, &y.row(k).transpose(), 1.0);
        next.gemm(1.0, a, &states, 0.0);
        for s in 0..m {
            for r in 0..n {
                next[(r, n + s * n + r)] += u[(k, s)];
            }
        }
        std::mem::swap(&mut states, &mut next);
    }
    let ridge = 1e-12 * ata.diagonal().max().max(1e-300);
    for d in 0..np {
        ata[(d, d)] += ridge;
    }
    let theta = ata
        .cholesky()
        .ok_or_else(|| {
            IdentError::Numeric("the normal equations for B are not positive definite".into())
        })?
        .solve(&aty);
    let x0 = theta.rows(0, n).into_owned();
    let b = DMatrix::from_column_slice(n, m, theta.rows(n, n * m).as_slice());
    Ok((b, x0))
}

/// PO-MOESP of order `n` from one record at period `dt`: the model and its initial state.
pub fn moesp(
    proj: &Projection,
    n: usize,
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
    dt: f64,
) -> Result<(Lti, DVector<f64>), IdentError> {
    let (a, c) = proj.a_c(n)?;
    let (b, x0) = b_and_x0(&a, &c, u, y)?;
    Ok((Lti { a, b, c, dt }, x0))
}
