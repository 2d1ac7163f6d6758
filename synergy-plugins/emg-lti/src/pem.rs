//! Prediction-error refinement of a model (Eq. 5) by Levenberg–Marquardt.
//!
//! The model has no noise model, so its one-step predictor is its simulation and the criterion
//! is the output error `V(θ) = ½ Σ_k ‖y_k − C x_k(θ)‖²` over `θ = (A, B, C, x₀)`, every entry
//! free. The Jacobian comes from the sensitivity equations
//! `∂x_{k+1} = A ∂x_k + ∂A x_k + ∂B u_k`, `∂ŷ_k = C ∂x_k + ∂C x_k`, and enters only through
//! `JᵀJ` and `Jᵀe`, accumulated over chunks of samples with faer's matrix products. Steps solve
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

fn unpack(
    theta: &DVector<f64>,
    n: usize,
    m: usize,
    p: usize,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DVector<f64>) {
    let mut o = 0;
    let mut take = |r: usize, c: usize| {
        let v = DMatrix::from_column_slice(r, c, &theta.as_slice()[o..o + r * c]);
        o += r * c;
        v
    };
    let a = take(n, n);
    let b = take(n, m);
    let c = take(p, n);
    let x0 = DVector::from_column_slice(take(n, 1).as_slice());
    (a, b, c, x0)
}

fn pack(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, x0: &DVector<f64>) -> DVector<f64> {
    DVector::from_iterator(
        a.len() + b.len() + c.len() + x0.len(),
        a.iter()
            .chain(b.iter())
            .chain(c.iter())
            .chain(x0.iter())
            .copied(),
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
fn cost(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    x0: &DVector<f64>,
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
) -> f64 {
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

/// One chunk of Jacobian rows, transposed (column r of the first matrix is row r of J: np values,
/// contiguous, so that a sample's rows are written down columns), and its residuals.
type Chunk = (Mat<f64>, Mat<f64>);

/// Adds the first `rows` rows of `chunk` to `JᵀJ`'s lower triangle and to `Jᵀe`. J itself
/// (rows × np) is the chunk's transpose, a row-major view for the products.
fn accumulate(jtj: &mut Mat<f64>, jte: &mut Mat<f64>, chunk: &Chunk, rows: usize) {
    crate::normal::accumulate(
        jtj.as_mut(),
        jte.as_mut(),
        chunk.0.as_ref().subcols(0, rows).transpose(),
        chunk.1.as_ref().subrows(0, rows),
    );
}

/// `JᵀJ` and `Jᵀe` at θ (residual `e = y − ŷ`).
///
/// With two or more threads in [`synhand_core::threads::budget`] (`SYNHAND_THREADS=1` for one),
/// this thread steps the sensitivities and fills one chunk while a second accumulates the chunk
/// before; the chunks are added in the same order either way, so the sums are the same bits.
fn normal_equations(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    x0: &DVector<f64>,
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
) -> (Mat<f64>, Mat<f64>) {
    normal_equations_on(synhand_core::threads::budget(), a, b, c, x0, u, y)
}

/// [`normal_equations`] on at most `threads` threads.
fn normal_equations_on(
    threads: usize,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    x0: &DVector<f64>,
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
) -> (Mat<f64>, Mat<f64>) {
    let (n, m, p) = (a.nrows(), b.ncols(), c.nrows());
    let np = n * n + n * m + p * n + n;
    let new_chunk = || -> Chunk { (Mat::zeros(np, CHUNK * p), Mat::zeros(CHUNK * p, 1)) };
    let zeros = || (Mat::<f64>::zeros(np, np), Mat::<f64>::zeros(np, 1));
    let (mut jtj, jte) = if threads >= 2 && u.nrows() > 2 * CHUNK {
        use std::sync::mpsc::sync_channel;
        let (to_acc, filled) = sync_channel::<(Chunk, usize)>(1);
        let (to_fill, emptied) = sync_channel::<Chunk>(2);
        to_fill
            .send(new_chunk())
            .expect("a new channel takes two chunks");
        std::thread::scope(|scope| {
            let acc = scope.spawn(move || {
                let (mut jtj, mut jte) = zeros();
                for (chunk, rows) in filled {
                    accumulate(&mut jtj, &mut jte, &chunk, rows);
                    // the filling side may have finished: then the chunk is dropped
                    let _ = to_fill.send(chunk);
                }
                (jtj, jte)
            });
            let mut sink = |chunk: Chunk, rows: usize| -> Chunk {
                to_acc
                    .send((chunk, rows))
                    .expect("the accumulating thread ended early");
                emptied.recv().unwrap_or_else(|_| new_chunk())
            };
            fill_chunks(a, b, c, x0, u, y, new_chunk(), &mut sink);
            drop(to_acc);
            acc.join().expect("the accumulating thread panicked")
        })
    } else {
        let (mut jtj, mut jte) = zeros();
        fill_chunks(a, b, c, x0, u, y, new_chunk(), &mut |chunk, rows| {
            accumulate(&mut jtj, &mut jte, &chunk, rows);
            chunk
        });
        (jtj, jte)
    };
    crate::normal::mirror_lower(&mut jtj);
    (jtj, jte)
}

/// Steps the state and its sensitivities through the record and writes J's rows into chunks,
/// handing each full chunk (and the last, partial one) to `sink`, which returns the next to fill.
#[allow(clippy::too_many_arguments)]
fn fill_chunks(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    x0: &DVector<f64>,
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
    mut chunk: Chunk,
    sink: &mut dyn FnMut(Chunk, usize) -> Chunk,
) {
    let (n, m, p) = (a.nrows(), b.ncols(), c.nrows());
    let (na, nb, nc) = (n * n, n * m, p * n);
    // State sensitivities to A, B and x₀ (C acts on outputs only): n × (na + nb + n).
    let ns = na + nb + n;
    let mut sens = DMatrix::<f64>::zeros(n, ns);
    for j in 0..n {
        sens[(j, na + nb + j)] = 1.0;
    }
    let mut x = x0.clone();
    let mut row = 0;
    let mut next = DMatrix::<f64>::zeros(n, ns);
    let mut xn = DVector::<f64>::zeros(n);
    // Cᵀ (n × p): its column o is C's row o, contiguous.
    let ct = c.transpose();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    for k in 0..u.nrows() {
        // J's rows for sample k: ∂ŷ_o = C_o ∂x (A, B, x₀ columns) and x (C columns).
        let (sv, xv) = (sens.as_slice(), x.as_slice());
        for o in 0..p {
            let r = row + o;
            let co = &ct.as_slice()[o * n..(o + 1) * n];
            chunk.1[(r, 0)] = y[(k, o)] - dot(co, xv);
            let col = chunk.0.col_as_slice_mut(r);
            let (ab, rest) = col.split_at_mut(na + nb);
            let (cc, xs) = rest.split_at_mut(nc);
            for (v, sq) in ab.iter_mut().zip(sv.chunks_exact(n)) {
                *v = dot(co, sq);
            }
            for (v, sq) in xs.iter_mut().zip(sv[(na + nb) * n..].chunks_exact(n)) {
                *v = dot(co, sq);
            }
            // ∂ŷ_o / ∂C_{o', s} = δ(o, o') x_s; C is column-major: index s·p + o'.
            cc.fill(0.0);
            for (s, &xs) in xv.iter().enumerate() {
                cc[s * p + o] = xs;
            }
        }
        row += p;
        if row == CHUNK * p {
            chunk = sink(chunk, row);
            row = 0;
        }
        // Sensitivities, then the state.
        next.gemm(1.0, a, &sens, 0.0);
        for s in 0..n {
            for r in 0..n {
                // A_{r s} (column-major index s·n + r)
                next[(r, s * n + r)] += x[s];
            }
        }
        for s in 0..m {
            for r in 0..n {
                next[(r, na + s * n + r)] += u[(k, s)];
            }
        }
        std::mem::swap(&mut sens, &mut next);
        step_state(a, b, u, k, &mut x, &mut xn);
    }
    if row > 0 {
        sink(chunk, row);
    }
}

/// Refines `model` (with initial state `x0`) on the record `u`, `y` by at most `max_iter`
/// Levenberg–Marquardt steps. Returns the refined model and state.
pub fn refine(
    model: &Lti,
    x0: &DVector<f64>,
    u: &DMatrix<f64>,
    y: &DMatrix<f64>,
    max_iter: usize,
) -> (Lti, DVector<f64>, PemReport) {
    let (n, m, p) = (model.order(), model.inputs(), model.outputs());
    let mut theta = pack(&model.a, &model.b, &model.c, x0);
    let (mut a, mut b, mut c, mut x) = unpack(&theta, n, m, p);
    let mut v = cost(&a, &b, &c, &x, u, y);
    let before = v;
    let mut lambda = 1e-3;
    let mut it = 0;
    let mut converged = false;
    while it < max_iter {
        it += 1;
        let (jtj, jte) = normal_equations(&a, &b, &c, &x, u, y);
        let np = theta.len();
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
            let g = DVector::from_fn(np, |i, _| jte[(i, 0)]);
            let Some(ch) = h.cholesky() else {
                lambda *= 4.0;
                continue;
            };
            let t2 = &theta + ch.solve(&g);
            let (a2, b2, c2, x2) = unpack(&t2, n, m, p);
            let stable = Lti {
                a: a2.clone(),
                b: b2.clone(),
                c: c2.clone(),
                dt: model.dt,
            }
            .is_stable();
            let v2 = if stable {
                cost(&a2, &b2, &c2, &x2, u, y)
            } else {
                f64::INFINITY
            };
            if v2 < v {
                let rel = (v - v2) / v.max(1e-300);
                theta = t2;
                (a, b, c, x) = (a2, b2, c2, x2);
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

    #[test]
    fn two_threads_give_the_same_normal_equations_as_one() {
        let (n, m, p, samples) = (4, 2, 3, 3 * CHUNK + 17);
        let mut rng = synhand_core::rng::Rng::new(5);
        let mut r = move || rng.range(-1.0, 1.0);
        let a = DMatrix::from_fn(n, n, |i, j| if i == j { 0.9 } else { 0.05 * r() });
        let b = DMatrix::from_fn(n, m, |_, _| r());
        let c = DMatrix::from_fn(p, n, |_, _| r());
        let x0 = DVector::from_fn(n, |_, _| r());
        let u = DMatrix::from_fn(samples, m, |_, _| r());
        let y = DMatrix::from_fn(samples, p, |_, _| r());
        let one = normal_equations_on(1, &a, &b, &c, &x0, &u, &y);
        let two = normal_equations_on(2, &a, &b, &c, &x0, &u, &y);
        assert_eq!(one.0, two.0);
        assert_eq!(one.1, two.1);
        assert!(one.0[(0, 0)] > 0.0);
    }
}
