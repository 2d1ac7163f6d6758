//! The sensitivity equations of the output error and their normal equations, accumulated over
//! the record: the refinement's `JᵀJ`, `Jᵀe` ([`crate::pem`]) and the subspace step's `B`, `x₀`
//! regression ([`crate::subspace::b_and_x0`]), through one kernel.
//!
//! For `x_{k+1} = A x_k + B u_k`, `ŷ_k = C x_k` from `x₀`, the sensitivities to an entry of
//! `A`, `B` or `x₀` follow `∂x_{k+1} = A ∂x_k + ∂A x_k + ∂B u_k` ([`Forcing`]), and
//! `∂ŷ_k = C ∂x_k + ∂C x_k`. `C`'s columns of `J` are zero but for the state,
//! `∂ŷ_{k,o} / ∂C_{o s} = x_{k,s}`, so their blocks of `JᵀJ` are formed from the states (`Σ x xᵀ`
//! once, and for each output `o` the product of its rows of the other columns with the states);
//! the other columns take a dense triangular product, chunk by chunk, in faer.

use faer::Mat;
use nalgebra::{DMatrix, DVector};

pub(crate) const CHUNK: usize = 512;

/// `(A, B, C, x₀)`.
pub(crate) type Model = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DVector<f64>);

/// The model's dimensions and how many parameters have columns in `J`: `ns` with state
/// sensitivities (entries of `A`, `B`, `x₀`, listed by [`StateParam`]s), then `nc` of `C`
/// (`p n` or none).
#[derive(Clone, Copy)]
pub(crate) struct Dims {
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) p: usize,
    pub(crate) ns: usize,
    pub(crate) nc: usize,
}

impl Dims {
    /// `params` and, with `c_free`, every entry of `C`.
    pub(crate) fn new(model: &Model, params: &[StateParam], c_free: bool) -> Self {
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
pub(crate) enum Forcing {
    State(usize),
    Input(usize),
    Initial,
}

/// A parameter with a state sensitivity: its index in θ ([`pack`]), the state `row` it enters
/// and its [`Forcing`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StateParam {
    pub(crate) theta: usize,
    pub(crate) row: usize,
    pub(crate) forcing: Forcing,
}

/// `A`'s entries (if `with_a`), then `B`'s and `x₀`'s, in θ's order.
pub(crate) fn state_params(n: usize, m: usize, with_a: bool) -> Vec<StateParam> {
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
pub(crate) fn normal_equations(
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

/// `mat`'s entries row by row (the kernels' layout: each row of `A`, `B`, `C` contiguous).
pub(crate) fn row_major(mat: &DMatrix<f64>) -> Vec<f64> {
    mat.transpose().as_slice().to_vec()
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::lti::Lti;
    use crate::pem::{pack, unpack};

    /// A random stable model of `n` states (poles inside the circle of radius 0.9) and a noisy
    /// record of it.
    pub(crate) fn problem(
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

    pub(crate) fn params(model: &Model) -> Vec<StateParam> {
        state_params(model.0.nrows(), model.1.ncols(), true)
    }

    /// Every entry of `(A, B, C, x₀)` free.
    pub(crate) fn all(model: &Model) -> Dims {
        Dims::new(model, &params(model), true)
    }

    pub(crate) fn simulate(model: &Model, u: &DMatrix<f64>) -> DMatrix<f64> {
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
