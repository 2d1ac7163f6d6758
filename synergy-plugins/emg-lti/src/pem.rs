//! Prediction-error refinement of a model (Eq. 5) by Levenberg–Marquardt.
//!
//! The model has no noise model, so its one-step predictor is its simulation and the criterion
//! is the output error `V(θ) = ½ Σ_k ‖y_k − C x_k(θ)‖²` over `θ = (A, B, C, x₀)`, every entry
//! free. The Jacobian comes from the sensitivity equations
//! `∂x_{k+1} = A ∂x_k + ∂A x_k + ∂B u_k`, `∂ŷ_k = C ∂x_k + ∂C x_k`, and enters only through
//! `JᵀJ` and `Jᵀe`, accumulated over chunks of samples with faer's matrix products. `C`'s
//! columns of `J` are zero but for the state, `∂ŷ_{k,o} / ∂C_{o s} = x_{k,s}`, so their blocks
//! of `JᵀJ` are formed from the states (`Σ x xᵀ` once, and for each output `o` the product of
//! its rows of the other columns with the states). Of the `n² + nm + n` columns of `A`, `B` and
//! `x₀`, `n²` are determined by the rest, because `J` vanishes along the similarity orbit
//! ([`Gauge`]): only `nm + n` of them are stepped and take the dense product (48 of 112 at
//! order 8 with 5 inputs and 5 outputs), and the full `JᵀJ`, `Jᵀe` are rebuilt from theirs, so
//! the steps are the full parametrisation's. Steps solve
//! `(JᵀJ + λ diag(JᵀJ)) δ = Jᵀe` (Marquardt's scaling, which also handles the redundancy of the
//! full parametrisation: any similarity transform gives the same outputs); λ falls by 3 on
//! success and rises by 4 on failure. A step that makes the model unstable or non-finite is
//! refused.
//!
//! Written here rather than taken from the `levenberg-marquardt` crate: that crate builds on
//! nalgebra 0.34 (a second nalgebra next to the workspace's 0.35) and factors the full
//! `Np × P` Jacobian by QR each iteration (100 000 × 152 for the benchmark's 20 000 samples of
//! order 8), where these normal equations cost a `P × P` Cholesky.

use crate::lti::Lti;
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

const CHUNK: usize = 512;

/// `(A, B, C, x₀)`.
type Model = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DVector<f64>);

/// `θ`: `A` and `B` column-major, `x₀`, then `C` row by row (so that output `o`'s parameters
/// `C_{o,:}` are contiguous).
fn pack(model: &Model) -> DVector<f64> {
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
fn unpack(theta: &DVector<f64>, n: usize, m: usize, p: usize) -> Model {
    let t = theta.as_slice();
    let (na, nb) = (n * n, n * m);
    (
        DMatrix::from_column_slice(n, n, &t[..na]),
        DMatrix::from_column_slice(n, m, &t[na..na + nb]),
        DMatrix::from_row_slice(p, n, &t[na + nb + n..]),
        DVector::from_column_slice(&t[na + nb..na + nb + n]),
    )
}

/// `x ← A x + B u_k` (Eq. 5), through the kept vector `xn`.
fn step_state(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    u: &DMatrix<f64>,
    k: usize,
    x: &mut DVector<f64>,
    xn: &mut DVector<f64>,
) {
    xn.gemv(1.0, a, x, 0.0);
    xn.gemv(1.0, b, &u.row(k).transpose(), 1.0);
    std::mem::swap(x, xn);
}

/// `V(θ)` per sample and output, `∞` for an unstable or non-finite model.
fn cost(model: &Model, u: &DMatrix<f64>, y: &DMatrix<f64>) -> f64 {
    let (a, b, c, x0) = model;
    let (mut x, mut xn) = (x0.clone(), x0.clone());
    let mut yk = DVector::<f64>::zeros(c.nrows());
    let mut s = 0.0;
    for k in 0..u.nrows() {
        yk.gemv(1.0, c, &x, 0.0);
        s += (0..yk.len())
            .map(|o| (y[(k, o)] - yk[o]).powi(2))
            .sum::<f64>();
        step_state(a, b, u, k, &mut x, &mut xn);
        if !s.is_finite() {
            return f64::INFINITY;
        }
    }
    0.5 * s / (u.nrows() * y.ncols()) as f64
}

/// The model's dimensions and how many parameters have columns in `J`: `ns` with state
/// sensitivities (entries of `A`, `B`, `x₀`, listed by [`StateParam`]s), then `nc` of `C`
/// (`p n` or none).
#[derive(Clone, Copy)]
struct Dims {
    n: usize,
    m: usize,
    p: usize,
    ns: usize,
    nc: usize,
}

impl Dims {
    /// `params` and, with `c_free`, every entry of `C`.
    fn new(model: &Model, params: &[StateParam], c_free: bool) -> Self {
        let (n, m, p) = (model.0.nrows(), model.1.ncols(), model.2.nrows());
        Self {
            n,
            m,
            p,
            ns: params.len(),
            nc: if c_free { p * n } else { 0 },
        }
    }
}

/// What drives a parameter's state sensitivity: `∂A_{r s}` adds `x_s` to state `r`'s step,
/// `∂B_{r s}` adds `u_s`, and `∂x₀_r` starts as `e_r`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Forcing {
    State(usize),
    Input(usize),
    Initial,
}

/// A parameter with a state sensitivity: its index in θ ([`pack`]), the state `row` it enters
/// and its [`Forcing`].
#[derive(Clone, Copy, Debug, PartialEq)]
struct StateParam {
    theta: usize,
    row: usize,
    forcing: Forcing,
}

/// `A`'s entries (if `with_a`), then `B`'s and `x₀`'s, in θ's order.
fn state_params(n: usize, m: usize, with_a: bool) -> Vec<StateParam> {
    let na = n * n;
    let a = (0..na).filter(|_| with_a).map(|t| StateParam {
        theta: t,
        row: t % n,
        forcing: Forcing::State(t / n),
    });
    let b = (0..n * m).map(|t| StateParam {
        theta: na + t,
        row: t % n,
        forcing: Forcing::Input(t / n),
    });
    let x0 = (0..n).map(|r| StateParam {
        theta: na + n * m + r,
        row: r,
        forcing: Forcing::Initial,
    });
    a.chain(b).chain(x0).collect()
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
        // tangent[(θ index, generator Δ = e_i e_jᵀ at i · n + j)]
        let mut tangent = DMatrix::<f64>::zeros(ns + p * n, n * n);
        for i in 0..n {
            for j in 0..n {
                let g = i * n + j;
                for s in 0..n {
                    // (ΔA)_{i s} = A_{j s} at s·n + i; (AΔ)_{r j} = A_{r i} at j·n + r
                    tangent[(s * n + i, g)] += a[(j, s)];
                    tangent[(j * n + s, g)] -= a[(s, i)];
                }
                for s in 0..m {
                    tangent[(n * n + s * n + i, g)] = b[(j, s)];
                }
                tangent[(n * n + n * m + i, g)] = x0[j];
                for o in 0..p {
                    // (−CΔ)_{o j} = −C_{o i}
                    tangent[(c0 + o * n + j, g)] = -c[(o, i)];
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
                .fold((usize::MAX, 0.0), |acc, rn| if rn.1 > acc.1 { rn } else { acc });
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

/// Up to [`CHUNK`] samples' rows of `J`: `js` holds the `ns` state-parameter columns,
/// transposed and output by output (column `o · CHUNK + i` is row `(sample i, output o)`), `x`
/// the states (column `i`), which are the `C` columns, and `e` the residuals (row
/// `o · CHUNK + i`).
struct Chunk {
    js: Mat<f64>,
    x: Mat<f64>,
    e: Mat<f64>,
}

impl Chunk {
    fn new(d: Dims) -> Self {
        Self {
            js: Mat::zeros(d.ns, d.p * CHUNK),
            x: Mat::zeros(d.n, CHUNK),
            e: Mat::zeros(d.p * CHUNK, 1),
        }
    }
}

/// Sums of chunks: the lower triangle of the state-parameter block of `JᵀJ`, its products with
/// the `C` columns (column `o · n + s`: `Σ J_{(k,o),:} x_{k,s}`), `Σ x xᵀ` (lower triangle), and
/// `Jᵀe` in two parts.
struct Sums {
    ss: Mat<f64>,
    sc: Mat<f64>,
    xx: Mat<f64>,
    es: Mat<f64>,
    ec: Mat<f64>,
}

impl Sums {
    fn new(d: Dims) -> Self {
        Self {
            ss: Mat::zeros(d.ns, d.ns),
            sc: Mat::zeros(d.ns, d.nc),
            xx: Mat::zeros(d.n, d.n),
            es: Mat::zeros(d.ns, 1),
            ec: Mat::zeros(d.nc, 1),
        }
    }

    /// Adds the first `rows` samples of `chunk`.
    fn add(&mut self, d: Dims, chunk: &Chunk, rows: usize) {
        use faer::linalg::matmul::matmul;
        use faer::linalg::matmul::triangular::{self, BlockStructure};
        use faer::{Accum, Par};
        let output = |o: usize| {
            (
                chunk.js.as_ref().subcols(o * CHUNK, rows),
                chunk.e.as_ref().subrows(o * CHUNK, rows),
            )
        };
        if rows == CHUNK {
            // a full chunk's rows are one matrix: one product over all its outputs
            let (js, e) = (chunk.js.as_ref(), chunk.e.as_ref());
            crate::normal::accumulate(self.ss.as_mut(), self.es.as_mut(), js.transpose(), e);
        } else {
            for o in 0..d.p {
                let (j, e) = output(o);
                crate::normal::accumulate(self.ss.as_mut(), self.es.as_mut(), j.transpose(), e);
            }
        }
        if d.nc == 0 {
            return;
        }
        let x = chunk.x.as_ref().subcols(0, rows);
        for o in 0..d.p {
            let (j, e) = output(o);
            let sc = self.sc.as_mut().subcols_mut(o * d.n, d.n);
            matmul(sc, Accum::Add, j, x.transpose(), 1.0, Par::Seq);
            let ec = self.ec.as_mut().subrows_mut(o * d.n, d.n);
            matmul(ec, Accum::Add, x, e, 1.0, Par::Seq);
        }
        triangular::matmul(
            self.xx.as_mut(),
            BlockStructure::TriangularLower,
            Accum::Add,
            x,
            BlockStructure::Rectangular,
            x.transpose(),
            BlockStructure::Rectangular,
            1.0,
            Par::Seq,
        );
    }

    /// `JᵀJ` (both triangles) and `Jᵀe` over `θ`'s layout ([`pack`]).
    fn assemble(&self, d: Dims) -> (Mat<f64>, Mat<f64>) {
        let (ns, n, nc) = (d.ns, d.n, d.nc);
        let np = ns + nc;
        let mut jtj = Mat::<f64>::zeros(np, np);
        let mut jte = Mat::<f64>::zeros(np, 1);
        jtj.as_mut().submatrix_mut(0, 0, ns, ns).copy_from(&self.ss);
        jtj.as_mut()
            .submatrix_mut(ns, 0, nc, ns)
            .copy_from(self.sc.transpose());
        for q in (0..nc).step_by(n.max(1)) {
            jtj.as_mut()
                .submatrix_mut(ns + q, ns + q, n, n)
                .copy_from(&self.xx);
        }
        jte.as_mut().subrows_mut(0, ns).copy_from(&self.es);
        jte.as_mut().subrows_mut(ns, nc).copy_from(&self.ec);
        // ss and xx hold lower triangles; their upper parts are zero and are overwritten here
        crate::normal::mirror_lower(&mut jtj);
        (jtj, jte)
    }
}

/// `JᵀJ` and `Jᵀe` at θ (residual `e = y − ŷ`) over the columns of `params` and, where `d`
/// counts them, `C`'s, on at most `threads` threads.
///
/// With two or more threads, this thread steps the sensitivities and fills one chunk while a
/// second adds the chunk before; the chunks are added in the same order either way, so the sums
/// are the same bits. (Filling costs about two thirds of adding; giving the filling thread a
/// share of the adding measured slower on this 2-vCPU VM.)
fn normal_equations(
    threads: usize,
    model: &Model,
    d: Dims,
    params: &[StateParam],
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
) -> (Mat<f64>, Mat<f64>) {
    let sums = if threads >= 2 && u.nrows() > 2 * CHUNK {
        use std::sync::mpsc::sync_channel;
        let (to_adder, filled) = sync_channel::<(Chunk, usize)>(1);
        let (to_filler, emptied) = sync_channel::<Chunk>(2);
        to_filler
            .send(Chunk::new(d))
            .expect("a new channel takes two chunks");
        std::thread::scope(|scope| {
            let adder = scope.spawn(move || {
                let mut sums = Sums::new(d);
                for (chunk, rows) in filled {
                    sums.add(d, &chunk, rows);
                    // the filling side may have finished: then the chunk is dropped
                    let _ = to_filler.send(chunk);
                }
                sums
            });
            fill_chunks(model, d, params, u, y, Chunk::new(d), &mut |chunk, rows| {
                to_adder
                    .send((chunk, rows))
                    .expect("the adding thread ended early");
                emptied.recv().unwrap_or_else(|_| Chunk::new(d))
            });
            drop(to_adder);
            adder.join().expect("the adding thread panicked")
        })
    } else {
        let mut sums = Sums::new(d);
        fill_chunks(model, d, params, u, y, Chunk::new(d), &mut |chunk, rows| {
            sums.add(d, &chunk, rows);
            chunk
        });
        sums
    };
    sums.assemble(d)
}

/// The normal equations of `B` and `x₀` by least squares for fixed `A`, `C` (the subspace
/// step's [`crate::subspace::b_and_x0`]), over `(B` column-major, `x₀)`: at `B = 0`, `x₀ = 0` the
/// state is zero and the residual is `y`, and the outputs are linear in `(B, x₀)`, so one
/// Gauss–Newton step's `JᵀJ`, `Jᵀe` are that problem's. The regressor of `x₀`'s entry `j` at
/// sample `k` is `C A^k e_j`, of `B`'s entry `(r, s)` `Σ_{t<k} C A^{k−1−t} e_r u_t[s]`: the
/// sensitivities [`fill_chunks`] steps.
pub(crate) fn input_and_state_normal_equations(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
) -> (Mat<f64>, Mat<f64>) {
    let n = a.nrows();
    let model: Model = (
        a.clone(),
        DMatrix::zeros(n, u.ncols()),
        c.clone(),
        DVector::zeros(n),
    );
    let params = state_params(n, u.ncols(), false);
    let d = Dims::new(&model, &params, false);
    normal_equations(synhand_core::threads::budget(), &model, d, &params, u, y)
}

/// Steps the state and its sensitivities to `params` through the record and writes J's rows
/// into chunks, handing each full chunk (and the last, partial one) to `sink`, which returns the
/// next to fill.
fn fill_chunks(
    model: &Model,
    d: Dims,
    params: &[StateParam],
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
    mut chunk: Chunk,
    sink: &mut dyn FnMut(Chunk, usize) -> Chunk,
) {
    let (a, b, c, x0) = model;
    let Dims { n, m, p, ns, .. } = d;
    let row_major = |mat: &DMatrix<f64>| -> Vec<f64> { mat.transpose().as_slice().to_vec() };
    let (a_rows, b_rows, c_rows) = (row_major(a), row_major(b), row_major(c));
    // sens[r · ns + j]: state r's sensitivity to parameter j (row-major n × ns).
    let mut sens = vec![0.0; n * ns];
    // forcing[start[r]..start[r + 1]]: (column j, entry of (x_k, u_k)) added to row r's step.
    let mut forcing = Vec::with_capacity(ns);
    let mut start = vec![0; n + 1];
    for r in 0..n {
        for (j, q) in params.iter().enumerate().filter(|(_, q)| q.row == r) {
            match q.forcing {
                Forcing::State(s) => forcing.push((j, s)),
                Forcing::Input(s) => forcing.push((j, n + s)),
                Forcing::Initial => sens[r * ns + j] = 1.0,
            }
        }
        start[r + 1] = forcing.len();
    }
    let mut next = vec![0.0; n * ns];
    let mut x = x0.as_slice().to_vec();
    let mut xn = vec![0.0; n];
    let mut xu = vec![0.0; n + m];
    let arch = pulp::Arch::new();
    let mut k0 = 0;
    while k0 < u.nrows() {
        let len = CHUNK.min(u.nrows() - k0);
        arch.dispatch(JacobianRows {
            n,
            m,
            p,
            ns,
            a: &a_rows,
            b: &b_rows,
            c: &c_rows,
            forcing: &forcing,
            start: &start,
            u,
            y,
            k0,
            len,
            sens: &mut sens,
            next: &mut next,
            x: &mut x,
            xn: &mut xn,
            xu: &mut xu,
            chunk: &mut chunk,
        });
        chunk = sink(chunk, len);
        k0 += len;
    }
}

/// One chunk of [`fill_chunks`]: for samples `k0..k0 + len`, J's rows `C_o ∂x_k` (into the
/// chunk's `js`), the state and the residuals, and the steps `∂x_{k+1} = A ∂x_k + ∂A x_k +
/// ∂B u_k`, `x_{k+1} = A x_k + B u_k`. A [`pulp::WithSimd`] so that its loops are compiled for the
/// vector extensions the CPU has (the binary itself targets baseline x86-64).
struct JacobianRows<'a> {
    n: usize,
    m: usize,
    p: usize,
    /// The state-sensitivity columns.
    ns: usize,
    /// `A`, `B`, `C` row-major.
    a: &'a [f64],
    b: &'a [f64],
    c: &'a [f64],
    /// [`fill_chunks`]'s forcing of each row's step, and where each row's starts.
    forcing: &'a [(usize, usize)],
    start: &'a [usize],
    u: &'a DMatrix<f64>,
    y: &'a DMatrix<f64>,
    k0: usize,
    len: usize,
    sens: &'a mut Vec<f64>,
    next: &'a mut Vec<f64>,
    x: &'a mut Vec<f64>,
    xn: &'a mut Vec<f64>,
    /// `(x_k, u_k)`.
    xu: &'a mut Vec<f64>,
    chunk: &'a mut Chunk,
}

impl pulp::WithSimd for JacobianRows<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        let (n, m, p, ns) = (self.n, self.m, self.p, self.ns);
        for i in 0..self.len {
            let k = self.k0 + i;
            let x = &self.x[..];
            self.chunk.x.col_as_slice_mut(i).copy_from_slice(x);
            self.xu[..n].copy_from_slice(x);
            for s in 0..m {
                self.xu[n + s] = self.u[(k, s)];
            }
            for o in 0..p {
                let co = &self.c[o * n..(o + 1) * n];
                let fit: f64 = co.iter().zip(x).map(|(c, x)| c * x).sum();
                self.chunk.e[(o * CHUNK + i, 0)] = self.y[(k, o)] - fit;
                let dst = self.chunk.js.col_as_slice_mut(o * CHUNK + i);
                combine(dst, co, self.sens, ns);
            }
            for r in 0..n {
                let dst = &mut self.next[r * ns..(r + 1) * ns];
                combine(dst, &self.a[r * n..(r + 1) * n], self.sens, ns);
                for &(j, s) in &self.forcing[self.start[r]..self.start[r + 1]] {
                    dst[j] += self.xu[s];
                }
            }
            std::mem::swap(self.sens, self.next);
            for r in 0..n {
                let ar = &self.a[r * n..(r + 1) * n];
                let br = &self.b[r * m..(r + 1) * m];
                let ax: f64 = ar.iter().zip(x).map(|(a, x)| a * x).sum();
                let bu: f64 = (0..m).map(|s| br[s] * self.u[(k, s)]).sum();
                self.xn[r] = ax + bu;
            }
            std::mem::swap(self.x, self.xn);
        }
    }
}

/// `dst = Σ_q w_q · rows[q · ns ..][..ns]`: one row of a small product, eight columns at a
/// time in registers (each row of `rows` read once per eight results, `dst` written once).
#[inline(always)]
fn combine(dst: &mut [f64], w: &[f64], rows: &[f64], ns: usize) {
    const W: usize = 8;
    let blocks = ns / W;
    for jb in 0..blocks {
        let mut acc = [0.0; W];
        for (q, &wq) in w.iter().enumerate() {
            let src = &rows[q * ns + jb * W..q * ns + jb * W + W];
            for t in 0..W {
                acc[t] += wq * src[t];
            }
        }
        dst[jb * W..jb * W + W].copy_from_slice(&acc);
    }
    for j in blocks * W..ns {
        dst[j] = w
            .iter()
            .enumerate()
            .map(|(q, &wq)| wq * rows[q * ns + j])
            .sum();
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

    /// A random stable model of `n` states (poles inside the circle of radius 0.9) and a noisy
    /// record of it.
    fn problem(
        n: usize,
        m: usize,
        p: usize,
        samples: usize,
    ) -> (Model, DMatrix<f64>, DMatrix<f64>) {
        let mut rng = synhand_core::rng::Rng::new(11 + n as u64);
        let mut r = move || rng.range(-1.0, 1.0);
        let a = DMatrix::from_fn(n, n, |_, _| r());
        let rho = a
            .complex_eigenvalues()
            .iter()
            .map(|c| c.norm())
            .fold(0.0, f64::max);
        let a = a * (0.9 / rho);
        let b = DMatrix::from_fn(n, m, |_, _| r());
        let c = DMatrix::from_fn(p, n, |_, _| r());
        let x0 = DVector::from_fn(n, |_, _| r());
        let u = DMatrix::from_fn(samples, m, |_, _| r());
        let model = (a, b, c, x0);
        let mut y = simulate(&model, &u);
        y.iter_mut().for_each(|v| *v += 0.1 * r());
        (model, u, y)
    }

    fn params(model: &Model) -> Vec<StateParam> {
        state_params(model.0.nrows(), model.1.ncols(), true)
    }

    /// Every entry of `(A, B, C, x₀)` free.
    fn all(model: &Model) -> Dims {
        Dims::new(model, &params(model), true)
    }

    fn simulate(model: &Model, u: &DMatrix<f64>) -> DMatrix<f64> {
        let (a, b, c, x0) = model;
        Lti {
            a: a.clone(),
            b: b.clone(),
            c: c.clone(),
            dt: 1.0,
        }
        .simulate(x0, u)
    }

    #[test]
    fn two_threads_give_the_same_normal_equations_as_one() {
        let (model, u, y) = problem(4, 2, 3, 3 * CHUNK + 17);
        let one = normal_equations(1, &model, all(&model), &params(&model), &u, &y);
        let two = normal_equations(2, &model, all(&model), &params(&model), &u, &y);
        assert_eq!(one.0, two.0);
        assert_eq!(one.1, two.1);
        assert!(one.0[(0, 0)] > 0.0);
    }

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

    #[test]
    fn the_normal_equations_are_those_of_the_finite_difference_jacobian() {
        // 2 · CHUNK + 100 samples: two full chunks, one in each partial sum, and a partial one.
        for (n, m, p) in [(4, 2, 3), (5, 3, 2)] {
            let (model, u, y) = problem(n, m, p, 2 * CHUNK + 100);
            let theta = pack(&model);
            assert_eq!(unpack(&theta, n, m, p), model);
            let (jtj, jte) = normal_equations(1, &model, all(&model), &params(&model), &u, &y);
            let flat = |m: &DMatrix<f64>| DVector::from_iterator(m.len(), m.iter().copied());
            let e = flat(&y) - flat(&simulate(&model, &u));
            let h = 1e-6;
            let np = theta.len();
            let mut j = DMatrix::<f64>::zeros(e.len(), np);
            for i in 0..np {
                let (mut hi, mut lo) = (theta.clone(), theta.clone());
                hi[i] += h;
                lo[i] -= h;
                let d = (flat(&simulate(&unpack(&hi, n, m, p), &u))
                    - flat(&simulate(&unpack(&lo, n, m, p), &u)))
                    / (2.0 * h);
                j.set_column(i, &d);
            }
            let (want_jtj, want_jte) = (j.transpose() * &j, j.transpose() * &e);
            let scale = want_jtj.abs().max();
            for r in 0..np {
                assert!(
                    (jte[(r, 0)] - want_jte[r]).abs() < 1e-6 * scale,
                    "n {n}: Jᵀe[{r}] {} against {}",
                    jte[(r, 0)],
                    want_jte[r]
                );
                for c in 0..np {
                    assert!(
                        (jtj[(r, c)] - want_jtj[(r, c)]).abs() < 1e-6 * scale,
                        "n {n}: JᵀJ[{r},{c}] {} against {}",
                        jtj[(r, c)],
                        want_jtj[(r, c)]
                    );
                }
            }
        }
    }
}
