//! Prediction-error refinement of a model (Eq. 5) by Levenberg–Marquardt.
//!
//! The model has no noise model, so its one-step predictor is its simulation and the criterion
//! is the output error `V(θ) = ½ Σ_k ‖y_k − C x_k(θ)‖²` over `θ = (A, B, C, x₀)`, every entry
//! free. The Jacobian enters only through `JᵀJ` and `Jᵀe`, accumulated over the record from
//! the sensitivity equations (the crate's `sensitivity` module). Of the `n² + nm + n` columns
//! of `A`, `B` and `x₀`, `n²` are determined by the rest, because `J` vanishes along the
//! similarity orbit (`Gauge`): only `nm + n` of them are stepped and take the dense product (48
//! of 112 at order 8 with 5 inputs and 5 outputs; `C`'s 40 are formed from the states), and the
//! full `JᵀJ`, `Jᵀe` are rebuilt from theirs, so the steps are the full parametrisation's.
//! Steps solve `(JᵀJ + λ diag(JᵀJ)) δ = Jᵀe` (Marquardt's scaling, which also handles the
//! redundancy of the full parametrisation: any similarity transform gives the same outputs); λ
//! falls by 3 on success and rises by 4 on failure. A step that makes the model unstable or
//! non-finite is refused.
//!
//! Written here rather than taken from the `levenberg-marquardt` crate: that crate builds on
//! nalgebra 0.34 (a second nalgebra next to the workspace's 0.35) and factors the full
//! `Np × P` Jacobian by QR each iteration (100 000 × 152 for the benchmark's 20 000 samples of
//! order 8), where these normal equations cost a `P × P` Cholesky.

use crate::lti::Lti;
use crate::sensitivity::{
    normal_equations, row_major, state_params, Dims, Forcing, Model, StateParam,
};
use faer::Mat;
use nalgebra::{DMatrix, DVector};

/// What the refinement did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PemReport {
    /// Normal-equation evaluations (the last may have found no better step: converged).
    pub iterations: usize,
    /// `V(θ)` before and after, per sample and output.
    pub cost_before: f64,
    pub cost_after: f64,
}

/// `θ`: `A` and `B` column-major, `x₀`, then `C` row by row (so that output `o`'s parameters
/// `C_{o,:}` are contiguous).
pub(crate) fn pack(model: &Model) -> DVector<f64> {
    let (a, b, c, x0) = model;
    DVector::from_iterator(
        a.len() + b.len() + x0.len() + c.len(),
        a.iter()
            .chain(b.iter())
            .chain(x0.iter())
            .chain(c.transpose().iter())
            .copied(),
    )
}

/// The inverse of [`pack`].
pub(crate) fn unpack(theta: &DVector<f64>, n: usize, m: usize, p: usize) -> Model {
    let t = theta.as_slice();
    let (na, nb) = (n * n, n * m);
    (
        DMatrix::from_column_slice(n, n, &t[..na]),
        DMatrix::from_column_slice(n, m, &t[na..na + nb]),
        DMatrix::from_row_slice(p, n, &t[na + nb + n..]),
        DVector::from_column_slice(&t[na + nb..na + nb + n]),
    )
}

/// `V(θ)` per sample and output, `∞` for an unstable or non-finite model: the simulation
/// `x_{k+1} = A x_k + B u_k` (Eq. 5) on row-major copies of `A`, `B`, `C`, allocation-free per
/// sample.
fn cost(model: &Model, u: &DMatrix<f64>, y: &DMatrix<f64>) -> f64 {
    let (a, b, c, x0) = model;
    let (n, m, p) = (a.nrows(), b.ncols(), c.nrows());
    let (a, b, c) = (row_major(a), row_major(b), row_major(c));
    let dot = |w: &[f64], v: &[f64]| -> f64 { w.iter().zip(v).map(|(w, v)| w * v).sum() };
    let mut x = x0.as_slice().to_vec();
    let (mut xn, mut uk) = (vec![0.0; n], vec![0.0; m]);
    let mut s = 0.0;
    for k in 0..u.nrows() {
        for o in 0..p {
            s += (y[(k, o)] - dot(&c[o * n..(o + 1) * n], &x)).powi(2);
        }
        for (j, v) in uk.iter_mut().enumerate() {
            *v = u[(k, j)];
        }
        for (r, v) in xn.iter_mut().enumerate() {
            *v = dot(&a[r * n..(r + 1) * n], &x) + dot(&b[r * m..(r + 1) * m], &uk);
        }
        std::mem::swap(&mut x, &mut xn);
        if !s.is_finite() {
            return f64::INFINITY;
        }
    }
    0.5 * s / (u.nrows() * y.ncols()) as f64
}

/// The columns of `J` that determine the rest, at a model: any similarity
/// `(T A T⁻¹, T B, C T⁻¹, T x₀)` gives the same outputs, so the orbit's tangent at θ, for
/// `T = I + εΔ` the `n²` directions `M = (ΔA − AΔ, ΔB, −CΔ, Δx₀)`, is in J's null space:
/// `J M = 0` exactly (the sensitivities are the recursion's exact derivative). Split θ into
/// `n²` fixed entries `F` whose rows `M_F` are independent and the rest `R`:
/// `J_F = −J_R M_R M_F⁻¹`, so `J = J_R P` with `P = [I  −M_R M_F⁻¹]`, and the full
/// `JᵀJ = Pᵀ (J_RᵀJ_R) P`, `Jᵀe = Pᵀ J_Rᵀe`. Only `R`'s sensitivities and products are formed:
/// at order 8 with 5 inputs and outputs, 48 of the 112 columns of `A`, `B`, `x₀` (the costly
/// ones: `C`'s are formed from the states and stay in `R`).
///
/// `F` is taken from `A`, `B`, `x₀` by pivoted Gram–Schmidt on `M`'s rows (the largest
/// remaining row first), which keeps `M_F` well conditioned. Where `M` has rank below `n²` on
/// those rows (a model some state of which `[B x₀]` does not reach), fewer are fixed and
/// the rest stay in `R`.
struct Gauge {
    /// `R`'s entries of `A`, `B`, `x₀`.
    free: Vec<StateParam>,
    /// θ's index of each column of `J_R`: `free`, then `C` row-major.
    free_theta: Vec<usize>,
    /// `F`'s θ indices, and `P`'s columns for them: `−M_R M_F⁻¹` (`|R| × |F|`).
    fixed_theta: Vec<usize>,
    p_fixed: DMatrix<f64>,
}

impl Gauge {
    fn at(model: &Model) -> Self {
        let (a, b, c, x0) = model;
        let (n, m, p) = (a.nrows(), b.ncols(), c.nrows());
        let all = state_params(n, m, true);
        let ns = all.len();
        let c0 = ns;
        // tangent[(θ index, generator Δ = e_i e_jᵀ at i · n + j)]; the rows of A, B, x₀ from
        // each parameter's state row r and forcing: (ΔA − AΔ)_{r s} = [r = i] A_{j s} −
        // A_{r i} [s = j], (ΔB)_{r s} = [r = i] B_{j s}, (Δx₀)_r = [r = i] x₀_j
        let mut tangent = DMatrix::<f64>::zeros(ns + p * n, n * n);
        for q in &all {
            for j in 0..n {
                tangent[(q.theta, q.row * n + j)] = match q.forcing {
                    Forcing::State(s) => a[(j, s)],
                    Forcing::Input(s) => b[(j, s)],
                    Forcing::Initial => x0[j],
                };
            }
            if let Forcing::State(s) = q.forcing {
                // −A_{r i} at the generators (i, s)
                for i in 0..n {
                    tangent[(q.theta, i * n + s)] -= a[(q.row, i)];
                }
            }
        }
        for i in 0..n {
            for j in 0..n {
                for o in 0..p {
                    // (−CΔ)_{o j} = −C_{o i}, C row-major at the end of θ
                    tangent[(c0 + o * n + j, i * n + j)] = -c[(o, i)];
                }
            }
        }
        // The rows over A, B, x₀ as columns (contiguous), orthogonalised in place.
        let mut residual = tangent.rows(0, ns).transpose();
        let mut fixed = vec![false; ns];
        let scale = residual
            .column_iter()
            .map(|r| r.norm_squared())
            .fold(0.0, f64::max);
        for _ in 0..n * n {
            let (best, norm2) = (0..ns)
                .filter(|&r| !fixed[r])
                .map(|r| (r, residual.column(r).norm_squared()))
                .fold(
                    (usize::MAX, 0.0),
                    |acc, rn| if rn.1 > acc.1 { rn } else { acc },
                );
            if best == usize::MAX || norm2 <= 1e-20 * scale {
                break;
            }
            fixed[best] = true;
            let q = residual.column(best) / norm2.sqrt();
            let rq = residual.tr_mul(&q);
            residual.ger(-1.0, &q, &rq, 1.0);
        }
        let fixed_theta: Vec<usize> = (0..ns).filter(|&r| fixed[r]).collect();
        let free: Vec<StateParam> = all.into_iter().filter(|q| !fixed[q.theta]).collect();
        let free_theta: Vec<usize> = free.iter().map(|q| q.theta).chain(c0..c0 + p * n).collect();
        let select =
            |rows: &[usize]| DMatrix::from_fn(rows.len(), n * n, |r, g| tangent[(rows[r], g)]);
        let (m_f, m_r) = (select(&fixed_theta), select(&free_theta));
        // P's fixed columns X solve X M_F = −M_R, i.e. M_Fᵀ Xᵀ = −M_Rᵀ: square when all n² are
        // fixed; with fewer (M_F of full row rank), X = −M_R M_F⁺ still gives J_F exactly,
        // since J_R M_R + J_F M_F = 0 and M_F M_F⁺ = I.
        let (mt, rhs) = (m_f.transpose(), -m_r.transpose());
        let square = fixed_theta.len() == n * n;
        let x = square
            .then(|| mt.clone().lu().solve(&rhs))
            .flatten()
            .unwrap_or_else(|| {
                mt.svd(true, true)
                    .solve(&rhs, 1e-12)
                    .unwrap_or_else(|_| DMatrix::zeros(fixed_theta.len(), free_theta.len()))
            });
        let p_fixed = x.transpose();
        Self {
            free,
            free_theta,
            fixed_theta,
            p_fixed,
        }
    }

    /// The full `JᵀJ` and `Jᵀe` over θ (`np` entries) from `J_R`'s.
    fn expand(&self, jtj: &Mat<f64>, jte: &Mat<f64>, np: usize) -> (DMatrix<f64>, DVector<f64>) {
        let r = self.free_theta.len();
        let mut p = DMatrix::<f64>::zeros(r, np);
        for (i, &t) in self.free_theta.iter().enumerate() {
            p[(i, t)] = 1.0;
        }
        for (f, &t) in self.fixed_theta.iter().enumerate() {
            p.column_mut(t).copy_from(&self.p_fixed.column(f));
        }
        let h = DMatrix::from_fn(r, r, |i, j| jtj[(i, j)]);
        let g = DVector::from_fn(r, |i, _| jte[(i, 0)]);
        (p.transpose() * h * &p, p.transpose() * g)
    }
}

/// Refines `model` (with initial state `x0`) on the record `u`, `y` by at most `max_iter`
/// Levenberg–Marquardt steps, on the threads of [`synhand_core::threads::budget`]
/// (`SYNHAND_THREADS=1` for one). Returns the refined model and state.
pub fn refine(
    model: &Lti,
    x0: &DVector<f64>,
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
    max_iter: usize,
) -> (Lti, DVector<f64>, PemReport) {
    refine_on(synhand_core::threads::budget(), model, x0, u, y, max_iter)
}

/// [`refine`] on at most `threads` threads (the same result on any number).
pub fn refine_on(
    threads: usize,
    model: &Lti,
    x0: &DVector<f64>,
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
    max_iter: usize,
) -> (Lti, DVector<f64>, PemReport) {
    let (n, m, p) = (model.order(), model.inputs(), model.outputs());
    let mut current: Model = (
        model.a.clone(),
        model.b.clone(),
        model.c.clone(),
        x0.clone(),
    );
    let mut theta = pack(&current);
    let mut v = cost(&current, u, y);
    let before = v;
    let mut lambda = 1e-3;
    let mut it = 0;
    let mut converged = false;
    while it < max_iter {
        it += 1;
        let gauge = Gauge::at(&current);
        let d = Dims::new(&current, &gauge.free, true);
        let (jtj_r, jte_r) = normal_equations(threads, &current, d, &gauge.free, u, y);
        let np = theta.len();
        let (jtj, jte) = gauge.expand(&jtj_r, &jte_r, np);
        let mut improved = false;
        for _ in 0..10 {
            let h = DMatrix::from_fn(np, np, |i, j| {
                jtj[(i, j)]
                    + if i == j {
                        lambda * jtj[(i, i)].max(1e-12)
                    } else {
                        0.0
                    }
            });
            let Some(ch) = h.cholesky() else {
                lambda *= 4.0;
                continue;
            };
            let t2 = &theta + ch.solve(&jte);
            let trial = unpack(&t2, n, m, p);
            let stable = Lti {
                a: trial.0.clone(),
                b: trial.1.clone(),
                c: trial.2.clone(),
                dt: model.dt,
            }
            .is_stable();
            let v2 = if stable {
                cost(&trial, u, y)
            } else {
                f64::INFINITY
            };
            if v2 < v {
                let rel = (v - v2) / v.max(1e-300);
                theta = t2;
                current = trial;
                v = v2;
                lambda = (lambda / 3.0).max(1e-12);
                improved = true;
                converged = rel < 1e-9;
                break;
            }
            lambda *= 4.0;
        }
        if !improved || converged {
            break;
        }
    }
    let (a, b, c, x) = current;
    (
        Lti {
            a,
            b,
            c,
            dt: model.dt,
        },
        x,
        PemReport {
            iterations: it,
            cost_before: before,
            cost_after: v,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensitivity::tests::{all, params, problem};
    use crate::sensitivity::CHUNK;

    #[test]
    fn the_gauge_s_free_columns_give_the_full_normal_equations() {
        // J M = 0 along the similarity orbit, so J_R's normal equations determine J's.
        // The last: B = 0, x₀ = 0 (the subspace step's regression point), where the orbit's
        // tangent on A, B, x₀ has rank n² − n (A's commutant), so only that many are fixed.
        for (n, m, p, zero) in [
            (4, 2, 3, false),
            (5, 3, 2, false),
            (3, 1, 1, false),
            (4, 2, 3, true),
        ] {
            let (mut model, u, y) = problem(n, m, p, 2 * CHUNK + 100);
            if zero {
                model.1.fill(0.0);
                model.3.fill(0.0);
            }
            let gauge = Gauge::at(&model);
            let fixed = if zero { n * n - n } else { n * n };
            assert_eq!(gauge.fixed_theta.len(), fixed, "n {n}");
            assert_eq!(gauge.free.len(), n * n + n * m + n - fixed, "n {n}");
            let (jtj, jte) = normal_equations(1, &model, all(&model), &params(&model), &u, &y);
            let d = Dims::new(&model, &gauge.free, true);
            let (jtj_r, jte_r) = normal_equations(1, &model, d, &gauge.free, &u, &y);
            let np = pack(&model).len();
            let (h, g) = gauge.expand(&jtj_r, &jte_r, np);
            let scale = (0..np).map(|i| jtj[(i, i)]).fold(0.0, f64::max);
            for r in 0..np {
                assert!(
                    (g[r] - jte[(r, 0)]).abs() < 1e-9 * scale,
                    "n {n}: Jᵀe[{r}] {} against {}",
                    g[r],
                    jte[(r, 0)]
                );
                for c in 0..np {
                    assert!(
                        (h[(r, c)] - jtj[(r, c)]).abs() < 1e-9 * scale,
                        "n {n}: JᵀJ[{r},{c}] {} against {}",
                        h[(r, c)],
                        jtj[(r, c)]
                    );
                }
            }
        }
    }
}
