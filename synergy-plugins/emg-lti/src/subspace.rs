//! Subspace identification of Eq. 5 (no direct feed-through) by PO-MOESP (Verhaegen, 1994):
//! the starting point that [`crate::pem`] refines.
//!
//! With `i` block rows, the past inputs and outputs `Z_p = [U_p; Y_p]` instrument the future
//! outputs `Y_f` after the future inputs `U_f` are projected out. The LQ factorisation of
//! `[U_f; Z_p; Y_f]` (the Cholesky factor of its Gram matrix, [`Projection::new`]) gives
//! `L₃₂`, whose column space is the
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

/// `W = [u y]` (N × (m + p)) as one column-major faer matrix.
fn signals(u: &DMatrix<f64>, y: &DMatrix<f64>) -> Mat<f64> {
    let m = u.ncols();
    Mat::from_fn(u.nrows(), m + y.ncols(), |t, c| {
        if c < m {
            u[(t, c)]
        } else {
            y[(t, c - m)]
        }
    })
}

/// The signal channel (`0..m` inputs, `m..m+p` outputs) and time offset of row `r` of the
/// stacked Hankel matrix `[U_f; U_p; Y_p; Y_f]` with `i` block rows.
fn hankel_row(r: usize, i: usize, m: usize, p: usize) -> (usize, usize) {
    if r < i * m {
        (r % m, i + r / m) // U_f
    } else if r < 2 * i * m {
        let b = r - i * m;
        (b % m, b / m) // U_p
    } else if r < 2 * i * m + i * p {
        let b = r - 2 * i * m;
        (m + b % p, b / p) // Y_p
    } else {
        let b = r - 2 * i * m - i * p;
        (m + b % p, i + b / p) // Y_f
    }
}

/// The Gram matrix `H Hᵀ` of the stacked Hankel matrix `H = [U_f; U_p; Y_p; Y_f]` (`j` columns)
/// from its Hankel structure. Its entry for channels `c`, `d` at offsets `o₁`, `o₂` is
/// `S(o₁, o₂) = Σ_{t<j} w[t+o₁, c] w[t+o₂, d]`; the lag products `S(0, o)` are `2i` matrix
/// products `W₀ᵀ W_o` (`W_o` the `j` rows of `W` from `o`), and the rest follows by sliding the
/// window, `S(o₁, o₂) = S(o₁−1, o₂−1) − w[o₁−1] w[o₂−1]ᵀ + w[j+o₁−1] w[j+o₂−1]ᵀ`: `2i (m+p)² j`
/// multiply-adds instead of the `(2i (m+p))² j` of forming `H Hᵀ` (or of a QR of `Hᵀ`).
fn hankel_gram(w: &Mat<f64>, i: usize, m: usize, p: usize) -> Mat<f64> {
    let (nt, q) = (w.nrows(), w.ncols());
    let offsets = 2 * i;
    let j = nt - offsets + 1;
    // s[o1][o2] is the q × q block S(o1, o2), for o2 >= o1 (the rest by symmetry).
    let mut s: Vec<Vec<Mat<f64>>> = (0..offsets)
        .map(|_| (0..offsets).map(|_| Mat::zeros(q, q)).collect())
        .collect();
    let w0 = w.subrows(0, j);
    for (o, lag) in s[0].iter_mut().enumerate() {
        *lag = w0.transpose() * w.subrows(o, j);
    }
    for o1 in 1..offsets {
        for o2 in o1..offsets {
            let prev = s[o1 - 1][o2 - 1].clone();
            s[o1][o2] = Mat::from_fn(q, q, |c, d| {
                prev[(c, d)] - w[(o1 - 1, c)] * w[(o2 - 1, d)]
                    + w[(j + o1 - 1, c)] * w[(j + o2 - 1, d)]
            });
        }
    }
    let rows = offsets * q;
    Mat::from_fn(rows, rows, |a, b| {
        let ((c, o1), (d, o2)) = (hankel_row(a, i, m, p), hankel_row(b, i, m, p));
        if o1 <= o2 {
            s[o1][o2][(c, d)]
        } else {
            s[o2][o1][(d, c)]
        }
    })
}

impl Projection {
    /// The projection of `y` (N × p) under `u` (N × m) with `i` block rows.
    ///
    /// The LQ factor `L` of `H = [U_f; U_p; Y_p; Y_f]` is the Cholesky factor of its Gram matrix
    /// (`H Hᵀ = L Qᵀ Q Lᵀ = L Lᵀ`), which `hankel_gram` builds from the Hankel structure: for
    /// 20 000 samples and 15 block rows, 60 × 10⁶ multiply-adds and a 300 × 300 Cholesky, where
    /// the QR of the 20 000 × 300 `Hᵀ` took 3.6 × 10⁹ flops. The Gram matrix squares `H`'s
    /// condition number; where it is not numerically positive definite (a channel constant or
    /// two collinear) the QR of `Hᵀ` is used instead. `L` is unique up to the signs of its
    /// columns, which change neither `L₃₂`'s column space nor the model.
    pub fn new(u: &DMatrix<f64>, y: &DMatrix<f64>, i: usize) -> Result<Self, IdentError> {
        check(u, y, i)?;
        let (m, p) = (u.ncols(), y.ncols());
        let w = signals(u, y);
        let (z0, zn, y0) = (i * m, i * (m + p), 2 * i * m + i * p);
        let l32 = match hankel_gram(&w, i, m, p).llt(faer::Side::Lower) {
            Ok(llt) => {
                let l = llt.L();
                DMatrix::from_fn(i * p, zn, |a, b| l[(y0 + a, z0 + b)])
            }
            Err(_) => {
                let rows = 2 * i * (m + p);
                let j = u.nrows() - 2 * i + 1;
                let ht = Mat::<f64>::from_fn(j, rows, |t, r| {
                    let (c, o) = hankel_row(r, i, m, p);
                    w[(t + o, c)]
                });
                let r = ht.qr().thin_R().to_owned();
                // L = Rᵀ; L₃₂ = rows of Y_f, columns of Z_p = [U_p; Y_p].
                DMatrix::from_fn(i * p, zn, |a, b| r[(z0 + b, y0 + a)])
            }
        };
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
        // Each singular vector's sign fixed (its largest entry positive), so that the model's
        // basis does not depend on the factorisation's sign conventions.
        let sign: Vec<f64> = idx
            .iter()
            .map(|&k| {
                let col = uu.column(k);
                let big = col
                    .iter()
                    .fold(0.0f64, |acc, &v| if v.abs() > acc.abs() { v } else { acc });
                if big < 0.0 {
                    -1.0
                } else {
                    1.0
                }
            })
            .collect();
        let u_sorted = DMatrix::from_fn(uu.nrows(), idx.len(), |a, b| uu[(a, idx[b])] * sign[b]);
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
///
/// The regressor of `x₀`'s entry `j` at sample `k` is `C A^k e_j`, and of `B`'s entry `(r, s)`
/// `Σ_{t<k} C A^{k−1−t} e_r u_t[s]`: the outputs' sensitivities to `B` and `x₀` at `B = 0`,
/// `x₀ = 0`, which the prediction-error refinement's kernel steps and accumulates
/// (`sensitivity::input_and_state_normal_equations`).
pub fn b_and_x0(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DVector<f64>), IdentError> {
    let (n, m) = (a.nrows(), u.ncols());
    let np = n * m + n;
    let (ata, aty) = crate::sensitivity::input_and_state_normal_equations(a, c, u, y);
    let mut ata = DMatrix::from_fn(np, np, |r, c| ata[(r, c)]);
    let aty = DVector::from_fn(np, |r, _| aty[(r, 0)]);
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
    let b = DMatrix::from_column_slice(n, m, theta.rows(0, n * m).as_slice());
    let x0 = theta.rows(n * m, n).into_owned();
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
